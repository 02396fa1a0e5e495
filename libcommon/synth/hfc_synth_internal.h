/* Cross-file pieces of the synthetic studio (libcommon/synth only; not a public header). */
#ifndef HFC_SYNTH_INTERNAL_H
#define HFC_SYNTH_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "synth/hfc_synth.h"

/* ---- deterministic randomness: every stream is keyed by (seed, what, camera, frame) ---- */

typedef struct hfc__rng {
  uint64_t s[4];
} hfc__rng;

/* Stream for a (seed, tag, a, b) key, independent of any other key. */
void hfc__rng_init(hfc__rng *r, uint64_t seed, uint64_t tag, uint64_t a, uint64_t b);
uint64_t hfc__rng_u64(hfc__rng *r);
double hfc__rng_uniform(hfc__rng *r); /* [0, 1) */
double hfc__rng_range(hfc__rng *r, double lo, double hi);
double hfc__rng_gauss(hfc__rng *r); /* standard normal */
/* 64-bit mix of the key (splitmix64 finaliser chain). */
uint64_t hfc__hash(uint64_t seed, uint64_t tag, uint64_t a, uint64_t b);

/* Smooth 3D value noise in [-1, 1] (quintic interpolation of hashed lattice values). */
double hfc__vnoise3(uint64_t seed, double x, double y, double z);

enum {
  HFC__TAG_NOISE = 1,
  HFC__TAG_BOARD = 2,
  HFC__TAG_WALL = 3,
  HFC__TAG_LIGHT = 4,
  HFC__TAG_KEYPOINT = 5,
  HFC__TAG_ACTOR = 6,
  HFC__TAG_POINTS = 7
};

/* ---- the studio room: floor y = 0 and a cylindrical green cyclorama wall ---- */

/* Per camera, the static part of the background: colour before shadows, and for pixels whose
 * (supersampled) rays hit the floor, the floor point of the pixel centre ray. */
typedef struct hfc__backdrop {
  int width, height;
  float *rgb;      /* [3 * w * h] linear-ish RGB in [0, 1], unshadowed */
  float *floor_xz; /* [2 * w * h]: floor hit (x, z), NaN where the centre ray hits the wall */
} hfc__backdrop;

int hfc__backdrop_create(const hfc_synth_opts *o, const hfc_synth_camera *cam, int cam_idx,
                         hfc__backdrop *out);
void hfc__backdrop_clear(hfc__backdrop *b);

/* Soft shadow of the actor on the floor: an occupancy grid over x, z in [-extent, extent]
 * (light from above, slightly tilted), blurred. value = darkening factor in [0, 1]. */
typedef struct hfc__shadow {
  int n;          /* grid is n x n */
  double extent;  /* metres */
  float *dark;    /* [n * n]: 0 no shadow .. 1 full */
} hfc__shadow;

/* Builds the shadow of points (vertices of the posed actor, metres). */
int hfc__shadow_build(const float *points, size_t n_points, hfc__shadow *out);
void hfc__shadow_clear(hfc__shadow *s);

/* Background image of one camera for one frame (shadow may be NULL): new RGB F32 image. */
int hfc__backdrop_render(const hfc__backdrop *b, const hfc__shadow *shadow, hfc_image **out);

/* ---- image defects ---- */

/* Gaussian blur (sigma px, 0: none), signal-dependent sensor noise (std `noise` at mid-grey),
 * then quantisation happens at writing. Deterministic for (seed, cam, frame). In place on an
 * RGB F32 image; values clamped to [0, 1]. */
int hfc__defects_apply(hfc_image *img, double blur_sigma, double noise, uint64_t seed, int cam,
                       int frame);
/* Writes an RGB F32 image as 8-bit PNG; with jpeg_quality > 0 the pixels first go through a
 * JPEG encode/decode at that quality (the file stays PNG, as the layout says). */
int hfc__write_rgb(const char *path, const hfc_image *img, int jpeg_quality);

/* Runs fn(ctx, i) for i in [0, n) in parallel (dynamic schedule). Items after the first
 * failing one (in index order) are not started; that item's status and message are returned
 * on the calling thread, so the reported error does not depend on the schedule. */
int hfc__parallel_items(int n, int (*fn)(void *ctx, int i), void *ctx);

/* ---- paths ---- */

/* dir/sub/camXX/NNNNNN<ext> (sub may be NULL). */
int hfc__cam_frame_path(char *buf, size_t cap, const char *dir, const char *sub, int cam,
                        int frame, const char *ext);

/* ---- calibration ---- */

/* Writes dir/calib/{cameras,images,points3D}.txt (one COLMAP PINHOLE camera per physical
 * camera, one image per camera and frame named camXX/NNNNNN.png) and intri.yml / extri.yml. */
int hfc__write_calib(const char *dir, const hfc_synth_camera *cams, int n_cameras, int n_frames);

/* ---- the actor (hfc_synth_actor.c) ---- */

typedef struct hfc__actor hfc__actor;

/* Loads the character and the motion for o. *out: hfc__actor_free. */
int hfc__actor_create(const hfc_synth_opts *o, hfc__actor **out);
void hfc__actor_free(hfc__actor *a);
/* The point the camera ring looks at (body centre over the sequence, metres). */
void hfc__actor_centre(const hfc__actor *a, double target[3]);
/* Renders one sequence into dir (images/, gt/): the performance (scan = 0, o->n_frames
 * frames) or the rest-pose scan (scan = 1, o->n_scan_frames frames). */
int hfc__actor_sequence(hfc__actor *a, const hfc_synth_opts *o, const hfc_synth_camera *cams,
                        const hfc__backdrop *backdrops, const char *dir, int scan);

/* ---- calibration boards (hfc_synth_board.c) ---- */

int hfc__boards_render(const hfc_synth_opts *o, const hfc_synth_camera *cams,
                       const hfc__backdrop *backdrops, const double target[3]);

#endif
