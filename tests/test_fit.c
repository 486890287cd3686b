/* Tests of the Ceres fit on contours with known answers. */
#include <stdlib.h>

#include "check.h"
#include "intomo/motion/fit.h"
#include "intomo/analysis/segment.h"
#include "chain.h"

static const double HOP_S = 0.01;

/* Speed of a rest-to-rest minimum-jerk reach of duration T at time t. */
static double bell_speed(double t, double T) {
  double u = t / T;
  return (30 * u * u - 60 * u * u * u + 30 * u * u * u * u) / T;
}

static void make_contour(const double *feature, size_t n, intomo_contour *c) {
  CHECK_STATUS(intomo_contour_from_feature(feature, n, HOP_S, c, NULL), INTOMO_OK);
}

/* One rest-to-rest minimum-jerk reach of 1.2 s, 121 frames. */
static void make_one_reach(intomo_contour *c) {
  enum { N = 121 };
  double feature[N];
  for (int i = 0; i < N; i++) feature[i] = 3.0 * bell_speed(i * HOP_S, (N - 1) * HOP_S);
  make_contour(feature, N, c);
}

/* Two reaches joined at 0.6 s, the second 1.5 times as fast: 0.6 s and
 * 1.0 s minimum-jerk bells, 161 frames. */
static void make_two_reaches(intomo_contour *c) {
  enum { N = 161 };
  double feature[N];
  for (int i = 0; i < N; i++) {
    const double time = i * HOP_S;
    feature[i] = time < 0.6 ? bell_speed(time, 0.6) : 1.5 * bell_speed(time - 0.6, 1.0);
  }
  make_contour(feature, N, c);
}

static double distance(const double a[3], const double b[3]) {
  return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

/* A contour shaped like a minimum-jerk speed profile is recovered, and the
 * hand ends exactly at the target. */
static void test_recovers_minimum_jerk(void) {
  intomo_contour c;
  make_one_reach(&c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_trajectory t;
  intomo_fit_report r;
  intomo_error err;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, NULL, &t, &r, &err), INTOMO_OK);
  CHECK(r.r_squared >= 0.99);
  CHECK(r.end_point_error_m <= 1e-9);
  CHECK_NEAR(r.duration_s, 1.2, 1e-12);
  CHECK(r.segment_count == 1);
  CHECK_NEAR(r.k_m_per_s * 3.0, distance(e.start_m, e.target_m), 1e-3);
  CHECK_NEAR(r.path_length_m, distance(e.start_m, e.target_m), 1e-6);
  intomo_trajectory_sample at;
  intomo_trajectory_eval(&t, 0.0, &at);
  CHECK(distance(at.position_m, e.start_m) == 0.0);
  intomo_trajectory_eval(&t, r.duration_s, &at);
  CHECK(distance(at.position_m, e.target_m) <= 1e-9);
  CHECK(fabs(at.velocity_m_per_s[0]) + fabs(at.velocity_m_per_s[1]) +
            fabs(at.velocity_m_per_s[2]) == 0.0);
  CHECK_NEAR(r.peak_speed_time_s, 0.6, 0.01);
  CHECK(r.segments != NULL && r.segments[0].start_s == 0.0 && r.segments[0].end_s == 1.2);
  CHECK(r.segments != NULL && fabs(r.segments[0].peak_time_error_s) < 0.011);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
}

/* The paper's formulation: a reach cut off before it slows to rest is a
 * quintic with free end velocity; rest-to-rest cannot follow it. */
