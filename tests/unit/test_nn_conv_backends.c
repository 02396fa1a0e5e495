/* Every convolution backend of this build against a naive double-precision convolution:
 * forward, data gradient, weight and bias gradients, over stride / padding / dilation / group
 * edge cases. The tests that compare backends with each other live with the layers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hfc_test.h"
#include "nn/hfc_nn_conv.h"

/* y[n][o][i][j] = b[o] + sum_{c in group, a, e} w[o][c][a][e] x[n][g*cpg + c][i*s - p + a*d][...]
 * and the two gradients, all in double. */
static void naive(const hfc_nn_conv2d_shape *s, const float *x, const float *w, const float *b,
                  const float *dy, double *y, double *dx, double *dw, double *db) {
  int cig = s->c_in / s->groups, cog = s->c_out / s->groups;
  size_t nx = (size_t)s->n * s->c_in * s->h_in * s->w_in;
  size_t nw = (size_t)s->c_out * cig * s->k_h * s->k_w;
  size_t ny = (size_t)s->n * s->c_out * s->h_out * s->w_out;
  memset(dx, 0, nx * sizeof *dx);
  memset(dw, 0, nw * sizeof *dw);
  memset(db, 0, (size_t)s->c_out * sizeof *db);
  for (size_t k = 0; k < ny; k++) y[k] = 0.0;
  for (int n = 0; n < s->n; n++)
    for (int o = 0; o < s->c_out; o++) {
      int g = o / cog;
      for (int i = 0; i < s->h_out; i++)
        for (int j = 0; j < s->w_out; j++) {
          size_t yi = (((size_t)n * s->c_out + o) * s->h_out + i) * s->w_out + j;
          double acc = b ? b[o] : 0.0;
          double gy = dy[yi];
          db[o] += gy;
          for (int c = 0; c < cig; c++)
            for (int a = 0; a < s->k_h; a++)
              for (int e = 0; e < s->k_w; e++) {
                int r = i * s->stride_h - s->pad_h + a * s->dil_h;
                int q = j * s->stride_w - s->pad_w + e * s->dil_w;
                if (r < 0 || r >= s->h_in || q < 0 || q >= s->w_in) continue;
                int ci = g * cig + c;
                size_t xi = (((size_t)n * s->c_in + ci) * s->h_in + r) * s->w_in + q;
                size_t wi = (((size_t)o * cig + c) * s->k_h + a) * s->k_w + e;
                acc += (double)w[wi] * x[xi];
                dx[xi] += (double)w[wi] * gy;
                dw[wi] += (double)x[xi] * gy;
              }
          y[yi] = acc;
        }
    }
}

/* max |a - ref| / max(max |ref|, 1e-12) */
static double rel_err(const float *a, const double *ref, size_t n) {
  double m = 0.0, r = 0.0;
  for (size_t k = 0; k < n; k++) {
    double d = fabs((double)a[k] - ref[k]);
    if (d > m) m = d;
    if (fabs(ref[k]) > r) r = fabs(ref[k]);
  }
  return m / (r > 1e-12 ? r : 1e-12);
}

typedef struct { int n, ci, h, w, co, kh, kw, sh, sw, ph, pw, dh, dw, g; } conv_case;

static const conv_case CASES[] = {
    {2, 3, 9, 7, 4, 3, 3, 1, 1, 1, 1, 1, 1, 1},    /* plain 3x3 same */
    {1, 4, 11, 10, 6, 3, 3, 2, 2, 1, 1, 1, 1, 1},  /* stride 2, odd sizes */
    {2, 3, 16, 16, 8, 7, 7, 2, 2, 3, 3, 1, 1, 1},  /* ResNet stem */
    {1, 8, 8, 8, 8, 3, 3, 1, 1, 1, 1, 1, 1, 8},    /* depthwise */
    {1, 6, 10, 9, 4, 3, 2, 1, 2, 2, 0, 2, 1, 2},   /* groups 2, dilation, asymmetric */
    {3, 5, 6, 6, 7, 1, 1, 1, 1, 0, 0, 1, 1, 1},    /* 1x1 */
    {1, 2, 5, 5, 3, 3, 3, 3, 3, 2, 2, 1, 1, 1},    /* padding > kernel/2, stride 3 */
    {2, 16, 12, 12, 32, 3, 3, 1, 1, 1, 1, 1, 1, 1} /* wider */
};

