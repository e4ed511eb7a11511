/* fmath_f32.h - small float helpers shared by the core modules (internal).
 *
 * No powf and no libm transcendental in the 5 ms step: sqrtf (one instruction
 * on a Cortex-M4F, correctly rounded everywhere), and cube root, sine and
 * cosine written here from IEEE arithmetic alone, so that the host build and
 * a Cortex-M build compute the same bits (processor-in-the-loop). */
#ifndef FMATH_F32_H
#define FMATH_F32_H

#include <math.h>
#include <stdint.h>

static inline float fm_clampf(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* Smoothed sign t/(|t|+eps); the exact sign (with sign(0) = 0) when eps == 0. */
static inline float fm_sg(float t, float eps)
{
    if (eps > 0.0f) {
        return t / (fabsf(t) + eps);
    }
    return (t > 0.0f) ? 1.0f : ((t < 0.0f) ? -1.0f : 0.0f);
}

/* Cube root of a >= 0 (0 for a <= 0 or NaN): Kahan's bit-level seed, then
 * three Newton steps y <- (2y + a/y^2)/3 in float. Only IEEE +, -, *, / are
 * used, so every platform with IEEE single precision and no contraction
 * (-ffp-contract=off) gets the same bits: host and target agree exactly.
 * Relative error below 2^-22 over the whole float range (a test). Tiny and
 * subnormal arguments are scaled by 2^120 first (exact). */
static inline float fm_cbrtf(float a)
{
    union {
        float f;
        uint32_t u;
    } v;
    float scale = 1.0f;
    if (!(a > 0.0f)) {
        return 0.0f;
    }
    if (a > 3.0e38f) {
        a = 3.0e38f; /* keeps y*y finite; inputs here are far smaller */
    }
    if (a < 7.888609052e-31f) { /* 2^-100 */
        a *= 1.329228e36f;      /* 2^120 */
        scale = 9.094947e-13f;  /* 2^-40 */
    }
    v.f = a;
    v.u = v.u / 3u + 709921077u;
    float y = v.f;
    for (int i = 0; i < 3; i++) {
        y = (2.0f * y + a / (y * y)) * (1.0f / 3.0f);
    }
    return y * scale;
}

/* sin and cos of x: quadrant reduction by a three-part pi/2 (Cody-Waite,
 * exact products for |x| < 2^13) and Cephes' minimax polynomials on
 * [-pi/4, pi/4]. Error below 2e-7 absolute for |x| < 8000 (a test); same
 * bits everywhere, as fm_cbrtf. Non-finite x gives 0, 1. */
static inline void fm_sincosf(float x, float *s, float *c)
{
    if (!(x == x) || x > 8192.0f || x < -8192.0f) {
        *s = 0.0f;
        *c = 1.0f;
        return;
    }
    const float k = floorf(x * 0.63661977236758134f + 0.5f); /* nearest multiple of pi/2 */
    const float r = ((x - k * 1.5703125f) - k * 4.837512969970703125e-4f) -
                    k * 7.549789954891882e-8f;
    const float z = r * r;
    const float sn = ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
    const float cs = ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z +
                      4.166664568298827e-2f) * z * z - 0.5f * z + 1.0f;
    const int q = (int)(k - 4.0f * floorf(k * 0.25f)); /* k mod 4, also for k < 0 */
    switch (q) {
    case 0: *s = sn; *c = cs; break;
    case 1: *s = cs; *c = -sn; break;
    case 2: *s = -sn; *c = -cs; break;
    default: *s = -cs; *c = sn; break;
    }
}

static inline float fm_sinf(float x)
{
    float s, c;
    fm_sincosf(x, &s, &c);
    return s;
}

/* |x|^(2/3), as cbrt(|x|)^2: no overflow or underflow of x*x */
static inline float fm_pow23(float x)
{
    const float c = fm_cbrtf(fabsf(x));
    return c * c;
}

/* |x|^(1/2) */
static inline float fm_sqrtabs(float x)
{
    return sqrtf(fabsf(x));
}

#endif /* FMATH_F32_H */
