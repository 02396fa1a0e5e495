/* Skinning (character/hfc_skinning.h): finite-difference checks of every LBS and DQS Jacobian,
 * exact reproduction of a rigid motion by DQS (with antipodal quaternions), and the twisted
 * cylinder: DQS keeps the volume, LBS collapses it. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_fk.h"
#include "character/hfc_skinning.h"
#include "hfc_test_character.h"

#define FD_H 1e-6
#define NV 40
#define NJ 6
#define NI 4

typedef struct {
  int32_t joints[NV * NI];
  double weights[NV * NI];
  double x[3 * NV], r[3 * NV];
  double M[16 * NJ], Q[8 * NJ];
} skin_case;

static void make_case(uint64_t seed, skin_case *k) {
  uint64_t s = seed;
  float wf[NV * NI];
  hfc_tc_table(&s, NV, NI, NJ, k->joints, wf);
  for (size_t i = 0; i < NV; i++) {
    double sum = 0.0;
    for (size_t m = 0; m < NI; m++) sum += wf[i * NI + m];
    for (size_t m = 0; m < NI; m++) k->weights[i * NI + m] = wf[i * NI + m] / sum;
  }
  for (size_t e = 0; e < 3 * NV; e++)
    k->x[e] = hfc_tc_range(&s, -1, 1), k->r[e] = hfc_tc_range(&s, -1, 1);
  for (size_t j = 0; j < NJ; j++) hfc_tc_rigid(&s, 1.0, k->M + 16 * j);
  hfc_skinning_dq_from_transforms(NJ, k->M, k->Q);
}

static double dot(const double *a, const double *b, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; i++) s += a[i] * b[i];
  return s;
}

enum { LBS, DQS, DQS_OF_M };

/* L = <r, skin(x)> with LBS(M), DQS(Q) or DQS(dq(M)). */
static double loss(const skin_case *k, int which, const double *x, const double *M,
                   const double *Q) {
  double y[3 * NV], Qm[8 * NJ];
  if (which == LBS) {
    hfc_skinning_lbs(NV, NI, k->joints, k->weights, M, x, y);
  } else {
    if (which == DQS_OF_M) {
      hfc_skinning_dq_from_transforms(NJ, M, Qm);
      Q = Qm;
    }
    hfc_skinning_dqs(NV, NI, k->joints, k->weights, Q, x, y, NULL, NULL);
  }
  return dot(k->r, y, 3 * NV);
}

/* Central differences of loss by every element of v (len), perturbed in place. */
static void fd(const skin_case *k, int which, double *x, double *M, double *Q, double *v,
               size_t len, double *out) {
  for (size_t e = 0; e < len; e++) {
    double keep = v[e];
    v[e] = keep + FD_H;
    double lp = loss(k, which, x, M, Q);
    v[e] = keep - FD_H;
    double lm = loss(k, which, x, M, Q);
    v[e] = keep;
    out[e] = (lp - lm) / (2 * FD_H);
  }
}

/* Rows 0..2 of each 4x4: the last row is constant and has no gradient. */
static void drop_last_rows(double *m, size_t nj) {
  for (size_t j = 0; j < nj; j++)
    m[16 * j + 12] = m[16 * j + 13] = m[16 * j + 14] = m[16 * j + 15] = 0.0;
}

static void test_lbs_gradient(void **state) {
  (void)state;
  skin_case k;
  make_case(3, &k);
  /* LBS is linear in M: use a general (non-rigid) affine M. */
  uint64_t s = 99;
  for (size_t e = 0; e < 16 * NJ; e++)
    if (e % 16 < 12) k.M[e] += hfc_tc_range(&s, -0.3, 0.3);
  double dx[3 * NV] = {0}, dM[16 * NJ] = {0}, fx[3 * NV], fM[16 * NJ];
  hfc_skinning_lbs_vjp(NV, NI, k.joints, k.weights, k.M, k.x, k.r, dx, dM);
  fd(&k, LBS, k.x, k.M, k.Q, k.x, 3 * NV, fx);
  fd(&k, LBS, k.x, k.M, k.Q, k.M, 16 * NJ, fM);
  drop_last_rows(fM, NJ);
  double ex = hfc_tc_rel_err(dx, fx, 3 * NV), eM = hfc_tc_rel_err(dM, fM, 16 * NJ);
  printf("LBS VJP: relative error by x %.2e, by M %.2e\n", ex, eM);
  assert_true(ex < 1e-6);
  assert_true(eM < 1e-6);
}

