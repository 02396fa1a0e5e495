#include "io/hfc_camconvert.h"

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_nerfstudio.h"

int hfc_camconvert_model_of_choice(int choice) {
  static const int ids[] = {-1,
                            HFC_CAMERA_SIMPLE_PINHOLE,
                            HFC_CAMERA_PINHOLE,
                            HFC_CAMERA_SIMPLE_RADIAL,
                            HFC_CAMERA_RADIAL,
                            HFC_CAMERA_OPENCV,
                            HFC_CAMERA_FULL_OPENCV};
  if (choice < 0 || choice >= (int)(sizeof ids / sizeof ids[0])) return -1;
  return ids[choice];
}

int hfc_camconvert_parse_size(const char *s, int *w, int *h) {
  char extra;
  if (sscanf(s, "%dx%d%c", w, h, &extra) != 2 || *w < 1 || *h < 1)
    return hfc_error_set(HFC_EINVAL, "--image-size: \"%s\" is not WIDTHxHEIGHT", s);
  return HFC_OK;
}

int hfc_camconvert_is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int ends_with(const char *s, const char *suffix) {
  size_t a = strlen(s), b = strlen(suffix);
  return a >= b && strcmp(s + a - b, suffix) == 0;
}

int hfc_camconvert_json_path(const char *p, char *buf, size_t cap) {
  if (ends_with(p, ".json")) {
    snprintf(buf, cap, "%s", p);
    return HFC_OK;
  }
  return hfc_path_join(buf, cap, p, "transforms.json");
}

int hfc_camconvert_run(const char *in, hfc_camfmt from, const char *out, hfc_camfmt to,
                       const hfc_camconvert_opts *o, hfc_camconvert_result *res) {
  int rc = HFC_OK;
  hfc_colmap_model *model = NULL; /* owned */
  hfc_camyaml_set *set = NULL;    /* owned */
  char js[4096];
  hfc_camconvert_result r;
  memset(&r, 0, sizeof r);

  if (from == HFC_CAMFMT_COLMAP) HFC_CHECK_GOTO(rc, hfc_colmap_read(in, &model), done);
  if (from == HFC_CAMFMT_YAML) HFC_CHECK_GOTO(rc, hfc_camyaml_read_dir(in, &set), done);
  if (from == HFC_CAMFMT_NERF) {
    HFC_CHECK_GOTO(rc, hfc_camconvert_json_path(in, js, sizeof js), done);
    HFC_CHECK_GOTO(rc, hfc_nerfstudio_read(js, o->image_prefix, &model), done);
  }
  if (to == HFC_CAMFMT_YAML && !set)
    HFC_CHECK_GOTO(rc, hfc_camyaml_from_colmap(model, &o->conv, &set), done);
  if (to != HFC_CAMFMT_YAML && !model)
    HFC_CHECK_GOTO(rc, hfc_camyaml_to_colmap(set, &o->conv, &model), done);
  /* Everything is checked before OUT is created: a bad input leaves nothing behind. */
  if (to == HFC_CAMFMT_YAML)
    HFC_CHECK_GOTO(rc, hfc_camyaml_check(set, in), done);
  else
    HFC_CHECK_GOTO(rc, hfc_colmap_model_check(model, in), done);

  if (to == HFC_CAMFMT_NERF) {
    HFC_CHECK_GOTO(rc, hfc_camconvert_json_path(out, js, sizeof js), done);
    if (hfc_camconvert_is_dir(js)) HFC_FAIL_GOTO(rc, done, HFC_EINVAL, "%s: is a folder", js);
    HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(js), done);
    HFC_CHECK_GOTO(rc, hfc_nerfstudio_write(js, model, o->image_prefix), done);
    snprintf(r.path, sizeof r.path, "%s", js);
    r.n_cameras = model->n_cameras;
    r.n_images = model->n_images;
    goto done;
  }
  if (hfc_path_exists(out) && !hfc_camconvert_is_dir(out))
    HFC_FAIL_GOTO(rc, done, HFC_EINVAL, "%s: exists and is not a folder", out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(out), done);
  snprintf(r.path, sizeof r.path, "%s", out);
  if (to == HFC_CAMFMT_COLMAP) {
    HFC_CHECK_GOTO(rc, hfc_colmap_write(out, model, o->colmap_type), done);
    /* COLMAP reads .bin first: stale binaries beside new text would win. */
    r.stale_binary =
        o->colmap_type == HFC_COLMAP_TEXT && hfc_colmap_detect(out) == HFC_COLMAP_BINARY;
    r.n_cameras = model->n_cameras;
    r.n_images = model->n_images;
    r.n_points3d = model->n_points3d;
  } else {
    HFC_CHECK_GOTO(rc, hfc_camyaml_write_dir(out, set), done);
    r.n_cameras = set->n_cameras;
  }
done:
  hfc_colmap_model_free(model);
  hfc_camyaml_free(set);
  if (res && rc == HFC_OK) *res = r;
  return rc;
}
