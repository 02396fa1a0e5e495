/* hfc-mvs: a dense, oriented, coloured point cloud of one studio frame (recon/hfc_mvs.h,
 * docs/recon.md). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_ply.h"
#include "io/hfc_studio.h"
#include "recon/hfc_mvs.h"
#include "recon/hfc_mvs_colmap.h"

enum { ENGINE_CPU = 0, ENGINE_COLMAP = 1, ENGINE_HULL = 2 };

static struct cmdline {
  const char *studio, *masks, *output, *work;
  int frame, engine, ascii;
  hfc_mvs_opts o;
} cmd = {NULL, "masks", NULL, NULL, -1, ENGINE_CPU, 0, {0}};

static const hfc_opt OPTS[] = {
    {"studio", 0, HFC_OPT_STRING, &cmd.studio, "DIR",
     "studio folder: DIR/calib, DIR/images/camXX/NNNNNN.png; required", NULL, 0, 0},
    {"frame", 0, HFC_OPT_INT, &cmd.frame, "N", "frame index (file names NNNNNN); required", NULL,
     0, 999999},
    {"masks", 0, HFC_OPT_STRING, &cmd.masks, "SUBDIR",
     "mask folder inside DIR, SUBDIR/camXX/NNNNNN.png (default masks; gt/masks for synthetic "
     "studios)",
     NULL, 0, 0},
    {"engine", 0, HFC_OPT_CHOICE, &cmd.engine, "NAME",
     "cpu (our plane-sweep stereo), colmap (COLMAP's dense stereo; needs COLMAP with CUDA) or "
     "hull (voxel visual hull) (default cpu)",
     "cpu|colmap|hull", 0, 0},
    {"voxel", 0, HFC_OPT_DOUBLE, &cmd.o.voxel, "M", "hull voxel edge in metres (default 0.004)",
     NULL, 1e-4, 1},
    {"margin", 0, HFC_OPT_INT, &cmd.o.margin_px, "PX",
     "masks are dilated by PX pixels for the hull (default: 2 for cpu, 0 for hull)", NULL, 0,
     100},
    {"propagate", 0, HFC_OPT_INT, &cmd.o.propagate, "N",
     "cpu: propagation passes (neighbours' depths and slants) at full resolution (default 2)",
     NULL, 0, 20},
    {"hull-views", 0, HFC_OPT_INT, &cmd.o.hull_views, "N",
     "a hull cell must project into at least N images, inside each one's mask (default 0: half "
     "of the cameras that see the actor, at least 2)",
     NULL, 0, 1000},
    {"neighbors", 0, HFC_OPT_INT, &cmd.o.n_neighbors, "K",
     "cpu: stereo partner cameras per reference camera, nearest in angle first (default 2)", NULL,
     1, 16},
    {"max-angle", 0, HFC_OPT_DOUBLE, &cmd.o.max_angle, "DEG",
     "cpu: largest angle between a reference and a partner camera seen from the hull centre "
     "(default 75)",
     NULL, 1, 180},
    {"window", 0, HFC_OPT_INT, &cmd.o.window, "R",
     "cpu: NCC window radius, (2R+1)^2 pixels (default 2)", NULL, 1, 7},
    {"depth-step", 0, HFC_OPT_DOUBLE, &cmd.o.depth_step, "M",
     "cpu: depth step of the half-resolution sweep (default 0.005)", NULL, 1e-5, 1},
    {"fine-step", 0, HFC_OPT_DOUBLE, &cmd.o.fine_step, "M",
     "cpu: depth step of the full-resolution refinement (default 0.0015)", NULL, 1e-5, 1},
    {"min-ncc", 0, HFC_OPT_DOUBLE, &cmd.o.min_ncc, "S",
     "cpu: mean NCC a depth needs (default 0.4)", NULL, -1, 1},
    {"min-texture", 0, HFC_OPT_DOUBLE, &cmd.o.min_texture, "S",
     "cpu: grey standard deviation (0..1) a reference window needs (default 0.004)", NULL, 0, 1},
    {"fuse-tol", 0, HFC_OPT_DOUBLE, &cmd.o.fuse_tol, "M",
     "cpu: camera-depth agreement for fusion (default 0.006)", NULL, 1e-6, 1},
    {"min-views", 0, HFC_OPT_INT, &cmd.o.min_views, "N",
     "cpu: cameras (reference included) that must agree on a point (default 2)", NULL, 1, 100},
    {"solo-ncc", 0, HFC_OPT_DOUBLE, &cmd.o.solo_ncc, "S",
     "cpu: keep an unconfirmed depth whose NCC is at least S and whose depth-map neighbourhood "
     "is smooth (default 0.4; 2: never)",
     NULL, -1, 2},
    {"work", 0, HFC_OPT_STRING, &cmd.work, "DIR",
     "colmap: working folder, kept for inspection (default OUT.ply.colmap)", NULL, 0, 0},
    {"ascii", 0, HFC_OPT_FLAG, &cmd.ascii, NULL, "write an ascii PLY (default binary)", NULL, 0,
     0},
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT.ply", "point cloud to write; required",
     NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-mvs",
    "dense, oriented, coloured point cloud of one studio frame",
    "hfc-mvs --studio DIR --frame N [--masks SUBDIR] [--engine cpu|colmap|hull] -o OUT.ply",
    "Reads DIR/calib, DIR/images/camXX/NNNNNN.png and DIR/SUBDIR/camXX/NNNNNN.png of every\n"
    "camera and writes a PLY point cloud (binary little-endian unless --ascii) with float\n"
    "x y z nx ny nz and uchar red green blue; normals point towards the cameras that see the\n"
    "point. Engines: cpu, plane-sweep stereo with NCC restricted to the masks' visual hull, depth\n"
    "maps fused across views with a geometric consistency check; hull, the surface voxels of the\n"
    "voxel visual hull (fast; a fallback); colmap, COLMAP's image_undistorter,\n"
    "patch_match_stereo and stereo_fusion with the studio's poses (only where COLMAP has CUDA).\n"
    "A frame whose masks are all empty gives an empty cloud (0 points) and exit 0; a frame whose\n"
    "actor is in one camera only is an error. The output does not depend on --threads.",
    "hfc-mvs --studio studio --frame 0 --masks gt/masks -o cloud_000000.ply\n"
    "  hfc-mvs --studio studio --frame 0 --engine hull --voxel 0.005 -o hull_000000.ply",
    OPTS,
    0,
    0};

int main(int argc, char **argv) {
  hfc_mvs_opts_default(&cmd.o);
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.studio) return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "--studio is required"));
  if (cmd.frame < 0) return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "--frame is required"));
  if (!cmd.output) return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "-o is required"));
  if (hfc_mvs_opts_check(&cmd.o) < 0) return hfc_cli_exit(&TOOL, -1);

  hfc_studio *s = NULL;
  hfc_mesh *cloud = NULL;
  int status = 0;
  if (hfc_studio_open(cmd.studio, &s) < 0) return hfc_cli_fail(&TOOL);
  if (cmd.engine == ENGINE_COLMAP) {
    char work[4096];
    if (cmd.work)
      snprintf(work, sizeof work, "%s", cmd.work);
    else if (snprintf(work, sizeof work, "%s.colmap", cmd.output) >= (int)sizeof work) {
      hfc_error_set(HFC_ERANGE, "%s: path too long", cmd.output);
      status = hfc_cli_fail(&TOOL);
      goto out;
    }
    if (hfc_mvs_colmap_run(s, cmd.frame, cmd.masks, work, cmd.output) < 0)
      status = hfc_cli_fail(&TOOL);
    goto out;
  }
  if (hfc_mvs_run(s, cmd.masks, cmd.frame, cmd.engine == ENGINE_HULL ? HFC_MVS_HULL : HFC_MVS_CPU,
                  &cmd.o, &cloud) < 0 ||
      hfc_ply_write(cmd.output, cloud, cmd.ascii ? HFC_PLY_ASCII : HFC_PLY_BINARY_LE) < 0) {
    status = hfc_cli_fail(&TOOL);
    goto out;
  }
  hfc_info("%s: %zu points", cmd.output, cloud->n_vertices);
out:
  hfc_mesh_free(cloud);
  hfc_studio_free(s);
  return status;
}
