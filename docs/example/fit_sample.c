/* fit_sample — the intomo library from an installed copy: decode a voice,
 * find its contour, split it at the valleys between its accents, fit the
 * reach and write it as a glTF clip.
 *
 *   fit_sample VOICE.wav CLIP.glb
 *
 * prints "VOICE.wav: N segments, R^2 X" and exits 0, or prints the library's
 * message and exits 1. Build it with CMake (CMakeLists.txt beside this file:
 * find_package(intomo)) or with pkg-config:
 *   cc -std=c11 fit_sample.c $(pkg-config --static --cflags --libs intomo)
 */
#include <stdio.h>
#include <stdlib.h>

#include <intomo/intomo.h>

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s VOICE.wav CLIP.glb\n", argv[0]);
    return 1;
  }
  const char *input = argv[1];
  const char *output = argv[2];

  intomo_error err;
  intomo_audio audio = {0};
  intomo_contour contour = {0};
  intomo_segmentation segmentation = {0};
  intomo_trajectory trajectory = {0};
  intomo_fit_report report = {0};
  intomo_fit_endpoints endpoints;
  double *via = NULL;
  int rc = 1;

  /* 1. decode: any file libsndfile reads, averaged to mono. */
  if (intomo_audio_decode_file(input, &audio, &err) != INTOMO_OK) {
    fprintf(stderr, "fit_sample: %s\n", err.message);
    goto done;
  }
  /* 2. contour: pitch every 10 ms (NULL options: the defaults). */
  if (intomo_contour_analyse(&audio, NULL, input, &contour, &err) != INTOMO_OK) {
    fprintf(stderr, "fit_sample: %s\n", err.message);
    goto done;
  }
  /* 3. segment: one segment per accent, a via-point in each valley. */
  if (intomo_segment_find(&contour, NULL, &segmentation, &err) != INTOMO_OK) {
    fprintf(stderr, "fit_sample: %s: %s\n", input, err.message);
    goto done;
  }
  via = malloc((segmentation.valley_count + 1) * sizeof *via);
  if (!via) {
    fprintf(stderr, "fit_sample: out of memory\n");
    goto done;
  }
  intomo_segment_via_times(&segmentation, &contour, intomo_fit_time_scale(&contour, NULL), via);

  /* 4. fit: a rest-to-rest reach from the default start to the default cup. */
  intomo_fit_endpoints_default(&endpoints);
  if (intomo_fit(&contour, &endpoints, via, segmentation.valley_count, NULL, &trajectory, &report,
                 &err) != INTOMO_OK) {
    fprintf(stderr, "fit_sample: %s: %s\n", input, err.message);
    goto done;
  }

  /* 5. export: .glb, written atomically (zeroed options: 60 keys/s, the arm rig). */
  intomo_clip_options clip = {0};
  clip.input_name = input;
  if (intomo_export_gltf_file(output, &trajectory, &endpoints, &report, &clip, &err) !=
      INTOMO_OK) {
    fprintf(stderr, "fit_sample: %s\n", err.message);
    goto done;
  }

  printf("%s: %zu segment%s, R^2 %.3f, wrote %s (intomo %s)\n", input, report.segment_count,
         report.segment_count == 1 ? "" : "s", report.r_squared, output, intomo_version());
  rc = 0;

done:
  free(via);
  intomo_fit_report_destroy(&report);
  intomo_trajectory_destroy(&trajectory);
  intomo_segmentation_destroy(&segmentation);
  intomo_contour_destroy(&contour);
  intomo_audio_destroy(&audio);
  return rc;
}
