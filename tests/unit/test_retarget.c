/* Unit tests of character/hfc_retarget: naming-style detection and mapping of every clip,
 * strict / lenient modes, retargeting every clip onto MakeHuman cmu_mb and default rigs without
 * joint flips, exact reproduction on the clip's own skeleton, T-pose -> A-pose rest alignment,
 * and finger poses from the MakeHuman CC0 poses.
 *
 * Target skeletons come from the MakeHuman loader (hfc_makehuman.h) and joint positions from the
 * library FK (hfc_fk.h). */
#include "hfc_test.h"
#include "hfc_test_clips.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character.h"
#include "character/hfc_retarget.h"
#include "character/hfc_fk.h"
#include "character/hfc_makehuman.h"
#include "core/hfc_error.h"

/* A MakeHuman rig's skeleton from the library loader (hfc_makehuman.h), in MakeHuman's
 * decimetres (unit_scale 1). */
static void load_mh_skeleton(const char *rig, hfc_skeleton *s) {
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  HFC_ASSERT_OK(hfc_makehuman_rig_from_name(rig, &o.rig));
  o.expressions = 0;
  o.keypoints = 0;
  o.unit_scale = 1.0;
  hfc_character *c;
  HFC_ASSERT_OK(hfc_makehuman_load(hfc_test_data_path("makehuman"), &o, &c));
  HFC_ASSERT_OK(hfc_skeleton_copy(&c->skeleton, s));
  hfc_character_free(c);
}

/* World joint positions pos [3 n_joints] through the library FK (hfc_fk.h). One evaluator is
 * kept for the skeleton in use; skel_clear drops it with the skeleton. */
static hfc_fk *cached_fk;
static const hfc_skeleton *cached_skel;
static void fk(const hfc_skeleton *s, const double *theta, const double *alpha, const double *t,
               double *pos) {
  if (cached_skel != s) {
    hfc_fk_free(cached_fk);
    HFC_ASSERT_OK(hfc_fk_create(s, &cached_fk));
    cached_skel = s;
  }
  hfc_fk_eval(cached_fk, theta, alpha, t);
  const double *G = hfc_fk_global(cached_fk);
  for (size_t j = 0; j < s->n_joints; j++)
    for (int k = 0; k < 3; k++) pos[3 * j + (size_t)k] = G[16 * j + 4 * (size_t)k + 3];
}
static void skel_clear(hfc_skeleton *s) {
  if (cached_skel == s) {
    hfc_fk_free(cached_fk);
    cached_fk = NULL;
    cached_skel = NULL;
  }
  hfc_skeleton_clear(s);
}

#define all_clips HFC_TEST_BVH_CLIPS
static const int all_styles[] = {
    HFC_STYLE_ICLONE,        HFC_STYLE_DAZ,        HFC_STYLE_MOTIONBUILDER, HFC_STYLE_CMU_3DSMAX,
    HFC_STYLE_MOTIONBUILDER, HFC_STYLE_CMU_3DSMAX, HFC_STYLE_MOTIONBUILDER, HFC_STYLE_OPTITRACK,
    HFC_STYLE_OPTITRACK,     HFC_STYLE_OPTITRACK,  HFC_STYLE_MAKEHUMAN,     HFC_STYLE_MAKEHUMAN,
    HFC_STYLE_MAKEHUMAN};
#define N_CLIPS (sizeof all_clips / sizeof all_clips[0])

