/* test_ctrl.c - the composite control step: config checks, warm-up, NaN input,
 * bounded output, reference generator. */
#include <math.h>

#include "../../firmware/core/ctrl_f32.h"
#include "../../firmware/core/iwip_err.h"
#include "fixture.h"
#include "suites.h"

/* the paper calibration (fixture.h) with a torque cap: the tests below check
 * that the command stays within it and is pinned at it */
static void cfg_paperlike(ctrl_f32_cfg_t *c)
{
    fixture_ctrl_cfg(c);
    c->act.c2_max = 0.05f;
}

START_TEST(test_init_rejects_bad_config)
{
    ctrl_f32_cfg_t c;
    ctrl_f32_t k;
    cfg_paperlike(&c);
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_OK);
    c.inertia = 0.0f;
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_EINVAL);
    cfg_paperlike(&c);
    c.act.c2_max = -1.0f;
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_EINVAL);
    cfg_paperlike(&c);
    c.ref.amplitude = -1.0f;
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_EINVAL);
    cfg_paperlike(&c);
    c.diff.L = NAN;
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_EINVAL);
}
END_TEST

START_TEST(test_warmup_then_runs_and_saturates)
{
    ctrl_f32_cfg_t c;
    static ctrl_f32_t k;
    cfg_paperlike(&c);
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_OK);
    ctrl_f32_reset(&k, 0.2f);
    for (int i = 0; i < 9; i++) { /* steps k = 0..8: (k+1) dt <= 0.05 s */
        ck_assert_float_eq(ctrl_f32_step(&k, 0.2f, 1, 0.0f, 0), 0.0f);
        ck_assert_uint_eq(ctrl_f32_telemetry(&k)->running, 0);
    }
    float c2 = 0.0f;
    for (int i = 0; i < 400; i++) {
        c2 = ctrl_f32_step(&k, (i % 7 == 3) ? 1e3f : 0.2f, i % 7 != 3, 0.0f, 0); /* 1e3: ignored */
        ck_assert(isfinite(c2) && fabsf(c2) <= 0.05f);
    }
    ck_assert_uint_eq(ctrl_f32_telemetry(&k)->running, 1);
    /* a large positive error held for 2 s: torque pinned at +c2_max (u = -C2/I < 0) */
    ck_assert_float_eq(c2, 0.05f);
}
END_TEST

START_TEST(test_reference)
{
    refgen_f32_cfg_t c = {.offset = 0.1f, .amplitude = 0.5f, .freq = 0.5f, .phase = 0.0f,
                          .step_time = 1.0f, .step = 0.2f};
    refgen_f32_t r;
    float o[3];
    ck_assert_int_eq(refgen_f32_init(&r, &c, 0.005f), IWIP_OK);
    refgen_f32_eval(&r, 100u, o); /* t = 0.5 s: sin(pi/2) = 1 */
    ck_assert_float_eq_tol(o[0], 0.6f, 1e-6f);
    ck_assert_float_eq_tol(o[1], 0.0f, 1e-5f);
    ck_assert_float_eq_tol(o[2], -0.5f * (float)(M_PI * M_PI), 1e-5f);
    refgen_f32_eval(&r, 300u, o); /* t = 1.5 s: sin(1.5 pi) = -1, step active */
    ck_assert_float_eq_tol(o[0], 0.1f - 0.5f + 0.2f, 1e-6f);
    refgen_f32_eval(&r, 199u, o);
    ck_assert_float_eq_tol(o[0], 0.1f + 0.5f * (float)sin(M_PI * 0.995), 1e-6f); /* no step */
    refgen_f32_eval(&r, 200u, o);
    ck_assert_float_eq_tol(o[0], 0.1f + 0.2f, 1e-5f); /* the step at k dt = 1 s */
    c.freq = -1.0f;
    ck_assert_int_eq(refgen_f32_init(&r, &c, 0.005f), IWIP_EINVAL);
    c.freq = 100.0f; /* 0.5 turns per sample: not a sine any more */
    ck_assert_int_eq(refgen_f32_init(&r, &c, 0.005f), IWIP_EINVAL);
    c.freq = 0.5f;
    ck_assert_int_eq(refgen_f32_init(&r, &c, 0.0f), IWIP_EINVAL);
}
END_TEST

/* Issue 14: with w t in float the reference froze once |w t| > 8192 rad (a 0.5 s
 * period at 652 s).  The phase in turns keeps it exact at any k: the sine of a
 * 0.5 s period at 652.7 s, 10^5 s and 2^32 - 1 samples (248 days) against double. */
START_TEST(test_reference_long_runs)
{
    const refgen_f32_cfg_t c = {.offset = 0.0f, .amplitude = 0.0872665f, .freq = 2.0f,
                                .phase = 0.3f, .step_time = 0.0f, .step = 0.0f};
    refgen_f32_t r;
    ck_assert_int_eq(refgen_f32_init(&r, &c, 0.005f), IWIP_OK);
    const uint32_t ks[] = {130540u, 130541u, 20000000u, 20000001u, 4294967295u};
    for (unsigned i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        float o[3];
        refgen_f32_eval(&r, ks[i], o);
        /* the exact phase of the quantised frequency the core runs (dphase / 2^32
         * turns per sample), in double */
        const double turns = fmod((double)r.phase0 / 4294967296.0 +
                                  (double)ks[i] * ((double)r.dphase / 4294967296.0), 1.0);
        const double want = 0.0872665 * sin(2.0 * M_PI * turns);
        ck_assert_msg(fabs((double)o[0] - want) < 1e-6, "k %u: %g vs %g", ks[i], (double)o[0],
                      want);
        /* and the quantised frequency is the configured one within 1e-7 */
        ck_assert(fabs((double)r.dphase / 4294967296.0 / 0.005 - 2.0) < 2e-7);
    }
}
END_TEST

Suite *ctrl_suite(void)
{
    Suite *s = suite_create("ctrl_f32");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_init_rejects_bad_config);
    tcase_add_test(tc, test_warmup_then_runs_and_saturates);
    tcase_add_test(tc, test_reference);
    tcase_add_test(tc, test_reference_long_runs);
    suite_add_tcase(s, tc);
    return s;
}
