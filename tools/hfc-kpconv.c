/* hfc-kpconv: validate and normalise OpenPose JSON keypoint files. */
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_openpose.h"

static struct cmdline {
  const char *outdir;
  double min_confidence;
  int people;
} cmd = {NULL, 0.0, 0};

static const hfc_opt OPTS[] = {
    {"outdir", 'O', HFC_OPT_STRING, &cmd.outdir, "DIR",
     "output folder (created if missing); each output keeps its input's file name", NULL, 0, 0},
    {"min-confidence", 0, HFC_OPT_DOUBLE, &cmd.min_confidence, "X",
     "set keypoints with confidence below X to (0, 0, 0) (default 0: keep all)", NULL, 0, 1},
    {"people", 0, HFC_OPT_INT, &cmd.people, "N",
     "keep the N people with the highest summed pose confidence (default 0: keep all)", NULL, 0,
     HFC_OPENPOSE_MAX_PEOPLE},
    {0}};

static const hfc_tool TOOL = {
    "hfc-kpconv",
    "validate and normalise OpenPose JSON keypoint files",
    "hfc-kpconv [options] IN.json... -O OUTDIR",
    "Reads every input as an OpenPose JSON frame (BODY_25 or COCO pose, 70-point face, 21-point\n"
    "hands), checks it (array lengths, finite numbers, confidences in [0, 1]), optionally drops\n"
    "weak keypoints and extra people, and rewrites it in OpenPose's layout with exact float\n"
    "precision as OUTDIR/<input file name>. All inputs are checked before anything is written,\n"
    "so a bad input leaves OUTDIR untouched. --min-confidence applies before --people.",
    "hfc-kpconv --min-confidence 0.1 --people 1 openpose/*_keypoints.json -O keypoints",
    OPTS,
    1,
    -1};

/* Two inputs with the same file name would write the same output. */
static int check_unique_names(char **inputs, int n) {
  int later, earlier, hit = hfc_path_find_output_collision(inputs, n, NULL, &later, &earlier);
  if (hit <= 0) return hit;
  const char *name = hfc_path_basename(inputs[later]);
  return hfc_error_set(HFC_EINVAL, "two inputs are named %s: both would write %s/%s", name,
                       cmd.outdir, name);
}

static int convert(const char *in, const char *out, int64_t *n_people, int64_t *n_zeroed,
                   int64_t *n_dropped) {
  hfc_openpose_frame *f;
  HFC_FORWARD_IF_ERROR(hfc_openpose_read(in, &f));
  int rc = HFC_OK;
  if (cmd.min_confidence > 0) *n_zeroed += hfc_openpose_zero_below(f, (float)cmd.min_confidence);
  if (cmd.people > 0) {
    HFC_CHECK_GOTO(rc, hfc_openpose_keep_top(f, cmd.people), done);
    *n_dropped += rc;
  }
  *n_people += f->n_people;
  HFC_CHECK_GOTO(rc, hfc_openpose_write(out, f), done);
done:
  hfc_openpose_frame_free(f);
  return rc;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.outdir || !*cmd.outdir)
    return hfc_cli_exit(&TOOL, hfc_error_set(HFC_EINVAL, "missing -O OUTDIR (see --help)"));
  char **inputs = argv + argi;
  int n_inputs = argc - argi;
  rc = check_unique_names(inputs, n_inputs);
  if (rc == HFC_EINVAL) return hfc_cli_exit(&TOOL, rc);
  if (rc) return hfc_cli_fail(&TOOL);

  /* Pass 1 checks every input, so that one bad frame of a sequence writes nothing at all. */
  for (int i = 0; i < n_inputs; i++) {
    hfc_openpose_frame *f;
    if (hfc_openpose_read(inputs[i], &f) < 0) return hfc_cli_fail(&TOOL);
    hfc_openpose_frame_free(f);
  }
  if (hfc_path_mkdirs(cmd.outdir) < 0) return hfc_cli_fail(&TOOL);
  int64_t n_people = 0, n_zeroed = 0, n_dropped = 0;
  for (int i = 0; i < n_inputs; i++) {
    char out[PATH_MAX];
    if (hfc_path_join(out, sizeof out, cmd.outdir, hfc_path_basename(inputs[i])) < 0 ||
        convert(inputs[i], out, &n_people, &n_zeroed, &n_dropped) < 0)
      return hfc_cli_fail(&TOOL);
  }
  hfc_info("%d file%s, %lld people kept, %lld dropped, %lld keypoints zeroed -> %s", n_inputs,
           n_inputs == 1 ? "" : "s", (long long)n_people, (long long)n_dropped, (long long)n_zeroed,
           cmd.outdir);
  return 0;
}
