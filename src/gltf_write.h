/* Private: the tinygltf bridge (src/gltf_write.cc). Not installed. */
#ifndef INTOMO_GLTF_WRITE_H
#define INTOMO_GLTF_WRITE_H

#include <stddef.h>

#include "intomo/export.h"
#include "intomo/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Everything the glTF writer needs, as plain arrays already sampled. */
typedef struct intomo_gltf_scene {
  size_t key_count;              /* >= 2 */
  const double *key_time_s;      /* key_count, 0 first, strictly increasing */
  const double *hand_position_m; /* 3 * key_count, x y z per key */
  double start_m[3];
  double target_m[3];
  size_t via_count;
  const double *via_time_s;      /* via_count motion times */
  const double *via_position_m;  /* 3 * via_count */
  /* The arm (has_arm 0 leaves it out): joints at rest along -Y, per-key
   * rotations from intomo_arm_solve_path. */
  int has_arm;
  double shoulder_m[3];
  double upper_arm_m, forearm_m;
  const double *shoulder_rotation; /* 4 * key_count, x y z w */
  const double *elbow_rotation;    /* 4 * key_count, x y z w */
  /* extras: numbers from the fit report */
  const char *intomo_version;
  const char *input_name;        /* may be NULL */
  double duration_s;
  double r_squared;
  double k_m_per_s;
  double peak_speed_m_per_s;
  double end_point_error_m;
  double fps;                    /* the key rate: extras fps, frame_start 0, frame_end */
} intomo_gltf_scene;

/* Builds the glTF model in memory and serialises it (see
 * intomo_export_gltf_memory for the formats). Validates the scene; catches
 * every exception. */
intomo_status intomo_gltf_write_memory(const intomo_gltf_scene *scene,
                                       intomo_gltf_format format,
                                       const char *bin_uri, intomo_bytes *gltf,
                                       intomo_bytes *bin, intomo_error *err);

#ifdef __cplusplus
}
#endif

#endif
