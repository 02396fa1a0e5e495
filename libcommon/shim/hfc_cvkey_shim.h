/* OpenCV's morphology, connected components and rank filters for the keyer, behind a C
 * interface. Buffers are tight row-major arrays of w x h (stride w), borrowed for the call.
 * Masks are uint8 with 0 = unset and any other value = set; outputs are 0/1.
 * Every function returns 0 or a negative hfc_status with a message; no exception escapes. */
#ifndef HFC_CVKEY_SHIM_H
#define HFC_CVKEY_SHIM_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hfc_cvkey_morph_op {
  HFC_CVKEY_ERODE = 0,
  HFC_CVKEY_DILATE = 1,
  HFC_CVKEY_OPEN = 2, /* erode then dilate: removes parts thinner than 2r+1 */
  HFC_CVKEY_CLOSE = 3 /* dilate then erode: closes gaps narrower than 2r+1 */
} hfc_cvkey_morph_op;

/* Morphology of mask in place with a (2r+1)-wide structuring element: a disc when `disc`,
 * else a square. Pixels outside the image count as unset for dilation and as set for erosion
 * (so erosion does not eat in from the frame border). r == 0 only normalises to 0/1. */
int hfc_cvkey_morph(uint8_t *mask, int w, int h, hfc_cvkey_morph_op op, int r, int disc);

typedef struct hfc_cvkey_component {
  int64_t area;
  int32_t x, y, w, h; /* bounding box */
} hfc_cvkey_component;

/* Labels the set pixels of mask into connected components (connectivity 4 or 8).
 * labels (w*h int32, caller-allocated) receives 0 for unset pixels and 1..n for components;
 * *comps (caller frees with free()) receives n + 1 entries, entry 0 describing the unset
 * pixels. The labelling order is OpenCV's; callers that select components must break ties
 * by position, not by label. */
int hfc_cvkey_components(const uint8_t *mask, int w, int h, int connectivity, int32_t *labels,
                         int *n, hfc_cvkey_component **comps);

/* Square-window minimum and maximum of a float image (window 2r+1; the border replicates).
 * Either output may be NULL. */
int hfc_cvkey_minmax(const float *src, int w, int h, int r, float *out_min, float *out_max);

#ifdef __cplusplus
}
#endif

#endif
