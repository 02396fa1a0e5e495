/* Texture sampling, shaded rendering with supersampling, compositing. */
#include "render/hfc_render.h"

#include <math.h>
#include <string.h>

#include "core/hfc_error.h"
#include "render/hfc_sh.h"

/* Texel index along one axis for a continuous texel coordinate s (texel centres at integers). */
static void axis(double s, int n, hfc_tex_wrap wrap, int *i0, int *i1, double *f) {
  if (wrap == HFC_TEX_WRAP) {
    double m = fmod(s, (double)n);
    if (m < 0) m += n;
    double fl = floor(m);
    *f = m - fl;
    int i = (int)fl;
    if (i >= n) i = 0; /* m rounded up to n */
    *i0 = i;
    *i1 = i + 1 == n ? 0 : i + 1;
  } else {
    if (s < 0) s = 0;
    if (s > n - 1) s = n - 1;
    double fl = floor(s);
    int i = (int)fl;
    *f = s - fl;
    *i0 = i;
    *i1 = i + 1 < n ? i + 1 : n - 1;
  }
}

void hfc_render_texture_sample(const hfc_image *tex, double u, double v, hfc_tex_wrap wrap,
                               float out[4]) {
  int nc = tex->channels;
  if (!isfinite(u) || !isfinite(v)) {
    for (int c = 0; c < nc; c++) out[c] = 0;
    return;
  }
  int x0, x1, y0, y1;
  double fx, fy;
  axis(u * tex->width - 0.5, tex->width, wrap, &x0, &x1, &fx);
  axis((1.0 - v) * tex->height - 0.5, tex->height, wrap, &y0, &y1, &fy);
  const void *r0 = hfc_image_row(tex, y0), *r1 = hfc_image_row(tex, y1);
  for (int c = 0; c < nc; c++) {
    double a = hfc_image_sample_f32(r0, (size_t)x0 * nc + c, tex->type);
    double b = hfc_image_sample_f32(r0, (size_t)x1 * nc + c, tex->type);
    double d = hfc_image_sample_f32(r1, (size_t)x0 * nc + c, tex->type);
    double e = hfc_image_sample_f32(r1, (size_t)x1 * nc + c, tex->type);
    out[c] = (float)((1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * d + fx * e));
  }
}

int hfc_render_albedo_check(const hfc_render_albedo *a, const hfc_raster_mesh *m,
                            const char *label) {
  int n = (a->colors != NULL) + (a->colors_f != NULL) + (a->texture != NULL);
  HFC_RETURN_ERROR_IF(n != 1, HFC_EINVAL,
                      "%s: exactly one albedo source (colours or texture) must be given", label);
  if (a->texture) {
    HFC_RETURN_ERROR_IF(!m->uvs && !m->corner_uvs, HFC_EINVAL,
                        "%s: a texture needs texture coordinates on the mesh", label);
    HFC_RETURN_ERROR_IF(a->texture->channels < 1 || a->texture->channels > 4 ||
                            a->texture->width < 1 || a->texture->height < 1,
                        HFC_EINVAL, "%s: bad texture image", label);
  }
  return 0;
}

int hfc_render_pixel_albedo(const hfc_raster *r, const hfc_raster_mesh *m,
                            const hfc_render_albedo *a, size_t p, double albedo[3]) {
  int32_t id = hfc_raster_triangle_ids(r)[p];
  if (id < 0) {
    albedo[0] = albedo[1] = albedo[2] = 0;
    return 1;
  }
  if (a->texture) {
    const float *uv = hfc_raster_uvs(r) + 2 * p;
    float s[4];
    hfc_render_texture_sample(a->texture, uv[0], uv[1], a->wrap, s);
    if (a->texture->channels < 3) {
      albedo[0] = albedo[1] = albedo[2] = s[0];
    } else {
      for (int c = 0; c < 3; c++) albedo[c] = s[c];
    }
    return 0;
  }
  const float *b = hfc_raster_barycentrics(r) + 3 * p;
  const uint32_t *tv = m->triangles + 3 * (size_t)id;
  for (int c = 0; c < 3; c++) {
    double s = 0;
    for (int k = 0; k < 3; k++)
      s += b[k] * (a->colors ? a->colors[4 * (size_t)tv[k] + c] * (1.0 / 255.0)
                             : (double)a->colors_f[3 * (size_t)tv[k] + c]);
    albedo[c] = s;
  }
  return 0;
}

