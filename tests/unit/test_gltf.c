/* glTF character files: bit-exact round trip of every field, the Khronos sample characters
 * (counts, weights, rest pose against the file's own inverse bind matrices, bounds), general
 * glTF features (multi-root skins, data: URIs, normalized weights) and hostile files. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character.h"
#include "character/hfc_gltf.h"
#include "core/hfc_error.h"
#include "hfc_test.h"
#include "io/hfc_image_io.h"

/* ---- a synthetic character with every field filled ---- */

static hfc_character *make_full(void) {
  hfc_character *c;
  HFC_ASSERT_OK(hfc_character_create(&c));
  snprintf(c->name, sizeof c->name, "tester");
  /* 6 vertices: a quad (0 1 2 3) and a triangle (2 4 5); groups; corner texcoords. */
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(
      6, 2, 7, HFC_MESH_NORMALS | HFC_MESH_COLORS | HFC_MESH_UVS | HFC_MESH_FACE_TEXCOORDS, &m));
  const float P[18] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.1f, 2, 1, 0, 2, 2, -1.0f / 3};
  memcpy(m->positions, P, sizeof P);
  for (size_t i = 0; i < 6; i++) {
    m->normals[3 * i + 2] = 1.0f;
    m->normals[3 * i] = (float)i * 1e-3f;
    for (int k = 0; k < 4; k++) m->colors[4 * i + (size_t)k] = (uint8_t)(40 * i + 7 * (size_t)k);
    m->uvs[2 * i] = 0.1f * (float)i;
    m->uvs[2 * i + 1] = i == 3 ? 1e-9f : 0.3f * (float)i; /* 1e-9 does not survive 1 - v */
  }
  m->has_alpha = 1;
  m->face_offsets[1] = 4;
  m->face_offsets[2] = 7;
  const uint32_t F[7] = {0, 1, 2, 3, 2, 4, 5};
  memcpy(m->face_vertices, F, sizeof F);
  m->n_texcoords = 3;
  m->texcoords = malloc(6 * sizeof(float));
  for (int k = 0; k < 6; k++) m->texcoords[k] = 0.125f * (float)k;
  for (int k = 0; k < 7; k++) m->face_texcoords[k] = k == 5 ? HFC_MESH_NONE : (uint32_t)(k % 3);
  assert_true(hfc_mesh_add_group(m, "body") == 0);
  assert_true(hfc_mesh_add_group(m, "hair") == 1);
  m->face_groups[1] = 1;
  c->mesh = m;
  /* 3 joints: root, child with a rotation, grandchild; odd DOFs and limits. */
  hfc_skeleton *s = &c->skeleton;
  HFC_ASSERT_OK(hfc_skeleton_alloc(s, 3, 4));
  snprintf(s->names[0], HFC_CHARACTER_NAME_MAX, "root");
  snprintf(s->names[1], HFC_CHARACTER_NAME_MAX, "spine");
  snprintf(s->names[2], HFC_CHARACTER_NAME_MAX, "head");
  s->parents[1] = 0;
  s->parents[2] = 1;
  double ct = cos(0.3), st = sin(0.3);
  double L1[16] = {ct, -st, 0, 0.1, st, ct, 0, 1.0 / 3.0, 0, 0, 1, -0.0, 0, 0, 0, 1};
  memcpy(s->rest_local + 16, L1, sizeof L1);
  s->rest_local[3] = 1e-300;
  s->rest_local[16 * 2 + 7] = 0.7071067811865476;
  s->dof_offsets[1] = 0;
  s->dof_offsets[2] = 3;
  s->dof_offsets[3] = 4;
  double r2 = 1.0 / sqrt(2.0);
  hfc_dof d[4] = {{{1, 0, 0}, -INFINITY, INFINITY},
                  {{0, r2, r2}, -0.5, 1.25},
                  {{0, 0, 1}, -M_PI, 0.1},
                  {{0, 1, 0}, 0, 0}};
  memcpy(s->dofs, d, sizeof d);
  /* Skin: 5 slots (JOINTS_1 needed), trailing unused. */
  c->n_influences = 5;
  c->skin_joints = malloc(6 * 5 * sizeof(int32_t));
  c->skin_weights = malloc(6 * 5 * sizeof(float));
  for (size_t i = 0; i < 6; i++) {
    int used = 1 + (int)(i % 5);
    float sum = 0;
    for (int k = 0; k < 5; k++) {
      c->skin_joints[5 * i + (size_t)k] = k < used ? (k + (int)i) % 3 : -1;
      c->skin_weights[5 * i + (size_t)k] = k < used ? 1.0f / (float)(k + 2) : 0.0f;
      sum += c->skin_weights[5 * i + (size_t)k];
    }
    for (int k = 0; k < used; k++) c->skin_weights[5 * i + (size_t)k] /= sum;
  }
  c->rigidity = malloc(6 * sizeof(float));
  for (int i = 0; i < 6; i++) c->rigidity[i] = 5.5f * (float)i + 0.1f;
  /* Graph: 2 nodes joined by one edge, 2 slots per vertex. */
  c->n_nodes = 2;
  c->graph_nodes = malloc(6 * sizeof(float));
  for (int k = 0; k < 6; k++) c->graph_nodes[k] = 0.01f * (float)k;
  c->graph_radius = malloc(2 * sizeof(float));
  c->graph_radius[0] = 0.25f;
  c->graph_radius[1] = 0.3f;
  c->graph_edge_offsets = malloc(3 * sizeof(uint32_t));
  c->graph_edge_offsets[0] = 0, c->graph_edge_offsets[1] = 1, c->graph_edge_offsets[2] = 2;
  c->graph_edges = malloc(2 * sizeof(uint32_t));
  c->graph_edges[0] = 1, c->graph_edges[1] = 0;
  c->n_vertex_nodes = 2;
  c->vertex_nodes = malloc(12 * sizeof(int32_t));
  c->vertex_node_weights = malloc(12 * sizeof(float));
  for (int i = 0; i < 6; i++) {
    c->vertex_nodes[2 * i] = i % 2;
    c->vertex_node_weights[2 * i] = i < 3 ? 1.0f : 0.625f;
    c->vertex_nodes[2 * i + 1] = i < 3 ? -1 : (i + 1) % 2;
    c->vertex_node_weights[2 * i + 1] = i < 3 ? 0.0f : 0.375f;
  }
  c->n_landmarks = 2;
  c->landmark_names = calloc(2, HFC_CHARACTER_NAME_MAX);
  snprintf(c->landmark_names[0], HFC_CHARACTER_NAME_MAX, "nose");
  snprintf(c->landmark_names[1], HFC_CHARACTER_NAME_MAX, "l_wrist");
  c->landmark_joints = malloc(2 * sizeof(int32_t));
  c->landmark_joints[0] = 2, c->landmark_joints[1] = 1;
  c->landmark_offsets = malloc(6 * sizeof(double));
  const double LO[6] = {0.1, -0.2, 1e-17, M_PI, -0.0, 123456.789};
  memcpy(c->landmark_offsets, LO, sizeof LO);
  /* Blendshapes: shape 0 sorted (sparse accessor), shape 1 not (dense accessor). */
  c->n_blendshapes = 2;
  c->blend_names = calloc(2, HFC_CHARACTER_NAME_MAX);
  snprintf(c->blend_names[0], HFC_CHARACTER_NAME_MAX, "smile");
  snprintf(c->blend_names[1], HFC_CHARACTER_NAME_MAX, "blink");
  c->blend_offsets = malloc(3 * sizeof(uint32_t));
  c->blend_offsets[0] = 0, c->blend_offsets[1] = 2, c->blend_offsets[2] = 5;
  const uint32_t BV[5] = {1, 4, 5, 0, 3};
  c->blend_vertices = malloc(sizeof BV);
  memcpy(c->blend_vertices, BV, sizeof BV);
  c->blend_deltas = malloc(15 * sizeof(float));
  for (int k = 0; k < 15; k++) c->blend_deltas[k] = 0.001f * (float)(k - 7);
  HFC_ASSERT_OK(hfc_image_create(4, 3, 3, HFC_PIXEL_U8, &c->texture));
  for (int k = 0; k < 36; k++) ((uint8_t *)c->texture->data)[k] = (uint8_t)(k * 7);
  HFC_ASSERT_OK(hfc_character_validate(c, "synthetic"));
  return c;
}

