/* rig/hfc_triangulate: exact and outlier-ridden synthetic views, and issue 6 criterion 2 on the
 * synthetic studio's scan frames (noisy keypoints, GT landmarks_3d). */
#include "hfc_test.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_studio.h"
#include "rig/hfc_rig_landmarks.h"
#include "rig/hfc_triangulate.h"
#include "synth/hfc_synth.h"

/* A ring of n pinhole cameras 3 m from the origin, 1 m up, looking at (0, 1, 0). */
static hfc_studio *ring_studio(size_t n, int distort) {
  hfc_studio *s = calloc(1, sizeof *s);
  s->n_cameras = n;
  s->cameras = calloc(n, sizeof *s->cameras);
  for (size_t k = 0; k < n; k++) {
    hfc_studio_camera *c = &s->cameras[k];
    snprintf(c->name, sizeof c->name, "cam%02zu", k);
    c->width = c->height = 512;
    c->K.fx = c->K.fy = 600;
    c->K.cx = c->K.cy = 256;
    if (distort) c->K.dist[0] = -0.05;
    double a = 2 * M_PI * (double)k / (double)n, C[3] = {3 * sin(a), 1.2, 3 * cos(a)};
    double z[3] = {-C[0], 1.0 - C[1], -C[2]}, zn = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    for (int r = 0; r < 3; r++) z[r] /= zn;
    double up[3] = {0, -1, 0}, x[3] = {up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2],
                                       up[0] * z[1] - up[1] * z[0]};
    double xn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int r = 0; r < 3; r++) x[r] /= xn;
    double y[3] = {z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
    for (int r = 0; r < 3; r++) {
      c->R[r] = x[r];
      c->R[3 + r] = y[r];
      c->R[6 + r] = z[r];
    }
    for (int r = 0; r < 3; r++)
      c->t[r] = -(c->R[3 * r] * C[0] + c->R[3 * r + 1] * C[1] + c->R[3 * r + 2] * C[2]);
    memcpy(c->center, C, sizeof C);
  }
  return s;
}

static void free_ring(hfc_studio *s) {
  free(s->cameras);
  free(s);
}

static void test_point_synthetic(void **state) {
  (void)state;
  hfc_studio *s = ring_studio(8, 1);
  const double X[3] = {0.12, 1.31, -0.07};
  hfc_tri_obs obs[8];
  for (size_t k = 0; k < 8; k++) {
    obs[k].cam = k;
    assert_int_equal(hfc_studio_project(s, k, X, obs[k].uv), 0);
    obs[k].confidence = 0.9;
  }
  hfc_tri_point p;
  HFC_ASSERT_OK(hfc_tri_point_solve(s, obs, 8, NULL, &p));
  for (int r = 0; r < 3; r++) HFC_ASSERT_NEAR(p.X[r], X[r], 1e-9);
  assert_int_equal(p.n_inliers, 8);
  HFC_ASSERT_NEAR(p.confidence, 0.9, 1e-12);
  HFC_ASSERT_NEAR(p.rms_px, 0, 1e-6);
  /* two gross outliers (40 px) with high confidence, the rest with 0.5 px noise */
  hfc_test_rng rng = {99};
  for (size_t k = 0; k < 8; k++)
    for (int r = 0; r < 2; r++) obs[k].uv[r] += hfc_test_rng_uniform(&rng) - 0.5;
  obs[2].uv[0] += 40;
  obs[2].confidence = 1.0;
  obs[5].uv[1] -= 40;
  obs[5].confidence = 1.0;
  HFC_ASSERT_OK(hfc_tri_point_solve(s, obs, 8, NULL, &p));
  assert_int_equal(p.n_inliers, 6);
  double err = sqrt((p.X[0] - X[0]) * (p.X[0] - X[0]) + (p.X[1] - X[1]) * (p.X[1] - X[1]) +
                    (p.X[2] - X[2]) * (p.X[2] - X[2]));
  printf("2 outliers of 8 views, 0.5 px noise: error %.2f mm, %d inliers, rms %.2f px\n", 1e3 * err,
         p.n_inliers, p.rms_px);
  assert_true(err < 3e-3);
  /* low confidences are ignored; one view is not enough */
  for (size_t k = 1; k < 8; k++) obs[k].confidence = 0.1;
  HFC_ASSERT_OK(hfc_tri_point_solve(s, obs, 8, NULL, &p));
  assert_int_equal(p.n_inliers, 0);
  assert_true(isnan(p.X[0]));
  obs[3].cam = 8;
  HFC_ASSERT_FAILS_WITH(hfc_tri_point_solve(s, obs, 8, NULL, &p), "camera index 8");
  hfc_tri_opts o;
  hfc_tri_opts_default(&o);
  o.min_views = 1;
  HFC_ASSERT_FAILS_WITH(hfc_tri_opts_check(&o), "min_views 1");
  free_ring(s);
}

