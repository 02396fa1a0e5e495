/* Robust multi-view triangulation of 2D keypoints (OpenPose JSON per camera + the studio's
 * calibration), for hfc-rig's skeleton from the scan frames (issue 6, criterion 2).
 *
 * Per point, from its observations (camera, pixel, confidence c >= min_confidence):
 *   1. confidence-weighted DLT on undistorted normalised coordinates (each view's two rows
 *      scaled by c), over all views;
 *   2. RANSAC over view pairs (every pair when there are few views, in a fixed order; no
 *      randomness): the hypothesis with the most views within reproj_px (ties: the smallest sum
 *      of c-weighted squared errors) wins, then its inliers are re-triangulated (weighted DLT);
 *   3. IRLS: Gauss-Newton on the confidence-weighted reprojection error with Huber weights
 *      (scale reproj_px / 2), inlier set re-evaluated at each iteration.
 * A point needs at least min_views inlier views in front of the cameras; otherwise it is
 * "missing" (n_inliers 0, X NaN, confidence 0).
 *
 * Pixel convention: OpenPose files use x = u - 0.5, y = v - 0.5 (docs/synth.md); the reader
 * converts to the COLMAP convention of hfc_studio (u = x + 0.5). Lens distortion is honoured.
 *
 * Several frames: frame f's points are mapped into the reference frame by the caller's rigid
 * transform (NULL: identity; for a turntable scan, the inverse turntable rotation), then
 * averaged per point with weights confidence_f (a frame where the point is missing does not
 * count). */
#ifndef HFC_TRIANGULATE_H
#define HFC_TRIANGULATE_H

#include <stddef.h>
#include <stdint.h>

#include "io/hfc_studio.h"

/* Points per person in the hfc_makehuman 137 order: BODY_25 (0..24), left hand (25..45),
 * right hand (46..66), face (67..136). */
#define HFC_TRI_N_POINTS 137

typedef struct hfc_tri_opts {
  double min_confidence; /* observations below are ignored; default 0.2 */
  double reproj_px;      /* inlier threshold in pixels; default 6 */
  int min_views;         /* default 2 */
  int max_iterations;    /* Gauss-Newton / IRLS iterations; default 10 */
} hfc_tri_opts;

void hfc_tri_opts_default(hfc_tri_opts *o);
int hfc_tri_opts_check(const hfc_tri_opts *o);

/* One observation of a point. */
typedef struct hfc_tri_obs {
  size_t cam;        /* camera index in the studio */
  double uv[2];      /* COLMAP pixel convention */
  double confidence; /* 0..1 */
} hfc_tri_obs;

/* Result for one point. */
typedef struct hfc_tri_point {
  double X[3];       /* world; NaN when missing */
  double confidence; /* mean confidence of the inlier views; 0 when missing */
  int n_inliers;     /* inlier views; 0 when missing */
  double rms_px;     /* RMS reprojection error over the inliers */
} hfc_tri_point;

/* Triangulates one point from n_obs observations (borrowed). A point with too few views is not
 * an error: out is "missing". Errors only for bad arguments (camera index out of range). */
int hfc_tri_point_solve(const hfc_studio *s, const hfc_tri_obs *obs, size_t n_obs,
                        const hfc_tri_opts *opts, hfc_tri_point *out);

/* Triangulates the 137 points of one frame from STUDIO/SUBDIR/camXX/NNNNNN_keypoints.json
 * (subdir e.g. "gt/keypoints"; person 0 of each file, the highest-scoring when there are
 * several). A camera whose file is missing, or has nobody, contributes nothing; an unreadable
 * file is an error naming it. out [HFC_TRI_N_POINTS] is the caller's. */
int hfc_tri_frame(const hfc_studio *s, const char *subdir, int64_t frame,
                  const hfc_tri_opts *opts, hfc_tri_point *out);

/* Several frames averaged into the reference frame (see above). to_ref: NULL, or n_frames
 * row-major 3x4 rigid transforms [12 * n_frames] (x_ref = R x_f + t; borrowed). out
 * [HFC_TRI_N_POINTS] is the caller's: X is the weighted mean, confidence the mean of the
 * frames' confidences over all n_frames, n_inliers the sum, rms_px the largest. */
int hfc_tri_frames(const hfc_studio *s, const char *subdir, const int64_t *frames,
                   size_t n_frames, const double *to_ref, const hfc_tri_opts *opts,
                   hfc_tri_point *out);

#endif