int hfc_render_shaded(hfc_raster *r, const hfc_raster_mesh *m, const hfc_raster_camera *cam,
                      const hfc_render_albedo *albedo, const double sh[27], int ss,
                      hfc_image *out, const char *label) {
  HFC_RETURN_ERROR_IF(ss < 1 || ss > 16, HFC_EINVAL, "%s: supersampling %d out of 1..16", label,
                      ss);
  HFC_RETURN_ERROR_IF(out->type != HFC_PIXEL_F32 || out->channels != 4, HFC_EINVAL,
                      "%s: the render target must be an F32 RGBA image", label);
  int W = out->width, H = out->height;
  HFC_RETURN_ERROR_IF((int64_t)W * ss != hfc_raster_width(r) ||
                          (int64_t)H * ss != hfc_raster_height(r),
                      HFC_EMISMATCH, "%s: rasteriser is %dx%d, expected %dx%d for %dx%d at %dx",
                      label, hfc_raster_width(r), hfc_raster_height(r), W * ss, H * ss, W, H, ss);
  HFC_RETURN_ERROR_IF(!m->normals, HFC_EINVAL, "%s: shading needs vertex normals", label);
  HFC_FORWARD_IF_ERROR(hfc_render_albedo_check(albedo, m, label));
  for (int k = 0; k < 27; k++)
    HFC_RETURN_ERROR_IF(!isfinite(sh[k]), HFC_ERANGE, "%s: SH coefficient %d is not finite",
                        label, k);
  hfc_raster_camera c = hfc_raster_camera_scaled(cam, ss);
  HFC_FORWARD_IF_ERROR(hfc_raster_draw(r, m, &c, label));
  const int32_t *ids = hfc_raster_triangle_ids(r);
  const float *nrm = hfc_raster_normals(r);
  int RW = hfc_raster_width(r);
  double inv_n = 1.0 / (ss * ss);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; y++) {
    float *row = hfc_image_row(out, y);
    for (int x = 0; x < W; x++) {
      double acc[3] = {0, 0, 0};
      int n_cov = 0;
      for (int sy = 0; sy < ss; sy++)
        for (int sx = 0; sx < ss; sx++) {
          size_t p = (size_t)(y * ss + sy) * (size_t)RW + (size_t)(x * ss + sx);
          if (ids[p] < 0) continue;
          double alb[3], n[3] = {nrm[3 * p], nrm[3 * p + 1], nrm[3 * p + 2]}, col[3];
          hfc_render_pixel_albedo(r, m, albedo, p, alb);
          if (hfc_sh_color(sh, n, alb, col, NULL, NULL, NULL) != 0) continue;
          for (int k = 0; k < 3; k++) acc[k] += col[k];
          n_cov++;
        }
      float *px = row + 4 * (size_t)x;
      if (n_cov == 0) {
        px[0] = px[1] = px[2] = px[3] = 0;
      } else {
        for (int k = 0; k < 3; k++) px[k] = (float)(acc[k] / n_cov);
        px[3] = (float)(n_cov * inv_n);
      }
    }
  }
  return 0;
}

int hfc_render_composite(const hfc_image *fg, const hfc_image *bg, hfc_image **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(fg->type != HFC_PIXEL_F32 || fg->channels != 4, HFC_EINVAL,
                      "composite: the foreground must be an F32 RGBA image");
  HFC_RETURN_ERROR_IF(bg->channels < 3, HFC_EINVAL,
                      "composite: the background must be RGB or RGBA, not %d channels",
                      bg->channels);
  HFC_FORWARD_IF_ERROR(hfc_image_check_same_size(fg, "foreground", bg, "background"));
  hfc_image *o = NULL;
  HFC_FORWARD_IF_ERROR(hfc_image_create(bg->width, bg->height, bg->channels, bg->type, &o));
  int nc = bg->channels;
#pragma omp parallel for schedule(static)
  for (int y = 0; y < bg->height; y++) {
    const float *f = hfc_image_row(fg, y);
    const void *b = hfc_image_row(bg, y);
    void *d = hfc_image_row(o, y);
    for (int x = 0; x < bg->width; x++) {
      float a = f[4 * x + 3];
      for (int c = 0; c < 3; c++) {
        float bv = hfc_image_sample_f32(b, (size_t)x * nc + c, bg->type);
        hfc_image_store_f32(d, (size_t)x * nc + c, o->type, a * f[4 * x + c] + (1 - a) * bv);
      }
      if (nc == 4)
        hfc_image_store_f32(d, (size_t)x * 4 + 3, o->type,
                            hfc_image_sample_f32(b, (size_t)x * 4 + 3, bg->type));
    }
  }
  *out = o;
  return 0;
}
