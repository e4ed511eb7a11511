/* mom_q31.c - wheel momentum management (fixed point). */
#include "mom_q31.h"

#include "iwip_err.h"

int mom_q31_init(mom_q31_t *m, const mom_q31_cfg_t *cfg)
{
    const mom_q31_cfg_t *c = cfg;
    if ((c->k_ff < 0) || (c->kp < 0) || (c->kidt < 0) || (c->a <= 0) || (c->a > Q_ONE30) ||
        (c->lean_max < 0) || (c->e_on < 0)) {
        return IWIP_EINVAL;
    }
    m->cfg = *cfg;
    int bad = q_gain_make(&m->g_kff, c->k_ff, 15u, 24u, (unsigned)MOM_Q31_W_FRAC);
    bad |= q_gain_make(&m->g_kp, c->kp, 31u, (unsigned)MOM_Q31_W_FRAC, 28u);
    bad |= q_gain_make(&m->g_kidt, c->kidt, 40u, (unsigned)MOM_Q31_W_FRAC, 28u);
    bad |= q_gain_make(&m->g_a, c->a, 30u, (unsigned)MOM_Q31_W_FRAC, (unsigned)MOM_Q31_W_FRAC);
    if (bad != 0) {
        return IWIP_EINVAL;
    }
    mom_q31_reset(m);
    return IWIP_OK;
}

void mom_q31_reset(mom_q31_t *m)
{
    m->e = 0;
    m->ef = 0;
    m->iq = 0;
    m->lean = 0;
    m->on = 0u;
    m->sat = 0u;
}

int32_t mom_q31_step(mom_q31_t *m, int32_t w, int fresh, int32_t ref_dot)
{
    const int32_t lm = m->cfg.lean_max;
    if (lm <= 0) {
        return 0;
    }
    if (fresh != 0) {
        m->e = q_add(w, q_gain(ref_dot, &m->g_kff));
    }
    m->ef = q_add(m->ef, q_gain(q_sub(m->e, m->ef), &m->g_a));
    const int32_t p = q_gain(m->ef, &m->g_kp);
    if (m->on == 0u) {
        if (q_abs(m->ef) < m->cfg.e_on) {
            return 0;
        }
        m->on = 1u;
        m->iq = q_clamp(q_neg(p), q_sub(q_neg(lm), p), q_sub(lm, p)); /* lean 0 */
    }
    const int32_t iq = q_add(m->iq, q_gain(m->e, &m->g_kidt));
    m->iq = q_clamp(iq, q_sub(q_neg(lm), p), q_sub(lm, p));
    m->sat = (m->iq != iq) ? 1u : 0u;
    m->lean = q_clamp(q_neg(q_add(p, m->iq)), q_neg(lm), lm);
    return m->lean;
}
