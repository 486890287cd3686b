/* intomo fuzz harness: bytes -> intomo_contour_analyse (then the contour's
 * CSV, its SVG plot and a default segmentation).
 *
 * Input layout (fixed-size decoding; missing bytes read as 0):
 *   byte 0   sample rate: low 2 bits choose 8000 / 16000 / 22050 / 44100 Hz
 *   byte 1   bit 0 feature (pitch / loudness), bit 1 longest_stretch,
 *            bits 2..4 hop choice, bits 5..7 longest bridged gap choice
 *   byte 2   low 3 bits F0 range choice, high bits YIN threshold choice
 *   byte 3   floor percentile choice
 *   rest     mono samples, int16 little-endian (a trailing odd byte is dropped)
 * A few option choices are out of range on purpose: they must be rejected
 * with INTOMO_ERR_INVALID_ARGUMENT. A broken contract traps. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intomo/intomo.h"

#define FUZZ_HARNESS "fuzz_analyse"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);


enum { HEADER_BYTES = 4 };

static const double RATES_HZ[4] = {8000.0, 16000.0, 22050.0, 44100.0};
/* 0 is the default; 0.0005 and 0.2 are outside 0.001 .. 0.1 s. */
static const double HOPS_S[8] = {0.0, 0.010, 0.005, 0.020, 0.0125, 0.001, 0.0005, 0.2};
/* 0 is the default (0.30 s); 0.001 is below one hop for most hops; 20 > 10 s. */
static const double GAPS_S[8] = {0.0, 0.05, 0.10, 0.30, 1.0, 10.0, 0.001, 20.0};
/* {min, max}; {0, 0} the defaults. The last two break the rules (max <= 1.5
 * min; min < 20 Hz), and {80, 4000} is above rate/4 at the lower rates. */
static const double F0_RANGES_HZ[8][2] = {{0.0, 0.0},    {75.0, 400.0}, {50.0, 1000.0},
                                          {150.0, 600.0}, {20.0, 31.0},  {80.0, 4000.0},
                                          {200.0, 250.0}, {10.0, 300.0}};
/* 0 is the default; 1.0 is outside (0, 1). */
static const double YIN_THRESHOLDS[8] = {0.0, 0.05, 0.10, 0.15, 0.30, 0.50, 0.95, 1.0};
/* 0 is the default; 60 is outside 0 .. 50. */
static const double FLOOR_PERCENTILES[4] = {0.0, 10.0, 50.0, 60.0};

