/* Unit tests of libcommon/core/hfc_file: whole-file reads, their limit and their messages. */
#include "hfc_test.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/hfc_error.h"
#include "core/hfc_file.h"

/* Fails unless the call failed with exactly this status and exactly this message. */
static void expect_error(const char *path, size_t max, int code, const char *message) {
  uint8_t *buf = (uint8_t *)"sentinel";
  size_t n = 99;
  int rc = hfc_file_read_all(path, max, &buf, &n);
  assert_int_equal(rc, code);
  assert_int_equal(hfc_error_code(), code);
  assert_string_equal(hfc_error_message(), message);
  assert_null(buf);
  assert_int_equal(n, 0);
}

static void test_contents(void **state) {
  (void)state;
  /* Bytes come back exactly, NUL bytes included, with one NUL after them. */
  const char data[] = "solo 1\0two\nthree\r\n";
  const char *p = hfc_test_path("text.txt");
  hfc_test_write_file(p, data, sizeof data - 1);
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_file_read_all(p, HFC_FILE_NO_LIMIT, &buf, &n));
  assert_int_equal(n, sizeof data - 1);
  assert_memory_equal(buf, data, sizeof data - 1);
  assert_int_equal(buf[n], 0);
  free(buf);
  /* Exactly at the limit is accepted; one byte over is refused from the size. */
  HFC_ASSERT_OK(hfc_file_read_all(p, sizeof data - 1, &buf, &n));
  assert_int_equal(n, 18);
  free(buf);
  char msg[4200];
  snprintf(msg, sizeof msg, "%s: 18 bytes, more than the 17-byte limit", p);
  expect_error(p, 17, HFC_ERANGE, msg);

  /* An empty file is a valid, empty string. */
  const char *e = hfc_test_path("empty.txt");
  hfc_test_write_file(e, "", 0);
  HFC_ASSERT_OK(hfc_file_read_all(e, 0, &buf, &n));
  assert_int_equal(n, 0);
  assert_non_null(buf);
  assert_int_equal(buf[0], 0);
  free(buf);

  /* A file larger than the first 64 KiB guess of a device, and several buffer doublings. */
  size_t big_n = 300001;
  uint8_t *big = malloc(big_n);
  assert_non_null(big);
  hfc_test_rng rng = {12345};
  for (size_t i = 0; i < big_n; i++) big[i] = (uint8_t)(hfc_test_rng_next(&rng) >> 56);
  const char *bp = hfc_test_path("big.bin");
  hfc_test_write_file(bp, big, big_n);
  HFC_ASSERT_OK(hfc_file_read_all(bp, big_n, &buf, &n));
  assert_int_equal(n, big_n);
  assert_memory_equal(buf, big, big_n);
  free(buf);
  free(big);
}

static void test_devices(void **state) {
  (void)state;
  /* Devices report size 0: the stream is read until its end, or until it passes the limit. */
  uint8_t *buf;
  size_t n;
  HFC_ASSERT_OK(hfc_file_read_all("/dev/null", 10, &buf, &n));
  assert_int_equal(n, 0);
  assert_int_equal(buf[0], 0);
  free(buf);
  expect_error("/dev/zero", 10, HFC_ERANGE, "/dev/zero: more than the 10-byte limit");
  expect_error("/dev/zero", (size_t)1 << 20, HFC_ERANGE, "/dev/zero: more than the 1 MiB limit");
}

static void test_errors(void **state) {
  (void)state;
  char msg[4200];
  const char *missing = hfc_test_path("missing.txt");
  snprintf(msg, sizeof msg, "%s: no such file", missing);
  expect_error(missing, HFC_FILE_NO_LIMIT, HFC_ENOENT, msg);

  snprintf(msg, sizeof msg, "%s: is a folder, not a file", hfc_test_tmpdir());
  expect_error(hfc_test_tmpdir(), HFC_FILE_NO_LIMIT, HFC_EINVAL, msg);

  /* Sparse files: the size check needs no reading, so 17 MiB and 3 GiB cost nothing. */
  const char *huge = hfc_test_path("huge.json");
  hfc_test_write_sparse(huge, 17LL << 20);
  snprintf(msg, sizeof msg, "%s: 17825792 bytes, more than the 16 MiB limit", huge);
  expect_error(huge, (size_t)16 << 20, HFC_ERANGE, msg);
  hfc_test_write_sparse(huge, 3LL << 30);
  snprintf(msg, sizeof msg, "%s: 3221225472 bytes, more than the 2 GiB limit", huge);
  expect_error(huge, (size_t)2 << 30, HFC_ERANGE, msg);
  unlink(huge);

  /* A path through a regular file is not "no such file": the OS reason is kept. */
  const char *plain = hfc_test_path("plain.txt");
  hfc_test_write_file(plain, "x", 1);
  char below[4200];
  snprintf(below, sizeof below, "%s/inside.txt", plain);
  snprintf(msg, sizeof msg, "%s: cannot open: Not a directory", below);
  expect_error(below, HFC_FILE_NO_LIMIT, HFC_EIO, msg);

  /* Unreadable file (root reads anything, so only as another user). */
  if (geteuid() != 0) {
    assert_int_equal(chmod(plain, 0), 0);
    snprintf(msg, sizeof msg, "%s: cannot open: Permission denied", plain);
    expect_error(plain, HFC_FILE_NO_LIMIT, HFC_EIO, msg);
    chmod(plain, 0600);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_contents),
      cmocka_unit_test(test_devices),
      cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
