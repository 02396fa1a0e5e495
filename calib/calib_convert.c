/* hfc-calib convert: camera sets between COLMAP models (text/binary), EasyMocap intri.yml +
 * extri.yml and nerfstudio transforms.json. The conversion is io/hfc_camconvert.h's; this file
 * holds the options, the input detection and the summary lines. hfc-camconv is the older
 * COLMAP <-> YAML subset of the same conversion. */
#include <stdio.h>
#include <string.h>

#include "calib_cmds.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_camconvert.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"

enum { F_AUTO = 0, F_COLMAP = 1, F_YAML = 2, F_NERF = 3 };
static const char *const F_NAME[] = {"auto", "COLMAP", "EasyMocap YAML", "nerfstudio"};

static struct {
  const char *out, *prefix, *image_ext, *image_size;
  int from, to, type, names, model, no_shift, width, height;
} cl = {NULL, "images/", ".jpg", NULL, F_AUTO, F_AUTO, 0, 0, 0, 0, 0, 0};

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cl.out, "OUT",
     "output folder (COLMAP, YAML) or .json file / folder for transforms.json", NULL, 0, 0},
    {"from", 0, HFC_OPT_CHOICE, &cl.from, "FMT", "what IN holds (auto: detected)",
     "auto|colmap|yaml|nerfstudio", 0, 0},
    {"to", 0, HFC_OPT_CHOICE, &cl.to, "FMT",
     "what to write (auto: nerfstudio for OUT *.json, else YAML from COLMAP, COLMAP otherwise)",
     "auto|colmap|yaml|nerfstudio", 0, 0},
    {"type", 't', HFC_OPT_CHOICE, &cl.type, "TYPE", "COLMAP files to write (default txt)",
     "txt|bin", 0, 0},
    {"image-prefix", 0, HFC_OPT_STRING, &cl.prefix, "P",
     "transforms.json file_path = P + COLMAP image name (default images/); removed on reading",
     NULL, 0, 0},
    {"names", 0, HFC_OPT_CHOICE, &cl.names, "RULE",
     "YAML camera names from image names: without extension, first folder, or image_id",
     "stem|folder|id", 0, 0},
    {"image-ext", 0, HFC_OPT_STRING, &cl.image_ext, "EXT",
     "YAML -> COLMAP/JSON image name = camera name + EXT (default .jpg)", NULL, 0, 0},
    {"camera-model", 0, HFC_OPT_CHOICE, &cl.model, "MODEL",
     "COLMAP model for YAML cameras (auto: the smallest that holds the values exactly)",
     HFC_CAMCONVERT_MODEL_CHOICES, 0, 0},
    {"no-pixel-shift", 0, HFC_OPT_FLAG, &cl.no_shift, NULL,
     "YAML cx, cy equal COLMAP's (default: COLMAP cx = OpenCV cx + 0.5)", NULL, 0, 0},
    {"image-size", 0, HFC_OPT_STRING, &cl.image_size, "WxH",
     "image size for YAML cameras without H_/W_", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-calib convert",
    "convert cameras between COLMAP, EasyMocap YAML and nerfstudio transforms.json",
    "hfc-calib convert IN -o OUT [--from FMT] [--to FMT]",
    "IN is a COLMAP model folder (cameras, images, points3D as .bin or .txt), an EasyMocap\n"
    "folder (intri.yml, extri.yml), or a transforms.json (the file or its folder). Conventions:\n"
    "  COLMAP and nerfstudio put the centre of the top-left pixel at (0.5, 0.5), OpenCV's YAML\n"
    "  at (0, 0): cx, cy move by 0.5 px between YAML and the others (--no-pixel-shift: not);\n"
    "  YAML holds each rotation twice, R_ (Rodrigues) and Rot_ (matrix), and reading checks\n"
    "  that they agree; transforms.json holds camera-to-world matrices in OpenGL's camera\n"
    "  convention (y up, looking along -z) in COLMAP's world frame. Numbers are written with\n"
    "  %.17g, so a round trip is exact to rounding. Nothing is written when IN is bad.",
    "hfc-calib convert studio/calib -o nerf/transforms.json",
    OPTS,
    1,
    1};

