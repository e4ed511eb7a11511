/* test_app.c - the firmware app's 5 ms step against the loopback port: a fake
 * simulator drives it frame by frame (the step count is the clock). */
#include <math.h>
#include <string.h>

#include "../../firmware/app/app.h"
#include "../../firmware/app/law_f32.h"
#include "../../firmware/app/law_q31.h"
#include "../../firmware/core/ctrl_q31_cfg.h"
#include "../../firmware/core/iwip_err.h"
#include "../../firmware/port/linux-socketcan/can_socketcan.h"
#include "../../firmware/port/loopback/can_loopback.h"
#include "../../firmware/protocol/e2e.h"
#include "../../firmware/protocol/gen/iwip.h"
#include "../../firmware/protocol/iwip_msg.h"
#include "fixture.h"
#include "suites.h"

enum { LAW_F32 = 0, LAW_Q31 = 1, LAW_FAKE = 2 };

typedef struct {
    can_loopback_t bus;
    can_port_t sim;     /* the test's end */
    app_t app;
    ctrl_f32_t ctrl;
    ctrl_q31_t q31;
    uint8_t enc_alive, mot_alive, ctl_alive;
    uint16_t k;
    int kind;
} rig_t;

static rig_t g;

/* a fake law: returns g_fake_c2 (as its torque and, in torque mode, its
 * command), counts its calls, keeps its last input */
static int32_t g_fake_c2;
static uint8_t g_fake_mode = 1u;
static unsigned g_fake_steps, g_fake_resets, g_fake_fresh;
static law_in_t g_fake_in;
static uint8_t g_drive_mode = 1u; /* the DriveMode the fake drive reports */
static void fake_reset(void *self, int32_t theta)
{
    (void)self;
    (void)theta;
    g_fake_resets++;
}
static void fake_step(void *self, const law_in_t *in, law_out_t *out)
{
    (void)self;
    g_fake_steps++;
    g_fake_fresh += in->theta_fresh ? 1u : 0u;
    g_fake_in = *in;
    out->c2 = g_fake_c2;
    out->cmd = g_fake_c2;
    out->mode = g_fake_mode;
}
static uint8_t fake_telemetry(const void *self, msg_tlm_t *t)
{
    (void)self;
    memset(t, 0, sizeof *t);
    return 1u; /* always past t0 */
}
static const law_ops_t k_fake_ops = {fake_reset, fake_step, fake_telemetry};

/* the paper calibration (fixture.h) */
static void rig_ctrl_cfg(ctrl_f32_cfg_t *c)
{
    fixture_ctrl_cfg(c);
}

/* kind: LAW_*; tweak may change the app config (the paper calibration's) and
 * inertia_scale the controller's model inertia (1 = the rig's). */
static void rig_init_ex(int kind, void (*tweak)(app_cfg_t *), float inertia_scale)
{
    memset(&g, 0, sizeof g);
    g.kind = kind;
    g_drive_mode = 1u;
    g_fake_c2 = 0;
    g_fake_mode = 1u;
    g_fake_steps = g_fake_resets = g_fake_fresh = 0u;
    memset(&g_fake_in, 0, sizeof g_fake_in);
    can_loopback_init(&g.bus);
    g.sim = can_loopback_port(&g.bus.a);
    app_cfg_t cfg;
    fixture_app_cfg(&cfg);
    ctrl_f32_cfg_t c;
    rig_ctrl_cfg(&c);
    c.inertia *= inertia_scale;
    law_t law;
    if (kind == LAW_F32) {
        ck_assert_int_eq(law_f32_init(&law, &g.ctrl, &c), IWIP_OK);
    } else if (kind == LAW_Q31) {
        ctrl_q31_cfg_t q;
        ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &c), IWIP_OK);
        ck_assert_int_eq(law_q31_init(&law, &g.q31, &q), IWIP_OK);
    } else {
        law.ops = &k_fake_ops;
        law.self = NULL;
    }
    if (tweak != NULL) {
        tweak(&cfg);
    }
    ck_assert_int_eq(app_init(&g.app, &cfg, law, can_loopback_port(&g.bus.b)), IWIP_OK);
    can_frame_t f; /* drop the boot-up heartbeat */
    while (can_port_recv(&g.sim, &f) == IWIP_OK) {
    }
}

static void rig_init(void)
{
    rig_init_ex(LAW_F32, NULL, 1.0f);
}

static void send(const can_frame_t *f)
{
    ck_assert_int_eq(can_port_send(&g.sim, f), IWIP_OK);
}

static int32_t raw(float theta)
{
    return (int32_t)lrintf(theta * 1e8f);
}

static can_frame_t encoder_frame_raw(int32_t theta, uint16_t enc_sync, uint8_t status)
{
    struct iwip_sim_encoder_t m = {theta, enc_sync, status, 0u, 0u};
    can_frame_t f = {IWIP_SIM_ENCODER_FRAME_ID, 8u, {0}};
    iwip_sim_encoder_pack(f.data, &m, 8u);
    e2e_protect(f.data, IWIP_SIM_ENCODER_FRAME_ID, &g.enc_alive);
    return f;
}

static can_frame_t encoder_frame(float theta)
{
    return encoder_frame_raw(raw(theta), g.k, 1u);
}

static void send_motor(int32_t wheel_speed)
{
    struct iwip_sim_motor_status_t m;
    memset(&m, 0, sizeof m);
    m.wheel_speed = wheel_speed;
    m.motor_status_bits = 1u;
    m.drive_mode = g_drive_mode;
    can_frame_t f = {IWIP_SIM_MOTOR_STATUS_FRAME_ID, 8u, {0}};
    iwip_sim_motor_status_pack(f.data, &m, 8u);
    e2e_protect(f.data, IWIP_SIM_MOTOR_STATUS_FRAME_ID, &g.mot_alive);
    send(&f);
}

/* TOOL_FwControl reset as a tool sends it: E2E protected, FwCtlSync the last
 * SYNC it saw (the step just done, g.k - 1) */
static void send_reset(void)
{
    can_frame_t r;
    msg_fwctl_pack(&r, 1u, (uint16_t)(g.k - 1u), &g.ctl_alive);
    send(&r);
}

static void sync_frame(void)
{
    struct iwip_sync_t m = {g.k};
    can_frame_t f = {IWIP_SYNC_FRAME_ID, 2u, {0}};
    iwip_sync_pack(f.data, &m, 8u);
    send(&f);
}

/* What the app sent in one period. */
typedef struct {
    struct iwip_fw_motor_cmd_t cmd;
    uint8_t state;
    uint16_t faults;
    int n_emcy;
    struct iwip_fw_emcy_t emcy;
    int hb; /* NMT state of a heartbeat sent this period, -1 none */
    int emcy_after_cmd; /* the EMCY came after the period's command frame */
    int n_info;         /* FW_CalibInfo frames this period */
    int info_after_hb;  /* ... sent after that period's heartbeat */
    struct iwip_fw_calib_info_t info;
} obs_t;

/* One lockstep period after the caller has sent its frames for it (encoder,
 * motor, control): SYNC, app_poll, app_step; returns what the app sent. */
static obs_t collect(void);
static obs_t step_now(void)
{
    sync_frame();
    ck_assert_uint_eq(app_poll(&g.app), 1u); /* one SYNC seen; app_poll never steps */
    app_step(&g.app);
    g.k++;
    return collect();
}

/* What the app sent since the last call (one step's frames). */
static obs_t collect(void)
{
    obs_t o;
    memset(&o, 0, sizeof o);
    memset(&o.cmd, 0xFF, sizeof o.cmd);
    o.hb = -1;
    can_frame_t f;
    int ncmd = 0, nstate = 0;
    while (can_port_recv(&g.sim, &f) == IWIP_OK) {
        if (f.id == IWIP_FW_MOTOR_CMD_FRAME_ID) {
            ck_assert_int_eq(iwip_fw_motor_cmd_unpack(&o.cmd, f.data, f.dlc), 0);
            if (o.cmd.cmd_mode == 0u) {
                /* drive off carries no value: the value's bytes are 0 */
                ck_assert_uint_eq((unsigned)(f.data[0] | f.data[1] | f.data[2] | f.data[3]), 0u);
                o.cmd.torque_cmd = 0;
            }
            ncmd++;
        } else if (f.id == IWIP_FW_TLM_STATE_FRAME_ID) {
            struct iwip_fw_tlm_state_t t;
            ck_assert_int_eq(iwip_fw_tlm_state_unpack(&t, f.data, f.dlc), 0);
            o.state = t.tlm_fw_state;
            o.faults = t.tlm_faults;
            nstate++;
        } else if (f.id == IWIP_FW_EMCY_FRAME_ID) {
            ck_assert_int_eq(iwip_fw_emcy_unpack(&o.emcy, f.data, f.dlc), 0);
            o.n_emcy++;
            o.emcy_after_cmd = (ncmd == 1);
        } else if (f.id == IWIP_FW_HEARTBEAT_FRAME_ID) {
            ck_assert_int_eq(o.hb, -1); /* at most one heartbeat per step */
            o.hb = f.data[0];
        } else if (f.id == IWIP_FW_CALIB_INFO_FRAME_ID) {
            ck_assert_int_eq(iwip_fw_calib_info_unpack(&o.info, f.data, f.dlc), 0);
            o.n_info++;
            o.info_after_hb = (o.hb >= 0);
        }
    }
    ck_assert_int_eq(ncmd, 1); /* exactly one command per step */
    ck_assert_int_eq(nstate, 1);
    return o;
}

/* One lockstep period; returns the command frame the app sent (and drains the rest). */
static struct iwip_fw_motor_cmd_t period(int with_encoder, float theta, uint8_t *tlm_state)
{
    if (with_encoder) {
        const can_frame_t e = encoder_frame(theta);
        send(&e);
    }
    const obs_t o = step_now();
    if (tlm_state != NULL) {
        *tlm_state = o.state;
    }
    return o.cmd;
}

/* run until RUN with a constant angle (warm-up t0 = 50 ms = 10 periods) */
static void run_to_run(float theta)
{
    uint8_t st = 0;
    for (int i = 0; i < 30; i++) {
        period(1, theta, &st);
    }
    ck_assert_uint_eq(st, APP_RUN);
}

/* the angle the law consumed in its last step equals its own prediction z0
 * (the fresh == 0 path) */
static int law_predicted(void)
{
    if (g.kind == LAW_F32) {
        const ctrl_f32_tlm_t *t = ctrl_f32_telemetry(&g.ctrl);
        return t->y == t->z[0];
    }
    const ctrl_q31_tlm_t *t = ctrl_q31_telemetry(&g.q31);
    return t->y == t->z[0];
}

static void assert_safe(const obs_t *o, uint16_t flags, uint16_t code)
{
    ck_assert_uint_eq(o->state, APP_FAULT);
    ck_assert_uint_eq(o->cmd.cmd_mode, 0u);
    ck_assert_int_eq(o->cmd.torque_cmd, 0);
    ck_assert_int_eq(o->n_emcy, 1);
    ck_assert(o->emcy_after_cmd); /* the zero command is not delayed by the EMCY */
    ck_assert_uint_eq(o->emcy.emcy_error_code, code);
    ck_assert_uint_eq(o->emcy.emcy_fault_flags, flags);
    ck_assert_uint_eq(o->emcy.emcy_sync, (uint16_t)(g.k - 1u));
    ck_assert_int_eq(o->hb, NMT_STOPPED);
    ck_assert_uint_eq(o->faults, flags);
    ck_assert_uint_eq(g.app.faults, flags);
    ck_assert_int_eq(g.app.safe_state_step, (int64_t)g.app.n.steps - 1);
    ck_assert_uint_eq(g.app.n.fault_entries, 1u);
}

