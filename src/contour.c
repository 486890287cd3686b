/* intomo — stage 2: the intonation contour.
 *
 * F0 by YIN (de Cheveigne & Kawahara 2002): the difference function computed
 * through an FFT cross-correlation (kissfft), cumulative-mean normalisation,
 * the first dip below an absolute threshold, parabolic interpolation. The
 * voicing decision combines the YIN aperiodicity with a level gate; voiced
 * islands shorter than a few frames are dropped, short gaps closed, and F0 is
 * median-smoothed to remove isolated octave errors. The feature P is the
 * pitch in semitones above a low percentile of voiced F0 (or the level above
 * the noise floor), bridged linearly across unvoiced frames inside the active
 * region.
 */
#include "intomo/contour.h"

#include <kiss_fftr.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double DEFAULT_HOP_S = 0.010;
static const double DEFAULT_F0_MIN_HZ = 60.0;
static const double DEFAULT_F0_MAX_HZ = 800.0;
static const double DEFAULT_YIN_THRESHOLD = 0.15;
static const double DEFAULT_FLOOR_PERCENTILE = 2.0;
static const double SILENCE_BELOW_PEAK_DB = 45.0; /* frames this far below the loudest are silent */
static const double SILENCE_ABSOLUTE_DB = -70.0;
static const double MIN_VOICED_RUN_S = 0.100;   /* "no voiced sound" below this */
static const double LOUDNESS_FLOOR_DB = -120.0;
static const double BRIDGED_WEIGHT = 0.25;
static const double MIN_FEATURE_RANGE = 0.05;  /* semitones or dB */
static const double EDGE_APERIODICITY = 0.75;
static const double EDGE_SEMITONES = 2.0;
enum { MIN_ISLAND_FRAMES = 3, MAX_CLOSED_GAP_FRAMES = 2, F0_MEDIAN_FRAMES = 3, EDGE_FRAMES = 2 };

void intomo_contour_destroy(intomo_contour *contour) {
  if (!contour) return;
  free(contour->time_s);
  free(contour->f0_hz);
  free(contour->voiced_prob);
  free(contour->loudness_db);
  free(contour->feature);
  free(contour->weight);
  memset(contour, 0, sizeof *contour);
}

static intomo_status contour_alloc(size_t frame_count, intomo_contour *out, intomo_error *err) {
  memset(out, 0, sizeof *out);
  out->frame_count = frame_count;
  out->time_s = calloc(frame_count, sizeof(double));
  out->f0_hz = calloc(frame_count, sizeof(double));
  out->voiced_prob = calloc(frame_count, sizeof(double));
  out->loudness_db = calloc(frame_count, sizeof(double));
  out->feature = calloc(frame_count, sizeof(double));
  out->weight = calloc(frame_count, sizeof(double));
  if (!out->time_s || !out->f0_hz || !out->voiced_prob || !out->loudness_db ||
      !out->feature || !out->weight) {
    intomo_contour_destroy(out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for a contour of %zu frames",
                            frame_count);
  }
  return INTOMO_OK;
}

intomo_status intomo_contour_from_feature(const double *feature, size_t frame_count,
                                          double hop_s, intomo_contour *out,
                                          intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output contour given");
  memset(out, 0, sizeof *out);
  if (!feature || frame_count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "a contour needs at least 2 feature values");
  if (!(hop_s > 0.0) || !isfinite(hop_s))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "hop %g s is not positive", hop_s);
  for (size_t i = 0; i < frame_count; i++) {
    if (!isfinite(feature[i]) || feature[i] < 0.0)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "feature value %zu (%g) is not a finite number >= 0", i, feature[i]);
  }
  intomo_status status = contour_alloc(frame_count, out, err);
  if (status != INTOMO_OK) return status;
  out->hop_s = hop_s;
  for (size_t i = 0; i < frame_count; i++) {
    out->time_s[i] = (double)i * hop_s;
    out->voiced_prob[i] = 1.0;
    out->loudness_db[i] = LOUDNESS_FLOOR_DB;
    out->feature[i] = feature[i];
    out->weight[i] = 1.0;
  }
  out->active_first = 0;
  out->active_last = frame_count - 1;
  out->feature_kind = INTOMO_FEATURE_PITCH;
  return INTOMO_OK;
}

