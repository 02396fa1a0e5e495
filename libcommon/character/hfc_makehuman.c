/* MakeHuman hm08 assets -> hfc_character (see hfc_makehuman.h and docs/character.md).
 *
 * Outline of hfc_makehuman_load:
 *   1. base.obj (full, 19,158 vertices: the .mhskel / .mhw / .target indices refer to it), the
 *      default skeleton and weights (always: the reference weights, the rigidity labels and the
 *      keypoints are defined on the default rig), the chosen rig, the MPFB2 weights if asked.
 *   2. The mesh: faces of `body` (+ a cloth group); vertex_map gives each kept vertex's base.obj
 *      index and its inverse maps file indices to mesh indices (-1: not in the mesh).
 *   3. Bone frames (Y head -> tail, X from plane or roll), rest_local = B_parent^-1 B_j.
 *   4. Skin: each default bone is mapped to one rig joint (the first rig bone whose reference
 *      list names it, else its nearest mapped default ancestor); entries summed per (vertex,
 *      joint), the largest max_influences kept, renormalised.
 *   5. Rigidity from labels, blendshapes from the targets, landmarks from the keypoint table. */
#include "character/hfc_makehuman.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_json.h"
#include "io/hfc_obj.h"
#include "io/hfc_textscan.h"

#define NAME_MAX_ HFC_CHARACTER_NAME_MAX
/* JSON and target files above this are refused (the largest real one is 3 MiB). */
#define MH_FILE_LIMIT ((size_t)64 << 20)

/* ---------------------------------------------------------------------------------------------
 * Options */

static const char *const RIG_NAMES[] = {"default", "default_no_toes", "cmu_mb", "game_engine"};
static const char *const WEIGHT_NAMES[] = {"reference", "mpfb2"};
static const char *const CLOTH_NAMES[] = {"none", "skirt", "tights"};
static const char *const CLOTH_GROUPS[] = {NULL, "helper-skirt", "helper-tights"};

void hfc_makehuman_opts_default(hfc_makehuman_opts *o) {
  memset(o, 0, sizeof *o);
  o->rig = HFC_MAKEHUMAN_RIG_DEFAULT;
  o->weights = HFC_MAKEHUMAN_WEIGHTS_REFERENCE;
  o->clothing = HFC_MAKEHUMAN_CLOTHING_NONE;
  o->expressions = 1;
  o->keypoints = 1;
  o->unit_scale = 0.1;
  o->max_influences = 8;
}

int hfc_makehuman_opts_check(const hfc_makehuman_opts *o) {
  HFC_RETURN_ERROR_IF((unsigned)o->rig > HFC_MAKEHUMAN_RIG_GAME_ENGINE, HFC_EINVAL,
                      "makehuman: unknown rig %d", (int)o->rig);
  HFC_RETURN_ERROR_IF((unsigned)o->weights > HFC_MAKEHUMAN_WEIGHTS_MPFB2, HFC_EINVAL,
                      "makehuman: unknown weight source %d", (int)o->weights);
  HFC_RETURN_ERROR_IF(o->weights == HFC_MAKEHUMAN_WEIGHTS_MPFB2 &&
                          o->rig != HFC_MAKEHUMAN_RIG_CMU_MB &&
                          o->rig != HFC_MAKEHUMAN_RIG_GAME_ENGINE,
                      HFC_EINVAL, "makehuman: mpfb2 weights exist only for cmu_mb and game_engine");
  HFC_RETURN_ERROR_IF((unsigned)o->clothing > HFC_MAKEHUMAN_CLOTHING_TIGHTS, HFC_EINVAL,
                      "makehuman: unknown clothing %d", (int)o->clothing);
  HFC_RETURN_ERROR_IF(!(o->unit_scale > 0.0) || !isfinite(o->unit_scale), HFC_EINVAL,
                      "makehuman: unit scale %g is not a positive number", o->unit_scale);
  HFC_RETURN_ERROR_IF(o->max_influences < 1 || o->max_influences > 32, HFC_EINVAL,
                      "makehuman: max influences %d is not in 1..32", o->max_influences);
  return HFC_OK;
}

static int from_name(const char *name, const char *const *names, int n, const char *what,
                     int *out) {
  for (int i = 0; i < n; i++)
    if (name && strcmp(name, names[i]) == 0) {
      *out = i;
      return HFC_OK;
    }
  return hfc_error_set(HFC_EINVAL, "makehuman: unknown %s '%s'", what, name ? name : "(null)");
}

int hfc_makehuman_rig_from_name(const char *name, hfc_makehuman_rig *out) {
  int v = 0;
  HFC_FORWARD_IF_ERROR(from_name(name, RIG_NAMES, 4, "rig", &v));
  *out = (hfc_makehuman_rig)v;
  return HFC_OK;
}

int hfc_makehuman_weights_from_name(const char *name, hfc_makehuman_weight_source *out) {
  int v = 0;
  HFC_FORWARD_IF_ERROR(from_name(name, WEIGHT_NAMES, 2, "weight source", &v));
  *out = (hfc_makehuman_weight_source)v;
  return HFC_OK;
}

int hfc_makehuman_clothing_from_name(const char *name, hfc_makehuman_clothing *out) {
  int v = 0;
  HFC_FORWARD_IF_ERROR(from_name(name, CLOTH_NAMES, 3, "clothing", &v));
  *out = (hfc_makehuman_clothing)v;
  return HFC_OK;
}

const char *hfc_makehuman_rig_name(hfc_makehuman_rig rig) {
  return (unsigned)rig <= HFC_MAKEHUMAN_RIG_GAME_ENGINE ? RIG_NAMES[rig] : "?";
}

/* ---------------------------------------------------------------------------------------------
 * JSON helpers */

static const char *json_type(const cJSON *j) {
  if (!j) return "missing";
  if (cJSON_IsNumber(j)) return "a number";
  if (cJSON_IsString(j)) return "a string";
  if (cJSON_IsArray(j)) return "an array";
  if (cJSON_IsObject(j)) return "an object";
  if (cJSON_IsBool(j)) return "a boolean";
  if (cJSON_IsNull(j)) return "null";
  return "an invalid value";
}

/* cJSON gives only an end position; a text that ends inside an open string, object or array
 * is reported as truncated, anything else as a syntax error at a line. */
static int json_syntax_error(const char *label, const char *buf, size_t n, const char *err) {
  int inside = hfc_json_ends_inside_value(buf, n);
  size_t pos = err && err >= buf && err <= buf + n ? (size_t)(err - buf) : 0;
  size_t last = n;
  while (last > 0 && (buf[last - 1] == ' ' || buf[last - 1] == '\n' || buf[last - 1] == '\r' ||
                      buf[last - 1] == '\t'))
    last--;
  if (inside == 2 || (inside == 1 && pos + 1 >= last))
    return hfc_error_set(HFC_EFORMAT, "%s: truncated JSON (ends inside a value)", label);
  int line = 1;
  for (size_t i = 0; i < pos && i < n; i++) line += buf[i] == '\n';
  return hfc_error_set(HFC_EFORMAT, "%s: not valid JSON (syntax error at line %d)", label, line);
}

static int json_parse(const void *buf, size_t n, const char *label, cJSON **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(n == 0, HFC_EFORMAT, "%s: empty file", label);
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(buf, n, &end, 0);
  if (!root) return json_syntax_error(label, buf, n, end);
  const char *stop = (const char *)buf + n;
  while (end && end < stop && (*end == ' ' || *end == '\n' || *end == '\r' || *end == '\t')) end++;
  if (end && end < stop) {
    int line = 1;
    for (const char *p = buf; p < end; p++) line += *p == '\n';
    cJSON_Delete(root);
    return hfc_error_set(HFC_EFORMAT, "%s: not valid JSON (text after the end at line %d)", label,
                         line);
  }
  if (!cJSON_IsObject(root)) {
    int rc =
        hfc_error_set(HFC_EFORMAT, "%s: top level is %s, not an object", label, json_type(root));
    cJSON_Delete(root);
    return rc;
  }
  *out = root;
  return HFC_OK;
}

static int copy_name(char dst[NAME_MAX_], const char *src, const char *label, const char *what) {
  size_t len = strlen(src);
  HFC_RETURN_ERROR_IF(len == 0, HFC_EFORMAT, "%s: empty %s name", label, what);
  HFC_RETURN_ERROR_IF(len >= NAME_MAX_, HFC_EFORMAT, "%s: %s name '%.40s...' longer than %d bytes",
                      label, what, src, NAME_MAX_ - 1);
  memcpy(dst, src, len + 1);
  return HFC_OK;
}

/* Vertex index of a JSON number: an integer in 0..n_vertices-1. */
static int json_vertex(const cJSON *v, size_t n_vertices, const char *label, const char *where,
                       uint32_t *out) {
  HFC_RETURN_ERROR_IF(!cJSON_IsNumber(v), HFC_EFORMAT, "%s: %s: vertex index is %s, not a number",
                      label, where, json_type(v));
  double d = v->valuedouble;
  HFC_RETURN_ERROR_IF(!isfinite(d) || d != floor(d), HFC_EFORMAT,
                      "%s: %s: vertex index %g is not an integer", label, where, d);
  HFC_RETURN_ERROR_IF(d < 0 || d >= (double)n_vertices, HFC_ERANGE,
                      "%s: %s: vertex index %.0f out of range (%zu vertices)", label, where, d,
                      n_vertices);
  *out = (uint32_t)d;
  return HFC_OK;
}

