/* Unit tests of io/hfc_colmap: text and binary round trips, locale independence, corrupt and
 * truncated files. */
#include "hfc_test.h"

#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_colmap.h"

/* A double with all 17 significant digits in use. */
static double rnd(hfc_test_rng *r, double lo, double hi) {
  return lo + (hi - lo) * hfc_test_rng_uniform(r);
}

/* 6 cameras (one per model), 7 images with 2D points, 40 points3D with consistent tracks. */
static hfc_colmap_model *make_model(uint64_t seed) {
  hfc_test_rng r = {seed};
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_colmap_model_create(&m));
  static const int models[] = {0, 1, 2, 3, 4, 6};
  m->n_cameras = 6;
  m->cameras = calloc(6, sizeof *m->cameras);
  for (int i = 0; i < 6; i++) {
    hfc_colmap_camera *c = &m->cameras[i];
    c->camera_id = (uint32_t)(10 + 3 * i);
    c->cam.model_id = models[i];
    c->cam.width = 640 + 2 * i;
    c->cam.height = 480 + i;
    int np = hfc_camera_model_n_params(models[i]);
    for (int k = 0; k < np; k++) c->cam.params[k] = k < 4 ? rnd(&r, 300, 900) : rnd(&r, -0.1, 0.1);
    if (models[i] == 6) c->cam.params[9] = c->cam.params[10] = c->cam.params[11] = 0;
  }
  m->n_images = 7;
  m->images = calloc(7, sizeof *m->images);
  for (int i = 0; i < 7; i++) {
    hfc_colmap_image *g = &m->images[i];
    g->image_id = (uint32_t)(100 + 7 * i);
    double q[4] = {rnd(&r, -1, 1), rnd(&r, -1, 1), rnd(&r, -1, 1), rnd(&r, -1, 1)};
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int k = 0; k < 4; k++) g->qvec[k] = q[k] / n;
    for (int k = 0; k < 3; k++) g->tvec[k] = rnd(&r, -5, 5);
    g->camera_id = m->cameras[i % 6].camera_id;
    char name[64];
    snprintf(name, sizeof name, "cam%02d/frame_%06d.jpg", i, 17 * i);
    g->name = strdup(name);
    g->n_points2d = 25;
    g->points2d = calloc(25, sizeof *g->points2d);
    for (int k = 0; k < 25; k++)
      g->points2d[k] = (hfc_colmap_point2d){rnd(&r, 0, 640), rnd(&r, 0, 480), -1};
  }
  m->n_points3d = 40;
  m->points3d = calloc(40, sizeof *m->points3d);
  int next_free[7] = {0};
  for (int j = 0; j < 40; j++) {
    hfc_colmap_point3d *p = &m->points3d[j];
    p->point3d_id = 5000 + 11 * j;
    for (int k = 0; k < 3; k++) p->xyz[k] = rnd(&r, -10, 10);
    for (int k = 0; k < 3; k++) p->rgb[k] = (uint8_t)(hfc_test_rng_next(&r) & 255);
    p->error = rnd(&r, 0, 2);
    p->track_length = 2 + (size_t)(j % 3);
    p->track = calloc(p->track_length, sizeof *p->track);
    for (size_t k = 0; k < p->track_length; k++) {
      int gi = (j + 2 * (int)k) % 7;
      hfc_colmap_image *g = &m->images[gi];
      int idx = next_free[gi]++;
      assert_true(idx < 25);
      g->points2d[idx].point3d_id = p->point3d_id;
      p->track[k] = (hfc_colmap_track_elem){g->image_id, (uint32_t)idx};
    }
  }
  HFC_ASSERT_OK(hfc_colmap_model_check(m, "made"));
  return m;
}

