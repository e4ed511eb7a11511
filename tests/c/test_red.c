/* test_red.c - Levant differentiator: accuracy orders in the sampling step and
 * in the noise amplitude (Levant 2003), by ratios, not magic numbers. */
#include <math.h>
#include <stdio.h>

#include "../../firmware/core/iwip_err.h"
#include "../../firmware/core/red_f32.h"
#include "suites.h"

/* f = sin t + 0.5 cos 1.3t, |f'''| <= 2.1 <= L = 5 */
static double sig(double t, int i)
{
    const double a = 1.3;
    switch (i) {
    case 0: return sin(t) + 0.5 * cos(a * t);
    case 1: return cos(t) - 0.5 * a * sin(a * t);
    default: return -sin(t) - 0.5 * a * a * cos(a * t);
    }
}

/* Max |z_i - f^(i)| over t in [20, 40] s, sub-steps and discretisation given. */
static void max_errors_cfg(double tau, double noise, bool taylor, uint16_t substeps,
                           uint8_t disc, double err[3])
{
    red_f32_cfg_t c;
    red_f32_cfg_default(&c);
    c.L = 5.0f;
    c.eps = 0.0f; /* exact sign: the theory's differentiator */
    c.taylor = taylor;
    c.substeps = substeps;
    c.disc = disc;
    red_f32_t d;
    ck_assert_int_eq(red_f32_init(&d, &c, (float)tau), IWIP_OK);
    red_f32_reset(&d, (float)sig(0, 0), (float)sig(0, 1), (float)sig(0, 2));
    err[0] = err[1] = err[2] = 0.0;
    const long n = lround(40.0 / tau);
    for (long k = 0; k < n; k++) {
        const double t = (double)k * tau;
        red_f32_step(&d, (float)(sig(t, 0) + noise * sin(300.0 * t)), 1, 0.0f);
        const double t1 = (double)(k + 1) * tau;
        if (t1 >= 20.0) {
            for (int i = 0; i < 3; i++) {
                const double e = fabs((double)d.z[i] - sig(t1, i));
                err[i] = e > err[i] ? e : err[i];
            }
        }
    }
}

/* one explicit step per period: the shipped discretisation (cubli.ini) */
static void max_errors(double tau, double noise, bool taylor, double err[3])
{
    max_errors_cfg(tau, noise, taylor, 1u, RED_DISC_EXPLICIT, err);
}

static void assert_ratio(double r, double lo, double hi, const char *what)
{
    ck_assert_msg(r >= lo && r <= hi, "%s: ratio %.3f outside [%.2f, %.2f]", what, r, lo, hi);
}

/* Halving tau divides the errors by ~2^3, 2^2, 2^1 (Livne-Levant discretisation). */
START_TEST(test_sampling_orders)
{
    double a[3], b[3];
    max_errors(0.02, 0.0, true, a);
    max_errors(0.01, 0.0, true, b);
    assert_ratio(a[0] / b[0], 5.5, 11.0, "z0 ~ tau^3");
    assert_ratio(a[1] / b[1], 2.8, 5.5, "z1 ~ tau^2");
    assert_ratio(a[2] / b[2], 1.4, 2.8, "z2 ~ tau^1");
}
END_TEST

/* Plain Euler loses an order on z1 (a finding documented in the README). */
START_TEST(test_plain_euler_z1_first_order)
{
    double a[3], b[3];
    max_errors(0.02, 0.0, false, a);
    max_errors(0.01, 0.0, false, b);
    assert_ratio(a[0] / b[0], 5.5, 11.0, "z0 ~ tau^3");
    assert_ratio(a[1] / b[1], 1.4, 2.8, "z1 ~ tau^1 with plain Euler");
}
END_TEST

/* Noise eps x8 multiplies the errors by ~8, 4, 2: eps, eps^(2/3), eps^(1/3)
 * (the shipped discretisation: Taylor term, one step, exact sign). */
