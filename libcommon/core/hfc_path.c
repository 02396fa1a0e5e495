#include "core/hfc_path.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* Parses one field at tmpl[*i] == '%'. Returns 1 for an integer field (width/zero set),
 * 0 for "%%", negative on error. */
static int parse_field(const char *tmpl, size_t *i, int *zero, int *width) {
  size_t j = *i + 1;
  *zero = 0;
  *width = 0;
  if (tmpl[j] == '%') {
    *i = j + 1;
    return 0;
  }
  if (tmpl[j] == '0') {
    *zero = 1;
    j++;
  }
  while (tmpl[j] >= '0' && tmpl[j] <= '9') {
    *width = *width * 10 + (tmpl[j] - '0');
    if (*width > 20)
      return hfc_error_set(HFC_EINVAL, "path template \"%s\": field width over 20", tmpl);
    j++;
  }
  if (tmpl[j] != 'd')
    return hfc_error_set(HFC_EINVAL,
                         "path template \"%s\": only %%d, %%Nd, %%0Nd and %%%% are allowed", tmpl);
  *i = j + 1;
  return 1;
}

int hfc_path_template_fields(const char *tmpl) {
  HFC_RETURN_ERROR_IF(!tmpl, HFC_EINVAL, "NULL path template");
  int n = 0;
  for (size_t i = 0; tmpl[i];) {
    if (tmpl[i] != '%') {
      i++;
      continue;
    }
    int zero, width, r = parse_field(tmpl, &i, &zero, &width);
    if (r < 0) return r;
    n += r;
  }
  return n;
}

int hfc_path_format(char *buf, size_t cap, const char *tmpl, const int64_t *args, int n_args) {
  HFC_RETURN_ERROR_IF(!buf || cap == 0, HFC_EINVAL, "hfc_path_format: no buffer");
  int fields = hfc_path_template_fields(tmpl);
  if (fields < 0) return fields;
  HFC_RETURN_ERROR_IF(fields != n_args, HFC_EINVAL,
                      "path template \"%s\": has %d fields but %d values were given", tmpl, fields,
                      n_args);
  size_t o = 0;
  int a = 0;
  for (size_t i = 0; tmpl[i];) {
    char piece[48];
    size_t len;
    if (tmpl[i] != '%') {
      piece[0] = tmpl[i++];
      len = 1;
    } else {
      int zero, width;
      if (parse_field(tmpl, &i, &zero, &width) == 0) {
        piece[0] = '%';
        len = 1;
      } else {
        int k = zero ? snprintf(piece, sizeof piece, "%0*" PRId64, width, args[a])
                     : snprintf(piece, sizeof piece, "%*" PRId64, width, args[a]);
        a++;
        len = (size_t)k;
      }
    }
    HFC_RETURN_ERROR_IF(o + len >= cap, HFC_ERANGE, "path template \"%s\": result too long", tmpl);
    memcpy(buf + o, piece, len);
    o += len;
  }
  buf[o] = '\0';
  return HFC_OK;
}

int hfc_path_mkdirs(const char *dir) {
  char tmp[PATH_MAX];
  size_t n = strlen(dir);
  if (n == 0) return HFC_OK;
  HFC_RETURN_ERROR_IF(n >= sizeof tmp, HFC_ERANGE, "%s: path too long", dir);
  memcpy(tmp, dir, n + 1);
  for (size_t i = 1; i <= n; i++) {
    if (tmp[i] != '/' && tmp[i] != '\0') continue;
    char c = tmp[i];
    tmp[i] = '\0';
    if (mkdir(tmp, 0777) != 0 && errno != EEXIST)
      return hfc_error_set(HFC_EIO, "%s: cannot create folder: %s", tmp, strerror(errno));
    struct stat st;
    if (stat(tmp, &st) != 0 || !S_ISDIR(st.st_mode))
      return hfc_error_set(HFC_EIO, "%s: not a folder", tmp);
    tmp[i] = c;
  }
  return HFC_OK;
}

int hfc_path_mkdirs_for(const char *path) {
  const char *slash = strrchr(path, '/');
  if (!slash || slash == path) return HFC_OK;
  char dir[PATH_MAX];
  size_t n = (size_t)(slash - path);
  HFC_RETURN_ERROR_IF(n >= sizeof dir, HFC_ERANGE, "%s: path too long", path);
  memcpy(dir, path, n);
  dir[n] = '\0';
  return hfc_path_mkdirs(dir);
}

const char *hfc_path_basename(const char *path) {
  const char *s = strrchr(path, '/');
  return s ? s + 1 : path;
}

int hfc_path_join(char *buf, size_t cap, const char *dir, const char *name) {
  size_t dl = strlen(dir);
  int sep = dl > 0 && dir[dl - 1] != '/';
  int k = snprintf(buf, cap, "%s%s%s", dir, sep ? "/" : "", name);
  HFC_RETURN_ERROR_IF(k < 0 || (size_t)k >= cap, HFC_ERANGE, "%s/%s: path too long", dir, name);
  return HFC_OK;
}

int hfc_path_replace_ext(char *buf, size_t cap, const char *path, const char *new_ext) {
  const char *base = hfc_path_basename(path);
  const char *dot = strrchr(base, '.');
  size_t stem = (dot && dot != base) ? (size_t)(dot - path) : strlen(path);
  int k = snprintf(buf, cap, "%.*s%s", (int)stem, path, new_ext);
  HFC_RETURN_ERROR_IF(k < 0 || (size_t)k >= cap, HFC_ERANGE, "%s: path too long", path);
  return HFC_OK;
}

int hfc_path_exists(const char *path) {
  struct stat st;
  return stat(path, &st) == 0;
}

typedef struct {
  char *name;
  int idx;
} named_input;

static int cmp_named(const void *pa, const void *pb) {
  const named_input *a = pa, *b = pb;
  int c = strcmp(a->name, b->name);
  return c ? c : (a->idx > b->idx) - (a->idx < b->idx);
}

int hfc_path_find_output_collision(char *const *inputs, int n, const char *new_ext, int *later,
                                   int *earlier) {
  *later = *earlier = -1;
  if (n < 2) return 0;
  named_input *v = hfc_calloc_array((size_t)n, sizeof *v);
  if (!v) return HFC_ENOMEM;
  int rc = 0;
  for (int i = 0; i < n; i++) {
    const char *base = hfc_path_basename(inputs[i]);
    size_t cap = strlen(base) + (new_ext ? strlen(new_ext) : 0) + 1;
    v[i].idx = i;
    v[i].name = hfc_malloc_array(cap, 1);
    if (!v[i].name) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    if (new_ext)
      HFC_CHECK_GOTO(rc, hfc_path_replace_ext(v[i].name, cap, base, new_ext), out);
    else
      memcpy(v[i].name, base, cap);
  }
  /* Sorted by (name, index): in each run of equal names the first two entries are the earliest
   * input and the first one to repeat it; the answer is the run whose repeat comes first. */
  qsort(v, (size_t)n, sizeof *v, cmp_named);
  for (int i = 1; i < n; i++) {
    if (strcmp(v[i].name, v[i - 1].name) != 0) continue;
    if (i >= 2 && strcmp(v[i - 2].name, v[i].name) == 0) continue; /* not the run's first repeat */
    if (*later < 0 || v[i].idx < *later) {
      *later = v[i].idx;
      *earlier = v[i - 1].idx;
    }
  }
  rc = *later >= 0;
out:
  for (int i = 0; i < n; i++) free(v[i].name);
  free(v);
  return rc;
}
