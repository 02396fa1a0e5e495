/* The character map of METHOD.md section 2 and its vector-Jacobian product:
 *
 *   x1 = v + sum_b beta_b delta_b                       blendshapes (canonical pose)
 *   x2_i = sum_k v_ik [R(A_k)(x1_i - g_k) + g_k + T_k]  embedded deformation (hfc_deform.h)
 *   x3 = x2 + d                                         displacement
 *   Y_i = DQS or LBS of x3_i with M_j(theta, alpha, t)  skinning (hfc_skinning.h, hfc_fk.h)
 *   landmark_l = G_j(l) [offset_l; 1]                   posed landmarks
 *
 * All arithmetic is double. Skin and node weights are renormalised (in double) to sum to 1 per
 * vertex at create, so that the rest pose (all parameters zero) reproduces the mesh to rounding.
 *
 * An evaluator is opaque heavy state: hfc_character_eval_create allocates every buffer, and
 * run / vjp never allocate. It is not thread-safe (one evaluator per concurrent caller); inside,
 * the vertex, joint, node and shape loops run in OpenMP parallel, with every output element
 * computed by one thread in a fixed order, so results are bitwise identical for any thread
 * count. */
#ifndef HFC_CHARACTER_EVAL_H
#define HFC_CHARACTER_EVAL_H

#include <stddef.h>

#include "character/hfc_character.h"

typedef enum hfc_skinning_mode {
  HFC_SKINNING_DQS = 0, /* dual-quaternion skinning, the method's choice (the default) */
  HFC_SKINNING_LBS = 1  /* linear blend skinning */
} hfc_skinning_mode;

typedef struct hfc_character_eval_opts {
  hfc_skinning_mode skinning;
} hfc_character_eval_opts;

typedef struct hfc_character_eval hfc_character_eval;

/* Gradient outputs of hfc_character_eval_vjp: caller buffers of the sizes in
 * hfc_character_params, OVERWRITTEN; NULL = not wanted (its work is skipped). */
typedef struct hfc_character_grads {
  double *theta, *alpha, *t, *A, *T, *d, *beta;
} hfc_character_grads;

/* New evaluator of character c (borrowed: it must outlive the evaluator, unchanged). c must pass
 * hfc_character_validate (checked; messages start with c->name). opts NULL = defaults (DQS).
 * *out is owned by the caller: hfc_character_eval_free. */
int hfc_character_eval_create(const hfc_character *c, const hfc_character_eval_opts *opts,
                              hfc_character_eval **out);
void hfc_character_eval_free(hfc_character_eval *ev);

/* Evaluates C at p (NULL members are zeros). Y [3 * n_vertices] and landmarks [3 * n_landmarks]
 * are caller buffers or NULL (the results stay readable through the accessors below). */
int hfc_character_eval_run(hfc_character_eval *ev, const hfc_character_params *p, double *Y,
                           double *landmarks);

/* Gradients of L at the parameters of the last hfc_character_eval_run, from dY = dL/dY
 * [3 * n_vertices] and dlandmarks = dL/dlandmarks [3 * n_landmarks] (either NULL = zero).
 * HFC_EINVAL when run has not been called. */
int hfc_character_eval_vjp(hfc_character_eval *ev, const double *dY, const double *dlandmarks,
                           const hfc_character_grads *grads);

/* Results of the last run, borrowed from ev (valid until the next run or free):
 * posed vertices Y [3 * n_vertices], landmarks [3 * n_landmarks], joint transforms G_j and
 * skinning transforms M_j [16 * n_joints]. */
const double *hfc_character_eval_vertices(const hfc_character_eval *ev);
const double *hfc_character_eval_landmarks(const hfc_character_eval *ev);
const double *hfc_character_eval_joints(const hfc_character_eval *ev);
const double *hfc_character_eval_skinning_transforms(const hfc_character_eval *ev);

/* Unit area-weighted vertex normals of the last run's Y from the mesh's polygons (fan
 * triangles, counter-clockwise = outward), [3 * n_vertices]; (0, 0, 0) for a vertex in no face
 * of positive area. Not differentiated. */
void hfc_character_eval_normals(const hfc_character_eval *ev, double *normals);

#endif
