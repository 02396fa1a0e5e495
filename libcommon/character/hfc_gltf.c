/* glTF 2.0 character files (see hfc_gltf.h and docs/formats.md).
 *
 * Writer: the binary chunk is built first (one bufferView per array, 4-byte aligned), the JSON
 * beside it with cJSON; doubles go into the JSON as raw "%.17g" text so that strtod gives back the
 * same bits. Reader: the JSON is parsed with cJSON, every index and byte range is checked before
 * use, accessors are converted to float / uint32 arrays, and the node graph becomes our skeleton
 * (hfc_gltf.h). */
#include "character/hfc_gltf.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_image_io.h"

#define GLB_MAGIC 0x46546C67u /* "glTF" */
#define CHUNK_JSON 0x4E4F534Au
#define CHUNK_BIN 0x004E4942u

enum { CT_I8 = 5120, CT_U8 = 5121, CT_I16 = 5122, CT_U16 = 5123, CT_U32 = 5125, CT_F32 = 5126 };

/* ---- 4x4 row-major helpers ---- */

static void mat_identity(double *m) {
  memset(m, 0, 16 * sizeof *m);
  m[0] = m[5] = m[10] = m[15] = 1.0;
}

static void mat_mul(const double *a, const double *b, double *out) {
  double r[16];
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) {
      double s = 0.0;
      for (int k = 0; k < 4; k++) s += a[4 * i + k] * b[4 * k + j];
      r[4 * i + j] = s;
    }
  memcpy(out, r, sizeof r);
}

/* General inverse by cofactors; -1 when singular. */
static int mat_invert(const double *m, double *out) {
  double inv[16];
  inv[0] = m[5] * m[10] * m[15] - m[5] * m[11] * m[14] - m[9] * m[6] * m[15] + m[9] * m[7] * m[14] +
           m[13] * m[6] * m[11] - m[13] * m[7] * m[10];
  inv[4] = -m[4] * m[10] * m[15] + m[4] * m[11] * m[14] + m[8] * m[6] * m[15] -
           m[8] * m[7] * m[14] - m[12] * m[6] * m[11] + m[12] * m[7] * m[10];
  inv[8] = m[4] * m[9] * m[15] - m[4] * m[11] * m[13] - m[8] * m[5] * m[15] + m[8] * m[7] * m[13] +
           m[12] * m[5] * m[11] - m[12] * m[7] * m[9];
  inv[12] = -m[4] * m[9] * m[14] + m[4] * m[10] * m[13] + m[8] * m[5] * m[14] -
            m[8] * m[6] * m[13] - m[12] * m[5] * m[10] + m[12] * m[6] * m[9];
  inv[1] = -m[1] * m[10] * m[15] + m[1] * m[11] * m[14] + m[9] * m[2] * m[15] -
           m[9] * m[3] * m[14] - m[13] * m[2] * m[11] + m[13] * m[3] * m[10];
  inv[5] = m[0] * m[10] * m[15] - m[0] * m[11] * m[14] - m[8] * m[2] * m[15] + m[8] * m[3] * m[14] +
           m[12] * m[2] * m[11] - m[12] * m[3] * m[10];
  inv[9] = -m[0] * m[9] * m[15] + m[0] * m[11] * m[13] + m[8] * m[1] * m[15] - m[8] * m[3] * m[13] -
           m[12] * m[1] * m[11] + m[12] * m[3] * m[9];
  inv[13] = m[0] * m[9] * m[14] - m[0] * m[10] * m[13] - m[8] * m[1] * m[14] + m[8] * m[2] * m[13] +
            m[12] * m[1] * m[10] - m[12] * m[2] * m[9];
  inv[2] = m[1] * m[6] * m[15] - m[1] * m[7] * m[14] - m[5] * m[2] * m[15] + m[5] * m[3] * m[14] +
           m[13] * m[2] * m[7] - m[13] * m[3] * m[6];
  inv[6] = -m[0] * m[6] * m[15] + m[0] * m[7] * m[14] + m[4] * m[2] * m[15] - m[4] * m[3] * m[14] -
           m[12] * m[2] * m[7] + m[12] * m[3] * m[6];
  inv[10] = m[0] * m[5] * m[15] - m[0] * m[7] * m[13] - m[4] * m[1] * m[15] + m[4] * m[3] * m[13] +
            m[12] * m[1] * m[7] - m[12] * m[3] * m[5];
  inv[14] = -m[0] * m[5] * m[14] + m[0] * m[6] * m[13] + m[4] * m[1] * m[14] - m[4] * m[2] * m[13] -
            m[12] * m[1] * m[6] + m[12] * m[2] * m[5];
  inv[3] = -m[1] * m[6] * m[11] + m[1] * m[7] * m[10] + m[5] * m[2] * m[11] - m[5] * m[3] * m[10] -
           m[9] * m[2] * m[7] + m[9] * m[3] * m[6];
  inv[7] = m[0] * m[6] * m[11] - m[0] * m[7] * m[10] - m[4] * m[2] * m[11] + m[4] * m[3] * m[10] +
           m[8] * m[2] * m[7] - m[8] * m[3] * m[6];
  inv[11] = -m[0] * m[5] * m[11] + m[0] * m[7] * m[9] + m[4] * m[1] * m[11] - m[4] * m[3] * m[9] -
            m[8] * m[1] * m[7] + m[8] * m[3] * m[5];
  inv[15] = m[0] * m[5] * m[10] - m[0] * m[6] * m[9] - m[4] * m[1] * m[10] + m[4] * m[2] * m[9] +
            m[8] * m[1] * m[6] - m[8] * m[2] * m[5];
  double det = m[0] * inv[0] + m[1] * inv[4] + m[2] * inv[8] + m[3] * inv[12];
  double scale = 0.0;
  for (int i = 0; i < 16; i++) scale = fmax(scale, fabs(m[i]));
  if (!isfinite(det) || fabs(det) <= 1e-300 || fabs(det) < 1e-12 * pow(scale, 4)) return -1;
  for (int i = 0; i < 16; i++) out[i] = inv[i] / det;
  return 0;
}

static int mat_is_identity(const double *m) {
  static const double id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < 16; i++)
    if (m[i] != id[i]) return 0;
  return 1;
}

/* ---- growing byte buffer ---- */

typedef struct bytes {
  uint8_t *p;
  size_t n, cap;
} bytes;

static int bytes_reserve(bytes *b, size_t extra) {
  if (extra <= b->cap - b->n) return HFC_OK;
  size_t cap = b->cap ? b->cap : 65536;
  while (extra > cap - b->n) {
    if (cap > SIZE_MAX / 2) return hfc_error_set(HFC_ENOMEM, "glTF buffer too large");
    cap *= 2;
  }
  uint8_t *p = hfc_realloc_array(b->p, cap, 1);
  if (!p) return HFC_ENOMEM;
  b->p = p;
  b->cap = cap;
  return HFC_OK;
}

static int bytes_append(bytes *b, const void *d, size_t n) {
  HFC_FORWARD_IF_ERROR(bytes_reserve(b, n));
  if (n) memcpy(b->p + b->n, d, n);
  b->n += n;
  return HFC_OK;
}

static int bytes_pad4(bytes *b, uint8_t fill) {
  while (b->n % 4) HFC_FORWARD_IF_ERROR(bytes_append(b, &fill, 1));
  return HFC_OK;
}

/* ======================================================================================= */
/* Writer                                                                                   */
/* ======================================================================================= */

typedef struct writer {
  const char *label;
  bytes bin;
  cJSON *views;     /* borrowed from the document */
  cJSON *accessors; /* borrowed */
  int n_views, n_accessors;
} writer;

/* A double as JSON text that strtod turns back into the same bits; the infinities of DOF
 * limits (not JSON numbers) as the strings "Infinity" / "-Infinity". */
static cJSON *jdouble(double v) {
  if (isinf(v)) return cJSON_CreateString(v > 0 ? "Infinity" : "-Infinity");
  char s[40];
  snprintf(s, sizeof s, "%.17g", v);
  return cJSON_CreateRaw(s);
}

static int jadd(cJSON *obj, const char *key, cJSON *item) {
  if (!item) return hfc_error_set(HFC_ENOMEM, "out of memory building glTF JSON");
  if (!cJSON_AddItemToObject(obj, key, item)) {
    cJSON_Delete(item);
    return hfc_error_set(HFC_ENOMEM, "out of memory building glTF JSON");
  }
  return HFC_OK;
}

static int jpush(cJSON *arr, cJSON *item) {
  if (!item) return hfc_error_set(HFC_ENOMEM, "out of memory building glTF JSON");
  if (!cJSON_AddItemToArray(arr, item)) {
    cJSON_Delete(item);
    return hfc_error_set(HFC_ENOMEM, "out of memory building glTF JSON");
  }
  return HFC_OK;
}

static int jint(cJSON *obj, const char *key, double v) {
  return jadd(obj, key, cJSON_CreateNumber(v));
}

/* Appends n bytes as a new bufferView; *idx is its index. target 0: none. */
static int add_view(writer *w, const void *d, size_t n, int target, int *idx) {
  HFC_FORWARD_IF_ERROR(bytes_pad4(&w->bin, 0));
  size_t off = w->bin.n;
  HFC_FORWARD_IF_ERROR(bytes_append(&w->bin, d, n));
  cJSON *v = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jpush(w->views, v));
  HFC_FORWARD_IF_ERROR(jint(v, "buffer", 0));
  HFC_FORWARD_IF_ERROR(jint(v, "byteOffset", (double)off));
  HFC_FORWARD_IF_ERROR(jint(v, "byteLength", (double)n));
  if (target) HFC_FORWARD_IF_ERROR(jint(v, "target", target));
  *idx = w->n_views++;
  return HFC_OK;
}

static const char *type_name(int ncomp) {
  switch (ncomp) {
    case 1:
      return "SCALAR";
    case 2:
      return "VEC2";
    case 3:
      return "VEC3";
    case 4:
      return "VEC4";
    default:
      return "MAT4";
  }
}

/* A new accessor over view (or no view when view < 0); min/max for float data when mm. */
static int add_accessor(writer *w, int view, size_t byte_offset, int ct, size_t count, int ncomp,
                        int normalized, const float *mm_data, cJSON **acc_out, int *idx) {
  cJSON *a = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jpush(w->accessors, a));
  if (view >= 0) {
    HFC_FORWARD_IF_ERROR(jint(a, "bufferView", view));
    if (byte_offset) HFC_FORWARD_IF_ERROR(jint(a, "byteOffset", (double)byte_offset));
  }
  HFC_FORWARD_IF_ERROR(jint(a, "componentType", ct));
  if (normalized) HFC_FORWARD_IF_ERROR(jadd(a, "normalized", cJSON_CreateTrue()));
  HFC_FORWARD_IF_ERROR(jint(a, "count", (double)count));
  HFC_FORWARD_IF_ERROR(jadd(a, "type", cJSON_CreateString(type_name(ncomp))));
  if (mm_data && count > 0) {
    float lo[4], hi[4];
    for (int k = 0; k < ncomp; k++) lo[k] = hi[k] = mm_data[k];
    for (size_t i = 1; i < count; i++)
      for (int k = 0; k < ncomp; k++) {
        float v = mm_data[i * (size_t)ncomp + (size_t)k];
        lo[k] = v < lo[k] ? v : lo[k];
        hi[k] = v > hi[k] ? v : hi[k];
      }
    cJSON *jl = cJSON_CreateArray(), *jh = cJSON_CreateArray();
    HFC_FORWARD_IF_ERROR(jadd(a, "min", jl));
    HFC_FORWARD_IF_ERROR(jadd(a, "max", jh));
    for (int k = 0; k < ncomp; k++) {
      HFC_FORWARD_IF_ERROR(jpush(jl, jdouble(lo[k])));
      HFC_FORWARD_IF_ERROR(jpush(jh, jdouble(hi[k])));
    }
  }
  if (acc_out) *acc_out = a;
  *idx = w->n_accessors++;
  return HFC_OK;
}

/* Array data as a view plus accessor in one call. */
static int add_array(writer *w, const void *d, size_t count, int ct, int ncomp, int normalized,
                     int target, int minmax, int *idx) {
  size_t csize = ct == CT_F32 || ct == CT_U32 ? 4 : ct == CT_U16 || ct == CT_I16 ? 2 : 1;
  int view;
  HFC_FORWARD_IF_ERROR(add_view(w, d, count * (size_t)ncomp * csize, target, &view));
  return add_accessor(w, view, 0, ct, count, ncomp, normalized, minmax ? (const float *)d : NULL,
                      NULL, idx);
}

/* A raw hifecap array in extras: {"bufferView", "componentType": "f32"|"i32"|"u32", "count"}. */
static int add_raw(writer *w, cJSON *parent, const char *key, const void *d, size_t count,
                   const char *ct) {
  int view;
  HFC_FORWARD_IF_ERROR(add_view(w, d, count * 4, 0, &view));
  cJSON *o = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(parent, key, o));
  HFC_FORWARD_IF_ERROR(jint(o, "bufferView", view));
  HFC_FORWARD_IF_ERROR(jadd(o, "componentType", cJSON_CreateString(ct)));
  return jint(o, "count", (double)count);
}

static int uv_flip_exact(const float *uv, size_t n) {
  for (size_t i = 0; i < n; i++) {
    float v = uv[2 * i + 1];
    float f = (float)(1.0 - (double)v);
    float b = (float)(1.0 - (double)f);
    if (memcmp(&b, &v, sizeof v) != 0) return 0;
  }
  return 1;
}

static int write_mesh_extras(writer *w, const hfc_mesh *m, cJSON *hx) {
  cJSON *mx = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(hx, "mesh", mx));
  HFC_FORWARD_IF_ERROR(jadd(mx, "hasAlpha", cJSON_CreateBool(m->has_alpha)));
  int rc = HFC_OK;
  uint32_t *sizes = NULL;
  if (m->n_faces) {
    HFC_NEW_ARRAY(sizes, m->n_faces);
    if (!sizes) return HFC_ENOMEM;
    for (size_t f = 0; f < m->n_faces; f++) sizes[f] = hfc_mesh_face_size(m, f);
    rc = add_raw(w, mx, "faceSizes", sizes, m->n_faces, "u32");
    free(sizes);
    HFC_FORWARD_IF_ERROR(rc);
  }
  size_t nc = hfc_mesh_n_corners(m);
  if (m->uvs && !uv_flip_exact(m->uvs, m->n_vertices))
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "uvs", m->uvs, 2 * m->n_vertices, "f32"));
  if (m->n_texcoords)
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "texcoords", m->texcoords, 2 * m->n_texcoords, "f32"));
  if (m->face_texcoords)
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "faceTexcoords", m->face_texcoords, nc, "u32"));
  if (m->n_obj_normals)
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "objNormals", m->obj_normals, 3 * m->n_obj_normals, "f32"));
  if (m->face_normals)
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "faceNormals", m->face_normals, nc, "u32"));
  if (m->n_groups) {
    cJSON *g = cJSON_CreateArray();
    HFC_FORWARD_IF_ERROR(jadd(mx, "groups", g));
    for (size_t i = 0; i < m->n_groups; i++)
      HFC_FORWARD_IF_ERROR(jpush(g, cJSON_CreateString(m->group_names[i])));
    HFC_FORWARD_IF_ERROR(add_raw(w, mx, "faceGroups", m->face_groups, m->n_faces, "u32"));
  }
  return HFC_OK;
}

