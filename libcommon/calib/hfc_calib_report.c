/* residuals.csv and the calibration report picture (see hfc_calib_report.h). Drawing goes
 * through OpenCV's imgproc (shim/hfc_calib_cv_shim.h): its anti-aliased lines and Hershey font
 * save us a raster font of our own. */
#include "calib/hfc_calib_report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_path.h"
#include "geom/hfc_camera.h"
#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"
#include "io/hfc_textscan.h"
#include "shim/hfc_calib_cv_shim.h"

#define RES_HEADER "camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj"
#define MAX_CSV ((size_t)1 << 30)

/* ---- residuals.csv ---- */

int hfc_calib_residuals_write(const char *path, const hfc_calib_residual *res, size_t n) {
  for (size_t i = 0; i < n; i++) {
    const hfc_calib_residual *r = &res[i];
    HFC_RETURN_ERROR_IF(!(isfinite(r->u_obs) && isfinite(r->v_obs) && isfinite(r->u_proj) &&
                          isfinite(r->v_proj)),
                        HFC_ERANGE, "%s: residual %zu (camera %s, frame %ld) is not finite", path,
                        i, r->camera, r->frame);
    HFC_RETURN_ERROR_IF(!r->camera[0] || strpbrk(r->camera, ",\n\r"), HFC_EINVAL,
                        "%s: residual %zu: camera name \"%s\" cannot be written", path, i,
                        r->camera);
  }
  hfc__c_locale loc;
  HFC_FORWARD_IF_ERROR(hfc__c_locale_begin(&loc));
  hfc_atomic_file *f = NULL;
  int rc = hfc_atomic_open(path, &f);
  if (rc < 0) goto out;
  FILE *fp = hfc_atomic_fp(f);
  fprintf(fp, RES_HEADER "\n");
  for (size_t i = 0; i < n; i++) {
    const hfc_calib_residual *r = &res[i];
    fprintf(fp, "%s,%ld,%d,%.6f,%.6f,%.6f,%.6f\n", r->camera, r->frame, r->corner_id, r->u_obs,
            r->v_obs, r->u_proj, r->v_proj);
  }
  if (ferror(fp)) {
    hfc_atomic_abort(f);
    rc = hfc_error_set(HFC_EIO, "%s: write failed", path);
    goto out;
  }
  rc = hfc_atomic_commit(f);
out:
  hfc__c_locale_end(&loc);
  return rc;
}

int hfc_calib_residuals_parse(const void *buf, size_t n, const char *path,
                              hfc_calib_residual **out, size_t *n_out) {
  *out = NULL;
  *n_out = 0;
  size_t cap = 0, count = 0;
  hfc_calib_residual *res = NULL;
  int rc;
  const char *p = (const char *)buf, *end = p + n;
  long line = 0;
  while (p < end) {
    const char *eol = memchr(p, '\n', (size_t)(end - p));
    if (!eol) eol = end;
    const char *lend = eol;
    if (lend > p && lend[-1] == '\r') lend--;
    line++;
    if (line == 1) {
      size_t hl = strlen(RES_HEADER);
      if ((size_t)(lend - p) != hl || memcmp(p, RES_HEADER, hl) != 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:1: not a residuals file (header must be %s)",
                      path, RES_HEADER);
    } else if (lend > p) {
      const char *f[7];
      size_t fl[7];
      int nf = 0;
      const char *q = p;
      while (nf < 7) {
        const char *c = memchr(q, ',', (size_t)(lend - q));
        const char *fe = c ? c : lend;
        f[nf] = q;
        fl[nf++] = (size_t)(fe - q);
        if (!c) break;
        q = c + 1;
        if (nf == 7) { /* an eighth field */
          nf = 8;
          break;
        }
      }
      if (nf != 7)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: expected 7 comma-separated fields", path,
                      line);
      if (count == cap) {
        size_t nc = cap ? 2 * cap : 256;
        hfc_calib_residual *g = hfc_realloc_array(res, nc, sizeof *res);
        if (!g) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
        res = g;
        cap = nc;
      }
      hfc_calib_residual *r = &res[count];
      memset(r, 0, sizeof *r);
      if (fl[0] == 0 || fl[0] >= HFC_CALIB_NAME_MAX)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: camera name empty or longer than %d bytes",
                      path, line, HFC_CALIB_NAME_MAX - 1);
      /* a NUL would silently shorten the name (to "" at worst); '\r' is refused by the writer */
      if (memchr(f[0], '\0', fl[0]) || memchr(f[0], '\r', fl[0]))
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: camera name contains a NUL or CR byte", path,
                      line);
      memcpy(r->camera, f[0], fl[0]);
      int64_t fr, id;
      double d[4];
      if (hfc__parse_int64(f[1], fl[1], &fr) < 0 || fr < 0 || fr > 2000000000)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: bad frame number", path, line);
      if (hfc__parse_int64(f[2], fl[2], &id) < 0 || id < 0 || id > 1000000)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: bad corner id", path, line);
      for (int k = 0; k < 4; k++)
        if (hfc__parse_double(f[3 + k], fl[3 + k], &d[k]) < 0 || !isfinite(d[k]))
          HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: field %d is not a finite number", path,
                        line, 4 + k);
      r->frame = (long)fr;
      r->corner_id = (int)id;
      r->u_obs = d[0];
      r->v_obs = d[1];
      r->u_proj = d[2];
      r->v_proj = d[3];
      count++;
    }
    p = eol + 1;
  }
  if (line == 0) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: empty file", path);
  *out = res;
  *n_out = count;
  res = NULL;
  rc = HFC_OK;
