/* Finite-difference gradient checks of every nn layer and loss (float, central differences).
 *
 * Each layer runs inside a small network parsed from a config line, with random weights and
 * inputs. The scalar is L = sum_i y_i r_i (r random, summed in double); backward from dy = r
 * gives dL/dx and dL/dparam, compared with (L(v + e) - L(v - e)) / 2e for up to 48 entries of
 * the input and of every trainable parameter. The error is norm-wise,
 * |g_analytic - g_fd| / max(|g_analytic|, |g_fd|), over the checked entries of one tensor,
 * and must be < 1e-3. Non-smooth layers get inputs at least 0.05 away from their kinks, which
 * is more than e = 5e-3. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_loss.h"
#include "nn/hfc_nn_net.h"

#define FD_EPS 5e-3f
#define FD_TOL 1e-3
#define FD_MAX_ENTRIES 48

enum { X_UNIFORM, X_AWAY_FROM_ZERO, X_DISTINCT };

static double rnd(hfc_test_rng *r) { return 2.0 * hfc_test_rng_uniform(r) - 1.0; }

static void fill_input(hfc_test_rng *r, float *x, size_t n, int mode) {
  for (size_t i = 0; i < n; i++) {
    double v = rnd(r);
    if (mode == X_AWAY_FROM_ZERO) v = (v < 0 ? -0.05 : 0.05) + 0.95 * v;
    x[i] = (float)v;
  }
  if (mode == X_DISTINCT) {
    /* A shuffled ramp with steps of 0.05: no two values within 2e of each other. */
    for (size_t i = 0; i < n; i++) x[i] = (float)(0.05 * (double)i - 0.025 * (double)n);
    for (size_t i = n - 1; i > 0; i--) {
      size_t j = (size_t)(hfc_test_rng_next(r) % (i + 1));
      float t = x[i];
      x[i] = x[j];
      x[j] = t;
    }
  }
}

static double objective(hfc_nn_net *net, const hfc_nn_tensor *x, const float *rw, int train) {
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, x, train, &y));
  double acc = 0.0;
  for (size_t i = 0; i < y->numel; i++) acc += (double)y->data[i] * rw[i];
  return acc;
}

/* Error of the analytic gradient g (length n) of the values v against central differences. */
static double fd_error(hfc_nn_net *net, const hfc_nn_tensor *x, const float *rw, int train,
                       float *v, const float *g, size_t n, hfc_test_rng *r) {
  double num = 0.0, na = 0.0, nf = 0.0;
  size_t count = n < FD_MAX_ENTRIES ? n : FD_MAX_ENTRIES;
  for (size_t t = 0; t < count; t++) {
    size_t k = n <= FD_MAX_ENTRIES ? t : (size_t)(hfc_test_rng_next(r) % n);
    float keep = v[k];
    v[k] = keep + FD_EPS;
    double lp = objective(net, x, rw, train);
    v[k] = keep - FD_EPS;
    double lm = objective(net, x, rw, train);
    v[k] = keep;
    double fd = (lp - lm) / (2.0 * (double)FD_EPS);
    num += (g[k] - fd) * (g[k] - fd);
    na += (double)g[k] * g[k];
    nf += fd * fd;
  }
  double den = sqrt(na > nf ? na : nf);
  return den > 1e-12 ? sqrt(num) / den : sqrt(num);
}

/* Checks dL/dx and every trainable parameter of the network cfg; returns the worst error. */
static double gradcheck(const char *cfg, int batch, int train, int xmode, unsigned seed) {
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_net_parse(cfg, "gradcheck", &net));
  hfc_nn_net_init_default(net, seed);
  hfc_test_rng r = {0x9E3779B97F4A7C15ULL ^ seed};
  /* Non-trivial norm affine parameters and running statistics. */
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (!p->value) continue;
    const char *nm = strrchr(p->name, '.') + 1;
    int is_norm_w = p->fan_in == 0 && strcmp(nm, "weight") == 0;
    for (size_t k = 0; k < p->numel; k++) {
      if (is_norm_w || strcmp(nm, "running_var") == 0)
        p->value[k] = (float)(0.6 + 0.8 * hfc_test_rng_uniform(&r));
      else if (p->fan_in == 0)
        p->value[k] = (float)(0.3 * rnd(&r));
    }
  }
  /* The sample shape from the input line: a trial forward with batch 1 is not needed. */
  int shape[4] = {batch, 1, 1, 1}, ndim;
  int c = 0, h = 0, w = 0, f = 0;
  const char *in = strstr(cfg, "input");
  assert_non_null(in);
  if (sscanf(in, "input c=%d h=%d w=%d", &c, &h, &w) == 3) {
    ndim = 4;
    shape[1] = c, shape[2] = h, shape[3] = w;
  } else {
    assert_int_equal(sscanf(in, "input f=%d", &f), 1);
    ndim = 2;
    shape[1] = f;
  }
  hfc_nn_tensor x;
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&x, ndim, shape));
  fill_input(&r, x.data, x.numel, xmode);
  hfc_nn_net_set_input_grad(net, 1);
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, train, &y));
  float *rw = malloc(y->numel * sizeof *rw);
  for (size_t i = 0; i < y->numel; i++) rw[i] = (float)rnd(&r);
  hfc_nn_net_zero_grad(net);
  HFC_ASSERT_OK(hfc_nn_net_backward(net, rw));
  const hfc_nn_tensor *dx = hfc_nn_net_input_grad(net);
  assert_non_null(dx);
  float *gx = malloc(x.numel * sizeof *gx);
  memcpy(gx, dx->data, x.numel * sizeof *gx);
  double worst = fd_error(net, &x, rw, train, x.data, gx, x.numel, &r);
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (!p->trainable) continue;
    double e = fd_error(net, &x, rw, train, p->value, p->grad, p->numel, &r);
    if (e > FD_TOL) print_message("%s: %s: error %.3g\n", cfg, p->name, e);
    if (e > worst) worst = e;
  }
  free(gx);
  free(rw);
  hfc_nn_tensor_free(&x);
  hfc_nn_net_free(net);
  return worst;
}

