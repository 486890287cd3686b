/* intomo — a C2 chain of quintic Hermite segments, and its evaluation.
 *
 * The trajectory is given by the state (position, velocity, acceleration) at
 * knot times tau_0 = 0 < tau_1 < ... < tau_M = duration. Segment i runs from
 * tau_{i} to tau_{i+1} and is the quintic Hermite interpolant of its two end
 * states, so position, velocity and acceleration are continuous at every
 * knot by construction. Units: metres and seconds.
 */
#ifndef INTOMO_TRAJECTORY_H
#define INTOMO_TRAJECTORY_H

#include <stddef.h>

#include "intomo/core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct intomo_knot {
  double time_s;                   /* motion time, 0 at the start */
  double position_m[3];
  double velocity_m_per_s[3];
  double acceleration_m_per_s2[3];
} intomo_knot;

/* Plain data: knots belongs to the struct (intomo_trajectory_destroy). */
typedef struct intomo_trajectory {
  size_t knot_count; /* segments + 1, >= 2 */
  intomo_knot *knots;
} intomo_trajectory;

/* The state at one instant. */
typedef struct intomo_trajectory_sample {
  double position_m[3];
  double velocity_m_per_s[3];
  double acceleration_m_per_s2[3];
  double jerk_m_per_s3[3];
} intomo_trajectory_sample;

/* Weights of the six Hermite coefficients (p0, h v0, h^2 a0, h^2 a1, h v1, p1)
 * at normalised time s in [0, 1], differentiated `derivative` times (0..3)
 * with respect to s. Combine as
 *   d^n x/dt^n = (1/h^n) (w0 p0 + w1 h v0 + w2 h^2 a0 + w3 h^2 a1 + w4 h v1 + w5 p1).
 * Returns INTOMO_ERR_INVALID_ARGUMENT for derivative outside 0..3. */
intomo_status intomo_hermite_weights(double s, int derivative, double weights[6]);

/* Allocates knot_count zeroed knots into *out (free with
 * intomo_trajectory_destroy). knot_count >= 2. */
intomo_status intomo_trajectory_create(size_t knot_count, intomo_trajectory *out,
                                       intomo_error *err);

/* Checks that knot times start at 0, strictly increase, and that every value
 * is finite. */
intomo_status intomo_trajectory_check(const intomo_trajectory *trajectory,
                                      intomo_error *err);

/* Duration of the trajectory, the last knot's time, in seconds. */
double intomo_trajectory_duration_s(const intomo_trajectory *trajectory);

/* Evaluates position, velocity, acceleration and jerk at time_s. Times before
 * 0 or after the duration are clamped to the ends. The segment containing a
 * knot time is the one that starts there (the last knot belongs to the last
 * segment). */
void intomo_trajectory_eval(const intomo_trajectory *trajectory, double time_s,
                            intomo_trajectory_sample *out);

/* The velocity alone at time_s: the numbers intomo_trajectory_eval gives as
 * velocity_m_per_s, for a quarter of its work. */
void intomo_trajectory_velocity(const intomo_trajectory *trajectory, double time_s,
                                double velocity_m_per_s[3]);

/* The exact integral of |x'''(t)|^2 over segment `segment` (0-based), in
 * m^2/s^5 (3-point Gauss-Legendre, exact for the quadratic jerk). */
double intomo_trajectory_segment_jerk_integral(const intomo_trajectory *trajectory,
                                               size_t segment);

/* Frees the knots and zeroes *trajectory. NULL is fine. */
void intomo_trajectory_destroy(intomo_trajectory *trajectory);

#ifdef __cplusplus
}
#endif

#endif
