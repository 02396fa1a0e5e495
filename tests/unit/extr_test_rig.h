/* The synthetic 8-camera ring of the extrinsics tests (test_extrinsics.c,
 * test_extrinsics_render.c): cameras, board poses and projected detections. Static helpers,
 * included by each test. */
#ifndef EXTR_TEST_RIG_H
#define EXTR_TEST_RIG_H

#include <math.h>
#include <string.h>

#include "calib/hfc_extrinsics.h"
#include "geom/hfc_camera.h"
#include "hfc_test.h"

#define NX 9
#define NY 6
#define SQ 0.10
#define NPTS (NX * NY)
#define NCAM 8
#define NFR 160
#define IMG 512

static double gauss(hfc_test_rng *g) {
  double u1 = hfc_test_rng_uniform(g), u2 = hfc_test_rng_uniform(g);
  if (u1 < 1e-300) u1 = 1e-300;
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

static void board_points(double *xyz) {
  for (int j = 0; j < NY; j++)
    for (int i = 0; i < NX; i++) {
      double *p = xyz + 3 * (j * NX + i);
      p[0] = (i + 1) * SQ, p[1] = (j + 1) * SQ, p[2] = 0;
    }
}

static void mul3(const double A[9], const double B[9], double C[9]) {
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
  memcpy(C, T, sizeof T);
}
static void apply3(const double A[9], const double x[3], double y[3]) {
  for (int i = 0; i < 3; i++) y[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
}

/* Look-at pose: camera at C looking at target, upright (world +Y up, camera y down). */
static void look_at(const double C[3], const double target[3], double R[9], double t[3]) {
  double z[3] = {target[0] - C[0], target[1] - C[1], target[2] - C[2]};
  double n = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
  for (int k = 0; k < 3; k++) z[k] /= n;
  double down[3] = {0, -1, 0};
  double x[3] = {down[1] * z[2] - down[2] * z[1], down[2] * z[0] - down[0] * z[2],
                 down[0] * z[1] - down[1] * z[0]};
  n = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  for (int k = 0; k < 3; k++) x[k] /= n;
  double y[3] = {z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
  for (int k = 0; k < 3; k++) R[k] = x[k], R[3 + k] = y[k], R[6 + k] = z[k];
  double tt[3];
  apply3(R, C, tt);
  for (int k = 0; k < 3; k++) t[k] = -tt[k];
}

typedef struct rig {
  hfc_intrinsics K[NCAM];
  double R[NCAM][9], t[NCAM][3], C[NCAM][3];
  double bR[NFR][9], bt[NFR][3]; /* X_world = bR X_board + bt */
  double xyz[3 * NPTS];
  /* detections */
  size_t n_views;
  hfc_extr_view views[NCAM * NFR];
  int ids[NCAM * NFR][NPTS];
  double uv[NCAM * NFR][2 * NPTS];
  int corrupt[NCAM * NFR][NPTS];
} rig;

/* The ring of hfc-synth's full preset (radius 3.2 m, height 1.6 m, f fills 1.9 m, 512x512);
 * boards near the ring centre (hfc-synth's own board frames face one camera each, which no
 * other camera sees, so they cannot link cameras); a camera sees a board when every corner is
 * inside the image and the printed side faces it within 70 degrees. */
static void make_rig(rig *g, double noise_px, double corrupt_frac, uint64_t seed) {
  hfc_test_rng rng = {seed};
  memset(g, 0, sizeof *g);
  board_points(g->xyz);
  double target[3] = {0, 0.9, 0};
  double f = IMG * 3.2 / 1.9;
  for (int c = 0; c < NCAM; c++) {
    double a = 2 * M_PI * c / NCAM;
    double C[3] = {3.2 * sin(a), 1.6, 3.2 * cos(a)};
    look_at(C, target, g->R[c], g->t[c]);
    memcpy(g->C[c], C, sizeof C);
    g->K[c] = (hfc_intrinsics){f * (1 + 0.01 * (c % 3)), f * (1 + 0.01 * (c % 3)),
                               IMG / 2.0 + 0.5 * c, IMG / 2.0 - 0.3 * c, {0, 0, 0, 0, 0}};
  }
  for (int b = 0; b < NFR; b++) {
    /* Near the ring centre, printed side towards azimuth phi: between cameras b and b + 1
     * for the first 8 frames (4 cameras see it), straight at camera b - 8 after (3 see it). */
    int az = b % (2 * NCAM);
    double phi = 2 * M_PI * (az < NCAM ? az + 0.5 : az - NCAM) / NCAM +
                 0.1 * (hfc_test_rng_uniform(&rng) - 0.5);
    double centre[3] = {1.6 * (hfc_test_rng_uniform(&rng) - 0.5),
                        0.9 + 0.6 * (hfc_test_rng_uniform(&rng) - 0.5),
                        1.6 * (hfc_test_rng_uniform(&rng) - 0.5)};
    /* Board axes: z (into the board) away from phi, x horizontal, y down; then tilted. */
    double zb[3] = {-sin(phi), 0, -cos(phi)}, yb[3] = {0, -1, 0};
    double xb[3] = {yb[1] * zb[2] - yb[2] * zb[1], yb[2] * zb[0] - yb[0] * zb[2],
                    yb[0] * zb[1] - yb[1] * zb[0]};
    double B[9] = {xb[0], yb[0], zb[0], xb[1], yb[1], zb[1], xb[2], yb[2], zb[2]};
    double w[3] = {1.0 * (hfc_test_rng_uniform(&rng) - 0.5), 1.0 * (hfc_test_rng_uniform(&rng) - 0.5),
                   0.3 * (hfc_test_rng_uniform(&rng) - 0.5)};
    double Rt[9];
    hfc_rot_rodrigues_to_matrix(w, Rt);
    mul3(B, Rt, g->bR[b]);
    double half[3] = {(NX + 1) * SQ / 2, (NY + 1) * SQ / 2, 0}, hw[3];
    apply3(g->bR[b], half, hw);
    for (int k = 0; k < 3; k++) g->bt[b][k] = centre[k] - hw[k];
  }
  for (int c = 0; c < NCAM; c++)
    for (int b = 0; b < NFR; b++) {
      /* printed side faces the camera: (C - origin) . z_board < 0 */
      double zb[3] = {g->bR[b][2], g->bR[b][5], g->bR[b][8]};
      double dv[3] = {g->C[c][0] - g->bt[b][0], g->C[c][1] - g->bt[b][1], g->C[c][2] - g->bt[b][2]};
      double dn = sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]);
      if ((dv[0] * zb[0] + dv[1] * zb[1] + dv[2] * zb[2]) / dn > -0.35) continue; /* > 70 deg */
      size_t v = g->n_views;
      int all_in = 1;
      for (int i = 0; i < NPTS && all_in; i++) {
        double Xw[3];
        apply3(g->bR[b], g->xyz + 3 * i, Xw);
        for (int k = 0; k < 3; k++) Xw[k] += g->bt[b][k];
        double *p = g->uv[v] + 2 * i;
        if (hfc_camera_project_world(&g->K[c], g->R[c], g->t[c], Xw, p, NULL, NULL, NULL, NULL) ||
            p[0] < 5 || p[1] < 5 || p[0] > IMG - 5 || p[1] > IMG - 5)
          all_in = 0;
        g->ids[v][i] = i;
      }
      if (!all_in) continue;
      for (int i = 0; i < NPTS; i++) {
        g->uv[v][2 * i] += noise_px * gauss(&rng);
        g->uv[v][2 * i + 1] += noise_px * gauss(&rng);
        if (hfc_test_rng_uniform(&rng) < corrupt_frac) {
          double r = 20 + 30 * hfc_test_rng_uniform(&rng), a = 2 * M_PI * hfc_test_rng_uniform(&rng);
          g->uv[v][2 * i] += r * cos(a);
          g->uv[v][2 * i + 1] += r * sin(a);
          g->corrupt[v][i] = 1;
        }
      }
      g->views[v] = (hfc_extr_view){(size_t)c, (size_t)b, NPTS, g->ids[v], g->uv[v]};
      g->n_views++;
    }
}

static const char *const NAMES[NCAM] = {"cam00", "cam01", "cam02", "cam03",
                                        "cam04", "cam05", "cam06", "cam07"};

static double rot_err_deg(const double A[9], const double B[9]) {
  double tr = 0;
  for (int i = 0; i < 9; i++) tr += A[i] * B[i]; /* trace(A^T B) */
  double c = (tr - 1) / 2;
  c = c > 1 ? 1 : c < -1 ? -1 : c;
  return acos(c) * 180 / M_PI;
}

#endif
