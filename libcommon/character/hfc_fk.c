/* Forward kinematics and its reverse-mode derivative (hfc_fk.h).
 *
 * The VJP walks the joints backwards: with W_j = dL/dG_j (plus dL/dM_j * B_j^-T),
 *   W_parent += W_j L_j^T,  dL/dL_j = G_parent^T W_j,
 * and the rotation block of dL/dL_j goes to the joint's dofs through the product
 * Q = Rot_0 Rot_1 ... : dL/dRot_d = (Rot_0..Rot_{d-1})^T dL/dQ (Rot_{d+1}..)^T. */
#include "character/hfc_fk.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character_math.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

struct hfc_fk {
  const hfc_skeleton *s; /* borrowed */
  size_t max_joint_dofs;
  double *B, *Binv; /* [16 nj] rest world and inverse */
  double *L;        /* [16 nj] posed local transforms (root without [R(alpha)|t]) */
  double *G, *M;    /* [16 nj] */
  double *W;        /* [16 nj] VJP workspace */
  double *theta;    /* [n_dofs] copy of the last theta */
  double *prefix;   /* [9 (max_joint_dofs + 1)] VJP workspace */
  double *rots;     /* [9 max_joint_dofs] VJP workspace */
  double alpha[3], Ralpha[9], P[16];
};

/* Coefficients of R = I + a K + b K^2 (K = [w]x, s = |w|^2) and their s-derivatives. */
static void rodrigues_coeffs(double s, double *a, double *b, double *da, double *db) {
  if (s < 0.0025) {
    /* Taylor series of sin(x)/x and (1 - cos x)/x^2 in s = x^2; truncation < 1e-17. */
    *a = 1.0 + s * (-1.0 / 6 + s * (1.0 / 120 + s * (-1.0 / 5040 + s * (1.0 / 362880))));
    *b = 0.5 + s * (-1.0 / 24 + s * (1.0 / 720 + s * (-1.0 / 40320 + s * (1.0 / 3628800))));
    *da = -1.0 / 6 + s * (1.0 / 60 + s * (-1.0 / 1680 + s * (1.0 / 90720 - s / 6652800.0)));
    *db = -1.0 / 24 + s * (1.0 / 360 + s * (-1.0 / 13440 + s * (1.0 / 907200 - s / 95800320.0)));
    return;
  }
  double x = sqrt(s), sx = sin(x), cx = cos(x), h = sin(0.5 * x);
  double omc = 2.0 * h * h; /* 1 - cos x without cancellation */
  *a = sx / x;
  *b = omc / s;
  *da = (x * cx - sx) / (2.0 * s * x);
  *db = (x * sx - 2.0 * omc) / (2.0 * s * s);
}

static void skew(const double w[3], double K[9]) {
  K[0] = 0.0, K[1] = -w[2], K[2] = w[1];
  K[3] = w[2], K[4] = 0.0, K[5] = -w[0];
  K[6] = -w[1], K[7] = w[0], K[8] = 0.0;
}

/* v with <G, [v]x> = v . unskew(G) for every v. */
static void unskew(const double G[9], double v[3]) {
  v[0] = G[7] - G[5];
  v[1] = G[2] - G[6];
  v[2] = G[3] - G[1];
}

void hfc_fk_rodrigues(const double w[3], double R[9]) {
  double s = w[0] * w[0] + w[1] * w[1] + w[2] * w[2], a, b, da, db, K[9], K2[9];
  rodrigues_coeffs(s, &a, &b, &da, &db);
  skew(w, K);
  hfc__m3_mul(K, K, K2);
  for (int i = 0; i < 9; i++) R[i] = a * K[i] + b * K2[i];
  R[0] += 1.0, R[4] += 1.0, R[8] += 1.0;
}