START_TEST(test_state_machine_and_one_command_per_step)
{
    rig_init();
    uint8_t st = 0xFF;
    /* no encoder yet: INIT, torque off, and no fault however long it lasts */
    struct iwip_fw_motor_cmd_t c = period(0, 0.0f, &st);
    ck_assert_uint_eq(c.cmd_mode, 0u);
    ck_assert_int_eq(c.torque_cmd, 0);
    ck_assert_uint_eq(st, APP_INIT);
    ck_assert_uint_eq(c.cmd_sync, 0u);
    for (int i = 0; i < 10; i++) {
        c = period(0, 0.0f, &st);
    }
    ck_assert_uint_eq(st, APP_INIT);
    ck_assert_uint_eq(g.app.n.enc_missing, 0u); /* INIT waits, it does not miss */
    ck_assert_int_eq(g.app.safe_state_step, -1);
    ck_assert_uint_eq(g.app.fault_cause, 0u);
    /* first sample: warm-up (t <= t0 = 50 ms), torque still 0 but mode on */
    c = period(1, 0.035f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);
    ck_assert_int_eq(c.torque_cmd, 0);
    ck_assert_uint_eq(c.cmd_mode, 1u);
    for (int i = 0; i < 20; i++) {
        c = period(1, 0.035f, &st);
    }
    ck_assert_uint_eq(st, APP_RUN);
    ck_assert_int_ne(c.torque_cmd, 0);
    ck_assert_uint_eq(c.cmd_sync, (unsigned)(g.k - 1u) & 0xFFFu);
    ck_assert_uint_eq(g.app.n.enc_missing, 0u);
}
END_TEST

START_TEST(test_encoder_silence_faults_after_three_periods)
{
    rig_init();
    uint8_t st = 0;
    for (int i = 0; i < 30; i++) {
        period(1, 0.03f, &st);
    }
    ck_assert_uint_eq(st, APP_RUN);
    /* up to enc_timeout = 3 missing samples: prediction, still running */
    for (int i = 0; i < 3; i++) {
        struct iwip_fw_motor_cmd_t c = period(0, 0.0f, &st);
        ck_assert_uint_eq(st, APP_RUN);
        ck_assert_uint_eq(c.cmd_mode, 1u);
    }
    /* the fourth missing period: safe state, torque off, latched */
    struct iwip_fw_motor_cmd_t c = period(0, 0.0f, &st);
    ck_assert_uint_eq(st, APP_FAULT);
    ck_assert_uint_eq(c.cmd_mode, 0u);
    ck_assert_int_eq(c.torque_cmd, 0);
    c = period(1, 0.03f, &st); /* samples return: still latched */
    ck_assert_uint_eq(st, APP_FAULT);
    ck_assert_int_eq(c.torque_cmd, 0);
    /* explicit reset command -> INIT -> WARMUP on the next sample */
    send_reset();
    period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);
}
END_TEST

/* gap of _i + 2 = N-1, N, N+1 missing periods (N = enc_timeout = 3), both
 * cores: N-1 and N are bridged by prediction, N+1 is the safe state at
 * exactly the (N+1)-th missing step. */
static void gap_test(int kind, int gap)
{
    rig_init_ex(kind, NULL, 1.0f);
    const uint16_t N = g.app.cfg.enc_timeout;
    ck_assert_uint_eq(N, 3u);
    run_to_run(0.03f);
    ck_assert(!law_predicted());
    for (int i = 1; i <= gap; i++) {
        const obs_t o = step_now();
        if (i <= (int)N) {
            ck_assert_uint_eq(o.state, APP_RUN);
            ck_assert_uint_eq(o.cmd.cmd_mode, 1u);
            ck_assert_int_ne(o.cmd.torque_cmd, 0);
            ck_assert_int_eq(o.n_emcy, 0);
            ck_assert(law_predicted());
            ck_assert_uint_eq(g.app.n.enc_stale, (unsigned)i);
        } else {
            assert_safe(&o, APP_FAULT_ENC_STALE, 0x8100u);
            ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_ENC_STALE);
        }
    }
    ck_assert_uint_eq(g.app.n.enc_missing, (unsigned)gap);
    ck_assert_uint_eq(g.app.n.enc_stale_max, (unsigned)gap);
    /* the samples return */
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    const obs_t o = step_now();
    if (gap <= (int)N) {
        ck_assert_uint_eq(o.state, APP_RUN);
        ck_assert(!law_predicted());
        ck_assert_uint_eq(g.app.n.enc_stale, 0u);
        ck_assert_uint_eq(g.app.n.fault_entries, 0u);
        ck_assert_int_eq(g.app.safe_state_step, -1);
    } else {
        ck_assert_uint_eq(o.state, APP_FAULT); /* latched */
        ck_assert_int_eq(o.cmd.torque_cmd, 0);
        ck_assert_int_eq(o.n_emcy, 0);         /* one EMCY per fault entry */
    }
}

START_TEST(test_gap_n_minus_1_n_n_plus_1)
{
    /* _i: 0..5 = {f32, q31} x {N-1, N, N+1} */
    gap_test(_i / 3 == 0 ? LAW_F32 : LAW_Q31, 2 + _i % 3);
}
END_TEST

START_TEST(test_heartbeat_stopped_then_periodic)
{
    rig_init();
    run_to_run(0.03f);
    for (int i = 0; i < 4; i++) {
        (void)step_now();
    }
    ck_assert_uint_eq(g.app.state, APP_FAULT);
    /* periodic heartbeats keep saying stopped, every heartbeat_steps = 20
     * counted from the immediate one of the fault step */
    int n_hb = 0;
    for (int i = 1; i <= 40; i++) {
        const obs_t o = step_now();
        if (o.hb >= 0) {
            ck_assert_int_eq(o.hb, NMT_STOPPED);
            ck_assert_int_eq(i % 20, 0);
            n_hb++;
        }
        ck_assert_int_eq(o.n_emcy, 0);
    }
    ck_assert_int_eq(n_hb, 2);
}
END_TEST

/* every periodic heartbeat is followed by one FW_CalibInfo entry, in turn:
 * the calibration's CVN and model as the calibration gives them */
START_TEST(test_calib_info_after_each_heartbeat)
{
    rig_init();
    app_cfg_t want;
    fixture_app_cfg(&want);
    ck_assert_uint_eq(want.info.cvn, calib_cvn(fixture_paper()));
    ck_assert_int_eq(want.info.mlg, 354900000000LL);          /* 0.3549 N m in 1e-12 */
    ck_assert_int_eq(want.info.inertia, 4572000000LL);        /* 4.572e-3 kg m^2 */
    ck_assert_int_eq(want.info.wheel_inertia, 24950000LL);    /* 2.495e-5 kg m^2 */
    ck_assert_int_eq(want.info.amplitude, 87266462600LL);     /* 5 deg = 0.08726646260 rad */
    int seen[MSG_CALIB_INFO_ENTRIES] = {0};
    int n_hb = 0;
    for (int i = 0; i < 200; i++) {
        const can_frame_t e = encoder_frame(0.03f);
        send(&e);
        const obs_t o = step_now();
        ck_assert_int_eq(o.n_info, o.hb >= 0 ? 1 : 0);
        if (o.n_info == 0) {
            continue;
        }
        ck_assert(o.info_after_hb);
        const unsigned idx = o.info.calib_index;
        ck_assert_uint_eq(idx, (unsigned)(n_hb % (int)MSG_CALIB_INFO_ENTRIES));
        const int64_t v[MSG_CALIB_INFO_ENTRIES] = {0, o.info.calib_mlg, o.info.calib_inertia,
                                                   o.info.calib_wheel_inertia,
                                                   o.info.calib_ref_amplitude};
        const int64_t w[MSG_CALIB_INFO_ENTRIES] = {0, want.info.mlg, want.info.inertia,
                                                   want.info.wheel_inertia, want.info.amplitude};
        if (idx == 0u) {
            ck_assert_uint_eq(o.info.calib_cvn, want.info.cvn);
        } else {
            ck_assert_int_eq(v[idx], w[idx]);
        }
        seen[idx]++;
        n_hb++;
    }
    ck_assert_int_eq(n_hb, 10);
    for (unsigned k = 0; k < MSG_CALIB_INFO_ENTRIES; k++) {
        ck_assert_int_eq(seen[k], 2);
    }
}
END_TEST

START_TEST(test_invalid_samples_fault_as_sensor)
{
    /* out-of-range samples arrive (E2E fine): N predicted, then ENC_INVALID */
    rig_init();
    run_to_run(0.03f);
    for (int i = 1; i <= 4; i++) {
        const can_frame_t e = encoder_frame(1.6f); /* > pi/2 */
        send(&e);
        const obs_t o = step_now();
        if (i <= 3) {
            ck_assert_uint_eq(o.state, APP_RUN);
            ck_assert(law_predicted());
        } else {
            assert_safe(&o, APP_FAULT_ENC_INVALID, 0x7300u);
            ck_assert_uint_eq(o.emcy.emcy_error_register, 0x21u);
        }
    }
    ck_assert_uint_eq(g.app.n.enc_range, 4u);
    ck_assert_uint_eq(g.app.n.enc_missing, 4u);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_ENC_INVALID);
}
END_TEST

START_TEST(test_recovery_only_by_reset_with_fresh_sample)
{
    rig_init();
    run_to_run(0.03f);
    for (int i = 0; i < 4; i++) {
        (void)step_now();
    }
    ck_assert_uint_eq(g.app.state, APP_FAULT);
    const int64_t at = g.app.safe_state_step;
    /* samples return, no reset: latched */
    for (int i = 0; i < 10; i++) {
        ck_assert_uint_eq(period(1, 0.03f, NULL).torque_cmd, 0);
        ck_assert_uint_eq(g.app.state, APP_FAULT);
    }
    /* reset without a sample in its period: refused */
    send_reset();
    obs_t o = step_now();
    ck_assert_uint_eq(o.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 1u);
    /* reset with an implausible sample: refused */
    can_frame_t e = encoder_frame(2.0f);
    send(&e);
    send_reset();
    o = step_now();
    ck_assert_uint_eq(o.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 2u);
    /* reset with a sample two periods off (EncSync mismatch): refused */
    e = encoder_frame_raw(raw(0.03f), (uint16_t)(g.k - 2u), 1u);
    send(&e);
    send_reset();
    o = step_now();
    ck_assert_uint_eq(o.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 3u);
    ck_assert_uint_eq(g.app.faults, APP_FAULT_ENC_STALE);
    /* the reset request does not linger: a good sample next period alone is not enough */
    ck_assert_uint_eq(period(1, 0.03f, NULL).cmd_mode, 0u);
    ck_assert_uint_eq(g.app.state, APP_FAULT);
    /* reset with a usable sample: INIT -> WARMUP in the same step, law restarted */
    e = encoder_frame(0.03f);
    send(&e);
    send_reset();
    o = step_now();
    ck_assert_uint_eq(o.state, APP_WARMUP);
    ck_assert_uint_eq(o.faults, 0u);
    ck_assert_uint_eq(o.cmd.cmd_mode, 1u);
    ck_assert_int_eq(o.cmd.torque_cmd, 0); /* u = 0 until t0 again */
    ck_assert_uint_eq(g.app.n.resets, 1u);
    ck_assert_uint_eq(g.ctrl.k, 1u);       /* the core restarted at t = 0 */
    /* history kept */
    ck_assert_int_eq(g.app.safe_state_step, at);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_ENC_STALE);
    uint8_t st = 0;
    int hb_op = 0;
    for (int i = 0; i < 25; i++) {
        const obs_t p = (send(&e), e = encoder_frame(0.03f), send(&e), step_now());
        st = p.state;
        hb_op |= (p.hb == NMT_OPERATIONAL);
    }
    ck_assert_uint_eq(st, APP_RUN);
    ck_assert(hb_op);
}
END_TEST

