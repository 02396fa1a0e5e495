/* hfc-mvs engines cpu and hull (recon/hfc_mvs.h has the outline; docs/recon.md the
 * details).
 *
 * Depth is camera z throughout: a reference pixel with undistorted normalised ray q = (x, y, 1)
 * sees X(z) = C + z R^T q. For a partner camera n, R_n X + t_n = a + z M q with M = R_n R^T and
 * a = R_n C + t_n, and the window pixel (dx, dy) of a fronto-parallel patch at depth z sits at
 * a + z M (q + (dx / fx, dy / fy, 0)), so every window sample costs one multiply-add per
 * coordinate and one division: the fronto-parallel homography, exact for pinhole cameras (the
 * reference's distortion is linearised over the window; the partner's is applied exactly). */
#include "recon/hfc_mvs.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "recon/hfc_hull.h"

/* Hull cells are first tested on a grid this many times coarser. */
#define COARSE_FACTOR 5
/* Most fine hull cells allowed (bytes of the occupancy grid). */
#define MAX_FINE_CELLS ((size_t)1 << 29)
#define MAX_SWEEP 4096

void hfc_mvs_opts_default(hfc_mvs_opts *o) {
  o->margin_px = -1;
  o->voxel = 0.004;
  o->n_neighbors = 2;
  o->max_angle = 75.0;
  o->window = 2;
  o->depth_step = 0.005;
  o->fine_step = 0.0015;
  o->min_ncc = 0.4;
  o->min_texture = 0.004;
  o->fuse_tol = 0.006;
  o->min_views = 2;
  o->hull_views = 0;
  o->propagate = 2;
  o->solo_ncc = 0.4;
}

int hfc_mvs_opts_check(const hfc_mvs_opts *o) {
  HFC_RETURN_ERROR_IF(o->margin_px < -1 || o->margin_px > 100, HFC_EINVAL,
                      "--margin: %d is not in [-1, 100]", o->margin_px);
  HFC_RETURN_ERROR_IF(!(o->voxel >= 1e-4 && o->voxel <= 1.0), HFC_EINVAL,
                      "--voxel: %g is not in [0.0001, 1]", o->voxel);
  HFC_RETURN_ERROR_IF(o->n_neighbors < 1 || o->n_neighbors > 16, HFC_EINVAL,
                      "--neighbors: %d is not in [1, 16]", o->n_neighbors);
  HFC_RETURN_ERROR_IF(!(o->max_angle > 0 && o->max_angle <= 180), HFC_EINVAL,
                      "--max-angle: %g is not in (0, 180]", o->max_angle);
  HFC_RETURN_ERROR_IF(o->window < 1 || o->window > 7, HFC_EINVAL,
                      "--window: %d is not in [1, 7]", o->window);
  HFC_RETURN_ERROR_IF(!(o->depth_step >= 1e-5 && o->depth_step <= 1.0), HFC_EINVAL,
                      "--depth-step: %g is not in [0.00001, 1]", o->depth_step);
  HFC_RETURN_ERROR_IF(!(o->fine_step >= 1e-5 && o->fine_step <= o->depth_step), HFC_EINVAL,
                      "--fine-step: %g is not in [0.00001, --depth-step]", o->fine_step);
  HFC_RETURN_ERROR_IF(!(o->min_ncc >= -1 && o->min_ncc <= 1), HFC_EINVAL,
                      "--min-ncc: %g is not in [-1, 1]", o->min_ncc);
  HFC_RETURN_ERROR_IF(!(o->min_texture >= 0 && o->min_texture <= 1), HFC_EINVAL,
                      "--min-texture: %g is not in [0, 1]", o->min_texture);
  HFC_RETURN_ERROR_IF(!(o->fuse_tol > 0 && o->fuse_tol <= 1), HFC_EINVAL,
                      "--fuse-tol: %g is not in (0, 1]", o->fuse_tol);
  HFC_RETURN_ERROR_IF(o->min_views < 1 || o->min_views > 100, HFC_EINVAL,
                      "--min-views: %d is not in [1, 100]", o->min_views);
  HFC_RETURN_ERROR_IF(o->hull_views < 0 || o->hull_views > 1000, HFC_EINVAL,
                      "--hull-views: %d is not in [0, 1000]", o->hull_views);
  HFC_RETURN_ERROR_IF(o->propagate < 0 || o->propagate > 20, HFC_EINVAL,
                      "--propagate: %d is not in [0, 20]", o->propagate);
  HFC_RETURN_ERROR_IF(!(o->solo_ncc >= -1 && o->solo_ncc <= 2), HFC_EINVAL,
                      "--solo-ncc: %g is not in [-1, 2]", o->solo_ncc);
  return 0;
}

/* ---- cameras ---- */

typedef struct cam_model {
  double fx, fy, cx, cy, dist[5];
  int has_dist;
  double R[9], t[3], C[3];
  int w, h;
} cam_model;

static cam_model cam_from_studio(const hfc_studio_camera *c, int scale) {
  cam_model m;
  m.fx = c->K.fx / scale;
  m.fy = c->K.fy / scale;
  m.cx = c->K.cx / scale; /* exact in COLMAP's pixel convention */
  m.cy = c->K.cy / scale;
  m.has_dist = 0;
  for (int i = 0; i < 5; i++) {
    m.dist[i] = c->K.dist[i];
    m.has_dist |= c->K.dist[i] != 0;
  }
  memcpy(m.R, c->R, sizeof m.R);
  memcpy(m.t, c->t, sizeof m.t);
  memcpy(m.C, c->center, sizeof m.C);
  m.w = c->width / scale;
  m.h = c->height / scale;
  return m;
}

static inline void distort(const double *d, double *x, double *y) {
  double X = *x, Y = *y, r2 = X * X + Y * Y;
  double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  *x = X * radial + 2 * d[2] * X * Y + d[3] * (r2 + 2 * X * X);
  *y = Y * radial + d[2] * (r2 + 2 * Y * Y) + 2 * d[3] * X * Y;
}

/* Camera-frame point to pixel (COLMAP convention); 0 when behind. */
static inline int cam_pixel(const cam_model *c, const double Y[3], double *u, double *v) {
  if (Y[2] <= 1e-9) return 0;
  double x = Y[0] / Y[2], y = Y[1] / Y[2];
  if (c->has_dist) distort(c->dist, &x, &y);
  *u = c->fx * x + c->cx;
  *v = c->fy * y + c->cy;
  return 1;
}

static inline void cam_point(const cam_model *c, const double X[3], double Y[3]) {
  for (int i = 0; i < 3; i++)
    Y[i] = c->R[3 * i] * X[0] + c->R[3 * i + 1] * X[1] + c->R[3 * i + 2] * X[2] + c->t[i];
}

/* World point of pixel (u, v) at camera depth z (ray precomputed as q). */
static inline void world_at(const cam_model *c, const double q[3], double z, double X[3]) {
  for (int i = 0; i < 3; i++)
    X[i] = c->C[i] + z * (c->R[i] * q[0] + c->R[3 + i] * q[1] + c->R[6 + i] * q[2]);
}

static int pixel_ray(const cam_model *c, double u, double v, double q[3]) {
  if (!c->has_dist) {
    q[0] = (u - c->cx) / c->fx;
    q[1] = (v - c->cy) / c->fy;
    q[2] = 1;
    return 0;
  }
  hfc_intrinsics K = {c->fx, c->fy, c->cx, c->cy, {0}};
  memcpy(K.dist, c->dist, sizeof K.dist);
  double uv[2] = {u, v};
  int rc = hfc_camera_unproject(&K, uv, q);
  if (rc < 0) hfc_error_clear(); /* a pixel outside the invertible zone just has no ray */
  return rc;
}

/* ---- the voxel hull ---- */

typedef struct vgrid {
  double o[3]; /* corner of cell (0, 0, 0) */
  double v;    /* cell edge */
  int n[3];
  uint8_t *occ; /* owned, n[0] n[1] n[2], x fastest */
} vgrid;

static inline size_t vg_index(const vgrid *g, int x, int y, int z) {
  return ((size_t)z * g->n[1] + y) * g->n[0] + x;
}

