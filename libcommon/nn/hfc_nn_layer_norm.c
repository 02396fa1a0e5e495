/* bn and gn: batch normalisation (PyTorch BatchNorm1d/2d) and group normalisation (GroupNorm).
 *
 * bn, training: per channel c, over the M = n*h*w values, mean and biased variance v normalise
 * x; running_mean <- (1-m) running_mean + m mean, running_var <- (1-m) running_var + m v M/(M-1)
 * (unbiased, as PyTorch), num_batches_tracked += 1. Eval: the running statistics normalise.
 * Backward (training) goes through the batch statistics:
 *   dx = gamma invstd / M (M dy - sum dy - xhat sum(dy xhat)).
 * gn: statistics per (image, group of c/G channels), the same in training and eval.
 * Sums are in double, per channel (or group) by one thread, in index order: deterministic. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_layer.h"

typedef struct norm_state {
  int groups; /* gn only; 0 for bn */
  int C;
  float eps, momentum;
  float *w, *gw, *b, *gb; /* owned */
  float *rm, *rv;         /* bn running statistics, owned */
  int64_t nbt;
  int n, S;             /* batch and spatial size of the current setup */
  float *mean, *invstd; /* arena: bn [C], gn [n*groups] */
  int last_train;       /* bn: whether the last forward used batch statistics */
} norm_state;

static void norm_free(void *st) {
  norm_state *s = st;
  if (!s) return;
  free(s->w);
  free(s->gw);
  free(s->b);
  free(s->gb);
  free(s->rm);
  free(s->rv);
  free(s);
}

static int norm_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                      hfc_nn_arena *ws) {
  norm_state *s = st;
  const hfc_nn_tensor *x = &in[0];
  HFC_RETURN_ERROR_IF(x->ndim != 2 && x->ndim != 4, HFC_EINVAL,
                      "%s: input has %d dimensions, needs 2 or 4", s->groups ? "gn" : "bn",
                      x->ndim);
  HFC_RETURN_ERROR_IF(x->shape[1] != s->C, HFC_EMISMATCH,
                      "%s: input has %d channels, the layer was made for %d",
                      s->groups ? "gn" : "bn", x->shape[1], s->C);
  *out = *x;
  out->data = NULL;
  out->owned = 0;
  s->n = x->shape[0];
  s->S = x->ndim == 4 ? x->shape[2] * x->shape[3] : 1;
  if (!ws) return HFC_OK;
  size_t n_stats = s->groups ? (size_t)s->n * s->groups : (size_t)s->C;
  s->mean = hfc_nn_arena_floats(ws, n_stats);
  s->invstd = hfc_nn_arena_floats(ws, n_stats);
  return s->mean && s->invstd ? HFC_OK : HFC_ENOMEM;
}

static int norm_params(void *st, hfc_nn_param *p, int cap) {
  norm_state *s = st;
  int k = 0;
  if (k < cap) hfc__nn_param_set(&p[k], "weight", s->w, s->gw, 1, &s->C, 1, 0, 0);
  k++;
  if (k < cap) hfc__nn_param_set(&p[k], "bias", s->b, s->gb, 1, &s->C, 1, 0, 0);
  k++;
  if (s->groups) return k;
  if (k < cap) hfc__nn_param_set(&p[k], "running_mean", s->rm, NULL, 1, &s->C, 0, 0, 0);
  k++;
  if (k < cap) hfc__nn_param_set(&p[k], "running_var", s->rv, NULL, 1, &s->C, 0, 0, 0);
  k++;
  if (k < cap) {
    hfc__nn_param_set(&p[k], "num_batches_tracked", NULL, NULL, 0, NULL, 0, 0, 0);
    p[k].value_i64 = &s->nbt;
  }
  k++;
  return k;
}

/* ---- batch norm ---- */

