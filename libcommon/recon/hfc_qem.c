/* Garland-Heckbert edge-collapse decimation (hfc_qem.h).
 *
 * State: double positions, one 10-term symmetric quadric per vertex, per-vertex lists of
 * incident faces (dead faces are skipped and dropped when a list is rewritten), and a lazy
 * binary heap: an entry remembers the version of its first vertex (bumped at every collapse
 * into it) and is discarded at pop time when either vertex died or changed. Validity (link
 * condition, flips) is tested at pop time on the current mesh. */
#include "recon/hfc_qem.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

hfc_qem_opts hfc_qem_opts_default(void) {
  hfc_qem_opts o = {5000, 80.0};
  return o;
}

typedef struct entry {
  double cost;
  double p[3];
  uint32_t u, v; /* u < v */
  uint32_t ver_u, ver_v;
} entry;

typedef struct flist {
  uint32_t *f;
  uint32_t n, cap;
} flist;

typedef struct qem {
  size_t nv, nt, n_alive;
  double *pos;   /* [3 nv] */
  double *Q;     /* [10 nv] */
  uint32_t *tri; /* [3 nt] */
  uint8_t *f_alive, *v_alive;
  uint32_t *ver; /* [nv] */
  flist *vf;     /* [nv] */
  entry *heap;
  size_t n_heap, cap_heap;
  double cos_max;
  uint32_t *nb_u, *nb_v; /* scratch neighbour lists */
  uint32_t cap_nb;
} qem;

static int entry_less(const entry *a, const entry *b) {
  if (a->cost != b->cost) return a->cost < b->cost;
  if (a->u != b->u) return a->u < b->u;
  return a->v < b->v;
}

static int heap_push(qem *q, const entry *e) {
  if (q->n_heap == q->cap_heap) {
    size_t cap = q->cap_heap ? 2 * q->cap_heap : 1024;
    entry *h = hfc_realloc_array(q->heap, cap, sizeof *h);
    if (!h) return HFC_ENOMEM;
    q->heap = h;
    q->cap_heap = cap;
  }
  size_t i = q->n_heap++;
  while (i > 0) {
    size_t p = (i - 1) / 2;
    if (!entry_less(e, &q->heap[p])) break;
    q->heap[i] = q->heap[p];
    i = p;
  }
  q->heap[i] = *e;
  return 0;
}

static entry heap_pop(qem *q) {
  entry top = q->heap[0], last = q->heap[--q->n_heap];
  size_t i = 0, n = q->n_heap;
  for (;;) {
    size_t c = 2 * i + 1;
    if (c >= n) break;
    if (c + 1 < n && entry_less(&q->heap[c + 1], &q->heap[c])) c++;
    if (!entry_less(&q->heap[c], &last)) break;
    q->heap[i] = q->heap[c];
    i = c;
  }
  if (n) q->heap[i] = last;
  return top;
}

static int flist_add(flist *l, uint32_t f) {
  if (l->n == l->cap) {
    uint32_t cap = l->cap ? 2 * l->cap : 8;
    uint32_t *a = hfc_realloc_array(l->f, cap, sizeof *a);
    if (!a) return HFC_ENOMEM;
    l->f = a;
    l->cap = cap;
  }
  l->f[l->n++] = f;
  return 0;
}

static double quadric_eval(const double *Q, const double p[3]) {
  double x = p[0], y = p[1], z = p[2];
  return Q[0] * x * x + 2 * Q[1] * x * y + 2 * Q[2] * x * z + 2 * Q[3] * x + Q[4] * y * y +
         2 * Q[5] * y * z + 2 * Q[6] * y + Q[7] * z * z + 2 * Q[8] * z + Q[9];
}