void hfc_fk_rodrigues_vjp(const double w[3], const double dR[9], double dw[3]) {
  /* dR/dw_i = 2 w_i (a' K + b' K^2) + a [e_i]x + b ([e_i]x K + K [e_i]x). */
  double s = w[0] * w[0] + w[1] * w[1] + w[2] * w[2], a, b, da, db, K[9], K2[9];
  rodrigues_coeffs(s, &a, &b, &da, &db);
  skew(w, K);
  hfc__m3_mul(K, K, K2);
  double radial = 2.0 * (da * hfc__dot9(dR, K) + db * hfc__dot9(dR, K2));
  /* <dR, E K> + <dR, K E> = <dR K^T + K^T dR, E> = <-(dR K + K dR), E>. */
  double S1[9], S2[9], S[9], u[3], v[3];
  hfc__m3_mul(dR, K, S1);
  hfc__m3_mul(K, dR, S2);
  for (int i = 0; i < 9; i++) S[i] = -(S1[i] + S2[i]);
  unskew(dR, u);
  unskew(S, v);
  for (int i = 0; i < 3; i++) dw[i] += radial * w[i] + a * u[i] + b * v[i];
}

/* Rotation by angle about the unit axis, and its derivative by the angle. */
static void axis_rotation(const double axis[3], double angle, double R[9], double dR[9]) {
  double K[9], K2[9], sn = sin(angle), cs = cos(angle), h = sin(0.5 * angle);
  double omc = 2.0 * h * h;
  skew(axis, K);
  hfc__m3_mul(K, K, K2);
  for (int i = 0; i < 9; i++) R[i] = sn * K[i] + omc * K2[i];
  R[0] += 1.0, R[4] += 1.0, R[8] += 1.0;
  if (dR)
    for (int i = 0; i < 9; i++) dR[i] = cs * K[i] + sn * K2[i];
}

/* Inverse of an affine 4x4 (general 3x3 block). */
static int affine_inverse(const double *M, double *Mi) {
  double a = M[0], b = M[1], c = M[2], d = M[4], e = M[5], f = M[6], g = M[8], h = M[9], k = M[10];
  double det = a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g);
  if (!(fabs(det) > 1e-300) || !isfinite(det)) return -1;
  double r = 1.0 / det;
  double I[9] = {(e * k - f * h) * r, (c * h - b * k) * r, (b * f - c * e) * r,
                 (f * g - d * k) * r, (a * k - c * g) * r, (c * d - a * f) * r,
                 (d * h - e * g) * r, (b * g - a * h) * r, (a * e - b * d) * r};
  for (int i = 0; i < 3; i++) {
    for (int m = 0; m < 3; m++) Mi[4 * i + m] = I[3 * i + m];
    Mi[4 * i + 3] = -(I[3 * i] * M[3] + I[3 * i + 1] * M[7] + I[3 * i + 2] * M[11]);
  }
  Mi[12] = Mi[13] = Mi[14] = 0.0;
  Mi[15] = 1.0;
  return 0;
}

void hfc_fk_free(hfc_fk *fk) {
  if (!fk) return;
  free(fk->B);
  free(fk->Binv);
  free(fk->L);
  free(fk->G);
  free(fk->M);
  free(fk->W);
  free(fk->theta);
  free(fk->prefix);
  free(fk->rots);
  free(fk);
}

