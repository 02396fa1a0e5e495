/* Unit tests of io/hfc_ply (and the io/hfc_meshio dispatch): round trips in ascii and binary,
 * a hand-made big-endian file, skipped unknown properties, and a corpus of hostile files that
 * must each fail with a precise message. */
#include "hfc_test.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_meshio.h"
#include "io/hfc_ply.h"

static int parse_str(const char *text, hfc_mesh **m) {
  return hfc_ply_parse(text, strlen(text), "x.ply", m);
}

/* A random mesh with every per-vertex attribute, mixed triangles / quads / a pentagon and a
 * per-corner texcoord pool. */
static hfc_mesh *random_mesh(size_t nv, size_t nf, uint64_t seed) {
  hfc_test_rng rng = {seed};
  size_t nc = 0;
  for (size_t f = 0; f < nf; f++) nc += 3 + f % 3;
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(
      nv, nf, nc, HFC_MESH_NORMALS | HFC_MESH_COLORS | HFC_MESH_UVS | HFC_MESH_FACE_TEXCOORDS, &m));
  for (size_t i = 0; i < 3 * nv; i++) {
    /* Spread over many magnitudes so that %.9g is exercised. */
    double e = hfc_test_rng_uniform(&rng) * 12 - 6;
    m->positions[i] = (float)((hfc_test_rng_uniform(&rng) - 0.5) * pow(10, e));
    m->normals[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  }
  for (size_t i = 0; i < 2 * nv; i++) m->uvs[i] = (float)hfc_test_rng_uniform(&rng);
  for (size_t i = 0; i < 4 * nv; i++) m->colors[i] = (uint8_t)(hfc_test_rng_next(&rng) >> 56);
  m->has_alpha = 1;
  m->n_texcoords = nc;
  m->texcoords = malloc(2 * nc * sizeof(float));
  for (size_t i = 0; i < 2 * nc; i++) m->texcoords[i] = (float)hfc_test_rng_uniform(&rng);
  size_t c = 0;
  for (size_t f = 0; f < nf; f++) {
    for (uint32_t k = 0; k < 3 + f % 3; k++, c++) {
      m->face_vertices[c] = (uint32_t)(hfc_test_rng_next(&rng) % nv);
      m->face_texcoords[c] = (uint32_t)c;
    }
    m->face_offsets[f + 1] = (uint32_t)c;
  }
  HFC_ASSERT_OK(hfc_mesh_validate(m, "random"));
  return m;
}

/* |a - b| <= rel * |a| for every element (rel 0: bit-exact). */
static void assert_floats(const float *a, const float *b, size_t n, double rel) {
  for (size_t i = 0; i < n; i++) HFC_ASSERT_NEAR(b[i], a[i], rel * fabs(a[i]));
}

static void check_same(const hfc_mesh *a, const hfc_mesh *b, double rel) {
  assert_int_equal(b->n_vertices, a->n_vertices);
  assert_int_equal(b->n_faces, a->n_faces);
  assert_floats(a->positions, b->positions, 3 * a->n_vertices, rel);
  assert_floats(a->normals, b->normals, 3 * a->n_vertices, rel);
  assert_floats(a->uvs, b->uvs, 2 * a->n_vertices, rel);
  assert_memory_equal(a->colors, b->colors, 4 * a->n_vertices);
  assert_int_equal(b->has_alpha, 1);
  assert_memory_equal(a->face_offsets, b->face_offsets, (a->n_faces + 1) * sizeof(uint32_t));
  assert_memory_equal(a->face_vertices, b->face_vertices, hfc_mesh_n_corners(a) * 4);
  /* Texcoords come back as one entry per corner, in corner order. */
  assert_non_null(b->face_texcoords);
  for (size_t c = 0; c < hfc_mesh_n_corners(a); c++) {
    uint32_t ta = a->face_texcoords[c], tb = b->face_texcoords[c];
    assert_int_equal(tb, c);
    for (int k = 0; k < 2; k++)
      HFC_ASSERT_NEAR(b->texcoords[2 * tb + k], a->texcoords[2 * ta + k],
                      rel * fabs(a->texcoords[2 * ta + k]));
  }
}

