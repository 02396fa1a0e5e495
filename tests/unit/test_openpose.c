/* Unit tests of io/hfc_openpose: exact round trips, people and parts, joint names, cleaning,
 * and a hostile file for every validation rule. */
#include "hfc_test.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/hfc_error.h"
#include "io/hfc_openpose.h"

/* Appends "[v0,v1,...]" of n values: x = base + k, y = base + k / 2, confidence conf. */
static void put_array(char *buf, size_t cap, int n, double base, const char *conf) {
  size_t len = strlen(buf);
  len += (size_t)snprintf(buf + len, cap - len, "[");
  for (int i = 0; i < n; i++) {
    int k = i / 3;
    if (i % 3 == 0)
      len += (size_t)snprintf(buf + len, cap - len, "%s%g", i ? "," : "", base + k);
    else if (i % 3 == 1)
      len += (size_t)snprintf(buf + len, cap - len, ",%g", base + k / 2.0);
    else
      len += (size_t)snprintf(buf + len, cap - len, ",%s", conf);
  }
  snprintf(buf + len, cap - len, "]");
}

/* One person with a pose of n_pose values (and the other parts empty) inside a frame. */
static const char *frame_with_pose(int n_pose, const char *conf) {
  static char buf[8192];
  snprintf(buf, sizeof buf,
           "{\"version\":1.3,\"people\":[{\"person_id\":[-1],\"pose_keypoints_2d\":");
  put_array(buf, sizeof buf, n_pose, 100, conf);
  strcat(buf,
         ",\"face_keypoints_2d\":[],\"hand_left_keypoints_2d\":[],"
         "\"hand_right_keypoints_2d\":[],\"pose_keypoints_3d\":[]}]}");
  return buf;
}

static int parse_str(const char *s, hfc_openpose_frame **f) {
  return hfc_openpose_parse(s, strlen(s), "000012_keypoints.json", f);
}

