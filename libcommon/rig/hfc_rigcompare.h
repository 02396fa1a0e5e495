/* Comparing two skinnings of the same character over a motion (issue 6, criterion 1): the
 * automatic weights of hfc-rig against an artist's, both posed by the same parameters.
 *
 * Both characters must have the same mesh size and the same skeleton (joint count and DOF
 * count); only the skin tables need differ. For every frame both are evaluated with DQS and
 * with LBS (hfc_character_eval.h), and the Euclidean distance between corresponding posed
 * vertices is collected over every vertex of every frame; the summary is the mean, the 95th
 * percentile (nearest rank of the sorted distances, index floor(0.95 (n - 1))) and the maximum,
 * in the mesh's units. */
#ifndef HFC_RIGCOMPARE_H
#define HFC_RIGCOMPARE_H

#include <stddef.h>

#include "character/hfc_character.h"

/* A set of poses: per frame theta [n_dofs], alpha [3], t [3]. */
typedef struct hfc_rigcompare_poses {
  size_t n_frames, n_dofs;
  double *theta; /* [n_frames * n_dofs] */
  double *alpha; /* [3 * n_frames] */
  double *t;     /* [3 * n_frames] */
  size_t n_clips_used; /* clips that contributed frames */
} hfc_rigcompare_poses;
void hfc_rigcompare_poses_free(hfc_rigcompare_poses *p);

/* n_frames poses spread over the clips (paths, borrowed): clip k contributes
 * round((k + 1) n_frames / n_clips) - round(k n_frames / n_clips) frames, evenly spaced over its
 * length (first to last frame), each retargeted onto skeleton s (hfc_retarget_bvh with default
 * options). A clip that cannot be read or mapped is an error naming it. *out: caller frees with
 * hfc_rigcompare_poses_free. */
int hfc_rigcompare_clip_poses(const hfc_skeleton *s, const char *const *paths, size_t n_clips,
                              size_t n_frames, hfc_rigcompare_poses **out);

/* n_frames random poses (seeded, deterministic): every DOF angle uniform in
 * [-amplitude, amplitude] radians clamped to the DOF's limits, alpha and t zero. For skeletons
 * no retargeting table knows (CesiumMan). */
int hfc_rigcompare_random_poses(const hfc_skeleton *s, size_t n_frames, double amplitude,
                                unsigned long long seed, hfc_rigcompare_poses **out);

typedef struct hfc_rigcompare_result {
  /* [0]: DQS, [1]: LBS */
  double mean[2], p95[2], max[2];
  size_t n_samples; /* frames * vertices */
} hfc_rigcompare_result;

/* Poses ref and test (borrowed) with every pose of p and summarises the distances. */
int hfc_rigcompare_run(const hfc_character *ref, const hfc_character *test,
                       const hfc_rigcompare_poses *p, hfc_rigcompare_result *out);

#endif