static int bn_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out, int train) {
  norm_state *s = st;
  const float *x = in[0].data;
  float *y = out->data;
  int C = s->C, S = s->S, N = s->n;
  size_t M = (size_t)N * S;
  HFC_RETURN_ERROR_IF(train && M < 2, HFC_EINVAL,
                      "bn: training needs more than one value per channel (got %zu)", M);
  s->last_train = train;
#pragma omp parallel for schedule(static) if ((long)in[0].numel >= HFC__NN_PAR_MIN)
  for (int c = 0; c < C; c++) {
    double mean, var;
    if (train) {
      double acc = 0.0;
      for (int n = 0; n < N; n++) {
        const float *xc = x + ((size_t)n * C + c) * S;
        for (int i = 0; i < S; i++) acc += xc[i];
      }
      mean = acc / (double)M;
      double acc2 = 0.0;
      for (int n = 0; n < N; n++) {
        const float *xc = x + ((size_t)n * C + c) * S;
        for (int i = 0; i < S; i++) {
          double d = xc[i] - mean;
          acc2 += d * d;
        }
      }
      var = acc2 / (double)M;
      s->rm[c] = (float)((1.0 - s->momentum) * s->rm[c] + s->momentum * mean);
      s->rv[c] =
          (float)((1.0 - s->momentum) * s->rv[c] + s->momentum * var * (double)M / (double)(M - 1));
    } else {
      mean = s->rm[c];
      var = s->rv[c];
    }
    float m = (float)mean, is = (float)(1.0 / sqrt(var + s->eps));
    s->mean[c] = m;
    s->invstd[c] = is;
    float g = s->w[c] * is, b = s->b[c];
    for (int n = 0; n < N; n++) {
      const float *xc = x + ((size_t)n * C + c) * S;
      float *yc = y + ((size_t)n * C + c) * S;
      for (int i = 0; i < S; i++) yc[i] = (xc[i] - m) * g + b;
    }
  }
  if (train) s->nbt++;
  return HFC_OK;
}

static int bn_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                       const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  norm_state *s = st;
  const float *x = in[0].data, *dy = dout->data;
  float *dx = din[0].data;
  int C = s->C, S = s->S, N = s->n;
  double M = (double)N * S;
#pragma omp parallel for schedule(static) if ((long)in[0].numel >= HFC__NN_PAR_MIN)
  for (int c = 0; c < C; c++) {
    float m = s->mean[c], is = s->invstd[c];
    double sdy = 0.0, sdyx = 0.0;
    for (int n = 0; n < N; n++) {
      const float *xc = x + ((size_t)n * C + c) * S, *dyc = dy + ((size_t)n * C + c) * S;
      for (int i = 0; i < S; i++) {
        sdy += dyc[i];
        sdyx += (double)dyc[i] * ((xc[i] - m) * is);
      }
    }
    s->gb[c] += (float)sdy;
    s->gw[c] += (float)sdyx;
    if (!dx) continue;
    float g = s->w[c] * is;
    float a = (float)(sdy / M), bq = (float)(sdyx / M);
    for (int n = 0; n < N; n++) {
      const float *xc = x + ((size_t)n * C + c) * S, *dyc = dy + ((size_t)n * C + c) * S;
      float *dxc = dx + ((size_t)n * C + c) * S;
      if (s->last_train) {
        for (int i = 0; i < S; i++) dxc[i] = g * (dyc[i] - a - (xc[i] - m) * is * bq);
      } else {
        for (int i = 0; i < S; i++) dxc[i] = g * dyc[i];
      }
    }
  }
  return HFC_OK;
}

/* ---- group norm ---- */

static int gn_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out, int train) {
  norm_state *s = st;
  const float *x = in[0].data;
  float *y = out->data;
  int G = s->groups, Cg = s->C / G, S = s->S;
  size_t M = (size_t)Cg * S;
#pragma omp parallel for schedule(static) if ((long)in[0].numel >= HFC__NN_PAR_MIN)
  for (int ng = 0; ng < s->n * G; ng++) {
    const float *xg = x + (size_t)ng * M; /* a group's channels are contiguous in NCHW */
    float *yg = y + (size_t)ng * M;
    double acc = 0.0, acc2 = 0.0;
    for (size_t i = 0; i < M; i++) acc += xg[i];
    double mean = acc / (double)M;
    for (size_t i = 0; i < M; i++) {
      double d = xg[i] - mean;
      acc2 += d * d;
    }
    float m = (float)mean, is = (float)(1.0 / sqrt(acc2 / (double)M + s->eps));
    s->mean[ng] = m;
    s->invstd[ng] = is;
    int c0 = (ng % G) * Cg;
    for (int c = 0; c < Cg; c++) {
      float g = s->w[c0 + c] * is, b = s->b[c0 + c];
      for (int i = 0; i < S; i++) yg[(size_t)c * S + i] = (xg[(size_t)c * S + i] - m) * g + b;
    }
  }
  return HFC_OK;
}

static int gn_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                       const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  norm_state *s = st;
  const float *x = in[0].data, *dy = dout->data;
  float *dx = din[0].data;
  int G = s->groups, C = s->C, Cg = C / G, S = s->S, N = s->n;
  size_t M = (size_t)Cg * S;
