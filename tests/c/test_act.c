/* test_act.c - the firmware's actuator model (act_f32/act_q31), its momentum
 * loop (mom_f32/mom_q31) and both inside the control cores: the bounds and
 * the friction model by the header's formulas, the q31 build against the
 * float one, the loop's engagement, clamp and closed-loop behaviour on its
 * own linear model, and the cores' command kept within the drive's bounds
 * without wind-up. Three tests are disabled, each on a finding it
 * documents (act_suite). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../../firmware/core/act_f32.h"
#include "../../firmware/core/act_q31.h"
#include "../../firmware/core/ctrl_f32.h"
#include "../../firmware/core/ctrl_q31_cfg.h"
#include "../../firmware/core/iwip_err.h"
#include "../../firmware/core/mom_f32.h"
#include "../../firmware/core/mom_q31.h"
#include "../../host_sim/motor.h"
#include "suites.h"

/* set B's motor (maxon EC 45 flat 24 V) on a current-mode drive, as
 * firmware/config/cubli.ini gives it to the firmware */
#define KT 0.036
#define RES 0.942
#define VBUS 24.0
#define IMAX 3.486
#define INERTIA 4.81e-3

static act_f32_cfg_t act_b(uint8_t mode, float c2_max)
{
    act_f32_cfg_t a;
    memset(&a, 0, sizeof a); /* no friction model (tc = b = 0) */
    a.mode = mode;
    a.c2_max = c2_max;
    a.kt = (float)KT;
    a.r = (float)RES;
    a.vbus = (float)VBUS;
    a.i_max = (float)IMAX;
    return a;
}

/* act_f32.h's formulas, in double:
 *   hi = Kt min(i_max, (vbus - Kt w) / R),  lo = -Kt min(i_max, (vbus + Kt w) / R),
 * each capped by c2_max; hi < lo: both the supply's, hi for w > 0, lo for w < 0. */
static void by_hand(double w, double cap, double *lo, double *hi)
{
    const double c = cap > 0.0 ? cap : INFINITY;
    double h = fmin(c, KT * fmin(IMAX, (VBUS - KT * w) / RES));
    double l = -fmin(c, KT * fmin(IMAX, (VBUS + KT * w) / RES));
    if (h < l) {
        if (w > 0.0) {
            l = h;
        } else {
            h = l;
        }
    }
    *lo = l;
    *hi = h;
}

static const double k_ws[] = {-2000.0, -800.0, -757.0, -667.0, -600.0, -300.0, -1.0, 0.0, 1.0,
                              100.0,   300.0,  575.0,  576.0,  600.0,  666.0,  667.0, 700.0,
                              757.0,   759.0,  800.0,  2000.0, 4000.0};
#define N_WS (sizeof k_ws / sizeof k_ws[0])

/* relative float tolerance on a bound (a few ulp of the N m values) */
static void assert_near(double got, double want, const char *what, double w)
{
    const double tol = 4e-7 * fmax(1.0, fabs(want)) + 1e-9;
    ck_assert_msg(fabs(got - want) <= tol, "%s at w = %g: %.9g, by hand %.9g", what, w, got, want);
}

/* Current and duty mode: the bounds are the header's formulas for every w,
 * including beyond the no-load speed vbus/Kt = 666.7 rad/s; hand-checked
 * spot values; lo == hi once (vbus + R i_max)/Kt = 757.9 rad/s is passed. */
START_TEST(test_bounds_formulas)
{
    const uint8_t modes[] = {ACT_MODE_CURRENT, ACT_MODE_DUTY};
    for (unsigned m = 0; m < 2; m++) {
        const act_f32_cfg_t a = act_b(modes[m], 0.0f);
        ck_assert_int_eq(act_f32_check(&a), IWIP_OK);
        for (unsigned i = 0; i < N_WS; i++) {
            float lo, hi;
            double wl, wh;
            act_f32_bounds(&a, (float)k_ws[i], &lo, &hi);
            by_hand(k_ws[i], 0.0, &wl, &wh);
            assert_near(lo, wl, "lo", k_ws[i]);
            assert_near(hi, wh, "hi", k_ws[i]);
            ck_assert(lo <= hi);
            if (fabs(k_ws[i]) > (VBUS + RES * IMAX) / KT) {
                ck_assert_msg(lo == hi, "w = %g: lo %g hi %g", k_ws[i], lo, hi);
            } else {
                ck_assert_msg(lo < hi, "w = %g: lo %g hi %g", k_ws[i], lo, hi);
            }
        }
        /* spot values worked out on paper */
        float lo, hi;
        act_f32_bounds(&a, 0.0f, &lo, &hi);
        ck_assert_float_eq_tol(hi, 0.125496f, 1e-6f); /* Kt i_max */
        ck_assert_float_eq_tol(lo, -0.125496f, 1e-6f);
        act_f32_bounds(&a, 600.0f, &lo, &hi);
        ck_assert_float_eq_tol(hi, 0.0917197f, 1e-6f); /* 0.036 (24 - 21.6) / 0.942 */
        ck_assert_float_eq_tol(lo, -0.125496f, 1e-6f);
        act_f32_bounds(&a, -600.0f, &lo, &hi);
        ck_assert_float_eq_tol(hi, 0.125496f, 1e-6f);
        ck_assert_float_eq_tol(lo, -0.0917197f, 1e-6f);
        act_f32_bounds(&a, 700.0f, &lo, &hi); /* beyond no-load: even hi brakes */
        ck_assert_float_eq_tol(hi, -0.0458599f, 1e-6f);
        ck_assert_float_eq_tol(lo, -0.125496f, 1e-6f);
        act_f32_bounds(&a, 800.0f, &lo, &hi); /* header: both what the supply gives */
        ck_assert_float_eq(lo, hi);
        ck_assert_float_eq_tol(lo, -0.183439f, 1e-6f); /* 0.036 (24 - 28.8) / 0.942 */
        act_f32_bounds(&a, -800.0f, &lo, &hi);
        ck_assert_float_eq(lo, hi);
        ck_assert_float_eq_tol(lo, 0.183439f, 1e-6f); /* -0.036 (24 - 28.8) / 0.942 */
    }
}
END_TEST

/* c2_max caps the motor modes too; in torque mode it is the only bound, and
 * 0 there is no bound at all. */
START_TEST(test_bounds_cap)
{
    const uint8_t modes[] = {ACT_MODE_CURRENT, ACT_MODE_DUTY};
    for (unsigned m = 0; m < 2; m++) {
        const act_f32_cfg_t a = act_b(modes[m], 0.05f);
        for (unsigned i = 0; i < N_WS; i++) {
            float lo, hi;
            double wl, wh;
            act_f32_bounds(&a, (float)k_ws[i], &lo, &hi);
            by_hand(k_ws[i], (double)0.05f, &wl, &wh);
            assert_near(lo, wl, "capped lo", k_ws[i]);
            assert_near(hi, wh, "capped hi", k_ws[i]);
            ck_assert(lo <= hi);
            if (lo < hi) {
                ck_assert(lo >= -0.05f && hi <= 0.05f);
            } /* collapsed, the bound is the motor's, even above the cap: 1.83 N m at -2000 */
        }
        float lo, hi;
        act_f32_bounds(&a, 600.0f, &lo, &hi); /* the cap below the voltage limit */
        ck_assert_float_eq(hi, 0.05f);
        ck_assert_float_eq(lo, -0.05f);
        act_f32_bounds(&a, 700.0f, &lo, &hi); /* the motor's own bound below the cap */
        ck_assert_float_eq_tol(hi, -0.0458599f, 1e-6f);
        ck_assert_float_eq(lo, -0.05f);
    }
    act_f32_cfg_t t = act_b(ACT_MODE_TORQUE, 0.07f);
    for (unsigned i = 0; i < N_WS; i++) {
        float lo, hi;
        act_f32_bounds(&t, (float)k_ws[i], &lo, &hi);
        ck_assert_float_eq(lo, -0.07f);
        ck_assert_float_eq(hi, 0.07f);
    }
    t.c2_max = 0.0f;
    float lo, hi;
    act_f32_bounds(&t, 5000.0f, &lo, &hi);
    ck_assert(hi >= FLT_MAX && lo <= -FLT_MAX);
    ck_assert_float_eq(act_f32_command(&t, 0.123f, 5000.0f), 0.123f);
}
END_TEST

