/* Canonical-pose deformations (character/hfc_deform.h): finite-difference checks of the
 * blendshape, embedded-deformation and node-rotation Jacobians, and the identity at rest. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_deform.h"
#include "hfc_test_character.h"

#define FD_H 1e-6
#define NV 30
#define NN 7
#define NS 4

typedef struct {
  int32_t nodes[NV * NS];
  double w[NV * NS], g[3 * NN], A[3 * NN], T[3 * NN], x[3 * NV], r[3 * NV];
} ed_case;

static void make_case(uint64_t seed, ed_case *k) {
  uint64_t s = seed;
  float wf[NV * NS];
  hfc_tc_table(&s, NV, NS, NN, k->nodes, wf);
  for (size_t i = 0; i < NV; i++) {
    double sum = 0.0;
    for (size_t m = 0; m < NS; m++) sum += wf[i * NS + m];
    for (size_t m = 0; m < NS; m++) k->w[i * NS + m] = wf[i * NS + m] / sum;
  }
  for (size_t e = 0; e < 3 * NN; e++)
    k->g[e] = hfc_tc_range(&s, -1, 1), k->A[e] = hfc_tc_range(&s, -1, 1),
    k->T[e] = hfc_tc_range(&s, -0.2, 0.2);
  for (size_t e = 0; e < 3 * NV; e++)
    k->x[e] = hfc_tc_range(&s, -1, 1), k->r[e] = hfc_tc_range(&s, -1, 1);
}

static double ed_loss(const ed_case *k) {
  double R[9 * NN], y[3 * NV], L = 0.0;
  hfc_deform_node_rotations(NN, k->A, R);
  hfc_deform_embedded(NV, NS, k->nodes, k->w, k->g, R, k->T, k->x, y);
  for (size_t e = 0; e < 3 * NV; e++) L += k->r[e] * y[e];
  return L;
}

static void fd(ed_case *k, double *v, size_t n, double *out) {
  for (size_t e = 0; e < n; e++) {
    double keep = v[e];
    v[e] = keep + FD_H;
    double lp = ed_loss(k);
    v[e] = keep - FD_H;
    double lm = ed_loss(k);
    v[e] = keep;
    out[e] = (lp - lm) / (2 * FD_H);
  }
}

static void test_embedded_gradient(void **state) {
  (void)state;
  ed_case k;
  make_case(4, &k);
  double R[9 * NN], dR[9 * NN] = {0}, dA[3 * NN] = {0}, dT[3 * NN] = {0}, dx[3 * NV] = {0};
  double fA[3 * NN], fT[3 * NN], fx[3 * NV];
  hfc_deform_node_rotations(NN, k.A, R);
  hfc_deform_embedded_vjp(NV, NS, k.nodes, k.w, k.g, R, k.x, k.r, dx, dR, dT);
  hfc_deform_node_rotations_vjp(NN, k.A, dR, dA);
  fd(&k, k.A, 3 * NN, fA);
  fd(&k, k.T, 3 * NN, fT);
  fd(&k, k.x, 3 * NV, fx);
  double eA = hfc_tc_rel_err(dA, fA, 3 * NN), eT = hfc_tc_rel_err(dT, fT, 3 * NN),
         ex = hfc_tc_rel_err(dx, fx, 3 * NV);
  printf("embedded deformation VJP: relative error by A %.2e, by T %.2e, by x %.2e\n", eA, eT, ex);
  assert_true(eA < 1e-6);
  assert_true(eT < 1e-6);
  assert_true(ex < 1e-6);
}

static void test_embedded_rest(void **state) {
  (void)state;
  ed_case k;
  make_case(9, &k);
  double R[9 * NN], y[3 * NV];
  hfc_deform_node_rotations(NN, NULL, R);
  hfc_deform_embedded(NV, NS, k.nodes, k.w, k.g, R, NULL, k.x, y);
  for (size_t e = 0; e < 3 * NV; e++) HFC_ASSERT_NEAR(y[e], k.x[e], 1e-15);
  /* One node, weight 1: a rigid motion about the node. */
  int32_t one[NS] = {2, -1, -1, -1};
  double w1[NS] = {1, 0, 0, 0}, A[3 * NN] = {0};
  A[6 + 2] = M_PI / 2;
  hfc_deform_node_rotations(NN, A, R);
  double p[3] = {k.g[6] + 1.0, k.g[7], k.g[8]}, q[3];
  hfc_deform_embedded(1, NS, one, w1, k.g, R, NULL, p, q);
  HFC_ASSERT_NEAR(q[0], k.g[6], 1e-15);
  HFC_ASSERT_NEAR(q[1], k.g[7] + 1.0, 1e-15);
  HFC_ASSERT_NEAR(q[2], k.g[8], 1e-15);
}

