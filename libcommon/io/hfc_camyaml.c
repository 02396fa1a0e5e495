/* EasyMocap intri.yml / extri.yml (read with io/hfc_cvyaml, written with shim/hfc_cvyaml_shim),
 * and COLMAP conversion. */
#include "io/hfc_camyaml.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_path.h"
#include "io/hfc_cvyaml.h"
#include "shim/hfc_cvyaml_shim.h"

#define MAX_YAML_BYTES ((size_t)64 << 20)
#define MAX_NAME 200

void hfc_camyaml_free(hfc_camyaml_set *s) {
  if (!s) return;
  for (size_t i = 0; i < s->n_cameras; i++) free(s->cameras[i].name);
  free(s->cameras);
  free(s);
}

hfc_camyaml_conv_opts hfc_camyaml_conv_opts_default(void) {
  return (hfc_camyaml_conv_opts){HFC_CAMYAML_NAME_STEM, 0, -1, ".jpg", 0, 0, NULL};
}

static int name_ok(const char *s) {
  size_t n = strlen(s);
  if (n == 0 || n > MAX_NAME) return 0;
  for (; *s; s++)
    if (!((*s >= 'A' && *s <= 'Z') || (*s >= 'a' && *s <= 'z') || (*s >= '0' && *s <= '9') ||
          *s == '_' || *s == '-'))
      return 0;
  return 1;
}

/* max |R^T R - I| and det(R). */
static double orthonormality_error(const double R[9], double *det) {
  double e = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j] - (i == j);
      e = fmax(e, fabs(d));
    }
  *det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
         R[2] * (R[3] * R[7] - R[4] * R[6]);
  return e;
}

/* ---- reading ---- */

static int read_intrinsics(const hfc_cvyaml *y, const char *label, hfc_camyaml_camera *c) {
  const char *nm = c->name;
  char key[MAX_NAME + 16];
  double v[16];
  int r, k;
  snprintf(key, sizeof key, "K_%s", nm);
  HFC_RETURN_ERROR_IF(!hfc_cvyaml_has(y, key), HFC_ENOENT, "%s: camera \"%s\": no key %s", label,
                      nm, key);
  HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_matrix(y, key, 9, v, &r, &k));
  HFC_RETURN_ERROR_IF(r != 3 || k != 3, HFC_EFORMAT, "%s: camera \"%s\": %s is %dx%d, not 3x3",
                      label, nm, key, r, k);
  HFC_RETURN_ERROR_IF(v[1] != 0, HFC_EUNSUPPORTED,
                      "%s: camera \"%s\": %s has skew %g (not "
                      "supported: COLMAP has no skew)",
                      label, nm, key, v[1]);
  HFC_RETURN_ERROR_IF(v[3] != 0 || v[6] != 0 || v[7] != 0 || v[8] != 1, HFC_EFORMAT,
                      "%s: camera \"%s\": %s is not a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]",
                      label, nm, key);
  HFC_RETURN_ERROR_IF(!(v[0] > 0) || !(v[4] > 0), HFC_ERANGE,
                      "%s: camera \"%s\": %s: focal length must be positive", label, nm, key);
  c->K.fx = v[0];
  c->K.fy = v[4];
  c->K.cx = v[2];
  c->K.cy = v[5];

  snprintf(key, sizeof key, "dist_%s", nm);
  HFC_RETURN_ERROR_IF(!hfc_cvyaml_has(y, key), HFC_ENOENT, "%s: camera \"%s\": no key %s", label,
                      nm, key);
  HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_matrix(y, key, 14, v, &r, &k));
  int n = r * k;
  HFC_RETURN_ERROR_IF((r != 1 && k != 1) || (n != 4 && n != 5 && n != 8 && n != 12 && n != 14),
                      HFC_EFORMAT,
                      "%s: camera \"%s\": %s is %dx%d (want 1x5 or 5x1; 4, 8, 12, "
                      "14 coefficients are also read)",
                      label, nm, key, r, k);
  for (int i = 5; i < n; i++)
    HFC_RETURN_ERROR_IF(v[i] != 0, HFC_EUNSUPPORTED,
                        "%s: camera \"%s\": %s: coefficient %d "
                        "(past k3: rational, thin prism or tilt) is %g; only k1 k2 p1 p2 k3 are "
                        "supported",
                        label, nm, key, i + 1, v[i]);
  for (int i = 0; i < 5; i++) c->K.dist[i] = i < n ? v[i] : 0;

  char hk[MAX_NAME + 16], wk[MAX_NAME + 16];
  snprintf(hk, sizeof hk, "H_%s", nm);
  snprintf(wk, sizeof wk, "W_%s", nm);
  int has_h = hfc_cvyaml_has(y, hk), has_w = hfc_cvyaml_has(y, wk);
  HFC_RETURN_ERROR_IF(has_h != has_w, HFC_EFORMAT, "%s: camera \"%s\": %s without %s", label, nm,
                      has_h ? hk : wk, has_h ? wk : hk);
  if (has_h) {
    int64_t h, w;
    HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_int(y, hk, &h));
    HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_int(y, wk, &w));
    HFC_RETURN_ERROR_IF(h < 1 || w < 1 || h > INT32_MAX || w > INT32_MAX, HFC_ERANGE,
                        "%s: camera \"%s\": image size %" PRId64 "x%" PRId64 " is not positive",
                        label, nm, w, h);
    c->width = (int)w;
    c->height = (int)h;
  }
  return HFC_OK;
}

