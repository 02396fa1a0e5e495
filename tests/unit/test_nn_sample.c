/* Unit tests of nn/hfc_nn_sample: exact values on a ramp (inside, on the last row / column,
 * half outside, outside), and finite-difference checks of the gradients to features, points and
 * visibility, including points exactly on pixel borders. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_sample.h"

enum { NB = 2, C = 3, H = 5, W = 6 };

static void test_values(void **state) {
  (void)state;
  /* Channel 0: F = x + 10 y (bilinear reproduces it exactly inside the map). */
  float feat[1 * 1 * H * W];
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) feat[y * W + x] = (float)(x + 10 * y);
  const float pts[][2] = {{1.25f, 2.5f}, {0, 0}, {W - 1, H - 1}, {W - 1, 1.5f}, {W - 0.5f, 2},
                          {-0.25f, 3},   {-1, 2}, {W, 2},         {2, -1.5f},    {NAN, 1},
                          {1e30f, 2},    {2, H - 0.75f}};
  const double want[] = {26.25, 0, W - 1 + 10 * (H - 1), W - 1 + 15, 0.5 * (W - 1 + 20), 0.75 * 30,
                         0,     0, 0, 0, 0, 0.75 * (2 + 10 * (H - 1))};
  int np = (int)(sizeof pts / sizeof pts[0]);
  float out[16];
  hfc_nn_sample_shape s = {1, 1, H, W, np};
  HFC_ASSERT_OK(hfc_nn_sample_forward(&s, feat, &pts[0][0], NULL, out));
  for (int i = 0; i < np; i++) HFC_ASSERT_NEAR(out[i], want[i], 1e-5);
  /* Visibility: occluded points take the map mean (x mean 2.5, y mean 2: 22.5). */
  float vis[16];
  for (int i = 0; i < np; i++) vis[i] = (float)(i % 2);
  HFC_ASSERT_OK(hfc_nn_sample_forward(&s, feat, &pts[0][0], vis, out));
  for (int i = 0; i < np; i++) HFC_ASSERT_NEAR(out[i], i % 2 ? want[i] : 22.5, 1e-5);
  hfc_nn_sample_shape bad = {1, 0, H, W, 1};
  HFC_ASSERT_FAILS_WITH(hfc_nn_sample_forward(&bad, feat, &pts[0][0], NULL, out), "must be positive");
}

/* L = sum r * out, in double. */
static double loss(const hfc_nn_sample_shape *s, const float *feat, const float *pts,
                   const float *vis, const float *r) {
  size_t n = (size_t)s->n * s->n_points * s->c;
  float *out = malloc(n * sizeof *out);
  HFC_ASSERT_OK(hfc_nn_sample_forward(s, feat, pts, vis, out));
  double l = 0;
  for (size_t i = 0; i < n; i++) l += (double)r[i] * out[i];
  free(out);
  return l;
}

static double g_max_rel;
static void check_grad(double analytic, double numeric, const char *what, int idx) {
  double err = fabs(analytic - numeric), scale = fmax(1.0, fabs(numeric));
  g_max_rel = fmax(g_max_rel, err / scale);
  if (err > 1e-3 * scale) fail_msg("%s[%d]: analytic %.7g numeric %.7g", what, idx, analytic, numeric);
}

