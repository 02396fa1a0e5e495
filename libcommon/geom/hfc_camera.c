#include "geom/hfc_camera.h"

#include <math.h>
#include <string.h>

#include "core/hfc_error.h"

typedef struct model_info {
  int id;
  const char *name;
  int n_params;
} model_info;

static const model_info MODELS[] = {
    {HFC_CAMERA_SIMPLE_PINHOLE, "SIMPLE_PINHOLE", 3},
    {HFC_CAMERA_PINHOLE, "PINHOLE", 4},
    {HFC_CAMERA_SIMPLE_RADIAL, "SIMPLE_RADIAL", 4},
    {HFC_CAMERA_RADIAL, "RADIAL", 5},
    {HFC_CAMERA_OPENCV, "OPENCV", 8},
    {HFC_CAMERA_FULL_OPENCV, "FULL_OPENCV", 12},
};
#define N_MODELS (sizeof MODELS / sizeof MODELS[0])

static const model_info *find_model(int id) {
  for (size_t i = 0; i < N_MODELS; i++)
    if (MODELS[i].id == id) return &MODELS[i];
  return NULL;
}

int hfc_camera_model_n_params(int model_id) {
  const model_info *m = find_model(model_id);
  return m ? m->n_params : -1;
}

const char *hfc_camera_model_name(int model_id) {
  const model_info *m = find_model(model_id);
  return m ? m->name : NULL;
}

int hfc_camera_model_from_name(const char *name) {
  for (size_t i = 0; name && i < N_MODELS; i++)
    if (strcmp(MODELS[i].name, name) == 0) return MODELS[i].id;
  return -1;
}

/* Models whose first parameter is a single focal length. */
static int single_focal(int model_id) {
  return model_id == HFC_CAMERA_SIMPLE_PINHOLE || model_id == HFC_CAMERA_SIMPLE_RADIAL ||
         model_id == HFC_CAMERA_RADIAL;
}

int hfc_camera_check(const hfc_camera *cam, const char *label) {
  const model_info *m = find_model(cam->model_id);
  HFC_RETURN_ERROR_IF(!m, HFC_EUNSUPPORTED, "%s: unsupported camera model id %d", label,
                      (int)cam->model_id);
  HFC_RETURN_ERROR_IF(cam->width < 1 || cam->height < 1, HFC_ERANGE,
                      "%s: image size %dx%d is not positive", label, (int)cam->width,
                      (int)cam->height);
  for (int i = 0; i < m->n_params; i++)
    HFC_RETURN_ERROR_IF(!isfinite(cam->params[i]), HFC_ERANGE,
                        "%s: %s parameter %d is not a finite number", label, m->name, i + 1);
  int two_focals = !single_focal(cam->model_id) && cam->model_id != HFC_CAMERA_SIMPLE_PINHOLE;
  HFC_RETURN_ERROR_IF(!(cam->params[0] > 0) || (two_focals && !(cam->params[1] > 0)), HFC_ERANGE,
                      "%s: focal length must be positive", label);
  return HFC_OK;
}

int hfc_camera_get_intrinsics(const hfc_camera *cam, const char *label, hfc_intrinsics *out) {
  const double *p = cam->params;
  memset(out, 0, sizeof *out);
  switch (cam->model_id) {
    case HFC_CAMERA_SIMPLE_PINHOLE:
    case HFC_CAMERA_SIMPLE_RADIAL:
    case HFC_CAMERA_RADIAL:
      out->fx = out->fy = p[0];
      out->cx = p[1];
      out->cy = p[2];
      if (cam->model_id != HFC_CAMERA_SIMPLE_PINHOLE) out->dist[0] = p[3];
      if (cam->model_id == HFC_CAMERA_RADIAL) out->dist[1] = p[4];
      return HFC_OK;
    case HFC_CAMERA_PINHOLE:
    case HFC_CAMERA_OPENCV:
    case HFC_CAMERA_FULL_OPENCV:
      out->fx = p[0];
      out->fy = p[1];
      out->cx = p[2];
      out->cy = p[3];
      if (cam->model_id == HFC_CAMERA_PINHOLE) return HFC_OK;
      memcpy(out->dist, p + 4, 4 * sizeof(double));
      if (cam->model_id == HFC_CAMERA_OPENCV) return HFC_OK;
      out->dist[4] = p[8];
      HFC_RETURN_ERROR_IF(p[9] != 0 || p[10] != 0 || p[11] != 0, HFC_EUNSUPPORTED,
                          "%s: FULL_OPENCV with nonzero k4, k5, k6 (rational distortion) is "
                          "not supported",
                          label);
      return HFC_OK;
    default:
      return hfc_error_set(HFC_EUNSUPPORTED, "%s: unsupported camera model id %d", label,
                           (int)cam->model_id);
  }
}