static inline int vg_occ(const vgrid *g, int x, int y, int z) {
  if (x < 0 || y < 0 || z < 0 || x >= g->n[0] || y >= g->n[1] || z >= g->n[2]) return 0;
  return g->occ[vg_index(g, x, y, z)];
}

typedef struct frame_ctx {
  const hfc_studio *s;
  size_t nc;
  cam_model *cm;          /* owned, [nc], full resolution */
  const hfc_image **dil;  /* borrowed from hull, [nc] */
  const hfc_image **mask; /* borrowed from hull, [nc] */
  int min_views;
  double center[3], radius;
} frame_ctx;

/* hfc_hull_contains with the projections inlined (the hull build tests millions of cells). */
static int hull_inside(const frame_ctx *f, const double X[3]) {
  int views = 0;
  for (size_t c = 0; c < f->nc; c++) {
    double Y[3], u, v;
    cam_point(&f->cm[c], X, Y);
    if (!cam_pixel(&f->cm[c], Y, &u, &v)) continue;
    if (!(u >= 0 && v >= 0 && u < f->cm[c].w && v < f->cm[c].h)) continue;
    const uint8_t *row = hfc_image_row(f->dil[c], (int)v);
    if (!row[(int)u]) return 0;
    views++;
  }
  return views >= f->min_views;
}

/* Centre: the point nearest (least squares) to every camera's ray through its mask centroid;
 * radius: the largest mask extent seen from that centre, back-projected, with a margin. */
static int hull_region(frame_ctx *f, const size_t *fg_cams, size_t n_fg) {
  double A[9] = {0}, b[3] = {0};
  for (size_t k = 0; k < n_fg; k++) {
    size_t c = fg_cams[k];
    const hfc_image *m = f->mask[c];
    double su = 0, sv = 0, n = 0;
    for (int y = 0; y < m->height; y++) {
      const uint8_t *row = hfc_image_row(m, y);
      for (int x = 0; x < m->width; x++)
        if (row[x]) su += x + 0.5, sv += y + 0.5, n++;
    }
    double q[3], d[3];
    if (pixel_ray(&f->cm[c], su / n, sv / n, q) < 0) continue;
    for (int i = 0; i < 3; i++)
      d[i] = f->cm[c].R[i] * q[0] + f->cm[c].R[3 + i] * q[1] + f->cm[c].R[6 + i] * q[2];
    double dn = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int i = 0; i < 3; i++) d[i] /= dn;
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        double P = (i == j) - d[i] * d[j];
        A[3 * i + j] += P;
        b[i] += P * f->cm[c].C[j];
      }
  }
  double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
               A[2] * (A[3] * A[7] - A[4] * A[6]);
  HFC_RETURN_ERROR_IF(!(fabs(det) > 1e-9), HFC_EINVAL,
                      "%s: the cameras that see the actor do not converge; cannot place the "
                      "visual hull",
                      f->s->dir);
  double inv[9] = {A[4] * A[8] - A[5] * A[7], A[2] * A[7] - A[1] * A[8], A[1] * A[5] - A[2] * A[4],
                   A[5] * A[6] - A[3] * A[8], A[0] * A[8] - A[2] * A[6], A[2] * A[3] - A[0] * A[5],
                   A[3] * A[7] - A[4] * A[6], A[1] * A[6] - A[0] * A[7], A[0] * A[4] - A[1] * A[3]};
  for (int i = 0; i < 3; i++)
    f->center[i] = (inv[3 * i] * b[0] + inv[3 * i + 1] * b[1] + inv[3 * i + 2] * b[2]) / det;
  double r = 0;
  for (size_t k = 0; k < n_fg; k++) {
    size_t c = fg_cams[k];
    double Y[3], u0, v0;
    cam_point(&f->cm[c], f->center, Y);
    if (!cam_pixel(&f->cm[c], Y, &u0, &v0)) continue;
    const hfc_image *m = f->mask[c];
    double far2 = 0;
    for (int y = 0; y < m->height; y++) {
      const uint8_t *row = hfc_image_row(m, y);
      for (int x = 0; x < m->width; x++)
        if (row[x]) {
          double du = x + 0.5 - u0, dv = y + 0.5 - v0;
          if (du * du + dv * dv > far2) far2 = du * du + dv * dv;
        }
    }
    double rc = (sqrt(far2) + 2) * Y[2] / fmin(f->cm[c].fx, f->cm[c].fy);
    if (rc > r) r = rc;
  }
  f->radius = 1.25 * r;
  return 0;
}

/* Coarse-to-fine voxel carving: cells COARSE_FACTOR times larger are tested at their centres
 * over the region's cube; fine cells are tested only in coarse cells next to the coarse hull's
 * boundary, and filled or left empty in the others. */
static int hull_build(const frame_ctx *f, double voxel, vgrid *out) {
  memset(out, 0, sizeof *out);
  double cvx = voxel * COARSE_FACTOR;
  int nco = (int)ceil(2 * f->radius / cvx) + 2;
  if (nco > 600) { /* keep the coarse pass bounded; the fine grid keeps the requested voxel */
    nco = 600;
    cvx = 2 * f->radius / (nco - 2);
    voxel = cvx / COARSE_FACTOR;
  }
  vgrid cg = {{f->center[0] - 0.5 * nco * cvx, f->center[1] - 0.5 * nco * cvx,
               f->center[2] - 0.5 * nco * cvx},
              cvx,
              {nco, nco, nco},
              NULL};
  size_t ncells = (size_t)nco * nco * nco;
  HFC_NEW_ZEROED(cg.occ, ncells);
  if (!cg.occ) return HFC_ENOMEM;
#pragma omp parallel for schedule(dynamic, 1)
  for (int z = 0; z < nco; z++)
    for (int y = 0; y < nco; y++)
      for (int x = 0; x < nco; x++) {
        double X[3] = {cg.o[0] + (x + 0.5) * cvx, cg.o[1] + (y + 0.5) * cvx,
                       cg.o[2] + (z + 0.5) * cvx};
        cg.occ[vg_index(&cg, x, y, z)] = (uint8_t)hull_inside(f, X);
      }
  int lo[3] = {nco, nco, nco}, hi[3] = {-1, -1, -1};
  for (int z = 0; z < nco; z++)
    for (int y = 0; y < nco; y++)
      for (int x = 0; x < nco; x++)
        if (cg.occ[vg_index(&cg, x, y, z)]) {
          int p[3] = {x, y, z};
          for (int i = 0; i < 3; i++) {
            if (p[i] < lo[i]) lo[i] = p[i];
            if (p[i] > hi[i]) hi[i] = p[i];
          }
        }
  int rc = 0;
  if (hi[0] < 0) { /* empty hull: an empty grid */
    out->v = voxel;
    goto out;
  }
  for (int i = 0; i < 3; i++) {
    lo[i] -= 1;
    hi[i] += 1;
  }
  vgrid g;
  g.v = voxel;
  size_t fine = 1;
  for (int i = 0; i < 3; i++) {
    g.o[i] = cg.o[i] + lo[i] * cvx;
    g.n[i] = (hi[i] - lo[i] + 1) * COARSE_FACTOR;
    fine *= (size_t)g.n[i];
  }
  if (fine > MAX_FINE_CELLS)
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                  "--voxel %g: the hull needs %zu cells (at most %zu); use a larger voxel",
                  voxel, fine, MAX_FINE_CELLS);
  HFC_NEW_ZEROED(g.occ, fine);
  if (!g.occ) {
    rc = HFC_ENOMEM;
    goto out;
  }
  int ncz = hi[2] - lo[2] + 1, ncy = hi[1] - lo[1] + 1, ncx = hi[0] - lo[0] + 1;
