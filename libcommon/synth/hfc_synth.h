/* The synthetic green-screen studio (hfc-synth): one call renders a complete multi-view
 * recording with exact ground truth into a studio folder (layout in docs/synth.md and
 * docs/formats.md).
 *
 *   hfc_synth_opts o;
 *   hfc_synth_opts_preset(HFC_SYNTH_PRESET_TINY, &o);   // 4 cameras, 10 frames, 256x256
 *   o.out_dir = "studio";
 *   HFC_FORWARD_IF_ERROR(hfc_synth_run(&o));
 *
 * Output is a pure function of the options (seed included): it does not depend on the thread
 * count or the schedule. Every file is written atomically (core/hfc_atomic.h). */
#ifndef HFC_SYNTH_H
#define HFC_SYNTH_H

#include <stdint.h>

#include "core/hfc_image.h"

typedef enum hfc_synth_preset {
  HFC_SYNTH_PRESET_TINY = 0, /* 4 cameras, 10 frames, 256x256: tests */
  HFC_SYNTH_PRESET_FULL = 1  /* 12 cameras, 60 frames, 512x512 */
} hfc_synth_preset;

typedef enum hfc_synth_clothing {
  HFC_SYNTH_CLOTHING_SKIRT = 0, /* MakeHuman helper-skirt over the body */
  HFC_SYNTH_CLOTHING_TIGHTS = 1 /* helper-tights */
} hfc_synth_clothing;

/* Every field is set by hfc_synth_opts_preset; callers then override what they want.
 * Strings are borrowed and must outlive hfc_synth_run. */
typedef struct hfc_synth_opts {
  const char *out_dir;  /* the studio folder (created, with its parents) */
  const char *data_dir; /* the shared assets folder (makehuman/, cmu_mocap/) */
  const char *clip;     /* BVH path; NULL: data_dir/cmu_mocap/HFC_SYNTH_DEFAULT_CLIP */
  uint64_t seed;

  /* Camera ring: n_cameras cameras evenly spaced on a circle of `radius` m around the actor,
   * `cam_height` m above the floor, looking at the body centre; PINHOLE, principal point at
   * the image centre. focal_px 0 picks the focal length at which the actor fills ~85% of the
   * image height. */
  int n_cameras;
  double radius, cam_height, focal_px;
  int width, height;

  int n_frames;      /* frames of the main sequence */
  double fps;        /* frame rate of the output; the clip is resampled to it */
  double clip_start; /* seconds into the clip of frame 0 */
  int clothing;      /* hfc_synth_clothing */
  int ssaa;          /* supersampling: ssaa x ssaa samples per pixel (1..8) */

  /* Effects (1 on, 0 off). */
  int wrinkles;    /* time-varying high-frequency cloth displacements */
  int skirt_lag;   /* skirt vertices low-pass filtered over time */
  int expressions; /* animated blendshape coefficients */
  int fingers;     /* animated finger poses */
  int shadows;     /* actor shadow on the floor */
  double noise;    /* sensor noise std at mid-grey, 0..1 scale (0: none) */
  double blur;     /* Gaussian blur sigma in pixels of the images (0: none) */
  int jpeg_quality; /* 0: none; 1..100: JPEG round trip of every image */
  double keypoint_noise; /* std of the 2D keypoint noise, pixels */

  int n_scan_frames;  /* frames of the rest-pose "scan" sequence (0: none) */
  int n_board_frames; /* frames of each calibration-board sequence (0: none) */
} hfc_synth_opts;

/* The default clip, a file of data_dir/cmu_mocap/. */
#define HFC_SYNTH_DEFAULT_CLIP "cmu_16_11_walk_veer_left.bvh"

/* Fills *o with a preset; HFC_EINVAL for an unknown preset. out_dir and data_dir are NULL. */
int hfc_synth_opts_preset(int preset, hfc_synth_opts *o);
/* Checks every field; the message names the option ("--cameras: 1 is not in 2..64"). */
int hfc_synth_opts_check(const hfc_synth_opts *o);

/* Renders the whole studio into o->out_dir. */
int hfc_synth_run(const hfc_synth_opts *o);

/* ---- cameras ---- */

/* One ring camera: world-to-camera pose x_cam = R x_world + t and pinhole intrinsics in COLMAP's
 * pixel convention (top-left pixel centre at (0.5, 0.5)). Plain data. */
typedef struct hfc_synth_camera {
  double R[9], t[3];
  double fx, fy, cx, cy;
  int width, height;
} hfc_synth_camera;

/* The ring of o->n_cameras cameras looking at `target` (world point, metres); camera k sits
 * at azimuth 2 pi k / n (camera 0 on +Z, in front of the actor), counter-clockwise seen from
 * above. cams: caller's array of n_cameras. */
void hfc_synth_camera_ring(const hfc_synth_opts *o, const double target[3],
                           hfc_synth_camera *cams);
/* Projects a world point: returns 0, or 1 when it is behind the camera (uv untouched). */
int hfc_synth_camera_project(const hfc_synth_camera *c, const double X[3], double uv[2]);

/* ---- preview ---- */

/* Contact sheet of every camera of an existing studio for one frame: the images
 * studio/images/camXX/NNNNNN.* (PNG, JPEG, EXR or TIFF), each shrunk to at most `tile` pixels
 * wide (box filter), in a grid (row by row, camera order), written to sheet_path (8-bit RGB). */
int hfc_synth_preview(const char *studio, int frame, int tile, const char *sheet_path);

#endif
