/* Forward kinematics (character/hfc_fk.h): Rodrigues rotation and its derivative near and away
 * from 0, the exact conventions of hfc_character.h on a hand-checked chain, the rest pose, and
 * central finite-difference checks of the VJP by theta, alpha and t. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_fk.h"
#include "core/hfc_error.h"
#include "hfc_test_character.h"

#define FD_H 1e-6

static void test_rodrigues_value(void **state) {
  (void)state;
  /* 90 degrees about z maps x to y. */
  double w[3] = {0, 0, M_PI / 2}, R[9];
  hfc_fk_rodrigues(w, R);
  HFC_ASSERT_NEAR(R[3], 1.0, 1e-15);
  HFC_ASSERT_NEAR(R[0], 0.0, 1e-15);
  HFC_ASSERT_NEAR(R[1], -1.0, 1e-15);
  HFC_ASSERT_NEAR(R[8], 1.0, 1e-15);
  /* Orthonormal on both sides of the series switch (|w| = 0.05), continuous across it. */
  double lo[3] = {0.0499999999, 0, 0}, hi[3] = {0.0500000001, 0, 0}, Rl[9], Rh[9];
  hfc_fk_rodrigues(lo, Rl);
  hfc_fk_rodrigues(hi, Rh);
  for (int i = 0; i < 9; i++) HFC_ASSERT_NEAR(Rl[i], Rh[i], 1e-9);
  HFC_ASSERT_NEAR(Rl[7], sin(0.0499999999), 1e-16);
  HFC_ASSERT_NEAR(Rl[4], cos(0.0499999999), 1e-16);
  double z[3] = {0, 0, 0};
  hfc_fk_rodrigues(z, R);
  for (int i = 0; i < 9; i++) HFC_ASSERT_NEAR(R[i], i % 4 == 0 ? 1.0 : 0.0, 0.0);
}

/* FD check of hfc_fk_rodrigues_vjp at w with a random cotangent; returns the relative error. */
static double rodrigues_fd(const double w[3], uint64_t *s) {
  double G[9], an[3] = {0, 0, 0}, fd[3];
  for (int i = 0; i < 9; i++) G[i] = hfc_tc_range(s, -1, 1);
  hfc_fk_rodrigues_vjp(w, G, an);
  /* Near 0 a relative step would vanish; the series makes an absolute step safe. */
  for (int a = 0; a < 3; a++) {
    double wp[3] = {w[0], w[1], w[2]}, wm[3] = {w[0], w[1], w[2]}, Rp[9], Rm[9];
    wp[a] += FD_H, wm[a] -= FD_H;
    hfc_fk_rodrigues(wp, Rp);
    hfc_fk_rodrigues(wm, Rm);
    double acc = 0.0;
    for (int i = 0; i < 9; i++) acc += G[i] * (Rp[i] - Rm[i]);
    fd[a] = acc / (2 * FD_H);
  }
  return hfc_tc_rel_err(an, fd, 3);
}

static void test_rodrigues_gradient(void **state) {
  (void)state;
  uint64_t s = 11;
  const double cases[][3] = {{0, 0, 0},          {1e-9, -2e-9, 3e-9}, {1e-4, 2e-4, -1e-4},
                             {0.03, 0.02, 0.01}, {0.3, -0.7, 0.2},    {1.5, 1.0, -2.0},
                             {0, 0, 3.1},        {0.05, 0, 0}};
  double worst = 0.0;
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    double e = rodrigues_fd(cases[c], &s);
    if (e > worst) worst = e;
    assert_true(e < 1e-6);
  }
  printf("rodrigues VJP: max relative error %.2e (8 cases incl. w = 0)\n", worst);
}