static void test_dqs_gradient(void **state) {
  (void)state;
  double worst = 0.0;
  for (uint64_t seed = 1; seed <= 3; seed++) {
    skin_case k;
    make_case(seed, &k);
    double dx[3 * NV] = {0}, dQ[8 * NJ] = {0}, fx[3 * NV], fQ[8 * NJ];
    hfc_skinning_dqs_vjp(NV, NI, k.joints, k.weights, k.Q, k.x, k.r, dx, dQ);
    fd(&k, DQS, k.x, k.M, k.Q, k.x, 3 * NV, fx);
    fd(&k, DQS, k.x, k.M, k.Q, k.Q, 8 * NJ, fQ);
    double ex = hfc_tc_rel_err(dx, fx, 3 * NV), eQ = hfc_tc_rel_err(dQ, fQ, 8 * NJ);
    /* The split VJP (vertex half + joint gather) matches the serial one. */
    double blend[8 * NV], db[8 * NV], y[3 * NV], dx2[3 * NV] = {0}, dQ2[8 * NJ] = {0};
    int8_t signs[NV * NI];
    hfc_skinning_dqs(NV, NI, k.joints, k.weights, k.Q, k.x, y, blend, signs);
    hfc_skinning_dqs_vjp_vertices(NV, blend, k.x, k.r, dx2, db);
    for (size_t i = 0; i < NV; i++)
      for (size_t m = 0; m < NI; m++) {
        if (k.joints[i * NI + m] < 0) continue;
        for (int a = 0; a < 8; a++)
          dQ2[8 * k.joints[i * NI + m] + a] +=
              k.weights[i * NI + m] * signs[i * NI + m] * db[8 * i + a];
      }
    HFC_ASSERT_NEAR(hfc_tc_rel_err(dQ2, dQ, 8 * NJ), 0.0, 1e-14);
    HFC_ASSERT_NEAR(hfc_tc_rel_err(dx2, dx, 3 * NV), 0.0, 1e-14);
    /* Through the transforms: dq_from_transforms_vjp, and the composition. */
    double dM[16 * NJ] = {0}, fM[16 * NJ];
    hfc_skinning_dq_from_transforms_vjp(NJ, k.M, dQ, dM);
    fd(&k, DQS_OF_M, k.x, k.M, k.Q, k.M, 16 * NJ, fM);
    drop_last_rows(fM, NJ);
    double eM = hfc_tc_rel_err(dM, fM, 16 * NJ);
    printf("DQS VJP (seed %d): relative error by x %.2e, by Q %.2e, by M %.2e\n", (int)seed, ex, eQ,
           eM);
    assert_true(ex < 1e-6);
    assert_true(eQ < 1e-6);
    assert_true(eM < 1e-6);
    worst = fmax(worst, fmax(ex, fmax(eQ, eM)));
  }
  printf("DQS VJP: max relative error %.2e\n", worst);
}

