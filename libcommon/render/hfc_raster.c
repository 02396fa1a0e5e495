/* Z-buffer rasteriser. Outline of hfc_raster_draw:
 *  1. every vertex to camera coordinates (parallel over vertices);
 *  2. triangle setup (parallel over triangles): a triangle in front of the near plane and
 *     inside the guard band is projected, snapped to 1/256 px and stored in its own slot; one
 *     that crosses a plane is marked and clipped afterwards in triangle order (Sutherland-
 *     Hodgman against the near plane and the four guard planes, fan-triangulated), so the slots
 *     and their order never depend on the thread count;
 *  3. binning into bands of BAND rows (serial, triangle order);
 *  4. rasterisation per band (parallel over bands, triangles in order within a band): exact
 *     integer edge functions with the top-left rule, depth 1/z interpolated linearly in screen
 *     space, nearest wins, ties to the smaller triangle index;
 *  5. resolve (parallel over rows): depth and perspective-correct barycentrics by intersecting
 *     the pixel centre's ray with the original triangle (Moller-Trumbore), then attributes. */
#include "render/hfc_raster.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"

#define SUBPIX 256.0
#define BAND 16

typedef struct rtri {
  int64_t x[3], y[3]; /* snapped screen positions, 1/256 px */
  double iz[3];       /* 1 / camera z */
  int64_t area;       /* twice the signed area, > 0 */
  int32_t px0, px1, py0, py1; /* inclusive pixel bounds inside the image */
  int32_t id;                 /* triangle index, -1 for an empty slot */
} rtri;

struct hfc_raster {
  int w, h;
  size_t n_pix;
  int32_t *ids;
  double *zbuf;
  float *depth, *bary, *nrm, *uv;
  uint16_t *count;
  int count_on;
  /* grow-only per-mesh buffers */
  double *xc;
  size_t xc_cap;
  rtri *tris;
  size_t tris_cap, n_tris;
  uint8_t *clip;
  size_t clip_cap;
  int n_bands;
  uint32_t *bin_start; /* [n_bands + 1] */
  uint32_t *bin_fill;  /* [n_bands] */
  uint32_t *bin_items;
  size_t bin_cap;
};

int hfc_raster_camera_from_intrinsics(const hfc_intrinsics *K, const double R[9],
                                      const double t[3], double znear, const char *label,
                                      hfc_raster_camera *out) {
  for (int i = 0; i < 5; i++)
    HFC_RETURN_ERROR_IF(K->dist[i] != 0.0, HFC_EUNSUPPORTED,
                        "%s: lens distortion is not supported by the rasteriser (undistort first)",
                        label);
  HFC_RETURN_ERROR_IF(!(K->fx > 0 && K->fy > 0 && isfinite(K->fx) && isfinite(K->fy) &&
                        isfinite(K->cx) && isfinite(K->cy)),
                      HFC_EINVAL, "%s: invalid focal length or principal point", label);
  HFC_RETURN_ERROR_IF(!(znear > 0 && isfinite(znear)), HFC_EINVAL,
                      "%s: near plane %g is not positive", label, znear);
  out->fx = K->fx;
  out->fy = K->fy;
  out->cx = K->cx;
  out->cy = K->cy;
  memcpy(out->R, R, sizeof out->R);
  memcpy(out->t, t, sizeof out->t);
  out->znear = znear;
  return 0;
}

hfc_raster_camera hfc_raster_camera_scaled(const hfc_raster_camera *cam, int s) {
  hfc_raster_camera c = *cam;
  c.fx *= s;
  c.fy *= s;
  c.cx *= s;
  c.cy *= s;
  return c;
}

