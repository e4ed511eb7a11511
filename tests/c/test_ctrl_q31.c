/* test_ctrl_q31.c - fixed-point control core: config checks, Psi bound,
 * differentiator against red_f32, closed loop against ctrl_f32 on the four
 * paper scenarios. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../../firmware/core/ctrl_f32.h"
#include "../../firmware/core/ctrl_q31_cfg.h"
#include "../../firmware/core/iwip_err.h"
#include "../../firmware/core/qc3_f32.h"
#include "../../firmware/core/qc3_q31.h"
#include "../../firmware/core/red_q31.h"
#include "../../host_sim/plant.h"
#include "../../host_sim/rng.h"
#include "../../host_sim/scenario.h"
#include "fixture.h"
#include "suites.h"

static uint32_t lcg_state;
static uint32_t lcg(void)
{
    lcg_state = lcg_state * 1664525u + 1013904223u;
    return lcg_state;
}

/* the paper calibration (fixture.h) */
static void paper_cfg(ctrl_f32_cfg_t *f)
{
    fixture_ctrl_cfg(f);
}

START_TEST(test_cfg_rejects)
{
    ctrl_f32_cfg_t f;
    ctrl_q31_cfg_t q;
    static ctrl_q31_t c;
    paper_cfg(&f);
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &f), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_init(&c, &q), IWIP_OK);
    ck_assert_uint_eq(q.qc.k0, 10u); /* 10 * 0.005 <= 0.05 in float */

    ctrl_f32_cfg_t b = f;
    b.diff.filter = 1u;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.dt = NAN;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.dt = 0.0f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.diff.L = 1.0e9f; /* tau lambda0 L does not fit Q4.27 */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.diff.eps = -1.0f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.diff.substeps = 0u;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.inertia = 2.0f; /* does not fit Q0.31 */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.diff.model_a = 1000.0f; /* does not fit Q8.23 */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.ref.amplitude = -1.0f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);

    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &f), IWIP_OK);
    ctrl_q31_cfg_t k = q;
    k.inertia = 0;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.act.a_cap = -1;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.act.mode = 4u;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.mom.a = 0;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.diff.substeps = 0u;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.diff.filter = 1u;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.diff.mode = (enum red_mode)7;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.diff.tau = 0;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.diff.eps_acc = -1;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    k = q; k.ref.amplitude = -1;
    ck_assert_int_eq(ctrl_q31_init(&c, &k), IWIP_EINVAL);
    /* c2_max: the bound on u is a_cap = c2_max / I */
    b = f; b.act.c2_max = 0.05f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_init(&c, &q), IWIP_OK);
    ck_assert(fabs(ctrl_q31_to_double(c.cfg.act.a_cap, 23) - 0.05 / 4.572e-3) < 1e-5);
    b = f; b.act.c2_max = -1.0f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.act.mode = (uint8_t)ACT_MODE_CURRENT; /* no motor parameters */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
    b = f; b.mom.a = 2.0f;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &b), IWIP_EINVAL);
}
END_TEST

START_TEST(test_psi_bound)
{
    static const int32_t ext[] = {INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX - 1, INT32_MAX,
                                  1 << 20, -(1 << 20)};
    const int n = (int)(sizeof ext / sizeof ext[0]);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            for (int k = 0; k < n; k++) {
                const int32_t p = qc3_q31_psi(ext[i], ext[j], ext[k]);
                ck_assert_int_le(p, 1 << 30);
                ck_assert_int_ge(p, -(1 << 30));
            }
        }
    }
    ck_assert_int_eq(qc3_q31_psi(0, 0, 0), 0);
    lcg_state = 12345u;
    double maxd = 0.0;
    for (int i = 0; i < 200000; i++) {
        /* random magnitudes over many decades */
        const int32_t s0 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t s1 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t s2 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t p = qc3_q31_psi(s0, s1, s2);
        ck_assert_int_le(p, 1 << 30);
        ck_assert_int_ge(p, -(1 << 30));
        const float pf = qc3_f32_psi((float)ldexp(s0, -28), (float)ldexp(s1, -24), (float)ldexp(s2, -23));
        const double d = fabs(ldexp(p, -30) - pf);
        if (d > maxd) {
            maxd = d;
        }
    }
    fprintf(stderr, "qc3_q31_psi vs qc3_f32_psi: max |diff| %.3g\n", maxd);
    ck_assert_msg(maxd < 1e-2, "psi diff %g", maxd); /* measured 4e-3, at 1-LSB inputs */
}
END_TEST

