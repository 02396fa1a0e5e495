/* Unit tests of image/hfc_dt: every mode, signed and unsigned, against a brute-force exact
 * reference (nearest target by exhaustive search in double) on random, degenerate and thin
 * masks; thresholds of every sample type; thread-count determinism; large coordinates. */
#include "hfc_test.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "image/hfc_dt.h"

#define TOL 1e-4

/* Reference distances of every pixel to FG, BG and the contour, by exhaustive search. */
typedef struct ref {
  int w, h;
  uint8_t *fg, *contour;
  double *d_fg, *d_bg, *d_contour;
} ref;

static void brute(const uint8_t *target, int w, int h, double *d) {
  int n_t = 0;
  int *tx = malloc(sizeof(int) * (size_t)w * h), *ty = malloc(sizeof(int) * (size_t)w * h);
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      if (target[y * w + x]) {
        tx[n_t] = x;
        ty[n_t++] = y;
      }
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      double best = INFINITY;
      for (int i = 0; i < n_t; i++) {
        double dx = x - tx[i], dy = y - ty[i], d2 = dx * dx + dy * dy;
        if (d2 < best) best = d2;
      }
      d[y * w + x] = sqrt(best);
    }
  free(tx);
  free(ty);
}

static ref ref_make(const uint8_t *fg, int w, int h) {
  ref r = {w,
           h,
           malloc((size_t)w * h),
           calloc((size_t)w * h, 1),
           malloc(sizeof(double) * w * h),
           malloc(sizeof(double) * w * h),
           malloc(sizeof(double) * w * h)};
  uint8_t *bg = calloc((size_t)w * h, 1);
  memcpy(r.fg, fg, (size_t)w * h);
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      int i = y * w + x;
      bg[i] = !fg[i];
      /* Out-of-image neighbours are not background. */
      r.contour[i] = fg[i] && ((x > 0 && !fg[i - 1]) || (x + 1 < w && !fg[i + 1]) ||
                               (y > 0 && !fg[i - w]) || (y + 1 < h && !fg[i + w]));
    }
  brute(r.fg, w, h, r.d_fg);
  brute(bg, w, h, r.d_bg);
  brute(r.contour, w, h, r.d_contour);
  free(bg);
  return r;
}

static void ref_free(ref *r) {
  free(r->fg);
  free(r->contour);
  free(r->d_fg);
  free(r->d_bg);
  free(r->d_contour);
}

/* The documented definition of each mode. */
static double ref_value(const ref *r, int i, hfc_dt_mode mode, int sgn, double max_d) {
  double v;
  if (mode == HFC_DT_TO_CONTOUR)
    v = (sgn && r->fg[i]) ? -r->d_contour[i] : r->d_contour[i];
  else if (sgn)
    v = r->fg[i] ? -r->d_bg[i] : r->d_fg[i];
  else
    v = mode == HFC_DT_TO_FOREGROUND ? r->d_fg[i] : r->d_bg[i];
  if (max_d > 0 && fabs(v) > max_d) v = v < 0 ? -max_d : max_d;
  return v == 0 ? 0.0 : v;
}

static hfc_image *mask_u8(const uint8_t *fg, int w, int h) {
  hfc_image *m;
  HFC_ASSERT_OK(hfc_image_create(w, h, 1, HFC_PIXEL_U8, &m));
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) ((uint8_t *)hfc_image_row(m, y))[x] = fg[y * w + x] ? 255 : 0;
  return m;
}

static int n_checked;

/* Checks all six mode/sign combinations (and one clamp) of fg against the reference. */
static void check_all_modes(const uint8_t *fg, int w, int h, const char *what) {
  ref r = ref_make(fg, w, h);
  hfc_image *m = mask_u8(fg, w, h);
  for (int mode = 0; mode < 3; mode++)
    for (int sgn = 0; sgn < 2; sgn++)
      for (int clamp = 0; clamp < (mode == 0 ? 2 : 1); clamp++) {
        hfc_dt_opts o = {(hfc_dt_mode)mode, sgn, clamp ? 3.5 : 0};
        hfc_image *d;
        HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
        assert_int_equal(d->width, w);
        assert_int_equal(d->height, h);
        assert_int_equal(d->channels, 1);
        assert_int_equal(d->type, HFC_PIXEL_F32);
        for (int y = 0; y < h; y++)
          for (int x = 0; x < w; x++) {
            double want = ref_value(&r, y * w + x, (hfc_dt_mode)mode, sgn, o.max_distance);
            float got = ((const float *)hfc_image_row(d, y))[x];
            const int bad = isinf(want) ? got != want : !(fabs(got - want) <= TOL);
            if (bad || (got == 0 && signbit(got))) {
              print_error("%s %dx%d mode %s signed %d clamp %g at (%d,%d): got %.9g want %.9g\n",
                          what, w, h, hfc_dt_mode_name((hfc_dt_mode)mode), sgn, o.max_distance, x,
                          y, got, want);
              fail();
            }
            n_checked++;
          }
        hfc_image_free(d);
      }
  hfc_image_free(m);
  ref_free(&r);
}

