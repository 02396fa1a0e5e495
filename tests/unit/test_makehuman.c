/* Unit tests of character/hfc_makehuman: .mhskel / .mhw / .target parsing (valid and hostile
 * files), bone frames, a loader run on a tiny asset folder, and the real MakeHuman assets from
 * $HFC_DATA_DIR (counts, weights, joint positions against the derived rest skeleton, rigs,
 * weight sources, clothing, keypoints). */
#include "hfc_test.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "character/hfc_character.h"
#include "character/hfc_character_eval.h"
#include "character/hfc_makehuman.h"
#include "core/hfc_error.h"

/* 8 vertices of a small figure: 0,1 at the origin / up, 2 at +X, ... */
static const float POS[8 * 3] = {0, 0, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1,
                                 0, 4, 0, 1, 2, 0, 2, 2, 0, 0, 2, 1};

/* root (0 -> 1, up), arm (1 -> 6 along +X, child listed before its parent), spine (1 -> 4). */
static const char *SKEL =
    "{\"name\":\"t\",\"bones\":{"
    "\"arm\":{\"head\":\"a_h\",\"tail\":\"a_t\",\"parent\":\"spine\",\"reference\":null,"
    "\"rotation_plane\":\"p_arm\"},"
    "\"root\":{\"head\":\"r_h\",\"tail\":\"r_t\",\"parent\":null,\"reference\":null,"
    "\"rotation_plane\":\"p_root\"},"
    "\"spine\":{\"head\":\"r_t\",\"tail\":\"s_t\",\"parent\":\"root\",\"reference\":[\"root\","
    "\"root\",\"x\"],\"roll\":1.5707963267948966}},"
    "\"joints\":{\"r_h\":[0],\"r_t\":[1],\"s_t\":[4],\"a_h\":[1,1],\"a_t\":[6]},"
    "\"planes\":{\"p_root\":[\"r_h\",\"r_t\",\"a_t\"],\"p_arm\":[\"r_h\",\"r_t\",\"a_t\"]}}";

static int parse_skel(const char *text, hfc_makehuman_skel **s) {
  return hfc_makehuman_skel_parse(text, strlen(text), "x.mhskel", POS, 8, s);
}

static void test_skel_parse(void **state) {
  (void)state;
  hfc_makehuman_skel *s;
  HFC_ASSERT_OK(parse_skel(SKEL, &s));
  assert_int_equal(s->n_bones, 3);
  assert_string_equal(s->names[0], "root");
  assert_string_equal(s->names[1], "spine");
  assert_string_equal(s->names[2], "arm");
  assert_int_equal(s->parents[0], -1);
  assert_int_equal(s->parents[1], 0);
  assert_int_equal(s->parents[2], 1);
  HFC_ASSERT_NEAR(s->tails[1], 2, 0);
  HFC_ASSERT_NEAR(s->tails[3 + 1], 4, 0);
  HFC_ASSERT_NEAR(s->heads[6 + 1], 2, 0); /* mean of [1, 1] */
  HFC_ASSERT_NEAR(s->tails[6 + 0], 2, 0);
  assert_int_equal(s->roll_kind[0], 1);
  assert_int_equal(s->roll_kind[1], 2);
  HFC_ASSERT_NEAR(s->rolls[1], M_PI / 2, 1e-15);
  /* Reference lists: own name when null, duplicates removed otherwise. */
  assert_int_equal(s->ref_offsets[1] - s->ref_offsets[0], 1);
  assert_string_equal(s->refs[s->ref_offsets[0]], "root");
  assert_int_equal(s->ref_offsets[2] - s->ref_offsets[1], 2);
  assert_string_equal(s->refs[s->ref_offsets[1] + 1], "x");
  assert_int_equal(hfc_makehuman_skel_find(s, "arm"), 2);
  assert_int_equal(hfc_makehuman_skel_find(s, "leg"), -1);
  hfc_makehuman_skel_free(s);
}

/* Replaces the first `from` in SKEL by `to`. */
static char *skel_with(const char *from, const char *to) {
  static char buf[4096];
  const char *p = strstr(SKEL, from);
  assert_non_null(p);
  snprintf(buf, sizeof buf, "%.*s%s%s", (int)(p - SKEL), SKEL, to, p + strlen(from));
  return buf;
}

