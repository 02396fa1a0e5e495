/* COLMAP steps as argument vectors. Every step appends to WORK/colmap.log; a failed step's
 * message carries the log's last error line (hfc_colmap_exec). */
#include "calib/hfc_colmap_sfm.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "calib/hfc_colmap_run.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "io/hfc_image_io.h"

#define PATH_CAP 4096

void hfc_colmap_names_free(char **names, size_t n) {
  if (!names) return;
  for (size_t i = 0; i < n; i++) free(names[i]);
  free(names);
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

static int is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

/* Appends the entries of dir (prefix "" or "camXX/") to the list. */
static int list_dir(const char *root, const char *sub, char ***names, size_t *n, size_t *cap,
                    int *n_files, int *n_dirs) {
  char path[PATH_CAP];
  int rc = HFC_OK;
  if (sub)
    HFC_FORWARD_IF_ERROR(hfc_path_join(path, sizeof path, root, sub));
  else
    snprintf(path, sizeof path, "%s", root);
  DIR *d = opendir(path);
  if (!d) return hfc_error_set(HFC_EIO, "%s: cannot list the folder: %s", path, strerror(errno));
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    char full[PATH_CAP], rel[PATH_CAP];
    HFC_CHECK_GOTO(rc, hfc_path_join(full, sizeof full, path, e->d_name), out);
    if (sub)
      HFC_CHECK_GOTO(rc, hfc_path_join(rel, sizeof rel, sub, e->d_name), out);
    else
      snprintf(rel, sizeof rel, "%s", e->d_name);
    if (strpbrk(rel, " \t\r\n"))
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                    "%s: white space in an image name (COLMAP's images.txt cannot hold it)", full);
    if (is_dir(full)) {
      if (sub)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                      "%s: folder nested too deep (images go in IMAGES/ or IMAGES/CAMERA/)", full);
      (*n_dirs)++;
      HFC_CHECK_GOTO(rc, list_dir(root, e->d_name, names, n, cap, n_files, n_dirs), out);
      continue;
    }
    if (!sub) (*n_files)++;
    if (*n == *cap) {
      size_t nc = *cap ? 2 * *cap : 64;
      char **p = hfc_realloc_array(*names, nc, sizeof *p);
      if (!p) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
      *names = p;
      *cap = nc;
    }
    if (!((*names)[*n] = hfc_strdup(rel))) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    (*n)++;
  }
out:
  closedir(d);
  return rc;
}

int hfc_colmap_list_images(const char *dir, char ***names_out, size_t *n_out, int *has_folders) {
  char **names = NULL;
  size_t n = 0, cap = 0;
  int n_files = 0, n_dirs = 0, rc = HFC_OK;
  *names_out = NULL;
  *n_out = 0;
  if (!hfc_path_exists(dir)) return hfc_error_set(HFC_ENOENT, "%s: no such folder", dir);
  if (!is_dir(dir)) return hfc_error_set(HFC_EINVAL, "%s: not a folder", dir);
  HFC_CHECK_GOTO(rc, list_dir(dir, NULL, &names, &n, &cap, &n_files, &n_dirs), out);
  if (n_files && n_dirs)
    HFC_FAIL_GOTO(rc, out, HFC_EINVAL,
                  "%s: holds both image files and folders (use one folder per camera, or none)",
                  dir);
  if (n == 0) HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s: no images", dir);
  qsort(names, n, sizeof *names, cmp_str);
  for (size_t i = 0; i < n; i++) {
    char full[PATH_CAP];
    hfc_image *img = NULL;
    HFC_CHECK_GOTO(rc, hfc_path_join(full, sizeof full, dir, names[i]), out);
    HFC_CHECK_GOTO(rc, hfc_image_read(full, &img), out);
    hfc_image_free(img);
  }
  *names_out = names;
  *n_out = n;
  *has_folders = n_dirs > 0;
  names = NULL;
out:
  hfc_colmap_names_free(names, n);
  return rc;
}

/* ---- small helpers ---- */