static uint8_t *random_mask(hfc_test_rng *rng, int w, int h, double density) {
  uint8_t *fg = malloc((size_t)w * h);
  for (int i = 0; i < w * h; i++) fg[i] = hfc_test_rng_uniform(rng) < density;
  return fg;
}

/* Random discs and ellipses, some crossing the border. */
static uint8_t *blob_mask(hfc_test_rng *rng, int w, int h, int n_blobs) {
  uint8_t *fg = calloc((size_t)w * h, 1);
  for (int b = 0; b < n_blobs; b++) {
    double cx = hfc_test_rng_uniform(rng) * w, cy = hfc_test_rng_uniform(rng) * h;
    double rx = 1 + hfc_test_rng_uniform(rng) * w / 4, ry = 1 + hfc_test_rng_uniform(rng) * h / 4;
    int hole = hfc_test_rng_uniform(rng) < 0.25;
    for (int y = 0; y < h; y++)
      for (int x = 0; x < w; x++) {
        double u = (x - cx) / rx, v = (y - cy) / ry;
        if (u * u + v * v <= 1) fg[y * w + x] = !hole;
      }
  }
  return fg;
}

static void test_random_masks(void **state) {
  (void)state;
  hfc_test_rng rng = {0x5eed1234u};
  static const int sizes[][2] = {{1, 1}, {1, 29}, {31, 1}, {2, 2}, {37, 53}, {53, 37}, {64, 17}};
  static const double dens[] = {0.002, 0.05, 0.3, 0.5, 0.7, 0.95, 0.999};
  for (size_t s = 0; s < sizeof sizes / sizeof *sizes; s++)
    for (size_t k = 0; k < sizeof dens / sizeof *dens; k++) {
      uint8_t *fg = random_mask(&rng, sizes[s][0], sizes[s][1], dens[k]);
      check_all_modes(fg, sizes[s][0], sizes[s][1], "random");
      free(fg);
    }
  for (int i = 0; i < 3; i++) {
    uint8_t *fg = blob_mask(&rng, 128, 96, 2 + 3 * i);
    check_all_modes(fg, 128, 96, "blobs");
    free(fg);
  }
  uint8_t *fg = blob_mask(&rng, 45, 130, 4);
  check_all_modes(fg, 45, 130, "blobs");
  free(fg);
}

static void test_degenerate_masks(void **state) {
  (void)state;
  static const int sizes[][2] = {{1, 1}, {1, 9}, {9, 1}, {37, 53}, {20, 20}};
  for (size_t s = 0; s < sizeof sizes / sizeof *sizes; s++) {
    int w = sizes[s][0], h = sizes[s][1];
    uint8_t *fg = calloc((size_t)w * h, 1);
    check_all_modes(fg, w, h, "empty");
    memset(fg, 1, (size_t)w * h);
    check_all_modes(fg, w, h, "full");
    /* One foreground pixel (corner, middle) and one background pixel. */
    int spots[2][2] = {{0, 0}, {w / 2, h / 2}};
    for (int k = 0; k < 2; k++) {
      memset(fg, 0, (size_t)w * h);
      fg[spots[k][1] * w + spots[k][0]] = 1;
      check_all_modes(fg, w, h, "one pixel");
      memset(fg, 1, (size_t)w * h);
      fg[spots[k][1] * w + spots[k][0]] = 0;
      check_all_modes(fg, w, h, "one hole");
    }
    free(fg);
  }
  /* Exact values that need no reference: a full mask has no contour and no background. */
  hfc_image *m, *d;
  HFC_ASSERT_OK(hfc_image_create(5, 4, 1, HFC_PIXEL_U8, &m));
  memset(m->data, 255, m->stride * 4);
  hfc_dt_opts o = {HFC_DT_TO_CONTOUR, 1, 0};
  HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
  assert_true(isinf(((float *)d->data)[7]) && ((float *)d->data)[7] < 0);
  hfc_image_free(d);
  HFC_ASSERT_OK(hfc_dt_compute(m, NULL, &d)); /* defaults: unsigned contour */
  assert_true(isinf(((float *)d->data)[7]) && ((float *)d->data)[7] > 0);
  hfc_image_free(d);
  hfc_image_free(m);
}

