/* Image files: PNG 8/16-bit, JPEG, TIFF, OpenEXR half/float, and anything else OpenImageIO
 * reads. PNG is decoded with libpng directly (io/hfc_png.c, silent on corrupt files); all other
 * reading and all writing go through shim/hfc_oiio_shim.cc. This is the C interface.
 *
 * Reading keeps the file's sample type where hfc_image has it (8-bit -> U8, 16-bit -> U16,
 * half -> F16, float -> F32; other types -> F32) and its channel count (1 to 4; files with
 * more channels keep the first 4). Samples are returned as stored: no colour-space or gamma
 * conversion, alpha never premultiplied, EXIF orientation ignored.
 * Before decoding, the file must exist, be non-empty and start with the magic of the format
 * its extension names (.png .jpg/.jpeg .exr .tif/.tiff); any decoder error or warning fails.
 * Errors name the file and the problem, one line each:
 *   "x.png: no such file"                 (HFC_ENOENT)
 *   "x.png: empty file", "x.png: not a PNG file", "x.exr: not an EXR file"   (HFC_EFORMAT)
 *   "x.png: truncated or corrupt PNG file (<decoder's reason>)"             (HFC_EFORMAT)
 *   "x.png: image size 70000x1 exceeds the limit of 65536"                  (HFC_ERANGE)
 * Writing chooses the format from the extension and stores (see docs/formats.md):
 *   PNG  U8 -> 8-bit, U16 -> 16-bit, F16/F32 -> 16-bit (clamped to 0..1)
 *   JPEG U8 (other types converted), 1 or 3 channels (alpha dropped)
 *   TIFF U8, U16, F32 as they are; F16 -> F32 (half TIFF is rarely readable elsewhere)
 *   EXR  F16 and F32 as they are; U8/U16 -> F32, or everything -> F16 with exr_half
 * Integer/float conversions follow core/hfc_image.h. Writing is atomic (core/hfc_atomic.h):
 * on failure the destination is untouched and no temp file remains. */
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

/* Reads path. *out is owned by the caller (hfc_image_free); NULL on failure. */
int hfc_image_read(const char *path, hfc_image **out);

/* Reads and converts: type as in hfc_image_convert (0 keeps the file's type); channels 0
 * keeps the file's count, otherwise as in hfc_image_convert_channels. Channels are converted
 * before the type, so luma is computed at the file's precision. *out: caller frees. */
int hfc_image_read_as(const char *path, hfc_pixel_type type, int channels, hfc_image **out);

/* Writes img (borrowed; any stride >= a row) to path atomically. opts may be NULL for the
 * defaults. A sample type the format cannot hold is converted (table above). Errors:
 * HFC_EINVAL for bad options, HFC_ERANGE for a 0-size or oversized image, HFC_EUNSUPPORTED
 * for an extension no writer knows, HFC_ENOENT/HFC_EIO when the file cannot be created. */
int hfc_image_write(const char *path, const hfc_image *img, const hfc_image_write_opts *opts);

/* Decodes an encoded image held in memory (data borrowed; n bytes), such as a texture embedded
 * in a glTF file. The format comes from the content's magic: PNG (libpng, as hfc_image_read),
 * JPEG, TIFF and EXR (OpenImageIO). Messages name label ("x.glb: image 0"): "<label>: not a
 * PNG, JPEG, TIFF or EXR image", "<label>: truncated or corrupt PNG image (...)".
 * *out is owned by the caller: hfc_image_free. */
int hfc_image_decode_mem(const char *label, const void *data, size_t n, hfc_image **out);

/* Encodes img (borrowed) as a PNG file image in memory: U8 -> 8-bit, U16 -> 16-bit, F16 / F32
 * -> 16-bit (clamped to 0..1), as hfc_image_write does for .png. *buf is owned by the caller
 * (free()), *n bytes. label names the image in messages. */
int hfc_image_encode_png(const hfc_image *img, const char *label, uint8_t **buf, size_t *n);

/* New image with `channels` (1..4) channels, same type. *out: caller frees.
 *   to 1: gray; from 3/4 the Rec. 709 luma 0.2126 R + 0.7152 G + 0.0722 B of the stored
 *         values (no linearisation), from 2 the gray channel; alpha dropped
 *   to 2: the same gray plus alpha (opaque when the source has none)
 *   to 3: RGB; from 1/2 the gray replicated; alpha dropped
 *   to 4: RGB as for 3 plus alpha (opaque: 255, 65535 or 1.0 when the source has none)
 * Integer results are rounded to nearest and clamped; F16/F32 results are not clamped. */
int hfc_image_convert_channels(const hfc_image *src, int channels, hfc_image **out);

#endif