static void test_round_trip(void **state) {
  (void)state;
  hfc_mesh *m = random_mesh(500, 300, 42), *r;
  const char *bin = hfc_test_path("rt_bin.ply"), *asc = hfc_test_path("rt_ascii.ply");
  HFC_ASSERT_OK(hfc_ply_write(bin, m, HFC_PLY_BINARY_LE));
  HFC_ASSERT_OK(hfc_ply_read(bin, &r));
  check_same(m, r, 0); /* binary: bit-exact */
  hfc_mesh_free(r);
  HFC_ASSERT_OK(hfc_ply_write(asc, m, HFC_PLY_ASCII));
  HFC_ASSERT_OK(hfc_ply_read(asc, &r));
  check_same(m, r, 1e-6); /* %.9g: float-exact in fact, asserted to 1e-6 relative */
  assert_floats(m->positions, r->positions, 1500, 0);
  hfc_mesh_free(r);
  size_t n;
  uint8_t *text = hfc_test_read_file(asc, &n);
  assert_non_null(strstr((char *)text,
                         "format ascii 1.0\ncomment written by hifecap\n"
                         "element vertex 500\n"));
  assert_non_null(strstr((char *)text,
                         "property list uchar int vertex_indices\n"
                         "property list uchar float texcoord\nend_header\n"));
  free(text);
  hfc_mesh_free(m);

  /* A point cloud of 20,000 points: no face element at all. */
  hfc_mesh *cloud;
  HFC_ASSERT_OK(hfc_mesh_create(20000, 0, 0, 0, &cloud));
  hfc_test_rng rng = {7};
  for (size_t i = 0; i < 60000; i++) cloud->positions[i] = (float)hfc_test_rng_uniform(&rng);
  HFC_ASSERT_OK(hfc_ply_write(bin, cloud, HFC_PLY_BINARY_LE));
  text = hfc_test_read_file(bin, &n);
  assert_null(strstr((char *)text, "element face"));
  size_t header = (size_t)(strstr((char *)text, "end_header\n") + 11 - (char *)text);
  free(text);
  assert_int_equal(n, header + 20000 * 12); /* 3 floats per point, nothing else */
  HFC_ASSERT_OK(hfc_ply_read(bin, &r));
  assert_int_equal(r->n_vertices, 20000);
  assert_int_equal(r->n_faces, 0);
  assert_null(r->normals);
  assert_null(r->colors);
  assert_memory_equal(r->positions, cloud->positions, 60000 * sizeof(float));
  hfc_mesh_free(r);
  hfc_mesh_free(cloud);
}

/* Big-endian bytes. */
typedef struct {
  uint8_t b[4096];
  size_t n;
} bytes;
static void put(bytes *o, const void *p, size_t k) {
  memcpy(o->b + o->n, p, k);
  o->n += k;
}
static void put_be(bytes *o, uint64_t v, int k) {
  for (int i = k - 1; i >= 0; i--) o->b[o->n++] = (uint8_t)(v >> (8 * i));
}
static void put_f64_be(bytes *o, double d) {
  uint64_t u;
  memcpy(&u, &d, 8);
  put_be(o, u, 8);
}
static void put_f32_be(bytes *o, float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  put_be(o, u, 4);
}

