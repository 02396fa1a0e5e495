/* Graph convolution; the formulas are in hfc_nn_graphconv.h. */
#include "nn/hfc_nn_graphconv.h"

#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

int hfc_nn_graph_adjacency_from_edges(size_t n_nodes, const uint32_t *edges, size_t n_edges,
                                      uint32_t **offsets, uint32_t **adj) {
  int rc = 0;
  uint64_t *pairs = NULL;
  uint32_t *off = NULL, *nb = NULL;
  *offsets = NULL;
  *adj = NULL;
  HFC_RETURN_ERROR_IF(n_nodes >= UINT32_MAX, HFC_ERANGE, "graph: %zu nodes is too many", n_nodes);
  size_t np;
  HFC_RETURN_ERROR_IF(hfc_size_mul(n_edges, 2, &np) < 0, HFC_ENOMEM, "graph: too many edges");
  HFC_NEW_ARRAY(pairs, np);
  HFC_NEW_ZEROED(off, n_nodes + 1);
  if (!pairs || !off) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
  size_t k = 0;
  for (size_t e = 0; e < n_edges; e++) {
    uint32_t a = edges[2 * e], b = edges[2 * e + 1];
    if (a >= n_nodes || b >= n_nodes)
      HFC_FAIL_GOTO(rc, out_, HFC_ERANGE, "graph: edge %zu (%u, %u) names a node beyond %zu", e, a,
                    b, n_nodes);
    if (a == b) continue;
    pairs[k++] = (uint64_t)a << 32 | b;
    pairs[k++] = (uint64_t)b << 32 | a;
  }
  qsort(pairs, k, sizeof *pairs, cmp_u64);
  size_t u = 0;
  for (size_t i = 0; i < k; i++)
    if (u == 0 || pairs[i] != pairs[u - 1]) pairs[u++] = pairs[i];
  if (u > UINT32_MAX) HFC_FAIL_GOTO(rc, out_, HFC_ERANGE, "graph: too many edges");
  HFC_NEW_ARRAY(nb, u);
  if (!nb) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
  for (size_t i = 0; i < u; i++) {
    off[(pairs[i] >> 32) + 1]++;
    nb[i] = (uint32_t)pairs[i];
  }
  for (size_t i = 0; i < n_nodes; i++) off[i + 1] += off[i];
  *offsets = off;
  *adj = nb;
  off = NULL;
  nb = NULL;
out_:
  free(pairs);
  free(off);
  free(nb);
  return rc;
}

int hfc_nn_graph_adjacency_from_mesh(const hfc_mesh *m, uint32_t **offsets, uint32_t **adj) {
  size_t nc = hfc_mesh_n_corners(m);
  uint32_t *edges = NULL;
  HFC_NEW_ARRAY(edges, 2 * nc + 1);
  if (!edges) return HFC_ENOMEM;
  size_t k = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t s = m->face_offsets[f], e = m->face_offsets[f + 1];
    for (uint32_t c = s; c < e && e - s >= 2; c++) {
      edges[2 * k] = m->face_vertices[c];
      edges[2 * k + 1] = m->face_vertices[c + 1 < e ? c + 1 : s];
      k++;
    }
  }
  int rc = hfc_nn_graph_adjacency_from_edges(m->n_vertices, edges, k, offsets, adj);
  free(edges);
  return rc;
}

void hfc_nn_graph_free(hfc_nn_graph *g) {
  if (!g) return;
  free(g->row_offsets);
  free(g->cols);
  free(g->vals);
  free(g->t_offsets);
  free(g->t_cols);
  free(g->t_vals);
  free(g);
}

static int cmp_u32(const void *a, const void *b) {
  uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
  return x < y ? -1 : x > y;
}

