/* Exact Euclidean distance transform (Felzenszwalb & Huttenlocher 2012, section 2 and the
 * 2D separation of section 3), specialised to binary target sets.
 *
 * Pass 1, columns: g(x, y) = |y - y'| for the nearest target y' in column x (or INF), by one
 * forward and one backward sweep; run over blocks of columns so each sweep reads whole cache
 * lines of consecutive rows.
 * Pass 2, rows: D(x)^2 = min_q (x - q)^2 + g(q)^2 over the columns q with finite g, the lower
 * envelope of parabolas. The envelope boundaries z are kept as exact fractions num / den
 * (|num| < 2^33, 0 < den < 2^18), and compared by cross-multiplying in int64, so no rounding
 * decision can drop the wrong parabola; the squared distance comes out as an exact integer.
 *
 * Why our own code rather than cv::distanceTransform(DIST_L2, DIST_MASK_PRECISE): OpenCV's
 * result is exact to float rounding (checked: max error 5e-7 px against brute force), but it
 * runs 12 ms per 1024x1024 on one core (this code: see docs/formats.md), parallelises with TBB
 * outside --threads, and has no notion of an empty target set (it returns 3.2e7). */
#include "image/hfc_dt.h"

#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* Column distance of a column with no target: above any real one (< 65536), and g + 1 rounds
 * back to it in float. Column distances are small integers, so float holds them exactly. */
#define DT_INF 1073741824.0f
#define COL_BLOCK 64
/* Below this many pixels the thread start-up costs more than the work. */
#define PARALLEL_MIN_PIXELS 16384

/* Pixel labels of the mask. */
enum { LAB_BG = 0, LAB_FG = 1, LAB_CONTOUR = 2, N_LABELS = 3 };
/* Labels are bits so that a set of labels is a mask (vectorisable tests). */
#define BIT_BG (1u << LAB_BG)
#define BIT_FG (1u << LAB_FG)
#define BIT_CONTOUR (1u << LAB_CONTOUR)
#define BITS_FOREGROUND (BIT_FG | BIT_CONTOUR)
#define BITS_ALL (BIT_BG | BIT_FG | BIT_CONTOUR)

hfc_dt_opts hfc_dt_opts_default(void) {
  hfc_dt_opts o = {HFC_DT_TO_CONTOUR, 0, 0.0};
  return o;
}

int hfc_dt_opts_check(const hfc_dt_opts *o) {
  HFC_RETURN_ERROR_IF(o->mode != HFC_DT_TO_CONTOUR && o->mode != HFC_DT_TO_FOREGROUND &&
                          o->mode != HFC_DT_TO_BACKGROUND,
                      HFC_EINVAL, "distance transform: invalid mode %d", (int)o->mode);
  HFC_RETURN_ERROR_IF(o->signed_dist != 0 && o->signed_dist != 1, HFC_EINVAL,
                      "distance transform: signed must be 0 or 1, not %d", o->signed_dist);
  HFC_RETURN_ERROR_IF(!(o->max_distance >= 0) || isinf(o->max_distance), HFC_EINVAL,
                      "distance transform: max distance %g is not a finite number >= 0",
                      o->max_distance);
  return HFC_OK;
}

const char *hfc_dt_mode_name(hfc_dt_mode mode) {
  switch (mode) {
    case HFC_DT_TO_CONTOUR:
      return "contour";
    case HFC_DT_TO_FOREGROUND:
      return "foreground";
    case HFC_DT_TO_BACKGROUND:
      return "background";
  }
  return "?";
}

int hfc_dt_is_foreground(const hfc_image *m, int32_t x, int32_t y) {
  const void *row = hfc_image_row(m, y);
  const size_t i = (size_t)x * (size_t)m->channels;
  switch (m->type) {
    case HFC_PIXEL_U8:
      return ((const uint8_t *)row)[i] >= 128;
    case HFC_PIXEL_U16:
      return ((const uint16_t *)row)[i] >= 32768;
    case HFC_PIXEL_F16:
      return hfc_half_to_float(((const uint16_t *)row)[i]) >= 0.5f;
    case HFC_PIXEL_F32:
      return ((const float *)row)[i] >= 0.5f;
  }
  return 0;
}