#pragma omp parallel for schedule(dynamic, 1)
  for (int cz = 0; cz < ncz; cz++)
    for (int cy = 0; cy < ncy; cy++)
      for (int cx = 0; cx < ncx; cx++) {
        int X0 = cx + lo[0], Y0 = cy + lo[1], Z0 = cz + lo[2];
        int self = vg_occ(&cg, X0, Y0, Z0), same = 1;
        for (int dz = -1; dz <= 1 && same; dz++)
          for (int dy = -1; dy <= 1 && same; dy++)
            for (int dx = -1; dx <= 1 && same; dx++)
              same = vg_occ(&cg, X0 + dx, Y0 + dy, Z0 + dz) == self;
        for (int k = 0; k < COARSE_FACTOR; k++)
          for (int j = 0; j < COARSE_FACTOR; j++)
            for (int i = 0; i < COARSE_FACTOR; i++) {
              int x = cx * COARSE_FACTOR + i, y = cy * COARSE_FACTOR + j,
                  z = cz * COARSE_FACTOR + k;
              uint8_t val = (uint8_t)self;
              if (!same) {
                double X[3] = {g.o[0] + (x + 0.5) * voxel, g.o[1] + (y + 0.5) * voxel,
                               g.o[2] + (z + 0.5) * voxel};
                val = (uint8_t)hull_inside(f, X);
              }
              g.occ[vg_index(&g, x, y, z)] = val;
            }
      }
  *out = g;
out:
  free(cg.occ);
  return rc;
}

/* Ray-box intersection in the ray's z parameter: 0 when it misses. */
static int ray_box(const vgrid *g, const double C[3], const double d[3], double *t0, double *t1) {
  double a = 1e-6, b = 1e30;
  for (int i = 0; i < 3; i++) {
    double lo = g->o[i], hi = g->o[i] + g->n[i] * g->v;
    if (fabs(d[i]) < 1e-15) {
      if (C[i] < lo || C[i] > hi) return 0;
      continue;
    }
    double ta = (lo - C[i]) / d[i], tb = (hi - C[i]) / d[i];
    if (ta > tb) {
      double s = ta;
      ta = tb;
      tb = s;
    }
    if (ta > a) a = ta;
    if (tb < b) b = tb;
  }
  *t0 = a;
  *t1 = b;
  return a < b;
}

/* The first hull interval along the ray of pixel q: [zmin, zmax] in camera depth, widened by
 * one voxel each way; 0 when the ray misses the hull. */
static int ray_range(const vgrid *g, const cam_model *c, const double q[3], float *zmin,
                     float *zmax) {
  if (!g->occ) return 0;
  double d[3];
  for (int i = 0; i < 3; i++) d[i] = c->R[i] * q[0] + c->R[3 + i] * q[1] + c->R[6 + i] * q[2];
  double t0, t1;
  if (!ray_box(g, c->C, d, &t0, &t1)) return 0;
  double dn = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  double step = 0.5 * g->v / dn;
  double inv = 1.0 / g->v;
  int state = 0;
  double first = 0, last = 0;
  for (double t = t0; t <= t1; t += step) {
    int x = (int)floor((c->C[0] + t * d[0] - g->o[0]) * inv);
    int y = (int)floor((c->C[1] + t * d[1] - g->o[1]) * inv);
    int z = (int)floor((c->C[2] + t * d[2] - g->o[2]) * inv);
    int occ = vg_occ(g, x, y, z);
    if (state == 0 && occ) {
      state = 1;
      first = t;
    } else if (state == 1 && !occ) {
      last = t;
      state = 2;
      break;
    }
  }
  if (state == 0) return 0;
  if (state == 1) last = t1;
  double pad = g->v / dn;
  *zmin = (float)fmax(first - pad, 1e-6);
  *zmax = (float)(last + pad);
  return 1;
}

/* ---- images ---- */

typedef struct level {
  cam_model cm;
  int w, h;
  float *grey;    /* owned, w h, 0..1 */
  uint8_t *mask;  /* owned, w h, the dilated mask at this level */
  float *zmin;    /* owned, w h, 0 where no range */
  float *zmax;    /* owned */
  float *depth;   /* owned, w h, 0 where none */
  float *score;   /* owned, w h */
  uint8_t *slant; /* owned, w h, index into SLANTS */
} level;

static void level_free(level *l) {
  free(l->grey);
  free(l->mask);
  free(l->zmin);
  free(l->zmax);
  free(l->depth);
  free(l->score);
  free(l->slant);
  memset(l, 0, sizeof *l);
}

static int level_alloc(level *l, int w, int h) {
  size_t n = (size_t)w * h;
  l->w = w;
  l->h = h;
  if (!HFC_NEW_ZEROED(l->grey, n) || !HFC_NEW_ZEROED(l->mask, n) || !HFC_NEW_ZEROED(l->zmin, n) ||
      !HFC_NEW_ZEROED(l->zmax, n) || !HFC_NEW_ZEROED(l->depth, n) || !HFC_NEW_ZEROED(l->score, n) ||
      !HFC_NEW_ZEROED(l->slant, n))
    return HFC_ENOMEM;
  return 0;
}

static int level_ranges(level *l, const vgrid *g) {
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < l->h; y++)
    for (int x = 0; x < l->w; x++) {
      size_t i = (size_t)y * l->w + x;
      double q[3];
      if (!l->mask[i] || pixel_ray(&l->cm, x + 0.5, y + 0.5, q) < 0 ||
          !ray_range(g, &l->cm, q, &l->zmin[i], &l->zmax[i]))
        l->zmin[i] = l->zmax[i] = 0;
    }
  return 0;
}

static inline float bilinear(const float *img, int w, int h, double u, double v, int *ok) {
  /* pixel centres at integer + 0.5 */
  double x = u - 0.5, y = v - 0.5;
  if (!(x >= 0 && y >= 0 && x < w - 1 && y < h - 1)) {
    *ok = 0;
    return 0;
  }
  int ix = (int)x, iy = (int)y;
  float fx = (float)(x - ix), fy = (float)(y - iy);
  const float *p = img + (size_t)iy * w + ix;
  float a = p[0] + fx * (p[1] - p[0]);
  float b = p[w] + fx * (p[w + 1] - p[w]);
  return a + fy * (b - a);
}

/* ---- stereo ---- */

typedef struct partner {
  const level *n;
  double a[3]; /* R_n C_ref + t_n */
  double M[9]; /* R_n R_ref^T */
} partner;

/* Plane orientations tried per pixel: the plane n . X = const with n = (sx, sy, 1) in the
 * reference camera's frame; slopes 0.6 and 1.2 are 31 and 50 degrees. Limbs and torso are
 * roughly vertical cylinders, so the horizontal slant varies most. */
#define N_SLANTS 7
static const float SLANTS[N_SLANTS][2] = {{0, 0},    {-0.6f, 0}, {0.6f, 0}, {-1.2f, 0},
                                          {1.2f, 0}, {0, -0.6f}, {0, 0.6f}};

typedef struct pix_ctx {
  int np, N;
  float *W;        /* [N_SLANTS][np][N][3]: partner-camera point per unit depth, per window
                      sample; caller-owned scratch */
  uint8_t ok[N_SLANTS];
  float rwin[225]; /* zero-mean reference window */
  float rnorm;
} pix_ctx;

/* Reference window of pixel (x, y); 0 when it leaves the image or lacks texture. */
static int ref_window(const level *r, int x, int y, int wr, double min_texture, pix_ctx *pc) {
  if (x - wr < 0 || y - wr < 0 || x + wr >= r->w || y + wr >= r->h) return 0;
  int n = 0;
  double s = 0;
  for (int dy = -wr; dy <= wr; dy++)
    for (int dx = -wr; dx <= wr; dx++) {
      float v = r->grey[(size_t)(y + dy) * r->w + x + dx];
      pc->rwin[n++] = v;
      s += v;
    }
  float mean = (float)(s / n);
  double ss = 0;
  for (int i = 0; i < n; i++) {
    pc->rwin[i] -= mean;
    ss += (double)pc->rwin[i] * pc->rwin[i];
  }
  if (sqrt(ss / n) < min_texture || ss <= 0) return 0;
  pc->rnorm = (float)sqrt(ss);
  return 1;
}

