/* intomo — the pipeline (include/intomo/pipeline/pipeline.h): analyse, segment, via
 * times, fit, outputs, each step one call into its module. */
#define _POSIX_C_SOURCE 200809L
#include "intomo/pipeline/pipeline.h"

#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "core/parallel.h"
#include "intomo/outputs/csv.h"
#include "intomo/outputs/output.h"
#include "intomo/outputs/plot.h"
#include "intomo/outputs/report.h"

/* The reach sphere is widened to the farther of the two endpoints by this
 * factor when the trunk helps the arm reach them (the shoulder comes
 * forward). */
static const double REACH_MARGIN = 1.02;

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static const char *input_name(const intomo_pipeline_options *o) {
  return o->input_name ? o->input_name : "input";
}

/* Sets err to "name: message of err" (the name of the input or output the
 * failure concerns) and returns status. */
static intomo_status named(intomo_error *err, intomo_status status, const char *name) {
  if (err) {
    const intomo_error said = *err;
    intomo_error_set(err, status, "%s: %s", name, said.message);
  }
  return status;
}

const char *intomo_pipeline_step_name(intomo_pipeline_step step) {
  static const char *const names[] = {"none",    "body",    "body reach", "target", "decode",
                                      "analyse", "segment", "fit",        "clip",   "CSV",
                                      "plot",    "report",  "preview",    "write"};
  const size_t i = (size_t)step;
  return i < sizeof names / sizeof names[0] ? names[i] : "unknown";
}

void intomo_pipeline_options_default(intomo_pipeline_options *options) {
  memset(options, 0, sizeof *options);
  intomo_fit_endpoints_default(&options->endpoints);
  intomo_figure_options_resolve(NULL, &options->body.figure);
}

/* --- the body ------------------------------------------------------------- */

/* Ends in ".vrm" (any case). */
static int names_vrm(const char *path) {
  const size_t n = path ? strlen(path) : 0;
  return n > 4 && strcasecmp(path + n - 4, ".vrm") == 0;
}

/* Loads the character and checks it against the outputs and the reach. */
static intomo_status load_character(intomo_pipeline_options *o, intomo_character *character,
                                    intomo_pipeline_step *step, intomo_error *err) {
  const char *path = o->body.character_path;
  *step = INTOMO_STEP_BODY;
  intomo_status status = intomo_character_load(path, &o->body.character, character, err);
  if (status != INTOMO_OK) return status;
  const int vrm = character->format == INTOMO_CHARACTER_VRM0 ||
                  character->format == INTOMO_CHARACTER_VRM1;
  if (names_vrm(o->outputs.clip_path) && !vrm)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: a .vrm clip needs a VRM character (%s is plain glTF); write .glb "
                            "or .gltf", o->outputs.clip_path, path);
  if (o->outputs.html_path && (status = intomo_preview_check_character(character, err)) != INTOMO_OK)
    return named(err, status, path);
  intomo_fit_endpoints reach;
  intomo_pose_default_reach(character, &reach);
  if (!o->start_given) memcpy(o->endpoints.start_m, reach.start_m, sizeof reach.start_m);
  if (!o->target_given) memcpy(o->endpoints.target_m, reach.target_m, sizeof reach.target_m);
  /* A reach the fit cannot take, made from the character's arm: the
   * character is to blame (its size), not the voice, and before any work. */
  if ((!o->start_given || !o->target_given) &&
      intomo_fit_endpoints_check(&o->endpoints, err) != INTOMO_OK) {
    const intomo_limb *arm = intomo_character_arm(character);
    const intomo_error said = *err;
    *step = INTOMO_STEP_BODY_REACH;
    return intomo_error_set(err, INTOMO_ERR_CHARACTER,
                            "%s: its arm (%.4g + %.4g units long, at world scale %.4g) gives a "
                            "reach the fit cannot take: %s",
                            path, arm->upper_arm_m, arm->forearm_m, character->scale,
                            said.message);
  }
  return INTOMO_OK;
}

