/* Unit tests of render/hfc_raster (analytic quads and spheres, fill rule, near-plane clipping,
 * visibility), render/hfc_render (texture sampling, anti-aliasing, compositing) and the
 * projection Jacobians of geom/hfc_camera that the losses combine with the rasteriser. */
#include "hfc_test.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_threads.h"
#include "geom/hfc_camera.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_meshio.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"
#include "render/hfc_sh.h"
#include "render_test_mesh.h"

static const double PI = 3.14159265358979323846;

static hfc_raster_camera identity_cam(double f, double cx, double cy) {
  hfc_raster_camera c;
  memset(&c, 0, sizeof c);
  c.fx = c.fy = f;
  c.cx = cx;
  c.cy = cy;
  c.R[0] = c.R[4] = c.R[8] = 1;
  c.znear = HFC_RASTER_ZNEAR_DEFAULT;
  return c;
}

static hfc_raster_mesh sphere_mesh(const test_sphere *s) {
  hfc_raster_mesh m = {0};
  m.n_vertices = s->n_vertices;
  m.positions_d = s->pos;
  m.n_triangles = s->n_triangles;
  m.triangles = s->tris;
  m.normals = s->normals;
  m.uvs = s->uvs;
  return m;
}

/* A tilted quad z = 2 + 0.3 x over [-0.5, 0.5]^2: depth, perspective-correct barycentrics and
 * UV at every covered pixel against the ray-plane intersection, and coverage against the
 * projected quad. */
static void test_quad_exact(void **state) {
  (void)state;
  const int W = 64, H = 48;
  double P[4][3] = {{-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {-0.5, 0.5, 0}};
  for (int k = 0; k < 4; k++) P[k][2] = 2 + 0.3 * P[k][0];
  uint32_t tris[6] = {0, 1, 2, 0, 2, 3};
  float uvs[8];
  for (int k = 0; k < 4; k++) {
    uvs[2 * k] = (float)(P[k][0] + 0.5);
    uvs[2 * k + 1] = (float)(P[k][1] + 0.5);
  }
  hfc_raster_mesh m = {4, NULL, &P[0][0], 2, tris, NULL, uvs, NULL};
  hfc_raster_camera c = identity_cam(60, 31.7, 24.2);
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "quad"));
  const int32_t *ids = hfc_raster_triangle_ids(r);
  const float *depth = hfc_raster_depth(r), *bary = hfc_raster_barycentrics(r),
              *uv = hfc_raster_uvs(r);
  double worst_z = 0, worst_b = 0;
  int n_cov = 0;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      size_t p = (size_t)y * W + x;
      double dx = (x + 0.5 - c.cx) / c.fx, dy = (y + 0.5 - c.cy) / c.fy;
      double z = 2 / (1 - 0.3 * dx), X = z * dx, Y = z * dy;
      int inside = fabs(X) < 0.5 && fabs(Y) < 0.5;
      /* pixel centres within 1e-3 px of the outline may go either way after snapping */
      double margin = 1e-3 * z / c.fx;
      int sure = fabs(fabs(X) - 0.5) > margin && fabs(fabs(Y) - 0.5) > margin;
      if (sure) assert_int_equal(ids[p] >= 0, inside);
      if (ids[p] < 0) continue;
      n_cov++;
      worst_z = fmax(worst_z, fabs(depth[p] - z));
      /* analytic barycentrics in the quad's (x, y) parametrisation */
      const double *A = P[tris[3 * ids[p]]], *B = P[tris[3 * ids[p] + 1]],
                   *C = P[tris[3 * ids[p] + 2]];
      double det = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
      double b1 = ((X - A[0]) * (C[1] - A[1]) - (Y - A[1]) * (C[0] - A[0])) / det;
      double b2 = ((B[0] - A[0]) * (Y - A[1]) - (B[1] - A[1]) * (X - A[0])) / det;
      double b0 = 1 - b1 - b2;
      if (sure) {
        worst_b = fmax(worst_b, fabs(bary[3 * p] - b0));
        worst_b = fmax(worst_b, fabs(bary[3 * p + 1] - b1));
        worst_b = fmax(worst_b, fabs(bary[3 * p + 2] - b2));
        HFC_ASSERT_NEAR(uv[2 * p], X + 0.5, 1e-6);
        HFC_ASSERT_NEAR(uv[2 * p + 1], Y + 0.5, 1e-6);
      }
    }
  /* texture albedo at a pixel = the texture at the analytic UV of the pixel's surface point */
  hfc_image *tex;
  HFC_ASSERT_OK(hfc_image_create(5, 3, 3, HFC_PIXEL_U8, &tex));
  for (size_t i = 0; i < tex->stride * 3; i++) ((uint8_t *)tex->data)[i] = (uint8_t)(i * 37 % 251);
  hfc_render_albedo ta = {NULL, NULL, tex, HFC_TEX_WRAP};
  HFC_ASSERT_OK(hfc_render_albedo_check(&ta, &m, "quad"));
  for (int y = 0; y < H; y += 3)
    for (int x = 0; x < W; x += 3) {
      size_t p = (size_t)y * W + x;
      double al[3];
      if (hfc_render_pixel_albedo(r, &m, &ta, p, al) != 0) continue;
      double dx = (x + 0.5 - c.cx) / c.fx, dy = (y + 0.5 - c.cy) / c.fy, z = 2 / (1 - 0.3 * dx);
      float want[4];
      hfc_render_texture_sample(tex, z * dx + 0.5, z * dy + 0.5, HFC_TEX_WRAP, want);
      for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(al[k], want[k], 2e-5);
    }
  hfc_image_free(tex);
  printf("quad: %d pixels, max |depth error| %.3g, max |barycentric error| %.3g\n", n_cov,
         worst_z, worst_b);
  assert_true(n_cov > 500);
  HFC_ASSERT_NEAR(worst_z, 0, 1e-6);
  HFC_ASSERT_NEAR(worst_b, 0, 1e-6);
  /* background */
  assert_int_equal(ids[0], -1);
  assert_true(isinf(depth[0]));
  hfc_raster_free(r);
}