/* A missing wheel speed (NaN) gives the bounds at w = 0 (not NaN bounds). */
START_TEST(test_bounds_nan_w)
{
    const uint8_t modes[] = {ACT_MODE_CURRENT, ACT_MODE_DUTY};
    for (unsigned m = 0; m < 2; m++) {
        for (int capped = 0; capped < 2; capped++) {
            const act_f32_cfg_t a = act_b(modes[m], capped ? 0.1f : 0.0f);
            float lo, hi, lo0, hi0;
            act_f32_bounds(&a, NAN, &lo, &hi);
            act_f32_bounds(&a, 0.0f, &lo0, &hi0);
            ck_assert(isfinite(lo) && isfinite(hi));
            ck_assert_float_eq(lo, lo0);
            ck_assert_float_eq(hi, hi0);
            /* and the duty command at NaN is the one at w = 0 */
            ck_assert_float_eq(act_f32_command(&a, 0.03f, NAN), act_f32_command(&a, 0.03f, 0.0f));
        }
    }
}
END_TEST

START_TEST(test_check_rejects)
{
    const act_f32_cfg_t good = act_b(ACT_MODE_CURRENT, 0.0f);
    ck_assert_int_eq(act_f32_check(&good), IWIP_OK);
    act_f32_cfg_t a = good;
    a.mode = 0u;
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    a.mode = 4u;
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    a = good; a.c2_max = -0.01f;
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    a = good; a.c2_max = NAN;
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    a = good; a.c2_max = INFINITY;
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    float *fields[] = {&a.kt, &a.r, &a.vbus, &a.i_max};
    const float bad[] = {0.0f, -1.0f, NAN, INFINITY};
    for (int mode = ACT_MODE_CURRENT; mode <= ACT_MODE_DUTY; mode++) {
        for (unsigned f = 0; f < 4; f++) {
            for (unsigned b = 0; b < 4; b++) {
                a = good;
                a.mode = (uint8_t)mode;
                *fields[f] = bad[b];
                ck_assert_msg(act_f32_check(&a) == IWIP_EINVAL, "mode %d field %u value %g", mode,
                              f, bad[b]);
            }
        }
    }
    /* the torque mode has no motor: its parameters are not looked at */
    a = good;
    a.mode = ACT_MODE_TORQUE;
    a.kt = a.r = a.vbus = a.i_max = 0.0f;
    ck_assert_int_eq(act_f32_check(&a), IWIP_OK);
    a.c2_max = -1.0f; /* but its cap is */
    ck_assert_int_eq(act_f32_check(&a), IWIP_EINVAL);
    /* the cores refuse what act_f32_check refuses */
    ctrl_f32_cfg_t c;
    ctrl_f32_cfg_default(&c, 0.005f);
    c.act = good;
    c.act.r = 0.0f;
    static ctrl_f32_t cf;
    ctrl_q31_cfg_t q;
    ck_assert_int_eq(ctrl_f32_init(&cf, &c), IWIP_EINVAL);
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&q, &c), IWIP_EINVAL);
}
END_TEST

/* The commands: current C2/Kt; duty (R C2/Kt + Kt w)/vbus clamped to +-1;
 * at the voltage-limited bound the duty is exactly full scale. */
START_TEST(test_commands)
{
    const act_f32_cfg_t cur = act_b(ACT_MODE_CURRENT, 0.0f);
    const act_f32_cfg_t duty = act_b(ACT_MODE_DUTY, 0.0f);
    ck_assert_float_eq_tol(act_f32_command(&cur, 0.1f, 600.0f), 0.1f / 0.036f, 1e-6f);
    ck_assert_float_eq_tol(act_f32_command(&cur, -0.05f, 0.0f), -1.388889f, 1e-6f);
    /* (0.942 0.05 / 0.036 + 0.036 100) / 24 = 0.204514 */
    ck_assert_float_eq_tol(act_f32_command(&duty, 0.05f, 100.0f), 0.2045139f, 1e-6f);
    ck_assert_float_eq_tol(act_f32_command(&duty, 0.0f, -300.0f), -0.45f, 1e-6f);
    ck_assert_float_eq(act_f32_command(&duty, 0.1f, 600.0f), 1.0f);   /* 1.009 clamped */
    ck_assert_float_eq(act_f32_command(&duty, -0.1f, -600.0f), -1.0f);
    ck_assert_float_eq(act_f32_command(&duty, 10.0f, 0.0f), 1.0f);
    ck_assert_float_eq(act_f32_command(&duty, -10.0f, 0.0f), -1.0f);
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        const float w = (float)sgn * 600.0f;
        float lo, hi;
        act_f32_bounds(&duty, w, &lo, &hi);
        /* at +600 the upper bound is the voltage's, at -600 the lower one */
        const float at = sgn > 0 ? hi : lo;
        ck_assert_float_eq_tol(act_f32_command(&duty, at, w), (float)sgn, 2e-6f);
    }
}
END_TEST

/* The simulator's drive (host_sim/motor.c) is the truth the bounds model:
 * (lo, hi)(w) = (-hi, -lo)(-w) (the motor is odd in w and C2), and beyond
 * (vbus + R i_max)/Kt the one torque both bounds name is the torque the
 * drive gives there whatever it is asked ("the torque the drive gives
 * anyway", act_f32.h).
 * FAILS (bug in firmware/core/act_f32.c and act_q31.c, disabled below):
 * for w > +757.9 rad/s both bounds are set to the lower bound -Kt i_max
 * (-0.1255 N m at 800 rad/s), but at that speed the drive at full supply
 * gives Kt (vbus - Kt w)/R = -0.1834 N m, the *upper* bound of the formula
 * (motor_eval: any current command ends at v = +vbus); for w < -757.9 the
 * code picks the right one (+0.1834 N m at -800). The choice should follow
 * the sign of w (both = hi for w > 0, both = lo for w < 0). */
START_TEST(test_bounds_beyond_no_load_match_the_drive)
{
    motor_params_t m;
    memset(&m, 0, sizeof m);
    m.kt = KT;
    m.r = RES;
    m.vbus = VBUS;
    m.i_max = IMAX;
    const act_f32_cfg_t a = act_b(ACT_MODE_CURRENT, 0.0f);
    const double ws[] = {800.0, 1000.0, -800.0, -1000.0};
    for (unsigned i = 0; i < 4; i++) {
        float lo, hi, nlo, nhi;
        act_f32_bounds(&a, (float)ws[i], &lo, &hi);
        act_f32_bounds(&a, (float)-ws[i], &nlo, &nhi);
        ck_assert_msg(lo == -nhi && hi == -nlo, "w = %g: (%g, %g), at -w (%g, %g)", ws[i], lo, hi,
                      nlo, nhi);
        /* whatever current is asked, the drive gives one torque here */
        const double asks[] = {-IMAX, 0.0, IMAX};
        for (unsigned k = 0; k < 3; k++) {
            const drive_cmd_t cmd = {ACT_CURRENT, 1, asks[k]};
            motor_out_t o;
            motor_eval(&m, &cmd, ws[i], &o);
            ck_assert_msg(fabs(o.tm - lo) < 1e-5, "w = %g, i = %g: drive %g N m, bounds %g", ws[i],
                          asks[k], o.tm, lo);
        }
    }
}
END_TEST

