/* Bilinear point sampling; the convention is in hfc_nn_sample.h. */
#include "nn/hfc_nn_sample.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

int hfc_nn_sample_check(const hfc_nn_sample_shape *s) {
  HFC_RETURN_ERROR_IF(s->n <= 0 || s->c <= 0 || s->h <= 0 || s->w <= 0 || s->n_points < 0,
                      HFC_EINVAL, "sampling: sizes n %d, c %d, h %d, w %d, points %d must be positive",
                      s->n, s->c, s->h, s->w, s->n_points);
  size_t t;
  HFC_RETURN_ERROR_IF(hfc_size_mul((size_t)s->n * (size_t)s->c, (size_t)s->h * (size_t)s->w, &t) < 0 ||
                          hfc_size_mul((size_t)s->n * (size_t)s->c, (size_t)s->n_points, &t) < 0,
                      HFC_EINVAL, "sampling: sizes overflow");
  return 0;
}

/* The four corners of a point: flat offsets into one channel and weights (0 for outside). */
typedef struct {
  ptrdiff_t off[4];
  double wt[4];
  double fx, fy;
  int inside; /* some corner inside the map */
} corners;

static void point_corners(double x, double y, int h, int w, corners *k) {
  k->inside = 0;
  for (int i = 0; i < 4; i++) {
    k->off[i] = 0;
    k->wt[i] = 0;
  }
  if (!(x > -1.0 && x < (double)w && y > -1.0 && y < (double)h)) return; /* also NaN */
  double x0 = floor(x), y0 = floor(y);
  k->fx = x - x0;
  k->fy = y - y0;
  int ix = (int)x0, iy = (int)y0;
  const int cx[4] = {ix, ix + 1, ix, ix + 1}, cy[4] = {iy, iy, iy + 1, iy + 1};
  const double wt[4] = {(1 - k->fx) * (1 - k->fy), k->fx * (1 - k->fy), (1 - k->fx) * k->fy,
                        k->fx * k->fy};
  for (int i = 0; i < 4; i++) {
    if (cx[i] < 0 || cx[i] >= w || cy[i] < 0 || cy[i] >= h) continue;
    k->off[i] = (ptrdiff_t)cy[i] * w + cx[i];
    k->wt[i] = wt[i];
    k->inside = 1;
  }
}

/* The corner's value or 0 when outside (weight 0 marks outside only together with validity). */
static int corner_valid(double x, double y, int h, int w, int i) {
  int ix = (int)floor(x) + (i & 1), iy = (int)floor(y) + (i >> 1);
  return ix >= 0 && ix < w && iy >= 0 && iy < h;
}

static void channel_means(const hfc_nn_sample_shape *s, const float *feat, double *mean) {
  size_t hw = (size_t)s->h * (size_t)s->w;
  size_t nc = (size_t)s->n * (size_t)s->c;
#pragma omp parallel for schedule(static) if (nc * hw > 65536)
  for (size_t i = 0; i < nc; i++) {
    const float *f = feat + i * hw;
    double acc = 0;
    for (size_t k = 0; k < hw; k++) acc += f[k];
    mean[i] = acc / (double)hw;
  }
}

int hfc_nn_sample_forward(const hfc_nn_sample_shape *s, const float *feat, const float *pts,
                          const float *vis, float *out) {
  HFC_FORWARD_IF_ERROR(hfc_nn_sample_check(s));
  double *mean = NULL;
  if (vis) {
    HFC_NEW_ARRAY(mean, (size_t)s->n * (size_t)s->c);
    if (!mean) return HFC_ENOMEM;
    channel_means(s, feat, mean);
  }
  const size_t hw = (size_t)s->h * (size_t)s->w, np = (size_t)s->n_points, C = (size_t)s->c;
  const size_t total = (size_t)s->n * np;
#pragma omp parallel for schedule(static) if (total * C > 16384)
  for (size_t q = 0; q < total; q++) {
    size_t b = q / np;
    corners k;
    point_corners(pts[2 * q], pts[2 * q + 1], s->h, s->w, &k);
    const float *fb = feat + b * C * hw;
    float *o = out + q * C;
    double v = vis ? vis[q] : 1.0;
    for (size_t c = 0; c < C; c++) {
      const float *f = fb + c * hw;
      double acc = 0;
      if (k.inside)
        for (int i = 0; i < 4; i++) acc += k.wt[i] * f[k.off[i]];
      if (vis) acc = v * acc + (1.0 - v) * mean[b * C + c];
      o[c] = (float)acc;
    }
  }
  free(mean);
  return 0;
}

