/* intomo — the pipeline: a voice in, a reaching motion's files out, in one
 * call. The steps, each a module of its own:
 *
 *   analyse   the audio into an intonation contour (contour.h)
 *   segment   the contour at the valleys between its accents (segment.h),
 *             or take the via-points given
 *   via times the valleys as the fit's via-point times (segment.h)
 *   fit       linked minimum-jerk segments whose speed follows the contour,
 *             kept clear of the body and within its reach (fit.h, pose.h)
 *   outputs   the clip (clip.h), the CSV (csv.h), the plot (plot.h), the
 *             report (report.h) and the preview page (preview.h), built in
 *             memory, then written together, all or nothing (output.h)
 *
 * The body that reaches is loaded or built once (intomo_pipeline_body_load)
 * and used for every run: `intomo record` once per take; `intomo fit` runs
 * once, loading its body while the audio is analysed
 * (intomo_pipeline_load_and_run_file). A program linking libintomo turns
 * audio into a clip with
 * intomo_pipeline_body_load and intomo_pipeline_run (docs/example).
 */
#ifndef INTOMO_PIPELINE_H
#define INTOMO_PIPELINE_H

#include <signal.h>
#include <stddef.h>

#include "intomo/body/character.h"
#include "intomo/outputs/clip.h"
#include "intomo/analysis/contour.h"
#include "intomo/audio/decode.h"
#include "intomo/body/figure.h"
#include "intomo/motion/fit.h"
#include "intomo/body/pose.h"
#include "intomo/outputs/preview.h"
#include "intomo/analysis/segment.h"
#include "intomo/core/status.h"
#include "intomo/motion/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where a run stopped: which step refused or failed. */
typedef enum intomo_pipeline_step {
  INTOMO_STEP_NONE = 0,    /* no failure */
  INTOMO_STEP_BODY,        /* the character could not be loaded, or the figure built */
  INTOMO_STEP_BODY_REACH,  /* the reach the character's arm gives cannot be fitted */
  INTOMO_STEP_TARGET,      /* the target is beyond the arm's reach */
  INTOMO_STEP_DECODE,      /* intomo_pipeline_run_file: the input could not be decoded */
  INTOMO_STEP_ANALYSE,
  INTOMO_STEP_SEGMENT,
  INTOMO_STEP_FIT,
  INTOMO_STEP_CLIP,
  INTOMO_STEP_CSV,
  INTOMO_STEP_PLOT,
  INTOMO_STEP_REPORT,
  INTOMO_STEP_PREVIEW,
  INTOMO_STEP_WRITE        /* the files could not be written */
} intomo_pipeline_step;

/* The body that reaches and how the clip poses it. */
typedef struct intomo_pipeline_body {
  const char *character_path;   /* a rigged .glb, .gltf or .vrm humanoid; NULL: the
                                   built-in figure (or the hand alone, rig NONE) */
  intomo_character_options character; /* which arm, the arm's bones by name */
  intomo_rig_kind rig;          /* without a character: the figure, or the hand alone */
  intomo_figure_options figure; /* the built-in figure's proportions (0: default) */
  intomo_pose_mode pose;        /* the whole body (default) or the arm only */
  intomo_markers markers;       /* the cup and markers (default: the figure's own) */
  const char *animation;        /* the animation's wanted name; NULL: "Reach" */
  /* Filled by intomo_pipeline_body_load: */
  const intomo_character *loaded; /* the body (NULL: the hand alone) */
  char animation_name[300];       /* the name the animation gets (made unique) */
} intomo_pipeline_body;

/* The files a run writes; NULL: not written. */
typedef struct intomo_pipeline_outputs {
  const char *clip_path;   /* .glb or .vrm (one file) or .gltf (plus STEM.bin); NULL:
                              no clip (the motion is still fitted) */
  const char *csv_path;    /* the sampled motion, one row per key */
  const char *report_path; /* the fit report (JSON) */
  const char *plot_path;   /* target speed against hand speed (SVG) */
  const char *html_path;   /* the preview page */
  double fps;              /* key rate of the clip and the CSV; 0: 60 */
  const char *page_title;  /* the page's title; NULL: "intomo" */
  const intomo_preview_links *links; /* the page's links to other takes; NULL: none */
  volatile sig_atomic_t *committed; /* if not NULL, set to 1 once every file is in
                                       place (SIGINT and SIGTERM are held back
                                       while the files are put in place) */
} intomo_pipeline_outputs;

/* Everything a run needs. Zero means default in every field but the
 * endpoints: start from intomo_pipeline_options_default. */
