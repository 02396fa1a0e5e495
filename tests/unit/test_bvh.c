/* Unit tests of character/hfc_bvh: every real clip parses with the counts its README gives,
 * CRLF and LF give identical results, hostile files are rejected with file:line messages,
 * rotation channel order and the skeleton conversion. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character.h"
#include "core/hfc_error.h"

typedef struct clip {
  const char *rel;
  size_t frames, joints, end_sites, values;
  double frame_time, first0, first1, last_first, last_last;
} clip;

/* Counts from the data READMEs; first / last values read off the files with awk. */
static const clip clips[] = {
    {"cmu_mocap/cmu_02_03_run_jog_iclone_rig.bvh", 86, 101, 41, 306, 0.016667, -0.025170, -0.0,
     -0.025208, 0.0},
    {"cmu_mocap/cmu_05_11_dance_pirouette.bvh", 592, 43, 14, 132, 0.00833333, 15.3137, 84.8855,
     -22.259, 30.2347},
    {"cmu_mocap/cmu_12_03_walk.bvh", 566, 31, 7, 96, 0.0083333, -1.4385, 16.4063, 2.3942, 10.6575},
    {"cmu_mocap/cmu_131_03_start_hop_stop.bvh", 1102, 31, 7, 96, 0.0083333, 5.1723, 16.9371, 2.9281,
     13.7094},
    {"cmu_mocap/cmu_141_16_wave_hello.bvh", 299, 31, 7, 96, 0.008333, 11.053083, 17.285085,
     11.423885, -0.361500},
    {"cmu_mocap/cmu_14_14_jumping_jacks_subset_30fps.bvh", 125, 31, 7, 96, 0.03333, -1.9935,
     17.6817, -1.4856, 1.7153},
    {"cmu_mocap/cmu_16_11_walk_veer_left.bvh", 534, 31, 7, 96, 0.008333, -9.043563, 17.764483,
     14.023700, 6.621100},
    {"animated_drawings_fair1_mocap/fair1_dab.bvh", 339, 27, 7, 84, 0.0333333, -1.2344, -0.5247,
     -3.2595, 0.0},
    {"animated_drawings_fair1_mocap/fair1_jumping.bvh", 654, 27, 7, 84, 0.008342, -2.6667, -46.1459,
     0.8184, 0.0},
    {"animated_drawings_fair1_mocap/fair1_wave_hello.bvh", 839, 27, 7, 84, 0.008342, 0.7273,
     -2.3032, 0.7938, 0.0},
    {"makehuman_poses_cc0/fight01.bvh", 1, 163, 49, 978, 0.041667, 0.0, 0.402974, 0.0, -0.000003},
    {"makehuman_poses_cc0/sit01.bvh", 1, 163, 49, 978, 0.041667, 0.0, 0.517901, 0.0, -0.000001},
    {"makehuman_poses_cc0/standing01.bvh", 1, 163, 49, 891, 0.041667, 0.0, 0.639400, 0.0, 0.000002},
};

static void test_parse_every_clip(void **state) {
  (void)state;
  for (size_t i = 0; i < sizeof clips / sizeof clips[0]; i++) {
    const clip *c = &clips[i];
    hfc_bvh *b;
    HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path(c->rel), NULL, &b));
    assert_int_equal(b->n_frames, c->frames);
    assert_int_equal(b->n_joints, c->joints);
    assert_int_equal(b->n_end_sites, c->end_sites);
    assert_int_equal(b->n_values, c->values);
    assert_int_equal(b->channel_offsets[b->n_joints], c->values);
    HFC_ASSERT_NEAR(b->frame_time, c->frame_time, 1e-12);
    HFC_ASSERT_NEAR(b->values[0], c->first0, 1e-12);
    HFC_ASSERT_NEAR(b->values[1], c->first1, 1e-12);
    size_t last = (b->n_frames - 1) * b->n_values;
    HFC_ASSERT_NEAR(b->values[last], c->last_first, 1e-12);
    HFC_ASSERT_NEAR(b->values[last + b->n_values - 1], c->last_last, 1e-12);
    assert_int_equal(b->parents[0], -1);
    for (size_t j = 1; j < b->n_joints; j++)
      assert_true(b->parents[j] >= 0 && b->parents[j] < (int32_t)j);
    hfc_bvh_free(b);
  }
}

