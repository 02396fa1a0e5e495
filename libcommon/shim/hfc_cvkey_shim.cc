// OpenCV wrappers for the keyer (see hfc_cvkey_shim.h). Every entry point catches all
// exceptions and turns them into an hfc_error message.
#include "shim/hfc_cvkey_shim.h"

#include <cstdlib>
#include <cstring>
#include <exception>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include "core/hfc_error.h"
}

namespace {

int fail(const char *what, const std::exception &e) {
  return hfc_error_set(HFC_EINTERNAL, "OpenCV %s failed: %s", what, e.what());
}

cv::Mat kernel(int r, int disc) {
  return cv::getStructuringElement(disc ? cv::MORPH_ELLIPSE : cv::MORPH_RECT,
                                   cv::Size(2 * r + 1, 2 * r + 1), cv::Point(r, r));
}

}  // namespace

extern "C" int hfc_cvkey_morph(uint8_t *mask, int w, int h, hfc_cvkey_morph_op op, int r,
                               int disc) {
  if (w <= 0 || h <= 0 || r < 0) return hfc_error_set(HFC_EINVAL, "morphology: bad arguments");
  try {
    cv::Mat m(h, w, CV_8UC1, mask);
    cv::threshold(m, m, 0, 1, cv::THRESH_BINARY);
    if (r == 0) return HFC_OK;
    cv::Mat k = kernel(r, disc);
    // Border values: outside counts as unset for dilation, set for erosion.
    const cv::Scalar out_dilate(0), out_erode(1);
    switch (op) {
      case HFC_CVKEY_ERODE:
        cv::erode(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_erode);
        break;
      case HFC_CVKEY_DILATE:
        cv::dilate(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_dilate);
        break;
      case HFC_CVKEY_OPEN:
        cv::erode(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_erode);
        cv::dilate(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_dilate);
        break;
      case HFC_CVKEY_CLOSE:
        cv::dilate(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_dilate);
        cv::erode(m, m, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, out_erode);
        break;
      default:
        return hfc_error_set(HFC_EINVAL, "morphology: unknown operation %d", (int)op);
    }
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail("morphology", e);
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "OpenCV morphology failed: unknown exception");
  }
}

extern "C" int hfc_cvkey_components(const uint8_t *mask, int w, int h, int connectivity,
                                    int32_t *labels, int *n, hfc_cvkey_component **comps) {
  *n = 0;
  *comps = nullptr;
  if (w <= 0 || h <= 0 || (connectivity != 4 && connectivity != 8))
    return hfc_error_set(HFC_EINVAL, "connected components: bad arguments");
  try {
    cv::Mat m(h, w, CV_8UC1, const_cast<uint8_t *>(mask));
    cv::Mat lab(h, w, CV_32SC1, labels), stats, centroids;
    int count = cv::connectedComponentsWithStats(m, lab, stats, centroids, connectivity, CV_32S);
    if (lab.data != reinterpret_cast<uchar *>(labels))  // OpenCV reallocated: copy back
      std::memcpy(labels, lab.data, sizeof(int32_t) * (size_t)w * (size_t)h);
    auto *c =
        static_cast<hfc_cvkey_component *>(std::calloc((size_t)count, sizeof(hfc_cvkey_component)));
    if (!c) return hfc_error_set(HFC_ENOMEM, "out of memory");
    for (int i = 0; i < count; i++) {
      c[i].area = stats.at<int>(i, cv::CC_STAT_AREA);
      c[i].x = stats.at<int>(i, cv::CC_STAT_LEFT);
      c[i].y = stats.at<int>(i, cv::CC_STAT_TOP);
      c[i].w = stats.at<int>(i, cv::CC_STAT_WIDTH);
      c[i].h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    }
    *n = count - 1;
    *comps = c;
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail("connected components", e);
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "OpenCV connected components failed: unknown exception");
  }
}

extern "C" int hfc_cvkey_minmax(const float *src, int w, int h, int r, float *out_min,
                                float *out_max) {
  if (w <= 0 || h <= 0 || r < 0) return hfc_error_set(HFC_EINVAL, "min/max filter: bad arguments");
  try {
    cv::Mat s(h, w, CV_32FC1, const_cast<float *>(src));
    cv::Mat k = kernel(r, 0);
    if (out_min) {
      cv::Mat d(h, w, CV_32FC1, out_min);
      cv::erode(s, d, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    }
    if (out_max) {
      cv::Mat d(h, w, CV_32FC1, out_max);
      cv::dilate(s, d, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    }
    return HFC_OK;
  } catch (const std::exception &e) {
    return fail("min/max filter", e);
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "OpenCV min/max filter failed: unknown exception");
  }
}
