/* Unit tests of render/hfc_sh: the basis against METHOD.md's formula, finite-difference checks
 * of every Jacobian, and the lighting file (round trip, hostile files). */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/hfc_error.h"
#include "render/hfc_sh.h"

static void random_coeffs(hfc_test_rng *rng, double c[27]) {
  for (int i = 0; i < 27; i++) c[i] = hfc_test_rng_uniform(rng) * 2 - 1;
}

static void test_basis_formula(void **state) {
  (void)state;
  double n[3] = {0.36, -0.48, 0.8}, y[9];
  hfc_sh_basis(n, y, NULL);
  double x = n[0], yy = n[1], z = n[2];
  double want[9] = {1, yy, z, x, x * yy, yy * z, 3 * z * z - 1, x * z, x * x - yy * yy};
  for (int k = 0; k < 9; k++) HFC_ASSERT_NEAR(y[k], want[k], 1e-15);
  /* shade is linear in the coefficients with the basis as design row; unnormalised input */
  double c[27], s[3], n2[3] = {0.72, -0.96, 1.6};
  hfc_test_rng rng = {7};
  random_coeffs(&rng, c);
  assert_int_equal(hfc_sh_shade(c, n2, s), 0);
  for (int ch = 0; ch < 3; ch++) {
    double e = 0;
    for (int k = 0; k < 9; k++) e += c[9 * ch + k] * want[k];
    HFC_ASSERT_NEAR(s[ch], e, 1e-14);
  }
  double zero[3] = {0, 0, 0};
  assert_int_equal(hfc_sh_shade(c, zero, s), 1);
  assert_true(isnan(s[0]));
}

/* Central differences with step h on each input; relative error max(1, |J|). */
static double worst_rel;
static void check(double analytic, double num, double tol, const char *what, int i, int j) {
  double rel = fabs(analytic - num) / fmax(1.0, fabs(analytic));
  if (rel > worst_rel) worst_rel = rel;
  if (!(rel <= tol)) {
    print_error("%s[%d][%d]: analytic %.12g numeric %.12g\n", what, i, j, analytic, num);
    fail();
  }
}

static void test_gradients(void **state) {
  (void)state;
  hfc_test_rng rng = {99};
  worst_rel = 0;
  for (int trial = 0; trial < 20; trial++) {
    double c[27], n[3], a[3], col[3], Jc[81], Jn[9], Ja[9], y[9], dy[27];
    random_coeffs(&rng, c);
    for (int k = 0; k < 3; k++) {
      n[k] = (hfc_test_rng_uniform(&rng) * 2 - 1) * 3;
      a[k] = hfc_test_rng_uniform(&rng);
    }
    assert_int_equal(hfc_sh_color(c, n, a, col, Jc, Jn, Ja), 0);
    const double h = 1e-6;
    double cp[3], cm[3];
    for (int j = 0; j < 27; j++) {
      double c2[27];
      memcpy(c2, c, sizeof c2);
      c2[j] = c[j] + h;
      hfc_sh_color(c2, n, a, cp, NULL, NULL, NULL);
      c2[j] = c[j] - h;
      hfc_sh_color(c2, n, a, cm, NULL, NULL, NULL);
      for (int i = 0; i < 3; i++) check(Jc[27 * i + j], (cp[i] - cm[i]) / (2 * h), 1e-6, "Jc", i, j);
    }
    for (int j = 0; j < 3; j++) {
      double n2[3], a2[3];
      memcpy(n2, n, sizeof n2);
      n2[j] = n[j] + h;
      hfc_sh_color(c, n2, a, cp, NULL, NULL, NULL);
      n2[j] = n[j] - h;
      hfc_sh_color(c, n2, a, cm, NULL, NULL, NULL);
      for (int i = 0; i < 3; i++) check(Jn[3 * i + j], (cp[i] - cm[i]) / (2 * h), 1e-6, "Jn", i, j);
      memcpy(a2, a, sizeof a2);
      a2[j] = a[j] + h;
      hfc_sh_color(c, n, a2, cp, NULL, NULL, NULL);
      a2[j] = a[j] - h;
      hfc_sh_color(c, n, a2, cm, NULL, NULL, NULL);
      for (int i = 0; i < 3; i++) check(Ja[3 * i + j], (cp[i] - cm[i]) / (2 * h), 1e-6, "Ja", i, j);
    }
    /* basis Jacobian (n treated as free) */
    hfc_sh_basis(n, y, dy);
    for (int j = 0; j < 3; j++) {
      double n2[3], yp[9], ym[9];
      memcpy(n2, n, sizeof n2);
      n2[j] = n[j] + h;
      hfc_sh_basis(n2, yp, NULL);
      n2[j] = n[j] - h;
      hfc_sh_basis(n2, ym, NULL);
      for (int k = 0; k < 9; k++) check(dy[3 * k + j], (yp[k] - ym[k]) / (2 * h), 1e-6, "dy", k, j);
    }
  }
  printf("SH gradients: worst relative error %.3g (coefficients, normal, albedo, basis)\n",
         worst_rel);
  HFC_ASSERT_NEAR(worst_rel, 0, 1e-6);
}

