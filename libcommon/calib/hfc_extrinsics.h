/* Multi-camera extrinsic calibration from synchronised views of a planar board.
 *
 * Input: per camera its intrinsics (COLMAP pixel convention, geom/hfc_camera.h), per (camera,
 * frame) the board corners detected in that camera's image of that frame (ids and pixels), and
 * the board's points in the board frame (metres, z = 0: the board is planar).
 *
 * Steps (docs/calib.md):
 *  1. PnP per view: normalised DLT homography of the undistorted corners, decomposed into R, t,
 *     then Gauss-Newton on the reprojection error with a Huber weight (3 px).
 *  2. Pose graph: two cameras that saw the same frame give one relative pose
 *     T_b<-a = T_b<-board T_a<-board^-1; the candidates of each camera pair are averaged robustly
 *     (the candidate closest to the others, then the mean of those within 2 deg and 5% of the
 *     baseline of it). The reference camera is the one with the most co-visible views; a maximum
 *     spanning tree (weights: shared frames) chains the cameras to it. Cameras that never see a
 *     frame together with the reference's component are refused, naming them.
 *  3. Board poses from the initialised cameras (robust average over the cameras seeing it).
 *  4. Bundle adjustment (shim/hfc_ceres_ba_shim.h) over all camera and board poses, with the
 *     intrinsics in refine_mask, under a robust loss; the reference camera is the gauge. Two
 *     stages: all corners (Huber when Cauchy is asked for: Cauchy is not convex), then again
 *     under the requested loss without the corners whose residual exceeds inlier_px (kept
 *     when that would leave a camera with fewer than min_corners corners).
 *  5. World frame: a board frame (world = board frame of frame F) or a floor board (below).
 *
 * Floor convention (HFC_EXTR_WORLD_FLOOR): the board of frame F lies flat on the floor, printed
 * side up. World origin = board point of corner id 0; X_world = +x_board (along the first row of
 * corners), Y_world = -y_board, Z_world = -z_board = up (the board's z points into the board,
 * i.e. down into the floor). A right-handed frame: a 180 degree turn of the board frame about
 * its x axis, shifted to corner 0.
 *
 * Units: the board's (metres). All pixels are COLMAP's convention. */
#ifndef HFC_EXTRINSICS_H
#define HFC_EXTRINSICS_H

#include <stddef.h>

#include "geom/hfc_camera.h"

/* One camera's detections in one frame. Plain data, borrowed arrays. Compatible with the board
 * detector's output (n, ids[n], uv[2n]); ids index the board points. */
typedef struct hfc_extr_view {
  size_t camera;     /* camera index */
  size_t frame;      /* frame index, < n_frames */
  size_t n;          /* corners */
  const int *ids;    /* borrowed, n corner ids */
  const double *uv;  /* borrowed, 2n pixels (COLMAP convention) */
} hfc_extr_view;

typedef enum hfc_extr_loss {
  HFC_EXTR_LOSS_NONE = 0,
  HFC_EXTR_LOSS_HUBER = 1,
  HFC_EXTR_LOSS_CAUCHY = 2
} hfc_extr_loss;

typedef enum hfc_extr_world {
  HFC_EXTR_WORLD_REFERENCE = 0, /* world = the reference camera's frame */
  HFC_EXTR_WORLD_BOARD = 1,     /* world = board frame of world_frame */
  HFC_EXTR_WORLD_FLOOR = 2      /* world from the floor board of world_frame (above) */
} hfc_extr_world;

/* Refine-mask bits: bit HFC_INTR_xx (geom/hfc_camera.h). */
#define HFC_EXTR_REFINE_FOCAL ((1u << HFC_INTR_FX) | (1u << HFC_INTR_FY))
#define HFC_EXTR_REFINE_CENTER ((1u << HFC_INTR_CX) | (1u << HFC_INTR_CY))
#define HFC_EXTR_REFINE_DIST                                                       \
  ((1u << HFC_INTR_K1) | (1u << HFC_INTR_K2) | (1u << HFC_INTR_P1) |               \
   (1u << HFC_INTR_P2) | (1u << HFC_INTR_K3))

