/* intomo — the F0 tracker: YIN candidates and a Viterbi voicing path. */
#include "analysis/pitch.h"

#include <kiss_fftr.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "core/parallel.h"
#include "core/stats.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Candidates: dips of the normalised difference below this are kept. */
static const double CANDIDATE_CEILING = 0.6;
/* The decimated search proposes dips up to this ceiling (the full-rate d'
 * of a dip can lie below the decimated one's; and where no dip is below
 * CANDIDATE_CEILING the least aperiodic proposal stands in, as the global
 * minimum did in the full-rate search). */
static const double PROPOSAL_CEILING = 0.9;
/* Path costs, on the scale of the normalised difference (0 = periodic), per
 * 10 ms of hop: a candidate costs its aperiodicity plus OCTAVE_COST per octave
 * below the frame's highest candidate (so that of equally good dips at a period and its
 * multiples, the shortest wins, as YIN's first-dip rule does; measured from
 * the frame's highest candidate, so that the voicing decision compares
 * aperiodicity alone with the threshold); moving between
 * voiced frames costs OCTAVE_JUMP_COST per octave of change; switching between
 * voiced and unvoiced costs VOICING_SWITCH_COST. */
static const double OCTAVE_COST = 0.03;
/* A quiet frame is doubted as Praat's silence threshold doubts it: from
 * QUIET_KNEE_DB below the loudest frame a voiced candidate costs more, by
 * up to QUIET_COST (no frame is voiced then) at QUIET_KNEE_DB +
 * QUIET_WIDTH_DB. A murmur after the phrase or a hum of the recording is no
 * part of the intonation. */
static const double QUIET_KNEE_DB = 28.0;
static const double QUIET_WIDTH_DB = 10.0;
static const double QUIET_COST = 1.0;
/* The search looks this far above the ceiling (2 semitones) */
static const double CEILING_MARGIN = 1.122462048309373;
static const double OCTAVE_JUMP_COST = 0.35;
static const double VOICING_SWITCH_COST = 0.10;
static const double LEVEL_FLOOR_DB = -120.0;

/* --- the coarse rate ------------------------------------------------------
 *
 * The F0 search runs on the input low-passed and decimated by an integer
 * factor to at least ANALYSIS_RATE_MIN_HZ (11.025 kHz from 44.1 kHz): the
 * difference function of a voice is shaped by its harmonics below a few kHz,
 * and the work per frame shrinks by the square of the factor (the search was
 * three quarters of `intomo fit`'s instructions at 44.1 kHz). The factor also
 * keeps at least ANALYSIS_HARMONICS harmonics of the highest F0 searched below
 * the decimated Nyquist frequency. The decimated search only proposes lags:
 * every candidate is then read on the full-rate difference function (see
 * "the candidates at the full rate"), so the aperiodicities and the lag
 * resolution stay the input's. */
static const double ANALYSIS_RATE_MIN_HZ = 11000.0;
static const double ANALYSIS_HARMONICS = 5.0;
/* The anti-alias filter, in fractions of the decimated rate: flat to
 * PASS_EDGE, at least STOP_DB down from STOP_EDGE (what lies between folds
 * onto 0.45 .. 0.5 of the decimated rate, above the pass band). */
static const double FILTER_PASS_EDGE = 0.40;
static const double FILTER_STOP_EDGE = 0.55;
static const double FILTER_STOP_DB = 70.0;

/* Partial sums in the inner loops (see decimate); lags of the difference
 * function, and outputs of the decimation filter, computed side by side. */
enum { LANES = 8, TAU_BLOCK = 8, OUTPUT_BLOCK = 8 };

/* The loops over LANES partial sums are the analysis's time. Built for
 * x86-64's baseline they run in 128-bit registers; where the CPU has AVX2
 * the same code is also built for it and chosen when the program loads (GCC
 * and Clang function multiversioning through an ifunc, so Linux and glibc
 * only). The lanes add the same terms in the same order either way, and
 * AVX2 alone brings no fused multiply-add: the results are the same. */
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && \
    (!defined(__clang__) || __clang_major__ >= 14) && !defined(INTOMO_NO_MULTIVERSION)
#define INTOMO_VECTOR_LOOPS __attribute__((target_clones("avx2", "default")))
#else
#define INTOMO_VECTOR_LOOPS
#endif

/* From this many outputs on (about 2 s at 11 kHz), decimate's pieces of
 * DECIMATE_PIECE outputs are shared with a second thread. */
enum { DECIMATE_SPLIT_MIN = 20000, DECIMATE_PIECE = 4096 };

static size_t decimation_factor(double rate_hz, double f0_max_hz) {
  const double least_hz = fmax(ANALYSIS_RATE_MIN_HZ, 2.0 * ANALYSIS_HARMONICS * f0_max_hz);
  const double factor = floor(rate_hz / least_hz);
  return factor >= 2.0 ? (size_t)factor : 1;
}

/* The modified Bessel function I0 (its power series; x <= 20 here). */
static double bessel_i0(double x) {
  double sum = 1.0, term = 1.0;
  for (int k = 1; k < 50 && term > 1e-12 * sum; k++) {
    const double half = 0.5 * x / (double)k;
    term *= half * half;
    sum += term;
  }
  return sum;
}

/* The decimation (decimate): its out_count outputs made in pieces of
 * DECIMATE_PIECE, each taken by whichever thread is free. */
typedef struct decimation {
  const float *samples, *h;
  size_t count, factor, half, taps;
  float *out;
  size_t out_count;
  atomic_size_t next; /* the next piece to take */
} decimation;

/* The decimation's outputs begin .. end - 1. */
INTOMO_VECTOR_LOOPS
static void decimate_range(const decimation *d, size_t begin, size_t end) {
  const float *samples = d->samples, *h = d->h;
  const size_t count = d->count, factor = d->factor, half = d->half, taps = d->taps;
  float *out = d->out;
  /* OUTPUT_BLOCK outputs side by side where all are inside the signal: each
   * output's LANES partial sums are its own chains of adds (the same terms
   * in the same order as alone), which no longer wait on each other. */
  for (size_t m = begin; m < end;) {
    const long long first = (long long)(m * factor) - (long long)half;
    const long long last = first + (long long)((OUTPUT_BLOCK - 1) * factor);
    if (m + OUTPUT_BLOCK <= end && first >= 0 && (size_t)last + taps <= count) {
      const float *x0 = samples + first, *x1 = x0 + factor, *x2 = x1 + factor, *x3 = x2 + factor;
      const float *x4 = x3 + factor, *x5 = x4 + factor, *x6 = x5 + factor, *x7 = x6 + factor;
      float l0[LANES] = {0.0f}, l1[LANES] = {0.0f}, l2[LANES] = {0.0f}, l3[LANES] = {0.0f};
      float l4[LANES] = {0.0f}, l5[LANES] = {0.0f}, l6[LANES] = {0.0f}, l7[LANES] = {0.0f};
      for (size_t k = 0; k < taps; k += LANES)
        for (size_t l = 0; l < LANES; l++) {
          const float tap = h[k + l];
          l0[l] += tap * x0[k + l];
          l1[l] += tap * x1[k + l];
          l2[l] += tap * x2[k + l];
          l3[l] += tap * x3[k + l];
          l4[l] += tap * x4[k + l];
          l5[l] += tap * x5[k + l];
          l6[l] += tap * x6[k + l];
          l7[l] += tap * x7[k + l];
        }
      const float *const lanes[OUTPUT_BLOCK] = {l0, l1, l2, l3, l4, l5, l6, l7};
      for (size_t b = 0; b < OUTPUT_BLOCK; b++) {
        float sum_out = 0.0f;
        for (size_t l = 0; l < LANES; l++) sum_out += lanes[b][l];
        out[m + b] = sum_out;
      }
      m += OUTPUT_BLOCK;
    } else if (first >= 0 && (size_t)first + taps <= count) {
      /* LANES independent partial sums: no serial chain of adds, and the
       * compiler vectorises the lanes (float adds are not reassociated) */
      const float *x = samples + first;
      float lane[LANES] = {0.0f};
      for (size_t k = 0; k < taps; k += LANES)
        for (size_t l = 0; l < LANES; l++) lane[l] += h[k + l] * x[k + l];
      float sum_out = 0.0f;
      for (size_t l = 0; l < LANES; l++) sum_out += lane[l];
      out[m++] = sum_out;
    } else { /* near the ends: zeros outside the signal */
      float s = 0.0f;
      for (size_t k = 0; k < taps; k++) {
        const long long i = first + (long long)k;
        if (i >= 0 && (size_t)i < count) s += h[k] * samples[i];
      }
      out[m++] = s;
    }
  }
}

