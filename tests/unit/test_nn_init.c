/* Unit tests of nn/hfc_nn_init: RNG reproducibility and thread independence, moments of the
 * uniform/normal fills and of PyTorch's Kaiming/Xavier formulas, fans and gains. */
#include "hfc_test.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "nn/hfc_nn_init.h"

static void moments(const float *x, size_t n, double *mean, double *var, double *lo, double *hi) {
  double s = 0, s2 = 0;
  *lo = INFINITY;
  *hi = -INFINITY;
  for (size_t i = 0; i < n; i++) {
    s += x[i];
    *lo = fmin(*lo, x[i]);
    *hi = fmax(*hi, x[i]);
  }
  *mean = s / (double)n;
  for (size_t i = 0; i < n; i++) s2 += (x[i] - *mean) * (x[i] - *mean);
  *var = s2 / (double)(n - 1);
}

static void test_rng(void **state) {
  (void)state;
  hfc_nn_rng a, b;
  hfc_nn_rng_seed(&a, 42, 0);
  hfc_nn_rng_seed(&b, 42, 0);
  for (int i = 0; i < 100; i++) assert_true(hfc_nn_rng_next(&a) == hfc_nn_rng_next(&b));
  hfc_nn_rng_seed(&b, 42, 1);
  int same = 0;
  for (int i = 0; i < 100; i++) same += hfc_nn_rng_next(&a) == hfc_nn_rng_next(&b);
  assert_int_equal(same, 0);
  /* Moments of the sequential generator. */
  double s = 0, s2 = 0, n4 = 0;
  enum { N = 200000 };
  for (int i = 0; i < N; i++) {
    double u = hfc_nn_rng_uniform(&a);
    assert_true(u >= 0 && u < 1);
    s += u;
    double z = hfc_nn_rng_normal(&a);
    s2 += z * z;
    n4 += z * z * z * z;
  }
  HFC_ASSERT_NEAR(s / N, 0.5, 3e-3);
  HFC_ASSERT_NEAR(s2 / N, 1.0, 1.5e-2);
  HFC_ASSERT_NEAR(n4 / N, 3.0, 0.1);
  int counts[5] = {0};
  for (int i = 0; i < 50000; i++) counts[hfc_nn_rng_below(&a, 5)]++;
  for (int k = 0; k < 5; k++) HFC_ASSERT_NEAR(counts[k], 10000, 400);
  assert_true(hfc_nn_stream_of("conv1.weight") != hfc_nn_stream_of("conv1.bias"));
}

static void test_fill_thread_independent(void **state) {
  (void)state;
  enum { N = 300001 };
  float *a = malloc(N * sizeof *a), *b = malloc(N * sizeof *b);
  int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  hfc_nn_fill_normal(a, N, 0.5, 2.0, 7, 3);
  omp_set_num_threads(3);
  hfc_nn_fill_normal(b, N, 0.5, 2.0, 7, 3);
  assert_memory_equal(a, b, N * sizeof *a);
  /* A prefix fill gives the prefix: element i depends only on i. */
  hfc_nn_fill_normal(b, 1000, 0.5, 2.0, 7, 3);
  assert_memory_equal(a, b, 1000 * sizeof *a);
  omp_set_num_threads(saved);
  double m, v, lo, hi;
  moments(a, N, &m, &v, &lo, &hi);
  print_message("normal(0.5, 2): mean %.4f var %.4f\n", m, v);
  HFC_ASSERT_NEAR(m, 0.5, 0.015);
  HFC_ASSERT_NEAR(v, 4.0, 0.05);
  hfc_nn_fill_uniform(a, N, -3, 1, 9, 0);
  moments(a, N, &m, &v, &lo, &hi);
  HFC_ASSERT_NEAR(m, -1.0, 0.01);
  HFC_ASSERT_NEAR(v, 16.0 / 12, 0.01);
  assert_true(lo >= -3 && hi < 1);
  /* Neighbouring elements are uncorrelated. */
  double c = 0;
  for (size_t i = 0; i + 1 < N; i++) c += (a[i] + 1) * (a[i + 1] + 1);
  HFC_ASSERT_NEAR(c / (N - 1) / (16.0 / 12), 0.0, 0.01);
  free(a);
  free(b);
}

