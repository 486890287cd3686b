/* intomo — stage 5: export the motion as a glTF clip and as CSV, atomically. */
#define _XOPEN_SOURCE 700
#include "intomo/export.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "gltf_character.h"
#include "gltf_write.h"
#include "text.h"

static const double DEFAULT_FPS = 60.0;
static const double MIN_FPS = 1.0;
static const double MAX_FPS = 1000.0;
static const double LAST_KEY_MIN_GAP_S = 1e-4;
static const size_t MAX_KEY_COUNT = 4000000;

void intomo_bytes_destroy(intomo_bytes *bytes) {
  if (!bytes) return;
  free(bytes->data);
  bytes->data = NULL;
  bytes->size = 0;
}

double intomo_clip_fps_resolve(double fps) { return fps == 0.0 ? DEFAULT_FPS : fps; }

intomo_status intomo_clip_key_times(double duration_s, double fps, double **times_s,
                                    size_t *count, intomo_error *err) {
  if (!times_s || !count)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output for key times");
  *times_s = NULL;
  *count = 0;
  fps = intomo_clip_fps_resolve(fps);
  if (!(fps >= MIN_FPS && fps <= MAX_FPS))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "--fps %g is outside %g .. %g", fps, MIN_FPS, MAX_FPS);
  if (!(isfinite(duration_s) && duration_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "the motion duration %g s is not positive", duration_s);
  double frames = floor(duration_s * fps + 1e-9);
  if (frames + 2.0 > (double)MAX_KEY_COUNT)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%.0f keys (%g s at %g fps) is more than %zu", frames, duration_s,
                            fps, MAX_KEY_COUNT);
  size_t n = (size_t)frames + 2; /* 0 .. frames, plus the end */
  double *t = malloc(n * sizeof(double));
  if (!t) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for key times");
  size_t used = 0;
  for (size_t i = 0; i + 1 < n; i++) {
    double time = (double)i / fps;
    if (duration_s - time < LAST_KEY_MIN_GAP_S) break;
    t[used++] = time;
  }
  t[used++] = duration_s;
  *times_s = t;
  *count = used;
  return INTOMO_OK;
}

static const char *path_basename(const char *path) {
  const char *slash = strrchr(path, '/');
  return slash ? slash + 1 : path;
}

static int has_extension(const char *path, const char *extension) {
  size_t n = strlen(path), e = strlen(extension);
  return n > e && strcasecmp(path + n - e, extension) == 0 && path[n - e - 1] != '/';
}

/* The character's clip: the arm posed at every key, the extras, their file
 * plus the animation (and, if asked, the markers). */
