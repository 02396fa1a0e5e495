/* Bone heat (rig/hfc_boneheat.h) and its mesh BVH (rig/hfc_meshbvh.h): the cotangent operator on
 * planes, the heat weights of a 2-bone cylinder, top-k pruning, and the BVH queries. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hfc_test.h"
#include "rig/hfc_boneheat.h"
#include "rig/hfc_meshbvh.h"

/* Triangular lattice of nx x ny points, spacing h, rows offset by h/2, each point jittered by
 * up to jitter * h (deterministic). */
static hfc_mesh *lattice(int nx, int ny, double h, double jitter, uint64_t seed) {
  size_t nv = (size_t)nx * ny, nt = 2 * (size_t)(nx - 1) * (ny - 1);
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(nv, nt, 3 * nt, 0, &m));
  hfc_test_rng r = {seed};
  double dy = h * sqrt(3.0) / 2.0;
  for (int y = 0; y < ny; y++)
    for (int x = 0; x < nx; x++) {
      size_t i = (size_t)y * nx + x;
      m->positions[3 * i] = (float)(x * h + (y & 1) * 0.5 * h +
                                    jitter * h * (2 * hfc_test_rng_uniform(&r) - 1));
      m->positions[3 * i + 1] = (float)(y * dy + jitter * h * (2 * hfc_test_rng_uniform(&r) - 1));
      m->positions[3 * i + 2] = 0.0f;
    }
  size_t f = 0;
  for (int y = 0; y + 1 < ny; y++)
    for (int x = 0; x + 1 < nx; x++) {
      uint32_t a = (uint32_t)(y * nx + x), b = a + 1, c = a + (uint32_t)nx, d = c + 1;
      uint32_t t[2][3];
      if (y & 1) { /* odd rows are shifted right: split the other diagonal */
        uint32_t t0[3] = {a, b, d}, t1[3] = {a, d, c};
        memcpy(t[0], t0, sizeof t0), memcpy(t[1], t1, sizeof t1);
      } else {
        uint32_t t0[3] = {a, b, c}, t1[3] = {b, d, c};
        memcpy(t[0], t0, sizeof t0), memcpy(t[1], t1, sizeof t1);
      }
      for (int k = 0; k < 2; k++) {
        m->face_offsets[f + 1] = (uint32_t)(3 * (f + 1));
        memcpy(m->face_vertices + 3 * f, t[k], sizeof t[k]);
        f++;
      }
    }
  return m;
}

static int interior(int nx, int ny, size_t i) {
  int x = (int)(i % (size_t)nx), y = (int)(i / (size_t)nx);
  return x > 0 && y > 0 && x + 1 < nx && y + 1 < ny;
}

