/* PCL's point-cloud filters behind a C interface (hfc-chamfer's cleaning, usable by hfc-mvs and
 * hfc-template): plain float arrays in and out, no PCL type crosses. Points are x y z float
 * triples, interleaved (xyz[3 * i + c]); counts are at most INT32_MAX. Every function returns 0
 * or a negative hfc_status with one message; no exception escapes. PCL's own console output is
 * silenced (pcl::console verbosity L_ALWAYS) on the first call: its warnings would otherwise
 * print to stderr beside the tool's one error line. */
#ifndef HFC_PCL_FILTER_SHIM_H
#define HFC_PCL_FILTER_SHIM_H

#ifdef __cplusplus
extern "C" {
#endif

#include <stddef.h>
#include <stdint.h>

/* Statistical outlier removal (pcl::StatisticalOutlierRemoval): for every point, the mean
 * distance d_i to its mean_k nearest neighbours; a point is kept when d_i <= mean(d) +
 * std_mul * stddev(d) over the whole cloud. keep[n] (caller's): 1 kept, 0 removed.
 * mean_k >= 1; with n <= mean_k every point is kept. */
int hfc_pcl_statistical_outliers(const float *xyz, size_t n, int mean_k, double std_mul,
                                 uint8_t *keep);

/* Radius outlier removal (pcl::RadiusOutlierRemoval): a point is kept when at least
 * min_neighbors other points lie within radius (metres, > 0). keep[n] as above. */
int hfc_pcl_radius_outliers(const float *xyz, size_t n, double radius, int min_neighbors,
                            uint8_t *keep);

/* Voxel-grid downsampling (pcl::VoxelGrid): one point per occupied cube of side leaf (> 0; the
 * grid starts at the cloud's minimum corner), the centroid of its points, in the order of the
 * voxel index (x fastest, then y, then z). *out_xyz: 3 * *n_out floats, caller frees with free().
 * HFC_ERANGE when leaf is so small that the voxel indices would overflow (PCL would silently
 * return the input). */
int hfc_pcl_voxel_grid(const float *xyz, size_t n, double leaf, float **out_xyz, size_t *n_out);

/* Normals by PCA over the k nearest neighbours (pcl::NormalEstimationOMP with n_threads, 0:
 * OpenMP's default): unit vectors into normals[3 * n] (caller's), with an arbitrary sign
 * (orient them yourself); (0, 0, 0) for a point whose neighbourhood is degenerate. k >= 3,
 * n >= 3. */
int hfc_pcl_normals(const float *xyz, size_t n, int k, int n_threads, float *normals);

#ifdef __cplusplus
}
#endif

#endif