/* Same presence, and the same bytes when present. */
#define SAME(a, b, n)                                       \
  do {                                                      \
    assert_int_equal((a) != NULL, (b) != NULL);             \
    if ((a) && (n) > 0) assert_memory_equal((a), (b), (n)); \
  } while (0)

static void assert_identical(const hfc_character *a, const hfc_character *b) {
  assert_string_equal(a->name, b->name);
  const hfc_mesh *ma = a->mesh, *mb = b->mesh;
  size_t nv = ma->n_vertices, nc = hfc_mesh_n_corners(ma);
  assert_int_equal(nv, mb->n_vertices);
  assert_int_equal(ma->n_faces, mb->n_faces);
  SAME(ma->positions, mb->positions, 3 * nv * sizeof(float));
  SAME(ma->normals, mb->normals, 3 * nv * sizeof(float));
  SAME(ma->colors, mb->colors, 4 * nv);
  assert_int_equal(ma->has_alpha, mb->has_alpha);
  SAME(ma->uvs, mb->uvs, 2 * nv * sizeof(float));
  SAME(ma->face_offsets, mb->face_offsets, (ma->n_faces + 1) * sizeof(uint32_t));
  SAME(ma->face_vertices, mb->face_vertices, nc * sizeof(uint32_t));
  assert_int_equal(ma->n_texcoords, mb->n_texcoords);
  SAME(ma->texcoords, mb->texcoords, 2 * ma->n_texcoords * sizeof(float));
  assert_int_equal(ma->face_texcoords != NULL, mb->face_texcoords != NULL);
  if (ma->face_texcoords) SAME(ma->face_texcoords, mb->face_texcoords, nc * sizeof(uint32_t));
  assert_int_equal(ma->n_groups, mb->n_groups);
  for (size_t g = 0; g < ma->n_groups; g++)
    assert_string_equal(ma->group_names[g], mb->group_names[g]);
  if (ma->n_groups) SAME(ma->face_groups, mb->face_groups, ma->n_faces * sizeof(uint32_t));
  const hfc_skeleton *sa = &a->skeleton, *sb = &b->skeleton;
  assert_int_equal(sa->n_joints, sb->n_joints);
  assert_int_equal(sa->n_dofs, sb->n_dofs);
  SAME(sa->names, sb->names, sa->n_joints * HFC_CHARACTER_NAME_MAX);
  SAME(sa->parents, sb->parents, sa->n_joints * sizeof(int32_t));
  SAME(sa->rest_local, sb->rest_local, 16 * sa->n_joints * sizeof(double));
  SAME(sa->dof_offsets, sb->dof_offsets, (sa->n_joints + 1) * sizeof(uint32_t));
  SAME(sa->dofs, sb->dofs, sa->n_dofs * sizeof(hfc_dof));
  assert_int_equal(a->n_influences, b->n_influences);
  SAME(a->skin_joints, b->skin_joints, nv * a->n_influences * sizeof(int32_t));
  SAME(a->skin_weights, b->skin_weights, nv * a->n_influences * sizeof(float));
  assert_int_equal(a->rigidity != NULL, b->rigidity != NULL);
  if (a->rigidity) SAME(a->rigidity, b->rigidity, nv * sizeof(float));
  assert_int_equal(a->n_nodes, b->n_nodes);
  if (a->n_nodes) {
    SAME(a->graph_nodes, b->graph_nodes, 3 * a->n_nodes * sizeof(float));
    SAME(a->graph_radius, b->graph_radius, a->n_nodes * sizeof(float));
    SAME(a->graph_edge_offsets, b->graph_edge_offsets, (a->n_nodes + 1) * sizeof(uint32_t));
    SAME(a->graph_edges, b->graph_edges, a->graph_edge_offsets[a->n_nodes] * sizeof(uint32_t));
    assert_int_equal(a->n_vertex_nodes, b->n_vertex_nodes);
    SAME(a->vertex_nodes, b->vertex_nodes, nv * a->n_vertex_nodes * sizeof(int32_t));
    SAME(a->vertex_node_weights, b->vertex_node_weights, nv * a->n_vertex_nodes * sizeof(float));
  }
  assert_int_equal(a->n_landmarks, b->n_landmarks);
  SAME(a->landmark_names, b->landmark_names, a->n_landmarks * HFC_CHARACTER_NAME_MAX);
  SAME(a->landmark_joints, b->landmark_joints, a->n_landmarks * sizeof(int32_t));
  SAME(a->landmark_offsets, b->landmark_offsets, 3 * a->n_landmarks * sizeof(double));
  assert_int_equal(a->n_blendshapes, b->n_blendshapes);
  if (a->n_blendshapes) {
    size_t ne = a->blend_offsets[a->n_blendshapes];
    SAME(a->blend_names, b->blend_names, a->n_blendshapes * HFC_CHARACTER_NAME_MAX);
    SAME(a->blend_offsets, b->blend_offsets, (a->n_blendshapes + 1) * sizeof(uint32_t));
    SAME(a->blend_vertices, b->blend_vertices, ne * sizeof(uint32_t));
    SAME(a->blend_deltas, b->blend_deltas, 3 * ne * sizeof(float));
  }
  assert_int_equal(a->texture != NULL, b->texture != NULL);
  if (a->texture) {
    assert_int_equal(a->texture->width, b->texture->width);
    assert_int_equal(a->texture->height, b->texture->height);
    assert_int_equal(a->texture->channels, b->texture->channels);
    assert_int_equal(a->texture->type, b->texture->type);
    for (int32_t y = 0; y < a->texture->height; y++)
      SAME(hfc_image_row(a->texture, y), hfc_image_row(b->texture, y),
           (size_t)a->texture->width * (size_t)a->texture->channels);
  }
}

