#include "rig/hfc_skeldef.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_makehuman.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_json.h"
#include "io/hfc_meshio.h"

#define DEG (M_PI / 180.0)

void hfc_skeldef_free(hfc_skeldef *d) {
  if (!d) return;
  free(d->joints);
  free(d);
}

static int skeldef_alloc(size_t n, hfc_skeldef **out) {
  hfc_skeldef *d = calloc(1, sizeof *d);
  if (!d) return hfc_error_set(HFC_ENOMEM, "skeleton: out of memory");
  HFC_NEW_ZEROED(d->joints, n ? n : 1);
  if (!d->joints) {
    free(d);
    return HFC_ENOMEM;
  }
  d->n_joints = n;
  for (size_t j = 0; j < n; j++) {
    d->joints[j].parent = -1;
    d->joints[j].rotation[0] = d->joints[j].rotation[4] = d->joints[j].rotation[8] = 1.0;
  }
  *out = d;
  return HFC_OK;
}

int hfc_skeldef_clone(const hfc_skeldef *d, hfc_skeldef **out) {
  HFC_FORWARD_IF_ERROR(skeldef_alloc(d->n_joints, out));
  memcpy((*out)->name, d->name, sizeof d->name);
  memcpy((*out)->joints, d->joints, d->n_joints * sizeof *d->joints);
  return HFC_OK;
}

int32_t hfc_skeldef_find(const hfc_skeldef *d, const char *name) {
  for (size_t j = 0; j < d->n_joints; j++)
    if (!strcmp(d->joints[j].name, name)) return (int32_t)j;
  return -1;
}

/* ------------------------------------------------------------------------------------------ */
/* Parsing */

static int read_vec3(const cJSON *v, const char *label, size_t j, const char *what,
                     double out[3]) {
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 3, HFC_EFORMAT,
                      "%s: joint %zu: \"%s\" must be an array of 3 numbers", label, j, what);
  for (int k = 0; k < 3; k++) {
    const cJSON *x = cJSON_GetArrayItem(v, k);
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(x) || !isfinite(x->valuedouble), HFC_EFORMAT,
                        "%s: joint %zu: \"%s\" must be an array of 3 finite numbers", label, j,
                        what);
    out[k] = x->valuedouble;
  }
  return HFC_OK;
}

static int read_dof(const cJSON *v, const char *label, size_t j, size_t k, hfc_dof *d) {
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(v), HFC_EFORMAT, "%s: joint %zu: dof %zu is not an object",
                      label, j, k);
  const cJSON *axis = cJSON_GetObjectItemCaseSensitive(v, "axis");
  memset(d->axis, 0, sizeof d->axis);
  if (cJSON_IsString(axis)) {
    const char *s = axis->valuestring;
    HFC_RETURN_ERROR_IF(strlen(s) != 1 || s[0] < 'x' || s[0] > 'z', HFC_EFORMAT,
                        "%s: joint %zu: dof %zu: axis \"%.16s\" is not x, y, z or a 3-vector",
                        label, j, k, s);
    d->axis[s[0] - 'x'] = 1.0;
  } else {
    HFC_FORWARD_IF_ERROR(read_vec3(axis, label, j, "axis", d->axis));
    double l = sqrt(d->axis[0] * d->axis[0] + d->axis[1] * d->axis[1] + d->axis[2] * d->axis[2]);
    HFC_RETURN_ERROR_IF(!(l > 1e-9) || !isfinite(l), HFC_EFORMAT,
                        "%s: joint %zu: dof %zu has a zero axis", label, j, k);
    for (int a = 0; a < 3; a++) d->axis[a] /= l;
  }
  d->lo = -INFINITY;
  d->hi = INFINITY;
  const cJSON *lo = cJSON_GetObjectItemCaseSensitive(v, "lo");
  const cJSON *hi = cJSON_GetObjectItemCaseSensitive(v, "hi");
  if (lo && !cJSON_IsNull(lo)) {
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(lo) || !isfinite(lo->valuedouble), HFC_EFORMAT,
                        "%s: joint %zu: dof %zu: lo must be a number of degrees", label, j, k);
    d->lo = lo->valuedouble * DEG;
  }
  if (hi && !cJSON_IsNull(hi)) {
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(hi) || !isfinite(hi->valuedouble), HFC_EFORMAT,
                        "%s: joint %zu: dof %zu: hi must be a number of degrees", label, j, k);
    d->hi = hi->valuedouble * DEG;
  }
  HFC_RETURN_ERROR_IF(!(d->lo <= d->hi), HFC_EFORMAT, "%s: joint %zu: dof %zu has lo > hi", label,
                      j, k);
  return HFC_OK;
}

