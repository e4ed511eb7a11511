/* test_simnode.c - the simulator node's drive and sensors (host_sim/simnode.h),
 * driven directly: simnode_publish, hand-made E2E-protected FW_MotorCmd
 * frames into simnode_rx, simnode_advance. The drive takes its own mode
 * only, turns off on mode 0 and on its watchdog, reports its limits in the
 * status bits; the encoder is quantised to the middle of its count and the
 * wheel speed is counts per period. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "../../firmware/protocol/e2e.h"
#include "../../firmware/protocol/gen/iwip.h"
#include "../../host_sim/simnode.h"
#include "suites.h"

/* set B's motor (host_sim/plant_sets.h) */
#define KT (plant_params_find("B")->motor.kt)
#define IMAX (plant_params_find("B")->motor.i_max)
#define VBUS (plant_params_find("B")->motor.vbus)
#define TE 0.005

static scenario_t g_sc;
static simnode_t g_sn;
static uint8_t g_alive;

/* a scenario on set B from rest, no perturbation, no noise, with this
 * actuator and extra [plant]/[sensors] text; the node initialised on it */
static void node(const char *actuator, const char *plant_extra, const char *sensors)
{
    char text[1024], path[96], err[SCENARIO_ERR_LEN];
    snprintf(text, sizeof text,
             "[firmware]\ncalibration = paper\n[run]\nduration_s = 1\n"
             "[plant]\nparams = B\nactuator = %s\ntheta1_0_deg = 0\n%s"
             "[sensors]\n%s[perturbation]\nkind = none\n[noise]\nseed = 1\n",
             actuator, plant_extra, sensors);
    snprintf(path, sizeof path, "/tmp/iwip_simnode_%d.ini", (int)getpid());
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    const int rc = scenario_open(&g_sc, path, "scenarios", NULL, "firmware/config", NULL, 0, err);
    unlink(path);
    ck_assert_msg(rc == 0, "%s\n%s", err, text);
    simnode_init(&g_sn, &g_sc, NULL);
    g_alive = 0u;
}

/* FW_MotorCmd in mode (0 off, 1 N m, 2 A, 3 duty) with its raw value, for
 * the node's current step, E2E-protected as the firmware does */
static can_frame_t cmd_frame(uint8_t mode, int32_t raw)
{
    struct iwip_fw_motor_cmd_t m;
    memset(&m, 0, sizeof m);
    if (mode == 1u) {
        m.torque_cmd = raw;
    } else if (mode == 2u) {
        m.current_cmd = raw;
    } else if (mode == 3u) {
        m.duty_cmd = raw;
    }
    m.cmd_mode = mode;
    m.cmd_sync = (uint16_t)(g_sn.k & 0x0FFFu);
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = IWIP_FW_MOTOR_CMD_FRAME_ID;
    f.dlc = (uint8_t)iwip_fw_motor_cmd_pack(f.data, &m, 8u);
    ck_assert_uint_eq(f.dlc, 8u);
    e2e_protect(f.data, IWIP_FW_MOTOR_CMD_FRAME_ID, &g_alive);
    return f;
}

typedef struct {
    struct iwip_sim_motor_status_t mot;
    int32_t theta;  /* SIM_Encoder Theta1 [1e-8 rad] */
    int have_enc;
} pub_t;

/* simnode_publish for the node's step: the decoded motor status and encoder */
static pub_t publish(void)
{
    can_frame_t out[SIMNODE_MAX_OUT];
    const unsigned n = simnode_publish(&g_sn, out);
    pub_t p;
    memset(&p, 0, sizeof p);
    int have_mot = 0;
    for (unsigned i = 0; i < n; i++) {
        if (out[i].id == IWIP_SIM_MOTOR_STATUS_FRAME_ID) {
            ck_assert_int_eq(iwip_sim_motor_status_unpack(&p.mot, out[i].data, out[i].dlc), 0);
            have_mot = 1;
        } else if (out[i].id == IWIP_SIM_ENCODER_FRAME_ID) {
            struct iwip_sim_encoder_t e;
            ck_assert_int_eq(iwip_sim_encoder_unpack(&e, out[i].data, out[i].dlc), 0);
            p.theta = e.theta1;
            p.have_enc = 1;
        }
    }
    ck_assert(have_mot);
    ck_assert_uint_eq(out[n - 1u].id, IWIP_SYNC_FRAME_ID);
    return p;
}

