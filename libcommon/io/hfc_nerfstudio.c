/* transforms.json with cJSON for reading and our own %.17g printer for writing (cJSON prints
 * the shortest of %.15g/%.17g that round-trips, which is also exact, but keeping COLMAP's
 * %.17g makes the text of a conversion predictable). */
#include "io/hfc_nerfstudio.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_textscan.h"

void hfc_nerfstudio_c2w_from_pose(const double q[4], const double t[3], double c2w[16]) {
  double R[9], C[3];
  hfc_rot_quat_to_matrix(q, R);
  hfc_pose_center(R, t, C);
  static const double flip[3] = {1, -1, -1};
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) c2w[4 * r + c] = R[3 * c + r] * flip[c]; /* R^T diag(flip) */
    c2w[4 * r + 3] = C[r];
  }
  c2w[12] = c2w[13] = c2w[14] = 0;
  c2w[15] = 1;
}

static int check_rotation(const double M[9], const char *label) {
  double e = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double d = 0;
      for (int k = 0; k < 3; k++) d += M[3 * k + i] * M[3 * k + j];
      e = fmax(e, fabs(d - (i == j)));
    }
  double det = M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
               M[2] * (M[3] * M[7] - M[4] * M[6]);
  if (!(e <= 1e-6) || !(det > 0))
    return hfc_error_set(HFC_ERANGE,
                         "%s: the 3x3 part is not a rotation (|R^T R - I| = %.3g, det = %.6g)",
                         label, e, det);
  return HFC_OK;
}

int hfc_nerfstudio_pose_from_c2w(const double c2w[16], const char *label, double q[4],
                                 double t[3]) {
  double M[9], R[9], C[3];
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) M[3 * r + c] = c2w[4 * r + c];
    C[r] = c2w[4 * r + 3];
  }
  HFC_FORWARD_IF_ERROR(check_rotation(M, label));
  static const double flip[3] = {1, -1, -1};
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) R[3 * r + c] = M[3 * c + r] * flip[r]; /* (M diag(flip))^T */
  for (int r = 0; r < 3; r++) t[r] = -(R[3 * r] * C[0] + R[3 * r + 1] * C[1] + R[3 * r + 2] * C[2]);
  hfc_rot_matrix_to_quat(R, q);
  return HFC_OK;
}

/* ---- writing ---- */

int hfc_nerfstudio_format(const hfc_colmap_model *m, const char *prefix, char **text, size_t *n) {
  int rc = HFC_OK;
  char *buf = NULL;
  size_t len = 0;
  hfc__c_locale loc;
  *text = NULL;
  *n = 0;
  if (!prefix) prefix = "";
  HFC_FORWARD_IF_ERROR(hfc__c_locale_begin(&loc));
  FILE *f = open_memstream(&buf, &len);
  if (!f) {
    hfc__c_locale_end(&loc);
    return hfc_error_set(HFC_ENOMEM, "transforms.json: out of memory");
  }
  fprintf(f, "{\n  \"camera_model\": \"OPENCV\",\n  \"frames\": [");
  for (size_t i = 0; i < m->n_images; i++) {
    const hfc_colmap_image *im = &m->images[i];
    long c = hfc_colmap_find_camera(m, im->camera_id);
    hfc_intrinsics K;
    char label[512];
    snprintf(label, sizeof label, "image %s", im->name);
    if (c < 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no camera %u", label, im->camera_id);
    HFC_CHECK_GOTO(rc, hfc_camera_get_intrinsics(&m->cameras[c].cam, label, &K), out);
    double T[16];
    hfc_nerfstudio_c2w_from_pose(im->qvec, im->tvec, T);
    fprintf(f, "%s\n    {\n      \"file_path\": \"", i ? "," : "");
    for (const char *p = prefix; *p; p++) fprintf(f, (*p == '"' || *p == '\\') ? "\\%c" : "%c", *p);
    for (const char *p = im->name; *p; p++)
      fprintf(f, (*p == '"' || *p == '\\') ? "\\%c" : "%c", *p);
    fprintf(f, "\",\n      \"colmap_im_id\": %u,\n", im->image_id);
    fprintf(f,
            "      \"fl_x\": %.17g,\n      \"fl_y\": %.17g,\n      \"cx\": %.17g,\n      \"cy\": "
            "%.17g,\n      \"w\": %d,\n      \"h\": %d,\n",
            K.fx, K.fy, K.cx, K.cy, m->cameras[c].cam.width, m->cameras[c].cam.height);
    fprintf(f, "      \"k1\": %.17g,\n      \"k2\": %.17g,\n      \"p1\": %.17g,\n      \"p2\": %.17g,\n",
            K.dist[0], K.dist[1], K.dist[2], K.dist[3]);
    if (K.dist[4] != 0) fprintf(f, "      \"k3\": %.17g,\n", K.dist[4]);
    fprintf(f, "      \"transform_matrix\": [\n");
    for (int r = 0; r < 4; r++)
      fprintf(f, "        [%.17g, %.17g, %.17g, %.17g]%s\n", T[4 * r], T[4 * r + 1], T[4 * r + 2],
              T[4 * r + 3], r < 3 ? "," : "");
    fprintf(f, "      ]\n    }");
  }
  fprintf(f, "\n  ]\n}\n");
out:
  if (fclose(f) != 0 && rc == HFC_OK) rc = hfc_error_set(HFC_ENOMEM, "transforms.json: out of memory");
  hfc__c_locale_end(&loc);
  if (rc < 0) {
    free(buf);
    return rc;
  }
  *text = buf;
  *n = len;
  return HFC_OK;
}

int hfc_nerfstudio_write(const char *path, const hfc_colmap_model *m, const char *prefix) {
  char *text;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_colmap_model_check(m, path));
  HFC_FORWARD_IF_ERROR(hfc_nerfstudio_format(m, prefix, &text, &n));
  int rc = hfc_atomic_write_buffer(path, text, n);
  free(text);
  return rc;
}