static void test_roundtrip_glb(void **state) {
  (void)state;
  hfc_character *c = make_full(), *r = NULL, *r2 = NULL;
  const char *p = hfc_test_path("full.glb");
  HFC_ASSERT_OK(hfc_gltf_write(p, c));
  HFC_ASSERT_OK(hfc_gltf_read(p, &r));
  assert_identical(c, r);
  /* -0.0 and 1e-300 survive as such (memcmp above); check one value explicitly too. */
  assert_true(signbit(r->skeleton.rest_local[16 + 11]));
  HFC_ASSERT_NEAR(r->skeleton.rest_local[3], 1e-300, 0);
  /* Writing what was read gives the same bytes. */
  const char *p2 = hfc_test_path("full2.glb");
  HFC_ASSERT_OK(hfc_gltf_write(p2, r));
  size_t n1, n2;
  uint8_t *b1 = hfc_test_read_file(p, &n1), *b2 = hfc_test_read_file(p2, &n2);
  assert_int_equal(n1, n2);
  assert_memory_equal(b1, b2, n1);
  free(b1);
  free(b2);
  /* The .gltf + .bin form. */
  const char *pg = hfc_test_path("full.gltf");
  HFC_ASSERT_OK(hfc_gltf_write(pg, c));
  size_t nb;
  uint8_t *bin = hfc_test_read_file(hfc_test_path("full.bin"), &nb);
  assert_non_null(bin);
  free(bin);
  HFC_ASSERT_OK(hfc_gltf_read(pg, &r2));
  assert_identical(c, r2);
  hfc_character_free(c);
  hfc_character_free(r);
  hfc_character_free(r2);
}

