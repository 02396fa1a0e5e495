/* io/hfc_nerfstudio: the OpenGL camera-to-world convention, text round trips, the
 * COLMAP -> YAML -> transforms.json -> COLMAP chain (issue 4, criterion 5), malformed files. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "io/hfc_nerfstudio.h"

static void test_gl_convention(void **state) {
  (void)state;
  /* Identity world-to-camera at the origin: the camera looks along +z in COLMAP, so in OpenGL
   * its -z axis is world +z and its y axis (up) is world -y. */
  double q[4] = {1, 0, 0, 0}, t[3] = {0, 0, 0}, T[16];
  hfc_nerfstudio_c2w_from_pose(q, t, T);
  const double want[16] = {1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1};
  for (int k = 0; k < 16; k++) HFC_ASSERT_NEAR(T[k], want[k], 0);
  /* A camera at C = (1, 2, 3): t = -R C; the translation column is C. */
  double t2[3] = {-1, -2, -3};
  hfc_nerfstudio_c2w_from_pose(q, t2, T);
  HFC_ASSERT_NEAR(T[3], 1, 1e-15);
  HFC_ASSERT_NEAR(T[7], 2, 1e-15);
  HFC_ASSERT_NEAR(T[11], 3, 1e-15);
  /* Random poses round-trip. */
  hfc_test_rng r = {12345};
  double worst = 0;
  for (int it = 0; it < 200; it++) {
    double qa[4], ta[3], qb[4], tb[3];
    for (int k = 0; k < 4; k++) qa[k] = hfc_test_rng_uniform(&r) - 0.5;
    for (int k = 0; k < 3; k++) ta[k] = 10 * (hfc_test_rng_uniform(&r) - 0.5);
    HFC_ASSERT_OK(hfc_rot_quat_normalize(qa));
    hfc_nerfstudio_c2w_from_pose(qa, ta, T);
    HFC_ASSERT_OK(hfc_nerfstudio_pose_from_c2w(T, "t", qb, tb));
    double s = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3] < 0 ? -1 : 1;
    for (int k = 0; k < 4; k++) worst = fmax(worst, fabs(qa[k] - s * qb[k]));
    for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(ta[k] - tb[k]));
  }
  HFC_ASSERT_NEAR(worst, 0, 1e-13);
  T[0] = 2; /* a scale is no rotation */
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_pose_from_c2w(T, "frame 7", q, t), "frame 7: the 3x3 part");
}

/* Three cameras (OPENCV, FULL_OPENCV with k3, PINHOLE), three posed images. */
static hfc_colmap_model *make_model(void) {
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_colmap_model_create(&m));
  m->cameras = hfc_calloc_array(3, sizeof *m->cameras);
  m->images = hfc_calloc_array(3, sizeof *m->images);
  m->n_cameras = m->n_images = 3;
  const double p0[8] = {535.91573396163199, 536.1234, 342.78315473308373, 236.07082909788173,
                        -0.26637260909660682, -0.038588898922304653, 0.0017831947042852964,
                        -0.00028122100441115472};
  const double p1[12] = {801.5, 799.25, 512.125, 383.875, -0.1, 0.02, 0.001, -0.002, 0.0031};
  const double p2[4] = {1401.0000000000002, 1399.9999999999998, 960.12345678901237,
                        540.98765432109876};
  m->cameras[0] = (hfc_colmap_camera){5, {HFC_CAMERA_OPENCV, 640, 480, {0}}};
  memcpy(m->cameras[0].cam.params, p0, sizeof p0);
  m->cameras[1] = (hfc_colmap_camera){6, {HFC_CAMERA_FULL_OPENCV, 1024, 768, {0}}};
  memcpy(m->cameras[1].cam.params, p1, sizeof p1);
  m->cameras[2] = (hfc_colmap_camera){2, {HFC_CAMERA_PINHOLE, 1920, 1080, {0}}};
  memcpy(m->cameras[2].cam.params, p2, sizeof p2);
  const char *names[3] = {"cam00/000000.png", "cam01/000000.png", "cam02/000000.png"};
  const uint32_t cam_of[3] = {5, 6, 2};
  hfc_test_rng r = {99};
  for (int i = 0; i < 3; i++) {
    hfc_colmap_image *im = &m->images[i];
    im->image_id = (uint32_t)(10 + i);
    im->camera_id = cam_of[i];
    im->name = hfc_strdup(names[i]);
    for (int k = 0; k < 4; k++) im->qvec[k] = hfc_test_rng_uniform(&r) - 0.5;
    HFC_ASSERT_OK(hfc_rot_quat_normalize(im->qvec));
    for (int k = 0; k < 3; k++) im->tvec[k] = 4 * (hfc_test_rng_uniform(&r) - 0.5);
  }
  return m;
}