static int write_skeleton(writer *w, const hfc_character *c, cJSON *doc, cJSON *nodes, cJSON *hx,
                          int *skin_acc) {
  const hfc_skeleton *s = &c->skeleton;
  size_t nj = s->n_joints;
  int rc = HFC_OK;
  cJSON **jn = NULL;
  float *ibm = NULL;
  double *B = NULL;
  HFC_NEW_ARRAY(jn, nj);
  HFC_NEW_ARRAY(ibm, 16 * nj);
  HFC_NEW_ARRAY(B, 16 * nj);
  if (!jn || !ibm || !B) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  hfc_skeleton_rest_world(s, B);
  for (size_t j = 0; j < nj; j++) {
    cJSON *n = cJSON_CreateObject();
    HFC_CHECK_GOTO(rc, jpush(nodes, n), out);
    jn[j] = n;
    HFC_CHECK_GOTO(rc, jadd(n, "name", cJSON_CreateString(s->names[j])), out);
    cJSON *mat = cJSON_CreateArray();
    HFC_CHECK_GOTO(rc, jadd(n, "matrix", mat), out);
    for (int col = 0; col < 4; col++)
      for (int row = 0; row < 4; row++)
        HFC_CHECK_GOTO(rc, jpush(mat, jdouble(s->rest_local[16 * j + 4 * row + col])), out);
    if (j > 0) {
      cJSON *p = jn[s->parents[j]];
      cJSON *ch = cJSON_GetObjectItemCaseSensitive(p, "children");
      if (!ch) {
        ch = cJSON_CreateArray();
        HFC_CHECK_GOTO(rc, jadd(p, "children", ch), out);
      }
      HFC_CHECK_GOTO(rc, jpush(ch, cJSON_CreateNumber((double)(j + 1))), out);
    }
    double inv[16];
    if (mat_invert(B + 16 * j, inv) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: joint %s has a singular rest transform", w->label,
                    s->names[j]);
    for (int col = 0; col < 4; col++)
      for (int row = 0; row < 4; row++) ibm[16 * j + 4 * col + row] = (float)inv[4 * row + col];
  }
  HFC_CHECK_GOTO(rc, add_array(w, ibm, nj, CT_F32, 16, 0, 0, 0, skin_acc), out);
  /* skins[0] */
  cJSON *skins = cJSON_CreateArray(), *skin = cJSON_CreateObject(), *joints = cJSON_CreateArray();
  HFC_CHECK_GOTO(rc, jadd(doc, "skins", skins), out);
  HFC_CHECK_GOTO(rc, jpush(skins, skin), out);
  HFC_CHECK_GOTO(rc, jint(skin, "inverseBindMatrices", *skin_acc), out);
  HFC_CHECK_GOTO(rc, jint(skin, "skeleton", 1), out);
  HFC_CHECK_GOTO(rc, jadd(skin, "joints", joints), out);
  for (size_t j = 0; j < nj; j++)
    HFC_CHECK_GOTO(rc, jpush(joints, cJSON_CreateNumber((double)(j + 1))), out);
  /* DOFs */
  cJSON *sx = cJSON_CreateObject(), *offs = cJSON_CreateArray(), *dofs = cJSON_CreateArray();
  HFC_CHECK_GOTO(rc, jadd(hx, "skeleton", sx), out);
  HFC_CHECK_GOTO(rc, jadd(sx, "dofOffsets", offs), out);
  HFC_CHECK_GOTO(rc, jadd(sx, "dofs", dofs), out);
  for (size_t j = 0; j <= nj; j++)
    HFC_CHECK_GOTO(rc, jpush(offs, cJSON_CreateNumber(s->dof_offsets[j])), out);
  for (size_t d = 0; d < s->n_dofs; d++) {
    cJSON *a = cJSON_CreateArray();
    HFC_CHECK_GOTO(rc, jpush(dofs, a), out);
    for (int k = 0; k < 3; k++) HFC_CHECK_GOTO(rc, jpush(a, jdouble(s->dofs[d].axis[k])), out);
    HFC_CHECK_GOTO(rc, jpush(a, jdouble(s->dofs[d].lo)), out);
    HFC_CHECK_GOTO(rc, jpush(a, jdouble(s->dofs[d].hi)), out);
  }
out:
  free(jn);
  free(ibm);
  free(B);
  return rc;
}

/* glTF's 4-wide JOINTS_k / WEIGHTS_k sets from our fixed-width table (unused slot: 0 / 0). */
static int write_skin_attrs(writer *w, const hfc_character *c, cJSON *attrs) {
  size_t nv = c->mesh->n_vertices, K = c->n_influences, sets = (K + 3) / 4;
  int rc = HFC_OK;
  uint16_t *jt = NULL;
  float *wt = NULL;
  HFC_NEW_ARRAY(jt, 4 * nv);
  HFC_NEW_ARRAY(wt, 4 * nv);
  if (!jt || !wt) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
  for (size_t s = 0; s < sets; s++) {
    for (size_t i = 0; i < nv; i++)
      for (size_t k = 0; k < 4; k++) {
        size_t slot = 4 * s + k;
        int32_t j = slot < K ? c->skin_joints[i * K + slot] : -1;
        jt[4 * i + k] = j >= 0 ? (uint16_t)j : 0;
        wt[4 * i + k] = j >= 0 ? c->skin_weights[i * K + slot] : 0.0f;
      }
    char name[32];
    int idx;
    snprintf(name, sizeof name, "JOINTS_%zu", s);
    HFC_CHECK_GOTO(rc, add_array(w, jt, nv, CT_U16, 4, 0, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, name, idx), out);
    snprintf(name, sizeof name, "WEIGHTS_%zu", s);
    HFC_CHECK_GOTO(rc, add_array(w, wt, nv, CT_F32, 4, 0, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, name, idx), out);
  }
out:
  free(jt);
  free(wt);
  return rc;
}

/* Morph targets for viewers: a sparse accessor over the exact CSR views where the shape's
 * vertex list strictly increases (glTF requires it), a dense one otherwise. */
static int write_targets(writer *w, const hfc_character *c, cJSON *prim, cJSON *mesh, int view_vert,
                         int view_delta) {
  size_t nv = c->mesh->n_vertices;
  int rc = HFC_OK;
  float *dense = NULL;
  cJSON *targets = cJSON_CreateArray(), *weights = cJSON_CreateArray();
  cJSON *mx = cJSON_CreateObject(), *names = cJSON_CreateArray();
  HFC_FORWARD_IF_ERROR(jadd(prim, "targets", targets));
  HFC_FORWARD_IF_ERROR(jadd(mesh, "weights", weights));
  HFC_FORWARD_IF_ERROR(jadd(mesh, "extras", mx));
  HFC_FORWARD_IF_ERROR(jadd(mx, "targetNames", names));
  HFC_NEW_ARRAY(dense, 3 * nv);
  if (!dense) return HFC_ENOMEM;
  for (size_t b = 0; b < c->n_blendshapes; b++) {
    uint32_t e0 = c->blend_offsets[b], e1 = c->blend_offsets[b + 1];
    int increasing = 1;
    for (uint32_t e = e0 + 1; e < e1; e++)
      if (c->blend_vertices[e] <= c->blend_vertices[e - 1]) increasing = 0;
    memset(dense, 0, 3 * nv * sizeof *dense);
    for (uint32_t e = e0; e < e1; e++)
      for (int k = 0; k < 3; k++) dense[3 * c->blend_vertices[e] + k] += c->blend_deltas[3 * e + k];
    int idx;
    if (increasing) {
      cJSON *a;
      HFC_CHECK_GOTO(rc, add_accessor(w, -1, 0, CT_F32, nv, 3, 0, dense, &a, &idx), out);
      if (e1 > e0) {
        cJSON *sp = cJSON_CreateObject(), *si = cJSON_CreateObject(), *sv = cJSON_CreateObject();
        HFC_CHECK_GOTO(rc, jadd(a, "sparse", sp), out);
        HFC_CHECK_GOTO(rc, jint(sp, "count", e1 - e0), out);
        HFC_CHECK_GOTO(rc, jadd(sp, "indices", si), out);
        HFC_CHECK_GOTO(rc, jadd(sp, "values", sv), out);
        HFC_CHECK_GOTO(rc, jint(si, "bufferView", view_vert), out);
        HFC_CHECK_GOTO(rc, jint(si, "byteOffset", 4.0 * e0), out);
        HFC_CHECK_GOTO(rc, jint(si, "componentType", CT_U32), out);
        HFC_CHECK_GOTO(rc, jint(sv, "bufferView", view_delta), out);
        HFC_CHECK_GOTO(rc, jint(sv, "byteOffset", 12.0 * e0), out);
      }
    } else {
      HFC_CHECK_GOTO(rc, add_array(w, dense, nv, CT_F32, 3, 0, 34962, 1, &idx), out);
    }
    cJSON *t = cJSON_CreateObject();
    HFC_CHECK_GOTO(rc, jpush(targets, t), out);
    HFC_CHECK_GOTO(rc, jint(t, "POSITION", idx), out);
    HFC_CHECK_GOTO(rc, jpush(weights, cJSON_CreateNumber(0)), out);
    HFC_CHECK_GOTO(rc, jpush(names, cJSON_CreateString(c->blend_names[b])), out);
  }
out:
  free(dense);
  return rc;
}

static int write_texture(writer *w, const hfc_character *c, cJSON *doc, cJSON *prim) {
  uint8_t *png;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_image_encode_png(c->texture, w->label, &png, &n));
  int view;
  int rc = add_view(w, png, n, 0, &view);
  free(png);
  HFC_FORWARD_IF_ERROR(rc);
  cJSON *images = cJSON_CreateArray(), *img = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(doc, "images", images));
  HFC_FORWARD_IF_ERROR(jpush(images, img));
  HFC_FORWARD_IF_ERROR(jint(img, "bufferView", view));
  HFC_FORWARD_IF_ERROR(jadd(img, "mimeType", cJSON_CreateString("image/png")));
  cJSON *samplers = cJSON_CreateArray(), *smp = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(doc, "samplers", samplers));
  HFC_FORWARD_IF_ERROR(jpush(samplers, smp));
  HFC_FORWARD_IF_ERROR(jint(smp, "magFilter", 9729));
  HFC_FORWARD_IF_ERROR(jint(smp, "minFilter", 9987));
  cJSON *textures = cJSON_CreateArray(), *tex = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(doc, "textures", textures));
  HFC_FORWARD_IF_ERROR(jpush(textures, tex));
  HFC_FORWARD_IF_ERROR(jint(tex, "source", 0));
  HFC_FORWARD_IF_ERROR(jint(tex, "sampler", 0));
  cJSON *mats = cJSON_CreateArray(), *mat = cJSON_CreateObject(), *pbr = cJSON_CreateObject();
  cJSON *bct = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(doc, "materials", mats));
  HFC_FORWARD_IF_ERROR(jpush(mats, mat));
  HFC_FORWARD_IF_ERROR(jadd(mat, "name", cJSON_CreateString("albedo")));
  HFC_FORWARD_IF_ERROR(jadd(mat, "pbrMetallicRoughness", pbr));
  HFC_FORWARD_IF_ERROR(jadd(pbr, "baseColorTexture", bct));
  HFC_FORWARD_IF_ERROR(jint(bct, "index", 0));
  HFC_FORWARD_IF_ERROR(jint(pbr, "metallicFactor", 0));
  HFC_FORWARD_IF_ERROR(jint(pbr, "roughnessFactor", 1));
  return jint(prim, "material", 0);
}

static int write_extras_data(writer *w, const hfc_character *c, cJSON *hx, int *view_vert,
                             int *view_delta) {
  size_t nv = c->mesh->n_vertices;
  cJSON *sk = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(hx, "skin", sk));
  HFC_FORWARD_IF_ERROR(jint(sk, "influences", (double)c->n_influences));
  if (c->n_influences) {
    HFC_FORWARD_IF_ERROR(add_raw(w, sk, "joints", c->skin_joints, nv * c->n_influences, "i32"));
    HFC_FORWARD_IF_ERROR(add_raw(w, sk, "weights", c->skin_weights, nv * c->n_influences, "f32"));
  }
  if (c->n_nodes) {
    cJSON *g = cJSON_CreateObject();
    size_t ne = c->graph_edge_offsets[c->n_nodes];
    HFC_FORWARD_IF_ERROR(jadd(hx, "graph", g));
    HFC_FORWARD_IF_ERROR(jint(g, "count", (double)c->n_nodes));
    HFC_FORWARD_IF_ERROR(add_raw(w, g, "nodes", c->graph_nodes, 3 * c->n_nodes, "f32"));
    HFC_FORWARD_IF_ERROR(add_raw(w, g, "radius", c->graph_radius, c->n_nodes, "f32"));
    HFC_FORWARD_IF_ERROR(
        add_raw(w, g, "edgeOffsets", c->graph_edge_offsets, c->n_nodes + 1, "u32"));
    HFC_FORWARD_IF_ERROR(add_raw(w, g, "edges", c->graph_edges, ne, "u32"));
    HFC_FORWARD_IF_ERROR(jint(g, "vertexNodeSlots", (double)c->n_vertex_nodes));
    if (c->n_vertex_nodes) {
      HFC_FORWARD_IF_ERROR(
          add_raw(w, g, "vertexNodes", c->vertex_nodes, nv * c->n_vertex_nodes, "i32"));
      HFC_FORWARD_IF_ERROR(add_raw(w, g, "vertexNodeWeights", c->vertex_node_weights,
                                   nv * c->n_vertex_nodes, "f32"));
    }
  }
  if (c->n_landmarks) {
    cJSON *ls = cJSON_CreateArray();
    HFC_FORWARD_IF_ERROR(jadd(hx, "landmarks", ls));
    for (size_t l = 0; l < c->n_landmarks; l++) {
      cJSON *o = cJSON_CreateObject(), *off = cJSON_CreateArray();
      HFC_FORWARD_IF_ERROR(jpush(ls, o));
      HFC_FORWARD_IF_ERROR(jadd(o, "name", cJSON_CreateString(c->landmark_names[l])));
      HFC_FORWARD_IF_ERROR(jint(o, "joint", c->landmark_joints[l]));
      HFC_FORWARD_IF_ERROR(jadd(o, "offset", off));
      for (int k = 0; k < 3; k++)
        HFC_FORWARD_IF_ERROR(jpush(off, jdouble(c->landmark_offsets[3 * l + k])));
    }
  }
  if (c->n_blendshapes) {
    cJSON *b = cJSON_CreateObject();
    size_t ne = c->blend_offsets[c->n_blendshapes];
    HFC_FORWARD_IF_ERROR(jadd(hx, "blendshapes", b));
    HFC_FORWARD_IF_ERROR(add_raw(w, b, "offsets", c->blend_offsets, c->n_blendshapes + 1, "u32"));
    HFC_FORWARD_IF_ERROR(add_raw(w, b, "vertices", c->blend_vertices, ne, "u32"));
    *view_vert = w->n_views - 1;
    HFC_FORWARD_IF_ERROR(add_raw(w, b, "deltas", c->blend_deltas, 3 * ne, "f32"));
    *view_delta = w->n_views - 1;
  }
  return HFC_OK;
}

