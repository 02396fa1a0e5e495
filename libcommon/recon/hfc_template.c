/* Template scanning pipeline (hfc_template.h). */
#include "recon/hfc_template.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_rng.h"
#include "geom/hfc_tri.h"
#include "recon/hfc_hull.h"
#include "recon/hfc_qem.h"
#include "render/hfc_raster.h"

hfc_template_opts hfc_template_opts_default(void) {
  hfc_template_opts o;
  o.target_vertices = 5000;
  o.poisson = hfc_poisson_opts_default();
  o.poisson.depth = 9;
  o.hull_margin_px = 2;
  o.hull_min_views = 2;
  o.max_normal_turn_deg = 80;
  o.colour = 1;
  o.colour_min_cos = 0.2;
  o.colour_power = 2;
  return o;
}

static void to_frame(const hfc_template_frame *f, const double X[3], double Y[3]) {
  for (int r = 0; r < 3; r++)
    Y[r] = f->R[3 * r] * X[0] + f->R[3 * r + 1] * X[1] + f->R[3 * r + 2] * X[2] + f->t[r];
}

typedef struct hulls {
  const hfc_template_frame *frames;
  hfc_hull **h;
  size_t n;
} hulls;

static int inside_all(void *ctx, const double X[3]) {
  const hulls *H = ctx;
  for (size_t i = 0; i < H->n; i++) {
    double Y[3];
    to_frame(&H->frames[i], X, Y);
    if (!hfc_hull_contains(H->h[i], Y)) return 0;
  }
  return 1;
}

