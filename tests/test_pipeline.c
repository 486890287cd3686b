/* Tests of the pipeline (intomo/pipeline/pipeline.h): a run on a sample
 * writes the files it names and fills the result; via-points given skip the
 * segmentation; a voice-less input fails at the analysis and an unwritable
 * output at the write, with nothing written; the body refuses a target
 * beyond its reach; loading the body while the input is analysed changes
 * nothing; on a test character whose straight reach passes through
 * the body, the fit goes round it and is continuous in its target. Files go to a temporary folder under INTOMO_BUILD_DIR
 * (else /tmp); the samples come from INTOMO_SOURCE_DIR (else "."). */
#define _XOPEN_SOURCE 700
#include <dirent.h>
#include <stdint.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "intomo/intomo.h"

static char dir[512];
static char sample[1024];

static void make_folder(void) {
  const char *base = getenv("INTOMO_BUILD_DIR");
  snprintf(dir, sizeof dir, "%s/test-pipeline-XXXXXX", base ? base : "/tmp");
  if (!mkdtemp(dir)) {
    perror("test_pipeline: mkdtemp");
    exit(1);
  }
  const char *source = getenv("INTOMO_SOURCE_DIR");
  snprintf(sample, sizeof sample, "%s/samples/three-accents.wav", source ? source : ".");
}

/* dir/name into path. */
static const char *in_folder(char *path, size_t size, const char *name) {
  snprintf(path, size, "%s/%s", dir, name);
  return path;
}

/* The entries of the folder, hidden ones (a temporary file) included. */
static int entries(void) {
  DIR *d = opendir(dir);
  int n = 0;
  for (struct dirent *e; d && (e = readdir(d));)
    if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) n++;
  if (d) closedir(d);
  return n;
}

/* The file's bytes, NUL-terminated (malloc'd; NULL when it cannot be read). */
static char *read_all(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  struct stat st;
  char *bytes = fstat(fileno(f), &st) == 0 ? malloc((size_t)st.st_size + 1) : NULL;
  *size = bytes ? fread(bytes, 1, (size_t)st.st_size, f) : 0;
  if (bytes) bytes[*size] = '\0';
  fclose(f);
  return bytes;
}

static void empty_folder(void) {
  DIR *d = opendir(dir);
  char path[1024];
  for (struct dirent *e; d && (e = readdir(d));)
    if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0)
      remove(in_folder(path, sizeof path, e->d_name));
  if (d) closedir(d);
}

static int all_zero(const void *p, size_t n) {
  const unsigned char *b = p;
  for (size_t i = 0; i < n; i++)
    if (b[i]) return 0;
  return 1;
}

static size_t lines_of(const char *text) {
  size_t n = 0;
  for (const char *c = text; c && *c; c++) n += *c == '\n';
  return n;
}

/* The clip, the CSV and the report of a run on the sample; the result's
 * contour, via-points, trajectory, report and times. */
