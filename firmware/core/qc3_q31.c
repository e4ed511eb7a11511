/* qc3_q31.c - quasi-continuous 3-sliding controller (fixed point). */
#include "qc3_q31.h"

#include "iwip_err.h"
#include "qmath_q31.h"

/* a + sb (sb: the sign of b, b >= 0) as sign and magnitude (< 2^32, no wrap) */
static inline uint32_t add_sm(uint32_t a, int na, uint32_t b, int nb, int *neg)
{
    if (na == nb) {
        *neg = na;
        return a + b; /* the callers' sums are < 2^32 */
    }
    *neg = (a >= b) ? na : nb;
    return (a >= b) ? a - b : b - a;
}

int32_t qc3_q31_psi(int32_t s0, int32_t s1, int32_t s2)
{
    const uint32_t p0 = (uint32_t)q_pow23(q_absu(s0), 28u, 24u); /* |s0|^(2/3), Q24, <= 2^26 */
    const uint32_t as1 = q_absu(s1);
    const uint32_t n1 = as1 + p0;                               /* Q24, <= 2^31 + 2^26 */
    int nphi;
    const uint32_t phi1 = add_sm(as1, s1 < 0, p0, s0 < 0, &nphi); /* |phi1| <= n1 */
    const uint32_t psi1 = n1 > 0u ? q_ratio_u(phi1, n1) : 0u;   /* |Psi1|, Q30 */
    /* W = 2 sqrt(N1): sqrt(N1) in Q24 is 2 sqrt(N1) in Q23 (<= 2^28) */
    const uint32_t w = (uint32_t)q_sqrt(n1, 24u, 24u);         /* Q23 */
    const uint32_t as2 = q_absu(s2);
    const uint32_t den = as2 + w;                               /* Q23, < 2^32 */
    if (den == 0u) {
        return 0;
    }
    /* W |Psi1|: Q23 * Q30 -> Q23, one exact floor (w << 1 < 2^29, psi1 << 1 <= 2^31) */
    const uint32_t wp = q_umulhi(w << 1, psi1 << 1);           /* <= w */
    int nnum;
    const uint32_t num = add_sm(as2, s2 < 0, wp, nphi, &nnum);   /* |num| <= den */
    const int32_t r = (int32_t)q_ratio_u(num, den);
    return nnum ? -r : r;
}

int qc3_q31_init(qc3_q31_t *c, const qc3_q31_cfg_t *cfg)
{
    c->cfg = *cfg;
    (void)q_gain_make(&c->g_dta, cfg->dta, 23u, 30u, 23u); /* Psi Q30 -> Q23 */
    qc3_q31_reset(c);
    return IWIP_OK;
}

void qc3_q31_reset(qc3_q31_t *c)
{
    c->k = 0u;
    c->u = 0;
    c->psi = 0;
}

int32_t qc3_q31_step(qc3_q31_t *c, int32_t s0, int32_t s1, int32_t s2, int32_t u_lo,
                     int32_t u_hi)
{
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    c->psi = qc3_q31_psi(s0, s1, s2);
    if (c->k <= c->cfg.k0) {
        c->u = 0;
        return 0;
    }
    const int32_t u = q_clamp(q_sub(c->u, q_gain(c->psi, &c->g_dta)), u_lo, u_hi);
    c->u = u;
    return u;
}
