/* recon/hfc_mvs: the point-to-triangle distance against dense sampling, the evaluation on an
 * analytic cloud, and both engines on a small synthetic studio (4 cameras, 192x192) against
 * its GT surface, with thread-count independence. The 8-camera 512x512 criterion figures are
 * checked by tests/cli/test_hfc_mvs_studio8.sh. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_threads.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_ply.h"
#include "io/hfc_studio.h"
#include "recon/hfc_mvs.h"
#include "synth/hfc_synth.h"
#include "hfc_test.h"

static void test_point_triangle(void **state) {
  (void)state;
  hfc_test_rng rng = {12345};
  for (int it = 0; it < 200; it++) {
    double a[3], b[3], c[3], p[3];
    for (int i = 0; i < 3; i++) {
      a[i] = hfc_test_rng_uniform(&rng) * 2 - 1;
      b[i] = hfc_test_rng_uniform(&rng) * 2 - 1;
      c[i] = hfc_test_rng_uniform(&rng) * 2 - 1;
      p[i] = hfc_test_rng_uniform(&rng) * 4 - 2;
    }
    double best = INFINITY;
    const int n = 300; /* barycentric lattice: the sampled minimum is within ~1/n of exact */
    for (int i = 0; i <= n; i++)
      for (int j = 0; i + j <= n; j++) {
        double u = (double)i / n, v = (double)j / n, w = 1 - u - v, d2 = 0;
        for (int k = 0; k < 3; k++) {
          double q = w * a[k] + u * b[k] + v * c[k] - p[k];
          d2 += q * q;
        }
        if (d2 < best) best = d2;
      }
    double d = hfc_mvs_point_triangle_distance(p, a, b, c);
    assert_true(d <= sqrt(best) + 1e-12);
    HFC_ASSERT_NEAR(d, sqrt(best), 2e-2);
  }
  /* inside the face: the plane distance; beyond a corner: the corner distance */
  double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0};
  double p1[3] = {0.2, 0.2, 0.5}, p2[3] = {-1, -1, 0};
  HFC_ASSERT_NEAR(hfc_mvs_point_triangle_distance(p1, a, b, c), 0.5, 1e-12);
  HFC_ASSERT_NEAR(hfc_mvs_point_triangle_distance(p2, a, b, c), sqrt(2.0), 1e-12);
}

/* A 1 m square of 2 triangles; the cloud: a 1 cm lattice on it lifted 2 mm, over its left
 * half. */
