/* COLMAP model I/O. Outline:
 *  - parsing turns bytes into the model arrays and checks only syntax (numbers, counts, model
 *    names), recording each element's line (text) or byte offset (binary);
 *  - one set of semantic checks (check_cameras / check_images / check_points) then runs on the
 *    arrays, for parsed files (messages with the line) and for models built in memory before
 *    writing (messages with the element's index);
 *  - writing serialises each file into memory, then writes it atomically.
 * Layouts follow COLMAP 3.8 src/base/reconstruction.cc (Read/Write*Text, Read/Write*Binary),
 * checked against the colmap binary (tests/cli/test_colmap_compat.sh). */
#include "io/hfc_colmap.h"

#include <inttypes.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_path.h"

static const char *const FILE_BASE[3] = {"cameras", "images", "points3D"};

/* COLMAP's models this build does not support, so that a message can say "not supported"
 * rather than "unknown". Index = COLMAP model id. */
static const char *const COLMAP_MODEL_NAMES[] = {"SIMPLE_PINHOLE",
                                                 "PINHOLE",
                                                 "SIMPLE_RADIAL",
                                                 "RADIAL",
                                                 "OPENCV",
                                                 "OPENCV_FISHEYE",
                                                 "FULL_OPENCV",
                                                 "FOV",
                                                 "SIMPLE_RADIAL_FISHEYE",
                                                 "RADIAL_FISHEYE",
                                                 "THIN_PRISM_FISHEYE"};
#define N_COLMAP_MODELS ((int)(sizeof COLMAP_MODEL_NAMES / sizeof COLMAP_MODEL_NAMES[0]))
#define SUPPORTED_LIST "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV"

/* ---- model memory ---- */

static void clear_cameras(hfc_colmap_model *m) {
  free(m->cameras);
  m->cameras = NULL;
  m->n_cameras = 0;
}

static void clear_images(hfc_colmap_model *m) {
  for (size_t i = 0; i < m->n_images; i++) {
    free(m->images[i].name);
    free(m->images[i].points2d);
  }
  free(m->images);
  m->images = NULL;
  m->n_images = 0;
}

static void clear_points(hfc_colmap_model *m) {
  for (size_t i = 0; i < m->n_points3d; i++) free(m->points3d[i].track);
  free(m->points3d);
  m->points3d = NULL;
  m->n_points3d = 0;
}

int hfc_colmap_model_create(hfc_colmap_model **out) {
  *out = calloc(1, sizeof **out);
  HFC_RETURN_ERROR_IF(!*out, HFC_ENOMEM, "out of memory");
  return HFC_OK;
}

void hfc_colmap_model_free(hfc_colmap_model *m) {
  if (!m) return;
  clear_cameras(m);
  clear_images(m);
  clear_points(m);
  free(m);
}

long hfc_colmap_find_camera(const hfc_colmap_model *m, uint32_t camera_id) {
  for (size_t i = 0; i < m->n_cameras; i++)
    if (m->cameras[i].camera_id == camera_id) return (long)i;
  return -1;
}

long hfc_colmap_find_image(const hfc_colmap_model *m, uint32_t image_id) {
  for (size_t i = 0; i < m->n_images; i++)
    if (m->images[i].image_id == image_id) return (long)i;
  return -1;
}

/* Grows *arr (of elem bytes) so that it holds at least n + 1 elements. */
static int grow(void **arr, size_t *cap, size_t n, size_t elem) {
  if (n < *cap) return HFC_OK;
  size_t ncap = *cap ? *cap * 2 : 16;
  void *p = hfc_realloc_array(*arr, ncap, elem);
  if (!p) return HFC_ENOMEM;
  *arr = p;
  *cap = ncap;
  return HFC_OK;
}

/* ---- where an element came from, for messages ---- */

typedef struct where {
  const char *label;
  const size_t *lines; /* text: line of element i; binary: byte offset; NULL: in memory */
  int binary;
  const char *kind; /* "camera", "image", "point3D" */
  size_t count;
} where;

typedef struct {
  char s[4400];
} locbuf;

static const char *loc(const where *w, size_t i, locbuf *b) {
  if (w->lines && !w->binary)
    snprintf(b->s, sizeof b->s, "%s:%zu", w->label, w->lines[i]);
  else if (w->lines)
    snprintf(b->s, sizeof b->s, "%s: %s %zu of %zu (byte %zu)", w->label, w->kind, i + 1, w->count,
             w->lines[i]);
  else
    snprintf(b->s, sizeof b->s, "%s: %s %zu of %zu", w->label, w->kind, i + 1, w->count);
  return b->s;
}

/* "line 3" or "camera 1": where the first of two duplicates is. */
static const char *first_at(const where *w, size_t i, locbuf *b) {
  if (w->lines && !w->binary)
    snprintf(b->s, sizeof b->s, "line %zu", w->lines[i]);
  else
    snprintf(b->s, sizeof b->s, "%s %zu", w->kind, i + 1);
  return b->s;
}

/* ---- id indexes: sorted (id, position) pairs ---- */

typedef struct id_ent {
  uint64_t id;
  size_t idx;
} id_ent;

static int cmp_ent(const void *a, const void *b) {
  const id_ent *x = a, *y = b;
  if (x->id != y->id) return x->id < y->id ? -1 : 1;
  return x->idx < y->idx ? -1 : x->idx > y->idx;
}

/* Sorts e and finds the duplicate whose second occurrence comes first in the file:
 * *second = SIZE_MAX when there is none. */
static void sort_find_dup(id_ent *e, size_t n, size_t *first, size_t *second) {
  qsort(e, n, sizeof *e, cmp_ent);
  *first = *second = SIZE_MAX;
  size_t group = 0;
  for (size_t i = 1; i < n; i++) {
    if (e[i].id != e[i - 1].id) {
      group = i;
      continue;
    }
    if (e[i].idx < *second) {
      *second = e[i].idx;
      *first = e[group].idx;
    }
  }
}

static long find_ent(const id_ent *e, size_t n, uint64_t id) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    if (e[mid].id < id)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo < n && e[lo].id == id ? (long)e[lo].idx : -1;
}

static id_ent *camera_index(const hfc_colmap_model *m, size_t *dup1, size_t *dup2) {
  id_ent *e = hfc_malloc_array(m->n_cameras, sizeof *e);
  if (!e) return NULL;
  for (size_t i = 0; i < m->n_cameras; i++) e[i] = (id_ent){m->cameras[i].camera_id, i};
  sort_find_dup(e, m->n_cameras, dup1, dup2);
  return e;
}

static id_ent *image_index(const hfc_colmap_model *m, size_t *dup1, size_t *dup2) {
  id_ent *e = hfc_malloc_array(m->n_images, sizeof *e);
  if (!e) return NULL;
  for (size_t i = 0; i < m->n_images; i++) e[i] = (id_ent){m->images[i].image_id, i};
  sort_find_dup(e, m->n_images, dup1, dup2);
  return e;
}