/* ---------------------------------------------------------------------------------------------
 * .mhskel */

void hfc_makehuman_skel_free(hfc_makehuman_skel *s) {
  if (!s) return;
  free(s->names);
  free(s->parents);
  free(s->heads);
  free(s->tails);
  free(s->roll_kind);
  free(s->plane_points);
  free(s->rolls);
  free(s->ref_offsets);
  free(s->refs);
  free(s);
}

int32_t hfc_makehuman_skel_find(const hfc_makehuman_skel *s, const char *name) {
  for (size_t b = 0; b < s->n_bones; b++)
    if (strcmp(s->names[b], name) == 0) return (int32_t)b;
  return -1;
}

/* Mean position of the joint called name (an array of vertex indices in `joints`). */
static int joint_position(const cJSON *joints, const char *name, const float *positions,
                          size_t n_vertices, const char *label, const char *bone, double p[3]) {
  const cJSON *j = cJSON_GetObjectItemCaseSensitive(joints, name);
  HFC_RETURN_ERROR_IF(!j, HFC_EFORMAT, "%s: bone '%s' uses joint '%s', which is not in 'joints'",
                      label, bone, name);
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(j), HFC_EFORMAT, "%s: joint '%s' is %s, not an array", label,
                      name, json_type(j));
  char where[NAME_MAX_ + 16];
  snprintf(where, sizeof where, "joint '%s'", name);
  double s[3] = {0, 0, 0};
  size_t k = 0;
  for (const cJSON *v = j->child; v; v = v->next, k++) {
    uint32_t idx;
    HFC_FORWARD_IF_ERROR(json_vertex(v, n_vertices, label, where, &idx));
    for (int a = 0; a < 3; a++) s[a] += positions[3 * (size_t)idx + a];
  }
  HFC_RETURN_ERROR_IF(k == 0, HFC_EFORMAT, "%s: joint '%s' lists no vertices", label, name);
  for (int a = 0; a < 3; a++) p[a] = s[a] / (double)k;
  return HFC_OK;
}

/* The JSON list a bone takes its weights from: weights_reference, else reference (NULL when both
 * are absent or null: the caller then uses the bone's own name). */
static const cJSON *ref_list(const cJSON *bone) {
  const cJSON *w = cJSON_GetObjectItemCaseSensitive(bone, "weights_reference");
  if (w && !cJSON_IsNull(w)) return w;
  const cJSON *r = cJSON_GetObjectItemCaseSensitive(bone, "reference");
  if (r && !cJSON_IsNull(r)) return r;
  return NULL;
}

static const char *opt_string(const cJSON *bone, const char *key, const char *label,
                              const char *name, int *rc) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(bone, key);
  *rc = HFC_OK;
  if (!v || cJSON_IsNull(v)) return NULL;
  if (!cJSON_IsString(v)) {
    *rc = hfc_error_set(HFC_EFORMAT, "%s: bone '%s': '%s' is %s, not a string", label, name, key,
                        json_type(v));
    return NULL;
  }
  return v->valuestring;
}

int hfc_makehuman_skel_parse(const void *buf, size_t n, const char *label, const float *positions,
                             size_t n_vertices, hfc_makehuman_skel **out) {
  *out = NULL;
  cJSON *root = NULL;
  hfc_makehuman_skel *s = NULL;
  const cJSON **items = NULL; /* bones in file order, borrowed from root */
  int32_t *fparent = NULL, *order = NULL, *newidx = NULL, *stack = NULL;
  uint32_t *child_off = NULL, *child = NULL, *fill = NULL;
  char(*sorted_names)[NAME_MAX_] = NULL;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, json_parse(buf, n, label, &root), out);
  const cJSON *bones = cJSON_GetObjectItemCaseSensitive(root, "bones");
  const cJSON *joints = cJSON_GetObjectItemCaseSensitive(root, "joints");
  const cJSON *planes = cJSON_GetObjectItemCaseSensitive(root, "planes");
  if (!cJSON_IsObject(bones))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: 'bones' is %s, not an object", label,
                  json_type(bones));
  if (!cJSON_IsObject(joints))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: 'joints' is %s, not an object", label,
                  json_type(joints));
  if (planes && !cJSON_IsObject(planes) && !cJSON_IsNull(planes))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: 'planes' is %s, not an object", label,
                  json_type(planes));
  size_t nb = 0, n_refs = 0;
  for (const cJSON *b = bones->child; b; b = b->next) {
    nb++;
    const cJSON *r = ref_list(b);
    if (r && cJSON_IsArray(r)) {
      size_t k = (size_t)cJSON_GetArraySize(r);
      n_refs += k ? k : 1;
    } else {
      n_refs += 1;
    }
  }
  if (nb == 0) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no bones", label);
  s = hfc_calloc_array(1, sizeof *s);
  HFC_NEW_ARRAY(items, nb);
  HFC_NEW_ARRAY(fparent, nb);
  HFC_NEW_ARRAY(order, nb);
  HFC_NEW_ARRAY(newidx, nb);
  HFC_NEW_ARRAY(stack, nb);
  HFC_NEW_ZEROED(child_off, nb + 1);
  HFC_NEW_ARRAY(child, nb);
  HFC_NEW_ZEROED(fill, nb);
  if (!s || !items || !fparent || !order || !newidx || !stack || !child_off || !child || !fill)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  s->n_bones = nb;
  HFC_NEW_ZEROED(s->names, nb);
  HFC_NEW_ARRAY(s->parents, nb);
  HFC_NEW_ARRAY(s->heads, 3 * nb);
  HFC_NEW_ARRAY(s->tails, 3 * nb);
  HFC_NEW_ZEROED(s->roll_kind, nb);
  HFC_NEW_ZEROED(s->plane_points, 9 * nb);
  HFC_NEW_ZEROED(s->rolls, nb);
  HFC_NEW_ZEROED(s->ref_offsets, nb + 1);
  HFC_NEW_ZEROED(s->refs, n_refs);
  if (!s->names || !s->parents || !s->heads || !s->tails || !s->roll_kind || !s->plane_points ||
      !s->rolls || !s->ref_offsets || !s->refs)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);

  /* Names, types and parents, in file order. */
  size_t i = 0;
  for (const cJSON *b = bones->child; b; b = b->next, i++) {
    items[i] = b;
    const char *name = b->string ? b->string : "";
    HFC_CHECK_GOTO(rc, copy_name(s->names[i], name, label, "bone"), out);
    if (!cJSON_IsObject(b))
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' is %s, not an object", label, name,
                    json_type(b));
    for (size_t k = 0; k < i; k++)
      if (strcmp(s->names[k], s->names[i]) == 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' appears twice", label, name);
  }
  int32_t root_bone = -1;
  for (i = 0; i < nb; i++) {
    const char *name = s->names[i];
    const cJSON *pv = cJSON_GetObjectItemCaseSensitive(items[i], "parent");
    if (!pv)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' has no 'parent' (null for the root)",
                    label, name);
    if (cJSON_IsNull(pv)) {
      if (root_bone >= 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: two root bones ('%s' and '%s')", label,
                      s->names[root_bone], name);
      root_bone = (int32_t)i;
      fparent[i] = -1;
      continue;
    }
    if (!cJSON_IsString(pv))
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s': 'parent' is %s, not a string", label,
                    name, json_type(pv));
    fparent[i] = -1;
    for (size_t k = 0; k < nb; k++)
      if (strcmp(s->names[k], pv->valuestring) == 0) fparent[i] = (int32_t)k;
    if (fparent[i] < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' has parent '%.64s', which is not a bone",
                    label, name, pv->valuestring);
    if (fparent[i] == (int32_t)i)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' is its own parent", label, name);
  }
  if (root_bone < 0)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no root bone (every bone has a parent: a cycle)",
                  label);

  /* Depth-first order from the root, children in file order, so that parents come first. */
  for (i = 0; i < nb; i++)
    if (fparent[i] >= 0) child_off[fparent[i] + 1]++;
  for (i = 0; i < nb; i++) child_off[i + 1] += child_off[i];
  for (i = 0; i < nb; i++)
    if (fparent[i] >= 0) child[child_off[fparent[i]] + fill[fparent[i]]++] = (uint32_t)i;
  size_t top = 0, n_ord = 0;
  stack[top++] = root_bone;
  while (top) {
    int32_t b = stack[--top];
    order[n_ord++] = b;
    for (uint32_t e = child_off[b + 1]; e > child_off[b]; e--) stack[top++] = (int32_t)child[e - 1];
  }
  if (n_ord != nb) {
    for (i = 0; i < nb; i++) newidx[i] = -1;
    for (i = 0; i < n_ord; i++) newidx[order[i]] = 0;
    for (i = 0; i < nb && newidx[i] == 0; i++) {
    }
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bones form a parent cycle (through '%s')", label,
                  i < nb ? s->names[i] : "?");
  }
  for (i = 0; i < nb; i++) newidx[order[i]] = (int32_t)i;

  /* Everything else, written at the sorted index. The names move last. */
  sorted_names = hfc_calloc_array(nb, sizeof *sorted_names);
  if (!sorted_names) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  size_t ref_fill = 0;
  for (size_t o = 0; o < nb; o++) {
    size_t fi = (size_t)order[o];
    const cJSON *b = items[fi];
    const char *name = s->names[fi];
    memcpy(sorted_names[o], name, NAME_MAX_);
    s->parents[o] = fparent[fi] < 0 ? -1 : newidx[fparent[fi]];
    const char *head = opt_string(b, "head", label, name, &rc);
    if (rc < 0) goto fail_sorted;
    const char *tail = opt_string(b, "tail", label, name, &rc);
    if (rc < 0) goto fail_sorted;
    if (!head || !tail) {
      rc = hfc_error_set(HFC_EFORMAT, "%s: bone '%s' has no '%s' joint", label, name,
                         head ? "tail" : "head");
      goto fail_sorted;
    }
    rc = joint_position(joints, head, positions, n_vertices, label, name, s->heads + 3 * o);
    if (rc < 0) goto fail_sorted;
    rc = joint_position(joints, tail, positions, n_vertices, label, name, s->tails + 3 * o);
    if (rc < 0) goto fail_sorted;
    const char *plane = opt_string(b, "rotation_plane", label, name, &rc);
    if (rc < 0) goto fail_sorted;
    const cJSON *roll = cJSON_GetObjectItemCaseSensitive(b, "roll");
    if (plane) {
      const cJSON *pl =
          cJSON_IsObject(planes) ? cJSON_GetObjectItemCaseSensitive(planes, plane) : NULL;
      if (!pl) {
        rc =
            hfc_error_set(HFC_EFORMAT, "%s: bone '%s' uses plane '%.64s', which is not in 'planes'",
                          label, name, plane);
        goto fail_sorted;
      }
      if (!cJSON_IsArray(pl) || cJSON_GetArraySize(pl) != 3) {
        rc = hfc_error_set(HFC_EFORMAT, "%s: plane '%.64s' is not an array of 3 joint names", label,
                           plane);
        goto fail_sorted;
      }
      int k = 0;
      for (const cJSON *jn = pl->child; jn; jn = jn->next, k++) {
        if (!cJSON_IsString(jn)) {
          rc = hfc_error_set(HFC_EFORMAT, "%s: plane '%.64s' entry %d is %s, not a joint name",
                             label, plane, k, json_type(jn));
          goto fail_sorted;
        }
        rc = joint_position(joints, jn->valuestring, positions, n_vertices, label, name,
                            s->plane_points + 9 * o + 3 * k);
        if (rc < 0) goto fail_sorted;
      }
      s->roll_kind[o] = 1;
    } else if (roll && !cJSON_IsNull(roll)) {
      if (!cJSON_IsNumber(roll) || !isfinite(roll->valuedouble)) {
        rc =
            hfc_error_set(HFC_EFORMAT, "%s: bone '%s': 'roll' is not a finite number", label, name);
        goto fail_sorted;
      }
      s->roll_kind[o] = 2;
      s->rolls[o] = roll->valuedouble;
    }
    const cJSON *refs = ref_list(b);
    s->ref_offsets[o] = (uint32_t)ref_fill;
    if (refs && !cJSON_IsArray(refs)) {
      rc = hfc_error_set(HFC_EFORMAT, "%s: bone '%s': reference list is %s, not an array", label,
                         name, json_type(refs));
      goto fail_sorted;
    }
    if (refs && refs->child) {
      for (const cJSON *r = refs->child; r; r = r->next) {
        if (!cJSON_IsString(r)) {
          rc = hfc_error_set(HFC_EFORMAT, "%s: bone '%s': reference is %s, not a bone name", label,
                             name, json_type(r));
          goto fail_sorted;
        }
        rc = copy_name(s->refs[ref_fill], r->valuestring, label, "reference");
        if (rc < 0) goto fail_sorted;
        int dup = 0;
        for (size_t k = s->ref_offsets[o]; k < ref_fill && !dup; k++)
          dup = strcmp(s->refs[k], s->refs[ref_fill]) == 0;
        if (!dup) ref_fill++;
      }
    } else {
      memcpy(s->refs[ref_fill++], name, NAME_MAX_);
    }
  }
  s->ref_offsets[nb] = (uint32_t)ref_fill;
  free(s->names);
  s->names = sorted_names;
  sorted_names = NULL;
  *out = s;
  s = NULL;
