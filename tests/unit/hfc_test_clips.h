/* Every BVH file in the shared data (relative to $HFC_DATA_DIR), in one list for the motion
 * tests: the CMU clips in their four naming styles, the Animated Drawings clips and
 * MakeHuman's single-frame poses. */
#ifndef HFC_TEST_CLIPS_H
#define HFC_TEST_CLIPS_H

static const char *const HFC_TEST_BVH_CLIPS[] = {
    "cmu_mocap/cmu_02_03_run_jog_iclone_rig.bvh",
    "cmu_mocap/cmu_05_11_dance_pirouette.bvh",
    "cmu_mocap/cmu_12_03_walk.bvh",
    "cmu_mocap/cmu_131_03_start_hop_stop.bvh",
    "cmu_mocap/cmu_141_16_wave_hello.bvh",
    "cmu_mocap/cmu_14_14_jumping_jacks_subset_30fps.bvh",
    "cmu_mocap/cmu_16_11_walk_veer_left.bvh",
    "animated_drawings_fair1_mocap/fair1_dab.bvh",
    "animated_drawings_fair1_mocap/fair1_jumping.bvh",
    "animated_drawings_fair1_mocap/fair1_wave_hello.bvh",
    "makehuman_poses_cc0/fight01.bvh",
    "makehuman_poses_cc0/sit01.bvh",
    "makehuman_poses_cc0/standing01.bvh",
};
#define HFC_TEST_N_BVH_CLIPS (sizeof HFC_TEST_BVH_CLIPS / sizeof HFC_TEST_BVH_CLIPS[0])

#endif