static int read_vec3(const hfc_cvyaml *y, const char *label, const char *nm, const char *key,
                     double out[3]) {
  int r, k;
  HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_matrix(y, key, 3, out, &r, &k));
  HFC_RETURN_ERROR_IF(r * k != 3 || (r != 1 && k != 1), HFC_EFORMAT,
                      "%s: camera \"%s\": %s is %dx%d, not 3x1", label, nm, key, r, k);
  return HFC_OK;
}

static int read_pose(const hfc_cvyaml *y, const char *label, hfc_camyaml_camera *c) {
  const char *nm = c->name;
  char rk[MAX_NAME + 16], mk[MAX_NAME + 16], tk[MAX_NAME + 16];
  snprintf(rk, sizeof rk, "R_%s", nm);
  snprintf(mk, sizeof mk, "Rot_%s", nm);
  snprintf(tk, sizeof tk, "T_%s", nm);
  int has_r = hfc_cvyaml_has(y, rk), has_m = hfc_cvyaml_has(y, mk);
  HFC_RETURN_ERROR_IF(!has_r && !has_m, HFC_ENOENT, "%s: camera \"%s\": neither %s nor %s", label,
                      nm, rk, mk);
  HFC_RETURN_ERROR_IF(!hfc_cvyaml_has(y, tk), HFC_ENOENT, "%s: camera \"%s\": no key %s", label, nm,
                      tk);
  double rvec[3], Rm[9], Rr[9];
  if (has_r) {
    HFC_FORWARD_IF_ERROR(read_vec3(y, label, nm, rk, rvec));
    hfc_rot_rodrigues_to_matrix(rvec, Rr);
  }
  if (has_m) {
    int r, k;
    HFC_FORWARD_IF_ERROR(hfc_cvyaml_get_matrix(y, mk, 9, Rm, &r, &k));
    HFC_RETURN_ERROR_IF(r != 3 || k != 3, HFC_EFORMAT, "%s: camera \"%s\": %s is %dx%d, not 3x3",
                        label, nm, mk, r, k);
    double det, e = orthonormality_error(Rm, &det);
    HFC_RETURN_ERROR_IF(e > 1e-5 || !(det > 0), HFC_ERANGE,
                        "%s: camera \"%s\": %s is not a "
                        "rotation matrix (|R^T R - I| = %.3g, det %.6g)",
                        label, nm, mk, e, det);
  }
  if (has_r && has_m) {
    double d = 0;
    for (int i = 0; i < 9; i++) d = fmax(d, fabs(Rr[i] - Rm[i]));
    HFC_RETURN_ERROR_IF(d > HFC_CAMYAML_R_AGREE, HFC_EMISMATCH,
                        "%s: camera \"%s\": %s (Rodrigues vector) and %s (matrix) disagree by "
                        "%.3g (> %g); remove one or make them consistent",
                        label, nm, rk, mk, d, HFC_CAMYAML_R_AGREE);
  }
  memcpy(c->R, has_r ? Rr : Rm, sizeof c->R);
  if (!has_r) {
    /* Project onto the rotations so that later conversions see an exact rotation. */
    double q[4];
    hfc_rot_matrix_to_quat(Rm, q);
    hfc_rot_quat_to_matrix(q, c->R);
  }
  HFC_FORWARD_IF_ERROR(read_vec3(y, label, nm, tk, c->t));
  c->has_pose = 1;
  return HFC_OK;
}

