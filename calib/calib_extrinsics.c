/* hfc-calib extrinsics: all camera poses of a rig from synchronised board views (PnP, pose graph,
 * Ceres bundle adjustment; libcommon/calib/hfc_extrinsics.h). */
#include <dirent.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "calib/hfc_board.h"
#include "calib/hfc_calib_report.h"
#include "calib/hfc_extrinsics.h"
#include "calib_cmds.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "shim/hfc_aruco_shim.h"

enum { PAT_CHESSBOARD = 0, PAT_CHARUCO = 1 };
enum { LOSS_HUBER = 0, LOSS_CAUCHY = 1, LOSS_NONE = 2 };

static struct cmdline {
  int pattern, cols, rows, refine, refine_pp, refine_dist, loss, world_board, floor, min_corners;
  double square, marker, loss_scale, inlier_px;
  const char *intrinsics, *out, *detections;
} cl = {PAT_CHESSBOARD, 0, 0, 0, 0, 0, LOSS_HUBER, -1, -1, 6, 0, 0, 1.0, 3.0, NULL, NULL, NULL};

static const hfc_opt OPTS[] = {
    {"pattern", 0, HFC_OPT_CHOICE, &cl.pattern, "KIND", "board kind (default chessboard)",
     "chessboard|charuco", 0, 0},
    {"cols", 0, HFC_OPT_INT, &cl.cols, "N", "inner corners along the board's x (required)", NULL,
     2, HFC_BOARD_MAX_SIDE},
    {"rows", 0, HFC_OPT_INT, &cl.rows, "M", "inner corners along the board's y (required)", NULL,
     2, HFC_BOARD_MAX_SIDE},
    {"square", 0, HFC_OPT_DOUBLE, &cl.square, "METRES", "square side (required)", NULL, 1e-4,
     10},
    {"marker", 0, HFC_OPT_DOUBLE, &cl.marker, "METRES",
     "ChArUco marker side (default 0.75 x square); dictionary DICT_5X5_100", NULL, 1e-5, 10},
    {"intrinsics", 'i', HFC_OPT_STRING, &cl.intrinsics, "DIR",
     "intrinsics: intri.yml, a COLMAP model, or DIR/camXX/{intri.yml|cameras.txt} (required)",
     NULL, 0, 0},
    {"refine-intrinsics", 0, HFC_OPT_FLAG, &cl.refine, NULL,
     "refine fx, fy in the bundle adjustment (default: fixed)", NULL, 0, 0},
    {"refine-principal", 0, HFC_OPT_FLAG, &cl.refine_pp, NULL,
     "refine cx, cy too (weakly constrained by a narrow field of view)", NULL, 0, 0},
    {"refine-distortion", 0, HFC_OPT_FLAG, &cl.refine_dist, NULL,
     "refine k1, k2, p1, p2, k3 as well", NULL, 0, 0},
    {"world-board", 0, HFC_OPT_INT, &cl.world_board, "F",
     "world = board frame of frame F (default: the reference camera's frame)", NULL, 0, 1e9},
    {"floor", 0, HFC_OPT_INT, &cl.floor, "F",
     "the board of frame F lies on the floor: origin at corner 0, X = board x, Z up", NULL, 0,
     1e9},
    {"loss", 0, HFC_OPT_CHOICE, &cl.loss, "KIND", "robust loss (default huber)",
     "huber|cauchy|none", 0, 0},
    {"loss-scale", 0, HFC_OPT_DOUBLE, &cl.loss_scale, "PX", "robust loss scale (default 1)",
     NULL, 1e-3, 1e3},
    {"inlier-px", 0, HFC_OPT_DOUBLE, &cl.inlier_px, "PX",
     "residual counted as an inlier in the inlier RMS (default 3)", NULL, 1e-3, 1e3},
    {"min-corners", 0, HFC_OPT_INT, &cl.min_corners, "N",
     "views with fewer corners are ignored (default 6)", NULL, 4, 1e6},
    {"detections", 0, HFC_OPT_STRING, &cl.detections, "CSV",
     "board corners from CSV (residuals.csv columns: camera,frame,corner_id,u_obs,v_obs,...; "
     "COLMAP pixels) instead of detecting them in BOARD_DIR",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cl.out, "DIR", "output folder (required)", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-calib extrinsics",
    "all camera poses from synchronised board views (PnP, pose graph, Ceres bundle adjustment)",
    "hfc-calib extrinsics --pattern chessboard|charuco --cols N --rows M --square METRES "
    "--intrinsics DIR [options] -o OUT_DIR BOARD_DIR\n"
    "       hfc-calib extrinsics ... --detections residuals.csv -o OUT_DIR",
    "BOARD_DIR holds images/camXX/NNNNNN.png: every camera folder under images/ is a camera,\n"
    "and files with the same frame number were taken at the same time. The board is detected\n"
    "in every image (calib/hfc_board.h: the same corner gets the same id in every camera;\n"
    "chessboards need cols + rows odd). Each camera's intrinsics come from --intrinsics (COLMAP\n"
    "pixel convention inside, OpenCV's in YAML). Every camera must share board frames, directly\n"
    "or through others, with the rest; one that does not is named and refused.\n"
    "Writes OUT_DIR/cameras.txt, images.txt (one image per camera, NAME = camera), points3D.txt\n"
    "(empty), intri.yml, extri.yml and residuals.csv, each atomically, in metres; nothing when\n"
    "an input is bad. Prints the RMS and each camera's RMS.\n"
    "--detections reads the corners (of another detector, or an earlier run's residuals.csv,\n"
    "edited) instead of images; the image sizes then come from the intrinsics.",
    "hfc-calib extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10 \\\n"
    "      --intrinsics calib_intr --world-board 0 -o calib boards/chessboard",
    OPTS,
    0,
    1};

/* ---- the board folder ---- */

typedef struct input {
  char **cams;   /* owned names, sorted */
  size_t n_cams;
  long *frames;  /* owned frame numbers, sorted, unique */
  size_t n_frames;
  hfc_intrinsics *K; /* owned, COLMAP convention */
  int *width, *height;
  hfc_board_detection *det; /* n_cams * n_frames */
  char **paths;             /* n_cams * n_frames, NULL where the image is missing */
} input;

static void input_free(input *in) {
  for (size_t i = 0; i < in->n_cams; i++) free(in->cams[i]);
  if (in->det)
    for (size_t i = 0; i < in->n_cams * in->n_frames; i++) hfc_board_detection_free(&in->det[i]);
  if (in->paths)
    for (size_t i = 0; i < in->n_cams * in->n_frames; i++) free(in->paths[i]);
  free(in->cams);
  free(in->frames);
  free(in->K);
  free(in->width);
  free(in->height);
  free(in->det);
  free(in->paths);
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}
static int cmp_long(const void *a, const void *b) {
  long x = *(const long *)a, y = *(const long *)b;
  return (x > y) - (x < y);
}
static int is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}
/* "000012.png" -> 12; -1 for other names. */
static long frame_of_name(const char *name) {
  size_t n = strlen(name);
  if (n < 5 || strcmp(name + n - 4, ".png") != 0) return -1;
  long f = 0;
  for (size_t i = 0; i + 4 < n; i++) {
    if (name[i] < '0' || name[i] > '9' || i > 9) return -1;
    f = f * 10 + (name[i] - '0');
  }
  return f;
}