fail_sorted:
out:
  free(sorted_names);
  hfc_makehuman_skel_free(s);
  cJSON_Delete(root);
  free(items);
  free(fparent);
  free(order);
  free(newidx);
  free(stack);
  free(child_off);
  free(child);
  free(fill);
  return rc;
}

/* ---------------------------------------------------------------------------------------------
 * .mhw */

void hfc_makehuman_weights_free(hfc_makehuman_weights *w) {
  if (!w) return;
  free(w->names);
  free(w->offsets);
  free(w->vertices);
  free(w->weights);
  free(w);
}

int hfc_makehuman_weights_parse(const void *buf, size_t n, const char *label, size_t n_vertices,
                                hfc_makehuman_weights **out) {
  *out = NULL;
  cJSON *root = NULL;
  hfc_makehuman_weights *w = NULL;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, json_parse(buf, n, label, &root), out);
  const cJSON *ws = cJSON_GetObjectItemCaseSensitive(root, "weights");
  if (!cJSON_IsObject(ws))
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: 'weights' is %s, not an object", label, json_type(ws));
  size_t nb = 0, ne = 0;
  for (const cJSON *b = ws->child; b; b = b->next) {
    nb++;
    if (!cJSON_IsArray(b))
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: weights of bone '%.64s' are %s, not an array", label,
                    b->string ? b->string : "", json_type(b));
    ne += (size_t)cJSON_GetArraySize(b);
  }
  if (ne > UINT32_MAX) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: too many weights", label);
  w = hfc_calloc_array(1, sizeof *w);
  if (!w) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  w->n_bones = nb;
  HFC_NEW_ZEROED(w->names, nb);
  HFC_NEW_ZEROED(w->offsets, nb + 1);
  HFC_NEW_ARRAY(w->vertices, ne);
  HFC_NEW_ARRAY(w->weights, ne);
  if (!w->names || !w->offsets || !w->vertices || !w->weights)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  size_t bi = 0, e = 0;
  for (const cJSON *b = ws->child; b; b = b->next, bi++) {
    HFC_CHECK_GOTO(rc, copy_name(w->names[bi], b->string ? b->string : "", label, "bone"), out);
    for (size_t k = 0; k < bi; k++)
      if (strcmp(w->names[k], w->names[bi]) == 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: bone '%s' appears twice", label, w->names[bi]);
    char where[NAME_MAX_ + 16];
    snprintf(where, sizeof where, "bone '%s'", w->names[bi]);
    for (const cJSON *p = b->child; p; p = p->next, e++) {
      if (!cJSON_IsArray(p) || cJSON_GetArraySize(p) != 2)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %s: entry %zu is not a [vertex, weight] pair",
                      label, where, e - w->offsets[bi]);
      HFC_CHECK_GOTO(rc, json_vertex(p->child, n_vertices, label, where, &w->vertices[e]), out);
      const cJSON *wv = p->child->next;
      if (!cJSON_IsNumber(wv))
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %s: weight is %s, not a number", label, where,
                      json_type(wv));
      double x = wv->valuedouble;
      if (!isfinite(x) || x < 0.0 || x > 1e6)
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: %s: weight %g is not a finite number >= 0", label,
                      where, x);
      w->weights[e] = (float)x;
    }
    w->offsets[bi + 1] = (uint32_t)e;
  }
  *out = w;
  w = NULL;
out:
  hfc_makehuman_weights_free(w);
  cJSON_Delete(root);
  return rc;
}

/* ---------------------------------------------------------------------------------------------
 * .target */

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

int hfc_makehuman_target_parse(const void *buf, size_t n, const char *label, size_t n_vertices,
                               size_t *n_entries, uint32_t **vertices, float **deltas) {
  *n_entries = 0;
  *vertices = NULL;
  *deltas = NULL;
  const char *t = buf;
  size_t n_lines = 1;
  for (size_t i = 0; i < n; i++) n_lines += t[i] == '\n';
  uint32_t *vs = hfc_malloc_array(n_lines, sizeof *vs);
  float *ds = hfc_malloc_array(n_lines, 3 * sizeof *ds);
  if (!vs || !ds) {
    free(vs);
    free(ds);
    return hfc__enomem_name_file(HFC_ENOMEM, label);
  }
  size_t ne = 0, line = 0, pos = 0;
  int rc = HFC_OK;
  while (pos < n) {
    line++;
    size_t end = pos;
    while (end < n && t[end] != '\n') end++;
    size_t p = pos;
    pos = end + 1;
    while (p < end && is_space(t[p])) p++;
    if (p == end || t[p] == '#') continue;
    const char *tok[5];
    size_t len[5];
    int nt = 0;
    while (p < end && nt < 5) {
      tok[nt] = t + p;
      while (p < end && !is_space(t[p])) p++;
      len[nt] = (size_t)(t + p - tok[nt]);
      nt++;
      while (p < end && is_space(t[p])) p++;
    }
    if (nt != 4) {
      rc = hfc_error_set(HFC_EFORMAT, "%s:%zu: expected 'vertex dx dy dz' (4 fields)", label, line);
      goto fail;
    }
    int64_t idx;
    char show[48];
    if (hfc__parse_int64(tok[0], len[0], &idx) < 0) {
      rc = hfc_error_set(HFC_EFORMAT, "%s:%zu: bad vertex index '%s'", label, line,
                         hfc__show_token(tok[0], len[0], show));
      goto fail;
    }
    if (idx < 0 || (uint64_t)idx >= n_vertices) {
      rc = hfc_error_set(HFC_ERANGE, "%s:%zu: vertex index %lld out of range (%zu vertices)", label,
                         line, (long long)idx, n_vertices);
      goto fail;
    }
    for (int a = 0; a < 3; a++) {
      double d;
      if (hfc__parse_double(tok[1 + a], len[1 + a], &d) < 0) {
        rc = hfc_error_set(HFC_EFORMAT, "%s:%zu: bad number '%s'", label, line,
                           hfc__show_token(tok[1 + a], len[1 + a], show));
        goto fail;
      }
      if (!isfinite(d) || fabs(d) > 1e30) {
        rc = hfc_error_set(HFC_ERANGE, "%s:%zu: offset is not finite", label, line);
        goto fail;
      }
      ds[3 * ne + a] = (float)d;
    }
    vs[ne++] = (uint32_t)idx;
  }
  *n_entries = ne;
  *vertices = vs;
  *deltas = ds;
  return HFC_OK;
fail:
  free(vs);
  free(ds);
  return rc;
}