/* one step: publish, the given command frames, advance; returns the status
 * published at the start of the *next* step (the period just integrated) */
static pub_t step(const can_frame_t *cmds, unsigned ncmd)
{
    (void)publish();
    for (unsigned i = 0; i < ncmd; i++) {
        simnode_rx(&g_sn, &cmds[i]);
    }
    simnode_advance(&g_sn);
    const uint32_t k = g_sn.k;
    /* peek at the next status without consuming the step: publish does not
     * advance k, and the test's next step publishes again (the noise is 0) */
    const pub_t p = publish();
    ck_assert_uint_eq(g_sn.k, k);
    return p;
}

static pub_t step1(can_frame_t f)
{
    return step(&f, 1u);
}

/* Each drive takes its own mode only: a command in another mode is
 * rejected (n.cmd_wrong_mode, status bit 5 for that period), does not turn
 * the motor on and is not a command (n.cmd); its own mode is. The status
 * says the drive's mode (DriveMode = CmdMode). */
START_TEST(test_wrong_mode_rejected)
{
    const char *acts[] = {"ideal", "current", "voltage"};
    /* a small value in each mode: 0.01 N m, 0.5 A, 5 % duty */
    const int32_t raws[] = {1000000, 500000, 50000000};
    const int own = _i + 1;
    node(acts[_i], "", "");
    uint32_t rejected = 0;
    for (int mode = 1; mode <= 3; mode++) {
        if (mode == own) {
            continue;
        }
        const pub_t p = step1(cmd_frame((uint8_t)mode, raws[mode - 1]));
        rejected++;
        ck_assert_uint_eq(g_sn.n.cmd_wrong_mode, rejected);
        ck_assert_uint_eq(g_sn.n.cmd, 0u);
        ck_assert_int_eq(g_sn.cmd.on, 0);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CMD_REJECTED, SIM_BIT_CMD_REJECTED);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_ENABLED, 0u); /* motor off */
        ck_assert_uint_eq(p.mot.drive_mode, (unsigned)own);
        ck_assert_double_eq(g_sn.x.th2d, 0.0); /* the wheel never moved */
        ck_assert_double_eq(g_sn.acc.end.i, 0.0);
        ck_assert_int_eq(p.mot.motor_current, 0);
    }
    const pub_t p = step1(cmd_frame((uint8_t)own, raws[own - 1]));
    ck_assert_uint_eq(g_sn.n.cmd, 1u);
    ck_assert_uint_eq(g_sn.n.cmd_wrong_mode, rejected);
    ck_assert_int_eq(g_sn.cmd.on, 1);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CMD_REJECTED, 0u);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_ENABLED, SIM_BIT_ENABLED);
    ck_assert_double_gt(g_sn.x.th2d, 0.0);
}
END_TEST

/* Mode 0 turns the motor off (open terminals: no current, the bearing
 * slows the wheel); it is a valid command all the same. */
START_TEST(test_mode_zero_turns_off)
{
    node("current", "", "");
    pub_t p;
    for (int i = 0; i < 5; i++) {
        p = step1(cmd_frame(2u, 1000000)); /* 1 A */
        ck_assert_double_eq(g_sn.acc.end.i, 1.0);
        ck_assert_int_eq(p.mot.motor_current, 1000);
        ck_assert_uint_eq(p.mot.motor_status_bits, SIM_BIT_ENABLED);
    }
    ck_assert_double_eq_tol(g_sn.acc.end.tm, KT, 1e-15);
    const double w = g_sn.x.th2d;
    ck_assert_double_gt(w, 1.0); /* 25 ms at 0.036 N m: 1.6 rad/s */
    p = step1(cmd_frame(0u, 0));
    ck_assert_int_eq(g_sn.cmd.on, 0);
    ck_assert_double_eq(g_sn.acc.end.i, 0.0);
    ck_assert_double_eq(g_sn.acc.end.tm, 0.0);
    ck_assert_int_eq(p.mot.motor_current, 0);
    ck_assert_double_lt(g_sn.x.th2d, w); /* coasting against the friction */
    ck_assert_uint_eq(g_sn.n.cmd, 6u);
    ck_assert_uint_eq(p.mot.motor_status_bits, 0u); /* off: not enabled, nothing rejected */
}
END_TEST