static int push_str(char ***arr, size_t *n, size_t *cap, const char *s) {
  if (*n == *cap) {
    size_t nc = *cap ? 2 * *cap : 16;
    char **a = hfc_realloc_array(*arr, nc, sizeof *a);
    if (!a) return HFC_ENOMEM;
    *arr = a, *cap = nc;
  }
  if (!((*arr)[*n] = hfc_strdup(s))) return HFC_ENOMEM;
  (*n)++;
  return 0;
}

static int push_frame(input *in, size_t *cap, long f) {
  if (in->n_frames == *cap) {
    size_t nc = *cap ? 2 * *cap : 64;
    long *a = hfc_realloc_array(in->frames, nc, sizeof *a);
    if (!a) return HFC_ENOMEM;
    in->frames = a, *cap = nc;
  }
  in->frames[in->n_frames++] = f;
  return 0;
}

static void sort_unique_frames(input *in) {
  qsort(in->frames, in->n_frames, sizeof *in->frames, cmp_long);
  size_t m = 0;
  for (size_t i = 0; i < in->n_frames; i++)
    if (m == 0 || in->frames[m - 1] != in->frames[i]) in->frames[m++] = in->frames[i];
  in->n_frames = m;
}

static int list_board_dir(const char *dir, input *in) {
  char images[4200], camdir[4400];
  snprintf(images, sizeof images, "%s/images", dir);
  HFC_RETURN_ERROR_IF(!is_dir(dir), HFC_ENOENT, "%s: no such folder", dir);
  DIR *d = opendir(images);
  HFC_RETURN_ERROR_IF(!d, HFC_ENOENT, "%s: no such folder (a board sequence holds "
                                      "images/camXX/NNNNNN.png)", images);
  size_t cap = 0, fcap = 0;
  int rc = 0;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    snprintf(camdir, sizeof camdir, "%s/%s", images, e->d_name);
    if (!is_dir(camdir)) continue;
    if ((rc = push_str(&in->cams, &in->n_cams, &cap, e->d_name)) < 0) break;
  }
  closedir(d);
  if (rc < 0) return rc;
  HFC_RETURN_ERROR_IF(in->n_cams == 0, HFC_ENOENT, "%s: no camera folders", images);
  qsort(in->cams, in->n_cams, sizeof *in->cams, cmp_str);
  for (size_t c = 0; c < in->n_cams; c++) {
    snprintf(camdir, sizeof camdir, "%s/%s", images, in->cams[c]);
    d = opendir(camdir);
    HFC_RETURN_ERROR_IF(!d, HFC_EIO, "%s: cannot open the folder", camdir);
    size_t found = 0;
    while ((e = readdir(d))) {
      long f = frame_of_name(e->d_name);
      if (f < 0) continue;
      found++;
      if (push_frame(in, &fcap, f) < 0) {
        closedir(d);
        return HFC_ENOMEM;
      }
    }
    closedir(d);
    HFC_RETURN_ERROR_IF(!found, HFC_ENOENT, "%s: no NNNNNN.png images", camdir);
  }
  sort_unique_frames(in);
  return 0;
}

