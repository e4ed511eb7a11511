/* app.c - the firmware application. */
#include "app.h"

#include <string.h>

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

int app_init(app_t *a, const app_cfg_t *cfg, law_t law, can_port_t port)
{
    const law_ops_t *ops = law.ops;
    const uint8_t monitored = ((cfg->wheel_speed_max > 0u) || (cfg->need_motor != 0u)) ? 1u : 0u;
    if ((cfg->enc_timeout == 0u) || (cfg->heartbeat_steps == 0u) || (ops == NULL) ||
        (ops->reset == NULL) || (ops->step == NULL) || (ops->telemetry == NULL) ||
        ((monitored != 0u) && (cfg->mot_timeout == 0u)) || (cfg->cmd_mode < 1u) ||
        (cfg->cmd_mode > 3u) || (cfg->cmd_max_raw > (uint32_t)INT32_MAX) ||
        ((cfg->engage_raw > 0u) && (cfg->abort_raw > 0u) && (cfg->engage_raw > cfg->abort_raw))) {
        return IWIP_EINVAL;
    }
    (void)memset(a, 0, sizeof(*a));
    a->cfg = *cfg;
    a->law = law;
    a->port = port;
    a->state = APP_INIT;
    a->safe_state_step = -1;
    /* accept counter jumps up to the stale limit: more lost frames is a fault anyway */
    e2e_rx_init(&a->enc_e2e, (uint8_t)((cfg->enc_timeout < 14u) ? (cfg->enc_timeout + 1u) : 14u));
    e2e_rx_init(&a->mot_e2e, 14u);
    e2e_rx_init(&a->ctl_e2e, 15u); /* one-shot commands: any new counter */
    a->clash_age = UINT16_MAX;
    if (port.ops != NULL) {
        can_frame_t hb;
        msg_heartbeat_pack(&hb, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_BOOTUP);
        (void)can_port_send(&a->port, &hb);
    }
    return IWIP_OK;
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

static uint32_t uabs32(int32_t v)
{
    return (v < 0) ? (uint32_t)0u - (uint32_t)v : (uint32_t)v;
}

/* Content checks of an E2E-valid sample; returns 1 if plausible. */
static int encoder_plausible(app_t *a, int32_t th, uint8_t status)
{
    if ((status & 1u) == 0u) {
        a->n.enc_invalid++;
        return 0;
    }
    if ((a->cfg.enc_theta_max > 0u) && (uabs32(th) > a->cfg.enc_theta_max)) {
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

static void send(app_t *a, const can_frame_t *f)
{
    if (can_port_send(&a->port, f) != (int)IWIP_OK) {
        a->n.tx_errors++;
    }
}

/* One FW_CalibInfo entry, the next in turn. */
static void send_calib_info(app_t *a)
{
    static const uint8_t k_last = (uint8_t)(MSG_CALIB_INFO_ENTRIES - 1u);
    const app_calib_info_t *in = &a->cfg.info;
    const int64_t v[MSG_CALIB_INFO_ENTRIES] = {0, in->mlg, in->inertia, in->wheel_inertia,
                                               in->amplitude};
    can_frame_t f;
    msg_calib_info_pack(&f, a->info_index, in->cvn, v[a->info_index]);
    send(a, &f);
    a->info_index = (a->info_index >= k_last) ? 0u : (uint8_t)(a->info_index + 1u);
}

typedef struct {
    uint16_t flag;
    uint16_t code;
    uint8_t reg;
} emcy_entry_t;

/* EMCY code and error register (CiA 301 object 0x1001 bits: 0 generic,
 * 4 communication, 5 device profile) of the highest-priority flag in why. */
static void emcy_code(uint16_t why, uint16_t *code, uint8_t *reg, uint16_t *cause)
{
    static const emcy_entry_t k[] = {{APP_FAULT_ENC_STALE, 0x8100u, 0x11u}, {APP_FAULT_ENC_INVALID, 0x7300u, 0x21u},
             {APP_FAULT_WHEEL_SPEED, 0x8400u, 0x21u}, {APP_FAULT_MOTOR_STALE, 0x8250u, 0x11u},
             {APP_FAULT_LAW, 0x6100u, 0x01u}, {APP_FAULT_TILT, 0x8611u, 0x21u},
             {APP_FAULT_DRIVE_MODE, 0x6320u, 0x21u}, {APP_FAULT_BUS_FLOOD, 0x8110u, 0x11u},
             {APP_FAULT_SCHEDULE, 0x8200u, 0x11u}, {APP_FAULT_ID_CLASH, 0x8150u, 0x11u}};
    *code = 0x1000u; /* generic error: unreachable with a known flag */
    *reg = 0x01u;
    *cause = why;
    /* backwards: the first flag of the table that is set wins */
    for (unsigned i = (sizeof k) / (sizeof k[0]); i > 0u; i--) {
        const unsigned j = i - 1u;
        if ((why & k[j].flag) != 0u) {
            *code = k[j].code;
            *reg = k[j].reg;
            *cause = k[j].flag;
        }
    }
}

/* Called only from WARMUP/RUN: latch; app_step then sends the EMCY and a
 * heartbeat "stopped" right after this step's (zero) command. */
static void enter_fault(app_t *a, uint16_t why)
{
    uint16_t code;
    uint16_t cause;
    uint8_t reg;
    emcy_code(why, &code, &reg, &cause);
    a->state = APP_FAULT;
    a->faults = why;
    a->fault_cause = cause;
    a->safe_state_step = (int64_t)a->n.steps - 1;
    a->n.fault_entries++;
}

static uint16_t age_inc(uint16_t age)
{
    /* cppcheck-suppress misra-c2012-12.1 ; D13: FP, parenthesised (DEVIATIONS.md) */
    return (uint16_t)((age < UINT16_MAX) ? (age + 1u) : UINT16_MAX);
}

/* What one period brought, for the step's decisions (all 0/1). */
typedef struct {
    uint8_t sched;       /* SYNC refused or missing too long, or the watchdog */
    uint8_t alone;       /* no frame with an own id for a heartbeat period */
    uint8_t flood;       /* the second flooded period in a row */
    uint8_t usable;      /* an encoder sample this step may use */
    uint8_t bad_content; /* an E2E-valid sample was refused for its content */
    uint8_t mot_fresh;   /* a valid motor status arrived */
    uint8_t mot_stale;
    uint8_t overspeed;
    uint8_t wrong_mode;
    uint8_t in_engage;   /* a usable sample inside the engage angle */
    uint8_t drive_ok;    /* the drive is ready for the law */
} period_t;

/* The step's SYNC counter and the control plane's flags; counts the step. */
static void step_schedule(app_t *a, period_t *p)
{
    if (a->have_sync == 0u) {
        a->sync = (uint16_t)a->n.steps; /* free-running: own step count */
    } else if (a->sync_fresh == 0u) {
        a->sync++; /* a step without its SYNC (real time): the count goes on */
        a->n.sync_missing++;
        a->sync_age = age_inc(a->sync_age);
    } else {
        a->sync_age = 0u;
    }
    /* SYNC out of schedule, missing, or the port's watchdog */
    p->sched = ((a->sync_refused != 0u) || (a->watchdog != 0u) ||
                (a->sync_age > a->cfg.enc_timeout)) ? 1u : 0u;
    a->sync_fresh = 0u;
    a->sync_refused = 0u;
    a->watchdog = 0u;
    a->clash_age = (a->clash != 0u) ? 0u : age_inc(a->clash_age);
    a->clash = 0u;
    p->alone = (a->clash_age >= a->cfg.heartbeat_steps) ? 1u : 0u;
    a->n.steps++;
    /* a flood is two flooded periods in a row: one late step of a stalled loop
     * catches up a backlog of several periods' frames once */
    const uint8_t flooded = (a->rx_period > APP_RX_MAX_PER_PERIOD) ? 1u : 0u;
    a->rx_period = 0u;
    p->flood = ((flooded != 0u) && (a->flood_prev != 0u)) ? 1u : 0u;
    a->flood_prev = flooded;
    if (flooded != 0u) {
        a->n.rx_flood++;
    }
}

/* This period's encoder and motor inputs. EncSync within one period of the
 * step's SYNC counter: in real time a sample and its SYNC can straddle the
 * firmware's tick (the encoder frame of k+1 in, SYNC k+1 not yet), and a
 * lockstep sample delayed past its own SYNC is one period late; both are used
 * and counted (enc_sync_skew). Further off: not y_k, rejected
 * (enc_sync_mismatch), the law predicts. */
static void step_inputs(app_t *a, period_t *p)
{
    const app_cfg_t *cfg = &a->cfg;
    const uint16_t skew = (uint16_t)(a->sync - a->enc_sync);
    const uint8_t near = ((skew == 0u) || (skew == 1u) || (skew == 0xFFFFu)) ? 1u : 0u;
    const uint8_t sync_ok = ((a->have_sync == 0u) || (near != 0u)) ? 1u : 0u;
    if ((a->enc_fresh != 0u) && (sync_ok == 0u)) {
        a->n.enc_sync_mismatch++;
    } else if ((a->enc_fresh != 0u) && (a->have_sync != 0u) && (skew != 0u)) {
        a->n.enc_sync_skew++;
    } else {
        /* on time, or no sample: nothing to count */
    }
    p->usable = ((a->enc_fresh != 0u) && (sync_ok != 0u)) ? 1u : 0u;
    if (p->usable != 0u) {
        a->ref_theta = a->enc_theta;
        a->ref_step = a->n.steps;
        a->have_ref = 1u;
    }
    p->mot_fresh = a->mot_fresh;
    p->bad_content = a->enc_bad_content;
    a->enc_fresh = 0u;
    a->enc_bad_content = 0u;
    a->enc_age = (p->usable != 0u) ? 0u : age_inc(a->enc_age);
    a->mot_age = (a->mot_fresh != 0u) ? 0u : age_inc(a->mot_age);
    a->mot_fresh = 0u;
    const uint8_t speed_on = (cfg->wheel_speed_max > 0u) ? 1u : 0u;
    const uint8_t monitored = ((speed_on != 0u) || (cfg->need_motor != 0u)) ? 1u : 0u;
    p->mot_stale = ((monitored != 0u) && (a->mot_age > cfg->mot_timeout)) ? 1u : 0u;
    p->overspeed =
        ((speed_on != 0u) && (uabs32(a->wheel_speed) >= cfg->wheel_speed_max)) ? 1u : 0u;
    p->wrong_mode = ((a->have_motor != 0u) && (a->drive_mode != cfg->cmd_mode)) ? 1u : 0u;
    p->in_engage = ((p->usable != 0u) && ((cfg->engage_raw == 0u) ||
                                          (uabs32(a->enc_theta) <= cfg->engage_raw))) ? 1u : 0u;
    /* the drive is ready for the law: fresh, in its mode (when the law needs it) */
    p->drive_ok = ((p->wrong_mode == 0u) &&
                   ((cfg->need_motor == 0u) || (p->mot_fresh != 0u))) ? 1u : 0u;
}

/* A reset (only in FAULT, only once the causes have cleared), then INIT's
 * engagement on a usable sample. */
static void step_reset_engage(app_t *a, const period_t *p)
{
    const law_t *law = &a->law;
    if ((a->state == APP_FAULT) && (a->reset_request != 0u)) {
        if ((p->in_engage != 0u) && (p->drive_ok != 0u) && (p->mot_stale == 0u) &&
            (p->overspeed == 0u) && (p->alone != 0u)) {
            a->state = APP_INIT;
            a->faults = 0u;
            a->n.resets++;
        } else {
            a->n.reset_rejected++;
        }
    }
    a->reset_request = 0u;
    if ((a->state == APP_INIT) && (p->usable != 0u)) {
        if ((p->in_engage != 0u) && (p->drive_ok != 0u) && (p->alone != 0u)) {
            law->ops->reset(law->self, a->enc_theta);
            a->state = APP_WARMUP;
        } else if (p->in_engage == 0u) {
            a->n.engage_wait++;
        } else {
            /* the drive is not ready: wait for it */
        }
    }
}

/* The monitors of the running loop (WARMUP/RUN); returns 1 if FAULT was
 * entered. */
static uint8_t step_monitors(app_t *a, const period_t *p)
{
    const app_cfg_t *cfg = &a->cfg;
    uint8_t entered = 0u;
    if ((a->state == APP_WARMUP) || (a->state == APP_RUN)) {
        a->n.enc_stale = a->enc_age;
        if (p->usable == 0u) {
            a->n.enc_missing++;
        }
        if (a->enc_age > a->n.enc_stale_max) {
            a->n.enc_stale_max = a->enc_age;
        }
        if (a->mot_age > a->n.mot_stale_max) {
            a->n.mot_stale_max = a->mot_age;
        }
        uint16_t why = 0u;
        if (a->enc_age > cfg->enc_timeout) {
            why |= (p->bad_content != 0u) ? APP_FAULT_ENC_INVALID : APP_FAULT_ENC_STALE;
        }
        why |= (p->overspeed != 0u) ? APP_FAULT_WHEEL_SPEED : 0u;
        why |= (p->mot_stale != 0u) ? APP_FAULT_MOTOR_STALE : 0u;
        why |= (p->wrong_mode != 0u) ? APP_FAULT_DRIVE_MODE : 0u;
        why |= (p->flood != 0u) ? APP_FAULT_BUS_FLOOD : 0u;
        why |= (p->sched != 0u) ? APP_FAULT_SCHEDULE : 0u;
        why |= (a->clash_age == 0u) ? APP_FAULT_ID_CLASH : 0u;
        if ((p->usable != 0u) && (cfg->abort_raw > 0u) &&
            (uabs32(a->enc_theta) > cfg->abort_raw)) {
            why |= APP_FAULT_TILT;
        }
        if (why != 0u) {
            enter_fault(a, why);
            entered = 1u;
        }
    }
    return entered;
}

/* The law's step (WARMUP/RUN) into *cmd / *mode, its own sanity check (a LAW
 * fault: *entered) and the app's clamp; returns 1 if the law ran. */
static uint8_t step_law(app_t *a, const period_t *p, int32_t *cmd, uint8_t *mode,
                        uint8_t *entered)
{
    const app_cfg_t *cfg = &a->cfg;
    const law_t *law = &a->law;
    uint8_t running = 0u;
    if ((a->state == APP_WARMUP) || (a->state == APP_RUN)) {
        /* a missing sample (age 1..enc_timeout) is a pure prediction */
        const law_in_t in = {a->enc_theta, a->wheel_speed, p->usable, p->mot_fresh};
        law_out_t out;
        law->ops->step(law->self, &in, &out);
        running = 1u;
        *mode = out.mode;
        *cmd = out.cmd;
        /* law_f32 returns INT32_MIN for a non-finite command; both extremes
         * also mean |C2| >= 21.47 N m, the int32 saturation of the law; a law
         * that commands another mode than the calibration's is broken */
        if ((out.c2 == INT32_MIN) || (out.c2 == INT32_MAX) || (out.mode != cfg->cmd_mode) ||
            ((cfg->cmd_absurd_raw > 0u) && (uabs32(out.c2) > cfg->cmd_absurd_raw))) {
            enter_fault(a, APP_FAULT_LAW);
            *entered = 1u;
            *cmd = 0;
            *mode = 0u;
            running = 0u;
        } else if ((cfg->cmd_max_raw > 0u) && (uabs32(*cmd) > cfg->cmd_max_raw)) {
            *cmd = (*cmd < 0) ? -(int32_t)cfg->cmd_max_raw : (int32_t)cfg->cmd_max_raw;
            a->n.torque_clamped++;
        } else {
            /* within the limits */
        }
    }
    return running;
}

/* The period's frames: the command first (the latency-critical one), on a
 * fault entry the EMCY and the NMT state at once, the telemetry, and the
 * periodic heartbeat with one FW_CalibInfo entry. */
static void step_send(app_t *a, int32_t cmd, uint8_t mode, uint8_t entered, const msg_tlm_t *tlm)
{
    can_frame_t f[IWIP_TLM_FRAMES];
    msg_cmd_pack(&f[0], mode, cmd, a->sync, &a->cmd_alive);
    send(a, &f[0]);
    if (entered != 0u) {
        /* one EMCY per fault entry, and the NMT state at once, not up to
         * heartbeat_steps later (then periodic again from here) */
        uint16_t code;
        uint16_t cause;
        uint8_t reg;
        emcy_code(a->faults, &code, &reg, &cause);
        msg_emcy_pack(&f[0], code, reg, a->faults, a->sync);
        send(a, &f[0]);
        msg_heartbeat_pack(&f[0], IWIP_FW_HEARTBEAT_FRAME_ID, NMT_STOPPED);
        send(a, &f[0]);
        a->hb_count = 0u;
    }
    msg_tlm_pack(f, tlm, (uint8_t)a->state, a->sync, a->faults);
    for (unsigned i = 0; i < IWIP_TLM_FRAMES; i++) {
        send(a, &f[i]);
    }
    if (entered == 0u) {
        a->hb_count++;
        if (a->hb_count >= a->cfg.heartbeat_steps) {
            a->hb_count = 0u;
            msg_heartbeat_pack(&f[0], IWIP_FW_HEARTBEAT_FRAME_ID,
                               (a->state == APP_FAULT) ? NMT_STOPPED : NMT_OPERATIONAL);
            send(a, &f[0]);
            send_calib_info(a);
        }
    }
}

void app_step(app_t *a)
{
    int32_t cmd = 0;
    uint8_t mode = 0u;
    period_t p;
    msg_tlm_t tlm;
    step_schedule(a, &p);
    step_inputs(a, &p);
    step_reset_engage(a, &p);
    uint8_t entered = step_monitors(a, &p);
    const uint8_t running = step_law(a, &p, &cmd, &mode, &entered);
    /* telemetry of the last step the law took (in INIT/FAULT: the last one before) */
    const uint8_t past_t0 = a->law.ops->telemetry(a->law.self, &tlm);
    if (running != 0u) {
        a->state = (past_t0 != 0u) ? APP_RUN : APP_WARMUP;
    }
    step_send(a, cmd, mode, entered, &tlm);
}

void app_watchdog(app_t *a)
{
    a->n.watchdog++;
    a->watchdog = 1u;
    app_step(a);
}