/* Builds the JSON document and the binary blob (w->bin). *doc_out: caller cJSON_Deletes. */
static int build(writer *w, const hfc_character *c, cJSON **doc_out) {
  const hfc_mesh *m = c->mesh;
  size_t nv = m->n_vertices;
  int rc = HFC_OK;
  hfc_mesh *tri = NULL;
  float *uvf = NULL;
  cJSON *doc = cJSON_CreateObject();
  if (!doc) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", w->label);
  cJSON *asset = cJSON_CreateObject(), *ax = cJSON_CreateObject(), *hx = cJSON_CreateObject();
  HFC_CHECK_GOTO(rc, jadd(doc, "asset", asset), out);
  HFC_CHECK_GOTO(rc, jadd(asset, "version", cJSON_CreateString("2.0")), out);
  HFC_CHECK_GOTO(rc, jadd(asset, "generator", cJSON_CreateString("hifecap hfc_gltf")), out);
  HFC_CHECK_GOTO(rc, jadd(asset, "extras", ax), out);
  HFC_CHECK_GOTO(rc, jadd(ax, "hifecap", hx), out);
  HFC_CHECK_GOTO(rc, jint(hx, "version", HFC_GLTF_FORMAT_VERSION), out);
  HFC_CHECK_GOTO(rc, jadd(hx, "name", cJSON_CreateString(c->name)), out);
  HFC_CHECK_GOTO(rc, jint(doc, "scene", 0), out);
  cJSON *scenes = cJSON_CreateArray(), *scene = cJSON_CreateObject(), *sn = cJSON_CreateArray();
  HFC_CHECK_GOTO(rc, jadd(doc, "scenes", scenes), out);
  HFC_CHECK_GOTO(rc, jpush(scenes, scene), out);
  HFC_CHECK_GOTO(rc, jadd(scene, "name", cJSON_CreateString(c->name)), out);
  HFC_CHECK_GOTO(rc, jadd(scene, "nodes", sn), out);
  HFC_CHECK_GOTO(rc, jpush(sn, cJSON_CreateNumber(0)), out);
  HFC_CHECK_GOTO(rc, jpush(sn, cJSON_CreateNumber(1)), out);
  cJSON *nodes = cJSON_CreateArray(), *mnode = cJSON_CreateObject();
  HFC_CHECK_GOTO(rc, jadd(doc, "nodes", nodes), out);
  HFC_CHECK_GOTO(rc, jpush(nodes, mnode), out);
  HFC_CHECK_GOTO(rc, jadd(mnode, "name", cJSON_CreateString(c->name)), out);
  HFC_CHECK_GOTO(rc, jint(mnode, "mesh", 0), out);
  HFC_CHECK_GOTO(rc, jint(mnode, "skin", 0), out);
  cJSON *meshes = cJSON_CreateArray(), *mesh = cJSON_CreateObject();
  cJSON *prims = cJSON_CreateArray(), *prim = cJSON_CreateObject(), *attrs = cJSON_CreateObject();
  HFC_CHECK_GOTO(rc, jadd(doc, "meshes", meshes), out);
  HFC_CHECK_GOTO(rc, jpush(meshes, mesh), out);
  HFC_CHECK_GOTO(rc, jadd(mesh, "name", cJSON_CreateString(c->name)), out);
  HFC_CHECK_GOTO(rc, jadd(mesh, "primitives", prims), out);
  HFC_CHECK_GOTO(rc, jpush(prims, prim), out);
  HFC_CHECK_GOTO(rc, jadd(prim, "attributes", attrs), out);
  w->views = cJSON_CreateArray();
  HFC_CHECK_GOTO(rc, jadd(doc, "bufferViews", w->views), out);
  w->accessors = cJSON_CreateArray();
  HFC_CHECK_GOTO(rc, jadd(doc, "accessors", w->accessors), out);

  int idx;
  HFC_CHECK_GOTO(rc, add_array(w, m->positions, nv, CT_F32, 3, 0, 34962, 1, &idx), out);
  HFC_CHECK_GOTO(rc, jint(attrs, "POSITION", idx), out);
  if (m->normals) {
    HFC_CHECK_GOTO(rc, add_array(w, m->normals, nv, CT_F32, 3, 0, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, "NORMAL", idx), out);
  }
  if (m->uvs) {
    /* glTF puts the texture origin top-left; our uvs are OBJ / PLY style (v up). */
    HFC_NEW_ARRAY(uvf, 2 * nv);
    if (!uvf) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", w->label);
    for (size_t i = 0; i < nv; i++) {
      uvf[2 * i] = m->uvs[2 * i];
      uvf[2 * i + 1] = (float)(1.0 - (double)m->uvs[2 * i + 1]);
    }
    HFC_CHECK_GOTO(rc, add_array(w, uvf, nv, CT_F32, 2, 0, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, "TEXCOORD_0", idx), out);
  }
  if (m->colors) {
    HFC_CHECK_GOTO(rc, add_array(w, m->colors, nv, CT_U8, 4, 1, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, "COLOR_0", idx), out);
  }
  if (c->rigidity) {
    HFC_CHECK_GOTO(rc, add_array(w, c->rigidity, nv, CT_F32, 1, 0, 34962, 0, &idx), out);
    HFC_CHECK_GOTO(rc, jint(attrs, "_RIGIDITY", idx), out);
  }
  HFC_CHECK_GOTO(rc, write_skin_attrs(w, c, attrs), out);
  if (m->n_faces) {
    HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(m, &tri), out);
    HFC_CHECK_GOTO(
        rc, add_array(w, tri->face_vertices, hfc_mesh_n_corners(tri), CT_U32, 1, 0, 34963, 0, &idx),
        out);
    HFC_CHECK_GOTO(rc, jint(prim, "indices", idx), out);
    HFC_CHECK_GOTO(rc, jint(prim, "mode", 4), out);
  } else {
    HFC_CHECK_GOTO(rc, jint(prim, "mode", 0), out);
  }
  int skin_acc;
  HFC_CHECK_GOTO(rc, write_skeleton(w, c, doc, nodes, hx, &skin_acc), out);
  HFC_CHECK_GOTO(rc, write_mesh_extras(w, m, hx), out);
  int view_vert = -1, view_delta = -1;
  HFC_CHECK_GOTO(rc, write_extras_data(w, c, hx, &view_vert, &view_delta), out);
  if (c->n_blendshapes)
    HFC_CHECK_GOTO(rc, write_targets(w, c, prim, mesh, view_vert, view_delta), out);
  if (c->texture) HFC_CHECK_GOTO(rc, write_texture(w, c, doc, prim), out);
  HFC_CHECK_GOTO(rc, bytes_pad4(&w->bin, 0), out);
  *doc_out = doc;
  doc = NULL;
out:
  cJSON_Delete(doc);
  hfc_mesh_free(tri);
  free(uvf);
  return rc;
}

static int add_buffer_entry(cJSON *doc, size_t n, const char *uri) {
  cJSON *bufs = cJSON_CreateArray(), *b = cJSON_CreateObject();
  HFC_FORWARD_IF_ERROR(jadd(doc, "buffers", bufs));
  HFC_FORWARD_IF_ERROR(jpush(bufs, b));
  HFC_FORWARD_IF_ERROR(jint(b, "byteLength", (double)n));
  if (uri) HFC_FORWARD_IF_ERROR(jadd(b, "uri", cJSON_CreateString(uri)));
  return HFC_OK;
}

static void put_u32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static int encode(const hfc_character *c, const char *label, const char *bin_uri, char **json_out,
                  bytes *bin_out) {
  HFC_FORWARD_IF_ERROR(hfc_character_validate(c, label));
  HFC_RETURN_ERROR_IF(c->skeleton.n_joints == 0 || c->n_influences == 0, HFC_EINVAL,
                      "%s: hifecap writes skinned characters only (no joints or skin table)",
                      label);
  HFC_RETURN_ERROR_IF(c->skeleton.n_joints > 65535, HFC_ERANGE,
                      "%s: %zu joints, more than glTF's 16-bit JOINTS_0 holds", label,
                      c->skeleton.n_joints);
  writer w;
  memset(&w, 0, sizeof w);
  w.label = label;
  cJSON *doc = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, build(&w, c, &doc), out);
  HFC_CHECK_GOTO(rc, add_buffer_entry(doc, w.bin.n, bin_uri), out);
  *json_out = cJSON_PrintUnformatted(doc);
  if (!*json_out) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  *bin_out = w.bin;
  w.bin.p = NULL;
out:
  cJSON_Delete(doc);
  free(w.bin.p);
  return rc;
}

int hfc_gltf_encode_glb(const hfc_character *c, const char *label, uint8_t **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  char *json = NULL;
  bytes bin = {0}, glb = {0};
  int rc;
  HFC_CHECK_GOTO(rc, encode(c, label, NULL, &json, &bin), out);
  size_t jl = strlen(json), jpad = (4 - jl % 4) % 4;
  size_t total = 12 + 8 + jl + jpad + 8 + bin.n;
  if (total > UINT32_MAX)
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: %zu bytes, more than a GLB file holds (4 GiB)", label,
                  total);
  HFC_CHECK_GOTO(rc, bytes_reserve(&glb, total), out);
  uint8_t h[12];
  put_u32(h, GLB_MAGIC);
  put_u32(h + 4, 2);
  put_u32(h + 8, (uint32_t)total);
  HFC_CHECK_GOTO(rc, bytes_append(&glb, h, 12), out);
  put_u32(h, (uint32_t)(jl + jpad));
  put_u32(h + 4, CHUNK_JSON);
  HFC_CHECK_GOTO(rc, bytes_append(&glb, h, 8), out);
  HFC_CHECK_GOTO(rc, bytes_append(&glb, json, jl), out);
  HFC_CHECK_GOTO(rc, bytes_pad4(&glb, ' '), out);
  put_u32(h, (uint32_t)bin.n);
  put_u32(h + 4, CHUNK_BIN);
  HFC_CHECK_GOTO(rc, bytes_append(&glb, h, 8), out);
  HFC_CHECK_GOTO(rc, bytes_append(&glb, bin.p, bin.n), out);
  *buf = glb.p;
  *n = glb.n;
  glb.p = NULL;
out:
  free(json);
  free(bin.p);
  free(glb.p);
  return rc;
}

static int ends_with_ci(const char *s, const char *suffix) {
  size_t a = strlen(s), b = strlen(suffix);
  if (a < b) return 0;
  for (size_t i = 0; i < b; i++) {
    char x = s[a - b + i], y = suffix[i];
    if (x >= 'A' && x <= 'Z') x = (char)(x - 'A' + 'a');
    if (x != y) return 0;
  }
  return 1;
}

int hfc_gltf_write(const char *path, const hfc_character *c) {
  if (!ends_with_ci(path, ".gltf")) {
    uint8_t *buf;
    size_t n;
    HFC_FORWARD_IF_ERROR(hfc_gltf_encode_glb(c, path, &buf, &n));
    int rc = hfc_atomic_write_buffer(path, buf, n);
    free(buf);
    return rc;
  }
  /* <stem>.bin beside the .gltf, referenced by its base name. */
  size_t pl = strlen(path);
  char *bin_path = hfc_malloc_array(pl + 1, 1);
  if (!bin_path) return HFC_ENOMEM;
  memcpy(bin_path, path, pl - 5);
  memcpy(bin_path + pl - 5, ".bin", 5);
  const char *slash = strrchr(bin_path, '/');
  const char *uri = slash ? slash + 1 : bin_path;
  char *json = NULL;
  bytes bin = {0};
  int rc;
  HFC_CHECK_GOTO(rc, encode(c, path, uri, &json, &bin), out);
  HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(bin_path, bin.p, bin.n), out);
  HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(path, json, strlen(json)), out);
out:
  free(bin_path);
  free(json);
  free(bin.p);
  return rc;
}

/* ======================================================================================= */
/* Reader                                                                                   */
/* ======================================================================================= */

typedef struct gbuffer {
  const uint8_t *data; /* borrowed from the input or from owned */
  size_t n;
  uint8_t *owned; /* external file or decoded data: URI */
} gbuffer;

typedef struct reader {
  const char *label;
  const char *base_dir;
  cJSON *doc;
  const cJSON *nodes, *accessors, *views, *meshes;
  gbuffer *buffers;
  size_t n_buffers;
  const uint8_t *glb_bin;
  size_t glb_bin_n;
  int ours; /* asset.extras.hifecap present */
  const cJSON *hx;
  /* cJSON arrays are linked lists: index them once (borrowed items; arrays freed at the end). */
  const cJSON **node_at, **acc_at, **view_at;
  size_t total_bytes; /* all buffers together, bounds counts of accessors without data */
} reader;

/* The largest skin we accept: name checks are quadratic, and real rigs have < 1000 joints. */
#define MAX_JOINTS 16384

/* cJSON_ArrayForEach also walks an object's members, while jcount() counts only arrays: every
 * loop here uses this one, so that a loop never visits more items than were counted. */
#define JSON_ARRAY_FOR_EACH(v, arr) \
  for ((v) = cJSON_IsArray(arr) ? (arr)->child : NULL; (v) != NULL; (v) = (v)->next)

static int index_array(const cJSON *arr, const cJSON ***out) {
  size_t n = arr && cJSON_IsArray(arr) ? (size_t)cJSON_GetArraySize(arr) : 0;
  *out = hfc_malloc_array(n ? n : 1, sizeof **out);
  if (!*out) return HFC_ENOMEM;
  size_t i = 0;
  const cJSON *v;
  if (n) {
    JSON_ARRAY_FOR_EACH(v, arr) { (*out)[i++] = v; }
  }
  return HFC_OK;
}

static size_t jcount(const cJSON *arr) {
  return cJSON_IsArray(arr) ? (size_t)cJSON_GetArraySize(arr) : 0;
}

