/* Intrinsic calibration of one camera from board detections (OpenCV's calibrateCamera: Zhang's
 * closed form, then Levenberg-Marquardt over K, distortion and every view's pose).
 *
 * Model: OpenCV's pinhole + radial-tangential (k1, k2, p1, p2, k3), geom/hfc_camera.h; results
 * are in COLMAP's pixel convention (the top-left pixel's centre is (0.5, 0.5)), like the
 * detections of calib/hfc_board.h.
 *
 * Errors: a view's error is the RMS of its corners' reprojection distances (px), and the overall
 * RMS is sqrt(sum of squared distances / number of corners) over the kept views (the value
 * calibrateCamera returns).
 *
 * Outlier views (reject_px > 0): after each solve, the view with the largest RMS is dropped
 * while that RMS exceeds reject_px and more than min_views views remain, and the camera is solved
 * again without it; one view per round, so a single bad view cannot push good ones out. A
 * dropped view keeps the RMS it had in the solve that dropped it. */
#ifndef HFC_INTRINSICS_H
#define HFC_INTRINSICS_H

#include "calib/hfc_board.h"
#include "geom/hfc_camera.h"

typedef struct hfc_intrinsics_opts {
  int fix_aspect;      /* fx = fy */
  int zero_tangential; /* p1 = p2 = 0 */
  int fix_k3;          /* k3 = 0 */
  double reject_px;    /* outlier-view threshold (px); 0: keep every view */
  int min_views;       /* fewest views kept by the rejection, >= 3 */
} hfc_intrinsics_opts;

/* {0, 0, 0, 0.0, 3} */
hfc_intrinsics_opts hfc_intrinsics_opts_default(void);

/* Owned by the caller after hfc_intrinsics_calibrate: hfc_intrinsics_result_free. Arrays have
 * n_views entries (index = the view's position in the input). */
typedef struct hfc_intrinsics_result {
  hfc_intrinsics K;  /* COLMAP pixel convention */
  int width, height; /* image size */
  double rms;        /* over the kept views, px */
  int n_views;       /* views given */
  int n_used;        /* views kept */
  int *view_used;    /* 1 kept, 0 rejected as an outlier, -1 no detection (n < 4) */
  double *view_rms;  /* px; NaN for views without a detection */
  double *rvec;      /* 3 per view: board-to-camera Rodrigues vector (x_cam = R x_board + t) */
  double *tvec;      /* 3 per view, metres; for rejected views the pose of their last solve */
} hfc_intrinsics_result;

void hfc_intrinsics_result_free(hfc_intrinsics_result *r);

/* Calibrates from n_views detections of board b (borrowed). Views with fewer than 4 corners are
 * skipped. Every view with a detection must have the same image size (det.width x det.height).
 * labels (may be NULL) name the views (file names) in messages; camera names the camera
 * ("camera cam03: only 2 views with a board, 3 needed"). *out is zeroed first and filled on
 * success; on failure it holds nothing to free. */
int hfc_intrinsics_calibrate(const hfc_board *b, const hfc_board_detection *dets, int n_views,
                             const char *const *labels, const char *camera,
                             const hfc_intrinsics_opts *opts, hfc_intrinsics_result *out);

/* Projection of corner id of view v under the result (COLMAP pixels): 0 ok, 1 behind the
 * camera. */
int hfc_intrinsics_project(const hfc_board *b, const hfc_intrinsics_result *r, int v, int id,
                           double uv[2]);

#endif