/* Every clip's names: the style is detected, and in strict mode every joint is known. */
static void test_styles_and_strict_mapping(void **state) {
  (void)state;
  hfc_skeleton mb;
  load_mh_skeleton("cmu_mb", &mb);
  assert_int_equal(hfc_retarget_detect_style(mb.names, mb.n_joints), HFC_STYLE_MOTIONBUILDER);
  int32_t *map = malloc(mb.n_joints * sizeof *map);
  for (size_t i = 0; i < N_CLIPS; i++) {
    hfc_bvh *b;
    HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path(all_clips[i]), NULL, &b));
    assert_int_equal(hfc_retarget_detect_style(b->names, b->n_joints), all_styles[i]);
    hfc_retarget_opts o = {.strict = 1};
    HFC_ASSERT_OK(hfc_retarget_map(b, all_clips[i], &mb, &o, map));
    size_t n_mapped = 0;
    for (size_t j = 0; j < mb.n_joints; j++) n_mapped += map[j] >= 0;
    /* Every source style drives at least the 19 body joints of cmu_mb it has names for. */
    assert_true(n_mapped >= 19);
    if (all_styles[i] == HFC_STYLE_MOTIONBUILDER) {
      /* One-to-one: every cmu_mb joint, by the same name except LeftHandFinger1. */
      assert_int_equal(n_mapped, 31);
      for (size_t j = 0; j < mb.n_joints; j++) {
        const char *sn = b->names[map[j]];
        if (strstr(mb.names[j], "HandFinger1"))
          assert_non_null(strstr(sn, "HandIndex1"));
        else
          assert_string_equal(sn, mb.names[j]);
      }
    }
    hfc_bvh_free(b);
  }
  assert_string_equal(hfc_retarget_canonical_name(HFC_CJ_L_FOREARM + HFC_CJ_SIDE), "r_forearm");
  assert_int_equal(hfc_retarget_canonical(HFC_STYLE_MAKEHUMAN, "finger3-2.R"),
                   HFC_CJ_L_MIDDLE2 + HFC_CJ_SIDE);
  assert_int_equal(hfc_retarget_canonical(HFC_STYLE_ICLONE, "CC_Base_L_ForearmTwist02"),
                   HFC_CJ_NONE);
  assert_int_equal(hfc_retarget_canonical(HFC_STYLE_CMU_3DSMAX, "LeftShoulder"), HFC_CJ_L_ARM);
  assert_int_equal(hfc_retarget_canonical(HFC_STYLE_MOTIONBUILDER, "LeftShoulder"),
                   HFC_CJ_L_CLAVICLE);

  /* An unknown joint: strict names it, lenient skips it. */
  size_t n;
  uint8_t *raw = hfc_test_read_file(hfc_test_data_path("cmu_mocap/cmu_12_03_walk.bvh"), &n);
  char *p = strstr((char *)raw, "JOINT LThumb");
  assert_non_null(p);
  memcpy(p + 6, "LTentl", 6);
  hfc_bvh *b;
  HFC_ASSERT_OK(hfc_bvh_parse(raw, n, "odd.bvh", NULL, &b));
  hfc_retarget_opts strict = {.strict = 1};
  HFC_ASSERT_FAILS_WITH(hfc_retarget_map(b, "odd.bvh", &mb, &strict, map),
                        "odd.bvh: joint 'LTentl' cannot be mapped");
  HFC_ASSERT_OK(hfc_retarget_map(b, "odd.bvh", &mb, NULL, map));
  size_t n_mapped = 0;
  for (size_t j = 0; j < mb.n_joints; j++) n_mapped += map[j] >= 0;
  assert_int_equal(n_mapped, 30);
  hfc_bvh_free(b);
  free(raw);
  free(map);
  skel_clear(&mb);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Per-joint steps |p(f+1) - p(f)| of nj joints over nf frames (positions [3 nj] per frame)
 * and each joint's median step. */
static void steps_and_medians(const double *pos, size_t nj, size_t nf, double *steps, double *med) {
  double *tmp = malloc(nf * sizeof *tmp);
  for (size_t j = 0; j < nj; j++) {
    for (size_t f = 0; f + 1 < nf; f++) {
      const double *a = pos + 3 * (nj * f + j), *c = pos + 3 * (nj * (f + 1) + j);
      steps[j * nf + f] = tmp[f] =
          sqrt((a[0] - c[0]) * (a[0] - c[0]) + (a[1] - c[1]) * (a[1] - c[1]) +
               (a[2] - c[2]) * (a[2] - c[2]));
    }
    qsort(tmp, nf - 1, sizeof *tmp, cmp_double);
    med[j] = tmp[(nf - 1) / 2];
  }
  free(tmp);
}

/* Retargets a clip onto s. *worst: over mapped target joints and frames, the step divided by
 * the larger of the joint's median step and its source joint's step (scaled to the target): a
 * flip makes the target jump where the source does not. *src_worst: the source's own largest
 * step-to-median ratio over those joints (the literal "5x its median" test, which the real
 * clips fail by themselves: 12_03's T-pose frame, fair1_jumping's glitches). */
