/* Tests for src/core/text.c: the numbers it formats without printf are
 * printf's, character for character, and the buffer grows. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "core/text.h"
#include "check.h"

/* A deterministic stream of 64-bit numbers (splitmix64). */
static uint64_t next_random(uint64_t *state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static size_t mismatches = 0;

/* value formatted both ways, with each precision and number of decimals. */
static void compare(double value) {
  char ours[INTOMO_NUMBER_SIZE], theirs[INTOMO_NUMBER_SIZE];
  for (int precision = 1; precision <= 17; precision++) {
    const size_t n = intomo_format_general(value, precision, ours);
    snprintf(theirs, sizeof theirs, "%.*g", precision, value);
    if (strcmp(ours, theirs) != 0 || n != strlen(theirs)) {
      if (mismatches++ < 10)
        fprintf(stderr, "%%.%dg of %a: \"%s\", printf \"%s\"\n", precision, value, ours, theirs);
    }
  }
  for (int decimals = 0; decimals <= 9; decimals++) {
    const size_t n = intomo_format_fixed(value, decimals, ours);
    snprintf(theirs, sizeof theirs, "%.*f", decimals, value);
    if (strcmp(ours, theirs) != 0 || n != strlen(theirs)) {
      if (mismatches++ < 10)
        fprintf(stderr, "%%.%df of %a: \"%s\", printf \"%s\"\n", decimals, value, ours, theirs);
    }
  }
}

static void test_numbers_are_printfs(void) {
  uint64_t state = 20261217;
  /* values of every size the outputs hold, and around them */
  for (int i = 0; i < 100000; i++) {
    const double unit = (double)(next_random(&state) >> 11) / 9007199254740992.0; /* [0, 1) */
    const double exponent = -24.0 + 48.0 * (double)(next_random(&state) >> 11) / 9007199254740992.0;
    double value = unit * pow(10.0, floor(exponent));
    if (next_random(&state) & 1u) value = -value;
    compare(value);
  }
  /* decimals that end in 5 (ties and near ties at every precision), powers
   * of ten and the values just beside them, nines that round up */
  for (long long k = 0; k < 20000; k++) {
    const double tie = (double)(2 * k + 1) / pow(10.0, (double)(1 + k % 9));
    compare(tie);
    compare(nextafter(tie, 0.0));
    compare(nextafter(tie, 1e300));
    compare(-tie);
  }
  for (int e = -25; e <= 25; e++) {
    const double p = pow(10.0, e);
    compare(p);
    compare(nextafter(p, 0.0));
    compare(nextafter(p, 1e300));
    compare(p * 0.99999999995);
    compare(p * 9.9999999995);
    compare(p * 9.99999);
  }
  /* what printf alone does */
  const double special[] = {0.0, -0.0, INFINITY, -INFINITY, NAN, 5e-324, 1.7976931348623157e308,
                            0.5, 1.5, 2.5, 1e-5, 0.0001, 123456789.0, 1234567890123.0};
  for (size_t i = 0; i < sizeof special / sizeof special[0]; i++) compare(special[i]);
  CHECK(mismatches == 0);
}

static void test_buffer_grows(void) {
  intomo_text t = {0};
  char chunk[700];
  memset(chunk, 'x', sizeof chunk);
  for (int i = 0; i < 100; i++) intomo_text_append_bytes(&t, chunk, sizeof chunk);
  intomo_text_append(&t, "%d", 42);
  CHECK(!t.failed);
  CHECK(t.size == 100 * sizeof chunk + 2);
  CHECK(t.data[0] == 'x' && t.data[100 * sizeof chunk - 1] == 'x');
  CHECK(strcmp(t.data + 100 * sizeof chunk, "42") == 0);
  intomo_bytes out;
  CHECK_STATUS(intomo_text_finish(&t, "text", &out, NULL), INTOMO_OK);
  CHECK(out.size == 100 * sizeof chunk + 2);
  intomo_bytes_destroy(&out);
}

int main(void) {
  test_numbers_are_printfs();
  test_buffer_grows();
  return check_summary("text");
}