/* Current mode: a command beyond i_max is clamped (torque Kt i_max =
 * 0.1255 N m, current i_max, status bit 2, n.current_limited); a current
 * within 1 % of the limit (MOTOR_AT_LIMIT) sets bit 2 unclamped, one below
 * does not; near the no-load speed the supply cannot hold the current
 * (bit 3). */
START_TEST(test_current_limit)
{
    node("current", "", "");
    pub_t p = step1(cmd_frame(2u, 10000000)); /* 10 A */
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, SIM_BIT_CURRENT_LIMIT);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_VOLTAGE_LIMIT, 0u);
    ck_assert_double_eq_tol(g_sn.acc.end.tm, KT * IMAX, 1e-15);
    ck_assert_double_eq_tol(g_sn.acc.end.tm, KT * IMAX, 1e-12);
    ck_assert_double_eq_tol(g_sn.acc.end.i, IMAX, 1e-15);
    ck_assert_int_eq(p.mot.motor_current, 3486);
    ck_assert_uint_eq(g_sn.n.current_limited, 1u);
    p = step1(cmd_frame(2u, -10000000));
    ck_assert_double_eq_tol(g_sn.acc.end.tm, -KT * IMAX, 1e-12);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, SIM_BIT_CURRENT_LIMIT);
    /* below MOTOR_AT_LIMIT (99 %) of i_max: not at the limit; within it: at it */
    p = step1(cmd_frame(2u, 3400000)); /* 3.40 A: 97.5 % */
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, 0u);
    ck_assert_double_eq(g_sn.acc.end.i, 3.4);
    ck_assert_uint_eq(g_sn.n.current_limited, 2u);
    p = step1(cmd_frame(2u, -3460000)); /* 3.46 A: 99.3 %, not clamped */
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, SIM_BIT_CURRENT_LIMIT);
    ck_assert_double_eq(g_sn.acc.end.i, -3.46);
    ck_assert_uint_eq(g_sn.n.current_limited, 3u);
    /* 600 rad/s: R 3 A + Kt w = 24.4 V > 24 V */
    node("current", "wheel_speed_0_rad_s = 600\n", "");
    p = step1(cmd_frame(2u, 3000000));
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_VOLTAGE_LIMIT, SIM_BIT_VOLTAGE_LIMIT);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, 0u);
    ck_assert_double_lt(g_sn.acc.end.i, 3.0);
    ck_assert_double_eq_tol(g_sn.acc.end.v, VBUS, 1e-12);
    ck_assert_uint_eq(g_sn.n.voltage_limited, 1u);
}
END_TEST

/* Voltage mode: a duty beyond +-1 is clipped to full supply (bit 3,
 * n.voltage_limited); exactly 1 is not clipped; at standstill full duty
 * pushes the stall current 25.5 A, beyond i_max: bit 2 (over-current
 * warning, not a clamp). */
START_TEST(test_duty_limit)
{
    node("voltage", "", "");
    pub_t p = step1(cmd_frame(3u, 1200000000)); /* 1.2 */
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_VOLTAGE_LIMIT, SIM_BIT_VOLTAGE_LIMIT);
    ck_assert_double_eq(g_sn.acc.end.v, VBUS);
    ck_assert_uint_eq(g_sn.n.voltage_limited, 1u);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_CURRENT_LIMIT, SIM_BIT_CURRENT_LIMIT);
    ck_assert_double_gt(g_sn.acc.end.i, IMAX);
    node("voltage", "", "");
    p = step1(cmd_frame(3u, 1000000000)); /* exactly 1 */
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_VOLTAGE_LIMIT, 0u);
    ck_assert_double_eq(g_sn.acc.end.v, VBUS);
    ck_assert_uint_eq(g_sn.n.voltage_limited, 0u);
    p = step1(cmd_frame(3u, -1500000000));
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_VOLTAGE_LIMIT, SIM_BIT_VOLTAGE_LIMIT);
    ck_assert_double_eq(g_sn.acc.end.v, -VBUS);
    /* a small duty: quantised to 12 bits, no limit bit */
    node("voltage", "", "");
    p = step1(cmd_frame(3u, 10000000)); /* 1 %: 41/4095 */
    ck_assert_uint_eq(p.mot.motor_status_bits & (SIM_BIT_VOLTAGE_LIMIT | SIM_BIT_CURRENT_LIMIT),
                      0u);
    ck_assert_double_eq_tol(g_sn.acc.end.v, VBUS * 41.0 / 4095.0, 1e-12);
}
END_TEST