/* --detections: cameras, frames and corners from a residuals.csv-style file instead of a board
 * folder (the same views, so the same problem as detection would have built). */
static int cmp_res(const void *a, const void *b) {
  const hfc_calib_residual *x = a, *y = b;
  int c = strcmp(x->camera, y->camera);
  if (c) return c;
  if (x->frame != y->frame) return (x->frame > y->frame) - (x->frame < y->frame);
  return (x->corner_id > y->corner_id) - (x->corner_id < y->corner_id);
}

static int list_detections(const char *path, hfc_calib_residual **rows, size_t *n_rows,
                           input *in) {
  size_t cap = 0, fcap = 0, n;
  HFC_FORWARD_IF_ERROR(hfc_calib_residuals_read(path, rows, n_rows));
  n = *n_rows;
  HFC_RETURN_ERROR_IF(n == 0, HFC_ENOENT, "%s: no corners", path);
  qsort(*rows, n, sizeof **rows, cmp_res);
  for (size_t i = 0; i < n; i++) {
    const hfc_calib_residual *r = &(*rows)[i];
    HFC_RETURN_ERROR_IF(r->frame < 0, HFC_ERANGE, "%s: %s: negative frame %ld", path, r->camera,
                        r->frame);
    if (i > 0 && cmp_res(r, r - 1) == 0)
      return hfc_error_set(HFC_EFORMAT, "%s: %s frame %ld: corner %d twice", path, r->camera,
                           r->frame, r->corner_id);
    if (i == 0 || strcmp(r->camera, r[-1].camera))
      HFC_FORWARD_IF_ERROR(push_str(&in->cams, &in->n_cams, &cap, r->camera));
    HFC_FORWARD_IF_ERROR(push_frame(in, &fcap, r->frame));
  }
  sort_unique_frames(in);
  return 0;
}

