/* OpenPose JSON keypoint frames: cJSON parses, we validate the layout and every value, and we
 * write the text ourselves (cJSON would print 17 significant digits of the float's double). */
#include "io/hfc_openpose.h"

#include <cjson/cJSON.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_json.h"

/* ---------------------------------------------------------------------------------------------
 * Joint names */

static const char *const BODY25_NAMES[HFC_OPENPOSE_BODY25_POINTS] = {
    "Nose", "Neck",    "RShoulder", "RElbow", "RWrist",  "LShoulder", "LElbow", "LWrist", "MidHip",
    "RHip", "RKnee",   "RAnkle",    "LHip",   "LKnee",   "LAnkle",    "REye",   "LEye",   "REar",
    "LEar", "LBigToe", "LSmallToe", "LHeel",  "RBigToe", "RSmallToe", "RHeel"};

static const char *const COCO_NAMES[HFC_OPENPOSE_COCO_POINTS] = {
    "Nose",  "Neck",   "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "RHip",
    "RKnee", "RAnkle", "LHip",      "LKnee",  "LAnkle", "REye",      "LEye",   "REar",   "LEar"};

static const char *const HAND_NAMES[HFC_OPENPOSE_HAND_POINTS] = {
    "Wrist",  "Thumb1", "Thumb2",  "Thumb3",  "Thumb4",  "Index1",  "Index2",
    "Index3", "Index4", "Middle1", "Middle2", "Middle3", "Middle4", "Ring1",
    "Ring2",  "Ring3",  "Ring4",   "Pinky1",  "Pinky2",  "Pinky3",  "Pinky4"};

static const char *const FACE_NAMES[HFC_OPENPOSE_FACE_POINTS] = {
    "Jaw0",        "Jaw1",        "Jaw2",        "Jaw3",        "Jaw4",         "Jaw5",
    "Jaw6",        "Jaw7",        "Jaw8",        "Jaw9",        "Jaw10",        "Jaw11",
    "Jaw12",       "Jaw13",       "Jaw14",       "Jaw15",       "Jaw16",        "RBrow0",
    "RBrow1",      "RBrow2",      "RBrow3",      "RBrow4",      "LBrow0",       "LBrow1",
    "LBrow2",      "LBrow3",      "LBrow4",      "NoseBridge0", "NoseBridge1",  "NoseBridge2",
    "NoseBridge3", "NoseBase0",   "NoseBase1",   "NoseBase2",   "NoseBase3",    "NoseBase4",
    "REye0",       "REye1",       "REye2",       "REye3",       "REye4",        "REye5",
    "LEye0",       "LEye1",       "LEye2",       "LEye3",       "LEye4",        "LEye5",
    "MouthOuter0", "MouthOuter1", "MouthOuter2", "MouthOuter3", "MouthOuter4",  "MouthOuter5",
    "MouthOuter6", "MouthOuter7", "MouthOuter8", "MouthOuter9", "MouthOuter10", "MouthOuter11",
    "MouthInner0", "MouthInner1", "MouthInner2", "MouthInner3", "MouthInner4",  "MouthInner5",
    "MouthInner6", "MouthInner7", "RPupil",      "LPupil"};

const char *hfc_openpose_body25_name(int idx) {
  return idx >= 0 && idx < HFC_OPENPOSE_BODY25_POINTS ? BODY25_NAMES[idx] : NULL;
}
const char *hfc_openpose_coco_name(int idx) {
  return idx >= 0 && idx < HFC_OPENPOSE_COCO_POINTS ? COCO_NAMES[idx] : NULL;
}
const char *hfc_openpose_hand_name(int idx) {
  return idx >= 0 && idx < HFC_OPENPOSE_HAND_POINTS ? HAND_NAMES[idx] : NULL;
}
const char *hfc_openpose_face_name(int idx) {
  return idx >= 0 && idx < HFC_OPENPOSE_FACE_POINTS ? FACE_NAMES[idx] : NULL;
}
const char *hfc_openpose_pose_name(int n_points, int idx) {
  if (n_points == HFC_OPENPOSE_BODY25_POINTS) return hfc_openpose_body25_name(idx);
  if (n_points == HFC_OPENPOSE_COCO_POINTS) return hfc_openpose_coco_name(idx);
  return NULL;
}

