/* Canonical-pose deformations of METHOD.md section 2, applied before skinning, with their
 * vector-Jacobian products. Serial kernels; nothing allocates. Every gradient output is ADDED
 * to (+=) and may be NULL.
 *
 * Blendshapes:  x_i += sum_b beta_b delta_bi   (CSR over shapes, as in hfc_character.h).
 * Embedded deformation (Sumner et al. 2007, as HiFECap / DDC use it):
 *   y_i = sum_k v_ik [R(A_k) (x_i - g_k) + g_k + T_k],
 *   R(A_k) the Rodrigues rotation of the axis-angle vector A_k (hfc_fk_rodrigues); slot s of
 *   vertex i is node nodes[i * n_slots + s] (-1: unused) with weight weights[...] (double,
 *   used weights summing to 1).
 * Displacement: y_i += d_i (its VJP is the identity: dL/dd_i = dL/dy_i). */
#ifndef HFC_DEFORM_H
#define HFC_DEFORM_H

#include <stddef.h>
#include <stdint.h>

/* x [3 * n_vertices] += blendshapes: offsets [n_shapes + 1], vertices [offsets[n_shapes]],
 * deltas [3 * offsets[n_shapes]], beta [n_shapes]. */
void hfc_deform_blendshapes(size_t n_shapes, const uint32_t *offsets, const uint32_t *vertices,
                            const float *deltas, const double *beta, double *x);
/* dbeta [n_shapes] += sum_e dx[vertex e] . delta_e. */
void hfc_deform_blendshapes_vjp(size_t n_shapes, const uint32_t *offsets, const uint32_t *vertices,
                                const float *deltas, const double *dx, double *dbeta);

/* R [9 * n_nodes] = R(A_k) for A [3 * n_nodes] (NULL: identities). */
void hfc_deform_node_rotations(size_t n_nodes, const double *A, double *R);
/* dA [3 * n_nodes] += (dR/dA)^T dR. */
void hfc_deform_node_rotations_vjp(size_t n_nodes, const double *A, const double *dR, double *dA);

/* y = embedded deformation of x (both [3 * n_vertices], no aliasing): g [3 * n_nodes] node
 * positions, R [9 * n_nodes] node rotations, T [3 * n_nodes] translations or NULL for zeros. */
void hfc_deform_embedded(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                         const double *weights, const double *g, const double *R, const double *T,
                         const double *x, double *y);
/* The same map, faster: N [12 * n_nodes] = the 3x4 affine [R_k | g_k + T_k - R_k g_k] of each
 * node (T NULL: zeros), and y_i = (sum_k v_ik N_k) [x_i; 1]. */
void hfc_deform_node_affines(size_t n_nodes, const double *g, const double *R, const double *T,
                             double *N);
void hfc_deform_embedded_affine(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                                const double *weights, const double *N, const double *x, double *y);
/* dx += sum_k v_ik R_k^T dy_i;  dR_k += sum_i v_ik dy_i (x_i - g_k)^T;  dT_k += sum_i v_ik dy_i. */
void hfc_deform_embedded_vjp(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                             const double *weights, const double *g, const double *R,
                             const double *x, const double *dy, double *dx, double *dR, double *dT);

#endif
