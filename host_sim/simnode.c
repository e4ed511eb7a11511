/* simnode.c - plant simulator CAN node. */
#include "simnode.h"

#include <math.h>
#include <string.h>

#include "../firmware/config/json_out.h"
#include "../firmware/protocol/gen/iwip.h"
#include "../firmware/protocol/gen/iwip_scale.h"
#include "simframes.h"

#define Q32(v, s) ((int32_t)simframe_raw((v), (s), INT32_MIN, INT32_MAX))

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
    s->drive_bits = 0u; /* off until the first valid command */
    s->cmd.kind = sc->actuator;
    s->cmd.on = 0;
    s->n.watchdog_first = -1;
    /* the first status (step 0, before any period) reports the initial wheel
     * speed; the counts run from th2(0) = 0 */
    s->wheel_count = 0;
    s->wheel_meas = sc->th2d_0;
    {
        motor_out_t mo;
        motor_eval(&s->truth.p.motor, &s->cmd, s->x.th2d, &mo);
        s->acc.end = mo;
    }
    feasible_compute(sc, &s->truth, &s->need);
    e2e_rx_init(&s->cmd_e2e, 14u);
    e2e_rx_init(&s->ctl_e2e, 15u); /* one-shot commands: any new counter */
    s->n.drive_fault_first = -1;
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
    if (s->sc->angle_cpr > 0u) {
        /* an incremental encoder counts whole steps; the decoder reports the
         * middle of the count's interval (no half-count bias) */
        const double q = 2.0 * M_PI / (double)s->sc->angle_cpr;
        y = (floor(y / q) + 0.5) * q;
    }
    uint8_t enc_valid = 1u;
    switch (s->sensor_fault) {
    case SF_OFFSET: y += s->sensor_value; break;
    case SF_STUCK: y = s->stuck_value; break;
    case SF_DROPOUT: enc_valid = 0u; break;
    default: s->stuck_value = y; break;
    }
    {
        can_frame_t enc;
        uint8_t alive = s->enc_alive; /* counted when sent */
        s->y = simframe_encoder(&enc, y, sync, &alive);
        if (enc_valid) {
            out[n++] = enc;
            s->enc_alive = alive;
        }
    }
    simframe_motor_status(&out[n++], s->wheel_meas, s->acc.end.i, s->drive_bits,
                          (uint8_t)(s->sc->actuator + 1), /* = the CmdMode it accepts */
                          &s->mot_alive);
    {
        struct iwip_sim_truth_t m = {Q32(s->x.th1, IWIP_SIM_TRUTH_TRUTH_THETA1_SCALE),
                                     Q32(s->x.th1d, IWIP_SIM_TRUTH_TRUTH_THETA1_DOT_SCALE)};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_TRUTH_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_truth_pack(f->data, &m, 8u);
    }
    {
        /* C1 of the period that just ended: this step's own set-point may still
         * be on its way (a synchronised injector answers SYNC k) */
        struct iwip_sim_truth2_t m = {Q32(s->x.th2d, IWIP_SIM_TRUTH2_TRUTH_WHEEL_SPEED_SCALE),
                                      Q32(s->c1_last, IWIP_SIM_TRUTH2_TRUTH_C1_SCALE)};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_TRUTH2_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_truth2_pack(f->data, &m, 8u);
    }
    {
        /* the drive over the period that just ended */
        struct iwip_sim_truth3_t m = {
            Q32(s->acc.c2_mean, IWIP_SIM_TRUTH3_TRUTH_C2_SCALE),
            (int16_t)simframe_raw(s->acc.end.tm, IWIP_SIM_TRUTH3_TRUTH_MOTOR_TORQUE_SCALE,
                                  INT16_MIN, INT16_MAX),
            (int16_t)simframe_raw(s->acc.end.v, IWIP_SIM_TRUTH3_TRUTH_MOTOR_VOLTAGE_SCALE,
                                  INT16_MIN, INT16_MAX)};
        can_frame_t *f = &out[n++];
        f->id = IWIP_SIM_TRUTH3_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_truth3_pack(f->data, &m, 8u);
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
        case 3u: m.plant_theta1_bias = calib_info_raw(s->truth.theta1_bias); break;
        case 4u: m.plant_actuator = (uint8_t)s->sc->actuator; break;
        /* the ideal drive has no limit: 0 */
        case 5u: m.plant_torque_limit = isinf(s->need.torque_limit_nm) ? 0 : calib_info_raw(s->need.torque_limit_nm); break;
        case 6u: m.plant_wheel_speed_limit = isinf(s->need.speed_limit_rad_s) ? 0 : calib_info_raw(s->need.speed_limit_rad_s); break;
        case 7u: m.plant_required_torque = calib_info_raw(s->need.torque_nm); break;
        default: m.plant_required_wheel_speed = calib_info_raw(fmin(s->need.wheel_speed_rad_s, 9000.0)); break;
        }
        f = &out[n++];
        f->id = IWIP_SIM_PLANT_INFO_FRAME_ID;
        f->dlc = (uint8_t)iwip_sim_plant_info_pack(f->data, &m, 8u);
    }
    simframe_sync(&out[n++], sync);
    s->got_cmd = 0u;
    s->got_state = 0u;
    s->got_dist = 0u;
    return n;
}

