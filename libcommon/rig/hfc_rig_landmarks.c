/* The 27 tracking landmarks (table and rules in hfc_rig_landmarks.h). */
#include "rig/hfc_rig_landmarks.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

enum { L_NOSE = 0, L_NECK = 1, L_MIDHIP = 8, L_RHIP = 9, L_RANKLE = 11, L_LHIP = 12, L_LANKLE = 14 };
enum { L_LBIGTOE = 15, L_LSMALLTOE, L_LHEEL, L_RBIGTOE, L_RSMALLTOE, L_RHEEL };
enum { L_REYE = 21, L_LEYE, L_REAR, L_LEAR, L_RMOUTH, L_LMOUTH };

static const hfc_rig_landmark_info TABLE[HFC_RIG_N_LANDMARKS] = {
    {"nose", 0, 30, 0},        {"neck", 1, -1, 1},        {"rshoulder", 2, -1, 2},
    {"relbow", 3, -1, 3},      {"rwrist", 4, -1, 4},      {"lshoulder", 5, -1, 5},
    {"lelbow", 6, -1, 6},      {"lwrist", 7, -1, 7},      {"midhip", 8, -1, 8},
    {"rhip", 9, -1, 9},        {"rknee", 10, -1, 10},     {"rankle", 11, -1, 11},
    {"lhip", 12, -1, 12},      {"lknee", 13, -1, 13},     {"lankle", 14, -1, 14},
    {"lbigtoe", 19, -1, 19},   {"lsmalltoe", 20, -1, 20}, {"lheel", 21, -1, 21},
    {"rbigtoe", 22, -1, 22},   {"rsmalltoe", 23, -1, 23}, {"rheel", 24, -1, 24},
    {"reye", 15, 68, 15},      {"leye", 16, 69, 16},      {"rear", 17, -1, 17},
    {"lear", 18, -1, 18},      {"rmouth", -1, 48, 115},   {"lmouth", -1, 54, 121},
};

/* Candidate joint names per joint-origin landmark (MakeHuman default, cmu_mb / Mixamo-like,
 * generic); index 0 is the head joint (the nose and the face points hang on it). NULL ends. */
#define MAXC 10
static const char *const CANDIDATES[HFC_RIG_N_LANDMARKS][MAXC] = {
    [L_NOSE] = {"head", "Head", "head01", "HEAD", "mixamorig:Head", NULL},
    [L_NECK] = {"neck01", "Neck", "neck", "Neck1", "mixamorig:Neck", NULL},
    [2] = {"upperarm01.R", "RightArm", "upperarm.R", "upper_arm.R", "shoulder.R", "r_shoulder",
           "RShoulder", "right_shoulder", "mixamorig:RightArm", NULL},
    [3] = {"lowerarm01.R", "RightForeArm", "lowerarm.R", "forearm.R", "elbow.R", "r_elbow",
           "RElbow", "right_elbow", "mixamorig:RightForeArm", NULL},
    [4] = {"wrist.R", "RightHand", "hand.R", "r_wrist", "RWrist", "right_wrist",
           "mixamorig:RightHand", NULL},
    [5] = {"upperarm01.L", "LeftArm", "upperarm.L", "upper_arm.L", "shoulder.L", "l_shoulder",
           "LShoulder", "left_shoulder", "mixamorig:LeftArm", NULL},
    [6] = {"lowerarm01.L", "LeftForeArm", "lowerarm.L", "forearm.L", "elbow.L", "l_elbow",
           "LElbow", "left_elbow", "mixamorig:LeftForeArm", NULL},
    [7] = {"wrist.L", "LeftHand", "hand.L", "l_wrist", "LWrist", "left_wrist",
           "mixamorig:LeftHand", NULL},
    [L_RHIP] = {"upperleg01.R", "RightUpLeg", "thigh.R", "upperleg.R", "r_hip", "RHip",
                "right_hip", "mixamorig:RightUpLeg", NULL},
    [10] = {"lowerleg01.R", "RightLeg", "shin.R", "lowerleg.R", "calf.R", "r_knee", "RKnee",
            "right_knee", "mixamorig:RightLeg", NULL},
    [L_RANKLE] = {"foot.R", "RightFoot", "ankle.R", "r_ankle", "RAnkle", "right_ankle",
                  "mixamorig:RightFoot", NULL},
    [L_LHIP] = {"upperleg01.L", "LeftUpLeg", "thigh.L", "upperleg.L", "l_hip", "LHip", "left_hip",
                "mixamorig:LeftUpLeg", NULL},
    [13] = {"lowerleg01.L", "LeftLeg", "shin.L", "lowerleg.L", "calf.L", "l_knee", "LKnee",
            "left_knee", "mixamorig:LeftLeg", NULL},
    [L_LANKLE] = {"foot.L", "LeftFoot", "ankle.L", "l_ankle", "LAnkle", "left_ankle",
                  "mixamorig:LeftFoot", NULL},
};