/* ---- q31 ----------------------------------------------------------------- */

static void q31_act(const act_f32_cfg_t *f, act_q31_t *q)
{
    ctrl_f32_cfg_t c;
    ctrl_f32_cfg_default(&c, 0.005f);
    c.inertia = (float)INERTIA;
    c.act = *f;
    ctrl_q31_cfg_t k;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&k, &c), IWIP_OK);
    ck_assert_int_eq(act_q31_init(q, &k.act), IWIP_OK);
}

/* The q31 bounds on u = -C2/I (Q8.23, w Q12.19) against the float bounds / I
 * over w in [-880, 880] rad/s (up to 1.3 times the no-load speed, past the
 * collapse at 758): within 2e-4 rad/s^2 (1e-6 N m; the float bounds' own
 * rounding, ~4 ulp of 190 rad/s^2, dominates), all modes, with and without a
 * cap; lo <= hi always, lo == hi where the float bounds collapse. */
START_TEST(test_q31_bounds_agree)
{
    const uint8_t modes[] = {ACT_MODE_CURRENT, ACT_MODE_DUTY, ACT_MODE_TORQUE};
    const float caps[] = {0.0f, 0.05f};
    const double tol = 2e-4;
    for (unsigned m = 0; m < 3; m++) {
        for (unsigned c = 0; c < 2; c++) {
            if (modes[m] == ACT_MODE_TORQUE && caps[c] == 0.0f) {
                continue; /* no bound: below */
            }
            const act_f32_cfg_t f = act_b(modes[m], caps[c]);
            static act_q31_t q;
            q31_act(&f, &q);
            double worst = 0.0;
            for (double w = -880.0; w <= 880.0; w += 0.731) {
                float lo, hi;
                act_f32_bounds(&f, (float)w, &lo, &hi);
                const int32_t wq = ctrl_q31_from_double(w, ACT_Q31_W_FRAC);
                int32_t ulo, uhi;
                act_q31_u_bounds(&q, wq, &ulo, &uhi);
                ck_assert_int_le(ulo, uhi);
                const double want_hi = -(double)lo / INERTIA, want_lo = -(double)hi / INERTIA;
                const double e_hi = fabs(ctrl_q31_to_double(uhi, 23u) - want_hi);
                const double e_lo = fabs(ctrl_q31_to_double(ulo, 23u) - want_lo);
                worst = fmax(worst, fmax(e_hi, e_lo));
                ck_assert_msg(e_hi <= tol && e_lo <= tol,
                              "mode %u cap %g w %g: u in [%.7g, %.7g], float/I [%.7g, %.7g]",
                              modes[m], caps[c], w, ctrl_q31_to_double(ulo, 23u),
                              ctrl_q31_to_double(uhi, 23u), want_lo, want_hi);
                if (lo == hi) {
                    ck_assert_int_eq(ulo, uhi);
                }
            }
            ck_assert(worst > 0.0); /* the comparison saw rounding, it was not vacuous */
        }
    }
    /* torque mode without a cap: no bound */
    const act_f32_cfg_t f = act_b(ACT_MODE_TORQUE, 0.0f);
    static act_q31_t q;
    q31_act(&f, &q);
    int32_t ulo, uhi;
    act_q31_u_bounds(&q, ctrl_q31_from_double(300.0, ACT_Q31_W_FRAC), &ulo, &uhi);
    ck_assert_int_eq(uhi, INT32_MAX);
    ck_assert_int_eq(ulo, -INT32_MAX);
}
END_TEST

/* Beyond |w| = 256 / a1 = 895 rad/s (set B) the q31 bounds leave the float
 * ones. FAILS (doubtful behaviour in firmware/core/act_q31.c, disabled
 * below): a1 w (Q8.23, +-256 rad/s^2) saturates at 256 while a0 + a1 w is
 * formed, so at w = -1500 the collapsed bound is u = -65.3 rad/s^2 (C2 =
 * +0.314 N m) where the float core has -238.4 (C2 = +1.146 N m); positive w
 * is unaffected (the saturated term is not the one chosen). Only in the
 * region where the drive gives the same torque whatever it is asked. */
START_TEST(test_q31_bounds_far_beyond_no_load)
{
    const act_f32_cfg_t f = act_b(ACT_MODE_CURRENT, 0.0f);
    static act_q31_t q;
    q31_act(&f, &q);
    const double ws[] = {-1000.0, -1500.0, -2000.0, 1000.0, 1500.0, 2000.0};
    for (unsigned i = 0; i < 6; i++) {
        float lo, hi;
        act_f32_bounds(&f, (float)ws[i], &lo, &hi);
        int32_t ulo, uhi;
        act_q31_u_bounds(&q, ctrl_q31_from_double(ws[i], ACT_Q31_W_FRAC), &ulo, &uhi);
        const double want = -(double)lo / INERTIA;
        if (fabs(want) < 255.0) {
            ck_assert_msg(fabs(ctrl_q31_to_double(uhi, 23u) - want) <= 2e-4,
                          "w %g: u_hi %g, -lo/I %g", ws[i], ctrl_q31_to_double(uhi, 23u), want);
        } else {
            /* beyond Q8.23's +-256: saturated, with the right sign */
            ck_assert_int_eq(uhi, want > 0.0 ? INT32_MAX : INT32_MIN);
        }
    }
}
END_TEST

/* The q31 commands against the float ones: current (Q12.19 A) within 4e-6 A,
 * duty (Q1.30) within 1e-6, the duty clamped to exactly +-1 (Q_ONE30). */
START_TEST(test_q31_commands_agree)
{
    const act_f32_cfg_t fc = act_b(ACT_MODE_CURRENT, 0.0f), fd = act_b(ACT_MODE_DUTY, 0.0f);
    static act_q31_t qc, qd;
    q31_act(&fc, &qc);
    q31_act(&fd, &qd);
    int n_clamped = 0;
    for (double c2 = -0.3; c2 <= 0.3; c2 += 0.00731) {
        for (double w = -900.0; w <= 900.0; w += 37.3) {
            const int32_t cq = ctrl_q31_from_double(c2, CTRL_Q31_C2_FRAC);
            const int32_t wq = ctrl_q31_from_double(w, ACT_Q31_W_FRAC);
            const double i_q = ctrl_q31_to_double(act_q31_command(&qc, cq, wq), ACT_Q31_I_FRAC);
            const double i_f = act_f32_command(&fc, (float)c2, (float)w);
            ck_assert_msg(fabs(i_q - i_f) <= 4e-6, "current c2 %g w %g: q31 %.8g float %.8g", c2,
                          w, i_q, i_f);
            const int32_t draw = act_q31_command(&qd, cq, wq);
            const double d_q = ctrl_q31_to_double(draw, ACT_Q31_D_FRAC);
            const double d_f = act_f32_command(&fd, (float)c2, (float)w);
            ck_assert_msg(fabs(d_q - d_f) <= 1e-6, "duty c2 %g w %g: q31 %.9g float %.9g", c2, w,
                          d_q, d_f);
            ck_assert(draw >= -Q_ONE30 && draw <= Q_ONE30);
            const double unclamped = (RES * c2 / KT + KT * w) / VBUS;
            if (fabs(unclamped) > 1.0 + 1e-6) {
                ck_assert_int_eq(draw, unclamped > 0.0 ? Q_ONE30 : -Q_ONE30);
                n_clamped++;
            }
        }
    }
    ck_assert_int_gt(n_clamped, 100);
    /* torque mode: the command is C2 itself */
    const act_f32_cfg_t ft = act_b(ACT_MODE_TORQUE, 0.0f);
    static act_q31_t qt;
    q31_act(&ft, &qt);
    ck_assert_int_eq(act_q31_command(&qt, 123456789, 99), 123456789);
}
END_TEST

