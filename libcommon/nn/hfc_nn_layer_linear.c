/* linear: y = x W^T + b (PyTorch nn.Linear), W [out][in]. An NCHW input is read as {n, c*h*w}
 * (flatten folded in). GEMMs through CBLAS, outside parallel regions, with OpenBLAS following the
 * current OpenMP thread count. */
#include <cblas.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_layer.h"

typedef struct linear_state {
  int in, out, n;
  float *w, *gw, *b, *gb; /* owned; b, gb NULL without bias */
} linear_state;

static void linear_free(void *st) {
  linear_state *s = st;
  if (!s) return;
  free(s->w);
  free(s->gw);
  free(s->b);
  free(s->gb);
  free(s);
}

static void blas_threads(void) {
  if (!omp_in_parallel()) openblas_set_num_threads(omp_get_max_threads());
}

static int linear_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                        hfc_nn_arena *ws) {
  linear_state *s = st;
  size_t inner = in[0].numel / (size_t)in[0].shape[0];
  HFC_RETURN_ERROR_IF(inner != (size_t)s->in, HFC_EMISMATCH,
                      "linear: input has %zu features, the layer was made for %d", inner, s->in);
  s->n = in[0].shape[0];
  int shape[2] = {s->n, s->out};
  out->data = NULL;
  out->owned = 0;
  return hfc_nn_tensor_set_shape(out, 2, shape);
}

static int linear_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                          int train) {
  linear_state *s = st;
  float *y = out->data;
  for (int n = 0; n < s->n; n++) {
    if (s->b)
      memcpy(y + (size_t)n * s->out, s->b, sizeof(float) * (size_t)s->out);
    else
      memset(y + (size_t)n * s->out, 0, sizeof(float) * (size_t)s->out);
  }
  blas_threads();
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, s->n, s->out, s->in, 1.0f, in[0].data, s->in,
              s->w, s->in, 1.0f, y, s->out);
  return HFC_OK;
}

static int linear_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                           const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  linear_state *s = st;
  const float *dy = dout->data;
  blas_threads();
  if (din[0].data)
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, s->n, s->in, s->out, 1.0f, dy, s->out,
                s->w, s->in, 0.0f, din[0].data, s->in);
  cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, s->out, s->in, s->n, 1.0f, dy, s->out,
              in[0].data, s->in, 1.0f, s->gw, s->in);
  if (s->b) {
    for (int o = 0; o < s->out; o++) {
      double acc = 0.0;
      for (int n = 0; n < s->n; n++) acc += dy[(size_t)n * s->out + o];
      s->gb[o] += (float)acc;
    }
  }
  return HFC_OK;
}

static int linear_params(void *st, hfc_nn_param *p, int cap) {
  linear_state *s = st;
  int shape[2] = {s->out, s->in};
  if (cap > 0) hfc__nn_param_set(&p[0], "weight", s->w, s->gw, 2, shape, 1, s->in, s->out);
  if (!s->b) return 1;
  if (cap > 1) hfc__nn_param_set(&p[1], "bias", s->b, s->gb, 1, &s->out, 1, s->in, s->out);
  return 2;
}

static const hfc_nn_layer_ops linear_ops = {"linear",        linear_setup,  linear_forward,
                                            linear_backward, linear_params, linear_free};

int hfc__nn_linear_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  int rc = HFC_OK, bias;
  HFC_RETURN_ERROR_IF(a->n_in != 1, HFC_EINVAL, "%s: linear takes one input, got %d", a->where,
                      a->n_in);
  linear_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  size_t in = a->in[0].numel / (size_t)a->in[0].shape[0];
  if (in > HFC_NN_MAX_PARAM_NUMEL)
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "%s: linear input of %zu features exceeds the limit of %zu",
                  a->where, in, HFC_NN_MAX_PARAM_NUMEL);
  s->in = (int)in;
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "out", 0, 1, 1 << 24, &s->out), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "bias", 1, 0, 1, &bias), fail);
  if (s->out == 0) HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: linear needs out=<features>", a->where);
  size_t nw = (size_t)s->in * (size_t)s->out; /* < 2^51: no overflow */
  if (nw > HFC_NN_MAX_PARAM_NUMEL)
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE,
                  "%s: linear weight %d x %d exceeds the limit of %zu elements", a->where, s->out,
                  s->in, HFC_NN_MAX_PARAM_NUMEL);
  s->w = hfc__nn_calloc(nw, sizeof(float));
  s->gw = hfc__nn_calloc(nw, sizeof(float));
  if (!s->w || !s->gw) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
  if (bias) {
    s->b = hfc__nn_calloc((size_t)s->out, sizeof(float));
    s->gb = hfc__nn_calloc((size_t)s->out, sizeof(float));
    if (!s->b || !s->gb) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
  }
  out->ops = &linear_ops;
  out->state = s;
  return HFC_OK;
fail:
  linear_free(s);
  return rc;
}