intomo_status intomo_pipeline_body_load(intomo_pipeline_options *o, intomo_character *character,
                                        intomo_pipeline_step *failed_step, intomo_error *err) {
  intomo_pipeline_step step = INTOMO_STEP_NONE;
  intomo_status status = INTOMO_OK;
  memset(character, 0, sizeof *character);
  o->body.loaded = NULL;
  o->body.animation_name[0] = '\0';
  if (!o->body.character_path && o->body.rig == INTOMO_RIG_NONE) {
    if (failed_step) *failed_step = step;
    return INTOMO_OK;
  }
  if (o->body.character_path) {
    status = load_character(o, character, &step, err);
  } else {
    step = INTOMO_STEP_BODY;
    status = intomo_figure_build(&o->body.figure, character, err);
  }
  if (status == INTOMO_OK) {
    step = INTOMO_STEP_TARGET;
    status = intomo_pose_check_target(character, &o->endpoints, err);
    if (status != INTOMO_OK) status = named(err, status, input_name(o));
  }
  if (status != INTOMO_OK) {
    intomo_character_destroy(character);
    if (failed_step) *failed_step = step;
    return status;
  }
  intomo_character_animation_name(character, o->body.animation, o->body.animation_name,
                                  sizeof o->body.animation_name);
  o->body.loaded = character;
  if (failed_step) *failed_step = INTOMO_STEP_NONE;
  return INTOMO_OK;
}

/* --- the steps ------------------------------------------------------------ */

/* A step's failure: where, and its status. */
static intomo_status failed(intomo_pipeline_result *r, intomo_pipeline_step step,
                            intomo_status status) {
  r->failed_step = step;
  return status;
}

static intomo_status analyse(const intomo_audio *audio, const intomo_pipeline_options *o,
                             intomo_pipeline_result *r, intomo_error *err) {
  const double started = now_s();
  r->input_duration_s = (double)audio->frame_count / audio->sample_rate_hz;
  r->sample_rate_hz = audio->sample_rate_hz;
  r->channel_count = audio->channel_count_in_file;
  r->single_channel = audio->single_channel;
  const intomo_status status =
      intomo_contour_analyse(audio, &o->contour, input_name(o), &r->contour, err);
  r->analyse_s = now_s() - started;
  return status == INTOMO_OK ? INTOMO_OK : failed(r, INTOMO_STEP_ANALYSE, status);
}

/* The via-point times: the ones given, or the valleys between the accents
 * the segmentation finds. */