START_TEST(test_q31_init_rejects)
{
    const act_f32_cfg_t f = act_b(ACT_MODE_CURRENT, 0.0f);
    ctrl_f32_cfg_t c;
    ctrl_f32_cfg_default(&c, 0.005f);
    c.inertia = (float)INERTIA;
    c.act = f;
    ctrl_q31_cfg_t k;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&k, &c), IWIP_OK);
    static act_q31_t q;
    act_q31_cfg_t a = k.act;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_OK);
    a.mode = 0u;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.a_cap = -1;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.a_lim = 0;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.a0 = 0;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.inv_kt = 0;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.a1 = -1;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    a = k.act; a.d_w = -1;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_EINVAL);
    /* torque mode needs no motor constants */
    memset(&a, 0, sizeof a);
    a.mode = ACT_MODE_TORQUE;
    ck_assert_int_eq(act_q31_init(&q, &a), IWIP_OK);
    /* a motor the formats cannot hold is refused by the conversion */
    c.act.kt = 1e-6f; /* 1/Kt = 1e6 does not fit Q8.23 */
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&k, &c), IWIP_EINVAL);
}
END_TEST

/* ---- the friction model (act_f32.h "Bearing friction") ------------------ */

#define TC 3.4e-3
#define BV 1.513e-5
#define WC 1.0

static act_f32_cfg_t act_fr(uint8_t mode, float c2_max)
{
    act_f32_cfg_t a = act_b(mode, c2_max);
    a.tc = (float)TC;
    a.b = (float)BV;
    a.w_c = (float)WC;
    return a;
}

static double f_hand(double w)
{
    return TC * w / (fabs(w) + WC) + BV * w;
}

/* f(w) = tc w / (|w| + w_c) + b w (0 at NaN and in torque mode); the
 * bounds on C2 are the motor's less f (the formulas above with f taken
 * off both); the command is for C2 + f; the q31 build agrees (f within
 * 2e-8 N m, the bounds on u within 2e-4 rad/s^2, the current within 4e-6 A);
 * act_f32_check refuses a negative model or tc > 0 with w_c = 0. */
START_TEST(test_friction_model)
{
    const act_f32_cfg_t a = act_fr(ACT_MODE_CURRENT, 0.0f);
    ck_assert_int_eq(act_f32_check(&a), IWIP_OK);
    static act_q31_t q;
    q31_act(&a, &q);
    for (unsigned i = 0; i < N_WS; i++) {
        const double w = k_ws[i];
        if (fabs(w) > 880.0) {
            continue; /* the q31 range limit above */
        }
        const double f = f_hand(w);
        ck_assert_msg(fabs(act_f32_friction(&a, (float)w) - f) <= 1e-9, "f(%g) %g, by hand %g", w,
                      act_f32_friction(&a, (float)w), f);
        float lo, hi;
        double wl, wh;
        act_f32_bounds(&a, (float)w, &lo, &hi);
        /* the motor's bounds less f; crossed: both the supply's (hi for w > 0) */
        wh = KT * fmin(IMAX, (VBUS - KT * w) / RES) - f;
        wl = -(KT * fmin(IMAX, (VBUS + KT * w) / RES) + f);
        if (wh < wl) {
            if (w > 0.0) {
                wl = wh;
            } else {
                wh = wl;
            }
        }
        assert_near(lo, wl, "friction lo", w);
        assert_near(hi, wh, "friction hi", w);
        ck_assert_msg(fabs(act_f32_command(&a, 0.05f, (float)w) - (0.05 + f) / KT) <= 2e-6,
                      "current command at %g", w);
        const int32_t wq = ctrl_q31_from_double(w, ACT_Q31_W_FRAC);
        const double fq = ctrl_q31_to_double(act_q31_friction(&q, wq), CTRL_Q31_C2_FRAC);
        ck_assert_msg(fabs(fq - f) <= 2e-8, "q31 f(%g) %.9g, by hand %.9g", w, fq, f);
        int32_t ulo, uhi;
        act_q31_u_bounds(&q, wq, &ulo, &uhi);
        ck_assert_msg(fabs(ctrl_q31_to_double(uhi, 23u) + lo / INERTIA) <= 2e-4 &&
                          fabs(ctrl_q31_to_double(ulo, 23u) + hi / INERTIA) <= 2e-4,
                      "q31 bounds with friction at %g", w);
        const double iq = ctrl_q31_to_double(
            act_q31_command(&q, ctrl_q31_from_double(0.05, CTRL_Q31_C2_FRAC), wq), ACT_Q31_I_FRAC);
        ck_assert_msg(fabs(iq - (0.05 + f) / KT) <= 4e-6, "q31 current at %g: %g", w, iq);
    }
    ck_assert_float_eq(act_f32_friction(&a, NAN), 0.0f);
    ck_assert(fabsf(act_f32_friction(&a, 1e4f)) < (float)(TC + BV * 1e4 + 1e-6));
    ck_assert(act_f32_friction(&a, -300.0f) < 0.0f); /* odd: it opposes the motion */
    const act_f32_cfg_t t = act_fr(ACT_MODE_TORQUE, 0.0f);
    ck_assert_float_eq(act_f32_friction(&t, 300.0f), 0.0f);
    ck_assert_float_eq(act_f32_command(&t, 0.02f, 300.0f), 0.02f);
    /* duty: for C2 + f, at the voltage's own speed term */
    const act_f32_cfg_t d = act_fr(ACT_MODE_DUTY, 0.0f);
    const double f100 = f_hand(100.0);
    ck_assert_float_eq_tol(act_f32_command(&d, 0.05f, 100.0f),
                           (float)((RES * (0.05 + f100) / KT + KT * 100.0) / VBUS), 1e-6f);
    act_f32_cfg_t b = a;
    b.tc = -1e-3f;
    ck_assert_int_eq(act_f32_check(&b), IWIP_EINVAL);
    b = a; b.b = -1e-6f;
    ck_assert_int_eq(act_f32_check(&b), IWIP_EINVAL);
    b = a; b.w_c = 0.0f;
    ck_assert_int_eq(act_f32_check(&b), IWIP_EINVAL);
    b.tc = 0.0f; /* no Coulomb term: w_c unused */
    ck_assert_int_eq(act_f32_check(&b), IWIP_OK);
    b = a; b.b = NAN;
    ck_assert_int_eq(act_f32_check(&b), IWIP_EINVAL);
}
END_TEST

/* ---- the momentum loop ---------------------------------------------------- */

#define I2 0.57e-3
#define MLG 0.478
#define DT 0.005

