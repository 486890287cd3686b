/* Tests for the JSON report and segmentation (src/outputs/report.c): keys and values,
 * defaults, escaping, null for non-finite numbers, array lengths, errors;
 * every output is run through a strict JSON validator. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "intomo/outputs/report.h"

/* --- a strict JSON validator (RFC 8259) ----------------------------------- */

typedef struct json_parser {
  const unsigned char *p, *end;
  int depth;
} json_parser;

static int jp_value(json_parser *j);

static void jp_space(json_parser *j) {
  while (j->p < j->end && (*j->p == ' ' || *j->p == '\t' || *j->p == '\n' || *j->p == '\r'))
    j->p++;
}

static int jp_literal(json_parser *j, const char *word) {
  size_t n = strlen(word);
  if ((size_t)(j->end - j->p) < n || memcmp(j->p, word, n) != 0) return 0;
  j->p += n;
  return 1;
}

static int jp_hex(unsigned char c) {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

/* A string: escapes well formed, no raw control characters, valid UTF-8. */
static int jp_string(json_parser *j) {
  if (j->p >= j->end || *j->p != '"') return 0;
  j->p++;
  while (j->p < j->end) {
    unsigned char c = *j->p;
    if (c == '"') {
      j->p++;
      return 1;
    }
    if (c < 0x20) return 0;
    if (c == '\\') {
      if (++j->p >= j->end) return 0;
      c = *j->p++;
      if (c == 'u') {
        for (int i = 0; i < 4; i++)
          if (j->p >= j->end || !jp_hex(*j->p++)) return 0;
      } else if (!strchr("\"\\/bfnrt", c) || c == '\0') {
        return 0;
      }
      continue;
    }
    size_t n = c < 0x80 ? 1 : (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3
                                                    : (c & 0xF8) == 0xF0 ? 4 : 0;
    if (n == 0 || (c & 0xFE) == 0xC0 || (size_t)(j->end - j->p) < n) return 0;
    for (size_t i = 1; i < n; i++)
      if ((j->p[i] & 0xC0) != 0x80) return 0;
    j->p += n;
  }
  return 0;
}

static int jp_digits(json_parser *j) {
  const unsigned char *start = j->p;
  while (j->p < j->end && *j->p >= '0' && *j->p <= '9') j->p++;
  return j->p > start;
}

static int jp_number(json_parser *j) {
  if (j->p < j->end && *j->p == '-') j->p++;
  if (j->p < j->end && *j->p == '0') {
    j->p++;
  } else if (!jp_digits(j)) {
    return 0;
  }
  if (j->p < j->end && *j->p == '.') {
    j->p++;
    if (!jp_digits(j)) return 0;
  }
  if (j->p < j->end && (*j->p == 'e' || *j->p == 'E')) {
    j->p++;
    if (j->p < j->end && (*j->p == '+' || *j->p == '-')) j->p++;
    if (!jp_digits(j)) return 0;
  }
  return 1;
}

/* An object ('{') or an array ('['). */
static int jp_container(json_parser *j, unsigned char close) {
  if (++j->depth > 64) return 0;
  j->p++;
  jp_space(j);
  if (j->p < j->end && *j->p == close) {
    j->p++;
    j->depth--;
    return 1;
  }
  for (;;) {
    jp_space(j);
    if (close == '}') {
      if (!jp_string(j)) return 0;
      jp_space(j);
      if (j->p >= j->end || *j->p++ != ':') return 0;
    }
    if (!jp_value(j)) return 0;
    jp_space(j);
    if (j->p >= j->end) return 0;
    unsigned char c = *j->p++;
    if (c == close) break;
    if (c != ',') return 0;
  }
  j->depth--;
  return 1;
}

static int jp_value(json_parser *j) {
  jp_space(j);
  if (j->p >= j->end) return 0;
  switch (*j->p) {
    case '{': return jp_container(j, '}');
    case '[': return jp_container(j, ']');
    case '"': return jp_string(j);
    case 't': return jp_literal(j, "true");
    case 'f': return jp_literal(j, "false");
    case 'n': return jp_literal(j, "null");
    default: return jp_number(j);
  }
}

/* 1 when the bytes are exactly one JSON object plus whitespace. */
static int json_valid(const intomo_bytes *b) {
  if (!b->data || b->size == 0 || b->data[0] != '{') return 0;
  json_parser j = {b->data, b->data + b->size, 0};
  if (!jp_value(&j)) return 0;
  jp_space(&j);
  return j.p == j.end;
}

/* --- helpers --------------------------------------------------------------- */

static char *as_string(const intomo_bytes *b) {
  char *s = malloc(b->size + 1);
  if (!s) return NULL;
  if (b->size) memcpy(s, b->data, b->size);
  s[b->size] = '\0';
  return s;
}

static size_t count_occurrences(const char *haystack, const char *needle) {
  size_t n = 0;
  for (const char *p = strstr(haystack, needle); p; p = strstr(p + 1, needle)) n++;
  return n;
}

/* The number of elements of the array under the first `"key": [`, or -1. */
static long array_length(const char *json, const char *key) {
  char pattern[80];
  snprintf(pattern, sizeof pattern, "\"%s\": [", key);
  const char *p = strstr(json, pattern);
  if (!p) return -1;
  p += strlen(pattern);
  long count = 0;
  int depth = 0, in_string = 0, any = 0;
  for (; *p; p++) {
    if (in_string) {
      if (*p == '\\' && p[1]) p++;
      else if (*p == '"') in_string = 0;
      continue;
    }
    if (*p == '"') in_string = 1;
    if (*p == '[' || *p == '{') depth++;
    if ((*p == ']' || *p == '}') && depth-- == 0) return any ? count + 1 : 0;
    if (*p == ',' && depth == 0) count++;
    if (*p != ' ' && *p != '\n') any = 1;
  }
  return -1;
}

/* --- the fixture ----------------------------------------------------------- */

typedef struct fixture {
  intomo_fit_segment segments[2];
  intomo_fit_knot knots[4];
  intomo_fit_report report;
  intomo_peak peaks[3];
  intomo_valley valleys[2];
  intomo_segmentation segmentation;
  double via_time_s[1];
  intomo_fit_endpoints endpoints;
  intomo_fit_options fit_options;
  intomo_contour_options contour_options;
  intomo_segment_options segment_options;
  intomo_report_context context;
} fixture;

static void fixture_init(fixture *f) {
  memset(f, 0, sizeof *f);
  f->segments[0] = (intomo_fit_segment){0.0, 0.5, 0.25, 0.26, 0.01, 0.36};
  f->segments[1] = (intomo_fit_segment){0.5, 1.2, 0.84, 0.85, 0.01, 0.52};
  f->knots[0] = (intomo_fit_knot){0.0, INTOMO_KNOT_START};
  f->knots[1] = (intomo_fit_knot){0.25, INTOMO_KNOT_SHAPE};
  f->knots[2] = (intomo_fit_knot){0.5, INTOMO_KNOT_VIA};
  f->knots[3] = (intomo_fit_knot){1.2, INTOMO_KNOT_END};
  intomo_fit_report *r = &f->report;
  *r = (intomo_fit_report){
      .segment_count = 2, .segments = f->segments, .knot_count = 4, .knots = f->knots,
      .via_count = 1, .shape_knot_count = 1, .dimensionless_jerk = 2500.0, .duration_s = 1.2,
      .active_start_s = 0.1, .audio_per_motion_s = 1.0, .k_m_per_s = 0.0512, .r_squared = 0.95,
      .rms_m_per_s = NAN, .end_point_error_m = 1.5e-7, .path_length_m = 0.31,
      .straight_distance_m = 0.3, .peak_speed_m_per_s = 0.52, .peak_speed_time_s = 0.85,
      .peak_target_time_s = 0.84, .peak_jerk_m_per_s3 = INFINITY, .iterations = 12,
      .solve_time_s = 0.004, .converged = 1};
  snprintf(r->termination, sizeof r->termination, "CONVERGENCE: Function tolerance reached");

  f->peaks[0] = (intomo_peak){35, 0.35, 6.5, 5.0};
  f->peaks[1] = (intomo_peak){95, 0.95, 4.5, 3.0};
  f->peaks[2] = (intomo_peak){120, 1.2, 2.0, 1.5};
  f->valleys[0] = (intomo_valley){60, 0.6, 0.55};
  f->valleys[1] = (intomo_valley){110, 1.1, 1.0};
  f->segmentation.peak_count = 2;
  f->segmentation.peaks = f->peaks;
  f->segmentation.valley_count = 1;
  f->segmentation.valleys = f->valleys;
  f->segmentation.threshold = 1.25;
  f->via_time_s[0] = 0.5;

  f->endpoints = (intomo_fit_endpoints){{-0.2, 0.76, 0.25}, {-0.2, 0.82, 0.55}, {0, 0, 0}};
  f->fit_options.end_condition = INTOMO_END_FREE;
  f->fit_options.k_mode = INTOMO_K_FIXED;
  f->fit_options.k_value = 0.02;
  f->fit_options.jerk_weight = 3e-4;
  f->contour_options.feature = INTOMO_FEATURE_LOUDNESS;
  f->contour_options.f0_max_hz = 600;
  f->segment_options.segment_count = 2;
  f->segment_options.min_distance_s = 0.2;

  f->context.input_name = "take \"1\"\\dir\nnew\x01 \xC3\xA9";
  f->context.input_duration_s = 1.5;
  f->context.sample_rate_hz = 44100;
  f->context.channel_count = 2;
  f->context.endpoints = &f->endpoints;
  f->context.fit_options = &f->fit_options;
  f->context.contour_options = &f->contour_options;
  f->context.segment_options = &f->segment_options;
  f->context.segments_mode = "count";
  f->context.fps = 30;
}

/* --- tests ----------------------------------------------------------------- */

static void test_full_report(const fixture *f) {
  intomo_bytes json = {0};
  intomo_error err = {{0}};
  CHECK_STATUS(intomo_report_json(&f->report, &f->segmentation, f->via_time_s, 1, &f->context,
                                  &json, &err),
               INTOMO_OK);
  CHECK(json_valid(&json));
  char *s = as_string(&json);
  CHECK(s != NULL);
  if (!s) return;
  CHECK(json.size >= 2 && strcmp(s + json.size - 2, "}\n") == 0);
  char version[64];
  snprintf(version, sizeof version, "\"intomo_version\": \"%s\"", intomo_version());
  CHECK_CONTAINS(s, version);

  /* input */
  CHECK_CONTAINS(s, "\"name\": \"take \\\"1\\\"\\\\dir\\nnew\\u0001 \xC3\xA9\"");
  CHECK_CONTAINS(s, "\"duration_s\": 1.5,");
  CHECK_CONTAINS(s, "\"sample_rate_hz\": 44100,");
  CHECK_CONTAINS(s, "\"channels\": 2\n");

  /* options, as given */
  CHECK_CONTAINS(s, "\"start_m\": [-0.2, 0.76, 0.25]");
  CHECK_CONTAINS(s, "\"target_m\": [-0.2, 0.82, 0.55]");
  CHECK_CONTAINS(s, "\"start_velocity_m_per_s\": [0, 0, 0]");
  CHECK_CONTAINS(s, "\"end_condition\": \"free\"");
  CHECK_CONTAINS(s, "\"k_mode\": \"fixed\"");
  CHECK_CONTAINS(s, "\"k_value\": 0.02,");
  CHECK_CONTAINS(s, "\"jerk_weight\": 0.0003,");
  CHECK_CONTAINS(s, "\"fps\": 30,");
  CHECK_CONTAINS(s, "\"feature\": \"loudness\"");
  CHECK_CONTAINS(s, "\"f0_min_hz\": 60,");
  CHECK_CONTAINS(s, "\"f0_max_hz\": 600,");
  CHECK_CONTAINS(s, "\"segments\": \"count\"");
  CHECK_CONTAINS(s, "\"segment_count\": 2,\n    \"min_prominence\": 1,");
  CHECK_CONTAINS(s, "\"min_distance_s\": 0.2,");

  /* fit */
  CHECK_CONTAINS(s, "\"r_squared\": 0.95,");
  CHECK_CONTAINS(s, "\"rms_m_per_s\": null,");
  CHECK_CONTAINS(s, "\"peak_jerk_m_per_s3\": null,");
  CHECK_CONTAINS(s, "\"end_point_error_m\": 1.5e-07,");
  CHECK_CONTAINS(s, "\"k_m_per_s\": 0.0512,");
  CHECK_CONTAINS(s, "\"iterations\": 12,");
  CHECK_CONTAINS(s, "\"solve_time_s\": 0.004,");
  CHECK_CONTAINS(s, "\"converged\": true,");
  CHECK_CONTAINS(s, "\"termination\": \"CONVERGENCE: Function tolerance reached\"");
  CHECK(strstr(s, "nan") == NULL && strstr(s, "inf") == NULL);

  /* arrays */
  CHECK(array_length(s, "segments") == 2);
  CHECK(count_occurrences(s, "\"peak_time_error_s\": 0.01") == 2);
  CHECK_CONTAINS(s, "{\"start_s\": 0.5, \"end_s\": 1.2, \"peak_target_time_s\": 0.84, "
                    "\"peak_speed_time_s\": 0.85, \"peak_time_error_s\": 0.01, "
                    "\"peak_speed_m_per_s\": 0.52}");
  CHECK(array_length(s, "via_points") == 1);
  CHECK_CONTAINS(s, "{\"time_s\": 0.5, \"audio_time_s\": 0.6}");
  CHECK(array_length(s, "knots") == 4);
  CHECK_CONTAINS(s, "{\"time_s\": 0, \"audio_time_s\": 0.1, \"kind\": \"start\", \"via_point\": false}");
  CHECK_CONTAINS(s, "{\"time_s\": 0.25, \"audio_time_s\": 0.35, \"kind\": \"shape\", \"via_point\": false}");
  CHECK_CONTAINS(s, "{\"time_s\": 0.5, \"audio_time_s\": 0.6, \"kind\": \"via\", \"via_point\": true}");
  CHECK_CONTAINS(s, "{\"time_s\": 1.2, \"audio_time_s\": 1.3, \"kind\": \"end\", \"via_point\": false}");
  CHECK_CONTAINS(s, "\"knot_count\": 4,\n    \"shape_knot_count\": 1,");
  CHECK_CONTAINS(s, "\"dimensionless_jerk\": 2500,");
  CHECK(array_length(s, "peaks") == 2);
  CHECK(array_length(s, "valleys") == 1);
  CHECK_CONTAINS(s, "\"prominence_threshold\": 1.25,");
  CHECK_CONTAINS(s, "{\"frame\": 35, \"time_s\": 0.35, \"motion_time_s\": 0.25, "
                    "\"height\": 6.5, \"prominence\": 5}");
  CHECK_CONTAINS(s, "{\"frame\": 60, \"time_s\": 0.6, \"motion_time_s\": 0.5, "
                    "\"height\": 0.55}");

  /* The same inputs give the same bytes. */
  intomo_bytes again = {0};
  CHECK_STATUS(intomo_report_json(&f->report, &f->segmentation, f->via_time_s, 1, &f->context,
                                  &again, NULL),
               INTOMO_OK);
  CHECK(again.size == json.size && memcmp(again.data, json.data, json.size) == 0);
  intomo_bytes_destroy(&again);
  free(s);
  intomo_bytes_destroy(&json);
}

/* The fit's times for reading back (the leads, the time scale) keep every
 * digit; measured values are written to 9. */
static void test_exact_times(const fixture *f) {
  intomo_fit_report r = f->report;
  r.lead_in_s = 0.1 + 0.2;
  r.audio_per_motion_s = 1.0 / 3.0;
  r.k_m_per_s = 1.0 / 3.0;
  intomo_bytes json = {0};
  CHECK_STATUS(intomo_report_json(&r, NULL, NULL, 0, NULL, &json, NULL), INTOMO_OK);
  char *s = as_string(&json);
  CHECK(s != NULL);
  if (!s) return;
  CHECK_CONTAINS(s, "\"lead_in_s\": 0.30000000000000004,");
  CHECK_CONTAINS(s, "\"audio_per_motion_s\": 0.3333333333333333,");
  CHECK_CONTAINS(s, "\"k_m_per_s\": 0.333333333,");
  free(s);
  intomo_bytes_destroy(&json);
}

static void test_defaults(const fixture *f) {
  intomo_report_context context = {0};
  context.input_name = "take.wav";
  intomo_fit_report report = f->report;
  report.segments = NULL; /* segment_count 2 but no entries: an empty array */
  report.knots = NULL;
  report.knot_count = 0;
  intomo_bytes json = {0};
  CHECK_STATUS(intomo_report_json(&report, NULL, NULL, 0, &context, &json, NULL), INTOMO_OK);
  CHECK(json_valid(&json));
  char *s = as_string(&json);
  CHECK_CONTAINS(s, "\"name\": \"take.wav\"");
  CHECK_CONTAINS(s, "\"sample_rate_hz\": null,");
  CHECK_CONTAINS(s, "\"channels\": null\n");
  CHECK(s && strstr(s, "start_m") == NULL);
  CHECK_CONTAINS(s, "\"end_condition\": \"rest\"");
  CHECK_CONTAINS(s, "\"k_mode\": \"area\"");
  CHECK_CONTAINS(s, "\"k_value\": null,");
  CHECK_CONTAINS(s, "\"duration_s\": 1.2,\n    \"jerk_weight\": 1e-06,");
  CHECK_CONTAINS(s, "\"knots\": \"auto\",");
  CHECK_CONTAINS(s, "\"knot_spacing_s\": 0.08,");
  CHECK_CONTAINS(s, "\"lead\": \"auto\",");
  CHECK_CONTAINS(s, "\"max_lead_s\": 0.3,");
  CHECK_CONTAINS(s, "\"speed_epsilon_m_per_s\": 0.0001,");
  CHECK_CONTAINS(s, "\"max_iterations\": 200,");
  CHECK_CONTAINS(s, "\"max_solve_time_s\": 10,");
  CHECK_CONTAINS(s, "\"fps\": 60,");
  CHECK_CONTAINS(s, "\"feature\": \"pitch\"");
  CHECK_CONTAINS(s, "\"f0_min_hz\": 60,");
  CHECK_CONTAINS(s, "\"f0_max_hz\": 800,");
  CHECK_CONTAINS(s, "\"hop_s\": 0.01,");
  {
    /* Tuned defaults: whatever the contour module resolves them to. */
    intomo_contour_options resolved;
    intomo_contour_options_resolve(NULL, &resolved);
    char expected[96];
    snprintf(expected, sizeof expected, "\"yin_threshold\": %g,", resolved.yin_threshold);
    CHECK_CONTAINS(s, expected);
    snprintf(expected, sizeof expected, "\"floor_percentile\": %g,", resolved.floor_percentile);
    CHECK_CONTAINS(s, expected);
    CHECK(resolved.yin_threshold > 0.0 && resolved.floor_percentile > 0.0);
  }
  CHECK_CONTAINS(s, "\"segments\": \"auto\"");
  CHECK_CONTAINS(s, "\"segment_count\": null,");
  CHECK_CONTAINS(s, "\"min_prominence\": 1,");
  CHECK_CONTAINS(s, "\"min_prominence_fraction\": 0.15,");
  CHECK_CONTAINS(s, "\"min_distance_s\": 0.15,");
  CHECK_CONTAINS(s, "\"min_segment_s\": 0.1,\n    \"edge_peaks\": true\n");
  CHECK_CONTAINS(s, "\"segments\": [],");
  CHECK(array_length(s, "segments") == 0);
  CHECK_CONTAINS(s, "\"via_points\": [],");
  CHECK_CONTAINS(s, "\"knots\": []\n}\n");
  CHECK(s && strstr(s, "\"peaks\"") == NULL && strstr(s, "\"valleys\"") == NULL);
  free(s);
  intomo_bytes_destroy(&json);

  /* No context: no input section, default options. */
  CHECK_STATUS(intomo_report_json(&f->report, &f->segmentation, f->via_time_s, 1, NULL, &json,
                                  NULL),
               INTOMO_OK);
  CHECK(json_valid(&json));
  s = as_string(&json);
  CHECK(s && strstr(s, "\"input\"") == NULL);
  CHECK_CONTAINS(s, "\"fps\": 60,");
  CHECK(array_length(s, "peaks") == 2);
  free(s);
  intomo_bytes_destroy(&json);
}

static void test_strings(const fixture *f) {
  intomo_fit_report report = f->report;
  memset(report.termination, 'x', sizeof report.termination); /* no NUL inside */
  intomo_report_context context = f->context;
  context.input_name = "bad \xFF\xC0\xAF utf8 \xE2\x82\xAC \t\r\x1F end";
  intomo_bytes json = {0};
  CHECK_STATUS(intomo_report_json(&report, NULL, NULL, 0, &context, &json, NULL), INTOMO_OK);
  CHECK(json_valid(&json));
  char *s = as_string(&json);
  CHECK_CONTAINS(s, "\"name\": \"bad \\ufffd\\ufffd\\ufffd utf8 \xE2\x82\xAC \\t\\r\\u001f end\"");
  char expected[200] = "\"termination\": \"";
  size_t prefix = strlen(expected);
  memset(expected + prefix, 'x', sizeof report.termination);
  memcpy(expected + prefix + sizeof report.termination, "\"\n", 3);
  CHECK_CONTAINS(s, expected);
  free(s);
  intomo_bytes_destroy(&json);

  /* A NULL name is null; an empty one is "". */
  context.input_name = NULL;
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, &context, &json, NULL), INTOMO_OK);
  CHECK(json_valid(&json));
  s = as_string(&json);
  CHECK_CONTAINS(s, "\"name\": null,");
  free(s);
  intomo_bytes_destroy(&json);
  context.input_name = "";
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, &context, &json, NULL), INTOMO_OK);
  s = as_string(&json);
  CHECK_CONTAINS(s, "\"name\": \"\",");
  free(s);
  intomo_bytes_destroy(&json);

  /* Non-finite numbers anywhere are null. */
  intomo_fit_segment segments[2];
  memcpy(segments, f->segments, sizeof segments);
  segments[1].peak_time_error_s = NAN;
  report = f->report;
  report.segments = segments;
  report.r_squared = -INFINITY;
  double via = NAN;
  CHECK_STATUS(intomo_report_json(&report, NULL, &via, 1, NULL, &json, NULL), INTOMO_OK);
  CHECK(json_valid(&json));
  s = as_string(&json);
  CHECK_CONTAINS(s, "\"r_squared\": null,");
  CHECK_CONTAINS(s, "\"peak_time_error_s\": null,");
  CHECK_CONTAINS(s, "{\"time_s\": null, \"audio_time_s\": null}");
  free(s);
  intomo_bytes_destroy(&json);
}