static void test_big_endian(void **state) {
  (void)state;
  /* double z x y (odd order), an unknown short, float colours, a list in the vertex element;
   * faces as list ushort uint32 vertex_index with an unknown list and a trailing scalar. */
  const char *hdr =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment made by hand\r\nobj_info test\r\n"
      "element vertex 4\r\nproperty float64 z\r\nproperty double x\r\nproperty short quality\r\n"
      "property double y\r\nproperty float red\r\nproperty float green\r\nproperty float blue\r\n"
      "property list uchar int extra\r\n"
      "element face 2\r\nproperty list ushort uint32 vertex_index\r\n"
      "property list int8 float32 weights\r\nproperty uchar flags\r\n"
      "element edge 3\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n";
  bytes o = {.n = 0};
  put(&o, hdr, strlen(hdr));
  const double xyz[4][3] = {{1.5, -2.25, 1e-3}, {3e5, 0.1, -7}, {0, 0, 0}, {-1, 2, 3.75}};
  const float rgb[4][3] = {{1, 0, 0.5f}, {0.2f, 0.4f, 0.6f}, {0, 0, 0}, {2.0f, -1, 0.999f}};
  for (int i = 0; i < 4; i++) {
    put_f64_be(&o, xyz[i][2]);
    put_f64_be(&o, xyz[i][0]);
    put_be(&o, (uint64_t)(int64_t)-3, 2);
    put_f64_be(&o, xyz[i][1]);
    for (int k = 0; k < 3; k++) put_f32_be(&o, rgb[i][k]);
    put_be(&o, (uint64_t)i, 1);
    for (int k = 0; k < i; k++) put_be(&o, 0xdeadbeef, 4);
  }
  const uint32_t faces[2][4] = {{0, 1, 2, 3}, {3, 2, 1, 0}};
  put_be(&o, 3, 2);
  for (int k = 0; k < 3; k++) put_be(&o, faces[0][k], 4);
  put_be(&o, 2, 1);
  put_f32_be(&o, 0.5f);
  put_f32_be(&o, 0.25f);
  put_be(&o, 9, 1);
  put_be(&o, 4, 2);
  for (int k = 0; k < 4; k++) put_be(&o, faces[1][k], 4);
  put_be(&o, 0, 1);
  put_be(&o, 1, 1);
  for (int e = 0; e < 6; e++) put_be(&o, (uint64_t)e, 4);

  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_ply_parse(o.b, o.n, "be.ply", &m));
  assert_int_equal(m->n_vertices, 4);
  for (int i = 0; i < 4; i++)
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(m->positions[3 * i + k], (float)xyz[i][k], 0);
  /* Float colours scale by 255 and clamp. */
  const uint8_t want_rgb[4][3] = {{255, 0, 128}, {51, 102, 153}, {0, 0, 0}, {255, 0, 255}};
  for (int i = 0; i < 4; i++) {
    for (int k = 0; k < 3; k++) assert_int_equal(m->colors[4 * i + k], want_rgb[i][k]);
    assert_int_equal(m->colors[4 * i + 3], 255);
  }
  assert_int_equal(m->has_alpha, 0);
  assert_int_equal(m->n_faces, 2);
  assert_int_equal(m->face_offsets[1], 3);
  assert_int_equal(m->face_offsets[2], 7);
  const uint32_t want_fv[7] = {0, 1, 2, 3, 2, 1, 0};
  assert_memory_equal(m->face_vertices, want_fv, sizeof want_fv);
  assert_null(m->face_texcoords);
  hfc_mesh_free(m);

  /* The same data cut one byte short is truncated. */
  HFC_ASSERT_FAILS_WITH(hfc_ply_parse(o.b, o.n - 1, "be.ply", &m), "be.ply: truncated");
  assert_null(m);
}

