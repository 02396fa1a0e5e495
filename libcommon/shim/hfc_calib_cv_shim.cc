// OpenCV calibration building blocks (see hfc_calib_cv_shim.h). Every entry point catches all
// exceptions and turns them into one hfc_error message.
#include "shim/hfc_calib_cv_shim.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <numeric>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

extern "C" {
#include "core/hfc_error.h"
}

namespace {

int fail_exception(const char *what, const char *msg) {
  char line[256];
  std::snprintf(line, sizeof line, "%s", msg);
  line[std::strcspn(line, "\r\n")] = '\0';  // one-line messages
  return hfc_error_set(HFC_EINTERNAL, "%s: OpenCV failed: %s", what, line);
}

cv::Mat wrap_gray(const uint8_t *gray, int width, int height, size_t stride) {
  return cv::Mat(height, width, CV_8UC1, const_cast<uint8_t *>(gray), stride);
}

// cornerSubPix's half window: OpenCV's calibration sample uses 11 (and so reproduces OpenCV's
// published calibration of its sample photos); on small boards that window would cover the
// neighbouring corners, so it is capped at 0.55 x the smallest corner spacing.
int subpix_half_window(const std::vector<cv::Point2f> &c, int cols, int rows, int want) {
  double dmin = 1e30;
  for (int j = 0; j < rows; j++)
    for (int i = 0; i < cols; i++) {
      const cv::Point2f &p = c[(size_t)(j * cols + i)];
      if (i + 1 < cols) dmin = std::min(dmin, (double)cv::norm(p - c[(size_t)(j * cols + i + 1)]));
      if (j + 1 < rows) dmin = std::min(dmin, (double)cv::norm(p - c[(size_t)((j + 1) * cols + i)]));
    }
  int w = (int)std::floor(0.55 * dmin);
  return std::max(2, std::min(want, w));
}

// The interpolated start of a ChArUco corner can be further off than the small refinement
// window reaches (it must stay inside the gap to the markers), and the corner then settles on
// a marker edge, 3-6 px away on hfc-synth's 320x320 boards. Each refined corner is checked
// against the homography of its refined neighbours (board-grid distance <= 2, LMedS, so a
// wrong neighbour does not spoil it; local, so lens distortion does not either): one off by
// more than a tenth of the local square is refined again from the prediction, and dropped if
// it still disagrees.
void check_charuco_corners(const cv::Mat &m, const cv::aruco::CharucoBoard &b, double square,
                           int hw, const cv::TermCriteria &term, std::vector<cv::Point2f> &cc,
                           std::vector<int> &cids) {
  size_t n = cc.size();
  if (n < 5) return;
  std::vector<char> keep(n, 1);
  std::vector<cv::Point2f> fixed = cc;
  for (size_t i = 0; i < n; i++) {
    const cv::Point3f &Xi = b.chessboardCorners[(size_t)cids[i]];
    std::vector<cv::Point2f> src, dst;
    for (size_t j = 0; j < n; j++) {
      if (j == i) continue;
      const cv::Point3f &Xj = b.chessboardCorners[(size_t)cids[j]];
      if (std::fabs(Xj.x - Xi.x) <= 2.01 * square && std::fabs(Xj.y - Xi.y) <= 2.01 * square) {
        src.emplace_back(Xj.x, Xj.y);
        dst.push_back(cc[j]);
      }
    }
    if (src.size() < 6) continue; /* too few to judge: kept as refined */
    cv::Mat H = cv::findHomography(src, dst, cv::LMEDS);
    if (H.empty()) continue;
    std::vector<cv::Point2f> q{cv::Point2f(Xi.x, Xi.y), cv::Point2f(Xi.x + (float)square, Xi.y),
                               cv::Point2f(Xi.x, Xi.y + (float)square)},
        pq;
    cv::perspectiveTransform(q, pq, H);
    double side = std::min(cv::norm(pq[1] - pq[0]), cv::norm(pq[2] - pq[0]));
    double tol = 0.1 * side;
    if (cv::norm(pq[0] - cc[i]) <= tol) continue;
    std::vector<cv::Point2f> again{pq[0]};
    cv::cornerSubPix(m, again, cv::Size(hw, hw), cv::Size(-1, -1), term);
    if (cv::norm(again[0] - pq[0]) <= tol)
      fixed[i] = again[0];
    else
      keep[i] = 0;
  }
  size_t k = 0;
  for (size_t i = 0; i < n; i++)
    if (keep[i]) cc[k] = fixed[i], cids[k] = cids[i], k++;
  cc.resize(k);
  cids.resize(k);
}

}  // namespace

