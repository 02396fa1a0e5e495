/* Green-screen keying (see hfc_key.h and docs/keying.md).
 *
 * Notation: I the pixel (RGB, 0..1), B the clean plate (the screen as it is behind the actor,
 * shadows included), F the foreground colour, alpha the coverage: I = alpha F + (1-alpha) B.
 * K is the key colour, Kn = K / |K| and b(I) = I . Kn the brightness along the key.
 *
 *   1. K from the border (per-channel median of screen-like border pixels) unless given;
 *      noise std from horizontal neighbour differences there. JPEG-style subsampled chroma is
 *      detected from its missing high frequencies (chroma_sharpness).
 *   2. Screen candidates: the 3x3 mean's chromaticity (r, g) lies within `tolerance` (+ 3
 *      noise std) of the screen's chromaticity set read off the border (chroma_lut). Shadows
 *      and uneven light change brightness, not chromaticity, so they stay candidates; green
 *      clothing usually differs by a few hundredths and drops out. Sharp brightness steps
 *      (3x3 range above edge_contrast) and the 2-px surroundings of non-candidates are removed.
 *   3. The candidates split into 8-connected regions. Regions touching the frame border are
 *      screen; their push-pull interpolation B1 predicts the screen everywhere else. An
 *      enclosed region (the gap between an arm and the body) is screen too when its mean colour
 *      is a shade of B1 (brightness ratio in [shadow_min, 1.5], chromaticity within 1.5 %).
 *      The clean plate B is the push-pull interpolation of all screen regions at the 2x2
 *      level: smooth (noise / 3), but it follows shadows, the cove and the floor.
 *   4. Core (certain foreground): not screen, at least 1 px (JPEG: 3 px) from the screen and
 *      from any pixel that is a shade of B (gaps between fingers and hair strands too small to
 *      flood), and not on a mixing ramp toward B (Sobel gradient of I parallel to I - B and
 *      linear down to B: motion blur, anti-aliased edges). F = push-pull interpolation of the
 *      core: exact on it, extrapolated outward.
 *   5. Outside the core, alpha comes from unmixing against candidate foreground colours: the
 *      first core pixel in each of 16 directions and the interpolated F. Each candidate is
 *      fitted with the shading-tolerant model I - B = a F - alpha B (the prior pulls a/alpha
 *      toward 1, so a darker rim or a lighter streak of the same material costs little) and
 *      the best-fitting candidate gives alpha. JPEG input is unmixed in YCbCr with chroma
 *      down-weighted, because its chroma is blurred and rings across 16-px blocks, and the
 *      result is refined in the uncertain band by a 3x3 guided filter with the full-resolution
 *      luma as guide (alpha ~ a Y + b locally).
 *      Where alpha is locally planar (3x3 plane-fit residual within the noise) the plane's
 *      value replaces it, so motion-blur ramps lose most of their noise and sharp edges keep
 *      theirs. Values within max(clip, 3 noise std) of 0 or 1 snap to 0 or 1; core is 1 and
 *      the screen's interior (3 px inside the screen regions) is 0.
 *   6. Mask = alpha >= 0.5; open/close; keep the N largest 8-connected components >= min_area;
 *      fill holes (4-connected, not touching the border) unless a quarter of them is screen
 *      or half of them is confidently background; alpha follows the mask (0 in dropped
 *      components and beyond soft_radius from the mask, 1 in filled holes, >= 0.5 inside).
 * Every per-pixel loop is independent per row (OpenMP, static schedule) and no float is
 * reduced across threads, so the result does not depend on the thread count. Work after
 * step 3 is restricted to pixels outside the screen's interior, a small part of a frame. */
#include "image/hfc_key.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "shim/hfc_cvkey_shim.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Tuning constants (see docs/keying.md for why each has its value). */
#define LUT_N 128            /* chromaticity table cells per axis */
#define N_ARCS 16            /* border arcs sampled for the screen's chromaticities */
#define N_DIRS 16            /* directions searched for foreground candidates */
#define MU2 0.05f            /* squared weight of the brightness prior in unmixing */
#define REGION_CHROMA 0.015f /* chromaticity offset an enclosed screen region may have */
#define SHADE_MIN 0.8f       /* a pixel this close to a shade of B is not core... */
#define SHADE_MAX 1.25f
#define NOISE_CLIP 3.0f      /* alpha within this many noise std of 0 or 1 snaps */
#define JPEG_SHARPNESS 0.15f /* chroma/luma high-frequency ratio below which chroma is subsampled \
                              */
#define JPEG_CHROMA_W 0.01f  /* weight of chroma against luma when unmixing subsampled input */
#define JPEG_CLIP 0.4f       /* subsampled input: alpha within this of 0 or 1 snaps (ringing) */
#define JPEG_GF_RADIUS 1     /* guided-filter window radius of the JPEG refinement (px) */
#define JPEG_GF_EPS 1e-4f    /* its ridge: about (0.01 luma)^2, the JPEG error of luma */
#define JPEG_GF_BAND 1       /* the uncertain band is dilated by this (px) */
#define JPEG_GF_SNAP 0.05f   /* its output within this of 0 or 1 snaps (keeps sharpening slopes) */
#define JPEG_SIGMA 0.006f    /* noise floor for subsampled input */
#define SHARPEN_SLOPE 0.28f  /* JPEG: alpha slopes (1/px) from here to 0.8 are steepened */

hfc_key_opts hfc_key_opts_default(void) {
  hfc_key_opts o;
  memset(&o, 0, sizeof o);
  o.has_key = 0;
  o.tolerance = 0.03;
  o.edge_contrast = 0.33;
  o.shadow_min = 0.62;
  o.clip_black = 0.03;
  o.clip_white = 0.03;
  o.morph_radius = 0;
  o.components = 1;
  o.min_area = 64;
  o.fill_holes = 1;
  o.soft_radius = 24;
  o.despill_balance = 0.5;
  return o;
}

int hfc_key_opts_check(const hfc_key_opts *o) {
  if (o->has_key)
    for (int c = 0; c < 3; c++)
      HFC_RETURN_ERROR_IF(!(o->key_rgb[c] >= 0 && o->key_rgb[c] <= 1), HFC_EINVAL,
                          "key: key colour component %g is not in [0, 1]", o->key_rgb[c]);
  HFC_RETURN_ERROR_IF(!(o->tolerance > 0 && o->tolerance <= 1), HFC_EINVAL,
                      "key: tolerance %g is not in (0, 1]", o->tolerance);
  HFC_RETURN_ERROR_IF(!(o->edge_contrast > 0 && o->edge_contrast <= 5), HFC_EINVAL,
                      "key: edge contrast %g is not in (0, 5]", o->edge_contrast);
  HFC_RETURN_ERROR_IF(!(o->shadow_min > 0 && o->shadow_min < 1), HFC_EINVAL,
                      "key: shadow minimum %g is not in (0, 1)", o->shadow_min);
  HFC_RETURN_ERROR_IF(!(o->clip_black >= 0 && o->clip_black < 0.5), HFC_EINVAL,
                      "key: clip black %g is not in [0, 0.5)", o->clip_black);
  HFC_RETURN_ERROR_IF(!(o->clip_white >= 0 && o->clip_white < 0.5), HFC_EINVAL,
                      "key: clip white %g is not in [0, 0.5)", o->clip_white);
  HFC_RETURN_ERROR_IF(o->morph_radius < 0 || o->morph_radius > 64, HFC_EINVAL,
                      "key: morphology radius %d is not in [0, 64]", o->morph_radius);
  HFC_RETURN_ERROR_IF(o->components < 0, HFC_EINVAL, "key: components %d is negative",
                      o->components);
  HFC_RETURN_ERROR_IF(o->min_area < 0, HFC_EINVAL, "key: minimum area %lld is negative",
                      (long long)o->min_area);
  HFC_RETURN_ERROR_IF(o->soft_radius < 0 || o->soft_radius > 1024, HFC_EINVAL,
                      "key: soft radius %d is not in [0, 1024]", o->soft_radius);
  HFC_RETURN_ERROR_IF(!(o->despill_balance >= 0 && o->despill_balance <= 1), HFC_EINVAL,
                      "key: despill balance %g is not in [0, 1]", o->despill_balance);
  return HFC_OK;
}

void hfc_key_result_free(hfc_key_result *r) {
  if (!r) return;
  hfc_image_free(r->alpha);
  hfc_image_free(r->mask);
  memset(r, 0, sizeof *r);
}

/* ---------------------------------------------------------------- small helpers */

