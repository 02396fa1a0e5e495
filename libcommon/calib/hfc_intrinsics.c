/* Intrinsic calibration with outlier-view rejection (see hfc_intrinsics.h). */
#include "calib/hfc_intrinsics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "shim/hfc_calib_cv_shim.h"

hfc_intrinsics_opts hfc_intrinsics_opts_default(void) {
  hfc_intrinsics_opts o = {0, 0, 0, 0.0, 3};
  return o;
}

void hfc_intrinsics_result_free(hfc_intrinsics_result *r) {
  if (!r) return;
  free(r->view_used);
  free(r->view_rms);
  free(r->rvec);
  free(r->tvec);
  memset(r, 0, sizeof *r);
}

#define MIN_CORNERS 4

/* One solve over the views with active[v] == 1. Writes K (OpenCV convention), poses and RMS of
 * the active views into r. */
static int solve(const hfc_board *b, const hfc_board_detection *dets, int n_views,
                 const int *active, const char *camera, int flags, hfc_intrinsics_result *r) {
  int rc = HFC_OK, n_act = 0;
  size_t n_pts = 0;
  for (int v = 0; v < n_views; v++)
    if (active[v] == 1) {
      n_act++;
      n_pts += (size_t)dets[v].n;
    }
  int *counts = NULL, *map = NULL;
  double *obj = NULL, *img = NULL, *rv = NULL, *tv = NULL, *vr = NULL;
  HFC_NEW_ARRAY(counts, (size_t)n_act);
  HFC_NEW_ARRAY(map, (size_t)n_act);
  HFC_NEW_ARRAY(obj, 3 * n_pts);
  HFC_NEW_ARRAY(img, 2 * n_pts);
  HFC_NEW_ARRAY(rv, 3 * (size_t)n_act);
  HFC_NEW_ARRAY(tv, 3 * (size_t)n_act);
  HFC_NEW_ARRAY(vr, (size_t)n_act);
  if (!counts || !map || !obj || !img || !rv || !tv || !vr)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "camera %s: out of memory", camera);
  size_t off = 0;
  for (int v = 0, a = 0; v < n_views; v++) {
    if (active[v] != 1) continue;
    counts[a] = dets[v].n;
    map[a++] = v;
    for (int k = 0; k < dets[v].n; k++, off++) {
      hfc_board_point(b, dets[v].ids[k], obj + 3 * off);
      img[2 * off] = dets[v].uv[2 * k] - 0.5; /* COLMAP -> OpenCV pixel centres */
      img[2 * off + 1] = dets[v].uv[2 * k + 1] - 0.5;
    }
  }
  double K4[4], d5[5];
  rc = hfc_calibcv_calibrate(n_act, counts, obj, img, r->width, r->height, flags, K4, d5, rv, tv,
                             vr, &r->rms);
  if (rc < 0) {
    char msg[512];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    HFC_FAIL_GOTO(rc, out, rc, "camera %s: %s", camera, msg);
  }
  r->K.fx = K4[0];
  r->K.fy = K4[1];
  r->K.cx = K4[2] + 0.5;
  r->K.cy = K4[3] + 0.5;
  memcpy(r->K.dist, d5, sizeof d5);
  for (int a = 0; a < n_act; a++) {
    int v = map[a];
    memcpy(r->rvec + 3 * v, rv + 3 * a, 3 * sizeof(double));
    memcpy(r->tvec + 3 * v, tv + 3 * a, 3 * sizeof(double));
    r->view_rms[v] = vr[a];
  }
  if (!(isfinite(r->rms) && r->K.fx > 0.0 && r->K.fy > 0.0))
    HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "camera %s: calibration diverged (RMS %g, fx %g)", camera,
                  r->rms, r->K.fx);
out:
  free(counts);
  free(map);
  free(obj);
  free(img);
  free(rv);
  free(tv);
  free(vr);
  return rc;
}

