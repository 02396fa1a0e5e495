#include "geom/hfc_mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

int hfc_mesh_create(size_t n_vertices, size_t n_faces, size_t n_corners, unsigned attrs,
                    hfc_mesh **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(
      n_vertices > HFC_MESH_MAX_COUNT || n_corners > HFC_MESH_MAX_COUNT || n_faces > n_corners,
      HFC_ERANGE, "mesh too large (%zu vertices, %zu faces, %zu corners)", n_vertices, n_faces,
      n_corners);
  hfc_mesh *m = calloc(1, sizeof *m);
  HFC_RETURN_ERROR_IF(!m, HFC_ENOMEM, "out of memory");
  m->n_vertices = n_vertices;
  m->n_faces = n_faces;
  int bad = !HFC_NEW_ZEROED(m->positions, 3 * n_vertices) ||
            !HFC_NEW_ZEROED(m->face_offsets, n_faces + 1) ||
            !HFC_NEW_ZEROED(m->face_vertices, n_corners);
  if (!bad && (attrs & HFC_MESH_NORMALS)) bad = !HFC_NEW_ZEROED(m->normals, 3 * n_vertices);
  if (!bad && (attrs & HFC_MESH_UVS)) bad = !HFC_NEW_ZEROED(m->uvs, 2 * n_vertices);
  if (!bad && (attrs & HFC_MESH_COLORS)) {
    bad = !HFC_NEW_ZEROED(m->colors, 4 * n_vertices);
    for (size_t i = 0; !bad && i < n_vertices; i++) m->colors[4 * i + 3] = 255;
  }
  if (!bad && (attrs & HFC_MESH_FACE_TEXCOORDS)) {
    bad = !HFC_NEW_ARRAY(m->face_texcoords, n_corners);
    for (size_t i = 0; !bad && i < n_corners; i++) m->face_texcoords[i] = HFC_MESH_NONE;
  }
  if (!bad && (attrs & HFC_MESH_FACE_NORMALS)) {
    bad = !HFC_NEW_ARRAY(m->face_normals, n_corners);
    for (size_t i = 0; !bad && i < n_corners; i++) m->face_normals[i] = HFC_MESH_NONE;
  }
  if (bad) {
    hfc_mesh_free(m);
    return HFC_ENOMEM;
  }
  *out = m;
  return HFC_OK;
}

void hfc_mesh_free(hfc_mesh *m) {
  if (!m) return;
  free(m->positions);
  free(m->normals);
  free(m->colors);
  free(m->uvs);
  free(m->face_offsets);
  free(m->face_vertices);
  free(m->texcoords);
  free(m->face_texcoords);
  free(m->obj_normals);
  free(m->face_normals);
  for (size_t g = 0; m->group_names && g < m->n_groups; g++) free(m->group_names[g]);
  free(m->group_names);
  free(m->face_groups);
  free(m);
}

/* Copy of n elements of size bytes, NULL for NULL; sets *bad on allocation failure. */
static void *dup_array(const void *src, size_t n, size_t size, int *bad) {
  if (!src || *bad) return NULL;
  void *d = hfc_malloc_array(n, size);
  if (!d) {
    *bad = 1;
    return NULL;
  }
  if (n) memcpy(d, src, n * size);
  return d;
}