/* the error counters as an array, to check "exactly this one moved" */
static void snap(uint32_t v[12])
{
    const app_counters_t *n = &g.app.n;
    const uint32_t s[12] = {n->bad_dlc, n->bad_crc, n->repeated, n->wrong_seq, n->lost,
                            n->enc_invalid, n->enc_range, n->enc_jump, n->enc_sync_mismatch,
                            n->enc_missing, n->unknown, n->fault_entries};
    memcpy(v, s, sizeof s);
}
enum { C_DLC, C_CRC, C_REP, C_SEQ, C_LOST, C_INV, C_RANGE, C_JUMP, C_SYNC, C_MISS, C_UNK, C_FAULT };

/* each position of want is the expected increase of that counter */
static void expect_delta(const uint32_t before[12], const uint32_t want[12], const char *what)
{
    uint32_t now[12];
    snap(now);
    for (int i = 0; i < 12; i++) {
        ck_assert_msg(now[i] - before[i] == want[i], "%s: counter %d moved by %u, expected %u",
                      what, i, now[i] - before[i], want[i]);
    }
}

/* Issue 14: the jump bound is per period, not per frame.  Ten frames in one
 * period, each 0.045 rad beyond the last (bound 0.05 rad per period): only the
 * first is within one period of the last used sample, so the angle the step
 * uses moves by 0.045 rad, not 0.45; and a sample refused for its EncSync is
 * not a reference for the next one. */
START_TEST(test_jump_bound_is_per_period)
{
    rig_init();
    run_to_run(0.03f);
    const int32_t th = raw(0.03f);
    const uint32_t j0 = g.app.n.enc_jump;
    for (int i = 1; i <= 10; i++) {
        const can_frame_t f = encoder_frame_raw(th + i * 4500000, g.k, 1u);
        send(&f);
        (void)app_poll(&g.app);
    }
    (void)step_now();
    ck_assert_uint_eq(g.app.n.enc_jump - j0, 9u);
    ck_assert_int_eq(g.app.ref_theta, th + 4500000); /* the step used the first one */
    ck_assert(!law_predicted());

    /* a sample two periods off in EncSync (refused) at +0.049 rad, then one at
     * +0.049 rad beyond that in the next period: 0.098 rad from the last used
     * sample over two periods (bound 0.1) is accepted, but the refused sample
     * did not become the reference */
    const int32_t used = g.app.ref_theta;
    can_frame_t f = encoder_frame_raw(used + 4900000, (uint16_t)(g.k - 2u), 1u);
    send(&f);
    (void)step_now();
    ck_assert_int_eq(g.app.ref_theta, used);
    ck_assert(law_predicted());
    f = encoder_frame_raw(used + 4900000 + 5100001, g.k, 1u); /* 0.10000001 over 2 periods */
    send(&f);
    (void)step_now();
    ck_assert_int_eq(g.app.ref_theta, used); /* refused: beyond 2 x 0.05 */
    ck_assert(law_predicted());
}
END_TEST

/* Issue 14: a flood is a fault of its own.  64 frames for the firmware in a
 * period are within the bound; 65 in one period are counted (a stalled loop's
 * backlog looks like that once); 65 in two periods in a row are a BUS_FLOOD:
 * the safe state with EMCY 0x8110 (CAN overrun) in that step. */
static obs_t flood_period(unsigned extra)
{
    const can_frame_t junk = {0x7FFu, 0u, {0}};
    for (unsigned i = 0; i < extra; i++) {
        send(&junk);
        (void)app_poll(&g.app); /* through app_rx as they come (the ring is short) */
    }
    const can_frame_t f = encoder_frame(0.03f);
    send(&f);
    return step_now(); /* + the encoder frame + the SYNC */
}

START_TEST(test_bus_flood_is_a_fault)
{
    rig_init();
    run_to_run(0.03f);
    obs_t o = flood_period(APP_RX_MAX_PER_PERIOD - 2u); /* 64 */
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(g.app.n.rx_flood, 0u);
    o = flood_period(APP_RX_MAX_PER_PERIOD - 1u); /* 65, once */
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(g.app.n.rx_flood, 1u);
    o = flood_period(0u);
    ck_assert_uint_eq(o.state, APP_RUN);
    o = flood_period(APP_RX_MAX_PER_PERIOD - 1u);
    ck_assert_uint_eq(o.state, APP_RUN);
    o = flood_period(APP_RX_MAX_PER_PERIOD - 1u); /* the second in a row */
    assert_safe(&o, APP_FAULT_BUS_FLOOD, 0x8110u);
    ck_assert_uint_eq(g.app.n.rx_flood, 3u);
}
END_TEST

START_TEST(test_each_rx_event_counted_once)
{
    rig_init();
    run_to_run(0.03f);
    uint32_t b[12], w[12];
    can_frame_t f;
    const int32_t th = raw(0.03f);

    /* corrupt CRC: rejected, the period is missing; the next good frame shows
     * the gap in the alive counter (lost) */
    snap(b);
    f = encoder_frame(0.03f);
    f.data[0] ^= 0x01u;
    send(&f);
    (void)step_now();
    f = encoder_frame(0.03f);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_CRC] = 1u;
    w[C_MISS] = 1u;
    w[C_LOST] = 1u;
    expect_delta(b, w, "crc");

    /* repeated counter: the duplicate is rejected, the period has its sample */
    snap(b);
    f = encoder_frame(0.03f);
    send(&f);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_REP] = 1u;
    expect_delta(b, w, "repeated");

    /* counter gap of 2 (one frame lost): accepted, counted as lost */
    snap(b);
    g.enc_alive = (uint8_t)((g.enc_alive + 1u) & 0x0Fu);
    f = encoder_frame(0.03f);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_LOST] = 1u;
    expect_delta(b, w, "lost");

    /* counter jump beyond max_delta: rejected once, then re-synchronised */
    snap(b);
    g.enc_alive = (uint8_t)((g.enc_alive + 7u) & 0x0Fu);
    f = encoder_frame(0.03f);
    send(&f);
    (void)step_now();
    f = encoder_frame(0.03f); /* the sender continues from the jumped counter */
    send(&f);
    (void)step_now();
    ck_assert(!law_predicted());
    memset(w, 0, sizeof w);
    w[C_SEQ] = 1u;
    w[C_MISS] = 1u;
    expect_delta(b, w, "wrong sequence");

    /* wrong DLC */
    snap(b);
    f = encoder_frame(0.03f);
    f.dlc = 6u;
    send(&f);
    (void)step_now();
    f = encoder_frame(0.03f);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_DLC] = 1u;
    w[C_MISS] = 1u;
    w[C_LOST] = 1u;
    expect_delta(b, w, "dlc");

    /* EncStatus "not valid" */
    snap(b);
    f = encoder_frame_raw(th, g.k, 0u);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_INV] = 1u;
    w[C_MISS] = 1u;
    expect_delta(b, w, "invalid status");

    /* out of range: |theta| > pi/2, both signs, and exactly pi/2 accepted */
    snap(b);
    f = encoder_frame_raw(-157079634, g.k, 1u);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_RANGE] = 1u;
    w[C_MISS] = 1u;
    expect_delta(b, w, "range");
    ck_assert_uint_eq(g.app.n.enc_jump, 0u);

    /* implausible jump: bound 0.05 rad per period since the last accepted
     * sample, which was three periods ago now (two rejected since): 0.15 rad */
    snap(b);
    f = encoder_frame_raw(th + 15000001, g.k, 1u);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_JUMP] = 1u;
    w[C_MISS] = 1u;
    expect_delta(b, w, "jump");
    snap(b);
    f = encoder_frame_raw(th + 20000000, g.k, 1u); /* 4 periods: exactly at the bound */
    send(&f);
    (void)step_now();
    ck_assert(!law_predicted());
    memset(w, 0, sizeof w);
    expect_delta(b, w, "jump at the bound");
    snap(b);
    f = encoder_frame_raw(th + 20000000 - 5000001, g.k, 1u); /* one period: just above */
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_JUMP] = 1u;
    w[C_MISS] = 1u;
    expect_delta(b, w, "jump above the bound");
    const int32_t back[] = {th + 10000000, th + 5000000, th}; /* each at its bound */
    for (int i = 0; i < 3; i++) {
        f = encoder_frame_raw(back[i], g.k, 1u);
        send(&f);
        (void)step_now();
        ck_assert(!law_predicted());
    }
    ck_assert_uint_eq(g.app.n.enc_jump, 2u);

    /* EncSync two periods late and early: not used, counted */
    snap(b);
    f = encoder_frame_raw(th, (uint16_t)(g.k - 2u), 1u);
    send(&f);
    (void)step_now();
    ck_assert(law_predicted());
    f = encoder_frame_raw(th, (uint16_t)(g.k + 2u), 1u);
    send(&f);
    (void)step_now();
    ck_assert(law_predicted());
    memset(w, 0, sizeof w);
    w[C_SYNC] = 2u;
    w[C_MISS] = 2u;
    expect_delta(b, w, "enc sync");
    /* one period late or early (a sample straddling the tick): used, counted as skew */
    snap(b);
    const uint32_t skew0 = g.app.n.enc_sync_skew;
    f = encoder_frame_raw(th, (uint16_t)(g.k - 1u), 1u);
    send(&f);
    (void)step_now();
    ck_assert(!law_predicted());
    f = encoder_frame_raw(th, (uint16_t)(g.k + 1u), 1u);
    send(&f);
    (void)step_now();
    ck_assert(!law_predicted());
    ck_assert_uint_eq(g.app.n.enc_sync_skew - skew0, 2u);
    memset(w, 0, sizeof w);
    expect_delta(b, w, "enc sync skew");

    /* unknown id */
    snap(b);
    const can_frame_t unknown = {0x123u, 2u, {1, 2}};
    send(&unknown);
    f = encoder_frame(0.03f);
    send(&f);
    (void)step_now();
    memset(w, 0, sizeof w);
    w[C_UNK] = 1u;
    expect_delta(b, w, "unknown");
    /* invalid status, range, jump: three unusable periods in a row = N, bridged */
    ck_assert_uint_eq(g.app.state, APP_RUN);
    ck_assert_uint_eq(g.app.n.enc_stale_max, 3u);
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
}
END_TEST