static void flip_stats(const hfc_bvh *b, const char *label, const hfc_skeleton *s,
                       const hfc_motion *m, double *worst, double *src_worst, double *worst_dtheta,
                       double *worst_dalpha, size_t *n_wraps, size_t *n_mapped) {
  *n_mapped = m->n_mapped;
  int32_t *map = malloc(s->n_joints * sizeof *map);
  HFC_ASSERT_OK(hfc_retarget_map(b, label, s, NULL, map));
  size_t nj = s->n_joints, ns = b->n_joints, nf = m->n_frames;
  double *pos = malloc(3 * nj * nf * sizeof *pos), *spos = malloc(3 * ns * nf * sizeof *spos);
  double *W = malloc(16 * ns * sizeof *W);
  for (size_t f = 0; f < nf; f++) {
    fk(s, m->theta + f * m->n_dofs, m->alpha + 3 * f, m->t + 3 * f, pos + 3 * nj * f);
    hfc_bvh_world(b, f, W);
    for (size_t j = 0; j < ns; j++)
      for (int k = 0; k < 3; k++)
        spos[3 * (ns * f + j) + (size_t)k] = W[16 * j + 4 * (size_t)k + 3];
  }
  *worst = *src_worst = *worst_dtheta = *worst_dalpha = 0;
  *n_wraps = 0;
  if (nf > 2) {
    double *st = malloc(nj * nf * sizeof *st), *tm = malloc(nj * sizeof *tm);
    double *ss = malloc(ns * nf * sizeof *ss), *sm = malloc(ns * sizeof *sm);
    steps_and_medians(pos, nj, nf, st, tm);
    steps_and_medians(spos, ns, nf, ss, sm);
    int ts = hfc_retarget_detect_style(s->names, s->n_joints);
    /* Steps under 1e-4 of the rig's height per frame are noise (a planted foot): floor the
     * median there so that a still joint's tiny median does not make any motion a "jump". */
    double lo = INFINITY, hi = -INFINITY, *B = malloc(16 * nj * sizeof *B);
    hfc_skeleton_rest_world(s, B);
    for (size_t j = 0; j < nj; j++) lo = fmin(lo, B[16 * j + 7]), hi = fmax(hi, B[16 * j + 7]);
    free(B);
    double floor_step = 1e-4 * (hi - lo);
    for (size_t j = 0; j < nj; j++) {
      /* Fingers are left out: no clip has finger data (CMU: "should be ignored"), and a
       * MakeHuman finger joint sits at the end of a metacarpal several times longer than the
       * CMU hand bone, so a fast wrist moves it proportionally more. */
      int c = hfc_retarget_canonical(ts, s->names[j]);
      if (map[j] < 0 || (c >= 0 && HFC_CJ_IS_FINGER(c))) continue;
      size_t sj = (size_t)map[j];
      /* A joint that hardly moves in the source (a root at the origin) has no scale to compare. */
      if (sm[sj] <= 0 || tm[j] <= 0) continue;
      for (size_t f = 0; f + 1 < nf; f++) {
        double tstep = st[j * nf + f], sstep = m->scale * ss[sj * nf + f];
        double r = tstep / fmax(fmax(tm[j], floor_step), sstep);
        *worst = fmax(*worst, r);
        *src_worst = fmax(*src_worst, ss[sj * nf + f] / sm[sj]);
      }
    }
    free(st), free(tm), free(ss), free(sm);
  }
  /* From the second step: 12_03, 05_11 and 02_03 begin with a T-pose or reference frame. */
  /* alpha may wrap by 2 pi (a spin); apart from wraps it must not jump. *worst_dalpha is the
   * largest step of alpha that is not a wrap. */
  for (size_t f = 2; f < nf; f++) {
    const double *a = m->alpha + 3 * f, *p = a - 3;
    double da = 0, na = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]),
           np = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (int k = 0; k < 3; k++) da += (a[k] - p[k]) * (a[k] - p[k]);
    int wrap = fabs(na - np) > 2.0;
    *n_wraps += wrap;
    if (!wrap) *worst_dalpha = fmax(*worst_dalpha, sqrt(da));
  }
  for (size_t f = 1; f < nf; f++)
    for (size_t d = 0; d < m->n_dofs; d++)
      *worst_dtheta = fmax(*worst_dtheta,
                           fabs(m->theta[f * m->n_dofs + d] - m->theta[(f - 1) * m->n_dofs + d]));
  free(pos), free(spos), free(W), free(map);
}