/* Window sample (dx, dy) on the plane of slant k through depth z of ray q lies at depth
 * z (n.q) / (n.q') on ray q' = q + (dx / fx, dy / fy, 0), i.e. at a + z W in the partner
 * camera: W does not depend on z, so a sweep costs 3 multiply-adds per sample. */
static void pix_setup(const level *r, const partner *P, int np, int wr, const double q[3],
                      pix_ctx *pc) {
  pc->np = np;
  pc->N = (2 * wr + 1) * (2 * wr + 1);
  for (int k = 0; k < N_SLANTS; k++) {
    double sx = SLANTS[k][0], sy = SLANTS[k][1];
    double nq = sx * q[0] + sy * q[1] + q[2];
    pc->ok[k] = 1;
    for (int p = 0; p < np && pc->ok[k]; p++) {
      const double *M = P[p].M;
      float *W = pc->W + ((size_t)k * np + p) * pc->N * 3;
      int idx = 0;
      for (int dy = -wr; dy <= wr; dy++)
        for (int dx = -wr; dx <= wr; dx++, idx++) {
          double qq[3] = {q[0] + dx / r->cm.fx, q[1] + dy / r->cm.fy, q[2]};
          double nqq = sx * qq[0] + sy * qq[1] + qq[2];
          if (!(nqq > 0.2 * nq) || !(nq > 0)) {
            pc->ok[k] = 0;
            break;
          }
          double f = nq / nqq;
          for (int i = 0; i < 3; i++)
            W[3 * idx + i] = (float)(f * (M[3 * i] * qq[0] + M[3 * i + 1] * qq[1] + M[3 * i + 2] * qq[2]));
        }
    }
  }
}

/* Mean NCC of the better half of the partners that see the whole window at depth z on the
 * plane of slant k; -2 when none does. */
static float ncc_at(const partner *P, const pix_ctx *pc, int k, double z) {
  if (!pc->ok[k]) return -2.0f;
  float sum = 0, sc[16];
  int cnt = 0;
  const int N = pc->N;
  const float zf = (float)z;
  for (int p = 0; p < pc->np; p++) {
    const level *n = P[p].n;
    const cam_model *cm = &n->cm;
    const float *W = pc->W + ((size_t)k * pc->np + p) * N * 3;
    const float a0 = (float)P[p].a[0], a1 = (float)P[p].a[1], a2 = (float)P[p].a[2];
    float sn = 0, snn = 0, srn = 0;
    int ok = 1;
    for (int idx = 0; idx < N; idx++) {
      double Y[3] = {a0 + zf * W[3 * idx], a1 + zf * W[3 * idx + 1], a2 + zf * W[3 * idx + 2]};
      double u, v;
      if (!cam_pixel(cm, Y, &u, &v)) {
        ok = 0;
        break;
      }
      float val = bilinear(n->grey, n->w, n->h, u, v, &ok);
      if (!ok) break;
      sn += val;
      snn += val * val;
      srn += pc->rwin[idx] * val;
    }
    if (!ok) continue;
    float var = snn - sn * sn / (float)N;
    if (var <= 1e-10f * (float)N) {
      sc[cnt++] = 0; /* a flat partner window says nothing */
      continue;
    }
    sc[cnt++] = srn / (pc->rnorm * sqrtf(var));
  }
  if (!cnt) return -2.0f;
  /* the best half (rounded up): a partner that cannot see the point (occlusion) does not veto */
  int keep = (cnt + 1) / 2;
  for (int i = 1; i < cnt; i++)
    for (int j = i; j > 0 && sc[j] > sc[j - 1]; j--) {
      float t = sc[j];
      sc[j] = sc[j - 1];
      sc[j - 1] = t;
    }
  for (int i = 0; i < keep; i++) sum += sc[i];
  return sum / (float)keep;
}

/* Parabolic sub-step of the best of three equally spaced samples. */
static double parabola(double sm, double s0, double sp) {
  double den = sm - 2 * s0 + sp;
  if (den >= -1e-12) return 0;
  double off = 0.5 * (sm - sp) / den;
  return off < -0.5 ? -0.5 : off > 0.5 ? 0.5 : off;
}

/* Best depth in [z0, z1] by steps of dz over the slants [k0, k1]: depth, slant, score.
 * 0 when nothing scored. */
static int sweep(const partner *P, const pix_ctx *pc, int k0, int k1, double z0, double z1,
                 double dz, double *zbest, int *kbest, float *sbest) {
  int ns = (int)floor((z1 - z0) / dz) + 1;
  if (ns > MAX_SWEEP) {
    dz = (z1 - z0) / (MAX_SWEEP - 1);
    ns = MAX_SWEEP;
  }
  if (ns < 1) ns = 1;
  float gbest = -3;
  int found = 0;
  for (int k = k0; k <= k1; k++) {
    if (!pc->ok[k]) continue;
    float best = -3, prev = -3, before = -3, after = -3;
    int bi = -1;
    for (int i = 0; i < ns; i++) {
      float s = ncc_at(P, pc, k, z0 + i * dz);
      if (bi == i - 1 && bi >= 0) after = s;
      if (s > best) {
        best = s;
        bi = i;
        before = prev;
        after = -3;
      }
      prev = s;
    }
    if (bi < 0 || best <= -2 || best <= gbest) continue;
    double off = 0;
    if (before > -2 && after > -2) off = parabola(before, best, after);
    gbest = best;
    *zbest = z0 + (bi + off) * dz;
    *kbest = k;
    *sbest = best;
    found = 1;
  }
  return found;
}

/* Partners of camera r: the cameras (with foreground) that see the hull centre at the smallest
 * angles from r's view, between 2 degrees and max_angle. */
static int pick_partners(const frame_ctx *f, const uint8_t *has_fg, size_t r, const hfc_mvs_opts *o,
                         size_t *out) {
  double ang[256];
  size_t idx[256];
  int n = 0;
  double dr[3];
  for (int i = 0; i < 3; i++) dr[i] = f->cm[r].C[i] - f->center[i];
  double nr = sqrt(dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]);
  for (size_t c = 0; c < f->nc && n < 256; c++) {
    if (c == r || !has_fg[c]) continue;
    double dc[3];
    for (int i = 0; i < 3; i++) dc[i] = f->cm[c].C[i] - f->center[i];
    double ncn = sqrt(dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2]);
    double cs = (dr[0] * dc[0] + dr[1] * dc[1] + dr[2] * dc[2]) / (nr * ncn);
    double a = acos(cs < -1 ? -1 : cs > 1 ? 1 : cs) * 180 / M_PI;
    if (a < 2 || a > o->max_angle) continue;
    int j = n++;
    while (j > 0 && ang[j - 1] > a) { /* insertion sort; ties keep camera order */
      ang[j] = ang[j - 1];
      idx[j] = idx[j - 1];
      j--;
    }
    ang[j] = a;
    idx[j] = c;
  }
  if (n > o->n_neighbors) n = o->n_neighbors;
  for (int i = 0; i < n; i++) out[i] = idx[i];
  return n;
}

static void make_partner(const level *r, const level *n, partner *p) {
  p->n = n;
  for (int i = 0; i < 3; i++) {
    p->a[i] = n->cm.t[i];
    for (int j = 0; j < 3; j++) p->a[i] += n->cm.R[3 * i + j] * r->cm.C[j];
    for (int j = 0; j < 3; j++) {
      double s = 0;
      for (int k = 0; k < 3; k++) s += n->cm.R[3 * i + k] * r->cm.R[3 * j + k];
      p->M[3 * i + j] = s;
    }
  }
}

/* Floats of one row's pix_ctx.W scratch. */
static size_t scratch_floats(int np, const hfc_mvs_opts *o) {
  return (size_t)N_SLANTS * np * (2 * o->window + 1) * (2 * o->window + 1) * 3;
}

/* Clears pixel (x, y) of r to "no depth" and prepares pc for it (reference window, partner
 * points); 0 when the pixel has no hull range, too little texture or no ray: it stays empty. */
