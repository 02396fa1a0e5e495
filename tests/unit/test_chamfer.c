/* recon/hfc_chamfer: exact nearest neighbours (ties by index), Chamfer and Hausdorff values and
 * gradients against a brute-force reference, central finite differences, thread invariance. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hfc_test.h"
/* after cmocka */
#include "core/hfc_error.h"
#include "recon/hfc_chamfer.h"

#ifdef _OPENMP
#include <omp.h>
#endif

static double *random_points(size_t n, uint64_t seed, double scale, double offset) {
  hfc_test_rng r = {seed};
  double *p = malloc(3 * n * sizeof *p);
  assert_non_null(p);
  for (size_t i = 0; i < 3 * n; i++) p[i] = offset + scale * (hfc_test_rng_uniform(&r) - 0.5);
  return p;
}

static double d2(const double *a, const double *b) {
  double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

/* Brute-force nearest: lowest index among the exact minima. */
static size_t brute_nn(const double *P, size_t n, const double *q, double *out_d2) {
  size_t bi = 0;
  double bd = INFINITY;
  for (size_t j = 0; j < n; j++) {
    double d = d2(P + 3 * j, q);
    if (d < bd) bd = d, bi = j;
  }
  *out_d2 = bd;
  return bi;
}

/* The formulas of hfc_chamfer.h, written out directly. */
static void brute_chamfer(const double *P, size_t N, const double *Y, size_t M,
                          const hfc_chamfer_opts *o, hfc_chamfer_result *res, double *grad) {
  memset(res, 0, sizeof *res);
  memset(grad, 0, 3 * M * sizeof *grad);
  double rM = o->reduction == HFC_CHAMFER_MEAN ? 1.0 / (double)M : 1.0;
  double rN = o->reduction == HFC_CHAMFER_MEAN ? 1.0 / (double)N : 1.0;
  for (size_t i = 0; i < M; i++) {
    double dd;
    size_t j = brute_nn(P, N, Y + 3 * i, &dd);
    double a = sqrt(dd);
    res->mesh_to_cloud += (o->power == 2 ? dd : a) * rM;
    if (a > res->hausdorff_mc) res->hausdorff_mc = a;
    double s = o->power == 2 ? 2.0 : (a > 0 ? 1.0 / a : 0.0);
    for (int c = 0; c < 3; c++) grad[3 * i + c] += o->w_mc * rM * s * (Y[3 * i + c] - P[3 * j + c]);
  }
  for (size_t j = 0; j < N; j++) {
    double dd;
    size_t i = brute_nn(Y, M, P + 3 * j, &dd);
    double b = sqrt(dd);
    res->cloud_to_mesh += (o->power == 2 ? dd : b) * rN;
    if (b > res->hausdorff_cm) res->hausdorff_cm = b;
    double s = o->power == 2 ? 2.0 : (b > 0 ? 1.0 / b : 0.0);
    for (int c = 0; c < 3; c++) grad[3 * i + c] += o->w_cm * rN * s * (Y[3 * i + c] - P[3 * j + c]);
  }
  res->value = o->w_mc * res->mesh_to_cloud + o->w_cm * res->cloud_to_mesh;
  res->hausdorff = fmax(res->hausdorff_mc, res->hausdorff_cm);
}

static void assert_rel(double a, double b, double rel) {
  HFC_ASSERT_NEAR(a, b, rel * fmax(fabs(b), 1e-12));
}

static void test_nearest_matches_brute_force(void **state) {
  (void)state;
  const size_t N = 2000, Q = 500;
  double *P = random_points(N, 11, 2.0, 0.0);
  double *q = random_points(Q, 12, 2.4, 0.1);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  assert_int_equal(hfc_chamfer_index_size(ix), N);
  uint32_t *nn = malloc(Q * sizeof *nn);
  double *dd = malloc(Q * sizeof *dd);
  HFC_ASSERT_OK(hfc_chamfer_index_nearest(ix, q, Q, nn, dd));
  for (size_t t = 0; t < Q; t++) {
    double bd;
    size_t bi = brute_nn(P, N, q + 3 * t, &bd);
    assert_int_equal(nn[t], bi);
    HFC_ASSERT_NEAR(dd[t], bd, 0.0); /* same formula, same rounding */
  }
  free(nn);
  free(dd);
  hfc_chamfer_index_free(ix);
  free(P);
  free(q);
}

/* An integer grid queried at cell centres (8 equidistant points each), at grid points (a
 * duplicate of the point itself) and on edges: the lowest index must win every tie. */
static void test_ties_lowest_index(void **state) {
  (void)state;
  const int G = 6;
  size_t N = (size_t)(G * G * G) + 10;
  double *P = malloc(3 * N * sizeof *P);
  size_t n = 0;
  /* Ten duplicates first would hide the order test, so put them at the end. */
  for (int z = G - 1; z >= 0; z--)
    for (int y = 0; y < G; y++)
      for (int x = G - 1; x >= 0; x--) {
        P[3 * n] = x, P[3 * n + 1] = y, P[3 * n + 2] = z;
        n++;
      }
  for (int k = 0; k < 10; k++, n++) memcpy(P + 3 * n, P + 3 * (size_t)(7 * k), 3 * sizeof *P);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "grid", &ix));
  const size_t Q = 3 * (size_t)((G - 1) * (G - 1) * (G - 1));
  double *q = malloc(3 * Q * sizeof *q);
  size_t m = 0;
  for (int z = 0; z < G - 1; z++)
    for (int y = 0; y < G - 1; y++)
      for (int x = 0; x < G - 1; x++) {
        double c[3][3] = {{x + 0.5, y + 0.5, z + 0.5}, {x, y, z}, {x + 0.5, y, z}};
        for (int v = 0; v < 3; v++, m++) memcpy(q + 3 * m, c[v], sizeof c[v]);
      }
  uint32_t *nn = malloc(Q * sizeof *nn);
  double *dd = malloc(Q * sizeof *dd);
  HFC_ASSERT_OK(hfc_chamfer_index_nearest(ix, q, Q, nn, dd));
  for (size_t t = 0; t < Q; t++) {
    double bd;
    size_t bi = brute_nn(P, N, q + 3 * t, &bd);
    assert_int_equal(nn[t], bi);
    HFC_ASSERT_NEAR(dd[t], bd, 0.0);
  }
  free(nn);
  free(dd);
  free(q);
  hfc_chamfer_index_free(ix);
  free(P);
}

