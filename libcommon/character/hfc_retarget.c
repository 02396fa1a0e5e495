/* Joint-name tables and rest-pose-aligned retargeting (see hfc_retarget.h and
 * docs/parts/motion.md for the equations). */
#include "character/hfc_retarget.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_fk.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* ---------------------------------------------------------------- names */

static const char *const canon_names[HFC_CJ_COUNT] = {
    "hips",      "spine",      "spine1",   "spine2",    "spine3",     "neck",       "neck1",
    "head",      "l_clavicle", "l_arm",    "l_forearm", "l_hand",     "l_hipjoint", "l_thigh",
    "l_shin",    "l_foot",     "l_toe",    "l_middle1", "l_middle2",  "l_middle3",  "l_index1",
    "l_index2",  "l_index3",   "l_ring1",  "l_ring2",   "l_ring3",    "l_pinky1",   "l_pinky2",
    "l_pinky3",  "l_thumb1",   "l_thumb2", "l_thumb3",  "r_clavicle", "r_arm",      "r_forearm",
    "r_hand",    "r_hipjoint", "r_thigh",  "r_shin",    "r_foot",     "r_toe",      "r_middle1",
    "r_middle2", "r_middle3",  "r_index1", "r_index2",  "r_index3",   "r_ring1",    "r_ring2",
    "r_ring3",   "r_pinky1",   "r_pinky2", "r_pinky3",  "r_thumb1",   "r_thumb2",   "r_thumb3",
};

const char *hfc_retarget_canonical_name(int canon) {
  return canon >= 0 && canon < HFC_CJ_COUNT ? canon_names[canon] : "";
}

const char *hfc_retarget_style_name(int style) {
  static const char *const n[HFC_STYLE_COUNT] = {"auto",      "motionbuilder", "cmu_3dsmax",
                                                 "daz",       "iclone",        "optitrack",
                                                 "makehuman", "game_engine",   "same_names"};
  return style >= 0 && style < HFC_STYLE_COUNT ? n[style] : "";
}

/* A table entry: pattern -> canonical id of the left side (or the centre). In a pattern, '$'
 * stands for Left/Right, '#' for L/R, '~' for l/r, and a final '*' for any rest of the name. */
typedef struct name_rule {
  const char *pat;
  int canon;
} name_rule;

#define N HFC_CJ_NONE
static const name_rule rules_mb[] = {{"Hips", HFC_CJ_HIPS},
                                     {"#HipJoint", HFC_CJ_L_HIPJOINT},
                                     {"$UpLeg", HFC_CJ_L_THIGH},
                                     {"$Leg", HFC_CJ_L_SHIN},
                                     {"$Foot", HFC_CJ_L_FOOT},
                                     {"$ToeBase", HFC_CJ_L_TOE},
                                     {"LowerBack", HFC_CJ_SPINE},
                                     {"Spine", HFC_CJ_SPINE2},
                                     {"Spine1", HFC_CJ_SPINE3},
                                     {"Neck", HFC_CJ_NECK},
                                     {"Neck1", HFC_CJ_NECK1},
                                     {"Head", HFC_CJ_HEAD},
                                     {"$Shoulder", HFC_CJ_L_CLAVICLE},
                                     {"$Arm", HFC_CJ_L_ARM},
                                     {"$ForeArm", HFC_CJ_L_FOREARM},
                                     {"$Hand", HFC_CJ_L_HAND},
                                     {"$FingerBase", HFC_CJ_L_INDEX1},
                                     {"$HandIndex1", HFC_CJ_L_INDEX2},
                                     {"$HandFinger1", HFC_CJ_L_INDEX2},
                                     {"#Thumb", HFC_CJ_L_THUMB1},
                                     {NULL, 0}};
static const name_rule rules_3dsmax[] = {
    {"Hips", HFC_CJ_HIPS},          {"#HipJoint", HFC_CJ_L_HIPJOINT},
    {"$Hip", HFC_CJ_L_THIGH},       {"$Knee", HFC_CJ_L_SHIN},
    {"$Ankle", HFC_CJ_L_FOOT},      {"$Toe", HFC_CJ_L_TOE},
    {"lowerback", HFC_CJ_SPINE},    {"Chest", HFC_CJ_SPINE2},
    {"Chest2", HFC_CJ_SPINE3},      {"lowerneck", HFC_CJ_NECK},
    {"Neck", HFC_CJ_NECK1},         {"Head", HFC_CJ_HEAD},
    {"$Collar", HFC_CJ_L_CLAVICLE}, {"$Shoulder", HFC_CJ_L_ARM},
    {"$Elbow", HFC_CJ_L_FOREARM},   {"$Wrist", HFC_CJ_L_HAND},
    {"~hand", HFC_CJ_L_INDEX1},     {"#Fingers", HFC_CJ_L_INDEX2},
    {"#Thumb", HFC_CJ_L_THUMB1},    {NULL, 0}};
static const name_rule rules_daz[] = {{"hip", HFC_CJ_HIPS},
                                      {"abdomen", HFC_CJ_SPINE},
                                      {"chest", HFC_CJ_SPINE3},
                                      {"neck", HFC_CJ_NECK},
                                      {"head", HFC_CJ_HEAD},
                                      {"leftEye", N},
                                      {"rightEye", N},
                                      {"~Collar", HFC_CJ_L_CLAVICLE},
                                      {"~Shldr", HFC_CJ_L_ARM},
                                      {"~ForeArm", HFC_CJ_L_FOREARM},
                                      {"~Hand", HFC_CJ_L_HAND},
                                      {"~Thumb1", HFC_CJ_L_THUMB1},
                                      {"~Thumb2", HFC_CJ_L_THUMB2},
                                      {"~Index1", HFC_CJ_L_INDEX1},
                                      {"~Index2", HFC_CJ_L_INDEX2},
                                      {"~Mid1", HFC_CJ_L_MIDDLE1},
                                      {"~Mid2", HFC_CJ_L_MIDDLE2},
                                      {"~Ring1", HFC_CJ_L_RING1},
                                      {"~Ring2", HFC_CJ_L_RING2},
                                      {"~Pinky1", HFC_CJ_L_PINKY1},
                                      {"~Pinky2", HFC_CJ_L_PINKY2},
                                      {"~Buttock", HFC_CJ_L_HIPJOINT},
                                      {"~Thigh", HFC_CJ_L_THIGH},
                                      {"~Shin", HFC_CJ_L_SHIN},
                                      {"~Foot", HFC_CJ_L_FOOT},
                                      {NULL, 0}};