static int pixel_begin(level *r, const partner *P, int np, int x, int y, double min_texture,
                       const hfc_mvs_opts *o, pix_ctx *pc) {
  size_t i = (size_t)y * r->w + x;
  double q[3];
  r->depth[i] = 0;
  r->score[i] = -3;
  r->slant[i] = 0;
  if (r->zmax[i] <= 0) return 0;
  if (!ref_window(r, x, y, o->window, min_texture, pc)) return 0;
  if (pixel_ray(&r->cm, x + 0.5, y + 0.5, q) < 0) return 0;
  pix_setup(r, P, np, o->window, q, pc);
  return 1;
}

/* A short sweep of +-2 fine steps around zc (clipped to [zmin, zmax]) with slant k0; its winner
 * replaces (*z, *k, *s) when it scores above *s. */
static void resweep(const partner *P, pix_ctx *pc, int k0, double zc, double zmin, double zmax,
                    const hfc_mvs_opts *o, double *z, int *k, float *s) {
  double zz;
  float ss;
  int kk;
  double a0 = fmax(zc - 2 * o->fine_step, zmin), a1 = fmin(zc + 2 * o->fine_step, zmax);
  if (sweep(P, pc, k0, k0, a0, a1, o->fine_step, &zz, &kk, &ss) && ss > *s)
    *z = zz, *k = kk, *s = ss;
}

/* One pass over a level: what the per-pixel functions of depth_coarse, depth_fine and
 * depth_propagate read. */
typedef struct pass_ctx {
  level *r;          /* the level written */
  const level *c;    /* depth_fine: the half-resolution level */
  const partner *P;  /* np partners */
  int np;
  const hfc_mvs_opts *o;
  const float *prev_depth, *prev_score; /* depth_propagate: the previous pass's maps */
  const uint8_t *prev_slant;
} pass_ctx;

typedef void (*pixel_fn)(const pass_ctx *t, int x, int y, pix_ctx *pc);

/* Runs fn on every pixel of t->r, rows in parallel, each row with its own pix_ctx scratch. */
static int for_each_pixel(const pass_ctx *t, pixel_fn fn) {
  size_t wn = scratch_floats(t->np, t->o);
  int h = t->r->h, w = t->r->w, rc = 0;
#pragma omp parallel for schedule(dynamic, 2)
  for (int y = 0; y < h; y++) {
    pix_ctx pc;
    pc.W = malloc(wn * sizeof(float));
    if (!pc.W) {
#pragma omp atomic write
      rc = HFC_ENOMEM;
      continue;
    }
    for (int x = 0; x < w; x++) fn(t, x, y, &pc);
    free(pc.W);
  }
  if (rc < 0) return hfc_error_set(HFC_ENOMEM, "out of memory");
  return 0;
}

/* Half-resolution sweep over the whole hull range of every pixel, every slant. */
static void coarse_pixel(const pass_ctx *ctx, int x, int y, pix_ctx *pc) {
  level *r = ctx->r;
  const partner *P = ctx->P;
  const hfc_mvs_opts *o = ctx->o;
  int np = ctx->np;
  size_t i = (size_t)y * r->w + x;
  double z;
  float s;
  int k;
  if (!pixel_begin(r, P, np, x, y, o->min_texture * 0.5, o, pc)) return;
  if (!sweep(P, pc, 0, N_SLANTS - 1, r->zmin[i], r->zmax[i], o->depth_step, &z, &k, &s))
    return;
  r->depth[i] = (float)z;
  r->score[i] = s;
  r->slant[i] = (uint8_t)k;
}

static int depth_coarse(level *r, const partner *P, int np, const hfc_mvs_opts *o) {
  pass_ctx t = {r, NULL, P, np, o, NULL, NULL, NULL};
  return for_each_pixel(&t, coarse_pixel);
}

/* Full resolution: the best of the coarse (depth, slant) of the parent and its 8 neighbours;
 * a fine sweep of +-FINE_RANGE coarse steps around it with its slant (the coarse level's larger
 * windows blur depth near discontinuities, so its winner can be a few steps off); every other
 * slant at that depth, and a short sweep with the slant that wins. Writes depth, score, slant
 * without the min_ncc test (propagation may still improve a pixel). */
#define FINE_RANGE 4.0
static void fine_pixel(const pass_ctx *ctx, int x, int y, pix_ctx *pc) {
  level *r = ctx->r;
  const level *c = ctx->c;
  const partner *P = ctx->P;
  const hfc_mvs_opts *o = ctx->o;
  int np = ctx->np;
  double half = FINE_RANGE * o->depth_step;
  double cand_min = 0.5 * o->min_ncc;
  size_t i = (size_t)y * r->w + x;
  if (!pixel_begin(r, P, np, x, y, o->min_texture, o, pc)) return;
  int px = x / 2, py = y / 2, kc = 0;
  double zc = 0;
  float sc = -3;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) {
      int cx = px + dx, cy = py + dy;
      if (cx < 0 || cy < 0 || cx >= c->w || cy >= c->h) continue;
      size_t ci = (size_t)cy * c->w + cx;
      if (c->depth[ci] <= 0 || c->score[ci] < cand_min) continue;
      double z = c->depth[ci];
      if (z < r->zmin[i] || z > r->zmax[i]) continue;
      float s = ncc_at(P, pc, c->slant[ci], z);
      if (s > sc) sc = s, zc = z, kc = c->slant[ci];
    }
  if (sc <= -2) return;
  double z0 = fmax(zc - half, r->zmin[i]), z1 = fmin(zc + half, r->zmax[i]), z;
  float s;
  int k;
  if (!sweep(P, pc, kc, kc, z0, z1, o->fine_step, &z, &k, &s)) return;
  int kb = k;
  float sb = s;
  for (int j = 0; j < N_SLANTS; j++) {
    if (j == k) continue;
    float t = ncc_at(P, pc, j, z);
    if (t > sb) sb = t, kb = j;
  }
  if (kb != k) resweep(P, pc, kb, z, r->zmin[i], r->zmax[i], o, &z, &k, &s);
  r->depth[i] = (float)z;
  r->score[i] = s;
  r->slant[i] = (uint8_t)k;
}

static int depth_fine(level *r, const level *c, const partner *P, int np, const hfc_mvs_opts *o) {
  pass_ctx t = {r, c, P, np, o, NULL, NULL, NULL};
  return for_each_pixel(&t, fine_pixel);
}

/* One propagation pass (PatchMatch's spatial step, Jacobi order so that the result does not
 * depend on the thread count): every pixel tries the (depth, slant) of its 8 neighbours from the
 * previous pass and a short sweep around the best; prev_* are the previous pass's maps. */
static void propagate_pixel(const pass_ctx *ctx, int x, int y, pix_ctx *pc) {
  level *r = ctx->r;
  const partner *P = ctx->P;
  const hfc_mvs_opts *o = ctx->o;
  int np = ctx->np;
  const float *prev_depth = ctx->prev_depth, *prev_score = ctx->prev_score;
  const uint8_t *prev_slant = ctx->prev_slant;
  size_t i = (size_t)y * r->w + x;
  r->depth[i] = prev_depth[i];
  r->score[i] = prev_score[i];
  r->slant[i] = prev_slant[i];
  if (r->zmax[i] <= 0) return;
  double q[3];
  if (!ref_window(r, x, y, o->window, o->min_texture, pc)) return;
  if (pixel_ray(&r->cm, x + 0.5, y + 0.5, q) < 0) return;
  int tried = 0;
  double zb = prev_depth[i];
  float sb = prev_score[i];
  int kb = prev_slant[i], improved = 0;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) {
      int xx = x + dx, yy = y + dy;
      if ((!dx && !dy) || xx < 0 || yy < 0 || xx >= r->w || yy >= r->h) continue;
      size_t j = (size_t)yy * r->w + xx;
      double z = prev_depth[j];
      if (z <= 0 || z < r->zmin[i] || z > r->zmax[i] || prev_score[j] <= sb) continue;
      if (!tried) pix_setup(r, P, np, o->window, q, pc), tried = 1;
      float s = ncc_at(P, pc, prev_slant[j], z);
      if (s > sb) sb = s, zb = z, kb = prev_slant[j], improved = 1;
    }
  if (!improved) return;
  resweep(P, pc, kb, zb, r->zmin[i], r->zmax[i], o, &zb, &kb, &sb);
  r->depth[i] = (float)zb;
  r->score[i] = sb;
  r->slant[i] = (uint8_t)kb;
}

