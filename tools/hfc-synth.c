/* hfc-synth: the synthetic green-screen studio. Renders a multi-view recording of a MakeHuman
 * actor driven by CMU motion capture, with exact ground truth, into a studio folder; or, with
 * --preview, a contact sheet of one frame of any studio. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "synth/hfc_synth.h"

#ifndef HFC_DEFAULT_DATA_DIR
#define HFC_DEFAULT_DATA_DIR ""
#endif

/* Numbers start "not given" (-1) so that the preset fills them; the table's ranges apply only
 * to values given on the command line. */
struct cmdline {
  const char *out_dir, *data_dir, *clip, *size, *preview;
  int preset, seed, cameras, width, height, frames, clothing, ssaa, jpeg;
  int scan_frames, board_frames, preview_frame, preview_tile;
  int no_wrinkles, no_skirt_lag, no_expressions, no_fingers, no_shadows, clean;
  double radius, cam_height, focal, fps, clip_start, noise, blur, keypoint_noise;
};

static struct cmdline cmd = {
    .seed = -1, .cameras = -1, .width = -1, .height = -1, .frames = -1, .clothing = -1,
    .ssaa = -1, .jpeg = -1, .scan_frames = -1, .board_frames = -1, .preview_tile = 256,
    .radius = -1, .cam_height = -1, .focal = -1, .fps = -1, .clip_start = -1, .noise = -1,
    .blur = -1, .keypoint_noise = -1};

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cmd.out_dir, "STUDIO_DIR",
     "studio folder to write (created if missing); required unless --preview names a studio",
     NULL, 0, 0},
    {"preset", 'p', HFC_OPT_CHOICE, &cmd.preset, "NAME",
     "tiny (4 cameras, 10 frames, 256x256) or full (12 cameras, 60 frames, 512x512); default tiny",
     "tiny|full", 0, 0},
    {"cameras", 'n', HFC_OPT_INT, &cmd.cameras, "N", "cameras in the ring", NULL, 1, 100},
    {"radius", 0, HFC_OPT_DOUBLE, &cmd.radius, "M", "ring radius in metres (default 3, full 3.2)",
     NULL, 1, 50},
    {"cam-height", 0, HFC_OPT_DOUBLE, &cmd.cam_height, "M",
     "camera height above the floor in metres (default 1.6)", NULL, 0.1, 10},
    {"focal", 'f', HFC_OPT_DOUBLE, &cmd.focal, "PX",
     "focal length in pixels (default: the actor fills ~85% of the image height)", NULL, 10, 1e6},
    {"width", 0, HFC_OPT_INT, &cmd.width, "PX", "image width", NULL, 16, 8192},
    {"height", 0, HFC_OPT_INT, &cmd.height, "PX", "image height", NULL, 16, 8192},
    {"size", 's', HFC_OPT_STRING, &cmd.size, "WxH", "image size (same as --width W --height H)",
     NULL, 0, 0},
    {"frames", 'F', HFC_OPT_INT, &cmd.frames, "N", "frames of the performance", NULL, 1, 100000},
    {"fps", 0, HFC_OPT_DOUBLE, &cmd.fps, "HZ", "frame rate; the clip is resampled (default 30)",
     NULL, 1, 1000},
    {"clip", 'c', HFC_OPT_STRING, &cmd.clip, "BVH",
     "motion clip (default DATA/cmu_mocap/" HFC_SYNTH_DEFAULT_CLIP ")", NULL, 0, 0},
    {"clip-start", 0, HFC_OPT_DOUBLE, &cmd.clip_start, "S",
     "seconds into the clip of frame 0 (default 0.5)", NULL, 0, 1e5},
    {"data", 'd', HFC_OPT_STRING, &cmd.data_dir, "DIR",
     "shared assets folder (default $HFC_DATA_DIR, else the build's HFC_DATA_DIR)", NULL, 0, 0},
    {"seed", 0, HFC_OPT_INT, &cmd.seed, "S", "seed of every random choice (default 1)", NULL, 0,
     2e9},
    {"clothing", 0, HFC_OPT_CHOICE, &cmd.clothing, "KIND", "skirt or tights (default skirt)",
     "skirt|tights", 0, 0},
    {"ssaa", 0, HFC_OPT_INT, &cmd.ssaa, "N", "N x N samples per pixel (default 3)", NULL, 1, 8},
    {"noise", 0, HFC_OPT_DOUBLE, &cmd.noise, "SIGMA",
     "sensor noise std at mid-grey, 0..0.5 (default 0.01)", NULL, 0, 0.5},
    {"blur", 0, HFC_OPT_DOUBLE, &cmd.blur, "PX", "Gaussian blur sigma of the images (default 0)",
     NULL, 0, 50},
    {"jpeg", 0, HFC_OPT_INT, &cmd.jpeg, "Q", "JPEG round trip of every image at quality Q", NULL,
     1, 100},
    {"keypoint-noise", 0, HFC_OPT_DOUBLE, &cmd.keypoint_noise, "PX",
     "std of the noise of the written 2D keypoints (default 1)", NULL, 0, 100},
    {"no-wrinkles", 0, HFC_OPT_FLAG, &cmd.no_wrinkles, NULL, "no cloth wrinkle displacements",
     NULL, 0, 0},
    {"no-skirt-lag", 0, HFC_OPT_FLAG, &cmd.no_skirt_lag, NULL, "skirt follows the body rigidly",
     NULL, 0, 0},
    {"no-expressions", 0, HFC_OPT_FLAG, &cmd.no_expressions, NULL, "neutral face", NULL, 0, 0},
    {"no-fingers", 0, HFC_OPT_FLAG, &cmd.no_fingers, NULL, "no finger motion", NULL, 0, 0},
    {"no-shadows", 0, HFC_OPT_FLAG, &cmd.no_shadows, NULL, "no floor shadow", NULL, 0, 0},
    {"clean", 0, HFC_OPT_FLAG, &cmd.clean, NULL,
     "no image defects and exact keypoints (noise, blur, JPEG and keypoint noise 0)", NULL, 0, 0},
    {"scan-frames", 0, HFC_OPT_INT, &cmd.scan_frames, "N",
     "frames of the rest-pose scan/ sequence (default 1, full 3; 0: none)", NULL, 0, 1000},
    {"board-frames", 0, HFC_OPT_INT, &cmd.board_frames, "N",
     "frames of each calibration-board sequence (default 12 per camera: rounds of one frame per camera alternate between boards near the ring centre, seen by 2-4 cameras, and close tilted boards; 0: none)", NULL, 0, 10000},
    {"preview", 0, HFC_OPT_STRING, &cmd.preview, "SHEET",
     "write a contact sheet of all cameras of one frame (of STUDIO, or of the studio just "
     "rendered with -o)",
     NULL, 0, 0},
    {"preview-frame", 0, HFC_OPT_INT, &cmd.preview_frame, "N", "frame for --preview (default 0)",
     NULL, 0, 999999},
    {"preview-tile", 0, HFC_OPT_INT, &cmd.preview_tile, "PX",
     "tile width of --preview (default 256)", NULL, 16, 4096},
    {0}};

