/* Tests of the quintic Hermite chain: boundary conditions, continuity, a known
 * minimum-jerk curve, and the jerk integral. */
#include <stdlib.h>

#include "check.h"
#include "intomo/motion/trajectory.h"

static double uniform(unsigned *state, double lo, double hi) {
  *state = *state * 1103515245u + 12345u;
  return lo + (hi - lo) * (double)((*state >> 8) & 0xFFFFu) / 65535.0;
}

static void random_chain(intomo_trajectory *t, size_t knots, unsigned seed) {
  intomo_trajectory_create(knots, t, NULL);
  double time = 0.0;
  for (size_t i = 0; i < knots; i++) {
    t->knots[i].time_s = time;
    time += uniform(&seed, 0.05, 0.8);
    for (int d = 0; d < 3; d++) {
      t->knots[i].position_m[d] = uniform(&seed, -1.0, 1.0);
      t->knots[i].velocity_m_per_s[d] = uniform(&seed, -2.0, 2.0);
      t->knots[i].acceleration_m_per_s2[d] = uniform(&seed, -10.0, 10.0);
    }
  }
}

static double relative_gap(const double *a, const double *b, double scale) {
  double worst = 0.0;
  for (int d = 0; d < 3; d++) worst = fmax(worst, fabs(a[d] - b[d]) / fmax(scale, 1e-300));
  return worst;
}

static double max_abs3(const double *v) { return fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2]))); }

/* The state at every knot, reached from the segment before it (just before
 * the knot time) and the one after (at it), matches the knot. */
static void test_boundaries_and_continuity(void) {
  intomo_trajectory t;
  random_chain(&t, 7, 42u);
  CHECK_STATUS(intomo_trajectory_check(&t, NULL), INTOMO_OK);
  for (size_t i = 0; i < t.knot_count; i++) {
    const intomo_knot *k = &t.knots[i];
    intomo_trajectory_sample at;
    intomo_trajectory_eval(&t, k->time_s, &at);
    CHECK(relative_gap(at.position_m, k->position_m, max_abs3(k->position_m)) < 1e-12);
    CHECK(relative_gap(at.velocity_m_per_s, k->velocity_m_per_s, max_abs3(k->velocity_m_per_s)) <
          1e-12);
    CHECK(relative_gap(at.acceleration_m_per_s2, k->acceleration_m_per_s2,
                       max_abs3(k->acceleration_m_per_s2)) < 1e-9);
    if (i == 0) continue;
    /* From the left: the previous segment evaluated at its very end. */
    double before = nextafter(k->time_s, 0.0);
    intomo_trajectory_eval(&t, before, &at);
    CHECK(relative_gap(at.position_m, k->position_m, max_abs3(k->position_m)) < 1e-9);
    CHECK(relative_gap(at.velocity_m_per_s, k->velocity_m_per_s, max_abs3(k->velocity_m_per_s)) <
          1e-9);
    CHECK(relative_gap(at.acceleration_m_per_s2, k->acceleration_m_per_s2,
                       max_abs3(k->acceleration_m_per_s2)) < 1e-9);
  }
  intomo_trajectory_destroy(&t);
}

/* Rest-to-rest between two points is the Flash & Hogan minimum-jerk curve
 * x0 + D (10 u^3 - 15 u^4 + 6 u^5). */
static void test_minimum_jerk_curve(void) {
  intomo_trajectory t;
  CHECK_STATUS(intomo_trajectory_create(2, &t, NULL), INTOMO_OK);
  const double T = 1.3, x0[3] = {0.1, -0.2, 0.3}, x1[3] = {0.5, 0.4, -0.1};
  t.knots[1].time_s = T;
  for (int d = 0; d < 3; d++) {
    t.knots[0].position_m[d] = x0[d];
    t.knots[1].position_m[d] = x1[d];
  }
  double worst_p = 0.0, worst_v = 0.0, worst_j = 0.0;
  for (int i = 0; i <= 50; i++) {
    double time = T * i / 50.0, u = time / T;
    intomo_trajectory_sample at;
    intomo_trajectory_eval(&t, time, &at);
    double shape = 10 * pow(u, 3) - 15 * pow(u, 4) + 6 * pow(u, 5);
    double slope = (30 * u * u - 60 * pow(u, 3) + 30 * pow(u, 4)) / T;
    double third = (60 - 360 * u + 360 * u * u) / (T * T * T);
    for (int d = 0; d < 3; d++) {
      double D = x1[d] - x0[d];
      worst_p = fmax(worst_p, fabs(at.position_m[d] - (x0[d] + D * shape)));
      worst_v = fmax(worst_v, fabs(at.velocity_m_per_s[d] - D * slope));
      worst_j = fmax(worst_j, fabs(at.jerk_m_per_s3[d] - D * third));
    }
  }
  CHECK(worst_p < 1e-12);
  CHECK(worst_v < 1e-11);
  CHECK(worst_j < 1e-9);
  /* Its jerk integral in closed form: 720 D^2 / T^5 per axis. */
  double expected = 0.0;
  for (int d = 0; d < 3; d++) expected += 720.0 * pow(x1[d] - x0[d], 2) / pow(T, 5);
  CHECK_NEAR(intomo_trajectory_segment_jerk_integral(&t, 0), expected, 1e-9 * expected);
  /* Clamping outside [0, T]. */
  intomo_trajectory_sample at;
  intomo_trajectory_eval(&t, -1.0, &at);
  CHECK_NEAR(at.position_m[0], x0[0], 0.0);
  intomo_trajectory_eval(&t, T + 5.0, &at);
  CHECK_NEAR(at.position_m[1], x1[1], 1e-15);
  intomo_trajectory_destroy(&t);
}