START_TEST(test_bad_frames_counted_and_ignored)
{
    rig_init();
    uint8_t st = 0;
    for (int i = 0; i < 5; i++) {
        period(1, 0.03f, &st);
    }
    const int32_t before = g.app.enc_theta;
    /* 0.04 rad: within the jump bound (0.5 rad before the plausibility check) */
    can_frame_t f = encoder_frame(0.04f);
    f.data[0] ^= 0x01u; /* corrupt: CRC mismatch */
    send(&f);
    f = encoder_frame(0.04f);
    f.dlc = 6u; /* wrong DLC */
    send(&f);
    const can_frame_t unknown = {0x123u, 2u, {1, 2}};
    send(&unknown);
    can_frame_t dup = encoder_frame(0.04f);
    send(&dup);
    send(&dup); /* repeated counter */
    app_poll(&g.app);
    ck_assert_uint_eq(g.app.n.bad_crc, 1u);
    ck_assert_uint_eq(g.app.n.bad_dlc, 1u);
    ck_assert_uint_eq(g.app.n.unknown, 1u);
    ck_assert_uint_eq(g.app.n.repeated, 1u);
    /* only the one good frame was taken */
    ck_assert_int_eq(g.app.enc_theta, 4000000); /* 0.04 rad in 1e-8 rad */
    ck_assert(before != g.app.enc_theta);
}
END_TEST

static void tweak_speed(app_cfg_t *c)
{
    c->wheel_speed_max = 1000000u; /* 2000 rad/s */
}

START_TEST(test_wheel_speed_limit)
{
    /* _i = 0: positive, 1: negative speed */
    const int32_t sgn = _i == 0 ? 1 : -1;
    rig_init_ex(LAW_F32, tweak_speed, 1.0f);
    for (int i = 0; i < 30; i++) {
        send_motor(sgn * 999999);
        (void)period(1, 0.03f, NULL);
    }
    ck_assert_uint_eq(g.app.state, APP_RUN); /* just below the limit: runs */
    send_motor(sgn * 1000000);
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    const obs_t o = step_now();
    assert_safe(&o, APP_FAULT_WHEEL_SPEED, 0x8400u);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_WHEEL_SPEED);
    /* reset refused while the wheel is still at the limit, accepted below */
    send_motor(sgn * 1000000);
    send_reset();
    (void)period(1, 0.03f, NULL);
    ck_assert_uint_eq(g.app.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 1u);
    send_motor(sgn * 10);
    send_reset();
    (void)period(1, 0.03f, NULL);
    ck_assert_uint_eq(g.app.state, APP_WARMUP);
}
END_TEST

START_TEST(test_wheel_speed_off_by_default_and_motor_stale)
{
    /* default: no limit, no motor status needed at all */
    rig_init();
    for (int i = 0; i < 20; i++) {
        send_motor(8388607); /* 16777 rad/s, the signal's maximum */
        (void)period(1, 0.03f, NULL);
    }
    for (int i = 0; i < 100; i++) {
        (void)period(1, 0.03f, NULL);
    }
    ck_assert_uint_eq(g.app.state, APP_RUN);
    /* with the limit on: M = mot_timeout = 10 periods without status are
     * tolerated, the 11th is MOTOR_STALE */
    rig_init_ex(LAW_F32, tweak_speed, 1.0f);
    for (int i = 0; i < 30; i++) {
        send_motor(1000);
        (void)period(1, 0.03f, NULL);
    }
    ck_assert_uint_eq(g.app.state, APP_RUN);
    for (int i = 1; i <= 11; i++) {
        const can_frame_t e = encoder_frame(0.03f);
        send(&e);
        const obs_t o = step_now();
        if (i <= 10) {
            ck_assert_uint_eq(o.state, APP_RUN);
        } else {
            assert_safe(&o, APP_FAULT_MOTOR_STALE, 0x8250u);
        }
    }
    ck_assert_uint_eq(g.app.n.mot_stale_max, 11u);
}
END_TEST

static void tweak_clamp(app_cfg_t *c)
{
    c->cmd_max_raw = 2700000u; /* 0.027 N m */
}

START_TEST(test_torque_clamp_at_the_limit)
{
    rig_init_ex(LAW_FAKE, tweak_clamp, 1.0f);
    const int32_t lim = 2700000;
    const int32_t in[] = {lim, lim + 1, -lim, -lim - 1, 50000000, -50000000, 0, 12345};
    const int32_t out[] = {lim, lim, -lim, -lim, lim, -lim, 0, 12345};
    const uint32_t clamped[] = {0, 1, 1, 2, 3, 4, 4, 4};
    (void)period(1, 0.03f, NULL); /* INIT -> WARMUP: the fake law is past t0 at once */
    for (unsigned i = 0; i < sizeof in / sizeof in[0]; i++) {
        g_fake_c2 = in[i];
        const struct iwip_fw_motor_cmd_t c = period(1, 0.03f, NULL);
        ck_assert_int_eq(c.torque_cmd, out[i]);
        ck_assert_uint_eq(c.cmd_mode, 1u);
        ck_assert_uint_eq(g.app.n.torque_clamped, clamped[i]);
    }
    /* both real cores under the clamp: never beyond it, and it acts */
    for (int kind = LAW_F32; kind <= LAW_Q31; kind++) {
        rig_init_ex(kind, tweak_clamp, 1.0f);
        int32_t peak = 0;
        for (int i = 0; i < 200; i++) {
            const struct iwip_fw_motor_cmd_t c = period(1, 0.06f, NULL);
            const int32_t a = c.torque_cmd < 0 ? -c.torque_cmd : c.torque_cmd;
            peak = a > peak ? a : peak;
        }
        ck_assert_int_eq(peak, lim);
        ck_assert_uint_gt(g.app.n.torque_clamped, 0u);
    }
}
END_TEST

START_TEST(test_law_fault_fake)
{
    /* a law returning garbage: non-finite (INT32_MIN, law_f32's sentinel),
     * int32-saturated, and just beyond / at cmd_absurd_raw */
    const int32_t bad[] = {INT32_MIN, INT32_MAX, 100000001, -100000001};
    for (unsigned i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        rig_init_ex(LAW_FAKE, NULL, 1.0f);
        g_fake_c2 = 100000000; /* exactly 1 N m: still a command */
        (void)period(1, 0.03f, NULL);
        g_fake_c2 = -100000000;
        ck_assert_int_eq(period(1, 0.03f, NULL).torque_cmd, -100000000);
        ck_assert_uint_eq(g.app.state, APP_RUN);
        g_fake_c2 = bad[i];
        const can_frame_t e = encoder_frame(0.03f);
        send(&e);
        const obs_t o = step_now();
        assert_safe(&o, APP_FAULT_LAW, 0x6100u);
        ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_LAW);
        /* the law is not stepped in FAULT; a reset with a sample restarts it */
        const unsigned steps = g_fake_steps;
        (void)period(1, 0.03f, NULL);
        ck_assert_uint_eq(g_fake_steps, steps);
        g_fake_c2 = 7;
        send_reset();
        ck_assert_int_eq(period(1, 0.03f, NULL).torque_cmd, 7);
        ck_assert_uint_eq(g_fake_resets, 2u);
    }
}
END_TEST

START_TEST(test_law_fault_real_cores)
{
    /* float core with a NaN in its configuration once running */
    rig_init();
    run_to_run(0.03f);
    g.ctrl.cfg.inertia = NAN;
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    obs_t o = step_now();
    assert_safe(&o, APP_FAULT_LAW, 0x6100u);
    /* fixed-point core cannot produce a NaN; a model inertia 100x too large
     * makes its command absurd (> 1 N m) within the first periods of RUN */
    rig_init_ex(LAW_Q31, NULL, 100.0f);
    int faulted = 0;
    for (int i = 0; i < 60 && !faulted; i++) {
        const can_frame_t e2 = encoder_frame(0.06f);
        send(&e2);
        o = step_now();
        if (o.state == APP_FAULT) {
            assert_safe(&o, APP_FAULT_LAW, 0x6100u);
            faulted = 1;
        } else {
            const int32_t a = o.cmd.torque_cmd < 0 ? -o.cmd.torque_cmd : o.cmd.torque_cmd;
            ck_assert_int_le(a, 100000000);
        }
    }
    ck_assert(faulted);
}
END_TEST

START_TEST(test_init_rejects)
{
    app_cfg_t cfg;
    static app_t a;
    can_loopback_t lb;
    can_loopback_init(&lb);
    static ctrl_f32_t k;
    ctrl_f32_cfg_t c;
    rig_ctrl_cfg(&c);
    fixture_app_cfg(&cfg);
    law_t law;
    ck_assert_int_eq(law_f32_init(&law, &k, &c), IWIP_OK);
    const app_cfg_t good = cfg;
    ck_assert_int_eq(app_init(&a, &good, law, can_loopback_port(&lb.b)), IWIP_OK);
    cfg.enc_timeout = 0;
    ck_assert_int_eq(app_init(&a, &cfg, law, can_loopback_port(&lb.b)), IWIP_EINVAL);
    cfg = good;
    cfg.wheel_speed_max = 1u;
    cfg.mot_timeout = 0u;
    ck_assert_int_eq(app_init(&a, &cfg, law, can_loopback_port(&lb.b)), IWIP_EINVAL);
    cfg.wheel_speed_max = 0u; /* mot_timeout unused without a speed limit */
    ck_assert_int_eq(app_init(&a, &cfg, law, can_loopback_port(&lb.b)), IWIP_OK);
    cfg = good;
    cfg.cmd_max_raw = (uint32_t)INT32_MAX + 1u;
    ck_assert_int_eq(app_init(&a, &cfg, law, can_loopback_port(&lb.b)), IWIP_EINVAL);
    const law_t unbound = {NULL, NULL};
    ck_assert_int_eq(app_init(&a, &good, unbound, can_loopback_port(&lb.b)), IWIP_EINVAL);
    c.inertia = -1.0f;
    law_t rejected = {NULL, NULL};
    ck_assert_int_eq(law_f32_init(&rejected, &k, &c), IWIP_EINVAL);
    ck_assert_int_eq(app_init(&a, &good, rejected, can_loopback_port(&lb.b)), IWIP_EINVAL);
    /* the paper calibration's [app] keys in the app's raw units (README "Faults") */
    ck_assert_uint_eq(good.enc_timeout, 3u);
    ck_assert_uint_eq(good.heartbeat_steps, 20u);
    ck_assert_uint_eq(good.enc_jump_max, 5000000u);
    ck_assert_uint_eq(good.enc_theta_max, 157079633u);
    ck_assert_uint_eq(good.cmd_max_raw, 0u);
    ck_assert_uint_eq(good.cmd_absurd_raw, 100000000u);
    ck_assert_uint_eq(good.wheel_speed_max, 0u);
    ck_assert_uint_eq(good.mot_timeout, 10u);
}
END_TEST