static int check_rotation(const double *R, const char *label, size_t j) {
  /* Orthonormal with determinant +1, to 1e-6. */
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      double s = 0.0;
      for (int k = 0; k < 3; k++) s += R[3 * k + a] * R[3 * k + b];
      HFC_RETURN_ERROR_IF(fabs(s - (a == b)) > 1e-6, HFC_EFORMAT,
                          "%s: joint %zu: \"rotation\" is not a rotation matrix", label, j);
    }
  double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
               R[2] * (R[3] * R[7] - R[4] * R[6]);
  HFC_RETURN_ERROR_IF(det < 0.0, HFC_EFORMAT,
                      "%s: joint %zu: \"rotation\" is a reflection (determinant %g)", label, j,
                      det);
  return HFC_OK;
}

static int parse_joint(const cJSON *v, const char *label, size_t j, hfc_skeldef *d) {
  hfc_skeldef_joint *J = &d->joints[j];
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(v), HFC_EFORMAT, "%s: joint %zu is not an object", label, j);
  const cJSON *name = cJSON_GetObjectItemCaseSensitive(v, "name");
  HFC_RETURN_ERROR_IF(!cJSON_IsString(name) || !name->valuestring[0], HFC_EFORMAT,
                      "%s: joint %zu has no \"name\" string", label, j);
  HFC_RETURN_ERROR_IF(strlen(name->valuestring) >= HFC_CHARACTER_NAME_MAX, HFC_EFORMAT,
                      "%s: joint %zu: name longer than %d bytes", label, j,
                      HFC_CHARACTER_NAME_MAX - 1);
  strcpy(J->name, name->valuestring);
  for (size_t i = 0; i < j; i++)
    HFC_RETURN_ERROR_IF(!strcmp(d->joints[i].name, J->name), HFC_EFORMAT,
                        "%s: joint %zu: duplicate name '%s'", label, j, J->name);
  const cJSON *parent = cJSON_GetObjectItemCaseSensitive(v, "parent");
  if (!parent || cJSON_IsNull(parent)) {
    J->parent = -1;
    HFC_RETURN_ERROR_IF(j != 0, HFC_EFORMAT,
                        "%s: joint %zu ('%s') has no parent: only the first joint is the root",
                        label, j, J->name);
  } else {
    HFC_RETURN_ERROR_IF(!cJSON_IsString(parent), HFC_EFORMAT,
                        "%s: joint %zu ('%s'): \"parent\" must be a name or null", label, j,
                        J->name);
    int32_t p = -1;
    for (size_t i = 0; i < j; i++)
      if (!strcmp(d->joints[i].name, parent->valuestring)) p = (int32_t)i;
    HFC_RETURN_ERROR_IF(p < 0, HFC_EFORMAT,
                        "%s: joint %zu ('%s'): parent '%.64s' is not an earlier joint", label, j,
                        J->name, parent->valuestring);
    J->parent = p;
  }
  const cJSON *head = cJSON_GetObjectItemCaseSensitive(v, "head");
  if (head && !cJSON_IsNull(head)) {
    HFC_FORWARD_IF_ERROR(read_vec3(head, label, j, "head", J->head));
    J->has_head = 1;
  }
  const cJSON *tail = cJSON_GetObjectItemCaseSensitive(v, "tail");
  if (tail && !cJSON_IsNull(tail)) {
    HFC_FORWARD_IF_ERROR(read_vec3(tail, label, j, "tail", J->tail));
    J->has_tail = 1;
  }
  const cJSON *rot = cJSON_GetObjectItemCaseSensitive(v, "rotation");
  if (rot && !cJSON_IsNull(rot)) {
    HFC_RETURN_ERROR_IF(!cJSON_IsArray(rot) || cJSON_GetArraySize(rot) != 9, HFC_EFORMAT,
                        "%s: joint %zu: \"rotation\" must be an array of 9 numbers", label, j);
    for (int k = 0; k < 9; k++) {
      const cJSON *x = cJSON_GetArrayItem(rot, k);
      HFC_RETURN_ERROR_IF(!cJSON_IsNumber(x) || !isfinite(x->valuedouble), HFC_EFORMAT,
                          "%s: joint %zu: \"rotation\" must hold 9 finite numbers", label, j);
      J->rotation[k] = x->valuedouble;
    }
    HFC_FORWARD_IF_ERROR(check_rotation(J->rotation, label, j));
    J->has_rotation = 1;
  }
  const cJSON *dofs = cJSON_GetObjectItemCaseSensitive(v, "dofs");
  if (dofs && !cJSON_IsNull(dofs)) {
    HFC_RETURN_ERROR_IF(!cJSON_IsArray(dofs), HFC_EFORMAT,
                        "%s: joint %zu: \"dofs\" must be an array", label, j);
    int n = cJSON_GetArraySize(dofs);
    HFC_RETURN_ERROR_IF(n > HFC_SKELDEF_MAX_DOFS, HFC_EFORMAT,
                        "%s: joint %zu: %d dofs (at most %d)", label, j, n,
                        HFC_SKELDEF_MAX_DOFS);
    for (int k = 0; k < n; k++)
      HFC_FORWARD_IF_ERROR(
          read_dof(cJSON_GetArrayItem(dofs, k), label, j, (size_t)k, &J->dofs[k]));
    J->n_dofs = (uint32_t)n;
  }
  return HFC_OK;
}