out:
  free(res);
  return rc;
}

int hfc_calib_residuals_read(const char *path, hfc_calib_residual **out, size_t *n_out) {
  *out = NULL;
  *n_out = 0;
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, MAX_CSV, &buf, &n));
  int rc = hfc_calib_residuals_parse(buf, n, path, out, n_out);
  free(buf);
  return rc;
}

/* ---- cameras ---- */

static void pose_to_report(const double R[9], const double t[3], hfc_calib_report_camera *c) {
  hfc_pose_center(R, t, c->center);
  for (int k = 0; k < 3; k++) c->axis[k] = R[6 + k]; /* R^T (0, 0, 1) */
  c->has_pose = 1;
}

static void name_from_image(const char *img, char *out) {
  const char *slash = strchr(img, '/');
  size_t len;
  if (slash) {
    len = (size_t)(slash - img);
  } else {
    const char *dot = strrchr(img, '.');
    len = dot ? (size_t)(dot - img) : strlen(img);
  }
  if (len >= HFC_CALIB_NAME_MAX) len = HFC_CALIB_NAME_MAX - 1;
  memcpy(out, img, len);
  out[len] = '\0';
}

int hfc_calib_report_load_cameras(const char *dir, hfc_calib_report_camera **out, size_t *n_out) {
  *out = NULL;
  *n_out = 0;
  char p1[4096], p2[4096];
  int rc = HFC_OK;
  hfc_calib_report_camera *cams = NULL;
  size_t n = 0;
  if (hfc_camyaml_detect(dir)) {
    hfc_camyaml_set *s = NULL;
    HFC_FORWARD_IF_ERROR(hfc_path_join(p1, sizeof p1, dir, "intri.yml"));
    HFC_FORWARD_IF_ERROR(hfc_path_join(p2, sizeof p2, dir, "extri.yml"));
    HFC_FORWARD_IF_ERROR(hfc_camyaml_read(p1, hfc_path_exists(p2) ? p2 : NULL, &s));
    HFC_NEW_ZEROED(cams, s->n_cameras);
    if (!cams) {
      hfc_camyaml_free(s);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", dir);
    }
    for (size_t i = 0; i < s->n_cameras; i++) {
      snprintf(cams[i].name, sizeof cams[i].name, "%s", s->cameras[i].name);
      if (s->cameras[i].has_pose) pose_to_report(s->cameras[i].R, s->cameras[i].t, &cams[i]);
    }
    n = s->n_cameras;
    hfc_camyaml_free(s);
  } else if (hfc_colmap_detect(dir) > 0) {
    hfc_colmap_model *m = NULL;
    HFC_FORWARD_IF_ERROR(hfc_colmap_read(dir, &m));
    HFC_NEW_ZEROED(cams, m->n_images + 1);
    if (!cams) {
      hfc_colmap_model_free(m);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", dir);
    }
    for (size_t i = 0; i < m->n_images; i++) {
      char name[HFC_CALIB_NAME_MAX];
      name_from_image(m->images[i].name, name);
      size_t k = 0;
      while (k < n && strcmp(cams[k].name, name) != 0) k++;
      if (k < n) continue; /* one entry per physical camera */
      snprintf(cams[n].name, sizeof cams[n].name, "%s", name);
      double R[9];
      hfc_rot_quat_to_matrix(m->images[i].qvec, R);
      pose_to_report(R, m->images[i].tvec, &cams[n]);
      n++;
    }
    hfc_colmap_model_free(m);
  } else {
    hfc_error_clear();
    uint8_t *buf = NULL;
    size_t nb = 0;
    hfc_colmap_model *m = NULL;
    HFC_FORWARD_IF_ERROR(hfc_path_join(p1, sizeof p1, dir, "cameras.txt"));
    if (!hfc_path_exists(p1))
      return hfc_error_set(HFC_ENOENT, "%s: no intri.yml, COLMAP model or cameras.txt", dir);
    HFC_CHECK_GOTO(rc, hfc_file_read_all(p1, HFC_COLMAP_MAX_FILE, &buf, &nb), cam_out);
    HFC_CHECK_GOTO(rc, hfc_colmap_model_create(&m), cam_out);
    HFC_CHECK_GOTO(rc, hfc_colmap_parse(m, HFC_COLMAP_CAMERAS, HFC_COLMAP_TEXT, buf, nb, p1),
                   cam_out);
    HFC_NEW_ZEROED(cams, m->n_cameras + 1);
    if (!cams) HFC_FAIL_GOTO(rc, cam_out, HFC_ENOMEM, "%s: out of memory", p1);
    for (size_t i = 0; i < m->n_cameras; i++)
      snprintf(cams[i].name, sizeof cams[i].name, "camera%u", (unsigned)m->cameras[i].camera_id);
    n = m->n_cameras;
  cam_out:
    free(buf);
    hfc_colmap_model_free(m);
    if (rc < 0) {
      free(cams);
      return rc;
    }
  }
  *out = cams;
  *n_out = n;
  return HFC_OK;
}

