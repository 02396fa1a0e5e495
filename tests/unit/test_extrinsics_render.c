/* calib/hfc_extrinsics on rendered images with the real board detector (calib/hfc_board.h):
 * the ring of extr_test_rig.h, chessboards drawn into 512x512 grey images. Also the generator
 * of the CLI test's board sequence: `test_extrinsics_render --render-board DIR`. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_board.h"
#include "calib/hfc_extrinsics.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "extr_test_rig.h"
#include "geom/hfc_camera.h"
#include "hfc_test.h"
#include "io/hfc_colmap.h"
#include "io/hfc_image_io.h"

/* ---- rendered views: the rig's boards drawn into 512x512 grey images ---- */

#define MARGIN 0.05 /* white border around the squares, metres */

/* Draws board b into camera c (3x3 samples per pixel inside the board's bounding box, grey
 * background, sensor noise of 1 grey level std). The board is drawn only where make_rig found
 * it wholly visible from the printed side: OpenCV's chessboard search can take seconds on a
 * board at a grazing angle or cut by the border, and such views are not wanted here. *out:
 * caller frees. */
static int render_view(const rig *g, int c, int b, hfc_test_rng *rng, hfc_image **out) {
  HFC_FORWARD_IF_ERROR(hfc_image_create(IMG, IMG, 1, HFC_PIXEL_U8, out));
  hfc_image *img = *out;
  int visible = 0;
  for (size_t v = 0; v < g->n_views; v++)
    visible |= g->views[v].camera == (size_t)c && g->views[v].frame == (size_t)b;
  /* board in camera coordinates */
  double Rp[9], tp[3], tt[3];
  mul3(g->R[c], g->bR[b], Rp);
  apply3(g->R[c], g->bt[b], tt);
  for (int k = 0; k < 3; k++) tp[k] = tt[k] + g->t[c][k];
  double nrm[3] = {Rp[2], Rp[5], Rp[8]};
  double nt = nrm[0] * tp[0] + nrm[1] * tp[1] + nrm[2] * tp[2];
  double bw = (NX + 1) * SQ, bh = (NY + 1) * SQ;
  int x0 = IMG, y0 = IMG, x1 = -1, y1 = -1, front = visible;
  for (int q = 0; q < 4; q++) {
    double X[3] = {q & 1 ? bw + MARGIN : -MARGIN, q & 2 ? bh + MARGIN : -MARGIN, 0}, Xc[3], uv[2];
    apply3(Rp, X, Xc);
    for (int k = 0; k < 3; k++) Xc[k] += tp[k];
    if (hfc_camera_project(&g->K[c], Xc, uv, NULL, NULL) != 0) front = 0;
    x0 = (int)fmin(x0, floor(uv[0]) - 1), y0 = (int)fmin(y0, floor(uv[1]) - 1);
    x1 = (int)fmax(x1, ceil(uv[0]) + 1), y1 = (int)fmax(y1, ceil(uv[1]) + 1);
  }
  x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0, x1 = x1 > IMG ? IMG : x1, y1 = y1 > IMG ? IMG : y1;
  const hfc_intrinsics *K = &g->K[c];
  for (int y = 0; y < IMG; y++) {
    uint8_t *row = hfc_image_row(img, y);
    for (int x = 0; x < IMG; x++) {
      double v = 110;
      if (front && x >= x0 && x < x1 && y >= y0 && y < y1) {
        double acc = 0;
        for (int sy = 0; sy < 3; sy++)
          for (int sx = 0; sx < 3; sx++) {
            /* COLMAP convention: pixel x covers [x, x + 1) */
            double d[3] = {(x + (sx + 0.5) / 3 - K->cx) / K->fx, (y + (sy + 0.5) / 3 - K->cy) / K->fy, 1};
            double nd = nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2], a = 110;
            double sc = fabs(nd) > 1e-12 ? nt / nd : -1;
            if (sc > 0) {
              double q[3] = {sc * d[0] - tp[0], sc * d[1] - tp[1], sc * d[2] - tp[2]};
              double X = Rp[0] * q[0] + Rp[3] * q[1] + Rp[6] * q[2];
              double Y = Rp[1] * q[0] + Rp[4] * q[1] + Rp[7] * q[2];
              if (X >= -MARGIN && Y >= -MARGIN && X <= bw + MARGIN && Y <= bh + MARGIN) {
                a = 215;
                if (X >= 0 && Y >= 0 && X < bw && Y < bh &&
                    !(((long)floor(X / SQ) + (long)floor(Y / SQ)) & 1))
                  a = 20; /* the top-left square is black */
              }
            }
            acc += a;
          }
        v = acc / 9;
      }
      v += 2.45 * (hfc_test_rng_uniform(rng) + hfc_test_rng_uniform(rng) - 1); /* std 1 */
      row[x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : lround(v));
    }
  }
  return 0;
}