/* Makes pieces of the decimation as long as any is left. */
static void decimate_pieces(void *arg) {
  decimation *d = arg;
  for (size_t k; (k = atomic_fetch_add(&d->next, 1)) < (d->out_count + DECIMATE_PIECE - 1) /
                                                          DECIMATE_PIECE;) {
    const size_t begin = k * DECIMATE_PIECE;
    decimate_range(d, begin, begin + DECIMATE_PIECE < d->out_count ? begin + DECIMATE_PIECE
                                                                   : d->out_count);
  }
}

/* samples low-passed (a Kaiser-windowed sinc with the edges above, unit gain
 * at DC, zero phase) and kept at every factor-th sample: output m is the
 * filtered input at sample m * factor, made on this thread alone when
 * one_thread. NULL when out of memory. */
static float *decimate(const float *samples, size_t count, size_t factor, int one_thread,
                       size_t *out_count) {
  const double transition = (FILTER_STOP_EDGE - FILTER_PASS_EDGE) / (double)factor;
  const double cutoff = 0.5 * (FILTER_PASS_EDGE + FILTER_STOP_EDGE) / (double)factor;
  const double beta = 0.1102 * (FILTER_STOP_DB - 8.7);
  const double order = (FILTER_STOP_DB - 7.95) / (2.285 * 2.0 * M_PI * transition);
  const size_t half = (size_t)ceil(0.5 * order);
  /* 2 half + 1 taps, zero-padded to whole lanes */
  const size_t taps = (2 * half + 1 + LANES - 1) / LANES * LANES;
  float *h = calloc(taps, sizeof(float));
  *out_count = (count + factor - 1) / factor;
  float *out = malloc(*out_count * sizeof(float));
  if (!h || !out) {
    free(h);
    free(out);
    return NULL;
  }
  double sum = 0.0;
  for (size_t k = 0; k <= 2 * half; k++) {
    const double u = (double)k - (double)half;
    const double x = 2.0 * cutoff * u;
    const double sinc = u == 0.0 ? 1.0 : sin(M_PI * x) / (M_PI * x);
    const double r = u / (double)half;
    const double tap = sinc * bessel_i0(beta * sqrt(fmax(0.0, 1.0 - r * r)));
    h[k] = (float)tap;
    sum += tap;
  }
  for (size_t k = 0; k <= 2 * half; k++) h[k] = (float)(h[k] / sum);
  /* Each output is the same whoever computes it: a long signal's pieces
   * are taken by this thread and a second one. */
  decimation d = {.samples = samples, .h = h, .count = count, .factor = factor,
                  .half = half, .taps = taps, .out = out, .out_count = *out_count};
  atomic_init(&d.next, 0);
  if (one_thread || *out_count < DECIMATE_SPLIT_MIN) {
    decimate_range(&d, 0, *out_count);
  } else {
    intomo_parallel_job beside = {0};
    intomo_parallel_start(&beside, decimate_pieces, &d);
    decimate_pieces(&d);
    intomo_parallel_join(&beside);
  }
  free(h);
  return out;
}

typedef struct yin_state {
  size_t window;       /* integration length W, samples */
  size_t lag_min, lag_max;
  size_t frame_length; /* W + lag_max + 1 */
  size_t fft_size;
  int time_domain;     /* r(tau) by direct sums, not by FFT (yin_create) */
  kiss_fftr_cfg forward, inverse;
  float *a, *b, *corr;
  kiss_fft_cpx *spectrum_a, *spectrum_b;
  double *energy_prefix; /* prefix sums of b^2 */
  double *difference;    /* d(tau), lag_max + 2 */
  double *cmnd;          /* normalised difference d'(tau), lag_max + 2 */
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
  free(y->difference);
  free(y->cmnd);
  memset(y, 0, sizeof *y);
}

/* The smallest even length >= n with no prime factor above 5 (kissfft's
 * fast radices): the correlation needs n >= W + lag_max, and 384 for the
 * 371 samples of a 60 Hz frame at 11 kHz is cheaper than 512. */
static size_t fft_size_at_least(size_t n) {
  for (size_t size = n + (n % 2);; size += 2) {
    size_t rest = size;
    while (rest % 2 == 0) rest /= 2;
    while (rest % 3 == 0) rest /= 3;
    while (rest % 5 == 0) rest /= 5;
    if (rest == 1) return size;
  }
}

static int yin_create(yin_state *y, double sample_rate_hz, double f0_min_hz, double f0_max_hz) {
  memset(y, 0, sizeof *y);
  y->lag_min = (size_t)floor(sample_rate_hz / f0_max_hz);
  if (y->lag_min < 2) y->lag_min = 2;
  y->lag_max = (size_t)ceil(sample_rate_hz / f0_min_hz) + 1;
  y->window = y->lag_max;
  y->frame_length = y->window + y->lag_max + 1;
  y->fft_size = fft_size_at_least(y->frame_length);
  /* The direct sums take W (lag_max + 1) products, vectorised; kissfft's
   * three transforms took about 25 N log2 N instructions against about 0.9
   * per product (callgrind, N = 384 at 11 kHz: 83,000 against 31,000 per
   * frame), so the FFT wins only for long lags at a high rate. */
  y->time_domain = (double)y->window * (double)(y->lag_max + 1) <
                   28.0 * (double)y->fft_size * log2((double)y->fft_size);
  y->forward = kiss_fftr_alloc((int)y->fft_size, 0, NULL, NULL);
  y->inverse = kiss_fftr_alloc((int)y->fft_size, 1, NULL, NULL);
  y->a = calloc(y->fft_size, sizeof(float));
  y->b = calloc(y->fft_size, sizeof(float));
  y->corr = calloc(y->fft_size, sizeof(float));
  y->spectrum_a = calloc(y->fft_size / 2 + 1, sizeof(kiss_fft_cpx));
  y->spectrum_b = calloc(y->fft_size / 2 + 1, sizeof(kiss_fft_cpx));
  y->energy_prefix = calloc(y->frame_length + 1, sizeof(double));
  y->difference = calloc(y->lag_max + 2, sizeof(double));
  y->cmnd = calloc(y->lag_max + 2, sizeof(double));
  if (!y->forward || !y->inverse || !y->a || !y->b || !y->corr || !y->spectrum_a ||
      !y->spectrum_b || !y->energy_prefix || !y->difference || !y->cmnd) {
    yin_destroy(y);
    return 0;
  }
  return 1;
}

/* The normalised difference d'(tau), tau = 0 .. lag_max, of the frame that
 * starts at sample `start` (zeros outside the signal). The difference
 * function d(tau) = sum_{j<W} (x_j - x_{j+tau})^2 = E_0 + E_tau - 2 r(tau),
 * with the cross-correlation r through one forward FFT each of the first W
 * samples and of the frame, and one inverse FFT. */
