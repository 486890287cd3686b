/* Private: a growing text buffer and UTF-8 checking, shared by the writers
 * of CSV, JSON and SVG (src/core/text.c). Not installed. */
#ifndef INTOMO_TEXT_H
#define INTOMO_TEXT_H

#include <stddef.h>

#include "intomo/core/bytes.h"
#include "intomo/core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Zero-initialise; append; then intomo_text_finish. After an allocation
 * failure every append is a no-op and failed is set. */
typedef struct intomo_text {
  char *data;
  size_t size, capacity;
  int failed;
} intomo_text;

void intomo_text_append(intomo_text *text, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Appends the n bytes at s. */
void intomo_text_append_bytes(intomo_text *text, const char *s, size_t n);

/* The text snprintf gives for "%.*g" with precision (1 to 17), and for
 * "%.*f" with decimals (0 to 9), into out (room for INTOMO_NUMBER_SIZE
 * bytes, NUL-terminated: %.9f of the largest double takes 320); returns its
 * length. The same characters, made
 * without printf's multiple-precision arithmetic where the value's
 * rounding is plain (printf itself decides the rest: near a tie, zero, a
 * value far from 1, infinities, NaN). */
enum { INTOMO_NUMBER_SIZE = 330 };
size_t intomo_format_general(double value, int precision, char *out);
size_t intomo_format_fixed(double value, int decimals, char *out);

/* Moves the text into *out (owned by the caller), or frees it and returns
 * INTOMO_ERR_NO_MEMORY naming `what` if an append failed. */
intomo_status intomo_text_finish(intomo_text *text, const char *what, intomo_bytes *out,
                                 intomo_error *err);

/* Length of the valid UTF-8 sequence at s (at most `left` bytes), or 0 when
 * the bytes there are not one (overlong, surrogate, beyond U+10FFFF,
 * truncated). */
size_t intomo_utf8_sequence_length(const unsigned char *s, size_t left);

#ifdef __cplusplus
}
#endif

#endif