/* Fills in->det from the sorted rows (one run of rows per camera and frame). */
static int detections_from_rows(const char *path, const hfc_calib_residual *rows, size_t n,
                                int n_points, input *in) {
  size_t nf = in->n_frames;
  for (size_t i = 0, j; i < n; i = j) {
    for (j = i + 1;
         j < n && strcmp(rows[j].camera, rows[i].camera) == 0 && rows[j].frame == rows[i].frame;
         j++) {
    }
    char **cam = bsearch(&(const char *){rows[i].camera}, in->cams, in->n_cams,
                         sizeof *in->cams, cmp_str);
    long *fr = bsearch(&rows[i].frame, in->frames, nf, sizeof *in->frames, cmp_long);
    size_t c = (size_t)(cam - in->cams);
    hfc_board_detection *d = &in->det[c * nf + (size_t)(fr - in->frames)];
    HFC_NEW_ARRAY(d->ids, j - i);
    HFC_NEW_ARRAY(d->uv, 2 * (j - i));
    if (!d->ids || !d->uv) return HFC_ENOMEM;
    for (size_t k = i; k < j; k++) {
      const hfc_calib_residual *r = &rows[k];
      HFC_RETURN_ERROR_IF(r->corner_id < 0 || r->corner_id >= n_points, HFC_ERANGE,
                          "%s: %s frame %ld: corner %d is not on the board (0..%d)", path,
                          r->camera, r->frame, r->corner_id, n_points - 1);
      HFC_RETURN_ERROR_IF(in->width[c] > 0 &&
                              (r->u_obs < 0 || r->v_obs < 0 || r->u_obs > in->width[c] ||
                               r->v_obs > in->height[c]),
                          HFC_ERANGE, "%s: %s frame %ld: corner %d at (%g, %g) is outside the %dx%d image",
                          path, r->camera, r->frame, r->corner_id, r->u_obs, r->v_obs,
                          in->width[c], in->height[c]);
      d->ids[d->n] = r->corner_id;
      d->uv[2 * d->n] = r->u_obs;
      d->uv[2 * d->n + 1] = r->v_obs;
      d->n++;
    }
    d->width = in->width[c], d->height = in->height[c];
  }
  return 0;
}

/* ---- intrinsics ---- */

static int intr_from_yaml(const char *path, const char *cam, int need_name, hfc_intrinsics *K,
                          int *w, int *h) {
  hfc_camyaml_set *s = NULL;
  HFC_FORWARD_IF_ERROR(hfc_camyaml_read(path, NULL, &s));
  long k = -1;
  for (size_t i = 0; i < s->n_cameras; i++)
    if (strcmp(s->cameras[i].name, cam) == 0) k = (long)i;
  if (k < 0 && !need_name && s->n_cameras == 1) k = 0;
  if (k < 0) {
    hfc_camyaml_free(s);
    return hfc_error_set(HFC_ENOENT, "%s: no camera \"%s\" in names", path, cam);
  }
  *K = s->cameras[k].K;
  K->cx += 0.5, K->cy += 0.5; /* OpenCV -> COLMAP pixel convention */
  *w = s->cameras[k].width, *h = s->cameras[k].height;
  hfc_camyaml_free(s);
  return 0;
}

static int intr_from_cameras_txt(const char *path, hfc_intrinsics *K, int *w, int *h) {
  uint8_t *buf = NULL;
  size_t n = 0;
  hfc_colmap_model *m = NULL;
  int rc = 0;
  HFC_CHECK_GOTO(rc, hfc_file_read_all(path, HFC_COLMAP_MAX_LINE, &buf, &n), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, buf, n, path), out);
  if (m->n_cameras != 1)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: %zu cameras, expected the one of this camera",
                  path, m->n_cameras);
  HFC_CHECK_GOTO(rc, hfc_camera_get_intrinsics(&m->cameras[0].cam, path, K), out);
  *w = m->cameras[0].cam.width, *h = m->cameras[0].cam.height;
out:
  free(buf);
  hfc_colmap_model_free(m);
  return rc;
}

/* First path component of a COLMAP image name, without extension: "cam01/000000.png" and
 * "cam01.png" both name camera cam01. */
static void camera_of_image(const char *name, char *buf, size_t cap) {
  size_t n = strcspn(name, "/");
  if (name[n] != '/') n = strcspn(name, ".");
  if (n >= cap) n = cap - 1;
  memcpy(buf, name, n);
  buf[n] = 0;
}

