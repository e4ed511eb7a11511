/* red_q31.h - Levant's second-order robust exact differentiator, fixed-point
 * build (integer only, Cortex-M0).  Same recursion, same order of operations
 * and the same discretisation as red_f32.h (read that header for the maths):
 *
 *   e   = z0 - y
 *   v0  = -l13 |e|^(2/3) sg(e) + z1
 *   d1  = z1 - v0,  r1 = l12 |d1|^(1/2) sg(d1),  v1 = Z2 - r1,  Z2 = z2 + b
 *   z0 += tau v0 (+ tau^2/2 Z2 with taylor),  z1 += tau v1,  z2 += -tau l1 sg(r1)
 *
 * with sg(t) = t/(|t| + eps), b = a sin(y) + u (observer) or 0 (plain),
 * repeated `substeps` times per period, measurement held.  b is constant over
 * the sub-steps of one period and is computed once per call.
 *
 * Supported: RED_MODE_PLAIN and RED_MODE_OBSERVER, filter = 0 (Levant 2003).
 * The filtering differentiator (filter = 1) is rejected with IWIP_EINVAL.
 *
 * Q formats of the state and signals (all int32):
 *   angle  z0, y, e           Q3.28  rad          (+-8 rad,      LSB 3.7e-9)
 *   rate   z1, v0, d1         Q7.24  rad/s        (+-128 rad/s,  LSB 6.0e-8)
 *   accel  z2, b, Z2, r1, v1,
 *          u, a sin(.)        Q8.23  rad/s^2      (+-256 rad/s^2, LSB 1.2e-7)
 *   r1 for sg(r1) only        Q5.26  rad/s^2 (saturated at +-32: sg is then
 *                                     within 3e-6 of +-1 anyway)
 * Evaluation (M0 cost): l13 |e|^(2/3) sg(e) and l12 |d1|^(1/2) sg(d1) are
 * each one q_powsg (l |x|^(p+1) / (|x| + eps): one normalisation, two
 * interpolated tables, two q_umulhi; relative error <= 5e-6 + 1 LSB instead
 * of the float core's ~1e-7), tau l1 sg(r1) one q_sgk (<= 3e-6 (1 - |sg|)
 * relative to tau l1, + 2 LSB), each product by a constant one q_gain
 * (q_mulhi_su + rounding shift, < 0.5 + 2^sh LSB); the gains are prepared by
 * red_q31_init.  No int64 and no division in the step.
 * Every addition is saturating, so out-of-range transients clip instead of
 * wrapping. */
#ifndef RED_Q31_H
#define RED_Q31_H

#include <stdbool.h>
#include <stdint.h>

#include "qmath_q31.h"
#include "red_mode.h"

#define RED_Q31_ANG_FRAC 28  /* Q3.28 rad */
#define RED_Q31_RATE_FRAC 24 /* Q7.24 rad/s */
#define RED_Q31_ACC_FRAC 23  /* Q8.23 rad/s^2 */

/* Precomputed constants (ctrl_q31_cfg_from_f32 derives them from the float
 * config: l13 = lambda2 L^(1/3), l12 = lambda1 L^(1/2), tl1 = tau lambda0 L). */
typedef struct {
    int32_t tau;        /* dt/substeps [s], Q0.31, > 0 */
    int32_t half_tau2;  /* tau^2/2 [s^2], Q-12.44 (so tau <= 15.6 ms), >= 0 */
    int32_t l13;        /* lambda2 L^(1/3), Q8.23, > 0 */
    int32_t l12;        /* lambda1 L^(1/2), Q8.23, > 0 */
    int32_t tl1;        /* tau lambda0 L [rad/s^2 per sub-step], Q4.27, > 0 */
    int32_t eps_ang;    /* eps in Q3.28 (sg of e), >= 0 */
    int32_t eps_rate;   /* eps in Q7.24 (sg of d1), >= 0 */
    int32_t eps_acc;    /* eps in Q5.26 (sg of r1, evaluated in Q26), >= 0 */
    uint16_t substeps;  /* >= 1 */
    bool taylor;
    enum red_mode mode;
    int32_t model_a;    /* mlg/I [1/s^2], Q8.23, observer mode only */
    uint8_t filter;     /* must be 0 */
} red_q31_cfg_t;

/* Constants derived from the config by red_q31_init (integer only) so that
 * each term of the sub-step is one prepared evaluation (no int64, no
 * division, no separate gain products). */
typedef struct {
    q_powsg_t pe;       /* l13 |e|^(2/3) sg(e): e Q28 -> Q24 */
    q_powsg_t pd;       /* l12 |d1|^(1/2) sg(d1): d1 Q24 -> r1 Q26 (and Q23) */
    q_sgk_t sr;         /* tau l1 sg(r1): r1 Q26 -> dz2 Q23 */
    q_gain_t tau0;      /* v0 Q24 -> z0 increment Q28 */
    q_gain_t tau1;      /* v1 Q23 -> z1 increment Q24 */
    q_gain_t ht2;       /* Z2 Q23 -> z0 increment Q28 (taylor) */
    q_gain_t a;         /* sin Q30 -> a sin Q23 */
} red_q31_hot_t;

typedef struct {
    red_q31_cfg_t cfg;
    red_q31_hot_t g;
    int32_t z[3];       /* z0 Q3.28 rad, z1 Q7.24 rad/s, z2 Q8.23 rad/s^2 */
    int32_t asz0;       /* a sin(z0) Q8.23 (0 in plain mode... see accel), kept
                         * up to date by reset and step */
} red_q31_t;

/* @retval IWIP_OK
 * @retval IWIP_EINVAL tau <= 0, half_tau2 < 0, a gain <= 0, an eps < 0,
 *         substeps == 0, unknown mode, filter != 0. The state is left untouched. */
int red_q31_init(red_q31_t *d, const red_q31_cfg_t *cfg);

/* Restart the estimate at z = (y0 Q28, y1 Q24, y2 Q23). */
void red_q31_reset(red_q31_t *d, int32_t y0, int32_t y1, int32_t y2);

/* Advance one period with measurement y (Q3.28) and known input u (Q8.23,
 * observer mode only).  fresh == 0: missing sample, y is ignored and the
 * estimate is propagated with zero innovation (y = z0).  Same arguments, in
 * the same order, as red_f32_step (whose header says why a flag). */
void red_q31_step(red_q31_t *d, int32_t y, int fresh, int32_t u);

/* Estimate of y'' (Q8.23): z2 (plain), z2 + a sin(z0) + u (observer). */
int32_t red_q31_accel(const red_q31_t *d, int32_t u);

/* Estimate of zeta (Q8.23): z2 (observer), z2 - a sin(z0) - u (plain). */
int32_t red_q31_zeta(const red_q31_t *d, int32_t u);

#endif /* RED_Q31_H */