/* Can model_id hold `in` exactly? */
static int representable(const hfc_intrinsics *in, int model_id) {
  const double *d = in->dist;
  int same_f = in->fx == in->fy;
  switch (model_id) {
    case HFC_CAMERA_SIMPLE_PINHOLE:
      return same_f && !d[0] && !d[1] && !d[2] && !d[3] && !d[4];
    case HFC_CAMERA_PINHOLE:
      return !d[0] && !d[1] && !d[2] && !d[3] && !d[4];
    case HFC_CAMERA_SIMPLE_RADIAL:
      return same_f && !d[1] && !d[2] && !d[3] && !d[4];
    case HFC_CAMERA_RADIAL:
      return same_f && !d[2] && !d[3] && !d[4];
    case HFC_CAMERA_OPENCV:
      return !d[4];
    case HFC_CAMERA_FULL_OPENCV:
      return 1;
    default:
      return 0;
  }
}

int hfc_camera_from_intrinsics(const hfc_intrinsics *in, int width, int height, int model_id,
                               const char *label, hfc_camera *out) {
  memset(out, 0, sizeof *out);
  if (model_id < 0) {
    for (size_t i = 0; i < N_MODELS; i++)
      if (representable(in, MODELS[i].id)) {
        model_id = MODELS[i].id;
        break;
      }
  } else {
    HFC_RETURN_ERROR_IF(!find_model(model_id), HFC_EUNSUPPORTED,
                        "%s: unsupported camera model id %d", label, model_id);
    HFC_RETURN_ERROR_IF(!representable(in, model_id), HFC_EINVAL,
                        "%s: camera model %s cannot hold these intrinsics (fx %.17g, fy %.17g, "
                        "dist %g %g %g %g %g)",
                        label, hfc_camera_model_name(model_id), in->fx, in->fy, in->dist[0],
                        in->dist[1], in->dist[2], in->dist[3], in->dist[4]);
  }
  out->model_id = model_id;
  out->width = width;
  out->height = height;
  double *p = out->params;
  if (single_focal(model_id) || model_id == HFC_CAMERA_SIMPLE_PINHOLE) {
    p[0] = in->fx;
    p[1] = in->cx;
    p[2] = in->cy;
    if (model_id != HFC_CAMERA_SIMPLE_PINHOLE) p[3] = in->dist[0];
    if (model_id == HFC_CAMERA_RADIAL) p[4] = in->dist[1];
  } else {
    p[0] = in->fx;
    p[1] = in->fy;
    p[2] = in->cx;
    p[3] = in->cy;
    if (model_id != HFC_CAMERA_PINHOLE) memcpy(p + 4, in->dist, 4 * sizeof(double));
    if (model_id == HFC_CAMERA_FULL_OPENCV) p[8] = in->dist[4];
  }
  return HFC_OK;
}

/* ---- rotations ---- */

int hfc_rot_quat_normalize(double q[4]) {
  double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(n > 0) || !isfinite(n)) return HFC_ERANGE;
  double s = (q[0] < 0 ? -1.0 : 1.0) / n;
  for (int i = 0; i < 4; i++) q[i] *= s;
  return HFC_OK;
}

void hfc_rot_quat_to_matrix(const double qin[4], double R[9]) {
  double q[4] = {qin[0], qin[1], qin[2], qin[3]};
  if (hfc_rot_quat_normalize(q) != HFC_OK) {
    q[0] = 1;
    q[1] = q[2] = q[3] = 0;
  }
  double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z);
  R[1] = 2 * (x * y - w * z);
  R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);
  R[4] = 1 - 2 * (x * x + z * z);
  R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);
  R[7] = 2 * (y * z + w * x);
  R[8] = 1 - 2 * (x * x + y * y);
}

/* Shepperd (1978): compute the largest of |qw|, |qx|, |qy|, |qz| from the diagonal, the others
 * from off-diagonal sums and differences divided by it, so nothing divides by a small number. */