static const hfc_tool TOOL = {
    "hfc-synth",
    "render a synthetic multi-view green-screen studio with exact ground truth",
    "hfc-synth [options] -o STUDIO_DIR\n       hfc-synth --preview SHEET.png [--preview-frame N] "
    "STUDIO_DIR",
    "Writes calib/ (COLMAP text model and EasyMocap YAML), images/camXX/NNNNNN.png,\n"
    "gt/ (masks, meshes, points, keypoints, params, lighting), a rest-pose scan/ sequence and\n"
    "calibration-board sequences under boards/ (docs/synth.md). The actor is the\n"
    "MakeHuman body in a skirt or tights, driven by a CMU motion-capture clip, with cloth\n"
    "wrinkles, a lagging skirt, facial expressions and finger motion. --preset picks the\n"
    "defaults; every other option overrides them. Output depends only on the options.",
    "hfc-synth -o studio --preset full --cameras 8 --frames 30 --seed 7",
    OPTS,
    0,
    1};

static int parse_size(const char *s, int *w, int *h) {
  int a, b, len = 0;
  if (sscanf(s, "%dx%d%n", &a, &b, &len) != 2 || s[len] != '\0')
    return hfc_error_set(HFC_EINVAL, "--size: \"%s\" is not WxH", s);
  HFC_RETURN_ERROR_IF(a < 16 || b < 16 || a > 8192 || b > 8192, HFC_EINVAL,
                      "--size: %dx%d is not in 16..8192 per side", a, b);
  *w = a;
  *h = b;
  return HFC_OK;
}