static void test_free_end(void) {
  enum { N = 101 };
  double feature[N];
  for (int i = 0; i < N; i++) feature[i] = bell_speed(0.75 * i * HOP_S, 1.0);
  intomo_contour c;
  make_contour(feature, N, &c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_fit_options o = {0};
  intomo_trajectory t;
  intomo_fit_report rest, free_end;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &rest, NULL), INTOMO_OK);
  intomo_trajectory_destroy(&t);
  intomo_fit_report_destroy(&rest);
  o.end_condition = INTOMO_END_FREE;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &free_end, NULL), INTOMO_OK);
  CHECK(free_end.r_squared >= 0.99);
  CHECK(rest.r_squared < 0.9);
  CHECK(free_end.end_point_error_m <= 1e-9);
  intomo_trajectory_sample at;
  intomo_trajectory_eval(&t, free_end.duration_s, &at);
  CHECK(sqrt(at.velocity_m_per_s[0] * at.velocity_m_per_s[0] +
             at.velocity_m_per_s[1] * at.velocity_m_per_s[1] +
             at.velocity_m_per_s[2] * at.velocity_m_per_s[2]) > 0.05);
  intomo_fit_report_destroy(&free_end);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
}

/* Two submovements joined at a via-point in the valley between them, one
 * quintic each (--knots none). */
static void test_two_segments(void) {
  intomo_contour c;
  make_two_reaches(&c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_trajectory t, again;
  intomo_fit_report r, r_again;
  const double via[1] = {0.6};
  intomo_fit_options none = {0};
  none.knots = INTOMO_KNOTS_NONE;
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, &none, &t, &r, NULL), INTOMO_OK);
  CHECK(r.segment_count == 2 && t.knot_count == 3);
  CHECK(r.knot_count == 3 && r.knots && r.knots[1].kind == INTOMO_KNOT_VIA);
  CHECK(r.lead_in_s == 0.0 && r.lead_out_s == 0.0 && r.shape_knot_count == 0);
  CHECK(r.r_squared >= 0.99);
  CHECK(r.end_point_error_m <= 1e-9);
  CHECK_NEAR(t.knots[1].time_s, 0.6, 0.0);
  /* Deterministic: the same input gives the same knots, bit for bit. */
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, &none, &again, &r_again, NULL), INTOMO_OK);
  CHECK(memcmp(t.knots, again.knots, t.knot_count * sizeof *t.knots) == 0);
  CHECK(r.segments != NULL && r.segments[1].start_s == 0.6);
  intomo_fit_report_destroy(&r);
  intomo_fit_report_destroy(&r_again);
  intomo_trajectory_destroy(&t);
  intomo_trajectory_destroy(&again);
  intomo_contour_destroy(&c);
}

static void test_k_modes(void) {
  enum { N = 81 };
  double feature[N];
  for (int i = 0; i < N; i++) feature[i] = 2.0 * bell_speed(i * HOP_S, 0.8);
  intomo_contour c;
  make_contour(feature, N, &c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_fit_options o = {.k_mode = INTOMO_K_FIXED, .k_value = 0.2};
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, NULL), INTOMO_OK);
  CHECK_NEAR(r.k_m_per_s, 0.2, 0.0);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.k_mode = INTOMO_K_FREE;
  o.end_condition = INTOMO_END_FREE;
  o.k_value = 0.0;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, NULL), INTOMO_OK);
  CHECK_NEAR(r.k_m_per_s * 2.0, distance(e.start_m, e.target_m), 0.02);
  CHECK(r.r_squared >= 0.99);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.k_mode = INTOMO_K_FIXED;
  o.k_value = -1.0;
  intomo_error err;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "positive");
  intomo_contour_destroy(&c);
}

