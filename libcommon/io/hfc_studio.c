/* Studio cameras from calib/ and the camXX/NNNNNN file naming. */
#include "io/hfc_studio.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "io/hfc_image_io.h"

/* A camera's folder: the first path component of an image name, or the stem of a flat name
 * ("03.png" -> "03"), so that flat COLMAP models of one frame work too. */
static int folder_of(const char *name, char *buf, size_t cap) {
  size_t i = 0;
  while (name[i] && name[i] != '/' && name[i] != '\\' && (strchr(name, '/') || name[i] != '.')) {
    if (i + 1 >= cap) return -1;
    buf[i] = name[i];
    i++;
  }
  buf[i] = '\0';
  return i > 0 ? 0 : -1;
}

static int cmp_camera(const void *a, const void *b) {
  return strcmp(((const hfc_studio_camera *)a)->name, ((const hfc_studio_camera *)b)->name);
}

static int same_pose(const double qa[4], const double ta[3], const double qb[4],
                     const double tb[3]) {
  double Ra[9], Rb[9];
  hfc_rot_quat_to_matrix(qa, Ra);
  hfc_rot_quat_to_matrix(qb, Rb);
  for (int k = 0; k < 9; k++)
    if (fabs(Ra[k] - Rb[k]) > 1e-9) return 0;
  for (int k = 0; k < 3; k++)
    if (fabs(ta[k] - tb[k]) > 1e-9 * (1.0 + fabs(ta[k]))) return 0;
  return 1;
}

static int fill_camera(hfc_studio_camera *c, const char *name, uint32_t camera_id,
                       const hfc_camera *cam, const double q[4], const double t[3],
                       const char *label) {
  char lab[HFC_STUDIO_NAME_MAX + 512];
  snprintf(lab, sizeof lab, "%s: camera %s", label, name);
  HFC_RETURN_ERROR_IF(strlen(name) >= sizeof c->name, HFC_EFORMAT, "%s: camera name too long",
                      lab);
  memcpy(c->name, name, strlen(name) + 1);
  HFC_FORWARD_IF_ERROR(hfc_camera_check(cam, lab));
  HFC_FORWARD_IF_ERROR(hfc_camera_get_intrinsics(cam, lab, &c->K));
  c->camera_id = camera_id;
  c->width = cam->width;
  c->height = cam->height;
  hfc_rot_quat_to_matrix(q, c->R);
  memcpy(c->t, t, sizeof c->t);
  for (int k = 0; k < 3; k++)
    HFC_RETURN_ERROR_IF(!isfinite(t[k]) || !isfinite(q[k]) || !isfinite(q[3]), HFC_EFORMAT,
                        "%s: pose is not finite", lab);
  hfc_pose_center(c->R, c->t, c->center);
  return 0;
}

static int from_colmap(hfc_studio *s, const hfc_colmap_model *m, const char *label) {
  HFC_RETURN_ERROR_IF(m->n_images == 0, HFC_EFORMAT, "%s: the model lists no images", label);
  /* Upper bound: one camera per image. first[] is the image that defined each camera. */
  size_t *first = NULL;
  int rc = 0;
  HFC_NEW_ZEROED(s->cameras, m->n_images);
  HFC_NEW_ARRAY(first, m->n_images);
  if (!s->cameras || !first) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < m->n_images; i++) {
    const hfc_colmap_image *im = &m->images[i];
    char folder[HFC_STUDIO_NAME_MAX];
    if (folder_of(im->name, folder, sizeof folder) < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: image name '%s' names no camera folder", label,
                    im->name);
    size_t j = 0;
    while (j < s->n_cameras && strcmp(s->cameras[j].name, folder) != 0) j++;
    if (j < s->n_cameras) {
      const hfc_colmap_image *f = &m->images[first[j]];
      if (f->camera_id != im->camera_id)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: images %s and %s are in one camera folder but have camera_ids %" PRIu32
                      " and %" PRIu32,
                      label, f->name, im->name, f->camera_id, im->camera_id);
      if (!same_pose(f->qvec, f->tvec, im->qvec, im->tvec))
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: images %s and %s have different poses (a studio camera is static)",
                      label, f->name, im->name);
      continue;
    }
    for (size_t k = 0; k < s->n_cameras; k++)
      if (s->cameras[k].camera_id == im->camera_id)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT,
                      "%s: camera folders %s and %s share camera_id %" PRIu32
                      " (one COLMAP camera per physical camera)",
                      label, s->cameras[k].name, folder, im->camera_id);
    long ci = hfc_colmap_find_camera(m, im->camera_id);
    if (ci < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: image %s has camera_id %" PRIu32 " which is not in cameras",
                    label, im->name, im->camera_id);
    HFC_CHECK_GOTO(rc, fill_camera(&s->cameras[s->n_cameras], folder, im->camera_id,
                                   &m->cameras[ci].cam, im->qvec, im->tvec, label),
                   out);
    first[s->n_cameras++] = i;
  }
out:
  free(first);
  return rc;
}

