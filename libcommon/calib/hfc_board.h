/* Calibration boards: their geometry and their detection in images (chessboard and ChArUco).
 *
 * Board frame (docs/synth.md, OpenCV 4.6 contrib's ChArUco frame): origin at the outer top-left
 * corner of the squares, x right, y down, z into the board (a camera sees the printed side when
 * it looks along +z). The board has (cols + 1) x (rows + 1) squares; the top-left square is
 * black. Inner corner (i, j), 0 <= i < cols, 0 <= j < rows, is at ((i+1) s, (j+1) s, 0) with
 * s = square, and its id is j * cols + i. ChArUco markers (ids 0, 1, ... row-major) sit in the
 * white squares, centred, marker metres wide.
 *
 * Orientation (the same board point gets the same id in every camera):
 *  - ChArUco: from the marker ids (cv::aruco::interpolateCornersCharuco).
 *  - Chessboard: OpenCV's corner order is made right-handed in the image (the board's x and y
 *    axes seen from the printed side: cross(d/di, d/dj) > 0 with v down), which leaves a 180
 *    degree rotation; then the two squares diagonally outside the first and the last corner are
 *    compared: the darker one is the black top-left square. That rule decides only when the
 *    board is not symmetric under a 180 degree rotation, i.e. when squares_x + squares_y
 *    (= cols + rows + 2) is odd: 9 x 6 inner corners (10 x 7 squares) is fine, 8 x 6 or 7 x 7 are
 *    refused by hfc_board_check (use ChArUco for those).
 *
 * Pixel convention of detections: COLMAP's, the top-left pixel covers [0,1)x[0,1) and its centre
 * is (0.5, 0.5), i.e. uv = OpenCV's corner position + 0.5 (geom/hfc_camera.h). */
#ifndef HFC_BOARD_H
#define HFC_BOARD_H

#include "core/hfc_image.h"

typedef enum hfc_board_kind { HFC_BOARD_CHESSBOARD = 0, HFC_BOARD_CHARUCO = 1 } hfc_board_kind;

/* Plain data. For ChArUco, cols x rows still count inner corners (squares - 1). */
typedef struct hfc_board {
  int kind;       /* hfc_board_kind */
  int cols, rows; /* inner corners along x and y, >= 2 each */
  double square;  /* square side, metres, > 0 */
  double marker;  /* ChArUco marker side, metres, 0 < marker < square; ignored for chessboards */
  int dictionary; /* ChArUco: hfc_aruco_dict (shim/hfc_aruco_shim.h), e.g. 5 = DICT_5X5_100 */
  /* Chessboard: cornerSubPix half window (px); 0 = automatic: 11 as OpenCV's calibration sample
   * (which reproduces OpenCV's published calibration of its sample photos), capped at 0.55 x the
   * smallest corner spacing in the image so that small boards are not blurred together. */
  int subpix_window;
} hfc_board;

/* Largest cols or rows accepted. */
#define HFC_BOARD_MAX_SIDE 63

/* A chessboard of cols x rows inner corners, square metres (subpix_window 0). */
hfc_board hfc_board_chessboard(int cols, int rows, double square);
/* A ChArUco board of cols x rows inner corners; dictionary as hfc_aruco_dict. */
hfc_board hfc_board_charuco(int cols, int rows, double square, double marker, int dictionary);

/* Checks sizes, kind and dictionary, and refuses a 180-degree-symmetric chessboard (see the
 * header comment). label prefixes the message ("--pattern chessboard"); may be NULL. */
int hfc_board_check(const hfc_board *b, const char *label);

/* cols * rows. */
int hfc_board_n_points(const hfc_board *b);
/* Board-frame position (metres) of corner id (0 <= id < n_points; others give NaN). */
void hfc_board_point(const hfc_board *b, int id, double xyz[3]);

/* One image's detection. Plain data; arrays owned by the struct, released by
 * hfc_board_detection_free. ids ascending and unique; uv[2k], uv[2k+1] is corner ids[k]
 * (COLMAP pixel convention, see the header comment). A chessboard is found whole (n = cols *
 * rows, ids 0..n-1) or not at all; a ChArUco detection may be partial. */
typedef struct hfc_board_detection {
  int n;
  int *ids;
  double *uv;
  int width, height; /* size of the image it came from */
} hfc_board_detection;

/* Frees the arrays and zeroes *d (so n = 0). NULL is a no-op. */
void hfc_board_detection_free(hfc_board_detection *d);

/* Detects b in img (any channel count and sample type; converted to 8-bit gray). Returns 0 with
 * det->n == 0 when no board is found (not an error), 0 with n > 0 when found; a negative status
 * only for bad arguments or an OpenCV failure, with a message prefixed by label (the file name).
 * *det is overwritten (not freed first): pass a zeroed or freed struct. ChArUco detections with
 * fewer than 4 corners count as not found. */
int hfc_board_detect(const hfc_board *b, const hfc_image *img, const char *label,
                     hfc_board_detection *det);
/* Reads path (io/hfc_image_io.h; its errors name the file) and detects as above. */
int hfc_board_detect_file(const hfc_board *b, const char *path, hfc_board_detection *det);

#endif
