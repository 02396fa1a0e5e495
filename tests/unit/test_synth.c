/* The synthetic studio: camera ring geometry, board images against their GT poses, GT masks
 * against re-rendered GT meshes, and triangulation of the noise-free GT keypoints. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_image.h"
#include "io/hfc_colmap.h"
#include "io/hfc_image_io.h"
#include "io/hfc_openpose.h"
#include "io/hfc_ply.h"
#include "render/hfc_raster.h"
#include "shim/hfc_aruco_shim.h"
#include "synth/hfc_synth.h"
#include "hfc_test.h"

/* The studio shared by the tests below: rendered once. */
static char g_studio[4096];
static int g_rendered;
static hfc_synth_opts g_opts;

static const char *studio(void) {
  if (g_rendered) return g_studio;
  const char *data = hfc_test_data_dir();
  if (!data) return NULL;
  snprintf(g_studio, sizeof g_studio, "%s", hfc_test_path("studio"));
  hfc_synth_opts *o = &g_opts;
  HFC_ASSERT_OK(hfc_synth_opts_preset(HFC_SYNTH_PRESET_TINY, o));
  o->out_dir = g_studio;
  o->data_dir = data;
  o->width = o->height = 160;
  o->n_frames = 2;
  o->n_scan_frames = 0;
  o->n_board_frames = 4;
  o->keypoint_noise = 0; /* exact projections, for the triangulation test */
  o->seed = 3;
  HFC_ASSERT_OK(hfc_synth_run(o));
  g_rendered = 1;
  return g_studio;
}

static void cam_of_model(const hfc_colmap_model *m, size_t i, hfc_synth_camera *c) {
  const hfc_colmap_image *im = &m->images[i];
  const hfc_camera *k = &m->cameras[hfc_colmap_find_camera(m, im->camera_id)].cam;
  hfc_rot_quat_to_matrix(im->qvec, c->R);
  memcpy(c->t, im->tvec, sizeof c->t);
  c->fx = k->params[0];
  c->fy = k->params[1];
  c->cx = k->params[2];
  c->cy = k->params[3];
  c->width = k->width;
  c->height = k->height;
}

/* Image index of camXX/NNNNNN.png in the model. */
static size_t find_image(const hfc_colmap_model *m, int cam, int frame) {
  char name[32];
  snprintf(name, sizeof name, "cam%02d/%06d.png", cam, frame);
  for (size_t i = 0; i < m->n_images; i++)
    if (!strcmp(m->images[i].name, name)) return i;
  fail_msg("no image %s", name);
  return 0;
}

static void test_camera_ring(void **state) {
  (void)state;
  hfc_synth_opts o;
  HFC_ASSERT_OK(hfc_synth_opts_preset(HFC_SYNTH_PRESET_FULL, &o));
  hfc_synth_camera cams[16];
  double target[3] = {0.1, 0.9, -0.2};
  hfc_synth_camera_ring(&o, target, cams);
  for (int k = 0; k < o.n_cameras; k++) {
    double uv[2], C[3];
    /* The target projects to the principal point, the centre is on the ring, R is a rotation. */
    assert_int_equal(hfc_synth_camera_project(&cams[k], target, uv), 0);
    HFC_ASSERT_NEAR(uv[0], 0.5 * o.width, 1e-9);
    HFC_ASSERT_NEAR(uv[1], 0.5 * o.height, 1e-9);
    hfc_pose_center(cams[k].R, cams[k].t, C);
    HFC_ASSERT_NEAR(hypot(C[0] - target[0], C[2] - target[2]), o.radius, 1e-9);
    HFC_ASSERT_NEAR(C[1], o.cam_height, 1e-9);
    double det = cams[k].R[0] * (cams[k].R[4] * cams[k].R[8] - cams[k].R[5] * cams[k].R[7]) -
                 cams[k].R[1] * (cams[k].R[3] * cams[k].R[8] - cams[k].R[5] * cams[k].R[6]) +
                 cams[k].R[2] * (cams[k].R[3] * cams[k].R[7] - cams[k].R[4] * cams[k].R[6]);
    HFC_ASSERT_NEAR(det, 1.0, 1e-12);
    /* Image "down" is world -Y (cameras stand upright). */
    assert_true(cams[k].R[4] < 0);
  }
}