/* --- YIN ----------------------------------------------------------------- */

typedef struct yin_state {
  size_t window;      /* integration length W, samples */
  size_t lag_min, lag_max;
  size_t frame_length; /* W + lag_max */
  size_t fft_size;
  kiss_fftr_cfg forward, inverse;
  float *a, *b, *corr;
  kiss_fft_cpx *spectrum_a, *spectrum_b;
  double *energy_prefix; /* prefix sums of b^2 */
  double *cmnd;          /* normalised difference, lag_max + 1 */
} yin_state;

static void yin_destroy(yin_state *y) {
  kiss_fftr_free(y->forward);
  kiss_fftr_free(y->inverse);
  free(y->a);
  free(y->b);
  free(y->corr);
  free(y->spectrum_a);
  free(y->spectrum_b);
  free(y->energy_prefix);
  free(y->cmnd);
  memset(y, 0, sizeof *y);
}

static int yin_create(yin_state *y, double sample_rate_hz, double f0_min_hz, double f0_max_hz) {
  memset(y, 0, sizeof *y);
  y->lag_min = (size_t)floor(sample_rate_hz / f0_max_hz);
  if (y->lag_min < 2) y->lag_min = 2;
  y->lag_max = (size_t)ceil(sample_rate_hz / f0_min_hz) + 1;
  y->window = y->lag_max;
  y->frame_length = y->window + y->lag_max + 1;
  y->fft_size = 2;
  while (y->fft_size < y->frame_length) y->fft_size *= 2;
  y->forward = kiss_fftr_alloc((int)y->fft_size, 0, NULL, NULL);
  y->inverse = kiss_fftr_alloc((int)y->fft_size, 1, NULL, NULL);
  y->a = calloc(y->fft_size, sizeof(float));
  y->b = calloc(y->fft_size, sizeof(float));
  y->corr = calloc(y->fft_size, sizeof(float));
  y->spectrum_a = calloc(y->fft_size / 2 + 1, sizeof(kiss_fft_cpx));
  y->spectrum_b = calloc(y->fft_size / 2 + 1, sizeof(kiss_fft_cpx));
  y->energy_prefix = calloc(y->frame_length + 1, sizeof(double));
  y->cmnd = calloc(y->lag_max + 2, sizeof(double));
  if (!y->forward || !y->inverse || !y->a || !y->b || !y->corr || !y->spectrum_a ||
      !y->spectrum_b || !y->energy_prefix || !y->cmnd) {
    yin_destroy(y);
    return 0;
  }
  return 1;
}

/* Fills y->b with the frame starting at sample `start` (zeros outside). */
static void yin_load_frame(yin_state *y, const float *samples, size_t count, long long start) {
  memset(y->b, 0, sizeof(float) * y->fft_size);
  for (size_t j = 0; j < y->frame_length; j++) {
    long long i = start + (long long)j;
    if (i >= 0 && (size_t)i < count) y->b[j] = samples[i];
  }
}

/* Runs YIN on the loaded frame. Returns the aperiodicity (minimum of the
 * normalised difference) and writes the F0 estimate. */
