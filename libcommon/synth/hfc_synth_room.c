/* The studio room: a green floor (y = 0) inside a cylindrical green cyclorama wall, unevenly
 * lit, with the actor's soft shadow on the floor, and the camera ring that looks at it.
 *
 * The room is a 3D scene rather than a 2D backdrop, so that every camera sees the same wall
 * blotches and the same floor shadow from its own viewpoint (as in a real studio, and as
 * multi-view methods expect). Each camera's view of the static room is ray-cast once
 * (2x2 samples per pixel); per frame only the shadow changes, looked up at the floor point of
 * each floor pixel. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "synth/hfc_synth_internal.h"

#define WALL_MARGIN 1.5 /* wall radius = camera radius + this (metres) */
#define SHADOW_N 256
#define SHADOW_EXTENT 2.56 /* grid over [-extent, extent]^2: 2 cm cells */

static void normalize3(double v[3]) {
  double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0)
    for (int i = 0; i < 3; i++) v[i] /= n;
}

static void cross3(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

void hfc_synth_camera_ring(const hfc_synth_opts *o, const double target[3],
                           hfc_synth_camera *cams) {
  double f = o->focal_px;
  if (f <= 0) {
    /* Fit ~1.9 m of height (actor plus margin for raised arms) into the image at the distance
     * of the ring. */
    double dy = o->cam_height - target[1];
    double dist = sqrt(o->radius * o->radius + dy * dy);
    f = 0.5 * o->height * dist / 0.95;
  }
  for (int k = 0; k < o->n_cameras; k++) {
    hfc_synth_camera *c = &cams[k];
    double phi = 2.0 * M_PI * k / o->n_cameras;
    double C[3] = {target[0] + o->radius * sin(phi), o->cam_height, target[2] + o->radius * cos(phi)};
    double fwd[3] = {target[0] - C[0], target[1] - C[1], target[2] - C[2]};
    double up[3] = {0, 1, 0}, right[3], down[3];
    normalize3(fwd);
    cross3(fwd, up, right);
    normalize3(right);
    cross3(fwd, right, down);
    for (int i = 0; i < 3; i++) {
      c->R[i] = right[i];
      c->R[3 + i] = down[i];
      c->R[6 + i] = fwd[i];
    }
    for (int r = 0; r < 3; r++)
      c->t[r] = -(c->R[3 * r] * C[0] + c->R[3 * r + 1] * C[1] + c->R[3 * r + 2] * C[2]);
    c->fx = c->fy = f;
    c->cx = 0.5 * o->width;
    c->cy = 0.5 * o->height;
    c->width = o->width;
    c->height = o->height;
  }
}

int hfc_synth_camera_project(const hfc_synth_camera *c, const double X[3], double uv[2]) {
  double Xc[3];
  for (int r = 0; r < 3; r++)
    Xc[r] = c->R[3 * r] * X[0] + c->R[3 * r + 1] * X[1] + c->R[3 * r + 2] * X[2] + c->t[r];
  if (Xc[2] <= 1e-9) return 1;
  uv[0] = c->fx * Xc[0] / Xc[2] + c->cx;
  uv[1] = c->fy * Xc[1] / Xc[2] + c->cy;
  return 0;
}

/* Camera centre and the world direction of the ray through pixel position (u, v). */
static void pixel_ray(const hfc_synth_camera *c, double u, double v, double C[3], double d[3]) {
  double rc[3] = {(u - c->cx) / c->fx, (v - c->cy) / c->fy, 1.0};
  for (int i = 0; i < 3; i++) {
    C[i] = -(c->R[i] * c->t[0] + c->R[3 + i] * c->t[1] + c->R[6 + i] * c->t[2]);
    d[i] = c->R[i] * rc[0] + c->R[3 + i] * rc[1] + c->R[6 + i] * rc[2];
  }
  normalize3(d);
}

static double smoothstep(double a, double b, double x) {
  double t = (x - a) / (b - a);
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return t * t * (3 - 2 * t);
}

/* Shade of the room along one ray: 1 when it hits the floor (floor point in *hx, *hz). */
static int room_color(uint64_t seed, double wall_r, const double C[3], const double d[3],
                      double gain, double rgb[3], double *hx, double *hz) {
  double s_floor = d[1] < -1e-9 ? -C[1] / d[1] : INFINITY;
  /* Wall: |C.xz + s d.xz| = wall_r, the far root (the camera is inside). */
  double a = d[0] * d[0] + d[2] * d[2], b = 2 * (C[0] * d[0] + C[2] * d[2]);
  double cc = C[0] * C[0] + C[2] * C[2] - wall_r * wall_r;
  double s_wall = INFINITY;
  if (a > 1e-12) s_wall = (-b + sqrt(fmax(0.0, b * b - 4 * a * cc))) / (2 * a);
  int floor_hit = s_floor < s_wall;
  double s = floor_hit ? s_floor : s_wall;
  double P[3] = {C[0] + s * d[0], C[1] + s * d[1], C[2] + s * d[2]};
  double blot = 0.10 * hfc__vnoise3(seed, P[0] * 0.8, P[1] * 0.8, P[2] * 0.8) +
                0.04 * hfc__vnoise3(seed + 1, P[0] * 3.1, P[1] * 3.1, P[2] * 3.1);
  if (floor_hit) {
    double r = sqrt(P[0] * P[0] + P[2] * P[2]);
    /* Darker, bluer green; brighter in the middle under the key light, a cove near the wall. */
    double light = 0.78 + 0.22 * exp(-r * r / 8.0) + blot;
    double cove = smoothstep(wall_r - 0.5, wall_r, r);
    light *= 1.0 - 0.15 * cove;
    rgb[0] = 0.10 * light;
    rgb[1] = 0.43 * light;
    rgb[2] = 0.20 * light;
    *hx = P[0];
    *hz = P[2];
  } else {
    /* Brightest around 1.5 m, falling off to the top and into the cove; a vertical seam. */
    double y = P[1];
    double light = 0.82 + 0.18 * exp(-(y - 1.5) * (y - 1.5) / 3.0) + blot;
    light *= 1.0 - 0.12 * (1.0 - smoothstep(0.0, 0.4, y));
    double ang = atan2(P[0], P[2]);
    double seam = fmod(ang * wall_r + 100.0 * 1.2, 1.2); /* every 1.2 m */
    if (seam < 0.012) light *= 0.9;
    rgb[0] = 0.16 * light;
    rgb[1] = 0.58 * light;
    rgb[2] = 0.20 * light;
  }
  for (int i = 0; i < 3; i++) rgb[i] *= gain;
  return floor_hit;
}

int hfc__backdrop_create(const hfc_synth_opts *o, const hfc_synth_camera *cam, int cam_idx,
                         hfc__backdrop *out) {
  memset(out, 0, sizeof *out);
  int w = cam->width, h = cam->height;
  size_t n = (size_t)w * h;
  out->rgb = hfc_malloc_array(3 * n, sizeof(float));
  out->floor_xz = hfc_malloc_array(2 * n, sizeof(float));
  if (!out->rgb || !out->floor_xz) {
    hfc__backdrop_clear(out);
    return HFC_ENOMEM;
  }
  out->width = w;
  out->height = h;
  uint64_t wall_seed = hfc__hash(o->seed, HFC__TAG_WALL, 0, 0);
  hfc__rng r;
  hfc__rng_init(&r, o->seed, HFC__TAG_WALL, 1, (uint64_t)cam_idx);
  double gain = hfc__rng_range(&r, 0.95, 1.05); /* per-camera exposure */
  double wall_r = o->radius + WALL_MARGIN;
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      double acc[3] = {0, 0, 0}, C[3], d[3], rgb[3], hx = 0, hz = 0;
      for (int sy = 0; sy < 2; sy++)
        for (int sx = 0; sx < 2; sx++) {
          pixel_ray(cam, x + 0.25 + 0.5 * sx, y + 0.25 + 0.5 * sy, C, d);
          room_color(wall_seed, wall_r, C, d, gain, rgb, &hx, &hz);
          for (int i = 0; i < 3; i++) acc[i] += 0.25 * rgb[i];
        }
      size_t i = (size_t)y * w + x;
      for (int c = 0; c < 3; c++) out->rgb[3 * i + c] = (float)acc[c];
      pixel_ray(cam, x + 0.5, y + 0.5, C, d);
      if (room_color(wall_seed, wall_r, C, d, gain, rgb, &hx, &hz)) {
        out->floor_xz[2 * i] = (float)hx;
        out->floor_xz[2 * i + 1] = (float)hz;
      } else {
        out->floor_xz[2 * i] = out->floor_xz[2 * i + 1] = NAN;
      }
    }
  return HFC_OK;
}

