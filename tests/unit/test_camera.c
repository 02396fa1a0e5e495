/* Unit tests of geom/hfc_camera: models, rotations, distortion, projection and Jacobians. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/hfc_error.h"
#include "geom/hfc_camera.h"

/* OpenCV's reference calibration of its left chessboard camera (samples/data/left_intrinsics.yml,
 * also in $HFC_DATA_DIR/opencv_chessboard_calib): strong barrel distortion with k3. */
static const hfc_intrinsics REF = {
    535.91573396,
    535.91573396,
    342.28315473,
    235.57082910,
    {-0.266372609, -0.038588899, 0.001783195, -0.000281221, 0.238391531}};

/* Largest |analytic - numeric| / max(1, |analytic|) seen per test, for the report. */
static double g_worst;

/* Central differences, step h * max(1, |p|). Asserts every entry of the n_out x n_in Jacobian
 * J (row-major) within rel_tol relative to max(1, |J|). */
typedef void (*fn_t)(const double *p, double *out, const void *ctx);
static void check_jacobian(fn_t f, const void *ctx, const double *p0, int n_in, int n_out,
                           const double *J, double h, double rel_tol, const char *what) {
  double p[16], op[8], om[8];
  memcpy(p, p0, (size_t)n_in * sizeof(double));
  for (int j = 0; j < n_in; j++) {
    double step = h * fmax(1.0, fabs(p0[j]));
    p[j] = p0[j] + step;
    f(p, op, ctx);
    p[j] = p0[j] - step;
    f(p, om, ctx);
    p[j] = p0[j];
    for (int i = 0; i < n_out; i++) {
      double num = (op[i] - om[i]) / (2 * step);
      double a = J[i * n_in + j];
      double rel = fabs(a - num) / fmax(1.0, fabs(a));
      if (rel > g_worst) g_worst = rel;
      if (!(rel <= rel_tol)) {
        print_error("%s: J[%d][%d] analytic %.12g numeric %.12g (rel %.3g > %.3g)\n", what, i, j, a,
                    num, rel, rel_tol);
        fail();
      }
    }
  }
}

static void random_rotation(hfc_test_rng *rng, double R[9]) {
  double q[4];
  for (int i = 0; i < 4; i++) q[i] = hfc_test_rng_uniform(rng) * 2 - 1;
  hfc_rot_quat_to_matrix(q, R);
}

static double mat_maxdiff(const double *a, const double *b, int n) {
  double m = 0;
  for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i] - b[i]));
  return m;
}

/* ---- models ---- */

static void test_models(void **state) {
  (void)state;
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_SIMPLE_PINHOLE), 3);
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_PINHOLE), 4);
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_SIMPLE_RADIAL), 4);
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_RADIAL), 5);
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_OPENCV), 8);
  assert_int_equal(hfc_camera_model_n_params(HFC_CAMERA_FULL_OPENCV), 12);
  assert_int_equal(hfc_camera_model_n_params(5), -1); /* OPENCV_FISHEYE: not supported */
  assert_int_equal(hfc_camera_model_from_name("RADIAL"), 3);
  assert_int_equal(hfc_camera_model_from_name("radial"), -1);
  assert_string_equal(hfc_camera_model_name(4), "OPENCV");

  /* Each model converts to the general form and back to itself, bit-exactly. */
  const hfc_camera cams[] = {
      {0, 640, 480, {500.25, 320.5, 240.5}},
      {1, 640, 480, {500.25, 501.5, 320.5, 240.5}},
      {2, 640, 480, {500.25, 320.5, 240.5, -0.1}},
      {3, 640, 480, {500.25, 320.5, 240.5, -0.1, 0.02}},
      {4, 640, 480, {500.25, 501.5, 320.5, 240.5, -0.1, 0.02, 1e-3, -2e-3}},
      {6, 640, 480, {500.25, 501.5, 320.5, 240.5, -0.1, 0.02, 1e-3, -2e-3, 0.003, 0, 0, 0}},
  };
  for (size_t i = 0; i < sizeof cams / sizeof cams[0]; i++) {
    hfc_intrinsics K;
    hfc_camera back;
    HFC_ASSERT_OK(hfc_camera_check(&cams[i], "c"));
    HFC_ASSERT_OK(hfc_camera_get_intrinsics(&cams[i], "c", &K));
    HFC_ASSERT_OK(hfc_camera_from_intrinsics(&K, 640, 480, -1, "c", &back));
    assert_int_equal(back.model_id, cams[i].model_id); /* the smallest exact model */
    assert_memory_equal(back.params, cams[i].params, sizeof back.params);
  }
  hfc_intrinsics K;
  HFC_ASSERT_OK(hfc_camera_get_intrinsics(&cams[4], "c", &K));
  HFC_ASSERT_NEAR(K.fy, 501.5, 0);
  HFC_ASSERT_NEAR(K.dist[3], -2e-3, 0);
  HFC_ASSERT_NEAR(K.dist[4], 0, 0);
  hfc_camera out;
  HFC_ASSERT_FAILS_WITH(hfc_camera_from_intrinsics(&K, 640, 480, HFC_CAMERA_PINHOLE, "cam7", &out),
                        "cam7: camera model PINHOLE cannot hold");
  HFC_ASSERT_OK(hfc_camera_from_intrinsics(&K, 640, 480, HFC_CAMERA_FULL_OPENCV, "c", &out));
  HFC_ASSERT_NEAR(out.params[8], 0, 0);

  hfc_camera rational = cams[5];
  rational.params[10] = 0.5;
  HFC_ASSERT_FAILS_WITH(hfc_camera_get_intrinsics(&rational, "x.txt:4", &K),
                        "x.txt:4: FULL_OPENCV with nonzero k4");
  hfc_camera bad = cams[1];
  bad.params[2] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_camera_check(&bad, "b"), "b: PINHOLE parameter 3 is not a finite");
  bad = cams[1];
  bad.params[1] = -1;
  HFC_ASSERT_FAILS_WITH(hfc_camera_check(&bad, "b"), "focal length must be positive");
  bad = cams[1];
  bad.width = 0;
  HFC_ASSERT_FAILS_WITH(hfc_camera_check(&bad, "b"), "image size 0x480");
}

