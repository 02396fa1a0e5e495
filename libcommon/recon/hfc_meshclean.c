/* Mesh clean-up: components, trimming, hole filling, watertightness (hfc_meshclean.h).
 *
 * Everything works on a sorted half-edge table: half-edge 3f+i goes from corner i of face f
 * to corner i+1. Sorting the half-edges by their undirected key groups the faces of each
 * edge; sorting by the directed key finds a half-edge's twin by binary search. */
#include "recon/hfc_meshclean.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

typedef struct hedge {
  uint64_t key; /* undirected (min << 32 | max) or directed (from << 32 | to) */
  uint32_t h;   /* half-edge index 3f + i */
} hedge;

static int cmp_hedge(const void *a, const void *b) {
  const hedge *x = a, *y = b;
  if (x->key != y->key) return x->key < y->key ? -1 : 1;
  return x->h < y->h ? -1 : x->h > y->h;
}

static inline uint32_t he_from(const uint32_t *F, uint32_t h) { return F[h]; }
static inline uint32_t he_to(const uint32_t *F, uint32_t h) {
  return F[3 * (h / 3) + (h % 3 + 1) % 3];
}

/* Sorted half-edges of the first nt faces; directed or undirected keys. Caller frees. */
static hedge *build_hedges(const uint32_t *F, size_t nt, int directed) {
  hedge *e = hfc_malloc_array(3 * nt, sizeof *e);
  if (!e) return NULL;
  for (size_t h = 0; h < 3 * nt; h++) {
    uint64_t a = he_from(F, (uint32_t)h), b = he_to(F, (uint32_t)h);
    if (!directed && a > b) {
      uint64_t t = a;
      a = b;
      b = t;
    }
    e[h].key = a << 32 | b;
    e[h].h = (uint32_t)h;
  }
  qsort(e, 3 * nt, sizeof *e, cmp_hedge);
  return e;
}

/* Index in the directed table of a half-edge with this key, or -1. */
static long find_directed(const hedge *e, size_t n, uint64_t key) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    if (e[mid].key < key)
      lo = mid + 1;
    else
      hi = mid;
  }
  return (lo < n && e[lo].key == key) ? (long)lo : -1;
}

static uint32_t uf_find(uint32_t *p, uint32_t x) {
  while (p[x] != x) {
    p[x] = p[p[x]];
    x = p[x];
  }
  return x;
}
static void uf_union(uint32_t *p, uint32_t a, uint32_t b) {
  a = uf_find(p, a);
  b = uf_find(p, b);
  if (a == b) return;
  if (a < b)
    p[b] = a;
  else
    p[a] = b;
}

static int check_triangles(const hfc_mesh *m, const char *label) {
  for (size_t f = 0; f < m->n_faces; f++)
    HFC_RETURN_ERROR_IF(hfc_mesh_face_size(m, f) != 3, HFC_EINVAL,
                        "%s: face %zu has %u corners (triangles only)", label, f,
                        hfc_mesh_face_size(m, f));
  return 0;
}

