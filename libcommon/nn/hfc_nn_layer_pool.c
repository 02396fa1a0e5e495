/* Pooling and resampling: maxpool, avgpool (PyTorch MaxPool2d/AvgPool2d, floor mode), gap
 * (AdaptiveAvgPool2d(1): {n, c, 1, 1}), upsample (nn.Upsample nearest, or bilinear with
 * align_corners=False).
 *
 * maxpool pads with -inf and requires padding <= kernel/2 (as PyTorch), so every window holds a
 * real value; ties go to the first maximum in row-major window order (PyTorch's CPU kernel);
 * backward routes dy to that element. avgpool divides by k_h k_w (count_pad=1, PyTorch's
 * count_include_pad=True) or by the number of real values (count_pad=0).
 * Backward passes scatter within one (image, channel) plane, and each plane is one thread's:
 * deterministic without atomics. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_layer.h"

enum { P_MAX, P_AVG, P_GAP, P_NEAREST, P_BILINEAR };

typedef struct pool_state {
  int op;
  int kh, kw, sh, sw, ph, pw, count_pad;
  int scale, oh_req, ow_req; /* upsample: integer scale or explicit output size */
  int N, C, H, W, OH, OW;
  int32_t *arg; /* maxpool: arena, flat index within the plane of each output's maximum */
} pool_state;

static void pool_free(void *st) { free(st); }

static int pool_setup(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                      hfc_nn_arena *ws) {
  pool_state *s = st;
  HFC_RETURN_ERROR_IF(in[0].ndim != 4, HFC_EINVAL, "pooling: input has %d dimensions, needs 4",
                      in[0].ndim);
  s->N = in[0].shape[0];
  s->C = in[0].shape[1];
  s->H = in[0].shape[2];
  s->W = in[0].shape[3];
  switch (s->op) {
    case P_MAX:
    case P_AVG: {
      int eh = s->H + 2 * s->ph - s->kh, ew = s->W + 2 * s->pw - s->kw;
      HFC_RETURN_ERROR_IF(eh < 0 || ew < 0, HFC_EINVAL,
                          "pooling: input %dx%d with padding is smaller than the kernel %dx%d",
                          s->H, s->W, s->kh, s->kw);
      s->OH = eh / s->sh + 1;
      s->OW = ew / s->sw + 1;
      break;
    }
    case P_GAP:
      s->OH = s->OW = 1;
      break;
    default:
      s->OH = s->scale ? s->H * s->scale : s->oh_req;
      s->OW = s->scale ? s->W * s->scale : s->ow_req;
      break;
  }
  int shape[4] = {s->N, s->C, s->OH, s->OW};
  out->data = NULL;
  out->owned = 0;
  HFC_FORWARD_IF_ERROR(hfc_nn_tensor_set_shape(out, 4, shape));
  if (ws && s->op == P_MAX) {
    s->arg = (int32_t *)(void *)hfc_nn_arena_floats(ws, out->numel);
    if (!s->arg) return HFC_ENOMEM;
  }
  return HFC_OK;
}

/* Source coordinate of output index o for bilinear, align_corners=False (PyTorch). */
static void bil_src(int o, int in_size, int out_size, int *i0, int *i1, float *l1) {
  float scale = (float)in_size / (float)out_size;
  float src = ((float)o + 0.5f) * scale - 0.5f;
  if (src < 0.0f) src = 0.0f;
  int a = (int)src;
  if (a > in_size - 1) a = in_size - 1;
  *i0 = a;
  *i1 = a < in_size - 1 ? a + 1 : a;
  *l1 = src - (float)a;
}

static int nearest_src(int o, int in_size, int out_size) {
  float scale = (float)in_size / (float)out_size;
  int i = (int)floorf((float)o * scale);
  return i < in_size - 1 ? i : in_size - 1;
}

