/* Unit tests of io/hfc_safetensors: bit-exact round trips, the reference writer's exact bytes,
 * its tensor order, and one rejected file per rule. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_safetensors.h"

/* A file image from a header string and data_len bytes 0, 1, 2, ... (no padding added). */
static uint8_t *make_file(const char *header, size_t data_len, size_t *n) {
  size_t hl = strlen(header);
  *n = 8 + hl + data_len;
  uint8_t *b = malloc(*n);
  uint64_t h64 = hl;
  memcpy(b, &h64, 8);
  memcpy(b + 8, header, hl);
  for (size_t i = 0; i < data_len; i++) b[8 + hl + i] = (uint8_t)i;
  return b;
}

static int parse_str(const char *header, size_t data_len, hfc_safetensors_file **f) {
  size_t n;
  uint8_t *b = make_file(header, data_len, &n);
  int rc = hfc_safetensors_parse(b, n, "t.safetensors", f);
  free(b);
  return rc;
}

static void expect_reject(const char *header, size_t data_len, const char *needle) {
  hfc_safetensors_file *f = NULL;
  int rc = parse_str(header, data_len, &f);
  if (rc >= 0) fprintf(stderr, "accepted: %s\n", header);
  assert_int_equal(rc, HFC_EFORMAT);
  assert_null(f);
  if (!strstr(hfc_error_message(), needle) || !strstr(hfc_error_message(), "t.safetensors"))
    fail_msg("message \"%s\" lacks \"%s\"", hfc_error_message(), needle);
}

static void test_reference_bytes(void **state) {
  (void)state;
  /* The reference's own test vectors (safetensors/src/tensor.rs test_serialization etc.). */
  float v[6] = {0, 1, 2, 3, 4, 5};
  hfc_st_entry e = {"attn.0", HFC_ST_F32, 3, {1, 2, 3}, v};
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_safetensors_serialize(&e, 1, NULL, 0, "x", &buf, &n));
  const char *hdr = "{\"attn.0\":{\"dtype\":\"F32\",\"shape\":[1,2,3],\"data_offsets\":[0,24]}}";
  assert_int_equal(n, 8 + 64 + 24);
  assert_int_equal(buf[0], 64);
  for (int i = 1; i < 8; i++) assert_int_equal(buf[i], 0);
  assert_memory_equal(buf + 8, hdr, 64);
  assert_memory_equal(buf + 72, v, 24);
  free(buf);
  /* A shorter name forces 7 spaces of padding (header 72). */
  hfc_st_entry e2 = {"attn0", HFC_ST_F32, 4, {1, 1, 2, 3}, v};
  HFC_ASSERT_OK(hfc_safetensors_serialize(&e2, 1, NULL, 0, "x", &buf, &n));
  const char *hdr2 = "{\"attn0\":{\"dtype\":\"F32\",\"shape\":[1,1,2,3],\"data_offsets\":[0,24]}}       ";
  assert_int_equal(buf[0], 72);
  assert_memory_equal(buf + 8, hdr2, 72);
  free(buf);
  /* Empty, and metadata only. */
  HFC_ASSERT_OK(hfc_safetensors_serialize(NULL, 0, NULL, 0, "x", &buf, &n));
  assert_int_equal(n, 16);
  assert_memory_equal(buf, "\x08\0\0\0\0\0\0\0{}      ", 16);
  free(buf);
  hfc_st_meta m = {"framework", "pt"};
  HFC_ASSERT_OK(hfc_safetensors_serialize(NULL, 0, &m, 1, "x", &buf, &n));
  assert_int_equal(n, 48);
  assert_int_equal(buf[0], 40);
  assert_memory_equal(buf + 8, "{\"__metadata__\":{\"framework\":\"pt\"}}     ", 40);
  free(buf);
}

