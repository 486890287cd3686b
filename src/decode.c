/* intomo — stage 1: decode audio into mono samples with libsndfile. */
#include "intomo/decode.h"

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

/* A read-only view of bytes for sf_open_virtual. */
typedef struct memory_stream {
  const unsigned char *bytes;
  sf_count_t size;
  sf_count_t position;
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
  (void)ptr; (void)count; (void)user;
  return 0;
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

/* Reads the frame_count frames of channel (of channels) again from the start
 * of file into a new array. NULL when the file cannot seek back, reads fewer
 * frames or a non-finite sample the second time, or memory runs out. */
static float *read_one_channel(SNDFILE *file, int channels, int channel, size_t frame_count) {
  if (sf_seek(file, 0, SEEK_SET) != 0) return NULL;
  float *block = malloc(sizeof(float) * (size_t)DECODE_BLOCK_FRAMES * (size_t)channels);
  float *samples = malloc(sizeof(float) * frame_count);
  size_t count = 0;
  while (block && samples && count < frame_count) {
    sf_count_t want = frame_count - count < DECODE_BLOCK_FRAMES ? (sf_count_t)(frame_count - count)
                                                                : DECODE_BLOCK_FRAMES;
    sf_count_t got = sf_readf_float(file, block, want);
    if (got <= 0) break;
    for (sf_count_t f = 0; f < got; f++) {
      const float v = block[(size_t)f * (size_t)channels + (size_t)channel];
      if (!isfinite(v)) {
        free(block);
        free(samples);
        return NULL;
      }
      samples[count + (size_t)f] = v;
    }
    count += (size_t)got;
  }
  free(block);
  if (count != frame_count) {
    free(samples);
    return NULL;
  }
  return samples;
}

/* Reads every frame of an open SNDFILE, averaging channels; when the
 * average cancels, the loudest channel alone (out->single_channel). */
static intomo_status read_all_frames(SNDFILE *file, const SF_INFO *info,
                                     const char *name, double max_duration_s,
                                     intomo_audio *out, intomo_error *err) {
  const int channels = info->channels;
  const double max_frames = max_duration_s * info->samplerate;
  float *block = malloc(sizeof(float) * (size_t)DECODE_BLOCK_FRAMES * (size_t)channels);
  double *channel_energy = calloc((size_t)channels, sizeof(double));
  double mix_energy = 0.0;
  size_t capacity = info->frames > 0 && (uint64_t)info->frames < SIZE_MAX / sizeof(float)
                        ? (size_t)info->frames
                        : DECODE_BLOCK_FRAMES;
  float *samples = malloc(sizeof(float) * capacity);
  if (!block || !samples || !channel_energy) {
    free(block);
    free(samples);
    free(channel_energy);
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
      free(channel_energy);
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
        free(channel_energy);
        return intomo_error_set(err, INTOMO_ERR_NO_MEMORY,
                                "%s: out of memory decoding audio", display_name(name));
      }
      samples = bigger;
      capacity = grown;
    }
    for (sf_count_t f = 0; f < got; f++) {
      double sum = 0.0;
      for (int c = 0; c < channels; c++) {
        float v = block[(size_t)f * (size_t)channels + (size_t)c];
        if (!isfinite(v)) {
          free(block);
          free(samples);
          free(channel_energy);
          return intomo_error_set(err, INTOMO_ERR_FORMAT,
                                  "%s: the audio contains NaN or infinite samples (frame %lld)",
                                  display_name(name), (long long)(count + (size_t)f));
        }
        sum += v;
        channel_energy[c] += (double)v * v;
      }
      samples[count + (size_t)f] = (float)(sum / channels);
      mix_energy += (sum / channels) * (sum / channels);
    }
    count += (size_t)got;
  }
  free(block);
  int loudest = 0;
  for (int c = 1; c < channels; c++)
    if (channel_energy[c] > channel_energy[loudest]) loudest = c;
  const int cancelled = channels > 1 && channel_energy[loudest] > 0.0 &&
                        mix_energy < CANCELLED_MIX_RATIO * channel_energy[loudest] / channels;
  free(channel_energy);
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
  out->single_channel = -1;
  if (cancelled) {
    float *one = read_one_channel(file, channels, loudest, count);
    if (one) {
      free(samples);
      samples = one;
      out->single_channel = loudest;
    }
  }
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
  memory_stream stream = {bytes, (sf_count_t)byte_count, 0};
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
