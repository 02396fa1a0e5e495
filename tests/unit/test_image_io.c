/* Unit tests of io/hfc_image_io: round trips per format, options, conversions, corrupt inputs
 * (made here from valid files: truncated, overwritten, mislabelled), atomic-write failures and
 * one real photo. */
#include "hfc_test.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sys/stat.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "io/hfc_image_io.h"

/* ---- helpers ---- */

/* Deterministic pattern: smooth gradients plus `noise`, every channel different. */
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
          case HFC_PIXEL_U8:
            ((uint8_t *)row)[i] = (uint8_t)lrint(v * 255);
            break;
          case HFC_PIXEL_U16:
            ((uint16_t *)row)[i] = (uint16_t)lrint(v * 65535);
            break;
          case HFC_PIXEL_F16:
            ((uint16_t *)row)[i] = hfc_float_to_half((float)v);
            break;
          case HFC_PIXEL_F32:
            ((float *)row)[i] = (float)v;
            break;
        }
      }
  }
  return img;
}

static hfc_image *pattern(int w, int h, int c, hfc_pixel_type t, uint64_t seed) {
  return pattern_noise(w, h, c, t, seed, 0.2);
}

/* Largest absolute sample difference in the nominal 0..1 scale; mean into *mean_out. */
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
      if (!(d <= worst)) worst = d; /* NaN makes it NaN-proof: NaN > anything fails later */
      sum += d;
    }
  }
  if (mean_out) *mean_out = sum / ((double)n * a->height);
  hfc_image_free(fa);
  hfc_image_free(fb);
  return worst;
}

static void round_trip(const char *name, int c, hfc_pixel_type t, hfc_pixel_type want_type,
                       const hfc_image_write_opts *opts, double tol) {
  hfc_image *img = pattern(37, 23, c, t, 42), *back = NULL;
  const char *path = hfc_test_path(name);
  HFC_ASSERT_OK(hfc_image_write(path, img, opts));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->width, 37);
  assert_int_equal(back->height, 23);
  assert_int_equal(back->channels, c);
  assert_int_equal(back->type, want_type);
  HFC_ASSERT_NEAR(max_abs_diff(img, back, NULL), 0.0, tol);
  hfc_image_free(img);
  hfc_image_free(back);
}