/* Sphere silhouette area against pi R^2 (R = f r / sqrt(D^2 - r^2) for a sphere on the axis),
 * and the closed mesh's coverage: every pixel well inside is covered exactly twice (front and
 * back), none outside; the result is identical for 1 and 2 threads. */
static void test_sphere_coverage(void **state) {
  (void)state;
  const int W = 256, H = 256;
  double ctr[3] = {0, 0, 3}, rad = 0.5;
  test_sphere s = test_sphere_make(ctr, rad, 96, 192);
  hfc_raster_mesh m = sphere_mesh(&s);
  hfc_raster_camera c = identity_cam(400, 128, 128);
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  hfc_raster_set_count_coverage(r, 1);
  hfc_threads_set(1);
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "sphere"));
  int32_t *ids1 = malloc((size_t)W * H * sizeof(int32_t));
  memcpy(ids1, hfc_raster_triangle_ids(r), (size_t)W * H * sizeof(int32_t));
  hfc_threads_set(2);
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "sphere"));
  const int32_t *ids = hfc_raster_triangle_ids(r);
  assert_memory_equal(ids1, ids, (size_t)W * H * sizeof(int32_t));
  const uint16_t *cnt = hfc_raster_coverage(r);
  double R = c.fx * rad / sqrt(ctr[2] * ctr[2] - rad * rad);
  long n_cov = 0, bad = 0;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      size_t p = (size_t)y * W + x;
      double d = hypot(x + 0.5 - 128, y + 0.5 - 128);
      n_cov += ids[p] >= 0;
      if (d < R - 1.5 && cnt[p] != 2) bad++;
      if (d > R + 0.5 && cnt[p] != 0) bad++;
    }
  double area = PI * R * R;
  printf("sphere: coverage %ld px vs pi R^2 = %.1f (rel %.4f); %ld pixels with wrong counts\n",
         n_cov, area, n_cov / area - 1, bad);
  assert_int_equal(bad, 0);
  HFC_ASSERT_NEAR(n_cov / area, 1.0, 5e-3);
  free(ids1);
  hfc_raster_free(r);
  test_sphere_free(&s);
}

/* Fill rule: a fronto-parallel grid whose vertices sit exactly on pixel centres (so many edges
 * pass through pixel centres) with jittered interior vertices covers every pixel of
 * [x0, x1) x [y0, y1) exactly once and nothing else (top-left rule). */