static int same_bits(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

static float random_finite_float(hfc_test_rng *r) {
  for (;;) {
    uint32_t bits = (uint32_t)(hfc_test_rng_next(r) >> 32);
    float f;
    memcpy(&f, &bits, sizeof f);
    if (isfinite(f)) return f;
  }
}

static void fill_part(hfc_openpose_keypoint *kp, int n, hfc_test_rng *r) {
  for (int k = 0; k < n; k++) {
    kp[k].x = random_finite_float(r);
    kp[k].y = (float)(hfc_test_rng_uniform(r) * 4000.0 - 1000.0);
    /* Random bits in [0, 1]: uniform double -> float keeps full mantissas. */
    kp[k].confidence = (float)hfc_test_rng_uniform(r);
  }
}

static void assert_frames_equal(const hfc_openpose_frame *a, const hfc_openpose_frame *b) {
  assert_int_equal(a->n_people, b->n_people);
  for (int i = 0; i < a->n_people; i++) {
    const hfc_openpose_person *p = &a->people[i], *q = &b->people[i];
    assert_int_equal(p->person_id, q->person_id);
    assert_int_equal(p->n_pose_points, q->n_pose_points);
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
      assert_int_equal(p->present[part], q->present[part]);
    /* Bit-exact, including -0 and subnormals. */
    assert_memory_equal(p->pose, q->pose, sizeof p->pose);
    assert_memory_equal(p->face, q->face, sizeof p->face);
    assert_memory_equal(p->hand_left, q->hand_left, sizeof p->hand_left);
    assert_memory_equal(p->hand_right, q->hand_right, sizeof p->hand_right);
  }
}

static void test_round_trip_exact(void **state) {
  (void)state;
  hfc_test_rng rng = {0x5eed0f0e5ULL};
  long n_values = 0;
  /* 60 frames x 4 people x 137 keypoints x 3 = 98,640 floats, x over all finite bit patterns. */
  for (int frame = 0; frame < 60; frame++) {
    hfc_openpose_frame *f, *g;
    HFC_ASSERT_OK(hfc_openpose_frame_create(4, &f));
    for (int i = 0; i < 4; i++) {
      hfc_openpose_person *p = &f->people[i];
      p->person_id = i == 2 ? 17 : -1;
      p->n_pose_points = frame % 2 ? HFC_OPENPOSE_COCO_POINTS : HFC_OPENPOSE_BODY25_POINTS;
      for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++) p->present[part] = 1;
      fill_part(p->pose, p->n_pose_points, &rng);
      fill_part(p->face, HFC_OPENPOSE_FACE_POINTS, &rng);
      fill_part(p->hand_left, HFC_OPENPOSE_HAND_POINTS, &rng);
      fill_part(p->hand_right, HFC_OPENPOSE_HAND_POINTS, &rng);
      n_values += 3 * (p->n_pose_points + 70 + 42);
    }
    f->people[0].pose[0] = (hfc_openpose_keypoint){-0.0f, FLT_MAX, 1.0f};
    f->people[0].pose[1] = (hfc_openpose_keypoint){-FLT_MAX, FLT_MIN / 8, 0.0f};
    char *text;
    size_t n;
    HFC_ASSERT_OK(hfc_openpose_format(f, "rt.json", &text, &n));
    assert_int_equal(strlen(text), n);
    HFC_ASSERT_OK(hfc_openpose_parse(text, n, "rt.json", &g));
    assert_frames_equal(f, g);
    assert_true(same_bits(g->people[0].pose[0].x, -0.0f));
    /* Formatting what was read gives the same bytes (a fixed point). */
    char *text2;
    size_t n2;
    HFC_ASSERT_OK(hfc_openpose_format(g, "rt.json", &text2, &n2));
    assert_int_equal(n, n2);
    assert_memory_equal(text, text2, n);
    free(text);
    free(text2);
    hfc_openpose_frame_free(f);
    hfc_openpose_frame_free(g);
  }
  assert_true(n_values > 95000);

  /* Through a file, and the shortest round-trip text of simple numbers. */
  hfc_openpose_frame *f, *g;
  HFC_ASSERT_OK(hfc_openpose_frame_create(1, &f));
  f->people[0].present[HFC_OPENPOSE_HAND_LEFT] = 1;
  f->people[0].hand_left[0] = (hfc_openpose_keypoint){1000.0f, 1234.56f, 0.5f};
  f->people[0].hand_left[1] = (hfc_openpose_keypoint){0.1f, 1e-5f, 0.0f};
  const char *path = hfc_test_path("000000_keypoints.json");
  HFC_ASSERT_OK(hfc_openpose_write(path, f));
  size_t len;
  char *text = (char *)hfc_test_read_file(path, &len);
  assert_non_null(text);
  const char *want =
      "{\"version\":1.3,\"people\":[{\"person_id\":[-1],\"pose_keypoints_2d\":[],"
      "\"face_keypoints_2d\":[],\"hand_left_keypoints_2d\":[1000,1234.56,0.5,0.1,"
      "1e-05,0,0,0,0";
  assert_memory_equal(text, want, strlen(want));
  const char *tail =
      "],\"hand_right_keypoints_2d\":[],\"pose_keypoints_3d\":[],"
      "\"face_keypoints_3d\":[],\"hand_left_keypoints_3d\":[],"
      "\"hand_right_keypoints_3d\":[]}]}\n";
  assert_string_equal(text + len - strlen(tail), tail);
  free(text);
  HFC_ASSERT_OK(hfc_openpose_read(path, &g));
  assert_frames_equal(f, g);
  hfc_openpose_frame_free(f);
  hfc_openpose_frame_free(g);

  /* No people at all. */
  HFC_ASSERT_OK(hfc_openpose_frame_create(0, &f));
  size_t n;
  HFC_ASSERT_OK(hfc_openpose_format(f, "e.json", &text, &n));
  assert_string_equal(text, "{\"version\":1.3,\"people\":[]}\n");
  free(text);
  hfc_openpose_frame_free(f);
}

