/* test_motor.c - the motor, drive and bearing model (host_sim/motor.h) and the
 * driven plant step: catalogue figures, energy balance, time constant, the
 * quasi-static current against the full R-L model, convergence. */
#include <math.h>
#include <string.h>

#include "../../host_sim/plant.h"
#include "suites.h"

/* Set B with the body made immovable (a test bench: the wheel alone). */
static plant_params_t bench(int friction)
{
    plant_params_t p = *plant_params_find("B");
    p.inertia = 1e9;
    p.mlg = 0.0;
    if (!friction) {
        p.motor.tc = p.motor.b = p.motor.cd = 0.0;
    }
    return p;
}

static void run(const plant_params_t *p, plant_state_t *x, double seconds, double te,
                unsigned n, const drive_cmd_t *cmd, drive_acc_t *acc)
{
    const pert_t none = {0};
    const long steps = lround(seconds / te);
    for (long k = 0; k < steps; k++) {
        plant_step_drive(p, x, (double)k * te, te, n, &none, 0.0, cmd, acc);
    }
}

/* Stall torque Kt V / R (at standstill, full duty) and no-load speed V / Ke,
 * measured on the simulated wheel, within 1 % of the catalogue formulas. */
START_TEST(test_stall_and_no_load)
{
    const plant_params_t p = bench(0);
    const motor_params_t *m = &p.motor;
    const drive_cmd_t full = {ACT_VOLTAGE, 1, 1.0};
    /* stall: the wheel's angular acceleration over a 10 us step from rest */
    plant_state_t x = {0};
    drive_acc_t acc = {0};
    const pert_t none = {0};
    plant_step_drive(&p, &x, 0.0, 1e-5, 1u, &none, 0.0, &full, &acc);
    const double stall = p.wheel_inertia * x.th2d / 1e-5;
    const double want_stall = m->kt * m->vbus / m->r;
    ck_assert_msg(fabs(stall - want_stall) < 0.01 * want_stall, "stall %.4g N m, Kt V/R %.4g",
                  stall, want_stall);
    ck_assert_double_eq_tol(want_stall, 0.917, 0.001); /* maxon: 918 mN m */
    /* no load: 8 wheel time constants (0.41 s each) from rest */
    x = (plant_state_t){0};
    run(&p, &x, 4.0, 0.005, 10u, &full, &acc);
    const double w0 = m->vbus / m->kt;
    ck_assert_msg(fabs(x.th2d - w0) < 0.01 * w0, "no-load %.2f rad/s, V/Ke %.2f", x.th2d, w0);
    /* with the bearing friction: Kt (V - Kt w) / R = Tf(w), solved by bisection */
    const plant_params_t pf = bench(1);
    double lo = 0.0, hi = w0;
    for (int i = 0; i < 100; i++) {
        const double w = 0.5 * (lo + hi);
        const double net = m->kt * (m->vbus - m->kt * w) / m->r - motor_friction(&pf.motor, w);
        *(net > 0.0 ? &lo : &hi) = w;
    }
    x = (plant_state_t){0};
    run(&pf, &x, 4.0, 0.005, 10u, &full, &acc);
    ck_assert_msg(fabs(x.th2d - lo) < 0.01 * lo, "no-load with friction %.2f, balance %.2f",
                  x.th2d, lo);
    /* the maxon catalogue's 6250 rpm includes its own friction; ours, 654 */
    ck_assert_msg(lo < w0 && lo > 0.95 * w0, "friction speed %.1f of %.1f", lo, w0);
}
END_TEST

/* The wheel's time constant R J / Kt^2 (voltage mode, no friction): the
 * speed reaches 1 - 1/e of its final value after one tau, within 1 %. */
START_TEST(test_wheel_time_constant)
{
    const plant_params_t p = bench(0);
    const motor_params_t *m = &p.motor;
    const double tau = m->r * p.wheel_inertia / (m->kt * m->kt);
    ck_assert_double_eq_tol(tau, 0.414, 0.001);
    const drive_cmd_t cmd = {ACT_VOLTAGE, 1, 0.5};
    plant_state_t x = {0};
    drive_acc_t acc = {0};
    const double te = 1e-4;
    const double target = (1.0 - exp(-1.0)) * 0.5 * m->vbus / m->kt;
    double t = 0.0;
    const pert_t none = {0};
    while (x.th2d < target && t < 5.0) {
        plant_step_drive(&p, &x, t, te, 2u, &none, 0.0, &cmd, &acc);
        t += te;
    }
    ck_assert_msg(fabs(t - tau) < 0.01 * tau, "63 %% after %.4f s, tau %.4f s", t, tau);
}
END_TEST