/* Joint j world transforms from the skeleton (B) and X * inverse(IBM_j) straight from the file's
 * JSON and binary chunk (independent of the loader's code path). */
static void check_rest_against_ibm(const char *path, const hfc_character *c, double tol) {
  size_t n;
  uint8_t *b = hfc_test_read_file(path, &n);
  assert_non_null(b);
  uint32_t jl;
  memcpy(&jl, b + 12, 4);
  cJSON *doc = cJSON_ParseWithLength((const char *)b + 20, jl);
  assert_non_null(doc);
  const uint8_t *bin = b + 20 + jl + 8;
  cJSON *nodes = cJSON_GetObjectItem(doc, "nodes");
  cJSON *skin = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "skins"), 0);
  int ai = cJSON_GetObjectItem(skin, "inverseBindMatrices")->valueint;
  cJSON *acc = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "accessors"), ai);
  cJSON *view = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "bufferViews"),
                                   cJSON_GetObjectItem(acc, "bufferView")->valueint);
  cJSON *vo = cJSON_GetObjectItem(view, "byteOffset"), *ao = cJSON_GetObjectItem(acc, "byteOffset");
  const float *ibm = (const float *)(bin + (vo ? vo->valueint : 0) + (ao ? ao->valueint : 0));
  /* X: the mesh node is the only node with a skin; its ancestors only have matrices. */
  int nn = cJSON_GetArraySize(nodes), mnode = -1;
  for (int i = 0; i < nn; i++)
    if (cJSON_GetObjectItem(cJSON_GetArrayItem(nodes, i), "skin")) mnode = i;
  double X[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  for (int k = mnode; k >= 0;) {
    int parent = -1;
    for (int i = 0; i < nn && parent < 0; i++) {
      cJSON *ch, *children = cJSON_GetObjectItem(cJSON_GetArrayItem(nodes, i), "children");
      cJSON_ArrayForEach(ch, children) if (ch->valueint == k) parent = i;
    }
    if (parent < 0) break;
    cJSON *mat = cJSON_GetObjectItem(cJSON_GetArrayItem(nodes, parent), "matrix");
    if (mat) {
      double P[16], R[16];
      for (int r = 0; r < 4; r++)
        for (int q = 0; q < 4; q++) P[4 * r + q] = cJSON_GetArrayItem(mat, 4 * q + r)->valuedouble;
      for (int r = 0; r < 4; r++)
        for (int q = 0; q < 4; q++) {
          double s = 0;
          for (int t = 0; t < 4; t++) s += P[4 * r + t] * X[4 * t + q];
          R[4 * r + q] = s;
        }
      memcpy(X, R, sizeof R);
    }
    k = parent;
  }
  double *B = malloc(16 * c->skeleton.n_joints * sizeof(double));
  hfc_skeleton_rest_world(&c->skeleton, B);
  cJSON *joints = cJSON_GetObjectItem(skin, "joints");
  double worst = 0;
  for (int s = 0; s < cJSON_GetArraySize(joints); s++) {
    const char *name =
        cJSON_GetObjectItem(cJSON_GetArrayItem(nodes, cJSON_GetArrayItem(joints, s)->valueint),
                            "name")
            ->valuestring;
    int32_t j = hfc_skeleton_find(&c->skeleton, name);
    assert_true(j >= 0);
    /* B_j * IBM_j must equal X (B_j = X inverse(IBM_j)): no matrix inverse in the test. */
    double M[16];
    for (int r = 0; r < 4; r++)
      for (int q = 0; q < 4; q++) {
        double sum = 0;
        for (int t = 0; t < 4; t++) sum += B[16 * j + 4 * r + t] * (double)ibm[16 * s + 4 * q + t];
        M[4 * r + q] = sum;
      }
    for (int k = 0; k < 16; k++) worst = fmax(worst, fabs(M[k] - X[k]));
  }
  HFC_ASSERT_NEAR(worst, 0.0, tol);
  free(B);
  cJSON_Delete(doc);
  free(b);
}

