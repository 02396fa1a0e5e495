/* Random rigged characters for the character tests and the evaluator benchmark (header-only:
 * included by tests/unit/test_*.c and bench/character_eval.c). Deterministic for a seed. */
#ifndef HFC_TEST_CHARACTER_H
#define HFC_TEST_CHARACTER_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character.h"
#include "character/hfc_fk.h"
#include "core/hfc_alloc.h"
#include "geom/hfc_mesh.h"

/* Sizes of a random character; 0 counts give no graph / landmarks / blendshapes. */
typedef struct hfc_test_character_size {
  size_t n_vertices, n_joints, n_influences, n_nodes, n_vertex_nodes, n_landmarks, n_blendshapes;
  size_t max_joint_dofs; /* each joint gets 0 .. max_joint_dofs dofs (root: exactly that many) */
} hfc_test_character_size;

/* xorshift64* as in hfc_test.h, repeated here so the benchmark needs no cmocka. */
static inline double hfc_tc_uniform(uint64_t *s) {
  *s ^= *s >> 12;
  *s ^= *s << 25;
  *s ^= *s >> 27;
  return (double)((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}
static inline double hfc_tc_range(uint64_t *s, double lo, double hi) {
  return lo + (hi - lo) * hfc_tc_uniform(s);
}
static inline size_t hfc_tc_index(uint64_t *s, size_t n) {
  size_t k = (size_t)(hfc_tc_uniform(s) * (double)n);
  return k < n ? k : n - 1;
}
static inline void hfc_tc_unit(uint64_t *s, double v[3]) {
  double n;
  do {
    for (int a = 0; a < 3; a++) v[a] = hfc_tc_range(s, -1, 1);
    n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  } while (n < 0.2 || n > 1.0);
  for (int a = 0; a < 3; a++) v[a] /= n;
}

/* max_i |a_i - b_i| / max_i |b_i|: the gradient checks' relative error (b the finite
 * differences). 0 when both are exactly zero. */
static inline double hfc_tc_rel_err(const double *a, const double *b, size_t n) {
  double num = 0.0, den = 0.0;
  for (size_t i = 0; i < n; i++) {
    double e = fabs(a[i] - b[i]), m = fabs(b[i]);
    if (e > num || isnan(e)) num = e;
    if (m > den) den = m;
  }
  return den > 0.0 ? num / den : num;
}

/* A random rigid 4x4 (rotation of up to ~1.7 rad, translation in [-tr, tr]^3). */
static inline void hfc_tc_rigid(uint64_t *s, double tr, double *M) {
  double w[3], R[9];
  for (int a = 0; a < 3; a++) w[a] = hfc_tc_range(s, -1, 1);
  hfc_fk_rodrigues(w, R);
  memset(M, 0, 16 * sizeof *M);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) M[4 * i + k] = R[3 * i + k];
    M[4 * i + 3] = hfc_tc_range(s, -tr, tr);
  }
  M[15] = 1.0;
}

/* Random tree skeleton. Returns 0 or a negative status. */
static inline int hfc_tc_skeleton(uint64_t *s, size_t nj, size_t max_dofs, hfc_skeleton *sk) {
  size_t *nd = calloc(nj, sizeof *nd), total = 0;
  if (!nd) return -2;
  for (size_t j = 0; j < nj; j++) {
    nd[j] = j == 0 ? max_dofs : hfc_tc_index(s, max_dofs + 1);
    total += nd[j];
  }
  int rc = hfc_skeleton_alloc(sk, nj, total);
  if (rc < 0) {
    free(nd);
    return rc;
  }
  size_t d = 0;
  for (size_t j = 0; j < nj; j++) {
    snprintf(sk->names[j], HFC_CHARACTER_NAME_MAX, "joint%zu", j);
    sk->parents[j] = j == 0 ? -1 : (int32_t)hfc_tc_index(s, j);
    hfc_tc_rigid(s, j == 0 ? 0.2 : 0.5, sk->rest_local + 16 * j);
    for (size_t k = 0; k < nd[j]; k++, d++) {
      hfc_tc_unit(s, sk->dofs[d].axis);
      sk->dofs[d].lo = -2.0;
      sk->dofs[d].hi = 2.0;
    }
    sk->dof_offsets[j + 1] = (uint32_t)d;
  }
  free(nd);
  return 0;
}

