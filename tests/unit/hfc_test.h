/* Shared helpers for the cmocka unit tests. Every numeric check states its tolerance. */
#ifndef HFC_TEST_H
#define HFC_TEST_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
/* cmocka needs the three headers above first. */
#include <cmocka.h>

/* |a - b| <= tol, with both values printed on failure. NaN never passes. */
#define HFC_ASSERT_NEAR(a, b, tol) \
  hfc__assert_near((double)(a), (double)(b), (double)(tol), #a, #b, __FILE__, __LINE__)
void hfc__assert_near(double a, double b, double tol, const char *sa, const char *sb,
                      const char *file, int line);

/* Asserts that expr returned a negative status and that the recorded message contains
 * `needle` (a file name, usually). */
#define HFC_ASSERT_FAILS_WITH(expr, needle) \
  hfc__assert_fails((expr), (needle), #expr, __FILE__, __LINE__)
void hfc__assert_fails(int rc, const char *needle, const char *expr, const char *file, int line);
/* Asserts success, printing the recorded message otherwise. */
#define HFC_ASSERT_OK(expr) hfc__assert_ok((expr), #expr, __FILE__, __LINE__)
void hfc__assert_ok(int rc, const char *expr, const char *file, int line);

/* A fresh, empty folder for this test process (under $HFC_TEST_TMP or /tmp); borrowed. */
const char *hfc_test_tmpdir(void);
/* Path of a file in hfc_test_tmpdir(); returns a static buffer cycling over 8 slots. */
const char *hfc_test_path(const char *name);
/* The shared real-data folder ($HFC_DATA_DIR), or NULL: tests then call skip(). */
const char *hfc_test_data_dir(void);
struct hfc_synth_opts;
/* Options for a synthetic studio rendered by a test: the preset's values (synth/hfc_synth.h)
 * with out_dir = dir, a copy (cap bytes) of hfc_test_path(name), and data_dir =
 * $HFC_DATA_DIR. Returns 0 and touches nothing when $HFC_DATA_DIR is not set (the caller skips),
 * 1 otherwise; a bad preset fails the test. o->out_dir borrows dir. */
int hfc_test_synth_opts(int preset, const char *name, char *dir, size_t cap,
                        struct hfc_synth_opts *o);
/* "$HFC_DATA_DIR/rel"; skips the calling test when $HFC_DATA_DIR is not set. Static buffer
 * cycling over 8 slots, like hfc_test_path. */
const char *hfc_test_data_path(const char *rel);
/* Writes n bytes to path (non-atomically: tests make corrupt files with it). */
void hfc_test_write_file(const char *path, const void *data, size_t n);
/* Makes path a sparse file of n zero bytes, so size limits can be tested without writing them. */
void hfc_test_write_sparse(const char *path, long long n);
/* Reads a whole file; caller frees with free(). NULL if missing or unreadable. */
uint8_t *hfc_test_read_file(const char *path, size_t *n);

/* Deterministic random numbers for tests (xorshift64*). */
typedef struct {
  uint64_t s;
} hfc_test_rng;
static inline uint64_t hfc_test_rng_next(hfc_test_rng *r) {
  r->s ^= r->s >> 12;
  r->s ^= r->s << 25;
  r->s ^= r->s >> 27;
  return r->s * 2685821657736338717ULL;
}
static inline double hfc_test_rng_uniform(hfc_test_rng *r) {
  return (double)(hfc_test_rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

#endif
