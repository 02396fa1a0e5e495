/* Joint-name mapping and motion retargeting from BVH clips onto an hfc_skeleton.
 *
 * Names go through a canonical joint set (HFC_CJ_*): every naming style found in the data has a
 * table (source name -> canonical joint, or "known, not transferred" for twist, face, toe and
 * End-Site-like helper bones); a target rig's names are mapped with the table of its own style.
 * The tables are listed in docs/character.md.
 *
 * Retargeting is rest-pose alignment in world space (docs/character.md has the maths):
 *   C      rotation from the source's world axes to the target's, from the hips->head (up) and
 *          right->left thigh (left) directions of both rest poses;
 *   dR_s   W_s(frame) W_s(ref)^-1, the world rotation change of source joint s since the
 *          reference pose (the BVH zero pose, or a chosen reference frame);
 *   A_j    the smallest rotation taking target joint j's rest bone direction onto the source's
 *          (so a T-pose source drives an A-pose MakeHuman into a T-pose at the reference pose);
 *   G_j    = C dR_s C^T A_j B_j (rotation part) for a mapped target joint, G_parent rest_local_j
 *          for an unmapped one; composed down the chain with what the parents actually reached,
 *          converted to local rotations and to the joint's DOF angles (nearest branch to the
 *          previous frame), root rotation -> alpha (Rodrigues), root DOFs 0, hips translation
 *          scaled by the ratio of hip heights -> t.
 */
#ifndef HFC_RETARGET_H
#define HFC_RETARGET_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character.h"

/* Naming styles. Source styles and target rig styles share the same tables. */
enum {
  HFC_STYLE_AUTO = 0,      /* detect from the names (hfc_retarget_detect_style) */
  HFC_STYLE_MOTIONBUILDER, /* CMU MotionBuilder-friendly BVH and MakeHuman cmu_mb rig */
  HFC_STYLE_CMU_3DSMAX,    /* CMU 3dsMax-friendly BVH (Hahne): LeftHip, LeftCollar, lowerback */
  HFC_STYLE_DAZ,           /* CMU DAZ-friendly BVH (Hahne): hip, abdomen, rShldr */
  HFC_STYLE_ICLONE,        /* Reallusion iClone CC_Base rig */
  HFC_STYLE_OPTITRACK,     /* OptiTrack/Motive-like (AnimatedDrawings fair1): Spine..Spine3 */
  HFC_STYLE_MAKEHUMAN,     /* MakeHuman default (163 bones) and default_no_toes */
  HFC_STYLE_GAME_ENGINE,   /* MakeHuman game_engine (Unreal-like names) */
  HFC_STYLE_SAME_NAMES,    /* source and target share joint names, axes and units */
  HFC_STYLE_COUNT
};

/* Canonical joints. Right-side ids are left-side id + HFC_CJ_SIDE. */
enum {
  HFC_CJ_NONE = -1, /* a known joint that is not transferred */
  HFC_CJ_HIPS = 0,
  HFC_CJ_SPINE, /* lowest spine bone */
  HFC_CJ_SPINE1,
  HFC_CJ_SPINE2,
  HFC_CJ_SPINE3, /* upper chest, parent of the clavicles */
  HFC_CJ_NECK,
  HFC_CJ_NECK1,
  HFC_CJ_HEAD,
  HFC_CJ_L_CLAVICLE,
  HFC_CJ_L_ARM,
  HFC_CJ_L_FOREARM,
  HFC_CJ_L_HAND,
  HFC_CJ_L_HIPJOINT, /* pelvis-to-hip bone (CMU LHipJoint, MakeHuman pelvis.L) */
  HFC_CJ_L_THIGH,
  HFC_CJ_L_SHIN,
  HFC_CJ_L_FOOT,
  HFC_CJ_L_TOE,
  HFC_CJ_L_MIDDLE1, /* fingers: 1 proximal .. 3 distal; middle first (hand direction) */
  HFC_CJ_L_MIDDLE2,
  HFC_CJ_L_MIDDLE3,
  HFC_CJ_L_INDEX1,
  HFC_CJ_L_INDEX2,
  HFC_CJ_L_INDEX3,
  HFC_CJ_L_RING1,
  HFC_CJ_L_RING2,
  HFC_CJ_L_RING3,
  HFC_CJ_L_PINKY1,
  HFC_CJ_L_PINKY2,
  HFC_CJ_L_PINKY3,
  HFC_CJ_L_THUMB1,
  HFC_CJ_L_THUMB2,
  HFC_CJ_L_THUMB3,
  HFC_CJ_R_CLAVICLE, /* == HFC_CJ_L_CLAVICLE + HFC_CJ_SIDE, and so on */
  HFC_CJ_COUNT = HFC_CJ_R_CLAVICLE + (HFC_CJ_R_CLAVICLE - HFC_CJ_L_CLAVICLE)
};
#define HFC_CJ_SIDE (HFC_CJ_R_CLAVICLE - HFC_CJ_L_CLAVICLE)
#define HFC_CJ_IS_FINGER(c)                               \
  (((c) >= HFC_CJ_L_MIDDLE1 && (c) <= HFC_CJ_L_THUMB3) || \
   ((c) >= HFC_CJ_L_MIDDLE1 + HFC_CJ_SIDE && (c) <= HFC_CJ_L_THUMB3 + HFC_CJ_SIDE))

