/* Learning works (issue 8, acceptance criterion 3): with fixed seeds, training through the nn
 * core's public API reaches a documented validation loss within a documented number of steps.
 *
 * - blobs: a ResNet-18 of width 8 sees 32x32 images with 3 channels, channel k holding one
 *   Gaussian blob (sigma 2 px) at a random position; it regresses the 6 coordinates, scaled to
 *   [-1, 1]. MSE; predicting the mean scores about 0.19.
 * - displacement: a U-Net (depth 2, base 8, batch norm) sees a 1-channel 32x32 image, a sum of
 *   random Gaussian blobs, and predicts a 2-channel per-pixel displacement field, a smooth
 *   function of the image: d = 4 (dI/dx, dI/dy) (I's central differences, the flow that moves
 *   intensity down its gradient). MSE; predicting 0 scores the field's mean square (0.024).
 *
 * Training data are drawn fresh each step from a seeded generator; the validation set is fixed
 * and disjoint (another seed) and is scored in eval mode (batch norm running statistics).
 * Adam, lr 2e-3. The thresholds and step counts are in docs/parts/nn-bench.md with the measured
 * values. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nn/hfc_nn_build.h"
#include "nn/hfc_nn_loss.h"
#include "nn/hfc_nn_net.h"
#include "nn/hfc_nn_optim.h"

#define S 32 /* image side */

typedef struct trainer {
  hfc_nn_net *net;
  hfc_nn_optim *opt;
  hfc_nn_optim_param *op;
} trainer;

static void trainer_make(trainer *t, hfc_nn_net *net, double lr) {
  t->net = net;
  hfc_nn_net_init_default(net, 11);
  int np = hfc_nn_net_n_params(net), k = 0;
  t->op = calloc((size_t)np, sizeof *t->op);
  assert_non_null(t->op);
  for (int i = 0; i < np; i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (p->trainable) t->op[k++] = hfc_nn_optim_param_make(p->name, p->value, p->grad, p->numel);
  }
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_ADAM);
  o.lr = lr;
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, t->op, (size_t)k, &t->opt));
}

static void trainer_free(trainer *t) {
  hfc_nn_optim_free(t->opt);
  free(t->op);
  hfc_nn_net_free(t->net);
}

/* One Adam step on (x, target); returns the training loss. */
static float train_step(trainer *t, const hfc_nn_tensor *x, const float *target, float *dy) {
  const hfc_nn_tensor *y = NULL;
  float loss = 0.0f;
  hfc_nn_net_zero_grad(t->net);
  HFC_ASSERT_OK(hfc_nn_net_forward(t->net, x, 1, &y));
  HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, target, y->numel, 1.0f, &loss, dy));
  HFC_ASSERT_OK(hfc_nn_net_backward(t->net, dy));
  HFC_ASSERT_OK(hfc_nn_optim_step(t->opt, hfc_nn_optim_get_opts(t->opt)->lr));
  return loss;
}

static float eval_loss(trainer *t, const hfc_nn_tensor *x, const float *target) {
  const hfc_nn_tensor *y = NULL;
  float loss = 0.0f;
  HFC_ASSERT_OK(hfc_nn_net_forward(t->net, x, 0, &y));
  HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, target, y->numel, 1.0f, &loss, NULL));
  return loss;
}

static void add_blob(float *img, double cx, double cy, double sigma, double amp) {
  for (int y = 0; y < S; y++)
    for (int x = 0; x < S; x++) {
      double dx = x - cx, dy = y - cy;
      img[y * S + x] += (float)(amp * exp(-(dx * dx + dy * dy) / (2.0 * sigma * sigma)));
    }
}

/* ---- blob positions with a ResNet ---- */

#define BLOBS 3

static void blob_batch(hfc_test_rng *r, int n, float *x, float *target) {
  memset(x, 0, sizeof(float) * (size_t)n * BLOBS * S * S);
  for (int i = 0; i < n; i++)
    for (int k = 0; k < BLOBS; k++) {
      double cx = 4.0 + 24.0 * hfc_test_rng_uniform(r), cy = 4.0 + 24.0 * hfc_test_rng_uniform(r);
      add_blob(x + ((size_t)i * BLOBS + k) * S * S, cx, cy, 2.0, 1.0);
      target[(i * BLOBS + k) * 2 + 0] = (float)((cx - 15.5) / 16.0);
      target[(i * BLOBS + k) * 2 + 1] = (float)((cy - 15.5) / 16.0);
    }
}

