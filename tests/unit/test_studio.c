/* Unit tests of io/hfc_studio: cameras from calib/ (COLMAP text and EasyMocap YAML), sorting,
 * static-rig checks, file naming, image size checks and projection. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_image_io.h"
#include "io/hfc_studio.h"

static void write_text(const char *dir, const char *name, const char *text) {
  char p[4096];
  snprintf(p, sizeof p, "%s/%s", dir, name);
  hfc_test_write_file(p, text, strlen(text));
}

/* Two cameras, two frames; cam01 listed first. images.txt is given so tests can break it. */
static const char *make_studio(const char *name, const char *images_txt) {
  static char dir[4096];
  snprintf(dir, sizeof dir, "%s", hfc_test_path(name));
  char calib[4096];
  snprintf(calib, sizeof calib, "%s/calib", dir);
  assert_int_equal(hfc_path_mkdirs(calib), 0);
  write_text(calib, "cameras.txt",
             "# Camera list\n1 PINHOLE 64 48 100 100 32 24\n2 PINHOLE 32 32 50 60 16 16\n");
  write_text(calib, "images.txt", images_txt);
  write_text(calib, "points3D.txt", "# none\n");
  return dir;
}

static const char *good_images =
    "1 1 0 0 0 0.1 0.2 3 2 cam01/000000.png\n\n"
    "2 1 0 0 0 0.1 0.2 3 2 cam01/000001.png\n\n"
    "3 0.7071067811865476 0 0.7071067811865476 0 0 0 4 1 cam00/000000.png\n\n"
    "4 0.7071067811865476 0 0.7071067811865476 0 0 0 4 1 cam00/000001.png\n\n";

static void test_open_colmap(void **state) {
  (void)state;
  const char *dir = make_studio("studio_ok", good_images);
  hfc_studio *s;
  HFC_ASSERT_OK(hfc_studio_open(dir, &s));
  assert_int_equal(s->n_cameras, 2);
  assert_string_equal(s->cameras[0].name, "cam00");
  assert_string_equal(s->cameras[1].name, "cam01");
  assert_int_equal(s->cameras[0].camera_id, 1);
  assert_int_equal(s->cameras[1].width, 32);
  HFC_ASSERT_NEAR(s->cameras[1].K.fy, 60.0, 0);
  assert_int_equal(hfc_studio_find(s, "cam01"), 1);
  assert_int_equal(hfc_studio_find(s, "cam07"), -1);
  /* cam00 is rotated 90 degrees about y: the world point (-1, 0, 0) lies 1 m ahead, plus t. */
  HFC_ASSERT_NEAR(s->cameras[0].center[2], 4.0 * 0.0 - 0.0, 1e-12);
  double uv[2];
  double X[3] = {-1.0, 0.0, 0.0};
  assert_int_equal(hfc_studio_project(s, 0, X, uv), 0);
  HFC_ASSERT_NEAR(uv[0], 32.0, 1e-9);
  HFC_ASSERT_NEAR(uv[1], 24.0, 1e-9);
  /* cam01: identity rotation, t = (0.1, 0.2, 3): the origin projects to c + f t_xy / t_z. */
  double O[3] = {0, 0, 0};
  assert_int_equal(hfc_studio_project(s, 1, O, uv), 0);
  HFC_ASSERT_NEAR(uv[0], 16.0 + 50.0 * 0.1 / 3.0, 1e-9);
  HFC_ASSERT_NEAR(uv[1], 16.0 + 60.0 * 0.2 / 3.0, 1e-9);
  char p[4096];
  HFC_ASSERT_OK(hfc_studio_path(s, "gt/masks", 1, 12, ".png", p, sizeof p));
  char want[4096];
  snprintf(want, sizeof want, "%s/gt/masks/cam01/000012.png", dir);
  assert_string_equal(p, want);

  /* Images: right size reads (mask binarised); wrong size names the file and both sizes. */
  hfc_image *img;
  HFC_ASSERT_OK(hfc_image_create(64, 48, 1, HFC_PIXEL_U8, &img));
  for (int y = 0; y < 48; y++) ((uint8_t *)hfc_image_row(img, y))[5] = (uint8_t)(100 + y);
  HFC_ASSERT_OK(hfc_studio_path(s, "masks", 0, 0, ".png", p, sizeof p));
  HFC_ASSERT_OK(hfc_path_mkdirs_for(p));
  HFC_ASSERT_OK(hfc_image_write(p, img, NULL));
  HFC_ASSERT_OK(hfc_studio_path(s, "masks", 1, 0, ".png", p, sizeof p));
  HFC_ASSERT_OK(hfc_path_mkdirs_for(p));
  HFC_ASSERT_OK(hfc_image_write(p, img, NULL));
  hfc_image_free(img);
  hfc_image *m;
  HFC_ASSERT_OK(hfc_studio_read_mask(s, "masks", 0, 0, &m));
  assert_int_equal(((uint8_t *)hfc_image_row(m, 27))[5], 0);   /* 127 */
  assert_int_equal(((uint8_t *)hfc_image_row(m, 28))[5], 255); /* 128 */
  hfc_image_free(m);
  HFC_ASSERT_FAILS_WITH(hfc_studio_read_mask(s, "masks", 1, 0, &m),
                        "cam01/000000.png: 64x48, but calib/ says 32x32 for cam01");
  HFC_ASSERT_FAILS_WITH(hfc_studio_read_rgb(s, "images", 0, 3, &m), "000003.png");
  hfc_studio_free(s);
}

