/* Element-wise and shape layers: relu, leakyrelu (slope, default 0.01), elu (alpha, default 1),
 * add (any number of equal-shaped inputs), concat (along channels, dim 1), flatten ({n, rest}).
 * No parameters; every output element is written by one thread. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_layer.h"

enum { ACT_RELU, ACT_LEAKY, ACT_ELU, OP_ADD, OP_CONCAT, OP_FLATTEN };

typedef struct elem_state {
  int op;
  float alpha;
} elem_state;

static void elem_free(void *st) { free(st); }

static int same_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                      hfc_nn_arena *ws) {
  *out = in[0];
  out->data = NULL;
  out->owned = 0;
  return HFC_OK;
}

static int act_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out, int train) {
  const elem_state *s = st;
  const float *restrict x = in[0].data;
  float *restrict y = out->data;
  long n = (long)in[0].numel;
  float al = s->alpha;
  switch (s->op) {
    case ACT_RELU:
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) y[i] = x[i] > 0.0f ? x[i] : 0.0f;
      break;
    case ACT_LEAKY:
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) y[i] = x[i] > 0.0f ? x[i] : al * x[i];
      break;
    default:
#pragma omp parallel for schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) y[i] = x[i] > 0.0f ? x[i] : al * expm1f(x[i]);
      break;
  }
  return HFC_OK;
}

static int act_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                        const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  const elem_state *s = st;
  if (!din[0].data) return HFC_OK;
  const float *restrict x = in[0].data, *restrict y = out->data, *restrict dy = dout->data;
  float *restrict dx = din[0].data;
  long n = (long)in[0].numel;
  float al = s->alpha;
  switch (s->op) {
    case ACT_RELU:
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) {
        float g = dy[i]; /* loaded unconditionally, so the select vectorises */
        dx[i] = x[i] > 0.0f ? g : 0.0f;
      }
      break;
    case ACT_LEAKY:
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) {
        float g = dy[i];
        dx[i] = x[i] > 0.0f ? g : al * g;
      }
      break;
    default: /* d/dx alpha (e^x - 1) = alpha e^x = y + alpha */
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long i = 0; i < n; i++) dx[i] = x[i] > 0.0f ? dy[i] : dy[i] * (y[i] + al);
      break;
  }
  return HFC_OK;
}

static const hfc_nn_layer_ops relu_ops = {"relu",       same_setup, act_forward,
                                          act_backward, NULL,       elem_free};
static const hfc_nn_layer_ops leaky_ops = {"leakyrelu",  same_setup, act_forward,
                                           act_backward, NULL,       elem_free};
static const hfc_nn_layer_ops elu_ops = {"elu",        same_setup, act_forward,
                                         act_backward, NULL,       elem_free};

static int make(hfc_nn_layer_args *a, hfc_nn_layer *out, const hfc_nn_layer_ops *ops, int op,
                int n_in_exact, const char *alpha_key, float alpha_def) {
  if (n_in_exact > 0)
    HFC_RETURN_ERROR_IF(a->n_in != n_in_exact, HFC_EINVAL, "%s: %s takes %d input(s), got %d",
                        a->where, ops->kind, n_in_exact, a->n_in);
  elem_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  s->op = op;
  if (alpha_key) {
    int rc = hfc__nn_opt_float(a, alpha_key, alpha_def, &s->alpha);
    if (rc < 0) {
      free(s);
      return rc;
    }
  }
  out->ops = ops;
  out->state = s;
  return HFC_OK;
}

int hfc__nn_relu_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return make(a, out, &relu_ops, ACT_RELU, 1, NULL, 0.0f);
}
int hfc__nn_leakyrelu_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return make(a, out, &leaky_ops, ACT_LEAKY, 1, "slope", 0.01f);
}
int hfc__nn_elu_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return make(a, out, &elu_ops, ACT_ELU, 1, "alpha", 1.0f);
}

/* ---- add ---- */

static int add_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                     hfc_nn_arena *ws) {
  for (int i = 1; i < n_in; i++)
    HFC_RETURN_ERROR_IF(!hfc_nn_tensor_same_shape(&in[0], &in[i]), HFC_EMISMATCH,
                        "add: input %d has a different shape from input 0", i);
  return same_setup(st, n_in, in, out, ws);
}

static int add_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out, int train) {
  long n = (long)out->numel;
  float *y = out->data;
  if (n_in == 2) { /* the residual case, vectorised */
    const float *restrict a = in[0].data, *restrict b = in[1].data;
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
    for (long i = 0; i < n; i++) y[i] = a[i] + b[i];
    return HFC_OK;
  }
#pragma omp parallel for schedule(static) if (n >= HFC__NN_PAR_MIN)
  for (long i = 0; i < n; i++) {
    float v = in[0].data[i];
    for (int k = 1; k < n_in; k++) v += in[k].data[i];
    y[i] = v;
  }
  return HFC_OK;
}

