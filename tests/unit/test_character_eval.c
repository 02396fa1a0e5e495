/* The full character map (character/hfc_character_eval.h): rest pose reproduces the mesh, a rigid
 * root motion moves it rigidly (normals too), finite-difference checks of the whole VJP by every
 * parameter group (theta, alpha, t, A, T, d, beta; from Y and from the landmarks) for DQS and LBS,
 * skipped work for unwanted gradients, bitwise determinism across thread counts, and one run at
 * the benchmark's size. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "character/hfc_character_eval.h"
#include "character/hfc_fk.h"
#include "core/hfc_error.h"
#include "core/hfc_threads.h"
#include "hfc_test_character.h"

#define FD_H 1e-6

static const hfc_test_character_size SMALL = {.n_vertices = 60,
                                              .n_joints = 9,
                                              .n_influences = 4,
                                              .n_nodes = 10,
                                              .n_vertex_nodes = 4,
                                              .n_landmarks = 6,
                                              .n_blendshapes = 3,
                                              .max_joint_dofs = 3};

/* Parameter and gradient arrays sized for one character. */
typedef struct {
  size_t nd, nn, nv, nb, nl;
  double *theta, alpha[3], t[3], *A, *T, *d, *beta;
} vec;

static void vec_alloc(const hfc_character *c, vec *v) {
  memset(v, 0, sizeof *v);
  v->nd = c->skeleton.n_dofs, v->nn = c->n_nodes, v->nv = c->mesh->n_vertices;
  v->nb = c->n_blendshapes, v->nl = c->n_landmarks;
  v->theta = calloc(v->nd + 1, sizeof(double));
  v->A = calloc(3 * v->nn + 1, sizeof(double));
  v->T = calloc(3 * v->nn + 1, sizeof(double));
  v->d = calloc(3 * v->nv, sizeof(double));
  v->beta = calloc(v->nb + 1, sizeof(double));
  assert_true(v->theta && v->A && v->T && v->d && v->beta);
}
static void vec_free(vec *v) { free(v->theta), free(v->A), free(v->T), free(v->d), free(v->beta); }
static void vec_random(vec *v, uint64_t *s) {
  for (size_t e = 0; e < v->nd; e++) v->theta[e] = hfc_tc_range(s, -1, 1);
  for (int a = 0; a < 3; a++)
    v->alpha[a] = hfc_tc_range(s, -1, 1), v->t[a] = hfc_tc_range(s, -1, 1);
  for (size_t e = 0; e < 3 * v->nn; e++)
    v->A[e] = hfc_tc_range(s, -0.6, 0.6), v->T[e] = hfc_tc_range(s, -0.1, 0.1);
  for (size_t e = 0; e < 3 * v->nv; e++) v->d[e] = hfc_tc_range(s, -0.05, 0.05);
  for (size_t e = 0; e < v->nb; e++) v->beta[e] = hfc_tc_range(s, -1, 1);
}
static hfc_character_params vec_params(vec *v) {
  return (hfc_character_params){v->theta, v->alpha, v->t, v->A, v->T, v->d, v->beta};
}
static hfc_character_grads vec_grads(vec *v) {
  return (hfc_character_grads){v->theta, v->alpha, v->t, v->A, v->T, v->d, v->beta};
}

static double eval_loss(hfc_character_eval *ev, vec *p, const double *rY, const double *rL) {
  hfc_character_params pp = vec_params(p);
  HFC_ASSERT_OK(hfc_character_eval_run(ev, &pp, NULL, NULL));
  const double *Y = hfc_character_eval_vertices(ev), *lm = hfc_character_eval_landmarks(ev);
  double L = 0.0;
  if (rY)
    for (size_t e = 0; e < 3 * p->nv; e++) L += rY[e] * Y[e];
  if (rL)
    for (size_t e = 0; e < 3 * p->nl; e++) L += rL[e] * lm[e];
  return L;
}