int hfc_camyaml_parse(const char *intri, size_t n_intri, const char *intri_label, const char *extri,
                      size_t n_extri, const char *extri_label, hfc_camyaml_set **out) {
  *out = NULL;
  int rc = HFC_OK;
  hfc_cvyaml *yi = NULL, *ye = NULL;
  char **names = NULL;
  size_t n_names = 0;
  hfc_camyaml_set *s = calloc(1, sizeof *s);
  if (!s) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", intri_label);
  HFC_CHECK_GOTO(rc, hfc_cvyaml_parse(intri, n_intri, intri_label, &yi), out);
  if (!hfc_cvyaml_has(yi, "names"))
    HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s: no key names (the list of cameras)", intri_label);
  HFC_CHECK_GOTO(rc, hfc_cvyaml_get_strings(yi, "names", &names, &n_names), out);
  if (n_names == 0) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: names is empty", intri_label);
  s->cameras = hfc_calloc_array(n_names, sizeof *s->cameras);
  if (!s->cameras) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", intri_label);
  for (size_t i = 0; i < n_names; i++) {
    if (!name_ok(names[i]))
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                    "%s: names[%zu] \"%.60s\" is not a valid camera name "
                    "(1 to %d of A-Z a-z 0-9 _ -)",
                    intri_label, i, names[i], MAX_NAME);
    for (size_t j = 0; j < i; j++)
      if (strcmp(names[i], s->cameras[j].name) == 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: camera \"%s\" is listed twice in names",
                      intri_label, names[i]);
    s->cameras[i].name = names[i];
    names[i] = NULL;
    s->n_cameras = i + 1;
    HFC_CHECK_GOTO(rc, read_intrinsics(yi, intri_label, &s->cameras[i]), out);
  }
  if (extri) {
    HFC_CHECK_GOTO(rc, hfc_cvyaml_parse(extri, n_extri, extri_label, &ye), out);
    for (size_t i = 0; i < s->n_cameras; i++)
      HFC_CHECK_GOTO(rc, read_pose(ye, extri_label, &s->cameras[i]), out);
  }
  *out = s;
  s = NULL;
out:
  hfc_cvyaml_free_strings(names, n_names);
  hfc_cvyaml_free(yi);
  hfc_cvyaml_free(ye);
  hfc_camyaml_free(s);
  return rc;
}

int hfc_camyaml_read(const char *intri_path, const char *extri_path, hfc_camyaml_set **out) {
  *out = NULL;
  uint8_t *bi = NULL, *be = NULL;
  size_t ni = 0, ne = 0;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_file_read_all(intri_path, MAX_YAML_BYTES, &bi, &ni), out);
  if (extri_path) HFC_CHECK_GOTO(rc, hfc_file_read_all(extri_path, MAX_YAML_BYTES, &be, &ne), out);
  rc = hfc_camyaml_parse((const char *)bi, ni, intri_path, (const char *)be, ne, extri_path, out);
