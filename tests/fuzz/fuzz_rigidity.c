/* libFuzzer target for the rigidity table and label files (rig/hfc_rigidity.h). The first byte
 * picks the parser: even, a table file applied to the built-in table (every entry afterwards
 * has a unique, non-empty, NUL-terminated label and a finite weight >= 0, and looks up to
 * itself); odd, a label file for (byte 1) vertices (every s_i finite and >= 0). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "rig/hfc_rigidity.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 2) return 0;
  hfc_rigidity_table *t;
  if (hfc_rigidity_table_default(&t) < 0) abort();
  if (data[0] & 1) {
    size_t nv = data[1];
    float *s = malloc(nv ? nv * sizeof *s : 1);
    if (!s) abort();
    if (hfc_rigidity_labels_parse(t, data + 2, size - 2, "labels.txt", nv, s) == 0)
      for (size_t i = 0; i < nv; i++)
        if (!(isfinite(s[i]) && s[i] >= 0)) abort();
    free(s);
  } else if (hfc_rigidity_table_parse(t, data + 1, size - 1, "table.txt") == 0) {
    for (size_t i = 0; i < t->n_entries; i++) {
      const hfc_rigidity_entry *e = &t->entries[i];
      size_t len = strnlen(e->label, HFC_RIGIDITY_LABEL_MAX);
      if (len == 0 || len == HFC_RIGIDITY_LABEL_MAX) abort();
      if (!(isfinite(e->weight) && e->weight >= 0)) abort();
      for (size_t j = 0; j < i; j++)
        if (!strcmp(t->entries[j].label, e->label)) abort();
      float w;
      if (hfc_rigidity_table_lookup(t, e->label, &w) < 0 || w != e->weight) abort();
    }
  }
  hfc_rigidity_table_free(t);
  return 0;
}