static const name_rule rules_iclone[] = {
    {"RL_BoneRoot", N},
    {"CC_Base_Hip", HFC_CJ_HIPS},
    {"CC_Base_Pelvis", N},
    {"CC_Base_#_Thigh", HFC_CJ_L_THIGH},
    {"CC_Base_#_Calf", HFC_CJ_L_SHIN},
    {"CC_Base_#_Foot", HFC_CJ_L_FOOT},
    {"CC_Base_#_ToeBase", HFC_CJ_L_TOE},
    {"CC_Base_Waist", HFC_CJ_SPINE},
    {"CC_Base_Spine01", HFC_CJ_SPINE2},
    {"CC_Base_Spine02", HFC_CJ_SPINE3},
    {"CC_Base_NeckTwist01", HFC_CJ_NECK},
    {"CC_Base_NeckTwist02", HFC_CJ_NECK1},
    {"CC_Base_Head", HFC_CJ_HEAD},
    {"CC_Base_#_Clavicle", HFC_CJ_L_CLAVICLE},
    {"CC_Base_#_Upperarm", HFC_CJ_L_ARM},
    {"CC_Base_#_Forearm", HFC_CJ_L_FOREARM},
    {"CC_Base_#_Hand", HFC_CJ_L_HAND},
    {"CC_Base_#_Thumb1", HFC_CJ_L_THUMB1},
    {"CC_Base_#_Thumb2", HFC_CJ_L_THUMB2},
    {"CC_Base_#_Thumb3", HFC_CJ_L_THUMB3},
    {"CC_Base_#_Index1", HFC_CJ_L_INDEX1},
    {"CC_Base_#_Index2", HFC_CJ_L_INDEX2},
    {"CC_Base_#_Index3", HFC_CJ_L_INDEX3},
    {"CC_Base_#_Mid1", HFC_CJ_L_MIDDLE1},
    {"CC_Base_#_Mid2", HFC_CJ_L_MIDDLE2},
    {"CC_Base_#_Mid3", HFC_CJ_L_MIDDLE3},
    {"CC_Base_#_Ring1", HFC_CJ_L_RING1},
    {"CC_Base_#_Ring2", HFC_CJ_L_RING2},
    {"CC_Base_#_Ring3", HFC_CJ_L_RING3},
    {"CC_Base_#_Pinky1", HFC_CJ_L_PINKY1},
    {"CC_Base_#_Pinky2", HFC_CJ_L_PINKY2},
    {"CC_Base_#_Pinky3", HFC_CJ_L_PINKY3},
    /* Twist, share, toe, face and breast helpers: known, not transferred. */
    {"CC_Base_#_*Twist*", N},
    {"CC_Base_#_*ShareBone", N},
    {"CC_Base_#_*Toe1", N},
    {"CC_Base_#_Eye", N},
    {"CC_Base_#_Breast", N},
    {"CC_Base_FacialBone", N},
    {"CC_Base_JawRoot", N},
    {"CC_Base_UpperJaw", N},
    {"CC_Base_Tongue*", N},
    {"CC_Base_Teeth*", N},
    {NULL, 0}};
static const name_rule rules_optitrack[] = {{"Hips", HFC_CJ_HIPS},
                                            {"Spine", HFC_CJ_SPINE},
                                            {"Spine1", HFC_CJ_SPINE1},
                                            {"Spine2", HFC_CJ_SPINE2},
                                            {"Spine3", HFC_CJ_SPINE3},
                                            {"Neck", HFC_CJ_NECK},
                                            {"Head", HFC_CJ_HEAD},
                                            {"$Shoulder", HFC_CJ_L_CLAVICLE},
                                            {"$Arm", HFC_CJ_L_ARM},
                                            {"$ForeArm", HFC_CJ_L_FOREARM},
                                            {"$Hand", HFC_CJ_L_HAND},
                                            {"$HandEnd", N},
                                            {"$HandThumb1", HFC_CJ_L_THUMB1},
                                            {"$UpLeg", HFC_CJ_L_THIGH},
                                            {"$Leg", HFC_CJ_L_SHIN},
                                            {"$Foot", HFC_CJ_L_FOOT},
                                            {"$ToeBase", HFC_CJ_L_TOE},
                                            {NULL, 0}};
static const name_rule rules_makehuman[] = {{"root", HFC_CJ_HIPS},
                                            {"spine05", N},
                                            {"spine04", HFC_CJ_SPINE},
                                            {"spine03", HFC_CJ_SPINE1},
                                            {"spine02", HFC_CJ_SPINE2},
                                            {"spine01", HFC_CJ_SPINE3},
                                            {"neck01", HFC_CJ_NECK},
                                            {"neck02", HFC_CJ_NECK1},
                                            {"neck03", N},
                                            {"head", HFC_CJ_HEAD},
                                            {"clavicle.#", HFC_CJ_L_CLAVICLE},
                                            {"shoulder01.#", N},
                                            {"upperarm01.#", HFC_CJ_L_ARM},
                                            {"upperarm02.#", N},
                                            {"lowerarm01.#", HFC_CJ_L_FOREARM},
                                            {"lowerarm02.#", N},
                                            {"wrist.#", HFC_CJ_L_HAND},
                                            {"finger1-1.#", HFC_CJ_L_THUMB1},
                                            {"finger1-2.#", HFC_CJ_L_THUMB2},
                                            {"finger1-3.#", HFC_CJ_L_THUMB3},
                                            {"finger2-1.#", HFC_CJ_L_INDEX1},
                                            {"finger2-2.#", HFC_CJ_L_INDEX2},
                                            {"finger2-3.#", HFC_CJ_L_INDEX3},
                                            {"finger3-1.#", HFC_CJ_L_MIDDLE1},
                                            {"finger3-2.#", HFC_CJ_L_MIDDLE2},
                                            {"finger3-3.#", HFC_CJ_L_MIDDLE3},
                                            {"finger4-1.#", HFC_CJ_L_RING1},
                                            {"finger4-2.#", HFC_CJ_L_RING2},
                                            {"finger4-3.#", HFC_CJ_L_RING3},
                                            {"finger5-1.#", HFC_CJ_L_PINKY1},
                                            {"finger5-2.#", HFC_CJ_L_PINKY2},
                                            {"finger5-3.#", HFC_CJ_L_PINKY3},
                                            {"metacarpal*", N},
                                            {"pelvis.#", HFC_CJ_L_HIPJOINT},
                                            {"upperleg01.#", HFC_CJ_L_THIGH},
                                            {"upperleg02.#", N},
                                            {"lowerleg01.#", HFC_CJ_L_SHIN},
                                            {"lowerleg02.#", N},
                                            {"foot.#", HFC_CJ_L_FOOT},
                                            {"toe1-1.#", HFC_CJ_L_TOE},
                                            {"toe*", N},
                                            {"breast.#", N},
                                            {"eye.#", N},
                                            {"jaw", N},
                                            {"tongue*", N},
                                            {"oris*", N},
                                            {"levator*", N},
                                            {"oculi*", N},
                                            {"orbicularis*", N},
                                            {"risorius*", N},
                                            {"temporalis*", N},
                                            {"special*", N},
                                            {NULL, 0}};