static void test_run_writes_and_fills(void) {
  char clip[1024], csv[1024], report[1024];
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = sample;
  o.outputs.clip_path = in_folder(clip, sizeof clip, "take.glb");
  o.outputs.csv_path = in_folder(csv, sizeof csv, "take.csv");
  o.outputs.report_path = in_folder(report, sizeof report, "take.json");
  volatile sig_atomic_t committed = 0;
  o.outputs.committed = &committed;
  intomo_character body;
  intomo_pipeline_step step = INTOMO_STEP_WRITE;
  intomo_error err = {0};
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, &step, &err), INTOMO_OK);
  CHECK(step == INTOMO_STEP_NONE && o.body.loaded == &body);
  intomo_pipeline_result r = {0};
  CHECK_STATUS(intomo_pipeline_run_file(sample, &o, &r, &err), INTOMO_OK);
  CHECK(r.failed_step == INTOMO_STEP_NONE && committed == 1);

  /* The input as decoded. */
  intomo_audio audio;
  CHECK_STATUS(intomo_audio_decode_file(sample, &audio, &err), INTOMO_OK);
  CHECK_NEAR(r.input_duration_s, (double)audio.frame_count / audio.sample_rate_hz, 1e-12);
  CHECK(r.sample_rate_hz == audio.sample_rate_hz && r.channel_count == 1);
  intomo_audio_destroy(&audio);
  /* The contour: a frame every 10 ms over the input. */
  CHECK(r.contour.hop_s == 0.01 && r.contour.feature != NULL);
  CHECK_NEAR((double)r.contour.frame_count, r.input_duration_s / 0.01, 2.0);
  /* Three accents: three segments, the via-points in the two valleys,
   * increasing inside the motion. */
  CHECK(r.segmentation.peak_count == 3 && r.segmentation.valley_count == 2);
  CHECK(r.via_count == 2 && r.via_time_s != NULL);
  CHECK(r.via_count == 2 && r.via_time_s[0] > 0.0 && r.via_time_s[1] > r.via_time_s[0] &&
        r.via_time_s[1] < r.report.duration_s);
  /* The trajectory from the start to the target, the report's numbers. */
  CHECK_STATUS(intomo_trajectory_check(&r.trajectory, &err), INTOMO_OK);
  CHECK(r.trajectory.knot_count >= r.via_count + 2);
  const intomo_knot *last = &r.trajectory.knots[r.trajectory.knot_count - 1];
  CHECK(memcmp(r.trajectory.knots[0].position_m, o.endpoints.start_m, sizeof o.endpoints.start_m) == 0);
  CHECK(memcmp(last->position_m, o.endpoints.target_m, sizeof o.endpoints.target_m) == 0);
  CHECK(r.report.segment_count == 3 && r.report.via_count == 2);
  CHECK(r.report.r_squared > 0.9);
  CHECK(r.decode_s > 0.0 && r.analyse_s > 0.0 && r.segment_s > 0.0 && r.fit_s > 0.0 &&
        r.outputs_s > 0.0);

  /* The files named, and no others. */
  size_t size = 0;
  char *bytes = read_all(clip, &size);
  CHECK(bytes && size >= 12 && memcmp(bytes, "glTF", 4) == 0);
  CHECK(bytes && size >= 12 &&
        ((uint32_t)(unsigned char)bytes[8] | (uint32_t)(unsigned char)bytes[9] << 8 |
         (uint32_t)(unsigned char)bytes[10] << 16 | (uint32_t)(unsigned char)bytes[11] << 24) ==
            size);
  free(bytes);
  /* The CSV: a header and a row per key of the clip (60 keys/s). */
  double *key_times = NULL;
  size_t keys = 0;
  CHECK_STATUS(intomo_clip_key_times(r.report.duration_s, 0.0, &key_times, &keys, &err), INTOMO_OK);
  free(key_times);
  bytes = read_all(csv, &size);
  CHECK(bytes && strncmp(bytes, "time_s,", 7) == 0);
  CHECK(keys > 100 && lines_of(bytes) == keys + 1);
  free(bytes);
  bytes = read_all(report, &size);
  CHECK_CONTAINS(bytes, "\"r_squared\"");
  CHECK_CONTAINS(bytes, "three-accents.wav");
  free(bytes);
  CHECK(entries() == 3);

  intomo_pipeline_result_destroy(&r);
  CHECK(all_zero(&r, sizeof r));
  intomo_character_destroy(&body);
  empty_folder();
}

/* Via-points given by hand are the fit's, and no segmentation is made. */
static void test_via_points_given(void) {
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = sample;
  const double via_s[1] = {0.9};
  o.via_time_s = via_s;
  o.via_count = 1;
  o.via_given = 1;
  intomo_pipeline_result r = {0};
  intomo_error err = {0};
  CHECK_STATUS(intomo_pipeline_run_file(sample, &o, &r, &err), INTOMO_OK);
  CHECK(r.failed_step == INTOMO_STEP_NONE);
  CHECK(all_zero(&r.segmentation, sizeof r.segmentation));
  CHECK(r.via_count == 1 && r.via_time_s && r.via_time_s[0] == 0.9);
  CHECK(r.report.segment_count == 2 && r.report.via_count == 1);
  int via_knots = 0;
  for (size_t i = 0; i < r.report.knot_count; i++)
    if (r.report.knots[i].kind == INTOMO_KNOT_VIA) {
      via_knots++;
      CHECK_NEAR(r.report.knots[i].time_s, r.report.lead_in_s + 0.9, 1e-9);
    }
  CHECK(via_knots == 1);
  intomo_pipeline_result_destroy(&r);

  /* None given: one segment, and no array is needed. */
  o.via_time_s = NULL;
  o.via_count = 0;
  CHECK_STATUS(intomo_pipeline_run_file(sample, &o, &r, &err), INTOMO_OK);
  CHECK(r.via_count == 0 && r.report.segment_count == 1);
  CHECK(all_zero(&r.segmentation, sizeof r.segmentation));
  intomo_pipeline_result_destroy(&r);
  CHECK(entries() == 0);
}