/* Energy: e_in = dE + copper + friction - W(C1), within 0.5 % of e_in, on
 * the whole pendulum under a stabilising PD in current mode, a perturbation
 * and a changing command (the terms of the balance all of one size). */
START_TEST(test_energy_balance)
{
    const plant_params_t p = *plant_params_find("B");
    const pert_t c1 = {.kind = PERT_SINE, .amplitude = 0.01, .freq = 0.7, .offset = 0.004};
    for (int mode = 0; mode < 2; mode++) {
        plant_state_t x = {0.03, 0.0, 0.0, 50.0};
        drive_acc_t acc = {0};
        const double e0 = plant_energy(&p, &x), te = 0.005;
        for (int k = 0; k < 600; k++) {
            const double t = k * te;
            /* PD on the angle plus a wheel-speed term, in N m */
            const double tq = 2.0 * x.th1 + 0.15 * x.th1d + 1e-4 * x.th2d;
            drive_cmd_t cmd = {mode ? ACT_VOLTAGE : ACT_CURRENT, 1, 0.0};
            if (mode == 0) {
                cmd.value = tq / p.motor.kt;
            } else {
                int clipped;
                const double i = tq / p.motor.kt;
                cmd.value = motor_duty(&p.motor, (p.motor.r * i + p.motor.kt * x.th2d) /
                                                     p.motor.vbus, &clipped);
            }
            plant_step_drive(&p, &x, t, te, 10u, &c1, 0.0, &cmd, &acc);
        }
        ck_assert_msg(fabs(x.th1) < 0.02, "mode %d: the PD did not hold the pendulum (%g)", mode,
                      x.th1);
        const double de = plant_energy(&p, &x) - e0;
        const double rhs = de + acc.e_cu + acc.e_fr - acc.w_c1;
        ck_assert_msg(acc.e_in > 0.1 && acc.e_cu > 0.01 && acc.e_fr > 0.01,
                      "mode %d: terms too small to test (in %g cu %g fr %g)", mode, acc.e_in,
                      acc.e_cu, acc.e_fr);
        ck_assert_msg(fabs(acc.e_in - rhs) < 0.005 * fabs(acc.e_in),
                      "mode %d: in %.6g J, dE %.6g + copper %.6g + friction %.6g - W(C1) %.6g = "
                      "%.6g", mode, acc.e_in, de, acc.e_cu, acc.e_fr, acc.w_c1, rhs);
    }
}
END_TEST

/* The full R-L model, integrated here with a step 100 times shorter than
 * L/R (explicit RK4 on i and the wheel, bench, no friction), against the
 * quasi-static current under a duty held over each 5 ms period. Returns the
 * largest wheel speed difference relative to the largest speed. steps = 0:
 * a smooth command (two sines, as a closed loop makes); 1: random steps of
 * up to 80 % of the supply every period, the harshest a drive can see. */
