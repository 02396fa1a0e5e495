/* Huber-IRLS fit of per-camera SH lighting (outline in the header). */
#include "render/hfc_lightfit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_rng.h"
#include "render/hfc_sh.h"

/* One pixel: per channel c the design row a[9c + k] (albedo times SH basis k, averaged over
 * the pixel's subsamples when the view is supersampled) and the observed value. */
typedef struct sample {
  double a[27];
  double obs[3];
} sample;

struct hfc_lightfit {
  sample *s;
  size_t n, cap;
};

hfc_lightfit_opts hfc_lightfit_opts_default(void) {
  hfc_lightfit_opts o = {10, 1.345};
  return o;
}

int hfc_lightfit_create(hfc_lightfit **out) {
  *out = hfc_calloc_array(1, sizeof(hfc_lightfit));
  return *out ? 0 : HFC_ENOMEM;
}

void hfc_lightfit_free(hfc_lightfit *f) {
  if (!f) return;
  free(f->s);
  free(f);
}

size_t hfc_lightfit_n_samples(const hfc_lightfit *f) { return f->n; }

/* The design rows of a unit-free normal n and albedo; 1 when unusable. */
static int design_rows(const double n[3], const double albedo[3], double a[27]) {
  double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(l > 0) || !isfinite(l)) return 1;
  for (int c = 0; c < 3; c++)
    if (!isfinite(albedo[c])) return 1;
  double u[3] = {n[0] / l, n[1] / l, n[2] / l}, y[9];
  hfc_sh_basis(u, y, NULL);
  for (int c = 0; c < 3; c++)
    for (int k = 0; k < 9; k++) a[9 * c + k] = albedo[c] * y[k];
  return 0;
}

int hfc_lightfit_add_rows(hfc_lightfit *f, const double a[27], const double observed[3]) {
  for (int c = 0; c < 3; c++)
    if (!isfinite(observed[c])) return 1;
  for (int k = 0; k < 27; k++)
    if (!isfinite(a[k])) return 1;
  if (f->n == f->cap) {
    size_t nc = f->cap ? 2 * f->cap : 1024;
    sample *q = hfc_realloc_array(f->s, nc, sizeof *q);
    if (!q) return HFC_ENOMEM;
    f->s = q;
    f->cap = nc;
  }
  sample *s = &f->s[f->n++];
  memcpy(s->a, a, sizeof s->a);
  memcpy(s->obs, observed, sizeof s->obs);
  return 0;
}

int hfc_lightfit_add(hfc_lightfit *f, const double n[3], const double albedo[3],
                     const double observed[3]) {
  double a[27];
  if (design_rows(n, albedo, a)) return 1;
  return hfc_lightfit_add_rows(f, a, observed);
}

#define splitmix hfc_rng_splitmix64

static int cmp_u32(const void *a, const void *b) {
  uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
  return (x > y) - (x < y);
}

/* out[i] = 1 when every pixel of the (2e+1)^2 window around i is in `in` (outside = not). */
static void erode(const uint8_t *in, uint8_t *out, uint8_t *tmp, int w, int h, int e) {
  for (int y = 0; y < h; y++) {
    const uint8_t *r = in + (size_t)y * w;
    int run = 0; /* length of the run of set pixels ending at x + e */
    for (int x = -e; x < w; x++) {
      int xe = x + e;
      run = (xe < w && r[xe]) ? run + 1 : 0;
      if (x >= 0) tmp[(size_t)y * w + x] = run >= 2 * e + 1;
    }
  }
  for (int x = 0; x < w; x++) {
    int run = 0;
    for (int y = -e; y < h; y++) {
      int ye = y + e;
      run = (ye < h && tmp[(size_t)ye * w + x]) ? run + 1 : 0;
      if (y >= 0) out[(size_t)y * w + x] = run >= 2 * e + 1;
    }
  }
}

