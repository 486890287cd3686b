/* intomo — the pose: the body posed along the hand's path (intomo/body/pose.h).
 *
 * Every job works in world space on the joints' posed world transforms,
 * computed forward from the rest through each joint's parent (only the
 * joints below a posed one move), and writes back the local rotation that
 * gives the wanted world rotation under the posed parent:
 * local = parent_world^-1 * wanted_world. */
#include "intomo/body/pose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "body/rotation.h"
#include "core/parallel.h"

static const size_t NONE = INTOMO_NO_JOINT;
static const double DEG = 3.14159265358979323846 / 180.0;

/* The arm's pole: down, a little out, a little back. */
static const double POLE_DOWN = 1.0, POLE_OUT = 0.3, POLE_BACK = 0.35;
/* The trunk helps a reach whose target lies farther from the shoulder than
 * an arm bent to this elbow angle spans. */
static const double HELP_ELBOW_DEG = 150.0;
static const double LEAN_MAX_DEG = 30.0, TURN_MAX_DEG = 15.0, CLAVICLE_MAX_DEG = 20.0;
/* The hanging arm: out from vertical (at least, at most, step), forward,
 * and its elbow's bend; clear of the body by this share of the height. */
static const double HANG_OUT_MIN_DEG = 6.0, HANG_OUT_MAX_DEG = 33.0;
static const double HANG_FORWARD_DEG = 4.0, HANG_ELBOW_DEG = 20.0, HANG_CLEARANCE = 0.022;
/* The hand's side grasp: fingers this far below horizontal. The wrist's bend
 * from the forearm's line and its twist about the hand's axis stay within
 * these. */
static const double GRASP_DOWN_DEG = 10.0;
static const double WRIST_BEND_MAX_DEG = 60.0, WRIST_TWIST_MAX_DEG = 100.0;
/* The hand turns to the grasp over this part of the reach's progress. */
static const double GRASP_FROM = 0.0, GRASP_TO = 0.85;
/* The head turns toward the cup over this long from the motion's start (at
 * most this share of the motion), at most this far; the neck takes this
 * share of the turn. */
static const double GAZE_S = 0.45, GAZE_SHARE_MAX = 0.5, GAZE_MAX_DEG = 80.0, NECK_SHARE = 0.35;
/* The fingertip keeps this share of the height from the body: the fingers
 * turn out and forward where they would not (by up to TIP_TURN_MAX_DEG, in
 * steps), the turn spread over TIP_SPREAD_S before and after the keys that
 * need it. */
static const double TIP_CLEARANCE = 0.02, TIP_TURN_MAX_DEG = 45.0, TIP_TURN_STEP_DEG = 5.0;
static const double TIP_SPREAD_S = 0.3;
/* A prop in the hand keeps this share of the height from the head; the
 * points sampled from the prop and from the head. */
static const double PROP_CLEARANCE = 0.03;
enum { PROP_POINTS = 300, HEAD_POINTS = 1200 };
/* The cup, in hand lengths: radius and height; the palm's centre along the
 * hand and its thickness. */
static const double CUP_RADIUS = 0.21, CUP_HEIGHT = 0.5, PALM_CENTRE = 0.42, PALM_THICKNESS = 0.12;
/* The cup stands on the table when its base would be this close to it
 * (hand lengths). */
static const double CUP_TABLE_SNAP = 0.35;
/* The default standing reach, in arm lengths L from the shoulder: a cup
 * this far from the shoulder (the elbow ends near 135 degrees), this much
 * below it and in from it. */
static const double TARGET_DISTANCE = 0.92, TARGET_DOWN = 0.32, TARGET_IN = 0.06;

static double smoothstep(double x) {
  x = x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x;
  return x * x * (3.0 - 2.0 * x);
}

/* --- the posed skeleton ------------------------------------------------------------- */

typedef struct skeleton {
  const intomo_character *c;
  size_t n;
  double *local;     /* 4 n: the local rotations in use */
  double *world;     /* 16 n: posed world matrices */
  /* When each world matrix was computed and each local rotation last
   * changed, on one clock that ticks at every change and computation: a
   * world matrix is current when it was computed after its local rotation
   * changed and after its parent's world matrix (so a turn makes stale only
   * the joints below the turned one). */
  unsigned long long *computed, *changed, clock;
  unsigned *checked; /* world[i] is known current when checked[i] == epoch */
  unsigned epoch;    /* ticks at every change */
  unsigned char *moved; /* below (or at) a joint the pose may turn */
} skeleton;

static int skeleton_make(skeleton *s, const intomo_character *c, const size_t *posed,
                         size_t posed_count) {
  memset(s, 0, sizeof *s);
  s->c = c;
  s->n = c->node_count;
  s->local = malloc(4 * s->n * sizeof *s->local);
  s->world = malloc(16 * s->n * sizeof *s->world);
  s->computed = calloc(s->n, sizeof *s->computed);
  s->changed = calloc(s->n, sizeof *s->changed);
  s->checked = calloc(s->n, sizeof *s->checked);
  s->moved = calloc(s->n, 1);
  if (!s->local || !s->world || !s->computed || !s->changed || !s->checked || !s->moved) return 0;
  for (size_t i = 0; i < s->n; i++) memcpy(s->local + 4 * i, c->nodes[i].local_rotation, 4 * sizeof(double));
  for (size_t k = 0; k < posed_count; k++)
    if (posed[k] < s->n) s->moved[posed[k]] = 1;
  /* Parents come in any order: repeat until nothing changes (depth passes,
   * bounded by the node count; each pass is linear). */
  for (size_t pass = 0, changed = 1; changed && pass <= s->n; pass++) {
    changed = 0;
    for (size_t i = 0; i < s->n; i++) {
      const long p = c->nodes[i].parent;
      if (!s->moved[i] && p >= 0 && s->moved[p]) {
        s->moved[i] = 1;
        changed = 1;
      }
    }
  }
  s->clock = 1;
  s->epoch = 1;
  return 1;
}

static void skeleton_free(skeleton *s) {
  free(s->local);
  free(s->world);
  free(s->computed);
  free(s->changed);
  free(s->checked);
  free(s->moved);
}

/* Node i's world matrix, its parent's being current: kept when it was
 * computed after its own change and after the parent's, else computed. */
static void world_update(skeleton *s, size_t i) {
  const intomo_character_node *nd = &s->c->nodes[i];
  const long p = nd->parent;
  const unsigned long long parent_time = p >= 0 && s->moved[p] ? s->computed[p] : 0;
  if (!(s->computed[i] > s->changed[i] && s->computed[i] > parent_time)) {
    double local[16];
    intomo_matrix_from_trs(nd->translation, s->local + 4 * i, nd->scale, local);
    if (p >= 0) intomo_matrix_multiply(s->moved[p] ? s->world + 16 * p : s->c->nodes[p].world, local,
                                s->world + 16 * i);
    else memcpy(s->world + 16 * i, local, sizeof local);
    s->computed[i] = ++s->clock;
  }
  s->checked[i] = s->epoch;
}

/* The node's posed world matrix. */
static const double *world_of(skeleton *s, size_t node) {
  if (!s->moved[node]) return s->c->nodes[node].world;
  if (s->checked[node] == s->epoch) return s->world + 16 * node;
  /* The chain up to a node that is known current or not moved, then down. */
  size_t chain[256], n = 0;
  long at = (long)node;
  for (; at >= 0 && n < 256; at = s->c->nodes[at].parent) {
    if (!s->moved[at] || s->checked[at] == s->epoch) break;
    chain[n++] = (size_t)at;
  }
  if (n == 256 && at >= 0) world_of(s, (size_t)at); /* a chain deeper than that: above it first */
  for (size_t k = n; k-- > 0;) world_update(s, chain[k]);
  return s->world + 16 * node;
}

static void position(skeleton *s, size_t node, double out[3]) {
  const double *m = world_of(s, node);
  out[0] = m[12];
  out[1] = m[13];
  out[2] = m[14];
}

static void world_rotation(skeleton *s, size_t node, double q[4]) {
  double scale[3];
  intomo_quaternion_of_matrix(world_of(s, node), q, scale);
}

static void parent_rotation(skeleton *s, size_t node, double q[4]) {
  const long p = s->c->nodes[node].parent;
  if (p < 0) intomo_quaternion_identity(q);
  else world_rotation(s, (size_t)p, q);
}

/* Sets node's local rotation so that its world rotation is wanted. */
static void set_world_rotation(skeleton *s, size_t node, const double wanted[4]) {
  double parent[4], inverse[4];
  parent_rotation(s, node, parent);
  intomo_quaternion_conjugate(parent, inverse);
  double *local = s->local + 4 * node;
  intomo_quaternion_multiply(inverse, wanted, local);
  intomo_quaternion_normalise(local);
  s->changed[node] = ++s->clock;
  s->epoch++;
}

/* Turns node by the world rotation delta (about its own position). */
static void turn(skeleton *s, size_t node, const double delta[4]) {
  double now[4], wanted[4];
  world_rotation(s, node, now);
  intomo_quaternion_multiply(delta, now, wanted);
  set_world_rotation(s, node, wanted);
}