START_TEST(test_noise_orders)
{
    double a[3], b[3];
    max_errors(1e-3, 1e-4, true, a);
    max_errors(1e-3, 8e-4, true, b);
    assert_ratio(b[0] / a[0], 5.5, 11.0, "z0 ~ eps");
    assert_ratio(b[1] / a[1], 2.8, 5.5, "z1 ~ eps^(2/3)");
    assert_ratio(b[2] / a[2], 1.4, 2.8, "z2 ~ eps^(1/3)");
}
END_TEST

/* The sub-step question (docs/design.md): 4 Euler sub-steps with the sample
 * held are worse than one step at the same period, and lose the orders
 * (measured at 5 ms: z2 error 0.15 against 0.04; halving the period no
 * longer halves it).  This is why one step ships. */
START_TEST(test_held_substeps_lose_orders)
{
    double one[3], four[3], four_half[3];
    max_errors_cfg(0.005, 0.0, true, 1u, RED_DISC_EXPLICIT, one);
    max_errors_cfg(0.005, 0.0, true, 4u, RED_DISC_EXPLICIT, four);
    max_errors_cfg(0.0025, 0.0, true, 4u, RED_DISC_EXPLICIT, four_half);
    fprintf(stderr, "red at 5 ms, 1 step: %.2e %.2e %.2e; 4 held sub-steps: %.2e %.2e %.2e; "
                    "at 2.5 ms: %.2e %.2e %.2e\n", one[0], one[1], one[2], four[0], four[1],
            four[2], four_half[0], four_half[1], four_half[2]);
    for (int i = 0; i < 3; i++) {
        ck_assert_msg(four[i] > 2.0 * one[i], "z%d: 4 sub-steps %g vs 1 step %g", i, four[i], one[i]);
    }
    ck_assert_msg(four[2] / four_half[2] < 1.4, "z2 with held sub-steps: ratio %g",
                  four[2] / four_half[2]);
}
END_TEST

/* The implicit form: its orders in the step, measured (backward Euler on the
 * non-recursive form: z0 exact on the sample inside the dead zone, z1 and z2
 * first order), and its error under noise against the explicit one. */
START_TEST(test_implicit_orders)
{
    double a[3], b[3], ne[3], ni[3];
    max_errors_cfg(0.02, 0.0, true, 1u, RED_DISC_IMPLICIT, a);
    max_errors_cfg(0.01, 0.0, true, 1u, RED_DISC_IMPLICIT, b);
    fprintf(stderr, "red implicit: tau 20 ms %.2e %.2e %.2e, 10 ms %.2e %.2e %.2e\n", a[0], a[1],
            a[2], b[0], b[1], b[2]);
    assert_ratio(a[1] / b[1], 1.4, 5.5, "implicit z1 at least ~tau");
    assert_ratio(a[2] / b[2], 1.4, 2.8, "implicit z2 ~ tau");
    max_errors_cfg(1e-3, 8e-4, true, 1u, RED_DISC_EXPLICIT, ne);
    max_errors_cfg(1e-3, 8e-4, true, 1u, RED_DISC_IMPLICIT, ni);
    fprintf(stderr, "red noise 8e-4: explicit %.2e %.2e %.2e implicit %.2e %.2e %.2e\n", ne[0],
            ne[1], ne[2], ni[0], ni[1], ni[2]);
    for (int i = 1; i < 3; i++) {
        ck_assert_msg(ni[i] < 2.0 * ne[i], "z%d under noise: implicit %g explicit %g", i, ni[i],
                      ne[i]);
    }
}
END_TEST

/* Every implicit step's posterior satisfies its defining inclusion (red_f32.h):
 * the three equations with s in [-1, 1], and s = sign(e+) where e+ != 0. */
