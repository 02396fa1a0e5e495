/* Automatic skinning weights by bone heat (Baran and Popovic, "Automatic rigging and animation
 * of 3D characters", SIGGRAPH 2007), written for hfc-rig. docs/rig.md has the maths.
 *
 * For every joint j that owns bones, solve on the surface
 *     (-Delta + H) w_j = H p_j
 * with
 *   Delta  the cotangent Laplacian divided by the barycentric vertex area A_i (one third of the
 *          areas of the triangles around vertex i), so that it does not depend on the sampling;
 *   H_ii   = c / d_i^2, d_i the distance from vertex i to its nearest VISIBLE bone (the segment
 *          from the vertex to the bone's nearest point crosses no triangle of the surface, crossings
 *          in the first and last 5% of it ignored: a crease is not occlusion), or 0
 *          when no bone is visible (the vertex then takes its weights from its neighbours);
 *   p_ij   = 1 / m when joint j owns one of the m visible bones within (1 + tie) d_i, else 0.
 * Multiplying by the area matrix gives the symmetric positive definite system
 *     (L + A H) w_j = A H p_j,   L_ii = sum_k l_ik, L_ik = -l_ik, l_ik = (cot a + cot b) / 2,
 * which is factorised ONCE by CHOLMOD and solved for all joints as columns of one right-hand
 * side. The weights are clamped to [0, 1], the largest top_k kept per vertex (ties: lower joint
 * index first) and renormalised to sum to 1 in double before rounding to float.
 *
 * Robustness of the Laplacian: cotangents are cos / max(sin, 1e-8) (a zero-area triangle
 * contributes nothing rather than inf); an edge whose summed weight l_ik is negative (it faces two
 * obtuse angles, not Delaunay) is clamped to 0, which keeps L an M-matrix, so the heat stays in
 * [0, 1] (maximum principle). The clamp never triggers on a Delaunay mesh, where the operator is
 * exact for linear functions at interior vertices.
 *
 * Bones (hfc_boneheat_bones): joint j with a tail owns the one segment head_j -> tail_j (the
 * MakeHuman / Blender convention); otherwise it owns a segment from its rest origin to each
 * child's rest origin; a leaf without a tail owns a segment from its origin along the
 * parent -> joint direction up to 90% of the way to the surface (a ray cast; 0.5 times the parent
 * bone's length when the ray leaves the mesh open). The skin table gives every influence the
 * index of the JOINT that owns the bone: bone heat is linear in p, so joint j's weight is the
 * sum of the heats of its bones. */
#ifndef HFC_BONEHEAT_H
#define HFC_BONEHEAT_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"
#include "geom/hfc_mesh.h"

typedef struct hfc_bone {
  double head[3], tail[3]; /* segment in the rest pose (a point when head == tail) */
  int32_t joint;           /* the skeleton joint whose transform moves it */
} hfc_bone;

typedef struct hfc_boneheat_opts {
  double heat;   /* c in H_ii = c / d_i^2 (1: Baran and Popovic's value) */
  int top_k;     /* influences kept per vertex, 1..32 (4) */
  double tie;    /* relative distance within which visible bones share a vertex (1e-3) */
  int visibility; /* 1: nearest VISIBLE bone (default); 0: nearest bone, no visibility test */
} hfc_boneheat_opts;

typedef struct hfc_boneheat_stats {
  size_t n_vertices;
  size_t n_invisible;      /* vertices that see no bone (H_ii = 0) */
  size_t n_clamped_edges;  /* Laplacian edges with a negative cotangent weight, set to 0 */
  size_t n_solved_joints;  /* right-hand-side columns */
  double seconds_visibility, seconds_factor, seconds_solve;
} hfc_boneheat_stats;

void hfc_boneheat_opts_default(hfc_boneheat_opts *o);
/* HFC_EINVAL naming the option when o is out of range. */
int hfc_boneheat_opts_check(const hfc_boneheat_opts *o);

/* The bones of skeleton s (rest pose) as described above. tails [3 * n_joints] (borrowed) may be
 * NULL, and an entry whose x is NaN means "no tail". mesh (borrowed, triangles or polygons) is
 * used for the leaf ray casts; NULL uses 0.5 times the parent length. *bones: caller frees with
 * free(); *n_bones its length. */
int hfc_boneheat_bones(const hfc_skeleton *s, const double *tails, const hfc_mesh *mesh,
                       hfc_bone **bones, size_t *n_bones);

/* Bone-heat weights of mesh (borrowed; polygons are fan-triangulated) for bones of joints below
 * n_joints. *n_influences = min(top_k, number of joints that own bones); *joints and *weights
 * [n_vertices * *n_influences] follow the skin-table convention of hfc_character.h (unused slot:
 * joint -1, weight 0) and are owned by the caller (free()). stats may be NULL. Errors: a mesh
 * without triangles, a bone joint out of range, a matrix CHOLMOD cannot factorise. */
int hfc_boneheat_weights(const hfc_mesh *mesh, const hfc_bone *bones, size_t n_bones,
                         size_t n_joints, const hfc_boneheat_opts *opts, size_t *n_influences,
                         int32_t **joints, float **weights, hfc_boneheat_stats *stats);

/* The cotangent operator of the (fan-triangulated) mesh as a symmetric CSR matrix with sorted
 * columns, diagonal included: row i holds L_ii = sum_k l_ik and L_ik = -l_ik (so L f = 0 for
 * constant f, and (L f)_i / A_i approximates -Laplace(f)). *areas [n_vertices] are the
 * barycentric areas. All outputs are owned by the caller (free()); *n_clamped may be NULL. */
int hfc_boneheat_laplacian(const hfc_mesh *mesh, uint32_t **row_offsets, uint32_t **cols,
                           double **vals, double **areas, size_t *n_clamped);

#endif