typedef struct intomo_pipeline_options {
  const char *input_name;           /* in messages, the report and the clip; NULL: "input" */
  intomo_decode_options decode;     /* intomo_pipeline_run_file */
  intomo_contour_options contour;
  intomo_segment_options segment;
  const double *via_time_s;         /* via-points by hand (motion seconds from the
                                       voiced onset) instead of segmenting; with
                                       via_given, via_count may be 0 */
  size_t via_count;
  int via_given;
  intomo_fit_options fit;
  intomo_fit_endpoints endpoints;   /* the reach; a character's own unless given */
  int start_given, target_given;    /* endpoints.start_m / target_m were given */
  intomo_pipeline_body body;
  intomo_pipeline_outputs outputs;
} intomo_pipeline_options;

/* What one run made. Zero-initialise; free with intomo_pipeline_result_destroy. */
typedef struct intomo_pipeline_result {
  intomo_contour contour;
  intomo_segmentation segmentation; /* empty when the via-points were given */
  double *via_time_s;               /* the via-point times the fit used (owned) */
  size_t via_count;
  intomo_trajectory trajectory;
  intomo_fit_report report;
  /* The input. */
  double input_duration_s, sample_rate_hz;
  int channel_count;               /* in the file */
  int single_channel;              /* -1: the channels' average; else the one used */
  /* Wall-clock seconds of each step (decode: intomo_pipeline_run_file only). */
  double decode_s, analyse_s, segment_s, fit_s, outputs_s;
  /* On failure: the step, with the status returned. */
  intomo_pipeline_step failed_step;
} intomo_pipeline_result;

/* Options with every default: the built-in figure's reach (start and target,
 * intomo_fit_endpoints_default) and its proportions. */
void intomo_pipeline_options_default(intomo_pipeline_options *options);

/* Loads options->body.character_path into *character, or builds the built-in
 * figure there (nothing with INTOMO_RIG_NONE), and makes it the body:
 * options->body.loaded and animation_name are set; a character's own reach
 * (intomo_pose_default_reach) replaces the start and target not given; a
 * .vrm clip without a VRM character, a character the preview page cannot
 * show (with outputs.html_path), a reach the character's arm cannot take
 * and a target beyond the arm's reach are refused before any work. On
 * failure *failed_step (if not NULL) says which; *character is empty then.
 * The caller frees *character (intomo_character_destroy) after the last
 * run. A warning about the character is in character->warning. */
intomo_status intomo_pipeline_body_load(intomo_pipeline_options *options,
                                        intomo_character *character,
                                        intomo_pipeline_step *failed_step, intomo_error *err);

/* Runs the steps on decoded audio: analyse, segment (or the via-points
 * given), via times, fit, then every output options->outputs names, built
 * in memory and written together. On failure nothing is written, err says
 * why (naming the input, or the output), result->failed_step which step,
 * and result holds what the steps before it made. result is filled either
 * way (zero it first; free it with intomo_pipeline_result_destroy). */
intomo_status intomo_pipeline_run(const intomo_audio *audio,
                                  const intomo_pipeline_options *options,
                                  intomo_pipeline_result *result, intomo_error *err);

/* The same on a sound file (or "-" for standard input), decoded with
 * options->decode. */
intomo_status intomo_pipeline_run_file(const char *path, const intomo_pipeline_options *options,
                                       intomo_pipeline_result *result, intomo_error *err);

/* intomo_pipeline_body_load and intomo_pipeline_run_file in one, for a
 * run that loads its body itself (`intomo fit`): the body is loaded or
 * built on a second thread while the file is decoded and analysed (neither
 * needs it), then the run goes on as intomo_pipeline_run_file. What fails
 * is said as the two calls one after the other would say it: a body that
 * cannot be loaded, or a reach it refuses, before anything about the input
 * (result->failed_step INTOMO_STEP_BODY, _BODY_REACH or _TARGET). Standard
 * input ("-") is read only once the body is loaded, so that a body refused
 * never waits for its end; so is every input when no thread can be made.
 * The caller frees *character (intomo_character_destroy), loaded or not. */
intomo_status intomo_pipeline_load_and_run_file(const char *path,
                                                intomo_pipeline_options *options,
                                                intomo_character *character,
                                                intomo_pipeline_result *result,
                                                intomo_error *err);
/* Frees what result owns and zeroes it. NULL is fine. */
void intomo_pipeline_result_destroy(intomo_pipeline_result *result);

/* The step's name ("analyse", "clip", ...). Static string. */
const char *intomo_pipeline_step_name(intomo_pipeline_step step);

#ifdef __cplusplus
}
#endif

#endif