/* Optional non-negative integer member (<= 2^53); dflt when absent. */
static int jsize(const reader *r, const cJSON *o, const char *key, size_t dflt, size_t *out,
                 const char *what, size_t what_i) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!v) {
    *out = dflt;
    return HFC_OK;
  }
  double d = cJSON_IsNumber(v) ? v->valuedouble : -1.0;
  HFC_RETURN_ERROR_IF(!(d >= 0.0 && d <= 9007199254740992.0 && d == floor(d)), HFC_EFORMAT,
                      "%s: %s %zu: %s is not a non-negative integer", r->label, what, what_i, key);
  *out = (size_t)d;
  return HFC_OK;
}

/* Required index into an array of n items. */
static int jindex(const reader *r, const cJSON *o, const char *key, size_t n, size_t *out,
                  const char *what, size_t what_i) {
  HFC_RETURN_ERROR_IF(!cJSON_GetObjectItemCaseSensitive(o, key), HFC_EFORMAT,
                      "%s: %s %zu has no %s", r->label, what, what_i, key);
  HFC_FORWARD_IF_ERROR(jsize(r, o, key, 0, out, what, what_i));
  HFC_RETURN_ERROR_IF(*out >= n, HFC_ERANGE, "%s: %s %zu: %s %zu out of range (%zu)", r->label,
                      what, what_i, key, *out, n);
  return HFC_OK;
}

static int jnumber_val(const cJSON *v, double *out) {
  if (cJSON_IsNumber(v)) {
    *out = v->valuedouble;
    return isfinite(*out) ? 0 : -1;
  }
  if (cJSON_IsString(v) && !strcmp(v->valuestring, "Infinity")) {
    *out = INFINITY;
    return 0;
  }
  if (cJSON_IsString(v) && !strcmp(v->valuestring, "-Infinity")) {
    *out = -INFINITY;
    return 0;
  }
  return -1;
}

/* n finite numbers from a JSON array member. */
static int jdoubles(const reader *r, const cJSON *o, const char *key, double *out, int n,
                    const char *what, size_t what_i) {
  const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, key);
  HFC_RETURN_ERROR_IF(jcount(a) != (size_t)n, HFC_EFORMAT, "%s: %s %zu: %s needs %d numbers",
                      r->label, what, what_i, key, n);
  int i = 0;
  const cJSON *v;
  JSON_ARRAY_FOR_EACH(v, a) {
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(v) || !isfinite(v->valuedouble), HFC_ERANGE,
                        "%s: %s %zu: %s has a non-finite or non-numeric value", r->label, what,
                        what_i, key);
    out[i++] = v->valuedouble;
  }
  return HFC_OK;
}

static int b64val(int ch) {
  if (ch >= 'A' && ch <= 'Z') return ch - 'A';
  if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
  if (ch >= '0' && ch <= '9') return ch - '0' + 52;
  if (ch == '+' || ch == '-') return 62;
  if (ch == '/' || ch == '_') return 63;
  return -1;
}

/* Resolves a buffer or image uri: data: URI (base64) or a file relative to base_dir. */
static int load_uri(const reader *r, const char *uri, uint8_t **out, size_t *n, const char *what,
                    size_t what_i) {
  *out = NULL;
  *n = 0;
  if (!strncmp(uri, "data:", 5)) {
    const char *comma = strchr(uri, ',');
    HFC_RETURN_ERROR_IF(!comma || (size_t)(comma - uri) < 12 || strncmp(comma - 7, ";base64", 7),
                        HFC_EUNSUPPORTED, "%s: %s %zu: data URI is not base64", r->label, what,
                        what_i);
    const char *s = comma + 1;
    size_t len = strlen(s);
    uint8_t *b = hfc_malloc_array(len / 4 * 3 + 3, 1);
    if (!b) return HFC_ENOMEM;
    size_t k = 0;
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = 0; i < len; i++) {
      if (s[i] == '=') break;
      int v = b64val((unsigned char)s[i]);
      if (v < 0) {
        free(b);
        return hfc_error_set(HFC_EFORMAT, "%s: %s %zu: bad base64 in data URI", r->label, what,
                             what_i);
      }
      acc = (acc << 6) | (uint32_t)v;
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        b[k++] = (uint8_t)(acc >> bits);
      }
    }
    *out = b;
    *n = k;
    return HFC_OK;
  }
  HFC_RETURN_ERROR_IF(!r->base_dir, HFC_EUNSUPPORTED,
                      "%s: %s %zu: external file \"%s\" not allowed here", r->label, what, what_i,
                      uri);
  HFC_RETURN_ERROR_IF(strstr(uri, "://") != NULL, HFC_EUNSUPPORTED,
                      "%s: %s %zu: remote URI \"%s\" not supported", r->label, what, what_i, uri);
  size_t bl = strlen(r->base_dir), ul = strlen(uri);
  char *p = hfc_malloc_array(bl + ul + 2, 1);
  if (!p) return HFC_ENOMEM;
  /* Percent-decoding of the common escapes (%20 and friends). */
  size_t k = 0;
  if (bl) {
    memcpy(p, r->base_dir, bl);
    k = bl;
    p[k++] = '/';
  }
  for (size_t i = 0; i < ul; i++) {
    unsigned hi, lo;
    if (uri[i] == '%' && i + 2 < ul && sscanf(uri + i + 1, "%1x%1x", &hi, &lo) == 2) {
      p[k++] = (char)(hi * 16 + lo);
      i += 2;
    } else {
      p[k++] = uri[i];
    }
  }
  p[k] = 0;
  int rc = hfc_file_read_all(p, HFC_FILE_NO_LIMIT, out, n);
  free(p);
  return rc;
}

static int load_buffers(reader *r) {
  const cJSON *bufs = cJSON_GetObjectItemCaseSensitive(r->doc, "buffers");
  r->n_buffers = jcount(bufs);
  if (!r->n_buffers) return HFC_OK;
  HFC_NEW_ZEROED(r->buffers, r->n_buffers);
  if (!r->buffers) return HFC_ENOMEM;
  size_t i = 0;
  const cJSON *b;
  JSON_ARRAY_FOR_EACH(b, bufs) {
    size_t len;
    HFC_FORWARD_IF_ERROR(jsize(r, b, "byteLength", 0, &len, "buffer", i));
    const cJSON *uri = cJSON_GetObjectItemCaseSensitive(b, "uri");
    gbuffer *g = &r->buffers[i];
    if (cJSON_IsString(uri)) {
      HFC_FORWARD_IF_ERROR(load_uri(r, uri->valuestring, &g->owned, &g->n, "buffer", i));
      g->data = g->owned;
    } else {
      HFC_RETURN_ERROR_IF(i != 0 || !r->glb_bin, HFC_EFORMAT,
                          "%s: buffer %zu has no uri and there is no GLB binary chunk", r->label,
                          i);
      g->data = r->glb_bin;
      g->n = r->glb_bin_n;
    }
    HFC_RETURN_ERROR_IF(g->n < len, HFC_EFORMAT,
                        "%s: buffer %zu has %zu bytes, less than its byteLength %zu", r->label, i,
                        g->n, len);
    g->n = len;
    r->total_bytes += len;
    i++;
  }
  return HFC_OK;
}

/* Bytes of bufferView v, bounds-checked; *stride 0 when not given. */
static int view_bytes(const reader *r, size_t v, const uint8_t **p, size_t *n, size_t *stride) {
  size_t nv = jcount(r->views);
  HFC_RETURN_ERROR_IF(v >= nv, HFC_ERANGE, "%s: bufferView %zu out of range (%zu)", r->label, v,
                      nv);
  const cJSON *o = r->view_at[v];
  size_t buf, off, len, st;
  HFC_FORWARD_IF_ERROR(jindex(r, o, "buffer", r->n_buffers, &buf, "bufferView", v));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "byteOffset", 0, &off, "bufferView", v));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "byteLength", 0, &len, "bufferView", v));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "byteStride", 0, &st, "bufferView", v));
  const gbuffer *g = &r->buffers[buf];
  HFC_RETURN_ERROR_IF(off > g->n || len > g->n - off, HFC_ERANGE,
                      "%s: bufferView %zu (bytes %zu + %zu) reaches beyond buffer %zu (%zu bytes)",
                      r->label, v, off, len, buf, g->n);
  HFC_RETURN_ERROR_IF(st != 0 && (st < 4 || st > 252), HFC_EFORMAT,
                      "%s: bufferView %zu: byteStride %zu outside 4..252", r->label, v, st);
  *p = g->data + off;
  *n = len;
  if (stride) *stride = st;
  return HFC_OK;
}

static size_t ct_size(int ct) {
  switch (ct) {
    case CT_I8:
    case CT_U8:
      return 1;
    case CT_I16:
    case CT_U16:
      return 2;
    case CT_U32:
    case CT_F32:
      return 4;
  }
  return 0;
}

static int ncomp_of(const char *t) {
  static const struct {
    const char *name;
    int n;
  } T[] = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4},
           {"MAT2", 4},   {"MAT3", 9}, {"MAT4", 16}};
  for (size_t i = 0; i < sizeof T / sizeof T[0]; i++)
    if (!strcmp(t, T[i].name)) return T[i].n;
  return 0;
}

static double comp_value(const uint8_t *p, int ct, int normalized) {
  switch (ct) {
    case CT_I8: {
      int8_t v;
      memcpy(&v, p, 1);
      return normalized ? fmax(v / 127.0, -1.0) : v;
    }
    case CT_U8:
      return normalized ? p[0] / 255.0 : p[0];
    case CT_I16: {
      int16_t v;
      memcpy(&v, p, 2);
      return normalized ? fmax(v / 32767.0, -1.0) : v;
    }
    case CT_U16: {
      uint16_t v;
      memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case CT_U32: {
      uint32_t v;
      memcpy(&v, p, 4);
      return normalized ? v / 4294967295.0 : v;
    }
    default: {
      float v;
      memcpy(&v, p, 4);
      return v;
    }
  }
}

/* Element range [p, p + stride * (count - 1) + elem) inside [base, base + n)? */
static int range_ok(size_t off, size_t stride, size_t count, size_t elem, size_t n) {
  if (count == 0) return off <= n;
  size_t span;
  if (__builtin_mul_overflow(stride, count - 1, &span)) return 0;
  if (__builtin_add_overflow(span, elem, &span)) return 0;
  if (__builtin_add_overflow(span, off, &span)) return 0;
  return span <= n;
}

/* Accessor a as doubles [count * want] (caller frees), converted from any component type,
 * sparse substitution applied, every value checked finite. want 0 accepts any type. */
static int acc_read(const reader *r, size_t a, int want, double **out, size_t *count, int *ct_out) {
  *out = NULL;
  size_t na = jcount(r->accessors);
  HFC_RETURN_ERROR_IF(a >= na, HFC_ERANGE, "%s: accessor %zu out of range (%zu)", r->label, a, na);
  const cJSON *o = r->acc_at[a];
  size_t n, off, ctz;
  HFC_FORWARD_IF_ERROR(jsize(r, o, "count", 0, &n, "accessor", a));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "byteOffset", 0, &off, "accessor", a));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "componentType", 0, &ctz, "accessor", a));
  int ct = (int)ctz;
  size_t cs = ct_size(ct);
  HFC_RETURN_ERROR_IF(cs == 0, HFC_EFORMAT, "%s: accessor %zu: bad componentType %zu", r->label, a,
                      ctz);
  const cJSON *t = cJSON_GetObjectItemCaseSensitive(o, "type");
  int nc = cJSON_IsString(t) ? ncomp_of(t->valuestring) : 0;
  HFC_RETURN_ERROR_IF(nc == 0, HFC_EFORMAT, "%s: accessor %zu: bad type", r->label, a);
  HFC_RETURN_ERROR_IF(want && nc != want, HFC_EFORMAT,
                      "%s: accessor %zu has %d components, expected %d", r->label, a, nc, want);
  int norm = cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(o, "normalized"));
  HFC_RETURN_ERROR_IF(n > HFC_ALLOC_LIMIT / 8 / (size_t)nc || n > r->total_bytes + 1024, HFC_ERANGE,
                      "%s: accessor %zu: count %zu exceeds the file's data", r->label, a, n);
  double *v = hfc_calloc_array(n * (size_t)nc, sizeof *v);
  if (!v) return HFC_ENOMEM;
  int rc = HFC_OK;
  size_t elem = cs * (size_t)nc;
  if (cJSON_GetObjectItemCaseSensitive(o, "bufferView")) {
    size_t vi, vn, st;
    const uint8_t *p;
    HFC_CHECK_GOTO(rc, jsize(r, o, "bufferView", 0, &vi, "accessor", a), out);
    HFC_CHECK_GOTO(rc, view_bytes(r, vi, &p, &vn, &st), out);
    size_t stride = st ? st : elem;
    if (!range_ok(off, stride, n, elem, vn))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                    "%s: accessor %zu (offset %zu, %zu elements of %zu bytes) reaches beyond "
                    "bufferView %zu (%zu bytes)",
                    r->label, a, off, n, stride, vi, vn);
    for (size_t i = 0; i < n; i++)
      for (int k = 0; k < nc; k++)
        v[i * (size_t)nc + (size_t)k] = comp_value(p + off + i * stride + (size_t)k * cs, ct, norm);
  }
  const cJSON *sp = cJSON_GetObjectItemCaseSensitive(o, "sparse");
  if (sp) {
    size_t sc;
    HFC_CHECK_GOTO(rc, jsize(r, sp, "count", 0, &sc, "accessor", a), out);
    const cJSON *si = cJSON_GetObjectItemCaseSensitive(sp, "indices");
    const cJSON *sv = cJSON_GetObjectItemCaseSensitive(sp, "values");
    if (!si || !sv)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: accessor %zu: sparse without indices or values",
                    r->label, a);
    size_t iv, ioff, ictz, vv, voff, in, vn;
    const uint8_t *ip, *vp;
    HFC_CHECK_GOTO(rc, jsize(r, si, "bufferView", SIZE_MAX, &iv, "accessor", a), out);
    HFC_CHECK_GOTO(rc, jsize(r, si, "byteOffset", 0, &ioff, "accessor", a), out);
    HFC_CHECK_GOTO(rc, jsize(r, si, "componentType", 0, &ictz, "accessor", a), out);
    HFC_CHECK_GOTO(rc, jsize(r, sv, "bufferView", SIZE_MAX, &vv, "accessor", a), out);
    HFC_CHECK_GOTO(rc, jsize(r, sv, "byteOffset", 0, &voff, "accessor", a), out);
    HFC_CHECK_GOTO(rc, view_bytes(r, iv, &ip, &in, NULL), out);
    HFC_CHECK_GOTO(rc, view_bytes(r, vv, &vp, &vn, NULL), out);
    int ict = (int)ictz;
    if (ict != CT_U8 && ict != CT_U16 && ict != CT_U32)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: accessor %zu: bad sparse index type", r->label, a);
    size_t ics = ct_size(ict);
    if (!range_ok(ioff, ics, sc, ics, in) || !range_ok(voff, elem, sc, elem, vn))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: accessor %zu: sparse data reaches beyond its view",
                    r->label, a);
    for (size_t e = 0; e < sc; e++) {
      size_t idx = (size_t)comp_value(ip + ioff + e * ics, ict, 0);
      if (idx >= n)
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: accessor %zu: sparse index %zu out of range",
                      r->label, a, idx);
      for (int k = 0; k < nc; k++)
        v[idx * (size_t)nc + (size_t)k] =
            comp_value(vp + voff + e * elem + (size_t)k * cs, ct, norm);
    }
  }
  for (size_t i = 0; i < n * (size_t)nc; i++)
    if (!isfinite(v[i]))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: accessor %zu has a non-finite value (NaN or inf)",
                    r->label, a);
  *out = v;
  v = NULL;
  *count = n;
  if (ct_out) *ct_out = ct;