static void test_report_errors(const fixture *f) {
  intomo_bytes json = {0};
  intomo_error err = {{0}};
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, NULL, NULL, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "no output");
  CHECK_STATUS(intomo_report_json(NULL, NULL, NULL, 0, NULL, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "no fit report");
  CHECK(json.data == NULL && json.size == 0);
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 2, NULL, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "2 via-points");
  intomo_segmentation seg = f->segmentation;
  seg.valleys = NULL;
  CHECK_STATUS(intomo_report_json(&f->report, &seg, NULL, 0, NULL, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "valley");
  intomo_fit_options options = {0};
  options.k_mode = (intomo_k_mode)7;
  intomo_report_context context = {0};
  context.fit_options = &options;
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, &context, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "unknown k mode 7");
  options.k_mode = INTOMO_K_AREA;
  options.end_condition = (intomo_end_condition)5;
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, &context, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "unknown end condition 5");
  intomo_contour_options contour = {0};
  contour.feature = (intomo_feature)9;
  context.fit_options = NULL;
  context.contour_options = &contour;
  CHECK_STATUS(intomo_report_json(&f->report, NULL, NULL, 0, &context, &json, &err),
               INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "unknown feature 9");
  CHECK(json.data == NULL && json.size == 0);
}

static void test_segmentation(const fixture *f) {
  intomo_segmentation seg = f->segmentation;
  seg.peak_count = 3;
  seg.valley_count = 2;
  intomo_bytes json = {0};
  intomo_error err = {{0}};
  CHECK_STATUS(intomo_segmentation_json(&seg, "a \"b\".wav", &json, &err), INTOMO_OK);
  CHECK(json_valid(&json));
  char *s = as_string(&json);
  CHECK(s && strncmp(s, "{\n  \"input\": \"a \\\"b\\\".wav\",\n  \"threshold\": 1.25,\n", 47) == 0);
  CHECK(array_length(s, "peaks") == 3);
  CHECK(array_length(s, "valleys") == 2);
  CHECK_CONTAINS(s, "{\"time_s\": 0.35, \"height\": 6.5, \"prominence\": 5}");
  CHECK_CONTAINS(s, "{\"time_s\": 1.1, \"height\": 1}");
  CHECK(json.size > 0 && s[json.size - 1] == '\n');
  free(s);
  intomo_bytes_destroy(&json);

  /* No peak: empty arrays; no name: null. */
  intomo_segmentation none = {0};
  CHECK_STATUS(intomo_segmentation_json(&none, NULL, &json, &err), INTOMO_OK);
  CHECK(json_valid(&json));
  s = as_string(&json);
  CHECK_CONTAINS(s, "\"input\": null,");
  CHECK_CONTAINS(s, "\"peaks\": [],\n  \"valleys\": []\n}\n");
  CHECK(array_length(s, "peaks") == 0);
  free(s);
  intomo_bytes_destroy(&json);

  CHECK_STATUS(intomo_segmentation_json(NULL, "x", &json, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "no segmentation");
  CHECK_STATUS(intomo_segmentation_json(&seg, "x", NULL, &err), INTOMO_ERR_INVALID_ARGUMENT);
  seg.peaks = NULL;
  CHECK_STATUS(intomo_segmentation_json(&seg, "x", &json, &err), INTOMO_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(err.message, "3 peaks but no peak array");
  CHECK(json.data == NULL);
}

/* The validator itself rejects what it must. */
static void test_validator(void) {
  static const char *const bad[] = {
      "{",        "{\"a\": }",     "{\"a\": nan}",  "{\"a\": 01}",  "{\"a\": 1,}",
      "{\"a\" 1}", "{\"a\": \"\x01\"}", "{\"a\": [1 2]}", "{\"a\": -}", "{} x",
      "{\"a\": \"\\x\"}", "{\"a\": \"\xFF\"}", "{\"a\": 1.}", "{\"a\": tru}"};
  static const char *const good[] = {
      "{}", "{\"a\": [1, -0.5e-3, true, null, {\"b\": \"\\u00e9\"}]}\n"};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    intomo_bytes b = {(unsigned char *)bad[i], strlen(bad[i])};
    CHECK(!json_valid(&b));
  }
  for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
    intomo_bytes b = {(unsigned char *)good[i], strlen(good[i])};
    CHECK(json_valid(&b));
  }
}

int main(void) {
  fixture f;
  fixture_init(&f);
  test_validator();
  test_full_report(&f);
  test_exact_times(&f);
  test_defaults(&f);
  test_strings(&f);
  test_report_errors(&f);
  test_segmentation(&f);
  return check_summary("report");
}
