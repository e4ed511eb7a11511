/* qmath_q31.h - fixed-point helpers for the integer control core (no FPU).
 *
 * Conventions
 *  - "Qm.n" is a signed int32 with n fraction bits (value = raw * 2^-n); the
 *    generic functions take the input/output fraction bits as arguments
 *    (fin, fout, shift).  All results are SATURATED to [INT32_MIN, INT32_MAX]
 *    (or to the documented range): nothing ever wraps and no signed overflow
 *    can happen for any input.
 *  - Right shifts of negative values go through q_asr32/q_asr64, written with
 *    ~ so that only non-negative values are shifted (C99 6.5.7p5 leaves >> of
 *    negatives implementation-defined); GCC folds them into one ASR.
 *  - Conversions uint32 -> int32 of values >= 2^31 go through q_u2s.
 *  - Pure integer arithmetic: bit-exact on every C99 platform (x86-64 host,
 *    Cortex-M0 target).  int64 products are __aeabi_lmul calls on the M0, so
 *    the hot-path functions (everything the control step calls) use none:
 *    they use q_mulhi* (16-bit partial products) and 32-bit saturation.
 *    q_mul, q_shl_sat, q_recip, q_div, q_rsqrt use int64 (init time, tests).
 *  - Error bounds quoted as "tested" are asserted by the qmath Check suite
 *    against a double-precision reference over the whole input range
 *    (exhaustive where small, otherwise dense stride + powers of two and
 *    their neighbours + fixed-seed LCG samples).
 *
 * Static tables (qmath_q31.c): 2 x 129 + 3 x 257 uint32 + 256 bytes = 4372 bytes
 * of flash. */
#ifndef QMATH_Q31_H
#define QMATH_Q31_H

#include <stdint.h>

#define Q_ONE30 ((int32_t)0x40000000) /* 1.0 in Q1.30 (2^30) */

/* int64 -> int32, saturated. */
static inline int32_t q_sat64(int64_t x)
{
    return x > INT32_MAX ? INT32_MAX : (x < INT32_MIN ? INT32_MIN : (int32_t)x);
}

/* floor(x / 2^s) for s in 0..63, without relying on >> of negative values. */
static inline int64_t q_asr64(int64_t x, unsigned s)
{
    return x >= 0 ? (x >> s) : ~((~x) >> s);
}

/* floor(x / 2^s) for s in 0..31. */
static inline int32_t q_asr32(int32_t x, unsigned s)
{
    return x >= 0 ? (x >> s) : ~((~x) >> s);
}

/* Two's-complement reinterpretation uint32 -> int32 without the
 * implementation-defined conversion of values >= 2^31. */
static inline int32_t q_u2s(uint32_t v)
{
    return v >= 0x80000000u ? -(int32_t)(~v) - 1 : (int32_t)v;
}

/* a + b, a - b: any Q format (same for both operands), saturated: exact
 * whenever the exact result fits, else INT32_MIN/INT32_MAX.  32-bit only (no
 * int64 on the M0): the wrapped unsigned sum overflowed iff both operands of
 * the addition have the same sign and the sum's sign differs. */
static inline int32_t q_add(int32_t a, int32_t b)
{
    const uint32_t r = (uint32_t)a + (uint32_t)b;
    if ((((uint32_t)a ^ r) & ((uint32_t)b ^ r)) >= 0x80000000u) {
        return a < 0 ? INT32_MIN : INT32_MAX;
    }
    return q_u2s(r);
}
static inline int32_t q_sub(int32_t a, int32_t b)
{
    const uint32_t r = (uint32_t)a - (uint32_t)b;
    if ((((uint32_t)a ^ (uint32_t)b) & ((uint32_t)a ^ r)) >= 0x80000000u) {
        return a < 0 ? INT32_MIN : INT32_MAX;
    }
    return q_u2s(r);
}
static inline int32_t q_neg(int32_t a) { return a == INT32_MIN ? INT32_MAX : -a; }
static inline int32_t q_abs(int32_t a) { return a < 0 ? q_neg(a) : a; }

/* |a| as uint32, exact for every a (|INT32_MIN| = 2^31). */
static inline uint32_t q_absu(int32_t a)
{
    return a < 0 ? (uint32_t)0 - (uint32_t)a : (uint32_t)a;
}

