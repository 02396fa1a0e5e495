/* Board bundle adjustment in Ceres behind a plain C interface: camera poses, board poses and
 * (optionally) intrinsics refined against the pixel observations of known board points.
 *
 * Parameter layout (all arrays are caller-owned, read on entry and overwritten with the result):
 *   cam_pose   6 doubles per camera: rotation vector w (axis * angle, radians) then t, the
 *              world-to-camera pose x_cam = R(w) x_world + t;
 *   cam_intr   9 doubles per camera in hfc_intrinsics order (fx, fy, cx, cy, k1, k2, p1, p2, k3),
 *              OpenCV's radial-tangential model as geom/hfc_camera.h projects it;
 *   board_pose 6 doubles per board pose (one per frame): rotation vector then t, the
 *              board-to-world transform X_world = R(w) X_board + t.
 * An observation is the pixel uv of board point X (board frame) seen by one camera in one
 * board pose; its residual is project(cam, board, X) - uv (2 values, pixels).
 *
 * The gauge (a rigid motion of everything) is removed by holding one camera's pose fixed
 * (fixed_camera); the scale is set by the board's geometry. Every function returns 0 or a
 * negative hfc_status with one message; no C++ exception escapes. Nothing is printed. */
#ifndef HFC_CERES_BA_SHIM_H
#define HFC_CERES_BA_SHIM_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hfc_ceres_ba_loss {
  HFC_CERES_BA_LOSS_NONE = 0,   /* squared error */
  HFC_CERES_BA_LOSS_HUBER = 1,  /* rho(s) = s for s <= a^2, 2 a sqrt(s) - a^2 beyond */
  HFC_CERES_BA_LOSS_CAUCHY = 2  /* rho(s) = a^2 log(1 + s / a^2) */
} hfc_ceres_ba_loss;

/* Plain data. */
typedef struct hfc_ceres_ba_obs {
  int camera;    /* index into the cameras */
  int board;     /* index into the board poses */
  double X[3];   /* the point in the board frame (metres) */
  double uv[2];  /* observed pixel */
} hfc_ceres_ba_obs;

typedef struct hfc_ceres_ba_opts {
  int loss;             /* hfc_ceres_ba_loss */
  double loss_scale;    /* a, pixels (> 0 unless loss is NONE) */
  unsigned intr_mask;   /* bit i set: refine intrinsic i (HFC_INTR_FX = bit 0 ... K3 = bit 8) */
  int fixed_camera;     /* camera whose pose is held (the gauge), or -1 for none */
  int max_iterations;   /* Levenberg-Marquardt iterations (>= 1) */
  int threads;          /* Ceres threads (>= 1) */
} hfc_ceres_ba_opts;

/* Plain data. Costs are Ceres's: 1/2 sum rho(|r|^2). */
typedef struct hfc_ceres_ba_summary {
  double initial_cost, final_cost;
  double rms;       /* sqrt(sum |r|^2 / n_obs) after the solve, loss not applied (pixels) */
  int iterations;   /* LM iterations taken */
  int converged;    /* 1 when Ceres stopped on a tolerance, 0 on the iteration limit */
} hfc_ceres_ba_summary;

/* {HUBER, 1.0, 0, 0, 100, 1} */
hfc_ceres_ba_opts hfc_ceres_ba_opts_default(void);

/* Solves in place (layout above). residuals: NULL, or 2 * n_obs doubles that receive the final
 * residuals in observation order. Observations with an index out of range are HFC_EINVAL;
 * a solve that Ceres reports as failed (not merely unconverged) is HFC_ERANGE. */
int hfc_ceres_ba_solve(size_t n_cameras, double *cam_pose, double *cam_intr, size_t n_boards,
                       double *board_pose, size_t n_obs, const hfc_ceres_ba_obs *obs,
                       const hfc_ceres_ba_opts *opts, double *residuals,
                       hfc_ceres_ba_summary *summary);

#ifdef __cplusplus
}
#endif

#endif
