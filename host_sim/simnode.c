/* simnode.c - plant simulator CAN node. */
#include "simnode.h"

#include <math.h>
#include <string.h>

#include "../firmware/protocol/gen/iwip.h"

/* double -> raw, rounded and saturated (NaN -> 0) */
static int64_t qd(double v, double scale, int64_t lo, int64_t hi)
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
#define Q32(v, s) ((int32_t)qd((v), (s), INT32_MIN, INT32_MAX))

void simnode_init(simnode_t *s, const scenario_t *sc, trace_t *tr)
{
    memset(s, 0, sizeof(*s));
    s->sc = sc;
    s->tr = tr;
    scenario_plant_truth(sc, &s->truth);
    s->x.th1 = sc->th1_0;
    s->x.th1d = sc->th1d_0;
    s->x.th2d = sc->th2d_0;
    rng_seed(&s->rng, sc->seed);
    s->watchdog_steps = 4u; /* 20 ms at 5 ms: the drive's command timeout */
    s->drive_bits = SIM_BIT_ENABLED;
    s->torque_limit = INFINITY;
    s->speed_limit = INFINITY;
    s->n.watchdog_first = -1;
    e2e_rx_init(&s->cmd_e2e, 14u);
    metrics_init(&s->m, sc->ref_amplitude);
}

uint32_t simnode_steps(const simnode_t *s)
{
    return (uint32_t)llround(s->sc->duration / s->sc->te);
}

unsigned simnode_publish(simnode_t *s, can_frame_t out[SIMNODE_MAX_OUT])
{
    unsigned n = 0;
    const uint16_t sync = (uint16_t)(s->k & 0xFFFFu);
    const double noise = s->sc->noise_std > 0.0 ? s->sc->noise_std * rng_normal(&s->rng) : 0.0;
    double y = s->x.th1 + s->truth.theta1_bias + noise;
    uint8_t enc_valid = 1u;
    switch (s->sensor_fault) {
    case SF_OFFSET: y += s->sensor_value; break;
    case SF_STUCK: y = s->stuck_value; break;
    case SF_DROPOUT: enc_valid = 0u; break;
    default: s->stuck_value = y; break;
    }
    {
        struct iwip_sim_encoder_t m = {Q32(y, 1e-8), sync, 1u, 0u, 0u};
        s->y = (double)m.theta1 * 1e-8;
        if (enc_valid) {
            can_frame_t *f = &out[n++];
            f->id = IWIP_SIM_ENCODER_FRAME_ID;
            f->dlc = (uint8_t)iwip_sim_encoder_pack(f->data, &m, 8u);
            e2e_protect(f->data, IWIP_SIM_ENCODER_FRAME_ID, &s->enc_alive);
        }
    }
    {
        struct iwip_sim_motor_status_t m = {(int32_t)qd(s->x.th2d, 0.002, -8388608, 8388607),
                                            (int16_t)qd(s->c2, 1e-5, INT16_MIN, INT16_MAX),
                                            s->drive_bits, 0u, 0u};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_MOTOR_STATUS_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_motor_status_pack(f->data, &m, 8u);
        e2e_protect(f->data, IWIP_SIM_MOTOR_STATUS_FRAME_ID, &s->mot_alive);
    }
    {
        struct iwip_sim_truth_t m = {Q32(s->x.th1, 1e-8), Q32(s->x.th1d, 1e-7)};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_TRUTH_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_truth_pack(f->data, &m, 8u);
    }
    {
        /* C1 of the period that just ended: this step's own set-point may still
         * be on its way (a synchronised injector answers SYNC k) */
        struct iwip_sim_truth2_t m = {Q32(s->x.th2d, 1e-4), Q32(s->c1_last, 1e-8)};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_TRUTH2_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_truth2_pack(f->data, &m, 8u);
    }
    if (s->k % 20u == 0u) {
        can_frame_t *f = &out[n++];
        memset(f, 0, sizeof(*f));
        f->id = IWIP_SIM_HEARTBEAT_FRAME_ID;
        f->dlc = 1u;
        f->data[0] = (s->k == 0u) ? 0u : 5u; /* boot-up, then operational */
        /* the run's true parameters, one entry per heartbeat, in turn */
        struct iwip_sim_plant_info_t m;
        memset(&m, 0, sizeof m);
        m.plant_index = (uint8_t)((s->k / 20u) % SIMNODE_PLANT_INFO_ENTRIES);
        switch (m.plant_index) {
        case 0u: m.plant_mlg = calib_info_raw(s->truth.p.mlg); break;
        case 1u: m.plant_inertia = calib_info_raw(s->truth.p.inertia); break;
        case 2u: m.plant_wheel_inertia = calib_info_raw(s->truth.p.wheel_inertia); break;
        default: m.plant_theta1_bias = calib_info_raw(s->truth.theta1_bias); break;
        }
        f = &out[n++];
        f->id = IWIP_SIM_PLANT_INFO_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_plant_info_pack(f->data, &m, 8u);
    }
    {
        struct iwip_sync_t m = {sync};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SYNC_FRAME_ID;
        f->dlc = (uint8_t)iwip_sync_pack(f->data, &m, 8u);
    }
    s->got_cmd = 0u;
    s->got_state = 0u;
    s->got_dist = 0u;
    return n;
}