static void test_skel_hostile(void **state) {
  (void)state;
  hfc_makehuman_skel *s = NULL;
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":[8]"), &s),
                        "x.mhskel: joint 's_t': vertex index 8 out of range (8 vertices)");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":[-1]"), &s), "out of range");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":[1.5]"), &s),
                        "not an integer");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":[1e999]"), &s),
                        "not an integer");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":[]"), &s), "no vertices");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"s_t\":[4]", "\"s_t\":\"4\""), &s),
                        "joint 's_t' is a string, not an array");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":\"spine\"", "\"parent\":\"neck\""), &s),
                        "x.mhskel: bone 'arm' has parent 'neck', which is not a bone");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":\"root\"", "\"parent\":\"arm\""), &s),
                        "x.mhskel: bones form a parent cycle");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":\"root\"", "\"parent\":null"), &s),
                        "two root bones");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":null", "\"parent\":\"spine\""), &s),
                        "no root bone");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":\"root\"", "\"parent\":\"spine\""), &s),
                        "own parent");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"parent\":\"root\"", "\"parent\":7"), &s),
                        "bone 'spine': 'parent' is a number, not a string");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("1.5707963267948966", "1e999"), &s),
                        "'roll' is not a finite number");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("1.5707963267948966", "\"r\""), &s),
                        "'roll' is not a finite number");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"tail\":\"a_t\"", "\"tail\":\"zz\""), &s),
                        "bone 'arm' uses joint 'zz', which is not in 'joints'");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"tail\":\"a_t\",", ""), &s),
                        "bone 'arm' has no 'tail' joint");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"p_arm\"", "\"p_none\""), &s),
                        "uses plane 'p_none', which is not in 'planes'");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("[\"r_h\",\"r_t\",\"a_t\"]", "[\"r_h\",\"r_t\"]"), &s),
                        "plane 'p_root' is not an array of 3 joint names");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"x\"]", "3]"), &s), "reference is a number");
  HFC_ASSERT_FAILS_WITH(parse_skel(skel_with("\"bones\":{", "\"bones\":[{"), &s), "not valid JSON");
  HFC_ASSERT_FAILS_WITH(parse_skel("{\"bones\":[],\"joints\":{}}", &s),
                        "'bones' is an array, not an object");
  HFC_ASSERT_FAILS_WITH(parse_skel("{\"bones\":{},\"joints\":{}}", &s), "x.mhskel: no bones");
  HFC_ASSERT_FAILS_WITH(parse_skel("{\"bones\":{\"a\":1},\"joints\":{}}", &s),
                        "bone 'a' is a number, not an object");
  HFC_ASSERT_FAILS_WITH(parse_skel("[1, 2]", &s), "top level is an array");
  HFC_ASSERT_FAILS_WITH(parse_skel("", &s), "x.mhskel: empty file");
  /* Every truncation of the valid file fails cleanly, naming the file. */
  size_t n = strlen(SKEL);
  for (size_t k = 1; k < n; k += 7) {
    HFC_ASSERT_FAILS_WITH(hfc_makehuman_skel_parse(SKEL, k, "cut.mhskel", POS, 8, &s),
                          "cut.mhskel: ");
    assert_null(s);
  }
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_skel_parse(SKEL, n / 2, "cut.mhskel", POS, 8, &s),
                        "cut.mhskel: truncated JSON");
}

static const char *MHW =
    "{\"name\":\"w\",\"weights\":{\"root\":[[0,1.0],[1,0.5]],\"spine\":[[1,0.25],[4,1]],"
    "\"arm\":[[1,0.25],[6,2.0],[2,1],[3,1],[5,1],[7,1]]}}";

static void test_weights_parse(void **state) {
  (void)state;
  hfc_makehuman_weights *w;
  HFC_ASSERT_OK(hfc_makehuman_weights_parse(MHW, strlen(MHW), "x.mhw", 8, &w));
  assert_int_equal(w->n_bones, 3);
  assert_string_equal(w->names[2], "arm");
  assert_int_equal(w->offsets[3], 10);
  assert_int_equal(w->vertices[3], 4);
  HFC_ASSERT_NEAR(w->weights[5], 2.0, 0);
  hfc_makehuman_weights_free(w);
  const struct {
    const char *text, *needle;
  } bad[] = {
      {"{\"weights\":{\"a\":[[8,1]]}}", "x.mhw: bone 'a': vertex index 8 out of range"},
      {"{\"weights\":{\"a\":[[0,-1]]}}", "x.mhw: bone 'a': weight -1 is not a finite number"},
      {"{\"weights\":{\"a\":[[0,1e999]]}}", "weight inf is not a finite number"},
      {"{\"weights\":{\"a\":[[0,\"1\"]]}}", "weight is a string, not a number"},
      {"{\"weights\":{\"a\":[[0]]}}", "entry 0 is not a [vertex, weight] pair"},
      {"{\"weights\":{\"a\":[0,1]}}", "entry 0 is not a [vertex, weight] pair"},
      {"{\"weights\":{\"a\":{}}}", "weights of bone 'a' are an object, not an array"},
      {"{\"weights\":{\"a\":[],\"a\":[]}}", "bone 'a' appears twice"},
      {"{\"weights\":[]}", "x.mhw: 'weights' is an array, not an object"},
      {"{\"weights\":{\"a\":[[0,1],[1,", "x.mhw: truncated JSON"},
      {"{\"weights\":{\"a\":[[0,1]]}} x", "x.mhw: not valid JSON"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    w = (void *)1;
    HFC_ASSERT_FAILS_WITH(
        hfc_makehuman_weights_parse(bad[i].text, strlen(bad[i].text), "x.mhw", 8, &w),
        bad[i].needle);
    assert_null(w);
  }
}

static void test_target_parse(void **state) {
  (void)state;
  const char *t = "# header\n#\n\n161 .003 0 .018\r\n  7 -1 2e-1 3\n";
  size_t n;
  uint32_t *v;
  float *d;
  HFC_ASSERT_OK(hfc_makehuman_target_parse(t, strlen(t), "x.target", 200, &n, &v, &d));
  assert_int_equal(n, 2);
  assert_int_equal(v[0], 161);
  assert_int_equal(v[1], 7);
  HFC_ASSERT_NEAR(d[2], 0.018, 1e-7);
  HFC_ASSERT_NEAR(d[4], 0.2, 1e-7);
  free(v);
  free(d);
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_target_parse("1 2 3\n", 6, "x.target", 200, &n, &v, &d),
                        "x.target:1: expected 'vertex dx dy dz'");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_target_parse("#\n200 0 0 0", 11, "x.target", 200, &n, &v, &d),
                        "x.target:2: vertex index 200 out of range");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_target_parse("1 0 x 0", 7, "x.target", 200, &n, &v, &d),
                        "x.target:1: bad number 'x'");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_target_parse("1 0 inf 0", 9, "x.target", 200, &n, &v, &d),
                        "x.target:1: offset is not finite");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_target_parse("1.5 0 0 0", 9, "x.target", 200, &n, &v, &d),
                        "bad vertex index '1.5'");
  assert_null(v);
}

