/* Unit test of render/hfc_lightfit on a scene rendered here: a sphere with varying per-vertex
 * albedo seen by 4 cameras over 4 frames, each camera with its own known SH lighting, plus
 * Gaussian noise (sigma 0.01) and 2% outlier pixels. Asserts each camera's 27 coefficients
 * within 2% (relative L2) of the truth and the re-rendered foreground RMSE within 1.05x of the
 * RMSE of rendering with the true lighting. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "render/hfc_lightfit.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"
#include "render/hfc_sh.h"
#include "render_test_mesh.h"

enum { W = 320, H = 240, N_CAM = 4, N_FRAME = 4, N_SAMPLES = 10000 };

static void look_at(const double C[3], const double target[3], double f, hfc_raster_camera *c) {
  double z[3], x[3], y[3], up[3] = {0, 1, 0};
  double l = 0;
  for (int k = 0; k < 3; k++) z[k] = target[k] - C[k];
  l = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
  for (int k = 0; k < 3; k++) z[k] /= l;
  x[0] = z[1] * up[2] - z[2] * up[1];
  x[1] = z[2] * up[0] - z[0] * up[2];
  x[2] = z[0] * up[1] - z[1] * up[0];
  l = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  for (int k = 0; k < 3; k++) x[k] /= l;
  y[0] = z[1] * x[2] - z[2] * x[1];
  y[1] = z[2] * x[0] - z[0] * x[2];
  y[2] = z[0] * x[1] - z[1] * x[0];
  memset(c, 0, sizeof *c);
  for (int k = 0; k < 3; k++) {
    c->R[k] = x[k];
    c->R[3 + k] = y[k];
    c->R[6 + k] = z[k];
  }
  for (int i = 0; i < 3; i++)
    c->t[i] = -(c->R[3 * i] * C[0] + c->R[3 * i + 1] * C[1] + c->R[3 * i + 2] * C[2]);
  c->fx = c->fy = f;
  c->cx = W / 2.0;
  c->cy = H / 2.0;
  c->znear = HFC_RASTER_ZNEAR_DEFAULT;
}

static double gauss(hfc_test_rng *r) {
  double u = hfc_test_rng_uniform(r), v = hfc_test_rng_uniform(r);
  return sqrt(-2 * log(u + 1e-300)) * cos(2 * 3.14159265358979323846 * v);
}

static void test_lightfit_sphere(void **state) {
  (void)state;
  hfc_test_rng rng = {2024};
  const double ctr[N_FRAME][3] = {{0, 0, 0}, {0.15, -0.1, 0.05}, {-0.1, 0.12, -0.08}, {0.05, 0.2, 0.1}};
  hfc_raster_camera cams[N_CAM];
  for (int i = 0; i < N_CAM; i++) {
    double a = 2 * 3.14159265358979323846 * i / N_CAM + 0.3;
    double C[3] = {3 * sin(a), 0.8 * (i % 2 ? 1 : -1), 3 * cos(a)}, T[3] = {0, 0, 0};
    look_at(C, T, 340, &cams[i]);
  }
  double sh_true[N_CAM][27];
  for (int i = 0; i < N_CAM; i++)
    for (int c = 0; c < 3; c++) {
      sh_true[i][9 * c] = 0.85 + 0.05 * i + 0.05 * c;
      for (int k = 1; k < 9; k++) sh_true[i][9 * c + k] = (hfc_test_rng_uniform(&rng) - 0.5) * 0.3;
    }
  hfc_raster *r;
  HFC_ASSERT_OK(hfc_raster_create(W, H, &r));
  hfc_image *fg, *img[N_CAM][N_FRAME], *mask[N_CAM][N_FRAME];
  HFC_ASSERT_OK(hfc_image_create(W, H, 4, HFC_PIXEL_F32, &fg));
  test_sphere sph[N_FRAME];
  float *alb = NULL;
  for (int f = 0; f < N_FRAME; f++) {
    sph[f] = test_sphere_make(ctr[f], 0.6, 48, 96);
    if (!alb) {
      alb = malloc(3 * sph[f].n_vertices * sizeof(float));
      for (size_t v = 0; v < sph[f].n_vertices; v++) {
        const float *n = sph[f].normals + 3 * v;
        alb[3 * v] = (float)(0.55 + 0.3 * sin(5 * n[0] + 2 * n[1]));
        alb[3 * v + 1] = (float)(0.5 + 0.25 * cos(4 * n[2] - n[0]));
        alb[3 * v + 2] = (float)(0.45 + 0.3 * sin(3 * n[1] + 3 * n[2]));
      }
    }
  }
  hfc_render_albedo A = {NULL, alb, NULL, HFC_TEX_CLAMP};
  /* the observed images */
  for (int i = 0; i < N_CAM; i++)
    for (int f = 0; f < N_FRAME; f++) {
      hfc_raster_mesh m = {sph[f].n_vertices, NULL, sph[f].pos, sph[f].n_triangles,
                           sph[f].tris, sph[f].normals, NULL, NULL};
      HFC_ASSERT_OK(hfc_render_shaded(r, &m, &cams[i], &A, sh_true[i], 1, fg, "truth"));
      HFC_ASSERT_OK(hfc_image_create(W, H, 3, HFC_PIXEL_F32, &img[i][f]));
      HFC_ASSERT_OK(hfc_image_create(W, H, 1, HFC_PIXEL_U8, &mask[i][f]));
      for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
          const float *p = (const float *)hfc_image_row(fg, y) + 4 * x;
          float *o = (float *)hfc_image_row(img[i][f], y) + 3 * x;
          ((uint8_t *)hfc_image_row(mask[i][f], y))[x] = p[3] > 0.5f ? 255 : 0;
          int outlier = hfc_test_rng_uniform(&rng) < 0.02;
          for (int c = 0; c < 3; c++) {
            double v = p[3] > 0.5f ? p[c] + 0.01 * gauss(&rng) : (c == 1 ? 0.8 : 0.1);
            if (outlier) v = hfc_test_rng_uniform(&rng);
            o[c] = (float)v;
          }
        }
    }
  hfc_lightfit_opts o = hfc_lightfit_opts_default();
  double worst_coef = 0, worst_ratio = 0;
  for (int i = 0; i < N_CAM; i++) {
    hfc_lightfit *lf;
    HFC_ASSERT_OK(hfc_lightfit_create(&lf));
    for (int f = 0; f < N_FRAME; f++) {
      hfc_raster_mesh m = {sph[f].n_vertices, NULL, sph[f].pos, sph[f].n_triangles,
                           sph[f].tris, sph[f].normals, NULL, NULL};
      HFC_ASSERT_OK(hfc_raster_draw(r, &m, &cams[i], "fit"));
      hfc_lightfit_view_opts vo = {N_SAMPLES, 2, 1000 * (uint64_t)i + (uint64_t)f, 1};
      size_t added;
      HFC_ASSERT_OK(hfc_lightfit_add_view(lf, r, &m, &A, img[i][f], mask[i][f], &vo, "v", &added));
      assert_int_equal(added, N_SAMPLES);
    }
    double fit[27];
    hfc_lightfit_stats st;
    HFC_ASSERT_OK(hfc_lightfit_solve(lf, &o, "cam", fit, &st));
    double num = 0, den = 0;
    for (int k = 0; k < 27; k++) {
      num += (fit[k] - sh_true[i][k]) * (fit[k] - sh_true[i][k]);
      den += sh_true[i][k] * sh_true[i][k];
    }
    double rel = sqrt(num / den);
    /* re-render with both lightings, RMSE against the observed image on the foreground */
    double se_fit = 0, se_true = 0;
    long n_px = 0;
    for (int f = 0; f < N_FRAME; f++) {
      hfc_raster_mesh m = {sph[f].n_vertices, NULL, sph[f].pos, sph[f].n_triangles,
                           sph[f].tris, sph[f].normals, NULL, NULL};
      for (int pass = 0; pass < 2; pass++) {
        HFC_ASSERT_OK(hfc_render_shaded(r, &m, &cams[i], &A, pass ? sh_true[i] : fit, 1, fg, "re"));
        for (int y = 0; y < H; y++)
          for (int x = 0; x < W; x++) {
            const float *p = (const float *)hfc_image_row(fg, y) + 4 * x;
            const float *q = (const float *)hfc_image_row(img[i][f], y) + 3 * x;
            if (!(p[3] > 0.5f) || !((const uint8_t *)hfc_image_row(mask[i][f], y))[x]) continue;
            double e = 0;
            for (int c = 0; c < 3; c++) e += (p[c] - q[c]) * (p[c] - q[c]);
            if (pass) {
              se_true += e;
              n_px++;
            } else {
              se_fit += e;
            }
          }
      }
    }
    double ratio = sqrt(se_fit / se_true);
    printf("camera %d: %zu samples, coefficient error %.4f (relative L2), foreground RMSE fit %.5f "
           "true %.5f (ratio %.4f), robust scale %.4f\n",
           i, st.n_samples, rel, sqrt(se_fit / (3.0 * n_px)), sqrt(se_true / (3.0 * n_px)), ratio,
           st.scale[0]);
    worst_coef = fmax(worst_coef, rel);
    worst_ratio = fmax(worst_ratio, ratio);
    HFC_ASSERT_NEAR(rel, 0, 0.02);
    HFC_ASSERT_NEAR(ratio, 1.0, 0.05);
    hfc_lightfit_free(lf);
  }
  printf("lightfit: worst coefficient error %.4f, worst RMSE ratio %.4f\n", worst_coef,
         worst_ratio);
  /* too few samples, and mismatched sizes */
  hfc_lightfit *lf;
  HFC_ASSERT_OK(hfc_lightfit_create(&lf));
  double fit[27];
  HFC_ASSERT_FAILS_WITH(hfc_lightfit_solve(lf, &o, "cam9", fit, NULL), "cam9: 0 usable");
  hfc_image *small;
  HFC_ASSERT_OK(hfc_image_create(W - 1, H, 1, HFC_PIXEL_U8, &small));
  hfc_raster_mesh m = {sph[0].n_vertices, NULL, sph[0].pos, sph[0].n_triangles, sph[0].tris,
                       sph[0].normals, NULL, NULL};
  hfc_lightfit_view_opts vo = {100, 2, 1, 1};
  HFC_ASSERT_FAILS_WITH(hfc_lightfit_add_view(lf, r, &m, &A, img[0][0], small, &vo, "m.png", NULL),
                        "m.png: mask is 319x240");
  hfc_image_free(small);
  hfc_lightfit_free(lf);
  for (int i = 0; i < N_CAM; i++)
    for (int f = 0; f < N_FRAME; f++) {
      hfc_image_free(img[i][f]);
      hfc_image_free(mask[i][f]);
    }
  for (int f = 0; f < N_FRAME; f++) test_sphere_free(&sph[f]);
  free(alb);
  hfc_image_free(fg);
  hfc_raster_free(r);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_lightfit_sphere)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