/* Largest angle (radians) between a target bone (joint -> child joint) and the source's same
 * bone in target axes, over the limb bones and all frames: the rest alignment makes them equal. */
static double bone_direction_error(const hfc_bvh *b, const hfc_skeleton *s, const hfc_motion *m) {
  static const int bones[4][2] = {{HFC_CJ_L_ARM, HFC_CJ_L_FOREARM},
                                  {HFC_CJ_L_FOREARM, HFC_CJ_L_HAND},
                                  {HFC_CJ_L_THIGH, HFC_CJ_L_SHIN},
                                  {HFC_CJ_L_SHIN, HFC_CJ_L_FOOT}};
  int ss = hfc_retarget_detect_style(b->names, b->n_joints);
  int ts = hfc_retarget_detect_style(s->names, s->n_joints);
  int32_t sj[8][2], tj[8][2];
  for (int i = 0; i < 8; i++)
    for (int e = 0; e < 2; e++) {
      int c = bones[i % 4][e] + (i >= 4 ? HFC_CJ_SIDE : 0);
      sj[i][e] = tj[i][e] = -1;
      for (size_t j = 0; j < b->n_joints; j++)
        if (hfc_retarget_canonical(ss, b->names[j]) == c) sj[i][e] = (int32_t)j;
      for (size_t j = 0; j < s->n_joints; j++)
        if (hfc_retarget_canonical(ts, s->names[j]) == c) tj[i][e] = (int32_t)j;
      assert_true(sj[i][e] >= 0 && tj[i][e] >= 0);
    }
  double *pos = malloc(3 * s->n_joints * sizeof *pos), *W = malloc(16 * b->n_joints * sizeof *W);
  double worst = 0;
  for (size_t f = 0; f < m->n_frames; f += 3) { /* every third frame keeps the ASan run short */
    fk(s, m->theta + f * m->n_dofs, m->alpha + 3 * f, m->t + 3 * f, pos);
    hfc_bvh_world(b, f, W);
    for (int i = 0; i < 8; i++) {
      double dt[3], ds[3], dc[3];
      for (int k = 0; k < 3; k++) {
        dt[k] = pos[3 * tj[i][1] + k] - pos[3 * tj[i][0] + k];
        ds[k] = W[16 * sj[i][1] + 4 * k + 3] - W[16 * sj[i][0] + 4 * k + 3];
      }
      for (int r = 0; r < 3; r++)
        dc[r] = m->world_rotation[3 * r] * ds[0] + m->world_rotation[3 * r + 1] * ds[1] +
                m->world_rotation[3 * r + 2] * ds[2];
      double cx = dt[1] * dc[2] - dt[2] * dc[1], cy = dt[2] * dc[0] - dt[0] * dc[2],
             cz = dt[0] * dc[1] - dt[1] * dc[0];
      double ang =
          atan2(sqrt(cx * cx + cy * cy + cz * cz), dt[0] * dc[0] + dt[1] * dc[1] + dt[2] * dc[2]);
      worst = fmax(worst, ang);
    }
  }
  free(pos);
  free(W);
  return worst;
}

