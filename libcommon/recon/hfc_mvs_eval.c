/* Accuracy and completeness of a cloud against a ground-truth surface (recon/hfc_mvs.h), on
 * uniform grids: triangles binned by their bounding boxes for the point-to-surface distances,
 * cloud points binned by position for the completeness radius. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "recon/hfc_mvs.h"

static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double seg_dist2(const double p[3], const double a[3], const double b[3]) {
  double ab[3], ap[3];
  for (int i = 0; i < 3; i++) ab[i] = b[i] - a[i], ap[i] = p[i] - a[i];
  double L = dot3(ab, ab), t = L > 0 ? dot3(ap, ab) / L : 0;
  t = t < 0 ? 0 : t > 1 ? 1 : t;
  double d = 0;
  for (int i = 0; i < 3; i++) {
    double e = ap[i] - t * ab[i];
    d += e * e;
  }
  return d;
}

/* Closest point by regions (Ericson, Real-Time Collision Detection, 5.1.5), squared distance. */
static double tri_dist2(const double p[3], const double a[3], const double b[3],
                        const double c[3]) {
  double ab[3], ac[3], ap[3], n[3];
  for (int i = 0; i < 3; i++) ab[i] = b[i] - a[i], ac[i] = c[i] - a[i], ap[i] = p[i] - a[i];
  n[0] = ab[1] * ac[2] - ab[2] * ac[1];
  n[1] = ab[2] * ac[0] - ab[0] * ac[2];
  n[2] = ab[0] * ac[1] - ab[1] * ac[0];
  double nn = dot3(n, n);
  if (!(nn > 1e-30 * (dot3(ab, ab) + dot3(ac, ac)) * (dot3(ab, ab) + dot3(ac, ac)))) {
    double d = seg_dist2(p, a, b), e = seg_dist2(p, b, c), f = seg_dist2(p, a, c);
    return fmin(d, fmin(e, f));
  }
  /* barycentrics of the projection; inside: plane distance, else the nearest edge */
  double d00 = dot3(ab, ab), d01 = dot3(ab, ac), d11 = dot3(ac, ac);
  double d20 = dot3(ap, ab), d21 = dot3(ap, ac);
  double den = d00 * d11 - d01 * d01;
  double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
  if (v >= 0 && w >= 0 && v + w <= 1) {
    double h = dot3(ap, n);
    return h * h / nn;
  }
  double d = seg_dist2(p, a, b), e = seg_dist2(p, b, c), f = seg_dist2(p, a, c);
  return fmin(d, fmin(e, f));
}

double hfc_mvs_point_triangle_distance(const double p[3], const double a[3], const double b[3],
                                       const double c[3]) {
  return sqrt(tri_dist2(p, a, b, c));
}

typedef struct grid {
  double lo[3], cell;
  int n[3];
  uint32_t *start; /* [cells + 1] */
  uint32_t *items;
} grid;

