/* Procedural green-screen frames with exact ground-truth alpha, for tests, the demo and the
 * keying benchmark.
 *
 * A frame is a person-like figure (head, hair with 2-3 px flyaway strands, torso, arms with
 * fingers, legs; capsules and ellipses) in front of a studio green screen:
 *   - wall: uneven illumination (linear gradient, vignette, low-frequency blotches), a vertical
 *     seam (thin darker line) and a fold (soft ridge of light and shade);
 *   - floor: the lower part, a darker, differently tinted green joined to the wall by a soft cove;
 *   - soft cast shadows of the figure on the wall and on the floor;
 *   - textured clothing (stripes, noise), shaded skin and hair; outfits with green-ish garments
 *     (dark green shirt, olive trousers, teal top) that sit close to the screen colour;
 *   - green spill on the figure (near its outline and, weaker, everywhere);
 *   - motion blur of some limbs (coverage and texture averaged over the shutter);
 *   - per-channel Gaussian sensor noise whose variance grows with the signal.
 * Coverage is supersampled (6x6 samples, with shutter times for moving limbs). The composite is
 * exactly I = alpha * F + (1 - alpha) * B before noise, with alpha the returned ground truth,
 * F the (spilled, blur-averaged) foreground colour and B the shadowed clean plate.
 * Everything is deterministic for a seed (own PRNG, no global state, no threads).
 * JPEG artefacts are not simulated here: callers write the frame as JPEG and read it back. */
#ifndef HFC_GREENSCREEN_H
#define HFC_GREENSCREEN_H

#include <stdint.h>

#include "core/hfc_image.h"

typedef enum hfc_gs_outfit {
  HFC_GS_OUTFIT_RANDOM = -1,    /* drawn from the seed */
  HFC_GS_OUTFIT_PLAIN = 0,      /* striped or patterned shirt, jeans or dark trousers */
  HFC_GS_OUTFIT_DARK_GREEN = 1, /* dark green shirt with sleeves (touches the outline) */
  HFC_GS_OUTFIT_OLIVE = 2,      /* olive/khaki trousers and jacket */
  HFC_GS_OUTFIT_TEAL = 3        /* teal top and a teal cap */
} hfc_gs_outfit;
#define HFC_GS_N_OUTFITS 4

/* Negative values of the double fields and of `shadows` mean "draw from the seed". */
typedef struct hfc_greenscreen_opts {
  int32_t width, height; /* 64..16384 each */
  uint64_t seed;
  int outfit;         /* hfc_gs_outfit */
  double noise_sigma; /* sensor noise std at mid-grey, 0..1 scale (drawn: 0.006..0.016) */
  double motion_blur; /* blur length of the fastest limb in px (drawn: 0 or 4..14, scaled) */
  double spill;       /* spill strength 0..1 (drawn: 0.15..0.5) */
  int shadows;        /* 1: cast shadows on wall and floor, 0: none (drawn: 1) */
} hfc_greenscreen_opts;

/* Defaults: 384x384, seed 1, everything drawn from the seed. */
hfc_greenscreen_opts hfc_greenscreen_opts_default(void);
/* Checks ranges; message names the option. */
int hfc_greenscreen_opts_check(const hfc_greenscreen_opts *opts);

typedef struct hfc_greenscreen_frame {
  hfc_image *image;      /* RGB F32 composite with noise, clamped to [0, 1] */
  hfc_image *alpha;      /* 1-channel F32 ground-truth alpha in [0, 1] */
  hfc_image *foreground; /* RGB F32 noise-free F (spill included) where alpha > 0, else 0 */
  hfc_image *background; /* RGB F32 noise-free clean plate B, shadows included */
  float key_rgb[3];      /* per-channel median of B over the 2-px frame border where alpha == 0:
                            the "true screen colour" a border estimate should find */
  int outfit;            /* the outfit drawn (hfc_gs_outfit, never RANDOM) */
  double noise_sigma, motion_blur, spill; /* the values used */
  int shadows;
} hfc_greenscreen_frame;

/* Renders one frame. On success the caller owns the images: hfc_greenscreen_frame_free.
 * On failure *out holds no images. */
int hfc_greenscreen_render(const hfc_greenscreen_opts *opts, hfc_greenscreen_frame *out);
/* Frees the images and zeroes the struct; NULL is a no-op. */
void hfc_greenscreen_frame_free(hfc_greenscreen_frame *frame);

#endif