void hfc_rot_matrix_to_quat(const double R[9], double q[4]) {
  double tr = R[0] + R[4] + R[8];
  if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
    double s = 2 * sqrt(1 + tr);
    q[0] = 0.25 * s;
    q[1] = (R[7] - R[5]) / s;
    q[2] = (R[2] - R[6]) / s;
    q[3] = (R[3] - R[1]) / s;
  } else if (R[0] >= R[4] && R[0] >= R[8]) {
    double s = 2 * sqrt(1 + R[0] - R[4] - R[8]);
    q[0] = (R[7] - R[5]) / s;
    q[1] = 0.25 * s;
    q[2] = (R[1] + R[3]) / s;
    q[3] = (R[2] + R[6]) / s;
  } else if (R[4] >= R[8]) {
    double s = 2 * sqrt(1 + R[4] - R[0] - R[8]);
    q[0] = (R[2] - R[6]) / s;
    q[1] = (R[1] + R[3]) / s;
    q[2] = 0.25 * s;
    q[3] = (R[5] + R[7]) / s;
  } else {
    double s = 2 * sqrt(1 + R[8] - R[0] - R[4]);
    q[0] = (R[3] - R[1]) / s;
    q[1] = (R[2] + R[6]) / s;
    q[2] = (R[5] + R[7]) / s;
    q[3] = 0.25 * s;
  }
  if (hfc_rot_quat_normalize(q) != HFC_OK) {
    q[0] = 1;
    q[1] = q[2] = q[3] = 0;
  }
}

/* R = I + a [r]x + b [r]x^2 with a = sin(th)/th, b = (1 - cos(th))/th^2 = 2 sin^2(th/2)/th^2
 * (the half-angle form avoids the cancellation in 1 - cos). Below 1e-4 rad the Taylor series
 * a = 1 - th^2/6, b = 1/2 - th^2/24 is exact to double precision (next terms ~ th^4/120). */
void hfc_rot_rodrigues_to_matrix(const double r[3], double R[9]) {
  double th2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  double th = sqrt(th2);
  double a, b;
  if (th < 1e-4) {
    a = 1 - th2 / 6;
    b = 0.5 - th2 / 24;
  } else {
    double sh = sin(0.5 * th);
    a = sin(th) / th;
    b = 2 * sh * sh / th2;
  }
  double x = r[0], y = r[1], z = r[2];
  /* [r]x^2 = r r^T - th^2 I */
  R[0] = 1 + b * (x * x - th2);
  R[1] = -a * z + b * x * y;
  R[2] = a * y + b * x * z;
  R[3] = a * z + b * x * y;
  R[4] = 1 + b * (y * y - th2);
  R[5] = -a * x + b * y * z;
  R[6] = -a * y + b * x * z;
  R[7] = a * x + b * y * z;
  R[8] = 1 + b * (z * z - th2);
}

/* Through the unit quaternion with qw >= 0: angle = 2 atan2(|v|, qw) is well conditioned
 * everywhere, including near 0 and near pi (where extracting the axis from R - R^T is not). */
void hfc_rot_quat_to_rodrigues(const double qin[4], double r[3]) {
  double q[4] = {qin[0], qin[1], qin[2], qin[3]};
  if (hfc_rot_quat_normalize(q) != HFC_OK) {
    r[0] = r[1] = r[2] = 0;
    return;
  }
  double s = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  /* angle / s = 2 atan2(s, w) / s -> 2 / w (1 - s^2 / (3 w^2)) for small s. */
  double f = s < 1e-8 ? 2 / q[0] : 2 * atan2(s, q[0]) / s;
  r[0] = f * q[1];
  r[1] = f * q[2];
  r[2] = f * q[3];
}

void hfc_rot_rodrigues_to_quat(const double r[3], double q[4]) {
  double th2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  double th = sqrt(th2);
  double f = th < 1e-4 ? 0.5 - th2 / 48 : sin(0.5 * th) / th;
  q[0] = cos(0.5 * th);
  q[1] = f * r[0];
  q[2] = f * r[1];
  q[3] = f * r[2];
}

void hfc_rot_matrix_to_rodrigues(const double R[9], double r[3]) {
  double q[4];
  hfc_rot_matrix_to_quat(R, q);
  hfc_rot_quat_to_rodrigues(q, r);
}

void hfc_pose_center(const double R[9], const double t[3], double c[3]) {
  for (int i = 0; i < 3; i++) c[i] = -(R[i] * t[0] + R[3 + i] * t[1] + R[6 + i] * t[2]);
}

/* ---- distortion ---- */

