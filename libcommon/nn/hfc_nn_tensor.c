/* Tensors, the activation arena and the nn allocation counter. */
#include "nn/hfc_nn_tensor.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

static unsigned long long g_alloc_count;

void *hfc__nn_malloc(size_t n, size_t size) {
#pragma omp atomic
  g_alloc_count++;
  return hfc_malloc_array(n, size);
}

void *hfc__nn_calloc(size_t n, size_t size) {
#pragma omp atomic
  g_alloc_count++;
  return hfc_calloc_array(n, size);
}

unsigned long long hfc_nn_alloc_count(void) {
  unsigned long long v;
#pragma omp atomic read
  v = g_alloc_count;
  return v;
}

int hfc_nn_tensor_set_shape(hfc_nn_tensor *t, int ndim, const int *shape) {
  HFC_RETURN_ERROR_IF(ndim < 1 || ndim > HFC_NN_MAX_DIMS, HFC_EINVAL,
                      "tensor: %d dimensions (1..%d allowed)", ndim, HFC_NN_MAX_DIMS);
  size_t n = 1;
  for (int i = 0; i < ndim; i++) {
    HFC_RETURN_ERROR_IF(shape[i] < 1, HFC_EINVAL, "tensor: dimension %d has size %d", i, shape[i]);
    if (hfc_size_mul(n, (size_t)shape[i], &n) < 0) return HFC_ENOMEM;
  }
  t->ndim = ndim;
  for (int i = 0; i < HFC_NN_MAX_DIMS; i++) t->shape[i] = i < ndim ? shape[i] : 1;
  t->numel = n;
  return HFC_OK;
}

int hfc_nn_tensor_alloc(hfc_nn_tensor *t, int ndim, const int *shape) {
  memset(t, 0, sizeof *t);
  HFC_FORWARD_IF_ERROR(hfc_nn_tensor_set_shape(t, ndim, shape));
  t->data = hfc__nn_calloc(t->numel, sizeof(float));
  if (!t->data) return HFC_ENOMEM;
  t->owned = 1;
  return HFC_OK;
}

int hfc_nn_tensor_view(hfc_nn_tensor *t, float *data, int ndim, const int *shape) {
  memset(t, 0, sizeof *t);
  HFC_FORWARD_IF_ERROR(hfc_nn_tensor_set_shape(t, ndim, shape));
  t->data = data;
  return HFC_OK;
}

void hfc_nn_tensor_free(hfc_nn_tensor *t) {
  if (!t) return;
  if (t->owned) free(t->data);
  memset(t, 0, sizeof *t);
}

int hfc_nn_tensor_same_shape(const hfc_nn_tensor *a, const hfc_nn_tensor *b) {
  if (a->ndim != b->ndim) return 0;
  for (int i = 0; i < a->ndim; i++)
    if (a->shape[i] != b->shape[i]) return 0;
  return 1;
}

/* ---- arena ---- */

#define ARENA_ALIGN 64

typedef struct arena_block {
  unsigned char *base; /* malloc'd (unaligned) */
  unsigned char *mem;  /* aligned start */
  size_t cap, used;
} arena_block;

struct hfc_nn_arena {
  arena_block *blocks;
  int n_blocks, cap_blocks;
  int cur;
  size_t used_total, high_water, reserved;
};

static int arena_add_block(hfc_nn_arena *a, size_t cap) {
  if (a->n_blocks == a->cap_blocks) {
    int nc = a->cap_blocks ? 2 * a->cap_blocks : 4;
    arena_block *nb = hfc_realloc_array(a->blocks, (size_t)nc, sizeof *nb);
    if (!nb) return HFC_ENOMEM;
#pragma omp atomic
    g_alloc_count++;
    a->blocks = nb;
    a->cap_blocks = nc;
  }
  unsigned char *base = hfc__nn_malloc(cap + ARENA_ALIGN, 1);
  if (!base) return HFC_ENOMEM;
  arena_block *b = &a->blocks[a->n_blocks++];
  b->base = base;
  b->mem = (unsigned char *)(((uintptr_t)base + ARENA_ALIGN - 1) & ~(uintptr_t)(ARENA_ALIGN - 1));
  b->cap = cap;
  b->used = 0;
  a->reserved += cap;
  return HFC_OK;
}

int hfc_nn_arena_create(size_t initial_bytes, hfc_nn_arena **out) {
  *out = NULL;
  hfc_nn_arena *a = hfc__nn_calloc(1, sizeof *a);
  if (!a) return HFC_ENOMEM;
  if (initial_bytes > 0 && arena_add_block(a, initial_bytes) < 0) {
    hfc_nn_arena_free(a);
    return HFC_ENOMEM;
  }
  *out = a;
  return HFC_OK;
}

void hfc_nn_arena_free(hfc_nn_arena *a) {
  if (!a) return;
  for (int i = 0; i < a->n_blocks; i++) free(a->blocks[i].base);
  free(a->blocks);
  free(a);
}

int hfc_nn_arena_reset(hfc_nn_arena *a) {
  if (a->n_blocks > 1) {
    /* Merge: one block as large as everything reserved, so the same sequence fits next time. */
    size_t total = a->reserved;
    for (int i = 0; i < a->n_blocks; i++) free(a->blocks[i].base);
    a->n_blocks = 0;
    a->reserved = 0;
    HFC_FORWARD_IF_ERROR(arena_add_block(a, total));
  }
  for (int i = 0; i < a->n_blocks; i++) a->blocks[i].used = 0;
  a->cur = 0;
  a->used_total = 0;
  return HFC_OK;
}

float *hfc_nn_arena_floats(hfc_nn_arena *a, size_t n) {
  size_t bytes;
  if (hfc_size_mul(n ? n : 1, sizeof(float), &bytes) < 0) return NULL;
  if (bytes > HFC_ALLOC_LIMIT) {
    hfc_error_set(HFC_ENOMEM, "arena: refusing %zu bytes", bytes);
    return NULL;
  }
  bytes = (bytes + ARENA_ALIGN - 1) & ~(size_t)(ARENA_ALIGN - 1);
  while (a->cur < a->n_blocks && a->blocks[a->cur].cap - a->blocks[a->cur].used < bytes) a->cur++;
  if (a->cur == a->n_blocks) {
    size_t cap = a->reserved > bytes ? a->reserved : bytes;
    if (cap < ((size_t)1 << 20)) cap = (size_t)1 << 20;
    if (arena_add_block(a, cap) < 0) return NULL;
    a->cur = a->n_blocks - 1;
  }
  arena_block *b = &a->blocks[a->cur];
  float *p = (float *)(void *)(b->mem + b->used);
  b->used += bytes;
  a->used_total += bytes;
  if (a->used_total > a->high_water) a->high_water = a->used_total;
  memset(p, 0, bytes);
  return p;
}

size_t hfc_nn_arena_used(const hfc_nn_arena *a) { return a->used_total; }
size_t hfc_nn_arena_high_water(const hfc_nn_arena *a) { return a->high_water; }
size_t hfc_nn_arena_reserved(const hfc_nn_arena *a) { return a->reserved; }
