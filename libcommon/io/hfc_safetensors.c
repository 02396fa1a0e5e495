/* safetensors reader and writer; the layout and the rules are in hfc_safetensors.h. */
#include "io/hfc_safetensors.h"

#include <cjson/cJSON.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "hfc_safetensors.c assumes a little-endian host"
#endif

struct hfc_safetensors_file {
  size_t n_entries;
  hfc_st_entry *entries; /* buffer order */
  size_t *by_name;       /* indices into entries, sorted by name */
  char **names;          /* owned copies */
  size_t n_meta;
  hfc_st_meta *meta; /* sorted by key; strings owned (meta_strings) */
  char **meta_strings;
  uint8_t *buffer; /* the data buffer, malloc-aligned */
  size_t buffer_len;
};

static const struct {
  const char *name;
  size_t size;
} k_dtypes[HFC_ST_N_DTYPES] = {
    [HFC_ST_BOOL] = {"BOOL", 1}, [HFC_ST_U8] = {"U8", 1},   [HFC_ST_I8] = {"I8", 1},
    [HFC_ST_F8_E5M2] = {"F8_E5M2", 1}, [HFC_ST_F8_E4M3] = {"F8_E4M3", 1},
    [HFC_ST_I16] = {"I16", 2},   [HFC_ST_U16] = {"U16", 2}, [HFC_ST_F16] = {"F16", 2},
    [HFC_ST_BF16] = {"BF16", 2}, [HFC_ST_I32] = {"I32", 4}, [HFC_ST_U32] = {"U32", 4},
    [HFC_ST_F32] = {"F32", 4},   [HFC_ST_F64] = {"F64", 8}, [HFC_ST_I64] = {"I64", 8},
    [HFC_ST_U64] = {"U64", 8},
};

size_t hfc_safetensors_dtype_size(hfc_st_dtype dtype) {
  return (unsigned)dtype < HFC_ST_N_DTYPES ? k_dtypes[dtype].size : 0;
}

const char *hfc_safetensors_dtype_name(hfc_st_dtype dtype) {
  return (unsigned)dtype < HFC_ST_N_DTYPES ? k_dtypes[dtype].name : "?";
}

static int dtype_parse(const char *s, hfc_st_dtype *out) {
  for (int i = 0; i < HFC_ST_N_DTYPES; i++)
    if (strcmp(s, k_dtypes[i].name) == 0) {
      *out = (hfc_st_dtype)i;
      return 0;
    }
  return -1;
}

int64_t hfc_safetensors_numel(const int64_t *shape, int n_dims) {
  int64_t n = 1;
  for (int d = 0; d < n_dims; d++) {
    if (shape[d] < 0) return -1;
    if (shape[d] != 0 && n > INT64_MAX / shape[d]) return -1;
    n *= shape[d];
  }
  return n;
}

/* Byte count of a tensor, or -1 on overflow / negative dimension. */
static int64_t entry_bytes(const int64_t *shape, int n_dims, hfc_st_dtype dtype) {
  int64_t n = hfc_safetensors_numel(shape, n_dims);
  int64_t sz = (int64_t)hfc_safetensors_dtype_size(dtype);
  if (n < 0 || sz == 0 || n > INT64_MAX / sz) return -1;
  return n * sz;
}

