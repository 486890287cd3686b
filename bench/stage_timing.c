/* Benchmark (not a test): the time of each stage of `intomo fit` inside one
 * process, on one audio file (issue 8).
 *
 * usage: bench_stage_timing FILE [RUNS] [--no-header] [--write DIR]   (default 7 runs)
 *
 * Each run does what `intomo fit FILE -o CLIP.glb --csv TRAJ.csv` does with
 * its defaults, with the outputs built in memory and not written:
 *   decode   intomo_audio_decode_file_with (default limits)
 *   analyse  intomo_contour_analyse (default options)
 *   segment  intomo_segment_find + intomo_segment_via_times
 *   fit      intomo_fit (default endpoints and options)
 *   export   intomo_export_gltf_memory (GLB, the default arm rig, 60 keys/s)
 *            + intomo_export_csv_memory (60 keys/s)
 *   write    with --write DIR only: the GLB and the CSV written to
 *            DIR/stage_timing.glb and DIR/stage_timing.csv together
 *            (intomo_files_write_atomic: temporary files, then rename), as
 *            `intomo fit` writes them
 * and each stage's wall-clock time is taken with CLOCK_MONOTONIC. "take" is
 * the latency of a live take (issue 14): from the audio in memory to the clip
 * on disk, analyse + segment + fit + export + write (so only with --write;
 * decode is left out: a take from the microphone is not decoded). Prints one
 * Markdown table row (after a header unless --no-header): the median over the
 * runs of every stage, of Ceres's solve time (the report's solve_time_s) and
 * of the sum, plus the iterations, segment count, frame count and R^2 of the
 * last run (the same in every run: the pipeline is deterministic). */
#define _XOPEN_SOURCE 700
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_clock.h"
#include "intomo/intomo.h"

enum { DECODE, ANALYSE, SEGMENT, FIT, SOLVE, EXPORT, WRITE, TAKE, TOTAL, STAGES };

typedef struct run_result {
  double seconds[STAGES];
  int iterations;
  size_t segments, frames, glb_bytes, csv_bytes;
  double r_squared, audio_s, sample_rate_hz;
} run_result;

static int fail(const char *stage, const intomo_error *err) {
  fprintf(stderr, "bench_stage_timing: %s: %s\n", stage, err->message);
  return 1;
}

static int run_once(const char *path, const char *write_dir, run_result *r) {
  intomo_error err;
  intomo_audio audio;
  intomo_contour contour;
  intomo_segmentation seg;
  intomo_fit_endpoints endpoints;
  intomo_trajectory trajectory;
  intomo_fit_report report;
  intomo_bytes glb = {0}, bin = {0}, csv = {0};
  double t0 = bench_now_s(), t1;

  if (intomo_audio_decode_file_with(path, NULL, &audio, &err) != INTOMO_OK)
    return fail("decode", &err);
  t1 = bench_now_s();
  r->seconds[DECODE] = t1 - t0;
  r->audio_s = (double)audio.frame_count / audio.sample_rate_hz;
  r->sample_rate_hz = audio.sample_rate_hz;

  t0 = t1;
  intomo_status status = intomo_contour_analyse(&audio, NULL, path, &contour, &err);
  intomo_audio_destroy(&audio);
  if (status != INTOMO_OK) return fail("analyse", &err);
  t1 = bench_now_s();
  r->seconds[ANALYSE] = t1 - t0;

  t0 = t1;
  if (intomo_segment_find(&contour, NULL, &seg, &err) != INTOMO_OK) {
    intomo_contour_destroy(&contour);
    return fail("segment", &err);
  }
  double *via = malloc((seg.valley_count + 1) * sizeof(double));
  if (!via) {
    fprintf(stderr, "bench_stage_timing: out of memory\n");
    return 1;
  }
  intomo_segment_via_times(&seg, &contour, intomo_fit_time_scale(&contour, NULL), via);
  t1 = bench_now_s();
  r->seconds[SEGMENT] = t1 - t0;

  t0 = t1;
  intomo_fit_endpoints_default(&endpoints);
  if (intomo_fit(&contour, &endpoints, via, seg.valley_count, NULL, &trajectory, &report, &err) !=
      INTOMO_OK) {
    free(via);
    intomo_segmentation_destroy(&seg);
    intomo_contour_destroy(&contour);
    return fail("fit", &err);
  }
  t1 = bench_now_s();
  r->seconds[FIT] = t1 - t0;
  r->seconds[SOLVE] = report.solve_time_s;

  t0 = t1;
  intomo_clip_options clip = {0};
  clip.input_name = path;
  clip.rig = INTOMO_RIG_ARM;
  int rc = 0;
  if (intomo_export_gltf_memory(&trajectory, &endpoints, &report, &clip, INTOMO_GLTF_BINARY, NULL,
                                &glb, &bin, &err) != INTOMO_OK)
    rc = fail("export glTF", &err);
  else if (intomo_export_csv_memory(&trajectory, &contour, &report, 0.0, &csv, &err) != INTOMO_OK)
    rc = fail("export CSV", &err);
  t1 = bench_now_s();
  r->seconds[EXPORT] = t1 - t0;
  r->seconds[WRITE] = 0.0;
  if (rc == 0 && write_dir) {
    t0 = t1;
    char glb_path[4096], csv_path[4096];
    snprintf(glb_path, sizeof glb_path, "%s/stage_timing.glb", write_dir);
    snprintf(csv_path, sizeof csv_path, "%s/stage_timing.csv", write_dir);
    const char *paths[2] = {glb_path, csv_path};
    const intomo_bytes contents[2] = {glb, csv};
    if (intomo_files_write_atomic(2, paths, contents, &err) != INTOMO_OK) rc = fail("write", &err);
    t1 = bench_now_s();
    r->seconds[WRITE] = t1 - t0;
  }
  r->seconds[TAKE] = r->seconds[ANALYSE] + r->seconds[SEGMENT] + r->seconds[FIT] +
                     r->seconds[EXPORT] + r->seconds[WRITE];
  r->seconds[TOTAL] = r->seconds[DECODE] + r->seconds[TAKE];
  r->iterations = report.iterations;
  r->segments = report.segment_count;
  r->frames = contour.frame_count;
  r->r_squared = report.r_squared;
  r->glb_bytes = glb.size;
  r->csv_bytes = csv.size;

  intomo_bytes_destroy(&glb);
  intomo_bytes_destroy(&bin);
  intomo_bytes_destroy(&csv);
  intomo_fit_report_destroy(&report);
  intomo_trajectory_destroy(&trajectory);
  free(via);
  intomo_segmentation_destroy(&seg);
  intomo_contour_destroy(&contour);
  return rc;
}

