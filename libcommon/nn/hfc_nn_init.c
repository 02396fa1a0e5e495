/* RNG and initialisations; the definitions are in hfc_nn_init.h. */
#include "nn/hfc_nn_init.h"

#include <math.h>

#include "core/hfc_error.h"
#include "core/hfc_rng.h"
#include "io/hfc_safetensors.h"

#define GOLDEN HFC_RNG_GOLDEN
#define mix64 hfc_rng_mix64

void hfc_nn_rng_seed(hfc_nn_rng *r, uint64_t seed, uint64_t stream) {
  uint64_t x = seed ^ (stream * GOLDEN);
  for (int i = 0; i < 4; i++) {
    x += GOLDEN;
    r->s[i] = mix64(x);
  }
}

uint64_t hfc_nn_rng_next(hfc_nn_rng *r) { return hfc_rng_xoshiro256(r->s); }

#define top53 hfc_rng_unit

double hfc_nn_rng_uniform(hfc_nn_rng *r) { return top53(hfc_nn_rng_next(r)); }

double hfc_nn_rng_normal(hfc_nn_rng *r) {
  double u = hfc_nn_rng_uniform(r), v = hfc_nn_rng_uniform(r);
  return sqrt(-2.0 * log(1.0 - u)) * cos(2.0 * M_PI * v);
}

uint64_t hfc_nn_rng_below(hfc_nn_rng *r, uint64_t n) {
  uint64_t lim = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do x = hfc_nn_rng_next(r);
  while (x >= lim);
  return x % n;
}

uint64_t hfc_nn_stream_of(const char *name) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const unsigned char *c = (const unsigned char *)name; *c; c++) {
    h ^= *c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

static uint64_t fill_key(uint64_t seed, uint64_t stream) { return mix64(seed ^ mix64(stream + GOLDEN)); }

void hfc_nn_fill_uniform(float *x, size_t n, double lo, double hi, uint64_t seed, uint64_t stream) {
  uint64_t k = fill_key(seed, stream);
#pragma omp parallel for schedule(static) if (n > 65536)
  for (size_t i = 0; i < n; i++) {
    double u = top53(mix64(k + (2 * (uint64_t)i + 1) * GOLDEN));
    x[i] = (float)(lo + (hi - lo) * u);
  }
}

void hfc_nn_fill_normal(float *x, size_t n, double mean, double std, uint64_t seed, uint64_t stream) {
  uint64_t k = fill_key(seed, stream);
#pragma omp parallel for schedule(static) if (n > 65536)
  for (size_t i = 0; i < n; i++) {
    double u = top53(mix64(k + (2 * (uint64_t)i + 1) * GOLDEN));
    double v = top53(mix64(k + (2 * (uint64_t)i + 2) * GOLDEN));
    x[i] = (float)(mean + std * sqrt(-2.0 * log(1.0 - u)) * cos(2.0 * M_PI * v));
  }
}

int hfc_nn_fans(const int64_t *shape, int n_dims, int64_t *fan_in, int64_t *fan_out) {
  HFC_RETURN_ERROR_IF(n_dims < 2, HFC_EINVAL,
                      "fan in and fan out need a tensor of at least 2 dimensions, not %d", n_dims);
  int64_t r = hfc_safetensors_numel(shape + 2, n_dims - 2);
  HFC_RETURN_ERROR_IF(r < 0 || shape[0] <= 0 || shape[1] <= 0 || r == 0, HFC_EINVAL,
                      "fan in and fan out of an empty or overflowing shape");
  *fan_in = shape[1] * r;
  *fan_out = shape[0] * r;
  return 0;
}

double hfc_nn_gain(hfc_nn_nonlin nonlin, double a) {
  switch (nonlin) {
    case HFC_NN_GAIN_TANH: return 5.0 / 3.0;
    case HFC_NN_GAIN_RELU: return sqrt(2.0);
    case HFC_NN_GAIN_LEAKY_RELU: return sqrt(2.0 / (1.0 + a * a));
    case HFC_NN_GAIN_SELU: return 0.75;
    default: return 1.0;
  }
}

static int numel_of(const int64_t *shape, int n_dims, size_t *n) {
  int64_t k = hfc_safetensors_numel(shape, n_dims);
  HFC_RETURN_ERROR_IF(k < 0, HFC_EINVAL, "initialisation: bad shape");
  *n = (size_t)k;
  return 0;
}

static int kaiming(float *w, const int64_t *shape, int n_dims, double a, int use_fan_out,
                   hfc_nn_nonlin nonlin, uint64_t seed, uint64_t stream, int normal) {
  int64_t fi, fo;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_nn_fans(shape, n_dims, &fi, &fo));
  HFC_FORWARD_IF_ERROR(numel_of(shape, n_dims, &n));
  double fan = (double)(use_fan_out ? fo : fi), gain = hfc_nn_gain(nonlin, a);
  double std = gain / sqrt(fan);
  if (normal)
    hfc_nn_fill_normal(w, n, 0.0, std, seed, stream);
  else
    hfc_nn_fill_uniform(w, n, -sqrt(3.0) * std, sqrt(3.0) * std, seed, stream);
  return 0;
}

int hfc_nn_init_kaiming_uniform(float *w, const int64_t *shape, int n_dims, double a,
                                int use_fan_out, hfc_nn_nonlin nonlin, uint64_t seed,
                                uint64_t stream) {
  return kaiming(w, shape, n_dims, a, use_fan_out, nonlin, seed, stream, 0);
}

int hfc_nn_init_kaiming_normal(float *w, const int64_t *shape, int n_dims, double a,
                               int use_fan_out, hfc_nn_nonlin nonlin, uint64_t seed,
                               uint64_t stream) {
  return kaiming(w, shape, n_dims, a, use_fan_out, nonlin, seed, stream, 1);
}

static int xavier(float *w, const int64_t *shape, int n_dims, double gain, uint64_t seed,
                  uint64_t stream, int normal) {
  int64_t fi, fo;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_nn_fans(shape, n_dims, &fi, &fo));
  HFC_FORWARD_IF_ERROR(numel_of(shape, n_dims, &n));
  double std = gain * sqrt(2.0 / (double)(fi + fo));
  if (normal)
    hfc_nn_fill_normal(w, n, 0.0, std, seed, stream);
  else
    hfc_nn_fill_uniform(w, n, -sqrt(3.0) * std, sqrt(3.0) * std, seed, stream);
  return 0;
}

int hfc_nn_init_xavier_uniform(float *w, const int64_t *shape, int n_dims, double gain,
                               uint64_t seed, uint64_t stream) {
  return xavier(w, shape, n_dims, gain, seed, stream, 0);
}

int hfc_nn_init_xavier_normal(float *w, const int64_t *shape, int n_dims, double gain,
                              uint64_t seed, uint64_t stream) {
  return xavier(w, shape, n_dims, gain, seed, stream, 1);
}
