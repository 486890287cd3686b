/* intomo's command line: one fit through the library's pipeline, and what
 * is said about it (fit.h). */
#define _XOPEN_SOURCE 700
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "fit.h"

const char *cli_input_name(const cli_options *o) {
  return !o->input ? "record" : strcmp(o->input, "-") == 0 ? "standard input" : o->input;
}

/* The paths o writes: -o, --csv, --report, --plot, --html. */
static void output_paths(const cli_options *o, const char *paths[5]) {
  const intomo_pipeline_outputs *out = &o->run.outputs;
  const char *all[5] = {o->output, out->csv_path, out->report_path, out->plot_path,
                        out->html_path};
  memcpy(paths, all, sizeof all);
}

cli_printer cli_printer_for(const cli_options *o) {
  cli_printer printer = {stdout, cli_terminal_columns(), o->quiet};
  const char *paths[5];
  output_paths(o, paths);
  for (int i = 0; i < 5; i++) {
    intomo_output_kind kind;
    if (paths[i] && intomo_output_check(paths[i], &kind, NULL) == INTOMO_OK &&
        kind == INTOMO_OUTPUT_STDOUT) {
      printer.stream = stderr;
      printer.columns = 0;
    }
  }
  return printer;
}

/* --- checks before any work ----------------------------------------------- */

