/* Inverse mapping: each output pixel is distorted (closed form) and the source sampled, so the
 * Newton inverse of hfc_camera_undistort is needed only for keypoints and for the border of
 * the new camera. */
#include "calib/hfc_undistort.h"

#include <math.h>
#include <string.h>

#include "core/hfc_error.h"

int hfc_undistort_pixel(const hfc_intrinsics *K, const hfc_intrinsics *K_new, const double uv[2],
                        double out[2]) {
  double xd[2] = {(uv[0] - K->cx) / K->fx, (uv[1] - K->cy) / K->fy}, xu[2];
  int rc = hfc_camera_undistort(K->dist, xd, xu);
  if (rc < 0) {
    out[0] = out[1] = NAN;
    return rc;
  }
  out[0] = K_new->fx * xu[0] + K_new->cx;
  out[1] = K_new->fy * xu[1] + K_new->cy;
  return HFC_OK;
}

void hfc_undistort_distort_pixel(const hfc_intrinsics *K, const hfc_intrinsics *K_new,
                                 const double uv[2], double out[2]) {
  double xu[2] = {(uv[0] - K_new->cx) / K_new->fx, (uv[1] - K_new->cy) / K_new->fy}, xd[2];
  hfc_camera_distort(K->dist, xu, xd, NULL, NULL);
  out[0] = K->fx * xd[0] + K->cx;
  out[1] = K->fy * xd[1] + K->cy;
}

int hfc_undistort_new_camera(const hfc_intrinsics *K, int w, int h, double alpha,
                             hfc_intrinsics *K_new) {
  memset(K_new, 0, sizeof *K_new);
  K_new->fx = K->fx, K_new->fy = K->fy, K_new->cx = K->cx, K_new->cy = K->cy;
  if (alpha < 0) return HFC_OK;
  HFC_RETURN_ERROR_IF(!(alpha <= 1), HFC_EINVAL, "alpha %g is not in [0, 1]", alpha);
  /* Undistorted normalised coordinates of the image border (pixel edges), side by side. */
  enum { N = 64 };
  double in_x0 = -INFINITY, in_x1 = INFINITY, in_y0 = -INFINITY, in_y1 = INFINITY;
  double out_x0 = INFINITY, out_x1 = -INFINITY, out_y0 = INFINITY, out_y1 = -INFINITY;
  int n_ok = 0;
  for (int side = 0; side < 4; side++)
    for (int k = 0; k <= N; k++) {
      double s = (double)k / N, uv[2];
      switch (side) {
        case 0: uv[0] = 0, uv[1] = s * h; break;     /* left */
        case 1: uv[0] = w, uv[1] = s * h; break;     /* right */
        case 2: uv[0] = s * w, uv[1] = 0; break;     /* top */
        default: uv[0] = s * w, uv[1] = h; break;    /* bottom */
      }
      double xd[2] = {(uv[0] - K->cx) / K->fx, (uv[1] - K->cy) / K->fy}, xu[2];
      if (hfc_camera_undistort(K->dist, xd, xu) < 0) continue;
      n_ok++;
      out_x0 = fmin(out_x0, xu[0]), out_x1 = fmax(out_x1, xu[0]);
      out_y0 = fmin(out_y0, xu[1]), out_y1 = fmax(out_y1, xu[1]);
      if (side == 0) in_x0 = fmax(in_x0, xu[0]);
      if (side == 1) in_x1 = fmin(in_x1, xu[0]);
      if (side == 2) in_y0 = fmax(in_y0, xu[1]);
      if (side == 3) in_y1 = fmin(in_y1, xu[1]);
    }
  hfc_error_clear();
  HFC_RETURN_ERROR_IF(n_ok < 8 || !(in_x1 > in_x0) || !(in_y1 > in_y0), HFC_ERANGE,
                      "the distortion folds over the image border: no undistorted view exists");
  /* u = f x + c maps [x0, x1] onto [0, w]. */
  double fx0 = w / (in_x1 - in_x0), cx0 = -fx0 * in_x0;
  double fy0 = h / (in_y1 - in_y0), cy0 = -fy0 * in_y0;
  double fx1 = w / (out_x1 - out_x0), cx1 = -fx1 * out_x0;
  double fy1 = h / (out_y1 - out_y0), cy1 = -fy1 * out_y0;
  K_new->fx = fx0 + alpha * (fx1 - fx0);
  K_new->fy = fy0 + alpha * (fy1 - fy0);
  K_new->cx = cx0 + alpha * (cx1 - cx0);
  K_new->cy = cy0 + alpha * (cy1 - cy0);
  return HFC_OK;
}