/* The watchdog: the last valid command holds for watchdog_steps = 4
 * periods without one; the 5th is off (bit 1, counted, the first trip's
 * step kept). Rejected commands do not feed it; a valid one turns the motor
 * on again. */
START_TEST(test_watchdog)
{
    node("current", "", "");
    ck_assert_uint_eq(g_sn.watchdog_steps, 4u);
    pub_t p = step1(cmd_frame(2u, 1000000)); /* step 0: 1 A */
    ck_assert_double_eq(g_sn.acc.end.i, 1.0);
    for (int k = 1; k <= 4; k++) {
        /* a command in the torque mode (rejected) and one with a bad CRC */
        can_frame_t junk[2] = {cmd_frame(1u, 1000000), cmd_frame(2u, 1000000)};
        junk[1].data[0] ^= 0x10u;
        p = step(junk, k % 2 ? 2u : 0u);
        ck_assert_msg(g_sn.acc.end.i == 1.0, "step %d: %g A", k, g_sn.acc.end.i);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_WATCHDOG, 0u);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_ENABLED, SIM_BIT_ENABLED);
        ck_assert_uint_eq(g_sn.n.watchdog_trips, 0u);
    }
    for (int k = 5; k <= 7; k++) {
        p = step(NULL, 0u);
        ck_assert_double_eq(g_sn.acc.end.i, 0.0);
        ck_assert_int_eq(g_sn.cmd.on, 0);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_WATCHDOG, SIM_BIT_WATCHDOG);
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_ENABLED, 0u);
        ck_assert_uint_eq(g_sn.n.watchdog_trips, 1u);
        ck_assert_int_eq(g_sn.n.watchdog_first, 5);
        ck_assert_uint_eq(g_sn.n.watchdog_steps, (unsigned)(k - 4));
    }
    ck_assert_uint_eq(g_sn.n.bad_crc, 2u);
    ck_assert_uint_eq(g_sn.n.cmd_wrong_mode, 2u);
    p = step1(cmd_frame(2u, 500000)); /* step 8 */
    ck_assert_double_eq(g_sn.acc.end.i, 0.5);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_WATCHDOG, 0u);
    for (int k = 9; k <= 13; k++) {
        p = step(NULL, 0u);
    }
    ck_assert_uint_eq(g_sn.n.watchdog_trips, 2u);
    ck_assert_int_eq(g_sn.n.watchdog_first, 5);
    ck_assert_double_eq(g_sn.acc.end.i, 0.0);
}
END_TEST

/* The angle from an encoder of angle_cpr counts: the middle of the count the
 * true angle is in, (floor(th / q) + 0.5) q, q = 2 pi / cpr, to the bus's
 * 1e-8 rad; continuous: the angle itself to 1e-8 rad. */
