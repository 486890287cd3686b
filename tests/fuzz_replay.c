/* Replays fuzz inputs through a libFuzzer harness (fuzz/fuzz_*.c) without
 * libFuzzer, so that the inputs that once broke the library (fuzz/crashes/)
 * are regression tests in `make check`, under the sanitizers in
 * `make check-sanitize`. A harness traps on a broken contract, so a bad
 * input fails the test.
 * usage: fuzz_replay_NAME FILE_OR_DIR... */
#define _XOPEN_SOURCE 700
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replay_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "fuzz_replay: cannot open %s\n", path);
    return 1;
  }
  size_t capacity = 1 << 16, size = 0;
  uint8_t *data = malloc(capacity);
  for (;;) {
    if (size == capacity) {
      capacity *= 2;
      uint8_t *bigger = realloc(data, capacity);
      if (!bigger) break;
      data = bigger;
    }
    size_t got = fread(data + size, 1, capacity - size, f);
    size += got;
    if (got == 0) break;
  }
  fclose(f);
  LLVMFuzzerTestOneInput(data, size);
  free(data);
  printf("replayed %s (%zu bytes)\n", path, size);
  return 0;
}

int main(int argc, char **argv) {
  int failed = 0, replayed = 0;
  for (int i = 1; i < argc; i++) {
    struct stat st;
    if (stat(argv[i], &st) != 0) continue; /* an empty crash directory is fine */
    if (!S_ISDIR(st.st_mode)) {
      failed |= replay_file(argv[i]);
      replayed++;
      continue;
    }
    DIR *d = opendir(argv[i]);
    struct dirent *e;
    while (d && (e = readdir(d))) {
      if (e->d_name[0] == '.') continue;
      char path[4096];
      snprintf(path, sizeof path, "%s/%s", argv[i], e->d_name);
      failed |= replay_file(path);
      replayed++;
    }
    if (d) closedir(d);
  }
  printf("fuzz_replay: %d passed, %d failed\n", replayed - failed, failed);
  return failed;
}