static void test_invalid(void) {
  double feature[20];
  for (int i = 0; i < 20; i++) feature[i] = 1.0 + (i == 10);
  intomo_contour c;
  make_contour(feature, 20, &c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_trajectory t;
  intomo_fit_report r;
  intomo_error err;
  intomo_fit_endpoints same = e;
  memcpy(same.target_m, same.start_m, sizeof same.start_m);
  CHECK_STATUS(intomo_fit(&c, &same, NULL, 0, NULL, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "target is the start");
  CHECK(t.knots == NULL);
  intomo_fit_endpoints far = e;
  far.target_m[2] = 1000.0;
  CHECK_STATUS(intomo_fit(&c, &far, NULL, 0, NULL, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "beyond");
  intomo_fit_endpoints nan_target = e;
  nan_target.target_m[0] = NAN;
  CHECK_STATUS(intomo_fit(&c, &nan_target, NULL, 0, NULL, &t, &r, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "finite");
  const double bad_via[2] = {0.1, 0.05};
  CHECK_STATUS(intomo_fit(&c, &e, bad_via, 2, NULL, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "via-point");
  intomo_fit_options o = {0};
  o.duration_s = -1.0;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "duration");
  intomo_contour_destroy(&c);
  double zeros[10] = {0};
  make_contour(zeros, 10, &c);
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, NULL, &t, &r, &err), INTOMO_ERR_FIT);
  CHECK_CONTAINS(err.message, "zero");
  intomo_contour_destroy(&c);
}

/* Chains of 1 to 8 submovements: the segmenter finds the via-points within
 * 20 ms and the fitted speed follows the true speed with R^2 >= 0.99. */
static void test_chains(void) {
  for (size_t m = 1; m <= 8; m++) {
    for (unsigned seed = 1; seed <= 3; seed++) {
      intomo_trajectory truth;
      chain_make(m, seed * 7919u + (unsigned)m, 0.25, 0.6, &truth);
      const double T = intomo_trajectory_duration_s(&truth);
      size_t n = (size_t)floor(T / HOP_S + 1e-9) + 1;
      double *feature = malloc(n * sizeof(double)), top = 0.0;
      for (size_t j = 0; j < n; j++) {
        feature[j] = chain_speed_at(&truth, fmin(j * HOP_S, T));
        top = fmax(top, feature[j]);
      }
      for (size_t j = 0; j < n; j++) feature[j] *= 6.0 / top; /* accents of 6 semitones */
      intomo_contour c;
      make_contour(feature, n, &c);
      intomo_segmentation s;
      CHECK_STATUS(intomo_segment_find(&c, NULL, &s, NULL), INTOMO_OK);
      CHECK(s.valley_count == m - 1);
      double via[16];
      intomo_segment_via_times(&s, &c, 1.0, via);
      double worst_via = 0.0;
      for (size_t i = 0; i < s.valley_count && i + 1 < m; i++)
        worst_via = fmax(worst_via, fabs(via[i] - truth.knots[i + 1].time_s));
      intomo_fit_endpoints e;
      intomo_fit_endpoints_default(&e);
      /* The chain's own model (one quintic per segment), then shape knots
       * (the default), which must follow it almost as well. */
      for (int mode = 0; mode < 2; mode++) {
        intomo_fit_options o = {0};
        o.knots = mode == 0 ? INTOMO_KNOTS_NONE : INTOMO_KNOTS_AUTO;
        const double bar = mode == 0 ? 0.99 : 0.97;
        intomo_trajectory t;
        intomo_fit_report r;
        CHECK_STATUS(intomo_fit(&c, &e, via, s.valley_count, &o, &t, &r, NULL), INTOMO_OK);
        /* R^2 of the fitted speed against the true speed, at the same
         * instant of the voice (after any lead-in). */
        double mean = 0.0, residual = 0.0, total = 0.0;
        for (size_t j = 0; j < n; j++) mean += chain_speed_at(&truth, j * HOP_S) / (double)n;
        for (size_t j = 0; j < n; j++) {
          double want = chain_speed_at(&truth, j * HOP_S);
          double got = chain_speed_at(&t, r.lead_in_s + j * HOP_S);
          residual += (want - got) * (want - got);
          total += (want - mean) * (want - mean);
        }
        double r_squared = 1.0 - residual / total;
        if (r_squared < bar || worst_via > 0.02 || s.valley_count != m - 1)
          fprintf(stderr, "chain of %zu (seed %u), knots %s: %zu valleys, worst via error %.3f s, "
                  "R^2 %.4f\n", m, seed, mode ? "auto" : "none", s.valley_count, worst_via,
                  r_squared);
        CHECK(worst_via <= 0.02);
        CHECK(r_squared >= bar);
        CHECK(r.end_point_error_m <= 1e-9);
        CHECK(r.segment_count == m && r.via_count == m - 1);
        intomo_fit_report_destroy(&r);
        intomo_trajectory_destroy(&t);
      }
      intomo_segmentation_destroy(&s);
      intomo_contour_destroy(&c);
      intomo_trajectory_destroy(&truth);
      free(feature);
    }
  }
}

/* An iteration budget too small to converge: the fit still returns a
 * trajectory that ends at the target, and says it stopped early. */
static void test_budget(void) {
  intomo_trajectory truth;
  chain_make(6, 4242u, 0.25, 0.6, &truth);
  const double T = intomo_trajectory_duration_s(&truth);
  size_t n = (size_t)floor(T / HOP_S + 1e-9) + 1;
  double *feature = malloc(n * sizeof(double));
  for (size_t j = 0; j < n; j++) feature[j] = 1.0 + chain_speed_at(&truth, fmin(j * HOP_S, T));
  intomo_contour c;
  make_contour(feature, n, &c);
  double via[5];
  for (int i = 0; i < 5; i++) via[i] = truth.knots[i + 1].time_s;
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  e.start_velocity_m_per_s[0] = 0.3; /* sideways: the 3-D stage has work to do */
  intomo_fit_options o = {0};
  o.max_iterations = 1;
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, via, 5, &o, &t, &r, NULL), INTOMO_OK);
  CHECK(!r.converged);
  CHECK_CONTAINS(r.termination, "NO_CONVERGENCE");
  CHECK(r.end_point_error_m <= 1e-9);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
  intomo_trajectory_destroy(&truth);
  free(feature);
}

