/* safetensors files (Hugging Face's tensor container), read and written per the published layout:
 *
 *   [8 bytes]  N, little-endian u64: length of the header
 *   [N bytes]  UTF-8 JSON object {"name": {"dtype": "F32", "shape": [2, 3],
 *              "data_offsets": [begin, end]}, ..., "__metadata__": {"key": "value"}} (optional
 *              metadata, string values only), padded with spaces to a multiple of 8 on write
 *   [rest]     the byte buffer: tensors in C order, little-endian; offsets are relative to the
 *              start of the buffer; the tensors are contiguous, do not overlap and cover the
 *              buffer exactly (the first begins at 0, the last ends at the end of the file).
 *
 * The writer matches the reference implementation (safetensors/src/tensor.rs `prepare`): tensors
 * sorted by dtype alignment, largest first (the dtype enum order below, descending), then by
 * name (bytewise); compact JSON with "__metadata__" first (its keys sorted, where the reference
 * leaves a hash order); each tensor as {"dtype":..,"shape":[..],"data_offsets":[b,e]}; header
 * padded with spaces to a multiple of 8 so that every tensor in the buffer stays aligned.
 * The reader accepts any key order and any tensor order, checks every rule above and rejects
 * a file that breaks one with one message naming the file and the tensor.
 * This host must be little-endian (checked at compile time). */
#ifndef HFC_SAFETENSORS_H
#define HFC_SAFETENSORS_H

#include <stddef.h>
#include <stdint.h>

/* In the reference's alignment order (its `Dtype` enum), which the writer's sort relies on. */
typedef enum hfc_st_dtype {
  HFC_ST_BOOL,
  HFC_ST_U8,
  HFC_ST_I8,
  HFC_ST_F8_E5M2,
  HFC_ST_F8_E4M3,
  HFC_ST_I16,
  HFC_ST_U16,
  HFC_ST_F16,
  HFC_ST_BF16,
  HFC_ST_I32,
  HFC_ST_U32,
  HFC_ST_F32,
  HFC_ST_F64,
  HFC_ST_I64,
  HFC_ST_U64,
  HFC_ST_N_DTYPES
} hfc_st_dtype;

/* Most dimensions of one tensor; more is refused on read (real models use at most 5). */
#define HFC_ST_MAX_DIMS 8
/* Largest header we read, as the reference (100 MB). */
#define HFC_ST_MAX_HEADER 100000000u

/* One tensor. For writing, everything is borrowed from the caller for the duration of the call;
 * data holds prod(shape) * hfc_safetensors_dtype_size(dtype) bytes, little-endian, C order.
 * n_dims == 0 is a scalar (one element). From a read file, name and data are borrowed from the
 * hfc_safetensors_file and valid until hfc_safetensors_free; data is 8-byte aligned when the
 * file's writer kept the reference's ordering (ours and the reference do), otherwise it may be
 * unaligned: use hfc_safetensors_to_f32 / memcpy. */
typedef struct hfc_st_entry {
  const char *name;
  hfc_st_dtype dtype;
  int n_dims;
  int64_t shape[HFC_ST_MAX_DIMS];
  const void *data;
} hfc_st_entry;

/* One "__metadata__" pair; borrowed like hfc_st_entry. */
typedef struct hfc_st_meta {
  const char *key;
  const char *value;
} hfc_st_meta;

typedef struct hfc_safetensors_file hfc_safetensors_file; /* opaque, owns everything it returns */

/* Bytes per element (1, 2, 4 or 8); 0 for an invalid dtype. */
size_t hfc_safetensors_dtype_size(hfc_st_dtype dtype);
/* "F32", "BF16", ...; "?" for an invalid dtype. */
const char *hfc_safetensors_dtype_name(hfc_st_dtype dtype);
/* Element count of a shape, or -1 when a dimension is negative or the product overflows int64. */
int64_t hfc_safetensors_numel(const int64_t *shape, int n_dims);

/* The whole file image in memory: *buf (caller frees with free()) of *n bytes. Names must be
 * unique, non-empty, not "__metadata__"; metadata keys unique. Errors name `label`. */
int hfc_safetensors_serialize(const hfc_st_entry *entries, size_t n_entries, const hfc_st_meta *meta,
                              size_t n_meta, const char *label, uint8_t **buf, size_t *n);
/* Serializes and writes atomically (core/hfc_atomic.h): on failure `path` is left untouched. */
int hfc_safetensors_write(const char *path, const hfc_st_entry *entries, size_t n_entries,
                          const hfc_st_meta *meta, size_t n_meta);

/* Parses a file image (copied; `data` may be freed afterwards). Errors name `label`.
 * *out is owned by the caller: hfc_safetensors_free. */
int hfc_safetensors_parse(const void *data, size_t n, const char *label, hfc_safetensors_file **out);
/* Reads and parses the file at path (files up to 64 GiB). */
int hfc_safetensors_read(const char *path, hfc_safetensors_file **out);
void hfc_safetensors_free(hfc_safetensors_file *f); /* NULL is a no-op */

/* Tensors in buffer order (ascending offsets). */
size_t hfc_safetensors_count(const hfc_safetensors_file *f);
/* Borrowed; NULL when idx >= count. */
const hfc_st_entry *hfc_safetensors_at(const hfc_safetensors_file *f, size_t idx);
/* Borrowed; NULL (no error recorded) when there is no tensor of that name. */
const hfc_st_entry *hfc_safetensors_find(const hfc_safetensors_file *f, const char *name);
/* Metadata pairs, sorted by key; borrowed. */
size_t hfc_safetensors_meta_count(const hfc_safetensors_file *f);
const hfc_st_meta *hfc_safetensors_meta_at(const hfc_safetensors_file *f, size_t idx);
/* Value of a metadata key (borrowed), or NULL. */
const char *hfc_safetensors_meta_get(const hfc_safetensors_file *f, const char *key);

/* Copies tensor `name` into dst as float32, converting F64/F16/BF16/integers. When shape is
 * non-NULL the tensor must have exactly that shape (HFC_EMISMATCH otherwise, naming the tensor
 * and both shapes); when NULL, dst must hold numel elements. HFC_ENOENT when absent. */
int hfc_safetensors_to_f32(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, float *dst);
/* The same into double / int64 (integers and floats; int64 from floats refused). */
int hfc_safetensors_to_f64(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, double *dst);
int hfc_safetensors_to_i64(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, int64_t *dst);

#endif