/* Fills a fixed-width table with distinct random targets and positive weights summing to 1
 * (in float); slot width - 1 is left unused on every third vertex when width > 1. */
static inline void hfc_tc_table(uint64_t *s, size_t nv, size_t width, size_t n_targets,
                                int32_t *idx, float *w) {
  for (size_t i = 0; i < nv; i++) {
    size_t used = width > 1 && i % 3 == 2 ? width - 1 : width;
    if (used > n_targets) used = n_targets;
    double sum = 0.0, raw[64];
    for (size_t k = 0; k < width; k++) {
      idx[i * width + k] = -1;
      w[i * width + k] = 0.0f;
    }
    for (size_t k = 0; k < used; k++) {
      int32_t t;
      int dup;
      do {
        t = (int32_t)hfc_tc_index(s, n_targets);
        dup = 0;
        for (size_t m = 0; m < k; m++) dup |= idx[i * width + m] == t;
      } while (dup);
      idx[i * width + k] = t;
      raw[k] = hfc_tc_range(s, 0.05, 1.0);
      sum += raw[k];
    }
    for (size_t k = 0; k < used; k++) w[i * width + k] = (float)(raw[k] / sum);
  }
}

/* A random character of the given sizes: vertices in [-1, 1]^3, one random triangle per
 * vertex, random skin and graph tables, a ring graph, random landmarks and blendshapes.
 * *out is owned by the caller: hfc_character_free. */