int hfc_skeldef_parse(const void *buf, size_t n, const char *label, hfc_skeldef **out) {
  *out = NULL;
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(buf, n, &end, 0);
  if (!root) {
    int inside = hfc_json_ends_inside_value(buf, n);
    return hfc_error_set(HFC_EFORMAT, "%s: %s", label,
                         inside ? "truncated JSON" : "not valid JSON");
  }
  int rc = HFC_OK;
  hfc_skeldef *d = NULL;
  if (!cJSON_IsObject(root)) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: not a JSON object", label);
  const cJSON *fmt = cJSON_GetObjectItemCaseSensitive(root, "format");
  if (fmt && (!cJSON_IsString(fmt) || strcmp(fmt->valuestring, "hifecap-skeleton")))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: \"format\" is not \"hifecap-skeleton\"", label);
  const cJSON *ver = cJSON_GetObjectItemCaseSensitive(root, "version");
  if (ver && (!cJSON_IsNumber(ver) || ver->valuedouble != 1.0))
    HFC_FAIL_GOTO(rc, out, HFC_EUNSUPPORTED, "%s: unsupported skeleton version", label);
  const cJSON *joints = cJSON_GetObjectItemCaseSensitive(root, "joints");
  if (!cJSON_IsArray(joints)) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no \"joints\" array", label);
  int nj = cJSON_GetArraySize(joints);
  if (nj < 1) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no joints", label);
  if (nj > HFC_SKELDEF_MAX_JOINTS)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %d joints (at most %d)", label, nj,
                  HFC_SKELDEF_MAX_JOINTS);
  HFC_CHECK_GOTO(rc, skeldef_alloc((size_t)nj, &d), out);
  const cJSON *name = cJSON_GetObjectItemCaseSensitive(root, "name");
  if (cJSON_IsString(name)) snprintf(d->name, sizeof d->name, "%s", name->valuestring);
  for (int j = 0; j < nj; j++)
    HFC_CHECK_GOTO(rc, parse_joint(cJSON_GetArrayItem(joints, j), label, (size_t)j, d), out);
out:
  cJSON_Delete(root);
  if (rc < 0) {
    hfc_skeldef_free(d);
    return rc;
  }
  *out = d;
  return HFC_OK;
}

int hfc_skeldef_read(const char *path, hfc_skeldef **out) {
  uint8_t *buf = NULL;
  size_t n = 0;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, (size_t)64 << 20, &buf, &n));
  int rc = hfc_skeldef_parse(buf, n, path, out);
  free(buf);
  return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Writing */

