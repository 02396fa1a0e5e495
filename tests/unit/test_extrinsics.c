/* calib/hfc_extrinsics and shim/hfc_ceres_ba_shim on synthetic board views: the board corners
 * of a known 8-camera ring projected with Gaussian noise (criterion 2 of issue 4 without image
 * detection; the CLI test runs the same on rendered images). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_extrinsics.h"
#include "core/hfc_error.h"
#include "geom/hfc_camera.h"
#include "hfc_test.h"
#include "shim/hfc_ceres_ba_shim.h"
#include "extr_test_rig.h"

/* Runs the calibration in the world of a board frame and checks criterion 2's numbers. */
static void run_rig(double noise, double corrupt, int loss, int refine, double max_centre_m,
                    const char *label) {
  static rig g;
  make_rig(&g, noise, corrupt, 12345);
  assert_true(g.n_views >= 2 * NFR);
  hfc_intrinsics K0[NCAM];
  for (int c = 0; c < NCAM; c++) {
    K0[c] = g.K[c];
    if (refine) { /* a start 1% off in focal length */
      K0[c].fx *= 1.01, K0[c].fy *= 0.99;
    }
  }
  hfc_extr_problem p = {NCAM, NAMES, K0, NFR, NULL, g.n_views, g.views, NPTS, g.xyz};
  hfc_extr_opts o = hfc_extr_opts_default();
  o.loss = loss;
  o.loss_scale = 1.0;
  o.refine_mask = refine ? HFC_EXTR_REFINE_FOCAL : 0;
  o.world = HFC_EXTR_WORLD_BOARD;
  /* the world: the board frame seen by the most cameras (as a user would choose it) */
  int seen[NFR] = {0}, wf = 0;
  for (size_t v = 0; v < g.n_views; v++) seen[g.views[v].frame]++;
  for (int b = 1; b < NFR; b++)
    if (seen[b] > seen[wf]) wf = b;
  o.world_frame = (size_t)wf;
  hfc_extr_result *r = NULL;
  HFC_ASSERT_OK(hfc_extr_calibrate(&p, &o, &r));
  double worst_rot = 0, worst_c = 0, worst_f = 0;
  for (int c = 0; c < NCAM; c++) {
    /* GT in board frame 0: x_cam = R (bR X + bt) + t */
    double Rg[9], tg[3], tt[3];
    mul3(g.R[c], g.bR[wf], Rg);
    apply3(g.R[c], g.bt[wf], tt);
    for (int k = 0; k < 3; k++) tg[k] = tt[k] + g.t[c][k];
    double Cg[3], Ce[3];
    hfc_pose_center(Rg, tg, Cg);
    hfc_pose_center(r->R[c], r->t[c], Ce);
    double dc = sqrt((Cg[0] - Ce[0]) * (Cg[0] - Ce[0]) + (Cg[1] - Ce[1]) * (Cg[1] - Ce[1]) +
                     (Cg[2] - Ce[2]) * (Cg[2] - Ce[2]));
    worst_rot = fmax(worst_rot, rot_err_deg(Rg, r->R[c]));
    worst_c = fmax(worst_c, dc);
    worst_f = fmax(worst_f, fabs(r->K[c].fx / g.K[c].fx - 1));
    worst_f = fmax(worst_f, fabs(r->K[c].fy / g.K[c].fy - 1));
  }
  {
    /* relative to the reference camera: independent of how well board 0 is known */
    size_t rf = r->reference_camera;
    double wr = 0, wc = 0;
    for (int c = 0; c < NCAM; c++) {
      double Rg[9], Re[9], RgT[9], ReT[9];
      for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) RgT[3 * i + j] = g.R[rf][3 * j + i], ReT[3 * i + j] = r->R[rf][3 * j + i];
      mul3(g.R[c], RgT, Rg);
      mul3(r->R[c], ReT, Re);
      wr = fmax(wr, rot_err_deg(Rg, Re));
      double Cg[3], Ce[3], Cgr[3], Cer[3];
      hfc_pose_center(g.R[c], g.t[c], Cg);
      hfc_pose_center(r->R[c], r->t[c], Ce);
      double dg[3], de[3];
      for (int k = 0; k < 3; k++) dg[k] = Cg[k] - g.C[rf][k];
      double Cref[3];
      hfc_pose_center(r->R[rf], r->t[rf], Cref);
      for (int k = 0; k < 3; k++) de[k] = Ce[k] - Cref[k];
      apply3(g.R[rf], dg, Cgr);
      apply3(r->R[rf], de, Cer);
      wc = fmax(wc, sqrt(pow(Cgr[0] - Cer[0], 2) + pow(Cgr[1] - Cer[1], 2) + pow(Cgr[2] - Cer[2], 2)));
    }
    printf("  relative to the reference camera: worst rotation %.5f deg, centre %.4f mm\n", wr, wc * 1e3);
  }
  /* RMS over the uncorrupted detections (the corrupted ones are meant to stay off). */
  double ss = 0;
  size_t n = 0;
  for (size_t i = 0; i < r->n_residuals; i++) {
    const hfc_extr_residual *e = &r->residuals[i];
    long v = -1;
    for (size_t k = 0; k < g.n_views; k++)
      if (g.views[k].camera == e->camera && g.views[k].frame == e->frame) v = (long)k;
    assert_true(v >= 0);
    if (g.corrupt[v][e->corner_id]) continue;
    double du = e->uv_proj[0] - e->uv_obs[0], dv = e->uv_proj[1] - e->uv_obs[1];
    ss += du * du + dv * dv;
    n++;
  }
  double rms_clean = sqrt(ss / (double)n);
  printf("8-camera rig, %s: %zu views, %zu obs; init RMS %.3f px, RMS all %.3f px, inlier RMS %.4f px "
         "(%zu inliers), clean RMS %.4f px; worst rotation %.5f deg, centre %.4f mm, focal "
         "%.4f%%\n",
         label, g.n_views, r->n_residuals, r->init_rms, r->rms, r->rms_inlier, r->n_inliers,
         rms_clean, worst_rot, worst_c * 1e3, worst_f * 100);
  assert_true(worst_rot < 0.05);
  assert_true(worst_c < max_centre_m);
  if (refine) assert_true(worst_f < 0.002);
  assert_true(rms_clean < 0.3);
  assert_true(r->rms_inlier < 0.3);
  hfc_extr_result_free(r);
}