static id_ent *point_index(const hfc_colmap_model *m, size_t *dup1, size_t *dup2) {
  id_ent *e = hfc_malloc_array(m->n_points3d, sizeof *e);
  if (!e) return NULL;
  for (size_t i = 0; i < m->n_points3d; i++)
    e[i] = (id_ent){(uint64_t)m->points3d[i].point3d_id, i};
  sort_find_dup(e, m->n_points3d, dup1, dup2);
  return e;
}

typedef struct name_ent {
  const char *name;
  size_t idx;
} name_ent;

static int cmp_name(const void *a, const void *b) {
  const name_ent *x = a, *y = b;
  int c = strcmp(x->name, y->name);
  if (c) return c;
  return x->idx < y->idx ? -1 : x->idx > y->idx;
}

/* ---- semantic checks ---- */

static int check_cameras(const hfc_colmap_model *m, const where *w) {
  locbuf b, b2;
  for (size_t i = 0; i < m->n_cameras; i++)
    HFC_FORWARD_IF_ERROR(hfc_camera_check(&m->cameras[i].cam, loc(w, i, &b)));
  size_t d1, d2;
  id_ent *e = camera_index(m, &d1, &d2);
  HFC_RETURN_ERROR_IF(!e, HFC_ENOMEM, "%s: out of memory", w->label);
  free(e);
  HFC_RETURN_ERROR_IF(d2 != SIZE_MAX, HFC_EFORMAT,
                      "%s: duplicate camera_id %" PRIu32 " (first at %s)", loc(w, d2, &b),
                      m->cameras[d2].camera_id, first_at(w, d1, &b2));
  return HFC_OK;
}

/* COLMAP reads a name up to the first space, so names with whitespace would not survive. */
static const char *bad_name(const char *s) {
  if (!*s) return "is empty";
  for (const unsigned char *p = (const unsigned char *)s; *p; p++)
    if (*p <= ' ' || *p == 0x7f) return "contains whitespace or a control character";
  return NULL;
}

static int check_images(const hfc_colmap_model *m, const where *w) {
  int rc = HFC_OK;
  locbuf b, b2;
  size_t d1, d2;
  name_ent *names = NULL;
  id_ent *im = NULL, *cams = camera_index(m, &d1, &d2);
  if (!cams) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  for (size_t i = 0; i < m->n_images; i++) {
    const hfc_colmap_image *g = &m->images[i];
    if (find_ent(cams, m->n_cameras, g->camera_id) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                    "%s: image_id %" PRIu32 " refers to camera_id %" PRIu32
                    ", which does not exist",
                    loc(w, i, &b), g->image_id, g->camera_id);
    double q[4] = {g->qvec[0], g->qvec[1], g->qvec[2], g->qvec[3]};
    int finite = 1;
    for (int k = 0; k < 4; k++) finite &= isfinite(g->qvec[k]);
    for (int k = 0; k < 3; k++) finite &= isfinite(g->tvec[k]);
    if (!finite)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: image_id %" PRIu32 ": pose is not finite",
                    loc(w, i, &b), g->image_id);
    if (hfc_rot_quat_normalize(q) != HFC_OK)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: image_id %" PRIu32 ": quaternion has zero norm",
                    loc(w, i, &b), g->image_id);
    const char *why = g->name ? bad_name(g->name) : "is missing";
    if (why)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: image_id %" PRIu32 ": name %s", loc(w, i, &b),
                    g->image_id, why);
    if (g->n_points2d > UINT32_MAX)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: image_id %" PRIu32 ": more than 2^32 2D points",
                    loc(w, i, &b), g->image_id);
    for (size_t k = 0; k < g->n_points2d; k++) {
      const hfc_colmap_point2d *p = &g->points2d[k];
      if (!isfinite(p->x) || !isfinite(p->y))
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: image_id %" PRIu32 ": point2D %zu is not finite",
                      loc(w, i, &b), g->image_id, k);
      if (p->point3d_id < -1)
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                      "%s: image_id %" PRIu32
                      ": point2D %zu has "
                      "point3D_id %" PRId64 " (only -1 means none)",
                      loc(w, i, &b), g->image_id, k, p->point3d_id);
    }
  }
  im = image_index(m, &d1, &d2);
  if (!im) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  if (d2 != SIZE_MAX)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: duplicate image_id %" PRIu32 " (first at %s)",
                  loc(w, d2, &b), m->images[d2].image_id, first_at(w, d1, &b2));
  names = hfc_malloc_array(m->n_images, sizeof *names);
  if (!names) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  for (size_t i = 0; i < m->n_images; i++) names[i] = (name_ent){m->images[i].name, i};
  qsort(names, m->n_images, sizeof *names, cmp_name);
  size_t first = SIZE_MAX, second = SIZE_MAX, group = 0;
  for (size_t i = 1; i < m->n_images; i++) {
    if (strcmp(names[i].name, names[i - 1].name)) {
      group = i;
      continue;
    }
    if (names[i].idx < second) {
      second = names[i].idx;
      first = names[group].idx;
    }
  }
  if (second != SIZE_MAX)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: duplicate image name %s (first at %s)",
                  loc(w, second, &b), m->images[second].name, first_at(w, first, &b2));
out:
  free(cams);
  free(im);
  free(names);
  return rc;
}

/* Tracks and 2D points must describe the same correspondences. A byte per 2D point marks
 * those seen in some track, which catches a track element listed twice and a 2D point whose
 * point3D does not list it. */
