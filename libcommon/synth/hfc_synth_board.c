/* Calibration-board sequences: a chessboard and a ChArUco board moved through every camera's
 * view, in the empty studio, with their exact poses.
 *
 * A planar board seen by a pinhole camera is exactly a homography of its texture,
 * H = K [r1 r2 t] (board frame to pixels), so the board is rendered without the rasteriser:
 * each of the ssaa x ssaa samples of a pixel is mapped back onto the board plane (the inverse
 * homography, computed as a ray-plane intersection, which also tells the front from the back
 * and what is behind the camera), the texture is evaluated there (the chessboard
 * analytically, the ChArUco board as a high-resolution texture from OpenCV, nearest texel),
 * and the samples are averaged. The boards stand near the ring centre so that 2-4 cameras see
 * each frame's printed side (which links cameras for the extrinsics). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "geom/hfc_camera.h"
#include "shim/hfc_aruco_shim.h"
#include "synth/hfc_synth_internal.h"

enum { BOARD_CHESS = 0, BOARD_CHARUCO = 1, N_BOARD_KINDS = 2 };

typedef struct board_spec {
  const char *name; /* folder under boards/ */
  int squares_x, squares_y;
  double square; /* metres */
  double margin; /* white border around the squares, metres */
  double marker_ratio;
  int dict;
} board_spec;

static const board_spec SPECS[N_BOARD_KINDS] = {
    {"chessboard", 10, 7, 0.10, 0.05, 0, 0},
    {"charuco", 8, 6, 0.08, 0.04, 0.75, HFC_ARUCO_DICT_5X5_100}};

#define CHARUCO_PPS 96 /* texture pixels per square */
#define PAPER_WHITE 0.85
#define INK_BLACK 0.04
#define BACK_GREY 0.40

typedef struct board_pose {
  double R[9], t[3]; /* world from board: X_w = R X_b + t */
  int facing_camera;
} board_pose;

typedef struct board_job {
  const hfc_synth_opts *o;
  const hfc_synth_camera *cams;
  const hfc__backdrop *backdrops;
  const board_spec *spec;
  const hfc_image *texture; /* ChArUco texture or NULL */
  const board_pose *poses;
  char dir[4096]; /* boards/<name> */
} board_job;