static double *read_landmarks(const char *path, size_t *n) {
  size_t len = 0;
  uint8_t *buf = hfc_test_read_file(path, &len);
  assert_non_null(buf);
  cJSON *root = cJSON_ParseWithLength((const char *)buf, len);
  free(buf);
  assert_non_null(root);
  cJSON *lm = cJSON_GetObjectItemCaseSensitive(root, "landmarks_3d");
  assert_true(cJSON_IsArray(lm));
  *n = (size_t)cJSON_GetArraySize(lm);
  double *out = calloc(*n, sizeof *out);
  size_t i = 0;
  cJSON *it;
  cJSON_ArrayForEach(it, lm) out[i++] = it->valuedouble;
  cJSON_Delete(root);
  return out;
}

/* Rigid map of frame f's GT landmarks onto frame 0's: a rotation about +Y (the turntable) and a
 * translation, by 2-D Procrustes in x-z. Test-only: the tool has no GT. */
static void turntable_fit(const double *lf, const double *l0, size_t n, double T[12]) {
  double cf[3] = {0}, c0[3] = {0};
  for (size_t i = 0; i < n; i++)
    for (int r = 0; r < 3; r++) {
      cf[r] += lf[3 * i + r] / (double)n;
      c0[r] += l0[3 * i + r] / (double)n;
    }
  double sxx = 0, sxz = 0;
  for (size_t i = 0; i < n; i++) {
    double ax = lf[3 * i] - cf[0], az = lf[3 * i + 2] - cf[2];
    double bx = l0[3 * i] - c0[0], bz = l0[3 * i + 2] - c0[2];
    sxx += ax * bx + az * bz;
    sxz += ax * bz - az * bx;
  }
  /* rotation about Y by phi maps (x, z) to (x cos + z sin, -x sin + z cos) */
  double phi = atan2(-sxz, sxx), cs = cos(phi), sn = sin(phi);
  double R[9] = {cs, 0, sn, 0, 1, 0, -sn, 0, cs};
  memset(T, 0, 12 * sizeof *T);
  for (int r = 0; r < 3; r++) {
    for (int k = 0; k < 3; k++) T[4 * r + k] = R[3 * r + k];
    T[4 * r + 3] = c0[r] - (R[3 * r] * cf[0] + R[3 * r + 1] * cf[1] + R[3 * r + 2] * cf[2]);
  }
}

static double joint_rms(const hfc_tri_point *p, const double *gt, int *n_used, double *mx) {
  /* BODY_25 points that are skeleton joints: neck, shoulders, elbows, wrists, midhip, hips,
   * knees, ankles (1..14) */
  double s = 0;
  *n_used = 0;
  *mx = 0;
  for (int j = 1; j <= 14; j++) {
    if (p[j].n_inliers == 0) continue;
    double d = 0;
    for (int r = 0; r < 3; r++) d += (p[j].X[r] - gt[3 * j + r]) * (p[j].X[r] - gt[3 * j + r]);
    s += d;
    if (sqrt(d) > *mx) *mx = sqrt(d);
    (*n_used)++;
  }
  return *n_used ? sqrt(s / *n_used) : INFINITY;
}

