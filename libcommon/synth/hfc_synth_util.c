/* Randomness, noise, image defects and paths of the synthetic studio. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_image_io.h"
#include "synth/hfc_synth_internal.h"
#include "core/hfc_rng.h"

#define mix64 hfc_rng_mix64

uint64_t hfc__hash(uint64_t seed, uint64_t tag, uint64_t a, uint64_t b) {
  uint64_t h = mix64(seed + 0x9e3779b97f4a7c15ULL);
  h = mix64(h ^ (tag + 0x632be59bd9b4e019ULL));
  h = mix64(h ^ (a + 0x8cb92ba72f3d8dd7ULL));
  return mix64(h ^ (b + 0x2545f4914f6cdd1dULL));
}

void hfc__rng_init(hfc__rng *r, uint64_t seed, uint64_t tag, uint64_t a, uint64_t b) {
  uint64_t h = hfc__hash(seed, tag, a, b);
  for (int i = 0; i < 4; i++) {
    h += 0x9e3779b97f4a7c15ULL;
    r->s[i] = mix64(h);
  }
}

uint64_t hfc__rng_u64(hfc__rng *r) { return hfc_rng_xoshiro256(r->s); }

double hfc__rng_uniform(hfc__rng *r) { return hfc_rng_unit(hfc__rng_u64(r)); }

double hfc__rng_range(hfc__rng *r, double lo, double hi) {
  return lo + (hi - lo) * hfc__rng_uniform(r);
}

double hfc__rng_gauss(hfc__rng *r) {
  /* Box-Muller; one value per call keeps streams simple to reason about. */
  double u = 1.0 - hfc__rng_uniform(r), v = hfc__rng_uniform(r);
  return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

