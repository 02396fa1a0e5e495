/* hfc-rig --preview: weights as colours, the embedded graph and the skeleton over the rest-pose
 * mesh (what is drawn is written in hfc_rig_preview.h). */
#include "rig/hfc_rig_preview.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_image_io.h"
#include "render/hfc_raster.h"

void hfc_rig_preview_opts_default(hfc_rig_preview_opts *o) {
  o->size = 512;
  o->n_views = 2;
  o->draw_weights = 1;
  o->draw_graph = 1;
  o->draw_skeleton = 1;
}

int hfc_rig_preview_opts_check(const hfc_rig_preview_opts *o) {
  HFC_RETURN_ERROR_IF(o->size < 16 || o->size > 4096, HFC_EINVAL,
                      "preview: size %d, expected 16..4096", o->size);
  HFC_RETURN_ERROR_IF(o->n_views < 1 || o->n_views > 2, HFC_EINVAL,
                      "preview: %d views, expected 1 or 2", o->n_views);
  return 0;
}

static void hsv_to_rgb(double h, double s, double v, double rgb[3]) {
  h = 6 * (h - floor(h));
  int i = (int)h;
  double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double tab[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  memcpy(rgb, tab[i % 6], 3 * sizeof *rgb);
}

/* Canvas: one view of the picture, with the rasteriser's depth for the graph's depth test. */
typedef struct canvas {
  uint8_t *px; /* RGB of the whole picture */
  size_t stride; /* bytes per row */
  int x0, size;
  const float *depth; /* [size * size] */
  hfc_raster_camera cam;
} canvas;

static int project(const canvas *cv, const double X[3], double *u, double *v, double *z) {
  double Xc[3];
  for (int r = 0; r < 3; r++)
    Xc[r] = cv->cam.R[3 * r] * X[0] + cv->cam.R[3 * r + 1] * X[1] + cv->cam.R[3 * r + 2] * X[2] +
            cv->cam.t[r];
  if (Xc[2] <= 0) return 0;
  *u = cv->cam.fx * Xc[0] / Xc[2] + cv->cam.cx;
  *v = cv->cam.fy * Xc[1] / Xc[2] + cv->cam.cy;
  *z = Xc[2];
  return 1;
}

static void plot(const canvas *cv, int x, int y, const uint8_t c[3], double z, double tol) {
  if (x < 0 || y < 0 || x >= cv->size || y >= cv->size) return;
  if (tol >= 0 && z > (double)cv->depth[(size_t)y * cv->size + x] + tol) return;
  uint8_t *p = cv->px + (size_t)y * cv->stride + 3 * (size_t)(cv->x0 + x);
  memcpy(p, c, 3);
}

/* A line of width `w` pixels; tol < 0: no depth test. */
static void line3(const canvas *cv, const double A[3], const double Bp[3], const uint8_t c[3],
                  int w, double tol) {
  double ua, va, za, ub, vb, zb;
  if (!project(cv, A, &ua, &va, &za) || !project(cv, Bp, &ub, &vb, &zb)) return;
  double len = hypot(ub - ua, vb - va);
  int steps = (int)ceil(len * 2) + 1;
  if (steps > 8 * cv->size) steps = 8 * cv->size;
  for (int s = 0; s <= steps; s++) {
    double t = (double)s / steps, u = ua + t * (ub - ua), v = va + t * (vb - va), z = za + t * (zb - za);
    for (int dy = 0; dy < w; dy++)
      for (int dx = 0; dx < w; dx++)
        plot(cv, (int)floor(u - 0.5 * (w - 1)) + dx, (int)floor(v - 0.5 * (w - 1)) + dy, c, z, tol);
  }
}

static void dot3(const canvas *cv, const double X[3], int r, const uint8_t c[3], double tol) {
  double u, v, z;
  if (!project(cv, X, &u, &v, &z)) return;
  for (int dy = -r; dy <= r; dy++)
    for (int dx = -r; dx <= r; dx++)
      if (dx * dx + dy * dy <= r * r) plot(cv, (int)floor(u) + dx, (int)floor(v) + dy, c, z, tol);
}

int hfc_rig_preview_render(const hfc_character *c, const hfc_rig_preview_opts *opts,
                           hfc_image **out) {
  hfc_rig_preview_opts o;
  if (opts)
    o = *opts;
  else
    hfc_rig_preview_opts_default(&o);
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_rig_preview_opts_check(&o));
  HFC_RETURN_ERROR_IF(!c->mesh || c->mesh->n_vertices == 0, HFC_EINVAL,
                      "preview: the character has no mesh");
  const hfc_mesh *m = c->mesh;
  size_t n = m->n_vertices, nj = c->skeleton.n_joints;
  hfc_mesh *tri = NULL;
  hfc_raster *ras = NULL;
  hfc_image *img = NULL;
  float *vcol = NULL, *normals = NULL;
  double *B = NULL, *jcol = NULL;
  int rc = 0;
  HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(m, &tri), out);
  hfc_raster_mesh rm;
  HFC_CHECK_GOTO(rc, hfc_raster_mesh_from_mesh(tri, "preview", &rm), out);
  HFC_NEW_ARRAY(vcol, 3 * n);
  HFC_NEW_ARRAY(normals, 3 * n);
  HFC_NEW_ARRAY(B, 16 * (nj ? nj : 1));
  HFC_NEW_ARRAY(jcol, 3 * (nj ? nj : 1));
  if (!vcol || !normals || !B || !jcol) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "preview: out of memory");
  if (!rm.normals) {
    HFC_CHECK_GOTO(rc, hfc_raster_vertex_normals(&rm, normals), out);
    rm.normals = normals;
  }
  for (size_t j = 0; j < nj; j++) hsv_to_rgb((double)j * 0.6180339887498949, 0.75, 1.0, &jcol[3 * j]);
  for (size_t i = 0; i < n; i++) {
    double col[3] = {0.7, 0.7, 0.7};
    if (o.draw_weights && c->skin_joints && c->n_influences > 0 && nj > 0) {
      double acc[3] = {0, 0, 0}, ws = 0;
      for (size_t k = 0; k < c->n_influences; k++) {
        int32_t j = c->skin_joints[i * c->n_influences + k];
        double w = c->skin_weights[i * c->n_influences + k];
        if (j < 0 || (size_t)j >= nj || !(w > 0)) continue;
        for (int r = 0; r < 3; r++) acc[r] += w * jcol[3 * j + r];
        ws += w;
      }
      if (ws > 0)
        for (int r = 0; r < 3; r++) col[r] = acc[r] / ws;
    }
    for (int r = 0; r < 3; r++) vcol[3 * i + r] = (float)col[r];
  }
  if (nj) hfc_skeleton_rest_world(&c->skeleton, B);

  float lo[3], hi[3];
  HFC_CHECK_GOTO(rc, hfc_mesh_bounds(m, lo, hi), out);
  double ctr[3], ext = 0;
  for (int r = 0; r < 3; r++) {
    ctr[r] = 0.5 * ((double)lo[r] + hi[r]);
    if (hi[r] - lo[r] > ext) ext = hi[r] - lo[r];
  }
  if (!(ext > 0)) ext = 1;
  HFC_CHECK_GOTO(rc, hfc_image_create(o.size * o.n_views, o.size, 3, HFC_PIXEL_U8, &img), out);
  HFC_CHECK_GOTO(rc, hfc_raster_create(o.size, o.size, &ras), out);
  for (int y = 0; y < img->height; y++) memset(hfc_image_row(img, y), 40, (size_t)img->width * 3);

  /* long focal length: nearly orthographic, so front and side views keep proportions */
  const double D = 10 * ext;
  const double Rs[2][9] = {{1, 0, 0, 0, -1, 0, 0, 0, -1},  /* front: from +Z, looking along -Z */
                           {0, 0, -1, 0, -1, 0, -1, 0, 0}}; /* side: from +X, looking along -X */
  const double dirs[2][3] = {{0, 0, 1}, {1, 0, 0}};
  for (int vi = 0; vi < o.n_views; vi++) {
    canvas cv;
    memset(&cv, 0, sizeof cv);
    memcpy(cv.cam.R, Rs[vi], sizeof cv.cam.R);
    double C[3];
    for (int r = 0; r < 3; r++) C[r] = ctr[r] + D * dirs[vi][r];
    for (int r = 0; r < 3; r++)
      cv.cam.t[r] = -(cv.cam.R[3 * r] * C[0] + cv.cam.R[3 * r + 1] * C[1] + cv.cam.R[3 * r + 2] * C[2]);
    cv.cam.fx = cv.cam.fy = 0.92 * o.size * D / ext;
    cv.cam.cx = cv.cam.cy = 0.5 * o.size;
    cv.cam.znear = 0.01 * D;
    HFC_CHECK_GOTO(rc, hfc_raster_draw(ras, &rm, &cv.cam, "preview"), out);
    const int32_t *tid = hfc_raster_triangle_ids(ras);
    const float *bary = hfc_raster_barycentrics(ras), *nrm = hfc_raster_normals(ras);
    const double view[3] = {-cv.cam.R[6], -cv.cam.R[7], -cv.cam.R[8]};
    cv.px = img->data;
    cv.stride = img->stride;
    cv.x0 = vi * o.size;
    cv.size = o.size;
    cv.depth = hfc_raster_depth(ras);
    for (int y = 0; y < o.size; y++)
      for (int x = 0; x < o.size; x++) {
        size_t p = (size_t)y * o.size + x;
        if (tid[p] < 0) continue;
        const uint32_t *t = &rm.triangles[3 * (size_t)tid[p]];
        double col[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
          for (int r = 0; r < 3; r++) col[r] += bary[3 * p + k] * vcol[3 * t[k] + r];
        double cs = fabs(nrm[3 * p] * view[0] + nrm[3 * p + 1] * view[1] + nrm[3 * p + 2] * view[2]);
        double sh = 0.35 + 0.65 * cs;
        uint8_t *q = cv.px + (size_t)y * cv.stride + 3 * (size_t)(cv.x0 + x);
        for (int r = 0; r < 3; r++) {
          double v = 255 * col[r] * sh;
          q[r] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v + 0.5);
        }
      }
    double tol = 0.02 * (hi[1] - lo[1]);
    if (o.draw_graph && c->n_nodes > 0) {
      const uint8_t ec[3] = {20, 20, 20}, nc[3] = {230, 230, 60};
      for (size_t a = 0; a < c->n_nodes; a++) {
        double A[3] = {c->graph_nodes[3 * a], c->graph_nodes[3 * a + 1], c->graph_nodes[3 * a + 2]};
        for (uint32_t e = c->graph_edge_offsets[a]; e < c->graph_edge_offsets[a + 1]; e++) {
          uint32_t b = c->graph_edges[e];
          if (b <= a) continue;
          double Bp[3] = {c->graph_nodes[3 * b], c->graph_nodes[3 * b + 1], c->graph_nodes[3 * b + 2]};
          line3(&cv, A, Bp, ec, 1, tol);
        }
      }
      for (size_t a = 0; a < c->n_nodes; a++) {
        double A[3] = {c->graph_nodes[3 * a], c->graph_nodes[3 * a + 1], c->graph_nodes[3 * a + 2]};
        dot3(&cv, A, o.size >= 256 ? 1 : 0, nc, tol);
      }
    }
    if (o.draw_skeleton && nj > 0) {
      const uint8_t white[3] = {255, 255, 255}, black[3] = {0, 0, 0};
      for (size_t j = 1; j < nj; j++) {
        int32_t p = c->skeleton.parents[j];
        if (p < 0) continue;
        double A[3] = {B[16 * j + 3], B[16 * j + 7], B[16 * j + 11]};
        double Pp[3] = {B[16 * p + 3], B[16 * p + 7], B[16 * p + 11]};
        line3(&cv, Pp, A, white, 2, -1);
      }
      for (size_t j = 0; j < nj; j++) {
        double A[3] = {B[16 * j + 3], B[16 * j + 7], B[16 * j + 11]};
        dot3(&cv, A, o.size >= 256 ? 3 : 1, black, -1);
      }
    }
  }
  *out = img;
  img = NULL;
out:
  hfc_mesh_free(tri);
  hfc_raster_free(ras);
  hfc_image_free(img);
  free(vcol);
  free(normals);
  free(B);
  free(jcol);
  return rc;
}

int hfc_rig_preview_write(const char *path, const hfc_character *c,
                          const hfc_rig_preview_opts *opts) {
  hfc_image *img = NULL;
  HFC_FORWARD_IF_ERROR(hfc_rig_preview_render(c, opts, &img));
  int rc = hfc_image_write(path, img, NULL);
  hfc_image_free(img);
  return rc;
}