/* ---- reading ---- */

/* Number under key in frame, else at the top level; *found 0 when in neither. */
static int get_num(const cJSON *frame, const cJSON *root, const char *key, const char *label,
                   double *v, int *found) {
  const cJSON *x = cJSON_GetObjectItemCaseSensitive(frame, key);
  if (!x) x = cJSON_GetObjectItemCaseSensitive(root, key);
  *found = x != NULL;
  if (!x) return HFC_OK;
  if (!cJSON_IsNumber(x) || !isfinite(x->valuedouble))
    return hfc_error_set(HFC_EFORMAT, "%s: \"%s\" is not a finite number", label, key);
  *v = x->valuedouble;
  return HFC_OK;
}

static int need_num(const cJSON *frame, const cJSON *root, const char *key, const char *label,
                    double *v) {
  int found;
  HFC_FORWARD_IF_ERROR(get_num(frame, root, key, label, v, &found));
  HFC_RETURN_ERROR_IF(!found, HFC_EFORMAT, "%s: no key \"%s\"", label, key);
  return HFC_OK;
}

/* A 3x4 or 4x4 matrix of numbers into M (4x4, last row 0 0 0 1 for 3x4). */
static int get_matrix(const cJSON *x, const char *key, const char *label, double M[16], int rows) {
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(x), HFC_EFORMAT, "%s: \"%s\" is not a matrix", label, key);
  int nr = cJSON_GetArraySize(x);
  HFC_RETURN_ERROR_IF(nr != 4 && !(rows == 3 && nr == 3), HFC_EFORMAT,
                      "%s: \"%s\" has %d rows, want %s", label, key, nr, rows == 3 ? "3 or 4" : "4");
  static const double last[4] = {0, 0, 0, 1};
  memcpy(M + 12, last, sizeof last);
  for (int r = 0; r < nr; r++) {
    const cJSON *row = cJSON_GetArrayItem(x, r);
    HFC_RETURN_ERROR_IF(!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 4, HFC_EFORMAT,
                        "%s: \"%s\" row %d is not 4 numbers", label, key, r);
    for (int c = 0; c < 4; c++) {
      const cJSON *v = cJSON_GetArrayItem(row, c);
      HFC_RETURN_ERROR_IF(!cJSON_IsNumber(v) || !isfinite(v->valuedouble), HFC_EFORMAT,
                          "%s: \"%s\"[%d][%d] is not a finite number", label, key, r, c);
      M[4 * r + c] = v->valuedouble;
    }
  }
  for (int c = 0; c < 4; c++)
    HFC_RETURN_ERROR_IF(fabs(M[12 + c] - last[c]) > 1e-12, HFC_EFORMAT,
                        "%s: \"%s\" last row is not 0 0 0 1", label, key);
  return HFC_OK;
}