static void test_opts_check(void **state) {
  (void)state;
  hfc_synth_opts o;
  HFC_ASSERT_OK(hfc_synth_opts_preset(HFC_SYNTH_PRESET_TINY, &o));
  assert_int_equal(o.n_cameras, 4);
  assert_int_equal(o.n_frames, 10);
  assert_int_equal(o.width, 256);
  o.out_dir = "x";
  HFC_ASSERT_OK(hfc_synth_opts_check(&o));
  o.ssaa = 9;
  HFC_ASSERT_FAILS_WITH(hfc_synth_opts_check(&o), "--ssaa");
  HFC_ASSERT_FAILS_WITH(hfc_synth_opts_preset(7, &o), "--preset");
}

/* The ChArUco texture: OpenCV's layout (top-left square black, markers inside the white
 * squares with a white margin), and refusals of bad sizes. */
static void test_charuco_texture(void **state) {
  (void)state;
  hfc_image *t = NULL;
  HFC_ASSERT_OK(hfc_aruco_charuco_texture(8, 6, 0.75, HFC_ARUCO_DICT_5X5_100, 32, &t));
  assert_int_equal(t->width, 256);
  assert_int_equal(t->height, 192);
  assert_int_equal(t->channels, 1);
  const uint8_t *row = hfc_image_row(t, 16);
  assert_int_equal(row[16], 0);        /* centre of square (0, 0): black */
  assert_int_equal(row[48 + 14], 255); /* square (1, 0): the white margin around its marker */
  row = hfc_image_row(t, 2);
  assert_int_equal(row[32 + 16], 255);
  long black = 0;
  for (int y = 0; y < t->height; y++)
    for (int x = 0; x < t->width; x++) black += ((uint8_t *)hfc_image_row(t, y))[x] < 128;
  /* 24 black squares (half of 48) plus the markers' black cells. */
  double frac = (double)black / (t->width * t->height);
  HFC_ASSERT_NEAR(frac, 0.5 + 0.25 * 0.5625, 0.2);
  hfc_image_free(t);
  HFC_ASSERT_FAILS_WITH(hfc_aruco_charuco_texture(1, 6, 0.75, HFC_ARUCO_DICT_5X5_100, 32, &t),
                        "squares");
  HFC_ASSERT_FAILS_WITH(hfc_aruco_charuco_texture(8, 6, 1.5, HFC_ARUCO_DICT_5X5_100, 32, &t),
                        "marker ratio");
  HFC_ASSERT_FAILS_WITH(hfc_aruco_charuco_texture(20, 20, 0.75, HFC_ARUCO_DICT_4X4_50, 32, &t),
                        "markers needed");
}

/* Reads a whole JSON file. */
static cJSON *read_json(const char *path) {
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_file_read_all(path, 1 << 26, &buf, &n));
  cJSON *j = cJSON_ParseWithLength((const char *)buf, n);
  free(buf);
  assert_non_null(j);
  return j;
}

/* Chessboard frames: at the projection of every square's centre (with the GT pose), the image
 * is dark for black squares and light for white ones, in each camera that sees all corners. */
static void test_board_poses(void **state) {
  (void)state;
  const char *s = studio();
  if (!s) skip();
  char path[4200];
  snprintf(path, sizeof path, "%s/boards/chessboard/gt/board.json", s);
  cJSON *j = read_json(path);
  double sq = cJSON_GetObjectItem(j, "square_size")->valuedouble;
  int nx = cJSON_GetObjectItem(j, "squares_x")->valueint;
  int ny = cJSON_GetObjectItem(j, "squares_y")->valueint;
  hfc_colmap_model *m = NULL;
  snprintf(path, sizeof path, "%s/boards/chessboard/calib", s);
  HFC_ASSERT_OK(hfc_colmap_read(path, &m));
  int checked = 0, wrong = 0, views = 0;
  cJSON *fr;
  cJSON_ArrayForEach(fr, cJSON_GetObjectItem(j, "frames")) {
    int f = cJSON_GetObjectItem(fr, "frame")->valueint;
    double R[9], t[3];
    for (int i = 0; i < 9; i++) R[i] = cJSON_GetArrayItem(cJSON_GetObjectItem(fr, "R"), i)->valuedouble;
    for (int i = 0; i < 3; i++) t[i] = cJSON_GetArrayItem(cJSON_GetObjectItem(fr, "t"), i)->valuedouble;
    cJSON *k;
    cJSON_ArrayForEach(k, cJSON_GetObjectItem(fr, "cameras_seeing_all_corners")) {
      hfc_synth_camera c;
      cam_of_model(m, find_image(m, k->valueint, f), &c);
      hfc_image *img = NULL;
      snprintf(path, sizeof path, "%s/boards/chessboard/images/cam%02d/%06d.png", s, k->valueint, f);
      HFC_ASSERT_OK(hfc_image_read_as(path, HFC_PIXEL_F32, 1, &img));
      views++;
      for (int y = 0; y < ny; y++)
        for (int x = 0; x < nx; x++) {
          double Xb[2] = {(x + 0.5) * sq, (y + 0.5) * sq}, Xw[3], uv[2];
          for (int r = 0; r < 3; r++) Xw[r] = R[3 * r] * Xb[0] + R[3 * r + 1] * Xb[1] + t[r];
          assert_int_equal(hfc_synth_camera_project(&c, Xw, uv), 0);
          float v = ((float *)hfc_image_row(img, (int)uv[1]))[(int)uv[0]];
          int black = ((x + y) & 1) == 0;
          checked++;
          if (black ? v > 0.3f : v < 0.45f) wrong++;
        }
      hfc_image_free(img);
    }
  }
  print_message("board: %d squares checked in %d views, %d wrong\n", checked, views, wrong);
  assert_true(views >= 2);
  /* The boards now face a camera from near the ring centre and are seen by its neighbours at
   * up to 60 degrees: in these 160x160 test images a square spans a few pixels there, and the
   * pixel under a square's centre can be the anti-aliased edge (2 of 140 here). A wrong layout,
   * colour or orientation gets about half the squares wrong, so 2% still catches it. */
  assert_true(wrong * 50 <= checked);
  hfc_colmap_model_free(m);
  cJSON_Delete(j);
}