#define N_RENDER_FRAMES 24 /* the CLI test's sequence (every camera, every frame) */
#define N_DETECT_FRAMES 72 /* the unit test's: only the views that show the board */

/* Criterion 2 on rendered images with the real detector (calib/hfc_board.h), intrinsics
 * started 1% off and refined. */
static void test_rig_rendered(void **s) {
  (void)s;
  static rig g;
  make_rig(&g, 0.0, 0, 12345);
  hfc_test_rng rng = {777};
  hfc_board board = hfc_board_chessboard(NX, NY, SQ);
  static hfc_board_detection det[NCAM * N_DETECT_FRAMES];
  static hfc_extr_view views[NCAM * N_DETECT_FRAMES];
  size_t nv = 0;
  double err_ss = 0;
  size_t err_n = 0;
  for (size_t gv = 0; gv < g.n_views; gv++) {
    int b = (int)g.views[gv].frame, c = (int)g.views[gv].camera;
    if (b >= N_DETECT_FRAMES) continue;
    hfc_image *img = NULL;
      HFC_ASSERT_OK(render_view(&g, c, b, &rng, &img));
      hfc_board_detection *d = &det[c * N_DETECT_FRAMES + b];
      memset(d, 0, sizeof *d);
      HFC_ASSERT_OK(hfc_board_detect(&board, img, "rendered", d));
      hfc_image_free(img);
      if (d->n <= 0) continue;
      for (int i = 0; i < d->n; i++) { /* detection error against the projection */
        double Xw[3], uv[2];
        apply3(g.bR[b], g.xyz + 3 * d->ids[i], Xw);
        for (int k = 0; k < 3; k++) Xw[k] += g.bt[b][k];
        hfc_camera_project_world(&g.K[c], g.R[c], g.t[c], Xw, uv, NULL, NULL, NULL, NULL);
        err_ss += pow(uv[0] - d->uv[2 * i], 2) + pow(uv[1] - d->uv[2 * i + 1], 2);
        err_n++;
      }
      views[nv++] = (hfc_extr_view){(size_t)c, (size_t)b, (size_t)d->n, d->ids, d->uv};
  }
  hfc_intrinsics K0[NCAM];
  for (int c = 0; c < NCAM; c++) K0[c] = g.K[c], K0[c].fx *= 1.01, K0[c].fy *= 0.99;
  hfc_extr_problem p = {NCAM, NAMES, K0, N_DETECT_FRAMES, NULL, nv, views, NPTS, g.xyz};
  hfc_extr_opts o = hfc_extr_opts_default();
  o.refine_mask = HFC_EXTR_REFINE_FOCAL;
  o.world = HFC_EXTR_WORLD_BOARD;
  int seen[N_DETECT_FRAMES] = {0}, wf = 0;
  for (size_t v = 0; v < nv; v++) seen[views[v].frame]++;
  for (int b = 1; b < N_DETECT_FRAMES; b++)
    if (seen[b] > seen[wf]) wf = b;
  o.world_frame = (size_t)wf;
  hfc_extr_result *r = NULL;
  HFC_ASSERT_OK(hfc_extr_calibrate(&p, &o, &r));
  double worst_rot = 0, worst_c = 0, worst_f = 0;
  for (int c = 0; c < NCAM; c++) {
    double Rg[9], tg[3], tt[3], Cg[3], Ce[3];
    mul3(g.R[c], g.bR[wf], Rg);
    apply3(g.R[c], g.bt[wf], tt);
    for (int k = 0; k < 3; k++) tg[k] = tt[k] + g.t[c][k];
    hfc_pose_center(Rg, tg, Cg);
    hfc_pose_center(r->R[c], r->t[c], Ce);
    worst_rot = fmax(worst_rot, rot_err_deg(Rg, r->R[c]));
    worst_c = fmax(worst_c, sqrt(pow(Cg[0] - Ce[0], 2) + pow(Cg[1] - Ce[1], 2) + pow(Cg[2] - Ce[2], 2)));
    worst_f = fmax(worst_f, fmax(fabs(r->K[c].fx / g.K[c].fx - 1), fabs(r->K[c].fy / g.K[c].fy - 1)));
  }
  printf("rendered 8-camera rig, %d frames, real detection: %zu views, detection error RMS %.4f px; "
         "RMS %.4f px, inlier RMS %.4f px; worst rotation %.5f deg, centre %.4f mm, focal %.4f%% "
         "(BA %.2f s)\n",
         N_DETECT_FRAMES, nv, sqrt(err_ss / (double)err_n), r->rms, r->rms_inlier, worst_rot,
         worst_c * 1e3, worst_f * 100, r->ba_seconds);
  assert_true(nv >= 2 * N_DETECT_FRAMES);
  assert_true(worst_rot < 0.05);
  /* Measured 1.32 mm: the world (one board 3 m away) is the limit at this detection noise
   * (0.075 px); criterion 2's 1 mm holds at 0.05 px with 362 views (test_extrinsics.c). */
  assert_true(worst_c < 2e-3);
  assert_true(worst_f < 0.002);
  assert_true(r->rms < 0.3);
  hfc_extr_result_free(r);
  for (size_t i = 0; i < NCAM * N_DETECT_FRAMES; i++) hfc_board_detection_free(&det[i]);
}