/* ---------------------------------------------------------------------------------------------
 * Parts */

static const char *const PART_KEYS[HFC_OPENPOSE_N_PARTS] = {
    "pose_keypoints_2d", "face_keypoints_2d", "hand_left_keypoints_2d", "hand_right_keypoints_2d"};
/* OpenPose 1.0 and 1.1 wrote these before the 3-D arrays arrived. */
static const char *const LEGACY_KEYS[HFC_OPENPOSE_N_PARTS] = {
    "pose_keypoints", "face_keypoints", "hand_left_keypoints", "hand_right_keypoints"};
static const char *const KEYS_3D[HFC_OPENPOSE_N_PARTS] = {
    "pose_keypoints_3d", "face_keypoints_3d", "hand_left_keypoints_3d", "hand_right_keypoints_3d"};

const char *hfc_openpose_part_key(hfc_openpose_part part) {
  return part >= 0 && part < HFC_OPENPOSE_N_PARTS ? PART_KEYS[part] : NULL;
}

static hfc_openpose_keypoint *part_points(hfc_openpose_person *p, int part) {
  switch (part) {
    case HFC_OPENPOSE_POSE:
      return p->pose;
    case HFC_OPENPOSE_FACE:
      return p->face;
    case HFC_OPENPOSE_HAND_LEFT:
      return p->hand_left;
    default:
      return p->hand_right;
  }
}

/* Points a person carries for a part: the fixed size, or the body model's count. */
static int part_count(const hfc_openpose_person *p, int part) {
  switch (part) {
    case HFC_OPENPOSE_POSE:
      return p->present[part] ? p->n_pose_points : 0;
    case HFC_OPENPOSE_FACE:
      return p->present[part] ? HFC_OPENPOSE_FACE_POINTS : 0;
    default:
      return p->present[part] ? HFC_OPENPOSE_HAND_POINTS : 0;
  }
}

static const char *point_name(const hfc_openpose_person *p, int part, int k) {
  switch (part) {
    case HFC_OPENPOSE_POSE:
      return hfc_openpose_pose_name(p->n_pose_points, k);
    case HFC_OPENPOSE_FACE:
      return hfc_openpose_face_name(k);
    default:
      return hfc_openpose_hand_name(k);
  }
}

static const char *model_name(int n_points) {
  return n_points == HFC_OPENPOSE_BODY25_POINTS ? "BODY_25" : "COCO";
}

/* ---------------------------------------------------------------------------------------------
 * Frames */

int hfc_openpose_frame_create(int32_t n_people, hfc_openpose_frame **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(n_people < 0 || n_people > HFC_OPENPOSE_MAX_PEOPLE, HFC_ERANGE,
                      "%d people is not in [0, %d]", (int)n_people, HFC_OPENPOSE_MAX_PEOPLE);
  hfc_openpose_frame *f = calloc(1, sizeof *f);
  HFC_RETURN_ERROR_IF(!f, HFC_ENOMEM, "out of memory");
  HFC_NEW_ZEROED(f->people, (size_t)n_people);
  if (!f->people) {
    free(f);
    return HFC_ENOMEM;
  }
  f->n_people = n_people;
  for (int32_t i = 0; i < n_people; i++) f->people[i].person_id = -1;
  *out = f;
  return HFC_OK;
}

void hfc_openpose_frame_free(hfc_openpose_frame *frame) {
  if (!frame) return;
  free(frame->people);
  free(frame);
}

/* One rule for the reader and the writer. `index` is the value's index in the JSON array. */
static int check_value(const char *label, int person, int part, int index, double v) {
  HFC_RETURN_ERROR_IF(!isfinite(v), HFC_ERANGE, "%s: people[%d].%s[%d]: not a finite number", label,
                      person, PART_KEYS[part], index);
  /* The midpoint between FLT_MAX and 2^128: anything at or above it rounds to inf as a float. */
  HFC_RETURN_ERROR_IF(fabs(v) >= 0x1.ffffffp+127, HFC_ERANGE,
                      "%s: people[%d].%s[%d]: %g is out of the float range", label, person,
                      PART_KEYS[part], index, v);
  return HFC_OK;
}