static void test_ascii_values(void **state) {
  (void)state;
  const char *text =
      "ply\nformat ascii 1.0\ncomment hello\nobj_info scanner 3\n"
      "element material 2\nproperty list uchar uchar name\nproperty float shininess\n"
      "element face 2\nproperty uchar intensity\nproperty list uchar int vertex_indices\n"
      "property list uint8 float texcoord\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "property float normal_x\nproperty float normal_y\nproperty float normal_z\n"
      "property list uchar float junk\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nproperty uchar alpha\nproperty float confidence\n"
      "end_header\n"
      "3 65 66 67 0.5\n0 1e3\n"
      "7 3 0 1 2 6 0 0 1 0 1 1\n"
      "7   4 0 2 3 1 0\n"
      "0 0 0 0 0 1 2 9 9 10 20 30 40 -1\n"
      "1 0 0 0 0 1 0 20 30 40 255 -1\n"
      "1 1 0 0 0 1 0 21 31 41 0 -1\n"
      "0 1 0 0.6 0 0.8 1 -5.5 22 32 42 128 -1\n";
  hfc_mesh *m;
  HFC_ASSERT_OK(parse_str(text, &m));
  assert_int_equal(m->n_vertices, 4);
  HFC_ASSERT_NEAR(m->positions[9], 0, 0);
  HFC_ASSERT_NEAR(m->positions[10], 1, 0);
  HFC_ASSERT_NEAR(m->normals[9], 0.6, 1e-7);
  HFC_ASSERT_NEAR(m->normals[11], 0.8, 1e-7);
  assert_int_equal(m->has_alpha, 1);
  const uint8_t want_c[16] = {10, 20, 30, 40, 20, 30, 40, 255, 21, 31, 41, 0, 22, 32, 42, 128};
  assert_memory_equal(m->colors, want_c, 16);
  assert_null(m->uvs);
  assert_int_equal(m->n_faces, 2);
  const uint32_t want_fv[7] = {0, 1, 2, 0, 2, 3, 1};
  assert_memory_equal(m->face_vertices, want_fv, sizeof want_fv);
  /* Face 0 carries 3 texcoords, face 1 an empty list: its corners have none. */
  assert_int_equal(m->n_texcoords, 3);
  HFC_ASSERT_NEAR(m->texcoords[5], 1, 0);
  assert_int_equal(m->face_texcoords[2], 2);
  assert_int_equal(m->face_texcoords[3], HFC_MESH_NONE);
  HFC_ASSERT_OK(hfc_mesh_validate(m, "x.ply"));
  hfc_mesh_free(m);

  /* u v, and a partial normal set (nx only) skipped like an unknown property. */
  HFC_ASSERT_OK(
      parse_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                "property float y\nproperty float z\nproperty float nx\n"
                "property float s\nproperty float t\nend_header\n1 2 3 4 0.25 0.75\n",
                &m));
  assert_null(m->normals);
  assert_non_null(m->uvs);
  HFC_ASSERT_NEAR(m->uvs[0], 0.25, 0);
  HFC_ASSERT_NEAR(m->uvs[1], 0.75, 0);
  HFC_ASSERT_NEAR(m->positions[2], 3, 0);
  hfc_mesh_free(m);
}

#define PLY_XYZ                                                                   \
  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n" \
  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"    \
  "end_header\n"

static void test_hostile_ascii(void **state) {
  (void)state;
  hfc_mesh *m;
  HFC_ASSERT_OK(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", &m));
  hfc_mesh_free(m);
  /* Line 10 is the first data line. */
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", &m),
                        "x.ply:13: face 0 has vertex index 7 out of range (3 vertices)");
  assert_null(m);
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", &m),
                        "x.ply:13: face 0 has vertex index -1 out of range (3 vertices)");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n-1 0 1 2\n", &m),
                        "x.ply:13: bad integer '-1' for vertex_indices of face 0");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", &m),
                        "x.ply:13: face 0 has 2 vertices (at least 3 needed)");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", &m),
                        "x.ply:11: vertex 1 has a non-finite coordinate");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 -inf\n3 0 1 2\n", &m),
                        "x.ply:12: vertex 2 has a non-finite coordinate");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 1e39\n3 0 1 2\n", &m),
                        "vertex 2 has a beyond-float-range coordinate");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 abc 0\n0 1 0\n3 0 1 2\n", &m),
                        "x.ply:11: bad number 'abc' for y of vertex 1");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", &m),
                        "x.ply:13: truncated: face 0 of 1 is incomplete");
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", &m),
                        "bad integer '2.5'");
  /* Header problems. */
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                  "property float y\nproperty float z\n0 0 0\n",
                                  &m),
                        "x.ply:7: unknown header line '0'");
  HFC_ASSERT_FAILS_WITH(
      parse_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", &m),
      "x.ply: header has no end_header line");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat binary_middle_endian 1.0\nend_header\n", &m),
                        "x.ply:2: unsupported PLY format 'binary_middle_endian'");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 2.0\nend_header\n", &m),
                        "unsupported PLY version");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nelement vertex 0\nend_header\n", &m),
                        "x.ply: header has no format line");
  HFC_ASSERT_FAILS_WITH(parse_str("PLY\nformat ascii 1.0\n", &m), "x.ply: not a PLY file");
  HFC_ASSERT_FAILS_WITH(parse_str("plyx\nformat ascii 1.0\n", &m), "x.ply: not a PLY file");
  HFC_ASSERT_FAILS_WITH(parse_str("", &m), "x.ply: not a PLY file");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float16 x\n"
                                  "end_header\n",
                                  &m),
                        "x.ply:4: unknown property type 'float16'");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex -5\nend_header\n", &m),
                        "x.ply:3: bad count for element vertex");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                  "property float y\nend_header\n1 2\n",
                                  &m),
                        "x.ply: element vertex lacks property z");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement face 0\n"
                                  "property list uchar int vertex_indices\nend_header\n",
                                  &m),
                        "x.ply: no element vertex");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                  "property float y\nproperty float z\nproperty float x\n"
                                  "end_header\n",
                                  &m),
                        "element vertex has property x twice");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                  "property float y\nproperty float z\nproperty float nx\n"
                                  "property float normal_x\nend_header\n",
                                  &m),
                        "element vertex has property normal_x twice");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                  "property float y\nproperty float z\nelement face 0\n"
                                  "property list float int vertex_indices\nend_header\n",
                                  &m),
                        "list count type must be an integer type");
  HFC_ASSERT_FAILS_WITH(parse_str("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                  "property float y\nproperty float z\nelement face 0\n"
                                  "property list uchar int corners\nend_header\n",
                                  &m),
                        "element face has no vertex_indices list");
  /* An empty vertex element is a valid, empty cloud. */
  HFC_ASSERT_OK(
      parse_str("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                "property float y\nproperty float z\nend_header",
                &m));
  assert_int_equal(m->n_vertices, 0);
  hfc_mesh_free(m);
}

