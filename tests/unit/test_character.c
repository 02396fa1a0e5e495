/* The plain-data character (character/hfc_character.h): create, deep clone, skeleton helpers,
 * and validate accepting a good character and rejecting each broken invariant with a message
 * that names the character and the problem. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character.h"
#include "core/hfc_error.h"
#include "hfc_test_character.h"

static const hfc_test_character_size SIZE = {.n_vertices = 40,
                                             .n_joints = 7,
                                             .n_influences = 3,
                                             .n_nodes = 6,
                                             .n_vertex_nodes = 3,
                                             .n_landmarks = 4,
                                             .n_blendshapes = 2,
                                             .max_joint_dofs = 2};

static void test_create_zeroed(void **state) {
  (void)state;
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_character_create(&c));
  assert_non_null(c);
  assert_null(c->mesh);
  assert_int_equal(c->skeleton.n_joints, 0);
  assert_int_equal(c->n_nodes, 0);
  assert_null(c->skin_joints);
  assert_string_equal(c->name, "");
  HFC_ASSERT_FAILS_WITH(hfc_character_validate(c, "empty.chr"), "empty.chr: character has no mesh");
  hfc_character_free(c);
  hfc_character_free(NULL);
}

#define SAME_BLOCK(a, b, n)                           \
  do {                                                \
    assert_true((a) != (b));                          \
    assert_memory_equal((a), (b), (n) * sizeof *(a)); \
  } while (0)

static void test_clone_is_deep(void **state) {
  (void)state;
  hfc_character *c = NULL, *d = NULL;
  assert_int_equal(hfc_tc_character(3, &SIZE, &c), 0);
  c->rigidity = malloc(SIZE.n_vertices * sizeof *c->rigidity);
  assert_non_null(c->rigidity);
  for (size_t i = 0; i < SIZE.n_vertices; i++) c->rigidity[i] = (float)i;
  HFC_ASSERT_OK(hfc_character_validate(c, "c"));
  HFC_ASSERT_OK(hfc_character_clone(c, &d));
  HFC_ASSERT_OK(hfc_character_validate(d, "d"));
  size_t nv = SIZE.n_vertices, nj = SIZE.n_joints;
  assert_string_equal(d->name, c->name);
  SAME_BLOCK(d->mesh->positions, c->mesh->positions, 3 * nv);
  SAME_BLOCK(d->skeleton.parents, c->skeleton.parents, nj);
  SAME_BLOCK(d->skeleton.rest_local, c->skeleton.rest_local, 16 * nj);
  SAME_BLOCK(d->skeleton.dofs, c->skeleton.dofs, c->skeleton.n_dofs);
  SAME_BLOCK(d->skeleton.names, c->skeleton.names, nj);
  SAME_BLOCK(d->skin_joints, c->skin_joints, nv * SIZE.n_influences);
  SAME_BLOCK(d->skin_weights, c->skin_weights, nv * SIZE.n_influences);
  SAME_BLOCK(d->rigidity, c->rigidity, nv);
  SAME_BLOCK(d->graph_nodes, c->graph_nodes, 3 * SIZE.n_nodes);
  SAME_BLOCK(d->graph_edges, c->graph_edges, c->graph_edge_offsets[SIZE.n_nodes]);
  SAME_BLOCK(d->vertex_node_weights, c->vertex_node_weights, nv * SIZE.n_vertex_nodes);
  SAME_BLOCK(d->landmark_offsets, c->landmark_offsets, 3 * SIZE.n_landmarks);
  SAME_BLOCK(d->landmark_names, c->landmark_names, SIZE.n_landmarks);
  SAME_BLOCK(d->blend_deltas, c->blend_deltas, 3 * c->blend_offsets[SIZE.n_blendshapes]);
  /* Changing the copy leaves the original alone. */
  d->skeleton.rest_local[3] += 1.0;
  d->mesh->positions[0] += 1.0f;
  HFC_ASSERT_NEAR(c->skeleton.rest_local[3] + 1.0, d->skeleton.rest_local[3], 0.0);
  HFC_ASSERT_NEAR(c->mesh->positions[0] + 1.0f, d->mesh->positions[0], 0.0);
  hfc_character_free(d);
  /* A character without a graph, landmarks or blendshapes clones with NULL arrays. */
  hfc_test_character_size bare = SIZE;
  bare.n_nodes = bare.n_landmarks = bare.n_blendshapes = 0;
  hfc_character *e = NULL, *f = NULL;
  assert_int_equal(hfc_tc_character(4, &bare, &e), 0);
  HFC_ASSERT_OK(hfc_character_validate(e, "e"));
  HFC_ASSERT_OK(hfc_character_clone(e, &f));
  assert_null(f->graph_nodes);
  assert_null(f->landmark_joints);
  assert_null(f->blend_offsets);
  assert_null(f->rigidity);
  HFC_ASSERT_OK(hfc_character_validate(f, "f"));
  hfc_character_free(e);
  hfc_character_free(f);
  hfc_character_free(c);
}