static const name_rule rules_game_engine[] = {{"Root", N},
                                              {"pelvis", HFC_CJ_HIPS},
                                              {"spine_01", HFC_CJ_SPINE},
                                              {"spine_02", HFC_CJ_SPINE1},
                                              {"spine_03", HFC_CJ_SPINE3},
                                              {"neck_01", HFC_CJ_NECK},
                                              {"head", HFC_CJ_HEAD},
                                              {"clavicle_~", HFC_CJ_L_CLAVICLE},
                                              {"upperarm_~", HFC_CJ_L_ARM},
                                              {"lowerarm_~", HFC_CJ_L_FOREARM},
                                              {"hand_~", HFC_CJ_L_HAND},
                                              {"thumb_01_~", HFC_CJ_L_THUMB1},
                                              {"thumb_02_~", HFC_CJ_L_THUMB2},
                                              {"thumb_03_~", HFC_CJ_L_THUMB3},
                                              {"index_01_~", HFC_CJ_L_INDEX1},
                                              {"index_02_~", HFC_CJ_L_INDEX2},
                                              {"index_03_~", HFC_CJ_L_INDEX3},
                                              {"middle_01_~", HFC_CJ_L_MIDDLE1},
                                              {"middle_02_~", HFC_CJ_L_MIDDLE2},
                                              {"middle_03_~", HFC_CJ_L_MIDDLE3},
                                              {"ring_01_~", HFC_CJ_L_RING1},
                                              {"ring_02_~", HFC_CJ_L_RING2},
                                              {"ring_03_~", HFC_CJ_L_RING3},
                                              {"pinky_01_~", HFC_CJ_L_PINKY1},
                                              {"pinky_02_~", HFC_CJ_L_PINKY2},
                                              {"pinky_03_~", HFC_CJ_L_PINKY3},
                                              {"thigh_~", HFC_CJ_L_THIGH},
                                              {"calf_~", HFC_CJ_L_SHIN},
                                              {"foot_~", HFC_CJ_L_FOOT},
                                              {"ball_~", HFC_CJ_L_TOE},
                                              {NULL, 0}};
#undef N

static const name_rule *style_rules(int style) {
  switch (style) {
    case HFC_STYLE_MOTIONBUILDER:
      return rules_mb;
    case HFC_STYLE_CMU_3DSMAX:
      return rules_3dsmax;
    case HFC_STYLE_DAZ:
      return rules_daz;
    case HFC_STYLE_ICLONE:
      return rules_iclone;
    case HFC_STYLE_OPTITRACK:
      return rules_optitrack;
    case HFC_STYLE_MAKEHUMAN:
      return rules_makehuman;
    case HFC_STYLE_GAME_ENGINE:
      return rules_game_engine;
    default:
      return NULL;
  }
}

/* Matches name against pat; *side is 0 (no side placeholder), 1 left or 2 right. A '*' matches
 * any run of characters (the patterns have at most two). */
static int match(const char *pat, const char *name, int *side) {
  for (; *pat; pat++) {
    if (*pat == '*') {
      for (const char *q = name;; q++) {
        int s2 = *side;
        if (match(pat + 1, q, &s2)) {
          *side = s2;
          return 1;
        }
        if (!*q) return 0;
      }
    }
    int s = 0;
    size_t adv = 0;
    if (*pat == '$') {
      if (strncmp(name, "Left", 4) == 0)
        s = 1, adv = 4;
      else if (strncmp(name, "Right", 5) == 0)
        s = 2, adv = 5;
      else
        return 0;
    } else if (*pat == '#' || *pat == '~') {
      char l = *pat == '#' ? 'L' : 'l', r = *pat == '#' ? 'R' : 'r';
      if (*name == l)
        s = 1, adv = 1;
      else if (*name == r)
        s = 2, adv = 1;
      else
        return 0;
    } else {
      if (*name != *pat) return 0;
      name++;
      continue;
    }
    if (*side && *side != s) return 0;
    *side = s;
    name += adv;
  }
  return *name == '\0';
}

int hfc_retarget_canonical(int style, const char *name) {
  const name_rule *r = style_rules(style);
  if (!r) return -2;
  for (; r->pat; r++) {
    int side = 0;
    if (!match(r->pat, name, &side)) continue;
    if (r->canon < 0 || side != 2) return r->canon;
    return r->canon + HFC_CJ_SIDE;
  }
  return -2;
}

int hfc_retarget_detect_style(const char (*names)[HFC_CHARACTER_NAME_MAX], size_t n) {
  int best = HFC_STYLE_AUTO;
  size_t best_n = 0;
  for (int st = HFC_STYLE_MOTIONBUILDER; st <= HFC_STYLE_GAME_ENGINE; st++) {
    size_t known = 0;
    int hips = 0;
    for (size_t j = 0; j < n; j++) {
      int c = hfc_retarget_canonical(st, names[j]);
      known += c != -2;
      hips |= c == HFC_CJ_HIPS;
    }
    if (hips && known > best_n) best = st, best_n = known;
  }
  return 2 * best_n >= n ? best : HFC_STYLE_AUTO;
}

/* ---------------------------------------------------------------- small rotation maths */

