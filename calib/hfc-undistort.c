/* hfc-undistort: undistorts images or OpenPose keypoint files of one calibrated camera. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "calib/hfc_undistort.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "io/hfc_image_io.h"
#include "io/hfc_openpose.h"
#include "io/hfc_studio.h"

static struct {
  const char *calib, *camera, *out;
  double alpha;
} cl = {NULL, NULL, NULL, -1};

static const hfc_opt OPTS[] = {
    {"calib", 0, HFC_OPT_STRING, &cl.calib, "DIR",
     "a studio (DIR/calib/), a COLMAP model folder, or an EasyMocap folder (intri.yml)", NULL, 0,
     0},
    {"camera", 0, HFC_OPT_STRING, &cl.camera, "NAME",
     "the camera: studio/YAML name, COLMAP image folder or stem, or camera_id", NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cl.out, "DIR",
     "writes DIR/<input name> for each input and DIR/cameras.txt (the PINHOLE camera)", NULL, 0,
     0},
    {"alpha", 0, HFC_OPT_DOUBLE, &cl.alpha, "A",
     "new camera: 0 crops to valid pixels, 1 keeps all source pixels (default: same K)", NULL, 0,
     1},
    {0}};

static const hfc_tool TOOL = {
    "hfc-undistort",
    "undistort images or OpenPose keypoint files with a calibration",
    "hfc-undistort --calib DIR --camera NAME -o OUT_DIR IN...",
    "Each IN is an image (bilinear remap; pixels from outside the source are black) or an\n"
    "OpenPose .json file (every x, y undistorted, confidences kept, (0, 0) keypoints stay).\n"
    "The output camera is a PINHOLE with the source's fx, fy, cx, cy, or the one --alpha\n"
    "chooses; OUT_DIR/cameras.txt holds it (COLMAP text, camera_id of the source camera).\n"
    "Every input is checked (it decodes, its size is the calibration's) before anything is\n"
    "written. OpenPose pixels put the top-left pixel's centre at (0, 0), COLMAP at (0.5, 0.5);\n"
    "the conversion is done for you.",
    "hfc-undistort --calib studio --camera cam03 -o undist/cam03 studio/images/cam03/*.png",
    OPTS,
    1,
    -1};

typedef struct calib_cam {
  hfc_intrinsics K;
  int width, height; /* 0 when the calibration has none */
  uint32_t camera_id;
} calib_cam;

static int is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int load_studio(const char *dir, calib_cam *c) {
  hfc_studio *s;
  HFC_FORWARD_IF_ERROR(hfc_studio_open(dir, &s));
  long i = cl.camera ? hfc_studio_find(s, cl.camera) : (s->n_cameras == 1 ? 0 : -1);
  int rc = HFC_OK;
  if (i < 0)
    rc = hfc_error_set(HFC_ENOENT, "%s: no camera \"%s\" in calib/ (%zu cameras, e.g. %s)", dir,
                       cl.camera ? cl.camera : "(none given)", s->n_cameras, s->cameras[0].name);
  else
    *c = (calib_cam){s->cameras[i].K, s->cameras[i].width, s->cameras[i].height,
                     s->cameras[i].camera_id};
  hfc_studio_free(s);
  return rc;
}

static int load_yaml(const char *dir, calib_cam *c) {
  hfc_camyaml_set *set;
  char intri[4096];
  HFC_FORWARD_IF_ERROR(hfc_path_join(intri, sizeof intri, dir, "intri.yml"));
  HFC_FORWARD_IF_ERROR(hfc_camyaml_read(intri, NULL, &set));
  int rc = HFC_OK;
  long k = -1;
  for (size_t i = 0; i < set->n_cameras; i++)
    if (cl.camera ? !strcmp(set->cameras[i].name, cl.camera) : set->n_cameras == 1) k = (long)i;
  if (k < 0) {
    rc = hfc_error_set(HFC_ENOENT, "%s: no camera \"%s\" (%zu cameras, e.g. %s)", intri,
                       cl.camera ? cl.camera : "(none given)", set->n_cameras,
                       set->cameras[0].name);
  } else {
    const hfc_camyaml_camera *y = &set->cameras[k];
    c->K = y->K;
    c->K.cx += 0.5; /* OpenCV's pixel centres -> COLMAP's */
    c->K.cy += 0.5;
    c->width = y->width, c->height = y->height;
    c->camera_id = (uint32_t)k + 1;
  }
  hfc_camyaml_free(set);
  return rc;
}

