/* intomo fuzz harness: bytes -> a short contour -> (segmentation) ->
 * intomo_fit -> glTF in memory (arm rig as GLB, no rig as .gltf + .bin),
 * the motion CSV, the fit plot (SVG) and the report (JSON).
 *
 * Input layout (fixed-size decoding; missing bytes read as 0):
 *   byte 0   bits 0..1 hop choice; bit 2 free end (else rest-to-rest);
 *            bits 3..4 k mode (area, free, fixed, an unknown value);
 *            bit 5 feature scale 0 .. 1.2 (else 0 .. 12); bit 6 an active
 *            sub-region from bytes 23..24
 *   byte 1   low nibble k value choice (fixed k), high nibble duration choice
 *   byte 2   low nibble jerk weight choice, high nibble speed epsilon choice
 *   byte 3   iteration budget: 0 the default (200), 255 invalid (-1), else 1 .. 40
 *   byte 4   bits 0..1 endpoints: default / from bytes 5..13 / target equal to
 *            the start (must be rejected) / target a hair from the start;
 *            bit 2 start velocity from bytes 11..13 (else 0)
 *   byte 5..7   start offset from the default start, +-0.25 m each
 *   byte 8..10  target minus start, +-1 m each
 *   byte 11..13 start velocity, +-1 m/s each
 *   byte 14  via mode: 0 none, 1 automatic segmentation, 2 --segments N,
 *            3 via-point times from bytes 16..21
 *   byte 15  N for mode 2 (1 .. 6), the via count for mode 3 (0 .. 6)
 *   byte 16..21 via-point times as fractions of the duration (unsorted ones
 *            and ones too close must be rejected)
 *   byte 22  bits 0..1 clip fps choice; bit 2 a longer arm (0.45 m + 0.45 m);
 *            bits 3..5 knot spacing choice
 *   byte 23,24 active region start and end fractions (byte 0 bit 6)
 *   byte 25  bits 0..1 knot mode (auto, none, N per segment, an unknown
 *            value); bits 2..3 lead (auto, fixed from bits 4..7, fixed 0,
 *            an unknown value); bits 4..7 knots per segment choice and the
 *            fixed leads' choice
 *   rest     the feature, one byte a frame (uint8 -> 0 .. 12), 2 .. 600 frames
 * The solver's time budget is 1 s so that one input stays well inside
 * libFuzzer's -timeout. A broken contract traps. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intomo/intomo.h"

#define FUZZ_HARNESS "fuzz_fit"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);


enum { HEADER_BYTES = 26, MAX_FRAMES = 600, MAX_VIA = 6 };

static const double HOPS_S[4] = {0.010, 0.005, 0.020, 0.0125};
/* Index 0 and the last entries must be rejected for a fixed k. */
static const double K_VALUES[16] = {0.0,  0.001, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5,
                                    1.0,  2.0,   10.0, 1e-9, 1e6,  -0.1, NAN, INFINITY};
/* 0: the active region's duration. 0.01 and 4000 are outside 0.02 .. 3600 s. */
static const double DURATIONS_S[16] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.3,  0.5,  1.0,
                                       2.0, 3.0, 0.02, 10.0, 0.01, 4000.0, -1.0, NAN};
static const double JERK_WEIGHTS[16] = {0.0,  0.0,  1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3,
                                        1e-2, 0.1,  1.0,  10.0, 1e3,  -1e-5, NAN, INFINITY};
static const double EPSILONS[16] = {0.0,  0.0,  0.0,  0.0, 1e-6, 1e-5, 1e-4, 1e-3,
                                    1e-2, 0.1,  1.0,  1e-12, 1e3, -1e-4, NAN, INFINITY};
static const double FPS[4] = {0.0, 24.0, 30.0, 120.0};
/* 0: the default; 0.005 and 100 are outside 0.01 .. 60 s. */
static const double KNOT_SPACINGS_S[8] = {0.0, 0.01, 0.03, 0.2, 1.0, 0.005, 100.0, NAN};
static const intomo_knot_mode KNOT_MODES[4] = {INTOMO_KNOTS_AUTO, INTOMO_KNOTS_NONE,
                                               INTOMO_KNOTS_COUNT, (intomo_knot_mode)9};