static void test_eval_plane(void **state) {
  (void)state;
  hfc_mesh *sq, *cloud, *gt;
  HFC_ASSERT_OK(hfc_mesh_create(4, 2, 6, 0, &sq));
  float P[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  memcpy(sq->positions, P, sizeof P);
  uint32_t F[6] = {0, 1, 2, 0, 2, 3};
  memcpy(sq->face_vertices, F, sizeof F);
  sq->face_offsets[1] = 3;
  sq->face_offsets[2] = 6;
  HFC_ASSERT_OK(hfc_mesh_create(51 * 101, 0, 0, 0, &cloud));
  HFC_ASSERT_OK(hfc_mesh_create(101 * 101, 0, 0, 0, &gt));
  size_t k = 0;
  for (int i = 0; i <= 50; i++)
    for (int j = 0; j <= 100; j++, k++) {
      cloud->positions[3 * k] = i * 0.01f;
      cloud->positions[3 * k + 1] = j * 0.01f;
      cloud->positions[3 * k + 2] = 0.002f;
    }
  k = 0;
  for (int i = 0; i <= 100; i++)
    for (int j = 0; j <= 100; j++, k++) {
      gt->positions[3 * k] = i * 0.01f + 0.0005f;
      gt->positions[3 * k + 1] = j * 0.01f;
      gt->positions[3 * k + 2] = 0;
    }
  hfc_mvs_eval_result r;
  HFC_ASSERT_OK(hfc_mvs_eval(cloud, sq, gt, 0.01, 0.1, &r));
  assert_int_equal(r.n_points, 51 * 101);
  HFC_ASSERT_NEAR(r.accuracy_median, 0.002, 1e-6);
  HFC_ASSERT_NEAR(r.accuracy_mean, 0.002, 1e-6);
  HFC_ASSERT_NEAR(r.accuracy_within, 1.0, 1e-12);
  /* x <= 0.5 + sqrt(0.01^2 - 0.002^2) = 0.5098 is covered: columns 0..50 of 101 */
  HFC_ASSERT_NEAR(r.completeness, 51.0 / 101.0, 1e-9);
  /* a far point is capped */
  cloud->positions[2] = 5.0f;
  HFC_ASSERT_OK(hfc_mvs_eval(cloud, sq, gt, 0.01, 0.1, &r));
  HFC_ASSERT_NEAR(r.accuracy_mean, 0.002 + (0.1 - 0.002) / (51 * 101), 1e-6);
  hfc_mesh_free(sq);
  hfc_mesh_free(cloud);
  hfc_mesh_free(gt);
}

static char g_studio[4096];
static int g_rendered;

static const char *studio(void) {
  if (g_rendered) return g_studio;
  hfc_synth_opts o;
  if (!hfc_test_synth_opts(HFC_SYNTH_PRESET_FULL, "mvs_studio", g_studio, sizeof g_studio, &o))
    return NULL;
  o.n_cameras = 6;
  o.width = o.height = 256;
  o.n_frames = 1;
  o.n_scan_frames = 0;
  o.n_board_frames = 0;
  o.seed = 5;
  HFC_ASSERT_OK(hfc_synth_run(&o));
  g_rendered = 1;
  return g_studio;
}

static void eval_frame(const char *dir, const hfc_mesh *cloud, hfc_mvs_eval_result *r) {
  char p1[4200], p2[4200];
  hfc_mesh *gt, *pts;
  snprintf(p1, sizeof p1, "%s/gt/meshes/000000.ply", dir);
  snprintf(p2, sizeof p2, "%s/gt/points/000000.ply", dir);
  HFC_ASSERT_OK(hfc_ply_read(p1, &gt));
  HFC_ASSERT_OK(hfc_ply_read(p2, &pts));
  HFC_ASSERT_OK(hfc_mvs_eval(cloud, gt, pts, 0.01, 0.1, r));
  hfc_mesh_free(gt);
  hfc_mesh_free(pts);
}

static void test_engines_small_studio(void **state) {
  (void)state;
  const char *dir = studio();
  if (!dir) skip();
  hfc_studio *s;
  HFC_ASSERT_OK(hfc_studio_open(dir, &s));
  hfc_mvs_opts o;
  hfc_mvs_opts_default(&o);
  hfc_mesh *hull, *c1, *c2;
  hfc_mvs_eval_result r;

  HFC_ASSERT_OK(hfc_mvs_run(s, "gt/masks", 0, HFC_MVS_HULL, &o, &hull));
  eval_frame(dir, hull, &r);
  printf("hull: %zu points, median %.2f mm, completeness %.3f\n", r.n_points,
         1000 * r.accuracy_median, r.completeness);
  assert_true(r.n_points > 1000);
  assert_true(r.accuracy_median < 0.015); /* measured 8.5 mm: 7 mm pixels, 6 views */
  assert_true(r.completeness > 0.4); /* measured 0.52 */
  for (size_t i = 0; i < hull->n_vertices; i++) {
    const float *n = hull->normals + 3 * i;
    HFC_ASSERT_NEAR(sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5);
  }

  hfc_threads_set(1);
  HFC_ASSERT_OK(hfc_mvs_run(s, "gt/masks", 0, HFC_MVS_CPU, &o, &c1));
  hfc_threads_set(2);
  HFC_ASSERT_OK(hfc_mvs_run(s, "gt/masks", 0, HFC_MVS_CPU, &o, &c2));
  assert_int_equal(c1->n_vertices, c2->n_vertices);
  assert_memory_equal(c1->positions, c2->positions, 3 * sizeof(float) * c1->n_vertices);
  assert_memory_equal(c1->normals, c2->normals, 3 * sizeof(float) * c1->n_vertices);
  eval_frame(dir, c1, &r);
  printf("cpu: %zu points, median %.2f mm, completeness %.3f\n", r.n_points,
         1000 * r.accuracy_median, r.completeness);
  assert_true(r.n_points > 1000);
  assert_true(r.accuracy_median < 0.006); /* 256 px: pixels twice the size of the criterion's */
  assert_true(r.completeness > 0.5);
  hfc_mesh_free(hull);
  hfc_mesh_free(c1);
  hfc_mesh_free(c2);
  hfc_studio_free(s);
}

static void test_opts_check(void **state) {
  (void)state;
  hfc_mvs_opts o;
  hfc_mvs_opts_default(&o);
  HFC_ASSERT_OK(hfc_mvs_opts_check(&o));
  o.voxel = 0;
  HFC_ASSERT_FAILS_WITH(hfc_mvs_opts_check(&o), "--voxel");
  hfc_mvs_opts_default(&o);
  o.fine_step = 2 * o.depth_step;
  HFC_ASSERT_FAILS_WITH(hfc_mvs_opts_check(&o), "--fine-step");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_point_triangle),
      cmocka_unit_test(test_eval_plane),
      cmocka_unit_test(test_opts_check),
      cmocka_unit_test(test_engines_small_studio),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
