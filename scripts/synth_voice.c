/* synth-voice — a voice-like test signal with a known F0 track.
 *
 * A band-limited glottal-like source (a sum of harmonics up to just below
 * Nyquist, amplitude 1/h^tilt, phase accumulated from the F0 track, no
 * jitter or shimmer) is shaped by a cascade of two-pole formant resonators
 * for one vowel, multiplied by an envelope with raised-cosine onset and
 * offset ramps, padded with silence and optionally mixed with white Gaussian
 * noise at a given SNR. The F0 track is a baseline that glides
 * exponentially (linearly in semitones) from --base-hz to --end-hz, plus
 * accents given in semitones, or (--f0-in) a table read from a CSV file and
 * interpolated linearly. Unvoiced consonants (--fricative: sh, s, f, h
 * and the stops t, p, k) are shaped Gaussian noise placed in a --gap or in
 * the padding, where the true F0 is 0. The same arguments give the same bytes.
 *
 * Used for the samples in samples/, the unit and end-to-end tests and the
 * benchmarks: --f0-out writes the true F0 at 10 ms steps.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PROGRAM "synth-voice"
#define MAX_ACCENTS 64
#define MAX_FORMANTS 5
#define MAX_GAPS 16
#define MAX_FRICATIVES 16

static const double PI = 3.14159265358979323846;
static const double TRUTH_STEP_S = 0.01;

typedef enum accent_shape { SHAPE_GAUSS, SHAPE_COSINE } accent_shape;

typedef struct accent {
  double time_s;      /* centre, seconds from the voiced onset */
  double height_st;   /* semitones added at the centre (may be negative) */
  double width_s;     /* full width at half height */
} accent;

typedef struct gap {
  double start_s;     /* seconds from the voiced onset */
  double width_s;     /* length of the silence */
} gap;

/* An unvoiced consonant: noise, no F0 (--fricative). */
typedef enum consonant_kind {
  KIND_SH, KIND_S, KIND_F, KIND_H, KIND_T, KIND_P, KIND_K
} consonant_kind;

typedef struct fricative {
  double start_s;     /* seconds from the voiced onset (< 0: in the padding before) */
  double width_s;     /* its length (stops: burst and aspiration) */
  consonant_kind kind;
  double level_db;    /* RMS re the voice's RMS (stops: of the burst) */
} fricative;

typedef struct vowel {
  char name;
  int count;
  double freq_hz[MAX_FORMANTS];
  double bandwidth_hz[MAX_FORMANTS];
} vowel;

/* Formants of an adult voice (Peterson & Barney style averages). */
static const vowel VOWELS[] = {
    {'a', 5, {730, 1090, 2440, 3400, 4500}, {90, 110, 160, 250, 300}},
    {'u', 5, {300, 870, 2240, 3300, 4500}, {70, 100, 140, 250, 300}},
    {'i', 5, {270, 2290, 3010, 3500, 4500}, {60, 100, 150, 250, 300}},
    {'o', 5, {570, 840, 2410, 3300, 4500}, {80, 100, 150, 250, 300}},
};

typedef struct options {
  const char *out_path;
  const char *f0_out_path;
  const char *f0_in_path;    /* NULL: baseline + accents */
  double *f0_table_time_s;   /* --f0-in: strictly increasing, seconds from onset */
  double *f0_table_hz;
  size_t f0_table_count;
  int duration_given;
  int base_given;
  const char *format_name;   /* NULL: from the output extension */
  const char *sample_format; /* pcm16 (default), pcm24, float */
  double rate_hz;
  double duration_s;
  double pad_before_s;
  double pad_after_s;
  double base_hz;
  double end_hz; /* < 0: same as base_hz */
  double ramp_s;
  double tilt;
  double peak;
  double noise_snr_db;
  int has_noise;
  uint64_t seed;
  char vowel;
  accent_shape shape;
  accent accents[MAX_ACCENTS];
  int accent_count;
  gap gaps[MAX_GAPS];
  int gap_count;
  fricative fricatives[MAX_FRICATIVES];
  int fricative_count;
} options;

static void usage(FILE *stream) {
  fputs(
      "usage: " PROGRAM " -o OUT.wav|OUT.flac [options]\n"
      "\n"
      "Synthesises a hummed vowel whose F0 track is known exactly.\n"
      "\n"
      "  -o, --out PATH         output file (required); format from the extension:\n"
      "                         .wav (16-bit PCM), .flac, .aiff/.aif, .au, .ogg (Vorbis);\n"
      "                         '-' writes to standard output (needs --format)\n"
      "  --format NAME          wav|flac|aiff|au|ogg, overrides the extension\n"
      "  --sample-format NAME   pcm16 (default), pcm24 or float (wav/aiff/au only)\n"
      "  --rate HZ              sample rate (default 22050)\n"
      "  --duration S           voiced duration in seconds (default 1.0)\n"
      "  --pad S                silence before and after the voice (default 0)\n"
      "  --pad-before S, --pad-after S   the same, one side only\n"
      "  --base-hz HZ           F0 baseline at the voiced onset (default 200)\n"
      "  --end-hz HZ            F0 baseline at the voiced offset (default: --base-hz);\n"
      "                         the baseline glides linearly in semitones\n"
      "  --accent T:H:W         add an accent of H semitones centred T seconds after\n"
      "                         the voiced onset, W seconds full width at half height;\n"
      "                         repeatable, H may be negative\n"
      "  --accent-shape NAME    gauss (default) or cosine (raised cosine, support 2W)\n"
      "  --gap T:W              silence the voice for W seconds from T seconds after\n"
      "                         the voiced onset (an unvoiced gap between phrases;\n"
      "                         the --ramp fades lie inside the voice on both\n"
      "                         sides; the F0 track runs on underneath); repeatable;\n"
      "                         the noise of --noise-snr-db fills it, and the voice\n"
      "                         power for the SNR then leaves the gaps out\n"
      "  --fricative T:W[:KIND[:DB]]  an unvoiced consonant: noise for W seconds from\n"
      "                         T seconds after the voiced onset, inside a --gap or\n"
      "                         in the padding before (T < 0) or after the voice\n"
      "                         (never over voiced samples; F0 0 in --f0-out); KIND\n"
      "                         sh (noise band-passed 1.5-5 kHz, default), s (4-9\n"
      "                         kHz, up to Nyquist when 9 kHz is above 0.8 x Nyquist),\n"
      "                         f (broadband), h (aspiration: noise through the\n"
      "                         vowel's formants) or t, p, k (a stop: a burst of 15,\n"
      "                         10 or 25 ms, high / low / mid, then aspiration 10 dB\n"
      "                         weaker for the rest of W); DB is its RMS re the RMS\n"
      "                         of the voice (stops: of the burst at its onset), sh -3,\n"
      "                         s -6, f -12, h -10, t/p/k 0 by default; 15 ms fades (stops:\n"
      "                         1 ms onset); its own noise stream from --seed;\n"
      "                         repeatable, not overlapping\n"
      "  --vowel V              a, u (default), i or o\n"
      "  --tilt X               source spectral tilt, harmonic h has amplitude 1/h^X\n"
      "                         (default 1.2)\n"
      "  --ramp S               onset and offset raised-cosine ramps (default 0.03)\n"
      "  --peak X               peak amplitude of the voice, 0 < X <= 1 (default 0.5)\n"
      "  --noise-snr-db X       add white Gaussian noise (whole file) at X dB below\n"
      "                         the mean power of the voiced part\n"
      "  --seed N               noise seed (default 1)\n"
      "  --f0-in PATH           read the F0 track from a CSV file instead of the\n"
      "                         baseline and accents: a header line, then rows\n"
      "                         time_s,f0_hz with time_s in seconds after the voiced\n"
      "                         onset (>= 0, strictly increasing) and f0_hz > 0,\n"
      "                         interpolated linearly and held constant before the\n"
      "                         first and after the last row; the voice lasts until\n"
      "                         the last time unless --duration is given; cannot be\n"
      "                         combined with --base-hz, --end-hz or --accent\n"
      "  --f0-out PATH          write the true F0 as CSV: time_s,f0_hz every 10 ms\n"
      "                         from 0 (file time), 0 where there is no voice\n"
      "  -h, --help             show this help\n",
      stream);
}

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

