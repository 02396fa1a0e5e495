/* Camera models, poses and projection.
 *
 * Two forms of the intrinsics:
 *  - hfc_camera: a COLMAP camera exactly as COLMAP stores it (model_id, width, height and the
 *    model's parameters in COLMAP's order). It round-trips through cameras.txt/.bin bit-exactly.
 *  - hfc_intrinsics: the general form every model converts to, a pinhole (fx, fy, cx, cy) with
 *    OpenCV's radial-tangential distortion (k1, k2, p1, p2, k3). OpenCV's 5-coefficient
 *    distortion from a YAML file fits it as it is. All projection functions take this form.
 *
 * Conventions (docs/formats.md has the details):
 *  - A pose maps world to camera: x_cam = R * x_world + t (COLMAP and OpenCV agree). The
 *    quaternion is (qw, qx, qy, qz), COLMAP's order, Hamilton convention. Rotation matrices are
 *    row-major double[9]: R[3*row + col].
 *  - Camera frame: x right, y down, z forward (looking direction).
 *  - Pixels: u = fx * xd + cx, v = fy * yd + cy with (xd, yd) the distorted normalised
 *    coordinates. The functions do not shift by half a pixel; the pixel convention is the one of
 *    the principal point you pass in. COLMAP cameras (hfc_camera) use COLMAP's: the top-left
 *    pixel covers [0,1)x[0,1) and its centre is (0.5, 0.5). OpenCV's principal point (YAML files)
 *    puts that centre at (0, 0), so cx_colmap = cx_opencv + 0.5 (io/hfc_camyaml.h converts).
 *
 * Jacobians are row-major: a 2xN Jacobian J has J[j] = du/dp_j and J[N + j] = dv/dp_j. Every
 * Jacobian pointer may be NULL when not wanted. */
#ifndef HFC_CAMERA_H
#define HFC_CAMERA_H

#include <stdint.h>

/* COLMAP's model ids (colmap/src/base/camera_models.h). FULL_OPENCV is included because it
 * is the only COLMAP model that holds OpenCV's k3; the projection functions support it when
 * its rational coefficients k4, k5, k6 are zero. */
typedef enum hfc_camera_model {
  HFC_CAMERA_SIMPLE_PINHOLE = 0, /* f, cx, cy */
  HFC_CAMERA_PINHOLE = 1,        /* fx, fy, cx, cy */
  HFC_CAMERA_SIMPLE_RADIAL = 2,  /* f, cx, cy, k */
  HFC_CAMERA_RADIAL = 3,         /* f, cx, cy, k1, k2 */
  HFC_CAMERA_OPENCV = 4,         /* fx, fy, cx, cy, k1, k2, p1, p2 */
  HFC_CAMERA_FULL_OPENCV = 6     /* fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6 */
} hfc_camera_model;

#define HFC_CAMERA_MAX_PARAMS 12

/* Plain data, 8 + 8 + 12 * 8 = 112 bytes:
 *   model_id  int32  hfc_camera_model (COLMAP's model id)
 *   width     int32  pixels, >= 1 (COLMAP stores uint64; we reject sizes over INT32_MAX)
 *   height    int32
 *   (4 bytes padding)
 *   params    double[12]  the model's parameters in COLMAP's order; entries past
 *                         hfc_camera_model_n_params(model_id) are zero. */
typedef struct hfc_camera {
  int32_t model_id;
  int32_t width, height;
  double params[HFC_CAMERA_MAX_PARAMS];
} hfc_camera;

/* General form. Plain data, 9 doubles in this order (also the column order of J_K below). */
typedef struct hfc_intrinsics {
  double fx, fy, cx, cy;
  double dist[5]; /* k1, k2, p1, p2, k3 (OpenCV's order) */
} hfc_intrinsics;

enum {
  HFC_INTR_FX = 0,
  HFC_INTR_FY,
  HFC_INTR_CX,
  HFC_INTR_CY,
  HFC_INTR_K1,
  HFC_INTR_K2,
  HFC_INTR_P1,
  HFC_INTR_P2,
  HFC_INTR_K3,
  HFC_INTR_COUNT /* 9 */
};

/* A world-to-camera pose as COLMAP's images.txt holds it. q need not be exactly unit:
 * every function normalises it on use. */
typedef struct hfc_pose {
  double q[4]; /* qw, qx, qy, qz */
  double t[3];
} hfc_pose;

/* ---- models ---- */

/* Number of parameters of a model, or -1 for an id this build does not support. */
int hfc_camera_model_n_params(int model_id);
/* COLMAP's name ("PINHOLE"), or NULL for an unsupported id. Borrowed constant. */
const char *hfc_camera_model_name(int model_id);
/* Model id for COLMAP's name (case-sensitive, as COLMAP), or -1. */
int hfc_camera_model_from_name(const char *name);

/* Checks a camera: supported model, 1 <= width, height, finite parameters, positive focal
 * lengths. label prefixes the message ("sparse/cameras.txt:3"). */
