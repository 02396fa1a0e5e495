#include "rig/hfc_skelfit.h"

#include <cjson/cJSON.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_log.h"
#include "io/hfc_json.h"
#include "rig/hfc_meshbvh.h"

void hfc_skelfit_opts_default(hfc_skelfit_opts *o) {
  o->min_confidence = 0.1;
  o->refine = 1;
}

/* ------------------------------------------------------------------------------------------ */
/* Joints file */

void hfc_joint_positions_free(hfc_joint_positions *p) {
  if (!p) return;
  free(p->names);
  free(p->positions);
  free(p->confidence);
  free(p);
}

int hfc_joint_positions_parse(const void *buf, size_t n, const char *label,
                              hfc_joint_positions **out) {
  *out = NULL;
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(buf, n, &end, 0);
  if (!root)
    return hfc_error_set(HFC_EFORMAT, "%s: %s", label,
                         hfc_json_ends_inside_value(buf, n) ? "truncated JSON" : "not valid JSON");
  int rc = HFC_OK;
  hfc_joint_positions *p = NULL;
  const cJSON *joints = cJSON_IsObject(root) ? cJSON_GetObjectItemCaseSensitive(root, "joints")
                                             : NULL;
  if (!cJSON_IsObject(joints))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no \"joints\" object", label);
  const cJSON *fmt = cJSON_GetObjectItemCaseSensitive(root, "format");
  if (fmt && (!cJSON_IsString(fmt) || strcmp(fmt->valuestring, "hifecap-joints")))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: \"format\" is not \"hifecap-joints\"", label);
  size_t nj = (size_t)cJSON_GetArraySize(joints);
  p = calloc(1, sizeof *p);
  if (!p) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  HFC_NEW_ZEROED(p->names, nj + 1);
  HFC_NEW_ARRAY(p->positions, 3 * nj + 1);
  HFC_NEW_ARRAY(p->confidence, nj + 1);
  if (!p->names || !p->positions || !p->confidence) {
    rc = HFC_ENOMEM;
    goto out;
  }
  size_t k = 0;
  for (const cJSON *v = joints->child; v; v = v->next, k++) {
    if (!v->string || !v->string[0] || strlen(v->string) >= HFC_CHARACTER_NAME_MAX)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: joint %zu: bad name", label, k);
    for (size_t q = 0; q < k; q++)
      if (!strcmp(p->names[q], v->string))
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: joint '%s' is given twice", label, v->string);
    int m = cJSON_IsArray(v) ? cJSON_GetArraySize(v) : -1;
    if (m != 3 && m != 4)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: joint '%s': expected [x, y, z] or [x, y, z, conf]",
                    label, v->string);
    double x[4] = {0, 0, 0, 1};
    for (int q = 0; q < m; q++) {
      const cJSON *e = cJSON_GetArrayItem(v, q);
      if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble))
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: joint '%s': not a finite number", label,
                      v->string);
      x[q] = e->valuedouble;
    }
    if (x[3] < 0.0 || x[3] > 1.0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: joint '%s': confidence %g outside [0, 1]", label,
                    v->string, x[3]);
    strcpy(p->names[k], v->string);
    memcpy(p->positions + 3 * k, x, 3 * sizeof *x);
    p->confidence[k] = x[3];
  }
  p->n = k;
out:
  cJSON_Delete(root);
  if (rc < 0) {
    hfc_joint_positions_free(p);
    return rc;
  }
  *out = p;
  return HFC_OK;
}

int hfc_joint_positions_read(const char *path, hfc_joint_positions **out) {
  uint8_t *buf = NULL;
  size_t n = 0;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, (size_t)64 << 20, &buf, &n));
  int rc = hfc_joint_positions_parse(buf, n, path, out);
  free(buf);
  return rc;
}

typedef struct kp_map {
  int kp;                     /* index in the 137 order */
  const char *body, *cmu_mb;  /* joint names */
} kp_map;