static int check_confidence(const char *label, const hfc_openpose_person *p, int person, int part,
                            int k, double c) {
  const char *name = point_name(p, part, k);
  HFC_RETURN_ERROR_IF(c < 0, HFC_ERANGE,
                      "%s: people[%d].%s[%d]: confidence %g is negative (keypoint %d, %s)", label,
                      person, PART_KEYS[part], 3 * k + 2, c, k, name);
  HFC_RETURN_ERROR_IF(c > 1.0 + HFC_OPENPOSE_CONFIDENCE_SLACK, HFC_ERANGE,
                      "%s: people[%d].%s[%d]: confidence %g is above 1 (keypoint %d, %s)", label,
                      person, PART_KEYS[part], 3 * k + 2, c, k, name);
  return HFC_OK;
}

/* The body model of the first person with a pose fixes the frame's; OpenPose never mixes. */
static int check_same_model(const hfc_openpose_frame *f, const char *label) {
  int first = -1;
  for (int32_t i = 0; i < f->n_people; i++) {
    const hfc_openpose_person *p = &f->people[i];
    if (!p->present[HFC_OPENPOSE_POSE]) continue;
    if (first < 0) {
      first = (int)i;
      continue;
    }
    int n0 = f->people[first].n_pose_points;
    HFC_RETURN_ERROR_IF(p->n_pose_points != n0, HFC_EMISMATCH,
                        "%s: people[%d].pose_keypoints_2d has %d points (%s) but people[%d] has "
                        "%d (%s); one frame holds one body model",
                        label, (int)i, (int)p->n_pose_points, model_name(p->n_pose_points), first,
                        (int)n0, model_name(n0));
  }
  return HFC_OK;
}

int hfc_openpose_frame_check(const hfc_openpose_frame *f, const char *label) {
  if (!label) label = "keypoints";
  HFC_RETURN_ERROR_IF(!f, HFC_EINVAL, "%s: no frame", label);
  HFC_RETURN_ERROR_IF(
      f->n_people < 0 || f->n_people > HFC_OPENPOSE_MAX_PEOPLE || (f->n_people > 0 && !f->people),
      HFC_ERANGE, "%s: %d people is not in [0, %d]", label, (int)f->n_people,
      HFC_OPENPOSE_MAX_PEOPLE);
  for (int32_t i = 0; i < f->n_people; i++) {
    hfc_openpose_person *p = &f->people[i];
    if (p->present[HFC_OPENPOSE_POSE]) {
      HFC_RETURN_ERROR_IF(p->n_pose_points != HFC_OPENPOSE_BODY25_POINTS &&
                              p->n_pose_points != HFC_OPENPOSE_COCO_POINTS,
                          HFC_ERANGE, "%s: people[%d]: %d pose points, expected 25 or 18", label,
                          (int)i, (int)p->n_pose_points);
    }
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++) {
      const hfc_openpose_keypoint *kp = part_points(p, part);
      int n = part_count(p, part);
      for (int k = 0; k < n; k++) {
        HFC_FORWARD_IF_ERROR(check_value(label, (int)i, part, 3 * k, kp[k].x));
        HFC_FORWARD_IF_ERROR(check_value(label, (int)i, part, 3 * k + 1, kp[k].y));
        HFC_FORWARD_IF_ERROR(check_value(label, (int)i, part, 3 * k + 2, kp[k].confidence));
        HFC_FORWARD_IF_ERROR(check_confidence(label, p, (int)i, part, k, kp[k].confidence));
      }
    }
  }
  return check_same_model(f, label);
}

/* ---------------------------------------------------------------------------------------------
 * Reading */

static const char *json_type(const cJSON *j) {
  if (cJSON_IsNumber(j)) return "number";
  if (cJSON_IsString(j)) return "string";
  if (cJSON_IsArray(j)) return "array";
  if (cJSON_IsObject(j)) return "object";
  if (cJSON_IsBool(j)) return "boolean";
  if (cJSON_IsNull(j)) return "null";
  return "invalid value";
}

static int array_length(const cJSON *a) {
  int n = 0;
  for (const cJSON *c = a->child; c; c = c->next) n++;
  return n;
}

static int is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