static void check_against_brute(const hfc_chamfer_opts *o, size_t N, size_t M) {
  double *P = random_points(N, 21, 1.0, 0.0);
  double *Y = random_points(M, 22, 1.2, 0.05);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  double *g = malloc(3 * M * sizeof *g), *gb = malloc(3 * M * sizeof *gb);
  hfc_chamfer_result r, rb;
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, o, &r, g));
  brute_chamfer(P, N, Y, M, o, &rb, gb);
  assert_rel(r.value, rb.value, 1e-6);
  if (o->w_mc > 0) {
    assert_rel(r.mesh_to_cloud, rb.mesh_to_cloud, 1e-6);
    assert_rel(r.hausdorff_mc, rb.hausdorff_mc, 1e-6);
  }
  if (o->w_cm > 0) {
    assert_rel(r.cloud_to_mesh, rb.cloud_to_mesh, 1e-6);
    assert_rel(r.hausdorff_cm, rb.hausdorff_cm, 1e-6);
  }
  double gmax = 0, emax = 0;
  for (size_t i = 0; i < 3 * M; i++) {
    gmax = fmax(gmax, fabs(gb[i]));
    emax = fmax(emax, fabs(g[i] - gb[i]));
  }
  /* relative to the largest gradient entry (entries of 0 exist: mesh points no cloud point
   * chose and no term of their own) */
  HFC_ASSERT_NEAR(emax / gmax, 0.0, 1e-6);
  printf("  power %d %s w (%g, %g): value %.9g (brute %.9g), max |grad diff| / max |grad| %.2e\n",
         o->power, o->reduction == HFC_CHAMFER_MEAN ? "mean" : "sum", o->w_mc, o->w_cm, r.value,
         rb.value, emax / gmax);
  free(g);
  free(gb);
  hfc_chamfer_index_free(ix);
  free(P);
  free(Y);
}