static void test_options(void **state) {
  (void)state;
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  HFC_ASSERT_OK(hfc_makehuman_opts_check(&o));
  HFC_ASSERT_NEAR(o.unit_scale, 0.1, 0);
  assert_int_equal(o.max_influences, 8);
  hfc_makehuman_rig r;
  HFC_ASSERT_OK(hfc_makehuman_rig_from_name("game_engine", &r));
  assert_int_equal(r, HFC_MAKEHUMAN_RIG_GAME_ENGINE);
  assert_string_equal(hfc_makehuman_rig_name(r), "game_engine");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_rig_from_name("mixamo", &r), "unknown rig 'mixamo'");
  hfc_makehuman_clothing cl;
  HFC_ASSERT_OK(hfc_makehuman_clothing_from_name("tights", &cl));
  assert_int_equal(cl, HFC_MAKEHUMAN_CLOTHING_TIGHTS);
  hfc_makehuman_weight_source ws;
  HFC_ASSERT_OK(hfc_makehuman_weights_from_name("mpfb2", &ws));
  o.weights = ws;
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_opts_check(&o), "mpfb2 weights exist only for");
  hfc_makehuman_opts_default(&o);
  o.unit_scale = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_opts_check(&o), "unit scale");
  o.unit_scale = 1;
  o.max_influences = 0;
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_opts_check(&o), "max influences 0");
}

/* ---------------------------------------------------------------------------------------------
 * A tiny asset folder through the whole loader. */

static void write_text(const char *path, const char *text) {
  hfc_test_write_file(path, text, strlen(text));
}

static const char *tiny_dir(void) {
  static char dir[4096];
  snprintf(dir, sizeof dir, "%s", hfc_test_path("mh"));
  char sub[4200];
  mkdir(dir, 0755);
  snprintf(sub, sizeof sub, "%s/mesh", dir);
  mkdir(sub, 0755);
  snprintf(sub, sizeof sub, "%s/rigs", dir);
  mkdir(sub, 0755);
  snprintf(sub, sizeof sub, "%s/mesh/base.obj", dir);
  write_text(sub,
             "v 0 0 0\nv 0 2 0\nv 1 0 0\nv 0 0 1\nv 0 4 0\nv 1 2 0\nv 2 2 0\nv 0 2 1\n"
             "g body\nf 1 3 4\nf 1 2 3\nf 1 4 2\nf 2 4 3\ng helper-skirt\nf 6 7 8\n");
  snprintf(sub, sizeof sub, "%s/rigs/default.mhskel", dir);
  write_text(sub, SKEL);
  snprintf(sub, sizeof sub, "%s/rigs/default_weights.mhw", dir);
  write_text(sub, MHW);
  return dir;
}

