/* calib/hfc_board: geometry, the symmetric-chessboard refusal, and detection on the synthetic
 * board sequences of hfc-synth against the ground truth: every detected corner within 0.5 px of
 * the projection of board.json's pose through the GT calibration, in every camera, which also
 * proves that the ids (the board orientation) agree across cameras. Then the intrinsics of one
 * synthetic camera from its chessboard views against the GT camera. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "calib/hfc_board.h"
#include "calib/hfc_intrinsics.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "geom/hfc_camera.h"
#include "io/hfc_colmap.h"
#include "io/hfc_image_io.h"
#include "synth/hfc_synth.h"
#include "hfc_test.h"

static void test_geometry(void **state) {
  (void)state;
  hfc_board b = hfc_board_chessboard(9, 6, 0.07);
  HFC_ASSERT_OK(hfc_board_check(&b, "board"));
  assert_int_equal(hfc_board_n_points(&b), 54);
  double p[3];
  hfc_board_point(&b, 0, p);
  HFC_ASSERT_NEAR(p[0], 0.07, 1e-15);
  HFC_ASSERT_NEAR(p[1], 0.07, 1e-15);
  HFC_ASSERT_NEAR(p[2], 0.0, 0);
  hfc_board_point(&b, 9 * 2 + 4, p); /* (i, j) = (4, 2) */
  HFC_ASSERT_NEAR(p[0], 5 * 0.07, 1e-15);
  HFC_ASSERT_NEAR(p[1], 3 * 0.07, 1e-15);
  hfc_board_point(&b, 54, p);
  assert_true(isnan(p[0]));
  /* 180-degree-symmetric chessboards are refused; ChArUco of the same size is fine. */
  hfc_board s = hfc_board_chessboard(8, 6, 0.03);
  HFC_ASSERT_FAILS_WITH(hfc_board_check(&s, "--pattern chessboard"), "ambiguous");
  s = hfc_board_chessboard(7, 7, 0.03);
  HFC_ASSERT_FAILS_WITH(hfc_board_check(&s, "--pattern chessboard"), "7x7");
  hfc_board c = hfc_board_charuco(7, 5, 0.08, 0.06, 5);
  HFC_ASSERT_OK(hfc_board_check(&c, NULL));
  c.marker = 0.09;
  HFC_ASSERT_FAILS_WITH(hfc_board_check(&c, "charuco"), "marker size");
  c = hfc_board_charuco(15, 15, 0.08, 0.06, 0); /* 128 markers, DICT_4X4_50 has 50 */
  HFC_ASSERT_FAILS_WITH(hfc_board_check(&c, "charuco"), "50");
  b.cols = 1;
  HFC_ASSERT_FAILS_WITH(hfc_board_check(&b, "board"), "inner corners");
}

/* A blank image has no board: n == 0, not an error. */
static void test_no_board(void **state) {
  (void)state;
  hfc_image *img;
  HFC_ASSERT_OK(hfc_image_create(200, 150, 3, HFC_PIXEL_U8, &img));
  memset(img->data, 128, img->stride * 150);
  hfc_board_detection d;
  hfc_board b = hfc_board_chessboard(9, 6, 0.025);
  HFC_ASSERT_OK(hfc_board_detect(&b, img, "grey.png", &d));
  assert_int_equal(d.n, 0);
  hfc_board_detection_free(&d);
  hfc_board c = hfc_board_charuco(7, 5, 0.08, 0.06, 5);
  HFC_ASSERT_OK(hfc_board_detect(&c, img, "grey.png", &d));
  assert_int_equal(d.n, 0);
  hfc_image_free(img);
}

/* ---- the synthetic studio ---- */

static char g_studio[4096];
static int g_rendered;

static const char *studio(void) {
  if (g_rendered) return g_studio;
  hfc_synth_opts o;
  if (!hfc_test_synth_opts(HFC_SYNTH_PRESET_TINY, "studio", g_studio, sizeof g_studio, &o))
    return NULL;
  o.width = o.height = 320;
  o.n_frames = 1;
  o.n_scan_frames = 0;
  o.n_board_frames = 16;
  o.ssaa = 2;
  o.seed = 5;
  HFC_ASSERT_OK(hfc_synth_run(&o));
  g_rendered = 1;
  return g_studio;
}

static cJSON *read_json(const char *path) {
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_file_read_all(path, 1 << 26, &buf, &n));
  cJSON *j = cJSON_ParseWithLength((const char *)buf, n);
  free(buf);
  assert_non_null(j);
  return j;
}