START_TEST(test_encoder_quantisation)
{
    node("current", "", "angle = encoder\nangle_cpr = 4096\n");
    ck_assert_uint_eq(g_sc.angle_cpr, 4096u);
    const double q = 2.0 * M_PI / 4096.0;
    const double ths[] = {0.0,      1e-9,   -1e-9,   q,         3.0 * q, -3.0 * q,
                          0.017453, -0.0302, 0.25 + q / 3.0, -1.2,    2.9999 * q};
    for (unsigned i = 0; i < sizeof ths / sizeof ths[0]; i++) {
        g_sn.x.th1 = ths[i];
        const pub_t p = publish();
        ck_assert(p.have_enc);
        const double want = (floor(ths[i] / q) + 0.5) * q;
        const double got = p.theta * 1e-8;
        ck_assert_msg(fabs(got - want) <= 0.5e-8 + 1e-15,
                      "th %.10g: %.10g, the count's middle %.10g", ths[i], got, want);
        ck_assert(fabs(got - ths[i]) <= 0.5 * q + 1e-8);
        ck_assert_double_eq(g_sn.y, got);
    }
    /* 3 q exactly is the start of count 3: its middle, 3.5 q */
    g_sn.x.th1 = 3.0 * q;
    ck_assert_int_eq(publish().theta, (int32_t)llround(3.5 * q * 1e8));
    node("current", "", "angle = continuous\n");
    g_sn.x.th1 = 0.0123456789;
    ck_assert_int_eq(publish().theta, 1234568);
}
END_TEST

/* The wheel speed from a sensor of wheel_cpr counts per revolution: the
 * counts gained over the period just integrated over the period,
 * (floor(th2(t_k) c) - floor(th2(t_k-1) c)) / (c te), c = cpr / 2 pi; exact
 * with wheel_cpr 0. */
START_TEST(test_wheel_counts_per_period)
{
    node("current", "", "wheel_cpr = 48\n");
    const double c = 48.0 / (2.0 * M_PI);
    int moved = 0;
    for (int k = 0; k < 60; k++) {
        const double before = g_sn.x.th2;
        const pub_t p = step1(cmd_frame(2u, 2000000)); /* 2 A: 126 rad/s^2 */
        const double after = g_sn.x.th2;
        const double want = (floor(after * c) - floor(before * c)) / (c * TE);
        ck_assert_msg(fabs(g_sn.wheel_meas - want) <= 1e-9, "step %d: %.9g, counts %.9g", k,
                      g_sn.wheel_meas, want);
        ck_assert_int_eq(p.mot.wheel_speed, (int32_t)llround(want / 0.002));
        /* within one count of the true mean speed over the period */
        ck_assert(fabs(want - (after - before) / TE) <= 1.0 / (c * TE) + 1e-9);
        moved += want > 0.0;
    }
    ck_assert_int_gt(moved, 40);
    ck_assert_double_gt(g_sn.x.th2d, 30.0); /* several counts per period by the end */
    node("current", "", "wheel_cpr = 0\n");
    for (int k = 0; k < 10; k++) {
        const pub_t p = step1(cmd_frame(2u, 2000000));
        ck_assert_double_eq(g_sn.wheel_meas, g_sn.x.th2d);
        ck_assert_int_eq(p.mot.wheel_speed, (int32_t)llround(g_sn.x.th2d / 0.002));
    }
}
END_TEST

/* A wheel already turning at t = 0 (wheel_speed_0_rad_s): the first status
 * reports the initial speed and every later one the counts over one period.
 * FAILS (bug in host_sim/simnode.c simnode_init, disabled below): the count
 * is initialised to floor(-w0 te c), the count one period *before* t = 0,
 * while th2(0) = 0 and the first status already reports w0 exactly; so the
 * status of step 1 counts over two periods, [-te, te], divided by one: 100
 * rad/s reads 199.7 (and 300 rad/s would read 600, the cubli calibration's
 * wheel_speed_max: a spurious WHEEL_SPEED fault). The count at t = 0 should
 * be floor(th2(0) c) = 0. */
START_TEST(test_wheel_counts_from_a_turning_wheel)
{
    node("current", "wheel_speed_0_rad_s = 100\n", "wheel_cpr = 4096\n");
    const pub_t p0 = publish();
    ck_assert_int_eq(p0.mot.wheel_speed, 50000); /* 100 rad/s */
    const double res = 2.0 * M_PI / (4096.0 * TE); /* 0.307 rad/s a count */
    for (int k = 0; k < 5; k++) {
        const pub_t p = step(NULL, 0u); /* motor off: the bearing alone slows it */
        const double meas = p.mot.wheel_speed * 0.002;
        ck_assert_msg(fabs(meas - g_sn.x.th2d) <= res + 0.1, "step %d: %.4g rad/s, true %.4g",
                      k + 1, meas, g_sn.x.th2d);
    }
}
END_TEST

