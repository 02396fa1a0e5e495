/* Unit tests of io/hfc_obj: statement forms, groups, round trips, hostile files, and the real
 * MakeHuman base mesh and ICT FaceKit neutral face (from $HFC_DATA_DIR). */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_meshio.h"
#include "io/hfc_obj.h"

static int parse_str(const char *text, hfc_mesh **m) {
  return hfc_obj_parse(text, strlen(text), "x.obj", m);
}

static void test_forms(void **state) {
  (void)state;
  const char *text =
      "# a comment\r\n"
      "mtllib x.mtl\r\n"
      "v 0 0 0\r\nv 1 0 0 1.0\r\nv 1 1 0\r\nv 0 1 0   # trailing comment\r\n"
      "vt 0 0\r\nvt 1 0\r\nvt 1 1 0\r\nvt 0.5\r\n"
      "vn 0 0 1\r\nvn 0 0 -1\r\n"
      "f 1 2 3\r\n" /* before any group: group "" */
      "g quad extra_name\r\nusemtl skin\r\ns 1\r\n"
      "f 1/1 2/2 3/3 4/4\r\n"
      "o other\r\n"
      "f 1//1 2//2 \\\r\n 3//1\r\n" /* continued line */
      "g quad\r\n"
      "f -4/-4/-2 -3/-3/-1 -2/-2/-2\r\n" /* relative indices */
      "l 1 2\r\np 3\r\n";
  hfc_mesh *m;
  HFC_ASSERT_OK(parse_str(text, &m));
  HFC_ASSERT_OK(hfc_mesh_validate(m, "x.obj"));
  assert_int_equal(m->n_vertices, 4);
  HFC_ASSERT_NEAR(m->positions[3], 1, 0);
  HFC_ASSERT_NEAR(m->positions[10], 1, 0);
  assert_null(m->colors);
  assert_null(m->normals);
  assert_int_equal(m->n_texcoords, 4);
  HFC_ASSERT_NEAR(m->texcoords[6], 0.5, 0);
  HFC_ASSERT_NEAR(m->texcoords[7], 0, 0);
  assert_int_equal(m->n_obj_normals, 2);
  HFC_ASSERT_NEAR(m->obj_normals[5], -1, 0);
  assert_int_equal(m->n_faces, 4);
  const uint32_t off[5] = {0, 3, 7, 10, 13};
  assert_memory_equal(m->face_offsets, off, sizeof off);
  const uint32_t fv[13] = {0, 1, 2, 0, 1, 2, 3, 0, 1, 2, 0, 1, 2};
  assert_memory_equal(m->face_vertices, fv, sizeof fv);
  const uint32_t N = HFC_MESH_NONE;
  const uint32_t ft[13] = {N, N, N, 0, 1, 2, 3, N, N, N, 0, 1, 2};
  assert_memory_equal(m->face_texcoords, ft, sizeof ft);
  const uint32_t fn[13] = {N, N, N, N, N, N, N, 0, 1, 0, 0, 1, 0};
  assert_memory_equal(m->face_normals, fn, sizeof fn);
  assert_int_equal(m->n_groups, 3);
  assert_string_equal(m->group_names[0], "");
  assert_string_equal(m->group_names[1], "quad");
  assert_string_equal(m->group_names[2], "other");
  const uint32_t fg[4] = {0, 1, 2, 1};
  assert_memory_equal(m->face_groups, fg, sizeof fg);
  hfc_mesh_free(m);

  /* Vertex colours (0..1 -> 0..255); vertices without colour are white; no groups at all. */
  HFC_ASSERT_OK(parse_str("v 0 0 0\nv 1 0 0 1 0.5 0\nv 0 1 0\nf 1 2 3\n", &m));
  assert_non_null(m->colors);
  const uint8_t col[12] = {255, 255, 255, 255, 255, 128, 0, 255, 255, 255, 255, 255};
  assert_memory_equal(m->colors, col, 12);
  assert_int_equal(m->n_groups, 0);
  assert_null(m->face_groups);
  assert_null(m->face_texcoords);
  hfc_mesh_free(m);
  /* An empty file is an empty mesh; so is a BOM and comments only. */
  HFC_ASSERT_OK(parse_str("\xEF\xBB\xBF# nothing\n", &m));
  assert_int_equal(m->n_vertices, 0);
  assert_int_equal(m->n_faces, 0);
  HFC_ASSERT_OK(hfc_mesh_validate(m, "x.obj"));
  hfc_mesh_free(m);
}

