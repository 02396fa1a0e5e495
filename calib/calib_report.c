/* hfc-calib report: a PNG with reprojection-error plots and a top view of the cameras. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_calib_report.h"
#include "calib_cmds.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "io/hfc_image_io.h"

struct cmdline {
  const char *residuals;
  const char *output;
};
static struct cmdline cl;

static const hfc_opt OPTS[] = {
    {"residuals", 0, HFC_OPT_STRING, &cl.residuals, "FILE",
     "residuals.csv to plot (default CALIB_DIR/residuals.csv when it exists)", NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cl.output, "PNG", "output picture (required)", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-calib report",
    "a PNG with reprojection-error plots and a top view of the cameras",
    "hfc-calib report CALIB_DIR [--residuals FILE] -o report.png",
    "CALIB_DIR holds intri.yml (+ extri.yml), or a COLMAP model, or only cameras.txt.\n"
    "The 1280x960 picture shows every residual (observed - projected corner, px) as a scatter\n"
    "coloured by camera, each view's RMS as a bar, and a top view of the camera centres and\n"
    "optical axes on the plane in which the cameras spread most (docs/calib.md).",
    "hfc-calib report calib/ -o calib/report.png",
    OPTS,
    1,
    1};

int hfc_calib_cmd_report(int argc, char **argv) {
  memset(&cl, 0, sizeof cl);
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cl.output) return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "-o PNG is required"));
  const char *dir = argv[argi];
  char def[4096];
  const char *res_path = cl.residuals;
  if (!res_path) {
    if (hfc_path_join(def, sizeof def, dir, "residuals.csv") < 0) return hfc_cli_fail(&TOOL);
    if (hfc_path_exists(def)) res_path = def;
  }
  hfc_calib_report_camera *cams = NULL;
  hfc_calib_residual *res = NULL;
  size_t n_cams = 0, n_res = 0;
  hfc_image *img = NULL;
  int code = 1;
  if (hfc_calib_report_load_cameras(dir, &cams, &n_cams) < 0) goto out;
  if (res_path && hfc_calib_residuals_read(res_path, &res, &n_res) < 0) goto out;
  if (hfc_calib_report_render(cams, n_cams, res, n_res, &img) < 0) goto out;
  if (hfc_image_write(cl.output, img, NULL) < 0) goto out;
  code = 0;
out:
  if (code) hfc_cli_fail(&TOOL);
  free(cams);
  free(res);
  hfc_image_free(img);
  return code;
}
