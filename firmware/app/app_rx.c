/* app_rx.c - the receive checks (app.h "Receive path"): every frame through
 * app_rx, in the ISR or the port's loop; latches the samples app_step uses. */
#include <stddef.h>

#include "app_priv.h"
#include "../core/iwip_err.h"
#include "../protocol/iwip_msg.h"

/* Every id of the DBC that app_rx does not handle itself, to tell "not for
 * me" from "unknown". */
static int known_id(uint32_t id)
{
    switch (id) {
    case IWIP_FW_EMCY_FRAME_ID:
    case IWIP_TOOL_DISTURBANCE_FRAME_ID: case IWIP_TOOL_SIM_CONTROL_FRAME_ID:
    case IWIP_FW_TLM_REF_FRAME_ID:
    case IWIP_FW_TLM_Z01_FRAME_ID: case IWIP_FW_TLM_Z2_U_FRAME_ID:
    case IWIP_FW_TLM_SIGMA_FRAME_ID: case IWIP_FW_TLM_SIGMA2_FRAME_ID:
    case IWIP_FW_TLM_STATE_FRAME_ID: case IWIP_SIM_TRUTH_FRAME_ID: case IWIP_SIM_TRUTH2_FRAME_ID:
    case IWIP_SIM_HEARTBEAT_FRAME_ID:
    case IWIP_FW_CALIB_INFO_FRAME_ID: case IWIP_SIM_PLANT_INFO_FRAME_ID:
    case IWIP_FW_TLM_WHEEL_FRAME_ID: case IWIP_SIM_TRUTH3_FRAME_ID:
        return 1;
    default:
        return 0;
    }
}

unsigned app_rx_ids(const uint32_t **ids)
{
    /* what the firmware consumes, and its own ids (another sender of them is a
     * second firmware: ID_CLASH) */
    static const uint32_t k_rx_ids[] = {IWIP_SYNC_FRAME_ID, IWIP_SIM_ENCODER_FRAME_ID,
                                        IWIP_SIM_MOTOR_STATUS_FRAME_ID, IWIP_TOOL_FW_CONTROL_FRAME_ID,
                                        IWIP_FW_MOTOR_CMD_FRAME_ID, IWIP_FW_HEARTBEAT_FRAME_ID};
    *ids = k_rx_ids;
    return (unsigned)((sizeof k_rx_ids) / (sizeof k_rx_ids[0]));
}

static int e2e_verdict(app_t *a, e2e_rx_t *rx, const uint8_t frame[8], uint16_t id)
{
    const enum e2e_status s = e2e_check(rx, frame, id);
    switch (s) {
    case E2E_OK:
    case E2E_INITIAL:
        return 1;
    case E2E_OK_SOME_LOST:
        a->n.lost++;
        return 1;
    case E2E_REPEATED:
        a->n.repeated++;
        return 0;
    case E2E_WRONG_SEQ:
        a->n.wrong_seq++;
        /* reject this frame and make its counter the reference: a frame that
         * follows it is accepted again (a counter that jumped once costs one
         * more frame), a sender with counters out of order keeps failing */
        e2e_rx_resync(rx, frame);
        return 0;
    case E2E_WRONG_CRC:
    default:
        a->n.bad_crc++;
        return 0;
    }
}

/* Content checks of an E2E-valid sample; returns 1 if plausible. */
static int encoder_plausible(app_t *a, int32_t th, uint8_t status)
{
    if ((status & 1u) == 0u) {
        a->n.enc_invalid++;
        return 0;
    }
    if ((a->cfg.enc_theta_max > 0u) && (app_uabs32(th) > a->cfg.enc_theta_max)) {
        a->n.enc_range++;
        return 0;
    }
    if ((a->cfg.enc_jump_max > 0u) && a->have_ref) {
        /* periods from the step that used the reference to the step that will use
         * this sample (the next one, n.steps + 1); every frame before that step
         * is held to the same bound */
        const uint32_t next = a->n.steps + 1u;
        const uint32_t d = (next > a->ref_step) ? (next - a->ref_step) : 1u;
        const uint64_t bound = (uint64_t)a->cfg.enc_jump_max * d;
        const int64_t diff = (int64_t)th - (int64_t)a->ref_theta;
        const uint64_t adiff = (uint64_t)((diff < 0) ? -diff : diff);
        if (adiff > bound) {
            a->n.enc_jump++;
            return 0;
        }
    }
    return 1;
}

/* SYNC */
static enum app_rx_kind rx_sync(app_t *a, const can_frame_t *f)
{
    uint16_t c;
    if (msg_sync_unpack(f, &c) != (int)IWIP_OK) {
        a->n.bad_dlc++;
        return APP_RX_BAD;
    }
    a->n.sync++;
    /* 1..APP_SYNC_MAX_GAP ahead of the last accepted one, else not a step;
     * but a refused SYNC followed by its successor is a new sequence (a
     * restarted SYNC producer, a gap after a stall): it is adopted, so
     * the loop can be reset again, the refusal still a SCHEDULE fault */
    const uint16_t d = (uint16_t)(c - a->sync_rx);
    if ((a->have_sync != 0u) && ((d == 0u) || (d > APP_SYNC_MAX_GAP))) {
        a->n.sync_bad++;
        a->sync_refused = 1u;
        const uint8_t follows = ((a->sync_cand_ok != 0u) &&
                                 ((uint16_t)(c - a->sync_cand) == 1u)) ? 1u : 0u;
        a->sync_cand = c;
        a->sync_cand_ok = 1u;
        if (follows == 0u) {
            return APP_RX_BAD;
        }
    }
    a->sync = c;
    a->sync_rx = c;
    a->have_sync = 1u;
    a->sync_fresh = 1u;
    return APP_RX_SYNC;
}