static void test_people_and_parts(void **state) {
  (void)state;
  /* Three people as OpenPose lays them out; the second with a face, the third with only hands,
   * the first with the pre-1.2 key names and a plain integer id. */
  static char buf[16384];
  snprintf(buf, sizeof buf,
           "\xEF\xBB\xBF{ \"version\": 1.2, \"part_candidates\": [],\n \"people\": [\n"
           "{\"person_id\": 4, \"pose_keypoints\": ");
  put_array(buf, sizeof buf, 54, 10, "0.25");
  strcat(buf, ", \"face_keypoints\": []},\n{\"person_id\":[7],\"pose_keypoints_2d\":");
  put_array(buf, sizeof buf, 54, 200, "0.75");
  strcat(buf, ",\"face_keypoints_2d\":");
  put_array(buf, sizeof buf, 210, 300, "0.5");
  strcat(buf,
         ",\"hand_left_keypoints_2d\":[],\"extra\":{\"a\":[1,2]}},\n{\"person_id\":[],"
         "\"hand_left_keypoints_2d\":");
  put_array(buf, sizeof buf, 63, 400, "1.0000005");
  strcat(buf, ",\"hand_right_keypoints_2d\":");
  put_array(buf, sizeof buf, 63, 500, "0");
  strcat(buf, ",\"pose_keypoints_3d\":[],\"face_keypoints_3d\":[]}]}\n\n");

  hfc_openpose_frame *f;
  HFC_ASSERT_OK(parse_str(buf, &f));
  assert_int_equal(f->n_people, 3);
  const hfc_openpose_person *a = &f->people[0], *b = &f->people[1], *c = &f->people[2];
  assert_int_equal(a->person_id, 4);
  assert_int_equal(b->person_id, 7);
  assert_int_equal(c->person_id, -1);
  assert_int_equal(a->n_pose_points, 18);
  assert_int_equal(b->n_pose_points, 18);
  assert_int_equal(c->n_pose_points, 0);
  int want_present[3][4] = {{1, 0, 0, 0}, {1, 1, 0, 0}, {0, 0, 1, 1}};
  for (int i = 0; i < 3; i++)
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
      assert_int_equal(f->people[i].present[part], want_present[i][part]);
  HFC_ASSERT_NEAR(a->pose[17].x, 27.0, 0);
  HFC_ASSERT_NEAR(a->pose[17].y, 18.5, 0);
  HFC_ASSERT_NEAR(a->pose[17].confidence, 0.25, 0);
  HFC_ASSERT_NEAR(a->pose[18].confidence, 0.0, 0); /* beyond COCO's 18 points */
  HFC_ASSERT_NEAR(b->face[69].x, 369.0, 0);
  HFC_ASSERT_NEAR(b->face[69].y, 334.5, 0);
  HFC_ASSERT_NEAR(b->face[69].confidence, 0.5, 0);
  HFC_ASSERT_NEAR(c->hand_left[20].x, 420.0, 0);
  /* 1 + 5e-7 is float noise: stored as exactly 1. */
  HFC_ASSERT_NEAR(c->hand_left[20].confidence, 1.0, 0);
  HFC_ASSERT_NEAR(c->hand_right[3].y, 501.5, 0);
  /* Absent parts have zero confidences everywhere. */
  for (int k = 0; k < HFC_OPENPOSE_FACE_POINTS; k++) HFC_ASSERT_NEAR(a->face[k].confidence, 0, 0);
  for (int k = 0; k < HFC_OPENPOSE_BODY25_POINTS; k++) HFC_ASSERT_NEAR(c->pose[k].confidence, 0, 0);
  hfc_openpose_frame_free(f);

  /* A minimal frame: missing arrays are absent parts; no people is fine. */
  HFC_ASSERT_OK(parse_str("{\"people\":[{}]}", &f));
  assert_int_equal(f->n_people, 1);
  assert_int_equal(f->people[0].person_id, -1);
  for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
    assert_int_equal(f->people[0].present[part], 0);
  hfc_openpose_frame_free(f);
  HFC_ASSERT_OK(parse_str("{\"version\":1.3,\"people\":[]}", &f));
  assert_int_equal(f->n_people, 0);
  hfc_openpose_frame_free(f);
  /* BODY_25 with the values of the helper. */
  HFC_ASSERT_OK(parse_str(frame_with_pose(75, "0.9"), &f));
  assert_int_equal(f->people[0].n_pose_points, 25);
  HFC_ASSERT_NEAR(f->people[0].pose[24].x, 124.0, 0);
  HFC_ASSERT_NEAR(f->people[0].pose[24].confidence, 0.9, 1e-7);
  hfc_openpose_frame_free(f);
}

