/* intomo — stage 2: the intonation contour.
 *
 * F0 by the tracker of src/analysis/pitch.c (YIN candidates, one Viterbi path, the
 * jump check; docs/tracking.md). On its path: the excursion check (a jump
 * of many semitones that lasts a few frames and returns, or an octave blip
 * that ends a voiced run, is folded or dropped and listed as a repair), rough
 * voice (creak) next to voiced frames voiced while its candidates hold
 * together, single voiced frames dropped, short gaps closed, a 3-frame
 * median. The feature P is the pitch in semitones above a low percentile of
 * the unrepaired voiced F0 (or the level above the noise floor), bridged
 * linearly across short unvoiced gaps inside the active region; across a
 * pause (a gap longer than max_gap_s) the bridge dips smoothly so that the
 * hand slows down (contour.h).
 */
#include "intomo/analysis/contour.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/pitch.h"
#include "core/options.h"
#include "core/stats.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static const double DEFAULT_HOP_S = 0.010;
static const double DEFAULT_F0_MIN_HZ = 60.0;
static const double DEFAULT_F0_MAX_HZ = 800.0;
static const double DEFAULT_YIN_THRESHOLD = 0.40;
static const double DEFAULT_FLOOR_PERCENTILE = 2.0;
static const double DEFAULT_MAX_GAP_S = 0.30;
static const double SILENCE_BELOW_PEAK_DB = 45.0; /* frames this far below the loudest are silent */
static const double SILENCE_ABSOLUTE_DB = -70.0;
static const double MIN_VOICED_RUN_S = 0.100;   /* "no voiced sound" below this */
static const double LOUDNESS_FLOOR_DB = -120.0;
static const double BRIDGED_WEIGHT = 0.25;
static const double PAUSE_WEIGHT = 0.10;
static const double PAUSE_LEAST_FRACTION = 0.25;
static const double MIN_FEATURE_RANGE = 0.05;  /* semitones or dB */
static const double EDGE_APERIODICITY = 0.75;
static const double EDGE_SEMITONES = 2.0;
/* The excursion check (repair_excursions): a change of at least
 * EXCURSION_JUMP_ST between neighbouring voiced frames (per 10 ms of hop)
 * breaks a voiced run into pieces; a piece of at most EXCURSION_MAX_S that
 * lies EXCURSION_JUMP_ST or more from the pieces on both sides, which agree
 * within EXCURSION_RETURN_ST, or that ends the run at a harmonic interval
 * (an octave or more, within EXCURSION_RATIO_ST) from the rest of the run,
 * which lasts at least EXCURSION_NEIGHBOUR_FACTOR times as long, is an error:
 * it is folded onto the frames' candidates within EXCURSION_SNAP_ST of the
 * voice around it, or dropped. (A drop of a fifth into creak at the end of a
 * phrase is the voice.) */
static const double EXCURSION_JUMP_ST = 5.0;
static const double EXCURSION_MAX_S = 0.05;
static const double EXCURSION_RETURN_ST = 3.0;
static const double EXCURSION_SNAP_ST = 1.5;
static const double EXCURSION_NEIGHBOUR_FACTOR = 2.0;
static const double EXCURSION_RATIO_ST = 1.5;
/* per-frame marks while analysing */
enum {
  MARK_FOLDED = INTOMO_REPAIR_FOLDED,
  MARK_DROPPED = INTOMO_REPAIR_DROPPED,
  MARK_EDGE = 3 /* joined loosely at an end of the voice */
};
/* Voiced islands shorter than MIN_ISLAND_FRAMES are dropped: a single frame
 * (the syllables of a laugh or of staccato speech voice two) */
enum { MIN_ISLAND_FRAMES = 2, MAX_CLOSED_GAP_FRAMES = 2, F0_MEDIAN_FRAMES = 3, EDGE_FRAMES = 2 };
/* The floor is a percentile of the frames the voice is sure of when there
 * are at least FLOOR_LEAST_FRAMES of them, else of every voiced frame. */
enum { FLOOR_LEAST_FRAMES = 10 };

