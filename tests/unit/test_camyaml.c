/* Unit tests of io/hfc_camyaml (EasyMocap intri.yml/extri.yml) and shim/hfc_cvyaml_shim. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "io/hfc_cvyaml.h"
#include "shim/hfc_cvyaml_shim.h"

static double maxdiff(const double *a, const double *b, int n) {
  double m = 0;
  for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i] - b[i]));
  return m;
}

static hfc_camyaml_set *make_set(uint64_t seed, size_t n) {
  hfc_test_rng r = {seed};
  hfc_camyaml_set *s = calloc(1, sizeof *s);
  s->n_cameras = n;
  s->cameras = calloc(n, sizeof *s->cameras);
  for (size_t i = 0; i < n; i++) {
    hfc_camyaml_camera *c = &s->cameras[i];
    char name[16];
    snprintf(name, sizeof name, "%02zu", i + 1);
    c->name = strdup(name);
    c->K.fx = 500 + 1000 * hfc_test_rng_uniform(&r);
    c->K.fy = c->K.fx * (1 + 0.01 * hfc_test_rng_uniform(&r));
    c->K.cx = 300 + 100 * hfc_test_rng_uniform(&r);
    c->K.cy = 200 + 100 * hfc_test_rng_uniform(&r);
    for (int k = 0; k < 5; k++) c->K.dist[k] = 0.2 * (hfc_test_rng_uniform(&r) - 0.5);
    c->width = i % 2 ? 0 : 640;
    c->height = i % 2 ? 0 : 480;
    double rv[3];
    for (int k = 0; k < 3; k++) rv[k] = 3 * (hfc_test_rng_uniform(&r) - 0.5);
    hfc_rot_rodrigues_to_matrix(rv, c->R);
    for (int k = 0; k < 3; k++) c->t[k] = 4 * (hfc_test_rng_uniform(&r) - 0.5);
    c->has_pose = 1;
  }
  return s;
}

static void test_round_trip(void **state) {
  (void)state;
  hfc_camyaml_set *s = make_set(11, 5), *b;
  char *bi, *be;
  size_t ni, ne;
  HFC_ASSERT_OK(hfc_camyaml_serialize(s, &bi, &ni, &be, &ne));
  assert_non_null(strstr(bi, "%YAML:1.0\n---\nnames:\n   - \"01\"\n"));
  assert_non_null(strstr(bi, "K_01: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"));
  assert_non_null(strstr(bi, "dist_01: !!opencv-matrix\n   rows: 1\n   cols: 5\n"));
  assert_non_null(strstr(bi, "H_01: 480\nW_01: 640\n"));
  assert_null(strstr(bi, "H_02"));
  assert_non_null(strstr(be, "R_03: !!opencv-matrix\n   rows: 3\n   cols: 1\n"));
  assert_non_null(strstr(be, "Rot_03: !!opencv-matrix\n   rows: 3\n   cols: 3\n"));
  assert_non_null(strstr(be, "T_03: !!opencv-matrix\n   rows: 3\n   cols: 1\n"));
  HFC_ASSERT_OK(hfc_camyaml_parse(bi, ni, "intri.yml", be, ne, "extri.yml", &b));
  assert_int_equal(b->n_cameras, 5);
  double worst_r = 0;
  for (size_t i = 0; i < 5; i++) {
    const hfc_camyaml_camera *x = &s->cameras[i], *y = &b->cameras[i];
    assert_string_equal(x->name, y->name);
    assert_memory_equal(&x->K, &y->K, sizeof x->K); /* %.16e: bit-exact */
    assert_int_equal(x->width, y->width);
    assert_int_equal(x->height, y->height);
    assert_memory_equal(x->t, y->t, sizeof x->t);
    worst_r = fmax(worst_r, maxdiff(x->R, y->R, 9)); /* through the Rodrigues vector */
  }
  printf("yaml round trip: R differs by %.3g at most\n", worst_r);
  HFC_ASSERT_NEAR(worst_r, 0, 1e-15);
  hfc_camyaml_free(b);

  /* Through files. */
  const char *dir = hfc_test_path("yaml");
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_OK(hfc_camyaml_write_dir(dir, s));
  assert_int_equal(hfc_camyaml_detect(dir), 1);
  HFC_ASSERT_OK(hfc_camyaml_read_dir(dir, &b));
  assert_int_equal(b->n_cameras, 5);
  HFC_ASSERT_NEAR(maxdiff(s->cameras[4].R, b->cameras[4].R, 9), 0, 1e-15);
  hfc_camyaml_free(b);
  /* Intrinsics only. */
  char ip[4200];
  snprintf(ip, sizeof ip, "%s/intri.yml", dir);
  HFC_ASSERT_OK(hfc_camyaml_read(ip, NULL, &b));
  assert_int_equal(b->cameras[0].has_pose, 0);
  hfc_camyaml_free(b);
  free(bi);
  free(be);
  hfc_camyaml_free(s);
}

