/* hfc-camconv: converts camera sets between COLMAP models (text or binary) and EasyMocap
 * intri.yml/extri.yml folders; the conversion is io/hfc_camconvert.h's (shared with
 * hfc-calib convert). */
#include <stdio.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_camconvert.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"

enum { FMT_AUTO = 0, FMT_COLMAP = 1, FMT_EASYMOCAP = 2 };
static const char *const FMT_NAME[] = {"auto", "COLMAP", "EasyMocap"};

static struct cmdline {
  int input_format, format, output_type, names, camera_model, no_pixel_shift;
  const char *image_ext, *image_size;
  int width, height; /* parsed --image-size */
} cl = {FMT_AUTO, FMT_AUTO, -1, 0, 0, 0, ".jpg", NULL, 0, 0};

static const hfc_opt OPTS[] = {
    {"input-format", 0, HFC_OPT_CHOICE, &cl.input_format, "FMT",
     "what IN holds (auto: detected from the files present)", "auto|colmap|easymocap", 0, 0},
    {"format", 'f', HFC_OPT_CHOICE, &cl.format, "FMT",
     "what to write (auto: the other format than IN's)", "auto|colmap|easymocap", 0, 0},
    {"output-type", 't', HFC_OPT_CHOICE, &cl.output_type, "TYPE",
     "COLMAP files to write (default txt; alone, it implies --format colmap)", "txt|bin", 0, 0},
    {"names", 0, HFC_OPT_CHOICE, &cl.names, "RULE",
     "camera names from image names: without extension, first folder, or image_id (default "
     "stem)",
     "stem|folder|id", 0, 0},
    {"image-ext", 0, HFC_OPT_STRING, &cl.image_ext, "EXT",
     "COLMAP image name = camera name + EXT (default .jpg)", NULL, 0, 0},
    {"camera-model", 0, HFC_OPT_CHOICE, &cl.camera_model, "MODEL",
     "COLMAP model to write (auto: the smallest that holds the values exactly)",
     HFC_CAMCONVERT_MODEL_CHOICES, 0, 0},
    {"no-pixel-shift", 0, HFC_OPT_FLAG, &cl.no_pixel_shift, NULL,
     "copy cx, cy unchanged (default: COLMAP cx = OpenCV cx + 0.5)", NULL, 0, 0},
    {"image-size", 0, HFC_OPT_STRING, &cl.image_size, "WxH",
     "image size for cameras without H_/W_ in intri.yml", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-camconv",
    "convert camera sets between COLMAP models and EasyMocap YAML",
    "hfc-camconv [options] IN OUT",
    "IN and OUT are folders. A COLMAP folder holds cameras, images and points3D as .bin (read\n"
    "in preference, as COLMAP does) or .txt; an EasyMocap folder holds intri.yml and extri.yml.\n"
    "OUT is created when missing; its files are replaced atomically, and nothing is written when\n"
    "IN is bad. COLMAP -> COLMAP keeps the whole model (2D and 3D points); conversions to\n"
    "EasyMocap keep one camera per image (intrinsics, size, pose). COLMAP puts the centre of the\n"
    "top-left pixel at (0.5, 0.5), OpenCV at (0, 0): the principal point moves by 0.5 px.",
    "hfc-camconv sparse/0 calib/   # COLMAP model -> calib/intri.yml, calib/extri.yml",
    OPTS,
    2,
    2};

static int detect_input(const char *in) {
  if (!hfc_path_exists(in)) return hfc_error_set(HFC_ENOENT, "%s: no such folder", in);
  if (!hfc_camconvert_is_dir(in)) return hfc_error_set(HFC_EINVAL, "%s: not a folder", in);
  int easy = hfc_camyaml_detect(in);
  int colmap = hfc_colmap_detect(in);
  if (cl.input_format == FMT_EASYMOCAP || (cl.input_format == FMT_AUTO && easy && colmap < 0))
    return FMT_EASYMOCAP;
  if (cl.input_format == FMT_COLMAP) {
    if (colmap < 0) return colmap; /* names the missing file */
    return FMT_COLMAP;
  }
  if (colmap >= 0 && !easy) return FMT_COLMAP;
  if (colmap >= 0 && easy)
    return hfc_error_set(HFC_EINVAL,
                         "%s: holds both a COLMAP model and intri.yml (choose with "
                         "--input-format)",
                         in);
  /* Neither: report an incomplete COLMAP model precisely, else both expectations. */
  if (strstr(hfc_error_message(), "incomplete")) return colmap;
  return hfc_error_set(HFC_EFORMAT,
                       "%s: neither a COLMAP model (cameras, images, points3D "
                       ".txt/.bin) nor an EasyMocap folder (intri.yml, extri.yml)",
                       in);
}

static int run(const char *in, const char *out) {
  hfc_camconvert_opts o = {hfc_camyaml_conv_opts_default(), HFC_COLMAP_TEXT, NULL};
  hfc_camconvert_result r;
  o.conv.naming = cl.names;
  o.conv.no_pixel_shift = cl.no_pixel_shift;
  o.conv.colmap_model = hfc_camconvert_model_of_choice(cl.camera_model);
  o.conv.image_ext = cl.image_ext;
  o.conv.default_width = cl.width;
  o.conv.default_height = cl.height;
  o.conv.label = in;
  o.colmap_type = cl.output_type == 1 ? HFC_COLMAP_BINARY : HFC_COLMAP_TEXT;
  int from = detect_input(in);
  if (from < 0) return from;
  /* --output-type alone asks for COLMAP output (txt <-> bin from a COLMAP input). */
  int to = cl.format != FMT_AUTO ? cl.format
           : cl.output_type >= 0 ? FMT_COLMAP
                                 : (from == FMT_COLMAP ? FMT_EASYMOCAP : FMT_COLMAP);
  HFC_FORWARD_IF_ERROR(hfc_camconvert_run(
      in, from == FMT_COLMAP ? HFC_CAMFMT_COLMAP : HFC_CAMFMT_YAML, out,
      to == FMT_COLMAP ? HFC_CAMFMT_COLMAP : HFC_CAMFMT_YAML, &o, &r));
  if (to == FMT_COLMAP) {
    if (r.stale_binary)
      hfc_warn("%s: also holds a binary model, which COLMAP reads instead of the new text", out);
    hfc_info("%s: wrote a COLMAP %s model: %zu cameras, %zu images, %zu points3D", out,
             o.colmap_type == HFC_COLMAP_TEXT ? "text" : "binary", r.n_cameras, r.n_images,
             r.n_points3d);
  } else {
    hfc_info("%s: wrote intri.yml and extri.yml: %zu cameras (from %s)", out, r.n_cameras,
             FMT_NAME[from]);
  }
  return HFC_OK;
}

/* Option checks that need no input: usage errors (exit 2). */
static int opts_check(void) {
  if (cl.output_type >= 0 && cl.format == FMT_EASYMOCAP)
    return hfc_error_set(HFC_EINVAL, "--output-type applies to COLMAP output only");
  if (cl.image_size) return hfc_camconvert_parse_size(cl.image_size, &cl.width, &cl.height);
  return HFC_OK;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (!rc) rc = opts_check();
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (run(argv[argi], argv[argi + 1]) < 0) return hfc_cli_fail(&TOOL);
  return 0;
}
