/* Robust multi-view triangulation: weighted DLT, pairwise RANSAC (exhaustive, deterministic),
 * Huber-IRLS Gauss-Newton on the reprojection error (outline in hfc_triangulate.h). */
#include "rig/hfc_triangulate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_openpose.h"

void hfc_tri_opts_default(hfc_tri_opts *o) {
  o->min_confidence = 0.2;
  o->reproj_px = 6.0;
  o->min_views = 2;
  o->max_iterations = 10;
}

int hfc_tri_opts_check(const hfc_tri_opts *o) {
  HFC_RETURN_ERROR_IF(!(o->min_confidence >= 0 && o->min_confidence <= 1), HFC_EINVAL,
                      "triangulation: min_confidence %g, expected 0..1", o->min_confidence);
  HFC_RETURN_ERROR_IF(!(o->reproj_px > 0 && isfinite(o->reproj_px)), HFC_EINVAL,
                      "triangulation: reprojection threshold %g px, expected > 0", o->reproj_px);
  HFC_RETURN_ERROR_IF(o->min_views < 2, HFC_EINVAL,
                      "triangulation: min_views %d, expected >= 2", o->min_views);
  HFC_RETURN_ERROR_IF(o->max_iterations < 0 || o->max_iterations > 1000, HFC_EINVAL,
                      "triangulation: max_iterations %d, expected 0..1000", o->max_iterations);
  return 0;
}

/* One usable view: camera, normalised undistorted coordinates, pixel, weight. */
typedef struct view {
  const hfc_studio_camera *cam;
  double xn[2], uv[2], w;
} view;

static void set_missing(hfc_tri_point *p) {
  p->X[0] = p->X[1] = p->X[2] = NAN;
  p->confidence = 0;
  p->n_inliers = 0;
  p->rms_px = NAN;
}