/* Central differences of the loss by each element of group g (len) of p; relative error. */
static double check_group(hfc_character_eval *ev, vec *p, double *g, const double *an, size_t len,
                          const double *rY, const double *rL) {
  if (len == 0) return 0.0;
  double *fd = calloc(len, sizeof *fd);
  assert_non_null(fd);
  for (size_t e = 0; e < len; e++) {
    double keep = g[e];
    g[e] = keep + FD_H;
    double lp = eval_loss(ev, p, rY, rL);
    g[e] = keep - FD_H;
    double lm = eval_loss(ev, p, rY, rL);
    g[e] = keep;
    fd[e] = (lp - lm) / (2 * FD_H);
  }
  double err = hfc_tc_rel_err(an, fd, len);
  free(fd);
  return err;
}

static void gradient_check(hfc_skinning_mode mode, const double *use_rY, int use_rL,
                           double *worst_out) {
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(mode == HFC_SKINNING_DQS ? 21 : 22, &SMALL, &c), 0);
  hfc_character_eval_opts opts = {mode};
  hfc_character_eval *ev = NULL;
  HFC_ASSERT_OK(hfc_character_eval_create(c, &opts, &ev));
  uint64_t s = 77;
  vec p, g;
  vec_alloc(c, &p);
  vec_alloc(c, &g);
  vec_random(&p, &s);
  size_t nv = p.nv, nl = p.nl;
  double *rY = calloc(3 * nv, sizeof *rY), *rL = calloc(3 * nl, sizeof *rL);
  assert_true(rY && rL);
  for (size_t e = 0; e < 3 * nv; e++) rY[e] = hfc_tc_range(&s, -1, 1);
  for (size_t e = 0; e < 3 * nl; e++) rL[e] = hfc_tc_range(&s, -1, 1);
  const double *dY = use_rY ? rY : NULL, *dL = use_rL ? rL : NULL;
  eval_loss(ev, &p, dY, dL);
  hfc_character_grads gr = vec_grads(&g);
  HFC_ASSERT_OK(hfc_character_eval_vjp(ev, dY, dL, &gr));
  struct {
    const char *name;
    double *param, *grad;
    size_t len;
  } groups[] = {
      {"theta", p.theta, g.theta, p.nd}, {"alpha", p.alpha, g.alpha, 3}, {"t", p.t, g.t, 3},
      {"A", p.A, g.A, 3 * p.nn},         {"T", p.T, g.T, 3 * p.nn},      {"d", p.d, g.d, 3 * nv},
      {"beta", p.beta, g.beta, p.nb}};
  printf("%s, from %s%s:", mode == HFC_SKINNING_DQS ? "DQS" : "LBS", dY ? "Y" : "",
         dL ? (dY ? " and landmarks" : "landmarks") : "");
  for (size_t k = 0; k < sizeof groups / sizeof groups[0]; k++) {
    double e = check_group(ev, &p, groups[k].param, groups[k].grad, groups[k].len, dY, dL);
    printf(" %s %.1e", groups[k].name, e);
    assert_true(e < 1e-6);
    *worst_out = fmax(*worst_out, e);
  }
  printf("\n");
  free(rY), free(rL);
  vec_free(&p), vec_free(&g);
  hfc_character_eval_free(ev);
  hfc_character_free(c);
}

static void test_gradient_full_map(void **state) {
  (void)state;
  double worst = 0.0, one = 1.0;
  for (int m = 0; m < 2; m++) {
    hfc_skinning_mode mode = m ? HFC_SKINNING_LBS : HFC_SKINNING_DQS;
    gradient_check(mode, &one, 1, &worst);
    gradient_check(mode, &one, 0, &worst);
    gradient_check(mode, NULL, 1, &worst);
  }
  printf("full character map VJP: max relative error %.2e\n", worst);
}