int hfc_undistort_image(const hfc_image *src, const hfc_intrinsics *K, const hfc_intrinsics *K_new,
                        int w, int h, hfc_image **out) {
  hfc_image *dst;
  HFC_FORWARD_IF_ERROR(hfc_image_create(w, h, src->channels, src->type, &dst));
  const int C = src->channels, W = src->width, H = src->height;
#pragma omp parallel for schedule(static)
  for (int j = 0; j < h; j++) {
    void *row = hfc_image_row(dst, j);
    for (int i = 0; i < w; i++) {
      double uv[2] = {i + 0.5, j + 0.5}, s[2];
      hfc_undistort_distort_pixel(K, K_new, uv, s);
      if (!(s[0] >= 0 && s[0] <= W && s[1] >= 0 && s[1] <= H)) continue;
      /* Array coordinates: pixel centres at integers. */
      double ax = s[0] - 0.5, ay = s[1] - 0.5;
      int x0 = (int)floor(ax), y0 = (int)floor(ay);
      double fx = ax - x0, fy = ay - y0;
      int x1 = x0 + 1, y1 = y0 + 1;
      if (x0 < 0) x0 = 0;
      if (y0 < 0) y0 = 0;
      if (x1 > W - 1) x1 = W - 1;
      if (y1 > H - 1) y1 = H - 1;
      if (x0 > W - 1) x0 = W - 1;
      if (y0 > H - 1) y0 = H - 1;
      const void *r0 = hfc_image_row(src, y0), *r1 = hfc_image_row(src, y1);
      for (int c = 0; c < C; c++) {
        double v00 = hfc_image_sample_f32(r0, (size_t)x0 * C + c, src->type);
        double v10 = hfc_image_sample_f32(r0, (size_t)x1 * C + c, src->type);
        double v01 = hfc_image_sample_f32(r1, (size_t)x0 * C + c, src->type);
        double v11 = hfc_image_sample_f32(r1, (size_t)x1 * C + c, src->type);
        double v = (1 - fy) * ((1 - fx) * v00 + fx * v10) + fy * ((1 - fx) * v01 + fx * v11);
        hfc_image_store_f32(row, (size_t)i * C + c, src->type, (float)v);
      }
    }
  }
  *out = dst;
  return HFC_OK;
}

static void undistort_points(hfc_openpose_keypoint *p, int n, const hfc_intrinsics *K,
                             const hfc_intrinsics *K_new, long *dropped) {
  for (int k = 0; k < n; k++) {
    if (p[k].x == 0 && p[k].y == 0) continue;
    double uv[2] = {p[k].x + 0.5, p[k].y + 0.5}, o[2];
    if (hfc_undistort_pixel(K, K_new, uv, o) < 0) {
      p[k].x = p[k].y = p[k].confidence = 0;
      (*dropped)++;
      continue;
    }
    p[k].x = (float)(o[0] - 0.5);
    p[k].y = (float)(o[1] - 0.5);
  }
}

int hfc_undistort_openpose(hfc_openpose_frame *frame, const hfc_intrinsics *K,
                           const hfc_intrinsics *K_new, long *n_dropped) {
  long dropped = 0;
  for (int32_t i = 0; i < frame->n_people; i++) {
    hfc_openpose_person *p = &frame->people[i];
    undistort_points(p->pose, HFC_OPENPOSE_BODY25_POINTS, K, K_new, &dropped);
    undistort_points(p->face, HFC_OPENPOSE_FACE_POINTS, K, K_new, &dropped);
    undistort_points(p->hand_left, HFC_OPENPOSE_HAND_POINTS, K, K_new, &dropped);
    undistort_points(p->hand_right, HFC_OPENPOSE_HAND_POINTS, K, K_new, &dropped);
  }
  hfc_error_clear();
  if (n_dropped) *n_dropped = dropped;
  return HFC_OK;
}
