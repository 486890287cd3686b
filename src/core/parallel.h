/* Private: one job run beside the caller on a second thread
 * (src/core/parallel.c), for steps that need nothing of each other: the
 * body loaded while the voice is analysed, half the clip's keys posed
 * while the other half are. The results are the same as when the job runs
 * in turn; only the time differs. Not installed. */
#ifndef INTOMO_PARALLEL_H
#define INTOMO_PARALLEL_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct intomo_parallel_job {
  void *thread; /* the thread's handle; NULL when the job already ran */
} intomo_parallel_job;

/* Starts run(arg) on a worker thread (one waiting since an earlier job, or
 * a new one); when no thread can be made, runs it here, before returning.
 * Either way, intomo_parallel_join must follow. run must not depend on
 * which thread runs it. */
void intomo_parallel_start(intomo_parallel_job *job, void (*run)(void *arg), void *arg);

/* Waits until the job has run; a job whose thread has not begun yet is
 * taken back and run here. */
void intomo_parallel_join(intomo_parallel_job *job);

#ifdef __cplusplus
}
#endif

#endif