static long cell_of(const grid *g, const double p[3], int ijk[3]) {
  for (int i = 0; i < 3; i++) {
    int v = (int)floor((p[i] - g->lo[i]) / g->cell);
    ijk[i] = v < 0 ? 0 : v >= g->n[i] ? g->n[i] - 1 : v;
  }
  return ((long)ijk[2] * g->n[1] + ijk[1]) * g->n[0] + ijk[0];
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Builds the grid over [lo, hi] with items given as boxes [blo, bhi] (3 floats each). */
static int grid_build(grid *g, const double lo[3], const double hi[3], double cell, size_t n_items,
                      const double *blo, const double *bhi) {
  memset(g, 0, sizeof *g);
  size_t cells = 1;
  for (int i = 0; i < 3; i++) {
    g->lo[i] = lo[i];
    double ext = hi[i] - lo[i];
    g->n[i] = (int)fmin(ceil(ext / cell) + 1, 512);
    cells *= (size_t)g->n[i];
  }
  double ext_max = 0;
  for (int i = 0; i < 3; i++) ext_max = fmax(ext_max, (hi[i] - lo[i]) / (g->n[i] - 1 + 1e-9));
  g->cell = fmax(cell, ext_max);
  HFC_NEW_ZEROED(g->start, cells + 1);
  if (!g->start) return HFC_ENOMEM;
  size_t total = 0;
  for (int pass = 0; pass < 2; pass++) {
    for (size_t t = 0; t < n_items; t++) {
      int a[3], b[3];
      cell_of(g, blo + 3 * t, a);
      cell_of(g, bhi + 3 * t, b);
      for (int z = a[2]; z <= b[2]; z++)
        for (int y = a[1]; y <= b[1]; y++)
          for (int x = a[0]; x <= b[0]; x++) {
            size_t c = ((size_t)z * g->n[1] + y) * g->n[0] + x;
            if (pass == 0)
              g->start[c + 1]++;
            else
              g->items[g->start[c]++] = (uint32_t)t;
          }
    }
    if (pass == 0) {
      for (size_t c = 0; c < cells; c++) g->start[c + 1] += g->start[c];
      total = g->start[cells];
      HFC_NEW_ARRAY(g->items, total);
      if (!g->items) return HFC_ENOMEM;
    } else {
      for (size_t c = cells; c > 0; c--) g->start[c] = g->start[c - 1];
      g->start[0] = 0;
    }
  }
  return 0;
}

static void grid_free(grid *g) {
  free(g->start);
  free(g->items);
}

int hfc_mvs_eval(const hfc_mesh *cloud, const hfc_mesh *gt_mesh, const hfc_mesh *gt_points,
                 double radius, double max_dist, hfc_mvs_eval_result *out) {
  memset(out, 0, sizeof *out);
  HFC_RETURN_ERROR_IF(!(radius > 0) || !(max_dist > 0), HFC_EINVAL,
                      "evaluation radius and distance cap must be positive");
  HFC_RETURN_ERROR_IF(gt_mesh->n_faces == 0, HFC_EINVAL, "the ground-truth mesh has no faces");
  size_t n_tri = 0;
  for (size_t f = 0; f < gt_mesh->n_faces; f++) n_tri += hfc_mesh_face_size(gt_mesh, f) - 2;
  uint32_t *tri = NULL;
  double *blo = NULL, *bhi = NULL, *dist = NULL;
  grid tg, pg;
  memset(&tg, 0, sizeof tg);
  memset(&pg, 0, sizeof pg);
  int rc = 0;
  out->n_points = cloud->n_vertices;
  HFC_NEW_ARRAY(tri, 3 * n_tri);
  HFC_NEW_ARRAY(blo, 3 * (n_tri + cloud->n_vertices));
  HFC_NEW_ARRAY(bhi, 3 * (n_tri + cloud->n_vertices));
  HFC_NEW_ARRAY(dist, cloud->n_vertices);
  if (!tri || !blo || !bhi || !dist) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t k = 0;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t f = 0; f < gt_mesh->n_faces; f++) {
    const uint32_t *fv = gt_mesh->face_vertices + gt_mesh->face_offsets[f];
    for (uint32_t j = 1; j + 1 < hfc_mesh_face_size(gt_mesh, f); j++, k++) {
      uint32_t ids[3] = {fv[0], fv[j], fv[j + 1]};
      for (int i = 0; i < 3; i++) {
        tri[3 * k + i] = ids[i];
        blo[3 * k + i] = INFINITY;
        bhi[3 * k + i] = -INFINITY;
      }
      for (int c = 0; c < 3; c++)
        for (int i = 0; i < 3; i++) {
          double v = gt_mesh->positions[3 * ids[c] + i];
          blo[3 * k + i] = fmin(blo[3 * k + i], v);
          bhi[3 * k + i] = fmax(bhi[3 * k + i], v);
          lo[i] = fmin(lo[i], v);
          hi[i] = fmax(hi[i], v);
        }
    }
  }
  HFC_CHECK_GOTO(rc, grid_build(&tg, lo, hi, 0.01, n_tri, blo, bhi), out);
  /* accuracy: rings of cells around the point until the ring's distance bound exceeds the best */
  size_t within = 0;
  double sum = 0;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : within)
  for (size_t i = 0; i < cloud->n_vertices; i++) {
    double p[3] = {cloud->positions[3 * i], cloud->positions[3 * i + 1],
                   cloud->positions[3 * i + 2]};
    double best2 = max_dist * max_dist;
    int c0[3];
    double q[3];
    for (int a = 0; a < 3; a++) q[a] = p[a];
    cell_of(&tg, q, c0);
    /* distance from p to the grid box (points outside it) */
    double out2 = 0;
    for (int a = 0; a < 3; a++) {
      double top = tg.lo[a] + tg.n[a] * tg.cell;
      double e = p[a] < tg.lo[a] ? tg.lo[a] - p[a] : p[a] > top ? p[a] - top : 0;
      out2 += e * e;
    }
    int rmax = (int)ceil(max_dist / tg.cell) + 1;
    for (int r = 0; r <= rmax; r++) {
      double bound = (r - 1) * tg.cell;
      if (r > 0 && bound > 0 && bound * bound + out2 > best2) break;
      for (int z = c0[2] - r; z <= c0[2] + r; z++)
        for (int y = c0[1] - r; y <= c0[1] + r; y++)
          for (int x = c0[0] - r; x <= c0[0] + r; x++) {
            if (abs(x - c0[0]) != r && abs(y - c0[1]) != r && abs(z - c0[2]) != r) continue;
            if (x < 0 || y < 0 || z < 0 || x >= tg.n[0] || y >= tg.n[1] || z >= tg.n[2])
              continue;
            size_t c = ((size_t)z * tg.n[1] + y) * tg.n[0] + x;
            for (uint32_t j = tg.start[c]; j < tg.start[c + 1]; j++) {
              uint32_t t = tg.items[j];
              double A[3], B[3], C[3];
              for (int a = 0; a < 3; a++) {
                A[a] = gt_mesh->positions[3 * tri[3 * t] + a];
                B[a] = gt_mesh->positions[3 * tri[3 * t + 1] + a];
                C[a] = gt_mesh->positions[3 * tri[3 * t + 2] + a];
              }
              double d2 = tri_dist2(p, A, B, C);
              if (d2 < best2) best2 = d2;
            }
          }
    }
    dist[i] = sqrt(best2);
    within += dist[i] <= radius;
  }
  for (size_t i = 0; i < cloud->n_vertices; i++) sum += dist[i];
  if (cloud->n_vertices) {
    qsort(dist, cloud->n_vertices, sizeof *dist, cmp_double);
    size_t n = cloud->n_vertices;
    out->accuracy_median = n % 2 ? dist[n / 2] : 0.5 * (dist[n / 2 - 1] + dist[n / 2]);
    out->accuracy_mean = sum / n;
    out->accuracy_within = (double)within / n;
  } else {
    out->accuracy_median = out->accuracy_mean = max_dist;
  }
  /* completeness */
  if (cloud->n_vertices && gt_points->n_vertices) {
    double plo[3] = {INFINITY, INFINITY, INFINITY}, phi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double *pb = blo; /* reuse: point boxes are the points */
    for (size_t i = 0; i < cloud->n_vertices; i++)
      for (int a = 0; a < 3; a++) {
        double v = cloud->positions[3 * i + a];
        pb[3 * i + a] = v;
        plo[a] = fmin(plo[a], v);
        phi[a] = fmax(phi[a], v);
      }
    HFC_CHECK_GOTO(rc, grid_build(&pg, plo, phi, radius, cloud->n_vertices, pb, pb), out);
    size_t hit = 0;
    double r2 = radius * radius;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : hit)
    for (size_t i = 0; i < gt_points->n_vertices; i++) {
      double p[3] = {gt_points->positions[3 * i], gt_points->positions[3 * i + 1],
                     gt_points->positions[3 * i + 2]};
      int lo_c[3], hi_c[3];
      double a[3], b[3];
      for (int d = 0; d < 3; d++) a[d] = p[d] - radius, b[d] = p[d] + radius;
      cell_of(&pg, a, lo_c);
      cell_of(&pg, b, hi_c);
      int found = 0;
      for (int z = lo_c[2]; z <= hi_c[2] && !found; z++)
        for (int y = lo_c[1]; y <= hi_c[1] && !found; y++)
          for (int x = lo_c[0]; x <= hi_c[0] && !found; x++) {
            size_t c = ((size_t)z * pg.n[1] + y) * pg.n[0] + x;
            for (uint32_t j = pg.start[c]; j < pg.start[c + 1]; j++) {
              const float *q = cloud->positions + 3 * (size_t)pg.items[j];
              double dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
              if (dx * dx + dy * dy + dz * dz <= r2) {
                found = 1;
                break;
              }
            }
          }
      hit += (size_t)found;
    }
    out->completeness = (double)hit / gt_points->n_vertices;
  }
out:
  grid_free(&tg);
  grid_free(&pg);
  free(tri);
  free(blo);
  free(bhi);
  free(dist);
  return rc;
}