/* Bit-exact equality, element by element in file order. */
static void assert_models_equal(const hfc_colmap_model *a, const hfc_colmap_model *b) {
  assert_int_equal(a->n_cameras, b->n_cameras);
  for (size_t i = 0; i < a->n_cameras; i++) {
    assert_int_equal(a->cameras[i].camera_id, b->cameras[i].camera_id);
    assert_memory_equal(&a->cameras[i].cam, &b->cameras[i].cam, sizeof(hfc_camera));
  }
  assert_int_equal(a->n_images, b->n_images);
  for (size_t i = 0; i < a->n_images; i++) {
    const hfc_colmap_image *x = &a->images[i], *y = &b->images[i];
    assert_int_equal(x->image_id, y->image_id);
    assert_int_equal(x->camera_id, y->camera_id);
    assert_memory_equal(x->qvec, y->qvec, sizeof x->qvec);
    assert_memory_equal(x->tvec, y->tvec, sizeof x->tvec);
    assert_string_equal(x->name, y->name);
    assert_int_equal(x->n_points2d, y->n_points2d);
    assert_memory_equal(x->points2d, y->points2d, x->n_points2d * sizeof *x->points2d);
  }
  assert_int_equal(a->n_points3d, b->n_points3d);
  for (size_t i = 0; i < a->n_points3d; i++) {
    const hfc_colmap_point3d *x = &a->points3d[i], *y = &b->points3d[i];
    assert_int_equal(x->point3d_id, y->point3d_id);
    assert_memory_equal(x->xyz, y->xyz, sizeof x->xyz);
    assert_memory_equal(x->rgb, y->rgb, 3);
    assert_memory_equal(&x->error, &y->error, sizeof x->error);
    assert_int_equal(x->track_length, y->track_length);
    assert_memory_equal(x->track, y->track, x->track_length * sizeof *x->track);
  }
}

/* Serialises all three files of m with type and parses them back. */
static hfc_colmap_model *reparse(const hfc_colmap_model *m, hfc_colmap_type type, char *out[3],
                                 size_t nout[3]) {
  hfc_colmap_model *b;
  HFC_ASSERT_OK(hfc_colmap_model_create(&b));
  for (int f = 0; f < 3; f++) {
    char *buf;
    size_t n;
    HFC_ASSERT_OK(hfc_colmap_serialize(m, (hfc_colmap_file)f, type, &buf, &n));
    HFC_ASSERT_OK(hfc_colmap_parse(b, (hfc_colmap_file)f, type, buf, n, "mem"));
    if (out) {
      out[f] = buf;
      nout[f] = n;
    } else {
      free(buf);
    }
  }
  return b;
}

