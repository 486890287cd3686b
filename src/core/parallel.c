/* intomo — one job beside the caller (core/parallel.h), on POSIX threads.
 *
 * A job goes to a worker thread: one waiting since its last job, when one
 * is, else a new one. Workers are detached and, their job done, wait for
 * the next until the process ends: waking a waiting thread is cheaper than
 * making one, which the caller pays for before it goes on
 * (docs/performance.md). A worker can begin long after it was asked (on
 * this project's two-vCPU machine up to a millisecond when the other vCPU
 * sleeps, longer when it is busy): a caller that reaches
 * intomo_parallel_join first takes the job back and runs it itself, and
 * the worker, when it comes to the job, finds nothing to do. So a late
 * worker never makes the caller wait longer than running the job in turn
 * would. The job's record, which the caller and the worker share until
 * both are done with it, is one of RECORDS kept here (static: nothing to
 * free, whenever the worker begins or the process ends); when all are in
 * use, the job runs in turn. */
#define _POSIX_C_SOURCE 200809L
#include "core/parallel.h"

#include <pthread.h>
#include <signal.h>
#include <stddef.h>

enum { JOB_WAITING, JOB_RUNNING, JOB_DONE, JOB_TAKEN_BACK };
enum { RECORDS = 32 };

typedef struct parallel_thread {
  void (*run)(void *arg);
  void *arg;
  int state; /* JOB_* */
  int users; /* the caller and the worker; 0: the record is free */
} parallel_thread;

/* The records and the queue, their fields under `lock`; `done` is
 * signalled whenever a job is done, `work` when a job is queued. The queue
 * holds the records handed to waiting workers, never more than there are
 * waiting (`idle`). */
static parallel_thread records[RECORDS];
static parallel_thread *queue[RECORDS];
static size_t queue_head, queued, idle;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t done = PTHREAD_COND_INITIALIZER;
static pthread_cond_t work = PTHREAD_COND_INITIALIZER;

/* Runs t's job unless the caller took it back; `lock` held on entry and on
 * return. */
static void run_record(parallel_thread *t) {
  if (t->state == JOB_WAITING) {
    t->state = JOB_RUNNING;
    pthread_mutex_unlock(&lock);
    t->run(t->arg);
    pthread_mutex_lock(&lock);
    t->state = JOB_DONE;
    pthread_cond_broadcast(&done);
  }
  t->users--;
}

/* A worker: its first job, then each one queued for it. */
static void *worker(void *first) {
  parallel_thread *t = first;
  pthread_mutex_lock(&lock);
  for (;;) {
    run_record(t);
    idle++;
    while (queued == 0) pthread_cond_wait(&work, &lock);
    t = queue[queue_head];
    queue_head = (queue_head + 1) % RECORDS;
    queued--;
    idle--;
  }
  return NULL;
}

/* t handed to a waiting worker; 0 when none is waiting. */
static int hand_to_worker(parallel_thread *t) {
  pthread_mutex_lock(&lock);
  const int handed = idle > queued;
  if (handed) {
    queue[(queue_head + queued) % RECORDS] = t;
    queued++;
    pthread_cond_signal(&work);
  }
  pthread_mutex_unlock(&lock);
  return handed;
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

/* A new detached worker whose first job is t; 0 when none could be made.
 * The worker lives on between jobs, so it is made with the signals sent to
 * the process blocked (it inherits the mask set here for the moment): a
 * Ctrl-C or a kill goes to the program's own threads, and a caller that
 * holds SIGINT back (the outputs' commit) holds it back for the process.
 * The signals a thread's own fault raises stay unblocked. */
static int start_thread(parallel_thread *t) {
  static const int own_faults[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGSYS, SIGABRT};
  sigset_t blocked, previous;
  sigfillset(&blocked);
  for (size_t i = 0; i < sizeof own_faults / sizeof *own_faults; i++)
    sigdelset(&blocked, own_faults[i]);
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return 0;
  pthread_t thread;
  pthread_sigmask(SIG_SETMASK, &blocked, &previous);
  const int started = pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED) == 0 &&
                      pthread_create(&thread, &attr, worker, t) == 0;
  pthread_sigmask(SIG_SETMASK, &previous, NULL);
  pthread_attr_destroy(&attr);
  return started;
}

void intomo_parallel_start(intomo_parallel_job *job, void (*run)(void *arg), void *arg) {
  job->thread = NULL;
  parallel_thread *t = record_take(run, arg);
  if (t && (hand_to_worker(t) || start_thread(t))) {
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