static int cam_check(const hfc_raster_camera *c, const char *label) {
  int ok = c->fx > 0 && c->fy > 0 && isfinite(c->fx) && isfinite(c->fy) && isfinite(c->cx) &&
           isfinite(c->cy) && c->znear > 0 && isfinite(c->znear);
  for (int i = 0; i < 9; i++) ok = ok && isfinite(c->R[i]);
  for (int i = 0; i < 3; i++) ok = ok && isfinite(c->t[i]);
  HFC_RETURN_ERROR_IF(!ok, HFC_EINVAL, "%s: invalid camera (focal length, pose or near plane)",
                      label);
  return 0;
}

static inline void vpos(const hfc_raster_mesh *m, size_t i, double p[3]) {
  if (m->positions_d) {
    p[0] = m->positions_d[3 * i];
    p[1] = m->positions_d[3 * i + 1];
    p[2] = m->positions_d[3 * i + 2];
  } else {
    p[0] = m->positions[3 * i];
    p[1] = m->positions[3 * i + 1];
    p[2] = m->positions[3 * i + 2];
  }
}

int hfc_raster_mesh_check(const hfc_raster_mesh *m, const char *label) {
  HFC_RETURN_ERROR_IF(!m, HFC_EINVAL, "%s: no mesh", label);
  HFC_RETURN_ERROR_IF((m->positions != NULL) == (m->positions_d != NULL), HFC_EINVAL,
                      "%s: exactly one of float and double positions must be given", label);
  HFC_RETURN_ERROR_IF(m->n_triangles > 0 && !m->triangles, HFC_EINVAL, "%s: no triangles",
                      label);
  HFC_RETURN_ERROR_IF(m->n_vertices > UINT32_MAX || m->n_triangles > INT32_MAX / 2, HFC_ERANGE,
                      "%s: too many vertices or triangles", label);
  for (size_t i = 0; i < m->n_vertices; i++) {
    double p[3];
    vpos(m, i, p);
    HFC_RETURN_ERROR_IF(!(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2])), HFC_ERANGE,
                        "%s: vertex %zu is not finite", label, i);
  }
  for (size_t i = 0; i < 3 * m->n_triangles; i++)
    HFC_RETURN_ERROR_IF(m->triangles[i] >= m->n_vertices, HFC_ERANGE,
                        "%s: triangle %zu has vertex index %u out of range (%zu vertices)", label,
                        i / 3, m->triangles[i], m->n_vertices);
  return 0;
}

int hfc_raster_mesh_from_mesh(const hfc_mesh *m, const char *label, hfc_raster_mesh *out) {
  memset(out, 0, sizeof *out);
  for (size_t f = 0; f < m->n_faces; f++)
    HFC_RETURN_ERROR_IF(hfc_mesh_face_size(m, f) != 3, HFC_EINVAL,
                        "%s: face %zu has %u corners; triangulate the mesh first", label, f,
                        hfc_mesh_face_size(m, f));
  out->n_vertices = m->n_vertices;
  out->positions = m->positions;
  out->n_triangles = m->n_faces;
  out->triangles = m->face_vertices;
  out->normals = m->normals;
  out->uvs = m->uvs;
  return 0;
}

int hfc_raster_create(int width, int height, hfc_raster **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(width < 1 || height < 1 || width > HFC_IMAGE_MAX_DIM ||
                          height > HFC_IMAGE_MAX_DIM,
                      HFC_ERANGE, "rasteriser size %dx%d out of range (1..%d)", width, height,
                      HFC_IMAGE_MAX_DIM);
  hfc_raster *r = hfc_calloc_array(1, sizeof *r);
  if (!r) return HFC_ENOMEM;
  r->w = width;
  r->h = height;
  r->n_pix = (size_t)width * (size_t)height;
  r->n_bands = (height + BAND - 1) / BAND;
  HFC_NEW_ARRAY(r->ids, r->n_pix);
  HFC_NEW_ARRAY(r->zbuf, r->n_pix);
  HFC_NEW_ARRAY(r->depth, r->n_pix);
  r->bary = hfc_malloc_array(r->n_pix, 3 * sizeof(float));
  r->nrm = hfc_malloc_array(r->n_pix, 3 * sizeof(float));
  r->uv = hfc_malloc_array(r->n_pix, 2 * sizeof(float));
  HFC_NEW_ARRAY(r->bin_start, (size_t)r->n_bands + 1);
  HFC_NEW_ARRAY(r->bin_fill, (size_t)r->n_bands);
  if (!r->ids || !r->zbuf || !r->depth || !r->bary || !r->nrm || !r->uv || !r->bin_start ||
      !r->bin_fill) {
    hfc_raster_free(r);
    return HFC_ENOMEM;
  }
  for (size_t i = 0; i < r->n_pix; i++) {
    r->ids[i] = -1;
    r->zbuf[i] = INFINITY;
    r->depth[i] = INFINITY;
  }
  memset(r->bary, 0, r->n_pix * 3 * sizeof(float));
  memset(r->nrm, 0, r->n_pix * 3 * sizeof(float));
  memset(r->uv, 0, r->n_pix * 2 * sizeof(float));
  *out = r;
  return 0;
}

