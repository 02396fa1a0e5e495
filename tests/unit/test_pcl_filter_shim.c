/* shim/hfc_pcl_filter_shim (PCL filters through plain arrays) and the normal orientation of
 * recon/hfc_supervision, on small clouds with known answers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hfc_test.h"
/* after cmocka */
#include "core/hfc_error.h"
#include "io/hfc_studio.h"
#include "recon/hfc_supervision.h"
#include "shim/hfc_pcl_filter_shim.h"

/* A G x G grid of spacing h on the plane z = 0, then extra points. Caller frees. */
static float *plane(int G, double h, size_t extra, size_t *n) {
  *n = (size_t)(G * G) + extra;
  float *p = calloc(3 * *n, sizeof *p);
  assert_non_null(p);
  for (int j = 0; j < G; j++)
    for (int i = 0; i < G; i++) {
      size_t k = (size_t)(j * G + i);
      p[3 * k] = (float)(i * h), p[3 * k + 1] = (float)(j * h), p[3 * k + 2] = 0;
    }
  return p;
}

static void test_statistical_and_radius(void **state) {
  (void)state;
  size_t n;
  float *p = plane(20, 0.01, 3, &n);
  size_t a = n - 3;
  /* a spike 3 cm above the middle, a far point, one 1 mm above the plane (an inlier) */
  float extra[9] = {0.095f, 0.095f, 0.03f, 1.0f, 1.0f, 1.0f, 0.105f, 0.105f, 0.001f};
  memcpy(p + 3 * a, extra, sizeof extra);
  uint8_t *keep = malloc(n);
  HFC_ASSERT_OK(hfc_pcl_statistical_outliers(p, n, 8, 2.0, keep));
  assert_int_equal(keep[a + 1], 0);
  assert_int_equal(keep[a + 2], 1);
  size_t kept = 0;
  for (size_t i = 0; i < a; i++) kept += keep[i];
  HFC_ASSERT_NEAR((double)kept, (double)a, 0.02 * a); /* a few grid corners may go */
  HFC_ASSERT_OK(hfc_pcl_radius_outliers(p, n, 0.015, 3, keep));
  assert_int_equal(keep[a], 0);     /* the spike: nothing within 1.5 cm */
  assert_int_equal(keep[a + 1], 0); /* the far point */
  assert_int_equal(keep[a + 2], 1);
  assert_int_equal(keep[0], 1); /* a corner has exactly 3 others within 1.5 cm */
  for (size_t i = 0; i < a; i++) assert_int_equal(keep[i], 1);
  HFC_ASSERT_FAILS_WITH(hfc_pcl_radius_outliers(p, n, 0, 3, keep), "radius");
  HFC_ASSERT_FAILS_WITH(hfc_pcl_statistical_outliers(p, n, 0, 2.0, keep), "k 0");
  free(keep);
  free(p);
}

static void test_voxel_grid(void **state) {
  (void)state;
  /* a 4 x 4 x 4 cube of unit spacing; leaf 2 (grid from the minimum corner): 8 voxels of 8
   * points each, centroids at 0.5 and 2.5 per axis */
  float p[3 * 64];
  for (int k = 0; k < 64; k++)
    p[3 * k] = (float)(k % 4), p[3 * k + 1] = (float)(k / 4 % 4), p[3 * k + 2] = (float)(k / 16);
  float *v = NULL;
  size_t m = 0;
  HFC_ASSERT_OK(hfc_pcl_voxel_grid(p, 64, 2.0, &v, &m));
  assert_int_equal(m, 8);
  for (size_t i = 0; i < m; i++)
    for (int c = 0; c < 3; c++) {
      double x = v[3 * i + c];
      HFC_ASSERT_NEAR(fmin(fabs(x - 0.5), fabs(x - 2.5)), 0.0, 1e-6);
    }
  free(v);
  HFC_ASSERT_OK(hfc_pcl_voxel_grid(p, 64, 10.0, &v, &m));
  assert_int_equal(m, 1);
  HFC_ASSERT_NEAR(v[0], 1.5, 1e-6);
  free(v);
  /* too small a leaf for the extent: an error, not PCL's silent copy */
  HFC_ASSERT_FAILS_WITH(hfc_pcl_voxel_grid(p, 64, 1e-6, &v, &m), "too small");
  assert_null(v);
}

