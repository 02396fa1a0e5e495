/* Plain-data lifetime and invariant checks of the rigged character (hfc_character.h). */
#include "character/hfc_character.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

int hfc_character_create(hfc_character **out) {
  *out = NULL;
  hfc_character *c = hfc_calloc_array(1, sizeof *c);
  if (!c) return HFC_ENOMEM;
  *out = c;
  return HFC_OK;
}

void hfc_skeleton_clear(hfc_skeleton *s) {
  if (!s) return;
  free(s->names);
  free(s->parents);
  free(s->rest_local);
  free(s->dof_offsets);
  free(s->dofs);
  memset(s, 0, sizeof *s);
}

void hfc_character_free(hfc_character *c) {
  if (!c) return;
  hfc_mesh_free(c->mesh);
  hfc_image_free(c->texture);
  hfc_skeleton_clear(&c->skeleton);
  free(c->skin_joints);
  free(c->skin_weights);
  free(c->rigidity);
  free(c->graph_nodes);
  free(c->graph_radius);
  free(c->graph_edge_offsets);
  free(c->graph_edges);
  free(c->vertex_nodes);
  free(c->vertex_node_weights);
  free(c->landmark_names);
  free(c->landmark_joints);
  free(c->landmark_offsets);
  free(c->blend_names);
  free(c->blend_offsets);
  free(c->blend_vertices);
  free(c->blend_deltas);
  free(c);
}

int hfc_skeleton_alloc(hfc_skeleton *s, size_t n_joints, size_t n_dofs) {
  memset(s, 0, sizeof *s);
  s->n_joints = n_joints;
  s->n_dofs = n_dofs;
  HFC_NEW_ZEROED(s->names, n_joints);
  HFC_NEW_ARRAY(s->parents, n_joints);
  HFC_NEW_ARRAY(s->rest_local, 16 * n_joints);
  HFC_NEW_ZEROED(s->dof_offsets, n_joints + 1);
  if (n_dofs) HFC_NEW_ZEROED(s->dofs, n_dofs);
  if (!s->names || !s->parents || !s->rest_local || !s->dof_offsets || (n_dofs && !s->dofs)) {
    hfc_skeleton_clear(s);
    return HFC_ENOMEM;
  }
  for (size_t j = 0; j < n_joints; j++) {
    s->parents[j] = -1;
    double *M = s->rest_local + 16 * j;
    memset(M, 0, 16 * sizeof *M);
    M[0] = M[5] = M[10] = M[15] = 1.0;
  }
  return HFC_OK;
}

/* Copies n elements of size bytes into a fresh block; NULL source gives NULL. */
static int dup_block(const void *src, size_t n, size_t size, void *dst_ptr) {
  void **dst = dst_ptr;
  *dst = NULL;
  if (!src) return HFC_OK;
  *dst = hfc_malloc_array(n, size);
  if (!*dst) return HFC_ENOMEM;
  if (n) memcpy(*dst, src, n * size);
  return HFC_OK;
}

int hfc_skeleton_copy(const hfc_skeleton *src, hfc_skeleton *dst) {
  int rc = HFC_OK;
  memset(dst, 0, sizeof *dst);
  dst->n_joints = src->n_joints;
  dst->n_dofs = src->n_dofs;
  HFC_CHECK_GOTO(rc, dup_block(src->names, src->n_joints, sizeof *src->names, &dst->names), fail);
  HFC_CHECK_GOTO(rc, dup_block(src->parents, src->n_joints, sizeof *src->parents, &dst->parents),
                 fail);
  HFC_CHECK_GOTO(rc, dup_block(src->rest_local, 16 * src->n_joints, sizeof(double), &dst->rest_local),
                 fail);
  HFC_CHECK_GOTO(
      rc, dup_block(src->dof_offsets, src->n_joints + 1, sizeof(uint32_t), &dst->dof_offsets), fail);
  HFC_CHECK_GOTO(rc, dup_block(src->dofs, src->n_dofs, sizeof *src->dofs, &dst->dofs), fail);
  return HFC_OK;
fail:
  hfc_skeleton_clear(dst);
  return rc;
}