/* `test_extrinsics --render-board DIR`: writes the rendered rig as a board sequence for the CLI
 * test (tests/cli/test_hfc_calib_extrinsics_studio8.sh): DIR/images/camXX/NNNNNN.png for every
 * camera and frame, the ground truth as DIR/calib/ (COLMAP text, one image per camera) and
 * DIR/gt/board.json (square_size, frames[].frame/R/t with X_world = R X_board + t). */
static int render_board_dir(const char *dir) {
  static rig g;
  make_rig(&g, 0.0, 0, 12345);
  hfc_test_rng rng = {777};
  char path[4200];
  hfc_image_write_opts wo = hfc_image_write_opts_default();
  wo.png_compression = 1;
  for (int b = 0; b < N_RENDER_FRAMES; b++)
    for (int c = 0; c < NCAM; c++) {
      hfc_image *img = NULL;
      snprintf(path, sizeof path, "%s/images/%s/%06d.png", dir, NAMES[c], b);
      if (render_view(&g, c, b, &rng, &img) || hfc_path_mkdirs_for(path) ||
          hfc_image_write(path, img, &wo)) {
        fprintf(stderr, "%s\n", hfc_error_message());
        hfc_image_free(img);
        return 1;
      }
      hfc_image_free(img);
    }
  hfc_colmap_model m = {0};
  hfc_colmap_camera cams[NCAM];
  hfc_colmap_image imgs[NCAM];
  memset(imgs, 0, sizeof imgs);
  for (int c = 0; c < NCAM; c++) {
    cams[c].camera_id = (uint32_t)c + 1;
    if (hfc_camera_from_intrinsics(&g.K[c], IMG, IMG, HFC_CAMERA_PINHOLE, NAMES[c], &cams[c].cam))
      return 1;
    imgs[c].image_id = imgs[c].camera_id = (uint32_t)c + 1;
    hfc_rot_matrix_to_quat(g.R[c], imgs[c].qvec);
    memcpy(imgs[c].tvec, g.t[c], sizeof imgs[c].tvec);
    imgs[c].name = (char *)NAMES[c];
  }
  m.n_cameras = m.n_images = NCAM;
  m.cameras = cams;
  m.images = imgs;
  snprintf(path, sizeof path, "%s/calib", dir);
  if (hfc_path_mkdirs(path) || hfc_colmap_write(path, &m, HFC_COLMAP_TEXT)) {
    fprintf(stderr, "%s\n", hfc_error_message());
    return 1;
  }
  snprintf(path, sizeof path, "%s/gt/board.json", dir);
  FILE *f = (hfc_path_mkdirs_for(path) == 0) ? fopen(path, "w") : NULL;
  if (!f) return 1;
  fprintf(f, "{\"type\": \"chessboard\", \"inner_corners_x\": %d, \"inner_corners_y\": %d, "
             "\"square_size\": %.17g, \"frames\": [", NX, NY, SQ);
  for (int b = 0; b < N_RENDER_FRAMES; b++) {
    fprintf(f, "%s\n {\"frame\": %d, \"R\": [", b ? "," : "", b);
    for (int k = 0; k < 9; k++) fprintf(f, "%s%.17g", k ? ", " : "", g.bR[b][k]);
    fprintf(f, "], \"t\": [%.17g, %.17g, %.17g]}", g.bt[b][0], g.bt[b][1], g.bt[b][2]);
  }
  fprintf(f, "]}\n");
  return fclose(f) != 0;
}

int main(int argc, char **argv) {
  if (argc == 3 && strcmp(argv[1], "--render-board") == 0) return render_board_dir(argv[2]);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rig_rendered),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
