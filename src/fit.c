/* intomo — stage 4: fit a chain of minimum-jerk segments to a contour.
 *
 * This side prepares the problem (motion-time samples, k, knot times, the
 * initial guess from the contour's cumulative area) and measures the result;
 * src/fit_ceres.cc solves it. */
#include "intomo/fit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fit_ceres.h"

static const double DEFAULT_JERK_WEIGHT = 1e-5;
static const double DEFAULT_SPEED_EPSILON_M_PER_S = 1e-4;
static const int DEFAULT_MAX_ITERATIONS = 200;
static const double DEFAULT_MAX_SOLVE_TIME_S = 10.0;
static const double MIN_DISTANCE_M = 1e-4;
static const double MAX_DISTANCE_M = 100.0;
static const double MAX_DURATION_S = 3600.0;
enum { REPORT_STEPS_PER_SEGMENT_MIN = 200 };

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
  intomo_fit_options o;
  memset(&o, 0, sizeof o);
  if (given) o = *given;
  if (o.jerk_weight == 0.0) o.jerk_weight = DEFAULT_JERK_WEIGHT;
  if (o.speed_epsilon_m_per_s == 0.0) o.speed_epsilon_m_per_s = DEFAULT_SPEED_EPSILON_M_PER_S;
  if (o.max_iterations == 0) o.max_iterations = DEFAULT_MAX_ITERATIONS;
  if (o.max_solve_time_s == 0.0) o.max_solve_time_s = DEFAULT_MAX_SOLVE_TIME_S;
  *out = o;
}