static void test_embedded_affine_form(void **state) {
  (void)state;
  ed_case k;
  make_case(12, &k);
  double R[9 * NN], N[12 * NN], y1[3 * NV], y2[3 * NV];
  hfc_deform_node_rotations(NN, k.A, R);
  hfc_deform_embedded(NV, NS, k.nodes, k.w, k.g, R, k.T, k.x, y1);
  hfc_deform_node_affines(NN, k.g, R, k.T, N);
  hfc_deform_embedded_affine(NV, NS, k.nodes, k.w, N, k.x, y2);
  for (size_t e = 0; e < 3 * NV; e++) HFC_ASSERT_NEAR(y2[e], y1[e], 1e-14);
  /* At rest the affine form is the identity to rounding. */
  hfc_deform_node_rotations(NN, NULL, R);
  hfc_deform_node_affines(NN, k.g, R, NULL, N);
  hfc_deform_embedded_affine(NV, NS, k.nodes, k.w, N, k.x, y2);
  for (size_t e = 0; e < 3 * NV; e++) HFC_ASSERT_NEAR(y2[e], k.x[e], 1e-15);
}

static void test_blendshape_gradient(void **state) {
  (void)state;
  /* Two shapes over 5 vertices, one vertex shared. */
  const uint32_t offsets[3] = {0, 3, 5}, verts[5] = {0, 2, 4, 2, 1};
  const float deltas[15] = {0.1f, 0, 0, 0, 0.2f, 0, 0, 0, 0.3f, -0.1f, 0.1f, 0, 0.5f, 0.5f, 0.5f};
  double beta[2] = {0.7, -1.3}, x[15] = {0}, r[15], db[2] = {0, 0}, fb[2];
  uint64_t s = 1;
  for (int e = 0; e < 15; e++) r[e] = hfc_tc_range(&s, -1, 1);
  hfc_deform_blendshapes(2, offsets, verts, deltas, beta, x);
  HFC_ASSERT_NEAR(x[3 * 2 + 1], 0.7 * 0.2f - 1.3 * 0.1f, 1e-15);
  HFC_ASSERT_NEAR(x[3 * 2 + 0], -1.3 * -0.1f, 1e-15);
  HFC_ASSERT_NEAR(x[3 * 1 + 2], -1.3 * 0.5f, 1e-15);
  hfc_deform_blendshapes_vjp(2, offsets, verts, deltas, r, db);
  for (int b = 0; b < 2; b++) {
    double keep = beta[b], xp[15] = {0}, xm[15] = {0}, lp = 0, lm = 0;
    beta[b] = keep + FD_H;
    hfc_deform_blendshapes(2, offsets, verts, deltas, beta, xp);
    beta[b] = keep - FD_H;
    hfc_deform_blendshapes(2, offsets, verts, deltas, beta, xm);
    beta[b] = keep;
    for (int e = 0; e < 15; e++) lp += r[e] * xp[e], lm += r[e] * xm[e];
    fb[b] = (lp - lm) / (2 * FD_H);
  }
  double e = hfc_tc_rel_err(db, fb, 2);
  printf("blendshape VJP: relative error by beta %.2e\n", e);
  assert_true(e < 1e-6);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_embedded_gradient),
      cmocka_unit_test(test_embedded_rest),
      cmocka_unit_test(test_embedded_affine_form),
      cmocka_unit_test(test_blendshape_gradient),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
