/* law_lqg_f32.c - the LQG yardstick behind the app's law interface: the same
 * bus conversions as law_f32.c (law_f32_q32), the telemetry mapped onto the
 * HOSM's frames (z = the estimated angle and rate, zeta = the estimated
 * disturbance, sigma = the estimated tracking error, u = -C2 / I). */
#include "law_lqg_f32.h"

#include <math.h>

#include "../core/iwip_err.h"
#include "law_f32.h"

static void lqg_reset(void *self, int32_t theta)
{
    lqg_f32_reset((lqg_f32_t *)self, law_f32_theta_rad(theta));
}

static void lqg_step(void *self, const law_in_t *in, law_out_t *out)
{
    lqg_f32_t *c = (lqg_f32_t *)self;
    float y;
    float w;
    law_f32_inputs(in, &y, &w);
    const float c2 = lqg_f32_step(c, y, w);
    law_f32_out(out, c2, c->tlm.cmd, c->cfg.act.mode);
}

static uint8_t lqg_telemetry(const void *self, msg_tlm_t *o)
{
    const lqg_f32_t *c = (const lqg_f32_t *)self;
    const lqg_f32_tlm_t *t = lqg_f32_telemetry(c);
    o->ref[0] = law_f32_q32(t->ref[0], (float)IWIP_FW_TLM_REF_TLM_REF_INV_SCALE);
    o->ref[1] = law_f32_q32(t->ref[1], (float)IWIP_FW_TLM_REF_TLM_REF_DOT_INV_SCALE);
    o->z[0] = law_f32_q32(t->x[0] + t->ref[0], (float)IWIP_FW_TLM_Z01_TLM_Z0_INV_SCALE);
    o->z[1] = law_f32_q32(t->x[1] + t->ref[1], (float)IWIP_FW_TLM_Z01_TLM_Z1_INV_SCALE);
    o->z2 = 0;
    o->u = law_f32_q32(-t->c2 / c->cfg.inertia, (float)IWIP_FW_TLM_Z2_U_TLM_U_INV_SCALE);
    o->sigma[0] = law_f32_q32(t->x[0], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_INV_SCALE);
    o->sigma[1] = law_f32_q32(t->x[1], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_DOT_INV_SCALE);
    o->sigma2 = 0;
    o->zeta = law_f32_q32(t->x[3], (float)IWIP_FW_TLM_SIGMA2_TLM_ZETA_HAT_INV_SCALE);
    o->psi = 0;
    o->lean = 0;
    o->wheel_err = law_f32_q32(t->x[2], (float)IWIP_FW_TLM_WHEEL_TLM_WHEEL_ERR_INV_SCALE);
    o->sat = t->sat;
    return t->running;
}

int law_lqg_f32_init(law_t *law, lqg_f32_t *storage, const lqg_f32_cfg_t *cfg)
{
    static const law_ops_t k_lqg_ops = {lqg_reset, lqg_step, lqg_telemetry};
    const int rc = lqg_f32_init(storage, cfg);
    if (rc != (int)IWIP_OK) {
        return rc;
    }
    law->ops = &k_lqg_ops;
    law->self = storage;
    return IWIP_OK;
}