static long file_size(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

/* Files in the test folder whose name looks like an atomic-write temp file. */
static int count_temps(void) {
  DIR *d = opendir(hfc_test_tmpdir());
  assert_non_null(d);
  int n = 0;
  for (struct dirent *e; (e = readdir(d));)
    if (strstr(e->d_name, ".tmp-")) n++;
  closedir(d);
  return n;
}

/* Writes the first `keep` bytes of file `src` to `dst` (negative keep: all but -keep). */
static void truncate_copy(const char *src, const char *dst, long keep) {
  size_t n;
  uint8_t *buf = hfc_test_read_file(src, &n);
  assert_non_null(buf);
  size_t k = keep >= 0 ? (size_t)keep : n - (size_t)(-keep);
  assert_true(k < n);
  hfc_test_write_file(dst, buf, k);
  free(buf);
}

/* Checks that reading path fails with HFC_EFORMAT-like code and that the message is exactly
 * "<path><suffix>" or, when suffix starts with '~', contains it. Also: *out stays NULL, and the
 * message is one line. */
static void expect_read_error(const char *path, int code, const char *text) {
  hfc_image *img = (hfc_image *)1;
  int rc = hfc_image_read(path, &img);
  if (rc >= 0) {
    hfc_image_free(img);
    fail_msg("reading %s succeeded", path);
  }
  HFC_ASSERT_FAILS_WITH(rc, path);
  assert_null(img);
  assert_int_equal(hfc_error_code(), code);
  const char *m = hfc_error_message();
  assert_null(strchr(m, '\n'));
  if (!strstr(m, text)) fail_msg("message \"%s\" lacks \"%s\"", m, text);
}

/* ---- minimal PNG writer for hand-made files (palette, 1-bit, tRNS, oversize headers) ---- */

static uint32_t crc32_of(const uint8_t *p, size_t n, uint32_t crc) {
  crc = ~crc;
  for (size_t i = 0; i < n; i++) {
    crc ^= p[i];
    for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

static void put32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)(v >> 24), p[1] = (uint8_t)(v >> 16), p[2] = (uint8_t)(v >> 8), p[3] = (uint8_t)v;
}

static void chunk(FILE *f, const char *type, const uint8_t *data, uint32_t n) {
  uint8_t hdr[8];
  put32(hdr, n);
  memcpy(hdr + 4, type, 4);
  uint32_t crc = crc32_of(hdr + 4, 4, 0);
  crc = crc32_of(data, n, crc);
  uint8_t tail[4];
  put32(tail, crc);
  fwrite(hdr, 1, 8, f);
  if (n) fwrite(data, 1, n, f);
  fwrite(tail, 1, 4, f);
}

/* raw: height rows of (1 filter byte + row bytes), stored as one uncompressed deflate block. */
static void write_raw_png(const char *path, uint32_t w, uint32_t h, int depth, int color,
                          const uint8_t *plte, uint32_t plte_n, const uint8_t *trns,
                          uint32_t trns_n, const uint8_t *raw, uint32_t raw_n) {
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  fwrite(sig, 1, 8, f);
  uint8_t ihdr[13];
  put32(ihdr, w);
  put32(ihdr + 4, h);
  ihdr[8] = (uint8_t)depth, ihdr[9] = (uint8_t)color, ihdr[10] = ihdr[11] = ihdr[12] = 0;
  chunk(f, "IHDR", ihdr, 13);
  if (plte) chunk(f, "PLTE", plte, plte_n);
  if (trns) chunk(f, "tRNS", trns, trns_n);
  assert_true(raw_n < 65536);
  uint8_t *z = malloc(raw_n + 11);
  z[0] = 0x78, z[1] = 0x01, z[2] = 0x01; /* zlib header; final stored block */
  z[3] = (uint8_t)raw_n, z[4] = (uint8_t)(raw_n >> 8);
  z[5] = (uint8_t)~raw_n, z[6] = (uint8_t)(~raw_n >> 8);
  memcpy(z + 7, raw, raw_n);
  uint32_t a = 1, b = 0;
  for (uint32_t i = 0; i < raw_n; i++) a = (a + raw[i]) % 65521, b = (b + a) % 65521;
  put32(z + 7 + raw_n, (b << 16) | a);
  chunk(f, "IDAT", z, raw_n + 11);
  chunk(f, "IEND", NULL, 0);
  free(z);
  fclose(f);
}

/* ---- round trips ---- */

static void test_png_round_trips(void **state) {
  (void)state;
  round_trip("g8.png", 1, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0);
  round_trip("ga8.png", 2, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0);
  round_trip("rgb8.png", 3, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0);
  round_trip("rgba8.png", 4, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0); /* alpha not premultiplied */
  round_trip("g16.png", 1, HFC_PIXEL_U16, HFC_PIXEL_U16, NULL, 0.0);
  round_trip("rgba16.png", 4, HFC_PIXEL_U16, HFC_PIXEL_U16, NULL, 0.0);
  /* Float colour goes to 16-bit PNG: error at most half a 16-bit step. */
  round_trip("f32.png", 3, HFC_PIXEL_F32, HFC_PIXEL_U16, NULL, 0.5 / 65535 + 1e-7);
  round_trip("f16.png", 1, HFC_PIXEL_F16, HFC_PIXEL_U16, NULL, 0.5 / 65535 + 1e-7);
}

static void test_tiff_round_trips(void **state) {
  (void)state;
  round_trip("u8.tif", 3, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0);
  round_trip("u8a.tif", 4, HFC_PIXEL_U8, HFC_PIXEL_U8, NULL, 0.0);
  round_trip("u16.tif", 1, HFC_PIXEL_U16, HFC_PIXEL_U16, NULL, 0.0);
  round_trip("f32.tif", 3, HFC_PIXEL_F32, HFC_PIXEL_F32, NULL, 0.0);
  round_trip("f16.tif", 1, HFC_PIXEL_F16, HFC_PIXEL_F32, NULL, 0.0); /* half widens exactly */
}

static void test_exr_round_trips(void **state) {
  (void)state;
  round_trip("f32.exr", 1, HFC_PIXEL_F32, HFC_PIXEL_F32, NULL, 0.0);
  round_trip("f32x4.exr", 4, HFC_PIXEL_F32, HFC_PIXEL_F32, NULL, 0.0);
  round_trip("f16.exr", 3, HFC_PIXEL_F16, HFC_PIXEL_F16, NULL, 0.0);
  round_trip("u8.exr", 3, HFC_PIXEL_U8, HFC_PIXEL_F32, NULL, 0.0); /* v / 255 exactly */
  hfc_image_write_opts o = hfc_image_write_opts_default();
  o.exr_half = 1;
  /* F32 0..1 to half: relative error <= 2^-11, i.e. <= 0.00049 below 1. */
  round_trip("half.exr", 1, HFC_PIXEL_F32, HFC_PIXEL_F16, &o, 0.0005);

  /* Data images keep infinities and values far outside 0..1 (distance transforms). */
  hfc_image *img, *back;
  HFC_ASSERT_OK(hfc_image_create(3, 2, 1, HFC_PIXEL_F32, &img));
  float *p = img->data;
  const float v[6] = {0.0f, -3.25f, 1e6f, INFINITY, 123.456f, 1e-30f};
  memcpy(p, v, sizeof v);
  const char *path = hfc_test_path("data.exr");
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->type, HFC_PIXEL_F32);
  assert_memory_equal(back->data, v, sizeof v); /* bit-exact, +inf included */
  hfc_image_free(back);
  /* Half: 123.456 -> 123.4375 (nearest half), 1e6 overflows to +inf. */
  HFC_ASSERT_OK(hfc_image_write(path, img, &o));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->type, HFC_PIXEL_F16);
  const uint16_t *h = back->data;
  HFC_ASSERT_NEAR(hfc_half_to_float(h[1]), -3.25, 0);
  assert_true(isinf(hfc_half_to_float(h[2])) && isinf(hfc_half_to_float(h[3])));
  HFC_ASSERT_NEAR(hfc_half_to_float(h[4]), 123.4375, 0);
  hfc_image_free(back);

  /* Deterministic bytes: OIIO would stamp the wall clock into DateTime; two writes a second
   * apart must still be identical files (make and checksums rely on it). */
  const char *p1 = hfc_test_path("det1.exr"), *p2 = hfc_test_path("det2.exr");
  HFC_ASSERT_OK(hfc_image_write(p1, img, NULL));
  sleep(1);
  HFC_ASSERT_OK(hfc_image_write(p2, img, NULL));
  size_t n1, n2;
  uint8_t *b1 = hfc_test_read_file(p1, &n1), *b2 = hfc_test_read_file(p2, &n2);
  assert_int_equal(n1, n2);
  assert_memory_equal(b1, b2, n1);
  free(b1);
  free(b2);
  hfc_image_free(img);
}