/* The fixed-point implicit Psi against the float one (same closed form),
 * over many decades of each input and of ha. */
START_TEST(test_psi_implicit_q31_vs_f32)
{
    lcg_state = 777u;
    double maxd = 0.0;
    for (int i = 0; i < 200000; i++) {
        const int32_t s0 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t s1 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t s2 = (int32_t)lcg() >> (lcg() % 31u);
        const int32_t ha = (int32_t)((lcg() >> 2) >> (lcg() % 28u)) + 1; /* (0, 2^30) */
        const int32_t p = qc3_q31_psi_implicit(s0, s1, s2, ha);
        ck_assert_int_le(p, 1 << 30);
        ck_assert_int_ge(p, -(1 << 30));
        const float pf = qc3_f32_psi_implicit((float)ldexp(s0, -28), (float)ldexp(s1, -24),
                                              (float)ldexp(s2, -23), (float)ldexp(ha, -23));
        const double d = fabs(ldexp(p, -30) - pf);
        maxd = d > maxd ? d : maxd;
    }
    fprintf(stderr, "qc3_q31_psi_implicit vs f32: max |diff| %.3g\n", maxd);
    ck_assert_msg(maxd < 1e-2, "implicit psi diff %g", maxd);
}
END_TEST

/* red_q31 and red_f32 on the same samples of a smooth signal, both modes:
 * max errors against the true z (t >= 1 s) of each; e[0..2] float, e[3..5] q31. */
static void red_compare(enum red_mode mode, double *e)
{
    ctrl_f32_cfg_t f;
    ctrl_q31_cfg_t q;
    paper_cfg(&f);
    f.diff.mode = mode;
    f.diff.L = 100.0f; /* bounds |y'''| and |zeta'| (about a |y'| = 25) of this signal */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &f), IWIP_OK);
    const red_f32_cfg_t fd = f.diff;
    red_f32_t rf;
    red_q31_t rq;
    ck_assert_int_eq(red_f32_init(&rf, &fd, f.dt), IWIP_OK);
    ck_assert_int_eq(red_q31_init(&rq, &q.diff), IWIP_OK);
    const double w = 2.0 * M_PI * 0.5, A = 0.1, a = f.diff.model_a;
    for (int i = 0; i < 6; i++) {
        e[i] = 0.0;
    }
    for (int k = 0; k < 1200; k++) {
        const double t = k * 0.005;
        const double y = A * sin(w * t) + 0.02 * sin(3.0 * t);
        const double u = 0.5 * cos(2.0 * t); /* a known input (observer) */
        if (k == 600) { /* a missing sample: both predict */
            red_f32_step(&rf, 12345.0f, 0, (float)u);
            red_q31_step(&rq, 12345, 0, ctrl_q31_from_double(u, 23));
        } else {
            red_f32_step(&rf, (float)y, 1, (float)u);
            red_q31_step(&rq, ctrl_q31_from_double(y, 28), 1, ctrl_q31_from_double(u, 23));
        }
        const double t1 = t + 0.005;
        const double x0 = A * sin(w * t1) + 0.02 * sin(3.0 * t1);
        const double x1 = A * w * cos(w * t1) + 0.06 * cos(3.0 * t1);
        double x2 = -A * w * w * sin(w * t1) - 0.18 * sin(3.0 * t1);
        if (mode == RED_MODE_OBSERVER) {
            x2 -= a * sin(x0) + u; /* z2 estimates zeta = y'' - a sin y - u */
        }
        if (t >= 1.0) {
            e[0] = fmax(e[0], fabs(rf.z[0] - x0));
            e[1] = fmax(e[1], fabs(rf.z[1] - x1));
            e[2] = fmax(e[2], fabs(rf.z[2] - x2));
            e[3] = fmax(e[3], fabs(ctrl_q31_to_double(rq.z[0], 28) - x0));
            e[4] = fmax(e[4], fabs(ctrl_q31_to_double(rq.z[1], 24) - x1));
            e[5] = fmax(e[5], fabs(ctrl_q31_to_double(rq.z[2], 23) - x2));
        }
    }
}