void intomo_contour_destroy(intomo_contour *contour) {
  if (!contour) return;
  free(contour->time_s);
  free(contour->f0_hz);
  free(contour->voiced_prob);
  free(contour->loudness_db);
  free(contour->feature);
  free(contour->weight);
  free(contour->repairs);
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

/* --- helpers ------------------------------------------------------------- */

/* Percentile (0..100) of values[0..n), n > 0; sorts a copy in scratch. */
static double percentile(const double *values, size_t n, double pct, double *scratch) {
  memcpy(scratch, values, n * sizeof(double));
  qsort(scratch, n, sizeof(double), intomo_compare_doubles);
  return intomo_sorted_percentile(scratch, n, pct);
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
    out[i] = intomo_sort_median(scratch_in, m);
  }
  memcpy(f0_hz, out, n * sizeof(double));
}

static double semitones(double f0_hz) { return 12.0 * log2(f0_hz); }

/* --- rough voice between voiced frames ------------------------------------ */

/* Creak and rough voice have irregular periods: the path leaves such frames
 * unvoiced where their best dip is weaker than the voicing threshold or the
 * period reading jumps from frame to frame. From each voiced frame next to
 * an unvoiced one, up to ROUGH_GAP_S of the unvoiced frames are voiced while
 * they are loud enough (less than ROUGH_QUIET_DB below the loudest frame)
 * and each has a candidate below ROUGH_APERIODICITY within ROUGH_STEP_ST of
 * the frame before it: the voice went on, roughly. */
static const double ROUGH_GAP_S = 0.10;
static const double ROUGH_APERIODICITY = 0.6;
static const double ROUGH_STEP_ST = 3.0;
static const double ROUGH_QUIET_DB = 28.0;

/* Follows a rough chain from voiced frame `from` in direction `step` (+1 or
 * -1) through at most `most` unvoiced frames; returns how many it voiced
 * (their F0 in f0_hz). */
static size_t follow_rough(double *f0_hz, unsigned char *voiced, const intomo_pitch_track *t,
                           size_t n, size_t from, int step, size_t most) {
  double previous = semitones(f0_hz[from]);
  size_t done = 0;
  for (size_t k = from; done < most;) {
    if ((step < 0 && k == 0) || (step > 0 && k + 1 >= n)) break;
    k = step < 0 ? k - 1 : k + 1;
    if (voiced[k]) break;
    if (!(t->level_db[k] > t->gate_db) || t->level_db[k] < t->peak_db - ROUGH_QUIET_DB) break;
    const intomo_pitch_candidate *c = t->candidates + k * INTOMO_PITCH_MAX_CANDIDATES;
    double best = ROUGH_STEP_ST, chosen = 0.0;
    for (size_t a = 0; a < t->candidate_count[k]; a++) {
      const double jump = fabs(semitones(c[a].f0_hz) - previous);
      if (c[a].aperiodicity < ROUGH_APERIODICITY && jump <= best) {
        best = jump;
        chosen = c[a].f0_hz;
      }
    }
    if (!(chosen > 0.0)) break;
    f0_hz[k] = chosen;
    voiced[k] = 1;
    previous = semitones(chosen);
    done++;
  }
  return done;
}

/* Every unvoiced stretch next to voiced frames: voiced from each side as far
 * as a rough chain goes, at most ROUGH_GAP_S in all from each side. */
static void voice_rough_gaps(double *f0_hz, unsigned char *voiced, const intomo_pitch_track *t,
                             size_t n, double hop_s) {
  const size_t most = (size_t)floor(ROUGH_GAP_S / hop_s + 1e-9);
  unsigned char *was = malloc(n);
  if (!was) return; /* an optional refinement: without memory, none */
  for (size_t i = 0; i < n; i++) was[i] = voiced[i] && f0_hz[i] > 0.0;
  for (size_t i = 0; i < n; i++) {
    if (!was[i]) continue;
    if (i + 1 < n && !was[i + 1]) follow_rough(f0_hz, voiced, t, n, i, +1, most);
    if (i > 0 && !was[i - 1]) follow_rough(f0_hz, voiced, t, n, i, -1, most);
  }
  free(was);
}

/* --- the excursion check ------------------------------------------------ */


/* Folds or drops the frames idx[first..last] (an excursion) onto the voice
 * between st_before and st_after (semitones; linear across the frames):
 * each frame to its candidate within EXCURSION_SNAP_ST of the voice when at
 * least half of them have one (the others are dropped), else all dropped. */
