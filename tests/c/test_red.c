/* test_red.c - Levant differentiator: accuracy orders in the sampling step and
 * in the noise amplitude (Levant 2003), by ratios, not magic numbers. */
#include <math.h>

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

/* Max |z_i - f^(i)| over t in [20, 40] s. */
static void max_errors(double tau, double noise, bool taylor, double err[3])
{
    red_f32_cfg_t c;
    red_f32_cfg_default(&c, (float)tau);
    c.L = 5.0f;
    c.eps = 0.0f; /* exact sign: the theory's differentiator */
    c.taylor = taylor;
    red_f32_t d;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_OK);
    red_f32_reset(&d, (float)sig(0, 0), (float)sig(0, 1), (float)sig(0, 2));
    err[0] = err[1] = err[2] = 0.0;
    const long n = lround(40.0 / tau);
    for (long k = 0; k < n; k++) {
        const double t = (double)k * tau;
        red_f32_step(&d, (float)(sig(t, 0) + noise * sin(300.0 * t)), 0.0f);
        const double t1 = (double)(k + 1) * tau;
        if (t1 >= 20.0) {
            for (int i = 0; i < 3; i++) {
                const double e = fabs((double)d.z[i] - sig(t1, i));
                err[i] = e > err[i] ? e : err[i];
            }
        }
    }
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

/* Noise eps x8 multiplies the errors by ~8, 4, 2: eps, eps^(2/3), eps^(1/3). */
START_TEST(test_noise_orders)
{
    double a[3], b[3];
    max_errors(1e-3, 1e-4, false, a);
    max_errors(1e-3, 8e-4, false, b);
    assert_ratio(b[0] / a[0], 5.5, 11.0, "z0 ~ eps");
    assert_ratio(b[1] / a[1], 2.8, 5.5, "z1 ~ eps^(2/3)");
    assert_ratio(b[2] / a[2], 1.4, 2.8, "z2 ~ eps^(1/3)");
}
END_TEST

START_TEST(test_init_rejects)
{
    red_f32_cfg_t c;
    red_f32_t d;
    red_f32_cfg_default(&c, 0.005f);
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_OK);
    c.L = 0.0f;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_EINVAL);
    red_f32_cfg_default(&c, NAN);
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_EINVAL);
    red_f32_cfg_default(&c, 0.005f);
    c.substeps = 0;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_EINVAL);
    red_f32_cfg_default(&c, 0.005f);
    c.eps = -1.0f;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_EINVAL);
    red_f32_cfg_default(&c, 0.005f);
    c.mode = (enum red_mode)7;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_EINVAL);
}
END_TEST

/* A missing (NaN) sample is a pure prediction: same as feeding y = z0. */
START_TEST(test_nan_sample_is_prediction)
{
    red_f32_cfg_t c;
    red_f32_t a, b;
    red_f32_cfg_default(&c, 0.005f);
    ck_assert_int_eq(red_f32_init(&a, &c), IWIP_OK);
    ck_assert_int_eq(red_f32_init(&b, &c), IWIP_OK);
    red_f32_reset(&a, 0.1f, 0.2f, 0.3f);
    red_f32_reset(&b, 0.1f, 0.2f, 0.3f);
    red_f32_step(&a, NAN, 0.0f);
    red_f32_step(&b, 0.1f, 0.0f);
    for (int i = 0; i < 3; i++) {
        ck_assert(isfinite(a.z[i]));
        ck_assert_float_eq(a.z[i], b.z[i]);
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
    red_f32_cfg_default(&c, (float)tau);
    c.mode = RED_MODE_OBSERVER;
    c.model_a = (float)a;
    c.L = 20.0f;
    c.taylor = true;
    c.substeps = 4;
    ck_assert_int_eq(red_f32_init(&d, &c), IWIP_OK);
    /* theta'' = a sin theta + u + zeta with u = -a sin theta - zeta + 0.5 cos t */
    double th = 0.0, thd = 0.0;
    red_f32_reset(&d, 0.0f, 0.0f, 0.0f);
    for (int k = 0; k < 2000; k++) {
        const double t = k * tau;
        const double u = -a * sin(th) - zeta + 0.5 * cos(t);
        red_f32_step(&d, (float)th, (float)u);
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
    tcase_add_test(tc, test_init_rejects);
    tcase_add_test(tc, test_nan_sample_is_prediction);
    tcase_add_test(tc, test_observer_estimates_zeta);
    suite_add_tcase(s, tc);
    return s;
}
