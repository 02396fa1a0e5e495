/* Multi-camera extrinsics from board views: PnP, pose graph, bundle adjustment (see the header
 * and docs/calib.md). */
#include "calib/hfc_extrinsics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "shim/hfc_ceres_ba_shim.h"

#define PNP_HUBER_PX 3.0
#define PNP_ITERATIONS 30
/* Two relative-pose candidates agree within these (robust averaging). */
#define AVG_ANGLE_DEG 2.0
#define AVG_TRANS_FRAC 0.05

/* ---- small linear algebra (row-major 3x3) ---- */

static void m3_mul(const double A[9], const double B[9], double C[9]) {
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
  memcpy(C, T, sizeof T);
}
static void m3_tmul(const double A[9], const double B[9], double C[9]) { /* A^T B */
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      T[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
  memcpy(C, T, sizeof T);
}
static void m3_mulT(const double A[9], const double B[9], double C[9]) { /* A B^T */
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      T[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
  memcpy(C, T, sizeof T);
}
static void m3_apply(const double A[9], const double x[3], double y[3]) {
  double r[3];
  for (int i = 0; i < 3; i++) r[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
  memcpy(y, r, sizeof r);
}
static void m3_tapply(const double A[9], const double x[3], double y[3]) {
  double r[3];
  for (int i = 0; i < 3; i++) r[i] = A[i] * x[0] + A[3 + i] * x[1] + A[6 + i] * x[2];
  memcpy(y, r, sizeof r);
}
static double v3_norm(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
static double rot_angle_deg(const double A[9], const double B[9]) {
  double M[9];
  m3_tmul(A, B, M);
  double c = (M[0] + M[4] + M[8] - 1) / 2;
  c = c > 1 ? 1 : c < -1 ? -1 : c;
  return acos(c) * 180.0 / M_PI;
}

/* Eigen-decomposition of a symmetric n x n matrix (cyclic Jacobi). A is destroyed; evals[i]
 * with eigenvector column i of V (row-major n x n). */
static void jacobi_eigen(double *A, int n, double *evals, double *V) {
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) V[i * n + j] = i == j;
  for (int sweep = 0; sweep < 60; sweep++) {
    double off = 0, diag = 0;
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) {
        if (i != j) off += A[i * n + j] * A[i * n + j];
        else diag += A[i * n + j] * A[i * n + j];
      }
    if (off <= 1e-30 * diag) break;
    for (int p = 0; p < n; p++)
      for (int q = p + 1; q < n; q++) {
        double apq = A[p * n + q];
        if (fabs(apq) < 1e-300) continue;
        double theta = (A[q * n + q] - A[p * n + p]) / (2 * apq);
        double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
        double c = 1 / sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < n; k++) { /* columns p, q */
          double akp = A[k * n + p], akq = A[k * n + q];
          A[k * n + p] = c * akp - s * akq;
          A[k * n + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; k++) { /* rows p, q */
          double apk = A[p * n + k], aqk = A[q * n + k];
          A[p * n + k] = c * apk - s * aqk;
          A[q * n + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; k++) {
          double vkp = V[k * n + p], vkq = V[k * n + q];
          V[k * n + p] = c * vkp - s * vkq;
          V[k * n + q] = s * vkp + c * vkq;
        }
      }
  }
  for (int i = 0; i < n; i++) evals[i] = A[i * n + i];
}

/* Solves the SPD system A x = b (n <= 6) by Cholesky; 0, or -1 when not positive definite. */
static int chol_solve(double *A, int n, double *b) {
  for (int j = 0; j < n; j++) {
    double d = A[j * n + j];
    for (int k = 0; k < j; k++) d -= A[j * n + k] * A[j * n + k];
    if (!(d > 0)) return -1;
    d = sqrt(d);
    A[j * n + j] = d;
    for (int i = j + 1; i < n; i++) {
      double s = A[i * n + j];
      for (int k = 0; k < j; k++) s -= A[i * n + k] * A[j * n + k];
      A[i * n + j] = s / d;
    }
  }
  for (int i = 0; i < n; i++) {
    double s = b[i];
    for (int k = 0; k < i; k++) s -= A[i * n + k] * b[k];
    b[i] = s / A[i * n + i];
  }
  for (int i = n - 1; i >= 0; i--) {
    double s = b[i];
    for (int k = i + 1; k < n; k++) s -= A[k * n + i] * b[k];
    b[i] = s / A[i * n + i];
  }
  return 0;
}

/* ---- options ---- */

hfc_extr_opts hfc_extr_opts_default(void) {
  hfc_extr_opts o;
  memset(&o, 0, sizeof o);
  o.loss = HFC_EXTR_LOSS_HUBER;
  o.loss_scale = 1.0;
  o.refine_mask = 0;
  o.world = HFC_EXTR_WORLD_REFERENCE;
  o.world_frame = 0;
  o.min_corners = 6;
  o.inlier_px = 3.0;
  o.max_iterations = 200;
  o.threads = 1;
  return o;
}

int hfc_extr_opts_check(const hfc_extr_opts *o) {
  HFC_RETURN_ERROR_IF(o->loss < HFC_EXTR_LOSS_NONE || o->loss > HFC_EXTR_LOSS_CAUCHY, HFC_EINVAL,
                      "loss: unknown kind %d", o->loss);
  HFC_RETURN_ERROR_IF(!(o->loss_scale > 0 && o->loss_scale < 1e6), HFC_EINVAL,
                      "loss scale: %g px is not in (0, 1e6)", o->loss_scale);
  HFC_RETURN_ERROR_IF(o->refine_mask >= (1u << HFC_INTR_COUNT), HFC_EINVAL,
                      "refine mask: 0x%x has bits past the 9 intrinsics", o->refine_mask);
  HFC_RETURN_ERROR_IF(o->world < HFC_EXTR_WORLD_REFERENCE || o->world > HFC_EXTR_WORLD_FLOOR,
                      HFC_EINVAL, "world: unknown kind %d", o->world);
  HFC_RETURN_ERROR_IF(o->min_corners < 4, HFC_EINVAL, "min corners: %zu is below 4",
                      o->min_corners);
  HFC_RETURN_ERROR_IF(!(o->inlier_px > 0), HFC_EINVAL, "inlier threshold: %g px is not > 0",
                      o->inlier_px);
  HFC_RETURN_ERROR_IF(o->max_iterations < 1 || o->threads < 1, HFC_EINVAL,
                      "iterations and threads must be >= 1");
  return 0;
}

void hfc_extr_result_free(hfc_extr_result *r) {
  if (!r) return;
  free(r->K);
  free(r->R);
  free(r->t);
  free(r->frame_used);
  free(r->board_R);
  free(r->board_t);
  free(r->residuals);
  free(r->camera_rms);
  free(r->camera_obs);
  free(r);
}

/* ---- PnP ---- */

/* Gauss-Newton (Levenberg-Marquardt damped, Huber-weighted) on the pose of one view. */
static void pnp_refine(const hfc_intrinsics *K, size_t n, const double *X, const double *uv,
                       double R[9], double t[3]) {
  double lambda = 1e-3;
  double cost = INFINITY;
  for (int it = 0; it < PNP_ITERATIONS; it++) {
    double H[36] = {0}, g[6] = {0}, c = 0;
    int ok = 1;
    for (size_t i = 0; i < n && ok; i++) {
      double p[2], J[12];
      if (hfc_camera_project_world(K, R, t, X + 3 * i, p, NULL, NULL, NULL, J) != 0) {
        ok = 0;
        break;
      }
      double r[2] = {p[0] - uv[2 * i], p[1] - uv[2 * i + 1]};
      double e = sqrt(r[0] * r[0] + r[1] * r[1]);
      double w = e <= PNP_HUBER_PX ? 1 : PNP_HUBER_PX / e;
      c += e <= PNP_HUBER_PX ? e * e : 2 * PNP_HUBER_PX * e - PNP_HUBER_PX * PNP_HUBER_PX;
      for (int a = 0; a < 6; a++) {
        g[a] += w * (J[a] * r[0] + J[6 + a] * r[1]);
        for (int b = 0; b < 6; b++) H[6 * a + b] += w * (J[a] * J[b] + J[6 + a] * J[6 + b]);
      }
    }
    if (!ok) return;
    if (it > 0 && c > cost) { /* the last step made it worse: undo was not kept, so damp */
      lambda *= 10;
    } else {
      lambda = lambda > 1e-9 ? lambda / 3 : lambda;
    }
    cost = c;
    for (int a = 0; a < 6; a++) H[7 * a] *= 1 + lambda;
    double d[6];
    for (int a = 0; a < 6; a++) d[a] = -g[a];
    if (chol_solve(H, 6, d) != 0) return;
    /* Try the step; keep it only when it lowers the cost. */
    double w[3] = {d[0], d[1], d[2]}, dR[9], R2[9], t2[3];
    hfc_rot_rodrigues_to_matrix(w, dR);
    m3_mul(dR, R, R2);
    for (int k = 0; k < 3; k++) t2[k] = t[k] + d[3 + k];
    double c2 = 0;
    int ok2 = 1;
    for (size_t i = 0; i < n; i++) {
      double p[2];
      if (hfc_camera_project_world(K, R2, t2, X + 3 * i, p, NULL, NULL, NULL, NULL) != 0) {
        ok2 = 0;
        break;
      }
      double e = hypot(p[0] - uv[2 * i], p[1] - uv[2 * i + 1]);
      c2 += e <= PNP_HUBER_PX ? e * e : 2 * PNP_HUBER_PX * e - PNP_HUBER_PX * PNP_HUBER_PX;
    }
    if (ok2 && c2 <= c) {
      memcpy(R, R2, sizeof R2);
      memcpy(t, t2, sizeof t2);
      if (c - c2 <= 1e-12 * (c + 1e-30)) return;
    } else {
      lambda *= 10;
      if (lambda > 1e8) return;
    }
  }
}

int hfc_extr_pnp_planar(const hfc_intrinsics *K, size_t n, const int *ids, const double *uv,
                        size_t n_board_points, const double *board_xyz, double R[9],
                        double t[3]) {
  int rc = 0;
  double *X = NULL, *xy = NULL, *pix = NULL;
  HFC_NEW_ARRAY(X, 3 * n + 1);
  HFC_NEW_ARRAY(xy, 2 * n + 1);
  HFC_NEW_ARRAY(pix, 2 * n + 1);
  if (!X || !xy || !pix) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t m = 0;
  for (size_t i = 0; i < n; i++) {
    if (ids[i] < 0 || (size_t)ids[i] >= n_board_points)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "corner id %d is not a board point (0..%zu)", ids[i],
                    n_board_points - 1);
    const double *B = board_xyz + 3 * (size_t)ids[i];
    if (fabs(B[2]) > 1e-9 * (fabs(B[0]) + fabs(B[1]) + 1))
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "board point %d has z = %g: the board must be planar",
                    ids[i], B[2]);
    double xd[2] = {(uv[2 * i] - K->cx) / K->fx, (uv[2 * i + 1] - K->cy) / K->fy}, xu[2];
    if (hfc_camera_undistort(K->dist, xd, xu) != 0) {
      hfc_error_clear();
      continue;
    }
    memcpy(X + 3 * m, B, 3 * sizeof *B);
    xy[2 * m] = xu[0];
    xy[2 * m + 1] = xu[1];
    pix[2 * m] = uv[2 * i];
    pix[2 * m + 1] = uv[2 * i + 1];
    m++;
  }
  if (m < 4) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%zu usable corners, PnP needs 4", m);

  /* Hartley normalisation of both point sets. */
  double mb[2] = {0, 0}, mi[2] = {0, 0}, sb = 0, si = 0;
  for (size_t i = 0; i < m; i++) {
    mb[0] += X[3 * i], mb[1] += X[3 * i + 1];
    mi[0] += xy[2 * i], mi[1] += xy[2 * i + 1];
  }
  for (int k = 0; k < 2; k++) mb[k] /= (double)m, mi[k] /= (double)m;
  for (size_t i = 0; i < m; i++) {
    sb += hypot(X[3 * i] - mb[0], X[3 * i + 1] - mb[1]);
    si += hypot(xy[2 * i] - mi[0], xy[2 * i + 1] - mi[1]);
  }
  sb /= (double)m, si /= (double)m;
  if (!(sb > 0) || !(si > 0)) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "all corners coincide");
  double kb = M_SQRT2 / sb, ki = M_SQRT2 / si;
  double M[81] = {0};
  for (size_t i = 0; i < m; i++) {
    double bx = (X[3 * i] - mb[0]) * kb, by = (X[3 * i + 1] - mb[1]) * kb;
    double ix = (xy[2 * i] - mi[0]) * ki, iy = (xy[2 * i + 1] - mi[1]) * ki;
    double r1[9] = {bx, by, 1, 0, 0, 0, -ix * bx, -ix * by, -ix};
    double r2[9] = {0, 0, 0, bx, by, 1, -iy * bx, -iy * by, -iy};
    for (int a = 0; a < 9; a++)
      for (int b = 0; b < 9; b++) M[9 * a + b] += r1[a] * r1[b] + r2[a] * r2[b];
  }
  double ev[9], V[81];
  jacobi_eigen(M, 9, ev, V);
  int imin = 0, isec = -1;
  for (int i = 1; i < 9; i++)
    if (ev[i] < ev[imin]) imin = i;
  for (int i = 0; i < 9; i++)
    if (i != imin && (isec < 0 || ev[i] < ev[isec])) isec = i;
  /* A second near-zero eigenvalue: the corners are collinear, the homography is not unique. */
  if (!(ev[isec] > 1e-10 * (ev[isec] + fabs(ev[imin]) + 1e-300) && ev[isec] > 1e-12))
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "the corners are collinear");
  double Hn[9];
  for (int i = 0; i < 9; i++) Hn[i] = V[9 * i + imin];
  /* H = Ti^-1 Hn Tb with Tb = [kb 0 -kb mb; ...], Ti^-1 = [1/ki 0 mi; ...]. */
  double Tb[9] = {kb, 0, -kb * mb[0], 0, kb, -kb * mb[1], 0, 0, 1};
  double Tii[9] = {1 / ki, 0, mi[0], 0, 1 / ki, mi[1], 0, 0, 1};
  double H[9];
  m3_mul(Hn, Tb, H);
  m3_mul(Tii, H, H);
  double h1[3] = {H[0], H[3], H[6]}, h2[3] = {H[1], H[4], H[7]}, h3[3] = {H[2], H[5], H[8]};
  double lam = 2 / (v3_norm(h1) + v3_norm(h2));
  if (h3[2] * lam < 0) lam = -lam; /* the board lies in front of the camera */
  double r1[3], r2[3], r3[3];
  for (int k = 0; k < 3; k++) r1[k] = h1[k] * lam, r2[k] = h2[k] * lam, t[k] = h3[k] * lam;
  double n1 = v3_norm(r1);
  for (int k = 0; k < 3; k++) r1[k] /= n1;
  double d = r1[0] * r2[0] + r1[1] * r2[1] + r1[2] * r2[2];
  for (int k = 0; k < 3; k++) r2[k] -= d * r1[k];
  double n2 = v3_norm(r2);
  for (int k = 0; k < 3; k++) r2[k] /= n2;
  r3[0] = r1[1] * r2[2] - r1[2] * r2[1];
  r3[1] = r1[2] * r2[0] - r1[0] * r2[2];
  r3[2] = r1[0] * r2[1] - r1[1] * r2[0];
  for (int k = 0; k < 3; k++) R[3 * k] = r1[k], R[3 * k + 1] = r2[k], R[3 * k + 2] = r3[k];
  if (!(isfinite(t[0]) && isfinite(t[1]) && isfinite(t[2])))
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "degenerate homography");
  pnp_refine(K, m, X, pix, R, t);