/* Issue 14: two firmwares on one bus. A second valid command answering a
 * SYNC already answered, from another counter sequence, is a second
 * commander: the drive latches a fault
 * (status bit 4), turns the motor off for the rest of the run and counts it;
 * a command answering a step more than one off is refused (stale). */
START_TEST(test_second_commander_is_a_drive_fault)
{
    node("current", "", "");
    for (int i = 0; i < 3; i++) {
        const pub_t p = step1(cmd_frame(2u, 1000000));
        ck_assert_uint_eq(p.mot.motor_status_bits, SIM_BIT_ENABLED);
    }
    /* a command for a step 5 ahead: refused, the last one stands */
    const can_frame_t good = cmd_frame(2u, 1000000);
    can_frame_t far = cmd_frame(2u, 3000000);
    struct iwip_fw_motor_cmd_t m;
    ck_assert_int_eq(iwip_fw_motor_cmd_unpack(&m, far.data, 8u), 0);
    m.cmd_sync = (uint16_t)((g_sn.k + 5u) & 0x0FFFu);
    (void)iwip_fw_motor_cmd_pack(far.data, &m, 8u);
    g_alive = (uint8_t)((g_alive - 1u) & 0x0Fu);
    e2e_protect(far.data, IWIP_FW_MOTOR_CMD_FRAME_ID, &g_alive);
    const uint32_t stale = g_sn.n.stale_cmd;
    can_frame_t both[2] = {good, far};
    pub_t p = step(both, 2u);
    ck_assert_uint_eq(g_sn.n.stale_cmd, stale + 1u);
    ck_assert_double_eq(g_sn.cmd.value, 1.0);
    ck_assert_uint_eq(g_sn.n.cmd_conflict, 0u);
    /* one firmware answering a SYNC twice (real time: two ticks between two
     * SYNCs) counts on by one: its latest command, no conflict */
    can_frame_t again[2] = {cmd_frame(2u, 1000000), cmd_frame(2u, 1500000)};
    p = step(again, 2u);
    ck_assert_uint_eq(g_sn.n.cmd_conflict, 0u);
    ck_assert_double_eq(g_sn.cmd.value, 1.5);
    /* a second commander answering the same step, its counter its own */
    can_frame_t two[2] = {cmd_frame(2u, 1000000), cmd_frame(2u, -2000000)};
    g_alive = (uint8_t)((g_alive + 5u) & 0x0Fu);
    two[1] = cmd_frame(2u, -2000000);
    p = step(two, 2u);
    ck_assert_uint_eq(g_sn.n.cmd_conflict, 1u);
    ck_assert_int_eq(g_sn.n.drive_fault_first, (int32_t)g_sn.k - 1);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_DRIVE_FAULT, SIM_BIT_DRIVE_FAULT);
    ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_ENABLED, 0u);
    ck_assert_double_eq(g_sn.acc.end.i, 0.0);
    /* latched: a good command later does not turn it back on */
    for (int i = 0; i < 3; i++) {
        p = step1(cmd_frame(2u, 1000000));
        ck_assert_uint_eq(p.mot.motor_status_bits & SIM_BIT_DRIVE_FAULT, SIM_BIT_DRIVE_FAULT);
        ck_assert_double_eq(g_sn.acc.end.i, 0.0);
    }
}
END_TEST

/* Issue 14: TOOL_SimControl is E2E protected: a frame without the CRC (as
 * tools sent it before), a corrupted one or a repeated counter is refused;
 * a protected one with a new counter is taken (here: Stop). */
static can_frame_t simctl_frame(uint8_t command, uint8_t *alive)
{
    struct iwip_tool_sim_control_t m;
    memset(&m, 0, sizeof m);
    m.sim_command = command;
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = IWIP_TOOL_SIM_CONTROL_FRAME_ID;
    f.dlc = (uint8_t)iwip_tool_sim_control_pack(f.data, &m, 8u);
    e2e_protect(f.data, IWIP_TOOL_SIM_CONTROL_FRAME_ID, alive);
    return f;
}

