/* Unit tests of nn/hfc_nn_gcn: parameter listing, finite-difference gradients of the whole
 * stack (input and every parameter tensor, per-node and shared weights), bit-for-bit
 * determinism and a checkpoint round trip, no allocation in forward/backward, and a small Adam
 * fit. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
#include <malloc.h>
#define HAVE_MALLINFO2 1
#endif

#include "core/hfc_error.h"
#include "nn/hfc_nn_ckpt.h"
#include "nn/hfc_nn_gcn.h"
#include "nn/hfc_nn_optim.h"

enum { GW = 7, GH = 6, NN = GW * GH }; /* 42 nodes */

/* A triangulated GW x GH grid (rows, columns and one diagonal per cell), K = 2 rings. */
static hfc_nn_graph *make_grid(void) {
  uint32_t edges[2 * 3 * NN];
  size_t n = 0;
  for (uint32_t y = 0; y < GH; y++)
    for (uint32_t x = 0; x < GW; x++) {
      uint32_t i = y * GW + x;
      if (x + 1 < GW) edges[2 * n] = i, edges[2 * n + 1] = i + 1, n++;
      if (y + 1 < GH) edges[2 * n] = i, edges[2 * n + 1] = i + GW, n++;
      if (x + 1 < GW && y + 1 < GH) edges[2 * n] = i, edges[2 * n + 1] = i + GW + 1, n++;
    }
  uint32_t *off, *adj;
  HFC_ASSERT_OK(hfc_nn_graph_adjacency_from_edges(NN, edges, n, &off, &adj));
  hfc_nn_graph *g;
  HFC_ASSERT_OK(hfc_nn_graph_create(NN, off, adj, 2, &g));
  free(off);
  free(adj);
  return g;
}

static void fill(float *a, size_t n, hfc_test_rng *rng, double scale) {
  for (size_t i = 0; i < n; i++) a[i] = (float)((hfc_test_rng_uniform(rng) * 2 - 1) * scale);
}

static void test_params(void **state) {
  (void)state;
  hfc_nn_graph *graph = make_grid();
  hfc_nn_gcn_opts o = {3, 5, 2, 2, 1, 7};
  hfc_nn_gcn *g;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &g));
  size_t n;
  const hfc_nn_optim_param *p = hfc_nn_gcn_params(g, &n);
  assert_int_equal(n, 12);
  const char *want[] = {"in.weight",           "in.bias",           "block0.conv1.weight",
                        "block0.conv1.bias",   "block0.conv2.weight", "block0.conv2.bias",
                        "block1.conv1.weight", "block1.conv1.bias", "block1.conv2.weight",
                        "block1.conv2.bias",   "out.weight",        "out.bias"};
  size_t total = 0;
  for (size_t i = 0; i < n; i++) {
    assert_string_equal(p[i].name, want[i]);
    total += p[i].n;
    size_t prod = 1;
    for (int d = 0; d < p[i].n_dims; d++) prod *= (size_t)p[i].shape[d];
    assert_int_equal(prod, p[i].n);
  }
  assert_int_equal(p[0].n_dims, 3);
  assert_int_equal(p[0].shape[0], NN);
  assert_int_equal(p[0].shape[1], 3);
  assert_int_equal(p[0].shape[2], 5);
  assert_int_equal(p[11].n, NN * 2);
  assert_int_equal(total, hfc_nn_gcn_n_weights(g));
  assert_int_equal(total, NN * (3 * 5 + 5 + 4 * (25 + 5) + 5 * 2 + 2));
  /* Init bounds: He for in (sqrt(2) sqrt(3 / 3)), Xavier for out (sqrt(6 / 7)); biases 0. */
  double mx_in = 0, mx_out = 0, sum_in = 0;
  for (size_t i = 0; i < p[0].n; i++) mx_in = fmax(mx_in, fabs(p[0].p[i])), sum_in += p[0].p[i];
  for (size_t i = 0; i < p[10].n; i++) mx_out = fmax(mx_out, fabs(p[10].p[i]));
  assert_true(mx_in <= sqrt(2.0) && mx_in > 0.9 * sqrt(2.0));
  assert_true(mx_out <= sqrt(6.0 / 7) && mx_out > 0.9 * sqrt(6.0 / 7));
  HFC_ASSERT_NEAR(sum_in / (double)p[0].n, 0, 0.1);
  for (size_t i = 0; i < p[1].n; i++) HFC_ASSERT_NEAR(p[1].p[i], 0, 0);
  /* Backward before forward is refused; bad options too. */
  float dy[NN * 2] = {0};
  HFC_ASSERT_FAILS_WITH(hfc_nn_gcn_backward(g, dy, NULL), "without a forward");
  hfc_nn_gcn_free(g);
  hfc_nn_gcn *bad;
  hfc_nn_gcn_opts ob = {3, 0, 2, 1, 1, 7};
  HFC_ASSERT_FAILS_WITH(hfc_nn_gcn_create(graph, &ob, &bad), "c_hidden");
  ob.c_hidden = 4;
  ob.per_node = 2;
  HFC_ASSERT_FAILS_WITH(hfc_nn_gcn_create(graph, &ob, &bad), "per_node");
  hfc_nn_graph_free(graph);
}

