/* libFuzzer target for the COLMAP text parsers (io/hfc_colmap.h, hfc_colmap_parse).
 *
 * Input: cameras.txt, images.txt and points3D.txt concatenated with a line "@@@" between them
 * (missing parts are empty), so that the cross-file checks are exercised too. Besides not
 * crashing, a model that parses must serialise and parse back to the same bytes, as text and
 * as binary. Seeds: tests/fuzz/corpus/colmap_text/. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_colmap.h"

static const char SEP[] = "\n@@@\n";

/* Serialises m (all three files) as type, parses that into a new model and checks that it
 * serialises to the same bytes again. */
static void round_trip(const hfc_colmap_model *m, hfc_colmap_type type) {
  hfc_colmap_model *b;
  if (hfc_colmap_model_create(&b) < 0) return;
  for (int f = 0; f < 3; f++) {
    char *s1, *s2;
    size_t n1, n2;
    if (hfc_colmap_serialize(m, (hfc_colmap_file)f, type, &s1, &n1) < 0) abort();
    if (hfc_colmap_parse(b, (hfc_colmap_file)f, type, s1, n1, "round trip") < 0) {
      fprintf(stderr, "re-parse failed: %s\n", hfc_error_message());
      abort();
    }
    if (hfc_colmap_serialize(b, (hfc_colmap_file)f, type, &s2, &n2) < 0) abort();
    if (n1 != n2 || memcmp(s1, s2, n1) != 0) {
      fprintf(stderr, "file %d changed in a round trip\n", f);
      abort();
    }
    free(s1);
    free(s2);
  }
  hfc_colmap_model_free(b);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const char *part[3] = {"", "", ""};
  size_t len[3] = {0, 0, 0};
  const char *p = (const char *)data;
  size_t left = size;
  for (int i = 0; i < 3; i++) {
    const char *sep = i < 2 ? memmem(p, left, SEP, sizeof SEP - 1) : NULL;
    part[i] = p;
    len[i] = sep ? (size_t)(sep - p) + 1 : left; /* keep the '\n' that ends the part */
    if (!sep) break;
    left -= (size_t)(sep - p) + sizeof SEP - 1;
    p = sep + sizeof SEP - 1;
  }
  hfc_colmap_model *m;
  if (hfc_colmap_model_create(&m) < 0) return 0;
  static const char *const labels[3] = {"cameras.txt", "images.txt", "points3D.txt"};
  int ok = 1;
  for (int f = 0; f < 3 && ok; f++)
    ok = hfc_colmap_parse(m, (hfc_colmap_file)f, HFC_COLMAP_TEXT, part[f], len[f], labels[f]) >= 0;
  /* A message was recorded for every failure. */
  if (!ok && !hfc_error_message()[0]) abort();
  if (ok) {
    if (hfc_colmap_model_check(m, "fuzz") < 0) abort(); /* parsing and checking agree */
    round_trip(m, HFC_COLMAP_TEXT);
    round_trip(m, HFC_COLMAP_BINARY);
  }
  hfc_colmap_model_free(m);
  hfc_error_clear();
  return 0;
}
