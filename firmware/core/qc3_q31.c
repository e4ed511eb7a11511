/* qc3_q31.c - quasi-continuous 3-sliding controller (fixed point). */
#include "qc3_q31.h"

#include "iwip_err.h"
#include "qmath_q31.h"

#define Q30_ONE 0x40000000u /* 1 in Q1.30 */

/* a + sb (sb: the sign of b, b >= 0) as sign and magnitude (< 2^32, no wrap) */
static inline uint32_t add_sm(uint32_t a, int na, uint32_t b, int nb, int *neg)
{
    if (na == nb) {
        *neg = na;
        return a + b; /* the callers' sums are < 2^32 */
    }
    *neg = (a >= b) ? na : nb;
    return (a >= b) ? (a - b) : (b - a);
}

/* |Psi1| (Q30, its sign in *nphi), N1 (Q24) and W = 2 N1^(1/2) (Q23) */
static uint32_t psi1_w(int32_t s0, int32_t s1, int *nphi, uint32_t *n1o, uint32_t *wo)
{
    const uint32_t p0 = (uint32_t)q_pow23(q_absu(s0), 28u, 24u); /* |s0|^(2/3), Q24, <= 2^26 */
    const uint32_t as1 = q_absu(s1);
    const uint32_t n1 = as1 + p0;                               /* Q24, <= 2^31 + 2^26 */
    const uint32_t phi1 = add_sm(as1, s1 < 0, p0, s0 < 0, nphi); /* |phi1| <= n1 */
    *n1o = n1;
    /* W = 2 sqrt(N1): sqrt(N1) in Q24 is 2 sqrt(N1) in Q23 (<= 2^28) */
    *wo = (uint32_t)q_sqrt(n1, 24u, 24u);                       /* Q23 */
    return (n1 > 0u) ? q_ratio_u(phi1, n1) : 0u;                /* |Psi1|, Q30 */
}

int32_t qc3_q31_psi(int32_t s0, int32_t s1, int32_t s2)
{
    int nphi;
    uint32_t n1;
    uint32_t w;
    const uint32_t psi1 = psi1_w(s0, s1, &nphi, &n1, &w);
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

static inline int32_t signed_q30(uint32_t mag, int neg)
{
    return neg ? -(int32_t)mag : (int32_t)mag; /* mag <= 2^30 */
}

/* x 2^sh for sh in [-3, 28] (right shifts truncate) */
static inline uint32_t shift_u(uint32_t x, int sh)
{
    return (sh >= 0) ? (x << (unsigned)sh) : (x >> (unsigned)(-sh));
}

int32_t qc3_q31_psi_implicit(int32_t s0, int32_t s1, int32_t s2, int32_t ha)
{
    int nphi;
    uint32_t n1;
    uint32_t w;
    const uint32_t psi1 = psi1_w(s0, s1, &nphi, &n1, &w);
    const uint32_t as2 = q_absu(s2);
    const uint32_t uh = (ha > 0) ? (uint32_t)ha : 1u;          /* Q23, < 2^30 (init) */
    if (n1 == 0u) { /* Psi = Sgn(v): v = 0 when the step can reach it */
        return signed_q30((as2 <= uh) ? q_ratio_u(as2, uh) : Q30_ONE, s2 < 0);
    }
    /* the equation at v = 0: g0 = ha Psi1 - s2 (Q23) */
    const uint32_t hp = q_umulhi(uh << 1, psi1 << 1);
    int ng;
    const uint32_t g = add_sm(hp, nphi, as2, s2 > 0, &ng);
    if (g == 0u) {
        return signed_q30(psi1, nphi);
    }
    /* mirrored to v > 0 (flip when g0 > 0): c = sg s2, q1 = sg Psi1,
     * ha Psi^2 - M Psi + N = 0 with M = c + w + ha > 0, N = c + w q1 */
    int flip = 0;
    if (ng == 0) {
        flip = 1;
    }
    const int nc = (s2 < 0) ^ flip;
    const uint32_t wq = q_umulhi(w << 1, psi1 << 1);            /* w |q1|, Q23 */
    int nn;
    const uint32_t n = add_sm(as2, nc, wq, nphi ^ flip, &nn);   /* < 2^31 + 2^28 */
    int nm;
    const uint32_t m = add_sm(as2, nc, w + uh, 0, &nm);          /* < 2^32 */
    if ((nm != 0) || (m == 0u)) {
        return qc3_q31_psi(s0, s1, s2); /* M > 0 in exact arithmetic */
    }
    /* one scale for all three, the largest in [2^28, 2^29), read as Q30 */
    uint32_t x = (n > m) ? n : m;
    x = (uh > x) ? uh : x;
    const int sh = (int)q_clz32(x) - 3; /* in [-3, 28]: x >= 1 */
    const uint32_t mm = shift_u(m, sh);
    const uint32_t nq = shift_u(n, sh);
    const uint32_t hq = shift_u(uh, sh);
    const uint32_t m2 = q_umulhi(mm << 1, mm << 1);             /* M^2, Q30, < 2^28 */
    const uint32_t t4 = q_umulhi(hq << 1, nq << 1) << 2;        /* 4 ha |N|, Q30, < 2^30 */
    uint32_t disc = 0u;
    if (nn != 0) {
        disc = m2 + t4;
    } else if (m2 > t4) {
        disc = m2 - t4;
    } else {
        /* rounding: the discriminant is >= 0 in exact arithmetic */
    }
    const uint32_t den = mm + (uint32_t)q_sqrt(disc, 30u, 30u); /* < 2^31 */
    uint32_t num = nq << 1;                                     /* 2 |N|, < 2^30 */
    num = (num > den) ? den : num;
    return signed_q30(q_ratio_u(num, den), nn ^ flip);
}

int qc3_q31_init(qc3_q31_t *c, const qc3_q31_cfg_t *cfg)
{
    if ((cfg->implicit > 1u) || (cfg->scaled > 1u) ||
        ((cfg->implicit == 1u) && ((cfg->hak <= 0) || (cfg->hak >= 0x40000000)))) {
        return IWIP_EINVAL;
    }
    c->cfg = *cfg;
    (void)q_gain_make(&c->g_dta, cfg->dta, 23u, 30u, 23u); /* Psi Q30 -> Q23 */
    (void)q_gain_make(&c->g_ik, cfg->ik, 27u, 24u, 24u);   /* s1 / kappa */
    (void)q_gain_make(&c->g_ik2, cfg->ik2, 24u, 23u, 23u); /* s2 / kappa^2 */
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
    const int32_t t1 = (c->cfg.scaled != 0u) ? q_gain(s1, &c->g_ik) : s1;
    const int32_t t2 = (c->cfg.scaled != 0u) ? q_gain(s2, &c->g_ik2) : s2;
    c->psi = (c->cfg.implicit != 0u) ? qc3_q31_psi_implicit(s0, t1, t2, c->cfg.hak)
                                     : qc3_q31_psi(s0, t1, t2);
    if (c->k <= c->cfg.k0) {
        c->u = 0;
        return 0;
    }
    const int32_t u = q_clamp(q_sub(c->u, q_gain(c->psi, &c->g_dta)), u_lo, u_hi);
    c->u = u;
    return u;
}