int hfc_template_build(const hfc_studio *s, const char *masks_subdir,
                       const hfc_template_frame *frames, size_t n_frames, const hfc_mesh *cloud,
                       const char *cloud_label, const hfc_template_opts *opts, hfc_mesh **out,
                       hfc_template_stats *st) {
  *out = NULL;
  hfc_template_stats dummy;
  if (!st) st = &dummy;
  memset(st, 0, sizeof *st);
  hfc_template_opts o = opts ? *opts : hfc_template_opts_default();
  if (!cloud_label) cloud_label = "cloud";
  HFC_RETURN_ERROR_IF(n_frames < 1, HFC_EINVAL, "no frame given");
  HFC_RETURN_ERROR_IF(o.target_vertices < 4, HFC_EINVAL, "--vertices: %zu is below 4",
                      o.target_vertices);
  HFC_RETURN_ERROR_IF(cloud->n_vertices == 0, HFC_EINVAL, "%s: empty point cloud", cloud_label);
  HFC_RETURN_ERROR_IF(!cloud->normals, HFC_EINVAL,
                      "%s: the cloud has no normals (hfc-mvs and hfc-chamfer write them)",
                      cloud_label);
  hulls H = {frames, NULL, n_frames};
  float *xyz = NULL, *nrm = NULL, *pv = NULL;
  uint32_t *pt = NULL;
  hfc_mesh *a = NULL, *b = NULL;
  int rc = 0;
  HFC_NEW_ZEROED(H.h, n_frames);
  HFC_NEW_ARRAY(xyz, 3 * cloud->n_vertices);
  HFC_NEW_ARRAY(nrm, 3 * cloud->n_vertices);
  if (!H.h || !xyz || !nrm) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < n_frames; i++)
    HFC_CHECK_GOTO(rc,
                   hfc_hull_create(s, masks_subdir, frames[i].frame, o.hull_margin_px,
                                   o.hull_min_views, &H.h[i]),
                   out);
  /* Points outside the hull are MVS outliers; dropping them before Poisson keeps them from
   * growing blobs that the trim would have to cut off. */
  size_t n = 0;
  for (size_t i = 0; i < cloud->n_vertices; i++) {
    const float *p = cloud->positions + 3 * i, *q = cloud->normals + 3 * i;
    double X[3] = {p[0], p[1], p[2]};
    double len = sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2]);
    if (!isfinite(X[0]) || !isfinite(X[1]) || !isfinite(X[2]) || !(len > 1e-12) || !isfinite(len) ||
        !inside_all(&H, X)) {
      st->n_points_dropped++;
      continue;
    }
    for (int c = 0; c < 3; c++) {
      xyz[3 * n + c] = p[c];
      nrm[3 * n + c] = (float)(q[c] / len);
    }
    n++;
  }
  st->n_points = n;
  if (n < 100)
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                  "%s: %zu of %zu points are inside the visual hull of %s (at least 100 needed)%s",
                  cloud_label, n, cloud->n_vertices, masks_subdir,
                  n_frames > 1 ? "; if the actor turns between frames, give --turntable" : "");
  size_t pnv = 0, pnt = 0;
  HFC_CHECK_GOTO(
      rc, hfc_poisson_reconstruct(xyz, nrm, n, &o.poisson, cloud_label, &pv, &pnv, &pt, &pnt), out);
  st->n_poisson_vertices = pnv;
  st->n_poisson_faces = pnt;
  HFC_CHECK_GOTO(rc, hfc_meshclean_from_arrays(pv, pnv, pt, pnt, &a), out);
  HFC_CHECK_GOTO(rc, hfc_meshclean_weld(a, &b), out);
  hfc_mesh_free(a);
  a = NULL;
  HFC_CHECK_GOTO(rc, hfc_meshclean_largest_component(b, &a, &st->n_poisson_components), out);
  hfc_mesh_free(b);
  b = NULL;
  HFC_CHECK_GOTO(rc, hfc_meshclean_orient_outward(a), out);
  hfc_debug("poisson: %zu vertices, %zu faces, %zu components", pnv, pnt, st->n_poisson_components);
  HFC_CHECK_GOTO(rc, hfc_meshclean_trim(a, inside_all, &H, cloud_label, &b, &st->n_trimmed_faces),
                 out);
  hfc_mesh_free(a);
  a = NULL;
  HFC_CHECK_GOTO(rc, hfc_meshclean_orient_outward(b), out);
  hfc_qem_opts qo = hfc_qem_opts_default();
  qo.target_vertices = o.target_vertices;
  qo.max_normal_turn_deg = o.max_normal_turn_deg;
  HFC_CHECK_GOTO(rc, hfc_qem_decimate(b, &qo, cloud_label, &a), out);
  hfc_mesh_free(b);
  b = NULL;
  HFC_CHECK_GOTO(rc, hfc_meshclean_check(a, cloud_label, &st->final), out);
  if (!st->final.watertight || st->final.n_components != 1) {
    char why[256];
    hfc_meshclean_report_str(&st->final, why, sizeof why);
    HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "%s: the template is %s (%zu components)", cloud_label,
                  why, st->final.n_components);
  }
  HFC_NEW_ARRAY(a->normals, 3 * a->n_vertices);
  if (!a->normals) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  hfc_raster_mesh rm;
  HFC_CHECK_GOTO(rc, hfc_raster_mesh_from_mesh(a, cloud_label, &rm), out);
  rm.normals = NULL;
  HFC_CHECK_GOTO(rc, hfc_raster_vertex_normals(&rm, a->normals), out);
  if (o.colour)
    HFC_CHECK_GOTO(rc,
                   hfc_template_colour(s, masks_subdir, frames, n_frames, o.colour_min_cos,
                                       o.colour_power, a, &st->n_coloured),
                   out);
  *out = a;
  a = NULL;
out:
  if (H.h)
    for (size_t i = 0; i < n_frames; i++) hfc_hull_free(H.h[i]);
  free(H.h);
  free(xyz);
  free(nrm);
  free(pv);
  free(pt);
  hfc_mesh_free(a);
  hfc_mesh_free(b);
  return rc;
}

/* Bilinear RGB sample at COLMAP pixel coordinates (u, v). */
static void sample_rgb(const hfc_image *img, double u, double v, double rgb[3]) {
  double x = u - 0.5, y = v - 0.5;
  if (x < 0) x = 0;
  if (y < 0) y = 0;
  if (x > img->width - 1) x = img->width - 1;
  if (y > img->height - 1) y = img->height - 1;
  int x0 = (int)x, y0 = (int)y, x1 = x0 + 1 < img->width ? x0 + 1 : x0,
      y1 = y0 + 1 < img->height ? y0 + 1 : y0;
  double fx = x - x0, fy = y - y0;
  const uint8_t *r0 = hfc_image_row(img, y0), *r1 = hfc_image_row(img, y1);
  for (int c = 0; c < 3; c++)
    rgb[c] = (1 - fy) * ((1 - fx) * r0[3 * x0 + c] + fx * r0[3 * x1 + c]) +
             fy * ((1 - fx) * r1[3 * x0 + c] + fx * r1[3 * x1 + c]);
}