void hfc_raster_free(hfc_raster *r) {
  if (!r) return;
  free(r->ids);
  free(r->zbuf);
  free(r->depth);
  free(r->bary);
  free(r->nrm);
  free(r->uv);
  free(r->count);
  free(r->xc);
  free(r->tris);
  free(r->clip);
  free(r->bin_start);
  free(r->bin_fill);
  free(r->bin_items);
  free(r);
}

int hfc_raster_width(const hfc_raster *r) { return r->w; }
int hfc_raster_height(const hfc_raster *r) { return r->h; }
void hfc_raster_set_count_coverage(hfc_raster *r, int on) { r->count_on = on; }
const int32_t *hfc_raster_triangle_ids(const hfc_raster *r) { return r->ids; }
const float *hfc_raster_depth(const hfc_raster *r) { return r->depth; }
const float *hfc_raster_barycentrics(const hfc_raster *r) { return r->bary; }
const float *hfc_raster_normals(const hfc_raster *r) { return r->nrm; }
const float *hfc_raster_uvs(const hfc_raster *r) { return r->uv; }
const uint16_t *hfc_raster_coverage(const hfc_raster *r) { return r->count_on ? r->count : NULL; }

/* Grows *p to hold n elements of size sz; keeps the old block on failure. */
static int grow(void **p, size_t *cap, size_t n, size_t sz) {
  if (n <= *cap) return 0;
  size_t nc = n + n / 2 + 16;
  void *q = hfc_realloc_array(*p, nc, sz);
  if (!q) return HFC_ENOMEM;
  *p = q;
  *cap = nc;
  return 0;
}

/* Planes of the clip volume as a . (x, y, z) + b >= 0 in camera coordinates: the near plane
 * and the guard band [-G, w + G] x [-G, h + G] in pixels. */
typedef struct clipvol {
  double a[5][4];
} clipvol;

static void make_clipvol(const hfc_raster *r, const hfc_raster_camera *c, clipvol *v) {
  double G = (double)(r->w > r->h ? r->w : r->h);
  double P[5][4] = {{0, 0, 1, -c->znear},
                    {c->fx, 0, c->cx + G, 0},
                    {-c->fx, 0, r->w + G - c->cx, 0},
                    {0, c->fy, c->cy + G, 0},
                    {0, -c->fy, r->h + G - c->cy, 0}};
  memcpy(v->a, P, sizeof P);
}

static inline double plane_dist(const double *a, const double *p) {
  return a[0] * p[0] + a[1] * p[1] + a[2] * p[2] + a[3];
}

static inline int lex_less(const double *a, const double *b) {
  if (a[0] != b[0]) return a[0] < b[0];
  if (a[1] != b[1]) return a[1] < b[1];
  return a[2] < b[2];
}

/* Point where segment pq crosses the plane. Computed from the endpoints in a canonical order
 * so that the two triangles sharing an edge get bit-identical points (no crack at the cut). */
