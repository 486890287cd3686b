/* intomo — a growing text buffer and UTF-8 checking for the writers. */
#include "core/text.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Room for at least n more bytes and a NUL; 0 (failed set) when out of memory. */
static int text_grow(intomo_text *t, size_t n) {
  const size_t wanted = t->capacity * 2 + n + 1024;
  char *bigger = realloc(t->data, wanted);
  if (!bigger) {
    t->failed = 1;
    return 0;
  }
  t->data = bigger;
  t->capacity = wanted;
  return 1;
}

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
    if (!text_grow(t, (size_t)n)) return;
  }
}

void intomo_text_append_bytes(intomo_text *t, const char *s, size_t n) {
  if (t->failed) return;
  if ((!t->data || t->size + n >= t->capacity) && !text_grow(t, n)) return;
  memcpy(t->data + t->size, s, n);
  t->size += n;
  t->data[t->size] = '\0';
}

/* --- numbers ----------------------------------------------------------------
 *
 * A double is scaled by a power of ten into the range of the digits wanted
 * and rounded to an integer, in long double (at least a 64-bit significand,
 * as x86's): 10^k is exact there for k <= 27, and the one product or
 * quotient is within half a unit of its 64th bit, so the scaled value is
 * within 2^-24 of the exact one while it stays below 2^40 (12 digits; more
 * go to printf). The nearest integer is then the correctly rounded one
 * unless the exact value may lie within 1e-6 of a half: that, and every case
 * the range does not hold, goes to snprintf, which is always right. Where
 * long double is no wider than double, snprintf does it all. */

/* 10^k, k = 0 .. 27, exact. */
static long double power_of_ten(int k) {
  long double p = 1.0L;
  for (int i = 0; i < k; i++) p *= 10.0L;
  return p;
}

/* |value| x 10^k (k may be negative) rounded to the nearest integer into
 * *rounded; 0 when k is out of the exact powers' range, the result above
 * 2^40, or the scaled value within 1e-6 of a half. */
static int scaled_round(double value, int k, unsigned long long *rounded) {
#if LDBL_MANT_DIG < 64
  (void)value;
  (void)rounded;
  return 0;
#endif
  if (k > 27 || k < -27) return 0;
  const long double magnitude = value < 0.0 ? -(long double)value : (long double)value;
  const long double scaled = k >= 0 ? magnitude * power_of_ten(k) : magnitude / power_of_ten(-k);
  if (!(scaled < 1099511627776.0L)) return 0; /* 2^40 */
  const long double whole = floorl(scaled), fraction = scaled - whole;
  if (fabsl(fraction - 0.5L) < 1e-6L) return 0;
  *rounded = (unsigned long long)whole + (fraction > 0.5L ? 1u : 0u);
  return 1;
}

/* The decimal digits of n (at least `least`, zero-padded) into out; their count. */
static size_t digits_of(unsigned long long n, size_t least, char *out) {
  char reversed[24];
  size_t count = 0;
  do {
    reversed[count++] = (char)('0' + n % 10u);
    n /= 10u;
  } while (n > 0u);
  while (count < least) reversed[count++] = '0';
  for (size_t i = 0; i < count; i++) out[i] = reversed[count - 1 - i];
  return count;
}

size_t intomo_format_fixed(double value, int decimals, char *out) {
  unsigned long long rounded;
  if (!isfinite(value) || decimals < 0 || decimals > 9 || !(fabs(value) < 1e9) ||
      !scaled_round(value, decimals, &rounded))
    return (size_t)snprintf(out, INTOMO_NUMBER_SIZE, "%.*f", decimals, value);
  size_t n = 0;
  if (signbit(value)) out[n++] = '-';
  char digits[24];
  const size_t count = digits_of(rounded, (size_t)decimals + 1, digits);
  const size_t whole = count - (size_t)decimals;
  memcpy(out + n, digits, whole);
  n += whole;
  if (decimals > 0) {
    out[n++] = '.';
    memcpy(out + n, digits + whole, (size_t)decimals);
    n += (size_t)decimals;
  }
  out[n] = '\0';
  return n;
}

