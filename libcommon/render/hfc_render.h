/* Shaded rendering on top of the rasteriser: albedo from per-vertex colours or a texture, SH
 * lighting (render/hfc_sh.h) on world-space normals, supersampled anti-aliasing and
 * compositing over a background image.
 *
 * Texture coordinates follow OBJ/PLY: u to the right, v UP, (0, 0) the bottom-left corner of
 * the image and (1, 1) its top-right corner; texel (i, j) (column i, row j from the top) has
 * its centre at ((i + 0.5) / W, 1 - (j + 0.5) / H). Sampling is bilinear between texel
 * centres; outside [0, 1] it clamps to the edge texels or wraps (repeats). */
#ifndef HFC_RENDER_H
#define HFC_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "render/hfc_raster.h"

typedef enum hfc_tex_wrap { HFC_TEX_CLAMP = 0, HFC_TEX_WRAP = 1 } hfc_tex_wrap;

/* Bilinear sample of tex (any sample type, 1..4 channels, values on hfc_image's float scale)
 * at (u, v). Writes tex->channels values to out; a non-finite u or v gives 0s. */
void hfc_render_texture_sample(const hfc_image *tex, double u, double v, hfc_tex_wrap wrap,
                               float out[4]);

/* Where the albedo comes from; exactly one of the three is set. Borrowed. */
typedef struct hfc_render_albedo {
  const uint8_t *colors;    /* [4 n_vertices] RGBA bytes (hfc_mesh colors): albedo = RGB / 255 */
  const float *colors_f;    /* [3 n_vertices] RGB in 0..1 */
  const hfc_image *texture; /* sampled at the pixel's interpolated UV (mesh needs UVs) */
  hfc_tex_wrap wrap;
} hfc_render_albedo;

/* Checks that exactly one source is set and fits the mesh; label prefixes the message. */
int hfc_render_albedo_check(const hfc_render_albedo *a, const hfc_raster_mesh *m,
                            const char *label);

/* Albedo of pixel p (index y * width + x) of the raster's last draw of m: per-vertex colours
 * interpolated with the perspective-correct barycentrics, or the texture at the pixel's UV.
 * Returns 0, or 1 for a background pixel (albedo 0). */
int hfc_render_pixel_albedo(const hfc_raster *r, const hfc_raster_mesh *m,
                            const hfc_render_albedo *a, size_t p, double albedo[3]);

/* Renders m into out (borrowed: F32, 4 channels, W x H) as straight (not premultiplied) colour
 * and coverage alpha: the raster r (borrowed, reused) must be (ss W) x (ss H); cam is the
 * camera at out's resolution (scaled by ss internally). Each subsample covered by the mesh
 * gets colour = albedo * shade(normal) (hfc_sh_color with the interpolated world-space vertex
 * normal; m->normals required); out's RGB is the mean over the covered subsamples of a pixel
 * and alpha the covered fraction (box filter). Uncovered pixels are 0, 0, 0, 0. ss >= 1. */
int hfc_render_shaded(hfc_raster *r, const hfc_raster_mesh *m, const hfc_raster_camera *cam,
                      const hfc_render_albedo *albedo, const double sh[27], int ss,
                      hfc_image *out, const char *label);

/* out = alpha * fg + (1 - alpha) * bg per pixel: fg borrowed F32 RGBA straight colour as
 * hfc_render_shaded writes it, bg borrowed RGB or RGBA of any sample type and fg's size.
 * *out is a new image of bg's type and channel count (alpha of an RGBA bg copied), owned by
 * the caller (hfc_image_free). */
int hfc_render_composite(const hfc_image *fg, const hfc_image *bg, hfc_image **out);

#endif
