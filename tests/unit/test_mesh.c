/* Unit tests of geom/hfc_mesh: creation, group extraction, fan triangulation, validation,
 * bounds. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"

/* A 3x2 grid of vertices (x = 0..2, y = 0..1) with two quads: the left one in group "left"
 * (vertices 0 1 4 3), the right one in group "right" (1 2 5 4); a texcoord pool with one
 * entry per corner, a normal pool of two entries, and colours. */
static hfc_mesh *grid(void) {
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(
      6, 2, 8, HFC_MESH_COLORS | HFC_MESH_FACE_TEXCOORDS | HFC_MESH_FACE_NORMALS, &m));
  for (int i = 0; i < 6; i++) {
    m->positions[3 * i] = (float)(i % 3);
    m->positions[3 * i + 1] = (float)(i / 3);
    m->positions[3 * i + 2] = 0.5f * (float)i;
    m->colors[4 * i] = (uint8_t)(10 * i);
  }
  const uint32_t fv[8] = {0, 1, 4, 3, 1, 2, 5, 4};
  memcpy(m->face_vertices, fv, sizeof fv);
  m->face_offsets[1] = 4;
  m->face_offsets[2] = 8;
  m->n_texcoords = 8;
  m->texcoords = malloc(16 * sizeof(float));
  for (int i = 0; i < 16; i++) m->texcoords[i] = 0.0625f * (float)i;
  for (uint32_t c = 0; c < 8; c++) m->face_texcoords[c] = c;
  m->n_obj_normals = 2;
  m->obj_normals = calloc(6, sizeof(float));
  m->obj_normals[2] = 1.0f;
  m->obj_normals[5] = -1.0f;
  for (uint32_t c = 0; c < 8; c++) m->face_normals[c] = c / 4;
  m->face_normals[5] = HFC_MESH_NONE;
  assert_int_equal(hfc_mesh_add_group(m, "left"), 0);
  assert_int_equal(hfc_mesh_add_group(m, "right"), 1);
  assert_int_equal(hfc_mesh_add_group(m, "left"), 0);
  m->face_groups[1] = 1;
  HFC_ASSERT_OK(hfc_mesh_validate(m, "grid"));
  return m;
}

static void test_extract_group(void **state) {
  (void)state;
  hfc_mesh *m = grid(), *r;
  uint32_t *map;
  HFC_ASSERT_OK(hfc_mesh_extract_group(m, "right", &r, &map));
  HFC_ASSERT_OK(hfc_mesh_validate(r, "right"));
  /* Vertices 1 2 4 5 survive, in their original order. */
  assert_int_equal(r->n_vertices, 4);
  const uint32_t want_map[4] = {1, 2, 4, 5};
  assert_memory_equal(map, want_map, sizeof want_map);
  for (int i = 0; i < 4; i++) {
    for (int k = 0; k < 3; k++)
      HFC_ASSERT_NEAR(r->positions[3 * i + k], m->positions[3 * want_map[i] + k], 0);
    assert_int_equal(r->colors[4 * i], 10 * want_map[i]);
  }
  /* Face (1 2 5 4) becomes (0 1 3 2). */
  assert_int_equal(r->n_faces, 1);
  const uint32_t want_fv[4] = {0, 1, 3, 2};
  assert_memory_equal(r->face_vertices, want_fv, sizeof want_fv);
  /* Texcoords 4..7 compacted to 0..3; normal pool keeps only entry 1; corner 5 had none. */
  assert_int_equal(r->n_texcoords, 4);
  for (int i = 0; i < 8; i++) HFC_ASSERT_NEAR(r->texcoords[i], 0.0625 * (8 + i), 0);
  assert_int_equal(r->n_obj_normals, 1);
  HFC_ASSERT_NEAR(r->obj_normals[2], -1.0, 0);
  assert_int_equal(r->face_normals[0], 0);
  assert_int_equal(r->face_normals[1], HFC_MESH_NONE);
  assert_int_equal(r->n_groups, 1);
  assert_string_equal(r->group_names[0], "right");
  assert_int_equal(r->face_groups[0], 0);
  free(map);
  hfc_mesh_free(r);

  HFC_ASSERT_FAILS_WITH(hfc_mesh_extract_group(m, "middle", &r, NULL), "no group \"middle\"");
  assert_null(r);
  hfc_mesh_free(m);
}

