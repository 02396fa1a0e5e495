/* Exact Euclidean distance transforms of binary masks.
 *
 * Distances are between pixel centres, in pixels: pixel (x, y) is the point (x, y), and
 * d(p, S) = min over q in S of sqrt((px - qx)^2 + (py - qy)^2), exact to float rounding
 * (squared distances are integers computed exactly; one sqrt per pixel at the end).
 *
 * Foreground: a pixel is foreground when its FIRST channel is >= half of full scale:
 * u8 >= 128, u16 >= 32768, f16/f32 >= 0.5 (NaN is background). Other channels are ignored.
 * FG and BG below are the foreground and background pixel sets.
 *
 * Contour C: the foreground pixels with at least one 4-neighbour (left, right, up, down) in BG.
 * Pixels outside the image are not background, so the image border is not a contour unless the
 * mask makes it one. C is empty exactly when the mask is all background or all foreground.
 *
 * Modes (unsigned):
 *   HFC_DT_TO_CONTOUR     D(p) = d(p, C)    0 on C, >= 1 everywhere else
 *   HFC_DT_TO_FOREGROUND  D(p) = d(p, FG)   0 on FG
 *   HFC_DT_TO_BACKGROUND  D(p) = d(p, BG)   0 on BG
 * Signed (one rule per mode; negative means inside the foreground):
 *   contour:              S(p) = -d(p, C) on FG, +d(p, C) on BG (contour pixels are +0)
 *   foreground/background: S(p) = d(p, FG) - d(p, BG), i.e. -d(p, BG) on FG and +d(p, FG) on
 *                         BG; |S| >= 1 everywhere. Both modes give this same two-sided field.
 * Empty target set: the distance is +infinity (and -infinity where signed and in FG). So an
 * all-background mask gives +inf everywhere, except 0 in unsigned background mode; an
 * all-foreground mask gives +inf in unsigned contour and background modes, 0 in unsigned
 * foreground mode and -inf in every signed mode. Signed fields never hold -0.
 * max_distance > 0 clamps |value| to max_distance (sign kept; infinities become +-max_distance).
 *
 * Algorithm: Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (Theory
 * of Computing 8, 2012): a 1D pass down the columns (distance to the nearest target in the
 * column), then per row the lower envelope of the parabolas (x - q)^2 + g(q)^2 with exact
 * integer intersection tests. O(width * height); rows and column blocks run under OpenMP and the
 * result is bit-identical for any thread count. */
#ifndef HFC_DT_H
#define HFC_DT_H

#include "core/hfc_image.h"

typedef enum hfc_dt_mode {
  HFC_DT_TO_CONTOUR = 0, /* default */
  HFC_DT_TO_FOREGROUND = 1,
  HFC_DT_TO_BACKGROUND = 2
} hfc_dt_mode;

typedef struct hfc_dt_opts {
  hfc_dt_mode mode;
  int signed_dist;     /* 1: signed field as in the header comment */
  double max_distance; /* > 0 clamps |value|; 0 = no clamp */
} hfc_dt_opts;

/* Defaults: {HFC_DT_TO_CONTOUR, 0, 0}. */
hfc_dt_opts hfc_dt_opts_default(void);
/* 0 when opts are valid, else HFC_EINVAL naming the bad field. */
int hfc_dt_opts_check(const hfc_dt_opts *opts);

/* Name of a mode ("contour", "foreground", "background"); "?" when invalid. */
const char *hfc_dt_mode_name(hfc_dt_mode mode);

/* 1 when the first channel of pixel (x, y) of mask is foreground (see the header comment).
 * Borrowed mask; x, y must be inside it. */
int hfc_dt_is_foreground(const hfc_image *mask, int32_t x, int32_t y);

/* Distance transform of mask (any channel count and sample type, borrowed; opts NULL for
 * defaults). *out is a new width x height, 1-channel HFC_PIXEL_F32 image owned by the caller
 * (hfc_image_free); NULL on failure. */
int hfc_dt_compute(const hfc_image *mask, const hfc_dt_opts *opts, hfc_image **out);

#endif