static void cut(const double *pl, const double *p, const double *q, double *o) {
  if (lex_less(q, p)) {
    const double *s = p;
    p = q;
    q = s;
  }
  double dp = plane_dist(pl, p), dq = plane_dist(pl, q);
  double t = dp / (dp - dq);
  for (int k = 0; k < 3; k++) o[k] = p[k] + t * (q[k] - p[k]);
}

/* Projects camera-space points and stores one screen triangle; 0 when it covers no pixel. */
static int setup_tri(const hfc_raster *r, const hfc_raster_camera *c, const double *P0,
                     const double *P1, const double *P2, int32_t id, rtri *o) {
  const double *P[3] = {P0, P1, P2};
  for (int k = 0; k < 3; k++) {
    double iz = 1.0 / P[k][2];
    o->x[k] = llround((c->fx * P[k][0] * iz + c->cx) * SUBPIX);
    o->y[k] = llround((c->fy * P[k][1] * iz + c->cy) * SUBPIX);
    o->iz[k] = iz;
  }
  int64_t area = (o->x[1] - o->x[0]) * (o->y[2] - o->y[0]) - (o->y[1] - o->y[0]) * (o->x[2] - o->x[0]);
  if (area == 0) return 0;
  if (area < 0) {
    int64_t tx = o->x[1], ty = o->y[1];
    double tz = o->iz[1];
    o->x[1] = o->x[2];
    o->y[1] = o->y[2];
    o->iz[1] = o->iz[2];
    o->x[2] = tx;
    o->y[2] = ty;
    o->iz[2] = tz;
    area = -area;
  }
  o->area = area;
  int64_t minx = o->x[0], maxx = o->x[0], miny = o->y[0], maxy = o->y[0];
  for (int k = 1; k < 3; k++) {
    if (o->x[k] < minx) minx = o->x[k];
    if (o->x[k] > maxx) maxx = o->x[k];
    if (o->y[k] < miny) miny = o->y[k];
    if (o->y[k] > maxy) maxy = o->y[k];
  }
  /* pixel px has its centre at px * 256 + 128 */
  const int64_t S = (int64_t)SUBPIX, H = S / 2;
  int64_t px0 = minx - H >= 0 ? (minx - H + S - 1) / S : -((H - minx) / S);
  int64_t px1 = maxx - H >= 0 ? (maxx - H) / S : -((H - maxx + S - 1) / S);
  int64_t py0 = miny - H >= 0 ? (miny - H + S - 1) / S : -((H - miny) / S);
  int64_t py1 = maxy - H >= 0 ? (maxy - H) / S : -((H - maxy + S - 1) / S);
  if (px0 < 0) px0 = 0;
  if (py0 < 0) py0 = 0;
  if (px1 > r->w - 1) px1 = r->w - 1;
  if (py1 > r->h - 1) py1 = r->h - 1;
  if (px0 > px1 || py0 > py1) return 0;
  o->px0 = (int32_t)px0;
  o->px1 = (int32_t)px1;
  o->py0 = (int32_t)py0;
  o->py1 = (int32_t)py1;
  o->id = id;
  return 1;
}

/* Clips a triangle against the clip volume and appends its fan to r->tris. */
static int clip_append(hfc_raster *r, const hfc_raster_camera *c, const clipvol *v,
                       const double *A, const double *B, const double *C, int32_t id) {
  double buf[2][9][3];
  int n = 3, cur = 0;
  memcpy(buf[0][0], A, 3 * sizeof(double));
  memcpy(buf[0][1], B, 3 * sizeof(double));
  memcpy(buf[0][2], C, 3 * sizeof(double));
  for (int pl = 0; pl < 5 && n > 0; pl++) {
    const double *a = v->a[pl];
    int m = 0;
    for (int i = 0; i < n; i++) {
      const double *p = buf[cur][i], *q = buf[cur][(i + 1) % n];
      double dp = plane_dist(a, p), dq = plane_dist(a, q);
      if (dp >= 0) memcpy(buf[1 - cur][m++], p, 3 * sizeof(double));
      if ((dp >= 0) != (dq >= 0)) cut(a, p, q, buf[1 - cur][m++]);
    }
    n = m;
    cur = 1 - cur;
  }
  for (int i = 1; i + 1 < n; i++) {
    HFC_FORWARD_IF_ERROR(grow((void **)&r->tris, &r->tris_cap, r->n_tris + 1, sizeof(rtri)));
    if (setup_tri(r, c, buf[cur][0], buf[cur][i], buf[cur][i + 1], id, &r->tris[r->n_tris]))
      r->n_tris++;
  }
  return 0;
}

