/* OBJ reader and writer. The reader walks logical lines (joining backslash continuations in
 * a scratch buffer), dispatches on the first word and grows its arrays by doubling; group
 * names go through a small hash table so that files with many groups stay linear. */
#include "io/hfc_obj.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "io/hfc_textscan.h"

typedef struct vec {
  void *data;
  size_t n, cap; /* in elements */
} vec;

/* Room for `more` elements of elem bytes. */
static int vec_reserve(vec *v, size_t more, size_t elem) {
  if (more <= v->cap - v->n) return HFC_OK;
  size_t nc = v->cap ? v->cap : 256;
  while (nc - v->n < more) {
    if (nc > SIZE_MAX / 2) return hfc_error_set(HFC_ENOMEM, "too many elements");
    nc *= 2;
  }
  void *nd = hfc_realloc_array(v->data, nc, elem);
  if (!nd) return HFC_ENOMEM;
  v->data = nd;
  v->cap = nc;
  return HFC_OK;
}

typedef struct obj_parser {
  const char *label;
  size_t line;
  vec pos, col, tex, nrm;     /* float x3, uint8 x4, float x2, float x3 */
  vec offsets, fv, ftc, fnrm; /* uint32 */
  vec face_groups;            /* uint32 */
  int have_col, have_ftc, have_fnrm;
  /* Groups: names in order, plus an open-addressing table of indices + 1 (0 = empty). */
  char **names;
  size_t n_names, cap_names;
  uint32_t *table;
  size_t table_size;
  int saw_group_statement;
  int64_t cur_group; /* -1 until the first face or group statement */
  char *scratch;     /* joined continuation lines */
  size_t scratch_cap;
} obj_parser;