/* Gauss-Legendre jerk integral against composite Simpson on a random chain. */
static void test_jerk_integral_against_quadrature(void) {
  intomo_trajectory t;
  random_chain(&t, 5, 7u);
  for (size_t s = 0; s + 1 < t.knot_count; s++) {
    double t0 = t.knots[s].time_s, t1 = t.knots[s + 1].time_s;
    const int n = 2000; /* even */
    double sum = 0.0;
    for (int i = 0; i <= n; i++) {
      double time = t0 + (t1 - t0) * i / n;
      if (i == n) time = nextafter(t1, t0); /* stay on this segment */
      intomo_trajectory_sample at;
      intomo_trajectory_eval(&t, time, &at);
      double j2 = at.jerk_m_per_s3[0] * at.jerk_m_per_s3[0] +
                  at.jerk_m_per_s3[1] * at.jerk_m_per_s3[1] +
                  at.jerk_m_per_s3[2] * at.jerk_m_per_s3[2];
      sum += j2 * (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0));
    }
    double simpson = sum * (t1 - t0) / (3.0 * n);
    double exact = intomo_trajectory_segment_jerk_integral(&t, s);
    CHECK_NEAR(exact, simpson, 1e-7 * simpson);
  }
  intomo_trajectory_destroy(&t);
}

static void test_invalid(void) {
  intomo_trajectory t;
  intomo_error err;
  CHECK_STATUS(intomo_trajectory_create(1, &t, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "at least 2 knots");
  CHECK(t.knots == NULL && t.knot_count == 0);
  random_chain(&t, 3, 1u);
  t.knots[2].time_s = t.knots[1].time_s;
  CHECK_STATUS(intomo_trajectory_check(&t, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "do not increase");
  t.knots[2].time_s = t.knots[1].time_s + 1.0;
  t.knots[1].velocity_m_per_s[2] = NAN;
  CHECK_STATUS(intomo_trajectory_check(&t, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "not finite");
  intomo_trajectory_destroy(&t);
  intomo_trajectory_destroy(NULL);
  double w[6];
  CHECK_STATUS(intomo_hermite_weights(0.5, 4, w), INTOMO_ERR_INVALID_ARGUMENT);
  /* Partition of unity of the position weights. */
  CHECK_STATUS(intomo_hermite_weights(0.37, 0, w), INTOMO_OK);
  CHECK_NEAR(w[0] + w[5], 1.0, 1e-15);
}

/* intomo_trajectory_velocity gives eval's velocity, bit for bit, at
 * random times, the knots, beyond both ends and at NaN; zeros without a
 * trajectory. */
static void test_velocity_alone(void) {
  intomo_trajectory t;
  random_chain(&t, 9, 77u);
  unsigned seed = 5u;
  const double end = intomo_trajectory_duration_s(&t);
  size_t differ = 0, checked = 0;
  for (int q = 0; q < 2000 + 9 + 3; q++) {
    const double time = q < 2000   ? uniform(&seed, -0.2, end + 0.2)
                        : q < 2009 ? t.knots[q - 2000].time_s
                        : q == 2009 ? -1.0
                        : q == 2010 ? end * 2.0
                                    : NAN;
    intomo_trajectory_sample at;
    intomo_trajectory_eval(&t, time, &at);
    double velocity[3] = {1.0, 1.0, 1.0};
    intomo_trajectory_velocity(&t, time, velocity);
    differ += memcmp(velocity, at.velocity_m_per_s, sizeof velocity) != 0;
    checked++;
  }
  CHECK(checked == 2012 && differ == 0);
  intomo_trajectory_destroy(&t);
  double velocity[3] = {1.0, 1.0, 1.0};
  intomo_trajectory_velocity(&t, 0.5, velocity);
  CHECK(velocity[0] == 0.0 && velocity[1] == 0.0 && velocity[2] == 0.0);
}

int main(void) {
  test_velocity_alone();
  test_boundaries_and_continuity();
  test_minimum_jerk_curve();
  test_jerk_integral_against_quadrature();
  test_invalid();
  return check_summary("trajectory");
}