int hfc_character_clone(const hfc_character *c, hfc_character **out) {
  *out = NULL;
  hfc_character *d = NULL;
  int rc = hfc_character_create(&d);
  if (rc < 0) return rc;
  memcpy(d->name, c->name, sizeof d->name);
  size_t nv = c->mesh ? c->mesh->n_vertices : 0;
  size_t n_edges = c->graph_edge_offsets ? c->graph_edge_offsets[c->n_nodes] : 0;
  size_t n_blend = c->blend_offsets ? c->blend_offsets[c->n_blendshapes] : 0;
  if (c->mesh) HFC_CHECK_GOTO(rc, hfc_mesh_clone(c->mesh, &d->mesh), fail);
  if (c->texture) HFC_CHECK_GOTO(rc, hfc_image_clone(c->texture, &d->texture), fail);
  HFC_CHECK_GOTO(rc, hfc_skeleton_copy(&c->skeleton, &d->skeleton), fail);
  d->n_influences = c->n_influences;
  HFC_CHECK_GOTO(rc, dup_block(c->skin_joints, nv * c->n_influences, 4, &d->skin_joints), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->skin_weights, nv * c->n_influences, 4, &d->skin_weights), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->rigidity, nv, 4, &d->rigidity), fail);
  d->n_nodes = c->n_nodes;
  HFC_CHECK_GOTO(rc, dup_block(c->graph_nodes, 3 * c->n_nodes, 4, &d->graph_nodes), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->graph_radius, c->n_nodes, 4, &d->graph_radius), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->graph_edge_offsets, c->n_nodes + 1, 4, &d->graph_edge_offsets),
                 fail);
  HFC_CHECK_GOTO(rc, dup_block(c->graph_edges, n_edges, 4, &d->graph_edges), fail);
  d->n_vertex_nodes = c->n_vertex_nodes;
  HFC_CHECK_GOTO(rc, dup_block(c->vertex_nodes, nv * c->n_vertex_nodes, 4, &d->vertex_nodes), fail);
  HFC_CHECK_GOTO(
      rc, dup_block(c->vertex_node_weights, nv * c->n_vertex_nodes, 4, &d->vertex_node_weights),
      fail);
  d->n_landmarks = c->n_landmarks;
  HFC_CHECK_GOTO(rc,
                 dup_block(c->landmark_names, c->n_landmarks, sizeof *c->landmark_names,
                           &d->landmark_names),
                 fail);
  HFC_CHECK_GOTO(rc, dup_block(c->landmark_joints, c->n_landmarks, 4, &d->landmark_joints), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->landmark_offsets, 3 * c->n_landmarks, 8, &d->landmark_offsets),
                 fail);
  d->n_blendshapes = c->n_blendshapes;
  HFC_CHECK_GOTO(
      rc, dup_block(c->blend_names, c->n_blendshapes, sizeof *c->blend_names, &d->blend_names),
      fail);
  HFC_CHECK_GOTO(rc, dup_block(c->blend_offsets, c->n_blendshapes + 1, 4, &d->blend_offsets), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->blend_vertices, n_blend, 4, &d->blend_vertices), fail);
  HFC_CHECK_GOTO(rc, dup_block(c->blend_deltas, 3 * n_blend, 4, &d->blend_deltas), fail);
  *out = d;
  return HFC_OK;
fail:
  hfc_character_free(d);
  return rc;
}

int32_t hfc_skeleton_find(const hfc_skeleton *s, const char *name) {
  for (size_t j = 0; j < s->n_joints; j++)
    if (strncmp(s->names[j], name, HFC_CHARACTER_NAME_MAX) == 0) return (int32_t)j;
  return -1;
}

