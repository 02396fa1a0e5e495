/* Unit tests of recon/hfc_template: the evaluation's surface distance (exact on concentric
 * spheres) and the cloud checks that run before any file is read. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "recon/hfc_template.h"

/* UV sphere of radius r: nu x nv grid with poles, outward winding. */
static hfc_mesh *uv_sphere(double r, int nu, int nv) {
  size_t n = (size_t)nu * (nv - 1) + 2, nt = (size_t)2 * nu * (nv - 1);
  hfc_mesh *m = NULL;
  assert_int_equal(hfc_mesh_create(n, nt, 3 * nt, 0, &m), 0);
  for (int j = 1; j < nv; j++)
    for (int i = 0; i < nu; i++) {
      double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      float *p = m->positions + 3 * ((j - 1) * nu + i);
      p[0] = (float)(r * sin(th) * cos(ph));
      p[1] = (float)(r * sin(th) * sin(ph));
      p[2] = (float)(r * cos(th));
    }
  uint32_t top = (uint32_t)(n - 2), bot = (uint32_t)(n - 1);
  m->positions[3 * top + 2] = (float)r;
  m->positions[3 * bot + 2] = (float)-r;
  size_t k = 0;
  uint32_t *F = m->face_vertices;
  for (int i = 0; i < nu; i++) {
    uint32_t a = (uint32_t)i, b = (uint32_t)((i + 1) % nu);
    F[k++] = top, F[k++] = a, F[k++] = b;
    uint32_t c = (uint32_t)((nv - 2) * nu + i), d = (uint32_t)((nv - 2) * nu + (i + 1) % nu);
    F[k++] = bot, F[k++] = d, F[k++] = c;
  }
  for (int j = 0; j < nv - 2; j++)
    for (int i = 0; i < nu; i++) {
      uint32_t a = (uint32_t)(j * nu + i), b = (uint32_t)(j * nu + (i + 1) % nu);
      uint32_t c = a + (uint32_t)nu, d = b + (uint32_t)nu;
      F[k++] = a, F[k++] = c, F[k++] = d;
      F[k++] = a, F[k++] = d, F[k++] = b;
    }
  for (size_t f = 0; f <= nt; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  return m;
}

static void test_surface_distance(void **state) {
  (void)state;
  /* Fine spheres (chord error ~ 1 - cos(pi / 200) ~ 1.2e-4 of r) 1 cm apart. */
  hfc_mesh *a = uv_sphere(1.0, 200, 100), *b = uv_sphere(1.01, 200, 100);
  hfc_surface_distance d, d2;
  HFC_ASSERT_OK(hfc_template_surface_distance(a, b, 5000, 3, NULL, NULL, 0, &d));
  HFC_ASSERT_NEAR(d.mean_ab, 0.01, 3e-4);
  HFC_ASSERT_NEAR(d.mean_ba, 0.01, 3e-4);
  HFC_ASSERT_NEAR(d.chamfer, 0.01, 3e-4);
  HFC_ASSERT_NEAR(d.max_ab, 0.01, 5e-4);
  HFC_ASSERT_NEAR(d.p95_ba, 0.01, 5e-4);
  assert_int_equal(d.n_ba, 5000);
  /* Identical meshes: 0 up to float rounding; deterministic for a seed. */
  HFC_ASSERT_OK(hfc_template_surface_distance(a, a, 2000, 3, NULL, NULL, 0, &d));
  HFC_ASSERT_NEAR(d.chamfer, 0, 1e-6);
  HFC_ASSERT_OK(hfc_template_surface_distance(a, b, 1000, 9, NULL, NULL, 0, &d));
  HFC_ASSERT_OK(hfc_template_surface_distance(a, b, 1000, 9, NULL, NULL, 0, &d2));
  assert_memory_equal(&d, &d2, sizeof d);
  /* A point far outside the other's grid still finds its nearest triangle. */
  hfc_mesh *far = uv_sphere(0.1, 16, 8);
  for (size_t i = 0; i < far->n_vertices; i++) far->positions[3 * i] += 5.0f;
  HFC_ASSERT_OK(hfc_template_surface_distance(far, a, 500, 1, NULL, NULL, 0, &d));
  HFC_ASSERT_NEAR(d.mean_ab, 4.0, 0.11);
  hfc_mesh_free(a);
  hfc_mesh_free(b);
  hfc_mesh_free(far);
}

static void test_cloud_checks(void **state) {
  (void)state;
  hfc_mesh *empty = NULL, *bare = NULL, *out = NULL;
  hfc_template_frame fr = {0, {1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
  HFC_ASSERT_OK(hfc_mesh_create(0, 0, 0, HFC_MESH_NORMALS, &empty));
  HFC_ASSERT_FAILS_WITH(hfc_template_build(NULL, "masks", &fr, 1, empty, "e.ply", NULL, &out, NULL),
                        "e.ply: empty point cloud");
  assert_null(out);
  HFC_ASSERT_OK(hfc_mesh_create(10, 0, 0, 0, &bare));
  HFC_ASSERT_FAILS_WITH(hfc_template_build(NULL, "masks", &fr, 1, bare, "b.ply", NULL, &out, NULL),
                        "b.ply: the cloud has no normals");
  assert_null(out);
  HFC_ASSERT_FAILS_WITH(hfc_template_build(NULL, "masks", &fr, 0, bare, "b.ply", NULL, &out, NULL),
                        "no frame");
  hfc_template_opts o = hfc_template_opts_default();
  assert_int_equal(o.target_vertices, 5000);
  o.target_vertices = 2;
  HFC_ASSERT_FAILS_WITH(hfc_template_build(NULL, "masks", &fr, 1, bare, "b.ply", &o, &out, NULL),
                        "below 4");
  hfc_mesh_free(empty);
  hfc_mesh_free(bare);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_surface_distance),
      cmocka_unit_test(test_cloud_checks),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
