/* test_qc3.c - quasi-continuous 3-sliding controller: bound, singular point,
 * homogeneity of degree 0, sign, warm-up and clamping. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../../firmware/core/iwip_err.h"
#include "../../firmware/core/qc3_f32.h"
#include "suites.h"

static double urand(unsigned *st, double lo, double hi)
{
    *st = *st * 1103515245u + 12345u;
    return lo + (hi - lo) * (double)((*st >> 8) & 0xFFFFFFu) / (double)0xFFFFFF;
}

/* log-uniform magnitude, random sign: covers tiny and huge inputs */
static float lrand(unsigned *st)
{
    const double m = pow(10.0, urand(st, -12.0, 12.0));
    return (float)(urand(st, -1.0, 1.0) < 0 ? -m : m);
}

START_TEST(test_psi_bounded_random)
{
    unsigned st = 12345u;
    for (int i = 0; i < 200000; i++) {
        const float p = qc3_f32_psi(lrand(&st), lrand(&st), lrand(&st));
        ck_assert_msg(isfinite(p) && fabsf(p) <= 1.0f, "psi = %g", (double)p);
    }
}
END_TEST

START_TEST(test_psi_origin_and_axes)
{
    ck_assert_float_eq(qc3_f32_psi(0.0f, 0.0f, 0.0f), 0.0f);
    ck_assert(isfinite(qc3_f32_psi(0.0f, 0.0f, 1e-30f)));
    ck_assert_float_eq(qc3_f32_psi(0.0f, 0.0f, 2.0f), 1.0f);  /* only s2: sign(s2) */
    ck_assert_float_eq(qc3_f32_psi(1e-30f, 0.0f, 0.0f), 1.0f);
    ck_assert_float_eq(qc3_f32_psi(NAN, 0.0f, 0.0f), 0.0f);
    ck_assert_float_eq(qc3_f32_psi(INFINITY, 1.0f, 0.0f), 0.0f);
    ck_assert_float_eq(qc3_f32_psi(1.0f, NAN, 1.0f), 0.0f);
    ck_assert_float_eq(qc3_f32_psi(1.0f, 1.0f, -INFINITY), 0.0f);
    ck_assert_float_eq(qc3_f32_psi(INFINITY, -INFINITY, 0.0f), 0.0f); /* sum NaN */
    ck_assert_float_eq(qc3_f32_psi(1e38f, 0.0f, 0.0f), 1.0f);         /* huge but finite */
    ck_assert_float_eq(qc3_f32_psi(3.4e38f, 3.4e38f, 3.4e38f), qc3_f32_psi(3.4e38f, 3.4e38f, 3.4e38f));
}
END_TEST

/* Psi(k^3 s0, k^2 s1, k s2) == Psi(s0, s1, s2) */
START_TEST(test_psi_homogeneous_degree0)
{
    unsigned st = 777u;
    for (int i = 0; i < 20000; i++) {
        const float s0 = (float)urand(&st, -1, 1), s1 = (float)urand(&st, -1, 1),
                    s2 = (float)urand(&st, -1, 1);
        const float k = (float)pow(10.0, urand(&st, -2.0, 2.0));
        const float a = qc3_f32_psi(s0, s1, s2);
        const float b = qc3_f32_psi(k * k * k * s0, k * k * s1, k * s2);
        ck_assert_msg(fabsf(a - b) < 2e-5f, "k=%g: %g vs %g", (double)k, (double)a, (double)b);
    }
}
END_TEST

/* The implicit step's Psi solves its defining equation: with v = s2 - ha Psi,
 * Psi = Psi(s0, s1, v) (the explicit law at the sigma'' the new u gives), and
 * at s0 = s1 = 0 the set-valued sign: v = 0 whenever |s2| <= ha. */
