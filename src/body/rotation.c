/* intomo — 3-vectors, rotations as unit quaternions (x y z w), 4x4 transforms. */
#include "body/rotation.h"

#include <math.h>
#include <string.h>

void intomo_reject3(const double v[3], const double axis[3], double out[3]) {
  const double along = intomo_dot3(v, axis);
  for (int d = 0; d < 3; d++) out[d] = v[d] - along * axis[d];
}

double intomo_angle3(const double a[3], const double b[3]) {
  double c[3];
  intomo_cross3(a, b, c);
  const double s = sqrt(intomo_dot3(c, c)), k = intomo_dot3(a, b);
  if (s == 0.0 && k == 0.0) return 0.0;
  return atan2(s, k);
}

double intomo_segment_distance3(const double p[3], const double a[3], const double b[3],
                                double nearest[3]) {
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  const double length2 = intomo_dot3(ab, ab);
  double s = length2 > 0.0 ? intomo_dot3(ap, ab) / length2 : 0.0;
  s = s < 0.0 ? 0.0 : s > 1.0 ? 1.0 : s;
  double at[3];
  intomo_add_scaled3(a, s, ab, at);
  if (nearest) memcpy(nearest, at, sizeof at);
  return intomo_distance3(p, at);
}

void intomo_quaternion_from_columns(const double x[3], const double y[3], const double z[3],
                                    double q[4]) {
  const double trace = x[0] + y[1] + z[2];
  if (trace > 0.0) {
    const double s = 2.0 * sqrt(trace + 1.0);
    q[3] = 0.25 * s;
    q[0] = (y[2] - z[1]) / s;
    q[1] = (z[0] - x[2]) / s;
    q[2] = (x[1] - y[0]) / s;
  } else if (x[0] > y[1] && x[0] > z[2]) {
    const double s = 2.0 * sqrt(1.0 + x[0] - y[1] - z[2]);
    q[3] = (y[2] - z[1]) / s;
    q[0] = 0.25 * s;
    q[1] = (y[0] + x[1]) / s;
    q[2] = (z[0] + x[2]) / s;
  } else if (y[1] > z[2]) {
    const double s = 2.0 * sqrt(1.0 + y[1] - x[0] - z[2]);
    q[3] = (z[0] - x[2]) / s;
    q[0] = (y[0] + x[1]) / s;
    q[1] = 0.25 * s;
    q[2] = (z[1] + y[2]) / s;
  } else {
    const double s = 2.0 * sqrt(1.0 + z[2] - x[0] - y[1]);
    q[3] = (x[1] - y[0]) / s;
    q[0] = (z[0] + x[2]) / s;
    q[1] = (z[1] + y[2]) / s;
    q[2] = 0.25 * s;
  }
  intomo_quaternion_normalise(q);
}

void intomo_quaternion_normalise(double q[4]) {
  /* the largest magnitude (a NaN skipped, as fmax does; compared here, not
   * by fmax, which is a call into libm) */
  double big = 0.0;
  for (int k = 0; k < 4; k++) {
    const double magnitude = fabs(q[k]);
    if (magnitude > big) big = magnitude;
  }
  if (!(big > 0.0) || !isfinite(big)) {
    intomo_quaternion_identity(q);
    return;
  }
  double sum = 0.0;
  for (int k = 0; k < 4; k++) sum += (q[k] / big) * (q[k] / big);
  const double n = big * sqrt(sum);
  for (int k = 0; k < 4; k++) q[k] /= n;
}

void intomo_quaternion_identity(double q[4]) {
  q[0] = q[1] = q[2] = 0.0;
  q[3] = 1.0;
}

