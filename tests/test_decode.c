/* Tests of stage 1, decode: intomo_audio_decode_file, intomo_audio_decode_memory
 * and intomo_audio_destroy. Every input is generated here with libsndfile into a
 * temporary directory (under INTOMO_BUILD_DIR when set, else /tmp) that is
 * removed at the end. */
#define _POSIX_C_SOURCE 200809L

#include <ctype.h>
#include <math.h>
#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "intomo/audio/decode.h"

static const double PI = 3.14159265358979323846;
static const double SINE_HZ = 440.0;
static const double SINE_AMPLITUDE = 0.5;

/* ---- temporary files ---------------------------------------------------- */

#define MAX_TEMP_FILES 64
static char temp_dir[4096];
static char temp_files[MAX_TEMP_FILES][4200];
static int temp_file_count;

/* Returns temp_dir/name (and remembers it for clean-up). */
static const char *temp_path(const char *name) {
  for (int i = 0; i < temp_file_count; i++) {
    const char *slash = strrchr(temp_files[i], '/');
    if (slash && !strcmp(slash + 1, name)) return temp_files[i];
  }
  if (temp_file_count == MAX_TEMP_FILES) {
    fprintf(stderr, "test_decode: too many temporary files\n");
    exit(2);
  }
  char *path = temp_files[temp_file_count++];
  snprintf(path, sizeof temp_files[0], "%s/%s", temp_dir, name);
  return path;
}

static void make_temp_dir(void) {
  const char *base = getenv("INTOMO_BUILD_DIR");
  struct stat st;
  if (!base || !*base || stat(base, &st) != 0 || !S_ISDIR(st.st_mode)) base = "/tmp";
  snprintf(temp_dir, sizeof temp_dir, "%s/test_decode.XXXXXX", base);
  if (!mkdtemp(temp_dir)) {
    perror("test_decode: mkdtemp");
    exit(2);
  }
}

static void remove_temp_dir(void) {
  for (int i = 0; i < temp_file_count; i++) {
    struct stat st;
    if (stat(temp_files[i], &st) != 0) continue;
    if (S_ISDIR(st.st_mode))
      rmdir(temp_files[i]);
    else
      unlink(temp_files[i]);
  }
  if (rmdir(temp_dir) != 0) perror("test_decode: rmdir");
}

/* ---- generated signals -------------------------------------------------- */

typedef double (*signal_fn)(size_t frame, int channel, double rate_hz);

static double sine(size_t frame, int channel, double rate_hz) {
  (void)channel;
  return SINE_AMPLITUDE * sin(2.0 * PI * SINE_HZ * (double)frame / rate_hz);
}

/* Left: 0.5 sin + 0.3, right: -0.1. Mono average: 0.25 sin + 0.1. */
static double stereo(size_t frame, int channel, double rate_hz) {
  if (channel == 0) return 0.3 + sine(frame, 0, rate_hz);
  return -0.1;
}
static double stereo_mono(size_t frame, int channel, double rate_hz) {
  (void)channel;
  return 0.5 * (0.3 + sine(frame, 0, rate_hz) - 0.1);
}

/* Three channels 0.3, -0.3 and 0.6 sin: the average is 0.2 sin. */
static double three(size_t frame, int channel, double rate_hz) {
  return channel == 0 ? 0.3 : channel == 1 ? -0.3 : 1.2 * sine(frame, 0, rate_hz);
}
static double three_mono(size_t frame, int channel, double rate_hz) {
  (void)channel;
  return 0.4 * sine(frame, 0, rate_hz);
}

/* A phase-inverted pair: the average nearly cancels (5 % of the left), so
 * the louder channel is taken alone. Left louder, then right louder. */
static double inverted_left(size_t frame, int channel, double rate_hz) {
  return channel == 0 ? sine(frame, 0, rate_hz) : -0.9 * sine(frame, 0, rate_hz);
}
static double inverted_right(size_t frame, int channel, double rate_hz) {
  return channel == 1 ? sine(frame, 0, rate_hz) : -0.9 * sine(frame, 0, rate_hz);
}
/* Four channels, two inverted pairs of unequal levels: channel 2 is loudest. */
static double inverted_four(size_t frame, int channel, double rate_hz) {
  static const double gain[4] = {0.5, -0.5, 1.0, -0.95};
  return gain[channel] * sine(frame, 0, rate_hz);
}
/* A quiet right channel, inverted: the average is 0.4 sin, 8 dB down on the
 * left, not cancelled. */
