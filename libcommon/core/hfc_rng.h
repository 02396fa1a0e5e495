/* The project's random-number primitives, in one place: splitmix64 (mixing and seeding) and
 * xoshiro256** (Blackman & Vigna 2018). Our own, so that outputs never depend on the C
 * library's rand() or on the platform; each module keeps its own seeding scheme (documented
 * where it is defined) and calls these. Header-only: they sit in inner loops. */
#ifndef HFC_RNG_H
#define HFC_RNG_H

#include <stdint.h>

#define HFC_RNG_GOLDEN 0x9E3779B97F4A7C15ULL

/* splitmix64's finaliser: a bijective 64-bit mix. */
static inline uint64_t hfc_rng_mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/* splitmix64: advances *state by the golden gamma and returns the mixed value. */
static inline uint64_t hfc_rng_splitmix64(uint64_t *state) {
  return hfc_rng_mix64(*state += HFC_RNG_GOLDEN);
}

static inline uint64_t hfc_rng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* One xoshiro256** step on the state s[4] (not all zero). */
static inline uint64_t hfc_rng_xoshiro256(uint64_t s[4]) {
  uint64_t result = hfc_rng_rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = hfc_rng_rotl(s[3], 45);
  return result;
}

/* The top 53 bits as a double in [0, 1). */
static inline double hfc_rng_unit(uint64_t x) {
  return (double)(x >> 11) * (1.0 / 9007199254740992.0);
}

#endif
