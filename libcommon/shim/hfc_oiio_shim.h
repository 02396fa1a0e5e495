/* The C face of OpenImageIO: open/read an image file, write one. Only io/hfc_image_io.c uses
 * it; everything else goes through io/hfc_image_io.h.
 *
 * Every function catches all C++ exceptions, retrieves (and so clears) every pending OIIO error,
 * and records at most one single-line message with hfc_error_set. Nothing is printed. */
#ifndef HFC_OIIO_SHIM_H
#define HFC_OIIO_SHIM_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#include "core/hfc_image.h"

typedef struct hfc_oiio_input hfc_oiio_input;

typedef struct hfc_oiio_spec {
  int width, height;
  int channels;        /* channels in the file (may exceed 4) */
  hfc_pixel_type type; /* nearest hfc type of the file's samples (other types: F32) */
  char format[16];     /* short upper-case format name for messages: "PNG", "JPEG", "EXR"... */
} hfc_oiio_spec;

/* Opens path for reading. `label` names the file in messages (usually path itself). *out is
 * owned by the caller: hfc_oiio_input_close. Fails with HFC_EFORMAT when OIIO cannot parse the
 * header ("<label>: truncated or corrupt PNG file (<reason>)", or "not a readable image"). */
int hfc_oiio_input_open(const char *path, const char *label, hfc_oiio_input **out,
                        hfc_oiio_spec *spec);

/* Like hfc_oiio_input_open for an encoded image held in memory (borrowed; it must stay valid
 * until hfc_oiio_input_close). `name` only picks the reader by its extension ("mem.jpg"). */
int hfc_oiio_input_open_mem(const void *data, size_t n, const char *name, const char *label,
                            hfc_oiio_input **out, hfc_oiio_spec *spec);

/* Reads the first `channels` channels of subimage 0 as `type` into data (rows `row_stride`
 * bytes apart, pixels tightly packed). Any decoder error or warning (a truncated JPEG
 * "succeeds" with a warning in libjpeg) fails with HFC_EFORMAT. */
int hfc_oiio_input_read(hfc_oiio_input *in, int channels, hfc_pixel_type type, void *data,
                        size_t row_stride);

void hfc_oiio_input_close(hfc_oiio_input *in);

typedef struct hfc_oiio_write_desc {
  int width, height;
  int channels;        /* channels to store */
  hfc_pixel_type type; /* type of the samples in data, also the type stored */
  const void *data;    /* borrowed; first sample of the top-left pixel */
  size_t pixel_stride; /* bytes between pixels (may skip trailing channels, e.g. alpha) */
  size_t row_stride;   /* bytes between rows */
  int jpeg_quality;    /* 1..100 */
  int png_compression; /* 0..9 */
} hfc_oiio_write_desc;

/* Writes the image to file_path, choosing the format from the extension of format_path (the
 * final destination: the temp file may carry a different suffix). Messages name label. */
int hfc_oiio_write(const char *format_path, const char *file_path, const char *label,
                   const hfc_oiio_write_desc *d);

#ifdef __cplusplus
}
#endif

#endif