static void line_col(const char *s, size_t pos, int *line, int *col) {
  *line = 1;
  *col = 1;
  for (size_t i = 0; i < pos; i++) {
    if (s[i] == '\n') {
      (*line)++;
      *col = 1;
    } else {
      (*col)++;
    }
  }
}

static int syntax_error(const char *label, const char *buf, size_t n, const char *err) {
  size_t pos = err && err >= buf && err <= buf + n ? (size_t)(err - buf) : 0;
  size_t last = n;
  while (last > 0 && is_ws(buf[last - 1])) last--;
  int line, col;
  int inside = hfc_json_ends_inside_value(buf, n);
  if (inside == 2 || (inside == 1 && pos + 1 >= last)) {
    line_col(buf, last, &line, &col);
    return hfc_error_set(HFC_EFORMAT,
                         "%s: truncated JSON (ends inside a value at line %d, column %d)", label,
                         line, col);
  }
  line_col(buf, pos, &line, &col);
  return hfc_error_set(HFC_EFORMAT, "%s: not valid JSON (syntax error at line %d, column %d)",
                       label, line, col);
}

static int parse_part(const cJSON *arr, const char *key, int person, int part, const char *label,
                      hfc_openpose_person *p) {
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(arr), HFC_EFORMAT, "%s: people[%d].%s is not an array (%s)",
                      label, person, key, json_type(arr));
  int n = array_length(arr);
  if (n == 0) return HFC_OK; /* part not present */
  int n_points;
  if (part == HFC_OPENPOSE_POSE) {
    HFC_RETURN_ERROR_IF(n != 3 * HFC_OPENPOSE_BODY25_POINTS && n != 3 * HFC_OPENPOSE_COCO_POINTS,
                        HFC_EFORMAT,
                        "%s: people[%d].%s has %d values, expected 75 (BODY_25: 25 x 3) or 54 "
                        "(COCO: 18 x 3)",
                        label, person, key, n);
    n_points = n / 3;
    p->n_pose_points = n_points;
  } else {
    n_points = part == HFC_OPENPOSE_FACE ? HFC_OPENPOSE_FACE_POINTS : HFC_OPENPOSE_HAND_POINTS;
    HFC_RETURN_ERROR_IF(n != 3 * n_points, HFC_EFORMAT,
                        "%s: people[%d].%s has %d values, expected %d (%d x 3)", label, person, key,
                        n, 3 * n_points, n_points);
  }
  p->present[part] = 1;
  hfc_openpose_keypoint *dst = part_points(p, part);
  int i = 0;
  for (const cJSON *c = arr->child; c; c = c->next, i++) {
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(c), HFC_EFORMAT,
                        "%s: people[%d].%s[%d] is not a number (%s)", label, person, key, i,
                        json_type(c));
    HFC_FORWARD_IF_ERROR(check_value(label, person, part, i, c->valuedouble));
    double v = c->valuedouble;
    if (i % 3 == 2) {
      HFC_FORWARD_IF_ERROR(check_confidence(label, p, person, part, i / 3, v));
      if (v > 1.0) v = 1.0;
    }
    float *field = i % 3 == 0 ? &dst[i / 3].x : i % 3 == 1 ? &dst[i / 3].y : &dst[i / 3].confidence;
    *field = (float)v;
  }
  return HFC_OK;
}

static int parse_person_id(const cJSON *j, int person, const char *label, int32_t *id) {
  const cJSON *v = j;
  if (cJSON_IsArray(j)) {
    int n = array_length(j);
    if (n == 0) {
      *id = -1;
      return HFC_OK;
    }
    HFC_RETURN_ERROR_IF(n != 1, HFC_EFORMAT, "%s: people[%d].person_id has %d values, expected 1",
                        label, person, n);
    v = j->child;
  }
  HFC_RETURN_ERROR_IF(!cJSON_IsNumber(v), HFC_EFORMAT,
                      "%s: people[%d].person_id is not an integer (%s)", label, person,
                      json_type(v));
  double d = v->valuedouble;
  HFC_RETURN_ERROR_IF(!(d >= -2147483648.0 && d <= 2147483647.0) || d != floor(d), HFC_ERANGE,
                      "%s: people[%d].person_id: %g is not a 32-bit integer", label, person, d);
  *id = (int32_t)d;
  return HFC_OK;
}