static int pool_forward(void *st, int n_in, const hfc_nn_tensor *in, hfc_nn_tensor *out,
                        int train) {
  pool_state *s = st;
  int planes = s->N * s->C;
  size_t in_plane = (size_t)s->H * s->W, out_plane = (size_t)s->OH * s->OW;
#pragma omp parallel for schedule(static) if ((long)planes * (long)(in_plane + out_plane) >= \
                                              HFC__NN_PAR_MIN)
  for (int pl = 0; pl < planes; pl++) {
    const float *x = in[0].data + pl * in_plane;
    float *y = out->data + pl * out_plane;
    if (s->op == P_GAP) {
      double acc = 0.0;
      for (size_t i = 0; i < in_plane; i++) acc += x[i];
      y[0] = (float)(acc / (double)in_plane);
      continue;
    }
    for (int oy = 0; oy < s->OH; oy++) {
      for (int ox = 0; ox < s->OW; ox++) {
        size_t o = (size_t)oy * s->OW + ox;
        if (s->op == P_MAX || s->op == P_AVG) {
          int y0 = oy * s->sh - s->ph, x0 = ox * s->sw - s->pw;
          float best = -FLT_MAX, sum = 0.0f;
          int arg = -1, cnt = 0;
          for (int i = 0; i < s->kh; i++) {
            int iy = y0 + i;
            if (iy < 0 || iy >= s->H) continue;
            for (int j = 0; j < s->kw; j++) {
              int ix = x0 + j;
              if (ix < 0 || ix >= s->W) continue;
              float v = x[(size_t)iy * s->W + ix];
              if (arg < 0 || v > best || isnan(v)) {
                best = v;
                arg = iy * s->W + ix;
              }
              sum += v;
              cnt++;
            }
          }
          if (s->op == P_MAX) {
            y[o] = best;
            s->arg[pl * out_plane + o] = arg;
          } else {
            y[o] = sum / (float)(s->count_pad ? s->kh * s->kw : cnt);
          }
        } else if (s->op == P_NEAREST) {
          int iy = nearest_src(oy, s->H, s->OH), ix = nearest_src(ox, s->W, s->OW);
          y[o] = x[(size_t)iy * s->W + ix];
        } else {
          int y0, y1, x0, x1;
          float ly, lx;
          bil_src(oy, s->H, s->OH, &y0, &y1, &ly);
          bil_src(ox, s->W, s->OW, &x0, &x1, &lx);
          const float *r0 = x + (size_t)y0 * s->W, *r1 = x + (size_t)y1 * s->W;
          y[o] = (1.0f - ly) * ((1.0f - lx) * r0[x0] + lx * r0[x1]) +
                 ly * ((1.0f - lx) * r1[x0] + lx * r1[x1]);
        }
      }
    }
  }
  return HFC_OK;
}

static int pool_backward(void *st, int n_in, const hfc_nn_tensor *in, const hfc_nn_tensor *out,
                         const hfc_nn_tensor *dout, hfc_nn_tensor *din) {
  pool_state *s = st;
  if (!din[0].data) return HFC_OK;
  int planes = s->N * s->C;
  size_t in_plane = (size_t)s->H * s->W, out_plane = (size_t)s->OH * s->OW;
#pragma omp parallel for schedule(static) if ((long)planes * (long)(in_plane + out_plane) >= \
                                              HFC__NN_PAR_MIN)
  for (int pl = 0; pl < planes; pl++) {
    float *dx = din[0].data + pl * in_plane;
    const float *dy = dout->data + pl * out_plane;
    memset(dx, 0, sizeof(float) * in_plane);
    if (s->op == P_GAP) {
      float g = dy[0] / (float)in_plane;
      for (size_t i = 0; i < in_plane; i++) dx[i] = g;
      continue;
    }
    for (int oy = 0; oy < s->OH; oy++) {
      for (int ox = 0; ox < s->OW; ox++) {
        size_t o = (size_t)oy * s->OW + ox;
        float g = dy[o];
        if (s->op == P_MAX) {
          dx[s->arg[pl * out_plane + o]] += g;
        } else if (s->op == P_AVG) {
          int y0 = oy * s->sh - s->ph, x0 = ox * s->sw - s->pw, cnt = 0;
          if (!s->count_pad) {
            for (int i = 0; i < s->kh; i++)
              for (int j = 0; j < s->kw; j++)
                cnt += y0 + i >= 0 && y0 + i < s->H && x0 + j >= 0 && x0 + j < s->W;
          }
          float gg = g / (float)(s->count_pad ? s->kh * s->kw : cnt);
          for (int i = 0; i < s->kh; i++) {
            int iy = y0 + i;
            if (iy < 0 || iy >= s->H) continue;
            for (int j = 0; j < s->kw; j++) {
              int ix = x0 + j;
              if (ix >= 0 && ix < s->W) dx[(size_t)iy * s->W + ix] += gg;
            }
          }
        } else if (s->op == P_NEAREST) {
          int iy = nearest_src(oy, s->H, s->OH), ix = nearest_src(ox, s->W, s->OW);
          dx[(size_t)iy * s->W + ix] += g;
        } else {
          int y0, y1, x0, x1;
          float ly, lx;
          bil_src(oy, s->H, s->OH, &y0, &y1, &ly);
          bil_src(ox, s->W, s->OW, &x0, &x1, &lx);
          dx[(size_t)y0 * s->W + x0] += g * (1.0f - ly) * (1.0f - lx);
          dx[(size_t)y0 * s->W + x1] += g * (1.0f - ly) * lx;
          dx[(size_t)y1 * s->W + x0] += g * ly * (1.0f - lx);
          dx[(size_t)y1 * s->W + x1] += g * ly * lx;
        }
      }
    }
  }
  return HFC_OK;
}

