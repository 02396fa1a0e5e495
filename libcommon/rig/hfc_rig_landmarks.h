/* The 27 tracking landmarks of METHOD.md section 2 (21 body joints, 6 face landmarks), attached
 * to a character's skeleton: landmark l hangs on joint landmark_joints[l] with the offset
 * landmark_offsets[3l] in that joint's rest frame (hfc_character.h), so its posed position is
 * G_j * offset (hfc_makehuman_landmark_positions computes it for any character).
 *
 * Order (names are the character's landmark_names; "-" = no such point in that set; kp137 is
 * the index in the 137-point order of hfc_makehuman.h / gt/params landmarks_3d / the
 * triangulation, BODY_25 first, face at 67 + face index):
 *
 *   idx name        BODY_25 face70 kp137  source
 *   --- body (21): BODY_25 without its four head points (REye, LEye, REar, LEar) ---
 *    0  nose           0     30     0    frontmost head vertex
 *    1  neck           1      -     1    joint origin
 *    2  rshoulder      2      -     2    joint origin
 *    3  relbow         3      -     3    joint origin
 *    4  rwrist         4      -     4    joint origin
 *    5  lshoulder      5      -     5    joint origin
 *    6  lelbow         6      -     6    joint origin
 *    7  lwrist         7      -     7    joint origin
 *    8  midhip         8      -     8    midpoint of the hip joints, on their common parent
 *    9  rhip           9      -     9    joint origin
 *   10  rknee         10      -    10    joint origin
 *   11  rankle        11      -    11    joint origin
 *   12  lhip          12      -    12    joint origin
 *   13  lknee         13      -    13    joint origin
 *   14  lankle        14      -    14    joint origin
 *   15  lbigtoe       19      -    19    foot vertex: front 30%, max z - 0.5 |x - x_midhip|
 *   16  lsmalltoe     20      -    20    foot vertex: front 30%, max z + |x - x_midhip|
 *   17  lheel         21      -    21    foot vertex minimising y + z (back, bottom)
 *   18  rbigtoe       22      -    22    as 15, right
 *   19  rsmalltoe     23      -    23    as 16, right
 *   20  rheel         24      -    24    as 17, right
 *   --- face (6) ---
 *   21  reye          15     68    15    frontmost head vertex near the estimated pupil
 *   22  leye          16     69    16    same, left
 *   23  rear          17      -    17    most lateral head vertex, y in eye_y + [-0.7, 0.1] IOD
 *   24  lear          18      -    18    same, left
 *   25  rmouth         -     48   115    frontmost head vertex near the estimated mouth corner
 *   26  lmouth         -     54   121    same, left
 * R / L are the subject's right and left (R = -X when the actor faces +Z).
 *
 * Joints are found by name: for each joint-origin landmark the first name of a built-in
 * candidate list that the skeleton has (MakeHuman default: upperarm01.R ...; cmu_mb: RightArm
 * ...; generic: r_shoulder, RShoulder, shoulder.R ...; the lists are in hfc_rig_landmarks.c and
 * docs/rig.md), or the caller's name. The head region is the set of vertices whose
 * dominant skin joint is the head joint or below it (without skin weights: the vertices at most
 * 0.02 H below the head joint and within 0.12 H of it horizontally, H = the mesh's height).
 * Face points are estimated from the nose tip and the head width w (x extent of the head
 * vertices within 0.01 H of the nose's height) with the facial proportions of
 * hfc_makehuman's face template (inter-pupil distance IOD = 0.42 w, pupils 0.56 IOD above the
 * nose tip, mouth corners at +-0.40 IOD, 0.54 IOD below it); a caller (or a known asset) can
 * instead give the vertex of any landmark. Mesh-derived points hang on the vertex's dominant
 * skin joint, else on the head (face) or ankle (feet) joint. A foot is the set of vertices whose
 * dominant skin joint is the ankle joint or below it (without skin weights: the vertices below the
 * ankle, nearer to it than to the other ankle in x); its toe points are taken among its vertices
 * in the front 30% of its z extent and not above the ankle. */
#ifndef HFC_RIG_LANDMARKS_H
#define HFC_RIG_LANDMARKS_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"

#define HFC_RIG_N_BODY_LANDMARKS 21
#define HFC_RIG_N_FACE_LANDMARKS 6
#define HFC_RIG_N_LANDMARKS 27

typedef struct hfc_rig_landmark_info {
  const char *name; /* borrowed static string */
  int body25;       /* BODY_25 index or -1 */
  int face70;       /* face-70 index or -1 */
  int kp137;        /* index in the 137-point order (always >= 0) */
} hfc_rig_landmark_info;

/* Row idx of the table above (borrowed static data), NULL out of range. */
const hfc_rig_landmark_info *hfc_rig_landmark_info_get(int idx);

typedef struct hfc_rig_landmark_opts {
  /* NULL, or [HFC_RIG_N_LANDMARKS] joint names (borrowed; NULL entries: built-in lists). For
   * a joint-origin landmark the joint it sits on; for a mesh-derived one the joint it hangs
   * on. For midhip: the joint it hangs on. Index 1 (neck) and 0 (nose: the head joint) also
   * define the head region's joints. */
  const char *const *joint_names;
  /* NULL, or [HFC_RIG_N_LANDMARKS] mesh vertex indices whose rest positions the landmarks take
   * (-1: automatic). */
  const int32_t *vertices;
} hfc_rig_landmark_opts;

/* Computes the 27 landmarks of c from its skeleton (rest pose), mesh and (when present) skin
 * weights, and replaces c's landmarks with them (names, joints, offsets; owned by c). opts NULL:
 * everything automatic. label names the character in messages ("actor.ply: no joint for
 * landmark 'rknee' (tried lowerleg01.R, RightLeg, ...)"). */
int hfc_rig_landmarks_attach(hfc_character *c, const hfc_rig_landmark_opts *opts,
                             const char *label);

/* Known assets: a character that carries the 137 OpenPose landmarks of hfc_makehuman (its
 * landmarks 0..136 in that order) keeps exactly the 27 of the table (their joints and offsets
 * unchanged), renamed. HFC_EINVAL when c has not 137 landmarks. */
int hfc_rig_landmarks_from_makehuman(hfc_character *c);

/* Rest positions [3 * 27] (caller's) of the landmarks a character holds, l in table order:
 * B_j * offset. HFC_EINVAL when c has not 27 landmarks. */
int hfc_rig_landmarks_rest(const hfc_character *c, double *out);

#endif