static int parse_person(const cJSON *obj, int person, const char *label, hfc_openpose_person *p) {
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(obj), HFC_EFORMAT, "%s: people[%d] is not an object (%s)",
                      label, person, json_type(obj));
  const cJSON *parts[HFC_OPENPOSE_N_PARTS] = {NULL};
  const char *part_key[HFC_OPENPOSE_N_PARTS] = {NULL};
  const cJSON *id = NULL;
  for (const cJSON *c = obj->child; c; c = c->next) {
    const char *k = c->string ? c->string : "";
    if (strcmp(k, "person_id") == 0) {
      HFC_RETURN_ERROR_IF(id, HFC_EFORMAT, "%s: people[%d] has \"person_id\" twice", label, person);
      id = c;
      continue;
    }
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++) {
      if (strcmp(k, KEYS_3D[part]) == 0) {
        HFC_RETURN_ERROR_IF(!cJSON_IsArray(c), HFC_EFORMAT,
                            "%s: people[%d].%s is not an array (%s)", label, person, k,
                            json_type(c));
        HFC_RETURN_ERROR_IF(c->child, HFC_EUNSUPPORTED,
                            "%s: people[%d].%s is not empty: 3-D keypoints are not supported",
                            label, person, k);
      }
      if (strcmp(k, PART_KEYS[part]) == 0 || strcmp(k, LEGACY_KEYS[part]) == 0) {
        if (parts[part] && strcmp(part_key[part], k) == 0)
          return hfc_error_set(HFC_EFORMAT, "%s: people[%d] has \"%s\" twice", label, person, k);
        HFC_RETURN_ERROR_IF(parts[part], HFC_EFORMAT, "%s: people[%d] has both \"%s\" and \"%s\"",
                            label, person, part_key[part], k);
        parts[part] = c;
        part_key[part] = k;
      }
    }
  }
  p->person_id = -1;
  if (id) HFC_FORWARD_IF_ERROR(parse_person_id(id, person, label, &p->person_id));
  for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
    if (parts[part])
      HFC_FORWARD_IF_ERROR(parse_part(parts[part], part_key[part], person, part, label, p));
  return HFC_OK;
}

static int parse_tree(const cJSON *root, const char *label, hfc_openpose_frame **out) {
  HFC_RETURN_ERROR_IF(!cJSON_IsObject(root), HFC_EFORMAT,
                      "%s: the top level is a JSON %s, not an object", label, json_type(root));
  const cJSON *people = NULL, *version = NULL;
  for (const cJSON *c = root->child; c; c = c->next) {
    const char *k = c->string ? c->string : "";
    if (strcmp(k, "people") == 0) {
      HFC_RETURN_ERROR_IF(people, HFC_EFORMAT, "%s: \"people\" appears twice", label);
      people = c;
    } else if (strcmp(k, "version") == 0) {
      HFC_RETURN_ERROR_IF(version, HFC_EFORMAT, "%s: \"version\" appears twice", label);
      version = c;
    }
  }
  HFC_RETURN_ERROR_IF(version && !cJSON_IsNumber(version), HFC_EFORMAT,
                      "%s: version is not a number (%s)", label, json_type(version));
  HFC_RETURN_ERROR_IF(!people, HFC_EFORMAT,
                      "%s: no \"people\" array: not an OpenPose keypoint file", label);
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(people), HFC_EFORMAT, "%s: people is not an array (%s)", label,
                      json_type(people));
  int n = array_length(people);
  HFC_RETURN_ERROR_IF(n > HFC_OPENPOSE_MAX_PEOPLE, HFC_ERANGE,
                      "%s: %d people, more than the limit of %d", label, n,
                      HFC_OPENPOSE_MAX_PEOPLE);
  hfc_openpose_frame *f;
  HFC_FORWARD_IF_ERROR(hfc_openpose_frame_create(n, &f));
  int rc = HFC_OK, i = 0;
  for (const cJSON *c = people->child; c; c = c->next, i++)
    HFC_CHECK_GOTO(rc, parse_person(c, i, label, &f->people[i]), out);
  HFC_CHECK_GOTO(rc, check_same_model(f, label), out);
  *out = f;
  f = NULL;
