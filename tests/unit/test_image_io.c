/* Unit tests of io/hfc_image_io: round trips per format, conversions, corrupt inputs. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "io/hfc_image_io.h"

/* Deterministic test pattern: smooth gradients plus noise, every channel different. */
static hfc_image *pattern_noise(int w, int h, int c, hfc_pixel_type t, uint64_t seed,
                                double noise) {
  hfc_image *img;
  HFC_ASSERT_OK(hfc_image_create(w, h, c, t, &img));
  hfc_test_rng rng = {seed};
  for (int y = 0; y < h; y++) {
    void *row = hfc_image_row(img, y);
    for (int x = 0; x < w; x++)
      for (int k = 0; k < c; k++) {
        double v = 0.5 + 0.3 * sin(0.1 * x + 0.7 * k) * cos(0.13 * y) +
                   noise * (hfc_test_rng_uniform(&rng) - 0.5);
        size_t i = (size_t)x * (size_t)c + (size_t)k;
        switch (t) {
          case HFC_PIXEL_U8: ((uint8_t *)row)[i] = (uint8_t)lrint(v * 255); break;
          case HFC_PIXEL_U16: ((uint16_t *)row)[i] = (uint16_t)lrint(v * 65535); break;
          case HFC_PIXEL_F16: ((uint16_t *)row)[i] = hfc_float_to_half((float)v); break;
          case HFC_PIXEL_F32: ((float *)row)[i] = (float)v; break;
        }
      }
  }
  return img;
}

static hfc_image *pattern(int w, int h, int c, hfc_pixel_type t, uint64_t seed) {
  return pattern_noise(w, h, c, t, seed, 0.2);
}

/* Largest absolute difference over all samples, in the nominal 0..1 scale. */
static double max_abs_diff(const hfc_image *a, const hfc_image *b, double *mean_out) {
  assert_int_equal(a->width, b->width);
  assert_int_equal(a->height, b->height);
  assert_int_equal(a->channels, b->channels);
  hfc_image *fa, *fb;
  HFC_ASSERT_OK(hfc_image_convert(a, HFC_PIXEL_F32, &fa));
  HFC_ASSERT_OK(hfc_image_convert(b, HFC_PIXEL_F32, &fb));
  double worst = 0, sum = 0;
  size_t n = (size_t)a->width * (size_t)a->channels;
  for (int y = 0; y < a->height; y++) {
    const float *ra = hfc_image_row(fa, y), *rb = hfc_image_row(fb, y);
    for (size_t i = 0; i < n; i++) {
      double d = fabs((double)ra[i] - (double)rb[i]);
      if (!(d <= worst)) worst = d;
      sum += d;
    }
  }
  if (mean_out) *mean_out = sum / ((double)n * a->height);
  hfc_image_free(fa);
  hfc_image_free(fb);
  return worst;
}

static void round_trip(const char *name, int c, hfc_pixel_type t, hfc_pixel_type want_type,
                       double tol) {
  hfc_image *img = pattern(37, 23, c, t, 42), *back;
  const char *path = hfc_test_path(name);
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->width, 37);
  assert_int_equal(back->height, 23);
  assert_int_equal(back->channels, c);
  assert_int_equal(back->type, want_type);
  HFC_ASSERT_NEAR(max_abs_diff(img, back, NULL), 0.0, tol);
  hfc_image_free(img);
  hfc_image_free(back);
}

static void test_png_round_trips(void **state) {
  (void)state;
  round_trip("g8.png", 1, HFC_PIXEL_U8, HFC_PIXEL_U8, 0.0);
  round_trip("rgb8.png", 3, HFC_PIXEL_U8, HFC_PIXEL_U8, 0.0);
  round_trip("rgba8.png", 4, HFC_PIXEL_U8, HFC_PIXEL_U8, 0.0);
  round_trip("rgb16.png", 3, HFC_PIXEL_U16, HFC_PIXEL_U16, 0.0);
}

static void test_exr_tiff_round_trips(void **state) {
  (void)state;
  round_trip("f32.exr", 1, HFC_PIXEL_F32, HFC_PIXEL_F32, 0.0);
  round_trip("f16.exr", 3, HFC_PIXEL_F16, HFC_PIXEL_F16, 0.0);
  round_trip("u16.tif", 3, HFC_PIXEL_U16, HFC_PIXEL_U16, 0.0);
}

static void test_jpeg_round_trip(void **state) {
  (void)state;
  hfc_image *img = pattern_noise(64, 48, 3, HFC_PIXEL_U8, 7, 0.0), *back;
  const char *path = hfc_test_path("q95.jpg");
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  double mean;
  max_abs_diff(img, back, &mean);
  HFC_ASSERT_NEAR(mean, 0.0, 0.01); /* smooth pattern at quality 95 */
  hfc_image_free(img);
  hfc_image_free(back);
}

static void test_convert_channels(void **state) {
  (void)state;
  hfc_image *rgb, *g;
  HFC_ASSERT_OK(hfc_image_create(2, 1, 3, HFC_PIXEL_U8, &rgb));
  uint8_t *p = rgb->data;
  p[0] = 255, p[1] = 255, p[2] = 255; /* white stays white */
  p[3] = 100, p[4] = 0, p[5] = 0;     /* 0.2126 * 100 = 21.26 */
  HFC_ASSERT_OK(hfc_image_convert_channels(rgb, 1, &g));
  assert_int_equal(((uint8_t *)g->data)[0], 255);
  HFC_ASSERT_NEAR(((uint8_t *)g->data)[1], 21, 0);
  hfc_image_free(g);
  hfc_image_free(rgb);
}

static void test_missing_file(void **state) {
  (void)state;
  hfc_image *img = NULL;
  const char *path = hfc_test_path("nope.png");
  HFC_ASSERT_FAILS_WITH(hfc_image_read(path, &img), "nope.png: no such file");
  assert_int_equal(hfc_error_code(), HFC_ENOENT);
  assert_null(img);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_png_round_trips),     cmocka_unit_test(test_exr_tiff_round_trips),
      cmocka_unit_test(test_jpeg_round_trip),     cmocka_unit_test(test_convert_channels),
      cmocka_unit_test(test_missing_file),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
