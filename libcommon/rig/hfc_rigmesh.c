#include "rig/hfc_rigmesh.h"

#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

static uint32_t uf_find(uint32_t *p, uint32_t x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return (x > y) - (x < y);
}

/* Component root of every vertex (UINT32_MAX for an unused vertex) in *root_of. */
static int components(const hfc_mesh *m, uint32_t **root_of) {
  size_t nv = m->n_vertices;
  uint32_t *p = hfc_malloc_array(nv + 1, sizeof *p);
  uint8_t *used = hfc_calloc_array(nv + 1, 1);
  if (!p || !used) {
    free(p);
    free(used);
    return HFC_ENOMEM;
  }
  for (size_t i = 0; i < nv; i++) p[i] = (uint32_t)i;
  for (size_t f = 0; f < m->n_faces; f++) {
    const uint32_t *fv = m->face_vertices + m->face_offsets[f];
    uint32_t sz = hfc_mesh_face_size(m, f);
    for (uint32_t c = 0; c < sz; c++) {
      used[fv[c]] = 1;
      uint32_t a = uf_find(p, fv[0]), b = uf_find(p, fv[c]);
      if (a != b) p[a < b ? b : a] = a < b ? a : b;
    }
  }
  for (size_t i = 0; i < nv; i++) p[i] = used[i] ? uf_find(p, (uint32_t)i) : UINT32_MAX;
  free(used);
  *root_of = p;
  return HFC_OK;
}

int hfc_rigmesh_analyse(const hfc_mesh *m, hfc_rigmesh_report *rep) {
  memset(rep, 0, sizeof *rep);
  size_t nv = m->n_vertices, nc = hfc_mesh_n_corners(m);
  uint32_t *root = NULL;
  size_t *count = NULL;
  uint64_t *e = NULL;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, components(m, &root), out);
  HFC_NEW_ZEROED(count, nv + 1);
  HFC_NEW_ARRAY(e, nc + 1);
  if (!count || !e) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t i = 0; i < nv; i++) {
    if (root[i] == UINT32_MAX) {
      rep->n_unused_vertices++;
      continue;
    }
    if (root[i] == i) rep->n_components++;
    count[root[i]]++;
  }
  for (size_t i = 0; i < nv; i++)
    if (count[i] > rep->largest_vertices) rep->largest_vertices = count[i];
  size_t ne = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    const uint32_t *fv = m->face_vertices + m->face_offsets[f];
    uint32_t sz = hfc_mesh_face_size(m, f);
    for (uint32_t c = 0; c < sz; c++) {
      uint32_t a = fv[c], b = fv[(c + 1) % sz];
      if (a == b) continue;
      e[ne++] = a < b ? ((uint64_t)a << 32 | b) : ((uint64_t)b << 32 | a);
    }
  }
  qsort(e, ne, sizeof *e, cmp_u64);
  for (size_t i = 0; i < ne;) {
    size_t j = i;
    while (j < ne && e[j] == e[i]) j++;
    size_t k = j - i;
    if (k == 1) rep->n_boundary_edges++;
    if (k > 2) {
      if (!rep->n_nonmanifold_edges) {
        rep->nonmanifold_edge[0] = (uint32_t)(e[i] >> 32);
        rep->nonmanifold_edge[1] = (uint32_t)(e[i] & 0xffffffffu);
        rep->nonmanifold_faces = k;
      }
      rep->n_nonmanifold_edges++;
    }
    i = j;
  }
out:
  free(root);
  free(count);
  free(e);
  return rc;
}

int hfc_rigmesh_largest_component(const hfc_mesh *m, hfc_mesh **out, uint32_t **vertex_map) {
  *out = NULL;
  if (vertex_map) *vertex_map = NULL;
  size_t nv = m->n_vertices;
  uint32_t *root = NULL;
  size_t *count = NULL;
  uint8_t *keep = NULL;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, components(m, &root), out);
  HFC_NEW_ZEROED(count, nv + 1);
  HFC_NEW_ZEROED(keep, m->n_faces + 1);
  if (!count || !keep) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t i = 0; i < nv; i++)
    if (root[i] != UINT32_MAX) count[root[i]]++;
  size_t best = 0;
  for (size_t i = 0; i < nv; i++)
    if (count[i] > count[best]) best = i;
  for (size_t f = 0; f < m->n_faces; f++)
    keep[f] = root[m->face_vertices[m->face_offsets[f]]] == best;
  rc = hfc_mesh_extract_faces(m, keep, out, vertex_map);
