/* simframes.c - the plant side's frames (simframes.h). */
#include "simframes.h"

#include <math.h>
#include <string.h>

#include "../firmware/protocol/e2e.h"
#include "../firmware/protocol/gen/iwip.h"
#include "../firmware/protocol/gen/iwip_scale.h"

int64_t simframe_raw(double v, double scale, int64_t lo, int64_t hi)
{
    const double x = v / scale;
    if (!(x == x)) {
        return 0;
    }
    if (x >= (double)hi) {
        return hi;
    }
    if (x <= (double)lo) {
        return lo;
    }
    return (int64_t)llround(x);
}

double simframe_encoder(can_frame_t *f, double y, uint16_t sync, uint8_t *alive)
{
    const int32_t raw =
        (int32_t)simframe_raw(y, IWIP_SIM_ENCODER_THETA1_SCALE, INT32_MIN, INT32_MAX);
    struct iwip_sim_encoder_t m = {raw, sync, 1u, 0u, 0u};
    f->id = IWIP_SIM_ENCODER_FRAME_ID;
    f->dlc = (uint8_t)iwip_sim_encoder_pack(f->data, &m, 8u);
    e2e_protect(f->data, IWIP_SIM_ENCODER_FRAME_ID, alive);
    return (double)m.theta1 * IWIP_SIM_ENCODER_THETA1_SCALE;
}

void simframe_motor_status(can_frame_t *f, double wheel, double current, uint8_t bits,
                           uint8_t drive_mode, uint8_t *alive)
{
    struct iwip_sim_motor_status_t m;
    memset(&m, 0, sizeof m);
    m.wheel_speed = (int32_t)simframe_raw(wheel, IWIP_SIM_MOTOR_STATUS_WHEEL_SPEED_SCALE, -8388608,
                                          8388607);
    m.motor_current = (int16_t)simframe_raw(current, IWIP_SIM_MOTOR_STATUS_MOTOR_CURRENT_SCALE,
                                            INT16_MIN, INT16_MAX);
    m.motor_status_bits = bits;
    m.drive_mode = drive_mode;
    f->id = IWIP_SIM_MOTOR_STATUS_FRAME_ID;
    f->dlc = (uint8_t)iwip_sim_motor_status_pack(f->data, &m, 8u);
    e2e_protect(f->data, IWIP_SIM_MOTOR_STATUS_FRAME_ID, alive);
}

void simframe_sync(can_frame_t *f, uint16_t sync)
{
    struct iwip_sync_t m = {sync};
    f->id = IWIP_SYNC_FRAME_ID;
    f->dlc = (uint8_t)iwip_sync_pack(f->data, &m, 8u);
}