/* A file as EasyMocap's FileStorage wrapper writes it (names quoted, R_ 3x1, Rot_, T_). */
static const char *INTRI =
    "%YAML:1.0\n---\nnames:\n  - \"1\"\n  - cam_b\n"
    "K_1: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
    "  data: [1000., 0., 640., 0., 1001., 360., 0., 0., 1.]\n"
    "dist_1: !!opencv-matrix\n  rows: 1\n  cols: 5\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, "
    "0.]\n"
    "K_cam_b: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
    "  data: [800., 0., 320., 0., 800., 240., 0., 0., 1.]\n"
    "dist_cam_b: !!opencv-matrix\n  rows: 5\n  cols: 1\n  dt: d\n  data: [0., 0., 0., 0., 0.]\n"
    "H_cam_b: 480\nW_cam_b: 640\n";

/* R_1 = (0, 0, pi/2) and its matrix; cam_b has only Rot_ (180 degrees about x). */
static const char *EXTRI_FMT =
    "%%YAML:1.0\n---\n"
    "R_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [0., 0., 1.5707963267948966]\n"
    "Rot_1: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [%s]\n"
    "T_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [1., 2., 3.]\n"
    "Rot_cam_b: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [1., 0., 0., 0., -1., 0., "
    "0., 0., -1.]\n"
    "T_cam_b: !!opencv-matrix\n  rows: 1\n  cols: 3\n  dt: d\n  data: [0., 0., 5.]\n";

static int parse_pair(const char *intri, const char *extri, hfc_camyaml_set **out) {
  return hfc_camyaml_parse(intri, strlen(intri), "calib/intri.yml", extri,
                           extri ? strlen(extri) : 0, "calib/extri.yml", out);
}