out:
  free(v);
  return rc;
}

/* Float accessor copied bit for bit when it is plain float32 (our files), converted otherwise. */
static int acc_floats(const reader *r, size_t a, int want, float **out, size_t *count) {
  double *d;
  int ct;
  HFC_FORWARD_IF_ERROR(acc_read(r, a, want, &d, count, &ct));
  size_t n = *count * (size_t)want;
  float *f = hfc_malloc_array(n, sizeof *f);
  if (!f) {
    free(d);
    return HFC_ENOMEM;
  }
  for (size_t i = 0; i < n; i++) f[i] = (float)d[i]; /* float -> double -> float is exact */
  free(d);
  *out = f;
  return HFC_OK;
}

/* A raw hifecap extras array of exactly `count` 4-byte items (count checked by the caller). */
static int raw_read(const reader *r, const cJSON *parent, const char *key, size_t count,
                    const char *ct, void **out) {
  *out = NULL;
  const cJSON *o = cJSON_GetObjectItemCaseSensitive(parent, key);
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(o), HFC_EFORMAT, "%s: hifecap extras: %s missing", r->label,
                      key);
  size_t v, n;
  HFC_FORWARD_IF_ERROR(jsize(r, o, "bufferView", SIZE_MAX, &v, "hifecap array", 0));
  HFC_FORWARD_IF_ERROR(jsize(r, o, "count", 0, &n, "hifecap array", 0));
  const cJSON *t = cJSON_GetObjectItemCaseSensitive(o, "componentType");
  HFC_RETURN_ERROR_IF(!cJSON_IsString(t) || strcmp(t->valuestring, ct) || n != count, HFC_EFORMAT,
                      "%s: hifecap extras: %s is not %zu %s values", r->label, key, count, ct);
  const uint8_t *p;
  size_t vn;
  HFC_FORWARD_IF_ERROR(view_bytes(r, v, &p, &vn, NULL));
  HFC_RETURN_ERROR_IF(vn / 4 < count, HFC_ERANGE,
                      "%s: hifecap extras: %s needs %zu bytes, bufferView %zu has %zu", r->label,
                      key, 4 * count, v, vn);
  void *b = hfc_malloc_array(count, 4);
  if (!b) return HFC_ENOMEM;
  if (count) memcpy(b, p, 4 * count);
  *out = b;
  return HFC_OK;
}

/* ---- node graph ---- */

typedef struct scene_graph {
  size_t n;
  int64_t *parent; /* [n], -1 for roots */
  size_t *depth;   /* [n], 0 for roots */
  double *local;   /* [16 n] row-major */
  double *world;   /* [16 n] */
} scene_graph;

static void graph_free(scene_graph *g) {
  free(g->parent);
  free(g->depth);
  free(g->local);
  free(g->world);
}

static void quat_to_mat(const double q[4], double *m) {
  double x = q[0], y = q[1], z = q[2], w = q[3];
  double l = sqrt(x * x + y * y + z * z + w * w);
  if (l > 0) x /= l, y /= l, z /= l, w /= l;
  mat_identity(m);
  m[0] = 1 - 2 * (y * y + z * z);
  m[1] = 2 * (x * y - z * w);
  m[2] = 2 * (x * z + y * w);
  m[4] = 2 * (x * y + z * w);
  m[5] = 1 - 2 * (x * x + z * z);
  m[6] = 2 * (y * z - x * w);
  m[8] = 2 * (x * z - y * w);
  m[9] = 2 * (y * z + x * w);
  m[10] = 1 - 2 * (x * x + y * y);
}

static int node_local(const reader *r, const cJSON *o, size_t i, double *m) {
  if (cJSON_GetObjectItemCaseSensitive(o, "matrix")) {
    double c[16];
    HFC_FORWARD_IF_ERROR(jdoubles(r, o, "matrix", c, 16, "node", i));
    for (int row = 0; row < 4; row++)
      for (int col = 0; col < 4; col++) m[4 * row + col] = c[4 * col + row];
    return HFC_OK;
  }
  double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
  if (cJSON_GetObjectItemCaseSensitive(o, "translation"))
    HFC_FORWARD_IF_ERROR(jdoubles(r, o, "translation", t, 3, "node", i));
  if (cJSON_GetObjectItemCaseSensitive(o, "rotation"))
    HFC_FORWARD_IF_ERROR(jdoubles(r, o, "rotation", q, 4, "node", i));
  if (cJSON_GetObjectItemCaseSensitive(o, "scale"))
    HFC_FORWARD_IF_ERROR(jdoubles(r, o, "scale", s, 3, "node", i));
  quat_to_mat(q, m);
  for (int row = 0; row < 3; row++) {
    for (int col = 0; col < 3; col++) m[4 * row + col] *= s[col];
    m[4 * row + 3] = t[row];
  }
  return HFC_OK;
}

static int build_graph(const reader *r, scene_graph *g) {
  memset(g, 0, sizeof *g);
  g->n = jcount(r->nodes);
  size_t n = g->n;
  HFC_NEW_ARRAY(g->parent, n);
  HFC_NEW_ARRAY(g->depth, n);
  HFC_NEW_ARRAY(g->local, 16 * n);
  HFC_NEW_ARRAY(g->world, 16 * n);
  uint8_t *state = hfc_calloc_array(n, 1);
  size_t *stack = hfc_malloc_array(n, sizeof *stack);
  int rc = HFC_OK;
  if (!g->parent || !g->depth || !g->local || !g->world || !state || !stack)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
  for (size_t i = 0; i < n; i++) g->parent[i] = -1;
  size_t i = 0;
  const cJSON *o;
  JSON_ARRAY_FOR_EACH(o, r->nodes) {
    HFC_CHECK_GOTO(rc, node_local(r, o, i, g->local + 16 * i), out);
    const cJSON *ch = cJSON_GetObjectItemCaseSensitive(o, "children"), *c;
    JSON_ARRAY_FOR_EACH(c, ch) {
      double d = cJSON_IsNumber(c) ? c->valuedouble : -1.0;
      if (!(d >= 0 && d < (double)n && d == floor(d)))
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: node %zu has a child index out of range (%zu)",
                      r->label, i, n);
      size_t k = (size_t)d;
      if (k == i)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: node graph has a cycle through node %zu", r->label,
                      i);
      if (g->parent[k] >= 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: node %zu has two parents (%lld and %zu)", r->label,
                      k, (long long)g->parent[k], i);
      g->parent[k] = (int64_t)i;
    }
    i++;
  }
  /* World transforms: walk up to a finished node (or a root), then down; a node met again on the
   * way up closes a cycle. state 0 new, 1 on the current path, 2 done. */
  for (size_t s = 0; s < n; s++) {
    size_t top = 0;
    int64_t k = (int64_t)s;
    while (k >= 0 && state[k] != 2) {
      if (state[k] == 1)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: node graph has a cycle through node %lld",
                      r->label, (long long)k);
      state[k] = 1;
      stack[top++] = (size_t)k;
      k = g->parent[k];
    }
    while (top) {
      size_t q = stack[--top];
      if (g->parent[q] < 0) {
        memcpy(g->world + 16 * q, g->local + 16 * q, 16 * sizeof(double));
        g->depth[q] = 0;
      } else {
        mat_mul(g->world + 16 * g->parent[q], g->local + 16 * q, g->world + 16 * q);
        g->depth[q] = g->depth[g->parent[q]] + 1;
      }
      state[q] = 2;
    }
  }
out:
  free(state);
  free(stack);
  return rc;
}

/* ---- mesh ---- */

typedef struct prim_data {
  size_t nv, ni;
  float *pos, *nrm, *uv, *rig;
  uint8_t *col;
  uint32_t *idx;
  uint32_t *joints[8];
  float *weights[8];
  int n_sets;
  size_t n_targets;
  float **targets; /* [n_targets] dense deltas [3 nv] */
} prim_data;

static void prim_free(prim_data *p) {
  free(p->pos);
  free(p->nrm);
  free(p->uv);
  free(p->rig);
  free(p->col);
  free(p->idx);
  for (int k = 0; k < 8; k++) {
    free(p->joints[k]);
    free(p->weights[k]);
  }
  for (size_t t = 0; t < p->n_targets; t++) free(p->targets[t]);
  free(p->targets);
}

static int attr_index(const reader *r, const cJSON *attrs, const char *name, size_t *idx,
                      size_t prim_i) {
  const cJSON *a = cJSON_GetObjectItemCaseSensitive(attrs, name);
  if (!a) return 0;
  HFC_FORWARD_IF_ERROR(jsize(r, attrs, name, 0, idx, "primitive", prim_i));
  return 1;
}

static int read_primitive(const reader *r, const cJSON *prim, size_t pi, prim_data *p) {
  memset(p, 0, sizeof *p);
  const cJSON *attrs = cJSON_GetObjectItemCaseSensitive(prim, "attributes");
  size_t mode, a, n;
  HFC_FORWARD_IF_ERROR(jsize(r, prim, "mode", 4, &mode, "primitive", pi));
  HFC_RETURN_ERROR_IF(mode != 4 && mode != 0, HFC_EUNSUPPORTED,
                      "%s: primitive %zu has mode %zu (only triangles and points are supported)",
                      r->label, pi, mode);
  int has;
  HFC_FORWARD_IF_ERROR(has = attr_index(r, attrs, "POSITION", &a, pi));
  HFC_RETURN_ERROR_IF(!has, HFC_EFORMAT, "%s: primitive %zu has no POSITION", r->label, pi);
  HFC_FORWARD_IF_ERROR(acc_floats(r, a, 3, &p->pos, &p->nv));
  HFC_RETURN_ERROR_IF(p->nv > HFC_MESH_MAX_COUNT, HFC_ERANGE, "%s: too many vertices", r->label);
  struct {
    const char *name;
    int nc;
    float **dst;
  } fl[] = {{"NORMAL", 3, &p->nrm}, {"TEXCOORD_0", 2, &p->uv}, {"_RIGIDITY", 1, &p->rig}};
  for (size_t k = 0; k < 3; k++) {
    HFC_FORWARD_IF_ERROR(has = attr_index(r, attrs, fl[k].name, &a, pi));
    if (!has) continue;
    HFC_FORWARD_IF_ERROR(acc_floats(r, a, fl[k].nc, fl[k].dst, &n));
    HFC_RETURN_ERROR_IF(n != p->nv, HFC_EMISMATCH,
                        "%s: primitive %zu: %s has %zu items for %zu vertices", r->label, pi,
                        fl[k].name, n, p->nv);
  }
  HFC_FORWARD_IF_ERROR(has = attr_index(r, attrs, "COLOR_0", &a, pi));
  if (has) {
    double *d;
    int ct;
    HFC_FORWARD_IF_ERROR(acc_read(r, a, 0, &d, &n, &ct));
    const cJSON *ao = r->acc_at[a];
    int nc = ncomp_of(cJSON_GetObjectItemCaseSensitive(ao, "type")->valuestring);
    if (n != p->nv || (nc != 3 && nc != 4)) {
      free(d);
      return hfc_error_set(HFC_EMISMATCH, "%s: primitive %zu: COLOR_0 is not VEC3/VEC4 per vertex",
                           r->label, pi);
    }
    p->col = hfc_malloc_array(4 * n, 1);
    if (!p->col) {
      free(d);
      return HFC_ENOMEM;
    }
    for (size_t i = 0; i < n; i++)
      for (int k = 0; k < 4; k++) {
        double v = k < nc ? d[i * (size_t)nc + (size_t)k] : 1.0;
        v = v < 0 ? 0 : v > 1 ? 1 : v;
        p->col[4 * i + (size_t)k] = (uint8_t)lrint(v * 255.0);
      }
    free(d);
  }
  for (int s = 0; s < 8; s++) {
    char jn[16], wn[16];
    snprintf(jn, sizeof jn, "JOINTS_%d", s);
    snprintf(wn, sizeof wn, "WEIGHTS_%d", s);
    size_t aj, aw;
    int hj, hw;
    HFC_FORWARD_IF_ERROR(hj = attr_index(r, attrs, jn, &aj, pi));
    HFC_FORWARD_IF_ERROR(hw = attr_index(r, attrs, wn, &aw, pi));
    if (!hj && !hw) break;
    HFC_RETURN_ERROR_IF(!hj || !hw, HFC_EFORMAT, "%s: primitive %zu has %s without %s", r->label,
                        pi, hj ? jn : wn, hj ? wn : jn);
    double *d;
    int ct;
    HFC_FORWARD_IF_ERROR(acc_read(r, aj, 4, &d, &n, &ct));
    if (n != p->nv || (ct != CT_U8 && ct != CT_U16)) {
      free(d);
      return hfc_error_set(HFC_EFORMAT,
                           "%s: primitive %zu: %s must be unsigned byte/short, one per vertex",
                           r->label, pi, jn);
    }
    p->joints[s] = hfc_malloc_array(4 * n, sizeof(uint32_t));
    if (!p->joints[s]) {
      free(d);
      return HFC_ENOMEM;
    }
    for (size_t i = 0; i < 4 * n; i++) p->joints[s][i] = (uint32_t)d[i];
    free(d);
    HFC_FORWARD_IF_ERROR(acc_floats(r, aw, 4, &p->weights[s], &n));
    HFC_RETURN_ERROR_IF(n != p->nv, HFC_EMISMATCH, "%s: primitive %zu: %s count %zu != %zu",
                        r->label, pi, wn, n, p->nv);
    p->n_sets = s + 1;
  }
  if (cJSON_GetObjectItemCaseSensitive(prim, "indices")) {
    HFC_FORWARD_IF_ERROR(jsize(r, prim, "indices", 0, &a, "primitive", pi));
    double *d;
    int ct;
    HFC_FORWARD_IF_ERROR(acc_read(r, a, 1, &d, &p->ni, &ct));
    p->idx = hfc_malloc_array(p->ni, sizeof(uint32_t));
    if (!p->idx) {
      free(d);
      return HFC_ENOMEM;
    }
    for (size_t i = 0; i < p->ni; i++) {
      if (d[i] >= (double)p->nv || d[i] < 0) {
        double bad = d[i];
        free(d);
        return hfc_error_set(HFC_ERANGE,
                             "%s: primitive %zu: index %.0f out of range (%zu "
                             "vertices)",
                             r->label, pi, bad, p->nv);
      }
      p->idx[i] = (uint32_t)d[i];
    }
    free(d);
  } else if (mode == 4) {
    p->ni = p->nv;
    p->idx = hfc_malloc_array(p->ni, sizeof(uint32_t));
    if (!p->idx) return HFC_ENOMEM;
    for (size_t i = 0; i < p->ni; i++) p->idx[i] = (uint32_t)i;
  }
  if (mode == 0) {
    free(p->idx);
    p->idx = NULL;
    p->ni = 0;
  }
  HFC_RETURN_ERROR_IF(p->ni % 3, HFC_EFORMAT, "%s: primitive %zu: %zu indices, not triangles",
                      r->label, pi, p->ni);
  const cJSON *targets = cJSON_GetObjectItemCaseSensitive(prim, "targets"), *t;
  p->n_targets = jcount(targets);
  if (p->n_targets) {
    HFC_NEW_ZEROED(p->targets, p->n_targets);
    if (!p->targets) return HFC_ENOMEM;
    size_t ti = 0;
    JSON_ARRAY_FOR_EACH(t, targets) {
      HFC_FORWARD_IF_ERROR(has = attr_index(r, t, "POSITION", &a, pi));
      if (has) {
        HFC_FORWARD_IF_ERROR(acc_floats(r, a, 3, &p->targets[ti], &n));
        HFC_RETURN_ERROR_IF(n != p->nv, HFC_EMISMATCH,
                            "%s: primitive %zu: morph target %zu has %zu items for %zu vertices",
                            r->label, pi, ti, n, p->nv);
      } else {
        HFC_NEW_ZEROED(p->targets[ti], 3 * p->nv);
        if (!p->targets[ti]) return HFC_ENOMEM;
      }
      ti++;
    }
  }
  return HFC_OK;
}