/* Strict UTF-8 (no overlongs, no surrogates, at most U+10FFFF), as Rust's str::from_utf8. */
static int utf8_valid(const uint8_t *s, size_t n) {
  size_t i = 0;
  while (i < n) {
    uint8_t c = s[i];
    if (c < 0x80) {
      i++;
      continue;
    }
    size_t len;
    uint32_t cp;
    if ((c & 0xE0) == 0xC0) {
      len = 2;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4;
      cp = c & 0x07;
    } else {
      return 0;
    }
    if (n - i < len) return 0;
    for (size_t k = 1; k < len; k++) {
      if ((s[i + k] & 0xC0) != 0x80) return 0;
      cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
        cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
      return 0;
    i += len;
  }
  return 1;
}

/* ---------------------------------------------------------------- writing */

typedef struct {
  char *p;
  size_t n, cap;
} sbuf;

static int sb_put(sbuf *b, const char *s, size_t n) {
  if (b->n + n + 1 > b->cap) {
    size_t cap = b->cap ? b->cap : 256;
    while (cap < b->n + n + 1) cap *= 2;
    char *q = hfc_realloc_array(b->p, cap, 1);
    if (!q) return HFC_ENOMEM;
    b->p = q;
    b->cap = cap;
  }
  memcpy(b->p + b->n, s, n);
  b->n += n;
  b->p[b->n] = 0;
  return 0;
}

static int sb_str(sbuf *b, const char *s) { return sb_put(b, s, strlen(s)); }

/* JSON string with serde_json's escapes. */
static int sb_json_string(sbuf *b, const char *s) {
  HFC_FORWARD_IF_ERROR(sb_put(b, "\"", 1));
  for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
    char esc[8];
    const char *e = NULL;
    switch (*c) {
      case '"': e = "\\\""; break;
      case '\\': e = "\\\\"; break;
      case '\n': e = "\\n"; break;
      case '\r': e = "\\r"; break;
      case '\t': e = "\\t"; break;
      case '\b': e = "\\b"; break;
      case '\f': e = "\\f"; break;
      default:
        if (*c < 0x20) {
          snprintf(esc, sizeof esc, "\\u%04x", *c);
          e = esc;
        }
    }
    if (e)
      HFC_FORWARD_IF_ERROR(sb_str(b, e));
    else
      HFC_FORWARD_IF_ERROR(sb_put(b, (const char *)c, 1));
  }
  return sb_put(b, "\"", 1);
}

/* qsort takes no context in C11: the comparators read thread-local pointers set just before. */
static _Thread_local const hfc_st_entry *tl_entries;
static _Thread_local const hfc_st_meta *tl_meta;
static int cmp_write_order(const void *a, const void *b) {
  const hfc_st_entry *x = &tl_entries[*(const size_t *)a];
  const hfc_st_entry *y = &tl_entries[*(const size_t *)b];
  if (x->dtype != y->dtype) return x->dtype > y->dtype ? -1 : 1;
  return strcmp(x->name, y->name);
}
static int cmp_entry_name(const void *a, const void *b) {
  return strcmp(tl_entries[*(const size_t *)a].name, tl_entries[*(const size_t *)b].name);
}
static int cmp_meta_order(const void *a, const void *b) {
  return strcmp(tl_meta[*(const size_t *)a].key, tl_meta[*(const size_t *)b].key);
}

