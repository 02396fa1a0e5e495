/* The one image struct of hifecap.
 *
 * Memory layout: `height` rows, top row first; row y starts at (uint8_t *)data + y * stride;
 * within a row, pixels left to right, each `channels` interleaved samples of `type`.
 * Channel meaning by count: 1 gray/mask, 2 gray+alpha, 3 RGB, 4 RGBA (never BGR).
 * Sample types and their nominal range:
 *   HFC_PIXEL_U8   uint8_t   0..255     (masks are exactly 0 or 255)
 *   HFC_PIXEL_U16  uint16_t  0..65535
 *   HFC_PIXEL_F16  uint16_t holding IEEE 754 binary16 bits, 0..1 for colour
 *   HFC_PIXEL_F32  float, 0..1 for colour; any value for data (distance transforms)
 * Conversions map integer full scale to 1.0 and back with rounding and clamping, so
 * u8 -> f32 -> u8 and u16 -> f32 -> u16 are exact. */
#ifndef HFC_IMAGE_H
#define HFC_IMAGE_H

#include <stddef.h>
#include <stdint.h>

typedef enum hfc_pixel_type {
  HFC_PIXEL_U8 = 1,
  HFC_PIXEL_U16 = 2,
  HFC_PIXEL_F16 = 3,
  HFC_PIXEL_F32 = 4
} hfc_pixel_type;

typedef struct hfc_image {
  int32_t width, height, channels;
  hfc_pixel_type type;
  size_t stride; /* bytes from one row to the next, >= width * channels * sample size */
  void *data;    /* owned by the image; released by hfc_image_free */
} hfc_image;

/* Largest width or height accepted anywhere (guards hostile headers). */
#define HFC_IMAGE_MAX_DIM 65536

/* Bytes per sample of t, 0 for an invalid type. */
size_t hfc_pixel_type_size(hfc_pixel_type t);
/* "u8", "u16", "f16", "f32"; "?" for an invalid type. */
const char *hfc_pixel_type_name(hfc_pixel_type t);

/* New zeroed image with a tight stride. *out is owned by the caller: hfc_image_free. */
int hfc_image_create(int32_t width, int32_t height, int32_t channels, hfc_pixel_type type,
                     hfc_image **out);
void hfc_image_free(hfc_image *img);
int hfc_image_clone(const hfc_image *src, hfc_image **out);

/* New image with the same pixels in another sample type (see the header comment). */
int hfc_image_convert(const hfc_image *src, hfc_pixel_type type, hfc_image **out);

/* 0 when a and b have the same width and height, else HFC_EMISMATCH with a message naming
 * the two labels (file names, usually) and both sizes. */
int hfc_image_check_same_size(const hfc_image *a, const char *label_a, const hfc_image *b,
                              const char *label_b);

static inline void *hfc_image_row(const hfc_image *img, int32_t y) {
  return (uint8_t *)img->data + (size_t)y * img->stride;
}

/* IEEE 754 binary16 <-> binary32, round to nearest even; NaN and infinities are kept. */
float hfc_half_to_float(uint16_t h);
uint16_t hfc_float_to_half(float f);

/* Sample i of a row of type t as a float on the scale of the header comment (integer full
 * scale -> 1.0; f16 and f32 values as stored, NaN and infinities included). Inline because
 * per-pixel loops call it once per sample. */
static inline float hfc_image_sample_f32(const void *row, size_t i, hfc_pixel_type t) {
  switch (t) {
    case HFC_PIXEL_U8:
      return (float)((const uint8_t *)row)[i] * (1.0f / 255.0f);
    case HFC_PIXEL_U16:
      return (float)((const uint16_t *)row)[i] * (1.0f / 65535.0f);
    case HFC_PIXEL_F16:
      return hfc_half_to_float(((const uint16_t *)row)[i]);
    case HFC_PIXEL_F32:
      return ((const float *)row)[i];
  }
  return 0.0f;
}

/* Stores v as sample i of a row: integer types clamp to [0, 1] (NaN -> 0) and round
 * correctly to nearest (in double, so u8 -> f32 -> u8 is exact); F16 rounds to nearest even;
 * F32 stores v as it is. The one float-to-sample rule of the library. */
void hfc_image_store_f32(void *row, size_t i, hfc_pixel_type t, float v);

#endif