static int detect_input(const char *in) {
  char js[4096];
  if (!hfc_path_exists(in)) return hfc_error_set(HFC_ENOENT, "%s: no such file or folder", in);
  if (!hfc_camconvert_is_dir(in)) {
    if (cl.from == F_AUTO || cl.from == F_NERF) return F_NERF;
    return hfc_error_set(HFC_EINVAL, "%s: not a folder (%s input is a folder)", in, F_NAME[cl.from]);
  }
  HFC_FORWARD_IF_ERROR(hfc_camconvert_json_path(in, js, sizeof js));
  int easy = hfc_camyaml_detect(in);
  int colmap = hfc_colmap_detect(in);
  int nerf = hfc_path_exists(js) && !hfc_camconvert_is_dir(js);
  if (cl.from == F_COLMAP) return colmap < 0 ? colmap : F_COLMAP;
  if (cl.from == F_YAML) return F_YAML; /* the reader names the missing file */
  if (cl.from == F_NERF) return F_NERF;
  int n_found = (colmap >= 0) + easy + nerf;
  if (n_found > 1)
    return hfc_error_set(HFC_EINVAL, "%s: holds more than one camera format (choose with --from)",
                         in);
  if (colmap >= 0) return F_COLMAP;
  if (easy) return F_YAML;
  if (nerf) return F_NERF;
  if (strstr(hfc_error_message(), "incomplete")) return colmap;
  return hfc_error_set(HFC_EFORMAT,
                       "%s: neither a COLMAP model (cameras, images, points3D .txt/.bin), an "
                       "EasyMocap folder (intri.yml, extri.yml) nor transforms.json",
                       in);
}

static int ends_with(const char *s, const char *suffix) {
  size_t a = strlen(s), b = strlen(suffix);
  return a >= b && strcmp(s + a - b, suffix) == 0;
}

static int run(const char *in) {
  hfc_camconvert_opts o = {hfc_camyaml_conv_opts_default(), HFC_COLMAP_TEXT, cl.prefix};
  hfc_camconvert_result r;
  o.conv.naming = cl.names;
  o.conv.no_pixel_shift = cl.no_shift;
  o.conv.colmap_model = hfc_camconvert_model_of_choice(cl.model);
  o.conv.image_ext = cl.image_ext;
  o.conv.default_width = cl.width;
  o.conv.default_height = cl.height;
  o.conv.label = in;
  o.colmap_type = cl.type == 1 ? HFC_COLMAP_BINARY : HFC_COLMAP_TEXT;
  int from = detect_input(in);
  if (from < 0) return from;
  int to = cl.to != F_AUTO         ? cl.to
           : ends_with(cl.out, ".json") ? F_NERF
           : from == F_COLMAP      ? F_YAML
                                   : F_COLMAP;
  HFC_FORWARD_IF_ERROR(hfc_camconvert_run(in, (hfc_camfmt)from, cl.out, (hfc_camfmt)to, &o, &r));
  if (to == F_NERF) {
    hfc_info("%s: wrote %zu frames (from %s)", r.path, r.n_images, F_NAME[from]);
  } else if (to == F_COLMAP) {
    if (r.stale_binary)
      hfc_warn("%s: also holds a binary model, which COLMAP reads instead of the new text",
               cl.out);
    hfc_info("%s: wrote a COLMAP %s model: %zu cameras, %zu images (from %s)", cl.out,
             o.colmap_type == HFC_COLMAP_TEXT ? "text" : "binary", r.n_cameras, r.n_images,
             F_NAME[from]);
  } else {
    hfc_info("%s: wrote intri.yml and extri.yml: %zu cameras (from %s)", cl.out, r.n_cameras,
             F_NAME[from]);
  }
  return HFC_OK;
}

static int opts_check(void) {
  if (!cl.out) return hfc_error_set(HFC_EINVAL, "-o is required");
  if (cl.image_size) return hfc_camconvert_parse_size(cl.image_size, &cl.width, &cl.height);
  return HFC_OK;
}

int hfc_calib_cmd_convert(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (!rc) rc = opts_check();
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (run(argv[argi]) < 0) return hfc_cli_fail(&TOOL);
  return 0;
}