static double parse_number(const char *option, const char *text) {
  char *end = NULL;
  errno = 0;
  double value = strtod(text, &end);
  if (end == text || *end != '\0' || errno == ERANGE || !isfinite(value))
    fail("%s: not a number: '%s'", option, text);
  return value;
}

static void parse_accent(const char *text, accent *a) {
  char buffer[256];
  if (strlen(text) >= sizeof buffer) fail("--accent: too long: '%s'", text);
  strcpy(buffer, text);
  char *fields[3];
  int count = 0;
  char *cursor = buffer;
  for (;;) {
    char *colon = strchr(cursor, ':');
    if (count == 3) fail("--accent: expected TIME_S:HEIGHT_ST:WIDTH_S, got '%s'", text);
    fields[count++] = cursor;
    if (!colon) break;
    *colon = '\0';
    cursor = colon + 1;
  }
  if (count != 3) fail("--accent: expected TIME_S:HEIGHT_ST:WIDTH_S, got '%s'", text);
  a->time_s = parse_number("--accent time", fields[0]);
  a->height_st = parse_number("--accent height", fields[1]);
  a->width_s = parse_number("--accent width", fields[2]);
  if (!(a->width_s > 0.0)) fail("--accent: width must be > 0 in '%s'", text);
  if (fabs(a->height_st) > 48.0) fail("--accent: height beyond 48 semitones in '%s'", text);
}

static const struct {
  const char *name;
  consonant_kind kind;
  double level_db;
} CONSONANTS[] = {
    {"sh", KIND_SH, -3.0}, {"s", KIND_S, -6.0}, {"f", KIND_F, -12.0}, {"h", KIND_H, -10.0},
    {"t", KIND_T, 0.0},    {"p", KIND_P, 0.0},  {"k", KIND_K, 0.0},
};

static const char *consonant_name(consonant_kind kind) {
  for (size_t i = 0; i < sizeof CONSONANTS / sizeof CONSONANTS[0]; i++)
    if (CONSONANTS[i].kind == kind) return CONSONANTS[i].name;
  return "?";
}

/* Burst length of a stop, seconds (0: not a stop). */
static double burst_s(consonant_kind kind) {
  return kind == KIND_T ? 0.015 : kind == KIND_P ? 0.010 : kind == KIND_K ? 0.025 : 0.0;
}

static void parse_fricative(const char *text, fricative *f) {
  char buffer[256];
  if (strlen(text) >= sizeof buffer) fail("--fricative: too long: '%s'", text);
  strcpy(buffer, text);
  char *fields[4];
  int count = 0;
  char *cursor = buffer;
  for (;;) {
    char *colon = strchr(cursor, ':');
    if (count == 4) fail("--fricative: expected T:W[:KIND[:DB]], got '%s'", text);
    fields[count++] = cursor;
    if (!colon) break;
    *colon = '\0';
    cursor = colon + 1;
  }
  if (count < 2) fail("--fricative: expected T:W[:KIND[:DB]], got '%s'", text);
  f->start_s = parse_number("--fricative time", fields[0]);
  f->width_s = parse_number("--fricative width", fields[1]);
  if (!(f->width_s > 0.0)) fail("--fricative: W must be > 0 in '%s'", text);
  f->kind = KIND_SH;
  f->level_db = CONSONANTS[0].level_db;
  if (count >= 3) {
    int found = 0;
    for (size_t i = 0; i < sizeof CONSONANTS / sizeof CONSONANTS[0]; i++)
      if (!strcmp(fields[2], CONSONANTS[i].name)) {
        f->kind = CONSONANTS[i].kind;
        f->level_db = CONSONANTS[i].level_db;
        found = 1;
      }
    if (!found)
      fail("--fricative: KIND must be sh, s, f, h, t, p or k, got '%s'", fields[2]);
  }
  if (count == 4) {
    f->level_db = parse_number("--fricative level", fields[3]);
    if (!(f->level_db >= -60.0 && f->level_db <= 20.0))
      fail("--fricative: DB must be in [-60, 20], got '%s'", fields[3]);
  }
  if (burst_s(f->kind) > 0.0 && !(f->width_s >= burst_s(f->kind) + 0.005))
    fail("--fricative: a %s needs W >= %g s (burst %g s and some aspiration), got '%s'",
         consonant_name(f->kind), burst_s(f->kind) + 0.005, burst_s(f->kind), text);
}

static const vowel *find_vowel(char name) {
  for (size_t i = 0; i < sizeof VOWELS / sizeof VOWELS[0]; i++)
    if (VOWELS[i].name == name) return &VOWELS[i];
  return NULL;
}

/* Parses one numeric CSV field of --f0-in; returns 0 if it is not a number. */
static int parse_field(const char *text, size_t length, double *value) {
  char buffer[128];
  while (length > 0 && (*text == ' ' || *text == '\t')) text++, length--;
  while (length > 0 && (text[length - 1] == ' ' || text[length - 1] == '\t')) length--;
  if (length == 0 || length >= sizeof buffer) return 0;
  memcpy(buffer, text, length);
  buffer[length] = '\0';
  char *end = NULL;
  errno = 0;
  *value = strtod(buffer, &end);
  return end != buffer && *end == '\0' && errno != ERANGE && isfinite(*value);
}