static void test_round_trip_bit_exact(void **state) {
  (void)state;
  float a[6];
  double b[4] = {M_PI, -1e300, 5e-324, -0.0};
  int64_t c[3] = {INT64_MIN, -1, INT64_MAX};
  uint8_t d[5] = {0, 1, 127, 128, 255};
  uint16_t h[2] = {0x3C00, 0xC000};  /* F16 1, -2 */
  uint16_t bf[2] = {0x3F80, 0x4049}; /* BF16 1, 3.140625 */
  int32_t i32[2] = {-7, 1 << 30};
  float s = 42.5f;
  uint32_t nanbits = 0x7FC12345u; /* payload must survive */
  memcpy(&a[0], &nanbits, 4);
  a[1] = INFINITY;
  a[2] = -0.0f;
  a[3] = 1e-45f;
  a[4] = 3.4e38f;
  a[5] = -1.5f;
  hfc_st_entry es[] = {
      {"layer1.0.conv1.weight", HFC_ST_F32, 2, {2, 3}, a}, {"b.f64", HFC_ST_F64, 1, {4}, b},
      {"c.i64", HFC_ST_I64, 1, {3}, c},   {"d.u8", HFC_ST_U8, 1, {5}, d},
      {"e.f16", HFC_ST_F16, 1, {2}, h},   {"f.bf16", HFC_ST_BF16, 1, {2}, bf},
      {"g.i32", HFC_ST_I32, 2, {1, 2}, i32}, {"scalar", HFC_ST_F32, 0, {0}, &s},
      {"empty", HFC_ST_F32, 2, {0, 3}, NULL},
  };
  size_t ne = sizeof es / sizeof es[0];
  hfc_st_meta meta[] = {{"step", "17"}, {"format", "pt"}, {"note", "quote \" back\\slash \n tab\t é"}};
  const char *path = hfc_test_path("rt.safetensors");
  HFC_ASSERT_OK(hfc_safetensors_write(path, es, ne, meta, 3));
  hfc_safetensors_file *f;
  HFC_ASSERT_OK(hfc_safetensors_read(path, &f));
  assert_int_equal(hfc_safetensors_count(f), ne);
  for (size_t i = 0; i < ne; i++) {
    const hfc_st_entry *r = hfc_safetensors_find(f, es[i].name);
    assert_non_null(r);
    assert_int_equal(r->dtype, es[i].dtype);
    assert_int_equal(r->n_dims, es[i].n_dims);
    for (int k = 0; k < r->n_dims; k++) assert_int_equal(r->shape[k], es[i].shape[k]);
    size_t nb = (size_t)hfc_safetensors_numel(r->shape, r->n_dims) * hfc_safetensors_dtype_size(r->dtype);
    if (nb) assert_memory_equal(r->data, es[i].data, nb);
    assert_int_equal((uintptr_t)r->data % hfc_safetensors_dtype_size(r->dtype), 0);
  }
  assert_null(hfc_safetensors_find(f, "nope"));
  assert_string_equal(hfc_safetensors_meta_get(f, "step"), "17");
  assert_string_equal(hfc_safetensors_meta_get(f, "note"), meta[2].value);
  assert_int_equal(hfc_safetensors_meta_count(f), 3);
  /* Buffer order: dtype alignment descending (I64, F64, I32/F32, BF16, F16, U8), then name. */
  const char *order[] = {"c.i64", "b.f64", "empty", "layer1.0.conv1.weight", "scalar", "g.i32",
                         "f.bf16", "e.f16", "d.u8"};
  for (size_t i = 0; i < ne; i++) assert_string_equal(hfc_safetensors_at(f, i)->name, order[i]);
  /* Writing what we read gives the same bytes. */
  hfc_st_entry back[16];
  for (size_t i = 0; i < ne; i++) back[i] = *hfc_safetensors_at(f, i);
  hfc_st_meta mback[3];
  for (size_t i = 0; i < 3; i++) mback[i] = *hfc_safetensors_meta_at(f, i);
  uint8_t *b1, *b2;
  size_t n1, n2;
  HFC_ASSERT_OK(hfc_safetensors_serialize(es, ne, meta, 3, "a", &b1, &n1));
  HFC_ASSERT_OK(hfc_safetensors_serialize(back, ne, mback, 3, "b", &b2, &n2));
  assert_int_equal(n1, n2);
  assert_memory_equal(b1, b2, n1);
  size_t nf;
  uint8_t *file = hfc_test_read_file(path, &nf);
  assert_int_equal(nf, n1);
  assert_memory_equal(file, b1, n1);
  uint64_t hl;
  memcpy(&hl, file, 8);
  assert_int_equal(hl % 8, 0);
  free(file);
  free(b1);
  free(b2);
  /* Conversions. */
  float fx[4];
  HFC_ASSERT_OK(hfc_safetensors_to_f32(f, "b.f64", (int64_t[]){4}, 1, fx));
  HFC_ASSERT_NEAR(fx[0], 3.14159265f, 1e-6);
  HFC_ASSERT_OK(hfc_safetensors_to_f32(f, "e.f16", NULL, 0, fx));
  HFC_ASSERT_NEAR(fx[0], 1.0, 0);
  HFC_ASSERT_NEAR(fx[1], -2.0, 0);
  HFC_ASSERT_OK(hfc_safetensors_to_f32(f, "f.bf16", NULL, 0, fx));
  HFC_ASSERT_NEAR(fx[1], 3.140625, 0);
  int64_t ix[3];
  HFC_ASSERT_OK(hfc_safetensors_to_i64(f, "c.i64", (int64_t[]){3}, 1, ix));
  assert_true(ix[0] == INT64_MIN && ix[2] == INT64_MAX);
  HFC_ASSERT_OK(hfc_safetensors_to_i64(f, "g.i32", NULL, 0, ix));
  assert_int_equal(ix[0], -7);
  double dx[2];
  HFC_ASSERT_OK(hfc_safetensors_to_f64(f, "d.u8", NULL, 0, (double[5]){0}));
  HFC_ASSERT_OK(hfc_safetensors_to_f64(f, "g.i32", NULL, 0, dx));
  HFC_ASSERT_NEAR(dx[1], 1073741824.0, 0);
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_to_f32(f, "layer1.0.conv1.weight", (int64_t[]){3, 2}, 2, fx),
                        "shape [2, 3], expected [3, 2]");
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_to_f32(f, "zz", NULL, 0, fx), "\"zz\"");
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_to_i64(f, "b.f64", NULL, 0, ix), "not an integer");
  hfc_safetensors_free(f);
}

