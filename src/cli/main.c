/* intomo — the command line: parses (options.c) and dispatches. fit and
 * record run the library's pipeline (fit.c, record.c); contour and segment
 * make the one stage's output they print. */
#define _DEFAULT_SOURCE /* sbrk, madvise; POSIX.1-2008 besides */
#include <errno.h>
#if defined(__GLIBC__) /* errno.h, above, says */
#include <malloc.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>
#endif
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "intomo/outputs/csv.h"
#include "intomo/outputs/output.h"
#include "intomo/outputs/plot.h"
#include "intomo/outputs/report.h"
#include "fit.h"
#include "options.h"
#include "record.h"
#include "say.h"

/* Writes bytes to standard output. */
static int write_stdout(const intomo_bytes *bytes) {
  if (fwrite(bytes->data, 1, bytes->size, stdout) != bytes->size || fflush(stdout) != 0)
    return cli_fail("standard output: %s", strerror(errno));
  return 0;
}

/* Decodes and analyses the input, as the pipeline's first steps do. */
static int load_contour(const cli_options *o, intomo_contour *contour) {
  intomo_audio audio;
  intomo_error err;
  if (intomo_audio_decode_file_with(o->input, &o->run.decode, &audio, &err) != INTOMO_OK)
    return cli_fail("%s", err.message);
  const intomo_status status =
      intomo_contour_analyse(&audio, &o->run.contour, cli_input_name(o), contour, &err);
  intomo_audio_destroy(&audio);
  return status == INTOMO_OK ? 0 : cli_fail("%s", err.message);
}

/* intomo contour: the contour as CSV (to -o or standard output), and its plot. */
static int run_contour(const cli_options *o) {
  if (cli_check_outputs(o)) return 1;
  intomo_contour contour;
  if (load_contour(o, &contour)) return 1;
  const char *plot = o->run.outputs.plot_path;
  intomo_error err;
  intomo_bytes csv = {0}, svg = {0};
  intomo_output_set outputs = {0};
  int rc = 0;
  if (intomo_export_contour_csv_memory(&contour, &csv, &err) != INTOMO_OK)
    rc = cli_fail("%s: %s", cli_input_name(o), err.message);
  if (rc == 0 && plot &&
      (intomo_plot_contour_svg(&contour, cli_input_name(o), &svg, &err) != INTOMO_OK ||
       intomo_output_set_add(&outputs, plot, &svg, &err) != INTOMO_OK))
    rc = cli_fail("%s: %s", plot, err.message);
  if (rc == 0 && o->output && intomo_output_set_add(&outputs, o->output, &csv, &err) != INTOMO_OK)
    rc = cli_fail("%s: %s", o->output, err.message);
  if (rc == 0 && intomo_output_set_commit(&outputs, &err) != INTOMO_OK)
    rc = cli_fail("%s", err.message);
  if (rc == 0 && !o->output) rc = write_stdout(&csv);
  intomo_output_set_destroy(&outputs);
  intomo_bytes_destroy(&csv);
  intomo_bytes_destroy(&svg);
  intomo_contour_destroy(&contour);
  return rc;
}

/* The peaks and valleys as a table. */
static int print_segmentation(const cli_options *o, const intomo_segmentation *seg) {
  printf("%s: %zu peak%s (prominence >= %.3g), %zu segment%s\n", cli_shown(cli_input_name(o)),
         seg->peak_count, seg->peak_count == 1 ? "" : "s", seg->threshold,
         seg->peak_count > 1 ? seg->peak_count : 1, seg->peak_count > 1 ? "s" : "");
  printf("kind   time_s  height  prominence\n");
  for (size_t i = 0; i < seg->peak_count; i++) {
    printf("peak   %6.3f  %6.2f  %10.2f\n", seg->peaks[i].time_s, seg->peaks[i].height,
           seg->peaks[i].prominence);
    if (i < seg->valley_count)
      printf("valley %6.3f  %6.2f\n", seg->valleys[i].time_s, seg->valleys[i].height);
  }
  return fflush(stdout) == 0 ? 0 : cli_fail("standard output: %s", strerror(errno));
}

/* intomo segment: the accents and the valleys between them. */
static int run_segment(const cli_options *o) {
  intomo_contour contour;
  if (load_contour(o, &contour)) return 1;
  intomo_error err;
  intomo_segmentation seg;
  if (intomo_segment_find(&contour, &o->run.segment, &seg, &err) != INTOMO_OK) {
    intomo_contour_destroy(&contour);
    return cli_fail("%s: %s", cli_input_name(o), err.message);
  }
  int rc = 0;
  if (o->json) {
    intomo_bytes json = {0};
    if (intomo_segmentation_json(&seg, cli_input_name(o), &json, &err) != INTOMO_OK)
      rc = cli_fail("%s: %s", cli_input_name(o), err.message);
    else
      rc = write_stdout(&json);
    intomo_bytes_destroy(&json);
  } else {
    rc = print_segmentation(o, &seg);
  }
  intomo_segmentation_destroy(&seg);
  intomo_contour_destroy(&contour);
  return rc;
}