/* Reads --f0-in into o->f0_table_*; sets o->duration_s to the last time unless
 * --duration was given. Any problem is one line on stderr and exit 1. */
static void read_f0_table(options *o) {
  const char *path = o->f0_in_path;
  FILE *stream = fopen(path, "r");
  if (!stream) fail("--f0-in %s: cannot open: %s", path, strerror(errno));
  char *line = NULL;
  size_t line_capacity = 0, capacity = 0, count = 0;
  double *times = NULL, *values = NULL;
  long number = 0;
  int seen_header = 0;
  ssize_t length;
  char message[256] = "";
  errno = 0;
  while ((length = getline(&line, &line_capacity, stream)) >= 0) {
    number++;
    while (length > 0 && (line[length - 1] == '\n' || line[length - 1] == '\r'))
      line[--length] = '\0';
    if ((size_t)length != strlen(line)) {
      snprintf(message, sizeof message, "line %ld: contains a NUL byte", number);
      break;
    }
    size_t blank = strspn(line, " \t");
    if (line[blank] == '\0') continue; /* blank lines are ignored */
    const char *comma = strchr(line, ',');
    double t = 0.0, f = 0.0;
    int numeric = comma && !strchr(comma + 1, ',') &&
                  parse_field(line, (size_t)(comma - line), &t) &&
                  parse_field(comma + 1, strlen(comma + 1), &f);
    if (!seen_header) {
      double ignored;
      if (numeric || (comma ? parse_field(line, (size_t)(comma - line), &ignored)
                            : parse_field(line, strlen(line), &ignored))) {
        snprintf(message, sizeof message,
                 "line %ld: expected a header line (time_s,f0_hz) before the data", number);
        break;
      }
      seen_header = 1;
      continue;
    }
    if (!numeric) {
      snprintf(message, sizeof message, "line %ld: expected TIME_S,F0_HZ, got '%.60s'",
               number, line);
      break;
    }
    if (t < 0.0) {
      snprintf(message, sizeof message, "line %ld: time %g s is negative", number, t);
      break;
    }
    if (count > 0 && !(t > times[count - 1])) {
      snprintf(message, sizeof message,
               "line %ld: time %g s does not increase (previous %g s)", number, t,
               times[count - 1]);
      break;
    }
    if (!(f > 0.0)) {
      snprintf(message, sizeof message, "line %ld: F0 %g Hz is not > 0", number, f);
      break;
    }
    if (count == capacity) {
      size_t bigger = capacity ? 2 * capacity : 1024;
      double *t2 = realloc(times, bigger * sizeof *t2);
      if (t2) times = t2;
      double *v2 = t2 ? realloc(values, bigger * sizeof *v2) : NULL;
      if (v2) values = v2;
      if (!t2 || !v2) {
        snprintf(message, sizeof message, "out of memory at line %ld", number);
        break;
      }
      capacity = bigger;
    }
    times[count] = t;
    values[count] = f;
    count++;
  }
  int read_error = ferror(stream) ? (errno ? errno : EIO) : 0;
  free(line);
  fclose(stream);
  if (!message[0] && read_error) snprintf(message, sizeof message, "cannot read: %s", strerror(read_error));
  if (!message[0] && !seen_header) snprintf(message, sizeof message, "empty file");
  if (!message[0] && count == 0) snprintf(message, sizeof message, "no data rows");
  if (!message[0] && !o->duration_given && !(times[count - 1] > 0.0))
    snprintf(message, sizeof message,
             "the last time is 0 s: give --duration or more rows");
  if (message[0]) {
    free(times);
    free(values);
    fail("--f0-in %s: %s", path, message);
  }
  o->f0_table_time_s = times;
  o->f0_table_hz = values;
  o->f0_table_count = count;
  if (!o->duration_given) o->duration_s = times[count - 1];
}

