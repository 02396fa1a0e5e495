/* Unit tests of libcommon/core: errors, allocation, path templates, atomic files, images. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <dirent.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "core/hfc_progress.h"
#include "core/hfc_threads.h"

static int detect(int bad) {
  HFC_RETURN_ERROR_IF(bad, HFC_EFORMAT, "%s: not a PNG file", "x.png");
  return HFC_OK;
}
static int propagate(int bad) {
  HFC_FORWARD_IF_ERROR(detect(bad));
  return 7;
}

static void test_error_propagation(void **state) {
  (void)state;
  hfc_error_clear();
  assert_int_equal(propagate(0), 7);
  assert_string_equal(hfc_error_message(), "");
  assert_int_equal(propagate(1), HFC_EFORMAT);
  assert_string_equal(hfc_error_message(), "x.png: not a PNG file");
  assert_int_equal(hfc_error_code(), HFC_EFORMAT);
  assert_string_equal(hfc_status_str(HFC_EFORMAT), "format error");
}

static void test_alloc_overflow(void **state) {
  (void)state;
  assert_null(hfc_malloc_array(SIZE_MAX / 2, 4));
  assert_int_equal(hfc_error_code(), HFC_ENOMEM);
  assert_null(hfc_calloc_array((size_t)1 << 40, 1)); /* over HFC_ALLOC_LIMIT */
  void *p = hfc_malloc_array(0, 8);
  assert_non_null(p);
  free(p);
  size_t r;
  assert_int_equal(hfc_size_mul(3, 5, &r), 0);
  assert_int_equal(r, 15);
  assert_int_equal(hfc_size_mul(SIZE_MAX, 2, &r), -1);
}

static void test_path_templates(void **state) {
  (void)state;
  char buf[64];
  int64_t args[2] = {3, 12};
  HFC_ASSERT_OK(hfc_path_format(buf, sizeof buf, "images/cam%02d/%06d.png", args, 2));
  assert_string_equal(buf, "images/cam03/000012.png");
  HFC_ASSERT_OK(hfc_path_format(buf, sizeof buf, "100%%/%d", args, 1));
  assert_string_equal(buf, "100%/3");
  assert_int_equal(hfc_path_template_fields("a%d%3d%%%05d"), 3);
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, sizeof buf, "%s", args, 1), "only %d");
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, sizeof buf, "%n", args, 1), "only %d");
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, sizeof buf, "%*d", args, 1), "only %d");
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, sizeof buf, "%d", args, 2), "2 values");
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, 8, "cam%06d/%06d", args, 2), "too long");
  HFC_ASSERT_FAILS_WITH(hfc_path_format(buf, sizeof buf, "%099d", args, 1), "width");
  HFC_ASSERT_OK(hfc_path_replace_ext(buf, sizeof buf, "a.b/c.png", ".exr"));
  assert_string_equal(buf, "a.b/c.exr");
  HFC_ASSERT_OK(hfc_path_replace_ext(buf, sizeof buf, "a.b/c", ".exr"));
  assert_string_equal(buf, "a.b/c.exr");
}

static void test_output_collisions(void **state) {
  (void)state;
  char *distinct[] = {"a/f1.png", "b/f2.png", "f3.jpg"};
  int later, earlier;
  assert_int_equal(hfc_path_find_output_collision(distinct, 3, ".exr", &later, &earlier), 0);
  assert_int_equal(later, -1);
  /* f2.png and f2.jpg collide once the extension is replaced, not before; the smallest
   * repeating index wins (3 repeats 1 before 4 repeats 0), with the first earlier input. */
  char *inputs[] = {"x/f0.png", "x/f2.png", "y/f2.jpg", "z/f2.tif", "y/f0.png"};
  assert_int_equal(hfc_path_find_output_collision(inputs, 5, NULL, &later, &earlier), 1);
  assert_int_equal(later, 4);
  assert_int_equal(earlier, 0);
  assert_int_equal(hfc_path_find_output_collision(inputs, 5, ".exr", &later, &earlier), 1);
  assert_int_equal(later, 2);
  assert_int_equal(earlier, 1);
  assert_int_equal(hfc_path_find_output_collision(inputs, 1, ".exr", &later, &earlier), 0);
}

static int count_entries(const char *dir) {
  DIR *d = opendir(dir);
  int n = 0;
  for (struct dirent *e; (e = readdir(d));)
    if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
  closedir(d);
  return n;
}