static intomo_status character_clip(const intomo_trajectory *trajectory,
                                    const intomo_fit_endpoints *endpoints,
                                    const intomo_fit_report *report,
                                    const intomo_clip_options *options, const double *times,
                                    size_t key_count, intomo_gltf_format format,
                                    const char *bin_uri, intomo_bytes *gltf, intomo_bytes *bin,
                                    intomo_error *err) {
  double *rotations = malloc(8 * key_count * sizeof(double));
  if (!rotations) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  intomo_status status =
      intomo_character_pose_path(options->character, trajectory, times, key_count, rotations, err);
  intomo_text extras = {0};
  if (status == INTOMO_OK) {
    const double fps = intomo_clip_fps_resolve(options->fps);
    intomo_text_append(&extras, "{\"intomo\": {\"version\": \"%s\", \"duration_s\": %.9g, "
                       "\"fps\": %.9g, \"frame_start\": 0, \"frame_end\": %.9g, "
                       "\"r_squared\": %.9g, \"k_m_per_s\": %.9g, \"active_start_s\": %.9g, "
                       "\"audio_per_motion_s\": %.9g}}",
                       intomo_version(), report->duration_s, fps, report->duration_s * fps,
                       isfinite(report->r_squared) ? report->r_squared : 0.0,
                       isfinite(report->k_m_per_s) ? report->k_m_per_s : 0.0,
                       report->active_start_s, report->audio_per_motion_s);
    intomo_bytes text = {0};
    status = intomo_text_finish(&extras, "glTF", &text, err);
    char *extras_json = status == INTOMO_OK ? malloc(text.size + 1) : NULL;
    if (status == INTOMO_OK && !extras_json)
      status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
    if (status == INTOMO_OK) {
      memcpy(extras_json, text.data, text.size);
      extras_json[text.size] = '\0';
      intomo_character_clip clip = {key_count, times, rotations, options->animation_name,
                                    extras_json, 0, 0.0, NULL, {0, 0, 0}, {0, 0, 0}, 0, NULL};
      double *path = NULL, *via = NULL;
      if (options->markers) {
        path = malloc(3 * key_count * sizeof(double));
        via = malloc(3 * (report->knot_count + 1) * sizeof(double));
        if (!path || !via) status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
        for (size_t i = 0; path && i < key_count; i++) {
          intomo_trajectory_sample at;
          intomo_trajectory_eval(trajectory, times[i], &at);
          memcpy(path + 3 * i, at.position_m, sizeof at.position_m);
        }
        for (size_t i = 0; via && report->knots && i < report->knot_count &&
                           i < trajectory->knot_count; i++)
          if (report->knots[i].kind == INTOMO_KNOT_VIA)
            memcpy(via + 3 * clip.via_count++, trajectory->knots[i].position_m, 3 * sizeof(double));
        clip.markers = 1;
        clip.marker_radius_m = 0.02 * intomo_character_reach_m(options->character);
        clip.path_m = path;
        clip.via_m = via;
        memcpy(clip.start_m, endpoints->start_m, sizeof clip.start_m);
        memcpy(clip.target_m, endpoints->target_m, sizeof clip.target_m);
      }
      if (status == INTOMO_OK)
        status = intomo_character_write(options->character, &clip, format, bin_uri, gltf, bin,
                                        NULL, 0, err);
      free(path);
      free(via);
    }
    free(extras_json);
    intomo_bytes_destroy(&text);
  }
  free(rotations);
  return status;
}