static int bvh_equal(const hfc_bvh *a, const hfc_bvh *b) {
  if (a->n_joints != b->n_joints || a->n_frames != b->n_frames || a->n_values != b->n_values ||
      a->n_end_sites != b->n_end_sites || a->frame_time != b->frame_time)
    return 0;
  size_t nj = a->n_joints;
  return memcmp(a->names, b->names, nj * sizeof *a->names) == 0 &&
         memcmp(a->parents, b->parents, nj * sizeof *a->parents) == 0 &&
         memcmp(a->offsets, b->offsets, 3 * nj * sizeof *a->offsets) == 0 &&
         memcmp(a->n_channels, b->n_channels, nj) == 0 &&
         memcmp(a->channels, b->channels, nj * sizeof *a->channels) == 0 &&
         memcmp(a->end_offsets, b->end_offsets, 3 * a->n_end_sites * sizeof(double)) == 0 &&
         memcmp(a->values, b->values, a->n_frames * a->n_values * sizeof(double)) == 0;
}

/* LF file -> CRLF copy, and a mixed CRLF/LF file -> LF copy: identical parses. */
static void test_crlf_equals_lf(void **state) {
  (void)state;
  const char *rels[2] = {"cmu_mocap/cmu_12_03_walk.bvh", "cmu_mocap/cmu_141_16_wave_hello.bvh"};
  for (int r = 0; r < 2; r++) {
    size_t n;
    uint8_t *raw = hfc_test_read_file(hfc_test_data_path(rels[r]), &n);
    assert_non_null(raw);
    char *lf = malloc(n + 1), *crlf = malloc(2 * n + 1);
    size_t nl = 0, nc = 0, n_cr = 0;
    for (size_t i = 0; i < n; i++) {
      if (raw[i] == '\r') {
        n_cr++;
        continue;
      }
      lf[nl++] = (char)raw[i];
      if (raw[i] == '\n') crlf[nc++] = '\r';
      crlf[nc++] = (char)raw[i];
    }
    if (r == 0) assert_int_equal(n_cr, 0);
    if (r == 1) assert_int_equal(n_cr, 486); /* the README's mixed file */
    hfc_bvh *a, *b, *c;
    HFC_ASSERT_OK(hfc_bvh_parse(raw, n, "raw.bvh", NULL, &a));
    HFC_ASSERT_OK(hfc_bvh_parse(lf, nl, "lf.bvh", NULL, &b));
    HFC_ASSERT_OK(hfc_bvh_parse(crlf, nc, "crlf.bvh", NULL, &c));
    assert_true(bvh_equal(a, b));
    assert_true(bvh_equal(b, c));
    hfc_bvh_free(a);
    hfc_bvh_free(b);
    hfc_bvh_free(c);
    free(lf);
    free(crlf);
    free(raw);
  }
}

static const char *tiny =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 1 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT Chest\n"
    "  {\n"
    "    OFFSET 0 2 0\n"
    "    CHANNELS 3 Xrotation Zrotation Yrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 1 0\n"
    "    }\n"
    "  }\n"
    "  JOINT Leg\n"
    "  {\n"
    "    OFFSET 1 -1 0\n"
    "    CHANNELS 6 Zrotation Xposition Yposition Zposition Xrotation Yrotation\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.5\n"
    "1 2 3 10 20 30 40 50 60 5 0.1 0.2 0.3 7 15\n"
    "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";