static int depth_propagate(level *r, const float *prev_depth, const float *prev_score,
                           const uint8_t *prev_slant, const partner *P, int np,
                           const hfc_mvs_opts *o) {
  pass_ctx t = {r, NULL, P, np, o, prev_depth, prev_score, prev_slant};
  return for_each_pixel(&t, propagate_pixel);
}

/* The passes of depth_propagate, then the min_ncc test. A pixel that fails it at full
 * resolution takes its half-resolution parent's depth when that one passed: inside uniform
 * patches larger than the full-resolution window (the checks of a fabric) only the coarser
 * window sees texture. */
static int depth_refine(level *r, const level *c, const partner *P, int np,
                        const hfc_mvs_opts *o) {
  size_t n = (size_t)r->w * r->h;
  float *d = NULL, *sc = NULL;
  uint8_t *sl = NULL;
  int rc = 0;
  if (!HFC_NEW_ARRAY(d, n) || !HFC_NEW_ARRAY(sc, n) || !HFC_NEW_ARRAY(sl, n)) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (int pass = 0; pass < o->propagate; pass++) {
    memcpy(d, r->depth, n * sizeof *d);
    memcpy(sc, r->score, n * sizeof *sc);
    memcpy(sl, r->slant, n);
    HFC_CHECK_GOTO(rc, depth_propagate(r, d, sc, sl, P, np, o), out);
  }
  for (int y = 0; y < r->h; y++)
    for (int x = 0; x < r->w; x++) {
      size_t i = (size_t)y * r->w + x;
      if (r->zmax[i] <= 0 || (r->depth[i] > 0 && r->score[i] >= o->min_ncc)) continue;
      r->depth[i] = 0;
      int px = x / 2, py = y / 2;
      if (px >= c->w || py >= c->h) continue;
      size_t ci = (size_t)py * c->w + px;
      float z = c->depth[ci];
      if (z > 0 && c->score[ci] >= o->min_ncc && z >= r->zmin[i] && z <= r->zmax[i]) {
        r->depth[i] = z;
        r->score[i] = c->score[ci];
        r->slant[i] = c->slant[ci];
      }
    }
out:
  free(d);
  free(sc);
  free(sl);
  return rc;
}

/* ---- the frame ---- */

typedef struct cam_data {
  level full, half;
  hfc_image *rgb; /* owned */
  float *normals; /* owned, 3 w h (full), world, towards the camera */
  float *points;  /* owned, 3 w h (full), world */
} cam_data;

static void depth_normals(cam_data *cd) {
  level *l = &cd->full;
  int w = l->w, h = l->h;
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      float *P = cd->points + 3 * i;
      if (l->depth[i] <= 0) continue;
      double q[3], X[3];
      pixel_ray(&l->cm, x + 0.5, y + 0.5, q);
      world_at(&l->cm, q, l->depth[i], X);
      for (int k = 0; k < 3; k++) P[k] = (float)X[k];
    }
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      size_t i = (size_t)y * w + x;
      float *N = cd->normals + 3 * i;
      N[0] = N[1] = N[2] = 0;
      if (l->depth[i] <= 0) continue;
      const float *P = cd->points + 3 * i;
      double e[2][3] = {{0}};
      int ok[2] = {0, 0};
      for (int axis = 0; axis < 2; axis++) {
        int ax = axis == 0, ay = axis == 1;
        double acc[3] = {0};
        int m = 0;
        for (int sgn = -1; sgn <= 1; sgn += 2) {
          int xx = x + sgn * ax, yy = y + sgn * ay;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          size_t j = (size_t)yy * w + xx;
          if (l->depth[j] <= 0 || fabsf(l->depth[j] - l->depth[i]) > 0.03f) continue;
          const float *Q = cd->points + 3 * j;
          for (int k = 0; k < 3; k++) acc[k] += sgn * (Q[k] - P[k]);
          m++;
        }
        if (m) {
          ok[axis] = 1;
          for (int k = 0; k < 3; k++) e[axis][k] = acc[k];
        }
      }
      double n[3], toc[3];
      for (int k = 0; k < 3; k++) toc[k] = l->cm.C[k] - P[k];
      if (ok[0] && ok[1]) {
        n[0] = e[0][1] * e[1][2] - e[0][2] * e[1][1];
        n[1] = e[0][2] * e[1][0] - e[0][0] * e[1][2];
        n[2] = e[0][0] * e[1][1] - e[0][1] * e[1][0];
      } else {
        memcpy(n, toc, sizeof n);
      }
      double nn = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (!(nn > 0)) memcpy(n, toc, sizeof n), nn = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (n[0] * toc[0] + n[1] * toc[1] + n[2] * toc[2] < 0) nn = -nn;
      for (int k = 0; k < 3; k++) N[k] = (float)(n[k] / nn);
    }
}

static int make_levels(cam_data *cd, const hfc_studio_camera *sc, const hfc_image *dil) {
  int rc;
  level *F = &cd->full, *H = &cd->half;
  F->cm = cam_from_studio(sc, 1);
  H->cm = cam_from_studio(sc, 2);
  HFC_FORWARD_IF_ERROR(level_alloc(F, F->cm.w, F->cm.h));
  HFC_FORWARD_IF_ERROR(level_alloc(H, H->cm.w, H->cm.h));
  size_t n = (size_t)F->w * F->h;
  if (!HFC_NEW_ZEROED(cd->normals, 3 * n) || !HFC_NEW_ZEROED(cd->points, 3 * n)) return HFC_ENOMEM;
  for (int y = 0; y < F->h; y++) {
    const uint8_t *p = hfc_image_row(cd->rgb, y);
    const uint8_t *m = hfc_image_row(dil, y);
    for (int x = 0; x < F->w; x++) {
      F->grey[(size_t)y * F->w + x] =
          (0.299f * p[3 * x] + 0.587f * p[3 * x + 1] + 0.114f * p[3 * x + 2]) * (1.0f / 255.0f);
      F->mask[(size_t)y * F->w + x] = m[x] != 0;
    }
  }
  for (int y = 0; y < H->h; y++)
    for (int x = 0; x < H->w; x++) {
      size_t a = (size_t)(2 * y) * F->w + 2 * x, b = a + F->w;
      H->grey[(size_t)y * H->w + x] =
          0.25f * (F->grey[a] + F->grey[a + 1] + F->grey[b] + F->grey[b + 1]);
      H->mask[(size_t)y * H->w + x] = F->mask[a] | F->mask[a + 1] | F->mask[b] | F->mask[b + 1];
    }
  rc = 0;
  return rc;
}

static void cam_data_free(cam_data *cd) {
  level_free(&cd->full);
  level_free(&cd->half);
  hfc_image_free(cd->rgb);
  free(cd->normals);
  free(cd->points);
}

/* Whether camera c's depth map agrees with X: X's camera depth within tol of the depth at one
 * of the 3x3 pixels around its projection (the neighbours absorb the depth change across a
 * pixel on surfaces that c sees obliquely). *pix: the agreeing pixel nearest in depth. */
static int agrees(const level *l, const double X[3], double tol, size_t *pix) {
  double Y[3], u, v;
  cam_point(&l->cm, X, Y);
  if (!cam_pixel(&l->cm, Y, &u, &v)) return 0;
  if (!(u >= 0 && v >= 0 && u < l->w && v < l->h)) return 0;
  int x0 = (int)u, y0 = (int)v;
  double best = tol;
  int found = 0;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) {
      int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= l->w || y >= l->h) continue;
      size_t i = (size_t)y * l->w + x;
      if (l->depth[i] <= 0) continue;
      double d = fabs(l->depth[i] - Y[2]);
      if (d <= best && (!found || d < best)) best = d, *pix = i, found = 1;
    }
  return found;
}