/* clamp x to [lo, hi] (lo <= hi). */
static inline int32_t q_clamp(int32_t x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* Generic product: a (Qa) * b (Qb) -> Q(a+b-shift), shift in 0..62.
 * The exact int64 product is rounded to nearest (ties towards +inf) and
 * saturated to int32.  Error <= 0.5 LSB of the result when it fits (exact
 * rounding, tested).  One __aeabi_lmul on the M0. */
static inline int32_t q_mul(int32_t a, int32_t b, unsigned shift)
{
    int64_t p = (int64_t)a * b;
    if (shift > 0u) {
        p = q_asr64(p + ((int64_t)1 << (shift - 1u)), shift);
    }
    return q_sat64(p);
}

/* x * 2^s (s in 0..31), saturated. */
static inline int32_t q_shl_sat(int32_t x, unsigned s)
{
    return q_sat64((int64_t)x * ((int64_t)1 << s));
}

/* Number of leading zero bits of x (32 for x = 0); software (no CLZ on M0):
 * two compares and a 256-entry byte table.  Exact (tested at every bit width
 * and against a bit loop on random inputs). */
unsigned q_clz32(uint32_t x);

/* High words of 32x32-bit products without int64 (the M0 has only MULS
 * 32x32->32): four 16x16-bit partial products, carries propagated exactly.
 *   q_mulhi    signed x signed     floor(a b / 2^32)
 *   q_mulhi_su signed x unsigned   floor(a b / 2^32)
 *   q_umulhi   unsigned x unsigned floor(a b / 2^32)
 * Exact (tested against int64 on extremes, powers of two and random pairs).
 * a = ah 2^16 + al, b = bh 2^16 + bl (al, bl in [0, 2^16)):
 * a b = ah bh 2^32 + (ah bl + hi16(al bl)) 2^16 + al bh 2^16 + lo16(al bl);
 * each partial sum is bounded in the comment next to it (no overflow). */
static inline int32_t q_mulhi_inl(int32_t a, int32_t b)
{
    const int32_t ah = q_asr32(a, 16u), bh = q_asr32(b, 16u);
    const uint32_t al = (uint32_t)a & 0xFFFFu, bl = (uint32_t)b & 0xFFFFu;
    const uint32_t ll = al * bl;                                  /* < 2^32 */
    const int32_t m1 = ah * (int32_t)bl + (int32_t)(ll >> 16);    /* |.| < 2^31 - 2^15 */
    const int32_t m2 = (int32_t)al * bh + (int32_t)((uint32_t)m1 & 0xFFFFu); /* idem */
    return ah * bh + q_asr32(m1, 16u) + q_asr32(m2, 16u);
}

static inline int32_t q_mulhi_su_inl(int32_t a, uint32_t b)
{
    const int32_t ah = q_asr32(a, 16u);
    const uint32_t bh = b >> 16;
    const uint32_t al = (uint32_t)a & 0xFFFFu, bl = b & 0xFFFFu;
    const uint32_t ll = al * bl;
    const int32_t m1 = ah * (int32_t)bl + (int32_t)(ll >> 16);    /* |.| < 2^31 - 2^15 */
    const uint32_t m2 = al * bh + ((uint32_t)m1 & 0xFFFFu);       /* <= 2^32 - 2^16 */
    /* ah bh in [-2^31 + 2^15, 2^31 - 2^17 + 1]; + [-2^15, 2^15) + [0, 2^16):
     * the partial sum stays in int32 and the result (floor of a value in
     * [-2^31, 2^31)) too */
    return ah * (int32_t)bh + q_asr32(m1, 16u) + (int32_t)(m2 >> 16);
}

static inline uint32_t q_umulhi_inl(uint32_t a, uint32_t b)
{
    const uint32_t ah = a >> 16, bh = b >> 16, al = a & 0xFFFFu, bl = b & 0xFFFFu;
    const uint32_t ll = al * bl;
    const uint32_t m1 = ah * bl + (ll >> 16);                     /* <= 2^32 - 2^16 */
    const uint32_t m2 = al * bh + (m1 & 0xFFFFu);                 /* idem */
    return ah * bh + (m1 >> 16) + (m2 >> 16);
}

/* out-of-line copies (one body each in the image) */
int32_t q_mulhi(int32_t a, int32_t b);
int32_t q_mulhi_su(int32_t a, uint32_t b);
uint32_t q_umulhi(uint32_t a, uint32_t b);

/* v 2^s for v < 2^31: s < 0 rounds to nearest (ties up), s > 0 saturates to
 * INT32_MAX.  Exact up to that rounding. */
static inline int32_t q_shl_round_sat(uint32_t v, int s)
{
    if (s < 0) {
        const unsigned k = (unsigned)(-s);
        return k >= 32u ? 0 : (int32_t)(((v >> (k - 1u)) + 1u) >> 1);
    }
    if (s > 0) {
        const unsigned k = (unsigned)s;
        return (k >= 31u || v > (0x7FFFFFFFu >> k)) ? (v == 0u ? 0 : INT32_MAX) : (int32_t)(v << k);
    }
    return (int32_t)v;
}

/* A constant gain c (Q(fc), any sign) applied to an x of format Q(fx) with
 * the result in Q(fr), prepared once (q_gain_make, init time) so that the hot
 * path is one q_mulhi_su and a shift: c is normalised to m in [2^31, 2^32)
 * (exact, no rounding), sh is the shift left over.
 * q_gain(x, g) = x c 2^(fr-fx-fc), saturated.  Error: the product is floored
 * at 2^-32 of m's scale, then rounded to nearest by the shift:
 *   sh < 0: |error| < 0.5 + 2^sh LSB;  sh = 0: < 1 LSB;  sh > 0 (|c| >= 1 in
 *   the result's LSB per input LSB): < 2^sh LSB.  c = 0 gives 0.
 * Tested against an exact reference for many (c, fx, fr). */
typedef struct {
    uint32_t m;     /* |c| normalised, [2^31, 2^32), or 0 */
    int8_t sh;      /* left shift after the product (negative: right, rounded) */
    uint8_t neg;    /* c < 0 */
} q_gain_t;

/* @return 0, or -1 if the shift is outside [-63, 31] (then g is a 0 gain). */
int q_gain_make(q_gain_t *g, int32_t c, unsigned fc, unsigned fx, unsigned fr);

static inline int32_t q_gain(int32_t x, const q_gain_t *g)
{
    int32_t v = q_mulhi_su_inl(x, g->m); /* |v| < |x| <= 2^31: v + 1 cannot wrap */
    const int sh = g->sh;
    if (sh < 0) {
        const unsigned k = (unsigned)(-sh);
        v = (k >= 33u) ? 0 : q_asr32(q_asr32(v, k - 1u) + 1, 1u); /* round, ties up */
    } else if (sh > 0) {
        const int32_t lim = INT32_MAX >> sh;
        v = v > lim ? INT32_MAX : (v < -lim - 1 ? INT32_MIN : q_u2s((uint32_t)v << sh));
    }
    return g->neg ? q_neg(v) : v;
}

/* The differentiator's terms l |x|^p sg(x) = l |x|^(p+1) / (|x| + eps) for
 * p = 2/3 (half = 0) or p = 1/2 (half = 1), on the magnitude a = |x| (Q(fin)),
 * l > 0 (Q(fl)), eps >= 0 (Q(fin)); result magnitude in Q(fout), rounded,
 * saturated.  One normalisation of a, the table of m^(p+1) (257 entries,
 * interpolated, nodes lowered by half the chord error), l 2^(r/3) (or
 * 2^(r/2)) for the exponent residue r prepared at init (so no separate
 * gain), the normalisation of a + eps derived from a's (or eps's) with one
 * carry test (no second clz), the reciprocal table (no Newton step), two
 * q_umulhi.  Error: relative <= 5e-6 + 1 LSB (tested; measured 3.3e-6: the
 * tables +-1.6e-6 / +-1.3e-6 and the reciprocal +-2.3e-6, plus the floors).
 * eps = 0 gives l |x|^p. */
typedef struct {
    uint32_t km[3];   /* l 2^(r/3) or l 2^(r/2), normalised to [2^31, 2^32) */
    int16_t ks[3];    /* the matching shift, fin + fout folded in */
    uint32_t eps;     /* Q(fin) */
    uint32_t en;      /* eps normalised (eps << ce) */
    uint8_t ce;       /* clz(eps) */
    uint8_t half;     /* 1: p = 1/2 */
    uint8_t fin;
} q_powsg_t;

/* @return 0, or -1 for l <= 0, eps < 0 or a format above 31. */
int q_powsg_make(q_powsg_t *k, int half, int32_t l, unsigned fl, int32_t eps, unsigned fin,
                 unsigned fout);
/* the unshifted value v (< 2^30) and *s: the result is q_shl_round_sat(v, *s)
 * (so one evaluation serves several output formats: *s - 3 is Q(fout - 3)). */
uint32_t q_powsg_raw(uint32_t a, const q_powsg_t *k, int *s);
static inline int32_t q_powsg(uint32_t a, const q_powsg_t *k)
{
    int s;
    const uint32_t v = q_powsg_raw(a, k, &s);
    return q_shl_round_sat(v, s);
}

/* c a / (a + eps): a constant c > 0 (Q(fc)) times the smoothed sign of the
 * magnitude a (Q(fin)), result Q(fout).  For a >= eps it is evaluated as
 * c - (c eps) / (a + eps) (one q_umulhi with c eps prepared), else as
 * c (a / (a + eps)) (two).  eps = 0 gives c (a > 0) or 0.  Error:
 * <= 3e-6 c min(sg, 1 - sg) + 2 LSB (tested). */
typedef struct {
    q_gain_t g;       /* c: Q30 -> Q(fout) */
    int32_t cout;     /* c in Q(fout), rounded */
    uint32_t kte;     /* c eps normalised */
    int16_t ste;      /* its shift */
    uint32_t eps;     /* Q(fin) */
} q_sgk_t;

/* @return 0, or -1 for c <= 0 or eps < 0 or a format out of range. */
int q_sgk_make(q_sgk_t *k, int32_t c, unsigned fc, int32_t eps, unsigned fin, unsigned fout);
int32_t q_sgk(uint32_t a, const q_sgk_t *k);

/* floor(sqrt(x)) for every uint32 x (bit-by-bit, no division).  Exact (tested). */
uint32_t q_isqrt32(uint32_t x);

/* floor(cbrt(x)) for every uint32 x (digit-by-digit, Hacker's Delight 11-2,
 * no division).  Exact (tested at every cube and its neighbours + sweep). */
uint32_t q_icbrt32(uint32_t x);

/* 1/x: x is Q(fin) (fin 0..31, x != 0), result Q(fout) (fout 0..31), rounded,
 * saturated to +-INT32_MAX; x = 0 gives INT32_MAX.  Table (129 entries) +
 * linear interpolation + one Newton step.  Tested: relative error <= 2e-9
 * (+0.5 LSB rounding) whenever the result is not saturated. */
int32_t q_recip(int32_t x, unsigned fin, unsigned fout);

/* a/b * 2^frac (a, b in the same Q format, frac 0..31), rounded, saturated;
 * b = 0 gives +-INT32_MAX by the sign of a (0 for a = 0).  Same method as
 * q_recip (no division instruction).  Tested: relative error <= 2e-9
 * (+0.5 LSB) where not saturated. */
int32_t q_div(int32_t a, int32_t b, unsigned frac);

/* a/d in Q1.30 for a <= d (d > 0): result in [0, 2^30]; d = 0 gives 0.
 * Fast (hot path, no Newton step): one normalisation, the interpolated
 * reciprocal table (257 entries, nodes lowered by half the chord error:
 * relative error within +-2.3e-6) and one q_umulhi, evaluated as a/d when
 * a <= d/2 and as 1 - (d-a)/d otherwise, so the table error scales with
 * min(r, 1 - r).  Tested: |error| <= 3e-6 min(r, 1-r) 2^30 + 2 LSB (r = a/d). */
uint32_t q_ratio_u(uint32_t a, uint32_t d);

/* Smoothed sign sg(t) = t / (|t| + eps) in Q1.30, t and eps in the same Q
 * format (any), eps >= 0 (eps <= 0 gives the exact sign, sg(0) = 0).
 * q_ratio_u(|t|, |t| + eps) with the sign: |result| <= 2^30 always; odd;
 * tested |error| <= 3e-6 min(|sg|, 1-|sg|) 2^30 + 2 LSB of Q30 (so at most
 * 1.5e-6 absolute, and within 2 LSB of +-1 once |t| >> eps). */
int32_t q_sg(int32_t t, int32_t eps);

/* |x|^(1/2): x is the magnitude (uint32) of a Q(fin) value (fin 0..31), result
 * Q(fout) (fout 0..31), rounded, saturated to INT32_MAX.  Table (129) +
 * linear interpolation, odd exponents by one q_umulhi with sqrt(2); 32-bit
 * only.  Tested: relative error <= 2.5e-6 (+1 LSB). */
int32_t q_sqrt(uint32_t x, unsigned fin, unsigned fout);

/* |x|^(-1/2): as q_sqrt; x = 0 gives INT32_MAX.  Tested: relative error
 * <= 2.5e-6 (+1 LSB) where not saturated. */
int32_t q_rsqrt(uint32_t x, unsigned fin, unsigned fout);

/* |x|^(2/3): as q_sqrt (exponent residues mod 3 by one q_umulhi with
 * 2^(2/3) or 2^(4/3)).  Tested: relative error <= 2.5e-6 (+1 LSB). */
int32_t q_pow23(uint32_t x, unsigned fin, unsigned fout);

/* sin and cos of a phase in turns, Q0.32 unsigned (2^32 = one turn, wraps
 * naturally), results Q1.30 clamped to [-2^30, 2^30].  Quadrant reduction and
 * minimax polynomials (degree 7 / 8) on [-pi/4, pi/4], Horner with q_mulhi
 * (x and x^2 in Q0.32, so each product is one exact floor).  Tested over the
 * whole phase range: |error| <= 4e-9 absolute (about 4 LSB of Q30). */
void q_sincos_turn(uint32_t ph, int32_t *s, int32_t *c);
int32_t q_sin_turn(uint32_t ph);

/* Angle Q3.28 rad -> phase in turns Q0.32 (mod one turn).  Tested (via
 * q_sin_q28): see below. */
uint32_t q_rad28_to_turn(int32_t x);

/* sin(x), x Q3.28 rad (the whole int32 range, +-8 rad), result Q1.30.
 * Tested: |error| <= 7e-9 absolute over the whole range. */
int32_t q_sin_q28(int32_t x);

#endif /* QMATH_Q31_H */
