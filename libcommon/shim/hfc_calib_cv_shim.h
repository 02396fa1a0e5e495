/* OpenCV's calibration building blocks behind a C interface (calib3d: findChessboardCorners +
 * cornerSubPix, calibrateCamera; contrib aruco: detectMarkers + interpolateCornersCharuco).
 * Everything here uses OpenCV's pixel convention (the top-left pixel's centre is (0, 0)); the
 * callers in libcommon/calib convert to COLMAP's. Every function returns 0 or a negative
 * hfc_status with a message; no exception escapes; nothing is printed. */
#ifndef HFC_CALIB_CV_SHIM_H
#define HFC_CALIB_CV_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Chessboard of cols x rows inner corners in an 8-bit gray image (borrowed; row y at
 * gray + y * stride). On success *found is 1 and xy[2k], xy[2k+1] (caller's array of
 * 2 * cols * rows) hold the corners in OpenCV's order, refined by cornerSubPix with half window
 * subpix_window px, or with 0 the automatic one: 11 (OpenCV's calibration sample) capped at
 * 0.55 x the smallest corner spacing. *found 0 when no board was found. */
int hfc_calibcv_find_chessboard(const uint8_t *gray, int width, int height, size_t stride,
                                int cols, int rows, int subpix_window, double *xy, int *found);

/* ChArUco board of squares_x x squares_y squares (inner corners (squares_x-1) x (squares_y-1)),
 * sizes in any unit (only their ratio matters), dictionary as hfc_aruco_dict. Writes *n corners
 * (0 when none) with ids[k] ascending and xy[2k..2k+1] sub-pixel positions; the caller's arrays
 * hold (squares_x-1) * (squares_y-1) entries. */
int hfc_calibcv_detect_charuco(const uint8_t *gray, int width, int height, size_t stride,
                               int squares_x, int squares_y, double square, double marker,
                               int dictionary, int *n, int *ids, double *xy);

enum {
  HFC_CALIBCV_FIX_ASPECT = 1,      /* fx / fy = 1 (CALIB_FIX_ASPECT_RATIO from fx = fy) */
  HFC_CALIBCV_ZERO_TANGENTIAL = 2, /* p1 = p2 = 0 */
  HFC_CALIBCV_FIX_K3 = 4           /* k3 = 0 */
};

/* cv::calibrateCamera. n_points[v] points of view v; obj (3 doubles per point) and img (2 per
 * point) are concatenated over the views. Outputs (caller's arrays): K4 = fx, fy, cx, cy,
 * dist5 = k1 k2 p1 p2 k3, rvecs and tvecs (3 per view, board to camera), view_rms[v] (RMS of
 * the point distances of view v, px) and *rms (over all points, calibrateCamera's value). */
int hfc_calibcv_calibrate(int n_views, const int *n_points, const double *obj, const double *img,
                          int width, int height, int flags, double K4[4], double dist5[5],
                          double *rvecs, double *tvecs, double *view_rms, double *rms);

/* ---- drawing (OpenCV imgproc), for hfc-calib report ---- */

/* An RGB8 raster (borrowed pixels: row y at px + y * stride, 3 bytes per pixel). */
typedef struct hfc_calibcv_canvas {
  uint8_t *px;
  int width, height;
  size_t stride;
} hfc_calibcv_canvas;

/* Anti-aliased primitives in pixel coordinates (OpenCV's convention), clipped to the canvas;
 * rgb[3] 0..255; thickness in px, -1 fills (circle, rectangle). arrow: a line with a head of
 * 'tip' times its length. Text: Hershey simplex, baseline-left at (x, y), scale 1 = about 22 px
 * high. Return 0 or a negative status. */
int hfc_calibcv_draw_line(const hfc_calibcv_canvas *c, double x0, double y0, double x1, double y1,
                          const uint8_t rgb[3], int thickness);
int hfc_calibcv_draw_arrow(const hfc_calibcv_canvas *c, double x0, double y0, double x1,
                           double y1, const uint8_t rgb[3], int thickness, double tip);
int hfc_calibcv_draw_circle(const hfc_calibcv_canvas *c, double x, double y, double radius,
                            const uint8_t rgb[3], int thickness);
int hfc_calibcv_draw_rect(const hfc_calibcv_canvas *c, double x0, double y0, double x1, double y1,
                          const uint8_t rgb[3], int thickness);
int hfc_calibcv_draw_text(const hfc_calibcv_canvas *c, double x, double y, const char *text,
                          double scale, const uint8_t rgb[3]);

#ifdef __cplusplus
}
#endif

#endif