START_TEST(test_red_tracks_like_f32)
{
    for (int m = 0; m < 2; m++) {
        double e[6];
        red_compare(m ? RED_MODE_OBSERVER : RED_MODE_PLAIN, e);
        fprintf(stderr, "red %-8s max |z-true| t>=1s: f32 %.3g %.3g %.3g  q31 %.3g %.3g %.3g\n",
                m ? "observer" : "plain", e[0], e[1], e[2], e[3], e[4], e[5]);
        ck_assert_msg(e[3] <= 1.5 * e[0] + 1e-6 && e[4] <= 1.5 * e[1] + 1e-4 &&
                          e[5] <= 1.5 * e[2] + 1e-2,
                      "mode %d", m);
    }
}
END_TEST

/* Closed loop, mirroring host_sim/simnode.c: measurement theta1 + noise
 * quantised to 1e-8 rad, C2 quantised to 1e-8 N m and held over the period,
 * perturbation from the scenario at every RK4 stage. */
static double closed_loop(const scenario_t *sc, int fixed, double *max_th1)
{
    ctrl_f32_cfg_t fc;
    calib_ctrl_f32_cfg(&sc->calib.c, &fc);
    const calib_t *cal = &sc->calib.c;
    const double deg = M_PI / 180.0;
    static ctrl_f32_t cf;
    static ctrl_q31_t cq;
    ctrl_q31_cfg_t qc;
    if (fixed) {
        ck_assert_int_eq(ctrl_q31_cfg_from_f32(&qc, &fc), IWIP_OK);
        ck_assert_int_eq(ctrl_q31_init(&cq, &qc), IWIP_OK);
    } else {
        ck_assert_int_eq(ctrl_f32_init(&cf, &fc), IWIP_OK);
    }
    plant_state_t x = {sc->th1_0, sc->th1d_0, 0.0, sc->th2d_0};
    rng_t rng;
    rng_seed(&rng, sc->seed);
    const long n = llround(sc->duration / sc->te);
    double sum = 0.0;
    long cnt = 0;
    *max_th1 = 0.0;
    for (long k = 0; k < n; k++) {
        const double t = (double)k * sc->te;
        const double noise = sc->noise_std > 0.0 ? sc->noise_std * rng_normal(&rng) : 0.0;
        const double y = (double)llround((x.th1 + noise) / 1e-8) * 1e-8;
        double c2;
        if (fixed) {
            const int32_t yq = ctrl_q31_from_double(y, CTRL_Q31_Y_FRAC);
            if (k == 0) {
                ctrl_q31_reset(&cq, yq);
            }
            c2 = ctrl_q31_to_double(ctrl_q31_step(&cq, yq, 1, 0, 0), CTRL_Q31_C2_FRAC);
        } else {
            if (k == 0) {
                ctrl_f32_reset(&cf, (float)y);
            }
            c2 = ctrl_f32_step(&cf, (float)y, 1, 0.0f, 0);
        }
        c2 = (double)llround(c2 * 1e8) * 1e-8; /* the bus command, 1e-8 N m */
        const double ref = cal->offset_deg * deg +
                           cal->amplitude_deg * deg * sin(2.0 * M_PI * t / cal->period_s +
                                                          cal->phase_deg * deg) +
                           ((cal->step_deg != 0.0 && t >= cal->step_time_s) ? cal->step_deg * deg
                                                                            : 0.0);
        if (t >= 3.0 - 1e-9) {
            sum += (x.th1 - ref) * (x.th1 - ref);
            cnt++;
        }
        if (fabs(x.th1) > *max_th1) {
            *max_th1 = fabs(x.th1);
        }
        plant_step(&sc->plant, &x, t, sc->te, sc->substeps, &sc->pert, 0.0, c2);
    }
    return cnt ? sqrt(sum / (double)cnt) : NAN;
}