const hfc_rig_landmark_info *hfc_rig_landmark_info_get(int idx) {
  if (idx < 0 || idx >= HFC_RIG_N_LANDMARKS) return NULL;
  return &TABLE[idx];
}

/* Joint for landmark l: the caller's name, else the first candidate the skeleton has. */
static int find_joint(const hfc_skeleton *s, const hfc_rig_landmark_opts *o, int l,
                      const char *label, int32_t *out) {
  if (o && o->joint_names && o->joint_names[l]) {
    *out = hfc_skeleton_find(s, o->joint_names[l]);
    HFC_RETURN_ERROR_IF(*out < 0, HFC_EINVAL, "%s: landmark '%s': no joint '%s'", label,
                        TABLE[l].name, o->joint_names[l]);
    return 0;
  }
  char tried[512] = "";
  for (int k = 0; k < MAXC && CANDIDATES[l][k]; k++) {
    int32_t j = hfc_skeleton_find(s, CANDIDATES[l][k]);
    if (j >= 0) {
      *out = j;
      return 0;
    }
    size_t n = strlen(tried);
    snprintf(tried + n, sizeof tried - n, "%s%s", k ? ", " : "", CANDIDATES[l][k]);
  }
  return hfc_error_set(HFC_EINVAL, "%s: no joint for landmark '%s' (tried %s)", label,
                       TABLE[l].name, tried);
}

static int descends(const hfc_skeleton *s, int32_t j, int32_t anc) {
  for (; j >= 0; j = s->parents[j])
    if (j == anc) return 1;
  return 0;
}

/* Dominant skin joint of vertex v, or -1 when unskinned. */
static int32_t dominant(const hfc_character *c, size_t v) {
  if (!c->skin_joints || c->n_influences == 0) return -1;
  int32_t best = -1;
  float bw = 0;
  for (size_t k = 0; k < c->n_influences; k++) {
    int32_t j = c->skin_joints[v * c->n_influences + k];
    float w = c->skin_weights[v * c->n_influences + k];
    if (j >= 0 && w > bw) {
      bw = w;
      best = j;
    }
  }
  return best;
}