static void rx_cmd(simnode_t *s, const can_frame_t *f)
{
    struct iwip_fw_motor_cmd_t m;
    if (f->dlc != IWIP_FW_MOTOR_CMD_LENGTH || iwip_fw_motor_cmd_unpack(&m, f->data, f->dlc) != 0) {
        s->n.bad_dlc++;
        s->n.cmd_bad_dlc++;
        s->cmd_rejected = 1u;
        return;
    }
    switch (e2e_check(&s->cmd_e2e, f->data, IWIP_FW_MOTOR_CMD_FRAME_ID)) {
    case E2E_WRONG_CRC: s->n.bad_crc++; s->cmd_rejected = 1u; return;
    case E2E_REPEATED: s->n.repeated++; s->cmd_rejected = 1u; return;
    case E2E_WRONG_SEQ: s->n.wrong_seq++; s->cmd_rejected = 1u; return;
    case E2E_OK_SOME_LOST: s->n.lost++; break;
    default: break;
    }
    if (m.cmd_sync != (s->k & 0x0FFFu)) {
        s->n.stale_cmd++; /* answers another step; still the drive's latest command */
    } else {
        s->got_cmd = 1u;
    }
    s->c2 = (m.cmd_mode == 1u) ? (double)m.torque_cmd * 1e-8 : 0.0;
    s->cmd_age = 0u;
    s->n.cmd++;
}

