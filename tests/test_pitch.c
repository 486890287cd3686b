/* Tests for src/analysis/pitch.c: the decimation made in pieces and the
 * frames searched in pieces on two threads (each piece's first frames
 * searched again where they started elsewhere than in turn) give the track
 * that one thread gives, bit for bit. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/pitch.h"
#include "check.h"
#include "f0_tone.h"

/* A deterministic stream in [-1, 1) (splitmix64). */
static double next_noise(uint64_t *state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return (double)(z >> 11) / 4503599627370496.0 - 1.0;
}

enum { HOP_FRAMES_PER_S = 100 };

/* A voice of duration_s at rate_hz: a harmonic tone whose F0 glides
 * between 110 and 260 Hz with a vibrato, silent for 0.2 s every pause_every_s
 * (never when 0), with a little noise. */
static float *voice(double rate_hz, double duration_s, double pause_every_s, size_t *count) {
  const size_t frames = (size_t)(duration_s * HOP_FRAMES_PER_S) + 1;
  double *f0_hz = malloc(frames * sizeof *f0_hz);
  *count = (size_t)(duration_s * rate_hz);
  float *samples = malloc(*count * sizeof *samples);
  if (!f0_hz || !samples) {
    free(f0_hz);
    free(samples);
    return NULL;
  }
  for (size_t j = 0; j < frames; j++) {
    const double t = (double)j / HOP_FRAMES_PER_S;
    const double since_pause = pause_every_s > 0.0 ? fmod(t + 0.1, pause_every_s) : 1.0;
    f0_hz[j] = since_pause < 0.2 && t > 0.5
                   ? 0.0
                   : 185.0 + 75.0 * sin(2.0 * M_PI * 0.37 * t) + 4.0 * sin(2.0 * M_PI * 5.5 * t);
  }
  f0_tone(f0_hz, frames, 1.0 / HOP_FRAMES_PER_S, rate_hz, 0.2, samples, *count);
  uint64_t state = 7;
  for (size_t i = 0; i < *count; i++) samples[i] += (float)(0.01 * next_noise(&state));
  free(f0_hz);
  return samples;
}

static int same(const void *a, const void *b, size_t bytes) { return memcmp(a, b, bytes) == 0; }

/* The track of the voice searched in turn and searched in pieces; checks
 * they agree. Returns the pieces' count and how many frames were searched
 * again through the pointers. */
static void compare(const char *name, double rate_hz, double duration_s, double pause_every_s,
                    size_t *piece_count, size_t *searched_again) {
  size_t count = 0;
  float *samples = voice(rate_hz, duration_s, pause_every_s, &count);
  CHECK(samples != NULL);
  if (!samples) return;
  const size_t frames = (size_t)(duration_s * HOP_FRAMES_PER_S) + 1;
  intomo_pitch_settings settings = {1.0 / HOP_FRAMES_PER_S, 60.0, 800.0, 0.3, 40.0, -60.0, 1};
  intomo_pitch_track in_turn, split;
  intomo_error err;
  CHECK_STATUS(intomo_pitch_run(samples, count, rate_hz, &settings, frames, &in_turn, &err),
               INTOMO_OK);
  settings.one_thread = 0;
  CHECK_STATUS(intomo_pitch_run(samples, count, rate_hz, &settings, frames, &split, &err),
               INTOMO_OK);
  const size_t n = frames;
  const size_t c = n * INTOMO_PITCH_MAX_CANDIDATES * sizeof(intomo_pitch_candidate);
  const int agree = same(in_turn.f0_hz, split.f0_hz, n * sizeof(double)) &&
                    same(in_turn.aperiodicity, split.aperiodicity, n * sizeof(double)) &&
                    same(in_turn.level_db, split.level_db, n * sizeof(double)) &&
                    same(in_turn.voiced, split.voiced, n) &&
                    same(in_turn.unrepaired_hz, split.unrepaired_hz, n * sizeof(double)) &&
                    same(in_turn.repaired, split.repaired, n) &&
                    same(in_turn.candidate_count, split.candidate_count, n) &&
                    same(in_turn.candidates, split.candidates, c) &&
                    in_turn.gate_db == split.gate_db && in_turn.peak_db == split.peak_db;
  if (!agree) fprintf(stderr, "%s: the split search's track differs from the one in turn\n", name);
  CHECK(agree);
  CHECK(in_turn.piece_count == 0 && in_turn.searched_again == 0);
  *piece_count = split.piece_count;
  *searched_again = split.searched_again;
  printf("%s: %zu frames, %zu pieces, %zu searched again\n", name, n, split.piece_count,
         split.searched_again);
  intomo_pitch_destroy(&in_turn);
  intomo_pitch_destroy(&split);
  free(samples);
}

int main(void) {
  size_t pieces = 0, again = 0;
  /* no pause: the pieces begin inside the voice, where the frames placed
   * as after an aperiodic one start elsewhere and are searched again */
  compare("glide, 44.1 kHz", 44100.0, 4.0, 0.0, &pieces, &again);
  CHECK(pieces == 4);
  CHECK(again >= 3);
  /* a pause around each piece's place: nothing is searched again */
  compare("pauses, 16 kHz", 16000.0, 3.0, 1.0, &pieces, &again);
  CHECK(pieces == 3);
  CHECK(again == 0);
  /* searched at the input's own rate (no decimation) */
  compare("glide, 8 kHz", 8000.0, 2.5, 0.0, &pieces, &again);
  CHECK(pieces == 2);
  CHECK(again >= 1);
  /* a long voice: at most PIECES_MAX pieces */
  compare("long", 22050.0, 30.0, 2.5, &pieces, &again);
  CHECK(pieces == 16);
  /* too short to cut */
  compare("short", 44100.0, 1.5, 0.0, &pieces, &again);
  CHECK(pieces == 0 && again == 0);
  return check_summary("pitch");
}
