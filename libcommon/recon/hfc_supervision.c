/* Chamfer supervision extraction: hull crop, PCL outlier removal, voxel-grid downsampling with a
 * searched leaf, oriented normals (hfc_supervision.h). */
#include "recon/hfc_supervision.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "recon/hfc_chamfer.h"
#include "recon/hfc_hull.h"
#include "shim/hfc_pcl_filter_shim.h"

#ifdef _OPENMP
#include <omp.h>
#endif

hfc_supervision_opts hfc_supervision_opts_default(void) {
  hfc_supervision_opts o;
  memset(&o, 0, sizeof o);
  o.masks_subdir = "masks";
  o.hull_margin_px = 2;
  o.hull_min_views = 2;
  o.sor_k = 20;
  o.sor_std = 3.0;
  o.ror_radius = 0;
  o.ror_spacing_factor = 4.0;
  o.ror_min_neighbors = 3;
  o.target_points = 10000;
  o.count_tolerance = 0.02;
  o.normal_k = 16;
  return o;
}

int hfc_supervision_opts_check(const hfc_supervision_opts *o) {
  HFC_RETURN_ERROR_IF(!o->masks_subdir || !o->masks_subdir[0], HFC_EINVAL,
                      "--masks: empty folder name");
  HFC_RETURN_ERROR_IF(o->hull_margin_px < 0 || o->hull_margin_px > 1000, HFC_EINVAL,
                      "--hull-margin: %d is not in 0..1000", o->hull_margin_px);
  HFC_RETURN_ERROR_IF(o->hull_min_views < 1 || o->hull_min_views > 1000, HFC_EINVAL,
                      "--min-views: %d is not in 1..1000", o->hull_min_views);
  HFC_RETURN_ERROR_IF(o->sor_k < 0 || o->sor_k > 1000, HFC_EINVAL, "--sor-k: %d is not in 0..1000",
                      o->sor_k);
  HFC_RETURN_ERROR_IF(!(o->sor_std > 0 && o->sor_std < 100), HFC_EINVAL,
                      "--sor-std: %g is not in (0, 100)", o->sor_std);
  HFC_RETURN_ERROR_IF(!(o->ror_radius >= 0 && o->ror_radius < 10), HFC_EINVAL,
                      "--ror-radius: %g is not in [0, 10) m", o->ror_radius);
  HFC_RETURN_ERROR_IF(!(o->ror_spacing_factor > 0 && o->ror_spacing_factor < 1000), HFC_EINVAL,
                      "--ror-factor: %g is not in (0, 1000)", o->ror_spacing_factor);
  HFC_RETURN_ERROR_IF(o->ror_min_neighbors < 0 || o->ror_min_neighbors > 1000, HFC_EINVAL,
                      "--ror-min: %d is not in 0..1000", o->ror_min_neighbors);
  HFC_RETURN_ERROR_IF(o->target_points > 100000000, HFC_EINVAL,
                      "--points: %zu is more than 100000000", o->target_points);
  HFC_RETURN_ERROR_IF(!(o->count_tolerance > 0 && o->count_tolerance < 0.5), HFC_EINVAL,
                      "count tolerance %g is not in (0, 0.5)", o->count_tolerance);
  HFC_RETURN_ERROR_IF(o->normal_k < 3 || o->normal_k > 1000, HFC_EINVAL,
                      "--normal-k: %d is not in 3..1000", o->normal_k);
  return 0;
}

/* Keeps the points with keep[i] != 0, in order, in place. Returns the new count. */
static size_t compact(float *xyz, size_t n, const uint8_t *keep) {
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    if (keep[i]) {
      if (m != i) memcpy(xyz + 3 * m, xyz + 3 * i, 3 * sizeof *xyz);
      m++;
    }
  return m;
}

static int median_spacing(const float *xyz, size_t n, double *s) {
  *s = 0;
  if (n < 2) return 0;
  hfc_chamfer_index *ix = NULL;
  HFC_FORWARD_IF_ERROR(hfc_chamfer_index_create_f(xyz, n, "cloud", &ix));
  int rc = hfc_chamfer_index_spacing(ix, s);
  hfc_chamfer_index_free(ix);
  return rc;
}

