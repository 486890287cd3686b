/* intomo — stage 1: decode audio into mono samples with libsndfile. */
#include "intomo/decode.h"
#include "intomo/export.h"

#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

enum { DECODE_BLOCK_FRAMES = 4096 };
static const double DECODE_MIN_RATE_HZ = 8000.0;
static const double DECODE_MAX_RATE_HZ = 192000.0;
static const int DECODE_MAX_CHANNELS = 1024;
static const double DEFAULT_MAX_DURATION_S = 600.0;
static const size_t DEFAULT_MAX_INPUT_BYTES = (size_t)1 << 30;

/* Bytes in memory as a file for sf_open_virtual: a read-only view of the
 * caller's bytes (decoding), or a buffer that grows as libsndfile writes
 * (encoding; `buffer` is then owned and `bytes` points into it). */
typedef struct memory_stream {
  const unsigned char *bytes;
  sf_count_t size;
  sf_count_t position;
  unsigned char *buffer; /* writable streams only */
  sf_count_t capacity;
  int writable, failed;
} memory_stream;

static sf_count_t memory_get_length(void *user) {
  return ((memory_stream *)user)->size;
}

static sf_count_t memory_seek(sf_count_t offset, int whence, void *user) {
  memory_stream *m = user;
  sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m->position : m->size;
  sf_count_t target = base + offset;
  if (target < 0) target = 0;
  if (target > m->size) target = m->size;
  m->position = target;
  return m->position;
}

static sf_count_t memory_read(void *ptr, sf_count_t count, void *user) {
  memory_stream *m = user;
  sf_count_t left = m->size - m->position;
  if (count > left) count = left;
  if (count <= 0) return 0;
  memcpy(ptr, m->bytes + m->position, (size_t)count);
  m->position += count;
  return count;
}

static sf_count_t memory_write(const void *ptr, sf_count_t count, void *user) {
  memory_stream *m = user;
  if (!m->writable || count <= 0) return 0;
  const sf_count_t end = m->position + count;
  if (end > m->capacity) {
    sf_count_t capacity = m->capacity ? m->capacity : 65536;
    while (capacity < end) capacity *= 2;
    unsigned char *grown = realloc(m->buffer, (size_t)capacity);
    if (!grown) {
      m->failed = 1;
      return 0;
    }
    m->buffer = grown;
    m->bytes = grown;
    m->capacity = capacity;
  }
  memcpy(m->buffer + m->position, ptr, (size_t)count);
  m->position = end;
  if (end > m->size) m->size = end;
  return count;
}

static sf_count_t memory_tell(void *user) { return ((memory_stream *)user)->position; }

void intomo_audio_destroy(intomo_audio *audio) {
  if (!audio) return;
  free(audio->samples);
  memset(audio, 0, sizeof *audio);
}

static const char *display_name(const char *name) {
  return name && *name ? name : "(audio)";
}

/* The channels' average counts as cancelled (a phase-inverted channel) when
 * its energy is below this fraction of what the loudest channel would give
 * averaged with silent or uncorrelated others (its energy over the channel
 * count): -20 dB. */
static const double CANCELLED_MIX_RATIO = 0.01;

/* Reads the frames of an open SNDFILE from where it stands into a new array
 * (*samples_out, *count_out): the channels' average (channel -1) or one
 * channel. energy, when not NULL, has channels + 1 entries, zeroed: each
 * channel's energy is added to it, and the average's to energy[channels]. */