INTOMO_VECTOR_LOOPS
static void yin_difference(yin_state *y, const float *samples, size_t count, long long start) {
  const size_t W = y->window;
  if (start >= 0 && (size_t)start + y->frame_length <= count) {
    memcpy(y->b, samples + start, sizeof(float) * y->frame_length);
    memset(y->b + y->frame_length, 0, sizeof(float) * (y->fft_size - y->frame_length));
  } else {
    memset(y->b, 0, sizeof(float) * y->fft_size);
    for (size_t j = 0; j < y->frame_length; j++) {
      long long i = start + (long long)j;
      if (i >= 0 && (size_t)i < count) y->b[j] = samples[i];
    }
  }
  double scale = 1.0;
  if (y->time_domain) {
    /* r(tau) = sum_{j<W} b_j b_{j+tau} directly, LANES partial sums per
     * lag; TAU_BLOCK lags side by side, so that their sums are independent
     * chains of adds (one lag's chain alone waits on each add) and each
     * b_j is loaded once for them. Every lag adds the same terms in the
     * same order as it would alone. */
    size_t tau = 0;
    for (; tau + TAU_BLOCK <= y->lag_max + 1; tau += TAU_BLOCK) {
      const float *p = y->b, *q = y->b + tau;
      float l0[LANES] = {0.0f}, l1[LANES] = {0.0f}, l2[LANES] = {0.0f}, l3[LANES] = {0.0f};
      float l4[LANES] = {0.0f}, l5[LANES] = {0.0f}, l6[LANES] = {0.0f}, l7[LANES] = {0.0f};
      size_t j = 0;
      for (; j + LANES <= W; j += LANES)
        for (size_t l = 0; l < LANES; l++) {
          const float x = p[j + l];
          l0[l] += x * q[j + l];
          l1[l] += x * q[j + l + 1];
          l2[l] += x * q[j + l + 2];
          l3[l] += x * q[j + l + 3];
          l4[l] += x * q[j + l + 4];
          l5[l] += x * q[j + l + 5];
          l6[l] += x * q[j + l + 6];
          l7[l] += x * q[j + l + 7];
        }
      const float *const lanes[TAU_BLOCK] = {l0, l1, l2, l3, l4, l5, l6, l7};
      for (size_t k = 0; k < TAU_BLOCK; k++) {
        float r = 0.0f;
        for (size_t i = j; i < W; i++) r += p[i] * q[i + k];
        for (size_t l = 0; l < LANES; l++) r += lanes[k][l];
        y->corr[tau + k] = r;
      }
    }
    for (; tau <= y->lag_max; tau++) {
      const float *p = y->b, *q = y->b + tau;
      float lane[LANES] = {0.0f};
      size_t j = 0;
      for (; j + LANES <= W; j += LANES)
        for (size_t l = 0; l < LANES; l++) lane[l] += p[j + l] * q[j + l];
      float r = 0.0f;
      for (; j < W; j++) r += p[j] * q[j];
      for (size_t l = 0; l < LANES; l++) r += lane[l];
      y->corr[tau] = r;
    }
  } else {
    memset(y->a, 0, sizeof(float) * y->fft_size);
    memcpy(y->a, y->b, sizeof(float) * W);
    kiss_fftr(y->forward, y->a, y->spectrum_a);
    kiss_fftr(y->forward, y->b, y->spectrum_b);
    for (size_t k = 0; k <= y->fft_size / 2; k++) {
      kiss_fft_cpx pa = y->spectrum_a[k], pb = y->spectrum_b[k];
      /* conj(A) * B: r(tau) = sum_j a_j b_{j+tau} */
      kiss_fft_cpx product = {pa.r * pb.r + pa.i * pb.i, pa.r * pb.i - pa.i * pb.r};
      y->spectrum_a[k] = product;
    }
    kiss_fftri(y->inverse, y->spectrum_a, y->corr);
    scale = 1.0 / (double)y->fft_size;
  }
  y->energy_prefix[0] = 0.0;
  for (size_t j = 0; j < y->frame_length; j++)
    y->energy_prefix[j + 1] = y->energy_prefix[j] + (double)y->b[j] * y->b[j];
  const double energy0 = y->energy_prefix[W];
  double running = 0.0;
  y->cmnd[0] = 1.0;
  y->difference[0] = 0.0;
  for (size_t tau = 1; tau <= y->lag_max; tau++) {
    double energy_tau = y->energy_prefix[tau + W] - y->energy_prefix[tau];
    double d = energy0 + energy_tau - 2.0 * y->corr[tau] * scale;
    if (d < 0.0) d = 0.0;
    y->difference[tau] = d;
    running += d;
    y->cmnd[tau] = running > 0.0 ? d * (double)tau / running : 1.0;
  }
}

/* The refinement of a dip at lag tau from the raw difference d at tau - 1,
 * tau, tau + 1: where the parabola through them has its bottom, in lags
 * from tau, within -0.5 .. 0.5 (0 when the parabola has no bottom). */
static double parabola_shift(double before, double here, double after) {
  double shift = 0.0;
  const double denominator = before - 2.0 * here + after;
  if (denominator > 0.0) shift = 0.5 * (before - after) / denominator;
  if (shift > 0.5) shift = 0.5;
  if (shift < -0.5) shift = -0.5;
  return shift;
}

/* The dips of d' in [lag_min, lag_max): local minima below the ceiling, the
 * `capacity` of them that the path would find cheapest (aperiodicity plus
 * OCTAVE_COST per octave down, as candidate_cost: of equally deep dips at a
 * period and its multiples the period stays; the global minimum if none
 * qualifies). Each lag is refined by parabolic interpolation of the raw
 * difference d around the dip (YIN's step 5: d' is tilted by its
 * normalisation, which biases the refined lag). Its aperiodicity is d' at
 * the dip as a grid `fine_steps` times finer than the search's would read it
 * (below; fine_steps = 1: d' at the dip). Returns the count; *deepest_lag
 * gets the lag of the global minimum of d'. */
static size_t yin_candidates(const yin_state *y, double sample_rate_hz, size_t fine_steps,
                             intomo_pitch_candidate *out, size_t capacity, size_t *deepest_lag) {
  const double ceiling = fine_steps > 1 ? PROPOSAL_CEILING : CANDIDATE_CEILING;
  size_t count = 0;
  size_t deepest = y->lag_min;
  double cost[INTOMO_PITCH_MAX_CANDIDATES];
  for (size_t tau = y->lag_min; tau < y->lag_max; tau++) {
    const double c = y->cmnd[tau];
    if (c < y->cmnd[deepest]) deepest = tau;
    int dip = c < y->cmnd[tau - 1] && c <= y->cmnd[tau + 1];
    if (!dip) continue;
    const double *d = y->difference;
    const double shift = parabola_shift(d[tau - 1], d[tau], d[tau + 1]);
    /* On the coarse grid of the decimated search the bottom of a dip lies up
     * to half a sample from tau, where the upper harmonics are far out of
     * phase: at 565 Hz and 11 kHz d' read at tau was 10 times what the full
     * rate's grid read, and the true F0 lost its place among the candidates.
     * So d' is read off the parabola through d'(tau - 1 .. tau + 1) at the
     * point of the full rate's grid nearest to the parabola's bottom, where
     * the full-rate search read it. */
    double aperiodicity = c;
    const double *n = y->cmnd;
    const double curvature = n[tau - 1] - 2.0 * c + n[tau + 1];
    if (fine_steps > 1 && curvature > 0.0) {
      const double slope = 0.5 * (n[tau + 1] - n[tau - 1]);
      const double bottom = fmin(0.5, fmax(-0.5, -slope / curvature));
      const double nearest = round(bottom * (double)fine_steps) / (double)fine_steps;
      aperiodicity = fmax(0.0, c + slope * nearest + 0.5 * curvature * nearest * nearest);
    }
    if (aperiodicity >= ceiling) continue;
    intomo_pitch_candidate candidate = {sample_rate_hz / ((double)tau + shift), aperiodicity};
    const double candidate_cost_here = aperiodicity + OCTAVE_COST * log2((double)tau + shift);
    if (count < capacity) {
      cost[count] = candidate_cost_here;
      out[count++] = candidate;
    } else {
      size_t worst = 0;
      for (size_t k = 1; k < count; k++)
        if (cost[k] > cost[worst]) worst = k;
      if (candidate_cost_here < cost[worst]) {
        out[worst] = candidate;
        cost[worst] = candidate_cost_here;
      }
    }
  }
  *deepest_lag = deepest;
  if (count == 0) {
    out[0].f0_hz = sample_rate_hz / (double)deepest;
    out[0].aperiodicity = y->cmnd[deepest];
    count = 1;
  }
  return count;
}

void intomo_pitch_destroy(intomo_pitch_track *t) {
  if (!t) return;
  free(t->f0_hz);
  free(t->aperiodicity);
  free(t->level_db);
  free(t->voiced);
  free(t->repaired);
  free(t->unrepaired_hz);
  free(t->candidates);
  free(t->candidate_count);
  memset(t, 0, sizeof *t);
}

/* A candidate's local cost: its aperiodicity, plus OCTAVE_COST per octave
 * below the frame's highest candidate. */
static double candidate_cost(const intomo_pitch_candidate *c, double highest_hz) {
  return c->aperiodicity + OCTAVE_COST * log2(highest_hz / c->f0_hz);
}

static double highest_f0(const intomo_pitch_candidate *c, size_t count) {
  double highest = 0.0;
  for (size_t a = 0; a < count; a++) highest = fmax(highest, c[a].f0_hz);
  return highest;
}

/* One Viterbi path over every frame's candidates and the unvoiced state
 * (state index candidate_count[i] in frame i). Frames below the level gate
 * may only be unvoiced. */