static double weak_inverted(size_t frame, int channel, double rate_hz) {
  return channel == 0 ? sine(frame, 0, rate_hz) : -0.2 * sine(frame, 0, rate_hz);
}
static double weak_inverted_mono(size_t frame, int channel, double rate_hz) {
  (void)channel;
  return 0.4 * sine(frame, 0, rate_hz);
}

/* Beyond full scale: float files may hold it, and it must come through. */
static double loud(size_t frame, int channel, double rate_hz) {
  (void)channel;
  return 3.0 * sine(frame, 0, rate_hz);
}

/* Writes frames of fn at rate_hz with channels channels in format. */
static int write_signal(const char *path, int format, int rate_hz, int channels, size_t frames,
                        signal_fn fn) {
  SF_INFO info;
  memset(&info, 0, sizeof info);
  info.samplerate = rate_hz;
  info.channels = channels;
  info.format = format;
  if (!sf_format_check(&info)) {
    fprintf(stderr, "test_decode: libsndfile cannot write format 0x%x at %d Hz\n", format,
            rate_hz);
    return 0;
  }
  SNDFILE *file = sf_open(path, SFM_WRITE, &info);
  if (!file) {
    fprintf(stderr, "test_decode: %s: %s\n", path, sf_strerror(NULL));
    return 0;
  }
  double *data = malloc(sizeof(double) * (frames * (size_t)channels + 1));
  if (!data) {
    sf_close(file);
    return 0;
  }
  for (size_t f = 0; f < frames; f++)
    for (int c = 0; c < channels; c++) data[f * (size_t)channels + (size_t)c] = fn(f, c, rate_hz);
  sf_count_t written = sf_writef_double(file, data, (sf_count_t)frames);
  free(data);
  int closed = sf_close(file) == 0;
  return closed && written == (sf_count_t)frames;
}

/* A float WAV with raw values (NaN and infinities included): written with
 * libsndfile's float path, which stores the bits as given. */
static int write_raw_float_wav(const char *path, const float *values, size_t count) {
  SF_INFO info;
  memset(&info, 0, sizeof info);
  info.samplerate = 16000;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
  SNDFILE *file = sf_open(path, SFM_WRITE, &info);
  if (!file) return 0;
  sf_count_t written = sf_writef_float(file, values, (sf_count_t)count);
  return sf_close(file) == 0 && written == (sf_count_t)count;
}

static int write_bytes(const char *path, const void *bytes, size_t length) {
  FILE *stream = fopen(path, "wb");
  if (!stream) return 0;
  int ok = fwrite(bytes, 1, length, stream) == length;
  return fclose(stream) == 0 && ok;
}

static int write_text(const char *path, const char *text) {
  return write_bytes(path, text, strlen(text));
}

static unsigned char *read_bytes(const char *path, size_t *size) {
  FILE *stream = fopen(path, "rb");
  if (!stream) return NULL;
  unsigned char *bytes = NULL;
  size_t used = 0, capacity = 0;
  for (;;) {
    if (used == capacity) {
      capacity = capacity ? capacity * 2 : 65536;
      unsigned char *bigger = realloc(bytes, capacity);
      if (!bigger) {
        free(bytes);
        fclose(stream);
        return NULL;
      }
      bytes = bigger;
    }
    size_t got = fread(bytes + used, 1, capacity - used, stream);
    used += got;
    if (got == 0) break;
  }
  fclose(stream);
  *size = used;
  return bytes;
}

/* ---- checks ------------------------------------------------------------- */

static int contains_ignoring_case(const char *haystack, const char *needle) {
  size_t n = strlen(needle);
  for (const char *h = haystack; *h; h++) {
    size_t i = 0;
    while (i < n && h[i] && tolower((unsigned char)h[i]) == tolower((unsigned char)needle[i])) i++;
    if (i == n) return 1;
  }
  return 0;
}

static int is_zeroed(const intomo_audio *audio) {
  return audio->samples == NULL && audio->frame_count == 0 && audio->sample_rate_hz == 0.0 &&
         audio->channel_count_in_file == 0 && audio->format_name[0] == '\0';
}