/* R^2 of the fit's speed against a clean target (per HOP_S frame of the
 * voice, after the lead-in), the target scaled to the same area. */
static double speed_r_squared(const intomo_trajectory *t, const intomo_fit_report *r,
                              const double *clean, size_t n) {
  double area_hand = 0.0, area_clean = 0.0;
  double *hand = malloc(n * sizeof(double));
  for (size_t j = 0; j < n; j++) {
    intomo_trajectory_sample at;
    intomo_trajectory_eval(t, r->lead_in_s + (double)j * HOP_S, &at);
    hand[j] = sqrt(at.velocity_m_per_s[0] * at.velocity_m_per_s[0] +
                   at.velocity_m_per_s[1] * at.velocity_m_per_s[1] +
                   at.velocity_m_per_s[2] * at.velocity_m_per_s[2]);
    area_hand += hand[j];
    area_clean += clean[j];
  }
  double mean = 0.0, residual = 0.0, total = 0.0;
  for (size_t j = 0; j < n; j++) mean += clean[j] * area_hand / area_clean / (double)n;
  for (size_t j = 0; j < n; j++) {
    const double want = clean[j] * area_hand / area_clean;
    residual += (want - hand[j]) * (want - hand[j]);
    total += (want - mean) * (want - mean);
  }
  free(hand);
  return 1.0 - residual / total;
}

/* A smooth step from 0 to 1 between a and b. */
static double smooth_step(double t, double a, double b) {
  if (t <= a) return 0.0;
  if (t >= b) return 1.0;
  const double u = (t - a) / (b - a);
  return u * u * (3.0 - 2.0 * u);
}

/* The knots: start, shape knots at most knot_spacing_s apart, the via-point,
 * end; N per segment with INTOMO_KNOTS_COUNT; the report's kinds match the
 * trajectory's knots. */