/* set B's loop with poles at wn = 0.5 rad/s, zeta 1 (calib.c's formulas),
 * the reference feedforward of the 3 s sine, filter tau = 1 s */
static mom_f32_cfg_t mom_cfg(float e_on, float lean_max)
{
    const double wn = 0.5, zeta = 1.0, w_ref = 2.0 * M_PI / 3.0;
    mom_f32_cfg_t m;
    m.k_ff = (float)(MLG / (I2 * w_ref * w_ref) + INERTIA / I2 + 1.0);
    m.kp = (float)(2.0 * zeta * wn * I2 / MLG);
    m.ki = (float)(wn * wn * I2 / MLG);
    m.a = (float)(1.0 - exp(-DT / 1.0));
    m.lean_max = lean_max;
    m.e_on = e_on;
    return m;
}

static void mom_q31_from(const mom_f32_cfg_t *f, mom_q31_t *q)
{
    ctrl_f32_cfg_t c;
    ctrl_f32_cfg_default(&c, (float)DT);
    c.inertia = (float)INERTIA;
    c.mom = *f;
    ctrl_q31_cfg_t k;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&k, &c), IWIP_OK);
    ck_assert_int_eq(mom_q31_init(q, &k.mom), IWIP_OK);
}

static int32_t qw(double w)
{
    return ctrl_q31_from_double(w, MOM_Q31_W_FRAC);
}

START_TEST(test_mom_init_rejects)
{
    const mom_f32_cfg_t good = mom_cfg(150.0f, 0.0873f);
    static mom_f32_t m;
    ck_assert_int_eq(mom_f32_init(&m, &good, (float)DT), IWIP_OK);
    mom_f32_cfg_t b = good;
    ck_assert_int_eq(mom_f32_init(&m, &b, 0.0f), IWIP_EINVAL); /* dt */
    b = good; b.a = 0.0f;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.a = 1.0001f;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.a = 1.0f; /* no filter: fine */
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_OK);
    b = good; b.kp = -1e-6f;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.ki = NAN;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.k_ff = -1.0f;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.lean_max = -0.1f;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    b = good; b.e_on = INFINITY;
    ck_assert_int_eq(mom_f32_init(&m, &b, (float)DT), IWIP_EINVAL);
    static mom_q31_t q;
    mom_q31_from(&good, &q);
    mom_q31_cfg_t k = q.cfg;
    k.a = 0;
    ck_assert_int_eq(mom_q31_init(&q, &k), IWIP_EINVAL);
    k = q.cfg; k.a = Q_ONE30 + 1;
    ck_assert_int_eq(mom_q31_init(&q, &k), IWIP_EINVAL);
    k = q.cfg; k.lean_max = -1;
    ck_assert_int_eq(mom_q31_init(&q, &k), IWIP_EINVAL);
    k = q.cfg; k.e_on = -1;
    ck_assert_int_eq(mom_q31_init(&q, &k), IWIP_EINVAL);
}
END_TEST

/* Engagement: off (lean 0) while |e_f| < e_on, however long; on at the
 * step the filtered error first reaches e_on (the step a hand-run of the
 * filter gives), bumpless (the lean at that step is the integral's one
 * increment -ki dt e), then latched while the error is back below e_on, and
 * off again after a reset. e = w + k_ff r': the reference's swing alone
 * (w = -k_ff r') never engages it. Both builds. */
START_TEST(test_mom_engage_latch_reset)
{
    const mom_f32_cfg_t cfg = mom_cfg(150.0f, 0.0873f);
    static mom_f32_t m;
    static mom_q31_t q;
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &q);
    /* a wheel swing of 500 rad/s that is all the reference's: e = 0 */
    for (int k = 0; k < 2000; k++) {
        const double rd = 2.5 * sin(0.01 * k);
        const double w = -(double)cfg.k_ff * rd;
        ck_assert_float_eq(mom_f32_step(&m, (float)w, 1, (float)rd), 0.0f);
        ck_assert_int_eq(mom_q31_step(&q, qw(w), 1, ctrl_q31_from_double(rd, 24u)), 0);
    }
    ck_assert_uint_eq(m.on, 0u);
    ck_assert_uint_eq(q.on, 0u);
    ck_assert_float_le(fabsf(m.ef), 1.0f);
    /* a steady error of 140 rad/s: below e_on for ever */
    for (int k = 0; k < 4000; k++) {
        ck_assert_float_eq(mom_f32_step(&m, 140.0f, 1, 0.0f), 0.0f);
        ck_assert_int_eq(mom_q31_step(&q, qw(140.0), 1, 0), 0);
    }
    ck_assert_uint_eq(m.on, 0u);
    ck_assert_uint_eq(q.on, 0u);
    ck_assert_float_eq_tol(m.ef, 140.0f, 0.01f);
    /* 200 rad/s: e_f = 200 - (200 - ef0) (1 - a)^n reaches 150 at step n */
    const double a = cfg.a;
    double ef = m.ef;
    int n_hand = 0;
    while (fabs(ef) < 150.0) {
        ef += a * (200.0 - ef);
        n_hand++;
    }
    int n_f = 0, n_q = 0;
    float lean_f = 0.0f;
    int32_t lean_q = 0;
    for (int k = 1; k <= 400 && (n_f == 0 || n_q == 0); k++) {
        const float l = mom_f32_step(&m, 200.0f, 1, 0.0f);
        const int32_t lq = mom_q31_step(&q, qw(200.0), 1, 0);
        if (n_f == 0 && m.on) {
            n_f = k;
            lean_f = l;
        } else if (n_f == 0) {
            ck_assert_float_eq(l, 0.0f);
        }
        if (n_q == 0 && q.on) {
            n_q = k;
            lean_q = lq;
        } else if (n_q == 0) {
            ck_assert_int_eq(lq, 0);
        }
    }
    ck_assert_msg(abs(n_f - n_hand) <= 1 && abs(n_q - n_hand) <= 1,
                  "engaged after %d (f32) / %d (q31) steps, by hand %d", n_f, n_q, n_hand);
    const double kidt_e = (double)cfg.ki * DT * 200.0;
    ck_assert_msg(fabs(lean_f + kidt_e) <= 1e-3 * kidt_e, "first lean %g, -ki dt e = %g", lean_f,
                  -kidt_e);
    ck_assert_msg(fabs(ctrl_q31_to_double(lean_q, 28u) + kidt_e) <= 1e-3 * kidt_e,
                  "q31 first lean %g, -ki dt e = %g", ctrl_q31_to_double(lean_q, 28u), -kidt_e);
    /* from there it grows smoothly: each step changes it by about kp a e + ki dt e */
    float prev = lean_f;
    const double step_max = 2.0 * ((double)cfg.kp * a * 200.0 + kidt_e);
    for (int k = 0; k < 100; k++) {
        const float l = mom_f32_step(&m, 200.0f, 1, 0.0f);
        ck_assert_msg(l < prev && fabs(l - prev) <= step_max, "lean %g after %g", l, prev);
        prev = l;
        (void)mom_q31_step(&q, qw(200.0), 1, 0);
    }
    /* latched: with the error back below e_on (0, then 100 rad/s) it still
     * acts: its lean answers the error (off, it would stay 0) */
    for (int k = 0; k < 2000; k++) {
        (void)mom_f32_step(&m, 0.0f, 1, 0.0f);
        (void)mom_q31_step(&q, qw(0.0), 1, 0);
    }
    ck_assert_uint_eq(m.on, 1u);
    ck_assert_uint_eq(q.on, 1u);
    ck_assert_float_lt(fabsf(m.ef), 1.0f);
    const float l0 = m.lean;
    const int32_t lq0 = q.lean;
    for (int k = 0; k < 400; k++) {
        (void)mom_f32_step(&m, 100.0f, 1, 0.0f);
        (void)mom_q31_step(&q, qw(100.0), 1, 0);
    }
    ck_assert_float_lt(m.lean, l0 - 0.01f); /* 2 s of +100 rad/s: leans the other way */
    ck_assert_int_lt(q.lean, lq0 - ctrl_q31_from_double(0.01, 28u));
    ck_assert_uint_eq(m.on, 1u);
    /* reset: off, lean 0, and 140 rad/s does not engage it again */
    mom_f32_reset(&m);
    mom_q31_reset(&q);
    for (int k = 0; k < 4000; k++) {
        ck_assert_float_eq(mom_f32_step(&m, 140.0f, 1, 0.0f), 0.0f);
        ck_assert_int_eq(mom_q31_step(&q, qw(140.0), 1, 0), 0);
    }
}
END_TEST