static void repair_piece(double *f0_hz, unsigned char *voiced, unsigned char *mark,
                         const intomo_pitch_track *t, const size_t *idx, size_t first, size_t last,
                         double st_before, double st_after) {
  const size_t length = last - first + 1;
  size_t found = 0;
  for (int pass = 0; pass < 2; pass++) {
    const int fold = 2 * found >= length;
    for (size_t q = first; q <= last; q++) {
      const size_t i = idx[q];
      const double u = (double)(q - first + 1) / (double)(length + 1);
      const double target = st_before + (st_after - st_before) * u;
      const intomo_pitch_candidate *c = t->candidates + i * INTOMO_PITCH_MAX_CANDIDATES;
      double closest = EXCURSION_SNAP_ST, chosen = 0.0;
      for (size_t a = 0; a < t->candidate_count[i]; a++) {
        const double distance = fabs(semitones(c[a].f0_hz) - target);
        if (distance < closest) {
          closest = distance;
          chosen = c[a].f0_hz;
        }
      }
      if (pass == 0) {
        found += chosen > 0.0;
      } else if (fold && chosen > 0.0) {
        f0_hz[i] = chosen;
        mark[i] = MARK_FOLDED;
      } else {
        voiced[i] = 0;
        mark[i] = MARK_DROPPED;
      }
    }
  }
}

/* Whether an interval (semitones) is within EXCURSION_RATIO_ST of an
 * octave or more up or down (2, 3, 4 or 5 times F0, or its inverse). */
static int harmonic_interval(double interval_st) {
  for (int h = 2; h <= 5; h++)
    if (fabs(fabs(interval_st) - 12.0 * log2((double)h)) <= EXCURSION_RATIO_ST) return 1;
  return 0;
}

/* The median of st[first..last] (a copy sorted in scratch). */
static double median_range(const double *st, size_t first, size_t last, double *scratch) {
  const size_t m = last - first + 1;
  memcpy(scratch, st + first, m * sizeof(double));
  return intomo_sort_median(scratch, m);
}

/* A jump of many semitones that lasts only a few frames and returns is a
 * tracking error, not intonation (a voice moves 12 st in no less than about
 * 100 ms); so is a short end of a voiced run that jumps away from the rest
 * of the run. Runs are the voiced frames joined across gaps of up to
 * max_gap frames (the gaps that are closed later); pieces are split where
 * neighbouring voiced frames differ by the jump. Repairs them (above);
 * marks the frames. idx: scratch for n frame indices + 1. */
static void repair_excursions(double *f0_hz, unsigned char *voiced, unsigned char *mark,
                              const intomo_pitch_track *t, size_t n, double hop_s, size_t max_gap,
                              double *st, double *scratch, size_t *idx) {
  const double jump_st = EXCURSION_JUMP_ST * fmax(1.0, hop_s / 0.01);
  const double longest_s = EXCURSION_MAX_S + 1e-9;
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    if (voiced[i] && f0_hz[i] > 0.0) idx[m++] = i;
  size_t k = 0;
  while (k < m) {
    size_t end = k;
    while (end + 1 < m && idx[end + 1] - idx[end] <= max_gap + 1) end++;
    /* pieces of the run idx[k..end], as positions in idx; piece p is
     * start[p] .. start[p + 1] - 1 */
    size_t *start = idx + m + 1; /* the rest of the scratch */
    size_t pieces = 0;
    for (size_t q = k; q <= end; q++) {
      st[q] = semitones(f0_hz[idx[q]]);
      if (q == k || fabs(st[q] - st[q - 1]) >= jump_st) start[pieces++] = q;
    }
    start[pieces] = end + 1;
    for (size_t p = 0; p < pieces && pieces > 1; p++) {
      const size_t first = start[p], last = start[p + 1] - 1;
      const double span_s = (double)(idx[last] - idx[first] + 1) * hop_s;
      if (span_s > longest_s) continue;
      const size_t length = last - first + 1;
      const double here = median_range(st, first, last, scratch);
      if (p > 0 && p + 1 < pieces) {
        const double before = st[first - 1], after = st[last + 1];
        const size_t before_length = first - start[p - 1];
        const size_t after_length = start[p + 2] - (last + 1);
        const int returns = fabs(before - after) <= EXCURSION_RETURN_ST;
        const int away = fabs(here - before) >= jump_st && fabs(here - after) >= jump_st &&
                         (here - before) * (here - after) > 0.0;
        if (returns && away && before_length >= length && after_length >= length)
          repair_piece(f0_hz, voiced, mark, t, idx, first, last, before, after);
      } else {
        /* an end of the run: against the rest of the run beside it */
        const size_t rest = p == 0 ? end + 1 - start[1] : first - k;
        const double next = p == 0 ? st[last + 1] : st[first - 1];
        if ((double)rest >= EXCURSION_NEIGHBOUR_FACTOR * (double)length &&
            fabs(here - next) >= jump_st && harmonic_interval(here - next))
          repair_piece(f0_hz, voiced, mark, t, idx, first, last, next, next);
      }
    }
    k = end + 1;
  }
}

