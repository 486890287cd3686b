/* intomo — the command-line front end over the public C API. */
#define _XOPEN_SOURCE 700
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "intomo/intomo.h"

static const char USAGE[] =
    "usage: intomo fit INPUT -o CLIP.glb|CLIP.gltf [options]\n"
    "       intomo contour INPUT [-o CONTOUR.csv] [analysis options]\n"
    "       intomo --help | --version\n"
    "\n"
    "Turns a voiced intonation (a hum or an onomatopoeia whose pitch rises and\n"
    "falls) into a hand's reaching motion whose speed follows the pitch, and\n"
    "writes it as a glTF 2.0 animation clip. INPUT is any audio file libsndfile\n"
    "reads (WAV, FLAC, Ogg, AIFF, ...) or - for standard input.\n"
    "\n"
    "fit options:\n"
    "  -o, --output CLIP      the clip: .glb (one file) or .gltf (+ CLIP.bin beside it)\n"
    "  --csv TRAJ.csv         the sampled motion, one row per key:\n"
    "                         time_s,audio_time_s,x,y,z,vx,vy,vz,speed,target_speed\n"
    "  --start X,Y,Z          where the hand starts, metres (default -0.2,0.76,0.25)\n"
    "  --target X,Y,Z         the cup the hand reaches, metres (default -0.2,0.82,0.55)\n"
    "  --start-velocity X,Y,Z hand velocity at the start, m/s (default 0,0,0)\n"
    "  --free-end             leave the end velocity free (the paper's formulation);\n"
    "                         default: the hand comes to rest at the target\n"
    "  --duration S           motion duration in seconds (default: the voiced part's)\n"
    "  --fps N                animation keys per second, 1..1000 (default 60)\n"
    "  --jerk-weight W        smoothness: each segment's jerk integral is weighted\n"
    "                         by W * h^4, h the segment's duration (default 1e-5)\n"
    "  -q, --quiet            print nothing but errors\n"
    "\n"
    "analysis options (fit and contour):\n"
    "  --feature pitch|loudness  what drives the speed (default pitch: semitones\n"
    "                         above the voice's low pitch)\n"
    "  --f0-min HZ, --f0-max HZ  pitch search range (default 60 .. 800)\n"
    "  --hop S                frame hop in seconds (default 0.01)\n"
    "\n"
    "contour writes time_s,f0_hz,voiced_prob,loudness_db,feature per frame\n"
    "(f0_hz 0 where unvoiced) to CONTOUR.csv or standard output.\n"
    "\n"
    "Coordinates: metres, +Y up, right-handed, the character faces +Z; the\n"
    "default start and target are a seated adult's right hand on a table\n"
    "reaching for a cup 30 cm ahead. Exit status 0 on success; otherwise 1 and\n"
    "one line on standard error, and no output file is written or changed.\n";

typedef struct cli_options {
  const char *command;
  const char *input;
  const char *output;
  const char *csv;
  int quiet;
  intomo_fit_endpoints endpoints;
  intomo_fit_options fit;
  intomo_contour_options contour;
  double fps;
} cli_options;

static int fail(const char *format, const char *a, const char *b) {
  fprintf(stderr, "intomo: ");
  fprintf(stderr, format, a, b);
  fputc('\n', stderr);
  return 1;
}

static int parse_number(const char *text, double *out) {
  if (!text || !*text) return 0;
  char *end = NULL;
  errno = 0;
  double value = strtod(text, &end);
  if (errno != 0 || *end != '\0' || !isfinite(value)) return 0;
  *out = value;
  return 1;
}

static int parse_vector(const char *text, double out[3]) {
  char buffer[256];
  if (!text || strlen(text) >= sizeof buffer) return 0;
  strcpy(buffer, text);
  char *parts[3];
  char *cursor = buffer;
  for (int i = 0; i < 3; i++) {
    parts[i] = cursor;
    char *comma = strchr(cursor, ',');
    if (i < 2) {
      if (!comma) return 0;
      *comma = '\0';
      cursor = comma + 1;
    } else if (comma) {
      return 0;
    }
  }
  for (int i = 0; i < 3; i++)
    if (!parse_number(parts[i], &out[i])) return 0;
  return 1;
}

static int is_value_option(const char *arg) {
  static const char *const names[] = {"-o", "--output", "--csv", "--start", "--target",
                                      "--start-velocity", "--feature", "--duration", "--fps",
                                      "--jerk-weight", "--f0-min", "--f0-max", "--hop"};
  for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
    if (strcmp(arg, names[i]) == 0) return 1;
  return 0;
}