static void expect_reject(const char *json, const char *needle) {
  hfc_openpose_frame *f = (hfc_openpose_frame *)1;
  hfc_error_clear();
  HFC_ASSERT_FAILS_WITH(parse_str(json, &f), needle);
  assert_null(f);
  /* Every message names the file. */
  assert_non_null(strstr(hfc_error_message(), "000012_keypoints.json: "));
}

static void test_hostile_json(void **state) {
  (void)state;
  hfc_openpose_frame *f;
  /* The exact message of the most common corruption. */
  HFC_ASSERT_FAILS_WITH(parse_str(frame_with_pose(74, "0.5"), &f), NULL);
  assert_string_equal(
      hfc_error_message(),
      "000012_keypoints.json: people[0].pose_keypoints_2d has 74 values, expected 75 "
      "(BODY_25: 25 x 3) or 54 (COCO: 18 x 3)");
  assert_int_equal(hfc_error_code(), HFC_EFORMAT);

  expect_reject("", "empty file");
  expect_reject(" \n\t", "empty file");
  expect_reject("hello", "not valid JSON (syntax error at line 1, column 1)");
  expect_reject("{\"people\":[1,,2]}", "not valid JSON (syntax error at line 1, column 14)");
  expect_reject("{\"people\":\n[{\"pose_keypoints_2d\":[1,2",
                "truncated JSON (ends inside a value at line 2");
  expect_reject("{\"peo", "truncated JSON");
  expect_reject("{\"people\":[]} x", "unexpected data after the JSON value at line 1, column 15");
  static const char nul[] = "{\"people\":[]}\0{}";
  hfc_error_clear();
  HFC_ASSERT_FAILS_WITH(hfc_openpose_parse(nul, sizeof nul - 1, "n.json", &f),
                        "n.json: unexpected data");
  expect_reject("[1,2]", "the top level is a JSON array, not an object");
  expect_reject("{\"version\":1.3}", "no \"people\" array");
  expect_reject("{\"version\":\"1.3\",\"people\":[]}", "version is not a number (string)");
  expect_reject("{\"people\":{}}", "people is not an array (object)");
  expect_reject("{\"people\":[],\"people\":[]}", "\"people\" appears twice");
  expect_reject("{\"people\":[1]}", "people[0] is not an object (number)");
  expect_reject("{\"people\":[{},[]]}", "people[1] is not an object (array)");
  expect_reject("{\"people\":[{\"pose_keypoints_2d\":5}]}",
                "people[0].pose_keypoints_2d is not an array (number)");
  expect_reject("{\"people\":[{\"face_keypoints_2d\":null}]}",
                "people[0].face_keypoints_2d is not an array (null)");
  expect_reject("{\"people\":[{\"hand_left_keypoints_2d\":[],\"hand_left_keypoints_2d\":[]}]}",
                "people[0] has \"hand_left_keypoints_2d\" twice");
  expect_reject("{\"people\":[{\"pose_keypoints_2d\":[],\"pose_keypoints\":[]}]}",
                "people[0] has both \"pose_keypoints_2d\" and \"pose_keypoints\"");
  expect_reject("{\"people\":[{\"pose_keypoints_3d\":[1,2,3,0.5]}]}",
                "people[0].pose_keypoints_3d is not empty: 3-D keypoints are not supported");
  expect_reject("{\"people\":[{\"person_id\":1.5}]}",
                "people[0].person_id: 1.5 is not a 32-bit integer");
  expect_reject("{\"people\":[{\"person_id\":[1e10]}]}", "is not a 32-bit integer");
  expect_reject("{\"people\":[{\"person_id\":[1,2]}]}",
                "people[0].person_id has 2 values, expected 1");
  expect_reject("{\"people\":[{\"person_id\":\"a\"}]}", "person_id is not an integer (string)");

  /* Lengths: not a multiple of 3, wrong counts per part. */
  expect_reject(frame_with_pose(76, "0.5"), "has 76 values, expected 75");
  expect_reject(frame_with_pose(72, "0.5"), "has 72 values, expected 75");
  expect_reject(frame_with_pose(3, "0.5"), "has 3 values");
  static char buf[8192];
  snprintf(buf, sizeof buf, "{\"people\":[{\"face_keypoints_2d\":");
  put_array(buf, sizeof buf, 209, 0, "0.5");
  strcat(buf, "}]}");
  expect_reject(buf, "people[0].face_keypoints_2d has 209 values, expected 210 (70 x 3)");
  snprintf(buf, sizeof buf, "{\"people\":[{},{\"hand_right_keypoints_2d\":");
  put_array(buf, sizeof buf, 66, 0, "0.5");
  strcat(buf, "}]}");
  expect_reject(buf, "people[1].hand_right_keypoints_2d has 66 values, expected 63 (21 x 3)");

  /* Values: non-numbers, inf from 1e999, beyond float, confidence range. */
  snprintf(buf, sizeof buf, "%s", frame_with_pose(75, "0.5"));
  char *p = strstr(buf, "[100,") + 1;
  memcpy(p, "\"x\"", 3);
  expect_reject(buf, "people[0].pose_keypoints_2d[0] is not a number (string)");
  /* JSON has no NaN: the bare token is a syntax error, the string is not a number. */
  expect_reject("{\"people\":[{\"pose_keypoints_2d\":[NaN]}]}", "not valid JSON");

  const char *bad_values[][2] = {
      {"1e999", "people[0].pose_keypoints_2d[4]: not a finite number"},
      {"-1e999", "people[0].pose_keypoints_2d[4]: not a finite number"},
      {"1e300", "people[0].pose_keypoints_2d[4]: 1e+300 is out of the float range"},
      {"3.4028236e38", "is out of the float range"},
      {"true", "people[0].pose_keypoints_2d[4] is not a number (boolean)"},
      {"\"nan\"", "people[0].pose_keypoints_2d[4] is not a number (string)"},
      {"\"1.5\"", "people[0].pose_keypoints_2d[4] is not a number (string)"},
      {"null", "people[0].pose_keypoints_2d[4] is not a number (null)"},
      {"[1]", "people[0].pose_keypoints_2d[4] is not a number (array)"},
  };
  for (size_t i = 0; i < sizeof bad_values / sizeof bad_values[0]; i++) {
    /* Replace value 4 (keypoint 1's y, "100.5") by the bad token. */
    snprintf(buf, sizeof buf, "{\"people\":[{\"pose_keypoints_2d\":[100,100,0.5,101,%s,0.5",
             bad_values[i][0]);
    size_t len = strlen(buf);
    for (int k = 2; k < 25; k++) len += (size_t)snprintf(buf + len, sizeof buf - len, ",1,1,0.5");
    snprintf(buf + len, sizeof buf - len, "]}]}");
    expect_reject(buf, bad_values[i][1]);
  }
  /* FLT_MAX as written ("3.40282347e+38") is above FLT_MAX as a double but rounds to it. */
  snprintf(buf, sizeof buf,
           "{\"people\":[{\"hand_left_keypoints_2d\":[3.40282347e+38,-3.40282347e+38,1");
  for (int k = 1; k < 21; k++) strcat(buf, ",0,0,0");
  strcat(buf, "]}]}");
  HFC_ASSERT_OK(parse_str(buf, &f));
  HFC_ASSERT_NEAR(f->people[0].hand_left[0].x, FLT_MAX, 0);
  HFC_ASSERT_NEAR(f->people[0].hand_left[0].y, -FLT_MAX, 0);
  hfc_openpose_frame_free(f);

  expect_reject(frame_with_pose(75, "-0.5"),
                "people[0].pose_keypoints_2d[2]: confidence -0.5 is negative (keypoint 0, Nose)");
  expect_reject(frame_with_pose(75, "1.5"),
                "people[0].pose_keypoints_2d[2]: confidence 1.5 is above 1 (keypoint 0, Nose)");
  expect_reject(frame_with_pose(75, "1.00001"), "confidence 1.00001 is above 1");
  snprintf(buf, sizeof buf, "{\"people\":[{\"hand_right_keypoints_2d\":");
  put_array(buf, sizeof buf, 63, 0, "2");
  strcat(buf, "}]}");
  expect_reject(
      buf, "people[0].hand_right_keypoints_2d[2]: confidence 2 is above 1 (keypoint 0, Wrist)");

  /* Mixed body models in one frame. */
  snprintf(buf, sizeof buf, "{\"people\":[{\"pose_keypoints_2d\":");
  put_array(buf, sizeof buf, 75, 0, "0.5");
  strcat(buf, "},{},{\"pose_keypoints_2d\":");
  put_array(buf, sizeof buf, 54, 0, "0.5");
  strcat(buf, "}]}");
  expect_reject(buf,
                "people[2].pose_keypoints_2d has 18 points (COCO) but people[0] has 25 (BODY_25)");
  assert_int_equal(hfc_error_code(), HFC_EMISMATCH);

  /* Too many people; nesting deeper than cJSON's limit is a syntax error, not a stack overflow. */
  size_t cap = 8 * 1024;
  char *big = malloc(cap);
  strcpy(big, "{\"people\":[{}");
  for (int i = 1; i < 1001; i++) strcat(big, ",{}");
  strcat(big, "]}");
  expect_reject(big, "1001 people, more than the limit of 1000");
  free(big);
  big = malloc(6001);
  memset(big, '[', 3000);
  memset(big + 3000, ']', 3000);
  big[6000] = '\0';
  expect_reject(big, "not valid JSON");
  free(big);
}

