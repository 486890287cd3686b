/* intomo — a C2 chain of quintic Hermite segments, and its evaluation. */
#include "intomo/motion/trajectory.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Power-basis coefficients (s^0 .. s^5) of the six quintic Hermite basis
 * functions, in the order p0, h v0, h^2 a0, h^2 a1, h v1, p1. */
static const double HERMITE_COEFFICIENTS[6][6] = {
    {1.0, 0.0, 0.0, -10.0, 15.0, -6.0},
    {0.0, 1.0, 0.0, -6.0, 8.0, -3.0},
    {0.0, 0.0, 0.5, -1.5, 1.5, -0.5},
    {0.0, 0.0, 0.0, 0.5, -1.0, 0.5},
    {0.0, 0.0, 0.0, -4.0, 7.0, -3.0},
    {0.0, 0.0, 0.0, 10.0, -15.0, 6.0},
};

/* n! / (n - d)!, the factor d derivatives bring down from s^n. */
static const double FALLING_FACTORIAL[4][6] = {
    {1, 1, 1, 1, 1, 1}, {0, 1, 2, 3, 4, 5}, {0, 0, 2, 6, 12, 20}, {0, 0, 0, 6, 24, 60}};

intomo_status intomo_hermite_weights(double s, int derivative, double weights[6]) {
  if (derivative < 0 || derivative > 3 || !weights) return INTOMO_ERR_INVALID_ARGUMENT;
  double powers[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}; /* s^(n - derivative) at n */
  powers[derivative] = 1.0;
  for (int n = derivative + 1; n <= 5; n++) powers[n] = powers[n - 1] * s;
  for (int b = 0; b < 6; b++) {
    double sum = 0.0;
    for (int n = derivative; n <= 5; n++)
      sum += HERMITE_COEFFICIENTS[b][n] * FALLING_FACTORIAL[derivative][n] * powers[n];
    weights[b] = sum;
  }
  return INTOMO_OK;
}

intomo_status intomo_trajectory_create(size_t knot_count, intomo_trajectory *out,
                                       intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no trajectory given");
  memset(out, 0, sizeof *out);
  if (knot_count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "a trajectory needs at least 2 knots, not %zu", knot_count);
  out->knots = calloc(knot_count, sizeof(intomo_knot));
  if (!out->knots)
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for %zu knots", knot_count);
  out->knot_count = knot_count;
  return INTOMO_OK;
}

void intomo_trajectory_destroy(intomo_trajectory *trajectory) {
  if (!trajectory) return;
  free(trajectory->knots);
  memset(trajectory, 0, sizeof *trajectory);
}

static int all_finite(const double *v, size_t n) {
  for (size_t i = 0; i < n; i++)
    if (!isfinite(v[i])) return 0;
  return 1;
}

intomo_status intomo_trajectory_check(const intomo_trajectory *t, intomo_error *err) {
  if (!t || !t->knots || t->knot_count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "the trajectory has no segments");
  if (t->knots[0].time_s != 0.0)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "the trajectory starts at %g s, not 0", t->knots[0].time_s);
  for (size_t i = 0; i < t->knot_count; i++) {
    const intomo_knot *k = &t->knots[i];
    if (!isfinite(k->time_s) || !all_finite(k->position_m, 3) ||
        !all_finite(k->velocity_m_per_s, 3) || !all_finite(k->acceleration_m_per_s2, 3))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "knot %zu of the trajectory is not finite", i);
    if (i > 0 && !(k->time_s > t->knots[i - 1].time_s))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "knot times do not increase at knot %zu (%g s)", i, k->time_s);
  }
  return INTOMO_OK;
}

double intomo_trajectory_duration_s(const intomo_trajectory *t) {
  return t && t->knot_count ? t->knots[t->knot_count - 1].time_s : 0.0;
}