static void test_knot_plan(void) {
  intomo_contour c;
  make_two_reaches(&c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  const double via[1] = {0.6};
  intomo_fit_options o = {0};
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, &o, &t, &r, NULL), INTOMO_OK);
  CHECK(r.knot_count == t.knot_count && r.knots != NULL);
  CHECK(r.segment_count == 2 && r.via_count == 1);
  /* The voice starts and ends at rest: no lead. */
  CHECK(r.lead_in_s == 0.0 && r.lead_out_s == 0.0);
  /* ceil(0.6 / 0.08) - 1 = 7 and ceil(1.0 / 0.08) - 1 = 12 shape knots. */
  CHECK(r.shape_knot_count == 19 && t.knot_count == 22);
  double widest = 0.0;
  size_t vias = 0;
  for (size_t i = 0; r.knots && i < r.knot_count; i++) {
    CHECK(r.knots[i].time_s == t.knots[i].time_s);
    if (i > 0) widest = fmax(widest, t.knots[i].time_s - t.knots[i - 1].time_s);
    if (r.knots[i].kind == INTOMO_KNOT_VIA) {
      vias++;
      CHECK_NEAR(t.knots[i].time_s, 0.6, 1e-12);
    }
  }
  CHECK(vias == 1 && widest <= 0.08 + 1e-12);
  CHECK(r.knots && r.knots[0].kind == INTOMO_KNOT_START && r.knots[21].kind == INTOMO_KNOT_END);
  CHECK(r.segments && r.segments[0].end_s == 0.6 && r.segments[1].start_s == 0.6 &&
        r.segments[1].end_s == r.duration_s);
  CHECK(r.r_squared >= 0.99);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.knots = INTOMO_KNOTS_COUNT;
  o.knots_per_segment = 3;
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, &o, &t, &r, NULL), INTOMO_OK);
  CHECK(r.shape_knot_count == 6 && t.knot_count == 9);
  CHECK(t.knots[2].time_s > 0.29 && t.knots[2].time_s < 0.31); /* 0.6 / 4 * 2 */
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.knots_per_segment = 0;
  intomo_error err;
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, &o, &t, &r, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "knots per segment");
  intomo_contour_destroy(&c);
}

/* A flat-topped accent (a Fujisaki accent command): one quintic is a bell,
 * shape knots follow the plateau. */
static void test_plateau(void) {
  enum { N = 121 };
  double feature[N];
  for (int i = 0; i < N; i++) {
    double time = i * HOP_S;
    feature[i] = 0.3 + 6.0 * smooth_step(time, 0.1, 0.3) * (1.0 - smooth_step(time, 0.9, 1.1));
  }
  intomo_contour c;
  make_contour(feature, N, &c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_fit_options none = {0}, shaped = {0};
  none.knots = INTOMO_KNOTS_NONE;
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &none, &t, &r, NULL), INTOMO_OK);
  const double bell = r.r_squared;
  CHECK(bell < 0.9);
  CHECK(r.iterations <= 2); /* nothing is free: the bell is fixed */
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &shaped, &t, &r, NULL), INTOMO_OK);
  CHECK(r.r_squared >= 0.97);
  CHECK(speed_r_squared(&t, &r, feature, N) >= 0.97);
  fprintf(stderr, "plateau: R^2 %.3f with one quintic, %.3f with shape knots\n", bell,
          r.r_squared);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
}

/* A voice that starts at its peak and falls: the hand starts before it (a
 * lead-in of the whole 0.3 s), the sync is kept, and the fit follows; without
 * the lead it cannot. */
