/* law_sta_f32.c - the super-twisting yardstick behind the app's law interface:
 * the bus conversions of law_f32.c; the telemetry mapped onto the HOSM's frames
 * (z = the estimated angle and rate, sigma = the estimated e and e', sigma'' =
 * the sliding variable s, u = -C2 / I). */
#include "law_sta_f32.h"

#include <math.h>

#include "../core/iwip_err.h"
#include "law_f32.h"

static void sta_reset(void *self, int32_t theta)
{
    sta_f32_reset((sta_f32_t *)self, law_f32_theta_rad(theta));
}

static void sta_step(void *self, const law_in_t *in, law_out_t *out)
{
    sta_f32_t *c = (sta_f32_t *)self;
    float y;
    float w;
    law_f32_inputs(in, &y, &w);
    const float c2 = sta_f32_step(c, y, w);
    law_f32_out(out, c2, c->tlm.cmd, c->cfg.act.mode);
}

static uint8_t sta_telemetry(const void *self, msg_tlm_t *o)
{
    const sta_f32_t *c = (const sta_f32_t *)self;
    const sta_f32_tlm_t *t = sta_f32_telemetry(c);
    o->ref[0] = law_f32_q32(t->ref[0], (float)IWIP_FW_TLM_REF_TLM_REF_INV_SCALE);
    o->ref[1] = law_f32_q32(t->ref[1], (float)IWIP_FW_TLM_REF_TLM_REF_DOT_INV_SCALE);
    o->z[0] = law_f32_q32(t->z[0] + t->ref[0] + t->lean, (float)IWIP_FW_TLM_Z01_TLM_Z0_INV_SCALE);
    o->z[1] = law_f32_q32(t->z[1] + t->ref[1], (float)IWIP_FW_TLM_Z01_TLM_Z1_INV_SCALE);
    o->z2 = 0;
    o->u = law_f32_q32(-t->c2 / c->cfg.inertia, (float)IWIP_FW_TLM_Z2_U_TLM_U_INV_SCALE);
    o->sigma[0] = law_f32_q32(t->z[0], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_INV_SCALE);
    o->sigma[1] = law_f32_q32(t->z[1], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_DOT_INV_SCALE);
    o->sigma2 = law_f32_q32(t->s, (float)IWIP_FW_TLM_SIGMA2_TLM_SIGMA_DDOT_INV_SCALE);
    o->zeta = law_f32_q32(t->v, (float)IWIP_FW_TLM_SIGMA2_TLM_ZETA_HAT_INV_SCALE);
    o->psi = 0;
    o->lean = law_f32_q32(t->lean, (float)IWIP_FW_TLM_WHEEL_TLM_LEAN_INV_SCALE);
    o->wheel_err = law_f32_q32(t->wheel_err, (float)IWIP_FW_TLM_WHEEL_TLM_WHEEL_ERR_INV_SCALE);
    o->sat = t->sat;
    return t->running;
}

int law_sta_f32_init(law_t *law, sta_f32_t *storage, const sta_f32_cfg_t *cfg)
{
    static const law_ops_t k_sta_ops = {sta_reset, sta_step, sta_telemetry};
    const int rc = sta_f32_init(storage, cfg);
    if (rc != (int)IWIP_OK) {
        return rc;
    }
    law->ops = &k_sta_ops;
    law->self = storage;
    return IWIP_OK;
}