/* Whether an unconfirmed depth is trusted on its own: strong photometric support and a smooth
 * depth-map neighbourhood (an isolated wrong match has neither). In the concave regions between
 * the legs only one 45-degree partner sees the surface, and that partner's own depth map (matched
 * against its other neighbour, which does not see it) cannot confirm the point. */
static int solo_ok(const level *L, int x, int y, const hfc_mvs_opts *o) {
  size_t i = (size_t)y * L->w + x;
  if (L->score[i] < o->solo_ncc) return 0;
  int near = 0;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) {
      int xx = x + dx, yy = y + dy;
      if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= L->w || yy >= L->h) continue;
      float d = L->depth[(size_t)yy * L->w + xx];
      near += d > 0 && fabs(d - L->depth[i]) <= o->fuse_tol;
    }
  return near >= 2;
}

/* Fusion: per reference pixel, the cameras whose depth agrees; points kept with at least
 * min_views agreeing cameras (the reference included), averaged over them. */
static int fuse(const frame_ctx *f, cam_data *cd, const hfc_mvs_opts *o, hfc_mesh **out) {
  size_t nc = f->nc;
  size_t *counts = NULL;
  uint8_t *keep = NULL;
  hfc_mesh *m = NULL;
  int rc = 0;
  size_t total_pix = 0;
  HFC_NEW_ZEROED(counts, nc + 1);
  if (!counts) return HFC_ENOMEM;
  for (size_t c = 0; c < nc; c++) total_pix += (size_t)cd[c].full.w * cd[c].full.h;
  HFC_NEW_ZEROED(keep, total_pix);
  if (!keep) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t base = 0;
  for (size_t r = 0; r < nc; r++) {
    level *L = &cd[r].full;
    uint8_t *kp = keep + base;
#pragma omp parallel for schedule(dynamic, 4)
    for (int y = 0; y < L->h; y++)
      for (int x = 0; x < L->w; x++) {
        size_t i = (size_t)y * L->w + x;
        if (L->depth[i] <= 0) continue;
        double X[3] = {cd[r].points[3 * i], cd[r].points[3 * i + 1], cd[r].points[3 * i + 2]};
        int agree = 1;
        for (size_t c = 0; c < nc; c++) {
          size_t pix;
          if (c == r || !cd[c].full.depth) continue;
          agree += agrees(&cd[c].full, X, o->fuse_tol, &pix);
        }
        kp[i] = agree >= o->min_views || (agree == 1 && solo_ok(L, x, y, o));
      }
    size_t n = 0;
    for (size_t i = 0; i < (size_t)L->w * L->h; i++) n += kp[i];
    counts[r + 1] = counts[r] + n;
    base += (size_t)L->w * L->h;
  }
  HFC_CHECK_GOTO(rc, hfc_mesh_create(counts[nc], 0, 0, HFC_MESH_NORMALS | HFC_MESH_COLORS, &m),
                 out);
  base = 0;
  for (size_t r = 0; r < nc; r++) {
    level *L = &cd[r].full;
    const uint8_t *kp = keep + base;
    size_t o_i = counts[r];
    /* Row offsets make the parallel fill land every point where the serial order puts it. */
    size_t *row_start = NULL;
    HFC_NEW_ARRAY(row_start, (size_t)L->h + 1);
    if (!row_start) {
      rc = HFC_ENOMEM;
      goto out;
    }
    row_start[0] = o_i;
    for (int y = 0; y < L->h; y++) {
      size_t n = 0;
      for (int x = 0; x < L->w; x++) n += kp[(size_t)y * L->w + x];
      row_start[y + 1] = row_start[y] + n;
    }
#pragma omp parallel for schedule(dynamic, 4)
    for (int y = 0; y < L->h; y++) {
      size_t k = row_start[y];
      const uint8_t *rgb = hfc_image_row(cd[r].rgb, y);
      for (int x = 0; x < L->w; x++) {
        size_t i = (size_t)y * L->w + x;
        if (!kp[i]) continue;
        double X[3] = {cd[r].points[3 * i], cd[r].points[3 * i + 1], cd[r].points[3 * i + 2]};
        double S[3] = {X[0], X[1], X[2]}, N[3];
        for (int j = 0; j < 3; j++) N[j] = cd[r].normals[3 * i + j];
        int cnt = 1;
        for (size_t c = 0; c < nc; c++) {
          size_t pix;
          if (c == r || !agrees(&cd[c].full, X, o->fuse_tol, &pix)) continue;
          const float *Q = cd[c].points + 3 * pix, *Nq = cd[c].normals + 3 * pix;
          double dot = N[0] * Nq[0] + N[1] * Nq[1] + N[2] * Nq[2];
          for (int j = 0; j < 3; j++) {
            S[j] += Q[j];
            if (dot > 0) N[j] += Nq[j];
          }
          cnt++;
        }
        double nn = sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
        if (!(nn > 0)) N[0] = 0, N[1] = 0, N[2] = 1, nn = 1;
        for (int j = 0; j < 3; j++) {
          m->positions[3 * k + j] = (float)(S[j] / cnt);
          m->normals[3 * k + j] = (float)(N[j] / nn);
          m->colors[4 * k + j] = rgb[3 * x + j];
        }
        k++;
      }
    }
    free(row_start);
    base += (size_t)L->w * L->h;
  }
  *out = m;
  m = NULL;
out:
  free(counts);
  free(keep);
  hfc_mesh_free(m);
  return rc;
}

/* Hull engine: the surface voxels with gradient normals, coloured from the camera that sees
 * each one most squarely (visible: its depth within 2.5 voxels of the hull's first entry). */
static int hull_points(const frame_ctx *f, const vgrid *g, cam_data *cd, hfc_mesh **out) {
  size_t n = 0;
  hfc_mesh *m = NULL;
  int rc = 0;
  if (g->occ) {
    for (int z = 0; z < g->n[2]; z++)
      for (int y = 0; y < g->n[1]; y++)
        for (int x = 0; x < g->n[0]; x++)
          if (g->occ[vg_index(g, x, y, z)] &&
              (!vg_occ(g, x - 1, y, z) || !vg_occ(g, x + 1, y, z) || !vg_occ(g, x, y - 1, z) ||
               !vg_occ(g, x, y + 1, z) || !vg_occ(g, x, y, z - 1) || !vg_occ(g, x, y, z + 1)))
            n++;
  }
  HFC_FORWARD_IF_ERROR(hfc_mesh_create(n, 0, 0, HFC_MESH_NORMALS | HFC_MESH_COLORS, &m));
  if (!n) {
    *out = m;
    return 0;
  }
  size_t *zoff = NULL;
  HFC_NEW_ZEROED(zoff, (size_t)g->n[2] + 1);
  if (!zoff) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (int z = 0; z < g->n[2]; z++) {
    size_t k = 0;
    for (int y = 0; y < g->n[1]; y++)
      for (int x = 0; x < g->n[0]; x++)
        if (g->occ[vg_index(g, x, y, z)] &&
            (!vg_occ(g, x - 1, y, z) || !vg_occ(g, x + 1, y, z) || !vg_occ(g, x, y - 1, z) ||
             !vg_occ(g, x, y + 1, z) || !vg_occ(g, x, y, z - 1) || !vg_occ(g, x, y, z + 1)))
          k++;
    zoff[z + 1] = zoff[z] + k;
  }
#pragma omp parallel for schedule(dynamic, 1)
  for (int z = 0; z < g->n[2]; z++) {
    size_t k = zoff[z];
    for (int y = 0; y < g->n[1]; y++)
      for (int x = 0; x < g->n[0]; x++) {
        if (!(g->occ[vg_index(g, x, y, z)] &&
              (!vg_occ(g, x - 1, y, z) || !vg_occ(g, x + 1, y, z) || !vg_occ(g, x, y - 1, z) ||
               !vg_occ(g, x, y + 1, z) || !vg_occ(g, x, y, z - 1) || !vg_occ(g, x, y, z + 1))))
          continue;
        double gr[3] = {0, 0, 0};
        for (int dz = -2; dz <= 2; dz++)
          for (int dy = -2; dy <= 2; dy++)
            for (int dx = -2; dx <= 2; dx++)
              if (vg_occ(g, x + dx, y + dy, z + dz)) gr[0] += dx, gr[1] += dy, gr[2] += dz;
        double X[3] = {g->o[0] + (x + 0.5) * g->v, g->o[1] + (y + 0.5) * g->v,
                       g->o[2] + (z + 0.5) * g->v};
        double nn = sqrt(gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2]);
        double N[3];
        if (nn > 0) {
          for (int j = 0; j < 3; j++) N[j] = -gr[j] / nn;
        } else {
          for (int j = 0; j < 3; j++) N[j] = f->center[j] - X[j];
          double a = sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
          for (int j = 0; j < 3; j++) N[j] = a > 0 ? -N[j] / a : (j == 2);
        }
        double best = -2;
        uint8_t col[3] = {128, 128, 128};
        for (size_t c = 0; c < f->nc; c++) {
          const level *L = &cd[c].full;
          double Y[3], u, v;
          cam_point(&L->cm, X, Y);
          if (!cam_pixel(&L->cm, Y, &u, &v) || !(u >= 0 && v >= 0 && u < L->w && v < L->h))
            continue;
          size_t i = (size_t)(int)v * L->w + (int)u;
          if (L->zmax[i] <= 0 || Y[2] > L->zmin[i] + 3.5 * g->v) continue;
          double d[3], dn = 0;
          for (int j = 0; j < 3; j++) d[j] = L->cm.C[j] - X[j], dn += d[j] * d[j];
          double cs = (N[0] * d[0] + N[1] * d[1] + N[2] * d[2]) / sqrt(dn);
          if (cs > best) {
            best = cs;
            const uint8_t *row = hfc_image_row(cd[c].rgb, (int)v);
            for (int j = 0; j < 3; j++) col[j] = row[3 * (int)u + j];
          }
        }
        for (int j = 0; j < 3; j++) {
          m->positions[3 * k + j] = (float)X[j];
          m->normals[3 * k + j] = (float)N[j];
          m->colors[4 * k + j] = col[j];
        }
        k++;
      }
  }
  *out = m;
  m = NULL;