typedef struct sbuf {
  char *s;
  size_t n, cap;
  int oom;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
#include <stdarg.h>
static void sb_printf(sbuf *b, const char *fmt, ...) {
  if (b->oom) return;
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    /* NULL + 0 is undefined behaviour: the first call (no buffer yet) only measures */
    int k = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
    va_end(ap);
    if (k < 0) {
      b->oom = 1;
      return;
    }
    if ((size_t)k < b->cap - b->n) {
      b->n += (size_t)k;
      return;
    }
    size_t cap = 2 * b->cap + (size_t)k + 64;
    char *s = realloc(b->s, cap);
    if (!s) {
      b->oom = 1;
      return;
    }
    b->s = s;
    b->cap = cap;
  }
}

static void sb_json_string(sbuf *b, const char *s) {
  sb_printf(b, "\"");
  for (; *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\')
      sb_printf(b, "\\%c", c);
    else if (c < 0x20)
      sb_printf(b, "\\u%04x", c);
    else
      sb_printf(b, "%c", c);
  }
  sb_printf(b, "\"");
}

static void sb_vec(sbuf *b, const double *v, int n) {
  sb_printf(b, "[");
  for (int k = 0; k < n; k++) sb_printf(b, "%s%.17g", k ? ", " : "", v[k]);
  sb_printf(b, "]");
}

int hfc_skeldef_encode(const hfc_skeldef *d, char **json) {
  *json = NULL;
  sbuf b = {NULL, 0, 0, 0};
  sb_printf(&b, "{\n  \"format\": \"hifecap-skeleton\",\n  \"version\": 1,\n  \"name\": ");
  sb_json_string(&b, d->name);
  sb_printf(&b, ",\n  \"joints\": [\n");
  for (size_t j = 0; j < d->n_joints; j++) {
    const hfc_skeldef_joint *J = &d->joints[j];
    sb_printf(&b, "    {\"name\": ");
    sb_json_string(&b, J->name);
    sb_printf(&b, ", \"parent\": ");
    if (J->parent < 0)
      sb_printf(&b, "null");
    else
      sb_json_string(&b, d->joints[J->parent].name);
    if (J->has_head) sb_printf(&b, ", \"head\": "), sb_vec(&b, J->head, 3);
    if (J->has_tail) sb_printf(&b, ", \"tail\": "), sb_vec(&b, J->tail, 3);
    if (J->has_rotation) sb_printf(&b, ", \"rotation\": "), sb_vec(&b, J->rotation, 9);
    sb_printf(&b, ", \"dofs\": [");
    for (uint32_t k = 0; k < J->n_dofs; k++) {
      const hfc_dof *f = &J->dofs[k];
      sb_printf(&b, "%s{\"axis\": ", k ? ", " : "");
      sb_vec(&b, f->axis, 3);
      if (isfinite(f->lo)) sb_printf(&b, ", \"lo\": %.17g", f->lo / DEG);
      if (isfinite(f->hi)) sb_printf(&b, ", \"hi\": %.17g", f->hi / DEG);
      sb_printf(&b, "}");
    }
    sb_printf(&b, "]}%s\n", j + 1 < d->n_joints ? "," : "");
  }
  sb_printf(&b, "  ]\n}\n");
  if (b.oom) {
    free(b.s);
    return hfc_error_set(HFC_ENOMEM, "skeleton: out of memory writing JSON");
  }
  *json = b.s;
  return HFC_OK;
}