static void test_easymocap_file(void **state) {
  (void)state;
  char extri[2048];
  snprintf(extri, sizeof extri, EXTRI_FMT, "0., -1., 0., 1., 0., 0., 0., 0., 1.");
  hfc_camyaml_set *s;
  HFC_ASSERT_OK(parse_pair(INTRI, extri, &s));
  assert_int_equal(s->n_cameras, 2);
  assert_string_equal(s->cameras[0].name, "1");
  HFC_ASSERT_NEAR(s->cameras[0].K.fy, 1001, 0);
  HFC_ASSERT_NEAR(s->cameras[0].K.dist[3], 0.002, 0);
  assert_int_equal(s->cameras[0].width, 0);
  assert_int_equal(s->cameras[1].width, 640);
  const double Rz[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  HFC_ASSERT_NEAR(maxdiff(s->cameras[0].R, Rz, 9), 0, 3e-16);
  const double Rx[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
  HFC_ASSERT_NEAR(maxdiff(s->cameras[1].R, Rx, 9), 0, 3e-16);
  HFC_ASSERT_NEAR(s->cameras[1].t[2], 5, 0);
  hfc_camyaml_free(s);

  /* R_ and Rot_ disagree: the transpose (a classic mix-up) is refused, naming the camera. */
  snprintf(extri, sizeof extri, EXTRI_FMT, "0., 1., 0., -1., 0., 0., 0., 0., 1.");
  HFC_ASSERT_FAILS_WITH(parse_pair(INTRI, extri, &s),
                        "calib/extri.yml: camera \"1\": R_1 (Rodrigues vector) and Rot_1 (matrix) "
                        "disagree by 2");
  assert_null(s);
  /* Off by more than 1e-6 in one element is refused; by less is accepted. */
  snprintf(extri, sizeof extri, EXTRI_FMT, "0., -1., 0., 1., 0., 0., 0., 0.000002, 1.");
  HFC_ASSERT_FAILS_WITH(parse_pair(INTRI, extri, &s), "disagree by 2e-06");
  snprintf(extri, sizeof extri, EXTRI_FMT, "0., -1., 0., 1., 0., 0., 0., 0.0000005, 1.");
  HFC_ASSERT_OK(parse_pair(INTRI, extri, &s));
  hfc_camyaml_free(s);
}

typedef struct bad_yaml {
  const char *intri_find, *intri_repl; /* edit of INTRI (NULL: none) */
  const char *extri;                   /* NULL: the good one */
  const char *needle;
} bad_yaml;

static char *replaced(const char *s, const char *find, const char *repl) {
  const char *at = strstr(s, find);
  assert_non_null(at);
  size_t n = strlen(s) - strlen(find) + strlen(repl) + 1;
  char *out = malloc(n);
  snprintf(out, n, "%.*s%s%s", (int)(at - s), s, repl, at + strlen(find));
  return out;
}

static void test_rejected(void **state) {
  (void)state;
  char good_extri[2048];
  snprintf(good_extri, sizeof good_extri, EXTRI_FMT, "0., -1., 0., 1., 0., 0., 0., 0., 1.");
  const bad_yaml cases[] = {
      {"dist_cam_b", "distort_cam_b", NULL, "calib/intri.yml: camera \"cam_b\": no key dist_cam_b"},
      {"K_1:", "KK_1:", NULL, "calib/intri.yml: camera \"1\": no key K_1"},
      {"names:", "cameras:", NULL, "calib/intri.yml: no key names"},
      {"  - cam_b\n", "  - cam_b\n  - \"1\"\n", NULL, "camera \"1\" is listed twice in names"},
      {"  - cam_b\n", "  - cam.b\n", NULL, "names[1] \"cam.b\" is not a valid camera name"},
      {"  - cam_b\n", "  - 2.5\n", NULL, "names: element 1 is not a string"},
      {"1000., 0., 640.", "1000., 3., 640.", NULL, "camera \"1\": K_1 has skew 3"},
      {"0., 0., 1.]\ndist_1", "0., 1., 1.]\ndist_1", NULL, "K_1 is not a camera matrix"},
      {"1000., 0., 640.", "-1000., 0., 640.", NULL, "K_1: focal length must be positive"},
      {"1000., 0., 640.", ".nan, 0., 640.", NULL,
       "calib/intri.yml: K_1: element 0 is not a finite number"},
      {"rows: 3\n  cols: 3\n  dt: d\n  data: [1000.",
       "rows: 3\n  cols: 3\n  dt: d\n  data: [1.,1000.", NULL,
       "K_1 is 3x3 but has 10 data elements"},
      {"cols: 5\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, 0.]",
       "cols: 3\n  dt: d\n  data: [-0.1, 0.01, 0.001]", NULL, "camera \"1\": dist_1 is 1x3"},
      {"cols: 5\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, 0.]",
       "cols: 8\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, 0., 0.5, 0., 0.]", NULL,
       "dist_1: coefficient 6 (past k3"},
      {"H_cam_b: 480\n", "", NULL, "camera \"cam_b\": W_cam_b without H_cam_b"},
      {"H_cam_b: 480\n", "H_cam_b: 480.5\n", NULL, "H_cam_b is not an integer"},
      {"K_1: !!opencv-matrix\n  rows: 3", "K_1: !!opencv-matrix\n rows: 3", NULL,
       "calib/intri.yml:8: unexpected indentation"},
      {"%YAML:1.0\n", "", NULL,
       "calib/intri.yml: not an OpenCV YAML file (it must start with %YAML:1.0)"},
      {"K_1: !!opencv-matrix", "K_1: [1, 2]\nX: !!opencv-matrix", NULL,
       "K_1 is not an opencv-matrix"},
      {NULL, NULL,
       "%YAML:1.0\n---\nT_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [1., 2., "
       "3.]\n",
       "calib/extri.yml: camera \"1\": neither R_1 nor Rot_1"},
      {NULL, NULL,
       "%YAML:1.0\n---\nR_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [1., 2., "
       "3.]\n",
       "calib/extri.yml: camera \"1\": no key T_1"},
      {NULL, NULL,
       "%YAML:1.0\n---\nRot_1: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [1., 0., "
       "0., 0., 2., 0., 0., 0., 1.]\n"
       "T_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [1., 2., 3.]\n",
       "camera \"1\": Rot_1 is not a rotation matrix"},
      {NULL, NULL,
       "%YAML:1.0\n---\nR_1: !!opencv-matrix\n  rows: 2\n  cols: 1\n  dt: d\n  data: [1., 2.]\n"
       "T_1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [1., 2., 3.]\n",
       "camera \"1\": R_1 is 2x1, not 3x1"},
      {NULL, NULL, "%YAML:1.0\n---\nR_1: [ 1, 2, 3 ]\n  bad: {\n",
       "calib/extri.yml:4: an indented line where a top-level key"},
      /* OpenCV 4.6 loops forever on these (found by fuzz_camyaml); our reader refuses them */
      {"---\n", "--- %YAML:1.0\n", NULL,
       "calib/intri.yml:2: text after a document marker ('---' or '...') is not supported"},
      {NULL, NULL, "%YAML:1.0\n--- %TAG:1\nT_1:\n  - 1\n",
       "calib/extri.yml:2: text after a document marker"},
      {"---\n", "---\n %YAML:1.0\n", NULL,
       "calib/intri.yml:3: an indented line where a top-level key"},
      {"---\n", "---L:0\ns:\n-\n", NULL, "calib/intri.yml:2: text after a document marker"},
      {NULL, NULL, "%YAML:1.\n s:0\n) --\ni",
       "calib/extri.yml:2: an indented line where a top-level key"},
      {NULL, NULL, "%YAML:1.0\ns: 0\n) --\ni",
       "calib/extri.yml:3: expected a top-level key ('name:') at the start of the line"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    char *intri = cases[i].intri_find ? replaced(INTRI, cases[i].intri_find, cases[i].intri_repl)
                                      : strdup(INTRI);
    hfc_camyaml_set *s = NULL;
    int rc = parse_pair(intri, cases[i].extri ? cases[i].extri : good_extri, &s);
    if (rc >= 0 || !strstr(hfc_error_message(), cases[i].needle) || s) {
      print_error("case %zu: rc %d, message \"%s\", want \"%s\"\n", i, rc, hfc_error_message(),
                  cases[i].needle);
      fail();
    }
    hfc_camyaml_free(s);
    free(intri);
  }
  /* Accepted dist shapes: 1x4 (k3 = 0), 5x1, 1x8 with zero extras. */
  const char *shapes[] = {"cols: 4\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002]",
                          "cols: 8\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, 0., 0., 0., 0.]"};
  for (int i = 0; i < 2; i++) {
    char *intri =
        replaced(INTRI, "cols: 5\n  dt: d\n  data: [-0.1, 0.01, 0.001, 0.002, 0.]", shapes[i]);
    hfc_camyaml_set *s;
    HFC_ASSERT_OK(parse_pair(intri, good_extri, &s));
    HFC_ASSERT_NEAR(s->cameras[0].K.dist[3], 0.002, 0);
    HFC_ASSERT_NEAR(s->cameras[0].K.dist[4], 0, 0);
    hfc_camyaml_free(s);
    free(intri);
  }
  /* A missing file names itself. */
  hfc_camyaml_set *s;
  HFC_ASSERT_FAILS_WITH(hfc_camyaml_read(hfc_test_path("nope/intri.yml"), NULL, &s),
                        "nope/intri.yml: no such file");
}

static void test_colmap_conversion(void **state) {
  (void)state;
  hfc_camyaml_set *s = make_set(23, 4), *back;
  s->cameras[1].width = 1280; /* make_set leaves odd cameras without a size */
  s->cameras[1].height = 720;
  s->cameras[3].K.dist[4] = 0; /* fits OPENCV */
  s->cameras[2].K.fy = s->cameras[2].K.fx;
  memset(s->cameras[2].K.dist, 0, sizeof s->cameras[2].K.dist); /* fits SIMPLE_PINHOLE */
  hfc_colmap_model *m;
  HFC_ASSERT_FAILS_WITH(hfc_camyaml_to_colmap(s, NULL, &m),
                        "camera \"04\": no image size (H_04, W_04)");
  hfc_camyaml_conv_opts o = hfc_camyaml_conv_opts_default();
  o.default_width = 1920;
  o.default_height = 1080;
  HFC_ASSERT_OK(hfc_camyaml_to_colmap(s, &o, &m));
  HFC_ASSERT_OK(hfc_colmap_model_check(m, "converted"));
  assert_int_equal(m->n_images, 4);
  assert_string_equal(m->images[0].name, "01.jpg");
  assert_int_equal(m->cameras[0].cam.model_id, HFC_CAMERA_FULL_OPENCV);
  assert_int_equal(m->cameras[2].cam.model_id, HFC_CAMERA_SIMPLE_PINHOLE);
  assert_int_equal(m->cameras[3].cam.model_id, HFC_CAMERA_OPENCV);
  assert_int_equal(m->cameras[3].cam.width, 1920);
  /* COLMAP's principal point is OpenCV's + 0.5. */
  HFC_ASSERT_NEAR(m->cameras[0].cam.params[2], s->cameras[0].K.cx + 0.5, 0);
  HFC_ASSERT_NEAR(m->cameras[2].cam.params[1], s->cameras[2].K.cx + 0.5, 0);
  /* The pose: qvec gives the same R. */
  double R[9];
  hfc_rot_quat_to_matrix(m->images[1].qvec, R);
  HFC_ASSERT_NEAR(maxdiff(R, s->cameras[1].R, 9), 0, 1e-15);

  /* And back: the same set (names by stem, sorted). */
  HFC_ASSERT_OK(hfc_camyaml_from_colmap(m, NULL, &back));
  assert_int_equal(back->n_cameras, 4);
  for (size_t i = 0; i < 4; i++) {
    assert_string_equal(back->cameras[i].name, s->cameras[i].name);
    HFC_ASSERT_NEAR(maxdiff(&back->cameras[i].K.fx, &s->cameras[i].K.fx, 9), 0, 0);
    HFC_ASSERT_NEAR(maxdiff(back->cameras[i].R, s->cameras[i].R, 9), 0, 1e-15);
    HFC_ASSERT_NEAR(maxdiff(back->cameras[i].t, s->cameras[i].t, 3), 0, 0);
  }
  hfc_camyaml_free(back);

  /* Without the shift, cx is copied. */
  o.no_pixel_shift = 1;
  hfc_colmap_model *m2;
  HFC_ASSERT_OK(hfc_camyaml_to_colmap(s, &o, &m2));
  HFC_ASSERT_NEAR(m2->cameras[0].cam.params[2], s->cameras[0].K.cx, 0);
  hfc_colmap_model_free(m2);
  /* A forced model that cannot hold k3 is refused. */
  o.colmap_model = HFC_CAMERA_OPENCV;
  HFC_ASSERT_FAILS_WITH(hfc_camyaml_to_colmap(s, &o, &m2),
                        "camera \"01\": camera model OPENCV cannot hold");

  /* Naming rules. */
  free(m->images[0].name);
  m->images[0].name = strdup("cam01/000000.jpg");
  free(m->images[1].name);
  m->images[1].name = strdup("cam02/000000.v2.png");
  hfc_camyaml_conv_opts on = hfc_camyaml_conv_opts_default();
  HFC_ASSERT_OK(hfc_camyaml_from_colmap(m, &on, &back));
  assert_string_equal(back->cameras[0].name, "03");
  assert_string_equal(back->cameras[2].name, "cam01_000000");
  assert_string_equal(back->cameras[3].name, "cam02_000000_v2");
  hfc_camyaml_free(back);
  on.naming = HFC_CAMYAML_NAME_ID;
  HFC_ASSERT_OK(hfc_camyaml_from_colmap(m, &on, &back));
  assert_string_equal(back->cameras[0].name, "1");
  hfc_camyaml_free(back);
  on.naming = HFC_CAMYAML_NAME_FOLDER;
  HFC_ASSERT_FAILS_WITH(hfc_camyaml_from_colmap(m, &on, &back), "image 03.jpg: no folder");
  free(m->images[2].name);
  m->images[2].name = strdup("cam01/000001.jpg");
  free(m->images[3].name);
  m->images[3].name = strdup("cam04/000001.jpg");
  HFC_ASSERT_FAILS_WITH(hfc_camyaml_from_colmap(m, &on, &back),
                        "two images map to the camera name \"cam01\"");
  hfc_colmap_model_free(m);
  hfc_camyaml_free(s);
}

/* OpenCV's reference calibration (opencv_chessboard_calib/left_intrinsics.yml) read through the
 * shim: its 13 views become an EasyMocap set and a COLMAP model, and survive both formats. */
static void test_real_opencv_calibration(void **state) {
  (void)state;
  const char *path = hfc_test_data_path("opencv_chessboard_calib/left_intrinsics.yml");
  size_t n;
  uint8_t *text = hfc_test_read_file(path, &n);
  if (!text) skip();
  hfc_cvyaml *y;
  HFC_ASSERT_OK(hfc_cvyaml_parse((const char *)text, n, path, &y));
  double K[9], D[5], E[13 * 6];
  int r, c;
  HFC_ASSERT_OK(hfc_cvyaml_get_matrix(y, "camera_matrix", 9, K, &r, &c));
  assert_int_equal(r * 10 + c, 33);
  HFC_ASSERT_OK(hfc_cvyaml_get_matrix(y, "distortion_coefficients", 5, D, &r, &c));
  assert_int_equal(r * 10 + c, 51);
  HFC_ASSERT_OK(hfc_cvyaml_get_matrix(y, "extrinsic_parameters", 13 * 6, E, &r, &c));
  assert_int_equal(r * 100 + c, 1306);
  int64_t w, h;
  HFC_ASSERT_OK(hfc_cvyaml_get_int(y, "image_width", &w));
  HFC_ASSERT_OK(hfc_cvyaml_get_int(y, "image_height", &h));
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_matrix(y, "camera_matrix", 8, K, &r, &c), "at most 8");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_int(y, "square_size", &w), "square_size is not an integer");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_matrix(y, "nokey", 9, K, &r, &c),
                        "left_intrinsics.yml: no key nokey");
  hfc_cvyaml_free(y);
  free(text);
  /* The published values (README of the data folder). */
  HFC_ASSERT_NEAR(K[0], 535.91573396, 1e-8);
  HFC_ASSERT_NEAR(K[2], 342.28315473, 1e-8);
  HFC_ASSERT_NEAR(K[5], 235.57082910, 1e-8);
  HFC_ASSERT_NEAR(D[4], 0.238391531, 1e-9);

  hfc_camyaml_set *s = calloc(1, sizeof *s);
  s->n_cameras = 13;
  s->cameras = calloc(13, sizeof *s->cameras);
  for (int i = 0; i < 13; i++) {
    hfc_camyaml_camera *cm = &s->cameras[i];
    char name[16];
    snprintf(name, sizeof name, "left%02d", i + 1);
    cm->name = strdup(name);
    cm->K = (hfc_intrinsics){K[0], K[4], K[2], K[5], {D[0], D[1], D[2], D[3], D[4]}};
    cm->width = 640;
    cm->height = 480;
    hfc_rot_rodrigues_to_matrix(E + 6 * i, cm->R);
    memcpy(cm->t, E + 6 * i + 3, sizeof cm->t);
    cm->has_pose = 1;
  }
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_camyaml_to_colmap(s, NULL, &m));
  assert_int_equal(m->cameras[0].cam.model_id, HFC_CAMERA_FULL_OPENCV); /* k3 != 0 */
  const char *dir = hfc_test_path("real_colmap");
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_OK(hfc_colmap_write(dir, m, HFC_COLMAP_BINARY));
  hfc_colmap_model *m2;
  HFC_ASSERT_OK(hfc_colmap_read(dir, &m2));
  hfc_camyaml_set *s2;
  HFC_ASSERT_OK(hfc_camyaml_from_colmap(m2, NULL, &s2));
  double worst = 0;
  for (int i = 0; i < 13; i++) {
    assert_string_equal(s2->cameras[i].name, s->cameras[i].name);
    HFC_ASSERT_NEAR(maxdiff(&s2->cameras[i].K.fx, &s->cameras[i].K.fx, 9), 0, 0);
    worst = fmax(worst, maxdiff(s2->cameras[i].R, s->cameras[i].R, 9));
    /* The chessboard origin projects to the same pixel in both conventions, 0.5 px apart. */
    double X0[3] = {0, 0, 0}, uv_cv[2], uv_colmap[2], Rq[9];
    hfc_intrinsics Kc;
    HFC_ASSERT_OK(hfc_camera_get_intrinsics(&m2->cameras[i].cam, "c", &Kc));
    hfc_rot_quat_to_matrix(m2->images[i].qvec, Rq);
    assert_int_equal(hfc_camera_project_world(&s->cameras[i].K, s->cameras[i].R, s->cameras[i].t,
                                              X0, uv_cv, NULL, NULL, NULL, NULL),
                     0);
    assert_int_equal(hfc_camera_project_world(&Kc, Rq, m2->images[i].tvec, X0, uv_colmap, NULL,
                                              NULL, NULL, NULL),
                     0);
    HFC_ASSERT_NEAR(uv_colmap[0] - uv_cv[0], 0.5, 1e-9);
    HFC_ASSERT_NEAR(uv_colmap[1] - uv_cv[1], 0.5, 1e-9);
    assert_true(uv_cv[0] > 0 && uv_cv[0] < 640 && uv_cv[1] > 0 && uv_cv[1] < 480);
  }
  HFC_ASSERT_NEAR(worst, 0, 1e-15);
  hfc_camyaml_free(s2);
  hfc_colmap_model_free(m2);
  hfc_colmap_model_free(m);
  hfc_camyaml_free(s);
}

