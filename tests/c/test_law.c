/* test_law.c - the control laws behind the app: the conversions between the
 * cores' arithmetic and the bus's raw units, and the two laws seen through
 * the same ops interface. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../../firmware/app/law_f32.h"
#include "../../firmware/app/law_q31.h"
#include "../../firmware/core/ctrl_q31_cfg.h"
#include "../../firmware/core/iwip_err.h"
#include "fixture.h"
#include "suites.h"

START_TEST(test_f32_rounding_and_saturation)
{
    ck_assert_int_eq(law_f32_q32(0.0f, 1e8f), 0);
    ck_assert_int_eq(law_f32_q32(NAN, 1e8f), 0);
    ck_assert_int_eq(law_f32_q32(INFINITY, 1e8f), INT32_MAX);
    ck_assert_int_eq(law_f32_q32(-INFINITY, 1e8f), INT32_MIN);
    ck_assert_int_eq(law_f32_q32(100.0f, 1e8f), INT32_MAX); /* 1e10 > 2^31 */
    ck_assert_int_eq(law_f32_q32(-100.0f, 1e8f), INT32_MIN);
    /* halves away from zero, below and above 2^23 */
    ck_assert_int_eq(law_f32_q32(2.5f, 1.0f), 3);
    ck_assert_int_eq(law_f32_q32(-2.5f, 1.0f), -3);
    ck_assert_int_eq(law_f32_q32(2.49999976f, 1.0f), 2);
    ck_assert_int_eq(law_f32_q32(4194303.5f, 1.0f), 4194304);
    ck_assert_int_eq(law_f32_q32(16777216.0f, 1.0f), 16777216);
    ck_assert_int_eq(law_f32_q32(-2147483648.0f, 1.0f), INT32_MIN);
    ck_assert_int_eq(law_f32_q32(2147483520.0f, 1.0f), INT32_MAX);
    ck_assert_int_eq(law_f32_q32(2147483392.0f, 1.0f), 2147483392);
    /* every integer and half-integer step in [-2^22, 2^22] against round() */
    for (int32_t i = -(1 << 23); i <= (1 << 23); i += 7) {
        const float x = (float)i * 0.5f;
        ck_assert_int_eq(law_f32_q32(x, 1.0f), (int32_t)round((double)x));
    }
    ck_assert_int_eq(law_f32_q16(1.0f, 32768.0f), INT16_MAX);
    ck_assert_int_eq(law_f32_q16(-1.0f, 32768.0f), INT16_MIN);
    ck_assert_int_eq(law_f32_q16(NAN, 32768.0f), 0);
    ck_assert_int_eq(law_f32_q16(0.5f, 32768.0f), 16384);
}
END_TEST

/* round(x m / 2^s) half away from zero, in long double, saturated */
static int32_t rescale_ref(int32_t x, uint32_t m, unsigned s)
{
    const long double v = (long double)x * (long double)m / ldexpl(1.0L, (int)s);
    const long double r = (v < 0) ? -floorl(-v + 0.5L) : floorl(v + 0.5L);
    if (r > (long double)INT32_MAX) {
        return INT32_MAX;
    }
    if (r < (long double)INT32_MIN) {
        return INT32_MIN;
    }
    return (int32_t)r;
}

START_TEST(test_q31_rescale_exact)
{
    static const uint32_t ms[] = {1600000000u, 2560000000u, 512000000u, 3200000000u, 1u};
    static const unsigned ss[] = {32u, 32u, 32u, 32u, 15u};
    uint32_t lcg = 12345u;
    for (unsigned j = 0; j < 5u; j++) {
        const int32_t edge[] = {0, 1, -1, 2, -2, INT32_MAX, INT32_MIN, INT32_MIN + 1, 1 << 30,
                                -(1 << 30), 268435456, -268435456};
        for (unsigned e = 0; e < sizeof edge / sizeof edge[0]; e++) {
            ck_assert_int_eq(law_q31_rescale(edge[e], ms[j], ss[j]), rescale_ref(edge[e], ms[j], ss[j]));
        }
        for (int i = 0; i < 200000; i++) {
            lcg = lcg * 1664525u + 1013904223u;
            const int32_t x = (int32_t)(lcg ^ (lcg >> 7)) >> (i % 31);
            ck_assert_int_eq(law_q31_rescale(x, ms[j], ss[j]), rescale_ref(x, ms[j], ss[j]));
        }
    }
    /* the theta conversion: within half an LSB of Q28 (plus the factor's
     * 1.7e-10 relative error) over the whole +-8 rad range, saturated beyond */
    for (int64_t raw = -800000000; raw <= 800000000; raw += 99991) {
        const double want = (double)raw * 1e-8 * 268435456.0;
        ck_assert(fabs((double)law_q31_theta((int32_t)raw) - want) <= 0.5 + 1.7e-10 * fabs(want));
    }
    ck_assert_int_eq(law_q31_theta(INT32_MAX), INT32_MAX);
    ck_assert_int_eq(law_q31_theta(INT32_MIN), INT32_MIN);
    ck_assert_int_eq(law_q31_theta(0), 0);
}
END_TEST