static void parse_options(int argc, char **argv, options *o) {
  memset(o, 0, sizeof *o);
  o->rate_hz = 22050.0;
  o->duration_s = 1.0;
  o->base_hz = 200.0;
  o->end_hz = -1.0;
  o->ramp_s = 0.03;
  o->tilt = 1.2;
  o->peak = 0.5;
  o->seed = 1;
  o->vowel = 'u';
  o->shape = SHAPE_GAUSS;
  o->sample_format = "pcm16";
  for (int i = 1; i < argc; i++) {
    const char *arg = argv[i];
    if (!strcmp(arg, "-h") || !strcmp(arg, "--help")) {
      usage(stdout);
      exit(0);
    }
    /* Every other option takes a value, as "--name VALUE" or "--name=VALUE". */
    char name[64];
    const char *value = NULL;
    const char *equals = strncmp(arg, "--", 2) == 0 ? strchr(arg, '=') : NULL;
    if (equals) {
      size_t length = (size_t)(equals - arg);
      if (length >= sizeof name) fail("unknown option '%s'", arg);
      memcpy(name, arg, length);
      name[length] = '\0';
      value = equals + 1;
    } else {
      if (strlen(arg) >= sizeof name) fail("unknown option '%s'", arg);
      strcpy(name, arg);
    }
    static const char *const known[] = {
        "-o", "--out", "--format", "--sample-format", "--rate", "--duration", "--pad",
        "--pad-before", "--pad-after", "--base-hz", "--end-hz", "--accent",
        "--accent-shape", "--vowel", "--tilt", "--ramp", "--peak", "--noise-snr-db",
        "--seed", "--f0-out", "--f0-in", "--gap", "--fricative"};
    int is_known = 0;
    for (size_t k = 0; k < sizeof known / sizeof known[0]; k++)
      if (!strcmp(name, known[k])) is_known = 1;
    if (!is_known) {
      if (arg[0] == '-' && arg[1] != '\0') fail("unknown option '%s' (see --help)", arg);
      fail("unexpected argument '%s' (see --help)", arg);
    }
    if (!value) {
      if (i + 1 >= argc) fail("%s needs a value", name);
      value = argv[++i];
    }
    if (!strcmp(name, "-o") || !strcmp(name, "--out")) {
      o->out_path = value;
    } else if (!strcmp(name, "--format")) {
      o->format_name = value;
    } else if (!strcmp(name, "--sample-format")) {
      o->sample_format = value;
    } else if (!strcmp(name, "--rate")) {
      o->rate_hz = parse_number(name, value);
    } else if (!strcmp(name, "--duration")) {
      o->duration_s = parse_number(name, value);
      o->duration_given = 1;
    } else if (!strcmp(name, "--pad")) {
      o->pad_before_s = o->pad_after_s = parse_number(name, value);
    } else if (!strcmp(name, "--pad-before")) {
      o->pad_before_s = parse_number(name, value);
    } else if (!strcmp(name, "--pad-after")) {
      o->pad_after_s = parse_number(name, value);
    } else if (!strcmp(name, "--base-hz")) {
      o->base_hz = parse_number(name, value);
      o->base_given = 1;
    } else if (!strcmp(name, "--end-hz")) {
      o->end_hz = parse_number(name, value);
      o->base_given = 1;
      if (!(o->end_hz > 0.0)) fail("--end-hz must be > 0");
    } else if (!strcmp(name, "--accent")) {
      if (o->accent_count == MAX_ACCENTS) fail("at most %d accents", MAX_ACCENTS);
      parse_accent(value, &o->accents[o->accent_count++]);
    } else if (!strcmp(name, "--accent-shape")) {
      if (!strcmp(value, "gauss") || !strcmp(value, "gaussian"))
        o->shape = SHAPE_GAUSS;
      else if (!strcmp(value, "cosine"))
        o->shape = SHAPE_COSINE;
      else
        fail("--accent-shape: expected gauss or cosine, got '%s'", value);
    } else if (!strcmp(name, "--vowel")) {
      if (strlen(value) != 1 || !find_vowel(value[0]))
        fail("--vowel: expected a, u, i or o, got '%s'", value);
      o->vowel = value[0];
    } else if (!strcmp(name, "--tilt")) {
      o->tilt = parse_number(name, value);
    } else if (!strcmp(name, "--ramp")) {
      o->ramp_s = parse_number(name, value);
    } else if (!strcmp(name, "--peak")) {
      o->peak = parse_number(name, value);
    } else if (!strcmp(name, "--noise-snr-db")) {
      o->noise_snr_db = parse_number(name, value);
      o->has_noise = 1;
    } else if (!strcmp(name, "--seed")) {
      char *end = NULL;
      errno = 0;
      unsigned long long seed = strtoull(value, &end, 10);
      if (end == value || *end != '\0' || errno == ERANGE || value[0] == '-')
        fail("--seed: not a non-negative integer: '%s'", value);
      o->seed = (uint64_t)seed;
    } else if (!strcmp(name, "--f0-out")) {
      o->f0_out_path = value;
    } else if (!strcmp(name, "--f0-in")) {
      o->f0_in_path = value;
    } else if (!strcmp(name, "--gap")) {
      if (o->gap_count == MAX_GAPS) fail("at most %d gaps", MAX_GAPS);
      gap *g = &o->gaps[o->gap_count++];
      char *end = NULL;
      errno = 0;
      g->start_s = strtod(value, &end);
      if (end == value || *end != ':' || errno == ERANGE)
        fail("--gap: expected T:W, got '%s'", value);
      const char *rest = end + 1;
      g->width_s = strtod(rest, &end);
      if (end == rest || *end != '\0' || errno == ERANGE)
        fail("--gap: expected T:W, got '%s'", value);
      if (!(g->start_s > 0.0) || !(g->width_s > 0.0))
        fail("--gap: T and W must be > 0, got '%s'", value);
    } else if (!strcmp(name, "--fricative")) {
      if (o->fricative_count == MAX_FRICATIVES) fail("at most %d fricatives", MAX_FRICATIVES);
      parse_fricative(value, &o->fricatives[o->fricative_count++]);
    }
  }
  if (!o->out_path) fail("no output file given (-o OUT.wav; see --help)");
  if (o->f0_in_path) {
    if (o->accent_count > 0) fail("--accent cannot be combined with --f0-in");
    if (o->base_given) fail("--base-hz and --end-hz cannot be combined with --f0-in");
    read_f0_table(o);
  }
  if (o->end_hz < 0.0) o->end_hz = o->base_hz;
  if (!(o->rate_hz >= 1000.0 && o->rate_hz <= 768000.0) || o->rate_hz != floor(o->rate_hz))
    fail("--rate must be a whole number of Hz in 1000 .. 768000");
  if (!(o->duration_s > 0.0 && o->duration_s <= 3600.0))
    fail("--duration must be in (0, 3600] seconds");
  if (!(o->pad_before_s >= 0.0 && o->pad_before_s <= 3600.0) ||
      !(o->pad_after_s >= 0.0 && o->pad_after_s <= 3600.0))
    fail("--pad must be in [0, 3600] seconds");
  if (!(o->base_hz > 0.0)) fail("--base-hz must be > 0");
  if (!(o->ramp_s >= 0.0)) fail("--ramp must be >= 0");
  for (int i = 0; i < o->gap_count; i++) {
    const gap *g = &o->gaps[i];
    if (!(g->start_s - o->ramp_s > 0.0 &&
          g->start_s + g->width_s + o->ramp_s < o->duration_s))
      fail("--gap %g:%g: the gap and its fades must lie inside the voice (0, %g s)",
           g->start_s, g->width_s, o->duration_s);
    for (int j = 0; j < i; j++) {
      const gap *h = &o->gaps[j];
      if (g->start_s - o->ramp_s < h->start_s + h->width_s + o->ramp_s &&
          h->start_s - o->ramp_s < g->start_s + g->width_s + o->ramp_s)
        fail("--gap: gaps (with their fades) must not overlap");
    }
  }
  for (int i = 0; i < o->fricative_count; i++) {
    const fricative *f = &o->fricatives[i];
    double f0 = f->start_s, f1 = f->start_s + f->width_s, eps = 1e-9;
    int inside = (f0 >= -o->pad_before_s - eps && f1 <= 0.0 + eps) ||
                 (f0 >= o->duration_s - eps && f1 <= o->duration_s + o->pad_after_s + eps);
    for (int j = 0; j < o->gap_count; j++)
      if (f0 >= o->gaps[j].start_s - eps && f1 <= o->gaps[j].start_s + o->gaps[j].width_s + eps)
        inside = 1;
    if (!inside)
      fail("--fricative %g:%g: must lie inside a --gap or in the padding before (%g .. 0 s) "
           "or after the voice (%g .. %g s)",
           f->start_s, f->width_s, -o->pad_before_s, o->duration_s,
           o->duration_s + o->pad_after_s);
    for (int j = 0; j < i; j++) {
      const fricative *g = &o->fricatives[j];
      if (f0 < g->start_s + g->width_s - eps && g->start_s < f1 - eps)
        fail("--fricative: consonants must not overlap");
    }
  }
  if (!(o->tilt >= 0.0 && o->tilt <= 4.0)) fail("--tilt must be in [0, 4]");
  if (!(o->peak > 0.0 && o->peak <= 1.0)) fail("--peak must be in (0, 1]");
  if (o->has_noise && !(o->noise_snr_db >= -40.0 && o->noise_snr_db <= 200.0))
    fail("--noise-snr-db must be in [-40, 200]");
}