/* GT masks against the GT meshes re-rendered with the rasteriser at the studio's supersampling
 * (coverage >= 1/2 of the ss x ss subsamples): IoU > 0.999 per image. */
static void test_masks_vs_meshes(void **state) {
  (void)state;
  const char *s = studio();
  if (!s) skip();
  char path[4200];
  hfc_colmap_model *m = NULL;
  snprintf(path, sizeof path, "%s/calib", s);
  HFC_ASSERT_OK(hfc_colmap_read(path, &m));
  int S = g_opts.ssaa;
  double worst = 1.0;
  for (int f = 0; f < g_opts.n_frames; f++) {
    hfc_mesh *mesh = NULL;
    snprintf(path, sizeof path, "%s/gt/meshes/%06d.ply", s, f);
    HFC_ASSERT_OK(hfc_ply_read(path, &mesh));
    hfc_raster_mesh rm = {mesh->n_vertices, mesh->positions, NULL, mesh->n_faces,
                          mesh->face_vertices, NULL, NULL, NULL};
    for (int k = 0; k < g_opts.n_cameras; k++) {
      hfc_synth_camera c;
      cam_of_model(m, find_image(m, k, f), &c);
      hfc_raster *r = NULL;
      HFC_ASSERT_OK(hfc_raster_create(S * c.width, S * c.height, &r));
      hfc_raster_camera rc = {c.fx, c.fy, c.cx, c.cy, {0}, {0}, HFC_RASTER_ZNEAR_DEFAULT};
      memcpy(rc.R, c.R, sizeof rc.R);
      memcpy(rc.t, c.t, sizeof rc.t);
      rc = hfc_raster_camera_scaled(&rc, S);
      HFC_ASSERT_OK(hfc_raster_draw(r, &rm, &rc, path));
      const int32_t *ids = hfc_raster_triangle_ids(r);
      hfc_image *mask = NULL;
      snprintf(path, sizeof path, "%s/gt/masks/cam%02d/%06d.png", s, k, f);
      HFC_ASSERT_OK(hfc_image_read(path, &mask));
      long inter = 0, uni = 0, fg = 0;
      for (int y = 0; y < c.height; y++)
        for (int x = 0; x < c.width; x++) {
          int cov = 0;
          for (int sy = 0; sy < S; sy++)
            for (int sx = 0; sx < S; sx++)
              cov += ids[(size_t)(S * y + sy) * S * c.width + S * x + sx] >= 0;
          int a = 2 * cov >= S * S, b = ((uint8_t *)hfc_image_row(mask, y))[x] >= 128;
          inter += a && b;
          uni += a || b;
          fg += b;
        }
      double iou = uni ? (double)inter / uni : 1.0;
      if (iou < worst) worst = iou;
      assert_true(fg > 500); /* the actor is in view */
      hfc_image_free(mask);
      hfc_raster_free(r);
    }
    hfc_mesh_free(mesh);
  }
  print_message("masks vs re-rendered meshes: worst IoU %.6f\n", worst);
  assert_true(worst > 0.999);
  hfc_colmap_model_free(m);
}

/* Linear (DLT) triangulation of each landmark over every camera that has it, against the GT 3D
 * landmarks of gt/params: within 1 mm. */