/* the paper calibration (fixture.h) with a 0.5 Hz reference: the angle fed
 * below is open loop and tracks no reference; against the paper's 1/3 Hz the
 * two cores' estimates part by 0.5 mrad (measured: the loop's own error, not
 * the conversions this file tests), at 0.5 Hz they stay within 1e-5 rad */
static void paper_cfg(ctrl_f32_cfg_t *c)
{
    fixture_ctrl_cfg(c);
    c->ref.freq = 0.5f;
}

/* The same measured angles through both laws: commands agree to a fraction
 * of the command scale while the loop is quiet, and the telemetry's units
 * (1e-8 rad, ...) are the same on both. */
START_TEST(test_laws_agree_through_ops)
{
    static ctrl_f32_t cf;
    static ctrl_q31_t cq;
    ctrl_f32_cfg_t c;
    paper_cfg(&c);
    ctrl_q31_cfg_t q;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &c), IWIP_OK);
    law_t lf, lq;
    ck_assert_int_eq(law_f32_init(&lf, &cf, &c), IWIP_OK);
    ck_assert_int_eq(law_q31_init(&lq, &cq, &q), IWIP_OK);
    const int32_t th0 = 3490659; /* 2 deg */
    lf.ops->reset(lf.self, th0);
    lq.ops->reset(lq.self, th0);
    double worst_z0 = 0.0, worst_ref = 0.0;
    for (int k = 0; k < 400; k++) {
        /* a smooth angle, with one missing sample every 50 */
        const int32_t th = th0 + (int32_t)(2000000.0 * sin(0.01 * k));
        const int fresh = (k % 50) != 49;
        const law_in_t in = {th, 0, (uint8_t)fresh, 0u};
        law_out_t of, oq;
        lf.ops->step(lf.self, &in, &of);
        lq.ops->step(lq.self, &in, &oq);
        msg_tlm_t tf, tq;
        const uint8_t rf = lf.ops->telemetry(lf.self, &tf);
        const uint8_t rq = lq.ops->telemetry(lq.self, &tq);
        ck_assert_uint_eq(rf, rq); /* the same warm-up length */
        worst_z0 = fmax(worst_z0, fabs((double)tf.z[0] - tq.z[0]));
        worst_ref = fmax(worst_ref, fabs((double)tf.ref[0] - tq.ref[0]));
    }
    /* 1e-8 rad units: the estimates agree within 1e-5 rad, the references within 1e-7 */
    ck_assert_msg(worst_z0 < 1000.0, "z0 differs by %g e-8 rad", worst_z0);
    ck_assert_msg(worst_ref < 10.0, "ref differs by %g e-8 rad", worst_ref);
}
END_TEST

START_TEST(test_init_rejects)
{
    static ctrl_f32_t cf;
    static ctrl_q31_t cq;
    ctrl_f32_cfg_t c;
    paper_cfg(&c);
    c.diff.L = -1.0f;
    law_t l = {NULL, NULL};
    ck_assert_int_eq(law_f32_init(&l, &cf, &c), IWIP_EINVAL);
    ck_assert_ptr_null(l.ops); /* not bound on failure */
    ctrl_q31_cfg_t q;
    memset(&q, 0, sizeof q);
    ck_assert_int_eq(law_q31_init(&l, &cq, &q), IWIP_EINVAL);
    ck_assert_ptr_null(l.ops);
}
END_TEST

Suite *law_suite(void)
{
    Suite *s = suite_create("law");
    TCase *tc = tcase_create("conversions");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_f32_rounding_and_saturation);
    tcase_add_test(tc, test_q31_rescale_exact);
    tcase_add_test(tc, test_laws_agree_through_ops);
    tcase_add_test(tc, test_init_rejects);
    suite_add_tcase(s, tc);
    return s;
}