int hfc_safetensors_serialize(const hfc_st_entry *entries, size_t n_entries, const hfc_st_meta *meta,
                              size_t n_meta, const char *label, uint8_t **buf, size_t *n) {
  int rc = 0;
  size_t *order = NULL, *morder = NULL;
  sbuf h = {0};
  uint8_t *out = NULL;
  *buf = NULL;
  *n = 0;
  HFC_NEW_ARRAY(order, n_entries);
  HFC_NEW_ARRAY(morder, n_meta);
  if (!order || !morder) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
  for (size_t i = 0; i < n_entries; i++) {
    const hfc_st_entry *e = &entries[i];
    if (!e->name || !e->name[0] || strcmp(e->name, "__metadata__") == 0 ||
        !utf8_valid((const uint8_t *)e->name, strlen(e->name)))
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: tensor %zu has an empty, reserved or non-UTF-8 name",
                    label, i);
    if ((unsigned)e->dtype >= HFC_ST_N_DTYPES || e->n_dims < 0 || e->n_dims > HFC_ST_MAX_DIMS)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: tensor \"%s\": bad dtype or number of dimensions",
                    label, e->name);
    int64_t nb = entry_bytes(e->shape, e->n_dims, e->dtype);
    if (nb < 0)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: tensor \"%s\": negative or overflowing shape",
                    label, e->name);
    if (nb > 0 && !e->data)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: tensor \"%s\": no data", label, e->name);
    order[i] = i;
  }
  for (size_t i = 0; i < n_meta; i++) {
    if (!meta[i].key || !meta[i].value ||
        !utf8_valid((const uint8_t *)meta[i].key, strlen(meta[i].key)) ||
        !utf8_valid((const uint8_t *)meta[i].value, strlen(meta[i].value)))
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: metadata pair %zu is missing or not UTF-8", label, i);
    morder[i] = i;
  }
  /* Duplicates first (a name sort), then the reference's order. */
  tl_entries = entries;
  qsort(order, n_entries, sizeof *order, cmp_entry_name);
  for (size_t i = 1; i < n_entries; i++)
    if (strcmp(entries[order[i]].name, entries[order[i - 1]].name) == 0)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: tensor name \"%s\" appears twice", label,
                    entries[order[i]].name);
  qsort(order, n_entries, sizeof *order, cmp_write_order);
  tl_meta = meta;
  qsort(morder, n_meta, sizeof *morder, cmp_meta_order);
  for (size_t i = 1; i < n_meta; i++)
    if (strcmp(meta[morder[i]].key, meta[morder[i - 1]].key) == 0)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "%s: metadata key \"%s\" appears twice", label,
                    meta[morder[i]].key);

  HFC_CHECK_GOTO(rc, sb_str(&h, "{"), oom);
  if (n_meta) {
    HFC_CHECK_GOTO(rc, sb_str(&h, "\"__metadata__\":{"), oom);
    for (size_t i = 0; i < n_meta; i++) {
      if (i) HFC_CHECK_GOTO(rc, sb_str(&h, ","), oom);
      HFC_CHECK_GOTO(rc, sb_json_string(&h, meta[morder[i]].key), oom);
      HFC_CHECK_GOTO(rc, sb_str(&h, ":"), oom);
      HFC_CHECK_GOTO(rc, sb_json_string(&h, meta[morder[i]].value), oom);
    }
    HFC_CHECK_GOTO(rc, sb_str(&h, "}"), oom);
    if (n_entries) HFC_CHECK_GOTO(rc, sb_str(&h, ","), oom);
  }
  uint64_t offset = 0;
  for (size_t k = 0; k < n_entries; k++) {
    const hfc_st_entry *e = &entries[order[k]];
    char num[64];
    if (k) HFC_CHECK_GOTO(rc, sb_str(&h, ","), oom);
    HFC_CHECK_GOTO(rc, sb_json_string(&h, e->name), oom);
    HFC_CHECK_GOTO(rc, sb_str(&h, ":{\"dtype\":\""), oom);
    HFC_CHECK_GOTO(rc, sb_str(&h, k_dtypes[e->dtype].name), oom);
    HFC_CHECK_GOTO(rc, sb_str(&h, "\",\"shape\":["), oom);
    for (int d = 0; d < e->n_dims; d++) {
      snprintf(num, sizeof num, d ? ",%" PRId64 : "%" PRId64, e->shape[d]);
      HFC_CHECK_GOTO(rc, sb_str(&h, num), oom);
    }
    uint64_t nb = (uint64_t)entry_bytes(e->shape, e->n_dims, e->dtype);
    snprintf(num, sizeof num, "],\"data_offsets\":[%" PRIu64 ",%" PRIu64 "]}", offset, offset + nb);
    HFC_CHECK_GOTO(rc, sb_str(&h, num), oom);
    offset += nb;
  }
  HFC_CHECK_GOTO(rc, sb_str(&h, "}"), oom);
  while (h.n % 8) HFC_CHECK_GOTO(rc, sb_str(&h, " "), oom);

  size_t total = 8 + h.n;
  if (offset > HFC_ALLOC_LIMIT || total + offset < total)
    HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: %" PRIu64 " bytes of tensors is too much", label, offset);
  total += (size_t)offset;
  out = hfc_malloc_array(total, 1);
  if (!out) goto oom;
  uint64_t hl = h.n;
  memcpy(out, &hl, 8);
  memcpy(out + 8, h.p, h.n);
  size_t pos = 8 + h.n;
  for (size_t k = 0; k < n_entries; k++) {
    const hfc_st_entry *e = &entries[order[k]];
    size_t nb = (size_t)entry_bytes(e->shape, e->n_dims, e->dtype);
    if (nb) memcpy(out + pos, e->data, nb);
    pos += nb;
  }
  *buf = out;
  *n = total;
  out = NULL;
  goto out_;