/* Solves the 3x3 system A x = b (Gaussian elimination with partial pivoting); 0 when singular. */
static int solve3(double A[9], double b[3], double x[3]) {
  int p[3] = {0, 1, 2};
  for (int c = 0; c < 3; c++) {
    int best = c;
    for (int r = c + 1; r < 3; r++)
      if (fabs(A[3 * p[r] + c]) > fabs(A[3 * p[best] + c])) best = r;
    int t = p[c];
    p[c] = p[best];
    p[best] = t;
    double piv = A[3 * p[c] + c];
    if (fabs(piv) < 1e-300) return 0;
    for (int r = c + 1; r < 3; r++) {
      double f = A[3 * p[r] + c] / piv;
      for (int k = c; k < 3; k++) A[3 * p[r] + k] -= f * A[3 * p[c] + k];
      b[p[r]] -= f * b[p[c]];
    }
  }
  for (int c = 2; c >= 0; c--) {
    double s = b[p[c]];
    for (int k = c + 1; k < 3; k++) s -= A[3 * p[c] + k] * x[k];
    x[c] = s / A[3 * p[c] + c];
  }
  return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

/* Weighted linear triangulation over the selected views (mask NULL: all). Each view adds the
 * two rows (x P3 - P1), (y P3 - P2) of P = [R | t], scaled by its weight. */
static int dlt(const view *v, size_t n, const uint8_t *mask, double X[3]) {
  double AtA[9] = {0}, Atb[3] = {0};
  size_t used = 0;
  for (size_t i = 0; i < n; i++) {
    if (mask && !mask[i]) continue;
    const double *R = v[i].cam->R, *t = v[i].cam->t;
    for (int r = 0; r < 2; r++) {
      double a[3], b;
      for (int k = 0; k < 3; k++) a[k] = v[i].w * (v[i].xn[r] * R[6 + k] - R[3 * r + k]);
      b = -v[i].w * (v[i].xn[r] * t[2] - t[r]);
      for (int p = 0; p < 3; p++) {
        for (int q = 0; q < 3; q++) AtA[3 * p + q] += a[p] * a[q];
        Atb[p] += a[p] * b;
      }
    }
    used++;
  }
  if (used < 2) return 0;
  return solve3(AtA, Atb, X);
}

/* Pixel reprojection error of X in view i; INFINITY behind the camera. J (2x3) optional. */
static double reproj(const view *v, const double X[3], double r[2], double J[6]) {
  double uv[2];
  if (hfc_camera_project_world(&v->cam->K, v->cam->R, v->cam->t, X, uv, J, NULL, NULL, NULL) != 0)
    return INFINITY;
  r[0] = uv[0] - v->uv[0];
  r[1] = uv[1] - v->uv[1];
  return sqrt(r[0] * r[0] + r[1] * r[1]);
}

/* Inliers of X (error < thr); returns their count and the weighted squared error sum. */
static size_t inliers_of(const view *v, size_t n, const double X[3], double thr, uint8_t *mask,
                         double *cost) {
  size_t c = 0;
  double s = 0;
  for (size_t i = 0; i < n; i++) {
    double r[2], e = reproj(&v[i], X, r, NULL);
    mask[i] = e < thr;
    if (mask[i]) {
      c++;
      s += v[i].w * e * e;
    }
  }
  if (cost) *cost = s;
  return c;
}

int hfc_tri_point_solve(const hfc_studio *s, const hfc_tri_obs *obs, size_t n_obs,
                        const hfc_tri_opts *opts, hfc_tri_point *out) {
  hfc_tri_opts o;
  if (opts)
    o = *opts;
  else
    hfc_tri_opts_default(&o);
  HFC_FORWARD_IF_ERROR(hfc_tri_opts_check(&o));
  set_missing(out);
  view *v = NULL;
  uint8_t *mask = NULL, *best_mask = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(v, n_obs + 1);
  HFC_NEW_ARRAY(mask, n_obs + 1);
  HFC_NEW_ARRAY(best_mask, n_obs + 1);
  if (!v || !mask || !best_mask) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "triangulation: out of memory");
  size_t n = 0;
  for (size_t i = 0; i < n_obs; i++) {
    if (obs[i].cam >= s->n_cameras)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE,
                    "triangulation: camera index %zu out of range (%zu cameras)", obs[i].cam,
                    s->n_cameras);
    if (!(obs[i].confidence >= o.min_confidence) || obs[i].confidence <= 0) continue;
    if (!isfinite(obs[i].uv[0]) || !isfinite(obs[i].uv[1])) continue;
    const hfc_studio_camera *cam = &s->cameras[obs[i].cam];
    double xd[2] = {(obs[i].uv[0] - cam->K.cx) / cam->K.fx, (obs[i].uv[1] - cam->K.cy) / cam->K.fy};
    view *w = &v[n];
    w->cam = cam;
    if (hfc_camera_undistort(cam->K.dist, xd, w->xn) != 0) {
      hfc_error_clear();
      continue;
    }
    w->uv[0] = obs[i].uv[0];
    w->uv[1] = obs[i].uv[1];
    w->w = obs[i].confidence;
    n++;
  }
  if (n < (size_t)o.min_views) goto out;

  /* RANSAC over every pair of views: the most inliers, then the smallest weighted cost */
  double X[3], bestX[3] = {0, 0, 0}, best_cost = INFINITY;
  size_t best_count = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) {
      memset(mask, 0, n);
      mask[i] = mask[j] = 1;
      if (!dlt(v, n, mask, X)) continue;
      double cost;
      size_t c = inliers_of(v, n, X, o.reproj_px, mask, &cost);
      if (c > best_count || (c == best_count && c > 0 && cost < best_cost)) {
        best_count = c;
        best_cost = cost;
        memcpy(bestX, X, sizeof X);
        memcpy(best_mask, mask, n);
      }
    }
  if (best_count < (size_t)o.min_views) goto out;
  if (dlt(v, n, best_mask, X)) {
    size_t c = inliers_of(v, n, X, o.reproj_px, mask, NULL);
    if (c >= best_count) {
      memcpy(bestX, X, sizeof X);
      memcpy(best_mask, mask, n);
      best_count = c;
    }
  }
  memcpy(X, bestX, sizeof X);

  /* Gauss-Newton with confidence x Huber weights over the current inliers */
  double huber = 0.5 * o.reproj_px;
  for (int it = 0; it < o.max_iterations; it++) {
    double H[9] = {0}, g[3] = {0};
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
      if (!best_mask[i]) continue;
      double r[2], J[6], e = reproj(&v[i], X, r, J);
      if (!isfinite(e)) continue;
      double w = v[i].w * (e <= huber ? 1.0 : huber / e);
      for (int p = 0; p < 3; p++) {
        for (int q = 0; q < 3; q++) H[3 * p + q] += w * (J[p] * J[q] + J[3 + p] * J[3 + q]);
        g[p] -= w * (J[p] * r[0] + J[3 + p] * r[1]);
      }
      used++;
    }
    if (used < 2) break;
    double dx[3];
    for (int p = 0; p < 3; p++) H[4 * p] *= 1 + 1e-9;
    if (!solve3(H, g, dx)) break;
    double Xn[3] = {X[0] + dx[0], X[1] + dx[1], X[2] + dx[2]};
    size_t c = inliers_of(v, n, Xn, o.reproj_px, mask, NULL);
    if (c < (size_t)o.min_views) break;
    memcpy(X, Xn, sizeof X);
    memcpy(best_mask, mask, n);
    best_count = c;
    if (sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]) < 1e-10) break;
  }
  double se = 0, sc = 0;
  size_t ni = 0;
  for (size_t i = 0; i < n; i++) {
    double r[2], e = reproj(&v[i], X, r, NULL);
    if (!(e < o.reproj_px)) continue;
    se += e * e;
    sc += v[i].w;
    ni++;
  }
  if (ni < (size_t)o.min_views) goto out;
  memcpy(out->X, X, sizeof X);
  out->n_inliers = (int)ni;
  out->confidence = sc / (double)ni;
  out->rms_px = sqrt(se / (double)ni);
out:
  free(v);
  free(mask);
  free(best_mask);
  return rc;
}