static int write_list(const char *path, char *const *names, size_t n) {
  hfc_atomic_file *f;
  HFC_FORWARD_IF_ERROR(hfc_atomic_open(path, &f));
  for (size_t i = 0; i < n; i++) fprintf(hfc_atomic_fp(f), "%s\n", names[i]);
  return hfc_atomic_commit(f);
}

/* Removes a file we own in the work folder (a stale database would keep old images). */
static int remove_file(const char *path) {
  if (unlink(path) != 0 && errno != ENOENT)
    return hfc_error_set(HFC_EIO, "%s: cannot remove: %s", path, strerror(errno));
  return HFC_OK;
}

static int fresh_database(const char *work, char *db, size_t cap) {
  HFC_FORWARD_IF_ERROR(hfc_path_join(db, cap, work, "database.db"));
  static const char *const sfx[] = {"", "-shm", "-wal", "-journal"};
  for (int i = 0; i < 4; i++) {
    char p[PATH_CAP];
    snprintf(p, sizeof p, "%s%s", db, sfx[i]);
    HFC_FORWARD_IF_ERROR(remove_file(p));
  }
  return HFC_OK;
}

/* Empties a model folder written by COLMAP (only the files COLMAP writes there). */
static int clear_model_dir(const char *dir) {
  static const char *const files[] = {"cameras.bin", "images.bin", "points3D.bin", "cameras.txt",
                                      "images.txt", "points3D.txt", "project.ini"};
  for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
    char p[PATH_CAP];
    HFC_FORWARD_IF_ERROR(hfc_path_join(p, sizeof p, dir, files[i]));
    HFC_FORWARD_IF_ERROR(remove_file(p));
  }
  rmdir(dir); /* fails harmlessly when the folder holds something else or is the output */
  return HFC_OK;
}

static void fmt_int(char *buf, size_t cap, int v) { snprintf(buf, cap, "%d", v); }

/* ---- statistics ---- */

typedef struct id_idx {
  uint32_t id;
  size_t idx;
} id_idx;

static int cmp_id(const void *a, const void *b) {
  uint32_t x = ((const id_idx *)a)->id, y = ((const id_idx *)b)->id;
  return x < y ? -1 : x > y;
}

static long find_sorted(const id_idx *t, size_t n, uint32_t id) {
  id_idx key = {id, 0};
  const id_idx *r = bsearch(&key, t, n, sizeof *t, cmp_id);
  return r ? (long)r->idx : -1;
}

int hfc_colmap_stats(const hfc_colmap_model *m, hfc_sfm_stats *st) {
  int rc = HFC_OK;
  id_idx *imgs = NULL;
  hfc_intrinsics *K = NULL;
  double (*R)[9] = NULL;
  long *cam_of = NULL;
  memset(st, 0, sizeof *st);
  st->n_registered = m->n_images;
  st->n_cameras = m->n_cameras;
  st->n_points3d = m->n_points3d;
  HFC_NEW_ARRAY(imgs, m->n_images);
  HFC_NEW_ARRAY(K, m->n_cameras);
  HFC_NEW_ARRAY(R, m->n_images);
  HFC_NEW_ARRAY(cam_of, m->n_images);
  if (!imgs || !K || !R || !cam_of) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t c = 0; c < m->n_cameras; c++)
    HFC_CHECK_GOTO(rc, hfc_camera_get_intrinsics(&m->cameras[c].cam, "model", &K[c]), out);
  for (size_t i = 0; i < m->n_images; i++) {
    imgs[i].id = m->images[i].image_id;
    imgs[i].idx = i;
    hfc_rot_quat_to_matrix(m->images[i].qvec, R[i]);
    cam_of[i] = hfc_colmap_find_camera(m, m->images[i].camera_id);
  }
  qsort(imgs, m->n_images, sizeof *imgs, cmp_id);
  double sum = 0, sum_pt = 0;
  size_t n_obs = 0, n_pt = 0;
  for (size_t p = 0; p < m->n_points3d; p++) {
    const hfc_colmap_point3d *P = &m->points3d[p];
    if (P->error >= 0) sum_pt += P->error, n_pt++;
    for (size_t k = 0; k < P->track_length; k++) {
      long ii = find_sorted(imgs, m->n_images, P->track[k].image_id);
      if (ii < 0 || cam_of[ii] < 0) continue;
      const hfc_colmap_image *im = &m->images[ii];
      if (P->track[k].point2d_idx >= im->n_points2d) continue;
      double uv[2];
      if (hfc_camera_project_world(&K[cam_of[ii]], R[ii], im->tvec, P->xyz, uv, NULL, NULL, NULL,
                                   NULL) != 0)
        continue;
      const hfc_colmap_point2d *o = &im->points2d[P->track[k].point2d_idx];
      sum += hypot(uv[0] - o->x, uv[1] - o->y);
      n_obs++;
    }
  }
  st->n_observations = n_obs;
  st->mean_track_length = m->n_points3d ? (double)n_obs / (double)m->n_points3d : 0;
  st->mean_reproj_px = n_obs ? sum / (double)n_obs : NAN;
  st->mean_point_error_px = n_pt ? sum_pt / (double)n_pt : NAN;
