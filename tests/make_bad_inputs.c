/* Writes the files of the bad-input suite (tests/bad_input_test.sh) into a
 * directory: byte-exact WAV files with broken or extreme headers and signals
 * a voice tracker must refuse, and a few valid but unusual ones; and the
 * character files of tests/bad_character_test.sh (char-*.gltf, char-*.glb):
 * broken glTF, arms that cannot be found or used, graphs that are not trees,
 * huge counts and URIs that leave the file's folder.
 * usage: make_bad_inputs DIR */
#define _XOPEN_SOURCE 700
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static const char *out_dir;

static FILE *open_out(const char *name) {
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", out_dir, name);
  FILE *f = fopen(path, "wb");
  if (!f) {
    fprintf(stderr, "make_bad_inputs: cannot write %s\n", path);
    exit(1);
  }
  return f;
}

static void u16(FILE *f, unsigned v) {
  fputc((int)(v & 0xFF), f);
  fputc((int)((v >> 8) & 0xFF), f);
}

static void u32(FILE *f, uint32_t v) {
  u16(f, v & 0xFFFF);
  u16(f, v >> 16);
}

/* A canonical WAV header: format 1 (PCM) or 3 (float). data_bytes is what
 * the header claims; the caller writes what it likes after it. */
static void wav_header(FILE *f, unsigned format, unsigned channels, uint32_t rate,
                       unsigned bits, uint32_t data_bytes) {
  fwrite("RIFF", 1, 4, f);
  u32(f, 36 + data_bytes);
  fwrite("WAVEfmt ", 1, 8, f);
  u32(f, 16);
  u16(f, format);
  u16(f, channels);
  u32(f, rate);
  u32(f, rate * channels * bits / 8);
  u16(f, channels * bits / 8);
  u16(f, bits);
  fwrite("data", 1, 4, f);
  u32(f, data_bytes);
}

typedef double (*signal_fn)(double t, unsigned *state);

static double silence(double t, unsigned *s) { (void)t; (void)s; return 0.0; }

static double noise(double t, unsigned *s) {
  (void)t;
  *s = *s * 1664525u + 1013904223u;
  return 0.5 * ((double)(*s >> 8) / 8388608.0 - 1.0);
}

static double square(double t, unsigned *s) {
  (void)s;
  return fmod(t * 200.0, 1.0) < 0.5 ? 0.4 : -0.4;
}

/* A voice-like hum whose pitch rises and falls (one accent). */
static double hum(double t, unsigned *s) {
  (void)s;
  static double phase = 0.0, last = 0.0;
  double f0 = 180.0 * pow(2.0, 5.0 / 12.0 * exp(-pow((t - 0.5) / 0.2, 2)));
  phase += 2.0 * M_PI * f0 * (t - last);
  last = t;
  double v = 0.0;
  for (int h = 1; h <= 10; h++) v += sin(h * phase) / h;
  return 0.25 * v;
}

static void pcm16(const char *name, unsigned channels, uint32_t rate, double seconds,
                  signal_fn fn) {
  FILE *f = open_out(name);
  uint32_t frames = (uint32_t)(seconds * rate);
  wav_header(f, 1, channels, rate, 16, frames * channels * 2);
  unsigned state = 12345u;
  for (uint32_t i = 0; i < frames; i++) {
    double v = fn((double)i / rate, &state);
    for (unsigned c = 0; c < channels; c++) u16(f, (unsigned)(int16_t)lrint(v * 32767.0) & 0xFFFF);
  }
  fclose(f);
}

static void float_with(const char *name, float bad) {
  FILE *f = open_out(name);
  const uint32_t rate = 16000, frames = 16000;
  wav_header(f, 3, 1, rate, 32, frames * 4);
  unsigned state = 0;
  for (uint32_t i = 0; i < frames; i++) {
    float v = i == frames / 2 ? bad : (float)hum((double)i / rate, &state);
    fwrite(&v, 4, 1, f);
  }
  fclose(f);
}

/* --- characters ------------------------------------------------------------ */

/* A right arm along -X (the figure faces +Z): Armature > Spine >
 * UpperArm.R > ForeArm.R > Hand.R, no skin, no mesh. */
static const char ARM_NODES[] =
    "{\"name\":\"Armature\",\"children\":[1]},"
    "{\"name\":\"Spine\",\"translation\":[0,1.2,0],\"children\":[2]},"
    "{\"name\":\"UpperArm.R\",\"translation\":[-0.2,0.3,0],\"children\":[3]},"
    "{\"name\":\"ForeArm.R\",\"translation\":[-0.3,0,0],\"children\":[4]},"
    "{\"name\":\"Hand.R\",\"translation\":[-0.25,0,0]}";