static intomo_status read_frames(SNDFILE *file, const SF_INFO *info, const char *name,
                                 double max_duration_s, int channel, double *energy,
                                 float **samples_out, size_t *count_out, intomo_error *err) {
  *samples_out = NULL;
  *count_out = 0;
  const int channels = info->channels;
  const double max_frames = max_duration_s * info->samplerate;
  float *block = malloc(sizeof(float) * (size_t)DECODE_BLOCK_FRAMES * (size_t)channels);
  size_t capacity = info->frames > 0 && (uint64_t)info->frames < SIZE_MAX / sizeof(float)
                        ? (size_t)info->frames
                        : DECODE_BLOCK_FRAMES;
  float *samples = malloc(sizeof(float) * capacity);
  if (!block || !samples) {
    free(block);
    free(samples);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory decoding audio",
                            display_name(name));
  }
  size_t count = 0;
  for (;;) {
    sf_count_t got = sf_readf_float(file, block, DECODE_BLOCK_FRAMES);
    if (got <= 0) break;
    if ((double)(count + (size_t)got) > max_frames) {
      free(block);
      free(samples);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: the audio is longer than the %g s limit (raise it with "
                              "--max-duration)",
                              display_name(name), max_duration_s);
    }
    if (count + (size_t)got > capacity) {
      size_t grown = capacity * 2 > count + (size_t)got ? capacity * 2 : count + (size_t)got;
      float *bigger = grown < SIZE_MAX / sizeof(float) ? realloc(samples, sizeof(float) * grown)
                                                       : NULL;
      if (!bigger) {
        free(block);
        free(samples);
        return intomo_error_set(err, INTOMO_ERR_NO_MEMORY,
                                "%s: out of memory decoding audio", display_name(name));
      }
      samples = bigger;
      capacity = grown;
    }
    for (sf_count_t f = 0; f < got; f++) {
      const float *frame = block + (size_t)f * (size_t)channels;
      double sum = 0.0;
      for (int c = 0; c < channels; c++) {
        if (!isfinite(frame[c])) {
          free(block);
          free(samples);
          return intomo_error_set(err, INTOMO_ERR_FORMAT,
                                  "%s: the audio contains NaN or infinite samples (frame %lld)",
                                  display_name(name), (long long)(count + (size_t)f));
        }
        sum += frame[c];
        if (energy) energy[c] += (double)frame[c] * frame[c];
      }
      const double mean = sum / channels;
      samples[count + (size_t)f] = channel < 0 ? (float)mean : frame[channel];
      if (energy) energy[channels] += mean * mean;
    }
    count += (size_t)got;
  }
  free(block);
  if (sf_error(file) != SF_ERR_NO_ERROR) {
    free(samples);
    return intomo_error_set(err, INTOMO_ERR_FORMAT, "%s: decoding failed: %s",
                            display_name(name), sf_strerror(file));
  }
  if (count == 0) {
    free(samples);
    return intomo_error_set(err, INTOMO_ERR_FORMAT, "%s: the audio has no samples",
                            display_name(name));
  }
  *samples_out = samples;
  *count_out = count;
  return INTOMO_OK;
}

/* Reads every frame of an open SNDFILE, averaging channels; when the average
 * cancels, the loudest channel alone, read again from the start
 * (out->single_channel). If that second read fails, the average stays. */
static intomo_status read_all_frames(SNDFILE *file, const SF_INFO *info,
                                     const char *name, double max_duration_s,
                                     intomo_audio *out, intomo_error *err) {
  const int channels = info->channels;
  /* Only several channels can cancel: a mono file is read without energies. */
  double *energy = channels > 1 ? calloc((size_t)channels + 1, sizeof(double)) : NULL;
  if (channels > 1 && !energy)
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory decoding audio",
                            display_name(name));
  float *samples = NULL;
  size_t count = 0;
  intomo_status status =
      read_frames(file, info, name, max_duration_s, -1, energy, &samples, &count, err);
  out->single_channel = -1;
  if (status == INTOMO_OK && energy) {
    int loudest = 0;
    for (int c = 1; c < channels; c++)
      if (energy[c] > energy[loudest]) loudest = c;
    if (energy[loudest] > 0.0 &&
        energy[channels] < CANCELLED_MIX_RATIO * energy[loudest] / channels &&
        sf_seek(file, 0, SEEK_SET) == 0) {
      float *one = NULL;
      size_t one_count = 0;
      intomo_error ignored;
      if (read_frames(file, info, name, max_duration_s, loudest, NULL, &one, &one_count,
                      &ignored) == INTOMO_OK &&
          one_count == count) {
        free(samples);
        samples = one;
        out->single_channel = loudest;
      } else {
        free(one);
      }
    }
  }
  free(energy);
  if (status != INTOMO_OK) return status;
  out->samples = samples;
  out->frame_count = count;
  return INTOMO_OK;
}