static void test_chain_conventions(void **state) {
  (void)state;
  /* root at (1, 0, 0) with a z dof; child offset (1, 0, 0) with an x dof. */
  hfc_skeleton s;
  HFC_ASSERT_OK(hfc_skeleton_alloc(&s, 2, 2));
  strcpy(s.names[0], "root");
  strcpy(s.names[1], "child");
  s.parents[1] = 0;
  s.rest_local[3] = 1.0;
  s.rest_local[16 + 3] = 1.0;
  s.dofs[0] = (hfc_dof){{0, 0, 1}, -INFINITY, INFINITY};
  s.dofs[1] = (hfc_dof){{1, 0, 0}, -INFINITY, INFINITY};
  s.dof_offsets[1] = 1;
  s.dof_offsets[2] = 2;
  hfc_fk *fk = NULL;
  HFC_ASSERT_OK(hfc_fk_create(&s, &fk));
  double theta[2] = {M_PI / 2, M_PI / 2}, t[3] = {0, 0, 5}, alpha[3] = {0, 0, 0};
  hfc_fk_eval(fk, theta, alpha, t);
  const double *G = hfc_fk_global(fk), *M = hfc_fk_skinning(fk);
  /* G_0 = T(0,0,5) T(1,0,0) Rz(90); child origin = G_0 (1, 0, 0) = (1, 1, 5). */
  HFC_ASSERT_NEAR(G[16 + 3], 1.0, 1e-15);
  HFC_ASSERT_NEAR(G[16 + 7], 1.0, 1e-15);
  HFC_ASSERT_NEAR(G[16 + 11], 5.0, 1e-15);
  /* Child's local y axis: Rz(90) Rx(90) e_y = Rz(90) e_z = e_z. */
  HFC_ASSERT_NEAR(G[16 + 1], 0.0, 1e-15);
  HFC_ASSERT_NEAR(G[16 + 9], 1.0, 1e-15);
  /* M_1 maps the child's rest origin (2, 0, 0) to its posed origin. */
  double x[3] = {2, 0, 0}, y[3];
  for (int r = 0; r < 3; r++)
    y[r] = M[16 + 4 * r] * x[0] + M[16 + 4 * r + 1] * x[1] + M[16 + 4 * r + 2] * x[2] +
           M[16 + 4 * r + 3];
  HFC_ASSERT_NEAR(y[0], 1.0, 1e-15);
  HFC_ASSERT_NEAR(y[1], 1.0, 1e-15);
  HFC_ASSERT_NEAR(y[2], 5.0, 1e-15);
  /* alpha rotates about the world origin, before the root's rest offset. */
  double a2[3] = {0, 0, M_PI};
  hfc_fk_eval(fk, NULL, a2, NULL);
  HFC_ASSERT_NEAR(G[3], -1.0, 1e-15);
  HFC_ASSERT_NEAR(G[16 + 3], -2.0, 1e-15);
  hfc_fk_free(fk);
  hfc_skeleton_clear(&s);
}

static void test_rest_pose(void **state) {
  (void)state;
  uint64_t st = 5;
  hfc_skeleton s;
  assert_int_equal(hfc_tc_skeleton(&st, 40, 3, &s), 0);
  hfc_fk *fk = NULL;
  HFC_ASSERT_OK(hfc_fk_create(&s, &fk));
  hfc_fk_eval(fk, NULL, NULL, NULL);
  const double *G = hfc_fk_global(fk), *M = hfc_fk_skinning(fk), *B = hfc_fk_rest(fk);
  double worst = 0.0;
  for (size_t j = 0; j < s.n_joints; j++)
    for (int e = 0; e < 16; e++) {
      double dm = fabs(M[16 * j + e] - (e % 5 == 0 ? 1.0 : 0.0)),
             dg = fabs(G[16 * j + e] - B[16 * j + e]);
      if (dm > worst) worst = dm;
      HFC_ASSERT_NEAR(dg, 0.0, 1e-14);
    }
  printf("rest pose: max |M_j - I| = %.2e over 40 joints\n", worst);
  assert_true(worst < 1e-12);
  hfc_fk_free(fk);
  hfc_skeleton_clear(&s);
}

/* L = <rG, G> + <rM, M> over rows 0..2 of every joint. */
static double fk_loss(hfc_fk *fk, size_t nj, const double *theta, const double *alpha,
                      const double *t, const double *rG, const double *rM) {
  hfc_fk_eval(fk, theta, alpha, t);
  const double *G = hfc_fk_global(fk), *M = hfc_fk_skinning(fk);
  double L = 0.0;
  for (size_t e = 0; e < 16 * nj; e++)
    if (e % 16 < 12) L += rG[e] * G[e] + rM[e] * M[e];
  return L;
}