static void test_laplacian_plane_linear_exact(void **state) {
  (void)state;
  int nx = 14, ny = 12;
  hfc_mesh *m = lattice(nx, ny, 0.1, 0.08, 7);
  uint32_t *off, *col;
  double *val, *area;
  size_t clamped = 99;
  HFC_ASSERT_OK(hfc_boneheat_laplacian(m, &off, &col, &val, &area, &clamped));
  assert_int_equal(clamped, 0);
  double worst_lin = 0.0, worst_const = 0.0, asum = 0.0;
  for (size_t i = 0; i < m->n_vertices; i++) {
    double lf = 0.0, lc = 0.0;
    for (uint32_t k = off[i]; k < off[i + 1]; k++) {
      const float *p = m->positions + 3 * (size_t)col[k];
      lf += val[k] * (2.0 * p[0] - 3.0 * p[1] + 1.0);
      lc += val[k];
      if (k > off[i]) assert_true(col[k] > col[k - 1]); /* sorted */
    }
    if (fabs(lc) > worst_const) worst_const = fabs(lc);
    if (interior(nx, ny, i) && fabs(lf) > worst_lin) worst_lin = fabs(lf);
    asum += area[i];
  }
  printf("plane: max |L f| (linear, interior) %.3g, max row sum %.3g\n", worst_lin, worst_const);
  HFC_ASSERT_NEAR(worst_lin, 0.0, 1e-6);
  HFC_ASSERT_NEAR(worst_const, 0.0, 1e-9);
  /* The barycentric areas partition the surface. */
  double total = 0.0;
  for (size_t f = 0; f < m->n_faces; f++) {
    const float *a = m->positions + 3 * (size_t)m->face_vertices[3 * f],
                *b = m->positions + 3 * (size_t)m->face_vertices[3 * f + 1],
                *c = m->positions + 3 * (size_t)m->face_vertices[3 * f + 2];
    total += 0.5 * fabs((double)(b[0] - a[0]) * (c[1] - a[1]) - (double)(b[1] - a[1]) * (c[0] - a[0]));
  }
  HFC_ASSERT_NEAR(asum, total, 1e-9 * total);
  free(off), free(col), free(val), free(area);
  hfc_mesh_free(m);

  /* Unjittered lattice: -Laplace(x^2 + y^2) = -4, and (L f)_i / A_i reproduces it. */
  m = lattice(nx, ny, 0.1, 0.0, 1);
  HFC_ASSERT_OK(hfc_boneheat_laplacian(m, &off, &col, &val, &area, NULL));
  for (size_t i = 0; i < m->n_vertices; i++) {
    if (!interior(nx, ny, i)) continue;
    double lf = 0.0;
    for (uint32_t k = off[i]; k < off[i + 1]; k++) {
      const float *p = m->positions + 3 * (size_t)col[k];
      lf += val[k] * ((double)p[0] * p[0] + (double)p[1] * p[1]);
    }
    HFC_ASSERT_NEAR(lf / area[i], -4.0, 1e-3);
  }
  free(off), free(col), free(val), free(area);
  hfc_mesh_free(m);
}

/* A degenerate (zero-area) triangle and an obtuse pair: finite values, clamped edges counted. */
static void test_laplacian_degenerate(void **state) {
  (void)state;
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(5, 3, 9, 0, &m));
  const float P[15] = {0, 0, 0, 1, 0, 0, 0.5f, 0.05f, 0, 0.5f, -0.05f, 0, 2, 0, 0};
  memcpy(m->positions, P, sizeof P);
  /* Two very obtuse triangles on edge 0-1 (angles ~169 degrees at 2 and 3), and a zero-area
   * triangle 0-1-4 (collinear). */
  const uint32_t F[9] = {0, 1, 2, 1, 0, 3, 0, 4, 1};
  memcpy(m->face_vertices, F, sizeof F);
  for (int f = 1; f <= 3; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  uint32_t *off, *col;
  double *val, *area;
  size_t clamped = 0;
  HFC_ASSERT_OK(hfc_boneheat_laplacian(m, &off, &col, &val, &area, &clamped));
  assert_int_equal(clamped, 1); /* edge 0-1 */
  for (size_t k = 0; k < off[5]; k++) assert_true(isfinite(val[k]));
  for (size_t i = 0; i < 5; i++)
    for (uint32_t k = off[i]; k < off[i + 1]; k++)
      if (col[k] != i) assert_true(val[k] <= 0.0); /* M-matrix */
  free(off), free(col), free(val), free(area);
  hfc_mesh_free(m);
}

/* Closed cylinder along +y, radius r, from y = 0 to y = len, nr rings of ns vertices, capped by
 * one centre vertex at each end. */
static hfc_mesh *cylinder(int nr, int ns, double r, double len) {
  size_t nv = (size_t)nr * ns + 2;
  size_t nf = (size_t)(nr - 1) * ns * 2 + 2 * (size_t)ns;
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(nv, nf, 3 * nf, 0, &m));
  for (int i = 0; i < nr; i++)
    for (int j = 0; j < ns; j++) {
      size_t v = (size_t)i * ns + j;
      double a = 2 * M_PI * j / ns;
      m->positions[3 * v] = (float)(r * cos(a));
      m->positions[3 * v + 1] = (float)(len * i / (nr - 1));
      m->positions[3 * v + 2] = (float)(r * sin(a));
    }
  size_t bot = (size_t)nr * ns, top = bot + 1;
  m->positions[3 * top + 1] = (float)len;
  size_t f = 0;
