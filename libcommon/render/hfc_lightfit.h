/* Lighting fit (METHOD.md section 5, stage 3): the 27 SH coefficients of one camera from
 * foreground pixels of many frames, with the geometry and albedo fixed.
 *
 * Model per pixel and channel c: observed_c = albedo_c * sum_k coeffs[9 c + k] y_k(n), linear in
 * the coefficients (render/hfc_sh.h), so each channel is a 9-unknown least-squares problem.
 * Robustness: Huber IRLS. Each iteration solves the weighted normal equations (Cholesky, with a
 * 1e-12 * trace ridge against rank deficiency), takes the residuals r, a robust scale
 * s = 1.4826 * median |r| and weights w = 1 for |r| <= k s, k s / |r| otherwise (k = huber_k,
 * 1.345 by default: 95% efficiency on Gaussian noise). Channels are solved independently.
 * Samples are accumulated in order and every sum runs in that order, so the result is
 * deterministic. */
#ifndef HFC_LIGHTFIT_H
#define HFC_LIGHTFIT_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"

typedef struct hfc_lightfit hfc_lightfit;

typedef struct hfc_lightfit_opts {
  int iterations;  /* IRLS iterations after the plain least-squares start (default 10) */
  double huber_k;  /* Huber threshold in robust standard deviations (default 1.345) */
} hfc_lightfit_opts;
hfc_lightfit_opts hfc_lightfit_opts_default(void);

typedef struct hfc_lightfit_stats {
  size_t n_samples;
  double rms[3];      /* per channel, unweighted RMS residual of the final solution */
  double scale[3];    /* per channel, final robust scale 1.4826 * MAD */
  double frac_down[3]; /* per channel, fraction of samples with Huber weight < 1 */
} hfc_lightfit_stats;

/* An empty sample set. Caller frees with hfc_lightfit_free. */
int hfc_lightfit_create(hfc_lightfit **out);
void hfc_lightfit_free(hfc_lightfit *f);
size_t hfc_lightfit_n_samples(const hfc_lightfit *f);

/* Adds one sample: n a world-space normal (normalised here; zero or non-finite normals and
 * non-finite values are skipped, returning 1), albedo and observed colour in 0..1. */
int hfc_lightfit_add(hfc_lightfit *f, const double n[3], const double albedo[3],
                     const double observed[3]);

/* Selection of pixels from one view, for hfc_lightfit_add_view. */
typedef struct hfc_lightfit_view_opts {
  int n_samples;   /* pixels drawn at random (without replacement) from the eligible ones;
                      all of them when fewer */
  int edge_margin; /* eligible: every pixel within this Chebyshev distance (px) is both
                      inside the mask and rendered by the mesh (default 2) */
  uint64_t seed;   /* selection seed (combine the tool's --seed with camera and frame) */
  int ssaa;        /* 0 or 1: the raster has the image's size; s > 1: the raster is s x the
                      image in each direction and each pixel's design row is the mean over its
                      s x s subsamples (for anti-aliased images: match the renderer's factor) */
} hfc_lightfit_view_opts;

/* Adds samples from a view whose mesh r has just drawn (hfc_raster_draw with the same m):
 * image (RGB or RGBA, any type, the raster's size) gives the observed colour, mask (first
 * channel >= half of full scale is foreground; the raster's size) restricts to the actor,
 * albedo as hfc_render_pixel_albedo, normal from the raster (m->normals required). label
 * names the view in messages. *n_added (may be NULL) receives the number of samples added. */
int hfc_lightfit_add_view(hfc_lightfit *f, const hfc_raster *r, const hfc_raster_mesh *m,
                          const hfc_render_albedo *albedo, const hfc_image *image,
                          const hfc_image *mask, const hfc_lightfit_view_opts *o,
                          const char *label, size_t *n_added);

/* Solves for coeffs[27] ([channel][9], hfc_sh.h). HFC_ERANGE naming label when there are
 * fewer than 9 samples or a channel's system is singular (all albedos 0, one normal...).
 * stats may be NULL. */
int hfc_lightfit_solve(const hfc_lightfit *f, const hfc_lightfit_opts *o, const char *label,
                       double coeffs[27], hfc_lightfit_stats *stats);

/* Adds one sample from its design rows a[9 c + k] (the albedo of channel c times SH basis
 * value k, or a pixel's mean of those) and the observed colour; 1 when not finite. */
int hfc_lightfit_add_rows(hfc_lightfit *f, const double a[27], const double observed[3]);

/* Unweighted RMS rendering residual per channel of the samples under coeffs[27] (a fitted or a
 * known lighting), so that two lightings can be compared on the same pixels. */
int hfc_lightfit_rms(const hfc_lightfit *f, const double coeffs[27], double rms[3]);

#endif