static void test_normals(void **state) {
  (void)state;
  size_t n;
  float *p = plane(12, 0.01, 0, &n);
  float *nr = malloc(3 * n * sizeof *nr);
  HFC_ASSERT_OK(hfc_pcl_normals(p, n, 8, 2, nr));
  for (size_t i = 0; i < n; i++) {
    HFC_ASSERT_NEAR(fabs(nr[3 * i + 2]), 1.0, 1e-5);
    HFC_ASSERT_NEAR(fabs(nr[3 * i]) + fabs(nr[3 * i + 1]), 0.0, 1e-3);
  }
  HFC_ASSERT_FAILS_WITH(hfc_pcl_normals(p, n, 2, 1, nr), "k 2");
  free(nr);
  free(p);
}

/* Two cameras on the +z side of a unit sphere's points; points on the front face get normals
 * pointing to +z whatever sign they came with; the back half (hidden by the front) is oriented
 * away from the centroid. */
static void test_orient_normals(void **state) {
  (void)state;
  hfc_studio_camera cams[2];
  memset(cams, 0, sizeof cams);
  for (int c = 0; c < 2; c++) {
    hfc_studio_camera *k = &cams[c];
    snprintf(k->name, sizeof k->name, "cam%02d", c);
    k->width = k->height = 600;
    k->K.fx = k->K.fy = 2000, k->K.cx = k->K.cy = 300;
    /* looking along -z from (x0, 0, 5): x_cam = R (X - C), R = diag(1, -1, -1) */
    double x0 = c == 0 ? -0.3 : 0.3;
    double R[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
    memcpy(k->R, R, sizeof R);
    k->center[0] = x0, k->center[1] = 0, k->center[2] = 5;
    for (int r = 0; r < 3; r++)
      k->t[r] =
          -(R[3 * r] * k->center[0] + R[3 * r + 1] * k->center[1] + R[3 * r + 2] * k->center[2]);
  }
  hfc_studio s = {"mem", 2, cams};
  const int NS = 2000;
  float *p = malloc(3 * NS * sizeof *p), *nr = malloc(3 * NS * sizeof *nr);
  hfc_test_rng rng = {7};
  for (int i = 0; i < NS; i++) {
    /* Fibonacci sphere, radius 0.3 */
    double zz = 1 - 2 * (i + 0.5) / NS, r = sqrt(1 - zz * zz), ph = i * 2.399963229728653;
    double u[3] = {r * cos(ph), r * sin(ph), zz};
    double sgn = hfc_test_rng_uniform(&rng) < 0.5 ? -1 : 1;
    for (int c = 0; c < 3; c++)
      p[3 * i + c] = (float)(0.3 * u[c]), nr[3 * i + c] = (float)(sgn * u[c]);
  }
  size_t unseen = 0;
  HFC_ASSERT_OK(hfc_supervision_orient_normals(&s, p, NS, 0.012, nr, &unseen));
  int wrong = 0;
  for (int i = 0; i < NS; i++) {
    double dot = 0;
    for (int c = 0; c < 3; c++) dot += nr[3 * i + c] * p[3 * i + c] / 0.3;
    wrong += dot < 0.99;
  }
  assert_int_equal(wrong, 0); /* outward everywhere: by the cameras in front, the centroid behind */
  /* the hidden half, and the rim that both cameras see at grazing angles */
  printf("  orientation: %zu of %d points decided by their neighbours\n", unseen, NS);
  HFC_ASSERT_NEAR((double)unseen, NS * 0.6, NS * 0.15);
  free(p);
  free(nr);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_statistical_and_radius),
      cmocka_unit_test(test_voxel_grid),
      cmocka_unit_test(test_normals),
      cmocka_unit_test(test_orient_normals),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
