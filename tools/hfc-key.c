/* hfc-key: green-screen keying of frames into binary masks (and optionally soft alpha and
 * spill-suppressed colour). Single mode keys one frame to -o MASK; batch mode (-O OUTDIR)
 * keys many frames in parallel, naming outputs by input basename with ".png".
 * The algorithm and every option are described in docs/keying.md. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "image/hfc_key.h"
#include "io/hfc_image_io.h"

struct cmdline {
  const char *out, *out_dir, *alpha, *alpha_dir, *despill, *despill_dir;
  int alpha_bits; /* choice index: 0 = 8, 1 = 16 */
  const char *key, *garbage;
  int components, min_area, morph, no_fill_holes, soft_radius;
  double tolerance, edge_contrast, shadow_min, clip_black, clip_white, despill_balance;
};

static struct cmdline cmd = {NULL, NULL, NULL, NULL, NULL, NULL, 1,    NULL, NULL, 1,
                             64,   0,    0,    24,   0.03, 0.33, 0.62, 0.03, 0.03, 0.5};

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cmd.out, "MASK", "single mode: the mask (0/255 8-bit PNG)",
     NULL, 0, 0},
    {"output-dir", 'O', HFC_OPT_STRING, &cmd.out_dir, "DIR",
     "batch mode: masks go to DIR/<input basename>.png (DIR must exist)", NULL, 0, 0},
    {"alpha", 0, HFC_OPT_STRING, &cmd.alpha, "FILE",
     "single mode: also write the soft alpha (.png 8/16-bit, .exr float)", NULL, 0, 0},
    {"alpha-dir", 0, HFC_OPT_STRING, &cmd.alpha_dir, "DIR",
     "batch mode: also write soft alpha PNGs to DIR", NULL, 0, 0},
    {"alpha-bits", 0, HFC_OPT_CHOICE, &cmd.alpha_bits, "BITS", "bits of a PNG alpha (default 16)",
     "8|16", 0, 0},
    {"despill", 0, HFC_OPT_STRING, &cmd.despill, "FILE",
     "single mode: also write the spill-suppressed colour image", NULL, 0, 0},
    {"despill-dir", 0, HFC_OPT_STRING, &cmd.despill_dir, "DIR",
     "batch mode: also write spill-suppressed PNGs to DIR", NULL, 0, 0},
    {"key", 'k', HFC_OPT_STRING, &cmd.key, "R,G,B",
     "screen colour, 0..255 each (default: estimated from the frame border)", NULL, 0, 0},
    {"garbage-mask", 'g', HFC_OPT_STRING, &cmd.garbage, "FILE",
     "pixels where this image is 0 are background (same size as the frames)", NULL, 0, 0},
    {"components", 'c', HFC_OPT_INT, &cmd.components, "N",
     "keep the N largest connected components, 0 = all (default 1)", NULL, 0, 1e6},
    {"min-area", 0, HFC_OPT_INT, &cmd.min_area, "PX", "drop smaller components (default 64)", NULL,
     0, 1e9},
    {"morph", 'm', HFC_OPT_INT, &cmd.morph, "R",
     "open then close the mask with a disc of radius R, 0 = off (default 0)", NULL, 0, 64},
    {"no-fill-holes", 0, HFC_OPT_FLAG, &cmd.no_fill_holes, NULL,
     "keep holes inside the actor that are not screen", NULL, 0, 0},
    {"soft-radius", 0, HFC_OPT_INT, &cmd.soft_radius, "PX",
     "soft alpha below 0.5 survives this close to the mask (default 24)", NULL, 0, 1024},
    {"tolerance", 't', HFC_OPT_DOUBLE, &cmd.tolerance, "T",
     "screen chromaticity tolerance (default 0.03)", NULL, 1e-6, 1},
    {"edge-contrast", 0, HFC_OPT_DOUBLE, &cmd.edge_contrast, "E",
     "log-brightness step that splits screen regions (default 0.33)", NULL, 1e-6, 5},
    {"shadow-min", 0, HFC_OPT_DOUBLE, &cmd.shadow_min, "S",
     "darkest enclosed screen, fraction of the clean plate (default 0.62)", NULL, 1e-6, 0.999},
    {"clip-black", 0, HFC_OPT_DOUBLE, &cmd.clip_black, "A",
     "alpha below this (or 3 noise std) becomes 0 (default 0.03)", NULL, 0, 0.499},
    {"clip-white", 0, HFC_OPT_DOUBLE, &cmd.clip_white, "A",
     "alpha above 1 - this (or 3 noise std) becomes 1 (default 0.03)", NULL, 0, 0.499},
    {"despill-balance", 0, HFC_OPT_DOUBLE, &cmd.despill_balance, "K",
     "G' = min(G, K max(R,B) + (1-K) mean(R,B)) (default 0.5)", NULL, 0, 1},
    {0}};