START_TEST(test_closed_loop_vs_f32)
{
    static const char *const names[] = {"paper_nominal", "paper_noise", "paper_constant", "paper_sine"};
    for (int i = 0; i < 4; i++) {
        static scenario_t sc;
        char err[SCENARIO_ERR_LEN];
        const int rc = scenario_open(&sc, names[i], "scenarios", NULL, "firmware/config", NULL, 0,
                                     err);
        ck_assert_msg(rc == 0, "%s", err);
        double mf, mq;
        const double rf = closed_loop(&sc, 0, &mf);
        const double rq = closed_loop(&sc, 1, &mq);
        fprintf(stderr, "closed loop %-15s rms(theta1-ref, t>=3s): f32 %.6g rad  q31 %.6g rad  (%+.2f %%)  max|theta1| f32 %.4f q31 %.4f\n",
                names[i], rf, rq, 100.0 * (rq - rf) / rf, mf, mq);
        ck_assert_msg(mq < 0.5, "%s: q31 run fell (max |theta1| %g)", names[i], mq);
        ck_assert_msg(isfinite(rq) && fabs(rq - rf) <= 0.10 * rf, "%s: rms q31 %g vs f32 %g", names[i], rq, rf);
    }
}
END_TEST

/* A missing sample predicts; the telemetry mirrors the float core. */
START_TEST(test_step_fresh_and_tlm)
{
    ctrl_f32_cfg_t f;
    ctrl_q31_cfg_t q;
    static ctrl_f32_t cf;
    static ctrl_q31_t cq;
    paper_cfg(&f);
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &f), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_init(&cq, &q), IWIP_OK);
    ck_assert_int_eq(ctrl_f32_init(&cf, &f), IWIP_OK);
    const double y0 = 0.03;
    ctrl_q31_reset(&cq, ctrl_q31_from_double(y0, 28));
    ctrl_f32_reset(&cf, (float)y0);
    for (int k = 0; k < 40; k++) {
        const double y = y0 + 0.5 * 77.6 * 0.03 * (k * 0.005) * (k * 0.005);
        const int fresh = (k % 7) != 3;
        const int32_t c2q = ctrl_q31_step(&cq, ctrl_q31_from_double(y, 28), fresh, 0, 0);
        const float c2f = ctrl_f32_step(&cf, (float)y, fresh, 0.0f, 0);
        const ctrl_q31_tlm_t *tq = ctrl_q31_telemetry(&cq);
        const ctrl_f32_tlm_t *tf = ctrl_f32_telemetry(&cf);
        ck_assert_uint_eq(tq->k, (uint32_t)k);
        ck_assert_uint_eq(tq->running, tf->running);
        ck_assert(fabs(ctrl_q31_to_double(tq->y, 28) - tf->y) < 1e-7);
        ck_assert(fabs(ctrl_q31_to_double(tq->z[0], 28) - tf->z[0]) < 1e-6);
        ck_assert(fabs(ctrl_q31_to_double(tq->ref[0], 28) - tf->ref[0]) < 1e-6);
        ck_assert(fabs(ctrl_q31_to_double(tq->ref[1], 24) - tf->ref[1]) < 1e-5);
        ck_assert(fabs(ctrl_q31_to_double(tq->sigma[0], 28) - tf->sigma[0]) < 1e-6);
        ck_assert(fabs(ctrl_q31_to_double(tq->psi, 30) - tf->psi) < 1e-3);
        ck_assert(fabs(ctrl_q31_to_double(tq->u, 23) - tf->u) < 1e-2);
        ck_assert(fabs(ctrl_q31_to_double(c2q, 27) - c2f) < 1e-4);
        ck_assert_int_eq(tq->c2, c2q);
    }
}
END_TEST

Suite *ctrl_q31_suite(void)
{
    Suite *s = suite_create("ctrl_q31");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_cfg_rejects);
    tcase_add_test(tc, test_psi_bound);
    tcase_add_test(tc, test_psi_implicit_q31_vs_f32);
    tcase_add_test(tc, test_red_tracks_like_f32);
    tcase_add_test(tc, test_step_fresh_and_tlm);
    tcase_add_test(tc, test_closed_loop_vs_f32);
    suite_add_tcase(s, tc);
    return s;
}