static void test_jpeg(void **state) {
  (void)state;
  hfc_image *img = pattern_noise(64, 48, 3, HFC_PIXEL_U8, 7, 0.0), *back;
  const char *path = hfc_test_path("q95.jpg");
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->channels, 3);
  assert_int_equal(back->type, HFC_PIXEL_U8);
  double mean95, mean30;
  double max95 = max_abs_diff(img, back, &mean95);
  print_message("jpeg q95: mean abs error %.5f, max %.4f (of 1)\n", mean95, max95);
  HFC_ASSERT_NEAR(mean95, 0.0, 0.005); /* smooth pattern, default quality 95 */
  HFC_ASSERT_NEAR(max95, 0.0, 0.05);
  long size95 = file_size(path);
  hfc_image_free(back);

  hfc_image_write_opts o = hfc_image_write_opts_default();
  o.jpeg_quality = 30;
  HFC_ASSERT_OK(hfc_image_write(path, img, &o));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  max_abs_diff(img, back, &mean30);
  long size30 = file_size(path);
  print_message("jpeg q30: mean abs error %.5f, %ld vs %ld bytes\n", mean30, size30, size95);
  assert_true(mean30 > mean95);
  assert_true(size30 < size95);
  hfc_image_free(back);
  hfc_image_free(img);

  /* RGBA -> JPEG drops alpha; F32 gray -> JPEG becomes U8 gray. */
  img = pattern_noise(40, 30, 4, HFC_PIXEL_U8, 9, 0.0);
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->channels, 3);
  hfc_image *rgb;
  HFC_ASSERT_OK(hfc_image_convert_channels(img, 3, &rgb));
  double mean;
  max_abs_diff(rgb, back, &mean);
  HFC_ASSERT_NEAR(mean, 0.0, 0.005);
  hfc_image_free(rgb);
  hfc_image_free(back);
  hfc_image_free(img);
  img = pattern_noise(40, 30, 1, HFC_PIXEL_F32, 9, 0.0);
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->channels, 1);
  assert_int_equal(back->type, HFC_PIXEL_U8);
  max_abs_diff(img, back, &mean);
  HFC_ASSERT_NEAR(mean, 0.0, 0.005);
  hfc_image_free(back);
  hfc_image_free(img);
}

