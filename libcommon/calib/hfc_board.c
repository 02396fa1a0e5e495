/* Board geometry and detection (see hfc_board.h). OpenCV does the finding (shim); this file owns
 * the conventions: ids, the chessboard orientation rule and the pixel shift. */
#include "calib/hfc_board.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_image_io.h"
#include "shim/hfc_aruco_shim.h"
#include "shim/hfc_calib_cv_shim.h"

hfc_board hfc_board_chessboard(int cols, int rows, double square) {
  hfc_board b = {HFC_BOARD_CHESSBOARD, cols, rows, square, 0.0, 0, 0};
  return b;
}

hfc_board hfc_board_charuco(int cols, int rows, double square, double marker, int dictionary) {
  hfc_board b = {HFC_BOARD_CHARUCO, cols, rows, square, marker, dictionary, 0};
  return b;
}

static int dict_size(int dictionary) {
  switch (dictionary) {
    case HFC_ARUCO_DICT_4X4_50:
      return 50;
    case HFC_ARUCO_DICT_5X5_100:
      return 100;
    case HFC_ARUCO_DICT_6X6_250:
      return 250;
  }
  return -1;
}

int hfc_board_check(const hfc_board *b, const char *label) {
  const char *l = label ? label : "board";
  HFC_RETURN_ERROR_IF(b->kind != HFC_BOARD_CHESSBOARD && b->kind != HFC_BOARD_CHARUCO, HFC_EINVAL,
                      "%s: unknown board kind %d", l, b->kind);
  HFC_RETURN_ERROR_IF(b->cols < 2 || b->rows < 2 || b->cols > HFC_BOARD_MAX_SIDE ||
                          b->rows > HFC_BOARD_MAX_SIDE,
                      HFC_EINVAL, "%s: %dx%d inner corners is not in 2..%d per side", l, b->cols,
                      b->rows, HFC_BOARD_MAX_SIDE);
  HFC_RETURN_ERROR_IF(b->subpix_window < 0 || b->subpix_window > 64, HFC_EINVAL,
                      "%s: sub-pixel half window %d px is not in 0..64", l, b->subpix_window);
  HFC_RETURN_ERROR_IF(!(b->square > 0.0 && isfinite(b->square)), HFC_EINVAL,
                      "%s: square size %g is not a positive length", l, b->square);
  if (b->kind == HFC_BOARD_CHESSBOARD) {
    HFC_RETURN_ERROR_IF(
        (b->cols + b->rows) % 2 == 0, HFC_EINVAL,
        "%s: a chessboard of %dx%d inner corners looks the same rotated by 180 degrees, so its "
        "orientation is ambiguous; use one with cols + rows odd (e.g. 9x6) or a ChArUco board",
        l, b->cols, b->rows);
  } else {
    int nd = dict_size(b->dictionary);
    HFC_RETURN_ERROR_IF(nd < 0, HFC_EINVAL, "%s: unsupported ArUco dictionary %d", l,
                        b->dictionary);
    HFC_RETURN_ERROR_IF(!(b->marker > 0.0 && b->marker < b->square), HFC_EINVAL,
                        "%s: marker size %g is not in (0, square size %g)", l, b->marker,
                        b->square);
    int n_markers = (b->cols + 1) * (b->rows + 1) / 2;
    HFC_RETURN_ERROR_IF(n_markers > nd, HFC_EINVAL,
                        "%s: the board needs %d markers, the dictionary has %d", l, n_markers, nd);
  }
  return HFC_OK;
}

int hfc_board_n_points(const hfc_board *b) { return b->cols * b->rows; }

void hfc_board_point(const hfc_board *b, int id, double xyz[3]) {
  if (id < 0 || id >= b->cols * b->rows) {
    xyz[0] = xyz[1] = xyz[2] = NAN;
    return;
  }
  xyz[0] = (double)(id % b->cols + 1) * b->square;
  xyz[1] = (double)(id / b->cols + 1) * b->square;
  xyz[2] = 0.0;
}

void hfc_board_detection_free(hfc_board_detection *d) {
  if (!d) return;
  free(d->ids);
  free(d->uv);
  memset(d, 0, sizeof *d);
}