static int check_points(const hfc_colmap_model *m, const where *w) {
  int rc = HFC_OK;
  locbuf b, b2;
  size_t d1, d2;
  id_ent *pts = NULL, *ims = NULL;
  size_t *offset = NULL;
  unsigned char *seen = NULL;
  for (size_t i = 0; i < m->n_points3d; i++) {
    const hfc_colmap_point3d *p = &m->points3d[i];
    if (p->point3d_id < 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: point3D_id %" PRId64 " is negative", loc(w, i, &b),
                    p->point3d_id);
    if (!isfinite(p->xyz[0]) || !isfinite(p->xyz[1]) || !isfinite(p->xyz[2]) || !isfinite(p->error))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: point3D_id %" PRId64 " is not finite", loc(w, i, &b),
                    p->point3d_id);
  }
  pts = point_index(m, &d1, &d2);
  if (!pts) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  if (d2 != SIZE_MAX)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: duplicate point3D_id %" PRId64 " (first at %s)",
                  loc(w, d2, &b), m->points3d[d2].point3d_id, first_at(w, d1, &b2));
  ims = image_index(m, &d1, &d2);
  offset = hfc_malloc_array(m->n_images + 1, sizeof *offset);
  if (!ims || !offset) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  offset[0] = 0;
  for (size_t i = 0; i < m->n_images; i++) offset[i + 1] = offset[i] + m->images[i].n_points2d;
  seen = hfc_calloc_array(offset[m->n_images], 1);
  if (!seen) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  for (size_t i = 0; i < m->n_points3d; i++) {
    const hfc_colmap_point3d *p = &m->points3d[i];
    for (size_t k = 0; k < p->track_length; k++) {
      const hfc_colmap_track_elem *t = &p->track[k];
      long gi = find_ent(ims, m->n_images, t->image_id);
      if (gi < 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: point3D_id %" PRId64
                      ": track refers to "
                      "image_id %" PRIu32 ", which does not exist",
                      loc(w, i, &b), p->point3d_id, t->image_id);
      const hfc_colmap_image *g = &m->images[gi];
      if (t->point2d_idx >= g->n_points2d)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: point3D_id %" PRId64
                      ": track refers to "
                      "point2D %" PRIu32 " of image_id %" PRIu32 ", which has %zu 2D points",
                      loc(w, i, &b), p->point3d_id, t->point2d_idx, t->image_id, g->n_points2d);
      if (g->points2d[t->point2d_idx].point3d_id != p->point3d_id)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: point3D_id %" PRId64
                      ": track lists "
                      "(%" PRIu32 ", %" PRIu32 "), but that 2D point refers to point3D_id %" PRId64,
                      loc(w, i, &b), p->point3d_id, t->image_id, t->point2d_idx,
                      g->points2d[t->point2d_idx].point3d_id);
      unsigned char *s = &seen[offset[gi] + t->point2d_idx];
      if (*s)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: point3D_id %" PRId64 ": track lists (%" PRIu32 ", %" PRIu32 ") twice",
                      loc(w, i, &b), p->point3d_id, t->image_id, t->point2d_idx);
      *s = 1;
    }
  }
  for (size_t gi = 0; gi < m->n_images; gi++) {
    const hfc_colmap_image *g = &m->images[gi];
    for (size_t k = 0; k < g->n_points2d; k++) {
      int64_t id = g->points2d[k].point3d_id;
      if (id < 0 || seen[offset[gi] + k]) continue;
      long pi = find_ent(pts, m->n_points3d, (uint64_t)id);
      if (pi < 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: no point3D_id %" PRId64
                      ", which point2D %zu "
                      "of image_id %" PRIu32 " refers to",
                      w->label, id, k, g->image_id);
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                    "%s: point3D_id %" PRId64 ": track lacks (%" PRIu32
                    ", %zu), whose 2D point refers to it",
                    loc(w, (size_t)pi, &b), id, g->image_id, k);
    }
  }
out:
  free(pts);
  free(ims);
  free(offset);
  free(seen);
  return rc;
}

int hfc_colmap_model_check(const hfc_colmap_model *m, const char *label) {
  where wc = {label, NULL, 0, "camera", m->n_cameras};
  where wi = {label, NULL, 0, "image", m->n_images};
  where wp = {label, NULL, 0, "point3D", m->n_points3d};
  HFC_FORWARD_IF_ERROR(check_cameras(m, &wc));
  HFC_FORWARD_IF_ERROR(check_images(m, &wi));
  return check_points(m, &wp);
}

/* ---- text lexer ---- */

typedef struct lexer {
  const char *buf;
  size_t n, pos;
  const char *label;
  size_t line_no;
  const char *cur, *end; /* unread rest of the current line */
  locale_t c_locale;     /* strtod_l: numbers never depend on LC_NUMERIC */
} lexer;

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/* Next raw line. 1: got one; 0: end of input; < 0: error. */
static int lex_line(lexer *L) {
  if (L->pos >= L->n) return 0;
  const char *s = L->buf + L->pos;
  size_t rest = L->n - L->pos;
  const char *nl = memchr(s, '\n', rest);
  size_t len = nl ? (size_t)(nl - s) : rest;
  L->pos += len + (nl ? 1 : 0);
  L->line_no++;
  HFC_RETURN_ERROR_IF(len > HFC_COLMAP_MAX_LINE, HFC_EFORMAT, "%s:%zu: line longer than %zu bytes",
                      L->label, L->line_no, HFC_COLMAP_MAX_LINE);
  HFC_RETURN_ERROR_IF(memchr(s, '\0', len), HFC_EFORMAT, "%s:%zu: NUL byte in a text file",
                      L->label, L->line_no);
  L->cur = s;
  L->end = s + len;
  return 1;
}

/* Next line that is neither blank nor a '#' comment. */
static int lex_data_line(lexer *L) {
  for (;;) {
    int rc = lex_line(L);
    if (rc <= 0) return rc;
    while (L->cur < L->end && is_space(*L->cur)) L->cur++;
    if (L->cur < L->end && *L->cur != '#') return 1;
  }
}

/* Next token of the current line: 1 with (*tok, *len), or 0 at the end of the line. */
static int lex_token(lexer *L, const char **tok, size_t *len) {
  while (L->cur < L->end && is_space(*L->cur)) L->cur++;
  if (L->cur >= L->end) return 0;
  const char *s = L->cur;
  while (L->cur < L->end && !is_space(*L->cur)) L->cur++;
  *tok = s;
  *len = (size_t)(L->cur - s);
  return 1;
}

static size_t count_tokens(const lexer *L) {
  size_t n = 0;
  for (const char *p = L->cur; p < L->end;) {
    while (p < L->end && is_space(*p)) p++;
    if (p >= L->end) break;
    n++;
    while (p < L->end && !is_space(*p)) p++;
  }
  return n;
}

#define TOKFMT "\"%.*s%s\""
#define TOKARG(t, n) (int)((n) > 40 ? 40 : (n)), (t), ((n) > 40 ? "..." : "")

static int lex_need(lexer *L, const char *what, const char **t, size_t *n) {
  HFC_RETURN_ERROR_IF(!lex_token(L, t, n), HFC_EFORMAT, "%s:%zu: missing %s", L->label, L->line_no,
                      what);
  return HFC_OK;
}

static int lex_double(lexer *L, const char *what, double *out) {
  const char *t;
  size_t n;
  HFC_FORWARD_IF_ERROR(lex_need(L, what, &t, &n));
  char tmp[80];
  HFC_RETURN_ERROR_IF(n >= sizeof tmp, HFC_EFORMAT, "%s:%zu: %s: " TOKFMT " is not a number",
                      L->label, L->line_no, what, TOKARG(t, n));
  memcpy(tmp, t, n);
  tmp[n] = '\0';
  char *e;
  double v = strtod_l(tmp, &e, L->c_locale);
  HFC_RETURN_ERROR_IF(e != tmp + n || n == 0, HFC_EFORMAT, "%s:%zu: %s: " TOKFMT " is not a number",
                      L->label, L->line_no, what, TOKARG(t, n));
  HFC_RETURN_ERROR_IF(!isfinite(v), HFC_ERANGE, "%s:%zu: %s: " TOKFMT " is not a finite number",
                      L->label, L->line_no, what, TOKARG(t, n));
  *out = v;
  return HFC_OK;
}