static void threshold_row(const hfc_image *m, int32_t y, uint8_t *restrict lab) {
  const void *row = hfc_image_row(m, y);
  const size_t c = (size_t)m->channels;
  const int32_t w = m->width;
  switch (m->type) {
    case HFC_PIXEL_U8: {
      const uint8_t *restrict r = row;
      if (c == 1) {
#pragma omp simd
        for (int32_t x = 0; x < w; x++) lab[x] = r[x] >= 128;
      } else {
        for (int32_t x = 0; x < w; x++) lab[x] = r[x * c] >= 128;
      }
      break;
    }
    case HFC_PIXEL_U16:
      for (int32_t x = 0; x < w; x++) lab[x] = ((const uint16_t *)row)[x * c] >= 32768;
      break;
    case HFC_PIXEL_F16:
      for (int32_t x = 0; x < w; x++)
        lab[x] = hfc_half_to_float(((const uint16_t *)row)[x * c]) >= 0.5f;
      break;
    case HFC_PIXEL_F32:
      for (int32_t x = 0; x < w; x++) lab[x] = ((const float *)row)[x * c] >= 0.5f;
      break;
  }
}

/* Label bits of pixel x of a row r (thresholded 0/1) between rows up and down. */
static inline uint8_t label_of(const uint8_t *r, const uint8_t *up, const uint8_t *down, int32_t x,
                               int32_t w) {
  if (!r[x]) return BIT_BG;
  const int edge = (x > 0 && !r[x - 1]) || (x + 1 < w && !r[x + 1]) || !up[x] || !down[x];
  return edge ? BIT_CONTOUR : BIT_FG;
}

/* lab: tight width x height label bits. A foreground pixel is a contour pixel when a 4-neighbour
 * inside the image is background. fg: the thresholded mask (0/1, width * height bytes), kept
 * apart so that the contour pass only reads rows that other threads share.
 * Returns the number of pixels per label in count[]. */
static void label_mask(const hfc_image *m, uint8_t *fg, uint8_t *lab, int par,
                       int64_t count[N_LABELS]) {
  const int32_t w = m->width, h = m->height;
#pragma omp parallel for schedule(static) if (par)
  for (int32_t y = 0; y < h; y++) threshold_row(m, y, fg + (size_t)y * w);
  int64_t n_bg = 0, n_contour = 0;
#pragma omp parallel for schedule(static) if (par) reduction(+ : n_bg, n_contour)
  for (int32_t y = 0; y < h; y++) {
    const uint8_t *restrict r = fg + (size_t)y * w;
    /* Outside the image counts as foreground: a missing row is replaced by the row itself,
     * which is foreground wherever the test matters. */
    const uint8_t *restrict up = y > 0 ? r - w : r, *restrict down = y + 1 < h ? r + w : r;
    uint8_t *restrict l = lab + (size_t)y * w;
    l[0] = label_of(r, up, down, 0, w);
    if (w > 1) l[w - 1] = label_of(r, up, down, w - 1, w);
#pragma omp simd
    for (int32_t x = 1; x < w - 1; x++) {
      const int edge = !r[x - 1] | !r[x + 1] | !up[x] | !down[x];
      l[x] = !r[x] ? BIT_BG : edge ? BIT_CONTOUR : BIT_FG;
    }
    int32_t row_bg = 0, row_contour = 0;
#pragma omp simd reduction(+ : row_bg, row_contour)
    for (int32_t x = 0; x < w; x++) {
      row_bg += l[x] == BIT_BG;
      row_contour += l[x] == BIT_CONTOUR;
    }
    n_bg += row_bg;
    n_contour += row_contour;
  }
  count[LAB_BG] = n_bg;
  count[LAB_CONTOUR] = n_contour;
  count[LAB_FG] = (int64_t)w * h - n_bg - n_contour;
}