int main(int argc, char **argv) {
  const char *path = NULL, *write_dir = NULL;
  int runs = 7, header = 1, positional = 0;
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--no-header") == 0) {
      header = 0;
    } else if (strcmp(argv[i], "--write") == 0 && i + 1 < argc) {
      write_dir = argv[++i];
    } else if (positional == 0) {
      path = argv[i];
      positional++;
    } else if (positional == 1) {
      runs = atoi(argv[i]);
      positional++;
    } else {
      path = NULL;
      break;
    }
  }
  if (!path) {
    fprintf(stderr, "usage: bench_stage_timing FILE [RUNS] [--no-header] [--write DIR]\n");
    return 2;
  }
  if (runs < 1 || runs > 1000) {
    fprintf(stderr, "bench_stage_timing: RUNS must be 1 .. 1000\n");
    return 2;
  }
  double *samples[STAGES];
  for (int s = 0; s < STAGES; s++) {
    samples[s] = malloc((size_t)runs * sizeof(double));
    if (!samples[s]) {
      fprintf(stderr, "bench_stage_timing: out of memory\n");
      return 1;
    }
  }
  run_result r = {0};
  for (int i = 0; i < runs; i++) {
    if (run_once(path, write_dir, &r)) return 1;
    for (int s = 0; s < STAGES; s++) samples[s][i] = r.seconds[s];
  }
  double ms[STAGES];
  for (int s = 0; s < STAGES; s++) {
    ms[s] = 1e3 * bench_median(samples[s], runs);
    free(samples[s]);
  }
  const char *name = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
  if (header) {
    printf("| file | audio (s) | rate (Hz) | frames | segments | iterations | R^2 | decode (ms) "
           "| analyse (ms) | segment (ms) | fit (ms) | of which Ceres (ms) | export (ms) "
           "| total (ms) | fit per segment (ms) | write (ms) | take: in memory to on disk (ms) |\n");
    printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  }
  char write_ms[32] = "–", take_ms[32] = "–";
  if (write_dir) {
    snprintf(write_ms, sizeof write_ms, "%.2f", ms[WRITE]);
    snprintf(take_ms, sizeof take_ms, "%.2f", ms[TAKE]);
  }
  printf("| %s | %.2f | %.0f | %zu | %zu | %d | %.3f | %.2f | %.2f | %.3f | %.2f | %.2f | %.2f "
         "| %.2f | %.3f | %s | %s |\n",
         name, r.audio_s, r.sample_rate_hz, r.frames, r.segments, r.iterations, r.r_squared,
         ms[DECODE], ms[ANALYSE], ms[SEGMENT], ms[FIT], ms[SOLVE], ms[EXPORT], ms[TOTAL],
         ms[FIT] / (double)(r.segments ? r.segments : 1), write_ms, take_ms);
  return 0;
}