void simnode_rx(simnode_t *s, const can_frame_t *f)
{
    uint8_t buf[8];
    memcpy(buf, f->data, 8u);
    switch (f->id) {
    case IWIP_FW_MOTOR_CMD_FRAME_ID:
        rx_cmd(s, f);
        return;
    case IWIP_FW_TLM_REF_FRAME_ID: {
        struct iwip_fw_tlm_ref_t m;
        if (f->dlc != 8u || iwip_fw_tlm_ref_unpack(&m, buf, 8u) != 0) break;
        s->ref = m.tlm_ref * 1e-8;
        s->ref_dot = m.tlm_ref_dot * 1e-7;
        s->n.tlm++;
        return;
    }
    case IWIP_FW_TLM_Z01_FRAME_ID: {
        struct iwip_fw_tlm_z01_t m;
        if (f->dlc != 8u || iwip_fw_tlm_z01_unpack(&m, buf, 8u) != 0) break;
        s->z[0] = m.tlm_z0 * 1e-8;
        s->z[1] = m.tlm_z1 * 1e-7;
        s->n.tlm++;
        return;
    }
    case IWIP_FW_TLM_Z2_U_FRAME_ID: {
        struct iwip_fw_tlm_z2_u_t m;
        if (f->dlc != 8u || iwip_fw_tlm_z2_u_unpack(&m, buf, 8u) != 0) break;
        s->z[2] = m.tlm_z2 * 1e-6;
        s->u = m.tlm_u * 1e-6;
        s->n.tlm++;
        return;
    }
    case IWIP_FW_TLM_SIGMA_FRAME_ID: {
        struct iwip_fw_tlm_sigma_t m;
        if (f->dlc != 8u || iwip_fw_tlm_sigma_unpack(&m, buf, 8u) != 0) break;
        s->sigma[0] = m.tlm_sigma * 1e-8;
        s->sigma[1] = m.tlm_sigma_dot * 1e-7;
        s->n.tlm++;
        return;
    }
    case IWIP_FW_TLM_SIGMA2_FRAME_ID: {
        struct iwip_fw_tlm_sigma2_t m;
        if (f->dlc != 8u || iwip_fw_tlm_sigma2_unpack(&m, buf, 8u) != 0) break;
        s->sigma[2] = m.tlm_sigma_ddot * 1e-6;
        s->zeta_hat = m.tlm_zeta_hat * 1e-6;
        s->n.tlm++;
        return;
    }
    case IWIP_FW_TLM_STATE_FRAME_ID: {
        struct iwip_fw_tlm_state_t m;
        if (f->dlc != 8u || iwip_fw_tlm_state_unpack(&m, buf, 8u) != 0) break;
        s->psi = m.tlm_psi / 32768.0;
        s->fw_state = m.tlm_fw_state;
        if (m.tlm_sync == (uint16_t)(s->k & 0xFFFFu)) {
            s->got_state = 1u;
        }
        s->n.tlm++;
        return;
    }
    case IWIP_TOOL_DISTURBANCE_FRAME_ID: {
        struct iwip_tool_disturbance_t m;
        if (f->dlc != 8u || iwip_tool_disturbance_unpack(&m, buf, 8u) != 0) break;
        const double c1 = (m.dist_mode == 1u) ? 0.0 : m.dist_c1 * 1e-8;
        if (m.dist_apply_at == 0xFFFFu) {
            s->c1_bus = c1;
        } else {
            if (m.dist_apply_at == (uint16_t)(s->k & 0xFFFFu)) {
                s->got_dist = 1u;
            }
            s->c1_pending = c1;
            s->c1_apply_at = m.dist_apply_at;
            s->c1_has_pending = 1u;
        }
        s->n.disturbance++;
        return;
    }
    case IWIP_TOOL_SIM_CONTROL_FRAME_ID: {
        struct iwip_tool_sim_control_t m;
        if (f->dlc != 8u || iwip_tool_sim_control_unpack(&m, buf, 8u) != 0) break;
        if (m.sim_command == 2u) {
            s->stop_requested = 1u;
        }
        if (m.sensor_fault <= SF_DROPOUT) {
            s->sensor_fault = m.sensor_fault;
            s->sensor_value = m.sensor_fault_value * 1e-8;
        }
        s->n.control++;
        return;
    }
    case IWIP_FW_CALIB_INFO_FRAME_ID: {
        struct iwip_fw_calib_info_t m;
        if (f->dlc != 8u || iwip_fw_calib_info_unpack(&m, buf, 8u) != 0) break;
        if (m.calib_index == 0u) {
            s->fw_cvn = m.calib_cvn;
            s->fw_cvn_seen = 1u;
        }
        s->n.other++;
        return;
    }
    case IWIP_SYNC_FRAME_ID: case IWIP_SIM_ENCODER_FRAME_ID: case IWIP_SIM_MOTOR_STATUS_FRAME_ID:
    case IWIP_SIM_TRUTH_FRAME_ID: case IWIP_SIM_TRUTH2_FRAME_ID: case IWIP_SIM_HEARTBEAT_FRAME_ID:
    case IWIP_FW_HEARTBEAT_FRAME_ID: case IWIP_FW_EMCY_FRAME_ID: case IWIP_TOOL_FW_CONTROL_FRAME_ID:
    case IWIP_SIM_PLANT_INFO_FRAME_ID:
        s->n.other++;
        return;
    default:
        s->n.unknown++;
        return;
    }
    s->n.bad_dlc++; /* a telemetry/tool frame with the wrong DLC */
}

int simnode_step_done(const simnode_t *s)
{
    return s->got_cmd && s->got_state && (!s->sync_inject || s->got_dist);
}

