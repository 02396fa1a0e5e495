/* calib/hfc_intrinsics on real photos (acceptance criterion 1): OpenCV's sample chessboard
 * images left*.jpg (9x6 inner corners, 25 mm) with a fixed aspect ratio against OpenCV's
 * published left_intrinsics.yml: fx, fy within 0.5%, cx, cy within 2 px (after converting our
 * COLMAP principal point to OpenCV's convention, -0.5), RMS within 10% of 0.3926 px. Then the
 * outlier-view rejection and the argument checks. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "calib/hfc_board.h"
#include "calib/hfc_intrinsics.h"
#include "core/hfc_error.h"
#include "hfc_test.h"

/* left_intrinsics.yml (OpenCV convention). */
#define REF_F 535.91573396163199
#define REF_CX 342.28315473308373
#define REF_CY 235.57082909788173
#define REF_RMS 0.39259098975581364

static const int FRAMES[13] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};
static hfc_board_detection g_det[13];
static const char *g_names[13];
static char g_paths[13][4096];
static int g_loaded;

static int load(void) {
  if (g_loaded) return 1;
  if (!hfc_test_data_dir()) return 0;
  hfc_board b = hfc_board_chessboard(9, 6, 0.025);
  for (int i = 0; i < 13; i++) {
    char rel[64];
    snprintf(rel, sizeof rel, "opencv_chessboard_calib/left%02d.jpg", FRAMES[i]);
    snprintf(g_paths[i], sizeof g_paths[i], "%s", hfc_test_data_path(rel));
    g_names[i] = g_paths[i];
    HFC_ASSERT_OK(hfc_board_detect_file(&b, g_paths[i], &g_det[i]));
    assert_int_equal(g_det[i].n, 54);
    assert_int_equal(g_det[i].width, 640);
  }
  g_loaded = 1;
  return 1;
}

static void test_opencv_reference(void **state) {
  (void)state;
  if (!load()) skip();
  hfc_board b = hfc_board_chessboard(9, 6, 0.025);
  hfc_intrinsics_opts o = hfc_intrinsics_opts_default();
  o.fix_aspect = 1;
  hfc_intrinsics_result r;
  HFC_ASSERT_OK(hfc_intrinsics_calibrate(&b, g_det, 13, g_names, "left", &o, &r));
  print_message("left*.jpg: fx %.4f fy %.4f cx %.4f cy %.4f (OpenCV convention) RMS %.5f; "
                "reference f %.4f cx %.4f cy %.4f RMS %.5f\n",
                r.K.fx, r.K.fy, r.K.cx - 0.5, r.K.cy - 0.5, r.rms, REF_F, REF_CX, REF_CY,
                REF_RMS);
  print_message("k1 %.5f k2 %.5f p1 %.6f p2 %.6f k3 %.5f\n", r.K.dist[0], r.K.dist[1],
                r.K.dist[2], r.K.dist[3], r.K.dist[4]);
  assert_int_equal(r.n_used, 13);
  assert_int_equal(r.width, 640);
  assert_int_equal(r.height, 480);
  HFC_ASSERT_NEAR(r.K.fx / REF_F, 1.0, 0.005);
  HFC_ASSERT_NEAR(r.K.fy / REF_F, 1.0, 0.005);
  HFC_ASSERT_NEAR(r.K.fx, r.K.fy, 1e-9); /* --fix-aspect: fx / fy = 1 */
  HFC_ASSERT_NEAR(r.K.cx - 0.5, REF_CX, 2.0);
  HFC_ASSERT_NEAR(r.K.cy - 0.5, REF_CY, 2.0);
  HFC_ASSERT_NEAR(r.rms / REF_RMS, 1.0, 0.10);
  /* The overall RMS is the root of the mean squared corner distance: recompute it from the
   * per-view RMS values and from our own projection. */
  double s2 = 0.0, p2 = 0.0;
  int np = 0;
  for (int v = 0; v < 13; v++) {
    s2 += r.view_rms[v] * r.view_rms[v] * g_det[v].n;
    for (int k = 0; k < g_det[v].n; k++) {
      double uv[2];
      assert_int_equal(hfc_intrinsics_project(&b, &r, v, g_det[v].ids[k], uv), 0);
      p2 += pow(uv[0] - g_det[v].uv[2 * k], 2) + pow(uv[1] - g_det[v].uv[2 * k + 1], 2);
    }
    np += g_det[v].n;
  }
  HFC_ASSERT_NEAR(sqrt(s2 / np), r.rms, 1e-6);
  HFC_ASSERT_NEAR(sqrt(p2 / np), r.rms, 1e-4);
  /* left02.jpg is the reference's worst view (1.18 px); ours agrees. */
  HFC_ASSERT_NEAR(r.view_rms[1], 1.182, 0.12);
  hfc_intrinsics_result_free(&r);
}