static inline int top_left(int64_t ax, int64_t ay, int64_t bx, int64_t by) {
  int64_t dx = bx - ax, dy = by - ay;
  return dy < 0 || (dy == 0 && dx > 0);
}

static void raster_tri(hfc_raster *r, const rtri *t, int y_lo, int y_hi) {
  const int64_t S = (int64_t)SUBPIX, H = S / 2;
  int y0 = t->py0 > y_lo ? t->py0 : y_lo, y1 = t->py1 < y_hi ? t->py1 : y_hi;
  if (y0 > y1) return;
  /* edge k is opposite vertex k: (k+1) -> (k+2) */
  int64_t ex[3], ey[3], e0[3], bias[3];
  int64_t qx = (int64_t)t->px0 * S + H, qy = (int64_t)y0 * S + H;
  for (int k = 0; k < 3; k++) {
    int a = (k + 1) % 3, b = (k + 2) % 3;
    int64_t dx = t->x[b] - t->x[a], dy = t->y[b] - t->y[a];
    ex[k] = -dy * S;
    ey[k] = dx * S;
    e0[k] = dx * (qy - t->y[a]) - dy * (qx - t->x[a]);
    bias[k] = top_left(t->x[a], t->y[a], t->x[b], t->y[b]) ? 0 : -1;
  }
  double inv_area = 1.0 / (double)t->area;
  for (int y = y0; y <= y1; y++) {
    int64_t E0 = e0[0], E1 = e0[1], E2 = e0[2];
    size_t row = (size_t)y * (size_t)r->w;
    for (int x = t->px0; x <= t->px1; x++) {
      if (E0 + bias[0] >= 0 && E1 + bias[1] >= 0 && E2 + bias[2] >= 0) {
        size_t p = row + (size_t)x;
        double iz = ((double)E0 * t->iz[0] + (double)E1 * t->iz[1] + (double)E2 * t->iz[2]) *
                    inv_area;
        double z = 1.0 / iz;
        if (z < r->zbuf[p] || (z == r->zbuf[p] && t->id < r->ids[p])) {
          r->zbuf[p] = z;
          r->ids[p] = t->id;
        }
        if (r->count_on && r->count[p] < UINT16_MAX) r->count[p]++;
      }
      E0 += ex[0];
      E1 += ex[1];
      E2 += ex[2];
    }
    e0[0] += ey[0];
    e0[1] += ey[1];
    e0[2] += ey[2];
  }
}