/* Checks what an open SNDFILE holds, then reads it into *out. */
static intomo_status decode_open(SNDFILE *file, const SF_INFO *info, const char *name,
                                 double max_duration_s, intomo_audio *out,
                                 intomo_error *err) {
  if (info->channels < 1 || info->channels > DECODE_MAX_CHANNELS)
    return intomo_error_set(err, INTOMO_ERR_FORMAT, "%s: unsupported channel count %d",
                            display_name(name), info->channels);
  if (info->samplerate < DECODE_MIN_RATE_HZ || info->samplerate > DECODE_MAX_RATE_HZ)
    return intomo_error_set(err, INTOMO_ERR_FORMAT,
                            "%s: sample rate %d Hz is outside 8000 .. 192000 Hz",
                            display_name(name), info->samplerate);
  if (info->frames > 0 && info->frames < SF_COUNT_MAX &&
      (double)info->frames > max_duration_s * info->samplerate)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: the audio lasts %.1f s, longer than the %g s limit (raise "
                            "it with --max-duration)",
                            display_name(name), (double)info->frames / info->samplerate,
                            max_duration_s);
  /* Float files are read as they are (no clipping to +-1). */
  sf_command(file, SFC_SET_NORM_FLOAT, NULL, SF_TRUE);
  intomo_status status = read_all_frames(file, info, name, max_duration_s, out, err);
  if (status != INTOMO_OK) return status;
  out->sample_rate_hz = info->samplerate;
  out->channel_count_in_file = info->channels;
  SF_FORMAT_INFO format_info;
  memset(&format_info, 0, sizeof format_info);
  format_info.format = info->format & SF_FORMAT_TYPEMASK;
  if (sf_command(NULL, SFC_GET_FORMAT_INFO, &format_info, sizeof format_info) == 0 &&
      format_info.extension) {
    snprintf(out->format_name, sizeof out->format_name, "%s", format_info.extension);
    for (char *c = out->format_name; *c; c++)
      if (*c >= 'a' && *c <= 'z') *c = (char)(*c - 'a' + 'A');
  } else {
    snprintf(out->format_name, sizeof out->format_name, "0x%x",
             (unsigned)(info->format & SF_FORMAT_TYPEMASK));
  }
  return INTOMO_OK;
}

static void resolve_options(const intomo_decode_options *given, intomo_decode_options *o) {
  memset(o, 0, sizeof *o);
  if (given) *o = *given;
  if (o->max_duration_s == 0.0) o->max_duration_s = DEFAULT_MAX_DURATION_S;
  if (o->max_input_bytes == 0) o->max_input_bytes = DEFAULT_MAX_INPUT_BYTES;
}

static intomo_status decode_memory(const void *bytes, size_t byte_count, const char *name,
                                   double max_duration_s, intomo_audio *out,
                                   intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output struct given");
  memset(out, 0, sizeof *out);
  if (!bytes && byte_count > 0)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "%s: no bytes given",
                            display_name(name));
  if (byte_count == 0)
    return intomo_error_set(err, INTOMO_ERR_FORMAT, "%s: the file is empty", display_name(name));
  memory_stream stream = {bytes, (sf_count_t)byte_count, 0, NULL, 0, 0, 0};
  SF_VIRTUAL_IO io = {memory_get_length, memory_seek, memory_read, memory_write, memory_tell};
  SF_INFO info;
  memset(&info, 0, sizeof info);
  SNDFILE *file = sf_open_virtual(&io, SFM_READ, &info, &stream);
  if (!file) {
    return intomo_error_set(err, INTOMO_ERR_FORMAT,
                            "%s: not a sound file libsndfile can read (%s)",
                            display_name(name), sf_strerror(NULL));
  }
  intomo_status status = decode_open(file, &info, name, max_duration_s, out, err);
  sf_close(file);
  if (status != INTOMO_OK) intomo_audio_destroy(out);
  return status;
}

intomo_status intomo_audio_decode_memory(const void *bytes, size_t byte_count,
                                         const char *name, intomo_audio *out,
                                         intomo_error *err) {
  return decode_memory(bytes, byte_count, name, DEFAULT_MAX_DURATION_S, out, err);
}

/* Reads a whole stream into memory. */
static intomo_status read_stream(FILE *stream, const char *name, size_t max_bytes,
                                 unsigned char **bytes, size_t *size, intomo_error *err) {
  size_t capacity = 1 << 16, used = 0;
  unsigned char *buffer = malloc(capacity);
  if (!buffer)
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
  for (;;) {
    if (used >= max_bytes) {
      free(buffer);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: more than %zu MiB of input; too long to read into memory",
                              name, max_bytes >> 20);
    }
    if (used == capacity) {
      unsigned char *bigger = capacity < SIZE_MAX / 2 ? realloc(buffer, capacity * 2) : NULL;
      if (!bigger) {
        free(buffer);
        return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
      }
      buffer = bigger;
      capacity *= 2;
    }
    size_t got = fread(buffer + used, 1, capacity - used, stream);
    used += got;
    if (got == 0) break;
  }
  if (ferror(stream)) {
    int saved = errno;
    free(buffer);
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot read: %s", name,
                            saved ? strerror(saved) : "read error");
  }
  *bytes = buffer;
  *size = used;
  return INTOMO_OK;
}