static intomo_status viterbi(intomo_pitch_track *t, const intomo_pitch_settings *s,
                             intomo_error *err) {
  enum { STATES = INTOMO_PITCH_MAX_CANDIDATES + 1 };
  const size_t n = t->frame_count;
  double *cost = malloc(n * STATES * sizeof(double));
  unsigned char *from = malloc(n * STATES);
  if (!cost || !from) {
    free(cost);
    free(from);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for the pitch path");
  }
  const double per_hop = s->hop_s / 0.01;
  const double jump = OCTAVE_JUMP_COST / per_hop, flip = VOICING_SWITCH_COST / per_hop;
  for (size_t i = 0; i < n; i++) {
    const size_t k_here = t->candidate_count[i];
    const intomo_pitch_candidate *here = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
    const int silent = !(t->level_db[i] > t->gate_db);
    const double highest = highest_f0(here, k_here);
    const double below = t->peak_db - t->level_db[i];
    const double quiet =
        QUIET_COST * fmax(0.0, fmin(1.0, (below - QUIET_KNEE_DB) / QUIET_WIDTH_DB));
    for (size_t a = 0; a <= k_here; a++) {
      const int voiced = a < k_here;
      double local = voiced ? (silent ? INFINITY : candidate_cost(&here[a], highest) + quiet)
                            : s->voicing_threshold;
      if (i == 0) {
        cost[a] = local;
        from[a] = 0;
        continue;
      }
      const size_t k_before = t->candidate_count[i - 1];
      const intomo_pitch_candidate *before = t->candidates + (i - 1) * INTOMO_PITCH_MAX_CANDIDATES;
      double best = INFINITY;
      size_t best_b = k_before;
      for (size_t b = 0; b <= k_before; b++) {
        const double previous = cost[(i - 1) * STATES + b];
        if (!isfinite(previous)) continue;
        const int was_voiced = b < k_before;
        double move = 0.0;
        if (voiced && was_voiced) move = jump * fabs(log2(here[a].f0_hz / before[b].f0_hz));
        else if (voiced != was_voiced) move = flip;
        if (previous + move < best) {
          best = previous + move;
          best_b = b;
        }
      }
      cost[i * STATES + a] = best + local;
      from[i * STATES + a] = (unsigned char)best_b;
    }
  }
  size_t state = t->candidate_count[n - 1];
  for (size_t a = 0; a <= t->candidate_count[n - 1]; a++)
    if (cost[(n - 1) * STATES + a] < cost[(n - 1) * STATES + state]) state = a;
  for (size_t i = n; i-- > 0;) {
    const size_t k_here = t->candidate_count[i];
    const intomo_pitch_candidate *here = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
    if (state < k_here) {
      t->voiced[i] = 1;
      t->f0_hz[i] = here[state].f0_hz;
      t->aperiodicity[i] = here[state].aperiodicity;
    } else {
      t->voiced[i] = 0;
      t->f0_hz[i] = 0.0;
      double lowest = 1.0;
      for (size_t a = 0; a < k_here; a++) lowest = fmin(lowest, here[a].aperiodicity);
      t->aperiodicity[i] = lowest;
    }
    state = from[i * STATES + state];
  }
  free(cost);
  free(from);
  return INTOMO_OK;
}


/* --- the jump check ------------------------------------------------------ */

/* A change of F0 between neighbouring voiced frames of at least JUMP_ST
 * semitones (per 10 ms of hop; a fast sung glide moves about 1 st per 10 ms)
 * breaks the path into stretches. A stretch of at most STRETCH_MAX_S is
 * checked against a reference: the median F0 (in semitones) of the other
 * voiced frames within REFERENCE_HALF_S of it. When the stretch's median lies
 * at least OFF_ST from the reference, it is a harmonic or subharmonic taken
 * for F0 (420 Hz, the 5th harmonic, in an 84 Hz voice): it is folded by the
 * ratio of HARMONIC_RATIOS that its jump comes closest to (within
 * FOLD_TOLERANCE_ST) when the folded stretch then lands within LANDING_ST of
 * the reference, and unvoiced otherwise. A stretch with no jump on either
 * side (an island between unvoiced frames) has only its pitch distance to
 * go by: it is folded by an octave or more only (a leap of a fifth between
 * two syllables is intonation) and never unvoiced. */
static const double JUMP_ST = 5.0;
static const double STRETCH_MAX_S = 0.25;
static const double REFERENCE_HALF_S = 0.30;
static const double OFF_ST = 5.0;
static const double FOLD_TOLERANCE_ST = 1.0;
static const double ISLAND_TOLERANCE_ST = 2.0;
static const double LANDING_ST = 3.0;
static const double CANDIDATE_SNAP_ST = 1.0;
enum { MIN_REFERENCE_FRAMES = 5 };
static const double HARMONIC_RATIOS[] = {2.0, 3.0, 4.0, 5.0};
/* An island is folded only when its folded candidates are at most this much
 * more aperiodic on average, and not when a glide leads into it: a candidate
 * below GLIDE_APERIODICITY, at least GLIDE_MARGIN_ST inside the pitches
 * between the island and the voice around it, in the GLIDE_FRAMES unvoiced
 * frames on either side that are not quiet (QUIET_KNEE_DB). */
static const double FOLD_TOLERANCE = 0.10;
static const double GLIDE_APERIODICITY = 0.5;
static const double GLIDE_MARGIN_ST = 1.5;
enum { GLIDE_FRAMES = 3 };

typedef struct pitch_stretch {
  size_t first, last;      /* frames, inclusive */
  int jump_before, jump_after;
} pitch_stretch;

static int by_length(const void *a, const void *b) {
  const pitch_stretch *p = a, *q = b;
  size_t lp = p->last - p->first, lq = q->last - q->first;
  if (lp != lq) return lp < lq ? -1 : 1;
  return (p->first > q->first) - (p->first < q->first);
}

/* The ratio (of HARMONIC_RATIOS or their inverses, at least an octave when
 * octave_or_more) whose size in semitones is closest to offset_st; 0 when none
 * is within tolerance_st. */
static double nearest_ratio(double offset_st, double tolerance_st, int octave_or_more) {
  double best = 0.0, best_distance = tolerance_st;
  for (size_t k = 0; k < sizeof HARMONIC_RATIOS / sizeof HARMONIC_RATIOS[0]; k++) {
    if (octave_or_more && HARMONIC_RATIOS[k] < 2.0) continue;
    for (int sign = -1; sign <= 1; sign += 2) {
      double size_st = sign * 12.0 * log2(HARMONIC_RATIOS[k]);
      double distance = fabs(offset_st - size_st);
      if (distance <= best_distance) {
        best_distance = distance;
        best = sign > 0 ? HARMONIC_RATIOS[k] : 1.0 / HARMONIC_RATIOS[k];
      }
    }
  }
  return best;
}

/* The voiced stretches of the path: neighbouring voiced frames joined while
 * F0 changes by less than jump_st, a stretch's jump_before / jump_after set
 * where a jump (not an unvoiced frame) ends it. st[] gets every frame's F0
 * in semitones (0 where unvoiced). Returns the count. */
static size_t find_stretches(const intomo_pitch_track *t, double jump_st, double *st,
                             pitch_stretch *stretches) {
  size_t count = 0;
  for (size_t i = 0; i < t->frame_count; i++) {
    st[i] = t->voiced[i] && t->f0_hz[i] > 0.0 ? 12.0 * log2(t->f0_hz[i]) : 0.0;
    if (!t->voiced[i]) continue;
    int joined = i > 0 && t->voiced[i - 1] && fabs(st[i] - st[i - 1]) < jump_st;
    if (joined) {
      stretches[count - 1].last = i;
      continue;
    }
    int jumped = i > 0 && t->voiced[i - 1];
    if (jumped) stretches[count - 1].jump_after = 1;
    stretches[count++] = (pitch_stretch){i, i, jumped, 0};
  }
  return count;
}

/* The reference of stretch p: the median F0 (semitones) of the other voiced
 * frames within `half` frames of it, into *reference. 0 when there are
 * fewer than MIN_REFERENCE_FRAMES of them, or than half the stretch's. */
static int stretch_reference(const intomo_pitch_track *t, const double *st, const pitch_stretch *p,
                             size_t half, double *scratch, double *reference) {
  const size_t n = t->frame_count, length = p->last - p->first + 1;
  size_t lo = p->first > half ? p->first - half : 0;
  size_t hi = p->last + half < n - 1 ? p->last + half : n - 1;
  size_t m = 0;
  for (size_t i = lo; i <= hi; i++)
    if ((i < p->first || i > p->last) && t->voiced[i]) scratch[m++] = st[i];
  if (m < MIN_REFERENCE_FRAMES || m < length / 2) return 0;
  *reference = intomo_sort_median(scratch, m);
  return 1;
}

/* The fold of a stretch that jumps in or out: the ratio that the mean of
 * its jumps comes closest to, when folding by it lands within LANDING_ST of
 * the reference (offset_st from it now); else 0. */
static double jump_ratio(const intomo_pitch_track *t, const double *st, const pitch_stretch *p,
                         double offset_st) {
  double jump = 0.0;
  int sides = 0;
  if (p->jump_before && t->voiced[p->first - 1]) {
    jump += st[p->first] - st[p->first - 1];
    sides++;
  }
  if (p->jump_after && p->last + 1 < t->frame_count && t->voiced[p->last + 1]) {
    jump += st[p->last] - st[p->last + 1];
    sides++;
  }
  double ratio = sides ? nearest_ratio(jump / sides, FOLD_TOLERANCE_ST, 0) : 0.0;
  if (ratio > 0.0 && !(fabs(offset_st - 12.0 * log2(ratio)) <= LANDING_ST)) ratio = 0.0;
  return ratio;
}

/* Whether candidate pitch x_st lies between lo_st and hi_st (by more than
 * GLIDE_MARGIN_ST) and is no harmonic of the lower pitch or subharmonic of
 * the higher one. */
