/* calib/hfc_undistort: keypoint round trips, a distorted grid that comes out straight, the
 * alpha choice of the new camera, OpenPose frames. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_undistort.h"
#include "core/hfc_error.h"

static const hfc_intrinsics KD = {500, 505, 320.5, 240.25, {-0.28, 0.09, 0.0012, -0.0008, -0.01}};

static void test_pixel_round_trip(void **state) {
  (void)state;
  hfc_intrinsics Kn;
  HFC_ASSERT_OK(hfc_undistort_new_camera(&KD, 640, 480, -1, &Kn));
  HFC_ASSERT_NEAR(Kn.fx, KD.fx, 0);
  HFC_ASSERT_NEAR(Kn.dist[0], 0, 0);
  double worst = 0;
  for (int j = 0; j <= 48; j++)
    for (int i = 0; i <= 64; i++) {
      double uv[2] = {i * 10.0, j * 10.0}, d[2], back[2];
      hfc_undistort_distort_pixel(&KD, &Kn, uv, d); /* undistorted -> distorted */
      HFC_ASSERT_OK(hfc_undistort_pixel(&KD, &Kn, d, back));
      worst = fmax(worst, fmax(fabs(back[0] - uv[0]), fabs(back[1] - uv[1])));
    }
  HFC_ASSERT_NEAR(worst, 0, 1e-6); /* measured ~1e-10 px */
  /* The distortion is real: a corner pixel moves by tens of pixels. */
  double c[2] = {0, 0}, d[2];
  hfc_undistort_distort_pixel(&KD, &Kn, c, d);
  assert_true(hypot(d[0] - c[0], d[1] - c[1]) > 30);
}

/* Vertical stripes straight in undistorted coordinates: f(x_u). The distorted image holds
 * f(x_u(pixel)); after undistortion every column must be constant and equal to f at the
 * column's own x_u. */
static double stripes(double xu) { return 0.5 + 0.5 * cos(2 * M_PI * xu / 0.125); }

static void test_grid_becomes_straight(void **state) {
  (void)state;
  const int W = 640, H = 480;
  hfc_image *src, *out;
  HFC_ASSERT_OK(hfc_image_create(W, H, 1, HFC_PIXEL_F32, &src));
  double dev_in = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      double xd[2] = {(i + 0.5 - KD.cx) / KD.fx, (j + 0.5 - KD.cy) / KD.fy}, xu[2];
      HFC_ASSERT_OK(hfc_camera_undistort(KD.dist, xd, xu));
      float v = (float)stripes(xu[0]);
      ((float *)hfc_image_row(src, j))[i] = v;
      dev_in = fmax(dev_in, fabs(v - stripes(xd[0]))); /* vs straight stripes in distorted */
    }
  hfc_intrinsics Kn;
  HFC_ASSERT_OK(hfc_undistort_new_camera(&KD, W, H, 0, &Kn)); /* alpha 0: no black border */
  HFC_ASSERT_OK(hfc_undistort_image(src, &KD, &Kn, W, H, &out));
  double worst = 0, col_spread = 0;
  for (int i = 2; i < W - 2; i++) {
    double mn = 1e9, mx = -1e9, want = stripes((i + 0.5 - Kn.cx) / Kn.fx);
    for (int j = 2; j < H - 2; j++) {
      double v = ((float *)hfc_image_row(out, j))[i];
      worst = fmax(worst, fabs(v - want));
      mn = fmin(mn, v), mx = fmax(mx, v);
    }
    col_spread = fmax(col_spread, mx - mn);
  }
  assert_true(dev_in > 0.5); /* the input stripes are strongly curved */
  HFC_ASSERT_NEAR(worst, 0, 0.03);      /* measured 0.006: bilinear interpolation error */
  HFC_ASSERT_NEAR(col_spread, 0, 0.03); /* each column is one stripe value: straight lines */
  hfc_image_free(src);
  hfc_image_free(out);
}