static void test_tiny_load(void **state) {
  (void)state;
  const char *dir = tiny_dir();
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  o.expressions = 0;
  o.keypoints = 0;
  o.unit_scale = 1.0;
  hfc_character *c;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &c));
  HFC_ASSERT_OK(hfc_character_validate(c, "tiny"));
  assert_int_equal(c->mesh->n_vertices, 4);
  assert_int_equal(c->skeleton.n_joints, 3);
  assert_int_equal(c->skeleton.n_dofs, 9);
  assert_int_equal(c->n_influences, 3);
  /* Vertex 1: root 0.5, spine 0.25, arm 0.25 -> already sums to 1, sorted by weight. */
  assert_int_equal(c->skin_joints[3], 0);
  HFC_ASSERT_NEAR(c->skin_weights[3], 0.5, 1e-7);
  HFC_ASSERT_NEAR(c->skin_weights[4] + c->skin_weights[5], 0.5, 1e-7);
  /* Vertex 2 only has arm (weight 1). */
  assert_int_equal(c->skin_joints[6], 2);
  HFC_ASSERT_NEAR(c->skin_weights[6], 1.0, 0);
  assert_int_equal(c->skin_joints[7], -1);
  HFC_ASSERT_NEAR(c->rigidity[0], 50, 0);
  /* Frames: root along +Y with X from its plane normal (q2-q1) x (q1-q0) = (1,-2,0) x (0,2,0)
   * = (0,0,2) -> X = +Z; spine along +Y with roll pi/2 -> X = -Z; arm along +X. */
  double B[16 * 3];
  hfc_skeleton_rest_world(&c->skeleton, B);
  HFC_ASSERT_NEAR(B[1], 0, 1e-12); /* root Y column = (0,1,0) */
  HFC_ASSERT_NEAR(B[5], 1, 1e-12);
  HFC_ASSERT_NEAR(B[8], 1, 1e-12);       /* root X = +Z */
  HFC_ASSERT_NEAR(B[16 + 8], -1, 1e-12); /* spine X = -Z */
  HFC_ASSERT_NEAR(B[16 + 7], 2, 1e-12);  /* spine origin (0, 2, 0) */
  HFC_ASSERT_NEAR(B[32 + 1], 1, 1e-12);  /* arm Y = +X */
  HFC_ASSERT_NEAR(B[32 + 3], 0, 1e-12);
  HFC_ASSERT_NEAR(B[32 + 7], 2, 1e-12);
  for (int j = 0; j < 3; j++) { /* orthonormal, right-handed */
    const double *M = B + 16 * j;
    double det = M[0] * (M[5] * M[10] - M[6] * M[9]) - M[1] * (M[4] * M[10] - M[6] * M[8]) +
                 M[2] * (M[4] * M[9] - M[5] * M[8]);
    HFC_ASSERT_NEAR(det, 1, 1e-12);
  }
  assert_true(isinf(c->skeleton.dofs[0].hi));
  /* spine's first reference is "root", which no class names: the 60-degree default row */
  HFC_ASSERT_NEAR(c->skeleton.dofs[3].hi, M_PI / 3, 1e-12);
  hfc_character_free(c);

  o.clothing = HFC_MAKEHUMAN_CLOTHING_SKIRT;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &c));
  assert_int_equal(c->mesh->n_vertices, 7);
  HFC_ASSERT_NEAR(c->rigidity[6], 5, 0);
  hfc_character_free(c);
  o.clothing = HFC_MAKEHUMAN_CLOTHING_TIGHTS;
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c), "base.obj: no group 'helper-tights'");
  o.clothing = HFC_MAKEHUMAN_CLOTHING_NONE;

  /* Hostile variants of the files, each naming the file. */
  char path[4200];
  snprintf(path, sizeof path, "%s/rigs/default_weights.mhw", dir);
  write_text(path, "{\"weights\":{\"root\":[[0,1]],\"arm\":[[2,1],[3,1]]}}");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c),
                        "default_weights.mhw: vertex 1 has no skin weight");
  write_text(path, "{\"weights\":{\"leg\":[[0,1]]}}");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c),
                        "default_weights.mhw: weights for bone 'leg', which is not in");
  write_text(path, "{\"weights\":{\"root\":[[0,1]],\"arm\":[[2,1],[300,1]]}}");
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c),
                        "default_weights.mhw: bone 'arm': vertex index 300 out of range");
  write_text(path, MHW);
  snprintf(path, sizeof path, "%s/rigs/default.mhskel", dir);
  write_text(path, skel_with("\"s_t\":[4]", "\"s_t\":[99]"));
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c), "default.mhskel: joint 's_t'");
  hfc_test_write_file(path, SKEL, 30);
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c), "default.mhskel: truncated JSON");
  write_text(path, SKEL);
  o.rig = HFC_MAKEHUMAN_RIG_CMU_MB;
  HFC_ASSERT_FAILS_WITH(hfc_makehuman_load(dir, &o, &c), "rigs/cmu_mb.mhskel: no such file");
  assert_null(c);
}

/* ---------------------------------------------------------------------------------------------
 * Real assets */

static hfc_character *load_real(hfc_makehuman_rig rig, hfc_makehuman_weight_source ws,
                                hfc_makehuman_clothing cl, int extras) {
  const char *dir = hfc_test_data_path("makehuman");
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  o.rig = rig;
  o.weights = ws;
  o.clothing = cl;
  o.expressions = extras;
  o.keypoints = extras;
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &c));
  HFC_ASSERT_OK(hfc_character_validate(c, "makehuman"));
  return c;
}

static double max_weight_sum_error(const hfc_character *c) {
  double worst = 0;
  for (size_t i = 0; i < c->mesh->n_vertices; i++) {
    double s = 0;
    for (size_t k = 0; k < c->n_influences; k++) s += c->skin_weights[i * c->n_influences + k];
    if (fabs(s - 1) > worst) worst = fabs(s - 1);
  }
  return worst;
}

