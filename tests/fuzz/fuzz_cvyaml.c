/* libFuzzer target for the OpenCV FileStorage YAML reader on its own (io/hfc_cvyaml.h; fuzz_camyaml
 * reaches it through hfc_camyaml). Every accepted document is queried with the accessors the
 * camera readers use, under keys taken from the input: a matrix read must report rows * cols <=
 * max_elems with finite elements, strings must be NUL-terminated. Run time must stay linear. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/hfc_cvyaml.h"

static void query(const hfc_cvyaml *y, const char *key) {
  (void)hfc_cvyaml_has(y, key);
  double m[16];
  int r = -1, c = -1;
  if (hfc_cvyaml_get_matrix(y, key, 16, m, &r, &c) == 0) {
    if (r < 1 || c < 1 || (int64_t)r * c > 16) abort();
    for (int k = 0; k < r * c; k++)
      if (!isfinite(m[k])) abort();
  }
  int64_t v;
  (void)hfc_cvyaml_get_int(y, key, &v);
  char **items;
  size_t n;
  if (hfc_cvyaml_get_strings(y, key, &items, &n) == 0) {
    for (size_t i = 0; i < n; i++)
      if (!items[i]) abort();
      else (void)strlen(items[i]);
    hfc_cvyaml_free_strings(items, n);
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 65536) return 0;
  hfc_cvyaml *y;
  if (hfc_cvyaml_parse((const char *)data, size, "fuzz.yml", &y) < 0) return 0;
  static const char *const fixed[] = {"names", "K_01", "dist_01", "R_01", "Rot_01", "T_01", "H_01", "W_01"};
  for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) query(y, fixed[i]);
  /* every "key:" at the start of a line of the input, as a key to query */
  const char *p = (const char *)data, *end = p + size;
  while (p < end) {
    const char *nl = memchr(p, '\n', (size_t)(end - p));
    const char *le = nl ? nl : end;
    const char *colon = memchr(p, ':', (size_t)(le - p));
    if (colon && colon > p && colon - p < 64) {
      char key[64];
      memcpy(key, p, (size_t)(colon - p));
      key[colon - p] = 0;
      query(y, key);
    }
    p = le + 1;
  }
  hfc_cvyaml_free(y);
  return 0;
}