static float dot3(const float *a, const float *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void swapf(float *a, float *b) {
  float t = *a;
  *a = *b;
  *b = t;
}

/* Median of v[0..n) by quickselect (reorders v); n > 0. */
static float median(float *v, size_t n) {
  size_t k = n / 2, lo = 0, hi = n - 1;
  while (lo < hi) {
    float pivot = v[lo + (hi - lo) / 2];
    size_t i = lo, j = hi;
    while (i <= j) {
      while (v[i] < pivot) i++;
      while (v[j] > pivot) j--;
      if (i <= j) {
        swapf(&v[i], &v[j]);
        i++;
        if (j == 0) break;
        j--;
      }
    }
    if (k <= j)
      hi = j;
    else if (k >= i)
      lo = i;
    else
      break;
  }
  return v[k];
}

/* Interleaved RGB F32 copy of img (3 or 4 channels, alpha dropped), clamped to [0, 1]. */
static int to_rgb(const hfc_image *img, const char *label, float **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(img->channels < 3, HFC_EUNSUPPORTED,
                      "%s: %d-channel image; keying needs colour (RGB)", label, (int)img->channels);
  int32_t w = img->width, h = img->height, ch = img->channels;
  float *rgb = hfc_malloc_array((size_t)w * (size_t)h, 3 * sizeof(float));
  if (!rgb) return HFC_ENOMEM;
  float lut8[256];
  for (int i = 0; i < 256; i++) lut8[i] = (float)i * (1.0f / 255.0f); /* as hfc_image_convert */
  hfc_pixel_type t = img->type;
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++) {
    const void *row = hfc_image_row(img, y);
    float *d = rgb + (size_t)y * w * 3;
    for (int32_t x = 0; x < w; x++)
      for (int c = 0; c < 3; c++) {
        size_t i = (size_t)x * ch + c;
        float v;
        switch (t) {
          case HFC_PIXEL_U8:
            v = lut8[((const uint8_t *)row)[i]];
            break;
          case HFC_PIXEL_U16:
            v = ((const uint16_t *)row)[i] * (1.0f / 65535.0f);
            break;
          case HFC_PIXEL_F16:
            v = hfc_half_to_float(((const uint16_t *)row)[i]);
            break;
          default:
            v = ((const float *)row)[i];
            break;
        }
        if (!(v >= 0)) v = 0; /* NaN and negatives */
        if (v > 1) v = 1;
        d[(size_t)x * 3 + c] = v;
      }
  }
  *out = rgb;
  return HFC_OK;
}

/* ---------------------------------------------------------------- the border */

static int ring_width(int32_t w, int32_t h) {
  int m = (w < h ? w : h) / 50;
  return m < 2 ? 2 : m;
}

/* Runs body for the pixels (x, y) of the border ring, row by row; on large frames only for
 * every ring_step-th diagonal, which keeps about 20000 samples: plenty for medians. */
static int ring_step(int32_t w, int32_t h) {
  double n_ring = 2.0 * ring_width(w, h) * ((double)w + (double)h);
  int s = (int)(n_ring / 20000);
  return s < 1 ? 1 : s;
}
#define FOR_RING(w, h, rw, x, y, body)                                    \
  for (int32_t y = 0, step_ = ring_step(w, h); y < (h); y++) {            \
    int full_ = y < (rw) || y >= (h) - (rw);                              \
    for (int32_t x = 0; x < (w); x++) {                                   \
      if (!full_ && x == (rw)) x = (w) - (rw) > (rw) ? (w) - (rw) : (rw); \
      if (x >= (w)) break;                                                \
      if ((x + y) % step_) continue;                                      \
      body                                                                \
    }                                                                     \
  }

/* A screen pixel's key channel dominates the other two by a clear margin. */
static int screen_like(const float *p, int kp) {
  float a = p[(kp + 1) % 3], b = p[(kp + 2) % 3];
  float m = a > b ? a : b;
  return p[kp] > 0.04f && p[kp] - m > 0.2f * p[kp];
}

static int key_channel(const float k[3]) {
  int kp = 1;
  kp = k[0] > k[kp] ? 0 : kp;
  kp = k[2] > k[kp] ? 2 : kp;
  return kp;
}

/* Key colour (unless given) and noise std from the border ring. */
static int estimate_border(const float *rgb, int32_t w, int32_t h, const char *label,
                           const float *given_key, float key[3], float *sigma) {
  int rc = HFC_OK;
  int rw = ring_width(w, h);
  size_t cap = (size_t)2 * rw * ((size_t)w + (size_t)h) * 3 + 16;
  float *vals = NULL;
  uint8_t *ok = NULL;
  HFC_NEW_ARRAY(vals, cap);
  HFC_NEW_ZEROED(ok, (size_t)w * h);
  if (!vals || !ok) {
    rc = HFC_ENOMEM;
    goto out;
  }
  int kp;
  if (given_key) {
    kp = key_channel(given_key);
  } else {
    float sum[3] = {0, 0, 0};
    FOR_RING(w, h, rw, x, y, {
      const float *p = rgb + ((size_t)y * w + x) * 3;
      for (int c = 0; c < 3; c++) sum[c] += p[c];
    })
    kp = key_channel(sum);
  }
  size_t n = 0, n_ring = 0;
  FOR_RING(w, h, rw, x, y, {
    n_ring++;
    if (screen_like(rgb + ((size_t)y * w + x) * 3, kp)) {
      ok[(size_t)y * w + x] = 1;
      n++;
    }
  })
  if (!given_key) {
    if (n < 16 || n < n_ring / 10)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                    "%s: no screen colour on the frame border (give the key colour)", label);
    for (int c = 0; c < 3; c++) {
      size_t k = 0;
      FOR_RING(w, h, rw, x, y, {
        size_t i = (size_t)y * w + x;
        if (ok[i] && k < cap) vals[k++] = rgb[i * 3 + c];
      })
      key[c] = median(vals, k);
    }
  } else {
    memcpy(key, given_key, 3 * sizeof(float));
  }
  /* noise: horizontal neighbour differences of screen-like border pixels; the mean of the
   * smallest 80 % of |d| is 0.5586 std(d) for Gaussian noise, which unlike the median also
   * works on 8-bit data where most |d| are 0 or 1 step */
  {
    size_t k = 0;
    FOR_RING(w, h, rw, x, y, {
      size_t i = (size_t)y * w + x;
      if (x + 1 < w && ok[i] && screen_like(rgb + (i + 1) * 3, kp))
        for (int c = 0; c < 3 && k < cap; c++)
          vals[k++] = fabsf(rgb[i * 3 + c] - rgb[i * 3 + 3 + c]);
    })
    float s = 0.01f;
    if (k >= 16) {
      float q80 = vals[0];
      {
        /* 80th percentile by quickselect on a copy-free pass: select then average below */
        size_t kk = k * 8 / 10;
        size_t lo = 0, hi = k - 1;
        while (lo < hi) {
          float pivot = vals[lo + (hi - lo) / 2];
          size_t i = lo, j = hi;
          while (i <= j) {
            while (vals[i] < pivot) i++;
            while (vals[j] > pivot) j--;
            if (i <= j) {
              swapf(&vals[i], &vals[j]);
              i++;
              if (j == 0) break;
              j--;
            }
          }
          if (kk <= j)
            hi = j;
          else if (kk >= i)
            lo = i;
          else
            break;
        }
        q80 = vals[kk];
      }
      double acc = 0;
      size_t m = 0;
      for (size_t i = 0; i < k; i++)
        if (vals[i] <= q80) {
          acc += vals[i];
          m++;
        }
      s = (float)(acc / (double)m / 0.5586 / 1.41421356);
    }
    *sigma = s < 0.002f ? 0.002f : s;
  }
out:
  free(vals);
  free(ok);
  return rc;
}

int hfc_key_estimate(const hfc_image *img, const char *label, float key_rgb[3]) {
  float *rgb = NULL, sigma;
  HFC_FORWARD_IF_ERROR(to_rgb(img, label, &rgb));
  int rc = estimate_border(rgb, img->width, img->height, label, NULL, key_rgb, &sigma);
  free(rgb);
  return rc;
}

/* The screen's chromaticities (r, g) = (R, G) / (R + G + B): shadows and uneven light change
 * brightness, not chromaticity, so the screen occupies a small region of the (r, g) plane:
 * the wall's paint, the floor's (another batch, another light) and the blends along the cove.
 * That region is read off the border: the median chromaticity of the screen-like pixels of
 * each of 16 angular arcs, joined in order into a closed polyline. lut holds, for every
 * (r, g) cell, the distance to that polyline. */
static float seg_dist(float px, float py, float ax, float ay, float bx, float by) {
  float ex = bx - ax, ey = by - ay, l2 = ex * ex + ey * ey;
  float t = l2 > 0 ? ((px - ax) * ex + (py - ay) * ey) / l2 : 0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  float dx = px - ax - t * ex, dy = py - ay - t * ey;
  return sqrtf(dx * dx + dy * dy);
}

