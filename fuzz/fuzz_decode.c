/* intomo fuzz harness: bytes -> intomo_audio_decode_memory.
 *
 * The input is the whole file: any container libsndfile reads (WAV, AIFF,
 * FLAC, Ogg, AU, ...) or none. On success the decoded audio must keep the
 * contract of decode.h (samples present and finite, rate 8 kHz .. 192 kHz,
 * at least one channel, the average or one of them, a format name); on failure *out must be zeroed and
 * the message one NUL-terminated line. A broken contract traps (a crash the
 * fuzzer keeps), otherwise nothing here stops the process. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "intomo/intomo.h"

#define FUZZ_HARNESS "fuzz_decode"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
const char *__lsan_default_suppressions(void);

/* LeakSanitizer: libvorbis (1.3.7, through libsndfile 1.2.0's Ogg/Vorbis
 * reader) leaks the vorbis_info_init block of a crafted Ogg file whose open
 * fails inside libsndfile; that is not intomo's to free (fuzz/README.md).
 * Only allocations made inside libvorbis are exempt. */
const char *__lsan_default_suppressions(void) { return "leak:libvorbis.so\n"; }


int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  intomo_audio audio;
  intomo_error err;
  memset(&err, 0, sizeof err);
  intomo_status status = intomo_audio_decode_memory(data, size, "fuzz.wav", &audio, &err);
  if (status != INTOMO_OK) {
    FUZZ_CHECK(is_zeroed(&audio, sizeof audio));
    FUZZ_CHECK(message_is_one_line(&err));
    FUZZ_CHECK(status == INTOMO_ERR_FORMAT || status == INTOMO_ERR_INVALID_ARGUMENT ||
               status == INTOMO_ERR_NO_MEMORY);
    return 0;
  }
  FUZZ_CHECK(audio.samples != NULL && audio.frame_count > 0);
  FUZZ_CHECK(audio.sample_rate_hz >= 8000.0 && audio.sample_rate_hz <= 192000.0);
  FUZZ_CHECK(audio.channel_count_in_file >= 1);
  FUZZ_CHECK(audio.single_channel >= -1 && audio.single_channel < audio.channel_count_in_file);
  FUZZ_CHECK(memchr(audio.format_name, '\0', sizeof audio.format_name) != NULL);
  FUZZ_CHECK((double)audio.frame_count <= 600.0 * audio.sample_rate_hz);
  /* Every sample is read (ASan checks the extent) and must be finite. */
  for (size_t i = 0; i < audio.frame_count; i++) FUZZ_CHECK(isfinite(audio.samples[i]));
  intomo_audio_destroy(&audio);
  FUZZ_CHECK(audio.samples == NULL && audio.frame_count == 0);
  return 0;
}