static void test_write_opts(void **state) {
  (void)state;
  hfc_image *img = pattern(96, 64, 3, HFC_PIXEL_U8, 3), *a, *b;
  hfc_image_write_opts o = hfc_image_write_opts_default();
  assert_int_equal(o.jpeg_quality, 0);
  assert_int_equal(o.png_compression, -1);
  assert_int_equal(o.exr_half, 0);
  const char *p0 = hfc_test_path("level0.png"), *p9 = hfc_test_path("level9.png");
  o.png_compression = 0;
  HFC_ASSERT_OK(hfc_image_write(p0, img, &o));
  o.png_compression = 9;
  HFC_ASSERT_OK(hfc_image_write(p9, img, &o));
  /* Level 0 stores: at least the raw size. */
  assert_true(file_size(p0) >= 96 * 64 * 3);
  assert_true(file_size(p9) < file_size(p0));
  HFC_ASSERT_OK(hfc_image_read(p0, &a));
  HFC_ASSERT_OK(hfc_image_read(p9, &b));
  HFC_ASSERT_NEAR(max_abs_diff(a, b, NULL), 0.0, 0.0);
  HFC_ASSERT_NEAR(max_abs_diff(img, b, NULL), 0.0, 0.0);
  hfc_image_free(a);
  hfc_image_free(b);
  o = hfc_image_write_opts_default();
  o.png_compression = 10;
  HFC_ASSERT_FAILS_WITH(hfc_image_write(p0, img, &o), "compression level 10");
  o = hfc_image_write_opts_default();
  o.jpeg_quality = 101;
  HFC_ASSERT_FAILS_WITH(hfc_image_write(p0, img, &o), "JPEG quality 101");
  hfc_image_free(img);
}

/* ---- conversions ---- */

