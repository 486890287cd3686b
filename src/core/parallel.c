/* intomo — one job beside the caller (core/parallel.h), on POSIX threads.
 *
 * The thread is detached. A thread can begin long after it was made (on
 * this project's two-vCPU machine 0.4 to 1.2 ms when the other vCPU sleeps,
 * longer when it is busy): a caller that reaches intomo_parallel_join
 * first takes the job back and runs it itself, and the thread, when it
 * begins, finds nothing to do. So a late thread never makes the caller
 * wait longer than running the job in turn would. The job's record, which
 * the caller and the thread share until both are done with it, is one of
 * RECORDS kept here (static: nothing to free, whenever the thread begins
 * or the process ends); when all are in use, the job runs in turn. */
#include "core/parallel.h"

#include <pthread.h>
#include <stddef.h>

enum { JOB_WAITING, JOB_RUNNING, JOB_DONE, JOB_TAKEN_BACK };
enum { RECORDS = 32 };

typedef struct parallel_thread {
  void (*run)(void *arg);
  void *arg;
  int state; /* JOB_* */
  int users; /* the caller and the thread; 0: the record is free */
} parallel_thread;

/* The records, their fields under `lock`; `done` is signalled whenever a
 * job is done. */
static parallel_thread records[RECORDS];
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t done = PTHREAD_COND_INITIALIZER;

static void *run_job(void *arg) {
  parallel_thread *t = arg;
  pthread_mutex_lock(&lock);
  if (t->state == JOB_WAITING) {
    t->state = JOB_RUNNING;
    pthread_mutex_unlock(&lock);
    t->run(t->arg);
    pthread_mutex_lock(&lock);
    t->state = JOB_DONE;
    pthread_cond_broadcast(&done);
  }
  t->users--;
  pthread_mutex_unlock(&lock);
  return NULL;
}

/* A free record holding run(arg), in use by two; NULL when none is free. */
static parallel_thread *record_take(void (*run)(void *arg), void *arg) {
  parallel_thread *t = NULL;
  pthread_mutex_lock(&lock);
  for (size_t i = 0; i < RECORDS && !t; i++)
    if (records[i].users == 0) t = &records[i];
  if (t) *t = (parallel_thread){run, arg, JOB_WAITING, 2};
  pthread_mutex_unlock(&lock);
  return t;
}

/* A detached thread running run_job(t); 0 when none could be made. */
static int start_thread(parallel_thread *t) {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return 0;
  pthread_t thread;
  const int started = pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED) == 0 &&
                      pthread_create(&thread, &attr, run_job, t) == 0;
  pthread_attr_destroy(&attr);
  return started;
}

void intomo_parallel_start(intomo_parallel_job *job, void (*run)(void *arg), void *arg) {
  job->thread = NULL;
  parallel_thread *t = record_take(run, arg);
  if (t && start_thread(t)) {
    job->thread = t;
    return;
  }
  if (t) { /* no thread: the record is free again */
    pthread_mutex_lock(&lock);
    t->users = 0;
    pthread_mutex_unlock(&lock);
  }
  run(arg);
}

void intomo_parallel_join(intomo_parallel_job *job) {
  parallel_thread *t = job->thread;
  if (!t) return;
  job->thread = NULL;
  pthread_mutex_lock(&lock);
  if (t->state == JOB_WAITING) { /* the thread has not begun: the job runs here */
    t->state = JOB_TAKEN_BACK;
    pthread_mutex_unlock(&lock);
    t->run(t->arg);
    pthread_mutex_lock(&lock);
  }
  while (t->state == JOB_RUNNING) pthread_cond_wait(&done, &lock);
  t->users--;
  pthread_mutex_unlock(&lock);
}