int simframe_tlm(fw_tlm_t *t, const can_frame_t *f)
{
    uint8_t buf[8];
    memcpy(buf, f->data, 8u);
    switch (f->id) {
    case IWIP_FW_TLM_REF_FRAME_ID: {
        struct iwip_fw_tlm_ref_t m;
        if (f->dlc != 8u || iwip_fw_tlm_ref_unpack(&m, buf, 8u) != 0) break;
        t->ref = m.tlm_ref * IWIP_FW_TLM_REF_TLM_REF_SCALE;
        t->ref_dot = m.tlm_ref_dot * IWIP_FW_TLM_REF_TLM_REF_DOT_SCALE;
        return SIMFRAME_TLM;
    }
    case IWIP_FW_TLM_Z01_FRAME_ID: {
        struct iwip_fw_tlm_z01_t m;
        if (f->dlc != 8u || iwip_fw_tlm_z01_unpack(&m, buf, 8u) != 0) break;
        t->z[0] = m.tlm_z0 * IWIP_FW_TLM_Z01_TLM_Z0_SCALE;
        t->z[1] = m.tlm_z1 * IWIP_FW_TLM_Z01_TLM_Z1_SCALE;
        return SIMFRAME_TLM;
    }
    case IWIP_FW_TLM_Z2_U_FRAME_ID: {
        struct iwip_fw_tlm_z2_u_t m;
        if (f->dlc != 8u || iwip_fw_tlm_z2_u_unpack(&m, buf, 8u) != 0) break;
        t->z[2] = m.tlm_z2 * IWIP_FW_TLM_Z2_U_TLM_Z2_SCALE;
        t->u = m.tlm_u * IWIP_FW_TLM_Z2_U_TLM_U_SCALE;
        return SIMFRAME_TLM;
    }
    case IWIP_FW_TLM_SIGMA_FRAME_ID: {
        struct iwip_fw_tlm_sigma_t m;
        if (f->dlc != 8u || iwip_fw_tlm_sigma_unpack(&m, buf, 8u) != 0) break;
        t->sigma[0] = m.tlm_sigma * IWIP_FW_TLM_SIGMA_TLM_SIGMA_SCALE;
        t->sigma[1] = m.tlm_sigma_dot * IWIP_FW_TLM_SIGMA_TLM_SIGMA_DOT_SCALE;
        return SIMFRAME_TLM;
    }
    case IWIP_FW_TLM_SIGMA2_FRAME_ID: {
        struct iwip_fw_tlm_sigma2_t m;
        if (f->dlc != 8u || iwip_fw_tlm_sigma2_unpack(&m, buf, 8u) != 0) break;
        t->sigma[2] = m.tlm_sigma_ddot * IWIP_FW_TLM_SIGMA2_TLM_SIGMA_DDOT_SCALE;
        t->zeta_hat = m.tlm_zeta_hat * IWIP_FW_TLM_SIGMA2_TLM_ZETA_HAT_SCALE;
        return SIMFRAME_TLM;
    }
    case IWIP_FW_TLM_STATE_FRAME_ID: {
        struct iwip_fw_tlm_state_t m;
        if (f->dlc != 8u || iwip_fw_tlm_state_unpack(&m, buf, 8u) != 0) break;
        t->psi = m.tlm_psi * IWIP_FW_TLM_STATE_TLM_PSI_SCALE; /* 2^-15: exact */
        t->state = m.tlm_fw_state;
        t->sat = m.tlm_sat;
        t->sync = m.tlm_sync;
        return SIMFRAME_TLM_STATE;
    }
    case IWIP_FW_TLM_WHEEL_FRAME_ID: {
        struct iwip_fw_tlm_wheel_t m;
        if (f->dlc != 8u || iwip_fw_tlm_wheel_unpack(&m, buf, 8u) != 0) break;
        t->lean = m.tlm_lean * IWIP_FW_TLM_WHEEL_TLM_LEAN_SCALE;
        t->wheel_err = m.tlm_wheel_err * IWIP_FW_TLM_WHEEL_TLM_WHEEL_ERR_SCALE;
        return SIMFRAME_TLM;
    }
    default:
        return SIMFRAME_NOT_TLM;
    }
    return SIMFRAME_TLM_BAD;
}

int simframe_cmd(fw_cmd_t *c, const can_frame_t *f)
{
    struct iwip_fw_motor_cmd_t m;
    if (f->dlc != IWIP_FW_MOTOR_CMD_LENGTH || iwip_fw_motor_cmd_unpack(&m, f->data, f->dlc) != 0) {
        return -1;
    }
    c->mode = m.cmd_mode;
    c->sync = m.cmd_sync;
    /* the three share their bytes (multiplexed by CmdMode): the mode's own
     * only, the others 0 */
    const double torque = (double)m.torque_cmd * IWIP_FW_MOTOR_CMD_TORQUE_CMD_SCALE;
    const double current = (double)m.current_cmd * IWIP_FW_MOTOR_CMD_CURRENT_CMD_SCALE;
    const double duty = (double)m.duty_cmd * IWIP_FW_MOTOR_CMD_DUTY_CMD_SCALE;
    c->torque = m.cmd_mode == 1u ? torque : 0.0;
    c->current = m.cmd_mode == 2u ? current : 0.0;
    c->duty = m.cmd_mode == 3u ? duty : 0.0;
    c->value = m.cmd_mode == 1u ? c->torque : m.cmd_mode == 2u ? c->current : c->duty;
    return 0;
}