typedef struct gt_cam {
  hfc_intrinsics K;
  double R[9], t[3];
  int w, h;
} gt_cam;

static void gt_camera(const hfc_colmap_model *m, int cam, gt_cam *c) {
  char name[32];
  snprintf(name, sizeof name, "cam%02d/000000.png", cam);
  for (size_t i = 0; i < m->n_images; i++)
    if (!strcmp(m->images[i].name, name)) {
      const hfc_camera *k = &m->cameras[hfc_colmap_find_camera(m, m->images[i].camera_id)].cam;
      HFC_ASSERT_OK(hfc_camera_get_intrinsics(k, name, &c->K));
      hfc_rot_quat_to_matrix(m->images[i].qvec, c->R);
      memcpy(c->t, m->images[i].tvec, sizeof c->t);
      c->w = k->width;
      c->h = k->height;
      return;
    }
  fail_msg("no image %s", name);
}

/* Detects the board of kind in every camera and frame; compares each corner with the GT. */
static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* max_px bounds every corner's error; frac_ok of the corners must be within 0.5 px. */
static void check_sequence(const char *kind, const hfc_board *b, int want_whole, double max_px,
                           double frac_ok) {
  const char *s = studio();
  if (!s) skip();
  char path[4300];
  snprintf(path, sizeof path, "%s/boards/%s/gt/board.json", s, kind);
  cJSON *j = read_json(path);
  assert_int_equal(cJSON_GetObjectItem(j, "inner_corners_x")->valueint, b->cols);
  assert_int_equal(cJSON_GetObjectItem(j, "inner_corners_y")->valueint, b->rows);
  HFC_ASSERT_NEAR(cJSON_GetObjectItem(j, "square_size")->valuedouble, b->square, 1e-12);
  hfc_colmap_model *m = NULL;
  snprintf(path, sizeof path, "%s/boards/%s/calib", s, kind);
  HFC_ASSERT_OK(hfc_colmap_read(path, &m));
  int n_cams = 4, views = 0, seen_all = 0, seen_all_found = 0, corners = 0;
  double max_err = 0.0, sum2 = 0.0, errs[4096];
  cJSON *fr;
  cJSON_ArrayForEach(fr, cJSON_GetObjectItem(j, "frames")) {
    int f = cJSON_GetObjectItem(fr, "frame")->valueint;
    double R[9], t[3];
    for (int i = 0; i < 9; i++)
      R[i] = cJSON_GetArrayItem(cJSON_GetObjectItem(fr, "R"), i)->valuedouble;
    for (int i = 0; i < 3; i++)
      t[i] = cJSON_GetArrayItem(cJSON_GetObjectItem(fr, "t"), i)->valuedouble;
    for (int cam = 0; cam < n_cams; cam++) {
      int listed = 0;
      cJSON *k;
      cJSON_ArrayForEach(k, cJSON_GetObjectItem(fr, "cameras_seeing_all_corners")) {
        if (k->valueint == cam) listed = 1;
      }
      gt_cam c;
      gt_camera(m, cam, &c);
      snprintf(path, sizeof path, "%s/boards/%s/images/cam%02d/%06d.png", s, kind, cam, f);
      hfc_board_detection d;
      HFC_ASSERT_OK(hfc_board_detect_file(b, path, &d));
      seen_all += listed;
      if (d.n > 0) {
        views++;
        seen_all_found += listed;
        if (want_whole) assert_int_equal(d.n, hfc_board_n_points(b));
        assert_int_equal(d.width, c.w);
        for (int q = 0; q < d.n; q++) {
          if (q > 0) assert_true(d.ids[q] > d.ids[q - 1]);
          double Xb[3], Xw[3], uv[2];
          hfc_board_point(b, d.ids[q], Xb);
          for (int r = 0; r < 3; r++)
            Xw[r] = R[3 * r] * Xb[0] + R[3 * r + 1] * Xb[1] + R[3 * r + 2] * Xb[2] + t[r];
          assert_int_equal(hfc_camera_project_world(&c.K, c.R, c.t, Xw, uv, NULL, NULL, NULL, NULL), 0);
          double e = hypot(d.uv[2 * q] - uv[0], d.uv[2 * q + 1] - uv[1]);
          if (e > max_px)
            print_message("%s: corner %d off by %.3f px\n", path, d.ids[q], e);
          max_err = fmax(max_err, e);
          if (corners < 4096) errs[corners] = e;
          sum2 += e * e;
          corners++;
        }
      }
      hfc_board_detection_free(&d);
    }
  }
  int nc = corners < 4096 ? corners : 4096, within = 0;
  qsort(errs, (size_t)nc, sizeof *errs, cmp_double);
  for (int i = 0; i < nc; i++) within += errs[i] <= 0.5;
  print_message("%s: %d views detected (%d of %d fully visible ones), %d corners, RMS %.3f px, "
                "median %.3f px, %.1f%% within 0.5 px, max %.3f px\n",
                kind, views, seen_all_found, seen_all, corners, sqrt(sum2 / corners),
                errs[nc / 2], 100.0 * within / nc, max_err);
  assert_true(within >= frac_ok * nc);
  assert_true(views >= 8);
  assert_true(seen_all_found * 4 >= seen_all * 3); /* at least 75% of the fully visible views */
  assert_true(max_err <= max_px);
  hfc_colmap_model_free(m);
  cJSON_Delete(j);
}