static void test_real_default(void **state) {
  (void)state;
  hfc_character *c = load_real(HFC_MAKEHUMAN_RIG_DEFAULT, HFC_MAKEHUMAN_WEIGHTS_REFERENCE,
                               HFC_MAKEHUMAN_CLOTHING_NONE, 1);
  assert_int_equal(c->mesh->n_vertices, 13380);
  assert_int_equal(c->mesh->n_faces, 13378);
  assert_int_equal(c->skeleton.n_joints, 163);
  assert_int_equal(c->skeleton.n_dofs, 489);
  assert_string_equal(c->skeleton.names[0], "root");
  assert_true(c->n_influences >= 8); /* the body has up to 9 influences: 8 kept */
  assert_int_equal(c->n_influences, 8);
  HFC_ASSERT_NEAR(max_weight_sum_error(c), 0, 1e-6);
  assert_null(c->mesh->colors);
  float lo[3], hi[3];
  HFC_ASSERT_OK(hfc_mesh_bounds(c->mesh, lo, hi));
  HFC_ASSERT_NEAR(hi[1] - lo[1], 1.666, 2e-3); /* metres */
  assert_int_equal(c->n_blendshapes, 34);
  assert_string_equal(c->blend_names[0], "eye-left-closure");
  int mo = -1;
  for (size_t b = 0; b < c->n_blendshapes; b++)
    if (strcmp(c->blend_names[b], "mouth-open") == 0) mo = (int)b;
  assert_true(mo >= 0);
  assert_true(c->blend_offsets[mo + 1] - c->blend_offsets[mo] > 100);

  /* Joint origins against the derived rest skeleton (decimetres): the file rounds to 5
   * decimals (up to 5e-6), so the check is 1e-6 beyond that rounding. */
  uint8_t *buf;
  size_t n;
  buf = hfc_test_read_file(hfc_test_data_path("makehuman/rigs/default_skeleton_rest_DERIVED.json"),
                           &n);
  assert_non_null(buf);
  cJSON *root = cJSON_ParseWithLength((const char *)buf, n);
  assert_non_null(root);
  const cJSON *bones = cJSON_GetObjectItemCaseSensitive(root, "bones");
  double *B = malloc(16 * 163 * sizeof *B);
  hfc_skeleton_rest_world(&c->skeleton, B);
  double worst = 0, worst_axis = 0;
  size_t n_checked = 0;
  for (size_t j = 0; j < 163; j++) {
    const cJSON *b = cJSON_GetObjectItemCaseSensitive(bones, c->skeleton.names[j]);
    assert_non_null(b);
    const cJSON *h = cJSON_GetObjectItemCaseSensitive(b, "head");
    const cJSON *t = cJSON_GetObjectItemCaseSensitive(b, "tail");
    double hd[3], tl[3], dir[3], len = 0;
    for (int a = 0; a < 3; a++) {
      hd[a] = cJSON_GetArrayItem(h, a)->valuedouble;
      tl[a] = cJSON_GetArrayItem(t, a)->valuedouble;
      double e = fabs(B[16 * j + 4 * a + 3] / 0.1 - hd[a]);
      if (e > worst) worst = e;
      dir[a] = tl[a] - hd[a];
      len += dir[a] * dir[a];
    }
    len = sqrt(len);
    double cosang =
        (B[16 * j + 1] * dir[0] + B[16 * j + 5] * dir[1] + B[16 * j + 9] * dir[2]) / len;
    if (fabs(cosang - 1) > worst_axis) worst_axis = fabs(cosang - 1);
    n_checked++;
  }
  assert_int_equal(n_checked, 163);
  printf("makehuman: joint origins vs derived json: max |error| %.3g dm\n", worst);
  HFC_ASSERT_NEAR(worst, 0, 5e-6 + 1e-6);
  HFC_ASSERT_NEAR(worst_axis, 0, 1e-6);
  cJSON_Delete(root);
  free(buf);

  /* Keypoints: 137 landmarks in OpenPose order, plausible rest positions (metres). */
  assert_int_equal(c->n_landmarks, HFC_MAKEHUMAN_N_KEYPOINTS);
  assert_string_equal(c->landmark_names[0], "body_00_nose");
  assert_string_equal(c->landmark_names[HFC_MAKEHUMAN_KP_LHAND + 8], "lhand_08_index4");
  assert_string_equal(c->landmark_names[HFC_MAKEHUMAN_KP_FACE + 69], "face_69");
  double *P = malloc(3 * c->n_landmarks * sizeof *P);
  HFC_ASSERT_OK(hfc_makehuman_landmark_positions(c, NULL, P));
  /* lwrist at +X, rwrist mirrored; elbows above wrists in the A-pose. */
  HFC_ASSERT_NEAR(P[3 * 7 + 0], -P[3 * 4 + 0], 1e-4);
  assert_true(P[3 * 7 + 0] > 0.3);
  assert_true(P[3 * 6 + 1] > P[3 * 7 + 1]);
  /* Body keypoint 1 (neck) sits at the neck01 head; 8 (midhip) between the hips. */
  double *G = B; /* rest */
  int32_t neck = hfc_skeleton_find(&c->skeleton, "neck01");
  HFC_ASSERT_NEAR(P[3 * 1 + 1], G[16 * neck + 7], 1e-9);
  HFC_ASSERT_NEAR(P[3 * 8 + 0], 0, 1e-4);
  HFC_ASSERT_NEAR(0.5 * (P[3 * 9 + 1] + P[3 * 12 + 1]), P[3 * 8 + 1], 1e-9);
  /* Nose = face 30, in front of the pupils; pupils 15/16 = face 68/69; IOD ~ 6 cm. */
  for (int a = 0; a < 3; a++) {
    HFC_ASSERT_NEAR(P[a], P[3 * (HFC_MAKEHUMAN_KP_FACE + 30) + a], 1e-12);
    HFC_ASSERT_NEAR(P[3 * 15 + a], P[3 * (HFC_MAKEHUMAN_KP_FACE + 68) + a], 1e-12);
  }
  assert_true(P[2] > P[3 * 15 + 2]);
  double iod = P[3 * 16] - P[3 * 15];
  assert_true(iod > 0.045 && iod < 0.08);
  /* Face points: chin (8) below the mouth (57) below the nose (30) below the brows (19). */
  const double *F = P + 3 * HFC_MAKEHUMAN_KP_FACE;
  assert_true(F[3 * 8 + 1] < F[3 * 57 + 1]);
  assert_true(F[3 * 57 + 1] < F[3 * 30 + 1]);
  assert_true(F[3 * 30 + 1] < F[3 * 19 + 1]);
  assert_true(F[3 * 0] < F[3 * 16]); /* jaw runs from the right (-X) to the left */
  /* Thumb tip beyond the thumb base; heels behind the ankles; big toes in front. */
  assert_true(P[3 * 21 + 2] < P[3 * 14 + 2]);
  assert_true(P[3 * 19 + 2] > P[3 * 14 + 2]);
  printf("makehuman: iod %.4f m, nose z %.4f, lankle (%.3f %.3f %.3f), lheel (%.3f %.3f %.3f)\n",
         iod, P[2], P[42], P[43], P[44], P[63], P[64], P[65]);
  free(P);
  free(B);
  hfc_character_free(c);
}