void hfc__backdrop_clear(hfc__backdrop *b) {
  if (!b) return;
  free(b->rgb);
  free(b->floor_xz);
  memset(b, 0, sizeof *b);
}

int hfc__shadow_build(const float *points, size_t n_points, hfc__shadow *out) {
  memset(out, 0, sizeof *out);
  int n = SHADOW_N;
  float *grid = hfc_calloc_array((size_t)n * n, sizeof *grid);
  float *tmp = hfc_calloc_array((size_t)n * n, sizeof *tmp);
  if (!grid || !tmp) {
    free(grid);
    free(tmp);
    return HFC_ENOMEM;
  }
  /* Key light from above, a little to the front right: points drop along -L to the floor. */
  const double L[3] = {0.22, 1.0, 0.16};
  double cell = 2 * SHADOW_EXTENT / n;
  for (size_t i = 0; i < n_points; i++) {
    double y = points[3 * i + 1];
    if (y < 0) y = 0;
    double qx = points[3 * i] - L[0] * y / L[1], qz = points[3 * i + 2] - L[2] * y / L[1];
    int gx = (int)floor((qx + SHADOW_EXTENT) / cell), gz = (int)floor((qz + SHADOW_EXTENT) / cell);
    if (gx < 0 || gz < 0 || gx >= n || gz >= n) continue;
    grid[(size_t)gz * n + gx] += 0.5f;
  }
  for (size_t i = 0; i < (size_t)n * n; i++) grid[i] = grid[i] > 1 ? 1 : grid[i];
  /* Soft penumbra: separable Gaussian of sigma = 3 cells (6 cm), clamped borders. */
  const int R = 9;
  float k[2 * 9 + 1], ks = 0;
  for (int i = -R; i <= R; i++) ks += (k[i + R] = (float)exp(-0.5 * i * i / 9.0));
  for (int i = 0; i <= 2 * R; i++) k[i] /= ks;
  for (int z = 0; z < n; z++)
    for (int x = 0; x < n; x++) {
      float a = 0;
      for (int i = -R; i <= R; i++) {
        int xx = x + i < 0 ? 0 : (x + i >= n ? n - 1 : x + i);
        a += k[i + R] * grid[(size_t)z * n + xx];
      }
      tmp[(size_t)z * n + x] = a;
    }
  for (int z = 0; z < n; z++)
    for (int x = 0; x < n; x++) {
      float a = 0;
      for (int i = -R; i <= R; i++) {
        int zz = z + i < 0 ? 0 : (z + i >= n ? n - 1 : z + i);
        a += k[i + R] * tmp[(size_t)zz * n + x];
      }
      a *= 1.6f;
      grid[(size_t)z * n + x] = a > 1 ? 1 : a;
    }
  free(tmp);
  out->n = n;
  out->extent = SHADOW_EXTENT;
  out->dark = grid;
  return HFC_OK;
}