/* Best position for the edge (u, v) and its cost. */
static void edge_cost(const qem *q, uint32_t u, uint32_t v, entry *e) {
  double Q[10];
  for (int k = 0; k < 10; k++) Q[k] = q->Q[10 * u + k] + q->Q[10 * v + k];
  const double *a = q->pos + 3 * u, *b = q->pos + 3 * v;
  double A00 = Q[0], A01 = Q[1], A02 = Q[2], A11 = Q[4], A12 = Q[5], A22 = Q[7];
  double c00 = A11 * A22 - A12 * A12, c01 = A02 * A12 - A01 * A22, c02 = A01 * A12 - A02 * A11;
  double det = A00 * c00 + A01 * c01 + A02 * c02;
  double tr = A00 + A11 + A22;
  double len2 = 0;
  for (int k = 0; k < 3; k++) len2 += (a[k] - b[k]) * (a[k] - b[k]);
  int solved = 0;
  if (tr > 0 && fabs(det) > 1e-9 * tr * tr * tr) {
    double c11 = A00 * A22 - A02 * A02, c12 = A01 * A02 - A00 * A12, c22 = A00 * A11 - A01 * A01;
    double r0 = -Q[3], r1 = -Q[6], r2 = -Q[8];
    double p[3] = {(c00 * r0 + c01 * r1 + c02 * r2) / det, (c01 * r0 + c11 * r1 + c12 * r2) / det,
                   (c02 * r0 + c12 * r1 + c22 * r2) / det};
    /* A well-conditioned minimiser far from the edge is a near-flat region's artefact. */
    double d2 = 0;
    for (int k = 0; k < 3; k++) {
      double m = 0.5 * (a[k] + b[k]) - p[k];
      d2 += m * m;
    }
    if (isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]) && d2 <= 4 * len2) {
      memcpy(e->p, p, sizeof p);
      e->cost = quadric_eval(Q, p);
      solved = 1;
    }
  }
  if (!solved) {
    double cand[3][3];
    for (int k = 0; k < 3; k++) {
      cand[0][k] = a[k];
      cand[1][k] = b[k];
      cand[2][k] = 0.5 * (a[k] + b[k]);
    }
    int best = 2;
    double bc = quadric_eval(Q, cand[2]);
    for (int i = 0; i < 2; i++) {
      double c = quadric_eval(Q, cand[i]);
      if (c < bc) {
        bc = c;
        best = i;
      }
    }
    memcpy(e->p, cand[best], sizeof e->p);
    e->cost = bc;
  }
  if (!(e->cost > 0)) e->cost = 0;
  e->u = u < v ? u : v;
  e->v = u < v ? v : u;
  e->ver_u = q->ver[e->u];
  e->ver_v = q->ver[e->v];
}

static int push_edge(qem *q, uint32_t u, uint32_t v) {
  entry e;
  edge_cost(q, u, v, &e);
  return heap_push(q, &e);
}

/* Distinct neighbours of v over its alive faces into q's scratch list out; returns the count
 * or -1 on allocation failure. */
static long neighbours(qem *q, uint32_t v, uint32_t **out) {
  flist *l = &q->vf[v];
  if (2 * l->n + 2 > q->cap_nb) {
    uint32_t cap = 2 * l->n + 64;
    uint32_t *a = hfc_realloc_array(q->nb_u, cap, sizeof *a);
    if (!a) return -1;
    q->nb_u = a;
    uint32_t *b = hfc_realloc_array(q->nb_v, cap, sizeof *b);
    if (!b) return -1;
    q->nb_v = b;
    q->cap_nb = cap;
  }
  uint32_t *nb = *out;
  long n = 0;
  for (uint32_t i = 0; i < l->n; i++) {
    uint32_t f = l->f[i];
    if (!q->f_alive[f]) continue;
    for (int c = 0; c < 3; c++) {
      uint32_t w = q->tri[3 * f + c];
      if (w == v) continue;
      long k = 0;
      while (k < n && nb[k] != w) k++;
      if (k == n) nb[n++] = w;
    }
  }
  return n;
}

static void face_normal(const double *a, const double *b, const double *c, double n[3]) {
  double e1[3], e2[3];
  for (int k = 0; k < 3; k++) {
    e1[k] = b[k] - a[k];
    e2[k] = c[k] - a[k];
  }
  n[0] = e1[1] * e2[2] - e1[2] * e2[1];
  n[1] = e1[2] * e2[0] - e1[0] * e2[2];
  n[2] = e1[0] * e2[1] - e1[1] * e2[0];
}

/* Would moving `moved` to p (its partner `other` merging into it) flip or squash a face of
 * moved that does not contain other? */
static int flips(const qem *q, uint32_t moved, uint32_t other, const double p[3]) {
  const flist *l = &q->vf[moved];
  for (uint32_t i = 0; i < l->n; i++) {
    uint32_t f = l->f[i];
    if (!q->f_alive[f]) continue;
    const uint32_t *t = q->tri + 3 * f;
    if (t[0] == other || t[1] == other || t[2] == other) continue;
    const double *P[3], *Pn[3];
    for (int c = 0; c < 3; c++) {
      P[c] = q->pos + 3 * t[c];
      Pn[c] = t[c] == moved ? p : P[c];
    }
    double n0[3], n1[3];
    face_normal(P[0], P[1], P[2], n0);
    face_normal(Pn[0], Pn[1], Pn[2], n1);
    double l0 = sqrt(n0[0] * n0[0] + n0[1] * n0[1] + n0[2] * n0[2]);
    double l1 = sqrt(n1[0] * n1[0] + n1[1] * n1[1] + n1[2] * n1[2]);
    double d = n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2];
    if (!(l1 > 1e-12 * (l0 + 1e-30)) || l1 == 0) return 1;
    if (d < q->cos_max * l0 * l1) return 1;
  }
  return 0;
}

