/* PLY reader and writer. The reader parses the header into a table of elements and
 * properties, gives each property a role (x, nx, red, vertex_indices, ... or skip), checks
 * that the declared counts can fit in the bytes that follow, and then walks the data once:
 * binary records are decoded field by field with bounds checks, ascii records token by token
 * with a locale-independent number parser (io/hfc_textscan.h). */
#include "io/hfc_ply.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "io/hfc_textscan.h"

typedef enum ptype { T_NONE = 0, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ptype;
static const unsigned TSIZE[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
static const double TMIN[] = {0, -128, 0, -32768, 0, -2147483648.0, 0, 0, 0};
static const double TMAX[] = {0, 127, 255, 32767, 65535, 2147483647.0, 4294967295.0, 0, 0};

static const struct {
  const char *name;
  ptype type;
} TYPE_NAMES[] = {{"char", T_I8},   {"uchar", T_U8},   {"short", T_I16},   {"ushort", T_U16},
                  {"int", T_I32},   {"uint", T_U32},   {"float", T_F32},   {"double", T_F64},
                  {"int8", T_I8},   {"uint8", T_U8},   {"int16", T_I16},   {"uint16", T_U16},
                  {"int32", T_I32}, {"uint32", T_U32}, {"float32", T_F32}, {"float64", T_F64}};

enum role {
  R_SKIP = 0,
  R_X,
  R_Y,
  R_Z,
  R_NX,
  R_NY,
  R_NZ,
  R_RED,
  R_GREEN,
  R_BLUE,
  R_ALPHA,
  R_U,
  R_V,
  R_INDICES,
  R_TEXCOORD,
  R_COUNT
};

/* Accepted property names per role of the vertex element. */
static const struct {
  const char *name;
  int role;
} VERTEX_NAMES[] = {{"x", R_X},
                    {"y", R_Y},
                    {"z", R_Z},
                    {"nx", R_NX},
                    {"ny", R_NY},
                    {"nz", R_NZ},
                    {"normal_x", R_NX},
                    {"normal_y", R_NY},
                    {"normal_z", R_NZ},
                    {"red", R_RED},
                    {"green", R_GREEN},
                    {"blue", R_BLUE},
                    {"alpha", R_ALPHA},
                    {"diffuse_red", R_RED},
                    {"diffuse_green", R_GREEN},
                    {"diffuse_blue", R_BLUE},
                    {"diffuse_alpha", R_ALPHA},
                    {"u", R_U},
                    {"v", R_V},
                    {"s", R_U},
                    {"t", R_V},
                    {"texture_u", R_U},
                    {"texture_v", R_V},
                    {"texture_s", R_U},
                    {"texture_t", R_V}};

enum { K_OTHER, K_VERTEX, K_FACE };
#define NAME_MAX_LEN 64
#define MAX_PROPS 4096
#define MAX_ELEMS 4096

typedef struct prop {
  char name[NAME_MAX_LEN];
  ptype type;       /* scalar type, or item type of a list */
  ptype count_type; /* T_NONE for a scalar */
  int role;
} prop;

typedef struct elem {
  char name[NAME_MAX_LEN];
  uint64_t count;
  prop *props;
  size_t n_props;
  int kind;
} elem;

typedef struct ply_parser {
  const char *label;
  const uint8_t *buf;
  size_t n, pos;
  int ascii, swap;
  size_t line; /* ascii: line of the current position, 1-based */
  elem *elems;
  size_t n_elems;
  ptype role_type[R_COUNT]; /* of the vertex element, T_NONE when absent */
  int use[R_COUNT];         /* the vertex roles that are stored */
  hfc_mesh *m;
  int have_vertices;
  /* Faces, grown as they are read. */
  uint32_t *fv;
  size_t n_fv, cap_fv;
  uint32_t *ftc; /* per corner, parallel to fv, when the face element has texcoord */
  float *tc;
  size_t n_tc, cap_tc; /* in floats */
} ply_parser;

/* Records "label:line: message" (ascii data and header) or "label: message" (binary). */
__attribute__((format(printf, 4, 5))) static int fail(const ply_parser *P, int code, int with_line,
                                                      const char *fmt, ...) {
  char msg[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (with_line) return hfc_error_set(code, "%s:%zu: %s", P->label, P->line, msg);
  return hfc_error_set(code, "%s: %s", P->label, msg);
}

static uint64_t sat_mul(uint64_t a, uint64_t b) {
  return (b && a > UINT64_MAX / b) ? UINT64_MAX : a * b;
}
static uint64_t sat_add(uint64_t a, uint64_t b) { return a > UINT64_MAX - b ? UINT64_MAX : a + b; }

/* ---------------------------------------------------------------- header */

/* Next whitespace-separated word of [*s, e). */
static int next_word(const char **s, const char *e, const char **w, size_t *wl) {
  const char *p = *s;
  while (p < e && (*p == ' ' || *p == '\t')) p++;
  if (p == e) {
    *s = p;
    return 0;
  }
  const char *q = p;
  while (q < e && *q != ' ' && *q != '\t') q++;
  *w = p;
  *wl = (size_t)(q - p);
  *s = q;
  return 1;
}

static int word_is(const char *w, size_t wl, const char *lit) {
  return strlen(lit) == wl && memcmp(w, lit, wl) == 0;
}

static ptype type_of(const char *w, size_t wl) {
  for (size_t i = 0; i < sizeof TYPE_NAMES / sizeof TYPE_NAMES[0]; i++)
    if (word_is(w, wl, TYPE_NAMES[i].name)) return TYPE_NAMES[i].type;
  return T_NONE;
}

static int parse_type(ply_parser *P, const char **s, const char *e, ptype *t) {
  const char *w;
  size_t wl;
  char tmp[48];
  if (!next_word(s, e, &w, &wl)) return fail(P, HFC_EFORMAT, 1, "property line lacks a type");
  *t = type_of(w, wl);
  if (*t == T_NONE)
    return fail(P, HFC_EFORMAT, 1, "unknown property type '%s'", hfc__show_token(w, wl, tmp));
  return HFC_OK;
}

static int copy_name(ply_parser *P, const char *w, size_t wl, char dst[NAME_MAX_LEN]) {
  char tmp[48];
  if (wl >= NAME_MAX_LEN)
    return fail(P, HFC_EFORMAT, 1, "name '%s' is too long", hfc__show_token(w, wl, tmp));
  memcpy(dst, w, wl);
  dst[wl] = 0;
  return HFC_OK;
}

static int header_line(ply_parser *P, const char *s, const char *e, int *done, int *have_format) {
  const char *w;
  size_t wl;
  char tmp[48];
  if (!next_word(&s, e, &w, &wl)) return HFC_OK; /* blank line */
  if (word_is(w, wl, "comment") || word_is(w, wl, "obj_info")) return HFC_OK;
  if (word_is(w, wl, "end_header")) {
    *done = 1;
    return HFC_OK;
  }
  if (word_is(w, wl, "format")) {
    if (*have_format) return fail(P, HFC_EFORMAT, 1, "second format line");
    if (!next_word(&s, e, &w, &wl)) return fail(P, HFC_EFORMAT, 1, "format line lacks the format");
    uint16_t one = 1;
    int host_le = *(const uint8_t *)&one;
    if (word_is(w, wl, "ascii"))
      P->ascii = 1;
    else if (word_is(w, wl, "binary_little_endian"))
      P->swap = !host_le;
    else if (word_is(w, wl, "binary_big_endian"))
      P->swap = host_le;
    else
      return fail(P, HFC_EUNSUPPORTED, 1, "unsupported PLY format '%s'",
                  hfc__show_token(w, wl, tmp));
    if (!next_word(&s, e, &w, &wl) || !(wl >= 1 && w[0] == '1'))
      return fail(P, HFC_EUNSUPPORTED, 1, "unsupported PLY version (expected 1.0)");
    *have_format = 1;
    return HFC_OK;
  }
  if (word_is(w, wl, "element")) {
    if (P->n_elems >= MAX_ELEMS) return fail(P, HFC_EFORMAT, 1, "more than %d elements", MAX_ELEMS);
    elem *ne = hfc_realloc_array(P->elems, P->n_elems + 1, sizeof *ne);
    if (!ne) return HFC_ENOMEM;
    P->elems = ne;
    elem *el = &ne[P->n_elems++];
    memset(el, 0, sizeof *el);
    if (!next_word(&s, e, &w, &wl)) return fail(P, HFC_EFORMAT, 1, "element line lacks a name");
    HFC_FORWARD_IF_ERROR(copy_name(P, w, wl, el->name));
    int64_t count;
    if (!next_word(&s, e, &w, &wl) || hfc__parse_int64(w, wl, &count) < 0 || count < 0)
      return fail(P, HFC_EFORMAT, 1, "bad count for element %s", el->name);
    el->count = (uint64_t)count;
    el->kind = strcmp(el->name, "vertex") == 0 ? K_VERTEX
               : strcmp(el->name, "face") == 0 ? K_FACE
                                               : K_OTHER;
    for (size_t i = 0; i + 1 < P->n_elems; i++)
      if (el->kind != K_OTHER && P->elems[i].kind == el->kind)
        return fail(P, HFC_EFORMAT, 1, "second element %s", el->name);
    return HFC_OK;
  }
  if (word_is(w, wl, "property")) {
    if (!P->n_elems) return fail(P, HFC_EFORMAT, 1, "property before any element");
    elem *el = &P->elems[P->n_elems - 1];
    if (el->n_props >= MAX_PROPS)
      return fail(P, HFC_EFORMAT, 1, "element %s has more than %d properties", el->name, MAX_PROPS);
    prop *np = hfc_realloc_array(el->props, el->n_props + 1, sizeof *np);
    if (!np) return HFC_ENOMEM;
    el->props = np;
    prop *pr = &np[el->n_props++];
    memset(pr, 0, sizeof *pr);
    const char *save = s;
    if (next_word(&s, e, &w, &wl) && word_is(w, wl, "list")) {
      HFC_FORWARD_IF_ERROR(parse_type(P, &s, e, &pr->count_type));
      if (pr->count_type == T_F32 || pr->count_type == T_F64)
        return fail(P, HFC_EFORMAT, 1, "list count type must be an integer type");
    } else {
      s = save;
    }
    HFC_FORWARD_IF_ERROR(parse_type(P, &s, e, &pr->type));
    if (!next_word(&s, e, &w, &wl)) return fail(P, HFC_EFORMAT, 1, "property line lacks a name");
    return copy_name(P, w, wl, pr->name);
  }
  return fail(P, HFC_EFORMAT, 1, "unknown header line '%s'", hfc__show_token(w, wl, tmp));
}

/* Assigns roles and checks that the elements we use carry what we need. */
static int assign_roles(ply_parser *P) {
  int have_vertex = 0;
  for (size_t i = 0; i < P->n_elems; i++) {
    elem *el = &P->elems[i];
    if (el->kind == K_VERTEX) have_vertex = 1;
    for (size_t j = 0; j < el->n_props; j++) {
      prop *pr = &el->props[j];
      int role = R_SKIP;
      if (el->kind == K_VERTEX) {
        for (size_t k = 0; k < sizeof VERTEX_NAMES / sizeof VERTEX_NAMES[0]; k++)
          if (strcmp(pr->name, VERTEX_NAMES[k].name) == 0) role = VERTEX_NAMES[k].role;
        if (role != R_SKIP && pr->count_type != T_NONE)
          return fail(P, HFC_EFORMAT, 0, "property %s of element vertex must not be a list",
                      pr->name);
        if (role != R_SKIP && P->role_type[role] != T_NONE)
          return fail(P, HFC_EFORMAT, 0, "element vertex has property %s twice", pr->name);
        if (role != R_SKIP) P->role_type[role] = pr->type;
      } else if (el->kind == K_FACE && pr->count_type != T_NONE) {
        if (!strcmp(pr->name, "vertex_indices") || !strcmp(pr->name, "vertex_index"))
          role = R_INDICES;
        else if (!strcmp(pr->name, "texcoord"))
          role = R_TEXCOORD;
        for (size_t k = 0; role != R_SKIP && k < j; k++)
          if (el->props[k].role == role)
            return fail(P, HFC_EFORMAT, 0, "element face has two %s lists",
                        role == R_INDICES ? "vertex index" : "texcoord");
      }
      pr->role = role;
    }
    if (el->kind == K_FACE) {
      int found = 0;
      for (size_t j = 0; j < el->n_props; j++) found |= el->props[j].role == R_INDICES;
      if (!found) return fail(P, HFC_EFORMAT, 0, "element face has no vertex_indices list");
    }
  }
  if (!have_vertex) return fail(P, HFC_EFORMAT, 0, "no element vertex");
  static const char *const XYZ[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; k++)
    if (P->role_type[R_X + k] == T_NONE)
      return fail(P, HFC_EFORMAT, 0, "element vertex lacks property %s", XYZ[k]);
  P->use[R_X] = P->use[R_Y] = P->use[R_Z] = 1;
  if (P->role_type[R_NX] && P->role_type[R_NY] && P->role_type[R_NZ])
    P->use[R_NX] = P->use[R_NY] = P->use[R_NZ] = 1;
  if (P->role_type[R_RED] && P->role_type[R_GREEN] && P->role_type[R_BLUE]) {
    P->use[R_RED] = P->use[R_GREEN] = P->use[R_BLUE] = 1;
    P->use[R_ALPHA] = P->role_type[R_ALPHA] != T_NONE;
  }
  if (P->role_type[R_U] && P->role_type[R_V]) P->use[R_U] = P->use[R_V] = 1;
  /* Roles of a partial set are read like unknown properties. */
  for (size_t i = 0; i < P->n_elems; i++)
    if (P->elems[i].kind == K_VERTEX)
      for (size_t j = 0; j < P->elems[i].n_props; j++)
        if (!P->use[P->elems[i].props[j].role]) P->elems[i].props[j].role = R_SKIP;
  return HFC_OK;
}

/* Least number of data bytes the declared elements can occupy: one token and one separator
 * per scalar or list count in ascii (less one at the very end), the scalar and count sizes
 * in binary. Saturates instead of overflowing. */
static uint64_t min_data_bytes(const ply_parser *P, const elem *el) {
  uint64_t per = 0;
  for (size_t j = 0; j < el->n_props; j++) {
    const prop *pr = &el->props[j];
    per += P->ascii ? 2 : TSIZE[pr->count_type != T_NONE ? pr->count_type : pr->type];
  }
  return sat_mul(el->count, per);
}

static int check_sizes(ply_parser *P) {
  uint64_t total = 0, remaining = P->n - P->pos;
  for (size_t i = 0; i < P->n_elems; i++) {
    const elem *el = &P->elems[i];
    uint64_t need = min_data_bytes(P, el);
    total = sat_add(total, need);
    uint64_t need_all = P->ascii && total ? total - 1 : total;
    if (need_all > remaining)
      return fail(P, HFC_EFORMAT, 0,
                  "truncated: the header declares %llu %s elements, which need at least %llu "
                  "bytes, but %llu bytes follow the header",
                  (unsigned long long)el->count, el->name,
                  (unsigned long long)(need == UINT64_MAX ? UINT64_MAX : need),
                  (unsigned long long)remaining);
  }
  return HFC_OK;
}

/* ---------------------------------------------------------------- data access */

static inline uint16_t ld16(const uint8_t *p, int swap) {
  uint16_t v;
  memcpy(&v, p, 2);
  return swap ? __builtin_bswap16(v) : v;
}
static inline uint32_t ld32(const uint8_t *p, int swap) {
  uint32_t v;
  memcpy(&v, p, 4);
  return swap ? __builtin_bswap32(v) : v;
}
static inline uint64_t ld64(const uint8_t *p, int swap) {
  uint64_t v;
  memcpy(&v, p, 8);
  return swap ? __builtin_bswap64(v) : v;
}

static inline double decode(const uint8_t *p, ptype t, int swap) {
  switch (t) {
    case T_I8:
      return (int8_t)p[0];
    case T_U8:
      return p[0];
    case T_I16:
      return (int16_t)ld16(p, swap);
    case T_U16:
      return ld16(p, swap);
    case T_I32:
      return (int32_t)ld32(p, swap);
    case T_U32:
      return ld32(p, swap);
    case T_F32: {
      uint32_t u = ld32(p, swap);
      float f;
      memcpy(&f, &u, 4);
      return f;
    }
    case T_F64: {
      uint64_t u = ld64(p, swap);
      double d;
      memcpy(&d, &u, 8);
      return d;
    }
    default:
      return 0;
  }
}

static int truncated(ply_parser *P, const elem *el, uint64_t rec) {
  return fail(P, HFC_EFORMAT, P->ascii, "truncated: %s %llu of %llu is incomplete", el->name,
              (unsigned long long)rec, (unsigned long long)el->count);
}

static int next_token(ply_parser *P, const char **tok, size_t *len) {
  const uint8_t *b = P->buf;
  size_t i = P->pos, n = P->n, line0 = P->line;
  for (; i < n; i++) {
    uint8_t c = b[i];
    if (c == '\n')
      P->line++;
    else if (c != ' ' && c != '\t' && c != '\r' && c != '\v' && c != '\f')
      break;
  }
  if (i == n) { /* messages about a truncated file name its last line */
    P->pos = n;
    P->line = line0;
    return 0;
  }
  size_t s = i;
  while (i < n && b[i] != ' ' && b[i] != '\t' && b[i] != '\r' && b[i] != '\n' && b[i] != '\v' &&
         b[i] != '\f')
    i++;
  *tok = (const char *)b + s;
  *len = i - s;
  P->pos = i;
  return 1;
}

/* Reads one value of type t into *v (ints exactly). what/rec describe it for messages. */
static inline int get_value(ply_parser *P, ptype t, const elem *el, const char *what, uint64_t rec,
                            double *v) {
  if (!P->ascii) {
    if (P->n - P->pos < TSIZE[t]) return truncated(P, el, rec);
    *v = decode(P->buf + P->pos, t, P->swap);
    P->pos += TSIZE[t];
    return HFC_OK;
  }
  const char *tok;
  size_t len;
  char tmp[48];
  if (!next_token(P, &tok, &len)) return truncated(P, el, rec);
  if (t == T_F32 || t == T_F64) {
    if (hfc__parse_double(tok, len, v) < 0)
      return fail(P, HFC_EFORMAT, 1, "bad number '%s' for %s of %s %llu",
                  hfc__show_token(tok, len, tmp), what, el->name, (unsigned long long)rec);
    return HFC_OK;
  }
  int64_t iv;
  if (hfc__parse_int64(tok, len, &iv) < 0 || (double)iv < TMIN[t] || (double)iv > TMAX[t])
    return fail(P, HFC_EFORMAT, 1, "bad integer '%s' for %s of %s %llu",
                hfc__show_token(tok, len, tmp), what, el->name, (unsigned long long)rec);
  *v = (double)iv;
  return HFC_OK;
}

/* Skips a scalar of type t (binary: no decoding). */
static inline int skip_value(ply_parser *P, ptype t, const elem *el, uint64_t rec) {
  if (!P->ascii) {
    if (P->n - P->pos < TSIZE[t]) return truncated(P, el, rec);
    P->pos += TSIZE[t];
    return HFC_OK;
  }
  const char *tok;
  size_t len;
  if (!next_token(P, &tok, &len)) return truncated(P, el, rec);
  return HFC_OK;
}

/* Reads a list count and checks that its items can fit in what is left of the file. */
static int get_count(ply_parser *P, const prop *pr, const elem *el, uint64_t rec, uint64_t *count) {
  double c;
  HFC_FORWARD_IF_ERROR(get_value(P, pr->count_type, el, pr->name, rec, &c));
  if (c < 0)
    return fail(P, HFC_EFORMAT, P->ascii, "%s %llu has a negative %s count (%.0f)", el->name,
                (unsigned long long)rec, pr->name, c);
  uint64_t k = (uint64_t)c;
  uint64_t need = P->ascii ? (k ? 2 * k - 1 : 0) : sat_mul(k, TSIZE[pr->type]);
  if (need > P->n - P->pos) return truncated(P, el, rec);
  *count = k;
  return HFC_OK;
}

static int skip_list(ply_parser *P, const prop *pr, const elem *el, uint64_t rec) {
  uint64_t k;
  HFC_FORWARD_IF_ERROR(get_count(P, pr, el, rec, &k));
  if (!P->ascii) {
    P->pos += (size_t)(k * TSIZE[pr->type]); /* fits: checked by get_count */
    return HFC_OK;
  }
  for (uint64_t i = 0; i < k; i++) HFC_FORWARD_IF_ERROR(skip_value(P, pr->type, el, rec));
  return HFC_OK;
}

/* ---------------------------------------------------------------- elements */

static uint8_t to_color(double v, ptype t) {
  if (t == T_F32 || t == T_F64)
    v *= 255.0;
  else if (t == T_U16)
    v *= 255.0 / 65535.0;
  if (!(v > 0)) return 0; /* also NaN */
  if (v >= 255) return 255;
  return (uint8_t)lrint(v);
}

/* Ascii writers (ours included, %.9g) print FLT_MAX as 3.40282347e+38, a double just above
 * FLT_MAX; anything below the midpoint to 2^128 rounds to a finite float, so it is accepted and
 * clamped instead of rejected. */
#define PLY_FLOAT_LIMIT 0x1.ffffffp127
static int float_ok(double v) { return isfinite(v) && fabs(v) < PLY_FLOAT_LIMIT; }
static float to_float(double v) {
  return fabs(v) > FLT_MAX ? (float)copysign(FLT_MAX, v) : (float)v;
}

static int read_vertices(ply_parser *P, const elem *el) {
  hfc_mesh *m = P->m;
  size_t nv = (size_t)el->count;
  m->n_vertices = nv;
  if (!HFC_NEW_ARRAY(m->positions, 3 * nv)) return HFC_ENOMEM;
  if (P->use[R_NX] && !HFC_NEW_ARRAY(m->normals, 3 * nv)) return HFC_ENOMEM;
  if (P->use[R_RED] && !HFC_NEW_ARRAY(m->colors, 4 * nv)) return HFC_ENOMEM;
  if (P->use[R_U] && !HFC_NEW_ARRAY(m->uvs, 2 * nv)) return HFC_ENOMEM;
  m->has_alpha = P->use[R_ALPHA];
  double val[R_COUNT] = {0};
  val[R_ALPHA] = 1.0;
  ptype alpha_t = P->use[R_ALPHA] ? P->role_type[R_ALPHA] : T_F32;
  /* Binary records without lists have one size and fixed field offsets: decode only the
   * fields we keep, straight from the buffer (check_sizes made sure they are all there). */
  int fixed = !P->ascii;
  size_t rec_size = 0, n_fields = 0;
  struct {
    size_t off;
    ptype type;
    int role;
  } fields[R_COUNT];
  for (size_t j = 0; j < el->n_props && fixed; j++) {
    const prop *pr = &el->props[j];
    if (pr->count_type != T_NONE)
      fixed = 0;
    else if (pr->role != R_SKIP) {
      fields[n_fields].off = rec_size;
      fields[n_fields].type = pr->type;
      fields[n_fields++].role = pr->role;
    }
    rec_size += TSIZE[pr->type];
  }
  /* check_sizes assumed the minimum for earlier list elements: check again with the truth. */
  if (fixed && sat_mul(nv, rec_size) > P->n - P->pos)
    return truncated(P, el, (P->n - P->pos) / (rec_size ? rec_size : 1));
  const uint8_t *base = P->buf + P->pos;
  for (size_t i = 0; i < nv; i++) {
    if (fixed) {
      const uint8_t *r = base + i * rec_size;
      for (size_t k = 0; k < n_fields; k++)
        val[fields[k].role] = decode(r + fields[k].off, fields[k].type, P->swap);
    } else {
      for (size_t j = 0; j < el->n_props; j++) {
        const prop *pr = &el->props[j];
        if (pr->count_type != T_NONE)
          HFC_FORWARD_IF_ERROR(skip_list(P, pr, el, i));
        else if (pr->role == R_SKIP)
          HFC_FORWARD_IF_ERROR(skip_value(P, pr->type, el, i));
        else
          HFC_FORWARD_IF_ERROR(get_value(P, pr->type, el, pr->name, i, &val[pr->role]));
      }
    }
    float *p = m->positions + 3 * i;
    for (int k = 0; k < 3; k++) {
      if (!float_ok(val[R_X + k]))
        return fail(P, HFC_ERANGE, P->ascii, "vertex %zu has a %s coordinate", i,
                    isfinite(val[R_X + k]) ? "beyond-float-range" : "non-finite");
      p[k] = to_float(val[R_X + k]);
    }
    if (m->normals)
      for (int k = 0; k < 3; k++) {
        if (!float_ok(val[R_NX + k]))
          return fail(P, HFC_ERANGE, P->ascii, "vertex %zu has a non-finite normal", i);
        m->normals[3 * i + k] = to_float(val[R_NX + k]);
      }
    if (m->uvs)
      for (int k = 0; k < 2; k++) {
        if (!float_ok(val[R_U + k]))
          return fail(P, HFC_ERANGE, P->ascii, "vertex %zu has a non-finite texture coordinate", i);
        m->uvs[2 * i + k] = to_float(val[R_U + k]);
      }
    if (m->colors) {
      uint8_t *c = m->colors + 4 * i;
      c[0] = to_color(val[R_RED], P->role_type[R_RED]);
      c[1] = to_color(val[R_GREEN], P->role_type[R_GREEN]);
      c[2] = to_color(val[R_BLUE], P->role_type[R_BLUE]);
      c[3] = to_color(val[R_ALPHA], alpha_t);
    }
  }
  if (fixed) P->pos += nv * rec_size;
  P->have_vertices = 1;
  return HFC_OK;
}

static int reserve_u32(uint32_t **a, size_t *cap, size_t need, uint32_t **b) {
  if (need <= *cap) return HFC_OK;
  size_t nc = *cap ? *cap : 1024;
  while (nc < need) nc *= 2;
  uint32_t *na = hfc_realloc_array(*a, nc, sizeof *na);
  if (!na) return HFC_ENOMEM;
  *a = na;
  if (b) {
    uint32_t *nb = hfc_realloc_array(*b, nc, sizeof *nb);
    if (!nb) return HFC_ENOMEM;
    *b = nb;
  }
  *cap = nc;
  return HFC_OK;
}

static int read_faces(ply_parser *P, const elem *el) {
  hfc_mesh *m = P->m;
  size_t nf = (size_t)el->count;
  int has_tc = 0;
  for (size_t j = 0; j < el->n_props; j++) has_tc |= el->props[j].role == R_TEXCOORD;
  if (!HFC_NEW_ARRAY(m->face_offsets, nf + 1)) return HFC_ENOMEM;
  m->face_offsets[0] = 0;
  m->n_faces = nf;
  size_t nv = m->n_vertices;
  for (size_t f = 0; f < nf; f++) {
    size_t c0 = P->n_fv;
    uint64_t n_tc_items = 0;
    size_t tc0 = P->n_tc;
    for (size_t j = 0; j < el->n_props; j++) {
      const prop *pr = &el->props[j];
      if (pr->count_type == T_NONE) {
        HFC_FORWARD_IF_ERROR(skip_value(P, pr->type, el, f));
        continue;
      }
      if (pr->role == R_SKIP) {
        HFC_FORWARD_IF_ERROR(skip_list(P, pr, el, f));
        continue;
      }
      uint64_t k;
      HFC_FORWARD_IF_ERROR(get_count(P, pr, el, f, &k));
      if (pr->role == R_INDICES) {
        if (k < 3)
          return fail(P, HFC_EFORMAT, P->ascii, "face %zu has %llu vertices (at least 3 needed)", f,
                      (unsigned long long)k);
        if (k > HFC_MESH_MAX_COUNT - P->n_fv)
          return fail(P, HFC_EUNSUPPORTED, 0, "more than %zu face corners", HFC_MESH_MAX_COUNT);
        HFC_FORWARD_IF_ERROR(
            reserve_u32(&P->fv, &P->cap_fv, P->n_fv + (size_t)k, has_tc ? &P->ftc : NULL));
        for (uint64_t i = 0; i < k; i++) {
          double v;
          HFC_FORWARD_IF_ERROR(get_value(P, pr->type, el, pr->name, f, &v));
          if (!(v >= 0) || (P->have_vertices && v >= (double)nv) ||
              v > (double)HFC_MESH_MAX_COUNT || v != floor(v))
            return fail(P, HFC_ERANGE, P->ascii,
                        "face %zu has vertex index %.17g out of range (%zu vertices)", f, v, nv);
          P->fv[P->n_fv++] = (uint32_t)v;
        }
      } else { /* R_TEXCOORD */
        n_tc_items = k;
        if (k > (size_t)SIZE_MAX / 4 - P->n_tc)
          return hfc_error_set(HFC_ENOMEM, "too many texture coordinates");
        if (P->n_tc + k > P->cap_tc) {
          size_t nc = P->cap_tc ? P->cap_tc : 1024;
          while (nc < P->n_tc + k) nc *= 2;
          float *nt = hfc_realloc_array(P->tc, nc, sizeof *nt);
          if (!nt) return HFC_ENOMEM;
          P->tc = nt;
          P->cap_tc = nc;
        }
        for (uint64_t i = 0; i < k; i++) {
          double v;
          HFC_FORWARD_IF_ERROR(get_value(P, pr->type, el, pr->name, f, &v));
          if (!float_ok(v))
            return fail(P, HFC_ERANGE, P->ascii, "face %zu has a non-finite texture coordinate", f);
          P->tc[P->n_tc++] = to_float(v);
        }
      }
    }
    size_t k = P->n_fv - c0;
    if (has_tc) {
      /* texcoord may come before or after vertex_indices in the record. */
      if (n_tc_items && n_tc_items != 2 * (uint64_t)k)
        return fail(P, HFC_EFORMAT, P->ascii,
                    "face %zu has %zu vertices but %llu texcoord numbers (expected %zu)", f, k,
                    (unsigned long long)n_tc_items, 2 * k);
      for (size_t i = 0; i < k; i++)
        P->ftc[c0 + i] = n_tc_items ? (uint32_t)(tc0 / 2 + i) : HFC_MESH_NONE;
      if (P->n_tc / 2 > HFC_MESH_MAX_COUNT)
        return fail(P, HFC_EUNSUPPORTED, 0, "more than %zu texture coordinates",
                    HFC_MESH_MAX_COUNT);
    }
    m->face_offsets[f + 1] = (uint32_t)P->n_fv;
  }
  return HFC_OK;
}

static int skip_element(ply_parser *P, const elem *el) {
  if (!el->n_props) return HFC_OK;
  int fixed = 1;
  size_t size = 0;
  for (size_t j = 0; j < el->n_props; j++) {
    fixed &= el->props[j].count_type == T_NONE;
    size += TSIZE[el->props[j].type];
  }
  if (!P->ascii && fixed) { /* O(1), so a huge count of tiny records costs nothing */
    uint64_t bytes = sat_mul(el->count, size);
    if (bytes > P->n - P->pos) return truncated(P, el, (P->n - P->pos) / (size ? size : 1));
    P->pos += (size_t)bytes;
    return HFC_OK;
  }
  for (uint64_t r = 0; r < el->count; r++)
    for (size_t j = 0; j < el->n_props; j++) {
      const prop *pr = &el->props[j];
      if (pr->count_type != T_NONE)
        HFC_FORWARD_IF_ERROR(skip_list(P, pr, el, r));
      else
        HFC_FORWARD_IF_ERROR(skip_value(P, pr->type, el, r));
    }
  return HFC_OK;
}

/* ---------------------------------------------------------------- parse */

static int parse(ply_parser *P) {
  const uint8_t *b = P->buf;
  size_t n = P->n;
  if (n < 4 || memcmp(b, "ply", 3) != 0 || (b[3] != '\n' && b[3] != '\r'))
    return fail(P, HFC_EFORMAT, 0, "not a PLY file");
  int done = 0, have_format = 0;
  size_t pos = 0;
  P->line = 0;
  while (!done) {
    if (pos >= n) return fail(P, HFC_EFORMAT, 0, "header has no end_header line");
    const uint8_t *nl = memchr(b + pos, '\n', n - pos);
    size_t end = nl ? (size_t)(nl - b) : n;
    size_t e = end;
    if (e > pos && b[e - 1] == '\r') e--;
    P->line++;
    if (P->line == 1) {
      if (e - pos != 3) return fail(P, HFC_EFORMAT, 0, "not a PLY file");
    } else {
      if (memchr(b + pos, 0, e - pos)) return fail(P, HFC_EFORMAT, 1, "header contains a NUL byte");
      HFC_FORWARD_IF_ERROR(
          header_line(P, (const char *)b + pos, (const char *)b + e, &done, &have_format));
      if (done && !nl) end = n - 1; /* end_header at the very end: no data */
      if (!done && !nl) return fail(P, HFC_EFORMAT, 0, "header has no end_header line");
    }
    pos = end + 1;
  }
  if (!have_format) return fail(P, HFC_EFORMAT, 0, "header has no format line");
  P->pos = pos > n ? n : pos;
  P->line++;
  HFC_FORWARD_IF_ERROR(assign_roles(P));
  HFC_FORWARD_IF_ERROR(check_sizes(P));
  for (size_t i = 0; i < P->n_elems; i++) {
    const elem *el = &P->elems[i];
    if (el->kind == K_VERTEX) {
      if (el->count > HFC_MESH_MAX_COUNT)
        return fail(P, HFC_EUNSUPPORTED, 0, "%llu vertices (at most %zu supported)",
                    (unsigned long long)el->count, HFC_MESH_MAX_COUNT);
      HFC_FORWARD_IF_ERROR(read_vertices(P, el));
    } else if (el->kind == K_FACE) {
      if (el->count > HFC_MESH_MAX_COUNT)
        return fail(P, HFC_EUNSUPPORTED, 0, "%llu faces (at most %zu supported)",
                    (unsigned long long)el->count, HFC_MESH_MAX_COUNT);
      HFC_FORWARD_IF_ERROR(read_faces(P, el));
    } else {
      HFC_FORWARD_IF_ERROR(skip_element(P, el));
    }
  }
  hfc_mesh *m = P->m;
  if (!m->face_offsets) {
    if (!HFC_NEW_ZEROED(m->face_offsets, 1)) return HFC_ENOMEM;
  }
  if (!P->fv && !HFC_NEW_ARRAY(P->fv, 0)) return HFC_ENOMEM;
  m->face_vertices = P->fv;
  P->fv = NULL;
  if (P->ftc) {
    m->face_texcoords = P->ftc;
    P->ftc = NULL;
    m->texcoords = P->tc;
    m->n_texcoords = P->n_tc / 2;
    P->tc = NULL;
  }
  /* Faces may precede the vertices; the range check is then only possible now. */
  size_t nc = hfc_mesh_n_corners(m);
  for (size_t f = 0, c = 0; c < nc; c++) {
    while (m->face_offsets[f + 1] <= c) f++;
    if (m->face_vertices[c] >= m->n_vertices)
      return fail(P, HFC_ERANGE, 0, "face %zu has vertex index %u out of range (%zu vertices)", f,
                  m->face_vertices[c], m->n_vertices);
  }
  return HFC_OK;
}

int hfc_ply_parse(const void *buf, size_t n, const char *label, hfc_mesh **out) {
  *out = NULL;
  if (!label) label = "<memory>";
  ply_parser P;
  memset(&P, 0, sizeof P);
  P.label = label;
  P.buf = buf;
  P.n = n;
  P.m = calloc(1, sizeof *P.m);
  if (!P.m) return hfc_error_set(HFC_ENOMEM, "out of memory");
  hfc__c_locale loc;
  int rc = hfc__c_locale_begin(&loc);
  if (rc == HFC_OK) rc = parse(&P);
  hfc__c_locale_end(&loc);
  if (rc == HFC_OK && !P.m->positions && !HFC_NEW_ARRAY(P.m->positions, 0)) rc = HFC_ENOMEM;
  rc = hfc__enomem_name_file(rc, label);
  for (size_t i = 0; i < P.n_elems; i++) free(P.elems[i].props);
  free(P.elems);
  free(P.fv);
  free(P.ftc);
  free(P.tc);
  if (rc < 0) {
    hfc_mesh_free(P.m);
    return rc;
  }
  *out = P.m;
  return HFC_OK;
}

int hfc_ply_read(const char *path, hfc_mesh **out) {
  return hfc__mesh_read_file(path, hfc_ply_parse, out);
}

/* ---------------------------------------------------------------- write */

typedef struct wbuf {
  FILE *fp;
  uint8_t data[1 << 16];
  size_t n;
  int err;
} wbuf;

static void wflush(wbuf *w) {
  if (w->n && fwrite(w->data, 1, w->n, w->fp) != w->n) w->err = 1;
  w->n = 0;
}
static inline void wbytes(wbuf *w, const void *p, size_t k) {
  if (w->n + k > sizeof w->data) wflush(w);
  memcpy(w->data + w->n, p, k);
  w->n += k;
}
static inline void w32(wbuf *w, uint32_t v) {
  uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
  wbytes(w, b, 4);
}
static inline void wf32(wbuf *w, float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  w32(w, u);
}
static inline void wcount(wbuf *w, uint32_t v, int wide) {
  if (wide)
    w32(w, v);
  else {
    uint8_t b = (uint8_t)v;
    wbytes(w, &b, 1);
  }
}

int hfc_ply_write_fp(FILE *fp, const char *label, const hfc_mesh *m, hfc_ply_format fmt) {
  HFC_FORWARD_IF_ERROR(hfc_mesh_validate(m, label));
  int ascii = fmt == HFC_PLY_ASCII;
  int has_tc = m->face_texcoords && m->n_texcoords && m->n_faces;
  uint32_t max_face = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (hfc_mesh_face_size(m, f) > max_face) max_face = hfc_mesh_face_size(m, f);
  int wide_vi = max_face > 255, wide_tc = 2 * (uint64_t)max_face > 255;
  hfc__c_locale loc;
  HFC_FORWARD_IF_ERROR(hfc__c_locale_begin(&loc));
  fprintf(fp, "ply\nformat %s 1.0\ncomment written by hifecap\nelement vertex %zu\n",
          ascii ? "ascii" : "binary_little_endian", m->n_vertices);
  fputs("property float x\nproperty float y\nproperty float z\n", fp);
  if (m->normals) fputs("property float nx\nproperty float ny\nproperty float nz\n", fp);
  if (m->uvs) fputs("property float u\nproperty float v\n", fp);
  if (m->colors) {
    fputs("property uchar red\nproperty uchar green\nproperty uchar blue\n", fp);
    if (m->has_alpha) fputs("property uchar alpha\n", fp);
  }
  if (m->n_faces) {
    fprintf(fp, "element face %zu\nproperty list %s %s vertex_indices\n", m->n_faces,
            wide_vi ? "uint" : "uchar", m->n_vertices > INT32_MAX ? "uint" : "int");
    if (has_tc) fprintf(fp, "property list %s float texcoord\n", wide_tc ? "uint" : "uchar");
  }
  fputs("end_header\n", fp);
  int err = 0;
  if (ascii) {
    for (size_t i = 0; i < m->n_vertices && !err; i++) {
      const float *p = m->positions + 3 * i;
      fprintf(fp, "%.9g %.9g %.9g", p[0], p[1], p[2]);
      if (m->normals)
        fprintf(fp, " %.9g %.9g %.9g", m->normals[3 * i], m->normals[3 * i + 1],
                m->normals[3 * i + 2]);
      if (m->uvs) fprintf(fp, " %.9g %.9g", m->uvs[2 * i], m->uvs[2 * i + 1]);
      if (m->colors) {
        const uint8_t *c = m->colors + 4 * i;
        fprintf(fp, " %u %u %u", c[0], c[1], c[2]);
        if (m->has_alpha) fprintf(fp, " %u", c[3]);
      }
      err = fputc('\n', fp) == EOF;
    }
    for (size_t f = 0; f < m->n_faces && !err; f++) {
      uint32_t a = m->face_offsets[f], b = m->face_offsets[f + 1];
      fprintf(fp, "%u", b - a);
      for (uint32_t c = a; c < b; c++) fprintf(fp, " %u", m->face_vertices[c]);
      if (has_tc) {
        fprintf(fp, " %u", 2 * (b - a));
        for (uint32_t c = a; c < b; c++) {
          uint32_t t = m->face_texcoords[c];
          float u = t == HFC_MESH_NONE ? 0.0f : m->texcoords[2 * t];
          float v = t == HFC_MESH_NONE ? 0.0f : m->texcoords[2 * t + 1];
          fprintf(fp, " %.9g %.9g", u, v);
        }
      }
      err = fputc('\n', fp) == EOF;
    }
  } else {
    wbuf *w = malloc(sizeof *w);
    if (!w) {
      hfc__c_locale_end(&loc);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
    }
    w->fp = fp;
    w->n = 0;
    w->err = 0;
    for (size_t i = 0; i < m->n_vertices; i++) {
      for (int k = 0; k < 3; k++) wf32(w, m->positions[3 * i + k]);
      if (m->normals)
        for (int k = 0; k < 3; k++) wf32(w, m->normals[3 * i + k]);
      if (m->uvs)
        for (int k = 0; k < 2; k++) wf32(w, m->uvs[2 * i + k]);
      if (m->colors) wbytes(w, m->colors + 4 * i, m->has_alpha ? 4 : 3);
    }
    for (size_t f = 0; f < m->n_faces; f++) {
      uint32_t a = m->face_offsets[f], b = m->face_offsets[f + 1];
      wcount(w, b - a, wide_vi);
      for (uint32_t c = a; c < b; c++) w32(w, m->face_vertices[c]);
      if (has_tc) {
        wcount(w, 2 * (b - a), wide_tc);
        for (uint32_t c = a; c < b; c++) {
          uint32_t t = m->face_texcoords[c];
          wf32(w, t == HFC_MESH_NONE ? 0.0f : m->texcoords[2 * t]);
          wf32(w, t == HFC_MESH_NONE ? 0.0f : m->texcoords[2 * t + 1]);
        }
      }
    }
    wflush(w);
    err = w->err;
    free(w);
  }
  hfc__c_locale_end(&loc);
  if (err || ferror(fp)) return hfc_error_set(HFC_EIO, "%s: cannot write output", label);
  return HFC_OK;
}

int hfc_ply_write(const char *path, const hfc_mesh *m, hfc_ply_format fmt) {
  hfc_atomic_file *f;
  HFC_FORWARD_IF_ERROR(hfc_atomic_open(path, &f));
  int rc = hfc_ply_write_fp(hfc_atomic_fp(f), path, m, fmt);
  if (rc < 0) {
    hfc_atomic_abort(f);
    return rc;
  }
  return hfc_atomic_commit(f);
}