static const hfc_nn_layer_ops maxpool_ops = {"maxpool",     pool_setup, pool_forward,
                                             pool_backward, NULL,       pool_free};
static const hfc_nn_layer_ops avgpool_ops = {"avgpool",     pool_setup, pool_forward,
                                             pool_backward, NULL,       pool_free};
static const hfc_nn_layer_ops gap_ops = {"gap",         pool_setup, pool_forward,
                                         pool_backward, NULL,       pool_free};
static const hfc_nn_layer_ops upsample_ops = {"upsample",    pool_setup, pool_forward,
                                              pool_backward, NULL,       pool_free};

static int finish(hfc_nn_layer_args *a, hfc_nn_layer *out, const hfc_nn_layer_ops *ops,
                  pool_state *s) {
  hfc_nn_tensor o;
  int rc = pool_setup(s, a->n_in, a->in, &o, NULL);
  if (rc < 0) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    free(s);
    return hfc_error_set(rc, "%s: %s", a->where, msg);
  }
  out->ops = ops;
  out->state = s;
  return HFC_OK;
}

static int pool_create(hfc_nn_layer_args *a, hfc_nn_layer *out, int op) {
  int rc = HFC_OK, k, st, pd;
  const hfc_nn_layer_ops *ops = op == P_MAX ? &maxpool_ops : &avgpool_ops;
  HFC_RETURN_ERROR_IF(a->n_in != 1 || a->in[0].ndim != 4, HFC_EINVAL, "%s: %s takes one NCHW input",
                      a->where, ops->kind);
  pool_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  s->op = op;
  const int BIG = 1 << 20;
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "k", 2, 1, BIG, &k), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "kh", k, 1, BIG, &s->kh), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "kw", k, 1, BIG, &s->kw), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "s", k, 1, BIG, &st), fail); /* PyTorch: stride = kernel */
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "sh", st, 1, BIG, &s->sh), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "sw", st, 1, BIG, &s->sw), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "p", 0, 0, BIG, &pd), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "ph", pd, 0, BIG, &s->ph), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "pw", pd, 0, BIG, &s->pw), fail);
  if (op == P_AVG)
    HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "count_pad", 1, 0, 1, &s->count_pad), fail);
  if (s->ph > s->kh / 2 || s->pw > s->kw / 2)
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: %s: padding %dx%d exceeds half the kernel %dx%d",
                  a->where, ops->kind, s->ph, s->pw, s->kh, s->kw);
  return finish(a, out, ops, s);
fail:
  free(s);
  return rc;
}

int hfc__nn_maxpool_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return pool_create(a, out, P_MAX);
}
int hfc__nn_avgpool_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  return pool_create(a, out, P_AVG);
}

int hfc__nn_gap_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  HFC_RETURN_ERROR_IF(a->n_in != 1 || a->in[0].ndim != 4, HFC_EINVAL,
                      "%s: gap takes one NCHW input", a->where);
  pool_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  s->op = P_GAP;
  return finish(a, out, &gap_ops, s);
}

int hfc__nn_upsample_create(hfc_nn_layer_args *a, hfc_nn_layer *out) {
  int rc = HFC_OK;
  HFC_RETURN_ERROR_IF(a->n_in != 1 || a->in[0].ndim != 4, HFC_EINVAL,
                      "%s: upsample takes one NCHW input", a->where);
  pool_state *s = hfc__nn_calloc(1, sizeof *s);
  if (!s) return HFC_ENOMEM;
  const char *mode = hfc__nn_opt_str(a, "mode", "nearest");
  if (strcmp(mode, "nearest") == 0) {
    s->op = P_NEAREST;
  } else if (strcmp(mode, "bilinear") == 0) {
    s->op = P_BILINEAR;
  } else {
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: upsample: mode=%s (nearest or bilinear)", a->where,
                  mode);
  }
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "h", 0, 0, 1 << 16, &s->oh_req), fail);
  HFC_CHECK_GOTO(rc, hfc__nn_opt_int(a, "w", 0, 0, 1 << 16, &s->ow_req), fail);
  HFC_CHECK_GOTO(
      rc, hfc__nn_opt_int(a, "scale", (s->oh_req || s->ow_req) ? 0 : 2, 0, 64, &s->scale), fail);
  if (s->scale == 0 && (s->oh_req < 1 || s->ow_req < 1))
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: upsample needs scale=<k> or both h= and w=", a->where);
  if (s->scale && (s->oh_req || s->ow_req))
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: upsample takes scale= or h=/w=, not both", a->where);
  return finish(a, out, &upsample_ops, s);
fail:
  free(s);
  return rc;
}