static void test_dq_from_transforms_gradient(void **state) {
  (void)state;
  /* Each rotation branch (w, x, y, z largest) on its own, by finite differences of Q(M). */
  const double angles[4][3] = {
      {0.3, 0.2, -0.1}, {3.0, 0.1, 0.2}, {0.1, 3.0, -0.2}, {0.2, -0.1, 3.0}};
  uint64_t s = 5;
  double worst = 0.0;
  for (int b = 0; b < 4; b++) {
    double M[16], R[9], Q[8], G[8], dM[16] = {0}, fM[16];
    hfc_fk_rodrigues(angles[b], R);
    memset(M, 0, sizeof M);
    for (int i = 0; i < 3; i++) {
      for (int c = 0; c < 3; c++) M[4 * i + c] = R[3 * i + c];
      M[4 * i + 3] = hfc_tc_range(&s, -1, 1);
    }
    M[15] = 1;
    for (int a = 0; a < 8; a++) G[a] = hfc_tc_range(&s, -1, 1);
    hfc_skinning_dq_from_transforms(1, M, Q);
    /* A unit quaternion whose dual part is 0.5 t r. */
    HFC_ASSERT_NEAR(Q[0] * Q[0] + Q[1] * Q[1] + Q[2] * Q[2] + Q[3] * Q[3], 1.0, 1e-14);
    HFC_ASSERT_NEAR(Q[0] * Q[4] + Q[1] * Q[5] + Q[2] * Q[6] + Q[3] * Q[7], 0.0, 1e-14);
    hfc_skinning_dq_from_transforms_vjp(1, M, G, dM);
    for (int e = 0; e < 16; e++) {
      double keep = M[e], Qp[8], Qm[8];
      M[e] = keep + FD_H;
      hfc_skinning_dq_from_transforms(1, M, Qp);
      M[e] = keep - FD_H;
      hfc_skinning_dq_from_transforms(1, M, Qm);
      M[e] = keep;
      fM[e] = 0.0;
      for (int a = 0; a < 8; a++) fM[e] += G[a] * (Qp[a] - Qm[a]) / (2 * FD_H);
    }
    drop_last_rows(fM, 1);
    double e = hfc_tc_rel_err(dM, fM, 16);
    worst = fmax(worst, e);
    assert_true(e < 1e-6);
  }
  printf("dual quaternion from transform VJP (4 branches): max relative error %.2e\n", worst);
}

static void test_dqs_rigid(void **state) {
  (void)state;
  skin_case k;
  make_case(8, &k);
  for (size_t j = 1; j < NJ; j++) memcpy(k.M + 16 * j, k.M, 16 * sizeof *k.M);
  hfc_skinning_dq_from_transforms(NJ, k.M, k.Q);
  /* q and -q are the same rotation: the blend must align the signs. */
  for (int a = 0; a < 8; a++) k.Q[8 * 1 + a] = -k.Q[8 * 1 + a], k.Q[8 * 4 + a] = -k.Q[8 * 4 + a];
  double y[3 * NV], worst = 0.0;
  hfc_skinning_dqs(NV, NI, k.joints, k.weights, k.Q, k.x, y, NULL, NULL);
  for (size_t i = 0; i < NV; i++) {
    double ref[3], n = 0.0, e = 0.0;
    for (int r = 0; r < 3; r++) {
      ref[r] = k.M[4 * r] * k.x[3 * i] + k.M[4 * r + 1] * k.x[3 * i + 1] +
               k.M[4 * r + 2] * k.x[3 * i + 2] + k.M[4 * r + 3];
      n += ref[r] * ref[r];
      e += (y[3 * i + r] - ref[r]) * (y[3 * i + r] - ref[r]);
    }
    worst = fmax(worst, sqrt(e / n));
  }
  printf("DQS of one rigid motion (2 of 6 quaternions negated): max relative error %.2e\n", worst);
  assert_true(worst < 1e-9);
}

/* Closed cylinder along y in [-1, 1], radius 0.25, rings x segments, with end caps. */
#define RINGS 81
#define SEGS 48
#define CYL_NV (RINGS * SEGS + 2)
#define CYL_NT (2 * (RINGS - 1) * SEGS + 2 * SEGS)

static size_t vid(size_t r, size_t s) { return r * SEGS + s % SEGS; }

static double volume(const double *p, const uint32_t *tri, size_t nt) {
  double v = 0.0;
  for (size_t t = 0; t < nt; t++) {
    const double *a = p + 3 * tri[3 * t], *b = p + 3 * tri[3 * t + 1], *c = p + 3 * tri[3 * t + 2];
    v += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
  }
  return v / 6.0;
}

