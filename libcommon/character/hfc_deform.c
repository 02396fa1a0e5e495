/* Blendshapes and embedded deformation, forward and reverse (hfc_deform.h). */
#include "character/hfc_deform.h"

#include <string.h>

#include "character/hfc_fk.h"

void hfc_deform_blendshapes(size_t n_shapes, const uint32_t *offsets, const uint32_t *vertices,
                            const float *deltas, const double *beta, double *x) {
  if (!beta) return;
  for (size_t b = 0; b < n_shapes; b++) {
    double c = beta[b];
    if (c == 0.0) continue;
    for (uint32_t e = offsets[b]; e < offsets[b + 1]; e++) {
      double *p = x + 3 * (size_t)vertices[e];
      const float *d = deltas + 3 * (size_t)e;
      p[0] += c * d[0], p[1] += c * d[1], p[2] += c * d[2];
    }
  }
}

void hfc_deform_blendshapes_vjp(size_t n_shapes, const uint32_t *offsets, const uint32_t *vertices,
                                const float *deltas, const double *dx, double *dbeta) {
  if (!dbeta) return;
  for (size_t b = 0; b < n_shapes; b++) {
    double acc = 0.0;
    for (uint32_t e = offsets[b]; e < offsets[b + 1]; e++) {
      const double *g = dx + 3 * (size_t)vertices[e];
      const float *d = deltas + 3 * (size_t)e;
      acc += g[0] * d[0] + g[1] * d[1] + g[2] * d[2];
    }
    dbeta[b] += acc;
  }
}

void hfc_deform_node_rotations(size_t n_nodes, const double *A, double *R) {
  static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (size_t k = 0; k < n_nodes; k++) {
    if (A)
      hfc_fk_rodrigues(A + 3 * k, R + 9 * k);
    else
      memcpy(R + 9 * k, I, sizeof I);
  }
}

void hfc_deform_node_rotations_vjp(size_t n_nodes, const double *A, const double *dR, double *dA) {
  static const double zero[3] = {0, 0, 0};
  for (size_t k = 0; k < n_nodes; k++)
    hfc_fk_rodrigues_vjp(A ? A + 3 * k : zero, dR + 9 * k, dA + 3 * k);
}

void hfc_deform_embedded(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                         const double *weights, const double *g, const double *R, const double *T,
                         const double *x, double *y) {
  for (size_t i = 0; i < n_vertices; i++) {
    const int32_t *nd = nodes + i * n_slots;
    const double *wt = weights + i * n_slots, *p = x + 3 * i;
    double acc[3] = {0, 0, 0};
    for (size_t s = 0; s < n_slots; s++) {
      if (nd[s] < 0) continue;
      size_t k = (size_t)nd[s];
      const double *gk = g + 3 * k, *Rk = R + 9 * k, w = wt[s];
      double q[3] = {p[0] - gk[0], p[1] - gk[1], p[2] - gk[2]};
      for (int r = 0; r < 3; r++) {
        double v = Rk[3 * r] * q[0] + Rk[3 * r + 1] * q[1] + Rk[3 * r + 2] * q[2] + gk[r];
        if (T) v += T[3 * k + r];
        acc[r] += w * v;
      }
    }
    y[3 * i] = acc[0], y[3 * i + 1] = acc[1], y[3 * i + 2] = acc[2];
  }
}

void hfc_deform_node_affines(size_t n_nodes, const double *g, const double *R, const double *T,
                             double *N) {
  for (size_t k = 0; k < n_nodes; k++) {
    const double *gk = g + 3 * k, *Rk = R + 9 * k;
    double *n = N + 12 * k;
    for (int r = 0; r < 3; r++) {
      n[4 * r] = Rk[3 * r], n[4 * r + 1] = Rk[3 * r + 1], n[4 * r + 2] = Rk[3 * r + 2];
      /* Exactly 0 for R = I and T = 0, so the rest pose stays exact. */
      double Rg = Rk[3 * r] * gk[0] + Rk[3 * r + 1] * gk[1] + Rk[3 * r + 2] * gk[2];
      n[4 * r + 3] = (gk[r] - Rg) + (T ? T[3 * k + r] : 0.0);
    }
  }
}

void hfc_deform_embedded_affine(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                                const double *weights, const double *N, const double *x,
                                double *y) {
  for (size_t i = 0; i < n_vertices; i++) {
    const int32_t *nd = nodes + i * n_slots;
    const double *wt = weights + i * n_slots, *p = x + 3 * i;
    double B[12] = {0};
    for (size_t s = 0; s < n_slots; s++) {
      if (nd[s] < 0) continue;
      const double *n = N + 12 * (size_t)nd[s], w = wt[s];
      for (int e = 0; e < 12; e++) B[e] += w * n[e];
    }
    for (int r = 0; r < 3; r++)
      y[3 * i + r] = B[4 * r] * p[0] + B[4 * r + 1] * p[1] + B[4 * r + 2] * p[2] + B[4 * r + 3];
  }
}

void hfc_deform_embedded_vjp(size_t n_vertices, size_t n_slots, const int32_t *nodes,
                             const double *weights, const double *g, const double *R,
                             const double *x, const double *dy, double *dx, double *dR,
                             double *dT) {
  for (size_t i = 0; i < n_vertices; i++) {
    const int32_t *nd = nodes + i * n_slots;
    const double *wt = weights + i * n_slots, *p = x + 3 * i, *gy = dy + 3 * i;
    for (size_t s = 0; s < n_slots; s++) {
      if (nd[s] < 0) continue;
      size_t k = (size_t)nd[s];
      const double *Rk = R + 9 * k, w = wt[s];
      double wg[3] = {w * gy[0], w * gy[1], w * gy[2]};
      if (dx)
        for (int c = 0; c < 3; c++)
          dx[3 * i + c] += Rk[c] * wg[0] + Rk[3 + c] * wg[1] + Rk[6 + c] * wg[2];
      if (dR) {
        const double *gk = g + 3 * k;
        double q[3] = {p[0] - gk[0], p[1] - gk[1], p[2] - gk[2]};
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 3; c++) dR[9 * k + 3 * r + c] += wg[r] * q[c];
      }
      if (dT)
        for (int r = 0; r < 3; r++) dT[3 * k + r] += wg[r];
    }
  }
}