oom:
  rc = hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
out_:
  free(out);
  free(h.p);
  free(order);
  free(morder);
  return rc;
}

int hfc_safetensors_write(const char *path, const hfc_st_entry *entries, size_t n_entries,
                          const hfc_st_meta *meta, size_t n_meta) {
  uint8_t *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_safetensors_serialize(entries, n_entries, meta, n_meta, path, &buf, &n));
  int rc = hfc_atomic_write_buffer(path, buf, n);
  free(buf);
  return rc;
}

/* ---------------------------------------------------------------- reading */

void hfc_safetensors_free(hfc_safetensors_file *f) {
  if (!f) return;
  if (f->names)
    for (size_t i = 0; i < f->n_entries; i++) free(f->names[i]);
  if (f->meta_strings)
    for (size_t i = 0; i < 2 * f->n_meta; i++) free(f->meta_strings[i]);
  free(f->names);
  free(f->meta_strings);
  free(f->entries);
  free(f->by_name);
  free(f->meta);
  free(f->buffer);
  free(f);
}

/* A JSON number that is a non-negative integer we can hold exactly (<= 2^53). */
static int json_uint(const cJSON *v, uint64_t *out) {
  if (!cJSON_IsNumber(v)) return -1;
  double d = v->valuedouble;
  if (!(d >= 0) || d > 9007199254740992.0 || d != floor(d)) return -1;
  *out = (uint64_t)d;
  return 0;
}

typedef struct {
  uint64_t begin, end;
  size_t idx;
} span;

static int cmp_span(const void *a, const void *b) {
  const span *x = a, *y = b;
  if (x->begin != y->begin) return x->begin < y->begin ? -1 : 1;
  if (x->end != y->end) return x->end < y->end ? -1 : 1;
  return 0;
}

static _Thread_local const hfc_safetensors_file *tl_file;
static int cmp_by_name(const void *a, const void *b) {
  return strcmp(tl_file->entries[*(const size_t *)a].name,
                tl_file->entries[*(const size_t *)b].name);
}
static int cmp_meta_key(const void *a, const void *b) {
  return strcmp(((const hfc_st_meta *)a)->key, ((const hfc_st_meta *)b)->key);
}

static int parse_tensor(const cJSON *t, const char *label, hfc_st_entry *e, span *sp) {
  const char *name = t->string;
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(t), HFC_EFORMAT, "%s: tensor \"%s\" is not a JSON object",
                      label, name);
  const cJSON *dt = cJSON_GetObjectItemCaseSensitive(t, "dtype");
  const cJSON *sh = cJSON_GetObjectItemCaseSensitive(t, "shape");
  const cJSON *of = cJSON_GetObjectItemCaseSensitive(t, "data_offsets");
  HFC_RETURN_ERROR_IF(!cJSON_IsString(dt), HFC_EFORMAT, "%s: tensor \"%s\" has no \"dtype\" string",
                      label, name);
  HFC_RETURN_ERROR_IF(dtype_parse(dt->valuestring, &e->dtype) < 0, HFC_EFORMAT,
                      "%s: tensor \"%s\" has unknown dtype \"%.32s\"", label, name, dt->valuestring);
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(sh), HFC_EFORMAT, "%s: tensor \"%s\" has no \"shape\" array",
                      label, name);
  int nd = cJSON_GetArraySize(sh);
  HFC_RETURN_ERROR_IF(nd > HFC_ST_MAX_DIMS, HFC_EFORMAT,
                      "%s: tensor \"%s\" has %d dimensions, more than %d", label, name, nd,
                      HFC_ST_MAX_DIMS);
  e->n_dims = nd;
  int d = 0;
  for (const cJSON *v = sh->child; v; v = v->next, d++) {
    uint64_t u;
    HFC_RETURN_ERROR_IF(json_uint(v, &u) < 0, HFC_EFORMAT,
                        "%s: tensor \"%s\": shape[%d] is not a non-negative integer below 2^53",
                        label, name, d);
    e->shape[d] = (int64_t)u;
  }
  int64_t nb = entry_bytes(e->shape, nd, e->dtype);
  HFC_RETURN_ERROR_IF(nb < 0, HFC_EFORMAT, "%s: tensor \"%s\": shape times dtype size overflows",
                      label, name);
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(of) || cJSON_GetArraySize(of) != 2, HFC_EFORMAT,
                      "%s: tensor \"%s\" has no \"data_offsets\" pair", label, name);
  HFC_RETURN_ERROR_IF(json_uint(of->child, &sp->begin) < 0 || json_uint(of->child->next, &sp->end) < 0,
                      HFC_EFORMAT, "%s: tensor \"%s\": data_offsets are not non-negative integers",
                      label, name);
  HFC_RETURN_ERROR_IF(sp->end < sp->begin, HFC_EFORMAT,
                      "%s: tensor \"%s\": data_offsets [%" PRIu64 ", %" PRIu64 "] end before they begin",
                      label, name, sp->begin, sp->end);
  HFC_RETURN_ERROR_IF(sp->end - sp->begin != (uint64_t)nb, HFC_EFORMAT,
                      "%s: tensor \"%s\": shape and dtype %s need %" PRId64
                      " bytes but data_offsets span %" PRIu64,
                      label, name, k_dtypes[e->dtype].name, nb, sp->end - sp->begin);
  return 0;
}

