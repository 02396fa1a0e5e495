/* Green-screen keying: soft alpha, a cleaned binary mask and spill suppression.
 *
 * The method (details in docs/keying.md and at the top of hfc_key.c):
 *   1. key colour K: given, or the per-channel median of the screen-like border pixels;
 *   2. the screen: pixels whose chromaticity lies in the screen's range read off the frame
 *      border (shadows and uneven light keep chromaticity), split into regions at sharp edges;
 *      regions touching the border, and enclosed ones that are a shade of the screen predicted
 *      from them, are screen. The clean plate B (the screen behind the actor, shadows
 *      included) is their push-pull interpolation;
 *   3. core: certain foreground (not screen, not a shade of B, not on a mixing ramp toward B);
 *   4. alpha elsewhere: unmixing I = alpha F + (1 - alpha) B against nearby core colours with
 *      a shading-tolerant model, denoised where locally planar, snapped near 0 and 1;
 *   5. mask cleanup: optional open/close, the N largest connected components above a minimum
 *      area, holes filled unless they are screen; alpha made consistent with the mask.
 * The binary mask is exactly alpha >= 0.5 of the returned alpha. */
#ifndef HFC_KEY_H
#define HFC_KEY_H

#include <stdint.h>

#include "core/hfc_image.h"

typedef struct hfc_key_opts {
  int has_key;            /* 1: key_rgb is the screen colour; 0: estimate from the border */
  float key_rgb[3];       /* 0..1 */
  double tolerance;       /* (r, g) chromaticity distance from the border's screen colours that
                             still counts as screen (plus 3 noise std); default 0.03 */
  double edge_contrast;   /* log-brightness step across 3 px that splits screen regions
                             (separates dark green clothing from shadowed screen); 0.33 */
  double shadow_min;      /* darkest an enclosed region may be, as a fraction of the screen
                             predicted there, and still count as screen; default 0.62 */
  double clip_black;      /* alpha below max(clip_black, 3 noise std) becomes 0; 0.03 */
  double clip_white;      /* alpha above 1 - max(clip_white, 3 noise std) becomes 1; 0.03 */
  int morph_radius;       /* open then close the mask with a disc of this radius; 0 = off */
  int components;         /* keep the N largest connected components; 0 = all; default 1 */
  int64_t min_area;       /* drop components smaller than this (pixels); default 64 */
  int fill_holes;         /* fill holes of the mask that are not screen; default 1 */
  int soft_radius;        /* soft alpha (< 0.5) survives only this close to the mask; 24 */
  double despill_balance; /* k in G' = min(G, k max(R,B) + (1-k) mean(R,B)); default 0.5 */
} hfc_key_opts;

hfc_key_opts hfc_key_opts_default(void);
/* Validates every field; the message names the option ("key: tolerance 3 is not in ..."). */
int hfc_key_opts_check(const hfc_key_opts *opts);

typedef struct hfc_key_result {
  hfc_image *alpha;  /* 1-channel F32 in [0, 1]; owned, freed by hfc_key_result_free */
  hfc_image *mask;   /* 1-channel U8, 255 where alpha >= 0.5, else 0; owned */
  float key_rgb[3];  /* the key colour used */
  float noise_sigma; /* estimated per-channel noise std of the input (0..1 scale) */
  int n_components;  /* components kept */
  int n_holes_filled;
  double screen_fraction; /* fraction of pixels identified as clean screen */
} hfc_key_result;

/* Estimates the screen colour from the frame border: the per-channel median of the border
 * pixels (a ring of max(2, min(w,h)/50) px) whose dominant channel is the border's dominant
 * channel by a clear margin. img: 3 or 4 channels, any sample type. label names the frame in
 * errors ("a.png: no screen colour on the frame border (give the key colour)"). */
int hfc_key_estimate(const hfc_image *img, const char *label, float key_rgb[3]);

/* Keys img (3 or 4 channels, any sample type; values are read as 0..1). garbage may be NULL,
 * else a 1-channel image of the same size: where it is 0 the pixel is forced to background.
 * label names the frame in errors. On success the caller owns *out (hfc_key_result_free). */
int hfc_key_compute(const hfc_image *img, const hfc_image *garbage, const hfc_key_opts *opts,
                    const char *label, hfc_key_result *out);

void hfc_key_result_free(hfc_key_result *r);

/* Spill suppression of img where alpha > 0: the screen's dominant channel p (green for a
 * green key) is limited to k * max(others) + (1 - k) * mean(others), k = balance in [0, 1];
 * pixels with alpha == 0 are copied unchanged. *out: RGB F32, caller frees (hfc_image_free). */
int hfc_key_despill(const hfc_image *img, const hfc_image *alpha, const float key_rgb[3],
                    double balance, hfc_image **out);

#endif
