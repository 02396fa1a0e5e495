/* hfc-cloudeval: accuracy and completeness of a point cloud against a ground-truth surface
 * (hfc_mvs_eval, recon/hfc_mvs.h); the figures of bench/mvs.sh and docs/recon.md. */
#include <stdio.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_meshio.h"
#include "recon/hfc_mvs.h"

static struct cmdline {
  const char *mesh, *points;
  double radius, cap;
} cmd = {NULL, NULL, 0.01, 0.1};

static const hfc_opt OPTS[] = {
    {"mesh", 0, HFC_OPT_STRING, &cmd.mesh, "GT.ply",
     "ground-truth surface (any mesh format hfc-meshconv reads); required", NULL, 0, 0},
    {"points", 0, HFC_OPT_STRING, &cmd.points, "SAMPLES.ply",
     "ground-truth surface samples for completeness (synthetic studios: gt/points/NNNNNN.ply); "
     "required",
     NULL, 0, 0},
    {"radius", 0, HFC_OPT_DOUBLE, &cmd.radius, "M",
     "completeness radius in metres (default 0.01)", NULL, 1e-6, 10},
    {"cap", 0, HFC_OPT_DOUBLE, &cmd.cap, "M",
     "point-to-surface distances are capped here (default 0.1)", NULL, 1e-6, 100},
    {0}};

static const hfc_tool TOOL = {
    "hfc-cloudeval",
    "accuracy and completeness of a point cloud against a ground-truth surface",
    "hfc-cloudeval CLOUD.ply --mesh GT.ply --points SAMPLES.ply",
    "Prints, one 'name value' per line: points (cloud size), accuracy_median_mm and\n"
    "accuracy_mean_mm (distance of each cloud point to the nearest triangle of --mesh, capped\n"
    "at --cap), accuracy_within (fraction of cloud points within --radius of the surface) and\n"
    "completeness (fraction of --points samples with a cloud point within --radius).",
    "hfc-cloudeval cloud.ply --mesh studio/gt/meshes/000000.ply "
    "--points studio/gt/points/000000.ply",
    OPTS,
    1,
    1};

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.mesh || !cmd.points)
    return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "--mesh and --points are required"));
  hfc_mesh *cloud = NULL, *gt = NULL, *pts = NULL;
  hfc_mvs_eval_result r;
  int status = 0;
  if (hfc_mesh_read(argv[argi], &cloud) < 0 || hfc_mesh_read(cmd.mesh, &gt) < 0 ||
      hfc_mesh_read(cmd.points, &pts) < 0 || hfc_mvs_eval(cloud, gt, pts, cmd.radius, cmd.cap, &r) < 0) {
    status = hfc_cli_fail(&TOOL);
    goto out;
  }
  printf("points %zu\n", r.n_points);
  printf("accuracy_median_mm %.4f\n", 1000 * r.accuracy_median);
  printf("accuracy_mean_mm %.4f\n", 1000 * r.accuracy_mean);
  printf("accuracy_within %.4f\n", r.accuracy_within);
  printf("completeness %.4f\n", r.completeness);
out:
  hfc_mesh_free(cloud);
  hfc_mesh_free(gt);
  hfc_mesh_free(pts);
  return status;
}