static void m3_mul(const double *A, const double *B, double *C) {
  double T[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      T[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
  memcpy(C, T, sizeof T);
}
/* C = A^T B */
static void m3_tmul(const double *A, const double *B, double *C) {
  double T[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      T[3 * r + c] = A[r] * B[c] + A[3 + r] * B[3 + c] + A[6 + r] * B[6 + c];
  memcpy(C, T, sizeof T);
}
/* C = A B^T */
static void m3_mult(const double *A, const double *B, double *C) {
  double T[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      T[3 * r + c] =
          A[3 * r] * B[3 * c] + A[3 * r + 1] * B[3 * c + 1] + A[3 * r + 2] * B[3 * c + 2];
  memcpy(C, T, sizeof T);
}
static void m3_vec(const double *A, const double *v, double *o) {
  double t[3];
  for (int r = 0; r < 3; r++) t[r] = A[3 * r] * v[0] + A[3 * r + 1] * v[1] + A[3 * r + 2] * v[2];
  memcpy(o, t, sizeof t);
}
static void rot_of(const double *M16, double *R) {
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) R[3 * r + c] = M16[4 * r + c];
}
static void axis_angle(const double *a, double th, double *R) {
  double c = cos(th), s = sin(th), C = 1 - c, x = a[0], y = a[1], z = a[2];
  R[0] = c + x * x * C;
  R[1] = x * y * C - z * s;
  R[2] = x * z * C + y * s;
  R[3] = y * x * C + z * s;
  R[4] = c + y * y * C;
  R[5] = y * z * C - x * s;
  R[6] = z * x * C - y * s;
  R[7] = z * y * C + x * s;
  R[8] = c + z * z * C;
}
static double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void cross3(const double *a, const double *b, double *o) {
  double t[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  memcpy(o, t, sizeof t);
}
static int normalize3(double *v) {
  double n = sqrt(dot3(v, v));
  if (!(n > 1e-12)) return -1;
  v[0] /= n, v[1] /= n, v[2] /= n;
  return 0;
}

/* Rodrigues vector of R through the quaternion (Shepperd), robust at angles near pi. */
static void rot_log(const double *R, double *w) {
  double tr = R[0] + R[4] + R[8], q[4];
  if (tr > R[0] && tr > R[4] && tr > R[8]) {
    double s = 2 * sqrt(1 + tr);
    q[0] = s / 4, q[1] = (R[7] - R[5]) / s, q[2] = (R[2] - R[6]) / s, q[3] = (R[3] - R[1]) / s;
  } else if (R[0] >= R[4] && R[0] >= R[8]) {
    double s = 2 * sqrt(1 + R[0] - R[4] - R[8]);
    q[0] = (R[7] - R[5]) / s, q[1] = s / 4, q[2] = (R[1] + R[3]) / s, q[3] = (R[2] + R[6]) / s;
  } else if (R[4] >= R[8]) {
    double s = 2 * sqrt(1 + R[4] - R[0] - R[8]);
    q[0] = (R[2] - R[6]) / s, q[1] = (R[1] + R[3]) / s, q[2] = s / 4, q[3] = (R[5] + R[7]) / s;
  } else {
    double s = 2 * sqrt(1 + R[8] - R[0] - R[4]);
    q[0] = (R[3] - R[1]) / s, q[1] = (R[2] + R[6]) / s, q[2] = (R[5] + R[7]) / s, q[3] = s / 4;
  }
  if (q[0] < 0)
    for (int k = 0; k < 4; k++) q[k] = -q[k];
  double sn = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  double th = 2 * atan2(sn, q[0]);
  double f = sn > 1e-300 ? th / sn : 2.0; /* small angle: th/sin(th/2) -> 2 */
  w[0] = q[1] * f, w[1] = q[2] * f, w[2] = q[3] * f;
}

/* Rotation of angle |w| about w/|w|. */
static void rot_exp(const double *w, double *R) {
  double th = sqrt(dot3(w, w));
  if (th < 1e-300) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, I, sizeof I);
    return;
  }
  double a[3] = {w[0] / th, w[1] / th, w[2] / th};
  axis_angle(a, th, R);
}

/* Smallest rotation taking unit u onto unit v. */
static void rot_between(const double *u, const double *v, double *R) {
  double k[3], c = dot3(u, v);
  cross3(u, v, k);
  static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (c > 1 - 1e-15 && dot3(k, k) < 1e-30) {
    memcpy(R, I, sizeof I);
    return;
  }
  if (c < -1 + 1e-12) {
    double p[3] = {1, 0, 0};
    if (fabs(u[0]) > 0.9) p[0] = 0, p[1] = 1;
    cross3(u, p, k);
    normalize3(k);
    axis_angle(k, M_PI, R);
    return;
  }
  double K[9] = {0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0}, K2[9];
  m3_mul(K, K, K2);
  for (int i = 0; i < 9; i++) R[i] = I[i] + K[i] + K2[i] / (1 + c);
}

static double near_angle(double a, double ref) {
  return a + 2 * M_PI * round((ref - a) / (2 * M_PI));
}

/* Decomposes Q ~= Rot(a0, th0) Rot(a1, th1) ... for the joint's DOFs, nearest to prev. Qa gets
 * the rotation the angles actually give. */
static int decompose(const hfc_dof *dofs, int nd, const double *Q, const double *prev, double *th,
                     double *Qa, const char *joint) {
  static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (nd == 0) {
    memcpy(Qa, I, sizeof I);
    return HFC_OK;
  }
  if (nd == 1) {
    const double *a = dofs[0].axis;
    double v[3] = {Q[7] - Q[5], Q[2] - Q[6], Q[3] - Q[1]};
    double aQa = 0;
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) aQa += a[r] * Q[3 * r + c] * a[c];
    th[0] = near_angle(atan2(dot3(a, v), Q[0] + Q[4] + Q[8] - aQa), prev[0]);
    axis_angle(a, th[0], Qa);
    return HFC_OK;
  }
  if (nd > 3)
    return hfc_error_set(HFC_EUNSUPPORTED, "joint '%s': %d DOFs (at most 3 supported)", joint, nd);
  double ax[3][3];
  for (int i = 0; i < nd; i++) memcpy(ax[i], dofs[i].axis, sizeof ax[i]);
  for (int i = 0; i < nd; i++)
    for (int k = i + 1; k < nd; k++)
      if (fabs(dot3(ax[i], ax[k])) > 1e-6)
        return hfc_error_set(HFC_EUNSUPPORTED, "joint '%s': DOF axes %d and %d not orthogonal",
                             joint, i, k);
  double sign2 = 1;
  if (nd == 2) {
    cross3(ax[0], ax[1], ax[2]);
  } else {
    double e[3];
    cross3(ax[0], ax[1], e);
    if (dot3(e, ax[2]) < 0) {
      sign2 = -1;
      memcpy(ax[2], e, sizeof e);
    }
  }
  /* In the basis M = [a0 a1 a2]: Q' = M^T Q M = Rx(a) Ry(b) Rz(c). */
  double M[9], Qp[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) M[3 * r + c] = ax[c][r];
  m3_tmul(M, Q, Qp);
  m3_mul(Qp, M, Qp);
  double p0 = prev[0], p1 = prev[1], p2 = nd == 3 ? sign2 * prev[2] : 0;
  double a, b, c;
  double sb = Qp[2];
  if (fabs(sb) > 1 - 1e-12) {
    /* Gimbal lock: only a + c (or c - a) is defined; keep a at the previous frame's value. */
    b = sb > 0 ? M_PI / 2 : -M_PI / 2;
    a = p0;
    double s = atan2(Qp[3], Qp[4]);
    c = sb > 0 ? s - a : s + a;
    b = near_angle(b, p1);
    c = near_angle(c, p2);
  } else {
    double a1 = atan2(-Qp[5], Qp[8]), c1 = atan2(-Qp[1], Qp[0]);
    double b1 = atan2(sb, sqrt(Qp[0] * Qp[0] + Qp[1] * Qp[1]));
    double A1[3] = {near_angle(a1, p0), near_angle(b1, p1), near_angle(c1, p2)};
    double A2[3] = {near_angle(a1 + M_PI, p0), near_angle(M_PI - b1, p1),
                    near_angle(c1 + M_PI, p2)};
    double d1 =
        (A1[0] - p0) * (A1[0] - p0) + (A1[1] - p1) * (A1[1] - p1) + (A1[2] - p2) * (A1[2] - p2);
    double d2 =
        (A2[0] - p0) * (A2[0] - p0) + (A2[1] - p1) * (A2[1] - p1) + (A2[2] - p2) * (A2[2] - p2);
    /* With 2 DOFs the third angle is dropped, so only the branch with the smaller third angle
     * keeps the two that remain meaningful. */
    if (nd == 2) {
      d1 = fabs(c1);
      d2 = fabs(near_angle(c1 + M_PI, 0));
    }
    const double *S = d2 < d1 ? A2 : A1;
    a = S[0], b = S[1], c = S[2];
  }
  th[0] = a;
  th[1] = b;
  if (nd == 3) th[2] = sign2 * c;
  double R[9];
  axis_angle(dofs[0].axis, th[0], Qa);
  for (int i = 1; i < nd; i++) {
    axis_angle(dofs[i].axis, th[i], R);
    m3_mul(Qa, R, Qa);
  }
  return HFC_OK;
}

/* ---------------------------------------------------------------- mapping */

static int resolve_styles(const hfc_bvh *src, const hfc_skeleton *dst, const hfc_retarget_opts *o,
                          const char *label, int *ss, int *ts) {
  *ss = o->source_style;
  *ts = o->target_style;
  if (*ss == HFC_STYLE_SAME_NAMES || *ts == HFC_STYLE_SAME_NAMES) {
    *ss = *ts = HFC_STYLE_SAME_NAMES;
    return HFC_OK;
  }
  if (*ss == HFC_STYLE_AUTO) *ss = hfc_retarget_detect_style(src->names, src->n_joints);
  if (*ss == HFC_STYLE_AUTO)
    return hfc_error_set(HFC_EUNSUPPORTED, "%s: joint names of no known style (root '%s')", label,
                         src->n_joints ? src->names[0] : "");
  if (*ts == HFC_STYLE_AUTO) *ts = hfc_retarget_detect_style(dst->names, dst->n_joints);
  if (*ts == HFC_STYLE_AUTO)
    return hfc_error_set(HFC_EUNSUPPORTED, "%s: target skeleton joint names of no known style",
                         label);
  if (*ss < 0 || *ss >= HFC_STYLE_COUNT || *ts < 0 || *ts >= HFC_STYLE_COUNT)
    return hfc_error_set(HFC_EINVAL, "%s: bad naming style", label);
  return HFC_OK;
}

static const hfc_retarget_opts default_opts;

static int map_joints(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                      const hfc_retarget_opts *o, int ss, int ts, int32_t *src_of_dst,
                      int32_t *canon_of_dst) {
  int32_t by_canon[HFC_CJ_COUNT];
  for (int c = 0; c < HFC_CJ_COUNT; c++) by_canon[c] = -1;
  for (size_t j = 0; j < dst->n_joints; j++) src_of_dst[j] = -1, canon_of_dst[j] = -1;
  if (ss == HFC_STYLE_SAME_NAMES) {
    for (size_t j = 0; j < dst->n_joints; j++) {
      src_of_dst[j] = hfc_bvh_find(src, dst->names[j]);
      canon_of_dst[j] = -1;
    }
    if (o->strict)
      for (size_t s = 0; s < src->n_joints; s++)
        if (hfc_skeleton_find(dst, src->names[s]) < 0)
          return hfc_error_set(HFC_EFORMAT, "%s: joint '%s' is not in the target skeleton", label,
                               src->names[s]);
    return HFC_OK;
  }
  for (size_t s = 0; s < src->n_joints; s++) {
    int c = hfc_retarget_canonical(ss, src->names[s]);
    if (c == -2) {
      if (o->strict)
        return hfc_error_set(HFC_EFORMAT, "%s: joint '%s' cannot be mapped (%s naming)", label,
                             src->names[s], hfc_retarget_style_name(ss));
      continue;
    }
    if (c < 0) continue;
    if (by_canon[c] >= 0)
      return hfc_error_set(HFC_EFORMAT, "%s: joints '%s' and '%s' both map to '%s'", label,
                           src->names[by_canon[c]], src->names[s], hfc_retarget_canonical_name(c));
    by_canon[c] = (int32_t)s;
  }
  for (size_t j = 0; j < dst->n_joints; j++) {
    int c = hfc_retarget_canonical(ts, dst->names[j]);
    if (c < 0) continue;
    canon_of_dst[j] = c;
    src_of_dst[j] = by_canon[c];
  }
  return HFC_OK;
}

int hfc_retarget_map(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                     const hfc_retarget_opts *opts, int32_t *src_of_dst) {
  const hfc_retarget_opts *o = opts ? opts : &default_opts;
  int ss, ts, rc;
  HFC_FORWARD_IF_ERROR(resolve_styles(src, dst, o, label, &ss, &ts));
  int32_t *canon;
  HFC_NEW_ARRAY(canon, dst->n_joints);
  if (!canon) return HFC_ENOMEM;
  rc = map_joints(src, label, dst, o, ss, ts, src_of_dst, canon);
  free(canon);
  return rc;
}

void hfc_motion_free(hfc_motion *m) {
  if (!m) return;
  free(m->theta);
  free(m->alpha);
  free(m->t);
  free(m);
}

/* ---------------------------------------------------------------- retargeting */

/* Everything fixed over the clip. */
typedef struct plan {
  const hfc_bvh *src;
  const hfc_skeleton *dst;
  int32_t *src_of_dst, *canon_of_dst;
  double *B;    /* [16 nd] target rest world */
  double *Wref; /* [16 ns] source world at the reference pose */
  double *A;    /* [9 nd] rest alignment */
  double C[9];  /* source world -> target world */
  double scale;
  int32_t src_hips, dst_hips;
  /* The translation anchor: the midpoint of joints anchor[0], anchor[1] (the two thighs, or the
   * hips twice), on the source (s_) and the target (d_). */
  int32_t s_anchor[2], d_anchor[2];
  double origin[3]; /* source anchor position the translation is measured from */
  hfc_fk *fk;       /* the target's FK, for the anchor position once the rotations are known */
} plan;

static void plan_free(plan *p) {
  hfc_fk_free(p->fk);
  free(p->src_of_dst);
  free(p->canon_of_dst);
  free(p->B);
  free(p->Wref);
  free(p->A);
}

static const double *pos16(const double *M, size_t j, double *o) {
  o[0] = M[16 * j + 3], o[1] = M[16 * j + 7], o[2] = M[16 * j + 11];
  return o;
}

/* First joint (in fallbacks order) present in by (index per canonical id), or -1. */
static int32_t first_of(const int32_t *by, const int *cands, int n) {
  for (int i = 0; i < n; i++)
    if (by[cands[i]] >= 0) return by[cands[i]];
  return -1;
}

/* Orthonormal basis [left up fwd] (columns) from a pose's joint positions. */
static int body_basis(const double *W, const int32_t *by, double *Bas) {
  static const int up_c[] = {HFC_CJ_HEAD, HFC_CJ_NECK1, HFC_CJ_NECK, HFC_CJ_SPINE3};
  static const int l_c[] = {HFC_CJ_L_THIGH, HFC_CJ_L_HIPJOINT, HFC_CJ_L_ARM, HFC_CJ_L_CLAVICLE};
  int32_t h = by[HFC_CJ_HIPS], u = first_of(by, up_c, 4);
  int32_t l = -1, r = -1;
  for (int i = 0; i < 4 && l < 0; i++)
    if (by[l_c[i]] >= 0 && by[l_c[i] + HFC_CJ_SIDE] >= 0)
      l = by[l_c[i]], r = by[l_c[i] + HFC_CJ_SIDE];
  if (h < 0 || u < 0 || l < 0) return -1;
  double ph[3], pu[3], pl[3], pr[3], up[3], left[3], fwd[3];
  pos16(W, (size_t)h, ph), pos16(W, (size_t)u, pu), pos16(W, (size_t)l, pl),
      pos16(W, (size_t)r, pr);
  for (int k = 0; k < 3; k++) up[k] = pu[k] - ph[k], left[k] = pl[k] - pr[k];
  if (normalize3(up) < 0) return -1;
  double d = dot3(left, up);
  for (int k = 0; k < 3; k++) left[k] -= d * up[k];
  if (normalize3(left) < 0) return -1;
  cross3(left, up, fwd);
  for (int r2 = 0; r2 < 3; r2++)
    Bas[3 * r2] = left[r2], Bas[3 * r2 + 1] = up[r2], Bas[3 * r2 + 2] = fwd[r2];
  return 0;
}

/* Height of the hips over the mean of the two feet along up (column 1 of Bas), or the hips-to-
 * head distance when a foot is missing. */
static double hip_height(const double *W, const int32_t *by, const double *Bas) {
  double ph[3], pa[3], pb[3], up[3] = {Bas[1], Bas[4], Bas[7]};
  pos16(W, (size_t)by[HFC_CJ_HIPS], ph);
  if (by[HFC_CJ_L_FOOT] >= 0 && by[HFC_CJ_L_FOOT + HFC_CJ_SIDE] >= 0) {
    pos16(W, (size_t)by[HFC_CJ_L_FOOT], pa);
    pos16(W, (size_t)by[HFC_CJ_L_FOOT + HFC_CJ_SIDE], pb);
    double v[3] = {ph[0] - 0.5 * (pa[0] + pb[0]), ph[1] - 0.5 * (pa[1] + pb[1]),
                   ph[2] - 0.5 * (pa[2] + pb[2])};
    return dot3(v, up);
  }
  static const int up_c[] = {HFC_CJ_HEAD, HFC_CJ_NECK1, HFC_CJ_NECK, HFC_CJ_SPINE3};
  pos16(W, (size_t)first_of(by, up_c, 4), pa);
  double v[3] = {pa[0] - ph[0], pa[1] - ph[1], pa[2] - ph[2]};
  return sqrt(dot3(v, v));
}

static void anchor_pos(const double *W, const int32_t *a, double *o) {
  double p0[3], p1[3];
  pos16(W, (size_t)a[0], p0), pos16(W, (size_t)a[1], p1);
  for (int k = 0; k < 3; k++) o[k] = 0.5 * (p0[k] + p1[k]);
}

static int is_descendant(const int32_t *parents, int32_t k, int32_t j) {
  while (k >= 0 && k != j) k = parents[k];
  return k == j;
}

static int plan_build(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                      const hfc_retarget_opts *o, plan *p, int *ss_out, int *ts_out) {
  size_t nd = dst->n_joints, ns = src->n_joints;
  int ss, ts;
  memset(p, 0, sizeof *p);
  p->src = src;
  p->dst = dst;
  HFC_FORWARD_IF_ERROR(resolve_styles(src, dst, o, label, &ss, &ts));
  *ss_out = ss, *ts_out = ts;
  if (o->rest_from_frame && o->rest_frame >= src->n_frames)
    return hfc_error_set(HFC_ERANGE, "%s: reference frame %zu of %zu", label, o->rest_frame,
                         src->n_frames);
  if (!o->origin_zero_pose && o->origin_frame >= src->n_frames && src->n_frames)
    return hfc_error_set(HFC_ERANGE, "%s: origin frame %zu of %zu", label, o->origin_frame,
                         src->n_frames);
  if (!(o->scale >= 0) || !isfinite(o->scale))
    return hfc_error_set(HFC_EINVAL, "%s: scale %g must be positive", label, o->scale);
  HFC_NEW_ARRAY(p->src_of_dst, nd);
  HFC_NEW_ARRAY(p->canon_of_dst, nd);
  HFC_NEW_ARRAY(p->B, 16 * nd);
  HFC_NEW_ARRAY(p->Wref, 16 * ns);
  HFC_NEW_ARRAY(p->A, 9 * nd);
  if (!p->src_of_dst || !p->canon_of_dst || !p->B || !p->Wref || !p->A) return HFC_ENOMEM;
  HFC_FORWARD_IF_ERROR(map_joints(src, label, dst, o, ss, ts, p->src_of_dst, p->canon_of_dst));
  HFC_FORWARD_IF_ERROR(hfc_fk_create(dst, &p->fk));
  hfc_skeleton_rest_world(dst, p->B);
  /* The iClone CC_Base zero pose is not a pose at all (bone-local axes: legs point up); its
   * clips start with a T-pose frame, which is the reference unless one is chosen. */
  size_t ref = o->rest_from_frame ? o->rest_frame : HFC_BVH_ZERO_POSE;
  if (!o->rest_from_frame && ss == HFC_STYLE_ICLONE && src->n_frames) ref = 0;
  hfc_bvh_world(src, ref, p->Wref);
  for (size_t j = 0; j < nd; j++) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(p->A + 9 * j, I, sizeof I);
  }

  int32_t sby[HFC_CJ_COUNT], dby[HFC_CJ_COUNT];
  for (int c = 0; c < HFC_CJ_COUNT; c++) sby[c] = dby[c] = -1;
  size_t n_mapped = 0;
  for (size_t j = 0; j < nd; j++) {
    if (p->src_of_dst[j] < 0) continue;
    n_mapped++;
    if (p->canon_of_dst[j] >= 0) {
      sby[p->canon_of_dst[j]] = p->src_of_dst[j];
      dby[p->canon_of_dst[j]] = (int32_t)j;
    }
  }
  if (n_mapped == 0)
    return hfc_error_set(HFC_EMISMATCH, "%s: no joint maps onto the target skeleton", label);

  if (ss == HFC_STYLE_SAME_NAMES) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(p->C, I, sizeof I);
    p->scale = o->scale > 0 ? o->scale : 1.0;
    p->dst_hips = -1;
    for (size_t j = 0; j < nd && p->dst_hips < 0; j++)
      if (p->src_of_dst[j] >= 0) p->dst_hips = (int32_t)j;
    p->src_hips = p->src_of_dst[p->dst_hips];
    p->s_anchor[0] = p->s_anchor[1] = p->src_hips;
    p->d_anchor[0] = p->d_anchor[1] = p->dst_hips;
  } else {
    if (sby[HFC_CJ_HIPS] < 0)
      return hfc_error_set(HFC_EMISMATCH, "%s: no hips joint maps onto the target", label);
    p->src_hips = sby[HFC_CJ_HIPS];
    p->dst_hips = dby[HFC_CJ_HIPS];
    /* Hip joints rather than the hips joint: a rig's hips joint may sit well off the pelvis
     * centre (MakeHuman's root is 0.9 dm behind the hip joints), and a pelvis twist about it
     * would slide the legs. */
    int thighs = sby[HFC_CJ_L_THIGH] >= 0 && sby[HFC_CJ_L_THIGH + HFC_CJ_SIDE] >= 0 &&
                 dby[HFC_CJ_L_THIGH] >= 0 && dby[HFC_CJ_L_THIGH + HFC_CJ_SIDE] >= 0;
    p->s_anchor[0] = thighs ? sby[HFC_CJ_L_THIGH] : p->src_hips;
    p->s_anchor[1] = thighs ? sby[HFC_CJ_L_THIGH + HFC_CJ_SIDE] : p->src_hips;
    p->d_anchor[0] = thighs ? dby[HFC_CJ_L_THIGH] : p->dst_hips;
    p->d_anchor[1] = thighs ? dby[HFC_CJ_L_THIGH + HFC_CJ_SIDE] : p->dst_hips;
    double Bs[9], Bt[9];
    if (body_basis(p->Wref, sby, Bs) < 0 || body_basis(p->B, dby, Bt) < 0)
      return hfc_error_set(HFC_EMISMATCH,
                           "%s: hips, head (or neck) and both thighs are needed on both skeletons "
                           "to align their axes",
                           label);
    m3_mult(Bt, Bs, p->C);
    double hs = hip_height(p->Wref, sby, Bs), ht = hip_height(p->B, dby, Bt);
    if (o->scale > 0) {
      p->scale = o->scale;
    } else {
      if (!(hs > 1e-9) || !(ht > 1e-9))
        return hfc_error_set(HFC_EMISMATCH,
                             "%s: hip height %g (source) / %g (target) unusable: the reference "
                             "pose is not standing (choose a reference frame)",
                             label, hs, ht);
      p->scale = ht / hs;
    }
    /* Rest alignment A_j: target bone j -> its chosen child, onto the source bone's direction. */
    for (size_t j = 0; !o->no_rest_alignment && j < nd; j++) {
      int cj = p->canon_of_dst[j];
      if (cj < 0 || p->src_of_dst[j] < 0 || cj == HFC_CJ_HIPS) continue;
      int32_t best = -1;
      for (size_t k = j + 1; k < nd; k++) {
        int ck = p->canon_of_dst[k];
        if (ck < 0 || p->src_of_dst[k] < 0 || !is_descendant(dst->parents, (int32_t)k, (int32_t)j))
          continue;
        int32_t a = dst->parents[k]; /* nearest mapped ancestor of k must be j */
        while (a != (int32_t)j && p->src_of_dst[a] < 0) a = dst->parents[a];
        if (a != (int32_t)j) continue;
        if (!is_descendant(src->parents, p->src_of_dst[k], p->src_of_dst[j])) continue;
        if (best < 0 || ck < p->canon_of_dst[best]) best = (int32_t)k;
      }
      if (best < 0) continue;
      double a0[3], a1[3], b0[3], b1[3], dt[3], ds[3];
      pos16(p->B, j, a0), pos16(p->B, (size_t)best, a1);
      pos16(p->Wref, (size_t)p->src_of_dst[j], b0), pos16(p->Wref, (size_t)p->src_of_dst[best], b1);
      for (int k = 0; k < 3; k++) dt[k] = a1[k] - a0[k], ds[k] = b1[k] - b0[k];
      m3_vec(p->C, ds, ds);
      if (normalize3(dt) < 0 || normalize3(ds) < 0) continue;
      rot_between(dt, ds, p->A + 9 * j);
    }
  }
  double *W0 = hfc_malloc_array(16 * ns, sizeof *W0);
  if (!W0) return HFC_ENOMEM;
  int zero = o->origin_zero_pose || src->n_frames == 0;
  hfc_bvh_world(src, zero ? HFC_BVH_ZERO_POSE : o->origin_frame, W0);
  anchor_pos(W0, p->s_anchor, p->origin);
  free(W0);
  return HFC_OK;
}