static void check_weights(const hfc_character *c) {
  double worst = 0;
  for (size_t i = 0; i < c->mesh->n_vertices; i++) {
    double s = 0;
    for (size_t k = 0; k < c->n_influences; k++) s += c->skin_weights[i * c->n_influences + k];
    worst = fmax(worst, fabs(s - 1.0));
  }
  HFC_ASSERT_NEAR(worst, 0.0, 1e-6);
}

static void test_cesium_man(void **state) {
  (void)state;
  const char *p = hfc_test_data_path("khronos_gltf_rigged/CesiumMan.glb");
  hfc_character *c;
  HFC_ASSERT_OK(hfc_gltf_read(p, &c));
  assert_int_equal(c->mesh->n_vertices, 3273);
  assert_int_equal(c->mesh->n_faces, 4672);
  assert_int_equal(c->skeleton.n_joints, 19);
  assert_int_equal(c->skeleton.n_dofs, 57);
  assert_int_equal(c->n_influences, 4);
  assert_non_null(c->mesh->normals);
  assert_non_null(c->mesh->uvs);
  assert_non_null(c->texture);
  assert_int_equal(c->texture->width, 1024);
  assert_int_equal(c->texture->height, 1024);
  assert_int_equal(c->texture->channels, 3);
  assert_int_equal(c->n_landmarks, 0);
  check_weights(c);
  check_rest_against_ibm(p, c, 1e-6);
  /* Z-up file turned Y-up by its Z_UP node: height 1.507 along +y, feet at 0. */
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(c->mesh, lo, hi));
  HFC_ASSERT_NEAR(lo[1], 0.0, 1e-4);
  HFC_ASSERT_NEAR(hi[1], 1.50655, 1e-4);
  HFC_ASSERT_NEAR(lo[0], -0.569137, 1e-4);
  HFC_ASSERT_NEAR(hi[0], 0.569137, 1e-4);
  HFC_ASSERT_NEAR(lo[2], -0.131, 1e-4);
  HFC_ASSERT_NEAR(hi[2], 0.180954, 1e-4);
  /* Round trip through our format stays exact. */
  hfc_character *r;
  const char *out = hfc_test_path("cesium.glb");
  HFC_ASSERT_OK(hfc_gltf_write(out, c));
  HFC_ASSERT_OK(hfc_gltf_read(out, &r));
  assert_identical(c, r);
  hfc_character_free(r);
  hfc_character_free(c);
}

static void test_rigged_figure(void **state) {
  (void)state;
  const char *p = hfc_test_data_path("khronos_gltf_rigged/RiggedFigure.glb");
  hfc_character *c;
  HFC_ASSERT_OK(hfc_gltf_read(p, &c));
  assert_int_equal(c->mesh->n_vertices, 370);
  assert_int_equal(c->mesh->n_faces, 256);
  assert_int_equal(c->skeleton.n_joints, 19);
  assert_null(c->texture);
  check_weights(c);
  check_rest_against_ibm(p, c, 1e-6);
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(c->mesh, lo, hi));
  HFC_ASSERT_NEAR(lo[1], 0.0, 1e-4);
  HFC_ASSERT_NEAR(hi[1], 1.44992, 1e-4);
  HFC_ASSERT_NEAR(hi[0], 0.589461, 1e-4);
  hfc_character_free(c);
}

/* ---- tiny hand-made glTF files ---- */

/* A triangle with 3 vertices skinned to 2 joints. Binary layout (byte offsets):
 *   0 positions 3 x vec3 f32 (36)   36 joints 3 x u8vec4 (12)   48 weights 3 x vec4 f32 (48)
 *   96 indices 3 x u16 (6, padded to 8)   104 IBMs 2 x mat4 (128)   total 232 */
#define TINY_BIN 232
static void tiny_bin(uint8_t *b, float nan_at0, uint8_t joint1) {
  memset(b, 0, TINY_BIN);
  float pos[9] = {nan_at0, 0, 0, 1, 0, 0, 0, 1, 0};
  memcpy(b, pos, sizeof pos);
  uint8_t j[12] = {0, 1, 0, 0, 1, 0, 0, 0, joint1 ? joint1 : 1, 0, 0, 0};
  memcpy(b + 36, j, sizeof j);
  float w[12] = {0.5f, 0.5f, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0}; /* vertex 1 sums to 2 */
  memcpy(b + 48, w, sizeof w);
  uint16_t idx[3] = {0, 1, 2};
  memcpy(b + 96, idx, sizeof idx);
  float ibm[32] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1,
                   1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1}; /* joint 1 at y = 1 */
  memcpy(b + 104, ibm, sizeof ibm);
}