int hfc_mesh_clone(const hfc_mesh *m, hfc_mesh **out) {
  *out = NULL;
  hfc_mesh *c = calloc(1, sizeof *c);
  HFC_RETURN_ERROR_IF(!c, HFC_ENOMEM, "out of memory");
  *c = *m;
  size_t nv = m->n_vertices, nc = hfc_mesh_n_corners(m);
  int bad = 0;
  c->positions = dup_array(m->positions, 3 * nv, sizeof(float), &bad);
  c->normals = dup_array(m->normals, 3 * nv, sizeof(float), &bad);
  c->colors = dup_array(m->colors, 4 * nv, 1, &bad);
  c->uvs = dup_array(m->uvs, 2 * nv, sizeof(float), &bad);
  c->face_offsets = dup_array(m->face_offsets, m->n_faces + 1, sizeof(uint32_t), &bad);
  c->face_vertices = dup_array(m->face_vertices, nc, sizeof(uint32_t), &bad);
  c->texcoords = dup_array(m->texcoords, 2 * m->n_texcoords, sizeof(float), &bad);
  c->face_texcoords = dup_array(m->face_texcoords, nc, sizeof(uint32_t), &bad);
  c->obj_normals = dup_array(m->obj_normals, 3 * m->n_obj_normals, sizeof(float), &bad);
  c->face_normals = dup_array(m->face_normals, nc, sizeof(uint32_t), &bad);
  c->face_groups = dup_array(m->face_groups, m->n_faces, sizeof(uint32_t), &bad);
  c->group_names = NULL;
  c->n_groups = 0;
  if (!bad && m->n_groups) {
    c->group_names = hfc_calloc_array(m->n_groups, sizeof(char *));
    bad = !c->group_names;
    for (size_t g = 0; !bad && g < m->n_groups; g++) {
      c->group_names[g] = hfc_strdup(m->group_names[g]);
      bad = !c->group_names[g];
      c->n_groups = g + 1;
    }
  }
  if (bad) {
    hfc_mesh_free(c);
    return HFC_ENOMEM;
  }
  *out = c;
  return HFC_OK;
}

int64_t hfc_mesh_find_group(const hfc_mesh *m, const char *name) {
  for (size_t g = 0; g < m->n_groups; g++)
    if (strcmp(m->group_names[g], name) == 0) return (int64_t)g;
  return -1;
}

int64_t hfc_mesh_add_group(hfc_mesh *m, const char *name) {
  int64_t found = hfc_mesh_find_group(m, name);
  if (found >= 0) return found;
  if (!m->face_groups) HFC_NEW_ZEROED(m->face_groups, m->n_faces);
  if (!m->face_groups) return HFC_ENOMEM;
  char **names = hfc_realloc_array(m->group_names, m->n_groups + 1, sizeof(char *));
  if (!names) return HFC_ENOMEM;
  m->group_names = names;
  names[m->n_groups] = hfc_strdup(name);
  if (!names[m->n_groups]) return HFC_ENOMEM;
  return (int64_t)m->n_groups++;
}

/* Marks used entries of a pool, then numbers them in their original order.
 * remap[i] is the new index of pool entry i, HFC_MESH_NONE when unused. */
static int compact_pool(const uint32_t *refs, size_t n_refs, size_t pool_size, uint32_t **remap,
                        size_t *n_used) {
  *remap = NULL;
  *n_used = 0;
  uint32_t *r = hfc_malloc_array(pool_size, sizeof *r);
  if (!r) return HFC_ENOMEM;
  for (size_t i = 0; i < pool_size; i++) r[i] = HFC_MESH_NONE;
  for (size_t i = 0; i < n_refs; i++)
    if (refs[i] != HFC_MESH_NONE) r[refs[i]] = 0;
  size_t k = 0;
  for (size_t i = 0; i < pool_size; i++)
    if (r[i] == 0) r[i] = (uint32_t)k++;
  *remap = r;
  *n_used = k;
  return HFC_OK;
}

static void gather(void *dst, const void *src, const uint32_t *remap, size_t n_src, size_t elem) {
  for (size_t i = 0; i < n_src; i++)
    if (remap[i] != HFC_MESH_NONE)
      memcpy((char *)dst + (size_t)remap[i] * elem, (const char *)src + i * elem, elem);
}