/* Decimal integer in [lo, hi] (no sign unless lo < 0, no spaces, no exponent). */
static int lex_int(lexer *L, const char *what, int64_t lo, uint64_t hi, int64_t *s_out,
                   uint64_t *u_out) {
  const char *t;
  size_t n;
  HFC_FORWARD_IF_ERROR(lex_need(L, what, &t, &n));
  size_t i = 0;
  int neg = 0;
  if (t[0] == '-' || t[0] == '+') {
    neg = t[0] == '-';
    i = 1;
  }
  uint64_t v = 0;
  int overflow = 0;
  HFC_RETURN_ERROR_IF(i >= n, HFC_EFORMAT, "%s:%zu: %s: " TOKFMT " is not an integer", L->label,
                      L->line_no, what, TOKARG(t, n));
  for (; i < n; i++) {
    HFC_RETURN_ERROR_IF(t[i] < '0' || t[i] > '9', HFC_EFORMAT,
                        "%s:%zu: %s: " TOKFMT " is not an integer", L->label, L->line_no, what,
                        TOKARG(t, n));
    unsigned d = (unsigned)(t[i] - '0');
    if (v > (UINT64_MAX - d) / 10)
      overflow = 1;
    else
      v = v * 10 + d;
  }
  int out_of_range =
      overflow || (!neg && v > hi) || (neg && (lo >= 0 || v > (uint64_t)(-(lo + 1)) + 1));
  HFC_RETURN_ERROR_IF(out_of_range, HFC_ERANGE, "%s:%zu: %s: " TOKFMT " is out of range", L->label,
                      L->line_no, what, TOKARG(t, n));
  if (u_out) *u_out = v;
  if (s_out) *s_out = neg ? (v == 0 ? 0 : -(int64_t)(v - 1) - 1) : (int64_t)v;
  return HFC_OK;
}

static int lex_u32(lexer *L, const char *what, uint32_t *out) {
  uint64_t v;
  HFC_FORWARD_IF_ERROR(lex_int(L, what, 0, UINT32_MAX, NULL, &v));
  *out = (uint32_t)v;
  return HFC_OK;
}

/* ---- text parsers ---- */

static int model_by_name(lexer *L, const char *t, size_t n, int *model_id) {
  char name[64];
  if (n < sizeof name) {
    memcpy(name, t, n);
    name[n] = '\0';
    *model_id = hfc_camera_model_from_name(name);
    if (*model_id >= 0) return HFC_OK;
    for (int i = 0; i < N_COLMAP_MODELS; i++)
      HFC_RETURN_ERROR_IF(strcmp(name, COLMAP_MODEL_NAMES[i]) == 0, HFC_EUNSUPPORTED,
                          "%s:%zu: camera model %s is not supported (supported: " SUPPORTED_LIST
                          ")",
                          L->label, L->line_no, name);
  }
  return hfc_error_set(HFC_EFORMAT, "%s:%zu: unknown camera model " TOKFMT, L->label, L->line_no,
                       TOKARG(t, n));
}

static int parse_cameras_text(hfc_colmap_model *m, lexer *L, size_t **lines) {
  size_t cap = 0, lcap = 0;
  int rc;
  while ((rc = lex_data_line(L)) > 0) {
    HFC_FORWARD_IF_ERROR(grow((void **)&m->cameras, &cap, m->n_cameras, sizeof *m->cameras));
    HFC_FORWARD_IF_ERROR(grow((void **)lines, &lcap, m->n_cameras, sizeof **lines));
    hfc_colmap_camera *c = &m->cameras[m->n_cameras];
    memset(c, 0, sizeof *c);
    const char *t;
    size_t n;
    uint64_t w, h;
    int model_id = -1;
    HFC_FORWARD_IF_ERROR(lex_u32(L, "CAMERA_ID", &c->camera_id));
    HFC_FORWARD_IF_ERROR(lex_need(L, "MODEL", &t, &n));
    HFC_FORWARD_IF_ERROR(model_by_name(L, t, n, &model_id));
    HFC_FORWARD_IF_ERROR(lex_int(L, "WIDTH", 0, INT32_MAX, NULL, &w));
    HFC_FORWARD_IF_ERROR(lex_int(L, "HEIGHT", 0, INT32_MAX, NULL, &h));
    int np = hfc_camera_model_n_params(model_id);
    size_t got = count_tokens(L);
    HFC_RETURN_ERROR_IF(got != (size_t)np, HFC_EFORMAT, "%s:%zu: %s needs %d parameters, got %zu",
                        L->label, L->line_no, hfc_camera_model_name(model_id), np, got);
    c->cam.model_id = model_id;
    c->cam.width = (int32_t)w;
    c->cam.height = (int32_t)h;
    for (int i = 0; i < np; i++) {
      char what[32];
      snprintf(what, sizeof what, "PARAMS[%d]", i);
      HFC_FORWARD_IF_ERROR(lex_double(L, what, &c->cam.params[i]));
    }
    (*lines)[m->n_cameras++] = L->line_no;
  }
  return rc;
}

static int parse_images_text(hfc_colmap_model *m, lexer *L, size_t **lines) {
  size_t cap = 0, lcap = 0;
  int rc;
  static const char *const POSE[7] = {"QW", "QX", "QY", "QZ", "TX", "TY", "TZ"};
  while ((rc = lex_data_line(L)) > 0) {
    HFC_FORWARD_IF_ERROR(grow((void **)&m->images, &cap, m->n_images, sizeof *m->images));
    HFC_FORWARD_IF_ERROR(grow((void **)lines, &lcap, m->n_images, sizeof **lines));
    hfc_colmap_image *g = &m->images[m->n_images];
    memset(g, 0, sizeof *g);
    (*lines)[m->n_images++] = L->line_no; /* counted now so that clearing frees the name */
    HFC_FORWARD_IF_ERROR(lex_u32(L, "IMAGE_ID", &g->image_id));
    for (int k = 0; k < 7; k++)
      HFC_FORWARD_IF_ERROR(lex_double(L, POSE[k], k < 4 ? &g->qvec[k] : &g->tvec[k - 4]));
    HFC_FORWARD_IF_ERROR(lex_u32(L, "CAMERA_ID", &g->camera_id));
    const char *t;
    size_t n;
    HFC_FORWARD_IF_ERROR(lex_need(L, "NAME", &t, &n));
    g->name = hfc_malloc_array(n + 1, 1);
    if (!g->name) return HFC_ENOMEM;
    memcpy(g->name, t, n);
    g->name[n] = '\0';
    HFC_RETURN_ERROR_IF(lex_token(L, &t, &n), HFC_EFORMAT,
                        "%s:%zu: unexpected " TOKFMT
                        " after NAME (image names cannot contain spaces)",
                        L->label, L->line_no, TOKARG(t, n));
    /* COLMAP reads the next line as the 2D points whatever it holds; at the end of the file it
     * means none. */
    int got = lex_line(L);
    if (got < 0) return got;
    if (got == 0) {
      rc = 0;
      break;
    }
    size_t nt = count_tokens(L);
    HFC_RETURN_ERROR_IF(nt % 3, HFC_EFORMAT,
                        "%s:%zu: POINTS2D: %zu values are not (X, Y, "
                        "POINT3D_ID) triples (each image line is followed by a line, possibly "
                        "empty, of 2D points)",
                        L->label, L->line_no, nt);
    g->n_points2d = nt / 3;
    g->points2d = hfc_malloc_array(g->n_points2d, sizeof *g->points2d);
    if (!g->points2d) return HFC_ENOMEM;
    for (size_t k = 0; k < g->n_points2d; k++) {
      hfc_colmap_point2d *p = &g->points2d[k];
      HFC_FORWARD_IF_ERROR(lex_double(L, "POINTS2D X", &p->x));
      HFC_FORWARD_IF_ERROR(lex_double(L, "POINTS2D Y", &p->y));
      HFC_FORWARD_IF_ERROR(lex_int(L, "POINT3D_ID", INT64_MIN, INT64_MAX, &p->point3d_id, NULL));
    }
  }
  return rc;
}