/* the drive takes the command of its own mode (and "off") only */
static int mode_accepted(const simnode_t *s, unsigned mode)
{
    return mode == 0u || mode == (unsigned)s->sc->actuator + 1u;
}

/* a valid command: the drive applies it from now on, its watchdog fed */
static void apply_cmd(simnode_t *s, unsigned mode, double value)
{
    s->cmd.on = (mode != 0u) ? 1 : 0;
    s->cmd.value = value;
    s->cmd_age = 0u;
    s->n.cmd++;
}

static void rx_cmd(simnode_t *s, const can_frame_t *f)
{
    fw_cmd_t m;
    if (simframe_cmd(&m, f) != 0) {
        s->n.bad_dlc++;
        s->n.cmd_bad_dlc++;
        s->cmd_rejected = 1u;
        return;
    }
    const enum e2e_status verdict = e2e_check(&s->cmd_e2e, f->data, IWIP_FW_MOTOR_CMD_FRAME_ID);
    if (verdict == E2E_WRONG_CRC) {
        s->n.bad_crc++;
        s->cmd_rejected = 1u;
        return;
    }
    /* a second commander, seen on any frame with a valid CRC: another frame
     * with the counter of the last one taken (two firmwares whose counters
     * run together), or one answering the step already answered whose counter
     * is not the next one (a firmware answering one SYNC twice in real time,
     * two ticks between two SYNCs, counts on by one: its latest command). A
     * byte-identical copy of the last frame is a duplicate, not a commander */
    const int differs = s->have_cmd_sync && memcmp(f->data, s->last_cmd_data, 8u) != 0;
    const int same_step = s->have_cmd_sync && m.sync == s->last_cmd_sync;
    if (differs && (verdict == E2E_REPEATED || (same_step && verdict != E2E_OK))) {
        s->n.cmd_conflict++;
        s->cmd_rejected = 1u;
        if (!s->drive_fault) {
            s->drive_fault = 1u;
            s->n.drive_fault_first = (int32_t)s->k;
        }
        return;
    }
    switch (verdict) {
    case E2E_REPEATED: s->n.repeated++; s->cmd_rejected = 1u; return;
    case E2E_WRONG_SEQ: s->n.wrong_seq++; s->cmd_rejected = 1u; return;
    case E2E_OK_SOME_LOST: s->n.lost++; break;
    default: break;
    }
    if (!mode_accepted(s, m.mode)) {
        s->n.cmd_wrong_mode++;
        s->cmd_rejected = 1u;
        return;
    }
    /* the step it answers: this one, or one off (real time: late by a step) */
    const uint16_t off = (uint16_t)((m.sync - s->k) & 0x0FFFu);
    if ((off != 0u) && (off != 1u) && (off != 0x0FFFu)) {
        s->n.stale_cmd++;
        s->cmd_rejected = 1u;
        return;
    }
    s->last_cmd_sync = m.sync;
    memcpy(s->last_cmd_data, f->data, 8u);
    s->have_cmd_sync = 1u;
    if (off != 0u) {
        s->n.stale_cmd++; /* late (or the next step's): still the drive's latest command */
    } else {
        s->got_cmd = 1u;
    }
    apply_cmd(s, m.mode, m.value);
}

int simnode_command(simnode_t *s, unsigned mode, double value)
{
    if (!mode_accepted(s, mode)) {
        s->n.cmd_wrong_mode++;
        s->cmd_rejected = 1u;
        return -1;
    }
    apply_cmd(s, mode, mode != 0u ? value : 0.0);
    s->got_cmd = 1u;
    return 0;
}