intomo_status intomo_audio_decode_file(const char *path, intomo_audio *out,
                                       intomo_error *err) {
  return intomo_audio_decode_file_with(path, NULL, out, err);
}

intomo_status intomo_audio_decode_file_with(const char *path,
                                            const intomo_decode_options *options,
                                            intomo_audio *out, intomo_error *err) {
  if (!out) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no output struct given");
  memset(out, 0, sizeof *out);
  if (!path || !*path)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no input file given");
  intomo_decode_options o;
  resolve_options(options, &o);
  if (!(o.max_duration_s > 0.0 && isfinite(o.max_duration_s)))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "the longest input must be a positive number of seconds");
  if (strcmp(path, "-") == 0) {
    /* A pipe cannot seek, which FLAC and Ogg need: read it all first. */
    unsigned char *bytes = NULL;
    size_t size = 0;
    errno = 0;
    intomo_status status = read_stream(stdin, "standard input", o.max_input_bytes, &bytes,
                                       &size, err);
    if (status != INTOMO_OK) return status;
    status = decode_memory(bytes, size, "standard input", o.max_duration_s, out, err);
    free(bytes);
    return status;
  }
  struct stat st;
  if (stat(path, &st) != 0)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (S_ISDIR(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is a directory, not an audio file", path);
  if (S_ISREG(st.st_mode) && st.st_size == 0)
    return intomo_error_set(err, INTOMO_ERR_FORMAT, "%s: the file is empty", path);
  FILE *probe = fopen(path, "rb");
  if (!probe)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  fclose(probe);
  SF_INFO info;
  memset(&info, 0, sizeof info);
  SNDFILE *file = sf_open(path, SFM_READ, &info);
  if (!file)
    return intomo_error_set(err, INTOMO_ERR_FORMAT,
                            "%s: not a sound file libsndfile can read (%s)", path,
                            sf_strerror(NULL));
  intomo_status status = decode_open(file, &info, path, o.max_duration_s, out, err);
  sf_close(file);
  if (status != INTOMO_OK) intomo_audio_destroy(out);
  return status;
}

intomo_status intomo_audio_encode_memory(const int16_t *samples, size_t frame_count,
                                         double rate_hz, intomo_audio_encoding encoding,
                                         intomo_bytes *out, intomo_error *err) {
  if (out) *out = (intomo_bytes){0};
  if (!out || (!samples && frame_count > 0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "encode: no samples or no output");
  if (!(rate_hz >= 8000.0 && rate_hz <= DECODE_MAX_RATE_HZ) || rate_hz != floor(rate_hz))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "encode: sample rate %g Hz is not a whole number from 8000 to 192000",
                            rate_hz);
  SF_INFO info = {0};
  info.samplerate = (int)rate_hz;
  info.channels = 1;
  info.format = encoding == INTOMO_ENCODING_FLAC         ? SF_FORMAT_FLAC | SF_FORMAT_PCM_16
                : encoding == INTOMO_ENCODING_OGG_VORBIS ? SF_FORMAT_OGG | SF_FORMAT_VORBIS
                                                         : SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  memory_stream sink = {0};
  sink.writable = 1;
  SF_VIRTUAL_IO io = {memory_get_length, memory_seek, memory_read, memory_write, memory_tell};
  SNDFILE *file = sf_open_virtual(&io, SFM_WRITE, &info, &sink);
  if (!file) {
    free(sink.buffer);
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "encode: libsndfile cannot write it: %s",
                            sf_strerror(NULL));
  }
  if (encoding == INTOMO_ENCODING_OGG_VORBIS) {
    double quality = 0.4; /* libsndfile's 0..1 scale: about 64 kbit/s for a voice */
    sf_command(file, SFC_SET_VBR_ENCODING_QUALITY, &quality, sizeof quality);
  }
  const sf_count_t written = sf_write_short(file, samples, (sf_count_t)frame_count);
  const int close_status = sf_close(file);
  if (written != (sf_count_t)frame_count || close_status != 0 || sink.failed) {
    free(sink.buffer);
    return intomo_error_set(err, sink.failed ? INTOMO_ERR_NO_MEMORY : INTOMO_ERR_INTERNAL,
                            "encode: writing %zu samples failed", frame_count);
  }
  out->data = sink.buffer;
  out->size = (size_t)sink.size;
  return INTOMO_OK;
}
