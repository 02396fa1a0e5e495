/* PNG decoding with libpng directly (private to io/).
 *
 * Why not OpenImageIO for PNG: OIIO 2.4's PNG reader installs no libpng error or warning
 * handler, so libpng prints "libpng error: ..." / "libpng warning: ..." to stderr on corrupt
 * files (and on harmless ancillary-chunk quirks such as an incorrect sRGB iCCP profile), which
 * breaks the one-stderr-line contract of the tools. Here every libpng message is captured. */
#ifndef HFC_PNG_H
#define HFC_PNG_H

#include "core/hfc_image.h"

/* Decodes the PNG file `path` (whose signature the caller has checked). Palette and low-bit
 * gray expand to 8 bits, a tRNS chunk becomes an alpha channel, 16-bit samples stay U16.
 * Also reads to IEND, so a file cut anywhere fails: HFC_EFORMAT
 * "<path>: truncated or corrupt PNG file (<libpng's reason>)". *out: caller frees. */
int hfc__png_read(const char *path, hfc_image **out);

/* hfc__png_read for an encoded PNG in memory (borrowed); messages name label. */
int hfc__png_read_mem(const char *label, const void *data, size_t n, hfc_image **out);

/* Encodes a U8 or U16 image with 1 to 4 channels as PNG (zlib level 6) into *buf (caller frees
 * with free()), *n bytes. */
int hfc__png_write_mem(const hfc_image *img, const char *label, uint8_t **buf, size_t *n);

#endif