int hfc_safetensors_parse(const void *data, size_t n, const char *label, hfc_safetensors_file **out) {
  const uint8_t *p = data;
  int rc = 0;
  cJSON *root = NULL;
  span *spans = NULL;
  hfc_safetensors_file *f = NULL;
  *out = NULL;
  HFC_RETURN_ERROR_IF(n < 8, HFC_EFORMAT, "%s: truncated: %zu bytes, no 8-byte header length",
                      label, n);
  uint64_t hl;
  memcpy(&hl, p, 8);
  HFC_RETURN_ERROR_IF(hl > HFC_ST_MAX_HEADER, HFC_EFORMAT,
                      "%s: header length %" PRIu64 " is more than the %u-byte limit", label, hl,
                      HFC_ST_MAX_HEADER);
  HFC_RETURN_ERROR_IF(hl > n - 8, HFC_EFORMAT,
                      "%s: header length %" PRIu64 " runs beyond the end of the %zu-byte file "
                      "(truncated?)",
                      label, hl, n);
  const char *hdr = (const char *)p + 8;
  HFC_RETURN_ERROR_IF(hl == 0 || hdr[0] != '{', HFC_EFORMAT,
                      "%s: header does not start with '{' (not a safetensors file)", label);
  HFC_RETURN_ERROR_IF(!utf8_valid((const uint8_t *)hdr, hl), HFC_EFORMAT,
                      "%s: header is not valid UTF-8", label);
  const char *end = NULL;
  root = cJSON_ParseWithLengthOpts(hdr, (size_t)hl, &end, 0);
  if (!root || !cJSON_IsObject(root))
    HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: header is not a JSON object", label);
  for (const char *q = end; q < hdr + hl; q++)
    if (*q != ' ' && *q != '\t' && *q != '\n' && *q != '\r')
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: header has data after its JSON object", label);

  HFC_NEW_ZEROED(f, 1);
  if (!f) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
  size_t n_children = 0;
  const cJSON *meta = NULL;
  for (const cJSON *c = root->child; c; c = c->next) {
    if (strcmp(c->string, "__metadata__") == 0) {
      if (meta) HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: \"__metadata__\" appears twice", label);
      meta = c;
    } else {
      n_children++;
    }
  }
  HFC_NEW_ZEROED(f->entries, n_children);
  HFC_NEW_ZEROED(f->names, n_children);
  HFC_NEW_ARRAY(f->by_name, n_children);
  HFC_NEW_ARRAY(spans, n_children);
  if (!f->entries || !f->names || !f->by_name || !spans)
    HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
  if (meta) {
    if (!cJSON_IsObject(meta))
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: \"__metadata__\" is not an object", label);
    size_t nm = (size_t)cJSON_GetArraySize(meta);
    HFC_NEW_ZEROED(f->meta, nm);
    HFC_NEW_ZEROED(f->meta_strings, 2 * nm);
    if (!f->meta || !f->meta_strings) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
    for (const cJSON *c = meta->child; c; c = c->next) {
      if (!cJSON_IsString(c))
        HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: metadata \"%s\" is not a string", label,
                      c->string);
      size_t i = f->n_meta;
      f->meta_strings[2 * i] = hfc_strdup(c->string);
      f->meta_strings[2 * i + 1] = hfc_strdup(c->valuestring);
      f->n_meta++;
      if (!f->meta_strings[2 * i] || !f->meta_strings[2 * i + 1])
        HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
      f->meta[i].key = f->meta_strings[2 * i];
      f->meta[i].value = f->meta_strings[2 * i + 1];
    }
    qsort(f->meta, f->n_meta, sizeof *f->meta, cmp_meta_key);
    for (size_t i = 1; i < f->n_meta; i++)
      if (strcmp(f->meta[i].key, f->meta[i - 1].key) == 0)
        HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: metadata key \"%s\" appears twice", label,
                      f->meta[i].key);
  }
  /* Parse in header order, then reorder by offsets. */
  {
    size_t k = 0;
    for (const cJSON *c = root->child; c; c = c->next) {
      if (c == meta) continue;
      hfc_st_entry e = {0};
      /* cJSON decodes "\u0000" (and a malformed \u escape) to NUL, which ends the name. */
      if (!c->string[0])
        HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: a tensor has an empty name", label);
      HFC_CHECK_GOTO(rc, parse_tensor(c, label, &e, &spans[k]), out_);
      f->names[k] = hfc_strdup(c->string);
      if (!f->names[k]) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
      e.name = f->names[k];
      f->entries[k] = e;
      spans[k].idx = k;
      k++;
      f->n_entries = k;
    }
  }
  size_t buffer_len = n - 8 - (size_t)hl;
  qsort(spans, f->n_entries, sizeof *spans, cmp_span);
  uint64_t expect = 0;
  for (size_t k = 0; k < f->n_entries; k++) {
    const char *name = f->entries[spans[k].idx].name;
    if (spans[k].end > buffer_len)
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT,
                    "%s: tensor \"%s\": data_offsets [%" PRIu64 ", %" PRIu64
                    "] run beyond the %zu-byte data buffer (truncated file?)",
                    label, name, spans[k].begin, spans[k].end, buffer_len);
    if (spans[k].begin < expect)
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT,
                    "%s: tensor \"%s\": data_offsets [%" PRIu64 ", %" PRIu64
                    "] overlap the previous tensor, which ends at %" PRIu64,
                    label, name, spans[k].begin, spans[k].end, expect);
    if (spans[k].begin > expect)
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT,
                    "%s: tensor \"%s\": data_offsets begin at %" PRIu64
                    ", leaving a gap after offset %" PRIu64,
                    label, name, spans[k].begin, expect);
    expect = spans[k].end;
  }
  if (expect != buffer_len)
    HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT,
                  "%s: the tensors cover %" PRIu64 " bytes of the %zu-byte data buffer", label,
                  expect, buffer_len);

  /* Copy the buffer (malloc alignment) and reorder entries by offset. */
  f->buffer = hfc_malloc_array(buffer_len ? buffer_len : 1, 1);
  hfc_st_entry *sorted = NULL;
  char **snames = NULL;
  HFC_NEW_ARRAY(sorted, f->n_entries);
  HFC_NEW_ARRAY(snames, f->n_entries);
  if (!f->buffer || !sorted || !snames) {
    free(sorted);
    free(snames);
    HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", label);
  }
  if (buffer_len) memcpy(f->buffer, p + 8 + hl, buffer_len);
  f->buffer_len = buffer_len;
  for (size_t k = 0; k < f->n_entries; k++) {
    sorted[k] = f->entries[spans[k].idx];
    sorted[k].data = f->buffer + spans[k].begin;
    snames[k] = f->names[spans[k].idx];
  }
  free(f->entries);
  free(f->names);
  f->entries = sorted;
  f->names = snames;
  for (size_t k = 0; k < f->n_entries; k++) f->by_name[k] = k;
  tl_file = f;
  qsort(f->by_name, f->n_entries, sizeof *f->by_name, cmp_by_name);
  /* cJSON keeps duplicate keys as separate children. */
  for (size_t k = 1; k < f->n_entries; k++)
    if (strcmp(f->entries[f->by_name[k]].name, f->entries[f->by_name[k - 1]].name) == 0)
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: tensor name \"%s\" appears twice", label,
                    f->entries[f->by_name[k]].name);
  *out = f;
  f = NULL;