static void test_thin_lines(void **state) {
  (void)state;
  const int w = 41, h = 29;
  uint8_t *fg = calloc((size_t)w * h, 1);
  for (int kind = 0; kind < 6; kind++) {
    memset(fg, 0, (size_t)w * h);
    for (int y = 0; y < h; y++)
      for (int x = 0; x < w; x++) {
        int on = 0;
        switch (kind) {
          case 0:
            on = y == 11;
            break; /* horizontal */
          case 1:
            on = x == 17;
            break; /* vertical */
          case 2:
            on = x == y + 5;
            break; /* diagonal */
          case 3:
            on = x + y == 30;
            break; /* anti-diagonal */
          case 4:
            on = y == 0 || x == w - 1;
            break; /* along the border */
          case 5:
            on = (x == 8 || y == 20) && x < 30;
            break; /* a cross */
        }
        fg[y * w + x] = (uint8_t)on;
      }
    check_all_modes(fg, w, h, "line");
    /* The same line as the only background. */
    for (int i = 0; i < w * h; i++) fg[i] = !fg[i];
    check_all_modes(fg, w, h, "inverted line");
  }
  free(fg);

  /* A few exact values of a 1-px horizontal line: every pixel is contour (0), the rows above
   * and below are at their row distance. */
  hfc_image *m, *d;
  HFC_ASSERT_OK(hfc_image_create(9, 7, 1, HFC_PIXEL_U8, &m));
  memset(hfc_image_row(m, 3), 255, 9);
  HFC_ASSERT_OK(hfc_dt_compute(m, NULL, &d));
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 3))[4], 0, 0);
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 0))[4], 3, 1e-6);
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 6))[0], 3, 1e-6);
  hfc_image_free(d);
  hfc_image_free(m);
}

/* Writes a sample that is foreground (on) or not, straddling the threshold: u in [0, 1) picks
 * the value, from just at/below half scale to full scale, NaN and -inf. */
static void put_sample(hfc_image *m, int x, int y, int ch, int on, double u) {
  void *row = hfc_image_row(m, y);
  size_t i = (size_t)x * m->channels + ch;
  float f = on ? (u < 0.3 ? 0.5f : 7.0f) : (u < 0.3 ? 0.49999997f : (u < 0.6 ? NAN : -INFINITY));
  switch (m->type) {
    case HFC_PIXEL_U8:
      ((uint8_t *)row)[i] = (uint8_t)(on ? 128 + u * 127.9 : u * 127.9);
      break;
    case HFC_PIXEL_U16:
      ((uint16_t *)row)[i] = (uint16_t)(on ? 32768 + u * 32767.9 : u * 32767.9);
      break;
    case HFC_PIXEL_F16: /* 0.4995 rounds to the half just below 0.5 */
      ((uint16_t *)row)[i] = hfc_float_to_half(f == 0.49999997f ? 0.4995f : f > 1 ? 1.0f : f);
      break;
    case HFC_PIXEL_F32:
      ((float *)row)[i] = f;
      break;
  }
}

/* Every sample type, channel count and padded stride thresholds at half of full scale. */
static void test_thresholds(void **state) {
  (void)state;
  hfc_test_rng rng = {77};
  const int w = 23, h = 19;
  uint8_t *fg = blob_mask(&rng, w, h, 3);
  hfc_image *ref_mask = mask_u8(fg, w, h), *want;
  hfc_dt_opts o = {HFC_DT_TO_CONTOUR, 1, 0};
  HFC_ASSERT_OK(hfc_dt_compute(ref_mask, &o, &want));
  static const hfc_pixel_type types[] = {HFC_PIXEL_U8, HFC_PIXEL_U16, HFC_PIXEL_F16, HFC_PIXEL_F32};
  for (int t = 0; t < 4; t++)
    for (int c = 1; c <= 4; c++) {
      hfc_image *m, *d;
      HFC_ASSERT_OK(hfc_image_create(w, h, c, types[t], &m));
      /* Pad the stride so that a reader assuming tight rows fails. */
      size_t ss = hfc_pixel_type_size(types[t]);
      m->stride = (size_t)w * c * ss + 3 * ss;
      free(m->data);
      m->data = calloc((size_t)h, m->stride);
      for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
          int on = fg[y * w + x];
          /* Values straddling the threshold; other channels hold the opposite. */
          double u = hfc_test_rng_uniform(&rng);
          for (int ch = 0; ch < c; ch++) put_sample(m, x, y, ch, ch == 0 ? on : !on, u);
          assert_int_equal(hfc_dt_is_foreground(m, x, y), on);
        }
      HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
      for (int y = 0; y < h; y++)
        assert_memory_equal(hfc_image_row(d, y), hfc_image_row(want, y), sizeof(float) * w);
      hfc_image_free(d);
      hfc_image_free(m);
    }
  hfc_image_free(want);
  hfc_image_free(ref_mask);
  free(fg);
}

