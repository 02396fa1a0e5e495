// ChArUco board drawing with OpenCV contrib aruco (see hfc_aruco_shim.h). Every entry point
// catches all exceptions and turns them into an hfc_error message.
#include "shim/hfc_aruco_shim.h"

#include <cstdio>
#include <cstring>
#include <exception>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>

extern "C" {
#include "core/hfc_error.h"
}

extern "C" int hfc_aruco_charuco_texture(int squares_x, int squares_y, double marker_ratio,
                                         int dict, int px_per_square, hfc_image **out) {
  *out = nullptr;
  if (squares_x < 2 || squares_y < 2 || squares_x > 64 || squares_y > 64)
    return hfc_error_set(HFC_EINVAL, "ChArUco board: %dx%d squares is not in 2..64 per side",
                         squares_x, squares_y);
  if (!(marker_ratio > 0.0 && marker_ratio < 1.0))
    return hfc_error_set(HFC_EINVAL, "ChArUco board: marker ratio %g is not in (0, 1)",
                         marker_ratio);
  if (px_per_square < 8 || px_per_square > 1024)
    return hfc_error_set(HFC_EINVAL, "ChArUco board: %d pixels per square is not in 8..1024",
                         px_per_square);
  if (dict != HFC_ARUCO_DICT_4X4_50 && dict != HFC_ARUCO_DICT_5X5_100 &&
      dict != HFC_ARUCO_DICT_6X6_250)
    return hfc_error_set(HFC_EINVAL, "ChArUco board: unsupported dictionary %d", dict);
  hfc_image *img = nullptr;
  try {
    cv::Ptr<cv::aruco::Dictionary> d = cv::aruco::getPredefinedDictionary(dict);
    int n_white = (squares_x * squares_y) / 2;
    if (n_white > d->bytesList.rows)
      return hfc_error_set(HFC_EINVAL, "ChArUco board: %d markers needed, the dictionary has %d",
                           n_white, d->bytesList.rows);
    cv::Ptr<cv::aruco::CharucoBoard> b = cv::aruco::CharucoBoard::create(
        squares_x, squares_y, 1.0f, (float)marker_ratio, d);
    cv::Mat m;
    b->draw(cv::Size(squares_x * px_per_square, squares_y * px_per_square), m, 0, 1);
    if (m.type() != CV_8UC1 || m.cols != squares_x * px_per_square ||
        m.rows != squares_y * px_per_square)
      return hfc_error_set(HFC_EINTERNAL, "ChArUco board: OpenCV drew an unexpected image");
    int rc = hfc_image_create(m.cols, m.rows, 1, HFC_PIXEL_U8, &img);
    if (rc < 0) return rc;
    for (int y = 0; y < m.rows; y++) std::memcpy(hfc_image_row(img, y), m.ptr(y), (size_t)m.cols);
    *out = img;
    return HFC_OK;
  } catch (const std::exception &e) {
    hfc_image_free(img);
    char line[256];
    std::snprintf(line, sizeof line, "%s", e.what());
    line[std::strcspn(line, "\r\n")] = '\0';  // one-line messages
    return hfc_error_set(HFC_EINTERNAL, "ChArUco board: OpenCV failed: %s", line);
  } catch (...) {
    hfc_image_free(img);
    return hfc_error_set(HFC_EINTERNAL, "ChArUco board: OpenCV failed: unknown exception");
  }
}