int hfc_lightfit_add_view(hfc_lightfit *f, const hfc_raster *r, const hfc_raster_mesh *m,
                          const hfc_render_albedo *albedo, const hfc_image *image,
                          const hfc_image *mask, const hfc_lightfit_view_opts *o,
                          const char *label, size_t *n_added) {
  if (n_added) *n_added = 0;
  int ss = o->ssaa > 1 ? o->ssaa : 1;
  HFC_RETURN_ERROR_IF(ss > 16 || hfc_raster_width(r) % ss || hfc_raster_height(r) % ss,
                      HFC_EINVAL, "%s: the raster is not %d x the image size", label, ss);
  int w = hfc_raster_width(r) / ss, h = hfc_raster_height(r) / ss;
  int rw = w * ss;
  HFC_RETURN_ERROR_IF(image->width != w || image->height != h, HFC_EMISMATCH,
                      "%s: image is %dx%d, the camera %dx%d", label, image->width, image->height,
                      w, h);
  HFC_RETURN_ERROR_IF(mask->width != w || mask->height != h, HFC_EMISMATCH,
                      "%s: mask is %dx%d, the camera %dx%d", label, mask->width, mask->height, w,
                      h);
  HFC_RETURN_ERROR_IF(image->channels < 3, HFC_EINVAL,
                      "%s: image has %d channels, expected RGB", label, image->channels);
  HFC_RETURN_ERROR_IF(!m->normals, HFC_EINVAL, "%s: the mesh needs vertex normals", label);
  HFC_RETURN_ERROR_IF(o->n_samples < 0 || o->edge_margin < 0 || o->edge_margin > 1000,
                      HFC_EINVAL, "%s: bad sampling options", label);
  HFC_FORWARD_IF_ERROR(hfc_render_albedo_check(albedo, m, label));
  size_t np = (size_t)w * (size_t)h;
  int rc = 0;
  uint8_t *fg = hfc_malloc_array(np, 3);
  uint32_t *cand = NULL;
  if (!fg) return HFC_ENOMEM;
  uint8_t *ok = fg + np, *tmp = fg + 2 * np;
  const int32_t *ids = hfc_raster_triangle_ids(r);
  for (int y = 0; y < h; y++) {
    const void *mr = hfc_image_row(mask, y);
    for (int x = 0; x < w; x++) {
      size_t p = (size_t)y * w + x;
      float mv = hfc_image_sample_f32(mr, (size_t)x * mask->channels, mask->type);
      /* every subsample of the pixel on the mesh */
      int covered = 1;
      for (int sy = 0; sy < ss && covered; sy++)
        for (int sx = 0; sx < ss && covered; sx++)
          covered = ids[(size_t)(y * ss + sy) * rw + (size_t)(x * ss + sx)] >= 0;
      fg[p] = mv >= 0.5f && covered;
    }
  }
  erode(fg, ok, tmp, w, h, o->edge_margin);
  size_t n_ok = 0;
  for (size_t p = 0; p < np; p++) n_ok += ok[p];
  HFC_NEW_ARRAY(cand, n_ok);
  if (!cand) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  size_t k = 0;
  for (size_t p = 0; p < np; p++)
    if (ok[p]) cand[k++] = (uint32_t)p;
  size_t n_pick = (size_t)o->n_samples < n_ok ? (size_t)o->n_samples : n_ok;
  uint64_t st = o->seed;
  for (size_t i = 0; i < n_pick; i++) {
    size_t j = i + (size_t)(splitmix(&st) % (n_ok - i));
    uint32_t t = cand[i];
    cand[i] = cand[j];
    cand[j] = t;
  }
  qsort(cand, n_pick, sizeof *cand, cmp_u32);
  const float *nrm = hfc_raster_normals(r);
  size_t added = 0;
  for (size_t i = 0; i < n_pick; i++) {
    size_t p = cand[i];
    int x = (int)(p % (size_t)w), y = (int)(p / (size_t)w);
    const void *ir = hfc_image_row(image, y);
    double obs[3], rows[27] = {0}, sub[27];
    for (int c = 0; c < 3; c++)
      obs[c] = hfc_image_sample_f32(ir, (size_t)x * image->channels + c, image->type);
    /* The image is the box-filtered mean of albedo * shade over the pixel, and the model is
     * linear in the coefficients, so the design row is the mean of the subsamples' rows. */
    int bad = 0;
    for (int sy = 0; sy < ss && !bad; sy++)
      for (int sx = 0; sx < ss && !bad; sx++) {
        size_t q = (size_t)(y * ss + sy) * rw + (size_t)(x * ss + sx);
        double alb[3], n[3] = {nrm[3 * q], nrm[3 * q + 1], nrm[3 * q + 2]};
        hfc_render_pixel_albedo(r, m, albedo, q, alb);
        bad = design_rows(n, alb, sub);
        for (int e = 0; e < 27; e++) rows[e] += sub[e] / (double)(ss * ss);
      }
    int a = bad ? 1 : hfc_lightfit_add_rows(f, rows, obs);
    if (a < 0) HFC_FAIL_GOTO(rc, out, a, "%s: out of memory", label);
    if (a == 0) added++;
  }
  if (n_added) *n_added = added;
out:
  free(fg);
  free(cand);
  return rc;
}