/* Fills *audio with junk (but no pointer the decoder could free). */
static void scribble(intomo_audio *audio) {
  memset(audio, 0, sizeof *audio);
  audio->frame_count = 12345;
  audio->sample_rate_hz = 1.0;
  audio->channel_count_in_file = 7;
  snprintf(audio->format_name, sizeof audio->format_name, "junk");
}

/* Decodes the file at `path` given as standard input ("-") into audio,
 * scribbled on first; with options when not NULL. */
static intomo_status decode_as_stdin(const char *path, const intomo_decode_options *options,
                                     intomo_audio *audio, intomo_error *err) {
  CHECK(freopen(path, "rb", stdin) != NULL);
  scribble(audio);
  return options ? intomo_audio_decode_file_with("-", options, audio, err)
                 : intomo_audio_decode_file("-", audio, err);
}

/* Checks a decoded signal against expected(frame) for every frame. */
static void check_audio(const char *label, const intomo_audio *audio, size_t frames, int rate_hz,
                        int channels, const char *format, signal_fn expected, double tolerance) {
  CHECK(audio->samples != NULL);
  CHECK_NEAR(audio->frame_count, frames, 0);
  CHECK_NEAR(audio->sample_rate_hz, rate_hz, 0);
  CHECK_NEAR(audio->channel_count_in_file, channels, 0);
  CHECK(audio->format_name[0] != '\0');
  CHECK(strlen(audio->format_name) < sizeof audio->format_name);
  CHECK_CONTAINS(audio->format_name, format);
  if (!audio->samples || audio->frame_count != frames) {
    fprintf(stderr, "  (in %s)\n", label);
    return;
  }
  double worst = 0.0;
  size_t worst_frame = 0;
  for (size_t f = 0; f < frames; f++) {
    double error = fabs((double)audio->samples[f] - expected(f, 0, rate_hz));
    if (!(error <= worst)) {
      worst = error;
      worst_frame = f;
    }
  }
  if (!(worst <= tolerance))
    fprintf(stderr, "  %s: worst error %.3g at frame %zu\n", label, worst, worst_frame);
  CHECK_NEAR(worst, 0.0, tolerance);
  /* A few spot values, as a readable cross-check. */
  size_t quarter = (size_t)llround((double)rate_hz / SINE_HZ / 4.0); /* first crest */
  if (quarter < frames)
    CHECK_NEAR(audio->samples[quarter], expected(quarter, 0, rate_hz), tolerance);
  CHECK_NEAR(audio->samples[0], expected(0, 0, rate_hz), tolerance);
  CHECK_NEAR(audio->samples[frames - 1], expected(frames - 1, 0, rate_hz), tolerance);
}

/* Decodes path and checks it; returns nothing, counts through CHECK. */
static void check_file(const char *name, int format, int rate_hz, int channels, size_t frames,
                       signal_fn written, signal_fn expected, const char *format_name,
                       double tolerance) {
  const char *path = temp_path(name);
  int ok = write_signal(path, format, rate_hz, channels, frames, written);
  CHECK(ok);
  if (!ok) return;
  intomo_audio audio;
  intomo_error err;
  scribble(&audio);
  intomo_status status = intomo_audio_decode_file(path, &audio, &err);
  CHECK_STATUS(status, INTOMO_OK);
  if (status != INTOMO_OK) {
    fprintf(stderr, "  %s: %s\n", name, err.message);
    return;
  }
  check_audio(name, &audio, frames, rate_hz, channels, format_name, expected, tolerance);
  CHECK_NEAR(audio.single_channel, -1, 0); /* the channels' average */
  intomo_audio_destroy(&audio);
  CHECK(is_zeroed(&audio));
}

/* Decoding path must fail with status (or any failure when status is
 * INTOMO_OK), leave out zeroed and name `named` in the message. */
static void check_failure(const char *path, intomo_status expected, const char *named,
                          intomo_error *err) {
  intomo_audio audio;
  scribble(&audio);
  memset(err, 0, sizeof *err);
  intomo_status status = intomo_audio_decode_file(path, &audio, err);
  if (expected == INTOMO_OK)
    CHECK(status != INTOMO_OK);
  else
    CHECK_STATUS(status, expected);
  CHECK(is_zeroed(&audio));
  CHECK(err->message[0] != '\0');
  CHECK(strchr(err->message, '\n') == NULL);
  if (named) CHECK_CONTAINS(err->message, named);
  intomo_audio_destroy(&audio);
}