/* Parses argv into o. Returns 0 on success, 1 after printing an error. */
static int parse_arguments(int argc, char **argv, cli_options *o) {
  memset(o, 0, sizeof *o);
  intomo_fit_endpoints_default(&o->endpoints);
  o->command = argv[1];
  for (int i = 2; i < argc; i++) {
    const char *arg = argv[i];
    const char *value = i + 1 < argc ? argv[i + 1] : NULL;
    int takes_value = 1;
    double number = 0.0;
    if (arg[0] != '-' || strcmp(arg, "-") == 0) {
      if (o->input) return fail("%s: unexpected argument (the input is %s)", arg, o->input);
      o->input = arg;
      continue;
    }
    if (strcmp(arg, "-q") == 0 || strcmp(arg, "--quiet") == 0) {
      o->quiet = 1;
      takes_value = 0;
    } else if (strcmp(arg, "--free-end") == 0) {
      o->fit.end_condition = INTOMO_END_FREE;
      takes_value = 0;
    } else if (!is_value_option(arg)) {
      return fail("%s: unknown option (see intomo --help)%s", arg, "");
    } else if (!value) {
      return fail("%s needs a value%s", arg, "");
    } else if (strcmp(arg, "-o") == 0 || strcmp(arg, "--output") == 0) {
      o->output = value;
    } else if (strcmp(arg, "--csv") == 0) {
      o->csv = value;
    } else if (strcmp(arg, "--start") == 0) {
      if (!parse_vector(value, o->endpoints.start_m))
        return fail("--start %s: not three numbers X,Y,Z%s", value, "");
    } else if (strcmp(arg, "--target") == 0) {
      if (!parse_vector(value, o->endpoints.target_m))
        return fail("--target %s: not three numbers X,Y,Z%s", value, "");
    } else if (strcmp(arg, "--start-velocity") == 0) {
      if (!parse_vector(value, o->endpoints.start_velocity_m_per_s))
        return fail("--start-velocity %s: not three numbers X,Y,Z%s", value, "");
    } else if (strcmp(arg, "--feature") == 0) {
      if (strcmp(value, "pitch") == 0) o->contour.feature = INTOMO_FEATURE_PITCH;
      else if (strcmp(value, "loudness") == 0) o->contour.feature = INTOMO_FEATURE_LOUDNESS;
      else return fail("--feature %s: expected pitch or loudness%s", value, "");
    } else if (!parse_number(value, &number)) {
      return fail("%s %s: not a number", arg, value);
    } else if (strcmp(arg, "--duration") == 0) {
      if (!(number > 0.0)) return fail("--duration %s: must be greater than 0%s", value, "");
      o->fit.duration_s = number;
    } else if (strcmp(arg, "--fps") == 0) {
      if (!(number >= 1.0 && number <= 1000.0))
        return fail("--fps %s: must be between 1 and 1000%s", value, "");
      o->fps = number;
    } else if (strcmp(arg, "--jerk-weight") == 0) {
      if (!(number > 0.0)) return fail("--jerk-weight %s: must be greater than 0%s", value, "");
      o->fit.jerk_weight = number;
    } else if (strcmp(arg, "--f0-min") == 0) {
      if (!(number > 0.0)) return fail("--f0-min %s: must be greater than 0%s", value, "");
      o->contour.f0_min_hz = number;
    } else if (strcmp(arg, "--f0-max") == 0) {
      if (!(number > 0.0)) return fail("--f0-max %s: must be greater than 0%s", value, "");
      o->contour.f0_max_hz = number;
    } else if (strcmp(arg, "--hop") == 0) {
      if (!(number > 0.0)) return fail("--hop %s: must be greater than 0%s", value, "");
      o->contour.hop_s = number;
    } else {
      return fail("%s: unknown option (see intomo --help)%s", arg, "");
    }
    if (takes_value) i++;
  }
  if (!o->input) return fail("%s: no INPUT given (a path, or - for standard input)%s",
                             o->command, "");
  return 0;
}