static double full_rl_error(double l_scale, int steps)
{
    plant_params_t p = bench(0);
    p.motor.l *= l_scale;
    const motor_params_t *m = &p.motor;
    const double te = 0.005, tau_e = m->l / m->r, h = tau_e / 100.0;
    const int sub = (int)ceil(te / h);
    const double hh = te / sub;
    double i = 0.0, w = 0.0;      /* full model */
    plant_state_t x = {0};        /* quasi-static */
    drive_acc_t acc = {0};
    const pert_t none = {0};
    double max_err = 0.0, max_w = 0.0;
    unsigned lcg = 12345u;
    for (int k = 0; k < 200; k++) {
        lcg = lcg * 1103515245u + 12345u;
        const double t = k * te;
        const double d = steps ? ((double)(lcg >> 16 & 0x7FFFu) / 32767.0) * 1.6 - 0.8
                               : 0.5 * sin(2.0 * M_PI * 3.0 * t) + 0.2 * sin(2.0 * M_PI * 11.0 * t);
        const double v = d * m->vbus;
        for (int s = 0; s < sub; s++) {
            /* RK4 of L i' = v - R i - Kt w, J w' = Kt i */
            double ki[4], kw[4], ii = i, ww = w;
            for (int st = 0; st < 4; st++) {
                ki[st] = (v - m->r * ii - m->kt * ww) / m->l;
                kw[st] = m->kt * ii / p.wheel_inertia;
                const double f = (st < 2) ? 0.5 : 1.0;
                ii = i + f * hh * ki[st];
                ww = w + f * hh * kw[st];
            }
            i += hh / 6.0 * (ki[0] + 2 * ki[1] + 2 * ki[2] + ki[3]);
            w += hh / 6.0 * (kw[0] + 2 * kw[1] + 2 * kw[2] + kw[3]);
        }
        const drive_cmd_t cmd = {ACT_VOLTAGE, 1, d};
        plant_step_drive(&p, &x, k * te, te, 10u, &none, 0.0, &cmd, &acc);
        max_err = fmax(max_err, fabs(x.th2d - w));
        max_w = fmax(max_w, fabs(w));
    }
    return max_err / max_w;
}

/* The current lags each change of the held duty by L/R, so the torque of a
 * period is off by at most (L/R)/Te of the change (7.7 % for set B at 5 ms):
 * the wheel speed error stays below that fraction of the swing for both
 * commands, and it halves with L (first order in L/R: the price of the
 * quasi-static choice, which vanishes as L/R does). */
START_TEST(test_quasi_static_current)
{
    const motor_params_t *m = &plant_params_find("B")->motor;
    const double bound = (m->l / m->r) / 0.005;
    for (int steps = 0; steps < 2; steps++) {
        const double e1 = full_rl_error(1.0, steps), e2 = full_rl_error(0.5, steps);
        ck_assert_msg(e1 < bound, "steps=%d: quasi-static vs R-L %.3g of the swing, bound %.3g",
                      steps, e1, bound);
        const double r = e1 / e2;
        ck_assert_msg(r > 1.7 && r < 2.3, "steps=%d: error with L %.3g, with L/2 %.3g: ratio "
                      "%.2f, want ~2", steps, e1, e2, r);
    }
}
END_TEST

/* The driven step converges with the sub-steps (RK4 on a smooth right-hand
 * side: voltage mode with friction): halving the sub-step divides the error
 * of the wheel speed and the angle by about 16. */
START_TEST(test_substep_convergence)
{
    const plant_params_t p = *plant_params_find("B");
    const pert_t c1 = {.kind = PERT_SINE, .amplitude = 0.005, .freq = 1.0};
    const drive_cmd_t cmd = {ACT_VOLTAGE, 1, 0.3};
    plant_state_t ref = {0.02, 0, 0, 30}, a = ref, b = ref;
    drive_acc_t acc = {0};
    plant_step_drive(&p, &ref, 0.0, 0.1, 2048u, &c1, 0.0, &cmd, &acc);
    plant_step_drive(&p, &a, 0.0, 0.1, 8u, &c1, 0.0, &cmd, &acc);
    plant_step_drive(&p, &b, 0.0, 0.1, 16u, &c1, 0.0, &cmd, &acc);
    const double ea = fabs(a.th2d - ref.th2d), eb = fabs(b.th2d - ref.th2d);
    ck_assert_msg(ea / eb > 12.0 && ea / eb < 20.0, "wheel speed error ratio %.2f (%.3g/%.3g)",
                  ea / eb, ea, eb);
    const double fa = fabs(a.th1 - ref.th1), fb = fabs(b.th1 - ref.th1);
    ck_assert_msg(fa / fb > 12.0 && fa / fb < 20.0, "angle error ratio %.2f", fa / fb);
}
END_TEST

/* Current mode: the command is clamped to i_max, held while R i + Kt w fits
 * in the supply, and beyond it the full supply pushes what it can. */