static void rot(int axis, double deg, double *R) {
  double a = deg * M_PI / 180, c = cos(a), s = sin(a);
  memset(R, 0, 9 * sizeof *R);
  int i1 = (axis + 1) % 3, i2 = (axis + 2) % 3;
  R[4 * axis] = 1;
  R[3 * i1 + i1] = c, R[3 * i1 + i2] = -s, R[3 * i2 + i1] = s, R[3 * i2 + i2] = c;
}
static void mul3(const double *A, const double *B, double *C) {
  double T[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      T[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
  memcpy(C, T, sizeof T);
}

/* Channel order gives the product order, position channels add to the offset, and scale
 * multiplies offsets and positions only. */
static void test_channels_and_scale(void **state) {
  (void)state;
  hfc_bvh *b;
  HFC_ASSERT_OK(hfc_bvh_parse(tiny, strlen(tiny), "tiny.bvh", NULL, &b));
  assert_int_equal(b->n_joints, 3);
  assert_int_equal(b->n_values, 15);
  assert_int_equal(b->n_end_sites, 1);
  assert_int_equal(b->end_parents[0], 1);
  double R[9], p[3], E[9], X[9];
  hfc_bvh_local(b, 0, 0, R, p);
  rot(2, 10, E), rot(1, 20, X), mul3(E, X, E), rot(0, 30, X), mul3(E, X, E);
  for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(R[k], E[k], 1e-15);
  HFC_ASSERT_NEAR(p[0], 1, 1e-15);
  HFC_ASSERT_NEAR(p[1], 3, 1e-15);
  HFC_ASSERT_NEAR(p[2], 3, 1e-15);
  hfc_bvh_local(b, 0, 1, R, p); /* X Z Y */
  rot(0, 40, E), rot(2, 50, X), mul3(E, X, E), rot(1, 60, X), mul3(E, X, E);
  for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(R[k], E[k], 1e-15);
  hfc_bvh_local(b, 0, 2, R, p); /* 6-channel non-root: Z pos pos pos X Y */
  rot(2, 5, E), rot(0, 7, X), mul3(E, X, E), rot(1, 15, X), mul3(E, X, E);
  for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(R[k], E[k], 1e-15);
  HFC_ASSERT_NEAR(p[0], 1 + 0.1, 1e-15);
  HFC_ASSERT_NEAR(p[1], -1 + 0.2, 1e-15);
  HFC_ASSERT_NEAR(p[2], 0 + 0.3, 1e-15);
  hfc_bvh_local(b, HFC_BVH_ZERO_POSE, 2, R, p);
  HFC_ASSERT_NEAR(p[0], 1, 0);
  HFC_ASSERT_NEAR(R[0], 1, 0);
  double W[48];
  hfc_bvh_world(b, 1, W);
  HFC_ASSERT_NEAR(W[16 + 7], 3, 1e-15); /* Chest at y = 1 + 2 */
  HFC_ASSERT_NEAR(W[32 + 3], 1, 1e-15);

  hfc_bvh_opts o = {.scale = 0.5};
  hfc_bvh *s;
  HFC_ASSERT_OK(hfc_bvh_parse(tiny, strlen(tiny), "tiny.bvh", &o, &s));
  HFC_ASSERT_NEAR(s->offsets[1], 0.5, 0);
  HFC_ASSERT_NEAR(s->end_offsets[1], 0.5, 0);
  HFC_ASSERT_NEAR(s->values[1], 1.0, 0);  /* Yposition 2 * 0.5 */
  HFC_ASSERT_NEAR(s->values[3], 10.0, 0); /* rotation unscaled */
  HFC_ASSERT_NEAR(s->values[10], 0.05, 1e-17);
  hfc_bvh_free(s);
  hfc_bvh_free(b);
}

typedef struct bad {
  const char *from, *to; /* replace the first occurrence of from in tiny by to */
  const char *needle;
} bad;

#define ZL "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n"
static void test_hostile_rejected(void **state) {
  (void)state;
  static const bad cases[] = {
      {ZL, "", "bad.bvh:24: motion truncated: 1 of 2 frames"},
      {ZL, "0 0 0 0\n", "bad.bvh:25: 4 values on frame 1, expected 15"},
      {ZL, "0 " ZL, "bad.bvh:25: more than 15 values on frame 1"},
      {ZL, ZL ZL, "bad.bvh:26: more frame lines than 'Frames: 2'"},
      {"1 2 3 10", "1 2 nan 10", "bad.bvh:24: non-finite value 'nan'"},
      {"1 2 3 10", "1 2 inf 10", "bad.bvh:24: non-finite value 'inf'"},
      {"1 2 3 10", "1 2 3x 10", "bad.bvh:24: '3x' is not a number"},
      {"Xrotation Zrotation", "Wrotation Zrotation",
       "bad.bvh:9: unknown channel 'Wrotation' in joint 'Chest'"},
      {"CHANNELS 3 X", "CHANNELS 7 X", "bad.bvh:9: channel count 7"},
      {"CHANNELS 3 X", "CHANNELS 3 Zrotation Zrotation X", "bad.bvh:9: channel 'Zrotation' twice"},
      {"Frames: 2", "Frames: 99999999999", "bad.bvh:22: frame count"},
      {"Frames: 2", "Frames: -2", "bad.bvh:22: frame count"},
      {"Frame Time: 0.5", "Frame Time: -1", "bad.bvh:23: negative frame time"},
      {"OFFSET 0 2 0", "OFFSET 0 nan 0", "bad.bvh:8: an OFFSET value is not finite"},
      {"JOINT Leg", "JOINT Chest", "bad.bvh:15: joint name 'Chest' used twice"},
      {"MOTION", "MOTIONS", "bad.bvh:21: 'MOTIONS' where 'MOTION'"},
      {"HIERARCHY", "HIERARCH", "bad.bvh:1: 'HIERARCH' where 'HIERARCHY'"},
      {"JOINT Leg", "JOINT L\x01g", "bad.bvh:15: joint name 'L?g' has a control byte"},
      {"    OFFSET 1 -1 0\n", "    OFFSET 1 -1\n", "bad.bvh:18: 'CHANNELS' is not a number"},
  };
  char buf[2048];
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    const char *at = strstr(tiny, cases[i].from);
    assert_non_null(at);
    size_t pre = (size_t)(at - tiny);
    snprintf(buf, sizeof buf, "%.*s%s%s", (int)pre, tiny, cases[i].to, at + strlen(cases[i].from));
    hfc_bvh *b = (hfc_bvh *)1;
    HFC_ASSERT_FAILS_WITH(hfc_bvh_parse(buf, strlen(buf), "bad.bvh", NULL, &b), cases[i].needle);
    assert_null(b);
  }
  /* Every prefix of the file fails cleanly or parses (the blank-line tail). */
  size_t n = strlen(tiny);
  for (size_t k = 0; k < n - 1; k++) {
    hfc_bvh *b;
    int rc = hfc_bvh_parse(tiny, k, "cut.bvh", NULL, &b);
    assert_true(rc < 0);
    assert_non_null(strstr(hfc_error_message(), "cut.bvh:"));
  }
  /* A truncated real clip: cut in the middle of the motion block. */
  size_t rn;
  uint8_t *raw = hfc_test_read_file(hfc_test_data_path("cmu_mocap/cmu_12_03_walk.bvh"), &rn);
  assert_non_null(raw);
  hfc_bvh *b;
  HFC_ASSERT_FAILS_WITH(hfc_bvh_parse(raw, rn / 2, "walk.bvh", NULL, &b), "walk.bvh:");
  assert_non_null(strstr(hfc_error_message(), "expected 96"));
  free(raw);
  HFC_ASSERT_FAILS_WITH(hfc_bvh_read(hfc_test_path("missing.bvh"), NULL, &b), "missing.bvh");
}

/* The skeleton conversion plus a test-local FK with theta = rotation channels reproduces the
 * BVH world positions (hfc_character.h conventions, alpha = 0, t = root position channels). */
static void test_to_skeleton(void **state) {
  (void)state;
  hfc_bvh *b;
  HFC_ASSERT_OK(
      hfc_bvh_read(hfc_test_data_path("cmu_mocap/cmu_05_11_dance_pirouette.bvh"), NULL, &b));
  hfc_skeleton s;
  HFC_ASSERT_OK(hfc_bvh_to_skeleton(b, &s));
  HFC_ASSERT_OK(hfc_skeleton_validate(&s, "pirouette"));
  assert_int_equal(s.n_dofs, 3 * b->n_joints);
  double *W = malloc(16 * b->n_joints * sizeof *W), *G = malloc(16 * b->n_joints * sizeof *G);
  double err = 0;
  for (size_t f = 0; f < b->n_frames; f += 37) {
    hfc_bvh_world(b, f, W);
    for (size_t j = 0; j < s.n_joints; j++) {
      double L[16];
      memcpy(L, s.rest_local + 16 * j, sizeof L);
      if (j == 0) {
        double p[3];
        hfc_bvh_root_translation(b, f, p);
        for (int k = 0; k < 3; k++) L[4 * k + 3] = p[k];
      }
      size_t d = s.dof_offsets[j];
      for (int c = 0; c < b->n_channels[j]; c++) {
        int kind = b->channels[j][c];
        if (kind < HFC_BVH_XROT) continue;
        double R[9], M[16];
        rot(kind - HFC_BVH_XROT, b->values[f * b->n_values + b->channel_offsets[j] + (size_t)c], R);
        assert_true(s.dofs[d].axis[kind - HFC_BVH_XROT] == 1.0);
        d++;
        memcpy(M, L, sizeof M);
        for (int r = 0; r < 3; r++)
          for (int k = 0; k < 3; k++)
            L[4 * r + k] = M[4 * r] * R[k] + M[4 * r + 1] * R[3 + k] + M[4 * r + 2] * R[6 + k];
      }
      double *Gj = G + 16 * j;
      if (s.parents[j] < 0) {
        memcpy(Gj, L, sizeof L);
      } else {
        const double *P = G + 16 * (size_t)s.parents[j];
        for (int r = 0; r < 3; r++)
          for (int k = 0; k < 4; k++)
            Gj[4 * r + k] = P[4 * r] * L[k] + P[4 * r + 1] * L[4 + k] + P[4 * r + 2] * L[8 + k] +
                            (k == 3 ? P[4 * r + 3] : 0);
      }
      for (int k = 0; k < 12; k++) err = fmax(err, fabs(Gj[k] - W[16 * j + k]));
    }
  }
  HFC_ASSERT_NEAR(err, 0, 1e-9);
  free(W);
  free(G);
  hfc_skeleton_clear(&s);
  hfc_bvh_free(b);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_parse_every_clip),   cmocka_unit_test(test_crlf_equals_lf),
      cmocka_unit_test(test_channels_and_scale), cmocka_unit_test(test_hostile_rejected),
      cmocka_unit_test(test_to_skeleton),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
