/* posix_spawnp with file actions that point stdout and stderr at the log (or a pipe), then
 * waitpid. No shell is involved at any point. */
#include "calib/hfc_colmap_run.h"

#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

extern char **environ;

const char *hfc_colmap_program(void) {
  const char *p = getenv("HFC_COLMAP");
  return p && *p ? p : "colmap";
}

/* argv for posix_spawnp: program, args..., NULL. Caller frees the array (not the strings). */
static char **make_argv(const char *const *args) {
  size_t n = 0;
  while (args[n]) n++;
  char **argv = hfc_malloc_array(n + 2, sizeof *argv);
  if (!argv) return NULL;
  argv[0] = (char *)hfc_colmap_program();
  for (size_t i = 0; i < n; i++) argv[i + 1] = (char *)args[i];
  argv[n + 1] = NULL;
  return argv;
}

/* Starts the program with stdout and stderr on fd; *pid on success. */
static int spawn_to_fd(char **argv, int fd, int close_fd, pid_t *pid) {
  posix_spawn_file_actions_t fa;
  int e = posix_spawn_file_actions_init(&fa);
  if (e) return hfc_error_set(HFC_ENOMEM, "posix_spawn_file_actions_init: %s", strerror(e));
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&fa, fd, STDERR_FILENO);
  if (close_fd >= 0) posix_spawn_file_actions_addclose(&fa, close_fd);
  e = posix_spawnp(pid, argv[0], &fa, NULL, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (e)
    return hfc_error_set(HFC_ENOENT, "%s: cannot run COLMAP (%s); install colmap or set HFC_COLMAP",
                         argv[0], strerror(e));
  return HFC_OK;
}

static int wait_child(pid_t pid, int *status) {
  for (;;) {
    if (waitpid(pid, status, 0) >= 0) return HFC_OK;
    if (errno != EINTR) return hfc_error_set(HFC_EIO, "waitpid: %s", strerror(errno));
  }
}

static int is_error_line(const char *s, size_t n) {
  static const char *const keys[] = {"ERROR", "Error", "error", "Check failed", "Failed", "failed",
                                     "terminate called", "what():"};
  /* glog: "E1213 10:00:00.000000 1234 file.cc:12] ..." or "F1213 ...". */
  if (n > 6 && (s[0] == 'E' || s[0] == 'F') && s[1] >= '0' && s[1] <= '9' && s[5] == ' ')
    return 1;
  for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++) {
    size_t m = strlen(keys[k]);
    for (size_t i = 0; i + m <= n; i++)
      if (memcmp(s + i, keys[k], m) == 0) return 1;
  }
  return 0;
}

void hfc_colmap_last_error_line(const char *text, char *line, size_t cap) {
  const char *best = NULL, *last = NULL;
  size_t best_n = 0, last_n = 0;
  if (cap == 0) return;
  line[0] = '\0';
  if (!text) return;
  for (const char *p = text; *p;) {
    const char *e = strchr(p, '\n');
    size_t n = e ? (size_t)(e - p) : strlen(p);
    const char *s = p;
    size_t m = n;
    while (m && (*s == ' ' || *s == '\t' || *s == '\r')) s++, m--;
    while (m && (s[m - 1] == ' ' || s[m - 1] == '\r' || s[m - 1] == '\t')) m--;
    if (m) {
      last = s, last_n = m;
      if (is_error_line(s, m)) best = s, best_n = m;
    }
    if (!e) break;
    p = e + 1;
  }
  if (!best) best = last, best_n = last_n;
  if (!best) return;
  if (best_n >= cap) best_n = cap - 1;
  memcpy(line, best, best_n);
  line[best_n] = '\0';
}

/* The bytes of the log from offset on (at most 1 MiB from its end), NUL-terminated. */
static char *read_log_tail(const char *path, long offset) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *buf = NULL;
  if (fseek(f, 0, SEEK_END) != 0) goto out;
  long end = ftell(f);
  if (end < offset) goto out;
  if (end - offset > (1L << 20)) offset = end - (1L << 20);
  if (fseek(f, offset, SEEK_SET) != 0) goto out;
  size_t n = (size_t)(end - offset);
  buf = hfc_malloc_array(n + 1, 1);
  if (!buf) goto out;
  n = fread(buf, 1, n, f);
  buf[n] = '\0';
out:
  fclose(f);
  return buf;
}

