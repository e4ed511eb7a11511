/* test_feasible.c - what a scenario asks of its actuator (host_sim/feasible.h)
 * against hand computations: the sine reference's torque and wheel speed on
 * set B, a constant perturbation's linear growth of the wheel speed, the
 * limits of the ideal and the motor drives, the bearing friction. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../host_sim/feasible.h"
#include "suites.h"

/* set B (host_sim/plant_sets.h) */
#define SET_B (plant_params_find("B"))
#define MLG (SET_B->mlg)
#define INERTIA (SET_B->inertia)
#define I2 (SET_B->wheel_inertia)

/* the paper calibration's reference: 5 deg, 3 s, phase 0 */
#define AMP (5.0 * M_PI / 180.0)
#define W (2.0 * M_PI / 3.0)

static const char *k_base =
    "[firmware]\ncalibration = paper\n[run]\nduration_s = %g\n"
    "[plant]\nparams = B\nactuator = %s\n[perturbation]\n%s\n[noise]\nseed = 1\n";

/* feasible_compute on set B with this actuator, perturbation text and
 * duration (and --set overrides) */
static feasible_t need(const char *actuator, const char *pert, double duration,
                       const char *const *sets, int nsets)
{
    static scenario_t s;
    char text[1024], path[96], err[SCENARIO_ERR_LEN];
    snprintf(path, sizeof path, "/tmp/iwip_feas_%d.ini", (int)getpid());
    snprintf(text, sizeof text, k_base, duration, actuator, pert);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    const int rc = scenario_open(&s, path, "scenarios", NULL, "firmware/config", sets, nsets, err);
    unlink(path);
    ck_assert_msg(rc == 0, "%s", err);
    plant_truth_t t;
    scenario_plant_truth(&s, &t);
    ck_assert_double_eq(t.p.mlg, MLG);
    ck_assert_double_eq(t.p.wheel_inertia, I2);
    feasible_t out;
    feasible_compute(&s, &t, &out);
    return out;
}

/* integral_0^pi sin(a sin x) dx by Simpson's rule on 20000 intervals */
static double struve_integral(double a)
{
    const int n = 20000;
    const double h = M_PI / n;
    double sum = 0.0;
    for (int i = 0; i <= n; i++) {
        const double v = sin(a * sin(i * h));
        sum += (i == 0 || i == n) ? v : (i % 2 ? 4.0 * v : 2.0 * v);
    }
    return sum * h / 3.0;
}

/* The sine reference from rest, no perturbation, the ideal drive:
 *   C2 = mlg sin r - I r'' = mlg sin(A sin Wt) + I A W^2 sin Wt, peak at Wt = pi/2;
 *   w  = [(I + i2) A W (1 - cos Wt) + mlg int_0^t sin r] / i2 (H(0) = (I + i2) r'(0)),
 *        peak at Wt = pi: [2 (I + i2) A W + (mlg / W) int_0^pi sin(A sin x) dx] / i2.
 * Both within 2e-5 of feasible_compute (its trapezoid at h = te: (h W)^2 / 12 = 9e-6); the small-angle forms (mlg + I W^2) A
 * and 2 k_ff A W (k_ff = mlg/(i2 W^2) + I/i2 + 1, mom_f32.h) within 1 %. */
START_TEST(test_sine_from_rest)
{
    const feasible_t f = need("ideal", "kind = none", 3.0, NULL, 0);
    const double tq = MLG * sin(AMP) + INERTIA * AMP * W * W;
    const double ws = (2.0 * (INERTIA + I2) * AMP * W + MLG / W * struve_integral(AMP)) / I2;
    ck_assert_msg(fabs(f.torque_nm - tq) <= 2e-5 * tq, "torque %.9g, by hand %.9g", f.torque_nm,
                  tq);
    ck_assert_msg(fabs(f.wheel_speed_rad_s - ws) <= 2e-5 * ws, "wheel %.9g, by hand %.9g",
                  f.wheel_speed_rad_s, ws);
    const double tq_small = (MLG + INERTIA * W * W) * AMP;
    const double k_ff = MLG / (I2 * W * W) + INERTIA / I2 + 1.0;
    const double ws_small = 2.0 * k_ff * AMP * W;
    ck_assert_msg(fabs(f.torque_nm - tq_small) <= 0.01 * tq_small, "torque %g, small-angle %g",
                  f.torque_nm, tq_small);
    ck_assert_msg(fabs(f.wheel_speed_rad_s - ws_small) <= 0.01 * ws_small,
                  "wheel %g, small-angle %g", f.wheel_speed_rad_s, ws_small);
    /* the numbers of mom_f32.h and docs: 36.7 rad/s peak of w_ff, twice from rest */
    ck_assert_double_eq_tol(k_ff * AMP * W, 36.7, 0.05);
    ck_assert_double_eq_tol(f.torque_nm, 0.0436, 0.0001);
    /* a run shorter than half a period does not reach the peak */
    const feasible_t g = need("ideal", "kind = none", 1.0, NULL, 0);
    ck_assert_double_lt(g.wheel_speed_rad_s, 0.8 * f.wheel_speed_rad_s);
    /* the ideal drive: no limit */
    ck_assert(isinf(f.torque_limit_nm) && f.torque_limit_nm > 0.0);
    ck_assert(isinf(f.speed_limit_rad_s) && f.speed_limit_rad_s > 0.0);
}
END_TEST

