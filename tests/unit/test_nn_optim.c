/* Unit tests of nn/hfc_nn_optim: each optimiser against hand-computed steps and an independent
 * double-precision transcription of PyTorch 1.13's formulas, convergence on a quadratic and on
 * Rosenbrock, schedules, clipping and state naming. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_optim.h"

/* Minimises p^2 (g = 2p) for n_steps from p = 1; returns p after each step in out. */
static void run_scalar(hfc_nn_optim_opts o, int n_steps, double *out) {
  float p = 1, g = 0;
  hfc_nn_optim_param prm = hfc_nn_optim_param_make("p", &p, &g, 1);
  hfc_nn_optim *opt;
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, &prm, 1, &opt));
  for (int s = 0; s < n_steps; s++) {
    g = 2 * p;
    HFC_ASSERT_OK(hfc_nn_optim_step(opt, o.lr));
    out[s] = p;
  }
  assert_int_equal(hfc_nn_optim_step_count(opt), n_steps);
  hfc_nn_optim_free(opt);
}

static void test_hand_computed(void **state) {
  (void)state;
  double r[3];
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_SGD);
  o.lr = 0.1;
  o.momentum = 0.9;
  run_scalar(o, 3, r); /* b = 2, 3.4, 3.98 */
  HFC_ASSERT_NEAR(r[0], 0.8, 1e-6);
  HFC_ASSERT_NEAR(r[1], 0.46, 1e-6);
  HFC_ASSERT_NEAR(r[2], 0.062, 1e-6);
  o.nesterov = 1;
  run_scalar(o, 2, r); /* d = 2 + 0.9 * 2; then b = 3.04, d = 1.24 + 0.9 * 3.04 */
  HFC_ASSERT_NEAR(r[0], 0.62, 1e-6);
  HFC_ASSERT_NEAR(r[1], 0.2224, 1e-6);
  o = hfc_nn_optim_defaults(HFC_NN_ADAM);
  o.lr = 0.1;
  run_scalar(o, 2, r); /* m^ = 1.894737, v^ = 3.619810 at step 2 */
  HFC_ASSERT_NEAR(r[0], 0.9, 1e-6);
  HFC_ASSERT_NEAR(r[1], 0.9 - 0.1 * (0.36 / 0.19) / sqrt(0.007236 / 0.001999), 1e-6);
  o = hfc_nn_optim_defaults(HFC_NN_ADAMW);
  o.lr = 0.1;
  o.weight_decay = 0.1;
  run_scalar(o, 1, r); /* p (1 - 0.01) - 0.1 */
  HFC_ASSERT_NEAR(r[0], 0.89, 1e-6);
  o = hfc_nn_optim_defaults(HFC_NN_ADAMAX);
  o.lr = 0.1;
  run_scalar(o, 2, r); /* u = 2, then max(1.998, 1.8) */
  HFC_ASSERT_NEAR(r[0], 0.9, 1e-6);
  HFC_ASSERT_NEAR(r[1], 0.9 - (0.1 / 0.19) * 0.36 / 1.998, 1e-6);
  o = hfc_nn_optim_defaults(HFC_NN_SGD);
  o.lr = 0.1;
  o.weight_decay = 0.5;
  run_scalar(o, 1, r); /* d = 2 + 0.5 */
  HFC_ASSERT_NEAR(r[0], 0.75, 1e-6);
}

/* Independent double transcription of torch/optim/{sgd,adam,adamw,adamax}.py (1.13). */
typedef struct {
  double p, m, v;
} ref_state;

