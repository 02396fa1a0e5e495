/* Convolution: shape checks and the reference backend (im2col + cblas_sgemm).
 *
 * Per image and group: col[K][P] = im2col(x) with K = c_in/g * k_h * k_w, P = h_out * w_out;
 * forward y = W[c_out/g][K] col; backward_data col = W^T dy, dx = col2im(col);
 * backward_weights dW = sum_n dy_n col_n^T (beta = 1 after the first image: the batch sum is
 * in image order, so it is deterministic).
 *
 * Threading: im2col/col2im and bias loops are OpenMP loops over channels (each thread writes its
 * own rows; no float reduction crosses threads). The GEMMs run outside any parallel region with
 * OpenBLAS set to the plan's thread count (openblas_set_num_threads before each call), so
 * OpenBLAS follows --threads. OpenBLAS's sgemm partitions M and N, not K, so a fixed thread count
 * gives bit-identical results. */
#include "nn/hfc_nn_conv.h"

#include <cblas.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_tensor.h"

int hfc_nn_conv2d_shape_check(hfc_nn_conv2d_shape *s) {
#define POS(f) HFC_RETURN_ERROR_IF(s->f < 1, HFC_EINVAL, "conv2d: " #f " = %d must be >= 1", s->f)
  POS(n);
  POS(c_in);
  POS(h_in);
  POS(w_in);
  POS(c_out);
  POS(k_h);
  POS(k_w);
  POS(stride_h);
  POS(stride_w);
  POS(dil_h);
  POS(dil_w);
  POS(groups);
#undef POS
  HFC_RETURN_ERROR_IF(s->pad_h < 0, HFC_EINVAL, "conv2d: pad_h = %d is negative", s->pad_h);
  HFC_RETURN_ERROR_IF(s->pad_w < 0, HFC_EINVAL, "conv2d: pad_w = %d is negative", s->pad_w);
  HFC_RETURN_ERROR_IF(s->c_in % s->groups, HFC_EINVAL,
                      "conv2d: c_in = %d is not divisible by groups = %d", s->c_in, s->groups);
  HFC_RETURN_ERROR_IF(s->c_out % s->groups, HFC_EINVAL,
                      "conv2d: c_out = %d is not divisible by groups = %d", s->c_out, s->groups);
  long eh = (long)s->h_in + 2L * s->pad_h - (long)s->dil_h * (s->k_h - 1) - 1;
  long ew = (long)s->w_in + 2L * s->pad_w - (long)s->dil_w * (s->k_w - 1) - 1;
  HFC_RETURN_ERROR_IF(eh < 0, HFC_EINVAL,
                      "conv2d: h_in = %d with pad_h = %d is smaller than the dilated kernel (%ld)",
                      s->h_in, s->pad_h, (long)s->dil_h * (s->k_h - 1) + 1);
  HFC_RETURN_ERROR_IF(ew < 0, HFC_EINVAL,
                      "conv2d: w_in = %d with pad_w = %d is smaller than the dilated kernel (%ld)",
                      s->w_in, s->pad_w, (long)s->dil_w * (s->k_w - 1) + 1);
  s->h_out = (int)(eh / s->stride_h + 1);
  s->w_out = (int)(ew / s->stride_w + 1);
  return HFC_OK;
}

struct hfc_nn_conv_plan {
  hfc_nn_conv2d_shape s;
  int n_threads; /* <= 0: follow omp_get_max_threads() at each call */
  int direct;    /* 1x1, stride 1, no padding: x is already the column matrix */
  int K, P, cin_g, cout_g;
  float *col; /* [K][P], owned */
};

static int plan_threads(const hfc_nn_conv_plan *p) {
  return p->n_threads > 0 ? p->n_threads : omp_get_max_threads();
}

static void blas_threads(const hfc_nn_conv_plan *p) {
  if (!omp_in_parallel()) openblas_set_num_threads(plan_threads(p));
}

