/* Undistortion of images and keypoints with a calibrated camera (geom/hfc_camera.h model:
 * pinhole + OpenCV radial-tangential k1 k2 p1 p2 k3).
 *
 * Pixel conventions: K and K_new are COLMAP's (the top-left pixel covers [0,1)x[0,1), its
 * centre is (0.5, 0.5)); an image pixel (i, j) is sampled at its centre (i + 0.5, j + 0.5).
 * OpenPose keypoints put that centre at (0, 0) (OpenCV's convention), so they are shifted by
 * +0.5 before and -0.5 after (hfc_undistort_openpose).
 *
 * The output camera is a pinhole (distortion zero). hfc_undistort_new_camera chooses it:
 * alpha < 0 keeps fx, fy, cx, cy; alpha in [0, 1] scales and shifts like OpenCV's
 * getOptimalNewCameraMatrix: 0 fits the largest axis-aligned rectangle of valid pixels to the
 * image (no black border), 1 keeps every source pixel in view (black corners), in between
 * interpolates the focal lengths and principal points linearly. */
#ifndef HFC_UNDISTORT_H
#define HFC_UNDISTORT_H

#include "core/hfc_image.h"
#include "geom/hfc_camera.h"
#include "io/hfc_openpose.h"

/* K_new for an output image of the same size (w x h). Errors: HFC_EINVAL for alpha > 1,
 * HFC_ERANGE when the distortion folds over the whole border. */
int hfc_undistort_new_camera(const hfc_intrinsics *K, int w, int h, double alpha,
                             hfc_intrinsics *K_new);

/* A pixel of the distorted camera K to the pinhole camera K_new (its dist ignored). Fails as
 * hfc_camera_undistort (HFC_ERANGE, out NaN). */
int hfc_undistort_pixel(const hfc_intrinsics *K, const hfc_intrinsics *K_new, const double uv[2],
                        double out[2]);
/* The inverse: a pixel of K_new to the distorted camera K (closed form). */
void hfc_undistort_distort_pixel(const hfc_intrinsics *K, const hfc_intrinsics *K_new,
                                 const double uv[2], double out[2]);

/* Remaps src (taken by camera K) to a w x h image of K_new with bilinear sampling: for every
 * output pixel centre the source position is hfc_undistort_distort_pixel; samples whose source
 * lies outside [0, W] x [0, H] are 0 (a source position within half a pixel of the border uses
 * the edge pixel). Any type and channel count; *out has src's. Caller frees with
 * hfc_image_free. */
int hfc_undistort_image(const hfc_image *src, const hfc_intrinsics *K, const hfc_intrinsics *K_new,
                        int w, int h, hfc_image **out);

/* Undistorts every keypoint of frame in place (x, y; the confidence is kept). (0, 0) keypoints
 * are OpenPose's "not detected" and stay (0, 0). A keypoint that cannot be undistorted (beyond
 * where the distortion folds over) becomes (0, 0, 0); *n_dropped counts them (may be NULL). */
int hfc_undistort_openpose(hfc_openpose_frame *frame, const hfc_intrinsics *K,
                           const hfc_intrinsics *K_new, long *n_dropped);

#endif
