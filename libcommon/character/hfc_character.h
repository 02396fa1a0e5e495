/* The rigged character of METHOD.md section 2, as plain data.
 *
 * This header is the contract between the loaders (MakeHuman, glTF, BVH), the character file
 * format, the evaluator (hfc_character_eval.h: Y = C(theta, alpha, t, A, T, d) and its
 * vector-Jacobian products), the renderer and the synthetic studio. It holds data only; the
 * heavy per-evaluation state lives behind the evaluator's opaque handle.
 *
 * Conventions (every module follows them; the evaluator implements them):
 *   - Units are whatever the mesh uses; hfc-synth and the studio tools use metres. Right-handed,
 *     +Y up in the canonical (rest) pose, the actor faces +Z (MakeHuman's own axes).
 *   - 4x4 transforms are row-major doubles, column vectors: p' = M p, translation in
 *     M[3], M[7], M[11]; the last row is 0 0 0 1.
 *   - Joints are topologically sorted: parents[j] < j, parents[0] == -1, and joint 0 is the only
 *     root.
 *   - rest_local[16 j] is joint j's rest transform relative to its parent (relative to the world
 *     for the root). The rest world transform is B_j = B_parent * rest_local_j.
 *   - Joint j owns the degrees of freedom dof_offsets[j] .. dof_offsets[j + 1] - 1. Each is a
 *     rotation by theta_d radians about the unit axis dofs[d].axis, given in joint j's own frame,
 *     applied in order: L_j(theta) = rest_local_j * Rot(axis_0, theta_0) * Rot(axis_1, theta_1) ...
 *     Limits lo <= theta_d <= hi are for regularisers and retargeting; FK does not clamp.
 *   - The root additionally takes the global rotation alpha (3, axis-angle / Rodrigues vector,
 *     about the world origin) and translation t (3):
 *       G_0 = [R(alpha) | t] * L_0(theta),  G_j = G_parent * L_j(theta),
 *     and the skinning transform of joint j is M_j = G_j * B_j^-1 (identity in the rest pose with
 *     theta = 0, alpha = 0, t = 0).
 *   - Skinning weights are a fixed-width sparse table: n_influences slots per vertex; slot k of
 *     vertex i is (skin_joints[i * n_influences + k], skin_weights[...]); an unused slot has
 *     joint -1 and weight 0. Used weights are > 0 and sum to 1 per vertex (hfc_character_validate
 *     checks to 1e-5; loaders renormalise).
 *   - The embedded graph (section 2): node k sits at graph_nodes[3k] in the canonical pose, with
 *     radius graph_radius[k]; edges are CSR adjacency (graph_edge_offsets[n_nodes + 1],
 *     graph_edges[...] node indices, symmetric, no self-loops). Vertex-node weights are a
 *     fixed-width table like the skin (n_vertex_nodes slots, node -1 / weight 0 when unused,
 *     summing to 1). A character without a graph has n_nodes == 0 and all graph arrays NULL.
 *   - Landmark l is attached to joint landmark_joints[l] at landmark_offsets[3l], given in that
 *     joint's rest frame: rest position B_j * offset, posed position G_j * offset.
 *   - Blendshapes (facial expressions, applied first, in the canonical pose, with coefficients
 *     beta): CSR over shapes; shape b moves vertex blend_vertices[e] by blend_deltas[3e..3e+2]
 *     for e in blend_offsets[b] .. blend_offsets[b + 1] - 1.
 *   - Rigidity s_i (METHOD.md: DDC's labels, s < 20 is loose cloth) is per vertex, or NULL.
 *   - Albedo: mesh->colors (per-vertex sRGB bytes) and / or texture (owned) sampled with the
 *     mesh's UVs (mesh->uvs per vertex, or the texcoords / face_texcoords corner stream).
 *
 * Memory: every pointer is owned by the character and released by hfc_character_free (with
 * free(), hfc_mesh_free, hfc_image_free), so a loader may fill the struct with its own
 * hfc_malloc_array'ed blocks. Names are NUL-terminated, at most HFC_CHARACTER_NAME_MAX - 1 bytes.
 */
#ifndef HFC_CHARACTER_H
#define HFC_CHARACTER_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "geom/hfc_mesh.h"

#define HFC_CHARACTER_NAME_MAX 64

/* One rotational degree of freedom of a joint. */
typedef struct hfc_dof {
  double axis[3]; /* unit axis in the joint's own frame */
  double lo, hi;  /* limits in radians, lo <= hi; -inf / +inf when free */
} hfc_dof;