/* ---- drawing ---- */

#define W 1280
#define H 960
static const uint8_t PALETTE[10][3] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},
                                       {214, 39, 40},  {148, 103, 189}, {140, 86, 75},
                                       {227, 119, 194}, {127, 127, 127}, {188, 189, 34},
                                       {23, 190, 207}};
static const uint8_t BLACK[3] = {0, 0, 0}, GREY[3] = {200, 200, 200}, DARK[3] = {90, 90, 90},
                     PANEL[3] = {250, 250, 250};

typedef struct cam_list {
  char (*names)[HFC_CALIB_NAME_MAX];
  size_t n;
} cam_list;

/* Index of name in the list of cameras (report cameras first, then residual-only ones). */
static size_t cam_index(const cam_list *l, const char *name) {
  for (size_t i = 0; i < l->n; i++)
    if (strcmp(l->names[i], name) == 0) return i;
  return 0;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

typedef struct view_rms {
  size_t cam;
  long frame;
  double sum2;
  size_t n;
} view_rms;

static int cmp_view(const void *a, const void *b) {
  const view_rms *x = a, *y = b;
  if (x->cam != y->cam) return x->cam < y->cam ? -1 : 1;
  return (x->frame > y->frame) - (x->frame < y->frame);
}

#define D(call) HFC_CHECK_GOTO(rc, (call), out)

static int draw_scatter(const hfc_calibcv_canvas *cv, const cam_list *cl,
                        const hfc_calib_residual *res, size_t n_res, double x0, double y0,
                        double w, double h) {
  int rc = HFC_OK;
  double *mag = NULL;
  char txt[160];
  D(hfc_calibcv_draw_rect(cv, x0, y0, x0 + w, y0 + h, PANEL, -1));
  double side = fmin(w - 80, h - 80), cx = x0 + 50 + side / 2, cy = y0 + 40 + side / 2;
  double sum2 = 0.0;
  double range = 0.5;
  if (n_res > 0) {
    HFC_NEW_ARRAY(mag, 2 * n_res);
    if (!mag) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "report: out of memory");
    for (size_t i = 0; i < n_res; i++) {
      double du = res[i].u_obs - res[i].u_proj, dv = res[i].v_obs - res[i].v_proj;
      mag[2 * i] = fabs(du);
      mag[2 * i + 1] = fabs(dv);
      sum2 += du * du + dv * dv;
    }
    qsort(mag, 2 * n_res, sizeof *mag, cmp_double);
    /* The 99th percentile sets the scale, so a few gross outliers do not hide the rest. */
    range = fmax(range, 1.2 * mag[(size_t)(0.99 * (double)(2 * n_res - 1))]);
  }
  double s = side / (2 * range);
  D(hfc_calibcv_draw_rect(cv, cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2, GREY, 1));
  D(hfc_calibcv_draw_line(cv, cx - side / 2, cy, cx + side / 2, cy, GREY, 1));
  D(hfc_calibcv_draw_line(cv, cx, cy - side / 2, cx, cy + side / 2, GREY, 1));
  for (double r = 0.5; r <= 1.0; r += 0.5)
    if (r <= range) D(hfc_calibcv_draw_circle(cv, cx, cy, r * s, DARK, 1));
  for (size_t i = 0; i < n_res; i++) {
    double du = res[i].u_obs - res[i].u_proj, dv = res[i].v_obs - res[i].v_proj;
    double px = cx + fmax(-range, fmin(range, du)) * s, py = cy + fmax(-range, fmin(range, dv)) * s;
    D(hfc_calibcv_draw_circle(cv, px, py, 1.5, PALETTE[cam_index(cl, res[i].camera) % 10], -1));
  }
  snprintf(txt, sizeof txt, "residuals obs - proj: %zu corners, RMS %.3f px", n_res,
           n_res ? sqrt(sum2 / (double)n_res) : 0.0);
  D(hfc_calibcv_draw_text(cv, x0 + 20, y0 + 25, txt, 0.55, BLACK));
  snprintf(txt, sizeof txt, "+-%.2f px (circles 0.5, 1 px; clipped at the border)", range);
  D(hfc_calibcv_draw_text(cv, x0 + 50, cy + side / 2 + 25, txt, 0.45, DARK));
out:
  free(mag);
  return rc;
}