START_TEST(test_implicit_inclusion)
{
    red_f32_cfg_t c;
    red_f32_cfg_default(&c);
    c.disc = RED_DISC_IMPLICIT;
    c.eps = 0.0f;
    c.L = 50.0f;
    c.mode = RED_MODE_OBSERVER;
    c.model_a = 99.4f;
    red_f32_t d;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_OK);
    const double h = 0.005, L = 50.0, k1 = 2.0, k2 = 1.5 * sqrt(2.0), k3 = 1.1;
    unsigned st = 99u;
    int inside = 0;
    for (int i = 0; i < 20000; i++) {
        st = st * 1103515245u + 12345u;
        const double r1 = (double)((st >> 8) & 0xFFFFu) / 65535.0 - 0.5;
        st = st * 1103515245u + 12345u;
        const double r2 = (double)((st >> 8) & 0xFFFFu) / 65535.0 - 0.5;
        /* a bounded state (an angle in +-0.5 rad, where the sine is exact to float),
         * and a sample near its prediction at scales from the dead zone to far out */
        red_f32_reset(&d, (float)(r1 * 0.9), (float)(r2 * 4.0), (float)((r1 - r2) * 20.0));
        const double y = (double)d.z[0] + h * d.z[1] + r1 * pow(10.0, -8.0 + 7.0 * (r2 + 0.5));
        const double u = 3.0 * r2;
        const double z0 = d.zp[0], z1 = d.zp[1], z2 = d.zp[2];
        red_f32_step(&d, (float)y, 1, (float)u);
        const double b = 99.4 * sin((double)(float)y) + (double)(float)u;
        const double e = (double)d.zp[0] - (double)(float)y, s = d.is;
        ck_assert(s >= -1.0 && s <= 1.0);
        const double tol0 = 2e-7 * (1.0 + fabs(z0));
        if (fabs(e) > tol0) {
            ck_assert_msg(s == (e < 0 ? -1.0 : 1.0), "s %g for e+ %g", s, e);
        } else {
            inside++;
        }
        /* |e+|^(1/3) = h L^(1/3) x: from the step's own x, since a float z0+ - y
         * cannot resolve an e+ below the sample's ulp; e+ itself checked apart */
        const double r3 = h * cbrt(L) * (double)d.ix;
        ck_assert_msg(fabs(e - s * r3 * r3 * r3) <= 2.0 * (double)nextafterf(fabsf((float)y) + 1e-30f,
                                                                         INFINITY) -
                                                      2.0 * fabs((double)(float)y) + 1e-12,
                      "e+ %g vs s x^3 h^3 L %g", e, s * r3 * r3 * r3);
        const double c1 = k2 * pow(L, 2.0 / 3.0) * r3 * s;
        const double c0 = k1 * cbrt(L) * r3 * r3 * s;
        const double r_z2 = d.zp[2] - (z2 - h * k3 * L * s);
        const double r_z1 = d.zp[1] - (z1 + h * (d.zp[2] + b - c1));
        const double r_z0 = d.zp[0] - (z0 + h * (d.zp[1] - c0));
        const double t2 = fabs(z2) + h * k3 * L;
        const double t1 = fabs(z1) + h * (fabs(d.zp[2]) + fabs(b) + fabs(c1));
        /* + |p|: the cubic is solved to float precision relative to P = |p| / (h^3 L) */
        const double pp = z0 + h * z1 + h * h * (z2 + b) - (double)(float)y;
        const double t0 = fabs(z0) + h * (fabs(d.zp[1]) + fabs(c0)) + fabs(pp);
        ck_assert_msg(fabs(r_z2) < 1e-6 * t2, "z2 residual %g (terms %g)", r_z2, t2);
        ck_assert_msg(fabs(r_z1) < 1e-5 * t1, "z1 residual %g (terms %g)", r_z1, t1);
        ck_assert_msg(fabs(r_z0) < 1e-6 * t0, "z0 residual %g (terms %g)", r_z0, t0);
    }
    ck_assert_msg(inside > 100 && inside < 19900, "dead zone cases %d", inside); /* both branches */
}
END_TEST