static const hfc_tool TOOL = {
    "hfc-key",
    "key green-screen frames into masks",
    "hfc-key [options] IN -o MASK.png\n       hfc-key [options] -O OUTDIR IN...",
    "Inputs are colour images of any kind the library reads (8/16-bit, half, float).\n"
    "Masks are 8-bit PNGs holding 0 and 255 (255 = actor, alpha >= 0.5). All outputs are\n"
    "written atomically. In batch mode the first bad input (in argument order) stops the run\n"
    "with one error line naming it; outputs of other files finished before may remain (they\n"
    "are complete files); the bad file gets no output and no temp file is left.",
    "hfc-key -O masks/ --alpha-dir alpha/ frames/*.png",
    OPTS,
    1,
    -1};

/* Parses "R,G,B" with integers 0..255. */
static int parse_key(const char *s, float rgb[3]) {
  int v[3], len = 0;
  if (sscanf(s, "%d,%d,%d%n", &v[0], &v[1], &v[2], &len) != 3 || s[len] != '\0')
    return hfc_error_set(HFC_EINVAL, "--key: \"%s\" is not R,G,B", s);
  for (int c = 0; c < 3; c++) {
    HFC_RETURN_ERROR_IF(v[c] < 0 || v[c] > 255, HFC_EINVAL, "--key: %d is not in 0..255", v[c]);
    rgb[c] = (float)v[c] / 255.0f;
  }
  return HFC_OK;
}

static int check_dir(const char *dir) {
  struct stat st;
  HFC_RETURN_ERROR_IF(stat(dir, &st) != 0, HFC_ENOENT, "%s: no such folder", dir);
  HFC_RETURN_ERROR_IF(!S_ISDIR(st.st_mode), HFC_EINVAL, "%s: not a folder", dir);
  return HFC_OK;
}

/* dir/<basename of in with .png>. */
static int out_name(char *buf, size_t cap, const char *dir, const char *in) {
  char base[4096];
  HFC_FORWARD_IF_ERROR(hfc_path_replace_ext(base, sizeof base, hfc_path_basename(in), ".png"));
  return hfc_path_join(buf, cap, dir, base);
}

static int ends_with(const char *s, const char *suffix) {
  size_t a = strlen(s), b = strlen(suffix);
  if (a < b) return 0;
  for (size_t i = 0; i < b; i++) {
    char c = s[a - b + i];
    if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
    if (c != suffix[i]) return 0;
  }
  return 1;
}

/* Writes img to the temp file of an atomic output opened for path; committed later. */
static int stage(const char *path, const hfc_image *img, hfc_atomic_file **f) {
  HFC_FORWARD_IF_ERROR(hfc_atomic_open(path, f));
  int rc = hfc_atomic_close_stream(*f);
  if (rc >= 0) rc = hfc_image_write(hfc_atomic_tmp_path(*f), img, NULL);
  if (rc < 0) {
    hfc_atomic_abort(*f);
    *f = NULL;
  }
  return rc;
}