static int ref_plan_create(const hfc_nn_conv2d_shape *s_in, int n_threads, hfc_nn_conv_plan **out) {
  *out = NULL;
  hfc_nn_conv2d_shape s = *s_in;
  HFC_FORWARD_IF_ERROR(hfc_nn_conv2d_shape_check(&s));
  hfc_nn_conv_plan *p = hfc__nn_calloc(1, sizeof *p);
  if (!p) return HFC_ENOMEM;
  p->s = s;
  p->n_threads = n_threads;
  p->cin_g = s.c_in / s.groups;
  p->cout_g = s.c_out / s.groups;
  p->K = p->cin_g * s.k_h * s.k_w;
  p->P = s.h_out * s.w_out;
  p->direct = s.k_h == 1 && s.k_w == 1 && s.stride_h == 1 && s.stride_w == 1 && s.pad_h == 0 &&
              s.pad_w == 0;
  p->col = hfc__nn_malloc((size_t)p->K * (size_t)p->P, sizeof(float));
  if (!p->col) {
    free(p);
    return HFC_ENOMEM;
  }
  *out = p;
  return HFC_OK;
}

static void ref_plan_free(hfc_nn_conv_plan *p) {
  if (!p) return;
  free(p->col);
  free(p);
}

/* col[(c*kh + i)*kw + j][oy*w_out + ox] = x[c][oy*sh - ph + i*dh][ox*sw - pw + j*dw] or 0. */
static void im2col(const hfc_nn_conv_plan *p, const float *x, float *col) {
  const hfc_nn_conv2d_shape *s = &p->s;
  int nt = plan_threads(p);
#pragma omp parallel for schedule(static) num_threads(nt) if ((long)p->K * p->P >= HFC__NN_PAR_MIN)
  for (int r = 0; r < p->K; r++) {
    int c = r / (s->k_h * s->k_w), i = (r / s->k_w) % s->k_h, j = r % s->k_w;
    const float *xc = x + (size_t)c * s->h_in * s->w_in;
    float *dst = col + (size_t)r * p->P;
    for (int oy = 0; oy < s->h_out; oy++) {
      int iy = oy * s->stride_h - s->pad_h + i * s->dil_h;
      float *row = dst + (size_t)oy * s->w_out;
      if (iy < 0 || iy >= s->h_in) {
        memset(row, 0, sizeof(float) * (size_t)s->w_out);
        continue;
      }
      const float *xr = xc + (size_t)iy * s->w_in;
      for (int ox = 0; ox < s->w_out; ox++) {
        int ix = ox * s->stride_w - s->pad_w + j * s->dil_w;
        row[ox] = (ix >= 0 && ix < s->w_in) ? xr[ix] : 0.0f;
      }
    }
  }
}

/* dx += col2im(col); each input channel is written by one thread, its K rows in fixed order. */
static void col2im(const hfc_nn_conv_plan *p, const float *col, float *dx) {
  const hfc_nn_conv2d_shape *s = &p->s;
  int nt = plan_threads(p);
  int kk = s->k_h * s->k_w;
#pragma omp parallel for schedule(static) num_threads(nt) if ((long)p->K * p->P >= HFC__NN_PAR_MIN)
  for (int c = 0; c < p->cin_g; c++) {
    float *dxc = dx + (size_t)c * s->h_in * s->w_in;
    for (int t = 0; t < kk; t++) {
      int i = t / s->k_w, j = t % s->k_w;
      const float *src = col + (size_t)(c * kk + t) * p->P;
      for (int oy = 0; oy < s->h_out; oy++) {
        int iy = oy * s->stride_h - s->pad_h + i * s->dil_h;
        if (iy < 0 || iy >= s->h_in) continue;
        float *dr = dxc + (size_t)iy * s->w_in;
        const float *sr = src + (size_t)oy * s->w_out;
        for (int ox = 0; ox < s->w_out; ox++) {
          int ix = ox * s->stride_w - s->pad_w + j * s->dil_w;
          if (ix >= 0 && ix < s->w_in) dr[ix] += sr[ox];
        }
      }
    }
  }
}

/* The K x P column matrix of image n, group g of x: the group's channels themselves for a direct
 * plan, else their im2col in p->col (overwritten). */
static const float *group_columns(hfc_nn_conv_plan *p, const float *x, int n, int g) {
  const hfc_nn_conv2d_shape *s = &p->s;
  size_t x_img = (size_t)s->c_in * s->h_in * s->w_in;
  const float *xg = x + n * x_img + (size_t)g * p->cin_g * s->h_in * s->w_in;
  if (p->direct) return xg;
  im2col(p, xg, p->col);
  return p->col;
}