/* ---- skeleton ---- */

static void set_name(char *dst, const char *src, size_t idx, const char *prefix) {
  if (src && *src)
    snprintf(dst, HFC_CHARACTER_NAME_MAX, "%s", src);
  else
    snprintf(dst, HFC_CHARACTER_NAME_MAX, "%s%zu", prefix, idx);
}

static const char *node_name(const reader *r, size_t node) {
  const cJSON *nm = cJSON_GetObjectItemCaseSensitive(r->node_at[node], "name");
  return cJSON_IsString(nm) ? nm->valuestring : NULL;
}

/* Builds the skeleton from skin `skin` and the mesh node's world X. *jmap receives, for each skin
 * joint s, its index in our order (caller frees). */
static int read_skeleton(const reader *r, const scene_graph *g, const cJSON *skin, const double *X,
                         hfc_character *c, int32_t **jmap_out) {
  *jmap_out = NULL;
  const cJSON *joints = cJSON_GetObjectItemCaseSensitive(skin, "joints");
  size_t ns = jcount(joints);
  HFC_RETURN_ERROR_IF(ns == 0, HFC_EFORMAT, "%s: skin has no joints", r->label);
  HFC_RETURN_ERROR_IF(ns >= MAX_JOINTS, HFC_ERANGE, "%s: skin has %zu joints (limit %d)", r->label,
                      ns, MAX_JOINTS - 1);
  int rc = HFC_OK;
  size_t *sk_node = NULL, *order = NULL, *chain = NULL;
  int64_t *jparent = NULL, *is_joint = NULL;
  int32_t *pos = NULL;
  double *B = NULL, *ibm = NULL;
  size_t nj = ns + 1; /* room for an inserted root */
  HFC_NEW_ARRAY(sk_node, ns);
  HFC_NEW_ARRAY(jparent, nj);
  HFC_NEW_ARRAY(order, nj);
  HFC_NEW_ARRAY(chain, nj);
  HFC_NEW_ARRAY(pos, nj);
  HFC_NEW_ARRAY(B, 16 * nj);
  HFC_NEW_ARRAY(is_joint, g->n + 1);
  if (!sk_node || !jparent || !order || !chain || !pos || !B || !is_joint)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
  for (size_t i = 0; i < g->n; i++) is_joint[i] = -1;
  size_t s = 0;
  const cJSON *v;
  JSON_ARRAY_FOR_EACH(v, joints) {
    double d = cJSON_IsNumber(v) ? v->valuedouble : -1.0;
    if (!(d >= 0 && d < (double)g->n && d == floor(d)))
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: skin joint %zu: node index out of range (%zu)",
                    r->label, s, g->n);
    sk_node[s] = (size_t)d;
    if (is_joint[sk_node[s]] >= 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: skin lists node %zu twice", r->label, sk_node[s]);
    is_joint[sk_node[s]] = (int64_t)s;
    s++;
  }
  /* Inverse bind matrices -> B_s = X * inverse(IBM_s). */
  if (cJSON_GetObjectItemCaseSensitive(skin, "inverseBindMatrices")) {
    size_t a, n;
    HFC_CHECK_GOTO(rc, jsize(r, skin, "inverseBindMatrices", 0, &a, "skin", 0), out);
    HFC_CHECK_GOTO(rc, acc_read(r, a, 16, &ibm, &n, NULL), out);
    if (n < ns)
      HFC_FAIL_GOTO(rc, out, HFC_EMISMATCH, "%s: skin has %zu inverse bind matrices for %zu joints",
                    r->label, n, ns);
  }
  for (s = 0; s < ns; s++) {
    double m[16], inv[16];
    if (ibm) {
      for (int row = 0; row < 4; row++)
        for (int col = 0; col < 4; col++) m[4 * row + col] = ibm[16 * s + 4 * col + row];
    } else {
      mat_identity(m);
    }
    if (mat_invert(m, inv) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: inverse bind matrix of joint %zu is singular",
                    r->label, s);
    mat_mul(X, inv, B + 16 * s);
    B[16 * s + 12] = B[16 * s + 13] = B[16 * s + 14] = 0.0;
    B[16 * s + 15] = 1.0;
  }
  /* Parent joint: nearest ancestor node that is a joint. */
  size_t n_roots = 0, root_s = 0;
  for (s = 0; s < ns; s++) {
    int64_t p = g->parent[sk_node[s]];
    while (p >= 0 && is_joint[p] < 0) p = g->parent[p];
    jparent[s] = p >= 0 ? is_joint[p] : -1;
    if (jparent[s] < 0) n_roots++, root_s = s;
  }
  size_t total = ns;
  int64_t anc = -1;
  if (n_roots > 1) {
    /* Nearest common ancestor of all roots (lowest common ancestor folded over the roots, each
     * step climbing the deeper node), else a synthetic identity root. No root is an ancestor of
     * another, so the result is a strict ancestor of each. */
    int first = 1;
    for (s = 0; s < ns; s++) {
      if (jparent[s] >= 0) continue;
      int64_t a = (int64_t)sk_node[s];
      if (first) {
        anc = g->parent[a];
        first = 0;
        continue;
      }
      int64_t b2 = anc;
      while (a >= 0 && b2 >= 0 && a != b2) {
        if (g->depth[a] >= g->depth[b2])
          a = g->parent[a];
        else
          b2 = g->parent[b2];
      }
      anc = a >= 0 && a == b2 ? a : -1;
      if (anc < 0) break;
    }
    if (anc >= 0)
      memcpy(B + 16 * ns, g->world + 16 * anc, 16 * sizeof(double));
    else
      mat_identity(B + 16 * ns);
    jparent[ns] = -1;
    for (s = 0; s < ns; s++)
      if (jparent[s] < 0) jparent[s] = (int64_t)ns;
    total = ns + 1;
    root_s = ns;
  }
  /* Parents first, skin order kept where it allows: emit each joint after its ancestors. */
  for (s = 0; s < total; s++) pos[s] = -1;
  size_t k = 0;
  pos[root_s] = 0;
  order[k++] = root_s;
  for (size_t s0 = 0; s0 < total; s0++) {
    size_t top = 0;
    int64_t q = (int64_t)s0;
    while (q >= 0 && pos[q] < 0) {
      chain[top++] = (size_t)q;
      q = jparent[q];
    }
    while (top) {
      size_t e = chain[--top];
      pos[e] = (int32_t)k;
      order[k++] = e;
    }
  }
  hfc_skeleton *sk = &c->skeleton;
  HFC_CHECK_GOTO(rc, hfc_skeleton_alloc(sk, total, 3 * total), out);
  for (k = 0; k < total; k++) {
    size_t e = order[k];
    int64_t pe = jparent[e];
    sk->parents[k] = pe < 0 ? -1 : pos[pe];
    if (e == ns)
      set_name(sk->names[k], anc >= 0 ? node_name(r, (size_t)anc) : "hfc_root", (size_t)anc,
               "node_");
    else
      set_name(sk->names[k], node_name(r, sk_node[e]), sk_node[e], "node_");
    double *L = sk->rest_local + 16 * k;
    if (pe < 0) {
      memcpy(L, B + 16 * e, 16 * sizeof(double));
    } else {
      double pinv[16];
      if (mat_invert(B + 16 * pe, pinv) < 0)
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: joint %s has a singular bind transform", r->label,
                      sk->names[sk->parents[k]]);
      mat_mul(pinv, B + 16 * e, L);
    }
    /* Rounding leaves ~1e-17 in the projective row; the contract wants it exact. */
    L[12] = L[13] = L[14] = 0.0;
    L[15] = 1.0;
    sk->dof_offsets[k + 1] = (uint32_t)(3 * (k + 1));
    for (int d = 0; d < 3; d++) {
      hfc_dof *f = &sk->dofs[3 * k + (size_t)d];
      f->axis[0] = d == 0, f->axis[1] = d == 1, f->axis[2] = d == 2;
      f->lo = -INFINITY;
      f->hi = INFINITY;
    }
  }
  /* Unique names: a clash (or a truncation that made one) takes the joint-index form; a file that
   * still clashes fails validation instead of looping here. */
  for (k = 1; k < total; k++)
    for (size_t q = 0; q < k; q++)
      if (!strcmp(sk->names[k], sk->names[q])) {
        snprintf(sk->names[k], HFC_CHARACTER_NAME_MAX, "joint_%zu", k);
        break;
      }
  *jmap_out = pos;
  pos = NULL;
out:
  free(sk_node);
  free(order);
  free(chain);
  free(jparent);
  free(is_joint);
  free(pos);
  free(B);
  free(ibm);
  return rc;
}

static int check_csr(const reader *r, const uint32_t *off, size_t n, const char *what) {
  HFC_RETURN_ERROR_IF(off[0] != 0, HFC_EFORMAT, "%s: hifecap extras: %s offsets do not start at 0",
                      r->label, what);
  for (size_t k = 0; k < n; k++)
    HFC_RETURN_ERROR_IF(off[k + 1] < off[k], HFC_EFORMAT,
                        "%s: hifecap extras: %s offsets decrease at %zu", r->label, what, k);
  return HFC_OK;
}