int hfc_nn_graph_create(size_t n_nodes, const uint32_t *adj_offsets, const uint32_t *adj,
                        int k_rings, hfc_nn_graph **out) {
  int rc = 0;
  hfc_nn_graph *g = NULL;
  int *dist = NULL;
  uint32_t *queue = NULL, *rows = NULL;
  size_t cap = 0, nnz = 0;
  *out = NULL;
  HFC_RETURN_ERROR_IF(k_rings < 0 || k_rings > 64, HFC_EINVAL, "graph: k_rings %d outside [0, 64]",
                      k_rings);
  HFC_RETURN_ERROR_IF(n_nodes == 0 || n_nodes >= UINT32_MAX, HFC_EINVAL, "graph: %zu nodes", n_nodes);
  for (size_t i = 0; i < n_nodes; i++)
    HFC_RETURN_ERROR_IF(adj_offsets[i + 1] < adj_offsets[i], HFC_EINVAL,
                        "graph: adjacency offsets decrease at node %zu", i);
  for (size_t e = 0; e < adj_offsets[n_nodes]; e++)
    HFC_RETURN_ERROR_IF(adj[e] >= n_nodes, HFC_ERANGE, "graph: adjacency entry %zu names node %u of %zu",
                        e, adj[e], n_nodes);
  HFC_NEW_ZEROED(g, 1);
  HFC_NEW_ARRAY(dist, n_nodes);
  HFC_NEW_ARRAY(queue, n_nodes);
  if (!g || !dist || !queue) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
  g->n_nodes = n_nodes;
  g->k_rings = k_rings;
  HFC_NEW_ZEROED(g->row_offsets, n_nodes + 1);
  cap = n_nodes * 4 + 16;
  HFC_NEW_ARRAY(g->cols, cap);
  HFC_NEW_ARRAY(g->vals, cap);
  if (!g->row_offsets || !g->cols || !g->vals) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
  for (size_t i = 0; i < n_nodes; i++) dist[i] = -1;
  for (size_t i = 0; i < n_nodes; i++) {
    size_t head = 0, tail = 0;
    queue[tail++] = (uint32_t)i;
    dist[i] = 0;
    while (head < tail) {
      uint32_t v = queue[head++];
      if (dist[v] >= k_rings) continue;
      for (uint32_t e = adj_offsets[v]; e < adj_offsets[v + 1]; e++)
        if (dist[adj[e]] < 0) {
          dist[adj[e]] = dist[v] + 1;
          queue[tail++] = adj[e];
        }
    }
    qsort(queue, tail, sizeof *queue, cmp_u32);
    if (nnz + tail > cap) {
      size_t nc = cap * 2 > nnz + tail ? cap * 2 : nnz + tail;
      if (nc > UINT32_MAX) HFC_FAIL_GOTO(rc, out_, HFC_ERANGE, "graph: the %d-ring matrix is too large", k_rings);
      uint32_t *c2 = hfc_realloc_array(g->cols, nc, sizeof *c2);
      if (!c2) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
      g->cols = c2;
      float *v2 = hfc_realloc_array(g->vals, nc, sizeof *v2);
      if (!v2) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
      g->vals = v2;
      cap = nc;
    }
    double sum = 0;
    for (size_t t = 0; t < tail; t++) sum += (double)(k_rings + 1 - dist[queue[t]]) / (k_rings + 1);
    for (size_t t = 0; t < tail; t++) {
      g->cols[nnz + t] = queue[t];
      g->vals[nnz + t] = (float)((double)(k_rings + 1 - dist[queue[t]]) / (k_rings + 1) / sum);
      dist[queue[t]] = -1;
    }
    nnz += tail;
    g->row_offsets[i + 1] = (uint32_t)nnz;
  }
  /* Transpose by counting sort over columns; rows within a column stay ascending. */
  HFC_NEW_ZEROED(g->t_offsets, n_nodes + 1);
  HFC_NEW_ARRAY(g->t_cols, nnz);
  HFC_NEW_ARRAY(g->t_vals, nnz);
  HFC_NEW_ARRAY(rows, n_nodes + 1);
  if (!g->t_offsets || !g->t_cols || !g->t_vals || !rows)
    HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "graph: out of memory");
  for (size_t e = 0; e < nnz; e++) g->t_offsets[g->cols[e] + 1]++;
  for (size_t i = 0; i < n_nodes; i++) g->t_offsets[i + 1] += g->t_offsets[i];
  memcpy(rows, g->t_offsets, (n_nodes + 1) * sizeof *rows);
  for (size_t i = 0; i < n_nodes; i++)
    for (uint32_t e = g->row_offsets[i]; e < g->row_offsets[i + 1]; e++) {
      uint32_t pos = rows[g->cols[e]]++;
      g->t_cols[pos] = (uint32_t)i;
      g->t_vals[pos] = g->vals[e];
    }
  *out = g;
  g = NULL;
out_:
  free(dist);
  free(queue);
  free(rows);
  hfc_nn_graph_free(g);
  return rc;
}

size_t hfc_nn_graphconv_n_weights(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d) {
  return (d->per_node_weights ? g->n_nodes : 1) * (size_t)d->c_in * (size_t)d->c_out;
}

size_t hfc_nn_graphconv_n_bias(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d) {
  return (d->per_node_bias ? g->n_nodes : 1) * (size_t)d->c_out;
}

static int desc_check(const hfc_nn_graphconv_desc *d) {
  HFC_RETURN_ERROR_IF(d->batch <= 0 || d->c_in <= 0 || d->c_out <= 0, HFC_EINVAL,
                      "graph conv: batch %d, c_in %d, c_out %d must be positive", d->batch, d->c_in,
                      d->c_out);
  return 0;
}