__attribute__((format(printf, 3, 4))) static int fail(const obj_parser *P, int code,
                                                      const char *fmt, ...) {
  char msg[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return hfc_error_set(code, "%s:%zu: %s", P->label, P->line, msg);
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/* Next word of [*s, e); a word starting with '#' ends the line. */
static int next_word(const char **s, const char *e, const char **w, size_t *wl) {
  const char *p = *s;
  while (p < e && is_space(*p)) p++;
  if (p == e || *p == '#') {
    *s = e;
    return 0;
  }
  const char *q = p;
  while (q < e && !is_space(*q)) q++;
  *w = p;
  *wl = (size_t)(q - p);
  *s = q;
  return 1;
}

static int word_is(const char *w, size_t wl, const char *lit) {
  return strlen(lit) == wl && memcmp(w, lit, wl) == 0;
}

static uint64_t hash_name(const char *s, size_t n) {
  uint64_t h = 1469598103934665603ULL; /* FNV-1a */
  for (size_t i = 0; i < n; i++) h = (h ^ (uint8_t)s[i]) * 1099511628211ULL;
  return h;
}

/* Index of group name [w, w + wl), created on first use. */
static int64_t group_index(obj_parser *P, const char *w, size_t wl) {
  if (P->n_names + 1 > P->table_size / 2) {
    size_t ns = P->table_size ? P->table_size * 2 : 64;
    uint32_t *nt = hfc_calloc_array(ns, sizeof *nt);
    if (!nt) return HFC_ENOMEM;
    for (size_t i = 0; i < P->n_names; i++) {
      size_t h = (size_t)hash_name(P->names[i], strlen(P->names[i])) & (ns - 1);
      while (nt[h]) h = (h + 1) & (ns - 1);
      nt[h] = (uint32_t)(i + 1);
    }
    free(P->table);
    P->table = nt;
    P->table_size = ns;
  }
  size_t mask = P->table_size - 1, h = (size_t)hash_name(w, wl) & mask;
  for (; P->table[h]; h = (h + 1) & mask) {
    const char *nm = P->names[P->table[h] - 1];
    if (strlen(nm) == wl && memcmp(nm, w, wl) == 0) return P->table[h] - 1;
  }
  if (P->n_names >= HFC_MESH_MAX_COUNT) return fail(P, HFC_EUNSUPPORTED, "too many groups");
  if (P->n_names == P->cap_names) {
    size_t nc = P->cap_names ? 2 * P->cap_names : 16;
    char **nn = hfc_realloc_array(P->names, nc, sizeof *nn);
    if (!nn) return HFC_ENOMEM;
    P->names = nn;
    P->cap_names = nc;
  }
  char *copy = hfc_malloc_array(wl + 1, 1);
  if (!copy) return HFC_ENOMEM;
  memcpy(copy, w, wl);
  copy[wl] = 0;
  P->names[P->n_names] = copy;
  P->table[h] = (uint32_t)(P->n_names + 1);
  return (int64_t)P->n_names++;
}

static int parse_numbers(obj_parser *P, const char *s, const char *e, double *v, int max,
                         int *count) {
  const char *w;
  size_t wl;
  char tmp[48];
  int k = 0;
  while (next_word(&s, e, &w, &wl)) {
    if (k == max) return fail(P, HFC_EFORMAT, "too many numbers (at most %d)", max);
    if (hfc__parse_double(w, wl, &v[k]) < 0)
      return fail(P, HFC_EFORMAT, "bad number '%s'", hfc__show_token(w, wl, tmp));
    k++;
  }
  *count = k;
  return HFC_OK;
}

static int finite_float(double v) { return isfinite(v) && fabs(v) <= FLT_MAX; }

static int stmt_v(obj_parser *P, const char *s, const char *e) {
  double v[7];
  int k;
  HFC_FORWARD_IF_ERROR(parse_numbers(P, s, e, v, 7, &k));
  if (k != 3 && k != 4 && k != 6)
    return fail(P, HFC_EFORMAT, "'v' needs 3, 4 or 6 numbers, found %d", k);
  size_t i = P->pos.n;
  if (i >= HFC_MESH_MAX_COUNT) return fail(P, HFC_EUNSUPPORTED, "too many vertices");
  for (int j = 0; j < 3; j++)
    if (!finite_float(v[j]))
      return fail(P, HFC_ERANGE, "vertex %zu has a non-finite coordinate", i);
  HFC_FORWARD_IF_ERROR(vec_reserve(&P->pos, 1, 3 * sizeof(float)));
  float *p = (float *)P->pos.data + 3 * i;
  for (int j = 0; j < 3; j++) p[j] = (float)v[j];
  P->pos.n++;
  if (k == 6 && !P->have_col) {
    /* First coloured vertex: the ones before it are white. */
    P->have_col = 1;
    HFC_FORWARD_IF_ERROR(vec_reserve(&P->col, P->pos.cap, 4));
    memset(P->col.data, 255, 4 * i);
    P->col.n = i;
  }
  if (P->have_col) {
    HFC_FORWARD_IF_ERROR(vec_reserve(&P->col, 1, 4));
    uint8_t *c = (uint8_t *)P->col.data + 4 * i;
    for (int j = 0; j < 3; j++) {
      double x = k == 6 ? v[3 + j] * 255.0 : 255.0;
      c[j] = !(x > 0) ? 0 : x >= 255 ? 255 : (uint8_t)lrint(x);
    }
    c[3] = 255;
    P->col.n++;
  }
  return HFC_OK;
}

static int stmt_vt(obj_parser *P, const char *s, const char *e) {
  double v[3] = {0, 0, 0};
  int k;
  HFC_FORWARD_IF_ERROR(parse_numbers(P, s, e, v, 3, &k));
  if (k < 1) return fail(P, HFC_EFORMAT, "'vt' needs 1 to 3 numbers, found none");
  if (!finite_float(v[0]) || !finite_float(v[1]))
    return fail(P, HFC_ERANGE, "texture coordinate %zu is not finite", P->tex.n);
  if (P->tex.n >= HFC_MESH_MAX_COUNT)
    return fail(P, HFC_EUNSUPPORTED, "too many texture coordinates");
  HFC_FORWARD_IF_ERROR(vec_reserve(&P->tex, 1, 2 * sizeof(float)));
  float *t = (float *)P->tex.data + 2 * P->tex.n++;
  t[0] = (float)v[0];
  t[1] = (float)v[1];
  return HFC_OK;
}

static int stmt_vn(obj_parser *P, const char *s, const char *e) {
  double v[3];
  int k;
  HFC_FORWARD_IF_ERROR(parse_numbers(P, s, e, v, 3, &k));
  if (k != 3) return fail(P, HFC_EFORMAT, "'vn' needs 3 numbers, found %d", k);
  for (int j = 0; j < 3; j++)
    if (!finite_float(v[j])) return fail(P, HFC_ERANGE, "normal %zu is not finite", P->nrm.n);
  if (P->nrm.n >= HFC_MESH_MAX_COUNT) return fail(P, HFC_EUNSUPPORTED, "too many normals");
  HFC_FORWARD_IF_ERROR(vec_reserve(&P->nrm, 1, 3 * sizeof(float)));
  float *t = (float *)P->nrm.data + 3 * P->nrm.n++;
  for (int j = 0; j < 3; j++) t[j] = (float)v[j];
  return HFC_OK;
}

/* Resolves a 1-based or negative OBJ index against the n elements defined so far. */
static int resolve(obj_parser *P, const char *w, size_t wl, size_t n, const char *what,
                   const char *plural, uint32_t *out) {
  int64_t i;
  char tmp[48];
  if (hfc__parse_int64(w, wl, &i) < 0)
    return fail(P, HFC_EFORMAT, "bad %s index '%s'", what, hfc__show_token(w, wl, tmp));
  int64_t r = i > 0 ? i - 1 : (int64_t)n + i;
  if (i == 0 || r < 0 || r >= (int64_t)n)
    return fail(P, HFC_ERANGE, "%s index %lld out of range (%zu %s)", what, (long long)i, n,
                plural);
  *out = (uint32_t)r;
  return HFC_OK;
}

/* A new per-corner stream: the corners before its first use have none. */
static int start_stream(vec *v, size_t n_corners) {
  HFC_FORWARD_IF_ERROR(vec_reserve(v, n_corners + 16, sizeof(uint32_t)));
  uint32_t *d = v->data;
  for (size_t i = 0; i < n_corners; i++) d[i] = HFC_MESH_NONE;
  v->n = n_corners;
  return HFC_OK;
}

static int stmt_f(obj_parser *P, const char *s, const char *e) {
  const char *w;
  size_t wl;
  char tmp[48];
  size_t c0 = P->fv.n;
  if (P->offsets.n == 0) {
    HFC_FORWARD_IF_ERROR(vec_reserve(&P->offsets, 1, sizeof(uint32_t)));
    ((uint32_t *)P->offsets.data)[P->offsets.n++] = 0;
  }
  while (next_word(&s, e, &w, &wl)) {
    const char *s1 = memchr(w, '/', wl), *s2 = NULL;
    size_t l0 = s1 ? (size_t)(s1 - w) : wl;
    if (s1) s2 = memchr(s1 + 1, '/', (size_t)(w + wl - s1 - 1));
    const char *pt = s1 ? s1 + 1 : NULL;
    size_t lt = s1 ? (size_t)((s2 ? s2 : w + wl) - pt) : 0;
    const char *pn = s2 ? s2 + 1 : NULL;
    size_t ln = s2 ? (size_t)(w + wl - pn) : 0;
    if (l0 == 0 || (s1 && !s2 && lt == 0) || (s2 && ln == 0) || (pn && memchr(pn, '/', ln)))
      return fail(P, HFC_EFORMAT, "bad face corner '%s'", hfc__show_token(w, wl, tmp));
    if (P->fv.n >= HFC_MESH_MAX_COUNT) return fail(P, HFC_EUNSUPPORTED, "too many face corners");
    uint32_t vi, ti = HFC_MESH_NONE, ni = HFC_MESH_NONE;
    HFC_FORWARD_IF_ERROR(resolve(P, w, l0, P->pos.n, "face", "vertices", &vi));
    if (lt)
      HFC_FORWARD_IF_ERROR(
          resolve(P, pt, lt, P->tex.n, "texture coordinate", "texture coordinates", &ti));
    if (ln) HFC_FORWARD_IF_ERROR(resolve(P, pn, ln, P->nrm.n, "normal", "normals", &ni));
    HFC_FORWARD_IF_ERROR(vec_reserve(&P->fv, 1, sizeof(uint32_t)));
    size_t c = P->fv.n++;
    ((uint32_t *)P->fv.data)[c] = vi;
    if (ti != HFC_MESH_NONE && !P->have_ftc) {
      P->have_ftc = 1;
      HFC_FORWARD_IF_ERROR(start_stream(&P->ftc, c));
    }
    if (ni != HFC_MESH_NONE && !P->have_fnrm) {
      P->have_fnrm = 1;
      HFC_FORWARD_IF_ERROR(start_stream(&P->fnrm, c));
    }
    if (P->have_ftc) {
      HFC_FORWARD_IF_ERROR(vec_reserve(&P->ftc, 1, sizeof(uint32_t)));
      ((uint32_t *)P->ftc.data)[P->ftc.n++] = ti;
    }
    if (P->have_fnrm) {
      HFC_FORWARD_IF_ERROR(vec_reserve(&P->fnrm, 1, sizeof(uint32_t)));
      ((uint32_t *)P->fnrm.data)[P->fnrm.n++] = ni;
    }
  }
  size_t k = P->fv.n - c0;
  if (k < 3) return fail(P, HFC_EFORMAT, "face has %zu vertices (at least 3 needed)", k);
  if (P->cur_group < 0) {
    int64_t g = group_index(P, "", 0);
    if (g < 0) return (int)g;
    P->cur_group = g;
  }
  HFC_FORWARD_IF_ERROR(vec_reserve(&P->offsets, 1, sizeof(uint32_t)));
  HFC_FORWARD_IF_ERROR(vec_reserve(&P->face_groups, 1, sizeof(uint32_t)));
  ((uint32_t *)P->offsets.data)[P->offsets.n++] = (uint32_t)P->fv.n;
  ((uint32_t *)P->face_groups.data)[P->face_groups.n++] = (uint32_t)P->cur_group;
  return HFC_OK;
}

static int stmt_group(obj_parser *P, const char *s, const char *e) {
  const char *w = "";
  size_t wl = 0;
  next_word(&s, e, &w, &wl);
  int64_t g = group_index(P, w, wl);
  if (g < 0) return (int)g;
  P->cur_group = g;
  P->saw_group_statement = 1;
  return HFC_OK;
}

static int statement(obj_parser *P, const char *s, const char *e) {
  const char *w;
  size_t wl;
  /* A NUL would cut group names short (two equal C strings for different names). */
  if (memchr(s, 0, (size_t)(e - s))) return fail(P, HFC_EFORMAT, "not a text OBJ file (NUL byte)");
  if (!next_word(&s, e, &w, &wl)) return HFC_OK;
  for (size_t i = 0; i < wl; i++) {
    unsigned char c = (unsigned char)w[i];
    if (c < 0x20 || c >= 0x7f) return fail(P, HFC_EFORMAT, "not a text OBJ file");
  }
  if (word_is(w, wl, "v")) return stmt_v(P, s, e);
  if (word_is(w, wl, "vt")) return stmt_vt(P, s, e);
  if (word_is(w, wl, "vn")) return stmt_vn(P, s, e);
  if (word_is(w, wl, "f")) return stmt_f(P, s, e);
  if (word_is(w, wl, "g") || word_is(w, wl, "o")) return stmt_group(P, s, e);
  return HFC_OK; /* usemtl, mtllib, s, l, p, vp, ...: not kept */
}

static int parse(obj_parser *P, const char *b, size_t n) {
  size_t pos = 0;
  P->line = 0;
  if (n >= 3 && memcmp(b, "\xEF\xBB\xBF", 3) == 0) pos = 3; /* UTF-8 byte order mark */
  while (pos < n) {
    size_t first_line = P->line + 1;
    const char *nl = memchr(b + pos, '\n', n - pos);
    size_t end = nl ? (size_t)(nl - b) : n;
    P->line++;
    size_t e = end;
    while (e > pos && (b[e - 1] == '\r')) e--;
    if (e > pos && b[e - 1] == '\\' && nl) {
      /* Continuation: join physical lines, each backslash becoming a space. */
      size_t len = 0;
      for (;;) {
        size_t part = e - pos;
        if (len + part + 1 > P->scratch_cap) {
          size_t nc = P->scratch_cap ? P->scratch_cap : 256;
          while (nc < len + part + 1) nc *= 2;
          char *ns = hfc_realloc_array(P->scratch, nc, 1);
          if (!ns) return HFC_ENOMEM;
          P->scratch = ns;
          P->scratch_cap = nc;
        }
        memcpy(P->scratch + len, b + pos, part);
        len += part;
        int more = part && P->scratch[len - 1] == '\\' && nl;
        if (more) P->scratch[len - 1] = ' ';
        pos = end + 1;
        if (!more || pos >= n) break;
        nl = memchr(b + pos, '\n', n - pos);
        end = nl ? (size_t)(nl - b) : n;
        P->line++;
        e = end;
        while (e > pos && (b[e - 1] == '\r')) e--;
      }
      size_t last_line = P->line;
      P->line = first_line;
      int rc = statement(P, P->scratch, P->scratch + len);
      P->line = last_line;
      HFC_FORWARD_IF_ERROR(rc);
      continue;
    }
    HFC_FORWARD_IF_ERROR(statement(P, b + pos, b + e));
    pos = end + 1;
  }
  return HFC_OK;
}

static void parser_free(obj_parser *P) {
  free(P->pos.data);
  free(P->col.data);
  free(P->tex.data);
  free(P->nrm.data);
  free(P->offsets.data);
  free(P->fv.data);
  free(P->ftc.data);
  free(P->fnrm.data);
  free(P->face_groups.data);
  for (size_t i = 0; i < P->n_names; i++) free(P->names[i]);
  free(P->names);
  free(P->table);
  free(P->scratch);
}

/* Moves the parsed arrays into a new mesh. */
static int build(obj_parser *P, hfc_mesh **out) {
  hfc_mesh *m = calloc(1, sizeof *m);
  if (!m) return HFC_ENOMEM;
  m->n_vertices = P->pos.n;
  m->positions = P->pos.data;
  P->pos.data = NULL;
  if (!m->positions && !HFC_NEW_ARRAY(m->positions, 0)) goto nomem;
  if (P->have_col) {
    m->colors = P->col.data;
    P->col.data = NULL;
  }
  m->n_faces = P->offsets.n ? P->offsets.n - 1 : 0;
  m->face_offsets = P->offsets.data;
  P->offsets.data = NULL;
  if (!m->face_offsets && !HFC_NEW_ZEROED(m->face_offsets, 1)) goto nomem;
  m->face_vertices = P->fv.data;
  P->fv.data = NULL;
  if (!m->face_vertices && !HFC_NEW_ARRAY(m->face_vertices, 0)) goto nomem;
  m->n_texcoords = P->tex.n;
  m->texcoords = P->tex.data;
  P->tex.data = NULL;
  m->n_obj_normals = P->nrm.n;
  m->obj_normals = P->nrm.data;
  P->nrm.data = NULL;
  if (P->have_ftc) {
    m->face_texcoords = P->ftc.data;
    P->ftc.data = NULL;
  }
  if (P->have_fnrm) {
    m->face_normals = P->fnrm.data;
    P->fnrm.data = NULL;
  }
  if (P->saw_group_statement && P->n_names) {
    m->n_groups = P->n_names;
    m->group_names = P->names;
    P->names = NULL;
    P->n_names = 0;
    m->face_groups = P->face_groups.data;
    P->face_groups.data = NULL;
    if (!m->face_groups && !HFC_NEW_ARRAY(m->face_groups, 0)) goto nomem;
  }
  *out = m;
  return HFC_OK;
nomem:
  hfc_mesh_free(m);
  return HFC_ENOMEM;
}

int hfc_obj_parse(const void *buf, size_t n, const char *label, hfc_mesh **out) {
  *out = NULL;
  if (!label) label = "<memory>";
  obj_parser P;
  memset(&P, 0, sizeof P);
  P.label = label;
  P.cur_group = -1;
  hfc__c_locale loc;
  int rc = hfc__c_locale_begin(&loc);
  if (rc == HFC_OK) rc = parse(&P, buf, n);
  hfc__c_locale_end(&loc);
  if (rc == HFC_OK) rc = build(&P, out);
  rc = hfc__enomem_name_file(rc, label);
  parser_free(&P);
  return rc;
}

int hfc_obj_read(const char *path, hfc_mesh **out) {
  return hfc__mesh_read_file(path, hfc_obj_parse, out);
}

/* ---------------------------------------------------------------- write */

static void write_group_name(FILE *fp, const char *name) {
  fputc('g', fp);
  if (!*name) {
    fputc('\n', fp);
    return;
  }
  fputc(' ', fp);
  /* What the reader would split, take as a comment or as a line continuation becomes '_'. */
  for (const char *p = name; *p; p++) {
    int bad = is_space(*p) || *p == '\n' || (p == name && *p == '#') || (p[1] == 0 && *p == '\\');
    fputc(bad ? '_' : *p, fp);
  }
  fputc('\n', fp);
}

int hfc_obj_write_fp(FILE *fp, const char *label, const hfc_mesh *m) {
  HFC_FORWARD_IF_ERROR(hfc_mesh_validate(m, label));
  /* Texcoords and normals: the per-corner pools (written even when no corner uses them), or
   * else, when there is no pool, one per vertex. */
  int tc_pool = m->n_texcoords > 0, tc_vertex = !tc_pool && !m->face_texcoords && m->uvs;
  int n_pool = m->n_obj_normals > 0, n_vertex = !n_pool && !m->face_normals && m->normals;
  hfc__c_locale loc;
  HFC_FORWARD_IF_ERROR(hfc__c_locale_begin(&loc));
  fprintf(fp, "# written by hifecap: %zu vertices, %zu faces\n", m->n_vertices, m->n_faces);
  for (size_t i = 0; i < m->n_vertices; i++) {
    const float *p = m->positions + 3 * i;
    fprintf(fp, "v %.9g %.9g %.9g", p[0], p[1], p[2]);
    if (m->colors) {
      const uint8_t *c = m->colors + 4 * i;
      fprintf(fp, " %.9g %.9g %.9g", c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
    }
    fputc('\n', fp);
  }
  if (tc_pool)
    for (size_t i = 0; i < m->n_texcoords; i++)
      fprintf(fp, "vt %.9g %.9g\n", m->texcoords[2 * i], m->texcoords[2 * i + 1]);
  if (tc_vertex)
    for (size_t i = 0; i < m->n_vertices; i++)
      fprintf(fp, "vt %.9g %.9g\n", m->uvs[2 * i], m->uvs[2 * i + 1]);
  const float *nsrc = n_pool ? m->obj_normals : n_vertex ? m->normals : NULL;
  size_t n_n = n_pool ? m->n_obj_normals : n_vertex ? m->n_vertices : 0;
  for (size_t i = 0; i < n_n; i++)
    fprintf(fp, "vn %.9g %.9g %.9g\n", nsrc[3 * i], nsrc[3 * i + 1], nsrc[3 * i + 2]);
  int64_t prev_group = -1;
  for (size_t f = 0; f < m->n_faces; f++) {
    if (m->face_groups && (int64_t)m->face_groups[f] != prev_group) {
      prev_group = m->face_groups[f];
      write_group_name(fp, m->group_names[prev_group]);
    }
    fputc('f', fp);
    for (uint32_t c = m->face_offsets[f]; c < m->face_offsets[f + 1]; c++) {
      uint32_t v = m->face_vertices[c];
      uint32_t t = m->face_texcoords ? m->face_texcoords[c] : tc_vertex ? v : HFC_MESH_NONE;
      uint32_t n = m->face_normals ? m->face_normals[c] : n_vertex ? v : HFC_MESH_NONE;
      fprintf(fp, " %u", v + 1);
      if (t != HFC_MESH_NONE) fprintf(fp, "/%u", t + 1);
      if (n != HFC_MESH_NONE) fprintf(fp, t != HFC_MESH_NONE ? "/%u" : "//%u", n + 1);
    }
    fputc('\n', fp);
  }
  hfc__c_locale_end(&loc);
  if (ferror(fp)) return hfc_error_set(HFC_EIO, "%s: cannot write output", label);
  return HFC_OK;
}

int hfc_obj_write(const char *path, const hfc_mesh *m) {
  hfc_atomic_file *f;
  HFC_FORWARD_IF_ERROR(hfc_atomic_open(path, &f));
  int rc = hfc_obj_write_fp(hfc_atomic_fp(f), path, m);
  if (rc < 0) {
    hfc_atomic_abort(f);
    return rc;
  }
  return hfc_atomic_commit(f);
}