static void test_atomic_files(void **state) {
  (void)state;
  char dir[4096];
  snprintf(dir, sizeof dir, "%s", hfc_test_path("atomic"));
  HFC_ASSERT_OK(hfc_path_mkdirs(dir));
  char path[4200];
  snprintf(path, sizeof path, "%s/out.txt", dir);
  HFC_ASSERT_OK(hfc_atomic_write_buffer(path, "old", 3));

  /* An aborted write leaves the old content and no temp file. */
  hfc_atomic_file *f;
  HFC_ASSERT_OK(hfc_atomic_open(path, &f));
  const char *tmp = hfc_atomic_tmp_path(f);
  assert_non_null(strstr(tmp, ".out.tmp-"));
  assert_string_equal(tmp + strlen(tmp) - 4, ".txt");
  fputs("garbage", hfc_atomic_fp(f));
  assert_int_equal(count_entries(dir), 2);
  hfc_atomic_abort(f);
  assert_int_equal(count_entries(dir), 1);
  size_t n;
  uint8_t *b = hfc_test_read_file(path, &n);
  assert_int_equal(n, 3);
  assert_memory_equal(b, "old", 3);
  free(b);

  /* A committed write replaces it. */
  HFC_ASSERT_OK(hfc_atomic_open(path, &f));
  fputs("new!", hfc_atomic_fp(f));
  HFC_ASSERT_OK(hfc_atomic_commit(f));
  b = hfc_test_read_file(path, &n);
  assert_int_equal(n, 4);
  assert_memory_equal(b, "new!", 4);
  free(b);
  assert_int_equal(count_entries(dir), 1);

  /* A missing folder is an error naming the destination. */
  char bad[4300];
  snprintf(bad, sizeof bad, "%s/no/such/dir/x.png", dir);
  HFC_ASSERT_FAILS_WITH(hfc_atomic_open(bad, &f), "no/such/dir/x.png: cannot create output");
  assert_null(f);
}

static void test_image_convert(void **state) {
  (void)state;
  hfc_image *a, *b, *c;
  HFC_ASSERT_OK(hfc_image_create(17, 5, 3, HFC_PIXEL_U8, &a));
  for (int y = 0; y < 5; y++) {
    uint8_t *r = hfc_image_row(a, y);
    for (int i = 0; i < 17 * 3; i++) r[i] = (uint8_t)((y * 51 + i * 7) & 255);
  }
  hfc_pixel_type types[] = {HFC_PIXEL_U16, HFC_PIXEL_F16, HFC_PIXEL_F32};
  for (int t = 0; t < 3; t++) {
    HFC_ASSERT_OK(hfc_image_convert(a, types[t], &b));
    HFC_ASSERT_OK(hfc_image_convert(b, HFC_PIXEL_U8, &c));
    for (int y = 0; y < 5; y++)
      assert_memory_equal(hfc_image_row(a, y), hfc_image_row(c, y), 17 * 3);
    hfc_image_free(b);
    hfc_image_free(c);
  }
  HFC_ASSERT_OK(hfc_image_convert(a, HFC_PIXEL_U16, &b));
  assert_int_equal(((uint16_t *)b->data)[1], ((uint8_t *)a->data)[1] * 257);
  hfc_image_free(b);
  hfc_image_free(a);
  HFC_ASSERT_FAILS_WITH(hfc_image_create(0, 5, 1, HFC_PIXEL_U8, &a), "out of range");
  HFC_ASSERT_FAILS_WITH(hfc_image_create(5, 5, 5, HFC_PIXEL_U8, &a), "channels");
}

static void test_half_float(void **state) {
  (void)state;
  /* Exhaustive: every half converts to float and back to itself (NaNs stay NaN). */
  for (uint32_t h = 0; h < 65536; h++) {
    float f = hfc_half_to_float((uint16_t)h);
    uint16_t back = hfc_float_to_half(f);
    if (isnan(f))
      assert_true(isnan(hfc_half_to_float(back)));
    else
      assert_int_equal(back, h);
  }
  HFC_ASSERT_NEAR(hfc_half_to_float(hfc_float_to_half(0.1f)), 0.1, 1e-4);
  assert_int_equal(hfc_float_to_half(65520.0f), 0x7c00); /* rounds to infinity */
  assert_int_equal(hfc_float_to_half(65519.0f), 0x7bff); /* largest finite */
  assert_int_equal(hfc_float_to_half(1e-9f), 0);
  assert_int_equal(hfc_float_to_half(-2.0f), 0xc000);
}