int hfc_nn_graphconv_forward(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d,
                             const float *x, const float *w, const float *b, float *z, float *y) {
  HFC_FORWARD_IF_ERROR(desc_check(d));
  const size_t N = g->n_nodes, ci = (size_t)d->c_in, co = (size_t)d->c_out;
  const size_t rows = (size_t)d->batch * N;
#pragma omp parallel for schedule(static) if (rows * ci > 16384)
  for (size_t r = 0; r < rows; r++) {
    size_t bi = r / N, i = r % N;
    const float *xb = x + bi * N * ci;
    float *zr = z + r * ci;
    for (size_t c = 0; c < ci; c++) zr[c] = 0;
    for (uint32_t e = g->row_offsets[i]; e < g->row_offsets[i + 1]; e++) {
      const float a = g->vals[e], *xj = xb + (size_t)g->cols[e] * ci;
      for (size_t c = 0; c < ci; c++) zr[c] += a * xj[c];
    }
    const float *W = w + (d->per_node_weights ? i * ci * co : 0);
    float *yr = y + r * co;
    if (b) {
      const float *br = b + (d->per_node_bias ? i * co : 0);
      for (size_t o = 0; o < co; o++) yr[o] = br[o];
    } else {
      for (size_t o = 0; o < co; o++) yr[o] = 0;
    }
    for (size_t c = 0; c < ci; c++) {
      const float zc = zr[c], *Wr = W + c * co;
      for (size_t o = 0; o < co; o++) yr[o] += zc * Wr[o];
    }
  }
  return 0;
}

int hfc_nn_graphconv_backward(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d,
                              const float *z, const float *w, const float *dy, float *dx,
                              float *dw, float *db) {
  HFC_FORWARD_IF_ERROR(desc_check(d));
  const size_t N = g->n_nodes, ci = (size_t)d->c_in, co = (size_t)d->c_out, B = (size_t)d->batch;
  int rc = 0;
  float *dz = NULL;
  /* Parameter gradients: per-node ones are independent per node; shared ones sum over nodes in
   * a fixed order on one thread per output element block. */
  if (dw) {
    if (d->per_node_weights) {
#pragma omp parallel for schedule(static) if (N * ci * co > 16384)
      for (size_t i = 0; i < N; i++)
        for (size_t bi = 0; bi < B; bi++) {
          const float *zr = z + (bi * N + i) * ci, *g2 = dy + (bi * N + i) * co;
          float *dW = dw + i * ci * co;
          for (size_t c = 0; c < ci; c++)
            for (size_t o = 0; o < co; o++) dW[c * co + o] += zr[c] * g2[o];
        }
    } else {
#pragma omp parallel for schedule(static) if (N * ci * co > 16384)
      for (size_t c = 0; c < ci; c++)
        for (size_t r = 0; r < B * N; r++) {
          const float zc = z[r * ci + c], *g2 = dy + r * co;
          for (size_t o = 0; o < co; o++) dw[c * co + o] += zc * g2[o];
        }
    }
  }
  if (db) {
    for (size_t r = 0; r < B * N; r++) {
      float *dbr = db + (d->per_node_bias ? (r % N) * co : 0);
      for (size_t o = 0; o < co; o++) dbr[o] += dy[r * co + o];
    }
  }
  if (!dx) return 0;
  HFC_NEW_ARRAY(dz, B * N * ci);
  if (!dz) return HFC_ENOMEM;
#pragma omp parallel for schedule(static) if (B * N * ci * co > 16384)
  for (size_t r = 0; r < B * N; r++) {
    size_t i = r % N;
    const float *W = w + (d->per_node_weights ? i * ci * co : 0), *g2 = dy + r * co;
    for (size_t c = 0; c < ci; c++) {
      float acc = 0;
      for (size_t o = 0; o < co; o++) acc += g2[o] * W[c * co + o];
      dz[r * ci + c] = acc;
    }
  }
#pragma omp parallel for schedule(static) if (B * N * ci > 16384)
  for (size_t r = 0; r < B * N; r++) {
    size_t bi = r / N, j = r % N;
    float *dxr = dx + r * ci;
    for (uint32_t e = g->t_offsets[j]; e < g->t_offsets[j + 1]; e++) {
      const float a = g->t_vals[e], *dzi = dz + (bi * N + g->t_cols[e]) * ci;
      for (size_t c = 0; c < ci; c++) dxr[c] += a * dzi[c];
    }
  }
  free(dz);
  return rc;
}
