/* Private: 3-vectors, rotations as unit quaternions (x y z w) and
 * column-major 4x4 transforms, shared by the body model
 * (src/body/character.c), the pose (src/body/pose.c), the built-in figure
 * (src/body/figure.c) and the glTF bridge. Not installed. */
#ifndef INTOMO_ROTATION_H
#define INTOMO_ROTATION_H

#include <math.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* --- vectors ----------------------------------------------------------------- */
/* Inline: the body model and the pose call these in their innermost loops. */
static inline double intomo_dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void intomo_cross3(const double a[3], const double b[3], double out[3]) {
  const double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                       a[0] * b[1] - a[1] * b[0]};
  memcpy(out, c, sizeof c);
}

/* Scales v to unit length and returns its length (a zero v stays zero). */
static inline double intomo_normalise3(double v[3]) {
  const double n = sqrt(intomo_dot3(v, v));
  if (n > 0.0)
    for (int d = 0; d < 3; d++) v[d] /= n;
  return n;
}

static inline double intomo_distance3(const double a[3], const double b[3]) {
  const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return sqrt(intomo_dot3(d, d));
}

/* out = a + s b */
static inline void intomo_add_scaled3(const double a[3], double s, const double b[3],
                                      double out[3]) {
  for (int d = 0; d < 3; d++) out[d] = a[d] + s * b[d];
}

/* The component of v perpendicular to the unit axis. */
void intomo_reject3(const double v[3], const double axis[3], double out[3]);
/* The angle between a and b, radians (0 when either is zero). */
double intomo_angle3(const double a[3], const double b[3]);
/* The distance from p to the segment a..b, and the nearest point on it. */
double intomo_segment_distance3(const double p[3], const double a[3], const double b[3],
                                double nearest[3]);

/* --- quaternions --------------------------------------------------------------- */
/* The unit quaternion of the rotation matrix whose columns are the
 * orthonormal x, y, z (normalised against rounding). */
void intomo_quaternion_from_columns(const double x[3], const double y[3], const double z[3],
                                    double q[4]);

/* Scales q to unit length without overflow or underflow; a zero (or
 * non-finite) q becomes the identity. */
void intomo_quaternion_normalise(double q[4]);

void intomo_quaternion_identity(double q[4]);
/* q = a b */
void intomo_quaternion_multiply(const double a[4], const double b[4], double q[4]);
void intomo_quaternion_conjugate(const double a[4], double q[4]);
/* out = q v q^-1 */
void intomo_quaternion_rotate(const double q[4], const double v[3], double out[3]);
/* The rotation by angle (radians) about the unit axis. */
void intomo_quaternion_axis_angle(const double axis[3], double angle, double q[4]);
/* The shortest rotation carrying the direction from onto the direction to. */
void intomo_quaternion_between(const double from[3], const double to[3], double q[4]);
/* The rotation angle of q, radians, in [0, pi]. */
double intomo_quaternion_angle(const double q[4]);
/* Spherical interpolation from a (s = 0) to b (s = 1), the short way. */
void intomo_quaternion_slerp(const double a[4], const double b[4], double s, double q[4]);
/* Splits q = swing twist, twist about the unit axis. */
void intomo_quaternion_swing_twist(const double q[4], const double axis[3], double swing[4],
                                   double twist[4]);
/* The rotation carrying the frame (x0, y0) onto (x1, y1): each pair made
 * orthonormal (y along its component perpendicular to x). */
void intomo_quaternion_align_frames(const double x0[3], const double y0[3], const double x1[3],
                                    const double y1[3], double q[4]);
/* The rotation (columns normalised; scales returned, a negative determinant
 * flips the third) of a column-major 4x4 matrix. */
void intomo_quaternion_of_matrix(const double m[16], double q[4], double scale[3]);

/* --- 4x4 transforms (column-major, as glTF) ------------------------------------ */
/* m = T R S: the translation t, the unit quaternion q (x y z w), the scale s. */
void intomo_matrix_from_trs(const double t[3], const double q[4], const double s[3], double m[16]);
/* out = a b (out may be a or b). */
void intomo_matrix_multiply(const double a[16], const double b[16], double out[16]);

#ifdef __cplusplus
}
#endif

#endif