int hfc_colmap_exec(const char *const *args, const char *log_path) {
  int rc = HFC_OK, status = 0;
  pid_t pid;
  char **argv = make_argv(args);
  if (!argv) return HFC_ENOMEM;
  int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot open the log: %s", log_path, strerror(errno));
  /* A header naming the command, so that the log reads as a transcript of the run. */
  struct stat st;
  long offset = fstat(fd, &st) == 0 ? (long)st.st_size : 0;
  {
    FILE *hf = fdopen(dup(fd), "a");
    if (hf) {
      fputs("$", hf);
      for (size_t i = 0; argv[i]; i++) fprintf(hf, " %s", argv[i]);
      fputs("\n", hf);
      fclose(hf);
    }
  }
  /* The child gets its own copy without O_CLOEXEC through dup2 in the file actions. */
  HFC_CHECK_GOTO(rc, spawn_to_fd(argv, fd, -1, &pid), out);
  HFC_CHECK_GOTO(rc, wait_child(pid, &status), out);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    char line[512], how[64];
    char *tail = read_log_tail(log_path, offset);
    hfc_colmap_last_error_line(tail, line, sizeof line);
    free(tail);
    if (WIFEXITED(status))
      snprintf(how, sizeof how, "exit %d", WEXITSTATUS(status));
    else
      snprintf(how, sizeof how, "signal %d", WIFSIGNALED(status) ? WTERMSIG(status) : -1);
    rc = hfc_error_set(HFC_EINTERNAL, "colmap %s failed (%s): %s (log: %s)", args[0], how,
                       line[0] ? line : "no output", log_path);
  }
out:
  if (fd >= 0) close(fd);
  free(argv);
  return rc;
}

int hfc_colmap_capture(const char *const *args, size_t max_bytes, char **out) {
  int rc = HFC_OK, status = 0, p[2] = {-1, -1};
  pid_t pid;
  char *buf = NULL;
  size_t n = 0;
  *out = NULL;
  char **argv = make_argv(args);
  if (!argv) return HFC_ENOMEM;
  if (pipe2(p, O_CLOEXEC) != 0) HFC_FAIL_GOTO(rc, out, HFC_EIO, "pipe: %s", strerror(errno));
  HFC_CHECK_GOTO(rc, spawn_to_fd(argv, p[1], -1, &pid), out);
  close(p[1]);
  p[1] = -1;
  buf = hfc_malloc_array(max_bytes + 1, 1);
  if (!buf) {
    rc = HFC_ENOMEM;
    close(p[0]);
    p[0] = -1;
    wait_child(pid, &status);
    goto out;
  }
  for (;;) {
    char chunk[4096];
    ssize_t k = read(p[0], chunk, sizeof chunk);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) break;
    size_t take = (size_t)k;
    if (take > max_bytes - n) take = max_bytes - n;
    memcpy(buf + n, chunk, take);
    n += take;
  }
  buf[n] = '\0';
  HFC_CHECK_GOTO(rc, wait_child(pid, &status), out);
  *out = buf;
  buf = NULL;
out:
  if (p[0] >= 0) close(p[0]);
  if (p[1] >= 0) close(p[1]);
  free(buf);
  free(argv);
  return rc;
}

int hfc_colmap_version(char *version, size_t cap, int *has_cuda) {
  static const char *const args[] = {"-h", NULL};
  char *text = NULL;
  HFC_FORWARD_IF_ERROR(hfc_colmap_capture(args, 1 << 16, &text));
  int rc = HFC_OK;
  const char *p = strstr(text, "COLMAP ");
  if (!p) {
    rc = hfc_error_set(HFC_EFORMAT, "%s -h: not COLMAP's banner", hfc_colmap_program());
    goto out;
  }
  p += 7;
  if (version && cap) {
    size_t k = 0;
    while (p[k] && p[k] != ' ' && p[k] != '\n' && p[k] != '(' && k + 1 < cap) k++;
    memcpy(version, p, k);
    version[k] = '\0';
  }
  if (has_cuda) {
    const char *eol = strchr(p, '\n');
    const char *eol2 = eol ? strchr(eol + 1, '\n') : NULL; /* the banner spans two lines */
    size_t span = eol2 ? (size_t)(eol2 - p) : strlen(p);
    char *banner = hfc_malloc_array(span + 1, 1);
    if (!banner) {
      rc = HFC_ENOMEM;
      goto out;
    }
    memcpy(banner, p, span);
    banner[span] = '\0';
    *has_cuda = strstr(banner, "without CUDA") ? 0 : strstr(banner, "with CUDA") ? 1 : 0;
    free(banner);
  }
out:
  free(text);
  return rc;
}
