/* calib.c - the calibration's key table, defaults, checks and conversions. */
#include "calib.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "../core/ctrl_q31_cfg.h"
#include "../core/iwip_err.h"
#include "../protocol/crc32.h"
#include "../protocol/gen/iwip_scale.h"

#define DEG (M_PI / 180.0)

const char *const calib_law_names[] = {"hosm", "lqg", "sta", NULL};
const char *const calib_arith_names[] = {"float", "fixed", NULL};
const char *const calib_mode_names[] = {"plain", "observer", NULL};
const char *const calib_disc_names[] = {"explicit", "implicit", NULL};
const char *const calib_drive_names[] = {"torque", "current", "duty", NULL};

const ini_key_t calib_keys[CALIB_NKEYS] = {
#define CALIB_KEY(...) IK_ENTRY(calib_t, __VA_ARGS__)
    CALIB_FIELDS(CALIB_KEY)
#undef CALIB_KEY
};

void calib_defaults(calib_t *c)
{
    memset(c, 0, sizeof *c);
#define CALIB_DEF(...) IK_DEFAULT(c, __VA_ARGS__)
    CALIB_FIELDS(CALIB_DEF)
#undef CALIB_DEF
}

void calib_keys_bind(ini_keys_t *t, calib_t *c, int line[CALIB_NKEYS])
{
    t->keys = calib_keys;
    t->nkeys = CALIB_NKEYS;
    t->target = c;
    t->line = line;
    t->only_known_sections = false;
}

void calib_ctrl_f32_cfg(const calib_t *c, ctrl_f32_cfg_t *o)
{
    ctrl_f32_cfg_default(o, (float)c->te_s);
    o->inertia = (float)c->inertia_kgm2;
    o->diff.model_a = (float)(c->mlg_nm / c->inertia_kgm2);
    o->act.mode = (uint8_t)(c->drive + 1);
    o->act.c2_max = (float)c->c2_max_nm;
    if (c->drive != CALIB_DRIVE_TORQUE) {
        o->act.kt = (float)c->kt_nm_per_a;
        o->act.r = (float)c->resistance_ohm;
        o->act.vbus = (float)c->vbus_v;
        o->act.i_max = (float)c->current_max_a;
        o->act.tc = (float)c->friction_coulomb_nm;
        o->act.b = (float)c->friction_viscous_nms;
        o->act.w_c = (float)c->friction_speed_rad_s;
    }
    o->diff.L = (float)c->L;
    o->diff.lambda0 = (float)c->lambda0;
    o->diff.lambda1 = (float)c->lambda1;
    o->diff.lambda2 = (float)c->lambda2;
    o->diff.eps = (float)c->eps;
    o->diff.substeps = (uint16_t)c->diff_substeps;
    o->diff.taylor = c->taylor;
    o->diff.filter = (uint8_t)c->filter_order;
    o->diff.mode = (enum red_mode)c->diff_mode;
    o->diff.disc = (uint8_t)c->diff_disc;
    o->qc.implicit = (uint8_t)c->ctrl_disc;
    o->qc.kappa = (float)c->kappa;
    o->qc.alpha = (float)c->alpha;
    o->qc.t0 = (float)c->t0_s;
    o->ref.offset = (float)(c->offset_deg * DEG);
    o->ref.amplitude = (float)(c->amplitude_deg * DEG);
    o->ref.freq = (float)(1.0 / c->period_s);
    o->ref.phase = (float)(c->phase_deg * DEG);
    o->ref.step_time = (float)c->step_time_s;
    o->ref.step = (float)(c->step_deg * DEG);
    if (c->omega_n_rad_s > 0.0) {
        /* the loop's poles at wn, damping zeta, on the model's
         * i2 q'' + mlg kp q' + mlg ki q = d (mom_f32.h) */
        const double wn = c->omega_n_rad_s, i2 = c->wheel_inertia_kgm2, mlg = c->mlg_nm;
        const double w_ref = 2.0 * M_PI / c->period_s;
        o->mom.kp = (float)(2.0 * c->zeta * wn * i2 / mlg);
        o->mom.ki = (float)(wn * wn * i2 / mlg);
        o->mom.k_ff = (float)(mlg / (i2 * w_ref * w_ref) + c->inertia_kgm2 / i2 + 1.0);
        o->mom.a = (c->filter_s > 0.0) ? (float)(1.0 - exp(-c->te_s / c->filter_s)) : 1.0f;
        o->mom.lean_max = (float)(c->lean_max_deg * DEG);
        o->mom.e_on = (float)c->engage_rad_s;
    }
}