int hfc_intrinsics_calibrate(const hfc_board *b, const hfc_board_detection *dets, int n_views,
                             const char *const *labels, const char *camera,
                             const hfc_intrinsics_opts *opts, hfc_intrinsics_result *out) {
  memset(out, 0, sizeof *out);
  const char *cam = camera ? camera : "?";
  hfc_intrinsics_opts o = opts ? *opts : hfc_intrinsics_opts_default();
  HFC_FORWARD_IF_ERROR(hfc_board_check(b, NULL));
  HFC_RETURN_ERROR_IF(n_views < 0, HFC_EINVAL, "camera %s: negative view count", cam);
  HFC_RETURN_ERROR_IF(!(o.reject_px >= 0.0 && isfinite(o.reject_px)), HFC_EINVAL,
                      "camera %s: rejection threshold %g px is not >= 0", cam, o.reject_px);
  if (o.min_views < 3) o.min_views = 3;
  hfc_intrinsics_result r;
  memset(&r, 0, sizeof r);
  int rc = HFC_OK, first = -1, n_found = 0;
  size_t nv = (size_t)n_views;
  HFC_NEW_ARRAY(r.view_used, nv);
  HFC_NEW_ARRAY(r.view_rms, nv);
  HFC_NEW_ZEROED(r.rvec, 3 * nv);
  HFC_NEW_ZEROED(r.tvec, 3 * nv);
  if (!r.view_used || !r.view_rms || !r.rvec || !r.tvec)
    HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "camera %s: out of memory", cam);
  r.n_views = n_views;
  for (int v = 0; v < n_views; v++) {
    r.view_rms[v] = NAN;
    r.view_used[v] = dets[v].n >= MIN_CORNERS ? 1 : -1;
    if (r.view_used[v] < 0) continue;
    for (int k = 0; k < dets[v].n; k++)
      if (dets[v].ids[k] < 0 || dets[v].ids[k] >= hfc_board_n_points(b))
        HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "%s: corner id %d is not on the board",
                      labels ? labels[v] : cam, dets[v].ids[k]);
    n_found++;
    if (first < 0) {
      first = v;
      r.width = dets[v].width;
      r.height = dets[v].height;
    } else if (dets[v].width != r.width || dets[v].height != r.height) {
      HFC_FAIL_GOTO(rc, fail, HFC_EMISMATCH,
                    "%s: image size %dx%d differs from %dx%d of %s (camera %s: one camera's "
                    "images must share one size)",
                    labels ? labels[v] : "view", dets[v].width, dets[v].height, r.width,
                    r.height, labels ? labels[first] : "the first view", cam);
    }
  }
  if (n_found < 3)
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "camera %s: board found in %d of %d images, 3 needed",
                  cam, n_found, n_views);
  int flags = (o.fix_aspect ? HFC_CALIBCV_FIX_ASPECT : 0) |
              (o.zero_tangential ? HFC_CALIBCV_ZERO_TANGENTIAL : 0) |
              (o.fix_k3 ? HFC_CALIBCV_FIX_K3 : 0);
  r.n_used = n_found;
  for (;;) {
    HFC_CHECK_GOTO(rc, solve(b, dets, n_views, r.view_used, cam, flags, &r), fail);
    if (!(o.reject_px > 0.0) || r.n_used <= o.min_views) break;
    int worst = -1;
    for (int v = 0; v < n_views; v++)
      if (r.view_used[v] == 1 && (worst < 0 || r.view_rms[v] > r.view_rms[worst])) worst = v;
    if (!(r.view_rms[worst] > o.reject_px)) break;
    r.view_used[worst] = 0;
    r.n_used--;
  }
  *out = r;
  return HFC_OK;
fail:
  hfc_intrinsics_result_free(&r);
  return rc;
}

int hfc_intrinsics_project(const hfc_board *b, const hfc_intrinsics_result *r, int v, int id,
                           double uv[2]) {
  double X[3], R[9];
  hfc_board_point(b, id, X);
  hfc_rot_rodrigues_to_matrix(r->rvec + 3 * v, R);
  return hfc_camera_project_world(&r->K, R, r->tvec + 3 * v, X, uv, NULL, NULL, NULL, NULL);
}