extern "C" int hfc_calibcv_find_chessboard(const uint8_t *gray, int width, int height,
                                           size_t stride, int cols, int rows,
                                           int subpix_window, double *xy, int *found) {
  *found = 0;
  try {
    cv::Mat m = wrap_gray(gray, width, height, stride);
    std::vector<cv::Point2f> c;
    bool ok = cv::findChessboardCorners(
        m, cv::Size(cols, rows), c,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    if (!ok || (int)c.size() != cols * rows) return HFC_OK;
    int hw = subpix_window > 0 ? subpix_window : subpix_half_window(c, cols, rows, 11);
    cv::cornerSubPix(m, c, cv::Size(hw, hw), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
    for (size_t k = 0; k < c.size(); k++) {
      xy[2 * k] = c[k].x;
      xy[2 * k + 1] = c[k].y;
    }
    *found = 1;
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("chessboard detection", e.what());
  } catch (...) {
    return fail_exception("chessboard detection", "unknown exception");
  }
}

extern "C" int hfc_calibcv_detect_charuco(const uint8_t *gray, int width, int height,
                                          size_t stride, int squares_x, int squares_y,
                                          double square, double marker, int dictionary, int *n,
                                          int *ids, double *xy) {
  *n = 0;
  try {
    cv::Mat m = wrap_gray(gray, width, height, stride);
    cv::Ptr<cv::aruco::Dictionary> d = cv::aruco::getPredefinedDictionary(dictionary);
    cv::Ptr<cv::aruco::CharucoBoard> b =
        cv::aruco::CharucoBoard::create(squares_x, squares_y, (float)square, (float)marker, d);
    cv::Ptr<cv::aruco::DetectorParameters> p = cv::aruco::DetectorParameters::create();
    p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    std::vector<std::vector<cv::Point2f>> mc, rejected;
    std::vector<int> mids;
    cv::aruco::detectMarkers(m, d, mc, mids, p, rejected);
    if (mids.empty()) return HFC_OK;
    std::vector<cv::Point2f> cc;
    std::vector<int> cids;
    cv::aruco::interpolateCornersCharuco(mc, mids, m, b, cc, cids);
    // Our own refinement, with a window that stays inside the gap between the corner and the
    // markers of the two white squares beside it ((square - marker) / 2 on each axis): marker
    // edges inside the window pull the corner off (by about 1 px on hfc-synth's boards with the
    // interpolation's own window).
    if (!cc.empty()) {
      double dmin = 1e30;
      for (size_t a = 0; a < cc.size(); a++)
        for (size_t c = a + 1; c < cc.size(); c++)
          dmin = std::min(dmin, (double)cv::norm(cc[a] - cc[c]));
      double gap = 0.5 * (1.0 - marker / square) * dmin;
      int hw = std::max(2, std::min(11, (int)std::floor(gap)));
      cv::TermCriteria term(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4);
      cv::cornerSubPix(m, cc, cv::Size(hw, hw), cv::Size(-1, -1), term);
      check_charuco_corners(m, *b, square, hw, term, cc, cids);
    }
    std::vector<size_t> order(cids.size());
    std::iota(order.begin(), order.end(), (size_t)0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t c) { return cids[a] < cids[c]; });
    int max_n = (squares_x - 1) * (squares_y - 1), k = 0;
    for (size_t o : order) {
      int id = cids[o];
      if (id < 0 || id >= max_n || (k > 0 && ids[k - 1] == id)) continue;
      ids[k] = id;
      xy[2 * k] = cc[o].x;
      xy[2 * k + 1] = cc[o].y;
      k++;
    }
    *n = k;
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("ChArUco detection", e.what());
  } catch (...) {
    return fail_exception("ChArUco detection", "unknown exception");
  }
}

extern "C" int hfc_calibcv_calibrate(int n_views, const int *n_points, const double *obj,
                                     const double *img, int width, int height, int flags,
                                     double K4[4], double dist5[5], double *rvecs, double *tvecs,
                                     double *view_rms, double *rms) {
  try {
    // Float points, as OpenCV's own calibration sample passes them (bench/calib.sh compares).
    std::vector<std::vector<cv::Point3f>> op((size_t)n_views);
    std::vector<std::vector<cv::Point2f>> ip((size_t)n_views);
    size_t off = 0;
    for (int v = 0; v < n_views; v++) {
      for (int k = 0; k < n_points[v]; k++, off++) {
        op[(size_t)v].emplace_back((float)obj[3 * off], (float)obj[3 * off + 1],
                                   (float)obj[3 * off + 2]);
        ip[(size_t)v].emplace_back((float)img[2 * off], (float)img[2 * off + 1]);
      }
    }
    int cvflags = 0;
    if (flags & HFC_CALIBCV_FIX_ASPECT) cvflags |= cv::CALIB_FIX_ASPECT_RATIO;
    if (flags & HFC_CALIBCV_ZERO_TANGENTIAL) cvflags |= cv::CALIB_ZERO_TANGENT_DIST;
    if (flags & HFC_CALIBCV_FIX_K3) cvflags |= cv::CALIB_FIX_K3;
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F);  // fx = fy = 1: the fixed aspect ratio is 1
    cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
    std::vector<cv::Mat> rv, tv;
    cv::Mat sd_i, sd_e, per_view;
    double r = cv::calibrateCamera(op, ip, cv::Size(width, height), K, dist, rv, tv, sd_i, sd_e,
                                   per_view, cvflags);
    K4[0] = K.at<double>(0, 0);
    K4[1] = K.at<double>(1, 1);
    K4[2] = K.at<double>(0, 2);
    K4[3] = K.at<double>(1, 2);
    cv::Mat d64;
    dist.convertTo(d64, CV_64F);
    for (int i = 0; i < 5; i++) dist5[i] = i < (int)d64.total() ? d64.at<double>(i) : 0.0;
    for (int v = 0; v < n_views; v++) {
      cv::Mat rr, tt;
      rv[(size_t)v].convertTo(rr, CV_64F);
      tv[(size_t)v].convertTo(tt, CV_64F);
      for (int i = 0; i < 3; i++) {
        rvecs[3 * v + i] = rr.at<double>(i);
        tvecs[3 * v + i] = tt.at<double>(i);
      }
      view_rms[v] = per_view.at<double>(v);
    }
    *rms = r;
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("calibrateCamera", e.what());
  } catch (...) {
    return fail_exception("calibrateCamera", "unknown exception");
  }
}