static int chroma_lut(const float *rgb, int32_t w, int32_t h, const float K[3], float *lut) {
  int rc = HFC_OK;
  int rw = ring_width(w, h);
  size_t cap = (size_t)2 * rw * ((size_t)w + (size_t)h) + 16;
  float *vr = NULL, *vg = NULL;
  uint8_t *arc = NULL;
  HFC_NEW_ARRAY(vr, cap);
  HFC_NEW_ARRAY(vg, cap);
  HFC_NEW_ARRAY(arc, cap);
  if (!vr || !vg || !arc) {
    rc = HFC_ENOMEM;
    goto out;
  }
  int kp = key_channel(K);
  size_t n = 0;
  int n_ring[N_ARCS] = {0};
  FOR_RING(w, h, rw, x, y, {
    double ang = atan2((double)y - 0.5 * h, (double)x - 0.5 * w);
    int a = (int)((ang + M_PI) / (2 * M_PI) * N_ARCS);
    a = a < 0 ? 0 : (a >= N_ARCS ? N_ARCS - 1 : a);
    n_ring[a]++;
    const float *p = rgb + ((size_t)y * w + x) * 3;
    float sum = p[0] + p[1] + p[2];
    if (screen_like(p, kp) && sum > 0 && n < cap) {
      vr[n] = p[0] / sum;
      vg[n] = p[1] / sum;
      arc[n] = (uint8_t)a;
      n++;
    }
  })
  /* group the samples by arc (counting sort), then take per-arc medians */
  float pr[N_ARCS], pg[N_ARCS];
  int np = 0;
  {
    size_t start[N_ARCS + 1] = {0};
    for (size_t i = 0; i < n; i++) start[arc[i] + 1]++;
    for (int a = 0; a < N_ARCS; a++) start[a + 1] += start[a];
    float *sr = hfc_malloc_array(n + 1, sizeof(float)),
          *sg = hfc_malloc_array(n + 1, sizeof(float));
    size_t fill[N_ARCS];
    if (!sr || !sg) {
      free(sr);
      free(sg);
      rc = HFC_ENOMEM;
      goto out;
    }
    memcpy(fill, start, sizeof fill);
    for (size_t i = 0; i < n; i++) {
      size_t j = fill[arc[i]]++;
      sr[j] = vr[i];
      sg[j] = vg[i];
    }
    for (int a = 0; a < N_ARCS; a++) {
      size_t k = start[a + 1] - start[a];
      if (k < 8 || (int)k * 5 < n_ring[a]) continue; /* arc mostly covered by the actor */
      pr[np] = median(sr + start[a], k);
      pg[np] = median(sg + start[a], k);
      np++;
    }
    free(sr);
    free(sg);
  }
  if (np == 0) { /* no screen on the border: the key colour alone */
    float sum = K[0] + K[1] + K[2];
    pr[0] = K[0] / sum;
    pg[0] = K[1] / sum;
    np = 1;
  }
#pragma omp parallel for schedule(static)
  for (int gi = 0; gi < LUT_N; gi++)
    for (int ri = 0; ri < LUT_N; ri++) {
      float r = (float)ri / (LUT_N - 1), g = (float)gi / (LUT_N - 1);
      float d = 1e9f;
      for (int k = 0; k < np; k++) {
        int k2 = (k + 1) % np;
        float dk = seg_dist(r, g, pr[k], pg[k], pr[k2], pg[k2]);
        if (dk < d) d = dk;
      }
      lut[gi * LUT_N + ri] = d;
    }
out:
  free(vr);
  free(vg);
  free(arc);
  return rc;
}

/* JPEG usually stores chroma at half resolution (4:2:0): edges are sharp in luma and blurred
 * in chroma. Detected by the horizontal second-difference energy of chroma relative to luma,
 * on every third row: 0.23..0.7 on sensor-noise frames, below 0.1 after 4:2:0 JPEG. */
static float chroma_sharpness(const float *rgb, int32_t w, int32_t h) {
  double ey = 0, ec = 0;
  for (int32_t y = 1; y < h - 1; y += 3)
    for (int32_t x = 1; x + 1 < w; x++) {
      const float *p = rgb + ((size_t)y * w + x) * 3;
      float v[3][3];
      for (int k = 0; k < 3; k++) {
        const float *q = p + (k - 1) * 3;
        v[k][0] = 0.299f * q[0] + 0.587f * q[1] + 0.114f * q[2];
        v[k][1] = -0.169f * q[0] - 0.331f * q[1] + 0.5f * q[2];
        v[k][2] = 0.5f * q[0] - 0.419f * q[1] - 0.081f * q[2];
      }
      float dy = v[1][0] - 0.5f * (v[0][0] + v[2][0]);
      float db = v[1][1] - 0.5f * (v[0][1] + v[2][1]), dr = v[1][2] - 0.5f * (v[0][2] + v[2][2]);
      ey += dy * dy;
      ec += 0.5f * (db * db + dr * dr);
    }
  return ey > 0 ? (float)(ec / ey) : 1.0f;
}

/* ---------------------------------------------------------------- push-pull */

/* Scattered-data interpolation of the known pixels (Gortler et al. 1996, "The Lumigraph",
 * pull-push): sums over 2x2 blocks down to 1x1, then back up, each level blending its own
 * average (weight min(1, known fraction)) with the bilinear upsampling of the coarser level.
 * lv[0] is the 2x2 level; values are finished down to it. */
typedef struct pp_level {
  int w, h;
  float *v;  /* 3 per cell: sums, then values */
  float *wt; /* known-pixel count */
} pp_level;

typedef struct pyramid {
  pp_level lv[40];
  int nl;
} pyramid;

static void pyramid_free(pyramid *p) {
  for (int l = 0; l < p->nl; l++) {
    free(p->lv[l].v);
    free(p->lv[l].wt);
  }
  p->nl = 0;
}

static void bil3(const pp_level *L, float fx, float fy, float out[3]) {
  if (fx < 0) fx = 0;
  if (fy < 0) fy = 0;
  if (fx > L->w - 1) fx = (float)(L->w - 1);
  if (fy > L->h - 1) fy = (float)(L->h - 1);
  int x0 = (int)fx, y0 = (int)fy;
  int x1 = x0 + 1 < L->w ? x0 + 1 : x0, y1 = y0 + 1 < L->h ? y0 + 1 : y0;
  float tx = fx - x0, ty = fy - y0;
  const float *a = L->v + ((size_t)y0 * L->w + x0) * 3, *b = L->v + ((size_t)y0 * L->w + x1) * 3;
  const float *d = L->v + ((size_t)y1 * L->w + x0) * 3, *e = L->v + ((size_t)y1 * L->w + x1) * 3;
  for (int c = 0; c < 3; c++)
    out[c] = (a[c] + (b[c] - a[c]) * tx) * (1 - ty) + (d[c] + (e[c] - d[c]) * tx) * ty;
}

static int push_pull(const float *rgb, const uint8_t *known, int w, int h, const float fallback[3],
                     pyramid *P) {
  memset(P, 0, sizeof *P);
  int lw = (w + 1) / 2, lh = (h + 1) / 2;
  for (;;) {
    pp_level *L = &P->lv[P->nl];
    L->w = lw;
    L->h = lh;
    L->v = hfc_malloc_array((size_t)lw * lh, 3 * sizeof(float));
    L->wt = hfc_malloc_array((size_t)lw * lh, sizeof(float));
    P->nl++;
    if (!L->v || !L->wt) {
      pyramid_free(P);
      return HFC_ENOMEM;
    }
    const pp_level *C = P->nl >= 2 ? &P->lv[P->nl - 2] : NULL; /* the finer level */
    int cw = C ? C->w : w, ch = C ? C->h : h;
#pragma omp parallel for schedule(static) if (lw * lh > 4096)
    for (int Y = 0; Y < lh; Y++)
      for (int X = 0; X < lw; X++) {
        float s[3] = {0, 0, 0}, cnt = 0;
        for (int dy = 0; dy < 2; dy++)
          for (int dx = 0; dx < 2; dx++) {
            int x = 2 * X + dx, y = 2 * Y + dy;
            if (x >= cw || y >= ch) continue;
            size_t i = (size_t)y * cw + x;
            if (C) {
              for (int c = 0; c < 3; c++) s[c] += C->v[i * 3 + c];
              cnt += C->wt[i];
            } else if (known[i]) {
              for (int c = 0; c < 3; c++) s[c] += rgb[i * 3 + c];
              cnt += 1;
            }
          }
        size_t j = (size_t)Y * lw + X;
        for (int c = 0; c < 3; c++) L->v[j * 3 + c] = s[c];
        L->wt[j] = cnt;
      }
    if ((lw == 1 && lh == 1) || P->nl == 40) break;
    lw = (lw + 1) / 2;
    lh = (lh + 1) / 2;
  }
  pp_level *T = &P->lv[P->nl - 1];
  for (size_t j = 0; j < (size_t)T->w * T->h; j++)
    for (int c = 0; c < 3; c++)
      T->v[j * 3 + c] = T->wt[j] > 0 ? T->v[j * 3 + c] / T->wt[j] : fallback[c];
  for (int l = P->nl - 2; l >= 0; l--) {
    pp_level *L = &P->lv[l];
    const pp_level *U = &P->lv[l + 1];
    float full = (float)(1u << (2 * (l + 1))); /* pixels in a full cell of this level */
#pragma omp parallel for schedule(static) if (L->w * L->h > 4096)
    for (int Y = 0; Y < L->h; Y++)
      for (int X = 0; X < L->w; X++) {
        size_t j = (size_t)Y * L->w + X;
        float wt = L->wt[j], cw = wt >= full ? 1.0f : wt / full, up[3];
        bil3(U, X * 0.5f - 0.25f, Y * 0.5f - 0.25f, up);
        for (int c = 0; c < 3; c++) {
          float own = wt > 0 ? L->v[j * 3 + c] / wt : 0;
          L->v[j * 3 + c] = cw * own + (1 - cw) * up[c];
        }
      }
  }
  return HFC_OK;
}

