/* calib/hfc_colmap_run (argument vectors, logs, exit status, version and CUDA detection),
 * calib/hfc_colmap_sfm's model helpers, and recon/hfc_mvs_colmap's refusal without CUDA. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "calib/hfc_colmap_run.h"
#include "calib/hfc_colmap_sfm.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "recon/hfc_mvs_colmap.h"

/* A stand-in colmap: prints a banner, echoes its arguments one per line, exits with $1 of
 * "exit:N" when given. */
static const char *write_fake(const char *name, const char *banner) {
  const char *p = hfc_test_path(name);
  char text[1024];
  snprintf(text, sizeof text,
           "#!/bin/sh\necho '%s'\nfor a in \"$@\"; do echo \"arg:$a\"; done\n"
           "case \"$1\" in exit:*) echo 'E1213 10:00:00.000 1 x.cc:1] it broke' >&2; "
           "echo 'tail line'; exit ${1#exit:};; esac\nexit 0\n",
           banner);
  hfc_test_write_file(p, text, strlen(text));
  chmod(p, 0755);
  return p;
}

static void test_last_error_line(void **state) {
  (void)state;
  char line[64];
  hfc_colmap_last_error_line("a\nERROR: x failed\n  done  \n", line, sizeof line);
  assert_string_equal(line, "ERROR: x failed");
  hfc_colmap_last_error_line("one\n  two  \n\n", line, sizeof line);
  assert_string_equal(line, "two");
  hfc_colmap_last_error_line("F1213 11:55:29.98 13390 sfm.cc:473] Check failed: x\n*** trace\n",
                             line, sizeof line);
  assert_string_equal(line, "F1213 11:55:29.98 13390 sfm.cc:473] Check failed: x");
  hfc_colmap_last_error_line("", line, sizeof line);
  assert_string_equal(line, "");
  hfc_colmap_last_error_line("ERROR: a very long message that does not fit", line, 8);
  assert_string_equal(line, "ERROR: ");
}

static void test_exec_and_capture(void **state) {
  (void)state;
  const char *fake = write_fake("fake1", "COLMAP 3.9.1 (Commit abc on 2024-01-01 with CUDA)");
  setenv("HFC_COLMAP", fake, 1);
  assert_string_equal(hfc_colmap_program(), fake);
  /* Arguments arrive unsplit and unexpanded: no shell in between. */
  const char *args[] = {"feature_extractor", "a b", "$HOME", "*;rm -rf x", NULL};
  const char *log = hfc_test_path("run.log");
  HFC_ASSERT_OK(hfc_colmap_exec(args, log));
  size_t n;
  char *text = (char *)hfc_test_read_file(log, &n);
  assert_non_null(text);
  text = realloc(text, n + 1);
  text[n] = '\0';
  assert_non_null(strstr(text, "\narg:a b\narg:$HOME\narg:*;rm -rf x\n"));
  assert_true(strncmp(text, "$ ", 2) == 0); /* the transcript header */
  free(text);
  const char *bad[] = {"exit:4", NULL};
  HFC_ASSERT_FAILS_WITH(hfc_colmap_exec(bad, log),
                        "colmap exit:4 failed (exit 4): E1213 10:00:00.000 1 x.cc:1] it broke (log: ");
  char *out = NULL;
  const char *cap[] = {"x", NULL};
  HFC_ASSERT_OK(hfc_colmap_capture(cap, 1 << 16, &out));
  assert_non_null(strstr(out, "arg:x\n"));
  free(out);
  HFC_ASSERT_OK(hfc_colmap_capture(cap, 5, &out)); /* truncated, not an error */
  assert_int_equal(strlen(out), 5);
  free(out);
  char v[32];
  int cuda = -1;
  HFC_ASSERT_OK(hfc_colmap_version(v, sizeof v, &cuda));
  assert_string_equal(v, "3.9.1");
  assert_int_equal(cuda, 1);
  assert_int_equal(hfc_mvs_colmap_has_cuda(), 1);
  write_fake("fake2", "COLMAP 3.8 -- Structure-from-Motion\n              (Commit Unknown on Unknown without CUDA)");
  setenv("HFC_COLMAP", hfc_test_path("fake2"), 1);
  HFC_ASSERT_OK(hfc_colmap_version(v, sizeof v, &cuda));
  assert_string_equal(v, "3.8");
  assert_int_equal(cuda, 0);
  write_fake("fake3", "hello");
  setenv("HFC_COLMAP", hfc_test_path("fake3"), 1);
  HFC_ASSERT_FAILS_WITH(hfc_colmap_version(v, sizeof v, &cuda), "not COLMAP's banner");
  setenv("HFC_COLMAP", hfc_test_path("no-such-program"), 1);
  HFC_ASSERT_FAILS_WITH(hfc_colmap_exec(args, log), "no-such-program: cannot run COLMAP");
  assert_int_equal(hfc_error_code(), HFC_ENOENT);
  unsetenv("HFC_COLMAP");
}

