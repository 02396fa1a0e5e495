/* hfc-greenscreen: procedural green-screen frames with exact ground-truth alpha, for the demo,
 * the tests and the keying benchmark. Frame i (0-based) is rendered from seed S + i, so any
 * frame can be regenerated alone; frames are rendered in parallel with identical output. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "image/hfc_greenscreen.h"
#include "io/hfc_image_io.h"

struct cmdline {
  const char *out_dir, *size;
  int count, seed, jpeg_quality, outfit, no_shadows;
  double noise, blur, spill;
};

static struct cmdline cmd = {NULL, "1024x1024", 1, 1, 0, 0, 0, -1, -1, -1};

static const hfc_opt OPTS[] = {
    {"output-dir", 'O', HFC_OPT_STRING, &cmd.out_dir, "DIR",
     "where frame_NNNN and alpha_NNNN go (created if missing); required", NULL, 0, 0},
    {"count", 'n', HFC_OPT_INT, &cmd.count, "N", "number of frames (default 1)", NULL, 1, 100000},
    {"size", 's', HFC_OPT_STRING, &cmd.size, "WxH", "frame size (default 1024x1024)", NULL, 0, 0},
    {"seed", 0, HFC_OPT_INT, &cmd.seed, "S", "seed of frame 0; frame i uses S + i (default 1)",
     NULL, 0, 2e9},
    {"jpeg-quality", 0, HFC_OPT_INT, &cmd.jpeg_quality, "Q",
     "write frames as JPEG of quality Q (1..100) instead of PNG", NULL, 1, 100},
    {"outfit", 0, HFC_OPT_CHOICE, &cmd.outfit, "KIND", "clothing (default random)",
     "random|plain|dark-green|olive|teal", 0, 0},
    {"noise", 0, HFC_OPT_DOUBLE, &cmd.noise, "SIGMA",
     "sensor noise std at mid-grey, 0..0.2 (default: drawn, 0.006..0.016)", NULL, 0, 0.2},
    {"blur", 0, HFC_OPT_DOUBLE, &cmd.blur, "PX",
     "motion blur of the fastest limb in px (default: drawn, 0 or 4..14 per 384 px)", NULL, 0, 200},
    {"spill", 0, HFC_OPT_DOUBLE, &cmd.spill, "S", "green spill strength 0..1 (default: drawn)",
     NULL, 0, 1},
    {"no-shadows", 0, HFC_OPT_FLAG, &cmd.no_shadows, NULL, "no cast shadows", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-greenscreen",
    "render synthetic green-screen frames with ground-truth alpha",
    "hfc-greenscreen -O OUTDIR [options]",
    "Writes OUTDIR/frame_NNNN.png (8-bit RGB; .jpg with --jpeg-quality) and\n"
    "OUTDIR/alpha_NNNN.png (16-bit ground-truth alpha), NNNN = 0000, 0001, ...\n"
    "A frame is a person-like figure (thin fingers and hair strands, textured clothing,\n"
    "optionally green-ish) in front of an uneven screen with a seam, a fold, a darker floor\n"
    "and soft cast shadows, with spill, motion blur of some limbs and sensor noise.\n"
    "Everything not given is drawn from the frame's seed.",
    "hfc-greenscreen -O frames/ --count 500 --size 1024x1024 --seed 7",
    OPTS,
    0,
    0};

static int parse_size(const char *s, int32_t *w, int32_t *h) {
  int a, b, len = 0;
  if (sscanf(s, "%dx%d%n", &a, &b, &len) != 2 || s[len] != '\0')
    return hfc_error_set(HFC_EINVAL, "--size: \"%s\" is not WxH", s);
  HFC_RETURN_ERROR_IF(a < 64 || b < 64 || a > 16384 || b > 16384, HFC_EINVAL,
                      "--size: %dx%d is not in 64..16384 per side", a, b);
  *w = a;
  *h = b;
  return HFC_OK;
}

static int render_one(int i, const hfc_greenscreen_opts *base) {
  int rc = HFC_OK;
  char name[64], frame_path[4096], alpha_path[4096];
  hfc_greenscreen_frame fr = {0};
  hfc_image *rgb8 = NULL, *a16 = NULL;
  hfc_greenscreen_opts o = *base;
  o.seed = base->seed + (uint64_t)i;
  HFC_CHECK_GOTO(rc, hfc_greenscreen_render(&o, &fr), out);
  HFC_CHECK_GOTO(rc, hfc_image_convert(fr.image, HFC_PIXEL_U8, &rgb8), out);
  HFC_CHECK_GOTO(rc, hfc_image_convert(fr.alpha, HFC_PIXEL_U16, &a16), out);
  snprintf(name, sizeof name, "frame_%04d%s", i, cmd.jpeg_quality ? ".jpg" : ".png");
  HFC_CHECK_GOTO(rc, hfc_path_join(frame_path, sizeof frame_path, cmd.out_dir, name), out);
  snprintf(name, sizeof name, "alpha_%04d.png", i);
  HFC_CHECK_GOTO(rc, hfc_path_join(alpha_path, sizeof alpha_path, cmd.out_dir, name), out);
  hfc_image_write_opts wo = hfc_image_write_opts_default();
  wo.jpeg_quality = cmd.jpeg_quality;
  HFC_CHECK_GOTO(rc, hfc_image_write(alpha_path, a16, NULL), out);
  HFC_CHECK_GOTO(rc, hfc_image_write(frame_path, rgb8, &wo), out);
out:
  hfc_greenscreen_frame_free(&fr);
  hfc_image_free(rgb8);
  hfc_image_free(a16);
  return rc;
}

static int render_batch_item(void *ctx, int i) { return render_one(i, ctx); }

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  hfc_greenscreen_opts o = hfc_greenscreen_opts_default();
  if (!cmd.out_dir) return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "-O OUTDIR is required"));
  rc = parse_size(cmd.size, &o.width, &o.height);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  o.seed = (uint64_t)cmd.seed;
  o.outfit = cmd.outfit - 1; /* choice 0 = random = HFC_GS_OUTFIT_RANDOM (-1) */
  o.noise_sigma = cmd.noise;
  o.motion_blur = cmd.blur;
  o.spill = cmd.spill;
  o.shadows = cmd.no_shadows ? 0 : -1;
  if (hfc_greenscreen_opts_check(&o) < 0) return hfc_cli_exit(&TOOL, HFC_EINVAL);
  if (hfc_path_mkdirs(cmd.out_dir) < 0) return hfc_cli_fail(&TOOL);

  return hfc_cli_run_batch(&TOOL, "rendering", cmd.count, render_batch_item, &o);
}