/* Refuses an output that is the input file itself. */
static int same_file(const char *a, const char *b) {
  struct stat sa, sb;
  if (!a || !b || strcmp(a, "-") == 0) return 0;
  return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

/* Two output paths name one file: equal strings, one existing file, or (for
 * files not there yet) the same name in the same directory. */
static int same_path(const char *a, const char *b) {
  if (strcmp(a, b) == 0 || same_file(a, b)) return 1;
  const char *a_name = strrchr(a, '/'), *b_name = strrchr(b, '/');
  a_name = a_name ? a_name + 1 : a;
  b_name = b_name ? b_name + 1 : b;
  if (strcmp(a_name, b_name) != 0) return 0;
  char a_dir[4096], b_dir[4096];
  /* Each directory with its trailing slash ("/" for the root), or "." */
  snprintf(a_dir, sizeof a_dir, "%.*s", a_name == a ? 1 : (int)(a_name - a), a_name == a ? "." : a);
  snprintf(b_dir, sizeof b_dir, "%.*s", b_name == b ? 1 : (int)(b_name - b), b_name == b ? "." : b);
  return same_file(a_dir, b_dir);
}

/* What each output is, and whether it may be standard output. */
static int check_output_kinds(const cli_options *o, const char *const outputs[6],
                              const char *const names[6]) {
  int to_stdout = 0;
  const int fit = strcmp(o->command, "fit") == 0, record = strcmp(o->command, "record") == 0;
  for (int i = 0; i < 6; i++) {
    if (!outputs[i]) continue;
    /* A file, standard output, a device or FIFO written through, and
     * whether it can be written, before any work. */
    intomo_output_kind kind;
    intomo_error err;
    if (intomo_output_check(outputs[i], &kind, &err) != INTOMO_OK)
      return cli_fail("%s (%s)", err.message, names[i]);
    if (kind != INTOMO_OUTPUT_STDOUT) continue;
    if (i < 2 && fit)
      return cli_fail("%s: a clip is binary, or comes with a .bin beside it: not for standard "
                      "output (%s)", outputs[i], names[i]);
    if (record)
      return cli_fail("%s: intomo record talks on standard output; write %s to a file",
                      outputs[i], names[i]);
    if (strcmp(o->command, "contour") == 0 && !o->output)
      return cli_fail("%s: standard output has the contour CSV (no -o); write %s to a file",
                      outputs[i], names[i]);
    if (to_stdout++)
      return cli_fail("%s: a second output to standard output (%s); give it a file", outputs[i],
                      names[i]);
  }
  return 0;
}

int cli_check_outputs(const cli_options *o) {
  char bin_path[4096] = "";
  intomo_gltf_format format;
  intomo_error ignored;
  const size_t output_length = o->output ? strlen(o->output) : 0;
  if (strcmp(o->command, "contour") != 0 &&
      intomo_clip_format_for_path(o->output, &format, &ignored) == INTOMO_OK &&
      format == INTOMO_GLTF_TEXT && output_length < sizeof bin_path)
    snprintf(bin_path, sizeof bin_path, "%.*s.bin", (int)(output_length - strlen(".gltf")),
             o->output);
  const char *paths[5];
  output_paths(o, paths);
  const char *outputs[6] = {paths[0], bin_path[0] ? bin_path : NULL, paths[1], paths[2],
                            paths[3], paths[4]};
  const char *names[6] = {"-o", "-o (the .bin beside the .gltf)", "--csv", "--report", "--plot",
                          "--html"};
  if (check_output_kinds(o, outputs, names)) return 1;
  const char *character = o->run.body.character_path;
  for (int i = 0; i < 6; i++) {
    if (outputs[i] && same_file(o->input, outputs[i]))
      return cli_fail("%s: the output would overwrite the input %s", outputs[i], o->input);
    if (outputs[i] && same_file(character, outputs[i]))
      return cli_fail("%s: the output would overwrite the character %s", outputs[i], character);
    for (int j = 0; j < i; j++)
      if (outputs[j] && outputs[i] && same_path(outputs[i], outputs[j]))
        return cli_fail("%s: named by both %s and %s; give each output its own file", outputs[i],
                        names[j], names[i]);
  }
  return 0;
}

/* Ends in ".vrm" (any case). */
static int names_vrm(const char *path) {
  const size_t n = strlen(path);
  return n > 4 && strcasecmp(path + n - 4, ".vrm") == 0;
}

int cli_check_clip_output(const cli_options *o) {
  intomo_gltf_format format;
  intomo_error err;
  if (!o->output[0]) return cli_fail("-o: the clip's name is empty; write -o CLIP.glb");
  if (intomo_clip_format_for_path(o->output, &format, &err) != INTOMO_OK) {
    /* The name it could have: its extension, if any, made .glb. */
    const char *name = cli_base_name(o->output), *dot = strrchr(name, '.');
    const size_t stem = dot && dot != name ? (size_t)(dot - o->output) : strlen(o->output);
    return cli_fail("%s: the clip's name must end in .glb, .gltf or .vrm (for a VRM character); "
                    "for one file write -o %.*s.glb",
                    o->output, (int)stem, o->output);
  }
  if (!o->run.body.character_path && names_vrm(o->output))
    return cli_fail("%s: a .vrm clip needs a VRM character (--character HERO.vrm)", o->output);
  return 0;
}

/* The body's refusal, with the option that helps. */
static int refuse_body(const cli_options *o, intomo_pipeline_step step, const intomo_error *err) {
  if (step == INTOMO_STEP_BODY_REACH) return cli_fail("%s; give --start and --target", err->message);
  if (step == INTOMO_STEP_TARGET)
    return cli_fail("%s; move --target nearer%s", err->message,
                    o->run.body.character_path ? "" : ", or use --rig none");
  return cli_fail("%s", err->message);
}

/* The character's warning, if it has one. */
static void warn_character(const cli_options *o, const intomo_character *character) {
  if (character->warning[0] && !o->quiet)
    fprintf(stderr, "intomo: %s: warning: %s\n", cli_shown(o->run.body.character_path),
            cli_shown(character->warning));
}

int cli_load_body(cli_options *o, intomo_character *character) {
  intomo_error err;
  intomo_pipeline_step step;
  if (intomo_pipeline_body_load(&o->run, character, &step, &err) != INTOMO_OK)
    return refuse_body(o, step, &err);
  warn_character(o, character);
  return 0;
}

/* --- what is said after a fit --------------------------------------------- */

/* A fit whose R^2 is below this gets a note saying where the speed cannot
 * follow the voice. */
static const double LOW_FIT_R_SQUARED = 0.5;
/* An end of the voice at or above this fraction of its peak target speed
 * counts as "high" there. */
static const double HIGH_END_FRACTION = 0.5;

/* When the hand's speed follows the voice poorly, says the likeliest reason:
 * a reach at rest cannot match a voice that is high where the hand must be
 * still (the start at rest, or the end with the default rest end). */
static void print_fit_hint(const cli_printer *p, const cli_options *o,
                           const intomo_pipeline_result *run) {
  const intomo_fit_report *r = &run->report;
  if (!(r->r_squared < LOW_FIT_R_SQUARED)) return;
  const intomo_contour *contour = &run->contour;
  const double peak_m_per_s = intomo_fit_target_speed(contour, r, r->peak_target_time_s);
  const double start_fraction =
      peak_m_per_s > 0.0 ? intomo_fit_target_speed(contour, r, 0.0) / peak_m_per_s : 0.0;
  const double end_fraction =
      peak_m_per_s > 0.0 ? intomo_fit_target_speed(contour, r, r->duration_s) / peak_m_per_s : 0.0;
  const double *v0 = o->run.endpoints.start_velocity_m_per_s;
  const int starts_at_rest = v0[0] == 0.0 && v0[1] == 0.0 && v0[2] == 0.0;
  const int ends_at_rest = o->run.fit.end_condition == INTOMO_END_REST;
  const char *what = contour->feature_kind == INTOMO_FEATURE_LOUDNESS ? "level" : "pitch";
  const int high_start = starts_at_rest && start_fraction >= HIGH_END_FRACTION;
  const int high_end = ends_at_rest && end_fraction >= HIGH_END_FRACTION;
  if (high_start)
    cli_say(p, "note: the voice starts at %.0f%% of its peak %s but the hand starts at rest; "
               "voice a rise from low, or give --start-velocity",
            100.0 * start_fraction, what);
  if (high_end)
    cli_say(p, "note: the voice ends at %.0f%% of its peak %s but the hand comes to rest; "
               "voice a fall at the end, or add --free-end",
            100.0 * end_fraction, what);
  if (!high_start && !high_end)
    cli_say(p, "note: the hand's speed follows the voice loosely; --plot shows where");
}

/* A hand slower than this at its peak (m/s, for an arm of the built-in
 * figure's length; scaled with the body's arm) has had its reach spread
 * thin by a long voice; and the peak speed a brisk reach of that body has. */
static const double THIN_PEAK_M_PER_S = 0.1;
static const double BRISK_PEAK_M_PER_S = 0.5;

/* The body's size against the built-in figure's: its arm's length over
 * the default arm's. */
static double body_scale(const cli_options *o) {
  intomo_figure_options standard;
  intomo_figure_options_resolve(NULL, &standard);
  const double standard_m = standard.upper_arm_m + standard.forearm_m;
  const intomo_figure_options *figure = &o->run.body.figure;
  const double arm_m = o->run.body.loaded ? intomo_character_reach_m(o->run.body.loaded)
                                          : figure->upper_arm_m + figure->forearm_m;
  return arm_m > 0.0 && standard_m > 0.0 ? arm_m / standard_m : 1.0;
}

/* Says when a long voice spreads the reach so thin that the hand creeps,
 * and what makes it brisker. */
static void print_thin_note(const cli_printer *p, const cli_options *o,
                            const intomo_fit_report *r) {
  const double scale = body_scale(o);
  if (!(r->peak_speed_m_per_s < THIN_PEAK_M_PER_S * scale) || !(r->duration_s > 0.0)) return;
  const double *a = o->run.endpoints.start_m, *b = o->run.endpoints.target_m;
  const double distance_m = sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                                 (b[2] - a[2]) * (b[2] - a[2]));
  /* The peak speed goes as 1 / duration. */
  double brisk_s = r->duration_s * r->peak_speed_m_per_s / (BRISK_PEAK_M_PER_S * scale);
  brisk_s = brisk_s < 0.5 ? 0.5 : round(brisk_s * 10.0) / 10.0;
  cli_say(p, "note: the %.1f s voice spreads the %.2f m reach thin (the hand's peak speed is "
             "%.3f m/s); for a brisker reach trim the audio to the gesture, follow one stretch "
             "of it (--longest-stretch), or give a shorter --duration (%.1f s would make the "
             "peak about %.2g m/s)",
          r->duration_s, distance_m, r->peak_speed_m_per_s, brisk_s, BRISK_PEAK_M_PER_S * scale);
}

