/* LBS and DQS kernels and their reverse-mode derivatives (hfc_skinning.h). */
#include "character/hfc_skinning.h"

#include <math.h>
#include <string.h>

void hfc_skinning_lbs(size_t n_vertices, size_t n_influences, const int32_t *joints,
                      const double *weights, const double *M, const double *x, double *y) {
  for (size_t i = 0; i < n_vertices; i++) {
    double A[12] = {0};
    const int32_t *jt = joints + i * n_influences;
    const double *wt = weights + i * n_influences;
    for (size_t k = 0; k < n_influences; k++) {
      if (jt[k] < 0) continue;
      const double *m = M + 16 * (size_t)jt[k], w = wt[k];
      for (int e = 0; e < 12; e++) A[e] += w * m[e];
    }
    const double *p = x + 3 * i;
    for (int r = 0; r < 3; r++)
      y[3 * i + r] = A[4 * r] * p[0] + A[4 * r + 1] * p[1] + A[4 * r + 2] * p[2] + A[4 * r + 3];
  }
}

void hfc_skinning_lbs_vjp(size_t n_vertices, size_t n_influences, const int32_t *joints,
                          const double *weights, const double *M, const double *x, const double *dy,
                          double *dx, double *dM) {
  for (size_t i = 0; i < n_vertices; i++) {
    const int32_t *jt = joints + i * n_influences;
    const double *wt = weights + i * n_influences, *g = dy + 3 * i, *p = x + 3 * i;
    if (dx) {
      double A[9] = {0};
      for (size_t k = 0; k < n_influences; k++) {
        if (jt[k] < 0) continue;
        const double *m = M + 16 * (size_t)jt[k], w = wt[k];
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 3; c++) A[3 * r + c] += w * m[4 * r + c];
      }
      for (int c = 0; c < 3; c++) dx[3 * i + c] += A[c] * g[0] + A[3 + c] * g[1] + A[6 + c] * g[2];
    }
    if (dM)
      for (size_t k = 0; k < n_influences; k++) {
        if (jt[k] < 0) continue;
        double *d = dM + 16 * (size_t)jt[k], w = wt[k];
        for (int r = 0; r < 3; r++) {
          double wg = w * g[r];
          d[4 * r] += wg * p[0];
          d[4 * r + 1] += wg * p[1];
          d[4 * r + 2] += wg * p[2];
          d[4 * r + 3] += wg;
        }
      }
  }
}

/* Rotation matrix -> quaternion (w, x, y, z), Shepperd's choice of the largest of w, x, y, z so
 * that the square root is taken of a number >= 1/4. For branch p, component p is
 * 0.5 sqrt(1 + sum_d sign[p][d] R_dd) and every other component c is
 * (R[a] + sgn * R[b]) / (4 q_p) with {a, b, sgn} = pair[p][c]. */
