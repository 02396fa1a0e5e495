/* MakeHuman "hm08" assets (base mesh, .mhskel rigs, .mhw skin weights, expression targets) loaded
 * into the plain-data rigged character of hfc_character.h, with an OpenPose keypoint map as
 * character landmarks. docs/character.md has the full definitions (frames, DOF limits,
 * rigidity labels, the keypoint table, units).
 *
 * The asset folder (dir) has the layout of $HFC_DATA_DIR/makehuman:
 *   mesh/base.obj, rigs/default.mhskel, rigs/default_weights.mhw, rigs/<rig>.mhskel,
 *   rigs/mpfb2_weights.<rig>.json, targets/expression-units-caucasian/<unit>.target
 *
 * What a loaded character holds:
 *   - mesh: the faces of base.obj group `body` (vertices 0..13379, indices unchanged), plus the
 *     faces of `helper-skirt` or `helper-tights` (their vertices follow, in base.obj order);
 *     positions times unit_scale; the OBJ texcoords; no vertex colours, no texture.
 *   - skeleton: one joint per bone of the rig, topologically sorted (root first, then depth
 *     first with children in file order). Joint j's origin is its bone's head; its local +Y runs
 *     head -> tail; X and Z come from the bone's rotation plane (default rig) or its Blender roll
 *     (the other rigs). Three rotational DOFs per joint about local X, Y, Z.
 *   - skin: the default weights (or MPFB2's) summed per rig bone, largest max_influences kept,
 *     renormalised to 1.
 *   - rigidity s_i from a per-vertex label (face, hands, feet, skin, tights, skirt).
 *   - blendshapes: the expression units (optional), deltas times unit_scale.
 *   - landmarks: the OpenPose keypoints (optional), HFC_MAKEHUMAN_N_KEYPOINTS of them, each
 *     attached to one joint with a fixed offset, so that posed keypoints are G_j * offset: a
 *     deterministic function of the posed skeleton. Blendshapes do not move them. */
#ifndef HFC_MAKEHUMAN_H
#define HFC_MAKEHUMAN_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"

typedef enum hfc_makehuman_rig {
  HFC_MAKEHUMAN_RIG_DEFAULT = 0,     /* default.mhskel, 163 bones */
  HFC_MAKEHUMAN_RIG_DEFAULT_NO_TOES, /* default_no_toes.mhskel, 137 bones */
  HFC_MAKEHUMAN_RIG_CMU_MB,          /* cmu_mb.mhskel, 31 bones */
  HFC_MAKEHUMAN_RIG_GAME_ENGINE      /* game_engine.mhskel, 53 bones */
} hfc_makehuman_rig;

typedef enum hfc_makehuman_weight_source {
  /* default_weights.mhw summed over each rig bone's weights_reference (else reference) list */
  HFC_MAKEHUMAN_WEIGHTS_REFERENCE = 0,
  HFC_MAKEHUMAN_WEIGHTS_MPFB2 /* rigs/mpfb2_weights.<rig>.json (cmu_mb and game_engine only) */
} hfc_makehuman_weight_source;

typedef enum hfc_makehuman_clothing {
  HFC_MAKEHUMAN_CLOTHING_NONE = 0,
  HFC_MAKEHUMAN_CLOTHING_SKIRT, /* + helper-skirt, 720 vertices */
  HFC_MAKEHUMAN_CLOTHING_TIGHTS /* + helper-tights, 2,674 vertices */
} hfc_makehuman_clothing;

typedef struct hfc_makehuman_opts {
  hfc_makehuman_rig rig;
  hfc_makehuman_weight_source weights;
  hfc_makehuman_clothing clothing;
  int expressions;    /* 1: the 34 expression units as blendshapes (names = file stems) */
  int keypoints;      /* 1: the OpenPose keypoints as landmarks */
  double unit_scale;  /* multiplies every length; 0.1 turns MakeHuman decimetres into metres */
  int max_influences; /* 1..32: skin slots kept per vertex (the largest weights) */
} hfc_makehuman_opts;

/* rig default, reference weights, no clothing, expressions on, keypoints on, unit_scale 0.1,
 * max_influences 8. */
void hfc_makehuman_opts_default(hfc_makehuman_opts *o);
/* HFC_EINVAL with a message naming the option when o is out of range. */
int hfc_makehuman_opts_check(const hfc_makehuman_opts *o);
/* Option values from their names ("default", "default_no_toes", "cmu_mb", "game_engine";
 * "reference", "mpfb2"; "none", "skirt", "tights"). HFC_EINVAL naming the value otherwise. */
int hfc_makehuman_rig_from_name(const char *name, hfc_makehuman_rig *out);
int hfc_makehuman_weights_from_name(const char *name, hfc_makehuman_weight_source *out);
int hfc_makehuman_clothing_from_name(const char *name, hfc_makehuman_clothing *out);
/* "default", "cmu_mb", ...; the file stem of the rig. */
const char *hfc_makehuman_rig_name(hfc_makehuman_rig rig);