static void test_lead(void) {
  enum { N = 101 };
  double feature[N];
  for (int i = 0; i < N; i++) feature[i] = 6.0 * (1.0 - smooth_step(i * HOP_S, 0.0, 0.9)) + 0.1;
  intomo_contour c;
  make_contour(feature, N, &c);
  c.time_s[0] = 0.25; /* the voice starts 0.25 s into the file */
  for (int i = 1; i < N; i++) c.time_s[i] = 0.25 + i * HOP_S;
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_fit_options o = {0};
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, NULL), INTOMO_OK);
  CHECK_NEAR(r.lead_in_s, 0.3, 1e-12);
  CHECK(r.lead_out_s == 0.0);
  CHECK_NEAR(r.duration_s, 1.3, 1e-12);
  CHECK_NEAR(r.active_start_s, 0.25 - 0.3, 1e-12);
  CHECK(r.knots && r.knots[1].kind == INTOMO_KNOT_ONSET && r.knots[1].time_s == 0.3);
  CHECK(r.r_squared >= 0.95);
  /* At the onset the hand already moves at about the voice's speed. */
  intomo_trajectory_sample at;
  intomo_trajectory_eval(&t, r.lead_in_s, &at);
  const double onset_speed = sqrt(at.velocity_m_per_s[0] * at.velocity_m_per_s[0] +
                                  at.velocity_m_per_s[1] * at.velocity_m_per_s[1] +
                                  at.velocity_m_per_s[2] * at.velocity_m_per_s[2]);
  CHECK(onset_speed > 0.8 * r.k_m_per_s * feature[0]);
  /* The target speed at motion time t is the voice's at audio time
   * active_start_s + t: 0 in the lead, P's first frame at the onset. */
  CHECK(intomo_fit_target_speed(&c, &r, 0.1) == 0.0);
  CHECK_NEAR(intomo_fit_target_speed(&c, &r, 0.3), r.k_m_per_s * feature[0], 1e-9);
  const double with_lead = r.r_squared;
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.lead = INTOMO_LEAD_FIXED; /* 0 and 0: none */
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, NULL), INTOMO_OK);
  CHECK(r.lead_in_s == 0.0 && r.duration_s == 1.0);
  CHECK(r.r_squared < with_lead - 0.1);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  o.lead_in_s = 0.2;
  o.lead_out_s = 0.1;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &o, &t, &r, NULL), INTOMO_OK);
  CHECK(r.lead_in_s == 0.2 && r.lead_out_s == 0.1);
  CHECK(r.knots && r.knots[r.knot_count - 2].kind == INTOMO_KNOT_OFFSET);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  /* One quintic (--knots none): no lead by default, the paper's model. */
  intomo_fit_options none = {0};
  none.knots = INTOMO_KNOTS_NONE;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &none, &t, &r, NULL), INTOMO_OK);
  CHECK(r.lead_in_s == 0.0 && r.lead_out_s == 0.0 && t.knot_count == 2);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  /* A start velocity: the hand is moving already, no lead-in. */
  e.start_velocity_m_per_s[2] = 0.3;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, NULL, &t, &r, NULL), INTOMO_OK);
  CHECK(r.lead_in_s == 0.0);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
}

/* The dimensionless jerk of one rest-to-rest minimum-jerk reach is 720. */
static void test_dimensionless_jerk(void) {
  intomo_contour c;
  make_one_reach(&c);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_fit_options none = {0};
  none.knots = INTOMO_KNOTS_NONE;
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, &none, &t, &r, NULL), INTOMO_OK);
  CHECK_NEAR(r.dimensionless_jerk, 720.0, 720.0 * 1e-9);
  CHECK_NEAR(r.jerk_integral_m2_per_s5,
             720.0 * r.straight_distance_m * r.straight_distance_m / pow(1.2, 5.0), 1e-9);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  /* With shape knots the bell is still a bell: hardly more jerk. */
  CHECK_STATUS(intomo_fit(&c, &e, NULL, 0, NULL, &t, &r, NULL), INTOMO_OK);
  CHECK(r.dimensionless_jerk >= 720.0 * (1.0 - 1e-6) && r.dimensionless_jerk < 1.1 * 720.0);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_contour_destroy(&c);
}

/* A voice with vibrato and jitter on two accents: the shape knots follow the
 * intonation without the tremble, so the motion has at most half the jerk of a
 * chain with a knot every 100 ms, and follows the clean intonation better. */
