/* intomo — a right arm that reaches: analytic two-bone IK. */
#include "intomo/rig.h"

#include <math.h>
#include <string.h>

#include "rotation.h"

static const double MIN_SEGMENT_M = 0.05;
static const double MAX_SEGMENT_M = 2.0;
static const double REACH_TOLERANCE_M = 1e-9;
static const double PI = 3.14159265358979323846;

void intomo_arm_default(intomo_arm *out) {
  static const intomo_arm defaults = {{-0.19, 1.02, 0.05}, 0.31, 0.27, {-0.5, -1.0, -0.2}};
  *out = defaults;
}

static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3]) {
  double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  memcpy(out, c, sizeof c);
}

static double normalise3(double v[3]) {
  double n = sqrt(dot3(v, v));
  if (n > 0.0)
    for (int d = 0; d < 3; d++) v[d] /= n;
  return n;
}

intomo_status intomo_arm_check(const intomo_arm *a, intomo_error *err) {
  if (!a) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "rig: no arm given");
  for (int d = 0; d < 3; d++)
    if (!isfinite(a->shoulder_m[d]) || !isfinite(a->pole[d]))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "rig: the shoulder and the pole must be finite");
  if (!(a->upper_arm_m >= MIN_SEGMENT_M && a->upper_arm_m <= MAX_SEGMENT_M) ||
      !(a->forearm_m >= MIN_SEGMENT_M && a->forearm_m <= MAX_SEGMENT_M))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "rig: upper arm %g m and forearm %g m must each be %g .. %g m",
                            a->upper_arm_m, a->forearm_m, MIN_SEGMENT_M, MAX_SEGMENT_M);
  if (!(dot3(a->pole, a->pole) > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "rig: the pole direction is zero");
  return INTOMO_OK;
}

intomo_status intomo_arm_solve(const intomo_arm *arm, const double wrist_m[3],
                               intomo_arm_pose *pose, intomo_error *err) {
  if (!pose) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "rig: no pose given");
  memset(pose, 0, sizeof *pose);
  intomo_status status = intomo_arm_check(arm, err);
  if (status != INTOMO_OK) return status;
  if (!wrist_m || !isfinite(wrist_m[0]) || !isfinite(wrist_m[1]) || !isfinite(wrist_m[2]))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "rig: the wrist is not finite");
  const double l1 = arm->upper_arm_m, l2 = arm->forearm_m;
  double a[3];
  for (int d = 0; d < 3; d++) a[d] = wrist_m[d] - arm->shoulder_m[d];
  const double distance = normalise3(a);
  const double reach = l1 + l2, inner = fabs(l1 - l2);
  if (distance > reach + REACH_TOLERANCE_M)
    return intomo_error_set(err, INTOMO_ERR_OUT_OF_REACH,
                            "the hand would be %.3f m from the shoulder, beyond the arm's reach "
                            "of %.3f m",
                            distance, reach);
  if (distance < inner - REACH_TOLERANCE_M || !(distance > 0.0))
    return intomo_error_set(err, INTOMO_ERR_OUT_OF_REACH,
                            "the hand would be %.3f m from the shoulder, nearer than the arm "
                            "can fold (%.3f m)",
                            distance, inner);
  /* b: perpendicular to a, towards the pole (another axis if the pole is
   * along a). */
  double b[3], pole[3];
  memcpy(pole, arm->pole, sizeof pole);
  normalise3(pole);
  static const double fallbacks[2][3] = {{0.0, 0.0, 1.0}, {1.0, 0.0, 0.0}};
  for (int attempt = 0;; attempt++) {
    double along = dot3(pole, a);
    for (int d = 0; d < 3; d++) b[d] = pole[d] - along * a[d];
    if (normalise3(b) > 1e-6 || attempt == 2) break;
    memcpy(pole, fallbacks[attempt], sizeof pole);
  }
  double cos_shoulder = (l1 * l1 + distance * distance - l2 * l2) / (2.0 * l1 * distance);
  cos_shoulder = fmax(-1.0, fmin(1.0, cos_shoulder));
  const double sin_shoulder = sqrt(1.0 - cos_shoulder * cos_shoulder);
  double upper[3], fore[3];
  for (int d = 0; d < 3; d++) {
    upper[d] = cos_shoulder * a[d] + sin_shoulder * b[d];
    pose->elbow_m[d] = arm->shoulder_m[d] + l1 * upper[d];
    pose->wrist_m[d] = wrist_m[d];
    fore[d] = wrist_m[d] - pose->elbow_m[d];
  }
  normalise3(fore);
  /* The shoulder's frame: -Y along the upper arm, X the bend axis (normal
   * to the arm's plane), Z = X x Y. */
  double x[3], y[3], z[3];
  cross3(a, b, x);
  normalise3(x);
  for (int d = 0; d < 3; d++) y[d] = -upper[d];
  cross3(x, y, z);
  intomo_quaternion_from_columns(x, y, z, pose->shoulder_rotation);
  /* The elbow turns the forearm about X: (0, -1, 0) -> (0, -cos phi, -sin phi). */
  const double phi = atan2(-dot3(fore, z), -dot3(fore, y));
  pose->elbow_rotation[0] = sin(0.5 * phi);
  pose->elbow_rotation[1] = 0.0;
  pose->elbow_rotation[2] = 0.0;
  pose->elbow_rotation[3] = cos(0.5 * phi);
  pose->elbow_angle_deg = 180.0 - fabs(phi) * 180.0 / PI;
  return INTOMO_OK;
}

intomo_status intomo_arm_solve_path(const intomo_arm *arm, const intomo_trajectory *trajectory,
                                    const double *time_s, size_t count,
                                    intomo_arm_pose *poses, intomo_error *err) {
  if (!trajectory || !time_s || !poses || count == 0)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "rig: no path to follow");
  for (size_t i = 0; i < count; i++) {
    intomo_trajectory_sample at;
    intomo_trajectory_eval(trajectory, time_s[i], &at);
    intomo_error inner;
    const intomo_status solved = intomo_arm_solve(arm, at.position_m, &poses[i], &inner);
    if (solved != INTOMO_OK)
      return intomo_error_set(err, solved, "at %.3f s of the motion, %s", time_s[i],
                              inner.message);
    if (i == 0) continue;
    double *quaternions[2] = {poses[i].shoulder_rotation, poses[i].elbow_rotation};
    const double *previous[2] = {poses[i - 1].shoulder_rotation, poses[i - 1].elbow_rotation};
    for (int k = 0; k < 2; k++) {
      double d = 0.0;
      for (int c = 0; c < 4; c++) d += quaternions[k][c] * previous[k][c];
      if (d < 0.0)
        for (int c = 0; c < 4; c++) quaternions[k][c] = -quaternions[k][c];
    }
  }
  return INTOMO_OK;
}
