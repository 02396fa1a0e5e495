/* Deterministic random numbers and PyTorch's weight initialisations (torch/nn/init.py).
 *
 * Generator: xoshiro256** (Blackman & Vigna 2018), seeded by running splitmix64 on
 * seed ^ (stream * 0x9E3779B97F4A7C15). Uniform doubles take the top 53 bits: [0, 1).
 *
 * Tensor fills are counter-based, so that the value of element i depends only on
 * (seed, stream, i), never on the thread count or the order of work: element i uses
 * splitmix64-mixed words of the key k = mix(seed, stream):
 *   u_i = top53(mix(k + (2i + 1) * 0x9E3779B97F4A7C15))           uniform in [0, 1)
 *   normal_i = sqrt(-2 ln(1 - u_i)) * cos(2 pi v_i),  v_i from the counter 2i + 2 (Box-Muller)
 * Use one stream per parameter tensor (hfc_nn_stream_of(name) hashes its name), so adding a
 * layer does not change the others' initial values. */
#ifndef HFC_NN_INIT_H
#define HFC_NN_INIT_H

#include <stddef.h>
#include <stdint.h>

typedef struct hfc_nn_rng {
  uint64_t s[4];
} hfc_nn_rng;

void hfc_nn_rng_seed(hfc_nn_rng *r, uint64_t seed, uint64_t stream);
uint64_t hfc_nn_rng_next(hfc_nn_rng *r);
double hfc_nn_rng_uniform(hfc_nn_rng *r); /* [0, 1) */
double hfc_nn_rng_normal(hfc_nn_rng *r);  /* N(0, 1), Box-Muller, one value per two draws */
/* Uniform integer in [0, n) without modulo bias; n > 0. */
uint64_t hfc_nn_rng_below(hfc_nn_rng *r, uint64_t n);

/* 64-bit FNV-1a of a name, for per-tensor streams. */
uint64_t hfc_nn_stream_of(const char *name);

/* Counter-based fills (OpenMP-parallel, identical for any thread count). */
void hfc_nn_fill_uniform(float *x, size_t n, double lo, double hi, uint64_t seed, uint64_t stream);
void hfc_nn_fill_normal(float *x, size_t n, double mean, double std, uint64_t seed, uint64_t stream);

/* torch.nn.init._calculate_fan_in_and_fan_out: needs n_dims >= 2; receptive field
 * r = prod(shape[2:]); fan_in = shape[1] r, fan_out = shape[0] r (weights [out, in, k...]). */
int hfc_nn_fans(const int64_t *shape, int n_dims, int64_t *fan_in, int64_t *fan_out);

typedef enum hfc_nn_nonlin {
  HFC_NN_GAIN_LINEAR,     /* 1 (also conv, sigmoid) */
  HFC_NN_GAIN_TANH,       /* 5/3 */
  HFC_NN_GAIN_RELU,       /* sqrt(2) */
  HFC_NN_GAIN_LEAKY_RELU, /* sqrt(2 / (1 + a^2)) with negative slope a */
  HFC_NN_GAIN_SELU        /* 3/4 */
} hfc_nn_nonlin;

/* torch.nn.init.calculate_gain. */
double hfc_nn_gain(hfc_nn_nonlin nonlin, double a);

/* Kaiming (He): fan = fan_in (fan_out when use_fan_out), gain = hfc_nn_gain(nonlin, a);
 *   uniform: U(-b, b), b = gain sqrt(3 / fan);   normal: N(0, (gain / sqrt(fan))^2)
 * PyTorch's own defaults are a = 0, fan_in, leaky_relu (so gain sqrt(2)); nn.Conv2d and nn.Linear
 * reset_parameters use kaiming_uniform with a = sqrt(5), i.e. b = 1 / sqrt(fan_in). */
int hfc_nn_init_kaiming_uniform(float *w, const int64_t *shape, int n_dims, double a,
                                int use_fan_out, hfc_nn_nonlin nonlin, uint64_t seed,
                                uint64_t stream);
int hfc_nn_init_kaiming_normal(float *w, const int64_t *shape, int n_dims, double a,
                               int use_fan_out, hfc_nn_nonlin nonlin, uint64_t seed,
                               uint64_t stream);
/* Xavier (Glorot): uniform U(-b, b), b = gain sqrt(6 / (fan_in + fan_out));
 * normal N(0, s^2), s = gain sqrt(2 / (fan_in + fan_out)). */
int hfc_nn_init_xavier_uniform(float *w, const int64_t *shape, int n_dims, double gain,
                               uint64_t seed, uint64_t stream);
int hfc_nn_init_xavier_normal(float *w, const int64_t *shape, int n_dims, double gain,
                              uint64_t seed, uint64_t stream);

#endif