static void test_fill_rule(void **state) {
  (void)state;
  const int W = 80, H = 70, N = 9, S = 6, X0 = 10, Y0 = 12; /* N x N cells of S px */
  double pos[3 * (N + 1) * (N + 1)];
  uint32_t tris[6 * N * N];
  hfc_test_rng rng = {12345};
  const double f = 100, z = 2;
  for (int j = 0; j <= N; j++)
    for (int i = 0; i <= N; i++) {
      double u = X0 + i * S + 0.5, v = Y0 + j * S + 0.5;
      if (i > 0 && i < N && j > 0 && j < N && (i + j) % 3 != 0) {
        u += (hfc_test_rng_uniform(&rng) - 0.5) * 2.5;
        v += (hfc_test_rng_uniform(&rng) - 0.5) * 2.5;
      }
      double *p = pos + 3 * (j * (N + 1) + i);
      p[0] = (u - 40) / f * z;
      p[1] = (v - 35) / f * z;
      p[2] = z;
    }
  int t = 0;
  for (int j = 0; j < N; j++)
    for (int i = 0; i < N; i++) {
      uint32_t a = (uint32_t)(j * (N + 1) + i), b = a + 1, cc = a + N + 1, d = cc + 1;
      if ((i + j) % 2) {
        uint32_t q[6] = {a, b, d, a, d, cc};
        memcpy(tris + 6 * t, q, sizeof q);
      } else {
        uint32_t q[6] = {a, b, cc, b, d, cc};
        memcpy(tris + 6 * t, q, sizeof q);
      }
      t++;
    }
  hfc_raster_mesh m = {(N + 1) * (N + 1), NULL, pos, 2 * N * N, tris, NULL, NULL, NULL};
  hfc_raster_camera c = identity_cam(f, 40, 35);
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  hfc_raster_set_count_coverage(r, 1);
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "grid"));
  const uint16_t *cnt = hfc_raster_coverage(r);
  long wrong = 0, total = 0;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      int in = x >= X0 && x < X0 + N * S && y >= Y0 && y < Y0 + N * S;
      total += cnt[(size_t)y * W + x];
      if (cnt[(size_t)y * W + x] != in) wrong++;
    }
  printf("fill rule: %ld coverings of %d pixels, %ld wrong\n", total, N * S * N * S, wrong);
  assert_int_equal(wrong, 0);
  assert_int_equal(total, N * S * N * S);
  hfc_raster_free(r);
}

/* A floor y = 1 (camera y points down) reaching behind the camera: clipped at the near plane,
 * depth 1 / dy on every pixel below the horizon, nothing above it; a triangle entirely behind
 * the camera is dropped. */
static void test_near_clip(void **state) {
  (void)state;
  const int W = 64, H = 64;
  double pos[] = {-50, 1, -50, 50, 1, -50, 50, 1, 50, -50, 1, 50, 0, 0, -1, 1, 0, -1, 0, 1, -1};
  uint32_t tris[] = {0, 1, 2, 0, 2, 3, 4, 5, 6};
  hfc_raster_mesh m = {7, NULL, pos, 3, tris, NULL, NULL, NULL};
  hfc_raster_camera c = identity_cam(50, 32, 32);
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "floor"));
  const int32_t *ids = hfc_raster_triangle_ids(r);
  const float *depth = hfc_raster_depth(r);
  double worst = 0;
  int n = 0;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      size_t p = (size_t)y * W + x;
      double dy = (y + 0.5 - 32) / 50, dx = (x + 0.5 - 32) / 50;
      assert_true(ids[p] != 2);
      if (dy <= 0) {
        assert_int_equal(ids[p], -1);
      } else if (dy > 0.03 && fabs(dx / dy) < 45) {
        assert_true(ids[p] >= 0);
        worst = fmax(worst, fabs(depth[p] * dy - 1));
        n++;
      }
    }
  printf("near clip: %d floor pixels, max relative depth error %.3g\n", n, worst);
  assert_true(n > 1000);
  HFC_ASSERT_NEAR(worst, 0, 1e-6);
  hfc_raster_free(r);
}

/* Visibility and boundary vertices on a sphere seen from its front: vertices facing the camera
 * (cos > 0.2 between normal and the direction to the camera) are visible, those facing away
 * (cos < -0.2) are not; boundary vertices lie within the 3x3 reach (1.5 sqrt 2 px) of the silhouette circle. */