/* One frame: W [16 ns] source world at the frame; prev/theta [n_dofs]; alpha, t [3];
 * Gr [9 nd] scratch (world rotations reached so far). */
static int retarget_frame(const plan *p, const double *W, const double *prev_theta,
                          const double *prev_alpha, double *theta, double *alpha, double *t,
                          double *Gr) {
  const hfc_skeleton *d = p->dst;
  size_t nd = d->n_joints;
  for (size_t j = 0; j < nd; j++) {
    int32_t s = p->src_of_dst[j];
    const double *rl = d->rest_local + 16 * j;
    double D[9], Rl[9], Br[9];
    rot_of(rl, Rl);
    rot_of(p->B + 16 * j, Br);
    int32_t sj = s >= 0 ? s : (j == 0 ? p->src_hips : -1);
    if (sj >= 0) {
      double Ws[9], Wr[9], dR[9];
      rot_of(W + 16 * (size_t)sj, Ws);
      rot_of(p->Wref + 16 * (size_t)sj, Wr);
      m3_mult(Ws, Wr, dR);  /* W_s(f) W_s(ref)^T */
      m3_mul(p->C, dR, dR); /* C dR C^T */
      m3_mult(dR, p->C, dR);
      m3_mul(dR, p->A + 9 * j, D);
      m3_mul(D, Br, D);
    }
    uint32_t d0 = d->dof_offsets[j], n = d->dof_offsets[j + 1] - d0;
    if (j == 0) {
      /* G_0 = R(alpha) rest_local_0 with the root's own DOFs at 0. */
      double Ra[9], w[3];
      if (sj >= 0)
        m3_mult(D, Rl, Ra);
      else
        memcpy(Ra, (double[9]){1, 0, 0, 0, 1, 0, 0, 0, 1}, sizeof Ra);
      rot_log(Ra, w);
      /* The same rotation is also (th - 2 pi) about the same axis. Take it when it is nearer
       * the previous frame's alpha, so that a turn through pi does not flip alpha's sign; but
       * wrap back to the principal value before |alpha| nears 2 pi, where the Rodrigues vector
       * is singular (a small rotation change swings it far): |alpha| stays below 3 pi / 2, and a
       * spin (pirouette) wraps by 2 pi once per turn. */
      double th = sqrt(dot3(w, w));
      if (th > 1e-9) {
        double f = (th - 2 * M_PI) / th, w2[3] = {w[0] * f, w[1] * f, w[2] * f};
        double e1 = 0, e2 = 0;
        for (int k = 0; k < 3; k++)
          e1 += (w[k] - prev_alpha[k]) * (w[k] - prev_alpha[k]),
              e2 += (w2[k] - prev_alpha[k]) * (w2[k] - prev_alpha[k]);
        if (e2 < e1 && th > M_PI / 2) memcpy(w, w2, sizeof w); /* |w2| = 2 pi - th */
      }
      memcpy(alpha, w, sizeof w);
      rot_exp(alpha, Ra);
      for (uint32_t k = 0; k < n; k++) theta[d0 + k] = 0;
      m3_mul(Ra, Rl, Gr);
      continue;
    }
    const double *Gp = Gr + 9 * (size_t)d->parents[j];
    double Q[9], Qa[9];
    if (sj >= 0) {
      m3_tmul(Gp, D, Q); /* local = Gp^T D; Q = Rl^T local */
      m3_tmul(Rl, Q, Q);
    } else {
      memcpy(Q, (double[9]){1, 0, 0, 0, 1, 0, 0, 0, 1}, sizeof Q);
    }
    HFC_FORWARD_IF_ERROR(
        decompose(d->dofs + d0, (int)n, Q, prev_theta + d0, theta + d0, Qa, d->names[j]));
    double *G = Gr + 9 * j;
    m3_mul(Gp, Rl, G);
    m3_mul(G, Qa, G);
  }
  /* t puts the target anchor at its rest position + s C (source anchor(f) - origin). */
  double ps[3], v[3], rest[3];
  anchor_pos(W, p->s_anchor, ps);
  anchor_pos(p->B, p->d_anchor, rest);
  for (int k = 0; k < 3; k++) v[k] = p->scale * (ps[k] - p->origin[k]);
  m3_vec(p->C, v, v);
  /* Where the anchor is with t = 0 (the library FK); t moves it rigidly. */
  double q[3];
  hfc_fk_eval(p->fk, theta, alpha, NULL);
  anchor_pos(hfc_fk_global(p->fk), p->d_anchor, q);
  for (int k = 0; k < 3; k++) t[k] = rest[k] + v[k] - q[k];
  return HFC_OK;
}