/* Our own files: DOFs, rest_local (exact node matrices) and the rest of the extras. */
static int read_hifecap_extras(const reader *r, const cJSON *skin, hfc_character *c) {
  const cJSON *hx = r->hx;
  hfc_skeleton *sk = &c->skeleton;
  size_t nj = sk->n_joints, nv = c->mesh->n_vertices;
  const cJSON *joints = cJSON_GetObjectItemCaseSensitive(skin, "joints");
  HFC_RETURN_ERROR_IF(jcount(joints) != nj, HFC_EFORMAT,
                      "%s: hifecap skeleton does not match the skin", r->label);
  /* The writer stores joints in our order with one root, so the skin order must survive. */
  size_t j = 0;
  const cJSON *v;
  JSON_ARRAY_FOR_EACH(v, joints) {
    size_t node = (size_t)v->valuedouble;
    const char *nm = node_name(r, node);
    HFC_RETURN_ERROR_IF(!nm || strcmp(nm, sk->names[j]), HFC_EFORMAT,
                        "%s: hifecap skin joints are not in skeleton order", r->label);
    const cJSON *o = r->node_at[node];
    double cm[16];
    HFC_FORWARD_IF_ERROR(jdoubles(r, o, "matrix", cm, 16, "node", node));
    for (int row = 0; row < 4; row++)
      for (int col = 0; col < 4; col++) sk->rest_local[16 * j + 4 * row + col] = cm[4 * col + row];
    j++;
  }
  const cJSON *sx = cJSON_GetObjectItemCaseSensitive(hx, "skeleton");
  const cJSON *offs = cJSON_GetObjectItemCaseSensitive(sx, "dofOffsets");
  const cJSON *dofs = cJSON_GetObjectItemCaseSensitive(sx, "dofs");
  HFC_RETURN_ERROR_IF(jcount(offs) != nj + 1, HFC_EFORMAT,
                      "%s: hifecap extras: dofOffsets needs %zu entries", r->label, nj + 1);
  size_t nd = jcount(dofs);
  free(sk->dofs);
  sk->dofs = NULL;
  sk->n_dofs = nd;
  if (nd) {
    HFC_NEW_ARRAY(sk->dofs, nd);
    if (!sk->dofs) return HFC_ENOMEM;
  }
  j = 0;
  JSON_ARRAY_FOR_EACH(v, offs) {
    double d = cJSON_IsNumber(v) ? v->valuedouble : -1;
    HFC_RETURN_ERROR_IF(!(d >= 0 && d <= (double)nd && d == floor(d)), HFC_EFORMAT,
                        "%s: hifecap extras: bad dofOffsets entry %zu", r->label, j);
    sk->dof_offsets[j++] = (uint32_t)d;
  }
  size_t d = 0;
  JSON_ARRAY_FOR_EACH(v, dofs) {
    double x[5];
    int ok = jcount(v) == 5;
    for (int k = 0; ok && k < 5; k++) ok = jnumber_val(cJSON_GetArrayItem(v, k), &x[k]) == 0;
    HFC_RETURN_ERROR_IF(!ok, HFC_EFORMAT, "%s: hifecap extras: dof %zu is not [ax, ay, az, lo, hi]",
                        r->label, d);
    memcpy(sk->dofs[d].axis, x, 3 * sizeof(double));
    sk->dofs[d].lo = x[3];
    sk->dofs[d].hi = x[4];
    d++;
  }
  /* Skin table, exact. */
  const cJSON *skx = cJSON_GetObjectItemCaseSensitive(hx, "skin");
  size_t K;
  HFC_FORWARD_IF_ERROR(jsize(r, skx, "influences", 0, &K, "hifecap skin", 0));
  HFC_RETURN_ERROR_IF(K == 0 || K > 64, HFC_EFORMAT, "%s: hifecap extras: %zu skin influences",
                      r->label, K);
  free(c->skin_joints);
  free(c->skin_weights);
  c->skin_joints = NULL;
  c->skin_weights = NULL;
  c->n_influences = K;
  HFC_FORWARD_IF_ERROR(raw_read(r, skx, "joints", nv * K, "i32", (void **)&c->skin_joints));
  HFC_FORWARD_IF_ERROR(raw_read(r, skx, "weights", nv * K, "f32", (void **)&c->skin_weights));
  /* Mesh extras. */
  hfc_mesh *m = c->mesh;
  const cJSON *mx = cJSON_GetObjectItemCaseSensitive(hx, "mesh");
  m->has_alpha = cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(mx, "hasAlpha"));
  if (cJSON_GetObjectItemCaseSensitive(mx, "uvs")) {
    free(m->uvs);
    m->uvs = NULL;
    HFC_FORWARD_IF_ERROR(raw_read(r, mx, "uvs", 2 * nv, "f32", (void **)&m->uvs));
  }
  size_t nc = hfc_mesh_n_corners(m);
  const cJSON *tc = cJSON_GetObjectItemCaseSensitive(mx, "texcoords");
  if (tc) {
    size_t n;
    HFC_FORWARD_IF_ERROR(jsize(r, tc, "count", 0, &n, "hifecap texcoords", 0));
    HFC_RETURN_ERROR_IF(n % 2 || n == 0, HFC_EFORMAT, "%s: hifecap extras: bad texcoords",
                        r->label);
    m->n_texcoords = n / 2;
    HFC_FORWARD_IF_ERROR(raw_read(r, mx, "texcoords", n, "f32", (void **)&m->texcoords));
  }
  if (cJSON_GetObjectItemCaseSensitive(mx, "faceTexcoords"))
    HFC_FORWARD_IF_ERROR(raw_read(r, mx, "faceTexcoords", nc, "u32", (void **)&m->face_texcoords));
  const cJSON *on = cJSON_GetObjectItemCaseSensitive(mx, "objNormals");
  if (on) {
    size_t n;
    HFC_FORWARD_IF_ERROR(jsize(r, on, "count", 0, &n, "hifecap objNormals", 0));
    HFC_RETURN_ERROR_IF(n % 3 || n == 0, HFC_EFORMAT, "%s: hifecap extras: bad objNormals",
                        r->label);
    m->n_obj_normals = n / 3;
    HFC_FORWARD_IF_ERROR(raw_read(r, mx, "objNormals", n, "f32", (void **)&m->obj_normals));
  }
  if (cJSON_GetObjectItemCaseSensitive(mx, "faceNormals"))
    HFC_FORWARD_IF_ERROR(raw_read(r, mx, "faceNormals", nc, "u32", (void **)&m->face_normals));
  const cJSON *groups = cJSON_GetObjectItemCaseSensitive(mx, "groups");
  if (jcount(groups)) {
    size_t ng = jcount(groups), gi = 0;
    HFC_NEW_ZEROED(m->group_names, ng);
    if (!m->group_names) return HFC_ENOMEM;
    m->n_groups = ng;
    JSON_ARRAY_FOR_EACH(v, groups) {
      HFC_RETURN_ERROR_IF(!cJSON_IsString(v), HFC_EFORMAT, "%s: hifecap extras: bad group name",
                          r->label);
      m->group_names[gi] = hfc_strdup(v->valuestring);
      if (!m->group_names[gi++]) return HFC_ENOMEM;
    }
    HFC_FORWARD_IF_ERROR(
        raw_read(r, mx, "faceGroups", m->n_faces, "u32", (void **)&m->face_groups));
  }
  /* Embedded graph. */
  const cJSON *gx = cJSON_GetObjectItemCaseSensitive(hx, "graph");
  if (gx) {
    size_t nn, nvn;
    HFC_FORWARD_IF_ERROR(jsize(r, gx, "count", 0, &nn, "hifecap graph", 0));
    HFC_FORWARD_IF_ERROR(jsize(r, gx, "vertexNodeSlots", 0, &nvn, "hifecap graph", 0));
    HFC_RETURN_ERROR_IF(nn == 0 || nn > HFC_MESH_MAX_COUNT || nvn > 64, HFC_EFORMAT,
                        "%s: hifecap extras: bad graph sizes", r->label);
    c->n_nodes = nn;
    c->n_vertex_nodes = nvn;
    HFC_FORWARD_IF_ERROR(raw_read(r, gx, "nodes", 3 * nn, "f32", (void **)&c->graph_nodes));
    HFC_FORWARD_IF_ERROR(raw_read(r, gx, "radius", nn, "f32", (void **)&c->graph_radius));
    HFC_FORWARD_IF_ERROR(
        raw_read(r, gx, "edgeOffsets", nn + 1, "u32", (void **)&c->graph_edge_offsets));
    HFC_FORWARD_IF_ERROR(check_csr(r, c->graph_edge_offsets, nn, "graph edge"));
    size_t ne = c->graph_edge_offsets[nn];
    HFC_FORWARD_IF_ERROR(raw_read(r, gx, "edges", ne, "u32", (void **)&c->graph_edges));
    if (nvn) {
      HFC_FORWARD_IF_ERROR(
          raw_read(r, gx, "vertexNodes", nv * nvn, "i32", (void **)&c->vertex_nodes));
      HFC_FORWARD_IF_ERROR(
          raw_read(r, gx, "vertexNodeWeights", nv * nvn, "f32", (void **)&c->vertex_node_weights));
    }
  }
  /* Landmarks. */
  const cJSON *ls = cJSON_GetObjectItemCaseSensitive(hx, "landmarks");
  size_t nl = jcount(ls);
  if (nl) {
    HFC_NEW_ZEROED(c->landmark_names, nl);
    HFC_NEW_ARRAY(c->landmark_joints, nl);
    HFC_NEW_ARRAY(c->landmark_offsets, 3 * nl);
    if (!c->landmark_names || !c->landmark_joints || !c->landmark_offsets) return HFC_ENOMEM;
    c->n_landmarks = nl;
    size_t l = 0;
    JSON_ARRAY_FOR_EACH(v, ls) {
      const cJSON *nm = cJSON_GetObjectItemCaseSensitive(v, "name");
      size_t jj;
      HFC_RETURN_ERROR_IF(!cJSON_IsString(nm), HFC_EFORMAT, "%s: landmark %zu has no name",
                          r->label, l);
      snprintf(c->landmark_names[l], HFC_CHARACTER_NAME_MAX, "%s", nm->valuestring);
      HFC_FORWARD_IF_ERROR(jindex(r, v, "joint", nj, &jj, "landmark", l));
      c->landmark_joints[l] = (int32_t)jj;
      HFC_FORWARD_IF_ERROR(jdoubles(r, v, "offset", c->landmark_offsets + 3 * l, 3, "landmark", l));
      l++;
    }
  }
  /* Blendshapes, exact CSR (names from the mesh's targetNames, already read). */
  const cJSON *bx = cJSON_GetObjectItemCaseSensitive(hx, "blendshapes");
  if (bx) {
    size_t nb = c->n_blendshapes;
    HFC_RETURN_ERROR_IF(nb == 0, HFC_EFORMAT, "%s: hifecap blendshapes without morph targets",
                        r->label);
    free(c->blend_offsets);
    free(c->blend_vertices);
    free(c->blend_deltas);
    c->blend_offsets = NULL;
    c->blend_vertices = NULL;
    c->blend_deltas = NULL;
    HFC_FORWARD_IF_ERROR(raw_read(r, bx, "offsets", nb + 1, "u32", (void **)&c->blend_offsets));
    /* hfc_character_validate walks each shape before it compares offsets, so the CSR must be
     * monotone before the arrays sized by its last entry are trusted. */
    HFC_FORWARD_IF_ERROR(check_csr(r, c->blend_offsets, nb, "blendshape"));
    size_t ne = c->blend_offsets[nb];
    HFC_FORWARD_IF_ERROR(raw_read(r, bx, "vertices", ne, "u32", (void **)&c->blend_vertices));
    HFC_FORWARD_IF_ERROR(raw_read(r, bx, "deltas", 3 * ne, "f32", (void **)&c->blend_deltas));
  }
  const cJSON *nm = cJSON_GetObjectItemCaseSensitive(hx, "name");
  if (cJSON_IsString(nm)) snprintf(c->name, HFC_CHARACTER_NAME_MAX, "%s", nm->valuestring);
  return HFC_OK;
}

/* Base-colour texture of the material of primitive 0, or none. */
static int read_texture(const reader *r, const cJSON *prim, hfc_image **out) {
  *out = NULL;
  size_t mi, ti, ii;
  const cJSON *mats = cJSON_GetObjectItemCaseSensitive(r->doc, "materials");
  const cJSON *texs = cJSON_GetObjectItemCaseSensitive(r->doc, "textures");
  const cJSON *imgs = cJSON_GetObjectItemCaseSensitive(r->doc, "images");
  if (!cJSON_GetObjectItemCaseSensitive(prim, "material")) return HFC_OK;
  HFC_FORWARD_IF_ERROR(jindex(r, prim, "material", jcount(mats), &mi, "primitive", 0));
  const cJSON *pbr =
      cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(mats, (int)mi), "pbrMetallicRoughness");
  const cJSON *bct = cJSON_GetObjectItemCaseSensitive(pbr, "baseColorTexture");
  if (!bct) return HFC_OK;
  HFC_FORWARD_IF_ERROR(jindex(r, bct, "index", jcount(texs), &ti, "material", mi));
  const cJSON *tex = cJSON_GetArrayItem(texs, (int)ti);
  if (!cJSON_GetObjectItemCaseSensitive(tex, "source")) return HFC_OK;
  HFC_FORWARD_IF_ERROR(jindex(r, tex, "source", jcount(imgs), &ii, "texture", ti));
  const cJSON *img = cJSON_GetArrayItem(imgs, (int)ii);
  char label[512];
  snprintf(label, sizeof label, "%s: image %zu", r->label, ii);
  const cJSON *uri = cJSON_GetObjectItemCaseSensitive(img, "uri");
  if (cJSON_IsString(uri)) {
    uint8_t *b;
    size_t n;
    HFC_FORWARD_IF_ERROR(load_uri(r, uri->valuestring, &b, &n, "image", ii));
    int rc = hfc_image_decode_mem(label, b, n, out);
    free(b);
    return rc;
  }
  size_t vi, n;
  const uint8_t *p;
  HFC_FORWARD_IF_ERROR(jsize(r, img, "bufferView", SIZE_MAX, &vi, "image", ii));
  HFC_FORWARD_IF_ERROR(view_bytes(r, vi, &p, &n, NULL));
  return hfc_image_decode_mem(label, p, n, out);
}