static const char *TINY_JSON_FMT =
    "{\"asset\":{\"version\":\"2.0\"},"
    "\"nodes\":[{\"name\":\"tri\",\"mesh\":0%s},{\"name\":\"j0\",\"children\":[%s]},"
    "{\"name\":\"j1\",\"translation\":[0,1,0]%s}],"
    "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"JOINTS_0\":1,\"WEIGHTS_0\":2},"
    "\"indices\":3}]}],"
    "\"skins\":[{\"joints\":[1,2],\"inverseBindMatrices\":4}],"
    "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":%d,\"type\":\"VEC3\"},"
    "{\"bufferView\":1,\"componentType\":5121,\"count\":3,\"type\":\"VEC4\"},"
    "{\"bufferView\":2,\"componentType\":5126,\"count\":3,\"type\":\"VEC4\"},"
    "{\"bufferView\":3,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"},"
    "{\"bufferView\":4,\"componentType\":5126,\"count\":2,\"type\":\"MAT4\"}],"
    "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
    "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":12},"
    "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":48},"
    "{\"buffer\":0,\"byteOffset\":96,\"byteLength\":6},"
    "{\"buffer\":0,\"byteOffset\":104,\"byteLength\":128}],"
    "\"buffers\":[{\"byteLength\":232%s}]}";

typedef struct tiny_opts {
  int no_skin, cycle, count, nan, joint1, data_uri;
} tiny_opts;

static char *tiny_json(tiny_opts o) {
  static char buf[4096];
  char uri[1024] = "";
  if (o.data_uri) {
    uint8_t bin[TINY_BIN];
    tiny_bin(bin, o.nan ? NAN : 0.0f, (uint8_t)o.joint1);
    static const char *A = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    char *q = uri + sprintf(uri, ",\"uri\":\"data:application/octet-stream;base64,");
    for (size_t i = 0; i < TINY_BIN; i += 3) {
      uint32_t v = (uint32_t)bin[i] << 16 | (i + 1 < TINY_BIN ? (uint32_t)bin[i + 1] << 8 : 0) |
                   (i + 2 < TINY_BIN ? bin[i + 2] : 0);
      *q++ = A[v >> 18 & 63];
      *q++ = A[v >> 12 & 63];
      *q++ = i + 1 < TINY_BIN ? A[v >> 6 & 63] : '=';
      *q++ = i + 2 < TINY_BIN ? A[v & 63] : '=';
    }
    strcpy(q, "\"");
  }
  snprintf(buf, sizeof buf, TINY_JSON_FMT, o.no_skin ? "" : ",\"skin\":0", "2",
           o.cycle ? ",\"children\":[1]" : "", o.count ? o.count : 3, uri);
  return buf;
}

/* GLB container around json and the tiny binary chunk. *n bytes; caller frees. */
static uint8_t *tiny_glb(tiny_opts o, size_t *n) {
  const char *json = tiny_json(o);
  size_t jl = strlen(json), jp = (jl + 3) / 4 * 4;
  *n = 12 + 8 + jp + 8 + TINY_BIN;
  uint8_t *b = calloc(1, *n);
  uint32_t h[3] = {0x46546C67u, 2, (uint32_t)*n};
  memcpy(b, h, 12);
  uint32_t c0[2] = {(uint32_t)jp, 0x4E4F534Au};
  memcpy(b + 12, c0, 8);
  memset(b + 20, ' ', jp);
  memcpy(b + 20, json, jl);
  uint32_t c1[2] = {TINY_BIN, 0x004E4942u};
  memcpy(b + 20 + jp, c1, 8);
  tiny_bin(b + 28 + jp, o.nan ? NAN : 0.0f, (uint8_t)o.joint1);
  return b;
}

static int parse(const uint8_t *b, size_t n, hfc_character **c) {
  return hfc_gltf_parse(b, n, "t.glb", NULL, c);
}

static void test_tiny_valid(void **state) {
  (void)state;
  size_t n;
  tiny_opts o = {0};
  uint8_t *b = tiny_glb(o, &n);
  hfc_character *c;
  HFC_ASSERT_OK(parse(b, n, &c));
  assert_int_equal(c->skeleton.n_joints, 2);
  assert_int_equal(c->skeleton.parents[1], 0);
  HFC_ASSERT_NEAR(c->skeleton.rest_local[16 + 7], 1.0, 1e-12); /* j1 at y = 1 */
  /* Vertex 1's weight 2 on j1 renormalised to 1; vertex 0 split 0.5 / 0.5. */
  HFC_ASSERT_NEAR(c->skin_weights[4], 1.0, 1e-7);
  assert_int_equal(c->skin_joints[4], 1);
  assert_int_equal(c->skin_joints[5], -1);
  HFC_ASSERT_NEAR(c->skin_weights[1], 0.5, 1e-7);
  assert_int_equal(c->skin_joints[8], 1);
  hfc_character_free(c);
  free(b);
  /* The same as .gltf text with the buffer in a data: URI. */
  o.data_uri = 1;
  const char *json = tiny_json(o);
  HFC_ASSERT_OK(hfc_gltf_parse(json, strlen(json), "t.gltf", NULL, &c));
  assert_int_equal(c->mesh->n_vertices, 3);
  HFC_ASSERT_NEAR(c->mesh->positions[4], 0.0, 0);
  HFC_ASSERT_NEAR(c->mesh->positions[7], 1.0, 0);
  hfc_character_free(c);
}