static void test_natural(void) {
  enum { N = 201 };
  double clean[N], voice[N];
  unsigned state = 12345u;
  for (int i = 0; i < N; i++) {
    const double time = i * HOP_S;
    clean[i] = 0.5 + 5.0 * smooth_step(time, 0.1, 0.35) * (1.0 - smooth_step(time, 0.7, 0.9)) +
               4.0 * smooth_step(time, 1.0, 1.2) * (1.0 - smooth_step(time, 1.6, 1.9));
    voice[i] = clean[i] + 0.3 * sin(2.0 * M_PI * 5.5 * time) + chain_uniform(&state, -0.15, 0.15);
    if (voice[i] < 0.0) voice[i] = 0.0;
  }
  intomo_contour c;
  make_contour(voice, N, &c);
  intomo_segmentation s;
  CHECK_STATUS(intomo_segment_find(&c, NULL, &s, NULL), INTOMO_OK);
  CHECK(s.peak_count == 2);
  double via[1] = {0.95};
  if (s.valley_count == 1) intomo_segment_via_times(&s, &c, 1.0, via);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_trajectory t;
  intomo_fit_report r;
  CHECK_STATUS(intomo_fit(&c, &e, via, 1, NULL, &t, &r, NULL), INTOMO_OK);
  const double jerk = r.dimensionless_jerk, fidelity = speed_r_squared(&t, &r, clean, N);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  double grid[19];
  for (int i = 0; i < 19; i++) grid[i] = 0.1 * (i + 1);
  intomo_fit_options none = {0};
  none.knots = INTOMO_KNOTS_NONE;
  CHECK_STATUS(intomo_fit(&c, &e, grid, 19, &none, &t, &r, NULL), INTOMO_OK);
  const double chain_jerk = r.dimensionless_jerk, chain_fidelity = speed_r_squared(&t, &r, clean, N);
  fprintf(stderr, "natural: jerk %.4g (chain every 100 ms %.4g), R^2 against the clean "
          "intonation %.3f (chain %.3f)\n", jerk, chain_jerk, fidelity, chain_fidelity);
  CHECK(jerk <= 0.5 * chain_jerk);
  CHECK(fidelity >= 0.95 && fidelity >= chain_fidelity);
  intomo_fit_report_destroy(&r);
  intomo_trajectory_destroy(&t);
  intomo_segmentation_destroy(&s);
  intomo_contour_destroy(&c);
}

/* The fit of a straight reach that passes through a body (a ball given as
 * points on its surface, the way a character's skinned vertices are), moved
 * by 1e-6 m. */
typedef struct around_ball {
  intomo_trajectory trajectory;
  intomo_fit_report report;
} around_ball;

enum { BALL_POINTS = 400 };
static const double BALL_CENTRE_M[3] = {0.2, 0.01, 0.0}, BALL_RADIUS_M = 0.06,
                    BALL_CLEARANCE_M = 0.02;

static void fit_around_ball(const intomo_contour *c, double target_shift_m, around_ball *out) {
  static intomo_fit_obstacle points[BALL_POINTS];
  for (int i = 0; i < BALL_POINTS; i++) { /* a Fibonacci sphere: evenly spread */
    const double z = 1.0 - (2.0 * i + 1.0) / BALL_POINTS, r = sqrt(1.0 - z * z);
    const double angle = M_PI * (3.0 - sqrt(5.0)) * i;
    const double unit[3] = {r * cos(angle), r * sin(angle), z};
    for (int d = 0; d < 3; d++)
      points[i].a_m[d] = points[i].b_m[d] = BALL_CENTRE_M[d] + BALL_RADIUS_M * unit[d];
    points[i].radius_m = 0.0;
  }
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  for (int d = 0; d < 3; d++) {
    e.start_m[d] = 0.0;
    e.target_m[d] = (d == 0 ? 0.4 : 0.0) + target_shift_m;
  }
  intomo_fit_options o = {0};
  o.obstacles = points;
  o.obstacle_count = BALL_POINTS;
  o.clearance_m = BALL_CLEARANCE_M;
  o.reach_centre_m[1] = 0.3; /* a shoulder above, out of the way */
  o.reach_m = 0.8;
  CHECK_STATUS(intomo_fit(c, &e, NULL, 0, &o, &out->trajectory, &out->report, NULL), INTOMO_OK);
}