static intomo_status segment(const intomo_pipeline_options *o, intomo_pipeline_result *r,
                             intomo_error *err) {
  const double started = now_s();
  intomo_status status = INTOMO_OK;
  size_t count = o->via_given ? o->via_count : 0;
  if (!o->via_given) {
    status = intomo_segment_find(&r->contour, &o->segment, &r->segmentation, err);
    if (status != INTOMO_OK) return failed(r, INTOMO_STEP_SEGMENT, named(err, status, input_name(o)));
    count = r->segmentation.valley_count;
  }
  r->via_time_s = malloc((count + 1) * sizeof *r->via_time_s);
  if (!r->via_time_s)
    return failed(r, INTOMO_STEP_SEGMENT,
                  intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", input_name(o)));
  if (o->via_given && count > 0)
    memcpy(r->via_time_s, o->via_time_s, count * sizeof *r->via_time_s);
  else if (!o->via_given)
    intomo_segment_via_times(&r->segmentation, &r->contour,
                             intomo_fit_time_scale(&r->contour, &o->fit), r->via_time_s);
  r->via_count = count;
  r->segment_s = now_s() - started;
  return INTOMO_OK;
}

/* The limits the body puts on the path: its surface to keep clear of
 * (*obstacles, malloc'd), and the sphere the hand stays in around the
 * shoulder, widened to the endpoints the trunk helps reach. */
static intomo_status body_limits(const intomo_pipeline_options *o, intomo_fit_options *fit,
                                 intomo_fit_obstacle **obstacles, intomo_error *err) {
  const intomo_character *body = o->body.loaded;
  *obstacles = NULL;
  if (!body) return INTOMO_OK;
  intomo_status status =
      intomo_pose_obstacles(body, obstacles, &fit->obstacle_count, &fit->clearance_m, err);
  if (status != INTOMO_OK) return status;
  fit->obstacles = *obstacles;
  const intomo_limb *arm = intomo_character_arm(body);
  memcpy(fit->reach_centre_m, arm->shoulder_m, sizeof fit->reach_centre_m);
  double farthest_m = 0.0;
  for (int end = 0; end < 2; end++) {
    const double *p = end ? o->endpoints.target_m : o->endpoints.start_m, *q = arm->shoulder_m;
    farthest_m = fmax(farthest_m, sqrt((p[0] - q[0]) * (p[0] - q[0]) +
                                       (p[1] - q[1]) * (p[1] - q[1]) +
                                       (p[2] - q[2]) * (p[2] - q[2])));
  }
  fit->reach_m = fmax(intomo_character_reach_m(body), REACH_MARGIN * farthest_m);
  return INTOMO_OK;
}

static intomo_status fit(const intomo_pipeline_options *o, intomo_pipeline_result *r,
                         intomo_error *err) {
  const double started = now_s();
  intomo_fit_options options = o->fit;
  intomo_fit_obstacle *obstacles = NULL;
  intomo_status status = body_limits(o, &options, &obstacles, err);
  if (status == INTOMO_OK)
    status = intomo_fit(&r->contour, &o->endpoints, r->via_time_s, r->via_count, &options,
                        &r->trajectory, &r->report, err);
  free(obstacles);
  r->fit_s = now_s() - started;
  return status == INTOMO_OK ? INTOMO_OK
                             : failed(r, INTOMO_STEP_FIT, named(err, status, input_name(o)));
}

/* --- the outputs ---------------------------------------------------------- */

/* The clip's options for this run. */
static intomo_clip_options clip_options(const intomo_pipeline_options *o) {
  const intomo_pipeline_body *b = &o->body;
  intomo_clip_options clip = {o->outputs.fps,
                              input_name(o),
                              b->rig,
                              &b->figure,
                              b->loaded,
                              b->pose,
                              b->animation_name[0] ? b->animation_name : NULL,
                              b->markers};
  return clip;
}

/* The clip (into the set, and as one GLB for the page when it has one). */
static intomo_status add_clip(const intomo_pipeline_options *o, const intomo_pipeline_result *r,
                              const intomo_clip_options *clip, intomo_output_set *set,
                              intomo_bytes *page_glb, intomo_error *err) {
  const int page = o->outputs.html_path != NULL;
  intomo_status status;
  if (o->outputs.clip_path) {
    status = intomo_export_gltf_add_glb(set, o->outputs.clip_path, &r->trajectory, &o->endpoints,
                                        &r->report, clip, page ? page_glb : NULL, err);
  } else if (page) {
    intomo_bytes unused = {0};
    status = intomo_export_gltf_memory(&r->trajectory, &o->endpoints, &r->report, clip,
                                       INTOMO_GLTF_BINARY, NULL, page_glb, &unused, err);
  } else {
    return INTOMO_OK;
  }
  return status == INTOMO_OK || status != INTOMO_ERR_OUT_OF_REACH
             ? status
             : named(err, status, input_name(o));
}

/* The report's account of the run. */
static intomo_status report_json(const intomo_pipeline_options *o,
                                 const intomo_pipeline_result *r, intomo_bytes *json,
                                 intomo_error *err) {
  const intomo_report_context context = {
      .input_name = input_name(o),
      .input_duration_s = r->input_duration_s,
      .sample_rate_hz = r->sample_rate_hz,
      .channel_count = r->channel_count,
      .endpoints = &o->endpoints,
      .fit_options = &o->fit,
      .contour_options = &o->contour,
      .segment_options = &o->segment,
      .segments_mode = o->via_given ? "via" : o->segment.segment_count > 0 ? "count" : "auto",
      .fps = o->outputs.fps,
      .character = o->body.loaded,
      .character_name = o->body.character_path ? o->body.character_path : "the built-in figure",
      .animation_name = o->body.animation_name,
      .contour = &r->contour,
  };
  return intomo_report_json(&r->report, o->via_given ? NULL : &r->segmentation, r->via_time_s,
                            r->via_count, &context, json, err);
}

/* One output made by a step into *bytes, then added to the set under path;
 * a failure names the path. */
static intomo_status add_output(intomo_output_set *set, const char *path, intomo_status made,
                                intomo_bytes *bytes, intomo_error *err) {
  intomo_status status = made;
  if (status == INTOMO_OK) status = intomo_output_set_add(set, path, bytes, err);
  intomo_bytes_destroy(bytes);
  return status == INTOMO_OK ? INTOMO_OK : named(err, status, path);
}

/* Writes the set with SIGINT and SIGTERM held back until every file is in
 * place: an interrupt never leaves a temporary file or half a set. */
static intomo_status commit(const intomo_output_set *set, volatile sig_atomic_t *committed,
                            intomo_error *err) {
  sigset_t interrupt, previous;
  sigemptyset(&interrupt);
  sigaddset(&interrupt, SIGINT);
  sigaddset(&interrupt, SIGTERM);
  sigprocmask(SIG_BLOCK, &interrupt, &previous);
  const intomo_status status = intomo_output_set_commit(set, err);
  if (status == INTOMO_OK && committed) *committed = 1;
  sigprocmask(SIG_SETMASK, &previous, NULL);
  return status;
}

/* The outputs that need nothing of the clip (the CSV, the plot, the
 * report), made beside it: each one's bytes, status and error. */
typedef struct side_output {
  intomo_bytes bytes;
  intomo_status status;
  intomo_error err;
} side_output;

typedef struct side_outputs {
  const intomo_pipeline_options *o;
  const intomo_pipeline_result *r;
  side_output csv, plot, report;
} side_outputs;

static void make_side_outputs(void *arg) {
  side_outputs *side = arg;
  const intomo_pipeline_options *o = side->o;
  const intomo_pipeline_result *r = side->r;
  const intomo_pipeline_outputs *out = &o->outputs;
  if (out->csv_path || out->html_path)
    side->csv.status = intomo_export_csv_memory(&r->trajectory, &r->contour, &r->report, out->fps,
                                                &side->csv.bytes, &side->csv.err);
  if (out->plot_path)
    side->plot.status = intomo_plot_fit_svg(&r->trajectory, &r->contour, &r->report,
                                            o->via_given ? NULL : &r->segmentation, input_name(o),
                                            &side->plot.bytes, &side->plot.err);
  if (out->report_path)
    side->report.status = report_json(o, r, &side->report.bytes, &side->report.err);
}

/* A side output added to the set under path (add_output), its own error
 * said when it failed. */
static intomo_status add_side_output(intomo_output_set *set, const char *path, side_output *made,
                                     intomo_error *err) {
  if (made->status != INTOMO_OK && err) *err = made->err;
  return add_output(set, path, made->status, &made->bytes, err);
}

/* Every output, built in memory, then written together. The set is filled
 * in one order, so that the first output that fails is the one named. */
static intomo_status outputs(const intomo_audio *audio, const intomo_pipeline_options *o,
                             intomo_pipeline_result *r, intomo_error *err) {
  const double started = now_s();
  const intomo_pipeline_outputs *out = &o->outputs;
  const intomo_clip_options clip = clip_options(o);
  intomo_output_set set = {0};
  intomo_bytes page_glb = {0}, bytes = {0};
  side_outputs side = {.o = o, .r = r};
  intomo_parallel_job beside = {0};
  intomo_parallel_start(&beside, make_side_outputs, &side);
  intomo_pipeline_step step = INTOMO_STEP_CLIP;
  intomo_status status = add_clip(o, r, &clip, &set, &page_glb, err);
  intomo_parallel_join(&beside);
  /* The motion's CSV: a file, the page's, or both (the page reads the
   * set's copy). */
  const intomo_bytes *page_csv = &side.csv.bytes;
  if (status == INTOMO_OK && (out->csv_path || out->html_path)) {
    step = INTOMO_STEP_CSV;
    if (out->csv_path) {
      status = add_side_output(&set, out->csv_path, &side.csv, err);
      if (status == INTOMO_OK) page_csv = &set.contents[set.count - 1];
    } else if ((status = side.csv.status) != INTOMO_OK) {
      if (err) *err = side.csv.err;
      status = named(err, status, out->html_path);
    }
  }
  if (status == INTOMO_OK && out->plot_path) {
    step = INTOMO_STEP_PLOT;
    status = add_side_output(&set, out->plot_path, &side.plot, err);
  }
  if (status == INTOMO_OK && out->report_path) {
    step = INTOMO_STEP_REPORT;
    status = add_side_output(&set, out->report_path, &side.report, err);
  }
  if (status == INTOMO_OK && out->html_path) {
    step = INTOMO_STEP_PREVIEW;
    const intomo_preview_inputs page = {&page_glb, page_csv, &r->report,      &o->endpoints,
                                        &clip,     audio,    out->page_title, out->links};
    status = add_output(&set, out->html_path, intomo_preview_html(&page, &bytes, err), &bytes, err);
  }
  if (status == INTOMO_OK) {
    step = INTOMO_STEP_WRITE;
    status = commit(&set, out->committed, err);
  }
  intomo_bytes_destroy(&page_glb);
  intomo_bytes_destroy(&side.csv.bytes);
  intomo_bytes_destroy(&side.plot.bytes);
  intomo_bytes_destroy(&side.report.bytes);
  intomo_output_set_destroy(&set);
  r->outputs_s = now_s() - started;
  return status == INTOMO_OK ? INTOMO_OK : failed(r, step, status);
}

/* --- the pipeline --------------------------------------------------------- */

/* The steps after the analysis. */
static intomo_status run_from_contour(const intomo_audio *audio, const intomo_pipeline_options *o,
                                      intomo_pipeline_result *r, intomo_error *err) {
  intomo_status status = segment(o, r, err);
  if (status == INTOMO_OK) status = fit(o, r, err);
  if (status == INTOMO_OK) status = outputs(audio, o, r, err);
  return status;
}

/* Checks the audio and the options, and zeroes r but its decode time. */
static intomo_status start_run(const intomo_audio *audio, const intomo_pipeline_options *o,
                               intomo_pipeline_result *r, intomo_error *err) {
  const double decode_s = r->decode_s;
  memset(r, 0, sizeof *r);
  r->decode_s = decode_s;
  if (!audio || !o || (audio->frame_count && !audio->samples) || !(audio->sample_rate_hz > 0.0))
    return failed(r, INTOMO_STEP_ANALYSE,
                  intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                                   "pipeline: no audio or no options given"));
  return INTOMO_OK;
}