int hfc_meshclean_from_arrays(const float *xyz, size_t nv, const uint32_t *tris, size_t nt,
                              hfc_mesh **out) {
  hfc_mesh *m = NULL;
  HFC_FORWARD_IF_ERROR(hfc_mesh_create(nv, nt, 3 * nt, 0, &m));
  if (nv) memcpy(m->positions, xyz, 3 * nv * sizeof *xyz);
  if (nt) memcpy(m->face_vertices, tris, 3 * nt * sizeof *tris);
  for (size_t f = 0; f <= nt; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  *out = m;
  return 0;
}

/* Per-vertex walk around the fan: the number of faces reached from the first outgoing
 * half-edge crossing only edges with a unique twin. */
static int vertex_manifold(const uint32_t *F, const hedge *dir, size_t nh, uint32_t h0,
                           size_t degree) {
  size_t visited = 0;
  uint32_t h = h0;
  for (;;) {
    visited++;
    if (visited > degree) return 0;
    uint32_t f = h / 3, prev = 3 * f + (h % 3 + 2) % 3; /* u -> v in the same face */
    uint64_t twin_key = (uint64_t)he_to(F, prev) << 32 | he_from(F, prev);
    long k = find_directed(dir, nh, twin_key);
    if (k < 0) return visited == degree; /* open fan: walks one side only */
    if ((size_t)k + 1 < nh && dir[k + 1].key == twin_key) return 0;
    h = dir[k].h;
    if (h == h0) break;
  }
  return visited == degree;
}

/* first[v]: an outgoing half-edge of v, the boundary one (no twin) when v has one, so that
 * the walk of vertex_manifold covers a whole open fan. */
static void fan_starts(const uint32_t *F, const hedge *dir, size_t nh, uint32_t *deg,
                       uint32_t *first, uint8_t *has_bstart) {
  for (size_t h = nh; h-- > 0;) {
    uint32_t v = F[h];
    deg[v]++;
    if (has_bstart[v]) continue;
    first[v] = (uint32_t)h;
    uint64_t twin_key = (uint64_t)he_to(F, (uint32_t)h) << 32 | v;
    if (find_directed(dir, nh, twin_key) < 0) has_bstart[v] = 1;
  }
}

int hfc_meshclean_check(const hfc_mesh *m, const char *label, hfc_meshclean_report *r) {
  memset(r, 0, sizeof *r);
  r->genus = -1;
  HFC_FORWARD_IF_ERROR(check_triangles(m, label));
  size_t nv = m->n_vertices, nt = m->n_faces, nh = 3 * nt;
  const uint32_t *F = m->face_vertices;
  const float *P = m->positions;
  r->n_vertices = nv;
  r->n_faces = nt;
  hedge *und = NULL, *dir = NULL;
  uint32_t *parent = NULL, *deg = NULL, *first = NULL;
  uint8_t *bst = NULL;
  int rc = 0;
  und = build_hedges(F, nt, 0);
  dir = build_hedges(F, nt, 1);
  HFC_NEW_ARRAY(parent, nt ? nt : 1);
  HFC_NEW_ZEROED(deg, nv ? nv : 1);
  HFC_NEW_ARRAY(first, nv ? nv : 1);
  HFC_NEW_ZEROED(bst, nv ? nv : 1);
  if (!und || !dir || !parent || !deg || !first || !bst)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  for (size_t f = 0; f < nt; f++) {
    parent[f] = (uint32_t)f;
    uint32_t a = F[3 * f], b = F[3 * f + 1], c = F[3 * f + 2];
    if (a == b || b == c || a == c) r->n_degenerate_faces++;
    const float *A = P + 3 * a, *B = P + 3 * b, *C = P + 3 * c;
    r->signed_volume += (A[0] * ((double)B[1] * C[2] - (double)B[2] * C[1]) +
                         A[1] * ((double)B[2] * C[0] - (double)B[0] * C[2]) +
                         A[2] * ((double)B[0] * C[1] - (double)B[1] * C[0])) /
                        6.0;
  }
  for (size_t i = 0; i < nh;) {
    size_t j = i;
    while (j < nh && und[j].key == und[i].key) j++;
    size_t k = j - i;
    r->n_edges++;
    if (k == 1)
      r->n_boundary_edges++;
    else if (k > 2)
      r->n_nonmanifold_edges++;
    else if (he_from(F, und[i].h) == he_from(F, und[i + 1].h))
      r->n_misoriented_edges++;
    for (size_t q = i + 1; q < j; q++) uf_union(parent, und[i].h / 3, und[q].h / 3);
    i = j;
  }
  for (size_t f = 0; f < nt; f++)
    if (uf_find(parent, (uint32_t)f) == f) r->n_components++;
  fan_starts(F, dir, nh, deg, first, bst);
  for (size_t v = 0; v < nv; v++) {
    if (!deg[v]) {
      r->n_unused_vertices++;
      continue;
    }
    if (!vertex_manifold(F, dir, nh, first[v], deg[v])) r->n_nonmanifold_vertices++;
  }
  r->euler = (long)nv - (long)r->n_edges + (long)nt;
  r->watertight = nt > 0 && !r->n_boundary_edges && !r->n_nonmanifold_edges &&
                  !r->n_misoriented_edges && !r->n_nonmanifold_vertices && !r->n_unused_vertices &&
                  !r->n_degenerate_faces;
  if (r->watertight) r->genus = (2 * (long)r->n_components - r->euler) / 2;
out:
  free(und);
  free(dir);
  free(parent);
  free(deg);
  free(first);
  free(bst);
  return rc;
}

void hfc_meshclean_report_str(const hfc_meshclean_report *r, char *buf, size_t cap) {
  if (!cap) return;
  if (r->watertight) {
    snprintf(buf, cap, "watertight, %zu component%s, genus %ld", r->n_components,
             r->n_components == 1 ? "" : "s", r->genus);
    return;
  }
  int n = snprintf(buf, cap, "not watertight:");
  struct {
    size_t v;
    const char *what;
  } items[] = {{r->n_boundary_edges, "boundary edges"},
               {r->n_nonmanifold_edges, "non-manifold edges"},
               {r->n_misoriented_edges, "inconsistently oriented edges"},
               {r->n_nonmanifold_vertices, "non-manifold vertices"},
               {r->n_unused_vertices, "unused vertices"},
               {r->n_degenerate_faces, "degenerate faces"}};
  int any = 0;
  for (size_t i = 0; i < sizeof items / sizeof *items; i++) {
    if (!items[i].v || n < 0 || (size_t)n >= cap) continue;
    n += snprintf(buf + n, cap - (size_t)n, "%s %zu %s", any ? "," : "", items[i].v, items[i].what);
    any = 1;
  }
  if (!any && n >= 0 && (size_t)n < cap) snprintf(buf + n, cap - (size_t)n, " no faces");
}

typedef struct vkey {
  float p[3];
  uint32_t i;
} vkey;
static int cmp_vkey(const void *a, const void *b) {
  const vkey *x = a, *y = b;
  for (int c = 0; c < 3; c++)
    if (x->p[c] != y->p[c]) return x->p[c] < y->p[c] ? -1 : 1;
  return x->i < y->i ? -1 : x->i > y->i;
}

/* Builds a mesh from the faces with keep[f] (NULL: all) of F over positions P, dropping
 * faces that repeat a vertex and vertices no face uses, keeping the order. */
static int compact(const float *P, size_t nv, const uint32_t *F, size_t nt, const uint8_t *keep,
                   hfc_mesh **out) {
  uint32_t *map = NULL;
  hfc_mesh *m = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(map, nv ? nv : 1);
  if (!map) return hfc_error_set(HFC_ENOMEM, "out of memory");
  for (size_t v = 0; v < nv; v++) map[v] = UINT32_MAX;
  size_t kt = 0, kv = 0;
  for (size_t f = 0; f < nt; f++) {
    const uint32_t *t = F + 3 * f;
    if ((keep && !keep[f]) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    kt++;
    for (int c = 0; c < 3; c++)
      if (map[t[c]] == UINT32_MAX) map[t[c]] = 0;
  }
  for (size_t v = 0; v < nv; v++)
    if (map[v] != UINT32_MAX) map[v] = (uint32_t)kv++;
  HFC_CHECK_GOTO(rc, hfc_mesh_create(kv, kt, 3 * kt, 0, &m), out);
  for (size_t v = 0; v < nv; v++)
    if (map[v] != UINT32_MAX) memcpy(m->positions + 3 * map[v], P + 3 * v, 3 * sizeof *P);
  kt = 0;
  for (size_t f = 0; f < nt; f++) {
    const uint32_t *t = F + 3 * f;
    if ((keep && !keep[f]) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    for (int c = 0; c < 3; c++) m->face_vertices[3 * kt + c] = map[t[c]];
    kt++;
    m->face_offsets[kt] = (uint32_t)(3 * kt);
  }
  *out = m;
  m = NULL;
out:
  free(map);
  hfc_mesh_free(m);
  return rc;
}

int hfc_meshclean_weld(const hfc_mesh *m, hfc_mesh **out) {
  HFC_FORWARD_IF_ERROR(check_triangles(m, "mesh"));
  size_t nv = m->n_vertices, nt = m->n_faces;
  vkey *k = NULL;
  uint32_t *rep = NULL, *F = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(k, nv ? nv : 1);
  HFC_NEW_ARRAY(rep, nv ? nv : 1);
  HFC_NEW_ARRAY(F, 3 * nt + 1);
  if (!k || !rep || !F) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t v = 0; v < nv; v++) {
    memcpy(k[v].p, m->positions + 3 * v, sizeof k[v].p);
    k[v].i = (uint32_t)v;
  }
  qsort(k, nv, sizeof *k, cmp_vkey);
  for (size_t i = 0; i < nv;) {
    size_t j = i;
    while (j < nv && !memcmp(k[j].p, k[i].p, sizeof k[i].p)) j++;
    for (size_t q = i; q < j; q++) rep[k[q].i] = k[i].i; /* the smallest index of the group */
    i = j;
  }
  for (size_t c = 0; c < 3 * nt; c++) F[c] = rep[m->face_vertices[c]];
  rc = compact(m->positions, nv, F, nt, NULL, out);
out:
  free(k);
  free(rep);
  free(F);
  return rc;
}

int hfc_meshclean_largest_component(const hfc_mesh *m, hfc_mesh **out, size_t *n_components) {
  HFC_FORWARD_IF_ERROR(check_triangles(m, "mesh"));
  size_t nt = m->n_faces, nh = 3 * nt;
  const uint32_t *F = m->face_vertices;
  hedge *und = NULL;
  uint32_t *parent = NULL, *size = NULL;
  uint8_t *keep = NULL;
  int rc = 0;
  und = build_hedges(F, nt, 0);
  HFC_NEW_ARRAY(parent, nt ? nt : 1);
  HFC_NEW_ZEROED(size, nt ? nt : 1);
  HFC_NEW_ZEROED(keep, nt ? nt : 1);
  if (!und || !parent || !size || !keep) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t f = 0; f < nt; f++) parent[f] = (uint32_t)f;
  for (size_t i = 0; i < nh;) {
    size_t j = i;
    while (j < nh && und[j].key == und[i].key) j++;
    for (size_t q = i + 1; q < j; q++) uf_union(parent, und[i].h / 3, und[q].h / 3);
    i = j;
  }
  size_t nc = 0, best = 0;
  for (size_t f = 0; f < nt; f++) {
    uint32_t r = uf_find(parent, (uint32_t)f);
    if (r == f) nc++;
    size[r]++;
  }
  /* The root is the smallest face of its component, so scanning roots in order breaks ties
   * by the smallest face index. */
  for (size_t f = 0; f < nt; f++)
    if (size[f] > size[best]) best = f;
  for (size_t f = 0; f < nt; f++) keep[f] = uf_find(parent, (uint32_t)f) == best;
  if (n_components) *n_components = nc;
  rc = compact(m->positions, m->n_vertices, F, nt, keep, out);
out:
  free(und);
  free(parent);
  free(size);
  free(keep);
  return rc;
}

/* Marks for removal (keep[f] = 0) the faces at non-manifold edges, misoriented edges,
 * vertices with several outgoing boundary half-edges and non-manifold vertices. Returns the
 * number of faces newly marked, or a negative status. */
static long mark_bad(const float *P, size_t nv, const uint32_t *F, size_t nt, uint8_t *keep) {
  (void)P;
  size_t nh = 3 * nt;
  hedge *und = NULL, *dir = NULL;
  uint32_t *bout = NULL, *deg = NULL, *first = NULL;
  uint8_t *bad_v = NULL;
  long marked = 0;
  /* Work on the kept faces only: compact their indices into a temporary face array. */
  uint32_t *G = NULL, *gf = NULL;
  size_t ng = 0;
  HFC_NEW_ARRAY(G, 3 * nt + 3);
  HFC_NEW_ARRAY(gf, nt + 1);
  if (!G || !gf) {
    marked = hfc_error_set(HFC_ENOMEM, "out of memory");
    goto out;
  }
  for (size_t f = 0; f < nt; f++)
    if (keep[f]) {
      memcpy(G + 3 * ng, F + 3 * f, 3 * sizeof *F);
      gf[ng++] = (uint32_t)f;
    }
  nh = 3 * ng;
  und = build_hedges(G, ng, 0);
  dir = build_hedges(G, ng, 1);
  HFC_NEW_ZEROED(bout, nv ? nv : 1);
  HFC_NEW_ZEROED(deg, nv ? nv : 1);
  HFC_NEW_ARRAY(first, nv ? nv : 1);
  HFC_NEW_ZEROED(bad_v, nv ? nv : 1);
  if (!und || !dir || !bout || !deg || !first || !bad_v) {
    marked = hfc_error_set(HFC_ENOMEM, "out of memory");
    goto out;
  }
  for (size_t i = 0; i < nh;) {
    size_t j = i;
    while (j < nh && und[j].key == und[i].key) j++;
    int bad = (j - i > 2) || (j - i == 2 && he_from(G, und[i].h) == he_from(G, und[i + 1].h));
    if (j - i == 1) bout[he_from(G, und[i].h)]++;
    if (bad)
      for (size_t q = i; q < j; q++) {
        uint32_t f = gf[und[q].h / 3];
        if (keep[f]) {
          keep[f] = 0;
          marked++;
        }
      }
    i = j;
  }
  fan_starts(G, dir, nh, deg, first, bad_v);
  memset(bad_v, 0, nv);
  for (size_t v = 0; v < nv; v++)
    if (bout[v] > 1 || (deg[v] && !vertex_manifold(G, dir, nh, first[v], deg[v]))) bad_v[v] = 1;
  for (size_t g = 0; g < ng; g++) {
    const uint32_t *t = G + 3 * g;
    if ((bad_v[t[0]] || bad_v[t[1]] || bad_v[t[2]]) && keep[gf[g]]) {
      keep[gf[g]] = 0;
      marked++;
    }
  }
out:
  free(G);
  free(gf);
  free(und);
  free(dir);
  free(bout);
  free(deg);
  free(first);
  free(bad_v);
  return marked;
}

/* Steps 2 and 3 of the trim on the faces with keep[f]; fills *out. */
static int repair_and_fill(const float *P, size_t nv, const uint32_t *F, size_t nt, uint8_t *keep,
                           hfc_mesh **out) {
  hfc_mesh *c = NULL, *m = NULL;
  hedge *und = NULL;
  uint32_t *next = NULL;
  uint8_t *seen = NULL;
  int rc = 0;
  for (int iter = 0; iter < 100; iter++) {
    long k = mark_bad(P, nv, F, nt, keep);
    if (k < 0) return (int)k;
    if (k == 0) break;
  }
  HFC_CHECK_GOTO(rc, compact(P, nv, F, nt, keep, &c), out);
  size_t cv = c->n_vertices, ct = c->n_faces, nh = 3 * ct;
  const uint32_t *G = c->face_vertices;
  und = build_hedges(G, ct, 0);
  HFC_NEW_ARRAY(next, cv ? cv : 1);
  HFC_NEW_ZEROED(seen, cv ? cv : 1);
  if (!und || !next || !seen) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t v = 0; v < cv; v++) next[v] = UINT32_MAX;
  size_t n_boundary = 0;
  for (size_t i = 0; i < nh;) {
    size_t j = i;
    while (j < nh && und[j].key == und[i].key) j++;
    if (j - i == 1) {
      next[he_from(G, und[i].h)] = he_to(G, und[i].h);
      n_boundary++;
    }
    i = j;
  }
  /* Each boundary vertex has one outgoing boundary half-edge (mark_bad removed the rest), so
   * the boundary is a set of simple loops. Loop of L >= 4: L triangles around a new centroid
   * vertex; L == 3: one triangle. Reversed against the boundary half-edges so that the
   * orientation stays consistent. */
  size_t add_v = 0, add_t = 0;
  for (size_t v = 0; v < cv; v++) {
    if (next[v] == UINT32_MAX || seen[v]) continue;
    size_t L = 0;
    for (uint32_t w = (uint32_t)v; !seen[w]; w = next[w]) {
      seen[w] = 1;
      L++;
      if (next[w] == UINT32_MAX)
        HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "hole filling: open boundary");
    }
    add_v += L > 3;
    add_t += L > 3 ? L : 1;
  }
  HFC_CHECK_GOTO(rc, hfc_mesh_create(cv + add_v, ct + add_t, 3 * (ct + add_t), 0, &m), out);
  memcpy(m->positions, c->positions, 3 * cv * sizeof *c->positions);
  memcpy(m->face_vertices, G, 3 * ct * sizeof *G);
  memset(seen, 0, cv);
  size_t nvo = cv, nto = ct;
  for (size_t v = 0; v < cv; v++) {
    if (next[v] == UINT32_MAX || seen[v]) continue;
    size_t L = 0;
    double cen[3] = {0, 0, 0};
    for (uint32_t w = (uint32_t)v; !seen[w]; w = next[w]) {
      seen[w] = 1;
      L++;
      for (int q = 0; q < 3; q++) cen[q] += c->positions[3 * w + q];
    }
    uint32_t *T = m->face_vertices;
    if (L == 3) {
      uint32_t a = (uint32_t)v, b = next[a], d = next[b];
      T[3 * nto] = d;
      T[3 * nto + 1] = b;
      T[3 * nto + 2] = a;
      nto++;
      continue;
    }
    for (int q = 0; q < 3; q++) m->positions[3 * nvo + q] = (float)(cen[q] / (double)L);
    uint32_t w = (uint32_t)v;
    for (size_t i = 0; i < L; i++, w = next[w]) {
      T[3 * nto] = next[w];
      T[3 * nto + 1] = w;
      T[3 * nto + 2] = (uint32_t)nvo;
      nto++;
    }
    nvo++;
  }
  for (size_t f = 0; f <= nto; f++) m->face_offsets[f] = (uint32_t)(3 * f);
  (void)n_boundary;
  *out = m;
  m = NULL;