/* Full-resolution value of the 2x2 level at pixel (x, y): smooth (for the clean plate). */
static void pp_smooth(const pyramid *P, int32_t x, int32_t y, float out[3]) {
  bil3(&P->lv[0], (x + 0.5f) * 0.5f - 0.5f, (y + 0.5f) * 0.5f - 0.5f, out);
}

/* ---------------------------------------------------------------- unmixing */

/* Solves E = a F - alpha B (E = I - B) in least squares with the prior MU2 |F|^2 (a - alpha)^2
 * pulling the foreground's brightness factor a / alpha toward 1. Returns the residual (prior
 * included); *alpha is unclamped and *sd its noise std for per-channel noise sigma. */
static float unmix2(const float E[3], const float F[3], const float B[3], float sigma, float *alpha,
                    float *sd) {
  float FF = dot3(F, F), FB = dot3(F, B), BB = dot3(B, B), EF = dot3(E, F), EB = dot3(E, B);
  float a11 = FF * (1 + MU2), a12 = -(FB + MU2 * FF), a22 = BB + MU2 * FF;
  float det = a11 * a22 - a12 * a12;
  if (!(det > 1e-10f)) {
    *alpha = 0;
    *sd = 0;
    return INFINITY;
  }
  float a = (a22 * EF + a12 * EB) / det, b = (-a11 * EB - a12 * EF) / det;
  float r = 0;
  for (int c = 0; c < 3; c++) {
    float t = E[c] - a * F[c] + b * B[c];
    r += t * t;
  }
  r += MU2 * FF * (a - b) * (a - b);
  *alpha = b;
  *sd = sigma * sqrtf(a11 / det);
  return r;
}

static void bilinear_rgb(const float *rgb, int32_t w, int32_t h, float fx, float fy, float out[3]) {
  if (fx < 0) fx = 0;
  if (fy < 0) fy = 0;
  if (fx > w - 1) fx = (float)(w - 1);
  if (fy > h - 1) fy = (float)(h - 1);
  int32_t x0 = (int32_t)fx, y0 = (int32_t)fy;
  int32_t x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
  float tx = fx - x0, ty = fy - y0;
  const float *a = rgb + ((size_t)y0 * w + x0) * 3, *b = rgb + ((size_t)y0 * w + x1) * 3;
  const float *c = rgb + ((size_t)y1 * w + x0) * 3, *d = rgb + ((size_t)y1 * w + x1) * 3;
  for (int k = 0; k < 3; k++)
    out[k] = (a[k] + (b[k] - a[k]) * tx) * (1 - ty) + (c[k] + (d[k] - c[k]) * tx) * ty;
}

/* 1 when pixel (x, y) lies on a mixing ramp toward the clean plate B: the Sobel gradient of I
 * is (mostly) parallel to D = I - B, and following it down for the predicted distance
 * |D| / |gradient| reaches half of D half-way and about zero at the end. Texture edges (the
 * stripes of a green shirt) and shading near an outline fail one of these. */
static int on_ramp(const float *rgb, int32_t w, int32_t h, int32_t x, int32_t y, const float *B,
                   float sigma, float max_len) {
  const float *p = rgb + ((size_t)y * w + x) * 3;
  float D[3], dl = 0;
  for (int c = 0; c < 3; c++) {
    D[c] = p[c] - B[c];
    dl += D[c] * D[c];
  }
  dl = sqrtf(dl);
  if (!(dl > 1e-4f)) return 0;
  int32_t xm = x > 0 ? x - 1 : x, xp = x + 1 < w ? x + 1 : x;
  int32_t ym = y > 0 ? y - 1 : y, yp = y + 1 < h ? y + 1 : y;
  float tot = 0, px = 0, py = 0;
#define PX(xx, yy, c) rgb[((size_t)(yy)*w + (xx)) * 3 + (c)]
  for (int c = 0; c < 3; c++) {
    float gx = (PX(xp, ym, c) + 2 * PX(xp, y, c) + PX(xp, yp, c) - PX(xm, ym, c) -
                2 * PX(xm, y, c) - PX(xm, yp, c)) *
               0.125f;
    float gy = (PX(xm, yp, c) + 2 * PX(x, yp, c) + PX(xp, yp, c) - PX(xm, ym, c) -
                2 * PX(x, ym, c) - PX(xp, ym, c)) *
               0.125f;
    tot += gx * gx + gy * gy;
    px += gx * D[c] / dl;
    py += gy * D[c] / dl;
  }
#undef PX
  float par = px * px + py * py, gnoise = 1.3f * sigma;
  /* parallel, above the noise, and reaching B within max_len px */
  if (!(par >= 0.7f * tot && par > gnoise * gnoise && par * max_len * max_len >= dl * dl)) return 0;
  float g = sqrtf(par), dp = dl / g, ux = -px / g, uy = -py / g;
  float s1[3], s2[3], t1 = 0, t2 = 0;
  bilinear_rgb(rgb, w, h, x + ux * 0.5f * dp, y + uy * 0.5f * dp, s1);
  bilinear_rgb(rgb, w, h, x + ux * dp, y + uy * dp, s2);
  for (int c = 0; c < 3; c++) {
    t1 += (s1[c] - B[c]) * D[c];
    t2 += (s2[c] - B[c]) * D[c];
  }
  t1 /= dl * dl;
  t2 /= dl * dl;
  return fabsf(t1 - 0.5f) <= 0.25f && t2 <= 0.3f;
}

/* ---------------------------------------------------------------- keying */

typedef struct region_stats {
  double a[3], b[3];
  int64_t n;
  int kind; /* 1 touches the frame border, 2 accepted enclosed screen, 3 hole to fill */
} region_stats;

/* Marks components whose pixels lie on the border of the w x h raster. */
static void mark_border(const int32_t *labels, int32_t w, int32_t h, region_stats *rs) {
  for (int32_t x = 0; x < w; x++) {
    rs[labels[x]].kind = 1;
    rs[labels[(size_t)(h - 1) * w + x]].kind = 1;
  }
  for (int32_t y = 0; y < h; y++) {
    rs[labels[(size_t)y * w]].kind = 1;
    rs[labels[(size_t)y * w + w - 1]].kind = 1;
  }
}

/* What the first steps learn about a frame. */
typedef struct frame_info {
  float K[3], Kn[3];
  float sigma;    /* per-channel noise std (floored for JPEG) */
  int subsampled; /* chroma looks 4:2:0 */
  /* Scale-dependent lengths: motion blur and limb widths grow with the frame. */
  float ramp_len; /* longest mixing ramp (px): max(40, min(w, h) / 16) */
  int search_r;   /* foreground candidate search (px): max(12, min(w, h) / 32) */
} frame_info;

/* Steps 2 and 3 on the whole frame: clean[] (1 on screen regions) and the clean-plate
 * pyramid *pb (caller frees with pyramid_free, also on failure). */