int hfc_fk_create(const hfc_skeleton *s, hfc_fk **out) {
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_skeleton_validate(s, "skeleton"));
  hfc_fk *fk = hfc_calloc_array(1, sizeof *fk);
  if (!fk) return HFC_ENOMEM;
  size_t nj = s->n_joints;
  fk->s = s;
  for (size_t j = 0; j < nj; j++) {
    size_t n = s->dof_offsets[j + 1] - s->dof_offsets[j];
    if (n > fk->max_joint_dofs) fk->max_joint_dofs = n;
  }
  HFC_NEW_ARRAY(fk->B, 16 * nj);
  HFC_NEW_ARRAY(fk->Binv, 16 * nj);
  HFC_NEW_ARRAY(fk->L, 16 * nj);
  HFC_NEW_ARRAY(fk->G, 16 * nj);
  HFC_NEW_ARRAY(fk->M, 16 * nj);
  HFC_NEW_ARRAY(fk->W, 16 * nj);
  HFC_NEW_ZEROED(fk->theta, s->n_dofs + 1);
  HFC_NEW_ARRAY(fk->prefix, 9 * (fk->max_joint_dofs + 1));
  HFC_NEW_ARRAY(fk->rots, 9 * fk->max_joint_dofs + 1);
  if (!fk->B || !fk->Binv || !fk->L || !fk->G || !fk->M || !fk->W || !fk->theta || !fk->prefix ||
      !fk->rots) {
    hfc_fk_free(fk);
    return HFC_ENOMEM;
  }
  hfc_skeleton_rest_world(s, fk->B);
  for (size_t j = 0; j < nj; j++)
    if (affine_inverse(fk->B + 16 * j, fk->Binv + 16 * j) < 0) {
      int rc = hfc_error_set(HFC_ERANGE, "skeleton: joint %zu (%s) rest transform is singular", j,
                             s->names[j]);
      hfc_fk_free(fk);
      return rc;
    }
  hfc_fk_eval(fk, NULL, NULL, NULL);
  *out = fk;
  return HFC_OK;
}

const double *hfc_fk_global(const hfc_fk *fk) { return fk->G; }
const double *hfc_fk_skinning(const hfc_fk *fk) { return fk->M; }
const double *hfc_fk_rest(const hfc_fk *fk) { return fk->B; }
const double *hfc_fk_rest_inverse(const hfc_fk *fk) { return fk->Binv; }

void hfc_fk_eval(hfc_fk *fk, const double *theta, const double *alpha, const double *t) {
  const hfc_skeleton *s = fk->s;
  if (theta)
    memcpy(fk->theta, theta, s->n_dofs * sizeof *theta);
  else
    memset(fk->theta, 0, s->n_dofs * sizeof *theta);
  for (int i = 0; i < 3; i++) fk->alpha[i] = alpha ? alpha[i] : 0.0;
  hfc_fk_rodrigues(fk->alpha, fk->Ralpha);
  hfc__m4_identity(fk->P);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) fk->P[4 * i + k] = fk->Ralpha[3 * i + k];
    fk->P[4 * i + 3] = t ? t[i] : 0.0;
  }
  for (size_t j = 0; j < s->n_joints; j++) {
    const double *rest = s->rest_local + 16 * j;
    double *L = fk->L + 16 * j;
    memcpy(L, rest, 16 * sizeof *L);
    uint32_t d0 = s->dof_offsets[j], d1 = s->dof_offsets[j + 1];
    if (d1 > d0) {
      double Q[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, R[9], T[9], Rr[9];
      for (uint32_t d = d0; d < d1; d++) {
        axis_rotation(s->dofs[d].axis, fk->theta[d], R, NULL);
        hfc__m3_mul(Q, R, T);
        memcpy(Q, T, sizeof Q);
      }
      hfc__m4_to_m3(rest, Rr);
      hfc__m3_mul(Rr, Q, T);
      for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) L[4 * i + k] = T[3 * i + k];
    }
    const double *parent = j == 0 ? fk->P : fk->G + 16 * (size_t)s->parents[j];
    hfc__m4_mul_affine(parent, L, fk->G + 16 * j);
    hfc__m4_mul_affine(fk->G + 16 * j, fk->Binv + 16 * j, fk->M + 16 * j);
  }
}