/* The segment holding time_s: the last whose start is <= time_s. */
static size_t find_segment(const intomo_trajectory *t, double time_s) {
  size_t lo = 0, hi = t->knot_count - 2;
  while (lo < hi) {
    size_t mid = (lo + hi + 1) / 2;
    if (t->knots[mid].time_s <= time_s) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

/* The n-th time derivative on a segment at normalised time s, from the
 * basis weights w of intomo_hermite_weights(s, n). */
static void segment_derivative_weighted(const intomo_knot *k0, const intomo_knot *k1, int n,
                                        const double w[6], double out[3]) {
  const double h = k1->time_s - k0->time_s;
  const double scale = n == 0 ? 1.0 : n == 1 ? 1.0 / h : n == 2 ? 1.0 / (h * h) : 1.0 / (h * h * h);
  for (int d = 0; d < 3; d++) {
    out[d] = scale * (w[0] * k0->position_m[d] + w[1] * h * k0->velocity_m_per_s[d] +
                      w[2] * h * h * k0->acceleration_m_per_s2[d] +
                      w[3] * h * h * k1->acceleration_m_per_s2[d] +
                      w[4] * h * k1->velocity_m_per_s[d] + w[5] * k1->position_m[d]);
  }
}

static void segment_derivative(const intomo_knot *k0, const intomo_knot *k1, double s, int n,
                               double out[3]) {
  double w[6];
  intomo_hermite_weights(s, n, w);
  segment_derivative_weighted(k0, k1, n, w, out);
}

/* intomo_hermite_weights(s, d, weights[d]) for d = 0 .. 3 at once: the
 * powers of s made once (s^k by the same chain of products for every d),
 * the same terms added in the same order. */
static void hermite_weights_all(double s, double weights[4][6]) {
  double powers[6];
  powers[0] = 1.0;
  for (int k = 1; k <= 5; k++) powers[k] = powers[k - 1] * s;
  for (int d = 0; d <= 3; d++)
    for (int b = 0; b < 6; b++) {
      double sum = 0.0;
      for (int n = d; n <= 5; n++)
        sum += HERMITE_COEFFICIENTS[b][n] * FALLING_FACTORIAL[d][n] * powers[n - d];
      weights[d][b] = sum;
    }
}

/* The segment holding time_s (clamped to the trajectory; NaN is its
 * start) in *k0, *k1 and the normalised time on it; 0 when t has none. */
static int locate(const intomo_trajectory *t, double time_s, const intomo_knot **k0,
                  const intomo_knot **k1, double *s) {
  if (!t || !t->knots || t->knot_count < 2) return 0;
  const double end = intomo_trajectory_duration_s(t);
  if (!(time_s > 0.0)) time_s = 0.0; /* also maps NaN to the start */
  if (time_s > end) time_s = end;
  size_t i = find_segment(t, time_s);
  *k0 = &t->knots[i];
  *k1 = &t->knots[i + 1];
  *s = (time_s - (*k0)->time_s) / ((*k1)->time_s - (*k0)->time_s);
  if (*s > 1.0) *s = 1.0;
  return 1;
}

void intomo_trajectory_eval(const intomo_trajectory *t, double time_s,
                            intomo_trajectory_sample *out) {
  memset(out, 0, sizeof *out);
  const intomo_knot *k0, *k1;
  double s;
  if (!locate(t, time_s, &k0, &k1, &s)) return;
  double w[4][6];
  hermite_weights_all(s, w);
  segment_derivative_weighted(k0, k1, 0, w[0], out->position_m);
  segment_derivative_weighted(k0, k1, 1, w[1], out->velocity_m_per_s);
  segment_derivative_weighted(k0, k1, 2, w[2], out->acceleration_m_per_s2);
  segment_derivative_weighted(k0, k1, 3, w[3], out->jerk_m_per_s3);
}

/* intomo_hermite_weights makes a row of hermite_weights_all's by the same
 * products and sums, so the velocity is eval's. */
void intomo_trajectory_velocity(const intomo_trajectory *t, double time_s,
                                double velocity_m_per_s[3]) {
  const intomo_knot *k0, *k1;
  double s;
  if (!locate(t, time_s, &k0, &k1, &s)) {
    velocity_m_per_s[0] = velocity_m_per_s[1] = velocity_m_per_s[2] = 0.0;
    return;
  }
  double w[6];
  intomo_hermite_weights(s, 1, w);
  segment_derivative_weighted(k0, k1, 1, w, velocity_m_per_s);
}

double intomo_trajectory_segment_jerk_integral(const intomo_trajectory *t, size_t segment) {
  if (!t || !t->knots || segment + 1 >= t->knot_count) return 0.0;
  static const double half_spread = 0.3872983346207417; /* sqrt(3/5) / 2 */
  const double nodes[3] = {0.5 - half_spread, 0.5, 0.5 + half_spread};
  const double weights[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
  const intomo_knot *k0 = &t->knots[segment], *k1 = &t->knots[segment + 1];
  const double h = k1->time_s - k0->time_s;
  double sum = 0.0;
  for (int q = 0; q < 3; q++) {
    double jerk[3];
    segment_derivative(k0, k1, nodes[q], 3, jerk);
    sum += weights[q] * (jerk[0] * jerk[0] + jerk[1] * jerk[1] + jerk[2] * jerk[2]);
  }
  return sum * h;
}