static void test_every_clip_no_flips(void **state) {
  (void)state;
  const char *rigs[3] = {"cmu_mb", "default", "game_engine"};
  for (int r = 0; r < 3; r++) {
    hfc_skeleton s;
    load_mh_skeleton(rigs[r], &s);
    for (size_t i = 0; i < N_CLIPS; i++) {
      hfc_bvh *b;
      HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path(all_clips[i]), NULL, &b));
      double ratio, src_ratio, dth, dal;
      size_t nm, nw;
      hfc_motion *m;
      HFC_ASSERT_OK(hfc_retarget_bvh(b, all_clips[i], &s, NULL, &m));
      flip_stats(b, all_clips[i], &s, m, &ratio, &src_ratio, &dth, &dal, &nw, &nm);
      print_message(
          "%-8s %-52s frames %4zu mapped %3zu  step/median rel. %5.2f (source alone "
          "%7.2f)  max dtheta %.3f dalpha %.3f (%zu wraps)\n",
          rigs[r], all_clips[i], b->n_frames, nm, ratio, src_ratio, dth, dal, nw);
      assert_true(ratio < 5.0);
      assert_true(dal < 1.0); /* a Rodrigues sign or 2 pi flip would be about 2 or more */
      if (b->n_frames > 1) {
        double err = bone_direction_error(b, &s, m);
        print_message("         limb bone direction error %.3g rad\n", err);
        HFC_ASSERT_NEAR(err, 0, 1e-6);
      }
      hfc_motion_free(m);
      assert_true(nm >= (r == 0 ? 24u : 23u));
      hfc_bvh_free(b);
    }
    skel_clear(&s);
  }
}

/* A clip retargeted onto its own skeleton (hfc_bvh_to_skeleton, names matched directly,
 * translation from the zero pose) reproduces its world joint positions. */
static void test_own_skeleton_reproduces(void **state) {
  (void)state;
  for (size_t i = 0; i < N_CLIPS; i++) {
    hfc_bvh *b;
    HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path(all_clips[i]), NULL, &b));
    /* Non-root position channels have no DOF in a skeleton: leave out clips that use them. */
    int moved = 0;
    for (size_t f = 0; f < b->n_frames; f++)
      for (size_t j = 1; j < b->n_joints; j++)
        for (int c = 0; c < b->n_channels[j]; c++)
          if (b->channels[j][c] <= HFC_BVH_ZPOS &&
              b->values[f * b->n_values + b->channel_offsets[j] + (size_t)c] != 0)
            moved = 1;
    if (moved) {
      print_message("%-52s skipped: non-root joints have position channels\n", all_clips[i]);
      hfc_bvh_free(b);
      continue;
    }
    hfc_skeleton s;
    HFC_ASSERT_OK(hfc_bvh_to_skeleton(b, &s));
    hfc_retarget_opts o = {
        .source_style = HFC_STYLE_SAME_NAMES, .strict = 1, .origin_zero_pose = 1};
    hfc_motion *m;
    HFC_ASSERT_OK(hfc_retarget_bvh(b, all_clips[i], &s, &o, &m));
    assert_int_equal(m->n_mapped, b->n_joints);
    HFC_ASSERT_NEAR(m->scale, 1, 0);
    double *pos = malloc(3 * s.n_joints * sizeof *pos), *W = malloc(16 * b->n_joints * sizeof *W);
    double err = 0, size = 0;
    for (size_t f = 0; f < b->n_frames; f++) {
      fk(&s, m->theta + f * m->n_dofs, m->alpha + 3 * f, m->t + 3 * f, pos);
      hfc_bvh_world(b, f, W);
      for (size_t j = 0; j < s.n_joints; j++)
        for (int k = 0; k < 3; k++) {
          err = fmax(err, fabs(pos[3 * j + (size_t)k] - W[16 * j + 4 * (size_t)k + 3]));
          size = fmax(size, fabs(W[16 * j + 4 * (size_t)k + 3]));
        }
    }
    print_message("%-52s max joint position error %.3g (coordinates up to %.4g)\n", all_clips[i],
                  err, size);
    HFC_ASSERT_NEAR(err, 0, 1e-6);
    free(pos);
    free(W);
    hfc_motion_free(m);
    skel_clear(&s);
    hfc_bvh_free(b);
  }
}

/* Elevation (degrees above the horizontal plane of the target, +y up) of the bone from joint a
 * to joint b at a frame of m. */