out:
  free(X);
  free(xy);
  free(pix);
  return rc;
}

/* ---- robust pose averaging ---- */

/* Average of k poses (R row-major, t): the candidate agreeing with the most others (angle <=
 * AVG_ANGLE_DEG and translation within AVG_TRANS_FRAC of its length), then the mean of the
 * candidates agreeing with it (quaternions sign-aligned). */
static void pose_average(size_t k, const double (*R)[9], const double (*t)[3], double Ro[9],
                         double to[3]) {
  size_t best = 0, best_n = 0;
  double best_s = INFINITY;
  for (size_t i = 0; i < k; i++) {
    size_t n_in = 0;
    double s = 0;
    double tol = AVG_TRANS_FRAC * v3_norm(t[i]) + 1e-9;
    for (size_t j = 0; j < k; j++) {
      double a = rot_angle_deg(R[i], R[j]);
      double dt[3] = {t[i][0] - t[j][0], t[i][1] - t[j][1], t[i][2] - t[j][2]};
      double e = fmax(a / AVG_ANGLE_DEG, v3_norm(dt) / tol);
      if (e <= 1) n_in++;
      s += fmin(e, 1);
    }
    if (n_in > best_n || (n_in == best_n && s < best_s)) best = i, best_n = n_in, best_s = s;
  }
  double q0[4], qs[4] = {0, 0, 0, 0}, ts[3] = {0, 0, 0};
  hfc_rot_matrix_to_quat(R[best], q0);
  double tol = AVG_TRANS_FRAC * v3_norm(t[best]) + 1e-9;
  size_t n_in = 0;
  for (size_t j = 0; j < k; j++) {
    double a = rot_angle_deg(R[best], R[j]);
    double dt[3] = {t[best][0] - t[j][0], t[best][1] - t[j][1], t[best][2] - t[j][2]};
    if (fmax(a / AVG_ANGLE_DEG, v3_norm(dt) / tol) > 1) continue;
    double q[4];
    hfc_rot_matrix_to_quat(R[j], q);
    double dot = q[0] * q0[0] + q[1] * q0[1] + q[2] * q0[2] + q[3] * q0[3];
    for (int c = 0; c < 4; c++) qs[c] += dot < 0 ? -q[c] : q[c];
    for (int c = 0; c < 3; c++) ts[c] += t[j][c];
    n_in++;
  }
  hfc_rot_quat_to_matrix(qs, Ro);
  for (int c = 0; c < 3; c++) to[c] = ts[c] / (double)n_in;
}