int hfc_mesh_extract_faces(const hfc_mesh *m, const uint8_t *keep_face, hfc_mesh **out,
                           uint32_t **vertex_map) {
  *out = NULL;
  if (vertex_map) *vertex_map = NULL;
  int rc = HFC_OK;
  hfc_mesh *r = NULL;
  uint32_t *vremap = NULL, *tremap = NULL, *nremap = NULL, *gremap = NULL, *corners = NULL;
  uint32_t *vmap = NULL;

  size_t n_faces = 0, n_corners = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (keep_face[f]) {
      n_faces++;
      n_corners += hfc_mesh_face_size(m, f);
    }
  /* The kept corners in order: the pools are compacted from these references. */
  HFC_NEW_ARRAY(corners, n_corners);
  if (!corners) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  size_t k = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (keep_face[f])
      for (uint32_t c = m->face_offsets[f]; c < m->face_offsets[f + 1]; c++) corners[k++] = c;

  uint32_t *refs;
  size_t nv;
  HFC_NEW_ARRAY(refs, n_corners);
  if (!refs) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < n_corners; i++) refs[i] = m->face_vertices[corners[i]];
  rc = compact_pool(refs, n_corners, m->n_vertices, &vremap, &nv);
  if (rc < 0) {
    free(refs);
    goto out;
  }
  unsigned attrs = (m->normals ? HFC_MESH_NORMALS : 0) | (m->colors ? HFC_MESH_COLORS : 0) |
                   (m->uvs ? HFC_MESH_UVS : 0) | (m->face_texcoords ? HFC_MESH_FACE_TEXCOORDS : 0) |
                   (m->face_normals ? HFC_MESH_FACE_NORMALS : 0);
  rc = hfc_mesh_create(nv, n_faces, n_corners, attrs, &r);
  if (rc < 0) {
    free(refs);
    goto out;
  }
  r->has_alpha = m->has_alpha;
  for (size_t i = 0; i < n_corners; i++) r->face_vertices[i] = vremap[refs[i]];
  free(refs);
  gather(r->positions, m->positions, vremap, m->n_vertices, 3 * sizeof(float));
  if (m->normals) gather(r->normals, m->normals, vremap, m->n_vertices, 3 * sizeof(float));
  if (m->colors) gather(r->colors, m->colors, vremap, m->n_vertices, 4);
  if (m->uvs) gather(r->uvs, m->uvs, vremap, m->n_vertices, 2 * sizeof(float));

  size_t fk = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (keep_face[f]) {
      r->face_offsets[fk + 1] = r->face_offsets[fk] + hfc_mesh_face_size(m, f);
      fk++;
    }

  if (m->face_texcoords) {
    for (size_t i = 0; i < n_corners; i++) r->face_texcoords[i] = m->face_texcoords[corners[i]];
    size_t nt;
    HFC_CHECK_GOTO(rc, compact_pool(r->face_texcoords, n_corners, m->n_texcoords, &tremap, &nt),
                   out);
    if (nt) {
      if (!HFC_NEW_ARRAY(r->texcoords, 2 * nt)) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
      gather(r->texcoords, m->texcoords, tremap, m->n_texcoords, 2 * sizeof(float));
    }
    r->n_texcoords = nt;
    for (size_t i = 0; i < n_corners; i++)
      if (r->face_texcoords[i] != HFC_MESH_NONE)
        r->face_texcoords[i] = tremap[r->face_texcoords[i]];
  }
  if (m->face_normals) {
    for (size_t i = 0; i < n_corners; i++) r->face_normals[i] = m->face_normals[corners[i]];
    size_t nn;
    HFC_CHECK_GOTO(rc, compact_pool(r->face_normals, n_corners, m->n_obj_normals, &nremap, &nn),
                   out);
    if (nn) {
      if (!HFC_NEW_ARRAY(r->obj_normals, 3 * nn))
        HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
      gather(r->obj_normals, m->obj_normals, nremap, m->n_obj_normals, 3 * sizeof(float));
    }
    r->n_obj_normals = nn;
    for (size_t i = 0; i < n_corners; i++)
      if (r->face_normals[i] != HFC_MESH_NONE) r->face_normals[i] = nremap[r->face_normals[i]];
  }
  if (m->face_groups && n_faces) {
    uint32_t *fg;
    if (!HFC_NEW_ARRAY(fg, n_faces)) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    fk = 0;
    for (size_t f = 0; f < m->n_faces; f++)
      if (keep_face[f]) fg[fk++] = m->face_groups[f];
    size_t ng;
    rc = compact_pool(fg, n_faces, m->n_groups, &gremap, &ng);
    if (rc < 0) {
      free(fg);
      goto out;
    }
    r->face_groups = fg;
    if (!HFC_NEW_ZEROED(r->group_names, ng)) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    for (size_t g = 0; g < m->n_groups; g++)
      if (gremap[g] != HFC_MESH_NONE) {
        r->group_names[gremap[g]] = hfc_strdup(m->group_names[g]);
        if (!r->group_names[gremap[g]]) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
        r->n_groups++;
      }
    for (size_t f = 0; f < n_faces; f++) fg[f] = gremap[fg[f]];
  }

  if (vertex_map) {
    if (!HFC_NEW_ARRAY(vmap, nv)) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    for (size_t i = 0; i < m->n_vertices; i++)
      if (vremap[i] != HFC_MESH_NONE) vmap[vremap[i]] = (uint32_t)i;
    *vertex_map = vmap;
    vmap = NULL;
  }
  *out = r;
  r = NULL;
