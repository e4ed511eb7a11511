/* red_f32.h - Levant's second-order robust exact differentiator (float build).
 *
 * Recursive form of Levant (2003), as docs/design.md states it (the paper's eq. (5) is garbled),
 * with e = z0 - y:
 *
 *   v0  = -lambda2 L^(1/3) |e|^(2/3)       sg(e)       + z1      z0' = v0
 *   v1  = -lambda1 L^(1/2) |z1 - v0|^(1/2) sg(z1 - v0) + Z2      z1' = v1 (+ b)
 *   z2' = -lambda0 L sg(Z2 - v1)
 *
 * sg(t) = t / (|t| + eps) (the paper's smoothing; eps = 0 gives the exact sign).
 *
 * Two modes, same recursion:
 *  - RED_MODE_PLAIN: the paper's pure differentiator.  z2 estimates y'', Z2 = z2,
 *    b = 0, and L must bound |y'''|.
 *  - RED_MODE_OBSERVER: the known model term b = a*sin(y) + u of eq. (2) is fed
 *    into z1', so z2 estimates only the unknown zeta = C1/I (paper §III-C made the
 *    observer) and Z2 = z2 + a*sin(z0) + u estimates y''.  L then only has to
 *    bound |zeta'|, which is why a much smaller L - and far less noise
 *    amplification - works.  Inside the recursion b uses the measurement y, not
 *    z0: with z0 the error dynamics gain the unstable term +a*(z0 - theta1)
 *    (a = mlg/I = 77.6 s^-2 for set A) that a small L cannot dominate; the output
 *    Z2 uses the smoother z0 (README "Differentiator").
 *
 * Filtering variant (filter = 1): the Levant & Livne (2019) filtering
 * differentiator of order n = 2 with filtering order nf = 1, non-recursive form,
 * homogeneity weights in quarters, w the integral of the output error:
 *
 *   w'  = -k3 L^(1/4) |w|^(3/4) sg(w) + z0 - y
 *   z0' = -k2 L^(1/2) |w|^(1/2) sg(w) + z1
 *   z1' = -k1 L^(3/4) |w|^(1/4) sg(w) + Z2      (+ b in observer mode)
 *   z2' = -k0 L sg(w)
 *
 * with k = (1.1, 3.06, 4.16, 3), Levant's third-order gains.  The measurement
 * enters only through the integrator w, so zero-mean noise is averaged instead
 * of differentiated; all powers are square roots.
 *
 * Discretisation (documented in README "Discretisation"): explicit Euler over
 * `substeps` equal sub-steps of dt/substeps, the measurement held, plus, when
 * `taylor` is set, the Livne-Levant (2014) second-order Taylor term
 * z0 += tau^2/2 * Z2.
 *
 * Implicit discretisation (disc = RED_DISC_IMPLICIT, filter = 0, substeps = 1;
 * Acary-Brogliato's implicit sliding modes as Mojallizadeh, Brogliato and
 * Acary (2021) apply them to this differentiator): backward Euler of the
 * non-recursive form with the exact, set-valued sign,
 *
 *   z0+ = z0 + h (z1+ - k1 L^(1/3) |e+|^(2/3) s)          e+ = z0+ - y,
 *   z1+ = z1 + h (z2+ + b - k2 L^(2/3) |e+|^(1/3) s)      s in Sgn(e+)
 *   z2+ = z2 - h k3 L s                                   (Sgn(0) = [-1, 1])
 *
 * with k1 = lambda2, k2 = lambda1 lambda2^(1/2), k3 = lambda0 (the recursive
 * gains rewritten; Levant's 2, 2.12, 1.1), b held.  With r = |e+|^(1/3) =
 * h L^(1/3) x this is one scalar equation in x >= 0,
 *
 *   x^3 + k1 x^2 + k2 x + k3 = P,   P = |z0 + h z1 + h^2 (z2 + b) - y| / (h^3 L),
 *
 * solved exactly: P <= k3 gives x = 0, e+ = 0 and s = p / (h^3 L k3) inside
 * [-1, 1]; otherwise s = sign(p) and the cubic's one positive root by four
 * Newton steps from an upper bound (monotone, converged to float precision).
 * No eps: the set-valued sign needs no smoothing.  zp is that posterior at the
 * sample's time; z is its one-period prediction (z0 + h z1 + h^2/2 Z2 with
 * taylor, z1 + h Z2, z2), so z means the same in both discretisations: the
 * estimate for the next sample.
 *
 * Caller-allocated state; init validates the config, reset restarts from a
 * measurement, step runs in constant time and never fails. */
#ifndef RED_F32_H
#define RED_F32_H