/* Scratch of one thread for the envelope of one row. */
typedef struct row_scratch {
  int32_t *v;  /* columns of the parabolas on the envelope */
  int64_t *zn; /* parabola v[k] is lowest from zn[k] / zd[k] (exact fraction) on */
  int64_t *zd;
  int64_t *fv; /* g[v[k]]^2 + v[k]^2 */
  int64_t *d2; /* squared distances of the row */
} row_scratch;

/* Smallest integer >= num / den, for 0 < den < 2^18 and |num| < 2^33, without a 64-bit idiv.
 * The double quotient is exact when it is an integer and otherwise lies more than
 * 1/den > 2^-18 from every integer while its rounding error is below 2^-19, so truncating it
 * gives the true truncated quotient t; then ceil = t + (t * den < num). */
static inline int64_t ceil_div(int64_t num, int64_t den) {
  const int64_t t = (int64_t)((double)num / (double)den);
  return t + (t * den < num);
}

/* Exact squared distances s->d2[0..w) of one row from its column distances g (DT_INF: no
 * target in that column; at least one column has a target). */
static void envelope_row(const float *restrict g, int32_t w, const row_scratch *s) {
  int32_t *restrict v = s->v;
  int64_t *restrict zn = s->zn, *restrict zd = s->zd, *restrict fv = s->fv;
  int64_t *restrict d2 = s->d2;
  const int64_t last = w - 1;
  int k = -1;
  for (int32_t q = 0; q < w; q++) {
    if (g[q] >= DT_INF) continue;
    /* Parabola q, shifted: (x - q)^2 + g^2 = x^2 - 2qx + fq. */
    const int64_t gq = (int64_t)g[q], fq = gq * gq + (int64_t)q * q;
    int64_t num = 0, den = 1;
    while (k >= 0) {
      num = fq - fv[k];
      den = 2 * (q - (int64_t)v[k]);
      /* Parabola q takes over from v[k] at num / den; if that is not after the start of v[k],
       * v[k] is nowhere lowest. */
      if (k > 0 && num * zd[k] <= zn[k] * den) {
        k--;
        continue;
      }
      break;
    }
    /* Lowest only beyond the last column: it never is, also after later parabolas come. So
     * every kept boundary is <= last, and a parabola that made others go is always kept. */
    if (k >= 0 && num > last * den) continue;
    k++;
    v[k] = q;
    fv[k] = fq;
    zn[k] = num;
    zd[k] = den;
  }
  /* Fill each parabola's run of integer columns; ties between two go to the later one. */
  int64_t x0 = 0;
  for (int j = 0; j <= k; j++) {
    const int64_t x1 = j < k ? ceil_div(zn[j + 1], zd[j + 1]) : w;
    const int64_t vj = v[j], gj = fv[j] - vj * vj;
    for (int64_t x = x0; x < x1; x++) d2[x] = (x - vj) * (x - vj) + gj;
    if (x1 > x0) x0 = x1;
  }
}

/* What one pass writes: for pixels whose label is in `write`, the distance to the pixels whose
 * label is in `target`, negated where the label is in `negate` (but never to -0). */
typedef struct pass_spec {
  unsigned target, write, negate;
} pass_spec;

