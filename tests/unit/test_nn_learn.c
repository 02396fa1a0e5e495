/* Learning tests (issue 8, acceptance criterion 3), fixed seeds:
 * - a small ResNet-18 (width 8) regresses the 2D centres of three Gaussian blobs rendered one per
 *   channel into 32x32 images;
 * - a U-Net (depth 2, base 8) predicts, per pixel, the displacement from the pixel to the centre
 *   of a blob in a 16x16 image (a 2-channel map).
 * Both train with Adam (nn/hfc_nn_optim.h) and must reach the
 * validation loss documented in docs/parts/nn.md within the documented number of steps, stated
 * relative to the baseline of predicting the mean target (the target variance). */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_threads.h"
#include "nn/hfc_nn_build.h"
#include "nn/hfc_nn_loss.h"
#include "nn/hfc_nn_net.h"
#include "nn/hfc_nn_optim.h"

/* Adam over the network's trainable parameters (nn/hfc_nn_optim.h). */
typedef struct adam {
  hfc_nn_optim *o;
  hfc_nn_optim_param *p;
  double lr;
} adam;

static void adam_init(adam *a, hfc_nn_net *net, float lr) {
  int n = hfc_nn_net_n_params(net), k = 0;
  a->p = calloc((size_t)n, sizeof *a->p);
  for (int i = 0; i < n; i++) {
    hfc_nn_param *q = hfc_nn_net_param(net, i);
    if (q->trainable) a->p[k++] = hfc_nn_optim_param_make(q->name, q->value, q->grad, q->numel);
  }
  hfc_nn_optim_opts oo = hfc_nn_optim_defaults(HFC_NN_ADAM);
  oo.lr = lr;
  a->lr = lr;
  HFC_ASSERT_OK(hfc_nn_optim_create(&oo, a->p, (size_t)k, &a->o));
}

static void adam_step(adam *a) { HFC_ASSERT_OK(hfc_nn_optim_step(a->o, a->lr)); }

static void adam_free(adam *a) {
  hfc_nn_optim_free(a->o);
  free(a->p);
}

/* ---- blob positions ---- */

#define B_IMG 32
#define B_BLOBS 3

static void render_blobs(hfc_test_rng *r, float *img, float *target) {
  for (int k = 0; k < B_BLOBS; k++) {
    double cx = 6.0 + 20.0 * hfc_test_rng_uniform(r), cy = 6.0 + 20.0 * hfc_test_rng_uniform(r);
    for (int y = 0; y < B_IMG; y++)
      for (int x = 0; x < B_IMG; x++) {
        double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        img[((size_t)k * B_IMG + y) * B_IMG + x] = (float)exp(-d2 / (2.0 * 2.5 * 2.5));
      }
    target[2 * k] = (float)((cx - 16.0) / 10.0); /* in [-1, 1] */
    target[2 * k + 1] = (float)((cy - 16.0) / 10.0);
  }
}

static double eval_loss(hfc_nn_net *net, const hfc_nn_tensor *x, const float *t) {
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, x, 0, &y));
  float l;
  HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, t, y->numel, 1.0f, &l, NULL));
  return l;
}

static double variance(const float *t, size_t n, int dims) {
  double acc = 0.0;
  for (int d = 0; d < dims; d++) {
    double m = 0.0;
    for (size_t i = d; i < n; i += (size_t)dims) m += t[i];
    m /= (double)(n / (size_t)dims);
    for (size_t i = d; i < n; i += (size_t)dims) acc += (t[i] - m) * (t[i] - m);
  }
  return acc / (double)n;
}

#define LEARN_BATCH 16
#define LEARN_VAL 64

