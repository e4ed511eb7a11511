/* pil_out_f32.c - PIL glue for the float core (law_f32): the record of a step
 * is the command as sent and the IEEE bits of the core's telemetry. */
#include "../../app/law_f32.h"
#include "pil_vec.h"

const uint32_t pil_law_arithmetic = 0u;
static ctrl_f32_t g_core;

int pil_law_init(law_t *law, const ctrl_f32_cfg_t *cfg)
{
    return law_f32_init(law, &g_core, cfg);
}

void pil_law_out(const law_t *law, const law_out_t *out, uint32_t w[PIL_OUT_WORDS])
{
    const ctrl_f32_tlm_t *t = ctrl_f32_telemetry((const ctrl_f32_t *)law->self);
    /* the record's words in their order (PIL_OUT_WORDS of them, pil_vec.h) */
    w[0] = (uint32_t)out->cmd;
    w[1] = (uint32_t)out->c2;
    w[2] = (uint32_t)out->mode;
    w[3] = pil_fbits(t->c2);
    w[4] = pil_fbits(t->u);
    w[5] = pil_fbits(t->psi);
    for (unsigned k = 0; k < 3u; k++) {
        w[6u + k] = pil_fbits(t->sigma[k]);
    }
    for (unsigned k = 0; k < 3u; k++) {
        w[9u + k] = pil_fbits(t->z[k]);
    }
    w[12] = pil_fbits(t->zeta_hat);
    w[13] = pil_fbits(t->ref[0]);
    w[14] = pil_fbits(t->cmd);
    w[15] = pil_fbits(t->w);
    w[16] = pil_fbits(t->wheel_err);
    w[17] = pil_fbits(t->lean);
    w[18] = (uint32_t)t->sat;
}