/* ---- rotations ---- */

static void check_rotation_round_trips(const double r[3], double tol_vec) {
  double R[9], q[4], r2[3], R2[9], q2[4], R3[9], r3[3];
  hfc_rot_rodrigues_to_matrix(r, R);
  /* R is orthonormal with det +1. */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j];
      HFC_ASSERT_NEAR(d, i == j, 2e-15);
    }
  hfc_rot_matrix_to_quat(R, q);
  hfc_rot_quat_to_matrix(q, R2);
  HFC_ASSERT_NEAR(mat_maxdiff(R, R2, 9), 0, 2e-15);
  hfc_rot_matrix_to_rodrigues(R, r2);
  hfc_rot_rodrigues_to_matrix(r2, R3);
  HFC_ASSERT_NEAR(mat_maxdiff(R, R3, 9), 0, 2e-15);
  hfc_rot_rodrigues_to_quat(r, q2);
  assert_true(hfc_rot_quat_normalize(q2) == 0);
  HFC_ASSERT_NEAR(mat_maxdiff(q, q2, 4), 0, 2e-15);
  hfc_rot_quat_to_rodrigues(q2, r3);
  if (tol_vec > 0) { /* the vector itself is unique for angles below pi */
    HFC_ASSERT_NEAR(mat_maxdiff(r, r2, 3), 0, tol_vec);
    HFC_ASSERT_NEAR(mat_maxdiff(r, r3, 3), 0, tol_vec);
  }
}