/* Issue 5, criterion 4: the dense engine says clearly why it cannot run. Uses the installed
 * colmap; skipped where there is none or where it has CUDA. */
static void test_mvs_without_cuda(void **state) {
  (void)state;
  unsetenv("HFC_COLMAP");
  char v[32];
  int cuda;
  if (hfc_colmap_version(v, sizeof v, &cuda) < 0 || cuda) skip();
  hfc_studio s = {0};
  char want[160];
  snprintf(want, sizeof want,
           "colmap %s was built without CUDA, so patch_match_stereo cannot run; use --engine cpu",
           v);
  const char *work = hfc_test_path("mvs_work");
  assert_int_equal(hfc_mvs_colmap_run(&s, 0, NULL, work, hfc_test_path("out.ply")),
                   HFC_EUNSUPPORTED);
  assert_string_equal(hfc_error_message(), want);
  struct stat st;
  assert_int_not_equal(stat(work, &st), 0); /* nothing was written */
  assert_int_equal(hfc_mvs_colmap_has_cuda(), 0);
}

static void test_model_from_studio(void **state) {
  (void)state;
  hfc_studio s = {0};
  hfc_studio_camera cams[3] = {0};
  const char *names[3] = {"cam10", "cam02", "cam1"};
  for (int i = 0; i < 3; i++) {
    snprintf(cams[i].name, sizeof cams[i].name, "%s", names[i]);
    cams[i].width = 640, cams[i].height = 480;
    cams[i].K = (hfc_intrinsics){500 + i, 500 + i, 320, 240, {0}};
    double r[3] = {0.1 * i, -0.2, 0.3};
    hfc_rot_rodrigues_to_matrix(r, cams[i].R);
    cams[i].t[0] = i, cams[i].t[1] = 1, cams[i].t[2] = 3;
  }
  cams[1].K.dist[0] = -0.1; /* needs SIMPLE_RADIAL */
  s.n_cameras = 3;
  s.cameras = cams;
  hfc_colmap_model *m;
  HFC_ASSERT_OK(hfc_colmap_model_from_studio(&s, 12, ".png", &m));
  /* Sorted by name, ids 1..N in that order, as feature_extractor numbers the same list. */
  assert_string_equal(m->images[0].name, "cam02/000012.png");
  assert_string_equal(m->images[1].name, "cam1/000012.png");
  assert_string_equal(m->images[2].name, "cam10/000012.png");
  for (int i = 0; i < 3; i++) assert_int_equal(m->images[i].image_id, i + 1);
  assert_int_equal(m->images[0].camera_id, 2); /* studio index 1 */
  assert_int_equal(m->cameras[1].cam.model_id, HFC_CAMERA_SIMPLE_RADIAL);
  assert_int_equal(m->cameras[0].cam.model_id, HFC_CAMERA_SIMPLE_PINHOLE);
  double R[9];
  hfc_rot_quat_to_matrix(m->images[2].qvec, R);
  for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(R[k], cams[0].R[k], 1e-15);
  HFC_ASSERT_NEAR(m->images[2].tvec[0], 0, 0);
  HFC_ASSERT_OK(hfc_colmap_check_per_folder(m, "m"));
  /* One camera for all: refused when one per folder is asked. */
  m->images[2].camera_id = m->images[0].camera_id;
  HFC_ASSERT_FAILS_WITH(hfc_colmap_check_per_folder(m, "model"),
                        "model: images cam02/000012.png and cam10/000012.png are in different "
                        "camera folders but share camera 2");
  hfc_colmap_model_free(m);
}