out:
  free(imgs);
  free(K);
  free(R);
  free(cam_of);
  return rc;
}

/* First path component of an image name, or "" for a flat name. */
static void folder_of(const char *name, char *buf, size_t cap) {
  const char *s = strchr(name, '/');
  size_t k = s ? (size_t)(s - name) : 0;
  if (k >= cap) k = cap - 1;
  memcpy(buf, name, k);
  buf[k] = '\0';
}

int hfc_colmap_check_per_folder(const hfc_colmap_model *m, const char *label) {
  for (size_t i = 0; i < m->n_images; i++) {
    char fi[256], fj[256];
    folder_of(m->images[i].name, fi, sizeof fi);
    for (size_t j = i + 1; j < m->n_images; j++) {
      folder_of(m->images[j].name, fj, sizeof fj);
      int same_folder = strcmp(fi, fj) == 0;
      int same_cam = m->images[i].camera_id == m->images[j].camera_id;
      if (!same_folder && same_cam)
        return hfc_error_set(HFC_EMISMATCH,
                             "%s: images %s and %s are in different camera folders but share "
                             "camera %u (one camera per folder was asked)",
                             label, m->images[i].name, m->images[j].name, m->images[i].camera_id);
      if (same_folder && !same_cam && fi[0])
        return hfc_error_set(HFC_EMISMATCH,
                             "%s: images %s and %s of folder %s use cameras %u and %u (one "
                             "camera per folder was asked)",
                             label, m->images[i].name, m->images[j].name, fi,
                             m->images[i].camera_id, m->images[j].camera_id);
    }
  }
  return HFC_OK;
}

/* Reads the model with the most images among DIR/0, DIR/1, ... */
static int read_largest(const char *dir, hfc_colmap_model **out) {
  *out = NULL;
  for (int k = 0; k < 1000; k++) {
    char p[PATH_CAP], name[16];
    snprintf(name, sizeof name, "%d", k);
    HFC_FORWARD_IF_ERROR(hfc_path_join(p, sizeof p, dir, name));
    if (!is_dir(p)) break;
    hfc_colmap_model *m;
    int rc = hfc_colmap_read(p, &m);
    if (rc < 0) {
      hfc_colmap_model_free(*out);
      *out = NULL;
      return rc;
    }
    if (!*out || m->n_images > (*out)->n_images) {
      hfc_colmap_model_free(*out);
      *out = m;
    } else {
      hfc_colmap_model_free(m);
    }
  }
  if (!*out)
    return hfc_error_set(HFC_EFORMAT,
                         "%s: COLMAP's mapper reconstructed nothing (too few matches; see the "
                         "log beside it)",
                         dir);
  return HFC_OK;
}