static int load_intrinsics(const char *dir, input *in) {
  char path[4400];
  HFC_RETURN_ERROR_IF(!is_dir(dir), HFC_ENOENT, "%s: no such folder", dir);
  if (hfc_camyaml_detect(dir)) {
    snprintf(path, sizeof path, "%s/intri.yml", dir);
    for (size_t c = 0; c < in->n_cams; c++)
      HFC_FORWARD_IF_ERROR(intr_from_yaml(path, in->cams[c], 1, &in->K[c], &in->width[c],
                                          &in->height[c]));
    return 0;
  }
  if (hfc_colmap_detect(dir) > 0) {
    hfc_colmap_model *m = NULL;
    HFC_FORWARD_IF_ERROR(hfc_colmap_read(dir, &m));
    int rc = 0;
    for (size_t c = 0; c < in->n_cams && rc == 0; c++) {
      long cam = -1;
      for (size_t i = 0; i < m->n_images && cam < 0; i++) {
        char nm[256];
        camera_of_image(m->images[i].name, nm, sizeof nm);
        if (strcmp(nm, in->cams[c]) == 0) cam = hfc_colmap_find_camera(m, m->images[i].camera_id);
      }
      if (cam < 0) {
        rc = hfc_error_set(HFC_ENOENT, "%s: no image of camera %s in the COLMAP model", dir,
                           in->cams[c]);
        break;
      }
      rc = hfc_camera_get_intrinsics(&m->cameras[cam].cam, dir, &in->K[c]);
      in->width[c] = m->cameras[cam].cam.width;
      in->height[c] = m->cameras[cam].cam.height;
    }
    hfc_colmap_model_free(m);
    return rc;
  }
  hfc_error_clear();
  for (size_t c = 0; c < in->n_cams; c++) {
    snprintf(path, sizeof path, "%s/%s/intri.yml", dir, in->cams[c]);
    if (hfc_path_exists(path)) {
      HFC_FORWARD_IF_ERROR(
          intr_from_yaml(path, in->cams[c], 0, &in->K[c], &in->width[c], &in->height[c]));
      continue;
    }
    snprintf(path, sizeof path, "%s/%s/cameras.txt", dir, in->cams[c]);
    if (hfc_path_exists(path)) {
      HFC_FORWARD_IF_ERROR(intr_from_cameras_txt(path, &in->K[c], &in->width[c], &in->height[c]));
      continue;
    }
    return hfc_error_set(HFC_ENOENT,
                         "%s/%s/intri.yml: no such file (nor cameras.txt there, nor %s/intri.yml "
                         "or a COLMAP model) for camera %s",
                         dir, in->cams[c], dir, in->cams[c]);
  }
  return 0;
}

/* ---- detection ---- */

typedef struct detect_ctx {
  input *in;
  const hfc_board *board;
} detect_ctx;

static int detect_one(void *vctx, int i) {
  detect_ctx *ctx = vctx;
  input *in = ctx->in;
  size_t c = (size_t)i / in->n_frames;
  if (!in->paths[i]) return 0;
  HFC_FORWARD_IF_ERROR(hfc_board_detect_file(ctx->board, in->paths[i], &in->det[i]));
  hfc_board_detection *d = &in->det[i];
  if (in->width[c] > 0 && (d->width != in->width[c] || d->height != in->height[c]))
    return hfc_error_set(HFC_EMISMATCH, "%s: %dx%d, but the intrinsics of %s are for %dx%d",
                         in->paths[i], d->width, d->height, in->cams[c], in->width[c],
                         in->height[c]);
  return 0;
}

/* ---- output ---- */

static int append(char **buf, size_t *n, size_t *cap, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int append(char **buf, size_t *n, size_t *cap, const char *fmt, ...) {
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(*buf ? *buf + *n : NULL, *buf ? *cap - *n : 0, fmt, ap);
    va_end(ap);
    if (w < 0) return hfc_error_set(HFC_EINTERNAL, "formatting failed");
    if (*buf && (size_t)w < *cap - *n) {
      *n += (size_t)w;
      return 0;
    }
    size_t nc = (*cap ? 2 * *cap : 1 << 16) + (size_t)w;
    char *b = hfc_realloc_array(*buf, nc, 1);
    if (!b) return HFC_ENOMEM;
    *buf = b, *cap = nc;
  }
}