/* 0 and 1001 must be rejected. */
static const int KNOTS_PER_SEGMENT[16] = {0, 1, 2, 3, 4, 5, 8, 10, 20, 50, 100, 1000, 1001, -1, 7, 1};
/* Index 12.. are outside 0 .. 10 s. */
static const double LEADS_S[16] = {0.0, 0.005, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5,
                                   1.0, 2.0,   10.0, 0.15, 11.0, -0.1, NAN, INFINITY};

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Writes what a successful fit gives to memory, as the CLI does, and frees it. */
static void export_all(const intomo_trajectory *trajectory, const intomo_contour *contour,
                       const intomo_fit_endpoints *endpoints, const intomo_fit_report *report,
                       const intomo_segmentation *seg, const double *via, size_t via_count,
                       const intomo_fit_options *fit_options,
                       const intomo_segment_options *segment_options, const char *mode,
                       uint8_t clip_byte) {
  intomo_error err;
  intomo_arm arm;
  intomo_arm_default(&arm);
  if (clip_byte & 4) arm.upper_arm_m = arm.forearm_m = 0.45;
  intomo_clip_options clip = {FPS[clip_byte & 3], "fuzz \"fit\" <&>", INTOMO_RIG_ARM, &arm,
                              NULL, NULL, 0};

  intomo_bytes gltf = {0}, bin = {0};
  intomo_status status = intomo_export_gltf_memory(trajectory, endpoints, report, &clip,
                                                   INTOMO_GLTF_BINARY, NULL, &gltf, &bin, &err);
  if (status == INTOMO_OK) {
    FUZZ_CHECK(gltf.size >= 12 && memcmp(gltf.data, "glTF", 4) == 0 && bin.size == 0);
    FUZZ_CHECK((gltf.data[8] | gltf.data[9] << 8 | gltf.data[10] << 16 |
                (size_t)gltf.data[11] << 24) == gltf.size);
  } else {
    /* Out of the arm's reach is the only expected failure. */
    FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT || status == INTOMO_ERR_NO_MEMORY);
    FUZZ_CHECK(gltf.data == NULL && bin.data == NULL);
  }
  intomo_bytes_destroy(&gltf);
  intomo_bytes_destroy(&bin);

  clip.rig = INTOMO_RIG_NONE;
  status = intomo_export_gltf_memory(trajectory, endpoints, report, &clip, INTOMO_GLTF_TEXT,
                                     "fuzz.bin", &gltf, &bin, &err);
  FUZZ_CHECK(status == INTOMO_OK || status == INTOMO_ERR_NO_MEMORY);
  if (status == INTOMO_OK) FUZZ_CHECK(gltf.size > 0 && gltf.data[0] == '{' && bin.size > 0);
  intomo_bytes_destroy(&gltf);
  intomo_bytes_destroy(&bin);

  intomo_bytes bytes = {0};
  status = intomo_export_csv_memory(trajectory, contour, report, clip.fps, &bytes, &err);
  FUZZ_CHECK(status == INTOMO_OK || status == INTOMO_ERR_NO_MEMORY);
  intomo_bytes_destroy(&bytes);

  status = intomo_plot_fit_svg(trajectory, contour, report, seg, "fuzz <fit> & \"plot\"", &bytes,
                               &err);
  FUZZ_CHECK(status == INTOMO_OK || status == INTOMO_ERR_NO_MEMORY);
  if (status == INTOMO_OK) FUZZ_CHECK(bytes.size > 0);
  intomo_bytes_destroy(&bytes);

  intomo_report_context context = {
      .input_name = "fuzz \"fit\"\t\\",
      .input_duration_s = contour->time_s[contour->frame_count - 1],
      .sample_rate_hz = 22050.0,
      .channel_count = 1,
      .endpoints = endpoints,
      .fit_options = fit_options,
      .contour_options = NULL,
      .segment_options = segment_options,
      .segments_mode = mode,
      .fps = clip.fps,
  };
  status = intomo_report_json(report, seg, via, via_count, &context, &bytes, &err);
  FUZZ_CHECK(status == INTOMO_OK || status == INTOMO_ERR_NO_MEMORY);
  if (status == INTOMO_OK) FUZZ_CHECK(bytes.size > 1 && bytes.data[bytes.size - 1] == '\n');
  intomo_bytes_destroy(&bytes);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  uint8_t h[HEADER_BYTES] = {0};
  memcpy(h, data, size < HEADER_BYTES ? size : HEADER_BYTES);
  size_t frame_count = size > HEADER_BYTES ? size - HEADER_BYTES : 0;
  if (frame_count > MAX_FRAMES) frame_count = MAX_FRAMES;
  if (frame_count < 2) return 0; /* intomo_contour_from_feature's rejection: fuzz_segment */
  const double hop_s = HOPS_S[h[0] & 3];
  const double scale = (h[0] & 0x20) ? 1.2 / 255.0 : 12.0 / 255.0;

  double feature[MAX_FRAMES];
  for (size_t i = 0; i < frame_count; i++) feature[i] = (double)data[HEADER_BYTES + i] * scale;
  intomo_contour contour;
  intomo_error err;
  if (intomo_contour_from_feature(feature, frame_count, hop_s, &contour, &err) != INTOMO_OK) {
    FUZZ_CHECK(0);
    return 0;
  }
  if ((h[0] & 0x40) && frame_count > 2) {
    size_t first = (size_t)h[23] * (frame_count - 2) / 255;
    size_t last = first + 1 + (size_t)h[24] * (frame_count - 2 - first) / 255;
    contour.active_first = first;
    contour.active_last = last;
    for (size_t i = 0; i < frame_count; i++)
      if (i < first || i > last) contour.feature[i] = contour.weight[i] = 0.0;
  }

  intomo_fit_options fit;
  memset(&fit, 0, sizeof fit);
  fit.end_condition = (h[0] & 4) ? INTOMO_END_FREE : INTOMO_END_REST;
  static const intomo_k_mode K_MODES[4] = {INTOMO_K_AREA, INTOMO_K_FREE, INTOMO_K_FIXED,
                                           (intomo_k_mode)7};
  fit.k_mode = K_MODES[(h[0] >> 3) & 3];
  fit.k_value = K_VALUES[h[1] & 15];
  fit.duration_s = DURATIONS_S[h[1] >> 4];
  fit.jerk_weight = JERK_WEIGHTS[h[2] & 15];
  fit.speed_epsilon_m_per_s = EPSILONS[h[2] >> 4];
  fit.max_iterations = h[3] == 0 ? 0 : h[3] == 255 ? -1 : 1 + h[3] % 40;
  fit.max_solve_time_s = 1.0;
  fit.knots = KNOT_MODES[h[25] & 3];
  fit.knots_per_segment = KNOTS_PER_SEGMENT[h[25] >> 4];
  fit.knot_spacing_s = KNOT_SPACINGS_S[(h[22] >> 3) & 7];
  static const intomo_lead_mode LEAD_MODES[4] = {INTOMO_LEAD_AUTO, INTOMO_LEAD_FIXED,
                                                 INTOMO_LEAD_FIXED, (intomo_lead_mode)5};
  fit.lead = LEAD_MODES[(h[25] >> 2) & 3];
  if (((h[25] >> 2) & 3) == 1) {
    fit.lead_in_s = LEADS_S[h[25] >> 4];
    fit.lead_out_s = LEADS_S[(h[25] >> 4) ^ 5];
  }

  intomo_fit_endpoints endpoints;
  intomo_fit_endpoints_default(&endpoints);
  const int endpoint_mode = h[4] & 3;
  if (endpoint_mode != 0) {
    for (int d = 0; d < 3; d++) endpoints.start_m[d] += 0.25 * signed_unit(h[5 + d]);
    for (int d = 0; d < 3; d++) {
      double delta = endpoint_mode == 1 ? signed_unit(h[8 + d])
                     : endpoint_mode == 2 ? 0.0
                                          : 2e-4 * signed_unit(h[8 + d]);
      endpoints.target_m[d] = endpoints.start_m[d] + delta;
    }
  }
  if (h[4] & 4)
    for (int d = 0; d < 3; d++) endpoints.start_velocity_m_per_s[d] = signed_unit(h[11 + d]);

  /* Via-points: none, from the segmentation (as the CLI does), or given. */
  intomo_segment_options seg_options;
  memset(&seg_options, 0, sizeof seg_options);
  intomo_segmentation seg = {0};
  int have_seg = 0;
  double via[MAX_VIA + 1] = {0};
  double *found = NULL;
  const double *via_times = NULL;
  size_t via_count = 0;
  const char *mode = "auto";
  const int via_mode = h[14] & 3;
  if (via_mode == 1 || via_mode == 2) {
    if (via_mode == 2) {
      seg_options.segment_count = 1 + h[15] % 6;
      mode = "count";
    }
    if (intomo_segment_find(&contour, &seg_options, &seg, &err) != INTOMO_OK) {
      intomo_contour_destroy(&contour);
      return 0;
    }
    have_seg = 1;
    found = malloc((seg.valley_count + 1) * sizeof(double));
    if (!found) {
      intomo_segmentation_destroy(&seg);
      intomo_contour_destroy(&contour);
      return 0;
    }
    intomo_segment_via_times(&seg, &contour, intomo_fit_time_scale(&contour, &fit), found);
    via_times = found;
    via_count = seg.valley_count;
  } else if (via_mode == 3) {
    mode = "via";
    via_count = h[15] % (MAX_VIA + 1);
    const double active_s = (double)(contour.active_last - contour.active_first) * hop_s;
    const double duration = fit.duration_s > 0.0 && isfinite(fit.duration_s) ? fit.duration_s
                                                                               : active_s;
    for (size_t i = 0; i < via_count; i++) via[i] = duration * (double)h[16 + i] / 255.0;
    /* Sorted unless bit 7 of byte 15 asks for them as given. */
    if (!(h[15] & 0x80)) qsort(via, via_count, sizeof via[0], cmp_double);
    via_times = via;
  }

  intomo_trajectory trajectory;
  intomo_fit_report report;
  intomo_status status = intomo_fit(&contour, &endpoints, via_times, via_count, &fit, &trajectory,
                                    &report, &err);
  if (endpoint_mode == 2) FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT);
  if (status != INTOMO_OK) {
    FUZZ_CHECK(is_zeroed(&trajectory, sizeof trajectory));
    FUZZ_CHECK(is_zeroed(&report, sizeof report));
    FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT || status == INTOMO_ERR_FIT ||
               status == INTOMO_ERR_NO_MEMORY);
  } else {
    FUZZ_CHECK(intomo_trajectory_check(&trajectory, &err) == INTOMO_OK);
    FUZZ_CHECK(report.knot_count == trajectory.knot_count && report.knots != NULL);
    FUZZ_CHECK(report.via_count == via_count);
    FUZZ_CHECK(trajectory.knot_count >= via_count + 2);
    FUZZ_CHECK(trajectory.knot_count == via_count + 2 + report.shape_knot_count +
                                            (report.lead_in_s > 0.0) + (report.lead_out_s > 0.0));
    if (fit.knots == INTOMO_KNOTS_NONE)
      FUZZ_CHECK(report.shape_knot_count == 0 &&
                 (fit.lead != INTOMO_LEAD_AUTO ||
                  (report.lead_in_s == 0.0 && report.lead_out_s == 0.0)));
    FUZZ_CHECK(report.segment_count == via_count + 1 && report.segments != NULL);
    FUZZ_CHECK(report.lead_in_s >= 0.0 && report.lead_out_s >= 0.0 &&
               report.lead_in_s + report.lead_out_s < report.duration_s);
    FUZZ_CHECK(report.knots[0].kind == INTOMO_KNOT_START &&
               report.knots[report.knot_count - 1].kind == INTOMO_KNOT_END);
    for (size_t i = 0, v = 0; i < report.knot_count; i++) {
      FUZZ_CHECK(report.knots[i].time_s == trajectory.knots[i].time_s);
      if (report.knots[i].kind != INTOMO_KNOT_VIA) continue;
      FUZZ_CHECK(v < via_count &&
                 fabs(report.knots[i].time_s - (report.lead_in_s + via_times[v])) <=
                     1e-9 * (1.0 + report.duration_s));
      v++;
    }
    const intomo_knot *first = &trajectory.knots[0];
    const intomo_knot *last = &trajectory.knots[trajectory.knot_count - 1];
    for (int d = 0; d < 3; d++) {
      FUZZ_CHECK(first->position_m[d] == endpoints.start_m[d]);
      FUZZ_CHECK(first->velocity_m_per_s[d] == endpoints.start_velocity_m_per_s[d]);
      FUZZ_CHECK(last->position_m[d] == endpoints.target_m[d]);
      if (fit.end_condition == INTOMO_END_REST) FUZZ_CHECK(last->velocity_m_per_s[d] == 0.0);
    }
    FUZZ_CHECK(isfinite(report.duration_s) && report.duration_s > 0.0);
    FUZZ_CHECK(isfinite(report.k_m_per_s));
    export_all(&trajectory, &contour, &endpoints, &report, have_seg ? &seg : NULL, via_times,
               via_count, &fit, have_seg ? &seg_options : NULL, mode, h[22]);
  }
  intomo_fit_report_destroy(&report);
  intomo_trajectory_destroy(&trajectory);
  free(found);
  intomo_segmentation_destroy(&seg);
  intomo_contour_destroy(&contour);
  return 0;
}