static void test_visibility(void **state) {
  (void)state;
  const int W = 200, H = 200;
  double ctr[3] = {0.1, -0.05, 4}, rad = 0.6;
  test_sphere s = test_sphere_make(ctr, rad, 40, 80);
  hfc_raster_mesh m = sphere_mesh(&s);
  hfc_raster_camera c = identity_cam(250, 100, 100);
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "sphere"));
  uint8_t *fl = malloc(s.n_vertices);
  HFC_ASSERT_OK(hfc_raster_vertex_flags(r, &m, &c, HFC_RASTER_VIS_REL_TOL, fl));
  int n_vis = 0, n_bnd = 0, wrong = 0;
  double worst_bnd = 0;
  double Dc = sqrt(ctr[0] * ctr[0] + ctr[1] * ctr[1] + ctr[2] * ctr[2]);
  for (size_t i = 0; i < s.n_vertices; i++) {
    const double *p = s.pos + 3 * i;
    double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double cosv = -(s.normals[3 * i] * p[0] + s.normals[3 * i + 1] * p[1] +
                    s.normals[3 * i + 2] * p[2]) / l;
    int vis = fl[i] & HFC_RASTER_VISIBLE;
    n_vis += vis != 0;
    if (cosv > 0.2 && !vis) wrong++;
    if (cosv < -0.2 && vis) wrong++;
    if (fl[i] & HFC_RASTER_BOUNDARY) {
      n_bnd++;
      /* angular distance of the vertex's ray from the sphere centre's ray vs the silhouette */
      double ang = acos((p[0] * ctr[0] + p[1] * ctr[1] + p[2] * ctr[2]) / (l * Dc));
      double sil = asin(rad / Dc);
      worst_bnd = fmax(worst_bnd, fabs(ang - sil) * c.fx);
    }
  }
  printf("visibility: %d of %zu visible, %d boundary (max %.2f px from the silhouette), %d wrong\n",
         n_vis, s.n_vertices, n_bnd, worst_bnd, wrong);
  assert_int_equal(wrong, 0);
  assert_true(n_bnd >= 60);
  HFC_ASSERT_NEAR(worst_bnd, 0, 2.2); /* 3x3 reach: 1.5 sqrt(2) px */
  /* a vertex behind a wall is occluded */
  double wall[] = {-1, -1, 2, 1, -1, 2, 1, 1, 2, -1, 1, 2, 0, 0, 3};
  uint32_t wt[] = {0, 1, 2, 0, 2, 3};
  hfc_raster_mesh mw = {5, NULL, wall, 2, wt, NULL, NULL, NULL};
  HFC_ASSERT_OK(hfc_raster_draw(r, &mw, &c, "wall"));
  HFC_ASSERT_OK(hfc_raster_vertex_flags(r, &mw, &c, HFC_RASTER_VIS_REL_TOL, fl));
  assert_int_equal(fl[4], 0);
  free(fl);
  hfc_raster_free(r);
  test_sphere_free(&s);
}

static void test_bad_input(void **state) {
  (void)state;
  hfc_raster *r = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_raster_create(0, 10, &r), "out of range");
  assert_null(r);
  HFC_ASSERT_OK(hfc_raster_create(8, 8, &r));
  double pos[] = {0, 0, 1, 1, 0, 1, NAN, 1, 1};
  uint32_t tris[] = {0, 1, 2};
  hfc_raster_mesh m = {3, NULL, pos, 1, tris, NULL, NULL, NULL};
  hfc_raster_camera c = identity_cam(10, 4, 4);
  HFC_ASSERT_FAILS_WITH(hfc_raster_draw(r, &m, &c, "m.ply"), "m.ply: vertex 2 is not finite");
  pos[6] = 0;
  tris[2] = 3;
  HFC_ASSERT_FAILS_WITH(hfc_raster_draw(r, &m, &c, "m.ply"), "vertex index 3 out of range");
  tris[2] = 2;
  c.znear = 0;
  HFC_ASSERT_FAILS_WITH(hfc_raster_draw(r, &m, &c, "m.ply"), "invalid camera");
  hfc_intrinsics K = {10, 10, 4, 4, {0.1, 0, 0, 0, 0}};
  hfc_raster_camera rc;
  HFC_ASSERT_FAILS_WITH(hfc_raster_camera_from_intrinsics(&K, c.R, c.t, 1e-3, "cam3", &rc),
                        "cam3: lens distortion is not supported");
  hfc_raster_free(r);
  hfc_raster_free(NULL);
}

