/* BVH (Biovision Hierarchy) motion files: parser and per-frame joint transforms.
 *
 * A BVH file is a HIERARCHY (ROOT / JOINT / End Site blocks with OFFSET and CHANNELS) followed
 * by a MOTION block (Frames: N, Frame Time: dt, then N lines of values, one value per channel in
 * the order the channels were declared, depth first). See docs/character.md for the accepted
 * grammar and limits.
 *
 * Conventions used here (and by hfc_retarget.h):
 *   - Joint j's local transform at a frame is  L_j = [I | offset_j + p_j] * R_j  where p_j are
 *     the joint's position channels (0 when it has none; additive, as MakeHuman's exporter
 *     writes them) and R_j is the product of its rotation channels in declaration order:
 *     "Zrotation Yrotation Xrotation" gives R = Rz(z) * Ry(y) * Rx(x) (angles in degrees in the
 *     file, column vectors). The world transform is W_j = W_parent * L_j, W_root = L_root.
 *   - The zero pose (every channel 0) is the skeleton's rest pose as the file defines it.
 *   - 4x4 matrices are row-major, column vectors, like hfc_character.h; 3x3 likewise.
 *   - Units are the file's; opts.scale multiplies every OFFSET and position-channel value
 *     (rotation values are never scaled).
 */
#ifndef HFC_BVH_H
#define HFC_BVH_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"

/* Channel kinds, the values stored in hfc_bvh.channels. */
enum {
  HFC_BVH_XPOS = 0,
  HFC_BVH_YPOS = 1,
  HFC_BVH_ZPOS = 2,
  HFC_BVH_XROT = 3,
  HFC_BVH_YROT = 4,
  HFC_BVH_ZROT = 5
};

/* Parser limits: a file over them is rejected with a message, not allocated. */
#define HFC_BVH_MAX_JOINTS 4096
#define HFC_BVH_MAX_FRAMES 10000000
#define HFC_BVH_MAX_VALUES ((size_t)1 << 28) /* frames * values per frame */

/* Selects the zero pose (every channel 0) wherever a frame index is taken. */
#define HFC_BVH_ZERO_POSE SIZE_MAX

typedef struct hfc_bvh {
  size_t n_joints;                       /* ROOT and JOINT entries, depth-first file order */
  char (*names)[HFC_CHARACTER_NAME_MAX]; /* [n_joints], unique */
  int32_t *parents;                      /* [n_joints], parents[0] == -1, parents[j] < j */
  double *offsets;                       /* [3 * n_joints], scaled */
  uint8_t *n_channels;                   /* [n_joints], 0..6 */
  uint8_t (*channels)[6];                /* [n_joints][6] HFC_BVH_* kinds, n_channels[j] used */
  uint32_t *channel_offsets; /* [n_joints + 1] first column of joint j in a frame's values */

  size_t n_end_sites;
  int32_t *end_parents; /* [n_end_sites] joint that owns the End Site */
  double *end_offsets;  /* [3 * n_end_sites], scaled */

  size_t n_frames;
  size_t n_values;   /* values per frame == channel_offsets[n_joints] */
  double frame_time; /* seconds, as written (>= 0) */
  double *values;    /* [n_frames * n_values], frame-major; position channels scaled */
} hfc_bvh;

typedef struct hfc_bvh_opts {
  double scale; /* multiplies offsets and position channels; 0 means 1 */
} hfc_bvh_opts;

/* Parses n bytes at buf (need not be NUL-terminated; CRLF, LF and mixed line endings are
 * accepted). label names the input in messages: "walk.bvh:212: 95 values, expected 96".
 * opts may be NULL (scale 1). *out is owned by the caller: hfc_bvh_free. */
int hfc_bvh_parse(const void *buf, size_t n, const char *label, const hfc_bvh_opts *opts,
                  hfc_bvh **out);
/* Reads and parses the file at path (at most 1 GiB). */
int hfc_bvh_read(const char *path, const hfc_bvh_opts *opts, hfc_bvh **out);
/* NULL is a no-op. */
void hfc_bvh_free(hfc_bvh *b);

/* Index of the joint called name, or -1. */
int32_t hfc_bvh_find(const hfc_bvh *b, const char *name);

/* Joint j's local rotation R[9] and translation p[3] (offset + position channels) at frame
 * (or HFC_BVH_ZERO_POSE). Either output may be NULL. frame and j must be in range. */
void hfc_bvh_local(const hfc_bvh *b, size_t frame, size_t j, double R[9], double p[3]);
/* World transforms W [16 * n_joints] (caller's buffer) at frame or HFC_BVH_ZERO_POSE. */
void hfc_bvh_world(const hfc_bvh *b, size_t frame, double *W);
/* The root's translation channels at frame (offset + position channels, scaled). */
void hfc_bvh_root_translation(const hfc_bvh *b, size_t frame, double p[3]);

/* A skeleton with the BVH's joints, names and parents: rest_local_j = [I | offset_j] (the zero
 * pose) and one DOF per rotation channel, in channel order, about the joint's own x, y or z axis
 * (limits -inf..inf). Position channels get no DOF. *s is overwritten (caller clears it with
 * hfc_skeleton_clear). With this skeleton, theta = the rotation channels in radians (and, for
 * the root, alpha = 0, t = root position channels) reproduces hfc_bvh_world when no non-root
 * joint has position channels. */
int hfc_bvh_to_skeleton(const hfc_bvh *b, hfc_skeleton *s);

#endif
