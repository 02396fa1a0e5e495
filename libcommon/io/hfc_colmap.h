/* COLMAP sparse models: cameras, images (poses and 2D points) and points3D, in COLMAP's text
 * and binary formats (COLMAP 3.8, src/base/reconstruction.cc; docs/formats.md).
 *
 * Reading is strict, because a model that COLMAP would misread silently is worse than an error:
 * counts are checked against the bytes left before anything is allocated, NaN and infinity are
 * refused in parameters, poses and points, ids must be unique, image names unique and free of
 * whitespace, every image's camera_id must exist, and the 2D-3D correspondences must be
 * consistent both ways (each track element names a 2D point that refers back to the 3D point,
 * and each 2D point with a point3D_id is in that point's track). Messages name the file and the
 * line (text) or the element (binary):
 *   "sparse/cameras.txt:3: PINHOLE needs 4 parameters, got 3"
 *   "sparse/images.bin: image 2 of 5 (byte 213): truncated: 1000 2D points need 24000 bytes, 17
 * left" Text numbers are read and written in the C locale whatever the process locale is; writing
 * uses %.17g, so text round-trips bit-exactly. Quaternions are kept as stored (not renormalised).
 *
 * Supported camera models: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV
 * (geom/hfc_camera.h). Other COLMAP models (fisheye, FOV, thin prism) are refused by name. */
#ifndef HFC_COLMAP_H
#define HFC_COLMAP_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_camera.h"

/* Plain data. camera_id is COLMAP's camera_t (uint32). */
typedef struct hfc_colmap_camera {
  uint32_t camera_id;
  hfc_camera cam;
} hfc_colmap_camera;

/* One observation: pixel (COLMAP convention, centre of the top-left pixel at (0.5, 0.5)) and
 * the 3D point it belongs to, or -1 for none. */
typedef struct hfc_colmap_point2d {
  double x, y;
  int64_t point3d_id;
} hfc_colmap_point2d;

typedef struct hfc_colmap_image {
  uint32_t image_id;
  double qvec[4]; /* qw, qx, qy, qz: world-to-camera rotation, as stored */
  double tvec[3]; /* x_cam = R(qvec) x_world + tvec */
  uint32_t camera_id;
  char *name; /* owned; relative image path, no whitespace */
  size_t n_points2d;
  hfc_colmap_point2d *points2d; /* owned, n_points2d entries (point2D_idx indexes this) */
} hfc_colmap_image;

typedef struct hfc_colmap_track_elem {
  uint32_t image_id;
  uint32_t point2d_idx;
} hfc_colmap_track_elem;

typedef struct hfc_colmap_point3d {
  int64_t point3d_id; /* >= 0 (COLMAP's uint64 point3D_t; ids past INT64_MAX are refused) */
  double xyz[3];
  uint8_t rgb[3];
  double error; /* mean reprojection error in px; COLMAP writes -1 when unknown */
  size_t track_length;
  hfc_colmap_track_elem *track; /* owned, track_length entries */
} hfc_colmap_point3d;

/* A whole model. Arrays keep the file's order (COLMAP itself writes in hash-map order, so
 * compare models by id, not by position). Owned by whoever created it: hfc_colmap_model_free. */
typedef struct hfc_colmap_model {
  size_t n_cameras;
  hfc_colmap_camera *cameras;
  size_t n_images;
  hfc_colmap_image *images;
  size_t n_points3d;
  hfc_colmap_point3d *points3d;
} hfc_colmap_model;

typedef enum hfc_colmap_type { HFC_COLMAP_TEXT = 1, HFC_COLMAP_BINARY = 2 } hfc_colmap_type;
typedef enum hfc_colmap_file {
  HFC_COLMAP_CAMERAS = 0,
  HFC_COLMAP_IMAGES = 1,
  HFC_COLMAP_POINTS3D = 2
} hfc_colmap_file;

/* Longest text line accepted (bytes): 16 MiB, about 400,000 2D points on one image. */
#define HFC_COLMAP_MAX_LINE ((size_t)1 << 24)
/* Largest model file read (bytes). */
#define HFC_COLMAP_MAX_FILE ((size_t)1 << 34)

/* An empty model; caller frees with hfc_colmap_model_free. */
int hfc_colmap_model_create(hfc_colmap_model **out);
/* Frees m and everything it owns. NULL is a no-op. */
void hfc_colmap_model_free(hfc_colmap_model *m);

/* Which model a folder holds: HFC_COLMAP_BINARY when cameras.bin, images.bin and points3D.bin
 * exist (preferred, as COLMAP does), else HFC_COLMAP_TEXT when the three .txt files exist.
 * Otherwise HFC_ENOENT naming the folder and the first missing file. */
int hfc_colmap_detect(const char *dir);
/* Reads the model in dir (type as hfc_colmap_detect). *out is owned by the caller. */
int hfc_colmap_read(const char *dir, hfc_colmap_model **out);
/* Reads dir/cameras.txt|bin, images.txt|bin, points3D.txt|bin. */
int hfc_colmap_read_type(const char *dir, hfc_colmap_type type, hfc_colmap_model **out);

/* Parses one file's bytes into m. Files must come in order (cameras, images, points3D) because
 * each is checked against the previous ones, and m's array for that file must still be empty.
 * label names the source in messages. On failure m's array for that file is left empty. buf
 * needs no NUL terminator. */
int hfc_colmap_parse(hfc_colmap_model *m, hfc_colmap_file which, hfc_colmap_type type,
                     const void *buf, size_t n, const char *label);

/* Checks a model built in memory with the reader's rules; label prefixes messages. */
int hfc_colmap_model_check(const hfc_colmap_model *m, const char *label);

/* One file's bytes, as COLMAP writes them (text with COLMAP's '#' header and %.17g, C locale).
 * *buf is owned by the caller (free()); *n excludes the NUL that text output also gets. */
int hfc_colmap_serialize(const hfc_colmap_model *m, hfc_colmap_file which, hfc_colmap_type type,
                         char **buf, size_t *n);

/* Checks m, then writes the three files into dir (which must exist), each one atomically.
 * The set is not atomic as a whole: a failure on the second file leaves the first written. */
int hfc_colmap_write(const char *dir, const hfc_colmap_model *m, hfc_colmap_type type);

/* Index of the camera / image with that id, or -1. Linear search. */
long hfc_colmap_find_camera(const hfc_colmap_model *m, uint32_t camera_id);
long hfc_colmap_find_image(const hfc_colmap_model *m, uint32_t image_id);

#endif
