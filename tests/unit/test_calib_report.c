/* calib/hfc_calib_report: residuals.csv round trip and strict reading, camera loading from
 * intri.yml / extri.yml, and the report picture (its size, that it is not blank, that the
 * panels hold the camera colours). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_calib_report.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_image_io.h"
#include "hfc_test.h"

static hfc_calib_residual make_res(const char *cam, long frame, int id, double du, double dv) {
  hfc_calib_residual r;
  memset(&r, 0, sizeof r);
  snprintf(r.camera, sizeof r.camera, "%s", cam);
  r.frame = frame;
  r.corner_id = id;
  r.u_proj = 100.0 + id;
  r.v_proj = 50.0 + frame;
  r.u_obs = r.u_proj + du;
  r.v_obs = r.v_proj + dv;
  return r;
}

static void test_residuals_round_trip(void **state) {
  (void)state;
  hfc_calib_residual in[3] = {make_res("cam00", 0, 3, 0.25, -0.125),
                              make_res("cam01", 12, 53, -1.5, 2.0),
                              make_res("cam01", 13, 0, 0.0, 0.0)};
  const char *p = hfc_test_path("residuals.csv");
  HFC_ASSERT_OK(hfc_calib_residuals_write(p, in, 3));
  hfc_calib_residual *out;
  size_t n;
  HFC_ASSERT_OK(hfc_calib_residuals_read(p, &out, &n));
  assert_int_equal(n, 3);
  for (size_t i = 0; i < 3; i++) {
    assert_string_equal(out[i].camera, in[i].camera);
    assert_int_equal(out[i].frame, in[i].frame);
    assert_int_equal(out[i].corner_id, in[i].corner_id);
    HFC_ASSERT_NEAR(out[i].u_obs, in[i].u_obs, 1e-6);
    HFC_ASSERT_NEAR(out[i].v_obs, in[i].v_obs, 1e-6);
    HFC_ASSERT_NEAR(out[i].u_proj, in[i].u_proj, 1e-6);
    HFC_ASSERT_NEAR(out[i].v_proj, in[i].v_proj, 1e-6);
  }
  free(out);
  /* The header only is an empty list. */
  const char *hdr = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\n";
  hfc_test_write_file(p, hdr, strlen(hdr));
  HFC_ASSERT_OK(hfc_calib_residuals_read(p, &out, &n));
  assert_int_equal(n, 0);
  free(out);
}

static void test_residuals_bad(void **state) {
  (void)state;
  const char *p = hfc_test_path("bad.csv");
  hfc_calib_residual *out;
  size_t n;
  const char *t1 = "cam,frame\n";
  hfc_test_write_file(p, t1, strlen(t1));
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_read(p, &out, &n), "bad.csv:1: not a residuals file");
  const char *t2 = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam0,1,2,3,4,5\n";
  hfc_test_write_file(p, t2, strlen(t2));
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_read(p, &out, &n), "bad.csv:2: expected 7");
  const char *t3 = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam0,1,2,3,4,5,6,7\n";
  hfc_test_write_file(p, t3, strlen(t3));
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_read(p, &out, &n), "bad.csv:2: expected 7");
  const char *t4 = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam0,1,2,3,nan,5,6\n";
  hfc_test_write_file(p, t4, strlen(t4));
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_read(p, &out, &n), "bad.csv:2: field 5");
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_read(hfc_test_path("none.csv"), &out, &n),
                        "none.csv");
  /* from memory: a NUL in the name (found by fuzz_calib_residuals) would have read as "" */
  const char t5[] = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\n\0cam,1,2,3,4,5,6\n";
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_parse(t5, sizeof t5 - 1, "mem.csv", &out, &n),
                        "mem.csv:2: camera name contains a NUL");
  const char t6[] = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\nc\ram,1,2,3,4,5,6\n";
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_parse(t6, sizeof t6 - 1, "mem.csv", &out, &n),
                        "mem.csv:2: camera name contains a NUL or CR");
  const char t7[] = "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam7,1,2,3.5,4,5,6\n";
  HFC_ASSERT_OK(hfc_calib_residuals_parse(t7, sizeof t7 - 1, "mem.csv", &out, &n));
  assert_int_equal(n, 1);
  assert_string_equal(out[0].camera, "cam7");
  HFC_ASSERT_NEAR(out[0].u_obs, 3.5, 1e-12);
  free(out);
  hfc_calib_residual r = make_res("a,b", 0, 0, 0, 0);
  HFC_ASSERT_FAILS_WITH(hfc_calib_residuals_write(p, &r, 1), "a,b");
}