static inline int hfc_tc_character(uint64_t seed, const hfc_test_character_size *z,
                                   hfc_character **out) {
  uint64_t st = seed * 0x9E3779B97F4A7C15ULL + 1, *s = &st;
  hfc_character *c = NULL;
  int rc = hfc_character_create(&c);
  if (rc < 0) return rc;
  snprintf(c->name, sizeof c->name, "random%llu", (unsigned long long)seed);
  size_t nv = z->n_vertices, nf = nv;
  rc = hfc_mesh_create(nv, nf, 3 * nf, 0, &c->mesh);
  if (rc < 0) goto fail;
  for (size_t e = 0; e < 3 * nv; e++) c->mesh->positions[e] = (float)hfc_tc_range(s, -1, 1);
  for (size_t f = 0; f < nf; f++) {
    c->mesh->face_offsets[f + 1] = (uint32_t)(3 * (f + 1));
    uint32_t a = (uint32_t)f, b = (uint32_t)((f + 1) % nv), d = (uint32_t)((f + 2) % nv);
    c->mesh->face_vertices[3 * f] = a;
    c->mesh->face_vertices[3 * f + 1] = b;
    c->mesh->face_vertices[3 * f + 2] = d;
  }
  rc = hfc_tc_skeleton(s, z->n_joints, z->max_joint_dofs, &c->skeleton);
  if (rc < 0) goto fail;
  c->n_influences = z->n_influences;
  HFC_NEW_ARRAY(c->skin_joints, nv * z->n_influences);
  HFC_NEW_ARRAY(c->skin_weights, nv * z->n_influences);
  if (!c->skin_joints || !c->skin_weights) goto oom;
  hfc_tc_table(s, nv, z->n_influences, z->n_joints, c->skin_joints, c->skin_weights);
  if (z->n_nodes) {
    size_t nn = z->n_nodes;
    c->n_nodes = nn;
    c->n_vertex_nodes = z->n_vertex_nodes;
    HFC_NEW_ARRAY(c->graph_nodes, 3 * nn);
    HFC_NEW_ARRAY(c->graph_radius, nn);
    HFC_NEW_ARRAY(c->graph_edge_offsets, nn + 1);
    HFC_NEW_ARRAY(c->graph_edges, 2 * nn);
    HFC_NEW_ARRAY(c->vertex_nodes, nv * z->n_vertex_nodes);
    HFC_NEW_ARRAY(c->vertex_node_weights, nv * z->n_vertex_nodes);
    if (!c->graph_nodes || !c->graph_radius || !c->graph_edge_offsets || !c->graph_edges ||
        !c->vertex_nodes || !c->vertex_node_weights)
      goto oom;
    c->graph_edge_offsets[0] = 0;
    for (size_t k = 0; k < nn; k++) {
      for (int a = 0; a < 3; a++) c->graph_nodes[3 * k + a] = (float)hfc_tc_range(s, -1, 1);
      c->graph_radius[k] = 0.5f;
      /* A ring (a path for fewer than 3 nodes), so the edges are symmetric. */
      uint32_t e = c->graph_edge_offsets[k];
      if (nn >= 3) {
        c->graph_edges[e++] = (uint32_t)((k + nn - 1) % nn);
        c->graph_edges[e++] = (uint32_t)((k + 1) % nn);
      } else if (nn == 2) {
        c->graph_edges[e++] = (uint32_t)(1 - k);
      }
      c->graph_edge_offsets[k + 1] = e;
    }
    hfc_tc_table(s, nv, z->n_vertex_nodes, nn, c->vertex_nodes, c->vertex_node_weights);
  }
  if (z->n_landmarks) {
    size_t nl = z->n_landmarks;
    c->n_landmarks = nl;
    HFC_NEW_ZEROED(c->landmark_names, nl);
    HFC_NEW_ARRAY(c->landmark_joints, nl);
    HFC_NEW_ARRAY(c->landmark_offsets, 3 * nl);
    if (!c->landmark_names || !c->landmark_joints || !c->landmark_offsets) goto oom;
    for (size_t l = 0; l < nl; l++) {
      snprintf(c->landmark_names[l], HFC_CHARACTER_NAME_MAX, "lm%zu", l);
      c->landmark_joints[l] = (int32_t)hfc_tc_index(s, z->n_joints);
      for (int a = 0; a < 3; a++) c->landmark_offsets[3 * l + a] = hfc_tc_range(s, -0.3, 0.3);
    }
  }
  if (z->n_blendshapes) {
    size_t nb = z->n_blendshapes, per = nv / 4 + 1;
    c->n_blendshapes = nb;
    HFC_NEW_ZEROED(c->blend_names, nb);
    HFC_NEW_ARRAY(c->blend_offsets, nb + 1);
    HFC_NEW_ARRAY(c->blend_vertices, nb * per);
    HFC_NEW_ARRAY(c->blend_deltas, 3 * nb * per);
    if (!c->blend_names || !c->blend_offsets || !c->blend_vertices || !c->blend_deltas) goto oom;
    c->blend_offsets[0] = 0;
    for (size_t b = 0; b < nb; b++) {
      snprintf(c->blend_names[b], HFC_CHARACTER_NAME_MAX, "shape%zu", b);
      size_t v0 = hfc_tc_index(s, nv);
      for (size_t e = 0; e < per; e++) {
        size_t at = b * per + e;
        c->blend_vertices[at] = (uint32_t)((v0 + 3 * e) % nv);
        for (int a = 0; a < 3; a++) c->blend_deltas[3 * at + a] = (float)hfc_tc_range(s, -0.1, 0.1);
      }
      c->blend_offsets[b + 1] = (uint32_t)((b + 1) * per);
    }
  }
  *out = c;
  return 0;
oom:
  rc = -2;
fail:
  hfc_character_free(c);
  return rc;
}

#endif
