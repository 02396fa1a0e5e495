/* EasyMocap camera files: intri.yml and extri.yml (OpenCV FileStorage YAML), and conversion
 * to and from COLMAP models. Key rules (docs/formats.md):
 *
 *   intri.yml  names      list of camera names (required, unique, [A-Za-z0-9_-]+)
 *              K_<cam>    3x3 camera matrix [fx 0 cx; 0 fy cy; 0 0 1] (required; no skew)
 *              dist_<cam> 1x5 or 5x1 (k1 k2 p1 p2 k3); also 4 (k3 = 0) and 8, 12, 14 when the
 *                         coefficients past k3 are zero (required)
 *              H_<cam>, W_<cam>  image height and width (optional, both or neither)
 *   extri.yml  names      written; on reading, the cameras are those of intri.yml
 *              R_<cam>    3x1 Rodrigues vector, world-to-camera (what EasyMocap reads)
 *              Rot_<cam>  3x3 rotation matrix, world-to-camera
 *              T_<cam>    3x1 translation: x_cam = R x_world + T (required)
 *
 * Reading: at least one of R_ and Rot_; if both are present they must agree (largest element
 * difference of the two matrices <= HFC_CAMYAML_R_AGREE), else the read fails naming the camera;
 * R_ is then used. Rot_ alone must be a rotation (|R^T R - I| <= 1e-5, det > 0). Writing writes
 * both, consistently, and writes both files atomically.
 *
 * Pixel convention: K is kept as in the file (OpenCV's: the top-left pixel's centre is (0, 0)).
 * The COLMAP conversion adds 0.5 to cx, cy (COLMAP puts that centre at (0.5, 0.5)) unless
 * no_pixel_shift is set. */
#ifndef HFC_CAMYAML_H
#define HFC_CAMYAML_H

#include <stddef.h>

#include "geom/hfc_camera.h"
#include "io/hfc_colmap.h"

#define HFC_CAMYAML_R_AGREE 1e-6

/* Plain data. */
typedef struct hfc_camyaml_camera {
  char *name;        /* owned */
  hfc_intrinsics K;  /* fx, fy, cx, cy from K_ (OpenCV convention), dist from dist_ */
  int width, height; /* W_, H_; 0 when absent */
  int has_pose;      /* 1 when extri.yml was read */
  double R[9];       /* world-to-camera rotation, row-major */
  double t[3];
} hfc_camyaml_camera;

/* Owned by whoever created it: hfc_camyaml_free. */
typedef struct hfc_camyaml_set {
  size_t n_cameras;
  hfc_camyaml_camera *cameras;
} hfc_camyaml_set;

void hfc_camyaml_free(hfc_camyaml_set *s);

/* Parses the two documents (extri may be NULL: intrinsics only, has_pose = 0). Labels name them
 * in messages, e.g. "calib/intri.yml: camera \"03\": no key dist_03". */
int hfc_camyaml_parse(const char *intri, size_t n_intri, const char *intri_label, const char *extri,
                      size_t n_extri, const char *extri_label, hfc_camyaml_set **out);
/* Reads intri_path and (unless NULL) extri_path. */
int hfc_camyaml_read(const char *intri_path, const char *extri_path, hfc_camyaml_set **out);
/* Reads dir/intri.yml and dir/extri.yml. */
int hfc_camyaml_read_dir(const char *dir, hfc_camyaml_set **out);
/* 1 when dir holds intri.yml, else 0. */
int hfc_camyaml_detect(const char *dir);

/* Checks names, intrinsics and (when has_pose) poses; label prefixes messages. */
int hfc_camyaml_check(const hfc_camyaml_set *s, const char *label);
/* The two documents' text (*extri NULL when no camera has a pose). Caller frees both. */
int hfc_camyaml_serialize(const hfc_camyaml_set *s, char **intri, size_t *n_intri, char **extri,
                          size_t *n_extri);
/* Checks, then writes intri_path and (when the cameras have poses and extri_path != NULL)
 * extri_path, each atomically; nothing is written when the check or formatting fails. */
int hfc_camyaml_write(const char *intri_path, const char *extri_path, const hfc_camyaml_set *s);
int hfc_camyaml_write_dir(const char *dir, const hfc_camyaml_set *s);

/* ---- COLMAP conversion ---- */

typedef enum hfc_camyaml_naming {
  HFC_CAMYAML_NAME_STEM = 0,   /* image name without extension, other than [A-Za-z0-9_-] -> '_':
                                  "cam01/000000.jpg" -> "cam01_000000", "03.png" -> "03" */
  HFC_CAMYAML_NAME_FOLDER = 1, /* first folder of the image name: "cam01/000000.jpg" -> "cam01" */
  HFC_CAMYAML_NAME_ID = 2      /* the image_id in decimal */
} hfc_camyaml_naming;

typedef struct hfc_camyaml_conv_opts {
  int naming;                        /* hfc_camyaml_naming, COLMAP -> YAML */
  int no_pixel_shift;                /* 1: copy cx, cy unchanged (as EasyMocap's own scripts do) */
  int colmap_model;                  /* YAML -> COLMAP camera model id; -1: smallest exact */
  const char *image_ext;             /* YAML -> COLMAP image name = camera name + this (".jpg") */
  int default_width, default_height; /* YAML -> COLMAP size when H_/W_ are absent; 0: error */
  const char *label;                 /* names the source in messages ("calib/"); NULL: none */
} hfc_camyaml_conv_opts;

/* {STEM, 0, -1, ".jpg", 0, 0, NULL} */
hfc_camyaml_conv_opts hfc_camyaml_conv_opts_default(void);

/* One YAML camera per COLMAP image, sorted by camera name; intrinsics from the image's camera,
 * pose from its qvec/tvec. 2D and 3D points are dropped. opts may be NULL for defaults. */
int hfc_camyaml_from_colmap(const hfc_colmap_model *m, const hfc_camyaml_conv_opts *opts,
                            hfc_camyaml_set **out);
/* One COLMAP camera and one image per YAML camera, in the set's order, camera_id = image_id =
 * position + 1; no points. Every camera needs a pose. */
int hfc_camyaml_to_colmap(const hfc_camyaml_set *s, const hfc_camyaml_conv_opts *opts,
                          hfc_colmap_model **out);

#endif