static void test_rotations(void **state) {
  (void)state;
  hfc_test_rng rng = {0x1234567};
  const double angles[] = {0,   1e-12, 1e-9, 1e-8,        3e-5,        1e-4,        1.0001e-4, 1e-3,
                           0.5, 2.0,   3.0,  M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9, M_PI};
  for (size_t a = 0; a < sizeof angles / sizeof angles[0]; a++) {
    for (int k = 0; k < 20; k++) {
      double axis[3], n = 0;
      for (int i = 0; i < 3; i++) {
        axis[i] = hfc_test_rng_uniform(&rng) * 2 - 1;
        n += axis[i] * axis[i];
      }
      n = sqrt(n);
      double r[3] = {axis[0] / n * angles[a], axis[1] / n * angles[a], axis[2] / n * angles[a]};
      /* Near pi the vector's error grows like eps / (pi - angle) (the axis sign flips at pi). */
      double tol = angles[a] < M_PI - 1e-3 ? 4e-15 * fmax(1, angles[a])
                                           : (angles[a] < M_PI - 1e-7 ? 1e-9 : 0);
      check_rotation_round_trips(r, tol);
    }
  }
  /* Known values: 90 degrees about z maps x to y. */
  double r[3] = {0, 0, M_PI / 2}, R[9], q[4];
  hfc_rot_rodrigues_to_matrix(r, R);
  const double Rz[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  HFC_ASSERT_NEAR(mat_maxdiff(R, Rz, 9), 0, 3e-16);
  hfc_rot_matrix_to_quat(R, q);
  HFC_ASSERT_NEAR(q[0], sqrt(0.5), 3e-16);
  HFC_ASSERT_NEAR(q[3], sqrt(0.5), 3e-16);
  /* 180 degrees about x: qw = 0. */
  const double Rx[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
  hfc_rot_matrix_to_quat(Rx, q);
  HFC_ASSERT_NEAR(fabs(q[1]), 1, 1e-16);
  HFC_ASSERT_NEAR(q[0], 0, 1e-16);
  double rv[3];
  hfc_rot_matrix_to_rodrigues(Rx, rv);
  HFC_ASSERT_NEAR(fabs(rv[0]), M_PI, 1e-15);
  /* Normalisation: negative qw is flipped, a zero quaternion is refused. */
  double qn[4] = {-2, 0, 0, 0};
  HFC_ASSERT_OK(hfc_rot_quat_normalize(qn));
  HFC_ASSERT_NEAR(qn[0], 1, 0);
  double qz[4] = {0, 0, 0, 0};
  assert_int_equal(hfc_rot_quat_normalize(qz), HFC_ERANGE);
  double qnan[4] = {NAN, 0, 0, 1};
  assert_int_equal(hfc_rot_quat_normalize(qnan), HFC_ERANGE);
  /* Random rotations through every path. */
  for (int k = 0; k < 200; k++) {
    double Rr[9], rr[3];
    random_rotation(&rng, Rr);
    hfc_rot_matrix_to_rodrigues(Rr, rr);
    check_rotation_round_trips(rr, 1e-14);
  }
  /* Camera centre: -R^T t. */
  double t[3] = {1, 2, 3}, c[3];
  hfc_pose_center(Rz, t, c);
  HFC_ASSERT_NEAR(c[0], -2, 0);
  HFC_ASSERT_NEAR(c[1], 1, 0);
  HFC_ASSERT_NEAR(c[2], -3, 0);
}

/* ---- distortion ---- */

static void test_distort_known_value(void **state) {
  (void)state;
  /* By hand, x = 0.1, y = -0.2, (k1, k2, p1, p2, k3) = (-0.2, 0.05, 0.001, -0.002, 0.01):
   *   r2 = 0.05, r4 = 0.0025, r6 = 0.000125
   *   radial = 1 - 0.01 + 0.000125 + 0.00000125 = 0.99012625, xy = -0.02
   *   xd = 0.099012625 + 2(0.001)(-0.02) + (-0.002)(0.05 + 0.02) = 0.098832625
   *   yd = -0.19802525 + 0.001(0.05 + 0.08) + 2(-0.002)(-0.02)  = -0.19781525 */
  const double d[5] = {-0.2, 0.05, 0.001, -0.002, 0.01};
  double xu[2] = {0.1, -0.2}, xd[2];
  hfc_camera_distort(d, xu, xd, NULL, NULL);
  HFC_ASSERT_NEAR(xd[0], 0.098832625, 1e-16);
  HFC_ASSERT_NEAR(xd[1], -0.19781525, 1e-16);
  /* And in pixels with fx = 500, fy = 510, cx = 320, cy = 240: u = 500 xd + 320. */
  hfc_intrinsics K = {500, 510, 320, 240, {-0.2, 0.05, 0.001, -0.002, 0.01}};
  double X[3] = {0.2, -0.4, 2.0}, uv[2];
  assert_int_equal(hfc_camera_project(&K, X, uv, NULL, NULL), 0);
  HFC_ASSERT_NEAR(uv[0], 320 + 500 * 0.098832625, 1e-12);
  HFC_ASSERT_NEAR(uv[1], 240 - 510 * 0.19781525, 1e-12);
  /* Behind the camera: flagged, not an error. */
  double B[3] = {0, 0, -1};
  assert_int_equal(hfc_camera_project(&K, B, uv, NULL, NULL), 1);
  assert_true(isnan(uv[0]));
}

typedef struct {
  const double *dist;
} dist_ctx;
static void f_distort_x(const double *p, double *out, const void *ctx) {
  hfc_camera_distort(((const dist_ctx *)ctx)->dist, p, out, NULL, NULL);
}
typedef struct {
  const double *xu;
} distp_ctx;
static void f_distort_d(const double *p, double *out, const void *ctx) {
  hfc_camera_distort(p, ((const distp_ctx *)ctx)->xu, out, NULL, NULL);
}

typedef struct {
  const hfc_intrinsics *K;
  const double *R, *t, *X;
} proj_ctx;
static void f_proj_Xc(const double *p, double *out, const void *ctx) {
  hfc_camera_project(((const proj_ctx *)ctx)->K, p, out, NULL, NULL);
}
static void f_proj_K(const double *p, double *out, const void *ctx) {
  hfc_intrinsics K;
  memcpy(&K, p, sizeof K);
  hfc_camera_project(&K, ((const proj_ctx *)ctx)->X, out, NULL, NULL);
}
static void f_proj_Xw(const double *p, double *out, const void *ctx) {
  const proj_ctx *c = ctx;
  hfc_camera_project_world(c->K, c->R, c->t, p, out, NULL, NULL, NULL, NULL);
}
static void f_proj_pose(const double *p, double *out, const void *ctx) {
  const proj_ctx *c = ctx;
  double dR[9], R[9], t[3];
  hfc_rot_rodrigues_to_matrix(p, dR);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      R[3 * i + j] =
          dR[3 * i] * c->R[j] + dR[3 * i + 1] * c->R[3 + j] + dR[3 * i + 2] * c->R[6 + j];
  for (int i = 0; i < 3; i++) t[i] = c->t[i] + p[3 + i];
  hfc_camera_project_world(c->K, R, t, c->X, out, NULL, NULL, NULL, NULL);
}

static void test_jacobians(void **state) {
  (void)state;
  hfc_test_rng rng = {0xfeed};
  const hfc_intrinsics Ks[] = {
      REF,
      {800, 790, 960.5, 540.5, {0, 0, 0, 0, 0}},
      {1200, 1210, 1000, 700, {0.1, -0.05, -0.002, 0.003, 0.02}},
  };
  const double TOL = 1e-6, H = 1e-6;
  g_worst = 0;
  for (size_t k = 0; k < sizeof Ks / sizeof Ks[0]; k++) {
    const hfc_intrinsics *K = &Ks[k];
    for (int n = 0; n < 40; n++) {
      /* A point that projects inside a 640x480-ish field of view at 1..6 m. */
      double z = 1 + 5 * hfc_test_rng_uniform(&rng);
      double Xc[3] = {(hfc_test_rng_uniform(&rng) - 0.5) * 1.1 * z,
                      (hfc_test_rng_uniform(&rng) - 0.5) * 0.8 * z, z};
      double xu[2] = {Xc[0] / z, Xc[1] / z}, xd[2], Jx[4], Jd[10];
      hfc_camera_distort(K->dist, xu, xd, Jx, Jd);
      dist_ctx dc = {K->dist};
      check_jacobian(f_distort_x, &dc, xu, 2, 2, Jx, H, TOL, "distort J_x");
      distp_ctx dp = {xu};
      check_jacobian(f_distort_d, &dp, K->dist, 5, 2, Jd, H, TOL, "distort J_dist");

      double uv[2], JXc[6], JK[18];
      assert_int_equal(hfc_camera_project(K, Xc, uv, JXc, JK), 0);
      proj_ctx pc = {K, NULL, NULL, Xc};
      check_jacobian(f_proj_Xc, &pc, Xc, 3, 2, JXc, H, TOL, "project J_Xc");
      check_jacobian(f_proj_K, &pc, (const double *)K, 9, 2, JK, H, TOL, "project J_K");

      /* World frame with a random pose that keeps the point at the same camera coordinates. */
      double R[9], t[3], Xw[3];
      random_rotation(&rng, R);
      for (int i = 0; i < 3; i++) t[i] = (hfc_test_rng_uniform(&rng) - 0.5) * 4;
      for (int i = 0; i < 3; i++) /* Xw = R^T (Xc - t) */
        Xw[i] = R[i] * (Xc[0] - t[0]) + R[3 + i] * (Xc[1] - t[1]) + R[6 + i] * (Xc[2] - t[2]);
      double uv2[2], JXw[6], JXc2[6], JK2[18], Jp[12];
      assert_int_equal(hfc_camera_project_world(K, R, t, Xw, uv2, JXw, JXc2, JK2, Jp), 0);
      HFC_ASSERT_NEAR(uv2[0], uv[0], 1e-9);
      HFC_ASSERT_NEAR(uv2[1], uv[1], 1e-9);
      proj_ctx wc = {K, R, t, Xw};
      check_jacobian(f_proj_Xw, &wc, Xw, 3, 2, JXw, H, TOL, "project_world J_Xw");
      check_jacobian(f_proj_Xc, &pc, Xc, 3, 2, JXc2, H, TOL, "project_world J_Xc");
      double zero6[6] = {0};
      check_jacobian(f_proj_pose, &wc, zero6, 6, 2, Jp, H, TOL, "project_world J_pose");
    }
  }
  printf("jacobians: worst relative error %.3g (tolerance %.1g)\n", g_worst, TOL);
}

/* ---- undistortion and round trips ---- */

static void test_round_trip(void **state) {
  (void)state;
  const hfc_intrinsics Ks[] = {
      REF,
      {1200, 1210, 1000, 700, {0.1, -0.05, -0.002, 0.003, 0.02}},
      {900, 900, 640, 360, {-0.35, 0.12, 0.0005, -0.0008, -0.015}},
  };
  const int W[] = {640, 2000, 1280}, H[] = {480, 1400, 720};
  double worst_px = 0, worst_norm = 0;
  for (int k = 0; k < 3; k++) {
    double R[9], t[3] = {0.1, -0.2, 3};
    double r[3] = {0.1, -0.3, 0.2};
    hfc_rot_rodrigues_to_matrix(r, R);
    /* A grid of about 8 px spacing that includes the border and the corners. */
    int nx = W[k] / 8, ny = H[k] / 8;
    for (int yi = 0; yi <= ny; yi++) {
      for (int xi = 0; xi <= nx; xi++) {
        double x = (double)W[k] * xi / nx, y = (double)H[k] * yi / ny;
        double uv[2] = {x, y}, ray[3], back[2];
        HFC_ASSERT_OK(hfc_camera_unproject(&Ks[k], uv, ray));
        double Xc[3] = {ray[0] * 2.5, ray[1] * 2.5, 2.5};
        assert_int_equal(hfc_camera_project(&Ks[k], Xc, back, NULL, NULL), 0);
        worst_px = fmax(worst_px, fmax(fabs(back[0] - x), fabs(back[1] - y)));
        /* The world-frame ray passes through the same pixel. */
        double o[3], d[3], Xw[3], back2[2];
        HFC_ASSERT_OK(hfc_camera_unproject_world(&Ks[k], R, t, uv, o, d));
        HFC_ASSERT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1, 1e-15);
        for (int i = 0; i < 3; i++) Xw[i] = o[i] + 4 * d[i];
        assert_int_equal(hfc_camera_project_world(&Ks[k], R, t, Xw, back2, NULL, NULL, NULL, NULL),
                         0);
        worst_px = fmax(worst_px, fmax(fabs(back2[0] - x), fabs(back2[1] - y)));
      }
    }
    /* Normalised-coordinate round trip distort(undistort(xd)) == xd. */
    for (int i = 0; i <= 20; i++) {
      double xd[2] = {-0.6 + 0.06 * i, 0.45 - 0.045 * i}, xu[2], xd2[2];
      HFC_ASSERT_OK(hfc_camera_undistort(Ks[k].dist, xd, xu));
      hfc_camera_distort(Ks[k].dist, xu, xd2, NULL, NULL);
      worst_norm = fmax(worst_norm, fmax(fabs(xd2[0] - xd[0]), fabs(xd2[1] - xd[1])));
    }
  }
  printf("round trip: worst %.3g px, %.3g normalised\n", worst_px, worst_norm);
  HFC_ASSERT_NEAR(worst_px, 0, 1e-6);
  HFC_ASSERT_NEAR(worst_norm, 0, 1e-12);

  /* No distortion: exact. */
  const double d0[5] = {0};
  double xd[2] = {0.3, -0.7}, xu[2];
  HFC_ASSERT_OK(hfc_camera_undistort(d0, xd, xu));
  HFC_ASSERT_NEAR(xu[0], 0.3, 0);
  /* Beyond the fold of strong barrel distortion: x (1 - x^2) never reaches 2 for x > 0, and the
   * root Newton could find at x < -1 is on the wrong branch. */
  const double fold[5] = {-1, 0, 0, 0, 0};
  double far[2] = {2, 0};
  HFC_ASSERT_FAILS_WITH(hfc_camera_undistort(fold, far, xu), "undistort");
  assert_true(isnan(xu[0]));
  double nanpt[2] = {NAN, 0};
  HFC_ASSERT_FAILS_WITH(hfc_camera_undistort(REF.dist, nanpt, xu), "not finite");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_models),
      cmocka_unit_test(test_rotations),
      cmocka_unit_test(test_distort_known_value),
      cmocka_unit_test(test_jacobians),
      cmocka_unit_test(test_round_trip),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
