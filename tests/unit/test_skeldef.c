/* Skeleton definitions (rig/hfc_skeldef.h) and fitting (rig/hfc_skelfit.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hfc_test.h"
#include "rig/hfc_meshbvh.h"
#include "rig/hfc_skeldef.h"
#include "rig/hfc_skelfit.h"

static int is_finger(const char *name) {
  const char *f[] = {"thumb", "index", "middle", "ring", "pinky"};
  for (int i = 0; i < 5; i++)
    if (strstr(name, f[i])) return 1;
  return 0;
}

static void test_body_template(void **state) {
  (void)state;
  hfc_skeldef *d = NULL;
  HFC_ASSERT_OK(hfc_skeldef_builtin("body", NULL, &d));
  assert_int_equal(d->n_joints, 48);
  size_t body = 0, all = 0;
  for (size_t j = 0; j < d->n_joints; j++) {
    all += d->joints[j].n_dofs;
    if (!is_finger(d->joints[j].name)) body += d->joints[j].n_dofs;
    assert_true(d->joints[j].has_head);
  }
  assert_int_equal(body, 27);
  assert_int_equal(all, 27 + 40);
  /* The built-in text is the file in sample_configs/. */
  char path[2048];
  snprintf(path, sizeof path, "%s", __FILE__);
  char *slash = strstr(path, "tests/unit/test_skeldef.c");
  assert_non_null(slash);
  strcpy(slash, "sample_configs/skeleton_body.json");
  size_t n = 0;
  uint8_t *buf = hfc_test_read_file(path, &n);
  assert_non_null(buf);
  assert_int_equal(n, strlen(hfc_skeldef_body_json()));
  assert_memory_equal(buf, hfc_skeldef_body_json(), n);
  free(buf);
  /* A valid character skeleton whose rest origins are the heads. */
  hfc_skeleton s;
  double *tails = NULL;
  HFC_ASSERT_OK(hfc_skeldef_to_skeleton(d, "body", &s, &tails));
  double *B = malloc(16 * s.n_joints * sizeof *B);
  hfc_skeleton_rest_world(&s, B);
  for (size_t j = 0; j < s.n_joints; j++)
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(B[16 * j + 4 * k + 3], d->joints[j].head[k], 1e-12);
  int32_t knee = hfc_skeleton_find(&s, "l_knee");
  assert_true(knee > 0);
  HFC_ASSERT_NEAR(s.dofs[s.dof_offsets[knee]].hi, 150 * M_PI / 180, 1e-12);
  free(B);
  free(tails);
  hfc_skeleton_clear(&s);
  hfc_skeldef_free(d);
}