/* L = sum r . y, in double. */
static double loss(hfc_nn_gcn *g, const float *x, float *y, const float *r, size_t ny) {
  HFC_ASSERT_OK(hfc_nn_gcn_forward(g, x, y));
  double l = 0;
  for (size_t i = 0; i < ny; i++) l += (double)r[i] * y[i];
  return l;
}

static double g_max_rel;

static void fd_check(hfc_nn_gcn *g, const float *x, float *y, const float *r, size_t ny,
                     float *arr, size_t n, const float *analytic, const char *what) {
  const float h = 3e-3f;
  for (size_t i = 0; i < n; i++) {
    float keep = arr[i];
    arr[i] = keep + h;
    double lp = loss(g, x, y, r, ny);
    arr[i] = keep - h;
    double lm = loss(g, x, y, r, ny);
    arr[i] = keep;
    double num = (lp - lm) / (2 * h), err = fabs(num - analytic[i]), sc = fmax(1.0, fabs(num));
    g_max_rel = fmax(g_max_rel, err / sc);
    if (err > 1e-3 * sc) fail_msg("%s[%zu]: analytic %.7g numeric %.7g", what, i, analytic[i], num);
  }
}

static void gradcheck(int per_node, int n_blocks) {
  hfc_nn_graph *graph = make_grid();
  hfc_nn_gcn_opts o = {3, 5, 3, n_blocks, per_node, 11};
  hfc_nn_gcn *g;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &g));
  size_t np, nx = NN * 3, ny = NN * 3;
  const hfc_nn_optim_param *p = hfc_nn_gcn_params(g, &np);
  hfc_test_rng rng = {0x9e37u + (uint64_t)per_node * 131 + (uint64_t)n_blocks};
  /* Non-zero biases, so that every ELU sees both signs. */
  for (size_t t = 1; t < np; t += 2) fill(p[t].p, p[t].n, &rng, 0.3);
  float *x = malloc(nx * 4), *y = malloc(ny * 4), *r = malloc(ny * 4), *dx = malloc(nx * 4);
  fill(x, nx, &rng, 1);
  fill(r, ny, &rng, 1);
  /* Two backward passes after zero_grad: gradients accumulate, dx is overwritten. */
  HFC_ASSERT_OK(hfc_nn_gcn_forward(g, x, y));
  HFC_ASSERT_OK(hfc_nn_gcn_backward(g, r, dx));
  float g0 = p[0].g[0];
  HFC_ASSERT_OK(hfc_nn_gcn_backward(g, r, dx));
  HFC_ASSERT_NEAR(p[0].g[0], 2 * g0, 1e-6 * fabs(g0) + 1e-12);
  hfc_nn_gcn_zero_grad(g);
  HFC_ASSERT_NEAR(p[0].g[0], 0, 0);
  HFC_ASSERT_OK(hfc_nn_gcn_backward(g, r, dx));
  /* The analytic gradients are copied: the FD forwards leave the stored pass alone, but the
   * arrays must not change under us anyway. */
  float **ana = malloc(np * sizeof *ana);
  for (size_t t = 0; t < np; t++) {
    ana[t] = malloc(p[t].n * 4);
    memcpy(ana[t], p[t].g, p[t].n * 4);
  }
  g_max_rel = 0;
  fd_check(g, x, y, r, ny, x, nx, dx, "dx");
  double worst_x = g_max_rel;
  for (size_t t = 0; t < np; t++) fd_check(g, x, y, r, ny, p[t].p, p[t].n, ana[t], p[t].name);
  print_message("gcn (per_node %d, %d blocks): max relative error dx %.3g, all %.3g\n", per_node,
                n_blocks, worst_x, g_max_rel);
  for (size_t t = 0; t < np; t++) free(ana[t]);
  free(ana);
  free(x), free(y), free(r), free(dx);
  hfc_nn_gcn_free(g);
  hfc_nn_graph_free(graph);
}