void hfc_camera_distort(const double d[5], const double xu[2], double xd[2], double J_x[4],
                        double J_dist[10]) {
  double x = xu[0], y = xu[1];
  double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  double r2 = x * x + y * y;
  double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  double xy = x * y;
  xd[0] = x * radial + 2 * p1 * xy + p2 * (r2 + 2 * x * x);
  xd[1] = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * xy;
  if (J_x) {
    double dr = k1 + r2 * (2 * k2 + 3 * k3 * r2); /* d radial / d r2 */
    J_x[0] = radial + 2 * x * x * dr + 2 * p1 * y + 6 * p2 * x;
    J_x[1] = 2 * xy * dr + 2 * p1 * x + 2 * p2 * y;
    J_x[2] = 2 * xy * dr + 2 * p1 * x + 2 * p2 * y;
    J_x[3] = radial + 2 * y * y * dr + 6 * p1 * y + 2 * p2 * x;
  }
  if (J_dist) {
    double r4 = r2 * r2, r6 = r4 * r2;
    J_dist[0] = x * r2;
    J_dist[1] = x * r4;
    J_dist[2] = 2 * xy;
    J_dist[3] = r2 + 2 * x * x;
    J_dist[4] = x * r6;
    J_dist[5] = y * r2;
    J_dist[6] = y * r4;
    J_dist[7] = r2 + 2 * y * y;
    J_dist[8] = 2 * xy;
    J_dist[9] = y * r6;
  }
}

static double resid_norm(const double dist[5], const double x[2], const double xd[2], double f[2],
                         double J[4]) {
  hfc_camera_distort(dist, x, f, J, NULL);
  double a = fabs(f[0] - xd[0]), b = fabs(f[1] - xd[1]);
  return a > b ? a : b;
}

int hfc_camera_undistort(const double dist[5], const double xd[2], double xu[2]) {
  if (!dist[0] && !dist[1] && !dist[2] && !dist[3] && !dist[4]) {
    xu[0] = xd[0];
    xu[1] = xd[1];
    return HFC_OK;
  }
  int rc = HFC_OK;
  double x[2] = {xd[0], xd[1]}, f[2], J[4];
  double scale = fmax(1.0, fmax(fabs(xd[0]), fabs(xd[1])));
  double tol = HFC_UNDISTORT_TOL * scale;
  if (!isfinite(xd[0]) || !isfinite(xd[1]))
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "undistort: point (%g, %g) is not finite", xd[0], xd[1]);
  double res = resid_norm(dist, x, xd, f, J);
  for (int it = 0; it < HFC_UNDISTORT_MAX_ITER && !(res <= tol); it++) {
    double det = J[0] * J[3] - J[1] * J[2];
    if (!isfinite(det) || fabs(det) < 1e-300)
      HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "undistort: singular distortion Jacobian at (%g, %g)",
                    x[0], x[1]);
    double r0 = f[0] - xd[0], r1 = f[1] - xd[1];
    double dx0 = -(J[3] * r0 - J[1] * r1) / det;
    double dx1 = -(-J[2] * r0 + J[0] * r1) / det;
    double lam = 1.0, xn[2], fn[2], Jn[4], resn = INFINITY;
    for (int h = 0; h < 30; h++, lam *= 0.5) {
      xn[0] = x[0] + lam * dx0;
      xn[1] = x[1] + lam * dx1;
      resn = resid_norm(dist, xn, xd, fn, Jn);
      if (resn < res) break;
    }
    if (!(resn < res)) break; /* stalled: reported below */
    x[0] = xn[0];
    x[1] = xn[1];
    memcpy(f, fn, sizeof f);
    memcpy(J, Jn, sizeof J);
    res = resn;
  }
  if (!(res <= tol))
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE,
                  "undistort: no convergence for (%g, %g) after %d iterations (residual %.3g)",
                  xd[0], xd[1], HFC_UNDISTORT_MAX_ITER, res);
  double r2 = x[0] * x[0] + x[1] * x[1];
  double radial = 1 + r2 * (dist[0] + r2 * (dist[1] + r2 * dist[4]));
  if (!(J[0] * J[3] - J[1] * J[2] > 0) || !(radial > 0))
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE,
                  "undistort: (%g, %g) lies beyond the fold of the distortion model", xd[0], xd[1]);
  xu[0] = x[0];
  xu[1] = x[1];
  return HFC_OK;
fail:
  xu[0] = xu[1] = NAN;
  return rc;
}

/* ---- projection ---- */

