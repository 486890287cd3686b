/* intomo fuzz harness: bytes -> intomo_contour_from_feature ->
 * intomo_segment_find (then the via-point times and the segmentation JSON).
 *
 * Input layout (fixed-size decoding; missing bytes read as 0):
 *   byte 0   low 2 bits hop choice; bit 2: an active sub-region from bytes 6..7;
 *            bit 3: the feature scale is 0 .. 1.2 instead of 0 .. 12
 *   byte 1   --segments: < 0x80 automatic (0); else a count from a table
 *            (1 .. 12, and out-of-range values that must be rejected)
 *   byte 2   min_prominence choice
 *   byte 3   min_prominence_fraction choice
 *   byte 4   min_distance_s choice
 *   byte 5   min_segment_s choice
 *   byte 6,7 active region start and end, as fractions of the series
 *   rest     the feature, one byte a frame: uint8 -> 0 .. 12 semitones
 *            (2 .. 4000 frames; fewer than 2 must be rejected)
 * Option tables hold a few values the API must reject (negative, NaN,
 * infinite, fraction > 1): those calls must return
 * INTOMO_ERR_INVALID_ARGUMENT. A broken contract traps. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intomo/intomo.h"

#define FUZZ_HARNESS "fuzz_segment"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);


enum { HEADER_BYTES = 8, MAX_FRAMES = 4000 };

static const double HOPS_S[4] = {0.010, 0.005, 0.020, 0.001};
static const int COUNTS[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 100, 10000, 10001, -1, 0};
/* Index 0 is the default. The last entries must be rejected. */
static const double PROMINENCES[16] = {0.0, 0.05, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0,
                                       3.0, 5.0,  12.0, 1e300, 1e-300, -1.0, NAN, INFINITY};
static const double FRACTIONS[16] = {0.0, 0.01, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5,
                                     0.75, 0.99, 1.0, 1e-300, 1.5, -0.1, NAN, INFINITY};
static const double DISTANCES_S[16] = {0.0,  0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15,
                                       0.3,  1.0,   10.0,  1e300, 1e-300, -0.1, NAN, INFINITY};
static const double SEGMENTS_S[16] = {0.0,  0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2,
                                      0.5,  1.0,   10.0,  1e300, 1e-300, -0.1, NAN,
                                      INFINITY};

static int options_valid(const intomo_segment_options *o) {
  intomo_segment_options r;
  intomo_segment_options_resolve(o, &r);
  return r.segment_count >= 0 && r.segment_count <= 10000 && r.min_prominence >= 0.0 &&
         isfinite(r.min_prominence) && r.min_prominence_fraction >= 0.0 &&
         r.min_prominence_fraction <= 1.0 && r.min_distance_s > 0.0 &&
         r.min_distance_s <= 3600.0 && r.min_segment_s > 0.0 && r.min_segment_s <= 3600.0;
}