/* Back to the rest for every node. */
static void skeleton_rest(skeleton *s) {
  for (size_t i = 0; i < s->n; i++) {
    double *local = s->local + 4 * i;
    const double *rest = s->c->nodes[i].local_rotation;
    if (!s->moved[i] || memcmp(local, rest, 4 * sizeof(double)) == 0) continue;
    memcpy(local, rest, 4 * sizeof(double));
    s->changed[i] = ++s->clock;
  }
  s->epoch++;
}

/* --- the arm ---------------------------------------------------------------------------- */

/* The hand point of a limb in the posed skeleton: the hand joint, or the
 * point beyond the elbow along the forearm. */
static void hand_point(skeleton *s, const intomo_limb *limb, double out[3]) {
  if (limb->hand != NONE) {
    position(s, limb->hand, out);
    return;
  }
  /* The rest offset from the forearm joint, carried by the forearm. */
  const double *m = world_of(s, limb->forearm);
  const double *r = s->c->nodes[limb->forearm].world;
  double rest_q[4], posed_q[4], scale[3], inverse[4], offset[3], local[3];
  intomo_quaternion_of_matrix(r, rest_q, scale);
  intomo_quaternion_of_matrix(m, posed_q, scale);
  for (int d = 0; d < 3; d++) offset[d] = limb->wrist_m[d] - r[12 + d];
  intomo_quaternion_conjugate(rest_q, inverse);
  intomo_quaternion_rotate(inverse, offset, local);
  intomo_quaternion_rotate(posed_q, local, offset);
  for (int d = 0; d < 3; d++) out[d] = m[12 + d] + offset[d];
}

/* b: the unit vector perpendicular to a towards the pole. */
static void towards_pole(const double a[3], const double pole_in[3], double b[3]) {
  double pole[3];
  memcpy(pole, pole_in, sizeof pole);
  static const double fallbacks[2][3] = {{0.0, 0.0, 1.0}, {1.0, 0.0, 0.0}};
  for (int attempt = 0;; attempt++) {
    intomo_normalise3(pole);
    intomo_reject3(pole, a, b);
    if (intomo_normalise3(b) > 1e-6 || attempt == 2) break;
    memcpy(pole, fallbacks[attempt], sizeof pole);
  }
}

/* The bend plane's normal of an arm with upper arm u and forearm v: u x v,
 * or for a straight arm b x u with b towards the pole. */
static void bend_normal(const double u[3], const double v[3], const double pole[3], double n[3]) {
  intomo_cross3(u, v, n);
  if (intomo_normalise3(n) > 1e-4) return;
  double b[3];
  towards_pole(u, pole, b);
  intomo_cross3(b, u, n);
  intomo_normalise3(n);
}

typedef struct arm_solution {
  double distance_m;  /* shoulder to the hand point */
  double elbow_deg;   /* the interior angle */
  int out_of_reach;   /* 1 beyond, -1 nearer than the arm folds */
} arm_solution;

/* Two-bone IK: turns the upper arm and the forearm of limb so that its
 * hand point is at target, the elbow toward pole. The rest frame of the
 * arm (its bones and bend plane) as the posed parents carry it is turned
 * onto the posed one; the forearm turns about the elbow's hinge only. */
static void solve_arm(skeleton *s, const intomo_limb *limb, const double target[3],
                      const double pole[3], arm_solution *out) {
  const double l1 = limb->upper_arm_m, l2 = limb->forearm_m;
  double shoulder[3], elbow0[3], wrist0[3];
  position(s, limb->upper_arm, shoulder);
  position(s, limb->forearm, elbow0);
  hand_point(s, limb, wrist0);
  double u0[3], v0[3], n0[3];
  for (int d = 0; d < 3; d++) {
    u0[d] = elbow0[d] - shoulder[d];
    v0[d] = wrist0[d] - elbow0[d];
  }
  intomo_normalise3(u0);
  intomo_normalise3(v0);
  bend_normal(u0, v0, pole, n0);
  double a[3];
  for (int d = 0; d < 3; d++) a[d] = target[d] - shoulder[d];
  double distance = intomo_normalise3(a);
  out->distance_m = distance;
  out->out_of_reach = distance > l1 + l2 + 1e-9 * (l1 + l2) ? 1
                      : distance < fabs(l1 - l2) - 1e-9 * (l1 + l2) ? -1
                                                                    : 0;
  if (!(distance > 0.0)) {
    memcpy(a, u0, sizeof a);
    distance = fabs(l1 - l2);
  }
  distance = fmin(fmax(distance, fabs(l1 - l2)), l1 + l2);
  double b[3];
  towards_pole(a, pole, b);
  double cos_shoulder = (l1 * l1 + distance * distance - l2 * l2) / (2.0 * l1 * distance);
  cos_shoulder = fmax(-1.0, fmin(1.0, cos_shoulder));
  const double sin_shoulder = sqrt(1.0 - cos_shoulder * cos_shoulder);
  double u1[3], elbow[3], v1[3], n1[3], wrist[3];
  for (int d = 0; d < 3; d++) {
    u1[d] = cos_shoulder * a[d] + sin_shoulder * b[d];
    elbow[d] = shoulder[d] + l1 * u1[d];
    wrist[d] = shoulder[d] + distance * a[d];
    v1[d] = wrist[d] - elbow[d];
  }
  intomo_normalise3(v1);
  bend_normal(u1, v1, pole, n1);
  double r1[4];
  intomo_quaternion_align_frames(u0, n0, u1, n1, r1);
  turn(s, limb->upper_arm, r1);
  /* The forearm, carried by the upper arm, about the hinge onto v1. */
  double elbow_now[3], wrist_now[3], v[3], axis_check[3];
  position(s, limb->forearm, elbow_now);
  hand_point(s, limb, wrist_now);
  for (int d = 0; d < 3; d++) v[d] = wrist_now[d] - elbow_now[d];
  intomo_normalise3(v);
  intomo_cross3(v, v1, axis_check);
  const double angle = atan2(intomo_dot3(axis_check, n1), intomo_dot3(v, v1));
  double r2[4];
  intomo_quaternion_axis_angle(n1, angle, r2);
  turn(s, limb->forearm, r2);
  double back[3];
  for (int d = 0; d < 3; d++) back[d] = -u1[d];
  out->elbow_deg = intomo_angle3(back, v1) / DEG;
}

static void pole_of(const intomo_character *c, intomo_arm_side side, double pole[3]) {
  const double sign = side == c->side ? 1.0 : -1.0;
  for (int d = 0; d < 3; d++)
    pole[d] = -POLE_DOWN * c->up[d] + POLE_OUT * sign * c->outward[d] - POLE_BACK * c->forward[d];
}

/* --- the hanging arm ------------------------------------------------------------------- */

/* The body's surface away from the arms, at rest: its points (at most
 * OBSTACLE_POINTS of them, evenly), and its capsules. */
enum { OBSTACLE_POINTS = 16000 };
typedef struct obstacles {
  const intomo_character *c;
  double *points; /* 3 n */
  size_t count;
  /* A grid over the points for queries near a point: cells of cell_m from
   * origin, dims of them; cell k holds points order[start[k] .. start[k+1]). */
  double origin[3], cell_m;
  int dims[3];
  size_t *start;
  size_t *order;
} obstacles;

enum { GRID_CELLS_PER_SIDE = 48 };

/* The grid over o's points (none when it has none). */
static int obstacles_grid(obstacles *o) {
  o->start = NULL;
  o->order = NULL;
  if (o->count == 0) return 1;
  double lo[3], hi[3];
  for (int d = 0; d < 3; d++) lo[d] = hi[d] = o->points[d];
  for (size_t i = 0; i < o->count; i++)
    for (int d = 0; d < 3; d++) {
      lo[d] = fmin(lo[d], o->points[3 * i + d]);
      hi[d] = fmax(hi[d], o->points[3 * i + d]);
    }
  double extent = 0.0;
  for (int d = 0; d < 3; d++) extent = fmax(extent, hi[d] - lo[d]);
  o->cell_m = extent > 0.0 ? extent / GRID_CELLS_PER_SIDE : 1.0;
  size_t cells = 1;
  for (int d = 0; d < 3; d++) {
    o->origin[d] = lo[d];
    o->dims[d] = (int)floor((hi[d] - lo[d]) / o->cell_m) + 1;
    cells *= (size_t)o->dims[d];
  }
  o->start = calloc(cells + 1, sizeof *o->start);
  o->order = malloc(o->count * sizeof *o->order);
  size_t *cell_of = malloc(o->count * sizeof *cell_of);
  if (!o->start || !o->order || !cell_of) {
    free(cell_of);
    return 0;
  }
  for (size_t i = 0; i < o->count; i++) {
    int k[3];
    for (int d = 0; d < 3; d++) {
      k[d] = (int)floor((o->points[3 * i + d] - o->origin[d]) / o->cell_m);
      k[d] = k[d] < 0 ? 0 : k[d] >= o->dims[d] ? o->dims[d] - 1 : k[d];
    }
    cell_of[i] = ((size_t)k[2] * (size_t)o->dims[1] + (size_t)k[1]) * (size_t)o->dims[0] + (size_t)k[0];
    o->start[cell_of[i] + 1]++;
  }
  for (size_t k = 0; k < cells; k++) o->start[k + 1] += o->start[k];
  size_t *fill = malloc((cells + 1) * sizeof *fill);
  if (!fill) {
    free(cell_of);
    return 0;
  }
  memcpy(fill, o->start, (cells + 1) * sizeof *fill);
  for (size_t i = 0; i < o->count; i++) o->order[fill[cell_of[i]]++] = i;
  free(fill);
  free(cell_of);
  return 1;
}