out:
  hfc_openpose_frame_free(f);
  return rc;
}

int hfc_openpose_parse(const void *data, size_t n, const char *label, hfc_openpose_frame **out) {
  *out = NULL;
  if (!label) label = "keypoints";
  HFC_RETURN_ERROR_IF(!data && n, HFC_EINVAL, "%s: no data", label);
  HFC_RETURN_ERROR_IF(n > HFC_OPENPOSE_MAX_BYTES, HFC_ERANGE,
                      "%s: %zu bytes, more than the %zu MiB limit of a keypoint file", label, n,
                      HFC_OPENPOSE_MAX_BYTES >> 20);
  const char *in = data;
  size_t first = 0;
  while (first < n && is_ws(in[first])) first++;
  HFC_RETURN_ERROR_IF(first == n, HFC_EFORMAT, "%s: empty file, not JSON", label);

  /* A private NUL-terminated copy: the fuzzer's and mmap'd buffers are not terminated, and
   * cJSON then never reads past our last byte. */
  char *buf = hfc_malloc_array(n + 1, 1);
  if (!buf) return HFC_ENOMEM;
  memcpy(buf, in, n);
  buf[n] = '\0';
  int rc = HFC_OK;
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(buf, n, &end, 0);
  if (!root) {
    rc = syntax_error(label, buf, n, end);
    goto out;
  }
  size_t pos = end && end >= buf && end <= buf + n ? (size_t)(end - buf) : n;
  while (pos < n && is_ws(buf[pos])) pos++;
  if (pos < n) {
    int line, col;
    line_col(buf, pos, &line, &col);
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                  "%s: unexpected data after the JSON value at line %d, column %d", label, line,
                  col);
  }
  rc = parse_tree(root, label, out);
out:
  cJSON_Delete(root);
  free(buf);
  return rc;
}

int hfc_openpose_read(const char *path, hfc_openpose_frame **out) {
  *out = NULL;
  uint8_t *buf;
  size_t len;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_OPENPOSE_MAX_BYTES, &buf, &len));
  int rc = hfc_openpose_parse(buf, len, path, out);
  free(buf);
  return rc;
}

/* ---------------------------------------------------------------------------------------------
 * Writing */

typedef struct strbuf {
  char *s;
  size_t len, cap;
} strbuf;

static int sb_add(strbuf *b, const char *s, size_t n) {
  if (b->len + n + 1 > b->cap) {
    size_t ncap = b->cap ? b->cap : 4096;
    while (ncap < b->len + n + 1) ncap *= 2;
    char *ns = hfc_realloc_array(b->s, ncap, 1);
    if (!ns) return HFC_ENOMEM;
    b->s = ns;
    b->cap = ncap;
  }
  memcpy(b->s + b->len, s, n);
  b->len += n;
  b->s[b->len] = '\0';
  return HFC_OK;
}

static int sb_str(strbuf *b, const char *s) { return sb_add(b, s, strlen(s)); }

/* The shortest "%.Ng" (N <= 9) that strtof reads back to the same bits; 9 digits always do.
 * Starting at the count of integer digits avoids "1e+03" for 1000. */
static int format_float(char *buf, size_t cap, float v) {
  double a = fabs((double)v);
  int p = 1;
  if (a >= 1.0) {
    p = (int)floor(log10(a)) + 1;
    if (p > 9) p = 9;
    if (p < 1) p = 1;
  }
  for (; p <= 9; p++) {
    snprintf(buf, cap, "%.*g", p, (double)v);
    float back = strtof(buf, NULL);
    if (memcmp(&back, &v, sizeof v) == 0) break;
  }
  return (int)strlen(buf);
}

static int write_part(strbuf *b, const char *key, const hfc_openpose_keypoint *kp, int n) {
  char num[48];
  HFC_FORWARD_IF_ERROR(sb_str(b, ",\""));
  HFC_FORWARD_IF_ERROR(sb_str(b, key));
  HFC_FORWARD_IF_ERROR(sb_str(b, "\":["));
  for (int k = 0; k < n; k++) {
    const float v3[3] = {kp[k].x, kp[k].y, kp[k].confidence};
    for (int j = 0; j < 3; j++) {
      if (k || j) HFC_FORWARD_IF_ERROR(sb_add(b, ",", 1));
      int len = format_float(num, sizeof num, v3[j]);
      HFC_FORWARD_IF_ERROR(sb_add(b, num, (size_t)len));
    }
  }
  return sb_add(b, "]", 1);
}