int hfc_template_colour(const hfc_studio *s, const char *masks_subdir,
                        const hfc_template_frame *frames, size_t n_frames, double min_cos,
                        double power, hfc_mesh *m, size_t *n_coloured) {
  size_t nv = m->n_vertices;
  double *acc = NULL, *wsum = NULL;
  float *nrm = NULL;
  uint8_t *flags = NULL, *done = NULL;
  hfc_raster *r = NULL;
  hfc_image *img = NULL, *mask = NULL;
  int rc = 0;
  hfc_raster_mesh rm;
  HFC_FORWARD_IF_ERROR(hfc_raster_mesh_from_mesh(m, "template", &rm));
  HFC_NEW_ZEROED(acc, 3 * nv + 1);
  HFC_NEW_ZEROED(wsum, nv + 1);
  HFC_NEW_ARRAY(flags, nv + 1);
  HFC_NEW_ZEROED(done, nv + 1);
  HFC_NEW_ARRAY(nrm, 3 * nv + 1);
  if (!acc || !wsum || !flags || !done || !nrm) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  if (m->normals)
    memcpy(nrm, m->normals, 3 * nv * sizeof *nrm);
  else
    HFC_CHECK_GOTO(rc, hfc_raster_vertex_normals(&rm, nrm), out);
  for (size_t fi = 0; fi < n_frames; fi++) {
    const hfc_template_frame *fr = &frames[fi];
    for (size_t c = 0; c < s->n_cameras; c++) {
      const hfc_studio_camera *cam = &s->cameras[c];
      /* The camera seen from template coordinates: x_cam = R (R_f X + t_f) + t. */
      double R[9], t[3], C[3];
      for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
          R[3 * i + j] = 0;
          for (int k = 0; k < 3; k++) R[3 * i + j] += cam->R[3 * i + k] * fr->R[3 * k + j];
        }
        t[i] = cam->t[i];
        for (int k = 0; k < 3; k++) t[i] += cam->R[3 * i + k] * fr->t[k];
      }
      for (int i = 0; i < 3; i++) C[i] = -(R[i] * t[0] + R[3 + i] * t[1] + R[6 + i] * t[2]);
      hfc_raster_camera rc_cam;
      HFC_CHECK_GOTO(rc,
                     hfc_raster_camera_from_intrinsics(&cam->K, R, t, HFC_RASTER_ZNEAR_DEFAULT,
                                                       cam->name, &rc_cam),
                     out);
      hfc_raster_free(r);
      r = NULL;
      HFC_CHECK_GOTO(rc, hfc_raster_create(cam->width, cam->height, &r), out);
      HFC_CHECK_GOTO(rc, hfc_raster_draw(r, &rm, &rc_cam, "template"), out);
      HFC_CHECK_GOTO(rc, hfc_raster_vertex_flags(r, &rm, &rc_cam, HFC_RASTER_VIS_REL_TOL, flags),
                     out);
      hfc_image_free(img);
      hfc_image_free(mask);
      img = mask = NULL;
      HFC_CHECK_GOTO(rc, hfc_studio_read_rgb(s, "images", c, fr->frame, &img), out);
      HFC_CHECK_GOTO(rc, hfc_studio_read_mask(s, masks_subdir, c, fr->frame, &mask), out);
      for (size_t v = 0; v < nv; v++) {
        if ((flags[v] & HFC_RASTER_VISIBLE) == 0 || (flags[v] & HFC_RASTER_BOUNDARY)) continue;
        const float *p = m->positions + 3 * v, *n = nrm + 3 * v;
        double d[3] = {C[0] - p[0], C[1] - p[1], C[2] - p[2]};
        double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        double cs = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / (len > 0 ? len : 1);
        if (!(cs > min_cos)) continue;
        double X[3] = {p[0], p[1], p[2]}, Y[3], uv[2];
        to_frame(fr, X, Y);
        if (hfc_studio_project(s, c, Y, uv) != 0) continue;
        int px = (int)floor(uv[0]), py = (int)floor(uv[1]);
        if (px < 0 || py < 0 || px >= mask->width || py >= mask->height) continue;
        if (!((const uint8_t *)hfc_image_row(mask, py))[px]) continue;
        double rgb[3], w = pow(cs, power);
        sample_rgb(img, uv[0], uv[1], rgb);
        for (int k = 0; k < 3; k++) acc[3 * v + k] += w * rgb[k];
        wsum[v] += w;
      }
    }
  }
  size_t seen = 0;
  for (size_t v = 0; v < nv; v++)
    if (wsum[v] > 0) {
      for (int k = 0; k < 3; k++) acc[3 * v + k] /= wsum[v];
      done[v] = 1;
      seen++;
    }
  if (n_coloured) *n_coloured = seen;
  /* Unseen vertices: the mean of the coloured neighbours, ring by ring. */
  for (int iter = 0; iter < 10000; iter++) {
    int changed = 0;
    memset(wsum, 0, nv * sizeof *wsum);
    double *nacc = NULL;
    HFC_NEW_ZEROED(nacc, 3 * nv + 1);
    if (!nacc) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    for (size_t f = 0; f < m->n_faces; f++) {
      const uint32_t *T = m->face_vertices + 3 * f;
      for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
          uint32_t a = T[i], b = T[j];
          if (i == j || done[a] || !done[b]) continue;
          for (int k = 0; k < 3; k++) nacc[3 * a + k] += acc[3 * b + k];
          wsum[a] += 1;
        }
    }
    for (size_t v = 0; v < nv; v++)
      if (!done[v] && wsum[v] > 0) {
        for (int k = 0; k < 3; k++) acc[3 * v + k] = nacc[3 * v + k] / wsum[v];
        done[v] = 2;
        changed = 1;
      }
    free(nacc);
    for (size_t v = 0; v < nv; v++)
      if (done[v] == 2) done[v] = 1;
    if (!changed) break;
  }
  if (!m->colors) {
    HFC_NEW_ARRAY(m->colors, 4 * nv + 4);
    if (!m->colors) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  }
  for (size_t v = 0; v < nv; v++) {
    for (int k = 0; k < 3; k++) {
      double x = done[v] ? acc[3 * v + k] : 128;
      m->colors[4 * v + k] = (uint8_t)(x < 0 ? 0 : x > 255 ? 255 : lround(x));
    }
    m->colors[4 * v + 3] = 255;
  }
  m->has_alpha = 0;