/* The repaired stretches from the marks: runs of one kind. offset_st from
 * the repaired F0 (folded) or the frames around (dropped). */
static intomo_status collect_repairs(intomo_contour *c, const unsigned char *mark,
                                     const double *tracked_hz, size_t first_frame,
                                     size_t last_frame, double *scratch, intomo_error *err) {
  size_t count = 0;
  for (size_t i = first_frame; i <= last_frame; i++)
    if ((mark[i] == MARK_FOLDED || mark[i] == MARK_DROPPED) &&
        (i == first_frame || mark[i - 1] != mark[i]))
      count++;
  if (count == 0) return INTOMO_OK;
  c->repairs = calloc(count, sizeof *c->repairs);
  if (!c->repairs)
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "out of memory for the repairs");
  for (size_t i = first_frame; i <= last_frame; i++) {
    if (mark[i] != MARK_FOLDED && mark[i] != MARK_DROPPED) continue;
    size_t j = i;
    while (j + 1 <= last_frame && mark[j + 1] == mark[i]) j++;
    /* the voice around: the nearest unmarked voiced frames */
    double around = 0.0;
    int sides = 0;
    for (size_t k = i; k-- > first_frame;)
      if (c->f0_hz[k] > 0.0 && !mark[k]) {
        around += semitones(c->f0_hz[k]);
        sides++;
        break;
      }
    for (size_t k = j + 1; k <= last_frame; k++)
      if (c->f0_hz[k] > 0.0 && !mark[k]) {
        around += semitones(c->f0_hz[k]);
        sides++;
        break;
      }
    size_t m = 0;
    for (size_t k = i; k <= j; k++)
      if (tracked_hz[k] > 0.0) scratch[m++] = semitones(tracked_hz[k]);
    double offset = 0.0;
    if (m > 0 && sides > 0) offset = intomo_sort_median(scratch, m) - around / sides;
    c->repairs[c->repair_count++] =
        (intomo_contour_repair){c->time_s[i], c->time_s[j], offset, (intomo_repair_kind)mark[i]};
    i = j;
  }
  return INTOMO_OK;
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
  if (!(o->max_gap_s >= o->hop_s && o->max_gap_s <= 10.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: longest bridged gap %g s is outside one hop .. 10 s", name,
                            o->max_gap_s);
  if (o->feature != INTOMO_FEATURE_PITCH && o->feature != INTOMO_FEATURE_LOUDNESS)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "%s: unknown feature %d", name,
                            (int)o->feature);
  return INTOMO_OK;
}

void intomo_contour_options_resolve(const intomo_contour_options *given,
                                    intomo_contour_options *out) {
  intomo_contour_options o = given ? *given : (intomo_contour_options){0};
  const intomo_option_default defaults[] = {
      {&o.hop_s, DEFAULT_HOP_S}, {&o.f0_min_hz, DEFAULT_F0_MIN_HZ},
      {&o.f0_max_hz, DEFAULT_F0_MAX_HZ}, {&o.yin_threshold, DEFAULT_YIN_THRESHOLD},
      {&o.floor_percentile, DEFAULT_FLOOR_PERCENTILE}, {&o.max_gap_s, DEFAULT_MAX_GAP_S}};
  intomo_options_fill_defaults(defaults, sizeof defaults / sizeof defaults[0]);
  *out = o;
}

/* A frame's analysis window reaches about half a window either side of it,
 * so the frames at the voice's onset and offset see the voice only in part
 * and seldom win the path: the motion would start late and end early. Up to
 * EDGE_FRAMES frames beyond an end of the voice join it when they are above
 * the level gate and have a loosely periodic candidate (aperiodicity below
 * EDGE_APERIODICITY) within EDGE_SEMITONES of the voiced frame next to them.
 * Returns the new end frame. */