/* The summary lists at most this many via-points (--report has them all). */
enum { SUMMARY_MAX_VIA = 8 };

static void print_via_points(const cli_printer *p, const intomo_pipeline_result *run) {
  const double *via = run->via_time_s, lead_in_s = run->report.lead_in_s;
  const size_t via_count = run->via_count;
  if (!via_count) return;
  char times[SUMMARY_MAX_VIA * 32 + 32] = "";
  size_t used = 0;
  const size_t shown = via_count > SUMMARY_MAX_VIA ? SUMMARY_MAX_VIA - 1 : via_count;
  for (size_t i = 0; i < shown && used < sizeof times; i++)
    used += (size_t)snprintf(times + used, sizeof times - used, "%s %.3f", i ? "," : "",
                             lead_in_s + via[i]);
  if (shown == via_count) {
    cli_say(p, "via-points at%s s of motion time", times);
    return;
  }
  if (used < sizeof times)
    snprintf(times + used, sizeof times - used, ", ... %.3f", lead_in_s + via[via_count - 1]);
  cli_say(p, "%zu via-points, at%s s of motion time (--report lists them all)", via_count, times);
}

/* "wrote CLIP, TRAJ.csv, ..." */
static void print_written(const cli_printer *p, const cli_options *o) {
  const char *paths[5];
  output_paths(o, paths);
  char line[5 * (10 * 4096 + 2) + 8];
  size_t used = (size_t)snprintf(line, sizeof line, "wrote %s", cli_shown(paths[0]));
  for (int i = 1; i < 5 && used < sizeof line; i++)
    if (paths[i])
      used += (size_t)snprintf(line + used, sizeof line - used, ", %s",
                               strcmp(paths[i], "-") == 0 ? "standard output" : cli_shown(paths[i]));
  cli_say(p, "%s", line);
}