typedef struct {
  const char *cfg;
  int batch, train, xmode;
} gc_case;

static void run_cases(const gc_case *cases, int n) {
  for (int i = 0; i < n; i++) {
    double e =
        gradcheck(cases[i].cfg, cases[i].batch, cases[i].train, cases[i].xmode, (unsigned)i + 1);
    char label[61];
    snprintf(label, sizeof label, "%s", strchr(cases[i].cfg, '\n') + 1);
    for (char *q = label; *q; q++)
      if (*q == '\n') *q = '|';
    print_message("%-60s  fd error %.2e\n", label, e);
    HFC_ASSERT_NEAR(e, 0.0, FD_TOL);
  }
}

static void test_grad_conv(void **state) {
  (void)state;
  static const gc_case cases[] = {
      {"input c=3 h=6 w=6\nconv out=4 k=3 p=1", 2, 1, X_UNIFORM},
      {"input c=2 h=7 w=5\nconv out=3 k=3 s=2 p=2", 2, 1, X_UNIFORM}, /* pad > k/2 */
      {"input c=2 h=9 w=8\nconv out=2 kh=3 kw=2 d=2 p=1 sw=2 bias=0", 1, 1, X_UNIFORM},
      {"input c=4 h=5 w=5\nconv out=4 k=3 g=4 p=1 bias=0", 2, 1, X_UNIFORM}, /* depthwise */
      {"input c=4 h=6 w=5\nconv out=6 k=3 g=2 s=2 p=1", 1, 1, X_UNIFORM},    /* groups */
      {"input c=3 h=4 w=3\nconv out=5 k=1", 3, 1, X_UNIFORM},                /* 1x1 direct */
      {"input c=4 h=5 w=5\nconv out=2 k=1 s=2 g=2", 1, 1, X_UNIFORM},        /* 1x1 strided */
  };
  run_cases(cases, (int)(sizeof cases / sizeof cases[0]));
}

static void test_grad_norm(void **state) {
  (void)state;
  static const gc_case cases[] = {
      {"input c=3 h=4 w=5\nbn", 3, 1, X_UNIFORM}, /* through batch statistics */
      {"input f=4\nbn", 5, 1, X_UNIFORM},         /* BatchNorm1d */
      {"input c=3 h=4 w=5\nbn", 2, 0, X_UNIFORM}, /* eval: running statistics */
      {"input c=4 h=3 w=3\ngn groups=2", 2, 1, X_UNIFORM},
      {"input c=6 h=2 w=3\ngn groups=6", 1, 0, X_UNIFORM}, /* one channel per group */
  };
  run_cases(cases, (int)(sizeof cases / sizeof cases[0]));
}

static void test_grad_activations(void **state) {
  (void)state;
  static const gc_case cases[] = {
      {"input c=2 h=4 w=4\nrelu", 2, 1, X_AWAY_FROM_ZERO},
      {"input c=2 h=4 w=4\nleakyrelu slope=0.1", 2, 1, X_AWAY_FROM_ZERO},
      {"input c=2 h=4 w=4\nelu alpha=1.3", 2, 1, X_AWAY_FROM_ZERO},
  };
  run_cases(cases, (int)(sizeof cases / sizeof cases[0]));
}