/* Column pass over columns [x0, x1): g = distance to the nearest target in the column. */
static void column_pass(const uint8_t *restrict lab, int32_t w, int32_t h, int32_t x0, int32_t x1,
                        uint8_t target, float *restrict g) {
  for (int32_t y = 0; y < h; y++) {
    const uint8_t *restrict l = lab + (size_t)y * w;
    float *restrict gr = g + (size_t)y * w;
    const float *restrict gp = gr - w;
    if (y == 0) {
#pragma omp simd
      for (int32_t x = x0; x < x1; x++) gr[x] = (l[x] & target) ? 0.0f : DT_INF;
    } else {
#pragma omp simd
      for (int32_t x = x0; x < x1; x++) {
        float up = gp[x] + 1.0f;
        gr[x] = (l[x] & target) ? 0.0f : (up < DT_INF ? up : DT_INF);
      }
    }
  }
  for (int32_t y = h - 2; y >= 0; y--) {
    float *restrict gr = g + (size_t)y * w;
    const float *restrict gn = gr + w;
#pragma omp simd
    for (int32_t x = x0; x < x1; x++) {
      float down = gn[x] + 1.0f;
      gr[x] = down < gr[x] ? down : gr[x];
    }
  }
}

/* One exact EDT over the labelled image (lab holds label bits) into out (F32, 1 channel,
 * tight rows). n_targets: pixels in ps->target. Scratch: g (w*h), which may be out->data
 * itself (row y of g is read whole before row y of out is written, so a pass can work in
 * place; pixels it does not write are left holding column distances), and one row scratch per
 * thread. */
static void edt_pass(const uint8_t *lab, int32_t w, int32_t h, const pass_spec *ps,
                     int64_t n_targets, double max_distance, float *g, const row_scratch *rs,
                     hfc_image *out) {
  const int par = (int64_t)w * h >= PARALLEL_MIN_PIXELS;
  const float clamp = max_distance > 0 ? (float)max_distance : INFINITY;
  const uint8_t target = (uint8_t)ps->target, write = (uint8_t)ps->write,
                negate = (uint8_t)ps->negate;
  if (n_targets == 0) {
#pragma omp parallel for schedule(static) if (par)
    for (int32_t y = 0; y < h; y++) {
      const uint8_t *l = lab + (size_t)y * w;
      float *o = hfc_image_row(out, y);
      for (int32_t x = 0; x < w; x++)
        if (l[x] & write) o[x] = (l[x] & negate) ? -clamp : clamp;
    }
    return;
  }
  const int32_t n_blocks = (w + COL_BLOCK - 1) / COL_BLOCK;
#pragma omp parallel for schedule(static) if (par)
  for (int32_t b = 0; b < n_blocks; b++) {
    const int32_t x0 = b * COL_BLOCK, x1 = x0 + COL_BLOCK < w ? x0 + COL_BLOCK : w;
    column_pass(lab, w, h, x0, x1, target, g);
  }

  const int plain = write == BITS_ALL && !negate && !(max_distance > 0);
#pragma omp parallel if (par)
  {
    const row_scratch *s = &rs[omp_get_thread_num()];
#pragma omp for schedule(static)
    for (int32_t y = 0; y < h; y++) {
      const uint8_t *l = lab + (size_t)y * w;
      float *o = hfc_image_row(out, y); /* may be row y of g: not restrict */
      const int64_t *restrict d2 = s->d2;
      envelope_row(g + (size_t)y * w, w, s);
      if (plain) {
        for (int32_t x = 0; x < w; x++) o[x] = (float)sqrt((double)d2[x]);
        continue;
      }
      for (int32_t x = 0; x < w; x++) {
        if (!(l[x] & write)) continue;
        float d = (float)sqrt((double)d2[x]);
        if (d > clamp) d = clamp;
        o[x] = ((l[x] & negate) && d > 0) ? -d : d;
      }
    }
  }
}