out:
  free(bi);
  free(be);
  return rc;
}

static int dir_paths(const char *dir, char *ip, char *ep, size_t cap) {
  HFC_FORWARD_IF_ERROR(hfc_path_join(ip, cap, dir, "intri.yml"));
  return hfc_path_join(ep, cap, dir, "extri.yml");
}

int hfc_camyaml_read_dir(const char *dir, hfc_camyaml_set **out) {
  *out = NULL;
  char ip[4096], ep[4096];
  HFC_FORWARD_IF_ERROR(dir_paths(dir, ip, ep, sizeof ip));
  return hfc_camyaml_read(ip, ep, out);
}

int hfc_camyaml_detect(const char *dir) {
  char ip[4096], ep[4096];
  if (dir_paths(dir, ip, ep, sizeof ip) < 0) return 0;
  return hfc_path_exists(ip);
}

/* ---- checking and writing ---- */

int hfc_camyaml_check(const hfc_camyaml_set *s, const char *label) {
  HFC_RETURN_ERROR_IF(s->n_cameras == 0, HFC_EINVAL, "%s: no cameras", label);
  for (size_t i = 0; i < s->n_cameras; i++) {
    const hfc_camyaml_camera *c = &s->cameras[i];
    HFC_RETURN_ERROR_IF(!c->name || !name_ok(c->name), HFC_EINVAL,
                        "%s: camera %zu: name \"%.60s\" "
                        "is not a valid camera name (1 to %d of A-Z a-z 0-9 _ -)",
                        label, i + 1, c->name ? c->name : "", MAX_NAME);
    for (size_t j = 0; j < i; j++)
      HFC_RETURN_ERROR_IF(strcmp(c->name, s->cameras[j].name) == 0, HFC_EINVAL,
                          "%s: camera name \"%s\" is used twice", label, c->name);
    const double *k = &c->K.fx;
    for (int j = 0; j < HFC_INTR_COUNT; j++)
      HFC_RETURN_ERROR_IF(!isfinite(k[j]), HFC_ERANGE,
                          "%s: camera \"%s\": intrinsics are not "
                          "finite",
                          label, c->name);
    HFC_RETURN_ERROR_IF(!(c->K.fx > 0) || !(c->K.fy > 0), HFC_ERANGE,
                        "%s: camera \"%s\": focal length must be positive", label, c->name);
    HFC_RETURN_ERROR_IF(c->width < 0 || c->height < 0 || (c->width == 0) != (c->height == 0),
                        HFC_ERANGE, "%s: camera \"%s\": bad image size %dx%d", label, c->name,
                        c->width, c->height);
    HFC_RETURN_ERROR_IF(c->has_pose != s->cameras[0].has_pose, HFC_EINVAL,
                        "%s: camera \"%s\": some cameras have poses and some not", label, c->name);
    if (!c->has_pose) continue;
    int finite = 1;
    for (int j = 0; j < 9; j++) finite &= isfinite(c->R[j]);
    for (int j = 0; j < 3; j++) finite &= isfinite(c->t[j]);
    HFC_RETURN_ERROR_IF(!finite, HFC_ERANGE, "%s: camera \"%s\": pose is not finite", label,
                        c->name);
    double det, e = orthonormality_error(c->R, &det);
    HFC_RETURN_ERROR_IF(e > 1e-6 || !(det > 0), HFC_ERANGE,
                        "%s: camera \"%s\": R is not a "
                        "rotation matrix (|R^T R - I| = %.3g, det %.6g)",
                        label, c->name, e, det);
  }
  return HFC_OK;
}

static int write_names(hfc_cvyaml_writer *w, const hfc_camyaml_set *s) {
  const char **names = hfc_malloc_array(s->n_cameras, sizeof *names);
  if (!names) return HFC_ENOMEM;
  for (size_t i = 0; i < s->n_cameras; i++) names[i] = s->cameras[i].name;
  int rc = hfc_cvyaml_write_strings(w, "names", names, s->n_cameras);
  free(names);
  return rc;
}