/* e_on = 0 engages at the first step; lean_max = 0 is off whatever the error. */
START_TEST(test_mom_e_on_zero_and_off)
{
    static mom_f32_t m;
    static mom_q31_t q;
    mom_f32_cfg_t cfg = mom_cfg(0.0f, 0.0873f);
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &q);
    ck_assert_float_lt(mom_f32_step(&m, 10.0f, 1, 0.0f), 0.0f);
    ck_assert_int_lt(mom_q31_step(&q, qw(10.0), 1, 0), 0);
    ck_assert_uint_eq(m.on, 1u);
    ck_assert_uint_eq(q.on, 1u);
    /* the loop engages even at e = 0 with e_on = 0 (|0| >= 0) */
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    (void)mom_f32_step(&m, 0.0f, 1, 0.0f);
    ck_assert_uint_eq(m.on, 1u);
    cfg = mom_cfg(0.0f, 0.0f);
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &q);
    for (int k = 0; k < 3000; k++) {
        ck_assert_float_eq(mom_f32_step(&m, 3000.0f, 1, 1.0f), 0.0f);
        ck_assert_int_eq(mom_q31_step(&q, qw(3000.0), 1, 0), 0);
    }
    ck_assert_uint_eq(m.on, 0u);
    ck_assert_uint_eq(q.on, 0u);
    ck_assert_uint_eq(m.sat, 0u);
}
END_TEST

/* The lean is clamped to +-lean_max, sat set there; back-calculation: the
 * integral holds only what the limit leaves, so after the error reverses the
 * lean leaves the limit within the same few steps whether it sat there for
 * 1 s or for 100 s (a wound-up integral would take ~100 times longer). */
static int leave_steps(int sat_steps, int q31)
{
    const float lm = 0.0873f;
    const mom_f32_cfg_t cfg = mom_cfg(0.0f, lm);
    static mom_f32_t m;
    static mom_q31_t q;
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &q);
    const int32_t lmq = q.cfg.lean_max;
    for (int k = 0; k < sat_steps; k++) {
        if (q31) {
            const int32_t l = mom_q31_step(&q, qw(400.0), 1, 0);
            ck_assert_int_ge(l, -lmq);
        } else {
            const float l = mom_f32_step(&m, 400.0f, 1, 0.0f);
            ck_assert_float_ge(l, -lm);
        }
    }
    if (q31) {
        ck_assert_int_eq(q.lean, -lmq);
        ck_assert_uint_eq(q.sat, 1u);
    } else {
        ck_assert_float_eq(m.lean, -lm);
        ck_assert_uint_eq(m.sat, 1u);
    }
    for (int k = 1; k <= 20000; k++) {
        if (q31) {
            if (mom_q31_step(&q, qw(-400.0), 1, 0) > -lmq) {
                ck_assert_uint_eq(q.sat, 0u);
                return k;
            }
        } else if (mom_f32_step(&m, -400.0f, 1, 0.0f) > -lm) {
            ck_assert_uint_eq(m.sat, 0u);
            return k;
        }
    }
    return -1;
}

START_TEST(test_mom_clamp_no_windup)
{
    for (int q31 = 0; q31 < 2; q31++) {
        const int short_sat = leave_steps(200, q31), long_sat = leave_steps(20000, q31);
        const char *core = q31 ? "q31" : "f32";
        ck_assert_msg(short_sat > 0 && short_sat <= 20, "%s: left after %d steps", core, short_sat);
        ck_assert_msg(long_sat == short_sat,
                      "%s: left after %d steps (1 s at the limit), %d (100 s)", core, short_sat,
                      long_sat);
    }
    /* and the positive side, exactly at +lean_max */
    const mom_f32_cfg_t cfg = mom_cfg(0.0f, 0.0873f);
    static mom_f32_t m;
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    for (int k = 0; k < 3000; k++) {
        ck_assert_float_le(mom_f32_step(&m, -400.0f, 1, 0.0f), 0.0873f);
    }
    ck_assert_float_eq(m.lean, 0.0873f);
    ck_assert_uint_eq(m.sat, 1u);
}
END_TEST

/* A missing wheel sample (NaN, or fresh = 0) repeats the last error: the run
 * equals one where that sample is given again, bit for bit. */
