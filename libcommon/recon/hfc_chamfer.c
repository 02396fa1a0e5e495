/* Chamfer / Hausdorff distances on FLANN kd-trees (formulas in hfc_chamfer.h).
 *
 * Exactness: FLANN's single kd-tree with eps 0 visits every cell that could hold a closer point,
 * so its nearest neighbour is exact up to the rounding of its own distance sums. We ask for two
 * neighbours, recompute both distances here, and treat the query as tied when the second is
 * within a relative 1e-9 of the first; a tied query re-collects every point within that band
 * (FLANN radius search, brute force past 64 of them) and keeps the lowest index among the
 * exact minima. The rare tie path runs serially. */
#include "recon/hfc_chamfer.h"

#include <flann/flann.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

#ifdef _OPENMP
#include <omp.h>
#endif

struct hfc_chamfer_index {
  double *xyz; /* owned, 3 * n; FLANN keeps a pointer to it */
  size_t n;
  flann_index_t flann;
  struct FLANNParameters params;
};

#define TIE_REL 1e-9
#define TIE_MAX_NN 64

static struct FLANNParameters flann_params(void) {
  struct FLANNParameters p = DEFAULT_FLANN_PARAMETERS;
  p.algorithm = FLANN_INDEX_KDTREE_SINGLE;
  p.checks = FLANN_CHECKS_UNLIMITED;
  p.eps = 0.0f;
  p.leaf_max_size = 10;
  p.sorted = 1;
  p.max_neighbors = -1;
  p.log_level = FLANN_LOG_NONE;
  p.random_seed = 1;
#ifdef _OPENMP
  p.cores = omp_get_max_threads();
#else
  p.cores = 1;
#endif
  return p;
}

static double dist2(const double *a, const double *b) {
  double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

static int check_finite(const double *xyz, size_t n, const char *label, const char *what) {
  for (size_t i = 0; i < 3 * n; i++)
    if (!isfinite(xyz[i]))
      return hfc_error_set(HFC_ERANGE, "%s: %s %zu has a non-finite coordinate", label, what,
                           i / 3);
  return 0;
}

static int index_build(double *xyz, size_t n, const char *label, hfc_chamfer_index **out) {
  /* takes ownership of xyz */
  *out = NULL;
  hfc_chamfer_index *ix = NULL;
  int rc = 0;
  if (n == 0) HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: no points", label);
  if (n > (size_t)INT_MAX / 3)
    HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "%s: %zu points, more than a kd-tree takes", label, n);
  HFC_CHECK_GOTO(rc, check_finite(xyz, n, label, "point"), fail);
  HFC_NEW_ZEROED(ix, 1);
  if (!ix) {
    rc = HFC_ENOMEM;
    goto fail;
  }
  ix->xyz = xyz;
  ix->n = n;
  ix->params = flann_params();
  float speedup = 0;
  ix->flann = flann_build_index_double(xyz, (int)n, 3, &speedup, &ix->params);
  if (!ix->flann) {
    ix->xyz = NULL;
    HFC_FAIL_GOTO(rc, fail, HFC_EINTERNAL, "%s: FLANN could not build a kd-tree", label);
  }
  *out = ix;
  return 0;
fail:
  free(xyz);
  free(ix);
  return rc;
}

int hfc_chamfer_index_create(const double *xyz, size_t n, const char *label,
                             hfc_chamfer_index **out) {
  *out = NULL;
  double *copy = hfc_malloc_array(3 * n, sizeof *copy);
  if (!copy) return HFC_ENOMEM;
  if (n) memcpy(copy, xyz, 3 * n * sizeof *copy);
  return index_build(copy, n, label ? label : "points", out);
}

int hfc_chamfer_index_create_f(const float *xyz, size_t n, const char *label,
                               hfc_chamfer_index **out) {
  *out = NULL;
  double *copy = hfc_malloc_array(3 * n, sizeof *copy);
  if (!copy) return HFC_ENOMEM;
  for (size_t i = 0; i < 3 * n; i++) copy[i] = xyz[i];
  return index_build(copy, n, label ? label : "points", out);
}

