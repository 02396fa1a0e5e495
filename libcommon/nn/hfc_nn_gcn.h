/* The GCN stack of DisplaceNet (METHOD.md section 3): DDC-style graph convolutions
 * (nn/hfc_nn_graphconv.h) on a mesh graph mapping per-node features x [N, c_in] to y [N, c_out].
 *
 * With conv(.) = A (.) W + b over the graph's K-ring matrix A and ELU(s) = s for s > 0,
 * exp(s) - 1 otherwise (alpha 1):
 *   r_0     = ELU(in(x))                                   in:  c_in -> c_hidden
 *   r_{k+1} = ELU(r_k + blockk.conv2(ELU(blockk.conv1(r_k))))   k = 0 .. n_blocks - 1,
 *                                                          both convs c_hidden -> c_hidden
 *   y       = out(r_{n_blocks})                            out: c_hidden -> c_out, no activation
 * per_node = 1: every conv has per-node weights [N, c_in, c_out] and per-node biases [N, c_out]
 * (DDC); 0: one shared [c_in, c_out] and [c_out] per conv.
 *
 * Initialisation (deterministic in seed; one counter-based stream per tensor, keyed by its
 * name through hfc_nn_stream_of, so every node's W_i is drawn independently): in and
 * blockk.conv1 (followed by ELU) He-uniform U(-b, b), b = sqrt(2) sqrt(3 / c_in);
 * blockk.conv2 and out Xavier-uniform, b = sqrt(6 / (c_in + c_out)); biases 0.
 *
 * Every buffer (activations for backward, gradients, scratch) is allocated at create; forward
 * and backward allocate nothing. Batch size 1; not thread-safe per object (the convs themselves
 * use OpenMP and are deterministic for any thread count). */
#ifndef HFC_NN_GCN_H
#define HFC_NN_GCN_H

#include <stddef.h>
#include <stdint.h>

#include "nn/hfc_nn_graphconv.h"
#include "nn/hfc_nn_optim.h"

typedef struct hfc_nn_gcn_opts {
  int c_in, c_hidden, c_out; /* >= 1 */
  int n_blocks;              /* >= 0 residual blocks */
  int per_node;              /* 1: per-node weights and biases; 0: shared */
  uint64_t seed;
} hfc_nn_gcn_opts;

typedef struct hfc_nn_gcn hfc_nn_gcn;

/* Checks opts (HFC_EINVAL naming the field). */
int hfc_nn_gcn_opts_check(const hfc_nn_gcn_opts *opts);

/* graph is borrowed and must outlive the stack. Gradients start at zero.
 * *out is owned by the caller: hfc_nn_gcn_free. */
int hfc_nn_gcn_create(const hfc_nn_graph *graph, const hfc_nn_gcn_opts *opts, hfc_nn_gcn **out);
void hfc_nn_gcn_free(hfc_nn_gcn *g); /* NULL is a no-op */

/* x [N, c_in] and y [N, c_out], borrowed, row-major (node-major). Keeps what backward needs. */
int hfc_nn_gcn_forward(hfc_nn_gcn *g, const float *x, float *y);
/* Backward of the last forward: dy [N, c_out]; dx [N, c_in] is OVERWRITTEN with dL/dx (NULL:
 * not wanted); every parameter gradient ACCUMULATES (call hfc_nn_gcn_zero_grad between steps).
 * HFC_EINVAL when no forward pass came first. */
int hfc_nn_gcn_backward(hfc_nn_gcn *g, const float *dy, float *dx);
void hfc_nn_gcn_zero_grad(hfc_nn_gcn *g);

/* The parameter tensors, in the order in.weight, in.bias, block0.conv1.weight,
 * block0.conv1.bias, block0.conv2.weight, block0.conv2.bias, block1..., out.weight, out.bias
 * (2 n_blocks + 2 convs, two tensors each). Shapes: weight [N, c_in, c_out] (per_node) or
 * [c_in, c_out], bias [N, c_out] or [c_out]; lr_mult 1, weight_decay 1 (as PyTorch's
 * model.parameters()). The array, names, values and gradients are borrowed from g (valid while
 * it lives); values may be written (optimiser steps, checkpoint loads). */
const hfc_nn_optim_param *hfc_nn_gcn_params(hfc_nn_gcn *g, size_t *n_params);
/* Total number of trainable floats. */
size_t hfc_nn_gcn_n_weights(const hfc_nn_gcn *g);
/* Borrowed. */
const hfc_nn_gcn_opts *hfc_nn_gcn_get_opts(const hfc_nn_gcn *g);
const hfc_nn_graph *hfc_nn_gcn_get_graph(const hfc_nn_gcn *g);

#endif