static double yin_estimate(yin_state *y, double sample_rate_hz, double threshold, double *f0_hz) {
  const size_t W = y->window;
  memset(y->a, 0, sizeof(float) * y->fft_size);
  memcpy(y->a, y->b, sizeof(float) * W);
  kiss_fftr(y->forward, y->a, y->spectrum_a);
  kiss_fftr(y->forward, y->b, y->spectrum_b);
  for (size_t k = 0; k <= y->fft_size / 2; k++) {
    kiss_fft_cpx pa = y->spectrum_a[k], pb = y->spectrum_b[k];
    /* conj(A) * B: correlation r(tau) = sum_j a_j b_{j+tau} */
    kiss_fft_cpx product = {pa.r * pb.r + pa.i * pb.i, pa.r * pb.i - pa.i * pb.r};
    y->spectrum_a[k] = product;
  }
  kiss_fftri(y->inverse, y->spectrum_a, y->corr);
  const double scale = 1.0 / (double)y->fft_size;
  y->energy_prefix[0] = 0.0;
  for (size_t j = 0; j < y->frame_length; j++)
    y->energy_prefix[j + 1] = y->energy_prefix[j] + (double)y->b[j] * y->b[j];
  const double energy0 = y->energy_prefix[W];
  double running = 0.0;
  y->cmnd[0] = 1.0;
  for (size_t tau = 1; tau <= y->lag_max; tau++) {
    double energy_tau = y->energy_prefix[tau + W] - y->energy_prefix[tau];
    double d = energy0 + energy_tau - 2.0 * y->corr[tau] * scale;
    if (d < 0.0) d = 0.0;
    running += d;
    y->cmnd[tau] = running > 0.0 ? d * (double)tau / running : 1.0;
  }
  /* First dip below the threshold, followed down to its local minimum. */
  size_t best = 0;
  for (size_t tau = y->lag_min; tau < y->lag_max; tau++) {
    if (y->cmnd[tau] < threshold) {
      while (tau + 1 < y->lag_max && y->cmnd[tau + 1] < y->cmnd[tau]) tau++;
      best = tau;
      break;
    }
  }
  if (best == 0) { /* no dip: the global minimum, reported as aperiodic */
    best = y->lag_min;
    for (size_t tau = y->lag_min; tau < y->lag_max; tau++)
      if (y->cmnd[tau] < y->cmnd[best]) best = tau;
  }
  double shift = 0.0;
  if (best > y->lag_min && best + 1 <= y->lag_max) {
    double l = y->cmnd[best - 1], c = y->cmnd[best], r = y->cmnd[best + 1];
    double denominator = l - 2.0 * c + r;
    if (denominator > 0.0) shift = 0.5 * (l - r) / denominator;
    if (shift > 0.5) shift = 0.5;
    if (shift < -0.5) shift = -0.5;
  }
  *f0_hz = sample_rate_hz / ((double)best + shift);
  return y->cmnd[best];
}

/* --- helpers ------------------------------------------------------------- */