typedef struct hfc_extr_opts {
  int loss;            /* hfc_extr_loss */
  double loss_scale;   /* pixels, > 0 */
  unsigned refine_mask;/* intrinsics refined in the bundle adjustment; 0: fixed */
  int world;           /* hfc_extr_world */
  size_t world_frame;  /* the frame for BOARD / FLOOR; it must have been seen */
  size_t min_corners;  /* views with fewer corners are ignored (>= 4) */
  double inlier_px;    /* residual norm (px) of an inlier: stage 2 and rms_inlier */
  int max_iterations;  /* bundle adjustment iterations */
  int threads;         /* Ceres threads */
} hfc_extr_opts;

/* {HUBER, 1.0 px, 0, REFERENCE, 0, 6, 3.0 px, 200, 1} */
hfc_extr_opts hfc_extr_opts_default(void);
/* Checks ranges; the message names the option. */
int hfc_extr_opts_check(const hfc_extr_opts *o);

typedef struct hfc_extr_problem {
  size_t n_cameras;
  const char *const *camera_names; /* borrowed, n_cameras names used in messages */
  const hfc_intrinsics *K;         /* borrowed, n_cameras initial intrinsics */
  size_t n_frames;
  const long *frame_numbers;       /* borrowed, n_frames numbers for messages; NULL: the index */
  size_t n_views;
  const hfc_extr_view *views;      /* borrowed; at most one view per (camera, frame) */
  size_t n_board_points;
  const double *board_xyz;         /* borrowed, 3 * n_board_points, z = 0 */
} hfc_extr_problem;

/* One observation after the solve. */
typedef struct hfc_extr_residual {
  size_t camera, frame;
  int corner_id;
  double uv_obs[2], uv_proj[2];
} hfc_extr_residual;

/* Owned by the caller: hfc_extr_result_free. */
typedef struct hfc_extr_result {
  size_t n_cameras;
  hfc_intrinsics *K;        /* n_cameras, refined (or as given) */
  double (*R)[9];           /* n_cameras world-to-camera rotations, row-major */
  double (*t)[3];           /* n_cameras translations: x_cam = R x_world + t */
  size_t reference_camera;  /* the gauge of the bundle adjustment */
  size_t n_frames;
  int *frame_used;          /* n_frames: 1 when the frame's board pose was estimated */
  double (*board_R)[9];     /* n_frames: X_world = board_R X_board + board_t (0 when unused) */
  double (*board_t)[3];
  size_t n_residuals;
  hfc_extr_residual *residuals; /* every observation used, in view order */
  double *camera_rms;       /* n_cameras: RMS (all of the camera's observations) */
  size_t *camera_obs;       /* n_cameras: observations used */
  double init_rms;          /* RMS before the bundle adjustment (after initialisation) */
  double rms;               /* sqrt(sum |r|^2 / n_obs), all observations, pixels */
  double rms_inlier;        /* the same over observations with |r| <= inlier_px */
  size_t n_inliers;
  double final_cost;        /* Ceres's cost, loss applied */
  int iterations;
  double ba_seconds;        /* wall time of the bundle adjustment (not deterministic) */
} hfc_extr_result;

void hfc_extr_result_free(hfc_extr_result *r);

/* Calibrates. Errors name the camera: "cam05: never sees the board in the same frame as
 * cam00, cam01, cam02, cam03, ..., directly or through other cameras (no board frame links
 * them)", "cam03: no board view with >= 6 corners in any frame". */
int hfc_extr_calibrate(const hfc_extr_problem *p, const hfc_extr_opts *o, hfc_extr_result **out);

/* PnP of one planar view (step 1): board-to-camera R, t with x_cam = R X_board + t. Fails with
 * HFC_ERANGE when the corners are degenerate. Exposed for tests. */
int hfc_extr_pnp_planar(const hfc_intrinsics *K, size_t n, const int *ids, const double *uv,
                        size_t n_board_points, const double *board_xyz, double R[9],
                        double t[3]);

#endif