static int from_yaml(hfc_studio *s, const char *calib) {
  hfc_camyaml_set *ys = NULL;
  hfc_colmap_model *m = NULL;
  int rc = 0;
  HFC_CHECK_GOTO(rc, hfc_camyaml_read_dir(calib, &ys), out);
  hfc_camyaml_conv_opts o = hfc_camyaml_conv_opts_default();
  o.naming = HFC_CAMYAML_NAME_FOLDER;
  o.label = calib;
  o.image_ext = "";
  HFC_CHECK_GOTO(rc, hfc_camyaml_to_colmap(ys, &o, &m), out);
  HFC_CHECK_GOTO(rc, from_colmap(s, m, calib), out);
out:
  hfc_colmap_model_free(m);
  hfc_camyaml_free(ys);
  return rc;
}

int hfc_studio_open(const char *dir, hfc_studio **out) {
  *out = NULL;
  hfc_studio *s = NULL;
  hfc_colmap_model *m = NULL;
  char calib[4096];
  int rc = 0;
  HFC_NEW_ZEROED(s, 1);
  if (!s) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  s->dir = strdup(dir);
  if (!s->dir) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  HFC_CHECK_GOTO(rc, hfc_path_join(calib, sizeof calib, dir, "calib"), out);
  if (hfc_colmap_detect(calib) > 0) {
    hfc_error_clear();
    HFC_CHECK_GOTO(rc, hfc_colmap_read(calib, &m), out);
    HFC_CHECK_GOTO(rc, from_colmap(s, m, calib), out);
  } else if (hfc_camyaml_detect(calib)) {
    hfc_error_clear();
    HFC_CHECK_GOTO(rc, from_yaml(s, calib), out);
  } else {
    hfc_error_clear();
    HFC_FAIL_GOTO(rc, out, HFC_ENOENT,
                  "%s: no calibration (neither a COLMAP model cameras/images/points3D .txt or "
                  ".bin, nor intri.yml + extri.yml)",
                  calib);
  }
  qsort(s->cameras, s->n_cameras, sizeof *s->cameras, cmp_camera);
  *out = s;
  s = NULL;
out:
  hfc_colmap_model_free(m);
  hfc_studio_free(s);
  return rc;
}

void hfc_studio_free(hfc_studio *s) {
  if (!s) return;
  free(s->dir);
  free(s->cameras);
  free(s);
}

long hfc_studio_find(const hfc_studio *s, const char *name) {
  for (size_t i = 0; i < s->n_cameras; i++)
    if (strcmp(s->cameras[i].name, name) == 0) return (long)i;
  return -1;
}

int hfc_studio_path(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                    const char *suffix, char *buf, size_t cap) {
  HFC_RETURN_ERROR_IF(cam >= s->n_cameras, HFC_EINVAL, "camera index %zu out of range", cam);
  HFC_RETURN_ERROR_IF(frame < 0 || frame > 999999999, HFC_EINVAL, "frame %" PRId64 " out of range",
                      frame);
  int n = snprintf(buf, cap, "%s/%s/%s/%06" PRId64 "%s", s->dir, subdir, s->cameras[cam].name,
                   frame, suffix ? suffix : "");
  HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= cap, HFC_ERANGE, "%s/%s: path too long", s->dir,
                      subdir);
  return 0;
}

static int read_checked(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                        int channels, hfc_image **out) {
  *out = NULL;
  char path[4096];
  HFC_FORWARD_IF_ERROR(hfc_studio_path(s, subdir, cam, frame, ".png", path, sizeof path));
  hfc_image *img = NULL;
  HFC_FORWARD_IF_ERROR(hfc_image_read_as(path, HFC_PIXEL_U8, channels, &img));
  const hfc_studio_camera *c = &s->cameras[cam];
  if (img->width != c->width || img->height != c->height) {
    int w = img->width, h = img->height;
    hfc_image_free(img);
    return hfc_error_set(HFC_EFORMAT, "%s: %dx%d, but calib/ says %dx%d for %s", path, w, h,
                         c->width, c->height, c->name);
  }
  *out = img;
  return 0;
}

int hfc_studio_read_rgb(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                        hfc_image **out) {
  return read_checked(s, subdir, cam, frame, 3, out);
}

int hfc_studio_read_mask(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                         hfc_image **out) {
  HFC_FORWARD_IF_ERROR(read_checked(s, subdir, cam, frame, 1, out));
  hfc_image *m = *out;
  for (int y = 0; y < m->height; y++) {
    uint8_t *row = hfc_image_row(m, y);
    for (int x = 0; x < m->width; x++) row[x] = row[x] >= 128 ? 255 : 0;
  }
  return 0;
}

int hfc_studio_project(const hfc_studio *s, size_t cam, const double Xw[3], double uv[2]) {
  const hfc_studio_camera *c = &s->cameras[cam];
  return hfc_camera_project_world(&c->K, c->R, c->t, Xw, uv, NULL, NULL, NULL, NULL);
}
