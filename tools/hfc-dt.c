/* hfc-dt: exact Euclidean distance transforms of masks, written as float32 EXR. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "image/hfc_dt.h"
#include "io/hfc_image_io.h"

#define PATH_CAP 4096
#define MSG_CAP 1024

struct cmdline {
  const char *output;
  const char *outdir;
  int to; /* index into "contour|foreground|background" == hfc_dt_mode */
  int signed_dist;
  double max_distance;
};
static struct cmdline cl;

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cl.output, "FILE", "output EXR (one input)", NULL, 0, 0},
    {"outdir", 'O', HFC_OPT_STRING, &cl.outdir, "DIR",
     "batch: write DIR/<input name>.exr for every input (the folder must exist)", NULL, 0, 0},
    {"to", 0, HFC_OPT_CHOICE, &cl.to, "SET", "distance to which pixel set (default contour)",
     "contour|foreground|background", 0, 0},
    {"signed", 0, HFC_OPT_FLAG, &cl.signed_dist, NULL,
     "signed field, negative inside the foreground (rules above)", NULL, 0, 0},
    {"max-distance", 0, HFC_OPT_DOUBLE, &cl.max_distance, "D",
     "clamp |distance| to D pixels, infinities included (default 0: no clamp)", NULL, 0, 1e9},
    {0}};

static const hfc_tool TOOL = {
    "hfc-dt",
    "exact Euclidean distance transform of a mask, as a float32 EXR",
    "hfc-dt [options] MASK -o DT.exr\n       hfc-dt [options] -O OUTDIR MASK...",
    "A pixel is foreground when its first channel is at least half of full scale (128 of 255,\n"
    "32768 of 65535, 0.5 for float). Distances are in pixels between pixel centres, exact.\n"
    "  --to contour     distance to the nearest contour pixel: a foreground pixel with a\n"
    "                   4-neighbour in the background (the image border is not background)\n"
    "  --to foreground  distance to the nearest foreground pixel (0 on the foreground)\n"
    "  --to background  distance to the nearest background pixel (0 on the background)\n"
    "--signed: contour mode negates the distance on foreground pixels (contour pixels are 0);\n"
    "foreground and background modes both give d(foreground) - d(background), which is\n"
    "-d(background) inside and +d(foreground) outside. With no target pixel at all the value\n"
    "is +inf (-inf where signed and inside). The output is one float32 channel named Y.\n"
    "Batch mode processes the files in parallel; outputs do not depend on --threads.",
    "hfc-dt masks/cam03/000012.png -o dt/cam03/000012.exr --signed",
    OPTS,
    1,
    -1};

/* The output path of input i. */
static int output_path(const char *input, char *buf, size_t cap) {
  if (cl.output) {
    HFC_RETURN_ERROR_IF(snprintf(buf, cap, "%s", cl.output) >= (int)cap, HFC_ERANGE,
                        "%s: path too long", cl.output);
    return HFC_OK;
  }
  char name[PATH_CAP];
  HFC_FORWARD_IF_ERROR(hfc_path_replace_ext(name, sizeof name, hfc_path_basename(input), ".exr"));
  return hfc_path_join(buf, cap, cl.outdir, name);
}

static int has_exr_ext(const char *path) {
  const char *dot = strrchr(hfc_path_basename(path), '.');
  return dot && strcasecmp(dot, ".exr") == 0;
}

/* Usage checks that need the inputs; messages name the offending file. */
static int check_args(char **inputs, int n) {
  HFC_RETURN_ERROR_IF(!cl.output == !cl.outdir, HFC_EINVAL,
                      "give exactly one of -o FILE and -O DIR (see --help)");
  HFC_RETURN_ERROR_IF(cl.output && n != 1, HFC_EINVAL,
                      "-o takes one input, got %d (use -O DIR for several)", n);
  HFC_RETURN_ERROR_IF(cl.output && !has_exr_ext(cl.output), HFC_EINVAL,
                      "%s: the output must be an .exr file", cl.output);
  for (int i = 0; i < n; i++) {
    char a[PATH_CAP];
    HFC_FORWARD_IF_ERROR(output_path(inputs[i], a, sizeof a));
    HFC_RETURN_ERROR_IF(strcmp(a, inputs[i]) == 0, HFC_EINVAL,
                        "%s: the output would overwrite this input", inputs[i]);
  }
  if (cl.outdir) {
    /* Two inputs with one basename would race for one output. */
    int i, j, hit = hfc_path_find_output_collision(inputs, n, ".exr", &i, &j);
    if (hit < 0) return hit;
    if (hit) {
      char a[PATH_CAP];
      HFC_FORWARD_IF_ERROR(output_path(inputs[i], a, sizeof a));
      return hfc_error_set(HFC_EINVAL, "%s: output %s would also be that of %s", inputs[i], a,
                           inputs[j]);
    }
  }
  return HFC_OK;
}

static int process(const char *input, const hfc_dt_opts *opts) {
  char out_path[PATH_CAP];
  HFC_FORWARD_IF_ERROR(output_path(input, out_path, sizeof out_path));
  hfc_image *mask = NULL, *dt = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_image_read(input, &mask), out);
  rc = hfc_dt_compute(mask, opts, &dt);
  if (rc < 0) {
    /* Only an allocation can fail here; say which file it was for. */
    char msg[MSG_CAP];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    rc = hfc_error_set(rc, "%s: %s", input, msg);
    goto out;
  }
  HFC_CHECK_GOTO(rc, hfc_image_write(out_path, dt, NULL), out);
  hfc_debug("%s -> %s", input, out_path);
out:
  hfc_image_free(mask);
  hfc_image_free(dt);
  return rc;
}

struct batch {
  char **inputs;
  const hfc_dt_opts *opts;
};

static int process_one(void *ctx, int i) {
  struct batch *b = ctx;
  return process(b->inputs[i], b->opts);
}

int main(int argc, char **argv) {
  cl.to = HFC_DT_TO_CONTOUR;
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  char **inputs = argv + argi;
  const int n = argc - argi;
  hfc_dt_opts opts = {(hfc_dt_mode)cl.to, cl.signed_dist, cl.max_distance};
  rc = check_args(inputs, n);
  if (rc == HFC_OK) rc = hfc_dt_opts_check(&opts);
  if (rc < 0) return hfc_cli_exit(&TOOL, rc);

  struct batch b = {inputs, &opts};
  return hfc_cli_run_batch(&TOOL, "distance transforms", n, process_one, &b);
}