/* ---- tests -------------------------------------------------------------- */

static const double TOL_PCM8 = 1.0 / 64.0;
static const double TOL_PCM16 = 2.0 / 32768.0;
static const double TOL_PCM24 = 2.0 / 8388608.0;
static const double TOL_FLOAT = 1e-6;

static void test_formats(void) {
  const int wav16 = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  check_file("sine-44k-pcm16.wav", wav16, 44100, 1, 11025, sine, sine, "WAV", TOL_PCM16);
  check_file("sine-44k-float.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 44100, 1, 11025, sine, sine,
             "WAV", TOL_FLOAT);
  check_file("sine-44k-pcm16.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 44100, 1, 11025, sine,
             sine, "FLAC", TOL_PCM16);
  check_file("sine-48k-pcm24.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_24, 48000, 1, 12000, sine,
             sine, "FLAC", TOL_PCM24);
  check_file("sine-48k-pcm24.aiff", SF_FORMAT_AIFF | SF_FORMAT_PCM_24, 48000, 1, 12000, sine,
             sine, "AIFF", TOL_PCM24);
  check_file("sine-22k-u8.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_U8, 22050, 1, 5000, sine, sine,
             "WAV", TOL_PCM8);
  check_file("stereo-44k.wav", wav16, 44100, 2, 11025, stereo, stereo_mono, "WAV", TOL_PCM16);
  check_file("three-44k.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 44100, 3, 4410, three,
             three_mono, "WAV", TOL_FLOAT);
  /* Rates at and between the limits. */
  check_file("sine-8k.wav", wav16, 8000, 1, 2000, sine, sine, "WAV", TOL_PCM16);
  check_file("sine-96k.wav", wav16, 96000, 1, 24000, sine, sine, "WAV", TOL_PCM16);
  check_file("sine-192k.wav", wav16, 192000, 1, 48000, sine, sine, "WAV", TOL_PCM16);
  check_file("sine-192k.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 192000, 1, 48000, sine, sine,
             "FLAC", TOL_PCM16);
  /* Float samples beyond +-1 are kept as they are, not clipped. */
  check_file("loud-float.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 16000, 1, 4000, loud, loud,
             "WAV", TOL_FLOAT * 3.0);
  /* A single frame is still audio. */
  check_file("one-frame.wav", wav16, 16000, 1, 1, sine, sine, "WAV", TOL_PCM16);
}

/* Every 16-bit value, in mono 16-bit PCM of each container intomo reads as
 * shorts (and of FLAC, which it does not): intomo's samples are libsndfile's
 * own float read of the file (normalised) bit for bit. */