static void test_gradcheck(void **state) {
  (void)state;
  gradcheck(1, 2);
  gradcheck(0, 2);
  gradcheck(1, 0);
}

/* One forward and backward; returns y and dx and leaves the gradients in g. */
static void run_once(hfc_nn_gcn *g, const float *x, const float *r, float *y, float *dx) {
  hfc_nn_gcn_zero_grad(g);
  HFC_ASSERT_OK(hfc_nn_gcn_forward(g, x, y));
  HFC_ASSERT_OK(hfc_nn_gcn_backward(g, r, dx));
}

static void test_determinism(void **state) {
  (void)state;
  hfc_nn_graph *graph = make_grid();
  hfc_nn_gcn_opts o = {3, 8, 3, 2, 1, 42};
  hfc_nn_gcn *a, *b, *c;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &a));
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &b));
  o.seed = 43;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &c));
  float x[NN * 3], r[NN * 3], ya[NN * 3], yb[NN * 3], dxa[NN * 3], dxb[NN * 3];
  hfc_test_rng rng = {5};
  fill(x, NN * 3, &rng, 1);
  fill(r, NN * 3, &rng, 1);
  run_once(a, x, r, ya, dxa);
  run_once(b, x, r, yb, dxb);
  assert_memory_equal(ya, yb, sizeof ya);
  assert_memory_equal(dxa, dxb, sizeof dxa);
  size_t n;
  const hfc_nn_optim_param *pa = hfc_nn_gcn_params(a, &n), *pb = hfc_nn_gcn_params(b, &n);
  const hfc_nn_optim_param *pc = hfc_nn_gcn_params(c, &n);
  for (size_t t = 0; t < n; t++) {
    assert_memory_equal(pa[t].p, pb[t].p, pa[t].n * 4);
    assert_memory_equal(pa[t].g, pb[t].g, pa[t].n * 4);
  }
  /* Another seed gives other weights; a repeated pass on the same object the same results. */
  assert_true(memcmp(pa[0].p, pc[0].p, pa[0].n * 4) != 0);
  run_once(a, x, r, yb, dxb);
  assert_memory_equal(ya, yb, sizeof ya);
  assert_memory_equal(dxa, dxb, sizeof dxa);
  /* The parameter list round-trips through a checkpoint: c (other seed) then computes a's y. */
  const char *path = hfc_test_path("gcn.safetensors");
  HFC_ASSERT_OK(hfc_nn_ckpt_save(path, pa, n, NULL, NULL, 0));
  HFC_ASSERT_OK(hfc_nn_ckpt_load(path, pc, n, NULL, NULL));
  run_once(c, x, r, yb, dxb);
  assert_memory_equal(ya, yb, sizeof ya);
  hfc_nn_gcn_free(a);
  hfc_nn_gcn_free(b);
  hfc_nn_gcn_free(c);
  hfc_nn_graph_free(graph);
}