START_TEST(test_current_mode_limits)
{
    const motor_params_t *m = &plant_params_find("B")->motor;
    motor_out_t o;
    drive_cmd_t c = {ACT_CURRENT, 1, 2.0};
    motor_eval(m, &c, 100.0, &o);
    ck_assert_double_eq_tol(o.i, 2.0, 1e-12);
    ck_assert_double_eq_tol(o.v, m->r * 2.0 + m->kt * 100.0, 1e-12);
    ck_assert_uint_eq(o.i_limit | o.v_limit, 0u);
    c.value = 5.0; /* beyond the 3.486 A limit */
    motor_eval(m, &c, 0.0, &o);
    ck_assert_double_eq_tol(o.i, m->i_max, 1e-12);
    ck_assert_uint_eq(o.i_limit, 1u);
    ck_assert_double_eq_tol(o.tm, m->kt * m->i_max, 1e-9);
    /* at 600 rad/s, 3 A needs 2.83 + 21.6 = 24.4 V > 24 V */
    c.value = 3.0;
    motor_eval(m, &c, 600.0, &o);
    ck_assert_uint_eq(o.v_limit, 1u);
    ck_assert_double_eq_tol(o.v, m->vbus, 1e-12);
    ck_assert_double_eq_tol(o.i, (m->vbus - m->kt * 600.0) / m->r, 1e-12);
    /* braking the same wheel needs little voltage: no limit */
    c.value = -3.0;
    motor_eval(m, &c, 600.0, &o);
    ck_assert_uint_eq(o.v_limit | o.i_limit, 0u);
    /* off: open terminals, no current, the friction still acts */
    c.on = 0;
    motor_eval(m, &c, 100.0, &o);
    ck_assert_double_eq(o.i, 0.0);
    ck_assert(o.tf > m->tc);
    ck_assert_double_eq_tol(motor_torque_limit(m, ACT_CURRENT), m->kt * m->i_max, 1e-12);
    ck_assert_double_eq_tol(motor_speed_limit(m, ACT_CURRENT), m->vbus / m->kt, 1e-9);
    ck_assert(isinf(motor_torque_limit(m, ACT_IDEAL)));
}
END_TEST

START_TEST(test_duty_quantisation)
{
    motor_params_t m = plant_params_find("B")->motor; /* 12 bits */
    int clipped;
    ck_assert_double_eq_tol(motor_duty(&m, 0.3, &clipped), round(0.3 * 4095.0) / 4095.0, 1e-15);
    ck_assert_int_eq(clipped, 0);
    ck_assert_double_eq_tol(motor_duty(&m, -0.3, &clipped), -round(0.3 * 4095.0) / 4095.0, 1e-15);
    ck_assert_double_eq(motor_duty(&m, 1.7, &clipped), 1.0);
    ck_assert_int_eq(clipped, 1);
    ck_assert_double_eq(motor_duty(&m, -3.0, &clipped), -1.0);
    ck_assert_double_eq(motor_duty(&m, NAN, &clipped), 0.0);
    m.duty_bits = 8u;
    ck_assert_double_eq(motor_duty(&m, 0.001, &clipped), 0.0); /* below half an LSB */
    m.duty_bits = 0u;
    ck_assert_double_eq(motor_duty(&m, 0.123456789, &clipped), 0.123456789);
}
END_TEST

/* The ideal drive is the paper's plant step, bit for bit. */
START_TEST(test_ideal_is_plant_step)
{
    const plant_params_t *p = plant_params_find("A");
    const pert_t c1 = {.kind = PERT_CONSTANT, .value = 0.005};
    plant_state_t a = {0.03, 0.1, 0.0, 5.0}, b = a;
    drive_acc_t acc = {0};
    const drive_cmd_t cmd = {ACT_IDEAL, 1, 0.0123};
    plant_step(p, &a, 0.1, 0.005, 10u, &c1, 0.001, 0.0123);
    plant_step_drive(p, &b, 0.1, 0.005, 10u, &c1, 0.001, &cmd, &acc);
    ck_assert(memcmp(&a, &b, sizeof a) == 0);
}
END_TEST

Suite *motor_suite(void)
{
    Suite *s = suite_create("motor");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_stall_and_no_load);
    tcase_add_test(tc, test_wheel_time_constant);
    tcase_add_test(tc, test_energy_balance);
    tcase_add_test(tc, test_quasi_static_current);
    tcase_add_test(tc, test_substep_convergence);
    tcase_add_test(tc, test_current_mode_limits);
    tcase_add_test(tc, test_duty_quantisation);
    tcase_add_test(tc, test_ideal_is_plant_step);
    suite_add_tcase(s, tc);
    return s;
}