static void test_text_round_trip(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(42);
  char *t1[3], *t2[3];
  size_t n1[3], n2[3];
  hfc_colmap_model *b = reparse(m, HFC_COLMAP_TEXT, t1, n1);
  assert_models_equal(m, b);
  /* Writing what was read gives the same bytes. */
  hfc_colmap_model *c = reparse(b, HFC_COLMAP_TEXT, t2, n2);
  for (int f = 0; f < 3; f++) {
    assert_int_equal(n1[f], n2[f]);
    assert_memory_equal(t1[f], t2[f], n1[f]);
  }
  assert_non_null(strstr(t1[0],
                         "# Camera list with one line of data per camera:\n"
                         "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                         "# Number of cameras: 6\n10 SIMPLE_PINHOLE 640 480 "));
  assert_non_null(strstr(t1[1], "# Number of images: 7, mean observations per image: "));
  assert_non_null(strstr(t1[2], "# Number of points: 40, mean track length: 2.97"));
  for (int f = 0; f < 3; f++) {
    free(t1[f]);
    free(t2[f]);
  }

  /* Through files, with detection. */
  const char *dir = hfc_test_path("txt_model");
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_OK(hfc_colmap_write(dir, m, HFC_COLMAP_TEXT));
  assert_int_equal(hfc_colmap_detect(dir), HFC_COLMAP_TEXT);
  hfc_colmap_model *d;
  HFC_ASSERT_OK(hfc_colmap_read(dir, &d));
  assert_models_equal(m, d);
  assert_int_equal(hfc_colmap_find_image(d, 107), 1);
  assert_int_equal(hfc_colmap_find_camera(d, 13), 1);
  assert_int_equal(hfc_colmap_find_camera(d, 14), -1);
  hfc_colmap_model_free(d);

  /* Hand-written input as COLMAP accepts it: CRLF, tabs, comments, blank lines, a last image
   * without its 2D line. */
  const char *cams = "# c\r\n\r\n1\tPINHOLE 640 480 500 500.5 320 240\r\n";
  const char *imgs = "# i\n1 1 0 0 0 0 0 0 1 a.jpg\n\n2 0.5 0.5 0.5 0.5 1 2 3 1 b.jpg";
  hfc_colmap_model *h;
  HFC_ASSERT_OK(hfc_colmap_model_create(&h));
  HFC_ASSERT_OK(hfc_colmap_parse(h, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, cams, strlen(cams), "c"));
  HFC_ASSERT_OK(hfc_colmap_parse(h, HFC_COLMAP_IMAGES, HFC_COLMAP_TEXT, imgs, strlen(imgs), "i"));
  HFC_ASSERT_OK(hfc_colmap_parse(h, HFC_COLMAP_POINTS3D, HFC_COLMAP_TEXT, "", 0, "p"));
  assert_int_equal(h->n_images, 2);
  HFC_ASSERT_NEAR(h->cameras[0].cam.params[1], 500.5, 0);
  HFC_ASSERT_NEAR(h->images[1].tvec[2], 3, 0);
  assert_int_equal(h->images[1].n_points2d, 0);
  hfc_colmap_model_free(h);

  hfc_colmap_model_free(b);
  hfc_colmap_model_free(c);
  hfc_colmap_model_free(m);
}

static void test_binary_round_trip(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(7);
  hfc_colmap_model *b = reparse(m, HFC_COLMAP_BINARY, NULL, NULL);
  assert_models_equal(m, b);
  const char *dir = hfc_test_path("bin_model");
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_OK(hfc_colmap_write(dir, m, HFC_COLMAP_BINARY));
  assert_int_equal(hfc_colmap_detect(dir), HFC_COLMAP_BINARY);
  hfc_colmap_model *d;
  HFC_ASSERT_OK(hfc_colmap_read(dir, &d));
  assert_models_equal(m, d);
  /* Binary is preferred when both exist, as COLMAP does. */
  HFC_ASSERT_OK(hfc_colmap_write(dir, m, HFC_COLMAP_TEXT));
  assert_int_equal(hfc_colmap_detect(dir), HFC_COLMAP_BINARY);
  /* The exact layout of a tiny cameras.bin: count, id, model, width, height, params. */
  hfc_colmap_model *t;
  HFC_ASSERT_OK(hfc_colmap_model_create(&t));
  t->n_cameras = 1;
  t->cameras = calloc(1, sizeof *t->cameras);
  t->cameras[0] = (hfc_colmap_camera){7, {0, 2, 3, {1.0, 0.5, 0.5}}};
  char *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_colmap_serialize(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, &buf, &n));
  static const unsigned char want[] = {1, 0, 0, 0, 0,    0,    0, 0, 7, 0, 0,    0,    0,    0,
                                       0, 0, 2, 0, 0,    0,    0, 0, 0, 0, 3,    0,    0,    0,
                                       0, 0, 0, 0, 0,    0,    0, 0, 0, 0, 0xf0, 0x3f, 0,    0,
                                       0, 0, 0, 0, 0xe0, 0x3f, 0, 0, 0, 0, 0,    0,    0xe0, 0x3f};
  assert_int_equal(n, sizeof want);
  assert_memory_equal(buf, want, n);
  free(buf);
  hfc_colmap_model_free(t);
  hfc_colmap_model_free(d);
  hfc_colmap_model_free(b);
  hfc_colmap_model_free(m);
}

/* Makes a comma-decimal locale current for LC_NUMERIC, building one with localedef when the
 * system has none. Returns 0 when none could be made (the caller then skips). */
static int use_comma_locale(void) {
  static const char *const names[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "nl_NL.UTF-8"};
  for (int i = 0; i < 4; i++)
    if (setlocale(LC_NUMERIC, names[i])) return 1;
  const char *dir = hfc_test_path("locales");
  hfc_path_mkdirs(dir);
  char cmd[8400];
  snprintf(cmd, sizeof cmd, "localedef -i de_DE -f UTF-8 '%s/de_DE.UTF-8' >/dev/null 2>&1", dir);
  if (system(cmd) != 0) return 0;
  setenv("LOCPATH", dir, 1);
  return setlocale(LC_NUMERIC, "de_DE.UTF-8") != NULL;
}

static void test_locale_independent(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(99);
  if (!use_comma_locale()) {
    hfc_colmap_model_free(m);
    skip();
  }
  char probe[32];
  snprintf(probe, sizeof probe, "%.1f", 1.5);
  assert_string_equal(probe, "1,5"); /* the locale is in effect */
  char *t[3];
  size_t n[3];
  hfc_colmap_model *b = reparse(m, HFC_COLMAP_TEXT, t, n);
  assert_models_equal(m, b);
  assert_null(strchr(t[0] + 100, ',')); /* past the header, no decimal comma anywhere */
  assert_non_null(strstr(t[1], " 0."));
  setlocale(LC_NUMERIC, "C");
  for (int f = 0; f < 3; f++) free(t[f]);
  hfc_colmap_model_free(b);
  hfc_colmap_model_free(m);
}

/* ---- corrupt text ---- */

static const char *CAMS_OK =
    "1 PINHOLE 640 480 500 500 320 240\n2 SIMPLE_RADIAL 64 48 50 32 24 0.1\n";
static const char *IMGS_OK =
    "1 1 0 0 0 0 0 0 1 a.jpg\n10 20 5 30 40 -1\n2 1 0 0 0 0 0 1 2 b.jpg\n11 21 5\n";
static const char *PTS_OK = "5 1 2 3 255 0 0 0.5 1 0 2 0\n";

/* Parses the three texts in order; returns the first failure. */
static int parse3(const char *cams, const char *imgs, const char *pts) {
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_colmap_model_create(&m));
  int rc = hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, cams, strlen(cams),
                            "sparse/cameras.txt");
  if (rc >= 0)
    rc = hfc_colmap_parse(m, HFC_COLMAP_IMAGES, HFC_COLMAP_TEXT, imgs, strlen(imgs),
                          "sparse/images.txt");
  if (rc >= 0)
    rc = hfc_colmap_parse(m, HFC_COLMAP_POINTS3D, HFC_COLMAP_TEXT, pts, strlen(pts),
                          "sparse/points3D.txt");
  hfc_colmap_model_free(m);
  return rc;
}