static void test_fans_gains(void **state) {
  (void)state;
  int64_t fi, fo;
  HFC_ASSERT_OK(hfc_nn_fans((int64_t[]){64, 32, 3, 3}, 4, &fi, &fo));
  assert_int_equal(fi, 288);
  assert_int_equal(fo, 576);
  HFC_ASSERT_OK(hfc_nn_fans((int64_t[]){10, 20}, 2, &fi, &fo));
  assert_int_equal(fi, 20);
  assert_int_equal(fo, 10);
  HFC_ASSERT_FAILS_WITH(hfc_nn_fans((int64_t[]){10}, 1, &fi, &fo), "at least 2");
  HFC_ASSERT_NEAR(hfc_nn_gain(HFC_NN_GAIN_RELU, 0), sqrt(2.0), 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_gain(HFC_NN_GAIN_LEAKY_RELU, sqrt(5.0)), sqrt(1.0 / 3), 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_gain(HFC_NN_GAIN_TANH, 0), 5.0 / 3, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_gain(HFC_NN_GAIN_SELU, 0), 0.75, 1e-15);
  HFC_ASSERT_NEAR(hfc_nn_gain(HFC_NN_GAIN_LINEAR, 0), 1.0, 1e-15);
}

static void test_kaiming_xavier(void **state) {
  (void)state;
  int64_t shape[4] = {128, 64, 3, 3}; /* fan_in 576, fan_out 1152 */
  size_t n = 128 * 64 * 9;
  float *w = malloc(n * sizeof *w);
  double m, v, lo, hi;
  HFC_ASSERT_OK(hfc_nn_init_kaiming_normal(w, shape, 4, 0, 0, HFC_NN_GAIN_RELU, 1, 2));
  moments(w, n, &m, &v, &lo, &hi);
  print_message("kaiming_normal relu fan_in: std %.5f (expected %.5f)\n", sqrt(v), sqrt(2.0 / 576));
  HFC_ASSERT_NEAR(m, 0, 1e-3);
  HFC_ASSERT_NEAR(sqrt(v), sqrt(2.0 / 576), 0.01 * sqrt(2.0 / 576));
  HFC_ASSERT_OK(hfc_nn_init_kaiming_normal(w, shape, 4, 0, 1, HFC_NN_GAIN_RELU, 1, 2));
  moments(w, n, &m, &v, &lo, &hi);
  HFC_ASSERT_NEAR(sqrt(v), sqrt(2.0 / 1152), 0.01 * sqrt(2.0 / 1152));
  /* nn.Conv2d's default: kaiming_uniform(a = sqrt(5)) = U(-1/sqrt(fan_in), 1/sqrt(fan_in)). */
  HFC_ASSERT_OK(hfc_nn_init_kaiming_uniform(w, shape, 4, sqrt(5.0), 0, HFC_NN_GAIN_LEAKY_RELU, 1, 3));
  moments(w, n, &m, &v, &lo, &hi);
  double b = 1.0 / sqrt(576.0);
  assert_true(lo >= -b * (1 + 1e-6) && hi <= b * (1 + 1e-6));
  HFC_ASSERT_NEAR(lo, -b, 0.001 * b);
  HFC_ASSERT_NEAR(hi, b, 0.001 * b);
  HFC_ASSERT_NEAR(v, b * b / 3, 0.01 * b * b / 3);
  HFC_ASSERT_OK(hfc_nn_init_xavier_uniform(w, shape, 4, 1.0, 5, 0));
  moments(w, n, &m, &v, &lo, &hi);
  b = sqrt(6.0 / (576 + 1152));
  HFC_ASSERT_NEAR(hi, b, 0.001 * b);
  HFC_ASSERT_NEAR(v, b * b / 3, 0.01 * b * b / 3);
  HFC_ASSERT_OK(hfc_nn_init_xavier_normal(w, shape, 4, 2.0, 5, 1));
  moments(w, n, &m, &v, &lo, &hi);
  double s = 2.0 * sqrt(2.0 / (576 + 1152));
  HFC_ASSERT_NEAR(sqrt(v), s, 0.01 * s);
  free(w);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rng),
      cmocka_unit_test(test_fill_thread_independent),
      cmocka_unit_test(test_fans_gains),
      cmocka_unit_test(test_kaiming_xavier),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
