/* libFuzzer target for the safetensors reader: any input must either fail cleanly or give a file
 * whose tensors lie inside the buffer, and that re-serializes to bytes which parse back to the
 * same tensors, and serialize again to the same bytes (the writer is canonical). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/hfc_safetensors.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_safetensors_file *f;
  if (hfc_safetensors_parse(data, size, "fuzz.safetensors", &f) < 0) return 0;
  size_t n = hfc_safetensors_count(f), nm = hfc_safetensors_meta_count(f);
  hfc_st_entry *e = malloc((n ? n : 1) * sizeof *e);
  hfc_st_meta *m = malloc((nm ? nm : 1) * sizeof *m);
  if (!e || !m) abort();
  for (size_t i = 0; i < n; i++) {
    e[i] = *hfc_safetensors_at(f, i);
    if (hfc_safetensors_find(f, e[i].name) != hfc_safetensors_at(f, i)) abort();
    if (hfc_safetensors_numel(e[i].shape, e[i].n_dims) < 0) abort();
  }
  for (size_t i = 0; i < nm; i++) m[i] = *hfc_safetensors_meta_at(f, i);
  uint8_t *b1, *b2;
  size_t n1, n2;
  if (hfc_safetensors_serialize(e, n, m, nm, "a", &b1, &n1) < 0) abort();
  hfc_safetensors_file *g;
  if (hfc_safetensors_parse(b1, n1, "b", &g) < 0) abort();
  if (hfc_safetensors_count(g) != n || hfc_safetensors_meta_count(g) != nm) abort();
  for (size_t i = 0; i < n; i++) {
    const hfc_st_entry *a = &e[i], *b = hfc_safetensors_find(g, a->name);
    if (!b || b->dtype != a->dtype || b->n_dims != a->n_dims) abort();
    size_t nb = (size_t)hfc_safetensors_numel(a->shape, a->n_dims) * hfc_safetensors_dtype_size(a->dtype);
    if (nb && memcmp(a->data, b->data, nb) != 0) abort();
  }
  for (size_t i = 0; i < n; i++) e[i] = *hfc_safetensors_at(g, i);
  for (size_t i = 0; i < nm; i++) m[i] = *hfc_safetensors_meta_at(g, i);
  if (hfc_safetensors_serialize(e, n, m, nm, "c", &b2, &n2) < 0) abort();
  if (n1 != n2 || memcmp(b1, b2, n1) != 0) abort();
  free(b1);
  free(b2);
  free(e);
  free(m);
  hfc_safetensors_free(g);
  hfc_safetensors_free(f);
  return 0;
}