/* "hips", "l_forearm", "r_index2", ...; "" when out of range. Never NULL. */
const char *hfc_retarget_canonical_name(int canon);
/* "motionbuilder", "cmu_3dsmax", "daz", "iclone", "optitrack", "makehuman", "game_engine",
 * "same_names", "auto". */
const char *hfc_retarget_style_name(int style);
/* The style whose table knows most of the names (ties: the lower style id); HFC_STYLE_AUTO when
 * no table knows at least half of them or the best table finds no hips. */
int hfc_retarget_detect_style(const char (*names)[HFC_CHARACTER_NAME_MAX], size_t n);
/* Canonical id of name in style's table: >= 0, HFC_CJ_NONE (known, not transferred), or -2
 * (unknown to the table). */
int hfc_retarget_canonical(int style, const char *name);

typedef struct hfc_retarget_opts {
  int source_style;    /* HFC_STYLE_*; AUTO detects */
  int target_style;    /* AUTO detects; SAME_NAMES on either side matches names directly */
  int strict;          /* 1: a source joint unknown to its table is an error naming it */
  int rest_from_frame; /* 0: the reference pose is the BVH zero pose; 1: frame rest_frame */
  size_t rest_frame;
  int origin_zero_pose; /* 0: translation is relative to frame origin_frame (default 0);
                           1: relative to the zero pose (the root OFFSET) */
  size_t origin_frame;
  double scale;          /* source-to-target length scale; 0: ratio of hip heights */
  int no_rest_alignment; /* 1: skip A_j (pure world-rotation-change transfer) */
} hfc_retarget_opts;

/* A retargeted clip: per frame the target's parameters of hfc_character.h. */
typedef struct hfc_motion {
  size_t n_frames, n_dofs;
  double frame_time;
  double *theta;                  /* [n_frames * n_dofs] radians */
  double *alpha;                  /* [3 * n_frames] root rotation, Rodrigues vector */
  double *t;                      /* [3 * n_frames] root translation, target units */
  size_t n_mapped;                /* target joints driven by a source joint */
  int source_style, target_style; /* as used (after detection) */
  double scale;                   /* as used */
  double world_rotation[9];       /* C: source world axes -> target world axes (row-major) */
} hfc_motion;
void hfc_motion_free(hfc_motion *m);

/* Source joint index for every target joint (-1: not driven), from the two styles' tables.
 * src_of_dst is the caller's [dst->n_joints] buffer. Two source joints with the same canonical
 * id, or a strict-mode unknown source name, is an error naming label and the joint. */
int hfc_retarget_map(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                     const hfc_retarget_opts *opts, int32_t *src_of_dst);

/* Retargets every frame of src onto dst. label names src in messages. opts may be NULL
 * (defaults: auto styles, lenient, zero-pose reference, origin frame 0, hip-height scale).
 * Joints with 1 DOF, 2 orthogonal DOFs or 3 orthonormal DOFs are supported; other axis sets
 * are HFC_EUNSUPPORTED. *out is owned by the caller: hfc_motion_free. */
int hfc_retarget_bvh(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                     const hfc_retarget_opts *opts, hfc_motion **out);

/* Hand gestures: retargets frame pose_frame of pose (e.g. a MakeHuman CC0 pose with finger
 * articulation) onto dst and blends the local finger DOFs into theta [dst->n_dofs] (in place):
 * theta = (1 - weight) theta + weight theta_pose, for the target joints whose canonical id is a
 * finger of the selected hands (hands: 1 left, 2 right, 3 both). weight in [0, 1]. */
int hfc_retarget_apply_hand_pose(const hfc_bvh *pose, size_t pose_frame, const char *label,
                                 const hfc_skeleton *dst, const hfc_retarget_opts *opts,
                                 double weight, int hands, double *theta);

#endif