static void test_twisted_cylinder(void **state) {
  (void)state;
  static double x[3 * CYL_NV], y[3 * CYL_NV], w[2 * CYL_NV];
  static int32_t jt[2 * CYL_NV];
  static uint32_t tri[3 * CYL_NT];
  const double radius = 0.25;
  for (size_t r = 0; r < RINGS; r++)
    for (size_t s = 0; s < SEGS; s++) {
      double phi = 2 * M_PI * (double)s / SEGS, *p = x + 3 * vid(r, s);
      p[0] = radius * cos(phi), p[1] = -1.0 + 2.0 * (double)r / (RINGS - 1),
      p[2] = radius * sin(phi);
    }
  size_t bottom = RINGS * SEGS, top = bottom + 1, nt = 0;
  x[3 * bottom] = x[3 * bottom + 2] = x[3 * top] = x[3 * top + 2] = 0.0;
  x[3 * bottom + 1] = -1.0, x[3 * top + 1] = 1.0;
  for (size_t r = 0; r + 1 < RINGS; r++)
    for (size_t s = 0; s < SEGS; s++) {
      uint32_t a = (uint32_t)vid(r, s), b = (uint32_t)vid(r + 1, s), c = (uint32_t)vid(r, s + 1),
               d = (uint32_t)vid(r + 1, s + 1);
      uint32_t t1[6] = {a, b, c, c, b, d};
      memcpy(tri + 3 * nt, t1, sizeof t1);
      nt += 2;
    }
  for (size_t s = 0; s < SEGS; s++) {
    uint32_t t1[6] = {(uint32_t)bottom,
                      (uint32_t)vid(0, s),
                      (uint32_t)vid(0, s + 1),
                      (uint32_t)top,
                      (uint32_t)vid(RINGS - 1, s + 1),
                      (uint32_t)vid(RINGS - 1, s)};
    memcpy(tri + 3 * nt, t1, sizeof t1);
    nt += 2;
  }
  assert_int_equal(nt, CYL_NT);
  /* Joint 0 holds the lower half, joint 1 the upper; smoothstep weights over y in [-0.5, 0.5]. */
  for (size_t i = 0; i < CYL_NV; i++) {
    double u = fmin(1.0, fmax(0.0, x[3 * i + 1] + 0.5)), w1 = u * u * (3 - 2 * u);
    jt[2 * i] = 0, jt[2 * i + 1] = 1;
    w[2 * i] = 1.0 - w1, w[2 * i + 1] = w1;
  }
  double v0 = volume(x, tri, nt);
  /* Closed and outward: the volume of the inscribed 48-gon prism. */
  HFC_ASSERT_NEAR(v0, 0.5 * SEGS * sin(2 * M_PI / SEGS) * radius * radius * 2.0, 1e-12);
  /* Joint 1 twists by 120 degrees about the cylinder's axis (y). */
  double M[32] = {0}, Q[16], ang = 2 * M_PI / 3;
  M[0] = M[5] = M[10] = M[15] = 1.0;
  M[16 + 0] = cos(ang), M[16 + 2] = sin(ang), M[16 + 5] = 1.0, M[16 + 8] = -sin(ang),
         M[16 + 10] = cos(ang), M[16 + 15] = 1.0;
  hfc_skinning_dq_from_transforms(2, M, Q);
  hfc_skinning_dqs(CYL_NV, 2, jt, w, Q, x, y, NULL, NULL);
  double dqs = volume(y, tri, nt) / v0;
  hfc_skinning_lbs(CYL_NV, 2, jt, w, M, x, y);
  double lbs = volume(y, tri, nt) / v0;
  printf("120-degree twist of a cylinder: volume ratio DQS %.4f, LBS %.4f\n", dqs, lbs);
  assert_true(fabs(dqs - 1.0) < 0.05);
  assert_true(lbs < 0.85);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_lbs_gradient),
      cmocka_unit_test(test_dqs_gradient),
      cmocka_unit_test(test_dq_from_transforms_gradient),
      cmocka_unit_test(test_dqs_rigid),
      cmocka_unit_test(test_twisted_cylinder),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