static int cli_flag, cli_int = 5, cli_choice;
static double cli_d = 1.5;
static const char *cli_s;
static const hfc_opt CLI_OPTS[] = {
    {"flag", 'f', HFC_OPT_FLAG, &cli_flag, NULL, "a flag", NULL, 0, 0},
    {"count", 'n', HFC_OPT_INT, &cli_int, "N", "a count", NULL, 1, 10},
    {"scale", 0, HFC_OPT_DOUBLE, &cli_d, "X", "a scale", NULL, 0, 0},
    {"name", 0, HFC_OPT_STRING, &cli_s, "S", "a name", NULL, 0, 0},
    {"to", 0, HFC_OPT_CHOICE, &cli_choice, "WHAT", "a mode", "contour|foreground|background", 0, 0},
    {0}};
static const hfc_tool CLI_TOOL = {"hfc-test", "tests", "hfc-test IN", NULL, "hfc-test x", CLI_OPTS,
                                  1,          2};

static int parse(int argc, const char **argv, int *argi) {
  return hfc_cli_parse(&CLI_TOOL, argc, (char **)argv, argi);
}

static void test_cli_parse(void **state) {
  (void)state;
  int argi;
  const char *ok[] = {"hfc-test", "-f", "in.png", "--count",    "7",         "--scale=2.5",
                      "--name",   "x",  "--to",   "background", "--threads", "1"};
  HFC_ASSERT_OK(parse(12, ok, &argi));
  assert_int_equal(cli_flag, 1);
  assert_int_equal(cli_int, 7);
  HFC_ASSERT_NEAR(cli_d, 2.5, 0);
  assert_string_equal(cli_s, "x");
  assert_int_equal(cli_choice, 2);
  assert_int_equal(hfc_threads_get(), 1);
  assert_string_equal(ok[argi], "in.png");
  const char *range[] = {"hfc-test", "-n", "11", "a"};
  HFC_ASSERT_FAILS_WITH(parse(4, range, &argi), "--count: 11 is not in [1, 10]");
  const char *nan[] = {"hfc-test", "--scale", "nan", "a"};
  HFC_ASSERT_FAILS_WITH(parse(4, nan, &argi), "not a finite number");
  const char *choice[] = {"hfc-test", "--to", "edge", "a"};
  HFC_ASSERT_FAILS_WITH(parse(4, choice, &argi), "not one of contour|foreground|background");
  const char *unknown[] = {"hfc-test", "--bogus", "a"};
  HFC_ASSERT_FAILS_WITH(parse(3, unknown, &argi), "unknown option --bogus");
  const char *missing[] = {"hfc-test", "a", "--count"};
  HFC_ASSERT_FAILS_WITH(parse(3, missing, &argi), "needs a value");
  const char *none[] = {"hfc-test"};
  HFC_ASSERT_FAILS_WITH(parse(1, none, &argi), "expected at least 1 argument");
  const char *many[] = {"hfc-test", "a", "b", "c"};
  HFC_ASSERT_FAILS_WITH(parse(4, many, &argi), "at most 2");
}

/* Runs body with stderr sent to a file and returns that file's contents (caller frees). */
static char *capture_stderr(void (*body)(void)) {
  const char *path = hfc_test_path("stderr.txt");
  fflush(stderr);
  int saved = dup(2);
  FILE *f = fopen(path, "w");
  dup2(fileno(f), 2);
  body();
  fflush(stderr);
  dup2(saved, 2);
  close(saved);
  fclose(f);
  size_t n;
  return (char *)hfc_test_read_file(path, &n);
}

static void progress_body(void) {
  hfc_progress_force(1);
  hfc_progress *p = hfc_progress_create("frames", 4);
  hfc_progress_update(p, 1); /* before a second has passed: not drawn */
  sleep(1);
  hfc_progress_add(p, 2); /* drawn: 3/4 */
  hfc_progress_update(p, 4);
  hfc_progress_free(p); /* final line: 4/4 */
  hfc_progress_force(0);
  p = hfc_progress_create("quiet", 2); /* forced off: never drawn */
  sleep(1);
  hfc_progress_update(p, 2);
  hfc_progress_free(p);
  hfc_progress_force(-1);
}

static void test_progress(void **state) {
  (void)state;
  char *err = capture_stderr(progress_body);
  assert_non_null(strstr(err, "frames ["));
  assert_non_null(strstr(err, "3/4"));
  assert_non_null(strstr(err, "4/4"));
  assert_null(strstr(err, "1/4"));
  assert_null(strstr(err, "quiet"));
  assert_int_equal(err[strlen(err) - 1], '\n');
  free(err);
}