int hfc_colmap_sfm(const hfc_sfm_opts *o, hfc_colmap_model **out, hfc_sfm_stats *stats) {
  int rc = HFC_OK, has_folders = 0;
  char **names = NULL;
  size_t n = 0;
  hfc_colmap_model *m = NULL;
  char log[PATH_CAP], db[PATH_CAP], list[PATH_CAP], sparse[PATH_CAP], thr[16], mis[16], mnf[16], seed[16];
  *out = NULL;
  HFC_CHECK_GOTO(rc, hfc_colmap_list_images(o->image_dir, &names, &n, &has_folders), out);
  int cams = o->cameras;
  if (cams == HFC_SFM_CAMERA_AUTO)
    cams = has_folders ? HFC_SFM_CAMERA_PER_FOLDER : HFC_SFM_SINGLE_CAMERA;
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(o->work_dir), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(log, sizeof log, o->work_dir, "colmap.log"), out);
  HFC_CHECK_GOTO(rc, remove_file(log), out);
  HFC_CHECK_GOTO(rc, fresh_database(o->work_dir, db, sizeof db), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(list, sizeof list, o->work_dir, "image_list.txt"), out);
  HFC_CHECK_GOTO(rc, write_list(list, names, n), out);
  fmt_int(thr, sizeof thr, o->threads > 0 ? o->threads : -1);
  fmt_int(mis, sizeof mis, o->max_image_size > 0 ? o->max_image_size : 3200);
  fmt_int(mnf, sizeof mnf, o->max_features > 0 ? o->max_features : 8192);
  /* COLMAP seeds only the thread that parses the options; worker threads seed themselves from
   * the clock, so the seed makes a run reproducible only where the work stays on that thread. */
  fmt_int(seed, sizeof seed, o->seed > 0 ? o->seed : 0);
  {
    const char *a[34];
    int k = 0;
    a[k++] = "feature_extractor";
    a[k++] = "--database_path", a[k++] = db;
    a[k++] = "--image_path", a[k++] = o->image_dir;
    a[k++] = "--image_list_path", a[k++] = list;
    a[k++] = "--ImageReader.camera_model";
    a[k++] = o->camera_model ? o->camera_model : "SIMPLE_RADIAL";
    a[k++] = cams == HFC_SFM_CAMERA_PER_FOLDER   ? "--ImageReader.single_camera_per_folder"
             : cams == HFC_SFM_SINGLE_CAMERA     ? "--ImageReader.single_camera"
                                                 : "--ImageReader.single_camera_per_image";
    a[k++] = "1";
    a[k++] = "--SiftExtraction.use_gpu", a[k++] = "0";
    a[k++] = "--SiftExtraction.max_image_size", a[k++] = mis;
    a[k++] = "--SiftExtraction.max_num_features", a[k++] = mnf;
    a[k++] = "--SiftExtraction.num_threads", a[k++] = thr;
    a[k++] = "--random_seed", a[k++] = seed;
    a[k] = NULL;
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
  }
  /* Matching is clock-seeded inside COLMAP (below), so a weak link of the view graph can be
   * lost in one round of matching and found in the next; while the best model misses images,
   * the matches are cleared and matched again (opensfm_lund: one database let 1 seed in 12
   * reach 25 of 29 images, the next database most of them). */
  int rounds = o->match_attempts > 0 ? o->match_attempts : 1;
  int attempts = o->mapper_attempts > 0 ? o->mapper_attempts : 1;
  char best_dir[PATH_CAP] = "", ovl[16], ini[16], reg[16];
  fmt_int(ovl, sizeof ovl, o->overlap > 0 ? o->overlap : 10);
  fmt_int(ini, sizeof ini, o->init_min_inliers > 0 ? o->init_min_inliers : 100);
  fmt_int(reg, sizeof reg, o->reg_min_inliers > 0 ? o->reg_min_inliers : 30);
  for (int mr = 0; mr < rounds && !(m && m->n_images >= n); mr++) {
    char mseed[16];
    fmt_int(mseed, sizeof mseed, (o->seed > 0 ? o->seed : 0) + 1000 * mr);
    if (mr > 0) {
      const char *c[] = {"database_cleaner", "--database_path", db, "--type", "matches", NULL};
      HFC_CHECK_GOTO(rc, hfc_colmap_exec(c, log), out);
      hfc_debug("%s: best model %zu of %zu images; matching again (round %d)", db, m ? m->n_images : 0, n, mr + 1);
    }
    /* RANSAC trials: COLMAP's 10000 find a weak pair's geometry (15% inliers: one 5-point
     * sample in 7600 is clean) only about half the time. Good pairs stop early, so the higher
     * cap costs little (matching took 31 s with it, 35 s without, on lund). */
    const char *a[] = {o->matcher == HFC_SFM_SEQUENTIAL ? "sequential_matcher" : "exhaustive_matcher",
                       "--database_path", db, "--SiftMatching.use_gpu", "0",
                       "--SiftMatching.num_threads", thr, "--random_seed", mseed,
                       "--SiftMatching.max_num_trials", "100000", NULL, NULL, NULL};
    if (o->matcher == HFC_SFM_SEQUENTIAL) a[11] = "--SequentialMatching.overlap", a[12] = ovl;
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
    /* The mapper's result hangs on RANSAC luck at the view graph's weak links (a chain of
     * neighbouring photos): it is repeatable for one database and seed, but seeds differ
     * wildly. The mapper is cheap next to matching: several seeds on the one database, keeping
     * the largest model, make the outcome robust. */
    for (int at = 0; at < attempts; at++) {
      char nm_dir[32], aseed[16];
      int idx = mr * attempts + at;
      snprintf(nm_dir, sizeof nm_dir, idx == 0 ? "sparse" : "sparse-%d", idx);
      HFC_CHECK_GOTO(rc, hfc_path_join(sparse, sizeof sparse, o->work_dir, nm_dir), out);
      for (int k = 0; k < 1000; k++) {
        char p[PATH_CAP], nm[16];
        snprintf(nm, sizeof nm, "%d", k);
        HFC_CHECK_GOTO(rc, hfc_path_join(p, sizeof p, sparse, nm), out);
        if (!is_dir(p)) break;
        HFC_CHECK_GOTO(rc, clear_model_dir(p), out);
      }
      HFC_CHECK_GOTO(rc, hfc_path_mkdirs(sparse), out);
      fmt_int(aseed, sizeof aseed, (o->seed > 0 ? o->seed : 0) + at);
      const char *ma[] = {"mapper", "--database_path", db, "--image_path", o->image_dir,
                          "--image_list_path", list, "--output_path", sparse, "--Mapper.num_threads",
                          thr, "--Mapper.init_min_num_inliers", ini,
                          "--Mapper.abs_pose_min_num_inliers", reg, "--random_seed", aseed, NULL};
      /* COLMAP's mapper exits 1 ("failed to create sparse model") when a seed finds no initial
       * pair it can grow; that is one unlucky seed like an empty model, not a failed run. */
      hfc_colmap_model *cand = NULL;
      if (hfc_colmap_exec(ma, log) < 0 || read_largest(sparse, &cand) < 0) {
        if (at + 1 < attempts || mr + 1 < rounds || m) {
          hfc_debug("%s: mapper seed %s: %s", sparse, aseed, hfc_error_message());
          hfc_error_clear(); /* this seed made no model; another may */
          continue;
        }
        rc = hfc_error_code();
        goto out;
      }
      hfc_debug("%s: mapper seed %s registered %zu of %zu images", sparse, aseed, cand->n_images, n);
      if (!m || cand->n_images > m->n_images) {
        hfc_colmap_model_free(m);
        m = cand;
        snprintf(best_dir, sizeof best_dir, "%s", sparse);
      } else {
        hfc_colmap_model_free(cand);
      }
      if (m->n_images >= n) break;
    }
  }
  if (!m) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: COLMAP's mapper reconstructed nothing", sparse);
  snprintf(sparse, sizeof sparse, "%s", best_dir);
  if (cams == HFC_SFM_CAMERA_PER_FOLDER)
    HFC_CHECK_GOTO(rc, hfc_colmap_check_per_folder(m, sparse), out);
  if (cams == HFC_SFM_SINGLE_CAMERA && m->n_cameras != 1)
    HFC_FAIL_GOTO(rc, out, HFC_EMISMATCH, "%s: %zu cameras, but one camera for all was asked",
                  sparse, m->n_cameras);
  if (stats) {
    HFC_CHECK_GOTO(rc, hfc_colmap_stats(m, stats), out);
    stats->n_images_in = n;
  }
  *out = m;
  m = NULL;