static void resolve_pixel(hfc_raster *r, const hfc_raster_mesh *m, const hfc_raster_camera *c,
                          size_t p, int x, int y) {
  int32_t id = r->ids[p];
  float *bo = r->bary + 3 * p, *no = r->nrm + 3 * p, *uo = r->uv + 2 * p;
  if (id < 0) {
    r->depth[p] = INFINITY;
    bo[0] = bo[1] = bo[2] = 0;
    no[0] = no[1] = no[2] = 0;
    uo[0] = uo[1] = 0;
    return;
  }
  const uint32_t *tv = m->triangles + 3 * (size_t)id;
  const double *P0 = r->xc + 3 * (size_t)tv[0], *P1 = r->xc + 3 * (size_t)tv[1],
               *P2 = r->xc + 3 * (size_t)tv[2];
  double d[3] = {(x + 0.5 - c->cx) / c->fx, (y + 0.5 - c->cy) / c->fy, 1.0};
  double e1[3], e2[3], T[3], Pv[3], Q[3];
  for (int k = 0; k < 3; k++) {
    e1[k] = P1[k] - P0[k];
    e2[k] = P2[k] - P0[k];
    T[k] = -P0[k];
  }
  Pv[0] = d[1] * e2[2] - d[2] * e2[1];
  Pv[1] = d[2] * e2[0] - d[0] * e2[2];
  Pv[2] = d[0] * e2[1] - d[1] * e2[0];
  double det = e1[0] * Pv[0] + e1[1] * Pv[1] + e1[2] * Pv[2];
  double b[3], z;
  if (det != 0 && isfinite(det)) {
    double inv = 1.0 / det;
    b[1] = (T[0] * Pv[0] + T[1] * Pv[1] + T[2] * Pv[2]) * inv;
    Q[0] = T[1] * e1[2] - T[2] * e1[1];
    Q[1] = T[2] * e1[0] - T[0] * e1[2];
    Q[2] = T[0] * e1[1] - T[1] * e1[0];
    b[2] = (d[0] * Q[0] + d[1] * Q[1] + d[2] * Q[2]) * inv;
    z = (e2[0] * Q[0] + e2[1] * Q[1] + e2[2] * Q[2]) * inv;
    b[0] = 1.0 - b[1] - b[2];
  } else {
    b[0] = b[1] = b[2] = 1.0 / 3.0;
    z = r->zbuf[p];
  }
  double s = 0;
  for (int k = 0; k < 3; k++) {
    if (!(b[k] > 0)) b[k] = 0;
    s += b[k];
  }
  if (s > 0) {
    for (int k = 0; k < 3; k++) b[k] /= s;
  } else {
    b[0] = b[1] = b[2] = 1.0 / 3.0;
  }
  if (!(z > 0) || !isfinite(z)) z = r->zbuf[p];
  r->depth[p] = (float)z;
  for (int k = 0; k < 3; k++) bo[k] = (float)b[k];
  if (m->normals) {
    double n[3] = {0, 0, 0};
    for (int k = 0; k < 3; k++)
      for (int j = 0; j < 3; j++) n[j] += b[k] * m->normals[3 * (size_t)tv[k] + j];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double il = l > 0 ? 1.0 / l : 0.0;
    for (int j = 0; j < 3; j++) no[j] = (float)(n[j] * il);
  } else {
    no[0] = no[1] = no[2] = 0;
  }
  if (m->corner_uvs) {
    const float *cu = m->corner_uvs + 6 * (size_t)id;
    uo[0] = (float)(b[0] * cu[0] + b[1] * cu[2] + b[2] * cu[4]);
    uo[1] = (float)(b[0] * cu[1] + b[1] * cu[3] + b[2] * cu[5]);
  } else if (m->uvs) {
    uo[0] = uo[1] = 0;
    double u = 0, v = 0;
    for (int k = 0; k < 3; k++) {
      u += b[k] * m->uvs[2 * (size_t)tv[k]];
      v += b[k] * m->uvs[2 * (size_t)tv[k] + 1];
    }
    uo[0] = (float)u;
    uo[1] = (float)v;
  } else {
    uo[0] = uo[1] = 0;
  }
}