out_:
  cJSON_Delete(root);
  free(spans);
  hfc_safetensors_free(f);
  return rc;
}

int hfc_safetensors_read(const char *path, hfc_safetensors_file **out) {
  uint8_t *buf;
  size_t n;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_ALLOC_LIMIT, &buf, &n));
  int rc = hfc_safetensors_parse(buf, n, path, out);
  free(buf);
  return rc;
}

size_t hfc_safetensors_count(const hfc_safetensors_file *f) { return f->n_entries; }

const hfc_st_entry *hfc_safetensors_at(const hfc_safetensors_file *f, size_t idx) {
  return idx < f->n_entries ? &f->entries[idx] : NULL;
}

const hfc_st_entry *hfc_safetensors_find(const hfc_safetensors_file *f, const char *name) {
  size_t lo = 0, hi = f->n_entries;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    int c = strcmp(f->entries[f->by_name[mid]].name, name);
    if (c == 0) return &f->entries[f->by_name[mid]];
    if (c < 0)
      lo = mid + 1;
    else
      hi = mid;
  }
  return NULL;
}

size_t hfc_safetensors_meta_count(const hfc_safetensors_file *f) { return f->n_meta; }

const hfc_st_meta *hfc_safetensors_meta_at(const hfc_safetensors_file *f, size_t idx) {
  return idx < f->n_meta ? &f->meta[idx] : NULL;
}