/* Keys one frame and writes its outputs (NULL paths are skipped). Every output is first
 * written to its temp file, and only when all are complete are they renamed into place, so
 * a failing frame leaves none of its outputs (and no temp file) behind. */
static int key_one(const char *in, const hfc_image *garbage, const char *garbage_path,
                   const hfc_key_opts *ko, const char *mask_path, const char *alpha_path,
                   const char *despill_path) {
  int rc = HFC_OK;
  hfc_image *img = NULL, *a_out = NULL, *d = NULL, *d_out = NULL;
  hfc_atomic_file *fa = NULL, *fd = NULL, *fm = NULL;
  hfc_key_result res = {0};
  HFC_CHECK_GOTO(rc, hfc_image_read(in, &img), out);
  if (garbage) HFC_CHECK_GOTO(rc, hfc_image_check_same_size(img, in, garbage, garbage_path), out);
  HFC_CHECK_GOTO(rc, hfc_key_compute(img, garbage, ko, in, &res), out);
  if (alpha_path) {
    if (ends_with(alpha_path, ".exr")) {
      HFC_CHECK_GOTO(rc, stage(alpha_path, res.alpha, &fa), out);
    } else {
      hfc_pixel_type t = cmd.alpha_bits == 0 ? HFC_PIXEL_U8 : HFC_PIXEL_U16;
      HFC_CHECK_GOTO(rc, hfc_image_convert(res.alpha, t, &a_out), out);
      HFC_CHECK_GOTO(rc, stage(alpha_path, a_out, &fa), out);
    }
  }
  if (despill_path) {
    HFC_CHECK_GOTO(rc, hfc_key_despill(img, res.alpha, res.key_rgb, ko->despill_balance, &d), out);
    /* integer frames give integer colour of the same depth; float stays float */
    hfc_pixel_type t =
        img->type == HFC_PIXEL_U8 || img->type == HFC_PIXEL_U16 ? img->type : HFC_PIXEL_F32;
    HFC_CHECK_GOTO(rc, hfc_image_convert(d, t, &d_out), out);
    HFC_CHECK_GOTO(rc, stage(despill_path, d_out, &fd), out);
  }
  HFC_CHECK_GOTO(rc, stage(mask_path, res.mask, &fm), out);
  /* commit: the mask last, so that a mask on disk means the others are complete too */
  if (fa) {
    rc = hfc_atomic_commit(fa);
    fa = NULL;
    if (rc < 0) goto out;
  }
  if (fd) {
    rc = hfc_atomic_commit(fd);
    fd = NULL;
    if (rc < 0) goto out;
  }
  rc = hfc_atomic_commit(fm);
  fm = NULL;
out:
  hfc_atomic_abort(fa);
  hfc_atomic_abort(fd);
  hfc_atomic_abort(fm);
  hfc_image_free(img);
  hfc_image_free(a_out);
  hfc_image_free(d);
  hfc_image_free(d_out);
  hfc_key_result_free(&res);
  return rc;
}

struct batch {
  char **in;
  const hfc_image *garbage;
  const hfc_key_opts *ko;
};