/* Silence and noise (no voice) stop the run at the analysis: the error
 * names the input, nothing is fitted or written. */
static void test_no_voice(void) {
  char clip[1024], csv[1024], report[1024];
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = "quiet.wav";
  o.outputs.clip_path = in_folder(clip, sizeof clip, "quiet.glb");
  o.outputs.csv_path = in_folder(csv, sizeof csv, "quiet.csv");
  o.outputs.report_path = in_folder(report, sizeof report, "quiet.json");
  intomo_character body;
  intomo_error err = {0};
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, NULL, &err), INTOMO_OK);
  const size_t n = 16000;
  float *samples = calloc(n, sizeof *samples);
  intomo_audio audio = {samples, n, 16000.0, 1, -1, "WAV"};
  for (int noise = 0; noise < 2 && samples; noise++) {
    unsigned state = 12345u;
    for (size_t i = 0; noise && i < n; i++) {
      state = state * 1103515245u + 12345u;
      samples[i] = 0.3f * ((float)((state >> 8) & 0xFFFF) / 32768.0f - 1.0f);
    }
    intomo_pipeline_result r = {0};
    CHECK_STATUS(intomo_pipeline_run(&audio, &o, &r, &err), INTOMO_ERR_NO_VOICE);
    CHECK(r.failed_step == INTOMO_STEP_ANALYSE);
    CHECK_CONTAINS(err.message, "quiet.wav");
    CHECK(all_zero(&r.contour, sizeof r.contour) && all_zero(&r.trajectory, sizeof r.trajectory));
    CHECK(r.via_time_s == NULL && r.report.knots == NULL);
    CHECK(entries() == 0);
    intomo_pipeline_result_destroy(&r);
  }
  free(samples);
  intomo_character_destroy(&body);
}

/* An output that cannot be written fails the run at the write: no file
 * of the set is written, a file already there is kept as it was, and no
 * temporary file is left. */