/* ---------------------------------------------------------------------------------------------
 * Small 3-vector and 4x4 helpers */

static double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void cross3(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static double norm3(const double *a) { return sqrt(dot3(a, a)); }

/* Inverse of a rigid transform (rotation + translation). */
static void rigid_inverse(const double *M, double *R) {
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) R[4 * r + c] = M[4 * c + r];
    R[4 * r + 3] = -(M[r] * M[3] + M[4 + r] * M[7] + M[8 + r] * M[11]);
  }
  R[12] = R[13] = R[14] = 0.0;
  R[15] = 1.0;
}

static void mat_mul(const double *A, const double *B, double *C) {
  for (int r = 0; r < 4; r++)
    for (int c = 0; c < 4; c++) {
      double s = 0.0;
      for (int k = 0; k < 4; k++) s += A[4 * r + k] * B[4 * k + c];
      C[4 * r + c] = s;
    }
}

static void xform_point(const double *M, const double *p, double *q) {
  for (int r = 0; r < 3; r++)
    q[r] = M[4 * r] * p[0] + M[4 * r + 1] * p[1] + M[4 * r + 2] * p[2] + M[4 * r + 3];
}

/* Blender's bone matrix without roll: the shortest rotation taking +Y to y (unit); for y
 * within 1e-12 of -Y, a half turn about Z, as Blender does. Writes the X and Z columns. */
static void y_to_dir(const double *y, double *x, double *z) {
  const double Y[3] = {0, 1, 0};
  double ax[3];
  cross3(Y, y, ax);
  double s = norm3(ax), c = y[1];
  if (s < 1e-12) {
    double sg = c > 0 ? 1.0 : -1.0;
    x[0] = sg, x[1] = 0, x[2] = 0;
    z[0] = 0, z[1] = 0, z[2] = 1;
    return;
  }
  double k[3] = {ax[0] / s, ax[1] / s, ax[2] / s};
  const double e[2][3] = {{1, 0, 0}, {0, 0, 1}};
  double *o[2] = {x, z};
  for (int i = 0; i < 2; i++) {
    double kv[3];
    cross3(k, e[i], kv);
    double kd = dot3(k, e[i]);
    for (int a = 0; a < 3; a++) o[i][a] = e[i][a] * c + kv[a] * s + k[a] * kd * (1.0 - c);
  }
}

/* World rest frame of bone b (file units, columns X Y Z, origin = head) in F[16].
 * parent_x: the parent's X axis (fallback for a degenerate plane), or NULL. */
static void bone_frame(const hfc_makehuman_skel *s, size_t b, const double *parent_x, double *F) {
  double y[3];
  for (int a = 0; a < 3; a++) y[a] = s->tails[3 * b + a] - s->heads[3 * b + a];
  double ly = norm3(y);
  if (ly < 1e-12) {
    y[0] = 0, y[1] = 1, y[2] = 0;
  } else {
    for (int a = 0; a < 3; a++) y[a] /= ly;
  }
  double x[3], z[3], bx[3], bz[3];
  y_to_dir(y, bx, bz);
  int have_x = 0;
  if (s->roll_kind[b] == 1) {
    /* X is the plane normal n = (q2 - q1) x (q1 - q0), made perpendicular to Y. */
    const double *q = s->plane_points + 9 * b;
    double u[3], v[3], nrm[3];
    for (int a = 0; a < 3; a++) u[a] = q[6 + a] - q[3 + a], v[a] = q[3 + a] - q[a];
    cross3(u, v, nrm);
    double ln = norm3(nrm);
    if (ln > 1e-12) {
      double d = dot3(nrm, y) / ln;
      for (int a = 0; a < 3; a++) x[a] = nrm[a] / ln - d * y[a];
      double lx = norm3(x);
      if (lx > 1e-6) {
        for (int a = 0; a < 3; a++) x[a] /= lx;
        have_x = 1;
      }
    }
    if (!have_x && parent_x) {
      /* Fallback 1: the parent's X made perpendicular to Y. */
      double d = dot3(parent_x, y);
      for (int a = 0; a < 3; a++) x[a] = parent_x[a] - d * y[a];
      double lx = norm3(x);
      if (lx > 1e-6) {
        for (int a = 0; a < 3; a++) x[a] /= lx;
        have_x = 1;
      }
    }
  } else if (s->roll_kind[b] == 2) {
    double cr = cos(s->rolls[b]), sr = sin(s->rolls[b]);
    for (int a = 0; a < 3; a++) x[a] = cr * bx[a] - sr * bz[a];
    have_x = 1;
  }
  if (!have_x) /* roll 0 (and fallback 2 of a degenerate plane) */
    for (int a = 0; a < 3; a++) x[a] = bx[a];
  cross3(x, y, z);
  for (int r = 0; r < 3; r++) {
    F[4 * r + 0] = x[r];
    F[4 * r + 1] = y[r];
    F[4 * r + 2] = z[r];
    F[4 * r + 3] = s->heads[3 * b + r];
  }
  F[12] = F[13] = F[14] = 0.0;
  F[15] = 1.0;
}

/* ---------------------------------------------------------------------------------------------
 * DOF limits: one symmetric bound (degrees) for the 3 axes, by the bone's first default-rig
 * reference name. The first matching prefix wins; the root joint is always unlimited. */

typedef struct {
  const char *prefix;
  double deg;
} limit_row;

static const limit_row LIMITS[] = {
    {"spine", 90},     {"neck", 90},       {"head", 90},      {"pelvis", 60},
    {"clavicle", 60},  {"shoulder", 60},   {"breast", 45},    {"upperarm", 180},
    {"lowerarm", 180}, {"upperleg", 180},  {"lowerleg", 180}, {"wrist", 120},
    {"foot", 120},     {"metacarpal", 60}, {"finger", 120},   {"toe", 90},
    {"jaw", 45},       {"eye", 60},        {"tongue", 60},    {"", 60}, /* face bones */
};

static double limit_for(const char *ref) {
  for (size_t i = 0; i < sizeof LIMITS / sizeof LIMITS[0]; i++)
    if (strncmp(ref, LIMITS[i].prefix, strlen(LIMITS[i].prefix)) == 0)
      return LIMITS[i].deg * (M_PI / 180.0);
  return M_PI;
}

/* ---------------------------------------------------------------------------------------------
 * Rigidity labels (per vertex) and their s_i. */

enum { LBL_SKIN = 0, LBL_FACE, LBL_HANDS, LBL_FEET, LBL_TIGHTS, LBL_SKIRT, N_LBL };
static const float LABEL_RIGIDITY[N_LBL] = {50.0f, 100.0f, 100.0f, 100.0f, 15.0f, 5.0f};

/* 1 when default bone b is anc or below it. */
static int below(const hfc_makehuman_skel *d, int32_t b, int32_t anc) {
  for (; b >= 0 && anc >= 0; b = d->parents[b])
    if (b == anc) return 1;
  return 0;
}

/* ---------------------------------------------------------------------------------------------
 * OpenPose keypoint table. */

enum { KP_JOINT_HEAD, KP_JOINT_TAIL, KP_MIDHIP, KP_NOSE, KP_PUPIL, KP_EAR, KP_HEEL, KP_FACE };

typedef struct {
  const char *name;
  int kind;
  const char *bone; /* default-rig bone, side 'R' / 'L' for the vertex kinds */
} kp_def;

static const kp_def BODY25[HFC_MAKEHUMAN_N_BODY] = {
    {"nose", KP_NOSE, NULL},
    {"neck", KP_JOINT_HEAD, "neck01"},
    {"rshoulder", KP_JOINT_HEAD, "upperarm01.R"},
    {"relbow", KP_JOINT_HEAD, "lowerarm01.R"},
    {"rwrist", KP_JOINT_HEAD, "wrist.R"},
    {"lshoulder", KP_JOINT_HEAD, "upperarm01.L"},
    {"lelbow", KP_JOINT_HEAD, "lowerarm01.L"},
    {"lwrist", KP_JOINT_HEAD, "wrist.L"},
    {"midhip", KP_MIDHIP, "root"},
    {"rhip", KP_JOINT_HEAD, "upperleg01.R"},
    {"rknee", KP_JOINT_HEAD, "lowerleg01.R"},
    {"rankle", KP_JOINT_HEAD, "foot.R"},
    {"lhip", KP_JOINT_HEAD, "upperleg01.L"},
    {"lknee", KP_JOINT_HEAD, "lowerleg01.L"},
    {"lankle", KP_JOINT_HEAD, "foot.L"},
    {"reye", KP_PUPIL, "R"},
    {"leye", KP_PUPIL, "L"},
    {"rear", KP_EAR, "R"},
    {"lear", KP_EAR, "L"},
    {"lbigtoe", KP_JOINT_TAIL, "toe1-2.L"},
    {"lsmalltoe", KP_JOINT_TAIL, "toe5-3.L"},
    {"lheel", KP_HEEL, "L"},
    {"rbigtoe", KP_JOINT_TAIL, "toe1-2.R"},
    {"rsmalltoe", KP_JOINT_TAIL, "toe5-3.R"},
    {"rheel", KP_HEEL, "R"},
};