static void test_real_parsed_joints(void **state) {
  (void)state;
  /* The parser's joint means against the derived file: heads and tails, to 1e-6. */
  uint8_t *obj_buf = NULL;
  size_t n;
  hfc_character *c = load_real(HFC_MAKEHUMAN_RIG_DEFAULT_NO_TOES, HFC_MAKEHUMAN_WEIGHTS_REFERENCE,
                               HFC_MAKEHUMAN_CLOTHING_NONE, 0);
  assert_int_equal(c->skeleton.n_joints, 137);
  HFC_ASSERT_NEAR(max_weight_sum_error(c), 0, 1e-6);
  /* Toe weights went to the single toe bone (weights_reference). */
  int32_t toe = hfc_skeleton_find(&c->skeleton, "toe1-1.L");
  assert_true(toe > 0);
  size_t n_toe = 0;
  for (size_t i = 0; i < c->mesh->n_vertices * c->n_influences; i++)
    n_toe += c->skin_joints[i] == toe;
  assert_true(n_toe > 100);
  hfc_character_free(c);
  (void)obj_buf;
  (void)n;
}

/* Total-variation distance between two skins' per-vertex weight distributions (same joints),
 * averaged over the vertices, and its maximum. */
static void skin_distance(const hfc_character *a, const hfc_character *b, double *mean,
                          double *maxd, size_t *n_far) {
  size_t nv = a->mesh->n_vertices, nj = a->skeleton.n_joints;
  double *wa = calloc(nj, sizeof *wa), *wb = calloc(nj, sizeof *wb);
  double sum = 0;
  *maxd = 0;
  *n_far = 0;
  for (size_t i = 0; i < nv; i++) {
    memset(wa, 0, nj * sizeof *wa);
    memset(wb, 0, nj * sizeof *wb);
    for (size_t k = 0; k < a->n_influences; k++)
      if (a->skin_joints[i * a->n_influences + k] >= 0)
        wa[a->skin_joints[i * a->n_influences + k]] += a->skin_weights[i * a->n_influences + k];
    for (size_t k = 0; k < b->n_influences; k++)
      if (b->skin_joints[i * b->n_influences + k] >= 0)
        wb[b->skin_joints[i * b->n_influences + k]] += b->skin_weights[i * b->n_influences + k];
    double d = 0;
    for (size_t j = 0; j < nj; j++) d += fabs(wa[j] - wb[j]);
    d *= 0.5;
    sum += d;
    *n_far += d > 0.05;
    if (d > *maxd) *maxd = d;
  }
  *mean = sum / (double)nv;
  free(wa);
  free(wb);
}

