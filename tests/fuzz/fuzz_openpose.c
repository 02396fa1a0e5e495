/* libFuzzer target for the OpenPose JSON reader. Beyond "no crash, no sanitizer report", every
 * accepted input must survive format -> parse unchanged, bit for bit (the writer's contract). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/hfc_openpose.h"

static void same_or_die(const hfc_openpose_frame *a, const hfc_openpose_frame *b) {
  if (a->n_people != b->n_people) abort();
  for (int32_t i = 0; i < a->n_people; i++) {
    const hfc_openpose_person *p = &a->people[i], *q = &b->people[i];
    /* Absent parts are zero in both, so the whole struct compares. Padding: none (all 4-byte). */
    if (memcmp(p, q, sizeof *p) != 0) abort();
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_openpose_frame *f = NULL, *g = NULL;
  char *text = NULL;
  size_t n = 0;
  if (hfc_openpose_parse(data, size, "fuzz.json", &f) < 0) return 0;
  if (hfc_openpose_format(f, "fuzz.json", &text, &n) < 0) abort(); /* accepted => writable */
  if (hfc_openpose_parse(text, n, "fuzz.json", &g) < 0) abort();
  same_or_die(f, g);
  /* The cleaning steps keep a frame valid. */
  hfc_openpose_zero_below(f, 0.5f);
  if (hfc_openpose_keep_top(f, 1) < 0) abort();
  if (hfc_openpose_frame_check(f, "fuzz.json") < 0) abort();
  free(text);
  hfc_openpose_frame_free(f);
  hfc_openpose_frame_free(g);
  return 0;
}
