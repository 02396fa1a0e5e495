/* Chamfer supervision extraction (hfc-chamfer): from a frame's raw point cloud (an MVS cloud),
 * the clean, oriented, downsampled cloud that the Chamfer loss reads. Stages, in order:
 *   1. crop to the visual hull of the frame's masks (recon/hfc_hull.h);
 *   2. statistical outlier removal (PCL), then radius outlier removal (PCL);
 *   3. voxel-grid downsampling to about target_points (the leaf size is searched);
 *   4. normals by PCA over the k nearest neighbours (PCL), oriented towards the cameras that
 *      see the point (a per-camera splatted depth buffer of the cloud decides visibility).
 * docs/recon.md has the defaults and the measured numbers. */
#ifndef HFC_SUPERVISION_H
#define HFC_SUPERVISION_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_mesh.h"
#include "io/hfc_studio.h"

typedef struct hfc_supervision_opts {
  const char *masks_subdir;  /* borrowed; default "masks" */
  int hull_margin_px;        /* mask dilation for the crop, pixels; default 2 */
  int hull_min_views;        /* a kept point projects into at least this many images; 2 */
  int sor_k;                 /* statistical outlier removal: neighbours; 0 disables; 20 */
  double sor_std;            /* ... threshold mean + sor_std * stddev of the mean distances; 3 */
  double ror_radius;         /* radius outlier removal: radius (m); 0: ror_spacing_factor times
                                the median nearest-neighbour spacing after step 2's SOR */
  double ror_spacing_factor; /* 4 */
  int ror_min_neighbors;     /* at least this many other points within the radius; 0 disables; 3 */
  size_t target_points;      /* downsampling target; 0 keeps every cleaned point; 10000 */
  double count_tolerance;    /* the leaf search stops within this fraction of the target; 0.02 */
  int normal_k;              /* neighbours of the normal estimation; 16 */
} hfc_supervision_opts;

hfc_supervision_opts hfc_supervision_opts_default(void);
/* One place for the option checks; messages name the option ("--sor-std: ..."). */
int hfc_supervision_opts_check(const hfc_supervision_opts *o);

typedef struct hfc_supervision_stats {
  size_t n_input;     /* points read */
  size_t n_hull;      /* after the crop */
  size_t n_sor;       /* after statistical outlier removal */
  size_t n_ror;       /* after radius outlier removal */
  size_t n_output;    /* written (after downsampling; points without a normal dropped) */
  size_t n_no_normal; /* dropped: degenerate neighbourhood */
  size_t n_unseen;    /* not oriented by a camera (by their neighbours instead) */
  double ror_radius;  /* the radius used (m) */
  double leaf;        /* voxel leaf used (m); 0 when not downsampled */
} hfc_supervision_stats;

/* Runs stages 1-4 on the vertices of `cloud` (faces are ignored) with frame `frame`'s masks of
 * studio s. *out: a point cloud with positions and unit normals; caller frees with
 * hfc_mesh_free. Errors: every mask of the frame empty (naming the masks folder), no point left
 * after a stage (naming `label`, the input's name, and the stage). stats may be NULL. */
int hfc_supervision_extract(const hfc_studio *s, const hfc_mesh *cloud, const char *label,
                            int64_t frame, const hfc_supervision_opts *o, hfc_mesh **out,
                            hfc_supervision_stats *stats);

/* Orients normals[3 * n] in place towards the cameras that see each point. Per camera, a depth
 * buffer of the points splatted as squares of about 2 * spacing (world); a point is seen when
 * its depth is within max(3 * spacing, 1 cm) of the buffer at its pixel, and a seeing camera
 * votes n . (C - p) / |C - p| unless that is within 0.2 of 0 (grazing: the depth test cannot
 * tell the silhouette's front from just behind it). A point with a non-zero vote sum takes its
 * sign. The others (*n_unseen of them; may be NULL) are decided from their 8 nearest neighbours
 * (the sign agreeing best with the decided ones), round after round; what no round reaches
 * faces away from the centroid of all points. */
int hfc_supervision_orient_normals(const hfc_studio *s, const float *xyz, size_t n, double spacing,
                                   float *normals, size_t *n_unseen);

#endif