static void mat4_mul(const double *A, const double *B, double *C) {
  double r[16];
  for (int i = 0; i < 4; i++)
    for (int k = 0; k < 4; k++) {
      double acc = 0.0;
      for (int m = 0; m < 4; m++) acc += A[4 * i + m] * B[4 * m + k];
      r[4 * i + k] = acc;
    }
  memcpy(C, r, sizeof r);
}

void hfc_skeleton_rest_world(const hfc_skeleton *s, double *B) {
  for (size_t j = 0; j < s->n_joints; j++) {
    int32_t p = s->parents[j];
    if (p < 0)
      memcpy(B + 16 * j, s->rest_local + 16 * j, 16 * sizeof *B);
    else
      mat4_mul(B + 16 * (size_t)p, s->rest_local + 16 * j, B + 16 * j);
  }
}

static int name_ok(const char *name) {
  return memchr(name, '\0', HFC_CHARACTER_NAME_MAX) != NULL && name[0] != '\0';
}

int hfc_skeleton_validate(const hfc_skeleton *s, const char *label) {
  HFC_RETURN_ERROR_IF(s->n_joints == 0, HFC_EFORMAT, "%s: skeleton has no joints", label);
  HFC_RETURN_ERROR_IF(!s->names || !s->parents || !s->rest_local || !s->dof_offsets,
                      HFC_EFORMAT, "%s: skeleton arrays missing", label);
  HFC_RETURN_ERROR_IF(s->parents[0] != -1, HFC_EFORMAT, "%s: joint 0 (%.*s) is not the root",
                      label, HFC_CHARACTER_NAME_MAX, s->names[0]);
  HFC_RETURN_ERROR_IF(s->dof_offsets[0] != 0, HFC_EFORMAT, "%s: dof_offsets[0] is not 0", label);
  for (size_t j = 0; j < s->n_joints; j++) {
    HFC_RETURN_ERROR_IF(!name_ok(s->names[j]), HFC_EFORMAT, "%s: joint %zu has no valid name",
                        label, j);
    if (j > 0)
      HFC_RETURN_ERROR_IF(s->parents[j] < 0 || (size_t)s->parents[j] >= j, HFC_EFORMAT,
                          "%s: joint %zu (%s) has parent %d; parents must come first and only "
                          "joint 0 is a root",
                          label, j, s->names[j], (int)s->parents[j]);
    HFC_RETURN_ERROR_IF(s->dof_offsets[j + 1] < s->dof_offsets[j], HFC_EFORMAT,
                        "%s: joint %zu (%s) has decreasing dof offsets", label, j, s->names[j]);
    const double *M = s->rest_local + 16 * j;
    for (int k = 0; k < 16; k++)
      HFC_RETURN_ERROR_IF(!isfinite(M[k]), HFC_ERANGE, "%s: joint %zu (%s) rest transform not finite",
                          label, j, s->names[j]);
    HFC_RETURN_ERROR_IF(M[12] != 0.0 || M[13] != 0.0 || M[14] != 0.0 || M[15] != 1.0, HFC_EFORMAT,
                        "%s: joint %zu (%s) rest transform last row is not 0 0 0 1", label, j,
                        s->names[j]);
    for (size_t k = 0; k < j; k++)
      HFC_RETURN_ERROR_IF(strcmp(s->names[k], s->names[j]) == 0, HFC_EFORMAT,
                          "%s: joint name %s appears twice", label, s->names[j]);
  }
  HFC_RETURN_ERROR_IF(s->dof_offsets[s->n_joints] != s->n_dofs, HFC_EFORMAT,
                      "%s: dof offsets end at %u, not at the %zu dofs", label,
                      (unsigned)s->dof_offsets[s->n_joints], s->n_dofs);
  HFC_RETURN_ERROR_IF(s->n_dofs && !s->dofs, HFC_EFORMAT, "%s: dofs missing", label);
  for (size_t d = 0; d < s->n_dofs; d++) {
    const hfc_dof *f = s->dofs + d;
    double n2 = f->axis[0] * f->axis[0] + f->axis[1] * f->axis[1] + f->axis[2] * f->axis[2];
    HFC_RETURN_ERROR_IF(!(fabs(n2 - 1.0) < 1e-9), HFC_ERANGE, "%s: dof %zu axis is not a unit vector",
                        label, d);
    HFC_RETURN_ERROR_IF(isnan(f->lo) || isnan(f->hi) || f->lo > f->hi, HFC_ERANGE,
                        "%s: dof %zu limits [%g, %g] are not an interval", label, d, f->lo, f->hi);
  }
  return HFC_OK;
}

