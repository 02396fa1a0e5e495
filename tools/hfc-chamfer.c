/* hfc-chamfer: the Chamfer supervision of one frame: a raw point cloud cropped to the masks'
 * visual hull, cleaned of outliers, downsampled and given oriented normals. */
#include <stdio.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_ply.h"
#include "io/hfc_studio.h"
#include "recon/hfc_supervision.h"

static struct cmdline {
  const char *output, *studio, *masks;
  int frame, points;
  int hull_margin, min_views, sor_k, ror_min, normal_k;
  double sor_std, ror_radius, ror_factor;
} cmd = {NULL, NULL, "masks", -1, 10000, 2, 2, 20, 3, 16, 3.0, 0.0, 4.0};

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT.ply", "output point cloud; required", NULL, 0,
     0},
    {"studio", 0, HFC_OPT_STRING, &cmd.studio, "DIR", "studio folder (calib/, masks); required",
     NULL, 0, 0},
    {"frame", 0, HFC_OPT_INT, &cmd.frame, "N",
     "frame index (masks DIR/SUBDIR/camXX/NNNNNN.png); "
     "required",
     NULL, 0, 999999},
    {"masks", 0, HFC_OPT_STRING, &cmd.masks, "SUBDIR",
     "mask folder under DIR (gt/masks for a synthetic studio's ground truth); default masks", NULL,
     0, 0},
    {"points", 0, HFC_OPT_INT, &cmd.points, "COUNT",
     "voxel-grid target count (within 2%); 0 keeps every cleaned point; default 10000", NULL, 0,
     100000000},
    {"hull-margin", 0, HFC_OPT_INT, &cmd.hull_margin, "PX",
     "mask dilation of the hull crop; default 2", NULL, 0, 1000},
    {"min-views", 0, HFC_OPT_INT, &cmd.min_views, "N",
     "a kept point projects into at least N images; default 2", NULL, 1, 1000},
    {"sor-k", 0, HFC_OPT_INT, &cmd.sor_k, "K",
     "statistical outlier removal neighbours (0: off); default 20", NULL, 0, 1000},
    {"sor-std", 0, HFC_OPT_DOUBLE, &cmd.sor_std, "S",
     "statistical outlier threshold: mean + S stddev; default 3", NULL, 0.01, 100},
    {"ror-radius", 0, HFC_OPT_DOUBLE, &cmd.ror_radius, "M",
     "radius outlier removal radius in metres (0: --ror-factor x median spacing); default 0", NULL,
     0, 10},
    {"ror-factor", 0, HFC_OPT_DOUBLE, &cmd.ror_factor, "F",
     "automatic radius as a multiple of the median nearest-neighbour spacing; default 4", NULL,
     0.01, 1000},
    {"ror-min", 0, HFC_OPT_INT, &cmd.ror_min, "N",
     "radius outlier removal: other points needed within the radius (0: off); default 3", NULL, 0,
     1000},
    {"normal-k", 0, HFC_OPT_INT, &cmd.normal_k, "K", "normal estimation neighbours; default 16",
     NULL, 3, 1000},
    {0}};

static const hfc_tool TOOL = {
    "hfc-chamfer",
    "extract a frame's Chamfer supervision cloud from a raw point cloud",
    "hfc-chamfer IN.ply --studio DIR --frame N [--masks SUBDIR] [--points COUNT] -o OUT.ply",
    "Reads the vertices of IN.ply (faces are ignored), keeps the points inside the visual hull\n"
    "of frame N's masks, removes outliers (PCL statistical, then radius outlier removal),\n"
    "downsamples with a voxel grid whose leaf is searched to land within 2% of COUNT, estimates\n"
    "normals (PCA over the --normal-k nearest points) and orients them towards the cameras that\n"
    "see each point. OUT.ply is binary little-endian PLY: one vertex element with float32\n"
    "x y z nx ny nz (24 bytes a point), no faces. A non-finite coordinate in IN.ply, empty\n"
    "masks or a cloud with no point in the hull is an error; nothing is written then.",
    "hfc-chamfer mvs/000012.ply --studio studio --frame 12 --masks gt/masks -o sup/000012.ply",
    OPTS,
    1,
    1};

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.output || !cmd.studio || cmd.frame < 0) {
    hfc_error_set(HFC_EINVAL, "%s required",
                  !cmd.output   ? "-o OUT.ply is"
                  : !cmd.studio ? "--studio DIR is"
                                : "--frame N is");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  hfc_supervision_opts o = hfc_supervision_opts_default();
  o.masks_subdir = cmd.masks;
  o.target_points = (size_t)cmd.points;
  o.hull_margin_px = cmd.hull_margin;
  o.hull_min_views = cmd.min_views;
  o.sor_k = cmd.sor_k;
  o.sor_std = cmd.sor_std;
  o.ror_radius = cmd.ror_radius;
  o.ror_spacing_factor = cmd.ror_factor;
  o.ror_min_neighbors = cmd.ror_min;
  o.normal_k = cmd.normal_k;
  rc = hfc_supervision_opts_check(&o);
  if (rc < 0) return hfc_cli_exit(&TOOL, rc);

  const char *in = argv[argi];
  hfc_studio *s = NULL;
  hfc_mesh *cloud = NULL, *sup = NULL;
  hfc_supervision_stats st;
  HFC_CHECK_GOTO(rc, hfc_ply_read(in, &cloud), out);
  HFC_CHECK_GOTO(rc, hfc_studio_open(cmd.studio, &s), out);
  HFC_CHECK_GOTO(rc, hfc_supervision_extract(s, cloud, in, cmd.frame, &o, &sup, &st), out);
  HFC_CHECK_GOTO(rc, hfc_ply_write(cmd.output, sup, HFC_PLY_BINARY_LE), out);
  hfc_info("%s: %zu of %zu points (hull %zu, SOR %zu, ROR %zu at %.4g m, leaf %.4g m)", cmd.output,
           st.n_output, st.n_input, st.n_hull, st.n_sor, st.n_ror, st.ror_radius, st.leaf);
out:
  hfc_mesh_free(cloud);
  hfc_mesh_free(sup);
  hfc_studio_free(s);
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