/* Voxel grid whose output count lands within tol of target: bisection on log(leaf), the count
 * being (nearly) monotone in the leaf. Keeps the best leaf seen if 40 steps do not get there. */
static int downsample(const float *xyz, size_t n, size_t target, double tol, double spacing,
                      float **out, size_t *n_out, double *leaf_out) {
  *out = NULL;
  *n_out = 0;
  *leaf_out = 0;
  float lo3[3], hi3[3];
  for (int c = 0; c < 3; c++) lo3[c] = hi3[c] = xyz[c];
  for (size_t i = 0; i < n; i++)
    for (int c = 0; c < 3; c++) {
      lo3[c] = fminf(lo3[c], xyz[3 * i + c]);
      hi3[c] = fmaxf(hi3[c], xyz[3 * i + c]);
    }
  double ext[3], diag = 0;
  for (int c = 0; c < 3; c++) {
    ext[c] = (double)hi3[c] - lo3[c];
    diag += ext[c] * ext[c];
  }
  diag = sqrt(diag);
  /* lo: about one point per voxel, but never a grid whose voxel indices overflow */
  double lo = spacing > 0 ? 0.25 * spacing : diag * 1e-4;
  double vol = (ext[0] + lo) * (ext[1] + lo) * (ext[2] + lo);
  double lo_min = cbrt(vol / 1.5e9) * 1.01;
  if (lo < lo_min) lo = lo_min;
  double hi = diag > lo ? 2 * diag : 2 * lo;
  float *best = NULL;
  size_t best_n = 0;
  double best_leaf = 0, best_err = INFINITY;
  int rc = 0;
  for (int it = 0; it < 40; it++) {
    double leaf = sqrt(lo * hi);
    float *v = NULL;
    size_t m = 0;
    HFC_CHECK_GOTO(rc, hfc_pcl_voxel_grid(xyz, n, leaf, &v, &m), out);
    double err = fabs((double)m - (double)target) / (double)target;
    if (err < best_err) {
      free(best);
      best = v, best_n = m, best_leaf = leaf, best_err = err;
    } else {
      free(v);
    }
    if (err <= tol) break;
    if (m > target)
      lo = leaf;
    else
      hi = leaf;
  }
  *out = best;
  *n_out = best_n;
  *leaf_out = best_leaf;
  best = NULL;
out:
  free(best);
  return rc;
}

/* A camera votes on a point's sign only when it sees the surface at least this far from
 * grazing: near the silhouette the depth test cannot tell the front from just behind it. */
#define ORIENT_MIN_DOT 0.2
#define ORIENT_K 12

/* Points the cameras left undecided take the sign that agrees best with their already decided
 * neighbours, round by round (each round reads the previous one's state, so the result does not
 * depend on the order); what is still undecided after that faces away from the centroid. */