void calib_lqg_f32_cfg(const calib_t *c, lqg_f32_cfg_t *o)
{
    ctrl_f32_cfg_t f; /* the drive and the reference as the HOSM gets them */
    calib_ctrl_f32_cfg(c, &f);
    memset(o, 0, sizeof *o);
    o->dt = (float)c->te_s;
    o->inertia = (float)c->inertia_kgm2;
    o->wheel_inertia = (float)c->wheel_inertia_kgm2;
    o->model_a = (float)(c->mlg_nm / c->inertia_kgm2);
    o->t0 = (float)c->t0_s;
    o->k[0] = (float)c->k_e;
    o->k[1] = (float)c->k_rate;
    o->k[2] = (float)c->k_wheel;
    o->kd = (float)c->kd;
    const double m[4][2] = {{c->m_e_e, c->m_e_w},
                            {c->m_rate_e, c->m_rate_w},
                            {c->m_wheel_e, c->m_wheel_w},
                            {c->m_dist_e, c->m_dist_w}};
    for (unsigned i = 0; i < 4u; i++) {
        o->m[i][0] = (float)m[i][0];
        o->m[i][1] = (float)m[i][1];
    }
    o->act = f.act;
    o->ref = f.ref;
}

void calib_sta_f32_cfg(const calib_t *c, sta_f32_cfg_t *o)
{
    ctrl_f32_cfg_t f; /* the drive, the reference and the momentum loop as the HOSM's */
    calib_ctrl_f32_cfg(c, &f);
    memset(o, 0, sizeof *o);
    o->dt = (float)c->te_s;
    o->inertia = (float)c->inertia_kgm2;
    o->model_a = (float)(c->mlg_nm / c->inertia_kgm2);
    o->t0 = (float)c->t0_s;
    o->c = (float)c->sta_c_per_s;
    o->k1 = (float)c->sta_k1;
    o->k2 = (float)c->sta_k2;
    o->L = (float)c->sta_diff_L;
    o->l0 = 1.1f; /* Levant's first-order differentiator gains */
    o->l1 = 1.5f;
    o->substeps = (uint16_t)c->sta_substeps;
    o->act = f.act;
    o->ref = f.ref;
    o->mom = f.mom;
}

/* x / scale to the nearest integer; the table's ranges keep it in uint32 */
static uint32_t raw_u32(double x, double scale)
{
    return (uint32_t)llround(x / scale);
}

int64_t calib_info_raw(double x)
{
    return (int64_t)llround(x / IWIP_FW_CALIB_INFO_CALIB_MLG_SCALE); /* every CalibInfo value */
}

void calib_app_cfg(const calib_t *c, app_cfg_t *o)
{
    memset(o, 0, sizeof *o);
    o->enc_timeout = (uint16_t)c->enc_timeout_periods;
    o->heartbeat_steps = (uint16_t)c->heartbeat_periods;
    o->enc_jump_max = raw_u32(c->enc_jump_max_rad, IWIP_SIM_ENCODER_THETA1_SCALE);
    o->enc_theta_max = raw_u32(c->enc_theta_max_deg * DEG, IWIP_SIM_ENCODER_THETA1_SCALE);
    o->cmd_mode = (uint8_t)(c->drive + 1);
    o->need_motor = (c->drive != CALIB_DRIVE_TORQUE || c->omega_n_rad_s > 0.0) ? 1u : 0u;
    o->engage_raw = raw_u32(c->engage_deg * DEG, 1e-8);
    o->abort_raw = raw_u32(c->abort_deg * DEG, 1e-8);
    if (c->drive == CALIB_DRIVE_CURRENT) {
        double i = c->current_max_a;
        if (c->torque_max_nm > 0.0 && c->torque_max_nm / c->kt_nm_per_a < i) {
            i = c->torque_max_nm / c->kt_nm_per_a;
        }
        o->cmd_max_raw = raw_u32(i, 1e-6);
    } else if (c->drive == CALIB_DRIVE_DUTY) {
        o->cmd_max_raw = 1000000000u; /* |duty| <= 1 */
    } else {
        o->cmd_max_raw = raw_u32(c->torque_max_nm, 1e-8);
    }
    o->cmd_absurd_raw = raw_u32(c->cmd_absurd_nm, 1e-8);
    o->wheel_speed_max = raw_u32(c->wheel_speed_max_rad_s, 0.002);
    o->mot_timeout = (uint16_t)c->mot_timeout_periods;
    o->info.cvn = calib_cvn(c);
    o->info.mlg = calib_info_raw(c->mlg_nm);
    o->info.inertia = calib_info_raw(c->inertia_kgm2);
    o->info.wheel_inertia = calib_info_raw(c->wheel_inertia_kgm2);
    o->info.amplitude = calib_info_raw(c->amplitude_deg * DEG);
}

static int bad(char *err, const char *origin, int idx, const char *what)
{
    (void)snprintf(err, INI_KEYS_ERR_LEN, "%s: [%s] %s: %s", origin, calib_keys[idx].section,
                   calib_keys[idx].key, what);
    return ini_keys_one_line(-2, err);
}