static void test_files(void **state) {
  (void)state;
  hfc_openpose_frame *f;
  const char *missing = hfc_test_path("no_such_keypoints.json");
  HFC_ASSERT_FAILS_WITH(hfc_openpose_read(missing, &f), "no_such_keypoints.json: no such file");
  assert_int_equal(hfc_error_code(), HFC_ENOENT);
  HFC_ASSERT_FAILS_WITH(hfc_openpose_read(hfc_test_tmpdir(), &f), "is a folder, not a file");
  /* A sparse 17 MiB file is refused from its size, before any reading. */
  const char *huge = hfc_test_path("huge_keypoints.json");
  hfc_test_write_sparse(huge, 17LL << 20);
  HFC_ASSERT_FAILS_WITH(hfc_openpose_read(huge, &f),
                        "huge_keypoints.json: 17825792 bytes, more than the 16 MiB limit");
  assert_int_equal(hfc_error_code(), HFC_ERANGE);
  const char *trunc = hfc_test_path("trunc_keypoints.json");
  const char *cut = "{\"people\":[{\"pose_keypoints_2d\":[1,";
  hfc_test_write_file(trunc, cut, strlen(cut));
  HFC_ASSERT_FAILS_WITH(hfc_openpose_read(trunc, &f), "trunc_keypoints.json: truncated JSON");
  assert_null(f);

  /* A failed write leaves the old file; a write into a missing folder names the output. */
  const char *out = hfc_test_path("keep_keypoints.json");
  hfc_test_write_file(out, "old", 3);
  HFC_ASSERT_OK(hfc_openpose_frame_create(1, &f));
  f->people[0].present[HFC_OPENPOSE_POSE] = 1;
  f->people[0].n_pose_points = 25;
  f->people[0].pose[3].confidence = NAN;
  HFC_ASSERT_FAILS_WITH(
      hfc_openpose_write(out, f),
      "keep_keypoints.json: people[0].pose_keypoints_2d[11]: not a finite number");
  f->people[0].pose[3].confidence = 1.25f;
  HFC_ASSERT_FAILS_WITH(hfc_openpose_write(out, f),
                        "confidence 1.25 is above 1 (keypoint 3, RElbow)");
  f->people[0].pose[3].confidence = 0.5f;
  f->people[0].pose[4].y = INFINITY;
  HFC_ASSERT_FAILS_WITH(hfc_openpose_write(out, f),
                        "people[0].pose_keypoints_2d[13]: not a finite number");
  f->people[0].pose[4].y = 0;
  f->people[0].n_pose_points = 20;
  HFC_ASSERT_FAILS_WITH(hfc_openpose_write(out, f), "people[0]: 20 pose points, expected 25 or 18");
  size_t n;
  uint8_t *b = hfc_test_read_file(out, &n);
  assert_int_equal(n, 3);
  assert_memory_equal(b, "old", 3);
  free(b);
  f->people[0].n_pose_points = 25;
  char bad[4200];
  snprintf(bad, sizeof bad, "%s/no/dir/x.json", hfc_test_tmpdir());
  HFC_ASSERT_FAILS_WITH(hfc_openpose_write(bad, f), "no/dir/x.json: cannot create output");
  HFC_ASSERT_OK(hfc_openpose_write(out, f));
  hfc_openpose_frame_free(f);
  HFC_ASSERT_OK(hfc_openpose_read(out, &f));
  HFC_ASSERT_NEAR(f->people[0].pose[3].confidence, 0.5, 0);
  hfc_openpose_frame_free(f);
  HFC_ASSERT_FAILS_WITH(hfc_openpose_frame_create(1001, &f), "1001 people is not in [0, 1000]");
}