out:
  free(acc);
  free(wsum);
  free(nrm);
  free(flags);
  free(done);
  hfc_raster_free(r);
  hfc_image_free(img);
  hfc_image_free(mask);
  return rc;
}

/* ---- evaluation: surface-to-surface distances ---- */

typedef struct tgrid {
  const hfc_mesh *m;
  double lo[3], h;
  long dim[3];
  uint32_t *start, *items; /* CSR: cell -> triangles */
} tgrid;

static void tgrid_free(tgrid *g) {
  free(g->start);
  free(g->items);
}

static long clampl(long x, long lo, long hi) { return x < lo ? lo : x > hi ? hi : x; }

static int tgrid_build(const hfc_mesh *m, tgrid *g) {
  memset(g, 0, sizeof *g);
  g->m = m;
  float lo[3], hi[3];
  HFC_FORWARD_IF_ERROR(hfc_mesh_bounds(m, lo, hi));
  double edge = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    const float *a = m->positions + 3 * m->face_vertices[3 * f],
                *b = m->positions + 3 * m->face_vertices[3 * f + 1];
    edge += sqrt((double)(a[0] - b[0]) * (a[0] - b[0]) + (double)(a[1] - b[1]) * (a[1] - b[1]) +
                 (double)(a[2] - b[2]) * (a[2] - b[2]));
  }
  edge /= (double)(m->n_faces ? m->n_faces : 1);
  double ext = 0;
  for (int k = 0; k < 3; k++) ext = fmax(ext, (double)hi[k] - lo[k]);
  g->h = fmax(2 * edge, ext / 200 + 1e-9);
  size_t cells = 1;
  for (int k = 0; k < 3; k++) {
    g->lo[k] = lo[k];
    g->dim[k] = (long)((hi[k] - lo[k]) / g->h) + 1;
    cells *= (size_t)g->dim[k];
  }
  HFC_NEW_ZEROED(g->start, cells + 1);
  if (!g->start) return HFC_ENOMEM;
  for (int pass = 0; pass < 2; pass++) {
    for (size_t f = 0; f < m->n_faces; f++) {
      long c0[3], c1[3];
      for (int k = 0; k < 3; k++) {
        double mn = INFINITY, mx = -INFINITY;
        for (int j = 0; j < 3; j++) {
          double x = m->positions[3 * m->face_vertices[3 * f + j] + k];
          mn = fmin(mn, x);
          mx = fmax(mx, x);
        }
        c0[k] = clampl((long)floor((mn - g->lo[k]) / g->h), 0, g->dim[k] - 1);
        c1[k] = clampl((long)floor((mx - g->lo[k]) / g->h), 0, g->dim[k] - 1);
      }
      for (long z = c0[2]; z <= c1[2]; z++)
        for (long y = c0[1]; y <= c1[1]; y++)
          for (long x = c0[0]; x <= c1[0]; x++) {
            size_t cell = ((size_t)z * g->dim[1] + y) * g->dim[0] + x;
            if (pass == 0)
              g->start[cell + 1]++;
            else
              g->items[g->start[cell]++] = (uint32_t)f;
          }
    }
    if (pass == 0) {
      for (size_t c = 0; c < cells; c++) g->start[c + 1] += g->start[c];
      HFC_NEW_ARRAY(g->items, g->start[cells] + 1);
      if (!g->items) return HFC_ENOMEM;
    } else {
      /* start[c] was advanced to the end of cell c: shift back. */
      for (size_t c = cells; c > 0; c--) g->start[c] = g->start[c - 1];
      g->start[0] = 0;
    }
  }
  return 0;
}

