/* test_calib.c - the firmware's calibration: its field list, defaults,
 * conversions to the cores and the app, the CVN, and its files. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../firmware/config/calib_ini.h"
#include "../../firmware/core/iwip_err.h"
#include "../../firmware/port/cortex-m/pil_vec.h"
#include "../../firmware/protocol/crc32.h"
#include "fixture.h"
#include "suites.h"

static const char *write_tmp(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/iwip_cal_%d.ini", (int)getpid());
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    return path;
}

START_TEST(test_crc32_check_value)
{
    /* the CRC-32 catalogue's check value, and zlib.crc32(b"123456789") */
    const uint8_t s[] = "123456789";
    ck_assert_uint_eq(crc32_update(0xFFFFFFFFu, s, 9u) ^ 0xFFFFFFFFu, 0xCBF43926u);
    ck_assert_uint_eq(crc32_update_u32(0xFFFFFFFFu, 0x04030201u),
                      crc32_update(0xFFFFFFFFu, (const uint8_t[]){1, 2, 3, 4}, 4u));
}
END_TEST

START_TEST(test_defaults_are_the_paper_tuning)
{
    calib_t d;
    calib_defaults(&d);
    const calib_t *p = fixture_paper();
    /* everything paper.ini gives is also the default, except the model (required) */
    ck_assert_double_eq(d.alpha, p->alpha);
    ck_assert_double_eq(d.L, p->L);
    ck_assert_double_eq(d.t0_s, p->t0_s);
    ck_assert_uint_eq(d.diff_substeps, p->diff_substeps);
    ck_assert_int_eq(d.taylor, p->taylor);
    ck_assert_int_eq(d.diff_mode, p->diff_mode);
    ck_assert_double_eq(d.amplitude_deg, p->amplitude_deg);
    ck_assert_double_eq(d.period_s, p->period_s);
    ck_assert_double_eq(d.mlg_nm, 0.0);
    ck_assert_double_eq(p->mlg_nm, 0.3549);
    ck_assert_int_eq(calib_keys[CALIB_IDX_mlg_nm].flags & IK_REQUIRED, IK_REQUIRED);
    /* keys are unique across sections: --set calib.KEY needs no section */
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        for (unsigned j = i + 1u; j < CALIB_NKEYS; j++) {
            ck_assert_str_ne(calib_keys[i].key, calib_keys[j].key);
        }
    }
}
END_TEST

START_TEST(test_conversions)
{
    const calib_t *p = fixture_paper();
    ctrl_f32_cfg_t f;
    calib_ctrl_f32_cfg(p, &f);
    ck_assert_float_eq(f.dt, 0.005f);
    ck_assert_float_eq(f.diff.model_a, (float)(0.3549 / 4.572e-3));
    ck_assert_float_eq(f.ref.amplitude, (float)(5.0 * M_PI / 180.0));
    ck_assert_float_eq(f.ref.freq, (float)(1.0 / 3.0));
    ck_assert_float_eq(f.qc.alpha, 900.0f);
    ck_assert_int_eq(f.diff.mode, RED_MODE_OBSERVER);
    app_cfg_t a;
    calib_t c = *p;
    c.torque_max_nm = 0.0271;
    c.wheel_speed_max_rad_s = 400.0025;
    calib_app_cfg(&c, &a);
    ck_assert_uint_eq(a.cmd_max_raw, 2710000u);
    ck_assert_uint_eq(a.wheel_speed_max, 200001u); /* 0.002 rad/s units, rounded */
    ck_assert_uint_eq(a.enc_theta_max, 157079633u);
    ck_assert_uint_eq(a.cmd_mode, 1u);
    ck_assert_uint_eq(a.need_motor, 0u);
    ck_assert_uint_eq(a.engage_raw, 0u);
    ck_assert_uint_eq(a.abort_raw, 0u);
    /* a current-mode drive: the app clamp is a current, the torque clamp's or
     * the limit's, whichever is lower; the law needs the motor status */
    c.drive = CALIB_DRIVE_CURRENT;
    c.kt_nm_per_a = 0.036;
    c.resistance_ohm = 0.942;
    c.vbus_v = 24.0;
    c.current_max_a = 3.5;
    c.engage_deg = 5.0;
    c.abort_deg = 30.0;
    calib_app_cfg(&c, &a);
    ck_assert_uint_eq(a.cmd_mode, 2u);
    ck_assert_uint_eq(a.need_motor, 1u);
    ck_assert_uint_eq(a.cmd_max_raw, 752778u); /* 0.0271 / 0.036 A in 1e-6 A */
    ck_assert_uint_eq(a.engage_raw, 8726646u);
    ck_assert_uint_eq(a.abort_raw, 52359878u);
    c.torque_max_nm = 0.0;
    calib_app_cfg(&c, &a);
    ck_assert_uint_eq(a.cmd_max_raw, 3500000u);
    c.drive = CALIB_DRIVE_DUTY;
    calib_app_cfg(&c, &a);
    ck_assert_uint_eq(a.cmd_mode, 3u);
    ck_assert_uint_eq(a.cmd_max_raw, 1000000000u);
    /* the momentum loop: poles at wn with damping zeta on the model; the
     * feedforward of the sine reference's wheel swing */
    c = *p;
    c.omega_n_rad_s = 0.1;
    c.zeta = 1.0;
    calib_ctrl_f32_cfg(&c, &f);
    const double i2 = c.wheel_inertia_kgm2, mlg = c.mlg_nm, W = 2.0 * M_PI / 3.0;
    ck_assert_float_eq(f.mom.kp, (float)(0.2 * i2 / mlg));
    ck_assert_float_eq(f.mom.ki, (float)(0.01 * i2 / mlg));
    ck_assert_float_eq(f.mom.k_ff, (float)(mlg / (i2 * W * W) + c.inertia_kgm2 / i2 + 1.0));
    ck_assert_float_eq(f.mom.a, (float)(1.0 - exp(-0.005)));
    ck_assert_float_eq(f.mom.lean_max, (float)(5.0 * M_PI / 180.0));
    calib_app_cfg(&c, &a);
    ck_assert_uint_eq(a.need_motor, 1u);
    c.omega_n_rad_s = 0.0; /* off: no lean at all */
    calib_ctrl_f32_cfg(&c, &f);
    ck_assert_float_eq(f.mom.lean_max, 0.0f);
    /* the law binding follows arithmetic */
    static calib_law_storage_t st;
    law_t law;
    ck_assert_int_eq(calib_law_bind(p, &law, &st), IWIP_OK);
    ck_assert_ptr_eq(law.self, &st.f32);
    c = *p;
    c.arithmetic = CALIB_ARITH_FIXED;
    ck_assert_int_eq(calib_law_bind(&c, &law, &st), IWIP_OK);
    ck_assert_ptr_eq(law.self, &st.q31);
}
END_TEST

