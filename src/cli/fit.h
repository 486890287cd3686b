/* intomo's command line: the fit of one input or take through
 * intomo_pipeline_run, and what is said about it (fit.c). */
#ifndef INTOMO_CLI_FIT_H
#define INTOMO_CLI_FIT_H

#include <stddef.h>

#include "intomo/audio/decode.h"
#include "intomo/body/character.h"
#include "intomo/pipeline/pipeline.h"
#include "options.h"
#include "say.h"

enum { CLI_MAX_PEAKS = 64 };

/* What one fit gave, for a take's comparison with the one before. */
typedef struct cli_fit_result {
  double r_squared;
  size_t segment_count;
  double duration_s;          /* motion duration */
  size_t peak_count;          /* <= CLI_MAX_PEAKS of the segments' peaks */
  double peak_time_s[CLI_MAX_PEAKS];     /* each segment's peak of k P, motion time */
  double seconds_after_audio; /* wall-clock time from the audio in memory to
                                 the outputs on disk */
} cli_fit_result;

/* The input's name for messages ("standard input" for -). */
const char *cli_input_name(const cli_options *o);
/* The printer for o's outputs: the summary goes to standard error when an
 * output goes to standard output. */
cli_printer cli_printer_for(const cli_options *o);
/* Refuses, before any work, an output that would overwrite the input or that
 * two options name. 0 when all is well, else 1 after the message. */
int cli_check_outputs(const cli_options *o);
/* Refuses a clip path of the wrong kind, or .vrm without a VRM character. */
int cli_check_clip_output(const cli_options *o);
/* Loads --character, or builds the built-in figure (unless --rig none), as
 * the body of o->run (intomo_pipeline_body_load). 0, else 1 after the message. */
int cli_load_body(cli_options *o, intomo_character *character);
/* Runs the pipeline with run (o->run, or a take's copy of it) on audio, or
 * on o->input decoded when audio is NULL, then prints the summary (listing
 * o's files written unless files_listed_elsewhere); result (may be NULL)
 * gets what a take's comparison needs. 0 on success, else 1 after a
 * one-line message; no output is written then. */
int cli_fit(const cli_options *o, const intomo_pipeline_options *run, const intomo_audio *audio,
            int files_listed_elsewhere, cli_fit_result *result);
/* cli_load_body and cli_fit on o->input in one (`intomo fit`): the body is
 * loaded while the input is decoded and analysed
 * (intomo_pipeline_load_and_run_file); what is said, and when, is as the
 * two calls would say it. The caller frees *character. */
int cli_fit_loading_body(cli_options *o, intomo_character *character);

#endif