static double tgrid_dist(const tgrid *g, const double p[3]) {
  const hfc_mesh *m = g->m;
  long c[3];
  for (int k = 0; k < 3; k++) c[k] = (long)floor((p[k] - g->lo[k]) / g->h);
  double best = INFINITY;
  long rmax = 0;
  for (int k = 0; k < 3; k++) {
    long far = labs(c[k]) + labs(c[k] - g->dim[k]) + 1;
    if (far > rmax) rmax = far;
  }
  for (long r = 0; r <= rmax; r++) {
    for (long z = c[2] - r; z <= c[2] + r; z++) {
      if (z < 0 || z >= g->dim[2]) continue;
      for (long y = c[1] - r; y <= c[1] + r; y++) {
        if (y < 0 || y >= g->dim[1]) continue;
        int shell = labs(z - c[2]) == r || labs(y - c[1]) == r;
        for (long x = c[0] - r; x <= c[0] + r; x += (shell || r == 0) ? 1 : 2 * r) {
          if (x < 0 || x >= g->dim[0]) continue;
          size_t cell = ((size_t)z * g->dim[1] + y) * g->dim[0] + x;
          for (uint32_t i = g->start[cell]; i < g->start[cell + 1]; i++) {
            const uint32_t *T = m->face_vertices + 3 * g->items[i];
            double A[3], B[3], C[3];
            for (int k = 0; k < 3; k++) {
              A[k] = m->positions[3 * T[0] + k];
              B[k] = m->positions[3 * T[1] + k];
              C[k] = m->positions[3 * T[2] + k];
            }
            double d2 = hfc_tri_dist2(p, A, B, C);
            if (d2 < best) best = d2;
          }
        }
      }
    }
    if (best <= (double)r * g->h * (double)r * g->h) break;
  }
  return sqrt(best);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Visibility of points of the reference surface: the reference drawn by every camera of every
 * frame; a point is seen when it projects into an image within HFC_TEMPLATE_VIS_TOL of the
 * z-buffer depth there. */
#define HFC_TEMPLATE_VIS_TOL 0.005
typedef struct vis_view {
  hfc_raster_camera cam;
  int w, h;
  float *depth; /* owned [w h] */
} vis_view;
typedef struct vis_set {
  vis_view *v;
  size_t n;
} vis_set;

static void vis_free(vis_set *vs) {
  if (vs->v)
    for (size_t i = 0; i < vs->n; i++) free(vs->v[i].depth);
  free(vs->v);
}

static int vis_build(const hfc_studio *s, const hfc_template_frame *frames, size_t n_frames,
                     const hfc_mesh *ref, vis_set *vs) {
  memset(vs, 0, sizeof *vs);
  hfc_raster_mesh rm;
  HFC_FORWARD_IF_ERROR(hfc_raster_mesh_from_mesh(ref, "reference", &rm));
  rm.normals = NULL;
  rm.uvs = NULL;
  HFC_NEW_ZEROED(vs->v, n_frames * s->n_cameras);
  if (!vs->v) return hfc_error_set(HFC_ENOMEM, "out of memory");
  hfc_raster *r = NULL;
  int rc = 0;
  for (size_t fi = 0; fi < n_frames; fi++)
    for (size_t c = 0; c < s->n_cameras; c++) {
      const hfc_studio_camera *cam = &s->cameras[c];
      const hfc_template_frame *fr = &frames[fi];
      double R[9], t[3];
      for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
          R[3 * i + j] = 0;
          for (int k = 0; k < 3; k++) R[3 * i + j] += cam->R[3 * i + k] * fr->R[3 * k + j];
        }
        t[i] = cam->t[i];
        for (int k = 0; k < 3; k++) t[i] += cam->R[3 * i + k] * fr->t[k];
      }
      vis_view *v = &vs->v[vs->n];
      HFC_CHECK_GOTO(rc,
                     hfc_raster_camera_from_intrinsics(&cam->K, R, t, HFC_RASTER_ZNEAR_DEFAULT,
                                                       cam->name, &v->cam),
                     out);
      hfc_raster_free(r);
      r = NULL;
      HFC_CHECK_GOTO(rc, hfc_raster_create(cam->width, cam->height, &r), out);
      HFC_CHECK_GOTO(rc, hfc_raster_draw(r, &rm, &v->cam, "reference"), out);
      v->w = cam->width;
      v->h = cam->height;
      HFC_NEW_ARRAY(v->depth, (size_t)v->w * (size_t)v->h);
      if (!v->depth) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
      memcpy(v->depth, hfc_raster_depth(r), (size_t)v->w * (size_t)v->h * sizeof *v->depth);
      vs->n++;
    }