static intomo_status check_inputs(const intomo_contour *c, const intomo_fit_endpoints *e,
                                  const intomo_fit_options *o, intomo_error *err) {
  if (!c || !c->feature || !c->time_s || !c->weight || c->frame_count < 2 || !(c->hop_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no contour given");
  if (c->active_first >= c->active_last || c->active_last >= c->frame_count)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "fit: the contour's active region is shorter than two frames");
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

/* Linear interpolation of values[] on the uniform sample grid. */
static double sample_at(const fit_samples *s, const double *values, double time_s) {
  const double duration = s->time_s[s->count - 1];
  if (time_s <= 0.0) return values[0];
  if (time_s >= duration) return values[s->count - 1];
  double position = time_s / duration * (double)(s->count - 1);
  size_t i = (size_t)floor(position);
  if (i + 1 >= s->count) return values[s->count - 1];
  double t = position - (double)i;
  return values[i] * (1.0 - t) + values[i + 1] * t;
}

static double feature_slope_at(const fit_samples *s, double time_s) {
  const double duration = s->time_s[s->count - 1];
  const double dt = duration / (double)(s->count - 1);
  double before = sample_at(s, s->feature, time_s - dt), after = sample_at(s, s->feature, time_s + dt);
  double span = fmin(time_s + dt, duration) - fmax(time_s - dt, 0.0);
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

void intomo_fit_report_destroy(intomo_fit_report *report) {
  if (!report) return;
  free(report->segments);
  memset(report, 0, sizeof *report);
}

double intomo_fit_time_scale(const intomo_contour *contour, const intomo_fit_options *options) {
  if (!contour || !(contour->hop_s > 0.0) || contour->active_last <= contour->active_first)
    return 1.0;
  const double active_s = (double)(contour->active_last - contour->active_first) * contour->hop_s;
  return options && options->duration_s > 0.0 ? options->duration_s / active_s : 1.0;
}

/* Per segment: when k P and |V| peak inside it. */
static void fill_segments(const fit_samples *s, const intomo_trajectory *t, double k,
                          intomo_fit_segment *segments) {
  const size_t count = t->knot_count - 1;
  for (size_t i = 0; i < count; i++) {
    intomo_fit_segment *g = &segments[i];
    g->start_s = t->knots[i].time_s;
    g->end_s = t->knots[i + 1].time_s;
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
      intomo_trajectory_sample at;
      intomo_trajectory_eval(t, time, &at);
      double speed = norm3(at.velocity_m_per_s);
      if (speed > g->peak_speed_m_per_s) {
        g->peak_speed_m_per_s = speed;
        g->peak_speed_time_s = time;
      }
    }
    g->peak_time_error_s = g->peak_speed_time_s - g->peak_target_time_s;
  }
}

static intomo_status fill_report(const intomo_contour *c, const intomo_fit_endpoints *e,
                                 const fit_samples *s, const intomo_trajectory *t,
                                 const intomo_fit_solution *solution, double motion_per_audio,
                                 intomo_fit_report *r, intomo_error *err) {
  memset(r, 0, sizeof *r);
  r->segment_count = t->knot_count - 1;
  r->segments = calloc(r->segment_count, sizeof *r->segments);
  if (!r->segments) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  fill_segments(s, t, solution->k_m_per_s, r->segments);
  r->duration_s = intomo_trajectory_duration_s(t);
  r->active_start_s = c->time_s[c->active_first];
  r->audio_per_motion_s = 1.0 / motion_per_audio;
  r->k_m_per_s = solution->k_m_per_s;
  r->iterations = solution->iterations;
  r->solve_time_s = solution->solve_time_s;
  r->converged = solution->converged;
  memcpy(r->termination, solution->termination, sizeof r->termination);
  double delta[3];
  for (int d = 0; d < 3; d++) delta[d] = e->target_m[d] - e->start_m[d];
  r->straight_distance_m = norm3(delta);

  /* Speed fit over the weighted samples. */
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
    intomo_trajectory_sample at;
    intomo_trajectory_eval(t, s->time_s[j], &at);
    double target = r->k_m_per_s * s->feature[j];
    double miss = target - norm3(at.velocity_m_per_s);
    residual_sum += s->weight_s[j] * miss * miss;
    total_sum += s->weight_s[j] * (target - mean) * (target - mean);
  }
  r->rms_m_per_s = weight_sum > 0.0 ? sqrt(residual_sum / weight_sum) : 0.0;
  r->r_squared = total_sum > 0.0 ? 1.0 - residual_sum / total_sum : 0.0;

  /* Path length, peaks: dense sampling of every segment. */
  size_t steps = s->count * 4;
  if (steps < REPORT_STEPS_PER_SEGMENT_MIN * r->segment_count)
    steps = REPORT_STEPS_PER_SEGMENT_MIN * r->segment_count;
  double previous_speed = 0.0;
  for (size_t i = 0; i <= steps; i++) {
    intomo_trajectory_sample at;
    double time = r->duration_s * (double)i / (double)steps;
    intomo_trajectory_eval(t, time, &at);
    double speed = norm3(at.velocity_m_per_s), jerk = norm3(at.jerk_m_per_s3);
    if (i > 0) r->path_length_m += 0.5 * (speed + previous_speed) * r->duration_s / (double)steps;
    previous_speed = speed;
    if (speed > r->peak_speed_m_per_s) {
      r->peak_speed_m_per_s = speed;
      r->peak_speed_time_s = time;
    }
    if (jerk > r->peak_jerk_m_per_s3) r->peak_jerk_m_per_s3 = jerk;
  }
  intomo_trajectory_sample end;
  intomo_trajectory_eval(t, r->duration_s, &end);
  for (int d = 0; d < 3; d++) delta[d] = end.position_m[d] - e->target_m[d];
  r->end_point_error_m = norm3(delta);
  return INTOMO_OK;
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
  const double duration_s = o.duration_s > 0.0 ? o.duration_s : active_s;
  status = check_via_times(via_time_s, via_count, duration_s, 2.0 * contour->hop_s * motion_per_audio,
                           err);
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
  const double k = o.k_mode == INTOMO_K_FIXED ? o.k_value : distance / area;

  status = intomo_trajectory_create(via_count + 2, trajectory, err);
  if (status != INTOMO_OK) {
    samples_destroy(&s);
    return status;
  }
  /* Initial guess: along the line at the cumulative-area fractions, velocity
   * k P and acceleration k P' along the direction of travel. */
  const size_t last = trajectory->knot_count - 1;
  for (size_t i = 0; i <= last; i++) {
    intomo_knot *knot = &trajectory->knots[i];
    knot->time_s = i == 0 ? 0.0 : i == last ? duration_s : via_time_s[i - 1];
    double fraction = sample_at(&s, s.cumulative_area, knot->time_s) / area;
    double speed = k * sample_at(&s, s.feature, knot->time_s);
    double rate = k * feature_slope_at(&s, knot->time_s);
    for (int d = 0; d < 3; d++) {
      double direction = delta[d] / distance;
      knot->position_m[d] = endpoints->start_m[d] + fraction * delta[d];
      knot->velocity_m_per_s[d] = speed * direction;
      knot->acceleration_m_per_s2[d] = rate * direction;
    }
  }
  for (int d = 0; d < 3; d++) {
    trajectory->knots[0].position_m[d] = endpoints->start_m[d];
    trajectory->knots[0].velocity_m_per_s[d] = endpoints->start_velocity_m_per_s[d];
    trajectory->knots[0].acceleration_m_per_s2[d] = 0.0;
    trajectory->knots[last].position_m[d] = endpoints->target_m[d];
    if (o.end_condition == INTOMO_END_REST) {
      trajectory->knots[last].velocity_m_per_s[d] = 0.0;
      trajectory->knots[last].acceleration_m_per_s2[d] = 0.0;
    }
  }

  intomo_fit_problem problem = {
      .sample_count = s.count,
      .time_s = s.time_s,
      .feature = s.feature,
      .weight_s = s.weight_s,
      .k_m_per_s = k,
      .k_free = o.k_mode == INTOMO_K_FREE,
      .end_free = o.end_condition == INTOMO_END_FREE,
      .jerk_weight = o.jerk_weight,
      .speed_epsilon_m_per_s = o.speed_epsilon_m_per_s,
      .max_iterations = o.max_iterations,
      .max_solve_time_s = o.max_solve_time_s,
      .solver_log = o.solver_log,
  };
  intomo_fit_solution solution;
  status = intomo_fit_ceres_solve(&problem, trajectory, &solution, err);
  if (status == INTOMO_OK && report)
    status = fill_report(contour, endpoints, &s, trajectory, &solution, motion_per_audio, report,
                         err);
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
