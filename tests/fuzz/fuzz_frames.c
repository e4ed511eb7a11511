/* fuzz_frames.c - the firmware receive path under arbitrary CAN frames.
 *
 * The app (float law, loopback port) as in tests/c/test_app.c, driven by a
 * byte program:
 *   byte 0            rig configuration: bits 0-1 enc_timeout - 1 (1..4),
 *                     bit 2 c2_max = 0.05 N m (else none), bits 3-4 heartbeat
 *                     period (1, 2, 20, 200 steps)
 *   then records      op = one byte; kind = op >> 5, sel = op & 0x1F
 *     kind 0, 1       app_step()
 *     kind 2          raw frame to app_rx()            (id, dlc, 8 data bytes)
 *     kind 3          same, E2E CRC recomputed over the fuzzed bytes (the
 *                     fuzzed alive counter is kept)
 *     kind 4          well-formed SIM_Encoder: theta (4 bytes), status = sel,
 *                     the rig's own alive counter, valid CRC
 *     kind 5          well-formed SIM_MotorStatus: 8 data bytes, rig counter
 *     kind 6          raw frame through the loopback port, then app_poll()
 *     kind 7          sel bit 0: SYNC with a 2-byte counter, else
 *                     TOOL_FwControl, E2E protected by the rig's counter, with a
 *                     fuzzed command (1 = reset) and FwCtlSync
 *   frame id          sel < 20: the DBC id number sel; else the next two
 *                     bytes, not masked to 11 bits (app_rx must not care)
 *   frame dlc         one byte & 0x0F (0..15: app_rx must reject > 8 too)
 *
 * Every frame is also run through msg_*_unpack, e2e_check and the generated
 * codec's unpack/pack/unpack of every message directly.
 *
 * Invariants (abort = crash for libFuzzer):
 *   - after each app_step, exactly one FW_MotorCmd was sent, its E2E counter
 *     follows the previous one by 1 and its CRC is right; its CmdSync is the
 *     app's sync counter; the TlmState state equals the app state;
 *   - torque 0 and CmdMode 0 whenever the app is in INIT or FAULT; torque 0
 *     in WARMUP (u = 0 while t <= t0); CmdMode 1 in RUN;
 *   - |torque| <= c2_max (+1 LSB) when c2_max is set; the float core's C2 is
 *     finite; every sent frame has an 11-bit id and dlc <= 8;
 *   - FAULT is latched: left only through a reset command;
 *   - no event counter of app_counters_t (the 13 named in counters()) ever
 *     decreases; steps == app_step calls;
 *   - the direct codec calls: msg_*_unpack accepts iff the dlc is the DBC
 *     length; e2e_check's verdict agrees with an independent CRC and counter
 *     model; unpack(pack(unpack(d))) == unpack(d) for every message. */
#include <math.h>
#include <string.h>

#include "../../firmware/app/app.h"
#include "../../firmware/app/law_f32.h"
#include "../../firmware/core/iwip_err.h"
#include "../../firmware/port/loopback/can_loopback.h"
#include "../../firmware/protocol/e2e.h"
#include "../../firmware/protocol/gen/iwip.h"
#include "../../firmware/protocol/iwip_msg.h"
#include "../../firmware/config/calib.h"
#include "../../firmware/config/calib_ini.h"
#include "../c/fixture.h" /* FIXTURE_PAPER only: fixture.c needs Check */
#include "fuzz.h"

#define N_DBC_IDS 20u
static const uint32_t k_ids[N_DBC_IDS] = {
    IWIP_SYNC_FRAME_ID,          IWIP_FW_EMCY_FRAME_ID,          IWIP_SIM_ENCODER_FRAME_ID,
    IWIP_SIM_MOTOR_STATUS_FRAME_ID, IWIP_FW_MOTOR_CMD_FRAME_ID,  IWIP_TOOL_DISTURBANCE_FRAME_ID,
    IWIP_TOOL_SIM_CONTROL_FRAME_ID, IWIP_TOOL_FW_CONTROL_FRAME_ID, IWIP_FW_TLM_REF_FRAME_ID,
    IWIP_FW_TLM_Z01_FRAME_ID,    IWIP_FW_TLM_Z2_U_FRAME_ID,      IWIP_FW_TLM_SIGMA_FRAME_ID,
    IWIP_FW_TLM_SIGMA2_FRAME_ID, IWIP_FW_TLM_STATE_FRAME_ID,     IWIP_SIM_TRUTH_FRAME_ID,
    IWIP_SIM_TRUTH2_FRAME_ID,    IWIP_FW_HEARTBEAT_FRAME_ID,     IWIP_SIM_HEARTBEAT_FRAME_ID,
    IWIP_FW_CALIB_INFO_FRAME_ID, IWIP_SIM_PLANT_INFO_FRAME_ID};