static void ref_step(const hfc_nn_optim_opts *o, ref_state *s, double g, double lr, double wd, int t) {
  if (o->kind == HFC_NN_SGD) {
    double d = g + wd * s->p;
    if (o->momentum != 0) {
      s->m = t == 1 ? d : o->momentum * s->m + (1 - o->dampening) * d;
      d = o->nesterov ? d + o->momentum * s->m : s->m;
    }
    s->p -= lr * d;
  } else if (o->kind == HFC_NN_ADAMAX) {
    double d = g + wd * s->p;
    s->m = o->beta1 * s->m + (1 - o->beta1) * d;
    s->v = fmax(o->beta2 * s->v, fabs(d) + o->eps);
    s->p -= lr / (1 - pow(o->beta1, t)) * s->m / s->v;
  } else {
    double d = g;
    if (o->kind == HFC_NN_ADAMW)
      s->p *= 1 - lr * wd;
    else
      d += wd * s->p;
    s->m = o->beta1 * s->m + (1 - o->beta1) * d;
    s->v = o->beta2 * s->v + (1 - o->beta2) * d * d;
    double denom = sqrt(s->v) / sqrt(1 - pow(o->beta2, t)) + o->eps;
    s->p -= lr / (1 - pow(o->beta1, t)) * s->m / denom;
  }
}