static void mat4_mul(const double A[16], const double B[16], double C[16]) {
  for (int r = 0; r < 4; r++)
    for (int c = 0; c < 4; c++) {
      double s = 0;
      for (int k = 0; k < 4; k++) s += A[4 * r + k] * B[4 * k + c];
      C[4 * r + c] = s;
    }
}

static int parse_frames(const cJSON *root, const char *label, const char *prefix,
                        hfc_colmap_model *m) {
  char fl[600];
  const cJSON *model = cJSON_GetObjectItemCaseSensitive(root, "camera_model");
  if (model) {
    HFC_RETURN_ERROR_IF(!cJSON_IsString(model), HFC_EFORMAT, "%s: \"camera_model\" is not a string",
                        label);
    const char *s = model->valuestring;
    HFC_RETURN_ERROR_IF(strcmp(s, "OPENCV") && strcmp(s, "PINHOLE") && strcmp(s, "SIMPLE_PINHOLE"),
                        HFC_EUNSUPPORTED,
                        "%s: camera_model \"%s\" is not supported (OPENCV, PINHOLE, SIMPLE_PINHOLE)",
                        label, s);
  }
  double Ainv[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  const cJSON *applied = cJSON_GetObjectItemCaseSensitive(root, "applied_transform");
  if (applied) {
    double A[16], R[9];
    HFC_FORWARD_IF_ERROR(get_matrix(applied, "applied_transform", label, A, 3));
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) R[3 * r + c] = A[4 * r + c];
    snprintf(fl, sizeof fl, "%s: applied_transform", label);
    HFC_FORWARD_IF_ERROR(check_rotation(R, fl));
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) Ainv[4 * r + c] = R[3 * c + r];
      Ainv[4 * r + 3] = -(R[r] * A[3] + R[3 + r] * A[7] + R[6 + r] * A[11]);
    }
  }
  const cJSON *frames = cJSON_GetObjectItemCaseSensitive(root, "frames");
  HFC_RETURN_ERROR_IF(!frames, HFC_EFORMAT, "%s: no key \"frames\"", label);
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(frames), HFC_EFORMAT, "%s: \"frames\" is not an array", label);
  int nf = cJSON_GetArraySize(frames);
  HFC_RETURN_ERROR_IF(nf == 0, HFC_EFORMAT, "%s: no frames", label);
  HFC_NEW_ZEROED(m->cameras, (size_t)nf);
  HFC_NEW_ZEROED(m->images, (size_t)nf);
  if (!m->cameras || !m->images) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  int ids_ok = 1;
  for (int i = 0; i < nf; i++) {
    const cJSON *fr = cJSON_GetArrayItem(frames, i);
    snprintf(fl, sizeof fl, "%s: frame %d", label, i);
    HFC_RETURN_ERROR_IF(!cJSON_IsObject(fr), HFC_EFORMAT, "%s: not an object", fl);
    const cJSON *fp = cJSON_GetObjectItemCaseSensitive(fr, "file_path");
    HFC_RETURN_ERROR_IF(!fp, HFC_EFORMAT, "%s: no key \"file_path\"", fl);
    HFC_RETURN_ERROR_IF(!cJSON_IsString(fp) || !fp->valuestring[0], HFC_EFORMAT,
                        "%s: \"file_path\" is not a file name", fl);
    const char *name = fp->valuestring;
    size_t pl = prefix ? strlen(prefix) : 0;
    /* "./" may come before and after the prefix, repeated ("././images/./x.png"); all of it goes,
     * so that writing the name back behind the prefix reads back as the same name. */
    while (strncmp(name, "./", 2) == 0) name += 2;
    if (pl && strncmp(name, prefix, pl) == 0 && name[pl]) name += pl;
    while (strncmp(name, "./", 2) == 0) name += 2;
    HFC_RETURN_ERROR_IF(!name[0], HFC_EFORMAT, "%s: \"file_path\" \"%s\" is not a file name", fl,
                        fp->valuestring);
    HFC_RETURN_ERROR_IF(strpbrk(name, " \t\r\n") != NULL, HFC_EFORMAT,
                        "%s: file_path \"%s\" has white space (COLMAP cannot hold it)", fl, name);
    hfc_intrinsics K = {0};
    double w, h;
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "fl_x", fl, &K.fx));
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "fl_y", fl, &K.fy));
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "cx", fl, &K.cx));
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "cy", fl, &K.cy));
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "w", fl, &w));
    HFC_FORWARD_IF_ERROR(need_num(fr, root, "h", fl, &h));
    static const char *const dk[5] = {"k1", "k2", "p1", "p2", "k3"};
    for (int k = 0; k < 5; k++) {
      int found;
      HFC_FORWARD_IF_ERROR(get_num(fr, root, dk[k], fl, &K.dist[k], &found));
    }
    int found;
    double k4 = 0;
    HFC_FORWARD_IF_ERROR(get_num(fr, root, "k4", fl, &k4, &found));
    HFC_RETURN_ERROR_IF(k4 != 0, HFC_EUNSUPPORTED, "%s: k4 (fisheye or rational) is not supported",
                        fl);
    HFC_RETURN_ERROR_IF(w < 1 || h < 1 || w > 1e6 || h > 1e6 || w != floor(w) || h != floor(h),
                        HFC_ERANGE, "%s: image size %gx%g is not a positive integer size", fl, w,
                        h);
    hfc_colmap_camera *cam = &m->cameras[i];
    cam->camera_id = (uint32_t)i + 1;
    HFC_FORWARD_IF_ERROR(hfc_camera_from_intrinsics(&K, (int)w, (int)h, -1, fl, &cam->cam));
    m->n_cameras = (size_t)i + 1;
    const cJSON *tm = cJSON_GetObjectItemCaseSensitive(fr, "transform_matrix");
    HFC_RETURN_ERROR_IF(!tm, HFC_EFORMAT, "%s: no key \"transform_matrix\"", fl);
    double T[16], T0[16];
    HFC_FORWARD_IF_ERROR(get_matrix(tm, "transform_matrix", fl, T, 4));
    mat4_mul(Ainv, T, T0);
    hfc_colmap_image *im = &m->images[i];
    HFC_FORWARD_IF_ERROR(hfc_nerfstudio_pose_from_c2w(T0, fl, im->qvec, im->tvec));
    im->camera_id = cam->camera_id;
    im->image_id = (uint32_t)i + 1;
    const cJSON *cid = cJSON_GetObjectItemCaseSensitive(fr, "colmap_im_id");
    if (cJSON_IsNumber(cid) && cid->valuedouble >= 1 && cid->valuedouble <= 4294967295.0 &&
        cid->valuedouble == floor(cid->valuedouble))
      im->image_id = (uint32_t)cid->valuedouble;
    else
      ids_ok = 0;
    if (!(im->name = hfc_strdup(name))) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
    m->n_images = (size_t)i + 1;
  }
  for (size_t i = 0; ids_ok && i < m->n_images; i++)
    for (size_t j = i + 1; j < m->n_images; j++)
      if (m->images[i].image_id == m->images[j].image_id) ids_ok = 0;
  if (!ids_ok)
    for (size_t i = 0; i < m->n_images; i++) m->images[i].image_id = (uint32_t)i + 1;
  return HFC_OK;
}

int hfc_nerfstudio_parse(const void *buf, size_t n, const char *label, const char *prefix,
                         hfc_colmap_model **out) {
  *out = NULL;
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  cJSON *root = cJSON_ParseWithLength(buf, n);
  if (!root) return hfc_error_set(HFC_EFORMAT, "%s: not valid JSON", label);
  if (!cJSON_IsObject(root)) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: not a JSON object", label);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  HFC_CHECK_GOTO(rc, parse_frames(root, label, prefix, m), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_check(m, label), out);
  *out = m;
  m = NULL;
out:
  hfc_colmap_model_free(m);
  cJSON_Delete(root);
  return rc;
}

int hfc_nerfstudio_read(const char *path, const char *prefix, hfc_colmap_model **out) {
  uint8_t *buf;
  size_t n;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_NERFSTUDIO_MAX_BYTES, &buf, &n));
  int rc = hfc_nerfstudio_parse(buf, n, path, prefix, out);
  free(buf);
  return rc;
}