static void test_rest_pose(void **state) {
  (void)state;
  for (int m = 0; m < 2; m++) {
    hfc_character *c = NULL;
    assert_int_equal(hfc_tc_character(5, &SMALL, &c), 0);
    hfc_character_eval_opts opts = {m ? HFC_SKINNING_LBS : HFC_SKINNING_DQS};
    hfc_character_eval *ev = NULL;
    HFC_ASSERT_OK(hfc_character_eval_create(c, &opts, &ev));
    vec p;
    vec_alloc(c, &p); /* all zeros, given explicitly: the same as NULL members */
    size_t nv = p.nv;
    double *Y = calloc(3 * nv, sizeof *Y), lm[3 * 6], worst = 0.0;
    assert_non_null(Y);
    for (int pass = 0; pass < 2; pass++) {
      hfc_character_params pp = vec_params(&p);
      HFC_ASSERT_OK(hfc_character_eval_run(ev, pass ? &pp : NULL, Y, lm));
      for (size_t e = 0; e < 3 * nv; e++) worst = fmax(worst, fabs(Y[e] - c->mesh->positions[e]));
    }
    printf("%s rest pose: max |Y - mesh| = %.2e\n", m ? "LBS" : "DQS", worst);
    assert_true(worst < 1e-12);
    double *B = calloc(16 * c->skeleton.n_joints, sizeof *B);
    assert_non_null(B);
    hfc_skeleton_rest_world(&c->skeleton, B);
    for (size_t l = 0; l < c->n_landmarks; l++) {
      const double *b = B + 16 * (size_t)c->landmark_joints[l], *o = c->landmark_offsets + 3 * l;
      for (int r = 0; r < 3; r++)
        HFC_ASSERT_NEAR(lm[3 * l + r],
                        b[4 * r] * o[0] + b[4 * r + 1] * o[1] + b[4 * r + 2] * o[2] + b[4 * r + 3],
                        1e-12);
    }
    free(B), free(Y);
    vec_free(&p);
    hfc_character_eval_free(ev);
    hfc_character_free(c);
  }
}

static void test_rigid_root_motion(void **state) {
  (void)state;
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(6, &SMALL, &c), 0);
  size_t nv = c->mesh->n_vertices;
  double alpha[3] = {0.4, -1.1, 0.7}, t[3] = {0.5, 2.0, -1.0}, R[9];
  hfc_fk_rodrigues(alpha, R);
  double *n0 = calloc(3 * nv, sizeof *n0), *n1 = calloc(3 * nv, sizeof *n1);
  assert_true(n0 && n1);
  for (int m = 0; m < 2; m++) {
    hfc_character_eval_opts opts = {m ? HFC_SKINNING_LBS : HFC_SKINNING_DQS};
    hfc_character_eval *ev = NULL;
    HFC_ASSERT_OK(hfc_character_eval_create(c, &opts, &ev));
    HFC_ASSERT_OK(hfc_character_eval_run(ev, NULL, NULL, NULL));
    hfc_character_eval_normals(ev, n0);
    hfc_character_params p = {.alpha = alpha, .t = t};
    HFC_ASSERT_OK(hfc_character_eval_run(ev, &p, NULL, NULL));
    hfc_character_eval_normals(ev, n1);
    const double *Y = hfc_character_eval_vertices(ev);
    for (size_t i = 0; i < nv; i++) {
      const float *x = c->mesh->positions + 3 * i;
      for (int r = 0; r < 3; r++) {
        HFC_ASSERT_NEAR(Y[3 * i + r],
                        R[3 * r] * x[0] + R[3 * r + 1] * x[1] + R[3 * r + 2] * x[2] + t[r], 1e-12);
        HFC_ASSERT_NEAR(
            n1[3 * i + r],
            R[3 * r] * n0[3 * i] + R[3 * r + 1] * n0[3 * i + 1] + R[3 * r + 2] * n0[3 * i + 2],
            1e-12);
      }
      HFC_ASSERT_NEAR(
          n0[3 * i] * n0[3 * i] + n0[3 * i + 1] * n0[3 * i + 1] + n0[3 * i + 2] * n0[3 * i + 2],
          1.0, 1e-12);
    }
    hfc_character_eval_free(ev);
  }
  free(n0), free(n1);
  hfc_character_free(c);
}