out:
  hfc_raster_free(r);
  return rc;
}

static int vis_seen(const vis_set *vs, const double p[3]) {
  for (size_t i = 0; i < vs->n; i++) {
    const vis_view *v = &vs->v[i];
    const double *R = v->cam.R, *t = v->cam.t;
    double x = R[0] * p[0] + R[1] * p[1] + R[2] * p[2] + t[0];
    double y = R[3] * p[0] + R[4] * p[1] + R[5] * p[2] + t[1];
    double z = R[6] * p[0] + R[7] * p[1] + R[8] * p[2] + t[2];
    if (!(z > v->cam.znear)) continue;
    double u = v->cam.fx * x / z + v->cam.cx, w = v->cam.fy * y / z + v->cam.cy;
    long px = (long)floor(u), py = (long)floor(w);
    if (px < 0 || py < 0 || px >= v->w || py >= v->h) continue;
    if (z <= (double)v->depth[(size_t)py * (size_t)v->w + (size_t)px] + HFC_TEMPLATE_VIS_TOL)
      return 1;
  }
  return 0;
}

/* Mean, p95 and max distance from n area-uniform samples of a to b; with vs, only the samples
 * vs sees count (n are drawn either way). */
static int one_side(const hfc_mesh *a, const tgrid *gb, size_t n, uint64_t seed, const vis_set *vs,
                    double *mean, double *p95, double *mx, size_t *n_used) {
  double *cum = NULL, *d = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(cum, a->n_faces + 1);
  HFC_NEW_ARRAY(d, n + 1);
  if (!cum || !d) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  double total = 0;
  for (size_t f = 0; f < a->n_faces; f++) {
    const float *A = a->positions + 3 * a->face_vertices[3 * f],
                *B = a->positions + 3 * a->face_vertices[3 * f + 1],
                *C = a->positions + 3 * a->face_vertices[3 * f + 2];
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
      e1[k] = (double)B[k] - A[k];
      e2[k] = (double)C[k] - A[k];
    }
    double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2],
           cz = e1[0] * e2[1] - e1[1] * e2[0];
    total += 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
    cum[f] = total;
  }
  uint64_t st = seed;
  double sum = 0;
  size_t m = 0;
  for (size_t i = 0; i < n; i++) {
    double u = hfc_rng_unit(hfc_rng_splitmix64(&st)) * total;
    size_t lo = 0, hi = a->n_faces - 1;
    while (lo < hi) {
      size_t mid = (lo + hi) / 2;
      if (cum[mid] < u)
        lo = mid + 1;
      else
        hi = mid;
    }
    double r1 = sqrt(hfc_rng_unit(hfc_rng_splitmix64(&st))),
           r2 = hfc_rng_unit(hfc_rng_splitmix64(&st));
    const uint32_t *T = a->face_vertices + 3 * lo;
    double p[3];
    for (int k = 0; k < 3; k++)
      p[k] = (1 - r1) * a->positions[3 * T[0] + k] + r1 * (1 - r2) * a->positions[3 * T[1] + k] +
             r1 * r2 * a->positions[3 * T[2] + k];
    if (vs && !vis_seen(vs, p)) continue;
    d[m] = tgrid_dist(gb, p);
    sum += d[m++];
  }
  *n_used = m;
  if (m == 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "surface distance: no sample is visible");
  *mean = sum / (double)m;
  qsort(d, m, sizeof *d, cmp_double);
  *p95 = d[(size_t)(0.95 * (double)(m - 1))];
  *mx = d[m - 1];
