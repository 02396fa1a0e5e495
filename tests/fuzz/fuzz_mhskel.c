/* libFuzzer target for the MakeHuman rig files: the first byte picks the parser (even: .mhskel,
 * odd: .mhw weights; 0x80 set: .target text), the rest is the file. Every accepted skeleton must be
 * topologically sorted with one root and finite joint positions; every accepted weight table must
 * have in-range vertices and finite, non-negative weights. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_makehuman.h"

#define NV 16

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 1) return 0;
  static float pos[3 * NV];
  for (int i = 0; i < 3 * NV; i++) pos[i] = (float)(i % 7) - 3.0f;
  const uint8_t *buf = data + 1;
  size_t n = size - 1;
  if (data[0] & 0x80) {
    size_t ne;
    uint32_t *v;
    float *d;
    if (hfc_makehuman_target_parse(buf, n, "fuzz.target", NV, &ne, &v, &d) < 0) return 0;
    for (size_t e = 0; e < ne; e++)
      if (v[e] >= NV || !isfinite(d[3 * e]) || !isfinite(d[3 * e + 1]) || !isfinite(d[3 * e + 2]))
        abort();
    free(v);
    free(d);
  } else if (data[0] & 1) {
    hfc_makehuman_weights *w;
    if (hfc_makehuman_weights_parse(buf, n, "fuzz.mhw", NV, &w) < 0) return 0;
    if (w->offsets[0] != 0) abort();
    for (size_t b = 0; b < w->n_bones; b++) {
      if (w->offsets[b + 1] < w->offsets[b] || w->names[b][0] == '\0') abort();
      for (uint32_t e = w->offsets[b]; e < w->offsets[b + 1]; e++)
        if (w->vertices[e] >= NV || !isfinite(w->weights[e]) || w->weights[e] < 0) abort();
    }
    hfc_makehuman_weights_free(w);
  } else {
    hfc_makehuman_skel *s;
    if (hfc_makehuman_skel_parse(buf, n, "fuzz.mhskel", pos, NV, &s) < 0) return 0;
    if (s->n_bones == 0 || s->parents[0] != -1) abort();
    for (size_t b = 0; b < s->n_bones; b++) {
      if (b > 0 && (s->parents[b] < 0 || (size_t)s->parents[b] >= b)) abort();
      for (int a = 0; a < 3; a++)
        if (!isfinite(s->heads[3 * b + a]) || !isfinite(s->tails[3 * b + a])) abort();
      if (s->ref_offsets[b + 1] <= s->ref_offsets[b]) abort(); /* at least the own name */
      if (hfc_makehuman_skel_find(s, s->names[b]) != (int32_t)b) abort();
    }
    hfc_makehuman_skel_free(s);
  }
  return 0;
}