/* Bilinear texture sampling: exact at texel centres, the mean of four texels between them,
 * clamp vs wrap at the border, U8 and F32. */
static void test_texture(void **state) {
  (void)state;
  hfc_image *t8, *tf;
  HFC_ASSERT_OK(hfc_image_create(4, 2, 3, HFC_PIXEL_U8, &t8));
  HFC_ASSERT_OK(hfc_image_create(4, 2, 1, HFC_PIXEL_F32, &tf));
  for (int y = 0; y < 2; y++)
    for (int x = 0; x < 4; x++) {
      uint8_t *p = (uint8_t *)hfc_image_row(t8, y) + 3 * x;
      p[0] = (uint8_t)(x * 60);
      p[1] = (uint8_t)(y * 200);
      p[2] = 7;
      ((float *)hfc_image_row(tf, y))[x] = (float)(x + 10 * y);
    }
  float o[4];
  /* texel (1, 0) centre: u = 1.5 / 4, v = 1 - 0.5 / 2 */
  hfc_render_texture_sample(t8, 1.5 / 4, 0.75, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[0], 60 / 255.0, 1e-6);
  HFC_ASSERT_NEAR(o[1], 0, 1e-6);
  HFC_ASSERT_NEAR(o[2], 7 / 255.0, 1e-6);
  /* between texels (1,0), (2,0), (1,1), (2,1) */
  hfc_render_texture_sample(tf, 0.5, 0.5, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[0], (1 + 2 + 11 + 12) / 4.0, 1e-6);
  hfc_render_texture_sample(t8, 0.5, 0.5, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[1], 100 / 255.0, 1e-6);
  /* left border: clamp gives texel 0, wrap blends texels 3 and 0 */
  hfc_render_texture_sample(tf, 0.0, 0.75, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[0], 0, 1e-6);
  hfc_render_texture_sample(tf, 0.0, 0.75, HFC_TEX_WRAP, o);
  HFC_ASSERT_NEAR(o[0], 1.5, 1e-6);
  hfc_render_texture_sample(tf, 1.0 + 0.5 / 4, 0.75 - 3.0, HFC_TEX_WRAP, o);
  HFC_ASSERT_NEAR(o[0], 0, 1e-6);
  hfc_render_texture_sample(tf, -7.0, 99.0, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[0], 0, 1e-6);
  hfc_render_texture_sample(tf, 3.0, -5.0, HFC_TEX_CLAMP, o);
  HFC_ASSERT_NEAR(o[0], 13, 1e-6);
  hfc_render_texture_sample(tf, NAN, 0.5, HFC_TEX_WRAP, o);
  HFC_ASSERT_NEAR(o[0], 0, 0);
  hfc_image_free(t8);
  hfc_image_free(tf);
}

/* Shaded render with constant light: the colour inside is the albedo, the anti-aliased alpha
 * sums to the disc area much more closely than the aliased coverage, and compositing blends. */