static int is_on_arm(const intomo_character *c, size_t node) {
  for (int s = 0; s < 2; s++) {
    const size_t u = c->limbs[s].upper_arm;
    if (u == NONE) continue;
    for (long at = (long)node; at >= 0; at = c->nodes[at].parent)
      if ((size_t)at == u) return 1;
  }
  return 0;
}

static int obstacles_make(obstacles *o, const intomo_character *c) {
  o->c = c;
  o->count = 0;
  o->points = NULL;
  o->start = o->order = NULL;
  if (c->surface_kind == INTOMO_SURFACE_CAPSULES || c->surface_count == 0) return 1;
  const size_t step = c->surface_count > OBSTACLE_POINTS ? c->surface_count / OBSTACLE_POINTS + 1 : 1;
  o->points = malloc(3 * (c->surface_count / step + 1) * sizeof *o->points);
  if (!o->points) return 0;
  for (size_t i = 0; i < c->surface_count; i += step) {
    if (c->surface[i].joint >= c->node_count || is_on_arm(c, c->surface[i].joint)) continue;
    for (int d = 0; d < 3; d++) o->points[3 * o->count + d] = c->surface[i].position_m[d];
    o->count++;
  }
  return obstacles_grid(o);
}

static void obstacles_free(obstacles *o) {
  free(o->points);
  free(o->start);
  free(o->order);
}

/* The distance from p to the body's surface away from the arms, at rest. */
static double clearance(const obstacles *o, const double p[3]) {
  double best = INFINITY;
  for (size_t i = 0; i < o->count; i++) {
    const double *q = o->points + 3 * i;
    const double d[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
    best = fmin(best, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  }
  best = sqrt(best);
  for (size_t i = 0; i < o->c->capsule_count && o->count == 0; i++) {
    const intomo_body_capsule *k = &o->c->capsules[i];
    best = fmin(best, intomo_segment_distance3(p, k->a_m, k->b_m, NULL) - k->radius_m);
  }
  return best;
}

/* How an arm hangs: out from vertical, forward, and the elbow's bend. */
typedef struct hang {
  double out_deg, forward_deg, elbow_deg;
} hang;

/* The hanging arm's elbow, hand point and fingertip. */
static void hanging_points(const intomo_character *c, const intomo_limb *limb, double out_sign,
                           const double shoulder[3], const hang *h, double elbow[3],
                           double hand[3], double tip[3]) {
  double down[3], axis_out[3], d1[3], q[4], lateral[3];
  for (int d = 0; d < 3; d++) {
    down[d] = -c->up[d];
    lateral[d] = out_sign * c->outward[d];
  }
  intomo_cross3(down, lateral, axis_out); /* turning down toward lateral */
  intomo_normalise3(axis_out);
  intomo_quaternion_axis_angle(axis_out, h->out_deg * DEG, q);
  intomo_quaternion_rotate(q, down, d1);
  double axis_forward[3];
  intomo_cross3(down, c->forward, axis_forward);
  intomo_normalise3(axis_forward);
  intomo_quaternion_axis_angle(axis_forward, h->forward_deg * DEG, q);
  intomo_quaternion_rotate(q, d1, d1);
  double d2[3];
  intomo_quaternion_axis_angle(axis_forward, h->elbow_deg * DEG, q);
  intomo_quaternion_rotate(q, d1, d2);
  for (int d = 0; d < 3; d++) {
    elbow[d] = shoulder[d] + limb->upper_arm_m * d1[d];
    hand[d] = elbow[d] + limb->forearm_m * d2[d];
    tip[d] = hand[d] + limb->hand_length_m * d2[d];
  }
}

/* Whether p is at least margin from the body away from the arms (stops at
 * the first point nearer). */
static int clear_by(const obstacles *o, const double p[3], double margin) {
  const double m2 = margin * margin;
  if (o->count > 0 && o->start) {
    /* The cells within margin of p. */
    int lo[3], hi[3];
    for (int d = 0; d < 3; d++) {
      lo[d] = (int)floor((p[d] - margin - o->origin[d]) / o->cell_m);
      hi[d] = (int)floor((p[d] + margin - o->origin[d]) / o->cell_m);
      if (hi[d] < 0 || lo[d] >= o->dims[d]) return 1; /* beyond the grid by more than margin */
      lo[d] = lo[d] < 0 ? 0 : lo[d];
      hi[d] = hi[d] >= o->dims[d] ? o->dims[d] - 1 : hi[d];
    }
    for (int z = lo[2]; z <= hi[2]; z++)
      for (int y = lo[1]; y <= hi[1]; y++)
        for (int x = lo[0]; x <= hi[0]; x++) {
          const size_t k = ((size_t)z * (size_t)o->dims[1] + (size_t)y) * (size_t)o->dims[0] + (size_t)x;
          for (size_t m = o->start[k]; m < o->start[k + 1]; m++) {
            const double *q = o->points + 3 * o->order[m];
            const double d[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
            if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < m2) return 0;
          }
        }
    return 1;
  }
  for (size_t i = 0; i < o->c->capsule_count && o->count == 0; i++) {
    const intomo_body_capsule *k = &o->c->capsules[i];
    if (intomo_segment_distance3(p, k->a_m, k->b_m, NULL) - k->radius_m < margin) return 0;
  }
  return 1;
}

typedef struct hang_candidate {
  hang h;
  double cost;
} hang_candidate;

static int compare_hangs(const void *a, const void *b) {
  const double x = ((const hang_candidate *)a)->cost, y = ((const hang_candidate *)b)->cost;
  return x < y ? -1 : x > y;
}

/* The most natural hang (the arm nearest vertical, the elbow least bent)
 * whose elbow, hand and fingers clear the body: the candidates tried from
 * the most natural on; the clearest one when none does. */
static hang hanging_pose(const intomo_character *c, const intomo_limb *limb, double out_sign,
                         const double shoulder[3], const obstacles *body) {
  static const double OUT[] = {6, 9, 12, 15, 18, 21, 24, 27, 30};
  static const double FORWARD[] = {4, 9, 14, 19, 24};
  static const double ELBOW[] = {20, 30};
  enum { MAX_HANGS = 9 * 5 * 2 };
  hang_candidate candidates[MAX_HANGS];
  size_t n = 0;
  for (size_t e = 0; e < sizeof ELBOW / sizeof *ELBOW; e++)
    for (size_t f = 0; f < sizeof FORWARD / sizeof *FORWARD; f++)
      for (size_t o = 0; o < sizeof OUT / sizeof *OUT; o++) {
        const hang h = {OUT[o], FORWARD[f], ELBOW[e]};
        /* The upper arm within HANG_OUT_MAX_DEG of vertical. */
        if (acos(cos(h.out_deg * DEG) * cos(h.forward_deg * DEG)) > HANG_OUT_MAX_DEG * DEG) continue;
        candidates[n].h = h;
        candidates[n++].cost = h.out_deg + 0.8 * (h.forward_deg - FORWARD[0]) +
                               0.3 * (h.elbow_deg - ELBOW[0]);
      }
  qsort(candidates, n, sizeof *candidates, compare_hangs);
  const double margin = HANG_CLEARANCE * c->height_m;
  for (size_t k = 0; k < n; k++) {
    double elbow[3], hand[3], tip[3], mid[3];
    hanging_points(c, limb, out_sign, shoulder, &candidates[k].h, elbow, hand, tip);
    for (int d = 0; d < 3; d++) mid[d] = 0.5 * (hand[d] + tip[d]);
    if (clear_by(body, hand, margin) && clear_by(body, tip, margin) &&
        clear_by(body, mid, margin) && clear_by(body, elbow, margin))
      return candidates[k].h;
  }
  hang clearest = {HANG_OUT_MIN_DEG, HANG_FORWARD_DEG, HANG_ELBOW_DEG};
  double most = -INFINITY;
  for (size_t k = 0; k < n; k++) {
    double elbow[3], hand[3], tip[3], mid[3];
    hanging_points(c, limb, out_sign, shoulder, &candidates[k].h, elbow, hand, tip);
    for (int d = 0; d < 3; d++) mid[d] = 0.5 * (hand[d] + tip[d]);
    const double clear = fmin(fmin(clearance(body, elbow), clearance(body, hand)),
                              fmin(clearance(body, mid), clearance(body, tip)));
    if (clear > most) {
      most = clear;
      clearest = candidates[k].h;
    }
  }
  return clearest;
}

/* The path keeps this share of the height from the body. */
static const double PATH_CLEARANCE = 0.02;
enum { PATH_OBSTACLE_POINTS = 16000 };

intomo_status intomo_pose_obstacles(const intomo_character *c, intomo_fit_obstacle **out,
                                    size_t *count, double *clearance_m, intomo_error *err) {
  *out = NULL;
  *count = 0;
  *clearance_m = 0.0;
  if (!c || !c->nodes) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pose: no body");
  if (c->stance == INTOMO_SEATED) return INTOMO_OK;
  obstacles body;
  if (!obstacles_make(&body, c)) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "pose: out of memory");
  const size_t step = body.count > PATH_OBSTACLE_POINTS ? body.count / PATH_OBSTACLE_POINTS + 1 : 1;
  const size_t n = body.count / step + 1 + c->capsule_count;
  intomo_fit_obstacle *o = malloc(n * sizeof *o);
  if (!o) {
    obstacles_free(&body);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "pose: out of memory");
  }
  size_t k = 0;
  for (size_t i = 0; i < body.count; i += step) {
    memcpy(o[k].a_m, body.points + 3 * i, 3 * sizeof(double));
    memcpy(o[k].b_m, body.points + 3 * i, 3 * sizeof(double));
    o[k++].radius_m = 0.0;
  }
  if (body.count == 0)
    for (size_t i = 0; i < c->capsule_count; i++) {
      memcpy(o[k].a_m, c->capsules[i].a_m, sizeof o[k].a_m);
      memcpy(o[k].b_m, c->capsules[i].b_m, sizeof o[k].b_m);
      o[k++].radius_m = c->capsules[i].radius_m;
    }
  obstacles_free(&body);
  if (k == 0) {
    free(o);
    return INTOMO_OK;
  }
  *out = o;
  *count = k;
  *clearance_m = PATH_CLEARANCE * c->height_m;
  return INTOMO_OK;
}