/* Tries to collapse v into u (u < v) at e->p. 1 done, 0 refused, < 0 error. */
static int try_collapse(qem *q, const entry *e) {
  uint32_t u = e->u, v = e->v;
  /* The edge's faces: exactly two (a manifold edge). */
  int n_shared = 0;
  uint32_t opp[2] = {0, 0};
  const flist *lu = &q->vf[u];
  for (uint32_t i = 0; i < lu->n; i++) {
    uint32_t f = lu->f[i];
    if (!q->f_alive[f]) continue;
    const uint32_t *t = q->tri + 3 * f;
    if (t[0] != v && t[1] != v && t[2] != v) continue;
    if (n_shared < 2)
      opp[n_shared] = t[0] != u && t[0] != v ? t[0] : t[1] != u && t[1] != v ? t[1] : t[2];
    n_shared++;
  }
  if (n_shared != 2 || opp[0] == opp[1]) return 0;
  long nu = neighbours(q, u, &q->nb_u), nv;
  if (nu < 0) return HFC_ENOMEM;
  nv = neighbours(q, v, &q->nb_v);
  if (nv < 0) return HFC_ENOMEM;
  long common = 0;
  for (long i = 0; i < nu; i++)
    for (long j = 0; j < nv; j++)
      if (q->nb_u[i] == q->nb_v[j]) common++;
  if (common != 2) return 0; /* link condition */
  if (flips(q, u, v, e->p) || flips(q, v, u, e->p)) return 0;
  /* Collapse. */
  memcpy(q->pos + 3 * u, e->p, sizeof e->p);
  for (int k = 0; k < 10; k++) q->Q[10 * u + k] += q->Q[10 * v + k];
  flist *lv = &q->vf[v];
  for (uint32_t i = 0; i < lv->n; i++) {
    uint32_t f = lv->f[i];
    if (!q->f_alive[f]) continue;
    uint32_t *t = q->tri + 3 * f;
    if (t[0] == u || t[1] == u || t[2] == u) {
      q->f_alive[f] = 0;
      continue;
    }
    for (int c = 0; c < 3; c++)
      if (t[c] == v) t[c] = u;
    if (flist_add(&q->vf[u], f) < 0) return HFC_ENOMEM;
  }
  free(lv->f);
  lv->f = NULL;
  lv->n = lv->cap = 0;
  flist *l = &q->vf[u];
  uint32_t k = 0;
  for (uint32_t i = 0; i < l->n; i++)
    if (q->f_alive[l->f[i]]) l->f[k++] = l->f[i];
  l->n = k;
  q->v_alive[v] = 0;
  q->n_alive--;
  q->ver[u]++;
  long n = neighbours(q, u, &q->nb_u);
  if (n < 0) return HFC_ENOMEM;
  for (long i = 0; i < n; i++)
    if (push_edge(q, u, q->nb_u[i]) < 0) return HFC_ENOMEM;
  return 1;
}

static void qem_free(qem *q) {
  if (q->vf)
    for (size_t v = 0; v < q->nv; v++) free(q->vf[v].f);
  free(q->vf);
  free(q->pos);
  free(q->Q);
  free(q->tri);
  free(q->f_alive);
  free(q->v_alive);
  free(q->ver);
  free(q->heap);
  free(q->nb_u);
  free(q->nb_v);
}