START_TEST(test_init_rejects)
{
    red_f32_cfg_t c;
    red_f32_t d;
    red_f32_cfg_default(&c);
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_OK);
    c.L = 0.0f;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
    red_f32_cfg_default(&c);
    ck_assert_int_eq(red_f32_init(&d, &c, NAN), IWIP_EINVAL); /* dt */
    ck_assert_int_eq(red_f32_init(&d, &c, 0.0f), IWIP_EINVAL);
    red_f32_cfg_default(&c);
    c.substeps = 0;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
    red_f32_cfg_default(&c);
    c.eps = -1.0f;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
    red_f32_cfg_default(&c);
    c.mode = (enum red_mode)7;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
    red_f32_cfg_default(&c); /* implicit: no smoothing, no sub-steps, no filter */
    c.disc = RED_DISC_IMPLICIT;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL); /* eps 1e-4 */
    c.eps = 0.0f;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_OK);
    c.substeps = 2;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
    c.substeps = 1;
    c.disc = 2;
    ck_assert_int_eq(red_f32_init(&d, &c, 0.005f), IWIP_EINVAL);
}
END_TEST

/* A missing (NaN) sample is a pure prediction: same as feeding y = z0. */
START_TEST(test_nan_sample_is_prediction)
{
    red_f32_cfg_t c;
    red_f32_t a, b, f;
    red_f32_cfg_default(&c);
    ck_assert_int_eq(red_f32_init(&a, &c, 0.005f), IWIP_OK);
    ck_assert_int_eq(red_f32_init(&b, &c, 0.005f), IWIP_OK);
    ck_assert_int_eq(red_f32_init(&f, &c, 0.005f), IWIP_OK);
    red_f32_reset(&a, 0.1f, 0.2f, 0.3f);
    red_f32_reset(&b, 0.1f, 0.2f, 0.3f);
    red_f32_reset(&f, 0.1f, 0.2f, 0.3f);
    red_f32_step(&a, NAN, 1, 0.0f); /* a NaN flagged fresh: still missing */
    red_f32_step(&f, 5.0f, 0, 0.0f); /* not fresh: the value is ignored */
    red_f32_step(&b, 0.1f, 1, 0.0f); /* y = z0: zero innovation */
    for (int i = 0; i < 3; i++) {
        ck_assert(isfinite(a.z[i]));
        ck_assert_float_eq(a.z[i], b.z[i]);
        ck_assert_float_eq(f.z[i], b.z[i]);
    }
}
END_TEST

/* Observer mode: z2 converges to a constant zeta and the output acceleration
 * includes the model term. */
START_TEST(test_observer_estimates_zeta)
{
    const double a = 77.6, zeta = 0.7, tau = 0.005;
    red_f32_cfg_t c;
    red_f32_t d;
    red_f32_cfg_default(&c);
    c.mode = RED_MODE_OBSERVER;
    c.model_a = (float)a;
    c.L = 20.0f;
    c.taylor = true;
    c.substeps = 4;
    ck_assert_int_eq(red_f32_init(&d, &c, (float)tau), IWIP_OK);
    /* theta'' = a sin theta + u + zeta with u = -a sin theta - zeta + 0.5 cos t */
    double th = 0.0, thd = 0.0;
    red_f32_reset(&d, 0.0f, 0.0f, 0.0f);
    for (int k = 0; k < 2000; k++) {
        const double t = k * tau;
        const double u = -a * sin(th) - zeta + 0.5 * cos(t);
        red_f32_step(&d, (float)th, 1, (float)u);
        for (int s = 0; s < 10; s++) { /* fine Euler for the test signal */
            const double acc = a * sin(th) + u + zeta;
            th += tau / 10 * thd;
            thd += tau / 10 * acc;
        }
    }
    ck_assert_msg(fabs(red_f32_zeta(&d, 0.0f) - zeta) < 0.05, "zeta_hat %g", (double)d.z[2]);
}
END_TEST

Suite *red_suite(void)
{
    Suite *s = suite_create("red_f32");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_sampling_orders);
    tcase_add_test(tc, test_plain_euler_z1_first_order);
    tcase_add_test(tc, test_noise_orders);
    tcase_add_test(tc, test_held_substeps_lose_orders);
    tcase_add_test(tc, test_implicit_orders);
    tcase_add_test(tc, test_implicit_inclusion);
    tcase_add_test(tc, test_init_rejects);
    tcase_add_test(tc, test_nan_sample_is_prediction);
    tcase_add_test(tc, test_observer_estimates_zeta);
    suite_add_tcase(s, tc);
    return s;
}
