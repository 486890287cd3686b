/* chain_voice — a known multi-segment motion and the intonation that voices it.
 *
 * Builds a TRUE motion as an intomo_trajectory chain of M quintic Hermite
 * segments along the straight line from A = (-0.2, 0.76, 0.25) to
 * B = (-0.2, 0.82, 0.55) (the CLI's default start and target):
 *
 *   - segment durations uniform in [0.25, 0.6] s;
 *   - segment lengths proportional to w_i h_i with w_i uniform in [1, 2], so
 *     the segments' mean speeds, and so their peak speeds, differ by up to 2x;
 *   - interior knots: velocity along the line with magnitude f times the mean
 *     of the two neighbouring segments' mean speeds, f uniform in
 *     [0.15, 0.35] (valleys do not reach zero), and acceleration 0, so that
 *     the speed has a local minimum exactly at the knot;
 *   - rest (zero velocity and acceleration) at both ends.
 *
 * and writes, into DIR:
 *
 *   truth.csv  time_s,speed_m_per_s every 5 ms of motion time (and at the end)
 *   via.csv    the interior knot times in seconds, one per line, no header
 *              (empty for one segment)
 *   f0.csv     time_s,f0_hz for synth-voice --f0-in, on the same times:
 *              F0 = base_hz * 2^(P/12), P = peak_semitones * speed / max_speed,
 *              so the pitch in semitones above the baseline is proportional to
 *              the speed
 *
 * The same arguments give the same bytes. Exit status 0, or 1 with one line on
 * standard error.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "intomo/trajectory.h"

#define PROGRAM "chain_voice"
#define MAX_SEGMENTS 64

static const double START_M[3] = {-0.2, 0.76, 0.25};
static const double END_M[3] = {-0.2, 0.82, 0.55};
static const double STEP_S = 0.005;

static void fail(const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2), noreturn))
#endif
    ;

static void fail(const char *format, ...) {
  va_list args;
  va_start(args, format);
  fputs(PROGRAM ": ", stderr);
  vfprintf(stderr, format, args);
  fputc('\n', stderr);
  va_end(args);
  exit(1);
}

static void usage(FILE *stream) {
  fputs("usage: " PROGRAM " --seed N --segments M --out-dir DIR\n"
        "                   [--base-hz HZ] [--peak-semitones ST]\n"
        "\n"
        "Writes DIR/truth.csv (time_s,speed_m_per_s), DIR/via.csv (interior knot\n"
        "times) and DIR/f0.csv (time_s,f0_hz for synth-voice --f0-in) for a random\n"
        "rest-to-rest chain of M quintic segments (1 <= M <= 64). Defaults: base\n"
        "180 Hz, peak 7 semitones. DIR is created if it does not exist.\n",
        stream);
}

/* splitmix64, the synthesiser's generator. */
static uint64_t next_random(uint64_t *state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static double uniform(uint64_t *state, double lo, double hi) {
  return lo + (hi - lo) * ((double)(next_random(state) >> 11) / 9007199254740992.0);
}

static double parse_number(const char *option, const char *text) {
  char *end = NULL;
  errno = 0;
  double value = strtod(text, &end);
  if (end == text || *end != '\0' || errno == ERANGE || !isfinite(value))
    fail("%s: not a number: '%s'", option, text);
  return value;
}

static double speed_at(const intomo_trajectory *t, double time_s) {
  intomo_trajectory_sample s;
  intomo_trajectory_eval(t, time_s, &s);
  return sqrt(s.velocity_m_per_s[0] * s.velocity_m_per_s[0] +
              s.velocity_m_per_s[1] * s.velocity_m_per_s[1] +
              s.velocity_m_per_s[2] * s.velocity_m_per_s[2]);
}

static FILE *open_output(const char *dir, const char *name, char *path, size_t size) {
  int n = snprintf(path, size, "%s/%s", dir, name);
  if (n < 0 || (size_t)n >= size) fail("%s: path too long", dir);
  FILE *stream = fopen(path, "w");
  if (!stream) fail("%s: cannot open for writing: %s", path, strerror(errno));
  return stream;
}

static void close_output(FILE *stream, const char *path) {
  if (ferror(stream) | (fclose(stream) != 0)) fail("%s: cannot write", path);
}

/* The sample times: every STEP_S from 0 while before the end, then the end. */
static size_t sample_count(double duration_s) {
  size_t n = 0;
  while ((double)n * STEP_S < duration_s - 1e-9) n++;
  return n + 1;
}

static double sample_time(size_t i, size_t count, double duration_s) {
  return i + 1 == count ? duration_s : (double)i * STEP_S;
}

int main(int argc, char **argv) {
  long long seed = -1;
  long segments = 0;
  const char *out_dir = NULL;
  double base_hz = 180.0, peak_st = 7.0;
  for (int i = 1; i < argc; i++) {
    const char *arg = argv[i];
    if (!strcmp(arg, "-h") || !strcmp(arg, "--help")) {
      usage(stdout);
      return 0;
    }
    if (i + 1 >= argc) fail("%s needs a value (see --help)", arg);
    const char *value = argv[++i];
    char *end = NULL;
    errno = 0;
    if (!strcmp(arg, "--seed")) {
      seed = strtoll(value, &end, 10);
      if (end == value || *end != '\0' || errno == ERANGE || seed < 0)
        fail("--seed: not a non-negative integer: '%s'", value);
    } else if (!strcmp(arg, "--segments")) {
      segments = strtol(value, &end, 10);
      if (end == value || *end != '\0' || errno == ERANGE || segments < 1 ||
          segments > MAX_SEGMENTS)
        fail("--segments: expected an integer in 1 .. %d, got '%s'", MAX_SEGMENTS, value);
    } else if (!strcmp(arg, "--out-dir")) {
      out_dir = value;
    } else if (!strcmp(arg, "--base-hz")) {
      base_hz = parse_number(arg, value);
      if (!(base_hz >= 20.0 && base_hz <= 2000.0)) fail("--base-hz must be in [20, 2000]");
    } else if (!strcmp(arg, "--peak-semitones")) {
      peak_st = parse_number(arg, value);
      if (!(peak_st > 0.0 && peak_st <= 36.0)) fail("--peak-semitones must be in (0, 36]");
    } else {
      fail("unknown option '%s' (see --help)", arg);
    }
  }
  if (seed < 0 || segments == 0 || !out_dir)
    fail("--seed, --segments and --out-dir are required (see --help)");
  if (mkdir(out_dir, 0777) != 0 && errno != EEXIST)
    fail("%s: cannot create: %s", out_dir, strerror(errno));

  const size_t m = (size_t)segments;
  uint64_t state = (uint64_t)seed * 0x2545F4914F6CDD1Dull + 0x1234567ull;
  double duration[MAX_SEGMENTS], weight[MAX_SEGMENTS], length[MAX_SEGMENTS];
  double mean_speed[MAX_SEGMENTS];
  double distance = 0.0, direction[3];
  for (int d = 0; d < 3; d++) {
    direction[d] = END_M[d] - START_M[d];
    distance += direction[d] * direction[d];
  }
  distance = sqrt(distance);
  for (int d = 0; d < 3; d++) direction[d] /= distance;

  double weighted = 0.0;
  for (size_t i = 0; i < m; i++) {
    duration[i] = uniform(&state, 0.25, 0.6);
    weight[i] = uniform(&state, 1.0, 2.0);
    weighted += weight[i] * duration[i];
  }
  for (size_t i = 0; i < m; i++) {
    length[i] = distance * weight[i] * duration[i] / weighted;
    mean_speed[i] = length[i] / duration[i];
  }

  intomo_trajectory truth;
  intomo_error err;
  if (intomo_trajectory_create(m + 1, &truth, &err) != INTOMO_OK) fail("%s", err.message);
  double time = 0.0, along = 0.0;
  for (size_t k = 0; k <= m; k++) {
    intomo_knot *knot = &truth.knots[k];
    double speed = 0.0;
    if (k > 0 && k < m)
      speed = uniform(&state, 0.15, 0.35) * 0.5 * (mean_speed[k - 1] + mean_speed[k]);
    knot->time_s = time;
    for (int d = 0; d < 3; d++) {
      knot->position_m[d] = k == m ? END_M[d] : START_M[d] + along * direction[d];
      knot->velocity_m_per_s[d] = speed * direction[d];
      knot->acceleration_m_per_s2[d] = 0.0;
    }
    if (k < m) {
      time += duration[k];
      along += length[k];
    }
  }
  if (intomo_trajectory_check(&truth, &err) != INTOMO_OK) fail("%s", err.message);
  const double total_s = intomo_trajectory_duration_s(&truth);

  /* The truth must be what the test assumes: the speed never stops inside, and
   * has a local minimum at every interior knot. */
  double max_speed = 0.0;
  const size_t dense = (size_t)ceil(total_s / 1e-4);
  for (size_t j = 0; j <= dense; j++) {
    double t = total_s * (double)j / (double)dense;
    double s = speed_at(&truth, t);
    if (s > max_speed) max_speed = s;
    if (j > 0 && j < dense && !(s > 0.0)) fail("internal: the truth stops at %.4f s", t);
  }
  for (size_t k = 1; k < m; k++) {
    double t = truth.knots[k].time_s, s = speed_at(&truth, t);
    if (!(speed_at(&truth, t - 0.005) > s && speed_at(&truth, t + 0.005) > s))
      fail("internal: the speed has no minimum at knot %zu (%.4f s)", k, t);
  }

  char path[4096];
  FILE *stream = open_output(out_dir, "truth.csv", path, sizeof path);
  fputs("time_s,speed_m_per_s\n", stream);
  const size_t count = sample_count(total_s);
  for (size_t i = 0; i < count; i++) {
    double t = sample_time(i, count, total_s);
    fprintf(stream, "%.6f,%.9f\n", t, speed_at(&truth, t));
  }
  close_output(stream, path);

  stream = open_output(out_dir, "via.csv", path, sizeof path);
  for (size_t k = 1; k < m; k++) fprintf(stream, "%.6f\n", truth.knots[k].time_s);
  close_output(stream, path);

  stream = open_output(out_dir, "f0.csv", path, sizeof path);
  fputs("time_s,f0_hz\n", stream);
  for (size_t i = 0; i < count; i++) {
    double t = sample_time(i, count, total_s);
    double p = peak_st * speed_at(&truth, t) / max_speed;
    fprintf(stream, "%.6f,%.6f\n", t, base_hz * pow(2.0, p / 12.0));
  }
  close_output(stream, path);

  intomo_trajectory_destroy(&truth);
  return 0;
}