static const double diag_sign[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
static const struct {
  int a, b;
  double sgn;
} pair[4][4] = {
    {{0, 0, 0}, {7, 5, -1}, {2, 6, -1}, {3, 1, -1}},
    {{7, 5, -1}, {0, 0, 0}, {1, 3, 1}, {2, 6, 1}},
    {{2, 6, -1}, {1, 3, 1}, {0, 0, 0}, {5, 7, 1}},
    {{3, 1, -1}, {2, 6, 1}, {5, 7, 1}, {0, 0, 0}},
};

static int quat_branch(const double R[9]) {
  double tr = R[0] + R[4] + R[8];
  int p = 0;
  double best = tr;
  for (int d = 0; d < 3; d++)
    if (R[4 * d] > best) best = R[4 * d], p = d + 1;
  return p;
}

static void quat_from_rotation(const double R[9], double q[4]) {
  int p = quat_branch(R);
  double u = 1.0 + diag_sign[p][0] * R[0] + diag_sign[p][1] * R[4] + diag_sign[p][2] * R[8];
  double qp = 0.5 * sqrt(u);
  q[p] = qp;
  for (int c = 0; c < 4; c++)
    if (c != p) q[c] = (R[pair[p][c].a] + pair[p][c].sgn * R[pair[p][c].b]) / (4.0 * qp);
}

static void quat_from_rotation_vjp(const double R[9], const double dq[4], double dR[9]) {
  int p = quat_branch(R);
  double u = 1.0 + diag_sign[p][0] * R[0] + diag_sign[p][1] * R[4] + diag_sign[p][2] * R[8];
  double qp = 0.5 * sqrt(u), dqp = dq[p];
  for (int c = 0; c < 4; c++) {
    if (c == p) continue;
    double n = R[pair[p][c].a] + pair[p][c].sgn * R[pair[p][c].b];
    double dn = dq[c] / (4.0 * qp);
    dR[pair[p][c].a] += dn;
    dR[pair[p][c].b] += pair[p][c].sgn * dn;
    dqp -= dq[c] * n / (4.0 * qp * qp);
  }
  double du = dqp / (8.0 * qp); /* qp = 0.5 sqrt(u) */
  for (int d = 0; d < 3; d++) dR[4 * d] += diag_sign[p][d] * du;
}

void hfc_skinning_dq_from_transforms(size_t n_joints, const double *M, double *Q) {
  for (size_t j = 0; j < n_joints; j++) {
    const double *m = M + 16 * j;
    double R[9] = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
    double t[3] = {m[3], m[7], m[11]}, *q = Q + 8 * j;
    quat_from_rotation(R, q);
    /* dual = 0.5 (0, t) r = 0.5 (-t.v, w t + t x v) */
    q[4] = -0.5 * (t[0] * q[1] + t[1] * q[2] + t[2] * q[3]);
    q[5] = 0.5 * (q[0] * t[0] + t[1] * q[3] - t[2] * q[2]);
    q[6] = 0.5 * (q[0] * t[1] + t[2] * q[1] - t[0] * q[3]);
    q[7] = 0.5 * (q[0] * t[2] + t[0] * q[2] - t[1] * q[1]);
  }
}

void hfc_skinning_dq_from_transforms_vjp(size_t n_joints, const double *M, const double *dQ,
                                         double *dM) {
  for (size_t j = 0; j < n_joints; j++) {
    const double *m = M + 16 * j, *g = dQ + 8 * j;
    double R[9] = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
    double t[3] = {m[3], m[7], m[11]}, q[4];
    quat_from_rotation(R, q);
    const double gw = g[4], gv[3] = {g[5], g[6], g[7]}, *v = q + 1;
    double dr[4] = {g[0], g[1], g[2], g[3]};
    /* d/dt: 0.5 (-gw v + w gv + v x gv); d/dw: 0.5 t.gv; d/dv: 0.5 (-gw t + gv x t). */
    double dt[3] = {0.5 * (-gw * v[0] + q[0] * gv[0] + v[1] * gv[2] - v[2] * gv[1]),
                    0.5 * (-gw * v[1] + q[0] * gv[1] + v[2] * gv[0] - v[0] * gv[2]),
                    0.5 * (-gw * v[2] + q[0] * gv[2] + v[0] * gv[1] - v[1] * gv[0])};
    dr[0] += 0.5 * (t[0] * gv[0] + t[1] * gv[1] + t[2] * gv[2]);
    dr[1] += 0.5 * (-gw * t[0] + gv[1] * t[2] - gv[2] * t[1]);
    dr[2] += 0.5 * (-gw * t[1] + gv[2] * t[0] - gv[0] * t[2]);
    dr[3] += 0.5 * (-gw * t[2] + gv[0] * t[1] - gv[1] * t[0]);
    double dR[9] = {0};
    quat_from_rotation_vjp(R, dr, dR);
    double *d = dM + 16 * j;
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) d[4 * r + c] += dR[3 * r + c];
      d[4 * r + 3] += dt[r];
    }
  }
}