static const char *const HAND_KP[HFC_MAKEHUMAN_N_HAND] = {
    "wrist",  "thumb1", "thumb2",  "thumb3",  "thumb4",  "index1",  "index2",
    "index3", "index4", "middle1", "middle2", "middle3", "middle4", "ring1",
    "ring2",  "ring3",  "ring4",   "pinky1",  "pinky2",  "pinky3",  "pinky4"};

/* The 68-point (iBUG / Multi-PIE) face layout of OpenPose, points 0..67, as a frontal template:
 * x to the subject's left (+X), y up, in units of the inter-pupil distance, origin midway
 * between the pupils. Hand-made: average facial proportions, with the nose, mouth and chin
 * heights read off a frontal view of the hm08 base mesh (nose tip -0.56, mouth corners -1.10,
 * chin -1.82). Approximate by design. */
static const double FACE_TEMPLATE[68][2] = {
    /* jaw 0..16, subject's right ear -> chin -> left ear */
    {-1.10, -0.10},
    {-1.08, -0.40},
    {-1.04, -0.70},
    {-0.98, -0.98},
    {-0.88, -1.25},
    {-0.74, -1.48},
    {-0.56, -1.65},
    {-0.30, -1.77},
    {0.00, -1.82},
    {0.30, -1.77},
    {0.56, -1.65},
    {0.74, -1.48},
    {0.88, -1.25},
    {0.98, -0.98},
    {1.04, -0.70},
    {1.08, -0.40},
    {1.10, -0.10},
    /* right brow 17..21 (outer -> inner), left brow 22..26 (inner -> outer) */
    {-0.95, 0.30},
    {-0.80, 0.40},
    {-0.62, 0.45},
    {-0.43, 0.43},
    {-0.22, 0.38},
    {0.22, 0.38},
    {0.43, 0.43},
    {0.62, 0.45},
    {0.80, 0.40},
    {0.95, 0.30},
    /* nose bridge 27..30 (top -> tip), nose base 31..35 (right -> left) */
    {0.00, 0.00},
    {0.00, -0.19},
    {0.00, -0.38},
    {0.00, -0.56},
    {-0.27, -0.66},
    {-0.14, -0.68},
    {0.00, -0.69},
    {0.14, -0.68},
    {0.27, -0.66},
    /* right eye 36..41 (outer corner, upper lid, inner corner, lower lid) */
    {-0.76, 0.00},
    {-0.60, 0.10},
    {-0.40, 0.10},
    {-0.24, 0.00},
    {-0.40, -0.09},
    {-0.60, -0.09},
    /* left eye 42..47 (inner corner, upper lid, outer corner, lower lid) */
    {0.24, 0.00},
    {0.40, 0.10},
    {0.60, 0.10},
    {0.76, 0.00},
    {0.60, -0.09},
    {0.40, -0.09},
    /* outer lip 48..59 (right corner, upper lip, left corner, lower lip) */
    {-0.40, -1.10},
    {-0.25, -1.02},
    {-0.09, -0.98},
    {0.00, -0.99},
    {0.09, -0.98},
    {0.25, -1.02},
    {0.40, -1.10},
    {0.25, -1.18},
    {0.10, -1.24},
    {0.00, -1.25},
    {-0.10, -1.24},
    {-0.25, -1.18},
    /* inner lip 60..67 */
    {-0.32, -1.10},
    {-0.12, -1.08},
    {0.00, -1.08},
    {0.12, -1.08},
    {0.32, -1.10},
    {0.12, -1.12},
    {0.00, -1.12},
    {-0.12, -1.12},
};

/* ---------------------------------------------------------------------------------------------
 * The loader */

typedef struct mh_ctx {
  const char *dir;
  hfc_makehuman_opts o;
  char path_obj[4096], path_dskel[4096], path_rskel[4096], path_dw[4096], path_mw[4096];
  hfc_mesh *full;          /* base.obj */
  hfc_makehuman_skel *dsk; /* default.mhskel */
  hfc_makehuman_skel *rsk; /* the rig (== dsk for the default rig) */
  hfc_makehuman_weights *dw, *mw;
  uint32_t *vmap;  /* [mesh n_vertices] base.obj index */
  int32_t *inv;    /* [full n_vertices] mesh index or -1 */
  int32_t *d2r;    /* [dsk n_bones] rig joint of each default bone */
  int32_t *dbone;  /* [full n_vertices] dominant default bone (-1: none) */
  uint8_t *labels; /* [mesh n_vertices] */
  double *B;       /* [16 * n_joints] rest world transforms (scaled) */
} mh_ctx;

static int read_file(const char *path, uint8_t **buf, size_t *n) {
  return hfc_file_read_all(path, MH_FILE_LIMIT, buf, n);
}

static int load_skel(const char *path, const hfc_mesh *full, hfc_makehuman_skel **out) {
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(read_file(path, &buf, &n));
  int rc = hfc_makehuman_skel_parse(buf, n, path, full->positions, full->n_vertices, out);
  free(buf);
  return rc;
}

static int load_weights(const char *path, size_t nv, hfc_makehuman_weights **out) {
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(read_file(path, &buf, &n));
  int rc = hfc_makehuman_weights_parse(buf, n, path, nv, out);
  free(buf);
  return rc;
}

static int mk_path(char *buf, size_t cap, const char *dir, const char *rel) {
  int k = snprintf(buf, cap, "%s/%s", dir, rel);
  HFC_RETURN_ERROR_IF(k < 0 || (size_t)k >= cap, HFC_ERANGE, "%s: path too long", dir);
  return HFC_OK;
}

/* Extracts body (+ cloth) from the full mesh and scales it. */
static int build_mesh(mh_ctx *x, hfc_character *c) {
  const hfc_mesh *m = x->full;
  int64_t gb = hfc_mesh_find_group(m, "body");
  HFC_RETURN_ERROR_IF(gb < 0, HFC_EFORMAT, "%s: no group 'body'", x->path_obj);
  int64_t gc = -1;
  if (x->o.clothing != HFC_MAKEHUMAN_CLOTHING_NONE) {
    gc = hfc_mesh_find_group(m, CLOTH_GROUPS[x->o.clothing]);
    HFC_RETURN_ERROR_IF(gc < 0, HFC_EFORMAT, "%s: no group '%s'", x->path_obj,
                        CLOTH_GROUPS[x->o.clothing]);
  }
  uint8_t *keep = hfc_malloc_array(m->n_faces ? m->n_faces : 1, 1);
  if (!keep) return HFC_ENOMEM;
  for (size_t f = 0; f < m->n_faces; f++)
    keep[f] = m->face_groups[f] == (uint32_t)gb || (gc >= 0 && m->face_groups[f] == (uint32_t)gc);
  int rc = hfc_mesh_extract_faces(m, keep, &c->mesh, &x->vmap);
  free(keep);
  HFC_FORWARD_IF_ERROR(rc);
  free(c->mesh->colors); /* no albedo: other modules make it */
  c->mesh->colors = NULL;
  for (size_t i = 0; i < 3 * c->mesh->n_vertices; i++)
    c->mesh->positions[i] = (float)(c->mesh->positions[i] * x->o.unit_scale);
  HFC_NEW_ARRAY(x->inv, m->n_vertices);
  if (!x->inv) return HFC_ENOMEM;
  for (size_t i = 0; i < m->n_vertices; i++) x->inv[i] = -1;
  for (size_t i = 0; i < c->mesh->n_vertices; i++) x->inv[x->vmap[i]] = (int32_t)i;
  return HFC_OK;
}

static int build_skeleton(mh_ctx *x, hfc_character *c) {
  const hfc_makehuman_skel *s = x->rsk;
  size_t nj = s->n_bones;
  hfc_skeleton *sk = &c->skeleton;
  HFC_FORWARD_IF_ERROR(hfc_skeleton_alloc(sk, nj, 3 * nj));
  HFC_NEW_ARRAY(x->B, 16 * nj);
  if (!x->B) return HFC_ENOMEM;
  for (size_t j = 0; j < nj; j++) {
    memcpy(sk->names[j], s->names[j], NAME_MAX_);
    sk->parents[j] = s->parents[j];
    double px[3], *ppx = NULL;
    if (s->parents[j] >= 0) {
      const double *P = x->B + 16 * (size_t)s->parents[j];
      px[0] = P[0], px[1] = P[4], px[2] = P[8];
      ppx = px;
    }
    double *F = x->B + 16 * j;
    bone_frame(s, j, ppx, F);
    F[3] *= x->o.unit_scale, F[7] *= x->o.unit_scale, F[11] *= x->o.unit_scale;
    double *L = sk->rest_local + 16 * j;
    if (s->parents[j] < 0) {
      memcpy(L, F, 16 * sizeof *L);
    } else {
      double Pinv[16];
      rigid_inverse(x->B + 16 * (size_t)s->parents[j], Pinv);
      mat_mul(Pinv, F, L);
      L[12] = L[13] = L[14] = 0.0;
      L[15] = 1.0;
    }
    sk->dof_offsets[j + 1] = (uint32_t)(3 * (j + 1));
    double lim = j == 0 ? INFINITY : limit_for(s->refs[s->ref_offsets[j]]);
    for (int a = 0; a < 3; a++) {
      hfc_dof *d = sk->dofs + 3 * j + a;
      d->axis[0] = a == 0, d->axis[1] = a == 1, d->axis[2] = a == 2;
      d->lo = -lim;
      d->hi = lim;
    }
  }
  return HFC_OK;
}