static void test_roundtrip(void **state) {
  (void)state;
  const char *txt =
      "{\"name\": \"t\", \"joints\": [{\"name\": \"root\", \"parent\": null, \"head\": [0.1, 0.2, "
      "0.3]}, {\"name\": \"a\", \"parent\": \"root\", \"head\": [0, 1, 0], \"tail\": [0, 2, 0], "
      "\"rotation\": [1, 0, 0, 0, 0, -1, 0, 1, 0], \"dofs\": [{\"axis\": \"x\", \"lo\": -10, "
      "\"hi\": 20}, {\"axis\": [1, 1, 0]}]}, {\"name\": \"b\", \"parent\": \"a\"}]}";
  hfc_skeldef *d = NULL, *e = NULL;
  HFC_ASSERT_OK(hfc_skeldef_parse(txt, strlen(txt), "t.json", &d));
  assert_int_equal(d->n_joints, 3);
  assert_int_equal(d->joints[2].has_head, 0);
  HFC_ASSERT_NEAR(d->joints[1].dofs[1].axis[0], sqrt(0.5), 1e-15);
  HFC_ASSERT_NEAR(d->joints[1].dofs[0].lo, -10 * M_PI / 180, 1e-15);
  assert_true(isinf(d->joints[1].dofs[1].hi));
  char *json = NULL;
  HFC_ASSERT_OK(hfc_skeldef_encode(d, &json));
  HFC_ASSERT_OK(hfc_skeldef_parse(json, strlen(json), "re.json", &e));
  free(json);
  assert_int_equal(e->n_joints, 3);
  for (size_t j = 0; j < 3; j++) {
    assert_string_equal(e->joints[j].name, d->joints[j].name);
    assert_int_equal(e->joints[j].parent, d->joints[j].parent);
    assert_int_equal(e->joints[j].has_head, d->joints[j].has_head);
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(e->joints[j].head[k], d->joints[j].head[k], 0.0);
    for (int k = 0; k < 9; k++)
      HFC_ASSERT_NEAR(e->joints[j].rotation[k], d->joints[j].rotation[k], 0.0);
    assert_int_equal(e->joints[j].n_dofs, d->joints[j].n_dofs);
    for (uint32_t k = 0; k < d->joints[j].n_dofs; k++) {
      if (isfinite(d->joints[j].dofs[k].lo))
        HFC_ASSERT_NEAR(e->joints[j].dofs[k].lo, d->joints[j].dofs[k].lo, 1e-15);
      else
        assert_true(e->joints[j].dofs[k].lo == d->joints[j].dofs[k].lo);
      for (int a = 0; a < 3; a++)
        HFC_ASSERT_NEAR(e->joints[j].dofs[k].axis[a], d->joints[j].dofs[k].axis[a], 1e-15); /* renormalised on reading */
    }
  }
  /* No head for b: the skeleton needs a fit first. */
  hfc_skeleton s;
  HFC_ASSERT_FAILS_WITH(hfc_skeldef_to_skeleton(d, "t.json", &s, NULL), "joint 'b' has no position");
  hfc_skeldef_free(d);
  hfc_skeldef_free(e);

  /* skeleton -> definition -> skeleton keeps rest_local. */
  HFC_ASSERT_OK(hfc_skeldef_builtin("body", NULL, &d));
  hfc_skeleton s1, s2;
  HFC_ASSERT_OK(hfc_skeldef_to_skeleton(d, "body", &s1, NULL));
  HFC_ASSERT_OK(hfc_skeldef_from_skeleton(&s1, NULL, "body", &e));
  HFC_ASSERT_OK(hfc_skeldef_to_skeleton(e, "body2", &s2, NULL));
  for (size_t i = 0; i < 16 * s1.n_joints; i++)
    HFC_ASSERT_NEAR(s2.rest_local[i], s1.rest_local[i], 1e-12);
  hfc_skeleton_clear(&s1);
  hfc_skeleton_clear(&s2);
  hfc_skeldef_free(d);
  hfc_skeldef_free(e);
}

static void test_parse_errors(void **state) {
  (void)state;
  struct {
    const char *txt, *needle;
  } cases[] = {
      {"{\"joints\": [{\"name\": \"a\"}, {\"name\": \"a\", \"parent\": \"a\"}]}", "duplicate name 'a'"},
      {"{\"joints\": [{\"name\": \"a\", \"parent\": \"b\"}]}", "parent 'b' is not an earlier joint"},
      {"{\"joints\": [{\"name\": \"a\"}, {\"name\": \"b\"}]}", "joint 1 ('b') has no parent"},
      {"{\"joints\": [{\"name\": \"a\", \"dofs\": [{\"axis\": \"w\"}]}]}", "is not x, y, z"},
      {"{\"joints\": [{\"name\": \"a\", \"dofs\": [{\"axis\": [0, 0, 0]}]}]}", "zero axis"},
      {"{\"joints\": [{\"name\": \"a\", \"dofs\": [{\"axis\": \"x\", \"lo\": 5, \"hi\": 1}]}]}",
       "lo > hi"},
      {"{\"joints\": [{\"name\": \"a\", \"head\": [1, 2]}]}", "array of 3 numbers"},
      {"{\"joints\": [{\"name\": \"a\", \"rotation\": [1,0,0,0,1,0,0,0,2]}]}", "not a rotation"},
      {"{\"joints\": [{\"name\": \"a\", \"rotation\": [-1,0,0,0,1,0,0,0,1]}]}", "reflection"},
      {"{\"joints\": [", "truncated JSON"},
      {"{\"joints\": []}", "no joints"},
      {"{\"format\": \"x\", \"joints\": [{\"name\": \"a\"}]}", "not \"hifecap-skeleton\""},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    hfc_skeldef *d = NULL;
    HFC_ASSERT_FAILS_WITH(hfc_skeldef_parse(cases[i].txt, strlen(cases[i].txt), "x.json", &d),
                          cases[i].needle);
    assert_null(d);
  }
  hfc_joint_positions *p = NULL;
  const char *j1 = "{\"joints\": {\"a\": [1, 2]}}";
  HFC_ASSERT_FAILS_WITH(hfc_joint_positions_parse(j1, strlen(j1), "j.json", &p), "[x, y, z]");
  const char *j2 = "{\"joints\": {\"a\": [1, 2, 3, 2]}}";
  HFC_ASSERT_FAILS_WITH(hfc_joint_positions_parse(j2, strlen(j2), "j.json", &p), "confidence 2");
}