static void compare(const hfc_colmap_model *a, const hfc_colmap_model *b, double tol,
                    double *worst_out) {
  assert_int_equal(a->n_images, b->n_images);
  double worst = 0;
  for (size_t i = 0; i < a->n_images; i++) {
    const hfc_colmap_image *x = &a->images[i], *y = &b->images[i];
    hfc_intrinsics Ka, Kb;
    HFC_ASSERT_OK(hfc_camera_get_intrinsics(&a->cameras[hfc_colmap_find_camera(a, x->camera_id)].cam,
                                            "a", &Ka));
    HFC_ASSERT_OK(hfc_camera_get_intrinsics(&b->cameras[hfc_colmap_find_camera(b, y->camera_id)].cam,
                                            "b", &Kb));
    const double *ka = &Ka.fx, *kb = &Kb.fx;
    for (int k = 0; k < HFC_INTR_COUNT; k++) worst = fmax(worst, fabs(ka[k] - kb[k]));
    double Ra[9], Rb[9];
    hfc_rot_quat_to_matrix(x->qvec, Ra);
    hfc_rot_quat_to_matrix(y->qvec, Rb);
    for (int k = 0; k < 9; k++) worst = fmax(worst, fabs(Ra[k] - Rb[k]));
    for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(x->tvec[k] - y->tvec[k]));
  }
  HFC_ASSERT_NEAR(worst, 0, tol);
  if (worst_out) *worst_out = worst;
}

static void test_text_round_trip(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(), *back;
  char *text;
  size_t n;
  HFC_ASSERT_OK(hfc_nerfstudio_format(m, "images/", &text, &n));
  assert_non_null(strstr(text, "\"file_path\": \"images/cam01/000000.png\""));
  assert_non_null(strstr(text, "\"k3\": 0.0030999999999999999"));
  assert_non_null(strstr(text, "\"fl_x\": 535.91573396163199"));
  HFC_ASSERT_OK(hfc_nerfstudio_parse(text, n, "t.json", "images/", &back));
  assert_string_equal(back->images[1].name, "cam01/000000.png");
  assert_int_equal(back->images[2].image_id, 12); /* colmap_im_id kept */
  assert_int_equal(back->cameras[2].cam.model_id, HFC_CAMERA_PINHOLE);
  assert_int_equal(back->cameras[1].cam.model_id, HFC_CAMERA_FULL_OPENCV);
  compare(m, back, 1e-12, NULL);
  /* Intrinsics are copied, not computed: bit-exact. */
  HFC_ASSERT_NEAR(back->cameras[0].cam.params[2], m->cameras[0].cam.params[2], 0);
  free(text);
  hfc_colmap_model_free(back);
  hfc_colmap_model_free(m);
}