int hfc_retarget_bvh(const hfc_bvh *src, const char *label, const hfc_skeleton *dst,
                     const hfc_retarget_opts *opts, hfc_motion **out) {
  const hfc_retarget_opts *o = opts ? opts : &default_opts;
  *out = NULL;
  plan p;
  hfc_motion *m = NULL;
  double *W = NULL, *Gr = NULL, *zero = NULL;
  int ss, ts, rc;
  memset(&p, 0, sizeof p);
  HFC_CHECK_GOTO(rc, hfc_skeleton_validate(dst, label), out);
  HFC_CHECK_GOTO(rc, plan_build(src, label, dst, o, &p, &ss, &ts), out);
  m = hfc_calloc_array(1, sizeof *m);
  if (!m) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  m->n_frames = src->n_frames;
  m->n_dofs = dst->n_dofs;
  m->frame_time = src->frame_time;
  m->source_style = ss;
  m->target_style = ts;
  m->scale = p.scale;
  memcpy(m->world_rotation, p.C, sizeof p.C);
  for (size_t j = 0; j < dst->n_joints; j++) m->n_mapped += p.src_of_dst[j] >= 0;
  HFC_NEW_ZEROED(m->theta, src->n_frames * dst->n_dofs);
  HFC_NEW_ZEROED(m->alpha, 3 * src->n_frames);
  HFC_NEW_ZEROED(m->t, 3 * src->n_frames);
  HFC_NEW_ARRAY(W, 16 * src->n_joints);
  HFC_NEW_ARRAY(Gr, 9 * dst->n_joints);
  HFC_NEW_ZEROED(zero, dst->n_dofs + 3);
  if (!m->theta || !m->alpha || !m->t || !W || !Gr || !zero)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  for (size_t f = 0; f < src->n_frames; f++) {
    hfc_bvh_world(src, f, W);
    const double *pt = f ? m->theta + (f - 1) * dst->n_dofs : zero;
    const double *pa = f ? m->alpha + 3 * (f - 1) : zero;
    HFC_CHECK_GOTO(rc,
                   retarget_frame(&p, W, pt, pa, m->theta + f * dst->n_dofs, m->alpha + 3 * f,
                                  m->t + 3 * f, Gr),
                   out);
  }
  *out = m;
  m = NULL;
out:
  plan_free(&p);
  hfc_motion_free(m);
  free(W);
  free(Gr);
  free(zero);
  return rc;
}

