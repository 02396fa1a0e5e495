/* Multi-view reconstruction of one frame of a studio (hfc-mvs): a dense, oriented, coloured point
 * cloud from calibrated images and masks. Two engines live here (docs/recon.md has the
 * details and the measured figures); the COLMAP engine is recon/hfc_mvs_colmap.h.
 *
 *  - cpu: a voxel visual hull gives every mask pixel of every camera a depth range (the first hull
 *    interval along its ray); plane-sweep stereo with NCC over fronto-parallel 5x5 windows (by
 *    default) against the best-angled neighbouring views, first at half resolution over the whole
 *    range, then refined at full resolution around the coarse winner and its neighbours, with a
 *    parabolic sub-step fit; then fusion: a depth is kept when at least min_views - 1 other
 *    cameras' depth maps agree with it (reprojected camera depth within fuse_tol) and its NCC
 *    passed min_ncc. Fused points are the mean of the agreeing back-projections.
 *  - hull: the same voxel hull; its surface voxels (occupied with an empty 6-neighbour) as points.
 *
 * Output: a point cloud (hfc_mesh with n_faces 0) with normals (unit, oriented towards the cameras
 * that see the point) and colours (from the image of the camera that sees the point best). The
 * order of the points is fixed (camera, then row-major pixel; hull: voxel order), so the cloud
 * does not depend on the thread count.
 *
 * Inputs: STUDIO/images/camXX/NNNNNN.png and STUDIO/<masks>/camXX/NNNNNN.png for every camera
 * (io/hfc_studio.h checks names and sizes). A frame whose masks are all empty gives an empty
 * cloud (0 points, status 0: the actor is not in the studio). A frame whose actor is seen by only
 * one camera is an error (HFC_EINVAL, naming the camera). */
#ifndef HFC_MVS_H
#define HFC_MVS_H

#include <stdint.h>

#include "geom/hfc_mesh.h"
#include "io/hfc_studio.h"

typedef enum hfc_mvs_engine { HFC_MVS_CPU = 0, HFC_MVS_HULL = 1 } hfc_mvs_engine;

/* Plain data; hfc_mvs_opts_default fills the defaults below. Lengths in world units (metres). */
typedef struct hfc_mvs_opts {
  int margin_px;      /* masks dilated by this many pixels for the hull (-1: the engine's
                         default, 2 for cpu, 0 for hull) */
  double voxel;       /* hull voxel edge (0.004) */
  int n_neighbors;    /* stereo partner cameras per reference camera (2) */
  double max_angle;   /* partners see the hull centre at most this many degrees apart (75) */
  int window;         /* NCC window radius in pixels: (2r+1)^2 window (2) */
  double depth_step;  /* depth step of the half-resolution sweep (0.005) */
  double fine_step;   /* depth step of the full-resolution refinement (0.0015) */
  double min_ncc;     /* mean NCC over the partners a depth needs (0.4) */
  double min_texture; /* grey standard deviation (0..1) a reference window needs (0.004) */
  double fuse_tol;    /* camera-depth agreement for fusion (0.006) */
  int min_views;      /* cameras (reference included) that must agree on a point (2) */
  int propagate;      /* PatchMatch-style propagation passes at full resolution (2) */
  int hull_views;     /* a hull cell must project into at least this many images (inside the
                         mask of each); 0: half of the cameras that see the actor, at least 2 */
  double solo_ncc;    /* a depth that no other camera confirms is still kept when its NCC is at
                         least this and at least 2 of its 8 neighbours lie within fuse_tol of it
                         in depth (0.4; above 1: never, strict min_views) */
} hfc_mvs_opts;

void hfc_mvs_opts_default(hfc_mvs_opts *o);
/* HFC_EINVAL naming the option (as the tool spells it: "--voxel") when a value is out of range. */
int hfc_mvs_opts_check(const hfc_mvs_opts *o);

/* Reconstructs frame `frame` of the studio with engine `engine`, reading the masks from
 * STUDIO/<masks_subdir>/. *out: caller frees with hfc_mesh_free (normals and colours always
 * present; n_vertices may be 0, see the top). */
int hfc_mvs_run(const hfc_studio *s, const char *masks_subdir, int64_t frame, hfc_mvs_engine engine,
                const hfc_mvs_opts *o, hfc_mesh **out);

/* Evaluation against a ground-truth surface (criterion figures of docs/recon.md).
 *  accuracy: distance of every cloud point to the nearest triangle of gt_mesh (capped at
 *    max_dist; farther points count as max_dist), summarised by the median and the mean;
 *  completeness: the fraction of gt_points (surface samples) with a cloud point within radius.
 * gt_mesh faces of any size (fans); an empty cloud has accuracy max_dist and completeness 0. */
typedef struct hfc_mvs_eval_result {
  size_t n_points;          /* cloud points */
  double accuracy_median;   /* world units */
  double accuracy_mean;     /* world units, of the capped distances */
  double accuracy_within;   /* fraction of cloud points within radius of the surface */
  double completeness;      /* fraction of gt_points with a cloud point within radius */
} hfc_mvs_eval_result;

int hfc_mvs_eval(const hfc_mesh *cloud, const hfc_mesh *gt_mesh, const hfc_mesh *gt_points,
                 double radius, double max_dist, hfc_mvs_eval_result *out);

/* Distance from p to the triangle (a, b, c), exact (closest point on the triangle, edges and
 * corners included; a degenerate triangle gives the distance to its segments). */
double hfc_mvs_point_triangle_distance(const double p[3], const double a[3], const double b[3],
                                       const double c[3]);

#endif