void hfc_chamfer_index_free(hfc_chamfer_index *ix) {
  if (!ix) return;
  if (ix->flann) flann_free_index_double(ix->flann, &ix->params);
  free(ix->xyz);
  free(ix);
}

size_t hfc_chamfer_index_size(const hfc_chamfer_index *ix) { return ix->n; }
const double *hfc_chamfer_index_points(const hfc_chamfer_index *ix) { return ix->xyz; }

/* Exact nearest of one tied query: every point within the tie band of best_d2, lowest index
 * among the exact minima. */
static void resolve_tie(const hfc_chamfer_index *ix, const double *q, double best_d2, uint32_t *nn,
                        double *d2) {
  int idx[TIE_MAX_NN];
  double dd[TIE_MAX_NN];
  struct FLANNParameters p = ix->params;
  p.cores = 1;
  float radius = (float)(best_d2 * (1.0 + 1e-6));
  radius = nextafterf(radius, INFINITY) + 1e-30f;
  int found = flann_radius_search_double(ix->flann, (double *)q, idx, dd, TIE_MAX_NN, radius, &p);
  double bd = INFINITY;
  size_t bi = 0;
  if (found > 0 && found < TIE_MAX_NN) {
    for (int k = 0; k < found; k++) {
      double d = dist2(q, ix->xyz + 3 * (size_t)idx[k]);
      if (d < bd || (d == bd && (size_t)idx[k] < bi)) bd = d, bi = (size_t)idx[k];
    }
  } else {
    for (size_t j = 0; j < ix->n; j++) {
      double d = dist2(q, ix->xyz + 3 * j);
      if (d < bd) bd = d, bi = j; /* strict: the first (lowest) index wins a tie */
    }
  }
  *nn = (uint32_t)bi;
  *d2 = bd;
}

int hfc_chamfer_index_nearest(const hfc_chamfer_index *ix, const double *q, size_t n_q,
                              uint32_t *nn, double *d2) {
  if (n_q == 0) return 0;
  HFC_FORWARD_IF_ERROR(check_finite(q, n_q, "nearest-neighbour query", "query point"));
  HFC_RETURN_ERROR_IF(n_q > (size_t)INT_MAX / 2, HFC_ERANGE, "%zu queries: too many", n_q);
  int k = ix->n >= 2 ? 2 : 1;
  int *idx = NULL;
  double *dd = NULL;
  uint8_t *tied = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(idx, (size_t)k * n_q);
  HFC_NEW_ARRAY(dd, (size_t)k * n_q);
  HFC_NEW_ZEROED(tied, n_q);
  if (!idx || !dd || !tied) {
    rc = HFC_ENOMEM; /* recorded by the allocator */
    goto out;
  }
  struct FLANNParameters p = ix->params;
#ifdef _OPENMP
  p.cores = omp_get_max_threads();
#endif
  /* One FLANN call, threaded inside (its C API writes a global log level on entry, so it is
   * not entered from several threads). */
  if (flann_find_nearest_neighbors_index_double(ix->flann, (double *)q, (int)n_q, idx, dd, k, &p) !=
      0)
    HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "FLANN nearest-neighbour search failed");
  const ptrdiff_t nq = (ptrdiff_t)n_q;
#pragma omp parallel for schedule(static)
  for (ptrdiff_t t = 0; t < nq; t++) {
    const double *qt = q + 3 * t;
    int i0 = idx[k * t];
    double b0 = dist2(qt, ix->xyz + 3 * (size_t)i0);
    uint32_t bi = (uint32_t)i0;
    if (k == 2) {
      int i1 = idx[k * t + 1];
      double b1 = dist2(qt, ix->xyz + 3 * (size_t)i1);
      if (b1 < b0) { /* FLANN's own rounding ordered them the other way */
        double tmp = b0;
        b0 = b1, b1 = tmp;
        bi = (uint32_t)i1;
      }
      if (b1 <= b0 * (1.0 + TIE_REL) + 1e-300) tied[t] = 1;
    }
    if (nn) nn[t] = bi;
    if (d2) d2[t] = b0;
    dd[k * t] = b0; /* kept for the tie pass */
    idx[k * t] = (int)bi;
  }
  for (size_t t = 0; t < n_q; t++) {
    if (!tied[t]) continue;
    uint32_t bi;
    double bd;
    resolve_tie(ix, q + 3 * t, dd[(size_t)k * t], &bi, &bd);
    if (nn) nn[t] = bi;
    if (d2) d2[t] = bd;
  }