START_TEST(test_mom_missing_sample_repeats)
{
    const mom_f32_cfg_t cfg = mom_cfg(20.0f, 0.0873f);
    static mom_f32_t a, b;
    static mom_q31_t qa, qb;
    ck_assert_int_eq(mom_f32_init(&a, &cfg, (float)DT), IWIP_OK);
    ck_assert_int_eq(mom_f32_init(&b, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &qa);
    mom_q31_from(&cfg, &qb);
    /* the last sample actually given (w, r') */
    float w_last = 0.0f, rd_last = 0.0f;
    int32_t wq_last = 0, rdq_last = 0;
    int missing = 0;
    for (int k = 0; k < 3000; k++) {
        const float w = 60.0f * sinf(0.003f * (float)k) + 10.0f;
        const float rd = 0.1f * cosf(0.004f * (float)k);
        const int32_t wq = qw(w), rdq = ctrl_q31_from_double(rd, 24u);
        const int gap = (k % 7) >= 4; /* 3 of every 7 missing */
        /* a: the gap as the cores see it; b: the last sample given again */
        const float la = mom_f32_step(&a, gap ? 1234.5f : w, !gap, rd);
        const float lb = gap ? mom_f32_step(&b, w_last, 1, rd_last) : mom_f32_step(&b, w, 1, rd);
        const int32_t lqa = mom_q31_step(&qa, gap ? 123456 : wq, !gap, rdq);
        const int32_t lqb = gap ? mom_q31_step(&qb, wq_last, 1, rdq_last)
                                : mom_q31_step(&qb, wq, 1, rdq);
        ck_assert_float_eq(la, lb);
        ck_assert_float_eq(a.e, b.e);
        ck_assert_int_eq(lqa, lqb);
        ck_assert_int_eq(qa.e, qb.e);
        if (!gap) {
            w_last = w;
            rd_last = rd;
            wq_last = wq;
            rdq_last = rdq;
        }
        missing += gap;
    }
    ck_assert_int_gt(missing, 1000);
    ck_assert_uint_eq(a.on, 1u); /* the run exercised the engaged loop */
    ck_assert_uint_eq(qa.on, 1u);
    ck_assert_float_ne(a.lean, 0.0f);
}
END_TEST

/* Closed loop on the loop's own model i2 de/dt = mlg lean + d, d = 0.01 N m
 * (a constant C1; the inner loop taken as converged, r' = 0): e ramps at
 * d/i2 until e_f reaches e_on = 150, the loop engages, and after 60 s the
 * error is back to ~0 and the lean is -d/mlg (-1.2 deg); float and q31 agree. */
START_TEST(test_mom_closed_loop)
{
    const double d = 0.01;
    const mom_f32_cfg_t cfg = mom_cfg(150.0f, 0.0873f);
    static mom_f32_t m;
    static mom_q31_t q;
    ck_assert_int_eq(mom_f32_init(&m, &cfg, (float)DT), IWIP_OK);
    mom_q31_from(&cfg, &q);
    double ef = 0.0, eq = 0.0, lf = 0.0, lq = 0.0, peak = 0.0, dl_max = 0.0;
    int on_f = -1, on_q = -1;
    const int n = (int)(60.0 / DT);
    for (int k = 0; k < n; k++) {
        lf = mom_f32_step(&m, (float)ef, 1, 0.0f);
        lq = ctrl_q31_to_double(mom_q31_step(&q, qw(eq), 1, 0), 28u);
        if (on_f < 0 && m.on) {
            on_f = k;
        }
        if (on_q < 0 && q.on) {
            on_q = k;
        }
        ck_assert(fabs(lf) <= (double)cfg.lean_max);
        ef += DT * (MLG * lf + d) / I2;
        eq += DT * (MLG * lq + d) / I2;
        peak = fmax(peak, ef);
        dl_max = fmax(dl_max, fabs(lf - lq));
    }
    ck_assert_msg(on_f > 0 && abs(on_f - on_q) <= 1, "engaged at %d (f32) %d (q31)", on_f, on_q);
    ck_assert_msg(peak > 150.0 && peak < 400.0, "peak error %g", peak); /* it did fill, then turn */
    ck_assert_msg(fabs(ef) < 0.5 && fabs(eq) < 0.5, "final error %g (f32) %g (q31)", ef, eq);
    const double want = -d / MLG;
    ck_assert_msg(fabs(lf - want) < 1e-3 * fabs(want), "lean %g, -d/mlg %g", lf, want);
    ck_assert_msg(fabs(lq - want) < 1e-3 * fabs(want), "q31 lean %g, -d/mlg %g", lq, want);
    ck_assert_msg(dl_max < 2e-4, "float and q31 leans differ by up to %g rad", dl_max);
    ck_assert_uint_eq(m.sat, 0u);
}
END_TEST

/* ---- the actuator inside the cores ---------------------------------------- */

static void ctrl_cfg_current(ctrl_f32_cfg_t *c)
{
    ctrl_f32_cfg_default(c, (float)DT);
    c->inertia = (float)INERTIA;
    c->diff.model_a = (float)(MLG / INERTIA);
    c->diff.mode = RED_MODE_OBSERVER;
    c->diff.L = 12.0f;
    c->qc.alpha = 1300.0f;
    c->qc.t0 = 0.05f;
    c->act = act_b(ACT_MODE_CURRENT, 0.0f);
}

/* the wheel speeds fed in, in turn: within the current limit, at the
 * voltage limit, beyond no-load, missing, negative */
static float wheel_at(int k)
{
    static const float ws[] = {0.0f, 300.0f, 600.0f, 640.0f, NAN, -600.0f, 700.0f, 620.0f,
                               -200.0f, 650.0f, NAN, 580.0f, 800.0f};
    return ws[k % (int)(sizeof ws / sizeof ws[0])];
}

/* Float core, current mode, a large error each way: C2 never leaves
 * act_f32_bounds at the last wheel speed received, sat bit0/bit1 are set
 * exactly when C2 is at the upper/lower bound, and the saturated steps are
 * most of the run; tlm.cmd = C2/Kt. */
START_TEST(test_ctrl_f32_within_bounds)
{
    ctrl_f32_cfg_t c;
    ctrl_cfg_current(&c);
    static ctrl_f32_t k;
    ck_assert_int_eq(ctrl_f32_init(&k, &c), IWIP_OK);
    ctrl_f32_reset(&k, 0.3f);
    float w_last = 0.0f;
    int at_hi = 0, at_lo = 0;
    for (int i = 0; i < 1200; i++) {
        const float y = (i / 300) % 2 == 0 ? 0.3f : -0.3f;
        const float w = wheel_at(i);
        if (isfinite(w)) {
            w_last = w;
        }
        const float c2 = ctrl_f32_step(&k, y, 1, w, 1);
        const ctrl_f32_tlm_t *t = ctrl_f32_telemetry(&k);
        float lo, hi;
        act_f32_bounds(&c.act, w_last, &lo, &hi);
        /* within the bounds once running; 0 in the warm-up (even out of bounds) */
        ck_assert_msg(t->running ? (c2 >= lo && c2 <= hi) : (c2 == 0.0f),
                      "step %d w %g: C2 %g outside [%g, %g]", i, w_last, c2, lo, hi);
        ck_assert_float_eq(t->w, w_last);
        ck_assert_float_eq(t->c2, c2);
        ck_assert_float_eq(t->cmd, c2 / 0.036f);
        if (t->running) {
            ck_assert_uint_eq((t->sat & 1u) != 0u, c2 >= hi);
            ck_assert_uint_eq((t->sat & 2u) != 0u, c2 <= lo);
            at_hi += (t->sat & 1u) != 0u;
            at_lo += (t->sat & 2u) != 0u;
        } else {
            ck_assert_uint_eq(t->sat & 3u, 0u);
        }
    }
    ck_assert_msg(at_hi > 150 && at_lo > 150, "at the upper bound %d, lower %d steps", at_hi,
                  at_lo);
}
END_TEST

/* The same in the q31 core: C2 (Q27) within the float bounds (within 1e-6
 * N m, the conversion's rounding) after the warm-up, the sat bits at the u
 * bounds, tlm.cmd (Q19 A) = C2/Kt within 4e-6 A. */
START_TEST(test_ctrl_q31_within_bounds)
{
    ctrl_f32_cfg_t c;
    ctrl_cfg_current(&c);
    ctrl_q31_cfg_t qc;
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&qc, &c), IWIP_OK);
    static ctrl_q31_t k;
    ck_assert_int_eq(ctrl_q31_init(&k, &qc), IWIP_OK);
    ctrl_q31_reset(&k, ctrl_q31_from_double(0.3, 28u));
    float w_last = 0.0f;
    int at_hi = 0, at_lo = 0;
    for (int i = 0; i < 1200; i++) {
        const double y = (i / 300) % 2 == 0 ? 0.3 : -0.3;
        const float w = wheel_at(i);
        if (isfinite(w)) {
            w_last = w;
        }
        const int32_t c2q = ctrl_q31_step(&k, ctrl_q31_from_double(y, 28u), 1,
                                          isfinite(w) ? ctrl_q31_from_double(w, 19u) : 0,
                                          isfinite(w));
        const ctrl_q31_tlm_t *t = ctrl_q31_telemetry(&k);
        const double c2 = ctrl_q31_to_double(c2q, CTRL_Q31_C2_FRAC);
        const double cmd = ctrl_q31_to_double(t->cmd, ACT_Q31_I_FRAC);
        ck_assert_msg(fabs(cmd - c2 / KT) <= 4e-6, "step %d: cmd %g A, C2/Kt %g", i, cmd, c2 / KT);
        if (!t->running) {
            continue;
        }
        float lo, hi;
        act_f32_bounds(&c.act, w_last, &lo, &hi);
        ck_assert_msg(c2 >= lo - 1e-6 && c2 <= hi + 1e-6, "step %d w %g: C2 %.8g outside [%g, %g]",
                      i, w_last, c2, lo, hi);
        /* the bits are exactly "u at its q31 bound" (u_lo is C2's upper one) */
        int32_t ulo, uhi;
        act_q31_u_bounds(&k.act, t->w, &ulo, &uhi);
        ck_assert_int_eq(t->w, ctrl_q31_from_double(w_last, 19u));
        ck_assert_uint_eq((t->sat & 1u) != 0u, t->u <= ulo);
        ck_assert_uint_eq((t->sat & 2u) != 0u, t->u >= uhi);
        if (t->sat & 1u) {
            ck_assert_msg(fabs(c2 - hi) <= 1e-6, "step %d: bit0 with C2 %g, hi %g", i, c2, hi);
        }
        if (t->sat & 2u) {
            ck_assert_msg(fabs(c2 - lo) <= 1e-6, "step %d: bit1 with C2 %g, lo %g", i, c2, lo);
        }
        at_hi += (t->sat & 1u) != 0u;
        at_lo += (t->sat & 2u) != 0u;
    }
    ck_assert_msg(at_hi > 150 && at_lo > 150, "at the upper bound %d, lower %d steps", at_hi,
                  at_lo);
}
END_TEST