static void test_render_aa(void **state) {
  (void)state;
  const int W = 64, H = 64, SS = 4;
  double ctr[3] = {0, 0, 3}, rad = 0.5;
  test_sphere s = test_sphere_make(ctr, rad, 64, 128);
  hfc_raster_mesh m = sphere_mesh(&s);
  float *cols = malloc(3 * s.n_vertices * sizeof(float));
  for (size_t i = 0; i < s.n_vertices; i++) {
    cols[3 * i] = 0.8f;
    cols[3 * i + 1] = 0.5f;
    cols[3 * i + 2] = 0.25f;
  }
  hfc_render_albedo alb = {NULL, cols, NULL, HFC_TEX_CLAMP};
  double sh[27] = {0};
  sh[0] = sh[9] = sh[18] = 1.0;
  hfc_raster_camera c = identity_cam(100.3, 32.2, 31.9);
  hfc_raster *r;
  hfc_image *out, *bg, *comp;
  HFC_ASSERT_OK(hfc_raster_create(W * SS, H * SS, &r));
  HFC_ASSERT_OK(hfc_image_create(W, H, 4, HFC_PIXEL_F32, &out));
  HFC_ASSERT_OK(hfc_render_shaded(r, &m, &c, &alb, sh, SS, out, "sphere"));
  double R = c.fx * rad / sqrt(ctr[2] * ctr[2] - rad * rad), sum_a = 0;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      const float *p = (const float *)hfc_image_row(out, y) + 4 * x;
      sum_a += p[3];
      if (p[3] > 0) {
        HFC_ASSERT_NEAR(p[0], 0.8, 1e-5);
        HFC_ASSERT_NEAR(p[2], 0.25, 1e-5);
      }
    }
  printf("aa: alpha sum %.2f vs pi R^2 = %.2f\n", sum_a, PI * R * R);
  HFC_ASSERT_NEAR(sum_a / (PI * R * R), 1.0, 3e-3);
  HFC_ASSERT_OK(hfc_image_create(W, H, 3, HFC_PIXEL_U8, &bg));
  memset(bg->data, 255, bg->stride * H);
  HFC_ASSERT_OK(hfc_render_composite(out, bg, &comp));
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      const float *p = (const float *)hfc_image_row(out, y) + 4 * x;
      const uint8_t *q = (const uint8_t *)hfc_image_row(comp, y) + 3 * x;
      HFC_ASSERT_NEAR(q[1], 255 * (p[3] * p[1] + (1 - p[3])), 0.5 + 1e-3);
    }
  /* wrong raster size */
  hfc_image *small;
  HFC_ASSERT_OK(hfc_image_create(W / 2, H, 4, HFC_PIXEL_F32, &small));
  HFC_ASSERT_FAILS_WITH(hfc_render_shaded(r, &m, &c, &alb, sh, SS, small, "x"), "rasteriser is");
  hfc_image_free(small);
  hfc_image_free(comp);
  hfc_image_free(bg);
  hfc_image_free(out);
  hfc_raster_free(r);
  free(cols);
  test_sphere_free(&s);
}

/* hfc_camera_project_world's Jacobians against central differences (relative error < 1e-6). */
typedef struct proj_ctx {
  hfc_intrinsics K;
  double R[9], t[3], X[3];
  int which; /* 0: Xw, 1: K, 2: pose */
} proj_ctx;

static void proj_eval(const proj_ctx *c, const double *p, double uv[2]) {
  hfc_intrinsics K = c->K;
  double R[9], t[3], X[3];
  memcpy(R, c->R, sizeof R);
  memcpy(t, c->t, sizeof t);
  memcpy(X, c->X, sizeof X);
  if (c->which == 0) memcpy(X, p, sizeof X);
  if (c->which == 1) {
    double *k = &K.fx;
    for (int i = 0; i < 9; i++) k[i] = p[i];
  }
  if (c->which == 2) {
    double dR[9], R2[9];
    hfc_rot_rodrigues_to_matrix(p, dR);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        R2[3 * i + j] = 0;
        for (int k = 0; k < 3; k++) R2[3 * i + j] += dR[3 * i + k] * R[3 * k + j];
      }
    memcpy(R, R2, sizeof R);
    for (int i = 0; i < 3; i++) t[i] += p[3 + i];
  }
  assert_int_equal(hfc_camera_project_world(&K, R, t, X, uv, NULL, NULL, NULL, NULL), 0);
}

static void test_projection_jacobians(void **state) {
  (void)state;
  proj_ctx c;
  hfc_intrinsics K = {812.5, 790.25, 320.7, 241.3, {-0.12, 0.03, 1e-3, -5e-4, 0.004}};
  c.K = K;
  double q[4] = {0.9, 0.1, -0.3, 0.2};
  hfc_rot_quat_to_matrix(q, c.R);
  c.t[0] = 0.1;
  c.t[1] = -0.2;
  c.t[2] = 3.0;
  c.X[0] = 0.3;
  c.X[1] = 0.2;
  c.X[2] = 0.5;
  double uv[2], J_Xw[6], J_Xc[6], J_K[18], J_pose[12];
  assert_int_equal(hfc_camera_project_world(&K, c.R, c.t, c.X, uv, J_Xw, J_Xc, J_K, J_pose), 0);
  double worst = 0;
  for (int which = 0; which < 3; which++) {
    c.which = which;
    int n = which == 0 ? 3 : which == 1 ? 9 : 6;
    const double *J = which == 0 ? J_Xw : which == 1 ? J_K : J_pose;
    double p0[9] = {0};
    if (which == 0) memcpy(p0, c.X, sizeof c.X);
    if (which == 1) memcpy(p0, &K.fx, 9 * sizeof(double));
    for (int j = 0; j < n; j++) {
      double p[9], a[2], b[2], h = 1e-6 * fmax(1.0, fabs(p0[j]));
      memcpy(p, p0, sizeof p);
      p[j] = p0[j] + h;
      proj_eval(&c, p, a);
      p[j] = p0[j] - h;
      proj_eval(&c, p, b);
      for (int i = 0; i < 2; i++) {
        double num = (a[i] - b[i]) / (2 * h), an = J[i * n + j];
        double rel = fabs(an - num) / fmax(1.0, fabs(an));
        worst = fmax(worst, rel);
      }
    }
  }
  printf("projection Jacobians: worst relative error %.3g\n", worst);
  HFC_ASSERT_NEAR(worst, 0, 1e-6);
}