/* A parse that must fail with needle in the message and no mesh. (No time bound: the message
 * itself shows that the lie was caught before allocating, see test_hostile_counts.) */
static void expect_fail(const void *buf, size_t n, const char *needle) {
  hfc_mesh *m;
  HFC_ASSERT_FAILS_WITH(hfc_ply_parse(buf, n, "x.ply", &m), needle);
  assert_null(m);
}

/* Regression (fuzz_ply): FLT_MAX written as ascii with 9 digits is 3.40282347e+38, just above
 * FLT_MAX as a double; it must read back as FLT_MAX, while 1e39 stays rejected. */
static void test_float_max_round_trip(void **state) {
  (void)state;
  hfc_mesh *m = NULL;
  assert_int_equal(parse_str(PLY_XYZ "0 0 -3.40282347e+38\n1 0 3.40282347e+38\n0 1 0\n3 0 1 2\n", &m),
                   0);
  assert_float_equal(m->positions[2], -FLT_MAX, 0.0);
  assert_float_equal(m->positions[5], FLT_MAX, 0.0);
  char *buf = NULL;
  size_t n = 0;
  FILE *fp = open_memstream(&buf, &n);
  assert_non_null(fp);
  assert_int_equal(hfc_ply_write_fp(fp, "mem.ply", m, HFC_PLY_ASCII), 0);
  fclose(fp);
  hfc_mesh *r = NULL;
  assert_int_equal(hfc_ply_parse(buf, n, "mem.ply", &r), 0);
  assert_float_equal(r->positions[2], -FLT_MAX, 0.0);
  assert_float_equal(r->positions[5], FLT_MAX, 0.0);
  hfc_mesh_free(r);
  hfc_mesh_free(m);
  free(buf);
  HFC_ASSERT_FAILS_WITH(parse_str(PLY_XYZ "0 0 0\n1 0 0\n0 1 3.4028236e38\n3 0 1 2\n", &m),
                        "vertex 2 has a beyond-float-range coordinate");
}