static void test_fk_gradient(void **state) {
  (void)state;
  double worst = 0.0;
  for (uint64_t seed = 1; seed <= 4; seed++) {
    uint64_t st = seed;
    hfc_skeleton s;
    assert_int_equal(hfc_tc_skeleton(&st, 12, 3, &s), 0);
    size_t nj = s.n_joints, nd = s.n_dofs;
    hfc_fk *fk = NULL;
    HFC_ASSERT_OK(hfc_fk_create(&s, &fk));
    double *theta = calloc(nd, sizeof *theta), *gth = calloc(nd, sizeof *gth),
           *fth = calloc(nd, sizeof *fth), *rG = calloc(16 * nj, sizeof *rG),
           *rM = calloc(16 * nj, sizeof *rM);
    assert_non_null(theta && gth && fth && rG && rM);
    double alpha[3], t[3], ga[3] = {0}, gt[3] = {0}, fa[3], ft[3];
    for (size_t d = 0; d < nd; d++) theta[d] = hfc_tc_range(&st, -1.5, 1.5);
    for (int a = 0; a < 3; a++)
      alpha[a] = hfc_tc_range(&st, -1, 1), t[a] = hfc_tc_range(&st, -1, 1);
    for (size_t e = 0; e < 16 * nj; e++)
      rG[e] = hfc_tc_range(&st, -1, 1), rM[e] = hfc_tc_range(&st, -1, 1);
    /* One VJP from dG and dM together. */
    fk_loss(fk, nj, theta, alpha, t, rG, rM);
    hfc_fk_vjp(fk, rG, rM, gth, ga, gt);
    for (size_t d = 0; d < nd; d++) {
      double keep = theta[d];
      theta[d] = keep + FD_H;
      double lp = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      theta[d] = keep - FD_H;
      double lm = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      theta[d] = keep;
      fth[d] = (lp - lm) / (2 * FD_H);
    }
    for (int a = 0; a < 3; a++) {
      double keep = alpha[a];
      alpha[a] = keep + FD_H;
      double lp = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      alpha[a] = keep - FD_H;
      double lm = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      alpha[a] = keep;
      fa[a] = (lp - lm) / (2 * FD_H);
      keep = t[a];
      t[a] = keep + FD_H;
      lp = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      t[a] = keep - FD_H;
      lm = fk_loss(fk, nj, theta, alpha, t, rG, rM);
      t[a] = keep;
      ft[a] = (lp - lm) / (2 * FD_H);
    }
    double e1 = hfc_tc_rel_err(gth, fth, nd), e2 = hfc_tc_rel_err(ga, fa, 3),
           e3 = hfc_tc_rel_err(gt, ft, 3);
    assert_true(e1 < 1e-6);
    assert_true(e2 < 1e-6);
    assert_true(e3 < 1e-6);
    worst = fmax(worst, fmax(e1, fmax(e2, e3)));
    /* The VJP accumulates: a second call doubles the gradient. */
    hfc_fk_eval(fk, theta, alpha, t);
    double g1 = gth[0];
    hfc_fk_vjp(fk, rG, rM, gth, NULL, NULL);
    HFC_ASSERT_NEAR(gth[0], 2 * g1, 1e-12 * fabs(g1) + 1e-300);
    free(theta), free(gth), free(fth), free(rG), free(rM);
    hfc_fk_free(fk);
    hfc_skeleton_clear(&s);
  }
  printf(
      "FK VJP (theta, alpha, t from dG and dM; 4 random 12-joint trees): max relative error "
      "%.2e\n",
      worst);
}

static void test_fk_rejects(void **state) {
  (void)state;
  hfc_skeleton s;
  HFC_ASSERT_OK(hfc_skeleton_alloc(&s, 2, 0));
  strcpy(s.names[0], "a");
  strcpy(s.names[1], "b");
  s.parents[1] = 0;
  s.rest_local[16] = 0.0; /* singular rest transform of joint 1 */
  s.rest_local[16 + 5] = 0.0;
  hfc_fk *fk = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_fk_create(&s, &fk), "singular");
  assert_null(fk);
  s.parents[1] = 1;
  HFC_ASSERT_FAILS_WITH(hfc_fk_create(&s, &fk), "parent");
  hfc_skeleton_clear(&s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rodrigues_value),   cmocka_unit_test(test_rodrigues_gradient),
      cmocka_unit_test(test_chain_conventions), cmocka_unit_test(test_rest_pose),
      cmocka_unit_test(test_fk_gradient),       cmocka_unit_test(test_fk_rejects),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
