/* intomo — stage 4: fit a chain of minimum-jerk segments to a contour.
 *
 * This side prepares the problem (the lead-in and lead-out, the knots: start,
 * via-points, shape knots, end; motion-time samples, k, the per-piece jerk
 * weights, the initial guess from the contour's cumulative area) and measures
 * the result; src/motion/fit_ceres.cc solves it. */
#include "intomo/motion/fit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/options.h"
#include "core/stats.h"
#include "motion/fit_ceres.h"

static const double DEFAULT_JERK_WEIGHT = 1e-5;       /* with INTOMO_KNOTS_NONE */
static const double DEFAULT_SHAPE_JERK_WEIGHT = 1e-6; /* with shape knots */
static const double DEFAULT_SPEED_EPSILON_M_PER_S = 1e-4;
static const int DEFAULT_MAX_ITERATIONS = 200;
static const double DEFAULT_MAX_SOLVE_TIME_S = 10.0;
static const double MIN_DISTANCE_M = 1e-4;
static const double MAX_DISTANCE_M = 100.0;
static const double MAX_DURATION_S = 3600.0;
static const double DEFAULT_KNOT_SPACING_S = 0.08;
static const double DEFAULT_MAX_LEAD_S = 0.3;
static const double MAX_LEAD_S = 10.0;
/* Auto lead: none when the voice begins (ends) below LEAD_FROM of its high
 * level (the 95th percentile of P), the whole max_lead_s from LEAD_FULL up. */
static const double LEAD_FROM = 0.10;
static const double LEAD_FULL = 0.60;
static const double HIGH_LEVEL_PERCENTILE = 95.0;
/* Frames averaged for the level at the voice's onset and offset. */
enum { EDGE_LEVEL_FRAMES = 3 };
/* Knots are at least this many contour hops apart. */
enum { MIN_KNOT_GAP_HOPS = 2, MIN_SHAPE_GAP_HOPS = 4 };
enum { MAX_KNOTS_PER_SEGMENT = 1000 };
static const size_t MAX_KNOTS = 2000000;
/* With shape knots every piece's jerk integral is weighted by jerk_weight
 * times this (seconds^4: the prior's time scale is jerk_weight^(1/4) s). */
static const double SHAPE_JERK_REFERENCE_S4 = 1.0;
enum { REPORT_STEPS_PER_SEGMENT_MIN = 200 };
/* The report samples each piece at least this often per contour frame, with
 * at least and at most so many steps. */
static const double REPORT_SAMPLES_PER_FRAME = 2.0;
enum { REPORT_STEPS_PER_PIECE_MIN = 16, REPORT_STEPS_PER_PIECE_MAX = 100000 };

void intomo_fit_endpoints_default(intomo_fit_endpoints *out) {
  /* Origin on the floor below the middle of the seat, +Y up, facing +Z; the
   * right hand is on the -X side. The hand rests on a 76 cm table 25 cm in
   * front of the body and reaches a cup 30 cm further ahead and 6 cm higher
   * (its handle height). */
  static const intomo_fit_endpoints defaults = {
      {-0.20, 0.76, 0.25}, {-0.20, 0.82, 0.55}, {0.0, 0.0, 0.0}};
  *out = defaults;
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static int finite3(const double v[3]) {
  return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

void intomo_fit_options_resolve(const intomo_fit_options *given, intomo_fit_options *out) {
  intomo_fit_options o = given ? *given : (intomo_fit_options){0};
  const intomo_option_default defaults[] = {
      {&o.jerk_weight,
       o.knots == INTOMO_KNOTS_NONE ? DEFAULT_JERK_WEIGHT : DEFAULT_SHAPE_JERK_WEIGHT},
      {&o.speed_epsilon_m_per_s, DEFAULT_SPEED_EPSILON_M_PER_S},
      {&o.max_solve_time_s, DEFAULT_MAX_SOLVE_TIME_S}, {&o.knot_spacing_s, DEFAULT_KNOT_SPACING_S},
      {&o.max_lead_s, DEFAULT_MAX_LEAD_S}};
  intomo_options_fill_defaults(defaults, sizeof defaults / sizeof defaults[0]);
  if (o.max_iterations == 0) o.max_iterations = DEFAULT_MAX_ITERATIONS;
  *out = o;
}

intomo_status intomo_fit_endpoints_check(const intomo_fit_endpoints *e, intomo_error *err) {
  if (!e) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no endpoints given");
  if (!finite3(e->start_m) || !finite3(e->target_m) || !finite3(e->start_velocity_m_per_s))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: start, target and start velocity must be finite");
  double delta[3] = {e->target_m[0] - e->start_m[0], e->target_m[1] - e->start_m[1],
                     e->target_m[2] - e->start_m[2]};
  double distance = norm3(delta);
  if (distance < MIN_DISTANCE_M)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: the target is the start (%.3g m apart); nothing to reach",
                            distance);
  if (distance > MAX_DISTANCE_M)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: the target is %.4g m from the start, beyond %g m", distance,
                            MAX_DISTANCE_M);
  return INTOMO_OK;
}