const char *hfc_safetensors_meta_get(const hfc_safetensors_file *f, const char *key) {
  hfc_st_meta k = {key, NULL};
  const hfc_st_meta *m = bsearch(&k, f->meta, f->n_meta, sizeof *f->meta, cmp_meta_key);
  return m ? m->value : NULL;
}

static float half_to_float(uint16_t h) {
  uint32_t s = (uint32_t)(h >> 15) << 31, e = (h >> 10) & 0x1F, m = h & 0x3FF;
  if (e == 0) {
    float v = ldexpf((float)m, -24);
    return s ? -v : v;
  }
  uint32_t bits = e == 31 ? (s | 0x7F800000u | (m << 13)) : (s | ((e + 112) << 23) | (m << 13));
  float v;
  memcpy(&v, &bits, 4);
  return v;
}

/* Element i of e as double (exact for every dtype but 64-bit integers above 2^53). */
static double elem_f64(const hfc_st_entry *e, size_t i) {
  const uint8_t *p = (const uint8_t *)e->data + i * k_dtypes[e->dtype].size;
  switch (e->dtype) {
    case HFC_ST_BOOL:
    case HFC_ST_U8: return p[0];
    case HFC_ST_I8: return (int8_t)p[0];
    case HFC_ST_I16: { int16_t v; memcpy(&v, p, 2); return v; }
    case HFC_ST_U16: { uint16_t v; memcpy(&v, p, 2); return v; }
    case HFC_ST_F16: { uint16_t v; memcpy(&v, p, 2); return half_to_float(v); }
    case HFC_ST_BF16: {
      uint16_t v;
      memcpy(&v, p, 2);
      uint32_t bits = (uint32_t)v << 16;
      float x;
      memcpy(&x, &bits, 4);
      return x;
    }
    case HFC_ST_I32: { int32_t v; memcpy(&v, p, 4); return v; }
    case HFC_ST_U32: { uint32_t v; memcpy(&v, p, 4); return v; }
    case HFC_ST_F32: { float v; memcpy(&v, p, 4); return v; }
    case HFC_ST_F64: { double v; memcpy(&v, p, 8); return v; }
    case HFC_ST_I64: { int64_t v; memcpy(&v, p, 8); return (double)v; }
    case HFC_ST_U64: { uint64_t v; memcpy(&v, p, 8); return (double)v; }
    default: return NAN; /* FP8: not converted */
  }
}

