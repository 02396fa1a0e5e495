/* hfc-calib intrinsics: K and distortion of one camera from its chessboard or ChArUco images. */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_board.h"
#include "calib/hfc_calib_report.h"
#include "calib/hfc_intrinsics.h"
#include "calib_cmds.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "geom/hfc_camera.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"

#define PATH_CAP 4096

struct cmdline {
  int pattern; /* -1 until given; index into "chessboard|charuco" == hfc_board_kind */
  int cols, rows;
  double square, marker;
  int dict; /* index into "4x4_50|5x5_100|6x6_250" */
  int fix_aspect, zero_tangential, fix_k3;
  double reject;
  int subpix;
  const char *name;
  const char *outdir;
};
static struct cmdline cl;

static const int DICTS[] = {0, 5, 10}; /* hfc_aruco_dict of each --dict choice */

static const hfc_opt OPTS[] = {
    {"pattern", 0, HFC_OPT_CHOICE, &cl.pattern, "KIND", "board kind (required)",
     "chessboard|charuco", 0, 0},
    {"cols", 0, HFC_OPT_INT, &cl.cols, "N", "inner corners along the board's x (required)", NULL,
     2, HFC_BOARD_MAX_SIDE},
    {"rows", 0, HFC_OPT_INT, &cl.rows, "M", "inner corners along the board's y (required)", NULL,
     2, HFC_BOARD_MAX_SIDE},
    {"square", 0, HFC_OPT_DOUBLE, &cl.square, "METRES", "square side (required)", NULL, 1e-6,
     100},
    {"marker", 0, HFC_OPT_DOUBLE, &cl.marker, "METRES",
     "ChArUco marker side (default 0.75 x square)", NULL, 1e-6, 100},
    {"dict", 0, HFC_OPT_CHOICE, &cl.dict, "DICT", "ChArUco dictionary (default 5x5_100)",
     "4x4_50|5x5_100|6x6_250", 0, 0},
    {"fix-aspect", 0, HFC_OPT_FLAG, &cl.fix_aspect, NULL, "fx = fy", NULL, 0, 0},
    {"zero-tangential", 0, HFC_OPT_FLAG, &cl.zero_tangential, NULL, "p1 = p2 = 0", NULL, 0, 0},
    {"fix-k3", 0, HFC_OPT_FLAG, &cl.fix_k3, NULL, "k3 = 0 (cameras.txt then holds a plain OPENCV camera)", NULL, 0, 0},
    {"reject", 0, HFC_OPT_DOUBLE, &cl.reject, "PX",
     "drop the worst view while its RMS exceeds PX px, re-solving each time (default 0: off)",
     NULL, 0, 1e6},
    {"subpix-window", 0, HFC_OPT_INT, &cl.subpix, "PX",
     "chessboard cornerSubPix half window (default 0: 11, capped at 0.55 x the corner spacing)",
     NULL, 0, 64},
    {"name", 0, HFC_OPT_STRING, &cl.name, "CAM",
     "camera name in intri.yml and residuals.csv (default: the first image's folder, else cam)",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cl.outdir, "OUT_DIR", "output folder (required)", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-calib intrinsics",
    "K and distortion of one camera from chessboard or ChArUco images",
    "hfc-calib intrinsics --pattern chessboard|charuco --cols N --rows M --square METRES\n"
    "       [--fix-aspect] [--zero-tangential] [--reject PX] -o OUT_DIR IMAGE...",
    "All images are of one camera (one size). --cols and --rows count inner corners; a ChArUco\n"
    "board of N x M inner corners has (N+1) x (M+1) squares. A chessboard must have cols + rows\n"
    "odd (9x6: its orientation is then unambiguous, docs/calib.md). Images\n"
    "without a board are skipped (status no-board on stdout); at least 3 views are needed.\n"
    "Writes OUT_DIR/cameras.txt (COLMAP text, one OPENCV camera, COLMAP pixel convention; with\n"
    "k3 free the camera is FULL_OPENCV with k4 = k5 = k6 = 0, COLMAP's only model with k3),\n"
    "OUT_DIR/intri.yml (EasyMocap/OpenCV convention: cx, cy 0.5 less) and OUT_DIR/residuals.csv\n"
    "(camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj in COLMAP pixels; frame = the file name's\n"
    "number, else the image's position). Prints the RMS and each view's RMS (px) on stdout.",
    "hfc-calib intrinsics --pattern chessboard --cols 9 --rows 6 --square 0.025 --fix-aspect \\\n"
    "      -o calib/cam00 images/cam00/*.png",
    OPTS,
    1,
    -1};

struct batch {
  const hfc_board *board;
  char **inputs;
  hfc_board_detection *dets;
};

static int detect_one(void *ctx, int i) {
  struct batch *b = ctx;
  return hfc_board_detect_file(b->board, b->inputs[i], &b->dets[i]);
}

static int valid_name(const char *s) {
  if (!*s || strlen(s) >= 64) return 0;
  for (; *s; s++)
    if (!isalnum((unsigned char)*s) && *s != '_' && *s != '-') return 0;
  return 1;
}

/* The default camera name: the first image's folder ("images/cam03/000001.png" -> "cam03"). */
static void default_name(const char *path, char *buf, size_t cap) {
  snprintf(buf, cap, "cam");
  const char *slash = strrchr(path, '/');
  if (!slash) return;
  const char *start = slash;
  while (start > path && start[-1] != '/') start--;
  char dir[64];
  size_t len = (size_t)(slash - start);
  if (len == 0 || len >= sizeof dir) return;
  memcpy(dir, start, len);
  dir[len] = '\0';
  if (valid_name(dir) && strcmp(dir, ".") != 0) snprintf(buf, cap, "%s", dir);
}

/* The NNNNNN of ".../NNNNNN.ext", else the image's position. */
static long frame_of(const char *path, int i) {
  const char *b = hfc_path_basename(path);
  const char *dot = strrchr(b, '.');
  size_t len = dot ? (size_t)(dot - b) : strlen(b);
  if (len == 0 || len > 9) return i;
  for (size_t k = 0; k < len; k++)
    if (!isdigit((unsigned char)b[k])) return i;
  return strtol(b, NULL, 10);
}

static int write_residuals(const char *path, const char *cam, const hfc_board *board,
                           char **inputs, const hfc_board_detection *dets,
                           const hfc_intrinsics_result *r) {
  size_t n = 0;
  for (int v = 0; v < r->n_views; v++)
    if (r->view_used[v] == 1) n += (size_t)dets[v].n;
  hfc_calib_residual *res = hfc_calloc_array(n, sizeof *res);
  if (!res) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", path);
  size_t k = 0;
  for (int v = 0; v < r->n_views; v++) {
    if (r->view_used[v] != 1) continue;
    for (int i = 0; i < dets[v].n; i++, k++) {
      double uv[2];
      hfc_intrinsics_project(board, r, v, dets[v].ids[i], uv);
      snprintf(res[k].camera, sizeof res[k].camera, "%s", cam);
      res[k].frame = frame_of(inputs[v], v);
      res[k].corner_id = dets[v].ids[i];
      res[k].u_obs = dets[v].uv[2 * i];
      res[k].v_obs = dets[v].uv[2 * i + 1];
      res[k].u_proj = uv[0];
      res[k].v_proj = uv[1];
    }
  }
  int rc = hfc_calib_residuals_write(path, res, n);
  free(res);
  return rc;
}

static int write_outputs(const char *cam, const hfc_board *board, char **inputs,
                         const hfc_board_detection *dets, const hfc_intrinsics_result *r) {
  char p_cams[PATH_CAP], p_intri[PATH_CAP], p_res[PATH_CAP];
  HFC_FORWARD_IF_ERROR(hfc_path_join(p_cams, sizeof p_cams, cl.outdir, "cameras.txt"));
  HFC_FORWARD_IF_ERROR(hfc_path_join(p_intri, sizeof p_intri, cl.outdir, "intri.yml"));
  HFC_FORWARD_IF_ERROR(hfc_path_join(p_res, sizeof p_res, cl.outdir, "residuals.csv"));
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  hfc_colmap_camera cc = {1, {0}};
  char *buf = NULL;
  size_t n = 0;
  char name[64];
  snprintf(name, sizeof name, "%s", cam);
  hfc_camyaml_camera yc;
  memset(&yc, 0, sizeof yc);
  yc.name = name;
  yc.K = r->K;
  yc.K.cx -= 0.5; /* EasyMocap files use OpenCV's pixel convention */
  yc.K.cy -= 0.5;
  yc.width = r->width;
  yc.height = r->height;
  hfc_camyaml_set ys = {1, &yc};
  /* OPENCV has no k3: a free k3 needs FULL_OPENCV (k4..k6 = 0), COLMAP's only model with it. */
  int model = r->K.dist[4] == 0.0 ? HFC_CAMERA_OPENCV : HFC_CAMERA_FULL_OPENCV;
  HFC_CHECK_GOTO(rc, hfc_camera_from_intrinsics(&r->K, r->width, r->height, model, cam, &cc.cam),
                 out);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  m->n_cameras = 1;
  m->cameras = &cc;
  rc = hfc_colmap_serialize(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, &buf, &n);
  m->cameras = NULL; /* borrowed */
  m->n_cameras = 0;
  if (rc < 0) goto out;
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(cl.outdir), out);
  HFC_CHECK_GOTO(rc, write_residuals(p_res, cam, board, inputs, dets, r), out);
  HFC_CHECK_GOTO(rc, hfc_camyaml_write(p_intri, NULL, &ys), out);
  HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(p_cams, buf, n), out);