static void check_contour(const intomo_contour *c) {
  FUZZ_CHECK(c->frame_count >= 2 && c->hop_s > 0.0);
  FUZZ_CHECK(c->time_s && c->f0_hz && c->voiced_prob && c->loudness_db && c->feature && c->weight);
  FUZZ_CHECK(c->active_first <= c->active_last && c->active_last < c->frame_count);
  for (size_t i = 0; i < c->frame_count; i++) {
    if (!(isfinite(c->feature[i]) && c->feature[i] >= 0.0))
      fprintf(stderr, "fuzz_analyse: frame %zu of %zu (active %zu .. %zu): feature %g, f0 %g Hz, "
              "floor %g Hz\n", i, c->frame_count, c->active_first, c->active_last, c->feature[i],
              c->f0_hz[i], c->floor_hz);
    FUZZ_CHECK(isfinite(c->time_s[i]) && isfinite(c->f0_hz[i]) && c->f0_hz[i] >= 0.0);
    FUZZ_CHECK(c->voiced_prob[i] >= 0.0 && c->voiced_prob[i] <= 1.0);
    FUZZ_CHECK(isfinite(c->loudness_db[i]) && c->loudness_db[i] >= -120.0 - 1e-9);
    FUZZ_CHECK(isfinite(c->feature[i]) && c->feature[i] >= 0.0);
    FUZZ_CHECK(c->weight[i] >= 0.0 && c->weight[i] <= 1.0);
    if (i < c->active_first || i > c->active_last) FUZZ_CHECK(c->weight[i] == 0.0);
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  uint8_t header[HEADER_BYTES] = {0};
  memcpy(header, data, size < HEADER_BYTES ? size : HEADER_BYTES);
  const size_t sample_count = size > HEADER_BYTES ? (size - HEADER_BYTES) / 2 : 0;

  intomo_contour_options options;
  memset(&options, 0, sizeof options);
  options.feature = (header[1] & 1) ? INTOMO_FEATURE_LOUDNESS : INTOMO_FEATURE_PITCH;
  options.longest_stretch = (header[1] >> 1) & 1;
  options.hop_s = HOPS_S[(header[1] >> 2) & 7];
  options.max_gap_s = GAPS_S[(header[1] >> 5) & 7];
  options.f0_min_hz = F0_RANGES_HZ[header[2] & 7][0];
  options.f0_max_hz = F0_RANGES_HZ[header[2] & 7][1];
  options.yin_threshold = YIN_THRESHOLDS[(header[2] >> 3) & 7];
  options.floor_percentile = FLOOR_PERCENTILES[(header[2] >> 6) & 3];
  if (header[3] & 0x80) options.floor_percentile = (double)(header[3] & 0x7f) * 0.5; /* 0 .. 63.5 */

  intomo_audio audio;
  memset(&audio, 0, sizeof audio);
  audio.sample_rate_hz = RATES_HZ[header[0] & 3];
  audio.channel_count_in_file = 1;
  memcpy(audio.format_name, "RAW", 4);
  audio.frame_count = sample_count;
  /* One extra float so that an empty input still has a (non-NULL) buffer;
   * frame_count 0 must be rejected. */
  audio.samples = malloc((sample_count + 1) * sizeof(float));
  if (!audio.samples) return 0;
  for (size_t i = 0; i < sample_count; i++) {
    const uint8_t *p = data + HEADER_BYTES + 2 * i;
    int16_t v = (int16_t)(uint16_t)(p[0] | (p[1] << 8));
    audio.samples[i] = (float)v / 32768.0f;
  }

  intomo_contour contour;
  intomo_error err;
  memset(&err, 0, sizeof err);
  intomo_status status = intomo_contour_analyse(&audio, &options, "fuzz", &contour, &err);
  if (status != INTOMO_OK) {
    FUZZ_CHECK(is_zeroed(&contour, sizeof contour));
    FUZZ_CHECK(memchr(err.message, '\0', sizeof err.message) != NULL);
    FUZZ_CHECK(status == INTOMO_ERR_INVALID_ARGUMENT || status == INTOMO_ERR_NO_VOICE ||
               status == INTOMO_ERR_NO_MEMORY);
    free(audio.samples);
    return 0;
  }
  check_contour(&contour);
  FUZZ_CHECK(contour.feature_kind == options.feature);

  intomo_bytes csv = {0}, svg = {0}, json = {0};
  if (intomo_export_contour_csv_memory(&contour, &csv, &err) == INTOMO_OK)
    FUZZ_CHECK(csv.data != NULL && csv.size > 0);
  if (intomo_plot_contour_svg(&contour, "fuzz <&\"'>", &svg, &err) == INTOMO_OK)
    FUZZ_CHECK(svg.data != NULL && svg.size > 0);
  intomo_segmentation segmentation;
  if (intomo_segment_find(&contour, NULL, &segmentation, &err) == INTOMO_OK) {
    FUZZ_CHECK(segmentation.valley_count ==
               (segmentation.peak_count > 0 ? segmentation.peak_count - 1 : 0));
    if (intomo_segmentation_json(&segmentation, "fuzz", &json, &err) == INTOMO_OK)
      FUZZ_CHECK(json.data != NULL && json.size > 0);
  }
  intomo_bytes_destroy(&csv);
  intomo_bytes_destroy(&svg);
  intomo_bytes_destroy(&json);
  intomo_segmentation_destroy(&segmentation);
  intomo_contour_destroy(&contour);
  free(audio.samples);
  return 0;
}