int hfc_camera_check(const hfc_camera *cam, const char *label);

/* Converts to the general form (exact: the general form contains every supported model).
 * Fails with HFC_EUNSUPPORTED for FULL_OPENCV with nonzero k4, k5 or k6 (the rational model);
 * label prefixes the message. */
int hfc_camera_get_intrinsics(const hfc_camera *cam, const char *label, hfc_intrinsics *out);

/* Converts from the general form. model_id -1 picks the smallest COLMAP model that holds the
 * values exactly: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV (in this
 * order). A given model that cannot hold them (PINHOLE with k1 != 0) is HFC_EINVAL; label
 * prefixes the message. */
int hfc_camera_from_intrinsics(const hfc_intrinsics *in, int width, int height, int model_id,
                               const char *label, hfc_camera *out);

/* ---- rotations ---- */

/* R (row-major) from a quaternion, normalised first. A zero quaternion gives the identity. */
void hfc_rot_quat_to_matrix(const double q[4], double R[9]);
/* Unit quaternion of a rotation matrix (Shepperd's method: stable for every angle), with
 * qw >= 0 so that the result is unique except at exactly 180 degrees. */
void hfc_rot_matrix_to_quat(const double R[9], double q[4]);
/* Rodrigues vector (axis * angle, radians) to matrix. Exact series below 1e-8 rad. */
void hfc_rot_rodrigues_to_matrix(const double r[3], double R[9]);
/* Matrix to Rodrigues vector, angle in [0, pi] (at exactly pi both signs are valid). */
void hfc_rot_matrix_to_rodrigues(const double R[9], double r[3]);
void hfc_rot_quat_to_rodrigues(const double q[4], double r[3]);
void hfc_rot_rodrigues_to_quat(const double r[3], double q[4]);
/* Scales q to unit norm and qw >= 0. Returns HFC_ERANGE (no message) for a zero or
 * non-finite q, leaving it untouched. */
int hfc_rot_quat_normalize(double q[4]);
/* Camera centre in world coordinates: -R^T t. */
void hfc_pose_center(const double R[9], const double t[3], double center[3]);

/* ---- distortion ---- */

/* OpenCV's model on normalised coordinates (dist = k1, k2, p1, p2, k3):
 *   r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
 *   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
 *   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
 * J_x (2x2) = d(xd, yd)/d(x, y); J_dist (2x5) = d(xd, yd)/d(dist). */
void hfc_camera_distort(const double dist[5], const double xu[2], double xd[2], double J_x[4],
                        double J_dist[10]);

/* Inverse of hfc_camera_distort by Newton's method from xu = xd, with step halving when a step
 * does not reduce the residual. Stops when max |distort(xu) - xd| <= HFC_UNDISTORT_TOL
 * (normalised units: 1e-12, i.e. 1e-9 px at f = 1000 px) and fails after
 * HFC_UNDISTORT_MAX_ITER iterations. Also fails when the solution lies where the distortion
 * folds over (det J_x <= 0 or radial <= 0), which happens for points far outside the image with
 * strong barrel distortion. Failure: HFC_ERANGE with a message, xu set to NaN. */
#define HFC_UNDISTORT_MAX_ITER 30
#define HFC_UNDISTORT_TOL 1e-12
int hfc_camera_undistort(const double dist[5], const double xd[2], double xu[2]);

/* ---- projection ---- */

/* Projects a camera-frame point. Returns 0, or 1 (not an error: no message) when the point is
 * not in front of the camera (Xc[2] <= 0); then uv is NaN and the Jacobians are not written.
 * J_Xc (2x3) = duv/dXc, J_K (2x9) = duv/d(fx, fy, cx, cy, k1, k2, p1, p2, k3). */
int hfc_camera_project(const hfc_intrinsics *K, const double Xc[3], double uv[2], double J_Xc[6],
                       double J_K[18]);

/* Projects a world point with pose (R row-major, t): Xc = R Xw + t. Return as above.
 * J_Xw (2x3) = duv/dXw, J_Xc (2x3) = duv/dXc, J_K (2x9) as above, J_pose (2x6) =
 * duv/d(w, t) for the update R <- exp([w]x) R (w a small rotation vector applied on the left,
 * in camera coordinates) and t <- t + dt. */
int hfc_camera_project_world(const hfc_intrinsics *K, const double R[9], const double t[3],
                             const double Xw[3], double uv[2], double J_Xw[6], double J_Xc[6],
                             double J_K[18], double J_pose[12]);

/* Pixel to camera-frame ray (x, y, 1): Xc = depth * ray. Fails as hfc_camera_undistort. */
int hfc_camera_unproject(const hfc_intrinsics *K, const double uv[2], double ray[3]);

/* Pixel to world ray: origin = camera centre, dir = unit direction in world coordinates. */
int hfc_camera_unproject_world(const hfc_intrinsics *K, const double R[9], const double t[3],
                               const double uv[2], double origin[3], double dir[3]);

#endif