size_t intomo_format_general(double value, int precision, char *out) {
  const double magnitude = fabs(value);
  if (!isfinite(value) || precision < 1 || precision > 17 || !(magnitude >= 1e-20) ||
      !(magnitude < 1e20))
    return (size_t)snprintf(out, INTOMO_NUMBER_SIZE, "%.*g", precision, value);
  /* the decimal exponent: log10's guess, corrected so that the digits
   * number exactly `precision` */
  int exponent = (int)floor(log10(magnitude));
  unsigned long long rounded = 0, low = 1, high;
  for (int i = 1; i < precision; i++) low *= 10u;
  high = low * 10u;
  int ok = scaled_round(value, precision - 1 - exponent, &rounded);
  if (ok && rounded < low) ok = scaled_round(value, precision - 1 - --exponent, &rounded);
  if (ok && rounded > high) ok = scaled_round(value, precision - 1 - ++exponent, &rounded);
  if (ok && rounded == high) { /* rounded up to the next power of ten */
    rounded = low;
    exponent++;
  }
  if (!ok || rounded < low || rounded >= high)
    return (size_t)snprintf(out, INTOMO_NUMBER_SIZE, "%.*g", precision, value);
  char digits[24];
  size_t count = digits_of(rounded, 1, digits);
  while (count > 1 && digits[count - 1] == '0') count--; /* %g drops trailing zeros */
  size_t n = 0;
  if (signbit(value)) out[n++] = '-';
  if (exponent < -4 || exponent >= precision) { /* d.ddde+XX */
    out[n++] = digits[0];
    if (count > 1) {
      out[n++] = '.';
      memcpy(out + n, digits + 1, count - 1);
      n += count - 1;
    }
    out[n++] = 'e';
    out[n++] = exponent < 0 ? '-' : '+';
    n += digits_of((unsigned long long)(exponent < 0 ? -exponent : exponent), 2, out + n);
  } else if (exponent < 0) { /* 0.000ddd */
    out[n++] = '0';
    out[n++] = '.';
    for (int i = -1; i > exponent; i--) out[n++] = '0';
    memcpy(out + n, digits, count);
    n += count;
  } else { /* ddd.ddd */
    const size_t whole = (size_t)exponent + 1;
    for (size_t i = 0; i < whole; i++) out[n++] = i < count ? digits[i] : '0';
    if (count > whole) {
      out[n++] = '.';
      memcpy(out + n, digits + whole, count - whole);
      n += count - whole;
    }
  }
  out[n] = '\0';
  return n;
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


/* The code point of the valid UTF-8 sequence of n bytes at s. */
static unsigned long utf8_code_point(const unsigned char *s, size_t n) {
  unsigned long cp = n == 1 ? s[0] : n == 2 ? (s[0] & 0x1Fu) : n == 3 ? (s[0] & 0x0Fu) : (s[0] & 0x07u);
  for (size_t i = 1; i < n; i++) cp = (cp << 6) | (s[i] & 0x3Fu);
  return cp;
}

/* A character a terminal must not be given as it is. */
static int terminal_unsafe(unsigned long cp) {
  return cp < 0x20 || cp == 0x7F || (cp >= 0x80 && cp <= 0x9F) || /* C0, DEL, C1 */
         cp == 0x061C ||                                          /* Arabic letter mark */
         cp == 0x200E || cp == 0x200F ||                          /* LRM, RLM */
         (cp >= 0x202A && cp <= 0x202E) ||                        /* LRE RLE PDF LRO RLO */
         (cp >= 0x2066 && cp <= 0x2069) ||                        /* LRI RLI FSI PDI */
         cp == 0x2028 || cp == 0x2029;                            /* line, paragraph */
}

size_t intomo_text_for_terminal(const char *text, char *out, size_t size) {
  if (!out || size == 0) return 0;
  size_t used = 0;
  const unsigned char *s = (const unsigned char *)(text ? text : "");
  size_t left = strlen((const char *)s);
  while (left > 0) {
    const size_t n = intomo_utf8_sequence_length(s, left);
    char piece[16];
    size_t piece_length;
    if (n == 0) {
      piece_length = (size_t)snprintf(piece, sizeof piece, "\\x%02X", s[0]);
    } else {
      const unsigned long cp = utf8_code_point(s, n);
      if (terminal_unsafe(cp)) {
        piece_length = cp < 0x100 ? (size_t)snprintf(piece, sizeof piece, "\\x%02lX", cp)
                                  : (size_t)snprintf(piece, sizeof piece, "\\u{%04lX}", cp);
      } else {
        memcpy(piece, s, n);
        piece_length = n;
      }
    }
    if (used + piece_length + 1 > size) break;
    memcpy(out + used, piece, piece_length);
    used += piece_length;
    s += n ? n : 1;
    left -= n ? n : 1;
  }
  out[used] = '\0';
  return used;
}
