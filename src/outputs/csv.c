/* intomo — outputs: the sampled motion and the contour as CSV. */
#include "intomo/outputs/csv.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "intomo/outputs/clip.h"
#include "core/text.h"

/* The motion CSV's columns: time_s, audio_time_s, x, y, z, vx, vy, vz,
 * speed, target_speed. */
enum { COLUMNS = 10 };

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
    /* "%.6f,%.6f,%.9g,...,%.9g\n", a number at a time (intomo_format_*:
     * printf's text, without its multiple-precision arithmetic) */
    const double row[COLUMNS] = {times[i],
                                 report->active_start_s + times[i] * report->audio_per_motion_s,
                                 p[0], p[1], p[2], v[0], v[1], v[2], speed,
                                 intomo_fit_target_speed(contour, report, times[i])};
    char line[COLUMNS * INTOMO_NUMBER_SIZE];
    size_t n = 0;
    for (size_t c = 0; c < COLUMNS; c++) {
      n += c < 2 ? intomo_format_fixed(row[c], 6, line + n) : intomo_format_general(row[c], 9, line + n);
      line[n++] = c + 1 < COLUMNS ? ',' : '\n';
    }
    intomo_text_append_bytes(&b, line, n);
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