static void test_joint_names(void **state) {
  (void)state;
  assert_string_equal(hfc_openpose_body25_name(0), "Nose");
  assert_string_equal(hfc_openpose_body25_name(1), "Neck");
  assert_string_equal(hfc_openpose_body25_name(8), "MidHip");
  assert_string_equal(hfc_openpose_body25_name(14), "LAnkle");
  assert_string_equal(hfc_openpose_body25_name(19), "LBigToe");
  assert_string_equal(hfc_openpose_body25_name(24), "RHeel");
  assert_null(hfc_openpose_body25_name(25));
  assert_null(hfc_openpose_body25_name(-1));
  assert_string_equal(hfc_openpose_coco_name(8), "RHip");
  assert_string_equal(hfc_openpose_coco_name(17), "LEar");
  assert_null(hfc_openpose_coco_name(18));
  assert_string_equal(hfc_openpose_pose_name(18, 8), "RHip");
  assert_string_equal(hfc_openpose_pose_name(25, 8), "MidHip");
  assert_null(hfc_openpose_pose_name(15, 0));
  /* COCO is BODY_25 without MidHip and the feet. */
  for (int k = 0; k < 18; k++)
    assert_string_equal(hfc_openpose_coco_name(k), hfc_openpose_body25_name(k < 8 ? k : k + 1));
  assert_string_equal(hfc_openpose_hand_name(0), "Wrist");
  assert_string_equal(hfc_openpose_hand_name(4), "Thumb4");
  assert_string_equal(hfc_openpose_hand_name(5), "Index1");
  assert_string_equal(hfc_openpose_hand_name(20), "Pinky4");
  assert_null(hfc_openpose_hand_name(21));
  const struct {
    int idx;
    const char *name;
  } face[] = {{0, "Jaw0"},         {16, "Jaw16"},       {17, "RBrow0"},      {21, "RBrow4"},
              {22, "LBrow0"},      {26, "LBrow4"},      {27, "NoseBridge0"}, {30, "NoseBridge3"},
              {31, "NoseBase0"},   {35, "NoseBase4"},   {36, "REye0"},       {41, "REye5"},
              {42, "LEye0"},       {47, "LEye5"},       {48, "MouthOuter0"}, {59, "MouthOuter11"},
              {60, "MouthInner0"}, {67, "MouthInner7"}, {68, "RPupil"},      {69, "LPupil"}};
  for (size_t i = 0; i < sizeof face / sizeof face[0]; i++)
    assert_string_equal(hfc_openpose_face_name(face[i].idx), face[i].name);
  assert_null(hfc_openpose_face_name(70));
  /* Names within a table are unique. */
  for (int a = 0; a < 70; a++)
    for (int b = a + 1; b < 70; b++)
      assert_string_not_equal(hfc_openpose_face_name(a), hfc_openpose_face_name(b));
  for (int a = 0; a < 25; a++)
    for (int b = a + 1; b < 25; b++)
      assert_string_not_equal(hfc_openpose_body25_name(a), hfc_openpose_body25_name(b));
  assert_string_equal(hfc_openpose_part_key(HFC_OPENPOSE_HAND_RIGHT), "hand_right_keypoints_2d");
  assert_null(hfc_openpose_part_key(HFC_OPENPOSE_N_PARTS));
}

