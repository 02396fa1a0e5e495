/* Chamfer and Hausdorff distances between a mesh's points and a target point cloud, with
 * gradients with respect to the mesh points (the Chamfer loss L_cf, and the evaluation's
 * Chamfer / Hausdorff distances; docs/recon.md has the formulas).
 *
 * Notation: mesh points y_i (i < M, double, the side that moves), cloud points p_j (j < N).
 *   a_i = min_j |y_i - p_j|   (mesh -> cloud; nearest cloud point j(i))
 *   b_j = min_i |p_j - y_i|   (cloud -> mesh; nearest mesh point i(j))
 * With power q (2: squared distances, 1: distances) and a reduction R (mean or sum):
 *   A = R_i a_i^q,  B = R_j b_j^q,  value = w_mc * A + w_cm * B.
 * The Hausdorff distances are H_mc = max_i a_i, H_cm = max_j b_j, H = max(H_mc, H_cm).
 *
 * Gradients (d value / d y_i), accumulated into grad[3 * M]:
 *   from A: w_mc * r_M * q * a_i^(q-2) (y_i - p_j(i))
 *   from B: for every j with i(j) = i, w_cm * r_N * q * b_j^(q-2) (y_i - p_j)
 * (r_M = 1/M for the mean, 1 for the sum; for q = 1 a zero distance contributes 0, the
 * subgradient). The cloud is constant: the cloud -> mesh term moves the nearest mesh point.
 * The Hausdorff gradient flows to the one mesh point of the maximum (for H_cm, the nearest mesh
 * point of the farthest cloud point).
 *
 * Nearest neighbours are exact: a FLANN single kd-tree (FLANN_INDEX_KDTREE_SINGLE, eps 0,
 * FLANN_CHECKS_UNLIMITED) in double precision over the target's coordinates, queried for two
 * neighbours; when the second is as close as the first (a tie, to 1e-9 relative) a radius search
 * collects every tied point. Ties are broken by the lowest index, distances recomputed here in
 * double, so results do not depend on the tree layout or on the thread count. Queries run in
 * parallel (OpenMP); sums are taken in index order, so values are bitwise reproducible for any
 * thread count. */
#ifndef HFC_CHAMFER_H
#define HFC_CHAMFER_H

#include <stddef.h>
#include <stdint.h>

/* An exact nearest-neighbour index over a fixed point set (the target cloud; built once and
 * reused for every evaluation). Opaque; owned by the creator: hfc_chamfer_index_free. Each query
 * is parallel inside (OpenMP); do not query from several threads at once (FLANN's C API writes
 * a global log level on every call). */
typedef struct hfc_chamfer_index hfc_chamfer_index;

/* Copies xyz[3 * n] (x y z interleaved). n >= 1, every coordinate finite (HFC_ERANGE otherwise:
 * "<label>: point 12 has a non-finite coordinate"). label names the set in messages. */
int hfc_chamfer_index_create(const double *xyz, size_t n, const char *label,
                             hfc_chamfer_index **out);
/* The same from float coordinates (a PLY's positions). */
int hfc_chamfer_index_create_f(const float *xyz, size_t n, const char *label,
                               hfc_chamfer_index **out);
void hfc_chamfer_index_free(hfc_chamfer_index *ix);
size_t hfc_chamfer_index_size(const hfc_chamfer_index *ix);
/* Borrowed: the indexed points, 3 * size doubles. */
const double *hfc_chamfer_index_points(const hfc_chamfer_index *ix);

/* For each query q[3 * k .. 3 * k + 2], k < n_q: the index of its nearest indexed point
 * (lowest index among ties) into nn[k] and the squared distance into d2[k] (either may be
 * NULL). Queries must be finite (HFC_ERANGE). Parallel over queries. */
int hfc_chamfer_index_nearest(const hfc_chamfer_index *ix, const double *q, size_t n_q,
                              uint32_t *nn, double *d2);