intomo_status intomo_export_gltf_memory(const intomo_trajectory *trajectory,
                                        const intomo_fit_endpoints *endpoints,
                                        const intomo_fit_report *report,
                                        const intomo_clip_options *options,
                                        intomo_gltf_format format, const char *bin_uri,
                                        intomo_bytes *gltf, intomo_bytes *bin,
                                        intomo_error *err) {
  if (!gltf || !bin)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no output buffers given");
  memset(gltf, 0, sizeof *gltf);
  memset(bin, 0, sizeof *bin);
  if (!endpoints || !report)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no endpoints or report");
  intomo_status status = intomo_trajectory_check(trajectory, err);
  if (status != INTOMO_OK) return status;
  double *times = NULL;
  size_t key_count = 0;
  status = intomo_clip_key_times(intomo_trajectory_duration_s(trajectory),
                                 options ? options->fps : 0.0, &times, &key_count, err);
  if (status != INTOMO_OK) return status;
  if (options && options->character) {
    status = character_clip(trajectory, endpoints, report, options, times, key_count, format,
                            bin_uri, gltf, bin, err);
    free(times);
    return status;
  }
  /* The via-points: the report's knots of that kind, or, for a report
   * without knot kinds, every interior knot. */
  const int kinds = report->knots && report->knot_count == trajectory->knot_count;
  size_t via_count = 0;
  for (size_t i = 1; i + 1 < trajectory->knot_count; i++)
    if (!kinds || report->knots[i].kind == INTOMO_KNOT_VIA) via_count++;
  double *positions = malloc(3 * key_count * sizeof(double));
  double *via_times = malloc((via_count + 1) * sizeof(double));
  double *via_positions = malloc(3 * (via_count + 1) * sizeof(double));
  if (!positions || !via_times || !via_positions) {
    status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  } else {
    for (size_t i = 0; i < key_count; i++) {
      intomo_trajectory_sample at;
      intomo_trajectory_eval(trajectory, times[i], &at);
      memcpy(positions + 3 * i, at.position_m, sizeof at.position_m);
    }
    size_t v = 0;
    for (size_t i = 1; i + 1 < trajectory->knot_count; i++) {
      if (kinds && report->knots[i].kind != INTOMO_KNOT_VIA) continue;
      via_times[v] = trajectory->knots[i].time_s;
      memcpy(via_positions + 3 * v, trajectory->knots[i].position_m, 3 * sizeof(double));
      v++;
    }
    intomo_arm arm;
    intomo_arm_default(&arm);
    intomo_arm_pose *poses = NULL;
    double *shoulder = NULL, *elbow = NULL;
    const int rigged = !options || options->rig == INTOMO_RIG_ARM;
    if (options && options->rig != INTOMO_RIG_ARM && options->rig != INTOMO_RIG_NONE)
      status = intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: unknown rig %d",
                                (int)options->rig);
    if (status == INTOMO_OK && rigged) {
      if (options && options->arm) arm = *options->arm;
      poses = malloc(key_count * sizeof *poses);
      shoulder = malloc(4 * key_count * sizeof *shoulder);
      elbow = malloc(4 * key_count * sizeof *elbow);
      if (!poses || !shoulder || !elbow)
        status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
      else
        status = intomo_arm_solve_path(&arm, trajectory, times, key_count, poses, err);
      for (size_t i = 0; status == INTOMO_OK && i < key_count; i++) {
        memcpy(shoulder + 4 * i, poses[i].shoulder_rotation, 4 * sizeof(double));
        memcpy(elbow + 4 * i, poses[i].elbow_rotation, 4 * sizeof(double));
      }
    }
    intomo_gltf_scene scene = {
        .key_count = key_count,
        .key_time_s = times,
        .hand_position_m = positions,
        .via_count = via_count,
        .via_time_s = via_times,
        .via_position_m = via_positions,
        .intomo_version = intomo_version(),
        .input_name = options ? options->input_name : NULL,
        .duration_s = report->duration_s,
        .r_squared = report->r_squared,
        .k_m_per_s = report->k_m_per_s,
        .peak_speed_m_per_s = report->peak_speed_m_per_s,
        .end_point_error_m = report->end_point_error_m,
        .fps = intomo_clip_fps_resolve(options ? options->fps : 0.0),
    };
    memcpy(scene.start_m, endpoints->start_m, sizeof scene.start_m);
    memcpy(scene.target_m, endpoints->target_m, sizeof scene.target_m);
    if (rigged && status == INTOMO_OK) {
      scene.has_arm = 1;
      memcpy(scene.shoulder_m, arm.shoulder_m, sizeof scene.shoulder_m);
      scene.upper_arm_m = arm.upper_arm_m;
      scene.forearm_m = arm.forearm_m;
      scene.shoulder_rotation = shoulder;
      scene.elbow_rotation = elbow;
    }
    if (status == INTOMO_OK)
      status = intomo_gltf_write_memory(&scene, format, bin_uri, gltf, bin, err);
    free(poses);
    free(shoulder);
    free(elbow);
  }
  free(times);
  free(positions);
  free(via_times);
  free(via_positions);
  return status;
}

void intomo_output_set_destroy(intomo_output_set *set) {
  if (!set) return;
  for (size_t i = 0; i < set->count; i++) {
    free(set->paths[i]);
    intomo_bytes_destroy(&set->contents[i]);
  }
  memset(set, 0, sizeof *set);
}

intomo_status intomo_output_set_add(intomo_output_set *set, const char *path,
                                    intomo_bytes *contents, intomo_error *err) {
  intomo_bytes taken = {0};
  if (contents) {
    taken = *contents;
    contents->data = NULL;
    contents->size = 0;
  }
  if (!set || !path || !*path) {
    intomo_bytes_destroy(&taken);
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "an output has no name");
  }
  for (size_t i = 0; i < set->count; i++) {
    if (strcmp(set->paths[i], path) == 0) {
      intomo_bytes_destroy(&taken);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: named for two outputs", path);
    }
  }
  char *copy = set->count < INTOMO_OUTPUT_SET_MAX ? strdup(path) : NULL;
  if (!copy) {
    intomo_bytes_destroy(&taken);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: too many outputs", path);
  }
  set->paths[set->count] = copy;
  set->contents[set->count] = taken;
  set->count++;
  return INTOMO_OK;
}