/* Criterion 5: COLMAP -> YAML (files) -> transforms.json (file) -> COLMAP. */
static void test_chain_lossless(void **state) {
  (void)state;
  hfc_colmap_model *m = make_model(), *m2 = NULL, *m3 = NULL;
  hfc_camyaml_set *set = NULL, *set2 = NULL;
  hfc_camyaml_conv_opts o = hfc_camyaml_conv_opts_default();
  o.naming = HFC_CAMYAML_NAME_FOLDER;
  o.image_ext = ".png";
  HFC_ASSERT_OK(hfc_camyaml_from_colmap(m, &o, &set));
  const char *dir = hfc_test_tmpdir();
  HFC_ASSERT_OK(hfc_camyaml_write_dir(dir, set));
  HFC_ASSERT_OK(hfc_camyaml_read_dir(dir, &set2));
  HFC_ASSERT_OK(hfc_camyaml_to_colmap(set2, &o, &m2));
  const char *js = hfc_test_path("transforms.json");
  HFC_ASSERT_OK(hfc_nerfstudio_write(js, m2, "images/"));
  HFC_ASSERT_OK(hfc_nerfstudio_read(js, "images/", &m3));
  double worst;
  compare(m, m3, 1e-9, &worst);
  print_message("COLMAP -> YAML -> transforms.json -> COLMAP: max |dK|, |dR|, |dt| = %.3g\n", worst);
  assert_string_equal(m3->images[0].name, "cam00.png");
  hfc_camyaml_free(set);
  hfc_camyaml_free(set2);
  hfc_colmap_model_free(m);
  hfc_colmap_model_free(m2);
  hfc_colmap_model_free(m3);
}

static void test_applied_transform(void **state) {
  (void)state;
  /* nerfstudio's ns-process-data world: y and z swapped, z negated (a rotation). */
  hfc_colmap_model *m = make_model(), *back;
  char *text;
  size_t n;
  HFC_ASSERT_OK(hfc_nerfstudio_format(m, "", &text, &n));
  hfc_colmap_model *plain;
  HFC_ASSERT_OK(hfc_nerfstudio_parse(text, n, "t.json", "", &plain));
  /* Apply A = [[1,0,0,0.5],[0,0,1,0],[0,-1,0,2]] to every transform_matrix by hand. */
  size_t cap = n * 2 + 4096;
  char *t2 = malloc(cap), *w = t2;
  const char *A = "\"applied_transform\": [[1, 0, 0, 0.5], [0, 0, 1, 0], [0, -1, 0, 2]],\n";
  const char *p = strstr(text, "\"frames\"");
  memcpy(w, text, (size_t)(p - text));
  w += p - text;
  w += sprintf(w, "%s  \"frames\": [", A);
  for (size_t i = 0; i < plain->n_images; i++) {
    double T[16], AT[16];
    hfc_nerfstudio_c2w_from_pose(plain->images[i].qvec, plain->images[i].tvec, T);
    const double Am[16] = {1, 0, 0, 0.5, 0, 0, 1, 0, 0, -1, 0, 2, 0, 0, 0, 1};
    for (int r = 0; r < 4; r++)
      for (int c = 0; c < 4; c++) {
        double s = 0;
        for (int k = 0; k < 4; k++) s += Am[4 * r + k] * T[4 * k + c];
        AT[4 * r + c] = s;
      }
    hfc_intrinsics K;
    HFC_ASSERT_OK(hfc_camera_get_intrinsics(&plain->cameras[i].cam, "k", &K));
    w += sprintf(w,
                 "%s{\"file_path\": \"%s\", \"fl_x\": %.17g, \"fl_y\": %.17g, \"cx\": %.17g, "
                 "\"cy\": %.17g, \"w\": %d, \"h\": %d, \"k1\": %.17g, \"k2\": %.17g, \"p1\": "
                 "%.17g, \"p2\": %.17g, \"k3\": %.17g, \"transform_matrix\": [",
                 i ? "," : "", plain->images[i].name, K.fx, K.fy, K.cx, K.cy,
                 plain->cameras[i].cam.width, plain->cameras[i].cam.height, K.dist[0], K.dist[1],
                 K.dist[2], K.dist[3], K.dist[4]);
    for (int r = 0; r < 4; r++)
      w += sprintf(w, "%s[%.17g, %.17g, %.17g, %.17g]", r ? "," : "", AT[4 * r], AT[4 * r + 1],
                   AT[4 * r + 2], AT[4 * r + 3]);
    w += sprintf(w, "]}");
  }
  w += sprintf(w, "]}\n");
  HFC_ASSERT_OK(hfc_nerfstudio_parse(t2, (size_t)(w - t2), "a.json", "", &back));
  compare(plain, back, 1e-12, NULL);
  free(t2);
  free(text);
  hfc_colmap_model_free(back);
  hfc_colmap_model_free(plain);
  hfc_colmap_model_free(m);
}