void intomo_pose_hanging_hand(const intomo_character *c, intomo_arm_side side, double hand_m[3]) {
  const intomo_limb *limb = &c->limbs[side == INTOMO_ARM_LEFT ? 1 : 0];
  double elbow[3], tip[3];
  const double sign = side == c->side ? 1.0 : -1.0;
  obstacles body;
  const int ok = obstacles_make(&body, c);
  const hang h = ok ? hanging_pose(c, limb, sign, limb->shoulder_m, &body)
                    : (hang){HANG_OUT_MIN_DEG, HANG_FORWARD_DEG, HANG_ELBOW_DEG};
  obstacles_free(&body);
  hanging_points(c, limb, sign, limb->shoulder_m, &h, elbow, hand_m, tip);
}

void intomo_pose_default_reach(const intomo_character *c, intomo_fit_endpoints *out) {
  memset(out, 0, sizeof *out);
  if (!c) return;
  if (c->stance == INTOMO_SEATED) {
    intomo_fit_endpoints_default(out);
    return;
  }
  const intomo_limb *arm = intomo_character_arm(c);
  const double L = intomo_character_reach_m(c);
  const double forward = sqrt(TARGET_DISTANCE * TARGET_DISTANCE - TARGET_DOWN * TARGET_DOWN -
                              TARGET_IN * TARGET_IN);
  for (int d = 0; d < 3; d++)
    out->target_m[d] = arm->shoulder_m[d] - TARGET_DOWN * L * c->up[d] +
                       forward * L * c->forward[d] - TARGET_IN * L * c->outward[d];
  intomo_pose_hanging_hand(c, c->side, out->start_m);
}

/* --- the grasp and the cup --------------------------------------------------------------- */

/* The side grasp's world directions for a reach from the shoulder to the
 * target: fingers forward along the level direction from the shoulder
 * (tilted down a little), palm toward the body's midline. */
static void grasp_directions(const intomo_character *c, const intomo_limb *arm,
                             const double target[3], double fingers[3], double palm[3]) {
  double level[3];
  for (int d = 0; d < 3; d++) level[d] = target[d] - arm->shoulder_m[d];
  intomo_reject3(level, c->up, level);
  if (!(intomo_normalise3(level) > 1e-9)) memcpy(level, c->forward, sizeof level);
  for (int d = 0; d < 3; d++)
    fingers[d] = cos(GRASP_DOWN_DEG * DEG) * level[d] - sin(GRASP_DOWN_DEG * DEG) * c->up[d];
  double medial[3];
  for (int d = 0; d < 3; d++) medial[d] = -c->outward[d];
  intomo_reject3(medial, fingers, palm);
  intomo_normalise3(palm);
}

void intomo_pose_cup(const intomo_character *c, const intomo_fit_endpoints *e, double base_m[3],
                     double *radius_m, double *height_m) {
  const intomo_limb *arm = intomo_character_arm(c);
  const double hand = arm->hand_length_m > 0.0 ? arm->hand_length_m : 0.1 * intomo_character_reach_m(c);
  double fingers[3], palm[3];
  grasp_directions(c, arm, e->target_m, fingers, palm);
  *radius_m = CUP_RADIUS * hand;
  *height_m = CUP_HEIGHT * hand;
  double centre[3];
  for (int d = 0; d < 3; d++)
    centre[d] = e->target_m[d] + PALM_CENTRE * hand * fingers[d] +
                (0.5 * PALM_THICKNESS * hand + *radius_m) * palm[d];
  for (int d = 0; d < 3; d++) base_m[d] = centre[d] - 0.5 * *height_m * c->up[d];
  if (c->stance == INTOMO_SEATED) {
    const double above = intomo_dot3(base_m, c->up) - c->table_height_m;
    if (fabs(above) < CUP_TABLE_SNAP * hand)
      for (int d = 0; d < 3; d++) base_m[d] -= above * c->up[d];
  }
}

/* --- the trunk --------------------------------------------------------------------------- */

typedef struct trunk_plan {
  double amount;       /* 0 .. 1 of the maxima at the end */
  double lean_axis[3]; /* up turned toward forward */
  double turn_axis[3]; /* outward turned toward forward */
} trunk_plan;

/* Leans the spine and turns the clavicle by amount (0 .. 1 of the maxima). */
static void pose_trunk(skeleton *s, const trunk_plan *plan, double amount) {
  const intomo_character *c = s->c;
  if (!(amount > 0.0)) return;
  if (c->spine_count > 0) {
    double lean[4], twist[4], step[4];
    intomo_quaternion_axis_angle(plan->lean_axis, amount * LEAN_MAX_DEG * DEG / (double)c->spine_count, lean);
    intomo_quaternion_axis_angle(plan->turn_axis, amount * TURN_MAX_DEG * DEG / (double)c->spine_count, twist);
    intomo_quaternion_multiply(twist, lean, step);
    for (size_t k = 0; k < c->spine_count; k++) turn(s, c->spine[k], step);
  }
  const intomo_limb *arm = intomo_character_arm(c);
  if (arm->clavicle != NONE) {
    double q[4];
    intomo_quaternion_axis_angle(plan->turn_axis, amount * CLAVICLE_MAX_DEG * DEG, q);
    turn(s, arm->clavicle, q);
  }
}

/* How much of the trunk's help the target needs: the amount at which the
 * shoulder is as far from the target as an arm bent to HELP_ELBOW_DEG spans
 * (0 when it is already nearer; 1 at most). */
static double trunk_amount(skeleton *s, trunk_plan *plan, const double target[3]) {
  const intomo_character *c = s->c;
  const intomo_limb *arm = intomo_character_arm(c);
  const double l1 = arm->upper_arm_m, l2 = arm->forearm_m;
  const double want = sqrt(l1 * l1 + l2 * l2 - 2.0 * l1 * l2 * cos(HELP_ELBOW_DEG * DEG));
  intomo_cross3(c->up, c->forward, plan->lean_axis);
  intomo_normalise3(plan->lean_axis);
  intomo_cross3(c->outward, c->forward, plan->turn_axis);
  intomo_normalise3(plan->turn_axis);
  double shoulder[3];
  skeleton_rest(s);
  position(s, arm->upper_arm, shoulder);
  if (intomo_distance3(shoulder, target) <= want) return 0.0;
  double lo = 0.0, hi = 1.0;
  skeleton_rest(s);
  pose_trunk(s, plan, 1.0);
  position(s, arm->upper_arm, shoulder);
  skeleton_rest(s);
  if (intomo_distance3(shoulder, target) > want) return 1.0;
  for (int it = 0; it < 40; it++) {
    const double mid = 0.5 * (lo + hi);
    pose_trunk(s, plan, mid);
    position(s, arm->upper_arm, shoulder);
    skeleton_rest(s);
    if (intomo_distance3(shoulder, target) > want) lo = mid;
    else hi = mid;
  }
  return hi;
}

/* --- the hand and the head ------------------------------------------------------------- */

/* The hand's axis and palm normal in the hand joint's own frame. */
static void hand_local_axes(const intomo_character *c, const intomo_limb *limb, double axis[3],
                            double palm[3]) {
  double rest[4], scale[3], inverse[4];
  intomo_quaternion_of_matrix(c->nodes[limb->hand].world, rest, scale);
  intomo_quaternion_conjugate(rest, inverse);
  intomo_quaternion_rotate(inverse, limb->hand_axis, axis);
  intomo_quaternion_rotate(inverse, limb->palm_normal, palm);
}