out:
  free(idx);
  free(dd);
  free(tied);
  return rc;
}

int hfc_chamfer_index_knn(const hfc_chamfer_index *ix, const double *q, size_t n_q, int k,
                          uint32_t *idx, double *d2) {
  HFC_RETURN_ERROR_IF(k < 1 || (size_t)k > ix->n, HFC_EINVAL, "knn: k %d is not in 1..%zu", k,
                      ix->n);
  if (n_q == 0) return 0;
  HFC_FORWARD_IF_ERROR(check_finite(q, n_q, "nearest-neighbour query", "query point"));
  HFC_RETURN_ERROR_IF(n_q > (size_t)INT_MAX / (size_t)k, HFC_ERANGE, "%zu queries: too many", n_q);
  int *ii = NULL;
  double *dd = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(ii, (size_t)k * n_q);
  HFC_NEW_ARRAY(dd, (size_t)k * n_q);
  if (!ii || !dd) {
    rc = HFC_ENOMEM;
    goto out;
  }
  struct FLANNParameters p = ix->params;
  if (flann_find_nearest_neighbors_index_double(ix->flann, (double *)q, (int)n_q, ii, dd, k, &p) !=
      0)
    HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "FLANN nearest-neighbour search failed");
  for (size_t t = 0; t < (size_t)k * n_q; t++) {
    if (idx) idx[t] = (uint32_t)ii[t];
    if (d2) d2[t] = dist2(q + 3 * (t / (size_t)k), ix->xyz + 3 * (size_t)ii[t]);
  }
out:
  free(ii);
  free(dd);
  return rc;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int hfc_chamfer_index_spacing(const hfc_chamfer_index *ix, double *median_nn) {
  *median_nn = 0;
  const size_t n = ix->n;
  if (n < 2) return 0;
  int *idx = NULL;
  double *dd = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(idx, 2 * n);
  HFC_NEW_ARRAY(dd, 2 * n);
  if (!idx || !dd) {
    rc = HFC_ENOMEM;
    goto out;
  }
  struct FLANNParameters p = ix->params;
  if (flann_find_nearest_neighbors_index_double(ix->flann, ix->xyz, (int)n, idx, dd, 2, &p) != 0)
    HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "FLANN nearest-neighbour search failed");
  for (size_t t = 0; t < n; t++) {
    /* the point itself is one of the two, unless it has duplicates */
    size_t j = (size_t)idx[2 * t] == t ? (size_t)idx[2 * t + 1] : (size_t)idx[2 * t];
    dd[t] = sqrt(dist2(ix->xyz + 3 * t, ix->xyz + 3 * j));
  }
  qsort(dd, n, sizeof *dd, cmp_double);
  *median_nn = n % 2 ? dd[n / 2] : 0.5 * (dd[n / 2 - 1] + dd[n / 2]);
out:
  free(idx);
  free(dd);
  return rc;
}

hfc_chamfer_opts hfc_chamfer_opts_loss(void) {
  hfc_chamfer_opts o = {2, HFC_CHAMFER_MEAN, 1.0, 1.0};
  return o;
}

hfc_chamfer_opts hfc_chamfer_opts_eval(void) {
  hfc_chamfer_opts o = {1, HFC_CHAMFER_MEAN, 0.5, 0.5};
  return o;
}