static void test_lighting_round_trip(void **state) {
  (void)state;
  hfc_sh_lighting *l, *back;
  HFC_ASSERT_OK(hfc_sh_lighting_create(3, &l));
  hfc_test_rng rng = {5};
  for (size_t i = 0; i < 3; i++) {
    l->camera_ids[i] = (uint32_t)(10 - i);
    for (int k = 0; k < 27; k++) l->coeffs[27 * i + k] = (hfc_test_rng_uniform(&rng) - 0.5) * 1e-3 / 3;
  }
  l->coeffs[5] = 4294967296.125;
  const char *path = hfc_test_path("lighting.txt");
  HFC_ASSERT_OK(hfc_sh_lighting_write(path, l));
  HFC_ASSERT_OK(hfc_sh_lighting_read(path, &back));
  assert_int_equal(back->n_cameras, 3);
  assert_memory_equal(back->camera_ids, l->camera_ids, 3 * sizeof(uint32_t));
  assert_memory_equal(back->coeffs, l->coeffs, 81 * sizeof(double)); /* %.17g: bit-exact */
  assert_int_equal(hfc_sh_lighting_find(back, 9), 1);
  assert_int_equal(hfc_sh_lighting_find(back, 11), -1);
  assert_non_null(hfc_sh_lighting_get(back, 8));
  HFC_ASSERT_NEAR(hfc_sh_lighting_get(back, 8)[0], l->coeffs[54], 0);
  hfc_sh_lighting_free(back);
  l->coeffs[3] = NAN;
  HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_write(hfc_test_path("nan.txt"), l), "not finite");
  l->coeffs[3] = 0;
  l->camera_ids[2] = 10;
  HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_write(hfc_test_path("dup.txt"), l), "appears twice");
  hfc_sh_lighting_free(l);
  hfc_sh_lighting_free(NULL);
}

static void test_lighting_hostile(void **state) {
  (void)state;
  char row[1024], good[1200];
  int n = snprintf(row, sizeof row, "1");
  for (int k = 0; k < 27; k++) n += snprintf(row + n, sizeof row - (size_t)n, " %d.5", k);
  snprintf(good, sizeof good, HFC_SH_MAGIC "\n# comment\n\n%s\r\n", row);
  hfc_sh_lighting *l = NULL;
  HFC_ASSERT_OK(hfc_sh_lighting_parse(good, strlen(good), "g.txt", &l));
  HFC_ASSERT_NEAR(l->coeffs[26], 26.5, 0);
  hfc_sh_lighting_free(l);
  struct {
    const char *text, *msg;
  } bad[] = {
      {"", "not a lighting file"},
      {"# hifecap SH lighting v2\n1 0\n", "not a lighting file"},
      {HFC_SH_MAGIC "\n# nothing\n", "no camera"},
      {HFC_SH_MAGIC "\n1 2 3\n", "b.txt:2: expected 28 numbers"},
      {HFC_SH_MAGIC "\nx 2 3\n", "b.txt:2: bad camera_id 'x'"},
      {HFC_SH_MAGIC "\n-1 2 3\n", "bad camera_id"},
      {HFC_SH_MAGIC "\n4294967296 2 3\n", "bad camera_id"},
      {HFC_SH_MAGIC "\n1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 nan\n",
       "b.txt:2: coefficient 26 is not finite"},
      {HFC_SH_MAGIC "\n1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1e999\n",
       "not finite"},
      {HFC_SH_MAGIC "\n1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0,5\n",
       "not a number: '0,5'"},
      {HFC_SH_MAGIC "\n1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n",
       "got 29"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_parse(bad[i].text, strlen(bad[i].text), "b.txt", &l),
                          bad[i].msg);
    assert_null(l);
  }
  char dup[2600];
  snprintf(dup, sizeof dup, HFC_SH_MAGIC "\n%s\n%s\n", row, row);
  HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_parse(dup, strlen(dup), "d.txt", &l),
                        "d.txt: camera_id 1 appears twice");
  /* not NUL-terminated: the parser must stop at n */
  HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_parse(good, strlen(good) - 7, "t.txt", &l),
                        "expected 28 numbers");
  HFC_ASSERT_FAILS_WITH(hfc_sh_lighting_read(hfc_test_path("missing.txt"), &l), "no such file");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_basis_formula),
      cmocka_unit_test(test_gradients),
      cmocka_unit_test(test_lighting_round_trip),
      cmocka_unit_test(test_lighting_hostile),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