static void test_vs_reference(void **state) {
  (void)state;
  enum { N = 7, STEPS = 6 };
  hfc_nn_optim_opts cases[6];
  cases[0] = hfc_nn_optim_defaults(HFC_NN_SGD);
  cases[0].momentum = 0.8;
  cases[0].dampening = 0.1;
  cases[0].weight_decay = 0.01;
  cases[1] = hfc_nn_optim_defaults(HFC_NN_SGD);
  cases[1].momentum = 0.9;
  cases[1].nesterov = 1;
  cases[2] = hfc_nn_optim_defaults(HFC_NN_ADAM);
  cases[2].weight_decay = 0.05;
  cases[3] = hfc_nn_optim_defaults(HFC_NN_ADAMW);
  cases[3].beta1 = 0.8;
  cases[3].beta2 = 0.99;
  cases[4] = hfc_nn_optim_defaults(HFC_NN_ADAMAX);
  cases[4].weight_decay = 0.02;
  cases[5] = hfc_nn_optim_defaults(HFC_NN_SGD); /* plain */
  double max_err = 0;
  for (int c = 0; c < 6; c++) {
    hfc_nn_optim_opts o = cases[c];
    o.lr = 0.05;
    float p1[N], g1[N], p2[2], g2[2];
    ref_state rs[N + 2];
    hfc_test_rng rng = {77 + (uint64_t)c};
    for (int i = 0; i < N; i++) rs[i].p = p1[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
    for (int i = 0; i < 2; i++) rs[N + i].p = p2[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
    for (int i = 0; i < N + 2; i++) rs[i].m = rs[i].v = 0;
    hfc_nn_optim_param prm[2] = {hfc_nn_optim_param_make("w", p1, g1, N), hfc_nn_optim_param_make("b", p2, g2, 2)};
    prm[1].lr_mult = 2.0f; /* bias: double rate, no decay */
    prm[1].weight_decay = 0;
    hfc_nn_optim *opt;
    HFC_ASSERT_OK(hfc_nn_optim_create(&o, prm, 2, &opt));
    for (int t = 1; t <= STEPS; t++) {
      for (int i = 0; i < N; i++) g1[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
      for (int i = 0; i < 2; i++) g2[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
      for (int i = 0; i < N; i++) ref_step(&o, &rs[i], g1[i], o.lr, o.weight_decay, t);
      for (int i = 0; i < 2; i++) ref_step(&o, &rs[N + i], g2[i], 2 * o.lr, 0, t);
      HFC_ASSERT_OK(hfc_nn_optim_step(opt, o.lr));
      for (int i = 0; i < N; i++) max_err = fmax(max_err, fabs(p1[i] - rs[i].p));
      for (int i = 0; i < 2; i++) max_err = fmax(max_err, fabs(p2[i] - rs[N + i].p));
    }
    for (int i = 0; i < N; i++) HFC_ASSERT_NEAR(p1[i], rs[i].p, 1e-6);
    for (int i = 0; i < 2; i++) HFC_ASSERT_NEAR(p2[i], rs[N + i].p, 1e-6);
    hfc_nn_optim_free(opt);
  }
  print_message("optimisers vs double reference: max |diff| %.3g over 6 steps\n", max_err);
}

static void test_converges(void **state) {
  (void)state;
  /* Ill-conditioned quadratic 0.5 sum a_i (x_i - t_i)^2, a_i in [1, 20]. */
  enum { N = 16 };
  hfc_nn_optim_kind kinds[4] = {HFC_NN_SGD, HFC_NN_ADAM, HFC_NN_ADAMW, HFC_NN_ADAMAX};
  for (int k = 0; k < 4; k++) {
    float x[N], g[N], a[N], t[N];
    for (int i = 0; i < N; i++) {
      a[i] = 1.0f + 19.0f * (float)i / (N - 1);
      t[i] = (float)sin(i);
      x[i] = 0;
    }
    hfc_nn_optim_opts o = hfc_nn_optim_defaults(kinds[k]);
    o.weight_decay = 0;
    o.lr = kinds[k] == HFC_NN_SGD ? 0.04 : 0.02;
    o.momentum = 0.9;
    hfc_nn_optim_param prm = hfc_nn_optim_param_make("x", x, g, N);
    hfc_nn_optim *opt;
    HFC_ASSERT_OK(hfc_nn_optim_create(&o, &prm, 1, &opt));
    hfc_nn_lr_schedule sch = {HFC_NN_LR_COSINE, o.lr, 0, 0, 3000, 0, 50, 0.1};
    for (int s = 0; s < 3000; s++) {
      for (int i = 0; i < N; i++) g[i] = a[i] * (x[i] - t[i]);
      HFC_ASSERT_OK(hfc_nn_optim_step(opt, hfc_nn_lr_at(&sch, s)));
    }
    double err = 0;
    for (int i = 0; i < N; i++) err = fmax(err, fabs(x[i] - t[i]));
    print_message("%s: quadratic max error %.3g after 3000 steps\n", hfc_nn_optim_kind_name(kinds[k]), err);
    assert_true(err < 1e-3);
    hfc_nn_optim_free(opt);
  }
  /* Rosenbrock (1 - x)^2 + 100 (y - x^2)^2 from (-1.5, 2) with Adam. */
  float p[2] = {-1.5f, 2.0f}, g[2];
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_ADAM);
  o.lr = 0.02;
  hfc_nn_optim_param prm = hfc_nn_optim_param_make("xy", p, g, 2);
  hfc_nn_optim *opt;
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, &prm, 1, &opt));
  hfc_nn_lr_schedule sch = {HFC_NN_LR_COSINE, 0.02, 0, 0, 20000, 1e-4, 0, 1};
  for (int s = 0; s < 20000; s++) {
    double x = p[0], y = p[1];
    g[0] = (float)(-2 * (1 - x) - 400 * x * (y - x * x));
    g[1] = (float)(200 * (y - x * x));
    HFC_ASSERT_OK(hfc_nn_optim_step(opt, hfc_nn_lr_at(&sch, s)));
  }
  print_message("rosenbrock: (%.6f, %.6f) after 20000 Adam steps\n", p[0], p[1]);
  HFC_ASSERT_NEAR(p[0], 1.0, 1e-3);
  HFC_ASSERT_NEAR(p[1], 1.0, 2e-3);
  hfc_nn_optim_free(opt);
}

static void test_schedules(void **state) {
  (void)state;
  hfc_nn_lr_schedule c = {HFC_NN_LR_CONSTANT, 0.1, 0, 0, 0, 0, 0, 0};
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&c, 1000), 0.1, 1e-15);
  hfc_nn_lr_schedule st = {HFC_NN_LR_STEP, 0.1, 30, 0.1, 0, 0, 0, 0};
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&st, 29), 0.1, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&st, 30), 0.01, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&st, 95), 1e-4, 1e-15);
  hfc_nn_lr_schedule co = {HFC_NN_LR_COSINE, 1.0, 0, 0, 100, 0.1, 0, 0};
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&co, 0), 1.0, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&co, 50), 0.55, 1e-12);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&co, 100), 0.1, 1e-12);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&co, 500), 0.1, 1e-12);
  hfc_nn_lr_schedule w = {HFC_NN_LR_CONSTANT, 1.0, 0, 0, 0, 0, 10, 0.1};
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&w, 0), 0.1, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&w, 5), 0.55, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_lr_at(&w, 10), 1.0, 1e-15);
}