int hfc_camera_project(const hfc_intrinsics *K, const double Xc[3], double uv[2], double J_Xc[6],
                       double J_K[18]) {
  if (!(Xc[2] > 0)) {
    uv[0] = uv[1] = NAN;
    return 1;
  }
  double iz = 1.0 / Xc[2];
  double xn[2] = {Xc[0] * iz, Xc[1] * iz}, xd[2], Jx[4], Jd[10];
  hfc_camera_distort(K->dist, xn, xd, J_Xc ? Jx : NULL, J_K ? Jd : NULL);
  uv[0] = K->fx * xd[0] + K->cx;
  uv[1] = K->fy * xd[1] + K->cy;
  if (J_Xc) {
    /* duv/dXc = diag(fx, fy) * Jx * dxn/dXc, dxn/dXc = [[1/z, 0, -x/z], [0, 1/z, -y/z]]. */
    for (int r = 0; r < 2; r++) {
      double f = r ? K->fy : K->fx;
      double a = f * Jx[2 * r], b = f * Jx[2 * r + 1];
      J_Xc[3 * r + 0] = a * iz;
      J_Xc[3 * r + 1] = b * iz;
      J_Xc[3 * r + 2] = -(a * xn[0] + b * xn[1]) * iz;
    }
  }
  if (J_K) {
    memset(J_K, 0, 18 * sizeof(double));
    J_K[HFC_INTR_FX] = xd[0];
    J_K[HFC_INTR_CX] = 1;
    J_K[9 + HFC_INTR_FY] = xd[1];
    J_K[9 + HFC_INTR_CY] = 1;
    for (int j = 0; j < 5; j++) {
      J_K[HFC_INTR_K1 + j] = K->fx * Jd[j];
      J_K[9 + HFC_INTR_K1 + j] = K->fy * Jd[5 + j];
    }
  }
  return 0;
}

int hfc_camera_project_world(const hfc_intrinsics *K, const double R[9], const double t[3],
                             const double Xw[3], double uv[2], double J_Xw[6], double J_Xc[6],
                             double J_K[18], double J_pose[12]) {
  double a[3], Xc[3], Jc[6];
  for (int i = 0; i < 3; i++) {
    a[i] = R[3 * i] * Xw[0] + R[3 * i + 1] * Xw[1] + R[3 * i + 2] * Xw[2];
    Xc[i] = a[i] + t[i];
  }
  int need_c = J_Xw || J_Xc || J_pose;
  int rc = hfc_camera_project(K, Xc, uv, need_c ? Jc : NULL, J_K);
  if (rc) return rc;
  if (J_Xc) memcpy(J_Xc, Jc, sizeof Jc);
  if (J_Xw)
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 3; c++)
        J_Xw[3 * r + c] = Jc[3 * r] * R[c] + Jc[3 * r + 1] * R[3 + c] + Jc[3 * r + 2] * R[6 + c];
  if (J_pose) {
    /* exp([w]x) a ~ a + w x a = a - [a]x w, so dXc/dw = -[a]x. */
    const double S[9] = {0, a[2], -a[1], -a[2], 0, a[0], a[1], -a[0], 0};
    for (int r = 0; r < 2; r++) {
      for (int c = 0; c < 3; c++) {
        J_pose[6 * r + c] = Jc[3 * r] * S[c] + Jc[3 * r + 1] * S[3 + c] + Jc[3 * r + 2] * S[6 + c];
        J_pose[6 * r + 3 + c] = Jc[3 * r + c];
      }
    }
  }
  return 0;
}

int hfc_camera_unproject(const hfc_intrinsics *K, const double uv[2], double ray[3]) {
  double xd[2] = {(uv[0] - K->cx) / K->fx, (uv[1] - K->cy) / K->fy}, xu[2];
  HFC_FORWARD_IF_ERROR(hfc_camera_undistort(K->dist, xd, xu));
  ray[0] = xu[0];
  ray[1] = xu[1];
  ray[2] = 1;
  return HFC_OK;
}

int hfc_camera_unproject_world(const hfc_intrinsics *K, const double R[9], const double t[3],
                               const double uv[2], double origin[3], double dir[3]) {
  double ray[3];
  HFC_FORWARD_IF_ERROR(hfc_camera_unproject(K, uv, ray));
  double n = sqrt(ray[0] * ray[0] + ray[1] * ray[1] + 1);
  for (int i = 0; i < 3; i++) dir[i] = (R[i] * ray[0] + R[3 + i] * ray[1] + R[6 + i]) / n;
  hfc_pose_center(R, t, origin);
  return HFC_OK;
}