/* Refuses an output that is the input file itself. */
static int same_file(const char *a, const char *b) {
  struct stat sa, sb;
  if (!a || !b || strcmp(a, "-") == 0) return 0;
  return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

static int check_outputs(const cli_options *o) {
  const char *outputs[2] = {o->output, o->csv};
  for (int i = 0; i < 2; i++) {
    if (outputs[i] && same_file(o->input, outputs[i]))
      return fail("%s: the output would overwrite the input %s", outputs[i], o->input);
  }
  return 0;
}

static int load_contour(const cli_options *o, intomo_contour *contour, double *audio_s) {
  intomo_error err;
  intomo_audio audio;
  if (intomo_audio_decode_file(o->input, &audio, &err) != INTOMO_OK)
    return fail("%s%s", err.message, "");
  *audio_s = (double)audio.frame_count / audio.sample_rate_hz;
  const char *name = strcmp(o->input, "-") == 0 ? "standard input" : o->input;
  intomo_status status = intomo_contour_analyse(&audio, &o->contour, name, contour, &err);
  intomo_audio_destroy(&audio);
  if (status != INTOMO_OK) return fail("%s%s", err.message, "");
  return 0;
}

static int run_contour(const cli_options *o) {
  if (check_outputs(o)) return 1;
  intomo_contour contour;
  double audio_s = 0.0;
  if (load_contour(o, &contour, &audio_s)) return 1;
  FILE *text = NULL;
  char *data = NULL;
  size_t size = 0;
  text = open_memstream(&data, &size);
  if (!text) {
    intomo_contour_destroy(&contour);
    return fail("%s: out of memory%s", o->input, "");
  }
  fprintf(text, "time_s,f0_hz,voiced_prob,loudness_db,feature\n");
  for (size_t i = 0; i < contour.frame_count; i++)
    fprintf(text, "%.6f,%.4f,%.4f,%.3f,%.6f\n", contour.time_s[i], contour.f0_hz[i],
            contour.voiced_prob[i], contour.loudness_db[i], contour.feature[i]);
  fclose(text);
  intomo_contour_destroy(&contour);
  int rc = 0;
  if (o->output) {
    intomo_bytes bytes = {(unsigned char *)data, size};
    intomo_error err;
    if (intomo_files_write_atomic(1, &o->output, &bytes, &err) != INTOMO_OK)
      rc = fail("%s%s", err.message, "");
  } else if (fwrite(data, 1, size, stdout) != size || fflush(stdout) != 0) {
    rc = fail("standard output: %s%s", strerror(errno), "");
  }
  free(data);
  return rc;
}

static int run_fit(const cli_options *o) {
  if (!o->output) return fail("fit %s: no clip named: add -o CLIP.glb or -o CLIP.gltf%s",
                              o->input, "");
  if (check_outputs(o)) return 1;
  intomo_contour contour;
  double audio_s = 0.0;
  if (load_contour(o, &contour, &audio_s)) return 1;
  const char *name = strcmp(o->input, "-") == 0 ? "standard input" : o->input;
  intomo_error err;
  intomo_trajectory trajectory;
  intomo_fit_report report;
  int rc = 0;
  if (intomo_fit(&contour, &o->endpoints, NULL, 0, &o->fit, &trajectory, &report, &err) !=
      INTOMO_OK) {
    intomo_contour_destroy(&contour);
    return fail("%s: %s", name, err.message);
  }
  intomo_output_set outputs = {0};
  intomo_clip_options clip = {o->fps, name};
  if (intomo_export_gltf_add(&outputs, o->output, &trajectory, &o->endpoints, &report, &clip,
                             &err) != INTOMO_OK)
    rc = fail("%s%s", err.message, "");
  if (rc == 0 && o->csv) {
    intomo_bytes csv;
    if (intomo_export_csv_memory(&trajectory, &contour, &report, o->fps, &csv, &err) !=
            INTOMO_OK ||
        intomo_output_set_add(&outputs, o->csv, &csv, &err) != INTOMO_OK)
      rc = fail("%s: %s", o->csv, err.message);
  }
  if (rc == 0 && intomo_output_set_commit(&outputs, &err) != INTOMO_OK)
    rc = fail("%s%s", err.message, "");
  intomo_output_set_destroy(&outputs);
  if (rc == 0 && !o->quiet) {
    printf("%s: %zu segment%s, %.2f s motion, R^2 %.3f, peak speed %.3f m/s\n", name,
           report.segment_count, report.segment_count == 1 ? "" : "s", report.duration_s,
           report.r_squared, report.peak_speed_m_per_s);
    printf("wrote %s%s%s\n", o->output, o->csv ? " and " : "", o->csv ? o->csv : "");
  }
  intomo_trajectory_destroy(&trajectory);
  intomo_contour_destroy(&contour);
  (void)audio_s;
  return rc;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fputs(USAGE, stderr);
    return 1;
  }
  if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
      strcmp(argv[1], "help") == 0) {
    fputs(USAGE, stdout);
    return 0;
  }
  if (strcmp(argv[1], "--version") == 0) {
    printf("intomo %s\n", intomo_version());
    return 0;
  }
  for (int i = 2; i < argc; i++) {
    if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
      fputs(USAGE, stdout);
      return 0;
    }
  }
  if (strcmp(argv[1], "fit") != 0 && strcmp(argv[1], "contour") != 0)
    return fail("%s: unknown command (expected fit or contour; see intomo --help)%s", argv[1],
                "");
  cli_options options;
  if (parse_arguments(argc, argv, &options)) return 1;
  return strcmp(options.command, "fit") == 0 ? run_fit(&options) : run_contour(&options);
}