static int propagate_orientation(const float *xyz, size_t n, float *normals, uint8_t *decided) {
  size_t n_und = 0;
  for (size_t i = 0; i < n; i++) n_und += !decided[i];
  if (n_und == 0) return 0;
  int rc = 0;
  hfc_chamfer_index *ix = NULL;
  double *q = NULL;
  uint32_t *nb = NULL;
  size_t *und = NULL;
  uint8_t *next = NULL;
  int k = n > ORIENT_K ? ORIENT_K + 1 : (int)n; /* + 1: the point itself */
  HFC_NEW_ARRAY(q, 3 * n_und);
  HFC_NEW_ARRAY(und, n_und);
  HFC_NEW_ARRAY(nb, (size_t)k * n_und);
  HFC_NEW_ARRAY(next, n);
  if (!q || !und || !nb || !next) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    if (!decided[i]) {
      und[m] = i;
      for (int c = 0; c < 3; c++) q[3 * m + c] = xyz[3 * i + c];
      m++;
    }
  HFC_CHECK_GOTO(rc, hfc_chamfer_index_create_f(xyz, n, "cloud", &ix), out);
  HFC_CHECK_GOTO(rc, hfc_chamfer_index_knn(ix, q, n_und, k, nb, NULL), out);
  for (int round = 0; round < 100000; round++) {
    int changed = 0;
    memcpy(next, decided, n);
    for (size_t u = 0; u < n_und; u++) {
      size_t i = und[u];
      if (decided[i]) continue;
      double vote = 0;
      int any = 0;
      for (int t = 0; t < k; t++) {
        size_t j = nb[(size_t)k * u + (size_t)t];
        if (j == i || !decided[j]) continue;
        /* only neighbours on the same sheet: near i's tangent plane, with a similar normal
         * line (across a finger or a skirt the nearest points face the other way) */
        double nn = 0, nd = 0, dd = 0;
        for (int c = 0; c < 3; c++) {
          double d = (double)xyz[3 * j + c] - xyz[3 * i + c];
          nn += (double)normals[3 * i + c] * normals[3 * j + c];
          nd += normals[3 * i + c] * d;
          dd += d * d;
        }
        if (fabs(nn) < 0.5 || nd * nd > 0.25 * dd) continue;
        any = 1;
        vote += nn;
      }
      if (!any) continue;
      if (vote < 0)
        for (int c = 0; c < 3; c++) normals[3 * i + c] = -normals[3 * i + c];
      next[i] = 1;
      changed = 1;
    }
    memcpy(decided, next, n);
    if (!changed) break;
  }
  double cen[3] = {0, 0, 0};
  for (size_t i = 0; i < n; i++)
    for (int c = 0; c < 3; c++) cen[c] += xyz[3 * i + c];
  for (int c = 0; c < 3; c++) cen[c] /= (double)n;
  for (size_t i = 0; i < n; i++) {
    if (decided[i]) continue;
    double v = 0;
    for (int c = 0; c < 3; c++) v += normals[3 * i + c] * (xyz[3 * i + c] - cen[c]);
    if (v < 0)
      for (int c = 0; c < 3; c++) normals[3 * i + c] = -normals[3 * i + c];
  }
out:
  hfc_chamfer_index_free(ix);
  free(q);
  free(nb);
  free(und);
  free(next);
  return rc;
}

int hfc_supervision_orient_normals(const hfc_studio *s, const float *xyz, size_t n, double spacing,
                                   float *normals, size_t *n_unseen) {
  if (n_unseen) *n_unseen = 0;
  if (n == 0) return 0;
  const size_t nc = s->n_cameras;
  float *zbuf = NULL;
  double *vote = NULL;
  uint8_t *seen = NULL;
  int rc = 0;
  if (!(spacing > 0)) spacing = 0.005;
  const double tol = fmax(3 * spacing, 0.01);
  HFC_NEW_ZEROED(vote, n);
  HFC_NEW_ZEROED(seen, n);
  if (!vote || !seen) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t c = 0; c < nc; c++) {
    const hfc_studio_camera *cam = &s->cameras[c];
    const int W = cam->width, H = cam->height;
    free(zbuf);
    HFC_NEW_ARRAY(zbuf, (size_t)W * (size_t)H);
    if (!zbuf) {
      rc = HFC_ENOMEM;
      goto out;
    }
    for (size_t k = 0; k < (size_t)W * (size_t)H; k++) zbuf[k] = INFINITY;
    /* pass 1: splat every point's depth; pass 2: a point is seen when it is near the front */
    for (int pass = 0; pass < 2; pass++) {
      for (size_t i = 0; i < n; i++) {
        double X[3] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]}, uv[2];
        if (hfc_studio_project(s, c, X, uv) != 0 || !isfinite(uv[0]) || !isfinite(uv[1])) continue;
        if (uv[0] < 0 || uv[1] < 0 || uv[0] >= W || uv[1] >= H) continue;
        const double *R = cam->R;
        double z = R[6] * X[0] + R[7] * X[1] + R[8] * X[2] + cam->t[2];
        if (!(z > 0)) continue;
        int px = (int)uv[0], py = (int)uv[1];
        if (pass == 1) {
          if (z > zbuf[(size_t)py * W + px] + tol) continue;
          double v[3], len = 0, dot = 0;
          for (int k = 0; k < 3; k++) {
            v[k] = cam->center[k] - X[k];
            len += v[k] * v[k];
          }
          len = sqrt(len);
          for (int k = 0; k < 3; k++) dot += normals[3 * i + k] * v[k] / len;
          if (fabs(dot) < ORIENT_MIN_DOT) continue;
          vote[i] += dot;
          seen[i] |= dot > 0 ? 1 : 2;
          continue;
        }
        int r = (int)ceil(cam->K.fx * spacing / z);
        if (r < 1) r = 1;
        if (r > 32) r = 32;
        float zf = (float)z;
        for (int y = py - r; y <= py + r; y++) {
          if (y < 0 || y >= H) continue;
          for (int x = px - r; x <= px + r; x++) {
            if (x < 0 || x >= W) continue;
            float *zp = &zbuf[(size_t)y * W + x];
            if (zf < *zp) *zp = zf;
          }
        }
      }
    }
  }
  for (size_t i = 0; i < n; i++) {
    /* cameras that disagree: one of them looks through a hole of the cloud at the back of the
     * surface; leave the point to its neighbours */
    if (seen[i] != 1 && seen[i] != 2) {
      seen[i] = 0;
      if (n_unseen) (*n_unseen)++;
      continue;
    }
    if (vote[i] < 0)
      for (int k = 0; k < 3; k++) normals[3 * i + k] = -normals[3 * i + k];
  }
  for (size_t i = 0; i < n; i++) seen[i] = seen[i] != 0;
  HFC_CHECK_GOTO(rc, propagate_orientation(xyz, n, normals, seen), out);