static void test_hostile(void **state) {
  (void)state;
  hfc_mesh *m;
  const char *v3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  char buf[256];
#define WITH(tail) (snprintf(buf, sizeof buf, "%s%s", v3, tail), buf)
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 123\n"), &m),
                        "x.obj:4: face index 123 out of range (3 vertices)");
  assert_null(m);
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 0 1 2\n"), &m), "x.obj:4: face index 0 out of range");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f -1 -2 -4\n"), &m),
                        "x.obj:4: face index -4 out of range (3 vertices)");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1/1 2/1 3/1\n"), &m),
                        "x.obj:4: texture coordinate index 1 out of range (0 texture coordinates)");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("vn 0 0 1\nf 1//1 2//2 3//1\n"), &m),
                        "x.obj:5: normal index 2 out of range (1 normals)");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2\n"), &m),
                        "x.obj:4: face has 2 vertices (at least 3 needed)");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 x\n"), &m), "x.obj:4: bad face index 'x'");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 3/\n"), &m), "x.obj:4: bad face corner '3/'");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 /3\n"), &m), "x.obj:4: bad face corner '/3'");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 3/1/1/1\n"), &m), "bad face corner");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 99999999999999999999\n"), &m), "bad face index");
  HFC_ASSERT_FAILS_WITH(parse_str("v 0 0 0\nv 1 nan 0\n", &m),
                        "x.obj:2: vertex 1 has a non-finite coordinate");
  HFC_ASSERT_FAILS_WITH(parse_str("v 0 0 1e300\n", &m), "x.obj:1: vertex 0 has a non-finite");
  HFC_ASSERT_FAILS_WITH(parse_str("v 0 0\n", &m), "x.obj:1: 'v' needs 3, 4 or 6 numbers, found 2");
  HFC_ASSERT_FAILS_WITH(parse_str("\n\nv 0 0 0,5\n", &m), "x.obj:3: bad number '0,5'");
  HFC_ASSERT_FAILS_WITH(parse_str("vn 0 0\n", &m), "x.obj:1: 'vn' needs 3 numbers, found 2");
  HFC_ASSERT_FAILS_WITH(parse_str("vt\n", &m), "'vt' needs 1 to 3 numbers");
  HFC_ASSERT_FAILS_WITH(parse_str("vt inf 0\n", &m), "texture coordinate 0 is not finite");
  /* A PNG named .obj. */
  static const uint8_t png[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13};
  HFC_ASSERT_FAILS_WITH(hfc_obj_parse(png, sizeof png, "x.obj", &m),
                        "x.obj:1: not a text OBJ file");
  /* Continuation lines report the line the statement starts on. */
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 \\\n 2 \\\n 7\n"), &m), "x.obj:4: face index 7");
  HFC_ASSERT_FAILS_WITH(parse_str(WITH("f 1 2 3\nf 1 2 4\n"), &m), "x.obj:5: face index 4");
#undef WITH
}

static void test_round_trip(void **state) {
  (void)state;
  /* Two groups, texcoord and normal pools, colours. */
  hfc_test_rng rng = {11};
  const char *text =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nvn 0 0 -1\n"
      "g base plate\nf 1/1/2 4/4/2 3/3/2 2/2/2\ng roof top\n"
      "f 1/1/1 2/2/1 5/3/1\nf 2/2/1 3/3/1 5/4/1\nf 3//1 4//1 5//1\nf 4 1 5\n";
  hfc_mesh *m, *r;
  HFC_ASSERT_OK(parse_str(text, &m));
  for (int i = 0; i < 15; i++) m->positions[i] += (float)(hfc_test_rng_uniform(&rng) * 1e-3);
  m->colors = malloc(20);
  for (int i = 0; i < 20; i++) m->colors[i] = (uint8_t)(hfc_test_rng_next(&rng) >> 56);
  for (int i = 0; i < 5; i++) m->colors[4 * i + 3] = 255;
  free(m->group_names[1]);
  m->group_names[1] = strdup("roof\ttop"); /* whitespace becomes '_' */
  free(m->group_names[0]);
  m->group_names[0] = strdup("#base\\"); /* would read as a comment / a continuation */
  const char *path = hfc_test_path("rt.obj");
  HFC_ASSERT_OK(hfc_obj_write(path, m));
  HFC_ASSERT_OK(hfc_mesh_read(path, &r));
  assert_int_equal(r->n_vertices, 5);
  for (int i = 0; i < 15; i++)
    HFC_ASSERT_NEAR(r->positions[i], m->positions[i], 1e-6 * fabs(m->positions[i]));
  assert_memory_equal(r->colors, m->colors, 20);
  assert_int_equal(r->n_faces, 5);
  assert_memory_equal(r->face_offsets, m->face_offsets, 6 * 4);
  assert_memory_equal(r->face_vertices, m->face_vertices, 16 * 4);
  assert_memory_equal(r->face_texcoords, m->face_texcoords, 16 * 4);
  assert_memory_equal(r->face_normals, m->face_normals, 16 * 4);
  assert_memory_equal(r->texcoords, m->texcoords, 8 * 4);
  assert_memory_equal(r->obj_normals, m->obj_normals, 6 * 4);
  assert_int_equal(r->n_groups, 2);
  assert_string_equal(r->group_names[0], "_base_");
  assert_string_equal(r->group_names[1], "roof_top");
  assert_memory_equal(r->face_groups, m->face_groups, 5 * 4);
  hfc_mesh_free(r);

  /* Per-vertex uvs and normals (a PLY-style mesh) become one vt / vn per vertex. */
  hfc_mesh *p;
  HFC_ASSERT_OK(hfc_mesh_create(3, 1, 3, HFC_MESH_UVS | HFC_MESH_NORMALS, &p));
  for (int i = 0; i < 9; i++) p->positions[i] = (float)i / 7.0f;
  for (int i = 0; i < 6; i++) p->uvs[i] = (float)i / 11.0f;
  for (int i = 0; i < 3; i++) p->normals[3 * i + 2] = 1;
  for (int i = 0; i < 3; i++) p->face_vertices[i] = (uint32_t)(2 - i);
  p->face_offsets[1] = 3;
  HFC_ASSERT_OK(hfc_obj_write(path, p));
  size_t n;
  uint8_t *file = hfc_test_read_file(path, &n);
  assert_non_null(strstr((char *)file, "\nf 3/3/3 2/2/2 1/1/1\n"));
  assert_non_null(strstr((char *)file, "\nv 0 0.142857149 0.285714298\n"));
  free(file);
  HFC_ASSERT_OK(hfc_obj_read(path, &r));
  for (int i = 0; i < 3; i++) {
    uint32_t v = r->face_vertices[i], t = r->face_texcoords[i];
    HFC_ASSERT_NEAR(r->texcoords[2 * t], p->uvs[2 * v], 0);
    HFC_ASSERT_NEAR(r->texcoords[2 * t + 1], p->uvs[2 * v + 1], 0);
  }
  hfc_mesh_free(r);
  hfc_mesh_free(p);
  hfc_mesh_free(m);
}

