/* intomo — stage 4: fit a chain of minimum-jerk segments to a contour in one
 * Ceres problem.
 *
 * Objective (DESIGN.md, stage 4):
 *   sum_j w_j hop (k P(t_j) - |V(t_j)|_eps)^2  +  sum_i lambda_i int |x'''|^2 dt
 * with |V|_eps = sqrt(|V|^2 + eps^2) and lambda_i = jerk_weight h_i^4 for a
 * segment of duration h_i. Start state fixed (x0, v0, a0 = 0);
 * end position fixed; end velocity and acceleration fixed to zero
 * (rest-to-rest) or free (the paper's formulation).
 */
#ifndef INTOMO_FIT_H
#define INTOMO_FIT_H

#include <stddef.h>

#include "intomo/contour.h"
#include "intomo/status.h"
#include "intomo/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum intomo_end_condition {
  INTOMO_END_REST = 0,    /* v(T) = 0, a(T) = 0 */
  INTOMO_END_FREE         /* v(T), a(T) free (the paper's free end velocity) */
} intomo_end_condition;

typedef enum intomo_k_mode {
  INTOMO_K_AREA = 0, /* k so that k * integral(P dt) = |target - start| */
  INTOMO_K_FREE,     /* k is a parameter of the fit, started from the area match */
  INTOMO_K_FIXED     /* k = k_value */
} intomo_k_mode;

/* Where the hand starts and what it reaches for. Metres, +Y up, the
 * character faces +Z. */
typedef struct intomo_fit_endpoints {
  double start_m[3];
  double target_m[3];
  double start_velocity_m_per_s[3];
} intomo_fit_endpoints;

/* The defaults: a seated adult's right hand resting on a table edge,
 * reaching for a cup 30 cm ahead (see docs/guide.md). */
void intomo_fit_endpoints_default(intomo_fit_endpoints *out);

/* Fit options. Zero in any field means its default. */
typedef struct intomo_fit_options {
  intomo_end_condition end_condition;
  intomo_k_mode k_mode;
  double k_value;          /* m/s per unit of P, for INTOMO_K_FIXED */
  double duration_s;       /* motion duration; default the active region's */
  double jerk_weight;      /* dimensionless; lambda_i = jerk_weight * h_i^4;
                              default 1e-5 */
  double speed_epsilon_m_per_s; /* smoothing of |V|; default 1e-4 */
  int max_iterations;      /* default 200 */
  double max_solve_time_s; /* default 10 */
  int solver_log;          /* 1: Ceres's own log (glog) and its summary reach
                              standard error; 0 (default): silent. glog's
                              level is process-wide state. */
} intomo_fit_options;

/* One segment of the fitted motion, in motion time. */
typedef struct intomo_fit_segment {
  double start_s, end_s;
  double peak_target_time_s; /* when k P peaks within the segment */
  double peak_speed_time_s;  /* when |V| peaks within the segment */
  double peak_time_error_s;  /* peak_speed_time_s - peak_target_time_s */
  double peak_speed_m_per_s;
} intomo_fit_segment;

/* The options that the fit uses for `given` (NULL: all defaults); duration_s
 * stays 0 when the active region's duration is to be used. */
void intomo_fit_options_resolve(const intomo_fit_options *given, intomo_fit_options *out);

/* What the fit did and how well the speed follows the voice. The segments
 * array belongs to the report (intomo_fit_report_destroy). */
typedef struct intomo_fit_report {
  size_t segment_count;
  intomo_fit_segment *segments; /* segment_count entries */
  double duration_s;           /* motion duration T */
  double active_start_s;       /* audio time of motion time 0 */
  double audio_per_motion_s;   /* audio seconds per motion second */
  double k_m_per_s;            /* speed per unit of P */
  double r_squared;            /* of |V| against k P over the active frames */
  double rms_m_per_s;          /* RMS of k P - |V| */
  double end_point_error_m;    /* |x(T) - target| */
  double path_length_m;
  double straight_distance_m;  /* |target - start| */
  double peak_speed_m_per_s;
  double peak_speed_time_s;
  double peak_target_time_s;   /* motion time of the peak of k P */
  double peak_jerk_m_per_s3;
  int iterations;
  double solve_time_s;
  int converged;               /* 1 when Ceres reported convergence */
  char termination[160];       /* Ceres's termination type and message */
} intomo_fit_report;

/* Frees the report's segments and zeroes it. NULL is fine. */
void intomo_fit_report_destroy(intomo_fit_report *report);

/* Fits the contour's active region. via_time_s lists via_count interior knot
 * times in motion time (strictly increasing inside (0, T)); none gives the
 * paper's single segment. On success *trajectory owns its knots
 * (intomo_trajectory_destroy) and *report is filled (intomo_fit_report_destroy);
 * on failure both are zeroed and err says why. report may be NULL. */
intomo_status intomo_fit(const intomo_contour *contour,
                         const intomo_fit_endpoints *endpoints,
                         const double *via_time_s, size_t via_count,
                         const intomo_fit_options *options,
                         intomo_trajectory *trajectory,
                         intomo_fit_report *report, intomo_error *err);

/* The motion-per-audio time scale the fit will use for these options: the
 * motion duration over the active region's duration (1 without duration_s). */
double intomo_fit_time_scale(const intomo_contour *contour, const intomo_fit_options *options);

/* The target speed k P at motion time time_s, linearly interpolated between
 * frames of the active region (0 outside). */
double intomo_fit_target_speed(const intomo_contour *contour,
                               const intomo_fit_report *report, double time_s);

#ifdef __cplusplus
}
#endif

#endif