/* During the warm-up (t <= t0) u is 0 in both cores (qc3: "the warm-up's 0
 * is not clamped"), so both command C2 = -I u = 0 whatever the wheel speed.
 * FAILS (doubtful behaviour in firmware/core/ctrl_f32.c, disabled below):
 * the float core clamps C2 into the drive's bounds after the fact, so with
 * the wheel beyond the no-load speed (w = 700 rad/s: bounds [-0.1255,
 * -0.0459] N m) it commands -0.0459 N m during the warm-up, and the q31
 * core (C2 = -I u, u unclamped) commands 0: the cores differ, and the float
 * one drives the motor while "u is held at 0". */
START_TEST(test_ctrl_warmup_beyond_no_load)
{
    ctrl_f32_cfg_t c;
    ctrl_cfg_current(&c);
    static ctrl_f32_t kf;
    static ctrl_q31_t kq;
    ctrl_q31_cfg_t qc;
    ck_assert_int_eq(ctrl_f32_init(&kf, &c), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&qc, &c), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_init(&kq, &qc), IWIP_OK);
    for (int i = 0; i < 5; i++) {
        const float cf = ctrl_f32_step(&kf, 0.0f, 1, 700.0f, 1);
        const int32_t cq = ctrl_q31_step(&kq, 0, 1, ctrl_q31_from_double(700.0, 19u), 1);
        ck_assert_uint_eq(kf.tlm.running, 0u);
        ck_assert_float_eq(kf.tlm.u, 0.0f);
        ck_assert_int_eq(cq, 0);
        ck_assert_msg(cf == 0.0f, "warm-up step %d: float C2 %g N m, q31 %g", i, cf,
                      ctrl_q31_to_double(cq, CTRL_Q31_C2_FRAC));
    }
}
END_TEST

/* No wind-up in either core: held at the upper bound (w = 600 rad/s: the
 * voltage-limited 0.0917 N m) for 2 s or for 10 s, then the error
 * reversed: C2 leaves the bound within 20 steps (0.1 s) either way. A u
 * integrated beyond the bound (alpha dt = 6.5 rad/s^2 a step) would take
 * about as many steps to come back as it sat there. */
static int ctrl_leave_steps(int q31, int sat_steps)
{
    ctrl_f32_cfg_t c;
    ctrl_cfg_current(&c);
    static ctrl_f32_t kf;
    static ctrl_q31_t kq;
    ctrl_q31_cfg_t qc;
    ck_assert_int_eq(ctrl_f32_init(&kf, &c), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_cfg_from_f32(&qc, &c), IWIP_OK);
    ck_assert_int_eq(ctrl_q31_init(&kq, &qc), IWIP_OK);
    ctrl_f32_reset(&kf, 0.3f);
    ctrl_q31_reset(&kq, ctrl_q31_from_double(0.3, 28u));
    const int32_t w = ctrl_q31_from_double(600.0, 19u);
    for (int i = 0; i < sat_steps; i++) {
        if (q31) {
            (void)ctrl_q31_step(&kq, ctrl_q31_from_double(0.3, 28u), 1, w, 1);
        } else {
            (void)ctrl_f32_step(&kf, 0.3f, 1, 600.0f, 1);
        }
    }
    if (q31) {
        ck_assert_uint_eq(kq.tlm.sat & 1u, 1u);
    } else {
        ck_assert_uint_eq(kf.tlm.sat & 1u, 1u);
    }
    for (int i = 1; i <= 2000; i++) {
        const int at = q31 ? (ctrl_q31_step(&kq, ctrl_q31_from_double(-0.3, 28u), 1, w, 1),
                              (kq.tlm.sat & 1u) != 0u)
                           : (ctrl_f32_step(&kf, -0.3f, 1, 600.0f, 1), (kf.tlm.sat & 1u) != 0u);
        if (!at) {
            return i;
        }
    }
    return -1;
}

START_TEST(test_ctrl_no_windup)
{
    for (int q31 = 0; q31 < 2; q31++) {
        const int a = ctrl_leave_steps(q31, 400), b = ctrl_leave_steps(q31, 2000);
        ck_assert_msg(a > 0 && a <= 20 && b > 0 && b <= 20,
                      "%s: left the bound %d steps after 2 s at it, %d after 10 s",
                      q31 ? "q31" : "f32", a, b);
    }
}
END_TEST

Suite *act_suite(void)
{
    Suite *s = suite_create("act");
    TCase *tc = tcase_create("act");
    tcase_add_test(tc, test_bounds_formulas);
    tcase_add_test(tc, test_bounds_cap);
    tcase_add_test(tc, test_bounds_nan_w);
    tcase_add_test(tc, test_check_rejects);
    tcase_add_test(tc, test_commands);
    tcase_add_test(tc, test_bounds_beyond_no_load_match_the_drive);
    tcase_add_test(tc, test_q31_bounds_agree);
    tcase_add_test(tc, test_q31_bounds_far_beyond_no_load);
    tcase_add_test(tc, test_q31_commands_agree);
    tcase_add_test(tc, test_q31_init_rejects);
    tcase_add_test(tc, test_friction_model);
    suite_add_tcase(s, tc);
    TCase *tm = tcase_create("mom");
    tcase_add_test(tm, test_mom_init_rejects);
    tcase_add_test(tm, test_mom_engage_latch_reset);
    tcase_add_test(tm, test_mom_e_on_zero_and_off);
    tcase_add_test(tm, test_mom_clamp_no_windup);
    tcase_add_test(tm, test_mom_missing_sample_repeats);
    tcase_add_test(tm, test_mom_closed_loop);
    suite_add_tcase(s, tm);
    TCase *tk = tcase_create("ctrl");
    tcase_add_test(tk, test_ctrl_f32_within_bounds);
    tcase_add_test(tk, test_ctrl_q31_within_bounds);
    tcase_add_test(tk, test_ctrl_no_windup);
    tcase_add_test(tk, test_ctrl_warmup_beyond_no_load);
    suite_add_tcase(s, tk);
    return s;
}
