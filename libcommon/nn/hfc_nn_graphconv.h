/* DDC-style graph convolution over a mesh or embedded-deformation graph.
 *
 * Aggregation matrix A (n_nodes x n_nodes, CSR): with d(i, j) the hop distance along the
 * adjacency lists (breadth-first, d(i, i) = 0) and K = k_rings,
 *   w(d) = (K + 1 - d) / (K + 1)   for d <= K, 0 beyond (1 for the node itself, linear falloff)
 *   A[i, j] = w(d(i, j)) / sum_{j' : d(i, j') <= K} w(d(i, j'))
 * so every row sums to 1 and an isolated node aggregates only itself (A[i, i] = 1). Columns in
 * a row are sorted ascending.
 *
 * Layer, for every batch item and node i (x [batch, n_nodes, c_in], y [batch, n_nodes, c_out]):
 *   z[i] = sum_j A[i, j] x[j]                     (z kept for backward, [batch, n_nodes, c_in])
 *   y[i] = z[i] W_i + b_i                          (row vector times matrix)
 * W_i = w[i] [c_in, c_out] per node (w [n_nodes, c_in, c_out]) or one shared W (w [c_in, c_out]);
 * b_i = b[i] per node (b [n_nodes, c_out]) or shared (b [c_out]); b may be NULL (no bias).
 * Backward (all outputs ACCUMULATE, any may be NULL):
 *   dW_i += sum_batch z[i]^T dy[i];  db_i += sum_batch dy[i];  dz[i] = dy[i] W_i^T;
 *   dx[j] += sum_i A[i, j] dz[i]     (through the stored transpose, a gather: deterministic)
 * The activation is a separate layer. */
#ifndef HFC_NN_GRAPHCONV_H
#define HFC_NN_GRAPHCONV_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_mesh.h"

typedef struct hfc_nn_graph {
  size_t n_nodes;
  int k_rings;
  uint32_t *row_offsets; /* [n_nodes + 1] */
  uint32_t *cols;        /* [row_offsets[n_nodes]] */
  float *vals;           /* A's entries */
  uint32_t *t_offsets;   /* the transpose, same sizes */
  uint32_t *t_cols;
  float *t_vals;
} hfc_nn_graph;

/* Symmetric adjacency without self-loops or duplicates, as CSR (the layout of
 * hfc_character's graph_edge_offsets / graph_edges). From polygon edges of a mesh (consecutive
 * corners of each face), or from an edge list edges[2 k], edges[2 k + 1]. *offsets
 * ([n_nodes + 1]) and *adj are owned by the caller (free()). Out-of-range indices: HFC_ERANGE. */
int hfc_nn_graph_adjacency_from_mesh(const hfc_mesh *m, uint32_t **offsets, uint32_t **adj);
int hfc_nn_graph_adjacency_from_edges(size_t n_nodes, const uint32_t *edges, size_t n_edges,
                                      uint32_t **offsets, uint32_t **adj);

/* Builds A from adjacency lists (borrowed; need not be symmetric: hops follow the lists).
 * k_rings >= 0 (0: identity). *out is owned by the caller: hfc_nn_graph_free. */
int hfc_nn_graph_create(size_t n_nodes, const uint32_t *adj_offsets, const uint32_t *adj,
                        int k_rings, hfc_nn_graph **out);
void hfc_nn_graph_free(hfc_nn_graph *g); /* NULL is a no-op */

typedef struct hfc_nn_graphconv_desc {
  int batch;
  int c_in, c_out;
  int per_node_weights; /* 1: w [n_nodes, c_in, c_out]; 0: w [c_in, c_out] */
  int per_node_bias;    /* 1: b [n_nodes, c_out]; 0: b [c_out] */
} hfc_nn_graphconv_desc;

/* Element counts of w and b for this graph. */
size_t hfc_nn_graphconv_n_weights(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d);
size_t hfc_nn_graphconv_n_bias(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d);

/* y = A x W + b (overwrites z and y). */
int hfc_nn_graphconv_forward(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d,
                             const float *x, const float *w, const float *b, float *z, float *y);
/* z from the forward pass; db is used only when the forward pass had a bias. */
int hfc_nn_graphconv_backward(const hfc_nn_graph *g, const hfc_nn_graphconv_desc *d,
                              const float *z, const float *w, const float *dy, float *dx,
                              float *dw, float *db);

#endif