static int ref_forward(hfc_nn_conv_plan *p, const float *x, const float *w, const float *b,
                       float *y) {
  const hfc_nn_conv2d_shape *s = &p->s;
  size_t y_img = (size_t)s->c_out * p->P;
  for (int n = 0; n < s->n; n++) {
    for (int g = 0; g < s->groups; g++) {
      const float *col = group_columns(p, x, n, g);
      blas_threads(p);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, p->cout_g, p->P, p->K, 1.0f,
                  w + (size_t)g * p->cout_g * p->K, p->K, col, p->P, 0.0f,
                  y + n * y_img + (size_t)g * p->cout_g * p->P, p->P);
    }
    if (b) {
      float *yn = y + n * y_img;
      int nt = plan_threads(p);
#pragma omp parallel for schedule(static) \
    num_threads(nt) if ((long)s->n * s->c_out * p->P >= HFC__NN_PAR_MIN)
      for (int c = 0; c < s->c_out; c++) {
        float *yc = yn + (size_t)c * p->P;
        for (int q = 0; q < p->P; q++) yc[q] += b[c];
      }
    }
  }
  return HFC_OK;
}

static int ref_backward_data(hfc_nn_conv_plan *p, const float *dy, const float *w, float *dx) {
  const hfc_nn_conv2d_shape *s = &p->s;
  size_t x_img = (size_t)s->c_in * s->h_in * s->w_in, y_img = (size_t)s->c_out * p->P;
  for (int n = 0; n < s->n; n++) {
    for (int g = 0; g < s->groups; g++) {
      float *dxg = dx + n * x_img + (size_t)g * p->cin_g * s->h_in * s->w_in;
      const float *dyg = dy + n * y_img + (size_t)g * p->cout_g * p->P;
      const float *wg = w + (size_t)g * p->cout_g * p->K;
      blas_threads(p);
      if (p->direct) {
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, p->K, p->P, p->cout_g, 1.0f, wg, p->K,
                    dyg, p->P, 0.0f, dxg, p->P);
      } else {
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, p->K, p->P, p->cout_g, 1.0f, wg, p->K,
                    dyg, p->P, 0.0f, p->col, p->P);
        memset(dxg, 0, sizeof(float) * (size_t)p->cin_g * s->h_in * s->w_in);
        col2im(p, p->col, dxg);
      }
    }
  }
  return HFC_OK;
}

static int ref_backward_weights(hfc_nn_conv_plan *p, const float *x, const float *dy, float *dw,
                                float *db) {
  const hfc_nn_conv2d_shape *s = &p->s;
  size_t y_img = (size_t)s->c_out * p->P;
  for (int n = 0; n < s->n; n++) {
    for (int g = 0; g < s->groups; g++) {
      const float *col = group_columns(p, x, n, g);
      blas_threads(p);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, p->cout_g, p->K, p->P, 1.0f,
                  dy + n * y_img + (size_t)g * p->cout_g * p->P, p->P, col, p->P,
                  n == 0 ? 0.0f : 1.0f, dw + (size_t)g * p->cout_g * p->K, p->K);
    }
  }
  if (db) {
    int nt = plan_threads(p);
#pragma omp parallel for schedule(static) \
    num_threads(nt) if ((long)s->n * s->c_out * p->P >= HFC__NN_PAR_MIN)
    for (int c = 0; c < s->c_out; c++) {
      double acc = 0.0;
      for (int n = 0; n < s->n; n++) {
        const float *dyc = dy + n * y_img + (size_t)c * p->P;
        for (int q = 0; q < p->P; q++) acc += dyc[q];
      }
      db[c] = (float)acc;
    }
  }
  return HFC_OK;
}

const hfc_nn_conv_backend hfc_nn_conv_backend_ref = {
    "ref", ref_plan_create, ref_plan_free, ref_forward, ref_backward_data, ref_backward_weights};

#ifdef HFC_HAVE_DNNL
extern const hfc_nn_conv_backend hfc_nn_conv_backend_dnnl; /* hfc_nn_conv_dnnl.c */
#endif

const hfc_nn_conv_backend *hfc_nn_conv_backend_default(void) {
#ifdef HFC_HAVE_DNNL
  return &hfc_nn_conv_backend_dnnl;
#else
  return &hfc_nn_conv_backend_ref;
#endif
}

const hfc_nn_conv_backend *hfc_nn_conv_backend_find(const char *name) {
  if (name && strcmp(name, "ref") == 0) return &hfc_nn_conv_backend_ref;
#ifdef HFC_HAVE_DNNL
  if (name && strcmp(name, "dnnl") == 0) return &hfc_nn_conv_backend_dnnl;
#endif
  return NULL;
}