out:
  free(zoff);
  hfc_mesh_free(m);
  return rc;
}

int hfc_mvs_run(const hfc_studio *s, const char *masks_subdir, int64_t frame, hfc_mvs_engine engine,
                const hfc_mvs_opts *o, hfc_mesh **out) {
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_mvs_opts_check(o));
  hfc_hull *hull = NULL;
  frame_ctx f;
  memset(&f, 0, sizeof f);
  cam_data *cd = NULL;
  size_t *fg = NULL;
  uint8_t *has_fg = NULL;
  vgrid g = {{0}, 0, {0}, NULL};
  int rc = 0;
  size_t nc = s->n_cameras;
  /* The hull engine's surface is the silhouettes' (no margin); the cpu engine's depth ranges
   * get a margin so that a mask a pixel too tight does not cut the surface away. */
  int margin = o->margin_px >= 0 ? o->margin_px : engine == HFC_MVS_HULL ? 0 : 2;
  HFC_CHECK_GOTO(rc, hfc_hull_create(s, masks_subdir, frame, margin, 2, &hull), out);
  f.s = s;
  f.nc = nc;
  f.min_views = 2;
  HFC_NEW_ZEROED(f.cm, nc);
  HFC_NEW_ZEROED(f.dil, nc);
  HFC_NEW_ZEROED(f.mask, nc);
  HFC_NEW_ZEROED(cd, nc);
  HFC_NEW_ZEROED(fg, nc);
  HFC_NEW_ZEROED(has_fg, nc);
  if (!f.cm || !f.dil || !f.mask || !cd || !fg || !has_fg) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t n_fg = 0;
  for (size_t c = 0; c < nc; c++) {
    f.cm[c] = cam_from_studio(&s->cameras[c], 1);
    f.dil[c] = hfc_hull_mask_dilated(hull, c);
    f.mask[c] = hfc_hull_mask(hull, c);
    if (hfc_hull_n_foreground(hull, c) > 0) {
      fg[n_fg++] = c;
      has_fg[c] = 1;
    }
  }
  if (n_fg == 0) { /* the actor is not in the studio: an empty cloud */
    hfc_info("frame %06lld: every mask is empty; writing an empty cloud", (long long)frame);
    rc = hfc_mesh_create(0, 0, 0, HFC_MESH_NORMALS | HFC_MESH_COLORS, out);
    goto out;
  }
  if (n_fg == 1) {
    char path[4096];
    HFC_CHECK_GOTO(rc, hfc_studio_path(s, masks_subdir, fg[0], frame, ".png", path, sizeof path),
                   out);
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                  "%s: frame %06lld shows the actor in this camera only (%s); multi-view "
                  "reconstruction needs at least 2",
                  path, (long long)frame, s->cameras[fg[0]].name);
  }
  /* Cells seen by few cameras (below the floor, beside the ring's common view) are not carved
   * by the others; requiring half of the cameras that see the actor removes those phantoms. */
  f.min_views = o->hull_views > 0 ? o->hull_views : (int)((n_fg + 1) / 2);
  if (f.min_views < 2) f.min_views = 2;
  HFC_CHECK_GOTO(rc, hull_region(&f, fg, n_fg), out);
  HFC_CHECK_GOTO(rc, hull_build(&f, o->voxel, &g), out);
  for (size_t c = 0; c < nc; c++) {
    HFC_CHECK_GOTO(rc, hfc_studio_read_rgb(s, "images", c, frame, &cd[c].rgb), out);
    HFC_CHECK_GOTO(rc, make_levels(&cd[c], &s->cameras[c], f.dil[c]), out);
    level_ranges(&cd[c].full, &g);
  }
  if (engine == HFC_MVS_HULL) {
    rc = hull_points(&f, &g, cd, out);
    goto out;
  }
  for (size_t r = 0; r < nc; r++) {
    if (!has_fg[r]) continue;
    level_ranges(&cd[r].half, &g);
  }
  for (size_t r = 0; r < nc; r++) {
    size_t pc[16];
    partner Ph[16], Pf[16];
    if (!has_fg[r]) continue;
    int np = pick_partners(&f, has_fg, r, o, pc);
    if (np == 0) {
      memset(cd[r].full.depth, 0, sizeof(float) * (size_t)cd[r].full.w * cd[r].full.h);
      continue;
    }
    for (int k = 0; k < np; k++) {
      make_partner(&cd[r].half, &cd[pc[k]].half, &Ph[k]);
      make_partner(&cd[r].full, &cd[pc[k]].full, &Pf[k]);
    }
    HFC_CHECK_GOTO(rc, depth_coarse(&cd[r].half, Ph, np, o), out);
    HFC_CHECK_GOTO(rc, depth_fine(&cd[r].full, &cd[r].half, Pf, np, o), out);
    HFC_CHECK_GOTO(rc, depth_refine(&cd[r].full, &cd[r].half, Pf, np, o), out);
    depth_normals(&cd[r]);
    if (hfc_log_get_level() >= HFC_LOG_DEBUG) {
      size_t nr = 0, nh = 0, nf = 0, nhr = 0;
      for (size_t i = 0; i < (size_t)cd[r].full.w * cd[r].full.h; i++)
        nr += cd[r].full.zmax[i] > 0, nf += cd[r].full.depth[i] > 0;
      for (size_t i = 0; i < (size_t)cd[r].half.w * cd[r].half.h; i++)
        nhr += cd[r].half.zmax[i] > 0, nh += cd[r].half.depth[i] > 0;
      hfc_debug("%s: %d partners; half resolution %zu of %zu pixels with a depth; full %zu of %zu",
                s->cameras[r].name, np, nh, nhr, nf, nr);
    }
  }
  rc = fuse(&f, cd, o, out);
out:
  if (cd)
    for (size_t c = 0; c < nc; c++) cam_data_free(&cd[c]);
  free(cd);
  free(g.occ);
  free(f.cm);
  free(f.dil);
  free(f.mask);
  free(fg);
  free(has_fg);
  hfc_hull_free(hull);
  return rc;
}