int hfc_skeldef_write(const char *path, const hfc_skeldef *d) {
  char *s = NULL;
  HFC_FORWARD_IF_ERROR(hfc_skeldef_encode(d, &s));
  int rc = hfc_atomic_write_buffer(path, s, strlen(s));
  free(s);
  return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Conversions */

int hfc_skeldef_from_skeleton(const hfc_skeleton *s, const double *tails, const char *name,
                              hfc_skeldef **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(s->n_joints == 0, HFC_EINVAL, "skeleton: no joints");
  double *B = hfc_malloc_array(16 * s->n_joints, sizeof *B);
  if (!B) return HFC_ENOMEM;
  hfc_skeleton_rest_world(s, B);
  hfc_skeldef *d = NULL;
  int rc = skeldef_alloc(s->n_joints, &d);
  if (rc < 0) {
    free(B);
    return rc;
  }
  snprintf(d->name, sizeof d->name, "%s", name ? name : "");
  for (size_t j = 0; j < s->n_joints; j++) {
    hfc_skeldef_joint *J = &d->joints[j];
    memcpy(J->name, s->names[j], sizeof J->name);
    J->parent = s->parents[j];
    const double *M = B + 16 * j;
    for (int r = 0; r < 3; r++) {
      J->head[r] = M[4 * r + 3];
      for (int c = 0; c < 3; c++) J->rotation[3 * r + c] = M[4 * r + c];
    }
    J->has_head = J->has_rotation = 1;
    if (tails && !isnan(tails[3 * j])) {
      memcpy(J->tail, tails + 3 * j, sizeof J->tail);
      J->has_tail = 1;
    }
    uint32_t n = s->dof_offsets[j + 1] - s->dof_offsets[j];
    if (n > HFC_SKELDEF_MAX_DOFS) {
      rc = hfc_error_set(HFC_EUNSUPPORTED, "skeleton: joint '%s' has %u dofs (at most %d)",
                         J->name, n, HFC_SKELDEF_MAX_DOFS);
      break;
    }
    J->n_dofs = n;
    memcpy(J->dofs, s->dofs + s->dof_offsets[j], n * sizeof *J->dofs);
  }
  free(B);
  if (rc < 0) {
    hfc_skeldef_free(d);
    return rc;
  }
  *out = d;
  return HFC_OK;
}

int hfc_skeldef_to_skeleton(const hfc_skeldef *d, const char *label, hfc_skeleton *out,
                            double **tails) {
  memset(out, 0, sizeof *out);
  if (tails) *tails = NULL;
  size_t nd = 0;
  for (size_t j = 0; j < d->n_joints; j++) {
    HFC_RETURN_ERROR_IF(!d->joints[j].has_head, HFC_EINVAL,
                        "%s: joint '%s' has no position (give it in the joints file)", label,
                        d->joints[j].name);
    nd += d->joints[j].n_dofs;
  }
  double *B = hfc_malloc_array(16 * d->n_joints, sizeof *B);
  double *T = tails ? hfc_malloc_array(3 * d->n_joints, sizeof *T) : NULL;
  if (!B || (tails && !T)) {
    free(B);
    free(T);
    return HFC_ENOMEM;
  }
  int rc = hfc_skeleton_alloc(out, d->n_joints, nd);
  if (rc < 0) {
    free(B);
    free(T);
    return rc;
  }
  uint32_t off = 0;
  for (size_t j = 0; j < d->n_joints; j++) {
    const hfc_skeldef_joint *J = &d->joints[j];
    memcpy(out->names[j], J->name, sizeof J->name);
    out->parents[j] = J->parent;
    double *M = B + 16 * j;
    memset(M, 0, 16 * sizeof *M);
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) M[4 * r + c] = J->rotation[3 * r + c];
      M[4 * r + 3] = J->head[r];
    }
    M[15] = 1.0;
    double *L = out->rest_local + 16 * j;
    if (J->parent < 0) {
      memcpy(L, M, 16 * sizeof *L);
    } else {
      /* rest_local = B_p^-1 B_j with B_p = [R | h]: [R^T R_j | R^T (h_j - h)]. */
      const double *P = B + 16 * (size_t)J->parent;
      memset(L, 0, 16 * sizeof *L);
      for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
          double s = 0.0;
          for (int k = 0; k < 3; k++) s += P[4 * k + r] * M[4 * k + c];
          L[4 * r + c] = s;
        }
        double s = 0.0;
        for (int k = 0; k < 3; k++) s += P[4 * k + r] * (M[4 * k + 3] - P[4 * k + 3]);
        L[4 * r + 3] = s;
      }
      L[15] = 1.0;
    }
    out->dof_offsets[j] = off;
    for (uint32_t k = 0; k < J->n_dofs; k++) out->dofs[off + k] = J->dofs[k];
    off += J->n_dofs;
    if (T) {
      if (J->has_tail)
        memcpy(T + 3 * j, J->tail, 3 * sizeof *T);
      else
        T[3 * j] = T[3 * j + 1] = T[3 * j + 2] = NAN;
    }
  }
  out->dof_offsets[d->n_joints] = off;
  free(B);
  rc = hfc_skeleton_validate(out, label);
  if (rc < 0) {
    hfc_skeleton_clear(out);
    free(T);
    return rc;
  }
  if (tails) *tails = T;
  return HFC_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Built-in templates */