static void apply_sim(double s, const double R[9], const double t[3], const double x[3],
                      double out[3]) {
  for (int k = 0; k < 3; k++)
    out[k] = s * (R[3 * k] * x[0] + R[3 * k + 1] * x[1] + R[3 * k + 2] * x[2]) + t[k];
}

/* Joints given for a few joints moved by a known similarity: the template places the rest. */
static void test_fit_similarity(void **state) {
  (void)state;
  hfc_skeldef *tmpl = NULL, *d = NULL;
  HFC_ASSERT_OK(hfc_skeldef_builtin("body", NULL, &tmpl));
  HFC_ASSERT_OK(hfc_skeldef_clone(tmpl, &d));
  double a = 0.5, s = 1.1;
  double R[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)}, t[3] = {0.3, 0.9, -0.2};
  const char *given[] = {"pelvis", "head", "l_wrist", "r_ankle"};
  char txt[2048] = "{\"joints\": {";
  for (int g = 0; g < 4; g++) {
    double x[3];
    apply_sim(s, R, t, tmpl->joints[hfc_skeldef_find(tmpl, given[g])].head, x);
    char e[256];
    snprintf(e, sizeof e, "%s\"%s\": [%.17g, %.17g, %.17g]", g ? ", " : "", given[g], x[0], x[1],
             x[2]);
    strcat(txt, e);
  }
  strcat(txt, ", \"nosuch\": [0, 0, 0]}}");
  hfc_joint_positions *jp = NULL;
  HFC_ASSERT_OK(hfc_joint_positions_parse(txt, strlen(txt), "j.json", &jp));
  hfc_skelfit_report rep;
  HFC_ASSERT_OK(hfc_skelfit_fit(d, jp, "j.json", NULL, &rep));
  assert_int_equal(rep.n_given, 4);
  assert_int_equal(rep.n_unknown, 1);
  assert_int_equal(rep.n_placed, 44);
  HFC_ASSERT_NEAR(rep.scale, s, 1e-9);
  for (size_t j = 0; j < d->n_joints; j++) {
    double x[3];
    apply_sim(s, R, t, tmpl->joints[j].head, x);
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(d->joints[j].head[k], x[k], 1e-9);
  }
  hfc_joint_positions_free(jp);
  hfc_skeldef_free(d);

  /* One joint: translation only. */
  HFC_ASSERT_OK(hfc_skeldef_clone(tmpl, &d));
  const char *one = "{\"joints\": {\"pelvis\": [1, 2, 3]}}";
  HFC_ASSERT_OK(hfc_joint_positions_parse(one, strlen(one), "j.json", &jp));
  HFC_ASSERT_OK(hfc_skelfit_fit(d, jp, "j.json", NULL, &rep));
  const double *p0 = tmpl->joints[0].head;
  for (size_t j = 0; j < d->n_joints; j++)
    for (int k = 0; k < 3; k++) {
      double want = tmpl->joints[j].head[k] + (k == 0 ? 1 : k == 1 ? 2 : 3) - p0[k];
      HFC_ASSERT_NEAR(d->joints[j].head[k], want, 1e-12);
    }
  hfc_joint_positions_free(jp);
  hfc_skeldef_free(d);
  hfc_skeldef_free(tmpl);
}

/* Closed cylinder along +y (radius 0.2, y in 0..2, 24 sides). */
static hfc_mesh *cylinder(void) {
  int nr = 21, ns = 24;
  size_t nv = (size_t)nr * ns + 2, nf = (size_t)(nr - 1) * ns + 2 * (size_t)ns;
  size_t nc = 4 * (size_t)(nr - 1) * ns + 6 * (size_t)ns;
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(nv, nf, nc, 0, &m));
  for (int i = 0; i < nr; i++)
    for (int j = 0; j < ns; j++) {
      size_t v = (size_t)i * ns + j;
      m->positions[3 * v] = (float)(0.2 * cos(2 * M_PI * j / ns));
      m->positions[3 * v + 1] = (float)(2.0 * i / (nr - 1));
      m->positions[3 * v + 2] = (float)(0.2 * sin(2 * M_PI * j / ns));
    }
  size_t bot = (size_t)nr * ns, top = bot + 1;
  m->positions[3 * top + 1] = 2.0f;
  size_t f = 0, c = 0;
  for (int i = 0; i + 1 < nr; i++)
    for (int j = 0; j < ns; j++) {
      uint32_t a = (uint32_t)(i * ns + j), b = (uint32_t)(i * ns + (j + 1) % ns);
      uint32_t q[4] = {a, a + (uint32_t)ns, b + (uint32_t)ns, b};
      memcpy(m->face_vertices + c, q, sizeof q);
      c += 4;
      m->face_offsets[++f] = (uint32_t)c;
    }
  for (int j = 0; j < ns; j++) {
    uint32_t t0[3] = {(uint32_t)bot, (uint32_t)j, (uint32_t)((j + 1) % ns)};
    uint32_t t1[3] = {(uint32_t)top, (uint32_t)((nr - 1) * ns + (j + 1) % ns),
                      (uint32_t)((nr - 1) * ns + j)};
    memcpy(m->face_vertices + c, t0, sizeof t0);
    c += 3;
    m->face_offsets[++f] = (uint32_t)c;
    memcpy(m->face_vertices + c, t1, sizeof t1);
    c += 3;
    m->face_offsets[++f] = (uint32_t)c;
  }
  return m;
}