static void test_pcm16_same_as_libsndfile(void) {
  static const struct {
    const char *name;
    int format;
  } files[] = {
      {"all16.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16},
      {"all16-ex.wav", SF_FORMAT_WAVEX | SF_FORMAT_PCM_16},
      {"all16.aiff", SF_FORMAT_AIFF | SF_FORMAT_PCM_16},
      {"all16.caf", SF_FORMAT_CAF | SF_FORMAT_PCM_16},
      {"all16.au", SF_FORMAT_AU | SF_FORMAT_PCM_16},
      {"all16.w64", SF_FORMAT_W64 | SF_FORMAT_PCM_16},
      {"all16.rf64", SF_FORMAT_RF64 | SF_FORMAT_PCM_16},
      {"all16.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16},
  };
  /* -32768 .. 32767 and back, longer than one read block */
  enum { VALUES = 65536, FRAMES = 2 * VALUES + 7 };
  short *shorts = malloc(FRAMES * sizeof *shorts);
  float *expected = malloc(FRAMES * sizeof *expected);
  CHECK(shorts && expected);
  if (!shorts || !expected) {
    free(shorts);
    free(expected);
    return;
  }
  for (size_t i = 0; i < FRAMES; i++)
    shorts[i] = (short)(i < VALUES ? (long)i - 32768 : 32767 - (long)(i - VALUES) % VALUES);
  for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
    const char *path = temp_path(files[k].name);
    SF_INFO info = {.samplerate = 44100, .channels = 1, .format = files[k].format};
    SNDFILE *file = sf_open(path, SFM_WRITE, &info);
    CHECK(file != NULL);
    if (!file) continue;
    CHECK(sf_writef_short(file, shorts, FRAMES) == FRAMES);
    sf_close(file);
    memset(&info, 0, sizeof info);
    file = sf_open(path, SFM_READ, &info);
    CHECK(file != NULL);
    if (!file) continue;
    sf_command(file, SFC_SET_NORM_FLOAT, NULL, SF_TRUE);
    CHECK(sf_readf_float(file, expected, FRAMES) == FRAMES);
    sf_close(file);
    intomo_audio audio;
    intomo_error err;
    const intomo_status status = intomo_audio_decode_file(path, &audio, &err);
    CHECK(status == INTOMO_OK && audio.frame_count == FRAMES);
    if (status != INTOMO_OK) {
      fprintf(stderr, "test_decode: %s: %s\n", files[k].name, err.message);
      continue;
    }
    const int same = audio.frame_count == FRAMES &&
                     memcmp(audio.samples, expected, FRAMES * sizeof *expected) == 0;
    if (!same) fprintf(stderr, "test_decode: %s: not libsndfile's floats\n", files[k].name);
    CHECK(same);
    intomo_audio_destroy(&audio);
  }
  free(shorts);
  free(expected);
}

static void test_ogg(void) {
  SF_INFO probe;
  memset(&probe, 0, sizeof probe);
  probe.samplerate = 44100;
  probe.channels = 1;
  probe.format = SF_FORMAT_OGG | SF_FORMAT_VORBIS;
  if (!sf_format_check(&probe)) {
    printf("decode: libsndfile has no Ogg Vorbis; skipping the Ogg checks\n");
    return;
  }
  const char *path = temp_path("sine.ogg");
  const size_t frames = 44100;
  CHECK(write_signal(path, probe.format, 44100, 1, frames, sine));
  /* Over standard input: Ogg needs the seekable in-memory copy. */
  intomo_audio audio;
  intomo_error err;
  intomo_status status = decode_as_stdin(path, NULL, &audio, &err);
  CHECK_STATUS(status, INTOMO_OK);
  if (status != INTOMO_OK) {
    fprintf(stderr, "  ogg over stdin: %s\n", err.message);
    return;
  }
  CHECK_NEAR(audio.frame_count, frames, 0);
  CHECK_NEAR(audio.sample_rate_hz, 44100, 0);
  CHECK_CONTAINS(audio.format_name, "OG");
  /* Lossy: compare the level and the correlation with the sine, not samples. */
  double power = 0.0, dot = 0.0, sine_power = 0.0;
  for (size_t f = 0; f < audio.frame_count; f++) {
    double s = sine(f, 0, 44100.0);
    power += (double)audio.samples[f] * audio.samples[f];
    dot += s * audio.samples[f];
    sine_power += s * s;
  }
  double n = (double)audio.frame_count;
  CHECK_NEAR(sqrt(power / n), SINE_AMPLITUDE / sqrt(2.0), 0.02);
  CHECK_NEAR(dot / sqrt(power * sine_power), 1.0, 0.01);
  intomo_audio_destroy(&audio);
}

/* Channels whose average cancels: the loudest channel alone, from a file
 * (WAV, FLAC: re-read after a seek) and from memory; a weaker inverted
 * channel is still averaged. */
static void test_cancelling_channels(void) {
  static const struct {
    const char *name;
    int format, channels;
    signal_fn written;
    int expected_channel;
  } cases[] = {
      {"inverted-left.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 2, inverted_left, 0},
      {"inverted-right.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 2, inverted_right, 1},
      {"inverted-right.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 2, inverted_right, 1},
      {"inverted-four.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 4, inverted_four, 2},
  };
  const int rate = 22050;
  const size_t frames = 11025; /* several read blocks */
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    const char *path = temp_path(cases[i].name);
    CHECK(write_signal(path, cases[i].format, rate, cases[i].channels, frames,
                       cases[i].written));
    const char *format_name = (cases[i].format & SF_FORMAT_TYPEMASK) == SF_FORMAT_FLAC
                                  ? "FLAC" : "WAV";
    const double tolerance = (cases[i].format & SF_FORMAT_SUBMASK) == SF_FORMAT_FLOAT
                                 ? TOL_FLOAT : TOL_PCM16;
    intomo_audio audio;
    intomo_error err;
    scribble(&audio);
    CHECK_STATUS(intomo_audio_decode_file(path, &audio, &err), INTOMO_OK);
    check_audio(cases[i].name, &audio, frames, rate, cases[i].channels, format_name, sine,
                tolerance);
    CHECK_NEAR(audio.single_channel, cases[i].expected_channel, 0);
    intomo_audio_destroy(&audio);
    size_t size = 0;
    unsigned char *bytes = read_bytes(path, &size);
    CHECK(bytes != NULL);
    scribble(&audio);
    CHECK_STATUS(intomo_audio_decode_memory(bytes, size, cases[i].name, &audio, &err), INTOMO_OK);
    check_audio(cases[i].name, &audio, frames, rate, cases[i].channels, format_name, sine,
                tolerance);
    CHECK_NEAR(audio.single_channel, cases[i].expected_channel, 0);
    intomo_audio_destroy(&audio);
    free(bytes);
  }
  check_file("weak-inverted.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, rate, 2, frames,
             weak_inverted, weak_inverted_mono, "WAV", TOL_PCM16);
}

static void test_stdin_and_memory(void) {
  /* A FLAC longer than any small read buffer (about 1.3 MB of samples). */
  const char *path = temp_path("stdin-96k.flac");
  const int rate = 96000;
  const size_t frames = 96000 * 7;
  CHECK(write_signal(path, SF_FORMAT_FLAC | SF_FORMAT_PCM_16, rate, 1, frames, sine));

  intomo_audio audio;
  intomo_error err;
  intomo_status status = decode_as_stdin(path, NULL, &audio, &err);
  CHECK_STATUS(status, INTOMO_OK);
  if (status == INTOMO_OK) {
    check_audio("FLAC over stdin", &audio, frames, rate, 1, "FLAC", sine, TOL_PCM16);
    intomo_audio_destroy(&audio);
  } else {
    fprintf(stderr, "  FLAC over stdin: %s\n", err.message);
  }

  /* Standard input that holds no audio fails and says it was standard input. */
  const char *text = temp_path("stdin.txt");
  CHECK(write_text(text, "this is not audio\n"));
  CHECK_STATUS(decode_as_stdin(text, NULL, &audio, &err), INTOMO_ERR_FORMAT);
  CHECK(is_zeroed(&audio));
  CHECK(contains_ignoring_case(err.message, "standard input") ||
        contains_ignoring_case(err.message, "stdin") || strstr(err.message, "-") != NULL);
  CHECK(decode_as_stdin("/dev/null", NULL, &audio, &err) != INTOMO_OK);
  CHECK(is_zeroed(&audio));

  /* The same FLAC bytes from memory. */
  size_t size = 0;
  unsigned char *bytes = read_bytes(path, &size);
  CHECK(bytes != NULL && size > 1000);
  if (bytes) {
    scribble(&audio);
    status = intomo_audio_decode_memory(bytes, size, "memory.flac", &audio, &err);
    CHECK_STATUS(status, INTOMO_OK);
    if (status == INTOMO_OK) {
      check_audio("FLAC from memory", &audio, frames, rate, 1, "FLAC", sine, TOL_PCM16);
      intomo_audio_destroy(&audio);
    }
    /* A truncated copy fails cleanly or decodes fewer frames, never more. */
    scribble(&audio);
    status = intomo_audio_decode_memory(bytes, size / 2, "half.flac", &audio, &err);
    if (status == INTOMO_OK) {
      CHECK(audio.frame_count > 0 && audio.frame_count < frames);
    } else {
      CHECK(is_zeroed(&audio));
      CHECK_CONTAINS(err.message, "half.flac");
    }
    intomo_audio_destroy(&audio);
    /* Only the header. */
    scribble(&audio);
    CHECK(intomo_audio_decode_memory(bytes, 12, "header.flac", &audio, &err) != INTOMO_OK);
    CHECK(is_zeroed(&audio));
    CHECK_CONTAINS(err.message, "header.flac");
    free(bytes);
  }

  /* Memory that is not audio, and no memory at all. */
  static const char junk[] = "RIFF....WAVEnot really a wave file at all";
  scribble(&audio);
  CHECK_STATUS(intomo_audio_decode_memory(junk, sizeof junk, "junk.wav", &audio, &err),
               INTOMO_ERR_FORMAT);
  CHECK(is_zeroed(&audio));
  CHECK_CONTAINS(err.message, "junk.wav");
  scribble(&audio);
  CHECK(intomo_audio_decode_memory(junk, 0, "nothing.wav", &audio, &err) != INTOMO_OK);
  CHECK(is_zeroed(&audio));
  CHECK_CONTAINS(err.message, "nothing.wav");
  scribble(&audio);
  CHECK(intomo_audio_decode_memory(NULL, 100, "null.wav", &audio, &err) != INTOMO_OK);
  CHECK(is_zeroed(&audio));
}

static void test_errors(void) {
  intomo_error err;

  /* A missing file. */
  const char *missing = temp_path("does-not-exist.wav");
  check_failure(missing, INTOMO_ERR_IO, missing, &err);

  /* A directory. */
  const char *dir = temp_path("a-directory.wav");
  CHECK(mkdir(dir, 0700) == 0);
  check_failure(dir, INTOMO_OK, dir, &err);

  /* An empty file. */
  const char *empty = temp_path("empty.wav");
  CHECK(write_text(empty, ""));
  check_failure(empty, INTOMO_OK, empty, &err);

  /* Text named .wav. */
  const char *text = temp_path("text.wav");
  CHECK(write_text(text, "Hello, this is plain text and not a RIFF file.\n"));
  check_failure(text, INTOMO_ERR_FORMAT, text, &err);

  /* A truncated WAV header. */
  static const unsigned char riff_bytes[] = {'R', 'I', 'F', 'F', 0x24, 0x08, 0, 0,
                                             'W', 'A', 'V', 'E', 'f', 'm', 't', ' '};
  const char *riff = temp_path("truncated.wav");
  CHECK(write_bytes(riff, riff_bytes, sizeof riff_bytes));
  check_failure(riff, INTOMO_OK, riff, &err);

  /* Float WAVs holding NaN, +Inf and -Inf. */
  float values[256];
  for (int i = 0; i < 256; i++) values[i] = (float)(0.25 * sin(0.1 * i));
  const float bad_values[3] = {NAN, INFINITY, -INFINITY};
  const char *bad_names[3] = {"nan.wav", "inf.wav", "minus-inf.wav"};
  for (int k = 0; k < 3; k++) {
    float copy[256];
    memcpy(copy, values, sizeof copy);
    copy[100] = bad_values[k];
    const char *path = temp_path(bad_names[k]);
    CHECK(write_raw_float_wav(path, copy, 256));
    check_failure(path, INTOMO_OK, path, &err);
    CHECK(contains_ignoring_case(err.message, "nan") ||
          contains_ignoring_case(err.message, "finite"));
    if (!(contains_ignoring_case(err.message, "nan") ||
          contains_ignoring_case(err.message, "finite")))
      fprintf(stderr, "  %s: message \"%s\"\n", bad_names[k], err.message);
  }
  /* The same file without the bad value decodes. */
  const char *good = temp_path("finite.wav");
  CHECK(write_raw_float_wav(good, values, 256));
  intomo_audio audio;
  scribble(&audio);
  CHECK_STATUS(intomo_audio_decode_file(good, &audio, &err), INTOMO_OK);
  CHECK_NEAR(audio.frame_count, 256, 0);
  if (audio.samples && audio.frame_count == 256) CHECK_NEAR(audio.samples[100], values[100], 0);
  intomo_audio_destroy(&audio);

  /* Sample rates outside 8 kHz .. 192 kHz are refused, with the path. */
  const char *slow = temp_path("rate-4k.wav");
  CHECK(write_signal(slow, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 4000, 1, 1000, sine));
  check_failure(slow, INTOMO_OK, slow, &err);
  CHECK_CONTAINS(err.message, "4000");
  const char *fast = temp_path("rate-384k.wav");
  CHECK(write_signal(fast, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 384000, 1, 1000, sine));
  check_failure(fast, INTOMO_OK, fast, &err);
  CHECK_CONTAINS(err.message, "384000");

  /* A WAV header with no samples. */
  const char *no_frames = temp_path("no-frames.wav");
  CHECK(write_signal(no_frames, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 1, 0, sine));
  check_failure(no_frames, INTOMO_OK, no_frames, &err);

  /* Bad arguments fail without crashing; a NULL err is allowed. */
  scribble(&audio);
  CHECK(intomo_audio_decode_file(NULL, &audio, &err) != INTOMO_OK);
  CHECK(is_zeroed(&audio));
  scribble(&audio);
  CHECK(intomo_audio_decode_file("", &audio, &err) != INTOMO_OK);
  CHECK(is_zeroed(&audio));
  CHECK(intomo_audio_decode_file(good, NULL, &err) != INTOMO_OK);
  scribble(&audio);
  CHECK(intomo_audio_decode_file(missing, &audio, NULL) != INTOMO_OK);
  CHECK(is_zeroed(&audio));
  scribble(&audio);
  CHECK_STATUS(intomo_audio_decode_file(good, &audio, NULL), INTOMO_OK);
  intomo_audio_destroy(&audio);
}

/* The limits (issue 25): --max-duration at most an hour; a stream read only
 * as far as --max-duration of its format takes; bytes with no sound header
 * in their first MiB refused without reading the rest. */
static void test_limits(void) {
  intomo_audio audio;
  intomo_error err;
  const char *path = temp_path("limits-8s.wav");
  const int rate = 8000;
  CHECK(write_signal(path, SF_FORMAT_WAV | SF_FORMAT_PCM_16, rate, 1, 8 * rate, sine));
  intomo_decode_options o = {0};
  o.max_duration_s = 3600.5;
  scribble(&audio);
  CHECK_STATUS(intomo_audio_decode_file_with(path, &o, &audio, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK(is_zeroed(&audio));
  CHECK_CONTAINS(err.message, "at most 3600");
  o.max_duration_s = 3600.0;
  CHECK_STATUS(intomo_audio_decode_file_with(path, &o, &audio, &err), INTOMO_OK);
  intomo_audio_destroy(&audio);
  /* The same WAV on standard input, refused by its length (header), and a
   * stream of it with no usable length refused by its bytes. */
  o.max_duration_s = 2.0;
  CHECK_STATUS(decode_as_stdin(path, &o, &audio, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "standard input");
  CHECK(is_zeroed(&audio));
  /* 3 MB of a 16-bit 8 kHz mono WAV whose header gives no length (0xFFFFFFFF):
   * 2 s of it is 32 kB; refused once past 64 KiB + 1.05 * 32 kB + 1 MiB. */
  const char *stream = temp_path("limits-stream.wav");
  size_t size = 0;
  unsigned char *bytes = read_bytes(path, &size);
  FILE *f = fopen(stream, "wb");
  CHECK(bytes && f);
  if (bytes && f) {
    memset(bytes + 4, 0xFF, 4);      /* RIFF size */
    memset(bytes + 40, 0xFF, 4);     /* data size */
    for (int k = 0; k < 24; k++) fwrite(bytes, 1, size, f);
  }
  if (f) fclose(f);
  free(bytes);
  CHECK_STATUS(decode_as_stdin(stream, &o, &audio, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "more bytes than 2 s of its audio can take");
  CHECK(ftell(stdin) < 2 * 1024 * 1024); /* not read to its end */
  /* Zeros: no sound file header in the first MiB. */
  CHECK_STATUS(decode_as_stdin("/dev/zero", NULL, &audio, &err), INTOMO_ERR_FORMAT);
  CHECK_CONTAINS(err.message, "no sound file header in its first 1024 KiB");
  CHECK(is_zeroed(&audio));
  CHECK(freopen("/dev/null", "rb", stdin) != NULL);
  /* A character device named as the input is a stream too. */
  scribble(&audio);
  CHECK_STATUS(intomo_audio_decode_file("/dev/zero", &audio, &err), INTOMO_ERR_FORMAT);
  CHECK_CONTAINS(err.message, "/dev/zero");
}

static void test_destroy(void) {
  intomo_audio_destroy(NULL);
  intomo_audio zero;
  memset(&zero, 0, sizeof zero);
  intomo_audio_destroy(&zero);
  CHECK(is_zeroed(&zero));
  intomo_audio_destroy(&zero); /* twice is fine */
  CHECK(is_zeroed(&zero));
}

int main(void) {
  make_temp_dir();
  test_formats();
  test_pcm16_same_as_libsndfile();
  test_ogg();
  test_cancelling_channels();
  test_stdin_and_memory();
  test_errors();
  test_limits();
  test_destroy();
  remove_temp_dir();
  return check_summary("decode");
}