int hfc_qem_decimate(const hfc_mesh *m, const hfc_qem_opts *opts, const char *label,
                     hfc_mesh **out) {
  *out = NULL;
  hfc_qem_opts o = opts ? *opts : hfc_qem_opts_default();
  if (!label) label = "mesh";
  HFC_RETURN_ERROR_IF(o.target_vertices < 4, HFC_EINVAL, "%s: target of %zu vertices is below 4",
                      label, o.target_vertices);
  HFC_RETURN_ERROR_IF(!(o.max_normal_turn_deg > 0 && o.max_normal_turn_deg < 180), HFC_EINVAL,
                      "%s: normal turn limit %g is not in (0, 180) degrees", label,
                      o.max_normal_turn_deg);
  for (size_t f = 0; f < m->n_faces; f++)
    HFC_RETURN_ERROR_IF(hfc_mesh_face_size(m, f) != 3, HFC_EINVAL, "%s: face %zu is not a triangle",
                        label, f);
  qem q;
  memset(&q, 0, sizeof q);
  int rc = 0;
  hfc_mesh *res = NULL;
  uint32_t *map = NULL;
  q.nv = m->n_vertices;
  q.nt = m->n_faces;
  q.cos_max = cos(o.max_normal_turn_deg * M_PI / 180.0);
  HFC_NEW_ARRAY(q.pos, 3 * q.nv + 1);
  HFC_NEW_ZEROED(q.Q, 10 * q.nv + 1);
  HFC_NEW_ARRAY(q.tri, 3 * q.nt + 1);
  HFC_NEW_ZEROED(q.f_alive, q.nt + 1);
  HFC_NEW_ZEROED(q.v_alive, q.nv + 1);
  HFC_NEW_ZEROED(q.ver, q.nv + 1);
  HFC_NEW_ZEROED(q.vf, q.nv + 1);
  HFC_NEW_ARRAY(map, q.nv + 1);
  if (!q.pos || !q.Q || !q.tri || !q.f_alive || !q.v_alive || !q.ver || !q.vf || !map)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  for (size_t i = 0; i < 3 * q.nv; i++) q.pos[i] = m->positions[i];
  memcpy(q.tri, m->face_vertices, 3 * q.nt * sizeof *q.tri);
  for (size_t f = 0; f < q.nt; f++) {
    const uint32_t *t = q.tri + 3 * f;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    q.f_alive[f] = 1;
    double n[3];
    face_normal(q.pos + 3 * t[0], q.pos + 3 * t[1], q.pos + 3 * t[2], n);
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int c = 0; c < 3; c++) {
      q.v_alive[t[c]] = 1;
      if (flist_add(&q.vf[t[c]], (uint32_t)f) < 0)
        HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
    }
    if (!(len > 0)) continue;
    /* Plane quadric weighted by the face area (len / 2). */
    double a = n[0] / len, b = n[1] / len, c = n[2] / len;
    double d = -(a * q.pos[3 * t[0]] + b * q.pos[3 * t[0] + 1] + c * q.pos[3 * t[0] + 2]);
    double w = 0.5 * len,
           K[10] = {a * a, a * b, a * c, a * d, b * b, b * c, b * d, c * c, c * d, d * d};
    for (int k = 0; k < 3; k++)
      for (int j = 0; j < 10; j++) q.Q[10 * t[k] + j] += w * K[j];
  }
  for (size_t v = 0; v < q.nv; v++) q.n_alive += q.v_alive[v];
  for (size_t f = 0; f < q.nt; f++) {
    if (!q.f_alive[f]) continue;
    for (int c = 0; c < 3; c++) {
      uint32_t a = q.tri[3 * f + c], b = q.tri[3 * f + (c + 1) % 3];
      if (a < b && push_edge(&q, a, b) < 0)
        HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
    }
  }
  size_t floor_v = o.target_vertices > 4 ? o.target_vertices : 4;
  while (q.n_alive > floor_v && q.n_heap > 0) {
    entry e = heap_pop(&q);
    if (!q.v_alive[e.u] || !q.v_alive[e.v] || q.ver[e.u] != e.ver_u || q.ver[e.v] != e.ver_v)
      continue;
    int r = try_collapse(&q, &e);
    if (r < 0) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  }
  /* Compact, keeping the original order. */
  size_t kv = 0, kt = 0;
  for (size_t v = 0; v < q.nv; v++) map[v] = q.v_alive[v] ? (uint32_t)kv++ : UINT32_MAX;
  for (size_t f = 0; f < q.nt; f++) kt += q.f_alive[f];
  HFC_CHECK_GOTO(rc, hfc_mesh_create(kv, kt, 3 * kt, 0, &res), out);
  for (size_t v = 0; v < q.nv; v++)
    if (q.v_alive[v])
      for (int c = 0; c < 3; c++) res->positions[3 * map[v] + c] = (float)q.pos[3 * v + c];
  kt = 0;
  for (size_t f = 0; f < q.nt; f++) {
    if (!q.f_alive[f]) continue;
    for (int c = 0; c < 3; c++) res->face_vertices[3 * kt + c] = map[q.tri[3 * f + c]];
    kt++;
    res->face_offsets[kt] = (uint32_t)(3 * kt);
  }
  *out = res;
  res = NULL;
out:
  qem_free(&q);
  free(map);
  hfc_mesh_free(res);
  return rc;
}
