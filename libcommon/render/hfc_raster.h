/* Z-buffer triangle rasteriser (CPU, OpenMP, deterministic).
 *
 * Conventions (docs/render.md has the details):
 *  - Camera: pinhole fx, fy, cx, cy in COLMAP's pixel convention (the top-left pixel covers
 *    [0,1)x[0,1), its centre is (0.5, 0.5)); pose world-to-camera x_cam = R x_world + t with R
 *    row-major (geom/hfc_camera.h). Lens distortion is not supported: undistort the images
 *    first, or accept the error (hfc_raster_camera_from_intrinsics refuses a distorted camera).
 *  - A pixel (px, py) is sampled at its centre (px + 0.5, py + 0.5) only; projected vertices
 *    are snapped to 1/256 pixel and edge functions are evaluated exactly in 64-bit integers.
 *  - Fill rule: top-left (Direct3D/OpenGL). A pixel centre exactly on an edge belongs to the
 *    triangle for which that edge is a top edge (horizontal, interior below) or a left edge.
 *    Triangles that share an edge therefore never leave a crack and never cover a pixel twice.
 *  - Both windings are drawn (no back-face culling); the nearest surface wins; equal depths go
 *    to the smaller triangle index, so the result does not depend on the thread count.
 *  - Near plane: triangles are clipped against z_cam = znear in camera space; parts behind it
 *    are dropped. Triangles are also clipped to a guard band of one image size around the
 *    image so that the fixed-point coordinates cannot overflow.
 *  - Per covered pixel: triangle index, depth (camera z of the surface point on the pixel
 *    centre's ray), perspective-correct barycentrics (b0, b1, b2) of the ORIGINAL triangle's
 *    corners (also for clipped triangles; clamped to [0, 1] and renormalised, since pixel
 *    centres near an edge may fall up to 1/256 px outside after snapping), the interpolated
 *    vertex normal (normalised; world space, as the mesh gives it) and the interpolated UV.
 *    Background pixels: triangle -1, depth +inf, barycentrics, normal and UV 0.
 *
 * Buffers grow to the largest mesh seen and are reused: after the first frame of a given mesh
 * size, hfc_raster_draw allocates nothing. */
#ifndef HFC_RASTER_H
#define HFC_RASTER_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_camera.h"
#include "geom/hfc_mesh.h"

typedef struct hfc_raster hfc_raster;

typedef struct hfc_raster_camera {
  double fx, fy, cx, cy; /* pixels, COLMAP convention */
  double R[9];           /* world to camera, row-major */
  double t[3];
  double znear; /* > 0, camera z below which surfaces are clipped (world units) */
} hfc_raster_camera;

/* Default near plane, world units (metres in the studio). */
#define HFC_RASTER_ZNEAR_DEFAULT 1e-3

/* Camera from the general intrinsics; HFC_EUNSUPPORTED when any distortion coefficient is
 * non-zero (undistort first). label prefixes the message. */
int hfc_raster_camera_from_intrinsics(const hfc_intrinsics *K, const double R[9],
                                      const double t[3], double znear, const char *label,
                                      hfc_raster_camera *out);
/* The same camera for an image s times larger in each direction (supersampling): fx, fy, cx,
 * cy scaled by s, which is exact in COLMAP's pixel convention. */
hfc_raster_camera hfc_raster_camera_scaled(const hfc_raster_camera *cam, int s);

/* The geometry to draw; every array is borrowed for the duration of the call.
 * Exactly one of positions / positions_d is set. */
typedef struct hfc_raster_mesh {
  size_t n_vertices;
  const float *positions;    /* [3 n_vertices] world xyz, or NULL */
  const double *positions_d; /* [3 n_vertices] world xyz, or NULL */
  size_t n_triangles;
  const uint32_t *triangles; /* [3 n_triangles] vertex indices */
  const float *normals;      /* [3 n_vertices] per-vertex normals, or NULL (normal output 0) */
  const float *uvs;          /* [2 n_vertices] per-vertex UV, or NULL */
  const float *corner_uvs;   /* [6 n_triangles] UV per triangle corner (u0 v0 u1 v1 u2 v2);
                                wins over uvs; or NULL */
} hfc_raster_mesh;