/* The event counters of app_counters_t that must never decrease. Named one by
 * one: app_counters_t also holds gauges (e.g. a current run length) that may. */
#define N_COUNTERS 13u

typedef struct {
    can_loopback_t bus;
    can_port_t sim; /* the rig's end of the bus */
    app_t app;
    ctrl_f32_t ctrl;
    float c2_max;
    uint8_t enc_alive, mot_alive;
    e2e_rx_t cmd_rx;   /* the rig checks the firmware's command sequence */
    e2e_rx_t model_rx; /* direct e2e_check target */
    uint32_t steps;
    uint8_t reset_seen; /* a reset command was accepted since the last step */
    uint8_t ctl_alive;  /* the rig's TOOL_FwControl counter */
} rig_t;

static rig_t g;

/* the law of tests/c/test_app.c: the paper calibration (FIXTURE_PAPER, read
 * once through the product's loader, from the repository root as run.sh and
 * make run the fuzzers), with the input's torque cap */
static void rig_ctrl_cfg(ctrl_f32_cfg_t *c, float c2_max)
{
    static calib_file_t paper;
    static int loaded;
    if (!loaded) {
        char err[INI_KEYS_ERR_LEN];
        FUZZ_CHECK(calib_ini_load(&paper, FIXTURE_PAPER, err) == 0, "%s", err);
        FUZZ_CHECK(calib_ini_check(&paper, err) == 0, "%s", err);
        loaded = 1;
    }
    calib_ctrl_f32_cfg(&paper.c, c);
    c->act.c2_max = c2_max;
}

static void counters(const app_t *a, uint32_t out[N_COUNTERS])
{
    const app_counters_t *n = &a->n;
    const uint32_t v[N_COUNTERS] = {n->sync,    n->encoder,  n->motor,    n->control, n->other,
                                    n->unknown, n->bad_dlc,  n->bad_crc,  n->repeated, n->lost,
                                    n->wrong_seq, n->steps, n->tx_errors};
    memcpy(out, v, sizeof v);
}

static uint8_t frame_crc(const uint8_t d[8], uint32_t id)
{
    const uint8_t idb[2] = {(uint8_t)(id & 0xFFu), (uint8_t)((id >> 8) & 0xFFu)};
    return e2e_crc8_j1850(d, 7u, e2e_crc8_j1850(idb, 2u, 0x00u));
}