static void test_convert_channels(void **state) {
  (void)state;
  hfc_image *rgb, *g, *ga, *rgba, *back;
  HFC_ASSERT_OK(hfc_image_create(3, 1, 3, HFC_PIXEL_U8, &rgb));
  uint8_t *p = rgb->data;
  const uint8_t px[9] = {255, 255, 255, 100, 0, 0, 10, 200, 30};
  memcpy(p, px, 9);
  HFC_ASSERT_OK(hfc_image_convert_channels(rgb, 1, &g));
  const uint8_t *q = g->data;
  assert_int_equal(q[0], 255); /* white stays white */
  HFC_ASSERT_NEAR(q[1], 0.2126 * 100, 0.5);
  HFC_ASSERT_NEAR(q[2], 0.2126 * 10 + 0.7152 * 200 + 0.0722 * 30, 0.5);
  HFC_ASSERT_OK(hfc_image_convert_channels(g, 3, &back)); /* replicate */
  q = back->data;
  assert_int_equal(q[3], q[4]);
  assert_int_equal(q[4], q[5]);
  hfc_image_free(back);
  HFC_ASSERT_OK(hfc_image_convert_channels(rgb, 4, &rgba)); /* opaque alpha */
  q = rgba->data;
  assert_memory_equal(q + 4, px + 3, 3);
  assert_int_equal(q[7], 255);
  q = NULL;
  ((uint8_t *)rgba->data)[11] = 77;                        /* alpha of the third pixel */
  HFC_ASSERT_OK(hfc_image_convert_channels(rgba, 2, &ga)); /* luma + alpha */
  q = ga->data;
  assert_int_equal(q[4], ((uint8_t *)g->data)[2]);
  assert_int_equal(q[5], 77);
  HFC_ASSERT_OK(hfc_image_convert_channels(ga, 4, &back)); /* gray, alpha kept */
  q = back->data;
  assert_int_equal(q[8], q[9]);
  assert_int_equal(q[11], 77);
  hfc_image_free(back);
  HFC_ASSERT_OK(hfc_image_convert_channels(ga, 1, &back)); /* alpha dropped */
  assert_int_equal(((uint8_t *)back->data)[2], ((uint8_t *)g->data)[2]);
  hfc_image_free(back);
  HFC_ASSERT_FAILS_WITH(hfc_image_convert_channels(rgb, 5, &back), "5 channels");

  /* Float data keeps values outside 0..1; the same weights apply. */
  hfc_image *f, *fg;
  HFC_ASSERT_OK(hfc_image_create(1, 1, 3, HFC_PIXEL_F32, &f));
  float *fp = f->data;
  fp[0] = 2.0f, fp[1] = -1.0f, fp[2] = 10.0f;
  HFC_ASSERT_OK(hfc_image_convert_channels(f, 1, &fg));
  HFC_ASSERT_NEAR(((float *)fg->data)[0], 0.2126 * 2 - 0.7152 + 0.722, 1e-6);
  hfc_image_free(fg);
  HFC_ASSERT_OK(hfc_image_convert_channels(f, 4, &fg));
  HFC_ASSERT_NEAR(((float *)fg->data)[3], 1.0, 0);
  hfc_image_free(fg);
  hfc_image_free(f);
  hfc_image_free(ga);
  hfc_image_free(rgba);
  hfc_image_free(g);
  hfc_image_free(rgb);
}

static void test_read_as(void **state) {
  (void)state;
  hfc_image *img = pattern(20, 10, 3, HFC_PIXEL_U8, 5), *a, *ref, *ref1;
  const char *path = hfc_test_path("as.png");
  HFC_ASSERT_OK(hfc_image_write(path, img, NULL));
  /* Luma in float: same as converting the U8 luma image would be, within one U8 step. */
  HFC_ASSERT_OK(hfc_image_read_as(path, HFC_PIXEL_F32, 1, &a));
  assert_int_equal(a->type, HFC_PIXEL_F32);
  assert_int_equal(a->channels, 1);
  HFC_ASSERT_OK(hfc_image_convert_channels(img, 1, &ref1));
  HFC_ASSERT_OK(hfc_image_convert(ref1, HFC_PIXEL_F32, &ref));
  HFC_ASSERT_NEAR(max_abs_diff(a, ref, NULL), 0.0, 0.5 / 255 + 1e-6);
  hfc_image_free(a);
  hfc_image_free(ref);
  hfc_image_free(ref1);
  /* Type 0 and channels 0 keep the file's. */
  HFC_ASSERT_OK(hfc_image_read_as(path, 0, 0, &a));
  assert_int_equal(a->type, HFC_PIXEL_U8);
  assert_int_equal(a->channels, 3);
  HFC_ASSERT_NEAR(max_abs_diff(a, img, NULL), 0.0, 0.0);
  hfc_image_free(a);
  HFC_ASSERT_OK(hfc_image_read_as(path, HFC_PIXEL_U16, 4, &a));
  assert_int_equal(a->type, HFC_PIXEL_U16);
  assert_int_equal(a->channels, 4);
  assert_int_equal(((uint16_t *)a->data)[0], ((uint8_t *)img->data)[0] * 257);
  assert_int_equal(((uint16_t *)a->data)[3], 65535);
  hfc_image_free(a);
  HFC_ASSERT_FAILS_WITH(hfc_image_read_as(path, HFC_PIXEL_U8, 7, &a), "as.png");
  HFC_ASSERT_FAILS_WITH(hfc_image_read_as(hfc_test_path("none.png"), HFC_PIXEL_U8, 1, &a),
                        "none.png: no such file");
  hfc_image_free(img);
}