static void matmul3(const double A[9], const double B[9], double C[9]) {
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      C[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
}

static void cam_centre(const hfc_synth_camera *c, double C[3]) {
  for (int i = 0; i < 3; i++)
    C[i] = -(c->R[i] * c->t[0] + c->R[3 + i] * c->t[1] + c->R[6 + i] * c->t[2]);
}

/* Cameras that would detect the board well: printed side within 60 degrees of the camera's
 * direction (OpenCV's chessboard search slows down and loses boards at grazing views) and every
 * inner corner at least 8 px inside the image. */
static int good_views(const hfc_synth_opts *o, const hfc_synth_camera *cams,
                      const board_spec *s, const board_pose *P, int *has_facing) {
  double bw = s->squares_x * s->square, bh = s->squares_y * s->square;
  double nw[3] = {P->R[2], P->R[5], P->R[8]}, mid[3];
  for (int i = 0; i < 3; i++) mid[i] = P->R[3 * i] * 0.5 * bw + P->R[3 * i + 1] * 0.5 * bh + P->t[i];
  int n = 0;
  *has_facing = 0;
  for (int k = 0; k < o->n_cameras; k++) {
    const hfc_synth_camera *c = &cams[k];
    double C[3], v[3];
    cam_centre(c, C);
    for (int i = 0; i < 3; i++) v[i] = C[i] - mid[i];
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (-(v[0] * nw[0] + v[1] * nw[1] + v[2] * nw[2]) < 0.5 * len) continue;
    int ok = 1;
    for (int j = 1; ok && j < s->squares_y; j++)
      for (int i = 1; ok && i < s->squares_x; i++) {
        double Xw[3], uv[2];
        for (int r = 0; r < 3; r++)
          Xw[r] = P->R[3 * r] * i * s->square + P->R[3 * r + 1] * j * s->square + P->t[r];
        if (hfc_synth_camera_project(c, Xw, uv) || uv[0] < 8 || uv[1] < 8 ||
            uv[0] > c->width - 8 || uv[1] > c->height - 8)
          ok = 0;
      }
    if (ok) n++;
    if (ok && k == P->facing_camera) *has_facing = 1;
  }
  return n;
}

/* One candidate pose of frame b: printed side towards camera k, turned about the vertical by up
 * to half the camera spacing (towards the bisector of two neighbours), pitched and rolled, its
 * centre 60-130% of the way from camera k to the ring's target and shifted within the view, so
 * that the neighbours of camera k see it too. A focal error that a camera's co-visible boards
 * cannot tell from its distance to them moves the camera along its axis (0.06% focal was about
 * 1.5 mm at 3 m); what separates the two is depth spread among those boards, hence the range
 * of 60-130% (70-100% gave 2.5 mm over 32 frames, 1.6 mm over 96). A close pose (every other
 * round of frames) is 42-58% of the way, fills most of camera k's image and is tilted by 31-46
 * degrees in a random direction (OpenCV's advice for intrinsics): it pins focal length through
 * perspective (farther close boards, filling 55-85% of the width, gave 1.4 mm instead of 0.8). */
static void candidate_pose(const hfc_synth_opts *o, const hfc_synth_camera *cams,
                           const board_spec *spec, const double target[3], int k, int close,
                           hfc__rng *r, board_pose *P) {
  double bw = spec->squares_x * spec->square, bh = spec->squares_y * spec->square;
  const hfc_synth_camera *c = &cams[k];
  double C[3], u[3];
  cam_centre(c, C);
  for (int i = 0; i < 3; i++) u[i] = target[i] - C[i];
  double dist = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  for (int i = 0; i < 3; i++) u[i] /= dist;
  /* In small images the board comes closer: at least 18 px per square in camera k, below
   * which OpenCV's detection loses it. */
  double d = fmin(hfc__rng_range(r, close ? 0.42 : 0.60, close ? 0.58 : 1.30) * dist,
                  hfc__rng_range(r, 0.75, 1.00) * c->fx * spec->square / 18.0);
  double half_w = 0.5 * c->width / c->fx * d, half_h = 0.5 * c->height / c->fy * d;
  double sx = hfc__rng_range(r, -0.5, 0.5) * fmax(0.0, half_w - 0.6 * bw);
  double sy = hfc__rng_range(r, -0.5, 0.5) * fmax(0.0, half_h - 0.6 * bh);
  double mid[3];
  for (int i = 0; i < 3; i++) mid[i] = C[i] + d * u[i] + sx * c->R[i] + sy * c->R[3 + i];
  /* Direction the printed side faces: towards camera k (horizontal), then yaw and pitch. */
  double yaw, pitch;
  if (close) {
    double th = hfc__rng_range(r, 0.55, 0.80), phi = hfc__rng_range(r, 0, 2 * M_PI);
    yaw = th * cos(phi), pitch = th * sin(phi);
  } else {
    yaw = hfc__rng_range(r, -1.0, 1.0) * M_PI / fmax(2.0, (double)o->n_cameras);
    pitch = hfc__rng_range(r, -0.35, 0.35);
  }
  double roll = hfc__rng_range(r, -0.30, 0.30);
  double h = sqrt(u[0] * u[0] + u[2] * u[2]);
  double az = atan2(-u[0] / h, -u[2] / h) + yaw;
  double nf[3] = {cos(pitch) * sin(az), sin(pitch), cos(pitch) * cos(az)};
  /* Board axes: z into the board (away from the viewers), y down as far as z allows, x = y x z;
   * then rolled about z. */
  double zb[3] = {-nf[0], -nf[1], -nf[2]}, down[3] = {0, -1, 0}, yb[3], xb[3];
  double dz = down[0] * zb[0] + down[1] * zb[1] + down[2] * zb[2];
  for (int i = 0; i < 3; i++) yb[i] = down[i] - dz * zb[i];
  double ny = sqrt(yb[0] * yb[0] + yb[1] * yb[1] + yb[2] * yb[2]);
  for (int i = 0; i < 3; i++) yb[i] /= ny;
  xb[0] = yb[1] * zb[2] - yb[2] * zb[1];
  xb[1] = yb[2] * zb[0] - yb[0] * zb[2];
  xb[2] = yb[0] * zb[1] - yb[1] * zb[0];
  double cr = cos(roll), sr = sin(roll);
  for (int i = 0; i < 3; i++) {
    P->R[3 * i] = cr * xb[i] + sr * yb[i];
    P->R[3 * i + 1] = -sr * xb[i] + cr * yb[i];
    P->R[3 * i + 2] = zb[i];
  }
  for (int i = 0; i < 3; i++)
    P->t[i] = mid[i] - (P->R[3 * i] * 0.5 * bw + P->R[3 * i + 1] * 0.5 * bh);
  P->facing_camera = k;
}

/* Board poses: frame b faces camera k = b % n_cameras (candidate_pose), near the ring centre in
 * even rounds (b / n_cameras) and close to camera k in odd ones; of up to 48 candidates drawn
 * from the frame's own random stream, the first that camera k and (in even rounds) at least one
 * other camera see well (good_views) is taken, else the one seen well by the most cameras.
 * Every choice depends only on the options. */
static void make_poses(const hfc_synth_opts *o, const hfc_synth_camera *cams,
                       const board_spec *spec, int kind, const double target[3],
                       board_pose *poses) {
  for (int b = 0; b < o->n_board_frames; b++) {
    hfc__rng r;
    hfc__rng_init(&r, o->seed, HFC__TAG_BOARD, (uint64_t)kind, (uint64_t)b);
    int k = b % o->n_cameras, best = -1, close = (b / o->n_cameras) % 2 == 1;
    int want = o->n_cameras >= 2 && !close ? 2 : 1;
    for (int tries = 0; tries < 48; tries++) {
      board_pose P;
      int facing, n;
      candidate_pose(o, cams, spec, target, k, close, &r, &P);
      n = good_views(o, cams, spec, &P, &facing);
      if (!facing) n = 0;
      if (n > best) best = n, poses[b] = P;
      if (n >= want) break;
    }
  }
}

/* Printed reflectance at board point (X, Y) metres; -1 outside the board. */
static double board_albedo(const board_spec *s, const hfc_image *tex, double X, double Y) {
  double bw = s->squares_x * s->square, bh = s->squares_y * s->square;
  if (X < -s->margin || Y < -s->margin || X > bw + s->margin || Y > bh + s->margin) return -1;
  if (X < 0 || Y < 0 || X >= bw || Y >= bh) return PAPER_WHITE;
  if (!tex) {
    long i = (long)floor(X / s->square), j = (long)floor(Y / s->square);
    return ((i + j) & 1) ? PAPER_WHITE : INK_BLACK;
  }
  double scale = tex->width / bw;
  int tx = (int)(X * scale), ty = (int)(Y * scale);
  if (tx >= tex->width) tx = tex->width - 1;
  if (ty >= tex->height) ty = tex->height - 1;
  uint8_t v = ((const uint8_t *)hfc_image_row(tex, ty))[tx];
  return INK_BLACK + (PAPER_WHITE - INK_BLACK) * (v / 255.0);
}

/* Pixels [x0, x1) x [y0, y1) that the board (with its margin) can cover: the bounding box of
 * its four outer corners' projections, as a plane quadrilateral wholly in front of the camera
 * projects onto their convex hull; the whole image when a corner is not in front. Samples
 * outside it miss the board, so the image is the same as from a full sweep, only faster. */
static void board_bbox(const board_spec *s, const hfc_synth_camera *c, const double Rp[9],
                       const double tp[3], int *x0, int *x1, int *y0, int *y1) {
  double m = s->margin, bw = s->squares_x * s->square + m, bh = s->squares_y * s->square + m;
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  *x0 = 0, *x1 = c->width, *y0 = 0, *y1 = c->height;
  for (int q = 0; q < 4; q++) {
    double X = q & 1 ? bw : -m, Y = q & 2 ? bh : -m, p[3];
    for (int i = 0; i < 3; i++) p[i] = Rp[3 * i] * X + Rp[3 * i + 1] * Y + tp[i];
    if (!(p[2] > 1e-6)) return;
    double u = c->fx * p[0] / p[2] + c->cx, v = c->fy * p[1] / p[2] + c->cy;
    lo[0] = fmin(lo[0], u), hi[0] = fmax(hi[0], u), lo[1] = fmin(lo[1], v), hi[1] = fmax(hi[1], v);
  }
  *x0 = (int)fmax(0.0, fmin((double)c->width, floor(lo[0]) - 1));
  *x1 = (int)fmax(0.0, fmin((double)c->width, ceil(hi[0]) + 2));
  *y0 = (int)fmax(0.0, fmin((double)c->height, floor(lo[1]) - 1));
  *y1 = (int)fmax(0.0, fmin((double)c->height, ceil(hi[1]) + 2));
}

static int render_item(void *ctx, int item) {
  const board_job *J = ctx;
  const hfc_synth_opts *o = J->o;
  int b = item / o->n_cameras, k = item % o->n_cameras;
  const hfc_synth_camera *c = &J->cams[k];
  const board_pose *P = &J->poses[b];
  int rc = HFC_OK;
  hfc_image *img = NULL;
  char path[4200];
  HFC_CHECK_GOTO(rc, hfc__backdrop_render(&J->backdrops[k], NULL, &img), out);
  /* Board in camera coordinates: R' = R_c R_wb, t' = R_c t_wb + t_c; plane normal = R'[:, 2]. */
  double Rp[9], tp[3], nrm[3];
  matmul3(c->R, P->R, Rp);
  for (int i = 0; i < 3; i++)
    tp[i] = c->R[3 * i] * P->t[0] + c->R[3 * i + 1] * P->t[1] + c->R[3 * i + 2] * P->t[2] + c->t[i];
  for (int i = 0; i < 3; i++) nrm[i] = Rp[3 * i + 2];
  double nt = nrm[0] * tp[0] + nrm[1] * tp[1] + nrm[2] * tp[2];
  /* Lambertian shade of the board under the studio's key light (from above). */
  double Lw[3] = {0.2, 0.95, 0.25}, nw[3] = {P->R[2], P->R[5], P->R[8]};
  double ln = sqrt(Lw[0] * Lw[0] + Lw[1] * Lw[1] + Lw[2] * Lw[2]);
  double shade = 0.72 + 0.28 * fabs(nw[0] * Lw[0] + nw[1] * Lw[1] + nw[2] * Lw[2]) / ln;
  int S = o->ssaa, x0, x1, y0, y1;
  board_bbox(J->spec, c, Rp, tp, &x0, &x1, &y0, &y1);
  float *px = img->data;
  for (int y = y0; y < y1; y++)
    for (int x = x0; x < x1; x++) {
      double acc = 0;
      int hits = 0;
      for (int sy = 0; sy < S; sy++)
        for (int sx = 0; sx < S; sx++) {
          double d[3] = {(x + (sx + 0.5) / S - c->cx) / c->fx, (y + (sy + 0.5) / S - c->cy) / c->fy,
                         1.0};
          double nd = nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2];
          if (fabs(nd) < 1e-12) continue;
          double s = nt / nd;
          if (s <= 0) continue;
          double q[3] = {s * d[0] - tp[0], s * d[1] - tp[1], s * d[2] - tp[2]};
          double X = Rp[0] * q[0] + Rp[3] * q[1] + Rp[6] * q[2];
          double Y = Rp[1] * q[0] + Rp[4] * q[1] + Rp[7] * q[2];
          double a = board_albedo(J->spec, J->texture, X, Y);
          if (a < 0) continue;
          /* nd > 0: the camera looks along +z of the board, at its printed side. */
          acc += (nd > 0 ? a : BACK_GREY) * shade;
          hits++;
        }
      if (!hits) continue;
      float *p = px + ((size_t)y * c->width + x) * 3;
      double cover = (double)hits / (S * S), v = acc / hits;
      for (int ch = 0; ch < 3; ch++) p[ch] = (float)(cover * v + (1 - cover) * p[ch]);
    }
  HFC_CHECK_GOTO(rc, hfc__defects_apply(img, o->blur, o->noise,
                                        hfc__hash(o->seed, HFC__TAG_BOARD, 100, (uint64_t)b), k, b),
                 out);
  HFC_CHECK_GOTO(rc, hfc__cam_frame_path(path, sizeof path, J->dir, "images", k, b, ".png"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc__write_rgb(path, img, o->jpeg_quality), out);
out:
  hfc_image_free(img);
  return rc;
}

/* Cameras that see every inner corner of the board from the front. */
static cJSON *visible_cameras(const board_job *J, const board_pose *P) {
  const board_spec *s = J->spec;
  cJSON *arr = cJSON_CreateArray();
  for (int k = 0; arr && k < J->o->n_cameras; k++) {
    const hfc_synth_camera *c = &J->cams[k];
    int ok = 1;
    double nw[3] = {P->R[2], P->R[5], P->R[8]}, C[3];
    cam_centre(c, C);
    double v[3] = {P->t[0] - C[0], P->t[1] - C[1], P->t[2] - C[2]};
    if (v[0] * nw[0] + v[1] * nw[1] + v[2] * nw[2] <= 0) ok = 0;
    for (int j = 1; ok && j < s->squares_y; j++)
      for (int i = 1; ok && i < s->squares_x; i++) {
        double Xb[3] = {i * s->square, j * s->square, 0}, Xw[3], uv[2];
        for (int r = 0; r < 3; r++)
          Xw[r] = P->R[3 * r] * Xb[0] + P->R[3 * r + 1] * Xb[1] + P->t[r];
        if (hfc_synth_camera_project(c, Xw, uv) || uv[0] < 0 || uv[1] < 0 || uv[0] > c->width ||
            uv[1] > c->height)
          ok = 0;
      }
    if (ok) cJSON_AddItemToArray(arr, cJSON_CreateNumber(k));
  }
  return arr;
}

static int write_board_json(const board_job *J, int kind) {
  const board_spec *s = J->spec;
  int rc = HFC_OK;
  char path[4200], *text = NULL;
  cJSON *root = cJSON_CreateObject(), *frames = NULL;
  if (!root) return hfc_error_set(HFC_ENOMEM, "synth: out of memory");
  cJSON_AddStringToObject(root, "type", kind == BOARD_CHESS ? "chessboard" : "charuco");
  cJSON_AddNumberToObject(root, "squares_x", s->squares_x);
  cJSON_AddNumberToObject(root, "squares_y", s->squares_y);
  cJSON_AddNumberToObject(root, "inner_corners_x", s->squares_x - 1);
  cJSON_AddNumberToObject(root, "inner_corners_y", s->squares_y - 1);
  cJSON_AddNumberToObject(root, "square_size", s->square);
  cJSON_AddNumberToObject(root, "margin", s->margin);
  if (kind == BOARD_CHARUCO) {
    cJSON_AddNumberToObject(root, "marker_size", s->square * s->marker_ratio);
    cJSON_AddStringToObject(root, "dictionary", "DICT_5X5_100");
  }
  cJSON_AddStringToObject(root, "board_frame",
                          "origin at the outer top-left corner of the squares, x right, y down, "
                          "z into the board; inner corner (i, j) at ((i+1) s, (j+1) s, 0)");
  cJSON_AddStringToObject(root, "pose", "X_world = R X_board + t (R row-major)");
  frames = cJSON_AddArrayToObject(root, "frames");
  for (int b = 0; frames && b < J->o->n_board_frames; b++) {
    const board_pose *P = &J->poses[b];
    cJSON *f = cJSON_CreateObject();
    if (!f) break;
    cJSON_AddItemToArray(frames, f);
    cJSON_AddNumberToObject(f, "frame", b);
    cJSON_AddNumberToObject(f, "facing_camera", P->facing_camera);
    cJSON_AddItemToObject(f, "R", cJSON_CreateDoubleArray(P->R, 9));
    cJSON_AddItemToObject(f, "t", cJSON_CreateDoubleArray(P->t, 3));
    cJSON_AddItemToObject(f, "cameras_seeing_all_corners", visible_cameras(J, P));
  }
  text = cJSON_PrintUnformatted(root);
  if (!text) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, J->dir, "gt/board.json"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  size_t n = strlen(text);
  text[n] = '\n'; /* cJSON's terminator becomes the final newline */
  rc = hfc_atomic_write_buffer(path, text, n + 1);
out:
  free(text);
  cJSON_Delete(root);
  return rc;
}

int hfc__boards_render(const hfc_synth_opts *o, const hfc_synth_camera *cams,
                       const hfc__backdrop *backdrops, const double target[3]) {
  if (o->n_board_frames <= 0) return HFC_OK;
  int rc = HFC_OK;
  board_pose *poses = NULL;
  hfc_image *tex = NULL;
  HFC_NEW_ARRAY(poses, (size_t)o->n_board_frames);
  if (!poses) return HFC_ENOMEM;
  for (int kind = 0; kind < N_BOARD_KINDS; kind++) {
    board_job J = {o, cams, backdrops, &SPECS[kind], NULL, poses, ""};
    if (kind == BOARD_CHARUCO) {
      HFC_CHECK_GOTO(rc,
                     hfc_aruco_charuco_texture(SPECS[kind].squares_x, SPECS[kind].squares_y,
                                               SPECS[kind].marker_ratio, SPECS[kind].dict,
                                               CHARUCO_PPS, &tex),
                     out);
      J.texture = tex;
    }
    int n = snprintf(J.dir, sizeof J.dir, "%s/boards/%s", o->out_dir, SPECS[kind].name);
    if (n < 0 || (size_t)n >= sizeof J.dir)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: path too long", o->out_dir);
    make_poses(o, cams, &SPECS[kind], kind, target, poses);
    HFC_CHECK_GOTO(rc, hfc__write_calib(J.dir, cams, o->n_cameras, o->n_board_frames), out);
    HFC_CHECK_GOTO(rc, hfc__parallel_items(o->n_board_frames * o->n_cameras, render_item, &J), out);
    HFC_CHECK_GOTO(rc, write_board_json(&J, kind), out);
    hfc_image_free(tex);
    tex = NULL;
  }
out:
  hfc_image_free(tex);
  free(poses);
  return rc;
}