void hfc__shadow_clear(hfc__shadow *s) {
  if (!s) return;
  free(s->dark);
  memset(s, 0, sizeof *s);
}

static float shadow_at(const hfc__shadow *s, double x, double z) {
  double cell = 2 * s->extent / s->n;
  double gx = (x + s->extent) / cell - 0.5, gz = (z + s->extent) / cell - 0.5;
  if (gx < 0 || gz < 0 || gx >= s->n - 1 || gz >= s->n - 1) return 0;
  int ix = (int)gx, iz = (int)gz;
  double fx = gx - ix, fz = gz - iz;
  const float *g = s->dark + (size_t)iz * s->n + ix;
  return (float)((1 - fz) * ((1 - fx) * g[0] + fx * g[1]) +
                 fz * ((1 - fx) * g[s->n] + fx * g[s->n + 1]));
}

int hfc__backdrop_render(const hfc__backdrop *b, const hfc__shadow *shadow, hfc_image **out) {
  HFC_FORWARD_IF_ERROR(hfc_image_create(b->width, b->height, 3, HFC_PIXEL_F32, out));
  float *p = (*out)->data;
  size_t n = (size_t)b->width * b->height;
  memcpy(p, b->rgb, 3 * n * sizeof(float));
  if (!shadow || !shadow->dark) return HFC_OK;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) {
    float x = b->floor_xz[2 * i];
    if (isnan(x)) continue;
    float f = 1.0f - 0.6f * shadow_at(shadow, x, b->floor_xz[2 * i + 1]);
    for (int c = 0; c < 3; c++) p[3 * i + c] *= f;
  }
  return HFC_OK;
}