/* Results are bit-identical for 1 and several threads (the tools promise it). */
static void test_threads_deterministic(void **state) {
  (void)state;
  hfc_test_rng rng = {4242};
  const int w = 517, h = 389;
  uint8_t *fg = blob_mask(&rng, w, h, 12);
  hfc_image *m = mask_u8(fg, w, h);
  const int saved = omp_get_max_threads();
  for (int mode = 0; mode < 3; mode++) {
    hfc_dt_opts o = {(hfc_dt_mode)mode, mode != 1, 0};
    hfc_image *a, *b;
    omp_set_num_threads(1);
    HFC_ASSERT_OK(hfc_dt_compute(m, &o, &a));
    omp_set_num_threads(3);
    HFC_ASSERT_OK(hfc_dt_compute(m, &o, &b));
    assert_memory_equal(a->data, b->data, a->stride * h);
    /* Spot-check against brute force on a few pixels (the full reference is too slow here). */
    for (int k = 0; k < 20; k++) {
      int px = (int)(hfc_test_rng_uniform(&rng) * w), py = (int)(hfc_test_rng_uniform(&rng) * h);
      int on = fg[py * w + px];
      double best = INFINITY;
      for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
          int i = y * w + x, t;
          if (mode == HFC_DT_TO_CONTOUR)
            t = fg[i] && ((x > 0 && !fg[i - 1]) || (x + 1 < w && !fg[i + 1]) ||
                          (y > 0 && !fg[i - w]) || (y + 1 < h && !fg[i + w]));
          else
            t = fg[i] != on; /* signed background mode: distance to the other side */
          if (mode == HFC_DT_TO_FOREGROUND) t = fg[i];
          if (t) best = fmin(best, (double)(x - px) * (x - px) + (double)(y - py) * (y - py));
        }
      double want = (o.signed_dist && on) ? -sqrt(best) : sqrt(best);
      HFC_ASSERT_NEAR(((float *)hfc_image_row(a, py))[px], want, TOL);
    }
    hfc_image_free(a);
    hfc_image_free(b);
  }
  omp_set_num_threads(saved);
  hfc_image_free(m);
  free(fg);
}

/* Large coordinates: squared distances up to 65535^2 + 1 (beyond int32) stay exact (to the
 * float32 step there, 0.004 px); big images match the closed form for a few isolated targets;
 * and 1024x1024 timing. */