/* A reach whose straight line passes through the body goes round it: the
 * path keeps the clearance from the body's points and stays outside it (a
 * path pushed away from the nearest points where the line is inside would
 * go further in), the speed still follows the voice, and the path is
 * continuous in the target: moved by 1e-6 m, the path moves by far less
 * than a millimetre. */
static void test_around_body(void) {
  enum { N = 181 };
  double feature[N];
  for (int i = 0; i < N; i++) {
    const double time = i * HOP_S;
    feature[i] = 0.3 + 5.0 * smooth_step(time, 0.1, 0.35) * (1.0 - smooth_step(time, 0.6, 0.8)) +
                 3.0 * smooth_step(time, 0.9, 1.1) * (1.0 - smooth_step(time, 1.4, 1.7));
  }
  intomo_contour c;
  make_contour(feature, N, &c);
  around_ball fits[2];
  fit_around_ball(&c, 0.0, &fits[0]);
  fit_around_ball(&c, 1e-6, &fits[1]);
  double nearest = INFINITY, innermost = INFINITY, moved = 0.0;
  const double duration = fits[0].report.duration_s;
  for (int k = 0; k <= 400; k++) {
    intomo_trajectory_sample at[2];
    for (int f = 0; f < 2; f++) intomo_trajectory_eval(&fits[f].trajectory, duration * k / 400.0, &at[f]);
    moved = fmax(moved, distance(at[0].position_m, at[1].position_m));
    innermost = fmin(innermost, distance(at[0].position_m, BALL_CENTRE_M));
    for (int i = 0; i < BALL_POINTS; i++) {
      const double z = 1.0 - (2.0 * i + 1.0) / BALL_POINTS, r = sqrt(1.0 - z * z);
      const double angle = M_PI * (3.0 - sqrt(5.0)) * i;
      const double point[3] = {BALL_CENTRE_M[0] + BALL_RADIUS_M * r * cos(angle),
                               BALL_CENTRE_M[1] + BALL_RADIUS_M * r * sin(angle),
                               BALL_CENTRE_M[2] + BALL_RADIUS_M * z};
      nearest = fmin(nearest, distance(at[0].position_m, point));
    }
  }
  fprintf(stderr, "around a body: nearest point %.4f m (clearance %.2f), innermost %.4f m from "
          "the centre (radius %.2f), R^2 %.4f, path moved %.2e m by a 1e-6 m target change\n",
          nearest, BALL_CLEARANCE_M, innermost, BALL_RADIUS_M, fits[0].report.r_squared, moved);
  CHECK(nearest >= 0.9 * BALL_CLEARANCE_M);
  CHECK(innermost >= BALL_RADIUS_M + 0.9 * BALL_CLEARANCE_M);
  CHECK(fits[0].report.r_squared >= 0.95);
  CHECK(moved < 1e-4);
  for (int f = 0; f < 2; f++) {
    intomo_fit_report_destroy(&fits[f].report);
    intomo_trajectory_destroy(&fits[f].trajectory);
  }
  intomo_contour_destroy(&c);
}

int main(void) {
  test_around_body();
  test_knot_plan();
  test_plateau();
  test_lead();
  test_dimensionless_jerk();
  test_natural();
  test_budget();
  test_chains();
  test_recovers_minimum_jerk();
  test_free_end();
  test_two_segments();
  test_k_modes();
  test_invalid();
  return check_summary("fit");
}