/* COCO-18 index -> BODY_25 index. */
static const int COCO_TO_BODY25[18] = {0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};

int hfc_tri_frame(const hfc_studio *s, const char *subdir, int64_t frame,
                  const hfc_tri_opts *opts, hfc_tri_point *out) {
  size_t nc = s->n_cameras;
  hfc_tri_obs *obs = NULL;
  size_t *nobs = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(obs, (size_t)HFC_TRI_N_POINTS * nc);
  HFC_NEW_ZEROED(nobs, HFC_TRI_N_POINTS);
  if (!obs || !nobs) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "triangulation: out of memory");
  for (size_t k = 0; k < nc; k++) {
    char path[4096];
    HFC_CHECK_GOTO(rc, hfc_studio_path(s, subdir, k, frame, "_keypoints.json", path, sizeof path), out);
    hfc_openpose_frame *f = NULL;
    int r = hfc_openpose_read(path, &f);
    if (r == HFC_ENOENT) {
      hfc_error_clear();
      continue;
    }
    HFC_CHECK_GOTO(rc, r, out);
    if (f->n_people > 0) {
      int32_t best = 0;
      for (int32_t p = 1; p < f->n_people; p++)
        if (hfc_openpose_person_score(&f->people[p]) > hfc_openpose_person_score(&f->people[best]))
          best = p;
      const hfc_openpose_person *pp = &f->people[best];
      for (int i = 0; i < HFC_TRI_N_POINTS; i++) {
        const hfc_openpose_keypoint *kp = NULL;
        if (i < 25) {
          if (pp->n_pose_points == 25) {
            kp = &pp->pose[i];
          } else if (pp->n_pose_points == 18) {
            for (int c = 0; c < 18; c++)
              if (COCO_TO_BODY25[c] == i) kp = &pp->pose[c];
          }
        } else if (i < 46) {
          kp = &pp->hand_left[i - 25];
        } else if (i < 67) {
          kp = &pp->hand_right[i - 46];
        } else {
          kp = &pp->face[i - 67];
        }
        if (!kp || kp->confidence <= 0) continue;
        hfc_tri_obs *ob = &obs[(size_t)i * nc + nobs[i]++];
        ob->cam = k;
        ob->uv[0] = kp->x + 0.5; /* OpenPose pixel convention -> COLMAP's */
        ob->uv[1] = kp->y + 0.5;
        ob->confidence = kp->confidence;
      }
    }
    hfc_openpose_frame_free(f);
  }
  for (int i = 0; i < HFC_TRI_N_POINTS; i++)
    HFC_CHECK_GOTO(rc, hfc_tri_point_solve(s, &obs[(size_t)i * nc], nobs[i], opts, &out[i]), out);
out:
  free(obs);
  free(nobs);
  return rc;
}

int hfc_tri_frames(const hfc_studio *s, const char *subdir, const int64_t *frames,
                   size_t n_frames, const double *to_ref, const hfc_tri_opts *opts,
                   hfc_tri_point *out) {
  HFC_RETURN_ERROR_IF(n_frames == 0, HFC_EINVAL, "triangulation: no frames");
  hfc_tri_point one[HFC_TRI_N_POINTS];
  double sum[HFC_TRI_N_POINTS][3], wsum[HFC_TRI_N_POINTS], csum[HFC_TRI_N_POINTS];
  memset(sum, 0, sizeof sum);
  memset(wsum, 0, sizeof wsum);
  memset(csum, 0, sizeof csum);
  for (int i = 0; i < HFC_TRI_N_POINTS; i++) {
    set_missing(&out[i]);
    out[i].rms_px = 0;
  }
  for (size_t f = 0; f < n_frames; f++) {
    HFC_FORWARD_IF_ERROR(hfc_tri_frame(s, subdir, frames[f], opts, one));
    for (int i = 0; i < HFC_TRI_N_POINTS; i++) {
      if (one[i].n_inliers == 0) continue;
      double X[3];
      if (to_ref) {
        const double *T = &to_ref[12 * f];
        for (int r = 0; r < 3; r++)
          X[r] = T[4 * r] * one[i].X[0] + T[4 * r + 1] * one[i].X[1] + T[4 * r + 2] * one[i].X[2] +
                 T[4 * r + 3];
      } else {
        memcpy(X, one[i].X, sizeof X);
      }
      double w = one[i].confidence;
      for (int r = 0; r < 3; r++) sum[i][r] += w * X[r];
      wsum[i] += w;
      csum[i] += one[i].confidence;
      out[i].n_inliers += one[i].n_inliers;
      if (one[i].rms_px > out[i].rms_px) out[i].rms_px = one[i].rms_px;
    }
  }
  for (int i = 0; i < HFC_TRI_N_POINTS; i++) {
    if (wsum[i] <= 0) {
      set_missing(&out[i]);
      continue;
    }
    for (int r = 0; r < 3; r++) out[i].X[r] = sum[i][r] / wsum[i];
    out[i].confidence = csum[i] / (double)n_frames;
  }
  return 0;
}