static int parse_points_text(hfc_colmap_model *m, lexer *L, size_t **lines) {
  size_t cap = 0, lcap = 0;
  int rc;
  while ((rc = lex_data_line(L)) > 0) {
    HFC_FORWARD_IF_ERROR(grow((void **)&m->points3d, &cap, m->n_points3d, sizeof *m->points3d));
    HFC_FORWARD_IF_ERROR(grow((void **)lines, &lcap, m->n_points3d, sizeof **lines));
    hfc_colmap_point3d *p = &m->points3d[m->n_points3d];
    memset(p, 0, sizeof *p);
    (*lines)[m->n_points3d++] = L->line_no;
    HFC_FORWARD_IF_ERROR(lex_int(L, "POINT3D_ID", 0, INT64_MAX, &p->point3d_id, NULL));
    HFC_FORWARD_IF_ERROR(lex_double(L, "X", &p->xyz[0]));
    HFC_FORWARD_IF_ERROR(lex_double(L, "Y", &p->xyz[1]));
    HFC_FORWARD_IF_ERROR(lex_double(L, "Z", &p->xyz[2]));
    static const char *const RGB[3] = {"R", "G", "B"};
    for (int k = 0; k < 3; k++) {
      uint64_t v;
      HFC_FORWARD_IF_ERROR(lex_int(L, RGB[k], 0, 255, NULL, &v));
      p->rgb[k] = (uint8_t)v;
    }
    HFC_FORWARD_IF_ERROR(lex_double(L, "ERROR", &p->error));
    size_t nt = count_tokens(L);
    HFC_RETURN_ERROR_IF(nt % 2, HFC_EFORMAT,
                        "%s:%zu: TRACK: %zu values are not (IMAGE_ID, "
                        "POINT2D_IDX) pairs",
                        L->label, L->line_no, nt);
    p->track_length = nt / 2;
    p->track = hfc_malloc_array(p->track_length, sizeof *p->track);
    if (!p->track) return HFC_ENOMEM;
    for (size_t k = 0; k < p->track_length; k++) {
      HFC_FORWARD_IF_ERROR(lex_u32(L, "TRACK IMAGE_ID", &p->track[k].image_id));
      HFC_FORWARD_IF_ERROR(lex_u32(L, "TRACK POINT2D_IDX", &p->track[k].point2d_idx));
    }
  }
  return rc;
}

/* ---- binary reader ---- */

typedef struct cursor {
  const uint8_t *p;
  size_t n, pos;
  const char *label;
} cursor;

static uint64_t rd_le(cursor *c, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; i--) v = (v << 8) | c->p[c->pos + (size_t)i];
  c->pos += (size_t)bytes;
  return v;
}
static uint32_t rd_u32(cursor *c) { return (uint32_t)rd_le(c, 4); }
static uint64_t rd_u64(cursor *c) { return rd_le(c, 8); }
static double rd_f64(cursor *c) {
  uint64_t u = rd_le(c, 8);
  double d;
  memcpy(&d, &u, sizeof d);
  return d;
}
static size_t left(const cursor *c) { return c->n - c->pos; }

/* Fails unless `count` records of at least `each` bytes fit in what is left. */
static int need(const cursor *c, uint64_t count, size_t each, const char *ctx, const char *what) {
  HFC_RETURN_ERROR_IF(count > left(c) / each, HFC_EFORMAT,
                      "%s: %struncated: %" PRIu64 " %s need%s at least %" PRIu64 " bytes, %zu left",
                      c->label, ctx, count, what, count == 1 ? "s" : "",
                      count > UINT64_MAX / each ? UINT64_MAX : count * each, left(c));
  return HFC_OK;
}

static int check_trailing(const cursor *c, const char *kind) {
  HFC_RETURN_ERROR_IF(left(c), HFC_EFORMAT, "%s: %zu unexpected bytes after the last %s", c->label,
                      left(c), kind);
  return HFC_OK;
}

static int parse_cameras_binary(hfc_colmap_model *m, cursor *c, size_t **lines) {
  HFC_FORWARD_IF_ERROR(need(c, 1, 8, "", "camera count"));
  uint64_t num = rd_u64(c);
  /* Smallest camera: id, model, width, height and 3 parameters. */
  HFC_FORWARD_IF_ERROR(need(c, num, 24 + 3 * 8, "", "cameras"));
  m->cameras = hfc_calloc_array((size_t)num, sizeof *m->cameras);
  *lines = hfc_malloc_array((size_t)num, sizeof **lines);
  if (!m->cameras || !*lines) return HFC_ENOMEM;
  for (size_t i = 0; i < num; i++) {
    char ctx[96];
    snprintf(ctx, sizeof ctx, "camera %zu of %" PRIu64 " (byte %zu): ", i + 1, num, c->pos);
    HFC_FORWARD_IF_ERROR(need(c, 1, 24, ctx, "camera header"));
    (*lines)[i] = c->pos;
    hfc_colmap_camera *cam = &m->cameras[i];
    cam->camera_id = rd_u32(c);
    int32_t model_id = (int32_t)rd_u32(c);
    uint64_t w = rd_u64(c), h = rd_u64(c);
    int np = hfc_camera_model_n_params(model_id);
    if (np < 0) {
      HFC_RETURN_ERROR_IF(model_id >= 0 && model_id < N_COLMAP_MODELS, HFC_EUNSUPPORTED,
                          "%s: %scamera model %s is not supported (supported: " SUPPORTED_LIST ")",
                          c->label, ctx, COLMAP_MODEL_NAMES[model_id]);
      return hfc_error_set(HFC_EFORMAT, "%s: %sunknown camera model id %" PRId32, c->label, ctx,
                           model_id);
    }
    HFC_RETURN_ERROR_IF(w > INT32_MAX || h > INT32_MAX, HFC_ERANGE,
                        "%s: %simage size %" PRIu64 "x%" PRIu64 " is too large", c->label, ctx, w,
                        h);
    HFC_FORWARD_IF_ERROR(need(c, (uint64_t)np, 8, ctx, "parameters"));
    cam->cam.model_id = model_id;
    cam->cam.width = (int32_t)w;
    cam->cam.height = (int32_t)h;
    for (int k = 0; k < np; k++) cam->cam.params[k] = rd_f64(c);
    m->n_cameras = i + 1;
  }
  return check_trailing(c, "camera");
}