/* The k nearest indexed points of each query (k <= size), nearest first, into idx[k * n_q] and
 * squared distances d2[k * n_q] (may be NULL). Exact, but ties are ordered as FLANN finds them
 * (use hfc_chamfer_index_nearest where ties matter). */
int hfc_chamfer_index_knn(const hfc_chamfer_index *ix, const double *q, size_t n_q, int k,
                          uint32_t *idx, double *d2);

/* The median, over the indexed points, of the distance to the nearest *other* indexed point
 * (a duplicate counts as 0): the cloud's sampling spacing, for radius defaults. 0 for a single
 * point. */
int hfc_chamfer_index_spacing(const hfc_chamfer_index *ix, double *median_nn);

typedef enum hfc_chamfer_reduction {
  HFC_CHAMFER_MEAN = 0, /* divide each direction by its point count */
  HFC_CHAMFER_SUM = 1
} hfc_chamfer_reduction;

typedef struct hfc_chamfer_opts {
  int power;     /* q: 2 (squared distances, the loss) or 1 (distances, the evaluation) */
  int reduction; /* hfc_chamfer_reduction */
  double w_mc;   /* weight of A (mesh -> cloud); 0 skips that direction */
  double w_cm;   /* weight of B (cloud -> mesh); 0 skips it (and its per-call mesh tree) */
} hfc_chamfer_opts;

/* The loss: q = 2, mean, w_mc = w_cm = 1 (METHOD.md's L_cf, normalised per direction). */
hfc_chamfer_opts hfc_chamfer_opts_loss(void);
/* The evaluation's "two-sided Chamfer distance": q = 1, mean, w_mc = w_cm = 0.5, i.e. the
 * average of the two mean nearest distances (metres). */
hfc_chamfer_opts hfc_chamfer_opts_eval(void);
/* HFC_EINVAL naming the field for a bad power, reduction or a negative/non-finite weight. */
int hfc_chamfer_opts_check(const hfc_chamfer_opts *o);

typedef struct hfc_chamfer_result {
  double value;         /* w_mc * A + w_cm * B */
  double mesh_to_cloud; /* A (0 when w_mc == 0) */
  double cloud_to_mesh; /* B (0 when w_cm == 0) */
  double hausdorff_mc;  /* H_mc = max_i a_i (0 when w_mc == 0) */
  double hausdorff_cm;  /* H_cm = max_j b_j (0 when w_cm == 0) */
  double hausdorff;     /* max(H_mc, H_cm) over the directions computed */
} hfc_chamfer_result;

/* Chamfer between the mesh points y[3 * n_mesh] (n_mesh >= 1, finite) and the indexed cloud.
 * grad: NULL, or 3 * n_mesh doubles, overwritten with d value / d y. The cloud -> mesh
 * direction builds a kd-tree over y on each call (a few ms for 5,000 points). */
int hfc_chamfer_eval(const hfc_chamfer_index *cloud, const double *y, size_t n_mesh,
                     const hfc_chamfer_opts *o, hfc_chamfer_result *res, double *grad);

typedef enum hfc_hausdorff_side {
  HFC_HAUSDORFF_MC = 0,  /* H_mc = max_i min_j |y_i - p_j| */
  HFC_HAUSDORFF_CM = 1,  /* H_cm = max_j min_i |p_j - y_i| */
  HFC_HAUSDORFF_BOTH = 2 /* H = max(H_mc, H_cm); a tie goes to H_mc */
} hfc_hausdorff_side;

/* Hausdorff distance (not squared) and, when grad is not NULL (3 * n_mesh doubles, overwritten),
 * its gradient: the unit vector (y_i - p_j) / |y_i - p_j| at the one mesh point i of the
 * maximum (lowest index among equal maxima), zero elsewhere; all zero when the maximum is 0.
 * *arg_mesh (may be NULL) receives that i. */
int hfc_chamfer_hausdorff(const hfc_chamfer_index *cloud, const double *y, size_t n_mesh, int side,
                          double *h, double *grad, size_t *arg_mesh);

#endif