/* Solves the 9x9 SPD system A x = b in place (Cholesky). 0, or -1 when not positive definite. */
static int chol_solve(double A[81], double b[9], double x[9]) {
  for (int j = 0; j < 9; j++) {
    double d = A[9 * j + j];
    for (int k = 0; k < j; k++) d -= A[9 * j + k] * A[9 * j + k];
    if (!(d > 0)) return -1;
    d = sqrt(d);
    A[9 * j + j] = d;
    for (int i = j + 1; i < 9; i++) {
      double s = A[9 * i + j];
      for (int k = 0; k < j; k++) s -= A[9 * i + k] * A[9 * j + k];
      A[9 * i + j] = s / d;
    }
  }
  double z[9];
  for (int i = 0; i < 9; i++) {
    double s = b[i];
    for (int k = 0; k < i; k++) s -= A[9 * i + k] * z[k];
    z[i] = s / A[9 * i + i];
  }
  for (int i = 8; i >= 0; i--) {
    double s = z[i];
    for (int k = i + 1; k < 9; k++) s -= A[9 * k + i] * x[k];
    x[i] = s / A[9 * i + i];
  }
  return 0;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static int weighted_solve(const hfc_lightfit *f, int c, const double *w, double x[9]) {
  double A[81] = {0}, b[9] = {0};
  for (size_t i = 0; i < f->n; i++) {
    const sample *s = &f->s[i];
    double wi = w ? w[i] : 1.0, row[9];
    for (int k = 0; k < 9; k++) row[k] = s->a[9 * c + k];
    for (int j = 0; j < 9; j++) {
      b[j] += wi * row[j] * s->obs[c];
      for (int k = 0; k <= j; k++) A[9 * j + k] += wi * row[j] * row[k];
    }
  }
  double tr = 0;
  for (int j = 0; j < 9; j++) {
    for (int k = 0; k < j; k++) A[9 * k + j] = A[9 * j + k];
    tr += A[9 * j + j];
  }
  if (!(tr > 0)) return -1;
  for (int j = 0; j < 9; j++) A[9 * j + j] += 1e-12 * tr;
  return chol_solve(A, b, x);
}

int hfc_lightfit_solve(const hfc_lightfit *f, const hfc_lightfit_opts *o, const char *label,
                       double coeffs[27], hfc_lightfit_stats *stats) {
  HFC_RETURN_ERROR_IF(!(o->iterations >= 0 && o->iterations <= 1000 && o->huber_k > 0 &&
                        isfinite(o->huber_k)),
                      HFC_EINVAL, "%s: bad lighting-fit options", label);
  HFC_RETURN_ERROR_IF(f->n < 9, HFC_ERANGE,
                      "%s: %zu usable foreground samples, at least 9 needed", label, f->n);
  double *w = hfc_malloc_array(f->n, 2 * sizeof(double));
  if (!w) return HFC_ENOMEM;
  double *ar = w + f->n;
  int rc = 0;
  if (stats) {
    memset(stats, 0, sizeof *stats);
    stats->n_samples = f->n;
  }
  for (int c = 0; c < 3; c++) {
    double *x = coeffs + 9 * c, scale = 0;
    if (weighted_solve(f, c, NULL, x) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                    "%s: channel %d of the lighting fit is singular (albedo 0 or too few normals)",
                    label, c);
    for (int it = 0; it <= o->iterations; it++) {
      for (size_t i = 0; i < f->n; i++) {
        const sample *s = &f->s[i];
        double pred = 0;
        for (int k = 0; k < 9; k++) pred += x[k] * s->a[9 * c + k];
        ar[i] = fabs(s->obs[c] - pred);
      }
      memcpy(w, ar, f->n * sizeof(double));
      qsort(w, f->n, sizeof(double), cmp_double);
      double med = f->n % 2 ? w[f->n / 2] : 0.5 * (w[f->n / 2 - 1] + w[f->n / 2]);
      scale = 1.4826 * med;
      if (it == o->iterations || !(scale > 0)) break;
      double thr = o->huber_k * scale;
      for (size_t i = 0; i < f->n; i++) w[i] = ar[i] <= thr ? 1.0 : thr / ar[i];
      double xn[9];
      if (weighted_solve(f, c, w, xn) < 0) break; /* keep the previous solution */
      memcpy(x, xn, sizeof xn);
    }
    if (stats) {
      double ss = 0, thr = o->huber_k * scale;
      size_t down = 0;
      for (size_t i = 0; i < f->n; i++) {
        const sample *s = &f->s[i];
        double pred = 0;
        for (int k = 0; k < 9; k++) pred += x[k] * s->a[9 * c + k];
        double rr = s->obs[c] - pred;
        ss += rr * rr;
        down += fabs(rr) > thr;
      }
      stats->rms[c] = sqrt(ss / f->n);
      stats->scale[c] = scale;
      stats->frac_down[c] = (double)down / f->n;
    }
  }
out:
  free(w);
  return rc;
}

int hfc_lightfit_rms(const hfc_lightfit *f, const double coeffs[27], double rms[3]) {
  HFC_RETURN_ERROR_IF(f->n == 0, HFC_ERANGE, "lighting fit: no samples");
  for (int c = 0; c < 3; c++) {
    double ss = 0.0;
    for (size_t i = 0; i < f->n; i++) {
      const sample *s = &f->s[i];
      double pred = 0.0;
      for (int k = 0; k < 9; k++) pred += coeffs[9 * c + k] * s->a[9 * c + k];
      double r = s->obs[c] - pred;
      ss += r * r;
    }
    rms[c] = sqrt(ss / (double)f->n);
  }
  return HFC_OK;
}