/* SIM_Encoder */
static enum app_rx_kind rx_encoder(app_t *a, const can_frame_t *f)
{
    int32_t th;
    uint16_t s;
    uint8_t st;
    if (msg_encoder_unpack(f, &th, &s, &st) != (int)IWIP_OK) {
        a->n.bad_dlc++;
        return APP_RX_BAD;
    }
    if (!e2e_verdict(a, &a->enc_e2e, f->data, IWIP_SIM_ENCODER_FRAME_ID)) {
        return APP_RX_BAD;
    }
    a->n.encoder++;
    if (!encoder_plausible(a, th, st)) {
        a->enc_bad_content = 1u;
        return APP_RX_ENCODER;
    }
    /* latched for the next step; the jump reference moves only when a step
     * uses a sample (app_step), so several frames in one period are each
     * held to one period's bound and a sample refused for its EncSync does
     * not move it */
    a->enc_theta = th;
    a->enc_sync = s;
    a->enc_fresh = 1u;
    return APP_RX_ENCODER;
}

/* SIM_MotorStatus */
static enum app_rx_kind rx_motor(app_t *a, const can_frame_t *f)
{
    msg_motor_t m;
    if (msg_motor_unpack(f, &m) != (int)IWIP_OK) {
        a->n.bad_dlc++;
        return APP_RX_BAD;
    }
    if (!e2e_verdict(a, &a->mot_e2e, f->data, IWIP_SIM_MOTOR_STATUS_FRAME_ID)) {
        return APP_RX_BAD;
    }
    a->wheel_speed = m.wheel_speed;
    a->current = m.current;
    a->motor_bits = m.bits;
    a->drive_mode = m.drive_mode;
    a->have_motor = 1u;
    if (m.drive_mode != a->cfg.cmd_mode) {
        a->n.mode_mismatch++;
    }
    a->mot_fresh = 1u;
    a->n.motor++;
    return APP_RX_MOTOR;
}

/* TOOL_FwControl */
static enum app_rx_kind rx_fw_control(app_t *a, const can_frame_t *f)
{
    uint8_t cmd;
    uint16_t fs;
    if (msg_fwctl_unpack(f, &cmd, &fs) != (int)IWIP_OK) {
        a->n.bad_dlc++;
        return APP_RX_BAD;
    }
    /* fresh: the sender's SYNC at most APP_FWCTL_MAX_AGE behind, or one
     * ahead (a SYNC it saw before this step took it) */
    const uint16_t age = (uint16_t)(a->sync - fs);
    if ((e2e_check(&a->ctl_e2e, f->data, IWIP_TOOL_FW_CONTROL_FRAME_ID) >= E2E_REPEATED) ||
        ((age > APP_FWCTL_MAX_AGE) && (age != 0xFFFFu))) {
        a->n.fwctl_refused++;
        return APP_RX_BAD;
    }
    if (cmd == 1u) {
        a->reset_request = 1u;
    }
    a->n.control++;
    return APP_RX_CONTROL;
}

/* FW_MotorCmd or FW_Heartbeat from another node */
static enum app_rx_kind rx_own_id(app_t *a, const can_frame_t *f)
{
    /* the firmware does not receive its own frames: a well-formed one (its
     * DLC; a command's E2E CRC) is another firmware; a malformed one is
     * counted as such */
    const uint8_t is_cmd = (f->id == IWIP_FW_MOTOR_CMD_FRAME_ID) ? 1u : 0u;
    if (f->dlc != ((is_cmd != 0u) ? IWIP_FW_MOTOR_CMD_LENGTH : 1u)) {
        a->n.bad_dlc++;
        return APP_RX_BAD;
    }
    if ((is_cmd != 0u) && (e2e_crc_ok(f->data, IWIP_FW_MOTOR_CMD_FRAME_ID) == 0)) {
        a->n.bad_crc++;
        return APP_RX_BAD;
    }
    a->n.id_clash++;
    a->clash = 1u;
    return APP_RX_OTHER;
}

enum app_rx_kind app_rx(app_t *a, const can_frame_t *f)
{
    if (a->rx_period < UINT32_MAX) {
        a->rx_period++;
    }
    enum app_rx_kind k;
    switch (f->id) {
    case IWIP_SYNC_FRAME_ID:
        k = rx_sync(a, f);
        break;
    case IWIP_SIM_ENCODER_FRAME_ID:
        k = rx_encoder(a, f);
        break;
    case IWIP_SIM_MOTOR_STATUS_FRAME_ID:
        k = rx_motor(a, f);
        break;
    case IWIP_TOOL_FW_CONTROL_FRAME_ID:
        k = rx_fw_control(a, f);
        break;
    case IWIP_FW_MOTOR_CMD_FRAME_ID:
    case IWIP_FW_HEARTBEAT_FRAME_ID:
        k = rx_own_id(a, f);
        break;
    default:
        if (known_id(f->id) != 0) {
            a->n.other++;
            k = APP_RX_OTHER;
        } else {
            a->n.unknown++;
            k = APP_RX_UNKNOWN;
        }
        break;
    }
    return k;
}

unsigned app_poll(app_t *a)
{
    can_frame_t f;
    unsigned syncs = 0u;
    while (can_port_recv(&a->port, &f) == (int)IWIP_OK) {
        if (app_rx(a, &f) == APP_RX_SYNC) {
            syncs++;
        }
    }
    return syncs;
}
