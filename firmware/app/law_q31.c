/* law_q31.c - the fixed-point control core behind the app's law interface.
 *
 * Every conversion between a Q format and a decimal bus unit is an exact
 * rational factor m / 2^s with an integer m (e.g. Q4.27 N m to 1e-8 N m is
 * 1e8 / 2^27 = 3.2e9 / 2^32), applied with a 64-bit product and rounding
 * half away from zero: no floating point, no implementation-defined shift. */
#include "law_q31.h"

#include "../core/iwip_err.h"
#include "../protocol/gen/iwip_scale.h"

/* The factors m of law_q31_rescale from the DBC's scales (iwip_scale.h: a
 * signal's LSB is 1 / inv with an integer inv), folded at compile time:
 *  - Q format (frac fractional bits) to the bus: m = inv 2^s / 2^frac, exact
 *    when inv 2^s is a multiple of 2^frac (every case below: s >= frac, or
 *    inv a power of two);
 *  - the bus to a Q format: m = 2^(frac + s) / inv, rounded to nearest. */
#define LAW_Q31_M_TO_BUS(inv, frac, s) ((uint32_t)(((uint64_t)(inv) << (s)) >> (frac)))
#define LAW_Q31_M_FROM_BUS(inv, frac, s)                                                           \
    ((uint32_t)(((((uint64_t)1u << (frac)) << (s)) + ((uint64_t)(inv) / 2u)) / (uint64_t)(inv)))
/* the telemetry's angles, rates and accelerations, to the bus with s = 32 */
#define ANG(inv) LAW_Q31_M_TO_BUS((inv), CTRL_Q31_Y_FRAC, 32u)
#define RATE(inv) LAW_Q31_M_TO_BUS((inv), CTRL_Q31_RATE_FRAC, 32u)
#define ACC(inv) LAW_Q31_M_TO_BUS((inv), CTRL_Q31_ACC_FRAC, 32u)

int32_t law_q31_rescale(int32_t x, uint32_t m, unsigned s)
{
    /* |x| <= 2^31 and m < 2^32: |x m| < 2^63 */
    const uint64_t ax = (x < 0) ? (uint64_t)(-(int64_t)x) : (uint64_t)x;
    const uint64_t r = (ax * (uint64_t)m + ((uint64_t)1 << (s - 1u))) >> s;
    if (x < 0) {
        return (r >= (uint64_t)1 << 31) ? INT32_MIN : -(int32_t)r;
    }
    return (r > (uint64_t)INT32_MAX) ? INT32_MAX : (int32_t)r;
}

int32_t law_q31_theta(int32_t raw)
{
    /* 2^28 * 1e-8 = 2.68435456 ~ 1441151881 / 2^29 (relative error 1.7e-10,
     * below half an LSB of Q28 for |theta| < 8 rad) */
    return law_q31_rescale(
        raw, LAW_Q31_M_FROM_BUS(IWIP_SIM_ENCODER_THETA1_INV_SCALE, CTRL_Q31_Y_FRAC, 29u), 29u);
}

static void q31_reset(void *self, int32_t theta)
{
    ctrl_q31_reset((ctrl_q31_t *)self, law_q31_theta(theta));
}

/* WheelSpeed raw (0.002 rad/s) to Q12.19 rad/s, saturated at +-4096 rad/s. */
static int32_t law_q31_wheel(int32_t raw)
{
    /* 2^19 * 0.002 = 1048.576 ~ 2199023256 / 2^21 (relative error 2e-10) */
    return law_q31_rescale(
        raw, LAW_Q31_M_FROM_BUS(IWIP_SIM_MOTOR_STATUS_WHEEL_SPEED_INV_SCALE, CTRL_Q31_W_FRAC, 21u),
        21u);
}

static void q31_step(void *self, const law_in_t *in, law_out_t *out)
{
    ctrl_q31_t *c = (ctrl_q31_t *)self;
    const int32_t c2 = ctrl_q31_step(c, law_q31_theta(in->theta), in->theta_fresh,
                                     law_q31_wheel(in->wheel_speed), in->wheel_fresh);
    /* Q27 N m -> 1e-8 N m: 1e8/2^27 = 3.2e9 / 2^32 */
    out->c2 = law_q31_rescale(
        c2, LAW_Q31_M_TO_BUS(IWIP_FW_MOTOR_CMD_TORQUE_CMD_INV_SCALE, CTRL_Q31_C2_FRAC, 32u), 32u);
    out->mode = c->cfg.act.mode;
    if (out->mode == (uint8_t)ACT_MODE_CURRENT) {
        /* Q19 A -> 1e-6 A: 1e6/2^19 = 15625 2^18 / 2^31, exact */
        out->cmd = law_q31_rescale(
            c->tlm.cmd,
            LAW_Q31_M_TO_BUS(IWIP_FW_MOTOR_CMD_CURRENT_CMD_INV_SCALE, ACT_Q31_I_FRAC, 31u), 31u);
    } else if (out->mode == (uint8_t)ACT_MODE_DUTY) {
        /* Q30 -> 1e-9: 1e9/2^30 = 4e9 / 2^32, exact */
        out->cmd = law_q31_rescale(
            c->tlm.cmd, LAW_Q31_M_TO_BUS(IWIP_FW_MOTOR_CMD_DUTY_CMD_INV_SCALE, ACT_Q31_D_FRAC, 32u),
            32u);
    } else {
        out->cmd = out->c2;
    }
}