static void test_write_rejects(void **state) {
  (void)state;
  float v[2] = {1, 2};
  hfc_st_entry dup[2] = {{"a", HFC_ST_F32, 1, {1}, v}, {"a", HFC_ST_F64, 1, {0}, NULL}};
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_serialize(dup, 2, NULL, 0, "o.st", &buf, &n), "appears twice");
  hfc_st_entry neg = {"a", HFC_ST_F32, 1, {-1}, v};
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_serialize(&neg, 1, NULL, 0, "o.st", &buf, &n), "negative");
  hfc_st_entry res = {"__metadata__", HFC_ST_F32, 1, {1}, v};
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_serialize(&res, 1, NULL, 0, "o.st", &buf, &n), "reserved");
  /* A failed write leaves an existing file alone. */
  const char *path = hfc_test_path("keep.safetensors");
  hfc_test_write_file(path, "old", 3);
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_write(path, dup, 2, NULL, 0), "appears twice");
  size_t nk;
  uint8_t *k = hfc_test_read_file(path, &nk);
  assert_int_equal(nk, 3);
  free(k);
}

static void test_reject_corrupt(void **state) {
  (void)state;
  hfc_safetensors_file *f = NULL;
  /* Sanity: a valid hand-written file in non-canonical order parses. */
  HFC_ASSERT_OK(parse_str("{\"b\":{\"dtype\":\"U8\",\"shape\":[2],\"data_offsets\":[4,6]},"
                          "\"a\":{\"shape\":[1],\"data_offsets\":[0,4],\"dtype\":\"F32\"}}",
                          6, &f));
  assert_string_equal(hfc_safetensors_at(f, 0)->name, "a");
  hfc_safetensors_free(f);

  assert_int_equal(hfc_safetensors_parse("\1\0\0", 3, "t.safetensors", &f), HFC_EFORMAT);
  assert_non_null(strstr(hfc_error_message(), "no 8-byte header length"));
  {
    uint8_t b[16] = {200, 0, 0, 0, 0, 0, 0, 0, '{', '}'};
    assert_int_equal(hfc_safetensors_parse(b, sizeof b, "t.safetensors", &f), HFC_EFORMAT);
    assert_non_null(strstr(hfc_error_message(), "beyond the end of the 16-byte file"));
    uint8_t c[16] = {1, 0, 0, 0, 0, 0, 0, 0x80, '{', '}'};
    assert_int_equal(hfc_safetensors_parse(c, sizeof c, "t.safetensors", &f), HFC_EFORMAT);
    assert_non_null(strstr(hfc_error_message(), "limit"));
  }
  expect_reject("[1, 2]  ", 0, "does not start with '{'");
  expect_reject("{\"a\": nope}", 0, "not a JSON object");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}} x", 4, "after its JSON");
  expect_reject("{\"a\":{\"dtype\":\"F33\",\"shape\":[1],\"data_offsets\":[0,4]}}", 4, "unknown dtype \"F33\"");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,4]}}", 4, "need 8 bytes but data_offsets span 4");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[-1],\"data_offsets\":[0,4]}}", 4, "shape[0] is not a non-negative");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1.5],\"data_offsets\":[0,4]}}", 4, "shape[0]");
  expect_reject("{\"a\":{\"dtype\":\"F64\",\"shape\":[4294967296,4294967296,16],\"data_offsets\":[0,8]}}", 8, "overflows");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1e300],\"data_offsets\":[0,8]}}", 8, "below 2^53");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]},"
                "\"b\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[2,6]}}", 6, "overlap");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]},"
                "\"b\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[8,12]}}", 12, "gap after offset 4");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,8]}}", 8, "gap after offset 0");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]}}", 5, "beyond the 5-byte data buffer");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", 9, "cover 4 bytes of the 9-byte");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,0]}}", 4, "end before they begin");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0]}}", 4, "data_offsets\" pair");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]},"
                "\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,8]}}", 8, "\"a\" appears twice");
  expect_reject("{\"__metadata__\":{\"k\":1}}", 0, "not a string");
  expect_reject("{\"__metadata__\":{\"k\":\"a\",\"k\":\"b\"}}", 0, "\"k\" appears twice");
  expect_reject("{\"a\":[1,2]}", 0, "not a JSON object");
  expect_reject("{\"\\u0000x\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", 4, "empty name");
  expect_reject("{\"a\":{\"shape\":[1],\"data_offsets\":[0,4]}}", 4, "no \"dtype\"");
  expect_reject("{\"\xff\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", 4, "UTF-8");
  expect_reject("{\"a\":{\"dtype\":\"F32\",\"shape\":[1,1,1,1,1,1,1,1,1],\"data_offsets\":[0,4]}}", 4, "9 dimensions");

  /* Truncated real file: every prefix is rejected. */
  float v[4] = {1, 2, 3, 4};
  hfc_st_entry e = {"w", HFC_ST_F32, 1, {4}, v};
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_safetensors_serialize(&e, 1, NULL, 0, "x", &buf, &n));
  for (size_t cut = 0; cut < n; cut++) {
    assert_true(hfc_safetensors_parse(buf, cut, "t.safetensors", &f) < 0);
    assert_null(f);
  }
  HFC_ASSERT_OK(hfc_safetensors_parse(buf, n, "t.safetensors", &f));
  hfc_safetensors_free(f);
  const char *path = hfc_test_path("trunc.safetensors");
  hfc_test_write_file(path, buf, n - 3);
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_read(path, &f), "trunc.safetensors: tensor \"w\"");
  free(buf);
  HFC_ASSERT_FAILS_WITH(hfc_safetensors_read(hfc_test_path("missing.safetensors"), &f), "no such file");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_reference_bytes),
      cmocka_unit_test(test_round_trip_bit_exact),
      cmocka_unit_test(test_write_rejects),
      cmocka_unit_test(test_reject_corrupt),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
