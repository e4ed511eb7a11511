/* qc3_q31.h - Levant's (2005) quasi-continuous 3-sliding controller,
 * fixed-point build (integer only).  Same law and evaluation order as
 * qc3_f32.h:
 *
 *   N1 = |s1| + |s0|^(2/3),  Psi1 = (s1 + |s0|^(2/3) sign s0) / N1  (0 at N1 = 0)
 *   W  = 2 N1^(1/2),         Psi  = (s2 + W Psi1) / (|s2| + W)        (0 at den = 0)
 *   u <- u - dt alpha Psi,   u = 0 while k dt <= t0,  u_lo <= u <= u_hi
 *
 * Formats: s0 Q3.28 rad, s1 Q7.24 rad/s, s2 Q8.23 rad/s^2; N1, |s0|^(2/3),
 * Psi1 numerator in Q7.24 (the law adds rad^(2/3) to rad/s, as the float one);
 * W and the Psi denominator in Q8.23; Psi1, Psi in Q1.30 with |Psi| <= 2^30
 * guaranteed (the ratio helper clamps to [0, 2^30]); u in Q8.23 rad/s^2.
 * The manifold's time scale kappa and the implicit step as in qc3_f32.h. */
#ifndef QC3_Q31_H
#define QC3_Q31_H

#include <stdint.h>

#include "qmath_q31.h"

#define QC3_Q31_PSI_FRAC 30

typedef struct {
    int32_t dta;    /* dt * alpha [rad/s^2 per step], Q8.23 (alpha > 0 stabilises) */
    uint32_t k0;    /* u is held at 0 while k <= k0 (k = steps since reset), i.e. k dt <= t0 */
    uint8_t implicit; /* 1: the implicit step of qc3_f32.h */
    uint8_t scaled;   /* 1: kappa != 1, s1 and s2 are scaled by ik, ik2 first */
    int32_t ik;     /* 1/kappa, Q4.27 */
    int32_t ik2;    /* 1/kappa^2, Q7.24 */
    int32_t hak;    /* dt alpha / kappa^2, Q8.23, in (0, 2^30) when implicit */
} qc3_q31_cfg_t;

typedef struct {
    qc3_q31_cfg_t cfg;
    q_gain_t g_dta;  /* dta prepared for Psi Q30 -> Q23 (init) */
    q_gain_t g_ik;   /* 1/kappa prepared (init) */
    q_gain_t g_ik2;  /* 1/kappa^2 prepared (init) */
    uint32_t k;     /* steps taken since reset */
    int32_t u;      /* integrated control, Q8.23 */
    int32_t psi;    /* last Psi, Q1.30 */
} qc3_q31_t;

/* Psi(s0 Q28, s1 Q24, s2 Q23) in Q1.30; |Psi| <= 2^30 for every input. */
int32_t qc3_q31_psi(int32_t s0, int32_t s1, int32_t s2);

/* The implicit step's Psi (qc3_f32_psi_implicit): s0 Q28, s1 Q24, s2 Q23,
 * ha = dt alpha (/ kappa^2) Q23 > 0; result Q1.30, |Psi| <= 2^30.  Same
 * closed form as the float one: one normalisation of (M, N, ha) to a common
 * scale, two q_umulhi, one q_sqrt, one q_ratio_u; no int64, no division. */
int32_t qc3_q31_psi_implicit(int32_t s0, int32_t s1, int32_t s2, int32_t ha);

/* @retval IWIP_OK
 * @retval IWIP_EINVAL implicit or scaled > 1, implicit with hak outside (0, 2^30). */
int qc3_q31_init(qc3_q31_t *c, const qc3_q31_cfg_t *cfg);

void qc3_q31_reset(qc3_q31_t *c);

/* One period: sigma, sigma', sigma'' (Q28, Q24, Q23) for t = (k+1) dt;
 * returns u (Q8.23) to hold over the period, within [u_lo, u_hi] (u_lo <=
 * u_hi; the warm-up's 0 is not clamped). */
int32_t qc3_q31_step(qc3_q31_t *c, int32_t s0, int32_t s1, int32_t s2, int32_t u_lo,
                     int32_t u_hi);

#endif /* QC3_Q31_H */