static double bone_elevation(const hfc_skeleton *s, const hfc_motion *m, size_t f, const char *a,
                             const char *b) {
  double *pos = malloc(3 * s->n_joints * sizeof *pos);
  fk(s, m->theta + f * m->n_dofs, m->alpha + 3 * f, m->t + 3 * f, pos);
  int32_t ia = hfc_skeleton_find(s, a), ib = hfc_skeleton_find(s, b);
  assert_true(ia >= 0 && ib >= 0);
  double d[3];
  for (int k = 0; k < 3; k++) d[k] = pos[3 * ib + k] - pos[3 * ia + k];
  free(pos);
  return asin(d[1] / sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])) * 180 / M_PI;
}

/* 12_03's frame 0 is a T-pose; MakeHuman's rest is an A-pose (upper arms about 50 degrees down).
 * With rest alignment the retargeted frame 0 is a T-pose (arm elevation = the source's, -8 deg
 * per the README); without it the arm keeps its A-pose angle plus the source's change. */
static void test_tpose_onto_apose(void **state) {
  (void)state;
  hfc_skeleton s;
  load_mh_skeleton("default", &s);
  hfc_bvh *b;
  HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path("cmu_mocap/cmu_12_03_walk.bvh"), NULL, &b));
  hfc_motion *m, *raw;
  HFC_ASSERT_OK(hfc_retarget_bvh(b, "walk", &s, NULL, &m));
  hfc_retarget_opts o = {.no_rest_alignment = 1};
  HFC_ASSERT_OK(hfc_retarget_bvh(b, "walk", &s, &o, &raw));
  double rest[3] = {0, 0, 0}, *zero = calloc(s.n_dofs, sizeof *zero);
  hfc_motion rm = {.n_frames = 1, .n_dofs = s.n_dofs, .theta = zero, .alpha = rest, .t = rest};
  double e_rest = bone_elevation(&s, &rm, 0, "upperarm01.L", "lowerarm01.L");
  double e_al = bone_elevation(&s, m, 0, "upperarm01.L", "lowerarm01.L");
  double e_al_r = bone_elevation(&s, m, 0, "upperarm01.R", "lowerarm01.R");
  double e_raw = bone_elevation(&s, raw, 0, "upperarm01.L", "lowerarm01.L");
  /* The source's own left arm at frame 0. */
  double *W = malloc(16 * b->n_joints * sizeof *W);
  hfc_bvh_world(b, 0, W);
  int32_t sa = hfc_bvh_find(b, "LeftArm"), sf = hfc_bvh_find(b, "LeftForeArm");
  double d[3];
  for (int k = 0; k < 3; k++) d[k] = W[16 * sf + 4 * k + 3] - W[16 * sa + 4 * k + 3];
  double dy = 0; /* in target axes */
  for (int k = 0; k < 3; k++) dy += m->world_rotation[3 + k] * d[k];
  double e_src = asin(dy / sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])) * 180 / M_PI;
  print_message(
      "upper arm elevation: MakeHuman rest %.1f, source frame 0 %.1f, retargeted %.1f "
      "(right %.1f), without rest alignment %.1f degrees\n",
      e_rest, e_src, e_al, e_al_r, e_raw);
  HFC_ASSERT_NEAR(e_al, e_src, 1e-6);
  HFC_ASSERT_NEAR(e_al_r, e_src, 2.0);
  assert_true(e_rest < -30);
  assert_true(e_raw < -30);
  free(W);
  free(zero);
  hfc_motion_free(m);
  hfc_motion_free(raw);
  hfc_bvh_free(b);
  skel_clear(&s);
}

/* Distance from the wrist to the middle finger's distal joint: a fist shortens it. */
static double finger_reach(const hfc_skeleton *s, const double *theta, const double *alpha,
                           const double *t, const char *side) {
  double *pos = malloc(3 * s->n_joints * sizeof *pos);
  fk(s, theta, alpha, t, pos);
  char a[32], b[32];
  snprintf(a, sizeof a, "wrist.%s", side);
  snprintf(b, sizeof b, "finger3-3.%s", side);
  int32_t ia = hfc_skeleton_find(s, a), ib = hfc_skeleton_find(s, b);
  double d = 0;
  for (int k = 0; k < 3; k++)
    d += (pos[3 * ib + k] - pos[3 * ia + k]) * (pos[3 * ib + k] - pos[3 * ia + k]);
  free(pos);
  return sqrt(d);
}

