/* Small fixed-size matrix helpers shared by the character modules (private header).
 * Row-major, column vectors, as in hfc_character.h: a 4x4 M maps p to M p and keeps its
 * translation in M[3], M[7], M[11]; a 3x3 R is R[3 * row + col]. */
#ifndef HFC_CHARACTER_MATH_H
#define HFC_CHARACTER_MATH_H

#include <string.h>

static inline void hfc__m4_identity(double *M) {
  memset(M, 0, 16 * sizeof *M);
  M[0] = M[5] = M[10] = M[15] = 1.0;
}

/* C = A B for affine 4x4 (last rows 0 0 0 1); C may alias neither A nor B. */
static inline void hfc__m4_mul_affine(const double *A, const double *B, double *C) {
  for (int i = 0; i < 3; i++) {
    const double a0 = A[4 * i], a1 = A[4 * i + 1], a2 = A[4 * i + 2];
    C[4 * i + 0] = a0 * B[0] + a1 * B[4] + a2 * B[8];
    C[4 * i + 1] = a0 * B[1] + a1 * B[5] + a2 * B[9];
    C[4 * i + 2] = a0 * B[2] + a1 * B[6] + a2 * B[10];
    C[4 * i + 3] = a0 * B[3] + a1 * B[7] + a2 * B[11] + A[4 * i + 3];
  }
  C[12] = C[13] = C[14] = 0.0;
  C[15] = 1.0;
}

/* C = A B for 3x3; no aliasing. */
static inline void hfc__m3_mul(const double *A, const double *B, double *C) {
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      C[3 * i + k] = A[3 * i] * B[k] + A[3 * i + 1] * B[3 + k] + A[3 * i + 2] * B[6 + k];
}
/* C = A^T B for 3x3; no aliasing. */
static inline void hfc__m3_mul_tn(const double *A, const double *B, double *C) {
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      C[3 * i + k] = A[i] * B[k] + A[3 + i] * B[3 + k] + A[6 + i] * B[6 + k];
}
/* C = A B^T for 3x3; no aliasing. */
static inline void hfc__m3_mul_nt(const double *A, const double *B, double *C) {
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      C[3 * i + k] =
          A[3 * i] * B[3 * k] + A[3 * i + 1] * B[3 * k + 1] + A[3 * i + 2] * B[3 * k + 2];
}
static inline double hfc__dot9(const double *A, const double *B) {
  double s = 0.0;
  for (int i = 0; i < 9; i++) s += A[i] * B[i];
  return s;
}
static inline void hfc__m4_to_m3(const double *M, double *R) {
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) R[3 * i + k] = M[4 * i + k];
}

#endif
