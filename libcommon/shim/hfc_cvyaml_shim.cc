// OpenCV FileStorage wrapper. Every entry point catches all exceptions: cv::Exception (parse
// errors, failed assertions inside FileNode), std::bad_alloc and anything else.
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

struct hfc_cvyaml {
  cv::FileStorage fs;
  std::string label;
};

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

// A number node as double: 1 ok, 0 not a number.
bool node_number(const cv::FileNode &n, double *v) {
  if (n.isInt()) {
    *v = static_cast<double>(static_cast<int>(n));
    return true;
  }
  if (n.isReal()) {
    *v = static_cast<double>(n);
    return true;
  }
  return false;
}

// OpenCV 4.6's YAML parser loops forever on some malformed layouts (found by
// tests/fuzz/fuzz_camyaml.c: "---L:0\ns:\n-", "---\n %YAML:1.0\nk:\n  - 1", " s:0\n) --\ni"),
// so before parsing, the layout is held to what OpenCV and EasyMocap write: after the %YAML
// line, every line that is not blank or a comment is a document marker ("---" or "..." alone),
// a top-level key at column 0 ("name:" with name [A-Za-z_][A-Za-z0-9_-]*, then anything), or an
// indented continuation of the key above; a directive ('%') only on the first line.
// Returns the 1-based number of the first line breaking this, else 0, with *why set.
bool blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

size_t unsupported_line(const char *buf, size_t n, const char **why) {
  size_t line = 1;
  bool have_key = false;
  for (size_t i = 0; i < n; line++) {
    const char *nl = static_cast<const char *>(std::memchr(buf + i, '\n', n - i));
    size_t e = nl ? static_cast<size_t>(nl - buf) : n;
    size_t k = i;
    while (k < e && blank(buf[k])) k++;
    if (line == 1 || k == e || buf[k] == '#') {
      i = e + 1;
      continue;
    }
    if (buf[k] == '%') {
      *why = "a directive ('%') is only supported on the first line";
      return line;
    }
    if (k > i) {
      if (!have_key) {
        *why = "an indented line before the first top-level key";
        return line;
      }
    } else if (e - i >= 3 &&
               (std::memcmp(buf + i, "---", 3) == 0 || std::memcmp(buf + i, "...", 3) == 0)) {
      k = i + 3;
      while (k < e && blank(buf[k])) k++;
      if (k < e && (buf[k] != '#' || k == i + 3)) {
        *why = "text after a document marker ('---' or '...') is not supported";
        return line;
      }
    } else {
      k = i;
      if (std::isalpha(static_cast<unsigned char>(buf[k])) || buf[k] == '_')
        while (k < e &&
               (std::isalnum(static_cast<unsigned char>(buf[k])) || buf[k] == '_' || buf[k] == '-'))
          k++;
      if (k == i || k == e || buf[k] != ':') {
        *why = "expected a top-level key ('name:') at the start of the line";
        return line;
      }
      have_key = true;
    }
    i = e + 1;
  }
  return 0;
}

char *dup_c(const std::string &s) {
  char *p = static_cast<char *>(std::malloc(s.size() + 1));
  if (p) std::memcpy(p, s.c_str(), s.size() + 1);
  return p;
}

}  // namespace

extern "C" int hfc_cvyaml_parse(const char *buf, size_t n, const char *label, hfc_cvyaml **out) {
  *out = nullptr;
  std::string lab = label ? label : "(yaml)";
  if (std::memchr(buf, '\0', n))
    return hfc_error_set(HFC_EFORMAT, "%s: NUL byte in a text file", lab.c_str());
  if (n < 5 || std::memcmp(buf, "%YAML", 5) != 0)
    return hfc_error_set(HFC_EFORMAT, "%s: not an OpenCV YAML file (it must start with %%YAML:1.0)",
                         lab.c_str());
  const char *why = nullptr;
  if (size_t line = unsupported_line(buf, n, &why))
    return hfc_error_set(HFC_EFORMAT, "%s:%zu: %s", lab.c_str(), line, why);
  hfc_cvyaml *y = nullptr;
  try {
    y = new hfc_cvyaml;
    y->label = lab;
    y->fs.open(std::string(buf, n),
               cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!y->fs.isOpened()) {
      delete y;
      return hfc_error_set(HFC_EFORMAT, "%s: not a valid OpenCV YAML file", lab.c_str());
    }
    cv::FileNode root = y->fs.root();
    if (!root.isMap() && !root.empty()) {
      delete y;
      return hfc_error_set(HFC_EFORMAT, "%s: the top level is not a map of keys", lab.c_str());
    }
    *out = y;
    return HFC_OK;
  } catch (...) {
    delete y;
    return fail_exception(lab);
  }
}

extern "C" void hfc_cvyaml_free(hfc_cvyaml *y) {
  try {
    delete y;
  } catch (...) {
  }
}

extern "C" int hfc_cvyaml_has(const hfc_cvyaml *y, const char *key) {
  try {
    cv::FileNode root = y->fs.root();
    if (!root.isMap()) return 0;
    cv::FileNode n = root[key];
    return !n.empty() && !n.isNone();
  } catch (...) {
    return 0;
  }
}