static void test_subsets_and_errors(void **state) {
  (void)state;
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(8, &SMALL, &c), 0);
  hfc_character_eval *ev = NULL;
  HFC_ASSERT_OK(hfc_character_eval_create(c, NULL, &ev));
  vec p, g, h;
  vec_alloc(c, &p), vec_alloc(c, &g), vec_alloc(c, &h);
  hfc_character_grads gr = vec_grads(&g);
  HFC_ASSERT_FAILS_WITH(hfc_character_eval_vjp(ev, NULL, NULL, &gr), "before");
  uint64_t s = 3;
  vec_random(&p, &s);
  double *rY = calloc(3 * p.nv, sizeof *rY);
  assert_non_null(rY);
  for (size_t e = 0; e < 3 * p.nv; e++) rY[e] = hfc_tc_range(&s, -1, 1);
  hfc_character_params pp = vec_params(&p);
  HFC_ASSERT_OK(hfc_character_eval_run(ev, &pp, NULL, NULL));
  HFC_ASSERT_OK(hfc_character_eval_vjp(ev, rY, NULL, &gr));
  /* One group at a time gives the same numbers (outputs are overwritten, not accumulated). */
  hfc_character_grads only[4] = {{.theta = h.theta}, {.A = h.A}, {.beta = h.beta}, {.d = h.d}};
  for (int k = 0; k < 4; k++) {
    HFC_ASSERT_OK(hfc_character_eval_vjp(ev, rY, NULL, &only[k]));
    HFC_ASSERT_OK(hfc_character_eval_vjp(ev, rY, NULL, &only[k]));
  }
  for (size_t e = 0; e < p.nd; e++) HFC_ASSERT_NEAR(h.theta[e], g.theta[e], 0.0);
  for (size_t e = 0; e < 3 * p.nn; e++) HFC_ASSERT_NEAR(h.A[e], g.A[e], 0.0);
  for (size_t e = 0; e < p.nb; e++) HFC_ASSERT_NEAR(h.beta[e], g.beta[e], 0.0);
  for (size_t e = 0; e < 3 * p.nv; e++) HFC_ASSERT_NEAR(h.d[e], g.d[e], 0.0);
  /* Nothing in, zeros out. */
  HFC_ASSERT_OK(hfc_character_eval_vjp(ev, NULL, NULL, &gr));
  for (size_t e = 0; e < p.nd; e++) HFC_ASSERT_NEAR(g.theta[e], 0.0, 0.0);
  for (size_t e = 0; e < 3 * p.nv; e++) HFC_ASSERT_NEAR(g.d[e], 0.0, 0.0);
  hfc_character_eval_opts bad = {(hfc_skinning_mode)7};
  hfc_character_eval *ev2 = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_character_eval_create(c, &bad, &ev2), "skinning mode");
  c->skin_weights[0] += 0.5f;
  HFC_ASSERT_FAILS_WITH(hfc_character_eval_create(c, NULL, &ev2), "random8: vertex 0 skin weights");
  assert_null(ev2);
  free(rY);
  vec_free(&p), vec_free(&g), vec_free(&h);
  hfc_character_eval_free(ev);
  hfc_character_free(c);
}

/* Y and every gradient of one evaluation, concatenated (caller frees). */
static double *run_all(hfc_character_eval *ev, vec *p, vec *g, const double *rY, const double *rL,
                       size_t *n) {
  hfc_character_params pp = vec_params(p);
  HFC_ASSERT_OK(hfc_character_eval_run(ev, &pp, NULL, NULL));
  hfc_character_grads gr = vec_grads(g);
  HFC_ASSERT_OK(hfc_character_eval_vjp(ev, rY, rL, &gr));
  *n = 3 * p->nv + p->nd + 6 + 6 * p->nn + 3 * p->nv + p->nb;
  double *out = malloc(*n * sizeof *out), *o = out;
  assert_non_null(out);
#define PUT(src, len) (memcpy(o, (src), (len) * sizeof *o), o += (len))
  PUT(hfc_character_eval_vertices(ev), 3 * p->nv);
  PUT(g->theta, p->nd);
  PUT(g->alpha, 3);
  PUT(g->t, 3);
  PUT(g->A, 3 * p->nn);
  PUT(g->T, 3 * p->nn);
  PUT(g->d, 3 * p->nv);
  PUT(g->beta, p->nb);
#undef PUT
  return out;
}