static int cmp_u64(const void *x, const void *y) {
  uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
  return a < b ? -1 : a > b;
}

/* V - E + F and the number of edges used by one face only. */
static void euler(const hfc_mesh *m, long *chi, long *boundary) {
  size_t nc = hfc_mesh_n_corners(m);
  uint64_t *e = malloc(nc * sizeof *e);
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t a = m->face_offsets[f], b = m->face_offsets[f + 1];
    for (uint32_t c = a; c < b; c++) {
      uint64_t u = m->face_vertices[c], v = m->face_vertices[c + 1 < b ? c + 1 : a];
      e[c] = u < v ? (u << 32 | v) : (v << 32 | u);
    }
  }
  qsort(e, nc, sizeof *e, cmp_u64);
  long n_edges = 0, once = 0;
  for (size_t i = 0; i < nc;) {
    size_t j = i;
    while (j < nc && e[j] == e[i]) j++;
    n_edges++;
    once += j - i == 1;
    i = j;
  }
  free(e);
  *chi = (long)m->n_vertices - n_edges + (long)m->n_faces;
  *boundary = once;
}

static void test_makehuman(void **state) {
  (void)state;
  const char *path = hfc_test_data_path("makehuman/mesh/base.obj");
  hfc_mesh *m, *body;
  HFC_ASSERT_OK(hfc_mesh_read(path, &m));
  HFC_ASSERT_OK(hfc_mesh_validate(m, path));
  /* The data README: 19,158 v, 21,334 vt, 18,486 faces, all quads, 139 groups. */
  assert_int_equal(m->n_vertices, 19158);
  assert_int_equal(m->n_texcoords, 21334);
  assert_int_equal(m->n_faces, 18486);
  assert_int_equal(hfc_mesh_n_corners(m), 4 * 18486);
  assert_int_equal(m->n_groups, 139);
  assert_null(m->face_normals);
  assert_non_null(m->face_texcoords);
  uint32_t *map;
  HFC_ASSERT_OK(hfc_mesh_extract_group(m, "body", &body, &map));
  HFC_ASSERT_OK(hfc_mesh_validate(body, "body"));
  assert_int_equal(body->n_vertices, 13380);
  assert_int_equal(body->n_faces, 13378);
  assert_int_equal(body->n_texcoords, 14517);
  for (uint32_t i = 0; i < 13380; i++) assert_int_equal(map[i], i); /* vertices 0..13379 */
  /* README: the body spans y -8.168 .. 8.491 (16.66 units) and is mirror-symmetric in x. */
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(body, lo, hi));
  HFC_ASSERT_NEAR(lo[1], -8.168, 5e-4);
  HFC_ASSERT_NEAR(hi[1], 8.491, 5e-4);
  HFC_ASSERT_NEAR(hi[0], -lo[0], 1e-4);
  assert_memory_equal(body->positions, m->positions, 13380 * 3 * sizeof(float));
  long chi, boundary;
  euler(body, &chi, &boundary);
  assert_int_equal(chi, 2); /* one closed 2-manifold */
  assert_int_equal(boundary, 0);
  free(map);
  hfc_mesh_free(body);

  /* A few helper groups, counts from the README. */
  const struct {
    const char *name;
    size_t nv, nf;
  } groups[] = {{"helper-tongue", 226, 224}, {"helper-tights", 2674, 2650},
                {"helper-skirt", 720, 684},  {"helper-hair", 428, 198},
                {"joint-pelvis", 8, 6},      {"helper-r-eyelashes-2", 65, 48}};
  for (size_t i = 0; i < sizeof groups / sizeof groups[0]; i++) {
    hfc_mesh *g;
    HFC_ASSERT_OK(hfc_mesh_extract_group(m, groups[i].name, &g, NULL));
    assert_int_equal(g->n_vertices, groups[i].nv);
    assert_int_equal(g->n_faces, groups[i].nf);
    hfc_mesh_free(g);
  }
  /* Triangulated: 2 triangles per quad. */
  hfc_mesh *t;
  HFC_ASSERT_OK(hfc_mesh_triangulate(m, &t));
  assert_int_equal(t->n_faces, 2 * 18486);
  hfc_mesh_free(t);

  /* Round trip through our writer: identical arrays (%.9g of 4-decimal inputs). */
  const char *out = hfc_test_path("base_rt.obj");
  HFC_ASSERT_OK(hfc_mesh_write(out, m, NULL));
  hfc_mesh *r;
  HFC_ASSERT_OK(hfc_mesh_read(out, &r));
  assert_memory_equal(r->positions, m->positions, 19158 * 3 * sizeof(float));
  assert_memory_equal(r->texcoords, m->texcoords, 21334 * 2 * sizeof(float));
  assert_memory_equal(r->face_vertices, m->face_vertices, 4 * 18486 * sizeof(uint32_t));
  assert_memory_equal(r->face_groups, m->face_groups, 18486 * sizeof(uint32_t));
  for (size_t g = 0; g < 139; g++) assert_string_equal(r->group_names[g], m->group_names[g]);
  hfc_mesh_free(r);
  unlink(out);
  hfc_mesh_free(m);

  path = hfc_test_data_path("makehuman/mesh/eyes_low-poly.obj");
  HFC_ASSERT_OK(hfc_obj_read(path, &m));
  assert_int_equal(m->n_vertices, 96);
  assert_int_equal(m->n_texcoords, 96);
  assert_int_equal(m->n_faces, 86);
  hfc_mesh_free(m);
}