/* Keeps the hand's world rotation q within the wrist's limits: its axis
 * within WRIST_BEND_MAX_DEG of the forearm's line, its twist about that
 * axis within WRIST_TWIST_MAX_DEG of the relaxed hand's. */
static void limit_wrist(const double forearm_dir[3], const double relaxed[4],
                        const double axis_local[3], const double palm_local[3], double q[4]) {
  double axis[3];
  intomo_quaternion_rotate(q, axis_local, axis);
  const double bend = intomo_angle3(forearm_dir, axis);
  if (bend > WRIST_BEND_MAX_DEG * DEG) {
    double hinge[3], back[4];
    intomo_cross3(axis, forearm_dir, hinge);
    if (intomo_normalise3(hinge) > 1e-9) {
      intomo_quaternion_axis_angle(hinge, bend - WRIST_BEND_MAX_DEG * DEG, back);
      intomo_quaternion_multiply(back, q, q);
      intomo_quaternion_rotate(q, axis_local, axis);
    }
  }
  /* The twist: the palm against the relaxed palm, both seen along the axis
   * (the relaxed one carried onto this axis by the shortest turn). */
  double relaxed_axis[3], relaxed_palm[3], carry[4], palm[3];
  intomo_quaternion_rotate(relaxed, axis_local, relaxed_axis);
  intomo_quaternion_rotate(relaxed, palm_local, relaxed_palm);
  intomo_quaternion_between(relaxed_axis, axis, carry);
  intomo_quaternion_rotate(carry, relaxed_palm, relaxed_palm);
  intomo_quaternion_rotate(q, palm_local, palm);
  double cross[3];
  intomo_cross3(relaxed_palm, palm, cross);
  const double twist = atan2(intomo_dot3(cross, axis), intomo_dot3(relaxed_palm, palm));
  if (fabs(twist) > WRIST_TWIST_MAX_DEG * DEG) {
    double back[4];
    const double excess = twist > 0 ? twist - WRIST_TWIST_MAX_DEG * DEG
                                    : twist + WRIST_TWIST_MAX_DEG * DEG;
    intomo_quaternion_axis_angle(axis, -excess, back);
    intomo_quaternion_multiply(back, q, q);
  }
  intomo_quaternion_normalise(q);
}

/* The head's forward in its own frame: the body's forward at rest. */
static void head_local_forward(const intomo_character *c, double forward[3]) {
  double rest[4], scale[3], inverse[4];
  intomo_quaternion_of_matrix(c->nodes[c->head].world, rest, scale);
  intomo_quaternion_conjugate(rest, inverse);
  intomo_quaternion_rotate(inverse, c->forward, forward);
}

/* Turns the neck and head by share g of the turn that points the head's
 * forward at the cup (at most GAZE_MAX_DEG). Returns the turn. */
static double pose_gaze(skeleton *s, const double cup[3], double g) {
  const intomo_character *c = s->c;
  if (c->head == NONE) return 0.0;
  double local_forward[3], q[4], forward[3], head[3], toward[3];
  head_local_forward(c, local_forward);
  world_rotation(s, c->head, q);
  intomo_quaternion_rotate(q, local_forward, forward);
  position(s, c->head, head);
  for (int d = 0; d < 3; d++) toward[d] = cup[d] - head[d];
  double full[4];
  intomo_quaternion_between(forward, toward, full);
  const double angle = intomo_quaternion_angle(full);
  if (angle > GAZE_MAX_DEG * DEG) {
    double id[4];
    intomo_quaternion_identity(id);
    intomo_quaternion_slerp(id, full, GAZE_MAX_DEG * DEG / angle, full);
  }
  double id[4], part[4], whole[4];
  intomo_quaternion_identity(id);
  intomo_quaternion_slerp(id, full, g, whole);
  double head_wanted[4];
  intomo_quaternion_multiply(whole, q, head_wanted);
  if (c->neck != NONE) {
    intomo_quaternion_slerp(id, full, g * NECK_SHARE, part);
    turn(s, c->neck, part);
  }
  set_world_rotation(s, c->head, head_wanted);
  return g * fmin(angle, GAZE_MAX_DEG * DEG) / DEG;
}

/* --- the tracks ------------------------------------------------------------------------- */

/* The joints whose rest the clip holds: every skin's joint, every node the
 * file's animations move, and for a body without skins the nodes of its
 * skeleton (the hips and below, but the meshes' own nodes). */
static int is_held(const intomo_character *c, size_t i) {
  const intomo_character_node *n = &c->nodes[i];
  if (n->is_joint || n->animated) return 1;
  if (c->skin_count > 0 || c->hips == NONE) return 0;
  for (long at = (long)i; at >= 0; at = c->nodes[at].parent)
    if ((size_t)at == c->hips) return 1;
  return 0;
}

static int add_track(intomo_pose *p, size_t capacity, size_t node, intomo_pose_channel channel,
                     double *values, const double *held) {
  if (p->track_count == capacity) return 0;
  intomo_pose_track *t = &p->tracks[p->track_count++];
  t->node = node;
  t->channel = channel;
  t->values = values;
  memset(t->held, 0, sizeof t->held);
  if (held) memcpy(t->held, held, (channel == INTOMO_POSE_ROTATION ? 4 : 3) * sizeof(double));
  return 1;
}

void intomo_pose_destroy(intomo_pose *pose) {
  if (!pose) return;
  for (size_t i = 0; i < pose->track_count; i++) free(pose->tracks[i].values);
  free(pose->tracks);
  memset(pose, 0, sizeof *pose);
}

intomo_status intomo_pose_check_target(const intomo_character *c, const intomo_fit_endpoints *e,
                                       intomo_error *err) {
  if (!c || !e || !c->nodes) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pose: no body");
  const intomo_limb *arm = intomo_character_arm(c);
  const size_t posed[3] = {arm->clavicle, c->spine_count ? c->spine[0] : NONE, arm->upper_arm};
  skeleton s;
  if (!skeleton_make(&s, c, posed, 3)) {
    skeleton_free(&s);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "pose: out of memory");
  }
  trunk_plan plan;
  trunk_amount(&s, &plan, e->target_m);
  pose_trunk(&s, &plan, 1.0);
  double shoulder[3];
  position(&s, arm->upper_arm, shoulder);
  skeleton_free(&s);
  const double reach = arm->upper_arm_m + arm->forearm_m;
  const double far = intomo_distance3(shoulder, e->target_m);
  const double near = intomo_distance3(arm->shoulder_m, e->target_m);
  if (far > reach * (1.0 + 1e-9))
    return intomo_error_set(err, INTOMO_ERR_OUT_OF_REACH,
                            "the target %.4g, %.4g, %.4g is %.4g from the shoulder %s, beyond the "
                            "arm's reach of %.4g even with the body leaning toward it",
                            e->target_m[0], e->target_m[1], e->target_m[2], near,
                            c->nodes[arm->upper_arm].name, reach);
  if (near < fabs(arm->upper_arm_m - arm->forearm_m))
    return intomo_error_set(err, INTOMO_ERR_OUT_OF_REACH,
                            "the target %.4g, %.4g, %.4g is %.4g from the shoulder %s, nearer than "
                            "the arm can fold (%.4g)",
                            e->target_m[0], e->target_m[1], e->target_m[2], near,
                            c->nodes[arm->upper_arm].name,
                            fabs(arm->upper_arm_m - arm->forearm_m));
  return INTOMO_OK;
}

typedef struct pose_plan {
  const intomo_character *c;
  const intomo_limb *arm, *idle;
  int body;
  trunk_plan trunk;
  double trunk_amount;
  double pole[3], idle_pole[3];
  double cup[3];             /* the cup's centre: where the head looks */
  double grasp[4];           /* the hand's world rotation at the end */
  double relaxed_local[4];   /* the hand's local rotation at the start */
  double hand_axis[3], palm[3]; /* the hand's axes in its own frame */
  hang idle_hang;
  double gaze_s;
  double target[3];          /* the hand's end */
  const obstacles *body_points; /* the body away from the arms, at rest */
  double prop_twist_deg;     /* the grasp's turn that keeps a prop clear of the head */
} pose_plan;

