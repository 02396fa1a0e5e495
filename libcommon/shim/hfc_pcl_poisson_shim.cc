// pcl::Poisson behind a C interface (see hfc_pcl_poisson_shim.h). Every entry point catches
// all exceptions and turns them into an hfc_error message.
#include "shim/hfc_pcl_poisson_shim.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/surface/poisson.h>

extern "C" {
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
}

namespace {

// PoissonRecon (PCL's 3rdparty/poisson4) printf()s diagnostics such as "Vertex pair not in
// list" to stdout, which a library must never write to: stdout goes to /dev/null for the
// duration of the call (the repair in recon/hfc_meshclean handles what those messages
// report). Not thread-safe with other stdout writers; tools reconstruct on one thread.
class StdoutMute {
 public:
  StdoutMute() {
    std::fflush(stdout);
    saved_ = dup(1);
    int null = open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) dup2(null, 1);
    if (null >= 0) close(null);
  }
  ~StdoutMute() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      dup2(saved_, 1);
      close(saved_);
    }
  }
  StdoutMute(const StdoutMute &) = delete;
  StdoutMute &operator=(const StdoutMute &) = delete;

 private:
  int saved_;
};

}  // namespace

extern "C" hfc_poisson_opts hfc_poisson_opts_default(void) {
  hfc_poisson_opts o;
  o.depth = 8;
  o.min_depth = 5;
  o.samples_per_node = 1.5f;
  o.scale = 1.1f;
  o.point_weight = 4.0f;
  o.solver_divide = 8;
  o.iso_divide = 8;
  o.degree = 2;
  return o;
}

extern "C" int hfc_poisson_reconstruct(const float *xyz, const float *normals, size_t n,
                                       const hfc_poisson_opts *o, const char *label,
                                       float **out_xyz, size_t *n_vertices, uint32_t **out_tris,
                                       size_t *n_triangles) {
  *out_xyz = nullptr;
  *out_tris = nullptr;
  *n_vertices = *n_triangles = 0;
  if (!label) label = "poisson";
  if (n == 0) return hfc_error_set(HFC_EINVAL, "%s: no points to reconstruct", label);
  if (!o || o->depth < 1 || o->depth > 14 || o->min_depth < 1 || o->min_depth > o->depth ||
      !(o->samples_per_node >= 1.0f) || !(o->scale > 1.0f) || !(o->point_weight >= 0.0f) ||
      o->solver_divide < 1 || o->iso_divide < 1 || o->degree < 1 || o->degree > 5)
    return hfc_error_set(HFC_EINVAL, "%s: bad Poisson options", label);
  try {
    pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>);
    cloud->resize(n);
    for (size_t i = 0; i < n; i++) {
      pcl::PointNormal &p = (*cloud)[i];
      p.x = xyz[3 * i];
      p.y = xyz[3 * i + 1];
      p.z = xyz[3 * i + 2];
      p.normal_x = normals[3 * i];
      p.normal_y = normals[3 * i + 1];
      p.normal_z = normals[3 * i + 2];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) ||
          !std::isfinite(p.normal_x) || !std::isfinite(p.normal_y) || !std::isfinite(p.normal_z))
        return hfc_error_set(HFC_ERANGE, "%s: point %zu is not finite", label, i);
    }
    pcl::Poisson<pcl::PointNormal> poisson;
    poisson.setDepth(o->depth);
    poisson.setMinDepth(o->min_depth);
    poisson.setSamplesPerNode(o->samples_per_node);
    poisson.setScale(o->scale);
    poisson.setPointWeight(o->point_weight);
    poisson.setSolverDivide(o->solver_divide);
    poisson.setIsoDivide(o->iso_divide);
    poisson.setDegree(o->degree);
    poisson.setConfidence(false);
    poisson.setOutputPolygons(false);  // triangles only
    poisson.setManifold(true);         // polygons split at their barycentre, never into fans
    poisson.setInputCloud(cloud);
    pcl::PointCloud<pcl::PointNormal> verts;
    std::vector<pcl::Vertices> polys;
    {
      StdoutMute mute;
      poisson.reconstruct(verts, polys);
    }
    size_t nt = 0;
    for (const pcl::Vertices &p : polys)
      if (p.vertices.size() >= 3) nt += p.vertices.size() - 2;
    if (verts.empty() || nt == 0)
      return hfc_error_set(HFC_EINTERNAL, "%s: Poisson reconstruction returned no surface", label);
    float *V = static_cast<float *>(hfc_malloc_array(3 * verts.size(), sizeof(float)));
    uint32_t *T = static_cast<uint32_t *>(hfc_malloc_array(3 * nt, sizeof(uint32_t)));
    if (!V || !T) {
      std::free(V);
      std::free(T);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
    }
    for (size_t i = 0; i < verts.size(); i++) {
      V[3 * i] = verts[i].x;
      V[3 * i + 1] = verts[i].y;
      V[3 * i + 2] = verts[i].z;
    }
    size_t k = 0;
    for (const pcl::Vertices &p : polys) {
      for (size_t j = 1; j + 1 < p.vertices.size(); j++) {
        uint32_t a = p.vertices[0], b = p.vertices[j], c = p.vertices[j + 1];
        if (a >= verts.size() || b >= verts.size() || c >= verts.size()) {
          std::free(V);
          std::free(T);
          return hfc_error_set(HFC_EINTERNAL, "%s: Poisson returned a bad vertex index", label);
        }
        T[k++] = a;
        T[k++] = b;
        T[k++] = c;
      }
    }
    *out_xyz = V;
    *out_tris = T;
    *n_vertices = verts.size();
    *n_triangles = nt;
    return HFC_OK;
  } catch (const std::exception &e) {
    return hfc_error_set(HFC_EINTERNAL, "%s: PCL Poisson failed: %s", label, e.what());
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "%s: PCL Poisson failed: unknown exception", label);
  }
}