int hfc_nn_sample_backward(const hfc_nn_sample_shape *s, const float *feat, const float *pts,
                           const float *vis, const float *d_out, float *d_feat, float *d_pts,
                           float *d_vis) {
  HFC_FORWARD_IF_ERROR(hfc_nn_sample_check(s));
  const size_t hw = (size_t)s->h * (size_t)s->w, np = (size_t)s->n_points, C = (size_t)s->c;
  const size_t N = (size_t)s->n, total = N * np;
  double *mean = NULL;
  if (vis && d_vis) {
    HFC_NEW_ARRAY(mean, N * C);
    if (!mean) return HFC_ENOMEM;
    channel_means(s, feat, mean);
  }
  /* Points and visibility: independent per point. */
  if (d_pts || (vis && d_vis)) {
#pragma omp parallel for schedule(static) if (total * C > 16384)
    for (size_t q = 0; q < total; q++) {
      size_t b = q / np;
      double x = pts[2 * q], y = pts[2 * q + 1];
      corners k;
      point_corners(x, y, s->h, s->w, &k);
      const float *fb = feat + b * C * hw;
      const float *g = d_out + q * C;
      double v = vis ? vis[q] : 1.0;
      double gx = 0, gy = 0, gv = 0;
      int ok[4] = {0, 0, 0, 0};
      if (k.inside)
        for (int i = 0; i < 4; i++) ok[i] = corner_valid(x, y, s->h, s->w, i);
      for (size_t c = 0; c < C; c++) {
        const float *f = fb + c * hw;
        double val[4];
        for (int i = 0; i < 4; i++) val[i] = ok[i] ? f[k.off[i]] : 0.0;
        if (k.inside) {
          gx += g[c] * ((1 - k.fy) * (val[1] - val[0]) + k.fy * (val[3] - val[2]));
          gy += g[c] * ((1 - k.fx) * (val[2] - val[0]) + k.fx * (val[3] - val[1]));
        }
        if (mean) {
          double smp = 0;
          for (int i = 0; i < 4; i++) smp += k.wt[i] * val[i];
          gv += g[c] * (smp - mean[b * C + c]);
        }
      }
      if (d_pts && k.inside) {
        d_pts[2 * q] += (float)(v * gx);
        d_pts[2 * q + 1] += (float)(v * gy);
      }
      if (mean) d_vis[q] += (float)gv;
    }
  }
  /* Features: one (batch, channel) plane per task, points in a fixed order: deterministic. */
  if (d_feat) {
    const size_t nc = N * C;
#pragma omp parallel for schedule(static) if (nc * np > 16384)
    for (size_t bc = 0; bc < nc; bc++) {
      size_t b = bc / C, c = bc % C;
      float *df = d_feat + bc * hw;
      double gsum = 0; /* for the mean term */
      for (size_t p = 0; p < np; p++) {
        size_t q = b * np + p;
        double g = d_out[q * C + c];
        double v = vis ? vis[q] : 1.0;
        if (vis) gsum += (1.0 - v) * g;
        corners k;
        point_corners(pts[2 * q], pts[2 * q + 1], s->h, s->w, &k);
        if (!k.inside) continue;
        for (int i = 0; i < 4; i++)
          if (k.wt[i] != 0) df[k.off[i]] += (float)(v * k.wt[i] * g);
      }
      if (vis && gsum != 0) {
        float add = (float)(gsum / (double)hw);
        for (size_t i = 0; i < hw; i++) df[i] += add;
      }
    }
  }
  free(mean);
  return 0;
}