/* Poses every joint for one key; fills the arm's solution. */
static void pose_key(skeleton *s, const pose_plan *plan, double time_s, double progress,
                     const double hand_at[3], double tip_turn_deg, arm_solution *solution,
                     double *head_turn) {
  const intomo_character *c = s->c;
  skeleton_rest(s);
  const double w = smoothstep(progress);
  if (plan->body) pose_trunk(s, &plan->trunk, plan->trunk_amount * w);
  solve_arm(s, plan->arm, hand_at, plan->pole, solution);
  if (plan->body && plan->idle) {
    double shoulder[3], elbow[3], hand[3], tip[3];
    position(s, plan->idle->upper_arm, shoulder);
    hanging_points(c, plan->idle, -1.0, shoulder, &plan->idle_hang, elbow, hand, tip);
    arm_solution ignored;
    solve_arm(s, plan->idle, hand, plan->idle_pole, &ignored);
  }
  *head_turn = 0.0;
  if (plan->body && c->head != NONE) {
    const double g = smoothstep(time_s / plan->gaze_s);
    *head_turn = pose_gaze(s, plan->cup, g);
  }
  if (plan->body && plan->arm->hand != NONE) {
    /* The hand: relaxed (carried by the forearm) to the grasp. */
    double parent[4], relaxed[4], q[4];
    parent_rotation(s, plan->arm->hand, parent);
    intomo_quaternion_multiply(parent, plan->relaxed_local, relaxed);
    const double blend = smoothstep((progress - GRASP_FROM) / (GRASP_TO - GRASP_FROM));
    intomo_quaternion_slerp(relaxed, plan->grasp, blend, q);
    double elbow[3], wrist[3], forearm[3];
    position(s, plan->arm->forearm, elbow);
    position(s, plan->arm->hand, wrist);
    for (int d = 0; d < 3; d++) forearm[d] = wrist[d] - elbow[d];
    intomo_normalise3(forearm);
    if (tip_turn_deg > 0.0) {
      /* Turn the fingers out and forward, away from the body's midline. */
      double axis_world[3], away[3], hinge[3], turn_q[4];
      intomo_quaternion_rotate(q, plan->hand_axis, axis_world);
      for (int d = 0; d < 3; d++) away[d] = c->outward[d] + 0.5 * c->forward[d];
      intomo_reject3(away, axis_world, away);
      intomo_cross3(axis_world, away, hinge);
      if (intomo_normalise3(hinge) > 1e-9) {
        intomo_quaternion_axis_angle(hinge, tip_turn_deg * DEG, turn_q);
        intomo_quaternion_multiply(turn_q, q, q);
      }
    }
    limit_wrist(forearm, relaxed, plan->hand_axis, plan->palm, q);
    set_world_rotation(s, plan->arm->hand, q);
  }
}

/* How far (degrees, in steps of TIP_TURN_STEP_DEG up to TIP_TURN_MAX_DEG)
 * the fingers must turn out and forward at this key to clear the body; 0
 * when they do already. */
static double tip_turn_needed(skeleton *s, const pose_plan *plan, double time_s, double progress,
                              const double hand_at[3]) {
  if (!plan->body || plan->arm->hand == NONE || !plan->body_points || plan->body_points->count == 0)
    return 0.0;
  const double margin = TIP_CLEARANCE * s->c->height_m;
  for (double turn = 0.0; turn <= TIP_TURN_MAX_DEG + 1e-9; turn += TIP_TURN_STEP_DEG) {
    arm_solution solution;
    double head_turn, q[4], axis_world[3], wrist[3];
    pose_key(s, plan, time_s, progress, hand_at, turn, &solution, &head_turn);
    world_rotation(s, plan->arm->hand, q);
    position(s, plan->arm->hand, wrist);
    intomo_quaternion_rotate(q, plan->hand_axis, axis_world);
    /* Points along the hand to its tip. */
    static const double ALONG[] = {0.3, 0.6, 1.0};
    int clear = 1;
    for (size_t k = 0; k < sizeof ALONG / sizeof *ALONG && clear; k++) {
      double p[3];
      for (int d = 0; d < 3; d++) p[d] = wrist[d] + ALONG[k] * plan->arm->hand_length_m * axis_world[d];
      clear = clear_by(plan->body_points, p, margin);
    }
    if (clear)
      return turn;
  }
  return TIP_TURN_MAX_DEG;
}

/* --- a prop in the hand, clear of the head --------------------------------------------- */

/* Points carried rigidly by a joint, in its rest frame. */
typedef struct carried {
  size_t joint;
  double *local; /* 3 count */
  size_t count;
} carried;

/* The rest world matrix's inverse (rotation, uniform or not, and
 * translation) applied to p. */
