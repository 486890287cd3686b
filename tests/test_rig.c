/* Tests of the two-bone IK: forward kinematics of the returned rotations
 * reaches the wrist, the elbow is on the pole's side, no flips along a path. */
#include <stdlib.h>

#include "check.h"
#include "intomo/fit.h"
#include "intomo/rig.h"

static void rotate(const double q[4], const double v[3], double out[3]) {
  const double t[3] = {2.0 * (q[1] * v[2] - q[2] * v[1]), 2.0 * (q[2] * v[0] - q[0] * v[2]),
                       2.0 * (q[0] * v[1] - q[1] * v[0])};
  out[0] = v[0] + q[3] * t[0] + (q[1] * t[2] - q[2] * t[1]);
  out[1] = v[1] + q[3] * t[1] + (q[2] * t[0] - q[0] * t[2]);
  out[2] = v[2] + q[3] * t[2] + (q[0] * t[1] - q[1] * t[0]);
}

static void multiply(const double a[4], const double b[4], double out[4]) {
  out[0] = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
  out[1] = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
  out[2] = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
  out[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
}

/* Elbow and wrist from the pose's rotations, as a glTF player computes them. */
static void forward(const intomo_arm *arm, const intomo_arm_pose *p, double elbow[3],
                    double wrist[3]) {
  const double upper[3] = {0.0, -arm->upper_arm_m, 0.0}, fore[3] = {0.0, -arm->forearm_m, 0.0};
  double v[3], both[4];
  rotate(p->shoulder_rotation, upper, v);
  for (int d = 0; d < 3; d++) elbow[d] = arm->shoulder_m[d] + v[d];
  multiply(p->shoulder_rotation, p->elbow_rotation, both);
  rotate(both, fore, v);
  for (int d = 0; d < 3; d++) wrist[d] = elbow[d] + v[d];
}

static double distance(const double a[3], const double b[3]) {
  return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

static double lcg(unsigned *s) {
  *s = *s * 1664525u + 1013904223u;
  return (double)(*s >> 8) / 16777216.0;
}

static void test_reachable_targets(void) {
  intomo_arm arm;
  intomo_arm_default(&arm);
  unsigned seed = 99u;
  int reached = 1, pole_side = 1, unit = 1;
  double worst = 0.0;
  for (int k = 0; k < 500; k++) {
    /* A random direction and a distance inside the reachable shell. */
    double dir[3] = {lcg(&seed) - 0.5, lcg(&seed) - 0.5, lcg(&seed) - 0.5}, n = 0.0;
    for (int d = 0; d < 3; d++) n += dir[d] * dir[d];
    n = sqrt(n);
    double r = 0.05 + 0.52 * lcg(&seed), wrist[3];
    for (int d = 0; d < 3; d++) wrist[d] = arm.shoulder_m[d] + r * dir[d] / n;
    intomo_arm_pose p;
    if (intomo_arm_solve(&arm, wrist, &p, NULL) != INTOMO_OK) {
      reached = 0;
      continue;
    }
    double elbow[3], tip[3];
    forward(&arm, &p, elbow, tip);
    worst = fmax(worst, fmax(distance(tip, wrist), distance(elbow, p.elbow_m)));
    /* The elbow sits on the pole's side of the shoulder-wrist line. */
    double a[3], e[3], along = 0.0, pole_along = 0.0, side = 0.0;
    for (int d = 0; d < 3; d++) {
      a[d] = dir[d] / n;
      e[d] = p.elbow_m[d] - arm.shoulder_m[d];
    }
    for (int d = 0; d < 3; d++) {
      along += e[d] * a[d];
      pole_along += arm.pole[d] * a[d];
    }
    for (int d = 0; d < 3; d++) side += (e[d] - along * a[d]) * (arm.pole[d] - pole_along * a[d]);
    if (side < -1e-12) pole_side = 0;
    double q1 = 0.0, q2 = 0.0;
    for (int c = 0; c < 4; c++) {
      q1 += p.shoulder_rotation[c] * p.shoulder_rotation[c];
      q2 += p.elbow_rotation[c] * p.elbow_rotation[c];
    }
    if (fabs(q1 - 1.0) > 1e-12 || fabs(q2 - 1.0) > 1e-12) unit = 0;
  }
  CHECK(reached);
  CHECK(worst < 1e-12);
  CHECK(pole_side);
  CHECK(unit);
  /* Fully stretched: the elbow angle is 180 degrees. */
  intomo_arm_pose p;
  double far[3] = {arm.shoulder_m[0], arm.shoulder_m[1] - arm.upper_arm_m - arm.forearm_m,
                   arm.shoulder_m[2]};
  CHECK_STATUS(intomo_arm_solve(&arm, far, &p, NULL), INTOMO_OK);
  CHECK_NEAR(p.elbow_angle_deg, 180.0, 1e-4);
}

static void test_out_of_reach(void) {
  intomo_arm arm;
  intomo_arm_default(&arm);
  intomo_arm_pose p;
  intomo_error err;
  double far[3] = {arm.shoulder_m[0], arm.shoulder_m[1], arm.shoulder_m[2] + 0.7};
  CHECK_STATUS(intomo_arm_solve(&arm, far, &p, &err), INTOMO_ERR_OUT_OF_REACH);
  CHECK_CONTAINS(err.message, "beyond the arm's reach of 0.580 m");
  double near[3] = {arm.shoulder_m[0], arm.shoulder_m[1], arm.shoulder_m[2] + 0.01};
  CHECK_STATUS(intomo_arm_solve(&arm, near, &p, &err), INTOMO_ERR_OUT_OF_REACH);
  CHECK_CONTAINS(err.message, "nearer than the arm can fold");
  intomo_arm bad = arm;
  bad.forearm_m = 0.0;
  CHECK_STATUS(intomo_arm_check(&bad, &err), INTOMO_ERR_INVALID_ARGUMENT);
  bad = arm;
  bad.pole[0] = bad.pole[1] = bad.pole[2] = 0.0;
  CHECK_STATUS(intomo_arm_check(&bad, &err), INTOMO_ERR_INVALID_ARGUMENT);
}

/* Along the default reach: reached everywhere, the elbow moves smoothly (no
 * flip), quaternions sign-continuous, the elbow angle anatomical. */
static void test_path(void) {
  intomo_arm arm;
  intomo_arm_default(&arm);
  intomo_fit_endpoints e;
  intomo_fit_endpoints_default(&e);
  intomo_trajectory t;
  CHECK_STATUS(intomo_trajectory_create(2, &t, NULL), INTOMO_OK);
  t.knots[1].time_s = 1.0;
  memcpy(t.knots[0].position_m, e.start_m, sizeof e.start_m);
  memcpy(t.knots[1].position_m, e.target_m, sizeof e.target_m);
  enum { N = 121 };
  double times[N];
  intomo_arm_pose poses[N];
  for (int i = 0; i < N; i++) times[i] = i / (double)(N - 1);
  CHECK_STATUS(intomo_arm_solve_path(&arm, &t, times, N, poses, NULL), INTOMO_OK);
  double worst_step = 0.0, lowest = 180.0, highest = 0.0, worst_wrist = 0.0;
  int continuous = 1;
  for (int i = 0; i < N; i++) {
    intomo_trajectory_sample at;
    intomo_trajectory_eval(&t, times[i], &at);
    double elbow[3], wrist[3];
    forward(&arm, &poses[i], elbow, wrist);
    worst_wrist = fmax(worst_wrist, distance(wrist, at.position_m));
    lowest = fmin(lowest, poses[i].elbow_angle_deg);
    highest = fmax(highest, poses[i].elbow_angle_deg);
    if (i == 0) continue;
    worst_step = fmax(worst_step, distance(poses[i].elbow_m, poses[i - 1].elbow_m));
    double d1 = 0.0, d2 = 0.0;
    for (int c = 0; c < 4; c++) {
      d1 += poses[i].shoulder_rotation[c] * poses[i - 1].shoulder_rotation[c];
      d2 += poses[i].elbow_rotation[c] * poses[i - 1].elbow_rotation[c];
    }
    if (d1 < 0.99 || d2 < 0.99) continuous = 0;
  }
  CHECK(worst_wrist < 1e-12);
  CHECK(worst_step < 0.01); /* the hand moves 2.5 mm a step; a flip jumps decimetres */
  CHECK(continuous);
  CHECK(lowest >= 30.0 && highest <= 180.0);
  CHECK(highest - lowest > 20.0); /* the arm does unfold while reaching */
  /* A path that leaves the reach names the time. */
  t.knots[1].position_m[2] = 1.5;
  intomo_error err;
  CHECK_STATUS(intomo_arm_solve_path(&arm, &t, times, N, poses, &err),
               INTOMO_ERR_OUT_OF_REACH);
  CHECK_CONTAINS(err.message, "s of the motion");
  CHECK_CONTAINS(err.message, "beyond the arm's reach");
  intomo_trajectory_destroy(&t);
}

int main(void) {
  test_reachable_targets();
  test_out_of_reach();
  test_path();
  return check_summary("rig");
}