static int pitch_between(double x_st, double lo_st, double hi_st) {
  if (!(x_st > lo_st + GLIDE_MARGIN_ST && x_st < hi_st - GLIDE_MARGIN_ST)) return 0;
  int related = 0;
  for (int h = 2; h <= 5; h++) {
    const double up = 12.0 * log2((double)h);
    related |= fabs(x_st - (lo_st + up)) < CANDIDATE_SNAP_ST ||
               fabs(x_st - (hi_st - up)) < CANDIDATE_SNAP_ST;
  }
  return !related;
}

/* No jump says that an island is an error. A glide into it says that it is
 * not: candidates at pitches between the voice around (reference_st) and
 * the island (offset_st above it) in the unvoiced frames next to it (a yelp
 * up an octave passes through the pitches between; a harmonic that takes
 * over does not). */
static int glide_into(const intomo_pitch_track *t, const pitch_stretch *p, double reference_st,
                      double offset_st) {
  const double lo_st = reference_st + fmin(0.0, offset_st);
  const double hi_st = reference_st + fmax(0.0, offset_st);
  for (int side = -1; side <= 1; side += 2) {
    size_t i = side < 0 ? p->first : p->last;
    for (size_t k = 0; k < GLIDE_FRAMES; k++) {
      if ((side < 0 && i == 0) || (side > 0 && i + 1 >= t->frame_count)) break;
      i = side < 0 ? i - 1 : i + 1;
      if (t->voiced[i] || t->level_db[i] < t->peak_db - QUIET_KNEE_DB) break;
      const intomo_pitch_candidate *c = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
      for (size_t a = 0; a < t->candidate_count[i]; a++)
        if (c[a].aperiodicity < GLIDE_APERIODICITY &&
            pitch_between(12.0 * log2(c[a].f0_hz), lo_st, hi_st))
          return 1;
    }
  }
  return 0;
}

/* Whether the periodicity allows an island's fold by ratio: the folded
 * frames' candidates about as periodic as the island's (a harmonic that
 * takes over is as periodic as the voice's F0, which explains it too). */
static int fold_keeps_periodicity(const intomo_pitch_track *t, const pitch_stretch *p,
                                  double ratio) {
  double now = 0.0, folded = 0.0;
  size_t found = 0;
  for (size_t i = p->first; i <= p->last; i++) {
    const intomo_pitch_candidate *c = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
    double best = INFINITY;
    for (size_t a = 0; a < t->candidate_count[i]; a++)
      if (fabs(12.0 * log2(c[a].f0_hz * ratio / t->f0_hz[i])) < CANDIDATE_SNAP_ST)
        best = fmin(best, c[a].aperiodicity);
    if (isfinite(best)) {
      found++;
      folded += best;
      now += t->aperiodicity[i];
    }
  }
  const size_t length = p->last - p->first + 1;
  return !(2 * found < length || folded - now > FOLD_TOLERANCE * (double)found);
}

/* Stretch p folded by ratio (each frame to its candidate nearest F0 / ratio
 * within CANDIDATE_SNAP_ST, else to F0 / ratio itself), or unvoiced when
 * ratio is 0; st[] follows. */
static void repair_stretch(intomo_pitch_track *t, double *st, const pitch_stretch *p,
                           double ratio) {
  for (size_t i = p->first; i <= p->last; i++) {
    t->repaired[i] = ratio == 0.0 ? INTOMO_PITCH_DROPPED : INTOMO_PITCH_FOLDED;
    if (ratio == 0.0) {
      t->voiced[i] = 0;
      t->f0_hz[i] = 0.0;
      st[i] = 0.0;
      continue;
    }
    double target = t->f0_hz[i] / ratio;
    const intomo_pitch_candidate *c = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
    double closest = CANDIDATE_SNAP_ST;
    for (size_t a = 0; a < t->candidate_count[i]; a++) {
      double distance = fabs(12.0 * log2(c[a].f0_hz / target));
      if (distance < closest) {
        closest = distance;
        t->f0_hz[i] = c[a].f0_hz;
        t->aperiodicity[i] = c[a].aperiodicity;
      }
    }
    if (closest == CANDIDATE_SNAP_ST) t->f0_hz[i] = target;
    st[i] = 12.0 * log2(t->f0_hz[i]);
  }
}

/* Whether stretch p is an error to repair, and how: *ratio the fold, 0 to
 * unvoice it (above). */
static int stretch_needs_repair(const intomo_pitch_track *t, const double *st,
                                const pitch_stretch *p, size_t half, double *scratch,
                                double *ratio) {
  double reference;
  if (!stretch_reference(t, st, p, half, scratch, &reference)) return 0;
  size_t m = 0;
  for (size_t i = p->first; i <= p->last; i++) scratch[m++] = st[i];
  const double offset = intomo_sort_median(scratch, m) - reference;
  if (!(fabs(offset) >= OFF_ST)) return 0;
  if (p->jump_before || p->jump_after) {
    *ratio = jump_ratio(t, st, p, offset);
    return 1;
  }
  *ratio = nearest_ratio(offset, ISLAND_TOLERANCE_ST, 1);
  return *ratio != 0.0 && !glide_into(t, p, reference, offset) &&
         fold_keeps_periodicity(t, p, *ratio);
}

/* Folds or unvoices short stretches that jump away from the voice around
 * them (above), shortest first. Works in place on t->f0_hz, t->voiced,
 * t->aperiodicity. */
static intomo_status fix_jumps(intomo_pitch_track *t, const intomo_pitch_settings *s,
                               intomo_error *err) {
  const size_t n = t->frame_count;
  if (n < 2) return INTOMO_OK;
  double *st = malloc(n * sizeof(double));
  double *scratch = malloc(n * sizeof(double));
  pitch_stretch *stretches = malloc(n * sizeof(pitch_stretch));
  if (!st || !scratch || !stretches) {
    free(st);
    free(scratch);
    free(stretches);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for the pitch check");
  }
  const double jump_st = JUMP_ST * fmax(1.0, s->hop_s / 0.01);
  const size_t longest = (size_t)floor(STRETCH_MAX_S / s->hop_s + 1e-9);
  const size_t half = (size_t)llround(REFERENCE_HALF_S / s->hop_s);
  const size_t count = find_stretches(t, jump_st, st, stretches);
  qsort(stretches, count, sizeof *stretches, by_length);
  for (size_t r = 0; r < count; r++) {
    const pitch_stretch *p = &stretches[r];
    if (p->last - p->first + 1 > longest) break; /* sorted by length */
    double ratio = 0.0;
    if (stretch_needs_repair(t, st, p, half, scratch, &ratio)) repair_stretch(t, st, p, ratio);
  }
  free(st);
  free(scratch);
  free(stretches);
  return INTOMO_OK;
}

/* The sum of squares of samples[start .. start + n), zeros outside the signal. */
static double energy(const float *samples, size_t count, long long start, size_t n) {
  long long lo = start < 0 ? 0 : start, hi = start + (long long)n;
  if (hi > (long long)count) hi = (long long)count;
  if (hi <= lo) return 0.0;
  const float *x = samples + lo;
  const size_t m = (size_t)(hi - lo);
  double lane[LANES] = {0.0};
  size_t j = 0;
  for (; j + LANES <= m; j += LANES)
    for (size_t l = 0; l < LANES; l++) lane[l] += (double)x[j + l] * x[j + l];
  double sum = 0.0;
  for (; j < m; j++) sum += (double)x[j] * x[j];
  for (size_t l = 0; l < LANES; l++) sum += lane[l];
  return sum;
}

/* --- the candidates at the full rate ---------------------------------------
 *
 * The decimated search proposes the lags; each candidate is then read where
 * the full-rate search read it: at the dip of the full-rate d' nearest to the
 * proposed lag, its aperiodicity d' there and its lag refined on the raw d.
 * So the aperiodicities that the path and the voicing decision weigh are the
 * full band's (a low-passed breathy voice looks more periodic than it is:
 * reading them at 11 kHz voiced more frames that Praat calls unvoiced). One
 * d(tau) costs W products, and d' needs sum_{j<=tau} d(j) =
 * tau E_0 + sum_j E_j - 2 sum_j r(j), which prefix sums of the frame and of
 * its squares give in W + tau operations: a handful of lags per candidate,
 * not the whole function. */
typedef struct full_frame {
  size_t window, lag_min, lag_max, span; /* span = window + lag_max + 2 */
  float *x;                              /* the frame, zeros outside the signal */
  double *sum, *square;                  /* prefix sums of x and x^2, span + 1 */
  double *square_sum;                    /* prefix sums of square, span + 2 */
  size_t filled;                         /* entries 0 .. filled - 1 of the three made */
  double own_correlation;                /* sum_{i<W} x_i sum[i + 1] */
} full_frame;

static void full_frame_destroy(full_frame *f) {
  free(f->x);
  free(f->sum);
  free(f->square);
  free(f->square_sum);
  memset(f, 0, sizeof *f);
}