/* At 0.2 px of detection noise the world frame (one board, seen by 2-4 cameras 3 m away) is
 * known to about 2 mm, which bounds the camera centres in it: criterion 2's 1 mm is met from
 * 0.05 px (the last two tests), its rotation, focal and RMS limits at 0.2 px. */
static void test_rig_clean(void **s) {
  (void)s;
  run_rig(0.2, 0, HFC_EXTR_LOSS_HUBER, 1, 4e-3, "0.2 px noise, refine fx fy");
}
static void test_rig_fixed_intrinsics(void **s) {
  (void)s;
  run_rig(0.2, 0, HFC_EXTR_LOSS_NONE, 0, 3e-3, "0.2 px noise, fixed K, no loss");
}
static void test_rig_outliers_huber(void **s) {
  (void)s;
  run_rig(0.2, 0.05, HFC_EXTR_LOSS_HUBER, 1, 4e-3, "0.2 px noise, 5% corrupted 20-50 px, Huber 1 px");
}
static void test_rig_outliers_cauchy(void **s) {
  (void)s;
  run_rig(0.2, 0.05, HFC_EXTR_LOSS_CAUCHY, 1, 4e-3, "0.2 px noise, 5% corrupted 20-50 px, Cauchy 1 px");
}
static void test_rig_criterion2(void **s) {
  (void)s;
  run_rig(0.05, 0, HFC_EXTR_LOSS_HUBER, 1, 1e-3, "0.05 px noise, refine fx fy");
}
static void test_rig_criterion2_outliers(void **s) {
  (void)s;
  run_rig(0.05, 0.05, HFC_EXTR_LOSS_CAUCHY, 1, 1e-3, "0.05 px noise, 5% corrupted 20-50 px, Cauchy 1 px");
}

/* A camera whose frames nobody else saw is refused by name. */
static void test_disconnected_camera(void **s) {
  (void)s;
  static rig g;
  make_rig(&g, 0.2, 0, 7);
  /* keep cam05's views only in frames no other camera keeps */
  size_t m = 0;
  int frame_of_5[NFR] = {0};
  for (size_t v = 0; v < g.n_views; v++)
    if (g.views[v].camera == 5) frame_of_5[g.views[v].frame] = 1;
  for (size_t v = 0; v < g.n_views; v++)
    if (g.views[v].camera == 5 || !frame_of_5[g.views[v].frame]) g.views[m++] = g.views[v];
  hfc_extr_problem p = {NCAM, NAMES, g.K, NFR, NULL, m, g.views, NPTS, g.xyz};
  hfc_extr_opts o = hfc_extr_opts_default();
  hfc_extr_result *r = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_extr_calibrate(&p, &o, &r), "cam05: never sees the board");
  assert_null(r);
  /* a camera without any view */
  make_rig(&g, 0.2, 0, 7);
  m = 0;
  for (size_t v = 0; v < g.n_views; v++)
    if (g.views[v].camera != 3) g.views[m++] = g.views[v];
  p.n_views = m;
  HFC_ASSERT_FAILS_WITH(hfc_extr_calibrate(&p, &o, &r), "cam03: no board view");
}