/* Palette, 1-bit gray and tRNS files as other programs write them. */
static void test_png_variants(void **state) {
  (void)state;
  const char *path = hfc_test_path("palette.png");
  const uint8_t plte[6] = {10, 20, 30, 200, 100, 50};
  const uint8_t trns[2] = {255, 128};
  const uint8_t raw[2 * 3] = {0, 0x01, 0x10, 0, 0x11, 0x00}; /* 4-bit indices, 3x2 pixels */
  write_raw_png(path, 3, 2, 4, 3, plte, 6, NULL, 0, raw, 6);
  hfc_image *img;
  HFC_ASSERT_OK(hfc_image_read(path, &img));
  assert_int_equal(img->channels, 3);
  assert_int_equal(img->type, HFC_PIXEL_U8);
  const uint8_t *p = img->data;
  assert_memory_equal(p, plte, 3);         /* index 0 */
  assert_memory_equal(p + 3, plte + 3, 3); /* index 1 */
  assert_memory_equal(p + 6, plte + 3, 3); /* index 1 */
  hfc_image_free(img);
  write_raw_png(path, 3, 2, 4, 3, plte, 6, trns, 2, raw, 6);
  HFC_ASSERT_OK(hfc_image_read(path, &img));
  assert_int_equal(img->channels, 4);
  p = img->data;
  assert_int_equal(p[3], 255);
  assert_int_equal(p[7], 128);
  hfc_image_free(img);

  const uint8_t bits[2 * 2] = {0, 0xa0, 0, 0x40}; /* 1-bit gray, 3x2: 101 / 010 */
  path = hfc_test_path("bits.png");
  write_raw_png(path, 3, 2, 1, 0, NULL, 0, NULL, 0, bits, 4);
  HFC_ASSERT_OK(hfc_image_read(path, &img));
  assert_int_equal(img->channels, 1);
  p = img->data;
  const uint8_t want[6] = {255, 0, 255, 0, 255, 0};
  assert_memory_equal(p, want, 3);
  assert_memory_equal(hfc_image_row(img, 1), want + 3, 3);
  hfc_image_free(img);

  /* Header claiming a size over HFC_IMAGE_MAX_DIM: rejected before any allocation. */
  path = hfc_test_path("huge.png");
  write_raw_png(path, 70000, 1, 8, 0, NULL, 0, NULL, 0, bits, 2);
  expect_read_error(path, HFC_ERANGE, "exceeds the limit");
}

/* ---- corrupt and missing inputs ---- */