static void test_shim_writer(void **state) {
  (void)state;
  hfc_cvyaml_writer *w;
  HFC_ASSERT_OK(hfc_cvyaml_writer_create("out.yml", &w));
  const double v[2] = {0.1, 1.0 / 3};
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_write_matrix(w, "bad key", 1, 2, v),
                        "out.yml: \"bad key\" cannot be a YAML key");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_write_int(w, "big", (int64_t)1 << 40), "does not fit");
  HFC_ASSERT_OK(hfc_cvyaml_write_matrix(w, "m", 1, 2, v));
  const char *items[] = {"a", "007", "[x]"};
  HFC_ASSERT_OK(hfc_cvyaml_write_strings(w, "s", items, 3));
  char *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_cvyaml_writer_finish(w, &buf, &n));
  hfc_cvyaml *y;
  HFC_ASSERT_OK(hfc_cvyaml_parse(buf, n, "out.yml", &y));
  double got[2];
  int r, c;
  HFC_ASSERT_OK(hfc_cvyaml_get_matrix(y, "m", 2, got, &r, &c));
  assert_memory_equal(got, v, sizeof v);
  char **s;
  size_t ns;
  HFC_ASSERT_OK(hfc_cvyaml_get_strings(y, "s", &s, &ns));
  assert_int_equal(ns, 3);
  assert_string_equal(s[1], "007");
  assert_string_equal(s[2], "[x]");
  hfc_cvyaml_free_strings(s, ns);
  hfc_cvyaml_free(y);
  free(buf);
  const char nul[] = "%YAML:1.0\nK: 1\0\n";
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_parse(nul, sizeof nul - 1, "n.yml", &y), "n.yml: NUL byte");
  const char seq[] = "%YAML:1.0\n- 1\n- 2\n";
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_parse(seq, sizeof seq - 1, "q.yml", &y), "q.yml:");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_round_trip),
      cmocka_unit_test(test_easymocap_file),
      cmocka_unit_test(test_rejected),
      cmocka_unit_test(test_colmap_conversion),
      cmocka_unit_test(test_real_opencv_calibration),
      cmocka_unit_test(test_shim_writer),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