static void test_no_alloc(void **state) {
  (void)state;
#ifdef HAVE_MALLINFO2
  hfc_nn_graph *graph = make_grid();
  hfc_nn_gcn_opts o = {3, 8, 3, 2, 1, 1};
  hfc_nn_gcn *g;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &g));
  float x[NN * 3], r[NN * 3], y[NN * 3], dx[NN * 3];
  hfc_test_rng rng = {9};
  fill(x, NN * 3, &rng, 1);
  fill(r, NN * 3, &rng, 1);
  run_once(g, x, r, y, dx); /* warm-up: the OpenMP runtime may set itself up once */
  struct mallinfo2 before = mallinfo2();
  for (int i = 0; i < 3; i++) run_once(g, x, r, y, dx);
  struct mallinfo2 after = mallinfo2();
  /* Bytes in use and the arena size are unchanged (a sanitizer's allocator leaves both 0). */
  assert_int_equal(after.uordblks, before.uordblks);
  assert_int_equal(after.arena, before.arena);
  hfc_nn_gcn_free(g);
  hfc_nn_graph_free(graph);
#else
  skip();
#endif
}

/* Adam fits a smooth field of the grid coordinates, from the coordinates, with shared weights
 * (per-node biases alone could fit any target exactly). */
static void test_learn(void **state) {
  (void)state;
  hfc_nn_graph *graph = make_grid();
  hfc_nn_gcn_opts o = {3, 8, 3, 2, 0, 3};
  hfc_nn_gcn *g;
  HFC_ASSERT_OK(hfc_nn_gcn_create(graph, &o, &g));
  float x[NN * 3], t[NN * 3], y[NN * 3], dy[NN * 3];
  for (int i = 0; i < NN; i++) {
    double u = (double)(i % GW) / (GW - 1), v = (double)(i / GW) / (GH - 1);
    x[3 * i] = (float)u, x[3 * i + 1] = (float)v, x[3 * i + 2] = 1;
    t[3 * i] = (float)(0.5 * sin(3.14159265 * u) * cos(3.14159265 * v));
    t[3 * i + 1] = (float)(u * v - 0.25);
    t[3 * i + 2] = (float)(0.3 * (u - v));
  }
  size_t np;
  const hfc_nn_optim_param *p = hfc_nn_gcn_params(g, &np);
  hfc_nn_optim_opts oo = hfc_nn_optim_defaults(HFC_NN_ADAM);
  oo.lr = 1e-2;
  hfc_nn_optim *opt;
  HFC_ASSERT_OK(hfc_nn_optim_create(&oo, p, np, &opt));
  double first = 0, last = 0;
  const int n_steps = 300;
  for (int s = 0; s < n_steps; s++) {
    hfc_nn_gcn_zero_grad(g);
    HFC_ASSERT_OK(hfc_nn_gcn_forward(g, x, y));
    double l = 0;
    for (int i = 0; i < NN * 3; i++) {
      double e = (double)y[i] - t[i];
      l += e * e / (NN * 3);
      dy[i] = (float)(2 * e / (NN * 3));
    }
    if (s == 0) first = l;
    last = l;
    HFC_ASSERT_OK(hfc_nn_gcn_backward(g, dy, NULL));
    HFC_ASSERT_OK(hfc_nn_optim_step(opt, oo.lr));
  }
  print_message("gcn Adam fit: MSE %.4g -> %.4g after %d steps (ratio %.1f)\n", first, last,
                n_steps, first / last);
  assert_true(isfinite(last));
  assert_true(last < first / 10);
  hfc_nn_optim_free(opt);
  hfc_nn_gcn_free(g);
  hfc_nn_graph_free(graph);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_params),      cmocka_unit_test(test_gradcheck),
      cmocka_unit_test(test_determinism), cmocka_unit_test(test_no_alloc),
      cmocka_unit_test(test_learn),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
