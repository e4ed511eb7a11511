/* pil_out_q31.c - PIL glue for the fixed-point core (law_q31): the vector's
 * float configuration is converted with ctrl_q31_cfg_from_f32 on each side
 * (host and target), then the record of a step is the command as sent and
 * the core's Q-format telemetry. */
#include "../../app/law_q31.h"
#include "../../core/ctrl_q31_cfg.h"
#include "pil_vec.h"

const uint32_t pil_law_arithmetic = 1u;
static ctrl_q31_t g_core;

int pil_law_init(law_t *law, const ctrl_f32_cfg_t *cfg)
{
    static ctrl_q31_cfg_t q;
    const int rc = ctrl_q31_cfg_from_f32(&q, cfg);
    return rc != 0 ? rc : law_q31_init(law, &g_core, &q);
}

void pil_law_out(const law_t *law, const law_out_t *out, uint32_t w[PIL_OUT_WORDS])
{
    const ctrl_q31_tlm_t *t = ctrl_q31_telemetry((const ctrl_q31_t *)law->self);
    /* the record's words in their order (PIL_OUT_WORDS of them, pil_vec.h) */
    w[0] = (uint32_t)out->cmd;
    w[1] = (uint32_t)out->c2;
    w[2] = (uint32_t)out->mode;
    w[3] = (uint32_t)t->c2;
    w[4] = (uint32_t)t->u;
    w[5] = (uint32_t)t->psi;
    for (unsigned k = 0; k < 3u; k++) {
        w[6u + k] = (uint32_t)t->sigma[k];
    }
    for (unsigned k = 0; k < 3u; k++) {
        w[9u + k] = (uint32_t)t->z[k];
    }
    w[12] = (uint32_t)t->zeta_hat;
    w[13] = (uint32_t)t->ref[0];
    w[14] = (uint32_t)t->cmd;
    w[15] = (uint32_t)t->w;
    w[16] = (uint32_t)t->wheel_err;
    w[17] = (uint32_t)t->lean;
    w[18] = (uint32_t)t->sat;
}
