/* mom_f32.c - wheel momentum management (float build). */
#include "mom_f32.h"

#include <math.h>

#include "fmath_f32.h"
#include "iwip_err.h"

int mom_f32_init(mom_f32_t *m, const mom_f32_cfg_t *cfg, float dt)
{
    const mom_f32_cfg_t *c = cfg;
    if (!isfinite(dt) || !(dt > 0.0f) || !isfinite(c->k_ff) || (c->k_ff < 0.0f) ||
        !isfinite(c->kp) || (c->kp < 0.0f) || !isfinite(c->ki) || (c->ki < 0.0f) ||
        !isfinite(c->a) || !(c->a > 0.0f) || (c->a > 1.0f) || !isfinite(c->lean_max) ||
        (c->lean_max < 0.0f) || !isfinite(c->e_on) || (c->e_on < 0.0f)) {
        return IWIP_EINVAL;
    }
    m->cfg = *cfg;
    m->kidt = c->ki * dt;
    mom_f32_reset(m);
    return IWIP_OK;
}

void mom_f32_reset(mom_f32_t *m)
{
    m->e = 0.0f;
    m->ef = 0.0f;
    m->iq = 0.0f;
    m->lean = 0.0f;
    m->on = 0u;
    m->sat = 0u;
}

float mom_f32_step(mom_f32_t *m, float w, int fresh, float ref_dot)
{
    const mom_f32_cfg_t *c = &m->cfg;
    if (!(c->lean_max > 0.0f)) {
        return 0.0f;
    }
    if ((fresh != 0) && (isfinite(w) != 0)) {
        m->e = w + (c->k_ff * ref_dot);
    }
    m->ef += c->a * (m->e - m->ef);
    const float p = c->kp * m->ef;
    if (m->on == 0u) {
        if (!(fabsf(m->ef) >= c->e_on)) {
            return 0.0f;
        }
        m->on = 1u;
        m->iq = fm_clampf(-p, -c->lean_max - p, c->lean_max - p); /* lean 0 */
    }
    /* the integral may hold at most what the limit leaves to it */
    const float iq = m->iq + (m->kidt * m->e);
    m->iq = fm_clampf(iq, -c->lean_max - p, c->lean_max - p);
    m->sat = (m->iq != iq) ? 1u : 0u;
    /* -(p + iq) is within the limit but for rounding: clamp that too */
    m->lean = fm_clampf(-(p + m->iq), -c->lean_max, c->lean_max);
    return m->lean;
}