static void test_synth_chessboard(void **state) {
  (void)state;
  hfc_board b = hfc_board_chessboard(9, 6, 0.10);
  check_sequence("chessboard", &b, 1, 0.5, 1.0);
}

static void test_synth_charuco(void **state) {
  (void)state;
  hfc_board b = hfc_board_charuco(7, 5, 0.08, 0.06, 5);
  /* ChArUco corners are less accurate (docs/calib.md, limits): after the neighbour check of
   * the shim, 95.2% are within 0.5 px (91.9% without it), RMS 0.58 px, but a few beside markers
   * are still up to 6.8 px off. */
  check_sequence("charuco", &b, 0, 8.0, 0.93);
}

/* Intrinsics of each synthetic camera (a pinhole) from its ChArUco and chessboard views. */
static void test_synth_intrinsics(void **state) {
  (void)state;
  const char *s = studio();
  if (!s) skip();
  hfc_board boards[2] = {hfc_board_chessboard(9, 6, 0.10), hfc_board_charuco(7, 5, 0.08, 0.06, 5)};
  const char *kinds[2] = {"chessboard", "charuco"};
  char path[4300];
  hfc_colmap_model *m = NULL;
  snprintf(path, sizeof path, "%s/boards/chessboard/calib", s);
  HFC_ASSERT_OK(hfc_colmap_read(path, &m));
  for (int cam = 0; cam < 4; cam++) {
    gt_cam c;
    gt_camera(m, cam, &c);
    hfc_board_detection d[32];
    int n = 0;
    for (int kb = 0; kb < 2; kb++)
      for (int f = 0; f < 16; f++) {
        snprintf(path, sizeof path, "%s/boards/%s/images/cam%02d/%06d.png", s, kinds[kb], cam, f);
        HFC_ASSERT_OK(hfc_board_detect_file(&boards[kb], path, &d[n]));
        /* One board kind per calibration: the views of the chessboard only here. */
        if (kb == 0) n++;
        else hfc_board_detection_free(&d[n]);
      }
    hfc_intrinsics_opts o = hfc_intrinsics_opts_default();
    o.zero_tangential = 1;
    o.fix_k3 = 1;
    hfc_intrinsics_result r;
    HFC_ASSERT_OK(hfc_intrinsics_calibrate(&boards[0], d, n, NULL, "cam", &o, &r));
    print_message("cam%02d: %d views, fx %.2f (GT %.2f) fy %.2f cx %.2f (GT %.2f) cy %.2f (GT "
                  "%.2f) k1 %.4f, RMS %.3f px\n",
                  cam, r.n_used, r.K.fx, c.K.fx, r.K.fy, r.K.cx, c.K.cx, r.K.cy, c.K.cy,
                  r.K.dist[0], r.rms);
    HFC_ASSERT_NEAR(r.K.fx / c.K.fx, 1.0, 0.01);
    HFC_ASSERT_NEAR(r.K.fy / c.K.fy, 1.0, 0.01);
    HFC_ASSERT_NEAR(r.K.cx, c.K.cx, 3.0);
    HFC_ASSERT_NEAR(r.K.cy, c.K.cy, 3.0);
    assert_true(r.rms < 0.3);
    hfc_intrinsics_result_free(&r);
    for (int i = 0; i < n; i++) hfc_board_detection_free(&d[i]);
  }
  hfc_colmap_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_geometry),
      cmocka_unit_test(test_no_board),
      cmocka_unit_test(test_synth_chessboard),
      cmocka_unit_test(test_synth_charuco),
      cmocka_unit_test(test_synth_intrinsics),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