static int parse_images_binary(hfc_colmap_model *m, cursor *c, size_t **lines) {
  HFC_FORWARD_IF_ERROR(need(c, 1, 8, "", "image count"));
  uint64_t num = rd_u64(c);
  /* Smallest image: id, pose, camera id, a 1-byte name and the 2D point count. */
  const size_t head = 4 + 7 * 8 + 4;
  HFC_FORWARD_IF_ERROR(need(c, num, head + 1 + 8, "", "images"));
  m->images = hfc_calloc_array((size_t)num, sizeof *m->images);
  *lines = hfc_malloc_array((size_t)num, sizeof **lines);
  if (!m->images || !*lines) return HFC_ENOMEM;
  for (size_t i = 0; i < num; i++) {
    char ctx[96];
    snprintf(ctx, sizeof ctx, "image %zu of %" PRIu64 " (byte %zu): ", i + 1, num, c->pos);
    HFC_FORWARD_IF_ERROR(need(c, 1, head, ctx, "image header"));
    (*lines)[i] = c->pos;
    hfc_colmap_image *g = &m->images[i];
    m->n_images = i + 1;
    g->image_id = rd_u32(c);
    for (int k = 0; k < 4; k++) g->qvec[k] = rd_f64(c);
    for (int k = 0; k < 3; k++) g->tvec[k] = rd_f64(c);
    g->camera_id = rd_u32(c);
    const uint8_t *nul = memchr(c->p + c->pos, '\0', left(c));
    HFC_RETURN_ERROR_IF(!nul, HFC_EFORMAT, "%s: %struncated: image name has no terminating NUL",
                        c->label, ctx);
    size_t len = (size_t)(nul - (c->p + c->pos));
    g->name = hfc_malloc_array(len + 1, 1);
    if (!g->name) return HFC_ENOMEM;
    memcpy(g->name, c->p + c->pos, len + 1);
    c->pos += len + 1;
    HFC_FORWARD_IF_ERROR(need(c, 1, 8, ctx, "2D point count"));
    uint64_t np = rd_u64(c);
    HFC_FORWARD_IF_ERROR(need(c, np, 24, ctx, "2D points"));
    g->points2d = hfc_malloc_array((size_t)np, sizeof *g->points2d);
    if (!g->points2d) return HFC_ENOMEM;
    g->n_points2d = (size_t)np;
    for (size_t k = 0; k < np; k++) {
      g->points2d[k].x = rd_f64(c);
      g->points2d[k].y = rd_f64(c);
      uint64_t id = rd_u64(c);
      /* COLMAP's invalid id is UINT64_MAX, i.e. -1; other ids past INT64_MAX are refused. */
      HFC_RETURN_ERROR_IF(id > INT64_MAX && id != UINT64_MAX, HFC_ERANGE,
                          "%s: %spoint2D %zu: point3D_id %" PRIu64 " is out of range", c->label,
                          ctx, k, id);
      g->points2d[k].point3d_id = id == UINT64_MAX ? -1 : (int64_t)id;
    }
  }
  return check_trailing(c, "image");
}

static int parse_points_binary(hfc_colmap_model *m, cursor *c, size_t **lines) {
  HFC_FORWARD_IF_ERROR(need(c, 1, 8, "", "point count"));
  uint64_t num = rd_u64(c);
  const size_t head = 8 + 3 * 8 + 3 + 8 + 8;
  HFC_FORWARD_IF_ERROR(need(c, num, head, "", "points3D"));
  m->points3d = hfc_calloc_array((size_t)num, sizeof *m->points3d);
  *lines = hfc_malloc_array((size_t)num, sizeof **lines);
  if (!m->points3d || !*lines) return HFC_ENOMEM;
  for (size_t i = 0; i < num; i++) {
    char ctx[96];
    snprintf(ctx, sizeof ctx, "point3D %zu of %" PRIu64 " (byte %zu): ", i + 1, num, c->pos);
    HFC_FORWARD_IF_ERROR(need(c, 1, head, ctx, "point3D header"));
    (*lines)[i] = c->pos;
    hfc_colmap_point3d *p = &m->points3d[i];
    m->n_points3d = i + 1;
    uint64_t id = rd_u64(c);
    HFC_RETURN_ERROR_IF(id > INT64_MAX, HFC_ERANGE, "%s: %spoint3D_id %" PRIu64 " is out of range",
                        c->label, ctx, id);
    p->point3d_id = (int64_t)id;
    for (int k = 0; k < 3; k++) p->xyz[k] = rd_f64(c);
    for (int k = 0; k < 3; k++) p->rgb[k] = c->p[c->pos++];
    p->error = rd_f64(c);
    uint64_t tl = rd_u64(c);
    HFC_FORWARD_IF_ERROR(need(c, tl, 8, ctx, "track elements"));
    p->track = hfc_malloc_array((size_t)tl, sizeof *p->track);
    if (!p->track) return HFC_ENOMEM;
    p->track_length = (size_t)tl;
    for (size_t k = 0; k < tl; k++) {
      p->track[k].image_id = rd_u32(c);
      p->track[k].point2d_idx = rd_u32(c);
    }
  }
  return check_trailing(c, "point3D");
}

/* ---- parse entry point ---- */

int hfc_colmap_parse(hfc_colmap_model *m, hfc_colmap_file which, hfc_colmap_type type,
                     const void *buf, size_t n, const char *label) {
  HFC_RETURN_ERROR_IF(
      which > HFC_COLMAP_POINTS3D || (type != HFC_COLMAP_TEXT && type != HFC_COLMAP_BINARY),
      HFC_EINVAL, "%s: bad file kind or type", label);
  size_t have = which == HFC_COLMAP_CAMERAS  ? m->n_cameras
                : which == HFC_COLMAP_IMAGES ? m->n_images
                                             : m->n_points3d;
  HFC_RETURN_ERROR_IF(have, HFC_EINVAL, "%s: the model already holds %s", label, FILE_BASE[which]);
  HFC_RETURN_ERROR_IF(which < HFC_COLMAP_POINTS3D && m->n_points3d, HFC_EINVAL,
                      "%s: parse cameras, images and points3D in this order", label);
  HFC_RETURN_ERROR_IF(which == HFC_COLMAP_CAMERAS && m->n_images, HFC_EINVAL,
                      "%s: parse cameras, images and points3D in this order", label);
  int rc = HFC_OK;
  size_t *lines = NULL;
  static const char *const KIND[3] = {"camera", "image", "point3D"};
  if (type == HFC_COLMAP_TEXT) {
    lexer L = {buf, n, 0, label, 0, NULL, NULL, newlocale(LC_ALL_MASK, "C", (locale_t)0)};
    if (!L.c_locale) return hfc_error_set(HFC_ENOMEM, "%s: cannot create the C locale", label);
    if (which == HFC_COLMAP_CAMERAS)
      rc = parse_cameras_text(m, &L, &lines);
    else if (which == HFC_COLMAP_IMAGES)
      rc = parse_images_text(m, &L, &lines);
    else
      rc = parse_points_text(m, &L, &lines);
    freelocale(L.c_locale);
  } else {
    cursor c = {buf, n, 0, label};
    if (which == HFC_COLMAP_CAMERAS)
      rc = parse_cameras_binary(m, &c, &lines);
    else if (which == HFC_COLMAP_IMAGES)
      rc = parse_images_binary(m, &c, &lines);
    else
      rc = parse_points_binary(m, &c, &lines);
  }
  if (rc == HFC_ENOMEM && hfc_error_code() != HFC_ENOMEM)
    hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  if (rc >= 0) {
    size_t count = which == HFC_COLMAP_CAMERAS  ? m->n_cameras
                   : which == HFC_COLMAP_IMAGES ? m->n_images
                                                : m->n_points3d;
    where w = {label, lines, type == HFC_COLMAP_BINARY, KIND[which], count};
    if (which == HFC_COLMAP_CAMERAS)
      rc = check_cameras(m, &w);
    else if (which == HFC_COLMAP_IMAGES)
      rc = check_images(m, &w);
    else
      rc = check_points(m, &w);
  }
  free(lines);
  if (rc < 0) {
    if (which == HFC_COLMAP_CAMERAS)
      clear_cameras(m);
    else if (which == HFC_COLMAP_IMAGES)
      clear_images(m);
    else
      clear_points(m);
    return rc;
  }
  return HFC_OK;
}

