/* pil_libm.c - portable sinf/cosf/cbrtf for the "same-math" PIL variant.
 *
 * Linked into BOTH the target image and the host reference, it replaces the
 * two C libraries' versions (newlib's fdlibm float code on the target, glibc
 * on the host, which differ by an ulp or two on many arguments). It uses only
 * IEEE-754 double +, -, *, / and conversions, which are correctly rounded on
 * both sides (x86-64 SSE2; libgcc soft-float on the M4F, whose FPU is
 * single-precision only), so the results are bit-identical by construction.
 * Accuracy: ~1e-16 relative before the final rounding to float. Slow on the
 * target (soft double): this variant is for bit-exactness, not timing.
 * Compile the core with -fno-builtin-sinf -fno-builtin-cosf -fno-builtin-cbrtf
 * so no call is folded or replaced by the compiler. */
#include <math.h>
#include <stdint.h>
#include <string.h>

float sinf(float x);
float cosf(float x);
float cbrtf(float x);

/* pi/2 split Cody-Waite style: PIO2_1 has 33 significant bits, so k*PIO2_1
 * is exact for |k| < 2^20 */
static const double PIO2_1 = 1.57079632673412561417e+00;
static const double PIO2_1T = 6.07710050650619224932e-11;
static const double TWO_OVER_PI = 6.36619772367581382433e-01;

/* sin and cos of |r| <= pi/4 by Taylor series to r^19 / r^18 (error < 1e-17) */
static double sin_k(double r)
{
    const double r2 = r * r;
    double s = 0.0;
    double c = 1.0;
    /* Horner on 1 - r2/(2*3) (1 - r2/(4*5) (1 - ...)) */
    for (int n = 19; n >= 3; n -= 2) {
        c = 1.0 - r2 / ((double)(n - 1) * (double)n) * c;
    }
    s = r * c;
    return s;
}

static double cos_k(double r)
{
    const double r2 = r * r;
    double c = 1.0;
    for (int n = 18; n >= 2; n -= 2) {
        c = 1.0 - r2 / ((double)(n - 1) * (double)n) * c;
    }
    return c;
}

/* x = k pi/2 + r; returns r, sets quadrant k mod 4. Valid for |x| < 2^19. */
static double reduce(double x, int *q)
{
    const double kd = x * TWO_OVER_PI;
    /* round to nearest without libm */
    const long k = (long)(kd < 0.0 ? kd - 0.5 : kd + 0.5);
    const double kk = (double)k;
    *q = (int)(k & 3);
    return (x - kk * PIO2_1) - kk * PIO2_1T;
}

static double sin_d(double x, int shift)
{
    int q;
    const double r = reduce(x, &q);
    switch ((q + shift) & 3) {
    case 0:
        return sin_k(r);
    case 1:
        return cos_k(r);
    case 2:
        return -sin_k(r);
    default:
        return -cos_k(r);
    }
}

float sinf(float x)
{
    if (!(fabsf(x) < 524288.0f)) { /* NaN, inf or huge: not used by the core */
        return (x - x) / (x - x);
    }
    return (float)sin_d((double)x, 0);
}

float cosf(float x)
{
    if (!(fabsf(x) < 524288.0f)) {
        return (x - x) / (x - x);
    }
    return (float)sin_d((double)x, 1);
}

float cbrtf(float x)
{
    if (x == 0.0f || !(fabsf(x) <= 3.4028235e38f)) {
        return x + x; /* +-0, inf, NaN */
    }
    const double a = fabs((double)x);
    /* initial guess from the exponent bits, then Newton in double */
    uint64_t b;
    memcpy(&b, &a, sizeof b);
    b = b / 3u + (uint64_t)0x2A9F7893782DA1CEull;
    double y;
    memcpy(&y, &b, sizeof y);
    for (int i = 0; i < 6; i++) {
        y = y - (y * y * y - a) / (3.0 * y * y);
    }
    return (float)(x < 0.0f ? -y : y);
}