/* Default bone -> rig joint: the first rig bone (sorted order) whose list names it, else the
 * nearest mapped ancestor, else rig joint 0. Default bones are sorted, so parents map first. */
static int map_default_bones(mh_ctx *x) {
  const hfc_makehuman_skel *d = x->dsk, *r = x->rsk;
  HFC_NEW_ARRAY(x->d2r, d->n_bones);
  if (!x->d2r) return HFC_ENOMEM;
  for (size_t b = 0; b < d->n_bones; b++) {
    int32_t m = r == d ? (int32_t)b : -1; /* the default rig maps onto itself */
    for (size_t j = 0; j < r->n_bones && m < 0; j++)
      for (uint32_t e = r->ref_offsets[j]; e < r->ref_offsets[j + 1] && m < 0; e++)
        if (strcmp(r->refs[e], d->names[b]) == 0) m = (int32_t)j;
    if (m < 0) m = d->parents[b] >= 0 ? x->d2r[d->parents[b]] : 0;
    x->d2r[b] = m;
  }
  return HFC_OK;
}

typedef struct {
  uint32_t v;
  int32_t j;
  float w;
} entry;

static int cmp_vj(const void *a, const void *b) {
  const entry *p = a, *q = b;
  if (p->v != q->v) return p->v < q->v ? -1 : 1;
  return (p->j > q->j) - (p->j < q->j);
}

static int cmp_w_desc(const void *a, const void *b) {
  const entry *p = a, *q = b;
  if (p->w != q->w) return p->w > q->w ? -1 : 1;
  return (p->j > q->j) - (p->j < q->j);
}

static int build_skin(mh_ctx *x, hfc_character *c) {
  const hfc_makehuman_weights *w = x->mw ? x->mw : x->dw;
  const char *wpath = x->mw ? x->path_mw : x->path_dw;
  size_t nv = c->mesh->n_vertices;
  entry *es = NULL;
  int rc = HFC_OK;
  size_t ne = 0;
  HFC_NEW_ARRAY(es, w->offsets[w->n_bones]);
  if (!es) return HFC_ENOMEM;
  for (size_t b = 0; b < w->n_bones; b++) {
    int32_t j;
    if (x->mw) {
      j = hfc_makehuman_skel_find(x->rsk, w->names[b]);
    } else {
      int32_t db = hfc_makehuman_skel_find(x->dsk, w->names[b]);
      j = db < 0 ? -1 : x->d2r[db];
    }
    if (j < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: weights for bone '%s', which is not in %s", wpath,
                    w->names[b], x->mw ? x->path_rskel : x->path_dskel);
    for (uint32_t e = w->offsets[b]; e < w->offsets[b + 1]; e++) {
      int32_t v = x->inv[w->vertices[e]];
      if (v < 0 || !(w->weights[e] > 0.0f)) continue;
      es[ne++] = (entry){(uint32_t)v, j, w->weights[e]};
    }
  }
  qsort(es, ne, sizeof *es, cmp_vj);
  /* Merge duplicates (several default bones -> one joint), then find the width. */
  size_t m = 0;
  for (size_t e = 0; e < ne; e++) {
    if (m && es[m - 1].v == es[e].v && es[m - 1].j == es[e].j)
      es[m - 1].w += es[e].w;
    else
      es[m++] = es[e];
  }
  size_t width = 1, start = 0;
  for (size_t e = 0; e <= m; e++)
    if (e == m || es[e].v != es[start].v) {
      size_t k = e - start;
      if (k > width) width = k;
      start = e;
    }
  if (width > (size_t)x->o.max_influences) width = (size_t)x->o.max_influences;
  c->n_influences = width;
  HFC_NEW_ARRAY(c->skin_joints, nv * width);
  HFC_NEW_ZEROED(c->skin_weights, nv * width);
  if (!c->skin_joints || !c->skin_weights) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < nv * width; i++) c->skin_joints[i] = -1;
  size_t e = 0;
  for (size_t v = 0; v < nv; v++) {
    size_t s0 = e;
    while (e < m && es[e].v == v) e++;
    if (e == s0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: vertex %u has no skin weight", wpath,
                    (unsigned)x->vmap[v]);
    qsort(es + s0, e - s0, sizeof *es, cmp_w_desc);
    size_t k = e - s0 < width ? e - s0 : width;
    double sum = 0.0;
    for (size_t q = 0; q < k; q++) sum += es[s0 + q].w;
    for (size_t q = 0; q < k; q++) {
      c->skin_joints[v * width + q] = es[s0 + q].j;
      c->skin_weights[v * width + q] = (float)(es[s0 + q].w / sum);
    }
    /* Exact renormalisation in float: put the rounding remainder on the largest weight. */
    double fs = 0.0;
    for (size_t q = 0; q < k; q++) fs += c->skin_weights[v * width + q];
    c->skin_weights[v * width] = (float)(c->skin_weights[v * width] + (1.0 - fs));
  }
out:
  free(es);
  return rc;
}

/* Dominant default bone of every base.obj vertex (from the default weights), then labels. */
static int build_labels(mh_ctx *x, hfc_character *c) {
  const hfc_makehuman_skel *d = x->dsk;
  size_t nf = x->full->n_vertices, nv = c->mesh->n_vertices;
  float *best = NULL;
  HFC_NEW_ARRAY(x->dbone, nf);
  HFC_NEW_ZEROED(best, nf);
  HFC_NEW_ARRAY(x->labels, nv);
  HFC_NEW_ARRAY(c->rigidity, nv);
  if (!x->dbone || !best || !x->labels || !c->rigidity) {
    free(best);
    return HFC_ENOMEM;
  }
  for (size_t i = 0; i < nf; i++) x->dbone[i] = -1;
  for (size_t b = 0; b < x->dw->n_bones; b++) {
    int32_t db = hfc_makehuman_skel_find(d, x->dw->names[b]);
    if (db < 0) {
      free(best);
      return hfc_error_set(HFC_EFORMAT, "%s: weights for bone '%s', which is not in %s", x->path_dw,
                           x->dw->names[b], x->path_dskel);
    }
    for (uint32_t e = x->dw->offsets[b]; e < x->dw->offsets[b + 1]; e++) {
      uint32_t v = x->dw->vertices[e];
      float wv = x->dw->weights[e];
      if (wv > best[v] || (wv == best[v] && wv > 0 && db < x->dbone[v])) {
        best[v] = wv;
        x->dbone[v] = db;
      }
    }
  }
  free(best);
  int32_t head = hfc_makehuman_skel_find(d, "head");
  int32_t hands[2] = {hfc_makehuman_skel_find(d, "wrist.L"), hfc_makehuman_skel_find(d, "wrist.R")};
  int32_t feet[2] = {hfc_makehuman_skel_find(d, "foot.L"), hfc_makehuman_skel_find(d, "foot.R")};
  int64_t gs = hfc_mesh_find_group(x->full, "helper-skirt");
  int64_t gt = hfc_mesh_find_group(x->full, "helper-tights");
  uint8_t *grp = hfc_calloc_array(nf, 1); /* 1 skirt, 2 tights */
  if (!grp) return HFC_ENOMEM;
  const hfc_mesh *m = x->full;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint8_t g = (int64_t)m->face_groups[f] == gs ? 1 : (int64_t)m->face_groups[f] == gt ? 2 : 0;
    if (g)
      for (uint32_t k = m->face_offsets[f]; k < m->face_offsets[f + 1]; k++)
        grp[m->face_vertices[k]] = g;
  }
  for (size_t i = 0; i < nv; i++) {
    uint32_t fv = x->vmap[i];
    int32_t b = x->dbone[fv];
    uint8_t l = LBL_SKIN;
    if (grp[fv] == 1)
      l = LBL_SKIRT;
    else if (grp[fv] == 2)
      l = LBL_TIGHTS;
    else if (below(d, b, head))
      l = LBL_FACE;
    else if (below(d, b, hands[0]) || below(d, b, hands[1]))
      l = LBL_HANDS;
    else if (below(d, b, feet[0]) || below(d, b, feet[1]))
      l = LBL_FEET;
    x->labels[i] = l;
    c->rigidity[i] = LABEL_RIGIDITY[l];
  }
  free(grp);
  return HFC_OK;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

