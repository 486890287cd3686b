/* Tests for src/core/parallel.c: every job runs exactly once, whether a
 * worker runs it or the caller takes it back at the join; when every record
 * is in use, a job runs in turn, before intomo_parallel_start returns; a
 * worker whose job is done takes the next one (no new thread). */
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "core/parallel.h"

typedef struct counted {
  atomic_int runs;
  int blocks_interrupt, blocks_fault; /* SIGINT, SIGSEGV in the mask of the thread that ran it */
  pthread_t ran_on;
  pid_t ran_on_tid; /* the kernel's thread id, never reused by a new thread soon */
  atomic_int *release; /* when not NULL, the job waits until it is set,
                          unless the caller runs it */
} counted;

static pthread_t caller;

static void count(void *arg) {
  counted *c = arg;
  if (c->release && !pthread_equal(pthread_self(), caller))
    while (!atomic_load(c->release)) sched_yield();
  c->ran_on = pthread_self();
  c->ran_on_tid = gettid();
  sigset_t mask;
  pthread_sigmask(SIG_BLOCK, NULL, &mask);
  c->blocks_interrupt = sigismember(&mask, SIGINT) == 1;
  c->blocks_fault = sigismember(&mask, SIGSEGV) == 1;
  atomic_fetch_add(&c->runs, 1);
}

enum { JOBS = 500, HELD = 64 };

/* c counted on a worker, waited for before the join (so not taken back);
 * 0 when no thread could be made and it ran here. */
static int run_on_worker(counted *c) {
  intomo_parallel_job job = {0};
  intomo_parallel_start(&job, count, c);
  const int on_worker = job.thread != NULL;
  while (on_worker && atomic_load(&c->runs) == 0) sched_yield();
  intomo_parallel_join(&job);
  return on_worker;
}

int main(void) {
  caller = pthread_self();
  /* a worker is used again (first, while no other waits): a job run on a
   * worker, then, once the worker waits (given time to), the next job goes
   * to the same thread (the kernel's thread ids: glibc gives a new thread a
   * gone one's pthread_t) */
  int reused = 0;
  for (int attempt = 0; attempt < 20 && !reused; attempt++) {
    counted first = {0}, second = {0};
    run_on_worker(&first);
    const struct timespec pause = {0, 20000000L * (attempt + 1)};
    nanosleep(&pause, NULL);
    run_on_worker(&second);
    reused = first.ran_on_tid != gettid() && second.ran_on_tid == first.ran_on_tid;
  }
  CHECK(reused);
  /* a worker leaves the signals sent to the process to the program's own
   * threads (SIGINT blocked), not those its own faults raise */
  {
    counted c = {0};
    CHECK(run_on_worker(&c) && c.ran_on_tid != gettid());
    CHECK(c.blocks_interrupt && !c.blocks_fault);
    sigset_t mine;
    pthread_sigmask(SIG_BLOCK, NULL, &mine);
    CHECK(sigismember(&mine, SIGINT) == 0); /* the caller's own mask as it was */
  }
  /* more jobs held at once than there are records (first, while every
   * record is free): those beyond run in turn, before start returns; all
   * run once */
  atomic_int release = 0;
  counted held[HELD];
  intomo_parallel_job jobs[HELD];
  size_t in_turn = 0;
  for (size_t i = 0; i < HELD; i++) {
    atomic_init(&held[i].runs, 0);
    held[i].release = &release;
    intomo_parallel_start(&jobs[i], count, &held[i]);
    if (jobs[i].thread == NULL) {
      in_turn++;
      CHECK(atomic_load(&held[i].runs) == 1 && pthread_equal(held[i].ran_on, pthread_self()));
    }
  }
  atomic_store(&release, 1);
  for (size_t i = 0; i < HELD; i++) intomo_parallel_join(&jobs[i]);
  size_t once = 0;
  for (size_t i = 0; i < HELD; i++) once += atomic_load(&held[i].runs) == 1;
  CHECK(once == HELD);
  printf("parallel: %zu of %d jobs held at once ran in turn\n", in_turn, HELD);
  CHECK(in_turn > 0 && in_turn < HELD);
  /* started and joined at once, many times: each runs once, here or on
   * its thread */
  counted *c = calloc(JOBS, sizeof *c);
  CHECK(c != NULL);
  if (!c) return check_summary("parallel");
  size_t here = 0, wrong = 0;
  for (size_t i = 0; i < JOBS; i++) {
    intomo_parallel_job job = {0};
    intomo_parallel_start(&job, count, &c[i]);
    intomo_parallel_join(&job);
    if (atomic_load(&c[i].runs) != 1) wrong++;
    if (pthread_equal(c[i].ran_on, pthread_self())) here++;
  }
  CHECK(wrong == 0);
  printf("parallel: %zu of %d jobs joined at once ran on the caller\n", here, JOBS);
  free(c);
  return check_summary("parallel");
}
