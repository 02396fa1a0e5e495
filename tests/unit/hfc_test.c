#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <ftw.h>
#include <unistd.h>

#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_path.h"
#include "synth/hfc_synth.h"

void hfc__assert_near(double a, double b, double tol, const char *sa, const char *sb,
                      const char *file, int line) {
  if (fabs(a - b) <= tol) return;
  print_error("%s = %.9g vs %s = %.9g differ by %.3g > %.3g\n", sa, a, sb, b, fabs(a - b), tol);
  _fail(file, line);
}

void hfc__assert_fails(int rc, const char *needle, const char *expr, const char *file, int line) {
  if (rc >= 0) {
    print_error("%s succeeded (rc %d) but should have failed\n", expr, rc);
    _fail(file, line);
  }
  if (needle && !strstr(hfc_error_message(), needle)) {
    print_error("%s: message \"%s\" does not contain \"%s\"\n", expr, hfc_error_message(), needle);
    _fail(file, line);
  }
}

void hfc__assert_ok(int rc, const char *expr, const char *file, int line) {
  if (rc >= 0) return;
  print_error("%s failed (rc %d): %s\n", expr, rc, hfc_error_message());
  _fail(file, line);
}

static char tmp_dir[4096];
static pid_t tmp_owner; /* a forked child that exits must not remove its parent's folder */

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
  (void)st, (void)flag, (void)ftw;
  remove(path); /* keep going: a leftover is harmless */
  return 0;
}

/* Every test binary made one more unit-XXXXXX folder that nothing removed (170 of them in a
 * day's build tree). HFC_KEEP_TMP=1 keeps it for a post-mortem. */
static void remove_tmpdir(void) {
  const char *keep = getenv("HFC_KEEP_TMP");
  if (tmp_dir[0] && getpid() == tmp_owner && !(keep && *keep && strcmp(keep, "0")))
    nftw(tmp_dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

const char *hfc_test_tmpdir(void) {
  char *dir = tmp_dir;
  if (dir[0]) return dir;
  tmp_owner = getpid();
  atexit(remove_tmpdir);
  const char *base = getenv("HFC_TEST_TMP");
  if (!base || !*base) base = "/tmp";
  hfc_path_mkdirs(base);
  snprintf(dir, sizeof tmp_dir, "%s/unit-XXXXXX", base);
  if (!mkdtemp(dir)) {
    snprintf(dir, sizeof tmp_dir, "/tmp/hfc-unit-%d", (int)getpid());
    hfc_path_mkdirs(dir);
  }
  return dir;
}

const char *hfc_test_path(const char *name) {
  static char slots[8][4096];
  static int next;
  char *p = slots[next++ & 7];
  snprintf(p, 4096, "%s/%s", hfc_test_tmpdir(), name);
  return p;
}

const char *hfc_test_data_dir(void) {
  const char *d = getenv("HFC_DATA_DIR");
  return (d && *d) ? d : NULL;
}

int hfc_test_synth_opts(int preset, const char *name, char *dir, size_t cap,
                        struct hfc_synth_opts *o) {
  const char *data = hfc_test_data_dir();
  if (!data) return 0;
  snprintf(dir, cap, "%s", hfc_test_path(name));
  HFC_ASSERT_OK(hfc_synth_opts_preset(preset, o));
  o->out_dir = dir;
  o->data_dir = data;
  return 1;
}

const char *hfc_test_data_path(const char *rel) {
  const char *dir = hfc_test_data_dir();
  if (!dir) skip();
  static char slots[8][4096];
  static int next;
  char *p = slots[next++ & 7];
  snprintf(p, 4096, "%s/%s", dir, rel);
  return p;
}

void hfc_test_write_file(const char *path, const void *data, size_t n) {
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  if (n) assert_int_equal(fwrite(data, 1, n, f), n);
  fclose(f);
}

void hfc_test_write_sparse(const char *path, long long n) {
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  assert_int_equal(ftruncate(fileno(f), (off_t)n), 0);
  fclose(f);
}

uint8_t *hfc_test_read_file(const char *path, size_t *n) {
  uint8_t *buf;
  if (hfc_file_read_all(path, HFC_FILE_NO_LIMIT, &buf, n) < 0) return NULL;
  return buf;
}