static void test_scan_frames(void **state) {
  (void)state;
  char dir[4096], scan[4200], path[4400];
  hfc_synth_opts o;
  if (!hfc_test_synth_opts(HFC_SYNTH_PRESET_TINY, "studio", dir, sizeof dir, &o)) skip();
  o.n_cameras = 8;
  o.width = o.height = 256;
  o.n_frames = 1;
  o.n_scan_frames = 3;
  o.n_board_frames = 0;
  o.ssaa = 1;
  o.seed = 7;
  printf("synth: %d cameras %dx%d, keypoint noise %.2f px, %d scan frames\n", o.n_cameras, o.width,
         o.height, o.keypoint_noise, o.n_scan_frames);
  assert_true(o.keypoint_noise >= 1.0); /* the noisy keypoints of the criterion */
  HFC_ASSERT_OK(hfc_synth_run(&o));
  snprintf(scan, sizeof scan, "%s/scan", dir);
  hfc_studio *s = NULL;
  HFC_ASSERT_OK(hfc_studio_open(scan, &s));
  assert_int_equal(s->n_cameras, 8);

  double *gt[3];
  size_t n = 0;
  for (int f = 0; f < 3; f++) {
    snprintf(path, sizeof path, "%s/gt/params/%06d.json", scan, f);
    gt[f] = read_landmarks(path, &n);
    assert_int_equal(n, 3 * HFC_TRI_N_POINTS);
  }
  hfc_tri_point p[HFC_TRI_N_POINTS];
  int used;
  double mx;
  HFC_ASSERT_OK(hfc_tri_frame(s, "gt/keypoints", 0, NULL, p));
  double rms0 = joint_rms(p, gt[0], &used, &mx);
  printf("scan frame 0: joint RMS %.2f cm (max %.2f cm) over %d joints\n", 100 * rms0, 100 * mx,
         used);
  assert_int_equal(used, 14);
  assert_true(rms0 < 0.02);
  /* all 137 points: report */
  double s2 = 0;
  int nall = 0;
  for (int i = 0; i < HFC_TRI_N_POINTS; i++) {
    if (p[i].n_inliers == 0) continue;
    for (int r = 0; r < 3; r++)
      s2 += (p[i].X[r] - gt[0][3 * i + r]) * (p[i].X[r] - gt[0][3 * i + r]);
    nall++;
  }
  printf("scan frame 0: all points RMS %.2f cm over %d of %d points\n", 100 * sqrt(s2 / nall), nall,
         HFC_TRI_N_POINTS);
  assert_true(nall >= 120);
  /* three frames, the turntable undone with a GT fit (test only) */
  double T[36];
  for (int f = 0; f < 3; f++) turntable_fit(gt[f], gt[0], HFC_TRI_N_POINTS, &T[12 * f]);
  HFC_ASSERT_NEAR(T[0], 1, 1e-9);
  const int64_t frames[3] = {0, 1, 2};
  HFC_ASSERT_OK(hfc_tri_frames(s, "gt/keypoints", frames, 3, T, NULL, p));
  double rms3 = joint_rms(p, gt[0], &used, &mx);
  printf("scan frames 0-2 averaged: joint RMS %.2f cm (max %.2f cm) over %d joints\n", 100 * rms3,
         100 * mx, used);
  assert_int_equal(used, 14);
  assert_true(rms3 < 0.02);
  /* the 27 tracking landmarks' points are all there */
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++)
    assert_true(p[hfc_rig_landmark_info_get(l)->kp137].n_inliers >= 2);
  /* an unreadable keypoint file is an error naming it */
  snprintf(path, sizeof path, "%s/gt/keypoints/cam03/000001_keypoints.json", scan);
  hfc_test_write_file(path, "{\"people\":[", 11);
  HFC_ASSERT_FAILS_WITH(hfc_tri_frame(s, "gt/keypoints", 1, NULL, p), "000001_keypoints.json");
  /* a missing frame: nothing triangulated, not an error */
  HFC_ASSERT_OK(hfc_tri_frame(s, "gt/keypoints", 9, NULL, p));
  for (int i = 0; i < HFC_TRI_N_POINTS; i++) assert_int_equal(p[i].n_inliers, 0);
  for (int f = 0; f < 3; f++) free(gt[f]);
  hfc_studio_free(s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_point_synthetic),
      cmocka_unit_test(test_scan_frames),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
