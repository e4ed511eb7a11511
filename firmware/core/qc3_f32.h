/* qc3_f32.h - Levant's (2005) quasi-continuous 3-sliding controller (float build).
 *
 *   N1  = |s1| + |s0|^(2/3)
 *   Psi = [s2 + 2 N1^(-1/2) (s1 + |s0|^(2/3) sign s0)] / [|s2| + 2 N1^(1/2)]
 *
 * with the denominator |s2| (the paper's |s1| is a typo, docs/design.md).  The
 * law is applied to the control *derivative* (practical relative degree 3):
 *
 *   u' = -alpha * Psi,   u = 0 for t <= t0,
 *
 * and u is integrated here, clamped each period to the bounds the caller gives
(the torque the actuator can give now: the integral does not wind up).
 * With sigma = theta1 - theta_ref and eq. (2) as written, alpha > 0 stabilises.
 *
 * Singular points: the middle term is evaluated as 2 N1^(1/2) Psi1 with
 * Psi1 = (s1 + |s0|^(2/3) sign s0) / N1 in [-1, 1], which is defined as 0 at
 * N1 = 0 (s0 = s1 = 0); Psi is defined as 0 where its denominator vanishes
 * (s0 = s1 = s2 = 0).  Rounding is monotone, so |Psi| <= 1 holds exactly in
 * float arithmetic, not only in exact arithmetic.
 *
 * Implicit option (implicit = 1): sigma'' responds to u one for one (theta1'' =
 * a sin theta1 + u + zeta, and the observer's Z2 carries u), so the step
 * u+ = u - h alpha Psi(s0, s1, s2 + u+ - u) is solved for u+ instead of
 * evaluated at the old s2: with v = s2 + u+ - u, the scalar equation
 *
 *   v - s2 + h alpha Psi(s0, s1, v) = 0
 *
 * is strictly increasing in v (Psi is non-decreasing in its third argument,
 * its slope (w - phi sign v) / (|v| + w)^2 >= 0 because |phi| <= w), so it has
 * one root; on either side of v = 0 it is a quadratic, solved in closed form
 * (the sign of the root from the equation at v = 0; at s0 = s1 = 0, Psi is the
 * set-valued sign and v = 0 when |s2| <= h alpha).  The law's step then lands
 * on the manifold s2 = -w Psi1 where the explicit one overshoots it by up to
 * h alpha: the chattering of u.  Needs alpha > 0. */
#ifndef QC3_F32_H
#define QC3_F32_H

#include <stdint.h>

/* The control period dt is given to qc3_f32_init, not held here (red_f32.h). */
typedef struct {
    float alpha;  /* gain on u' [rad/s^3]; > 0 stabilises in this sign convention */
    float t0;     /* u is held at 0 while t <= t0 [s], >= 0 */
    uint8_t implicit; /* 0 explicit (the paper), 1 implicit in u (above); alpha > 0 */
    float kappa;  /* time scale of the manifold: Psi(s0, s1/kappa, s2/kappa^2); 1 = the paper */
} qc3_f32_cfg_t;

typedef struct {
    qc3_f32_cfg_t cfg;
    float dt;     /* control period [s] */
    uint32_t k;   /* steps taken since reset */
    uint32_t k_hold; /* u is held at 0 while k <= k_hold, i.e. k*dt <= t0 */
    float u;      /* integrated control */
    float psi;    /* last Psi, for telemetry */
    float k2;     /* kappa^2 */
    float hak;    /* dt alpha / kappa^2: the implicit step's ha */
} qc3_f32_t;

/* Psi(s0, s1, s2); |Psi| <= 1, finite for all finite input, 0 at the origin.
 * Non-finite input yields 0. */
float qc3_f32_psi(float s0, float s1, float s2);

/* The implicit step's Psi: the root v of v - s2 + ha Psi(s0, s1, v) = 0
 * (ha = h alpha > 0) returned as (s2 - v) / ha = Psi(s0, s1, v), in [-1, 1].
 * Non-finite input yields 0. */
float qc3_f32_psi_implicit(float s0, float s1, float s2, float ha);

/* @retval IWIP_OK
 * @retval IWIP_EINVAL dt <= 0, t0 < 0, a non-finite value, implicit > 1, or
 *         implicit with alpha <= 0. */
int qc3_f32_init(qc3_f32_t *c, const qc3_f32_cfg_t *cfg, float dt);

void qc3_f32_reset(qc3_f32_t *c);

/* One period: takes sigma, sigma', sigma'' for time t = (k+1)*dt and returns
 * the control u to hold over the period, within [u_lo, u_hi] (u_lo <= u_hi;
 * the warm-up's 0 is not clamped). */
float qc3_f32_step(qc3_f32_t *c, float s0, float s1, float s2, float u_lo, float u_hi);

#endif /* QC3_F32_H */