static void test_unwritable_output(void) {
  char clip[1024], csv[1024], report[1024], file[1024];
  FILE *f = fopen(in_folder(clip, sizeof clip, "take.glb"), "wb");
  CHECK(f && fputs("old", f) >= 0);
  if (f) fclose(f);
  f = fopen(in_folder(file, sizeof file, "file"), "wb");
  if (f) fclose(f);
  char fifo[1024];
  CHECK(mkfifo(in_folder(fifo, sizeof fifo, "fifo.csv"), 0600) == 0);
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = sample;
  o.outputs.clip_path = clip;
  o.outputs.report_path = in_folder(report, sizeof report, "take.json");
  volatile sig_atomic_t committed = 0;
  o.outputs.committed = &committed;
  intomo_character body;
  intomo_error err = {0};
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, NULL, &err), INTOMO_OK);
  /* Found when the targets are checked, before any file is written: a folder
   * that is not there, a "folder" that is a file, a FIFO that no program reads. */
  const char *const csv_names[3] = {"no/such/folder/take.csv", "file/take.csv", "fifo.csv"};
  for (int i = 0; i < 3; i++) {
    o.outputs.csv_path = in_folder(csv, sizeof csv, csv_names[i]);
    intomo_pipeline_result r = {0};
    CHECK_STATUS(intomo_pipeline_run_file(sample, &o, &r, &err), INTOMO_ERR_IO);
    CHECK(r.failed_step == INTOMO_STEP_WRITE && committed == 0);
    CHECK_CONTAINS(err.message, csv_names[i]);
    CHECK(r.report.r_squared > 0.9); /* the fit was made */
    size_t size = 0;
    char *bytes = read_all(clip, &size);
    CHECK(bytes && strcmp(bytes, "old") == 0);
    free(bytes);
    CHECK(entries() == 3); /* take.glb as it was, "file", the FIFO: no report, no temporary */
    intomo_pipeline_result_destroy(&r);
  }
  /* The files cannot be completed (a file size limit, as when the disk fills
   * up): the temporary files written so far are removed. */
  o.outputs.csv_path = in_folder(csv, sizeof csv, "take.csv");
  struct rlimit was, small;
  CHECK(getrlimit(RLIMIT_FSIZE, &was) == 0);
  small = was;
  small.rlim_cur = 1000;
  void (*handler)(int) = signal(SIGXFSZ, SIG_IGN);
  CHECK(setrlimit(RLIMIT_FSIZE, &small) == 0);
  intomo_pipeline_result r = {0};
  const intomo_status status = intomo_pipeline_run_file(sample, &o, &r, &err);
  setrlimit(RLIMIT_FSIZE, &was);
  signal(SIGXFSZ, handler);
  CHECK(status == INTOMO_ERR_IO && r.failed_step == INTOMO_STEP_WRITE && committed == 0);
  CHECK_CONTAINS(err.message, "take.glb");
  size_t size = 0;
  char *bytes = read_all(clip, &size);
  CHECK(bytes && strcmp(bytes, "old") == 0);
  free(bytes);
  CHECK(entries() == 3);
  intomo_pipeline_result_destroy(&r);
  intomo_character_destroy(&body);
  empty_folder();
}

/* A target beyond the arm's reach is refused when the body is loaded,
 * before any work; the same target without a body (the hand alone) is not. */
static void test_target_beyond_reach(void) {
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = "far.wav";
  o.target_given = 1;
  o.endpoints.target_m[2] = o.endpoints.start_m[2] + 3.0; /* 3 m ahead of the start */
  intomo_character body;
  memset(&body, 0xff, sizeof body);
  intomo_pipeline_step step = INTOMO_STEP_NONE;
  intomo_error err = {0};
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, &step, &err), INTOMO_ERR_OUT_OF_REACH);
  CHECK(step == INTOMO_STEP_TARGET);
  CHECK_CONTAINS(err.message, "far.wav");
  CHECK(o.body.loaded == NULL && all_zero(&body, sizeof body));
  intomo_character_destroy(&body);

  o.body.rig = INTOMO_RIG_NONE;
  step = INTOMO_STEP_WRITE;
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, &step, &err), INTOMO_OK);
  CHECK(step == INTOMO_STEP_NONE && o.body.loaded == NULL);
  intomo_character_destroy(&body);

  /* The default target is within reach. */
  intomo_pipeline_options_default(&o);
  CHECK_STATUS(intomo_pipeline_body_load(&o, &body, &step, &err), INTOMO_OK);
  CHECK(step == INTOMO_STEP_NONE && o.body.loaded == &body);
  intomo_character_destroy(&body);
}

/* intomo_pipeline_load_and_run_file makes the files that
 * intomo_pipeline_body_load then intomo_pipeline_run_file make, byte for
 * byte; it says a refused body before a missing input, and a missing input
 * once the body is loaded; with standard input and a refused body it never
 * reads the input (a pipe nobody closes would hang it). */