static void test_hostile(void **state) {
  (void)state;
  size_t n;
  hfc_character *c = NULL;
  tiny_opts o = {0};
  uint8_t *b = tiny_glb(o, &n);
  /* truncated: cut anywhere */
  HFC_ASSERT_FAILS_WITH(parse(b, n - 1, &c), "t.glb: truncated GLB");
  HFC_ASSERT_FAILS_WITH(parse(b, 10, &c), "t.glb: truncated GLB header");
  /* bad magic and version */
  b[0] = 'x';
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: not a glTF file");
  b[0] = 'g';
  b[4] = 1;
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: unsupported glTF binary version 1");
  b[4] = 2;
  /* chunk length beyond the file */
  uint32_t big = 0x7fffffff;
  memcpy(b + 12, &big, 4);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "runs past the end of the file");
  free(b);
  /* no skin */
  o.no_skin = 1;
  b = tiny_glb(o, &n);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: no skin: hifecap needs a skinned mesh");
  free(b);
  o.no_skin = 0;
  /* accessor count beyond its bufferView */
  o.count = 1000;
  b = tiny_glb(o, &n);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: accessor 0 (offset 0, 1000 elements");
  free(b);
  o.count = 0;
  /* joint index out of range */
  o.joint1 = 7;
  b = tiny_glb(o, &n);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c),
                        "t.glb: vertex 2 has joint index 7 out of range (2 joints)");
  free(b);
  o.joint1 = 0;
  /* NaN position */
  o.nan = 1;
  b = tiny_glb(o, &n);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: accessor 0 has a non-finite value");
  free(b);
  o.nan = 0;
  /* cyclic node graph j0 -> j1 -> j0 */
  o.cycle = 1;
  b = tiny_glb(o, &n);
  HFC_ASSERT_FAILS_WITH(parse(b, n, &c), "t.glb: node graph has a cycle");
  free(b);
  o.cycle = 0;
  /* external buffer refused without a base folder; missing file named with one */
  const char *ext =
      "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":4,\"uri\":\"x.bin\"}]}";
  HFC_ASSERT_FAILS_WITH(hfc_gltf_parse(ext, strlen(ext), "t.gltf", NULL, &c), "not allowed");
  HFC_ASSERT_FAILS_WITH(hfc_gltf_parse(ext, strlen(ext), "t.gltf", hfc_test_tmpdir(), &c),
                        "x.bin: no such file");
  /* glTF 1.0 and garbage JSON */
  const char *v1 = "{\"asset\":{\"version\":\"1.0\"}}";
  HFC_ASSERT_FAILS_WITH(hfc_gltf_parse(v1, strlen(v1), "t.gltf", NULL, &c), "not glTF 2.x");
  HFC_ASSERT_FAILS_WITH(hfc_gltf_parse("{oops", 5, "t.gltf", NULL, &c), "invalid glTF JSON");
  /* Regression (fuzz_gltf heap overflow): "nodes" an object, not an array. */
  const char *obj_nodes = "{\"asset\": {\"version\": \"2.0\"}, \"scene\": 0, "
                          "\"scenes\": [{\"nodes\": [0, 1]}], "
                          "\"nodes\": {\"bufferView\": 23, \"count\": 12}}";
  HFC_ASSERT_FAILS_WITH(hfc_gltf_parse(obj_nodes, strlen(obj_nodes), "t.gltf", NULL, &c),
                        "t.gltf: \"nodes\" is not an array");
  HFC_ASSERT_FAILS_WITH(hfc_gltf_read(hfc_test_path("missing.glb"), &c), "no such file");
  assert_null(c);
  /* Every prefix of a valid file fails cleanly (no crash, one message). */
  b = tiny_glb(o, &n);
  for (size_t k = 0; k < n; k += 7)
    assert_true(parse(b, k, &c) < 0 && strlen(hfc_error_message()) > 0);
  free(b);
}

/* Two root joints under a common "Armature" node: the node becomes joint 0; without a common
 * ancestor a synthetic identity root is inserted. */