int hfc_chamfer_opts_check(const hfc_chamfer_opts *o) {
  HFC_RETURN_ERROR_IF(o->power != 1 && o->power != 2, HFC_EINVAL, "chamfer: power %d is not 1 or 2",
                      o->power);
  HFC_RETURN_ERROR_IF(o->reduction != HFC_CHAMFER_MEAN && o->reduction != HFC_CHAMFER_SUM,
                      HFC_EINVAL, "chamfer: unknown reduction %d", o->reduction);
  HFC_RETURN_ERROR_IF(!(o->w_mc >= 0 && isfinite(o->w_mc)), HFC_EINVAL,
                      "chamfer: weight w_mc %g is not a finite value >= 0", o->w_mc);
  HFC_RETURN_ERROR_IF(!(o->w_cm >= 0 && isfinite(o->w_cm)), HFC_EINVAL,
                      "chamfer: weight w_cm %g is not a finite value >= 0", o->w_cm);
  return 0;
}

/* d(d^q)/dy = q d^(q-2) (y - p): 2 (y - p) for q = 2, the unit vector for q = 1 (0 at d = 0). */
static double grad_scale(int power, double d2) {
  if (power == 2) return 2.0;
  return d2 > 0 ? 1.0 / sqrt(d2) : 0.0;
}

/* One direction's distance (sum of d^q, times r) and its Hausdorff part (largest d). */
static void reduce_d2(const double *d2, size_t n, int power, double r, double *dist,
                      double *hausdorff) {
  double sum = 0, hmax = 0;
  for (size_t i = 0; i < n; i++) {
    sum += power == 2 ? d2[i] : sqrt(d2[i]);
    if (d2[i] > hmax) hmax = d2[i];
  }
  *dist = sum * r;
  *hausdorff = sqrt(hmax);
}

int hfc_chamfer_eval(const hfc_chamfer_index *cloud, const double *y, size_t n_mesh,
                     const hfc_chamfer_opts *o, hfc_chamfer_result *res, double *grad) {
  memset(res, 0, sizeof *res);
  HFC_FORWARD_IF_ERROR(hfc_chamfer_opts_check(o));
  HFC_RETURN_ERROR_IF(n_mesh == 0, HFC_EINVAL, "chamfer: the mesh has no points");
  HFC_FORWARD_IF_ERROR(check_finite(y, n_mesh, "chamfer: mesh", "point"));
  const size_t n_cloud = cloud->n;
  const double *P = cloud->xyz;
  uint32_t *nn_a = NULL, *nn_b = NULL;
  double *d2_a = NULL, *d2_b = NULL;
  hfc_chamfer_index *mesh_ix = NULL;
  int rc = 0;
  if (grad) memset(grad, 0, 3 * n_mesh * sizeof *grad);

  if (o->w_mc > 0) {
    HFC_NEW_ARRAY(nn_a, n_mesh);
    HFC_NEW_ARRAY(d2_a, n_mesh);
    if (!nn_a || !d2_a) {
      rc = HFC_ENOMEM; /* recorded by the allocator */
      goto out;
    }
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_nearest(cloud, y, n_mesh, nn_a, d2_a), out);
    const double r = o->reduction == HFC_CHAMFER_MEAN ? 1.0 / (double)n_mesh : 1.0;
    reduce_d2(d2_a, n_mesh, o->power, r, &res->mesh_to_cloud, &res->hausdorff_mc);
    if (grad) {
      const double w = o->w_mc * r;
      const ptrdiff_t nm = (ptrdiff_t)n_mesh;
#pragma omp parallel for schedule(static)
      for (ptrdiff_t i = 0; i < nm; i++) {
        const double *p = P + 3 * (size_t)nn_a[i];
        double s = w * grad_scale(o->power, d2_a[i]);
        for (int c = 0; c < 3; c++) grad[3 * i + c] += s * (y[3 * i + c] - p[c]);
      }
    }
  }
  if (o->w_cm > 0) {
    HFC_NEW_ARRAY(nn_b, n_cloud);
    HFC_NEW_ARRAY(d2_b, n_cloud);
    if (!nn_b || !d2_b) {
      rc = HFC_ENOMEM; /* recorded by the allocator */
      goto out;
    }
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_create(y, n_mesh, "chamfer: mesh", &mesh_ix), out);
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_nearest(mesh_ix, P, n_cloud, nn_b, d2_b), out);
    const double r = o->reduction == HFC_CHAMFER_MEAN ? 1.0 / (double)n_cloud : 1.0;
    reduce_d2(d2_b, n_cloud, o->power, r, &res->cloud_to_mesh, &res->hausdorff_cm);
    if (grad) {
      /* Scatter in cloud order: serial, so the sums do not depend on the schedule. */
      const double w = o->w_cm * r;
      for (size_t j = 0; j < n_cloud; j++) {
        size_t i = nn_b[j];
        double s = w * grad_scale(o->power, d2_b[j]);
        for (int c = 0; c < 3; c++) grad[3 * i + c] += s * (y[3 * i + c] - P[3 * j + c]);
      }
    }
  }
  res->value = o->w_mc * res->mesh_to_cloud + o->w_cm * res->cloud_to_mesh;
  res->hausdorff = res->hausdorff_mc > res->hausdorff_cm ? res->hausdorff_mc : res->hausdorff_cm;
