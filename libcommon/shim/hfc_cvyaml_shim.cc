// OpenCV FileStorage writer. Every entry point catches all exceptions: cv::Exception,
// std::bad_alloc and anything else. (Reading is io/hfc_cvyaml.c: OpenCV 4.6's YAML parser can
// loop forever on malformed input.)
#include "shim/hfc_cvyaml_shim.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

extern "C" {
#include "core/hfc_error.h"
}

struct hfc_cvyaml_writer {
  cv::FileStorage fs;
  std::string label;
};

namespace {

// One line from an OpenCV exception. The YAML parser puts "(LINE): what" in e.func and a
// parser function name in e.err; assertions put the failed condition in e.err.
std::string one_line(const cv::Exception &e) {
  std::string s;
  if (!e.func.empty() && e.func[0] == '(') {
    size_t close = e.func.find(')');
    if (close != std::string::npos) {
      std::string rest = e.func.substr(close + 1);
      size_t k = rest.find_first_not_of(": ");
      s = "YAML parse error at line " + e.func.substr(1, close - 1) + ": " +
          (k == std::string::npos ? std::string("?") : rest.substr(k));
    }
  }
  if (s.empty()) s = "OpenCV: " + (e.err.empty() ? e.msg : e.err);
  for (char &c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

int fail_exception(const std::string &label) {
  try {
    throw;
  } catch (const cv::Exception &e) {
    return hfc_error_set(HFC_EFORMAT, "%s: %s", label.c_str(), one_line(e).c_str());
  } catch (const std::bad_alloc &) {
    return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label.c_str());
  } catch (const std::exception &e) {
    return hfc_error_set(HFC_EINTERNAL, "%s: %s", label.c_str(), e.what());
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "%s: unknown C++ exception", label.c_str());
  }
}

bool valid_key(const char *k) {
  if (!k || !((*k >= 'A' && *k <= 'Z') || (*k >= 'a' && *k <= 'z') || *k == '_')) return false;
  for (; *k; k++)
    if (!((*k >= 'A' && *k <= 'Z') || (*k >= 'a' && *k <= 'z') || (*k >= '0' && *k <= '9') ||
          *k == '_' || *k == '-'))
      return false;
  return true;
}

char *dup_c(const std::string &s) {
  char *p = static_cast<char *>(std::malloc(s.size() + 1));
  if (p) std::memcpy(p, s.c_str(), s.size() + 1);
  return p;
}

}  // namespace

extern "C" int hfc_cvyaml_writer_create(const char *label, hfc_cvyaml_writer **out) {
  *out = nullptr;
  std::string lab = label ? label : "(yaml)";
  hfc_cvyaml_writer *w = nullptr;
  try {
    w = new hfc_cvyaml_writer;
    w->label = lab;
    w->fs.open(".yml",
               cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!w->fs.isOpened()) {
      delete w;
      return hfc_error_set(HFC_EINTERNAL, "%s: cannot start a YAML document", lab.c_str());
    }
    *out = w;
    return HFC_OK;
  } catch (...) {
    delete w;
    return fail_exception(lab);
  }
}

extern "C" void hfc_cvyaml_writer_free(hfc_cvyaml_writer *w) {
  try {
    delete w;
  } catch (...) {
  }
}

#define CHECK_KEY(w, key)                                                                     \
  do {                                                                                        \
    if (!valid_key(key))                                                                      \
      return hfc_error_set(HFC_EINVAL, "%s: \"%s\" cannot be a YAML key", (w)->label.c_str(), \
                           (key) ? (key) : "(null)");                                         \
  } while (0)

extern "C" int hfc_cvyaml_write_matrix(hfc_cvyaml_writer *w, const char *key, int rows, int cols,
                                       const double *data) {
  CHECK_KEY(w, key);
  try {
    cv::Mat m(rows, cols, CV_64F);
    for (int i = 0; i < rows * cols; i++) m.at<double>(i / cols, i % cols) = data[i];
    w->fs << key << m;
    return HFC_OK;
  } catch (...) {
    return fail_exception(w->label);
  }
}

extern "C" int hfc_cvyaml_write_int(hfc_cvyaml_writer *w, const char *key, int64_t v) {
  CHECK_KEY(w, key);
  if (v < INT32_MIN || v > INT32_MAX)
    return hfc_error_set(HFC_ERANGE, "%s: %s: %lld does not fit a YAML int", w->label.c_str(), key,
                         static_cast<long long>(v));
  try {
    w->fs << key << static_cast<int>(v);
    return HFC_OK;
  } catch (...) {
    return fail_exception(w->label);
  }
}

extern "C" int hfc_cvyaml_write_strings(hfc_cvyaml_writer *w, const char *key,
                                        const char *const *items, size_t n) {
  CHECK_KEY(w, key);
  try {
    w->fs.startWriteStruct(key, cv::FileNode::SEQ);
    for (size_t i = 0; i < n; i++) cv::write(w->fs, cv::String(), std::string(items[i]));
    w->fs.endWriteStruct();
    return HFC_OK;
  } catch (...) {
    return fail_exception(w->label);
  }
}

extern "C" int hfc_cvyaml_writer_finish(hfc_cvyaml_writer *w, char **buf, size_t *n) {
  *buf = nullptr;
  *n = 0;
  int rc = HFC_OK;
  try {
    std::string s = w->fs.releaseAndGetString();
    *buf = dup_c(s);
    if (!*buf)
      rc = hfc_error_set(HFC_ENOMEM, "%s: out of memory", w->label.c_str());
    else
      *n = s.size();
  } catch (...) {
    rc = fail_exception(w->label);
  }
  hfc_cvyaml_writer_free(w);
  return rc;
}