int hfc_raster_draw(hfc_raster *r, const hfc_raster_mesh *m, const hfc_raster_camera *cam,
                    const char *label) {
  HFC_FORWARD_IF_ERROR(hfc_raster_mesh_check(m, label));
  HFC_FORWARD_IF_ERROR(cam_check(cam, label));
  size_t nv = m->n_vertices, nt = m->n_triangles;
  HFC_FORWARD_IF_ERROR(grow((void **)&r->xc, &r->xc_cap, 3 * nv, sizeof(double)));
  HFC_FORWARD_IF_ERROR(grow((void **)&r->tris, &r->tris_cap, nt, sizeof(rtri)));
  HFC_FORWARD_IF_ERROR(grow((void **)&r->clip, &r->clip_cap, nt, 1));
  if (r->count_on && !r->count) {
    HFC_NEW_ARRAY(r->count, r->n_pix);
    if (!r->count) return HFC_ENOMEM;
  }
  const hfc_raster_camera *c = cam;
  double *xc = r->xc;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < nv; i++) {
    double p[3];
    vpos(m, i, p);
    for (int k = 0; k < 3; k++)
      xc[3 * i + k] = c->R[3 * k] * p[0] + c->R[3 * k + 1] * p[1] + c->R[3 * k + 2] * p[2] + c->t[k];
  }
  clipvol vol;
  make_clipvol(r, c, &vol);
  rtri *tris = r->tris;
  uint8_t *clip = r->clip;
#pragma omp parallel for schedule(static)
  for (size_t t = 0; t < nt; t++) {
    const double *P[3];
    for (int k = 0; k < 3; k++) P[k] = xc + 3 * (size_t)m->triangles[3 * t + k];
    int all_in = 1, all_out_some = 0;
    for (int pl = 0; pl < 5; pl++) {
      int n_out = 0;
      for (int k = 0; k < 3; k++) n_out += plane_dist(vol.a[pl], P[k]) < 0;
      if (n_out) all_in = 0;
      if (n_out == 3) all_out_some = 1;
    }
    clip[t] = 0;
    tris[t].id = -1;
    if (all_out_some) continue;
    if (!all_in) {
      clip[t] = 1;
      continue;
    }
    if (!setup_tri(r, c, P[0], P[1], P[2], (int32_t)t, &tris[t])) tris[t].id = -1;
  }
  r->n_tris = nt;
  for (size_t t = 0; t < nt; t++) {
    if (!clip[t]) continue;
    const uint32_t *tv = m->triangles + 3 * t;
    HFC_FORWARD_IF_ERROR(clip_append(r, c, &vol, r->xc + 3 * (size_t)tv[0],
                                     r->xc + 3 * (size_t)tv[1], r->xc + 3 * (size_t)tv[2],
                                     (int32_t)t));
  }
  tris = r->tris;
  /* binning */
  int nb = r->n_bands;
  memset(r->bin_start, 0, ((size_t)nb + 1) * sizeof(uint32_t));
  size_t total = 0;
  for (size_t i = 0; i < r->n_tris; i++) {
    if (tris[i].id < 0) continue;
    int b0 = tris[i].py0 / BAND, b1 = tris[i].py1 / BAND;
    for (int b = b0; b <= b1; b++) r->bin_start[b + 1]++;
    total += (size_t)(b1 - b0 + 1);
  }
  HFC_RETURN_ERROR_IF(total > UINT32_MAX, HFC_ERANGE, "%s: too many triangles to bin", label);
  HFC_FORWARD_IF_ERROR(grow((void **)&r->bin_items, &r->bin_cap, total, sizeof(uint32_t)));
  for (int b = 0; b < nb; b++) {
    r->bin_start[b + 1] += r->bin_start[b];
    r->bin_fill[b] = r->bin_start[b];
  }
  for (size_t i = 0; i < r->n_tris; i++) {
    if (tris[i].id < 0) continue;
    int b0 = tris[i].py0 / BAND, b1 = tris[i].py1 / BAND;
    for (int b = b0; b <= b1; b++) r->bin_items[r->bin_fill[b]++] = (uint32_t)i;
  }
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < nb; b++) {
    int y_lo = b * BAND, y_hi = y_lo + BAND - 1;
    if (y_hi > r->h - 1) y_hi = r->h - 1;
    size_t p0 = (size_t)y_lo * (size_t)r->w, p1 = (size_t)(y_hi + 1) * (size_t)r->w;
    for (size_t p = p0; p < p1; p++) {
      r->zbuf[p] = INFINITY;
      r->ids[p] = -1;
      if (r->count_on) r->count[p] = 0;
    }
    for (uint32_t k = r->bin_start[b]; k < r->bin_start[b + 1]; k++)
      raster_tri(r, &tris[r->bin_items[k]], y_lo, y_hi);
  }