out:
  hfc_chamfer_index_free(mesh_ix);
  free(nn_a);
  free(nn_b);
  free(d2_a);
  free(d2_b);
  if (rc < 0) memset(res, 0, sizeof *res);
  return rc;
}

int hfc_chamfer_hausdorff(const hfc_chamfer_index *cloud, const double *y, size_t n_mesh, int side,
                          double *h, double *grad, size_t *arg_mesh) {
  *h = 0;
  HFC_RETURN_ERROR_IF(side < HFC_HAUSDORFF_MC || side > HFC_HAUSDORFF_BOTH, HFC_EINVAL,
                      "hausdorff: unknown side %d", side);
  HFC_RETURN_ERROR_IF(n_mesh == 0, HFC_EINVAL, "hausdorff: the mesh has no points");
  HFC_FORWARD_IF_ERROR(check_finite(y, n_mesh, "hausdorff: mesh", "point"));
  uint32_t *nn = NULL;
  double *d2 = NULL;
  hfc_chamfer_index *mesh_ix = NULL;
  int rc = 0;
  size_t n_max = n_mesh > cloud->n ? n_mesh : cloud->n;
  HFC_NEW_ARRAY(nn, n_max);
  HFC_NEW_ARRAY(d2, n_max);
  if (!nn || !d2) {
    rc = HFC_ENOMEM; /* recorded by the allocator */
    goto out;
  }
  double best = -1;
  size_t best_i = 0, best_p = 0; /* mesh point and cloud point of the maximum */
  if (side != HFC_HAUSDORFF_CM) {
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_nearest(cloud, y, n_mesh, nn, d2), out);
    for (size_t i = 0; i < n_mesh; i++)
      if (d2[i] > best) best = d2[i], best_i = i, best_p = nn[i];
  }
  if (side != HFC_HAUSDORFF_MC) {
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_create(y, n_mesh, "hausdorff: mesh", &mesh_ix), out);
    HFC_CHECK_GOTO(rc, hfc_chamfer_index_nearest(mesh_ix, cloud->xyz, cloud->n, nn, d2), out);
    /* For equal maxima within this side, the lowest mesh index wins. */
    double b = -1;
    size_t bi = 0, bp = 0;
    for (size_t j = 0; j < cloud->n; j++)
      if (d2[j] > b || (d2[j] == b && nn[j] < bi)) b = d2[j], bi = nn[j], bp = j;
    if (b > best) best = b, best_i = bi, best_p = bp;
  }
  *h = sqrt(best);
  if (arg_mesh) *arg_mesh = best_i;
  if (grad) {
    memset(grad, 0, 3 * n_mesh * sizeof *grad);
    if (best > 0) {
      double s = 1.0 / sqrt(best);
      for (int c = 0; c < 3; c++)
        grad[3 * best_i + c] = s * (y[3 * best_i + c] - cloud->xyz[3 * best_p + c]);
    }
  }
out:
  hfc_chamfer_index_free(mesh_ix);
  free(nn);
  free(d2);
  return rc;
}