static void to_local(const double m[16], const double p[3], double out[3]) {
  const double a = m[0], b = m[4], c = m[8], d = m[1], e = m[5], f = m[9], g = m[2], h = m[6],
               i = m[10];
  const double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  const double v[3] = {p[0] - m[12], p[1] - m[13], p[2] - m[14]};
  if (!(fabs(det) > 1e-300)) {
    memcpy(out, v, sizeof v);
    return;
  }
  const double inv[9] = {(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det,
                         (f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det,
                         (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det};
  for (int r = 0; r < 3; r++) out[r] = inv[3 * r] * v[0] + inv[3 * r + 1] * v[1] + inv[3 * r + 2] * v[2];
}

static void to_world(const double m[16], const double p[3], double out[3]) {
  for (int r = 0; r < 3; r++) out[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
}

/* Whether a surface point is carried by joint: its own joint is joint or
 * below it (skip_self: below it only). */
static int is_carried_by(const intomo_character *c, const intomo_surface_point *point, size_t joint,
                         int skip_self) {
  const size_t j = point->joint;
  if (j >= c->node_count || (skip_self && j == joint)) return 0;
  for (long at = (long)j; at >= 0; at = c->nodes[at].parent)
    if ((size_t)at == joint) return 1;
  return 0;
}

/* The points below (or at) joint, at most max of them, in the joint's rest
 * frame: of the attached meshes alone (a prop), or of the body's surface
 * too (the head). */
static int carried_make(carried *out, const intomo_character *c, size_t joint, size_t max,
                        int attached_only) {
  const int skip_self = attached_only;
  out->joint = joint;
  out->count = 0;
  out->local = NULL;
  const intomo_surface_point *lists[2] = {c->surface, c->attached};
  const size_t counts[2] = {attached_only ? 0 : c->surface_count, c->attached_count};
  size_t total = 0;
  for (int l = 0; l < 2; l++)
    for (size_t i = 0; i < counts[l]; i++)
      if (is_carried_by(c, &lists[l][i], joint, skip_self)) total++;
  if (total == 0 || max == 0) return 1;
  const size_t step = total > max ? total / max + 1 : 1;
  out->local = malloc(3 * (total / step + 1) * sizeof *out->local);
  if (!out->local) return 0;
  size_t seen = 0;
  for (int l = 0; l < 2; l++)
    for (size_t i = 0; i < counts[l]; i++) {
      if (!is_carried_by(c, &lists[l][i], joint, skip_self) || seen++ % step != 0) continue;
      const double p[3] = {lists[l][i].position_m[0], lists[l][i].position_m[1],
                           lists[l][i].position_m[2]};
      to_local(c->nodes[joint].world, p, out->local + 3 * out->count++);
    }
  return 1;
}

/* The least distance between two carried sets in the posed skeleton. */
static double carried_gap(skeleton *s, const carried *a, const carried *b) {
  if (a->count == 0 || b->count == 0) return INFINITY;
  const double *ma = world_of(s, a->joint);
  double *pa = malloc(3 * a->count * sizeof *pa);
  if (!pa) return INFINITY;
  for (size_t i = 0; i < a->count; i++) to_world(ma, a->local + 3 * i, pa + 3 * i);
  const double *mb = world_of(s, b->joint);
  double best = INFINITY;
  for (size_t k = 0; k < b->count; k++) {
    double q[3];
    to_world(mb, b->local + 3 * k, q);
    for (size_t i = 0; i < a->count; i++) {
      const double d[3] = {pa[3 * i] - q[0], pa[3 * i + 1] - q[1], pa[3 * i + 2] - q[2]};
      best = fmin(best, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
  }
  free(pa);
  return sqrt(best);
}

/* A prop in the reaching hand (a mesh carried below the hand joint: a
 * staff, a sword) must stay clear of the head and what it wears: when the
 * grasp brings it near, the grasp turns about the fingers' axis, the least
 * that clears it (checked on a sample of the keys). */
static void clear_prop(skeleton *s, pose_plan *plan, const double *time_s, const double *progress,
                       const double *hand, size_t count) {
  const intomo_character *c = s->c;
  if (!plan->body || plan->arm->hand == NONE || c->head == NONE) return;
  carried prop, head = {NONE, NULL, 0};
  /* The head's points only when the hand carries a prop. */
  if (!carried_make(&prop, c, plan->arm->hand, PROP_POINTS, 1) || prop.count == 0 ||
      !carried_make(&head, c, c->head, HEAD_POINTS, 0) || head.count == 0) {
    free(prop.local);
    free(head.local);
    return;
  }
  const double margin = PROP_CLEARANCE * c->height_m;
  static const double TWIST_DEG[] = {0, 25, -25, 50, -50, 75, -75, 100, -100};
  double fingers[3], palm[3];
  grasp_directions(c, plan->arm, plan->target, fingers, palm);
  const double grasp0[4] = {plan->grasp[0], plan->grasp[1], plan->grasp[2], plan->grasp[3]};
  double best_gap = -INFINITY, best_twist = 0.0;
  const size_t step = count / 24 + 1;
  for (size_t t = 0; t < sizeof TWIST_DEG / sizeof *TWIST_DEG; t++) {
    double turn_q[4];
    intomo_quaternion_axis_angle(fingers, TWIST_DEG[t] * DEG, turn_q);
    intomo_quaternion_multiply(turn_q, grasp0, plan->grasp);
    double gap = INFINITY;
    for (size_t i = 0; i < count; i += step) {
      arm_solution solution;
      double head_turn;
      pose_key(s, plan, time_s[i], progress[i], hand + 3 * i, 0.0, &solution, &head_turn);
      gap = fmin(gap, carried_gap(s, &prop, &head));
    }
    if (gap > best_gap) {
      best_gap = gap;
      best_twist = TWIST_DEG[t];
    }
    if (gap >= margin) break;
  }
  double turn_q[4];
  intomo_quaternion_axis_angle(fingers, best_twist * DEG, turn_q);
  intomo_quaternion_multiply(turn_q, grasp0, plan->grasp);
  plan->prop_twist_deg = best_twist;
  free(prop.local);
  free(head.local);
}

/* The joints the pose turns, each once: the reaching arm, and for the body
 * its hand, clavicle, the other arm, the neck, head and spine. Returns their
 * count in posed (room for POSED_MAX). */
enum { POSED_MAX = 16 };
static size_t posed_joints(const intomo_character *c, const pose_plan *plan,
                           size_t posed[POSED_MAX]) {
  size_t n = 0;
  posed[n++] = plan->arm->upper_arm;
  posed[n++] = plan->arm->forearm;
  if (plan->body) {
    if (plan->arm->hand != NONE) posed[n++] = plan->arm->hand;
    if (plan->arm->clavicle != NONE) posed[n++] = plan->arm->clavicle;
    if (plan->idle) {
      posed[n++] = plan->idle->upper_arm;
      posed[n++] = plan->idle->forearm;
    }
    if (c->neck != NONE) posed[n++] = c->neck;
    if (c->head != NONE) posed[n++] = c->head;
    for (size_t k = 0; k < c->spine_count && n < POSED_MAX; k++) posed[n++] = c->spine[k];
  }
  size_t unique = 0;
  for (size_t i = 0; i < n; i++) {
    int seen = 0;
    for (size_t k = 0; k < unique; k++) seen |= posed[k] == posed[i];
    if (!seen && posed[i] < c->node_count) posed[unique++] = posed[i];
  }
  return unique;
}

/* The hand's plan: its axes, the grasp at the end, and its relaxed rotation
 * at the start (hanging along the forearm standing; flat on the table
 * seated, with the arm at the path's start) relative to the forearm. */
static void plan_hand(skeleton *s, pose_plan *plan, const intomo_trajectory *trajectory,
                      double start_time_s, const double target[3]) {
  const intomo_character *c = s->c;
  hand_local_axes(c, plan->arm, plan->hand_axis, plan->palm);
  double fingers[3], palm[3];
  grasp_directions(c, plan->arm, target, fingers, palm);
  /* The rotation taking the hand's own (axis, palm) onto (fingers, palm). */
  intomo_quaternion_align_frames(plan->hand_axis, plan->palm, fingers, palm, plan->grasp);
  memcpy(plan->relaxed_local, c->nodes[plan->arm->hand].local_rotation, sizeof plan->relaxed_local);
  if (c->stance != INTOMO_SEATED) return;
  intomo_trajectory_sample at;
  intomo_trajectory_eval(trajectory, start_time_s, &at);
  skeleton_rest(s);
  arm_solution first;
  solve_arm(s, plan->arm, at.position_m, plan->pole, &first);
  double elbow[3], wrist[3], along[3], down[3], flat[4], parent[4], inverse[4];
  position(s, plan->arm->forearm, elbow);
  position(s, plan->arm->hand, wrist);
  for (int d = 0; d < 3; d++) {
    along[d] = wrist[d] - elbow[d];
    down[d] = -c->up[d];
  }
  intomo_reject3(along, c->up, along);
  if (!(intomo_normalise3(along) > 1e-9)) memcpy(along, c->forward, sizeof along);
  intomo_quaternion_align_frames(plan->hand_axis, plan->palm, along, down, flat);
  parent_rotation(s, plan->arm->hand, parent);
  intomo_quaternion_conjugate(parent, inverse);
  intomo_quaternion_multiply(inverse, flat, plan->relaxed_local);
}

/* The hand's path at every key (3 count) and its progress: the length
 * travelled, as a share (the key's share of the keys on a path that does
 * not move). */
static void path_progress(const intomo_trajectory *trajectory, const double *time_s,
                          size_t count, double *hand, double *progress) {
  double total = 0.0;
  for (size_t i = 0; i < count; i++) {
    intomo_trajectory_sample at;
    intomo_trajectory_eval(trajectory, time_s[i], &at);
    memcpy(hand + 3 * i, at.position_m, sizeof at.position_m);
    if (i > 0) total += intomo_distance3(hand + 3 * i, hand + 3 * (i - 1));
    progress[i] = total;
  }
  for (size_t i = 0; i < count; i++)
    progress[i] = total > 0.0 ? progress[i] / total : (double)i / (double)(count - 1);
}

/* The fingertip clear of the body (plan->body_points): the turn each key
 * needs, spread over TIP_SPREAD_S either side into tip_spread (count, zero
 * filled). Returns the most any key needs. */
static double tip_turns(skeleton *s, const pose_plan *plan, const double *time_s,
                        const double *progress, const double *hand, size_t count,
                        double *tip_turn, double *tip_spread) {
  double most = 0.0;
  for (size_t i = 0; i < count; i++) {
    tip_turn[i] = tip_turn_needed(s, plan, time_s[i], progress[i], hand + 3 * i);
    most = fmax(most, tip_turn[i]);
  }
  for (size_t i = 0; most > 0.0 && i < count; i++)
    for (size_t k = 0; k < count; k++) {
      const double dt = fabs(time_s[k] - time_s[i]);
      if (dt >= TIP_SPREAD_S) continue;
      const double w = 0.5 + 0.5 * cos(3.14159265358979323846 * dt / TIP_SPREAD_S);
      tip_spread[i] = fmax(tip_spread[i], w * tip_turn[k]);
    }
  return most;
}

/* Keys first .. end - 1 posed on the skeleton s: the posed joints' local
 * rotations into values[k] (4 count each, as the skeleton leaves them);
 * stops at the first key out of the arm's reach (refused: that key, else
 * end). The last key's arm solution and head turn go to last and head_turn. */
typedef struct key_range {
  skeleton *s;
  const pose_plan *plan;
  const double *time_s, *progress, *hand, *tip_spread;
  const size_t *posed;
  size_t n_posed;
  double **values;
  size_t first, end, refused;
  arm_solution last, refusal;
  double head_turn;
} key_range;

static void pose_range(void *arg) {
  key_range *k = arg;
  k->refused = k->end;
  for (size_t i = k->first; i < k->end; i++) {
    arm_solution solution;
    pose_key(k->s, k->plan, k->time_s[i], k->progress[i], k->hand + 3 * i,
             k->tip_spread ? k->tip_spread[i] : 0.0, &solution, &k->head_turn);
    if (solution.out_of_reach) {
      k->refused = i;
      k->refusal = solution;
      return;
    }
    k->last = solution;
    for (size_t j = 0; j < k->n_posed; j++)
      memcpy(k->values[j] + 4 * i, k->s->local + 4 * k->posed[j], 4 * sizeof(double));
  }
}

/* From this many keys on, the second half is posed on a second thread,
 * with a skeleton of its own: every key starts from the rest pose, so a key
 * comes out the same whichever skeleton poses it. */
enum { KEYS_SPLIT_MIN = 64 };

/* Poses every key: the posed joints' local rotations into values[k] (4
 * count each, each key's quaternion on the same side as the one before).
 * The last key's arm solution and head turn go to last and head_turn; a
 * key out of the arm's reach is an error (the first such key). */
static intomo_status pose_keys(skeleton *s, const pose_plan *plan, const double *time_s,
                               const double *progress, const double *hand,
                               const double *tip_spread, size_t count, const size_t *posed,
                               size_t n_posed, double **values, arm_solution *last,
                               double *head_turn, intomo_error *err) {
  const intomo_character *c = s->c;
  key_range ranges[2];
  skeleton second;
  const int split = count >= KEYS_SPLIT_MIN && skeleton_make(&second, c, posed, n_posed);
  if (!split && count >= KEYS_SPLIT_MIN) skeleton_free(&second);
  const size_t half = split ? count / 2 : count;
  for (int r = 0; r < 2; r++)
    ranges[r] = (key_range){.s = r ? &second : s, .plan = plan, .time_s = time_s,
                            .progress = progress, .hand = hand, .tip_spread = tip_spread,
                            .posed = posed, .n_posed = n_posed, .values = values,
                            .first = r ? half : 0, .end = r ? count : half};
  intomo_parallel_job beside = {0};
  if (split) intomo_parallel_start(&beside, pose_range, &ranges[1]);
  pose_range(&ranges[0]);
  if (split) {
    intomo_parallel_join(&beside);
    skeleton_free(&second);
  }
  const key_range *refused = ranges[0].refused < ranges[0].end ? &ranges[0]
                             : split && ranges[1].refused < ranges[1].end ? &ranges[1]
                                                                          : NULL;
  if (refused) {
    const intomo_limb *arm = plan->arm;
    const arm_solution *solution = &refused->refusal;
    return intomo_error_set(
        err, INTOMO_ERR_OUT_OF_REACH,
        solution->out_of_reach > 0
            ? "at %.3f s of the motion, the path passes %.4g from the shoulder %s, beyond the "
              "arm's reach of %.4g"
            : "at %.3f s of the motion, the path passes %.4g from the shoulder %s, nearer than "
              "the arm can fold (%.4g)",
        time_s[refused->refused], solution->distance_m, c->nodes[arm->upper_arm].name,
        solution->out_of_reach > 0 ? arm->upper_arm_m + arm->forearm_m
                                   : fabs(arm->upper_arm_m - arm->forearm_m));
  }
  const key_range *final = &ranges[split ? 1 : 0];
  *last = final->last;
  *head_turn = final->head_turn;
  for (size_t i = 1; i < count; i++)
    for (size_t k = 0; k < n_posed; k++) {
      double *q = values[k] + 4 * i;
      const double *p = q - 4;
      if (p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3] < 0.0)
        for (int m = 0; m < 4; m++) q[m] = -q[m];
    }
  return INTOMO_OK;
}

/* The tracks: every posed joint's rotations at every key (values[k] moved
 * into them), and for the body every other joint the clip holds at rest,
 * with the translations and scales of both. */
static void pose_tracks(intomo_pose *out, size_t capacity, const pose_plan *plan,
                        const size_t *posed, size_t n_posed, double **values) {
  const intomo_character *c = plan->c;
  for (size_t k = 0; k < n_posed; k++) {
    add_track(out, capacity, posed[k], INTOMO_POSE_ROTATION, values[k], NULL);
    values[k] = NULL;
  }
  out->posed_joints = n_posed;
  if (!plan->body) return;
  for (size_t i = 0; i < c->node_count; i++) {
    const intomo_character_node *node = &c->nodes[i];
    int is_posed = 0;
    for (size_t k = 0; k < n_posed; k++) is_posed |= posed[k] == i;
    if (!is_posed && !is_held(c, i)) continue;
    if (!is_posed) {
      add_track(out, capacity, i, INTOMO_POSE_ROTATION, NULL, node->local_rotation);
      out->held_joints++;
    }
    add_track(out, capacity, i, INTOMO_POSE_TRANSLATION, NULL, node->translation);
    add_track(out, capacity, i, INTOMO_POSE_SCALE, NULL, node->scale);
  }
}

/* The plan of the whole pose: the arms' poles, the trunk's help, the cup the
 * head looks at, the gaze's time, the other arm's hang (clear of the body's
 * points), the hand's grasp. */
static void plan_pose(skeleton *s, pose_plan *plan, const intomo_trajectory *trajectory,
                      const intomo_fit_endpoints *endpoints, const double *time_s, size_t count,
                      const obstacles *body) {
  const intomo_character *c = s->c;
  pole_of(c, c->side, plan->pole);
  for (int d = 0; d < 3; d++)
    plan->idle_pole[d] = -c->forward[d] - 0.3 * c->outward[d] - 0.2 * c->up[d];
  plan->trunk_amount = plan->body ? trunk_amount(s, &plan->trunk, endpoints->target_m) : 0.0;
  double cup_base[3], cup_radius, cup_height;
  intomo_pose_cup(c, endpoints, cup_base, &cup_radius, &cup_height);
  for (int d = 0; d < 3; d++) plan->cup[d] = cup_base[d] + 0.5 * cup_height * c->up[d];
  const double duration = time_s[count - 1];
  plan->gaze_s = fmax(fmin(GAZE_S, GAZE_SHARE_MAX * duration), 1e-3);
  if (plan->idle) plan->idle_hang = hanging_pose(c, plan->idle, -1.0, plan->idle->shoulder_m, body);
  if (plan->body && plan->arm->hand != NONE)
    plan_hand(s, plan, trajectory, time_s[0], endpoints->target_m);
  memcpy(plan->target, endpoints->target_m, sizeof plan->target);
}

/* What intomo_pose_path works with besides the plan, owned. */
typedef struct pose_work {
  double *progress, *hand;     /* count, 3 count */
  double *tip_turn, *tip_spread; /* count each */
  double **values;             /* n_posed of 4 count */
  size_t n_posed;
  obstacles body;              /* the body away from the arms, at rest */
} pose_work;

static void pose_work_free(pose_work *w) {
  free(w->progress);
  free(w->hand);
  free(w->tip_turn);
  free(w->tip_spread);
  if (w->values)
    for (size_t k = 0; k < w->n_posed; k++) free(w->values[k]);
  free(w->values);
  obstacles_free(&w->body);
}

/* The arrays for count keys of n_posed joints, and the body's points when
 * the hanging arm or the fingertips' check needs them. 0 when out of memory. */
static int pose_work_make(pose_work *w, const intomo_character *c, size_t count, size_t n_posed,
                          int need_body) {
  memset(w, 0, sizeof *w);
  w->n_posed = n_posed;
  w->progress = malloc(count * sizeof *w->progress);
  w->hand = malloc(3 * count * sizeof *w->hand);
  w->tip_turn = calloc(count, sizeof *w->tip_turn);
  w->tip_spread = calloc(count, sizeof *w->tip_spread);
  w->values = calloc(n_posed, sizeof *w->values);
  if (!w->progress || !w->hand || !w->tip_turn || !w->tip_spread || !w->values) return 0;
  for (size_t k = 0; k < n_posed; k++)
    if (!(w->values[k] = malloc(4 * count * sizeof **w->values))) return 0;
  w->body.c = c;
  return !need_body || obstacles_make(&w->body, c);
}

intomo_status intomo_pose_path(const intomo_character *c, const intomo_trajectory *trajectory,
                               const intomo_fit_endpoints *endpoints, const double *time_s,
                               size_t count, const intomo_pose_options *options,
                               intomo_pose *out, intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pose: no output");
  memset(out, 0, sizeof *out);
  if (!c || !c->nodes || !trajectory || !endpoints || !time_s || count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pose: no path to pose");
  const intomo_pose_mode mode = options ? options->mode : INTOMO_POSE_BODY;
  if (mode != INTOMO_POSE_BODY && mode != INTOMO_POSE_ARM)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pose: unknown mode %d", (int)mode);
  pose_plan plan;
  memset(&plan, 0, sizeof plan);
  plan.c = c;
  plan.body = mode == INTOMO_POSE_BODY;
  plan.arm = intomo_character_arm(c);
  const intomo_limb *other = &c->limbs[c->side == INTOMO_ARM_LEFT ? 0 : 1];
  plan.idle = plan.body && other->upper_arm != NONE && other->forearm != NONE ? other : NULL;
  size_t posed[POSED_MAX];
  const size_t n_posed = posed_joints(c, &plan, posed);
  /* The fingertips are checked against the body standing (seated, the
   * hand starts on the table in front of it). */
  const int check_tips = plan.body && c->stance == INTOMO_STANDING;
  skeleton s;
  pose_work w;
  memset(&w, 0, sizeof w);
  const size_t capacity = 3 * c->node_count + 3 * n_posed;
  if (!skeleton_make(&s, c, posed, n_posed) ||
      !pose_work_make(&w, c, count, n_posed, plan.idle || check_tips) ||
      !(out->tracks = calloc(capacity, sizeof *out->tracks))) {
    skeleton_free(&s);
    pose_work_free(&w);
    intomo_pose_destroy(out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "pose: out of memory");
  }
  plan_pose(&s, &plan, trajectory, endpoints, time_s, count, &w.body);
  path_progress(trajectory, time_s, count, w.hand, w.progress);
  clear_prop(&s, &plan, time_s, w.progress, w.hand, count);
  if (check_tips) {
    plan.body_points = &w.body;
    out->tip_turn_deg = tip_turns(&s, &plan, time_s, w.progress, w.hand, count, w.tip_turn,
                                  w.tip_spread);
  }
  double head_turn = 0.0;
  arm_solution last = {0};
  intomo_status status = pose_keys(&s, &plan, time_s, w.progress, w.hand, w.tip_spread, count,
                                   posed, n_posed, w.values, &last, &head_turn, err);
  if (status == INTOMO_OK) {
    pose_tracks(out, capacity, &plan, posed, n_posed, w.values);
    out->key_count = count;
    out->lean_deg = plan.trunk_amount * LEAN_MAX_DEG;
    out->clavicle_deg = plan.arm->clavicle != NONE ? plan.trunk_amount * CLAVICLE_MAX_DEG : 0.0;
    out->end_elbow_deg = last.elbow_deg;
    out->head_turn_deg = head_turn;
    out->idle_abduction_deg = plan.idle ? plan.idle_hang.out_deg : 0.0;
  }
  pose_work_free(&w);
  skeleton_free(&s);
  if (status != INTOMO_OK) intomo_pose_destroy(out);
  return status;
}
