#include "core/hfc_image.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

size_t hfc_pixel_type_size(hfc_pixel_type t) {
  switch (t) {
    case HFC_PIXEL_U8:
      return 1;
    case HFC_PIXEL_U16:
      return 2;
    case HFC_PIXEL_F16:
      return 2;
    case HFC_PIXEL_F32:
      return 4;
  }
  return 0;
}

const char *hfc_pixel_type_name(hfc_pixel_type t) {
  switch (t) {
    case HFC_PIXEL_U8:
      return "u8";
    case HFC_PIXEL_U16:
      return "u16";
    case HFC_PIXEL_F16:
      return "f16";
    case HFC_PIXEL_F32:
      return "f32";
  }
  return "?";
}

int hfc_image_create(int32_t w, int32_t h, int32_t c, hfc_pixel_type t, hfc_image **out) {
  *out = NULL;
  size_t ss = hfc_pixel_type_size(t);
  HFC_RETURN_ERROR_IF(ss == 0, HFC_EINVAL, "invalid pixel type %d", (int)t);
  HFC_RETURN_ERROR_IF(w <= 0 || h <= 0 || w > HFC_IMAGE_MAX_DIM || h > HFC_IMAGE_MAX_DIM,
                      HFC_ERANGE, "image size %dx%d is out of range", (int)w, (int)h);
  HFC_RETURN_ERROR_IF(c < 1 || c > 4, HFC_ERANGE, "%d channels (1 to 4 are supported)", (int)c);
  hfc_image *img = calloc(1, sizeof *img);
  HFC_RETURN_ERROR_IF(!img, HFC_ENOMEM, "out of memory");
  img->width = w;
  img->height = h;
  img->channels = c;
  img->type = t;
  img->stride = (size_t)w * (size_t)c * ss;
  img->data = hfc_calloc_array((size_t)h, img->stride);
  if (!img->data) {
    free(img);
    return HFC_ENOMEM;
  }
  *out = img;
  return HFC_OK;
}

void hfc_image_free(hfc_image *img) {
  if (!img) return;
  free(img->data);
  free(img);
}

int hfc_image_clone(const hfc_image *src, hfc_image **out) {
  HFC_FORWARD_IF_ERROR(hfc_image_create(src->width, src->height, src->channels, src->type, out));
  size_t row = (size_t)src->width * (size_t)src->channels * hfc_pixel_type_size(src->type);
  for (int32_t y = 0; y < src->height; y++)
    memcpy(hfc_image_row(*out, y), hfc_image_row(src, y), row);
  return HFC_OK;
}

float hfc_half_to_float(uint16_t h) {
  uint32_t sign = (uint32_t)(h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1fu;
  uint32_t man = h & 0x3ffu;
  uint32_t bits;
  if (exp == 0) {
    if (man == 0) {
      bits = sign;
    } else { /* subnormal: normalise */
      int e = -1;
      do {
        e++;
        man <<= 1;
      } while (!(man & 0x400u));
      bits = sign | ((uint32_t)(127 - 15 - e) << 23) | ((man & 0x3ffu) << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (man << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (man << 13);
  }
  float f;
  memcpy(&f, &bits, sizeof f);
  return f;
}

uint16_t hfc_float_to_half(float f) {
  uint32_t x;
  memcpy(&x, &f, sizeof x);
  uint32_t sign = (x >> 16) & 0x8000u;
  uint32_t absx = x & 0x7fffffffu;
  if (absx >= 0x7f800000u) /* inf or NaN; keep NaN quiet and non-zero */
    return (uint16_t)(sign | 0x7c00u | (absx > 0x7f800000u ? 0x200u | ((absx >> 13) & 0x3ffu) : 0));
  if (absx >= 0x477ff000u) /* rounds to >= 65520: overflow to infinity */
    return (uint16_t)(sign | 0x7c00u);
  if (absx < 0x38800000u) { /* below the smallest normal half: subnormal or zero */
    if (absx < 0x33000000u) return (uint16_t)sign; /* < 2^-25 rounds to zero */
    uint32_t e = absx >> 23;
    uint32_t m = (absx & 0x7fffffu) | 0x800000u;
    uint32_t shift = 126 - e; /* 14 + (112 - e) ... aligns to 2^-24 units */
    uint32_t half_m = m >> shift;
    uint32_t rem = m & ((1u << shift) - 1);
    uint32_t mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (half_m & 1u))) half_m++;
    return (uint16_t)(sign | half_m);
  }
  uint32_t e = (absx >> 23) - 127 + 15;
  uint32_t m = absx & 0x7fffffu;
  uint32_t h = (e << 10) | (m >> 13);
  uint32_t rem = m & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (h & 1u))) h++; /* carries into the exponent correctly */
  return (uint16_t)(sign | h);
}

static double clamp01(float v) { return v > 0.0f ? (v < 1.0f ? v : 1.0) : 0.0; } /* NaN -> 0 */

void hfc_image_store_f32(void *row, size_t i, hfc_pixel_type t, float v) {
  switch (t) {
    case HFC_PIXEL_U8:
      ((uint8_t *)row)[i] = (uint8_t)lrint(clamp01(v) * 255.0);
      break;
    case HFC_PIXEL_U16:
      ((uint16_t *)row)[i] = (uint16_t)lrint(clamp01(v) * 65535.0);
      break;
    case HFC_PIXEL_F16:
      ((uint16_t *)row)[i] = hfc_float_to_half(v);
      break;
    case HFC_PIXEL_F32:
      ((float *)row)[i] = v;
      break;
  }
}

int hfc_image_convert(const hfc_image *src, hfc_pixel_type type, hfc_image **out) {
  HFC_FORWARD_IF_ERROR(hfc_image_create(src->width, src->height, src->channels, type, out));
  size_t n = (size_t)src->width * (size_t)src->channels;
  for (int32_t y = 0; y < src->height; y++) {
    const void *s = hfc_image_row(src, y);
    void *d = hfc_image_row(*out, y);
    if (src->type == HFC_PIXEL_U8 && type == HFC_PIXEL_U16) {
      for (size_t i = 0; i < n; i++)
        ((uint16_t *)d)[i] = (uint16_t)(((const uint8_t *)s)[i] * 257u);
    } else if (src->type == type) {
      memcpy(d, s, n * hfc_pixel_type_size(type));
    } else {
      for (size_t i = 0; i < n; i++)
        hfc_image_store_f32(d, i, type, hfc_image_sample_f32(s, i, src->type));
    }
  }
  return HFC_OK;
}

int hfc_image_check_same_size(const hfc_image *a, const char *la, const hfc_image *b,
                              const char *lb) {
  HFC_RETURN_ERROR_IF(a->width != b->width || a->height != b->height, HFC_EMISMATCH,
                      "%s: size %dx%d does not match %s (%dx%d)", lb, (int)b->width, (int)b->height,
                      la, (int)a->width, (int)a->height);
  return HFC_OK;
}