/* intomo fit: the body, then the pipeline on the input. */
static int run_fit(cli_options *o) {
  if (!o->output)
    return cli_fail("%s: no clip named; add -o CLIP.glb (or .gltf, or .vrm with a VRM "
                    "--character)",
                    o->input);
  if (cli_check_clip_output(o) || cli_check_outputs(o)) return 1;
  intomo_character character = {0};
  /* The page's title is the input's file name, not its path (the page is
   * one to send to someone). */
  o->run.outputs.page_title = strcmp(o->input, "-") == 0 ? "standard input"
                                                         : cli_base_name(o->input);
  const int rc = cli_fit_loading_body(o, &character);
  intomo_character_destroy(&character);
  return rc;
}

static int is_any(const char *arg, const char *a, const char *b) {
  return strcmp(arg, a) == 0 || (b && strcmp(arg, b) == 0);
}

/* One run of intomo lives for well under a second and frees much of what
 * it made before it makes the next thing (the decoded audio, the body's
 * surface, the clip's buffers): glibc's malloc is told to keep what is freed
 * for the next allocation (no trimming, no mmap below 32 MiB) and to serve
 * the threads from the same heap, so that pages once touched are used again
 * rather than fresh ones faulted in (a 10 s voice: 2,200 page faults down
 * to 1,700). The heap is then grown once by HEAP_RESERVE_BYTES and marked
 * for transparent huge pages, so that where the kernel gives them (THP
 * "always" or "madvise") what a run touches comes 2 MiB at a time, not
 * 4 KiB: 1,700 faults down to 350-370 (docs/performance.md). Nothing is
 * touched here; a kernel without huge pages ignores the advice. */
enum { HEAP_RESERVE_BYTES = 24 << 20, HUGE_PAGE_BYTES = 2 << 20, GROW_BYTES = 1 << 20 };
static void *volatile below_huge_pages; /* volatile: the block is never read, but must be made */

static void tune_allocator(void) {
#if defined(__GLIBC__)
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, HEAP_RESERVE_BYTES);
  void *grown = malloc(GROW_BYTES); /* more than the heap holds: it grows by the pad too */
  const uintptr_t heap_end = (uintptr_t)sbrk(0);
  const uintptr_t huge_mask = ~(uintptr_t)(HUGE_PAGE_BYTES - 1);
  /* The huge pages begin past the block and the free top's header after it,
   * which malloc has just written: a 2 MiB stretch with a small page in use
   * already would stay in small pages. */
  const uintptr_t after_block = (uintptr_t)grown + GROW_BYTES + 64;
  const uintptr_t from = (after_block + HUGE_PAGE_BYTES - 1) & huge_mask;
  const uintptr_t to = heap_end & huge_mask;
  /* only the brk heap's own top (a sanitizer's or valgrind's malloc lives
   * elsewhere) */
  const int in_heap = grown && (uintptr_t)grown < heap_end &&
                      heap_end - (uintptr_t)grown <= 2u * HEAP_RESERVE_BYTES;
  const int huge = in_heap && to > from && madvise((void *)from, to - from, MADV_HUGEPAGE) == 0;
  const size_t below_bytes = from - (uintptr_t)grown - 2 * 4096;
  free(grown);
  mallopt(M_TOP_PAD, 0);
  /* What lies below the huge pages (up to 3 MiB) is held by one block that
   * is never used, so that the run's allocations come from the huge pages;
   * the block's pages are never touched. */
  if (huge) below_huge_pages = malloc(below_bytes);
#endif
}

int main(int argc, char **argv) {
  tune_allocator();
  if (argc < 2) {
    cli_options_print_usage(stderr);
    return 1;
  }
  for (int i = 1; i < argc; i++) {
    if (is_any(argv[i], "--help", "-h") || (i == 1 && strcmp(argv[i], "help") == 0)) {
      cli_options_print_help(stdout);
      return fflush(stdout) == 0 ? 0 : 1;
    }
    if (strcmp(argv[i], "--version") == 0) {
      printf("intomo %s\n", intomo_version());
      return fflush(stdout) == 0 ? 0 : 1;
    }
  }
  const char *command = argv[1];
  if (!is_any(command, "fit", "contour") && !is_any(command, "segment", "record"))
    return cli_fail("%s: unknown command (expected fit, record, contour or segment; see intomo "
                    "--help)",
                    command);
  /* A reader that goes away (| head) makes a write fail with EPIPE, which
   * is reported, rather than killing intomo without a word. */
  signal(SIGPIPE, SIG_IGN);
  cli_options options;
  int rc = cli_options_parse(argc, argv, &options);
  if (rc == 0) {
    if (strcmp(command, "fit") == 0) rc = run_fit(&options);
    else if (strcmp(command, "record") == 0) rc = cli_run_record(&options);
    else if (strcmp(command, "segment") == 0) rc = run_segment(&options);
    else rc = run_contour(&options);
  }
  cli_options_free(&options);
  return rc;
}
