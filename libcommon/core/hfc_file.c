#include "core/hfc_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* "16 GiB", "64 MiB" or "10-byte": limits are usually round, and "the 67108864-byte limit"
 * would make the user do the arithmetic. */
static void format_limit(char *s, size_t cap, size_t max_bytes) {
  if (max_bytes >= ((size_t)1 << 30) && max_bytes % ((size_t)1 << 30) == 0)
    snprintf(s, cap, "%zu GiB", max_bytes >> 30);
  else if (max_bytes >= ((size_t)1 << 20) && max_bytes % ((size_t)1 << 20) == 0)
    snprintf(s, cap, "%zu MiB", max_bytes >> 20);
  else
    snprintf(s, cap, "%zu-byte", max_bytes);
}

static int too_large(const char *path, size_t max_bytes, long long known_size) {
  char lim[48];
  format_limit(lim, sizeof lim, max_bytes);
  if (known_size >= 0)
    return hfc_error_set(HFC_ERANGE, "%s: %lld bytes, more than the %s limit", path, known_size,
                         lim);
  return hfc_error_set(HFC_ERANGE, "%s: more than the %s limit", path, lim);
}

int hfc_file_read_all(const char *path, size_t max_bytes, uint8_t **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    int e = errno;
    return e == ENOENT ? hfc_error_set(HFC_ENOENT, "%s: no such file", path)
                       : hfc_error_set(HFC_EIO, "%s: cannot open: %s", path, strerror(e));
  }
  int rc = HFC_OK;
  uint8_t *b = NULL;
  /* Keeps cap = max + 1 from overflowing; no allocation gets near this anyway. */
  size_t max = max_bytes < SIZE_MAX / 4 ? max_bytes : SIZE_MAX / 4;
  struct stat st;
  if (fstat(fd, &st) != 0)
    HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot stat: %s", path, strerror(errno));
  if (S_ISDIR(st.st_mode)) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: is a folder, not a file", path);
  if (S_ISREG(st.st_mode) && (unsigned long long)st.st_size > (unsigned long long)max) {
    rc = too_large(path, max, (long long)st.st_size);
    goto out;
  }
  /* st_size is only the first guess: pipes, devices and /proc files report 0, and a file may
   * grow while we read it, so the buffer grows until read() says end of file. */
  size_t cap = S_ISREG(st.st_mode) && st.st_size > 0 ? (size_t)st.st_size + 1 : 65536, len = 0;
  if (cap > max + 1) cap = max + 1;
  if (!(b = hfc_malloc_array(cap, 1)))
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
  for (;;) {
    if (len + 1 >= cap) {
      if (cap > max) { /* holds max bytes: one more byte means the file is too large */
        uint8_t probe;
        ssize_t got = read(fd, &probe, 1);
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot read: %s", path, strerror(errno));
        if (got == 0) break;
        rc = too_large(path, max, -1);
        goto out;
      }
      size_t ncap = cap > (max + 1) / 2 ? max + 1 : cap * 2;
      uint8_t *nb = hfc_realloc_array(b, ncap, 1);
      if (!nb) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
      b = nb;
      cap = ncap;
    }
    ssize_t got = read(fd, b + len, cap - 1 - len);
    if (got < 0) {
      if (errno == EINTR) continue;
      HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot read: %s", path, strerror(errno));
    }
    if (got == 0) break;
    len += (size_t)got;
  }
  b[len] = 0;
  *buf = b;
  *n = len;
  b = NULL;
out:
  free(b);
  close(fd);
  return rc;
}
