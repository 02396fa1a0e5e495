/* Issue 6, criterion 1: bone-heat weights (hfc_boneheat) on the MakeHuman body with the cmu_mb rig
 * and its own joint positions, against MakeHuman's artist weights (default_weights.mhw summed
 * per cmu_mb bone), both posed by DQS (and LBS, reported) over 200 frames spread over every
 * shared BVH clip: mean vertex distance <= 1.5 cm, 95th percentile <= 4 cm. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_makehuman.h"
#include "hfc_test.h"
#include "hfc_test_clips.h"
#include "rig/hfc_boneheat.h"
#include "rig/hfc_rigcompare.h"
#include "rig/hfc_skeldef.h"

static void test_makehuman_cmu_mb(void **state) {
  (void)state;
  const char *data = hfc_test_data_dir();
  if (!data) skip();
  char dir[1024];
  snprintf(dir, sizeof dir, "%s/makehuman", data);
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  o.rig = HFC_MAKEHUMAN_RIG_CMU_MB;
  o.expressions = 0;
  o.keypoints = 0;
  hfc_character *ref = NULL, *rig = NULL;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &ref));
  assert_int_equal(ref->mesh->n_vertices, 13380);

  /* The template's tails (the .mhskel bones) with the character's own joint positions. */
  hfc_skeldef *def = NULL;
  HFC_ASSERT_OK(hfc_skeldef_builtin("cmu_mb", dir, &def));
  assert_int_equal(def->n_joints, ref->skeleton.n_joints);
  hfc_skeleton sk;
  double *tails = NULL;
  HFC_ASSERT_OK(hfc_skeldef_to_skeleton(def, "cmu_mb", &sk, &tails));
  hfc_bone *bones = NULL;
  size_t nb = 0;
  HFC_ASSERT_OK(hfc_boneheat_bones(&ref->skeleton, tails, ref->mesh, &bones, &nb));
  hfc_boneheat_opts bo;
  hfc_boneheat_opts_default(&bo);
  hfc_boneheat_stats st;
  size_t K = 0;
  int32_t *sj = NULL;
  float *sw = NULL;
  HFC_ASSERT_OK(hfc_boneheat_weights(ref->mesh, bones, nb, ref->skeleton.n_joints, &bo, &K, &sj,
                                     &sw, &st));
  printf("bone heat: %zu bones, %zu vertices see no bone, %zu clamped edges, visibility %.2f s, "
         "factor %.2f s, solve %.2f s\n",
         nb, st.n_invisible, st.n_clamped_edges, st.seconds_visibility, st.seconds_factor,
         st.seconds_solve);
  assert_int_equal(K, 4);
  for (size_t i = 0; i < ref->mesh->n_vertices; i++) {
    double s = 0.0;
    for (size_t k = 0; k < K; k++) s += sw[i * K + k];
    HFC_ASSERT_NEAR(s, 1.0, 1e-6);
  }
  HFC_ASSERT_OK(hfc_character_clone(ref, &rig));
  free(rig->skin_joints);
  free(rig->skin_weights);
  rig->skin_joints = sj;
  rig->skin_weights = sw;
  rig->n_influences = K;
  HFC_ASSERT_OK(hfc_character_validate(rig, "rig"));

  const char *paths[HFC_TEST_N_BVH_CLIPS];
  char store[HFC_TEST_N_BVH_CLIPS][1024];
  for (size_t k = 0; k < HFC_TEST_N_BVH_CLIPS; k++) {
    snprintf(store[k], sizeof store[k], "%s/%s", data, HFC_TEST_BVH_CLIPS[k]);
    paths[k] = store[k];
  }
  hfc_rigcompare_poses *p = NULL;
  HFC_ASSERT_OK(
      hfc_rigcompare_clip_poses(&ref->skeleton, paths, HFC_TEST_N_BVH_CLIPS, 200, &p));
  assert_int_equal(p->n_frames, 200);
  hfc_rigcompare_result r;
  HFC_ASSERT_OK(hfc_rigcompare_run(ref, rig, p, &r));
  printf("makehuman cmu_mb, 200 frames of %zu clips: DQS mean %.3f cm p95 %.3f cm max %.2f cm; "
         "LBS mean %.3f cm p95 %.3f cm max %.2f cm\n",
         p->n_clips_used, 100 * r.mean[0], 100 * r.p95[0], 100 * r.max[0], 100 * r.mean[1],
         100 * r.p95[1], 100 * r.max[1]);
  assert_true(r.mean[0] <= 0.015);
  assert_true(r.p95[0] <= 0.04);
  hfc_rigcompare_poses_free(p);
  free(bones);
  free(tails);
  hfc_skeleton_clear(&sk);
  hfc_skeldef_free(def);
  hfc_character_free(rig);
  hfc_character_free(ref);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_makehuman_cmu_mb),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