static void test_chamfer_matches_brute_force(void **state) {
  (void)state;
  hfc_chamfer_opts loss = hfc_chamfer_opts_loss(), ev = hfc_chamfer_opts_eval();
  check_against_brute(&loss, 1500, 300);
  check_against_brute(&ev, 1500, 300);
  hfc_chamfer_opts sum1 = {1, HFC_CHAMFER_SUM, 0.3, 0.0}; /* one-sided mesh -> cloud */
  check_against_brute(&sum1, 800, 400);
  hfc_chamfer_opts sum2 = {2, HFC_CHAMFER_SUM, 0.0, 2.0}; /* one-sided cloud -> mesh */
  check_against_brute(&sum2, 800, 400);
}

static double value_at(const hfc_chamfer_index *ix, const double *Y, size_t M,
                       const hfc_chamfer_opts *o) {
  hfc_chamfer_result r;
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, o, &r, NULL));
  return r.value;
}

/* Central differences away from ties: a coordinate is skipped when a +-h step changes any
 * nearest-neighbour assignment (the function is only piecewise smooth). */
static void test_finite_differences(void **state) {
  (void)state;
  const size_t N = 600, M = 120;
  double *P = random_points(N, 31, 1.0, 0.0);
  double *Y = random_points(M, 32, 1.1, 0.02);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  hfc_chamfer_opts opts[2] = {hfc_chamfer_opts_loss(), hfc_chamfer_opts_eval()};
  double *g = malloc(3 * M * sizeof *g);
  const double h = 1e-6;
  for (int oi = 0; oi < 2; oi++) {
    hfc_chamfer_result r;
    HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, &opts[oi], &r, g));
    int checked = 0;
    double worst = 0;
    for (size_t k = 0; k < 3 * M; k += 7) {
      double y0 = Y[k];
      Y[k] = y0 + h;
      double fp = value_at(ix, Y, M, &opts[oi]);
      Y[k] = y0 - h;
      double fm = value_at(ix, Y, M, &opts[oi]);
      Y[k] = y0;
      double fd = (fp - fm) / (2 * h);
      /* a kink (assignment change) shows as a one-sided difference mismatch */
      Y[k] = y0 + 2 * h;
      double fpp = value_at(ix, Y, M, &opts[oi]);
      Y[k] = y0;
      double f0 = value_at(ix, Y, M, &opts[oi]);
      double fd2 = (fpp - f0) / (2 * h);
      if (fabs(fd2 - fd) > 1e-3 * (fabs(fd) + 1e-6)) continue;
      double err = fabs(fd - g[k]) / fmax(fabs(g[k]), 1e-3);
      worst = fmax(worst, err);
      HFC_ASSERT_NEAR(fd, g[k], 1e-5 * fmax(fabs(g[k]), 1e-3));
      checked++;
    }
    printf("  finite differences (power %d): %d coordinates, worst relative error %.2e\n",
           opts[oi].power, checked, worst);
    assert_true(checked > 40);
  }
  free(g);
  hfc_chamfer_index_free(ix);
  free(P);
  free(Y);
}