/* Mesh + skin of the first node that has both. */
static int read_character(reader *r, hfc_character *c) {
  int rc = HFC_OK;
  scene_graph g;
  prim_data *prims = NULL;
  size_t n_prims = 0;
  int32_t *jmap = NULL;
  uint32_t *sizes = NULL, *tri_all = NULL;
  HFC_CHECK_GOTO(rc, build_graph(r, &g), out);
  int64_t mnode = -1;
  for (size_t i = 0; i < g.n && mnode < 0; i++) {
    const cJSON *o = r->node_at[i];
    if (cJSON_GetObjectItemCaseSensitive(o, "mesh") && cJSON_GetObjectItemCaseSensitive(o, "skin"))
      mnode = (int64_t)i;
  }
  if (mnode < 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no skin: hifecap needs a skinned mesh", r->label);
  const cJSON *mn = r->node_at[mnode];
  size_t mi, si;
  HFC_CHECK_GOTO(rc, jindex(r, mn, "mesh", jcount(r->meshes), &mi, "node", (size_t)mnode), out);
  const cJSON *skins = cJSON_GetObjectItemCaseSensitive(r->doc, "skins");
  HFC_CHECK_GOTO(rc, jindex(r, mn, "skin", jcount(skins), &si, "node", (size_t)mnode), out);
  const cJSON *mesh = cJSON_GetArrayItem(r->meshes, (int)mi);
  const cJSON *skin = cJSON_GetArrayItem(skins, (int)si);
  const double *X = g.world + 16 * mnode;
  if (r->ours && !mat_is_identity(X))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: hifecap mesh node is not at the origin", r->label);
  HFC_CHECK_GOTO(rc, read_skeleton(r, &g, skin, X, c, &jmap), out);
  size_t nsj = jcount(cJSON_GetObjectItemCaseSensitive(skin, "joints"));

  const cJSON *plist = cJSON_GetObjectItemCaseSensitive(mesh, "primitives"), *pj;
  n_prims = jcount(plist);
  if (n_prims == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: mesh %zu has no primitives", r->label, mi);
  HFC_NEW_ZEROED(prims, n_prims);
  if (!prims) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
  size_t pi = 0, nv = 0, ni = 0;
  int has_n = 1, has_uv = 1, has_col = 1, has_rig = 1, n_sets = 8;
  size_t n_targets = SIZE_MAX;
  JSON_ARRAY_FOR_EACH(pj, plist) {
    HFC_CHECK_GOTO(rc, read_primitive(r, pj, pi, &prims[pi]), out);
    prim_data *p = &prims[pi];
    nv += p->nv;
    ni += p->ni;
    /* Primitives may share accessors; bound the total so that a few kB of JSON repeating one
     * big accessor cannot ask for unbounded memory. */
    if (nv > (4 * r->total_bytes + 4096) / 12)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: primitives repeat more vertices than the file holds",
                    r->label);
    has_n &= p->nrm != NULL;
    has_uv &= p->uv != NULL;
    has_col &= p->col != NULL;
    has_rig &= p->rig != NULL;
    n_sets = p->n_sets < n_sets ? p->n_sets : n_sets;
    n_targets = p->n_targets < n_targets ? p->n_targets : n_targets;
    pi++;
  }
  if (nv > HFC_MESH_MAX_COUNT || ni > HFC_MESH_MAX_COUNT)
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: mesh too large", r->label);
  if (n_sets == 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: skinned mesh has no JOINTS_0 / WEIGHTS_0", r->label);
  unsigned attrs = (has_n ? HFC_MESH_NORMALS : 0) | (has_uv ? HFC_MESH_UVS : 0) |
                   (has_col ? HFC_MESH_COLORS : 0);
  const cJSON *mx = r->ours ? cJSON_GetObjectItemCaseSensitive(r->hx, "mesh") : NULL;
  const cJSON *fs = cJSON_GetObjectItemCaseSensitive(mx, "faceSizes");
  size_t n_faces = ni / 3;
  if (fs) {
    size_t nf;
    HFC_CHECK_GOTO(rc, jsize(r, fs, "count", 0, &nf, "hifecap faceSizes", 0), out);
    if (nf > ni) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: hifecap extras: bad faceSizes", r->label);
    HFC_CHECK_GOTO(rc, raw_read(r, mx, "faceSizes", nf, "u32", (void **)&sizes), out);
    uint64_t tris = 0;
    for (size_t f = 0; f < nf; f++) {
      if (sizes[f] < 3) {
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: hifecap extras: face %zu has %u corners", r->label,
                      f, sizes[f]);
      }
      tris += sizes[f] - 2;
    }
    if (tris * 3 != ni) {
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: hifecap faceSizes do not match the triangles",
                    r->label);
    }
    n_faces = nf;
  }
  size_t n_corners = fs ? ni - 2 * (ni / 3 - n_faces) : ni; /* k corners per k - 2 triangles */
  rc = hfc_mesh_create(nv, n_faces, n_corners, attrs, &c->mesh);
  if (rc < 0) goto out;
  hfc_mesh *m = c->mesh;
  size_t K = 4 * (size_t)n_sets;
  c->n_influences = K;
  HFC_NEW_ARRAY(c->skin_joints, nv * K);
  HFC_NEW_ARRAY(c->skin_weights, nv * K);
  if (has_rig) HFC_NEW_ARRAY(c->rigidity, nv);
  if (!c->skin_joints || !c->skin_weights || (has_rig && !c->rigidity)) {
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
  }
  size_t v0 = 0, t0 = 0, corner = 0, face = 0;
  tri_all = hfc_malloc_array(ni ? ni : 1, sizeof(uint32_t));
  if (!tri_all) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
  for (pi = 0; pi < n_prims; pi++) {
    prim_data *p = &prims[pi];
    memcpy(m->positions + 3 * v0, p->pos, 3 * p->nv * sizeof(float));
    if (has_n) memcpy(m->normals + 3 * v0, p->nrm, 3 * p->nv * sizeof(float));
    if (has_col) memcpy(m->colors + 4 * v0, p->col, 4 * p->nv);
    if (has_rig) memcpy(c->rigidity + v0, p->rig, p->nv * sizeof(float));
    if (has_uv)
      for (size_t i = 0; i < p->nv; i++) {
        m->uvs[2 * (v0 + i)] = p->uv[2 * i];
        m->uvs[2 * (v0 + i) + 1] = (float)(1.0 - (double)p->uv[2 * i + 1]);
      }
    for (size_t i = 0; i < p->ni; i++) tri_all[t0 + i] = p->idx[i] + (uint32_t)v0;
    for (size_t i = 0; i < p->nv; i++) {
      int32_t *sj = c->skin_joints + (v0 + i) * K;
      float *sw = c->skin_weights + (v0 + i) * K;
      size_t used = 0;
      double sum = 0.0;
      for (size_t k = 0; k < K; k++) {
        uint32_t jj = p->joints[k / 4][4 * i + k % 4];
        float w = p->weights[k / 4][4 * i + k % 4];
        if (w < 0) {
          HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: vertex %zu has a negative skin weight", r->label,
                        v0 + i);
        }
        if (w == 0) continue;
        if (jj >= nsj) {
          HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                        "%s: vertex %zu has joint index %u out of range (%zu joints)", r->label,
                        v0 + i, jj, nsj);
        }
        sj[used] = jmap[jj];
        sw[used++] = w;
        sum += w;
      }
      for (size_t k = 0; k < used; k++) sw[k] = (float)(sw[k] / sum);
      if (used == 0) sj[0] = 0, sw[0] = 1.0f, used = 1;
      for (size_t k = used; k < K; k++) sj[k] = -1, sw[k] = 0.0f;
    }
    v0 += p->nv;
    t0 += p->ni;
  }
  /* Faces: fans back into polygons (our files) or triangles. */
  size_t t = 0;
  for (face = 0; face < n_faces; face++) {
    uint32_t k = sizes ? sizes[face] : 3;
    m->face_offsets[face] = (uint32_t)corner;
    m->face_vertices[corner++] = tri_all[3 * t];
    m->face_vertices[corner++] = tri_all[3 * t + 1];
    for (uint32_t q = 0; q + 2 < k; q++, t++) m->face_vertices[corner++] = tri_all[3 * t + 2];
  }
  m->face_offsets[n_faces] = (uint32_t)corner;
  /* Into the world frame of the mesh node (hfc_gltf.h). */
  if (!mat_is_identity(X)) {
    double Ninv[16], N[9];
    if (mat_invert(X, Ninv) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: mesh node transform is singular", r->label);
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) N[3 * a + b] = Ninv[4 * b + a]; /* inverse transpose */
    for (size_t i = 0; i < nv; i++) {
      float *q = m->positions + 3 * i;
      double x = q[0], y = q[1], z = q[2];
      for (int a = 0; a < 3; a++)
        q[a] = (float)(X[4 * a] * x + X[4 * a + 1] * y + X[4 * a + 2] * z + X[4 * a + 3]);
      if (has_n) {
        float *nn = m->normals + 3 * i;
        double u = nn[0], v = nn[1], w = nn[2], o[3];
        for (int a = 0; a < 3; a++) o[a] = N[3 * a] * u + N[3 * a + 1] * v + N[3 * a + 2] * w;
        double l = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
        for (int a = 0; a < 3; a++) nn[a] = (float)(l > 0 ? o[a] / l : o[a]);
      }
    }
  }
  /* Morph targets -> blendshapes (nonzero deltas only). */
  if (n_targets > 0 && n_targets != SIZE_MAX) {
    size_t nb = n_targets, ne = 0;
    for (size_t b = 0; b < nb; b++) {
      v0 = 0;
      for (pi = 0; pi < n_prims; pi++) {
        for (size_t i = 0; i < 3 * prims[pi].nv; i += 3) {
          const float *dd = prims[pi].targets[b] + i;
          ne += dd[0] != 0 || dd[1] != 0 || dd[2] != 0;
        }
      }
    }
    if (ne > UINT32_MAX) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: too many morph deltas", r->label);
    HFC_NEW_ZEROED(c->blend_names, nb);
    HFC_NEW_ARRAY(c->blend_offsets, nb + 1);
    HFC_NEW_ARRAY(c->blend_vertices, ne);
    HFC_NEW_ARRAY(c->blend_deltas, 3 * ne);
    if (!c->blend_names || !c->blend_offsets || !c->blend_vertices || !c->blend_deltas)
      HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", r->label);
    c->n_blendshapes = nb;
    const cJSON *tn = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(mesh, "extras"), "targetNames");
    size_t e = 0;
    for (size_t b = 0; b < nb; b++) {
      const cJSON *nm = cJSON_GetArrayItem(tn, (int)b);
      set_name(c->blend_names[b], cJSON_IsString(nm) ? nm->valuestring : NULL, b, "target_");
      c->blend_offsets[b] = (uint32_t)e;
      v0 = 0;
      for (pi = 0; pi < n_prims; pi++) {
        for (size_t i = 0; i < prims[pi].nv; i++) {
          const float *dd = prims[pi].targets[b] + 3 * i;
          if (dd[0] == 0 && dd[1] == 0 && dd[2] == 0) continue;
          c->blend_vertices[e] = (uint32_t)(v0 + i);
          double o[3] = {dd[0], dd[1], dd[2]};
          if (!mat_is_identity(X))
            for (int a = 0; a < 3; a++)
              o[a] = X[4 * a] * dd[0] + X[4 * a + 1] * dd[1] + X[4 * a + 2] * dd[2];
          for (int a = 0; a < 3; a++) c->blend_deltas[3 * e + (size_t)a] = (float)o[a];
          e++;
        }
        v0 += prims[pi].nv;
      }
    }
    c->blend_offsets[nb] = (uint32_t)e;
    for (size_t b = 1; b < nb; b++)
      for (size_t q = 0; q < b; q++)
        if (!strcmp(c->blend_names[b], c->blend_names[q])) {
          snprintf(c->blend_names[b], HFC_CHARACTER_NAME_MAX, "target_%zu", b);
          break;
        }
  }
  const cJSON *nm = cJSON_GetObjectItemCaseSensitive(mesh, "name");
  if (!cJSON_IsString(nm)) nm = cJSON_GetObjectItemCaseSensitive(mn, "name");
  set_name(c->name, cJSON_IsString(nm) ? nm->valuestring : NULL, mi, "mesh_");
  HFC_CHECK_GOTO(rc, read_texture(r, cJSON_GetArrayItem(plist, 0), &c->texture), out);
  if (r->ours) HFC_CHECK_GOTO(rc, read_hifecap_extras(r, skin, c), out);
out:
  graph_free(&g);
  for (pi = 0; prims && pi < n_prims; pi++) prim_free(&prims[pi]);
  free(prims);
  free(jmap);
  free(sizes);
  free(tri_all);
  return rc;
}

static uint32_t get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

int hfc_gltf_parse(const void *data, size_t n, const char *label, const char *base_dir,
                   hfc_character **out) {
  *out = NULL;
  const uint8_t *b = data;
  reader r;
  memset(&r, 0, sizeof r);
  r.label = label;
  r.base_dir = base_dir;
  const char *json;
  size_t json_n;
  if (n >= 4 && get_u32(b) == GLB_MAGIC) {
    HFC_RETURN_ERROR_IF(n < 20, HFC_EFORMAT, "%s: truncated GLB header (%zu bytes)", label, n);
    uint32_t ver = get_u32(b + 4), len = get_u32(b + 8);
    HFC_RETURN_ERROR_IF(ver != 2, HFC_EUNSUPPORTED,
                        "%s: unsupported glTF binary version %u (only 2)", label, ver);
    HFC_RETURN_ERROR_IF(len > n, HFC_EFORMAT,
                        "%s: truncated GLB (header says %u bytes, file has %zu)", label, len, n);
    HFC_RETURN_ERROR_IF(len < 20, HFC_EFORMAT, "%s: GLB length %u is too small", label, len);
    size_t off = 12;
    json = NULL;
    json_n = 0;
    for (int ci = 0; off < len; ci++) {
      HFC_RETURN_ERROR_IF(len - off < 8, HFC_EFORMAT, "%s: GLB chunk %d header is truncated", label,
                          ci);
      uint32_t cl = get_u32(b + off), ct = get_u32(b + off + 4);
      HFC_RETURN_ERROR_IF(cl > len - off - 8, HFC_EFORMAT,
                          "%s: GLB chunk %d (%u bytes) runs past the end of the file", label, ci,
                          cl);
      if (ci == 0) {
        HFC_RETURN_ERROR_IF(ct != CHUNK_JSON, HFC_EFORMAT, "%s: first GLB chunk is not JSON",
                            label);
        json = (const char *)b + off + 8;
        json_n = cl;
      } else if (ct == CHUNK_BIN && !r.glb_bin) {
        r.glb_bin = b + off + 8;
        r.glb_bin_n = cl;
      }
      off += 8 + (size_t)cl;
    }
  } else {
    size_t i = 0;
    while (i < n && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r' || b[i] == '\n')) i++;
    if (n >= 3 && b[0] == 0xef && b[1] == 0xbb && b[2] == 0xbf) i = 3;
    HFC_RETURN_ERROR_IF(i >= n || b[i] != '{', HFC_EFORMAT,
                        "%s: not a glTF file (bad magic: neither GLB nor JSON)", label);
    json = (const char *)b;
    json_n = n;
  }
  r.doc = cJSON_ParseWithLength(json, json_n);
  if (!cJSON_IsObject(r.doc)) {
    cJSON_Delete(r.doc);
    return hfc_error_set(HFC_EFORMAT, "%s: invalid glTF JSON", label);
  }
  int rc = HFC_OK;
  hfc_character *c = NULL;
  const cJSON *asset = cJSON_GetObjectItemCaseSensitive(r.doc, "asset");
  const cJSON *ver = cJSON_GetObjectItemCaseSensitive(asset, "version");
  if (!cJSON_IsString(ver) || strncmp(ver->valuestring, "2.", 2))
    HFC_FAIL_GOTO(rc, out, HFC_EUNSUPPORTED, "%s: not glTF 2.x (asset.version %s)", label,
                  cJSON_IsString(ver) ? ver->valuestring : "missing");
  r.hx = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(asset, "extras"),
                                          "hifecap");
  if (r.hx) {
    size_t hv;
    HFC_CHECK_GOTO(rc, jsize(&r, r.hx, "version", 0, &hv, "hifecap extras", 0), out);
    if (hv < 1 || hv > HFC_GLTF_FORMAT_VERSION)
      HFC_FAIL_GOTO(rc, out, HFC_EUNSUPPORTED,
                    "%s: hifecap format version %zu (this build reads 1..%d)", label, hv,
                    HFC_GLTF_FORMAT_VERSION);
    r.ours = 1;
  }
  /* A top-level list of the wrong type is named here rather than read as empty. */
  static const char *const top_arrays[] = {
      "accessors", "animations", "buffers", "bufferViews", "cameras", "images", "materials",
      "meshes",    "nodes",      "samplers", "scenes",     "skins",   "textures"};
  for (size_t k = 0; k < sizeof top_arrays / sizeof *top_arrays; k++) {
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(r.doc, top_arrays[k]);
    if (a && !cJSON_IsArray(a))
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: \"%s\" is not an array", label, top_arrays[k]);
  }
  r.nodes = cJSON_GetObjectItemCaseSensitive(r.doc, "nodes");
  r.accessors = cJSON_GetObjectItemCaseSensitive(r.doc, "accessors");
  r.views = cJSON_GetObjectItemCaseSensitive(r.doc, "bufferViews");
  r.meshes = cJSON_GetObjectItemCaseSensitive(r.doc, "meshes");
  HFC_CHECK_GOTO(rc, index_array(r.nodes, &r.node_at), out);
  HFC_CHECK_GOTO(rc, index_array(r.accessors, &r.acc_at), out);
  HFC_CHECK_GOTO(rc, index_array(r.views, &r.view_at), out);
  HFC_CHECK_GOTO(rc, load_buffers(&r), out);
  HFC_CHECK_GOTO(rc, hfc_character_create(&c), out);
  HFC_CHECK_GOTO(rc, read_character(&r, c), out);
  HFC_CHECK_GOTO(rc, hfc_character_validate(c, label), out);
  *out = c;
  c = NULL;
out:
  hfc_character_free(c);
  for (size_t i = 0; i < r.n_buffers; i++) free(r.buffers[i].owned);
  free(r.buffers);
  free(r.node_at);
  free(r.acc_at);
  free(r.view_at);
  cJSON_Delete(r.doc);
  return rc;
}

int hfc_gltf_read(const char *path, hfc_character **out) {
  *out = NULL;
  uint8_t *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_FILE_NO_LIMIT, &buf, &n));
  char *dir = hfc_strdup(path);
  if (!dir) {
    free(buf);
    return HFC_ENOMEM;
  }
  char *slash = strrchr(dir, '/');
  if (slash)
    *slash = 0;
  else
    dir[0] = 0;
  int rc = hfc_gltf_parse(buf, n, path, slash ? dir : ".", out);
  free(dir);
  free(buf);
  return rc;
}