int hfc_dt_compute(const hfc_image *mask, const hfc_dt_opts *opts, hfc_image **out) {
  *out = NULL;
  hfc_dt_opts o = opts ? *opts : hfc_dt_opts_default();
  HFC_FORWARD_IF_ERROR(hfc_dt_opts_check(&o));
  HFC_RETURN_ERROR_IF(!mask || !mask->data || hfc_pixel_type_size(mask->type) == 0 ||
                          mask->channels < 1 || mask->channels > 4 || mask->width < 1 ||
                          mask->height < 1 || mask->width > HFC_IMAGE_MAX_DIM ||
                          mask->height > HFC_IMAGE_MAX_DIM,
                      HFC_EINVAL, "distance transform: invalid mask image");
  const int32_t w = mask->width, h = mask->height;
  const size_t n = (size_t)w * (size_t)h;
  const int n_threads = omp_get_max_threads();
  int rc = HFC_OK;
  uint8_t *lab = NULL;
  float *g2 = NULL;
  row_scratch *rs = NULL;
  int32_t *v = NULL;
  int64_t *zn = NULL, *zd = NULL, *fv = NULL, *d2 = NULL;
  hfc_image *img = NULL;
  const size_t nt_w = (size_t)n_threads * (size_t)w;
  const int two_sided = o.signed_dist && o.mode != HFC_DT_TO_CONTOUR;

  HFC_CHECK_GOTO(rc, hfc_image_create(w, h, 1, HFC_PIXEL_F32, &img), out);
  if (!HFC_NEW_ARRAY(lab, n) || (two_sided && !HFC_NEW_ARRAY(g2, n)) ||
      !HFC_NEW_ZEROED(rs, (size_t)n_threads) || !HFC_NEW_ARRAY(v, nt_w) ||
      !HFC_NEW_ARRAY(zn, nt_w) || !HFC_NEW_ARRAY(zd, nt_w) || !HFC_NEW_ARRAY(fv, nt_w) ||
      !HFC_NEW_ARRAY(d2, nt_w)) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (int t = 0; t < n_threads; t++) {
    const size_t at = (size_t)t * (size_t)w;
    rs[t] = (row_scratch){v + at, zn + at, zd + at, fv + at, d2 + at};
  }

  /* The output buffer (tight rows, as hfc_image_create makes them) serves first as the
   * thresholded mask, then as the column distances of the first pass: first-touch page faults
   * cost more than the arithmetic, so fewer big buffers is faster. */
  float *g = img->data;
  int64_t count[N_LABELS];
  label_mask(mask, (uint8_t *)img->data, lab, (int64_t)w * h >= PARALLEL_MIN_PIXELS, count);
  const int64_t n_fg = count[LAB_FG] + count[LAB_CONTOUR], n_bg = count[LAB_BG];
  const double md = o.max_distance;
  if (o.mode == HFC_DT_TO_CONTOUR) {
    const pass_spec ps = {BIT_CONTOUR, BITS_ALL, o.signed_dist ? BITS_FOREGROUND : 0};
    edt_pass(lab, w, h, &ps, count[LAB_CONTOUR], md, g, rs, img);
  } else if (!two_sided) {
    const int to_fg = o.mode == HFC_DT_TO_FOREGROUND;
    const pass_spec ps = {to_fg ? BITS_FOREGROUND : BIT_BG, BITS_ALL, 0};
    edt_pass(lab, w, h, &ps, to_fg ? n_fg : n_bg, md, g, rs, img);
  } else {
    /* d(p, FG) - d(p, BG): one pass per side, each writing only the pixels where the other
     * distance is 0, and skipped when it has no pixel to write. The first works in place; the
     * second needs its own column distances, as the output holds the first's results. */
    const pass_spec to_fg = {BITS_FOREGROUND, BIT_BG, 0};
    const pass_spec to_bg = {BIT_BG, BITS_FOREGROUND, BITS_FOREGROUND};
    if (n_bg > 0) edt_pass(lab, w, h, &to_fg, n_fg, md, g, rs, img);
    if (n_fg > 0) edt_pass(lab, w, h, &to_bg, n_bg, md, g2, rs, img);
  }
  *out = img;
  img = NULL;
out:
  hfc_image_free(img);
  free(lab);
  free(g2);
  free(rs);
  free(v);
  free(zn);
  free(zd);
  free(fv);
  free(d2);
  return rc;
}