START_TEST(test_sim_control_protected)
{
    node("ideal", "", "");
    uint8_t alive = 5u;
    can_frame_t f = simctl_frame(2u, &alive);
    can_frame_t bare = f;
    bare.data[6] = 0u;
    bare.data[7] = 0u; /* unprotected, as before */
    simnode_rx(&g_sn, &bare);
    can_frame_t bad = f;
    bad.data[0] ^= 0x40u; /* one bit */
    simnode_rx(&g_sn, &bad);
    ck_assert_uint_eq(g_sn.n.ctl_refused, 2u);
    ck_assert_uint_eq(g_sn.stop_requested, 0u);
    can_frame_t none = simctl_frame(0u, &alive);
    simnode_rx(&g_sn, &none);
    ck_assert_uint_eq(g_sn.n.control, 1u);
    simnode_rx(&g_sn, &none); /* the same frame again: repeated */
    ck_assert_uint_eq(g_sn.n.ctl_refused, 3u);
    simnode_rx(&g_sn, &f); /* an older counter, not the last one: a new command */
    ck_assert_uint_eq(g_sn.stop_requested, 1u);
    ck_assert_uint_eq(g_sn.n.control, 2u);
}
END_TEST

/* Issue 14 (review): two firmwares answer every SYNC, their alive counters
 * D apart, in either order. For every D of 0..15 the drive latches its fault
 * within two steps (with D = 0 the second frame repeats the first's counter,
 * with D = 1 the second counts on by one and the first then repeats it, with
 * D = 15 the second is one behind); one firmware answering one SYNC twice
 * with its next counter, and a byte-identical copy of a frame, are not a
 * conflict; a command one step off is taken, two off refused. */
START_TEST(test_second_commander_every_counter_offset)
{
    for (unsigned d = 0; d < 16u; d++) {
        for (int order = 0; order < 2; order++) {
            node("current", "", "");
            uint8_t a_alive = 0u, b_alive = (uint8_t)d;
            int caught = -1;
            for (int k = 0; k < 6 && caught < 0; k++) {
                g_alive = a_alive;
                const can_frame_t fa = cmd_frame(2u, 1000000);
                a_alive = g_alive;
                g_alive = b_alive;
                const can_frame_t fb = cmd_frame(2u, -2000000);
                b_alive = g_alive;
                can_frame_t two[2] = {order ? fb : fa, order ? fa : fb};
                (void)step(two, 2u);
                caught = g_sn.drive_fault ? k : -1;
            }
            ck_assert_msg(caught >= 0 && caught <= 1, "D %u order %d: caught at %d", d, order,
                          caught);
        }
    }
    node("current", "", "");
    can_frame_t again[2] = {cmd_frame(2u, 1000000), cmd_frame(2u, 1200000)};
    (void)step(again, 2u);
    can_frame_t copy[2] = {cmd_frame(2u, 1000000), {0}};
    copy[1] = copy[0];
    (void)step(copy, 2u);
    ck_assert_uint_eq(g_sn.n.cmd_conflict, 0u);
    ck_assert_uint_eq(g_sn.n.repeated, 1u);
    for (int off = -2; off <= 2; off++) {
        can_frame_t f = cmd_frame(2u, 1000000 + off);
        struct iwip_fw_motor_cmd_t m;
        ck_assert_int_eq(iwip_fw_motor_cmd_unpack(&m, f.data, 8u), 0);
        m.cmd_sync = (uint16_t)((g_sn.k + (uint32_t)(off + 4096)) & 0x0FFFu);
        (void)iwip_fw_motor_cmd_pack(f.data, &m, 8u);
        g_alive = (uint8_t)((g_alive - 1u) & 0x0Fu);
        e2e_protect(f.data, IWIP_FW_MOTOR_CMD_FRAME_ID, &g_alive);
        const uint32_t stale = g_sn.n.stale_cmd, ok = g_sn.n.cmd;
        (void)step1(f);
        const int taken = (g_sn.n.cmd == ok + 1u);
        ck_assert_msg(taken == (off >= -1 && off <= 1), "offset %d taken %d", off, taken);
        ck_assert_uint_eq(g_sn.n.stale_cmd, stale + (off != 0 ? 1u : 0u));
    }
    ck_assert_uint_eq(g_sn.n.cmd_conflict, 0u);
}
END_TEST

