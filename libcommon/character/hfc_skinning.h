/* Linear blend skinning (LBS) and dual-quaternion skinning (DQS), with their vector-Jacobian
 * products. Serial kernels over a range of vertices: the caller (hfc_character_eval) splits the
 * mesh into blocks and parallelises. Nothing here allocates.
 *
 * Shared arguments: n_vertices vertices, n_influences slots per vertex; slot k of vertex i is
 * joint joints[i * n_influences + k] (-1: unused) with weight weights[...] (double; used weights
 * sum to 1). x and y are [3 * n_vertices]; M is [16 * n_joints] skinning transforms
 * M_j = G_j B_j^-1 (hfc_fk.h). Every gradient output is ADDED to (+=) and may be NULL.
 *
 * LBS:  y_i = sum_k w_ik M_jik [x_i; 1].
 * DQS (Kavan, Collins, Zara, O'Sullivan 2008): each M_j becomes a unit dual quaternion
 *   q_j = (r_j, 0.5 (0, t_j) r_j), r_j from the rotation block (which must be a rotation: DQS
 *   has no scale). Per vertex, with k* the slot of largest weight (first on ties), the blend is
 *   b_i = sum_k w_ik s_ik q_jik, s_ik = +1 if r_jik . r_jik* >= 0 else -1 (antipodality),
 *   normalised by |real part| to c + eps e, and y_i = R(c) x_i + 2 (c_w e_v - e_w c_v + c_v x e_v).
 *   The sign choice is piecewise constant, so the derivative is exact away from r . r* = 0.
 * Dual quaternions are 8 doubles: real (w, x, y, z) then dual (w, x, y, z). */
#ifndef HFC_SKINNING_H
#define HFC_SKINNING_H

#include <stddef.h>
#include <stdint.h>

void hfc_skinning_lbs(size_t n_vertices, size_t n_influences, const int32_t *joints,
                      const double *weights, const double *M, const double *x, double *y);
/* dx += dy^T dy_i/dx_i; dM[16 j ..] += (rows 0..2) sum_i w_ij dy_i [x_i; 1]^T. */
void hfc_skinning_lbs_vjp(size_t n_vertices, size_t n_influences, const int32_t *joints,
                          const double *weights, const double *M, const double *x, const double *dy,
                          double *dx, double *dM);

/* Q [8 * n_joints] = the dual quaternions of M [16 * n_joints]. */
void hfc_skinning_dq_from_transforms(size_t n_joints, const double *M, double *Q);
/* dM += (dQ/dM)^T dQ for the map above (its branch for the rotation-to-quaternion step is the
 * one chosen by the forward map at M). */
void hfc_skinning_dq_from_transforms_vjp(size_t n_joints, const double *M, const double *dQ,
                                         double *dM);

/* DQS of x with joint dual quaternions Q. When blend is not NULL it receives the unnormalised
 * blends b_i [8 * n_vertices]; when signs is not NULL, s_ik [n_vertices * n_influences]. */
void hfc_skinning_dqs(size_t n_vertices, size_t n_influences, const int32_t *joints,
                      const double *weights, const double *Q, const double *x, double *y,
                      double *blend, int8_t *signs);
/* The vertex half of the DQS VJP: dx += ..., and db [8 * n_vertices] (overwritten, may be NULL)
 * = dL/db_i, the gradient by vertex i's unnormalised blend. blend and signs are hfc_skinning_dqs's
 * outputs for the same x and Q. The joint half is dQ_j += sum_ik w_ik s_ik db_i over the slots
 * of joint j (hfc_skinning_dqs_vjp does both serially). */
void hfc_skinning_dqs_vjp_vertices(size_t n_vertices, const double *blend, const double *x,
                                   const double *dy, double *dx, double *db);
/* Full DQS VJP (serial): dx += ..., dQ [8 * n_joints] += .... */
void hfc_skinning_dqs_vjp(size_t n_vertices, size_t n_influences, const int32_t *joints,
                          const double *weights, const double *Q, const double *x, const double *dy,
                          double *dx, double *dQ);

#endif