int hfc_retarget_apply_hand_pose(const hfc_bvh *pose, size_t pose_frame, const char *label,
                                 const hfc_skeleton *dst, const hfc_retarget_opts *opts,
                                 double weight, int hands, double *theta) {
  const hfc_retarget_opts *o = opts ? opts : &default_opts;
  plan p;
  double *W = NULL, *Gr = NULL, *th = NULL, *prev = NULL;
  double alpha[3], t[3], zero3[3] = {0, 0, 0};
  int ss, ts, rc;
  memset(&p, 0, sizeof p);
  if (!(weight >= 0 && weight <= 1))
    return hfc_error_set(HFC_EINVAL, "%s: hand pose weight %g not in [0, 1]", label, weight);
  if (pose_frame >= pose->n_frames)
    return hfc_error_set(HFC_ERANGE, "%s: pose frame %zu of %zu", label, pose_frame,
                         pose->n_frames);
  HFC_CHECK_GOTO(rc, plan_build(pose, label, dst, o, &p, &ss, &ts), out);
  HFC_NEW_ARRAY(W, 16 * pose->n_joints);
  HFC_NEW_ARRAY(Gr, 9 * dst->n_joints);
  HFC_NEW_ZEROED(th, dst->n_dofs + 1);
  HFC_NEW_ARRAY(prev, dst->n_dofs + 1);
  if (!W || !Gr || !th || !prev) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  /* The current angles seed the branch choice, so the blend is between nearby values. */
  memcpy(prev, theta, dst->n_dofs * sizeof *prev);
  hfc_bvh_world(pose, pose_frame, W);
  HFC_CHECK_GOTO(rc, retarget_frame(&p, W, prev, zero3, th, alpha, t, Gr), out);
  size_t n_fingers = 0;
  for (size_t j = 0; j < dst->n_joints; j++) {
    int c = p.canon_of_dst[j];
    if (c < 0 || !HFC_CJ_IS_FINGER(c) || p.src_of_dst[j] < 0) continue;
    int right = c >= HFC_CJ_R_CLAVICLE;
    if (!(hands & (right ? 2 : 1))) continue;
    n_fingers++;
    for (uint32_t d = dst->dof_offsets[j]; d < dst->dof_offsets[j + 1]; d++)
      theta[d] = (1 - weight) * theta[d] + weight * th[d];
  }
  if (n_fingers == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EMISMATCH, "%s: no finger joint maps onto the target skeleton",
                  label);
  rc = HFC_OK;
out:
  plan_free(&p);
  free(W);
  free(Gr);
  free(th);
  free(prev);
  return rc;
}
