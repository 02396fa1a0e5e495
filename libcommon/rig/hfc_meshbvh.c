#include "rig/hfc_meshbvh.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"
#include "geom/hfc_tri.h"

#define LEAF_SIZE 4
#define MAX_DEPTH 64

typedef struct node {
  double lo[3], hi[3];
  uint32_t first; /* leaf: first index into order; inner: left child (right = left + 1) */
  uint32_t count; /* leaf: triangle count; inner: 0 */
} node;

struct hfc_meshbvh {
  size_t n_tris;
  double *v; /* [9 * n_tris] corner positions, in tree order */
  uint32_t *tri_vertices; /* [3 * n_tris] in tree order */
  uint32_t *order;        /* [n_tris] original index of each tree-order triangle */
  node *nodes;
  size_t n_nodes;
};

typedef struct build_ctx {
  const float *pos;
  const uint32_t *tris;
  double *centroid; /* [3 * n_tris] */
  uint32_t *order;
  node *nodes;
  size_t n_nodes;
} build_ctx;

static void tri_bounds(build_ctx *c, uint32_t first, uint32_t count, double lo[3], double hi[3]) {
  for (int k = 0; k < 3; k++) lo[k] = DBL_MAX, hi[k] = -DBL_MAX;
  for (uint32_t i = first; i < first + count; i++) {
    const uint32_t *t = c->tris + 3 * (size_t)c->order[i];
    for (int q = 0; q < 3; q++)
      for (int k = 0; k < 3; k++) {
        double x = c->pos[3 * (size_t)t[q] + k];
        if (x < lo[k]) lo[k] = x;
        if (x > hi[k]) hi[k] = x;
      }
  }
}

/* Key order of triangles i and j along axis: centroid, ties by index (a strict total order, so
 * the split does not depend on the selection's path). */
static int key_less(const double *cen, int axis, uint32_t i, uint32_t j) {
  double x = cen[3 * (size_t)i + axis], y = cen[3 * (size_t)j + axis];
  return x < y || (x == y && i < j);
}

/* Quickselect: afterwards a[k] is the k-th smallest and a[0..k-1] <= a[k] <= a[k+1..]. */
static void select_kth(uint32_t *a, size_t n, size_t k, const double *cen, int axis) {
  size_t lo = 0, hi = n - 1;
  while (lo < hi) {
    uint32_t pivot = a[lo + (hi - lo) / 2];
    size_t i = lo, j = hi;
    while (i <= j) {
      while (key_less(cen, axis, a[i], pivot)) i++;
      while (key_less(cen, axis, pivot, a[j])) j--;
      if (i <= j) {
        uint32_t t = a[i];
        a[i] = a[j];
        a[j] = t;
        i++;
        if (j == 0) break;
        j--;
      }
    }
    if (k <= j)
      hi = j;
    else if (k >= i)
      lo = i;
    else
      return;
  }
}

static void build_node(build_ctx *c, size_t idx, uint32_t first, uint32_t count, int depth) {
  node *n = &c->nodes[idx];
  tri_bounds(c, first, count, n->lo, n->hi);
  if (count <= LEAF_SIZE || depth >= MAX_DEPTH) {
    n->first = first;
    n->count = count;
    return;
  }
  double clo[3] = {DBL_MAX, DBL_MAX, DBL_MAX}, chi[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
  for (uint32_t i = first; i < first + count; i++)
    for (int k = 0; k < 3; k++) {
      double x = c->centroid[3 * (size_t)c->order[i] + k];
      if (x < clo[k]) clo[k] = x;
      if (x > chi[k]) chi[k] = x;
    }
  int axis = 0;
  for (int k = 1; k < 3; k++)
    if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
  uint32_t half = count / 2;
  select_kth(c->order + first, count, half, c->centroid, axis);
  size_t left = c->n_nodes;
  c->n_nodes += 2;
  n->first = (uint32_t)left;
  n->count = 0;
  build_node(c, left, first, half, depth + 1);
  build_node(c, left + 1, first + half, count - half, depth + 1);
}

int hfc_meshbvh_build(const float *positions, size_t n_vertices, const uint32_t *tris,
                      size_t n_tris, hfc_meshbvh **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(n_tris == 0, HFC_EINVAL, "mesh bvh: no triangles");
  HFC_RETURN_ERROR_IF(n_tris >= UINT32_MAX / 2, HFC_ERANGE, "mesh bvh: %zu triangles", n_tris);
  for (size_t i = 0; i < 3 * n_tris; i++)
    HFC_RETURN_ERROR_IF(tris[i] >= n_vertices, HFC_ERANGE,
                        "mesh bvh: triangle %zu has vertex %u out of range (%zu vertices)", i / 3,
                        tris[i], n_vertices);
  int rc = HFC_OK;
  build_ctx c = {positions, tris, NULL, NULL, NULL, 0};
  hfc_meshbvh *b = calloc(1, sizeof *b);
  if (!b) return hfc_error_set(HFC_ENOMEM, "mesh bvh: out of memory");
  HFC_NEW_ARRAY(c.centroid, 3 * n_tris);
  HFC_NEW_ARRAY(b->order, n_tris);
  HFC_NEW_ARRAY(b->nodes, 2 * n_tris);
  HFC_NEW_ARRAY(b->v, 9 * n_tris);
  HFC_NEW_ARRAY(b->tri_vertices, 3 * n_tris);
  if (!c.centroid || !b->order || !b->nodes || !b->v || !b->tri_vertices) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t t = 0; t < n_tris; t++) {
    b->order[t] = (uint32_t)t;
    for (int k = 0; k < 3; k++)
      c.centroid[3 * t + k] = ((double)positions[3 * (size_t)tris[3 * t] + k] +
                               positions[3 * (size_t)tris[3 * t + 1] + k] +
                               positions[3 * (size_t)tris[3 * t + 2] + k]) /
                              3.0;
  }
  c.order = b->order;
  c.nodes = b->nodes;
  c.n_nodes = 1;
  build_node(&c, 0, 0, (uint32_t)n_tris, 0);
  b->n_nodes = c.n_nodes;
  b->n_tris = n_tris;
  for (size_t i = 0; i < n_tris; i++) {
    const uint32_t *t = tris + 3 * (size_t)b->order[i];
    for (int q = 0; q < 3; q++) {
      b->tri_vertices[3 * i + q] = t[q];
      for (int k = 0; k < 3; k++) b->v[9 * i + 3 * q + k] = positions[3 * (size_t)t[q] + k];
    }
  }
out:
  free(c.centroid);
  if (rc < 0) {
    hfc_meshbvh_free(b);
    return rc;
  }
  *out = b;
  return HFC_OK;
}