static int find_screen(const float *rgb, int32_t w, int32_t h, const uint8_t *gbg,
                       const hfc_key_opts *opts, const frame_info *fi, uint8_t *clean,
                       pyramid *pb) {
  const size_t n = (size_t)w * (size_t)h;
  int rc = HFC_OK;
  float *lut = NULL, *bri = NULL, *bmin = NULL, *bmax = NULL;
  uint8_t *cand = NULL, *notc = NULL, *edge = NULL;
  int32_t *labels = NULL;
  hfc_cvkey_component *comps = NULL;
  region_stats *rs = NULL;
  int n_comp = 0;
  const float *Kn = fi->Kn, sigma = fi->sigma;
  memset(pb, 0, sizeof *pb);
  if (!HFC_NEW_ARRAY(lut, (size_t)LUT_N * LUT_N) || !HFC_NEW_ARRAY(bri, n) ||
      !HFC_NEW_ARRAY(bmin, n) || !HFC_NEW_ARRAY(bmax, n) || !HFC_NEW_ARRAY(cand, n) ||
      !HFC_NEW_ARRAY(notc, n) || !HFC_NEW_ARRAY(edge, n) || !HFC_NEW_ARRAY(labels, n)) {
    rc = HFC_ENOMEM;
    goto out;
  }
  HFC_CHECK_GOTO(rc, chroma_lut(rgb, w, h, fi->K, lut), out);
  {
    /* candidates from 3x3 means (running column sums per row) */
    const float tol = (float)opts->tolerance, dark = 0.12f * sqrtf(dot3(fi->K, fi->K));
#pragma omp parallel for schedule(static)
    for (int32_t y = 0; y < h; y++) {
      int32_t ym = y > 0 ? y - 1 : y, yp = y + 1 < h ? y + 1 : y;
      const float *r0 = rgb + (size_t)ym * w * 3, *r1 = rgb + (size_t)y * w * 3;
      const float *r2 = rgb + (size_t)yp * w * 3;
      float col[3][3]; /* column sums at x-1, x, x+1 (ring buffer) */
      for (int c = 0; c < 3; c++) {
        col[0][c] = r0[c] + r1[c] + r2[c];
        col[1][c] = col[0][c];
      }
      for (int32_t x = 0; x < w; x++) {
        size_t i = (size_t)y * w + x;
        int32_t xp = x + 1 < w ? x + 1 : x;
        for (int c = 0; c < 3; c++)
          col[(x + 2) % 3][c] = r0[xp * 3 + c] + r1[xp * 3 + c] + r2[xp * 3 + c];
        float m[3];
        for (int c = 0; c < 3; c++) m[c] = (col[0][c] + col[1][c] + col[2][c]) * (1.0f / 9);
        float sum = m[0] + m[1] + m[2];
        int ok = dot3(m, Kn) >= dark && !(gbg && gbg[i]);
        if (ok) {
          float inv = 1.0f / sum;
          int ri = (int)(m[0] * inv * (LUT_N - 1) + 0.5f),
              gi = (int)(m[1] * inv * (LUT_N - 1) + 0.5f);
          ok = lut[gi * LUT_N + ri] <= tol + 1.35f * sigma * inv;
        }
        cand[i] = (uint8_t)ok;
        notc[i] = (uint8_t)!ok;
        bri[i] = dot3(r1 + x * 3, Kn);
      }
    }
  }
  HFC_CHECK_GOTO(rc, hfc_cvkey_minmax(bri, w, h, 1, bmin, bmax), out);
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(notc, w, h, HFC_CVKEY_DILATE, 2, 0), out);
  {
    /* a step whose log-brightness range over 3x3 exceeds edge_contrast (and 5 noise std) */
    const float ratio = expf((float)opts->edge_contrast) - 1;
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) {
      float range = bmax[i] - bmin[i], lo = bmin[i] > 1e-3f ? bmin[i] : 1e-3f;
      edge[i] = (uint8_t)(range > lo * ratio && range > 5.0f * sigma);
    }
  }
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(edge, w, h, HFC_CVKEY_DILATE, 1, 0), out);
  for (size_t i = 0; i < n; i++) cand[i] = (uint8_t)(cand[i] && !notc[i] && !edge[i]);

  HFC_CHECK_GOTO(rc, hfc_cvkey_components(cand, w, h, 8, labels, &n_comp, &comps), out);
  rs = calloc((size_t)n_comp + 1, sizeof *rs);
  if (!rs) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  mark_border(labels, w, h, rs);
  rs[0].kind = 0;
  int any_enclosed = 0;
  for (size_t i = 0; i < n; i++) {
    int l = labels[i];
    clean[i] = (uint8_t)(l && rs[l].kind == 1);
    if (l && rs[l].kind != 1) any_enclosed = 1;
  }
  HFC_CHECK_GOTO(rc, push_pull(rgb, clean, w, h, fi->K, pb), out);
  if (any_enclosed) {
    for (int32_t y = 0; y < h; y++)
      for (int32_t x = 0; x < w; x++) {
        size_t i = (size_t)y * w + x;
        int l = labels[i];
        if (!l || rs[l].kind == 1) continue;
        float B1[3];
        pp_smooth(pb, x, y, B1);
        for (int c = 0; c < 3; c++) {
          rs[l].a[c] += rgb[i * 3 + c];
          rs[l].b[c] += B1[c];
        }
        rs[l].n++;
      }
    int accepted = 0;
    for (int l = 1; l <= n_comp; l++) {
      region_stats *r = &rs[l];
      if (r->kind == 1 || r->n < 9) continue;
      float mi[3], mb[3];
      for (int c = 0; c < 3; c++) {
        mi[c] = (float)(r->a[c] / (double)r->n);
        mb[c] = (float)(r->b[c] / (double)r->n);
      }
      float bi = dot3(mi, Kn), bb = dot3(mb, Kn);
      if (!(bb > 0)) continue;
      float ratio = bi / bb, off = 0;
      for (int c = 0; c < 3; c++) off += (mi[c] - ratio * mb[c]) * (mi[c] - ratio * mb[c]);
      off = sqrtf(off) / (bi > 1e-3f ? bi : 1e-3f);
      if (ratio >= opts->shadow_min && ratio <= 1.5f && off <= REGION_CHROMA) {
        r->kind = 2;
        accepted = 1;
      }
    }
    if (accepted) {
      for (size_t i = 0; i < n; i++)
        if (labels[i] && rs[labels[i]].kind == 2) clean[i] = 1;
      pyramid_free(pb);
      HFC_CHECK_GOTO(rc, push_pull(rgb, clean, w, h, fi->K, pb), out);
    }
  }
out:
  free(lut);
  free(bri);
  free(bmin);
  free(bmax);
  free(cand);
  free(notc);
  free(edge);
  free(labels);
  free(comps);
  free(rs);
  return rc;
}

typedef struct crop {
  int32_t x0, y0, w, h; /* in frame pixels */
} crop;

/* Steps 4 to 6 on the crop that holds every pixel outside the screen's interior (its own
 * border is screen interior). rgb is the whole frame (W x H); clean and deep are the crop's;
 * alpha (the crop's) receives the final alpha. */
/* ---------------------------------------------------------------- guided filter */

/* Mean over the (2r+1)^2 window clipped to the image (count-normalised); direct sums, as the
 * radius is small and running sums would lose the precision var = E[I^2] - E[I]^2 needs.
 * tmp: w*h scratch. */
static void box_mean(const float *src, float *dst, float *tmp, int32_t w, int32_t h, int r) {
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++) {
    const float *s = src + (size_t)y * w;
    float *t = tmp + (size_t)y * w;
    const float inv = 1.0f / (float)(2 * r + 1);
    for (int32_t x = r; x + r < w; x++) { /* interior: a fixed count (vectorises) */
      float acc = 0;
      for (int32_t k = -r; k <= r; k++) acc += s[x + k];
      t[x] = acc * inv;
    }
    for (int32_t x = 0; x < w; x++) {
      if (x >= r && x + r < w) continue;
      int32_t x0 = x - r < 0 ? 0 : x - r, x1 = x + r >= w ? w - 1 : x + r;
      float acc = 0;
      for (int32_t k = x0; k <= x1; k++) acc += s[k];
      t[x] = acc / (float)(x1 - x0 + 1);
    }
  }
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++) {
    int32_t y0 = y - r < 0 ? 0 : y - r, y1 = y + r >= h ? h - 1 : y + r;
    float *d = dst + (size_t)y * w, inv = 1.0f / (float)(y1 - y0 + 1);
    const float *t0 = tmp + (size_t)y0 * w;
    for (int32_t x = 0; x < w; x++) d[x] = t0[x];
    for (int32_t yy = y0 + 1; yy <= y1; yy++) {
      const float *t = tmp + (size_t)yy * w;
      for (int32_t x = 0; x < w; x++) d[x] += t[x];
    }
    for (int32_t x = 0; x < w; x++) d[x] *= inv;
  }
}

/* He, Sun, Tang's guided filter with a grey guide: within each window alpha ~ a I + b, fitted
 * in least squares with the ridge eps a^2; the output averages the fits of the windows
 * covering a pixel. p is overwritten with the output only where sel[i], clamped to [0, 1]
 * and snapped within JPEG_GF_SNAP of 0 or 1. s3, s2: 3 and 2 w*h floats of scratch. */