static void test_large(void **state) {
  (void)state;
  hfc_image *m, *d;
  /* 65536 x 2 with targets at (0, 0) and (65535, 1). */
  HFC_ASSERT_OK(hfc_image_create(65536, 2, 1, HFC_PIXEL_U8, &m));
  ((uint8_t *)hfc_image_row(m, 0))[0] = 255;
  ((uint8_t *)hfc_image_row(m, 1))[65535] = 255;
  hfc_dt_opts o = {HFC_DT_TO_FOREGROUND, 0, 0};
  HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 1))[0], 1, 0);
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 0))[65535], 1, 0);
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 0))[32767], 32767, 1e-3);
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 1))[32767], sqrt(32767.0 * 32767 + 1), 4e-3);
  hfc_image_free(d);
  hfc_image_free(m);
  /* 2 x 65536, one target: the far corner is at sqrt(65535^2 + 1). */
  HFC_ASSERT_OK(hfc_image_create(2, 65536, 1, HFC_PIXEL_U8, &m));
  ((uint8_t *)m->data)[0] = 255;
  HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
  HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 65535))[1], sqrt(65535.0 * 65535 + 1), 4e-3);
  hfc_image_free(d);
  hfc_image_free(m);

  /* 1024 x 1024 with five targets, against the formula at every pixel. */
  const int n = 1024;
  static const int pts[5][2] = {{0, 0}, {1023, 1023}, {500, 12}, {17, 900}, {640, 641}};
  HFC_ASSERT_OK(hfc_image_create(n, n, 1, HFC_PIXEL_U8, &m));
  for (int k = 0; k < 5; k++) ((uint8_t *)hfc_image_row(m, pts[k][1]))[pts[k][0]] = 255;
  HFC_ASSERT_OK(hfc_dt_compute(m, &o, &d));
  double worst = 0;
  for (int y = 0; y < n; y++)
    for (int x = 0; x < n; x++) {
      double best = INFINITY;
      for (int k = 0; k < 5; k++) {
        double dx = x - pts[k][0], dy = y - pts[k][1];
        best = fmin(best, dx * dx + dy * dy);
      }
      worst = fmax(worst, fabs(((float *)hfc_image_row(d, y))[x] - sqrt(best)));
    }
  HFC_ASSERT_NEAR(worst, 0, TOL);
  hfc_image_free(d);
  hfc_image_free(m);

  /* Timing of a disc of radius 300 in 1024 x 1024, one thread, for docs/formats.md. */
  HFC_ASSERT_OK(hfc_image_create(n, n, 1, HFC_PIXEL_U8, &m));
  for (int y = 0; y < n; y++)
    for (int x = 0; x < n; x++)
      ((uint8_t *)hfc_image_row(m, y))[x] =
          (x - 512) * (x - 512) + (y - 512) * (y - 512) < 90000 ? 255 : 0;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  for (int sgn = 0; sgn < 2; sgn++) {
    hfc_dt_opts oc = {HFC_DT_TO_CONTOUR, sgn, 0};
    double best_ms = 1e30;
    for (int rep = 0; rep < 3; rep++) {
      struct timespec t0, t1;
      clock_gettime(CLOCK_MONOTONIC, &t0);
      HFC_ASSERT_OK(hfc_dt_compute(m, &oc, &d));
      clock_gettime(CLOCK_MONOTONIC, &t1);
      best_ms = fmin(best_ms, (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6);
      /* The centre is 300 px inside the contour ring of radius ~300 (sign by mode). */
      HFC_ASSERT_NEAR(fabs(((float *)hfc_image_row(d, 512))[512]), 299, 1.0);
      HFC_ASSERT_NEAR(((float *)hfc_image_row(d, 0))[0], hypot(512, 512) - 300, 1.0);
      hfc_image_free(d);
    }
    print_message("dt 1024x1024 contour %s, 1 thread: %.2f ms\n", sgn ? "signed" : "unsigned",
                  best_ms);
  }
  omp_set_num_threads(saved);
  hfc_image_free(m);
}

static void test_bad_arguments(void **state) {
  (void)state;
  hfc_image *m, *d = (hfc_image *)&d;
  HFC_ASSERT_OK(hfc_image_create(3, 3, 1, HFC_PIXEL_U8, &m));
  hfc_dt_opts o = hfc_dt_opts_default();
  assert_int_equal(o.mode, HFC_DT_TO_CONTOUR);
  assert_int_equal(o.signed_dist, 0);
  o.mode = (hfc_dt_mode)3;
  HFC_ASSERT_FAILS_WITH(hfc_dt_compute(m, &o, &d), "invalid mode 3");
  assert_null(d);
  o = hfc_dt_opts_default();
  o.max_distance = -1;
  HFC_ASSERT_FAILS_WITH(hfc_dt_compute(m, &o, &d), "max distance");
  o.max_distance = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_dt_opts_check(&o), "max distance");
  o.max_distance = INFINITY;
  HFC_ASSERT_FAILS_WITH(hfc_dt_opts_check(&o), "max distance");
  o = hfc_dt_opts_default();
  o.signed_dist = 2;
  HFC_ASSERT_FAILS_WITH(hfc_dt_opts_check(&o), "signed");
  HFC_ASSERT_FAILS_WITH(hfc_dt_compute(NULL, NULL, &d), "invalid mask");
  m->channels = 5;
  HFC_ASSERT_FAILS_WITH(hfc_dt_compute(m, NULL, &d), "invalid mask");
  m->channels = 1;
  hfc_image_free(m);
  assert_string_equal(hfc_dt_mode_name(HFC_DT_TO_BACKGROUND), "background");
  assert_string_equal(hfc_dt_mode_name((hfc_dt_mode)9), "?");
}

static int report(void **state) {
  (void)state;
  print_message("%d pixel values checked against brute force\n", n_checked);
  return 0;
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_random_masks),
      cmocka_unit_test(test_degenerate_masks),
      cmocka_unit_test(test_thin_lines),
      cmocka_unit_test(test_thresholds),
      cmocka_unit_test(test_threads_deterministic),
      cmocka_unit_test(test_large),
      cmocka_unit_test(test_bad_arguments),
  };
  return cmocka_run_group_tests(tests, NULL, report);
}