/* "cam03/000000.png" matches "cam03" (folder) and "cam03/000000" (stem without folder: "000000"
 * only for flat names). */
static int name_matches(const char *image, const char *want) {
  size_t n = strlen(want);
  if (!strncmp(image, want, n) && image[n] == '/') return 1;
  const char *dot = strrchr(image, '.');
  size_t stem = dot ? (size_t)(dot - image) : strlen(image);
  return stem == n && !strncmp(image, want, n);
}

static int load_colmap(const char *dir, calib_cam *c) {
  hfc_colmap_model *m;
  HFC_FORWARD_IF_ERROR(hfc_colmap_read(dir, &m));
  long cam = -1;
  int rc = HFC_OK;
  char *end;
  unsigned long id = cl.camera ? strtoul(cl.camera, &end, 10) : 0;
  if (!cl.camera && m->n_cameras == 1) cam = 0;
  for (size_t i = 0; cl.camera && cam < 0 && i < m->n_images; i++)
    if (name_matches(m->images[i].name, cl.camera))
      cam = hfc_colmap_find_camera(m, m->images[i].camera_id);
  if (cl.camera && cam < 0 && *cl.camera && !*end) cam = hfc_colmap_find_camera(m, (uint32_t)id);
  if (cam < 0) {
    rc = hfc_error_set(HFC_ENOENT, "%s: no camera \"%s\" (no image folder, image stem or camera_id "
                                   "of that name)",
                       dir, cl.camera ? cl.camera : "(none given)");
  } else {
    rc = hfc_camera_get_intrinsics(&m->cameras[cam].cam, dir, &c->K);
    c->width = m->cameras[cam].cam.width, c->height = m->cameras[cam].cam.height;
    c->camera_id = m->cameras[cam].camera_id;
  }
  hfc_colmap_model_free(m);
  return rc;
}

static int load_calib(calib_cam *c) {
  char sub[4096];
  if (!hfc_path_exists(cl.calib)) return hfc_error_set(HFC_ENOENT, "%s: no such folder", cl.calib);
  if (!is_dir(cl.calib)) return hfc_error_set(HFC_EINVAL, "%s: not a folder", cl.calib);
  HFC_FORWARD_IF_ERROR(hfc_path_join(sub, sizeof sub, cl.calib, "calib"));
  if (is_dir(sub)) return load_studio(cl.calib, c);
  if (hfc_camyaml_detect(cl.calib)) return load_yaml(cl.calib, c);
  int t = hfc_colmap_detect(cl.calib);
  if (t < 0) {
    if (strstr(hfc_error_message(), "incomplete")) return t;
    return hfc_error_set(HFC_EFORMAT,
                         "%s: not a calibration (no calib/, intri.yml or COLMAP model)", cl.calib);
  }
  return load_colmap(cl.calib, c);
}

static int is_json(const char *p) {
  size_t n = strlen(p);
  return n >= 5 && !strcmp(p + n - 5, ".json");
}

/* Pass 1: every input decodes and fits the calibration; sets the size for cameras.txt. */
static int check_inputs(char **in, int n, calib_cam *c) {
  for (int i = 0; i < n; i++) {
    if (is_json(in[i])) {
      hfc_openpose_frame *f;
      HFC_FORWARD_IF_ERROR(hfc_openpose_read(in[i], &f));
      hfc_openpose_frame_free(f);
      continue;
    }
    hfc_image *img;
    HFC_FORWARD_IF_ERROR(hfc_image_read(in[i], &img));
    int w = img->width, h = img->height;
    hfc_image_free(img);
    if (c->width == 0) c->width = w, c->height = h;
    HFC_RETURN_ERROR_IF(w != c->width || h != c->height, HFC_EMISMATCH,
                        "%s: %dx%d, but the calibration of camera %s is %dx%d", in[i], w, h,
                        cl.camera ? cl.camera : "", c->width, c->height);
  }
  HFC_RETURN_ERROR_IF(c->width == 0, HFC_EINVAL,
                      "%s: camera %s has no image size (W_/H_), which cameras.txt needs", cl.calib,
                      cl.camera ? cl.camera : "");
  return HFC_OK;
}

