// PCL point-cloud filters behind the C interface of hfc_pcl_filter_shim.h. Every entry point
// copies the floats into a pcl::PointCloud, runs one PCL filter and copies the result back;
// all exceptions are caught here and become an hfc_error message.
#include "shim/hfc_pcl_filter_shim.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <vector>

extern "C" {
#include "core/hfc_error.h"
}

namespace {

void quiet() {
  // a function-local static is initialised once, thread-safely (C++11)
  static const bool done = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)done;
}

int check_input(const char *what, const float *xyz, size_t n) {
  if (n > (size_t)INT_MAX) return hfc_error_set(HFC_ERANGE, "%s: %zu points, too many", what, n);
  if (n && !xyz) return hfc_error_set(HFC_EINVAL, "%s: no point array", what);
  return 0;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_cloud(const float *xyz, size_t n) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->resize(n);
  for (size_t i = 0; i < n; i++) {
    (*c)[i].x = xyz[3 * i];
    (*c)[i].y = xyz[3 * i + 1];
    (*c)[i].z = xyz[3 * i + 2];
  }
  c->width = (uint32_t)n;
  c->height = 1;
  c->is_dense = true;
  return c;
}

int fail(const char *what, const char *msg) {
  char line[256];
  std::snprintf(line, sizeof line, "%s", msg);
  line[std::strcspn(line, "\r\n")] = '\0';  // one-line messages
  return hfc_error_set(HFC_EINTERNAL, "%s: PCL failed: %s", what, line);
}

void indices_to_keep(const pcl::Indices &kept, size_t n, uint8_t *keep) {
  std::memset(keep, 0, n);
  for (auto i : kept) keep[(size_t)i] = 1;
}

}  // namespace

/* Runs PCL index filter F (set up by configure) over the cloud and marks the points it keeps;
 * every exception becomes one hfc error naming the filter. */
template <class F, class Configure>
static int filter_keep(const char *what, const float *xyz, size_t n, uint8_t *keep,
                       Configure configure) {
  try {
    quiet();
    F f;
    f.setInputCloud(to_cloud(xyz, n));
    configure(f);
    pcl::Indices kept;
    f.filter(kept);
    indices_to_keep(kept, n, keep);
    return 0;
  } catch (const std::exception &e) {
    return fail(what, e.what());
  } catch (...) {
    return fail(what, "unknown exception");
  }
}

extern "C" int hfc_pcl_statistical_outliers(const float *xyz, size_t n, int mean_k, double std_mul,
                                            uint8_t *keep) {
  const char *what = "statistical outlier removal";
  int rc = check_input(what, xyz, n);
  if (rc < 0) return rc;
  if (mean_k < 1) return hfc_error_set(HFC_EINVAL, "%s: k %d is not >= 1", what, mean_k);
  if (!std::isfinite(std_mul))
    return hfc_error_set(HFC_EINVAL, "%s: std multiplier %g is not finite", what, std_mul);
  if (n <= (size_t)mean_k) {
    std::memset(keep, 1, n);
    return 0;
  }
  return filter_keep<pcl::StatisticalOutlierRemoval<pcl::PointXYZ>>(what, xyz, n, keep,
                                                                    [&](auto &f) {
                                                                      f.setMeanK(mean_k);
                                                                      f.setStddevMulThresh(std_mul);
                                                                    });
}

extern "C" int hfc_pcl_radius_outliers(const float *xyz, size_t n, double radius, int min_neighbors,
                                       uint8_t *keep) {
  const char *what = "radius outlier removal";
  int rc = check_input(what, xyz, n);
  if (rc < 0) return rc;
  if (!(radius > 0) || !std::isfinite(radius))
    return hfc_error_set(HFC_EINVAL, "%s: radius %g is not > 0", what, radius);
  if (min_neighbors < 0)
    return hfc_error_set(HFC_EINVAL, "%s: minimum neighbours %d is negative", what, min_neighbors);
  if (n == 0) return 0;
  return filter_keep<pcl::RadiusOutlierRemoval<pcl::PointXYZ>>(what, xyz, n, keep, [&](auto &f) {
    f.setRadiusSearch(radius);
    f.setMinNeighborsInRadius(min_neighbors);
  });
}