intomo_status intomo_pipeline_run(const intomo_audio *audio, const intomo_pipeline_options *o,
                                  intomo_pipeline_result *r, intomo_error *err) {
  if (!r) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pipeline: no result given");
  intomo_status status = start_run(audio, o, r, err);
  if (status == INTOMO_OK) status = analyse(audio, o, r, err);
  if (status == INTOMO_OK) status = run_from_contour(audio, o, r, err);
  return status;
}

/* The file decoded into *audio and analysed into r (r zeroed first). */
static intomo_status decode_and_analyse(const char *path, const intomo_pipeline_options *o,
                                        intomo_audio *audio, intomo_pipeline_result *r,
                                        intomo_error *err) {
  memset(audio, 0, sizeof *audio);
  const double started = now_s();
  intomo_status status = intomo_audio_decode_file_with(path, &o->decode, audio, err);
  if (status != INTOMO_OK) return failed(r, INTOMO_STEP_DECODE, status);
  r->decode_s = now_s() - started;
  status = start_run(audio, o, r, err);
  return status == INTOMO_OK ? analyse(audio, o, r, err) : status;
}

intomo_status intomo_pipeline_run_file(const char *path, const intomo_pipeline_options *o,
                                       intomo_pipeline_result *r, intomo_error *err) {
  if (!r) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pipeline: no result given");
  memset(r, 0, sizeof *r);
  if (!o) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pipeline: no options given");
  intomo_audio audio;
  intomo_status status = decode_and_analyse(path, o, &audio, r, err);
  if (status == INTOMO_OK) status = run_from_contour(&audio, o, r, err);
  intomo_audio_destroy(&audio);
  return status;
}