/* A constant C1 = d: H grows by d t, so the wheel speed needed grows as
 * d t / i2. Without the reference (amplitude 0) exactly d T / i2 and torque
 * d; with it, 3 s more of the run (a whole period) add exactly 3 d / i2. */
START_TEST(test_constant_grows_linearly)
{
    const double d = 0.00526;
    const char *flat[] = {"calib.amplitude_deg=0"};
    for (int n = 1; n <= 3; n++) {
        const double T = 2.0 * n;
        const feasible_t f = need("ideal", "kind = constant\nvalue_nm = 0.00526", T, flat, 1);
        ck_assert_msg(fabs(f.wheel_speed_rad_s - d * T / I2) <= 1e-9 * d * T / I2,
                      "T %g: wheel %.9g, d T / i2 %.9g", T, f.wheel_speed_rad_s, d * T / I2);
        ck_assert_double_eq_tol(f.torque_nm, d, 1e-15);
    }
    const feasible_t a = need("ideal", "kind = constant\nvalue_nm = 0.00526", 3.0, NULL, 0);
    const feasible_t b = need("ideal", "kind = constant\nvalue_nm = 0.00526", 6.0, NULL, 0);
    const double grow = b.wheel_speed_rad_s - a.wheel_speed_rad_s;
    ck_assert_msg(fabs(grow - 3.0 * d / I2) <= 1e-6 * 3.0 * d / I2, "grew %.9g, 3 d / i2 %.9g",
                  grow, 3.0 * d / I2);
    /* the other sign: the peak |w| is then the perturbation's end value */
    const feasible_t c = need("ideal", "kind = constant\nvalue_nm = -0.05", 6.0, flat, 1);
    ck_assert_double_eq_tol(c.wheel_speed_rad_s, 0.05 * 6.0 / I2, 1e-9 * 0.05 * 6.0 / I2);
    /* a start later in the run: the growth from then on, within the
     * trapezoid at the jump (half a sample, h d / (2 i2), h = te = 5 ms) */
    const feasible_t s = need("ideal", "kind = constant\nvalue_nm = 0.00526\nstart_s = 2", 6.0,
                              flat, 1);
    ck_assert_double_eq_tol(s.wheel_speed_rad_s, d * 4.0 / I2, 0.5 * 0.005 * d / I2 + 1e-9);
}
END_TEST

/* A motor drive: its limits (Kt min(i_max, vbus/R), vbus/Kt), and the
 * bearing friction at the wheel speed added to the torque needed:
 * amplitude 0, C1 = d over T: C2 = d + Tf(d T / i2) at the end (Tf rises
 * with w), Tf = tc tanh(w / w_s) + b w + cd w |w| with set B's bearing. */