static void gradcheck(int with_vis) {
  /* Points: random interior, integer (pixel centres and borders), last row / column, half
   * outside, fully outside. */
  const float fixed[][2] = {{2, 3},         {0, 0},       {W - 1, H - 1}, {W - 1, 2.3f},
                            {1.7f, H - 1},  {-0.4f, 1.2f}, {W - 0.3f, 3.6f}, {2.2f, -0.6f},
                            {3.3f, H - 0.2f}, {-2, 2},    {W + 1, 1},      {0, 2.5f},
                            {4, 1.5f},      {2.5f, 0}};
  const int nf = (int)(sizeof fixed / sizeof fixed[0]);
  const int np = nf + 6;
  hfc_nn_sample_shape s = {NB, C, H, W, np};
  size_t nfeat = NB * C * H * W, npts = (size_t)NB * np * 2, nout = (size_t)NB * np * C;
  float *feat = malloc(nfeat * 4), *pts = malloc(npts * 4), *r = malloc(nout * 4);
  float *vis = malloc((size_t)NB * np * 4);
  float *dfeat = calloc(nfeat, 4), *dpts = calloc(npts, 4), *dvis = calloc((size_t)NB * np, 4);
  hfc_test_rng rng = {with_vis ? 5 : 3};
  for (size_t i = 0; i < nfeat; i++) feat[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  for (size_t i = 0; i < nout; i++) r[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  for (int b = 0; b < NB; b++)
    for (int p = 0; p < np; p++) {
      float *q = pts + 2 * ((size_t)b * np + p);
      if (p < nf) {
        q[0] = fixed[p][0];
        q[1] = fixed[p][1];
      } else { /* keep away from cell borders so a central difference stays in one cell */
        q[0] = (float)(floor(hfc_test_rng_uniform(&rng) * (W - 1)) + 0.1 + 0.8 * hfc_test_rng_uniform(&rng));
        q[1] = (float)(floor(hfc_test_rng_uniform(&rng) * (H - 1)) + 0.1 + 0.8 * hfc_test_rng_uniform(&rng));
      }
      vis[b * np + p] = with_vis ? (p % 3 == 0 ? 0.0f : p % 3 == 1 ? 1.0f : 0.3f) : 1.0f;
    }
  const float *v = with_vis ? vis : NULL;
  HFC_ASSERT_OK(hfc_nn_sample_backward(&s, feat, pts, v, r, dfeat, dpts, with_vis ? dvis : NULL));
  g_max_rel = 0;
  const float h = 1e-2f;
  for (size_t i = 0; i < nfeat; i++) {
    float keep = feat[i];
    feat[i] = keep + h;
    double lp = loss(&s, feat, pts, v, r);
    feat[i] = keep - h;
    double lm = loss(&s, feat, pts, v, r);
    feat[i] = keep;
    check_grad(dfeat[i], (lp - lm) / (2 * h), "d_feat", (int)i);
  }
  for (size_t i = 0; i < npts; i++) {
    float keep = pts[i];
    int on_integer = keep == floorf(keep);
    /* At integer coordinates the gradient is the right-hand one (that of floor's cell). */
    pts[i] = keep + h;
    double lp = loss(&s, feat, pts, v, r);
    pts[i] = on_integer ? keep : keep - h;
    double lm = loss(&s, feat, pts, v, r);
    pts[i] = keep;
    check_grad(dpts[i], (lp - lm) / (on_integer ? h : 2 * h), "d_pts", (int)i);
  }
  if (with_vis)
    for (int i = 0; i < NB * np; i++) {
      float keep = vis[i];
      vis[i] = keep + h;
      double lp = loss(&s, feat, pts, v, r);
      vis[i] = keep - h;
      double lm = loss(&s, feat, pts, v, r);
      vis[i] = keep;
      check_grad(dvis[i], (lp - lm) / (2 * h), "d_vis", i);
    }
  /* Fully outside points get zero point gradient. */
  for (int b = 0; b < NB; b++) {
    HFC_ASSERT_NEAR(dpts[2 * (b * np + 9)], 0, 0);
    HFC_ASSERT_NEAR(dpts[2 * (b * np + 10) + 1], 0, 0);
  }
  /* Backward accumulates: a second call doubles. */
  float d0 = dfeat[7];
  HFC_ASSERT_OK(hfc_nn_sample_backward(&s, feat, pts, v, r, dfeat, NULL, NULL));
  HFC_ASSERT_NEAR(dfeat[7], 2 * d0, 1e-6);
  print_message("sampling%s: max relative gradient error %.3g (float, h = 1e-2)\n",
                with_vis ? " with visibility" : "", g_max_rel);
  free(feat);
  free(pts);
  free(r);
  free(vis);
  free(dfeat);
  free(dpts);
  free(dvis);
}

static void test_gradcheck(void **state) {
  (void)state;
  gradcheck(0);
}
static void test_gradcheck_visibility(void **state) {
  (void)state;
  gradcheck(1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_values),
      cmocka_unit_test(test_gradcheck),
      cmocka_unit_test(test_gradcheck_visibility),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