/* offset = B^-1 p for an affine B (row-major 4x4). */
static void inverse_apply(const double *B, const double p[3], double off[3]) {
  double a = B[0], b = B[1], c = B[2], d = B[4], e = B[5], f = B[6], g = B[8], h = B[9], i = B[10];
  double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  double inv[9] = {(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det,
                   (f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det,
                   (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det};
  double q[3] = {p[0] - B[3], p[1] - B[7], p[2] - B[11]};
  for (int r = 0; r < 3; r++) off[r] = inv[3 * r] * q[0] + inv[3 * r + 1] * q[1] + inv[3 * r + 2] * q[2];
}

static void pos_of(const float *P, size_t v, double out[3]) {
  out[0] = P[3 * v];
  out[1] = P[3 * v + 1];
  out[2] = P[3 * v + 2];
}

/* The vertex of mask maximising z among those within radius (in x-y) of (x, y); -1 if none. */
static long frontmost_near(const hfc_mesh *m, const uint8_t *mask, double x, double y,
                           double radius) {
  long best = -1;
  double bz = -INFINITY;
  for (size_t v = 0; v < m->n_vertices; v++) {
    if (!mask[v]) continue;
    double dx = m->positions[3 * v] - x, dy = m->positions[3 * v + 1] - y;
    if (dx * dx + dy * dy > radius * radius) continue;
    if (m->positions[3 * v + 2] > bz) {
      bz = m->positions[3 * v + 2];
      best = (long)v;
    }
  }
  return best;
}

int hfc_rig_landmarks_attach(hfc_character *c, const hfc_rig_landmark_opts *opts,
                             const char *label) {
  const hfc_skeleton *s = &c->skeleton;
  const hfc_mesh *m = c->mesh;
  if (!label) label = "character";
  HFC_RETURN_ERROR_IF(!m || m->n_vertices == 0, HFC_EINVAL, "%s: landmarks need a mesh", label);
  HFC_RETURN_ERROR_IF(s->n_joints == 0, HFC_EINVAL, "%s: landmarks need a skeleton", label);
  size_t n = m->n_vertices;
  double *B = NULL;
  uint8_t *head = NULL, *foot = NULL;
  char(*names)[HFC_CHARACTER_NAME_MAX] = NULL;
  int32_t *lj = NULL;
  double *lo = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(B, 16 * s->n_joints);
  HFC_NEW_ZEROED(head, n);
  HFC_NEW_ZEROED(foot, n);
  HFC_NEW_ZEROED(names, HFC_RIG_N_LANDMARKS);
  HFC_NEW_ARRAY(lj, HFC_RIG_N_LANDMARKS);
  HFC_NEW_ARRAY(lo, 3 * HFC_RIG_N_LANDMARKS);
  if (!B || !head || !foot || !names || !lj || !lo)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  hfc_skeleton_rest_world(s, B);

  int32_t joint[HFC_RIG_N_LANDMARKS];
  double pos[HFC_RIG_N_LANDMARKS][3];
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) joint[l] = -1;
  for (int l = 0; l <= L_LANKLE; l++) {
    if (l == L_MIDHIP) continue;
    HFC_CHECK_GOTO(rc, find_joint(s, opts, l, label, &joint[l]), out);
    pos[l][0] = B[16 * joint[l] + 3];
    pos[l][1] = B[16 * joint[l] + 7];
    pos[l][2] = B[16 * joint[l] + 11];
  }
  int32_t jhead = joint[L_NOSE], jneck = joint[L_NECK];
  /* midhip: between the hips, on their lowest common ancestor (or the caller's joint) */
  for (int r = 0; r < 3; r++) pos[L_MIDHIP][r] = 0.5 * (pos[L_RHIP][r] + pos[L_LHIP][r]);
  if (opts && opts->joint_names && opts->joint_names[L_MIDHIP]) {
    HFC_CHECK_GOTO(rc, find_joint(s, opts, L_MIDHIP, label, &joint[L_MIDHIP]), out);
  } else {
    int32_t a = joint[L_RHIP];
    while (a >= 0 && !descends(s, joint[L_LHIP], a)) a = s->parents[a];
    joint[L_MIDHIP] = a >= 0 ? a : 0;
  }

  float lo_b[3], hi_b[3];
  HFC_CHECK_GOTO(rc, hfc_mesh_bounds(m, lo_b, hi_b), out);
  double H = hi_b[1] - lo_b[1];
  if (!(H > 0)) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: the mesh has no height", label);
  const float *P = m->positions;

  /* head region */
  size_t n_head = 0;
  for (size_t v = 0; v < n; v++) {
    int32_t d = dominant(c, v);
    if (d >= 0) {
      head[v] = descends(s, d, jhead);
    } else {
      double dx = P[3 * v] - pos[L_NOSE][0], dz = P[3 * v + 2] - pos[L_NOSE][2];
      head[v] = P[3 * v + 1] > pos[L_NOSE][1] - 0.02 * H && dx * dx + dz * dz < 0.0064 * H * H;
    }
    n_head += head[v];
  }
  if (n_head == 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no head vertices for the face landmarks", label);

  const int32_t *uv = opts ? opts->vertices : NULL;
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++)
    if (uv && uv[l] >= 0 && (size_t)uv[l] >= n)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: landmark '%s': vertex %d out of range (%zu vertices)",
                    label, TABLE[l].name, (int)uv[l], n);
  long vsel[HFC_RIG_N_LANDMARKS];
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) vsel[l] = uv && uv[l] >= 0 ? uv[l] : -1;

  /* nose: the frontmost head vertex */
  if (vsel[L_NOSE] < 0) {
    double bz = -INFINITY;
    for (size_t v = 0; v < n; v++)
      if (head[v] && P[3 * v + 2] > bz) {
        bz = P[3 * v + 2];
        vsel[L_NOSE] = (long)v;
      }
  }
  double nose[3];
  pos_of(P, (size_t)vsel[L_NOSE], nose);
  /* head width at the nose's height -> IOD (hfc_makehuman's face template proportions) */
  double xmin = INFINITY, xmax = -INFINITY;
  for (size_t v = 0; v < n; v++)
    if (head[v] && fabs(P[3 * v + 1] - nose[1]) < 0.01 * H) {
      if (P[3 * v] < xmin) xmin = P[3 * v];
      if (P[3 * v] > xmax) xmax = P[3 * v];
    }
  double w = xmax > xmin ? xmax - xmin : 0.08 * H;
  double iod = 0.42 * w, eye_y = nose[1] + 0.56 * iod;
  const double fx[4] = {-0.5, 0.5, -0.40, 0.40};
  const double fy[4] = {0.56, 0.56, -0.54, -0.54};
  const int fl[4] = {L_REYE, L_LEYE, L_RMOUTH, L_LMOUTH};
  for (int q = 0; q < 4; q++) {
    if (vsel[fl[q]] >= 0) continue;
    double x = nose[0] + fx[q] * iod, y = nose[1] + fy[q] * iod;
    for (double r = 0.15 * iod; vsel[fl[q]] < 0 && r < 2 * iod; r *= 1.5)
      vsel[fl[q]] = frontmost_near(m, head, x, y, r);
    if (vsel[fl[q]] < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no head vertex near landmark '%s'", label,
                    TABLE[fl[q]].name);
  }
  /* ears: the most lateral head vertex with y within [-0.7, +0.1] IOD of the pupils */
  for (int side = 0; side < 2; side++) {
    int l = side ? L_LEAR : L_REAR;
    if (vsel[l] >= 0) continue;
    double best = -INFINITY;
    for (size_t v = 0; v < n; v++) {
      if (!head[v]) continue;
      double dy = P[3 * v + 1] - eye_y;
      if (dy < -0.7 * iod || dy > 0.1 * iod) continue;
      double lat = side ? P[3 * v] - nose[0] : nose[0] - P[3 * v];
      if (lat > best) {
        best = lat;
        vsel[l] = (long)v;
      }
    }
    if (vsel[l] < 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no ear vertex", label);
  }
  /* feet: vertices on the ankle joint or below it (skin), else below the ankle on its side */
  for (int side = 0; side < 2; side++) {
    int la = side ? L_LANKLE : L_RANKLE, lo_other = side ? L_RANKLE : L_LANKLE;
    int lbig = side ? L_LBIGTOE : L_RBIGTOE, lsmall = side ? L_LSMALLTOE : L_RSMALLTOE;
    int lheel = side ? L_LHEEL : L_RHEEL;
    size_t nf = 0;
    for (size_t v = 0; v < n; v++) {
      int32_t d = dominant(c, v);
      if (d >= 0) {
        foot[v] = descends(s, d, joint[la]);
      } else {
        double da = fabs(P[3 * v] - pos[la][0]), db = fabs(P[3 * v] - pos[lo_other][0]);
        foot[v] = P[3 * v + 1] <= pos[la][1] && da < db;
      }
      nf += foot[v];
    }
    if (nf == 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no foot vertices for '%s'", label, TABLE[lheel].name);
    double zmax = -INFINITY, zmin = INFINITY;
    for (size_t v = 0; v < n; v++)
      if (foot[v]) {
        if (P[3 * v + 2] > zmax) zmax = P[3 * v + 2];
        if (P[3 * v + 2] < zmin) zmin = P[3 * v + 2];
      }
    double len = zmax - zmin, bb = -INFINITY, bs = -INFINITY, bh = INFINITY;
    long vb = -1, vs = -1, vh = -1;
    double mid = pos[L_MIDHIP][0];
    for (size_t v = 0; v < n; v++) {
      if (!foot[v]) continue;
      double z = P[3 * v + 2], y = P[3 * v + 1];
      double lateral = fabs(P[3 * v] - mid);
      /* toe tips: the front 30% of the foot, low, then the most medial / lateral one */
      if (z >= zmax - 0.3 * len && y <= pos[la][1]) {
        double sb = z - 0.5 * lateral, ss = z + 1.0 * lateral;
        if (sb > bb) {
          bb = sb;
          vb = (long)v;
        }
        if (ss > bs) {
          bs = ss;
          vs = (long)v;
        }
      }
      if (y + z < bh) {
        bh = y + z;
        vh = (long)v;
      }
    }
    if (vsel[lbig] < 0) vsel[lbig] = vb;
    if (vsel[lsmall] < 0) vsel[lsmall] = vs;
    if (vsel[lheel] < 0) vsel[lheel] = vh;
    if (vsel[lbig] < 0 || vsel[lsmall] < 0 || vsel[lheel] < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no toe vertices for '%s'", label, TABLE[lbig].name);
    for (int l = 0; l < 3; l++) {
      int ll = l == 0 ? lbig : l == 1 ? lsmall : lheel;
      if (joint[ll] < 0) joint[ll] = joint[la];
    }
  }
  /* mesh-derived positions and their joints */
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) {
    if (vsel[l] < 0) continue;
    pos_of(P, (size_t)vsel[l], pos[l]);
    int32_t j = -1;
    if (opts && opts->joint_names && opts->joint_names[l] && l != L_NOSE)
      j = hfc_skeleton_find(s, opts->joint_names[l]);
    if (j < 0) j = dominant(c, (size_t)vsel[l]);
    if (j < 0) j = (l >= L_LBIGTOE && l <= L_RHEEL) ? joint[l] : jhead;
    if (l == L_NOSE && j < 0) j = jhead;
    joint[l] = j;
  }
  (void)jneck;
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) {
    if (joint[l] < 0) joint[l] = jhead;
    snprintf(names[l], HFC_CHARACTER_NAME_MAX, "%s", TABLE[l].name);
    lj[l] = joint[l];
    inverse_apply(&B[16 * joint[l]], pos[l], &lo[3 * l]);
  }
  free(c->landmark_names);
  free(c->landmark_joints);
  free(c->landmark_offsets);
  c->n_landmarks = HFC_RIG_N_LANDMARKS;
  c->landmark_names = names;
  c->landmark_joints = lj;
  c->landmark_offsets = lo;
  names = NULL;
  lj = NULL;
  lo = NULL;
out:
  free(B);
  free(head);
  free(foot);
  free(names);
  free(lj);
  free(lo);
  return rc;
}

int hfc_rig_landmarks_from_makehuman(hfc_character *c) {
  HFC_RETURN_ERROR_IF(c->n_landmarks != 137, HFC_EINVAL,
                      "landmarks: expected the 137 MakeHuman OpenPose landmarks, got %zu",
                      c->n_landmarks);
  char(*names)[HFC_CHARACTER_NAME_MAX] = NULL;
  int32_t *lj = NULL;
  double *lo = NULL;
  HFC_NEW_ZEROED(names, HFC_RIG_N_LANDMARKS);
  HFC_NEW_ARRAY(lj, HFC_RIG_N_LANDMARKS);
  HFC_NEW_ARRAY(lo, 3 * HFC_RIG_N_LANDMARKS);
  if (!names || !lj || !lo) {
    free(names);
    free(lj);
    free(lo);
    return hfc_error_set(HFC_ENOMEM, "landmarks: out of memory");
  }
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) {
    int k = TABLE[l].kp137;
    snprintf(names[l], HFC_CHARACTER_NAME_MAX, "%s", TABLE[l].name);
    lj[l] = c->landmark_joints[k];
    memcpy(&lo[3 * l], &c->landmark_offsets[3 * k], 3 * sizeof *lo);
  }
  free(c->landmark_names);
  free(c->landmark_joints);
  free(c->landmark_offsets);
  c->n_landmarks = HFC_RIG_N_LANDMARKS;
  c->landmark_names = names;
  c->landmark_joints = lj;
  c->landmark_offsets = lo;
  return 0;
}

int hfc_rig_landmarks_rest(const hfc_character *c, double *out) {
  HFC_RETURN_ERROR_IF(c->n_landmarks != HFC_RIG_N_LANDMARKS, HFC_EINVAL,
                      "landmarks: expected %d landmarks, got %zu", HFC_RIG_N_LANDMARKS,
                      c->n_landmarks);
  const hfc_skeleton *s = &c->skeleton;
  double *B = hfc_malloc_array(16 * s->n_joints, sizeof *B);
  HFC_RETURN_ERROR_IF(!B, HFC_ENOMEM, "landmarks: out of memory");
  hfc_skeleton_rest_world(s, B);
  for (size_t l = 0; l < c->n_landmarks; l++) {
    const double *M = &B[16 * c->landmark_joints[l]], *o = &c->landmark_offsets[3 * l];
    for (int r = 0; r < 3; r++)
      out[3 * l + r] = M[4 * r] * o[0] + M[4 * r + 1] * o[1] + M[4 * r + 2] * o[2] + M[4 * r + 3];
  }
  free(B);
  return 0;
}
