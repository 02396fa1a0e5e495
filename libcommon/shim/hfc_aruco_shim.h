/* OpenCV contrib's ChArUco board behind a C interface: the board texture that hfc-synth warps
 * into its calibration-board images. OpenCV 4.6 (contrib aruco) conventions, which a detector
 * built on the same library reads back:
 *   - board frame: x to the right, y down across the printed board, z into it (a camera sees
 *     the printed side when it looks along +z); origin at the outer top-left corner;
 *   - the chessboard corner with id i (row-major over the (squares_x - 1) x (squares_y - 1)
 *     inner corners) is at ((i % (squares_x - 1) + 1) * square, (i / (squares_x - 1) + 1) *
 *     square, 0);
 *   - the top-left square is black; markers (ids 0, 1, ... row-major) sit in the white squares.
 * Every function returns 0 or a negative hfc_status with a message; no exception escapes. */
#ifndef HFC_ARUCO_SHIM_H
#define HFC_ARUCO_SHIM_H

#ifdef __cplusplus
extern "C" {
#endif

#include "core/hfc_image.h"

/* Predefined dictionaries supported (OpenCV's cv::aruco::PREDEFINED_DICTIONARY_NAME). */
typedef enum hfc_aruco_dict {
  HFC_ARUCO_DICT_4X4_50 = 0,
  HFC_ARUCO_DICT_5X5_100 = 5,
  HFC_ARUCO_DICT_6X6_250 = 10
} hfc_aruco_dict;

/* The board drawn at px_per_square pixels per square, no margin: a new 1-channel U8 image of
 * squares_x * px_per_square by squares_y * px_per_square pixels, 0 black, 255 white.
 * marker_ratio = marker side / square side (0 < ratio < 1). *out: caller frees with
 * hfc_image_free. */
int hfc_aruco_charuco_texture(int squares_x, int squares_y, double marker_ratio, int dict,
                              int px_per_square, hfc_image **out);

#ifdef __cplusplus
}
#endif

#endif
