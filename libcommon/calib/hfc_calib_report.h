/* The calibration report: residuals.csv (the reprojection residuals hfc-calib intrinsics and
 * extrinsics write) and a PNG that shows them next to a top view of the cameras.
 *
 * residuals.csv: a header line `camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj`, then one
 * line per board corner used by the solve: camera name, frame number (the NNNNNN of the image,
 * else its position in the input), the board corner id (calib/hfc_board.h), the detected and the
 * projected position in COLMAP pixels. Fields are separated by ',' with no quoting (camera
 * names are [A-Za-z0-9_-]+).
 *
 * The picture (1280 x 960 RGB8): top left, a scatter of every residual (u_obs - u_proj,
 * v_obs - v_proj), coloured by camera, with the 0.5 and 1 px circles; top right, each view's RMS
 * as a bar (views grouped by camera, same colours); bottom, the top view of the cameras: centres,
 * viewing directions (optical axes) and names, on the world plane spanned by the two axes along
 * which the camera centres spread most (x-z for a ring at one height with +Y up, x-y for a floor
 * board frame with +Z up), 1 m grid. Without poses the bottom panel says so. */
#ifndef HFC_CALIB_REPORT_H
#define HFC_CALIB_REPORT_H

#include <stddef.h>

#include "core/hfc_image.h"

#define HFC_CALIB_NAME_MAX 64

/* Plain data. */
typedef struct hfc_calib_residual {
  char camera[HFC_CALIB_NAME_MAX];
  long frame;
  int corner_id;
  double u_obs, v_obs, u_proj, v_proj;
} hfc_calib_residual;

/* Reads residuals.csv strictly (header, 7 fields a line, finite numbers); errors name the file
 * and the line. *out: caller frees with free(); *n may be 0. */
int hfc_calib_residuals_read(const char *path, hfc_calib_residual **out, size_t *n);
/* The same for n bytes held in memory (no NUL needed); label names them in messages. */
int hfc_calib_residuals_parse(const void *buf, size_t n, const char *label,
                              hfc_calib_residual **out, size_t *n_out);

/* Writes n residuals atomically (the format above, %.6f, C locale). Camera names must be
 * non-empty and free of ',' and line breaks; values finite. */
int hfc_calib_residuals_write(const char *path, const hfc_calib_residual *res, size_t n);

/* A camera as the report draws it. Plain data. */
typedef struct hfc_calib_report_camera {
  char name[HFC_CALIB_NAME_MAX];
  int has_pose;
  double center[3]; /* world, metres */
  double axis[3];   /* unit optical axis (camera +z) in world coordinates */
} hfc_calib_report_camera;

/* Draws the report (inputs borrowed; either count may be 0). *out: new RGB8 image, caller frees
 * with hfc_image_free. */
int hfc_calib_report_render(const hfc_calib_report_camera *cams, size_t n_cams,
                            const hfc_calib_residual *res, size_t n_res, hfc_image **out);

/* The cameras of a calibration folder: intri.yml (+ extri.yml when present), else a COLMAP
 * model (cameras.txt/images.txt/points3D.txt or .bin; one camera per image, named by the image
 * name's first folder, else its stem), else cameras.txt alone (no poses; cameras named by id).
 * *out: caller frees with free(). */
int hfc_calib_report_load_cameras(const char *dir, hfc_calib_report_camera **out, size_t *n);

#endif