/* Floor world: corner 0 of the floor board at the origin, its plane z = 0, its z axis -Z. */
static void test_floor_world(void **s) {
  (void)s;
  static rig g;
  make_rig(&g, 0.0, 0, 3);
  hfc_extr_problem p = {NCAM, NAMES, g.K, NFR, NULL, g.n_views, g.views, NPTS, g.xyz};
  hfc_extr_opts o = hfc_extr_opts_default();
  o.world = HFC_EXTR_WORLD_FLOOR;
  o.world_frame = 2;
  hfc_extr_result *r = NULL;
  HFC_ASSERT_OK(hfc_extr_calibrate(&p, &o, &r));
  const double *bR = r->board_R[2], *bt = r->board_t[2];
  double X0[3];
  apply3(bR, g.xyz, X0);
  for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(X0[k] + bt[k], 0, 1e-9);
  /* board x -> +X, board y -> -Y, board z -> -Z */
  HFC_ASSERT_NEAR(bR[0], 1, 1e-9);
  HFC_ASSERT_NEAR(bR[4], -1, 1e-9);
  HFC_ASSERT_NEAR(bR[8], -1, 1e-9);
  /* exact data: every camera's GT distance to corner 0 of board 2 is reproduced */
  for (int c = 0; c < NCAM; c++) {
    double Ce[3], c0[3];
    hfc_pose_center(r->R[c], r->t[c], Ce);
    apply3(g.bR[2], g.xyz, c0);
    for (int k = 0; k < 3; k++) c0[k] += g.bt[2][k];
    double dg = sqrt(pow(g.C[c][0] - c0[0], 2) + pow(g.C[c][1] - c0[1], 2) +
                     pow(g.C[c][2] - c0[2], 2));
    HFC_ASSERT_NEAR(sqrt(Ce[0] * Ce[0] + Ce[1] * Ce[1] + Ce[2] * Ce[2]), dg, 1e-6);
  }
  HFC_ASSERT_NEAR(r->rms, 0, 1e-6);
  hfc_extr_result_free(r);
}

static void test_pnp_exact(void **s) {
  (void)s;
  static rig g;
  make_rig(&g, 0.0, 0, 11);
  for (size_t v = 0; v < g.n_views; v += 5) {
    const hfc_extr_view *V = &g.views[v];
    double R[9], t[3], Rg[9], tg[3], tt[3];
    HFC_ASSERT_OK(hfc_extr_pnp_planar(&g.K[V->camera], V->n, V->ids, V->uv, NPTS, g.xyz, R, t));
    mul3(g.R[V->camera], g.bR[V->frame], Rg);
    apply3(g.R[V->camera], g.bt[V->frame], tt);
    for (int k = 0; k < 3; k++) tg[k] = tt[k] + g.t[V->camera][k];
    for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(R[k], Rg[k], 1e-7);
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(t[k], tg[k], 1e-7);
  }
  /* collinear corners: refused */
  int ids[6] = {0, 1, 2, 3, 4, 5};
  double uv[12];
  for (int i = 0; i < 6; i++) uv[2 * i] = 100 + 10 * i, uv[2 * i + 1] = 200;
  double R[9], t[3];
  assert_true(hfc_extr_pnp_planar(&g.K[0], 6, ids, uv, NPTS, g.xyz, R, t) < 0);
}

/* The shim: a small problem from a perturbed start converges to the truth, and its residuals
 * are those of geom/hfc_camera.h's projection (with distortion). */