out:
  hfc_colmap_model_free(m);
  hfc_colmap_names_free(names, n);
  return rc;
}

/* ---- known poses ---- */

typedef struct named {
  char name[PATH_CAP];
  size_t cam;
} named;

static int cmp_named(const void *a, const void *b) {
  return strcmp(((const named *)a)->name, ((const named *)b)->name);
}

int hfc_colmap_model_from_studio(const hfc_studio *s, int64_t frame, const char *ext,
                                 hfc_colmap_model **out) {
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  named *nm = NULL;
  *out = NULL;
  if (!ext) ext = ".png";
  HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), out);
  size_t n = s->n_cameras;
  HFC_NEW_ZEROED(m->cameras, n);
  HFC_NEW_ZEROED(m->images, n);
  HFC_NEW_ARRAY(nm, n);
  if (!m->cameras || !m->images || !nm) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t c = 0; c < n; c++) {
    const hfc_studio_camera *sc = &s->cameras[c];
    m->cameras[c].camera_id = (uint32_t)(c + 1);
    HFC_CHECK_GOTO(rc, hfc_camera_from_intrinsics(&sc->K, sc->width, sc->height, -1, sc->name,
                                                  &m->cameras[c].cam),
                   out);
    m->n_cameras = c + 1;
    snprintf(nm[c].name, sizeof nm[c].name, "%s/%06lld%s", sc->name, (long long)frame, ext);
    nm[c].cam = c;
  }
  qsort(nm, n, sizeof *nm, cmp_named);
  for (size_t i = 0; i < n; i++) {
    const hfc_studio_camera *sc = &s->cameras[nm[i].cam];
    hfc_colmap_image *im = &m->images[i];
    im->image_id = (uint32_t)(i + 1);
    im->camera_id = (uint32_t)(nm[i].cam + 1);
    hfc_rot_matrix_to_quat(sc->R, im->qvec);
    memcpy(im->tvec, sc->t, sizeof im->tvec);
    if (!(im->name = hfc_strdup(nm[i].name))) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    m->n_images = i + 1;
  }
  *out = m;
  m = NULL;