static int draw_bars(const hfc_calibcv_canvas *cv, const cam_list *cl,
                     const hfc_calib_residual *res, size_t n_res, double x0, double y0, double w,
                     double h) {
  int rc = HFC_OK;
  view_rms *v = NULL;
  size_t nv = 0;
  char txt[160];
  D(hfc_calibcv_draw_rect(cv, x0, y0, x0 + w, y0 + h, PANEL, -1));
  if (n_res > 0) {
    HFC_NEW_ARRAY(v, n_res);
    if (!v) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "report: out of memory");
    for (size_t i = 0; i < n_res; i++) {
      size_t c = cam_index(cl, res[i].camera), k = nv;
      /* Residual files list a view's corners together: look back from the end first. */
      while (k > 0 && !(v[k - 1].cam == c && v[k - 1].frame == res[i].frame)) k--;
      if (k == 0) {
        v[nv].cam = c;
        v[nv].frame = res[i].frame;
        v[nv].sum2 = 0.0;
        v[nv].n = 0;
        k = ++nv;
      }
      double du = res[i].u_obs - res[i].u_proj, dv = res[i].v_obs - res[i].v_proj;
      v[k - 1].sum2 += du * du + dv * dv;
      v[k - 1].n++;
    }
    qsort(v, nv, sizeof *v, cmp_view);
  }
  double maxr = 0.1;
  for (size_t i = 0; i < nv; i++) maxr = fmax(maxr, sqrt(v[i].sum2 / (double)v[i].n));
  maxr *= 1.1;
  double bx = x0 + 60, by = y0 + 50, bw = w - 90, bh = h - 110;
  D(hfc_calibcv_draw_line(cv, bx, by + bh, bx + bw, by + bh, DARK, 1));
  D(hfc_calibcv_draw_line(cv, bx, by, bx, by + bh, DARK, 1));
  for (int t = 0; t <= 4; t++) {
    double val = maxr * t / 4, y = by + bh - bh * t / 4;
    D(hfc_calibcv_draw_line(cv, bx - 4, y, bx, y, DARK, 1));
    snprintf(txt, sizeof txt, "%.2f", val);
    D(hfc_calibcv_draw_text(cv, x0 + 8, y + 4, txt, 0.4, DARK));
  }
  double step = nv ? bw / (double)nv : bw;
  for (size_t i = 0; i < nv; i++) {
    double r = sqrt(v[i].sum2 / (double)v[i].n);
    double xl = bx + step * (double)i + (step > 3 ? 0.15 * step : 0.0);
    double xr = bx + step * (double)(i + 1) - (step > 3 ? 0.15 * step : 0.0);
    D(hfc_calibcv_draw_rect(cv, xl, by + bh - bh * r / maxr, fmax(xr, xl + 1), by + bh,
                            PALETTE[v[i].cam % 10], -1));
  }
  snprintf(txt, sizeof txt, "RMS of each view (px): %zu views", nv);
  D(hfc_calibcv_draw_text(cv, x0 + 20, y0 + 25, txt, 0.55, BLACK));
  /* Legend: the camera colours (also used in the scatter and the top view). */
  double lx = bx, ly = by + bh + 30;
  for (size_t c = 0; c < cl->n && c < 40; c++) {
    if (lx > x0 + w - 110) {
      lx = bx;
      ly += 20;
    }
    if (ly > y0 + h - 5) break;
    D(hfc_calibcv_draw_rect(cv, lx, ly - 10, lx + 10, ly, PALETTE[c % 10], -1));
    D(hfc_calibcv_draw_text(cv, lx + 14, ly, cl->names[c], 0.4, BLACK));
    lx += 100;
  }