static void check_backend(const hfc_nn_conv_backend *be) {
  for (size_t t = 0; t < sizeof CASES / sizeof CASES[0]; t++) {
    const conv_case *c = &CASES[t];
    hfc_nn_conv2d_shape s = {c->n, c->ci, c->h, c->w, c->co, c->kh, c->kw, c->sh, c->sw,
                             c->ph, c->pw, c->dh, c->dw, c->g, 0, 0};
    HFC_ASSERT_OK(hfc_nn_conv2d_shape_check(&s));
    size_t nx = (size_t)s.n * s.c_in * s.h_in * s.w_in;
    size_t nw = (size_t)s.c_out * (s.c_in / s.groups) * s.k_h * s.k_w;
    size_t ny = (size_t)s.n * s.c_out * s.h_out * s.w_out;
    float *x = malloc(nx * 4), *w = malloc(nw * 4), *b = malloc((size_t)s.c_out * 4);
    float *dy = malloc(ny * 4), *y = malloc(ny * 4), *dx = malloc(nx * 4), *dw = malloc(nw * 4);
    float *db = malloc((size_t)s.c_out * 4);
    double *ry = malloc(ny * 8), *rdx = malloc(nx * 8), *rdw = malloc(nw * 8);
    double *rdb = malloc((size_t)s.c_out * 8);
    hfc_test_rng seed = {1234 + t};
    for (size_t k = 0; k < nx; k++) x[k] = (float)(hfc_test_rng_uniform(&seed) * 2 - 1);
    for (size_t k = 0; k < nw; k++) w[k] = (float)(hfc_test_rng_uniform(&seed) * 2 - 1);
    for (int k = 0; k < s.c_out; k++) b[k] = (float)(hfc_test_rng_uniform(&seed) * 2 - 1);
    for (size_t k = 0; k < ny; k++) dy[k] = (float)(hfc_test_rng_uniform(&seed) * 2 - 1);
    naive(&s, x, w, b, dy, ry, rdx, rdw, rdb);

    hfc_nn_conv_plan *p = NULL;
    HFC_ASSERT_OK(be->plan_create(&s, 0, &p));
    /* Twice, so that state left from the first call cannot hide. */
    for (int rep = 0; rep < 2; rep++) {
      HFC_ASSERT_OK(be->forward(p, x, w, b, y));
      HFC_ASSERT_OK(be->backward_data(p, dy, w, dx));
      HFC_ASSERT_OK(be->backward_weights(p, x, dy, dw, db));
    }
    double e_y = rel_err(y, ry, ny), e_dx = rel_err(dx, rdx, nx), e_dw = rel_err(dw, rdw, nw);
    double e_db = rel_err(db, rdb, (size_t)s.c_out);
    printf("%s case %zu: fwd %.2e  dx %.2e  dw %.2e  db %.2e\n", be->name, t, e_y, e_dx, e_dw,
           e_db);
    assert_true(e_y < 1e-5);
    assert_true(e_dx < 1e-5);
    assert_true(e_dw < 1e-5);
    assert_true(e_db < 1e-5);
    /* Without a bias the output is the biased one minus the bias. */
    HFC_ASSERT_OK(be->forward(p, x, w, NULL, y));
    for (size_t k = 0; k < ny; k++) {
      int o = (int)((k / ((size_t)s.h_out * s.w_out)) % (size_t)s.c_out);
      HFC_ASSERT_NEAR(y[k], ry[k] - b[o], 1e-4);
    }
    HFC_ASSERT_OK(be->backward_weights(p, x, dy, dw, NULL));
    assert_true(rel_err(dw, rdw, nw) < 1e-5);
    be->plan_free(p);
    free(x), free(w), free(b), free(dy), free(y), free(dx), free(dw), free(db);
    free(ry), free(rdx), free(rdw), free(rdb);
  }
}

static void test_backends_match_naive(void **state) {
  (void)state;
  const char *names[] = {"ref", "dnnl"};
  int n_run = 0;
  for (int k = 0; k < 2; k++) {
    const hfc_nn_conv_backend *be = hfc_nn_conv_backend_find(names[k]);
    if (!be) {
      printf("backend %s: not in this build\n", names[k]);
      continue;
    }
    check_backend(be);
    n_run++;
  }
  assert_true(n_run >= 1);
}

static void test_shape_check_rejects(void **state) {
  (void)state;
  hfc_nn_conv2d_shape s = {1, 3, 4, 4, 6, 3, 3, 1, 1, 0, 0, 1, 1, 2, 0, 0};
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&s), "groups");
  hfc_nn_conv2d_shape e = {1, 3, 2, 2, 6, 5, 5, 1, 1, 0, 0, 1, 1, 1, 0, 0};
  HFC_ASSERT_FAILS_WITH(hfc_nn_conv2d_shape_check(&e), "smaller than the dilated kernel");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_backends_match_naive),
      cmocka_unit_test(test_shape_check_rejects),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