static intomo_status check_inputs(const intomo_contour *c, const intomo_fit_endpoints *e,
                                  const intomo_fit_options *o, intomo_error *err) {
  if (!c || !c->feature || !c->time_s || !c->weight || c->frame_count < 2 || !(c->hop_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no contour given");
  if (c->active_first >= c->active_last || c->active_last >= c->frame_count)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: the contour's active region is shorter than two frames");
  const intomo_status endpoints = intomo_fit_endpoints_check(e, err);
  if (endpoints != INTOMO_OK) return endpoints;
  if (o->end_condition != INTOMO_END_REST && o->end_condition != INTOMO_END_FREE)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: unknown end condition");
  if (o->k_mode != INTOMO_K_AREA && o->k_mode != INTOMO_K_FREE && o->k_mode != INTOMO_K_FIXED)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: unknown k mode");
  if (o->k_mode == INTOMO_K_FIXED && !(isfinite(o->k_value) && o->k_value > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: k %g must be a positive number", o->k_value);
  if (!(isfinite(o->duration_s) && o->duration_s >= 0.0 && o->duration_s <= MAX_DURATION_S) ||
      (o->duration_s != 0.0 && o->duration_s < 0.02))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: duration %g s is outside 0.02 .. %g s", o->duration_s,
                            MAX_DURATION_S);
  if (!(isfinite(o->jerk_weight) && o->jerk_weight > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: jerk weight %g must be positive", o->jerk_weight);
  if (!(isfinite(o->speed_epsilon_m_per_s) && o->speed_epsilon_m_per_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: speed epsilon must be positive");
  if (o->knots != INTOMO_KNOTS_AUTO && o->knots != INTOMO_KNOTS_NONE &&
      o->knots != INTOMO_KNOTS_COUNT)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: unknown knot mode");
  if (o->knots == INTOMO_KNOTS_COUNT &&
      !(o->knots_per_segment >= 1 && o->knots_per_segment <= MAX_KNOTS_PER_SEGMENT))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: %d knots per segment is outside 1 .. %d", o->knots_per_segment,
                            MAX_KNOTS_PER_SEGMENT);
  if (!(isfinite(o->knot_spacing_s) && o->knot_spacing_s >= 0.01 && o->knot_spacing_s <= 60.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: knot spacing %g s is outside 0.01 .. 60 s", o->knot_spacing_s);
  if (o->lead != INTOMO_LEAD_AUTO && o->lead != INTOMO_LEAD_FIXED)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: unknown lead mode");
  if (!(isfinite(o->lead_in_s) && o->lead_in_s >= 0.0 && o->lead_in_s <= MAX_LEAD_S) ||
      !(isfinite(o->lead_out_s) && o->lead_out_s >= 0.0 && o->lead_out_s <= MAX_LEAD_S) ||
      !(isfinite(o->max_lead_s) && o->max_lead_s >= 0.0 && o->max_lead_s <= MAX_LEAD_S))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: a lead of %g, %g s (at most %g s) is outside 0 .. %g s",
                            o->lead_in_s, o->lead_out_s, o->max_lead_s, MAX_LEAD_S);
  if (o->max_iterations < 1 || !(o->max_solve_time_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: iteration and time budgets must be positive");
  for (size_t i = c->active_first; i <= c->active_last; i++) {
    if (!isfinite(c->feature[i]) || c->feature[i] < 0.0 || !isfinite(c->weight[i]) ||
        c->weight[i] < 0.0)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "fit: contour frame %zu is not a finite value >= 0", i);
  }
  return INTOMO_OK;
}

/* Motion-time samples of the active region. */
typedef struct fit_samples {
  size_t count;
  double *time_s, *feature, *weight_s, *cumulative_area;
} fit_samples;

static void samples_destroy(fit_samples *s) {
  free(s->time_s);
  free(s->feature);
  free(s->weight_s);
  free(s->cumulative_area);
  memset(s, 0, sizeof *s);
}

static intomo_status samples_create(const intomo_contour *c, double motion_per_audio,
                                    fit_samples *s, intomo_error *err) {
  memset(s, 0, sizeof *s);
  s->count = c->active_last - c->active_first + 1;
  s->time_s = malloc(s->count * sizeof(double));
  s->feature = malloc(s->count * sizeof(double));
  s->weight_s = malloc(s->count * sizeof(double));
  s->cumulative_area = malloc(s->count * sizeof(double));
  if (!s->time_s || !s->feature || !s->weight_s || !s->cumulative_area) {
    samples_destroy(s);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  }
  const double dt = c->hop_s * motion_per_audio;
  for (size_t j = 0; j < s->count; j++) {
    size_t f = c->active_first + j;
    s->time_s[j] = (double)j * dt;
    s->feature[j] = c->feature[f];
    double trapezoid = (j == 0 || j + 1 == s->count) ? 0.5 : 1.0;
    s->weight_s[j] = c->weight[f] * dt * trapezoid;
    s->cumulative_area[j] =
        j == 0 ? 0.0 : s->cumulative_area[j - 1] + 0.5 * dt * (s->feature[j - 1] + s->feature[j]);
  }
  s->time_s[s->count - 1] = (double)(s->count - 1) * dt; /* exact end */
  return INTOMO_OK;
}

/* Linear interpolation of values[] on the uniform sample grid, at voice time
 * voice_time_s (0 at the voiced onset). */
static double sample_at(const fit_samples *s, const double *values, double voice_time_s) {
  const double duration = s->time_s[s->count - 1] - s->time_s[0];
  const double t0 = voice_time_s;
  if (t0 <= 0.0) return values[0];
  if (t0 >= duration) return values[s->count - 1];
  double position = t0 / duration * (double)(s->count - 1);
  size_t i = (size_t)floor(position);
  if (i + 1 >= s->count) return values[s->count - 1];
  double t = position - (double)i;
  return values[i] * (1.0 - t) + values[i + 1] * t;
}

static double feature_slope_at(const fit_samples *s, double voice_time_s) {
  const double duration = s->time_s[s->count - 1] - s->time_s[0];
  const double dt = duration / (double)(s->count - 1);
  double before = sample_at(s, s->feature, voice_time_s - dt);
  double after = sample_at(s, s->feature, voice_time_s + dt);
  double span = fmin(voice_time_s + dt, duration) - fmax(voice_time_s - dt, 0.0);
  return span > 0.0 ? (after - before) / span : 0.0;
}

static intomo_status check_via_times(const double *via, size_t via_count, double duration_s,
                                     double min_gap_s, intomo_error *err) {
  if (via_count > 0 && !via)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: via-point times missing");
  double previous = 0.0;
  for (size_t i = 0; i < via_count; i++) {
    if (!isfinite(via[i]) || via[i] - previous < min_gap_s)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "fit: via-point time %g s must be at least %g s after %g s", via[i],
                              min_gap_s, previous);
    previous = via[i];
  }
  if (via_count > 0 && duration_s - previous < min_gap_s)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: via-point time %g s must be at least %g s before the end (%g s)",
                            previous, min_gap_s, duration_s);
  return INTOMO_OK;
}

const char *intomo_knot_kind_name(intomo_knot_kind kind) {
  switch (kind) {
    case INTOMO_KNOT_START: return "start";
    case INTOMO_KNOT_ONSET: return "onset";
    case INTOMO_KNOT_VIA: return "via";
    case INTOMO_KNOT_SHAPE: return "shape";
    case INTOMO_KNOT_OFFSET: return "offset";
    case INTOMO_KNOT_END: return "end";
  }
  return NULL;
}

void intomo_fit_report_destroy(intomo_fit_report *report) {
  if (!report) return;
  free(report->segments);
  free(report->knots);
  memset(report, 0, sizeof *report);
}

double intomo_fit_time_scale(const intomo_contour *contour, const intomo_fit_options *options) {
  if (!contour || !(contour->hop_s > 0.0) || contour->active_last <= contour->active_first)
    return 1.0;
  const double active_s = (double)(contour->active_last - contour->active_first) * contour->hop_s;
  return options && options->duration_s > 0.0 ? options->duration_s / active_s : 1.0;
}

/* The level P reaches often (its 95th percentile over the weighted samples),
 * against which the voice's onset and offset count as high or low. */
static intomo_status high_level(const fit_samples *s, double *out, intomo_error *err) {
  double *sorted = malloc(s->count * sizeof(double));
  if (!sorted) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  size_t n = 0;
  for (size_t j = 0; j < s->count; j++)
    if (s->weight_s[j] > 0.0) sorted[n++] = s->feature[j];
  double level = 0.0;
  if (n > 0) {
    qsort(sorted, n, sizeof(double), intomo_compare_doubles);
    level = sorted[(size_t)floor(HIGH_LEVEL_PERCENTILE / 100.0 * (double)(n - 1))];
  }
  free(sorted);
  *out = level;
  return INTOMO_OK;
}

/* P at the voiced onset (at_end 0) or offset (1): the mean of its first
 * (last) few frames. */
static double edge_level(const fit_samples *s, int at_end) {
  const size_t n = s->count < EDGE_LEVEL_FRAMES ? s->count : EDGE_LEVEL_FRAMES;
  double sum = 0.0;
  for (size_t j = 0; j < n; j++) sum += s->feature[at_end ? s->count - 1 - j : j];
  return sum / (double)n;
}

/* How much lead an edge at level `edge` needs, out of max_lead_s. */
static double auto_lead_s(double edge, double high, double max_lead_s) {
  if (!(high > 0.0)) return 0.0;
  double share = (edge / high - LEAD_FROM) / (LEAD_FULL - LEAD_FROM);
  share = share < 0.0 ? 0.0 : share > 1.0 ? 1.0 : share;
  return max_lead_s * share;
}

static int along_line(const double v[3], const double delta[3]) {
  const double cross[3] = {v[1] * delta[2] - v[2] * delta[1], v[2] * delta[0] - v[0] * delta[2],
                           v[0] * delta[1] - v[1] * delta[0]};
  return norm3(cross) <= 1e-12 * norm3(v) * norm3(delta);
}

/* The knots of the motion: times (motion seconds) and kinds. */
typedef struct knot_plan {
  size_t count;
  double *time_s;
  intomo_knot_kind *kind;
} knot_plan;

static void plan_destroy(knot_plan *p) {
  free(p->time_s);
  free(p->kind);
  memset(p, 0, sizeof *p);
}

/* Shape knots inside a voiced stretch of h seconds between two boundary
 * knots, at least min_gap_s apart. */
static size_t shape_knots_in(const intomo_fit_options *o, double h, double min_gap_s) {
  size_t wanted = 0;
  if (o->knots == INTOMO_KNOTS_COUNT) wanted = (size_t)o->knots_per_segment;
  else if (o->knots == INTOMO_KNOTS_AUTO) wanted = (size_t)fmax(0.0, ceil(h / o->knot_spacing_s - 1e-9) - 1.0);
  const double room = floor(h / min_gap_s + 1e-9) - 1.0;
  const size_t fit = room > 0.0 ? (size_t)fmin(room, (double)MAX_KNOTS) : 0;
  return wanted < fit ? wanted : fit;
}

/* Start, onset (after a lead-in), via-points and shape knots, offset (before
 * a lead-out), end. via times count from the onset. */
static intomo_status plan_knots(const intomo_fit_options *o, const double *via, size_t via_count,
                                double voice_s, double lead_in_s, double lead_out_s,
                                double shape_gap_s, knot_plan *plan, intomo_error *err) {
  memset(plan, 0, sizeof *plan);
  size_t count = 2 + (lead_in_s > 0.0) + (lead_out_s > 0.0) + via_count;
  for (size_t i = 0; i <= via_count; i++) {
    const double a = i == 0 ? 0.0 : via[i - 1], b = i == via_count ? voice_s : via[i];
    count += shape_knots_in(o, b - a, shape_gap_s);
    if (count > MAX_KNOTS)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "fit: more than %zu knots; give --knots none or a wider spacing",
                              MAX_KNOTS);
  }
  plan->time_s = malloc(count * sizeof(double));
  plan->kind = malloc(count * sizeof(intomo_knot_kind));
  if (!plan->time_s || !plan->kind) {
    plan_destroy(plan);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory for %zu knots", count);
  }
  size_t n = 0;
  plan->time_s[n] = 0.0;
  plan->kind[n++] = INTOMO_KNOT_START;
  if (lead_in_s > 0.0) {
    plan->time_s[n] = lead_in_s;
    plan->kind[n++] = INTOMO_KNOT_ONSET;
  }
  for (size_t i = 0; i <= via_count; i++) {
    const double a = i == 0 ? 0.0 : via[i - 1], b = i == via_count ? voice_s : via[i];
    const size_t shapes = shape_knots_in(o, b - a, shape_gap_s);
    for (size_t q = 1; q <= shapes; q++) {
      plan->time_s[n] = lead_in_s + a + (b - a) * (double)q / (double)(shapes + 1);
      plan->kind[n++] = INTOMO_KNOT_SHAPE;
    }
    if (i < via_count) {
      plan->time_s[n] = lead_in_s + b;
      plan->kind[n++] = INTOMO_KNOT_VIA;
    }
  }
  if (lead_out_s > 0.0) {
    plan->time_s[n] = lead_in_s + voice_s;
    plan->kind[n++] = INTOMO_KNOT_OFFSET;
  }
  plan->time_s[n] = lead_in_s + voice_s + lead_out_s;
  plan->kind[n++] = INTOMO_KNOT_END;
  plan->count = n;
  return INTOMO_OK;
}

/* The nominal target over the whole motion, for the initial guess and k: P
 * over the voice, and in a lead a ramp between rest and the voice's edge
 * level. Returns P at motion time t and sets *area to its integral up to t
 * and *slope to its rate. */
typedef struct nominal_target {
  const fit_samples *samples;
  double lead_in_s, lead_out_s, voice_s;
  double onset_level, offset_level;
} nominal_target;

static double nominal_at(const nominal_target *n, double t, double *area, double *slope) {
  const fit_samples *s = n->samples;
  const double voice_area = s->cumulative_area[s->count - 1];
  const double lead_in_area = 0.5 * n->onset_level * n->lead_in_s;
  if (t < n->lead_in_s) {
    *area = 0.5 * n->onset_level * t * t / n->lead_in_s;
    *slope = n->onset_level / n->lead_in_s;
    return n->onset_level * t / n->lead_in_s;
  }
  const double v = t - n->lead_in_s;
  if (v <= n->voice_s || !(n->lead_out_s > 0.0)) {
    *area = lead_in_area + sample_at(s, s->cumulative_area, v);
    *slope = feature_slope_at(s, v);
    return sample_at(s, s->feature, v);
  }
  const double u = fmin(v - n->voice_s, n->lead_out_s);
  *area = lead_in_area + voice_area + n->offset_level * (u - 0.5 * u * u / n->lead_out_s);
  *slope = -n->offset_level / n->lead_out_s;
  return n->offset_level * (1.0 - u / n->lead_out_s);
}

/* Per segment (from one via-point to the next): when k P and |V| peak. */
static void fill_segments(const fit_samples *s, const intomo_trajectory *t, double k,
                          const intomo_fit_report *r, intomo_fit_segment *segments) {
  size_t segment = 0;
  for (size_t i = 0; i < t->knot_count && segment < r->segment_count; i++) {
    if (i > 0 && r->knots[i].kind != INTOMO_KNOT_VIA && r->knots[i].kind != INTOMO_KNOT_END)
      continue;
    if (i == 0) {
      segments[0].start_s = 0.0;
      continue;
    }
    segments[segment].end_s = t->knots[i].time_s;
    if (segment + 1 < r->segment_count) segments[segment + 1].start_s = t->knots[i].time_s;
    segment++;
  }
  for (size_t i = 0; i < r->segment_count; i++) {
    intomo_fit_segment *g = &segments[i];
    double best = -1.0;
    for (size_t j = 0; j < s->count; j++) {
      if (s->time_s[j] < g->start_s || s->time_s[j] > g->end_s) continue;
      if (k * s->feature[j] > best) {
        best = k * s->feature[j];
        g->peak_target_time_s = s->time_s[j];
      }
    }
    const int steps = REPORT_STEPS_PER_SEGMENT_MIN;
    for (int q = 0; q <= steps; q++) {
      double time = g->start_s + (g->end_s - g->start_s) * q / steps;
      double velocity_m_per_s[3];
      intomo_trajectory_velocity(t, time, velocity_m_per_s);
      double speed = norm3(velocity_m_per_s);
      if (speed > g->peak_speed_m_per_s) {
        g->peak_speed_m_per_s = speed;
        g->peak_speed_time_s = time;
      }
    }
    g->peak_time_error_s = g->peak_speed_time_s - g->peak_target_time_s;
  }
}

/* How well the speed follows k P over the weighted samples: r's rms, R^2
 * and the time of the target's peak. */
static void measure_speed_fit(const fit_samples *s, const intomo_trajectory *t,
                              intomo_fit_report *r) {
  double weight_sum = 0.0, mean = 0.0, peak_target = -1.0;
  for (size_t j = 0; j < s->count; j++) {
    double target = r->k_m_per_s * s->feature[j];
    weight_sum += s->weight_s[j];
    mean += s->weight_s[j] * target;
    if (target > peak_target) {
      peak_target = target;
      r->peak_target_time_s = s->time_s[j];
    }
  }
  mean = weight_sum > 0.0 ? mean / weight_sum : 0.0;
  double residual_sum = 0.0, total_sum = 0.0;
  for (size_t j = 0; j < s->count; j++) {
    double velocity_m_per_s[3];
    intomo_trajectory_velocity(t, s->time_s[j], velocity_m_per_s);
    double target = r->k_m_per_s * s->feature[j];
    double miss = target - norm3(velocity_m_per_s);
    residual_sum += s->weight_s[j] * miss * miss;
    total_sum += s->weight_s[j] * (target - mean) * (target - mean);
  }
  r->rms_m_per_s = weight_sum > 0.0 ? sqrt(residual_sum / weight_sum) : 0.0;
  r->r_squared = total_sum > 0.0 ? 1.0 - residual_sum / total_sum : 0.0;
}

/* Path length, peak speed and peak jerk: every piece sampled at both ends
 * (the jerk peaks at a knot or inside, the speed anywhere) and at least
 * every half frame. */
static void measure_path(const fit_samples *s, const intomo_trajectory *t, intomo_fit_report *r) {
  const double frame_s = s->count > 1 ? (s->time_s[s->count - 1] - s->time_s[0]) /
                                            (double)(s->count - 1)
                                      : r->duration_s;
  for (size_t i = 0; i + 1 < t->knot_count; i++) {
    const double t0 = t->knots[i].time_s, h = t->knots[i + 1].time_s - t0;
    const double wanted = ceil(REPORT_SAMPLES_PER_FRAME * h / frame_s);
    const size_t steps = wanted < REPORT_STEPS_PER_PIECE_MIN ? REPORT_STEPS_PER_PIECE_MIN
                         : wanted > REPORT_STEPS_PER_PIECE_MAX ? REPORT_STEPS_PER_PIECE_MAX
                                                               : (size_t)wanted;
    double previous_speed = 0.0;
    for (size_t q = 0; q <= steps; q++) {
      intomo_trajectory_sample at;
      const double time = q == steps ? t->knots[i + 1].time_s : t0 + h * (double)q / (double)steps;
      intomo_trajectory_eval(t, time, &at);
      const double speed = norm3(at.velocity_m_per_s), jerk = norm3(at.jerk_m_per_s3);
      if (q > 0) r->path_length_m += 0.5 * (speed + previous_speed) * h / (double)steps;
      previous_speed = speed;
      if (speed > r->peak_speed_m_per_s) {
        r->peak_speed_m_per_s = speed;
        r->peak_speed_time_s = time;
      }
      if (jerk > r->peak_jerk_m_per_s3) r->peak_jerk_m_per_s3 = jerk;
    }
  }
}

static intomo_status fill_report(const intomo_contour *c, const intomo_fit_endpoints *e,
                                 const fit_samples *s, const intomo_trajectory *t,
                                 const knot_plan *plan, const intomo_fit_solution *solution,
                                 double motion_per_audio, double lead_in_s, double lead_out_s,
                                 intomo_fit_report *r, intomo_error *err) {
  memset(r, 0, sizeof *r);
  r->knot_count = plan->count;
  r->knots = calloc(plan->count, sizeof *r->knots);
  for (size_t i = 0; i < plan->count; i++) {
    if (plan->kind[i] == INTOMO_KNOT_VIA) r->via_count++;
    if (plan->kind[i] == INTOMO_KNOT_SHAPE) r->shape_knot_count++;
  }
  r->segment_count = r->via_count + 1;
  r->segments = calloc(r->segment_count, sizeof *r->segments);
  if (!r->segments || !r->knots) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t i = 0; i < plan->count; i++) {
    r->knots[i].time_s = t->knots[i].time_s;
    r->knots[i].kind = plan->kind[i];
  }
  fill_segments(s, t, solution->k_m_per_s, r, r->segments);
  r->duration_s = intomo_trajectory_duration_s(t);
  r->lead_in_s = lead_in_s;
  r->lead_out_s = lead_out_s;
  r->audio_per_motion_s = 1.0 / motion_per_audio;
  r->active_start_s = c->time_s[c->active_first] - lead_in_s * r->audio_per_motion_s;
  r->k_m_per_s = solution->k_m_per_s;
  r->iterations = solution->iterations;
  r->solve_time_s = solution->solve_time_s;
  r->converged = solution->converged;
  memcpy(r->termination, solution->termination, sizeof r->termination);
  double delta[3];
  for (int d = 0; d < 3; d++) delta[d] = e->target_m[d] - e->start_m[d];
  r->straight_distance_m = norm3(delta);
  measure_speed_fit(s, t, r);
  measure_path(s, t, r);
  for (size_t i = 0; i + 1 < t->knot_count; i++)
    r->jerk_integral_m2_per_s5 += intomo_trajectory_segment_jerk_integral(t, i);
  r->dimensionless_jerk = r->jerk_integral_m2_per_s5 * pow(r->duration_s, 5.0) /
                          (r->straight_distance_m * r->straight_distance_m);
  intomo_trajectory_sample end;
  intomo_trajectory_eval(t, r->duration_s, &end);
  for (int d = 0; d < 3; d++) delta[d] = end.position_m[d] - e->target_m[d];
  r->end_point_error_m = norm3(delta);
  return INTOMO_OK;
}

/* The lead-in and lead-out (motion seconds) into nominal: as given, or
 * (INTOMO_LEAD_AUTO) from the voice's level at its onset and offset against
 * its high level, none without shape knots, no lead-in from a moving start
 * and no lead-out to a free end, on the contour's hop (hop_s, in motion
 * time) so that the keys land on frames. A lead shorter than min_gap_s is
 * none. */
static intomo_status choose_leads(const intomo_fit_options *o, const fit_samples *s,
                                  int starts_at_rest, double hop_s, double min_gap_s,
                                  nominal_target *nominal, intomo_error *err) {
  double lead_in_s = o->lead_in_s, lead_out_s = o->lead_out_s;
  if (o->lead == INTOMO_LEAD_AUTO) {
    double high = 0.0;
    const intomo_status status = high_level(s, &high, err);
    if (status != INTOMO_OK) return status;
    const int leads = o->knots != INTOMO_KNOTS_NONE;
    lead_in_s =
        leads && starts_at_rest ? auto_lead_s(nominal->onset_level, high, o->max_lead_s) : 0.0;
    lead_out_s = leads && o->end_condition == INTOMO_END_REST
                     ? auto_lead_s(nominal->offset_level, high, o->max_lead_s)
                     : 0.0;
    lead_in_s = hop_s * round(lead_in_s / hop_s);
    lead_out_s = hop_s * round(lead_out_s / hop_s);
  }
  if (lead_in_s < min_gap_s) lead_in_s = 0.0;
  if (lead_out_s < min_gap_s) lead_out_s = 0.0;
  nominal->lead_in_s = lead_in_s;
  nominal->lead_out_s = lead_out_s;
  return INTOMO_OK;
}

/* The solver's starting point: knots at the planned times, along the line
 * from start to target (delta, distance) at the nominal target's
 * cumulative-area fractions, velocity k P and acceleration k P' along the
 * direction of travel; the start's state and the target exactly as given,
 * and at rest at the end unless the end is free. */
static void initial_guess(const knot_plan *plan, const nominal_target *nominal,
                          const intomo_fit_endpoints *e, const double delta[3], double distance,
                          double k, double total_area, int end_at_rest, intomo_trajectory *t) {
  const size_t last = t->knot_count - 1;
  for (size_t i = 0; i <= last; i++) {
    intomo_knot *knot = &t->knots[i];
    knot->time_s = plan->time_s[i];
    double cumulative = 0.0, slope = 0.0;
    const double level = nominal_at(nominal, knot->time_s, &cumulative, &slope);
    const double fraction = cumulative / total_area;
    for (int d = 0; d < 3; d++) {
      double direction = delta[d] / distance;
      knot->position_m[d] = e->start_m[d] + fraction * delta[d];
      knot->velocity_m_per_s[d] = k * level * direction;
      knot->acceleration_m_per_s2[d] = k * slope * direction;
    }
  }
  for (int d = 0; d < 3; d++) {
    t->knots[0].position_m[d] = e->start_m[d];
    t->knots[0].velocity_m_per_s[d] = e->start_velocity_m_per_s[d];
    t->knots[0].acceleration_m_per_s2[d] = 0.0;
    t->knots[last].position_m[d] = e->target_m[d];
    if (end_at_rest) {
      t->knots[last].velocity_m_per_s[d] = 0.0;
      t->knots[last].acceleration_m_per_s2[d] = 0.0;
    }
  }
}

/* The jerk weights of the plan's pieces: one quintic per segment is
 * weighted by its own h^4; with shape knots, one smoothness prior over the
 * whole motion. */
static void jerk_weights(const knot_plan *plan, const intomo_fit_options *o, double *lambda) {
  for (size_t i = 0; i + 1 < plan->count; i++) {
    const double h = plan->time_s[i + 1] - plan->time_s[i];
    lambda[i] = o->knots == INTOMO_KNOTS_NONE ? o->jerk_weight * h * h * h * h
                                              : o->jerk_weight * SHAPE_JERK_REFERENCE_S4;
  }
}

/* The Ceres problem of the samples (in motion time), k, the jerk weights
 * and the options, solved from the initial guess in *t. */
static intomo_status solve(const fit_samples *s, const intomo_fit_options *o, double k,
                           const double *lambda, int line_only, intomo_trajectory *t,
                           intomo_fit_solution *solution, intomo_error *err) {
  intomo_fit_problem problem = {
      .sample_count = s->count,
      .time_s = s->time_s,
      .feature = s->feature,
      .weight_s = s->weight_s,
      .k_m_per_s = k,
      .k_free = o->k_mode == INTOMO_K_FREE,
      .end_free = o->end_condition == INTOMO_END_FREE,
      .jerk_lambda = lambda,
      .line_only = line_only,
      .speed_epsilon_m_per_s = o->speed_epsilon_m_per_s,
      .obstacle_count = o->obstacles ? o->obstacle_count : 0,
      .obstacles = o->obstacles,
      .clearance_m = o->clearance_m,
      .reach_centre_m = {o->reach_centre_m[0], o->reach_centre_m[1], o->reach_centre_m[2]},
      .reach_m = o->reach_m,
      .max_iterations = o->max_iterations,
      .max_solve_time_s = o->max_solve_time_s,
      .solver_log = o->solver_log,
  };
  return intomo_fit_ceres_solve(&problem, t, solution, err);
}

intomo_status intomo_fit(const intomo_contour *contour, const intomo_fit_endpoints *endpoints,
                         const double *via_time_s, size_t via_count,
                         const intomo_fit_options *options, intomo_trajectory *trajectory,
                         intomo_fit_report *report, intomo_error *err) {
  if (!trajectory) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no output given");
  memset(trajectory, 0, sizeof *trajectory);
  if (report) memset(report, 0, sizeof *report);
  intomo_fit_options o;
  intomo_fit_options_resolve(options, &o);
  intomo_status status = check_inputs(contour, endpoints, &o, err);
  if (status != INTOMO_OK) return status;

  const double active_s = (double)(contour->active_last - contour->active_first) * contour->hop_s;
  const double motion_per_audio = intomo_fit_time_scale(contour, &o);
  const double voice_s = o.duration_s > 0.0 ? o.duration_s : active_s;
  const double hop_s = contour->hop_s * motion_per_audio; /* in motion time */
  const double min_gap_s = MIN_KNOT_GAP_HOPS * hop_s;
  status = check_via_times(via_time_s, via_count, voice_s, min_gap_s, err);
  if (status != INTOMO_OK) return status;

  fit_samples s;
  status = samples_create(contour, motion_per_audio, &s, err);
  if (status != INTOMO_OK) return status;
  const double area = s.cumulative_area[s.count - 1];
  double delta[3];
  for (int d = 0; d < 3; d++) delta[d] = endpoints->target_m[d] - endpoints->start_m[d];
  const double distance = norm3(delta);
  if (!(area > 0.0)) {
    samples_destroy(&s);
    return intomo_error_set(err, INTOMO_ERR_FIT, "fit: the contour is zero over the whole motion");
  }
  const double *v0 = endpoints->start_velocity_m_per_s;
  const int starts_at_rest = v0[0] == 0.0 && v0[1] == 0.0 && v0[2] == 0.0;
  nominal_target nominal = {&s, 0.0, 0.0, voice_s, edge_level(&s, 0), edge_level(&s, 1)};
  status = choose_leads(&o, &s, starts_at_rest, hop_s, min_gap_s, &nominal, err);
  if (status != INTOMO_OK) {
    samples_destroy(&s);
    return status;
  }
  const double lead_in_s = nominal.lead_in_s, lead_out_s = nominal.lead_out_s;
  const double total_area = area + 0.5 * (nominal.onset_level * lead_in_s +
                                          nominal.offset_level * lead_out_s);
  const double k = o.k_mode == INTOMO_K_FIXED ? o.k_value : distance / total_area;

  knot_plan plan;
  status = plan_knots(&o, via_time_s, via_count, voice_s, lead_in_s, lead_out_s,
                      MIN_SHAPE_GAP_HOPS * hop_s, &plan, err);
  if (status == INTOMO_OK) status = intomo_trajectory_create(plan.count, trajectory, err);
  double *lambda = status == INTOMO_OK ? malloc((plan.count - 1) * sizeof(double)) : NULL;
  if (status == INTOMO_OK && !lambda)
    status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  if (status != INTOMO_OK) {
    plan_destroy(&plan);
    intomo_trajectory_destroy(trajectory);
    samples_destroy(&s);
    return status;
  }
  initial_guess(&plan, &nominal, endpoints, delta, distance, k, total_area,
                o.end_condition == INTOMO_END_REST, trajectory);
  /* The samples in motion time: after the lead-in. */
  for (size_t j = 0; j < s.count; j++) s.time_s[j] += lead_in_s;
  jerk_weights(&plan, &o, lambda);
  intomo_fit_solution solution;
  status = solve(&s, &o, k, lambda, along_line(v0, delta), trajectory, &solution, err);
  if (status == INTOMO_OK && report)
    status = fill_report(contour, endpoints, &s, trajectory, &plan, &solution, motion_per_audio,
                         lead_in_s, lead_out_s, report, err);
  free(lambda);
  plan_destroy(&plan);
  samples_destroy(&s);
  if (status != INTOMO_OK) {
    intomo_trajectory_destroy(trajectory);
    intomo_fit_report_destroy(report);
  }
  return status;
}

double intomo_fit_target_speed(const intomo_contour *c, const intomo_fit_report *r,
                               double time_s) {
  if (!c || !r || !c->feature || c->frame_count == 0 || !(c->hop_s > 0.0)) return 0.0;
  double audio_time = r->active_start_s + time_s * r->audio_per_motion_s;
  double position = (audio_time - c->time_s[0]) / c->hop_s;
  double first = (double)c->active_first, last = (double)c->active_last;
  if (!(position >= first - 1e-9 && position <= last + 1e-9)) return 0.0; /* NaN too */
  position = fmin(fmax(position, first), last);
  size_t i = (size_t)floor(position);
  if (i >= c->active_last) return r->k_m_per_s * c->feature[c->active_last];
  double t = position - (double)i;
  return r->k_m_per_s * (c->feature[i] * (1.0 - t) + c->feature[i + 1] * t);
}