static const kp_map KP_MAP[] = {
    {1, "neck", "Neck"},           {2, "r_shoulder", "RightArm"},  {3, "r_elbow", "RightForeArm"},
    {4, "r_wrist", "RightHand"},   {5, "l_shoulder", "LeftArm"},   {6, "l_elbow", "LeftForeArm"},
    {7, "l_wrist", "LeftHand"},    {8, "pelvis", "Hips"},          {9, "r_hip", "RightUpLeg"},
    {10, "r_knee", "RightLeg"},    {11, "r_ankle", "RightFoot"},   {12, "l_hip", "LeftUpLeg"},
    {13, "l_knee", "LeftLeg"},     {14, "l_ankle", "LeftFoot"},
};
static const char *const FINGERS[5] = {"thumb", "index", "middle", "ring", "pinky"};

static int add_kp(hfc_joint_positions *p, const hfc_skeldef *d, const char *name, const double *X,
                  const double *conf, int kp) {
  if (!name || hfc_skeldef_find(d, name) < 0) return 0;
  const double *x = X + 3 * kp;
  if (!(conf[kp] > 0.0) || !isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2])) return 0;
  for (size_t q = 0; q < p->n; q++)
    if (!strcmp(p->names[q], name)) return 0;
  snprintf(p->names[p->n], HFC_CHARACTER_NAME_MAX, "%s", name);
  memcpy(p->positions + 3 * p->n, x, 3 * sizeof *x);
  p->confidence[p->n] = conf[kp] > 1.0 ? 1.0 : conf[kp];
  p->n++;
  return 1;
}