/* Borrows a triangle hfc_mesh (every face of 3 corners; hfc_mesh_triangulate first): positions,
 * face_vertices as triangles, normals and per-vertex uvs when present. Per-corner texcoords are
 * not converted (fill corner_uvs yourself). HFC_EINVAL naming label for a non-triangle face.
 * *out borrows m's arrays: valid while m is. */
int hfc_raster_mesh_from_mesh(const hfc_mesh *m, const char *label, hfc_raster_mesh *out);

/* Checks counts, indices (< n_vertices) and that the positions are finite. label prefixes the
 * message ("gt/meshes/000003.ply: vertex 7 is not finite"). hfc_raster_draw calls it. */
int hfc_raster_mesh_check(const hfc_raster_mesh *m, const char *label);

/* New rasteriser for width x height pixels (1..HFC_IMAGE_MAX_DIM). Caller frees with
 * hfc_raster_free. */
int hfc_raster_create(int width, int height, hfc_raster **out);
void hfc_raster_free(hfc_raster *r);
int hfc_raster_width(const hfc_raster *r);
int hfc_raster_height(const hfc_raster *r);

/* Diagnostics for tests: when on, hfc_raster_draw also counts, per pixel, how many triangles
 * cover its centre (every depth, not only the nearest). Off by default. */
void hfc_raster_set_count_coverage(hfc_raster *r, int on);

/* Draws the mesh, replacing the previous frame. label names the mesh in messages. */
int hfc_raster_draw(hfc_raster *r, const hfc_raster_mesh *m, const hfc_raster_camera *cam,
                    const char *label);

/* Per-pixel results of the last draw, row-major (index y * width + x). Borrowed, valid until
 * the next draw or free. */
const int32_t *hfc_raster_triangle_ids(const hfc_raster *r); /* -1: background */
const float *hfc_raster_depth(const hfc_raster *r);          /* camera z; +inf background */
const float *hfc_raster_barycentrics(const hfc_raster *r);   /* [3 per pixel] */
const float *hfc_raster_normals(const hfc_raster *r);        /* [3 per pixel], unit or 0 */
const float *hfc_raster_uvs(const hfc_raster *r);            /* [2 per pixel] */
/* Coverage counts (hfc_raster_set_count_coverage), or NULL when off. */
const uint16_t *hfc_raster_coverage(const hfc_raster *r);

/* Per-vertex flags of hfc_raster_vertex_flags. */
enum {
  HFC_RASTER_VISIBLE = 1u << 0, /* in front of znear, projects into the image, not occluded */
  HFC_RASTER_BOUNDARY = 1u << 1 /* visible and background in its 3x3 pixel neighbourhood */
};
/* Default relative depth tolerance of the visibility test. */
#define HFC_RASTER_VIS_REL_TOL 1e-2

/* Visibility and boundary flags for every vertex of the mesh of the last draw (same mesh and
 * camera must be passed). A vertex projecting to pixel p = floor(u, v) is visible when p is in
 * the image and either p shows background, or p shows a triangle that has the vertex as a
 * corner, or z_vertex <= depth(p) * (1 + rel_tol) (rel_tol: HFC_RASTER_VIS_REL_TOL is a good
 * start; it absorbs the depth change across the part of a pixel between the vertex and the
 * pixel centre). A visible vertex is a boundary vertex (METHOD.md section 4) when any of the 3x3
 * pixels around p (p included) inside the image is background; pixels outside the image do not
 * count, so the image border is not a silhouette. flags: [n_vertices], caller-owned. */
int hfc_raster_vertex_flags(const hfc_raster *r, const hfc_raster_mesh *m,
                            const hfc_raster_camera *cam, double rel_tol, uint8_t *flags);

/* Area-weighted vertex normals (unit; 0 for vertices of no non-degenerate triangle) into
 * normals [3 n_vertices], caller-owned. Counter-clockwise triangles (seen from the front, as
 * the mesh formats store them) give outward normals. */
int hfc_raster_vertex_normals(const hfc_raster_mesh *m, float *normals);

#endif