/* Checks a fixed-width (index, weight) table whose used weights sum to 1. */
static int check_weight_table(const int32_t *idx, const float *w, size_t nv, size_t width,
                              size_t n_targets, const char *what, const char *label) {
  HFC_RETURN_ERROR_IF(width == 0 || !idx || !w, HFC_EFORMAT, "%s: %s table missing", label, what);
  for (size_t i = 0; i < nv; i++) {
    double sum = 0.0;
    for (size_t k = 0; k < width; k++) {
      int32_t j = idx[i * width + k];
      float wk = w[i * width + k];
      HFC_RETURN_ERROR_IF(!isfinite(wk) || wk < 0.0f, HFC_ERANGE,
                          "%s: vertex %zu %s weight %zu is negative or not finite", label, i, what,
                          k);
      if (j < 0) {
        HFC_RETURN_ERROR_IF(wk != 0.0f, HFC_EFORMAT,
                            "%s: vertex %zu %s slot %zu has a weight but no index", label, i, what, k);
        continue;
      }
      HFC_RETURN_ERROR_IF((size_t)j >= n_targets, HFC_ERANGE,
                          "%s: vertex %zu %s index %d out of range (%zu)", label, i, what, (int)j,
                          n_targets);
      sum += wk;
    }
    HFC_RETURN_ERROR_IF(fabs(sum - 1.0) > 1e-5, HFC_ERANGE, "%s: vertex %zu %s weights sum to %.9g",
                        label, i, what, sum);
  }
  return HFC_OK;
}