extern "C" int hfc_cvyaml_get_matrix(const hfc_cvyaml *y, const char *key, int max_elems,
                                     double *data, int *rows, int *cols) {
  const char *lab = y->label.c_str();
  try {
    if (!hfc_cvyaml_has(y, key)) return hfc_error_set(HFC_ENOENT, "%s: no key %s", lab, key);
    cv::FileNode n = y->fs.root()[key];
    if (!n.isMap())
      return hfc_error_set(HFC_EFORMAT, "%s: %s is not an opencv-matrix (rows, cols, dt, data)",
                           lab, key);
    cv::FileNode r = n["rows"], c = n["cols"], dt = n["dt"], d = n["data"];
    if (!r.isInt() || !c.isInt() || !d.isSeq())
      return hfc_error_set(HFC_EFORMAT, "%s: %s is not an opencv-matrix (rows, cols, dt, data)",
                           lab, key);
    if (!dt.empty() && !dt.isNone()) {
      std::string t = dt.isString() ? static_cast<std::string>(dt) : std::string("?");
      if (t.size() != 1 || std::strchr("ucwsifd", t[0]) == nullptr)
        return hfc_error_set(HFC_EFORMAT,
                             "%s: %s has element type \"%s\" (want a one-channel "
                             "type such as d)",
                             lab, key, t.c_str());
    }
    int nr = static_cast<int>(r), nc = static_cast<int>(c);
    if (nr < 1 || nc < 1 || nr > max_elems || nc > max_elems || nr * nc > max_elems)
      return hfc_error_set(HFC_EFORMAT, "%s: %s is %dx%d; at most %d elements expected", lab, key,
                           nr, nc, max_elems);
    if (d.size() != static_cast<size_t>(nr) * static_cast<size_t>(nc))
      return hfc_error_set(HFC_EFORMAT, "%s: %s is %dx%d but has %zu data elements", lab, key, nr,
                           nc, d.size());
    int i = 0;
    for (cv::FileNodeIterator it = d.begin(); it != d.end(); ++it, ++i) {
      double v;
      if (!node_number(*it, &v))
        return hfc_error_set(HFC_EFORMAT, "%s: %s: element %d is not a number", lab, key, i);
      if (!std::isfinite(v))
        return hfc_error_set(HFC_ERANGE, "%s: %s: element %d is not a finite number", lab, key, i);
      data[i] = v;
    }
    *rows = nr;
    *cols = nc;
    return HFC_OK;
  } catch (...) {
    return fail_exception(y->label);
  }
}

extern "C" int hfc_cvyaml_get_int(const hfc_cvyaml *y, const char *key, int64_t *out) {
  const char *lab = y->label.c_str();
  try {
    if (!hfc_cvyaml_has(y, key)) return hfc_error_set(HFC_ENOENT, "%s: no key %s", lab, key);
    cv::FileNode n = y->fs.root()[key];
    double v;
    if (!node_number(n, &v) || !std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9e15)
      return hfc_error_set(HFC_EFORMAT, "%s: %s is not an integer", lab, key);
    *out = static_cast<int64_t>(v);
    return HFC_OK;
  } catch (...) {
    return fail_exception(y->label);
  }
}

extern "C" void hfc_cvyaml_free_strings(char **items, size_t n) {
  if (!items) return;
  for (size_t i = 0; i < n; i++) std::free(items[i]);
  std::free(items);
}

extern "C" int hfc_cvyaml_get_strings(const hfc_cvyaml *y, const char *key, char ***items,
                                      size_t *n) {
  *items = nullptr;
  *n = 0;
  const char *lab = y->label.c_str();
  char **arr = nullptr;
  size_t count = 0;
  try {
    if (!hfc_cvyaml_has(y, key)) return hfc_error_set(HFC_ENOENT, "%s: no key %s", lab, key);
    cv::FileNode s = y->fs.root()[key];
    if (!s.isSeq()) return hfc_error_set(HFC_EFORMAT, "%s: %s is not a list", lab, key);
    size_t total = s.size();
    arr = static_cast<char **>(std::calloc(total ? total : 1, sizeof *arr));
    if (!arr) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
    for (cv::FileNodeIterator it = s.begin(); it != s.end(); ++it, ++count) {
      cv::FileNode e = *it;
      std::string v;
      if (e.isString()) {
        v = static_cast<std::string>(e);
      } else if (e.isInt()) {
        v = std::to_string(static_cast<int>(e));
      } else {
        hfc_cvyaml_free_strings(arr, count);
        return hfc_error_set(HFC_EFORMAT, "%s: %s: element %zu is not a string", lab, key, count);
      }
      if (!(arr[count] = dup_c(v))) {
        hfc_cvyaml_free_strings(arr, count);
        return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
      }
    }
    *items = arr;
    *n = count;
    return HFC_OK;
  } catch (...) {
    hfc_cvyaml_free_strings(arr, count);
    return fail_exception(y->label);
  }
}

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
