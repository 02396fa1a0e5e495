/* COLMAP structure-from-motion and triangulation with known poses, run through COLMAP's
 * command line (calib/hfc_colmap_run.h). The work folder keeps COLMAP's database, its log
 * (colmap.log) and its raw models for inspection; results are read back with io/hfc_colmap.h,
 * checked, and returned as models.
 *
 * Cameras: COLMAP shares one camera between images only as told (ImageReader options):
 *   HFC_SFM_CAMERA_PER_FOLDER  one camera per first-level folder (camXX/...): a studio, where
 *                              each physical camera has its own folder of frames;
 *   HFC_SFM_SINGLE_CAMERA      one camera for all images: photos from one physical camera;
 *   HFC_SFM_CAMERA_PER_IMAGE   one camera per image: photos from unknown or zooming cameras.
 * HFC_SFM_CAMERA_AUTO picks PER_FOLDER when the images are in sub-folders and SINGLE_CAMERA
 * for a flat folder. The result is checked against the request (hfc_colmap_check_per_folder). */
#ifndef HFC_COLMAP_SFM_H
#define HFC_COLMAP_SFM_H

#include <stddef.h>
#include <stdint.h>

#include "io/hfc_colmap.h"
#include "io/hfc_studio.h"

typedef enum hfc_sfm_cameras {
  HFC_SFM_CAMERA_AUTO = 0,
  HFC_SFM_CAMERA_PER_FOLDER = 1,
  HFC_SFM_SINGLE_CAMERA = 2,
  HFC_SFM_CAMERA_PER_IMAGE = 3
} hfc_sfm_cameras;

typedef enum hfc_sfm_matcher { HFC_SFM_EXHAUSTIVE = 0, HFC_SFM_SEQUENTIAL = 1 } hfc_sfm_matcher;

/* Sorted list of the image files under dir (its files, and the files of its first-level
 * folders; names starting with '.' are skipped), as names relative to dir ("cam00/000000.png").
 * Every file must decode as an image (io/hfc_image_io.h), so that a stray file fails here,
 * naming it, rather than being skipped by COLMAP with a warning in its log. *has_folders is 1
 * when the images are in sub-folders; a mix of files and folders is refused. *names: caller
 * frees each and the array (hfc_colmap_names_free). */
int hfc_colmap_list_images(const char *dir, char ***names, size_t *n, int *has_folders);
void hfc_colmap_names_free(char **names, size_t n);

typedef struct hfc_sfm_opts {
  const char *image_dir;    /* borrowed */
  const char *work_dir;     /* borrowed; created */
  int matcher;              /* hfc_sfm_matcher */
  int cameras;              /* hfc_sfm_cameras */
  int max_image_size;       /* SiftExtraction.max_image_size, px; 0: COLMAP's default (3200) */
  int max_features;         /* SiftExtraction.max_num_features; 0: COLMAP's default (8192) */
  int overlap;              /* SequentialMatching.overlap; 0: COLMAP's default (10) */
  int init_min_inliers;     /* Mapper.init_min_num_inliers; 0: COLMAP's default (100) */
  int reg_min_inliers;      /* Mapper.abs_pose_min_num_inliers; 0: COLMAP's default (30) */
  const char *camera_model; /* COLMAP model name for new cameras; NULL: SIMPLE_RADIAL */
  int threads;              /* <= 0: all */
  int seed;                 /* --random_seed of every COLMAP command; < 0 refused by the CLI */
  int mapper_attempts;      /* mapper runs on the one database with seeds seed, seed + 1, ...;
                               the model with the most registered images is kept (the first on
                               a tie); stops early once every image is registered. 0: 1 */
  int match_attempts;       /* rounds of matching: while the best model still misses images,
                               the matches are cleared (database_cleaner), matched again with
                               seed + 1000 * round and the mapper attempts rerun. 0: 1 */
} hfc_sfm_opts;

/* Summary of a model. */
typedef struct hfc_sfm_stats {
  size_t n_images_in;     /* images given to COLMAP */
  size_t n_registered;    /* images in the model */
  size_t n_cameras;
  size_t n_points3d;
  size_t n_observations;  /* 2D points with a 3D point */
  double mean_track_length;
  double mean_reproj_px;  /* over observations, recomputed by projecting each 3D point */
  double mean_point_error_px; /* COLMAP's figure: mean of the points' stored errors */
} hfc_sfm_stats;

/* feature_extractor (CPU SIFT), the matcher, mapper; the largest model of mapper's output is
 * read into *out (caller frees with hfc_colmap_model_free). */
int hfc_colmap_sfm(const hfc_sfm_opts *o, hfc_colmap_model **out, hfc_sfm_stats *stats);

/* Fails (HFC_EMISMATCH, naming label and two images) when images in different first-level
 * folders share a camera_id, or when images of one folder use several cameras. */
int hfc_colmap_check_per_folder(const hfc_colmap_model *m, const char *label);

/* Recomputes the statistics of m (n_images_in is left 0). */
int hfc_colmap_stats(const hfc_colmap_model *m, hfc_sfm_stats *stats);

/* The studio's cameras as a COLMAP model with one image per camera for frame `frame`, named
 * "<camera>/NNNNNN<ext>" (ext ".png"), images sorted by name with image_id = position + 1 (the
 * ids feature_extractor gives them from the same sorted list), camera_id = studio index + 1,
 * the smallest COLMAP model that holds each camera exactly, no points. Caller frees *out. */
int hfc_colmap_model_from_studio(const hfc_studio *s, int64_t frame, const char *ext,
                                 hfc_colmap_model **out);

typedef struct hfc_triangulate_opts {
  const char *image_dir;  /* borrowed; the folder image names are relative to */
  const char *work_dir;   /* borrowed; created */
  int refine_poses;       /* 1: bundle_adjuster afterwards, poses may move (intrinsics do not) */
  int max_image_size;     /* 0: COLMAP's default */
  int threads;
} hfc_triangulate_opts;

/* Poses of `in` are the truth: feature_extractor, exhaustive_matcher and point_triangulator
 * with Mapper.ba_refine_focal_length/principal_point/extra_params 0. COLMAP 3.8's
 * point_triangulator holds poses constant in its bundle adjustment, but its reader normalises
 * quaternions, so the poses read back are compared with the input (max difference of q, after
 * fixing its sign, and of t, <= HFC_TRIANGULATE_POSE_TOL) and then restored bit-exactly;
 * a larger difference fails (HFC_EINTERNAL) naming the image. Intrinsics likewise. With
 * refine_poses the poses are COLMAP's after bundle_adjuster. *out: caller frees. */
#define HFC_TRIANGULATE_POSE_TOL 1e-12
int hfc_colmap_triangulate(const hfc_colmap_model *in, const hfc_triangulate_opts *o,
                           hfc_colmap_model **out, hfc_sfm_stats *stats);

/* Largest pose difference between the images of a and b with equal ids (quaternions sign-
 * aligned and normalised): *max_dq, *max_dt. Fails when an image of a is missing in b. */
int hfc_colmap_pose_diff(const hfc_colmap_model *a, const hfc_colmap_model *b, const char *label,
                         double *max_dq, double *max_dt);

#endif