out:
  free(cum);
  free(d);
  return rc;
}

int hfc_template_surface_distance(const hfc_mesh *a, const hfc_mesh *b, size_t n_samples,
                                  uint64_t seed, const hfc_studio *s,
                                  const hfc_template_frame *frames, size_t n_frames,
                                  hfc_surface_distance *out) {
  memset(out, 0, sizeof *out);
  HFC_RETURN_ERROR_IF(n_samples == 0, HFC_EINVAL, "surface distance: no samples");
  for (int i = 0; i < 2; i++) {
    const hfc_mesh *m = i ? b : a;
    HFC_RETURN_ERROR_IF(m->n_faces == 0, HFC_EINVAL, "surface distance: a mesh has no faces");
    for (size_t f = 0; f < m->n_faces; f++)
      HFC_RETURN_ERROR_IF(hfc_mesh_face_size(m, f) != 3, HFC_EINVAL,
                          "surface distance: face %zu is not a triangle", f);
  }
  tgrid ga = {0}, gb = {0};
  vis_set vs = {NULL, 0};
  if (s && n_frames) HFC_FORWARD_IF_ERROR(vis_build(s, frames, n_frames, b, &vs));
  int rc = tgrid_build(a, &ga);
  if (rc == 0) rc = tgrid_build(b, &gb);
  if (rc < 0) {
    tgrid_free(&ga);
    tgrid_free(&gb);
    vis_free(&vs);
    return hfc_error_set(HFC_ENOMEM, "surface distance: out of memory");
  }
  size_t na = 0;
  rc = one_side(a, &gb, n_samples, seed, NULL, &out->mean_ab, &out->p95_ab, &out->max_ab, &na);
  if (rc == 0)
    rc = one_side(b, &ga, n_samples, seed ^ 0x9e3779b97f4a7c15ULL, vs.n ? &vs : NULL, &out->mean_ba,
                  &out->p95_ba, &out->max_ba, &out->n_ba);
  vis_free(&vs);
  out->chamfer = 0.5 * (out->mean_ab + out->mean_ba);
  tgrid_free(&ga);
  tgrid_free(&gb);
  return rc;
}