static int compare_doubles(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Percentile (0..100) of values[0..n), n > 0; sorts a copy in scratch. */
static double percentile(const double *values, size_t n, double pct, double *scratch) {
  memcpy(scratch, values, n * sizeof(double));
  qsort(scratch, n, sizeof(double), compare_doubles);
  double position = pct / 100.0 * (double)(n - 1);
  size_t lo = (size_t)floor(position);
  size_t hi = lo + 1 < n ? lo + 1 : lo;
  double t = position - (double)lo;
  return scratch[lo] * (1.0 - t) + scratch[hi] * t;
}

/* Sets runs of `value` shorter than min_length (bounded by the other value on
 * both sides, or by the edges when edges_count is set) to the other value. */
static void remove_short_runs(unsigned char *flags, size_t n, unsigned char value,
                              size_t min_length, int interior_only) {
  size_t i = 0;
  while (i < n) {
    if (flags[i] != value) { i++; continue; }
    size_t j = i;
    while (j < n && flags[j] == value) j++;
    int interior = i > 0 && j < n;
    if (j - i < min_length && (interior || !interior_only))
      memset(flags + i, value ? 0 : 1, j - i);
    i = j;
  }
}

static size_t longest_run(const unsigned char *flags, size_t n) {
  size_t best = 0, run = 0;
  for (size_t i = 0; i < n; i++) {
    run = flags[i] ? run + 1 : 0;
    if (run > best) best = run;
  }
  return best;
}

/* Median of the voiced F0 values within +-half frames, voiced frames only. */
static void median_smooth_voiced(double *f0_hz, const unsigned char *voiced, size_t n,
                                 size_t half, double *scratch_in, double *out) {
  for (size_t i = 0; i < n; i++) {
    out[i] = f0_hz[i];
    if (!voiced[i]) continue;
    size_t m = 0;
    size_t lo = i >= half ? i - half : 0, hi = i + half < n ? i + half : n - 1;
    for (size_t k = lo; k <= hi; k++)
      if (voiced[k]) scratch_in[m++] = f0_hz[k];
    qsort(scratch_in, m, sizeof(double), compare_doubles);
    out[i] = m % 2 ? scratch_in[m / 2] : 0.5 * (scratch_in[m / 2 - 1] + scratch_in[m / 2]);
  }
  memcpy(f0_hz, out, n * sizeof(double));
}

/* --- analysis ------------------------------------------------------------ */

static intomo_status check_options(const intomo_contour_options *o, double sample_rate_hz,
                                   const char *name, intomo_error *err) {
  if (!(o->hop_s >= 0.001 && o->hop_s <= 0.1))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: hop %g s is outside 0.001 .. 0.1 s", name, o->hop_s);
  if (!(o->f0_min_hz >= 20.0 && o->f0_max_hz > o->f0_min_hz * 1.5 &&
        o->f0_max_hz <= sample_rate_hz / 4.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: F0 range %g .. %g Hz is not usable at %g Hz sampling (need "
                            "min >= 20, max > 1.5 min, max <= rate/4)",
                            name, o->f0_min_hz, o->f0_max_hz, sample_rate_hz);
  if (!(o->yin_threshold > 0.0 && o->yin_threshold < 1.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: YIN threshold %g is outside (0, 1)", name, o->yin_threshold);
  if (!(o->floor_percentile >= 0.0 && o->floor_percentile <= 50.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: floor percentile %g is outside 0 .. 50", name,
                            o->floor_percentile);
  if (o->feature != INTOMO_FEATURE_PITCH && o->feature != INTOMO_FEATURE_LOUDNESS)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "%s: unknown feature %d", name,
                            (int)o->feature);
  return INTOMO_OK;
}

void intomo_contour_options_resolve(const intomo_contour_options *given,
                                    intomo_contour_options *out) {
  intomo_contour_options o;
  memset(&o, 0, sizeof o);
  if (given) o = *given;
  if (o.hop_s == 0.0) o.hop_s = DEFAULT_HOP_S;
  if (o.f0_min_hz == 0.0) o.f0_min_hz = DEFAULT_F0_MIN_HZ;
  if (o.f0_max_hz == 0.0) o.f0_max_hz = DEFAULT_F0_MAX_HZ;
  if (o.yin_threshold == 0.0) o.yin_threshold = DEFAULT_YIN_THRESHOLD;
  if (o.floor_percentile == 0.0) o.floor_percentile = DEFAULT_FLOOR_PERCENTILE;
  *out = o;
}

/* Frame-by-frame F0, aperiodicity and level. */
static intomo_status track_frames(const intomo_audio *audio, const intomo_contour_options *o,
                                  intomo_contour *c, double *aperiodicity,
                                  intomo_error *err) {
  yin_state y;
  if (!yin_create(&y, audio->sample_rate_hz, o->f0_min_hz, o->f0_max_hz))
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for the pitch tracker");
  const double rate = audio->sample_rate_hz;
  /* The products x_j x_{j+tau} of lag tau span W + tau samples from the frame
   * start: place the frame so that this span is centred on the frame time for
   * the lag of the previous periodic frame (the longest lag otherwise), so F0
   * is not read early on rising and falling pitch. */
  double lag_guess = (double)y.lag_max;
  const size_t level_half = (size_t)ceil(fmax(o->hop_s, 0.5 * (double)y.window / rate) * rate);
  for (size_t i = 0; i < c->frame_count; i++) {
    c->time_s[i] = (double)i * o->hop_s;
    long long centre = llround(c->time_s[i] * rate);
    long long start = centre - llround(0.5 * ((double)y.window + lag_guess));
    yin_load_frame(&y, audio->samples, audio->frame_count, start);
    double f0 = 0.0;
    aperiodicity[i] = yin_estimate(&y, rate, o->yin_threshold, &f0);
    c->f0_hz[i] = f0;
    lag_guess = aperiodicity[i] < o->yin_threshold ? rate / f0 : (double)y.lag_max;
    double sum = 0.0;
    size_t n = 0;
    for (long long k = centre - (long long)level_half; k <= centre + (long long)level_half; k++) {
      if (k >= 0 && (size_t)k < audio->frame_count) sum += (double)audio->samples[k] * audio->samples[k];
      n++;
    }
    double rms = sqrt(sum / (double)n);
    double db = rms > 0.0 ? 20.0 * log10(rms) : LOUDNESS_FLOOR_DB;
    c->loudness_db[i] = db < LOUDNESS_FLOOR_DB ? LOUDNESS_FLOOR_DB : db;
  }
  yin_destroy(&y);
  return INTOMO_OK;
}

/* A frame's analysis window reaches about half a window either side of it,
 * so the frames at the voice's onset and offset see the voice only in part
 * and seldom pass the periodicity threshold: the motion would start late and
 * end early. Up to EDGE_FRAMES frames beyond an end of the voice join it when
 * they are above the level gate, loosely periodic (aperiodicity below
 * EDGE_APERIODICITY) and within EDGE_SEMITONES of the voiced frame next to
 * them. Returns the new end frame. */
static size_t extend_edge(intomo_contour *c, const double *aperiodicity, unsigned char *voiced,
                          double gate_db, size_t edge, int step, size_t frame_count) {
  for (int k = 0; k < EDGE_FRAMES; k++) {
    if ((step < 0 && edge == 0) || (step > 0 && edge + 1 >= frame_count)) break;
    size_t next = step < 0 ? edge - 1 : edge + 1;
    if (!(c->loudness_db[next] > gate_db && aperiodicity[next] < EDGE_APERIODICITY &&
          fabs(12.0 * log2(c->f0_hz[next] / c->f0_hz[edge])) < EDGE_SEMITONES))
      break;
    voiced[next] = 1;
    edge = next;
  }
  return edge;
}

/* Linear bridging of values[first..last] across frames where known[] is 0. */
static void bridge_gaps(double *values, const unsigned char *known, size_t first, size_t last) {
  size_t previous = first;
  for (size_t i = first + 1; i <= last; i++) {
    if (!known[i]) continue;
    for (size_t k = previous + 1; k < i; k++) {
      double t = (double)(k - previous) / (double)(i - previous);
      values[k] = values[previous] * (1.0 - t) + values[i] * t;
    }
    previous = i;
  }
}

intomo_status intomo_contour_analyse(const intomo_audio *audio,
                                     const intomo_contour_options *options, const char *name,
                                     intomo_contour *out, intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output contour given");
  memset(out, 0, sizeof *out);
  if (!name || !*name) name = "(audio)";
  if (!audio || !audio->samples || audio->frame_count == 0 || !(audio->sample_rate_hz > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "%s: no audio to analyse", name);
  intomo_contour_options o;
  intomo_contour_options_resolve(options, &o);
  intomo_status status = check_options(&o, audio->sample_rate_hz, name, err);
  if (status != INTOMO_OK) return status;

  const double duration_s = (double)audio->frame_count / audio->sample_rate_hz;
  const size_t frame_count = (size_t)floor(duration_s / o.hop_s) + 1;
  if (duration_s < MIN_VOICED_RUN_S)
    return intomo_error_set(err, INTOMO_ERR_NO_VOICE,
                            "no voiced sound found in %s: the audio lasts only %.0f ms", name,
                            duration_s * 1000.0);
  status = contour_alloc(frame_count, out, err);
  if (status != INTOMO_OK) return status;
  out->hop_s = o.hop_s;
  out->feature_kind = o.feature;

  double *aperiodicity = calloc(frame_count, sizeof(double));
  double *scratch = calloc(frame_count, sizeof(double));
  double *scratch2 = calloc(frame_count, sizeof(double));
  unsigned char *voiced = calloc(frame_count, 1);
  if (!aperiodicity || !scratch || !scratch2 || !voiced) {
    status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
    goto done;
  }
  status = track_frames(audio, &o, out, aperiodicity, err);
  if (status != INTOMO_OK) goto done;

  double peak_db = LOUDNESS_FLOOR_DB;
  for (size_t i = 0; i < frame_count; i++) peak_db = fmax(peak_db, out->loudness_db[i]);
  const double gate_db = fmax(peak_db - SILENCE_BELOW_PEAK_DB, SILENCE_ABSOLUTE_DB);
  for (size_t i = 0; i < frame_count; i++) {
    double prob = 1.0 - aperiodicity[i];
    out->voiced_prob[i] = prob < 0.0 ? 0.0 : prob > 1.0 ? 1.0 : prob;
    voiced[i] = aperiodicity[i] < o.yin_threshold && out->loudness_db[i] > gate_db &&
                out->f0_hz[i] >= o.f0_min_hz * 0.97 && out->f0_hz[i] <= o.f0_max_hz * 1.03;
  }
  remove_short_runs(voiced, frame_count, 0, MAX_CLOSED_GAP_FRAMES + 1, 1);
  remove_short_runs(voiced, frame_count, 1, MIN_ISLAND_FRAMES, 0);
  const size_t longest = longest_run(voiced, frame_count);
  if ((double)longest * o.hop_s < MIN_VOICED_RUN_S) {
    status = intomo_error_set(err, INTOMO_ERR_NO_VOICE,
                              "no voiced sound found in %s (no voiced stretch of 100 ms or more)",
                              name);
    goto done;
  }
  median_smooth_voiced(out->f0_hz, voiced, frame_count, F0_MEDIAN_FRAMES / 2, scratch, scratch2);

  size_t first = 0, last = frame_count - 1;
  while (!voiced[first]) first++;
  while (!voiced[last]) last--;
  first = extend_edge(out, aperiodicity, voiced, gate_db, first, -1, frame_count);
  last = extend_edge(out, aperiodicity, voiced, gate_db, last, +1, frame_count);
  out->active_first = first;
  out->active_last = last;

  size_t voiced_count = 0;
  for (size_t i = first; i <= last; i++)
    if (voiced[i]) scratch2[voiced_count++] = out->f0_hz[i];
  if (o.feature == INTOMO_FEATURE_PITCH) {
    out->floor_hz = percentile(scratch2, voiced_count, o.floor_percentile, scratch);
    for (size_t i = first; i <= last; i++)
      if (voiced[i]) out->feature[i] = fmax(0.0, 12.0 * log2(out->f0_hz[i] / out->floor_hz));
  } else {
    double noise_db = percentile(out->loudness_db, frame_count, 10.0, scratch);
    for (size_t i = first; i <= last; i++)
      if (voiced[i]) out->feature[i] = fmax(0.0, out->loudness_db[i] - noise_db);
  }
  bridge_gaps(out->feature, voiced, first, last);
  double lowest = INFINITY, highest = -INFINITY;
  for (size_t i = 0; i < frame_count; i++) {
    if (!voiced[i]) out->f0_hz[i] = 0.0;
    if (i < first || i > last) {
      out->feature[i] = 0.0;
      out->weight[i] = 0.0;
    } else {
      out->weight[i] = voiced[i] ? 1.0 : BRIDGED_WEIGHT;
      lowest = fmin(lowest, out->feature[i]);
      highest = fmax(highest, out->feature[i]);
    }
  }
  if (!(highest - lowest >= MIN_FEATURE_RANGE)) {
    status = intomo_error_set(err, INTOMO_ERR_NO_VOICE,
                              "%s: the %s does not rise or fall (range %.3g %s), so there is no "
                              "intonation to follow",
                              name, o.feature == INTOMO_FEATURE_PITCH ? "pitch" : "loudness",
                              highest - lowest,
                              o.feature == INTOMO_FEATURE_PITCH ? "semitones" : "dB");
    goto done;
  }
done:
  free(aperiodicity);
  free(scratch);
  free(scratch2);
  free(voiced);
  if (status != INTOMO_OK) intomo_contour_destroy(out);
  return status;
}