/* The status of step 0 describes the drive before any command: off (bit 0
 * clear), the initial wheel speed; rejected frames of a wrong DLC count
 * too. */
START_TEST(test_initial_status_and_bad_dlc)
{
    node("voltage", "wheel_speed_0_rad_s = -40\n", "");
    const pub_t p = publish();
    ck_assert_uint_eq(p.mot.motor_status_bits, 0u);
    ck_assert_uint_eq(p.mot.drive_mode, 3u);
    ck_assert_int_eq(p.mot.wheel_speed, -20000);
    ck_assert_int_eq(p.mot.motor_current, 0);
    can_frame_t f = cmd_frame(3u, 100000000);
    f.dlc = 7u;
    simnode_rx(&g_sn, &f);
    simnode_advance(&g_sn);
    ck_assert_uint_eq(g_sn.n.cmd_bad_dlc, 1u);
    ck_assert_uint_eq(g_sn.n.cmd, 0u);
    ck_assert_uint_eq(g_sn.drive_bits & SIM_BIT_CMD_REJECTED, SIM_BIT_CMD_REJECTED);
    ck_assert_int_eq(g_sn.cmd.on, 0);
}
END_TEST

/* The plant FMU's way in: a command given as a signal (simnode_command) is
 * the same command as its FW_MotorCmd frame, and simnode_advance_span over
 * the period with its sub-steps is simnode_advance: the same state, bit for
 * bit. A wrong mode is rejected as a frame's would be. */
START_TEST(test_command_signal_equals_frame)
{
    static simnode_t a;
    node("current", "", "");
    a = g_sn;
    for (int k = 0; k < 20; k++) {
        const int32_t raw = 500000 + 10000 * k; /* 0.5 A + ... (CurrentCmd 1e-6 A) */
        (void)publish();
        can_frame_t f = cmd_frame(2u, raw);
        simnode_rx(&g_sn, &f);
        simnode_advance(&g_sn);
        can_frame_t out[SIMNODE_MAX_OUT];
        (void)simnode_publish(&a, out);
        ck_assert_int_eq(simnode_command(&a, 2u, (double)raw * 1e-6), 0);
        simnode_advance_span(&a, (double)a.k * TE, TE, g_sc.substeps);
    }
    ck_assert_int_eq(memcmp(&a.x, &g_sn.x, sizeof a.x), 0);
    ck_assert_uint_eq(a.n.cmd, g_sn.n.cmd);
    ck_assert_uint_eq(a.drive_bits, g_sn.drive_bits);
    ck_assert_int_eq(simnode_command(&a, 1u, 0.01), -1); /* torque to a current drive */
    ck_assert_uint_eq(a.n.cmd_wrong_mode, 1u);
    ck_assert_int_eq(simnode_command(&a, 0u, 5.0), 0);   /* off: the value is ignored */
    ck_assert_int_eq(a.cmd.on, 0);
    ck_assert_double_eq(a.cmd.value, 0.0);
}
END_TEST

Suite *simnode_suite(void)
{
    Suite *s = suite_create("simnode");
    TCase *tc = tcase_create("drive");
    tcase_add_loop_test(tc, test_wrong_mode_rejected, 0, 3);
    tcase_add_test(tc, test_mode_zero_turns_off);
    tcase_add_test(tc, test_current_limit);
    tcase_add_test(tc, test_duty_limit);
    tcase_add_test(tc, test_watchdog);
    tcase_add_test(tc, test_encoder_quantisation);
    tcase_add_test(tc, test_wheel_counts_per_period);
    tcase_add_test(tc, test_wheel_counts_from_a_turning_wheel);
    tcase_add_test(tc, test_initial_status_and_bad_dlc);
    tcase_add_test(tc, test_second_commander_is_a_drive_fault);
    tcase_add_test(tc, test_second_commander_every_counter_offset);
    tcase_add_test(tc, test_sim_control_protected);
    tcase_add_test(tc, test_command_signal_equals_frame);
    suite_add_tcase(s, tc);
    return s;
}