START_TEST(test_psi_implicit_solves_its_equation)
{
    unsigned st = 4242u;
    double worst = 0.0;
    for (int i = 0; i < 200000; i++) {
        const double m0 = pow(10.0, urand(&st, -9.0, 0.0));
        const double m1 = pow(10.0, urand(&st, -6.0, 1.0));
        const double m2 = pow(10.0, urand(&st, -4.0, 2.5));
        const float s0 = (float)(urand(&st, -1, 1) < 0 ? -m0 : m0);
        const float s1 = (float)(urand(&st, -1, 1) < 0 ? -m1 : m1);
        const float s2 = (float)(urand(&st, -1, 1) < 0 ? -m2 : m2);
        const float ha = (float)pow(10.0, urand(&st, -2.0, 1.5));
        const float p = qc3_f32_psi_implicit(s0, s1, s2, ha);
        ck_assert(isfinite(p) && fabsf(p) <= 1.0f);
        /* G(v) = v - s2 + ha Psi(s0, s1, v) is increasing: the computed root
         * v = s2 - ha Psi is right when G changes sign within +-delta of it */
        const double v = (double)s2 - (double)ha * (double)p;
        const double delta = 1e-5 * (1.0 + fabs((double)s2));
        const double glo = (v - delta) - s2 + ha * qc3_f32_psi(s0, s1, (float)(v - delta));
        const double ghi = (v + delta) - s2 + ha * qc3_f32_psi(s0, s1, (float)(v + delta));
        ck_assert_msg(glo <= 0.0 && ghi >= 0.0, "s=(%g %g %g) ha %g: G %g .. %g", (double)s0,
                      (double)s1, (double)s2, (double)ha, glo, ghi);
        const double r = fabs(v - s2 + ha * qc3_f32_psi(s0, s1, (float)v)) / (1.0 + fabs(v));
        worst = r > worst ? r : worst;
    }
    fprintf(stderr, "qc3 implicit: root bracketed within 1e-5 (1 + |s2|) in every case; "
                    "max |G(v)| / (1 + |v|) %.3g\n", worst);
    ck_assert_float_eq(qc3_f32_psi_implicit(0.0f, 0.0f, 0.5f, 2.0f), 0.25f); /* v = 0 */
    ck_assert_float_eq(qc3_f32_psi_implicit(0.0f, 0.0f, -3.0f, 2.0f), -1.0f); /* v = -1 */
    ck_assert_float_eq(qc3_f32_psi_implicit(NAN, 0.0f, 0.0f, 1.0f), 0.0f);
}
END_TEST

/* Where the explicit step overshoots the manifold by up to h alpha each
 * period (the chattering), the implicit one lands on it: on the double
 * integrator of sigma'' = u + d the implicit u moves less in total. */
START_TEST(test_implicit_step_chatters_less)
{
    double tv[2] = {0.0, 0.0};
    double err[2] = {0.0, 0.0};
    for (int imp = 0; imp < 2; imp++) {
        qc3_f32_cfg_t c = {.alpha = 3000.0f, .t0 = 0.0f, .kappa = 5.5f,
                           .implicit = (uint8_t)imp};
        qc3_f32_t q;
        ck_assert_int_eq(qc3_f32_init(&q, &c, 0.005f), IWIP_OK);
        double x = 0.02, xd = 0.0, xdd = 0.0, u = 0.0;
        for (int k = 0; k < 2000; k++) {
            const double d = 2.0 * sin(0.005 * k); /* a slow perturbation in sigma'' */
            xdd = u + d;
            const double un = qc3_f32_step(&q, (float)x, (float)xd, (float)xdd, -1e9f, 1e9f);
            if (k > 400) {
                tv[imp] += fabs(un - u);
                err[imp] = fabs(x) > err[imp] ? fabs(x) : err[imp];
            }
            u = un;
            for (int j = 0; j < 10; j++) {
                const double a = u + d;
                x += 0.0005 * xd + 0.5 * 0.0005 * 0.0005 * a;
                xd += 0.0005 * a;
            }
        }
    }
    fprintf(stderr, "qc3 on sigma''' = u': TV(u) explicit %.1f implicit %.1f; max |sigma| %.2e %.2e\n",
            tv[0], tv[1], err[0], err[1]);
    ck_assert_msg(tv[1] < 0.2 * tv[0], "TV explicit %g implicit %g", tv[0], tv[1]);
    ck_assert_msg(err[1] < 1e-3, "implicit max |sigma| %g", err[1]);
}
END_TEST

