/* hfc-skindiff: how far apart two skinnings of one character pose (issue 6, criterion 1). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "character/hfc_character.h"
#include "character/hfc_gltf.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "rig/hfc_rigcompare.h"

static struct cmdline {
  int frames;
  double amplitude;
  double height;
  int seed;
} cmd = {200, 0.35, 0.0, 1};

static const hfc_opt OPTS[] = {
    {"frames", 'n', HFC_OPT_INT, &cmd.frames, "N", "poses in all, spread over the clips (200)",
     NULL, 1, 100000},
    {"amplitude", 0, HFC_OPT_DOUBLE, &cmd.amplitude, "RAD",
     "without clips: random DOF angles uniform in [-RAD, RAD] (0.35)", NULL, 0, 3.2},
    {"height", 0, HFC_OPT_DOUBLE, &cmd.height, "H",
     "report distances as if the character were scaled to height H (its y extent); 0: as is",
     NULL, 0, 1e9},
    {"seed", 0, HFC_OPT_INT, &cmd.seed, "N", "seed of the random poses (1)", NULL, 0, 2147483647},
    {0}};

static const hfc_tool TOOL = {
    "hfc-skindiff",
    "compare two skinnings of one character over a motion (DQS and LBS)",
    "hfc-skindiff REF.glb TEST.glb [CLIP.bvh...] [options]",
    "Poses REF and TEST (the same mesh and skeleton, different skin weights) with the same\n"
    "parameters: N frames spread evenly over the BVH clips (retargeted onto the skeleton), or\n"
    "N seeded random poses when no clip is given. Prints one line of the vertex distances\n"
    "over all frames and vertices, in the mesh units times --height / mesh height:\n"
    "  frames=N dqs_mean=.. dqs_p95=.. dqs_max=.. lbs_mean=.. lbs_p95=.. lbs_max=..",
    "hfc-skindiff artist.glb rigged.glb cmu_12_03_walk.bvh cmu_05_11_dance_pirouette.bvh",
    OPTS,
    2,
    -1};

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  hfc_character *ref = NULL, *test = NULL;
  hfc_rigcompare_poses *p = NULL;
  int status = 1;
  if (hfc_gltf_read(argv[argi], &ref) < 0 || hfc_gltf_read(argv[argi + 1], &test) < 0) goto out;
  size_t n_clips = (size_t)(argc - argi - 2);
  if (n_clips) {
    if (hfc_rigcompare_clip_poses(&ref->skeleton, (const char *const *)(argv + argi + 2),
                                  n_clips, (size_t)cmd.frames, &p) < 0)
      goto out;
  } else if (hfc_rigcompare_random_poses(&ref->skeleton, (size_t)cmd.frames, cmd.amplitude,
                                         (unsigned long long)cmd.seed, &p) < 0) {
    goto out;
  }
  hfc_rigcompare_result r;
  if (hfc_rigcompare_run(ref, test, p, &r) < 0) goto out;
  double f = 1.0;
  if (cmd.height > 0.0) {
    float lo[3], hi[3];
    if (hfc_mesh_bounds(ref->mesh, lo, hi) < 0) goto out;
    f = cmd.height / (double)(hi[1] - lo[1]);
  }
  printf("frames=%zu scale=%.6g dqs_mean=%.6g dqs_p95=%.6g dqs_max=%.6g lbs_mean=%.6g "
         "lbs_p95=%.6g lbs_max=%.6g\n",
         p->n_frames, f, f * r.mean[0], f * r.p95[0], f * r.max[0], f * r.mean[1], f * r.p95[1],
         f * r.max[1]);
  status = 0;
out:
  if (status) hfc_cli_fail(&TOOL);
  hfc_rigcompare_poses_free(p);
  hfc_character_free(ref);
  hfc_character_free(test);
  return status;
}