static void test_open_errors(void **state) {
  (void)state;
  hfc_studio *s;
  const char *dir = make_studio("studio_moving",
                                "1 1 0 0 0 0.1 0.2 3 2 cam01/000000.png\n\n"
                                "2 1 0 0 0 0.1 0.25 3 2 cam01/000001.png\n\n");
  HFC_ASSERT_FAILS_WITH(hfc_studio_open(dir, &s),
                        "images cam01/000000.png and cam01/000001.png have different poses");
  dir = make_studio("studio_ids", "1 1 0 0 0 0 0 3 2 cam01/000000.png\n\n"
                                  "2 1 0 0 0 0 0 3 1 cam01/000001.png\n\n");
  HFC_ASSERT_FAILS_WITH(hfc_studio_open(dir, &s), "have camera_ids 2 and 1");
  dir = make_studio("studio_shared", "1 1 0 0 0 0 0 3 2 cam01/000000.png\n\n"
                                     "2 1 0 0 0 0 0 2 2 cam02/000000.png\n\n");
  HFC_ASSERT_FAILS_WITH(hfc_studio_open(dir, &s), "share camera_id 2");
  HFC_ASSERT_FAILS_WITH(hfc_studio_open(hfc_test_path("studio_none"), &s), "no calibration");
}

/* EasyMocap files: the same cameras, with OpenCV's principal point shifted by +0.5. */
static void test_open_yaml(void **state) {
  (void)state;
  const char *dir = make_studio("studio_yaml_src", good_images);
  hfc_studio *a;
  HFC_ASSERT_OK(hfc_studio_open(dir, &a));
  char ydir[4096], calib[4096];
  snprintf(ydir, sizeof ydir, "%s", hfc_test_path("studio_yaml"));
  snprintf(calib, sizeof calib, "%s/calib", ydir);
  HFC_ASSERT_OK(hfc_path_mkdirs(calib));
  hfc_camyaml_set set = {0, NULL};
  hfc_camyaml_camera cams[2];
  memset(cams, 0, sizeof cams);
  for (int i = 0; i < 2; i++) {
    const hfc_studio_camera *c = &a->cameras[i];
    cams[i].name = (char *)c->name;
    cams[i].K = c->K;
    cams[i].K.cx -= 0.5;
    cams[i].K.cy -= 0.5;
    cams[i].width = c->width;
    cams[i].height = c->height;
    cams[i].has_pose = 1;
    memcpy(cams[i].R, c->R, sizeof c->R);
    memcpy(cams[i].t, c->t, sizeof c->t);
  }
  set.n_cameras = 2;
  set.cameras = cams;
  HFC_ASSERT_OK(hfc_camyaml_write_dir(calib, &set));
  hfc_studio *b;
  HFC_ASSERT_OK(hfc_studio_open(ydir, &b));
  assert_int_equal(b->n_cameras, 2);
  for (int i = 0; i < 2; i++) {
    assert_string_equal(a->cameras[i].name, b->cameras[i].name);
    HFC_ASSERT_NEAR(a->cameras[i].K.cx, b->cameras[i].K.cx, 1e-12);
    HFC_ASSERT_NEAR(a->cameras[i].K.fy, b->cameras[i].K.fy, 1e-12);
    for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(a->cameras[i].R[k], b->cameras[i].R[k], 1e-12);
    for (int k = 0; k < 3; k++) HFC_ASSERT_NEAR(a->cameras[i].t[k], b->cameras[i].t[k], 1e-12);
  }
  hfc_studio_free(a);
  hfc_studio_free(b);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_open_colmap),
                                     cmocka_unit_test(test_open_errors),
                                     cmocka_unit_test(test_open_yaml)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