typedef struct bad_case {
  const char *cams, *imgs, *pts;
  const char *needle;
} bad_case;

static void test_corrupt_text(void **state) {
  (void)state;
  HFC_ASSERT_OK(parse3(CAMS_OK, IMGS_OK, PTS_OK));
  const bad_case cases[] = {
      /* cameras.txt */
      {"# h\n\n1 PINHOLE 640 480 500 500 320\n", "", "",
       "sparse/cameras.txt:3: PINHOLE needs 4 parameters, got 3"},
      {"1 PINHOLE 640 480 500 500 320 240 7\n", "", "",
       "cameras.txt:1: PINHOLE needs 4 parameters, got 5"},
      {"1 FOO 640 480 1 2 3\n", "", "", "cameras.txt:1: unknown camera model \"FOO\""},
      {"1 OPENCV_FISHEYE 640 480 1 2 3 4 5 6 7 8\n", "", "",
       "cameras.txt:1: camera model OPENCV_FISHEYE is not supported"},
      {"1 PINHOLE 640 480 500 nan 320 240\n", "", "",
       "cameras.txt:1: PARAMS[1]: \"nan\" is not a finite"},
      {"1 PINHOLE 640 480 500 1e999 320 240\n", "", "", "PARAMS[1]: \"1e999\" is not a finite"},
      {"1 PINHOLE 640 480 500 5o0 320 240\n", "", "",
       "cameras.txt:1: PARAMS[1]: \"5o0\" is not a number"},
      {"1 PINHOLE 640 480 500 5,5 320 240\n", "", "", "\"5,5\" is not a number"},
      {"1 PINHOLE -640 480 500 500 320 240\n", "", "",
       "cameras.txt:1: WIDTH: \"-640\" is out of range"},
      {"1 PINHOLE 0 480 500 500 320 240\n", "", "",
       "cameras.txt:1: image size 0x480 is not positive"},
      {"1 PINHOLE 640 4294967296 500 500 320 240\n", "", "",
       "HEIGHT: \"4294967296\" is out of range"},
      {"x PINHOLE 640 480 500 500 320 240\n", "", "", "CAMERA_ID: \"x\" is not an integer"},
      {"4294967296 PINHOLE 640 480 500 500 320 240\n", "", "",
       "CAMERA_ID: \"4294967296\" is out of range"},
      {"1 PINHOLE 640 480 -500 500 320 240\n", "", "",
       "cameras.txt:1: focal length must be positive"},
      {"1 PINHOLE\n", "", "", "cameras.txt:1: missing WIDTH"},
      {"1 PINHOLE 640 480 500 500 320 240\n\n1 PINHOLE 640 480 500 500 320 240\n", "", "",
       "cameras.txt:3: duplicate camera_id 1 (first at line 1)"},
      {"1 FULL_OPENCV 640 480 1 1 1 1 0 0 0 0 0 0 0\n", "", "",
       "FULL_OPENCV needs 12 parameters, got 11"},
      /* images.txt */
      {CAMS_OK, "1 1 0 0 0 0 0 0 3 a.jpg\n\n", "",
       "images.txt:1: image_id 1 refers to camera_id 3, which does not exist"},
      {CAMS_OK, "1 nan 0 0 0 0 0 0 1 a.jpg\n\n", "", "images.txt:1: QW: \"nan\" is not a finite"},
      {CAMS_OK, "1 1 0 0 0 0 inf 0 1 a.jpg\n\n", "", "images.txt:1: TY: \"inf\" is not a finite"},
      {CAMS_OK, "1 0 0 0 0 0 0 0 1 a.jpg\n\n", "",
       "images.txt:1: image_id 1: quaternion has zero norm"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1\n\n", "", "images.txt:1: missing NAME"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 my image.jpg\n\n", "",
       "images.txt:1: unexpected \"image.jpg\" after NAME"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n1 2\n", "",
       "images.txt:2: POINTS2D: 2 values are not (X, Y, POINT3D_ID) triples"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n2 1 0 0 0 0 0 0 1 b.jpg\n", "",
       "images.txt:2: POINTS2D: 10 values"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n1 2 3.5\n", "",
       "images.txt:2: POINT3D_ID: \"3.5\" is not an integer"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n1 2 -2\n", "",
       "images.txt:1: image_id 1: point2D 0 has point3D_id -2"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n\n1 1 0 0 0 0 0 0 1 b.jpg\n\n", "",
       "images.txt:3: duplicate image_id 1 (first at line 1)"},
      {CAMS_OK, "1 1 0 0 0 0 0 0 1 a.jpg\n\n2 1 0 0 0 0 0 0 1 a.jpg\n\n", "",
       "images.txt:3: duplicate image name a.jpg (first at line 1)"},
      /* points3D.txt */
      {CAMS_OK, IMGS_OK, "5 1 2 3 256 0 0 0.5 1 0 2 0\n",
       "points3D.txt:1: R: \"256\" is out of range"},
      {CAMS_OK, IMGS_OK, "5 1 2 nan 255 0 0 0.5 1 0 2 0\n",
       "points3D.txt:1: Z: \"nan\" is not a finite"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0 2\n",
       "points3D.txt:1: TRACK: 3 values are not (IMAGE_ID, POINT2D_IDX) pairs"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0 3 0\n",
       "points3D.txt:1: point3D_id 5: track refers to image_id 3, which does not exist"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0 2 1\n",
       "points3D.txt:1: point3D_id 5: track refers to point2D 1 of image_id 2, which has 1 2D "
       "points"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0 2 0 1 0\n",
       "point3D_id 5: track lists (1, 0) twice"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0\n",
       "points3D.txt:1: point3D_id 5: track lacks (2, 0), whose 2D point refers to it"},
      {CAMS_OK, IMGS_OK, "",
       "sparse/points3D.txt: no point3D_id 5, which point2D 0 of image_id 1 refers to"},
      {CAMS_OK, IMGS_OK, "6 1 2 3 255 0 0 0.5 1 0 2 0\n",
       "point3D_id 6: track lists (1, 0), but that 2D point refers to point3D_id 5"},
      {CAMS_OK, IMGS_OK, "5 1 2 3 255 0 0 0.5 1 0 2 0\n5 1 2 3 255 0 0 0.5\n",
       "points3D.txt:2: duplicate point3D_id 5 (first at line 1)"},
      {CAMS_OK, IMGS_OK, "-5 1 2 3 255 0 0 0.5\n",
       "points3D.txt:1: POINT3D_ID: \"-5\" is out of range"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    int rc = parse3(cases[i].cams, cases[i].imgs, cases[i].pts);
    if (rc >= 0 || !strstr(hfc_error_message(), cases[i].needle)) {
      print_error("case %zu: rc %d, message \"%s\", want \"%s\"\n", i, rc, hfc_error_message(),
                  cases[i].needle);
      fail();
    }
  }

  /* A NUL byte, and a line over the limit. */
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_colmap_model_create(&m));
  const char nul[] = "1 PINHOLE 640 480 500 500 320 240\n2 PIN\0HOLE 1 1 1 1 1 1\n";
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, nul, sizeof nul - 1, "c.txt"),
      "c.txt:2: NUL byte in a text file");
  assert_int_equal(m->n_cameras, 0); /* a failed parse leaves nothing behind */
  size_t big = HFC_COLMAP_MAX_LINE + 10;
  char *huge = malloc(big);
  memset(huge, ' ', big);
  memcpy(huge, "# x\n1", 5);
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, huge, big, "c.txt"),
      "c.txt:2: line longer than 16777216 bytes");
  free(huge);
  /* Order and double parsing are refused. */
  HFC_ASSERT_OK(
      hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, CAMS_OK, strlen(CAMS_OK), "c"));
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, CAMS_OK, strlen(CAMS_OK), "c"),
      "already holds cameras");
  hfc_colmap_model_free(m);
}

