/* A minimal test harness: CHECK macros that count and report failures.
 * Each test program ends with `return check_summary("name");`, which prints
 * "name: N passed, N failed" and returns non-zero if anything failed. */
#ifndef INTOMO_TESTS_CHECK_H
#define INTOMO_TESTS_CHECK_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static int check_passed_count;
static int check_failed_count;

#define CHECK(cond)                                                         \
  do {                                                                      \
    if (cond) {                                                             \
      check_passed_count++;                                                 \
    } else {                                                                \
      check_failed_count++;                                                 \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__,      \
              #cond);                                                       \
    }                                                                       \
  } while (0)

#define CHECK_NEAR(actual, expected, tolerance)                             \
  do {                                                                      \
    double check_a_ = (double)(actual), check_e_ = (double)(expected);      \
    double check_t_ = (double)(tolerance);                                  \
    if (isfinite(check_a_) && fabs(check_a_ - check_e_) <= check_t_) {      \
      check_passed_count++;                                                 \
    } else {                                                                \
      check_failed_count++;                                                 \
      fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.12g, expected %.12g " \
              "+- %.3g\n", __FILE__, __LINE__, #actual, check_a_, check_e_,  \
              check_t_);                                                    \
    }                                                                       \
  } while (0)

#define CHECK_STATUS(call, expected)                                        \
  do {                                                                      \
    int check_s_ = (int)(call);                                             \
    if (check_s_ == (int)(expected)) {                                      \
      check_passed_count++;                                                 \
    } else {                                                                \
      check_failed_count++;                                                 \
      fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__,     \
              __LINE__, #call, check_s_, (int)(expected));                  \
    }                                                                       \
  } while (0)

#define CHECK_CONTAINS(haystack, needle)                                    \
  do {                                                                      \
    const char *check_h_ = (haystack), *check_n_ = (needle);                \
    if (check_h_ && strstr(check_h_, check_n_)) {                           \
      check_passed_count++;                                                 \
    } else {                                                                \
      check_failed_count++;                                                 \
      fprintf(stderr, "%s:%d: \"%s\" does not contain \"%s\"\n", __FILE__,  \
              __LINE__, check_h_ ? check_h_ : "(null)", check_n_);          \
    }                                                                       \
  } while (0)

static int check_summary(const char *name) {
  printf("%s: %d passed, %d failed\n", name, check_passed_count,
         check_failed_count);
  return check_failed_count == 0 && check_passed_count > 0 ? 0 : 1;
}

#endif
