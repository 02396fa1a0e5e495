/* Unit tests of nn/hfc_nn_graphconv: adjacency from a mesh and an edge list, K-ring weights and
 * row sums, and finite-difference gradient checks (per-node and shared weights, isolated nodes). */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"
#include "nn/hfc_nn_graphconv.h"

/* A path 0-1-2-3-4 plus a triangle 5-6-7 and isolated node 8. */
static hfc_nn_graph *make_graph(int k) {
  const uint32_t edges[] = {0, 1, 1, 2, 2, 3, 3, 4, 5, 6, 6, 7, 7, 5, 2, 1};
  uint32_t *off, *adj;
  HFC_ASSERT_OK(hfc_nn_graph_adjacency_from_edges(9, edges, 8, &off, &adj));
  hfc_nn_graph *g;
  HFC_ASSERT_OK(hfc_nn_graph_create(9, off, adj, k, &g));
  free(off);
  free(adj);
  return g;
}

static float entry(const hfc_nn_graph *g, uint32_t i, uint32_t j) {
  for (uint32_t e = g->row_offsets[i]; e < g->row_offsets[i + 1]; e++)
    if (g->cols[e] == j) return g->vals[e];
  return 0;
}

static void test_matrix(void **state) {
  (void)state;
  hfc_nn_graph *g = make_graph(2);
  /* Rows sum to 1. */
  for (uint32_t i = 0; i < 9; i++) {
    double s = 0;
    for (uint32_t e = g->row_offsets[i]; e < g->row_offsets[i + 1]; e++) s += g->vals[e];
    HFC_ASSERT_NEAR(s, 1.0, 1e-6);
  }
  /* Node 0, K = 2: itself w 1, node 1 w 2/3, node 2 w 1/3; sum 2. */
  HFC_ASSERT_NEAR(entry(g, 0, 0), 0.5, 1e-7);
  HFC_ASSERT_NEAR(entry(g, 0, 1), 1.0 / 3, 1e-7);
  HFC_ASSERT_NEAR(entry(g, 0, 2), 1.0 / 6, 1e-7);
  HFC_ASSERT_NEAR(entry(g, 0, 3), 0, 0);
  /* Node 2: itself 1, 1 and 3 at 2/3, 0 and 4 at 1/3: sum 3. */
  HFC_ASSERT_NEAR(entry(g, 2, 2), 1.0 / 3, 1e-7);
  HFC_ASSERT_NEAR(entry(g, 2, 4), 1.0 / 9, 1e-7);
  /* Isolated node aggregates only itself; components stay apart. */
  assert_int_equal(g->row_offsets[9] - g->row_offsets[8], 1);
  HFC_ASSERT_NEAR(entry(g, 8, 8), 1.0, 0);
  HFC_ASSERT_NEAR(entry(g, 5, 0), 0, 0);
  /* Transpose agrees. */
  for (uint32_t j = 0; j < 9; j++)
    for (uint32_t e = g->t_offsets[j]; e < g->t_offsets[j + 1]; e++)
      HFC_ASSERT_NEAR(g->t_vals[e], entry(g, g->t_cols[e], j), 0);
  assert_int_equal(g->t_offsets[9], g->row_offsets[9]);
  hfc_nn_graph_free(g);
  g = make_graph(0);
  assert_int_equal(g->row_offsets[9], 9); /* identity */
  hfc_nn_graph_free(g);
  uint32_t *off, *adj;
  const uint32_t bad[] = {0, 9};
  HFC_ASSERT_FAILS_WITH(hfc_nn_graph_adjacency_from_edges(9, bad, 1, &off, &adj), "beyond 9");
}

static void test_from_mesh(void **state) {
  (void)state;
  /* Two triangles sharing edge 1-2 and a quad: 0-1-2, 1-3-2, 4-5-6-7. */
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(8, 3, 10, 0, &m));
  const uint32_t fo[] = {0, 3, 6, 10}, fv[] = {0, 1, 2, 1, 3, 2, 4, 5, 6, 7};
  memcpy(m->face_offsets, fo, sizeof fo);
  memcpy(m->face_vertices, fv, sizeof fv);
  uint32_t *off, *adj;
  HFC_ASSERT_OK(hfc_nn_graph_adjacency_from_mesh(m, &off, &adj));
  const uint32_t want_off[] = {0, 2, 5, 8, 10, 12, 14, 16, 18};
  assert_memory_equal(off, want_off, sizeof want_off);
  const uint32_t want_adj1[] = {0, 2, 3};
  assert_memory_equal(adj + 2, want_adj1, sizeof want_adj1);
  assert_int_equal(adj[off[4]], 5); /* quad: 4 links 5 and 7, not 6 */
  assert_int_equal(adj[off[4] + 1], 7);
  free(off);
  free(adj);
  hfc_mesh_free(m);
}