static void test_alpha(void **state) {
  (void)state;
  const int W = 640, H = 480;
  hfc_intrinsics K0, K1;
  HFC_ASSERT_OK(hfc_undistort_new_camera(&KD, W, H, 0, &K0));
  HFC_ASSERT_OK(hfc_undistort_new_camera(&KD, W, H, 1, &K1));
  assert_true(K1.fx < K0.fx && K1.fy < K0.fy); /* alpha 1 sees more: a shorter focal length */
  hfc_image *one, *o0, *o1;
  HFC_ASSERT_OK(hfc_image_create(W, H, 1, HFC_PIXEL_U8, &one));
  memset(one->data, 255, one->stride * (size_t)H);
  HFC_ASSERT_OK(hfc_undistort_image(one, &KD, &K0, W, H, &o0));
  HFC_ASSERT_OK(hfc_undistort_image(one, &KD, &K1, W, H, &o1));
  long black0 = 0, black1 = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      black0 += ((uint8_t *)hfc_image_row(o0, j))[i] == 0;
      black1 += ((uint8_t *)hfc_image_row(o1, j))[i] == 0;
    }
  HFC_ASSERT_NEAR(black0, 0, 0);   /* alpha 0: every pixel valid */
  assert_true(black1 > 1000);      /* alpha 1: black corners */
  /* alpha 1: every source border pixel lands inside the output. */
  for (int k = 0; k <= 64; k++) {
    double pts[4][2] = {{0, k * H / 64.0}, {W, k * H / 64.0}, {k * W / 64.0, 0}, {k * W / 64.0, H}};
    for (int s = 0; s < 4; s++) {
      double o[2];
      HFC_ASSERT_OK(hfc_undistort_pixel(&KD, &K1, pts[s], o));
      assert_true(o[0] >= -1e-6 && o[0] <= W + 1e-6 && o[1] >= -1e-6 && o[1] <= H + 1e-6);
    }
  }
  HFC_ASSERT_FAILS_WITH(hfc_undistort_new_camera(&KD, W, H, 1.5, &K1), "alpha 1.5");
  hfc_image_free(one);
  hfc_image_free(o0);
  hfc_image_free(o1);
}

static void test_openpose(void **state) {
  (void)state;
  hfc_openpose_frame *f;
  HFC_ASSERT_OK(hfc_openpose_frame_create(1, &f));
  hfc_openpose_person *p = &f->people[0];
  p->present[HFC_OPENPOSE_POSE] = 1;
  p->n_pose_points = 25;
  p->pose[0] = (hfc_openpose_keypoint){12.25f, 30.5f, 0.75f};
  p->pose[1] = (hfc_openpose_keypoint){0, 0, 0}; /* not detected */
  p->pose[2] = (hfc_openpose_keypoint){600.0f, 400.0f, 0.5f};
  hfc_intrinsics Kn;
  HFC_ASSERT_OK(hfc_undistort_new_camera(&KD, 640, 480, -1, &Kn));
  long dropped = -1;
  HFC_ASSERT_OK(hfc_undistort_openpose(f, &KD, &Kn, &dropped));
  HFC_ASSERT_NEAR(dropped, 0, 0);
  double uv[2] = {12.25 + 0.5, 30.5 + 0.5}, o[2];
  HFC_ASSERT_OK(hfc_undistort_pixel(&KD, &Kn, uv, o));
  HFC_ASSERT_NEAR(p->pose[0].x, o[0] - 0.5, 1e-4); /* float storage */
  HFC_ASSERT_NEAR(p->pose[0].y, o[1] - 0.5, 1e-4);
  HFC_ASSERT_NEAR(p->pose[0].confidence, 0.75, 0);
  HFC_ASSERT_NEAR(p->pose[1].x, 0, 0);
  HFC_ASSERT_NEAR(p->pose[1].y, 0, 0);
  /* Distort back: the original keypoint within float precision. */
  double u2[2] = {p->pose[2].x + 0.5, p->pose[2].y + 0.5}, d2[2];
  hfc_undistort_distort_pixel(&KD, &Kn, u2, d2);
  HFC_ASSERT_NEAR(d2[0] - 0.5, 600.0, 1e-3);
  HFC_ASSERT_NEAR(d2[1] - 0.5, 400.0, 1e-3);
  hfc_openpose_frame_free(f);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_pixel_round_trip),
      cmocka_unit_test(test_grid_becomes_straight),
      cmocka_unit_test(test_alpha),
      cmocka_unit_test(test_openpose),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
