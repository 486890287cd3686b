/* intomo — rotations as unit quaternions (x y z w). */
#include "rotation.h"

#include <math.h>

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
  const double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(n > 0.0)) {
    q[0] = q[1] = q[2] = 0.0;
    q[3] = 1.0;
    return;
  }
  for (int k = 0; k < 4; k++) q[k] /= n;
}