START_TEST(test_loopback_full_queue)
{
    can_loopback_t lb;
    can_loopback_init(&lb);
    can_port_t a = can_loopback_port(&lb.a), b = can_loopback_port(&lb.b);
    const can_frame_t f = {0x100u, 1u, {7}};
    for (unsigned i = 0; i < CAN_LOOPBACK_DEPTH; i++) {
        ck_assert_int_eq(can_port_send(&a, &f), IWIP_OK);
    }
    ck_assert_int_eq(can_port_send(&a, &f), IWIP_EAGAIN);
    can_port_stats_t st;
    ck_assert_int_eq(can_port_get_stats(&a, &st), IWIP_OK);
    ck_assert_uint_eq(st.tx_dropped, 1u);
    can_frame_t g2;
    unsigned n = 0;
    while (can_port_recv(&b, &g2) == IWIP_OK) {
        n++;
    }
    ck_assert_uint_eq(n, CAN_LOOPBACK_DEPTH);
    const can_frame_t bad = {0x100u, 9u, {0}};
    ck_assert_int_eq(can_port_send(&a, &bad), IWIP_EINVAL);
}
END_TEST

/* The HAL wrappers (hal/can_port.h): an optional op a port lacks is
 * IWIP_ENOSYS, not a call through NULL; set_filters' bounds are checked before
 * the port sees them. A recording port stands in for one with filters. */
static unsigned g_flt_calls, g_flt_n;
static uint32_t g_flt_ids[CAN_PORT_MAX_FILTERS];
static int rec_filters(void *ctx, const uint32_t *ids, unsigned n)
{
    (void)ctx;
    g_flt_calls++;
    g_flt_n = n;
    memcpy(g_flt_ids, ids, n * sizeof ids[0]);
    return IWIP_OK;
}
START_TEST(test_port_wrappers)
{
    can_loopback_t lb;
    can_loopback_init(&lb);
    const can_port_t a = can_loopback_port(&lb.a);
    const uint32_t ids[CAN_PORT_MAX_FILTERS + 1u] = {0x080u, 0x181u, 0x7FFu};
    /* the loopback has no filters */
    ck_assert_int_eq(can_port_set_filters(&a, ids, 3u), IWIP_ENOSYS);
    /* a port with only the mandatory ops: every optional wrapper says so */
    const can_port_ops_t *lops = a.ops;
    const can_port_ops_t bare = {lops->send, lops->recv, NULL, NULL, NULL};
    const can_port_t pb = {&bare, &lb.a};
    can_port_stats_t st;
    memset(&st, 0xA5, sizeof st);
    ck_assert_int_eq(can_port_get_stats(&pb, &st), IWIP_ENOSYS);
    ck_assert_uint_eq(st.tx_frames + st.rx_frames + st.tx_dropped + st.rx_dropped +
                          st.rx_malformed, 0u);
    can_port_bus_t bus = {0xEEu, 1u, 2u};
    ck_assert_int_eq(can_port_get_state(&pb, &bus), IWIP_ENOSYS);
    ck_assert_uint_eq(bus.state, 0xEEu); /* untouched */
    ck_assert_int_eq(can_port_set_filters(&pb, ids, 3u), IWIP_ENOSYS);
    const can_port_t none = {NULL, NULL};
    ck_assert_int_eq(can_port_get_state(&none, &bus), IWIP_ENOSYS);
    ck_assert_int_eq(can_port_set_filters(&none, ids, 1u), IWIP_ENOSYS);
    /* bounds: n 0 or above CAN_PORT_MAX_FILTERS, NULL, an id beyond 11 bits */
    const can_port_ops_t fops = {lops->send, lops->recv, rec_filters, NULL, NULL};
    const can_port_t pf = {&fops, &lb.a};
    g_flt_calls = 0u;
    ck_assert_int_eq(can_port_set_filters(&pf, ids, 0u), IWIP_EINVAL);
    ck_assert_int_eq(can_port_set_filters(&pf, NULL, 1u), IWIP_EINVAL);
    ck_assert_int_eq(can_port_set_filters(&pf, ids, CAN_PORT_MAX_FILTERS + 1u), IWIP_EINVAL);
    const uint32_t wide[2] = {0x080u, 0x800u};
    ck_assert_int_eq(can_port_set_filters(&pf, wide, 2u), IWIP_EINVAL);
    ck_assert_uint_eq(g_flt_calls, 0u); /* none reached the port */
    ck_assert_int_eq(can_port_set_filters(&pf, ids, 3u), IWIP_OK);
    ck_assert_int_eq(can_port_set_filters(&pf, ids, CAN_PORT_MAX_FILTERS), IWIP_OK);
    ck_assert_uint_eq(g_flt_calls, 2u);
    ck_assert_uint_eq(g_flt_n, CAN_PORT_MAX_FILTERS);
    ck_assert_uint_eq(g_flt_ids[2], 0x7FFu);
    /* the loopback's bus state: error-active, then what a test sets; in
     * bus-off it sends nothing */
    ck_assert_int_eq(can_port_get_state(&a, &bus), IWIP_OK);
    ck_assert_uint_eq(bus.state, CAN_PORT_ERROR_ACTIVE);
    ck_assert_uint_eq(bus.tx_err, 0u);
    can_loopback_set_state(&lb.a, CAN_PORT_ERROR_PASSIVE, 130u, 7u);
    ck_assert_int_eq(can_port_get_state(&a, &bus), IWIP_OK);
    ck_assert_uint_eq(bus.state, CAN_PORT_ERROR_PASSIVE);
    ck_assert_uint_eq(bus.tx_err, 130u);
    ck_assert_uint_eq(bus.rx_err, 7u);
    const can_frame_t f = {0x100u, 1u, {7}};
    ck_assert_int_eq(can_port_send(&a, &f), IWIP_OK);
    can_loopback_set_state(&lb.a, CAN_PORT_BUS_OFF, 255u, 0u);
    ck_assert_int_eq(can_port_send(&a, &f), IWIP_EIO);
    ck_assert_int_eq(can_port_get_stats(&a, &st), IWIP_OK);
    ck_assert_uint_eq(st.tx_frames, 1u);
    ck_assert_uint_eq(st.tx_dropped, 1u);
}
END_TEST

/* The SocketCAN port's bus state from the kernel's error frames (values of
 * linux/can/error.h written out: CAN_ERR_FLAG 0x20000000, CRTL 0x4, BUSOFF
 * 0x40, RESTARTED 0x100, CNT 0x200; data[1] RX/TX_WARNING 0x04/0x08,
 * RX/TX_PASSIVE 0x10/0x20, ACTIVE 0x40). */
START_TEST(test_socketcan_error_frames)
{
    can_port_bus_t b = {CAN_PORT_ERROR_ACTIVE, 0u, 0u};
    uint8_t d[8] = {0};
    d[1] = 0x08u; /* TX warning */
    can_socketcan_err_state(&b, 0x20000004u, d);
    ck_assert_uint_eq(b.state, CAN_PORT_ERROR_WARNING);
    d[1] = 0x10u; /* RX passive */
    d[6] = 131u;
    d[7] = 5u;
    can_socketcan_err_state(&b, 0x20000204u, d); /* with the counters */
    ck_assert_uint_eq(b.state, CAN_PORT_ERROR_PASSIVE);
    ck_assert_uint_eq(b.tx_err, 131u);
    ck_assert_uint_eq(b.rx_err, 5u);
    memset(d, 0, sizeof d);
    can_socketcan_err_state(&b, 0x20000040u, d); /* bus-off */
    ck_assert_uint_eq(b.state, CAN_PORT_BUS_OFF);
    ck_assert_uint_eq(b.tx_err, 131u);           /* no CAN_ERR_CNT: kept */
    d[1] = 0x01u;                                /* RX overflow: no state */
    can_socketcan_err_state(&b, 0x20000004u, d);
    ck_assert_uint_eq(b.state, CAN_PORT_BUS_OFF);
    can_socketcan_err_state(&b, 0x20000100u, d); /* restarted */
    ck_assert_uint_eq(b.state, CAN_PORT_ERROR_ACTIVE);
    d[1] = 0x20u;
    can_socketcan_err_state(&b, 0x20000004u, d);
    ck_assert_uint_eq(b.state, CAN_PORT_ERROR_PASSIVE);
    d[1] = 0x40u; /* back to error-active */
    can_socketcan_err_state(&b, 0x20000004u, d);
    ck_assert_uint_eq(b.state, CAN_PORT_ERROR_ACTIVE);
}
END_TEST

/* The bus state in the app (app.h): each step reads it into app.bus and
 * counts the entries into error-passive and bus-off; neither is a fault.
 * In bus-off the period's frames are refused (tx_errors); the loop runs on
 * while samples arrive, and resumes sending on recovery. */
START_TEST(test_bus_state_counted_not_a_fault)
{
    rig_init();
    run_to_run(0.02f);
    ck_assert_uint_eq(g.app.bus.state, CAN_PORT_ERROR_ACTIVE);
    can_loopback_set_state(&g.bus.b, CAN_PORT_ERROR_PASSIVE, 128u, 0u);
    uint8_t st = 0u;
    for (int i = 0; i < 3; i++) {
        (void)period(1, 0.02f, &st);
        ck_assert_uint_eq(st, APP_RUN);
    }
    ck_assert_uint_eq(g.app.bus.state, CAN_PORT_ERROR_PASSIVE);
    ck_assert_uint_eq(g.app.bus.tx_err, 128u);
    ck_assert_uint_eq(g.app.n.bus_passive, 1u); /* entries, not periods */
    ck_assert_uint_eq(g.app.n.bus_off, 0u);
    ck_assert_uint_eq(g.app.n.tx_errors, 0u);
    can_loopback_set_state(&g.bus.b, CAN_PORT_BUS_OFF, 255u, 0u);
    const can_frame_t e = encoder_frame(0.02f);
    send(&e);
    sync_frame();
    ck_assert_uint_eq(app_poll(&g.app), 1u);
    app_step(&g.app);
    g.k++;
    ck_assert_uint_eq(g.app.bus.state, CAN_PORT_BUS_OFF);
    ck_assert_uint_eq(g.app.n.bus_off, 1u);
    ck_assert_uint_eq(g.app.n.tx_errors, 1u + IWIP_TLM_FRAMES); /* command and telemetry */
    ck_assert_uint_eq(g.app.state, APP_RUN);
    ck_assert_uint_eq(g.app.faults, 0u);
    can_frame_t f;
    ck_assert_int_eq(can_port_recv(&g.sim, &f), IWIP_EAGAIN); /* nothing reached the bus */
    /* recovered: error-active, the commands flow again */
    can_loopback_set_state(&g.bus.b, CAN_PORT_ERROR_ACTIVE, 0u, 0u);
    const unsigned txe = g.app.n.tx_errors;
    const struct iwip_fw_motor_cmd_t c = period(1, 0.02f, &st);
    ck_assert_uint_eq(st, APP_RUN);
    ck_assert_uint_eq(c.cmd_mode, 1u);
    ck_assert_uint_eq(g.app.n.tx_errors, txe);
    ck_assert_uint_eq(g.app.bus.state, CAN_PORT_ERROR_ACTIVE);
    can_loopback_set_state(&g.bus.b, CAN_PORT_ERROR_PASSIVE, 140u, 0u);
    (void)period(1, 0.02f, &st);
    ck_assert_uint_eq(g.app.n.bus_passive, 2u);
    ck_assert_uint_eq(g.app.n.bus_off, 1u);
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
}
END_TEST