static const char *const MAKEHUMAN_RIGS[] = {"default", "default_no_toes", "cmu_mb", "game_engine"};

int hfc_skeldef_is_builtin(const char *name) {
  if (!strcmp(name, "body")) return 1;
  for (size_t i = 0; i < sizeof MAKEHUMAN_RIGS / sizeof *MAKEHUMAN_RIGS; i++)
    if (!strcmp(name, MAKEHUMAN_RIGS[i])) return 1;
  return 0;
}

/* The MakeHuman rig: frames and DOFs from hfc_makehuman_load, tails from the .mhskel. */
static int makehuman_template(const char *name, const char *dir, hfc_skeldef **out) {
  HFC_RETURN_ERROR_IF(!dir, HFC_EINVAL,
                      "skeleton %s: needs the MakeHuman asset folder (--makehuman DIR or "
                      "HFC_DATA_DIR)",
                      name);
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  HFC_FORWARD_IF_ERROR(hfc_makehuman_rig_from_name(name, &o.rig));
  o.expressions = 0;
  o.keypoints = 0;
  int rc = HFC_OK;
  hfc_character *c = NULL;
  hfc_mesh *base = NULL;
  uint8_t *buf = NULL;
  size_t n = 0;
  hfc_makehuman_skel *skel = NULL;
  double *tails = NULL;
  float *pos = NULL;
  char path[4096];
  HFC_CHECK_GOTO(rc, hfc_makehuman_load(dir, &o, &c), out);
  snprintf(path, sizeof path, "%s/mesh/base.obj", dir);
  HFC_CHECK_GOTO(rc, hfc_mesh_read(path, &base), out);
  snprintf(path, sizeof path, "%s/rigs/%s.mhskel", dir, name);
  HFC_CHECK_GOTO(rc, hfc_file_read_all(path, (size_t)64 << 20, &buf, &n), out);
  HFC_CHECK_GOTO(rc,
                 hfc_makehuman_skel_parse(buf, n, path, base->positions, base->n_vertices, &skel),
                 out);
  HFC_NEW_ARRAY(tails, 3 * c->skeleton.n_joints);
  if (!tails) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t j = 0; j < c->skeleton.n_joints; j++) {
    int32_t b = hfc_makehuman_skel_find(skel, c->skeleton.names[j]);
    for (int k = 0; k < 3; k++) tails[3 * j + k] = b >= 0 ? o.unit_scale * skel->tails[3 * b + k] : NAN;
  }
  HFC_CHECK_GOTO(rc, hfc_skeldef_from_skeleton(&c->skeleton, tails, name, out), out);
out:
  free(pos);
  free(tails);
  free(buf);
  hfc_makehuman_skel_free(skel);
  hfc_mesh_free(base);
  hfc_character_free(c);
  return rc;
}

int hfc_skeldef_builtin(const char *name, const char *makehuman_dir, hfc_skeldef **out) {
  *out = NULL;
  if (!strcmp(name, "body")) {
    const char *s = hfc_skeldef_body_json();
    return hfc_skeldef_parse(s, strlen(s), "built-in skeleton body", out);
  }
  for (size_t i = 0; i < sizeof MAKEHUMAN_RIGS / sizeof *MAKEHUMAN_RIGS; i++)
    if (!strcmp(name, MAKEHUMAN_RIGS[i])) return makehuman_template(name, makehuman_dir, out);
  return hfc_error_set(HFC_EINVAL,
                       "skeleton '%s': not a built-in template (body, cmu_mb, default, "
                       "default_no_toes, game_engine) or a .json file",
                       name);
}