/* ---- chessboard orientation ---- */

typedef struct gray_view {
  const uint8_t *px;
  int w, h;
  size_t stride;
} gray_view;

/* Bilinear sample; -1 outside the image (the rule then cannot decide). */
static double sample(const gray_view *g, double x, double y) {
  if (!(x >= 0.0 && y >= 0.0 && x <= g->w - 1 && y <= g->h - 1)) return -1.0;
  int x0 = (int)x, y0 = (int)y;
  int x1 = x0 + 1 < g->w ? x0 + 1 : x0, y1 = y0 + 1 < g->h ? y0 + 1 : y0;
  double fx = x - x0, fy = y - y0;
  const uint8_t *r0 = g->px + (size_t)y0 * g->stride, *r1 = g->px + (size_t)y1 * g->stride;
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x1]);
}

/* Mean gray of the square whose centre is (a, b) square units from grid corner (ci, cj), the
 * steps di, dj (+-1) pointing into the board: a bilinear extrapolation of the corner's 2x2 cell,
 * 5x5 samples over a patch a fifth of a square wide. -1 when a sample leaves the image. */
static double square_mean(const gray_view *g, const double *xy, int cols, int ci, int cj, int di,
                          int dj, double a, double b) {
  const double *p00 = xy + 2 * (cj * cols + ci), *p10 = xy + 2 * (cj * cols + ci + di);
  const double *p01 = xy + 2 * ((cj + dj) * cols + ci), *p11 = xy + 2 * ((cj + dj) * cols + ci + di);
  double sum = 0.0;
  for (int sy = -2; sy <= 2; sy++)
    for (int sx = -2; sx <= 2; sx++) {
      double u = a + 0.05 * sx, v = b + 0.05 * sy, p[2];
      for (int c = 0; c < 2; c++)
        p[c] = p00[c] + u * (p10[c] - p00[c]) + v * (p01[c] - p00[c]) +
               u * v * (p11[c] - p10[c] - p01[c] + p00[c]);
      double s = sample(g, p[0], p[1]);
      if (s < 0.0) return -1.0;
      sum += s;
    }
  return sum / 25.0;
}

/* Puts OpenCV's chessboard corners (xy, OpenCV order) into the board's id order in place.
 * Returns 1 when decided, 0 when the outer squares cannot be seen or told apart. */
static int orient_chessboard(const gray_view *g, double *xy, int cols, int rows) {
  int n = cols * rows;
  /* Right-handed in the image (v down): the printed side faces the camera. */
  const double *c0 = xy, *ci = xy + 2 * (cols - 1), *cj = xy + 2 * (rows - 1) * cols;
  double ax = ci[0] - c0[0], ay = ci[1] - c0[1], bx = cj[0] - c0[0], by = cj[1] - c0[1];
  if (ax * by - ay * bx < 0.0) {
    for (int j = 0; j < rows; j++)
      for (int i = 0; i < cols / 2; i++) {
        double *p = xy + 2 * (j * cols + i), *q = xy + 2 * (j * cols + cols - 1 - i);
        for (int c = 0; c < 2; c++) {
          double t = p[c];
          p[c] = q[c];
          q[c] = t;
        }
      }
  }
  /* The squares diagonally outside the first and the last corner: one black, one white
   * (cols + rows odd); the black one is the top-left square. */
  /* Sampled near the corner, not at the square's centre: printed boards often cut the outer
   * row of squares short (OpenCV's sample photos do). */
  double m_first = square_mean(g, xy, cols, 0, 0, 1, 1, -0.3, -0.3);
  double m_last = square_mean(g, xy, cols, cols - 1, rows - 1, -1, -1, -0.3, -0.3);
  /* Reference contrast inside the board: squares (1, 1) black and (2, 1) white. */
  double m_black = square_mean(g, xy, cols, 0, 0, 1, 1, 0.5, 0.5);
  double m_white = square_mean(g, xy, cols, 0, 0, 1, 1, 1.5, 0.5);
  if (m_black < 0.0 || m_white < 0.0) return 0;
  double contrast = m_white - m_black, mid = 0.5 * (m_white + m_black);
  if (contrast < 10.0) return 0;
  int first_black;
  if (m_first >= 0.0 && m_last >= 0.0) {
    if (!(fabs(m_first - m_last) > 0.15 * contrast)) return 0;
    first_black = m_first < m_last;
  } else if (m_first >= 0.0 || m_last >= 0.0) {
    /* One outer square is out of the image: classify the other against the inner squares. */
    double m = m_first >= 0.0 ? m_first : m_last;
    if (!(fabs(m - mid) > 0.1 * contrast)) return 0;
    first_black = (m < mid) == (m_first >= 0.0);
  } else {
    return 0;
  }
  if (!first_black) { /* rotate by 180 degrees: id k <-> n-1-k */
    for (int k = 0; k < n / 2; k++) {
      double *p = xy + 2 * k, *q = xy + 2 * (n - 1 - k);
      for (int c = 0; c < 2; c++) {
        double t = p[c];
        p[c] = q[c];
        q[c] = t;
      }
    }
  }
  return 1;
}