static void guided_grey(const float *I, float *p, int32_t w, int32_t h, int r, float eps,
                        const uint8_t *sel, float *s3, float *s2) {
  const size_t n = (size_t)w * (size_t)h;
  float *mI = s3, *mp = s3 + n, *t = s3 + 2 * n, *mIp = s2, *mII = s2 + n;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) {
    mIp[i] = I[i] * p[i];
    mII[i] = I[i] * I[i];
  }
  box_mean(mIp, mIp, t, w, h, r); /* in place: box_mean reads src only in its first pass */
  box_mean(mII, mII, t, w, h, r);
  box_mean(I, mI, t, w, h, r);
  box_mean(p, mp, t, w, h, r);
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) {
    float var = mII[i] - mI[i] * mI[i], cov = mIp[i] - mI[i] * mp[i];
    float a = cov / ((var > 0 ? var : 0) + eps);
    mIp[i] = a;
    mII[i] = mp[i] - a * mI[i];
  }
  box_mean(mIp, mI, t, w, h, r); /* mean a */
  box_mean(mII, mp, t, w, h, r); /* mean b */
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++)
    if (sel[i]) {
      float q = mI[i] * I[i] + mp[i];
      p[i] = q < JPEG_GF_SNAP ? 0.0f : (q > 1 - JPEG_GF_SNAP ? 1.0f : q);
    }
}

/* JPEG refinement (4:2:0 input): chroma is averaged over 2x2 px and smeared by 8x8 blocks,
 * luma is full resolution. Within a 3x3 window alpha ~ a Y + b (the local linear model of
 * matting), so the guided filter of the unmixed alpha with Y as guide restores luma's edges
 * and averages the JPEG error of the single-pixel estimates. Only the uncertain band (soft
 * pixels and the 0.5 contour, dilated by 1 px) changes; the screen's interior and forced
 * background stay 0. Y: full-resolution luma of the crop; s3, s2: 3 and 2 w*h floats, sel:
 * w*h bytes of scratch (all borrowed). */
static int refine_jpeg(const float *Y, const uint8_t *deep, const uint8_t *gbg, int32_t w,
                       int32_t h, float *alpha, float *s3, float *s2, uint8_t *sel) {
  const size_t n = (size_t)w * (size_t)h;
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++)
    for (int32_t x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      float v = alpha[i];
      int m = v >= 0.5f;
      sel[i] = (uint8_t)((v > 0 && v < 1) || (x + 1 < w && (alpha[i + 1] >= 0.5f) != m) ||
                         (y + 1 < h && (alpha[i + w] >= 0.5f) != m));
    }
  HFC_FORWARD_IF_ERROR(hfc_cvkey_morph(sel, w, h, HFC_CVKEY_DILATE, JPEG_GF_BAND, 0));
  for (size_t i = 0; i < n; i++)
    if (deep[i] || (gbg && gbg[i])) sel[i] = 0;
  guided_grey(Y, alpha, w, h, JPEG_GF_RADIUS, JPEG_GF_EPS, sel, s3, s2);
  return HFC_OK;
}

