/* A network: a DAG of layers with named outputs, built from a small text config or from C.
 *
 * Values: the network input is the value "input"; every layer's output is the value named after
 * the layer. A layer reads one or more earlier values (by default the previous layer's output),
 * so residual additions and U-Net skip concatenations are plain edges. Layers run in the order
 * they were added (which is a topological order, since inputs must already exist).
 *
 * Memory: parameters are allocated when a layer is added and never move. Activations, their
 * gradients and layer workspaces live in one arena, laid out on the first forward for an input
 * shape and reused for every later call with that shape: after the first training step,
 * forward/backward/zero_grad do not allocate (a new batch size re-plans, which allocates).
 *
 * Config format (docs/nn.md): one layer per line,
 *   input c=3 h=64 w=64
 *   conv name=conv1 out=64 k=7 s=2 p=3 bias=0
 *   bn name=bn1
 *   relu
 *   add name=res in=a,b        (or positional: add a b)
 *   output res                 (default: the last layer)
 * '#' starts a comment. Parameters are named "<layer name>.<local name>" (PyTorch state_dict). */
#ifndef HFC_NN_NET_H
#define HFC_NN_NET_H

#include <stdint.h>

#include "nn/hfc_nn_layer.h"
#include "nn/hfc_nn_tensor.h"

typedef struct hfc_nn_net hfc_nn_net;

/* An empty network whose input is {batch, sample_shape...}: ndim 1 ({features}) or 3 ({c, h, w}).
 * *out owned by the caller: hfc_nn_net_free. */
int hfc_nn_net_create(int ndim, const int *sample_shape, hfc_nn_net **out);
void hfc_nn_net_free(hfc_nn_net *net); /* NULL is a no-op */

/* Appends a layer. name NULL or "" gives "<kind><index>"; inputs NULL (n_inputs 0) reads the
 * previous layer's output (or "input"). opts is read (keys marked used); where ("net.cfg:12")
 * prefixes error messages. The output becomes the last layer unless set_output is called. */
int hfc_nn_net_add(hfc_nn_net *net, const char *kind, const char *name, const char *const *inputs,
                   int n_inputs, hfc_nn_opt *opts, int n_opts, const char *where);
int hfc_nn_net_set_output(hfc_nn_net *net, const char *name);

/* Parses a config text; source names it in messages ("resnet18.cfg:12: conv: unknown option
 * 'x'"). *out owned by the caller. Parameters are zero / PyTorch constants: call an init. */
int hfc_nn_net_parse(const char *text, const char *source, hfc_nn_net **out);
int hfc_nn_net_load(const char *path, hfc_nn_net **out);

/* PyTorch's default initialisation of every parameter with fan_in > 0: U(-1/sqrt(fan_in),
 * 1/sqrt(fan_in)), from a splitmix64 stream seeded with seed, parameters in list order. */
void hfc_nn_net_init_default(hfc_nn_net *net, uint64_t seed);

/* Forward pass. x: {n, sample_shape...}, borrowed until the next forward (backward reads it).
 * *y is borrowed, valid until the next forward. train selects batch statistics in bn. */
int hfc_nn_net_forward(hfc_nn_net *net, const hfc_nn_tensor *x, int train, const hfc_nn_tensor **y);
/* Backward pass from dy = dL/dy (the output's shape, numel floats): adds every parameter's
 * gradient into its grad. Needs a forward with the same input first. */
int hfc_nn_net_backward(hfc_nn_net *net, const float *dy);
/* Sets every trainable parameter's grad to 0. */
void hfc_nn_net_zero_grad(hfc_nn_net *net);
/* When on, backward also computes dL/dx, returned by input_grad (borrowed; NULL when off). */
void hfc_nn_net_set_input_grad(hfc_nn_net *net, int on);
const hfc_nn_tensor *hfc_nn_net_input_grad(const hfc_nn_net *net);

/* Parameters and buffers, in layer order then the layer's order (PyTorch's state_dict order for
 * the builders' networks). Borrowed; value/grad may be written. */
int hfc_nn_net_n_params(const hfc_nn_net *net);
hfc_nn_param *hfc_nn_net_param(hfc_nn_net *net, int i);
hfc_nn_param *hfc_nn_net_find_param(hfc_nn_net *net, const char *name); /* NULL if absent */
/* The value called name after a forward (borrowed; NULL when unknown or not computed). */
const hfc_nn_tensor *hfc_nn_net_value(const hfc_nn_net *net, const char *name);
/* The output's shape at batch 1 (data NULL; borrowed), known right after building. */
const hfc_nn_tensor *hfc_nn_net_output_shape(const hfc_nn_net *net);
/* Number of layers, and the activation arena (for memory figures and tests). */
int hfc_nn_net_n_layers(const hfc_nn_net *net);
const hfc_nn_arena *hfc_nn_net_arena(const hfc_nn_net *net);

/* Profiling (hfc-nn bench --profile): when on, forward and backward add each layer's wall time
 * (backward including the summing of fan-out gradients) to per-layer counters; turning it on or
 * off clears them. Costs two clock reads per layer call. */
void hfc_nn_net_set_profile(hfc_nn_net *net, int on);
/* Layer i's name and kind (borrowed, static/owned by net) and its accumulated seconds; any
 * output pointer may be NULL. HFC_ERANGE for i outside [0, n_layers). */
int hfc_nn_net_layer_info(const hfc_nn_net *net, int i, const char **name, const char **kind,
                          double *fwd_s, double *bwd_s);

#endif