void intomo_quaternion_multiply(const double a[4], const double b[4], double q[4]) {
  const double r[4] = {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
                       a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
                       a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
                       a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
  memcpy(q, r, sizeof r);
}

void intomo_quaternion_conjugate(const double a[4], double q[4]) {
  q[0] = -a[0];
  q[1] = -a[1];
  q[2] = -a[2];
  q[3] = a[3];
}

void intomo_quaternion_rotate(const double q[4], const double v[3], double out[3]) {
  /* v + 2 w (u x v) + 2 u x (u x v), u the vector part. */
  const double u[3] = {q[0], q[1], q[2]};
  double t[3], s[3];
  intomo_cross3(u, v, t);
  for (int d = 0; d < 3; d++) t[d] *= 2.0;
  intomo_cross3(u, t, s);
  for (int d = 0; d < 3; d++) out[d] = v[d] + q[3] * t[d] + s[d];
}

void intomo_quaternion_axis_angle(const double axis[3], double angle, double q[4]) {
  const double s = sin(0.5 * angle);
  q[0] = axis[0] * s;
  q[1] = axis[1] * s;
  q[2] = axis[2] * s;
  q[3] = cos(0.5 * angle);
}

void intomo_quaternion_between(const double from_in[3], const double to_in[3], double q[4]) {
  double from[3], to[3];
  memcpy(from, from_in, sizeof from);
  memcpy(to, to_in, sizeof to);
  if (!(intomo_normalise3(from) > 0.0) || !(intomo_normalise3(to) > 0.0)) {
    intomo_quaternion_identity(q);
    return;
  }
  const double k = intomo_dot3(from, to);
  if (k < -1.0 + 1e-12) { /* opposite: half a turn about any perpendicular */
    double axis[3] = {0.0, 0.0, 0.0};
    axis[fabs(from[0]) < 0.9 ? 0 : 1] = 1.0;
    double perpendicular[3];
    intomo_cross3(from, axis, perpendicular);
    intomo_normalise3(perpendicular);
    intomo_quaternion_axis_angle(perpendicular, 3.14159265358979323846, q);
    return;
  }
  double c[3];
  intomo_cross3(from, to, c);
  q[0] = c[0];
  q[1] = c[1];
  q[2] = c[2];
  q[3] = 1.0 + k;
  intomo_quaternion_normalise(q);
}

double intomo_quaternion_angle(const double q[4]) {
  const double v = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  return 2.0 * atan2(v, fabs(q[3]));
}

void intomo_quaternion_slerp(const double a[4], const double b_in[4], double s, double q[4]) {
  double b[4];
  memcpy(b, b_in, sizeof b);
  double k = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (k < 0.0) {
    for (int i = 0; i < 4; i++) b[i] = -b[i];
    k = -k;
  }
  double wa, wb;
  if (k > 0.9995) {
    wa = 1.0 - s;
    wb = s;
  } else {
    const double theta = acos(k), sin_theta = sin(theta);
    wa = sin((1.0 - s) * theta) / sin_theta;
    wb = sin(s * theta) / sin_theta;
  }
  for (int i = 0; i < 4; i++) q[i] = wa * a[i] + wb * b[i];
  intomo_quaternion_normalise(q);
}

void intomo_quaternion_swing_twist(const double q[4], const double axis[3], double swing[4],
                                   double twist[4]) {
  const double along = q[0] * axis[0] + q[1] * axis[1] + q[2] * axis[2];
  double t[4] = {along * axis[0], along * axis[1], along * axis[2], q[3]};
  if (t[0] * t[0] + t[1] * t[1] + t[2] * t[2] + t[3] * t[3] < 1e-18) intomo_quaternion_identity(t);
  else intomo_quaternion_normalise(t);
  double inverse[4];
  intomo_quaternion_conjugate(t, inverse);
  intomo_quaternion_multiply(q, inverse, swing);
  intomo_quaternion_normalise(swing);
  memcpy(twist, t, sizeof t);
}

/* The orthonormal frame [x, y, x cross y] of a direction and a second one. */
static void frame_of(const double x_in[3], const double y_in[3], double x[3], double y[3],
                     double z[3]) {
  memcpy(x, x_in, 3 * sizeof *x);
  intomo_normalise3(x);
  intomo_reject3(y_in, x, y);
  if (!(intomo_normalise3(y) > 1e-12)) {
    double axis[3] = {0.0, 0.0, 0.0};
    axis[fabs(x[0]) < 0.9 ? 0 : 1] = 1.0;
    intomo_reject3(axis, x, y);
    intomo_normalise3(y);
  }
  intomo_cross3(x, y, z);
}

void intomo_quaternion_align_frames(const double x0[3], const double y0[3], const double x1[3],
                                    const double y1[3], double q[4]) {
  double a[3], b[3], c[3], d[3], e[3], f[3], qa[4], qb[4], inverse[4];
  frame_of(x0, y0, a, b, c);
  frame_of(x1, y1, d, e, f);
  intomo_quaternion_from_columns(a, b, c, qa);
  intomo_quaternion_from_columns(d, e, f, qb);
  intomo_quaternion_conjugate(qa, inverse);
  intomo_quaternion_multiply(qb, inverse, q);
  intomo_quaternion_normalise(q);
}

void intomo_quaternion_of_matrix(const double m[16], double q[4], double scale[3]) {
  double c[3][3];
  for (int k = 0; k < 3; k++) {
    c[k][0] = m[4 * k];
    c[k][1] = m[4 * k + 1];
    c[k][2] = m[4 * k + 2];
    scale[k] = intomo_normalise3(c[k]);
  }
  double z[3];
  intomo_cross3(c[0], c[1], z);
  if (intomo_dot3(z, c[2]) < 0.0) {
    scale[2] = -scale[2];
    for (int d = 0; d < 3; d++) c[2][d] = -c[2][d];
  }
  /* Columns not quite orthogonal (a shear, rounding): make them so. */
  double x[3], y[3], zz[3];
  frame_of(c[0], c[1], x, y, zz);
  intomo_quaternion_from_columns(x, y, zz, q);
}

void intomo_matrix_from_trs(const double t[3], const double q[4], const double s[3], double m[16]) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w),     2 * (x * z - y * w),
                       2 * (x * y - z * w),     1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                       2 * (x * z + y * w),     2 * (y * z - x * w),     1 - 2 * (x * x + y * y)};
  for (int c = 0; c < 3; c++) {
    for (int row = 0; row < 3; row++) m[c * 4 + row] = r[c * 3 + row] * s[c];
    m[c * 4 + 3] = 0.0;
  }
  m[12] = t[0];
  m[13] = t[1];
  m[14] = t[2];
  m[15] = 1.0;
}

void intomo_matrix_multiply(const double a[16], const double b[16], double out[16]) {
  double r[16];
  for (int c = 0; c < 4; c++)
    for (int row = 0; row < 4; row++) {
      double s = 0.0;
      for (int k = 0; k < 4; k++) s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  memcpy(out, r, sizeof r);
}
