/* Unit tests of nn/hfc_nn_conv: shape checks and the im2col + CBLAS reference backend against a
 * naive direct convolution (forward, data gradient, weight and bias gradients), over stride,
 * padding, dilation and group edge cases. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_conv.h"

static float *rand_buf(hfc_test_rng *r, size_t n) {
  float *p = malloc(n * sizeof *p);
  for (size_t i = 0; i < n; i++) p[i] = (float)(2.0 * hfc_test_rng_uniform(r) - 1.0);
  return p;
}

/* Direct definitions in double: y[n][o][oy][ox] = b[o] + sum w x; dx and dw by the chain rule. */
static void naive(const hfc_nn_conv2d_shape *s, const float *x, const float *w, const float *b,
                  const float *dy, double *y, double *dx, double *dw, double *db) {
  int cin_g = s->c_in / s->groups, cout_g = s->c_out / s->groups;
  size_t ny = (size_t)s->n * s->c_out * s->h_out * s->w_out;
  memset(dx, 0, sizeof(double) * (size_t)s->n * s->c_in * s->h_in * s->w_in);
  memset(dw, 0, sizeof(double) * (size_t)s->c_out * cin_g * s->k_h * s->k_w);
  memset(db, 0, sizeof(double) * (size_t)s->c_out);
  for (size_t i = 0; i < ny; i++) y[i] = 0.0;
  for (int n = 0; n < s->n; n++)
    for (int o = 0; o < s->c_out; o++) {
      int g = o / cout_g;
      for (int oy = 0; oy < s->h_out; oy++)
        for (int ox = 0; ox < s->w_out; ox++) {
          size_t yi = (((size_t)n * s->c_out + o) * s->h_out + oy) * s->w_out + ox;
          double acc = b ? b[o] : 0.0;
          double g_y = dy[yi];
          db[o] += g_y;
          for (int c = 0; c < cin_g; c++)
            for (int i = 0; i < s->k_h; i++)
              for (int j = 0; j < s->k_w; j++) {
                int iy = oy * s->stride_h - s->pad_h + i * s->dil_h;
                int ix = ox * s->stride_w - s->pad_w + j * s->dil_w;
                if (iy < 0 || iy >= s->h_in || ix < 0 || ix >= s->w_in) continue;
                size_t xi = (((size_t)n * s->c_in + g * cin_g + c) * s->h_in + iy) * s->w_in + ix;
                size_t wi = (((size_t)o * cin_g + c) * s->k_h + i) * s->k_w + j;
                acc += (double)w[wi] * x[xi];
                dx[xi] += (double)w[wi] * g_y;
                dw[wi] += (double)x[xi] * g_y;
              }
          y[yi] = acc;
        }
    }
}

/* max |a - b| / max(1, max |b|): relative to the output's scale. */
static double rel_err(const float *a, const double *b, size_t n) {
  double m = 0.0, s = 1.0;
  for (size_t i = 0; i < n; i++) {
    double d = fabs((double)a[i] - b[i]);
    if (d > m) m = d;
    if (fabs(b[i]) > s) s = fabs(b[i]);
  }
  return m / s;
}

static double check_shape(const hfc_nn_conv_backend *be, hfc_nn_conv2d_shape s, int with_bias,
                          unsigned seed) {
  HFC_ASSERT_OK(hfc_nn_conv2d_shape_check(&s));
  hfc_test_rng r = {seed * 7919ULL + 1};
  size_t nx = (size_t)s.n * s.c_in * s.h_in * s.w_in;
  size_t nw = (size_t)s.c_out * (s.c_in / s.groups) * s.k_h * s.k_w;
  size_t ny = (size_t)s.n * s.c_out * s.h_out * s.w_out;
  float *x = rand_buf(&r, nx), *w = rand_buf(&r, nw), *b = rand_buf(&r, (size_t)s.c_out);
  float *dy = rand_buf(&r, ny);
  float *y = malloc(ny * sizeof *y), *dx = malloc(nx * sizeof *dx), *dw = malloc(nw * sizeof *dw);
  float *db = malloc((size_t)s.c_out * sizeof *db);
  double *ry = malloc(ny * sizeof *ry), *rdx = malloc(nx * sizeof *rdx);
  double *rdw = malloc(nw * sizeof *rdw), *rdb = malloc((size_t)s.c_out * sizeof *rdb);
  hfc_nn_conv_plan *p = NULL;
  HFC_ASSERT_OK(be->plan_create(&s, 0, &p));
  HFC_ASSERT_OK(be->forward(p, x, w, with_bias ? b : NULL, y));
  HFC_ASSERT_OK(be->backward_data(p, dy, w, dx));
  HFC_ASSERT_OK(be->backward_weights(p, x, dy, dw, with_bias ? db : NULL));
  naive(&s, x, w, with_bias ? b : NULL, dy, ry, rdx, rdw, rdb);
  double e = rel_err(y, ry, ny);
  double e2 = rel_err(dx, rdx, nx);
  double e3 = rel_err(dw, rdw, nw);
  if (e2 > e) e = e2;
  if (e3 > e) e = e3;
  if (with_bias) {
    double e4 = rel_err(db, rdb, (size_t)s.c_out);
    if (e4 > e) e = e4;
  }
  be->plan_free(p);
  free(x), free(w), free(b), free(dy), free(y), free(dx), free(dw), free(db);
  free(ry), free(rdx), free(rdw), free(rdb);
  return e;
}

