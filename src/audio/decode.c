/* intomo — stage 1: decode audio into mono samples with libsndfile. */
#define _XOPEN_SOURCE 700
#include "intomo/audio/decode.h"

#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

enum { DECODE_BLOCK_FRAMES = 4096 };
static const int DECODE_MAX_CHANNELS = 1024;
static const double DEFAULT_MAX_DURATION_S = 600.0;
static const double MAX_DURATION_LIMIT_S = INTOMO_DECODE_MAX_DURATION_LIMIT_S;
/* The most mono samples held, whatever the duration: 600 s at 192 kHz (460
 * MB of floats; 40 minutes at 48 kHz, 2 hours at 16 kHz), so that the
 * samples and their analysis stay well under 1 GB. */
static const double MAX_FRAMES = 600.0 * INTOMO_SAMPLE_RATE_MAX_HZ;
/* A stream (standard input, a FIFO, a device) is read into memory, since
 * FLAC and Ogg must seek: at most this many bytes, and never more than the
 * longest input at the stream's own sample rate, channels and sample size
 * needs (its header is read first, from at most STREAM_HEADER_MAX_BYTES). */
static const size_t DEFAULT_MAX_INPUT_BYTES = (size_t)256 << 20;
enum { STREAM_FIRST_BYTES = 64 << 10, STREAM_HEADER_MAX_BYTES = 1 << 20 };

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

/* 1 when none of the n floats is an infinity or NaN: their exponent bits
 * ORed over lanes, without a branch a sample (the compiler's vector loop). */
static int all_finite(const float *x, size_t n) {
  enum { FINITE_LANES = 8 };
  uint32_t lanes[FINITE_LANES] = {0};
  size_t i = 0;
  for (; i + FINITE_LANES <= n; i += FINITE_LANES)
    for (size_t l = 0; l < FINITE_LANES; l++) {
      uint32_t bits;
      memcpy(&bits, x + i + l, sizeof bits);
      lanes[l] |= (uint32_t)((bits & 0x7f800000u) == 0x7f800000u);
    }
  uint32_t bad = 0;
  for (; i < n; i++) bad |= (uint32_t)!isfinite(x[i]);
  for (size_t l = 0; l < FINITE_LANES; l++) bad |= lanes[l];
  return bad == 0;
}

/* A mono file of 16-bit PCM in a container libsndfile reads with its PCM
 * codec is read as shorts and scaled here by 2^-15, as libsndfile's own
 * float read of it does (pcm.c: each short as a float times a float
 * 1/0x8000, with SFC_SET_NORM_FLOAT): the same floats bit for bit
 * (tests/test_decode.c), in a loop the compiler vectorises (libsndfile's
 * conversion, a sample at a time, was most of decoding a 10 s voice). */
static int reads_as_shorts(const SF_INFO *info) {
  if (info->channels != 1 || (info->format & SF_FORMAT_SUBMASK) != SF_FORMAT_PCM_16) return 0;
  switch (info->format & SF_FORMAT_TYPEMASK) {
    case SF_FORMAT_WAV:
    case SF_FORMAT_WAVEX:
    case SF_FORMAT_RF64:
    case SF_FORMAT_W64:
    case SF_FORMAT_AIFF:
    case SF_FORMAT_CAF:
    case SF_FORMAT_AU:
      return 1;
    default:
      return 0;
  }
}

static void scale_shorts(const short *in, sf_count_t n, float *out) {
  enum { SCALE_LANES = 8 };
  const float scale = 1.0f / 32768.0f;
  sf_count_t i = 0;
  for (; i + SCALE_LANES <= n; i += SCALE_LANES)
    for (int l = 0; l < SCALE_LANES; l++) out[i + l] = (float)in[i + l] * scale;
  for (; i < n; i++) out[i] = (float)in[i] * scale;
}

/* The got frames of block (channels interleaved) into out: the channels'
 * average, or one channel (channel >= 0); energy as read_frames says. The
 * index of the first frame holding a NaN or infinite sample, else -1. */