static void test_clipping(void **state) {
  (void)state;
  float p[4] = {0}, g1[2] = {3, 0}, g2[2] = {0, 4};
  hfc_nn_optim_param prm[2] = {hfc_nn_optim_param_make("a", p, g1, 2), hfc_nn_optim_param_make("b", p + 2, g2, 2)};
  double norm;
  HFC_ASSERT_OK(hfc_nn_clip_grad_norm(prm, 2, 10.0, &norm));
  HFC_ASSERT_NEAR(norm, 5.0, 1e-12);
  HFC_ASSERT_NEAR(g1[0], 3.0, 0); /* below the limit: untouched */
  HFC_ASSERT_OK(hfc_nn_clip_grad_norm(prm, 2, 1.0, &norm));
  HFC_ASSERT_NEAR(g1[0], 3.0 / (5 + 1e-6), 1e-7);
  HFC_ASSERT_NEAR(g2[1], 4.0 / (5 + 1e-6), 1e-7);
  g1[0] = -7;
  g2[1] = 0.25f;
  hfc_nn_clip_grad_value(prm, 2, 0.5f);
  HFC_ASSERT_NEAR(g1[0], -0.5, 0);
  HFC_ASSERT_NEAR(g2[1], 0.25, 0);
  g1[1] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_nn_clip_grad_norm(prm, 2, 1.0, &norm), "not finite");
}

static void test_state_and_errors(void **state) {
  (void)state;
  float p[3] = {0}, g[3] = {0};
  hfc_nn_optim_param prm[2] = {hfc_nn_optim_param_make("fc.weight", p, g, 2), hfc_nn_optim_param_make("fc.bias", p + 2, g + 2, 1)};
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_ADAMAX);
  hfc_nn_optim *opt;
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, prm, 2, &opt));
  assert_int_equal(hfc_nn_optim_state_count(opt), 4);
  const char *names[4] = {"fc.weight.exp_avg", "fc.weight.exp_inf", "fc.bias.exp_avg", "fc.bias.exp_inf"};
  for (size_t i = 0; i < 4; i++) {
    const char *nm;
    float *d;
    size_t n, pi;
    HFC_ASSERT_OK(hfc_nn_optim_state_at(opt, i, &nm, &d, &n, &pi));
    assert_string_equal(nm, names[i]);
    assert_int_equal(n, i < 2 ? 2 : 1);
    assert_int_equal(pi, i / 2);
  }
  assert_int_equal(hfc_nn_optim_state_at(opt, 4, NULL, NULL, NULL, NULL), HFC_ERANGE);
  hfc_nn_optim_opts o2 = hfc_nn_optim_defaults(HFC_NN_ADAM);
  HFC_ASSERT_FAILS_WITH(hfc_nn_optim_set_opts(opt, &o2), "cannot change adamax into adam");
  hfc_nn_optim_free(opt);
  o = hfc_nn_optim_defaults(HFC_NN_SGD);
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, prm, 2, &opt));
  assert_int_equal(hfc_nn_optim_state_count(opt), 0); /* no momentum: no buffer, as PyTorch */
  hfc_nn_optim_free(opt);
  o.nesterov = 1;
  HFC_ASSERT_FAILS_WITH(hfc_nn_optim_create(&o, prm, 2, &opt), "nesterov");
  o = hfc_nn_optim_defaults(HFC_NN_ADAM);
  o.beta2 = 1.0;
  HFC_ASSERT_FAILS_WITH(hfc_nn_optim_create(&o, prm, 2, &opt), "beta2");
  o.beta2 = 0.999;
  prm[1].name = "fc.weight";
  HFC_ASSERT_FAILS_WITH(hfc_nn_optim_create(&o, prm, 2, &opt), "appears twice");
  assert_int_equal(hfc_nn_optim_kind_parse("adamw"), HFC_NN_ADAMW);
  assert_int_equal(hfc_nn_optim_kind_parse("rmsprop"), -1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_hand_computed), cmocka_unit_test(test_vs_reference),
      cmocka_unit_test(test_converges),     cmocka_unit_test(test_schedules),
      cmocka_unit_test(test_clipping),      cmocka_unit_test(test_state_and_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