/* Rotation matrix of a unit quaternion. */
static void quat_matrix(const double *c, double R[9]) {
  double w = c[0], x = c[1], y = c[2], z = c[3];
  R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

/* y = R(c) x + t(c, e) for the normalised blend (c, e) of b. */
static void dq_apply(const double *b, const double *p, double *out) {
  double n2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3];
  double rn = 1.0 / sqrt(n2), c[4], e[4], R[9];
  for (int a = 0; a < 4; a++) c[a] = b[a] * rn, e[a] = b[4 + a] * rn;
  quat_matrix(c, R);
  const double *v = c + 1, *ev = e + 1;
  double t[3] = {2 * (c[0] * ev[0] - e[0] * v[0] + v[1] * ev[2] - v[2] * ev[1]),
                 2 * (c[0] * ev[1] - e[0] * v[1] + v[2] * ev[0] - v[0] * ev[2]),
                 2 * (c[0] * ev[2] - e[0] * v[2] + v[0] * ev[1] - v[1] * ev[0])};
  for (int r = 0; r < 3; r++)
    out[r] = R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2] + t[r];
}

/* Real part of the largest-weight influence of a vertex (the first on ties), or NULL when the
 * vertex has no influence. */
static const double *dq_reference(size_t n_influences, const int32_t *jt, const double *wt,
                                  const double *Q) {
  size_t kmax = 0;
  double wmax = -1.0;
  for (size_t k = 0; k < n_influences; k++)
    if (jt[k] >= 0 && wt[k] > wmax) wmax = wt[k], kmax = k;
  return wmax < 0.0 ? NULL : Q + 8 * (size_t)jt[kmax];
}

static double dq_sign(const double *q, const double *r0) {
  return q[0] * r0[0] + q[1] * r0[1] + q[2] * r0[2] + q[3] * r0[3] < 0.0 ? -1.0 : 1.0;
}

/* The blend of one vertex (and its signs). */
static void dq_blend(size_t n_influences, const int32_t *jt, const double *wt, const double *Q,
                     double *b, int8_t *signs) {
  const double *r0 = dq_reference(n_influences, jt, wt, Q);
  memset(b, 0, 8 * sizeof *b);
  if (signs) memset(signs, 1, n_influences);
  if (!r0) {
    b[0] = 1.0; /* no influence: identity */
    return;
  }
  for (size_t k = 0; k < n_influences; k++) {
    if (jt[k] < 0) continue;
    const double *q = Q + 8 * (size_t)jt[k];
    double s = dq_sign(q, r0), ws = s * wt[k];
    if (signs) signs[k] = (int8_t)s;
    for (int a = 0; a < 8; a++) b[a] += ws * q[a];
  }
}

void hfc_skinning_dqs(size_t n_vertices, size_t n_influences, const int32_t *joints,
                      const double *weights, const double *Q, const double *x, double *y,
                      double *blend, int8_t *signs) {
  for (size_t i = 0; i < n_vertices; i++) {
    double local[8], *b = blend ? blend + 8 * i : local;
    dq_blend(n_influences, joints + i * n_influences, weights + i * n_influences, Q, b,
             signs ? signs + i * n_influences : NULL);
    dq_apply(b, x + 3 * i, y + 3 * i);
  }
}