void hfc_fk_vjp(hfc_fk *fk, const double *dG, const double *dM, double *dtheta, double *dalpha,
                double *dt) {
  const hfc_skeleton *s = fk->s;
  size_t nj = s->n_joints;
  double *W = fk->W;
  /* Only rows 0..2 of each W_j matter: the last rows of G, M and L are constant. */
  for (size_t j = 0; j < nj; j++) {
    double *w = W + 16 * j;
    if (dG)
      memcpy(w, dG + 16 * j, 12 * sizeof *w);
    else
      memset(w, 0, 12 * sizeof *w);
    if (dM) {
      /* M = G Binv: dG += dM Binv^T; Binv's last row is 0 0 0 1. */
      const double *g = dM + 16 * j, *Bi = fk->Binv + 16 * j;
      for (int i = 0; i < 3; i++) {
        for (int k = 0; k < 3; k++)
          w[4 * i + k] += g[4 * i] * Bi[4 * k] + g[4 * i + 1] * Bi[4 * k + 1] +
                          g[4 * i + 2] * Bi[4 * k + 2] + g[4 * i + 3] * Bi[4 * k + 3];
        w[4 * i + 3] += g[4 * i + 3];
      }
    }
  }
  for (size_t jj = nj; jj-- > 0;) {
    const double *w = W + 16 * jj, *L = fk->L + 16 * jj;
    const double *parent = jj == 0 ? fk->P : fk->G + 16 * (size_t)s->parents[jj];
    /* W_parent += W_j L_j^T (rows 0..2; columns 0..3). For the root this is dL/d[R(alpha)|t]. */
    double up[12];
    for (int i = 0; i < 3; i++)
      for (int k = 0; k < 4; k++) {
        double acc = 0.0;
        for (int m = 0; m < 4; m++) acc += w[4 * i + m] * L[4 * k + m];
        up[4 * i + k] = acc;
      }
    if (jj > 0) {
      double *wp = W + 16 * (size_t)s->parents[jj];
      for (int i = 0; i < 12; i++) wp[i] += up[i];
    } else {
      if (dt)
        for (int i = 0; i < 3; i++) dt[i] += up[4 * i + 3];
      if (dalpha) {
        double dRa[9];
        for (int i = 0; i < 3; i++)
          for (int k = 0; k < 3; k++) dRa[3 * i + k] = up[4 * i + k];
        hfc_fk_rodrigues_vjp(fk->alpha, dRa, dalpha);
      }
    }
    uint32_t d0 = s->dof_offsets[jj], d1 = s->dof_offsets[jj + 1];
    if (!dtheta || d1 == d0) continue;
    /* dL3 = parent3^T W3; dQ = rest3^T dL3. */
    double P3[9], W3[9], dL3[9], R3[9], dQ[9];
    hfc__m4_to_m3(parent, P3);
    hfc__m4_to_m3(w, W3);
    hfc__m3_mul_tn(P3, W3, dL3);
    hfc__m4_to_m3(s->rest_local + 16 * jj, R3);
    hfc__m3_mul_tn(R3, dL3, dQ);
    size_t n = d1 - d0;
    double *pre = fk->prefix, *rots = fk->rots, T[9];
    memcpy(pre, (double[9]){1, 0, 0, 0, 1, 0, 0, 0, 1}, 9 * sizeof *pre);
    for (size_t k = 0; k < n; k++) {
      axis_rotation(s->dofs[d0 + k].axis, fk->theta[d0 + k], rots + 9 * k, NULL);
      hfc__m3_mul(pre + 9 * k, rots + 9 * k, pre + 9 * (k + 1));
    }
    double X[9];
    memcpy(X, dQ, sizeof X); /* dQ (Rot_{k+1} .. Rot_{n-1})^T */
    for (size_t k = n; k-- > 0;) {
      double Rk[9], dRk[9], G[9];
      axis_rotation(s->dofs[d0 + k].axis, fk->theta[d0 + k], Rk, dRk);
      hfc__m3_mul_tn(pre + 9 * k, X, G);
      dtheta[d0 + k] += hfc__dot9(G, dRk);
      hfc__m3_mul_nt(X, Rk, T);
      memcpy(X, T, sizeof X);
    }
  }
}