static void test_threads_deterministic(void **state) {
  (void)state;
  const hfc_test_character_size z = {.n_vertices = 3000,
                                     .n_joints = 30,
                                     .n_influences = 6,
                                     .n_nodes = 200,
                                     .n_vertex_nodes = 6,
                                     .n_landmarks = 10,
                                     .n_blendshapes = 4,
                                     .max_joint_dofs = 3};
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(31, &z, &c), 0);
  int saved = hfc_threads_get();
  for (int m = 0; m < 2; m++) {
    hfc_character_eval_opts opts = {m ? HFC_SKINNING_LBS : HFC_SKINNING_DQS};
    hfc_character_eval *ev = NULL;
    HFC_ASSERT_OK(hfc_character_eval_create(c, &opts, &ev));
    vec p, g;
    vec_alloc(c, &p), vec_alloc(c, &g);
    uint64_t s = 4;
    vec_random(&p, &s);
    double *rY = malloc(3 * p.nv * sizeof *rY), rL[30];
    assert_non_null(rY);
    for (size_t e = 0; e < 3 * p.nv; e++) rY[e] = hfc_tc_range(&s, -1, 1);
    for (int e = 0; e < 30; e++) rL[e] = hfc_tc_range(&s, -1, 1);
    size_t n1, n2;
    hfc_threads_set(1);
    double *a = run_all(ev, &p, &g, rY, rL, &n1);
    hfc_threads_set(3);
    double *b = run_all(ev, &p, &g, rY, rL, &n2);
    assert_int_equal(n1, n2);
    assert_memory_equal(a, b, n1 * sizeof *a);
    free(a), free(b), free(rY);
    vec_free(&p), vec_free(&g);
    hfc_character_eval_free(ev);
  }
  hfc_threads_set(saved);
  hfc_character_free(c);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void test_benchmark_size(void **state) {
  (void)state;
  /* The size of bench/character_eval.sh: one evaluation and VJP must work and be finite; the
   * printed times are information only (no limit: the machine is shared). */
  const hfc_test_character_size z = {.n_vertices = 13380,
                                     .n_joints = 160,
                                     .n_influences = 8,
                                     .n_nodes = 1500,
                                     .n_vertex_nodes = 8,
                                     .n_landmarks = 27,
                                     .n_blendshapes = 0,
                                     .max_joint_dofs = 3};
  hfc_character *c = NULL;
  assert_int_equal(hfc_tc_character(1, &z, &c), 0);
  hfc_character_eval *ev = NULL;
  HFC_ASSERT_OK(hfc_character_eval_create(c, NULL, &ev));
  vec p, g;
  vec_alloc(c, &p), vec_alloc(c, &g);
  HFC_ASSERT_OK(hfc_character_eval_run(ev, NULL, NULL, NULL));
  const double *Y = hfc_character_eval_vertices(ev);
  double worst = 0.0;
  for (size_t e = 0; e < 3 * p.nv; e++) worst = fmax(worst, fabs(Y[e] - c->mesh->positions[e]));
  assert_true(worst < 1e-12);
  uint64_t s = 2;
  vec_random(&p, &s);
  double *rY = malloc(3 * p.nv * sizeof *rY);
  assert_non_null(rY);
  for (size_t e = 0; e < 3 * p.nv; e++) rY[e] = hfc_tc_range(&s, -1, 1);
  hfc_character_params pp = vec_params(&p);
  hfc_character_grads gr = vec_grads(&g);
  double t0 = now_s();
  HFC_ASSERT_OK(hfc_character_eval_run(ev, &pp, NULL, NULL));
  double t1 = now_s();
  HFC_ASSERT_OK(hfc_character_eval_vjp(ev, rY, NULL, &gr));
  double t2 = now_s();
  double sum = 0.0;
  for (size_t e = 0; e < p.nd; e++) sum += fabs(g.theta[e]);
  for (size_t e = 0; e < 3 * p.nn; e++) sum += fabs(g.A[e]);
  assert_true(isfinite(sum) && sum > 0.0);
  printf(
      "13380 vertices, 160 joints, 8 influences, 1500 nodes (DQS, %d thread(s)): eval %.2f ms, "
      "VJP %.2f ms (one cold call each)\n",
      hfc_threads_get(), 1e3 * (t1 - t0), 1e3 * (t2 - t1));
  free(rY);
  vec_free(&p), vec_free(&g);
  hfc_character_eval_free(ev);
  hfc_character_free(c);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rest_pose),
      cmocka_unit_test(test_rigid_root_motion),
      cmocka_unit_test(test_gradient_full_map),
      cmocka_unit_test(test_subsets_and_errors),
      cmocka_unit_test(test_threads_deterministic),
      cmocka_unit_test(test_benchmark_size),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