out:
  free(buf);
  hfc_colmap_model_free(m);
  return rc;
}

static void print_result(const char *cam, char **inputs, const hfc_board_detection *dets,
                         const hfc_intrinsics_result *r) {
  printf("camera %s: %dx%d, %d of %d views used, RMS %.4f px\n", cam, r->width, r->height,
         r->n_used, r->n_views, r->rms);
  printf("fx %.4f fy %.4f cx %.4f cy %.4f (COLMAP pixels; OpenCV cx %.4f cy %.4f)\n", r->K.fx,
         r->K.fy, r->K.cx, r->K.cy, r->K.cx - 0.5, r->K.cy - 0.5);
  printf("k1 %.6g k2 %.6g p1 %.6g p2 %.6g k3 %.6g\n", r->K.dist[0], r->K.dist[1], r->K.dist[2],
         r->K.dist[3], r->K.dist[4]);
  printf("view corners rms_px status file\n");
  for (int v = 0; v < r->n_views; v++) {
    const char *st = r->view_used[v] == 1 ? "used" : r->view_used[v] == 0 ? "rejected" : "no-board";
    printf("%4d %7d %6.4f %s %s\n", v, dets[v].n, r->view_rms[v], st, inputs[v]);
  }
}

int hfc_calib_cmd_intrinsics(int argc, char **argv) {
  memset(&cl, 0, sizeof cl);
  cl.pattern = -1;
  cl.dict = 1;
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  char **inputs = argv + argi;
  const int n = argc - argi;
  if (cl.pattern < 0) rc = hfc_error_set(HFC_EINVAL, "--pattern chessboard|charuco is required");
  else if (!cl.cols || !cl.rows) rc = hfc_error_set(HFC_EINVAL, "--cols and --rows are required");
  else if (!(cl.square > 0)) rc = hfc_error_set(HFC_EINVAL, "--square METRES is required");
  else if (!cl.outdir) rc = hfc_error_set(HFC_EINVAL, "-o OUT_DIR is required");
  else if (cl.name && !valid_name(cl.name))
    rc = hfc_error_set(HFC_EINVAL, "--name %s: use letters, digits, '_' and '-'", cl.name);
  if (rc < 0) return hfc_cli_exit(&TOOL, rc);
  hfc_board board = cl.pattern == HFC_BOARD_CHESSBOARD
                        ? hfc_board_chessboard(cl.cols, cl.rows, cl.square)
                        : hfc_board_charuco(cl.cols, cl.rows, cl.square,
                                            cl.marker > 0 ? cl.marker : 0.75 * cl.square,
                                            DICTS[cl.dict]);
  board.subpix_window = cl.subpix;
  rc = hfc_board_check(&board, cl.pattern == HFC_BOARD_CHESSBOARD ? "--pattern chessboard"
                                                                  : "--pattern charuco");
  if (rc < 0) return hfc_cli_exit(&TOOL, rc);
  char cam[64];
  if (cl.name) snprintf(cam, sizeof cam, "%s", cl.name);
  else default_name(inputs[0], cam, sizeof cam);

  int code = 1;
  hfc_intrinsics_result res;
  memset(&res, 0, sizeof res);
  hfc_board_detection *dets = hfc_calloc_array((size_t)n, sizeof *dets);
  if (!dets) return hfc_cli_fail(&TOOL);
  struct batch b = {&board, inputs, dets};
  if (hfc_cli_run_batch(&TOOL, "board detection", n, detect_one, &b) != 0) goto out;
  /* Images without a board are listed on stdout with the result, not on stderr: a failed run
   * prints exactly one line there. */
  int n_found = 0;
  for (int i = 0; i < n; i++)
    if (dets[i].n > 0) n_found++;
  if (n_found == 0) {
    hfc_error_set(HFC_EINVAL,
                  "camera %s: no %dx%d %s found in any of the %d images (first: %s)", cam,
                  cl.cols, cl.rows,
                  cl.pattern == HFC_BOARD_CHESSBOARD ? "chessboard" : "ChArUco board", n,
                  inputs[0]);
    code = hfc_cli_fail(&TOOL);
    goto out;
  }
  hfc_intrinsics_opts o = hfc_intrinsics_opts_default();
  o.fix_aspect = cl.fix_aspect;
  o.zero_tangential = cl.zero_tangential;
  o.fix_k3 = cl.fix_k3;
  o.reject_px = cl.reject;
  if (hfc_intrinsics_calibrate(&board, dets, n, (const char *const *)inputs, cam, &o, &res) < 0 ||
      write_outputs(cam, &board, inputs, dets, &res) < 0) {
    code = hfc_cli_fail(&TOOL);
    goto out;
  }
  print_result(cam, inputs, dets, &res);
  if (n_found < n) hfc_info("%d of %d images without a board were skipped", n - n_found, n);
  code = 0;
out:
  for (int i = 0; i < n; i++) hfc_board_detection_free(&dets[i]);
  free(dets);
  hfc_intrinsics_result_free(&res);
  return code;
}