/* A glTF 2.0 file of the nodes (the inside of the array) and more members. */
static void gltf_text(const char *name, const char *nodes, const char *more) {
  FILE *f = open_out(name);
  fprintf(f, "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
             "\"nodes\":[%s]%s}\n", nodes, more);
  fclose(f);
}

/* A GLB of the arm, cut to keep bytes (0: whole). */
static void glb_arm(const char *name, size_t keep) {
  char json[1024];
  int n = snprintf(json, sizeof json,
                   "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
                   "\"nodes\":[%s]}", ARM_NODES);
  while (n % 4) json[n++] = ' ';
  unsigned char bytes[1100];
  size_t size = 0;
  const uint32_t words[5] = {0x46546C67u, 2, (uint32_t)(20 + n), (uint32_t)n, 0x4E4F534Au};
  for (int w = 0; w < 5; w++)
    for (int b = 0; b < 4; b++) bytes[size++] = (unsigned char)(words[w] >> (8 * b));
  memcpy(bytes + size, json, (size_t)n);
  size += (size_t)n;
  FILE *f = open_out(name);
  fwrite(bytes, 1, keep && keep < size ? keep : size, f);
  fclose(f);
}

static void characters(void) {
  FILE *f = open_out("char-not-gltf.glb");
  fputs("hello, this is not a character\n", f);
  fclose(f);
  glb_arm("char-arm.glb", 0);
  glb_arm("char-truncated.glb", 60);
  /* A GLB header whose length (0) is shorter than the headers themselves. */
  f = open_out("char-zero-length.glb");
  fwrite("glTF\x02\x00\x00\x00\x00\x00\x00\x00\x14\x00\x00\x00JSON", 1, 20, f);
  fclose(f);
  f = open_out("char-gltf1.gltf");
  fputs("{\"asset\":{\"version\":\"1.0\"},\"nodes\":{\"root\":{\"name\":\"root\"}}}\n", f);
  fclose(f);
  gltf_text("char-arm.gltf", ARM_NODES, "");
  /* No skin, no names, no chain of three joints out from the body. */
  gltf_text("char-no-arm.gltf",
            "{\"name\":\"Root\",\"children\":[1]},"
            "{\"name\":\"Box\",\"translation\":[0,1,0]}", "");
  /* A skinned chain of two joints: one bone, no arm. */
  gltf_text("char-two-joints.gltf",
            "{\"name\":\"Root\",\"children\":[1]},"
            "{\"name\":\"j1\",\"translation\":[-0.2,1.4,0],\"children\":[2]},"
            "{\"name\":\"j2\",\"translation\":[-0.3,0,0]}",
            ",\"skins\":[{\"joints\":[1,2]}]");
  /* The forearm joint on the upper arm's: a bone of no length. */
  gltf_text("char-zero-bone.gltf",
            "{\"name\":\"Armature\",\"children\":[1]},"
            "{\"name\":\"Spine\",\"translation\":[0,1.2,0],\"children\":[2]},"
            "{\"name\":\"UpperArm.R\",\"translation\":[-0.2,0.3,0],\"children\":[3]},"
            "{\"name\":\"ForeArm.R\",\"children\":[4]},"
            "{\"name\":\"Hand.R\",\"translation\":[-0.25,0,0]}", "");
  /* The forearm's child is the upper arm: a cycle. */
  gltf_text("char-cycle.gltf",
            "{\"name\":\"Armature\",\"children\":[1]},"
            "{\"name\":\"Spine\",\"translation\":[0,1.2,0]},"
            "{\"name\":\"UpperArm.R\",\"translation\":[-0.2,0.3,0],\"children\":[3]},"
            "{\"name\":\"ForeArm.R\",\"translation\":[-0.3,0,0],\"children\":[4]},"
            "{\"name\":\"Hand.R\",\"translation\":[-0.25,0,0],\"children\":[2]}", "");
  /* The upper arm is a child of both the spine and the root. */
  gltf_text("char-two-parents.gltf",
            "{\"name\":\"Armature\",\"children\":[1,2]},"
            "{\"name\":\"Spine\",\"translation\":[0,1.2,0],\"children\":[2]},"
            "{\"name\":\"UpperArm.R\",\"translation\":[-0.2,0.3,0],\"children\":[3]},"
            "{\"name\":\"ForeArm.R\",\"translation\":[-0.3,0,0],\"children\":[4]},"
            "{\"name\":\"Hand.R\",\"translation\":[-0.25,0,0]}", "");
  /* 200000 nodes. */
  f = open_out("char-huge.gltf");
  fputs("{\"asset\":{\"version\":\"2.0\"},\"nodes\":[", f);
  for (long i = 0; i < 200000; i++) fputs(i ? ",{}" : "{}", f);
  fputs("]}\n", f);
  fclose(f);
  /* 100000 nodes under the limit, in a chain and in a star of joints out on
   * the side: refused in seconds, not minutes (no walk over all nodes from
   * each node). */
  f = open_out("char-chain.gltf");
  fputs("{\"asset\":{\"version\":\"2.0\"},\"nodes\":[", f);
  for (long i = 0; i < 100000; i++)
    fprintf(f, i + 1 < 100000 ? "%s{\"children\":[%ld]}" : "%s{}", i ? "," : "", i + 1);
  fputs("]}\n", f);
  fclose(f);
  f = open_out("char-star.gltf");
  fputs("{\"asset\":{\"version\":\"2.0\"},\"nodes\":[{\"children\":[", f);
  for (long i = 1; i < 100000; i++) fprintf(f, i > 1 ? ",%ld" : "%ld", i);
  fputs("]}", f);
  for (long i = 1; i < 100000; i++) fputs(",{\"translation\":[-1,0,0]}", f);
  fputs("]}\n", f);
  fclose(f);
  /* Buffers outside the file's folder, and one that is missing. */
  gltf_text("char-parent-uri.gltf", ARM_NODES,
            ",\"buffers\":[{\"byteLength\":4,\"uri\":\"../secret.bin\"}]");
  gltf_text("char-absolute-uri.gltf", ARM_NODES,
            ",\"buffers\":[{\"byteLength\":4,\"uri\":\"/etc/passwd\"}]");
  gltf_text("char-missing-bin.gltf", ARM_NODES,
            ",\"buffers\":[{\"byteLength\":4,\"uri\":\"missing.bin\"}]");
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: make_bad_inputs DIR\n");
    return 2;
  }
  out_dir = argv[1];
  FILE *f;
  /* Not audio at all. */
  f = open_out("png.wav");
  static const unsigned char png[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n', 0, 0, 0, 13,
                                      'I', 'H', 'D', 'R', 0, 0, 0, 1, 0, 0, 0, 1, 8, 2, 0, 0, 0};
  fwrite(png, 1, sizeof png, f);
  fclose(f);
  /* A WAV header cut short. */
  f = open_out("truncated-header.wav");
  fwrite("RIFF\x24\x10\x00\x00WAVEfmt \x10\x00\x00\x00\x01\x00", 1, 22, f);
  fclose(f);
  /* A data chunk that claims far more than the file holds. */
  f = open_out("long-data-chunk.wav");
  wav_header(f, 1, 1, 16000, 16, 100000000u);
  for (int i = 0; i < 800; i++) u16(f, 0);
  fclose(f);
  /* A valid header and no frames. */
  f = open_out("zero-frames.wav");
  wav_header(f, 1, 1, 16000, 16, 0);
  fclose(f);
  /* Sample rates no voice is recorded at. */
  f = open_out("rate-1hz.wav");
  wav_header(f, 1, 1, 1, 16, 200);
  for (int i = 0; i < 100; i++) u16(f, 1000);
  fclose(f);
  f = open_out("rate-1mhz.wav");
  wav_header(f, 1, 1, 1000000, 16, 2000);
  for (int i = 0; i < 1000; i++) u16(f, (unsigned)(int16_t)(i % 200 - 100) & 0xFFFF);
  fclose(f);
  /* Signals with no intonation to follow. */
  pcm16("5ms.wav", 1, 16000, 0.005, hum);
  pcm16("silence.wav", 1, 16000, 1.0, silence);
  pcm16("white-noise.wav", 1, 16000, 1.0, noise);
  pcm16("square.wav", 1, 16000, 1.0, square);
  /* Samples a float file can hold and a decoder must refuse. */
  float_with("nan.wav", NAN);
  float_with("inf.wav", INFINITY);
  /* Valid, if unusual: 64 channels of a hum (averaged to mono). */
  pcm16("64-channels.wav", 64, 16000, 1.0, hum);
  /* Eleven minutes: refused before it is read whole. */
  pcm16("eleven-minutes.wav", 1, 8000, 660.0, silence);
  characters();
  return 0;
}