/* The body's load, run beside the decoding and the analysis. */
typedef struct body_job {
  intomo_pipeline_options *options;
  intomo_character *character;
  intomo_pipeline_step step;
  intomo_status status;
  intomo_error err;
} body_job;

static void run_body_job(void *arg) {
  body_job *job = arg;
  job->status = intomo_pipeline_body_load(job->options, job->character, &job->step, &job->err);
}

intomo_status intomo_pipeline_load_and_run_file(const char *path, intomo_pipeline_options *o,
                                                intomo_character *character,
                                                intomo_pipeline_result *r, intomo_error *err) {
  if (!r) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "pipeline: no result given");
  memset(r, 0, sizeof *r);
  if (!o || !character || !path)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "pipeline: no options, character or input given");
  body_job job = {.options = o, .character = character, .step = INTOMO_STEP_NONE};
  intomo_parallel_job beside = {0};
  /* Standard input is read only once the body is there: a body refused
   * never waits for the input's end. */
  if (strcmp(path, "-") == 0) {
    run_body_job(&job);
  } else {
    intomo_parallel_start(&beside, run_body_job, &job);
  }
  if (!beside.thread && job.status != INTOMO_OK) {
    if (err) *err = job.err;
    return failed(r, job.step, job.status);
  }
  intomo_audio audio;
  intomo_status status = decode_and_analyse(path, o, &audio, r, err);
  intomo_parallel_join(&beside);
  if (job.status != INTOMO_OK) { /* the body's refusal comes first, as without the thread */
    intomo_audio_destroy(&audio);
    intomo_pipeline_result_destroy(r);
    if (err) *err = job.err;
    return failed(r, job.step, job.status);
  }
  if (status == INTOMO_OK) status = run_from_contour(&audio, o, r, err);
  intomo_audio_destroy(&audio);
  return status;
}

void intomo_pipeline_result_destroy(intomo_pipeline_result *r) {
  if (!r) return;
  intomo_contour_destroy(&r->contour);
  intomo_segmentation_destroy(&r->segmentation);
  free(r->via_time_s);
  intomo_trajectory_destroy(&r->trajectory);
  intomo_fit_report_destroy(&r->report);
  memset(r, 0, sizeof *r);
}