/* ---- files ---- */

static int file_path(char *buf, size_t cap, const char *dir, hfc_colmap_file which,
                     hfc_colmap_type type) {
  char name[32];
  snprintf(name, sizeof name, "%s.%s", FILE_BASE[which], type == HFC_COLMAP_TEXT ? "txt" : "bin");
  return hfc_path_join(buf, cap, dir, name);
}

/* Index of the first of the three files of `type` missing in dir, or 3 when all exist. */
static int first_missing(const char *dir, hfc_colmap_type type, char *p, size_t cap) {
  for (int f = 0; f < 3; f++) {
    if (file_path(p, cap, dir, (hfc_colmap_file)f, type) < 0 || !hfc_path_exists(p)) return f;
  }
  return 3;
}

int hfc_colmap_detect(const char *dir) {
  char p[4096];
  int bin = first_missing(dir, HFC_COLMAP_BINARY, p, sizeof p);
  if (bin == 3) return HFC_COLMAP_BINARY;
  int txt = first_missing(dir, HFC_COLMAP_TEXT, p, sizeof p);
  if (txt == 3) return HFC_COLMAP_TEXT;
  if (!hfc_path_exists(dir)) return hfc_error_set(HFC_ENOENT, "%s: no such folder", dir);
  /* Name what is missing from the set that was started. */
  if (txt > 0)
    return hfc_error_set(HFC_ENOENT, "%s: incomplete COLMAP model: no %s.txt", dir, FILE_BASE[txt]);
  if (bin > 0)
    return hfc_error_set(HFC_ENOENT, "%s: incomplete COLMAP model: no %s.bin", dir, FILE_BASE[bin]);
  return hfc_error_set(HFC_ENOENT, "%s: not a COLMAP model (no cameras.txt or cameras.bin)", dir);
}

int hfc_colmap_read_type(const char *dir, hfc_colmap_type type, hfc_colmap_model **out) {
  *out = NULL;
  hfc_colmap_model *m;
  HFC_FORWARD_IF_ERROR(hfc_colmap_model_create(&m));
  int rc = HFC_OK;
  uint8_t *buf = NULL;
  for (int f = 0; f < 3; f++) {
    char p[4096];
    size_t n;
    HFC_CHECK_GOTO(rc, file_path(p, sizeof p, dir, (hfc_colmap_file)f, type), out);
    HFC_CHECK_GOTO(rc, hfc_file_read_all(p, HFC_COLMAP_MAX_FILE, &buf, &n), out);
    HFC_CHECK_GOTO(rc, hfc_colmap_parse(m, (hfc_colmap_file)f, type, buf, n, p), out);
    free(buf);
    buf = NULL;
  }
  *out = m;
  m = NULL;
out:
  free(buf);
  hfc_colmap_model_free(m);
  return rc;
}

int hfc_colmap_read(const char *dir, hfc_colmap_model **out) {
  *out = NULL;
  int type = hfc_colmap_detect(dir);
  if (type < 0) return type;
  return hfc_colmap_read_type(dir, (hfc_colmap_type)type, out);
}

/* ---- writers ---- */

static void put_le(uint8_t **p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; i++) (*p)[i] = (uint8_t)(v >> (8 * i));
  *p += bytes;
}
static void put_f64(uint8_t **p, double d) {
  uint64_t u;
  memcpy(&u, &d, sizeof u);
  put_le(p, u, 8);
}

static int serialize_binary(const hfc_colmap_model *m, hfc_colmap_file which, char **out,
                            size_t *out_n) {
  size_t n = 8;
  if (which == HFC_COLMAP_CAMERAS) {
    for (size_t i = 0; i < m->n_cameras; i++)
      n += 24 + 8 * (size_t)hfc_camera_model_n_params(m->cameras[i].cam.model_id);
  } else if (which == HFC_COLMAP_IMAGES) {
    for (size_t i = 0; i < m->n_images; i++)
      n += 4 + 56 + 4 + strlen(m->images[i].name) + 1 + 8 + 24 * m->images[i].n_points2d;
  } else {
    for (size_t i = 0; i < m->n_points3d; i++) n += 51 + 8 * m->points3d[i].track_length;
  }
  uint8_t *buf = hfc_malloc_array(n, 1), *p = buf;
  HFC_RETURN_ERROR_IF(!buf, HFC_ENOMEM, "out of memory for a %zu-byte %s.bin", n, FILE_BASE[which]);
  if (which == HFC_COLMAP_CAMERAS) {
    put_le(&p, m->n_cameras, 8);
    for (size_t i = 0; i < m->n_cameras; i++) {
      const hfc_colmap_camera *c = &m->cameras[i];
      put_le(&p, c->camera_id, 4);
      put_le(&p, (uint32_t)c->cam.model_id, 4);
      put_le(&p, (uint64_t)c->cam.width, 8);
      put_le(&p, (uint64_t)c->cam.height, 8);
      for (int k = 0; k < hfc_camera_model_n_params(c->cam.model_id); k++)
        put_f64(&p, c->cam.params[k]);
    }
  } else if (which == HFC_COLMAP_IMAGES) {
    put_le(&p, m->n_images, 8);
    for (size_t i = 0; i < m->n_images; i++) {
      const hfc_colmap_image *g = &m->images[i];
      put_le(&p, g->image_id, 4);
      for (int k = 0; k < 4; k++) put_f64(&p, g->qvec[k]);
      for (int k = 0; k < 3; k++) put_f64(&p, g->tvec[k]);
      put_le(&p, g->camera_id, 4);
      size_t len = strlen(g->name) + 1;
      memcpy(p, g->name, len);
      p += len;
      put_le(&p, g->n_points2d, 8);
      for (size_t k = 0; k < g->n_points2d; k++) {
        put_f64(&p, g->points2d[k].x);
        put_f64(&p, g->points2d[k].y);
        put_le(&p, (uint64_t)g->points2d[k].point3d_id, 8); /* -1 -> UINT64_MAX */
      }
    }
  } else {
    put_le(&p, m->n_points3d, 8);
    for (size_t i = 0; i < m->n_points3d; i++) {
      const hfc_colmap_point3d *q = &m->points3d[i];
      put_le(&p, (uint64_t)q->point3d_id, 8);
      for (int k = 0; k < 3; k++) put_f64(&p, q->xyz[k]);
      for (int k = 0; k < 3; k++) *p++ = q->rgb[k];
      put_f64(&p, q->error);
      put_le(&p, q->track_length, 8);
      for (size_t k = 0; k < q->track_length; k++) {
        put_le(&p, q->track[k].image_id, 4);
        put_le(&p, q->track[k].point2d_idx, 4);
      }
    }
  }
  *out = (char *)buf;
  *out_n = n;
  return HFC_OK;
}

