/* A studio folder's cameras and per-camera, per-frame files (docs/formats.md, "The studio folder
 * layout"). Every per-frame stage (hfc-mvs, hfc-chamfer, hfc-template, hfc-rig's keypoint
 * triangulation, hfc-lightfit) opens the studio here, so that the camera list, the naming
 * (camXX/NNNNNN) and the size checks are the same everywhere.
 *
 * The cameras come from STUDIO/calib/: a COLMAP model (text or binary, hfc_colmap_read), else
 * EasyMocap intri.yml + extri.yml. In a COLMAP model one image per camera and frame is listed,
 * NAME = camXX/NNNNNN.ext; a studio camera is one camera folder ("camXX", the name's first path
 * component). All images of a folder must share one camera_id and one pose (a static rig); a
 * folder whose images disagree is refused naming it. In EasyMocap files a camera is a name.
 * Cameras are sorted by name.
 *
 * Pixel convention: K is COLMAP's (hfc_camera_get_intrinsics): the top-left pixel covers
 * [0,1)x[0,1), so the centre of pixel (i, j) is (i + 0.5, j + 0.5). EasyMocap intrinsics are
 * shifted by +0.5 on reading (io/hfc_camyaml.h). */
#ifndef HFC_STUDIO_H
#define HFC_STUDIO_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "geom/hfc_camera.h"

#define HFC_STUDIO_NAME_MAX 64

/* Plain data. */
typedef struct hfc_studio_camera {
  char name[HFC_STUDIO_NAME_MAX]; /* "cam03": the camera's folder under images/, masks/, ... */
  uint32_t camera_id;             /* COLMAP camera_id (EasyMocap: position + 1) */
  int width, height;              /* pixels, from the calibration */
  hfc_intrinsics K;               /* COLMAP pixel convention (above) */
  double R[9], t[3];              /* world-to-camera: x_cam = R x_world + t; row-major R */
  double center[3];               /* camera centre in world coordinates, -R^T t */
} hfc_studio_camera;

/* Owned by whoever opened it: hfc_studio_free. */
typedef struct hfc_studio {
  char *dir;                   /* owned: the studio folder as given */
  size_t n_cameras;            /* >= 1 */
  hfc_studio_camera *cameras;  /* owned, n_cameras entries, sorted by name */
} hfc_studio;

/* Reads DIR/calib/. Errors name the file: "studio/calib/images.txt: images cam01/000000.png and
 * cam01/000001.png have different poses". */
int hfc_studio_open(const char *dir, hfc_studio **out);
void hfc_studio_free(hfc_studio *s);

/* Index of the camera called name, or -1. */
long hfc_studio_find(const hfc_studio *s, const char *name);

/* DIR/SUBDIR/<camera name>/NNNNNN<suffix> into buf, e.g. subdir "gt/masks", suffix ".png" ->
 * "studio/gt/masks/cam03/000012.png". frame >= 0. HFC_ERANGE when it does not fit. */
int hfc_studio_path(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                    const char *suffix, char *buf, size_t cap);

/* Reads DIR/SUBDIR/camXX/NNNNNN.png (names are exact: no other extension is tried) as RGB8 (3 channels, U8) and checks its size against the
 * calibration: "studio/images/cam03/000012.png: 640x480, but calib/ says 512x512 for cam03".
 * *out: caller frees with hfc_image_free. */
int hfc_studio_read_rgb(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                        hfc_image **out);
/* Reads a mask (1 channel U8; a multi-channel file is converted to luma) and checks its size as
 * above; values >= 128 are foreground. The returned image holds exactly 0 or 255. */
int hfc_studio_read_mask(const hfc_studio *s, const char *subdir, size_t cam, int64_t frame,
                         hfc_image **out);

/* Projects a world point into camera cam (distortion included): 0 ok, 1 behind the camera (uv
 * NaN). uv in the COLMAP pixel convention. */
int hfc_studio_project(const hfc_studio *s, size_t cam, const double Xw[3], double uv[2]);

#endif