out:
  free(root);
  free(count);
  free(keep);
  return rc;
}

typedef struct keyed_pos {
  float p[3];
  uint32_t i;
} keyed_pos;

static int cmp_pos(const void *a, const void *b) {
  const keyed_pos *x = a, *y = b;
  for (int k = 0; k < 3; k++) {
    if (x->p[k] < y->p[k]) return -1;
    if (x->p[k] > y->p[k]) return 1;
  }
  return (x->i > y->i) - (x->i < y->i);
}

int hfc_rigmesh_weld(const hfc_mesh *m, hfc_mesh **out, uint32_t **map) {
  *out = NULL;
  *map = NULL;
  size_t nv = m->n_vertices, nc = hfc_mesh_n_corners(m);
  keyed_pos *order = NULL;
  uint32_t *rep = NULL, *idx = NULL, *fo = NULL, *fvv = NULL;
  hfc_mesh *w = NULL;
  int rc = HFC_OK;
  HFC_NEW_ARRAY(order, nv + 1);
  HFC_NEW_ARRAY(rep, nv + 1);
  HFC_NEW_ARRAY(idx, nv + 1);
  HFC_NEW_ARRAY(fo, m->n_faces + 1);
  HFC_NEW_ARRAY(fvv, nc + 1);
  if (!order || !rep || !idx || !fo || !fvv) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t i = 0; i < nv; i++) {
    memcpy(order[i].p, m->positions + 3 * i, sizeof order[i].p);
    order[i].i = (uint32_t)i;
  }
  qsort(order, nv, sizeof *order, cmp_pos);
  for (size_t k = 0; k < nv; k++) {
    uint32_t i = order[k].i;
    if (k && order[k].p[0] == order[k - 1].p[0] && order[k].p[1] == order[k - 1].p[1] &&
        order[k].p[2] == order[k - 1].p[2])
      rep[i] = rep[order[k - 1].i];
    else
      rep[i] = i; /* lowest index of its group: the sort breaks ties by index */
  }
  size_t nw = 0;
  for (size_t i = 0; i < nv; i++) idx[i] = rep[i] == i ? (uint32_t)nw++ : idx[rep[i]];
  size_t nf = 0, ncw = 0;
  fo[0] = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    const uint32_t *fv = m->face_vertices + m->face_offsets[f];
    uint32_t sz = hfc_mesh_face_size(m, f);
    size_t start = ncw;
    for (uint32_t c = 0; c < sz; c++) {
      uint32_t v = idx[fv[c]];
      if (ncw > start && fvv[ncw - 1] == v) continue;
      fvv[ncw++] = v;
    }
    while (ncw - start > 1 && fvv[ncw - 1] == fvv[start]) ncw--;
    if (ncw - start < 3) {
      ncw = start;
      continue;
    }
    fo[++nf] = (uint32_t)ncw;
  }
  HFC_CHECK_GOTO(rc, hfc_mesh_create(nw, nf, ncw, 0, &w), out);
  for (size_t i = 0; i < nv; i++)
    if (rep[i] == i) memcpy(w->positions + 3 * (size_t)idx[i], m->positions + 3 * i, 3 * sizeof(float));
  memcpy(w->face_offsets, fo, (nf + 1) * sizeof *fo);
  memcpy(w->face_vertices, fvv, ncw * sizeof *fvv);
  *out = w;
  *map = idx;
  w = NULL;
  idx = NULL;
out:
  free(order);
  free(rep);
  free(idx);
  free(fo);
  free(fvv);
  hfc_mesh_free(w);
  return rc;
}