extern "C" int hfc_pcl_voxel_grid(const float *xyz, size_t n, double leaf, float **out_xyz,
                                  size_t *n_out) {
  const char *what = "voxel grid";
  *out_xyz = nullptr;
  *n_out = 0;
  int rc = check_input(what, xyz, n);
  if (rc < 0) return rc;
  if (!(leaf > 0) || !std::isfinite(leaf))
    return hfc_error_set(HFC_EINVAL, "%s: leaf size %g is not > 0", what, leaf);
  if (n == 0) {
    *out_xyz = (float *)std::malloc(1);
    return *out_xyz ? 0 : hfc_error_set(HFC_ENOMEM, "out of memory");
  }
  // PCL refuses (with a warning, returning the input) grids whose voxel count overflows int.
  double lo[3], hi[3];
  for (int c = 0; c < 3; c++) lo[c] = hi[c] = xyz[c];
  for (size_t i = 0; i < n; i++)
    for (int c = 0; c < 3; c++) {
      lo[c] = std::fmin(lo[c], xyz[3 * i + c]);
      hi[c] = std::fmax(hi[c], xyz[3 * i + c]);
    }
  double cells = 1;
  for (int c = 0; c < 3; c++) cells *= std::floor((hi[c] - lo[c]) / leaf) + 1;
  if (cells > (double)INT_MAX)
    return hfc_error_set(HFC_ERANGE,
                         "%s: leaf size %g m is too small for a %.3g x %.3g x %.3g m "
                         "cloud",
                         what, leaf, hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  try {
    quiet();
    pcl::VoxelGrid<pcl::PointXYZ> f;
    f.setInputCloud(to_cloud(xyz, n));
    f.setLeafSize((float)leaf, (float)leaf, (float)leaf);
    pcl::PointCloud<pcl::PointXYZ> out;
    f.filter(out);
    size_t m = out.size();
    float *o = (float *)std::malloc(3 * (m ? m : 1) * sizeof(float));
    if (!o) return hfc_error_set(HFC_ENOMEM, "out of memory");
    for (size_t i = 0; i < m; i++) {
      o[3 * i] = out[i].x;
      o[3 * i + 1] = out[i].y;
      o[3 * i + 2] = out[i].z;
    }
    *out_xyz = o;
    *n_out = m;
    return 0;
  } catch (const std::exception &e) {
    return fail(what, e.what());
  } catch (...) {
    return fail(what, "unknown exception");
  }
}

extern "C" int hfc_pcl_normals(const float *xyz, size_t n, int k, int n_threads, float *normals) {
  const char *what = "normal estimation";
  int rc = check_input(what, xyz, n);
  if (rc < 0) return rc;
  if (k < 3) return hfc_error_set(HFC_EINVAL, "%s: k %d is not >= 3", what, k);
  if (n < 3) return hfc_error_set(HFC_EINVAL, "%s: %zu points, at least 3 needed", what, n);
  try {
    quiet();
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> f(n_threads > 0 ? (unsigned)n_threads
                                                                         : 0u);
    f.setInputCloud(to_cloud(xyz, n));
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    f.setSearchMethod(tree);
    f.setKSearch(k < (int)n ? k : (int)n);
    pcl::PointCloud<pcl::Normal> out;
    f.compute(out);
    if (out.size() != n) return fail(what, "unexpected output size");
    for (size_t i = 0; i < n; i++) {
      float v[3] = {out[i].normal_x, out[i].normal_y, out[i].normal_z};
      float len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      bool ok = std::isfinite(len) && len > 0.5f;
      for (int c = 0; c < 3; c++) normals[3 * i + c] = ok ? v[c] / len : 0.0f;
    }
    return 0;
  } catch (const std::exception &e) {
    return fail(what, e.what());
  } catch (...) {
    return fail(what, "unknown exception");
  }
}