static int full_frame_create(full_frame *f, size_t window, size_t lag_min, size_t lag_max) {
  memset(f, 0, sizeof *f);
  f->window = window;
  f->lag_min = lag_min;
  f->lag_max = lag_max;
  f->span = window + lag_max + 2;
  f->x = calloc(f->span + LANES, sizeof(float));
  f->sum = calloc(f->span + 1, sizeof(double));
  f->square = calloc(f->span + 1, sizeof(double));
  f->square_sum = calloc(f->span + 2, sizeof(double));
  if (!f->x || !f->sum || !f->square || !f->square_sum) {
    full_frame_destroy(f);
    return 0;
  }
  return 1;
}

/* The prefix sums sum, square and square_sum made up to index n - 1 (at
 * most the span's), from where they stand: the frame's are made only as
 * far as its candidates' lags need them. The same additions in the same
 * order as all at once. */
static void full_frame_extend(full_frame *f, size_t n) {
  if (n > f->span + 1) n = f->span + 1;
  if (n <= f->filled) return;
  /* running sums in registers: three chains side by side */
  const size_t from = f->filled - 1;
  double sum = f->sum[from], square = f->square[from], square_sum = f->square_sum[from];
  for (size_t j = from; j + 1 < n; j++) {
    square_sum += square;
    f->square_sum[j + 1] = square_sum;
    sum += f->x[j];
    square += (double)f->x[j] * f->x[j];
    f->sum[j + 1] = sum;
    f->square[j + 1] = square;
  }
  if (n == f->span + 1) f->square_sum[f->span + 1] = square_sum + square;
  f->filled = n;
}

INTOMO_VECTOR_LOOPS
static void full_frame_load(full_frame *f, const float *samples, size_t count, long long start) {
  if (start >= 0 && (size_t)start + f->span <= count) {
    memcpy(f->x, samples + start, f->span * sizeof(float));
  } else {
    for (size_t j = 0; j < f->span; j++) {
      const long long i = start + (long long)j;
      f->x[j] = i >= 0 && (size_t)i < count ? samples[i] : 0.0f;
    }
  }
  f->sum[0] = f->square[0] = f->square_sum[0] = 0.0;
  f->filled = 1;
  full_frame_extend(f, f->window + 1);
  double lane[LANES] = {0.0};
  size_t i = 0;
  for (; i + LANES <= f->window; i += LANES)
    for (size_t l = 0; l < LANES; l++) lane[l] += (double)f->x[i + l] * f->sum[i + l + 1];
  double own = 0.0;
  for (; i < f->window; i++) own += (double)f->x[i] * f->sum[i + 1];
  for (size_t l = 0; l < LANES; l++) own += lane[l];
  f->own_correlation = own;
}

/* d(tau) = sum_{j<W} (x_j - x_{j+tau})^2, tau + W < span. In float, LANES
 * partial sums of W / LANES terms each: the search's FFT correlation was
 * float too, and its rounding was larger. */
INTOMO_VECTOR_LOOPS
static double full_difference(const full_frame *f, size_t tau) {
  const float *a = f->x, *b = f->x + tau;
  float lane[LANES] = {0.0f};
  size_t j = 0;
  for (; j + LANES <= f->window; j += LANES)
    for (size_t l = 0; l < LANES; l++) {
      const float e = a[j + l] - b[j + l];
      lane[l] += e * e;
    }
  double sum = 0.0;
  for (; j < f->window; j++) {
    const double e = (double)a[j] - b[j];
    sum += e * e;
  }
  for (size_t l = 0; l < LANES; l++) sum += lane[l];
  return sum;
}

/* d(tau - 1), d(tau), d(tau + 1) in one pass over the frame. */
INTOMO_VECTOR_LOOPS
static void full_differences3(const full_frame *f, size_t tau, double out[3]) {
  const float *a = f->x, *b = f->x + tau - 1;
  float l0[LANES] = {0.0f}, l1[LANES] = {0.0f}, l2[LANES] = {0.0f};
  size_t j = 0;
  for (; j + LANES <= f->window; j += LANES)
    for (size_t l = 0; l < LANES; l++) {
      const float x = a[j + l];
      const float e0 = x - b[j + l], e1 = x - b[j + l + 1], e2 = x - b[j + l + 2];
      l0[l] += e0 * e0;
      l1[l] += e1 * e1;
      l2[l] += e2 * e2;
    }
  double s0 = 0.0, s1 = 0.0, s2 = 0.0;
  for (; j < f->window; j++) {
    const double x = a[j], e0 = x - b[j], e1 = x - b[j + 1], e2 = x - b[j + 2];
    s0 += e0 * e0;
    s1 += e1 * e1;
    s2 += e2 * e2;
  }
  for (size_t l = 0; l < LANES; l++) {
    s0 += l0[l];
    s1 += l1[l];
    s2 += l2[l];
  }
  out[0] = s0;
  out[1] = s1;
  out[2] = s2;
}

/* sum_{j=1..tau} d(j) = tau E_0 + sum_j (Q[j+W] - Q[j]) - 2 sum_j r(j) (the
 * energies through the prefix sums of Q), with
 * sum_{j=1..tau} r(j) = sum_{i<W} x_i (S[i+tau+1] - S[i+1]) (S, Q the prefix
 * sums of x and x^2; sum_i x_i S[i+1] is the frame's own, full_frame_load). */
INTOMO_VECTOR_LOOPS
static double full_cumulative(full_frame *f, size_t tau) {
  const size_t W = f->window;
  full_frame_extend(f, tau + W + 2);
  const double *Q = f->square, *S = f->sum;
  const double *QQ = f->square_sum;
  double energies = (QQ[tau + W + 1] - QQ[W + 1]) - (QQ[tau + 1] - QQ[1]);
  double correlation_lane[LANES] = {0.0};
  size_t i = 0;
  for (; i + LANES <= W; i += LANES)
    for (size_t l = 0; l < LANES; l++) correlation_lane[l] += (double)f->x[i + l] * S[i + l + tau + 1];
  double correlations = -f->own_correlation;
  for (; i < W; i++) correlations += (double)f->x[i] * S[i + tau + 1];
  for (size_t l = 0; l < LANES; l++) correlations += correlation_lane[l];
  return fmax(0.0, (double)tau * Q[W] + energies - 2.0 * correlations);
}

/* The candidate at the dip of the full-rate d' nearest to lag_estimate:
 * from its rounding, downhill at most `steps` lags, within lag_min + 1 ..
 * lag_max - 1 (the full-rate search's range); d' at the dip, and the lag
 * refined by parabolic interpolation of d, as yin_candidates does. */
static intomo_pitch_candidate full_candidate(full_frame *f, double rate_hz,
                                             double lag_estimate, size_t steps, int *at_edge) {
  const long long lo = (long long)f->lag_min + 1, hi = (long long)f->lag_max - 1;
  long long lag = llround(lag_estimate);
  if (lag < lo) lag = lo;
  if (lag > hi) lag = hi;
  /* d and the cumulative sum at lag - 1, lag, lag + 1 */
  double three[3];
  full_differences3(f, (size_t)lag, three);
  double d_before = three[0], d_here = three[1], d_after = three[2];
  double c_before = full_cumulative(f, (size_t)lag - 1);
  double c_here = c_before + d_here, c_after = c_here + d_after;
#define NORMALISED(d, c, t) ((c) > 0.0 ? (d) * (double)(t) / (c) : 1.0)
  for (size_t step = 0; step < steps; step++) {
    const double n_before = NORMALISED(d_before, c_before, lag - 1);
    const double n_here = NORMALISED(d_here, c_here, lag);
    const double n_after = NORMALISED(d_after, c_after, lag + 1);
    if (n_before < n_here && n_before <= n_after && lag - 1 > lo) {
      lag--;
      d_after = d_here;
      c_after = c_here;
      d_here = d_before;
      c_here = c_before;
      c_before = c_here - d_here;
      d_before = full_difference(f, (size_t)lag - 1);
    } else if (n_after < n_here && lag + 1 < hi) {
      lag++;
      d_before = d_here;
      c_before = c_here;
      d_here = d_after;
      c_here = c_after;
      d_after = full_difference(f, (size_t)lag + 1);
      c_after = c_here + d_after;
    } else {
      break;
    }
  }
  /* still downhill at a bound of the searched lags: the dip's bottom lies
   * outside them, so this is no dip of the range (a 820 Hz harmonic would
   * otherwise be read at the ceiling) */
  {
    const double n_before = NORMALISED(d_before, c_before, lag - 1);
    const double n_here = NORMALISED(d_here, c_here, lag);
    const double n_after = NORMALISED(d_after, c_after, lag + 1);
    *at_edge = (lag - 1 <= lo && n_before < n_here) || (lag + 1 >= hi && n_after < n_here);
  }
  const double shift = parabola_shift(d_before, d_here, d_after);
  intomo_pitch_candidate candidate = {rate_hz / ((double)lag + shift),
                                      NORMALISED(d_here, c_here, lag)};
#undef NORMALISED
  return candidate;
}