/* Finger poses from the MakeHuman CC0 poses onto a walking frame: fight01's clenched right
 * fist closes the hand, weight 0.5 is half way in angle, only finger DOFs change. */
static void test_hand_pose(void **state) {
  (void)state;
  hfc_skeleton s;
  load_mh_skeleton("default", &s);
  hfc_bvh *walk, *fight;
  HFC_ASSERT_OK(
      hfc_bvh_read(hfc_test_data_path("cmu_mocap/cmu_16_11_walk_veer_left.bvh"), NULL, &walk));
  HFC_ASSERT_OK(hfc_bvh_read(hfc_test_data_path("makehuman_poses_cc0/fight01.bvh"), NULL, &fight));
  hfc_motion *m;
  HFC_ASSERT_OK(hfc_retarget_bvh(walk, "walk", &s, NULL, &m));
  size_t f = 200, nd = s.n_dofs;
  const double *th0 = m->theta + f * nd, *al = m->alpha + 3 * f, *t = m->t + 3 * f;
  double *full = malloc(nd * sizeof *full), *half = malloc(nd * sizeof *half);
  double *left = malloc(nd * sizeof *left);
  memcpy(full, th0, nd * sizeof *full);
  memcpy(half, th0, nd * sizeof *half);
  memcpy(left, th0, nd * sizeof *left);
  HFC_ASSERT_OK(hfc_retarget_apply_hand_pose(fight, 0, "fight01.bvh", &s, NULL, 1.0, 3, full));
  HFC_ASSERT_OK(hfc_retarget_apply_hand_pose(fight, 0, "fight01.bvh", &s, NULL, 0.5, 3, half));
  HFC_ASSERT_OK(hfc_retarget_apply_hand_pose(fight, 0, "fight01.bvh", &s, NULL, 1.0, 1, left));
  size_t n_changed = 0;
  for (size_t j = 0; j < s.n_joints; j++) {
    int c = hfc_retarget_canonical(HFC_STYLE_MAKEHUMAN, s.names[j]);
    int finger = c >= 0 && HFC_CJ_IS_FINGER(c), is_left = strstr(s.names[j], ".L") != NULL;
    for (uint32_t d = s.dof_offsets[j]; d < s.dof_offsets[j + 1]; d++) {
      if (!finger) {
        HFC_ASSERT_NEAR(full[d], th0[d], 0);
        continue;
      }
      n_changed += fabs(full[d] - th0[d]) > 1e-3;
      HFC_ASSERT_NEAR(half[d], 0.5 * (th0[d] + full[d]), 1e-12);
      HFC_ASSERT_NEAR(left[d], is_left ? full[d] : th0[d], 1e-12);
    }
  }
  double r0 = finger_reach(&s, th0, al, t, "L"), r1 = finger_reach(&s, full, al, t, "L");
  double q0 = finger_reach(&s, th0, al, t, "R"), q1 = finger_reach(&s, full, al, t, "R");
  double qh = finger_reach(&s, half, al, t, "R");
  /* fight01 clenches only the right hand; its left fingers are at rest. */
  print_message(
      "fight01: %zu finger DOFs changed; wrist-to-middle-distal right %.3f -> %.3f "
      "(half weight %.3f), left %.3f -> %.3f (dm)\n",
      n_changed, q0, q1, qh, r0, r1);
  assert_true(n_changed >= 20);
  assert_true(q1 < 0.7 * q0);
  assert_true(qh < q0 && qh > q1);
  HFC_ASSERT_NEAR(r1, r0, 0.05 * r0);
  HFC_ASSERT_FAILS_WITH(
      hfc_retarget_apply_hand_pose(fight, 0, "fight01.bvh", &s, NULL, 1.5, 3, full),
      "fight01.bvh: hand pose weight");
  free(full), free(half), free(left);
  hfc_motion_free(m);
  hfc_bvh_free(walk);
  hfc_bvh_free(fight);
  skel_clear(&s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_styles_and_strict_mapping),
      cmocka_unit_test(test_every_clip_no_flips),
      cmocka_unit_test(test_own_skeleton_reproduces),
      cmocka_unit_test(test_tpose_onto_apose),
      cmocka_unit_test(test_hand_pose),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