static void test_ict_facekit(void **state) {
  (void)state;
  const char *dir = hfc_test_data_dir();
  if (!dir) skip();
  /* The ICT meshes are gzipped; we take no zlib dependency, so gunzip with the system tool. */
  char cmd[8400], out[4096];
  snprintf(out, sizeof out, "%s", hfc_test_path("ict_neutral.obj"));
  snprintf(cmd, sizeof cmd,
           "gzip -dc '%s/ict_facekit_subset/FaceXModel/generic_neutral_mesh.obj.gz' > '%s' "
           "2>/dev/null",
           dir, out);
  if (system(cmd) != 0) skip();
  hfc_mesh *m, *t;
  HFC_ASSERT_OK(hfc_mesh_read(out, &m));
  /* The data README: 26,719 v, 28,911 vt, 26,384 faces = 25,836 quads + 548 triangles. */
  assert_int_equal(m->n_vertices, 26719);
  assert_int_equal(m->n_texcoords, 28911);
  assert_int_equal(m->n_faces, 26384);
  size_t quads = 0, tris = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    quads += hfc_mesh_face_size(m, f) == 4;
    tris += hfc_mesh_face_size(m, f) == 3;
  }
  assert_int_equal(quads, 25836);
  assert_int_equal(tris, 548);
  assert_int_equal(m->n_groups, 0); /* only usemtl, which is not a group */
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(m, lo, hi));
  HFC_ASSERT_NEAR(hi[0], -lo[0], 0.5); /* README: x within about +-12.4 */
  HFC_ASSERT_NEAR(hi[0], 12.4, 0.5);
  HFC_ASSERT_OK(hfc_mesh_triangulate(m, &t));
  assert_int_equal(t->n_faces, 2 * 25836 + 548);
  hfc_mesh_free(t);
  hfc_mesh_free(m);
  unlink(out);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_forms),       cmocka_unit_test(test_hostile),
      cmocka_unit_test(test_round_trip),  cmocka_unit_test(test_makehuman),
      cmocka_unit_test(test_ict_facekit),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