static void test_load_and_run_file(void) {
  char clip[2][1024], csv[2][1024];
  intomo_pipeline_result r = {0};
  intomo_error err = {0};
  for (int way = 0; way < 2; way++) {
    intomo_pipeline_options o;
    intomo_pipeline_options_default(&o);
    o.input_name = sample;
    o.outputs.clip_path = in_folder(clip[way], sizeof clip[way], way ? "one.glb" : "two.glb");
    o.outputs.csv_path = in_folder(csv[way], sizeof csv[way], way ? "one.csv" : "two.csv");
    intomo_character body;
    if (way == 0) {
      CHECK_STATUS(intomo_pipeline_body_load(&o, &body, NULL, &err), INTOMO_OK);
      CHECK_STATUS(intomo_pipeline_run_file(sample, &o, &r, &err), INTOMO_OK);
    } else {
      CHECK_STATUS(intomo_pipeline_load_and_run_file(sample, &o, &body, &r, &err), INTOMO_OK);
      CHECK(o.body.loaded == &body && r.failed_step == INTOMO_STEP_NONE);
      CHECK(r.report.segment_count == 3 && r.decode_s > 0.0 && r.analyse_s > 0.0);
    }
    intomo_pipeline_result_destroy(&r);
    intomo_character_destroy(&body);
  }
  for (int file = 0; file < 2; file++) {
    size_t size[2] = {0, 0};
    char *bytes[2];
    for (int way = 0; way < 2; way++) bytes[way] = read_all(file ? csv[way] : clip[way], &size[way]);
    CHECK(bytes[0] && bytes[1] && size[0] > 1000 && size[0] == size[1] &&
          memcmp(bytes[0], bytes[1], size[0]) == 0);
    free(bytes[0]);
    free(bytes[1]);
  }
  empty_folder();

  /* A target beyond reach and an input that is not there: the body's refusal. */
  char missing[1024], out[1024];
  in_folder(missing, sizeof missing, "not-there.wav");
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.input_name = missing;
  o.outputs.clip_path = in_folder(out, sizeof out, "x.glb");
  o.target_given = 1;
  o.endpoints.target_m[2] = o.endpoints.start_m[2] + 3.0;
  intomo_character body;
  CHECK_STATUS(intomo_pipeline_load_and_run_file(missing, &o, &body, &r, &err),
               INTOMO_ERR_OUT_OF_REACH);
  CHECK(r.failed_step == INTOMO_STEP_TARGET && o.body.loaded == NULL);
  intomo_character_destroy(&body);
  /* A character that is not there either: the body's step again. */
  char no_character[1024];
  o.body.character_path = in_folder(no_character, sizeof no_character, "nobody.glb");
  CHECK_STATUS(intomo_pipeline_load_and_run_file(missing, &o, &body, &r, &err), INTOMO_ERR_IO);
  CHECK(r.failed_step == INTOMO_STEP_BODY);
  CHECK_CONTAINS(err.message, "nobody.glb");
  intomo_character_destroy(&body);
  /* The body loads, the input is not there: the decode's failure. */
  intomo_pipeline_options_default(&o);
  o.outputs.clip_path = out;
  CHECK(intomo_pipeline_load_and_run_file(missing, &o, &body, &r, &err) != INTOMO_OK);
  CHECK(r.failed_step == INTOMO_STEP_DECODE && o.body.loaded == &body);
  CHECK_CONTAINS(err.message, "not-there.wav");
  intomo_pipeline_result_destroy(&r);
  intomo_character_destroy(&body);
  CHECK(entries() == 0);

  /* Standard input that never ends, and a refused body: no wait. */
  int ends[2];
  CHECK(pipe(ends) == 0);
  const int saved = dup(0);
  CHECK(dup2(ends[0], 0) == 0);
  intomo_pipeline_options_default(&o);
  o.outputs.clip_path = out;
  o.target_given = 1;
  o.endpoints.target_m[2] = o.endpoints.start_m[2] + 3.0;
  CHECK_STATUS(intomo_pipeline_load_and_run_file("-", &o, &body, &r, &err),
               INTOMO_ERR_OUT_OF_REACH);
  CHECK(r.failed_step == INTOMO_STEP_TARGET);
  intomo_character_destroy(&body);
  CHECK(dup2(saved, 0) == 0);
  close(saved);
  close(ends[0]);
  close(ends[1]);
  CHECK(entries() == 0);
}

