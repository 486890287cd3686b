/* intomo — one job beside the caller (core/parallel.h), on POSIX threads. */
#include "core/parallel.h"

#include <pthread.h>
#include <stdlib.h>

/* The thread and the job it runs (pthread_t has no portable null value,
 * so the handle is this, allocated). */
typedef struct parallel_thread {
  pthread_t thread;
  void (*run)(void *arg);
  void *arg;
} parallel_thread;

static void *run_job(void *arg) {
  parallel_thread *t = arg;
  t->run(t->arg);
  return NULL;
}

void intomo_parallel_start(intomo_parallel_job *job, void (*run)(void *arg), void *arg) {
  job->thread = NULL;
  parallel_thread *t = malloc(sizeof *t);
  if (t) {
    t->run = run;
    t->arg = arg;
    if (pthread_create(&t->thread, NULL, run_job, t) == 0) {
      job->thread = t;
      return;
    }
    free(t);
  }
  run(arg);
}

void intomo_parallel_join(intomo_parallel_job *job) {
  parallel_thread *t = job->thread;
  if (!t) return;
  pthread_join(t->thread, NULL);
  free(t);
  job->thread = NULL;
}