static int add_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                        const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  for (int k = 0; k < n_in; k++)
    if (din[k].data) memcpy(din[k].data, dout->data, sizeof(float) * dout->numel);
  return HFC_OK;
}

static const hfc_nn_layer_ops add_ops = {"add",        add_setup, add_forward,
                                         add_backward, NULL,      elem_free};

int hfc__nn_add_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  HFC_RETURN_ERROR_IF(a->n_in < 2, HFC_EINVAL, "%s: add needs at least 2 inputs, got %d", a->where,
                      a->n_in);
  for (int i = 1; i < a->n_in; i++)
    HFC_RETURN_ERROR_IF(!hfc_nn_tensor_same_shape(&a->in[0], &a->in[i]), HFC_EINVAL,
                        "%s: add: input %d has a different shape from input 0", a->where, i);
  return make(a, out, &add_ops, OP_ADD, 0, NULL, 0.0f);
}

/* ---- concat (dim 1) ---- */

static int concat_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                        hfc_nn_arena *ws) {
  int shape[HFC_NN_MAX_DIMS];
  memcpy(shape, in[0].shape, sizeof shape);
  HFC_RETURN_ERROR_IF(in[0].ndim < 2, HFC_EINVAL, "concat: inputs need a channel dimension");
  for (int i = 1; i < n_in; i++) {
    HFC_RETURN_ERROR_IF(in[i].ndim != in[0].ndim, HFC_EMISMATCH,
                        "concat: input %d has %d dimensions, input 0 has %d", i, in[i].ndim,
                        in[0].ndim);
    for (int d = 0; d < in[0].ndim; d++)
      HFC_RETURN_ERROR_IF(d != 1 && in[i].shape[d] != in[0].shape[d], HFC_EMISMATCH,
                          "concat: input %d has size %d in dimension %d, input 0 has %d", i,
                          in[i].shape[d], d, in[0].shape[d]);
    shape[1] += in[i].shape[1];
  }
  out->data = NULL;
  out->owned = 0;
  return hfc_nn_tensor_set_shape(out, in[0].ndim, shape);
}

static size_t inner_size(const hfc_nn_tensor *t) { return t->numel / (size_t)t->shape[0]; }

static int concat_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                          int train) {
  int N = out->shape[0];
  size_t o_inner = inner_size(out);
#pragma omp parallel for schedule(static) if ((long)out->numel >= HFC__NN_PAR_MIN)
  for (int n = 0; n < N; n++) {
    size_t off = 0;
    for (int k = 0; k < n_in; k++) {
      size_t m = inner_size(&in[k]);
      memcpy(out->data + n * o_inner + off, in[k].data + n * m, sizeof(float) * m);
      off += m;
    }
  }
  return HFC_OK;
}

static int concat_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                           const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  int N = out->shape[0];
  size_t o_inner = inner_size(out);
#pragma omp parallel for schedule(static) if ((long)out->numel >= HFC__NN_PAR_MIN)
  for (int n = 0; n < N; n++) {
    size_t off = 0;
    for (int k = 0; k < n_in; k++) {
      size_t m = inner_size(&in[k]);
      if (din[k].data)
        memcpy(din[k].data + n * m, dout->data + n * o_inner + off, sizeof(float) * m);
      off += m;
    }
  }
  return HFC_OK;
}

static const hfc_nn_layer_ops concat_ops = {"concat",        concat_setup, concat_forward,
                                            concat_backward, NULL,         elem_free};

int hfc__nn_concat_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  HFC_RETURN_ERROR_IF(a->n_in < 1, HFC_EINVAL, "%s: concat needs inputs", a->where);
  hfc_nn_tensor o;
  if (concat_setup(NULL, a->n_in, a->in, &o, NULL) < 0) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    return hfc_error_set(HFC_EINVAL, "%s: %s", a->where, msg);
  }
  return make(a, out, &concat_ops, OP_CONCAT, 0, NULL, 0.0f);
}

/* ---- flatten ---- */

static int flatten_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                         hfc_nn_arena *ws) {
  int shape[2] = {in[0].shape[0], (int)inner_size(&in[0])};
  out->data = NULL;
  out->owned = 0;
  return hfc_nn_tensor_set_shape(out, 2, shape);
}

static int flatten_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                           int train) {
  memcpy(out->data, in[0].data, sizeof(float) * out->numel);
  return HFC_OK;
}

static int flatten_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                            const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  if (din[0].data) memcpy(din[0].data, dout->data, sizeof(float) * dout->numel);
  return HFC_OK;
}

static const hfc_nn_layer_ops flatten_ops = {"flatten",        flatten_setup, flatten_forward,
                                             flatten_backward, NULL,          elem_free};

int hfc__nn_flatten_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return make(a, out, &flatten_ops, OP_FLATTEN, 1, NULL, 0.0f);
}