static int build_blendshapes(mh_ctx *x, hfc_character *c) {
  char tdir[4096];
  HFC_FORWARD_IF_ERROR(mk_path(tdir, sizeof tdir, x->dir, "targets/expression-units-caucasian"));
  DIR *dp = opendir(tdir);
  HFC_RETURN_ERROR_IF(!dp, HFC_ENOENT, "%s: cannot open folder", tdir);
  char **names = NULL;
  size_t nn = 0, cap = 0;
  int rc = HFC_OK;
  uint32_t *bv = NULL;
  float *bd = NULL;
  size_t total = 0, total_cap = 0;
  for (struct dirent *de; (de = readdir(dp));) {
    size_t len = strlen(de->d_name);
    if (len <= 7 || strcmp(de->d_name + len - 7, ".target") != 0) continue;
    if (nn == cap) {
      size_t nc = cap ? 2 * cap : 64;
      char **t = hfc_realloc_array(names, nc, sizeof *names);
      if (!t) {
        rc = HFC_ENOMEM;
        break;
      }
      names = t;
      cap = nc;
    }
    names[nn] = hfc_strdup(de->d_name);
    if (!names[nn]) {
      rc = HFC_ENOMEM;
      break;
    }
    nn++;
  }
  closedir(dp);
  if (rc < 0) goto out;
  if (nn == 0) HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s: no .target files", tdir);
  qsort(names, nn, sizeof *names, cmp_str);
  c->n_blendshapes = nn;
  HFC_NEW_ZEROED(c->blend_names, nn);
  HFC_NEW_ZEROED(c->blend_offsets, nn + 1);
  if (!c->blend_names || !c->blend_offsets) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t b = 0; b < nn; b++) {
    char path[4096 + 256];
    snprintf(path, sizeof path, "%s/%s", tdir, names[b]);
    size_t len = strlen(names[b]) - 7;
    if (len >= NAME_MAX_)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: name longer than %d bytes", path, NAME_MAX_ - 1);
    memcpy(c->blend_names[b], names[b], len);
    uint8_t *buf = NULL;
    size_t n = 0, ne = 0;
    uint32_t *tv = NULL;
    float *td = NULL;
    HFC_CHECK_GOTO(rc, read_file(path, &buf, &n), out);
    rc = hfc_makehuman_target_parse(buf, n, path, x->full->n_vertices, &ne, &tv, &td);
    free(buf);
    if (rc < 0) goto out;
    if (total + ne > total_cap) {
      size_t nc = total_cap ? 2 * total_cap : 4096;
      while (nc < total + ne) nc *= 2;
      uint32_t *t1 = hfc_realloc_array(bv, nc, sizeof *bv);
      if (t1) bv = t1;
      float *t2 = t1 ? hfc_realloc_array(bd, nc, 3 * sizeof *bd) : NULL;
      if (t2) bd = t2;
      if (!t1 || !t2) {
        free(tv);
        free(td);
        HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
      }
      total_cap = nc;
    }
    for (size_t e = 0; e < ne; e++) {
      int32_t v = x->inv[tv[e]];
      if (v < 0) continue; /* eyes, teeth, tongue: not in the mesh */
      bv[total] = (uint32_t)v;
      for (int a = 0; a < 3; a++) bd[3 * total + a] = (float)(td[3 * e + a] * x->o.unit_scale);
      total++;
    }
    free(tv);
    free(td);
    if (total > UINT32_MAX) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: too many entries", path);
    c->blend_offsets[b + 1] = (uint32_t)total;
  }
  c->blend_vertices = bv ? bv : hfc_malloc_array(1, sizeof *bv);
  c->blend_deltas = bd ? bd : hfc_malloc_array(1, sizeof *bd);
  bv = NULL;
  bd = NULL;
  if (!c->blend_vertices || !c->blend_deltas) rc = HFC_ENOMEM;
out:
  for (size_t i = 0; i < nn; i++) free(names[i]);
  free(names);
  free(bv);
  free(bd);
  return rc;
}

/* Centre and mean radius of the vertices of a base.obj group (file units). */
static int group_sphere(const hfc_mesh *m, const char *path, const char *group, double c[3],
                        double *r) {
  int64_t g = hfc_mesh_find_group(m, group);
  HFC_RETURN_ERROR_IF(g < 0, HFC_EFORMAT, "%s: no group '%s'", path, group);
  double s[3] = {0, 0, 0};
  size_t k = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (m->face_groups[f] == (uint32_t)g)
      for (uint32_t q = m->face_offsets[f]; q < m->face_offsets[f + 1]; q++, k++)
        for (int a = 0; a < 3; a++) s[a] += m->positions[3 * (size_t)m->face_vertices[q] + a];
  HFC_RETURN_ERROR_IF(k == 0, HFC_EFORMAT, "%s: group '%s' has no faces", path, group);
  for (int a = 0; a < 3; a++) c[a] = s[a] / (double)k;
  double rs = 0;
  for (size_t f = 0; f < m->n_faces; f++)
    if (m->face_groups[f] == (uint32_t)g)
      for (uint32_t q = m->face_offsets[f]; q < m->face_offsets[f + 1]; q++) {
        const float *p = m->positions + 3 * (size_t)m->face_vertices[q];
        double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        rs += norm3(d);
      }
  *r = rs / (double)k;
  return HFC_OK;
}

/* Landmark l at rest position p (file units) attached to joint j. */
static void set_landmark(mh_ctx *x, hfc_character *c, size_t l, const char *name, int32_t j,
                         const double *p) {
  snprintf(c->landmark_names[l], NAME_MAX_, "%s", name);
  c->landmark_joints[l] = j;
  double q[3] = {p[0] * x->o.unit_scale, p[1] * x->o.unit_scale, p[2] * x->o.unit_scale}, Binv[16];
  rigid_inverse(x->B + 16 * (size_t)j, Binv);
  xform_point(Binv, q, c->landmark_offsets + 3 * l);
}

/* Landmark on mesh vertex v (mesh index), attached to its largest-weight joint. */
static void vertex_landmark(mh_ctx *x, hfc_character *c, size_t l, const char *name, size_t v) {
  const float *fp = x->full->positions + 3 * (size_t)x->vmap[v];
  double p[3] = {fp[0], fp[1], fp[2]};
  set_landmark(x, c, l, name, c->skin_joints[v * c->n_influences], p);
}

static int bone_point(mh_ctx *x, const char *bone, int tail, int32_t *j, double p[3]) {
  int32_t b = hfc_makehuman_skel_find(x->dsk, bone);
  HFC_RETURN_ERROR_IF(b < 0, HFC_EFORMAT, "%s: no bone '%s' (needed for the keypoints)",
                      x->path_dskel, bone);
  memcpy(p, (tail ? x->dsk->tails : x->dsk->heads) + 3 * (size_t)b, 3 * sizeof *p);
  *j = x->d2r[b];
  return HFC_OK;
}