static void print_summary(const cli_printer *p, const cli_options *o, const char *input_name,
                          const intomo_pipeline_result *run, int files_listed_elsewhere) {
  const intomo_fit_report *r = &run->report;
  cli_say(p, "%s: %zu segment%s, %.2f s motion, R^2 %.3f, peak speed %.3f m/s",
          cli_shown(input_name), r->segment_count, r->segment_count == 1 ? "" : "s",
          r->duration_s, r->r_squared, r->peak_speed_m_per_s);
  print_via_points(p, run);
  if (r->lead_in_s > 0.0 || r->lead_out_s > 0.0)
    cli_say(p, "the hand moves %.2f s before the voice begins and %.2f s after it ends",
            r->lead_in_s, r->lead_out_s);
  if (o->verbose)
    cli_say(p, "R^2 %.3f, dimensionless jerk %.4g; %zu knots: %zu via-point%s, %zu shape knot%s",
            r->r_squared, r->dimensionless_jerk, r->knot_count, r->via_count,
            r->via_count == 1 ? "" : "s", r->shape_knot_count,
            r->shape_knot_count == 1 ? "" : "s");
  if (!r->converged) cli_say(p, "note: the solver stopped early (%s)", r->termination);
  if (run->single_channel >= 0)
    cli_say(p, "note: the %d channels cancel when averaged (one is phase-inverted): channel %d "
               "alone was used",
            run->channel_count, run->single_channel + 1);
  print_fit_hint(p, o, run);
  print_thin_note(p, o, r);
  if (!files_listed_elsewhere) print_written(p, o);
}