void simnode_rx(simnode_t *s, const can_frame_t *f)
{
    uint8_t buf[8];
    memcpy(buf, f->data, 8u);
    switch (simframe_tlm(&s->tlm, f)) {
    case SIMFRAME_TLM_STATE:
        if (s->tlm.sync == (uint16_t)(s->k & 0xFFFFu)) {
            s->got_state = 1u;
        }
        s->n.tlm++;
        return;
    case SIMFRAME_TLM:
        s->n.tlm++;
        return;
    case SIMFRAME_TLM_BAD:
        s->n.bad_dlc++;
        return;
    default:
        break;
    }
    switch (f->id) {
    case IWIP_FW_MOTOR_CMD_FRAME_ID:
        rx_cmd(s, f);
        return;
    case IWIP_TOOL_DISTURBANCE_FRAME_ID: {
        struct iwip_tool_disturbance_t m;
        if (f->dlc != 8u || iwip_tool_disturbance_unpack(&m, buf, 8u) != 0) break;
        const double c1 = (m.dist_mode == 1u) ? 0.0 : m.dist_c1 * IWIP_TOOL_DISTURBANCE_DIST_C1_SCALE;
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
        const enum e2e_status st = e2e_check(&s->ctl_e2e, buf, IWIP_TOOL_SIM_CONTROL_FRAME_ID);
        if (st == E2E_WRONG_CRC || st == E2E_REPEATED) {
            s->n.ctl_refused++;
            return;
        }
        if (m.sim_command == 2u) {
            s->stop_requested = 1u;
        }
        if (m.sensor_fault <= SF_DROPOUT) {
            s->sensor_fault = m.sensor_fault;
            s->sensor_value =
                m.sensor_fault_value * IWIP_TOOL_SIM_CONTROL_SENSOR_FAULT_VALUE_SCALE;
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
    case IWIP_SIM_PLANT_INFO_FRAME_ID: case IWIP_SIM_TRUTH3_FRAME_ID:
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
    simnode_advance_span(s, (double)s->k * s->sc->te, s->sc->te, s->sc->substeps);
}

void simnode_advance_span(simnode_t *s, double t, double te, unsigned substeps)
{
    const scenario_t *sc = s->sc;
    if (s->c1_has_pending && (uint16_t)(s->k & 0xFFFFu) == s->c1_apply_at) {
        s->c1_bus = s->c1_pending;
        s->c1_has_pending = 0u;
    }
    /* the drive: watchdog (commands stopped for longer than the timeout ->
     * motor off), the duty's resolution; the bits describe this period */
    uint8_t bits = SIM_BIT_ENABLED;
    if (s->cmd_age > s->watchdog_steps) {
        if (!(s->drive_bits & SIM_BIT_WATCHDOG)) {
            s->n.watchdog_trips++;
            if (s->n.watchdog_first < 0) {
                s->n.watchdog_first = (int32_t)s->k;
            }
        }
        bits |= SIM_BIT_WATCHDOG;
        s->n.watchdog_steps++;
        s->cmd.on = 0;
    }
    if (s->drive_fault) {
        bits |= SIM_BIT_DRIVE_FAULT;
        s->cmd.on = 0;
    }
    drive_cmd_t applied = s->cmd;
    if (!applied.on) {
        bits &= (uint8_t)~SIM_BIT_ENABLED;
    }
    int clipped = 0;
    if (applied.kind == ACT_VOLTAGE && applied.on) {
        applied.value = motor_duty(&s->truth.p.motor, applied.value, &clipped);
        if (clipped) {
            bits |= SIM_BIT_VOLTAGE_LIMIT;
        }
    }
    if (s->cmd_rejected) {
        bits |= SIM_BIT_CMD_REJECTED;
    }
    s->cmd_rejected = 0u;
    const double c1 = pert_eval(&sc->pert, t) + s->c1_bus;
    s->c1_last = c1;
    const plant_state_t x0 = s->x;
    const double sat0 = s->acc.sat_time;
    plant_step_drive(&s->truth.p, &s->x, t, te, substeps, &sc->pert, s->c1_bus, &applied,
                     &s->acc);
    bits |= s->acc.i_limit ? SIM_BIT_CURRENT_LIMIT : 0u;
    bits |= s->acc.v_limit ? SIM_BIT_VOLTAGE_LIMIT : 0u;
    /* a clipped duty is at the voltage limit over the whole period */
    const double sat = clipped ? te : s->acc.sat_time - sat0;
    s->n.current_limited += (bits & SIM_BIT_CURRENT_LIMIT) ? 1u : 0u;
    s->n.voltage_limited += (bits & SIM_BIT_VOLTAGE_LIMIT) ? 1u : 0u;
    /* the motor's sensor over the period just integrated */
    if (sc->wheel_cpr > 0u) {
        const double per_rad = (double)sc->wheel_cpr / (2.0 * M_PI);
        const int64_t count = (int64_t)floor(s->x.th2 * per_rad);
        s->wheel_meas = (double)(count - s->wheel_count) / (per_rad * te);
        s->wheel_count = count;
    } else {
        s->wheel_meas = s->x.th2d;
    }
    if (s->tr != NULL) {
        trace_row_t row = {
            .t = t, .theta1 = x0.th1, .theta1_dot = x0.th1d, .theta2_dot = x0.th2d,
            .ref = s->tlm.ref, .ref_dot = s->tlm.ref_dot, .y = s->y,
            .z = {s->tlm.z[0], s->tlm.z[1], s->tlm.z[2]},
            .sigma = {s->tlm.sigma[0], s->tlm.sigma[1], s->tlm.sigma[2]},
            .psi = s->tlm.psi, .u = s->tlm.u, .zeta = c1 / s->truth.p.inertia,
            .zeta_hat = s->tlm.zeta_hat,
            .c1 = c1, .c2 = s->acc.c2_mean, .i_motor = s->acc.end.i, .v_motor = s->acc.end.v,
            .t_motor = s->acc.end.tm, .drive_bits = bits, .lean = s->tlm.lean,
            .wheel_err = s->tlm.wheel_err};
        trace_write(s->tr, &row);
    }
    metrics_add(&s->m, t, x0.th1, s->tlm.ref, x0.th2d, s->tlm.u);
    /* the law's own view: its torque at the actuator's bound (TlmSat bit0/1) */
    s->m.law_sat_time += (s->tlm.sat & 3u) ? te : 0.0;
    metrics_add_drive(&s->m, (applied.kind == ACT_IDEAL) ? s->acc.c2_mean : s->acc.max_abs_tm,
                      s->acc.max_abs_i, sat, s->x.th2d);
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
            "%s\"drive_cmd_wrong_mode\": %u,\n%s\"drive_current_limited_steps\": %u,\n"
            "%s\"drive_voltage_limited_steps\": %u,\n"
            "%s\"drive_status_bits\": %u,\n%s\"lockstep_step_timeouts\": %u,\n"
            "%s\"drive_cmd_conflicts\": %u,\n%s\"drive_fault_step\": %d,\n"
            "%s\"sim_control_refused\": %u",
            indent, n->cmd, indent, n->stale_cmd, indent, n->lost, indent, simnode_cmd_bad_e2e(s),
            indent, n->bad_crc, indent, n->repeated, indent, n->wrong_seq, indent, n->cmd_bad_dlc,
            indent, n->watchdog_trips, indent, n->watchdog_steps, indent, (int)n->watchdog_first,
            indent, n->cmd_wrong_mode, indent, n->current_limited, indent, n->voltage_limited,
            indent, (unsigned)s->drive_bits,
            indent, n->step_timeouts, indent, n->cmd_conflict, indent, (int)n->drive_fault_first,
            indent, n->ctl_refused);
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
    const feasible_t *q = &s->need;
    json_kv_str(f, indent, "actuator", scenario_act_names[s->sc->actuator], 0);
    json_kv_num(f, indent, "torque_limit_nm", isinf(q->torque_limit_nm) ? (double)NAN : q->torque_limit_nm, 0);
    json_kv_num(f, indent, "wheel_speed_limit_rad_s",
                isinf(q->speed_limit_rad_s) ? (double)NAN : q->speed_limit_rad_s, 0);
    json_kv_num(f, indent, "required_torque_nm", q->torque_nm, 0);
    json_kv_num(f, indent, "required_wheel_speed_rad_s", q->wheel_speed_rad_s, 0);
}

void simnode_record_comment(const simnode_t *s, FILE *f)
{
    scenario_record_comment(f, s->sc, &s->truth);
    const feasible_t *q = &s->need;
    char a[32], b[32], c[32], d[32];
    ini_keys_real_str(a, sizeof a, q->torque_limit_nm);
    ini_keys_real_str(b, sizeof b, q->speed_limit_rad_s);
    ini_keys_real_str(c, sizeof c, q->torque_nm);
    ini_keys_real_str(d, sizeof d, q->wheel_speed_rad_s);
    fprintf(f, "# drive: actuator=%s torque_limit_nm=%s wheel_speed_limit_rad_s=%s "
               "required_torque_nm=%s required_wheel_speed_rad_s=%s",
            scenario_act_names[s->sc->actuator], a, b, c, d);
    if (s->sc->actuator != ACT_IDEAL) {
        const motor_params_t *m = &s->truth.p.motor;
        ini_keys_real_str(a, sizeof a, m->kt);
        ini_keys_real_str(b, sizeof b, m->r);
        ini_keys_real_str(c, sizeof c, m->vbus);
        ini_keys_real_str(d, sizeof d, m->i_max);
        fprintf(f, " kt_nm_per_a=%s resistance_ohm=%s vbus_v=%s current_max_a=%s", a, b, c, d);
    }
    fputc('\n', f);
}