static void test_triangulate(void **state) {
  (void)state;
  hfc_mesh *m = grid(), *t;
  HFC_ASSERT_OK(hfc_mesh_triangulate(m, &t));
  HFC_ASSERT_OK(hfc_mesh_validate(t, "tri"));
  assert_int_equal(t->n_faces, 4);
  assert_int_equal(hfc_mesh_n_corners(t), 12);
  /* Fan from the first corner: (0 1 4) (0 4 3) (1 2 5) (1 5 4). */
  const uint32_t want[12] = {0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4};
  assert_memory_equal(t->face_vertices, want, sizeof want);
  const uint32_t want_tc[12] = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
  assert_memory_equal(t->face_texcoords, want_tc, sizeof want_tc);
  assert_int_equal(t->face_normals[7], HFC_MESH_NONE); /* corner 5 of the original */
  const uint32_t want_g[4] = {0, 0, 1, 1};
  assert_memory_equal(t->face_groups, want_g, sizeof want_g);
  assert_string_equal(t->group_names[1], "right");
  /* Triangle areas add up to the quads' area (2 unit squares, tilted by z = 0.5 i). */
  double area = 0;
  for (size_t f = 0; f < t->n_faces; f++) {
    const float *a = t->positions + 3 * t->face_vertices[3 * f];
    const float *b = t->positions + 3 * t->face_vertices[3 * f + 1];
    const float *c = t->positions + 3 * t->face_vertices[3 * f + 2];
    double u[3], v[3];
    for (int k = 0; k < 3; k++) {
      u[k] = b[k] - a[k];
      v[k] = c[k] - a[k];
    }
    double x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2],
           z = u[0] * v[1] - u[1] * v[0];
    area += 0.5 * sqrt(x * x + y * y + z * z);
  }
  /* Each quad is a parallelogram spanned by (1, 0, 0.5) and (0, 1, 1.5). */
  double px = 0 * 1.5 - 0.5 * 1, py = 0.5 * 0 - 1 * 1.5, pz = 1;
  HFC_ASSERT_NEAR(area, 2 * sqrt(px * px + py * py + pz * pz), 1e-6);
  hfc_mesh_free(t);

  hfc_mesh *c;
  HFC_ASSERT_OK(hfc_mesh_clone(m, &c));
  assert_memory_equal(c->positions, m->positions, 18 * sizeof(float));
  assert_memory_equal(c->face_texcoords, m->face_texcoords, 8 * sizeof(uint32_t));
  assert_string_equal(c->group_names[0], "left");
  hfc_mesh_free(c);
  hfc_mesh_free(m);
}

static void test_validate(void **state) {
  (void)state;
  hfc_mesh *m = grid();
  m->face_vertices[6] = 6;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.ply"),
                        "g.ply: face 1 has vertex index 6 out of range (6 vertices)");
  m->face_vertices[6] = 5;
  m->face_texcoords[2] = 8;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.obj"),
                        "face 0 has texture coordinate index 8 out of range (8 texture");
  m->face_texcoords[2] = HFC_MESH_NONE; /* allowed */
  HFC_ASSERT_OK(hfc_mesh_validate(m, "g.obj"));
  m->positions[13] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.ply"),
                        "g.ply: vertex 4 has a non-finite coordinate");
  m->positions[13] = INFINITY;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.ply"), "vertex 4 has a non-finite coordinate");
  m->positions[13] = 1;
  m->face_offsets[1] = 2;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.ply"), "face 0 has 2 vertices (at least 3");
  m->face_offsets[1] = 4;
  m->face_groups[1] = 2;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.obj"), "group index 2 out of range (2 groups)");
  m->face_groups[1] = 1;
  free(m->group_names[1]);
  m->group_names[1] = strdup("left");
  HFC_ASSERT_FAILS_WITH(hfc_mesh_validate(m, "g.obj"), "group name \"left\" appears twice");
  hfc_mesh_free(m);
  assert_int_equal(hfc_mesh_create((size_t)UINT32_MAX, 0, 0, 0, &m), HFC_ERANGE);
  assert_null(m);
}

static void test_bounds(void **state) {
  (void)state;
  hfc_test_rng rng = {0x9e3779b97f4a7c15ULL};
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(1000, 0, 0, 0, &m));
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
  for (int i = 0; i < 3000; i++) {
    float v = (float)(hfc_test_rng_uniform(&rng) * 20 - 7);
    m->positions[i] = v;
    lo[i % 3] = fmin(lo[i % 3], v);
    hi[i % 3] = fmax(hi[i % 3], v);
  }
  float l[3], h[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(m, l, h));
  for (int k = 0; k < 3; k++) {
    HFC_ASSERT_NEAR(l[k], lo[k], 0);
    HFC_ASSERT_NEAR(h[k], hi[k], 0);
    assert_true(l[k] < -6.9 && h[k] > 12.9); /* 1000 uniform samples of [-7, 13] */
  }
  HFC_ASSERT_OK(hfc_mesh_validate(m, "cloud"));
  hfc_mesh_free(m);
  HFC_ASSERT_OK(hfc_mesh_create(0, 0, 0, 0, &m));
  HFC_ASSERT_FAILS_WITH(hfc_mesh_bounds(m, l, h), "empty mesh");
  HFC_ASSERT_OK(hfc_mesh_validate(m, "empty"));
  hfc_mesh_free(m);
  hfc_mesh_free(NULL);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_extract_group),
      cmocka_unit_test(test_triangulate),
      cmocka_unit_test(test_validate),
      cmocka_unit_test(test_bounds),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