static void test_hostile_counts(void **state) {
  (void)state;
  /* A lying vertex count in a ~100-byte file fails before any large allocation (an attempt
   * to allocate 4e9 * 12 bytes would be refused with "refusing to allocate", not "truncated"). */
  const char *lie_bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n"
      "0123456789ab";
  expect_fail(lie_bin, strlen(lie_bin),
              "x.ply: truncated: the header declares 4000000000 vertex elements, which need at "
              "least 48000000000 bytes, but 12 bytes follow");
  const char *lie_ascii =
      "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n0 0 0\n";
  expect_fail(lie_ascii, strlen(lie_ascii), "truncated: the header declares 4000000000 vertex");
  /* More than 2^64 bytes of need (saturated) is still just truncated. */
  const char *huge =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nelement face 9223372036854775807\n"
      "property list uint int vertex_indices\nproperty double d\nend_header\n"
      "0123456789ab";
  expect_fail(huge, strlen(huge), "truncated: the header declares 9223372036854775807 face");
  /* A zero-property element of any count costs nothing. */
  hfc_mesh *m;
  const char *empty =
      "ply\nformat binary_little_endian 1.0\nelement nothing 9000000000000000000\n"
      "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n";
  HFC_ASSERT_OK(hfc_ply_parse(empty, strlen(empty), "x.ply", &m));
  hfc_mesh_free(m);

  /* An unknown list element that is longer than its minimum leaves too little for the
   * vertices: caught by the per-element check, not by the header-level one. */
  bytes lst = {.n = 0};
  const char *lh =
      "ply\nformat binary_little_endian 1.0\nelement foo 1\n"
      "property list uchar uchar data\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  put(&lst, lh, strlen(lh));
  put_be(&lst, 20, 1);
  for (int i = 0; i < 24; i++) put_be(&lst, 0, 1);
  expect_fail(lst.b, lst.n, "x.ply: truncated: vertex 0 of 2 is incomplete");

  /* A list count beyond the remaining bytes (uint count 4e9) and a negative int count. */
  bytes o = {.n = 0};
  const char *hdr =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list int int vertex_indices\nend_header\n";
  put(&o, hdr, strlen(hdr));
  float zero[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  put(&o, zero, sizeof zero);
  size_t at = o.n;
  int32_t body[4] = {-1, 0, 1, 2};
  put(&o, body, sizeof body);
  expect_fail(o.b, o.n, "x.ply: face 0 has a negative vertex_indices count (-1)");
  int32_t big = 1000000000;
  memcpy(o.b + at, &big, 4);
  expect_fail(o.b, o.n, "x.ply: truncated: face 0 of 1 is incomplete");
  int32_t ok = 3;
  memcpy(o.b + at, &ok, 4);
  HFC_ASSERT_OK(hfc_ply_parse(o.b, o.n, "x.ply", &m));
  hfc_mesh_free(m);
  int32_t bad_index = 3;
  memcpy(o.b + at + 12, &bad_index, 4);
  expect_fail(o.b, o.n, "x.ply: face 0 has vertex index 3 out of range (3 vertices)");
  /* NaN in binary data. */
  ok = 2;
  memcpy(o.b + at + 12, &ok, 4);
  float nan = NAN;
  memcpy(o.b + strlen(hdr) + 16, &nan, 4);
  expect_fail(o.b, o.n, "x.ply: vertex 1 has a non-finite coordinate");
}

static void test_meshio(void **state) {
  (void)state;
  hfc_mesh *m = random_mesh(50, 20, 9), *r;
  const char *path = hfc_test_path("dispatch.PLY"), *obj = hfc_test_path("dispatch.obj");
  hfc_mesh_write_opts o = hfc_mesh_write_opts_default();
  o.ply_ascii = 1;
  HFC_ASSERT_OK(hfc_mesh_write(path, m, &o));
  size_t n;
  uint8_t *text = hfc_test_read_file(path, &n);
  assert_non_null(strstr((char *)text, "format ascii 1.0"));
  free(text);
  HFC_ASSERT_OK(hfc_mesh_read(path, &r));
  check_same(m, r, 1e-6);
  hfc_mesh_free(r);
  HFC_ASSERT_OK(hfc_mesh_write(obj, m, NULL));
  HFC_ASSERT_OK(hfc_mesh_read(obj, &r));
  assert_int_equal(r->n_vertices, 50);
  assert_floats(m->positions, r->positions, 150, 1e-6);
  hfc_mesh_free(r);
  assert_int_equal(hfc_mesh_format_from_path("a.b/c.Obj"), HFC_MESH_FORMAT_OBJ);
  assert_int_equal(hfc_mesh_format_from_path("a.ply/c"), HFC_MESH_FORMAT_UNKNOWN);
  HFC_ASSERT_FAILS_WITH(hfc_mesh_read("scan.stl", &r), "scan.stl: unknown mesh format");
  HFC_ASSERT_FAILS_WITH(hfc_mesh_write(hfc_test_path("x.glb"), m, NULL), "unknown mesh format");
  HFC_ASSERT_FAILS_WITH(hfc_mesh_read(hfc_test_path("missing.ply"), &r),
                        "missing.ply: no such file");

  /* A failed write (invalid mesh) leaves the existing file untouched and no temp file. */
  HFC_ASSERT_OK(hfc_mesh_write(path, m, NULL));
  uint8_t *before = hfc_test_read_file(path, &n);
  m->positions[7] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_mesh_write(path, m, NULL), "dispatch.PLY: vertex 2 has a non-finite");
  HFC_ASSERT_FAILS_WITH(hfc_mesh_write(obj, m, NULL), "dispatch.obj: vertex 2 has a non-finite");
  size_t n2;
  uint8_t *after = hfc_test_read_file(path, &n2);
  assert_int_equal(n2, n);
  assert_memory_equal(before, after, n);
  free(before);
  free(after);
  char cmd[4200];
  snprintf(cmd, sizeof cmd, "ls -a %s | grep -c tmp- > /dev/null", hfc_test_tmpdir());
  assert_int_not_equal(system(cmd), 0); /* grep found nothing */
  hfc_mesh_free(m);
}