int calib_check(const calib_t *c, const char *origin, char err[INI_KEYS_ERR_LEN])
{
    if (c->law != CALIB_LAW_HOSM && c->law != CALIB_LAW_LQG && c->law != CALIB_LAW_STA) {
        return bad(err, origin, CALIB_IDX_law, "unknown law");
    }
    if (c->law != CALIB_LAW_HOSM) {
        /* the yardsticks: a float core each, bound as calib_law_bind binds them */
        if (c->arithmetic != CALIB_ARITH_FLOAT) {
            char what[80];
            (void)snprintf(what, sizeof what, "law = %s has a float core only",
                           calib_law_names[c->law]);
            return bad(err, origin, CALIB_IDX_arithmetic, what);
        }
        if (c->law == CALIB_LAW_LQG && c->k_e == 0.0 && c->k_rate == 0.0 && c->m_e_e == 0.0) {
            return bad(err, origin, CALIB_IDX_k_e,
                       "law = lqg needs the [lqg] gains (tools/iwip_tools/lqg_design.py)");
        }
        static calib_law_storage_t probe; /* host only: calib.c is linked by no target */
        law_t law;
        if (calib_law_bind(c, &law, &probe) != IWIP_OK) {
            char what[80];
            (void)snprintf(what, sizeof what, "the %s core rejects this calibration",
                           calib_law_names[c->law]);
            return bad(err, origin, CALIB_IDX_law, what);
        }
    }
    if (c->drive != CALIB_DRIVE_TORQUE) {
        static const int k_motor[] = {CALIB_IDX_kt_nm_per_a, CALIB_IDX_resistance_ohm,
                                      CALIB_IDX_vbus_v, CALIB_IDX_current_max_a};
        for (unsigned i = 0; i < sizeof k_motor / sizeof k_motor[0]; i++) {
            double v;
            memcpy(&v, (const char *)c + calib_keys[k_motor[i]].off, sizeof v);
            if (!(v > 0.0)) {
                return bad(err, origin, k_motor[i], "required (> 0) with drive = current or duty");
            }
        }
    }
    if (c->engage_deg > 0.0 && c->abort_deg > 0.0 && c->engage_deg > c->abort_deg) {
        return bad(err, origin, CALIB_IDX_engage_deg, "larger than abort_deg");
    }
    if (c->omega_n_rad_s > 0.0 && !(c->lean_max_deg > 0.0)) {
        return bad(err, origin, CALIB_IDX_lean_max_deg, "must be > 0 with the momentum loop on");
    }
    ctrl_f32_cfg_t f;
    calib_ctrl_f32_cfg(c, &f);
    ctrl_f32_t probe;
    if (ctrl_f32_init(&probe, &f) != IWIP_OK) {
        return bad(err, origin, CALIB_IDX_law, "the float core rejects this calibration");
    }
    if (c->arithmetic == CALIB_ARITH_FIXED) {
        ctrl_q31_cfg_t q;
        ctrl_q31_t qprobe;
        if (ctrl_q31_cfg_from_f32(&q, &f) != IWIP_OK || ctrl_q31_init(&qprobe, &q) != IWIP_OK) {
            return bad(err, origin, CALIB_IDX_arithmetic,
                       "fixed: a value does not fit the fixed-point core's Q formats (alpha, L, "
                       "c2_max_nm, the model and the reference are converted; the README's "
                       "\"Fixed point\" table gives the ranges)");
        }
    }
    return 0;
}

int calib_law_bind(const calib_t *c, law_t *law, calib_law_storage_t *st)
{
    ctrl_f32_cfg_t f;
    calib_ctrl_f32_cfg(c, &f);
    if (c->law == CALIB_LAW_STA) {
        sta_f32_cfg_t sc;
        calib_sta_f32_cfg(c, &sc);
        return (c->arithmetic == CALIB_ARITH_FLOAT) ? law_sta_f32_init(law, &st->sta, &sc)
                                                    : IWIP_EINVAL;
    }
    if (c->law == CALIB_LAW_LQG) {
        lqg_f32_cfg_t l;
        calib_lqg_f32_cfg(c, &l);
        return (c->arithmetic == CALIB_ARITH_FLOAT) ? law_lqg_f32_init(law, &st->lqg, &l)
                                                    : IWIP_EINVAL;
    }
    if (c->law != CALIB_LAW_HOSM) {
        return IWIP_EINVAL;
    }
    if (c->arithmetic == CALIB_ARITH_FIXED) {
        ctrl_q31_cfg_t q;
        const int rc = ctrl_q31_cfg_from_f32(&q, &f);
        return (rc == IWIP_OK) ? law_q31_init(law, &st->q31, &q) : rc;
    }
    return law_f32_init(law, &st->f32, &f);
}

uint32_t calib_cvn(const calib_t *c)
{
    /* calib_app_cfg calls this: keep it independent of app_cfg_t */
    uint32_t crc = 0xFFFFFFFFu;
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        const void *p = (const char *)c + calib_keys[i].off;
        uint64_t v = 0u;
        switch (calib_keys[i].type) {
        case IK_REAL: memcpy(&v, p, sizeof v); break;
        case IK_UINT: v = *(const unsigned *)p; break;
        case IK_BOOL: v = *(const bool *)p ? 1u : 0u; break;
        case IK_ENUM: v = (uint64_t)(int64_t)*(const int *)p; break;
        default: break;
        }
        crc = crc32_update_u32(crc, (uint32_t)(v & 0xFFFFFFFFu));
        crc = crc32_update_u32(crc, (uint32_t)(v >> 32));
    }
    return crc ^ 0xFFFFFFFFu;
}