/* Where no candidate is below the ceiling, the full-rate search's stand-in
 * was the global minimum of d', which in a noisy frame is any of many
 * shallow dips: the least d' over every lag within `half` of lag_centre,
 * read as full_candidate reads a dip. */
static intomo_pitch_candidate full_scan(full_frame *f, double rate_hz, double lag_centre,
                                        size_t half) {
  enum { MOST = 2 * 32 + 3 };
  const long long lo = (long long)f->lag_min + 1, hi = (long long)f->lag_max - 1;
  if (half > 32) half = 32;
  long long first = llround(lag_centre) - (long long)half, last = first + 2 * (long long)half;
  if (first < lo) first = lo;
  if (last > hi) last = hi;
  if (last < first) last = first;
  double d[MOST] = {0.0}, normalised[MOST] = {0.0};
  double cumulative = full_cumulative(f, (size_t)first - 1);
  const size_t n = (size_t)(last - first) + 3; /* first - 1 .. last + 1 */
  for (size_t k = 0; k < n; k++) {
    const size_t tau = (size_t)first - 1 + k;
    d[k] = full_difference(f, tau);
    if (k > 0) cumulative += d[k];
    normalised[k] = cumulative > 0.0 ? d[k] * (double)tau / cumulative : 1.0;
  }
  size_t best = 1;
  for (size_t k = 2; k + 1 < n; k++)
    if (normalised[k] < normalised[best]) best = k;
  const double shift = parabola_shift(d[best - 1], d[best], d[best + 1]);
  intomo_pitch_candidate candidate = {rate_hz / ((double)(first - 1) + (double)best + shift),
                                      normalised[best]};
  return candidate;
}

/* --- the tracker ---------------------------------------------------------- */

/* The track's arrays, zeroed; 0 when out of memory (then the track holds
 * what was allocated, for intomo_pitch_destroy). */
static int track_create(intomo_pitch_track *t, size_t frame_count) {
  memset(t, 0, sizeof *t);
  t->frame_count = frame_count;
  t->f0_hz = calloc(frame_count, sizeof(double));
  t->aperiodicity = calloc(frame_count, sizeof(double));
  t->level_db = calloc(frame_count, sizeof(double));
  t->voiced = calloc(frame_count, 1);
  t->repaired = calloc(frame_count, 1);
  t->unrepaired_hz = calloc(frame_count, sizeof(double));
  t->candidates = calloc(frame_count * INTOMO_PITCH_MAX_CANDIDATES, sizeof(intomo_pitch_candidate));
  t->candidate_count = calloc(frame_count, 1);
  return t->f0_hz && t->aperiodicity && t->level_db && t->voiced && t->repaired &&
         t->unrepaired_hz && t->candidates && t->candidate_count;
}

/* What the frames are searched with: the input (at rate_hz), the signal the
 * lags are searched on (decimated by factor, or the input itself when
 * factor is 1) with its YIN state, and the full-rate frame the candidates
 * are then read on. */
typedef struct pitch_search {
  const float *samples;
  size_t count;
  double rate_hz;
  size_t factor;
  double search_rate_hz;
  float *decimated;      /* owned; NULL when factor is 1 */
  const float *search;   /* decimated, or samples */
  size_t search_count;
  yin_state yin;
  int have_yin, have_full;
  full_frame full;       /* only when factor > 1 */
  size_t level_half;     /* the level is read over 2 level_half + 1 samples */
} pitch_search;

static void search_destroy(pitch_search *p) {
  if (p->have_yin) yin_destroy(&p->yin);
  if (p->have_full) full_frame_destroy(&p->full);
  free(p->decimated);
  memset(p, 0, sizeof *p);
}

/* p's own YIN state and full-rate frame, for p's signal and rates (the
 * scratch of one frame's search); 0 when out of memory. */
static int search_scratch_create(pitch_search *p, const intomo_pitch_settings *s) {
  const double rate = p->rate_hz;
  /* The lags are searched a little beyond the ceiling, so that a dip just
   * above it is seen where it is (and then left out) rather than read at
   * the range's edge. */
  const double search_max_hz = fmin(s->f0_max_hz * CEILING_MARGIN, 0.25 * rate);
  p->have_yin = yin_create(&p->yin, p->search_rate_hz, s->f0_min_hz, search_max_hz);
  /* the full-rate search's window and lag range (yin_create at the full rate) */
  size_t full_lag_min = (size_t)floor(rate / search_max_hz);
  if (full_lag_min < 2) full_lag_min = 2;
  const size_t full_lag_max = (size_t)ceil(rate / s->f0_min_hz) + 1;
  p->have_full =
      p->factor > 1 ? full_frame_create(&p->full, full_lag_max, full_lag_min, full_lag_max) : 0;
  p->level_half = (size_t)ceil(fmax(s->hop_s, 0.5 * (double)full_lag_max / rate) * rate);
  return p->have_yin && (p->factor == 1 || p->have_full);
}

/* 0 when out of memory (then nothing is left to free). */
static int search_create(pitch_search *p, const float *samples, size_t count, double rate,
                         const intomo_pitch_settings *s) {
  memset(p, 0, sizeof *p);
  p->samples = samples;
  p->count = count;
  p->rate_hz = rate;
  p->factor = decimation_factor(rate, s->f0_max_hz);
  p->search_rate_hz = rate / (double)p->factor;
  p->search_count = count;
  p->decimated =
      p->factor > 1 ? decimate(samples, count, p->factor, s->one_thread, &p->search_count) : NULL;
  p->search = p->factor > 1 ? p->decimated : samples;
  if (!search_scratch_create(p, s) || (p->factor > 1 && !p->decimated)) {
    search_destroy(p);
    return 0;
  }
  return 1;
}

/* A search of p's signal with scratch of its own, for a second thread; 0
 * when out of memory (then nothing is left to free). */
static int search_copy(pitch_search *copy, const pitch_search *p,
                       const intomo_pitch_settings *s) {
  *copy = *p;
  copy->decimated = NULL; /* p's */
  memset(&copy->yin, 0, sizeof copy->yin);
  memset(&copy->full, 0, sizeof copy->full);
  if (!search_scratch_create(copy, s)) {
    search_destroy(copy);
    return 0;
  }
  return 1;
}

/* The decimated search's k candidates c[] read again at the full rate
 * (full_candidate); those below the ceiling and inside the lag range stay.
 * When none does: as the full-rate search, the global minimum of d', looked
 * for around the decimated search's dips and its minimum (deepest_lag).
 * Returns the new count. */
static size_t refine_at_full_rate(pitch_search *p, long long start, size_t deepest_lag,
                                  intomo_pitch_candidate *c, size_t k) {
  const size_t q = p->factor;
  const double rate = p->rate_hz;
  full_frame *full = &p->full;
  full_frame_load(&p->full, p->samples, p->count, start * (long long)q);
  intomo_pitch_candidate refined[INTOMO_PITCH_MAX_CANDIDATES];
  double proposed[INTOMO_PITCH_MAX_CANDIDATES];
  int edge[INTOMO_PITCH_MAX_CANDIDATES] = {0};
  for (size_t a = 0; a < k; a++) {
    proposed[a] = c[a].f0_hz;
    refined[a] = full_candidate(full, rate, rate / c[a].f0_hz, q, &edge[a]);
  }
  size_t kept = 0;
  for (size_t a = 0; a < k; a++)
    if (refined[a].aperiodicity < CANDIDATE_CEILING && !edge[a]) c[kept++] = refined[a];
  if (kept == 0) {
    intomo_pitch_candidate global = full_scan(full, rate, (double)(deepest_lag * q), q);
    for (size_t a = 0; a < k; a++) {
      intomo_pitch_candidate other = full_scan(full, rate, rate / proposed[a], q);
      if (other.aperiodicity < global.aperiodicity) global = other;
    }
    c[kept++] = global;
  }
  return kept;
}

/* The candidates of the frame whose search starts at sample `start` of the
 * searched signal, into c[]; returns their count. Only the range's
 * candidates stay: one outside it, or at its edge, is no reading of F0 in
 * the range. */
static size_t frame_candidates(pitch_search *p, const intomo_pitch_settings *s, long long start,
                               intomo_pitch_candidate *c) {
  yin_difference(&p->yin, p->search, p->search_count, start);
  size_t deepest = 0;
  size_t k = yin_candidates(&p->yin, p->search_rate_hz, p->factor, c, INTOMO_PITCH_MAX_CANDIDATES,
                            &deepest);
  if (p->factor > 1) k = refine_at_full_rate(p, start, deepest, c, k);
  size_t kept = 0;
  for (size_t a = 0; a < k; a++)
    if (c[a].f0_hz >= s->f0_min_hz && c[a].f0_hz <= s->f0_max_hz) c[kept++] = c[a];
  return kept;
}