#pragma omp parallel for schedule(static) if ((long)in[0].numel >= HFC__NN_PAR_MIN)
  for (int c = 0; c < C; c++) {
    double sdy = 0.0, sdyx = 0.0;
    for (int n = 0; n < N; n++) {
      int ng = n * G + c / Cg;
      float m = s->mean[ng], is = s->invstd[ng];
      const float *xc = x + ((size_t)n * C + c) * S, *dyc = dy + ((size_t)n * C + c) * S;
      for (int i = 0; i < S; i++) {
        sdy += dyc[i];
        sdyx += (double)dyc[i] * ((xc[i] - m) * is);
      }
    }
    s->gb[c] += (float)sdy;
    s->gw[c] += (float)sdyx;
  }
  if (!dx) return HFC_OK;
#pragma omp parallel for schedule(static) if ((long)in[0].numel >= HFC__NN_PAR_MIN)
  for (int ng = 0; ng < N * G; ng++) {
    const float *xg = x + (size_t)ng * M, *dyg = dy + (size_t)ng * M;
    float *dxg = dx + (size_t)ng * M;
    float m = s->mean[ng], is = s->invstd[ng];
    int c0 = (ng % G) * Cg;
    double s1 = 0.0, s2 = 0.0;
    for (int c = 0; c < Cg; c++) {
      float g = s->w[c0 + c];
      for (int i = 0; i < S; i++) {
        size_t k = (size_t)c * S + i;
        double dxh = (double)dyg[k] * g;
        s1 += dxh;
        s2 += dxh * ((xg[k] - m) * is);
      }
    }
    float a = (float)(s1 / (double)M), bq = (float)(s2 / (double)M);
    for (int c = 0; c < Cg; c++) {
      float g = s->w[c0 + c];
      for (int i = 0; i < S; i++) {
        size_t k = (size_t)c * S + i;
        dxg[k] = is * (dyg[k] * g - a - (xg[k] - m) * is * bq);
      }
    }
  }
  return HFC_OK;
}

static const hfc_nn_layer_ops bn_ops = {"bn",        norm_setup,  bn_forward,
                                        bn_backward, norm_params, norm_free};
static const hfc_nn_layer_ops gn_ops = {"gn",        norm_setup,  gn_forward,
                                        gn_backward, norm_params, norm_free};

static int norm_create(hfc_nn_layer_args *a, hfc_nn_layer *out, int is_gn) {
  int rc = HFC_OK;
  const char *kind = is_gn ? "gn" : "bn";
  HFC_RETURN_ERROR_IF(a->n_in != 1, HFC_EINVAL, "%s: %s takes one input, got %d", a->where, kind,
                      a->n_in);
  HFC_RETURN_ERROR_IF(a->in[0].ndim != 2 && a->in[0].ndim != 4, HFC_EINVAL,
                      "%s: %s needs an {n, c} or NCHW input", a->where, kind);
  norm_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  s->C = a->in[0].shape[1];
  HFC_CHECK_GOTO(rc, hfc__nn_opt_float(a, "eps", 1e-5f, &s->eps), fail);
  if (is_gn) {
    HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "groups", 32, 1, 1 << 20, &s->groups), fail);
    if (s->C % s->groups)
      HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: gn: %d channels are not divisible by groups=%d",
                    a->where, s->C, s->groups);
  } else {
    HFC_CHECK_GOTO(rc, hfc__nn_opt_float(a, "momentum", 0.1f, &s->momentum), fail);
    if (s->momentum < 0.0f || s->momentum > 1.0f)
      HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: bn: momentum=%g is not in [0, 1]", a->where,
                    (double)s->momentum);
  }
  if (!(s->eps > 0.0f))
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: %s: eps must be > 0", a->where, kind);
  size_t C = (size_t)s->C;
  s->w = hfc__nn_malloc(C, sizeof(float));
  s->gw = hfc__nn_calloc(C, sizeof(float));
  s->b = hfc__nn_calloc(C, sizeof(float));
  s->gb = hfc__nn_calloc(C, sizeof(float));
  if (!s->w || !s->gw || !s->b || !s->gb)
    HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
  for (size_t i = 0; i < C; i++) s->w[i] = 1.0f;
  if (!is_gn) {
    s->rm = hfc__nn_calloc(C, sizeof(float));
    s->rv = hfc__nn_malloc(C, sizeof(float));
    if (!s->rm || !s->rv) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", a->where);
    for (size_t i = 0; i < C; i++) s->rv[i] = 1.0f;
  }
  out->ops = is_gn ? &gn_ops : &bn_ops;
  out->state = s;
  return HFC_OK;
fail:
  norm_free(s);
  return rc;
}

int hfc__nn_bn_create(hfc_nn_layer_args *a, hfc_nn_layer *out) { return norm_create(a, out, 0); }
int hfc__nn_gn_create(hfc_nn_layer_args *a, hfc_nn_layer *out) { return norm_create(a, out, 1); }