static double distance(const double a[3], const double b[3]) {
  return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

/* Fits the voice to the character's arm, to its default target moved by
 * shift_m along (1, 1, 1) / sqrt(3); the character is loaded into *body. */
static void fit_character(const char *character, const char *const bones[3], intomo_arm_side side,
                double shift_m, intomo_character *body, intomo_pipeline_result *result) {
  const char *source = getenv("INTOMO_SOURCE_DIR");
  char path[4096], voice[4096];
  snprintf(path, sizeof path, "%s/tests/data/characters/%s", source ? source : ".", character);
  snprintf(voice, sizeof voice, "%s/samples/three-accents.wav", source ? source : ".");
  intomo_pipeline_options o;
  intomo_pipeline_options_default(&o);
  o.body.character_path = path;
  o.body.character.side = side;
  for (int i = 0; i < 3; i++) o.body.character.arm_bones[i] = bones[i];
  intomo_error err;
  CHECK_STATUS(intomo_pipeline_body_load(&o, body, NULL, &err), INTOMO_OK);
  for (int d = 0; d < 3; d++) o.endpoints.target_m[d] += shift_m / sqrt(3.0);
  o.target_given = 1;
  memset(result, 0, sizeof *result);
  CHECK_STATUS(intomo_pipeline_run_file(voice, &o, result, &err), INTOMO_OK);
}

/* The game-pack Mage with its hand.r named as the hand (the hand point
 * 0.19 m past the wrist): the hanging hand's straight line to the default
 * cup passes through the robe. The fit goes round it, clear of the body's
 * points, with the speed following the voice (R^2 0.99 with intomo's own
 * hand, wrist.r), and a 1e-6 m move of the target moves the path by less
 * than a millimetre (before the fix: R^2 -1.97, a 1e-9 m move gave a path
 * 0.25 m away, docs/blender.md). The left arm's hand.l too. */
static void test_mage_hand_named(void) {
  static const struct {
    const char *bones[3];
    intomo_arm_side side;
  } arms[] = {{{"upperarm.r", "lowerarm.r", "hand.r"}, INTOMO_ARM_RIGHT},
              {{"upperarm.l", "lowerarm.l", "hand.l"}, INTOMO_ARM_LEFT}};
  for (size_t a = 0; a < sizeof arms / sizeof arms[0]; a++) {
    intomo_character body[2];
    intomo_pipeline_result runs[2];
    fit_character("Mage.glb", arms[a].bones, arms[a].side, 0.0, &body[0], &runs[0]);
    fit_character("Mage.glb", arms[a].bones, arms[a].side, 1e-6, &body[1], &runs[1]);
    intomo_fit_obstacle *points = NULL;
    size_t count = 0;
    double clearance = 0.0;
    CHECK_STATUS(intomo_pose_obstacles(&body[0], &points, &count, &clearance, NULL), INTOMO_OK);
    CHECK(count > 1000 && clearance > 0.0);
    double moved = 0.0, nearest = INFINITY;
    const double duration = runs[0].report.duration_s;
    for (int k = 0; k <= 200; k++) {
      intomo_trajectory_sample at[2];
      for (int r = 0; r < 2; r++) intomo_trajectory_eval(&runs[r].trajectory, duration * k / 200.0, &at[r]);
      moved = fmax(moved, distance(at[0].position_m, at[1].position_m));
      for (size_t i = 0; i < count; i++) nearest = fmin(nearest, distance(at[0].position_m, points[i].a_m));
    }
    fprintf(stderr, "Mage, %s named: R^2 %.4f, nearest body point %.4f m (clearance %.4f), path "
            "moved %.2e m by a 1e-6 m target change\n",
            arms[a].bones[2], runs[0].report.r_squared, nearest, clearance, moved);
    CHECK(runs[0].report.r_squared >= 0.97);
    CHECK(nearest >= 0.9 * clearance);
    CHECK(moved < 1e-3);
    free(points);
    for (int r = 0; r < 2; r++) {
      intomo_pipeline_result_destroy(&runs[r]);
      intomo_character_destroy(&body[r]);
    }
  }
}

int main(void) {
  make_folder();
  test_run_writes_and_fills();
  test_via_points_given();
  test_no_voice();
  test_unwritable_output();
  test_target_beyond_reach();
  test_load_and_run_file();
  test_mage_hand_named();
  empty_folder();
  CHECK(rmdir(dir) == 0);
  return check_summary("pipeline");
}