/* ---- truncated and hostile binary ---- */

static void test_truncated_binary(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(3);
  char *buf[3];
  size_t n[3];
  hfc_colmap_model *ok = reparse(m, HFC_COLMAP_BINARY, buf, n);
  hfc_colmap_model_free(ok);
  static const char *const labels[3] = {"m/cameras.bin", "m/images.bin", "m/points3D.bin"};
  size_t tried = 0;
  for (int f = 0; f < 3; f++) {
    /* Every cut of cameras.bin; every 7th of the bigger two (all record boundaries are hit
     * by the trailing-bytes and header checks either way). */
    size_t step = f == 0 ? 1 : 7;
    for (size_t cut = 0; cut < n[f]; cut += step) {
      hfc_colmap_model *t;
      HFC_ASSERT_OK(hfc_colmap_model_create(&t));
      int rc = HFC_OK;
      for (int g = 0; g < f && rc >= 0; g++)
        rc = hfc_colmap_parse(t, (hfc_colmap_file)g, HFC_COLMAP_BINARY, buf[g], n[g], labels[g]);
      HFC_ASSERT_OK(rc);
      HFC_ASSERT_FAILS_WITH(
          hfc_colmap_parse(t, (hfc_colmap_file)f, HFC_COLMAP_BINARY, buf[f], cut, labels[f]),
          labels[f]);
      tried++;
      hfc_colmap_model_free(t);
    }
  }
  printf("truncated binary: %zu cuts rejected\n", tried);

  hfc_colmap_model *t;
  HFC_ASSERT_OK(hfc_colmap_model_create(&t));
  /* A count far beyond the file: refused before allocating. */
  char *c = malloc(n[0] + 1);
  memcpy(c, buf[0], n[0]);
  memset(c, 0xff, 7);
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, c, n[0], "x.bin"),
      "x.bin: truncated: 72057594037927935 cameras need at least 3458764513820540880 bytes, 432 "
      "left");
  /* A trailing byte. */
  memcpy(c, buf[0], n[0]);
  c[n[0]] = 0;
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, c, n[0] + 1, "x.bin"),
      "x.bin: 1 unexpected bytes after the last camera");
  /* An unsupported and an unknown model id in the first camera (bytes 12..15). */
  memcpy(c, buf[0], n[0]);
  c[12] = 5;
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, c, n[0], "x.bin"),
      "x.bin: camera 1 of 6 (byte 8): camera model OPENCV_FISHEYE is not supported");
  c[12] = 77;
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, c, n[0], "x.bin"),
      "unknown camera model id 77");
  /* A NaN parameter (first camera's f at bytes 32..39). */
  memcpy(c, buf[0], n[0]);
  memset(c + 32, 0xff, 8);
  HFC_ASSERT_FAILS_WITH(
      hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, c, n[0], "x.bin"),
      "x.bin: camera 1 of 6 (byte 8): SIMPLE_PINHOLE parameter 1 is not a finite");
  free(c);
  /* A huge 2D point count in the first image (after id, pose, camera id and name). */
  HFC_ASSERT_OK(hfc_colmap_parse(t, HFC_COLMAP_CAMERAS, HFC_COLMAP_BINARY, buf[0], n[0], "c"));
  char *g = malloc(n[1]);
  memcpy(g, buf[1], n[1]);
  size_t at = 8 + 4 + 56 + 4 + strlen(m->images[0].name) + 1;
  memset(g + at, 0x7f, 8);
  HFC_ASSERT_FAILS_WITH(hfc_colmap_parse(t, HFC_COLMAP_IMAGES, HFC_COLMAP_BINARY, g, n[1], "i.bin"),
                        "i.bin: image 1 of 7 (byte 8): truncated:");
  /* NaN in a pose. */
  memcpy(g, buf[1], n[1]);
  memset(g + 8 + 4 + 8, 0xff, 8);
  HFC_ASSERT_FAILS_WITH(hfc_colmap_parse(t, HFC_COLMAP_IMAGES, HFC_COLMAP_BINARY, g, n[1], "i.bin"),
                        "i.bin: image 1 of 7 (byte 8): image_id 100: pose is not finite");
  free(g);
  hfc_colmap_model_free(t);
  for (int f = 0; f < 3; f++) free(buf[f]);
  hfc_colmap_model_free(m);
}

