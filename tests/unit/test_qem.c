/* Unit tests of recon/hfc_qem (QEM decimation) and recon/hfc_meshclean (components, trimming,
 * hole filling, the watertightness check) on icospheres and tori. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "geom/hfc_tri.h"
#include "recon/hfc_meshclean.h"
#include "recon/hfc_qem.h"

/* Unit icosphere subdivided `levels` times (10 4^l + 2 vertices), outward winding. */
static hfc_mesh *icosphere(int levels, double cx) {
  const double t = (1 + sqrt(5.0)) / 2;
  double V0[12][3] = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                      {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  uint32_t F0[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                        {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                        {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                        {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  size_t nv = 12, nt = 20, cap_v = 10 * ((size_t)1 << (2 * levels)) + 2;
  double *V = malloc(3 * cap_v * sizeof *V);
  uint32_t *F = malloc(3 * 20 * ((size_t)1 << (2 * levels)) * sizeof *F);
  memcpy(V, V0, sizeof V0);
  memcpy(F, F0, sizeof F0);
  for (int l = 0; l < levels; l++) {
    /* Midpoints by a per-edge table keyed on the smaller vertex (linear search is fine for
     * the sizes used here). */
    size_t ne = 0;
    uint32_t(*edges)[3] = malloc(3 * nt * sizeof *edges);
    uint32_t *G = malloc(12 * nt * sizeof *G);
    for (size_t f = 0; f < nt; f++) {
      uint32_t mid[3];
      for (int c = 0; c < 3; c++) {
        uint32_t a = F[3 * f + c], b = F[3 * f + (c + 1) % 3];
        uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
        size_t k = 0;
        for (; k < ne; k++)
          if (edges[k][0] == lo && edges[k][1] == hi) break;
        if (k == ne) {
          edges[ne][0] = lo;
          edges[ne][1] = hi;
          edges[ne][2] = (uint32_t)nv;
          for (int q = 0; q < 3; q++) V[3 * nv + q] = 0.5 * (V[3 * lo + q] + V[3 * hi + q]);
          nv++;
          ne++;
        }
        mid[c] = edges[k][2];
      }
      uint32_t a = F[3 * f], b = F[3 * f + 1], c = F[3 * f + 2];
      uint32_t T[12] = {a, mid[0], mid[2], b,      mid[1], mid[0],
                        c, mid[2], mid[1], mid[0], mid[1], mid[2]};
      memcpy(G + 12 * f, T, sizeof T);
    }
    memcpy(F, G, 12 * nt * sizeof *F);
    nt *= 4;
    free(edges);
    free(G);
  }
  hfc_mesh *m = NULL;
  assert_int_equal(hfc_mesh_create(nv, nt, 3 * nt, 0, &m), 0);
  for (size_t v = 0; v < nv; v++) {
    double r =
        sqrt(V[3 * v] * V[3 * v] + V[3 * v + 1] * V[3 * v + 1] + V[3 * v + 2] * V[3 * v + 2]);
    for (int q = 0; q < 3; q++)
      m->positions[3 * v + q] = (float)(V[3 * v + q] / r + (q == 0 ? cx : 0));
  }
  memcpy(m->face_vertices, F, 3 * nt * sizeof *F);
  for (size_t f = 0; f <= nt; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  free(V);
  free(F);
  return m;
}

/* Torus R = 1, r = 0.35 with nu x nv quads split in two. */
static hfc_mesh *torus(int nu, int nv) {
  hfc_mesh *m = NULL;
  size_t n = (size_t)nu * nv, nt = 2 * n;
  assert_int_equal(hfc_mesh_create(n, nt, 3 * nt, 0, &m), 0);
  for (int i = 0; i < nu; i++)
    for (int j = 0; j < nv; j++) {
      double a = 2 * M_PI * i / nu, b = 2 * M_PI * j / nv;
      float *p = m->positions + 3 * (i * nv + j);
      p[0] = (float)((1 + 0.35 * cos(b)) * cos(a));
      p[1] = (float)((1 + 0.35 * cos(b)) * sin(a));
      p[2] = (float)(0.35 * sin(b));
    }
  size_t k = 0;
  for (int i = 0; i < nu; i++)
    for (int j = 0; j < nv; j++) {
      uint32_t a = (uint32_t)(i * nv + j), b = (uint32_t)(((i + 1) % nu) * nv + j);
      uint32_t c = (uint32_t)(((i + 1) % nu) * nv + (j + 1) % nv),
               d = (uint32_t)(i * nv + (j + 1) % nv);
      uint32_t T[6] = {a, b, c, a, c, d};
      memcpy(m->face_vertices + 6 * k, T, sizeof T);
      k++;
    }
  for (size_t f = 0; f <= nt; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  return m;
}

/* Largest distance from a vertex of a to the surface of b (brute force). */
static double one_sided_hausdorff(const hfc_mesh *a, const hfc_mesh *b) {
  double worst = 0;
  for (size_t i = 0; i < a->n_vertices; i++) {
    double p[3] = {a->positions[3 * i], a->positions[3 * i + 1], a->positions[3 * i + 2]},
           best = INFINITY;
    for (size_t f = 0; f < b->n_faces; f++) {
      double T[3][3];
      for (int c = 0; c < 3; c++)
        for (int k = 0; k < 3; k++) T[c][k] = b->positions[3 * b->face_vertices[3 * f + c] + k];
      double d2 = hfc_tri_dist2(p, T[0], T[1], T[2]);
      if (d2 < best) best = d2;
    }
    if (best > worst) worst = best;
  }
  return sqrt(worst);
}

static void test_check_sphere_and_holes(void **state) {
  (void)state;
  hfc_mesh *m = icosphere(2, 0), *cut = NULL, *filled = NULL;
  hfc_meshclean_report r;
  char buf[256];
  HFC_ASSERT_OK(hfc_meshclean_check(m, "sphere", &r));
  assert_true(r.watertight);
  assert_int_equal(r.genus, 0);
  assert_int_equal(r.n_components, 1);
  HFC_ASSERT_NEAR(r.signed_volume, 4.0 / 3.0 * M_PI, 0.2); /* level 2: 162 vertices */
  hfc_meshclean_report_str(&r, buf, sizeof buf);
  assert_string_equal(buf, "watertight, 1 component, genus 0");
  /* Drop two adjacent faces' worth: remove faces 0 and 1 -> one hole of 4 edges. */
  uint8_t *keep = malloc(m->n_faces);
  memset(keep, 1, m->n_faces);
  keep[0] = keep[5] = 0;
  HFC_ASSERT_OK(hfc_mesh_extract_faces(m, keep, &cut, NULL));
  HFC_ASSERT_OK(hfc_meshclean_check(cut, "cut", &r));
  assert_false(r.watertight);
  assert_true(r.n_boundary_edges == 6 || r.n_boundary_edges == 4);
  assert_int_equal(r.n_nonmanifold_vertices, 0);
  hfc_meshclean_report_str(&r, buf, sizeof buf);
  assert_non_null(strstr(buf, "boundary edges"));
  HFC_ASSERT_OK(hfc_meshclean_fill_holes(cut, &filled));
  HFC_ASSERT_OK(hfc_meshclean_check(filled, "filled", &r));
  assert_true(r.watertight);
  assert_int_equal(r.genus, 0);
  /* A flipped face is reported as inconsistent orientation. */
  uint32_t s = m->face_vertices[1];
  m->face_vertices[1] = m->face_vertices[2];
  m->face_vertices[2] = s;
  HFC_ASSERT_OK(hfc_meshclean_check(m, "flip", &r));
  assert_false(r.watertight);
  assert_int_equal(r.n_misoriented_edges, 3);
  free(keep);
  hfc_mesh_free(m);
  hfc_mesh_free(cut);
  hfc_mesh_free(filled);
}

static int inside_halfspace(void *ctx, const double X[3]) { return X[2] < *(const double *)ctx; }

static void test_trim_components_weld(void **state) {
  (void)state;
  /* Two spheres (162 and 642 vertices) far apart, the small one first. */
  hfc_mesh *a = icosphere(2, 0), *b = icosphere(3, 5), *both = NULL, *big = NULL, *trim = NULL,
           *welded = NULL;
  size_t nt = a->n_faces + b->n_faces;
  HFC_ASSERT_OK(hfc_mesh_create(a->n_vertices + b->n_vertices, nt, 3 * nt, 0, &both));
  memcpy(both->positions, a->positions, 3 * a->n_vertices * sizeof(float));
  memcpy(both->positions + 3 * a->n_vertices, b->positions, 3 * b->n_vertices * sizeof(float));
  memcpy(both->face_vertices, a->face_vertices, 3 * a->n_faces * sizeof(uint32_t));
  for (size_t i = 0; i < 3 * b->n_faces; i++)
    both->face_vertices[3 * a->n_faces + i] = b->face_vertices[i] + (uint32_t)a->n_vertices;
  for (size_t f = 0; f <= nt; f++) both->face_offsets[f] = (uint32_t)(3 * f);
  hfc_meshclean_report r;
  HFC_ASSERT_OK(hfc_meshclean_check(both, "both", &r));
  assert_int_equal(r.n_components, 2);
  assert_int_equal(r.genus, 0); /* (2 * 2 - 4) / 2 */
  size_t nc = 0;
  HFC_ASSERT_OK(hfc_meshclean_largest_component(both, &big, &nc));
  assert_int_equal(nc, 2);
  assert_int_equal(big->n_vertices, b->n_vertices);
  HFC_ASSERT_NEAR(big->positions[0], b->positions[0], 0);
  /* Trim the big sphere at z < 0.3: the cap goes, the cut is closed, one component. */
  double zcut = 0.3;
  size_t removed = 0;
  HFC_ASSERT_OK(hfc_meshclean_trim(big, inside_halfspace, &zcut, "big", &trim, &removed));
  assert_true(removed > 100);
  HFC_ASSERT_OK(hfc_meshclean_check(trim, "trim", &r));
  assert_true(r.watertight);
  assert_int_equal(r.n_components, 1);
  assert_int_equal(r.genus, 0);
  assert_true(r.signed_volume > 0);
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(trim, lo, hi));
  HFC_ASSERT_NEAR(hi[2], 0.3, 0.1); /* centroid test: faces straddling the plane stay */
  /* Everything outside: an error naming the label. */
  double zneg = -5;
  hfc_mesh *none = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_meshclean_trim(big, inside_halfspace, &zneg, "big.ply", &none, NULL),
                        "big.ply");
  assert_null(none);
  /* Weld: split every face into its own vertices, then weld back. */
  hfc_mesh *soup = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(3 * a->n_faces, a->n_faces, 3 * a->n_faces, 0, &soup));
  for (size_t c = 0; c < 3 * a->n_faces; c++) {
    memcpy(soup->positions + 3 * c, a->positions + 3 * a->face_vertices[c], 3 * sizeof(float));
    soup->face_vertices[c] = (uint32_t)c;
  }
  for (size_t f = 0; f <= a->n_faces; f++) soup->face_offsets[f] = (uint32_t)(3 * f);
  HFC_ASSERT_OK(hfc_meshclean_check(soup, "soup", &r));
  assert_int_equal(r.n_components, a->n_faces);
  HFC_ASSERT_OK(hfc_meshclean_weld(soup, &welded));
  assert_int_equal(welded->n_vertices, a->n_vertices);
  HFC_ASSERT_OK(hfc_meshclean_check(welded, "welded", &r));
  assert_true(r.watertight);
  hfc_mesh_free(soup);
  hfc_mesh_free(a);
  hfc_mesh_free(b);
  hfc_mesh_free(both);
  hfc_mesh_free(big);
  hfc_mesh_free(trim);
  hfc_mesh_free(welded);
}

static void test_nonmanifold_vertex(void **state) {
  (void)state;
  /* Two tetrahedra sharing vertex 0. */
  float P[7][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  uint32_t T[8][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3},
                      {0, 4, 5}, {0, 6, 4}, {0, 5, 6}, {4, 6, 5}};
  hfc_mesh *m = NULL, *fixed = NULL;
  HFC_ASSERT_OK(hfc_meshclean_from_arrays(&P[0][0], 7, &T[0][0], 8, &m));
  hfc_meshclean_report r;
  HFC_ASSERT_OK(hfc_meshclean_check(m, "bowtie", &r));
  assert_false(r.watertight);
  assert_int_equal(r.n_nonmanifold_vertices, 1);
  assert_int_equal(r.n_boundary_edges, 0);
  /* fill_holes removes the faces at the pinch and closes what is left. */
  HFC_ASSERT_OK(hfc_meshclean_fill_holes(m, &fixed));
  HFC_ASSERT_OK(hfc_meshclean_check(fixed, "fixed", &r));
  assert_true(r.watertight);
  hfc_mesh_free(m);
  hfc_mesh_free(fixed);
}

static void test_qem_sphere(void **state) {
  (void)state;
  hfc_mesh *m = icosphere(5, 0), *d = NULL, *d2 = NULL;
  assert_int_equal(m->n_vertices, 10242);
  hfc_qem_opts o = hfc_qem_opts_default();
  o.target_vertices = 2000;
  HFC_ASSERT_OK(hfc_qem_decimate(m, &o, "sphere", &d));
  hfc_meshclean_report r;
  HFC_ASSERT_OK(hfc_meshclean_check(d, "decimated", &r));
  assert_true(r.watertight);
  assert_int_equal(r.genus, 0);
  assert_int_equal(r.n_components, 1);
  HFC_ASSERT_NEAR((double)d->n_vertices, 2000, 100); /* +-5% */
  assert_true(r.signed_volume > 0);
  /* Hausdorff, both ways, to the original mesh. */
  double h1 = one_sided_hausdorff(d, m), h2 = one_sided_hausdorff(m, d);
  print_message(
      "sphere 10242 -> %zu vertices: Hausdorff %.5f (decimated->orig), %.5f "
      "(orig->decimated)\n",
      d->n_vertices, h1, h2);
  HFC_ASSERT_NEAR(h1, 0, 0.005);
  HFC_ASSERT_NEAR(h2, 0, 0.005);
  /* Deterministic. */
  HFC_ASSERT_OK(hfc_qem_decimate(m, &o, "sphere", &d2));
  assert_int_equal(d2->n_vertices, d->n_vertices);
  assert_int_equal(d2->n_faces, d->n_faces);
  assert_memory_equal(d2->positions, d->positions, 3 * d->n_vertices * sizeof(float));
  assert_memory_equal(d2->face_vertices, d->face_vertices, 3 * d->n_faces * sizeof(uint32_t));
  hfc_mesh_free(m);
  hfc_mesh_free(d);
  hfc_mesh_free(d2);
}

static void test_qem_torus_and_limits(void **state) {
  (void)state;
  hfc_mesh *m = torus(120, 40), *d = NULL, *tiny = NULL;
  hfc_qem_opts o = hfc_qem_opts_default();
  o.target_vertices = 300;
  HFC_ASSERT_OK(hfc_qem_decimate(m, &o, "torus", &d));
  hfc_meshclean_report r;
  HFC_ASSERT_OK(hfc_meshclean_check(d, "torus", &r));
  assert_true(r.watertight);
  assert_int_equal(r.genus, 1);
  HFC_ASSERT_NEAR((double)d->n_vertices, 300, 15);
  double h = one_sided_hausdorff(d, m);
  print_message("torus 4800 -> %zu vertices: Hausdorff %.5f\n", d->n_vertices, h);
  HFC_ASSERT_NEAR(h, 0, 0.03);
  /* Down to the floor: a tetrahedron-like closed mesh, never below 4 vertices. */
  hfc_mesh *s = icosphere(1, 0);
  o.target_vertices = 4;
  HFC_ASSERT_OK(hfc_qem_decimate(s, &o, "small", &tiny));
  HFC_ASSERT_OK(hfc_meshclean_check(tiny, "tiny", &r));
  assert_true(r.watertight);
  assert_true(tiny->n_vertices >= 4);
  /* Bad options. */
  hfc_mesh *bad = NULL;
  o.target_vertices = 3;
  HFC_ASSERT_FAILS_WITH(hfc_qem_decimate(s, &o, "small.ply", &bad), "small.ply");
  assert_null(bad);
  hfc_mesh_free(m);
  hfc_mesh_free(d);
  hfc_mesh_free(s);
  hfc_mesh_free(tiny);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_check_sphere_and_holes), cmocka_unit_test(test_trim_components_weld),
      cmocka_unit_test(test_nonmanifold_vertex),     cmocka_unit_test(test_qem_sphere),
      cmocka_unit_test(test_qem_torus_and_limits),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