static size_t extend_edge(intomo_contour *c, const intomo_pitch_track *t, unsigned char *voiced,
                          size_t edge, int step) {
  for (int k = 0; k < EDGE_FRAMES; k++) {
    if ((step < 0 && edge == 0) || (step > 0 && edge + 1 >= t->frame_count)) break;
    size_t next = step < 0 ? edge - 1 : edge + 1;
    if (!(t->level_db[next] > t->gate_db)) break;
    const intomo_pitch_candidate *cand = t->candidates + next * INTOMO_PITCH_MAX_CANDIDATES;
    double closest = EDGE_SEMITONES;
    size_t chosen = t->candidate_count[next];
    for (size_t a = 0; a < t->candidate_count[next]; a++) {
      double distance = fabs(12.0 * log2(cand[a].f0_hz / c->f0_hz[edge]));
      if (cand[a].aperiodicity < EDGE_APERIODICITY && distance < closest) {
        closest = distance;
        chosen = a;
      }
    }
    if (chosen == t->candidate_count[next]) break;
    c->f0_hz[next] = cand[chosen].f0_hz;
    voiced[next] = 1;
    edge = next;
  }
  return edge;
}

/* The frames of a closed voicing gap have no F0 of their own: give them the
 * F0 interpolated (in log frequency) between the voiced frames around them. */