out:
  free(zbuf);
  free(vote);
  free(seen);
  return rc;
}

int hfc_supervision_extract(const hfc_studio *s, const hfc_mesh *cloud, const char *label,
                            int64_t frame, const hfc_supervision_opts *o, hfc_mesh **out,
                            hfc_supervision_stats *stats) {
  *out = NULL;
  hfc_supervision_stats st;
  memset(&st, 0, sizeof st);
  if (stats) *stats = st;
  HFC_FORWARD_IF_ERROR(hfc_supervision_opts_check(o));
  hfc_hull *hull = NULL;
  float *xyz = NULL, *ds = NULL, *nrm = NULL;
  uint8_t *keep = NULL;
  hfc_mesh *m = NULL;
  int rc = 0;
  size_t n = cloud->n_vertices;
  st.n_input = n;
  for (size_t i = 0; i < 3 * n; i++)
    if (!isfinite(cloud->positions[i]))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: vertex %zu has a non-finite coordinate", label,
                    i / 3);
  if (n == 0) {
    /* hfc-mvs writes an empty cloud for a frame without the actor; the supervision of such a
     * frame is empty too, so that one empty frame does not stop a whole dataset. */
    hfc_warn("%s: the cloud has no points; the supervision cloud is empty", label);
    HFC_CHECK_GOTO(rc, hfc_mesh_create(0, 0, 0, HFC_MESH_NORMALS, &m), out);
    *out = m;
    m = NULL;
    if (stats) *stats = st;
    goto out;
  }

  /* 1. crop */
  HFC_CHECK_GOTO(
      rc, hfc_hull_create(s, o->masks_subdir, frame, o->hull_margin_px, o->hull_min_views, &hull),
      out);
  size_t fg = 0;
  for (size_t c = 0; c < s->n_cameras; c++) fg += hfc_hull_n_foreground(hull, c);
  if (fg == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s/%s: every mask of frame %lld is empty", s->dir,
                  o->masks_subdir, (long long)frame);
  HFC_NEW_ARRAY(xyz, 3 * n);
  HFC_NEW_ARRAY(keep, n);
  if (!xyz || !keep) {
    rc = HFC_ENOMEM;
    goto out;
  }
  memcpy(xyz, cloud->positions, 3 * n * sizeof *xyz);
  const ptrdiff_t nn = (ptrdiff_t)n;