static int build_opts(hfc_synth_opts *o) {
  HFC_FORWARD_IF_ERROR(hfc_synth_opts_preset(cmd.preset, o));
  o->out_dir = cmd.out_dir;
  o->data_dir = cmd.data_dir;
  if (!o->data_dir) o->data_dir = getenv("HFC_DATA_DIR");
  if (!o->data_dir || !*o->data_dir) o->data_dir = HFC_DEFAULT_DATA_DIR;
  o->clip = cmd.clip;
  if (cmd.seed >= 0) o->seed = (uint64_t)cmd.seed;
  if (cmd.cameras > 0) o->n_cameras = cmd.cameras;
  if (cmd.radius > 0) o->radius = cmd.radius;
  if (cmd.cam_height > 0) o->cam_height = cmd.cam_height;
  if (cmd.focal > 0) o->focal_px = cmd.focal;
  if (cmd.size) HFC_FORWARD_IF_ERROR(parse_size(cmd.size, &o->width, &o->height));
  if (cmd.width > 0) o->width = cmd.width;
  if (cmd.height > 0) o->height = cmd.height;
  if (cmd.frames > 0) o->n_frames = cmd.frames;
  if (cmd.fps > 0) o->fps = cmd.fps;
  if (cmd.clip_start >= 0) o->clip_start = cmd.clip_start;
  if (cmd.clothing >= 0) o->clothing = cmd.clothing;
  if (cmd.ssaa > 0) o->ssaa = cmd.ssaa;
  if (cmd.noise >= 0) o->noise = cmd.noise;
  if (cmd.blur >= 0) o->blur = cmd.blur;
  if (cmd.jpeg > 0) o->jpeg_quality = cmd.jpeg;
  if (cmd.keypoint_noise >= 0) o->keypoint_noise = cmd.keypoint_noise;
  if (cmd.clean) {
    HFC_RETURN_ERROR_IF(cmd.noise > 0 || cmd.blur > 0 || cmd.jpeg > 0 || cmd.keypoint_noise > 0,
                        HFC_EINVAL, "--clean contradicts --noise, --blur, --jpeg and --keypoint-noise");
    o->noise = o->blur = o->keypoint_noise = 0;
    o->jpeg_quality = 0;
  }
  if (cmd.no_wrinkles) o->wrinkles = 0;
  if (cmd.no_skirt_lag) o->skirt_lag = 0;
  if (cmd.no_expressions) o->expressions = 0;
  if (cmd.no_fingers) o->fingers = 0;
  if (cmd.no_shadows) o->shadows = 0;
  if (cmd.scan_frames >= 0) o->n_scan_frames = cmd.scan_frames;
  if (cmd.board_frames >= 0)
    o->n_board_frames = cmd.board_frames;
  else
    o->n_board_frames = 12 * o->n_cameras;
  return hfc_synth_opts_check(o);
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  const char *studio = argi < argc ? argv[argi] : NULL;
  if (studio && !cmd.preview)
    return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "a STUDIO_DIR argument needs --preview"));
  if (studio && cmd.out_dir)
    return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL,
                                             "give either -o (render, then preview) or a STUDIO_DIR "
                                             "to preview, not both"));
  if (studio) {
    if (hfc_synth_preview(studio, cmd.preview_frame, cmd.preview_tile, cmd.preview) < 0)
      return hfc_cli_fail(&TOOL);
    return 0;
  }
  hfc_synth_opts o;
  if (build_opts(&o) < 0) return hfc_cli_exit(&TOOL, HFC_EINVAL);
  if (hfc_synth_run(&o) < 0) return hfc_cli_fail(&TOOL);
  if (cmd.preview &&
      hfc_synth_preview(o.out_dir, cmd.preview_frame, cmd.preview_tile, cmd.preview) < 0)
    return hfc_cli_fail(&TOOL);
  return 0;
}