static int key_crop(const float *rgb_frame, int32_t W, int32_t H, const crop *cr,
                    const uint8_t *clean, const uint8_t *deep, const uint8_t *gbg,
                    const pyramid *pb, const hfc_key_opts *opts, const frame_info *fi, float *alpha,
                    hfc_key_result *res) {
  const int32_t w = cr->w, h = cr->h;
  const size_t n = (size_t)w * (size_t)h;
  int rc = HFC_OK;
  float *rgb = NULL, *bhat = NULL, *fhat = NULL, *araw = NULL, *asig = NULL;
  uint8_t *tmp = NULL, *core = NULL, *mask = NULL;
  int32_t *labels = NULL;
  hfc_cvkey_component *comps = NULL;
  region_stats *rs = NULL;
  pyramid pf = {0};
  int n_comp = 0;
  const float *Kn = fi->Kn;
  float sigma = fi->sigma;
  if (!HFC_NEW_ARRAY(rgb, n * 3) || !HFC_NEW_ARRAY(bhat, n * 3) || !HFC_NEW_ARRAY(fhat, n * 3) ||
      !HFC_NEW_ARRAY(araw, n) || !HFC_NEW_ARRAY(asig, n) || !HFC_NEW_ARRAY(tmp, n) ||
      !HFC_NEW_ZEROED(core, n) || !HFC_NEW_ARRAY(mask, n) || !HFC_NEW_ARRAY(labels, n)) {
    rc = HFC_ENOMEM;
    goto out;
  }
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++) {
    memcpy(rgb + (size_t)y * w * 3, rgb_frame + ((size_t)(y + cr->y0) * W + cr->x0) * 3,
           (size_t)w * 3 * sizeof(float));
    for (int32_t x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      if (!deep[i])
        pp_smooth(pb, x + cr->x0, y + cr->y0, bhat + i * 3);
      else
        bhat[i * 3] = bhat[i * 3 + 1] = bhat[i * 3 + 2] = 0;
    }
  }

  /* 4. core and the interpolated foreground */
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) {
    tmp[i] = clean[i];
    if (deep[i] || clean[i]) continue;
    const float *p = rgb + i * 3, *B = bhat + i * 3;
    float bi = dot3(p, Kn), bb = dot3(B, Kn), ratio = bb > 0 ? bi / bb : 0, off = 0;
    for (int c = 0; c < 3; c++) off += (p[c] - ratio * B[c]) * (p[c] - ratio * B[c]);
    tmp[i] = (uint8_t)(ratio >= SHADE_MIN && ratio <= SHADE_MAX &&
                       sqrtf(off) <= 0.04f * bi + 2.5f * sigma);
  }
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(tmp, w, h, HFC_CVKEY_DILATE, fi->subsampled ? 3 : 1, 0), out);
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++)
    for (int32_t x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      if (tmp[i] || (gbg && gbg[i])) continue;
      core[i] = on_ramp(rgb_frame, W, H, x + cr->x0, y + cr->y0, bhat + i * 3, sigma, fi->ramp_len)
                    ? 2
                    : 1;
    }
  for (size_t i = 0; i < n; i++) tmp[i] = core[i] == 2;
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(tmp, w, h, HFC_CVKEY_DILATE, 1, 0), out);
  for (size_t i = 0; i < n; i++) core[i] = (uint8_t)(core[i] == 1 && !tmp[i]);
  {
    const float grey[3] = {0.5f, 0.5f, 0.5f};
    HFC_CHECK_GOTO(rc, push_pull(rgb, core, w, h, grey, &pf), out);
  }
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++)
    for (int32_t x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      if (core[i])
        memcpy(fhat + i * 3, rgb + i * 3, 3 * sizeof(float));
      else if (!deep[i])
        bil3(&pf.lv[0], x * 0.5f - 0.25f, y * 0.5f - 0.25f, fhat + i * 3);
      else
        fhat[i * 3] = fhat[i * 3 + 1] = fhat[i * 3 + 2] = 0;
    }

  /* 5. alpha */
  if (fi->subsampled) {
    /* unmix in YCbCr with the chroma down-weighted (linear maps keep the model valid) */
    const float sw = sqrtf(JPEG_CHROMA_W);
    float *arrs[3] = {rgb, bhat, fhat};
    for (int k = 0; k < 3; k++) {
      float *a = arrs[k];
#pragma omp parallel for schedule(static)
      for (size_t i = 0; i < n; i++) {
        float r = a[i * 3], g = a[i * 3 + 1], b = a[i * 3 + 2];
        a[i * 3] = 0.299f * r + 0.587f * g + 0.114f * b;
        a[i * 3 + 1] = sw * (-0.168736f * r - 0.331264f * g + 0.5f * b);
        a[i * 3 + 2] = sw * (0.5f * r - 0.418688f * g - 0.081312f * b);
      }
    }
    sigma *= 0.67f; /* luma noise of per-channel noise sigma */
  }
  {
    int dirs[N_DIRS][2];
    for (int d = 0; d < N_DIRS; d++) {
      double ang = 2 * M_PI * d / N_DIRS;
      dirs[d][0] = (int)lround(1024 * cos(ang));
      dirs[d][1] = (int)lround(1024 * sin(ang));
    }
#pragma omp parallel for schedule(static)
    for (int32_t y = 0; y < h; y++)
      for (int32_t x = 0; x < w; x++) {
        size_t i = (size_t)y * w + x;
        if (core[i] || deep[i]) {
          araw[i] = core[i] ? 1.0f : 0.0f;
          asig[i] = 0;
          continue;
        }
        const float *p = rgb + i * 3, *B = bhat + i * 3;
        float E[3] = {p[0] - B[0], p[1] - B[1], p[2] - B[2]};
        float best = INFINITY, ba = clean[i] ? 0.0f : 1.0f, bs = 0;
        for (int d = 0; d <= N_DIRS; d++) {
          const float *F = NULL;
          if (d == N_DIRS) {
            F = fhat + i * 3;
          } else {
            /* the first core pixel within search_r; the screen's interior ends the search */
            for (int k = 1; k <= fi->search_r; k++) {
              int32_t xx = x + (dirs[d][0] * k + (dirs[d][0] > 0 ? 512 : -512)) / 1024;
              int32_t yy = y + (dirs[d][1] * k + (dirs[d][1] > 0 ? 512 : -512)) / 1024;
              if (xx < 0 || yy < 0 || xx >= w || yy >= h) break;
              size_t j = (size_t)yy * w + xx;
              if (core[j]) {
                F = rgb + j * 3;
                break;
              }
              if (deep[j]) break;
            }
            if (!F) continue;
          }
          float a, sd, r = unmix2(E, F, B, sigma, &a, &sd);
          if (r < best) {
            best = r;
            ba = a;
            bs = sd;
          }
        }
        araw[i] = ba;
        asig[i] = bs;
      }
  }
  {
    float cb = (float)opts->clip_black, cw = (float)opts->clip_white;
    if (fi->subsampled) {
      cb = cb < JPEG_CLIP ? JPEG_CLIP : cb;
      cw = cw < JPEG_CLIP ? JPEG_CLIP : cw;
    }
#pragma omp parallel for schedule(static)
    for (int32_t y = 0; y < h; y++)
      for (int32_t x = 0; x < w; x++) {
        size_t i = (size_t)y * w + x;
        float a = araw[i], s = asig[i];
        if (deep[i] || (gbg && gbg[i]) || core[i]) {
          alpha[i] = deep[i] || (gbg && gbg[i]) ? 0.0f : 1.0f;
          continue;
        }
        if (x > 0 && y > 0 && x + 1 < w && y + 1 < h && s > 0) {
          /* 3x3 plane fit: its centre value is the mean; used when the residual is noise */
          float v[9], sum = 0, sx = 0, sy = 0, rss = 0;
          int k = 0;
          for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
              float t = araw[(size_t)(y + dy) * w + (x + dx)];
              v[k++] = t;
              sum += t;
              sx += dx * t;
              sy += dy * t;
            }
          float mean = sum / 9, gx = sx / 6, gy = sy / 6;
          k = 0;
          for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
              float r = v[k++] - mean - gx * dx - gy * dy;
              rss += r * r;
            }
          if (rss <= 1.5f * 6 * s * s) a = mean;
        }
        alpha[i] = a;
      }
    if (fi->subsampled) {
      /* rgb holds YCbCr here: its first channel is the guide. bhat and fhat are not read
       * after unmixing and serve as scratch; so does asig (the JPEG clip below ignores it) */
      float *Y = asig;
      for (size_t i = 0; i < n; i++) Y[i] = rgb[i * 3];
      HFC_CHECK_GOTO(rc, refine_jpeg(Y, deep, gbg, w, h, alpha, fhat, bhat, tmp), out);
    }
    if (fi->subsampled) {
      /* JPEG blurs a sharp outline into a 3-4 px ramp: steepen transitions narrower than
       * SHARPEN_SLOPE^-1 px around 0.5 back to about 1 px; wider ramps (motion blur) stay */
      float *sharp = fhat; /* scratch: its first channel */
#pragma omp parallel for schedule(static)
      for (int32_t y = 0; y < h; y++)
        for (int32_t x = 0; x < w; x++) {
          size_t i = (size_t)y * w + x;
          float a = alpha[i];
          sharp[i * 3] = a;
          if (deep[i] || core[i] || x == 0 || y == 0 || x + 1 == w || y + 1 == h) continue;
#define AL(dx, dy) alpha[(size_t)(y + (dy)) * w + (x + (dx))]
          float gx =
              (AL(1, -1) + 2 * AL(1, 0) + AL(1, 1) - AL(-1, -1) - 2 * AL(-1, 0) - AL(-1, 1)) *
              0.125f;
          float gy =
              (AL(-1, 1) + 2 * AL(0, 1) + AL(1, 1) - AL(-1, -1) - 2 * AL(0, -1) - AL(1, -1)) *
              0.125f;
#undef AL
          float g = sqrtf(gx * gx + gy * gy);
          if (g >= SHARPEN_SLOPE && g < 0.8f) sharp[i * 3] = 0.5f + (a - 0.5f) * (0.8f / g);
        }
      for (size_t i = 0; i < n; i++) alpha[i] = sharp[i * 3];
    }
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) {
      if (deep[i] || core[i] || (gbg && gbg[i])) continue;
      float a = alpha[i], s = asig[i];
      if (fi->subsampled) s = 0; /* JPEG: the fixed clip replaces the noise clip (see above) */
      float t0 = NOISE_CLIP * s > cb ? NOISE_CLIP * s : cb;
      float t1 = NOISE_CLIP * s > cw ? NOISE_CLIP * s : cw;
      alpha[i] = a < t0 ? 0.0f : (a > 1 - t1 ? 1.0f : a);
    }
  }

  /* 6. mask cleanup */
  for (size_t i = 0; i < n; i++) mask[i] = alpha[i] >= 0.5f;
  if (opts->morph_radius > 0) {
    HFC_CHECK_GOTO(rc, hfc_cvkey_morph(mask, w, h, HFC_CVKEY_OPEN, opts->morph_radius, 1), out);
    HFC_CHECK_GOTO(rc, hfc_cvkey_morph(mask, w, h, HFC_CVKEY_CLOSE, opts->morph_radius, 1), out);
  }
  HFC_CHECK_GOTO(rc, hfc_cvkey_components(mask, w, h, 8, labels, &n_comp, &comps), out);
  {
    /* rank by area, ties by position: OpenCV's label order is not part of its contract */
    int *order = hfc_malloc_array((size_t)n_comp + 1, sizeof(int));
    uint8_t *kept = hfc_calloc_array((size_t)n_comp + 1, 1);
    if (!order || !kept) {
      free(order);
      free(kept);
      rc = HFC_ENOMEM;
      goto out;
    }
    for (int l = 1; l <= n_comp; l++) order[l - 1] = l;
    for (int a = 1; a < n_comp; a++) { /* insertion sort: few components after keying */
      int l = order[a], b = a - 1;
      while (b >= 0) {
        const hfc_cvkey_component *p = &comps[order[b]], *q = &comps[l];
        int before = p->area > q->area ||
                     (p->area == q->area && (p->y < q->y || (p->y == q->y && p->x <= q->x)));
        if (before) break;
        order[b + 1] = order[b];
        b--;
      }
      order[b + 1] = l;
    }
    int n_keep = 0;
    for (int a = 0; a < n_comp; a++) {
      int l = order[a];
      if (comps[l].area < opts->min_area) break;
      if (opts->components > 0 && n_keep >= opts->components) break;
      kept[l] = 1;
      n_keep++;
    }
    res->n_components = n_keep;
    for (size_t i = 0; i < n; i++) mask[i] = (uint8_t)(labels[i] && kept[labels[i]]);
    free(order);
    free(kept);
  }
  if (opts->fill_holes) {
    /* holes: 4-connected components of the complement that do not reach the crop border
     * (which is screen interior, so this is the frame's hole test too) */
    for (size_t i = 0; i < n; i++) tmp[i] = (uint8_t)!mask[i];
    free(comps);
    comps = NULL;
    HFC_CHECK_GOTO(rc, hfc_cvkey_components(tmp, w, h, 4, labels, &n_comp, &comps), out);
    rs = calloc((size_t)n_comp + 1, sizeof *rs);
    if (!rs) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    mark_border(labels, w, h, rs);
    /* a[0]: screen pixels, a[1]: confidently background, a[2]: forced background */
    for (size_t i = 0; i < n; i++) {
      int l = labels[i];
      if (!l || rs[l].kind == 1) continue;
      rs[l].n++;
      rs[l].a[0] += clean[i];
      rs[l].a[1] += araw[i] < 0.25f;
      rs[l].a[2] += gbg ? gbg[i] : 0;
    }
    int filled = 0;
    for (int l = 1; l <= n_comp; l++) {
      region_stats *r = &rs[l];
      if (r->kind == 1 || !r->n) continue;
      int screen = r->a[0] >= 0.25 * (double)r->n || r->a[1] >= 0.5 * (double)r->n || r->a[2] > 0;
      if (!screen) {
        r->kind = 3;
        filled++;
      }
    }
    res->n_holes_filled = filled;
    if (filled)
      for (size_t i = 0; i < n; i++)
        if (labels[i] && rs[labels[i]].kind == 3) mask[i] = 2;
  }
  /* alpha follows the mask; tmp[] becomes the soft zone around it */
  memcpy(tmp, mask, n);
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(tmp, w, h, HFC_CVKEY_DILATE, opts->soft_radius, 0), out);
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) {
    float a = alpha[i];
    if (mask[i] == 2)
      a = 1;
    else if (mask[i])
      a = a < 0.5f ? 0.5f : a;
    else if (a >= 0.5f || !tmp[i])
      a = 0;
    alpha[i] = a;
  }