static uint8_t q31_telemetry(const void *self, msg_tlm_t *o)
{
    const ctrl_q31_tlm_t *t = ctrl_q31_telemetry((const ctrl_q31_t *)self);
    /* Q28 rad -> 1e-8 rad: 1e8/2^28 = 1.6e9/2^32; Q24 rad/s -> 1e-7 rad/s:
     * 1e7/2^24 = 2.56e9/2^32; Q23 rad/s^2 -> 1e-6 rad/s^2: 1e6/2^23 = 5.12e8/2^32 */
    o->ref[0] = law_q31_rescale(t->ref[0], ANG(IWIP_FW_TLM_REF_TLM_REF_INV_SCALE), 32u);
    o->ref[1] = law_q31_rescale(t->ref[1], RATE(IWIP_FW_TLM_REF_TLM_REF_DOT_INV_SCALE), 32u);
    o->z[0] = law_q31_rescale(t->z[0], ANG(IWIP_FW_TLM_Z01_TLM_Z0_INV_SCALE), 32u);
    o->z[1] = law_q31_rescale(t->z[1], RATE(IWIP_FW_TLM_Z01_TLM_Z1_INV_SCALE), 32u);
    o->z2 = law_q31_rescale(t->z[2], ACC(IWIP_FW_TLM_Z2_U_TLM_Z2_INV_SCALE), 32u);
    o->u = law_q31_rescale(t->u, ACC(IWIP_FW_TLM_Z2_U_TLM_U_INV_SCALE), 32u);
    o->sigma[0] = law_q31_rescale(t->sigma[0], ANG(IWIP_FW_TLM_SIGMA_TLM_SIGMA_INV_SCALE), 32u);
    o->sigma[1] =
        law_q31_rescale(t->sigma[1], RATE(IWIP_FW_TLM_SIGMA_TLM_SIGMA_DOT_INV_SCALE), 32u);
    o->sigma2 =
        law_q31_rescale(t->sigma[2], ACC(IWIP_FW_TLM_SIGMA2_TLM_SIGMA_DDOT_INV_SCALE), 32u);
    o->zeta = law_q31_rescale(t->zeta_hat, ACC(IWIP_FW_TLM_SIGMA2_TLM_ZETA_HAT_INV_SCALE), 32u);
    /* Q30 -> Q15 (32768 per unit: m = 1, s = 15) */
    const int32_t p = law_q31_rescale(
        t->psi, LAW_Q31_M_TO_BUS(IWIP_FW_TLM_STATE_TLM_PSI_INV_SCALE, CTRL_Q31_PSI_FRAC, 15u), 15u);
    o->psi = (int16_t)(p > INT16_MAX ? INT16_MAX : (p < INT16_MIN ? INT16_MIN : p));
    o->lean = law_q31_rescale(t->lean, ANG(IWIP_FW_TLM_WHEEL_TLM_LEAN_INV_SCALE), 32u);
    /* Q19 -> 1e-4 rad/s: 1e4 2^18/2^37 */
    o->wheel_err = law_q31_rescale(
        t->wheel_err,
        LAW_Q31_M_TO_BUS(IWIP_FW_TLM_WHEEL_TLM_WHEEL_ERR_INV_SCALE, CTRL_Q31_W_FRAC, 37u), 37u);

    o->sat = t->sat;
    return t->running;
}

static const law_ops_t k_q31_ops = {q31_reset, q31_step, q31_telemetry};

int law_q31_init(law_t *law, ctrl_q31_t *storage, const ctrl_q31_cfg_t *cfg)
{
    const int rc = ctrl_q31_init(storage, cfg);
    if (rc != IWIP_OK) {
        return rc;
    }
    law->ops = &k_q31_ops;
    law->self = storage;
    return IWIP_OK;
}