static void test_cleaning(void **state) {
  (void)state;
  hfc_openpose_frame *f;
  HFC_ASSERT_OK(hfc_openpose_frame_create(4, &f));
  /* Pose scores: 25 x 0.2 = 5, 25 x 0.8 = 20, 25 x 0.2 = 5 (tie with 0), none (0). */
  const float conf[4] = {0.2f, 0.8f, 0.2f, 0};
  for (int i = 0; i < 3; i++) {
    hfc_openpose_person *p = &f->people[i];
    p->person_id = 10 + i;
    p->present[HFC_OPENPOSE_POSE] = 1;
    p->n_pose_points = 25;
    for (int k = 0; k < 25; k++) p->pose[k] = (hfc_openpose_keypoint){(float)k, (float)i, conf[i]};
  }
  f->people[3].person_id = 13;
  f->people[3].present[HFC_OPENPOSE_HAND_LEFT] = 1;
  for (int k = 0; k < 21; k++)
    f->people[3].hand_left[k] = (hfc_openpose_keypoint){1, 2, k < 5 ? 0.1f : 0.9f};
  f->people[3].hand_left[0] = (hfc_openpose_keypoint){0, 0, 0}; /* already "not detected" */
  HFC_ASSERT_NEAR(hfc_openpose_person_score(&f->people[1]), 20.0, 1e-5);
  HFC_ASSERT_NEAR(hfc_openpose_person_score(&f->people[3]), 0.0, 0);

  HFC_ASSERT_FAILS_WITH(hfc_openpose_keep_top(f, -1), "cannot keep -1 people");
  assert_int_equal(hfc_openpose_keep_top(f, 4), 0);
  assert_int_equal(f->n_people, 4);
  /* Keep 2: the 20 and the first of the tied 5s, in file order. */
  assert_int_equal(hfc_openpose_keep_top(f, 2), 2);
  assert_int_equal(f->n_people, 2);
  assert_int_equal(f->people[0].person_id, 10);
  assert_int_equal(f->people[1].person_id, 11);
  HFC_ASSERT_NEAR(f->people[1].pose[24].x, 24.0, 0);

  /* 25 points of person 10 are below 0.5; person 11's are not. */
  assert_int_equal(hfc_openpose_zero_below(f, 0.5f), 25);
  HFC_ASSERT_NEAR(f->people[0].pose[7].x, 0, 0);
  HFC_ASSERT_NEAR(f->people[0].pose[7].confidence, 0, 0);
  assert_int_equal(f->people[0].present[HFC_OPENPOSE_POSE], 1);
  HFC_ASSERT_NEAR(f->people[1].pose[7].x, 7.0, 0);
  hfc_openpose_frame_free(f);

  HFC_ASSERT_OK(hfc_openpose_frame_create(1, &f));
  f->people[0].present[HFC_OPENPOSE_HAND_LEFT] = 1;
  for (int k = 0; k < 21; k++)
    f->people[0].hand_left[k] = (hfc_openpose_keypoint){1, 2, k < 5 ? 0.1f : 0.9f};
  f->people[0].hand_left[0] = (hfc_openpose_keypoint){0, 0, 0};
  /* Four points go; the one already (0, 0, 0) does not count. */
  assert_int_equal(hfc_openpose_zero_below(f, 0.5f), 4);
  assert_int_equal(hfc_openpose_zero_below(f, 0.5f), 0);
  HFC_ASSERT_NEAR(f->people[0].hand_left[5].x, 1.0, 0);
  hfc_openpose_frame_free(f);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_round_trip_exact), cmocka_unit_test(test_people_and_parts),
      cmocka_unit_test(test_hostile_json),     cmocka_unit_test(test_files),
      cmocka_unit_test(test_joint_names),      cmocka_unit_test(test_cleaning),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