static void check_segmentation(const intomo_segmentation *s, const intomo_contour *c,
                               const intomo_segment_options *o) {
  FUZZ_CHECK(s->valley_count == (s->peak_count > 0 ? s->peak_count - 1 : 0));
  FUZZ_CHECK(s->peak_count == 0 || s->peaks != NULL);
  FUZZ_CHECK(s->valley_count == 0 || s->valleys != NULL);
  if (o->segment_count > 0) FUZZ_CHECK(s->peak_count == (size_t)o->segment_count);
  for (size_t i = 0; i < s->peak_count; i++) {
    const intomo_peak *p = &s->peaks[i];
    /* The first and last frames of the region are never peaks. */
    FUZZ_CHECK(p->frame > c->active_first && p->frame < c->active_last);
    FUZZ_CHECK(p->time_s == c->time_s[p->frame] && p->height == c->feature[p->frame]);
    FUZZ_CHECK(isfinite(p->prominence) && p->prominence >= 0.0);
    if (i > 0) FUZZ_CHECK(s->peaks[i - 1].frame < p->frame);
  }
  for (size_t i = 0; i < s->valley_count; i++) {
    const intomo_valley *v = &s->valleys[i];
    FUZZ_CHECK(v->frame > s->peaks[i].frame && v->frame < s->peaks[i + 1].frame);
    FUZZ_CHECK(v->height == c->feature[v->frame] && v->time_s == c->time_s[v->frame]);
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  uint8_t h[HEADER_BYTES] = {0};
  memcpy(h, data, size < HEADER_BYTES ? size : HEADER_BYTES);
  size_t frame_count = size > HEADER_BYTES ? size - HEADER_BYTES : 0;
  if (frame_count > MAX_FRAMES) frame_count = MAX_FRAMES;
  const double hop_s = HOPS_S[h[0] & 3];
  const double scale = (h[0] & 8) ? 1.2 / 255.0 : 12.0 / 255.0;

  double *feature = calloc(frame_count + 1, sizeof(double));
  if (!feature) return 0;
  for (size_t i = 0; i < frame_count; i++) feature[i] = (double)data[HEADER_BYTES + i] * scale;

  intomo_contour contour;
  intomo_error err;
  intomo_status status = intomo_contour_from_feature(feature, frame_count, hop_s, &contour, &err);
  free(feature);
  if (frame_count < 2) FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT);
  if (status != INTOMO_OK) return 0;
  FUZZ_CHECK(contour.frame_count == frame_count && contour.active_first == 0 &&
             contour.active_last == frame_count - 1);
  if ((h[0] & 4) && frame_count > 2) {
    /* A sub-region, as analysis leaves one: first < last < frame_count. */
    size_t first = (size_t)h[6] * (frame_count - 2) / 255;
    size_t last = first + 1 + (size_t)h[7] * (frame_count - 2 - first) / 255;
    contour.active_first = first;
    contour.active_last = last;
  }

  intomo_segment_options options;
  memset(&options, 0, sizeof options);
  options.segment_count = h[1] < 0x80 ? 0 : COUNTS[h[1] & 15];
  options.min_prominence = PROMINENCES[h[2] & 15];
  options.min_prominence_fraction = FRACTIONS[h[3] & 15];
  options.min_distance_s = DISTANCES_S[h[4] & 15];
  options.min_segment_s = SEGMENTS_S[h[5] & 15];

  intomo_segmentation seg;
  status = intomo_segment_find(&contour, &options, &seg, &err);
  if (!options_valid(&options)) FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT);
  if (status != INTOMO_OK) {
    FUZZ_CHECK(seg.peak_count == 0 && seg.peaks == NULL && seg.valleys == NULL);
    FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT || status == INTOMO_ERR_NO_MEMORY);
    /* Only --segments N may fail on a valid contour with valid options. */
    if (options_valid(&options) && status == INTOMO_ERR_INVALID_ARGUMENT)
      FUZZ_CHECK(options.segment_count > 0);
    intomo_contour_destroy(&contour);
    return 0;
  }
  check_segmentation(&seg, &contour, &options);

  double *via = malloc((seg.valley_count + 1) * sizeof(double));
  if (via) {
    const double start = contour.time_s[contour.active_first];
    const double scale_motion = (h[0] & 0x10) ? 0.5 : 1.0;
    intomo_segment_via_times(&seg, &contour, scale_motion, via);
    for (size_t i = 0; i < seg.valley_count; i++) {
      FUZZ_CHECK(via[i] > 0.0 &&
                 via[i] < (contour.time_s[contour.active_last] - start) * scale_motion + 1e-12);
      if (i > 0) FUZZ_CHECK(via[i] > via[i - 1]);
    }
    free(via);
  }
  intomo_bytes json = {0};
  if (intomo_segmentation_json(&seg, "fuzz \"segment\"", &json, &err) == INTOMO_OK)
    FUZZ_CHECK(json.data != NULL && json.size > 0 && json.data[0] == '{');
  intomo_bytes_destroy(&json);
  intomo_segmentation_destroy(&seg);
  intomo_contour_destroy(&contour);
  return 0;
}