static int build_landmarks(mh_ctx *x, hfc_character *c) {
  const size_t NL = HFC_MAKEHUMAN_N_KEYPOINTS;
  size_t nv = c->mesh->n_vertices;
  const hfc_mesh *full = x->full;
  c->n_landmarks = NL;
  HFC_NEW_ZEROED(c->landmark_names, NL);
  HFC_NEW_ARRAY(c->landmark_joints, NL);
  HFC_NEW_ARRAY(c->landmark_offsets, 3 * NL);
  if (!c->landmark_names || !c->landmark_joints || !c->landmark_offsets) return HFC_ENOMEM;
  /* Eyes: pupil = eyeball centre + radius along +Z (the eyes look forward at rest). */
  double ec[2][3], er[2], pupil[2][3];
  HFC_FORWARD_IF_ERROR(group_sphere(full, x->path_obj, "helper-r-eye", ec[0], &er[0]));
  HFC_FORWARD_IF_ERROR(group_sphere(full, x->path_obj, "helper-l-eye", ec[1], &er[1]));
  int32_t eye_j[2];
  for (int s = 0; s < 2; s++) {
    memcpy(pupil[s], ec[s], sizeof ec[s]);
    pupil[s][2] += er[s];
    double dummy[3];
    HFC_FORWARD_IF_ERROR(bone_point(x, s ? "eye.L" : "eye.R", 0, &eye_j[s], dummy));
  }
  const double ox = 0.5 * (pupil[0][0] + pupil[1][0]), oy = 0.5 * (pupil[0][1] + pupil[1][1]);
  const double iod = pupil[1][0] - pupil[0][0];
  HFC_RETURN_ERROR_IF(!(iod > 0), HFC_EFORMAT, "%s: the left eye is not at +X of the right eye",
                      x->path_obj);
  /* Face vertices: snap each template point to the frontmost face-labelled vertex within
   * 0.08 IOD of it in x-y, else to the face vertex nearest in x-y. */
  int32_t face_v[68];
  for (int k = 0; k < 68; k++) {
    double tx = ox + iod * FACE_TEMPLATE[k][0], ty = oy + iod * FACE_TEMPLATE[k][1];
    int32_t best = -1, near = -1;
    double bz = -INFINITY, bd = INFINITY, rad2 = (0.08 * iod) * (0.08 * iod);
    for (size_t v = 0; v < nv; v++) {
      if (x->labels[v] != LBL_FACE) continue;
      const float *p = full->positions + 3 * (size_t)x->vmap[v];
      double d2 = (p[0] - tx) * (p[0] - tx) + (p[1] - ty) * (p[1] - ty);
      if (d2 <= rad2 && p[2] > bz) bz = p[2], best = (int32_t)v;
      if (d2 < bd) bd = d2, near = (int32_t)v;
    }
    HFC_RETURN_ERROR_IF(near < 0, HFC_EFORMAT, "%s: no face vertices for the keypoints",
                        x->path_obj);
    face_v[k] = best >= 0 ? best : near;
  }
  /* Ears: the most lateral face vertex between 0.7 IOD below and 0.1 IOD above the pupils;
   * heels: the foot vertex minimising z + y (back and bottom). */
  int32_t ear[2] = {-1, -1}, heel[2] = {-1, -1};
  double ebest[2] = {-INFINITY, -INFINITY}, hbest[2] = {INFINITY, INFINITY};
  for (size_t v = 0; v < nv; v++) {
    const float *p = full->positions + 3 * (size_t)x->vmap[v];
    int side = p[0] > 0; /* 0: right (-X), 1: left */
    if (x->labels[v] == LBL_FACE && p[1] >= oy - 0.7 * iod && p[1] <= oy + 0.1 * iod) {
      double lat = side ? p[0] : -p[0];
      if (lat > ebest[side]) ebest[side] = lat, ear[side] = (int32_t)v;
    }
    if (x->labels[v] == LBL_FEET && p[2] + p[1] < hbest[side])
      hbest[side] = p[2] + p[1], heel[side] = (int32_t)v;
  }
  HFC_RETURN_ERROR_IF(ear[0] < 0 || ear[1] < 0 || heel[0] < 0 || heel[1] < 0, HFC_EFORMAT,
                      "%s: no ear or heel vertices for the keypoints", x->path_obj);
  char nm[NAME_MAX_];
  for (int k = 0; k < HFC_MAKEHUMAN_N_BODY; k++) {
    const kp_def *d = BODY25 + k;
    size_t l = HFC_MAKEHUMAN_KP_BODY + (size_t)k;
    snprintf(nm, sizeof nm, "body_%02d_%s", k, d->name);
    int side = d->bone && d->bone[0] == 'L' && d->bone[1] == '\0';
    int32_t j;
    double p[3];
    switch (d->kind) {
      case KP_JOINT_HEAD:
      case KP_JOINT_TAIL:
        HFC_FORWARD_IF_ERROR(bone_point(x, d->bone, d->kind == KP_JOINT_TAIL, &j, p));
        set_landmark(x, c, l, nm, j, p);
        break;
      case KP_MIDHIP: {
        double a[3], b[3];
        int32_t ja;
        HFC_FORWARD_IF_ERROR(bone_point(x, "upperleg01.L", 0, &ja, a));
        HFC_FORWARD_IF_ERROR(bone_point(x, "upperleg01.R", 0, &ja, b));
        HFC_FORWARD_IF_ERROR(bone_point(x, d->bone, 0, &j, p));
        for (int q = 0; q < 3; q++) p[q] = 0.5 * (a[q] + b[q]);
        set_landmark(x, c, l, nm, j, p);
        break;
      }
      case KP_NOSE:
        vertex_landmark(x, c, l, nm, (size_t)face_v[30]);
        break;
      case KP_PUPIL:
        set_landmark(x, c, l, nm, eye_j[side], pupil[side]);
        break;
      case KP_EAR:
        vertex_landmark(x, c, l, nm, (size_t)ear[side]);
        break;
      default: /* KP_HEEL */
        vertex_landmark(x, c, l, nm, (size_t)heel[side]);
        break;
    }
  }
  for (int h = 0; h < 2; h++) { /* left hand, then right */
    const char sd = h == 0 ? 'L' : 'R';
    size_t base = h == 0 ? HFC_MAKEHUMAN_KP_LHAND : HFC_MAKEHUMAN_KP_RHAND;
    for (int k = 0; k < HFC_MAKEHUMAN_N_HAND; k++) {
      char bone[32];
      int tail = 0;
      if (k == 0) {
        snprintf(bone, sizeof bone, "wrist.%c", sd);
      } else {
        int finger = (k - 1) / 4 + 1, step = (k - 1) % 4; /* 0..3: heads of -1..-3, tail of -3 */
        snprintf(bone, sizeof bone, "finger%d-%d.%c", finger, step < 3 ? step + 1 : 3, sd);
        tail = step == 3;
      }
      snprintf(nm, sizeof nm, "%s_%02d_%s", h == 0 ? "lhand" : "rhand", k, HAND_KP[k]);
      int32_t j;
      double p[3];
      HFC_FORWARD_IF_ERROR(bone_point(x, bone, tail, &j, p));
      set_landmark(x, c, base + (size_t)k, nm, j, p);
    }
  }
  for (int k = 0; k < HFC_MAKEHUMAN_N_FACE; k++) {
    snprintf(nm, sizeof nm, "face_%02d", k);
    size_t l = HFC_MAKEHUMAN_KP_FACE + (size_t)k;
    if (k < 68)
      vertex_landmark(x, c, l, nm, (size_t)face_v[k]);
    else /* 68 right pupil, 69 left pupil */
      set_landmark(x, c, l, nm, eye_j[k - 68], pupil[k - 68]);
  }
  return HFC_OK;
}

int hfc_makehuman_load(const char *dir, const hfc_makehuman_opts *opts, hfc_character **out) {
  *out = NULL;
  mh_ctx x;
  memset(&x, 0, sizeof x);
  x.dir = dir;
  if (opts)
    x.o = *opts;
  else
    hfc_makehuman_opts_default(&x.o);
  HFC_FORWARD_IF_ERROR(hfc_makehuman_opts_check(&x.o));
  hfc_character *c = NULL;
  int rc = HFC_OK;
  char rel[256];
  HFC_CHECK_GOTO(rc, mk_path(x.path_obj, sizeof x.path_obj, dir, "mesh/base.obj"), out);
  HFC_CHECK_GOTO(rc, mk_path(x.path_dskel, sizeof x.path_dskel, dir, "rigs/default.mhskel"), out);
  HFC_CHECK_GOTO(rc, mk_path(x.path_dw, sizeof x.path_dw, dir, "rigs/default_weights.mhw"), out);
  snprintf(rel, sizeof rel, "rigs/%s.mhskel", RIG_NAMES[x.o.rig]);
  HFC_CHECK_GOTO(rc, mk_path(x.path_rskel, sizeof x.path_rskel, dir, rel), out);
  snprintf(rel, sizeof rel, "rigs/mpfb2_weights.%s.json", RIG_NAMES[x.o.rig]);
  HFC_CHECK_GOTO(rc, mk_path(x.path_mw, sizeof x.path_mw, dir, rel), out);

  HFC_CHECK_GOTO(rc, hfc_obj_read(x.path_obj, &x.full), out);
  if (x.full->n_groups == 0) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no groups", x.path_obj);
  HFC_CHECK_GOTO(rc, load_skel(x.path_dskel, x.full, &x.dsk), out);
  if (x.o.rig == HFC_MAKEHUMAN_RIG_DEFAULT)
    x.rsk = x.dsk;
  else
    HFC_CHECK_GOTO(rc, load_skel(x.path_rskel, x.full, &x.rsk), out);
  HFC_CHECK_GOTO(rc, load_weights(x.path_dw, x.full->n_vertices, &x.dw), out);
  if (x.o.weights == HFC_MAKEHUMAN_WEIGHTS_MPFB2)
    HFC_CHECK_GOTO(rc, load_weights(x.path_mw, x.full->n_vertices, &x.mw), out);

  HFC_CHECK_GOTO(rc, hfc_character_create(&c), out);
  snprintf(c->name, sizeof c->name, "makehuman-%s", RIG_NAMES[x.o.rig]);
  HFC_CHECK_GOTO(rc, build_mesh(&x, c), out);
  HFC_CHECK_GOTO(rc, build_skeleton(&x, c), out);
  HFC_CHECK_GOTO(rc, map_default_bones(&x), out);
  HFC_CHECK_GOTO(rc, build_skin(&x, c), out);
  HFC_CHECK_GOTO(rc, build_labels(&x, c), out);
  if (x.o.expressions) HFC_CHECK_GOTO(rc, build_blendshapes(&x, c), out);
  if (x.o.keypoints) HFC_CHECK_GOTO(rc, build_landmarks(&x, c), out);
  HFC_CHECK_GOTO(rc, hfc_character_validate(c, dir), out);
  *out = c;
  c = NULL;
out:
  if (rc == HFC_ENOMEM && !strstr(hfc_error_message(), dir)) hfc__enomem_name_file(rc, dir);
  hfc_character_free(c);
  hfc_mesh_free(x.full);
  if (x.rsk != x.dsk) hfc_makehuman_skel_free(x.rsk);
  hfc_makehuman_skel_free(x.dsk);
  hfc_makehuman_weights_free(x.dw);
  hfc_makehuman_weights_free(x.mw);
  free(x.vmap);
  free(x.inv);
  free(x.d2r);
  free(x.dbone);
  free(x.labels);
  free(x.B);
  return rc;
}

int hfc_makehuman_landmark_positions(const hfc_character *c, const double *G, double *out) {
  size_t nj = c->skeleton.n_joints;
  double *B = NULL;
  if (!G) {
    HFC_NEW_ARRAY(B, 16 * (nj ? nj : 1));
    if (!B) return HFC_ENOMEM;
    hfc_skeleton_rest_world(&c->skeleton, B);
    G = B;
  }
  for (size_t l = 0; l < c->n_landmarks; l++) {
    int32_t j = c->landmark_joints[l];
    if (j < 0 || (size_t)j >= nj) {
      free(B);
      return hfc_error_set(HFC_ERANGE, "%s: landmark %zu joint %d out of range", c->name, l,
                           (int)j);
    }
    xform_point(G + 16 * (size_t)j, c->landmark_offsets + 3 * l, out + 3 * l);
  }
  free(B);
  return HFC_OK;
}