static void test_speed(void **state) {
  (void)state;
  /* 250,000 points with normals and colours: binary write + read, ascii write + read, with the
   * times printed for information only (tests assert no time bounds). */
  size_t nv = 250000;
  hfc_mesh *m;
  HFC_ASSERT_OK(hfc_mesh_create(nv, 0, 0, HFC_MESH_NORMALS | HFC_MESH_COLORS, &m));
  hfc_test_rng rng = {3};
  for (size_t i = 0; i < 3 * nv; i++) {
    m->positions[i] = (float)(hfc_test_rng_uniform(&rng) * 4 - 2);
    m->normals[i] = (float)(hfc_test_rng_uniform(&rng) * 2 - 1);
  }
  for (size_t i = 0; i < 4 * nv; i++) m->colors[i] = (uint8_t)i;
  m->has_alpha = 1;
  const char *bin = hfc_test_path("speed.ply"), *asc = hfc_test_path("speed_ascii.ply");
  struct timespec a, b, c, d, e;
  clock_gettime(CLOCK_MONOTONIC, &a);
  HFC_ASSERT_OK(hfc_ply_write(bin, m, HFC_PLY_BINARY_LE));
  clock_gettime(CLOCK_MONOTONIC, &b);
  hfc_mesh *r;
  HFC_ASSERT_OK(hfc_ply_read(bin, &r));
  clock_gettime(CLOCK_MONOTONIC, &c);
  assert_memory_equal(r->positions, m->positions, 12 * nv);
  assert_memory_equal(r->normals, m->normals, 12 * nv);
  hfc_mesh_free(r);
  HFC_ASSERT_OK(hfc_ply_write(asc, m, HFC_PLY_ASCII));
  clock_gettime(CLOCK_MONOTONIC, &d);
  HFC_ASSERT_OK(hfc_ply_read(asc, &r));
  clock_gettime(CLOCK_MONOTONIC, &e);
  assert_floats(m->positions, r->positions, 3 * nv, 1e-6);
  assert_memory_equal(r->colors, m->colors, 4 * nv);
  hfc_mesh_free(r);
#define SEC(x, y) ((double)(y.tv_sec - x.tv_sec) + 1e-9 * (double)(y.tv_nsec - x.tv_nsec))
  print_message("250k points: binary write %.3f s, read %.3f s; ascii write %.3f s, read %.3f s\n",
                SEC(a, b), SEC(b, c), SEC(c, d), SEC(d, e));
  unlink(bin);
  unlink(asc);
  hfc_mesh_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_round_trip),     cmocka_unit_test(test_big_endian),
      cmocka_unit_test(test_ascii_values),   cmocka_unit_test(test_hostile_ascii),
      cmocka_unit_test(test_hostile_counts), cmocka_unit_test(test_meshio),
      cmocka_unit_test(test_speed),          cmocka_unit_test(test_float_max_round_trip),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
