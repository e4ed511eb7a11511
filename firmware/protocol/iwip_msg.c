/* iwip_msg.c - firmware-side messages in the bus's raw units (no floating point). */
#include "iwip_msg.h"

#include <string.h>

#include "../core/iwip_err.h"
#include "e2e.h"

static void frame(can_frame_t *f, uint32_t id, int len)
{
    f->id = id;
    f->dlc = (uint8_t)((len > 0) ? len : 0);
}

void msg_cmd_pack(can_frame_t *f, uint8_t mode, int32_t value, uint16_t sync, uint8_t *alive)
{
    struct iwip_fw_motor_cmd_t m = {0};
    switch (mode) {
    case 1u: m.torque_cmd = value; break;
    case 2u: m.current_cmd = value; break;
    case 3u: m.duty_cmd = value; break;
    default: break; /* off: no value */
    }
    m.cmd_mode = mode;
    m.cmd_sync = (uint16_t)(sync & 0x0FFFu);
    frame(f, IWIP_FW_MOTOR_CMD_FRAME_ID, iwip_fw_motor_cmd_pack(f->data, &m, sizeof f->data));
    e2e_protect(f->data, IWIP_FW_MOTOR_CMD_FRAME_ID, alive);
}

void msg_tlm_pack(can_frame_t f[IWIP_TLM_FRAMES], const msg_tlm_t *t, uint8_t fw_state,
                  uint16_t sync, uint16_t faults)
{
    struct iwip_fw_tlm_ref_t a = {t->ref[0], t->ref[1]};
    struct iwip_fw_tlm_z01_t b = {t->z[0], t->z[1]};
    struct iwip_fw_tlm_z2_u_t c = {t->z2, t->u};
    struct iwip_fw_tlm_sigma_t d = {t->sigma[0], t->sigma[1]};
    struct iwip_fw_tlm_sigma2_t e = {t->sigma2, t->zeta};
    struct iwip_fw_tlm_state_t s = {t->psi, fw_state, sync, faults, t->sat};
    struct iwip_fw_tlm_wheel_t w = {t->lean, t->wheel_err};
    frame(&f[0], IWIP_FW_TLM_REF_FRAME_ID, iwip_fw_tlm_ref_pack(f[0].data, &a, 8u));
    frame(&f[1], IWIP_FW_TLM_Z01_FRAME_ID, iwip_fw_tlm_z01_pack(f[1].data, &b, 8u));
    frame(&f[2], IWIP_FW_TLM_Z2_U_FRAME_ID, iwip_fw_tlm_z2_u_pack(f[2].data, &c, 8u));
    frame(&f[3], IWIP_FW_TLM_SIGMA_FRAME_ID, iwip_fw_tlm_sigma_pack(f[3].data, &d, 8u));
    frame(&f[4], IWIP_FW_TLM_SIGMA2_FRAME_ID, iwip_fw_tlm_sigma2_pack(f[4].data, &e, 8u));
    frame(&f[5], IWIP_FW_TLM_WHEEL_FRAME_ID, iwip_fw_tlm_wheel_pack(f[5].data, &w, 8u));
    frame(&f[6], IWIP_FW_TLM_STATE_FRAME_ID, iwip_fw_tlm_state_pack(f[6].data, &s, 8u));
}

void msg_heartbeat_pack(can_frame_t *f, uint32_t id, uint8_t nmt_state)
{
    f->id = id;
    f->dlc = 1u;
    memset(f->data, 0, sizeof f->data);
    f->data[0] = nmt_state;
}

void msg_calib_info_pack(can_frame_t *f, uint8_t index, uint32_t cvn, int64_t value)
{
    struct iwip_fw_calib_info_t m;
    (void)memset(&m, 0, sizeof m);
    m.calib_index = index;
    switch (index) {
    case 0u: m.calib_cvn = cvn; break;
    case 1u: m.calib_mlg = value; break;
    case 2u: m.calib_inertia = value; break;
    case 3u: m.calib_wheel_inertia = value; break;
    default: m.calib_ref_amplitude = value; break;
    }
    frame(f, IWIP_FW_CALIB_INFO_FRAME_ID, iwip_fw_calib_info_pack(f->data, &m, sizeof f->data));
}

void msg_emcy_pack(can_frame_t *f, uint16_t code, uint8_t reg, uint16_t flags, uint16_t sync)
{
    struct iwip_fw_emcy_t m = {code, reg, flags, sync};
    frame(f, IWIP_FW_EMCY_FRAME_ID, iwip_fw_emcy_pack(f->data, &m, sizeof f->data));
}

int msg_encoder_unpack(const can_frame_t *f, int32_t *theta1, uint16_t *sync, uint8_t *status)
{
    struct iwip_sim_encoder_t m;
    if (f->dlc != IWIP_SIM_ENCODER_LENGTH || iwip_sim_encoder_unpack(&m, f->data, f->dlc) != 0) {
        return IWIP_EBADMSG;
    }
    *theta1 = m.theta1;
    *sync = m.enc_sync;
    *status = m.enc_status;
    return IWIP_OK;
}

int msg_motor_unpack(const can_frame_t *f, msg_motor_t *out)
{
    struct iwip_sim_motor_status_t m;
    if (f->dlc != IWIP_SIM_MOTOR_STATUS_LENGTH ||
        iwip_sim_motor_status_unpack(&m, f->data, f->dlc) != 0) {
        return IWIP_EBADMSG;
    }
    out->wheel_speed = m.wheel_speed;
    out->current = m.motor_current;
    out->bits = m.motor_status_bits;
    out->drive_mode = m.drive_mode;
    return IWIP_OK;
}

int msg_sync_unpack(const can_frame_t *f, uint16_t *counter)
{
    struct iwip_sync_t m;
    if (f->dlc != IWIP_SYNC_LENGTH || iwip_sync_unpack(&m, f->data, f->dlc) != 0) {
        return IWIP_EBADMSG;
    }
    *counter = m.sync_counter;
    return IWIP_OK;
}

int msg_fwctl_unpack(const can_frame_t *f, uint8_t *command, uint16_t *sync)
{
    struct iwip_tool_fw_control_t m;
    if (f->dlc != IWIP_TOOL_FW_CONTROL_LENGTH ||
        iwip_tool_fw_control_unpack(&m, f->data, f->dlc) != 0) {
        return IWIP_EBADMSG;
    }
    *command = m.fw_command;
    *sync = m.fw_ctl_sync;
    return IWIP_OK;
}

void msg_fwctl_pack(can_frame_t *f, uint8_t command, uint16_t sync, uint8_t *alive)
{
    struct iwip_tool_fw_control_t m = {0};
    m.fw_command = command;
    m.fw_ctl_sync = sync;
    frame(f, IWIP_TOOL_FW_CONTROL_FRAME_ID,
          iwip_tool_fw_control_pack(f->data, &m, sizeof f->data));
    e2e_protect(f->data, IWIP_TOOL_FW_CONTROL_FRAME_ID, alive);
}
