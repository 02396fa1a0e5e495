/* Image files through OpenImageIO (PNG 8/16-bit, JPEG, TIFF, OpenEXR half/float, and anything
 * else OpenImageIO reads). The C++ lives in shim/hfc_oiio_shim.cc; this is the C interface.
 *
 * Reading keeps the file's sample type where hfc_image has it (8-bit -> U8, 16-bit -> U16,
 * half -> F16, float -> F32; other types -> F32) and its channel count (1 to 4; files with
 * more channels keep the first 4). Errors name the file and the problem:
 *   "cam03/000012.png: not a PNG file", "x.exr: truncated or corrupt EXR file",
 *   "x.png: no such file".
 * Writing chooses the format from the extension, converts the sample type when the format
 * needs it (JPEG and 8-bit PNG take U8, EXR takes F16/F32), and is atomic (core/hfc_atomic.h). */
#ifndef HFC_IMAGE_IO_H
#define HFC_IMAGE_IO_H

#include "core/hfc_image.h"

typedef struct hfc_image_write_opts {
  int jpeg_quality;    /* 1..100; 0 = default 95 */
  int png_compression; /* zlib level 0..9; -1 = default (6) */
  int exr_half;        /* 1: store EXR as half even from F32; 0: keep F32 (F16 stays F16) */
} hfc_image_write_opts;

/* Defaults: {0, -1, 0}. */
hfc_image_write_opts hfc_image_write_opts_default(void);

/* Reads path. *out is owned by the caller (hfc_image_free). */
int hfc_image_read(const char *path, hfc_image **out);

/* Reads and converts: type as in hfc_image_convert; channels 0 keeps the file's count,
 * 1 from 3/4 gives Rec. 709 luma (alpha dropped), 3 from 1 replicates, 4 adds opaque alpha. */
int hfc_image_read_as(const char *path, hfc_pixel_type type, int channels, hfc_image **out);

/* Writes img to path atomically. opts may be NULL for defaults. A sample type the format
 * cannot hold is converted (F32 -> U8 for JPEG, U8 -> F32 for EXR...). 16-bit PNG needs U16. */
int hfc_image_write(const char *path, const hfc_image *img, const hfc_image_write_opts *opts);

/* New image with a different channel count (rules as in hfc_image_read_as). */
int hfc_image_convert_channels(const hfc_image *src, int channels, hfc_image **out);

#endif