#define TRI(a, b, c)                                       \
  do {                                                     \
    uint32_t *t = m->face_vertices + 3 * f;                \
    t[0] = (uint32_t)(a), t[1] = (uint32_t)(b), t[2] = (uint32_t)(c); \
    f++;                                                   \
    m->face_offsets[f] = (uint32_t)(3 * f);                \
  } while (0)
  for (int i = 0; i + 1 < nr; i++)
    for (int j = 0; j < ns; j++) {
      size_t a = (size_t)i * ns + j, b = (size_t)i * ns + (j + 1) % ns;
      size_t c = a + ns, d = b + ns;
      /* outward normals: counter-clockwise seen from outside */
      TRI(a, c, b);
      TRI(b, c, d);
    }
  for (int j = 0; j < ns; j++) {
    TRI(bot, (size_t)j, (size_t)(j + 1) % ns);
    TRI(top, (size_t)(nr - 1) * ns + (j + 1) % ns, (size_t)(nr - 1) * ns + j);
  }
#undef TRI
  return m;
}

static void test_cylinder_two_bones(void **state) {
  (void)state;
  int nr = 41, ns = 16;
  hfc_mesh *m = cylinder(nr, ns, 0.15, 2.0);
  hfc_bone bones[2] = {{{0, 0, 0}, {0, 1, 0}, 0}, {{0, 1, 0}, {0, 2, 0}, 1}};
  hfc_boneheat_opts o;
  hfc_boneheat_opts_default(&o);
  size_t K = 0;
  int32_t *sj = NULL;
  float *sw = NULL;
  hfc_boneheat_stats st;
  HFC_ASSERT_OK(hfc_boneheat_weights(m, bones, 2, 2, &o, &K, &sj, &sw, &st));
  assert_int_equal(K, 2);
  assert_int_equal(st.n_invisible, 0);
  assert_int_equal(st.n_solved_joints, 2);
  /* w1 per ring (averaged), sums, monotonicity. */
  double prev = -1.0, max_jump = 0.0;
  double w1_ring[64];
  for (int i = 0; i < nr; i++) {
    double w1 = 0.0;
    for (int j = 0; j < ns; j++) {
      size_t v = (size_t)i * ns + j;
      double s = 0.0, wj1 = 0.0;
      for (size_t k = 0; k < K; k++) {
        s += sw[v * K + k];
        if (sj[v * K + k] == 1) wj1 = sw[v * K + k];
      }
      HFC_ASSERT_NEAR(s, 1.0, 1e-6);
      w1 += wj1 / ns;
    }
    w1_ring[i] = w1;
    if (prev >= 0.0) {
      assert_true(w1 >= prev - 1e-6); /* increases along the chain */
      if (w1 - prev > max_jump) max_jump = w1 - prev;
    }
    prev = w1;
  }
  printf("cylinder: w1 at y=0.1 %.4f, y=0.5 %.4f, y=1 %.4f, y=1.5 %.4f, y=1.9 %.4f, max ring step %.4f\n",
         w1_ring[2], w1_ring[10], w1_ring[20], w1_ring[30], w1_ring[38], max_jump);
  assert_true(w1_ring[2] < 0.02);  /* near the root end: joint 0 */
  assert_true(w1_ring[38] > 0.98); /* near the far end: joint 1 */
  HFC_ASSERT_NEAR(w1_ring[20], 0.5, 0.05); /* symmetric chain: half way at the joint */
  assert_true(max_jump < 0.25);            /* smooth: spread over several rings */
  /* Symmetry of the chain about y = 1: w1(y) = 1 - w1(2 - y). */
  for (int i = 0; i < nr; i++) HFC_ASSERT_NEAR(w1_ring[i], 1.0 - w1_ring[nr - 1 - i], 0.02);
  free(sj), free(sw);

  /* top-k 1: one influence of weight exactly 1 per vertex. */
  o.top_k = 1;
  HFC_ASSERT_OK(hfc_boneheat_weights(m, bones, 2, 2, &o, &K, &sj, &sw, NULL));
  assert_int_equal(K, 1);
  for (size_t v = 0; v < m->n_vertices; v++) {
    HFC_ASSERT_NEAR(sw[v], 1.0, 0.0);
    assert_true(sj[v] == 0 || sj[v] == 1);
  }
  free(sj), free(sw);

  /* Bad options and bones. */
  o.top_k = 0;
  HFC_ASSERT_FAILS_WITH(hfc_boneheat_weights(m, bones, 2, 2, &o, &K, &sj, &sw, NULL), "top-k");
  o.top_k = 4;
  bones[1].joint = 5;
  HFC_ASSERT_FAILS_WITH(hfc_boneheat_weights(m, bones, 2, 2, &o, &K, &sj, &sw, NULL),
                        "out of range");
  hfc_mesh_free(m);
}