/* A ring of 6 cameras (+Y up) in intri/extri.yml, read back as report cameras. */
static void write_ring(const char *dir) {
  hfc_camyaml_camera c[6];
  char names[6][8];
  memset(c, 0, sizeof c);
  for (int k = 0; k < 6; k++) {
    snprintf(names[k], sizeof names[k], "cam%02d", k);
    c[k].name = names[k];
    c[k].K.fx = c[k].K.fy = 400;
    c[k].K.cx = 255.5;
    c[k].K.cy = 255.5;
    c[k].width = c[k].height = 512;
    c[k].has_pose = 1;
    /* Centre at 3 (sin a, 0, cos a) + (0, 1.6, 0), looking at the y axis: camera z = -dir. */
    double a = 2 * M_PI * k / 6, C[3] = {3 * sin(a), 1.6, 3 * cos(a)};
    double z[3] = {-sin(a), 0, -cos(a)}, y[3] = {0, -1, 0}, x[3];
    x[0] = y[1] * z[2] - y[2] * z[1];
    x[1] = y[2] * z[0] - y[0] * z[2];
    x[2] = y[0] * z[1] - y[1] * z[0];
    for (int i = 0; i < 3; i++) {
      c[k].R[i] = x[i];
      c[k].R[3 + i] = y[i];
      c[k].R[6 + i] = z[i];
    }
    for (int r = 0; r < 3; r++)
      c[k].t[r] = -(c[k].R[3 * r] * C[0] + c[k].R[3 * r + 1] * C[1] + c[k].R[3 * r + 2] * C[2]);
  }
  hfc_camyaml_set s = {6, c};
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_OK(hfc_camyaml_write_dir(dir, &s));
}

static void test_render(void **state) {
  (void)state;
  const char *dir = hfc_test_path("ring");
  write_ring(dir);
  hfc_calib_report_camera *cams;
  size_t n_cams;
  HFC_ASSERT_OK(hfc_calib_report_load_cameras(dir, &cams, &n_cams));
  assert_int_equal(n_cams, 6);
  assert_string_equal(cams[2].name, "cam02");
  assert_int_equal(cams[2].has_pose, 1);
  HFC_ASSERT_NEAR(cams[0].center[2], 3.0, 1e-9);
  HFC_ASSERT_NEAR(cams[0].center[1], 1.6, 1e-9);
  HFC_ASSERT_NEAR(cams[0].axis[2], -1.0, 1e-9);
  /* Residuals: 6 cameras x 4 views x 20 corners, Gaussian-ish, one view of cam03 bad. */
  hfc_calib_residual *res = malloc(480 * sizeof *res);
  hfc_test_rng rng = {12345};
  size_t n = 0;
  for (int k = 0; k < 6; k++)
    for (int f = 0; f < 4; f++)
      for (int i = 0; i < 20; i++) {
        char nm[8];
        snprintf(nm, sizeof nm, "cam%02d", k);
        double s = (k == 3 && f == 2) ? 1.5 : 0.3;
        res[n++] = make_res(nm, f, i, s * (hfc_test_rng_uniform(&rng) - 0.5) * 2,
                            s * (hfc_test_rng_uniform(&rng) - 0.5) * 2);
      }
  hfc_image *img;
  HFC_ASSERT_OK(hfc_calib_report_render(cams, n_cams, res, n, &img));
  assert_int_equal(img->width, 1280);
  assert_int_equal(img->height, 960);
  assert_int_equal(img->channels, 3);
  /* Non-blank: many dark pixels (text, axes) and the palette's first two colours present. */
  size_t dark = 0, blue = 0, orange = 0;
  for (int y = 0; y < img->height; y++) {
    const uint8_t *row = hfc_image_row(img, y);
    for (int x = 0; x < img->width; x++) {
      const uint8_t *p = row + 3 * x;
      if (p[0] + p[1] + p[2] < 300) dark++;
      if (abs(p[0] - 31) < 8 && abs(p[1] - 119) < 8 && abs(p[2] - 180) < 8) blue++;
      if (abs(p[0] - 255) < 8 && abs(p[1] - 127) < 8 && abs(p[2] - 14) < 8) orange++;
    }
  }
  print_message("report: %zu dark, %zu blue, %zu orange pixels\n", dark, blue, orange);
  assert_true(dark > 5000);
  assert_true(blue > 500);
  assert_true(orange > 500);
  const char *png = hfc_test_path("report.png");
  HFC_ASSERT_OK(hfc_image_write(png, img, NULL));
  hfc_image *back;
  HFC_ASSERT_OK(hfc_image_read(png, &back));
  assert_int_equal(back->width, 1280);
  hfc_image_free(back);
  hfc_image_free(img);
  /* Intrinsics only (no poses, no residuals) still draws. */
  for (size_t i = 0; i < n_cams; i++) cams[i].has_pose = 0;
  HFC_ASSERT_OK(hfc_calib_report_render(cams, 1, NULL, 0, &img));
  assert_int_equal(img->height, 960);
  hfc_image_free(img);
  free(res);
  free(cams);
  HFC_ASSERT_FAILS_WITH(hfc_calib_report_load_cameras(hfc_test_path("empty"), &cams, &n_cams),
                        "empty");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_residuals_round_trip),
      cmocka_unit_test(test_residuals_bad),
      cmocka_unit_test(test_render),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