static void test_resnet_learns_blob_positions(void **state) {
  (void)state;
  const int steps = 300;
  hfc_nn_resnet_opts o = {18, 8, B_BLOBS, 2 * B_BLOBS, B_IMG, B_IMG};
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &net));
  hfc_nn_net_init_default(net, 1);
  adam opt;
  adam_init(&opt, net, 2e-3f);
  hfc_test_rng r = {12345};
  int xs[4] = {LEARN_BATCH, B_BLOBS, B_IMG, B_IMG}, vs[4] = {LEARN_VAL, B_BLOBS, B_IMG, B_IMG};
  hfc_nn_tensor x, xv;
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&x, 4, xs));
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xv, 4, vs));
  size_t img = (size_t)B_BLOBS * B_IMG * B_IMG;
  float t[LEARN_BATCH * 2 * B_BLOBS], tv[LEARN_VAL * 2 * B_BLOBS], dy[LEARN_BATCH * 2 * B_BLOBS];
  for (int i = 0; i < LEARN_VAL; i++) render_blobs(&r, xv.data + i * img, tv + i * 2 * B_BLOBS);
  double base = variance(tv, LEARN_VAL * 2 * B_BLOBS, 2 * B_BLOBS);
  double v0 = eval_loss(net, &xv, tv);
  for (int s = 0; s < steps; s++) {
    for (int i = 0; i < LEARN_BATCH; i++) render_blobs(&r, x.data + i * img, t + i * 2 * B_BLOBS);
    const hfc_nn_tensor *y;
    HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 1, &y));
    float l;
    HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, t, y->numel, 1.0f, &l, dy));
    hfc_nn_net_zero_grad(net);
    HFC_ASSERT_OK(hfc_nn_net_backward(net, dy));
    adam_step(&opt);
  }
  double v1 = eval_loss(net, &xv, tv);
  print_message("resnet blobs: val MSE %.4f -> %.4f after %d steps (target variance %.4f)\n", v0,
                v1, steps, base);
  assert_true(v1 < 0.2 * base); /* measured 0.111 base (0.0370 / 0.3320) */
  adam_free(&opt);
  hfc_nn_tensor_free(&x);
  hfc_nn_tensor_free(&xv);
  hfc_nn_net_free(net);
}

/* ---- displacement map ---- */

#define U_IMG 16

static void render_disp(hfc_test_rng *r, float *img, float *target) {
  double cx = 3.0 + 10.0 * hfc_test_rng_uniform(r), cy = 3.0 + 10.0 * hfc_test_rng_uniform(r);
  for (int y = 0; y < U_IMG; y++)
    for (int x = 0; x < U_IMG; x++) {
      double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
      size_t i = (size_t)y * U_IMG + x;
      img[i] = (float)exp(-d2 / (2.0 * 2.0 * 2.0));
      target[i] = (float)((cx - x) / U_IMG);
      target[U_IMG * U_IMG + i] = (float)((cy - y) / U_IMG);
    }
}

static void test_unet_learns_displacement(void **state) {
  (void)state;
  const int steps = 150;
  hfc_nn_unet_opts u = {2, 8, 1, 2, U_IMG, U_IMG, 0};
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_unet_build(&u, &net));
  hfc_nn_net_init_default(net, 2);
  adam opt;
  adam_init(&opt, net, 3e-3f);
  hfc_test_rng r = {777};
  int xs[4] = {LEARN_BATCH, 1, U_IMG, U_IMG}, vs[4] = {LEARN_VAL, 1, U_IMG, U_IMG};
  hfc_nn_tensor x, xv;
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&x, 4, xs));
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&xv, 4, vs));
  size_t img = U_IMG * U_IMG, tgt = 2 * img;
  float *t = malloc(LEARN_BATCH * tgt * sizeof *t), *dy = malloc(LEARN_BATCH * tgt * sizeof *dy);
  float *tv = malloc(LEARN_VAL * tgt * sizeof *tv);
  for (int i = 0; i < LEARN_VAL; i++) render_disp(&r, xv.data + i * img, tv + i * tgt);
  double base = variance(tv, LEARN_VAL * tgt, 1);
  double v0 = eval_loss(net, &xv, tv);
  for (int s = 0; s < steps; s++) {
    for (int i = 0; i < LEARN_BATCH; i++) render_disp(&r, x.data + i * img, t + i * tgt);
    const hfc_nn_tensor *y;
    HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 1, &y));
    float l;
    HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, t, y->numel, 1.0f, &l, dy));
    hfc_nn_net_zero_grad(net);
    HFC_ASSERT_OK(hfc_nn_net_backward(net, dy));
    adam_step(&opt);
  }
  double v1 = eval_loss(net, &xv, tv);
  print_message("unet displacement: val MSE %.5f -> %.5f after %d steps (target variance %.5f)\n",
                v0, v1, steps, base);
  assert_true(v1 < 0.05 * base); /* measured 0.0117 base (0.00133 / 0.11416) */
  adam_free(&opt);
  free(t);
  free(dy);
  free(tv);
  hfc_nn_tensor_free(&x);
  hfc_nn_tensor_free(&xv);
  hfc_nn_net_free(net);
}

int main(void) {
  /* One thread: the test is about learning, and OpenMP's spinning threads make small layers
   * slow on a loaded machine. */
  hfc_threads_set(1);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_resnet_learns_blob_positions),
      cmocka_unit_test(test_unet_learns_displacement),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