/* Visibility: a bone in one of two parallel cylinders must not heat the other. */
static void test_visibility(void **state) {
  (void)state;
  hfc_mesh *a = cylinder(11, 12, 0.1, 1.0), *b = cylinder(11, 12, 0.1, 1.0);
  hfc_mesh *m = NULL;
  size_t na = a->n_vertices, fa = a->n_faces;
  HFC_ASSERT_OK(hfc_mesh_create(2 * na, 2 * fa, 6 * fa, 0, &m));
  for (size_t i = 0; i < na; i++)
    for (int k = 0; k < 3; k++) {
      m->positions[3 * i + k] = a->positions[3 * i + k];
      m->positions[3 * (na + i) + k] = b->positions[3 * i + k] + (k == 0 ? 0.3f : 0.0f);
    }
  for (size_t f = 0; f < 3 * fa; f++) {
    m->face_vertices[f] = a->face_vertices[f];
    m->face_vertices[3 * fa + f] = b->face_vertices[f] + (uint32_t)na;
  }
  for (size_t f = 1; f <= 2 * fa; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  /* Bone 0 inside cylinder A; bone 1 inside B, but shortened so that B's far end is nearer to
   * bone 0 in straight-line distance... the visibility test must keep B's vertices on bone 1. */
  hfc_bone bones[2] = {{{0, 0, 0}, {0, 1, 0}, 0}, {{0.3, 0.45, 0}, {0.3, 0.55, 0}, 1}};
  size_t K;
  int32_t *sj;
  float *sw;
  hfc_boneheat_stats st;
  HFC_ASSERT_OK(hfc_boneheat_weights(m, bones, 2, 2, NULL, &K, &sj, &sw, &st));
  size_t wrong = 0;
  for (size_t i = na; i < 2 * na; i++)
    for (size_t k = 0; k < K; k++)
      if (sj[i * K + k] == 0 && sw[i * K + k] > 1e-3) wrong++;
  printf("visibility: %zu of %zu vertices of B take weight from A's bone; %zu see no bone\n", wrong,
         na, st.n_invisible);
  assert_int_equal(wrong, 0);
  free(sj), free(sw);
  /* Without the visibility test the ends of B grab A's bone. */
  hfc_boneheat_opts o;
  hfc_boneheat_opts_default(&o);
  o.visibility = 0;
  HFC_ASSERT_OK(hfc_boneheat_weights(m, bones, 2, 2, &o, &K, &sj, &sw, &st));
  wrong = 0;
  for (size_t i = na; i < 2 * na; i++)
    for (size_t k = 0; k < K; k++)
      if (sj[i * K + k] == 0 && sw[i * K + k] > 1e-3) wrong++;
  assert_true(wrong > 0);
  free(sj), free(sw);
  hfc_mesh_free(a), hfc_mesh_free(b), hfc_mesh_free(m);
}

static void test_bvh_queries(void **state) {
  (void)state;
  hfc_mesh *m = cylinder(11, 24, 0.5, 1.0);
  hfc_meshbvh *b = NULL;
  HFC_ASSERT_OK(hfc_meshbvh_from_mesh(m, "cyl", &b));
  double in[3] = {0.1, 0.53, 0.05}, out[3] = {0.8, 0.5, 0.0}, far[3] = {0.0, 3.0, 0.0};
  assert_true(hfc_meshbvh_inside(b, in));
  assert_false(hfc_meshbvh_inside(b, out));
  assert_false(hfc_meshbvh_inside(b, far));
  assert_true(hfc_meshbvh_segment_hits(b, in, out, 1e-9, UINT32_MAX));
  double in2[3] = {-0.1, 0.3, 0.0};
  assert_false(hfc_meshbvh_segment_hits(b, in, in2, 1e-9, UINT32_MAX));
  double ray[3] = {1, 0, 0};
  assert_int_equal(hfc_meshbvh_ray_crossings(b, in, ray), 1);
  double o2[3] = {-2, 0.53, 0.01};
  assert_int_equal(hfc_meshbvh_ray_crossings(b, o2, ray), 2);
  double p[3];
  size_t tri;
  double d2 = hfc_meshbvh_closest(b, out, p, &tri);
  /* The polygon's flat sides sit slightly inside the radius: cos(pi / 24) * 0.5 .. 0.5. */
  assert_true(sqrt(d2) >= 0.3 - 1e-9 && sqrt(d2) <= 0.3 + 0.5 * (1 - cos(M_PI / 24)) + 1e-6);
  HFC_ASSERT_NEAR(p[1], 0.5, 1e-6);
  double n[3];
  hfc_meshbvh_tri_normal(b, tri, n);
  assert_true(n[0] > 0.9); /* outward */
  hfc_meshbvh_free(b);
  hfc_mesh_free(m);
}

static void test_bones_from_skeleton(void **state) {
  (void)state;
  hfc_skeleton s;
  HFC_ASSERT_OK(hfc_skeleton_alloc(&s, 3, 0));
  strcpy(s.names[0], "a"), strcpy(s.names[1], "b"), strcpy(s.names[2], "c");
  s.parents[1] = 0, s.parents[2] = 1;
  s.rest_local[16 * 1 + 7] = 0.8; /* b 0.8 above a */
  s.rest_local[16 * 2 + 7] = 0.8; /* c 0.8 above b: a leaf */
  hfc_mesh *m = cylinder(21, 16, 0.2, 2.0);
  hfc_bone *bones = NULL;
  size_t nb = 0;
  HFC_ASSERT_OK(hfc_boneheat_bones(&s, NULL, m, &bones, &nb));
  assert_int_equal(nb, 3);
  HFC_ASSERT_NEAR(bones[0].tail[1], 0.8, 1e-12);
  HFC_ASSERT_NEAR(bones[1].tail[1], 1.6, 1e-12);
  /* Leaf c at y = 1.6 continues up to 90% of the way to the cap at y = 2. */
  HFC_ASSERT_NEAR(bones[2].tail[1], 1.6 + 0.9 * 0.4, 1e-6);
  assert_int_equal(bones[2].joint, 2);
  free(bones);
  /* A tail replaces the child segments. */
  double tails[9] = {0, 0.5, 0, NAN, 0, 0, NAN, 0, 0};
  HFC_ASSERT_OK(hfc_boneheat_bones(&s, tails, NULL, &bones, &nb));
  HFC_ASSERT_NEAR(bones[0].tail[1], 0.5, 1e-12);
  HFC_ASSERT_NEAR(bones[2].tail[1], 1.6 + 0.4, 1e-12); /* 0.5 x parent length without a mesh */
  free(bones);
  hfc_skeleton_clear(&s);
  hfc_mesh_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_laplacian_plane_linear_exact),
      cmocka_unit_test(test_laplacian_degenerate),
      cmocka_unit_test(test_cylinder_two_bones),
      cmocka_unit_test(test_visibility),
      cmocka_unit_test(test_bvh_queries),
      cmocka_unit_test(test_bones_from_skeleton),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