out:
  hfc_mesh_free(r);
  free(vmap);
  free(vremap);
  free(tremap);
  free(nremap);
  free(gremap);
  free(corners);
  return rc;
}

int hfc_mesh_extract_group(const hfc_mesh *m, const char *group, hfc_mesh **out,
                           uint32_t **vertex_map) {
  *out = NULL;
  if (vertex_map) *vertex_map = NULL;
  int64_t g = hfc_mesh_find_group(m, group);
  HFC_RETURN_ERROR_IF(g < 0, HFC_EINVAL, "mesh has no group \"%s\" (%zu groups)", group,
                      m->n_groups);
  uint8_t *keep;
  if (!HFC_NEW_ARRAY(keep, m->n_faces)) return HFC_ENOMEM;
  for (size_t f = 0; f < m->n_faces; f++) keep[f] = m->face_groups[f] == (uint32_t)g;
  int rc = hfc_mesh_extract_faces(m, keep, out, vertex_map);
  free(keep);
  return rc;
}

int hfc_mesh_triangulate(const hfc_mesh *m, hfc_mesh **out) {
  *out = NULL;
  size_t n_tris = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t k = hfc_mesh_face_size(m, f);
    n_tris += k >= 3 ? k - 2 : 0;
  }
  hfc_mesh *r;
  unsigned attrs = (m->normals ? HFC_MESH_NORMALS : 0) | (m->colors ? HFC_MESH_COLORS : 0) |
                   (m->uvs ? HFC_MESH_UVS : 0) | (m->face_texcoords ? HFC_MESH_FACE_TEXCOORDS : 0) |
                   (m->face_normals ? HFC_MESH_FACE_NORMALS : 0);
  HFC_RETURN_ERROR_IF(n_tris > HFC_MESH_MAX_COUNT / 3, HFC_ERANGE,
                      "mesh too large to triangulate (%zu triangles)", n_tris);
  HFC_FORWARD_IF_ERROR(hfc_mesh_create(m->n_vertices, n_tris, 3 * n_tris, attrs, &r));
  size_t nv = m->n_vertices;
  memcpy(r->positions, m->positions, 3 * nv * sizeof(float));
  if (m->normals) memcpy(r->normals, m->normals, 3 * nv * sizeof(float));
  if (m->colors) memcpy(r->colors, m->colors, 4 * nv);
  if (m->uvs) memcpy(r->uvs, m->uvs, 2 * nv * sizeof(float));
  r->has_alpha = m->has_alpha;
  int bad = 0;
  if (m->n_texcoords) {
    r->texcoords = dup_array(m->texcoords, 2 * m->n_texcoords, sizeof(float), &bad);
    r->n_texcoords = m->n_texcoords;
  }
  if (m->n_obj_normals) {
    r->obj_normals = dup_array(m->obj_normals, 3 * m->n_obj_normals, sizeof(float), &bad);
    r->n_obj_normals = m->n_obj_normals;
  }
  if (!bad && m->face_groups) {
    r->face_groups = hfc_malloc_array(n_tris, sizeof(uint32_t));
    r->group_names = hfc_calloc_array(m->n_groups, sizeof(char *));
    bad = !r->face_groups || !r->group_names;
    for (size_t g = 0; !bad && g < m->n_groups; g++) {
      r->group_names[g] = hfc_strdup(m->group_names[g]);
      bad = !r->group_names[g];
      r->n_groups = g + 1;
    }
  }
  if (bad) {
    hfc_mesh_free(r);
    return HFC_ENOMEM;
  }
  size_t t = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t c0 = m->face_offsets[f], k = hfc_mesh_face_size(m, f);
    for (uint32_t i = 1; i + 1 < k; i++, t++) {
      uint32_t src[3] = {c0, c0 + i, c0 + i + 1};
      r->face_offsets[t + 1] = (uint32_t)(3 * (t + 1));
      for (int j = 0; j < 3; j++) {
        r->face_vertices[3 * t + j] = m->face_vertices[src[j]];
        if (m->face_texcoords) r->face_texcoords[3 * t + j] = m->face_texcoords[src[j]];
        if (m->face_normals) r->face_normals[3 * t + j] = m->face_normals[src[j]];
      }
      if (m->face_groups) r->face_groups[t] = m->face_groups[f];
    }
  }
  *out = r;
  return HFC_OK;
}