static void test_corrupt_inputs(void **state) {
  (void)state;
  hfc_image *img = pattern(64, 48, 3, HFC_PIXEL_U8, 11);
  hfc_image *f32 = pattern(64, 48, 1, HFC_PIXEL_F32, 11);
  const char *ext[4] = {"png", "jpg", "exr", "tif"};
  char good[4][4200];
  for (int i = 0; i < 4; i++) {
    snprintf(good[i], sizeof good[i], "%s/good.%s", hfc_test_tmpdir(), ext[i]);
    HFC_ASSERT_OK(hfc_image_write(good[i], i == 2 ? f32 : img, NULL));
  }
  const char *fmt[4] = {"PNG", "JPEG", "EXR", "TIFF"};
  char path[4200], want[64];
  for (int i = 0; i < 4; i++) {
    long size = file_size(good[i]);
    /* Cut in the middle of the pixel data. */
    snprintf(path, sizeof path, "%s/half.%s", hfc_test_tmpdir(), ext[i]);
    truncate_copy(good[i], path, size / 2);
    snprintf(want, sizeof want, ": truncated or corrupt %s file (", fmt[i]);
    expect_read_error(path, HFC_EFORMAT, want);
    /* Garbage bytes under the name. */
    snprintf(path, sizeof path, "%s/garbage.%s", hfc_test_tmpdir(), ext[i]);
    uint8_t junk[500];
    hfc_test_rng rng = {99};
    for (size_t k = 0; k < sizeof junk; k++) junk[k] = (uint8_t)hfc_test_rng_next(&rng);
    hfc_test_write_file(path, junk, sizeof junk);
    snprintf(want, sizeof want, ": not a%s %s file", i == 2 ? "n" : "", fmt[i]);
    expect_read_error(path, HFC_EFORMAT, want);
    /* The right magic followed by garbage: the decoder's reason, still one line. */
    size_t n;
    uint8_t *buf = hfc_test_read_file(good[i], &n);
    const size_t magic_len[4] = {8, 3, 4, 4};
    memcpy(buf + magic_len[i], junk, 400);
    snprintf(path, sizeof path, "%s/badhead.%s", hfc_test_tmpdir(), ext[i]);
    hfc_test_write_file(path, buf, i == 1 ? 408 : n);
    free(buf);
    snprintf(want, sizeof want, ": truncated or corrupt %s file", fmt[i]);
    expect_read_error(path, HFC_EFORMAT, want);
  }
  /* Cuts that leave the pixels whole but drop the end: PNG (IEND) and JPEG (EOI) fail. */
  snprintf(path, sizeof path, "%s/noend.png", hfc_test_tmpdir());
  truncate_copy(good[0], path, -1);
  expect_read_error(path, HFC_EFORMAT, "noend.png: truncated or corrupt PNG file (");
  snprintf(path, sizeof path, "%s/noend.jpg", hfc_test_tmpdir());
  truncate_copy(good[1], path, -2);
  expect_read_error(path, HFC_EFORMAT, "noend.jpg: truncated or corrupt JPEG file (");
  snprintf(path, sizeof path, "%s/cut.exr", hfc_test_tmpdir());
  truncate_copy(good[2], path, -1);
  expect_read_error(path, HFC_EFORMAT, "cut.exr: truncated or corrupt EXR file (");
  /* Bytes flipped inside the compressed data: PNG's CRCs catch it. (JPEG and TIFF carry no
   * checksum; flipped entropy-coded bytes may decode to wrong pixels without any error.) */
  {
    size_t n;
    uint8_t *buf = hfc_test_read_file(good[0], &n);
    for (size_t k = n / 2; k < n / 2 + 32; k++) buf[k] ^= 0x5a;
    snprintf(path, sizeof path, "%s/flipped.png", hfc_test_tmpdir());
    hfc_test_write_file(path, buf, n);
    free(buf);
    expect_read_error(path, HFC_EFORMAT, "flipped.png: truncated or corrupt PNG file (");
  }
  /* A JPEG under a .png name: precise message from the magic check. */
  snprintf(path, sizeof path, "%s/really_jpeg.png", hfc_test_tmpdir());
  size_t n;
  uint8_t *buf = hfc_test_read_file(good[1], &n);
  hfc_test_write_file(path, buf, n);
  free(buf);
  hfc_image *r = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_image_read(path, &r), "really_jpeg.png: not a PNG file");
  assert_string_equal(strstr(hfc_error_message(), "really_jpeg.png"),
                      "really_jpeg.png: not a PNG file");
  /* Empty, missing, a folder. */
  snprintf(path, sizeof path, "%s/empty.png", hfc_test_tmpdir());
  hfc_test_write_file(path, "", 0);
  expect_read_error(path, HFC_EFORMAT, "empty.png: empty file");
  snprintf(path, sizeof path, "%s/missing.exr", hfc_test_tmpdir());
  expect_read_error(path, HFC_ENOENT, "missing.exr: no such file");
  snprintf(path, sizeof path, "%s/nodir/x.png", hfc_test_tmpdir());
  expect_read_error(path, HFC_ENOENT, "x.png: no such file");
  expect_read_error(hfc_test_tmpdir(), HFC_EIO, "is a folder");
  hfc_image_free(f32);
  hfc_image_free(img);
}

/* ---- failed writes leave nothing behind ---- */