static void test_hausdorff(void **state) {
  (void)state;
  const size_t N = 700, M = 200;
  double *P = random_points(N, 41, 1.0, 0.0);
  double *Y = random_points(M, 42, 1.5, 0.1);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  double hmc = 0, hcm = 0;
  size_t imc = 0, icm = 0, pmc = 0, pcm = 0;
  for (size_t i = 0; i < M; i++) {
    double dd;
    size_t j = brute_nn(P, N, Y + 3 * i, &dd);
    if (sqrt(dd) > hmc) hmc = sqrt(dd), imc = i, pmc = j;
  }
  for (size_t j = 0; j < N; j++) {
    double dd;
    size_t i = brute_nn(Y, M, P + 3 * j, &dd);
    if (sqrt(dd) > hcm) hcm = sqrt(dd), icm = i, pcm = j;
  }
  double *g = malloc(3 * M * sizeof *g);
  int sides[3] = {HFC_HAUSDORFF_MC, HFC_HAUSDORFF_CM, HFC_HAUSDORFF_BOTH};
  for (int s = 0; s < 3; s++) {
    double h;
    size_t arg;
    HFC_ASSERT_OK(hfc_chamfer_hausdorff(ix, Y, M, sides[s], &h, g, &arg));
    int use_mc = s == 0 || (s == 2 && hmc >= hcm);
    double want = use_mc ? hmc : hcm;
    size_t wi = use_mc ? imc : icm, wp = use_mc ? pmc : pcm;
    assert_rel(h, want, 1e-12);
    assert_int_equal(arg, wi);
    for (size_t i = 0; i < M; i++)
      for (int c = 0; c < 3; c++) {
        double e = i == wi ? (Y[3 * i + c] - P[3 * wp + c]) / want : 0.0;
        HFC_ASSERT_NEAR(g[3 * i + c], e, 1e-12);
      }
    /* the two-sided result of hfc_chamfer_eval agrees */
  }
  hfc_chamfer_opts o = hfc_chamfer_opts_eval();
  hfc_chamfer_result r;
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, &o, &r, NULL));
  assert_rel(r.hausdorff, fmax(hmc, hcm), 1e-12);
  printf("  Hausdorff mc %.6f cm %.6f\n", hmc, hcm);
  free(g);
  hfc_chamfer_index_free(ix);
  free(P);
  free(Y);
}

static void test_thread_invariance(void **state) {
  (void)state;
#ifdef _OPENMP
  const size_t N = 3000, M = 1000;
  double *P = random_points(N, 51, 1.0, 0.0);
  double *Y = random_points(M, 52, 1.0, 0.0);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  double *g1 = malloc(3 * M * sizeof *g1), *g2 = malloc(3 * M * sizeof *g2);
  hfc_chamfer_opts o = hfc_chamfer_opts_loss();
  hfc_chamfer_result r1, r2;
  int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, &o, &r1, g1));
  omp_set_num_threads(3);
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, &o, &r2, g2));
  omp_set_num_threads(saved);
  assert_memory_equal(&r1, &r2, sizeof r1);
  assert_memory_equal(g1, g2, 3 * M * sizeof *g1);
  HFC_ASSERT_NEAR(r1.value, r2.value, 0.0);
  free(g1);
  free(g2);
  hfc_chamfer_index_free(ix);
  free(P);
  free(Y);
#else
  skip();
#endif
}

/* The training-sized case (a 5,000-vertex template against a 10,000-point supervision cloud):
 * the loss against brute force, and the time per evaluation printed (not asserted: the test
 * machine is shared). */
static void test_training_size(void **state) {
  (void)state;
  const size_t N = 10000, M = 5000;
  double *P = random_points(N, 61, 1.8, 0.0);
  double *Y = random_points(M, 62, 1.8, 0.0);
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create(P, N, "cloud", &ix));
  double *g = malloc(3 * M * sizeof *g), *gb = malloc(3 * M * sizeof *gb);
  hfc_chamfer_opts o = hfc_chamfer_opts_loss();
  hfc_chamfer_result r, rb;
  struct timespec t0, t1;
  const int reps = 5;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int k = 0; k < reps; k++) HFC_ASSERT_OK(hfc_chamfer_eval(ix, Y, M, &o, &r, g));
  clock_gettime(CLOCK_MONOTONIC, &t1);
  double ms =
      ((double)(t1.tv_sec - t0.tv_sec) * 1e3 + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-6) / reps;
  brute_chamfer(P, N, Y, M, &o, &rb, gb);
  assert_rel(r.value, rb.value, 1e-12);
  for (size_t i = 0; i < 3 * M; i++) HFC_ASSERT_NEAR(g[i], gb[i], 1e-12);
  printf("  M %zu, N %zu: loss %.6g, %.2f ms per evaluation with gradient\n", M, N, r.value, ms);
  free(g);
  free(gb);
  hfc_chamfer_index_free(ix);
  free(P);
  free(Y);
}

