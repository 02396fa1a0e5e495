#include "io/hfc_camslurp.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

int hfc__camslurp_read(const char *path, size_t max_bytes, char **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  int rc = HFC_OK;
  char *data = NULL;
  FILE *f = fopen(path, "rb");
  if (!f) {
    int e = errno;
    return hfc_error_set(e == ENOENT ? HFC_ENOENT : HFC_EIO, "%s: %s", path,
                         e == ENOENT ? "no such file" : strerror(e));
  }
  struct stat st;
  if (fstat(fileno(f), &st) != 0)
    HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot read: %s", path, strerror(errno));
  if (S_ISDIR(st.st_mode)) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: is a folder, not a file", path);
  /* Read by chunks rather than trusting st_size, so pipes and growing files also work. */
  size_t cap = S_ISREG(st.st_mode) && st.st_size > 0 ? (size_t)st.st_size + 1 : 65536, len = 0;
  if (cap > max_bytes + 1) cap = max_bytes + 1;
  data = hfc_malloc_array(cap, 1);
  if (!data) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
  for (;;) {
    if (len + 1 >= cap) {
      if (cap > max_bytes) {
        if (fgetc(f) == EOF && !ferror(f)) break;
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s: larger than %zu bytes", path, max_bytes);
      }
      size_t ncap = cap * 2 > max_bytes + 1 ? max_bytes + 1 : cap * 2;
      char *p = hfc_realloc_array(data, ncap, 1);
      if (!p) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
      data = p;
      cap = ncap;
    }
    size_t got = fread(data + len, 1, cap - 1 - len, f);
    len += got;
    if (got == 0) {
      if (ferror(f)) HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: read error", path);
      break;
    }
  }
  data[len] = '\0';
  *buf = data;
  *n = len;
  data = NULL;
out:
  free(data);
  fclose(f);
  return rc;
}