/* A positive sigma (at rest) drives u' negative, a negative one positive. */
START_TEST(test_sign)
{
    qc3_f32_cfg_t c = {.alpha = 10.0f, .t0 = 0.0f, .kappa = 1.0f};
    const float big = 1e30f;
    qc3_f32_t q;
    ck_assert_int_eq(qc3_f32_init(&q, &c, 0.005f), IWIP_OK);
    ck_assert(qc3_f32_psi(0.01f, 0.0f, 0.0f) > 0.0f);
    ck_assert(qc3_f32_step(&q, 0.01f, 0.0f, 0.0f, -big, big) < 0.0f);
    qc3_f32_reset(&q);
    ck_assert(qc3_f32_step(&q, -0.01f, 0.0f, 0.0f, -big, big) > 0.0f);
    /* the integral: n steps of Psi = 1 give u = -n dt alpha */
    qc3_f32_reset(&q);
    float u = 0.0f;
    for (int i = 0; i < 10; i++) {
        u = qc3_f32_step(&q, 1.0f, 0.0f, 0.0f, -big, big);
    }
    ck_assert_float_eq_tol(u, -10 * 0.005f * 10.0f, 1e-5f);
}
END_TEST

START_TEST(test_warmup_and_clamp)
{
    qc3_f32_cfg_t c = {.alpha = 1000.0f, .t0 = 0.1f, .kappa = 1.0f};
    qc3_f32_t q;
    ck_assert_int_eq(qc3_f32_init(&q, &c, 0.005f), IWIP_OK);
    int k;
    for (k = 1; k <= 19; k++) { /* t = k dt <= t0: 0 even outside the bounds */
        ck_assert_float_eq(qc3_f32_step(&q, 1.0f, 0.0f, 0.0f, 1.0f, 3.0f), 0.0f);
    }
    for (; k < 200; k++) {
        const float u = qc3_f32_step(&q, 1.0f, 0.0f, 0.0f, -2.0f, 2.0f);
        ck_assert(u >= -2.0f && u <= 2.0f);
    }
    ck_assert_float_eq(q.u, -2.0f);
    /* asymmetric bounds, and no wind-up: the first step back leaves the bound */
    for (; k < 300; k++) {
        ck_assert_float_eq(qc3_f32_step(&q, 1.0f, 0.0f, 0.0f, -0.5f, 4.0f), -0.5f);
    }
    ck_assert(qc3_f32_step(&q, -1.0f, 0.0f, 0.0f, -0.5f, 4.0f) > -0.5f);
    c.t0 = -1.0f;
    ck_assert_int_eq(qc3_f32_init(&q, &c, 0.005f), IWIP_EINVAL);
    c.t0 = 0.0f;
    ck_assert_int_eq(qc3_f32_init(&q, &c, 0.0f), IWIP_EINVAL); /* dt */
}
END_TEST

Suite *qc3_suite(void)
{
    Suite *s = suite_create("qc3_f32");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_psi_bounded_random);
    tcase_add_test(tc, test_psi_origin_and_axes);
    tcase_add_test(tc, test_psi_homogeneous_degree0);
    tcase_add_test(tc, test_sign);
    tcase_add_test(tc, test_psi_implicit_solves_its_equation);
    tcase_add_test(tc, test_implicit_step_chatters_less);
    tcase_add_test(tc, test_warmup_and_clamp);
    suite_add_tcase(s, tc);
    return s;
}
