/* law_f32.c - the float control core behind the app's law interface. */
#include "law_f32.h"

#include <math.h>

#include "../core/iwip_err.h"

/* raw = phys * INV_SCALE: the bus signals' decimal LSBs, from the DBC */
#define K_TORQUE ((float)IWIP_FW_MOTOR_CMD_TORQUE_CMD_INV_SCALE)   /* 1e8 per N m */
#define K_CURRENT ((float)IWIP_FW_MOTOR_CMD_CURRENT_CMD_INV_SCALE) /* 1e6 per A */
#define K_DUTY ((float)IWIP_FW_MOTOR_CMD_DUTY_CMD_INV_SCALE)       /* 1e9 */

/* nearest integer, halves away from zero, for |x| < 2^31 (a truncating
 * float->int conversion: one instruction on an M4F; lrintf is a libm call).
 * From 2^23 on every float is an integer and is converted exactly. */
static int32_t round_away(float x)
{
    if ((x >= 8388608.0f) || (x <= -8388608.0f)) {
        return (int32_t)x;
    }
    /* cppcheck-suppress misra-c2012-12.1 ; D13: FP, parenthesised (DEVIATIONS.md) */
    return (int32_t)((x < 0.0f) ? (x - 0.5f) : (x + 0.5f));
}

int32_t law_f32_q32(float v, float inv_scale)
{
    const float x = v * inv_scale;
    if (!(x == x)) {
        return 0; /* NaN */
    }
    if (x >= 2147483520.0f) { /* largest float below 2^31 */
        return INT32_MAX;
    }
    if (x <= -2147483648.0f) {
        return INT32_MIN;
    }
    return round_away(x);
}

int16_t law_f32_q16(float v, float inv_scale)
{
    const float x = v * inv_scale;
    if (!(x == x)) {
        return 0;
    }
    if (x >= 32767.0f) {
        return INT16_MAX;
    }
    if (x <= -32768.0f) {
        return INT16_MIN;
    }
    return (int16_t)round_away(x);
}

static void f32_reset(void *self, int32_t theta)
{
    ctrl_f32_reset((ctrl_f32_t *)self, law_f32_theta_rad(theta));
}

static void f32_step(void *self, const law_in_t *in, law_out_t *out)
{
    ctrl_f32_t *c = (ctrl_f32_t *)self;
    /* a missing sample (fresh 0): pure prediction (the angle), the last value
     * (the wheel speed) */
    const float x = ctrl_f32_step(c, law_f32_theta_rad(in->theta), (int)in->theta_fresh,
                                  law_f32_wheel_rad_s(in->wheel_speed), (int)in->wheel_fresh) *
                    K_TORQUE;
    /* the common case in one compare: |C2| < 0.084 N m, rounded as law_f32_q32 */
    if (fabsf(x) < 8388608.0f) {
        /* cppcheck-suppress misra-c2012-12.1 ; D13: FP, parenthesised (DEVIATIONS.md) */
        out->c2 = (int32_t)((x < 0.0f) ? (x - 0.5f) : (x + 0.5f));
    } else if (!(x == x)) {
        /* a diverged core (NaN state): INT32_MIN, which the app takes as a law
         * fault (app.c), never the silent 0 that law_f32_q32 makes of a NaN;
         * an infinity saturates to an extreme, a law fault too */
        out->c2 = INT32_MIN;
    } else {
        out->c2 = law_f32_q32(x, 1.0f);
    }
    out->mode = c->cfg.act.mode;
    const float cmd = c->tlm.cmd;
    if (out->mode == (uint8_t)ACT_MODE_CURRENT) {
        out->cmd = law_f32_q32(cmd, K_CURRENT);
    } else if (out->mode == (uint8_t)ACT_MODE_DUTY) {
        out->cmd = law_f32_q32(cmd, K_DUTY);
    } else {
        out->cmd = out->c2;
    }
}

void law_f32_out(law_out_t *out, float c2, float cmd, uint8_t mode)
{
    out->c2 = (isfinite(c2) != 0) ? law_f32_q32(c2, K_TORQUE) : INT32_MIN;
    out->mode = mode;
    if (mode == (uint8_t)ACT_MODE_CURRENT) {
        out->cmd = law_f32_q32(cmd, K_CURRENT);
    } else if (mode == (uint8_t)ACT_MODE_DUTY) {
        out->cmd = law_f32_q32(cmd, K_DUTY);
    } else {
        out->cmd = out->c2;
    }
}

static uint8_t f32_telemetry(const void *self, msg_tlm_t *o)
{
    const ctrl_f32_tlm_t *t = ctrl_f32_telemetry((const ctrl_f32_t *)self);
    o->ref[0] = law_f32_q32(t->ref[0], (float)IWIP_FW_TLM_REF_TLM_REF_INV_SCALE);
    o->ref[1] = law_f32_q32(t->ref[1], (float)IWIP_FW_TLM_REF_TLM_REF_DOT_INV_SCALE);
    o->z[0] = law_f32_q32(t->z[0], (float)IWIP_FW_TLM_Z01_TLM_Z0_INV_SCALE);
    o->z[1] = law_f32_q32(t->z[1], (float)IWIP_FW_TLM_Z01_TLM_Z1_INV_SCALE);
    o->z2 = law_f32_q32(t->z[2], (float)IWIP_FW_TLM_Z2_U_TLM_Z2_INV_SCALE);
    o->u = law_f32_q32(t->u, (float)IWIP_FW_TLM_Z2_U_TLM_U_INV_SCALE);
    o->sigma[0] = law_f32_q32(t->sigma[0], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_INV_SCALE);
    o->sigma[1] = law_f32_q32(t->sigma[1], (float)IWIP_FW_TLM_SIGMA_TLM_SIGMA_DOT_INV_SCALE);
    o->sigma2 = law_f32_q32(t->sigma[2], (float)IWIP_FW_TLM_SIGMA2_TLM_SIGMA_DDOT_INV_SCALE);
    o->zeta = law_f32_q32(t->zeta_hat, (float)IWIP_FW_TLM_SIGMA2_TLM_ZETA_HAT_INV_SCALE);
    o->psi = law_f32_q16(t->psi, (float)IWIP_FW_TLM_STATE_TLM_PSI_INV_SCALE);
    o->lean = law_f32_q32(t->lean, (float)IWIP_FW_TLM_WHEEL_TLM_LEAN_INV_SCALE);
    o->wheel_err = law_f32_q32(t->wheel_err, (float)IWIP_FW_TLM_WHEEL_TLM_WHEEL_ERR_INV_SCALE);
    o->sat = t->sat;
    return t->running;
}

static const law_ops_t k_f32_ops = {f32_reset, f32_step, f32_telemetry};

int law_f32_init(law_t *law, ctrl_f32_t *storage, const ctrl_f32_cfg_t *cfg)
{
    const int rc = ctrl_f32_init(storage, cfg);
    if (rc != IWIP_OK) {
        return rc;
    }
    law->ops = &k_f32_ops;
    law->self = storage;
    return IWIP_OK;
}