static void test_grad_pool(void **state) {
  (void)state;
  static const gc_case cases[] = {
      {"input c=2 h=7 w=7\nmaxpool k=3 s=2 p=1", 2, 1, X_DISTINCT},
      {"input c=1 h=6 w=5\nmaxpool k=2", 1, 1, X_DISTINCT},
      {"input c=2 h=7 w=6\navgpool k=3 s=2 p=1", 2, 1, X_UNIFORM},
      {"input c=2 h=7 w=6\navgpool k=3 s=2 p=1 count_pad=0", 2, 1, X_UNIFORM},
      {"input c=3 h=5 w=4\ngap", 2, 1, X_UNIFORM},
      {"input c=2 h=3 w=4\nupsample mode=nearest scale=2", 2, 1, X_UNIFORM},
      {"input c=2 h=3 w=4\nupsample mode=bilinear scale=2", 2, 1, X_UNIFORM},
      {"input c=1 h=3 w=4\nupsample mode=bilinear h=7 w=5", 1, 1, X_UNIFORM},
      {"input c=1 h=3 w=4\nupsample mode=nearest h=7 w=9", 1, 1, X_UNIFORM},
  };
  run_cases(cases, (int)(sizeof cases / sizeof cases[0]));
}

static void test_grad_linear_and_graph(void **state) {
  (void)state;
  static const gc_case cases[] = {
      {"input f=5\nlinear out=3", 4, 1, X_UNIFORM},
      {"input c=2 h=3 w=2\nlinear out=4 bias=0", 2, 1, X_UNIFORM},
      {"input c=2 h=3 w=2\nflatten\nlinear out=3", 2, 1, X_UNIFORM},
      /* fan-out of the input into three layers; add and concat */
      {"input c=2 h=4 w=4\nconv name=a out=3 k=1\nconv name=b in=input out=3 k=3 p=1\n"
       "add name=s a b\nconcat in=input,s,a",
       2, 1, X_UNIFORM},
      /* a residual block: conv-bn-relu-conv-bn + identity, relu */
      {"input c=3 h=5 w=5\nconv name=c1 out=3 k=3 p=1 bias=0\nbn name=b1\nelu\n"
       "conv name=c2 out=3 k=3 p=1 bias=0\nbn name=b2\nadd b2 input\nelu",
       2, 1, X_UNIFORM},
      /* the same value twice into one layer */
      {"input c=1 h=3 w=3\nconv name=a out=2 k=3 p=1\nadd a a\nconcat a a", 1, 1, X_UNIFORM},
  };
  run_cases(cases, (int)(sizeof cases / sizeof cases[0]));
}

static void test_maxpool_ties(void **state) {
  (void)state;
  /* All four values of the window equal: the gradient goes to the first (PyTorch's choice). */
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_net_parse("input c=1 h=2 w=4\nmaxpool k=2", "ties", &net));
  hfc_nn_net_set_input_grad(net, 1);
  float xv[8] = {1, 1, 0, 2, 1, 1, 2, 2};
  int shape[4] = {1, 1, 2, 4};
  hfc_nn_tensor x;
  HFC_ASSERT_OK(hfc_nn_tensor_view(&x, xv, 4, shape));
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 1, &y));
  assert_int_equal((int)y->numel, 2);
  HFC_ASSERT_NEAR(y->data[0], 1.0, 0.0);
  HFC_ASSERT_NEAR(y->data[1], 2.0, 0.0);
  float dy[2] = {1.0f, 3.0f};
  HFC_ASSERT_OK(hfc_nn_net_backward(net, dy));
  const float *g = hfc_nn_net_input_grad(net)->data;
  float expect[8] = {1, 0, 0, 3, 0, 0, 0, 0};
  for (int i = 0; i < 8; i++) HFC_ASSERT_NEAR(g[i], expect[i], 0.0);
  hfc_nn_net_free(net);
}

static void test_bn_running_stats(void **state) {
  (void)state;
  /* One channel, values 1..4: mean 2.5, biased var 1.25, unbiased 5/3 (PyTorch's update). */
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_net_parse("input c=1 h=2 w=2\nbn name=bn1 momentum=0.1", "bn", &net));
  float xv[4] = {1, 2, 3, 4};
  int shape[4] = {1, 1, 2, 2};
  hfc_nn_tensor x;
  HFC_ASSERT_OK(hfc_nn_tensor_view(&x, xv, 4, shape));
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 1, &y));
  HFC_ASSERT_NEAR(y->data[0], (1 - 2.5) / sqrt(1.25 + 1e-5), 1e-5);
  HFC_ASSERT_NEAR(hfc_nn_net_find_param(net, "bn1.running_mean")->value[0], 0.25, 1e-6);
  HFC_ASSERT_NEAR(hfc_nn_net_find_param(net, "bn1.running_var")->value[0], 0.9 + 0.1 * 5.0 / 3.0,
                  1e-6);
  assert_int_equal(*hfc_nn_net_find_param(net, "bn1.num_batches_tracked")->value_i64, 1);
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 0, &y)); /* eval: running statistics */
  HFC_ASSERT_NEAR(y->data[3], (4 - 0.25) / sqrt(0.9 + 0.5 / 3.0 + 1e-5), 1e-5);
  assert_int_equal(*hfc_nn_net_find_param(net, "bn1.num_batches_tracked")->value_i64, 1);
  hfc_nn_net_free(net);
}