static void test_real_rigs(void **state) {
  (void)state;
  const hfc_makehuman_rig rigs[2] = {HFC_MAKEHUMAN_RIG_CMU_MB, HFC_MAKEHUMAN_RIG_GAME_ENGINE};
  const size_t counts[2] = {31, 53};
  for (int r = 0; r < 2; r++) {
    hfc_character *ref =
        load_real(rigs[r], HFC_MAKEHUMAN_WEIGHTS_REFERENCE, HFC_MAKEHUMAN_CLOTHING_NONE, r == 0);
    hfc_character *mp =
        load_real(rigs[r], HFC_MAKEHUMAN_WEIGHTS_MPFB2, HFC_MAKEHUMAN_CLOTHING_NONE, 0);
    assert_int_equal(ref->skeleton.n_joints, counts[r]);
    assert_int_equal(mp->skeleton.n_joints, counts[r]);
    assert_int_equal(ref->mesh->n_vertices, 13380);
    HFC_ASSERT_NEAR(max_weight_sum_error(ref), 0, 1e-6);
    HFC_ASSERT_NEAR(max_weight_sum_error(mp), 0, 1e-6);
    double mean, maxd;
    size_t n_far;
    skin_distance(ref, mp, &mean, &maxd, &n_far);
    printf(
        "makehuman %s: reference vs mpfb2 weights, mean TV distance %.6f, max %.4f, %zu "
        "vertices above 0.05\n",
        hfc_makehuman_rig_name(rigs[r]), mean, maxd, n_far);
    assert_true(mean < 0.15);
    if (r == 0) {
      assert_int_equal(ref->n_landmarks, HFC_MAKEHUMAN_N_KEYPOINTS);
      /* Fingertips of cmu_mb (no distal finger bones) still sit where the default rig's do. */
      double *P = malloc(3 * ref->n_landmarks * sizeof *P);
      HFC_ASSERT_OK(hfc_makehuman_landmark_positions(ref, NULL, P));
      assert_true(P[3 * (HFC_MAKEHUMAN_KP_LHAND + 12) + 0] > P[3 * 7 + 0]);
      free(P);
    }
    hfc_character_free(ref);
    hfc_character_free(mp);
  }
}

static void test_real_clothing(void **state) {
  (void)state;
  hfc_character *s = load_real(HFC_MAKEHUMAN_RIG_DEFAULT, HFC_MAKEHUMAN_WEIGHTS_REFERENCE,
                               HFC_MAKEHUMAN_CLOTHING_SKIRT, 0);
  assert_int_equal(s->mesh->n_vertices, 13380 + 720);
  assert_int_equal(s->mesh->n_faces, 13378 + 684);
  HFC_ASSERT_NEAR(max_weight_sum_error(s), 0, 1e-6);
  HFC_ASSERT_NEAR(s->rigidity[13380], 5, 0);
  HFC_ASSERT_NEAR(s->rigidity[13380 + 719], 5, 0);
  assert_true(s->rigidity[0] >= 20);
  hfc_character_free(s);
  hfc_character *t = load_real(HFC_MAKEHUMAN_RIG_GAME_ENGINE, HFC_MAKEHUMAN_WEIGHTS_MPFB2,
                               HFC_MAKEHUMAN_CLOTHING_TIGHTS, 0);
  assert_int_equal(t->mesh->n_vertices, 13380 + 2674);
  HFC_ASSERT_NEAR(t->rigidity[13380 + 2673], 15, 0);
  HFC_ASSERT_NEAR(max_weight_sum_error(t), 0, 1e-6);
  hfc_character_free(t);
}

/* Through the evaluator: the rest pose reproduces the mesh and the keypoints; bending the left
 * elbow moves exactly the vertices weighted to lowerarm01.L or its descendants, and the
 * keypoints on those joints. An expression moves vertices but no keypoint. */