static void test_bad_files(void **state) {
  (void)state;
  hfc_colmap_model *m = NULL;
  const char *no_fl = "{\"frames\": [{\"file_path\": \"a.png\", \"fl_y\": 1, \"cx\": 1, \"cy\": 1, "
                      "\"w\": 4, \"h\": 4, \"transform_matrix\": [[1,0,0,0],[0,1,0,0],[0,0,1,0],"
                      "[0,0,0,1]]}]}";
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_parse(no_fl, strlen(no_fl), "x.json", NULL, &m),
                        "x.json: frame 0: no key \"fl_x\"");
  assert_null(m);
  /* fl_x at the top level is enough. */
  const char *top = "{\"fl_x\": 100, \"frames\": [{\"file_path\": \"a.png\", \"fl_y\": 1, \"cx\": "
                    "1, \"cy\": 1, \"w\": 4, \"h\": 4, \"transform_matrix\": [[1,0,0,0],[0,1,0,0],"
                    "[0,0,1,0],[0,0,0,1]]}]}";
  HFC_ASSERT_OK(hfc_nerfstudio_parse(top, strlen(top), "x.json", NULL, &m));
  HFC_ASSERT_NEAR(m->cameras[0].cam.params[0], 100, 0);
  hfc_colmap_model_free(m);
  m = NULL;
  const char *no_tm = "{\"fl_x\": 1, \"fl_y\": 1, \"cx\": 1, \"cy\": 1, \"w\": 4, \"h\": 4, "
                      "\"frames\": [{\"file_path\": \"a.png\"}]}";
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_parse(no_tm, strlen(no_tm), "y.json", NULL, &m),
                        "y.json: frame 0: no key \"transform_matrix\"");
  const char *fish = "{\"camera_model\": \"OPENCV_FISHEYE\", \"frames\": []}";
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_parse(fish, strlen(fish), "z.json", NULL, &m),
                        "OPENCV_FISHEYE\" is not supported");
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_parse("{\"frames\": [", 12, "t.json", NULL, &m),
                        "t.json: not valid JSON");
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_read(hfc_test_path("none.json"), NULL, &m), "none.json");
  /* Regression (fuzz_nerfstudio): "./" before and after the prefix, repeated, is stripped, so
   * the name survives a write behind the prefix and a read back; "./" alone is no name. */
  const char *fmt = "{\"fl_x\": 1, \"fl_y\": 1, \"cx\": 1, \"cy\": 1, \"w\": 4, \"h\": 4, "
                    "\"frames\": [{\"file_path\": \"%s\", \"transform_matrix\": [[1,0,0,0],"
                    "[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]}";
  const char *paths[3] = {"././000000.2/000000.png", "./images/./000000.2/000000.png",
                          "images/000000.2/000000.png"};
  for (int i = 0; i < 3; i++) {
    char doc[512];
    snprintf(doc, sizeof doc, fmt, paths[i]);
    HFC_ASSERT_OK(hfc_nerfstudio_parse(doc, strlen(doc), "p.json", "images/", &m));
    assert_string_equal(m->images[0].name, "000000.2/000000.png");
    char *txt = NULL;
    size_t n = 0;
    hfc_colmap_model *g = NULL;
    HFC_ASSERT_OK(hfc_nerfstudio_format(m, "images/", &txt, &n));
    HFC_ASSERT_OK(hfc_nerfstudio_parse(txt, n, "re.json", "images/", &g));
    assert_string_equal(g->images[0].name, "000000.2/000000.png");
    hfc_colmap_model_free(g);
    hfc_colmap_model_free(m);
    free(txt);
    m = NULL;
  }
  char doc[512];
  snprintf(doc, sizeof doc, fmt, "././");
  HFC_ASSERT_FAILS_WITH(hfc_nerfstudio_parse(doc, strlen(doc), "p.json", "images/", &m),
                        "p.json: frame 0: \"file_path\" \"././\" is not a file name");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gl_convention),   cmocka_unit_test(test_text_round_trip),
      cmocka_unit_test(test_chain_lossless),  cmocka_unit_test(test_applied_transform),
      cmocka_unit_test(test_bad_files),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