static hfc_nn_conv2d_shape mk(int n, int ci, int h, int w, int co, int kh, int kw, int sh, int sw,
                              int ph, int pw, int dh, int dw, int g) {
  hfc_nn_conv2d_shape s = {n, ci, h, w, co, kh, kw, sh, sw, ph, pw, dh, dw, g, 0, 0};
  return s;
}

static void test_ref_matches_naive(void **state) {
  (void)state;
  hfc_nn_conv2d_shape cases[] = {
      mk(2, 3, 6, 6, 4, 3, 3, 1, 1, 1, 1, 1, 1, 1),   /* plain 3x3 same */
      mk(2, 2, 7, 5, 3, 3, 3, 2, 2, 2, 2, 1, 1, 1),   /* stride 2, odd sizes, pad > k/2 */
      mk(1, 2, 9, 8, 2, 3, 2, 1, 2, 1, 0, 2, 3, 1),   /* dilation, non-square kernel */
      mk(2, 4, 5, 5, 4, 3, 3, 1, 1, 1, 1, 1, 1, 4),   /* depthwise */
      mk(1, 4, 6, 4, 6, 3, 3, 2, 1, 1, 1, 1, 1, 2),   /* groups = 2 */
      mk(3, 5, 4, 3, 3, 1, 1, 1, 1, 0, 0, 1, 1, 1),   /* 1x1 direct path */
      mk(1, 4, 5, 5, 2, 1, 1, 2, 2, 0, 0, 1, 1, 2),   /* 1x1 stride 2, grouped */
      mk(1, 3, 11, 11, 8, 7, 7, 2, 2, 3, 3, 1, 1, 1), /* ResNet stem */
  };
  /* The reference, and the fast backend when this build has it, against the same definition. */
  static const char *names[] = {"ref", "dnnl"};
  for (int b = 0; b < 2; b++) {
    const hfc_nn_conv_backend *be = hfc_nn_conv_backend_find(names[b]);
    if (!be) {
      assert_int_equal(b, 1); /* ref is always there */
      continue;
    }
    double worst = 0.0;
    for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
      double e = check_shape(be, cases[i], (int)(i % 2 == 0), i);
      if (e > worst) worst = e;
      HFC_ASSERT_NEAR(e, 0.0, 1e-5);
    }
    print_message("%s conv vs naive: worst relative error %.3g\n", names[b], worst);
  }
}

static void test_shape_check(void **state) {
  (void)state;
  hfc_nn_conv2d_shape s = mk(1, 3, 7, 5, 4, 3, 3, 2, 2, 2, 2, 1, 1, 1);
  HFC_ASSERT_OK(hfc_nn_conv2d_shape_check(&s));
  assert_int_equal(s.h_out, 5); /* (7 + 4 - 2 - 1) / 2 + 1 */
  assert_int_equal(s.w_out, 4); /* (5 + 4 - 2 - 1) / 2 + 1 */
  s = mk(1, 3, 7, 5, 4, 3, 3, 1, 1, 0, 0, 1, 1, 2);
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "c_in = 3 is not divisible by groups = 2");
  s = mk(1, 4, 7, 5, 3, 3, 3, 1, 1, 0, 0, 1, 1, 2);
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "c_out = 3");
  s = mk(1, 3, 2, 5, 4, 3, 3, 1, 1, 0, 0, 1, 1, 1);
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "h_in = 2");
  s = mk(1, 3, 7, 5, 4, 3, 3, 0, 1, 0, 0, 1, 1, 1);
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "stride_h");
  s = mk(1, 3, 7, 5, 4, 3, 3, 1, 1, -1, 0, 1, 1, 1);
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "pad_h");
  assert_ptr_equal(hfc_nn_conv_backend_find("ref"), &hfc_nn_conv_backend_ref);
  const hfc_nn_conv_backend *def = hfc_nn_conv_backend_default();
  assert_non_null(def);
  assert_ptr_equal(hfc_nn_conv_backend_find(def->name), def); /* dnnl when built with it */
  assert_null(hfc_nn_conv_backend_find("nope"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ref_matches_naive),
      cmocka_unit_test(test_shape_check),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