static double g_max_rel;

static double loss(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d, const float *x,
                   const float *w, const float *b, const float *r) {
  size_t nz = (size_t)d->batch * g->n_nodes * d->c_in, ny = (size_t)d->batch * g->n_nodes * d->c_out;
  float *z = malloc(nz * 4), *y = malloc(ny * 4);
  HFC_ASSERT_OK(hfc_nn_graphconv_forward(g, d, x, w, b, z, y));
  double l = 0;
  for (size_t i = 0; i < ny; i++) l += (double)r[i] * y[i];
  free(z);
  free(y);
  return l;
}

static void fd_check(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d, float *x, float *w,
                     float *b, const float *r, float *arr, size_t n, const float *analytic,
                     const char *what) {
  const float h = 1e-2f;
  for (size_t i = 0; i < n; i++) {
    float keep = arr[i];
    arr[i] = keep + h;
    double lp = loss(g, d, x, w, b, r);
    arr[i] = keep - h;
    double lm = loss(g, d, x, w, b, r);
    arr[i] = keep;
    double num = (lp - lm) / (2 * h), err = fabs(num - analytic[i]), sc = fmax(1.0, fabs(num));
    g_max_rel = fmax(g_max_rel, err / sc);
    if (err > 1e-3 * sc) fail_msg("%s[%zu]: analytic %.7g numeric %.7g", what, i, analytic[i], num);
  }
}

static void gradcheck(int per_node_w, int per_node_b, int with_bias) {
  hfc_nn_graph *g = make_graph(2);
  hfc_nn_graphconv_desc d = {2, 3, 4, per_node_w, per_node_b};
  size_t N = g->n_nodes, nx = 2 * N * 3, ny = 2 * N * 4;
  size_t nw = hfc_nn_graphconv_n_weights(g, &d), nb = hfc_nn_graphconv_n_bias(g, &d);
  assert_int_equal(nw, (per_node_w ? N : 1) * 12);
  float *x = malloc(nx * 4), *w = malloc(nw * 4), *b = malloc(nb * 4), *r = malloc(ny * 4);
  float *z = malloc(nx * 4), *y = malloc(ny * 4);
  float *dx = calloc(nx, 4), *dw = calloc(nw, 4), *db = calloc(nb, 4);
  hfc_test_rng rng = {(uint64_t)(1 + per_node_w * 2 + per_node_b * 4 + with_bias * 8)};
  for (size_t i = 0; i < nx; i++) x[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  for (size_t i = 0; i < nw; i++) w[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  for (size_t i = 0; i < nb; i++) b[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  for (size_t i = 0; i < ny; i++) r[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  float *bb = with_bias ? b : NULL;
  HFC_ASSERT_OK(hfc_nn_graphconv_forward(g, &d, x, w, bb, z, y));
  HFC_ASSERT_OK(hfc_nn_graphconv_backward(g, &d, z, w, r, dx, dw, with_bias ? db : NULL));
  g_max_rel = 0;
  fd_check(g, &d, x, w, bb, r, x, nx, dx, "dx");
  fd_check(g, &d, x, w, bb, r, w, nw, dw, "dw");
  if (with_bias) fd_check(g, &d, x, w, bb, r, b, nb, db, "db");
  /* The isolated node 8: y = x W_8 + b_8 exactly. */
  const float *W8 = w + (per_node_w ? 8 * 12 : 0);
  for (int o = 0; o < 4; o++) {
    double want = with_bias ? b[(per_node_b ? 8 * 4 : 0) + o] : 0;
    for (int c = 0; c < 3; c++) want += x[8 * 3 + c] * W8[c * 4 + o];
    HFC_ASSERT_NEAR(y[8 * 4 + o], want, 1e-6);
  }
  print_message("graph conv (per-node W %d, per-node b %d, bias %d): max relative error %.3g\n",
                per_node_w, per_node_b, with_bias, g_max_rel);
  free(x); free(w); free(b); free(r); free(z); free(y); free(dx); free(dw); free(db);
  hfc_nn_graph_free(g);
}

static void test_gradcheck(void **state) {
  (void)state;
  gradcheck(1, 1, 1);
  gradcheck(0, 0, 1);
  gradcheck(1, 0, 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_matrix),
      cmocka_unit_test(test_from_mesh),
      cmocka_unit_test(test_gradcheck),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