static int lookup_checked(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                          int n_dims, const hfc_st_entry **out, size_t *numel) {
  const hfc_st_entry *e = hfc_safetensors_find(f, name);
  HFC_RETURN_ERROR_IF(!e, HFC_ENOENT, "tensor \"%s\" is not in the file", name);
  HFC_RETURN_ERROR_IF(e->dtype == HFC_ST_F8_E5M2 || e->dtype == HFC_ST_F8_E4M3, HFC_EUNSUPPORTED,
                      "tensor \"%s\": dtype %s cannot be converted", name, k_dtypes[e->dtype].name);
  if (shape) {
    int same = e->n_dims == n_dims;
    for (int d = 0; same && d < n_dims; d++) same = e->shape[d] == shape[d];
    if (!same) {
      char a[160] = "", b[160] = "";
      size_t la = 0, lb = 0;
      for (int d = 0; d < e->n_dims && la < sizeof a - 24; d++)
        la += (size_t)snprintf(a + la, sizeof a - la, d ? ", %" PRId64 : "%" PRId64, e->shape[d]);
      for (int d = 0; d < n_dims && lb < sizeof b - 24; d++)
        lb += (size_t)snprintf(b + lb, sizeof b - lb, d ? ", %" PRId64 : "%" PRId64, shape[d]);
      return hfc_error_set(HFC_EMISMATCH, "tensor \"%s\" has shape [%s], expected [%s]", name, a, b);
    }
  }
  *out = e;
  *numel = (size_t)hfc_safetensors_numel(e->shape, e->n_dims);
  return 0;
}

int hfc_safetensors_to_f32(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, float *dst) {
  const hfc_st_entry *e;
  size_t n;
  HFC_FORWARD_IF_ERROR(lookup_checked(f, name, shape, n_dims, &e, &n));
  if (e->dtype == HFC_ST_F32) {
    memcpy(dst, e->data, n * 4);
    return 0;
  }
  for (size_t i = 0; i < n; i++) dst[i] = (float)elem_f64(e, i);
  return 0;
}

int hfc_safetensors_to_f64(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, double *dst) {
  const hfc_st_entry *e;
  size_t n;
  HFC_FORWARD_IF_ERROR(lookup_checked(f, name, shape, n_dims, &e, &n));
  for (size_t i = 0; i < n; i++) dst[i] = elem_f64(e, i);
  return 0;
}

int hfc_safetensors_to_i64(const hfc_safetensors_file *f, const char *name, const int64_t *shape,
                           int n_dims, int64_t *dst) {
  const hfc_st_entry *e;
  size_t n;
  HFC_FORWARD_IF_ERROR(lookup_checked(f, name, shape, n_dims, &e, &n));
  const uint8_t *p = e->data;
  switch (e->dtype) {
    case HFC_ST_I64: memcpy(dst, p, n * 8); return 0;
    case HFC_ST_U64:
      for (size_t i = 0; i < n; i++) {
        uint64_t v;
        memcpy(&v, p + 8 * i, 8);
        HFC_RETURN_ERROR_IF(v > INT64_MAX, HFC_ERANGE, "tensor \"%s\": value %" PRIu64 " beyond int64",
                            name, v);
        dst[i] = (int64_t)v;
      }
      return 0;
    case HFC_ST_F16:
    case HFC_ST_BF16:
    case HFC_ST_F32:
    case HFC_ST_F64:
      return hfc_error_set(HFC_EMISMATCH, "tensor \"%s\" is %s, not an integer tensor", name,
                           k_dtypes[e->dtype].name);
    default:
      for (size_t i = 0; i < n; i++) dst[i] = (int64_t)elem_f64(e, i);
      return 0;
  }
}
