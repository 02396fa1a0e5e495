/* Layers: a small ops table plus a pointer to the layer's own state (STYLE.md, "Neural networks
 * in C"). The network container (hfc_nn_net.h) drives them; this header is for code that writes a
 * new layer kind, calls a layer directly (tests), or walks parameters (optimisers, init,
 * safetensors, all-reduce).
 *
 * Conventions for every layer:
 * - Activations are hfc_nn_tensor views (NCHW; linear/flatten give {n, features}).
 * - setup() is called with the input shapes (data may be NULL); it sets the output shape and, when
 *   ws is not NULL, takes its per-batch-size workspace from that arena. It is called once at build
 *   time (batch 1, ws NULL: shape inference) and again whenever the input shape changes. Only
 *   setup may allocate; forward and backward never do.
 * - forward() overwrites out. train != 0 selects training behaviour (batch norm statistics).
 * - backward() gets the forward inputs and output and dout = dL/dout; it OVERWRITES din[i]
 *   (din[i] == NULL: that input needs no gradient) and ADDS the parameter gradients into each
 *   parameter's grad: gradients accumulate across backward calls until zeroed
 *   (hfc_nn_net_zero_grad), as in PyTorch.
 * - params() lists the parameters and buffers with names local to the layer ("weight",
 *   "running_mean"); the net prefixes the layer name ("layer1.0.bn1.running_mean"). */
#ifndef HFC_NN_LAYER_H
#define HFC_NN_LAYER_H

#include <stddef.h>
#include <stdint.h>

#include "nn/hfc_nn_tensor.h"

#define HFC_NN_NAME_MAX 128
/* Most elements one parameter tensor may have (2^27 floats = 512 MiB, 4x VGG-16's largest): a
 * config asking for more is rejected with a message rather than attempting the allocation. */
#define HFC_NN_MAX_PARAM_NUMEL ((size_t)1 << 27)

/* One named parameter or buffer. The memory is owned by the layer and stays at the same address
 * for the layer's lifetime (optimisers and loaders may keep these pointers). */
typedef struct hfc_nn_param {
  char name[HFC_NN_NAME_MAX]; /* PyTorch state_dict name */
  float *value;               /* float32 data, or NULL when value_i64 is set */
  float *grad;                /* same size as value; NULL for buffers */
  int64_t *value_i64;         /* int64 buffers (batch norm's num_batches_tracked), else NULL */
  int ndim;                   /* 0 for a scalar (num_batches_tracked), else 1..4 */
  int shape[HFC_NN_MAX_DIMS];
  size_t numel;
  int trainable;       /* 1: weight with a gradient; 0: buffer (running statistics) */
  int fan_in, fan_out; /* for He/Xavier init: PyTorch's _calculate_fan_in_and_fan_out; 0 if n/a */
} hfc_nn_param;

typedef struct hfc_nn_layer_ops {
  const char *kind; /* "conv", "bn", ... (the config keyword) */
  int (*setup)(void *state, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
               hfc_nn_arena *ws);
  int (*forward)(void *state, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out, int train);
  int (*backward)(void *state, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                  const hfc_nn_tensor *dout, hfc_nn_tensor *din);
  /* Writes up to cap entries (names local), returns the total count. NULL: no parameters. */
  int (*params)(void *state, hfc_nn_param *out, int cap);
  void (*free)(void *state); /* frees the state and everything it owns */
} hfc_nn_layer_ops;

typedef struct hfc_nn_layer {
  const hfc_nn_layer_ops *ops; /* static */
  void *state;                 /* owned by the layer: ops->free */
} hfc_nn_layer;

/* One key=value option of a config line. */
typedef struct hfc_nn_opt {
  const char *key, *value;
  int used; /* set by the option getters, so unknown keys can be reported */
} hfc_nn_opt;

typedef struct hfc_nn_layer_args {
  const char *where; /* "net.cfg:12" for messages */
  hfc_nn_opt *opts;
  int n_opts;
  int n_in;
  const hfc_nn_tensor *in; /* input shapes at batch 1 (data NULL) */
} hfc_nn_layer_args;

/* Creates a layer of `kind` from config options; its parameters are allocated and initialised
 * to PyTorch's defaults where they are constants (norm weight 1, bias 0, running_var 1), else 0
 * (call an init routine). Fails with HFC_EINVAL and a message starting with a->where on an
 * unknown kind, an unknown or malformed option, or inputs the kind cannot take. */
int hfc_nn_layer_create(const char *kind, hfc_nn_layer_args *a, hfc_nn_layer *out);
void hfc_nn_layer_free(hfc_nn_layer *l); /* NULL or empty is a no-op */
/* The kinds hfc_nn_layer_create knows, NULL-terminated (static). */
const char *const *hfc_nn_layer_kinds(void);

/* Option getters for layer constructors: the value of key, or def when absent. HFC_EINVAL with a
 * message naming a->where and the key when the value does not parse or is out of [lo, hi]. */
int hfc__nn_opt_int(hfc_nn_layer_args *a, const char *key, int def, int lo, int hi, int *out);
int hfc__nn_opt_float(hfc_nn_layer_args *a, const char *key, float def, float *out);
const char *hfc__nn_opt_str(hfc_nn_layer_args *a, const char *key, const char *def);
/* Fills p's metadata; value/grad given. */
void hfc__nn_param_set(hfc_nn_param *p, const char *name, float *value, float *grad, int ndim,
                       const int *shape, int trainable, int fan_in, int fan_out);

/* Constructors, one per kind (hfc_nn_layer_*.c). */
int hfc__nn_conv_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_bn_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_gn_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_relu_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_leakyrelu_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_elu_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_maxpool_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_avgpool_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_gap_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_upsample_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_linear_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_add_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_concat_create(hfc_nn_layer_args *a, hfc_nn_layer *out);
int hfc__nn_flatten_create(hfc_nn_layer_args *a, hfc_nn_layer *out);

#endif