static int write_outputs(const input *in, const hfc_extr_result *r, const char *out) {
  int rc = 0;
  hfc_colmap_model *m = NULL;
  hfc_camyaml_set set = {0, NULL};
  char *cam_txt = NULL, *img_txt = NULL, *pts_txt = NULL, *intri = NULL, *extri = NULL,
       *csv = NULL;
  size_t n_cam = 0, n_img = 0, n_pts = 0, n_intri = 0, n_extri = 0, n_csv = 0, cap_csv = 0;
  char path[4400];

  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  HFC_NEW_ZEROED(m->cameras, in->n_cams);
  HFC_NEW_ZEROED(m->images, in->n_cams);
  HFC_NEW_ZEROED(set.cameras, in->n_cams);
  if (!m->cameras || !m->images || !set.cameras) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t c = 0; c < in->n_cams; c++) {
    hfc_colmap_camera *mc = &m->cameras[m->n_cameras++];
    mc->camera_id = (uint32_t)(c + 1);
    HFC_CHECK_GOTO(rc, hfc_camera_from_intrinsics(&r->K[c], in->width[c], in->height[c], -1,
                                                  in->cams[c], &mc->cam),
                   out);
    hfc_colmap_image *mi = &m->images[m->n_images++];
    mi->image_id = (uint32_t)(c + 1);
    mi->camera_id = (uint32_t)(c + 1);
    hfc_rot_matrix_to_quat(r->R[c], mi->qvec);
    memcpy(mi->tvec, r->t[c], sizeof mi->tvec);
    if (!(mi->name = hfc_strdup(in->cams[c]))) {
      rc = HFC_ENOMEM;
      goto out;
    }
    hfc_camyaml_camera *yc = &set.cameras[set.n_cameras++];
    if (!(yc->name = hfc_strdup(in->cams[c]))) {
      rc = HFC_ENOMEM;
      goto out;
    }
    yc->K = r->K[c];
    yc->K.cx -= 0.5, yc->K.cy -= 0.5; /* COLMAP -> OpenCV pixel convention */
    yc->width = in->width[c], yc->height = in->height[c];
    yc->has_pose = 1;
    memcpy(yc->R, r->R[c], sizeof yc->R);
    memcpy(yc->t, r->t[c], sizeof yc->t);
  }
  /* Format everything first, so that a failure leaves OUT_DIR as it was. */
  HFC_CHECK_GOTO(rc, hfc_colmap_model_check(m, out), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_serialize(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, &cam_txt, &n_cam),
                 out);
  HFC_CHECK_GOTO(rc, hfc_colmap_serialize(m, HFC_COLMAP_IMAGES, HFC_COLMAP_TEXT, &img_txt, &n_img),
                 out);
  HFC_CHECK_GOTO(rc,
                 hfc_colmap_serialize(m, HFC_COLMAP_POINTS3D, HFC_COLMAP_TEXT, &pts_txt, &n_pts),
                 out);
  HFC_CHECK_GOTO(rc, hfc_camyaml_check(&set, out), out);
  HFC_CHECK_GOTO(rc, hfc_camyaml_serialize(&set, &intri, &n_intri, &extri, &n_extri), out);
  HFC_CHECK_GOTO(rc,
                 append(&csv, &n_csv, &cap_csv, "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\n"),
                 out);
  for (size_t i = 0; i < r->n_residuals; i++) {
    const hfc_extr_residual *e = &r->residuals[i];
    HFC_CHECK_GOTO(rc,
                   append(&csv, &n_csv, &cap_csv, "%s,%ld,%d,%.6f,%.6f,%.6f,%.6f\n",
                          in->cams[e->camera], in->frames[e->frame], e->corner_id, e->uv_obs[0],
                          e->uv_obs[1], e->uv_proj[0], e->uv_proj[1]),
                   out);
  }
  if (hfc_path_exists(out) && !is_dir(out))
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: exists and is not a folder", out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(out), out);
  {
    const char *names[6] = {"cameras.txt", "images.txt", "points3D.txt",
                            "intri.yml",   "extri.yml",  "residuals.csv"};
    const char *bufs[6] = {cam_txt, img_txt, pts_txt, intri, extri, csv};
    size_t lens[6] = {n_cam, n_img, n_pts, n_intri, n_extri, n_csv};
    for (int k = 0; k < 6; k++) {
      HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, out, names[k]), out);
      HFC_CHECK_GOTO(rc, hfc_atomic_write_buffer(path, bufs[k], lens[k]), out);
    }
  }
out:
  hfc_colmap_model_free(m);
  for (size_t c = 0; c < set.n_cameras; c++) free(set.cameras[c].name);
  free(set.cameras);
  free(cam_txt);
  free(img_txt);
  free(pts_txt);
  free(intri);
  free(extri);
  free(csv);
  return rc;
}

/* ---- main ---- */