static double lattice(uint64_t seed, int64_t x, int64_t y, int64_t z) {
  uint64_t h = hfc__hash(seed, (uint64_t)x, (uint64_t)y, (uint64_t)z);
  return (double)(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

static double quintic(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

double hfc__vnoise3(uint64_t seed, double x, double y, double z) {
  double fx = floor(x), fy = floor(y), fz = floor(z);
  int64_t ix = (int64_t)fx, iy = (int64_t)fy, iz = (int64_t)fz;
  double u = quintic(x - fx), v = quintic(y - fy), w = quintic(z - fz);
  double c[2][2][2];
  for (int a = 0; a < 2; a++)
    for (int b = 0; b < 2; b++)
      for (int d = 0; d < 2; d++) c[a][b][d] = lattice(seed, ix + a, iy + b, iz + d);
  double x00 = c[0][0][0] + u * (c[1][0][0] - c[0][0][0]);
  double x10 = c[0][1][0] + u * (c[1][1][0] - c[0][1][0]);
  double x01 = c[0][0][1] + u * (c[1][0][1] - c[0][0][1]);
  double x11 = c[0][1][1] + u * (c[1][1][1] - c[0][1][1]);
  double y0 = x00 + v * (x10 - x00), y1 = x01 + v * (x11 - x01);
  return y0 + w * (y1 - y0);
}

int hfc__cam_frame_path(char *buf, size_t cap, const char *dir, const char *sub, int cam,
                        int frame, const char *ext) {
  int n = sub ? snprintf(buf, cap, "%s/%s/cam%02d/%06d%s", dir, sub, cam, frame, ext)
              : snprintf(buf, cap, "%s/cam%02d/%06d%s", dir, cam, frame, ext);
  HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= cap, HFC_ERANGE, "%s: path too long", dir);
  return HFC_OK;
}

/* Separable Gaussian blur of an interleaved float image, clamped borders. */
static int gauss_blur(float *data, int w, int h, int ch, double sigma) {
  int radius = (int)ceil(3.0 * sigma);
  if (radius < 1) return HFC_OK;
  float *k = hfc_malloc_array((size_t)(2 * radius + 1), sizeof *k);
  float *tmp = hfc_malloc_array((size_t)w * h * ch, sizeof *tmp);
  if (!k || !tmp) {
    free(k);
    free(tmp);
    return HFC_ENOMEM;
  }
  double sum = 0;
  for (int i = -radius; i <= radius; i++) sum += exp(-0.5 * i * i / (sigma * sigma));
  for (int i = -radius; i <= radius; i++)
    k[i + radius] = (float)(exp(-0.5 * i * i / (sigma * sigma)) / sum);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      for (int c = 0; c < ch; c++) {
        float acc = 0;
        for (int i = -radius; i <= radius; i++) {
          int xx = x + i < 0 ? 0 : (x + i >= w ? w - 1 : x + i);
          acc += k[i + radius] * data[((size_t)y * w + xx) * ch + c];
        }
        tmp[((size_t)y * w + x) * ch + c] = acc;
      }
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      for (int c = 0; c < ch; c++) {
        float acc = 0;
        for (int i = -radius; i <= radius; i++) {
          int yy = y + i < 0 ? 0 : (y + i >= h ? h - 1 : y + i);
          acc += k[i + radius] * tmp[((size_t)yy * w + x) * ch + c];
        }
        data[((size_t)y * w + x) * ch + c] = acc;
      }
  free(k);
  free(tmp);
  return HFC_OK;
}

int hfc__defects_apply(hfc_image *img, double blur_sigma, double noise, uint64_t seed, int cam,
                       int frame) {
  HFC_RETURN_ERROR_IF(img->type != HFC_PIXEL_F32 || img->channels != 3 ||
                          img->stride != (size_t)img->width * 3 * sizeof(float),
                      HFC_EINVAL, "synth: defects need a tight RGB float image");
  float *p = img->data;
  int w = img->width, h = img->height;
  if (blur_sigma > 0) HFC_FORWARD_IF_ERROR(gauss_blur(p, w, h, 3, blur_sigma));
  if (noise > 0) {
    /* Shot noise grows with the signal, read noise does not: var = s^2 (0.3 + 1.4 I), which
     * is s^2 at I = 0.5. One stream per row keeps the result independent of threads. */
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; y++) {
      hfc__rng r;
      hfc__rng_init(&r, seed, HFC__TAG_NOISE, ((uint64_t)cam << 32) | (uint32_t)frame,
                    (uint64_t)y);
      float *row = p + (size_t)y * w * 3;
      for (int i = 0; i < w * 3; i++) {
        double v = row[i] < 0 ? 0 : row[i];
        row[i] = (float)(v + noise * sqrt(0.3 + 1.4 * v) * hfc__rng_gauss(&r));
      }
    }
  }
  size_t n = (size_t)w * h * 3;
  for (size_t i = 0; i < n; i++) p[i] = p[i] < 0 ? 0.0f : (p[i] > 1 ? 1.0f : p[i]);
  return HFC_OK;
}

int hfc__write_rgb(const char *path, const hfc_image *img, int jpeg_quality) {
  int rc = HFC_OK;
  hfc_image *u8 = NULL, *back = NULL;
  char tmp[4096] = "";
  HFC_CHECK_GOTO(rc, hfc_image_convert(img, HFC_PIXEL_U8, &u8), out);
  if (jpeg_quality > 0) {
    /* The image I/O layer writes files only, so the JPEG round trip goes through a private
     * temp file beside the output (same file system, removed before returning). */
    int n = snprintf(tmp, sizeof tmp, "%s.jpegXXXXXX.jpg", path);
    if (n < 0 || (size_t)n >= sizeof tmp) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: path too long", path);
    int fd = mkstemps(tmp, 4);
    if (fd < 0) {
      tmp[0] = '\0';
      HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot create a temp file", path);
    }
    close(fd);
    hfc_image_write_opts wo = hfc_image_write_opts_default();
    wo.jpeg_quality = jpeg_quality;
    HFC_CHECK_GOTO(rc, hfc_image_write(tmp, u8, &wo), out);
    HFC_CHECK_GOTO(rc, hfc_image_read_as(tmp, HFC_PIXEL_U8, 3, &back), out);
    hfc_image_free(u8);
    u8 = back;
    back = NULL;
  }
  {
    /* zlib's level 1: sensor noise leaves little to squeeze (files grow ~10%), and level 6
     * took most of a board sequence's rendering time. */
    hfc_image_write_opts wo = hfc_image_write_opts_default();
    wo.png_compression = 1;
    HFC_CHECK_GOTO(rc, hfc_image_write(path, u8, &wo), out);
  }
out:
  if (tmp[0]) unlink(tmp);
  hfc_image_free(u8);
  hfc_image_free(back);
  return rc;
}

int hfc__parallel_items(int n, int (*fn)(void *ctx, int i), void *ctx) {
  int first_bad = n, code = HFC_OK;
  char msg[1024] = "";
#pragma omp parallel for schedule(dynamic, 1) if (n > 1)
  for (int i = 0; i < n; i++) {
    int bad;
#pragma omp atomic read
    bad = first_bad;
    if (i > bad) continue;
    int rc = fn(ctx, i);
    if (rc < 0) {
#pragma omp critical(hfc_synth_first_bad)
      if (i < first_bad) {
        snprintf(msg, sizeof msg, "%s", hfc_error_message());
        code = rc;
#pragma omp atomic write
        first_bad = i;
      }
    }
  }
  if (first_bad == n) return HFC_OK;
  return hfc_error_set(code, "%s", msg);
}