static void test_multi_root(void **state) {
  (void)state;
  const char *fmt =
      "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[%s]}],"
      "\"nodes\":[{\"name\":\"m\",\"mesh\":0,\"skin\":0},%s"
      "{\"name\":\"a\",\"translation\":[1,0,0]},{\"name\":\"b\",\"translation\":[0,2,0]}],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"JOINTS_0\":1,"
      "\"WEIGHTS_0\":2}}]}],\"skins\":[{\"joints\":[%s]}],"
      "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
      "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"VEC4\"},"
      "{\"bufferView\":2,\"componentType\":5123,\"normalized\":true,\"count\":3,"
      "\"type\":\"VEC4\"}],"
      "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,"
      "\"byteLength\":24},{\"buffer\":0,\"byteOffset\":60,\"byteLength\":24}],"
      "\"buffers\":[{\"byteLength\":84,\"uri\":\"mr.bin\"}]}";
  uint8_t bin[84] = {0};
  float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  memcpy(bin, pos, sizeof pos);
  uint16_t j[12] = {0, 1, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0};
  memcpy(bin + 36, j, sizeof j);
  uint16_t w[12] = {65535, 0, 0, 0, 65535, 0, 0, 0, 32768, 32767, 0, 0};
  memcpy(bin + 60, w, sizeof w);
  hfc_test_write_file(hfc_test_path("mr.bin"), bin, sizeof bin);
  char json[4096];
  /* with an Armature parent (node 1; joints a = 2, b = 3) */
  snprintf(json, sizeof json, fmt, "0,1",
           "{\"name\":\"Armature\",\"translation\":[0,0,5],\"children\":[2,3]},", "2,3");
  hfc_test_write_file(hfc_test_path("mr.gltf"), json, strlen(json));
  hfc_character *c;
  HFC_ASSERT_OK(hfc_gltf_read(hfc_test_path("mr.gltf"), &c));
  assert_int_equal(c->skeleton.n_joints, 3);
  assert_string_equal(c->skeleton.names[0], "Armature");
  assert_int_equal(c->skeleton.parents[1], 0);
  assert_int_equal(c->skeleton.parents[2], 0);
  HFC_ASSERT_NEAR(c->skeleton.rest_local[11], 5.0, 1e-12);
  /* Joints of the skin map to 1 and 2; normalized ushort weights 32768 / 32767 renormalised. */
  assert_int_equal(c->skin_joints[0], 1);
  assert_int_equal(c->skin_joints[4], 2);
  HFC_ASSERT_NEAR(c->skin_weights[8], 32768.0 / 65535.0, 1e-6);
  HFC_ASSERT_NEAR(c->skin_weights[8] + c->skin_weights[9], 1.0, 1e-6);
  hfc_character_free(c);
  /* no common ancestor */
  snprintf(json, sizeof json, fmt, "0,1,2", "", "1,2");
  hfc_test_write_file(hfc_test_path("mr.gltf"), json, strlen(json));
  HFC_ASSERT_OK(hfc_gltf_read(hfc_test_path("mr.gltf"), &c));
  assert_int_equal(c->skeleton.n_joints, 3);
  assert_string_equal(c->skeleton.names[0], "hfc_root");
  /* Without inverseBindMatrices glTF means identity ones: every B_j is the identity. */
  HFC_ASSERT_NEAR(c->skeleton.rest_local[3], 0.0, 0);
  HFC_ASSERT_NEAR(c->skeleton.rest_local[16 + 3], 0.0, 0);
  assert_string_equal(c->skeleton.names[1], "a");
  hfc_character_free(c);
}

/* The in-memory image codec the texture goes through. */
static void test_image_mem(void **state) {
  (void)state;
  hfc_image *img, *back;
  HFC_ASSERT_OK(hfc_image_create(5, 2, 4, HFC_PIXEL_U16, &img));
  for (int k = 0; k < 40; k++) ((uint16_t *)img->data)[k] = (uint16_t)(k * 1601);
  uint8_t *png;
  size_t n;
  HFC_ASSERT_OK(hfc_image_encode_png(img, "mem", &png, &n));
  HFC_ASSERT_OK(hfc_image_decode_mem("mem", png, n, &back));
  assert_int_equal(back->type, HFC_PIXEL_U16);
  assert_int_equal(back->channels, 4);
  assert_memory_equal(back->data, img->data, 40 * sizeof(uint16_t));
  hfc_image_free(back);
  HFC_ASSERT_FAILS_WITH(hfc_image_decode_mem("x.glb: image 0", png, n / 2, &back),
                        "x.glb: image 0: truncated or corrupt PNG image");
  HFC_ASSERT_FAILS_WITH(hfc_image_decode_mem("x.glb: image 0", "GIF89a", 6, &back),
                        "x.glb: image 0: not a PNG, JPEG, TIFF or EXR image");
  static const uint8_t jpeg_head[8] = {0xff, 0xd8, 0xff, 0xe0, 0, 16, 'J', 'F'};
  HFC_ASSERT_FAILS_WITH(hfc_image_decode_mem("x.glb: image 0", jpeg_head, 8, &back),
                        "x.glb: image 0: ");
  free(png);
  hfc_image_free(img);
}

static void test_write_errors(void **state) {
  (void)state;
  hfc_character *c = make_full();
  c->skin_weights[0] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_gltf_write(hfc_test_path("bad.glb"), c), "bad.glb");
  FILE *f = fopen(hfc_test_path("bad.glb"), "rb");
  assert_null(f);
  hfc_character_free(c);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_roundtrip_glb), cmocka_unit_test(test_cesium_man),
      cmocka_unit_test(test_rigged_figure), cmocka_unit_test(test_tiny_valid),
      cmocka_unit_test(test_hostile),       cmocka_unit_test(test_multi_root),
      cmocka_unit_test(test_image_mem),     cmocka_unit_test(test_write_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
