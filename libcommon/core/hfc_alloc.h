/* Checked allocation. Every array allocation goes through these, so that a count read from a
 * hostile file ("element vertex 4000000000") becomes an error message, not an overflow.
 * All return NULL after recording HFC_ENOMEM; the caller owns the result and frees it with free().
 */
#ifndef HFC_ALLOC_H
#define HFC_ALLOC_H

#include <stddef.h>

/* n * size bytes, uninitialised. n == 0 returns a valid 1-byte block, never NULL on success. */
void *hfc_malloc_array(size_t n, size_t size);
/* n * size bytes, zeroed. */
void *hfc_calloc_array(size_t n, size_t size);
/* Resizes p (which may be NULL) to n * size bytes. On failure p is left valid and untouched. */
void *hfc_realloc_array(void *p, size_t n, size_t size);
/* Copy of s; NULL s gives NULL without an error. */
char *hfc_strdup(const char *s);
/* a * b, or returns -1 (and sets HFC_ENOMEM) when it overflows SIZE_MAX. */
int hfc_size_mul(size_t a, size_t b, size_t *out);

/* Largest single allocation we accept (bytes); guards against absurd sizes from files. */
#define HFC_ALLOC_LIMIT ((size_t)1 << 36)

#define HFC_NEW_ARRAY(ptr, n) ((ptr) = hfc_malloc_array((n), sizeof *(ptr)))
#define HFC_NEW_ZEROED(ptr, n) ((ptr) = hfc_calloc_array((n), sizeof *(ptr)))

#endif
