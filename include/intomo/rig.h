/* intomo — a right arm that reaches: analytic two-bone IK.
 *
 * The arm is a chain Shoulder -> Elbow -> Wrist. In its rest pose it hangs
 * along -Y from the shoulder (the elbow at (0, -upper_arm, 0) in the
 * shoulder's frame, the wrist at (0, -forearm, 0) in the elbow's) and the
 * elbow bends about its local +X axis. The wrist is placed on the hand's
 * trajectory; the elbow lies in the plane through shoulder and wrist that
 * contains the pole direction, on the pole's side, so it does not flip along
 * a path. Metres, +Y up, the character facing +Z (its right is -X).
 */
#ifndef INTOMO_RIG_H
#define INTOMO_RIG_H

#include <stddef.h>

#include "intomo/status.h"
#include "intomo/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct intomo_arm {
  double shoulder_m[3];  /* the shoulder joint */
  double upper_arm_m;    /* shoulder to elbow */
  double forearm_m;      /* elbow to wrist */
  double pole[3];        /* the direction the elbow points to (need not be unit) */
} intomo_arm;

/* A seated adult's right arm (docs/clip.md): shoulder at (-0.19, 1.02, 0.05),
 * upper arm 0.31 m, forearm 0.27 m, elbow pointing down and out. */
void intomo_arm_default(intomo_arm *out);

/* Checks lengths (0.05 .. 2 m each) and that every value is finite and the
 * pole is not zero. */
intomo_status intomo_arm_check(const intomo_arm *arm, intomo_error *err);

typedef struct intomo_arm_pose {
  double elbow_m[3];
  double wrist_m[3];
  double shoulder_rotation[4]; /* unit quaternion x y z w: rest to pose, world */
  double elbow_rotation[4];    /* unit quaternion x y z w about the elbow's +X */
  double elbow_angle_deg;      /* interior angle: 180 straight, smaller bent */
} intomo_arm_pose;

/* Places the wrist at wrist_m. A wrist farther than upper_arm + forearm from
 * the shoulder, or nearer than their difference, is out of reach
 * (INTOMO_ERR_INVALID_ARGUMENT, the distance and the reach in the message). */
intomo_status intomo_arm_solve(const intomo_arm *arm, const double wrist_m[3],
                               intomo_arm_pose *pose, intomo_error *err);

/* Solves every pose of a path: the wrist on the trajectory at each of the
 * count times. Quaternions are made sign-continuous from pose to pose (the
 * dot product with the previous one is >= 0). A pose out of reach fails the
 * whole path, the message naming the time. poses has count entries. */
intomo_status intomo_arm_solve_path(const intomo_arm *arm, const intomo_trajectory *trajectory,
                                    const double *time_s, size_t count,
                                    intomo_arm_pose *poses, intomo_error *err);

#ifdef __cplusplus
}
#endif

#endif