void hfc_skinning_dqs_vjp_vertices(size_t n_vertices, const double *blend, const double *x,
                                   const double *dy, double *dx, double *db) {
  for (size_t i = 0; i < n_vertices; i++) {
    const double *b = blend + 8 * i, *p = x + 3 * i, *g = dy + 3 * i;
    double n2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3];
    double rn = 1.0 / sqrt(n2), c[4], e[4], R[9];
    for (int a = 0; a < 4; a++) c[a] = b[a] * rn, e[a] = b[4 + a] * rn;
    quat_matrix(c, R);
    if (dx)
      for (int k = 0; k < 3; k++) dx[3 * i + k] += R[k] * g[0] + R[3 + k] * g[1] + R[6 + k] * g[2];
    if (!db) continue;
    /* G = dL/dR = g p^T; dL/dt = g. */
    double G[9];
    for (int r = 0; r < 3; r++)
      for (int k = 0; k < 3; k++) G[3 * r + k] = g[r] * p[k];
    const double w = c[0], qx = c[1], qy = c[2], qz = c[3], *v = c + 1, *ev = e + 1;
    double dc[4], de[4];
    dc[0] = 2 * (qz * (G[3] - G[1]) + qy * (G[2] - G[6]) + qx * (G[7] - G[5]));
    dc[1] =
        2 * (-2 * qx * (G[4] + G[8]) + qy * (G[1] + G[3]) + qz * (G[2] + G[6]) + w * (G[7] - G[5]));
    dc[2] =
        2 * (-2 * qy * (G[0] + G[8]) + qx * (G[1] + G[3]) + qz * (G[5] + G[7]) + w * (G[2] - G[6]));
    dc[3] =
        2 * (-2 * qz * (G[0] + G[4]) + qx * (G[2] + G[6]) + qy * (G[5] + G[7]) + w * (G[3] - G[1]));
    /* t = 2 (w ev - ew v + v x ev) */
    dc[0] += 2 * (ev[0] * g[0] + ev[1] * g[1] + ev[2] * g[2]);
    dc[1] += -2 * e[0] * g[0] + 2 * (ev[1] * g[2] - ev[2] * g[1]);
    dc[2] += -2 * e[0] * g[1] + 2 * (ev[2] * g[0] - ev[0] * g[2]);
    dc[3] += -2 * e[0] * g[2] + 2 * (ev[0] * g[1] - ev[1] * g[0]);
    de[0] = -2 * (v[0] * g[0] + v[1] * g[1] + v[2] * g[2]);
    de[1] = 2 * (w * g[0] + g[1] * v[2] - g[2] * v[1]);
    de[2] = 2 * (w * g[1] + g[2] * v[0] - g[0] * v[2]);
    de[3] = 2 * (w * g[2] + g[0] * v[1] - g[1] * v[0]);
    /* c = b_r / |b_r|, e = b_d / |b_r|. */
    double cdc = c[0] * dc[0] + c[1] * dc[1] + c[2] * dc[2] + c[3] * dc[3];
    double ede = e[0] * de[0] + e[1] * de[1] + e[2] * de[2] + e[3] * de[3];
    double *d = db + 8 * i;
    for (int a = 0; a < 4; a++) {
      d[a] = (dc[a] - c[a] * (cdc + ede)) * rn;
      d[4 + a] = de[a] * rn;
    }
  }
}

void hfc_skinning_dqs_vjp(size_t n_vertices, size_t n_influences, const int32_t *joints,
                          const double *weights, const double *Q, const double *x, const double *dy,
                          double *dx, double *dQ) {
  for (size_t i = 0; i < n_vertices; i++) {
    double b[8], db[8];
    const int32_t *jt = joints + i * n_influences;
    const double *wt = weights + i * n_influences;
    dq_blend(n_influences, jt, wt, Q, b, NULL);
    hfc_skinning_dqs_vjp_vertices(1, b, x + 3 * i, dy + 3 * i, dx ? dx + 3 * i : NULL,
                                  dQ ? db : NULL);
    const double *r0 = dq_reference(n_influences, jt, wt, Q);
    if (!dQ || !r0) continue;
    for (size_t k = 0; k < n_influences; k++) {
      if (jt[k] < 0) continue;
      const double *q = Q + 8 * (size_t)jt[k];
      double *d = dQ + 8 * (size_t)jt[k], ws = wt[k] * dq_sign(q, r0);
      for (int a = 0; a < 8; a++) d[a] += ws * db[a];
    }
  }
}
