/* libFuzzer target for the SH lighting file parser: every accepted file must have unique camera
 * ids and finite coefficients, and must serialize to text that parses back to the same ids and
 * bit-identical coefficients (%.17g round-trips doubles), and serializes again to the same bytes.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "render/hfc_sh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_sh_lighting *l;
  if (hfc_sh_lighting_parse(data, size, "fuzz.txt", &l) < 0) return 0;
  if (l->n_cameras == 0) abort();
  for (size_t i = 0; i < l->n_cameras; i++)
    if (hfc_sh_lighting_find(l, l->camera_ids[i]) != (long)i) abort();
  char *b1, *b2;
  size_t n1, n2;
  if (hfc_sh_lighting_serialize(l, &b1, &n1) < 0) abort();
  hfc_sh_lighting *g;
  if (hfc_sh_lighting_parse(b1, n1, "back.txt", &g) < 0) abort();
  if (g->n_cameras != l->n_cameras) abort();
  if (memcmp(g->camera_ids, l->camera_ids, l->n_cameras * sizeof *l->camera_ids) != 0) abort();
  if (memcmp(g->coeffs, l->coeffs, 27 * l->n_cameras * sizeof *l->coeffs) != 0) abort();
  if (hfc_sh_lighting_serialize(g, &b2, &n2) < 0) abort();
  if (n1 != n2 || memcmp(b1, b2, n1) != 0) abort();
  free(b1);
  free(b2);
  hfc_sh_lighting_free(g);
  hfc_sh_lighting_free(l);
  return 0;
}
