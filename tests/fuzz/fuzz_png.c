/* libFuzzer target for the in-memory PNG decoder (libpng with hifecap's error capture, reached
 * through hfc_image_decode_mem). Inputs are given the PNG signature (so that every run reaches
 * libpng rather than OpenImageIO's JPEG/TIFF/EXR readers), and an IHDR declaring more than
 * 1024x1024 pixels is skipped to keep runs small. An accepted image must have a positive size,
 * 1 to 4 channels, and a readable last row. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_image.h"
#include "io/hfc_image_io.h"

static const uint8_t SIG[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 65536) return 0;
  uint8_t *buf = malloc(size + 8);
  if (!buf) abort();
  memcpy(buf, SIG, 8);
  if (size) memcpy(buf + 8, data, size);
  size_t n = size + 8;
  /* IHDR: length(4) "IHDR"(4) width(4) height(4) right after the signature */
  if (n >= 24 && memcmp(buf + 12, "IHDR", 4) == 0) {
    uint32_t w =
        (uint32_t)buf[16] << 24 | (uint32_t)buf[17] << 16 | (uint32_t)buf[18] << 8 | buf[19];
    uint32_t h =
        (uint32_t)buf[20] << 24 | (uint32_t)buf[21] << 16 | (uint32_t)buf[22] << 8 | buf[23];
    if ((uint64_t)w * h > 1024 * 1024) {
      free(buf);
      return 0;
    }
  }
  hfc_image *img;
  if (hfc_image_decode_mem("fuzz.png", buf, n, &img) == 0) {
    if (img->width < 1 || img->height < 1 || img->channels < 1 || img->channels > 4) abort();
    const uint8_t *last = (const uint8_t *)hfc_image_row(img, img->height - 1);
    volatile uint8_t sink = last[0];
    (void)sink;
    hfc_image_free(img);
  }
  free(buf);
  return 0;
}
