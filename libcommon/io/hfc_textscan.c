#include "io/hfc_textscan.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "core/hfc_file.h"

int hfc__mesh_read_file(const char *path, hfc__mesh_parse_fn parse, struct hfc_mesh **out) {
  *out = NULL;
  uint8_t *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_FILE_NO_LIMIT, &buf, &n));
  int rc = parse(buf, n, path, out);
  free(buf);
  return rc;
}

int hfc__enomem_name_file(int rc, const char *label) {
  if (rc != HFC_ENOMEM) return rc;
  char why[256];
  snprintf(why, sizeof why, "%s", hfc_error_message());
  return hfc_error_set(HFC_ENOMEM, "%s: %s", label, why[0] ? why : "out of memory");
}

int hfc__c_locale_begin(hfc__c_locale *s) {
  s->c = newlocale(LC_ALL_MASK, "C", (locale_t)0);
  if (s->c == (locale_t)0) {
    s->old = (locale_t)0;
    return hfc_error_set(HFC_EINTERNAL, "cannot create the C locale");
  }
  s->old = uselocale(s->c);
  return HFC_OK;
}

void hfc__c_locale_end(hfc__c_locale *s) {
  if (s->c == (locale_t)0) return;
  uselocale(s->old);
  freelocale(s->c);
  s->c = (locale_t)0;
}

static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

static int parse_slow(const char *p, size_t len, double *out) {
  char tmp[512];
  if (len >= sizeof tmp) return -1;
  memcpy(tmp, p, len);
  tmp[len] = 0;
  char *end;
  double v = strtod(tmp, &end);
  if (end != tmp + len) return -1;
  *out = v;
  return 0;
}

int hfc__parse_double(const char *p, size_t len, double *out) {
  if (len == 0 || len > 4096) return -1; /* also keeps exp10 below int overflow */
  size_t i = 0;
  int neg = 0;
  if (p[0] == '+' || p[0] == '-') {
    neg = p[0] == '-';
    i++;
  }
  /* Clinger's fast path: an integer mantissa below 2^53 times an exact power of ten up to
   * 1e22 is one correctly rounded IEEE operation, so it matches strtod bit for bit. */
  uint64_t m = 0;
  int n_digits = 0, exp10 = 0, any = 0, exact = 1;
  for (; i < len && p[i] >= '0' && p[i] <= '9'; i++) {
    any = 1;
    if (m == 0 && p[i] == '0') continue;
    if (++n_digits > 18)
      exact = 0;
    else
      m = m * 10 + (uint64_t)(p[i] - '0');
  }
  if (!exact) return parse_slow(p, len, out);
  if (i < len && p[i] == '.') {
    for (i++; i < len && p[i] >= '0' && p[i] <= '9'; i++) {
      any = 1;
      if (m == 0 && p[i] == '0') {
        exp10--;
        continue;
      }
      if (++n_digits > 18) return parse_slow(p, len, out);
      m = m * 10 + (uint64_t)(p[i] - '0');
      exp10--;
    }
  }
  if (!any) return parse_slow(p, len, out); /* "nan", "inf", "." ... */
  if (i < len && (p[i] == 'e' || p[i] == 'E')) {
    size_t j = i + 1;
    int eneg = 0, e = 0, edigits = 0;
    if (j < len && (p[j] == '+' || p[j] == '-')) eneg = p[j++] == '-';
    for (; j < len && p[j] >= '0' && p[j] <= '9'; j++) {
      if (++edigits > 5) return parse_slow(p, len, out);
      e = e * 10 + (p[j] - '0');
    }
    if (!edigits) return -1;
    exp10 += eneg ? -e : e;
    i = j;
  }
  if (i != len) return parse_slow(p, len, out);
  double v;
  if (m == 0)
    v = 0.0;
  else if (m <= (UINT64_C(1) << 53) && exp10 >= -22 && exp10 <= 22)
    v = exp10 < 0 ? (double)m / POW10[-exp10] : (double)m * POW10[exp10];
  else
    return parse_slow(p, len, out);
  *out = neg ? -v : v;
  return 0;
}

int hfc__parse_int64(const char *p, size_t len, int64_t *out) {
  size_t i = 0;
  int neg = 0;
  if (len && (p[0] == '+' || p[0] == '-')) {
    neg = p[0] == '-';
    i++;
  }
  if (i == len) return -1;
  uint64_t v = 0;
  for (; i < len; i++) {
    if (p[i] < '0' || p[i] > '9') return -1;
    if (v > (UINT64_MAX - 9) / 10) return -1;
    v = v * 10 + (uint64_t)(p[i] - '0');
  }
  if (v > (uint64_t)INT64_MAX) return -1;
  *out = neg ? -(int64_t)v : (int64_t)v;
  return 0;
}

const char *hfc__show_token(const char *tok, size_t len, char out[48]) {
  size_t k = len > 40 ? 40 : len;
  for (size_t i = 0; i < k; i++) {
    unsigned char c = (unsigned char)tok[i];
    out[i] = (c >= 0x20 && c < 0x7f) ? (char)c : '?';
  }
  if (len > 40)
    memcpy(out + k, "...", 4);
  else
    out[k] = 0;
  return out;
}