#include <stdbool.h>
#include <stdint.h>

#include "red_mode.h"

/* The sampling period dt is not in the config: it is the loop's, given to
 * red_f32_init (as to qc3_f32_init, mom_f32_init and refgen_f32_init), so a
 * config that embeds these (ctrl_f32_cfg_t) holds it once. */
typedef struct {
    float L;           /* Lipschitz constant: bound of |y'''| (plain) or |zeta'| (observer) */
    float lambda0;     /* 1.1 (Levant) */
    float lambda1;     /* 1.5 */
    float lambda2;     /* 2.0 */
    float eps;         /* sign smoothing, >= 0; the paper uses 1e-4 */
    uint16_t substeps; /* >= 1 Euler sub-steps per dt */
    bool taylor;       /* add the Livne-Levant tau^2/2 term to z0 */
    enum red_mode mode;
    float model_a;     /* mlg/I [1/s^2], observer mode only */
    uint8_t filter;    /* filtering order nf: 0 (Levant 2003) or 1 (Levant-Livne 2019) */
    float k[4];        /* filter = 1: gains k0..k3, default (1.1, 3.06, 4.16, 3) */
    uint8_t disc;      /* enum red_disc; implicit needs filter = 0 and substeps = 1 */
} red_f32_cfg_t;

typedef struct {
    red_f32_cfg_t cfg;
    float l13, l12, l1; /* L^(1/3)*lambda2, L^(1/2)*lambda1, L*lambda0, precomputed */
    float g[4];         /* filter = 1: k_i L^((4-i)/4) ... precomputed, g[0] = k0 L */
    float tau;          /* dt / substeps */
    float z[3];         /* z0 ~ y, z1 ~ y', z2 ~ y'' (plain) or zeta (observer) */
    float w;            /* filter = 1: integral of the output error */
    float sin_z0;       /* sin(z[0]), refreshed whenever z[0] changes */
    float zp[3];        /* implicit: the posterior at the last sample's time */
    float ik[3];        /* implicit: k1, k2, k3 of the non-recursive form */
    float ih3L;         /* implicit: 1/(h^3 L) */
    float ic[3];        /* implicit: h^3 L, h^2 L k2, h L k3 */
    float ix;           /* implicit: the last x (tests) */
    float is;           /* implicit: the last s in [-1, 1] (tests) */
} red_f32_t;

/* Fill the paper's values: lambda = (1.1, 1.5, 2), L = 100, eps = 1e-4,
 * one plain Euler step per period. */
void red_f32_cfg_default(red_f32_cfg_t *cfg);

/* dt: the sampling period [s], > 0.
 * @retval IWIP_OK
 * @retval IWIP_EINVAL a value is non-finite or out of range (dt, L, lambdas,
 *         eps < 0, substeps == 0, unknown mode or disc, implicit with filter != 0
 *         or substeps != 1). The state is left untouched. */
int red_f32_init(red_f32_t *d, const red_f32_cfg_t *cfg, float dt);

/* Restart the estimate at z = (y0, y1, y2). */
void red_f32_reset(red_f32_t *d, float y0, float y1, float y2);

/* Advance one period with measurement y and known input u (observer mode; ignored
 * in plain mode).  fresh == 0: missing sample, y is ignored and the estimate
 * is propagated with zero innovation (y = z0).
 *
 * The argument order and the missing-sample convention are red_q31_step's,
 * and every core step's (ctrl, mom, red; f32 and q31): the state, then each
 * measurement followed by its fresh flag, then the known inputs.  An explicit
 * flag works in both arithmetics (an integer has no NaN to spare, and a flag
 * does not make a NaN in the data path mean something); the float step also
 * takes a non-finite y as missing, for robustness, as it always has. */
void red_f32_step(red_f32_t *d, float y, int fresh, float u);

/* Estimate of y'' : z2 in plain mode, z2 + a*sin(z0) + u in observer mode. */
static inline float red_f32_accel(const red_f32_t *d, float u)
{
    /* sin(z0) is cached whenever z0 changes */
    return d->z[2] + ((d->cfg.mode == RED_MODE_OBSERVER) ? d->cfg.model_a * d->sin_z0 + u : 0.0f);
}

/* Estimate of the perturbation zeta = C1/I (paper §III-C):
 * observer mode: z2; plain mode: z2 - a*sin(z0) - u. */
static inline float red_f32_zeta(const red_f32_t *d, float u)
{
    if (d->cfg.mode == RED_MODE_OBSERVER) {
        return d->z[2];
    }
    return d->z[2] - d->cfg.model_a * d->sin_z0 - u;
}

#endif /* RED_F32_H */
