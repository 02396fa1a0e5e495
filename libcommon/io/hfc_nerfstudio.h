/* nerfstudio's transforms.json, to and from COLMAP models.
 *
 * Written (one frame per COLMAP image, in the model's order):
 *   { "camera_model": "OPENCV",
 *     "frames": [ { "file_path": PREFIX + image name, "colmap_im_id": image_id,
 *                   "fl_x", "fl_y", "cx", "cy", "w", "h", "k1", "k2", "p1", "p2"
 *                   (and "k3" when nonzero), "transform_matrix": 4x4 } ] }
 * transform_matrix is camera-to-world in OpenGL's camera convention (x right, y up, z backwards:
 * the camera looks along -z), as nerfstudio expects: with COLMAP's world-to-camera R, t,
 *   transform_matrix = [ R^T * diag(1, -1, -1) | -R^T t ; 0 0 0 1 ].
 * The world frame is COLMAP's, unchanged (nerfstudio's ns-process-data additionally swaps the
 * world's y and z and says so in "applied_transform"; we do not, and write no such key).
 * Pixels: fl_x, fl_y, cx, cy are COLMAP's (nerfstudio samples pixel centres at i + 0.5, the
 * COLMAP convention), so no half-pixel shift is applied. Numbers are written with %.17g in the
 * C locale, so every double round-trips exactly.
 *
 * Read: frames need file_path and transform_matrix; fl_x, fl_y, cx, cy, w, h per frame or at
 * the top level (a frame's value wins); k1, k2, k3, p1, p2 default to 0; "camera_model" must be
 * OPENCV, PINHOLE or SIMPLE_PINHOLE when present. "applied_transform" (3x4 or 4x4, a rotation
 * and a translation) is undone, so the model is in the original world frame. The rotation part
 * of every transform_matrix must be a rotation (|R^T R - I| <= 1e-6, det > 0). Each frame
 * becomes one COLMAP camera (camera_id = frame index + 1, the smallest COLMAP model that holds
 * it exactly) and one image (image_id = colmap_im_id when every frame has a distinct one, else
 * frame index + 1; name = file_path without PREFIX). Messages name the file and the frame:
 *   "out/transforms.json: frame 3: no key \"fl_x\"". */
#ifndef HFC_NERFSTUDIO_H
#define HFC_NERFSTUDIO_H

#include <stddef.h>

#include "io/hfc_colmap.h"

/* Largest transforms.json read (bytes). */
#define HFC_NERFSTUDIO_MAX_BYTES ((size_t)256 << 20)

/* The JSON text of m's cameras and poses (points are not part of the format). prefix may be
 * NULL for "". *text is NUL-terminated; caller frees it with free(). */
int hfc_nerfstudio_format(const hfc_colmap_model *m, const char *prefix, char **text, size_t *n);
/* Checks m, formats it and writes path atomically. */
int hfc_nerfstudio_write(const char *path, const hfc_colmap_model *m, const char *prefix);

/* Parses n bytes of JSON (no NUL needed); label names it in messages. prefix (may be NULL) is
 * removed from the front of file_path when present. *out: caller frees with
 * hfc_colmap_model_free. */
int hfc_nerfstudio_parse(const void *buf, size_t n, const char *label, const char *prefix,
                         hfc_colmap_model **out);
int hfc_nerfstudio_read(const char *path, const char *prefix, hfc_colmap_model **out);

/* The pose conversions on their own. c2w is a row-major 4x4 camera-to-world matrix in
 * OpenGL's camera convention. from_c2w fails (HFC_ERANGE, message prefixed by label) when the
 * 3x3 part is not a rotation. */
void hfc_nerfstudio_c2w_from_pose(const double q[4], const double t[3], double c2w[16]);
int hfc_nerfstudio_pose_from_c2w(const double c2w[16], const char *label, double q[4],
                                 double t[3]);

#endif