static void write_text(FILE *f, const hfc_colmap_model *m, hfc_colmap_file which) {
  if (which == HFC_COLMAP_CAMERAS) {
    fprintf(f,
            "# Camera list with one line of data per camera:\n"
            "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
            "# Number of cameras: %zu\n",
            m->n_cameras);
    for (size_t i = 0; i < m->n_cameras; i++) {
      const hfc_colmap_camera *c = &m->cameras[i];
      fprintf(f, "%" PRIu32 " %s %d %d", c->camera_id, hfc_camera_model_name(c->cam.model_id),
              (int)c->cam.width, (int)c->cam.height);
      for (int k = 0; k < hfc_camera_model_n_params(c->cam.model_id); k++)
        fprintf(f, " %.17g", c->cam.params[k]);
      fputc('\n', f);
    }
  } else if (which == HFC_COLMAP_IMAGES) {
    size_t obs = 0;
    for (size_t i = 0; i < m->n_images; i++)
      for (size_t k = 0; k < m->images[i].n_points2d; k++)
        obs += m->images[i].points2d[k].point3d_id >= 0;
    fprintf(f,
            "# Image list with two lines of data per image:\n"
            "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
            "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
            "# Number of images: %zu, mean observations per image: %.17g\n",
            m->n_images, m->n_images ? (double)obs / (double)m->n_images : 0.0);
    for (size_t i = 0; i < m->n_images; i++) {
      const hfc_colmap_image *g = &m->images[i];
      fprintf(f, "%" PRIu32 " %.17g %.17g %.17g %.17g %.17g %.17g %.17g %" PRIu32 " %s\n",
              g->image_id, g->qvec[0], g->qvec[1], g->qvec[2], g->qvec[3], g->tvec[0], g->tvec[1],
              g->tvec[2], g->camera_id, g->name);
      for (size_t k = 0; k < g->n_points2d; k++)
        fprintf(f, "%s%.17g %.17g %" PRId64, k ? " " : "", g->points2d[k].x, g->points2d[k].y,
                g->points2d[k].point3d_id);
      fputc('\n', f);
    }
  } else {
    size_t tl = 0;
    for (size_t i = 0; i < m->n_points3d; i++) tl += m->points3d[i].track_length;
    fprintf(f,
            "# 3D point list with one line of data per point:\n"
            "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
            "# Number of points: %zu, mean track length: %.17g\n",
            m->n_points3d, m->n_points3d ? (double)tl / (double)m->n_points3d : 0.0);
    for (size_t i = 0; i < m->n_points3d; i++) {
      const hfc_colmap_point3d *p = &m->points3d[i];
      fprintf(f, "%" PRId64 " %.17g %.17g %.17g %u %u %u %.17g", p->point3d_id, p->xyz[0],
              p->xyz[1], p->xyz[2], p->rgb[0], p->rgb[1], p->rgb[2], p->error);
      for (size_t k = 0; k < p->track_length; k++)
        fprintf(f, " %" PRIu32 " %" PRIu32, p->track[k].image_id, p->track[k].point2d_idx);
      fputc('\n', f);
    }
  }
}

static int serialize_text(const hfc_colmap_model *m, hfc_colmap_file which, char **out,
                          size_t *out_n) {
  char *buf = NULL;
  size_t n = 0;
  FILE *f = open_memstream(&buf, &n);
  HFC_RETURN_ERROR_IF(!f, HFC_ENOMEM, "out of memory for %s.txt", FILE_BASE[which]);
  /* %.17g must print '.', whatever LC_NUMERIC the program set. */
  locale_t c = newlocale(LC_ALL_MASK, "C", (locale_t)0);
  locale_t old = c ? uselocale(c) : (locale_t)0;
  write_text(f, m, which);
  int bad = ferror(f);
  if (c) {
    uselocale(old);
    freelocale(c);
  }
  bad |= fclose(f) != 0;
  if (bad || !c) {
    free(buf);
    return hfc_error_set(HFC_ENOMEM, "cannot format %s.txt in memory", FILE_BASE[which]);
  }
  *out = buf;
  *out_n = n;
  return HFC_OK;
}

int hfc_colmap_serialize(const hfc_colmap_model *m, hfc_colmap_file which, hfc_colmap_type type,
                         char **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  HFC_RETURN_ERROR_IF(which > HFC_COLMAP_POINTS3D, HFC_EINVAL, "bad COLMAP file kind %d",
                      (int)which);
  /* The writers index params by model and print names: refuse what check would refuse. */
  for (size_t i = 0; which == HFC_COLMAP_CAMERAS && i < m->n_cameras; i++)
    HFC_RETURN_ERROR_IF(hfc_camera_model_n_params(m->cameras[i].cam.model_id) < 0, HFC_EUNSUPPORTED,
                        "camera %zu: unsupported camera model id %d", i + 1,
                        (int)m->cameras[i].cam.model_id);
  for (size_t i = 0; which == HFC_COLMAP_IMAGES && i < m->n_images; i++)
    HFC_RETURN_ERROR_IF(!m->images[i].name, HFC_EINVAL, "image %zu: no name", i + 1);
  if (type == HFC_COLMAP_TEXT) return serialize_text(m, which, buf, n);
  HFC_RETURN_ERROR_IF(type != HFC_COLMAP_BINARY, HFC_EINVAL, "bad COLMAP type %d", (int)type);
  return serialize_binary(m, which, buf, n);
}

int hfc_colmap_write(const char *dir, const hfc_colmap_model *m, hfc_colmap_type type) {
  HFC_FORWARD_IF_ERROR(hfc_colmap_model_check(m, dir));
  char *bufs[3] = {NULL, NULL, NULL};
  size_t ns[3];
  int rc = HFC_OK;
  for (int f = 0; f < 3; f++)
    HFC_CHECK_GOTO(rc, hfc_colmap_serialize(m, (hfc_colmap_file)f, type, &bufs[f], &ns[f]), out);
  for (int f = 0; f < 3; f++) {
    char p[4096];
    HFC_CHECK_GOTO(rc, file_path(p, sizeof p, dir, (hfc_colmap_file)f, type), out);
    HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(p, bufs[f], ns[f]), out);
  }
out:
  for (int f = 0; f < 3; f++) free(bufs[f]);
  return rc;
}
