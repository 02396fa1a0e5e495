#include "core/hfc_atomic.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

struct hfc_atomic_file {
  char *path; /* destination */
  char *tmp;  /* temp file beside it */
  FILE *fp;
  int slot; /* index in g_pending, -1 if the table was full */
};

/* Temp paths the signal handler must remove. Plain pointers to heap strings that stay alive
 * while registered; unlink is async-signal-safe. */
#define PENDING_SLOTS 256
static char *_Atomic g_pending[PENDING_SLOTS];

static int pending_add(char *tmp) {
  for (int i = 0; i < PENDING_SLOTS; i++) {
    char *expected = NULL;
    if (atomic_compare_exchange_strong(&g_pending[i], &expected, tmp)) return i;
  }
  return -1;
}

static void pending_remove(int slot) {
  if (slot >= 0) atomic_store(&g_pending[slot], NULL);
}

static void on_signal(int sig) {
  for (int i = 0; i < PENDING_SLOTS; i++) {
    char *p = atomic_load(&g_pending[i]);
    if (p) unlink(p);
  }
  signal(sig, SIG_DFL);
  raise(sig);
}

void hfc_atomic_install_signal_cleanup(void) {
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGHUP, &sa, NULL);
}

static void free_handle(hfc_atomic_file *f) {
  pending_remove(f->slot);
  free(f->path);
  free(f->tmp);
  free(f);
}

int hfc_atomic_open(const char *path, hfc_atomic_file **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(!path || !*path, HFC_EINVAL, "empty output path");
  const char *slash = strrchr(path, '/');
  size_t dir_len = slash ? (size_t)(slash - path + 1) : 0;
  const char *base = path + dir_len;
  HFC_RETURN_ERROR_IF(!*base, HFC_EINVAL, "%s: output path names a folder", path);
  const char *dot = strrchr(base, '.');
  const char *ext = (dot && dot != base) ? dot : "";

  hfc_atomic_file *f = calloc(1, sizeof *f);
  HFC_RETURN_ERROR_IF(!f, HFC_ENOMEM, "out of memory");
  f->slot = -1;
  f->path = hfc_strdup(path);
  size_t cap = strlen(path) + 32;
  f->tmp = hfc_malloc_array(cap, 1);
  if (!f->path || !f->tmp) {
    free_handle(f);
    return HFC_ENOMEM;
  }
  snprintf(f->tmp, cap, "%.*s.%.*s.tmp-XXXXXX%s", (int)dir_len, path,
           (int)(strlen(base) - strlen(ext)), base, ext);
  int fd = mkstemps(f->tmp, (int)strlen(ext));
  if (fd < 0) {
    int e = errno;
    free_handle(f);
    return hfc_error_set(e == ENOENT ? HFC_ENOENT : HFC_EIO, "%s: cannot create output: %s", path,
                         strerror(e));
  }
  /* mkstemp makes 0600; outputs are ordinary data files, so honour the umask like open(2). */
  mode_t mask = umask(0);
  umask(mask);
  fchmod(fd, 0666 & ~mask);
  f->slot = pending_add(f->tmp);
  f->fp = fdopen(fd, "wb");
  if (!f->fp) {
    int e = errno;
    close(fd);
    unlink(f->tmp);
    free_handle(f);
    return hfc_error_set(HFC_EIO, "%s: cannot open output: %s", path, strerror(e));
  }
  *out = f;
  return HFC_OK;
}

FILE *hfc_atomic_fp(hfc_atomic_file *f) { return f ? f->fp : NULL; }
const char *hfc_atomic_tmp_path(const hfc_atomic_file *f) { return f ? f->tmp : NULL; }

int hfc_atomic_close_stream(hfc_atomic_file *f) {
  if (!f || !f->fp) return HFC_OK;
  int bad = fclose(f->fp) != 0;
  f->fp = NULL;
  HFC_RETURN_ERROR_IF(bad, HFC_EIO, "%s: cannot write output: %s", f->path, strerror(errno));
  return HFC_OK;
}

static int fsync_dir_of(const char *path) {
  const char *slash = strrchr(path, '/');
  char dir[PATH_MAX];
  if (slash) {
    size_t n = (size_t)(slash - path);
    if (n == 0) n = 1; /* "/file" */
    if (n >= sizeof dir) return 0;
    memcpy(dir, path, n);
    dir[n] = '\0';
  } else {
    strcpy(dir, ".");
  }
  int fd = open(dir, O_RDONLY | O_DIRECTORY);
  if (fd < 0) return 0; /* best effort: the rename itself already happened */
  fsync(fd);
  close(fd);
  return 0;
}

int hfc_atomic_commit(hfc_atomic_file *f) {
  HFC_RETURN_ERROR_IF(!f, HFC_EINVAL, "hfc_atomic_commit: NULL handle");
  int rc = HFC_OK;
  if (f->fp) {
    if (fflush(f->fp) != 0 || ferror(f->fp))
      HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: cannot write output: %s", f->path, strerror(errno));
    if (fsync(fileno(f->fp)) != 0)
      HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: cannot sync output: %s", f->path, strerror(errno));
    FILE *fp = f->fp;
    f->fp = NULL;
    if (fclose(fp) != 0)
      HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: cannot write output: %s", f->path, strerror(errno));
  } else {
    int fd = open(f->tmp, O_RDONLY);
    if (fd < 0)
      HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: temp file vanished: %s", f->path, strerror(errno));
    int bad = fsync(fd) != 0;
    close(fd);
    if (bad)
      HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: cannot sync output: %s", f->path, strerror(errno));
  }
  if (rename(f->tmp, f->path) != 0)
    HFC_FAIL_GOTO(rc, fail, HFC_EIO, "%s: cannot replace output: %s", f->path, strerror(errno));
  fsync_dir_of(f->path);
  free_handle(f);
  return HFC_OK;
fail:
  hfc_atomic_abort(f);
  return rc;
}

void hfc_atomic_abort(hfc_atomic_file *f) {
  if (!f) return;
  if (f->fp) fclose(f->fp);
  unlink(f->tmp);
  free_handle(f);
}

int hfc_atomic_write_buffer(const char *path, const void *data, size_t n) {
  hfc_atomic_file *f;
  HFC_FORWARD_IF_ERROR(hfc_atomic_open(path, &f));
  if (n && fwrite(data, 1, n, hfc_atomic_fp(f)) != n) {
    int e = errno;
    hfc_atomic_abort(f);
    return hfc_error_set(HFC_EIO, "%s: cannot write output: %s", path, strerror(e));
  }
  return hfc_atomic_commit(f);
}