static void test_resnet_blobs(void **state) {
  (void)state;
  enum { BATCH = 16, VAL = 64, STEPS = 600 };
  hfc_nn_resnet_opts o = hfc_nn_resnet_defaults(18);
  o.width = 8;
  o.in_channels = BLOBS;
  o.n_outputs = 2 * BLOBS;
  o.input_h = o.input_w = S;
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &net));
  trainer t;
  trainer_make(&t, net, 2e-3);

  int shape_t[4] = {BATCH, BLOBS, S, S}, shape_v[4] = {VAL, BLOBS, S, S};
  hfc_nn_tensor xt = {0}, xv = {0};
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xt, 4, shape_t));
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xv, 4, shape_v));
  float *tt = calloc(BATCH * 2 * BLOBS, sizeof(float)), *tv = calloc(VAL * 2 * BLOBS, sizeof(float));
  float *dy = calloc(BATCH * 2 * BLOBS, sizeof(float));
  assert_true(tt && tv && dy);
  hfc_test_rng rv = {0x5EED0001u}, rt = {0x5EED0002u};
  blob_batch(&rv, VAL, xv.data, tv);

  float first_val = eval_loss(&t, &xv, tv), val = first_val;
  fprintf(stderr, "blobs: before training validation MSE %.5f\n", first_val);
  for (int step = 1; step <= STEPS; step++) {
    blob_batch(&rt, BATCH, xt.data, tt);
    train_step(&t, &xt, tt, dy);
    if (step % 100 == 0) {
      val = eval_loss(&t, &xv, tv);
      fprintf(stderr, "blobs: step %d validation MSE %.5f\n", step, val);
    }
  }
  /* Documented bound: below 0.03 (a sixth of the mean predictor's 0.19) after 600 steps;
   * measured 0.013 with 1 thread (docs/parts/nn-bench.md). */
  assert_true(first_val > 0.1f);
  assert_true(val < 0.03f);
  hfc_nn_tensor_free(&xt);
  hfc_nn_tensor_free(&xv);
  free(tt);
  free(tv);
  free(dy);
  trainer_free(&t);
}

/* ---- displacement field with a U-Net ---- */

static void disp_batch(hfc_test_rng *r, int n, float *x, float *target) {
  memset(x, 0, sizeof(float) * (size_t)n * S * S);
  for (int i = 0; i < n; i++) {
    float *img = x + (size_t)i * S * S;
    for (int k = 0; k < 4; k++) {
      double cx = 32.0 * hfc_test_rng_uniform(r), cy = 32.0 * hfc_test_rng_uniform(r);
      double sigma = 2.5 + 2.5 * hfc_test_rng_uniform(r), amp = 2.0 * hfc_test_rng_uniform(r) - 1;
      add_blob(img, cx, cy, sigma, amp);
    }
    float *dx = target + (size_t)i * 2 * S * S, *dyv = dx + S * S;
    for (int y = 0; y < S; y++)
      for (int xx = 0; xx < S; xx++) {
        /* Central differences, one-sided at the border. */
        int x0 = xx > 0 ? xx - 1 : xx, x1 = xx < S - 1 ? xx + 1 : xx;
        int y0 = y > 0 ? y - 1 : y, y1 = y < S - 1 ? y + 1 : y;
        dx[y * S + xx] = 4.0f * (img[y * S + x1] - img[y * S + x0]) / (float)(x1 - x0);
        dyv[y * S + xx] = 4.0f * (img[y1 * S + xx] - img[y0 * S + xx]) / (float)(y1 - y0);
      }
  }
}

static void test_unet_displacement(void **state) {
  (void)state;
  enum { BATCH = 8, VAL = 16, STEPS = 300 };
  hfc_nn_unet_opts o = hfc_nn_unet_defaults();
  o.depth = 2;
  o.base = 8;
  o.in_channels = 1;
  o.out_channels = 2;
  o.input_h = o.input_w = S;
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_unet_build(&o, &net));
  trainer t;
  trainer_make(&t, net, 2e-3);
  int shape_t[4] = {BATCH, 1, S, S}, shape_v[4] = {VAL, 1, S, S};
  hfc_nn_tensor xt = {0}, xv = {0};
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xt, 4, shape_t));
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xv, 4, shape_v));
  float *tt = calloc(BATCH * 2 * S * S, sizeof(float)), *tv = calloc(VAL * 2 * S * S, sizeof(float));
  float *dy = calloc(BATCH * 2 * S * S, sizeof(float));
  assert_true(tt && tv && dy);
  hfc_test_rng rv = {0xD15B0001u}, rt = {0xD15B0002u};
  disp_batch(&rv, VAL, xv.data, tv);
  double ms = 0.0; /* the score of predicting 0 */
  for (int i = 0; i < VAL * 2 * S * S; i++) ms += (double)tv[i] * tv[i];
  ms /= VAL * 2 * S * S;

  float val = 0.0f;
  for (int step = 1; step <= STEPS; step++) {
    disp_batch(&rt, BATCH, xt.data, tt);
    train_step(&t, &xt, tt, dy);
    if (step % 50 == 0) {
      val = eval_loss(&t, &xv, tv);
      fprintf(stderr, "displacement: step %d validation MSE %.5f (zero field %.5f)\n", step, val,
              ms);
    }
  }
  /* Documented bound: below a tenth of the zero field's score after 300 steps; measured
   * 0.0013 against 0.0244 (docs/parts/nn-bench.md). */
  assert_true(ms > 0.01);
  assert_true(val < 0.1 * ms);
  hfc_nn_tensor_free(&xt);
  hfc_nn_tensor_free(&xv);
  free(tt);
  free(tv);
  free(dy);
  trainer_free(&t);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_resnet_blobs),
      cmocka_unit_test(test_unet_displacement),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