out:
  free(v);
  return rc;
}

static int draw_top_view(const hfc_calibcv_canvas *cv, const cam_list *cl,
                         const hfc_calib_report_camera *cams, size_t n_cams, double x0, double y0,
                         double w, double h) {
  int rc = HFC_OK;
  char txt[256];
  D(hfc_calibcv_draw_rect(cv, x0, y0, x0 + w, y0 + h, PANEL, -1));
  size_t n_pose = 0;
  double mean[3] = {0, 0, 0}, var[3] = {0, 0, 0};
  for (size_t i = 0; i < n_cams; i++)
    if (cams[i].has_pose) {
      n_pose++;
      for (int k = 0; k < 3; k++) mean[k] += cams[i].center[k];
    }
  if (n_pose == 0) {
    int len = snprintf(txt, sizeof txt, "top view: no camera poses (intrinsics only):");
    for (size_t i = 0; i < n_cams && len < 200; i++)
      len += snprintf(txt + len, sizeof txt - (size_t)len, " %s", cams[i].name);
    D(hfc_calibcv_draw_text(cv, x0 + 20, y0 + 30, txt, 0.55, BLACK));
    goto out;
  }
  for (int k = 0; k < 3; k++) mean[k] /= (double)n_pose;
  for (size_t i = 0; i < n_cams; i++)
    if (cams[i].has_pose)
      for (int k = 0; k < 3; k++) var[k] += pow(cams[i].center[k] - mean[k], 2);
  /* Up is the axis along which the centres spread least; ties keep y (+Y up, the studio's). */
  int up = 1;
  for (int k = 0; k < 3; k++)
    if (var[k] < var[up] - 1e-12) up = k;
  int a = up == 0 ? 1 : 0, b = up == 2 ? 1 : 2;
  double lo[2] = {0, 0}, hi[2] = {0, 0}; /* the world origin is always in view */
  for (size_t i = 0; i < n_cams; i++)
    if (cams[i].has_pose) {
      lo[0] = fmin(lo[0], cams[i].center[a]);
      hi[0] = fmax(hi[0], cams[i].center[a]);
      lo[1] = fmin(lo[1], cams[i].center[b]);
      hi[1] = fmax(hi[1], cams[i].center[b]);
    }
  double ext = fmax(fmax(hi[0] - lo[0], hi[1] - lo[1]), 0.5);
  double pad = 0.15 * ext, px0 = x0 + 40, py0 = y0 + 45, pw = w - 80, ph = h - 70;
  double s = fmin(pw / (hi[0] - lo[0] + 2 * pad), ph / (hi[1] - lo[1] + 2 * pad));
  double ca = 0.5 * (lo[0] + hi[0]), cb = 0.5 * (lo[1] + hi[1]);
  double ox = px0 + pw / 2, oy = py0 + ph / 2;
#define TX(va) (ox + ((va) - ca) * s)
#define TY(vb) (oy + ((vb) - cb) * s)
  double grid = ext > 40 ? 10.0 : 1.0;
  for (double g = floor((ca - pw / 2 / s) / grid) * grid; g <= ca + pw / 2 / s; g += grid)
    D(hfc_calibcv_draw_line(cv, TX(g), py0, TX(g), py0 + ph, GREY, 1));
  for (double g = floor((cb - ph / 2 / s) / grid) * grid; g <= cb + ph / 2 / s; g += grid)
    D(hfc_calibcv_draw_line(cv, px0, TY(g), px0 + pw, TY(g), GREY, 1));
  D(hfc_calibcv_draw_circle(cv, TX(0), TY(0), 4, BLACK, 1));
  double arrow = 0.12 * ext;
  for (size_t i = 0; i < n_cams; i++) {
    if (!cams[i].has_pose) continue;
    const uint8_t *col = PALETTE[cam_index(cl, cams[i].name) % 10];
    double xa = TX(cams[i].center[a]), yb = TY(cams[i].center[b]);
    double da = cams[i].axis[a], db = cams[i].axis[b], dn = hypot(da, db);
    if (dn > 1e-9)
      D(hfc_calibcv_draw_arrow(cv, xa, yb, xa + da / dn * arrow * s * fmin(1.0, dn * 2),
                               yb + db / dn * arrow * s * fmin(1.0, dn * 2), col, 2, 0.25));
    D(hfc_calibcv_draw_circle(cv, xa, yb, 5, col, -1));
    D(hfc_calibcv_draw_text(cv, xa + 8, yb - 8, cams[i].name, 0.45, BLACK));
  }
#undef TX
#undef TY
  static const char AX[3] = {'x', 'y', 'z'};
  snprintf(txt, sizeof txt,
           "top view: %zu cameras (centre, optical axis); %c right, %c down, %c out of the page "
           "(up); grid %g m",
           n_pose, AX[a], AX[b], AX[up], grid);
  D(hfc_calibcv_draw_text(cv, x0 + 20, y0 + 25, txt, 0.55, BLACK));
out:
  return rc;
}

