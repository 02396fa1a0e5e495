#include "core/hfc_alloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"

int hfc_size_mul(size_t a, size_t b, size_t *out) {
  if (b != 0 && a > SIZE_MAX / b) {
    hfc_error_set(HFC_ENOMEM, "allocation size overflows (%zu x %zu)", a, b);
    return -1;
  }
  *out = a * b;
  return 0;
}

static int checked_bytes(size_t n, size_t size, size_t *bytes) {
  if (hfc_size_mul(n, size, bytes) < 0) return -1;
  if (*bytes > HFC_ALLOC_LIMIT) {
    hfc_error_set(HFC_ENOMEM, "refusing to allocate %zu bytes (limit %zu)", *bytes,
                  (size_t)HFC_ALLOC_LIMIT);
    return -1;
  }
  if (*bytes == 0) *bytes = 1;
  return 0;
}

void *hfc_malloc_array(size_t n, size_t size) {
  size_t bytes;
  if (checked_bytes(n, size, &bytes) < 0) return NULL;
  void *p = malloc(bytes);
  if (!p) hfc_error_set(HFC_ENOMEM, "out of memory (%zu bytes)", bytes);
  return p;
}

void *hfc_calloc_array(size_t n, size_t size) {
  size_t bytes;
  if (checked_bytes(n, size, &bytes) < 0) return NULL;
  void *p = calloc(1, bytes);
  if (!p) hfc_error_set(HFC_ENOMEM, "out of memory (%zu bytes)", bytes);
  return p;
}

void *hfc_realloc_array(void *p, size_t n, size_t size) {
  size_t bytes;
  if (checked_bytes(n, size, &bytes) < 0) return NULL;
  void *q = realloc(p, bytes);
  if (!q) hfc_error_set(HFC_ENOMEM, "out of memory (%zu bytes)", bytes);
  return q;
}

char *hfc_strdup(const char *s) {
  if (!s) return NULL;
  size_t n = strlen(s) + 1;
  char *d = hfc_malloc_array(n, 1);
  if (d) memcpy(d, s, n);
  return d;
}