/* The shim's message, prefixed with the file name (copied first: hfc_error_set overwrites the
 * buffer it would read from). */
static int prefix_error(int rc, const char *label) {
  char msg[512];
  snprintf(msg, sizeof msg, "%s", hfc_error_message());
  return hfc_error_set(rc, "%s: %s", label, msg);
}

int hfc_board_detect(const hfc_board *b, const hfc_image *img, const char *label,
                     hfc_board_detection *det) {
  const char *l = label ? label : "image";
  memset(det, 0, sizeof *det);
  HFC_FORWARD_IF_ERROR(hfc_board_check(b, l));
  hfc_image *g1 = NULL, *g8 = NULL;
  int n = hfc_board_n_points(b), rc = HFC_OK, found = 0, n_found = 0;
  int *ids = NULL;
  double *xy = NULL;
  HFC_CHECK_GOTO(rc, hfc_image_convert_channels(img, 1, &g1), out);
  HFC_CHECK_GOTO(rc, hfc_image_convert(g1, HFC_PIXEL_U8, &g8), out);
  HFC_NEW_ARRAY(ids, (size_t)n);
  HFC_NEW_ARRAY(xy, 2 * (size_t)n);
  if (!ids || !xy) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", l);
  if (b->kind == HFC_BOARD_CHESSBOARD) {
    rc = hfc_calibcv_find_chessboard(g8->data, g8->width, g8->height, g8->stride, b->cols, b->rows,
                                     b->subpix_window, xy, &found);
    if (rc < 0) {
      rc = prefix_error(rc, l);
      goto out;
    }
    gray_view gv = {g8->data, g8->width, g8->height, g8->stride};
    if (found && orient_chessboard(&gv, xy, b->cols, b->rows)) {
      n_found = n;
      for (int k = 0; k < n; k++) ids[k] = k;
    }
  } else {
    rc = hfc_calibcv_detect_charuco(g8->data, g8->width, g8->height, g8->stride, b->cols + 1,
                                    b->rows + 1, b->square, b->marker, b->dictionary, &n_found,
                                    ids, xy);
    if (rc < 0) {
      rc = prefix_error(rc, l);
      goto out;
    }
    if (n_found < 4) n_found = 0;
  }
  det->width = img->width;
  det->height = img->height;
  if (n_found > 0) {
    for (int k = 0; k < 2 * n_found; k++) xy[k] += 0.5; /* OpenCV -> COLMAP pixel centres */
    det->n = n_found;
    det->ids = ids;
    det->uv = xy;
    ids = NULL;
    xy = NULL;
  }
out:
  free(ids);
  free(xy);
  hfc_image_free(g1);
  hfc_image_free(g8);
  return rc;
}

int hfc_board_detect_file(const hfc_board *b, const char *path, hfc_board_detection *det) {
  memset(det, 0, sizeof *det);
  hfc_image *img = NULL;
  HFC_FORWARD_IF_ERROR(hfc_image_read(path, &img));
  int rc = hfc_board_detect(b, img, path, det);
  hfc_image_free(img);
  return rc;
}