/* Loads the character from the asset folder dir (opts NULL: the defaults). *out is owned by the
 * caller: hfc_character_free. It passes hfc_character_validate. Errors name the file:
 * "dir/rigs/default.mhskel: bone 'x' has parent 'y', which is not a bone". */
int hfc_makehuman_load(const char *dir, const hfc_makehuman_opts *opts, hfc_character **out);

/* ---------------------------------------------------------------------------------------------
 * The parsed files (exposed for tests and the fuzzer). */

/* A parsed .mhskel, bones topologically sorted (bone 0 is the root, parents[b] < b). Joint
 * positions are the means of the listed vertices, in file units. */
typedef struct hfc_makehuman_skel {
  size_t n_bones;
  char (*names)[HFC_CHARACTER_NAME_MAX]; /* [n_bones] */
  int32_t *parents;                      /* [n_bones], -1 for bone 0 */
  double *heads;                         /* [3 * n_bones] */
  double *tails;                         /* [3 * n_bones] */
  /* Roll source per bone: 1 = plane (plane_points[9 b] holds the 3 joints' positions in the
   * plane's order), 2 = roll (rolls[b], radians, Blender's convention), 0 = neither (roll 0). */
  uint8_t *roll_kind;   /* [n_bones] */
  double *plane_points; /* [9 * n_bones] */
  double *rolls;        /* [n_bones] */
  /* Default-rig bone names whose weights a bone takes: weights_reference, else reference, else
   * the bone's own name; duplicates within one list removed. CSR over bones. */
  uint32_t *ref_offsets;                /* [n_bones + 1] */
  char (*refs)[HFC_CHARACTER_NAME_MAX]; /* [ref_offsets[n_bones]] */
} hfc_makehuman_skel;

/* Parses a .mhskel held in memory (need not be NUL-terminated); label names it in messages.
 * positions [3 * n_vertices] are the base mesh's (borrowed), for the joint means. Rejects bad
 * JSON, wrong types, vertex indices outside 0..n_vertices-1, missing joints / planes / parents,
 * duplicate bones, several roots or none, parent cycles, non-finite numbers.
 * *out is owned by the caller: hfc_makehuman_skel_free. */
int hfc_makehuman_skel_parse(const void *buf, size_t n, const char *label, const float *positions,
                             size_t n_vertices, hfc_makehuman_skel **out);
void hfc_makehuman_skel_free(hfc_makehuman_skel *s);
/* Index of the bone called name, or -1. */
int32_t hfc_makehuman_skel_find(const hfc_makehuman_skel *s, const char *name);

/* A parsed .mhw (or MPFB2 weights JSON): per bone, CSR lists of (vertex, weight), in file order.
 * Weights are finite and >= 0; vertices are below n_vertices. */
typedef struct hfc_makehuman_weights {
  size_t n_bones;
  char (*names)[HFC_CHARACTER_NAME_MAX]; /* [n_bones], unique */
  uint32_t *offsets;                     /* [n_bones + 1] */
  uint32_t *vertices;                    /* [offsets[n_bones]] */
  float *weights;                        /* [offsets[n_bones]] */
} hfc_makehuman_weights;

/* Parses a .mhw held in memory. *out is owned by the caller: hfc_makehuman_weights_free. */
int hfc_makehuman_weights_parse(const void *buf, size_t n, const char *label, size_t n_vertices,
                                hfc_makehuman_weights **out);
void hfc_makehuman_weights_free(hfc_makehuman_weights *w);

/* Parses a .target ("# ..." lines, then "vertex dx dy dz" lines) held in memory; *vertices and
 * *deltas ([3 * *n_entries]) are owned by the caller (free()). Errors name the file and line. */
int hfc_makehuman_target_parse(const void *buf, size_t n, const char *label, size_t n_vertices,
                               size_t *n_entries, uint32_t **vertices, float **deltas);

/* ---------------------------------------------------------------------------------------------
 * OpenPose keypoints */

#define HFC_MAKEHUMAN_N_BODY 25
#define HFC_MAKEHUMAN_N_HAND 21
#define HFC_MAKEHUMAN_N_FACE 70
/* Landmark order: BODY_25 (0..24), left hand (25..45), right hand (46..66), face (67..136),
 * each part in OpenPose's own order. */
#define HFC_MAKEHUMAN_KP_BODY 0
#define HFC_MAKEHUMAN_KP_LHAND 25
#define HFC_MAKEHUMAN_KP_RHAND 46
#define HFC_MAKEHUMAN_KP_FACE 67
#define HFC_MAKEHUMAN_N_KEYPOINTS 137

/* Posed landmark positions out[3 l] = G_j * landmark_offsets[3 l] for every landmark of c, from
 * posed world transforms G [16 * n_joints] (row-major, as the evaluator gives them; NULL: the
 * rest pose B). out [3 * n_landmarks] is the caller's. */
int hfc_makehuman_landmark_positions(const hfc_character *c, const double *G, double *out);

#endif
