/* libFuzzer target for the COLMAP binary parsers (io/hfc_colmap.h, hfc_colmap_parse).
 *
 * Input: two little-endian uint32 lengths (of cameras.bin and images.bin), then the bytes of
 * cameras.bin, images.bin and points3D.bin (the rest). A model that parses must serialise and
 * parse back to the same bytes. Seeds: tests/fuzz/corpus/colmap_binary/. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_colmap.h"

static uint32_t le32(const uint8_t *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 8) return 0;
  size_t n0 = le32(data), n1 = le32(data + 4), rest = size - 8;
  if (n0 > rest) n0 = rest;
  if (n1 > rest - n0) n1 = rest - n0;
  const uint8_t *part[3] = {data + 8, data + 8 + n0, data + 8 + n0 + n1};
  size_t len[3] = {n0, n1, rest - n0 - n1};
  static const char *const labels[3] = {"cameras.bin", "images.bin", "points3D.bin"};
  hfc_colmap_model *m;
  if (hfc_colmap_model_create(&m) < 0) return 0;
  int ok = 1;
  for (int f = 0; f < 3 && ok; f++)
    ok =
        hfc_colmap_parse(m, (hfc_colmap_file)f, HFC_COLMAP_BINARY, part[f], len[f], labels[f]) >= 0;
  if (!ok && !hfc_error_message()[0]) abort();
  if (ok) {
    hfc_colmap_model *b;
    if (hfc_colmap_model_check(m, "fuzz") < 0 || hfc_colmap_model_create(&b) < 0) abort();
    for (int f = 0; f < 3; f++) {
      char *s;
      size_t n;
      if (hfc_colmap_serialize(m, (hfc_colmap_file)f, HFC_COLMAP_BINARY, &s, &n) < 0) abort();
      /* Our serialisation of what we read is the input itself: the format has no slack. */
      if (n != len[f] || memcmp(s, part[f], n) != 0) {
        fprintf(stderr, "%s: serialised bytes differ from the input\n", labels[f]);
        abort();
      }
      if (hfc_colmap_parse(b, (hfc_colmap_file)f, HFC_COLMAP_BINARY, s, n, "again") < 0) abort();
      free(s);
    }
    hfc_colmap_model_free(b);
  }
  hfc_colmap_model_free(m);
  hfc_error_clear();
  return 0;
}
