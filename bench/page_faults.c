/* Benchmark (not a test): what this machine charges for memory touched the
 * first time, which a short run of `intomo fit` pays for every page it uses
 * (docs/performance.md, issue 22).
 *
 * usage: bench_page_faults [PAGES [RUNS]]   (default 2000 pages of 4 KiB, 5 runs)
 *
 * Each run maps PAGES fresh pages of 4 KiB (anonymous, private) and writes
 * one byte to each: once in small pages, once in a region aligned to 2 MiB
 * and advised MADV_HUGEPAGE (where the kernel gives transparent huge pages,
 * 2 MiB come with one fault, cleared whole). Prints the median time of each
 * and its cost per 4 KiB page, in microseconds. */
#define _DEFAULT_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>

#include "bench_clock.h"

enum { PAGE_BYTES = 4096, HUGE_PAGE_BYTES = 2 << 20, MAX_RUNS = 101 };

/* The seconds taken to touch `pages` fresh pages, huge-page advised or not;
 * negative when the memory cannot be mapped. */
static double touch_fresh(size_t pages, int huge) {
  const size_t bytes = pages * PAGE_BYTES, mapped = bytes + HUGE_PAGE_BYTES;
  unsigned char *map = mmap(NULL, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS,
                            -1, 0);
  if (map == MAP_FAILED) return -1.0;
  unsigned char *p = map;
  if (huge) {
    p = (unsigned char *)(((uintptr_t)map + HUGE_PAGE_BYTES - 1) &
                          ~(uintptr_t)(HUGE_PAGE_BYTES - 1));
    madvise(p, bytes, MADV_HUGEPAGE);
  }
  const double start_s = bench_now_s();
  for (size_t i = 0; i < pages; i++) p[i * PAGE_BYTES] = 1;
  const double took_s = bench_now_s() - start_s;
  munmap(map, mapped);
  return took_s;
}

int main(int argc, char **argv) {
  const long pages = argc > 1 ? strtol(argv[1], NULL, 10) : 2000;
  const long runs = argc > 2 ? strtol(argv[2], NULL, 10) : 5;
  if (pages < 1 || pages > (1L << 22) || runs < 1 || runs > MAX_RUNS) {
    fprintf(stderr, "usage: bench_page_faults [PAGES (1..4194304) [RUNS (1..%d)]]\n", MAX_RUNS);
    return 2;
  }
  printf("| pages of 4 KiB | advice | median (ms) | per 4 KiB page (us) |\n|---:|---|---:|---:|\n");
  for (int huge = 0; huge <= 1; huge++) {
    double took_s[MAX_RUNS];
    for (long r = 0; r < runs; r++) {
      took_s[r] = touch_fresh((size_t)pages, huge);
      if (took_s[r] < 0.0) {
        fprintf(stderr, "bench_page_faults: cannot map %ld pages\n", pages);
        return 1;
      }
    }
    const double median_s = bench_median(took_s, (int)runs);
    printf("| %ld | %s | %.2f | %.2f |\n", pages, huge ? "MADV_HUGEPAGE" : "none",
           median_s * 1e3, median_s * 1e6 / (double)pages);
  }
  return 0;
}
