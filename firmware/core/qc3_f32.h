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
 * float arithmetic, not only in exact arithmetic. */
#ifndef QC3_F32_H
#define QC3_F32_H

#include <stdint.h>

typedef struct {
    float dt;     /* control period [s], > 0 */
    float alpha;  /* gain on u' [rad/s^3]; > 0 stabilises in this sign convention */
    float t0;     /* u is held at 0 while t <= t0 [s], >= 0 */
} qc3_f32_cfg_t;

typedef struct {
    qc3_f32_cfg_t cfg;
    uint32_t k;   /* steps taken since reset */
    uint32_t k_hold; /* u is held at 0 while k <= k_hold, i.e. k*dt <= t0 */
    float u;      /* integrated control */
    float psi;    /* last Psi, for telemetry */
} qc3_f32_t;

/* Psi(s0, s1, s2); |Psi| <= 1, finite for all finite input, 0 at the origin.
 * Non-finite input yields 0. */
float qc3_f32_psi(float s0, float s1, float s2);

/* @retval IWIP_OK
 * @retval IWIP_EINVAL dt <= 0, t0 < 0 or a non-finite value. */
int qc3_f32_init(qc3_f32_t *c, const qc3_f32_cfg_t *cfg);

void qc3_f32_reset(qc3_f32_t *c);

/* One period: takes sigma, sigma', sigma'' for time t = (k+1)*dt and returns
 * the control u to hold over the period, within [u_lo, u_hi] (u_lo <= u_hi;
 * the warm-up's 0 is not clamped). */
float qc3_f32_step(qc3_f32_t *c, float s0, float s1, float s2, float u_lo, float u_hi);

#endif /* QC3_F32_H */