static sf_count_t mix_block(const float *block, sf_count_t got, int channels, int channel,
                            double *energy, float *out) {
  if (channels == 1) { /* the common case: a copy, then a check of the whole block */
    memcpy(out, block, sizeof(float) * (size_t)got);
    if (all_finite(block, (size_t)got)) return -1;
    for (sf_count_t f = 0; f < got; f++)
      if (!isfinite(block[f])) return f;
    return -1;
  }
  for (sf_count_t f = 0; f < got; f++) {
    const float *frame = block + (size_t)f * (size_t)channels;
    double sum = 0.0;
    for (int c = 0; c < channels; c++) {
      if (!isfinite(frame[c])) return f;
      sum += frame[c];
      if (energy) energy[c] += (double)frame[c] * frame[c];
    }
    const double mean = sum / channels;
    out[f] = channel < 0 ? (float)mean : frame[channel];
    if (energy) energy[channels] += mean * mean;
  }
  return -1;
}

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
  const double max_frames = fmin(max_duration_s * info->samplerate, MAX_FRAMES);
  const int shorts = reads_as_shorts(info);
  /* floats, or shorts (reads_as_shorts) */
  void *block = malloc(sizeof(float) * (size_t)DECODE_BLOCK_FRAMES * (size_t)channels);
  /* The header's frame count, when it has one within the limit (a stream's
   * may claim anything): the array grows otherwise. */
  size_t capacity = info->frames > 0 && (double)info->frames <= max_frames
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
    sf_count_t got = shorts ? sf_readf_short(file, block, DECODE_BLOCK_FRAMES)
                            : sf_readf_float(file, block, DECODE_BLOCK_FRAMES);
    if (got <= 0) break;
    if ((double)(count + (size_t)got) > max_frames) {
      free(block);
      free(samples);
      if (max_frames < max_duration_s * info->samplerate)
        return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                                "%s: the audio has more than %.0f million samples at %d Hz, "
                                "the most intomo holds (%.0f s at that rate; resample it lower)",
                                display_name(name), MAX_FRAMES / 1e6, info->samplerate,
                                MAX_FRAMES / info->samplerate);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: the audio is longer than the %g s limit (raise it with "
                              "--max-duration, up to %g s)",
                              display_name(name), max_duration_s, MAX_DURATION_LIMIT_S);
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
    sf_count_t bad = -1;
    if (shorts)
      scale_shorts(block, got, samples + count);
    else
      bad = mix_block(block, got, channels, channel, energy, samples + count);
    if (bad >= 0) {
      free(block);
      free(samples);
      return intomo_error_set(err, INTOMO_ERR_FORMAT,
                              "%s: the audio contains NaN or infinite samples (frame %lld)",
                              display_name(name), (long long)(count + (size_t)bad));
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

/* Reads channel of every frame again, from where the file stands, over the
 * count samples already read (in place: a long file is never held twice).
 * 1 when exactly count frames were read. */
static int read_channel_into(SNDFILE *file, const SF_INFO *info, int channel, float *samples,
                             size_t count) {
  float *block = malloc(sizeof(float) * (size_t)DECODE_BLOCK_FRAMES * (size_t)info->channels);
  if (!block) return 0;
  size_t done = 0;
  for (;;) {
    const sf_count_t got = sf_readf_float(file, block, DECODE_BLOCK_FRAMES);
    if (got <= 0) break;
    for (sf_count_t f = 0; f < got && done < count; f++)
      samples[done++] = block[(size_t)f * (size_t)info->channels + (size_t)channel];
    if (done >= count) break;
  }
  free(block);
  return done == count && sf_error(file) == SF_ERR_NO_ERROR;
}

/* Reads every frame of an open SNDFILE, averaging channels; when the average
 * cancels, the loudest channel alone, read again from the start over the
 * average (out->single_channel). If that second read fails, the file is
 * refused (its samples are then neither). */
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
      if (read_channel_into(file, info, loudest, samples, count)) {
        out->single_channel = loudest;
      } else {
        free(samples);
        samples = NULL;
        status = intomo_error_set(err, INTOMO_ERR_FORMAT,
                                  "%s: decoding failed reading channel %d again (the channels' "
                                  "average cancels)", display_name(name), loudest + 1);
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
  if (info->samplerate < INTOMO_SAMPLE_RATE_MIN_HZ || info->samplerate > INTOMO_SAMPLE_RATE_MAX_HZ)
    return intomo_error_set(err, INTOMO_ERR_FORMAT,
                            "%s: sample rate %d Hz is outside %d .. %d Hz",
                            display_name(name), info->samplerate, INTOMO_SAMPLE_RATE_MIN_HZ,
                            INTOMO_SAMPLE_RATE_MAX_HZ);
  if (info->frames > 0 && info->frames < SF_COUNT_MAX &&
      (double)info->frames > max_duration_s * info->samplerate)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: the audio lasts %.1f s, longer than the %g s limit (raise "
                            "it with --max-duration, up to %g s)",
                            display_name(name), (double)info->frames / info->samplerate,
                            max_duration_s, MAX_DURATION_LIMIT_S);
  if (info->frames > 0 && info->frames < SF_COUNT_MAX && (double)info->frames > MAX_FRAMES)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "%s: the audio has %.1f million samples (%.1f s at %d Hz), more "
                            "than the %.0f million intomo holds (resample it lower)",
                            display_name(name), (double)info->frames / 1e6,
                            (double)info->frames / info->samplerate, info->samplerate,
                            MAX_FRAMES / 1e6);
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

void intomo_decode_options_resolve(const intomo_decode_options *given, intomo_decode_options *o) {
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

/* The most bytes a second of the stream can take: its rate and channels
 * times the bytes of one sample of its encoding (4 for the compressed and
 * adaptive ones, which are never larger than 32-bit PCM). */
static double stream_bytes_per_second(const SF_INFO *info) {
  double bytes = 4.0;
  switch (info->format & SF_FORMAT_SUBMASK) {
    case SF_FORMAT_PCM_S8:
    case SF_FORMAT_PCM_U8:
    case SF_FORMAT_ULAW:
    case SF_FORMAT_ALAW: bytes = 1.0; break;
    case SF_FORMAT_PCM_16: bytes = 2.0; break;
    case SF_FORMAT_PCM_24: bytes = 3.0; break;
    case SF_FORMAT_DOUBLE: bytes = 8.0; break;
    default: break;
  }
  return (double)info->samplerate * info->channels * bytes;
}

/* Reads a stream (standard input, a FIFO, a device) into memory, never more
 * than max_bytes, nor more than max_duration_s of it needs once its header
 * says what it holds: the first bytes are tried as a sound file (64 KiB, then
 * twice as many, up to STREAM_HEADER_MAX_BYTES) before the rest is read;
 * bytes that no prefix of opens as sound are refused then, not read to their
 * end (cat /dev/zero | intomo fit - read 1 GiB before). */
static intomo_status read_stream(int fd, const char *name, double max_duration_s,
                                 size_t max_bytes, unsigned char **bytes, size_t *size,
                                 intomo_error *err) {
  size_t capacity = STREAM_FIRST_BYTES, used = 0, limit = max_bytes;
  size_t probe_at = STREAM_FIRST_BYTES;
  int known = 0, end = 0;
  unsigned char *buffer = malloc(capacity);
  if (!buffer) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
  for (;;) {
    /* Up to the next probe, or one byte past the limit (to tell "more"). */
    const size_t want = known ? limit + 1 : probe_at;
    while (!end && used < want) {
      if (used == capacity) {
        size_t grown = capacity * 2 < want ? capacity * 2 : want;
        if (grown <= capacity) grown = capacity + 1;
        unsigned char *bigger = realloc(buffer, grown);
        if (!bigger) {
          free(buffer);
          return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name);
        }
        buffer = bigger;
        capacity = grown;
      }
      const ssize_t got = read(fd, buffer + used, capacity - used);
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) {
        const int saved = errno;
        free(buffer);
        return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot read: %s", name,
                                strerror(saved));
      }
      if (got == 0) end = 1;
      used += (size_t)got;
    }
    if (!known) {
      memory_stream prefix = {buffer, (sf_count_t)used, 0, NULL, 0, 0, 0};
      SF_VIRTUAL_IO io = {memory_get_length, memory_seek, memory_read, memory_write, memory_tell};
      SF_INFO info;
      memset(&info, 0, sizeof info);
      SNDFILE *file = used ? sf_open_virtual(&io, SFM_READ, &info, &prefix) : NULL;
      if (file) {
        sf_close(file);
        known = 1;
        if (info.samplerate > 0 && info.channels > 0) {
          /* The header read, then the longest input at that rate, with room
           * for what may follow the samples (tags, a last page). */
          const double bound = (double)used + 1.05 * max_duration_s *
                                                  stream_bytes_per_second(&info) +
                               (double)STREAM_HEADER_MAX_BYTES;
          if (bound < (double)limit) limit = (size_t)bound;
        }
      } else if (end) {
        break; /* all of it: decode_memory says what it is */
      } else if (used >= STREAM_HEADER_MAX_BYTES) {
        free(buffer);
        return intomo_error_set(err, INTOMO_ERR_FORMAT,
                                "%s: not a sound file libsndfile can read (no sound file "
                                "header in its first %d KiB)",
                                name, STREAM_HEADER_MAX_BYTES >> 10);
      } else {
        probe_at *= 2;
      }
      continue;
    }
    if (used > limit) {
      free(buffer);
      if (limit < max_bytes)
        return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                                "%s: more bytes than %g s of its audio can take (%zu); longer "
                                "than the --max-duration limit",
                                name, max_duration_s, limit);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: more than %zu MiB of input; too long to read into memory",
                              name, max_bytes >> 20);
    }
    if (end) break;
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
  intomo_decode_options_resolve(options, &o);
  if (!(o.max_duration_s > 0.0 && o.max_duration_s <= MAX_DURATION_LIMIT_S))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "the longest input must be more than 0 and at most %g seconds "
                            "(got %g)",
                            MAX_DURATION_LIMIT_S, o.max_duration_s);
  const int from_stdin = strcmp(path, "-") == 0;
  struct stat st;
  if (!from_stdin && stat(path, &st) != 0)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (!from_stdin && S_ISDIR(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is a directory, not an audio file", path);
  if (!from_stdin && (S_ISBLK(st.st_mode) || S_ISSOCK(st.st_mode)))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is a %s, not an audio file", path,
                            S_ISBLK(st.st_mode) ? "block device" : "socket");
  if (from_stdin || !S_ISREG(st.st_mode)) {
    /* A stream: standard input, a FIFO (<(...) included) or a character
     * device. A pipe cannot seek, which FLAC and Ogg need: read it into
     * memory first, within the limits. */
    const char *name = from_stdin ? "standard input" : path;
    const int fd = from_stdin ? STDIN_FILENO : open(path, O_RDONLY | O_NOCTTY | O_CLOEXEC);
    if (fd < 0)
      return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    if (isatty(fd)) {
      if (!from_stdin) close(fd);
      return intomo_error_set(err, INTOMO_ERR_IO,
                              "%s: is a terminal; give a sound file (or pipe one into -)", name);
    }
    unsigned char *bytes = NULL;
    size_t size = 0;
    intomo_status status =
        read_stream(fd, name, o.max_duration_s, o.max_input_bytes, &bytes, &size, err);
    if (!from_stdin) close(fd);
    if (status != INTOMO_OK) return status;
    status = decode_memory(bytes, size, name, o.max_duration_s, out, err);
    free(bytes);
    return status;
  }
  if (st.st_size == 0)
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
  if (!(rate_hz >= INTOMO_SAMPLE_RATE_MIN_HZ && rate_hz <= INTOMO_SAMPLE_RATE_MAX_HZ) ||
      rate_hz != floor(rate_hz))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "encode: sample rate %g Hz is not a whole number from %d to %d",
                            rate_hz, INTOMO_SAMPLE_RATE_MIN_HZ, INTOMO_SAMPLE_RATE_MAX_HZ);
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