static void fill_closed_gaps(double *f0_hz, const unsigned char *voiced, size_t n) {
  size_t previous = n; /* the last voiced frame with an F0, n if none yet */
  for (size_t i = 0; i < n; i++) {
    if (!voiced[i] || !(f0_hz[i] > 0.0)) continue;
    if (previous < n && i > previous + 1) {
      const double a = log(f0_hz[previous]), b = log(f0_hz[i]);
      for (size_t k = previous + 1; k < i; k++)
        if (voiced[k]) f0_hz[k] = exp(a + (b - a) * (double)(k - previous) / (double)(i - previous));
    }
    previous = i;
  }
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

/* Pauses: an unvoiced gap inside first..last longer than max_gap frames. The
 * bridged values there are multiplied by a raised-cosine dip that starts and
 * ends at 1 with zero slope and reaches, at the pause's middle, the fraction
 * max(PAUSE_LEAST_FRACTION, max_gap / gap): 1 for a gap of max_gap (so that
 * a pause joins on to a bridged gap), 1/2 for twice as long, at least 1/4.
 * Pause frames get PAUSE_WEIGHT. */
static void shape_pauses(double *values, double *weight, const unsigned char *voiced, size_t first,
                         size_t last, size_t max_gap) {
  size_t previous = first;
  for (size_t i = first + 1; i <= last; i++) {
    if (!voiced[i]) continue;
    const size_t gap = i - previous - 1;
    if (gap > max_gap) {
      const double least = fmax(PAUSE_LEAST_FRACTION, (double)max_gap / (double)gap);
      const double span = (double)(i - previous);
      for (size_t k = previous + 1; k < i; k++) {
        const double u = (double)(k - previous) / span;
        values[k] *= 1.0 - (1.0 - least) * 0.5 * (1.0 - cos(2.0 * M_PI * u));
        weight[k] = PAUSE_WEIGHT;
      }
    }
    previous = i;
  }
}

/* The active region: the voiced stretch (voiced frames joined across gaps of
 * at most max_gap frames) that lasts longest, or, for the whole span, the
 * first to the last voiced frame. */
static void active_region(const unsigned char *voiced, size_t n, size_t max_gap, int longest_stretch,
                          size_t *first, size_t *last) {
  size_t i = 0;
  while (!voiced[i]) i++;
  size_t best_first = i, best_last = i, start = i, end = i;
  for (i = i + 1; i < n; i++) {
    if (!voiced[i]) continue;
    if (i - end - 1 > max_gap && longest_stretch) start = i; /* a new stretch */
    end = i;
    if (end - start > best_last - best_first) {
      best_first = start;
      best_last = end;
    }
  }
  *first = best_first;
  *last = best_last;
}

/* The analysis's working arrays, frame_count long unless said. */
typedef struct contour_work {
  double *scratch;      /* 2 frame_count */
  double *scratch2;
  double *tracked;      /* the path's F0 before any repair */
  size_t *piece_start;  /* 2 frame_count + 2 (repair_excursions) */
  unsigned char *mark;  /* MARK_* of each frame, 0 for none */
} contour_work;

/* The track's frames into the contour: times, F0, level, voicing
 * probability; its unrepaired F0 and repairs into the work. A voiced frame
 * outside the F0 range (3 % of slack) becomes unvoiced. */
static void take_track(intomo_contour *c, intomo_pitch_track *track,
                       const intomo_contour_options *o, contour_work *w) {
  for (size_t i = 0; i < c->frame_count; i++) {
    c->time_s[i] = (double)i * o->hop_s;
    c->f0_hz[i] = track->f0_hz[i];
    w->tracked[i] = track->unrepaired_hz[i];
    w->mark[i] = track->repaired[i];
    c->loudness_db[i] = track->level_db[i];
    double prob = 1.0 - track->aperiodicity[i];
    c->voiced_prob[i] = prob < 0.0 ? 0.0 : prob > 1.0 ? 1.0 : prob;
    if (track->voiced[i] &&
        !(track->f0_hz[i] >= o->f0_min_hz * 0.97 && track->f0_hz[i] <= o->f0_max_hz * 1.03))
      track->voiced[i] = 0;
  }
}

/* The voicing on the path made good: excursions repaired, rough voice
 * next to the voice voiced, short gaps closed (their F0 filled in) and
 * single voiced frames dropped. */
static void clean_voicing(intomo_contour *c, intomo_pitch_track *track, double hop_s,
                          contour_work *w) {
  unsigned char *voiced = track->voiced;
  const size_t n = c->frame_count;
  repair_excursions(c->f0_hz, voiced, w->mark, track, n, hop_s, MAX_CLOSED_GAP_FRAMES,
                    w->scratch2, w->scratch, w->piece_start);
  voice_rough_gaps(c->f0_hz, voiced, track, n, hop_s);
  remove_short_runs(voiced, n, 0, MAX_CLOSED_GAP_FRAMES + 1, 1);
  remove_short_runs(voiced, n, 1, MIN_ISLAND_FRAMES, 0);
  fill_closed_gaps(c->f0_hz, voiced, n);
}

/* The active region (active_region), widened at each end by the frames
 * extend_edge joins to the voice, which are marked MARK_EDGE. */
static void set_active_region(intomo_contour *c, intomo_pitch_track *track,
                              const intomo_contour_options *o, unsigned char *mark) {
  size_t first, last;
  active_region(track->voiced, c->frame_count, (size_t)llround(o->max_gap_s / o->hop_s),
                o->longest_stretch, &first, &last);
  const size_t core_first = first, core_last = last;
  first = extend_edge(c, track, track->voiced, first, -1);
  last = extend_edge(c, track, track->voiced, last, +1);
  for (size_t i = first; i < core_first; i++) mark[i] = MARK_EDGE;
  for (size_t i = core_last + 1; i <= last; i++) mark[i] = MARK_EDGE;
  c->active_first = first;
  c->active_last = last;
}

/* The feature on the voiced frames of the active region: the pitch in
 * semitones above the floor (a low percentile of the F0 of the frames the
 * voice is sure of: not repaired, not joined loosely at an edge; of every
 * voiced frame when those are too few), or the loudness above the noise
 * floor. */
static void voiced_feature(intomo_contour *c, const unsigned char *voiced,
                           const intomo_contour_options *o, contour_work *w) {
  const size_t first = c->active_first, last = c->active_last;
  if (o->feature == INTOMO_FEATURE_PITCH) {
    size_t count = 0;
    for (size_t i = first; i <= last; i++)
      if (voiced[i] && !w->mark[i]) w->scratch2[count++] = c->f0_hz[i];
    if (count < FLOOR_LEAST_FRAMES) {
      count = 0;
      for (size_t i = first; i <= last; i++)
        if (voiced[i]) w->scratch2[count++] = c->f0_hz[i];
    }
    c->floor_hz = percentile(w->scratch2, count, o->floor_percentile, w->scratch);
    for (size_t i = first; i <= last; i++)
      if (voiced[i]) c->feature[i] = fmax(0.0, 12.0 * log2(c->f0_hz[i] / c->floor_hz));
  } else {
    double noise_db = percentile(c->loudness_db, c->frame_count, 10.0, w->scratch);
    for (size_t i = first; i <= last; i++)
      if (voiced[i]) c->feature[i] = fmax(0.0, c->loudness_db[i] - noise_db);
  }
}

/* Every frame's final F0 (0 where unvoiced), feature and weight (0 outside
 * the active region; inside, 1 where voiced, BRIDGED_WEIGHT across a
 * bridged gap, a pause's own). Returns the range of the voiced frames'
 * feature (bridges lie between voiced values; a pause's dip is no
 * intonation). */
static double finish_frames(intomo_contour *c, const unsigned char *voiced) {
  double lowest = INFINITY, highest = -INFINITY;
  for (size_t i = 0; i < c->frame_count; i++) {
    if (!voiced[i]) c->f0_hz[i] = 0.0;
    if (i < c->active_first || i > c->active_last) {
      c->feature[i] = 0.0;
      c->weight[i] = 0.0;
      continue;
    }
    if (voiced[i]) c->weight[i] = 1.0;
    else if (c->weight[i] == 0.0) c->weight[i] = BRIDGED_WEIGHT;
    if (voiced[i]) {
      lowest = fmin(lowest, c->feature[i]);
      highest = fmax(highest, c->feature[i]);
    }
  }
  return highest - lowest;
}

/* The contour of a track, into out (allocated). The voicing is worked on
 * in place, in track->voiced. */
static intomo_status contour_of_track(const intomo_contour_options *o, const char *name,
                                      intomo_pitch_track *track, intomo_contour *out,
                                      contour_work *w, intomo_error *err) {
  const unsigned char *voiced = track->voiced;
  const size_t n = out->frame_count;
  take_track(out, track, o, w);
  clean_voicing(out, track, o->hop_s, w);
  /* 100 ms of voice in all (a laugh's syllables are each shorter) */
  size_t voiced_total = 0;
  for (size_t i = 0; i < n; i++) voiced_total += voiced[i] != 0;
  if ((double)voiced_total * o->hop_s < MIN_VOICED_RUN_S)
    return intomo_error_set(err, INTOMO_ERR_NO_VOICE,
                            "%s: no voiced sound found (less than 100 ms of voice)", name);
  median_smooth_voiced(out->f0_hz, voiced, n, F0_MEDIAN_FRAMES / 2, w->scratch, w->scratch2);
  set_active_region(out, track, o, w->mark);
  voiced_feature(out, voiced, o, w);
  bridge_gaps(out->feature, voiced, out->active_first, out->active_last);
  shape_pauses(out->feature, out->weight, voiced, out->active_first, out->active_last,
               (size_t)llround(o->max_gap_s / o->hop_s));
  const double range = finish_frames(out, voiced);
  if (!(range >= MIN_FEATURE_RANGE)) {
    const int pitch = o->feature == INTOMO_FEATURE_PITCH;
    return intomo_error_set(err, INTOMO_ERR_NO_VOICE,
                            "%s: the %s does not rise or fall (range %.3g %s), so there is no "
                            "intonation to follow",
                            name, pitch ? "pitch" : "loudness", range, pitch ? "semitones" : "dB");
  }
  return collect_repairs(out, w->mark, w->tracked, out->active_first, out->active_last,
                         w->scratch, err);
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
                            "%s: no voiced sound found: the audio lasts only %.0f ms", name,
                            duration_s * 1000.0);
  intomo_pitch_settings settings = {o.hop_s, o.f0_min_hz, o.f0_max_hz, o.yin_threshold,
                                    SILENCE_BELOW_PEAK_DB, SILENCE_ABSOLUTE_DB, 0};
  intomo_pitch_track track;
  status = intomo_pitch_run(audio->samples, audio->frame_count, audio->sample_rate_hz, &settings,
                            frame_count, &track, err);
  if (status != INTOMO_OK) return status;
  status = contour_alloc(frame_count, out, err);
  if (status != INTOMO_OK) {
    intomo_pitch_destroy(&track);
    return status;
  }
  out->hop_s = o.hop_s;
  out->feature_kind = o.feature;

  double *scratch = calloc(2 * frame_count, sizeof(double));
  double *scratch2 = calloc(frame_count, sizeof(double));
  double *tracked = calloc(frame_count, sizeof(double));
  size_t *piece_start = calloc(2 * frame_count + 2, sizeof(size_t));
  unsigned char *mark = calloc(frame_count, 1);
  contour_work work = {scratch, scratch2, tracked, piece_start, mark};
  if (!scratch || !scratch2 || !tracked || !piece_start || !mark)
    status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
  else
    status = contour_of_track(&o, name, &track, out, &work, err);
  free(scratch);
  free(scratch2);
  free(tracked);
  free(piece_start);
  free(mark);
  intomo_pitch_destroy(&track);
  if (status != INTOMO_OK) intomo_contour_destroy(out);
  return status;
}
