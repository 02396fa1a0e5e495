/* Fitting a skeleton definition (hfc_skeldef.h) to a mesh (issue 6): from 3D joint positions,
 * then refined so that every joint lies inside the surface. docs/rig.md has the details.
 *
 * Joints file (JSON; units of the mesh):
 *   {"format": "hifecap-joints", "joints": {"l_knee": [x, y, z], "pelvis": [x, y, z, conf], ...}}
 * A 4th number is a confidence in [0, 1] (1 when absent); joints below min_confidence are
 * ignored. Names not in the definition are ignored with a warning (counted in the report).
 *
 * Fitting (hfc_skelfit_fit): a given joint takes its position. The others are placed from the
 * template: a similarity (scale s, rotation R, translation t; Umeyama's least squares over the
 * given joints that also have a template position: translation only with 1 such joint, plus
 * scale along the pair with 2, full with 3 or more) maps the template, and a joint without a
 * given position gets  parent_fitted + s R (head_template - parent_template). Tails and frames
 * follow (tail = its child's new head when it was the child's template head, else
 * head + s R (tail - head); rotation R R_j).
 *
 * Inside refinement (hfc_skelfit_refine), for every joint with a bone direction n (to its tail,
 * else to its only child, else from its parent):
 *   - the plane through the joint with normal n cuts the surface into closed loops (segments of
 *     the triangles it crosses, joined through the mesh edges they cross);
 *   - the loop taken is the shortest loop that encloses the joint in the plane (parity of an
 *     in-plane ray), else the loop nearest the joint;
 *   - the joint moves to the loop's length-weighted centroid, but only when that move is
 *     shorter than half the bone (a plane along a clavicle cuts the whole torso: its centroid
 *     is no better place for the joint; such joints stay).
 * Before that, a joint outside the closed surface (majority of three ray-parity votes) is
 * projected inside: onto its nearest surface point, then 1% of the bounding-box diagonal
 * inwards along that triangle's normal, with a warning naming the joint. */
#ifndef HFC_SKELFIT_H
#define HFC_SKELFIT_H

#include <stddef.h>

#include "geom/hfc_mesh.h"
#include "rig/hfc_skeldef.h"

typedef struct hfc_joint_positions {
  size_t n;
  char (*names)[HFC_CHARACTER_NAME_MAX]; /* [n] */
  double *positions;                     /* [3 n] */
  double *confidence;                    /* [n] */
} hfc_joint_positions;

void hfc_joint_positions_free(hfc_joint_positions *p);
/* Parses a joints file held in memory; label names it in messages. *out: caller frees with
 * hfc_joint_positions_free. */
int hfc_joint_positions_parse(const void *buf, size_t n, const char *label,
                              hfc_joint_positions **out);
int hfc_joint_positions_read(const char *path, hfc_joint_positions **out);

/* Joint positions from the 137 triangulated keypoints (hfc_triangulate.h / hfc_makehuman.h
 * order: BODY_25, left hand, right hand, face), for the joints of d that a built-in table
 * names: BODY_25 neck, shoulders, elbows, wrists, mid-hip, hips, knees, ankles, and the hand
 * points 1-3 (thumb), 5-7 (index), 9-11 (middle), 13-15 (ring), 17-19 (pinky) as the finger
 * joints 1-3; joint names of the body template (l_shoulder, l_index1, pelvis, ...) or of
 * MakeHuman's cmu_mb (LeftArm, LeftForeArm, LeftHand, Hips, LeftUpLeg, ...). X [3 * 137],
 * confidence [137] (0 or NaN X: missing, skipped). *out: caller frees with
 * hfc_joint_positions_free; HFC_EINVAL when no keypoint maps onto a joint of d. */
int hfc_skelfit_joints_from_keypoints(const hfc_skeldef *d, const double *X,
                                      const double *confidence, hfc_joint_positions **out);

typedef struct hfc_skelfit_opts {
  double min_confidence; /* 0.1 */
  int refine;            /* 1: cross-section centroids (the inside projection always runs) */
} hfc_skelfit_opts;

typedef struct hfc_skelfit_report {
  size_t n_given;    /* joints placed from the file */
  size_t n_unknown;  /* names in the file the definition lacks */
  size_t n_placed;   /* joints placed from the template */
  size_t n_outside;  /* joints found outside the surface and projected inside */
  size_t n_refined;  /* joints moved to a cross-section centroid */
  double scale;      /* s of the template similarity (1 when not used) */
  double max_refine_move; /* longest centroid move */
} hfc_skelfit_report;

void hfc_skelfit_opts_default(hfc_skelfit_opts *o);

/* Places every joint of d (modified in place) from jp (borrowed, may be NULL: keep the
 * template). label names the joints file in messages. HFC_EINVAL naming the first joint that
 * has neither a given nor a template position. rep may be NULL. */
int hfc_skelfit_fit(hfc_skeldef *d, const hfc_joint_positions *jp, const char *label,
                    const hfc_skelfit_opts *opts, hfc_skelfit_report *rep);

/* Projects outside joints inside and (opts->refine) centres joints in their cross-sections of
 * mesh (borrowed, closed surface expected). Every joint of d must have a head. Warnings go to
 * the log (hfc_warn). rep may be NULL (its outside / refined counts are set). */
int hfc_skelfit_refine(hfc_skeldef *d, const hfc_mesh *mesh, const hfc_skelfit_opts *opts,
                       hfc_skelfit_report *rep);

#endif
