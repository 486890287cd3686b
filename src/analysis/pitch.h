/* Private: the F0 tracker behind stage 2 (src/analysis/pitch.c). Not installed.
 *
 * YIN candidates per frame (several dips of the cumulative-mean normalised
 * difference function within the F0 range; dips beyond it, searched 2 st
 * past the ceiling, or at its edges are left out), an unvoiced candidate,
 * and one Viterbi path over the whole input with octave, octave-jump,
 * voiced/unvoiced and quiet-frame costs (Boersma 1993; Mauch & Dixon 2014),
 * then the jump check (harmonic jumps folded; docs/tracking.md). The search
 * for the candidates' lags runs on the input decimated to about 11 kHz; each
 * candidate is then read on the full-rate difference function.
 */
#ifndef INTOMO_PITCH_H
#define INTOMO_PITCH_H

#include <stddef.h>

#include "intomo/core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* How many F0 candidates a frame keeps at most, besides "unvoiced". */
#define INTOMO_PITCH_MAX_CANDIDATES 6

typedef struct intomo_pitch_settings {
  double hop_s;
  double f0_min_hz, f0_max_hz;
  double voicing_threshold; /* aperiodicity at which voiced and unvoiced cost the same */
  double silence_below_peak_db; /* frames this far below the loudest frame are unvoiced */
  double silence_absolute_db;   /* ... and frames below this level */
  int one_thread; /* 1: the decimation and every frame's search made on the
                     calling thread, in turn (the results are the same; for
                     the tests) */
} intomo_pitch_settings;

/* What the jump check did to a frame of the path (track.repaired). */
enum { INTOMO_PITCH_FOLDED = 1, INTOMO_PITCH_DROPPED = 2 };

/* A candidate of one frame. */
typedef struct intomo_pitch_candidate {
  double f0_hz;
  double aperiodicity; /* the normalised difference at the dip, 0 = periodic */
} intomo_pitch_candidate;

/* Per-frame results; arrays of frame_count entries, owned (intomo_pitch_destroy). */
typedef struct intomo_pitch_track {
  size_t frame_count;
  double *f0_hz;        /* the path's F0, 0 where it is unvoiced */
  double *aperiodicity; /* of the path's candidate; of the best candidate where unvoiced */
  double *level_db;     /* RMS level, dB re full scale, >= -120 */
  unsigned char *voiced;
  double *unrepaired_hz; /* the path's F0 before the jump check */
  unsigned char *repaired; /* INTOMO_PITCH_FOLDED or _DROPPED where the jump
                              check changed the path, else 0 */
  double gate_db;       /* the level below which frames were unvoiced */
  double peak_db;       /* the loudest frame's level */
  /* all candidates, INTOMO_PITCH_MAX_CANDIDATES per frame, candidate_count[i] used */
  intomo_pitch_candidate *candidates;
  unsigned char *candidate_count;
  /* the search's pieces (pitch.c, search_frames; 0: the frames were
   * searched in turn), and how many frames were searched again because
   * they started elsewhere than in turn */
  size_t piece_count, searched_again;
} intomo_pitch_track;

/* Tracks F0 over samples[0 .. count) at sample_rate_hz, frame i centred at
 * i * hop_s, frames 0 .. frame_count - 1. */
intomo_status intomo_pitch_run(const float *samples, size_t count, double sample_rate_hz,
                               const intomo_pitch_settings *settings, size_t frame_count,
                               intomo_pitch_track *out, intomo_error *err);

void intomo_pitch_destroy(intomo_pitch_track *track);

#ifdef __cplusplus
}
#endif

#endif