intomo_status intomo_output_set_commit(const intomo_output_set *set, intomo_error *err) {
  if (!set) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no outputs given");
  return intomo_files_write_atomic(set->count, (const char *const *)set->paths, set->contents,
                                   err);
}

intomo_status intomo_clip_format_for_path(const char *path, intomo_gltf_format *format,
                                          intomo_error *err) {
  if (!path || !*path)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no clip path given");
  if (has_extension(path, ".glb") || has_extension(path, ".vrm")) *format = INTOMO_GLTF_BINARY;
  else if (has_extension(path, ".gltf")) *format = INTOMO_GLTF_TEXT;
  else
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: the clip's name must end in .glb or .gltf", path);
  return INTOMO_OK;
}

intomo_status intomo_export_gltf_add(intomo_output_set *set, const char *path,
                                     const intomo_trajectory *trajectory,
                                     const intomo_fit_endpoints *endpoints,
                                     const intomo_fit_report *report,
                                     const intomo_clip_options *options, intomo_error *err) {
  if (!set) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output set given");
  intomo_gltf_format format;
  intomo_status format_status = intomo_clip_format_for_path(path, &format, err);
  if (format_status != INTOMO_OK) return format_status;
  char *bin_path = NULL;
  if (format == INTOMO_GLTF_TEXT) {
    size_t stem = strlen(path) - strlen(".gltf");
    bin_path = malloc(stem + sizeof ".bin");
    if (!bin_path) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", path);
    memcpy(bin_path, path, stem);
    memcpy(bin_path + stem, ".bin", sizeof ".bin");
  }
  intomo_bytes gltf, bin;
  intomo_status status =
      intomo_export_gltf_memory(trajectory, endpoints, report, options, format,
                                bin_path ? path_basename(bin_path) : NULL, &gltf, &bin, err);
  if (status == INTOMO_OK) status = intomo_output_set_add(set, path, &gltf, err);
  if (status == INTOMO_OK && bin_path) status = intomo_output_set_add(set, bin_path, &bin, err);
  intomo_bytes_destroy(&gltf);
  intomo_bytes_destroy(&bin);
  free(bin_path);
  return status;
}

intomo_status intomo_export_gltf_file(const char *path, const intomo_trajectory *trajectory,
                                      const intomo_fit_endpoints *endpoints,
                                      const intomo_fit_report *report,
                                      const intomo_clip_options *options, intomo_error *err) {
  intomo_output_set set = {0};
  intomo_status status =
      intomo_export_gltf_add(&set, path, trajectory, endpoints, report, options, err);
  if (status == INTOMO_OK) status = intomo_output_set_commit(&set, err);
  intomo_output_set_destroy(&set);
  return status;
}

intomo_status intomo_export_csv_memory(const intomo_trajectory *trajectory,
                                       const intomo_contour *contour,
                                       const intomo_fit_report *report, double fps,
                                       intomo_bytes *csv, intomo_error *err) {
  if (!csv) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "CSV: no output given");
  memset(csv, 0, sizeof *csv);
  if (!contour || !report)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "CSV: no contour or report");
  intomo_status status = intomo_trajectory_check(trajectory, err);
  if (status != INTOMO_OK) return status;
  double *times = NULL;
  size_t key_count = 0;
  status = intomo_clip_key_times(intomo_trajectory_duration_s(trajectory), fps, &times,
                                 &key_count, err);
  if (status != INTOMO_OK) return status;
  intomo_text b = {0};
  intomo_text_append(&b, "time_s,audio_time_s,x,y,z,vx,vy,vz,speed,target_speed\n");
  for (size_t i = 0; i < key_count; i++) {
    intomo_trajectory_sample at;
    intomo_trajectory_eval(trajectory, times[i], &at);
    const double *p = at.position_m, *v = at.velocity_m_per_s;
    double speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    intomo_text_append(&b, "%.6f,%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", times[i],
                       report->active_start_s + times[i] * report->audio_per_motion_s, p[0],
                       p[1], p[2], v[0], v[1], v[2], speed,
                       intomo_fit_target_speed(contour, report, times[i]));
  }
  free(times);
  return intomo_text_finish(&b, "CSV", csv, err);
}

