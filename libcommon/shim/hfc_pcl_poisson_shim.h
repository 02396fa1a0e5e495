/* PCL's Poisson surface reconstruction (Kazhdan, Bolitho, Hoppe 2006; pcl::Poisson, PCL 1.13)
 * behind a C interface. Points and normals in, an indexed triangle mesh out. No exception
 * escapes: every failure is a negative hfc_status with one message. */
#ifndef HFC_PCL_POISSON_SHIM_H
#define HFC_PCL_POISSON_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Options (pcl::Poisson's setters of the same names). */
typedef struct hfc_poisson_opts {
  int depth;              /* maximum octree depth, 1..14 (8: ~1/256 of the bounding cube) */
  int min_depth;          /* coarsest depth of the solver, >= 1 */
  float samples_per_node; /* minimum points per octree leaf, >= 1; 1-5 clean, 15-20 noisy */
  float scale;            /* reconstruction cube / bounding cube of the points, > 1 */
  float point_weight;     /* screening weight (0: unscreened Poisson) */
  int solver_divide;      /* block Gauss-Seidel depth */
  int iso_divide;         /* block iso-surface extraction depth */
  int degree;             /* B-spline degree, 1..5 */
} hfc_poisson_opts;

/* depth 8, min_depth 5, samples_per_node 1.5, scale 1.1, point_weight 4, solver/iso divide 8,
 * degree 2. */
hfc_poisson_opts hfc_poisson_opts_default(void);

/* Reconstructs a surface from n oriented points (xyz[3n], normals[3n], both borrowed; normals
 * point outwards and need not be unit). Output: *out_xyz [3 *n_vertices] and *out_tris
 * [3 *n_triangles] (counter-clockwise seen from outside), caller frees both with free().
 * HFC_EINVAL for n == 0 or bad options (naming label), HFC_EINTERNAL when PCL throws or
 * returns no triangles. */
int hfc_poisson_reconstruct(const float *xyz, const float *normals, size_t n,
                            const hfc_poisson_opts *opts, const char *label, float **out_xyz,
                            size_t *n_vertices, uint32_t **out_tris, size_t *n_triangles);

#ifdef __cplusplus
}
#endif

#endif
