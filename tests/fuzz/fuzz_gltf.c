/* libFuzzer target for the glTF character reader: any input must either fail cleanly or give a
 * character that validates, encodes as a hifecap GLB, and reads back so exactly that encoding
 * it again gives the same bytes. External URIs are refused (base_dir NULL). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character.h"
#include "character/hfc_gltf.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_character *c;
  if (hfc_gltf_parse(data, size, "fuzz.glb", NULL, &c) < 0) return 0;
  if (hfc_character_validate(c, "fuzz.glb") < 0) abort();
  uint8_t *a = NULL, *b = NULL;
  size_t na, nb;
  hfc_character *r = NULL;
  if (hfc_gltf_encode_glb(c, "mem.glb", &a, &na) < 0) {
    /* Only a singular rest transform or > 65535 joints may refuse to encode. */
    hfc_character_free(c);
    return 0;
  }
  if (hfc_gltf_parse(a, na, "mem.glb", NULL, &r) < 0) abort();
  if (r->mesh->n_vertices != c->mesh->n_vertices || r->skeleton.n_joints != c->skeleton.n_joints ||
      memcmp(r->mesh->positions, c->mesh->positions, 3 * c->mesh->n_vertices * sizeof(float)) != 0)
    abort();
  if (hfc_gltf_encode_glb(r, "mem.glb", &b, &nb) < 0) abort();
  if (na != nb || memcmp(a, b, na) != 0) abort();
  free(a);
  free(b);
  hfc_character_free(r);
  hfc_character_free(c);
  return 0;
}