static void test_keypoint_triangulation(void **state) {
  (void)state;
  const char *s = studio();
  if (!s) skip();
  char path[4200];
  hfc_colmap_model *m = NULL;
  snprintf(path, sizeof path, "%s/calib", s);
  HFC_ASSERT_OK(hfc_colmap_read(path, &m));
  double worst = 0;
  int n_checked = 0;
  for (int f = 0; f < g_opts.n_frames; f++) {
    snprintf(path, sizeof path, "%s/gt/params/%06d.json", s, f);
    cJSON *j = read_json(path);
    cJSON *lm = cJSON_GetObjectItem(j, "landmarks_3d");
    int nl = cJSON_GetArraySize(lm) / 3;
    assert_int_equal(nl, 137);
    hfc_openpose_frame *kp[16] = {0};
    hfc_synth_camera cams[16];
    for (int k = 0; k < g_opts.n_cameras; k++) {
      snprintf(path, sizeof path, "%s/gt/keypoints/cam%02d/%06d_keypoints.json", s, k, f);
      HFC_ASSERT_OK(hfc_openpose_read(path, &kp[k]));
      assert_int_equal(kp[k]->n_people, 1);
      cam_of_model(m, find_image(m, k, f), &cams[k]);
    }
    for (int l = 0; l < nl; l++) {
      /* Normal equations of the DLT rows (u P3 - P1) X = 0, (v P3 - P2) X = 0 with X = (x, 1). */
      double A[9] = {0}, b[3] = {0};
      int n_views = 0;
      for (int k = 0; k < g_opts.n_cameras; k++) {
        const hfc_openpose_person *p = &kp[k]->people[0];
        const hfc_openpose_keypoint *q = l < 25 ? &p->pose[l]
                                         : l < 46 ? &p->hand_left[l - 25]
                                         : l < 67 ? &p->hand_right[l - 46]
                                                  : &p->face[l - 67];
        if (q->confidence <= 0) continue;
        n_views++;
        const hfc_synth_camera *c = &cams[k];
        double uv[2] = {q->x + 0.5, q->y + 0.5}; /* OpenPose -> COLMAP pixel convention */
        double P[12];
        for (int r = 0; r < 3; r++) {
          double Kr[3] = {r == 0 ? c->fx : 0, r == 1 ? c->fy : 0, 0};
          double off = r == 0 ? c->cx : (r == 1 ? c->cy : 1);
          for (int col = 0; col < 4; col++) {
            double rc = col < 3 ? c->R[3 * 0 + col] * Kr[0] + c->R[3 * 1 + col] * Kr[1] +
                                      c->R[3 * 2 + col] * off
                                : c->t[0] * Kr[0] + c->t[1] * Kr[1] + c->t[2] * off;
            P[4 * r + col] = rc;
          }
        }
        for (int e = 0; e < 2; e++) {
          double row[4];
          for (int col = 0; col < 4; col++) row[col] = uv[e] * P[8 + col] - P[4 * e + col];
          for (int i = 0; i < 3; i++) {
            for (int jj = 0; jj < 3; jj++) A[3 * i + jj] += row[i] * row[jj];
            b[i] -= row[i] * row[3];
          }
        }
      }
      if (n_views < 2) continue;
      /* Solve A X = b (3x3, Cramer). */
      double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
                   A[2] * (A[3] * A[7] - A[4] * A[6]);
      double X[3];
      for (int i = 0; i < 3; i++) {
        double M[9];
        memcpy(M, A, sizeof M);
        for (int r = 0; r < 3; r++) M[3 * r + i] = b[r];
        X[i] = (M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
                M[2] * (M[3] * M[7] - M[4] * M[6])) / det;
      }
      double err = 0;
      for (int i = 0; i < 3; i++) {
        double d = X[i] - cJSON_GetArrayItem(lm, 3 * l + i)->valuedouble;
        err += d * d;
      }
      err = sqrt(err);
      if (err > worst) worst = err;
      n_checked++;
    }
    for (int k = 0; k < g_opts.n_cameras; k++) hfc_openpose_frame_free(kp[k]);
    cJSON_Delete(j);
  }
  print_message("triangulated %d landmarks, worst error %.3g m\n", n_checked, worst);
  assert_true(n_checked >= 2 * 120);
  assert_true(worst < 1e-3);
  hfc_colmap_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_opts_check),
      cmocka_unit_test(test_camera_ring),
      cmocka_unit_test(test_charuco_texture),
      cmocka_unit_test(test_board_poses),
      cmocka_unit_test(test_masks_vs_meshes),
      cmocka_unit_test(test_keypoint_triangulation),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