/* --- direct codec checks ------------------------------------------------- */
#define ROUNDTRIP(name)                                                                     \
    do {                                                                                    \
        struct iwip_##name##_t a_, b_;                                                      \
        uint8_t buf_[8];                                                                    \
        memset(&a_, 0, sizeof a_);                                                          \
        memset(&b_, 0, sizeof b_);                                                          \
        if (iwip_##name##_unpack(&a_, d, n) == 0) {                                         \
            const int len_ = iwip_##name##_pack(buf_, &a_, sizeof buf_);                    \
            FUZZ_CHECK(len_ > 0 && len_ <= 8, #name " pack returned %d", len_);             \
            FUZZ_CHECK(iwip_##name##_unpack(&b_, buf_, (size_t)len_) == 0, #name);          \
            FUZZ_CHECK(memcmp(&a_, &b_, sizeof a_) == 0, #name " unpack/pack not idempotent"); \
        }                                                                                   \
    } while (0)

static void codec_roundtrip(const can_frame_t *f)
{
    const uint8_t *d = f->data;
    const size_t n = (f->dlc > 8u) ? 8u : f->dlc;
    ROUNDTRIP(sync);
    ROUNDTRIP(fw_emcy);
    ROUNDTRIP(sim_encoder);
    ROUNDTRIP(sim_motor_status);
    ROUNDTRIP(fw_motor_cmd);
    ROUNDTRIP(tool_disturbance);
    ROUNDTRIP(tool_sim_control);
    ROUNDTRIP(tool_fw_control);
    ROUNDTRIP(fw_tlm_ref);
    ROUNDTRIP(fw_tlm_z01);
    ROUNDTRIP(fw_tlm_z2_u);
    ROUNDTRIP(fw_tlm_sigma);
    ROUNDTRIP(fw_tlm_sigma2);
    ROUNDTRIP(fw_tlm_state);
    ROUNDTRIP(sim_truth);
    ROUNDTRIP(sim_truth2);
    ROUNDTRIP(fw_heartbeat);
    ROUNDTRIP(sim_heartbeat);
}

static void direct_checks(const can_frame_t *f)
{
    int32_t i32;
    msg_motor_t mot;
    uint16_t u16;
    uint8_t u8, v8;
    FUZZ_CHECK((msg_encoder_unpack(f, &i32, &u16, &u8) == IWIP_OK) ==
                   (f->dlc == IWIP_SIM_ENCODER_LENGTH),
               "dlc %u", f->dlc);
    FUZZ_CHECK((msg_motor_unpack(f, &mot) == IWIP_OK) ==
                   (f->dlc == IWIP_SIM_MOTOR_STATUS_LENGTH),
               "dlc %u", f->dlc);
    FUZZ_CHECK((msg_sync_unpack(f, &u16) == IWIP_OK) == (f->dlc == IWIP_SYNC_LENGTH), "dlc %u",
               f->dlc);
    FUZZ_CHECK((msg_fwctl_unpack(f, &v8, &u16) == IWIP_OK) ==
                   (f->dlc == IWIP_TOOL_FW_CONTROL_LENGTH),
               "dlc %u", f->dlc);

    /* e2e_check against a model of its contract (data id: the low 16 bits) */
    const uint16_t did = (uint16_t)(f->id & 0xFFFFu);
    const e2e_rx_t before = g.model_rx;
    const enum e2e_status s = e2e_check(&g.model_rx, f->data, did);
    const uint8_t c = (uint8_t)(f->data[E2E_ALIVE_BYTE] >> 4);
    const uint8_t delta = (uint8_t)((c - before.last) & 0x0Fu);
    enum e2e_status want;
    if (f->data[E2E_CRC_BYTE] != frame_crc(f->data, did)) {
        want = E2E_WRONG_CRC;
    } else if (!before.have_last) {
        want = E2E_INITIAL;
    } else if (delta == 0u) {
        want = E2E_REPEATED;
    } else if (delta > before.max_delta) {
        want = E2E_WRONG_SEQ;
    } else {
        want = (delta == 1u) ? E2E_OK : E2E_OK_SOME_LOST;
    }
    FUZZ_CHECK(s == want, "e2e_check %d, model %d", (int)s, (int)want);
    if (s == E2E_OK || s == E2E_INITIAL || s == E2E_OK_SOME_LOST) {
        FUZZ_CHECK(g.model_rx.last == c && g.model_rx.have_last == 1u, "accepted, not latched");
    } else {
        FUZZ_CHECK(memcmp(&before, &g.model_rx, sizeof before) == 0, "rejected frame changed state");
    }
    codec_roundtrip(f);
}

/* --- the rig ------------------------------------------------------------- */
static void rig_init(uint8_t conf)
{
    memset(&g, 0, sizeof g);
    can_loopback_init(&g.bus);
    g.sim = can_loopback_port(&g.bus.a);
    /* the calibration's [app] defaults (those of firmware/config/paper.ini),
     * varied by the input */
    calib_t cal;
    calib_defaults(&cal);
    app_cfg_t cfg;
    calib_app_cfg(&cal, &cfg);
    cfg.enc_timeout = (uint16_t)((conf & 3u) + 1u);
    static const uint16_t k_hb[4] = {1u, 2u, 20u, 200u};
    cfg.heartbeat_steps = k_hb[(conf >> 3) & 3u];
    g.c2_max = (conf & 4u) ? 0.05f : 0.0f;
    ctrl_f32_cfg_t c;
    rig_ctrl_cfg(&c, g.c2_max);
    law_t law;
    FUZZ_CHECK(law_f32_init(&law, &g.ctrl, &c) == IWIP_OK, "law_f32_init");
    FUZZ_CHECK(app_init(&g.app, &cfg, law, can_loopback_port(&g.bus.b)) == IWIP_OK, "app_init");
    e2e_rx_init(&g.cmd_rx, 1u);
    e2e_rx_init(&g.model_rx, 3u);
    /* the boot-up heartbeat */
    can_frame_t f;
    FUZZ_CHECK(can_port_recv(&g.sim, &f) == IWIP_OK && f.id == IWIP_FW_HEARTBEAT_FRAME_ID &&
                   f.dlc == 1u && f.data[0] == NMT_BOOTUP,
               "no boot-up heartbeat");
}

static void rig_rx(const can_frame_t *f)
{
    const enum app_rx_kind k = app_rx(&g.app, f);
    FUZZ_CHECK(k >= APP_RX_SYNC && k <= APP_RX_BAD, "app_rx kind %d", (int)k);
    if (k == APP_RX_CONTROL && f->data[0] == 1u) {
        g.reset_seen = 1u;
    }
}

static void rig_step(void)
{
    const enum app_state before = g.app.state;
    const uint8_t reset = g.reset_seen;
    app_step(&g.app);
    g.steps++;
    g.reset_seen = 0u;
    const app_t *a = &g.app;
    FUZZ_CHECK(a->state <= APP_FAULT, "state %d", (int)a->state);
    FUZZ_CHECK(a->n.steps == g.steps, "steps %u != %u", (unsigned)a->n.steps, (unsigned)g.steps);
    if (before == APP_FAULT && !reset) {
        FUZZ_CHECK(a->state == APP_FAULT, "FAULT left without a reset command");
    }

    can_frame_t f;
    unsigned ncmd = 0u, nstate = 0u;
    struct iwip_fw_motor_cmd_t cmd;
    memset(&cmd, 0, sizeof cmd);
    while (can_port_recv(&g.sim, &f) == IWIP_OK) {
        FUZZ_CHECK(f.id <= CAN_PORT_SFF_MASK && f.dlc <= CAN_PORT_MAX_DLC, "sent id %x dlc %u",
                   (unsigned)f.id, f.dlc);
        if (f.id == IWIP_FW_MOTOR_CMD_FRAME_ID) {
            ncmd++;
            FUZZ_CHECK(f.dlc == IWIP_FW_MOTOR_CMD_LENGTH, "cmd dlc");
            FUZZ_CHECK(iwip_fw_motor_cmd_unpack(&cmd, f.data, f.dlc) == 0, "cmd unpack");
            const enum e2e_status s = e2e_check(&g.cmd_rx, f.data, IWIP_FW_MOTOR_CMD_FRAME_ID);
            FUZZ_CHECK(s == E2E_OK || s == E2E_INITIAL, "own command E2E verdict %d", (int)s);
            FUZZ_CHECK(cmd.cmd_sync == (a->sync & 0x0FFFu), "CmdSync");
        } else if (f.id == IWIP_FW_TLM_STATE_FRAME_ID) {
            struct iwip_fw_tlm_state_t st;
            nstate++;
            FUZZ_CHECK(iwip_fw_tlm_state_unpack(&st, f.data, f.dlc) == 0, "tlm state unpack");
            FUZZ_CHECK(st.tlm_fw_state == (uint8_t)a->state, "TlmState %u, app %u",
                       st.tlm_fw_state, (unsigned)a->state);
        }
    }
    FUZZ_CHECK(ncmd == 1u && nstate == 1u, "%u commands, %u state frames in one step", ncmd,
               nstate);
    FUZZ_CHECK(a->n.tx_errors == 0u, "tx errors with a drained bus");
    switch (a->state) {
    case APP_INIT:
    case APP_FAULT:
        FUZZ_CHECK(cmd.torque_cmd == 0 && cmd.cmd_mode == 0u, "state %d: torque %ld mode %u",
                   (int)a->state, (long)cmd.torque_cmd, cmd.cmd_mode);
        break;
    case APP_WARMUP:
        FUZZ_CHECK(cmd.torque_cmd == 0 && cmd.cmd_mode == 1u, "WARMUP: torque %ld mode %u",
                   (long)cmd.torque_cmd, cmd.cmd_mode);
        break;
    case APP_RUN:
        FUZZ_CHECK(cmd.cmd_mode == 1u, "RUN: mode %u", cmd.cmd_mode);
        break;
    }
    if (a->state == APP_WARMUP || a->state == APP_RUN) {
        const float c2 = ctrl_f32_telemetry(&g.ctrl)->c2;
        FUZZ_CHECK(isfinite(c2), "C2 not finite");
        FUZZ_CHECK(cmd.torque_cmd != INT32_MIN && cmd.torque_cmd != INT32_MAX, "torque saturated");
    }
    if (g.c2_max > 0.0f) {
        const long lim = lrintf(g.c2_max * 1e8f) + 1;
        FUZZ_CHECK(labs((long)cmd.torque_cmd) <= lim, "torque %ld beyond c2_max",
                   (long)cmd.torque_cmd);
    }
}

static void read_frame(fuzz_in_t *in, uint8_t sel, can_frame_t *f)
{
    memset(f, 0, sizeof *f);
    if (sel < N_DBC_IDS) {
        f->id = k_ids[sel];
    } else {
        f->id = fuzz_u8(in);
        f->id |= (uint32_t)fuzz_u8(in) << 8;
    }
    f->dlc = (uint8_t)(fuzz_u8(in) & 0x0Fu);
    for (unsigned i = 0u; i < 8u; i++) {
        f->data[i] = fuzz_u8(in);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size, 0u};
    if (size == 0u) {
        return 0;
    }
    rig_init(fuzz_u8(&in));
    uint32_t prev[N_COUNTERS], now[N_COUNTERS];
    counters(&g.app, prev);
    while (fuzz_more(&in)) {
        const uint8_t op = fuzz_u8(&in);
        const uint8_t kind = (uint8_t)(op >> 5);
        const uint8_t sel = (uint8_t)(op & 0x1Fu);
        can_frame_t f;
        switch (kind) {
        case 0:
        case 1:
            rig_step();
            break;
        case 2:
        case 3:
            read_frame(&in, sel, &f);
            if (kind == 3) {
                f.data[E2E_CRC_BYTE] = frame_crc(f.data, f.id & 0xFFFFu);
            }
            direct_checks(&f);
            rig_rx(&f);
            break;
        case 4: {
            struct iwip_sim_encoder_t m = {(int32_t)fuzz_u32(&in), (uint16_t)g.steps, (uint8_t)(sel & 0x0Fu),
                                           0u, 0u};
            f.id = IWIP_SIM_ENCODER_FRAME_ID;
            f.dlc = IWIP_SIM_ENCODER_LENGTH;
            memset(f.data, 0, sizeof f.data);
            (void)iwip_sim_encoder_pack(f.data, &m, sizeof f.data);
            e2e_protect(f.data, IWIP_SIM_ENCODER_FRAME_ID, &g.enc_alive);
            direct_checks(&f);
            rig_rx(&f);
            break;
        }
        case 5:
            f.id = IWIP_SIM_MOTOR_STATUS_FRAME_ID;
            f.dlc = IWIP_SIM_MOTOR_STATUS_LENGTH;
            for (unsigned i = 0u; i < 8u; i++) {
                f.data[i] = fuzz_u8(&in);
            }
            e2e_protect(f.data, IWIP_SIM_MOTOR_STATUS_FRAME_ID, &g.mot_alive);
            direct_checks(&f);
            rig_rx(&f);
            break;
        case 6: {
            read_frame(&in, sel, &f);
            const int rc = can_port_send(&g.sim, &f);
            FUZZ_CHECK((rc == IWIP_OK) == (f.dlc <= 8u && f.id <= CAN_PORT_SFF_MASK),
                       "loopback send %d for id %x dlc %u", rc, (unsigned)f.id, f.dlc);
            const uint32_t syncs_before = g.app.n.sync, bad_before = g.app.n.sync_bad;
            const uint32_t control_before = g.app.n.control;
            const unsigned syncs = app_poll(&g.app);
            /* a reset the app accepted (a refused one does not count) */
            if (rc == IWIP_OK && f.id == IWIP_TOOL_FW_CONTROL_FRAME_ID && f.data[0] == 1u &&
                g.app.n.control != control_before) {
                g.reset_seen = 1u;
            }
            /* every SYNC it took is counted; a refused one is a step only when
             * it is adopted as a new sequence's first (its predecessor was
             * refused too: app_rx.c rx_sync), so the steps lie between the
             * SYNCs accepted outright and all the SYNCs received */
            const uint32_t got = g.app.n.sync - syncs_before;
            const uint32_t bad = g.app.n.sync_bad - bad_before;
            FUZZ_CHECK(syncs >= got - bad && syncs <= got,
                       "app_poll returned %u for %u SYNCs, %u refused", syncs, (unsigned)got,
                       (unsigned)bad);
            break;
        }
        default:
            memset(&f, 0, sizeof f);
            if (sel & 1u) {
                f.id = IWIP_SYNC_FRAME_ID;
                f.dlc = IWIP_SYNC_LENGTH;
                f.data[0] = fuzz_u8(&in);
                f.data[1] = fuzz_u8(&in);
            } else {
                const uint8_t command = fuzz_u8(&in);
                const uint16_t fs = (uint16_t)(fuzz_u8(&in) | ((unsigned)fuzz_u8(&in) << 8));
                msg_fwctl_pack(&f, command, fs, &g.ctl_alive);
            }
            direct_checks(&f);
            rig_rx(&f);
            break;
        }
        counters(&g.app, now);
        for (unsigned i = 0u; i < N_COUNTERS; i++) {
            FUZZ_CHECK(now[i] >= prev[i], "counter %u went from %u to %u", i, (unsigned)prev[i],
                       (unsigned)now[i]);
        }
        memcpy(prev, now, sizeof prev);
    }
    return 0;
}