static void test_failed_writes(void **state) {
  (void)state;
  hfc_image *img = pattern(16, 8, 3, HFC_PIXEL_U8, 1), *back;
  char path[4200];
  snprintf(path, sizeof path, "%s/no/such/dir/out.png", hfc_test_tmpdir());
  HFC_ASSERT_FAILS_WITH(hfc_image_write(path, img, NULL), "out.png");
  assert_false(hfc_test_read_file(path, &(size_t){0}) != NULL);
  assert_int_equal(count_temps(), 0);

  /* An existing output survives a write that fails after the temp file exists (no writer
   * for the extension) and one that fails before (bad image). */
  const char *keep = hfc_test_path("keep.xyzzy");
  hfc_test_write_file(keep, "old", 3);
  HFC_ASSERT_FAILS_WITH(hfc_image_write(keep, img, NULL), "keep.xyzzy");
  size_t n;
  uint8_t *buf = hfc_test_read_file(keep, &n);
  assert_int_equal(n, 3);
  assert_memory_equal(buf, "old", 3);
  free(buf);
  assert_int_equal(count_temps(), 0);

  const char *png = hfc_test_path("keep.png");
  HFC_ASSERT_OK(hfc_image_write(png, img, NULL));
  long size = file_size(png);
  hfc_image bad = *img;
  bad.channels = 5;
  HFC_ASSERT_FAILS_WITH(hfc_image_write(png, &bad, NULL), "keep.png: 5 channels");
  bad = *img;
  bad.width = 0;
  HFC_ASSERT_FAILS_WITH(hfc_image_write(png, &bad, NULL), "keep.png: image size 0x8");
  assert_int_equal(file_size(png), size);
  HFC_ASSERT_OK(hfc_image_read(png, &back));
  HFC_ASSERT_NEAR(max_abs_diff(img, back, NULL), 0.0, 0.0);
  hfc_image_free(back);
  assert_int_equal(count_temps(), 0);
  hfc_image_free(img);
}

/* A padded stride (a crop view) is written correctly. */
static void test_strided_write(void **state) {
  (void)state;
  hfc_image *img = pattern(30, 20, 3, HFC_PIXEL_U8, 21), *back;
  hfc_image view = *img;
  view.width = 10; /* left third; stride stays that of the full image */
  const char *path = hfc_test_path("view.png");
  HFC_ASSERT_OK(hfc_image_write(path, &view, NULL));
  HFC_ASSERT_OK(hfc_image_read(path, &back));
  assert_int_equal(back->width, 10);
  for (int y = 0; y < 20; y++)
    assert_memory_equal(hfc_image_row(back, y), hfc_image_row(img, y), 30);
  hfc_image_free(back);
  hfc_image_free(img);
}

/* ---- real data ---- */

static void test_real_photo(void **state) {
  (void)state;
  const char *path = hfc_test_data_path("opencv_chessboard_calib/left01.jpg");
  hfc_image *img;
  HFC_ASSERT_OK(hfc_image_read(path, &img));
  assert_int_equal(img->width, 640);
  assert_int_equal(img->height, 480);
  assert_int_equal(img->channels, 1); /* the calibration photos are grayscale JPEGs */
  assert_int_equal(img->type, HFC_PIXEL_U8);
  double sum = 0;
  int lo = 255, hi = 0;
  for (int y = 0; y < img->height; y++) {
    const uint8_t *r = hfc_image_row(img, y);
    for (int x = 0; x < img->width; x++) {
      sum += r[x];
      lo = r[x] < lo ? r[x] : lo;
      hi = r[x] > hi ? r[x] : hi;
    }
  }
  double mean = sum / (640.0 * 480.0);
  print_message("left01.jpg: mean %.3f, min %d, max %d\n", mean, lo, hi);
  HFC_ASSERT_NEAR(mean, 116.56, 0.5); /* oiiotool --stats: Avg 116.56 */
  assert_int_equal(lo, 0);
  assert_int_equal(hi, 255);
  /* As RGB float: replicated gray. */
  hfc_image *rgb;
  HFC_ASSERT_OK(hfc_image_read_as(path, HFC_PIXEL_F32, 3, &rgb));
  const float *f = hfc_image_row(rgb, 240);
  HFC_ASSERT_NEAR(f[3 * 320], ((const uint8_t *)hfc_image_row(img, 240))[320] / 255.0, 1e-6);
  HFC_ASSERT_NEAR(f[3 * 320 + 2], f[3 * 320], 0);
  hfc_image_free(rgb);
  hfc_image_free(img);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_png_round_trips), cmocka_unit_test(test_tiff_round_trips),
      cmocka_unit_test(test_exr_round_trips), cmocka_unit_test(test_jpeg),
      cmocka_unit_test(test_write_opts),      cmocka_unit_test(test_convert_channels),
      cmocka_unit_test(test_read_as),         cmocka_unit_test(test_png_variants),
      cmocka_unit_test(test_corrupt_inputs),  cmocka_unit_test(test_failed_writes),
      cmocka_unit_test(test_strided_write),   cmocka_unit_test(test_real_photo),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