static void test_detect_and_write_checks(void **state) {
  (void)state;
  const char *dir = hfc_test_path("partial");
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  HFC_ASSERT_FAILS_WITH(hfc_colmap_detect(dir),
                        "not a COLMAP model (no cameras.txt or cameras.bin)");
  char p[4200];
  snprintf(p, sizeof p, "%s/cameras.txt", dir);
  hfc_test_write_file(p, CAMS_OK, strlen(CAMS_OK));
  HFC_ASSERT_FAILS_WITH(hfc_colmap_detect(dir), "incomplete COLMAP model: no images.txt");
  hfc_colmap_model *m;
  HFC_ASSERT_FAILS_WITH(hfc_colmap_read(dir, &m), "no images.txt");
  assert_null(m);
  HFC_ASSERT_FAILS_WITH(hfc_colmap_detect(hfc_test_path("no_such_dir")), "no such folder");

  /* Writing checks the model first and leaves no file behind. */
  hfc_colmap_model *bad = make_model(5);
  bad->images[2].camera_id = 999;
  const char *out = hfc_test_path("refused");
  HFC_ASSERT_OK(hfc_path_mkdirs(out));
  HFC_ASSERT_FAILS_WITH(hfc_colmap_write(out, bad, HFC_COLMAP_TEXT),
                        "image 3 of 7: image_id 114 refers to camera_id 999, which does not exist");
  snprintf(p, sizeof p, "%s/cameras.txt", out);
  assert_false(hfc_path_exists(p));
  bad->images[2].camera_id = bad->cameras[0].camera_id;
  free(bad->images[2].name);
  bad->images[2].name = strdup("with space.jpg");
  HFC_ASSERT_FAILS_WITH(hfc_colmap_write(out, bad, HFC_COLMAP_BINARY), "name contains whitespace");
  hfc_colmap_model_free(bad);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_text_round_trip),    cmocka_unit_test(test_binary_round_trip),
      cmocka_unit_test(test_locale_independent), cmocka_unit_test(test_corrupt_text),
      cmocka_unit_test(test_truncated_binary),   cmocka_unit_test(test_detect_and_write_checks),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