static double loss_fd(int kind, unsigned seed) {
  enum { N = 17 };
  hfc_test_rng r = {seed * 1234567ULL + 9};
  float p[N], t[N], g[N], l;
  for (int i = 0; i < N; i++) {
    t[i] = (float)rnd(&r);
    double d = rnd(&r) * 2.0;
    if (fabs(d) < 0.05) d = 0.05;                         /* L1 kink */
    if (kind == 2 && fabs(fabs(d) - 0.7) < 0.05) d = 0.5; /* Huber's joint */
    p[i] = t[i] + (float)d;
  }
  if (kind == 0)
    HFC_ASSERT_OK(hfc_nn_loss_mse(p, t, N, 1.0f, &l, g));
  else if (kind == 1)
    HFC_ASSERT_OK(hfc_nn_loss_l1(p, t, N, 1.0f, &l, g));
  else
    HFC_ASSERT_OK(hfc_nn_loss_huber(p, t, N, 0.7f, 1.0f, &l, g));
  double num = 0.0, den = 0.0;
  for (int i = 0; i < N; i++) {
    float keep = p[i], lp, lm;
    p[i] = keep + FD_EPS;
    if (kind == 0)
      hfc_nn_loss_mse(p, t, N, 1.0f, &lp, NULL);
    else if (kind == 1)
      hfc_nn_loss_l1(p, t, N, 1.0f, &lp, NULL);
    else
      hfc_nn_loss_huber(p, t, N, 0.7f, 1.0f, &lp, NULL);
    p[i] = keep - FD_EPS;
    if (kind == 0)
      hfc_nn_loss_mse(p, t, N, 1.0f, &lm, NULL);
    else if (kind == 1)
      hfc_nn_loss_l1(p, t, N, 1.0f, &lm, NULL);
    else
      hfc_nn_loss_huber(p, t, N, 0.7f, 1.0f, &lm, NULL);
    p[i] = keep;
    double fd = ((double)lp - (double)lm) / (2.0 * FD_EPS);
    num += (g[i] - fd) * (g[i] - fd);
    den += (double)g[i] * g[i];
  }
  return sqrt(num / den);
}

static void test_losses(void **state) {
  (void)state;
  for (int kind = 0; kind < 3; kind++) {
    double e = loss_fd(kind, (unsigned)kind + 3);
    print_message("loss %d: fd error %.2e\n", kind, e);
    HFC_ASSERT_NEAR(e, 0.0, FD_TOL);
  }
  /* Values: d = (1, -2, 0.5) */
  float p[3] = {1.0f, -1.0f, 0.5f}, t[3] = {0.0f, 1.0f, 0.0f}, l, g[3];
  HFC_ASSERT_OK(hfc_nn_loss_mse(p, t, 3, 1.0f, &l, g));
  HFC_ASSERT_NEAR(l, (1.0 + 4.0 + 0.25) / 3.0, 1e-6);
  HFC_ASSERT_NEAR(g[1], 2.0 * -2.0 / 3.0, 1e-6);
  HFC_ASSERT_OK(hfc_nn_loss_l1(p, t, 3, 1.0f, &l, g));
  HFC_ASSERT_NEAR(l, 3.5 / 3.0, 1e-6);
  HFC_ASSERT_NEAR(g[0], 1.0 / 3.0, 1e-6);
  HFC_ASSERT_OK(hfc_nn_loss_huber(p, t, 3, 1.0f, 2.0f, &l, g));
  HFC_ASSERT_NEAR(l, (0.5 + (2.0 - 0.5) + 0.125) / 3.0, 1e-6);
  HFC_ASSERT_NEAR(g[1], 2.0 * -1.0 / 3.0, 1e-6);
  HFC_ASSERT_NEAR(g[2], 2.0 * 0.5 / 3.0, 1e-6);
  HFC_ASSERT_FAILS_WITH(hfc_nn_loss_huber(p, t, 3, 0.0f, 1.0f, &l, g), "delta");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_grad_conv),
      cmocka_unit_test(test_grad_norm),
      cmocka_unit_test(test_grad_activations),
      cmocka_unit_test(test_grad_pool),
      cmocka_unit_test(test_grad_linear_and_graph),
      cmocka_unit_test(test_maxpool_ties),
      cmocka_unit_test(test_bn_running_stats),
      cmocka_unit_test(test_losses),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
