/* Bilinear sampling of feature maps at 2D points, with gradients to the features and to the
 * points (DisplaceNet's feature attachment), optionally visibility-aware.
 *
 * Layouts: feat [n, c, h, w] (NCHW float32), pts [n, n_points, 2] as (x, y), out
 * [n, n_points, c], vis [n, n_points] or NULL.
 *
 * Convention: pixel coordinates with pixel centres at integers (OpenCV's): feat[.., y, x] is the
 * value at (x, y); x = 0 is the centre of the first column, x = w - 1 that of the last. With
 * x0 = floor(x), y0 = floor(y), fx = x - x0, fy = y - y0 the sample is
 *   (1-fx)(1-fy) F(x0, y0) + fx (1-fy) F(x0+1, y0) + (1-fx) fy F(x0, y0+1) + fx fy F(x0+1, y0+1)
 * where F is zero outside [0, w-1] x [0, h-1] (zero padding). This equals PyTorch's
 * grid_sample(mode="bilinear", padding_mode="zeros", align_corners=True) with
 * grid = 2 x / (w - 1) - 1. So a point on the last column (x = w - 1) takes that column exactly,
 * and the value fades linearly to 0 between x = w - 1 and x = w (and between -1 and 0); points
 * with x <= -1, x >= w, the same for y, or a non-finite coordinate sample 0 and get zero gradient.
 * The function is piecewise bilinear: at integer coordinates the point gradient is the one of the
 * cell to the right / below (that of floor), as in PyTorch.
 *
 * Visibility (vis != NULL, values in [0, 1], 1 visible): out = vis * sample + (1 - vis) * mean,
 * mean = the spatial mean of feat[n, c] over all h * w pixels. A 0/1 mask gives DisplaceNet's
 * rule: visible points take the sampled feature, occluded ones the map's mean.
 *
 * Backward outputs ACCUMULATE (+=), so that several losses can add up; any may be NULL.
 * Results do not depend on the thread count. */
#ifndef HFC_NN_SAMPLE_H
#define HFC_NN_SAMPLE_H

#include <stddef.h>

typedef struct hfc_nn_sample_shape {
  int n, c, h, w;
  int n_points; /* per batch item */
} hfc_nn_sample_shape;

/* Positive sizes whose products fit; HFC_EINVAL naming the field. */
int hfc_nn_sample_check(const hfc_nn_sample_shape *s);

int hfc_nn_sample_forward(const hfc_nn_sample_shape *s, const float *feat, const float *pts,
                          const float *vis, float *out);

/* d_out [n, n_points, c]; d_feat like feat, d_pts like pts, d_vis like vis (only with vis). */
int hfc_nn_sample_backward(const hfc_nn_sample_shape *s, const float *feat, const float *pts,
                           const float *vis, const float *d_out, float *d_feat, float *d_pts,
                           float *d_vis);

#endif