int hfc_openpose_format(const hfc_openpose_frame *f, const char *label, char **text, size_t *n) {
  *text = NULL;
  *n = 0;
  HFC_FORWARD_IF_ERROR(hfc_openpose_frame_check(f, label));
  strbuf b = {NULL, 0, 0};
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, sb_str(&b, "{\"version\":1.3,\"people\":["), out);
  for (int32_t i = 0; i < f->n_people; i++) {
    hfc_openpose_person *p = &f->people[i];
    char id[40];
    snprintf(id, sizeof id, "%s{\"person_id\":[%d]", i ? "," : "", (int)p->person_id);
    HFC_CHECK_GOTO(rc, sb_str(&b, id), out);
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
      HFC_CHECK_GOTO(rc, write_part(&b, PART_KEYS[part], part_points(p, part), part_count(p, part)),
                     out);
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++)
      HFC_CHECK_GOTO(rc, write_part(&b, KEYS_3D[part], NULL, 0), out);
    HFC_CHECK_GOTO(rc, sb_add(&b, "}", 1), out);
  }
  HFC_CHECK_GOTO(rc, sb_str(&b, "]}\n"), out);
  *text = b.s;
  *n = b.len;
  b.s = NULL;
out:
  free(b.s);
  return rc;
}

int hfc_openpose_write(const char *path, const hfc_openpose_frame *frame) {
  char *text;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_openpose_format(frame, path, &text, &n));
  int rc = hfc_atomic_write_buffer(path, text, n);
  free(text);
  return rc;
}

/* ---------------------------------------------------------------------------------------------
 * Cleaning */

int64_t hfc_openpose_zero_below(hfc_openpose_frame *f, float min_confidence) {
  int64_t n_zeroed = 0;
  if (isnan(min_confidence)) return 0; /* every comparison would say "below" */
  for (int32_t i = 0; i < f->n_people; i++) {
    hfc_openpose_person *p = &f->people[i];
    for (int part = 0; part < HFC_OPENPOSE_N_PARTS; part++) {
      hfc_openpose_keypoint *kp = part_points(p, part);
      int n = part_count(p, part);
      for (int k = 0; k < n; k++) {
        if (kp[k].confidence >= min_confidence) continue;
        /* Already (0, 0, 0) counts as nothing to do. */
        if (kp[k].x != 0 || kp[k].y != 0 || kp[k].confidence != 0) n_zeroed++;
        kp[k] = (hfc_openpose_keypoint){0, 0, 0};
      }
    }
  }
  return n_zeroed;
}

double hfc_openpose_person_score(const hfc_openpose_person *p) {
  double s = 0;
  int n = part_count(p, HFC_OPENPOSE_POSE);
  for (int k = 0; k < n; k++) s += p->pose[k].confidence;
  return s;
}

int hfc_openpose_keep_top(hfc_openpose_frame *f, int32_t n_keep) {
  HFC_RETURN_ERROR_IF(n_keep < 0, HFC_EINVAL, "cannot keep %d people", (int)n_keep);
  if (n_keep >= f->n_people) return 0;
  int32_t n = f->n_people;
  double *score;
  HFC_NEW_ARRAY(score, (size_t)n);
  if (!score) return HFC_ENOMEM;
  for (int32_t i = 0; i < n; i++) score[i] = hfc_openpose_person_score(&f->people[i]);
  /* Person i is kept when fewer than n_keep people outrank it; O(n^2) is nothing for <= 1000. */
  int32_t w = 0;
  for (int32_t i = 0; i < n; i++) {
    int32_t better = 0;
    for (int32_t j = 0; j < n; j++)
      if (score[j] > score[i] || (score[j] == score[i] && j < i)) better++;
    if (better < n_keep) f->people[w++] = f->people[i];
  }
  free(score);
  int removed = (int)(n - w);
  f->n_people = w;
  return removed;
}