/* ---- F0 track ----------------------------------------------------------- */

static double accent_value(const options *o, const accent *a, double t) {
  double d = t - a->time_s;
  if (o->shape == SHAPE_GAUSS) {
    double sigma = a->width_s / (2.0 * sqrt(2.0 * log(2.0)));
    return a->height_st * exp(-0.5 * d * d / (sigma * sigma));
  }
  if (fabs(d) >= a->width_s) return 0.0;
  return a->height_st * 0.5 * (1.0 + cos(PI * d / a->width_s));
}

/* --f0-in: linear interpolation in the table, constant beyond its ends. */
static double f0_from_table(const options *o, double t) {
  const double *times = o->f0_table_time_s, *values = o->f0_table_hz;
  size_t n = o->f0_table_count;
  if (t <= times[0]) return values[0];
  if (t >= times[n - 1]) return values[n - 1];
  size_t lo = 0, hi = n - 1; /* times[lo] < t < times[hi] */
  while (hi - lo > 1) {
    size_t mid = lo + (hi - lo) / 2;
    if (times[mid] <= t)
      lo = mid;
    else
      hi = mid;
  }
  double w = (t - times[lo]) / (times[hi] - times[lo]);
  return values[lo] + w * (values[hi] - values[lo]);
}

/* F0 in Hz at t seconds after the voiced onset (0 <= t <= duration). */
static double f0_at(const options *o, double t) {
  if (o->f0_table_count > 0) return f0_from_table(o, t);
  double fraction = t / o->duration_s;
  double st = fraction * 12.0 * log2(o->end_hz / o->base_hz);
  for (int i = 0; i < o->accent_count; i++) st += accent_value(o, &o->accents[i], t);
  return o->base_hz * pow(2.0, st / 12.0);
}

/* ---- signal ------------------------------------------------------------- */

