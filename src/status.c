/* intomo — status codes and per-call error messages. */
#include "intomo/status.h"

#include <stdarg.h>
#include <stdio.h>

#ifndef INTOMO_VERSION_STRING
#define INTOMO_VERSION_STRING "0.0.0"
#endif

const char *intomo_status_str(intomo_status status) {
  switch (status) {
    case INTOMO_OK: return "ok";
    case INTOMO_ERR_INVALID_ARGUMENT: return "invalid argument";
    case INTOMO_ERR_IO: return "input/output error";
    case INTOMO_ERR_FORMAT: return "unreadable audio";
    case INTOMO_ERR_NO_VOICE: return "no voiced sound";
    case INTOMO_ERR_FIT: return "fit failed";
    case INTOMO_ERR_NO_MEMORY: return "out of memory";
    case INTOMO_ERR_INTERNAL: return "internal error";
  }
  return "unknown status";
}

intomo_status intomo_error_set(intomo_error *err, intomo_status status,
                               const char *format, ...) {
  if (err) {
    va_list args;
    va_start(args, format);
    int n = vsnprintf(err->message, sizeof err->message, format, args);
    va_end(args);
    if (n < 0) err->message[0] = '\0';
    for (char *c = err->message; *c; c++) {
      if (*c == '\n' || *c == '\r') *c = ' ';
    }
  }
  return status;
}

const char *intomo_version(void) { return INTOMO_VERSION_STRING; }
