/* intomo — a growing text buffer and UTF-8 checking for the writers. */
#include "text.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

void intomo_text_append(intomo_text *t, const char *format, ...) {
  if (t->failed) return;
  for (;;) {
    va_list args;
    va_start(args, format);
    int n = vsnprintf(t->data ? t->data + t->size : NULL, t->data ? t->capacity - t->size : 0,
                      format, args);
    va_end(args);
    if (n < 0) {
      t->failed = 1;
      return;
    }
    if (t->data && t->size + (size_t)n < t->capacity) {
      t->size += (size_t)n;
      return;
    }
    size_t wanted = t->capacity * 2 + (size_t)n + 1024;
    char *bigger = realloc(t->data, wanted);
    if (!bigger) {
      t->failed = 1;
      return;
    }
    t->data = bigger;
    t->capacity = wanted;
  }
}

intomo_status intomo_text_finish(intomo_text *t, const char *what, intomo_bytes *out,
                                 intomo_error *err) {
  out->data = NULL;
  out->size = 0;
  if (t->failed) {
    free(t->data);
    t->data = NULL;
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", what);
  }
  out->data = (unsigned char *)t->data;
  out->size = t->size;
  t->data = NULL;
  t->size = t->capacity = 0;
  return INTOMO_OK;
}

size_t intomo_utf8_sequence_length(const unsigned char *s, size_t left) {
  unsigned char c = s[0];
  size_t n;
  unsigned long cp;
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
    cp = c & 0x1Fu;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    cp = c & 0x0Fu;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    cp = c & 0x07u;
  } else {
    return 0;
  }
  if (left < n) return 0;
  for (size_t i = 1; i < n; i++) {
    if ((s[i] & 0xC0u) != 0x80u) return 0;
    cp = (cp << 6) | (s[i] & 0x3Fu);
  }
  if ((n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000) || cp > 0x10FFFF ||
      (cp >= 0xD800 && cp <= 0xDFFF))
    return 0;
  return n;
}