static void test_stats_and_pose_diff(void **state) {
  (void)state;
  hfc_studio s = {0};
  hfc_studio_camera cams[2] = {0};
  for (int i = 0; i < 2; i++) {
    snprintf(cams[i].name, sizeof cams[i].name, "cam%02d", i);
    cams[i].width = 640, cams[i].height = 480;
    cams[i].K = (hfc_intrinsics){500, 500, 320, 240, {0}};
    double r[3] = {0, 0.3 * i, 0};
    hfc_rot_rodrigues_to_matrix(r, cams[i].R);
    cams[i].t[0] = -0.5 * i, cams[i].t[2] = 2;
  }
  s.n_cameras = 2;
  s.cameras = cams;
  hfc_colmap_model *m, *m2;
  HFC_ASSERT_OK(hfc_colmap_model_from_studio(&s, 0, NULL, &m));
  HFC_ASSERT_OK(hfc_colmap_model_from_studio(&s, 0, NULL, &m2));
  /* One 3D point seen by both images, observed 1 px and 3 px off its projection. */
  m->points3d = hfc_calloc_array(1, sizeof *m->points3d);
  m->n_points3d = 1;
  hfc_colmap_point3d *P = &m->points3d[0];
  P->point3d_id = 1, P->xyz[0] = 0.1, P->xyz[1] = -0.2, P->xyz[2] = 0.5, P->error = 2;
  P->track = hfc_calloc_array(2, sizeof *P->track);
  P->track_length = 2;
  for (int i = 0; i < 2; i++) {
    double uv[2];
    assert_int_equal(hfc_camera_project_world(&cams[i].K, cams[i].R, cams[i].t, P->xyz, uv, NULL,
                                              NULL, NULL, NULL),
                     0);
    m->images[i].points2d = hfc_calloc_array(1, sizeof *m->images[i].points2d);
    m->images[i].n_points2d = 1;
    m->images[i].points2d[0] = (hfc_colmap_point2d){uv[0] + (i ? 3 : 1), uv[1], 1};
    P->track[i] = (hfc_colmap_track_elem){m->images[i].image_id, 0};
  }
  HFC_ASSERT_OK(hfc_colmap_model_check(m, "m"));
  hfc_sfm_stats st;
  HFC_ASSERT_OK(hfc_colmap_stats(m, &st));
  HFC_ASSERT_NEAR(st.mean_reproj_px, 2.0, 1e-9);
  HFC_ASSERT_NEAR(st.mean_point_error_px, 2.0, 0);
  HFC_ASSERT_NEAR(st.mean_track_length, 2.0, 0);
  assert_int_equal(st.n_observations, 2);
  double dq, dt;
  HFC_ASSERT_OK(hfc_colmap_pose_diff(m, m2, "x", &dq, &dt));
  HFC_ASSERT_NEAR(dq, 0, 0);
  HFC_ASSERT_NEAR(dt, 0, 0);
  for (int k = 0; k < 4; k++) m2->images[1].qvec[k] *= -2; /* same rotation */
  m2->images[0].tvec[1] += 1e-6;
  HFC_ASSERT_OK(hfc_colmap_pose_diff(m, m2, "x", &dq, &dt));
  HFC_ASSERT_NEAR(dq, 0, 1e-15);
  HFC_ASSERT_NEAR(dt, 1e-6, 1e-18);
  /* The known-pose model must carry no 2D points: COLMAP takes them from its database. */
  hfc_triangulate_opts o = {"img", hfc_test_path("tri"), 0, 0, 1};
  hfc_colmap_model *out = NULL;
  hfc_sfm_stats st2;
  HFC_ASSERT_FAILS_WITH(hfc_colmap_triangulate(m, &o, &out, &st2), "must have no 2D points");
  assert_null(out);
  hfc_colmap_model_free(m);
  hfc_colmap_model_free(m2);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_last_error_line),   cmocka_unit_test(test_exec_and_capture),
      cmocka_unit_test(test_mvs_without_cuda),  cmocka_unit_test(test_model_from_studio),
      cmocka_unit_test(test_stats_and_pose_diff),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