START_TEST(test_motor_drive_friction_and_limits)
{
    const char *flat[] = {"calib.amplitude_deg=0"};
    const double d = 0.02, T = 4.0, w = d * T / I2;
    const feasible_t ideal = need("ideal", "kind = constant\nvalue_nm = 0.02", T, flat, 1);
    const feasible_t cur = need("current", "kind = constant\nvalue_nm = 0.02", T, flat, 1);
    const feasible_t vol = need("voltage", "kind = constant\nvalue_nm = 0.02", T, flat, 1);
    const motor_params_t *mb = &SET_B->motor;
    const double tf = mb->tc * tanh(w / mb->w_s) + mb->b * w + mb->cd * w * w;
    ck_assert_double_eq_tol(ideal.torque_nm, d, 1e-15);
    ck_assert_msg(fabs(cur.torque_nm - (d + tf)) <= 1e-9, "current drive %.9g, d + Tf %.9g",
                  cur.torque_nm, d + tf);
    ck_assert_double_eq(vol.torque_nm, cur.torque_nm);
    ck_assert_double_eq(cur.wheel_speed_rad_s, ideal.wheel_speed_rad_s); /* speed: physics only */
    ck_assert_double_eq_tol(cur.torque_limit_nm, mb->kt * mb->i_max, 1e-12);
    ck_assert_double_eq_tol(cur.speed_limit_rad_s, mb->vbus / mb->kt, 1e-9);
    ck_assert_double_eq(vol.torque_limit_nm, cur.torque_limit_nm);
    /* the sine: friction adds, it never takes away from the peak here */
    const feasible_t si = need("ideal", "kind = none", 3.0, NULL, 0);
    const feasible_t sc = need("current", "kind = none", 3.0, NULL, 0);
    ck_assert_double_gt(sc.torque_nm, si.torque_nm + 1e-3);
    ck_assert_double_lt(sc.torque_nm, si.torque_nm + mb->tc + mb->b * 80.0 + mb->cd * 6400.0);
}
END_TEST

/* The initial wheel speed is part of H(0): the wheel starts there. */
START_TEST(test_initial_wheel_speed)
{
    const char *sets[] = {"calib.amplitude_deg=0", "plant.wheel_speed_0_rad_s=-100"};
    const feasible_t f = need("ideal", "kind = none", 2.0, sets, 2);
    ck_assert_double_eq_tol(f.wheel_speed_rad_s, 100.0, 1e-9);
    ck_assert_double_eq_tol(f.torque_nm, 0.0, 1e-15);
}
END_TEST

static const char *printed(const feasible_t *f)
{
    static char buf[512];
    FILE *m = fmemopen(buf, sizeof buf, "w");
    ck_assert_ptr_nonnull(m);
    feasible_print(m, f);
    fclose(m);
    return buf;
}

/* The verdict: the ideal drive has no limit; a motor drive is feasible, or
 * says which limit is exceeded (the wheel against 80 % of vbus/Kt). */
START_TEST(test_print_verdict)
{
    const feasible_t i = need("ideal", "kind = none", 3.0, NULL, 0);
    ck_assert_ptr_nonnull(strstr(printed(&i), "(ideal drive: no limit)"));
    const feasible_t ok = need("current", "kind = none", 3.0, NULL, 0);
    ck_assert_msg(strstr(printed(&ok), ": feasible\n") != NULL, "%s", printed(&ok));
    /* 0.05 N m for 7 s: 614 rad/s > 533 */
    const feasible_t ws = need("current", "kind = constant\nvalue_nm = 0.05", 7.0, NULL, 0);
    ck_assert_double_gt(ws.wheel_speed_rad_s, 0.8 * ws.speed_limit_rad_s);
    ck_assert_double_lt(ws.torque_nm, ws.torque_limit_nm);
    ck_assert_msg(strstr(printed(&ws), "wheel speed beyond 80 % of the limit") != NULL, "%s",
                  printed(&ws));
    const feasible_t tq = need("current", "kind = constant\nvalue_nm = 0.2", 0.5, NULL, 0);
    ck_assert_msg(strstr(printed(&tq), ": torque beyond the limit\n") != NULL, "%s", printed(&tq));
    const feasible_t both = need("current", "kind = constant\nvalue_nm = 0.2", 3.0, NULL, 0);
    ck_assert_msg(strstr(printed(&both), "torque and wheel speed beyond the limits") != NULL, "%s",
                  printed(&both));
}
END_TEST

Suite *feasible_suite(void)
{
    Suite *s = suite_create("feasible");
    TCase *tc = tcase_create("physics");
    tcase_add_test(tc, test_sine_from_rest);
    tcase_add_test(tc, test_constant_grows_linearly);
    tcase_add_test(tc, test_motor_drive_friction_and_limits);
    tcase_add_test(tc, test_initial_wheel_speed);
    tcase_add_test(tc, test_print_verdict);
    suite_add_tcase(s, tc);
    return s;
}
