/* libFuzzer target for the BVH parser. Beyond "no crash, no sanitizer report": an accepted file
 * has a consistent hierarchy and channel layout, only finite values, converts to a skeleton that
 * validates, and retargets onto that skeleton. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character.h"
#include "character/hfc_retarget.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_bvh *b;
  if (hfc_bvh_parse(data, size, "fuzz.bvh", NULL, &b) < 0) return 0;
  if (b->n_joints == 0 || b->parents[0] != -1 || b->channel_offsets[0] != 0) abort();
  for (size_t j = 0; j < b->n_joints; j++) {
    if (j > 0 && (b->parents[j] < 0 || b->parents[j] >= (int32_t)j)) abort();
    if (b->n_channels[j] > 6 ||
        b->channel_offsets[j + 1] != b->channel_offsets[j] + b->n_channels[j])
      abort();
    if (strlen(b->names[j]) == 0 || hfc_bvh_find(b, b->names[j]) != (int32_t)j) abort();
  }
  if (b->n_values != b->channel_offsets[b->n_joints]) abort();
  for (size_t i = 0; i < b->n_frames * b->n_values; i++)
    if (!isfinite(b->values[i])) abort();
  for (size_t e = 0; e < b->n_end_sites; e++)
    if (b->end_parents[e] < 0 || (size_t)b->end_parents[e] >= b->n_joints) abort();
  double *W = malloc(16 * b->n_joints * sizeof *W);
  if (!W) abort();
  hfc_bvh_world(b, HFC_BVH_ZERO_POSE, W);
  if (b->n_frames) hfc_bvh_world(b, b->n_frames - 1, W);
  free(W);
  hfc_skeleton s;
  if (hfc_bvh_to_skeleton(b, &s) < 0 || hfc_skeleton_validate(&s, "fuzz") < 0) abort();
  /* Huge offsets can overflow to inf in FK; only clean failure or success is required. */
  hfc_retarget_opts o = {.source_style = HFC_STYLE_SAME_NAMES, .origin_zero_pose = 1};
  hfc_motion *m = NULL;
  if (hfc_retarget_bvh(b, "fuzz.bvh", &s, &o, &m) == 0 && m->n_frames != b->n_frames) abort();
  hfc_motion_free(m);
  hfc_skeleton_clear(&s);
  hfc_bvh_free(b);
  return 0;
}