typedef struct hfc_skeleton {
  size_t n_joints;
  char (*names)[HFC_CHARACTER_NAME_MAX]; /* [n_joints], unique */
  int32_t *parents;                      /* [n_joints], parents[0] == -1, parents[j] < j */
  double *rest_local;                    /* [16 * n_joints], see above */
  uint32_t *dof_offsets;                 /* [n_joints + 1], dof_offsets[0] == 0 */
  size_t n_dofs;                         /* == dof_offsets[n_joints] */
  hfc_dof *dofs;                         /* [n_dofs]; NULL when n_dofs == 0 */
} hfc_skeleton;

typedef struct hfc_character {
  char name[HFC_CHARACTER_NAME_MAX];

  hfc_mesh *mesh; /* canonical (rest) surface; faces may be any polygons */
  hfc_image *texture; /* albedo texture or NULL */

  hfc_skeleton skeleton;

  size_t n_influences;   /* skin slots per vertex (>= 1 when the mesh is skinned) */
  int32_t *skin_joints;  /* [n_vertices * n_influences] */
  float *skin_weights;   /* [n_vertices * n_influences] */

  float *rigidity; /* [n_vertices] s_i, or NULL */

  size_t n_nodes;               /* embedded graph nodes, 0 when there is no graph */
  float *graph_nodes;           /* [3 * n_nodes] canonical positions g_k */
  float *graph_radius;          /* [n_nodes] */
  uint32_t *graph_edge_offsets; /* [n_nodes + 1] */
  uint32_t *graph_edges;        /* [graph_edge_offsets[n_nodes]] */
  size_t n_vertex_nodes;        /* node slots per vertex */
  int32_t *vertex_nodes;        /* [n_vertices * n_vertex_nodes] */
  float *vertex_node_weights;   /* [n_vertices * n_vertex_nodes] */

  size_t n_landmarks;
  char (*landmark_names)[HFC_CHARACTER_NAME_MAX]; /* [n_landmarks] */
  int32_t *landmark_joints;                       /* [n_landmarks] */
  double *landmark_offsets;                       /* [3 * n_landmarks] */

  size_t n_blendshapes;
  char (*blend_names)[HFC_CHARACTER_NAME_MAX]; /* [n_blendshapes] */
  uint32_t *blend_offsets;                     /* [n_blendshapes + 1] */
  uint32_t *blend_vertices;                    /* [blend_offsets[n_blendshapes]] */
  float *blend_deltas;                         /* [3 * blend_offsets[n_blendshapes]] */
} hfc_character;

/* A zeroed character (every count 0, every pointer NULL) that a loader fills in.
 * *out is owned by the caller: hfc_character_free. */
int hfc_character_create(hfc_character **out);
/* Frees the character and everything it owns. NULL is a no-op. */
void hfc_character_free(hfc_character *c);
/* Deep copy. *out is owned by the caller. */
int hfc_character_clone(const hfc_character *c, hfc_character **out);

/* Checks every invariant written above (sizes, index ranges, topological order, unit axes,
 * finite values, weight sums to 1e-5, symmetric graph edges). The message starts with label
 * (a file name): "actor.glb: vertex 12 skin weights sum to 0.8". */
int hfc_character_validate(const hfc_character *c, const char *label);
int hfc_skeleton_validate(const hfc_skeleton *s, const char *label);

/* Frees the skeleton's arrays and zeroes it (the struct itself is not freed). */
void hfc_skeleton_clear(hfc_skeleton *s);
/* Deep copy into *dst (which is overwritten, not freed first). */
int hfc_skeleton_copy(const hfc_skeleton *src, hfc_skeleton *dst);
/* Allocates the arrays for n_joints joints with n_dofs degrees of freedom in all: zeroed names,
 * parents -1, identity rest_local, dof_offsets all 0 (the caller fills them). */
int hfc_skeleton_alloc(hfc_skeleton *s, size_t n_joints, size_t n_dofs);
/* Index of the joint called name, or -1. */
int32_t hfc_skeleton_find(const hfc_skeleton *s, const char *name);
/* Rest world transforms B_j [16 * n_joints] (caller's buffer). */
void hfc_skeleton_rest_world(const hfc_skeleton *s, double *B);

/* Parameter vector of C(theta, alpha, t, A, T, d) and the blendshape coefficients beta.
 * Every pointer is borrowed; NULL means all zeros (and, for gradients, "not wanted"). */
typedef struct hfc_character_params {
  const double *theta; /* [n_dofs] */
  const double *alpha; /* [3] root rotation, Rodrigues vector */
  const double *t;     /* [3] global translation */
  const double *A;     /* [3 * n_nodes] node rotations, Rodrigues vectors (see hfc_character_eval.h) */
  const double *T;     /* [3 * n_nodes] node translations */
  const double *d;     /* [3 * n_vertices] canonical-pose displacements */
  const double *beta;  /* [n_blendshapes] */
} hfc_character_params;

#endif