/* Speed on the MakeHuman body (13,380 vertices, 26,756 triangles) at 512^2 and 1024^2. Prints
 * the time; asserts only the coverage (timings on a shared machine are not test criteria). */
static void test_speed_makehuman(void **state) {
  (void)state;
  const char *path = hfc_test_data_path("makehuman/mesh/base.obj");
  hfc_mesh *full, *body, *tri;
  HFC_ASSERT_OK(hfc_mesh_read(path, &full));
  HFC_ASSERT_OK(hfc_mesh_extract_group(full, "body", &body, NULL));
  HFC_ASSERT_OK(hfc_mesh_triangulate(body, &tri));
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(tri, lo, hi));
  hfc_raster_mesh m;
  HFC_ASSERT_FAILS_WITH(hfc_raster_mesh_from_mesh(body, "base.obj", &m),
                        "base.obj: face 0 has 4 corners");
  HFC_ASSERT_OK(hfc_raster_mesh_from_mesh(tri, "base.obj", &m));
  assert_true(m.positions == tri->positions && m.triangles == tri->face_vertices);
  float *nrm = malloc(3 * tri->n_vertices * sizeof(float));
  HFC_ASSERT_OK(hfc_raster_vertex_normals(&m, nrm));
  m.normals = nrm;
  double height = hi[1] - lo[1];
  int threads0 = hfc_threads_get();
  for (int run = 0; run < 4; run++) {
    int size = run % 2 ? 1024 : 512;
    hfc_threads_set(run < 2 ? 1 : threads0);
    hfc_raster *r;
    HFC_ASSERT_OK(hfc_raster_create(size, size, &r));
    /* camera looking at the body from the front (+z), body filling ~90% of the height; image
     * y points down, so flip y and z (a rotation by pi about x) */
    hfc_raster_camera c = identity_cam(0, size / 2.0, size / 2.0);
    c.R[4] = -1;
    c.R[8] = -1;
    double cy = 0.5 * (lo[1] + hi[1]), cz = 0.5 * (lo[2] + hi[2]), dist = 3 * height;
    c.t[0] = -0.5 * (lo[0] + hi[0]);
    c.t[1] = cy;
    c.t[2] = cz + dist;
    c.fx = c.fy = 0.9 * size * dist / height;
    HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "body")); /* warm-up: buffers grow once */
    const int reps = 5;
    double t0 = omp_get_wtime();
    for (int k = 0; k < reps; k++) HFC_ASSERT_OK(hfc_raster_draw(r, &m, &c, "body"));
    double ms = (omp_get_wtime() - t0) * 1000 / reps;
    long n_cov = 0;
    const int32_t *ids = hfc_raster_triangle_ids(r);
    for (size_t p = 0; p < (size_t)size * size; p++) n_cov += ids[p] >= 0;
    printf("speed: %zu vertices, %zu triangles, %dx%d: %.2f ms per draw (%d threads), %ld px\n",
           m.n_vertices, m.n_triangles, size, size, ms, hfc_threads_get(), n_cov);
    assert_true(n_cov > (long)size * size / 20);
    hfc_raster_free(r);
  }
  hfc_threads_set(threads0);
  free(nrm);
  hfc_mesh_free(tri);
  hfc_mesh_free(body);
  hfc_mesh_free(full);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_quad_exact),     cmocka_unit_test(test_sphere_coverage),
      cmocka_unit_test(test_fill_rule),      cmocka_unit_test(test_near_clip),
      cmocka_unit_test(test_visibility),     cmocka_unit_test(test_bad_input),
      cmocka_unit_test(test_texture),        cmocka_unit_test(test_render_aa),
      cmocka_unit_test(test_projection_jacobians), cmocka_unit_test(test_speed_makehuman),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