/* ---- engage and abort angles, drive mode, motor status, command clamp ---- */

/* one period with an encoder sample of raw angle th (1e-8 rad) and, if
 * motor, a motor status (g_drive_mode, wheel speed ws) */
static obs_t period_raw(int32_t th, int motor, int32_t ws)
{
    if (motor) {
        send_motor(ws);
    }
    const can_frame_t e = encoder_frame_raw(th, g.k, 1u);
    send(&e);
    return step_now();
}

static void tweak_envelope(app_cfg_t *c)
{
    c->engage_raw = 5000000u; /* 0.05 rad */
    c->abort_raw = 20000000u; /* 0.2 rad */
}

/* INIT waits (motor off, the law not started, n.engage_wait counting) while
 * the usable sample is beyond the engage angle; a sample exactly at it
 * engages. Both signs. */
START_TEST(test_engage_angle)
{
    const int32_t sgn = _i == 0 ? 1 : -1;
    rig_init_ex(LAW_FAKE, tweak_envelope, 1.0f);
    g_fake_c2 = 1234;
    for (int i = 1; i <= 5; i++) {
        const obs_t o = period_raw(sgn * (5000000 + 1), 0, 0);
        ck_assert_uint_eq(o.state, APP_INIT);
        ck_assert_uint_eq(o.cmd.cmd_mode, 0u);
        ck_assert_uint_eq(g.app.n.engage_wait, (unsigned)i);
    }
    /* further out too (within the jump bound of 0.05 rad a period) */
    ck_assert_uint_eq(period_raw(sgn * 9000000, 0, 0).state, APP_INIT);
    ck_assert_uint_eq(period_raw(sgn * 5000001, 0, 0).state, APP_INIT);
    ck_assert_uint_eq(g_fake_resets, 0u);
    ck_assert_uint_eq(g_fake_steps, 0u);
    ck_assert_uint_eq(g.app.n.engage_wait, 7u);
    /* no sample: not an engage wait */
    (void)step_now();
    ck_assert_uint_eq(g.app.n.engage_wait, 7u);
    const obs_t o = period_raw(sgn * 5000000, 0, 0);
    ck_assert_uint_eq(o.state, APP_RUN); /* the fake law is past t0 at once */
    ck_assert_uint_eq(o.cmd.cmd_mode, 1u);
    ck_assert_int_eq(o.cmd.torque_cmd, 1234);
    ck_assert_uint_eq(g_fake_resets, 1u);
    ck_assert_uint_eq(g.app.n.engage_wait, 7u);
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
}
END_TEST

/* A usable sample beyond the abort angle in RUN: FAULT TILT, EMCY 0x8611
 * (register 0x21), motor off, NMT stopped; exactly at the angle runs on. A
 * reset is refused outside the engage angle and accepted inside it. */
START_TEST(test_abort_angle_tilt_and_reset)
{
    const int32_t sgn = _i == 0 ? 1 : -1;
    rig_init_ex(LAW_FAKE, tweak_envelope, 1.0f);
    g_fake_c2 = 777;
    for (int i = 0; i < 3; i++) {
        ck_assert_uint_eq(period_raw(sgn * 3000000, 0, 0).state, APP_RUN);
    }
    /* ramp out within the jump bound: 0.07, 0.11, 0.15, 0.19, exactly 0.2 */
    const int32_t ramp[] = {7000000, 11000000, 15000000, 19000000, 20000000};
    for (unsigned i = 0; i < 5; i++) {
        const obs_t o = period_raw(sgn * ramp[i], 0, 0);
        ck_assert_uint_eq(o.state, APP_RUN);
        ck_assert_int_eq(o.cmd.torque_cmd, 777);
        ck_assert_int_eq(o.n_emcy, 0);
    }
    const unsigned steps = g_fake_steps;
    obs_t o = period_raw(sgn * 20000001, 0, 0);
    assert_safe(&o, APP_FAULT_TILT, 0x8611u);
    ck_assert_uint_eq(o.emcy.emcy_error_register, 0x21u);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_TILT);
    ck_assert_uint_eq(g_fake_steps, steps); /* the law was not stepped in the fault step */
    /* latched on the way back */
    const int32_t back[] = {16000000, 12000000, 8000000};
    for (unsigned i = 0; i < 3; i++) {
        o = period_raw(sgn * back[i], 0, 0);
        ck_assert_uint_eq(o.state, APP_FAULT);
        ck_assert_uint_eq(o.cmd.cmd_mode, 0u);
    }
    /* a reset with a usable sample outside the engage angle: refused */
    send_reset();
    o = period_raw(sgn * 5000001, 0, 0);
    ck_assert_uint_eq(o.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 1u);
    ck_assert_uint_eq(g.app.n.resets, 0u);
    /* inside (at) it: accepted, the law restarted */
    send_reset();
    o = period_raw(sgn * 5000000, 0, 0);
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(o.faults, 0u);
    ck_assert_uint_eq(o.cmd.cmd_mode, 1u);
    ck_assert_uint_eq(g.app.n.resets, 1u);
    ck_assert_uint_eq(g_fake_resets, 2u);
    ck_assert_uint_eq(g.app.n.engage_wait, 0u); /* FAULT periods are not engage waits */
}
END_TEST

/* abort_raw 0 is off: any accepted angle runs (enc_theta_max still applies) */
START_TEST(test_abort_off_by_default)
{
    rig_init_ex(LAW_FAKE, NULL, 1.0f);
    ck_assert_uint_eq(g.app.cfg.abort_raw, 0u);
    ck_assert_uint_eq(g.app.cfg.engage_raw, 0u);
    int32_t th = 140000000; /* 1.4 rad: engages (engage_raw 0 = any angle) */
    ck_assert_uint_eq(period_raw(th, 0, 0).state, APP_RUN);
    for (int i = 0; i < 3; i++) {
        th += 5000000;
        ck_assert_uint_eq(period_raw(th, 0, 0).state, APP_RUN);
    }
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
}
END_TEST

static void tweak_current(app_cfg_t *c)
{
    c->cmd_mode = ACT_MODE_CURRENT;
    c->need_motor = 1u;
}

/* cmd_mode = current: a motor status in another DriveMode holds INIT
 * (counted in n.mode_mismatch, the law not started); in the right mode it
 * engages and the command goes out as CurrentCmd; in RUN a status in another
 * mode is FAULT DRIVE_MODE, EMCY 0x6320; a reset is refused until the drive
 * reports the right mode again. */
START_TEST(test_drive_mode_mismatch)
{
    rig_init_ex(LAW_FAKE, tweak_current, 1.0f);
    g_fake_mode = ACT_MODE_CURRENT;
    g_fake_c2 = 2500000; /* the fake's command: 2.5 A in 1e-6 A */
    g_drive_mode = ACT_MODE_TORQUE;
    for (int i = 1; i <= 5; i++) {
        const obs_t o = period_raw(3000000, 1, 0);
        ck_assert_uint_eq(o.state, APP_INIT);
        ck_assert_uint_eq(o.cmd.cmd_mode, 0u);
        ck_assert_uint_eq(g.app.n.mode_mismatch, (unsigned)i);
    }
    ck_assert_uint_eq(g_fake_resets, 0u);
    ck_assert_uint_eq(g.app.n.engage_wait, 0u); /* inside the angle: waiting for the drive */
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
    g_drive_mode = ACT_MODE_CURRENT;
    obs_t o = period_raw(3000000, 1, 0);
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(o.cmd.cmd_mode, 2u);
    ck_assert_int_eq(o.cmd.current_cmd, 2500000);
    ck_assert_uint_eq(g.app.n.mode_mismatch, 5u);
    for (int i = 0; i < 5; i++) {
        ck_assert_uint_eq(period_raw(3000000, 1, 0).state, APP_RUN);
    }
    g_drive_mode = ACT_MODE_DUTY;
    o = period_raw(3000000, 1, 0);
    assert_safe(&o, APP_FAULT_DRIVE_MODE, 0x6320u);
    ck_assert_uint_eq(o.emcy.emcy_error_register, 0x21u);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_DRIVE_MODE);
    ck_assert_uint_eq(g.app.n.mode_mismatch, 6u);
    send_reset();
    o = period_raw(3000000, 1, 0);
    ck_assert_uint_eq(o.state, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 1u);
    g_drive_mode = ACT_MODE_CURRENT;
    send_reset();
    o = period_raw(3000000, 1, 0);
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(o.cmd.cmd_mode, 2u);
    ck_assert_uint_eq(g.app.n.resets, 1u);
}
END_TEST

/* A stale status in another mode counts as well: the latest status decides
 * (WARMUP/RUN: even without a new frame, the last one received says the
 * drive is in another mode). Also in torque mode with the default config. */
START_TEST(test_drive_mode_torque_default)
{
    rig_init_ex(LAW_FAKE, NULL, 1.0f);
    ck_assert_uint_eq(g.app.cfg.cmd_mode, 1u);
    ck_assert_uint_eq(g.app.cfg.need_motor, 0u);
    /* the paper's torque mode needs no motor status at all */
    ck_assert_uint_eq(period_raw(3000000, 0, 0).state, APP_RUN);
    g_drive_mode = ACT_MODE_CURRENT;
    const obs_t o = period_raw(3000000, 1, 0);
    assert_safe(&o, APP_FAULT_DRIVE_MODE, 0x6320u);
    ck_assert_uint_eq(g.app.n.mode_mismatch, 1u);
}
END_TEST

static void tweak_need_motor(app_cfg_t *c)
{
    c->need_motor = 1u;
}

/* need_motor: INIT does not engage without a motor status fresh in that
 * very period; the law gets the wheel speed and whether it is fresh; in RUN
 * mot_timeout = 10 periods without a status are bridged, the 11th is
 * MOTOR_STALE (EMCY 0x8250) without any wheel speed limit. */
START_TEST(test_need_motor)
{
    rig_init_ex(LAW_FAKE, tweak_need_motor, 1.0f);
    ck_assert_uint_eq(g.app.cfg.wheel_speed_max, 0u);
    ck_assert_uint_eq(g.app.cfg.mot_timeout, 10u);
    for (int i = 0; i < 20; i++) {
        ck_assert_uint_eq(period_raw(3000000, 0, 0).state, APP_INIT);
    }
    /* a status one period before the sample is not fresh in the sample's period */
    send_motor(500);
    ck_assert_uint_eq(step_now().state, APP_INIT);
    ck_assert_uint_eq(period_raw(3000000, 0, 0).state, APP_INIT);
    ck_assert_uint_eq(g_fake_resets, 0u);
    ck_assert_uint_eq(g.app.n.engage_wait, 0u);
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
    obs_t o = period_raw(3000000, 1, -4321);
    ck_assert_uint_eq(o.state, APP_RUN);
    ck_assert_uint_eq(g_fake_resets, 1u);
    ck_assert_int_eq(g_fake_in.wheel_speed, -4321);
    ck_assert_uint_eq(g_fake_in.wheel_fresh, 1u);
    for (int i = 1; i <= 11; i++) {
        o = period_raw(3000000, 0, 0);
        if (i <= 10) {
            ck_assert_uint_eq(o.state, APP_RUN);
            ck_assert_uint_eq(g_fake_in.wheel_fresh, 0u);
            ck_assert_int_eq(g_fake_in.wheel_speed, -4321); /* the last one stands */
        } else {
            assert_safe(&o, APP_FAULT_MOTOR_STALE, 0x8250u);
            ck_assert_uint_eq(o.emcy.emcy_error_register, 0x11u);
        }
    }
    /* a reset needs the status back */
    send_reset();
    ck_assert_uint_eq(period_raw(3000000, 0, 0).state, APP_FAULT);
    send_reset();
    ck_assert_uint_eq(period_raw(3000000, 1, 0).state, APP_RUN);
}
END_TEST