out:
  pyramid_free(&pf);
  free(rgb);
  free(bhat);
  free(fhat);
  free(araw);
  free(asig);
  free(tmp);
  free(core);
  free(mask);
  free(labels);
  free(comps);
  free(rs);
  return rc;
}

int hfc_key_compute(const hfc_image *img, const hfc_image *garbage, const hfc_key_opts *opts,
                    const char *label, hfc_key_result *res) {
  memset(res, 0, sizeof *res);
  HFC_FORWARD_IF_ERROR(hfc_key_opts_check(opts));
  if (garbage) {
    HFC_FORWARD_IF_ERROR(hfc_image_check_same_size(img, label, garbage, "garbage mask"));
    HFC_RETURN_ERROR_IF(garbage->channels != 1, HFC_EINVAL, "garbage mask: %d channels, want 1",
                        (int)garbage->channels);
  }
  const int32_t w = img->width, h = img->height;
  const size_t n = (size_t)w * (size_t)h;
  int rc = HFC_OK;
  float *rgb = NULL, *ac = NULL;
  uint8_t *clean = NULL, *deep = NULL, *gbg = NULL, *cclean = NULL, *cdeep = NULL, *cgbg = NULL;
  pyramid pb = {0};
  frame_info fi;

  HFC_CHECK_GOTO(rc, to_rgb(img, label, &rgb), out);
  if (!HFC_NEW_ARRAY(clean, n) || !HFC_NEW_ARRAY(deep, n)) {
    rc = HFC_ENOMEM;
    goto out;
  }
  if (garbage) {
    if (!HFC_NEW_ARRAY(gbg, n)) {
      rc = HFC_ENOMEM;
      goto out;
    }
    for (int32_t y = 0; y < h; y++) {
      const void *row = hfc_image_row(garbage, y);
      for (int32_t x = 0; x < w; x++) {
        int zero;
        switch (garbage->type) {
          case HFC_PIXEL_U8:
            zero = ((const uint8_t *)row)[x] == 0;
            break;
          case HFC_PIXEL_U16:
            zero = ((const uint16_t *)row)[x] == 0;
            break;
          case HFC_PIXEL_F16:
            zero = !(hfc_half_to_float(((const uint16_t *)row)[x]) > 0);
            break;
          default:
            zero = !(((const float *)row)[x] > 0);
            break;
        }
        gbg[(size_t)y * w + x] = (uint8_t)zero;
      }
    }
  }

  /* 1. key, noise, chroma subsampling */
  HFC_CHECK_GOTO(
      rc, estimate_border(rgb, w, h, label, opts->has_key ? opts->key_rgb : NULL, fi.K, &fi.sigma),
      out);
  {
    float kmag = sqrtf(dot3(fi.K, fi.K));
    if (!(kmag > 0.02f))
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: key colour is (nearly) black", label);
    for (int c = 0; c < 3; c++) fi.Kn[c] = fi.K[c] / kmag;
  }
  fi.subsampled = chroma_sharpness(rgb, w, h) < JPEG_SHARPNESS;
  {
    int32_t m = w < h ? w : h;
    fi.ramp_len = m / 16 > 40 ? (float)(m / 16) : 40.0f;
    fi.search_r = m / 32 > 12 ? m / 32 : 12;
  }
  if (fi.subsampled && fi.sigma < JPEG_SIGMA)
    fi.sigma = JPEG_SIGMA; /* JPEG error is not noise-like */

  /* 2, 3. the screen */
  HFC_CHECK_GOTO(rc, find_screen(rgb, w, h, gbg, opts, &fi, clean, &pb), out);
  size_t n_clean = 0;
  for (size_t i = 0; i < n; i++) n_clean += clean[i];
  memcpy(deep, clean, n);
  HFC_CHECK_GOTO(rc, hfc_cvkey_morph(deep, w, h, HFC_CVKEY_ERODE, 3, 0), out);

  /* 4-6 on the bounding box of what is not the screen's interior, with a 2-px margin */
  crop cr = {w, h, 0, 0};
  int32_t x1 = -1, y1 = -1;
  for (int32_t y = 0; y < h; y++)
    for (int32_t x = 0; x < w; x++)
      if (!deep[(size_t)y * w + x]) {
        if (x < cr.x0) cr.x0 = x;
        if (x > x1) x1 = x;
        if (y < cr.y0) cr.y0 = y;
        y1 = y;
      }
  HFC_CHECK_GOTO(rc, hfc_image_create(w, h, 1, HFC_PIXEL_F32, &res->alpha), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(w, h, 1, HFC_PIXEL_U8, &res->mask), out);
  if (x1 >= 0) {
    cr.x0 = cr.x0 - 2 < 0 ? 0 : cr.x0 - 2;
    cr.y0 = cr.y0 - 2 < 0 ? 0 : cr.y0 - 2;
    x1 = x1 + 2 >= w ? w - 1 : x1 + 2;
    y1 = y1 + 2 >= h ? h - 1 : y1 + 2;
    cr.w = x1 - cr.x0 + 1;
    cr.h = y1 - cr.y0 + 1;
    size_t m = (size_t)cr.w * (size_t)cr.h;
    if (!HFC_NEW_ARRAY(ac, m) || !HFC_NEW_ARRAY(cclean, m) || !HFC_NEW_ARRAY(cdeep, m) ||
        (gbg && !HFC_NEW_ARRAY(cgbg, m))) {
      rc = HFC_ENOMEM;
      goto out;
    }
    for (int32_t y = 0; y < cr.h; y++) {
      size_t src = (size_t)(y + cr.y0) * w + cr.x0, dst = (size_t)y * cr.w;
      memcpy(cclean + dst, clean + src, (size_t)cr.w);
      memcpy(cdeep + dst, deep + src, (size_t)cr.w);
      if (gbg) memcpy(cgbg + dst, gbg + src, (size_t)cr.w);
    }
    HFC_CHECK_GOTO(rc, key_crop(rgb, w, h, &cr, cclean, cdeep, cgbg, &pb, opts, &fi, ac, res), out);
    for (int32_t y = 0; y < cr.h; y++)
      memcpy((float *)hfc_image_row(res->alpha, y + cr.y0) + cr.x0, ac + (size_t)y * cr.w,
             (size_t)cr.w * sizeof(float));
  }
  for (int32_t y = 0; y < h; y++) {
    const float *ar = hfc_image_row(res->alpha, y);
    uint8_t *mr = hfc_image_row(res->mask, y);
    for (int32_t x = 0; x < w; x++) mr[x] = ar[x] >= 0.5f ? 255 : 0;
  }
  memcpy(res->key_rgb, fi.K, sizeof fi.K);
  res->noise_sigma = fi.sigma;
  res->screen_fraction = (double)n_clean / (double)n;

out:
  if (rc < 0) hfc_key_result_free(res);
  pyramid_free(&pb);
  free(rgb);
  free(ac);
  free(clean);
  free(deep);
  free(gbg);
  free(cclean);
  free(cdeep);
  free(cgbg);
  return rc;
}

/* ---------------------------------------------------------------- despill */

int hfc_key_despill(const hfc_image *img, const hfc_image *alpha, const float key[3],
                    double balance, hfc_image **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(!(balance >= 0 && balance <= 1), HFC_EINVAL,
                      "despill: balance %g is not in [0, 1]", balance);
  HFC_FORWARD_IF_ERROR(hfc_image_check_same_size(img, "image", alpha, "alpha"));
  HFC_RETURN_ERROR_IF(alpha->channels != 1 || alpha->type != HFC_PIXEL_F32, HFC_EINVAL,
                      "despill: alpha must be 1-channel f32");
  float *rgb = NULL;
  HFC_FORWARD_IF_ERROR(to_rgb(img, "image", &rgb));
  int rc = hfc_image_create(img->width, img->height, 3, HFC_PIXEL_F32, out);
  if (rc < 0) {
    free(rgb);
    return rc;
  }
  const int kp = key_channel(key), q1 = (kp + 1) % 3, q2 = (kp + 2) % 3;
  const float k = (float)balance;
  const int32_t w = img->width, h = img->height;
#pragma omp parallel for schedule(static)
  for (int32_t y = 0; y < h; y++) {
    const float *ar = hfc_image_row(alpha, y);
    float *d = hfc_image_row(*out, y);
    const float *s = rgb + (size_t)y * w * 3;
    for (int32_t x = 0; x < w; x++) {
      float p[3] = {s[x * 3], s[x * 3 + 1], s[x * 3 + 2]};
      if (ar[x] > 0) {
        float a = p[q1], b = p[q2];
        float lim = k * (a > b ? a : b) + (1 - k) * 0.5f * (a + b);
        if (p[kp] > lim) p[kp] = lim;
      }
      memcpy(d + x * 3, p, sizeof p);
    }
  }
  free(rgb);
  return HFC_OK;
}