static int key_batch_item(void *ctx, int f) {
  const struct batch *b = ctx;
  char mp[4096], ap[4096], dp[4096];
  HFC_FORWARD_IF_ERROR(out_name(mp, sizeof mp, cmd.out_dir, b->in[f]));
  if (cmd.alpha_dir) HFC_FORWARD_IF_ERROR(out_name(ap, sizeof ap, cmd.alpha_dir, b->in[f]));
  if (cmd.despill_dir) HFC_FORWARD_IF_ERROR(out_name(dp, sizeof dp, cmd.despill_dir, b->in[f]));
  return key_one(b->in[f], b->garbage, cmd.garbage, b->ko, mp, cmd.alpha_dir ? ap : NULL,
                 cmd.despill_dir ? dp : NULL);
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  int n_in = argc - argi;
  char **in = argv + argi;
  int batch = cmd.out_dir != NULL;
  if (!batch && !cmd.out)
    rc = hfc_error_set(HFC_EINVAL, "give -o MASK (one input) or -O OUTDIR (see --help)");
  else if (batch && cmd.out)
    rc = hfc_error_set(HFC_EINVAL, "-o and -O exclude each other");
  else if (!batch && n_in != 1)
    rc = hfc_error_set(HFC_EINVAL, "-o takes one input, got %d (use -O OUTDIR for many)", n_in);
  else if (!batch && (cmd.alpha_dir || cmd.despill_dir))
    rc = hfc_error_set(HFC_EINVAL, "--alpha-dir and --despill-dir need -O OUTDIR");
  else if (batch && (cmd.alpha || cmd.despill))
    rc = hfc_error_set(HFC_EINVAL,
                       "--alpha and --despill are for -o; use --alpha-dir, --despill-dir");
  hfc_key_opts ko = hfc_key_opts_default();
  if (!rc && cmd.key) {
    rc = parse_key(cmd.key, ko.key_rgb);
    ko.has_key = 1;
  }
  if (rc) return hfc_cli_exit(&TOOL, rc);
  ko.tolerance = cmd.tolerance;
  ko.edge_contrast = cmd.edge_contrast;
  ko.shadow_min = cmd.shadow_min;
  ko.clip_black = cmd.clip_black;
  ko.clip_white = cmd.clip_white;
  ko.morph_radius = cmd.morph;
  ko.components = cmd.components;
  ko.min_area = cmd.min_area;
  ko.fill_holes = !cmd.no_fill_holes;
  ko.soft_radius = cmd.soft_radius;
  ko.despill_balance = cmd.despill_balance;
  if (hfc_key_opts_check(&ko) < 0) return hfc_cli_exit(&TOOL, HFC_EINVAL);

  hfc_image *garbage = NULL;
  if (cmd.garbage && hfc_image_read_as(cmd.garbage, (hfc_pixel_type)0, 1, &garbage) < 0)
    return hfc_cli_fail(&TOOL);

  if (!batch) {
    rc = key_one(in[0], garbage, cmd.garbage, &ko, cmd.out, cmd.alpha, cmd.despill);
    hfc_image_free(garbage);
    return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
  }

  /* batch: check the folders and that no two inputs share an output name */
  const char *dirs[3] = {cmd.out_dir, cmd.alpha_dir, cmd.despill_dir};
  for (int k = 0; k < 3; k++)
    if (dirs[k] && check_dir(dirs[k]) < 0) {
      hfc_image_free(garbage);
      return hfc_cli_fail(&TOOL);
    }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < a; b++) {
      struct stat sa, sb;
      if (dirs[a] && dirs[b] && stat(dirs[a], &sa) == 0 && stat(dirs[b], &sb) == 0 &&
          sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino) {
        hfc_image_free(garbage);
        return hfc_cli_exit(
            &TOOL, hfc_error_set(HFC_EINVAL, "%s and %s are the same folder: outputs would collide",
                                 dirs[b], dirs[a]));
      }
    }
  int later, earlier, hit = hfc_path_find_output_collision(in, n_in, ".png", &later, &earlier);
  if (hit) {
    char na[4096];
    if (hit > 0 && hfc_path_replace_ext(na, sizeof na, hfc_path_basename(in[later]), ".png") == 0)
      hfc_error_set(HFC_EINVAL, "%s: same output name %s as %s", in[later], na, in[earlier]);
    hfc_image_free(garbage);
    return hfc_cli_fail(&TOOL);
  }

  struct batch b = {in, garbage, &ko};
  rc = hfc_cli_run_batch(&TOOL, "keying", n_in, key_batch_item, &b);
  hfc_image_free(garbage);
  if (rc) return rc;
  hfc_debug("keyed %d frames into %s", n_in, cmd.out_dir);
  return 0;
}