/* dir: the board folder, or NULL with --detections (then dir names that file in messages). */
static int run(const char *dir, int *exit_code) {
  int rc = 0;
  input in;
  memset(&in, 0, sizeof in);
  hfc_calib_residual *rows = NULL;
  size_t n_rows = 0;
  hfc_extr_view *views = NULL;
  double *xyz = NULL;
  hfc_extr_result *res = NULL;
  hfc_board board =
      cl.pattern == PAT_CHARUCO
          ? hfc_board_charuco(cl.cols, cl.rows, cl.square,
                              cl.marker > 0 ? cl.marker : 0.75 * cl.square, HFC_ARUCO_DICT_5X5_100)
          : hfc_board_chessboard(cl.cols, cl.rows, cl.square);
  HFC_CHECK_GOTO(rc, hfc_board_check(&board, "--pattern"), out);
  if (cl.detections) {
    dir = cl.detections;
    HFC_CHECK_GOTO(rc, list_detections(dir, &rows, &n_rows, &in), out);
  } else {
    HFC_CHECK_GOTO(rc, list_board_dir(dir, &in), out);
  }
  size_t nc = in.n_cams, nf = in.n_frames;
  HFC_NEW_ZEROED(in.K, nc);
  HFC_NEW_ZEROED(in.width, nc);
  HFC_NEW_ZEROED(in.height, nc);
  HFC_NEW_ZEROED(in.det, nc * nf);
  HFC_NEW_ZEROED(in.paths, nc * nf);
  if (!in.K || !in.width || !in.height || !in.det || !in.paths) {
    rc = HFC_ENOMEM;
    goto out;
  }
  HFC_CHECK_GOTO(rc, load_intrinsics(cl.intrinsics, &in), out);
  long world_frame = cl.world_board >= 0 ? cl.world_board : cl.floor;
  size_t world_idx = 0;
  if (world_frame >= 0) {
    long *hit = bsearch(&world_frame, in.frames, nf, sizeof *in.frames, cmp_long);
    if (!hit)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: %s %ld: no image of that frame", dir,
                    cl.world_board >= 0 ? "--world-board" : "--floor", world_frame);
    world_idx = (size_t)(hit - in.frames);
  }
  if (cl.detections) {
    for (size_t c = 0; c < nc; c++)
      if (in.width[c] <= 0)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                      "%s: %s: --detections needs the image size in the intrinsics (COLMAP "
                      "cameras.txt, or W_/H_ in intri.yml)",
                      cl.intrinsics, in.cams[c]);
    HFC_CHECK_GOTO(rc,
                   detections_from_rows(dir, rows, n_rows, hfc_board_n_points(&board), &in), out);
  } else {
    for (size_t c = 0; c < nc; c++)
      for (size_t f = 0; f < nf; f++) {
        char p[4400];
        snprintf(p, sizeof p, "%s/images/%s/%06ld.png", dir, in.cams[c], in.frames[f]);
        if (!hfc_path_exists(p)) continue;
        if (!(in.paths[c * nf + f] = hfc_strdup(p))) {
          rc = HFC_ENOMEM;
          goto out;
        }
      }
    detect_ctx dctx = {&in, &board};
    if (hfc_cli_run_batch(&TOOL, "detecting", (int)(nc * nf), detect_one, &dctx) != 0) {
      *exit_code = 1; /* already printed */
      rc = 0;
      goto out;
    }
  }
  size_t n_views = 0;
  HFC_NEW_ARRAY(views, nc * nf + 1);
  int n_pts = hfc_board_n_points(&board);
  HFC_NEW_ARRAY(xyz, 3 * (size_t)n_pts);
  if (!views || !xyz) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (int k = 0; k < n_pts; k++) hfc_board_point(&board, k, xyz + 3 * k);
  size_t any = 0;
  for (size_t c = 0; c < nc; c++)
    for (size_t f = 0; f < nf; f++) {
      const hfc_board_detection *d = &in.det[c * nf + f];
      if (d->n <= 0) continue;
      views[n_views++] = (hfc_extr_view){c, f, (size_t)d->n, d->ids, d->uv};
      any++;
    }
  if (!any && !cl.detections)
    HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s/images: no board found in any image", dir);
  for (size_t c = 0; c < nc; c++)
    hfc_debug("%s: fx %.3f fy %.3f cx %.3f cy %.3f (%dx%d)", in.cams[c], in.K[c].fx, in.K[c].fy,
              in.K[c].cx, in.K[c].cy, in.width[c], in.height[c]);
  for (size_t c = 0; c < nc; c++)
    if (in.width[c] <= 0) /* YAML without W_/H_: the images' size */
      for (size_t f = 0; f < nf; f++)
        if (in.det[c * nf + f].width > 0) {
          in.width[c] = in.det[c * nf + f].width, in.height[c] = in.det[c * nf + f].height;
          break;
        }
  for (size_t c = 0; c < nc; c++)
    if (in.width[c] <= 0)
      HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s: no board found in any image of %s", dir,
                    in.cams[c]);

  hfc_extr_problem p = {nc,      (const char *const *)in.cams, in.K, nf, in.frames, n_views,
                        views,   (size_t)n_pts,                xyz};
  hfc_extr_opts o = hfc_extr_opts_default();
  o.loss = cl.loss == LOSS_HUBER ? HFC_EXTR_LOSS_HUBER
           : cl.loss == LOSS_CAUCHY ? HFC_EXTR_LOSS_CAUCHY
                                    : HFC_EXTR_LOSS_NONE;
  o.loss_scale = cl.loss_scale;
  o.refine_mask = (cl.refine ? HFC_EXTR_REFINE_FOCAL : 0) |
                  (cl.refine_pp ? HFC_EXTR_REFINE_CENTER : 0) |
                  (cl.refine_dist ? HFC_EXTR_REFINE_DIST : 0);
  o.world = cl.world_board >= 0 ? HFC_EXTR_WORLD_BOARD
            : cl.floor >= 0     ? HFC_EXTR_WORLD_FLOOR
                                : HFC_EXTR_WORLD_REFERENCE;
  o.world_frame = world_idx;
  o.min_corners = (size_t)cl.min_corners;
  o.inlier_px = cl.inlier_px;
  HFC_CHECK_GOTO(rc, hfc_extr_calibrate(&p, &o, &res), out);
  HFC_CHECK_GOTO(rc, write_outputs(&in, res, cl.out), out);
  if (hfc_log_get_level() >= HFC_LOG_INFO) {
    printf("%zu cameras, %zu frames, %zu views, %zu observations; reference camera %s\n", nc, nf,
           n_views, res->n_residuals, in.cams[res->reference_camera]);
    printf("RMS %.4f px (initial %.4f px); inlier RMS %.4f px over %zu of %zu (|r| <= %g px)\n",
           res->rms, res->init_rms, res->rms_inlier, res->n_inliers, res->n_residuals,
           cl.inlier_px);
    printf("bundle adjustment: %.3f s, %d iterations\n", res->ba_seconds, res->iterations);
    for (size_t c = 0; c < nc; c++) {
      double C[3];
      hfc_pose_center(res->R[c], res->t[c], C);
      printf("  %s: RMS %.4f px over %zu corners; fx %.3f fy %.3f cx %.3f cy %.3f; centre "
             "(%.4f, %.4f, %.4f) m\n",
             in.cams[c], res->camera_rms[c], res->camera_obs[c], res->K[c].fx, res->K[c].fy,
             res->K[c].cx, res->K[c].cy, C[0], C[1], C[2]);
    }
  }
out:
  free(rows);
  hfc_extr_result_free(res);
  free(views);
  free(xyz);
  input_free(&in);
  return rc;
}

int hfc_calib_cmd_extrinsics(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cl.cols || !cl.rows || !(cl.square > 0) || !cl.intrinsics || !cl.out) {
    hfc_error_set(HFC_EINVAL, "--cols, --rows, --square, --intrinsics and -o are required");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if (cl.world_board >= 0 && cl.floor >= 0) {
    hfc_error_set(HFC_EINVAL, "--world-board and --floor exclude each other");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if (cl.pattern == PAT_CHARUCO && cl.marker > 0 && cl.marker >= cl.square) {
    hfc_error_set(HFC_EINVAL, "--marker: %g is not smaller than --square %g", cl.marker,
                  cl.square);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if ((argi < argc) == (cl.detections != NULL)) {
    hfc_error_set(HFC_EINVAL, cl.detections ? "--detections replaces BOARD_DIR: give one of them"
                                            : "BOARD_DIR (or --detections CSV) is required");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  int exit_code = 0;
  rc = run(argi < argc ? argv[argi] : NULL, &exit_code);
  if (rc < 0) return hfc_cli_fail(&TOOL);
  return exit_code;
}