static void test_ba_shim(void **s) {
  (void)s;
  hfc_test_rng rng = {99};
  double xyz[3 * NPTS];
  board_points(xyz);
  enum { NC = 3, NB = 4 };
  double cam[NC * 6], intr[NC * 9], board[NB * 6];
  for (int c = 0; c < NC; c++) {
    double a = 0.4 * (c - 1);
    double C[3] = {2.5 * sin(a), 0.2 * c, -2.5 * cos(a)}, tgt[3] = {0.3, 0.2, 0}, R[9], t[3];
    look_at(C, tgt, R, t);
    hfc_rot_matrix_to_rodrigues(R, cam + 6 * c);
    memcpy(cam + 6 * c + 3, t, sizeof t);
    double k9[9] = {800 + 10 * c, 805, 320, 240, -0.1, 0.02, 0.001, -0.0005, 0.001};
    memcpy(intr + 9 * c, k9, sizeof k9);
  }
  for (int b = 0; b < NB; b++) {
    double w[3] = {0.2 * (b - 1.5), 0.15 * b, 0.1}, t[3] = {-0.2 + 0.1 * b, -0.1, 0.3 * b};
    memcpy(board + 6 * b, w, sizeof w);
    memcpy(board + 6 * b + 3, t, sizeof t);
  }
  hfc_ceres_ba_obs obs[NC * NB * NPTS];
  size_t n = 0;
  for (int c = 0; c < NC; c++)
    for (int b = 0; b < NB; b++)
      for (int i = 0; i < NPTS; i++) {
        double Rb[9], Rc[9], Xw[3];
        hfc_rot_rodrigues_to_matrix(board + 6 * b, Rb);
        hfc_rot_rodrigues_to_matrix(cam + 6 * c, Rc);
        apply3(Rb, xyz + 3 * i, Xw);
        for (int k = 0; k < 3; k++) Xw[k] += board[6 * b + 3 + k];
        hfc_intrinsics K = {intr[9 * c], intr[9 * c + 1], intr[9 * c + 2], intr[9 * c + 3],
                            {intr[9 * c + 4], intr[9 * c + 5], intr[9 * c + 6], intr[9 * c + 7],
                             intr[9 * c + 8]}};
        obs[n].camera = c, obs[n].board = b;
        memcpy(obs[n].X, xyz + 3 * i, sizeof obs[n].X);
        assert_int_equal(hfc_camera_project_world(&K, Rc, cam + 6 * c + 3, Xw, obs[n].uv, NULL,
                                                  NULL, NULL, NULL),
                         0);
        n++;
      }
  /* residuals at the truth: the two projections agree */
  double res[2 * NC * NB * NPTS];
  hfc_ceres_ba_opts o = hfc_ceres_ba_opts_default();
  o.loss = HFC_CERES_BA_LOSS_NONE;
  o.max_iterations = 1;
  double c0[NC * 6], i0[NC * 9], b0[NB * 6];
  memcpy(c0, cam, sizeof cam), memcpy(i0, intr, sizeof intr), memcpy(b0, board, sizeof board);
  hfc_ceres_ba_summary sum;
  HFC_ASSERT_OK(hfc_ceres_ba_solve(NC, c0, i0, NB, b0, n, obs, &o, res, &sum));
  for (size_t i = 0; i < 2 * n; i++) HFC_ASSERT_NEAR(res[i], 0, 1e-9);
  /* perturbed start (camera 0 fixed), focal lengths refined too */
  memcpy(c0, cam, sizeof cam), memcpy(i0, intr, sizeof intr), memcpy(b0, board, sizeof board);
  for (int k = 6; k < NC * 6; k++) c0[k] += 0.02 * (hfc_test_rng_uniform(&rng) - 0.5);
  for (int k = 0; k < NB * 6; k++) b0[k] += 0.02 * (hfc_test_rng_uniform(&rng) - 0.5);
  for (int c = 0; c < NC; c++) i0[9 * c] *= 1.01, i0[9 * c + 1] *= 0.99;
  o.max_iterations = 100;
  o.intr_mask = (1u << HFC_INTR_FX) | (1u << HFC_INTR_FY);
  HFC_ASSERT_OK(hfc_ceres_ba_solve(NC, c0, i0, NB, b0, n, obs, &o, res, &sum));
  printf("BA shim: cost %.3g -> %.3g in %d iterations, RMS %.2e px\n", sum.initial_cost,
         sum.final_cost, sum.iterations, sum.rms);
  HFC_ASSERT_NEAR(sum.rms, 0, 1e-6);
  for (int k = 0; k < NC * 6; k++) HFC_ASSERT_NEAR(c0[k], cam[k], 1e-7);
  for (int k = 0; k < NB * 6; k++) HFC_ASSERT_NEAR(b0[k], board[k], 1e-7);
  for (int k = 0; k < NC * 9; k++) HFC_ASSERT_NEAR(i0[k], intr[k], 1e-5);
  /* bad input */
  obs[0].camera = NC;
  HFC_ASSERT_FAILS_WITH(hfc_ceres_ba_solve(NC, c0, i0, NB, b0, n, obs, &o, res, &sum),
                        "out of range");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ba_shim),
      cmocka_unit_test(test_pnp_exact),
      cmocka_unit_test(test_rig_clean),
      cmocka_unit_test(test_rig_fixed_intrinsics),
      cmocka_unit_test(test_rig_outliers_huber),
      cmocka_unit_test(test_rig_outliers_cauchy),
      cmocka_unit_test(test_rig_criterion2),
      cmocka_unit_test(test_rig_criterion2_outliers),
      cmocka_unit_test(test_disconnected_camera),
      cmocka_unit_test(test_floor_world),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