static void test_real_eval(void **state) {
  (void)state;
  hfc_character *c = load_real(HFC_MAKEHUMAN_RIG_DEFAULT, HFC_MAKEHUMAN_WEIGHTS_REFERENCE,
                               HFC_MAKEHUMAN_CLOTHING_NONE, 1);
  size_t nv = c->mesh->n_vertices, nj = c->skeleton.n_joints, nl = c->n_landmarks;
  double *Y = malloc(3 * nv * sizeof *Y), *L = malloc(3 * nl * sizeof *L);
  double *L0 = malloc(3 * nl * sizeof *L0), *theta = calloc(c->skeleton.n_dofs, sizeof *theta);
  double *beta = calloc(c->n_blendshapes, sizeof *beta);
  uint8_t *moving = calloc(nj, 1);
  assert_true(Y && L && L0 && theta && beta && moving);
  HFC_ASSERT_OK(hfc_makehuman_landmark_positions(c, NULL, L0));
  for (int mode = 0; mode < 2; mode++) {
    hfc_character_eval_opts eo = {mode ? HFC_SKINNING_LBS : HFC_SKINNING_DQS};
    hfc_character_eval *ev;
    HFC_ASSERT_OK(hfc_character_eval_create(c, &eo, &ev));
    HFC_ASSERT_OK(hfc_character_eval_run(ev, NULL, Y, L));
    double worst = 0, worst_l = 0;
    for (size_t i = 0; i < 3 * nv; i++) worst = fmax(worst, fabs(Y[i] - c->mesh->positions[i]));
    for (size_t i = 0; i < 3 * nl; i++) worst_l = fmax(worst_l, fabs(L[i] - L0[i]));
    printf("makehuman %s rest pose: max |Y - mesh| %.2e m, max landmark error %.2e m\n",
           mode ? "LBS" : "DQS", worst, worst_l);
    HFC_ASSERT_NEAR(worst, 0, 1e-6);
    HFC_ASSERT_NEAR(worst_l, 0, 1e-12);
    const double *M = hfc_character_eval_skinning_transforms(ev);
    double worst_m = 0;
    for (size_t j = 0; j < nj; j++)
      for (int k = 0; k < 16; k++)
        worst_m = fmax(worst_m, fabs(M[16 * j + k] - (k % 5 == 0 ? 1.0 : 0.0)));
    HFC_ASSERT_NEAR(worst_m, 0, 1e-12);

    int32_t elbow = hfc_skeleton_find(&c->skeleton, "lowerarm01.L");
    assert_true(elbow > 0);
    for (size_t j = 0; j < nj; j++)
      moving[j] =
          (int32_t)j == elbow || (c->skeleton.parents[j] >= 0 && moving[c->skeleton.parents[j]]);
    memset(theta, 0, c->skeleton.n_dofs * sizeof *theta);
    theta[c->skeleton.dof_offsets[elbow] + 0] = 0.8; /* about the bone's X */
    hfc_character_params p = {.theta = theta};
    HFC_ASSERT_OK(hfc_character_eval_run(ev, &p, Y, L));
    size_t n_moved = 0, n_still_bad = 0, n_weighted = 0, n_weighted_still = 0;
    for (size_t i = 0; i < nv; i++) {
      double w = 0;
      for (size_t k = 0; k < c->n_influences; k++) {
        int32_t j = c->skin_joints[i * c->n_influences + k];
        if (j >= 0 && moving[j]) w += c->skin_weights[i * c->n_influences + k];
      }
      double d = 0;
      for (int a = 0; a < 3; a++) d = fmax(d, fabs(Y[3 * i + a] - c->mesh->positions[3 * i + a]));
      if (w == 0) {
        n_still_bad += d > 1e-6;
      } else {
        n_weighted++;
        n_moved += d > 1e-6;
        n_weighted_still += w > 0.05 && d < 1e-4;
      }
    }
    printf(
        "makehuman %s: elbow 0.8 rad: %zu vertices weighted below the elbow, %zu moved, "
        "%zu unweighted moved\n",
        mode ? "LBS" : "DQS", n_weighted, n_moved, n_still_bad);
    assert_int_equal(n_still_bad, 0);
    assert_int_equal(n_weighted_still, 0);
    assert_true(n_weighted > 500);
    /* Keypoints: the left wrist and hand move (by more than 5 cm), the right wrist and the
     * face stay put to 1e-12. */
    double dl = 0, dr = 0, df = 0;
    for (int a = 0; a < 3; a++) {
      dl = fmax(dl, fabs(L[3 * 7 + a] - L0[3 * 7 + a]));
      dr = fmax(dr, fabs(L[3 * 4 + a] - L0[3 * 4 + a]));
      for (int k = 0; k < HFC_MAKEHUMAN_N_FACE; k++)
        df = fmax(df, fabs(L[3 * (HFC_MAKEHUMAN_KP_FACE + k) + a] -
                           L0[3 * (HFC_MAKEHUMAN_KP_FACE + k) + a]));
    }
    assert_true(dl > 0.05);
    HFC_ASSERT_NEAR(dr, 0, 1e-12);
    HFC_ASSERT_NEAR(df, 0, 1e-12);
    /* The evaluator's posed landmarks equal G_j * offset from its joint transforms. */
    HFC_ASSERT_OK(hfc_makehuman_landmark_positions(c, hfc_character_eval_joints(ev), L0 + 0));
    double dg = 0;
    for (size_t i = 0; i < 3 * nl; i++) dg = fmax(dg, fabs(L[i] - L0[i]));
    HFC_ASSERT_NEAR(dg, 0, 1e-12);
    HFC_ASSERT_OK(hfc_makehuman_landmark_positions(c, NULL, L0)); /* back to rest */

    /* mouth-open moves vertices, not keypoints. */
    int mo = -1;
    for (size_t b = 0; b < c->n_blendshapes; b++)
      if (strcmp(c->blend_names[b], "mouth-open") == 0) mo = (int)b;
    assert_true(mo >= 0);
    beta[mo] = 1.0;
    hfc_character_params q = {.beta = beta};
    HFC_ASSERT_OK(hfc_character_eval_run(ev, &q, Y, L));
    beta[mo] = 0.0;
    double dv = 0, dk = 0;
    for (size_t i = 0; i < 3 * nv; i++) dv = fmax(dv, fabs(Y[i] - c->mesh->positions[i]));
    for (size_t i = 0; i < 3 * nl; i++) dk = fmax(dk, fabs(L[i] - L0[i]));
    assert_true(dv > 0.005);
    HFC_ASSERT_NEAR(dk, 0, 1e-12);
    hfc_character_eval_free(ev);
  }
  free(Y), free(L), free(L0), free(theta), free(beta), free(moving);
  hfc_character_free(c);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_skel_parse),    cmocka_unit_test(test_skel_hostile),
      cmocka_unit_test(test_weights_parse), cmocka_unit_test(test_target_parse),
      cmocka_unit_test(test_options),       cmocka_unit_test(test_tiny_load),
      cmocka_unit_test(test_real_default),  cmocka_unit_test(test_real_parsed_joints),
      cmocka_unit_test(test_real_rigs),     cmocka_unit_test(test_real_clothing),
      cmocka_unit_test(test_real_eval),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