intomo_status intomo_export_contour_csv_memory(const intomo_contour *c, intomo_bytes *csv,
                                               intomo_error *err) {
  if (!csv) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "CSV: no output given");
  memset(csv, 0, sizeof *csv);
  if (!c || !c->time_s || !c->f0_hz || !c->voiced_prob || !c->loudness_db || !c->feature)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "CSV: no contour given");
  intomo_text b = {0};
  intomo_text_append(&b, "time_s,f0_hz,voiced_prob,loudness_db,feature\n");
  for (size_t i = 0; i < c->frame_count; i++)
    intomo_text_append(&b, "%.6f,%.4f,%.4f,%.3f,%.6f\n", c->time_s[i], c->f0_hz[i],
                       c->voiced_prob[i], c->loudness_db[i], c->feature[i]);
  return intomo_text_finish(&b, "CSV", csv, err);
}

/* --- atomic writes ------------------------------------------------------- */

/* Writes all of bytes into a new temporary file beside path; returns its
 * malloc'd name, or NULL with err set. */
static char *write_temporary(const char *path, const intomo_bytes *bytes, intomo_error *err) {
  const char *base = path_basename(path);
  size_t dir_length = (size_t)(base - path);
  size_t length = dir_length + strlen(base) + sizeof ".intomo-XXXXXX" + 1;
  char *temporary = malloc(length);
  if (!temporary) {
    intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", path);
    return NULL;
  }
  snprintf(temporary, length, "%.*s.%s.intomo-XXXXXX", (int)dir_length, path, base);
  int fd = mkstemp(temporary);
  if (fd < 0) {
    intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path, strerror(errno));
    free(temporary);
    return NULL;
  }
  struct stat existing;
  mode_t mode = stat(path, &existing) == 0 ? (existing.st_mode & 07777) : 0644;
  int ok = fchmod(fd, mode) == 0;
  size_t done = 0;
  while (ok && done < bytes->size) {
    ssize_t n = write(fd, bytes->data + done, bytes->size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) ok = 0;
    else done += (size_t)n;
  }
  int saved = errno;
  if (close(fd) != 0 && ok) {
    saved = errno;
    ok = 0;
  }
  if (!ok) {
    intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path,
                     saved ? strerror(saved) : "short write");
    unlink(temporary);
    free(temporary);
    return NULL;
  }
  return temporary;
}

intomo_status intomo_files_write_atomic(size_t count, const char *const *paths,
                                        const intomo_bytes *contents, intomo_error *err) {
  if (count == 0) return INTOMO_OK;
  if (!paths || !contents || count > INTOMO_OUTPUT_SET_MAX)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no files to write");
  char *temporaries[INTOMO_OUTPUT_SET_MAX] = {0};
  intomo_status status = INTOMO_OK;
  for (size_t i = 0; i < count && status == INTOMO_OK; i++) {
    if (!paths[i] || !*paths[i] || (!contents[i].data && contents[i].size)) {
      status = intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "an output has no name or data");
      break;
    }
    struct stat st;
    if (stat(paths[i], &st) == 0 && S_ISDIR(st.st_mode)) {
      status = intomo_error_set(err, INTOMO_ERR_IO, "%s: is a directory", paths[i]);
      break;
    }
    temporaries[i] = write_temporary(paths[i], &contents[i], err);
    if (!temporaries[i]) status = INTOMO_ERR_IO;
  }
  for (size_t i = 0; i < count && status == INTOMO_OK; i++) {
    if (rename(temporaries[i], paths[i]) != 0) {
      status = intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", paths[i],
                                strerror(errno));
    } else {
      free(temporaries[i]);
      temporaries[i] = NULL;
    }
  }
  for (size_t i = 0; i < count; i++) {
    if (temporaries[i]) unlink(temporaries[i]);
    free(temporaries[i]);
  }
  return status;
}
