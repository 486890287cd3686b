/* intomo benchmarks — the wall clock and the median of repeated runs. */
#ifndef INTOMO_BENCH_CLOCK_H
#define INTOMO_BENCH_CLOCK_H

/* Seconds on CLOCK_MONOTONIC (an arbitrary origin: subtract two readings). */
double bench_now_s(void);

/* The median of the count values (the mean of the middle two when count is
 * even); sorts values in place. count must be at least 1. */
double bench_median(double *values, int count);

#endif
