/* Baseline of bench/calib.sh: OpenCV's own calibration flow (the calib3d sample's steps:
 * findChessboardCorners, cornerSubPix 11x11, calibrateCamera with CALIB_FIX_ASPECT_RATIO) on a
 * list of images, through the raw shim functions, without our board conventions, outputs or
 * checks. Images are decoded by the same reader as hfc-calib's.
 *   calib_opencv_flow COLS ROWS SQUARE IMAGE...
 * Prints the views found, fx, the RMS and the seconds taken. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "io/hfc_image_io.h"
#include "shim/hfc_calib_cv_shim.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: calib_opencv_flow COLS ROWS SQUARE IMAGE...\n");
    return 2;
  }
  int cols = atoi(argv[1]), rows = atoi(argv[2]), n_img = argc - 4, np = cols * rows;
  double square = atof(argv[3]);
  double t0 = now();
  double *obj = malloc(sizeof(double) * 3 * (size_t)np * (size_t)n_img);
  double *img = malloc(sizeof(double) * 2 * (size_t)np * (size_t)n_img);
  int *counts = malloc(sizeof(int) * (size_t)n_img), n_views = 0, w = 0, h = 0;
  for (int i = 0; i < n_img; i++) {
    hfc_image *g = NULL;
    if (hfc_image_read_as(argv[4 + i], HFC_PIXEL_U8, 1, &g) < 0) {
      fprintf(stderr, "calib_opencv_flow: %s\n", hfc_error_message());
      return 1;
    }
    int found = 0;
    double *xy = img + 2 * (size_t)np * (size_t)n_views;
    if (hfc_calibcv_find_chessboard(g->data, g->width, g->height, g->stride, cols, rows, 11, xy,
                                    &found) < 0) {
      fprintf(stderr, "calib_opencv_flow: %s\n", hfc_error_message());
      return 1;
    }
    w = g->width;
    h = g->height;
    hfc_image_free(g);
    if (!found) continue;
    for (int k = 0; k < np; k++) {
      double *o = obj + 3 * ((size_t)np * (size_t)n_views + (size_t)k);
      o[0] = (k % cols) * square;
      o[1] = (k / cols) * square;
      o[2] = 0;
    }
    counts[n_views++] = np;
  }
  double K[4], d[5], rms;
  double *rv = malloc(sizeof(double) * 3 * (size_t)n_img), *tv = malloc(sizeof(double) * 3 * (size_t)n_img);
  double *vr = malloc(sizeof(double) * (size_t)n_img);
  if (hfc_calibcv_calibrate(n_views, counts, obj, img, w, h, HFC_CALIBCV_FIX_ASPECT, K, d, rv, tv,
                            vr, &rms) < 0) {
    fprintf(stderr, "calib_opencv_flow: %s\n", hfc_error_message());
    return 1;
  }
  double t1 = now();
  printf("opencv flow: %d of %d views, fx %.4f, RMS %.4f px, %.3f s\n", n_views, n_img, K[0], rms,
         t1 - t0);
  free(obj);
  free(img);
  free(counts);
  free(rv);
  free(tv);
  free(vr);
  return 0;
}