static void test_float_index_and_errors(void **state) {
  (void)state;
  float pf[9] = {0, 0, 0, 1, 0, 0, 0, 2, 0};
  hfc_chamfer_index *ix = NULL;
  HFC_ASSERT_OK(hfc_chamfer_index_create_f(pf, 3, "f", &ix));
  double q[3] = {0.9, 0.1, 0};
  uint32_t nn;
  double dd;
  HFC_ASSERT_OK(hfc_chamfer_index_nearest(ix, q, 1, &nn, &dd));
  assert_int_equal(nn, 1);
  HFC_ASSERT_NEAR(dd, 0.02, 1e-15);
  /* a single mesh point: A = a^2, B = mean over the 3 cloud points */
  hfc_chamfer_opts o = hfc_chamfer_opts_loss();
  hfc_chamfer_result r;
  double g[3];
  HFC_ASSERT_OK(hfc_chamfer_eval(ix, q, 1, &o, &r, g));
  double b = (0.81 + 0.01 + 0.01 + 0.01 + 0.81 + 3.61) / 3.0;
  HFC_ASSERT_NEAR(r.mesh_to_cloud, 0.02, 1e-15);
  HFC_ASSERT_NEAR(r.cloud_to_mesh, b, 1e-14);
  HFC_ASSERT_NEAR(r.value, 0.02 + b, 1e-14);
  /* d/dy: 2 (y - p1) + (2/3) sum_j (y - p_j) */
  HFC_ASSERT_NEAR(g[0], 2 * (0.9 - 1) + (2.0 / 3) * (0.9 + -0.1 + 0.9), 1e-14);
  HFC_ASSERT_NEAR(g[1], 2 * 0.1 + (2.0 / 3) * (0.1 + 0.1 - 1.9), 1e-14);
  hfc_chamfer_index_free(ix);

  float bad[6] = {0, 0, 0, 1, NAN, 0};
  HFC_ASSERT_FAILS_WITH(hfc_chamfer_index_create_f(bad, 2, "scan.ply", &ix), "scan.ply: point 1");
  assert_null(ix);
  HFC_ASSERT_FAILS_WITH(hfc_chamfer_index_create_f(bad, 0, "empty.ply", &ix), "empty.ply");
  HFC_ASSERT_OK(hfc_chamfer_index_create_f(pf, 3, "f", &ix));
  double qn[3] = {0, INFINITY, 0};
  HFC_ASSERT_FAILS_WITH(hfc_chamfer_eval(ix, qn, 1, &o, &r, NULL), "non-finite");
  hfc_chamfer_opts bado = {3, HFC_CHAMFER_MEAN, 1, 1};
  HFC_ASSERT_FAILS_WITH(hfc_chamfer_eval(ix, q, 1, &bado, &r, NULL), "power 3");
  hfc_chamfer_index_free(ix);
  hfc_chamfer_index_free(NULL);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_nearest_matches_brute_force),
      cmocka_unit_test(test_ties_lowest_index),
      cmocka_unit_test(test_chamfer_matches_brute_force),
      cmocka_unit_test(test_finite_differences),
      cmocka_unit_test(test_hausdorff),
      cmocka_unit_test(test_thread_invariance),
      cmocka_unit_test(test_training_size),
      cmocka_unit_test(test_float_index_and_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