static int format_intri(const hfc_camyaml_set *s, char **buf, size_t *n) {
  hfc_cvyaml_writer *w;
  HFC_FORWARD_IF_ERROR(hfc_cvyaml_writer_create("intri.yml", &w));
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, write_names(w, s), fail);
  for (size_t i = 0; i < s->n_cameras; i++) {
    const hfc_camyaml_camera *c = &s->cameras[i];
    char key[MAX_NAME + 16];
    const double K[9] = {c->K.fx, 0, c->K.cx, 0, c->K.fy, c->K.cy, 0, 0, 1};
    snprintf(key, sizeof key, "K_%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_cvyaml_write_matrix(w, key, 3, 3, K), fail);
    snprintf(key, sizeof key, "dist_%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_cvyaml_write_matrix(w, key, 1, 5, c->K.dist), fail);
    if (c->width > 0) {
      snprintf(key, sizeof key, "H_%s", c->name);
      HFC_CHECK_GOTO(rc, hfc_cvyaml_write_int(w, key, c->height), fail);
      snprintf(key, sizeof key, "W_%s", c->name);
      HFC_CHECK_GOTO(rc, hfc_cvyaml_write_int(w, key, c->width), fail);
    }
  }
  return hfc_cvyaml_writer_finish(w, buf, n);
fail:
  hfc_cvyaml_writer_free(w);
  return rc;
}

static int format_extri(const hfc_camyaml_set *s, char **buf, size_t *n) {
  hfc_cvyaml_writer *w;
  HFC_FORWARD_IF_ERROR(hfc_cvyaml_writer_create("extri.yml", &w));
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, write_names(w, s), fail);
  for (size_t i = 0; i < s->n_cameras; i++) {
    const hfc_camyaml_camera *c = &s->cameras[i];
    char key[MAX_NAME + 16];
    double r[3];
    hfc_rot_matrix_to_rodrigues(c->R, r);
    snprintf(key, sizeof key, "R_%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_cvyaml_write_matrix(w, key, 3, 1, r), fail);
    snprintf(key, sizeof key, "Rot_%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_cvyaml_write_matrix(w, key, 3, 3, c->R), fail);
    snprintf(key, sizeof key, "T_%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_cvyaml_write_matrix(w, key, 3, 1, c->t), fail);
  }
  return hfc_cvyaml_writer_finish(w, buf, n);
fail:
  hfc_cvyaml_writer_free(w);
  return rc;
}

int hfc_camyaml_serialize(const hfc_camyaml_set *s, char **intri, size_t *n_intri, char **extri,
                          size_t *n_extri) {
  *intri = *extri = NULL;
  *n_intri = *n_extri = 0;
  HFC_FORWARD_IF_ERROR(hfc_camyaml_check(s, "camera set"));
  HFC_FORWARD_IF_ERROR(format_intri(s, intri, n_intri));
  if (!s->cameras[0].has_pose) return HFC_OK;
  int rc = format_extri(s, extri, n_extri);
  if (rc < 0) {
    free(*intri);
    *intri = NULL;
  }
  return rc;
}

int hfc_camyaml_write(const char *intri_path, const char *extri_path, const hfc_camyaml_set *s) {
  char *bi, *be;
  size_t ni, ne;
  HFC_FORWARD_IF_ERROR(hfc_camyaml_serialize(s, &bi, &ni, &be, &ne));
  int rc = hfc_atomic_write_buffer(intri_path, bi, ni);
  if (rc >= 0 && be && extri_path) rc = hfc_atomic_write_buffer(extri_path, be, ne);
  free(bi);
  free(be);
  return rc;
}

int hfc_camyaml_write_dir(const char *dir, const hfc_camyaml_set *s) {
  char ip[4096], ep[4096];
  HFC_FORWARD_IF_ERROR(dir_paths(dir, ip, ep, sizeof ip));
  return hfc_camyaml_write(ip, ep, s);
}

/* ---- COLMAP conversion ---- */

static int camera_name(const char *pre, const hfc_colmap_image *g, int naming, char *out,
                       size_t cap) {
  const char *name = g->name;
  size_t len;
  if (naming == HFC_CAMYAML_NAME_ID) {
    snprintf(out, cap, "%" PRIu32, g->image_id);
    return HFC_OK;
  }
  if (naming == HFC_CAMYAML_NAME_FOLDER) {
    const char *slash = strchr(name, '/');
    HFC_RETURN_ERROR_IF(!slash || slash == name, HFC_EINVAL,
                        "%simage %s: no folder in the name to name the camera by", pre, name);
    len = (size_t)(slash - name);
  } else {
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    const char *dot = strrchr(base, '.');
    len = dot && dot != base ? (size_t)(dot - name) : strlen(name);
  }
  HFC_RETURN_ERROR_IF(len == 0 || len > MAX_NAME || len >= cap, HFC_EINVAL,
                      "%simage %s: cannot make a camera name of 1 to %d characters from it", pre,
                      name, MAX_NAME);
  for (size_t i = 0; i < len; i++) {
    char ch = name[i];
    int ok = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
             ch == '_' || ch == '-';
    out[i] = ok ? ch : '_';
  }
  out[len] = '\0';
  return HFC_OK;
}

/* "label: " or "". */
static void prefix(char *buf, size_t cap, const char *label) {
  snprintf(buf, cap, "%s%s", label ? label : "", label ? ": " : "");
}

static int cmp_cam_name(const void *a, const void *b) {
  return strcmp(((const hfc_camyaml_camera *)a)->name, ((const hfc_camyaml_camera *)b)->name);
}

int hfc_camyaml_from_colmap(const hfc_colmap_model *m, const hfc_camyaml_conv_opts *opts,
                            hfc_camyaml_set **out) {
  *out = NULL;
  hfc_camyaml_conv_opts o = opts ? *opts : hfc_camyaml_conv_opts_default();
  char pre[4200];
  prefix(pre, sizeof pre, o.label);
  HFC_RETURN_ERROR_IF(m->n_images == 0, HFC_EINVAL, "%sthe COLMAP model has no images", pre);
  int rc = HFC_OK;
  hfc_camyaml_set *s = calloc(1, sizeof *s);
  if (!s) return hfc_error_set(HFC_ENOMEM, "out of memory");
  s->cameras = hfc_calloc_array(m->n_images, sizeof *s->cameras);
  if (!s->cameras) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  double shift = o.no_pixel_shift ? 0.0 : 0.5;
  for (size_t i = 0; i < m->n_images; i++) {
    const hfc_colmap_image *g = &m->images[i];
    hfc_camyaml_camera *c = &s->cameras[i];
    char name[MAX_NAME + 32];
    HFC_CHECK_GOTO(rc, camera_name(pre, g, o.naming, name, sizeof name), out);
    if (!(c->name = hfc_strdup(name))) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    s->n_cameras = i + 1;
    long ci = hfc_colmap_find_camera(m, g->camera_id);
    if (ci < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%simage %s: camera_id %" PRIu32 " does not exist", pre,
                    g->name, g->camera_id);
    const hfc_camera *cam = &m->cameras[ci].cam;
    char label[8500];
    snprintf(label, sizeof label, "%simage %s: camera_id %" PRIu32, pre, g->name, g->camera_id);
    HFC_CHECK_GOTO(rc, hfc_camera_get_intrinsics(cam, label, &c->K), out);
    c->K.cx -= shift;
    c->K.cy -= shift;
    c->width = cam->width;
    c->height = cam->height;
    double q[4] = {g->qvec[0], g->qvec[1], g->qvec[2], g->qvec[3]};
    if (hfc_rot_quat_normalize(q) != HFC_OK)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%simage %s: quaternion has zero norm", pre, g->name);
    hfc_rot_quat_to_matrix(q, c->R);
    memcpy(c->t, g->tvec, sizeof c->t);
    c->has_pose = 1;
  }
  qsort(s->cameras, s->n_cameras, sizeof *s->cameras, cmp_cam_name);
  for (size_t i = 1; i < s->n_cameras; i++)
    if (strcmp(s->cameras[i].name, s->cameras[i - 1].name) == 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                    "%stwo images map to the camera name \"%s\"; choose "
                    "another naming",
                    pre, s->cameras[i].name);
  *out = s;
  s = NULL;
out:
  hfc_camyaml_free(s);
  return rc;
}

int hfc_camyaml_to_colmap(const hfc_camyaml_set *s, const hfc_camyaml_conv_opts *opts,
                          hfc_colmap_model **out) {
  *out = NULL;
  hfc_camyaml_conv_opts o = opts ? *opts : hfc_camyaml_conv_opts_default();
  const char *ext = o.image_ext ? o.image_ext : ".jpg";
  char pre[4200];
  prefix(pre, sizeof pre, o.label);
  HFC_RETURN_ERROR_IF(strlen(ext) > 32 || strpbrk(ext, " \t\r\n/"), HFC_EINVAL,
                      "%simage extension \"%.40s\" must be short and contain no space or '/'", pre,
                      ext);
  HFC_FORWARD_IF_ERROR(hfc_camyaml_check(s, o.label ? o.label : "camera set"));
  HFC_RETURN_ERROR_IF(s->n_cameras > UINT32_MAX - 1, HFC_ERANGE, "%stoo many cameras", pre);
  hfc_colmap_model *m;
  HFC_FORWARD_IF_ERROR(hfc_colmap_model_create(&m));
  int rc = HFC_OK;
  m->cameras = hfc_calloc_array(s->n_cameras, sizeof *m->cameras);
  m->images = hfc_calloc_array(s->n_cameras, sizeof *m->images);
  if (!m->cameras || !m->images) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  double shift = o.no_pixel_shift ? 0.0 : 0.5;
  for (size_t i = 0; i < s->n_cameras; i++) {
    const hfc_camyaml_camera *c = &s->cameras[i];
    char label[4500];
    snprintf(label, sizeof label, "%scamera \"%s\"", pre, c->name);
    if (!c->has_pose) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no pose (extri.yml)", label);
    int w = c->width ? c->width : o.default_width, h = c->height ? c->height : o.default_height;
    if (w <= 0 || h <= 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no image size (H_%s, W_%s), which COLMAP needs",
                    label, c->name, c->name);
    hfc_intrinsics K = c->K;
    K.cx += shift;
    K.cy += shift;
    hfc_colmap_camera *mc = &m->cameras[i];
    mc->camera_id = (uint32_t)(i + 1);
    HFC_CHECK_GOTO(rc, hfc_camera_from_intrinsics(&K, w, h, o.colmap_model, label, &mc->cam), out);
    m->n_cameras = i + 1;
    hfc_colmap_image *g = &m->images[i];
    m->n_images = i + 1;
    g->image_id = (uint32_t)(i + 1);
    g->camera_id = mc->camera_id;
    hfc_rot_matrix_to_quat(c->R, g->qvec);
    memcpy(g->tvec, c->t, sizeof g->tvec);
    size_t len = strlen(c->name) + strlen(ext) + 1;
    g->name = hfc_malloc_array(len, 1);
    if (!g->name) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    snprintf(g->name, len, "%s%s", c->name, ext);
    g->points2d = hfc_malloc_array(0, sizeof *g->points2d);
    if (!g->points2d) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  }
  *out = m;
  m = NULL;
out:
  hfc_colmap_model_free(m);
  return rc;
}