static void test_refine(void **state) {
  (void)state;
  const char *txt =
      "{\"joints\": [{\"name\": \"a\", \"head\": [0.08, 0.5, -0.05]}, {\"name\": \"b\", "
      "\"parent\": \"a\", \"head\": [0.08, 1.0, -0.05]}, {\"name\": \"c\", \"parent\": \"b\", "
      "\"head\": [0.6, 1.5, 0.0]}]}";
  hfc_skeldef *d = NULL;
  HFC_ASSERT_OK(hfc_skeldef_parse(txt, strlen(txt), "t.json", &d));
  hfc_mesh *m = cylinder();
  hfc_skelfit_report rep = {0};
  HFC_ASSERT_OK(hfc_skelfit_refine(d, m, NULL, &rep));
  assert_int_equal(rep.n_outside, 1); /* c */
  /* a and b centre on the axis (the cross-section is the 24-gon around it). */
  for (int j = 0; j < 2; j++) {
    HFC_ASSERT_NEAR(d->joints[j].head[0], 0.0, 1e-3);
    HFC_ASSERT_NEAR(d->joints[j].head[2], 0.0, 1e-3);
  }
  HFC_ASSERT_NEAR(d->joints[0].head[1], 0.5, 0.02);
  assert_true(rep.n_refined >= 2);
  hfc_meshbvh *b = NULL;
  HFC_ASSERT_OK(hfc_meshbvh_from_mesh(m, "cyl", &b));
  for (size_t j = 0; j < 3; j++) assert_true(hfc_meshbvh_inside(b, d->joints[j].head));
  printf("refine: c moved to (%.3f, %.3f, %.3f), %zu centred, max move %.3f\n", d->joints[2].head[0],
         d->joints[2].head[1], d->joints[2].head[2], rep.n_refined, rep.max_refine_move);
  hfc_meshbvh_free(b);
  hfc_mesh_free(m);
  hfc_skeldef_free(d);
}

static void test_makehuman_templates(void **state) {
  (void)state;
  const char *data = hfc_test_data_dir();
  if (!data) skip();
  char dir[1024];
  snprintf(dir, sizeof dir, "%s/makehuman", data);
  hfc_skeldef *d = NULL;
  HFC_ASSERT_OK(hfc_skeldef_builtin("cmu_mb", dir, &d));
  assert_int_equal(d->n_joints, 31);
  for (size_t j = 0; j < d->n_joints; j++) {
    assert_true(d->joints[j].has_tail && d->joints[j].has_head);
    assert_int_equal(d->joints[j].n_dofs, 3);
  }
  /* Heights in metres: the MakeHuman figure spans about -0.82 .. 0.85. */
  int32_t head = hfc_skeldef_find(d, "Head");
  assert_true(head > 0);
  assert_true(d->joints[head].head[1] > 0.55 && d->joints[head].head[1] < 0.8);
  hfc_skeldef_free(d);
  HFC_ASSERT_FAILS_WITH(hfc_skeldef_builtin("cmu_mb", NULL, &d), "MakeHuman asset folder");
  HFC_ASSERT_FAILS_WITH(hfc_skeldef_builtin("nosuch", dir, &d), "not a built-in template");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_body_template),   cmocka_unit_test(test_roundtrip),
      cmocka_unit_test(test_parse_errors),    cmocka_unit_test(test_fit_similarity),
      cmocka_unit_test(test_refine),          cmocka_unit_test(test_makehuman_templates),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