/* ---- the calibration ---- */

#define FRAME_NO(p, f) ((p)->frame_numbers ? (p)->frame_numbers[f] : (long)(f))

typedef struct view_pose {
  int ok;
  double R[9], t[3]; /* board-to-camera */
} view_pose;

static void list_names(char *buf, size_t cap, const hfc_extr_problem *p, const int *mask,
                       int want, size_t max_names) {
  size_t used = 0, shown = 0, total = 0;
  buf[0] = 0;
  for (size_t c = 0; c < p->n_cameras; c++) {
    if (mask[c] != want) continue;
    total++;
    if (shown >= max_names) continue;
    int w = snprintf(buf + used, cap - used, "%s%s", shown ? ", " : "", p->camera_names[c]);
    if (w < 0 || (size_t)w >= cap - used) break;
    used += (size_t)w;
    shown++;
  }
  if (total > shown && used + 8 < cap) snprintf(buf + used, cap - used, ", ...");
}

int hfc_extr_calibrate(const hfc_extr_problem *p, const hfc_extr_opts *o, hfc_extr_result **out) {
  int rc = 0;
  size_t nc = p->n_cameras, nf = p->n_frames, nv = p->n_views;
  long *view_of = NULL;
  view_pose *vp = NULL;
  size_t *w = NULL, *n_views_cam = NULL, *obs_view = NULL;
  int *comp = NULL, *in_tree = NULL, *parent = NULL;
  size_t *order = NULL;
  double (*cR)[9] = NULL, (*ct)[3] = NULL, (*aR)[9] = NULL, (*at)[3] = NULL;
  double *cam_pose = NULL, *cam_intr = NULL, *board_pose = NULL, *res = NULL;
  hfc_ceres_ba_obs *obs = NULL, *obs2 = NULL;
  int *obs_corner = NULL;
  hfc_extr_result *r = NULL;
  *out = NULL;

  HFC_FORWARD_IF_ERROR(hfc_extr_opts_check(o));
  HFC_RETURN_ERROR_IF(nc < 1 || nf < 1, HFC_EINVAL, "extrinsics: no cameras or no frames");
  HFC_RETURN_ERROR_IF(p->n_board_points < 4, HFC_EINVAL, "extrinsics: the board has %zu points",
                      p->n_board_points);

  HFC_NEW_ARRAY(view_of, nc * nf);
  HFC_NEW_ZEROED(vp, nv + 1);
  HFC_NEW_ZEROED(w, nc * nc);
  HFC_NEW_ZEROED(n_views_cam, nc);
  HFC_NEW_ARRAY(comp, nc);
  HFC_NEW_ZEROED(in_tree, nc);
  HFC_NEW_ARRAY(parent, nc);
  HFC_NEW_ARRAY(order, nc);
  HFC_NEW_ARRAY(cR, nc);
  HFC_NEW_ARRAY(ct, nc);
  HFC_NEW_ARRAY(aR, nc + nf);
  HFC_NEW_ARRAY(at, nc + nf);
  if (!view_of || !vp || !w || !n_views_cam || !comp || !parent || !in_tree || !order || !cR ||
      !ct || !aR || !at) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t i = 0; i < nc * nf; i++) view_of[i] = -1;

  /* 1. PnP per view. */
  for (size_t v = 0; v < nv; v++) {
    const hfc_extr_view *V = &p->views[v];
    if (V->camera >= nc || V->frame >= nf)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "extrinsics: view %zu: camera %zu / frame %zu out of range",
                    v, V->camera, V->frame);
    if (view_of[V->camera * nf + V->frame] >= 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: frame %ld: two views", p->camera_names[V->camera],
                    FRAME_NO(p, V->frame));
    view_of[V->camera * nf + V->frame] = (long)v;
    if (V->n < o->min_corners) continue;
    int prc = hfc_extr_pnp_planar(&p->K[V->camera], V->n, V->ids, V->uv, p->n_board_points,
                                  p->board_xyz, vp[v].R, vp[v].t);
    if (prc == HFC_EINVAL) {
      char msg[256];
      snprintf(msg, sizeof msg, "%s", hfc_error_message());
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: frame %ld: %s", p->camera_names[V->camera],
                    FRAME_NO(p, V->frame), msg);
    }
    if (prc < 0) { /* degenerate view: not an error of the input as a whole */
      hfc_error_clear();
      continue;
    }
    vp[v].ok = 1;
    n_views_cam[V->camera]++;
  }
  for (size_t c = 0; c < nc; c++)
    if (n_views_cam[c] == 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: no board view with >= %zu corners in any frame",
                    p->camera_names[c], o->min_corners);

  /* 2. Pose graph: co-visibility weights, the largest component, the reference camera. */
  for (size_t f = 0; f < nf; f++)
    for (size_t a = 0; a < nc; a++) {
      long va = view_of[a * nf + f];
      if (va < 0 || !vp[va].ok) continue;
      for (size_t b = a + 1; b < nc; b++) {
        long vb = view_of[b * nf + f];
        if (vb < 0 || !vp[vb].ok) continue;
        w[a * nc + b]++;
        w[b * nc + a]++;
      }
    }
  for (size_t c = 0; c < nc; c++) comp[c] = (int)c;
  for (int changed = 1; changed;) { /* label propagation: nc is small */
    changed = 0;
    for (size_t a = 0; a < nc; a++)
      for (size_t b = 0; b < nc; b++)
        if (w[a * nc + b] && comp[b] < comp[a]) comp[a] = comp[b], changed = 1;
  }
  {
    int best = -1;
    size_t best_n = 0;
    for (size_t c = 0; c < nc; c++) {
      size_t n = 0;
      for (size_t d = 0; d < nc; d++) n += comp[d] == (int)c;
      if (n > best_n) best = (int)c, best_n = n;
    }
    if (best_n < nc) {
      char outside[512], inside[512];
      int *mask = comp;
      for (size_t c = 0; c < nc; c++) mask[c] = comp[c] == best;
      list_names(outside, sizeof outside, p, mask, 0, 12);
      list_names(inside, sizeof inside, p, mask, 1, 4);
      HFC_FAIL_GOTO(rc, out, HFC_EMISMATCH,
                    "%s: never %s the board in the same frame as %s, directly or through "
                    "other cameras (no board frame links them)",
                    outside, nc - best_n > 1 ? "see" : "sees", inside);
    }
  }
  size_t ref = 0, ref_w = 0;
  for (size_t c = 0; c < nc; c++) {
    size_t s = 0;
    for (size_t d = 0; d < nc; d++) s += w[c * nc + d];
    if (s > ref_w) ref = c, ref_w = s;
  }
  /* Prim's maximum spanning tree from the reference camera. */
  in_tree[ref] = 1;
  parent[ref] = -1;
  order[0] = ref;
  memset(cR[ref], 0, sizeof cR[ref]);
  cR[ref][0] = cR[ref][4] = cR[ref][8] = 1;
  memset(ct[ref], 0, sizeof ct[ref]);
  for (size_t k = 1; k < nc; k++) {
    size_t ba = 0, bb = 0, bw = 0;
    for (size_t a = 0; a < nc; a++)
      if (in_tree[a])
        for (size_t b = 0; b < nc; b++)
          if (!in_tree[b] && w[a * nc + b] > bw) ba = a, bb = b, bw = w[a * nc + b];
    /* Relative pose T_bb<-ba from every shared frame, averaged. */
    size_t m = 0;
    for (size_t f = 0; f < nf; f++) {
      long va = view_of[ba * nf + f], vb = view_of[bb * nf + f];
      if (va < 0 || vb < 0 || !vp[va].ok || !vp[vb].ok) continue;
      m3_mulT(vp[vb].R, vp[va].R, aR[m]);
      double rt[3];
      m3_apply(aR[m], vp[va].t, rt);
      for (int i = 0; i < 3; i++) at[m][i] = vp[vb].t[i] - rt[i];
      m++;
    }
    double Rr[9], tr[3], tt[3];
    pose_average(m, (const double(*)[9])aR, (const double(*)[3])at, Rr, tr);
    m3_mul(Rr, cR[ba], cR[bb]);
    m3_apply(Rr, ct[ba], tt);
    for (int i = 0; i < 3; i++) ct[bb][i] = tt[i] + tr[i];
    in_tree[bb] = 1;
    parent[bb] = (int)ba;
    order[k] = bb;
  }

  /* 3. Board poses (board-to-reference) from the initialised cameras. */
  HFC_NEW_ZEROED(r, 1);
  if (!r) {
    rc = HFC_ENOMEM;
    goto out;
  }
  r->n_cameras = nc;
  r->n_frames = nf;
  r->reference_camera = ref;
  HFC_NEW_ARRAY(r->K, nc);
  HFC_NEW_ARRAY(r->R, nc);
  HFC_NEW_ARRAY(r->t, nc);
  HFC_NEW_ZEROED(r->frame_used, nf);
  HFC_NEW_ZEROED(r->board_R, nf);
  HFC_NEW_ZEROED(r->board_t, nf);
  HFC_NEW_ZEROED(r->camera_rms, nc);
  HFC_NEW_ZEROED(r->camera_obs, nc);
  HFC_NEW_ARRAY(cam_pose, 6 * nc);
  HFC_NEW_ARRAY(cam_intr, 9 * nc);
  HFC_NEW_ZEROED(board_pose, 6 * nf);
  if (!r->K || !r->R || !r->t || !r->frame_used || !r->board_R || !r->board_t || !r->camera_rms ||
      !r->camera_obs || !cam_pose || !cam_intr || !board_pose) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t f = 0; f < nf; f++) {
    size_t m = 0;
    for (size_t c = 0; c < nc; c++) {
      long v = view_of[c * nf + f];
      if (v < 0 || !vp[v].ok) continue;
      m3_tmul(cR[c], vp[v].R, aR[m]);
      double d[3] = {vp[v].t[0] - ct[c][0], vp[v].t[1] - ct[c][1], vp[v].t[2] - ct[c][2]};
      m3_tapply(cR[c], d, at[m]);
      m++;
    }
    if (m == 0) continue;
    pose_average(m, (const double(*)[9])aR, (const double(*)[3])at, r->board_R[f], r->board_t[f]);
    r->frame_used[f] = 1;
    hfc_rot_matrix_to_rodrigues(r->board_R[f], board_pose + 6 * f);
    memcpy(board_pose + 6 * f + 3, r->board_t[f], 3 * sizeof(double));
  }
  if (o->world != HFC_EXTR_WORLD_REFERENCE &&
      (o->world_frame >= nf || !r->frame_used[o->world_frame]))
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                  "frame %ld: no camera saw the board with >= %zu corners, so it cannot define "
                  "the world frame",
                  o->world_frame < nf ? FRAME_NO(p, o->world_frame) : (long)o->world_frame,
                  o->min_corners);

  /* 4. Bundle adjustment. */
  size_t n_obs = 0;
  for (size_t v = 0; v < nv; v++)
    if (vp[v].ok) n_obs += p->views[v].n;
  HFC_NEW_ARRAY(obs, n_obs + 1);
  HFC_NEW_ARRAY(obs_view, n_obs + 1);
  HFC_NEW_ARRAY(obs_corner, n_obs + 1);
  HFC_NEW_ARRAY(res, 2 * n_obs + 1);
  if (!obs || !obs_view || !obs_corner || !res) {
    rc = HFC_ENOMEM;
    goto out;
  }
  n_obs = 0;
  for (size_t v = 0; v < nv; v++) {
    if (!vp[v].ok) continue;
    const hfc_extr_view *V = &p->views[v];
    for (size_t i = 0; i < V->n; i++) {
      hfc_ceres_ba_obs *b = &obs[n_obs];
      b->camera = (int)V->camera;
      b->board = (int)V->frame;
      memcpy(b->X, p->board_xyz + 3 * (size_t)V->ids[i], sizeof b->X);
      b->uv[0] = V->uv[2 * i];
      b->uv[1] = V->uv[2 * i + 1];
      obs_view[n_obs] = v;
      obs_corner[n_obs] = V->ids[i];
      n_obs++;
    }
  }
  for (size_t c = 0; c < nc; c++) {
    hfc_rot_matrix_to_rodrigues(cR[c], cam_pose + 6 * c);
    memcpy(cam_pose + 6 * c + 3, ct[c], 3 * sizeof(double));
    const hfc_intrinsics *K = &p->K[c];
    double k9[9] = {K->fx, K->fy, K->cx, K->cy, K->dist[0], K->dist[1], K->dist[2], K->dist[3],
                    K->dist[4]};
    memcpy(cam_intr + 9 * c, k9, sizeof k9);
  }
  {
    /* Initial RMS: the same residuals with zero iterations' worth of change. */
    double ss = 0;
    for (size_t i = 0; i < n_obs; i++) {
      const hfc_ceres_ba_obs *b = &obs[i];
      double Xw[3], uvp[2];
      m3_apply(r->board_R[b->board], b->X, Xw);
      for (int k = 0; k < 3; k++) Xw[k] += r->board_t[b->board][k];
      if (hfc_camera_project_world(&p->K[b->camera], cR[b->camera], ct[b->camera], Xw, uvp, NULL,
                                   NULL, NULL, NULL) != 0)
        continue;
      ss += (uvp[0] - b->uv[0]) * (uvp[0] - b->uv[0]) + (uvp[1] - b->uv[1]) * (uvp[1] - b->uv[1]);
    }
    r->init_rms = n_obs ? sqrt(ss / (double)n_obs) : 0;
  }
  hfc_ceres_ba_opts bo = hfc_ceres_ba_opts_default();
  bo.loss = o->loss;
  bo.loss_scale = o->loss_scale;
  bo.intr_mask = o->refine_mask;
  bo.fixed_camera = (int)ref;
  bo.max_iterations = o->max_iterations;
  bo.threads = o->threads;
  hfc_ceres_ba_summary sum;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  /* Stage 1 on every corner; Cauchy's non-convex loss starts from Huber's solution, because
   * from the initialisation it can settle in a wrong minimum for a camera. */
  if (o->loss == HFC_EXTR_LOSS_CAUCHY) bo.loss = HFC_CERES_BA_LOSS_HUBER;
  HFC_CHECK_GOTO(rc, hfc_ceres_ba_solve(nc, cam_pose, cam_intr, nf, board_pose, n_obs, obs, &bo,
                                        res, &sum),
                 out);
  r->iterations = sum.iterations;
  /* Stage 2 without the corners beyond inlier_px, under the requested loss, unless that would
   * leave a camera with too few corners. */
  {
    size_t n_keep = 0, *keep_cam = r->camera_obs; /* scratch, reset below */
    memset(keep_cam, 0, nc * sizeof *keep_cam);
    HFC_NEW_ARRAY(obs2, n_obs + 1);
    if (!obs2) {
      rc = HFC_ENOMEM;
      goto out;
    }
    for (size_t i = 0; i < n_obs; i++)
      if (res[2 * i] * res[2 * i] + res[2 * i + 1] * res[2 * i + 1] <=
          o->inlier_px * o->inlier_px) {
        obs2[n_keep++] = obs[i];
        keep_cam[obs[i].camera]++;
      }
    int enough = 1;
    for (size_t c = 0; c < nc; c++) enough &= keep_cam[c] >= o->min_corners;
    memset(keep_cam, 0, nc * sizeof *keep_cam);
    if (enough && (n_keep < n_obs || bo.loss != o->loss)) {
      bo.loss = o->loss;
      HFC_CHECK_GOTO(rc, hfc_ceres_ba_solve(nc, cam_pose, cam_intr, nf, board_pose, n_keep, obs2,
                                            &bo, NULL, &sum),
                     out);
      r->iterations += sum.iterations;
    }
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  r->ba_seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
  r->final_cost = sum.final_cost;
  {
    /* Residuals of every corner (those left out of stage 2 too) at the solution. */
    double ss = 0;
    for (size_t i = 0; i < n_obs; i++) {
      const hfc_ceres_ba_obs *b = &obs[i];
      double Rc[9], Rb[9], Xw[3], uvp[2];
      const double *k9 = cam_intr + 9 * b->camera;
      hfc_intrinsics K = {k9[0], k9[1], k9[2], k9[3], {k9[4], k9[5], k9[6], k9[7], k9[8]}};
      hfc_rot_rodrigues_to_matrix(cam_pose + 6 * b->camera, Rc);
      hfc_rot_rodrigues_to_matrix(board_pose + 6 * b->board, Rb);
      m3_apply(Rb, b->X, Xw);
      for (int k = 0; k < 3; k++) Xw[k] += board_pose[6 * b->board + 3 + k];
      if (hfc_camera_project_world(&K, Rc, cam_pose + 6 * b->camera + 3, Xw, uvp, NULL, NULL,
                                   NULL, NULL) != 0)
        uvp[0] = uvp[1] = NAN;
      res[2 * i] = uvp[0] - b->uv[0];
      res[2 * i + 1] = uvp[1] - b->uv[1];
      ss += res[2 * i] * res[2 * i] + res[2 * i + 1] * res[2 * i + 1];
    }
    r->rms = n_obs ? sqrt(ss / (double)n_obs) : 0;
  }

  /* 5. Back to matrices, in the requested world frame: x_ref = RW x_world + tW. */
  for (size_t c = 0; c < nc; c++) {
    hfc_rot_rodrigues_to_matrix(cam_pose + 6 * c, r->R[c]);
    memcpy(r->t[c], cam_pose + 6 * c + 3, 3 * sizeof(double));
    const double *k9 = cam_intr + 9 * c;
    r->K[c].fx = k9[0], r->K[c].fy = k9[1], r->K[c].cx = k9[2], r->K[c].cy = k9[3];
    memcpy(r->K[c].dist, k9 + 4, 5 * sizeof(double));
  }
  for (size_t f = 0; f < nf; f++)
    if (r->frame_used[f]) {
      hfc_rot_rodrigues_to_matrix(board_pose + 6 * f, r->board_R[f]);
      memcpy(r->board_t[f], board_pose + 6 * f + 3, 3 * sizeof(double));
    }
  if (o->world != HFC_EXTR_WORLD_REFERENCE) {
    double RW[9], tW[3];
    memcpy(RW, r->board_R[o->world_frame], sizeof RW);
    memcpy(tW, r->board_t[o->world_frame], sizeof tW);
    if (o->world == HFC_EXTR_WORLD_FLOOR) {
      /* x_board = S x_world + c0, S = diag(1, -1, -1), c0 = corner 0. */
      double S[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1}, c0w[3];
      m3_apply(RW, p->board_xyz, c0w);
      for (int k = 0; k < 3; k++) tW[k] += c0w[k];
      m3_mul(RW, S, RW);
    }
    for (size_t c = 0; c < nc; c++) {
      double tt[3];
      m3_apply(r->R[c], tW, tt);
      for (int k = 0; k < 3; k++) r->t[c][k] += tt[k];
      m3_mul(r->R[c], RW, r->R[c]);
    }
    for (size_t f = 0; f < nf; f++)
      if (r->frame_used[f]) {
        double d[3] = {r->board_t[f][0] - tW[0], r->board_t[f][1] - tW[1],
                       r->board_t[f][2] - tW[2]};
        m3_tapply(RW, d, r->board_t[f]);
        m3_tmul(RW, r->board_R[f], r->board_R[f]);
      }
  }

  /* Residuals and statistics. */
  HFC_NEW_ARRAY(r->residuals, n_obs + 1);
  if (!r->residuals) {
    rc = HFC_ENOMEM;
    goto out;
  }
  r->n_residuals = n_obs;
  double ss_in = 0;
  for (size_t i = 0; i < n_obs; i++) {
    hfc_extr_residual *e = &r->residuals[i];
    const hfc_extr_view *V = &p->views[obs_view[i]];
    e->camera = V->camera;
    e->frame = V->frame;
    e->corner_id = obs_corner[i];
    e->uv_obs[0] = obs[i].uv[0];
    e->uv_obs[1] = obs[i].uv[1];
    e->uv_proj[0] = obs[i].uv[0] + res[2 * i];
    e->uv_proj[1] = obs[i].uv[1] + res[2 * i + 1];
    double s = res[2 * i] * res[2 * i] + res[2 * i + 1] * res[2 * i + 1];
    r->camera_rms[V->camera] += s;
    r->camera_obs[V->camera]++;
    if (s <= o->inlier_px * o->inlier_px) {
      ss_in += s;
      r->n_inliers++;
    }
  }
  for (size_t c = 0; c < nc; c++)
    r->camera_rms[c] = r->camera_obs[c] ? sqrt(r->camera_rms[c] / (double)r->camera_obs[c]) : 0;
  r->rms_inlier = r->n_inliers ? sqrt(ss_in / (double)r->n_inliers) : 0;
  *out = r;
  r = NULL;
out:
  free(view_of);
  free(vp);
  free(w);
  free(n_views_cam);
  free(comp);
  free(in_tree);
  free(parent);
  free(order);
  free(cR);
  free(ct);
  free(aR);
  free(at);
  free(cam_pose);
  free(cam_intr);
  free(board_pose);
  free(res);
  free(obs);
  free(obs2);
  free(obs_view);
  free(obs_corner);
  hfc_extr_result_free(r);
  return rc;
}