START_TEST(test_check_rejects_what_a_core_rejects)
{
    char err[INI_KEYS_ERR_LEN];
    calib_t c = *fixture_paper();
    ck_assert_int_eq(calib_check(&c, "x.ini", err), 0);
    c.drive = CALIB_DRIVE_CURRENT; /* without its motor */
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_str_eq(err, "x.ini: [actuator] kt_nm_per_a: required (> 0) with drive = current or duty");
    c.kt_nm_per_a = 0.036;
    c.resistance_ohm = 0.942;
    c.vbus_v = 24.0;
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_ptr_nonnull(strstr(err, "[actuator] current_max_a: required"));
    c.current_max_a = 3.0;
    ck_assert_int_eq(calib_check(&c, "x.ini", err), 0);
    c.engage_deg = 40.0;
    c.abort_deg = 30.0;
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_str_eq(err, "x.ini: [app] engage_deg: larger than abort_deg");
    c.engage_deg = 5.0;
    c.omega_n_rad_s = 0.1;
    c.lean_max_deg = 0.0;
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_ptr_nonnull(strstr(err, "[momentum] lean_max_deg"));
    c = *fixture_paper();
    c.arithmetic = CALIB_ARITH_FIXED;
    c.filter_order = 1; /* the fixed core has no filtering differentiator */
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_msg(strstr(err, "x.ini: [law] arithmetic: fixed: a value does not fit") != NULL,
                  "%s", err);
    c = *fixture_paper();
    c.arithmetic = CALIB_ARITH_FIXED;
    c.alpha = -1e6; /* beyond Q8.23 once multiplied by the step */
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    c = *fixture_paper();
    c.law = 7; /* no such law */
    ck_assert_int_eq(calib_check(&c, "x.ini", err), -2);
    ck_assert_msg(strstr(err, "[law] law: unknown law") != NULL, "%s", err);
    /* and the overrides are named when they took part */
    calib_file_t f;
    ck_assert_int_eq(calib_ini_load(&f, FIXTURE_PAPER, err), 0);
    ck_assert_int_eq(calib_ini_set(&f, "calib.arithmetic=fixed", "--set", err), 0);
    ck_assert_int_eq(calib_ini_set(&f, "calib.alpha=-1e6", "--set", err), 0);
    ck_assert_int_eq(calib_ini_check(&f, err), -2);
    ck_assert_msg(strstr(err, "paper.ini with its overrides: [law] arithmetic") != NULL, "%s", err);
}
END_TEST

/* the CVN identifies the values, not the text: the same calibration written
 * differently has the same CVN, any changed value another */
