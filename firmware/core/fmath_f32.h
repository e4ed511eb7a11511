/* fmath_f32.h - small float helpers shared by the core modules (internal).
 *
 * The fractional powers are written with sqrtf/cbrtf rather than powf: sqrtf
 * is one instruction on a Cortex-M4F and neither needs log/exp. */
#ifndef FMATH_F32_H
#define FMATH_F32_H

#include <math.h>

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

/* |x|^(2/3), as cbrt(|x|)^2: no overflow or underflow of x*x */
static inline float fm_pow23(float x)
{
    const float c = cbrtf(fabsf(x));
    return c * c;
}

/* |x|^(1/2) */
static inline float fm_sqrtabs(float x)
{
    return sqrtf(fabsf(x));
}

#endif /* FMATH_F32_H */