static void test_skeleton_helpers(void **state) {
  (void)state;
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(5, &SIZE, &c), 0);
  const hfc_skeleton *s = &c->skeleton;
  assert_int_equal(hfc_skeleton_find(s, "joint4"), 4);
  assert_int_equal(hfc_skeleton_find(s, "nope"), -1);
  double *B = calloc(16 * s->n_joints, sizeof *B);
  assert_non_null(B);
  hfc_skeleton_rest_world(s, B);
  /* B_j = B_parent * rest_local_j, checked on the translation of every joint. */
  for (size_t j = 1; j < s->n_joints; j++) {
    const double *P = B + 16 * (size_t)s->parents[j], *L = s->rest_local + 16 * j;
    for (int r = 0; r < 3; r++)
      HFC_ASSERT_NEAR(B[16 * j + 4 * r + 3],
                      P[4 * r] * L[3] + P[4 * r + 1] * L[7] + P[4 * r + 2] * L[11] + P[4 * r + 3],
                      1e-14);
  }
  hfc_skeleton copy;
  HFC_ASSERT_OK(hfc_skeleton_copy(s, &copy));
  HFC_ASSERT_OK(hfc_skeleton_validate(&copy, "copy"));
  hfc_skeleton_clear(&copy);
  assert_int_equal(copy.n_joints, 0);
  assert_null(copy.parents);
  free(B);
  hfc_character_free(c);
}

/* Breaks one invariant of a fresh valid character; validate must name it. */
typedef void (*breaker)(hfc_character *c);
static void b_parent_order(hfc_character *c) { c->skeleton.parents[2] = 5; }
static void b_second_root(hfc_character *c) { c->skeleton.parents[3] = -1; }
static void b_axis(hfc_character *c) { c->skeleton.dofs[0].axis[0] += 0.1; }
static void b_limits(hfc_character *c) { c->skeleton.dofs[0].lo = 3, c->skeleton.dofs[0].hi = 1; }
static void b_rest_nan(hfc_character *c) { c->skeleton.rest_local[16 + 7] = NAN; }
static void b_last_row(hfc_character *c) { c->skeleton.rest_local[16 + 12] = 1.0; }
static void b_dup_name(hfc_character *c) { strcpy(c->skeleton.names[3], "joint1"); }
static void b_dof_end(hfc_character *c) { c->skeleton.n_dofs += 1; }
static void b_skin_sum(hfc_character *c) { c->skin_weights[3 * 5] *= 0.5f; }
static void b_skin_index(hfc_character *c) { c->skin_joints[3 * 6] = 99; }
static void b_skin_orphan(hfc_character *c) { c->skin_joints[3 * 3 + 2] = -1; }
static void b_skin_negative(hfc_character *c) { c->skin_weights[1] = -0.1f; }
static void b_node_weights(hfc_character *c) { c->vertex_node_weights[0] += 0.25f; }
static void b_radius(hfc_character *c) { c->graph_radius[2] = 0.0f; }
static void b_asym_edge(hfc_character *c) { c->graph_edges[0] = 3; /* 0-3 without 3-0 */ }
static void b_self_edge(hfc_character *c) { c->graph_edges[0] = 0; }
static void b_landmark(hfc_character *c) { c->landmark_joints[1] = 7; }
static void b_blend_vertex(hfc_character *c) { c->blend_vertices[0] = 40; }
static void b_rigidity(hfc_character *c) {
  c->rigidity = calloc(40, sizeof *c->rigidity);
  c->rigidity[9] = INFINITY;
}
static void b_mesh_index(hfc_character *c) { c->mesh->face_vertices[4] = 1000; }

static void test_validate_rejects(void **state) {
  (void)state;
  const struct {
    breaker f;
    const char *needle;
  } cases[] = {
      {b_parent_order, "joint 2 (joint2) has parent 5"},
      {b_second_root, "joint 3 (joint3) has parent -1"},
      {b_axis, "dof 0 axis is not a unit vector"},
      {b_limits, "dof 0 limits [3, 1] are not an interval"},
      {b_rest_nan, "joint 1 (joint1) rest transform not finite"},
      {b_last_row, "rest transform last row is not 0 0 0 1"},
      {b_dup_name, "joint name joint1 appears twice"},
      {b_dof_end, "dof offsets end at"},
      {b_skin_sum, "vertex 5 skin weights sum to"},
      {b_skin_index, "vertex 6 skin index 99 out of range"},
      {b_skin_orphan, "vertex 3 skin slot 2 has a weight but no index"},
      {b_skin_negative, "vertex 0 skin weight 1 is negative"},
      {b_node_weights, "vertex 0 graph-node weights sum to"},
      {b_radius, "graph node 2 radius is not positive"},
      {b_asym_edge, "is not symmetric"},
      {b_self_edge, "graph node 0 has edge to 0"},
      {b_landmark, "landmark lm1 joint 7 out of range"},
      {b_blend_vertex, "blendshape shape0 vertex 40 out of range"},
      {b_rigidity, "vertex 9 rigidity is not finite"},
      {b_mesh_index, "bad.chr"},
  };
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    hfc_character *c = NULL;
    assert_int_equal(hfc_tc_character(7, &SIZE, &c), 0);
    HFC_ASSERT_OK(hfc_character_validate(c, "bad.chr"));
    cases[k].f(c);
    HFC_ASSERT_FAILS_WITH(hfc_character_validate(c, "bad.chr"), cases[k].needle);
    assert_non_null(strstr(hfc_error_message(), "bad.chr: "));
    hfc_character_free(c);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_create_zeroed),
      cmocka_unit_test(test_clone_is_deep),
      cmocka_unit_test(test_skeleton_helpers),
      cmocka_unit_test(test_validate_rejects),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