START_TEST(test_cvn)
{
    const calib_t *p = fixture_paper();
    const uint32_t cvn = calib_cvn(p);
    calib_file_t f;
    char err[INI_KEYS_ERR_LEN];
    char *canon = NULL;
    size_t n = 0;
    FILE *m = open_memstream(&canon, &n);
    calib_file_t pf;
    ck_assert_int_eq(calib_ini_load(&pf, FIXTURE_PAPER, err), 0);
    ck_assert_int_eq(calib_ini_write(m, &pf), 0);
    fclose(m);
    const char *path = write_tmp(canon);
    free(canon);
    ck_assert_msg(calib_ini_load(&f, path, err) == 0, "%s", err);
    ck_assert_uint_eq(calib_cvn(&f.c), cvn);
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        calib_t c = *p;
        char *v = (char *)&c + calib_keys[i].off;
        switch (calib_keys[i].type) {
        case IK_REAL: *(double *)(void *)v += 1.0; break;
        case IK_UINT: *(unsigned *)(void *)v += 1u; break;
        case IK_BOOL: *(bool *)(void *)v = !*(bool *)(void *)v; break;
        default: *(int *)(void *)v += 1; break;
        }
        ck_assert_msg(calib_cvn(&c) != cvn, "changing %s keeps the CVN", calib_keys[i].key);
    }
    unlink(path);
}
END_TEST

START_TEST(test_overrides)
{
    calib_file_t f;
    char err[INI_KEYS_ERR_LEN];
    ck_assert_int_eq(calib_ini_load(&f, FIXTURE_PAPER, err), 0);
    ck_assert_int_eq(calib_ini_set(&f, "alpha=650", "--set", err), 0);
    ck_assert_double_eq(f.c.alpha, 650.0);
    ck_assert_int_eq(calib_ini_set(&f, "arithmetic=fixed", "--set", err), 0);
    ck_assert_int_eq(f.c.arithmetic, CALIB_ARITH_FIXED);
    ck_assert_int_eq(calib_ini_set(&f, "arithmetic=double", "--set", err), -2);
    ck_assert_msg(strstr(err, "'double' is not one of: float, fixed") != NULL, "%s", err);
    ck_assert_int_eq(calib_ini_set(&f, "=3", "--set", err), -2);
    ck_assert_int_eq(calib_ini_set(&f, "hosm.alpha=3", "--set", err), -2);
    ck_assert_msg(strstr(err, "calib.hosm.alpha: not a calibration key") != NULL, "%s", err);
    ck_assert_int_eq(calib_ini_load(&f, "/nonexistent.ini", err), -1);
    ck_assert_msg(strstr(err, "/nonexistent.ini: cannot open") != NULL, "%s", err);
}
END_TEST

/* CTRL_F32_CFG_FIELDS names every member: a configuration written as PIL
 * words and read back is the same struct, byte for byte */
START_TEST(test_cfg_field_list_is_complete)
{
    ctrl_f32_cfg_t a, b;
    memset(&a, 0, sizeof a);
    calib_ctrl_f32_cfg(fixture_paper(), &a);
    /* the motor's members, set here so that each one is non-zero */
    a.act.mode = 2u;
    a.act.c2_max = 0.2f;
    a.act.kt = 0.036f;
    a.act.r = 0.9f;
    a.act.vbus = 24.0f;
    a.act.i_max = 3.0f;
    a.act.tc = 3.4e-3f;
    a.act.b = 1.5e-5f;
    a.act.w_c = 1.0f;
    a.mom.k_ff = 200.0f;
    a.mom.kp = 1e-4f;
    a.mom.ki = 1e-5f;
    a.mom.a = 0.1f;
    a.mom.lean_max = 0.08f;
    a.mom.e_on = 150.0f;
    a.diff.disc = RED_DISC_IMPLICIT;
    a.qc.implicit = 1u;
    a.qc.kappa = 2.5f;
    uint32_t w[PIL_CFG_WORDS];
    pil_cfg_put(w, &a);
    pil_cfg_get(&b, w);
    ck_assert(memcmp(&a, &b, sizeof a) == 0);
    ck_assert_uint_eq(PIL_CFG_WORDS, 42u);
}
END_TEST

Suite *calib_suite(void)
{
    Suite *s = suite_create("calib");
    TCase *tc = tcase_create("calib");
    tcase_add_test(tc, test_crc32_check_value);
    tcase_add_test(tc, test_defaults_are_the_paper_tuning);
    tcase_add_test(tc, test_conversions);
    tcase_add_test(tc, test_check_rejects_what_a_core_rejects);
    tcase_add_test(tc, test_cvn);
    tcase_add_test(tc, test_overrides);
    tcase_add_test(tc, test_cfg_field_list_is_complete);
    suite_add_tcase(s, tc);
    return s;
}
