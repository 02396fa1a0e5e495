/* float32 NCHW tensors with explicit ownership, and the arena that holds a network's activations.
 *
 * A tensor is plain data: `data` points at numel floats, contiguous, row-major over shape[0..ndim).
 * For images shape is {n, c, h, w}; a linear layer's output is {n, features}. A tensor either owns
 * its data (owned = 1: hfc_nn_tensor_alloc, released by hfc_nn_tensor_free) or is a view (owned =
 * 0: the data belongs to someone else, an arena or a caller's buffer, and hfc_nn_tensor_free only
 * forgets it).
 *
 * Allocation accounting: every allocation the nn module makes (tensors, arena blocks, layer state,
 * convolution plans) goes through hfc__nn_malloc, which counts it. hfc_nn_alloc_count() exposes
 * the counter so tests can assert that a training step after the first allocates nothing. */
#ifndef HFC_NN_TENSOR_H
#define HFC_NN_TENSOR_H

#include <stddef.h>

#define HFC_NN_MAX_DIMS 4

typedef struct hfc_nn_tensor {
  float *data;                /* owned when owned != 0, else borrowed; NULL for a shape only */
  int ndim;                   /* 1..HFC_NN_MAX_DIMS */
  int shape[HFC_NN_MAX_DIMS]; /* shape[0] is the batch for activations */
  size_t numel;               /* product of shape[0..ndim) */
  int owned;
} hfc_nn_tensor;

/* Sets ndim/shape/numel (data untouched). HFC_EINVAL for ndim outside 1..4 or a size < 1. */
int hfc_nn_tensor_set_shape(hfc_nn_tensor *t, int ndim, const int *shape);
/* An owned, zeroed tensor; release with hfc_nn_tensor_free. */
int hfc_nn_tensor_alloc(hfc_nn_tensor *t, int ndim, const int *shape);
/* A view of data (borrowed; must hold numel floats and outlive the view). */
int hfc_nn_tensor_view(hfc_nn_tensor *t, float *data, int ndim, const int *shape);
/* Frees owned data; clears the struct either way. NULL is a no-op. */
void hfc_nn_tensor_free(hfc_nn_tensor *t);
/* 1 when both have the same ndim and shape. */
int hfc_nn_tensor_same_shape(const hfc_nn_tensor *a, const hfc_nn_tensor *b);

/* Bump allocator for activations and workspaces. Memory comes in blocks; reset() makes all of it
 * reusable (and merges the blocks into one, so a second pass over the same sizes fits in a
 * single block and allocates nothing). Pointers are 64-byte aligned and zeroed on allocation. */
typedef struct hfc_nn_arena hfc_nn_arena;
/* *out owned by the caller: hfc_nn_arena_free. initial_bytes may be 0. */
int hfc_nn_arena_create(size_t initial_bytes, hfc_nn_arena **out);
void hfc_nn_arena_free(hfc_nn_arena *a); /* NULL is a no-op */
/* Invalidates every pointer handed out since the last reset. */
int hfc_nn_arena_reset(hfc_nn_arena *a);
/* n floats, zeroed, valid until the next reset/free; NULL after recording HFC_ENOMEM. */
float *hfc_nn_arena_floats(hfc_nn_arena *a, size_t n);
/* Bytes in use now, the most ever in use at once, and bytes reserved from the system. */
size_t hfc_nn_arena_used(const hfc_nn_arena *a);
size_t hfc_nn_arena_high_water(const hfc_nn_arena *a);
size_t hfc_nn_arena_reserved(const hfc_nn_arena *a);

/* Number of allocations the nn module has made in this process (monotonic, all threads). */
unsigned long long hfc_nn_alloc_count(void);

/* Internal: OpenMP loops over fewer elements than this run on one thread, because fork/join and
 * spin-waiting cost more than the work (badly so on a loaded machine). */
#define HFC__NN_PAR_MIN 32768L

/* Internal: counted versions of hfc_malloc_array / hfc_calloc_array (free with free()). */
void *hfc__nn_malloc(size_t n, size_t size);
void *hfc__nn_calloc(size_t n, size_t size);

#endif
