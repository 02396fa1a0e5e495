/* A person-specific template mesh from rest-pose scan frames (hfc-template; docs/recon.md):
 *   oriented cloud(s) -> PCL Poisson -> weld, outward orientation, largest component
 *   -> trimmed to the visual hull of every frame and closed again -> QEM decimation to the
 *   target vertex count -> per-vertex colour from the images (z-buffer visibility, view-angle
 *   weights, masks) -> watertight triangle mesh with vertex normals and colours.
 *
 * Frames: template coordinates are the world coordinates of the first frame. Frame i's world
 * is reached by the rigid motion X_i = R_i X + t_i (frame_R / frame_t; identity for a fixed
 * actor, a rotation about +Y for a turntable). Clouds are given in template coordinates. */
#ifndef HFC_TEMPLATE_H
#define HFC_TEMPLATE_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_mesh.h"
#include "io/hfc_studio.h"
#include "recon/hfc_meshclean.h"
#include "shim/hfc_pcl_poisson_shim.h"

typedef struct hfc_template_opts {
  size_t target_vertices;     /* QEM target (default 5000) */
  hfc_poisson_opts poisson;   /* default hfc_poisson_opts_default() with depth 9 */
  int hull_margin_px;         /* masks dilated by this before the hull test (default 2) */
  int hull_min_views;         /* hull: a point must be seen by at least this many cameras (2) */
  double max_normal_turn_deg; /* QEM flip test (80) */
  int colour;                 /* 1: per-vertex colour from the images (default) */
  double colour_min_cos;      /* views more grazing than this cosine do not count (0.2) */
  double colour_power;        /* weight = cos^power (2) */
} hfc_template_opts;

hfc_template_opts hfc_template_opts_default(void);

/* One frame of the studio: its index and the rigid motion from template coordinates to its
 * world (row-major R). */
typedef struct hfc_template_frame {
  int64_t frame;
  double R[9], t[3];
} hfc_template_frame;

typedef struct hfc_template_stats {
  size_t n_points;         /* cloud points used (inside every hull, unit normal) */
  size_t n_points_dropped; /* cloud points outside a hull or without a normal */
  size_t n_poisson_vertices, n_poisson_faces;
  size_t n_poisson_components;
  size_t n_trimmed_faces;     /* Poisson faces removed by the hull */
  size_t n_coloured;          /* vertices seen by at least one camera */
  hfc_meshclean_report final; /* of the output mesh */
} hfc_template_stats;

/* Builds the template. cloud: points with normals (normals required; colours ignored),
 * borrowed; n_frames >= 1 frames of the studio s (borrowed), masks read from
 * STUDIO/<masks_subdir>/camXX/NNNNNN.png and images from STUDIO/images/... (for colour).
 * *out: a watertight triangle mesh with normals and colours; caller frees with hfc_mesh_free.
 * Errors (one message): an empty cloud or one without normals (naming cloud_label), no point
 * inside the visual hull, a Poisson failure, a result that is not watertight. */
int hfc_template_build(const hfc_studio *s, const char *masks_subdir,
                       const hfc_template_frame *frames, size_t n_frames, const hfc_mesh *cloud,
                       const char *cloud_label, const hfc_template_opts *opts, hfc_mesh **out,
                       hfc_template_stats *stats);

/* Per-vertex colour of the triangle mesh m (template coordinates; normals computed when m has
 * none) from every camera of every frame: a vertex counts in a view when the z-buffer
 * (render/hfc_raster) shows it unoccluded and not on the silhouette, it projects into the
 * mask, and its normal faces the camera by more than min_cos; the colour is the bilinear
 * image sample, weighted by cos^power. Vertices no view sees take the mean of their coloured
 * neighbours (repeated until every vertex is reached). Fills m->colors (allocated if NULL).
 * *n_coloured (may be NULL): vertices seen directly. Lens distortion is refused
 * (HFC_EUNSUPPORTED). */
int hfc_template_colour(const hfc_studio *s, const char *masks_subdir,
                        const hfc_template_frame *frames, size_t n_frames, double min_cos,
                        double power, hfc_mesh *m, size_t *n_coloured);

/* Surface distance between two triangle meshes, for evaluation: n_samples points drawn
 * uniformly by area on each (deterministic for seed), exact point-to-triangle distances to
 * the other surface (uniform grid over its triangles). mean_ab: mean distance from a's
 * samples to b; chamfer = (mean_ab + mean_ba) / 2; p95 and max of each side.
 * When s is not NULL, b is the reference in template coordinates and only b's samples that
 * some camera of some frame sees (within 5 mm of b's own z-buffer) count for the b -> a side:
 * surface no camera sees (legs under a skirt) cannot be scanned. n_ba: samples used. */
typedef struct hfc_surface_distance {
  double mean_ab, mean_ba, chamfer, p95_ab, p95_ba, max_ab, max_ba;
  size_t n_ba;
} hfc_surface_distance;
int hfc_template_surface_distance(const hfc_mesh *a, const hfc_mesh *b, size_t n_samples,
                                  uint64_t seed, const hfc_studio *s,
                                  const hfc_template_frame *frames, size_t n_frames,
                                  hfc_surface_distance *out);

#endif