// ---- drawing ----

namespace {

cv::Mat wrap_canvas(const hfc_calibcv_canvas *c) {
  return cv::Mat(c->height, c->width, CV_8UC3, c->px, c->stride);
}

// Sub-pixel coordinates for OpenCV's fixed-point drawing (4 fractional bits).
constexpr int kShift = 4;
cv::Point fix(double x, double y) {
  return cv::Point((int)std::lround(x * (1 << kShift)), (int)std::lround(y * (1 << kShift)));
}
cv::Scalar col(const uint8_t rgb[3]) { return cv::Scalar(rgb[0], rgb[1], rgb[2]); }
bool finite4(double a, double b, double c, double d) {
  return std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(d) &&
         std::fabs(a) < 1e6 && std::fabs(b) < 1e6 && std::fabs(c) < 1e6 && std::fabs(d) < 1e6;
}

}  // namespace

extern "C" int hfc_calibcv_draw_line(const hfc_calibcv_canvas *c, double x0, double y0, double x1,
                                     double y1, const uint8_t rgb[3], int thickness) {
  if (!finite4(x0, y0, x1, y1)) return HFC_OK;
  try {
    cv::Mat m = wrap_canvas(c);
    cv::line(m, fix(x0, y0), fix(x1, y1), col(rgb), std::max(1, thickness), cv::LINE_AA, kShift);
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("drawing", e.what());
  } catch (...) {
    return fail_exception("drawing", "unknown exception");
  }
}

extern "C" int hfc_calibcv_draw_arrow(const hfc_calibcv_canvas *c, double x0, double y0,
                                      double x1, double y1, const uint8_t rgb[3], int thickness,
                                      double tip) {
  if (!finite4(x0, y0, x1, y1)) return HFC_OK;
  try {
    cv::Mat m = wrap_canvas(c);
    cv::arrowedLine(m, fix(x0, y0), fix(x1, y1), col(rgb), std::max(1, thickness), cv::LINE_AA,
                    kShift, tip);
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("drawing", e.what());
  } catch (...) {
    return fail_exception("drawing", "unknown exception");
  }
}

extern "C" int hfc_calibcv_draw_circle(const hfc_calibcv_canvas *c, double x, double y,
                                       double radius, const uint8_t rgb[3], int thickness) {
  if (!finite4(x, y, radius, 0.0) || radius < 0) return HFC_OK;
  try {
    cv::Mat m = wrap_canvas(c);
    cv::circle(m, fix(x, y), (int)std::lround(radius * (1 << kShift)), col(rgb),
               thickness < 0 ? cv::FILLED : std::max(1, thickness), cv::LINE_AA, kShift);
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("drawing", e.what());
  } catch (...) {
    return fail_exception("drawing", "unknown exception");
  }
}

extern "C" int hfc_calibcv_draw_rect(const hfc_calibcv_canvas *c, double x0, double y0, double x1,
                                     double y1, const uint8_t rgb[3], int thickness) {
  if (!finite4(x0, y0, x1, y1)) return HFC_OK;
  try {
    cv::Mat m = wrap_canvas(c);
    cv::rectangle(m, fix(x0, y0), fix(x1, y1), col(rgb),
                  thickness < 0 ? cv::FILLED : std::max(1, thickness), cv::LINE_8, kShift);
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("drawing", e.what());
  } catch (...) {
    return fail_exception("drawing", "unknown exception");
  }
}

extern "C" int hfc_calibcv_draw_text(const hfc_calibcv_canvas *c, double x, double y,
                                     const char *text, double scale, const uint8_t rgb[3]) {
  if (!finite4(x, y, scale, 0.0)) return HFC_OK;
  try {
    cv::Mat m = wrap_canvas(c);
    cv::putText(m, text, cv::Point((int)std::lround(x), (int)std::lround(y)),
                cv::FONT_HERSHEY_SIMPLEX, scale, col(rgb), scale > 0.6 ? 2 : 1, cv::LINE_AA);
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail_exception("drawing", e.what());
  } catch (...) {
    return fail_exception("drawing", "unknown exception");
  }
}