static int all_finite(const float *v, size_t n, size_t *bad_idx) {
  for (size_t i = 0; i < n; i++)
    if (!isfinite(v[i])) {
      *bad_idx = i;
      return 0;
    }
  return 1;
}

static int check_refs(const uint32_t *refs, int allow_none, size_t n_corners, size_t pool,
                      const char *what, const char *pool_name, const hfc_mesh *m,
                      const char *label) {
  if (!refs) return HFC_OK;
  for (size_t f = 0, c = 0; c < n_corners; c++) {
    while (m->face_offsets[f + 1] <= c) f++;
    uint32_t i = refs[c];
    if (i == HFC_MESH_NONE && allow_none) continue;
    HFC_RETURN_ERROR_IF(i >= pool, HFC_ERANGE, "%s: face %zu has %s index %u out of range (%zu %s)",
                        label, f, what, i, pool, pool_name);
  }
  return HFC_OK;
}

static int cmp_name(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Sorted copy of the name pointers: O(g log g), since a hostile OBJ can carry many groups. */
static int check_unique_names(const hfc_mesh *m, const char *label) {
  char **sorted = hfc_malloc_array(m->n_groups, sizeof(char *));
  if (!sorted) return HFC_ENOMEM;
  memcpy(sorted, m->group_names, m->n_groups * sizeof(char *));
  qsort(sorted, m->n_groups, sizeof(char *), cmp_name);
  int rc = HFC_OK;
  for (size_t g = 1; g < m->n_groups && rc == HFC_OK; g++)
    if (strcmp(sorted[g - 1], sorted[g]) == 0)
      rc = hfc_error_set(HFC_EINVAL, "%s: group name \"%s\" appears twice", label, sorted[g]);
  free(sorted);
  return rc;
}

int hfc_mesh_validate(const hfc_mesh *m, const char *label) {
  if (!label) label = "mesh";
  HFC_RETURN_ERROR_IF(!m, HFC_EINVAL, "%s: NULL mesh", label);
  HFC_RETURN_ERROR_IF(!m->positions || !m->face_offsets || !m->face_vertices, HFC_EINVAL,
                      "%s: mesh lacks positions or face arrays", label);
  HFC_RETURN_ERROR_IF(m->n_vertices > HFC_MESH_MAX_COUNT || m->n_texcoords > HFC_MESH_MAX_COUNT ||
                          m->n_obj_normals > HFC_MESH_MAX_COUNT,
                      HFC_ERANGE, "%s: too many vertices or attributes", label);
  HFC_RETURN_ERROR_IF(m->face_offsets[0] != 0, HFC_EINVAL, "%s: face_offsets[0] is %u, not 0",
                      label, m->face_offsets[0]);
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t a = m->face_offsets[f], b = m->face_offsets[f + 1];
    HFC_RETURN_ERROR_IF(b < a || b - a < 3, HFC_EINVAL,
                        "%s: face %zu has %lld vertices (at least 3 needed)", label, f,
                        (long long)b - (long long)a);
  }
  size_t nc = hfc_mesh_n_corners(m);
  HFC_FORWARD_IF_ERROR(
      check_refs(m->face_vertices, 0, nc, m->n_vertices, "vertex", "vertices", m, label));
  HFC_FORWARD_IF_ERROR(check_refs(m->face_texcoords, 1, nc, m->n_texcoords, "texture coordinate",
                                  "texture coordinates", m, label));
  HFC_FORWARD_IF_ERROR(
      check_refs(m->face_normals, 1, nc, m->n_obj_normals, "normal", "normals", m, label));
  HFC_RETURN_ERROR_IF(m->n_texcoords && !m->texcoords, HFC_EINVAL,
                      "%s: %zu texture coordinates but no array", label, m->n_texcoords);
  HFC_RETURN_ERROR_IF(m->n_obj_normals && !m->obj_normals, HFC_EINVAL,
                      "%s: %zu normals but no array", label, m->n_obj_normals);
  size_t i;
  HFC_RETURN_ERROR_IF(!all_finite(m->positions, 3 * m->n_vertices, &i), HFC_ERANGE,
                      "%s: vertex %zu has a non-finite coordinate", label, i / 3);
  HFC_RETURN_ERROR_IF(m->normals && !all_finite(m->normals, 3 * m->n_vertices, &i), HFC_ERANGE,
                      "%s: vertex %zu has a non-finite normal", label, i / 3);
  HFC_RETURN_ERROR_IF(m->uvs && !all_finite(m->uvs, 2 * m->n_vertices, &i), HFC_ERANGE,
                      "%s: vertex %zu has a non-finite texture coordinate", label, i / 2);
  HFC_RETURN_ERROR_IF(m->texcoords && !all_finite(m->texcoords, 2 * m->n_texcoords, &i), HFC_ERANGE,
                      "%s: texture coordinate %zu is not finite", label, i / 2);
  HFC_RETURN_ERROR_IF(m->obj_normals && !all_finite(m->obj_normals, 3 * m->n_obj_normals, &i),
                      HFC_ERANGE, "%s: normal %zu is not finite", label, i / 3);
  if (m->n_groups) {
    HFC_RETURN_ERROR_IF(!m->group_names || !m->face_groups, HFC_EINVAL,
                        "%s: %zu groups but no group arrays", label, m->n_groups);
    for (size_t g = 0; g < m->n_groups; g++)
      HFC_RETURN_ERROR_IF(!m->group_names[g], HFC_EINVAL, "%s: group %zu has no name", label, g);
    HFC_FORWARD_IF_ERROR(check_unique_names(m, label));
    for (size_t f = 0; f < m->n_faces; f++)
      HFC_RETURN_ERROR_IF(m->face_groups[f] >= m->n_groups, HFC_ERANGE,
                          "%s: face %zu has group index %u out of range (%zu groups)", label, f,
                          m->face_groups[f], m->n_groups);
  } else {
    HFC_RETURN_ERROR_IF(m->face_groups != NULL && m->n_faces, HFC_EINVAL,
                        "%s: face groups without group names", label);
  }
  return HFC_OK;
}

int hfc_mesh_bounds(const hfc_mesh *m, float lo[3], float hi[3]) {
  HFC_RETURN_ERROR_IF(m->n_vertices == 0, HFC_EINVAL, "empty mesh has no bounds");
  for (int k = 0; k < 3; k++) lo[k] = hi[k] = m->positions[k];
  for (size_t i = 1; i < m->n_vertices; i++)
    for (int k = 0; k < 3; k++) {
      float v = m->positions[3 * i + k];
      if (v < lo[k]) lo[k] = v;
      if (v > hi[k]) hi[k] = v;
    }
  return HFC_OK;
}