#pragma omp parallel for schedule(static)
  for (ptrdiff_t i = 0; i < nn; i++) {
    double X[3] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
    keep[i] = (uint8_t)hfc_hull_contains(hull, X);
  }
  n = compact(xyz, n, keep);
  st.n_hull = n;
  if (n == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no point lies inside the visual hull of frame %lld",
                  label, (long long)frame);

  /* 2. outliers */
  if (o->sor_k > 0) {
    HFC_CHECK_GOTO(rc, hfc_pcl_statistical_outliers(xyz, n, o->sor_k, o->sor_std, keep), out);
    n = compact(xyz, n, keep);
  }
  st.n_sor = n;
  double spacing = 0;
  HFC_CHECK_GOTO(rc, median_spacing(xyz, n, &spacing), out);
  if (o->ror_min_neighbors > 0) {
    st.ror_radius = o->ror_radius > 0 ? o->ror_radius : o->ror_spacing_factor * spacing;
    if (st.ror_radius > 0) {
      HFC_CHECK_GOTO(rc, hfc_pcl_radius_outliers(xyz, n, st.ror_radius, o->ror_min_neighbors, keep),
                     out);
      n = compact(xyz, n, keep);
    }
  }
  st.n_ror = n;
  if (n < 3)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %zu points left after outlier removal, too few", label,
                  n);

  /* 3. downsampling */
  const float *pts = xyz;
  if (o->target_points > 0 && n > o->target_points) {
    size_t m_ds = 0;
    HFC_CHECK_GOTO(
        rc, downsample(xyz, n, o->target_points, o->count_tolerance, spacing, &ds, &m_ds, &st.leaf),
        out);
    pts = ds;
    n = m_ds;
    if (n < 3)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %zu points left after downsampling, too few", label,
                    n);
    HFC_CHECK_GOTO(rc, median_spacing(pts, n, &spacing), out);
  }

  /* 4. normals */
  HFC_NEW_ARRAY(nrm, 3 * n);
  if (!nrm) {
    rc = HFC_ENOMEM;
    goto out;
  }
#ifdef _OPENMP
  int threads = omp_get_max_threads();
#else
  int threads = 1;
#endif
  HFC_CHECK_GOTO(rc, hfc_pcl_normals(pts, n, o->normal_k, threads, nrm), out);
  HFC_CHECK_GOTO(rc, hfc_supervision_orient_normals(s, pts, n, spacing, nrm, &st.n_unseen), out);
  size_t m_out = 0;
  for (size_t i = 0; i < n; i++) {
    int ok = nrm[3 * i] != 0 || nrm[3 * i + 1] != 0 || nrm[3 * i + 2] != 0;
    m_out += ok;
  }
  st.n_no_normal = n - m_out;
  if (m_out == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no point has a well-defined normal", label);
  HFC_CHECK_GOTO(rc, hfc_mesh_create(m_out, 0, 0, HFC_MESH_NORMALS, &m), out);
  size_t k = 0;
  for (size_t i = 0; i < n; i++) {
    if (nrm[3 * i] == 0 && nrm[3 * i + 1] == 0 && nrm[3 * i + 2] == 0) continue;
    memcpy(m->positions + 3 * k, pts + 3 * i, 3 * sizeof(float));
    memcpy(m->normals + 3 * k, nrm + 3 * i, 3 * sizeof(float));
    k++;
  }
  st.n_output = m_out;
  hfc_debug(
      "%s: %zu points, %zu in the hull, %zu after SOR, %zu after ROR (radius %.4g m), "
      "%zu written (leaf %.4g m), %zu unseen",
      label, st.n_input, st.n_hull, st.n_sor, st.n_ror, st.ror_radius, st.n_output, st.leaf,
      st.n_unseen);
  *out = m;
  m = NULL;
  if (stats) *stats = st;
out:
  hfc_hull_free(hull);
  hfc_mesh_free(m);
  free(xyz);
  free(ds);
  free(nrm);
  free(keep);
  return rc;
}