int hfc_skelfit_joints_from_keypoints(const hfc_skeldef *d, const double *X,
                                      const double *confidence, hfc_joint_positions **out) {
  *out = NULL;
  size_t cap = sizeof KP_MAP / sizeof *KP_MAP + 2 * 15;
  hfc_joint_positions *p = calloc(1, sizeof *p);
  if (!p) return hfc_error_set(HFC_ENOMEM, "keypoints: out of memory");
  HFC_NEW_ZEROED(p->names, cap);
  HFC_NEW_ARRAY(p->positions, 3 * cap);
  HFC_NEW_ARRAY(p->confidence, cap);
  if (!p->names || !p->positions || !p->confidence) {
    hfc_joint_positions_free(p);
    return HFC_ENOMEM;
  }
  for (size_t k = 0; k < sizeof KP_MAP / sizeof *KP_MAP; k++) {
    if (!add_kp(p, d, KP_MAP[k].body, X, confidence, KP_MAP[k].kp))
      add_kp(p, d, KP_MAP[k].cmu_mb, X, confidence, KP_MAP[k].kp);
  }
  for (int side = 0; side < 2; side++) {
    int base = side == 0 ? 25 : 46; /* left hand, right hand */
    for (int f = 0; f < 5; f++)
      for (int seg = 1; seg <= 3; seg++) {
        char name[HFC_CHARACTER_NAME_MAX];
        snprintf(name, sizeof name, "%c_%s%d", side == 0 ? 'l' : 'r', FINGERS[f], seg);
        add_kp(p, d, name, X, confidence, base + 4 * f + seg);
      }
  }
  if (!p->n) {
    hfc_joint_positions_free(p);
    return hfc_error_set(HFC_EINVAL,
                         "keypoints: no keypoint maps onto a joint of skeleton '%s' (body or "
                         "cmu_mb joint names expected)",
                         d->name);
  }
  *out = p;
  return HFC_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Similarity (Horn's quaternion method) */

/* Eigenvector of the largest eigenvalue of the symmetric 4x4 A (cyclic Jacobi). */
static void top_eigvec4(double A[4][4], double v[4]) {
  double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  for (int sweep = 0; sweep < 50; sweep++) {
    double off = 0.0;
    for (int p = 0; p < 4; p++)
      for (int q = p + 1; q < 4; q++) off += A[p][q] * A[p][q];
    if (off < 1e-30) break;
    for (int p = 0; p < 4; p++)
      for (int q = p + 1; q < 4; q++) {
        if (fabs(A[p][q]) < 1e-300) continue;
        double th = 0.5 * (A[q][q] - A[p][p]) / A[p][q];
        double t = (th >= 0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
        double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 4; k++) {
          double akp = A[k][p], akq = A[k][q];
          A[k][p] = c * akp - s * akq;
          A[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 4; k++) {
          double apk = A[p][k], aqk = A[q][k];
          A[p][k] = c * apk - s * aqk;
          A[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 4; k++) {
          double vkp = V[k][p], vkq = V[k][q];
          V[k][p] = c * vkp - s * vkq;
          V[k][q] = s * vkp + c * vkq;
        }
      }
  }
  int best = 0;
  for (int k = 1; k < 4; k++)
    if (A[k][k] > A[best][best]) best = k;
  for (int k = 0; k < 4; k++) v[k] = V[k][best];
}

/* dst ~ s R src + t over n point pairs. */
static void similarity(const double *src, const double *dst, size_t n, double *s, double R[9],
                       double t[3]) {
  double cs[3] = {0, 0, 0}, cd[3] = {0, 0, 0};
  for (size_t i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) cs[k] += src[3 * i + k] / n, cd[k] += dst[3 * i + k] / n;
  memset(R, 0, 9 * sizeof *R);
  R[0] = R[4] = R[8] = 1.0;
  *s = 1.0;
  double vs = 0.0, vd = 0.0;
  for (size_t i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) {
      double a = src[3 * i + k] - cs[k], b = dst[3 * i + k] - cd[k];
      vs += a * a;
      vd += b * b;
    }
  if (n >= 2 && vs > 1e-18) *s = sqrt(vd / vs);
  if (n >= 3) {
    double S[3][3] = {{0}};
    for (size_t i = 0; i < n; i++)
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
          S[a][b] += (src[3 * i + a] - cs[a]) * (dst[3 * i + b] - cd[b]);
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
    double q[4];
    top_eigvec4(N, q);
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double l = sqrt(w * w + x * x + y * y + z * z);
    w /= l, x /= l, y /= l, z /= l;
    R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
  }
  for (int k = 0; k < 3; k++)
    t[k] = cd[k] - *s * (R[3 * k] * cs[0] + R[3 * k + 1] * cs[1] + R[3 * k + 2] * cs[2]);
}

static void mat3_vec(const double R[9], const double v[3], double out[3]) {
  for (int k = 0; k < 3; k++) out[k] = R[3 * k] * v[0] + R[3 * k + 1] * v[1] + R[3 * k + 2] * v[2];
}

int hfc_skelfit_fit(hfc_skeldef *d, const hfc_joint_positions *jp, const char *label,
                    const hfc_skelfit_opts *opts, hfc_skelfit_report *rep) {
  hfc_skelfit_opts o;
  if (opts)
    o = *opts;
  else
    hfc_skelfit_opts_default(&o);
  hfc_skelfit_report r = {0};
  r.scale = 1.0;
  size_t nj = d->n_joints;
  int rc = HFC_OK;
  uint8_t *given = NULL;
  double *fit = NULL, *src = NULL, *dst = NULL;
  hfc_skeldef_joint *tmpl = NULL;
  HFC_NEW_ZEROED(given, nj);
  HFC_NEW_ARRAY(fit, 3 * nj);
  HFC_NEW_ARRAY(src, 3 * nj);
  HFC_NEW_ARRAY(dst, 3 * nj);
  HFC_NEW_ARRAY(tmpl, nj);
  if (!given || !fit || !src || !dst || !tmpl) {
    rc = HFC_ENOMEM;
    goto out;
  }
  memcpy(tmpl, d->joints, nj * sizeof *tmpl);
  if (jp)
    for (size_t k = 0; k < jp->n; k++) {
      if (jp->confidence[k] < o.min_confidence) continue;
      int32_t j = hfc_skeldef_find(d, jp->names[k]);
      if (j < 0) {
        hfc_warn("%s: joint '%s' is not in skeleton '%s': ignored", label, jp->names[k], d->name);
        r.n_unknown++;
        continue;
      }
      given[j] = 1;
      memcpy(fit + 3 * j, jp->positions + 3 * k, 3 * sizeof *fit);
      r.n_given++;
    }
  size_t np = 0;
  for (size_t j = 0; j < nj; j++)
    if (given[j] && tmpl[j].has_head) {
      memcpy(src + 3 * np, tmpl[j].head, 3 * sizeof *src);
      memcpy(dst + 3 * np, fit + 3 * j, 3 * sizeof *dst);
      np++;
    }
  double s = 1.0, R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, t[3] = {0, 0, 0};
  if (np) similarity(src, dst, np, &s, R, t);
  r.scale = s;
  for (size_t j = 0; j < nj; j++) {
    if (given[j]) continue;
    if (!tmpl[j].has_head)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                    "%s: joint '%s' has no position in the joints file nor in skeleton '%s'",
                    label, tmpl[j].name, d->name);
    int32_t p = tmpl[j].parent;
    double v[3];
    if (p < 0 || !tmpl[p].has_head) {
      mat3_vec(R, tmpl[j].head, v);
      for (int k = 0; k < 3; k++) fit[3 * j + k] = s * v[k] + t[k];
    } else {
      double e[3] = {tmpl[j].head[0] - tmpl[p].head[0], tmpl[j].head[1] - tmpl[p].head[1],
                     tmpl[j].head[2] - tmpl[p].head[2]};
      mat3_vec(R, e, v);
      for (int k = 0; k < 3; k++) fit[3 * j + k] = fit[3 * p + k] + s * v[k];
    }
    if (np) r.n_placed++;
  }
  for (size_t j = 0; j < nj; j++) {
    hfc_skeldef_joint *J = &d->joints[j];
    memcpy(J->head, fit + 3 * j, sizeof J->head);
    J->has_head = 1;
    double Rj[9];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) {
        double x = 0.0;
        for (int k = 0; k < 3; k++) x += R[3 * a + k] * tmpl[j].rotation[3 * k + b];
        Rj[3 * a + b] = x;
      }
    memcpy(J->rotation, Rj, sizeof Rj);
    if (np >= 3) J->has_rotation = 1;
    if (!J->has_tail) continue;
    int done = 0;
    for (size_t c = j + 1; c < nj && !done; c++) {
      if (tmpl[c].parent != (int32_t)j || !tmpl[c].has_head) continue;
      double dd = 0.0;
      for (int k = 0; k < 3; k++) dd += fabs(tmpl[c].head[k] - tmpl[j].tail[k]);
      if (dd < 1e-9) {
        memcpy(J->tail, fit + 3 * c, sizeof J->tail);
        done = 1;
      }
    }
    if (!done) {
      double e[3], v[3];
      for (int k = 0; k < 3; k++) e[k] = tmpl[j].tail[k] - (tmpl[j].has_head ? tmpl[j].head[k] : 0);
      mat3_vec(R, e, v);
      for (int k = 0; k < 3; k++) J->tail[k] = J->head[k] + s * v[k];
    }
  }
out:
  free(given);
  free(fit);
  free(src);
  free(dst);
  free(tmpl);
  if (rc == HFC_OK && rep) *rep = r;
  return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Cross sections */

typedef struct cut_seg {
  double a[3], b[3];
  uint64_t ka, kb; /* mesh edges the end points lie on (min << 32 | max) */
} cut_seg;

static uint64_t edge_key(uint32_t u, uint32_t v) {
  return u < v ? ((uint64_t)u << 32 | v) : ((uint64_t)v << 32 | u);
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return (x > y) - (x < y);
}

static size_t find_key(const uint64_t *keys, size_t n, uint64_t k) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (keys[mid] < k)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

static size_t uf_find(size_t *p, size_t x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}

/* Centroid of the chosen loop of the plane (q, n) through the mesh: 1 found, 0 none, < 0 error. */
static int section_centroid(const float *P, const uint32_t *tris, size_t nt, const double q[3],
                            const double n[3], double out[3]) {
  size_t ns = 0, cap = 256;
  cut_seg *seg = hfc_malloc_array(cap, sizeof *seg);
  if (!seg) return HFC_ENOMEM;
  for (size_t t = 0; t < nt; t++) {
    const uint32_t *v = tris + 3 * t;
    double s[3], x[3][3];
    int pos = 0;
    for (int c = 0; c < 3; c++) {
      for (int k = 0; k < 3; k++) x[c][k] = P[3 * (size_t)v[c] + k];
      s[c] = (x[c][0] - q[0]) * n[0] + (x[c][1] - q[1]) * n[1] + (x[c][2] - q[2]) * n[2];
      pos += s[c] >= 0.0;
    }
    if (pos == 0 || pos == 3) continue;
    double pts[2][3];
    uint64_t keys[2];
    int m = 0;
    for (int c = 0; c < 3 && m < 2; c++) {
      int d = (c + 1) % 3;
      if ((s[c] >= 0.0) == (s[d] >= 0.0)) continue;
      double u = s[c] / (s[c] - s[d]);
      for (int k = 0; k < 3; k++) pts[m][k] = x[c][k] + u * (x[d][k] - x[c][k]);
      keys[m] = edge_key(v[c], v[d]);
      m++;
    }
    if (m != 2) continue;
    if (ns == cap) {
      cut_seg *g = hfc_realloc_array(seg, 2 * cap, sizeof *seg);
      if (!g) {
        free(seg);
        return HFC_ENOMEM;
      }
      seg = g;
      cap *= 2;
    }
    memcpy(seg[ns].a, pts[0], sizeof pts[0]);
    memcpy(seg[ns].b, pts[1], sizeof pts[1]);
    seg[ns].ka = keys[0];
    seg[ns].kb = keys[1];
    ns++;
  }
  int found = 0;
  uint64_t *keys = NULL;
  size_t *parent = NULL;
  double *acc = NULL; /* per root: length, cx, cy, cz, crossings, nearest dist2 */
  if (!ns) goto done;
  HFC_NEW_ARRAY(keys, 2 * ns);
  if (!keys) goto oom;
  for (size_t i = 0; i < ns; i++) keys[2 * i] = seg[i].ka, keys[2 * i + 1] = seg[i].kb;
  qsort(keys, 2 * ns, sizeof *keys, cmp_u64);
  size_t nk = 0;
  for (size_t i = 0; i < 2 * ns; i++)
    if (!nk || keys[nk - 1] != keys[i]) keys[nk++] = keys[i];
  HFC_NEW_ARRAY(parent, nk);
  HFC_NEW_ZEROED(acc, 6 * nk);
  if (!parent || !acc) goto oom;
  for (size_t i = 0; i < nk; i++) parent[i] = i, acc[6 * i + 5] = DBL_MAX;
  for (size_t i = 0; i < ns; i++) {
    size_t a = uf_find(parent, find_key(keys, nk, seg[i].ka));
    size_t b = uf_find(parent, find_key(keys, nk, seg[i].kb));
    if (a != b) parent[a < b ? b : a] = a < b ? a : b;
  }
  /* In-plane ray from q along e1 (any unit vector perpendicular to n). */
  double e1[3];
  {
    double h[3] = {1, 0, 0};
    if (fabs(n[0]) > 0.9) h[0] = 0, h[1] = 1;
    double dd = h[0] * n[0] + h[1] * n[1] + h[2] * n[2];
    for (int k = 0; k < 3; k++) e1[k] = h[k] - dd * n[k];
    double l = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    for (int k = 0; k < 3; k++) e1[k] /= l;
  }
  double e2[3] = {n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2],
                  n[0] * e1[1] - n[1] * e1[0]};
  for (size_t i = 0; i < ns; i++) {
    size_t r = uf_find(parent, find_key(keys, nk, seg[i].ka));
    double *A = acc + 6 * r;
    double len = 0.0, mid[3];
    for (int k = 0; k < 3; k++) {
      double dd = seg[i].b[k] - seg[i].a[k];
      len += dd * dd;
      mid[k] = 0.5 * (seg[i].a[k] + seg[i].b[k]);
    }
    len = sqrt(len);
    A[0] += len;
    for (int k = 0; k < 3; k++) A[1 + k] += len * mid[k];
    /* Crossing of the ray q + u e1 (u > 0) with the segment, in plane coordinates. */
    double a1 = 0, a2 = 0, b1 = 0, b2 = 0;
    for (int k = 0; k < 3; k++) {
      a1 += (seg[i].a[k] - q[k]) * e1[k], a2 += (seg[i].a[k] - q[k]) * e2[k];
      b1 += (seg[i].b[k] - q[k]) * e1[k], b2 += (seg[i].b[k] - q[k]) * e2[k];
    }
    if ((a2 >= 0.0) != (b2 >= 0.0)) {
      double u = a1 + (b1 - a1) * (a2 / (a2 - b2));
      if (u > 0.0) A[4] += 1.0;
    }
    double tmp[3], d2 = 0.0;
    for (int k = 0; k < 3; k++) tmp[k] = mid[k] - q[k], d2 += tmp[k] * tmp[k];
    if (d2 < A[5]) A[5] = d2;
  }
  size_t best = SIZE_MAX, nearest = SIZE_MAX;
  for (size_t i = 0; i < nk; i++) {
    if (parent[i] != i || acc[6 * i] <= 0.0) continue;
    if (((long)acc[6 * i + 4]) & 1)
      if (best == SIZE_MAX || acc[6 * i] < acc[6 * best]) best = i;
    if (nearest == SIZE_MAX || acc[6 * i + 5] < acc[6 * nearest + 5]) nearest = i;
  }
  if (best == SIZE_MAX) best = nearest;
  if (best != SIZE_MAX) {
    for (int k = 0; k < 3; k++) out[k] = acc[6 * best + 1 + k] / acc[6 * best];
    found = 1;
  }
done:
  free(seg);
  free(keys);
  free(parent);
  free(acc);
  return found;
oom:
  free(seg);
  free(keys);
  free(parent);
  free(acc);
  return hfc_error_set(HFC_ENOMEM, "skeleton fit: out of memory");
}

/* Bone direction of joint j (unit) and its length; 0 when it has none. */
static double bone_dir(const hfc_skeldef *d, size_t j, double n[3]) {
  const hfc_skeldef_joint *J = &d->joints[j];
  double v[3] = {0, 0, 0};
  size_t n_children = 0, child = 0;
  for (size_t c = j + 1; c < d->n_joints; c++)
    if (d->joints[c].parent == (int32_t)j) n_children++, child = c;
  if (J->has_tail)
    for (int k = 0; k < 3; k++) v[k] = J->tail[k] - J->head[k];
  else if (n_children == 1)
    for (int k = 0; k < 3; k++) v[k] = d->joints[child].head[k] - J->head[k];
  else if (J->parent >= 0)
    for (int k = 0; k < 3; k++) v[k] = J->head[k] - d->joints[J->parent].head[k];
  double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(l > 0.0)) return 0.0;
  for (int k = 0; k < 3; k++) n[k] = v[k] / l;
  return l;
}

int hfc_skelfit_refine(hfc_skeldef *d, const hfc_mesh *mesh, const hfc_skelfit_opts *opts,
                       hfc_skelfit_report *rep) {
  hfc_skelfit_opts o;
  if (opts)
    o = *opts;
  else
    hfc_skelfit_opts_default(&o);
  size_t nj = d->n_joints;
  for (size_t j = 0; j < nj; j++)
    HFC_RETURN_ERROR_IF(!d->joints[j].has_head, HFC_EINVAL,
                        "skeleton fit: joint '%s' has no position", d->joints[j].name);
  int rc = HFC_OK;
  uint32_t *tris = NULL;
  size_t nt = 0;
  hfc_meshbvh *bvh = NULL;
  double *old = NULL;
  HFC_CHECK_GOTO(rc, hfc_meshbvh_triangles(mesh, "mesh", &tris, &nt), out);
  HFC_CHECK_GOTO(rc, hfc_meshbvh_build(mesh->positions, mesh->n_vertices, tris, nt, &bvh), out);
  HFC_NEW_ARRAY(old, 3 * nj);
  if (!old) {
    rc = HFC_ENOMEM;
    goto out;
  }
  float lo[3], hi[3];
  HFC_CHECK_GOTO(rc, hfc_mesh_bounds(mesh, lo, hi), out);
  double diag = sqrt((double)(hi[0] - lo[0]) * (hi[0] - lo[0]) +
                     (double)(hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (double)(hi[2] - lo[2]) * (hi[2] - lo[2]));
  for (size_t j = 0; j < nj; j++) memcpy(old + 3 * j, d->joints[j].head, 3 * sizeof *old);
  size_t n_out = 0, n_ref = 0;
  double max_move = 0.0;
  for (size_t j = 0; j < nj; j++) {
    hfc_skeldef_joint *J = &d->joints[j];
    if (hfc_meshbvh_inside(bvh, J->head)) continue;
    double p[3], nrm[3];
    size_t tri = 0;
    double d2 = hfc_meshbvh_closest(bvh, J->head, p, &tri);
    hfc_meshbvh_tri_normal(bvh, tri, nrm);
    for (int k = 0; k < 3; k++) J->head[k] = p[k] - 0.01 * diag * nrm[k];
    hfc_warn("joint '%s' lies outside the mesh (%.3g from the surface): projected inside",
             J->name, sqrt(d2));
    n_out++;
  }
  if (o.refine) {
    for (size_t j = 0; j < nj; j++) {
      hfc_skeldef_joint *J = &d->joints[j];
      double n[3], c[3];
      double len = bone_dir(d, j, n);
      if (!(len > 0.0)) continue;
      int f = section_centroid(mesh->positions, tris, nt, J->head, n, c);
      if (f < 0) {
        rc = f;
        goto out;
      }
      if (!f) continue;
      double mv = sqrt((c[0] - J->head[0]) * (c[0] - J->head[0]) +
                       (c[1] - J->head[1]) * (c[1] - J->head[1]) +
                       (c[2] - J->head[2]) * (c[2] - J->head[2]));
      if (mv >= 0.5 * len || !hfc_meshbvh_inside(bvh, c)) continue;
      memcpy(J->head, c, sizeof c);
      n_ref++;
      if (mv > max_move) max_move = mv;
    }
  }
  /* Tails that ended on a child's head follow it; the others keep their offset. */
  for (size_t j = 0; j < nj; j++) {
    hfc_skeldef_joint *J = &d->joints[j];
    if (!J->has_tail) continue;
    int done = 0;
    for (size_t c = j + 1; c < nj && !done; c++) {
      if (d->joints[c].parent != (int32_t)j) continue;
      double dd = 0.0;
      for (int k = 0; k < 3; k++) dd += fabs(old[3 * c + k] - J->tail[k]);
      if (dd < 1e-9) {
        memcpy(J->tail, d->joints[c].head, sizeof J->tail);
        done = 1;
      }
    }
    if (!done)
      for (int k = 0; k < 3; k++) J->tail[k] += J->head[k] - old[3 * j + k];
  }
  if (rep) {
    rep->n_outside = n_out;
    rep->n_refined = n_ref;
    rep->max_refine_move = max_move;
  }
out:
  free(tris);
  free(old);
  hfc_meshbvh_free(bvh);
  return rc;
}