/* The lag (searched signal's samples) the next frame is placed for: that of
 * the cheapest of the k candidates c[] when it is periodic enough to be
 * voiced, else longest_lag. */
static double next_lag_guess(double search_rate_hz, double longest_lag,
                             const intomo_pitch_settings *s, const intomo_pitch_candidate *c,
                             size_t k) {
  size_t best = 0;
  const double highest = highest_f0(c, k);
  for (size_t a = 1; a < k; a++)
    if (candidate_cost(&c[a], highest) < candidate_cost(&c[best], highest)) best = a;
  return k > 0 && c[best].aperiodicity < s->voicing_threshold ? search_rate_hz / c[best].f0_hz
                                                              : longest_lag;
}

/* Frame i's RMS level at the full rate, dB re full scale, at least
 * LEVEL_FLOOR_DB. */
static double frame_level_db(const pitch_search *p, const intomo_pitch_settings *s, size_t i) {
  const long long centre = llround((double)i * s->hop_s * p->rate_hz);
  const size_t n = 2 * p->level_half + 1;
  double rms =
      sqrt(energy(p->samples, p->count, centre - (long long)p->level_half, n) / (double)n);
  double db = rms > 0.0 ? 20.0 * log10(rms) : LEVEL_FLOOR_DB;
  return db < LEVEL_FLOOR_DB ? LEVEL_FLOOR_DB : db;
}

/* Where frame i's search starts, in samples of the searched signal, when
 * placed for lag_guess. The products x_j x_{j+tau} of lag tau span W + tau
 * samples from the frame start: the frame is placed so that this span is
 * centred on the frame time for the lag of the previous frame's best
 * candidate (the longest lag when that was aperiodic), so F0 is not read
 * early on a rise or late on a fall. */
static long long frame_start(const pitch_search *p, const intomo_pitch_settings *s, size_t i,
                             double lag_guess) {
  const long long centre_search = llround((double)i * s->hop_s * p->search_rate_hz);
  return centre_search - llround(0.5 * ((double)p->yin.window + lag_guess));
}

/* Frame i's candidates into t, its search starting at `start`; returns the
 * lag the next frame is placed for. */
static double search_frame(pitch_search *p, const intomo_pitch_settings *s,
                           intomo_pitch_track *t, size_t i, long long start) {
  intomo_pitch_candidate *c = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
  const size_t k = frame_candidates(p, s, start, c);
  t->candidate_count[i] = (unsigned char)k;
  return next_lag_guess(p->search_rate_hz, (double)p->yin.lag_max, s, c, k);
}

/* A frame's candidates depend on the frames before it only through where
 * it starts, which the previous frame's best lag sets (rounded to a
 * sample; the longest lag after an aperiodic frame). So the frames are cut
 * into pieces, each searched in turn from its first frame placed as if the
 * frame before it were aperiodic, the pieces taken by this thread and a
 * second one as each is free. Then, piece by piece in order, the frames
 * whose start differs from where the search in turn puts them are searched
 * again, until the two starts agree: from there on the piece's frames are
 * what the search in turn makes. Each piece begins after the quietest frame
 * around its place (a pause, most likely aperiodic, where nothing needs
 * searching again). */
enum { PIECE_FRAMES = 100, PIECES_MAX = 16 };

typedef struct frame_pieces {
  const intomo_pitch_settings *settings;
  intomo_pitch_track *track;
  size_t count;                  /* pieces */
  size_t first[PIECES_MAX + 1];  /* piece k: frames first[k] .. first[k + 1] - 1 */
  double last_guess[PIECES_MAX]; /* the lag the frame after piece k is placed for */
  long long *start;              /* each frame's start, frame_count */
  atomic_size_t next;            /* the next piece to take */
} frame_pieces;

/* The frames of piece k searched in turn with p's scratch. */
static void search_piece(frame_pieces *f, pitch_search *p, size_t k) {
  double lag_guess = (double)p->yin.lag_max;
  for (size_t i = f->first[k]; i < f->first[k + 1]; i++) {
    f->start[i] = frame_start(p, f->settings, i, lag_guess);
    lag_guess = search_frame(p, f->settings, f->track, i, f->start[i]);
  }
  f->last_guess[k] = lag_guess;
}

typedef struct piece_taker {
  frame_pieces *pieces;
  pitch_search *search;
} piece_taker;

/* Searches pieces as long as any is left. */
static void take_pieces(void *arg) {
  piece_taker *taker = arg;
  size_t k;
  while ((k = atomic_fetch_add(&taker->pieces->next, 1)) < taker->pieces->count)
    search_piece(taker->pieces, taker->search, k);
}

/* The pieces of t's frames: about PIECE_FRAMES each, at most PIECES_MAX,
 * piece k > 0 beginning after the quietest frame within half a piece of
 * k * frame_count / count. */
static void cut_pieces(frame_pieces *f, const intomo_pitch_track *t) {
  const size_t n = t->frame_count;
  const size_t pieces = n / PIECE_FRAMES;
  f->count = pieces < 1 ? 1 : pieces > PIECES_MAX ? PIECES_MAX : pieces;
  f->first[0] = 0;
  for (size_t k = 1; k < f->count; k++) {
    const size_t from = (2 * k - 1) * n / (2 * f->count), to = (2 * k + 1) * n / (2 * f->count);
    size_t quietest = from;
    for (size_t i = from; i < to; i++)
      if (t->level_db[i] < t->level_db[quietest]) quietest = i;
    f->first[k] = quietest + 1;
  }
  f->first[f->count] = n;
}

/* The frames of pieces 1 .. count - 1 that started elsewhere than the
 * search in turn starts them, searched again in order with p. */
static void join_pieces(frame_pieces *f, pitch_search *p, intomo_pitch_track *t) {
  double lag_guess = f->last_guess[0]; /* piece 0 began as the search in turn does */
  for (size_t k = 1; k < f->count; k++) {
    size_t i = f->first[k];
    for (; i < f->first[k + 1]; i++) {
      const long long at = frame_start(p, f->settings, i, lag_guess);
      if (at == f->start[i]) break;
      lag_guess = search_frame(p, f->settings, t, i, at);
      t->searched_again++;
    }
    if (i < f->first[k + 1]) lag_guess = f->last_guess[k]; /* the rest of the piece stands */
  }
}

/* Every frame's level and candidates into t; returns the loudest level. */
static double search_frames(pitch_search *p, const intomo_pitch_settings *s,
                            intomo_pitch_track *t) {
  double peak_db = LEVEL_FLOOR_DB;
  for (size_t i = 0; i < t->frame_count; i++) {
    t->level_db[i] = frame_level_db(p, s, i);
    peak_db = fmax(peak_db, t->level_db[i]);
  }
  frame_pieces f = {.settings = s, .track = t};
  f.start = s->one_thread ? NULL : malloc(t->frame_count * sizeof *f.start + 1);
  if (f.start) cut_pieces(&f, t);
  pitch_search second;
  if (!f.start || f.count < 2 || !search_copy(&second, p, s)) { /* the frames in turn */
    double lag_guess = (double)p->yin.lag_max;
    for (size_t i = 0; i < t->frame_count; i++)
      lag_guess = search_frame(p, s, t, i, frame_start(p, s, i, lag_guess));
    free(f.start);
    return peak_db;
  }
  atomic_init(&f.next, 0);
  piece_taker here = {&f, p}, beside = {&f, &second};
  intomo_parallel_job job = {0};
  intomo_parallel_start(&job, take_pieces, &beside);
  take_pieces(&here);
  intomo_parallel_join(&job);
  search_destroy(&second);
  join_pieces(&f, p, t);
  t->piece_count = f.count;
  free(f.start);
  return peak_db;
}

intomo_status intomo_pitch_run(const float *samples, size_t count, double rate,
                               const intomo_pitch_settings *s, size_t frame_count,
                               intomo_pitch_track *t, intomo_error *err) {
  pitch_search search;
  const int have_track = track_create(t, frame_count);
  const int have_search = search_create(&search, samples, count, rate, s);
  if (!have_track || !have_search) {
    if (have_search) search_destroy(&search);
    intomo_pitch_destroy(t);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for the pitch tracker");
  }
  const double peak_db = search_frames(&search, s, t);
  search_destroy(&search);
  t->gate_db = fmax(peak_db - s->silence_below_peak_db, s->silence_absolute_db);
  t->peak_db = peak_db;
  intomo_status status = viterbi(t, s, err);
  if (status == INTOMO_OK) memcpy(t->unrepaired_hz, t->f0_hz, frame_count * sizeof(double));
  if (status == INTOMO_OK) status = fix_jumps(t, s, err);
  if (status != INTOMO_OK) intomo_pitch_destroy(t);
  return status;
}
