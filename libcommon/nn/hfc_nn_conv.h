/* 2D convolution kernels behind one backend table, so that the im2col + CBLAS reference and a
 * fast path (oneDNN) are interchangeable and the tests can run both on the same data.
 *
 * Layouts (PyTorch's, so that safetensors weights load unchanged):
 *   x  [n, c_in, h_in, w_in]              NCHW float32, contiguous
 *   w  [c_out, c_in / groups, k_h, k_w]   OIHW
 *   b  [c_out] or NULL
 *   y  [n, c_out, h_out, w_out]
 *   h_out = (h_in + 2 pad_h - dil_h (k_h - 1) - 1) / stride_h + 1 (same for w).
 * Cross-correlation, as every framework computes it. Zero padding.
 *
 * A plan is made once per shape (oneDNN primitive creation is expensive) and reused every step;
 * the calls below never allocate. Every output buffer is overwritten, not accumulated, so the
 * layer decides whether gradients add up. Results are deterministic for a fixed thread count. */
#ifndef HFC_NN_CONV_H
#define HFC_NN_CONV_H

#include <stddef.h>

typedef struct hfc_nn_conv2d_shape {
  int n, c_in, h_in, w_in;
  int c_out, k_h, k_w;
  int stride_h, stride_w;
  int pad_h, pad_w;
  int dil_h, dil_w;
  int groups;
  int h_out, w_out; /* filled in by hfc_nn_conv2d_shape_check */
} hfc_nn_conv2d_shape;

/* Validates the shape (positive sizes, c_in and c_out divisible by groups, a non-empty output)
 * and fills h_out and w_out. HFC_EINVAL with a message naming the offending field. */
int hfc_nn_conv2d_shape_check(hfc_nn_conv2d_shape *s);

typedef struct hfc_nn_conv_plan hfc_nn_conv_plan; /* opaque, backend-specific */

typedef struct hfc_nn_conv_backend {
  const char *name; /* "ref", "dnnl" */
  /* n_threads <= 0: the current OpenMP setting. *out is owned by the caller: plan_free. */
  int (*plan_create)(const hfc_nn_conv2d_shape *s, int n_threads, hfc_nn_conv_plan **out);
  void (*plan_free)(hfc_nn_conv_plan *p); /* NULL is a no-op */
  /* y = conv(x, w) + b. b may be NULL. */
  int (*forward)(hfc_nn_conv_plan *p, const float *x, const float *w, const float *b, float *y);
  /* dx = dL/dx from dy = dL/dy. */
  int (*backward_data)(hfc_nn_conv_plan *p, const float *dy, const float *w, float *dx);
  /* dw = dL/dw and (when db is not NULL) db = dL/db, summed over the batch. */
  int (*backward_weights)(hfc_nn_conv_plan *p, const float *x, const float *dy, float *dw,
                          float *db);
} hfc_nn_conv_backend;

/* im2col + cblas_sgemm; always available. */
extern const hfc_nn_conv_backend hfc_nn_conv_backend_ref;
/* The fastest backend this build has (oneDNN when compiled in, else ref). Borrowed, static. */
const hfc_nn_conv_backend *hfc_nn_conv_backend_default(void);
/* The backend called name ("ref", "dnnl"), or NULL when this build lacks it. */
const hfc_nn_conv_backend *hfc_nn_conv_backend_find(const char *name);

#endif
