/* The studio's calibration: COLMAP text model and EasyMocap YAML of the camera ring. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "synth/hfc_synth_internal.h"

static int build_model(const hfc_synth_camera *cams, int n_cameras, int n_frames,
                       hfc_colmap_model *m) {
  size_t n_images = (size_t)n_cameras * (size_t)n_frames;
  HFC_NEW_ZEROED(m->cameras, (size_t)n_cameras);
  HFC_NEW_ZEROED(m->images, n_images);
  if (!m->cameras || !m->images) return HFC_ENOMEM;
  for (int k = 0; k < n_cameras; k++) {
    hfc_colmap_camera *c = &m->cameras[k];
    c->camera_id = (uint32_t)k + 1;
    c->cam.model_id = HFC_CAMERA_PINHOLE;
    c->cam.width = cams[k].width;
    c->cam.height = cams[k].height;
    c->cam.params[0] = cams[k].fx;
    c->cam.params[1] = cams[k].fy;
    c->cam.params[2] = cams[k].cx;
    c->cam.params[3] = cams[k].cy;
    m->n_cameras++;
  }
  /* Frame-major, so that image_id = frame * n_cameras + camera + 1. */
  for (int f = 0; f < n_frames; f++)
    for (int k = 0; k < n_cameras; k++) {
      hfc_colmap_image *im = &m->images[m->n_images];
      im->image_id = (uint32_t)m->n_images + 1;
      hfc_rot_matrix_to_quat(cams[k].R, im->qvec);
      memcpy(im->tvec, cams[k].t, sizeof im->tvec);
      im->camera_id = (uint32_t)k + 1;
      char name[32];
      snprintf(name, sizeof name, "cam%02d/%06d.png", k, f);
      im->name = hfc_strdup(name);
      if (!im->name) return HFC_ENOMEM;
      m->n_images++;
    }
  return HFC_OK;
}

int hfc__write_calib(const char *dir, const hfc_synth_camera *cams, int n_cameras, int n_frames) {
  int rc = HFC_OK;
  char calib[4096], intri[4200], extri[4200];
  hfc_colmap_model *m = NULL;
  hfc_camyaml_set set = {0, NULL};
  HFC_CHECK_GOTO(rc, hfc_path_join(calib, sizeof calib, dir, "calib"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(calib), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  HFC_CHECK_GOTO(rc, build_model(cams, n_cameras, n_frames, m), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(calib, m, HFC_COLMAP_TEXT), out);

  HFC_NEW_ZEROED(set.cameras, (size_t)n_cameras);
  if (!set.cameras) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  for (int k = 0; k < n_cameras; k++) {
    hfc_camyaml_camera *c = &set.cameras[k];
    char name[16];
    snprintf(name, sizeof name, "cam%02d", k);
    c->name = hfc_strdup(name);
    if (!c->name) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
    set.n_cameras++;
    /* OpenCV's pixel convention: the top-left pixel centre is (0, 0). */
    c->K.fx = cams[k].fx;
    c->K.fy = cams[k].fy;
    c->K.cx = cams[k].cx - 0.5;
    c->K.cy = cams[k].cy - 0.5;
    c->width = cams[k].width;
    c->height = cams[k].height;
    c->has_pose = 1;
    memcpy(c->R, cams[k].R, sizeof c->R);
    memcpy(c->t, cams[k].t, sizeof c->t);
  }
  HFC_CHECK_GOTO(rc, hfc_path_join(intri, sizeof intri, calib, "intri.yml"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(extri, sizeof extri, calib, "extri.yml"), out);
  HFC_CHECK_GOTO(rc, hfc_camyaml_write(intri, extri, &set), out);
out:
  hfc_colmap_model_free(m);
  for (size_t k = 0; k < set.n_cameras; k++) free(set.cameras[k].name);
  free(set.cameras);
  return rc;
}