static int write_cameras_txt(const calib_cam *c, const hfc_intrinsics *Kn) {
  hfc_colmap_model *m = NULL;
  char path[4096], *buf = NULL;
  size_t n;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  HFC_NEW_ZEROED(m->cameras, 1);
  if (!m->cameras) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  m->n_cameras = 1;
  m->cameras[0].camera_id = c->camera_id ? c->camera_id : 1;
  HFC_CHECK_GOTO(rc, hfc_camera_from_intrinsics(Kn, c->width, c->height, HFC_CAMERA_PINHOLE,
                                                "undistorted camera", &m->cameras[0].cam),
                 out);
  HFC_CHECK_GOTO(rc, hfc_colmap_serialize(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, &buf, &n), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, cl.out, "cameras.txt"), out);
  HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(path, buf, n), out);
out:
  free(buf);
  hfc_colmap_model_free(m);
  return rc;
}

static int run(char **in, int n) {
  calib_cam c = {0};
  hfc_intrinsics Kn;
  int later, earlier;
  HFC_FORWARD_IF_ERROR(load_calib(&c));
  HFC_FORWARD_IF_ERROR(check_inputs(in, n, &c));
  int coll = hfc_path_find_output_collision(in, n, NULL, &later, &earlier);
  HFC_FORWARD_IF_ERROR(coll);
  HFC_RETURN_ERROR_IF(coll, HFC_EINVAL, "%s and %s would both write %s/%s", in[earlier], in[later],
                      cl.out, hfc_path_basename(in[later]));
  HFC_FORWARD_IF_ERROR(hfc_undistort_new_camera(&c.K, c.width, c.height, cl.alpha, &Kn));
  if (hfc_path_exists(cl.out) && !is_dir(cl.out))
    return hfc_error_set(HFC_EINVAL, "%s: exists and is not a folder", cl.out);
  HFC_FORWARD_IF_ERROR(hfc_path_mkdirs(cl.out));
  long dropped_total = 0;
  for (int i = 0; i < n; i++) {
    char dst[4096];
    HFC_FORWARD_IF_ERROR(hfc_path_join(dst, sizeof dst, cl.out, hfc_path_basename(in[i])));
    if (is_json(in[i])) {
      hfc_openpose_frame *f;
      long dropped;
      HFC_FORWARD_IF_ERROR(hfc_openpose_read(in[i], &f));
      int rc = hfc_undistort_openpose(f, &c.K, &Kn, &dropped);
      if (rc == HFC_OK) rc = hfc_openpose_write(dst, f);
      hfc_openpose_frame_free(f);
      HFC_FORWARD_IF_ERROR(rc);
      if (dropped) hfc_warn("%s: %ld keypoints beyond the calibrated field set to 0", in[i], dropped);
      dropped_total += dropped;
      continue;
    }
    hfc_image *img = NULL, *u = NULL;
    HFC_FORWARD_IF_ERROR(hfc_image_read(in[i], &img));
    int rc = hfc_undistort_image(img, &c.K, &Kn, c.width, c.height, &u);
    if (rc == HFC_OK) rc = hfc_image_write(dst, u, NULL);
    hfc_image_free(img);
    hfc_image_free(u);
    HFC_FORWARD_IF_ERROR(rc);
  }
  HFC_FORWARD_IF_ERROR(write_cameras_txt(&c, &Kn));
  hfc_info("%s: %d files undistorted (PINHOLE fx %.6g fy %.6g cx %.6g cy %.6g)%s", cl.out, n, Kn.fx,
           Kn.fy, Kn.cx, Kn.cy, dropped_total ? "; some keypoints dropped" : "");
  return HFC_OK;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (!rc && (!cl.calib || !cl.out)) rc = hfc_error_set(HFC_EINVAL, "--calib and -o are required");
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (run(argv + argi, argc - argi) < 0) return hfc_cli_fail(&TOOL);
  return 0;
}