/* a fake law whose command differs from its torque (a current-mode law:
 * c2 in 1e-8 N m, cmd in 1e-6 A) */
static int32_t g_fake_cmd;
static void fake_step_cmd(void *self, const law_in_t *in, law_out_t *out)
{
    fake_step(self, in, out);
    out->cmd = g_fake_cmd;
}
static const law_ops_t k_fake_cmd_ops = {fake_reset, fake_step_cmd, fake_telemetry};

static void tweak_current_clamp(app_cfg_t *c)
{
    tweak_current(c);
    c->cmd_max_raw = 3486000u; /* 3.486 A */
}

/* cmd_max_raw clamps the command in its own unit (here CurrentCmd), not the
 * torque: n.torque_clamped counts the periods it acted. */
START_TEST(test_cmd_clamp_current_mode)
{
    rig_init_ex(LAW_FAKE, tweak_current_clamp, 1.0f);
    g.app.law.ops = &k_fake_cmd_ops;
    g_fake_mode = ACT_MODE_CURRENT;
    g_drive_mode = ACT_MODE_CURRENT;
    const int32_t c2[] = {1000000, 1000000, 1000000, 1000000, 50000000, -50000000, 0};
    const int32_t cmd[] = {5000000, -5000000, 3486000, -3486001, 100, -100, 3486001};
    const int32_t out[] = {3486000, -3486000, 3486000, -3486000, 100, -100, 3486000};
    const uint32_t clamped[] = {1, 2, 2, 3, 3, 3, 4};
    for (unsigned i = 0; i < sizeof c2 / sizeof c2[0]; i++) {
        g_fake_c2 = c2[i];
        g_fake_cmd = cmd[i];
        const obs_t o = period_raw(3000000, 1, 0);
        ck_assert_uint_eq(o.state, APP_RUN);
        ck_assert_uint_eq(o.cmd.cmd_mode, 2u);
        ck_assert_int_eq(o.cmd.current_cmd, out[i]);
        ck_assert_uint_eq(g.app.n.torque_clamped, clamped[i]);
    }
}
END_TEST

/* A law answering in another mode than cfg.cmd_mode is broken: LAW fault
 * (EMCY 0x6100) at its first step, motor off. */
START_TEST(test_law_in_wrong_mode)
{
    const uint8_t modes[] = {0u, ACT_MODE_CURRENT, ACT_MODE_DUTY, 4u};
    rig_init_ex(LAW_FAKE, NULL, 1.0f);
    g_fake_mode = modes[_i];
    g_fake_c2 = 1000;
    const obs_t o = period_raw(3000000, 0, 0);
    assert_safe(&o, APP_FAULT_LAW, 0x6100u);
    ck_assert_uint_eq(g_fake_steps, 1u);
    ck_assert_uint_eq(g.app.fault_cause, APP_FAULT_LAW);
}
END_TEST

/* Both real cores configured for set B's current-mode drive behind the app,
 * held 0.3 rad off the reference so that they saturate: the command goes
 * out as CurrentCmd = C2/Kt (1e-6 A, within 2 uA of the law's own C2), never
 * beyond the drive's bound at the wheel speed sent (600 rad/s: the voltage
 * limit), reaches it, and is in the calibration's mode (no LAW fault). */
START_TEST(test_real_cores_current_mode)
{
    ctrl_f32_cfg_t c;
    rig_ctrl_cfg(&c);
    c.inertia = 4.81e-3f;
    c.diff.model_a = 0.478f / 4.81e-3f;
    c.act.mode = ACT_MODE_CURRENT;
    c.act.kt = 0.036f;
    c.act.r = 0.942f;
    c.act.vbus = 24.0f;
    c.act.i_max = 3.486f;
    const int kind = _i == 0 ? LAW_F32 : LAW_Q31;
    rig_init_ex(kind, tweak_current, 1.0f);
    /* the same storage the app's law points at, configured for the drive */
    if (kind == LAW_F32) {
        ck_assert_int_eq(ctrl_f32_init(&g.ctrl, &c), IWIP_OK);
    } else {
        ctrl_q31_cfg_t q;
        ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &c), IWIP_OK);
        ck_assert_int_eq(ctrl_q31_init(&g.q31, &q), IWIP_OK);
    }
    g_drive_mode = ACT_MODE_CURRENT;
    int32_t peak = 0;
    int at_limit = 0;
    for (int i = 0; i < 200; i++) {
        const int32_t ws = 300000; /* 600 rad/s: the voltage limit, 2.548 A */
        const obs_t o = period_raw(30000000, 1, ws);
        if (o.state != APP_RUN) {
            ck_assert_uint_eq(o.state, APP_WARMUP);
            continue;
        }
        ck_assert_uint_eq(o.cmd.cmd_mode, 2u);
        const int32_t i_raw = o.cmd.current_cmd;
        double c2;
        if (kind == LAW_F32) {
            c2 = g.ctrl.tlm.c2;
        } else {
            c2 = ctrl_q31_to_double(g.q31.tlm.c2, CTRL_Q31_C2_FRAC);
        }
        ck_assert_msg(fabs(i_raw * 1e-6 - c2 / 0.036) <= 2e-6, "period %d: %d uA, C2/Kt %.7f A",
                      i, i_raw, c2 / 0.036);
        /* 600 rad/s: [-Kt i_max, Kt (24 - 21.6)/0.942] as currents; the q31
         * bounds within 1e-6 N m of the float ones (test_act.c): 28 uA */
        const int32_t tol = kind == LAW_F32 ? 2 : 28;
        ck_assert_int_le(i_raw, 2547771 + tol);
        ck_assert_int_ge(i_raw, -3486000 - tol);
        peak = i_raw > peak ? i_raw : peak;
        at_limit += i_raw >= 2547771 - tol;
    }
    ck_assert_int_ge(peak, 2547771 - 28); /* the law pushed against the voltage limit */
    ck_assert_int_gt(at_limit, 5);
    ck_assert_uint_eq(g.app.n.fault_entries, 0u);
}
END_TEST

/* Issue 14: SYNC is protected by its counter. A SYNC storm (the period's
 * SYNC and four more with its counter) is one step, the four are refused,
 * and that is a SCHEDULE fault (EMCY 0x8200); so is a SYNC that goes back or
 * jumps far ahead. A few lost SYNCs (the counter 3 ahead) are not. */
START_TEST(test_sync_out_of_sequence_is_a_schedule_fault)
{
    const int16_t jump[] = {0, -5, 100};
    rig_init();
    run_to_run(0.03f);
    g.k = (uint16_t)(g.k + 2u); /* two SYNCs lost */
    uint8_t st = 0;
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_RUN);
    ck_assert_uint_eq(g.app.n.sync_bad, 0u);
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    if (_i == 0) {
        for (int i = 0; i < 5; i++) {
            sync_frame();
        }
        ck_assert_uint_eq(app_poll(&g.app), 1u); /* one step, not five */
        ck_assert_uint_eq(g.app.n.sync_bad, 4u);
    } else {
        sync_frame();
        const uint16_t k = g.k;
        g.k = (uint16_t)(g.k + jump[_i]);
        sync_frame(); /* from another source */
        g.k = k;
        ck_assert_uint_eq(app_poll(&g.app), 1u);
        ck_assert_uint_eq(g.app.n.sync_bad, 1u);
    }
    app_step(&g.app);
    g.k++;
    const obs_t o = collect();
    assert_safe(&o, APP_FAULT_SCHEDULE, 0x8200u);
}
END_TEST

/* Issue 14: in real time the step does not wait for SYNC. A step without
 * one advances the step's counter itself, so good samples (EncSync going
 * on) stay usable (they were refused as "encoder stale" when the counter
 * froze); more than enc_timeout (3) such steps in a row is a SCHEDULE
 * fault, not an encoder one. */
START_TEST(test_sync_missing_is_named)
{
    rig_init();
    run_to_run(0.03f);
    for (int i = 1; i <= 4; i++) {
        const can_frame_t e = encoder_frame(0.03f);
        send(&e);
        ck_assert_uint_eq(app_poll(&g.app), 0u);
        app_step(&g.app);
        g.k++;
        const obs_t o = collect();
        ck_assert_uint_eq(g.app.n.sync_missing, (uint32_t)i);
        if (i <= 3) {
            ck_assert_uint_eq(o.state, APP_RUN);
            ck_assert(!law_predicted()); /* the sample was used */
        } else {
            assert_safe(&o, APP_FAULT_SCHEDULE, 0x8200u);
        }
    }
    ck_assert_uint_eq(g.app.n.enc_sync_mismatch, 0u);
    ck_assert_uint_eq(g.app.n.enc_missing, 0u);
}
END_TEST

/* Issue 14: a second firmware on the bus. Its FW_MotorCmd or FW_Heartbeat
 * (the firmware never receives its own) is an ID_CLASH fault, EMCY 0x8150;
 * a reset is refused while the other one is heard, and taken after a
 * heartbeat period of silence; in INIT the firmware does not engage. */
START_TEST(test_second_firmware_is_an_id_clash)
{
    rig_init();
    run_to_run(0.03f);
    can_frame_t other;
    uint8_t alive = 3u;
    msg_cmd_pack(&other, 1u, 1000000, g.k, &alive); /* answering the same SYNC */
    send(&other);
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    const obs_t o = step_now();
    assert_safe(&o, APP_FAULT_ID_CLASH, 0x8150u);
    ck_assert_uint_eq(g.app.n.id_clash, 1u);
    can_frame_t hb;
    msg_heartbeat_pack(&hb, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_OPERATIONAL);
    send(&hb);
    send_reset();
    uint8_t st = 0;
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_FAULT);
    ck_assert_uint_eq(g.app.n.reset_rejected, 1u);
    for (unsigned i = 0; i < g.app.cfg.heartbeat_steps; i++) {
        (void)period(1, 0.03f, &st);
    }
    send_reset();
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);

    rig_init(); /* INIT: no engagement while another firmware talks */
    send(&hb);
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_INIT);
    for (unsigned i = 1; i < g.app.cfg.heartbeat_steps; i++) {
        (void)period(1, 0.03f, &st);
        ck_assert_uint_eq(st, APP_INIT);
    }
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);
}
END_TEST

/* Issue 14: after a wrong-sequence frame the counter re-synchronises on it,
 * not on a fresh start: a sender with random counters (valid CRCs) is
 * refused often enough to fault (it had 115 of 200 periods used and never
 * faulted), while one counter jump costs one period. */