/* The failure's message, with the option that helps where one does. */
static int refuse_run(const cli_options *o, const intomo_pipeline_result *run,
                      intomo_status status, const intomo_error *err) {
  if (run->failed_step == INTOMO_STEP_ANALYSE && status == INTOMO_ERR_NO_VOICE &&
      strstr(err->message, "no voiced sound")) {
    intomo_contour_options used;
    intomo_contour_options_resolve(&o->run.contour, &used);
    return cli_fail("%s; hum or say a vowel for a second, with a pitch from %g to %g Hz "
                    "(--f0-min, --f0-max)",
                    err->message, used.f0_min_hz, used.f0_max_hz);
  }
  if (run->failed_step == INTOMO_STEP_CLIP && status == INTOMO_ERR_OUT_OF_REACH)
    return cli_fail(o->run.body.character_path
                        ? "%s; move --start/--target closer to the character's shoulder"
                        : "%s; move --start/--target or --shoulder, lengthen "
                          "--upper-arm/--forearm, or use --rig none",
                    err->message);
  return cli_fail("%s", err->message);
}

/* What is said after a run (status, err: its end), and what a take's
 * comparison needs into result (may be NULL); frees run. */
static int finish_run(const cli_options *o, const intomo_pipeline_options *run_options,
                      intomo_pipeline_result *run, intomo_status status, const intomo_error *err,
                      double started_s, int files_listed_elsewhere, cli_fit_result *result) {
  int rc = status == INTOMO_OK ? 0 : refuse_run(o, run, status, err);
  if (rc == 0 && result) {
    const intomo_fit_report *r = &run->report;
    result->r_squared = r->r_squared;
    result->segment_count = r->segment_count;
    result->duration_s = r->duration_s;
    result->peak_count = r->segment_count < CLI_MAX_PEAKS ? r->segment_count : CLI_MAX_PEAKS;
    for (size_t i = 0; i < result->peak_count; i++)
      result->peak_time_s[i] = r->segments[i].peak_target_time_s;
    result->seconds_after_audio = cli_now_s() - started_s - run->decode_s;
  }
  const cli_printer printer = cli_printer_for(o);
  if (rc == 0)
    print_summary(&printer, o, run_options->input_name ? run_options->input_name : "input", run,
                  files_listed_elsewhere);
  if (rc == 0 && o->verbose && !o->quiet)
    fprintf(printer.stream,
            "stages: decode %.1f ms, analyse %.1f ms, segment %.1f ms, fit %.1f ms (Ceres %.1f "
            "ms, %d iterations), export %.1f ms\n",
            1e3 * run->decode_s, 1e3 * run->analyse_s, 1e3 * run->segment_s, 1e3 * run->fit_s,
            1e3 * run->report.solve_time_s, run->report.iterations, 1e3 * run->outputs_s);
  intomo_pipeline_result_destroy(run);
  return rc;
}

int cli_fit(const cli_options *o, const intomo_pipeline_options *run_options,
            const intomo_audio *audio, int files_listed_elsewhere, cli_fit_result *result) {
  const double started_s = cli_now_s();
  intomo_pipeline_result run = {0};
  intomo_error err;
  const intomo_status status =
      audio ? intomo_pipeline_run(audio, run_options, &run, &err)
            : intomo_pipeline_run_file(o->input, run_options, &run, &err);
  return finish_run(o, run_options, &run, status, &err, started_s, files_listed_elsewhere,
                    result);
}

int cli_fit_loading_body(cli_options *o, intomo_character *character) {
  const double started_s = cli_now_s();
  intomo_pipeline_result run = {0};
  intomo_error err;
  const intomo_status status =
      intomo_pipeline_load_and_run_file(o->input, &o->run, character, &run, &err);
  const intomo_pipeline_step step = run.failed_step;
  if (step == INTOMO_STEP_BODY || step == INTOMO_STEP_BODY_REACH || step == INTOMO_STEP_TARGET) {
    intomo_pipeline_result_destroy(&run);
    return refuse_body(o, step, &err);
  }
  if (o->run.body.loaded) warn_character(o, character);
  return finish_run(o, &o->run, &run, status, &err, started_s, 0, NULL);
}