int hfc_character_validate(const hfc_character *c, const char *label) {
  HFC_RETURN_ERROR_IF(!c->mesh, HFC_EFORMAT, "%s: character has no mesh", label);
  HFC_FORWARD_IF_ERROR(hfc_mesh_validate(c->mesh, label));
  HFC_FORWARD_IF_ERROR(hfc_skeleton_validate(&c->skeleton, label));
  size_t nv = c->mesh->n_vertices;
  HFC_FORWARD_IF_ERROR(check_weight_table(c->skin_joints, c->skin_weights, nv, c->n_influences,
                                          c->skeleton.n_joints, "skin", label));
  if (c->rigidity)
    for (size_t i = 0; i < nv; i++)
      HFC_RETURN_ERROR_IF(!isfinite(c->rigidity[i]), HFC_ERANGE,
                          "%s: vertex %zu rigidity is not finite", label, i);
  if (c->n_nodes) {
    HFC_RETURN_ERROR_IF(!c->graph_nodes || !c->graph_radius || !c->graph_edge_offsets,
                        HFC_EFORMAT, "%s: graph arrays missing", label);
    HFC_RETURN_ERROR_IF(c->graph_edge_offsets[0] != 0, HFC_EFORMAT,
                        "%s: graph edge offsets do not start at 0", label);
    for (size_t k = 0; k < c->n_nodes; k++) {
      for (int a = 0; a < 3; a++)
        HFC_RETURN_ERROR_IF(!isfinite(c->graph_nodes[3 * k + a]), HFC_ERANGE,
                            "%s: graph node %zu position is not finite", label, k);
      HFC_RETURN_ERROR_IF(!(c->graph_radius[k] > 0.0f) || !isfinite(c->graph_radius[k]),
                          HFC_ERANGE, "%s: graph node %zu radius is not positive", label, k);
      HFC_RETURN_ERROR_IF(c->graph_edge_offsets[k + 1] < c->graph_edge_offsets[k], HFC_EFORMAT,
                          "%s: graph edge offsets decrease at node %zu", label, k);
    }
    size_t n_edges = c->graph_edge_offsets[c->n_nodes];
    HFC_RETURN_ERROR_IF(n_edges && !c->graph_edges, HFC_EFORMAT, "%s: graph edges missing", label);
    for (size_t k = 0; k < c->n_nodes; k++)
      for (uint32_t e = c->graph_edge_offsets[k]; e < c->graph_edge_offsets[k + 1]; e++) {
        uint32_t m = c->graph_edges[e];
        HFC_RETURN_ERROR_IF(m >= c->n_nodes || m == k, HFC_ERANGE,
                            "%s: graph node %zu has edge to %u (self or out of range)", label, k,
                            (unsigned)m);
        int back = 0;
        for (uint32_t f = c->graph_edge_offsets[m]; f < c->graph_edge_offsets[m + 1] && !back; f++)
          back = c->graph_edges[f] == k;
        HFC_RETURN_ERROR_IF(!back, HFC_EFORMAT, "%s: graph edge %zu-%u is not symmetric", label, k,
                            (unsigned)m);
      }
    HFC_FORWARD_IF_ERROR(check_weight_table(c->vertex_nodes, c->vertex_node_weights, nv,
                                            c->n_vertex_nodes, c->n_nodes, "graph-node", label));
  }
  for (size_t l = 0; l < c->n_landmarks; l++) {
    HFC_RETURN_ERROR_IF(!c->landmark_names || !name_ok(c->landmark_names[l]), HFC_EFORMAT,
                        "%s: landmark %zu has no valid name", label, l);
    HFC_RETURN_ERROR_IF(c->landmark_joints[l] < 0 ||
                            (size_t)c->landmark_joints[l] >= c->skeleton.n_joints,
                        HFC_ERANGE, "%s: landmark %s joint %d out of range", label,
                        c->landmark_names[l], (int)c->landmark_joints[l]);
    for (int a = 0; a < 3; a++)
      HFC_RETURN_ERROR_IF(!isfinite(c->landmark_offsets[3 * l + a]), HFC_ERANGE,
                          "%s: landmark %s offset is not finite", label, c->landmark_names[l]);
  }
  if (c->n_blendshapes) {
    HFC_RETURN_ERROR_IF(!c->blend_names || !c->blend_offsets, HFC_EFORMAT,
                        "%s: blendshape arrays missing", label);
    HFC_RETURN_ERROR_IF(c->blend_offsets[0] != 0, HFC_EFORMAT,
                        "%s: blendshape offsets do not start at 0", label);
    for (size_t b = 0; b < c->n_blendshapes; b++) {
      HFC_RETURN_ERROR_IF(!name_ok(c->blend_names[b]), HFC_EFORMAT,
                          "%s: blendshape %zu has no valid name", label, b);
      HFC_RETURN_ERROR_IF(c->blend_offsets[b + 1] < c->blend_offsets[b], HFC_EFORMAT,
                          "%s: blendshape offsets decrease at %s", label, c->blend_names[b]);
      for (uint32_t e = c->blend_offsets[b]; e < c->blend_offsets[b + 1]; e++) {
        HFC_RETURN_ERROR_IF(c->blend_vertices[e] >= nv, HFC_ERANGE,
                            "%s: blendshape %s vertex %u out of range (%zu vertices)", label,
                            c->blend_names[b], (unsigned)c->blend_vertices[e], nv);
        for (int a = 0; a < 3; a++)
          HFC_RETURN_ERROR_IF(!isfinite(c->blend_deltas[3 * (size_t)e + a]), HFC_ERANGE,
                              "%s: blendshape %s delta is not finite", label, c->blend_names[b]);
      }
    }
  }
  return HFC_OK;
}
