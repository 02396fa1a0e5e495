/* Forward kinematics of a hfc_skeleton and its vector-Jacobian product.
 *
 * Implements the conventions of hfc_character.h exactly:
 *   L_j(theta) = rest_local_j * Rot(axis_0, theta_0) * Rot(axis_1, theta_1) * ...
 *   G_0 = [R(alpha) | t] * L_0,  G_j = G_parent(j) * L_j,  M_j = G_j * B_j^-1,
 * with R(alpha) the Rodrigues rotation of the axis-angle vector alpha and B_j the rest world
 * transforms. Every matrix is a row-major 4x4 double, column vectors.
 *
 * A hfc_fk holds its own workspace (allocated by hfc_fk_create), so hfc_fk_eval and
 * hfc_fk_vjp never allocate. It keeps the state of its last evaluation, which hfc_fk_vjp
 * differentiates; use one hfc_fk per thread. */
#ifndef HFC_FK_H
#define HFC_FK_H

#include <stddef.h>

#include "character/hfc_character.h"

typedef struct hfc_fk hfc_fk;

/* R = exp([w]x), the rotation by |w| radians about w / |w| (identity for w = 0). A series is
 * used for |w| < 0.05 so that the value and the derivative are exact to rounding near 0. */
void hfc_fk_rodrigues(const double w[3], double R[9]);
/* dw += (dR/dw)^T dR for R = hfc_fk_rodrigues(w): dR[9] is dL/dR (row-major). */
void hfc_fk_rodrigues_vjp(const double w[3], const double dR[9], double dw[3]);

/* New evaluator of skeleton s (borrowed: it must outlive the hfc_fk and keep its values).
 * s must pass hfc_skeleton_validate (checked). *out is owned by the caller: hfc_fk_free. */
int hfc_fk_create(const hfc_skeleton *s, hfc_fk **out);
void hfc_fk_free(hfc_fk *fk);

/* Poses the skeleton: theta [n_dofs], alpha [3], t [3], each NULL for zeros. The results are
 * read with hfc_fk_global / hfc_fk_skinning until the next call. */
void hfc_fk_eval(hfc_fk *fk, const double *theta, const double *alpha, const double *t);
/* G_j [16 * n_joints] of the last hfc_fk_eval (borrowed, owned by fk). */
const double *hfc_fk_global(const hfc_fk *fk);
/* M_j = G_j * B_j^-1 [16 * n_joints] of the last hfc_fk_eval (borrowed). */
const double *hfc_fk_skinning(const hfc_fk *fk);
/* B_j [16 * n_joints] and B_j^-1 (borrowed). */
const double *hfc_fk_rest(const hfc_fk *fk);
const double *hfc_fk_rest_inverse(const hfc_fk *fk);

/* Vector-Jacobian product at the last hfc_fk_eval: given dG = dL/dG_j and dM = dL/dM_j
 * ([16 * n_joints] each, row-major, either NULL for zero; the last row of each block is
 * ignored because it is constant), ADDS dL/dtheta [n_dofs], dL/dalpha [3] and dL/dt [3] into
 * the buffers that are not NULL. */
void hfc_fk_vjp(hfc_fk *fk, const double *dG, const double *dM, double *dtheta, double *dalpha,
                double *dt);

#endif