out:
  free(nm);
  hfc_colmap_model_free(m);
  return rc;
}

int hfc_colmap_pose_diff(const hfc_colmap_model *a, const hfc_colmap_model *b, const char *label,
                         double *max_dq, double *max_dt) {
  *max_dq = *max_dt = 0;
  for (size_t i = 0; i < a->n_images; i++) {
    const hfc_colmap_image *x = &a->images[i];
    long j = hfc_colmap_find_image(b, x->image_id);
    if (j < 0)
      return hfc_error_set(HFC_EMISMATCH, "%s: image %s (id %u) is missing", label, x->name,
                           x->image_id);
    const hfc_colmap_image *y = &b->images[j];
    double qa[4], qb[4];
    memcpy(qa, x->qvec, sizeof qa);
    memcpy(qb, y->qvec, sizeof qb);
    if (hfc_rot_quat_normalize(qa) < 0 || hfc_rot_quat_normalize(qb) < 0)
      return hfc_error_set(HFC_ERANGE, "%s: image %s: zero quaternion", label, x->name);
    double dot = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3];
    double sg = dot < 0 ? -1 : 1;
    for (int k = 0; k < 4; k++) *max_dq = fmax(*max_dq, fabs(qa[k] - sg * qb[k]));
    for (int k = 0; k < 3; k++) *max_dt = fmax(*max_dt, fabs(x->tvec[k] - y->tvec[k]));
  }
  return HFC_OK;
}

/* The names of the model's images must be sorted with ids 1..N in that order: that is how
 * feature_extractor numbers the images of the same list, and point_triangulator matches the
 * model's images to the database's by id (and checks the names). */
