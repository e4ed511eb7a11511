/* rng.h - seeded, portable pseudo-random numbers for measurement noise.
 * xoshiro256** (Blackman & Vigna) seeded by splitmix64; normal deviates by
 * Box-Muller. Same seed, same sequence, on every platform with IEEE doubles. */
#ifndef RNG_H
#define RNG_H

#include <stdint.h>

typedef struct {
    uint64_t s[4];
    double spare;
    int has_spare;
} rng_t;

void rng_seed(rng_t *r, uint64_t seed);
uint64_t rng_u64(rng_t *r);
double rng_uniform(rng_t *r);   /* in (0, 1) */
double rng_normal(rng_t *r);    /* N(0, 1) */

#endif /* RNG_H */
