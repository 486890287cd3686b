/* intomo — stage 1: decode audio into mono samples (libsndfile). */
#ifndef INTOMO_DECODE_H
#define INTOMO_DECODE_H

#include <stddef.h>

#include "intomo/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Mono audio. Plain data: the arrays belong to the struct and are released by
 * intomo_audio_destroy(). */
typedef struct intomo_audio {
  float *samples;             /* frame_count mono samples (channel average) */
  size_t frame_count;         /* samples per channel in the file */
  double sample_rate_hz;      /* 8000 .. 192000 */
  int channel_count_in_file;  /* channels averaged into samples, >= 1 */
  char format_name[64];       /* e.g. "WAV", "FLAC" (libsndfile's name) */
} intomo_audio;

/* Decodes the audio file at path; "-" reads standard input to its end first.
 * Any format libsndfile reads. Rejects: unreadable or empty files, non-audio
 * bytes, sample rates outside 8 kHz .. 192 kHz, NaN or infinite samples.
 * On success *out owns its samples (free with intomo_audio_destroy); on
 * failure *out is zeroed and err names path and the reason. */
intomo_status intomo_audio_decode_file(const char *path, intomo_audio *out,
                                       intomo_error *err);

/* The same from bytes in memory; name is used only in messages. The bytes are
 * not retained after the call. */
intomo_status intomo_audio_decode_memory(const void *bytes, size_t byte_count,
                                         const char *name, intomo_audio *out,
                                         intomo_error *err);

/* Frees what *audio owns and zeroes it. NULL and zeroed structs are fine. */
void intomo_audio_destroy(intomo_audio *audio);

#ifdef __cplusplus
}
#endif

#endif