static int check_ids_sorted(const hfc_colmap_model *m, char ***names) {
  *names = hfc_calloc_array(m->n_images ? m->n_images : 1, sizeof **names);
  if (!*names) return HFC_ENOMEM;
  for (size_t i = 0; i < m->n_images; i++) {
    if (m->images[i].image_id != i + 1 || (i && strcmp(m->images[i - 1].name, m->images[i].name) >= 0))
      return hfc_error_set(HFC_EINVAL,
                           "image %s: the known-pose model must list its images sorted by name "
                           "with image_id 1, 2, ... (COLMAP's database numbers them so)",
                           m->images[i].name);
    if (m->images[i].n_points2d)
      return hfc_error_set(HFC_EINVAL,
                           "image %s: the known-pose model must have no 2D points (COLMAP takes "
                           "them from its database)",
                           m->images[i].name);
    if (!((*names)[i] = hfc_strdup(m->images[i].name))) return HFC_ENOMEM;
  }
  return HFC_OK;
}

static int check_cameras_kept(const hfc_colmap_model *in, const hfc_colmap_model *got,
                              const char *label) {
  for (size_t c = 0; c < in->n_cameras; c++) {
    long j = hfc_colmap_find_camera(got, in->cameras[c].camera_id);
    if (j < 0)
      return hfc_error_set(HFC_EMISMATCH, "%s: camera %u is missing", label,
                           in->cameras[c].camera_id);
    const hfc_camera *a = &in->cameras[c].cam, *b = &got->cameras[j].cam;
    if (a->model_id != b->model_id || a->width != b->width || a->height != b->height)
      return hfc_error_set(HFC_EINTERNAL, "%s: COLMAP changed camera %u's model or size", label,
                           in->cameras[c].camera_id);
    for (int k = 0; k < HFC_CAMERA_MAX_PARAMS; k++)
      if (fabs(a->params[k] - b->params[k]) > 1e-9 * fmax(1, fabs(a->params[k])))
        return hfc_error_set(HFC_EINTERNAL,
                             "%s: COLMAP changed camera %u's parameter %d from %.17g to %.17g",
                             label, in->cameras[c].camera_id, k, a->params[k], b->params[k]);
  }
  return HFC_OK;
}