out:
  hfc_mesh_free(c);
  hfc_mesh_free(m);
  free(und);
  free(next);
  free(seen);
  return rc;
}

int hfc_meshclean_fill_holes(const hfc_mesh *m, hfc_mesh **out) {
  HFC_FORWARD_IF_ERROR(check_triangles(m, "mesh"));
  uint8_t *keep = hfc_malloc_array(m->n_faces ? m->n_faces : 1, 1);
  if (!keep) return hfc_error_set(HFC_ENOMEM, "out of memory");
  memset(keep, 1, m->n_faces);
  int rc = repair_and_fill(m->positions, m->n_vertices, m->face_vertices, m->n_faces, keep, out);
  free(keep);
  return rc;
}

int hfc_meshclean_trim(const hfc_mesh *m, hfc_meshclean_inside_fn inside, void *ctx,
                       const char *label, hfc_mesh **out, size_t *n_removed) {
  *out = NULL;
  HFC_FORWARD_IF_ERROR(check_triangles(m, label));
  size_t nt = m->n_faces, removed = 0;
  uint8_t *keep = NULL;
  hfc_mesh *filled = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(keep, nt ? nt : 1);
  if (!keep) return hfc_error_set(HFC_ENOMEM, "out of memory");
  const float *P = m->positions;
  const uint32_t *F = m->face_vertices;
  for (size_t f = 0; f < nt; f++) {
    double X[3];
    for (int c = 0; c < 3; c++)
      X[c] = ((double)P[3 * F[3 * f] + c] + P[3 * F[3 * f + 1] + c] + P[3 * F[3 * f + 2] + c]) / 3;
    keep[f] = inside(ctx, X) != 0;
    removed += !keep[f];
  }
  if (n_removed) *n_removed = removed;
  HFC_CHECK_GOTO(rc, repair_and_fill(P, m->n_vertices, F, nt, keep, &filled), out);
  if (filled->n_faces == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no surface left inside the visual hull", label);
  HFC_CHECK_GOTO(rc, hfc_meshclean_largest_component(filled, out, NULL), out);
out:
  free(keep);
  hfc_mesh_free(filled);
  return rc;
}

int hfc_meshclean_orient_outward(hfc_mesh *m) {
  hfc_meshclean_report r;
  HFC_FORWARD_IF_ERROR(hfc_meshclean_check(m, "mesh", &r));
  if (r.signed_volume >= 0) return 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t *t = m->face_vertices + 3 * f, s = t[1];
    t[1] = t[2];
    t[2] = s;
  }
  return 0;
}