static int batch_fn(void *ctx, int i) {
  int *ran = ctx;
  ran[i]++;
  if (i == 1 || i == 3) return hfc_error_set(HFC_EFORMAT, "item%d.png: not a PNG file", i);
  return HFC_OK;
}

static int batch_rc;
static int batch_ran[6];
static void batch_body(void) {
  batch_rc = hfc_cli_run_batch(&CLI_TOOL, "items", 6, batch_fn, batch_ran);
}

static void test_cli_batch(void **state) {
  (void)state;
  hfc_threads_set(1);
  char *err = capture_stderr(batch_body);
  assert_int_equal(batch_rc, 1);
  /* One thread: the first failure (item 1) stops the batch; item 3 never runs. */
  const int want[6] = {1, 1, 0, 0, 0, 0};
  for (int i = 0; i < 6; i++) assert_int_equal(batch_ran[i], want[i]);
  assert_string_equal(err, "hfc-test: item1.png: not a PNG file\n");
  free(err);
  /* Two threads: whatever the schedule, the reported failure is the first in item order. */
  hfc_threads_set(2);
  for (int k = 0; k < 20; k++) {
    memset(batch_ran, 0, sizeof batch_ran);
    err = capture_stderr(batch_body);
    assert_int_equal(batch_rc, 1);
    assert_int_equal(batch_ran[0], 1);
    assert_int_equal(batch_ran[1], 1);
    assert_string_equal(err, "hfc-test: item1.png: not a PNG file\n");
    free(err);
  }
}

static void log_body(void) {
  hfc_log_set_program("hfc-test");
  hfc_log_set_level(HFC_LOG_INFO);
  hfc_info("frame %d keyed", 3);
  hfc_debug("not shown at INFO");
  hfc_warn("screen colour %s", "guessed");
  hfc_log_set_level(HFC_LOG_ERROR); /* --quiet */
  hfc_warn("not shown when quiet");
  hfc_log_set_level(HFC_LOG_DEBUG); /* --verbose */
  hfc_debug("detail %.1f", 1.5);
  hfc_log_set_level(HFC_LOG_INFO);
}

static void test_log_levels(void **state) {
  (void)state;
  char *err = capture_stderr(log_body);
  assert_string_equal(err,
                      "hfc-test: frame 3 keyed\n"
                      "hfc-test: warning: screen colour guessed\n"
                      "hfc-test: detail 1.5\n");
  free(err);
}

static void test_image_sample(void **state) {
  (void)state;
  const uint8_t u8[3] = {0, 128, 255};
  const uint16_t u16[2] = {1, 65535};
  const uint16_t f16[3] = {0x3c00, 0x3800, 0x7c00}; /* 1.0, 0.5, +inf */
  const float f32[3] = {-2.5f, 7.0f, NAN};
  HFC_ASSERT_NEAR(hfc_image_sample_f32(u8, 0, HFC_PIXEL_U8), 0.0, 0.0);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(u8, 1, HFC_PIXEL_U8), 128.0 / 255.0, 1e-7);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(u8, 2, HFC_PIXEL_U8), 1.0, 1e-7);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(u16, 0, HFC_PIXEL_U16), 1.0 / 65535.0, 1e-12);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(u16, 1, HFC_PIXEL_U16), 1.0, 1e-7);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(f16, 0, HFC_PIXEL_F16), 1.0, 0.0);
  HFC_ASSERT_NEAR(hfc_image_sample_f32(f16, 1, HFC_PIXEL_F16), 0.5, 0.0);
  assert_true(isinf(hfc_image_sample_f32(f16, 2, HFC_PIXEL_F16)));
  HFC_ASSERT_NEAR(hfc_image_sample_f32(f32, 0, HFC_PIXEL_F32), -2.5,
                  0.0); /* data keeps its range */
  HFC_ASSERT_NEAR(hfc_image_sample_f32(f32, 1, HFC_PIXEL_F32), 7.0, 0.0);
  assert_true(isnan(hfc_image_sample_f32(f32, 2, HFC_PIXEL_F32)));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_error_propagation), cmocka_unit_test(test_alloc_overflow),
      cmocka_unit_test(test_path_templates),    cmocka_unit_test(test_atomic_files),
      cmocka_unit_test(test_image_convert),     cmocka_unit_test(test_half_float),
      cmocka_unit_test(test_cli_parse),         cmocka_unit_test(test_progress),
      cmocka_unit_test(test_cli_batch),         cmocka_unit_test(test_image_sample),
      cmocka_unit_test(test_log_levels),        cmocka_unit_test(test_output_collisions),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