#pragma omp parallel for schedule(static)
  for (int y = 0; y < r->h; y++)
    for (int x = 0; x < r->w; x++)
      resolve_pixel(r, m, c, (size_t)y * (size_t)r->w + (size_t)x, x, y);
  return 0;
}

int hfc_raster_vertex_flags(const hfc_raster *r, const hfc_raster_mesh *m,
                            const hfc_raster_camera *c, double rel_tol, uint8_t *flags) {
  HFC_RETURN_ERROR_IF(!(rel_tol >= 0 && isfinite(rel_tol)), HFC_EINVAL,
                      "visibility tolerance %g is not a non-negative number", rel_tol);
  HFC_FORWARD_IF_ERROR(hfc_raster_mesh_check(m, "visibility"));
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < m->n_vertices; i++) {
    double p[3], X[3];
    vpos(m, i, p);
    for (int k = 0; k < 3; k++)
      X[k] = c->R[3 * k] * p[0] + c->R[3 * k + 1] * p[1] + c->R[3 * k + 2] * p[2] + c->t[k];
    flags[i] = 0;
    if (!(X[2] >= c->znear)) continue;
    double u = c->fx * X[0] / X[2] + c->cx, v = c->fy * X[1] / X[2] + c->cy;
    if (!(u >= 0 && v >= 0 && u < r->w && v < r->h)) continue;
    int px = (int)u, py = (int)v;
    size_t q = (size_t)py * (size_t)r->w + (size_t)px;
    int32_t id = r->ids[q];
    int vis = id < 0;
    if (!vis && (size_t)id < m->n_triangles) {
      const uint32_t *tv = m->triangles + 3 * (size_t)id;
      vis = tv[0] == i || tv[1] == i || tv[2] == i;
    }
    if (!vis) vis = X[2] <= r->zbuf[q] * (1.0 + rel_tol);
    if (!vis) continue;
    uint8_t f = HFC_RASTER_VISIBLE;
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++) {
        int xx = px + dx, yy = py + dy;
        if (xx < 0 || yy < 0 || xx >= r->w || yy >= r->h) continue;
        if (r->ids[(size_t)yy * (size_t)r->w + (size_t)xx] < 0) f |= HFC_RASTER_BOUNDARY;
      }
    flags[i] = f;
  }
  return 0;
}

int hfc_raster_vertex_normals(const hfc_raster_mesh *m, float *normals) {
  HFC_FORWARD_IF_ERROR(hfc_raster_mesh_check(m, "normals"));
  double *acc = hfc_calloc_array(m->n_vertices, 3 * sizeof(double));
  if (!acc) return HFC_ENOMEM;
  /* serial accumulation: the sum order is fixed, so results are bit-reproducible */
  for (size_t t = 0; t < m->n_triangles; t++) {
    const uint32_t *tv = m->triangles + 3 * t;
    double a[3], b[3], cc[3];
    vpos(m, tv[0], a);
    vpos(m, tv[1], b);
    vpos(m, tv[2], cc);
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double e2[3] = {cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                   e1[0] * e2[1] - e1[1] * e2[0]};
    for (int k = 0; k < 3; k++)
      for (int j = 0; j < 3; j++) acc[3 * (size_t)tv[k] + j] += n[j];
  }
  for (size_t i = 0; i < m->n_vertices; i++) {
    double *n = acc + 3 * i;
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double il = l > 0 ? 1.0 / l : 0.0;
    for (int j = 0; j < 3; j++) normals[3 * i + j] = (float)(n[j] * il);
  }
  free(acc);
  return 0;
}