void hfc_meshbvh_free(hfc_meshbvh *b) {
  if (!b) return;
  free(b->v);
  free(b->tri_vertices);
  free(b->order);
  free(b->nodes);
  free(b);
}

/* Slab test of the segment / ray o + t d, t in [t0, t1], against a box. */
static int box_hit(const node *n, const double o[3], const double inv[3], double t0, double t1) {
  for (int k = 0; k < 3; k++) {
    double a = (n->lo[k] - o[k]) * inv[k], b = (n->hi[k] - o[k]) * inv[k];
    if (a > b) {
      double s = a;
      a = b;
      b = s;
    }
    if (!(a <= t1 && b >= t0)) {
      /* NaN from 0 * inf (origin on a slab plane with a zero direction) counts as inside. */
      if (isnan(a) || isnan(b)) continue;
      return 0;
    }
    if (a > t0) t0 = a;
    if (b < t1) t1 = b;
  }
  return t0 <= t1;
}

/* Moller-Trumbore; returns the ray parameter or -1 when there is no crossing. */
static double tri_hit(const double *v, const double o[3], const double d[3]) {
  double e1[3], e2[3], p[3], s[3], q[3];
  for (int k = 0; k < 3; k++) e1[k] = v[3 + k] - v[k], e2[k] = v[6 + k] - v[k], s[k] = o[k] - v[k];
  p[0] = d[1] * e2[2] - d[2] * e2[1];
  p[1] = d[2] * e2[0] - d[0] * e2[2];
  p[2] = d[0] * e2[1] - d[1] * e2[0];
  double det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
  if (fabs(det) < 1e-300) return -1.0;
  double inv = 1.0 / det;
  double u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv;
  if (u < 0.0 || u > 1.0) return -1.0;
  q[0] = s[1] * e1[2] - s[2] * e1[1];
  q[1] = s[2] * e1[0] - s[0] * e1[2];
  q[2] = s[0] * e1[1] - s[1] * e1[0];
  double w = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
  if (w < 0.0 || u + w > 1.0) return -1.0;
  return (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
}

/* Visits the leaves whose box the segment touches; mode 0 stops at the first hit (returns 1),
 * mode 1 counts every crossing. */
static size_t traverse(const hfc_meshbvh *b, const double o[3], const double d[3], double t0,
                       double t1, uint32_t skip, int count_all) {
  double inv[3];
  for (int k = 0; k < 3; k++) inv[k] = 1.0 / d[k];
  uint32_t stack[2 * MAX_DEPTH + 8];
  size_t sp = 0, hits = 0;
  stack[sp++] = 0;
  while (sp) {
    const node *n = &b->nodes[stack[--sp]];
    if (!box_hit(n, o, inv, t0, t1)) continue;
    if (n->count == 0) {
      stack[sp++] = n->first;
      stack[sp++] = n->first + 1;
      continue;
    }
    for (uint32_t i = n->first; i < n->first + n->count; i++) {
      const uint32_t *tv = b->tri_vertices + 3 * (size_t)i;
      if (tv[0] == skip || tv[1] == skip || tv[2] == skip) continue;
      double t = tri_hit(b->v + 9 * (size_t)i, o, d);
      if (t > t0 && t < t1) {
        if (!count_all) return 1;
        hits++;
      }
    }
  }
  return hits;
}

int hfc_meshbvh_segment_hits(const hfc_meshbvh *b, const double a[3], const double p[3],
                             double t_min, uint32_t skip_vertex) {
  double d[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  return traverse(b, a, d, t_min, 1.0 - t_min, skip_vertex, 0) ? 1 : 0;
}

size_t hfc_meshbvh_ray_crossings(const hfc_meshbvh *b, const double o[3], const double d[3]) {
  return traverse(b, o, d, 0.0, DBL_MAX, UINT32_MAX, 1);
}

int hfc_meshbvh_inside(const hfc_meshbvh *b, const double q[3]) {
  static const double dirs[3][3] = {{0.5773, 0.6189, 0.5326},
                                    {-0.7071, 0.1171, -0.6973},
                                    {0.1543, -0.9121, 0.3797}};
  int votes = 0;
  for (int r = 0; r < 3; r++) votes += (int)(hfc_meshbvh_ray_crossings(b, q, dirs[r]) & 1);
  return votes >= 2;
}

static double box_dist2(const node *n, const double q[3]) {
  double s = 0.0;
  for (int k = 0; k < 3; k++) {
    double e = q[k] < n->lo[k] ? n->lo[k] - q[k] : (q[k] > n->hi[k] ? q[k] - n->hi[k] : 0.0);
    s += e * e;
  }
  return s;
}

double hfc_meshbvh_closest(const hfc_meshbvh *b, const double q[3], double out_point[3],
                           size_t *out_tri) {
  double best = DBL_MAX;
  size_t best_tri = 0;
  uint32_t stack[2 * MAX_DEPTH + 8];
  size_t sp = 0;
  stack[sp++] = 0;
  while (sp) {
    const node *n = &b->nodes[stack[--sp]];
    if (box_dist2(n, q) >= best) continue;
    if (n->count == 0) {
      /* Nearer child last, so it is popped first. */
      double dl = box_dist2(&b->nodes[n->first], q), dr = box_dist2(&b->nodes[n->first + 1], q);
      if (dl < dr) {
        stack[sp++] = n->first + 1;
        stack[sp++] = n->first;
      } else {
        stack[sp++] = n->first;
        stack[sp++] = n->first + 1;
      }
      continue;
    }
    for (uint32_t i = n->first; i < n->first + n->count; i++) {
      double p[3];
      const double *v = b->v + 9 * (size_t)i;
      hfc_tri_closest_point(q, v, v + 3, v + 6, p);
      double d = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                 (p[2] - q[2]) * (p[2] - q[2]);
      if (d < best) {
        best = d;
        best_tri = i;
        memcpy(out_point, p, 3 * sizeof *p);
      }
    }
  }
  if (out_tri) *out_tri = b->order[best_tri];
  return best;
}

void hfc_meshbvh_tri_normal(const hfc_meshbvh *b, size_t t, double n[3]) {
  /* t is an original index; find its tree position. Linear, but only called per joint. */
  size_t i = 0;
  while (i < b->n_tris && b->order[i] != t) i++;
  n[0] = n[1] = n[2] = 0.0;
  if (i == b->n_tris) return;
  const double *v = b->v + 9 * i;
  double e1[3], e2[3];
  for (int k = 0; k < 3; k++) e1[k] = v[3 + k] - v[k], e2[k] = v[6 + k] - v[k];
  n[0] = e1[1] * e2[2] - e1[2] * e2[1];
  n[1] = e1[2] * e2[0] - e1[0] * e2[2];
  n[2] = e1[0] * e2[1] - e1[1] * e2[0];
  double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (l > 0)
    for (int k = 0; k < 3; k++) n[k] /= l;
  else
    n[0] = n[1] = n[2] = 0.0;
}

int hfc_meshbvh_triangles(const hfc_mesh *m, const char *label, uint32_t **tris, size_t *n_tris) {
  *tris = NULL;
  *n_tris = 0;
  size_t n = 0;
  for (size_t f = 0; f < m->n_faces; f++) n += hfc_mesh_face_size(m, f) - 2;
  HFC_RETURN_ERROR_IF(n == 0, HFC_EINVAL, "%s: mesh has no faces", label);
  uint32_t *t = hfc_malloc_array(3 * n, sizeof *t);
  if (!t) return HFC_ENOMEM;
  size_t k = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    const uint32_t *fv = m->face_vertices + m->face_offsets[f];
    uint32_t sz = hfc_mesh_face_size(m, f);
    for (uint32_t c = 1; c + 1 < sz; c++) {
      t[3 * k] = fv[0];
      t[3 * k + 1] = fv[c];
      t[3 * k + 2] = fv[c + 1];
      k++;
    }
  }
  *tris = t;
  *n_tris = n;
  return HFC_OK;
}

int hfc_meshbvh_from_mesh(const hfc_mesh *m, const char *label, hfc_meshbvh **out) {
  uint32_t *tris = NULL;
  size_t nt = 0;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_meshbvh_triangles(m, label, &tris, &nt));
  int rc = hfc_meshbvh_build(m->positions, m->n_vertices, tris, nt, out);
  free(tris);
  return rc;
}