int hfc_colmap_triangulate(const hfc_colmap_model *in, const hfc_triangulate_opts *o,
                           hfc_colmap_model **out, hfc_sfm_stats *stats) {
  int rc = HFC_OK;
  char **names = NULL;
  hfc_colmap_model *m = NULL;
  char log[PATH_CAP], db[PATH_CAP], list[PATH_CAP], input[PATH_CAP], tri[PATH_CAP],
      ref[PATH_CAP], thr[16], mis[16];
  *out = NULL;
  if (in->n_images < 2)
    return hfc_error_set(HFC_EINVAL, "triangulation needs at least two images, got %zu",
                         in->n_images);
  HFC_CHECK_GOTO(rc, check_ids_sorted(in, &names), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_model_check(in, "known-pose model"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(o->work_dir), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(log, sizeof log, o->work_dir, "colmap.log"), out);
  HFC_CHECK_GOTO(rc, remove_file(log), out);
  HFC_CHECK_GOTO(rc, fresh_database(o->work_dir, db, sizeof db), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(list, sizeof list, o->work_dir, "image_list.txt"), out);
  HFC_CHECK_GOTO(rc, write_list(list, names, in->n_images), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(input, sizeof input, o->work_dir, "known_poses"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(input), out);
  HFC_CHECK_GOTO(rc, clear_model_dir(input), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(input), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(input, in, HFC_COLMAP_TEXT), out);
  fmt_int(thr, sizeof thr, o->threads > 0 ? o->threads : -1);
  fmt_int(mis, sizeof mis, o->max_image_size > 0 ? o->max_image_size : 3200);
  {
    /* The database's own cameras are never used: the model's cameras win in
     * point_triangulator, so the ImageReader settings only keep the database small. One
     * extraction thread: COLMAP's database writer numbers images in the order their features
     * finish, and the known-pose model needs them numbered in list order. */
    const char *a[] = {"feature_extractor", "--database_path", db, "--image_path", o->image_dir,
                       "--image_list_path", list, "--ImageReader.single_camera_per_folder", "1",
                       "--SiftExtraction.use_gpu", "0", "--SiftExtraction.max_image_size", mis,
                       "--SiftExtraction.num_threads", "1", NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
  }
  {
    const char *a[] = {"exhaustive_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0",
                       "--SiftMatching.num_threads", thr, NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
  }
  HFC_CHECK_GOTO(rc, hfc_path_join(tri, sizeof tri, o->work_dir, "triangulated"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(tri), out);
  HFC_CHECK_GOTO(rc, clear_model_dir(tri), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(tri), out);
  {
    const char *a[] = {"point_triangulator", "--database_path", db, "--image_path", o->image_dir,
                       "--input_path", input, "--output_path", tri, "--clear_points", "1",
                       "--Mapper.ba_refine_focal_length", "0",
                       "--Mapper.ba_refine_principal_point", "0",
                       "--Mapper.ba_refine_extra_params", "0", "--Mapper.num_threads", thr, NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
  }
  const char *result = tri;
  if (o->refine_poses) {
    HFC_CHECK_GOTO(rc, hfc_path_join(ref, sizeof ref, o->work_dir, "refined"), out);
    HFC_CHECK_GOTO(rc, hfc_path_mkdirs(ref), out);
    HFC_CHECK_GOTO(rc, clear_model_dir(ref), out);
    HFC_CHECK_GOTO(rc, hfc_path_mkdirs(ref), out);
    const char *a[] = {"bundle_adjuster", "--input_path", tri, "--output_path", ref,
                       "--BundleAdjustment.refine_focal_length", "0",
                       "--BundleAdjustment.refine_principal_point", "0",
                       "--BundleAdjustment.refine_extra_params", "0",
                       "--BundleAdjustment.refine_extrinsics", "1", NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
    result = ref;
  }
  HFC_CHECK_GOTO(rc, hfc_colmap_read(result, &m), out);
  HFC_CHECK_GOTO(rc, check_cameras_kept(in, m, result), out);
  for (size_t i = 0; i < in->n_images; i++) {
    long j = hfc_colmap_find_image(m, in->images[i].image_id);
    if (j < 0 || strcmp(m->images[j].name, in->images[i].name) != 0 ||
        m->images[j].camera_id != in->images[i].camera_id)
      HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "%s: image %s is missing or renumbered", result,
                    in->images[i].name);
  }
  if (!o->refine_poses) {
    double dq, dt;
    HFC_CHECK_GOTO(rc, hfc_colmap_pose_diff(in, m, result, &dq, &dt), out);
    if (dq > HFC_TRIANGULATE_POSE_TOL || dt > HFC_TRIANGULATE_POSE_TOL)
      HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL,
                    "%s: COLMAP moved the known poses (max |dq| %.3g, max |dt| %.3g); refusing "
                    "the result",
                    result, dq, dt);
    /* Restore the exact input values (COLMAP renormalised the quaternions by ~1e-16). */
    for (size_t i = 0; i < in->n_images; i++) {
      long j = hfc_colmap_find_image(m, in->images[i].image_id);
      memcpy(m->images[j].qvec, in->images[i].qvec, sizeof m->images[j].qvec);
      memcpy(m->images[j].tvec, in->images[i].tvec, sizeof m->images[j].tvec);
    }
    for (size_t c = 0; c < in->n_cameras; c++) {
      long j = hfc_colmap_find_camera(m, in->cameras[c].camera_id);
      m->cameras[j].cam = in->cameras[c].cam;
    }
  }
  if (stats) {
    HFC_CHECK_GOTO(rc, hfc_colmap_stats(m, stats), out);
    stats->n_images_in = in->n_images;
  }
  *out = m;
  m = NULL;
out:
  hfc_colmap_names_free(names, in->n_images);
  hfc_colmap_model_free(m);
  return rc;
}