int hfc_calib_report_render(const hfc_calib_report_camera *cams, size_t n_cams,
                            const hfc_calib_residual *res, size_t n_res, hfc_image **out) {
  *out = NULL;
  hfc_image *img = NULL;
  cam_list cl = {NULL, 0};
  int rc;
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 3, HFC_PIXEL_U8, &img), out);
  memset(img->data, 255, img->stride * (size_t)H);
  cl.names = hfc_malloc_array(n_cams + n_res + 1, sizeof *cl.names);
  if (!cl.names) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "report: out of memory");
  for (size_t i = 0; i < n_cams; i++) memcpy(cl.names[cl.n++], cams[i].name, HFC_CALIB_NAME_MAX);
  for (size_t i = 0; i < n_res; i++) {
    size_t k = 0;
    while (k < cl.n && strcmp(cl.names[k], res[i].camera) != 0) k++;
    if (k == cl.n) memcpy(cl.names[cl.n++], res[i].camera, HFC_CALIB_NAME_MAX);
  }
  hfc_calibcv_canvas cv = {img->data, W, H, img->stride};
  D(draw_scatter(&cv, &cl, res, n_res, 5, 5, W / 2 - 10, H / 2 - 10));
  D(draw_bars(&cv, &cl, res, n_res, W / 2 + 5, 5, W / 2 - 10, H / 2 - 10));
  D(draw_top_view(&cv, &cl, cams, n_cams, 5, H / 2 + 5, W - 10, H / 2 - 10));
  *out = img;
  img = NULL;
out:
  free(cl.names);
  hfc_image_free(img);
  return rc;
}