START_TEST(test_random_counters_fault)
{
    rig_init();
    run_to_run(0.03f);
    g.enc_alive = (uint8_t)((g.enc_alive + 7u) & 0x0Fu); /* one jump of 8 */
    uint8_t st = 0;
    const uint32_t missing = g.app.n.enc_missing;
    for (int i = 0; i < 5; i++) {
        (void)period(1, 0.03f, &st);
        ck_assert_uint_eq(st, APP_RUN);
    }
    ck_assert_uint_eq(g.app.n.enc_missing - missing, 1u);
    uint32_t lcg = 12345u;
    int used = 0, at = -1;
    for (int i = 0; i < 200 && at < 0; i++) {
        lcg = (lcg * 1664525u) + 1013904223u;
        g.enc_alive = (uint8_t)(lcg >> 28);
        const uint32_t m0 = g.app.n.enc_missing;
        (void)period(1, 0.03f, &st);
        used += (g.app.n.enc_missing == m0) ? 1 : 0;
        at = (st == APP_FAULT) ? i : -1;
    }
    ck_assert_msg(at >= 0, "no fault in 200 periods of random counters (%d used)", used);
    printf("app random counters: fault after %d periods, %d of them used\n", at + 1, used);
    ck_assert_uint_eq(g.app.faults & APP_FAULT_ENC_STALE, APP_FAULT_ENC_STALE);
}
END_TEST

/* Issue 14: TOOL_FwControl could un-latch a fault from any node in one byte.
 * Now: the old 1-byte frame is refused (DLC), so are a corrupted frame, a
 * stale one (FwCtlSync 201 periods old), one 2 ahead, and a replay of an
 * accepted one (its counter repeats); a fresh protected one resets. */
START_TEST(test_fw_control_protected)
{
    rig_init();
    run_to_run(0.03f);
    uint8_t st = 0;
    for (int i = 0; i < 4; i++) {
        (void)period(0, 0.0f, &st);
    }
    ck_assert_uint_eq(st, APP_FAULT);
    const can_frame_t old = {IWIP_TOOL_FW_CONTROL_FRAME_ID, 1u, {1u}};
    const uint32_t dlc = g.app.n.bad_dlc;
    send(&old);
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(g.app.n.bad_dlc, dlc + 1u);
    can_frame_t r;
    msg_fwctl_pack(&r, 1u, (uint16_t)(g.k - 1u), &g.ctl_alive);
    r.data[1] ^= 0x10u;
    send(&r);
    msg_fwctl_pack(&r, 1u, (uint16_t)(g.k - 1u - 201u), &g.ctl_alive);
    send(&r);
    msg_fwctl_pack(&r, 1u, (uint16_t)(g.k + 1u), &g.ctl_alive);
    send(&r);
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_FAULT);
    ck_assert_uint_eq(g.app.n.fwctl_refused, 3u);
    ck_assert_uint_eq(g.app.n.resets, 0u);
    msg_fwctl_pack(&r, 1u, (uint16_t)(g.k - 1u - 200u), &g.ctl_alive); /* 200 old: fresh */
    send(&r);
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);
    for (int i = 0; i < 4; i++) {
        (void)period(0, 0.0f, &st);
    }
    ck_assert_uint_eq(st, APP_FAULT);
    send(&r); /* the accepted frame replayed */
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_FAULT);
    ck_assert_uint_eq(g.app.n.fwctl_refused, 4u);
    ck_assert_uint_eq(g.app.n.resets, 1u);
}
END_TEST

/* Issue 14: the port's watchdog (no SYNC in lockstep, its own stall): the
 * safe state at once, SCHEDULE, with the EMCY in that step. */
START_TEST(test_watchdog_is_a_schedule_fault)
{
    rig_init();
    run_to_run(0.03f);
    app_watchdog(&g.app);
    g.k++;
    const obs_t o = collect();
    assert_safe(&o, APP_FAULT_SCHEDULE, 0x8200u);
    ck_assert_uint_eq(g.app.n.watchdog, 1u);
}
END_TEST

/* Issue 14 (review): the SYNC gap's bounds, and a new sequence. A counter 16
 * ahead (15 SYNCs lost) is a step; 17 ahead is refused; the SYNC after it,
 * its successor, starts a new sequence that is adopted (a restarted SYNC
 * producer: the loop is not stuck until the counter wraps), the refusal
 * still a SCHEDULE fault; then a reset (FwCtlSync one ahead: fresh) works. */
START_TEST(test_sync_gap_bounds_and_a_new_sequence)
{
    rig_init();
    run_to_run(0.03f);
    uint8_t st = 0;
    g.k = (uint16_t)(g.k + 15u); /* this SYNC is 16 ahead of the last */
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_RUN);
    ck_assert_uint_eq(g.app.n.sync_bad, 0u);
    g.k = (uint16_t)(g.k + 16u); /* 17 ahead */
    const can_frame_t e = encoder_frame(0.03f);
    send(&e);
    sync_frame();
    ck_assert_uint_eq(app_poll(&g.app), 0u); /* refused: not a step */
    ck_assert_uint_eq(g.app.n.sync_bad, 1u);
    g.k++;
    const can_frame_t e2 = encoder_frame(0.03f);
    send(&e2);
    const obs_t o = step_now(); /* its successor: adopted, a step */
    assert_safe(&o, APP_FAULT_SCHEDULE, 0x8200u);
    ck_assert_uint_eq(g.app.n.sync_bad, 2u);
    for (int i = 0; i < 3; i++) {
        (void)period(1, 0.03f, &st);
        ck_assert_uint_eq(st, APP_FAULT);
    }
    ck_assert_uint_eq(g.app.n.sync_bad, 2u); /* the new sequence runs on */
    can_frame_t r;
    msg_fwctl_pack(&r, 1u, g.k, &g.ctl_alive); /* one ahead of the last step's SYNC */
    send(&r);
    (void)period(1, 0.03f, &st);
    ck_assert_uint_eq(st, APP_WARMUP);
}
END_TEST

/* The fault table (app_faults.h): each flag's bit, and its EMCY code and error
 * register as CiA 301 / CiA 402 number them (written out here, not taken from
 * the table); the first flag of the table wins; a set no row names is the
 * generic error. */
START_TEST(test_emcy_table)
{
    static const struct {
        uint16_t flag, bit, code;
        uint8_t reg;
    } k[] = {{APP_FAULT_ENC_STALE, 0u, 0x8100u, 0x11u},  {APP_FAULT_ENC_INVALID, 1u, 0x7300u, 0x21u},
             {APP_FAULT_WHEEL_SPEED, 2u, 0x8400u, 0x21u}, {APP_FAULT_MOTOR_STALE, 3u, 0x8250u, 0x11u},
             {APP_FAULT_LAW, 4u, 0x6100u, 0x01u},          {APP_FAULT_TILT, 5u, 0x8611u, 0x21u},
             {APP_FAULT_DRIVE_MODE, 6u, 0x6320u, 0x21u},   {APP_FAULT_BUS_FLOOD, 7u, 0x8110u, 0x11u},
             {APP_FAULT_SCHEDULE, 8u, 0x8200u, 0x11u},     {APP_FAULT_ID_CLASH, 9u, 0x8150u, 0x11u}};
    uint16_t code, cause;
    uint8_t reg;
    for (unsigned i = 0; i < sizeof k / sizeof k[0]; i++) {
        ck_assert_uint_eq(k[i].flag, 1u << k[i].bit);
        app_emcy_lookup(k[i].flag, &code, &reg, &cause);
        ck_assert_uint_eq(code, k[i].code);
        ck_assert_uint_eq(reg, k[i].reg);
        ck_assert_uint_eq(cause, k[i].flag);
        /* with every later flag also set, this one still gives the code */
        const uint16_t later = (uint16_t)(0x3FFu & ~((2u << k[i].bit) - 1u));
        app_emcy_lookup((uint16_t)(k[i].flag | later), &code, &reg, &cause);
        ck_assert_uint_eq(code, k[i].code);
        ck_assert_uint_eq(cause, k[i].flag);
    }
    app_emcy_lookup(0x8000u, &code, &reg, &cause); /* no row */
    ck_assert_uint_eq(code, 0x1000u);
    ck_assert_uint_eq(reg, 0x01u);
    ck_assert_uint_eq(cause, 0x8000u);
    app_emcy_lookup((uint16_t)(0x8000u | APP_FAULT_TILT), &code, &reg, &cause);
    ck_assert_uint_eq(code, 0x8611u);
}
END_TEST

Suite *app_suite(void)
{
    Suite *s = suite_create("app");
    TCase *tc = tcase_create("loopback");
    tcase_add_test(tc, test_state_machine_and_one_command_per_step);
    tcase_add_test(tc, test_emcy_table);
    tcase_add_test(tc, test_encoder_silence_faults_after_three_periods);
    tcase_add_loop_test(tc, test_gap_n_minus_1_n_n_plus_1, 0, 6);
    tcase_add_test(tc, test_heartbeat_stopped_then_periodic);
    tcase_add_test(tc, test_invalid_samples_fault_as_sensor);
    tcase_add_test(tc, test_calib_info_after_each_heartbeat);
    tcase_add_test(tc, test_recovery_only_by_reset_with_fresh_sample);
    tcase_add_test(tc, test_each_rx_event_counted_once);
    tcase_add_test(tc, test_jump_bound_is_per_period);
    tcase_add_test(tc, test_bus_flood_is_a_fault);
    tcase_add_loop_test(tc, test_sync_out_of_sequence_is_a_schedule_fault, 0, 3);
    tcase_add_test(tc, test_sync_missing_is_named);
    tcase_add_test(tc, test_sync_gap_bounds_and_a_new_sequence);
    tcase_add_test(tc, test_second_firmware_is_an_id_clash);
    tcase_add_test(tc, test_random_counters_fault);
    tcase_add_test(tc, test_fw_control_protected);
    tcase_add_test(tc, test_watchdog_is_a_schedule_fault);
    tcase_add_test(tc, test_bad_frames_counted_and_ignored);
    tcase_add_loop_test(tc, test_wheel_speed_limit, 0, 2);
    tcase_add_test(tc, test_wheel_speed_off_by_default_and_motor_stale);
    tcase_add_test(tc, test_torque_clamp_at_the_limit);
    tcase_add_test(tc, test_law_fault_fake);
    tcase_add_test(tc, test_law_fault_real_cores);
    tcase_add_test(tc, test_init_rejects);
    tcase_add_test(tc, test_loopback_full_queue);
    tcase_add_test(tc, test_port_wrappers);
    tcase_add_test(tc, test_socketcan_error_frames);
    tcase_add_test(tc, test_bus_state_counted_not_a_fault);
    tcase_add_loop_test(tc, test_engage_angle, 0, 2);
    tcase_add_loop_test(tc, test_abort_angle_tilt_and_reset, 0, 2);
    tcase_add_test(tc, test_abort_off_by_default);
    tcase_add_test(tc, test_drive_mode_mismatch);
    tcase_add_test(tc, test_drive_mode_torque_default);
    tcase_add_test(tc, test_need_motor);
    tcase_add_test(tc, test_cmd_clamp_current_mode);
    tcase_add_loop_test(tc, test_law_in_wrong_mode, 0, 4);
    tcase_add_loop_test(tc, test_real_cores_current_mode, 0, 2);
    suite_add_tcase(s, tc);
    return s;
}