/* splitmix64: a small, fixed, portable generator. */
static uint64_t next_random(uint64_t *state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static double uniform_open(uint64_t *state) {
  return ((double)(next_random(state) >> 11) + 0.5) / 9007199254740992.0;
}

/* Standard normal by Box-Muller (one value per call; deterministic). */
static double gaussian(uint64_t *state) {
  double u1 = uniform_open(state), u2 = uniform_open(state);
  return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
}

/* 1 outside the --gap silences, 0 inside, raised-cosine fades of --ramp
 * seconds before and after each one. */
static int in_gap(const options *o, double t) {
  for (int i = 0; i < o->gap_count; i++)
    if (t > o->gaps[i].start_s && t < o->gaps[i].start_s + o->gaps[i].width_s) return 1;
  return 0;
}

static double gap_envelope_at(const options *o, double t) {
  double e = 1.0, ramp = o->ramp_s;
  for (int i = 0; i < o->gap_count; i++) {
    double g0 = o->gaps[i].start_s, g1 = g0 + o->gaps[i].width_s;
    if (t > g0 && t < g1) return 0.0;
    if (ramp > 0.0 && t > g0 - ramp && t <= g0) e *= 0.5 * (1.0 - cos(PI * (g0 - t) / ramp));
    if (ramp > 0.0 && t >= g1 && t < g1 + ramp) e *= 0.5 * (1.0 - cos(PI * (t - g1) / ramp));
  }
  return e;
}

static double envelope_at(const options *o, double t) {
  double ramp = o->ramp_s;
  if (ramp > 0.5 * o->duration_s) ramp = 0.5 * o->duration_s;
  if (ramp <= 0.0) return 1.0;
  if (t < ramp) return 0.5 * (1.0 - cos(PI * t / ramp));
  if (t > o->duration_s - ramp) return 0.5 * (1.0 - cos(PI * (o->duration_s - t) / ramp));
  if (o->gap_count > 0) return gap_envelope_at(o, t);
  return 1.0;
}

/* Sum over harmonics of the source with phase phi (radians) and fundamental
 * f0_hz: sum_h g(h f0) h^-tilt sin(h phi), where g tapers the harmonics
 * smoothly to zero between 0.85 and 0.95 of Nyquist (no aliasing, no clicks
 * when a harmonic enters or leaves). sin(h phi) by the Chebyshev recurrence. */
static double source_sample(double phi, double f0_hz, double nyquist_hz, double tilt,
                            const double *harmonic_gain, int harmonic_gain_count) {
  const double taper_start = 0.85 * nyquist_hz, taper_end = 0.95 * nyquist_hz;
  const double two_cos = 2.0 * cos(phi);
  double s_prev = 0.0, s = sin(phi), sum = 0.0;
  for (int h = 1;; h++) {
    double f = h * f0_hz;
    if (f >= taper_end) break;
    double gain = h <= harmonic_gain_count ? harmonic_gain[h - 1] : pow(h, -tilt);
    if (f > taper_start) {
      double x = (f - taper_start) / (taper_end - taper_start);
      gain *= 0.5 * (1.0 + cos(PI * x));
    }
    sum += gain * s;
    double s_next = two_cos * s - s_prev;
    s_prev = s;
    s = s_next;
  }
  return sum;
}

/* Two-pole resonator with unity gain at 0 Hz (Klatt 1980). */
typedef struct resonator {
  double a, b, c, y1, y2;
} resonator;

static void resonator_init(resonator *r, double freq_hz, double bandwidth_hz, double rate_hz) {
  double t = 1.0 / rate_hz;
  r->c = -exp(-2.0 * PI * bandwidth_hz * t);
  r->b = 2.0 * exp(-PI * bandwidth_hz * t) * cos(2.0 * PI * freq_hz * t);
  r->a = 1.0 - r->b - r->c;
  r->y1 = r->y2 = 0.0;
}

static double resonator_step(resonator *r, double x) {
  double y = r->a * x + r->b * r->y1 + r->c * r->y2;
  r->y2 = r->y1;
  r->y1 = y;
  return y;
}

/* Fills out[0 .. voiced_count) with the enveloped, filtered voice, peak 1. */
static void synthesise_voice(const options *o, float *out, size_t voiced_count) {
  const double rate = o->rate_hz, nyquist = 0.5 * rate;
  const vowel *v = find_vowel(o->vowel);
  resonator formants[MAX_FORMANTS];
  int formant_count = 0;
  for (int i = 0; i < v->count; i++) {
    if (v->freq_hz[i] + v->bandwidth_hz[i] >= 0.9 * nyquist) continue;
    resonator_init(&formants[formant_count++], v->freq_hz[i], v->bandwidth_hz[i], rate);
  }
  enum { GAIN_TABLE = 4096 };
  static double harmonic_gain[GAIN_TABLE];
  for (int h = 1; h <= GAIN_TABLE; h++) harmonic_gain[h - 1] = pow(h, -o->tilt);

  double phase = 0.0; /* in cycles, kept in [0, 1) */
  double peak = 0.0;
  for (size_t n = 0; n < voiced_count; n++) {
    double t = (double)n / rate;
    double f0 = f0_at(o, t);
    double x = source_sample(2.0 * PI * phase, f0, nyquist, o->tilt, harmonic_gain, GAIN_TABLE);
    for (int i = 0; i < formant_count; i++) x = resonator_step(&formants[i], x);
    x *= envelope_at(o, t);
    out[n] = (float)x;
    if (fabs(x) > peak) peak = fabs(x);
    /* Advance with the F0 at the sample midpoint: the phase is the integral. */
    phase += f0_at(o, t + 0.5 / rate) / rate;
    phase -= floor(phase);
  }
  if (peak > 0.0)
    for (size_t n = 0; n < voiced_count; n++) out[n] = (float)(out[n] / peak);
}

/* ---- unvoiced consonants --------------------------------------------------- */

/* A biquad (RBJ cookbook), direct form I. */
typedef struct biquad {
  double b0, b1, b2, a1, a2, x1, x2, y1, y2;
} biquad;

static void biquad_init(biquad *q, int highpass, double freq_hz, double rate_hz) {
  double w = 2.0 * PI * freq_hz / rate_hz, alpha = sin(w) / (2.0 * sqrt(0.5)), c = cos(w);
  double a0 = 1.0 + alpha;
  if (highpass) {
    q->b0 = q->b2 = (1.0 + c) / 2.0 / a0;
    q->b1 = -(1.0 + c) / a0;
  } else {
    q->b0 = q->b2 = (1.0 - c) / 2.0 / a0;
    q->b1 = (1.0 - c) / a0;
  }
  q->a1 = -2.0 * c / a0;
  q->a2 = (1.0 - alpha) / a0;
  q->x1 = q->x2 = q->y1 = q->y2 = 0.0;
}

static double biquad_step(biquad *q, double x) {
  double y = q->b0 * x + q->b1 * q->x1 + q->b2 * q->x2 - q->a1 * q->y1 - q->a2 * q->y2;
  q->x2 = q->x1;
  q->x1 = x;
  q->y2 = q->y1;
  q->y1 = y;
  return y;
}

/* A noise shaper: up to 4 biquads then up to MAX_FORMANTS resonators. */
typedef struct shaper {
  biquad q[4];
  int q_count;
  resonator r[MAX_FORMANTS];
  int r_count;
} shaper;

static void shaper_add_pass(shaper *s, int highpass, double freq_hz, double rate_hz, int order) {
  /* 4th order as two Butterworth sections is close enough for a noise band. */
  for (int i = 0; i < order / 2 && s->q_count < 4; i++)
    biquad_init(&s->q[s->q_count++], highpass, freq_hz, rate_hz);
}

static void shaper_add_formants(shaper *s, const vowel *v, double widen, double rate_hz) {
  for (int i = 0; i < v->count && s->r_count < MAX_FORMANTS; i++) {
    if (v->freq_hz[i] + widen * v->bandwidth_hz[i] >= 0.9 * 0.5 * rate_hz) continue;
    resonator_init(&s->r[s->r_count++], v->freq_hz[i], widen * v->bandwidth_hz[i], rate_hz);
  }
}

static double shaper_step(shaper *s, double x) {
  for (int i = 0; i < s->q_count; i++) x = biquad_step(&s->q[i], x);
  for (int i = 0; i < s->r_count; i++) x = resonator_step(&s->r[i], x);
  return x;
}

/* The noise colour of a consonant kind (stops: of the burst). */
static void shaper_for(shaper *s, consonant_kind kind, const vowel *v, double rate_hz) {
  memset(s, 0, sizeof *s);
  const double nyquist = 0.5 * rate_hz;
  double upper;
  switch (kind) {
  case KIND_SH:
    shaper_add_pass(s, 1, 1500.0, rate_hz, 4);
    if (5000.0 < 0.9 * nyquist) shaper_add_pass(s, 0, 5000.0, rate_hz, 4);
    break;
  case KIND_S:
    shaper_add_pass(s, 1, 4000.0, rate_hz, 4);
    upper = 9000.0;
    if (upper < 0.8 * nyquist) shaper_add_pass(s, 0, upper, rate_hz, 4);
    break;
  case KIND_F:
    shaper_add_pass(s, 1, 400.0, rate_hz, 2);
    break;
  case KIND_H:
    shaper_add_pass(s, 1, 300.0, rate_hz, 2);
    shaper_add_formants(s, v, 2.0, rate_hz);
    break;
  case KIND_T: /* alveolar: high, diffuse */
    shaper_add_pass(s, 1, 3000.0, rate_hz, 2);
    break;
  case KIND_P: /* labial: low, diffuse */
    shaper_add_pass(s, 0, 1500.0, rate_hz, 2);
    break;
  case KIND_K: /* velar: compact, mid */
    shaper_add_pass(s, 1, 1200.0, rate_hz, 2);
    if (3000.0 < 0.9 * nyquist) shaper_add_pass(s, 0, 3000.0, rate_hz, 2);
    break;
  }
}

/* Fills out[0 .. count) with shaped Gaussian noise of unit RMS (measured
 * after a 20 ms settling run that is thrown away). */
static void shaped_noise(shaper *s, uint64_t *state, double rate_hz, float *out, size_t count) {
  size_t settle = (size_t)llround(0.02 * rate_hz);
  for (size_t n = 0; n < settle; n++) shaper_step(s, gaussian(state));
  double power = 0.0;
  for (size_t n = 0; n < count; n++) {
    double x = shaper_step(s, gaussian(state));
    out[n] = (float)x;
    power += x * x;
  }
  double rms = count > 0 ? sqrt(power / (double)count) : 0.0;
  if (rms > 0.0)
    for (size_t n = 0; n < count; n++) out[n] = (float)(out[n] / rms);
}

/* Raised-cosine fade in over `in` and out over `out_s` seconds at position t
 * of a segment of `width` seconds. */
static double fade(double t, double width, double in, double out_s) {
  double e = 1.0;
  if (in > 0.0 && t < in) e *= 0.5 * (1.0 - cos(PI * t / in));
  if (out_s > 0.0 && t > width - out_s) e *= 0.5 * (1.0 - cos(PI * (width - t) / out_s));
  return e;
}

/* Adds the --fricative consonants to the file's samples; voice_rms is the
 * RMS of the voice (gaps left out). Each consonant draws its noise from its
 * own stream, derived from --seed and its index (the --noise-snr-db stream
 * is untouched). */
static void add_fricatives(const options *o, float *samples, size_t total, double voice_rms) {
  const double rate = o->rate_hz, fade_s = 0.015;
  const vowel *v = find_vowel(o->vowel);
  for (int i = 0; i < o->fricative_count; i++) {
    const fricative *f = &o->fricatives[i];
    long first = (long)llround((o->pad_before_s + f->start_s) * rate);
    long last = (long)llround((o->pad_before_s + f->start_s + f->width_s) * rate);
    if (first < 0) first = 0;
    if (last > (long)total) last = (long)total;
    if (last <= first) continue;
    size_t count = (size_t)(last - first);
    float *noise = malloc(count * sizeof *noise);
    float *aspiration = malloc(count * sizeof *aspiration);
    if (!noise || !aspiration) fail("out of memory for a fricative");
    uint64_t state = o->seed ^ (UINT64_C(0xC0115E7A11F0A5ED) * (uint64_t)(i + 1));
    shaper s;
    shaper_for(&s, f->kind, v, rate);
    shaped_noise(&s, &state, rate, noise, count);
    double gain = voice_rms * pow(10.0, f->level_db / 20.0);
    double burst = burst_s(f->kind);
    if (burst > 0.0) {
      /* A stop: 1 ms onset, the burst decays exponentially (to -20 dB at
       * its end), then aspiration 10 dB below the burst fades in over 5 ms
       * and out over 15 ms. */
      shaper_for(&s, KIND_H, v, rate);
      shaped_noise(&s, &state, rate, aspiration, count);
      double asp_gain = gain * pow(10.0, -10.0 / 20.0);
      double tau = burst / log(10.0);
      for (size_t n = 0; n < count; n++) {
        double t = (double)n / rate;
        double x = 0.0;
        if (t < burst + 0.005)
          x += noise[n] * fade(t, burst + 0.005, 0.001, 0.005) * exp(-t / tau) * gain;
        if (t >= burst)
          x += aspiration[n] * fade(t - burst, f->width_s - burst, 0.005, fade_s) * asp_gain;
        samples[first + (long)n] = (float)(samples[first + (long)n] + x);
      }
    } else {
      double ramp = fade_s < f->width_s / 3.0 ? fade_s : f->width_s / 3.0;
      for (size_t n = 0; n < count; n++) {
        double t = (double)n / rate;
        samples[first + (long)n] =
            (float)(samples[first + (long)n] + noise[n] * gain * fade(t, f->width_s, ramp, ramp));
      }
    }
    free(noise);
    free(aspiration);
  }
}

/* ---- output ------------------------------------------------------------- */

typedef struct memory_file {
  unsigned char *bytes;
  sf_count_t size, capacity, position;
} memory_file;

static sf_count_t mem_length(void *user) { return ((memory_file *)user)->size; }

static sf_count_t mem_seek(sf_count_t offset, int whence, void *user) {
  memory_file *m = user;
  sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m->position : m->size;
  if (base + offset < 0) return -1;
  m->position = base + offset;
  return m->position;
}

static sf_count_t mem_read(void *ptr, sf_count_t count, void *user) {
  memory_file *m = user;
  sf_count_t left = m->size - m->position;
  if (count > left) count = left;
  if (count <= 0) return 0;
  memcpy(ptr, m->bytes + m->position, (size_t)count);
  m->position += count;
  return count;
}

static sf_count_t mem_write(const void *ptr, sf_count_t count, void *user) {
  memory_file *m = user;
  sf_count_t end = m->position + count;
  if (end > m->capacity) {
    sf_count_t capacity = m->capacity ? m->capacity : 65536;
    while (capacity < end) capacity *= 2;
    unsigned char *bigger = realloc(m->bytes, (size_t)capacity);
    if (!bigger) return 0;
    m->bytes = bigger;
    m->capacity = capacity;
  }
  if (m->position > m->size) memset(m->bytes + m->size, 0, (size_t)(m->position - m->size));
  memcpy(m->bytes + m->position, ptr, (size_t)count);
  m->position = end;
  if (end > m->size) m->size = end;
  return count;
}

static sf_count_t mem_tell(void *user) { return ((memory_file *)user)->position; }

static const char *extension_of(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *dot = strrchr(path, '.');
  if (!dot || (slash && dot < slash)) return "";
  return dot + 1;
}

static int equals_ignoring_case(const char *a, const char *b) {
  for (; *a && *b; a++, b++) {
    char x = *a >= 'A' && *a <= 'Z' ? (char)(*a - 'A' + 'a') : *a;
    char y = *b >= 'A' && *b <= 'Z' ? (char)(*b - 'A' + 'a') : *b;
    if (x != y) return 0;
  }
  return *a == *b;
}

static int choose_format(const options *o) {
  const char *name = o->format_name ? o->format_name : extension_of(o->out_path);
  int major;
  if (equals_ignoring_case(name, "wav"))
    major = SF_FORMAT_WAV;
  else if (equals_ignoring_case(name, "flac"))
    major = SF_FORMAT_FLAC;
  else if (equals_ignoring_case(name, "aiff") || equals_ignoring_case(name, "aif"))
    major = SF_FORMAT_AIFF;
  else if (equals_ignoring_case(name, "au"))
    major = SF_FORMAT_AU;
  else if (equals_ignoring_case(name, "ogg") || equals_ignoring_case(name, "oga"))
    major = SF_FORMAT_OGG;
  else if (o->format_name)
    fail("--format: expected wav, flac, aiff, au or ogg, got '%s'", o->format_name);
  else if (!strcmp(o->out_path, "-"))
    fail("writing to standard output needs --format");
  else
    fail("%s: cannot tell the format from the extension (use .wav, .flac, .aiff, .au, "
         ".ogg or --format)", o->out_path);
  if (major == SF_FORMAT_OGG) {
    if (strcmp(o->sample_format, "pcm16") != 0)
      fail("--sample-format: ogg is always Vorbis");
    return SF_FORMAT_OGG | SF_FORMAT_VORBIS;
  }
  int sub;
  if (!strcmp(o->sample_format, "pcm16"))
    sub = SF_FORMAT_PCM_16;
  else if (!strcmp(o->sample_format, "pcm24"))
    sub = SF_FORMAT_PCM_24;
  else if (!strcmp(o->sample_format, "float"))
    sub = SF_FORMAT_FLOAT;
  else
    fail("--sample-format: expected pcm16, pcm24 or float, got '%s'", o->sample_format);
  if (major == SF_FORMAT_FLAC && sub == SF_FORMAT_FLOAT)
    fail("--sample-format: FLAC cannot hold float samples");
  return major | sub;
}

static void write_audio(const options *o, const float *samples, size_t count) {
  SF_INFO info;
  memset(&info, 0, sizeof info);
  info.samplerate = (int)o->rate_hz;
  info.channels = 1;
  info.format = choose_format(o);
  if (!sf_format_check(&info))
    fail("%s: libsndfile cannot write this format at %d Hz", o->out_path, info.samplerate);
  memory_file memory = {NULL, 0, 0, 0};
  SF_VIRTUAL_IO io = {mem_length, mem_seek, mem_read, mem_write, mem_tell};
  SNDFILE *file = sf_open_virtual(&io, SFM_WRITE, &info, &memory);
  if (!file) fail("%s: cannot start the sound file: %s", o->out_path, sf_strerror(NULL));
  /* Clip instead of wrapping if a float ever rounds past full scale. */
  sf_command(file, SFC_SET_CLIPPING, NULL, SF_TRUE);
  if (sf_writef_float(file, samples, (sf_count_t)count) != (sf_count_t)count) {
    char reason[256];
    snprintf(reason, sizeof reason, "%s", sf_strerror(file));
    sf_close(file);
    fail("%s: cannot encode the samples: %s", o->out_path, reason);
  }
  if (sf_close(file) != 0) fail("%s: cannot finish the sound file", o->out_path);

  int to_stdout = !strcmp(o->out_path, "-");
  FILE *stream = to_stdout ? stdout : fopen(o->out_path, "wb");
  if (!stream) fail("%s: cannot open for writing: %s", o->out_path, strerror(errno));
  size_t written = fwrite(memory.bytes, 1, (size_t)memory.size, stream);
  int close_failed = to_stdout ? fflush(stream) != 0 : fclose(stream) != 0;
  free(memory.bytes);
  if (written != (size_t)memory.size || close_failed) {
    if (!to_stdout) remove(o->out_path);
    fail("%s: cannot write: %s", o->out_path, strerror(errno));
  }
}

static void write_truth(const options *o, double total_s) {
  FILE *stream = fopen(o->f0_out_path, "w");
  if (!stream) fail("%s: cannot open for writing: %s", o->f0_out_path, strerror(errno));
  fputs("time_s,f0_hz\n", stream);
  const double voice_start = o->pad_before_s, voice_end = o->pad_before_s + o->duration_s;
  /* Frame i at i * 10 ms, as long as it lies inside the file. */
  for (long i = 0;; i++) {
    double t = (double)i * TRUTH_STEP_S;
    if (t > total_s + 1e-9) break;
    double f0 = 0.0;
    if (t >= voice_start - 1e-9 && t <= voice_end + 1e-9) {
      double local = t - voice_start;
      if (local < 0.0) local = 0.0;
      if (local > o->duration_s) local = o->duration_s;
      f0 = in_gap(o, local) ? 0.0 : f0_at(o, local);
    }
    fprintf(stream, "%.2f,%.4f\n", t, f0);
  }
  if (fclose(stream) != 0) fail("%s: cannot write: %s", o->f0_out_path, strerror(errno));
}

int main(int argc, char **argv) {
  options o;
  parse_options(argc, argv, &o);
  const double rate = o.rate_hz;
  /* Boundaries rounded once each, so that the lengths add up exactly. */
  const size_t before = (size_t)llround(o.pad_before_s * rate);
  const size_t voiced = (size_t)llround((o.pad_before_s + o.duration_s) * rate) - before;
  const size_t total =
      (size_t)llround((o.pad_before_s + o.duration_s + o.pad_after_s) * rate);
  if (voiced < 2) fail("--duration is shorter than two samples");

  /* The F0 must stay inside (0, Nyquist) everywhere. */
  double f0_max = 0.0, f0_min = INFINITY;
  for (size_t n = 0; n <= voiced; n++) {
    double f0 = f0_at(&o, (double)n / rate);
    if (f0 > f0_max) f0_max = f0;
    if (f0 < f0_min) f0_min = f0;
  }
  if (!(f0_max < 0.45 * rate))
    fail("the F0 reaches %.1f Hz, above 0.45 x the sample rate (%g Hz)", f0_max, rate);
  if (!(f0_min >= 1.0)) fail("the F0 falls to %.3f Hz, below 1 Hz", f0_min);

  float *samples = calloc(total, sizeof *samples);
  if (!samples) fail("out of memory for %zu samples", total);
  synthesise_voice(&o, samples + before, voiced);

  double voice_power = 0.0;
  size_t power_count = 0;
  for (size_t n = 0; n < voiced; n++) {
    samples[before + n] = (float)(samples[before + n] * o.peak);
    if (o.gap_count > 0 && in_gap(&o, (double)n / rate)) continue;
    voice_power += (double)samples[before + n] * samples[before + n];
    power_count++;
  }
  voice_power /= (double)power_count;

  if (o.fricative_count > 0) add_fricatives(&o, samples, total, sqrt(voice_power));

  if (o.has_noise) {
    uint64_t state = o.seed;
    double sigma = sqrt(voice_power / pow(10.0, o.noise_snr_db / 10.0));
    double peak = 0.0;
    for (size_t n = 0; n < total; n++) {
      samples[n] = (float)(samples[n] + sigma * gaussian(&state));
      if (fabs(samples[n]) > peak) peak = fabs(samples[n]);
    }
    /* Keep the mix inside full scale (the SNR does not change). */
    if (peak > 0.999)
      for (size_t n = 0; n < total; n++) samples[n] = (float)(samples[n] * 0.999 / peak);
  } else if (o.fricative_count > 0) {
    double peak = 0.0;
    for (size_t n = 0; n < total; n++)
      if (fabs(samples[n]) > peak) peak = fabs(samples[n]);
    if (peak > 0.999)
      for (size_t n = 0; n < total; n++) samples[n] = (float)(samples[n] * 0.999 / peak);
  }

  write_audio(&o, samples, total);
  free(samples);
  if (o.f0_out_path) write_truth(&o, (double)total / rate);
  free(o.f0_table_time_s);
  free(o.f0_table_hz);
  return 0;
}