/* --reject 0.5: left02 (about 1.2 px) goes, nothing else; the RMS drops. */
static void test_rejection(void **state) {
  (void)state;
  if (!load()) skip();
  hfc_board b = hfc_board_chessboard(9, 6, 0.025);
  hfc_intrinsics_opts o = hfc_intrinsics_opts_default();
  o.fix_aspect = 1;
  o.reject_px = 0.5;
  hfc_intrinsics_result r;
  HFC_ASSERT_OK(hfc_intrinsics_calibrate(&b, g_det, 13, g_names, "left", &o, &r));
  print_message("--reject 0.5: %d of 13 views kept, RMS %.4f px, left02 %.3f px\n", r.n_used,
                r.rms, r.view_rms[1]);
  assert_int_equal(r.view_used[1], 0);
  assert_int_equal(r.n_used, 12);
  assert_true(r.view_rms[1] > 0.5);
  assert_true(r.rms < 0.3);
  for (int v = 0; v < 13; v++)
    if (v != 1) assert_true(r.view_rms[v] <= 0.5);
  hfc_intrinsics_result_free(&r);
  /* A threshold below every view stops at min_views. */
  o.reject_px = 0.01;
  HFC_ASSERT_OK(hfc_intrinsics_calibrate(&b, g_det, 13, g_names, "left", &o, &r));
  assert_int_equal(r.n_used, 3);
  hfc_intrinsics_result_free(&r);
}

static void test_errors(void **state) {
  (void)state;
  if (!load()) skip();
  hfc_board b = hfc_board_chessboard(9, 6, 0.025);
  hfc_intrinsics_result r;
  hfc_board_detection none[3];
  memset(none, 0, sizeof none);
  HFC_ASSERT_FAILS_WITH(hfc_intrinsics_calibrate(&b, none, 3, NULL, "cam07", NULL, &r),
                        "camera cam07: board found in 0 of 3 images");
  HFC_ASSERT_FAILS_WITH(hfc_intrinsics_calibrate(&b, g_det, 2, NULL, "cam07", NULL, &r),
                        "2 of 2");
  /* One view of another size. */
  hfc_board_detection d[4];
  memcpy(d, g_det, sizeof d);
  d[3].width = 800;
  HFC_ASSERT_FAILS_WITH(hfc_intrinsics_calibrate(&b, d, 4, g_names, "left", NULL, &r), "left04.jpg: image size 800x480");
  hfc_intrinsics_opts o = hfc_intrinsics_opts_default();
  o.reject_px = -1;
  HFC_ASSERT_FAILS_WITH(hfc_intrinsics_calibrate(&b, g_det, 4, NULL, "left", &o, &r), "threshold");
}

static int teardown(void **state) {
  (void)state;
  for (int i = 0; i < 13; i++) hfc_board_detection_free(&g_det[i]);
  return 0;
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_opencv_reference),
      cmocka_unit_test(test_rejection),
      cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests(tests, NULL, teardown);
}