void simnode_advance(simnode_t *s)
{
    const scenario_t *sc = s->sc;
    const double t = (double)s->k * sc->te;
    if (s->c1_has_pending && (uint16_t)(s->k & 0xFFFFu) == s->c1_apply_at) {
        s->c1_bus = s->c1_pending;
        s->c1_has_pending = 0u;
    }
    /* the drive: watchdog (commands stopped for longer than the timeout ->
     * torque off), torque limit, speed flag; the bits describe this period */
    uint8_t bits = SIM_BIT_ENABLED;
    double c2 = s->c2;
    if (s->cmd_age > s->watchdog_steps) {
        if (!(s->drive_bits & SIM_BIT_WATCHDOG)) {
            s->n.watchdog_trips++;
            if (s->n.watchdog_first < 0) {
                s->n.watchdog_first = (int32_t)s->k;
            }
        }
        bits |= SIM_BIT_WATCHDOG;
        s->n.watchdog_steps++;
        s->c2 = c2 = 0.0;
    }
    if (c2 > s->torque_limit || c2 < -s->torque_limit) {
        c2 = c2 > 0.0 ? s->torque_limit : -s->torque_limit;
        bits |= SIM_BIT_TORQUE_LIMIT;
        s->n.torque_limited++;
    }
    if (s->cmd_rejected) {
        bits |= SIM_BIT_CMD_REJECTED;
    }
    s->cmd_rejected = 0u;
    const double c1 = pert_eval(&sc->pert, t) + s->c1_bus;
    s->c1_last = c1;
    if (s->tr != NULL) {
        trace_row_t row = {
            .t = t, .theta1 = s->x.th1, .theta1_dot = s->x.th1d, .theta2_dot = s->x.th2d,
            .ref = s->ref, .ref_dot = s->ref_dot, .y = s->y,
            .z = {s->z[0], s->z[1], s->z[2]}, .sigma = {s->sigma[0], s->sigma[1], s->sigma[2]},
            .psi = s->psi, .u = s->u, .zeta = c1 / s->truth.p.inertia, .zeta_hat = s->zeta_hat,
            .c1 = c1, .c2 = c2};
        trace_write(s->tr, &row);
    }
    metrics_add(&s->m, t, s->x.th1, s->ref, s->x.th2d, s->u);
    plant_step(&s->truth.p, &s->x, t, sc->te, sc->substeps, &sc->pert, s->c1_bus, c2);
    if (fabs(s->x.th2d) > s->speed_limit) {
        bits |= SIM_BIT_SPEED_LIMIT;
        s->n.speed_limited++;
    }
    s->drive_bits = bits;
    s->cmd_age++;
    s->k++;
}

uint32_t simnode_cmd_bad_e2e(const simnode_t *s)
{
    return s->n.bad_crc + s->n.repeated + s->n.wrong_seq;
}

void simnode_drive_json(const simnode_t *s, FILE *f, const char *indent)
{
    const simnode_counters_t *n = &s->n;
    fprintf(f,
            "%s\"drive_cmd_ok\": %u,\n%s\"drive_cmd_stale\": %u,\n%s\"drive_cmd_lost\": %u,\n"
            "%s\"drive_cmd_bad_e2e\": %u,\n%s\"drive_cmd_bad_crc\": %u,\n"
            "%s\"drive_cmd_repeated\": %u,\n%s\"drive_cmd_wrong_seq\": %u,\n"
            "%s\"drive_cmd_bad_dlc\": %u,\n%s\"drive_watchdog_trips\": %u,\n"
            "%s\"drive_watchdog_steps\": %u,\n%s\"drive_watchdog_first_step\": %d,\n"
            "%s\"drive_torque_limited_steps\": %u,\n%s\"drive_speed_limited_steps\": %u,\n"
            "%s\"drive_status_bits\": %u,\n%s\"lockstep_step_timeouts\": %u",
            indent, n->cmd, indent, n->stale_cmd, indent, n->lost, indent, simnode_cmd_bad_e2e(s),
            indent, n->bad_crc, indent, n->repeated, indent, n->wrong_seq, indent, n->cmd_bad_dlc,
            indent, n->watchdog_trips, indent, n->watchdog_steps, indent, (int)n->watchdog_first,
            indent, n->torque_limited, indent, n->speed_limited, indent, (unsigned)s->drive_bits,
            indent, n->step_timeouts);
}

void simnode_record_json(const simnode_t *s, FILE *f, const char *indent)
{
    scenario_record_json(f, s->sc, &s->truth, indent);
    if (s->fw_cvn_seen) {
        const int same = s->fw_cvn == calib_cvn(&s->sc->calib.c);
        fprintf(f, "%s\"firmware_cvn\": \"0x%08x\",\n%s\"firmware_calibration_matches\": %s,\n",
                indent, (unsigned)s->fw_cvn, indent, same ? "true" : "false");
    } else {
        fprintf(f, "%s\"firmware_cvn\": null,\n%s\"firmware_calibration_matches\": null,\n",
                indent, indent);
    }
}
