/* A bounding-volume hierarchy over a triangle soup, for the rigging queries: does a segment
 * cross the surface (bone-heat visibility), how often does a ray cross it (inside test), and
 * which surface point is nearest (projecting a joint back inside).
 *
 * Nodes are axis-aligned boxes split at the median of the longest axis of the triangle
 * centroids, down to 4 triangles per leaf; the build is deterministic. Queries are read-only and
 * may run concurrently from several threads. */
#ifndef HFC_MESHBVH_H
#define HFC_MESHBVH_H

#include <stddef.h>
#include <stdint.h>

typedef struct hfc_meshbvh hfc_meshbvh;

/* Builds the tree over n_tris triangles tris [3 * n_tris] (vertex indices below n_vertices) of
 * positions [3 * n_vertices]. Both arrays are copied. *out: caller frees with hfc_meshbvh_free. */
int hfc_meshbvh_build(const float *positions, size_t n_vertices, const uint32_t *tris,
                      size_t n_tris, hfc_meshbvh **out);
void hfc_meshbvh_free(hfc_meshbvh *b);

/* The fan triangles of every polygon of m (borrowed) in *tris [3 * *n_tris] (caller frees with
 * free()); HFC_EINVAL "label: mesh has no faces" when there are none. */
struct hfc_mesh;
int hfc_meshbvh_triangles(const struct hfc_mesh *m, const char *label, uint32_t **tris,
                          size_t *n_tris);
/* hfc_meshbvh_build over the fan triangles of m. */
int hfc_meshbvh_from_mesh(const struct hfc_mesh *m, const char *label, hfc_meshbvh **out);

/* 1 when the open segment a -> b crosses a triangle at a parameter t in (t_min, 1 - t_min),
 * ignoring the triangles that have vertex skip_vertex as a corner (the segment's own vertex;
 * UINT32_MAX skips none), else 0. */
int hfc_meshbvh_segment_hits(const hfc_meshbvh *b, const double a[3], const double p[3],
                             double t_min, uint32_t skip_vertex);

/* Number of triangles the ray o + t d (t > 0) crosses. */
size_t hfc_meshbvh_ray_crossings(const hfc_meshbvh *b, const double o[3], const double d[3]);

/* 1 when q is inside the closed surface: the majority of three ray-parity votes along
 * irrational-ish directions (robust to a ray grazing an edge and to small holes). */
int hfc_meshbvh_inside(const hfc_meshbvh *b, const double q[3]);

/* Nearest surface point to q: *out_point [3], the triangle index in *out_tri (may be NULL), and
 * the squared distance as the return value. */
double hfc_meshbvh_closest(const hfc_meshbvh *b, const double q[3], double out_point[3],
                           size_t *out_tri);

/* Unit normal of triangle t (counter-clockwise = outward); zero for a degenerate triangle. */
void hfc_meshbvh_tri_normal(const hfc_meshbvh *b, size_t t, double n[3]);

#endif
