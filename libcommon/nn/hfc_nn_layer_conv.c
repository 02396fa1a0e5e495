/* conv: 2D convolution through the backend table (hfc_nn_conv.h). PyTorch's nn.Conv2d semantics:
 * zero padding, cross-correlation, weight [c_out][c_in/groups][k_h][k_w], optional bias. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "nn/hfc_nn_conv.h"
#include "nn/hfc_nn_layer.h"

typedef struct conv_state {
  hfc_nn_conv2d_shape s;
  const hfc_nn_conv_backend *be;
  hfc_nn_conv_plan *plan; /* owned; made by setup for the current batch size */
  float *w, *gw, *b, *gb; /* owned; b and gb NULL without bias */
  float *tw, *tb;         /* arena workspace: this call's weight gradients before accumulation */
  size_t n_w;
} conv_state;

static int conv_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                      hfc_nn_arena *ws) {
  conv_state *c = st;
  HFC_RETURN_ERROR_IF(in[0].ndim != 4, HFC_EINVAL, "conv: input has %d dimensions, needs 4",
                      in[0].ndim);
  HFC_RETURN_ERROR_IF(in[0].shape[1] != c->s.c_in, HFC_EMISMATCH,
                      "conv: input has %d channels, the layer was made for %d", in[0].shape[1],
                      c->s.c_in);
  c->s.n = in[0].shape[0];
  c->s.h_in = in[0].shape[2];
  c->s.w_in = in[0].shape[3];
  HFC_FORWARD_IF_ERROR(hfc_nn_conv2d_shape_check(&c->s));
  int shape[4] = {c->s.n, c->s.c_out, c->s.h_out, c->s.w_out};
  HFC_FORWARD_IF_ERROR(hfc_nn_tensor_set_shape(out, 4, shape));
  if (!ws) return HFC_OK;
  c->be->plan_free(c->plan);
  c->plan = NULL;
  HFC_FORWARD_IF_ERROR(c->be->plan_create(&c->s, 0, &c->plan));
  c->tw = hfc_nn_arena_floats(ws, c->n_w);
  if (!c->tw) return HFC_ENOMEM;
  if (c->b) {
    c->tb = hfc_nn_arena_floats(ws, (size_t)c->s.c_out);
    if (!c->tb) return HFC_ENOMEM;
  }
  return HFC_OK;
}

static int conv_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                        int train) {
  conv_state *c = st;
  return c->be->forward(c->plan, in[0].data, c->w, c->b, out->data);
}

static int conv_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                         const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  conv_state *c = st;
  if (din[0].data)
    HFC_FORWARD_IF_ERROR(c->be->backward_data(c->plan, dout->data, c->w, din[0].data));
  HFC_FORWARD_IF_ERROR(
      c->be->backward_weights(c->plan, in[0].data, dout->data, c->tw, c->b ? c->tb : NULL));
  for (size_t i = 0; i < c->n_w; i++) c->gw[i] += c->tw[i];
  if (c->b)
    for (int i = 0; i < c->s.c_out; i++) c->gb[i] += c->tb[i];
  return HFC_OK;
}

static int conv_params(void *st, hfc_nn_param *p, int cap) {
  conv_state *c = st;
  int cin_g = c->s.c_in / c->s.groups, kk = c->s.k_h * c->s.k_w;
  int shape[4] = {c->s.c_out, cin_g, c->s.k_h, c->s.k_w};
  int fan_in = cin_g * kk, fan_out = c->s.c_out * kk;
  if (cap > 0) hfc__nn_param_set(&p[0], "weight", c->w, c->gw, 4, shape, 1, fan_in, fan_out);
  if (!c->b) return 1;
  if (cap > 1) hfc__nn_param_set(&p[1], "bias", c->b, c->gb, 1, &c->s.c_out, 1, fan_in, fan_out);
  return 2;
}

static void conv_free(void *st) {
  conv_state *c = st;
  if (!c) return;
  if (c->be) c->be->plan_free(c->plan);
  free(c->w);
  free(c->gw);
  free(c->b);
  free(c->gb);
  free(c);
}

static const hfc_nn_layer_ops conv_ops = {"conv",        conv_setup,  conv_forward,
                                          conv_backward, conv_params, conv_free};

int hfc__nn_conv_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  int rc = HFC_OK;
  HFC_RETURN_ERROR_IF(a->n_in != 1, HFC_EINVAL, "%s: conv takes one input, got %d", a->where,
                      a->n_in);
  HFC_RETURN_ERROR_IF(a->in[0].ndim != 4, HFC_EINVAL, "%s: conv needs an NCHW input", a->where);
  conv_state *c = hfc__nn_calloc(1, sizeof *c);
  if (!c) return HFC_ENOMEM;
  hfc_nn_conv2d_shape *s = &c->s;
  int k, st, pd, dl, bias;
  const int BIG = 1 << 20;
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "out", 0, 1, BIG, &s->c_out), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "k", 3, 1, BIG, &k), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "kh", k, 1, BIG, &s->k_h), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "kw", k, 1, BIG, &s->k_w), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "s", 1, 1, BIG, &st), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "sh", st, 1, BIG, &s->stride_h), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "sw", st, 1, BIG, &s->stride_w), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "p", 0, 0, BIG, &pd), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "ph", pd, 0, BIG, &s->pad_h), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "pw", pd, 0, BIG, &s->pad_w), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "d", 1, 1, BIG, &dl), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "dh", dl, 1, BIG, &s->dil_h), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "dw", dl, 1, BIG, &s->dil_w), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "g", 1, 1, BIG, &s->groups), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "bias", 1, 0, 1, &bias), fail);
  const char *be = hfc__nn_opt_str(a, "backend", NULL);
  if (s->c_out == 0) HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: conv needs out=<channels>", a->where);
  c->be = be ? hfc_nn_conv_backend_find(be) : hfc_nn_conv_backend_default();
  if (!c->be)
    HFC_FAIL_GOTO(rc, fail, HFC_EUNSUPPORTED, "%s: conv backend '%s' is not in this build",
                  a->where, be);
  s->n = 1;
  s->c_in = a->in[0].shape[1];
  s->h_in = a->in[0].shape[2];
  s->w_in = a->in[0].shape[3];
  if (hfc_nn_conv2d_shape_check(s) < 0) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: %s", a->where, msg);
  }
  c->n_w = (size_t)s->c_out * (size_t)(s->c_in / s->groups);
  if (hfc_size_mul(c->n_w, (size_t)s->k_h, &c->n_w) < 0 ||
      hfc_size_mul(c->n_w, (size_t)s->k_w, &c->n_w) < 0 || c->n_w > HFC_NN_MAX_PARAM_NUMEL)
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE,
                  "%s: conv weight %d x %d x %d x %d exceeds the limit of %zu elements", a->where,
                  s->c_out, s->c_in / s->groups, s->k_h, s->k_w, HFC_NN_MAX_PARAM_NUMEL);
  c->w = hfc__nn_calloc(c->n_w, sizeof(float));
  c->gw = hfc__nn_calloc(c->n_w, sizeof(float));
  if (!c->w || !c->gw) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
  if (bias) {
    c->b = hfc__nn_calloc((size_t)s->c_out, sizeof(float));
    c->gb = hfc__nn_calloc((size_t)s->c_out, sizeof(float));
    if (!c->b || !c->gb) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
  }
  out->ops = &conv_ops;
  out->state = c;
  return HFC_OK;
fail:
  conv_free(c);
  return rc;
}
