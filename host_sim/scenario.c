/* scenario.c - scenario files: the key table, the overrides, the checks of
 * the merged result, the plant's truth. */
#include "scenario.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../firmware/config/json_out.h"
#include "rng.h"

#define DEG (M_PI / 180.0)

#define SET_NAME(id) #id,
const char *const scenario_set_names[] = {PLANT_SETS(SET_NAME) NULL};
#undef SET_NAME
const char *const scenario_kind_names[] = {"none", "constant", "step", "sine", NULL};
const char *const scenario_act_names[] = {"ideal", "current", "voltage", NULL};
const char *const scenario_angle_names[] = {"continuous", "encoder", NULL};

const ini_key_t scenario_keys[SCENARIO_NKEYS] = {
#define SCENARIO_KEY(...) IK_ENTRY(scenario_keys_t, __VA_ARGS__)
    SCENARIO_FIELDS(SCENARIO_KEY)
#undef SCENARIO_KEY
};

static void keys_defaults(scenario_keys_t *s)
{
    memset(s, 0, sizeof *s);
#define SCENARIO_DEF(...) IK_DEFAULT(s, __VA_ARGS__)
    SCENARIO_FIELDS(SCENARIO_DEF)
#undef SCENARIO_DEF
}

static void bind(ini_keys_t *t, scenario_t *s)
{
    t->keys = scenario_keys;
    t->nkeys = SCENARIO_NKEYS;
    t->target = &s->k;
    t->line = s->line;
    t->only_known_sections = false;
}

static int given(const scenario_t *s, int idx)
{
    return s->line[idx] != 0;
}

/* Keys of [perturbation] that each kind accepts (kind itself always). */
static bool pert_key_applies(int kind, const char *key)
{
    static const char *const k_const[] = {"value_nm", "start_s", NULL};
    static const char *const k_sine[] = {"amplitude_nm", "freq_hz", "phase_deg", "offset_nm",
                                         "start_s", NULL};
    const char *const *ok = (kind == PERT_SINE) ? k_sine
                            : (kind == PERT_CONSTANT || kind == PERT_STEP) ? k_const
                                                                          : NULL;
    if (strcmp(key, "kind") == 0) {
        return true;
    }
    for (; ok != NULL && *ok != NULL; ok++) {
        if (strcmp(*ok, key) == 0) {
            return true;
        }
    }
    return false;
}

/* Keys of [motor] that each actuator accepts: the ideal torque source has no
 * motor; duty_bits is the PWM drive's. */
static bool motor_key_applies(int kind, const char *key)
{
    if (kind == ACT_IDEAL) {
        return false;
    }
    return strcmp(key, "duty_bits") != 0 || kind == ACT_VOLTAGE;
}

/* Sections that moved into the calibration: a hint instead of "unknown". */
static const char *moved_hint(const char *section)
{
    if (strcmp(section, "controller") == 0 || strcmp(section, "reference") == 0) {
        return "is the firmware's calibration now (firmware/config/NAME.ini): name one with "
               "[firmware] calibration = NAME, override with --set calib.KEY=VALUE";
    }
    return NULL;
}

/* The file (text == NULL) or the text named path. */
static int load_file(scenario_t *s, const char *path, const char *text,
                     char err[SCENARIO_ERR_LEN])
{
    ini_keys_t t;
    bind(&t, s);
    const int rc = (text != NULL) ? ini_keys_load_text(&t, text, path, err)
                                  : ini_keys_load(&t, path, err);
    if (rc == -2) {
        /* "... unknown section [controller]": say where it went */
        const char *p = strstr(err, ": unknown section [");
        if (p != NULL) {
            char sec[64];
            if (sscanf(p, ": unknown section [%63[^]]", sec) == 1 && moved_hint(sec) != NULL) {
                const size_t n = strlen(err);
                (void)snprintf(err + n, SCENARIO_ERR_LEN - n, ": [%s] %s", sec, moved_hint(sec));
            }
        }
    }
    return rc;
}

/* One "section.key=value" for the scenario itself (not calib.). */
static int apply_set(scenario_t *s, const char *a, char err[SCENARIO_ERR_LEN])
{
    char section[64], key[64];
    const char *dot = strchr(a, '.');
    const char *eq = strchr(a, '=');
    if (dot == NULL || eq == NULL || dot > eq || dot == a || eq == dot + 1) {
        return ini_keys_errorf(err, "--set %.100s: expected section.key=value", a);
    }
    const size_t slen = (size_t)(dot - a), klen = (size_t)(eq - dot - 1);
    if (slen >= sizeof section || klen >= sizeof key) {
        return ini_keys_errorf(err, "--set %.100s...: no such section.key", a);
    }
    memcpy(section, a, slen);
    section[slen] = '\0';
    memcpy(key, dot + 1, klen);
    key[klen] = '\0';
    const char *value = eq + 1;
    if (moved_hint(section) != NULL) {
        return ini_keys_errorf(err, "--set %.100s: [%s] %s", a, section, moved_hint(section));
    }
    ini_keys_t t;
    bind(&t, s);
    const int idx = ini_keys_find(&t, section, key);
    if (idx < 0) {
        return ini_keys_errorf(err, "--set: [%.60s] %.60s: unknown key", section, key);
    }
    if (ini_keys_set(&t, idx, value, "--set", err) != 0) {
        return -2;
    }
    /* the override replaces whichever form of the noise the file used */
    if (idx == SCENARIO_IDX_std_rel) {
        s->line[SCENARIO_IDX_std_rad] = 0;
    } else if (idx == SCENARIO_IDX_std_rad) {
        s->line[SCENARIO_IDX_std_rel] = 0;
    }
    return 0;
}

/* Each of `sets` that is the scenario's own (not calib.), in order. */
static int apply_sets(scenario_t *s, const char *const *sets, int nsets,
                      char err[SCENARIO_ERR_LEN])
{
    for (int i = 0; i < nsets; i++) {
        if (!calib_ini_is_override(sets[i]) && apply_set(s, sets[i], err) != 0) {
            return -2;
        }
    }
    return 0;
}

/* A scenario's location for messages: "FILE:LINE" where the key was set in the
 * file, "--set" where an override set it, "FILE" where it was not given. */
static void where(const scenario_t *s, int idx, char *out, size_t len)
{
    const int line = s->line[idx];
    if (line > 0) {
        (void)snprintf(out, len, "%s:%d", s->path, line);
    } else if (line == INI_KEYS_SET_BY_OVERRIDE) {
        (void)snprintf(out, len, "--set");
    } else {
        (void)snprintf(out, len, "%s", s->path);
    }
}

static int open_calibration(scenario_t *s, const char *calib, const char *calib_dir,
                            const char *const *sets, int nsets, char err[SCENARIO_ERR_LEN])
{
    char base[4096], at[4200], e2[SCENARIO_ERR_LEN];
    if (calib == NULL && !given(s, SCENARIO_IDX_calibration)) {
        return ini_keys_errorf(err, "%s: [firmware] calibration: required key is missing (or "
                               "give --calib NAME)", s->path);
    }
    /* a path in the scenario is relative to the scenario file; --calib's to the
     * working directory */
    ini_keys_dir_of(s->path, base, sizeof base);
    const int rc = calib_ini_open(&s->calib, calib != NULL ? calib : s->k.calibration, calib_dir,
                                  calib != NULL ? NULL : base, sets, nsets, "--set", e2);
    if (rc == -1) {
        where(s, SCENARIO_IDX_calibration, at, sizeof at);
        (void)ini_keys_errorf(err, "%s: %s%s", calib != NULL ? "--calib" : at,
                              calib != NULL ? "" : "[firmware] calibration: ", e2);
        return -1;
    }
    if (rc != 0) {
        (void)snprintf(err, SCENARIO_ERR_LEN, "%s", e2);
    }
    return rc;
}

/* Every check of the merged scenario + calibration, once; then the SI values. */
static int finish(scenario_t *s, char err[SCENARIO_ERR_LEN])
{
    const scenario_keys_t *k = &s->k;
    ini_keys_t t;
    bind(&t, s);
    if (ini_keys_require(&t, s->path, err) != 0) {
        return -2;
    }
    /* a kind-specific key that does not apply is an error, unless --set changed
     * the kind: then the file's keys of the other kind are left unused */
    const bool kind_set = s->line[SCENARIO_IDX_kind] == INI_KEYS_SET_BY_OVERRIDE;
    const bool act_set = s->line[SCENARIO_IDX_actuator] == INI_KEYS_SET_BY_OVERRIDE;
    const bool angle_set = s->line[SCENARIO_IDX_angle] == INI_KEYS_SET_BY_OVERRIDE;
    for (int i = 0; i < SCENARIO_NKEYS; i++) {
        if (given(s, i) && !kind_set && strcmp(scenario_keys[i].section, "perturbation") == 0 &&
            !pert_key_applies(k->kind, scenario_keys[i].key)) {
            char at[4200], at_kind[4200];
            where(s, i, at, sizeof at);
            where(s, SCENARIO_IDX_kind, at_kind, sizeof at_kind);
            return ini_keys_errorf(err, "%s: [perturbation] %s: does not apply to kind = %s "
                                   "(set at %s)", at, scenario_keys[i].key,
                                   scenario_kind_names[k->kind], at_kind);
        }
    }
    for (int i = 0; i < SCENARIO_NKEYS; i++) {
        if (given(s, i) && !act_set && strcmp(scenario_keys[i].section, "motor") == 0 &&
            !motor_key_applies(k->actuator, scenario_keys[i].key)) {
            char at[4200], at_kind[4200];
            where(s, i, at, sizeof at);
            where(s, SCENARIO_IDX_actuator, at_kind, sizeof at_kind);
            return ini_keys_errorf(err, "%s: [motor] %s: does not apply to actuator = %s "
                                   "(set at %s)", at, scenario_keys[i].key,
                                   scenario_act_names[k->actuator], at_kind);
        }
    }
    if (given(s, SCENARIO_IDX_angle_cpr) && !angle_set && k->angle != SENSOR_ENCODER) {
        char at[4200];
        where(s, SCENARIO_IDX_angle_cpr, at, sizeof at);
        return ini_keys_errorf(err, "%s: [sensors] angle_cpr: applies to angle = encoder only", at);
    }
    if (given(s, SCENARIO_IDX_std_rel) && given(s, SCENARIO_IDX_std_rad)) {
        char at[4200];
        where(s, SCENARIO_IDX_std_rad, at, sizeof at);
        return ini_keys_errorf(err, "%s: [noise] std_rad: give either std_rad or std_rel, not "
                               "both", at);
    }
    if (calib_ini_check(&s->calib, err) != 0) {
        return -2;
    }
    const calib_t *c = &s->calib.c;
    s->duration = k->duration_s;
    s->te = given(s, SCENARIO_IDX_te_s) ? k->te_s : c->te_s;
    s->substeps = k->plant_substeps;
    s->plant = *plant_params_find(scenario_set_names[k->params]);
    if (given(s, SCENARIO_IDX_inertia_kgm2) || given(s, SCENARIO_IDX_wheel_inertia_kgm2) ||
        given(s, SCENARIO_IDX_mlg_nm) || k->mlg_scale != 1.0) {
        s->plant.name = "custom";
        s->plant.source = "scenario overrides of a named set";
    }
    if (given(s, SCENARIO_IDX_inertia_kgm2)) {
        s->plant.inertia = k->inertia_kgm2;
    }
    if (given(s, SCENARIO_IDX_wheel_inertia_kgm2)) {
        s->plant.wheel_inertia = k->wheel_inertia_kgm2;
    }
    if (given(s, SCENARIO_IDX_mlg_nm)) {
        s->plant.mlg = k->mlg_nm;
    }
    s->plant.mlg *= k->mlg_scale;
    motor_params_t *m = &s->plant.motor;
    bool motor_custom = false;
#define MOTOR_KEY(key, member)                                                                     \
    if (given(s, SCENARIO_IDX_##key)) {                                                            \
        m->member = k->key;                                                                         \
        motor_custom = true;                                                                        \
    }
    MOTOR_KEY(kt_nm_per_a, kt)
    MOTOR_KEY(resistance_ohm, r)
    MOTOR_KEY(inductance_h, l)
    MOTOR_KEY(vbus_v, vbus)
    MOTOR_KEY(current_max_a, i_max)
    MOTOR_KEY(duty_bits, duty_bits)
    MOTOR_KEY(friction_coulomb_nm, tc)
    MOTOR_KEY(friction_viscous_nms, b)
    MOTOR_KEY(friction_drag_nms2, cd)
#undef MOTOR_KEY
    if (motor_custom) {
        s->plant.motor_source = "the set's motor with scenario overrides";
    }
    s->actuator = (enum act_kind)k->actuator;
    s->angle_cpr = (k->angle == SENSOR_ENCODER) ? k->angle_cpr : 0u;
    s->wheel_cpr = k->wheel_cpr;
    s->th1_0 = k->theta1_0_deg * DEG;
    s->th1d_0 = k->theta1_dot_0_rad_s;
    s->th2d_0 = k->wheel_speed_0_rad_s;
    s->pert.kind = (enum pert_kind)k->kind;
    s->pert.value = k->value_nm;
    s->pert.start = k->start_s;
    s->pert.amplitude = k->amplitude_nm;
    s->pert.freq = k->freq_hz;
    s->pert.phase = k->phase_deg * DEG;
    s->pert.offset = k->offset_nm;
    s->ref_amplitude = c->amplitude_deg * DEG;
    s->noise_std = given(s, SCENARIO_IDX_std_rel) ? k->std_rel * s->ref_amplitude
                   : given(s, SCENARIO_IDX_std_rad) ? k->std_rad
                                                    : 0.0;
    s->seed = k->seed;
    if (s->te > s->duration) {
        char at[4200];
        where(s, SCENARIO_IDX_duration_s, at, sizeof at);
        return ini_keys_errorf(err, "%s: [run] duration_s: %g s is shorter than one period "
                               "(te_s %g s%s)", at, s->duration, s->te,
                               given(s, SCENARIO_IDX_te_s) ? "" : ", the calibration's");
    }
    if (c->t0_s >= s->duration) {
        char at[4200];
        where(s, SCENARIO_IDX_duration_s, at, sizeof at);
        return ini_keys_errorf(err, "%s: [run] duration_s: %g s leaves no time to control "
                               "after the calibration's t0_s = %g s (%s)", at, s->duration,
                               c->t0_s, s->calib.path);
    }
    return 0;
}

int scenario_check_size(const scenario_t *s, int trace, int allow_long,
                        char err[SCENARIO_ERR_LEN])
{
    const calib_t *c = &s->calib.c;
    const double periods = ceil(s->duration / s->te);
    const unsigned diff = (c->law == CALIB_LAW_HOSM) ? c->diff_substeps
                          : (c->law == CALIB_LAW_STA) ? c->sta_substeps
                                                      : 1u;
    if (allow_long) {
        return 0;
    }
    const double work = periods * (double)(s->substeps + diff);
    if (work > SCENARIO_WORK_MAX) {
        (void)ini_keys_errorf(err,
                       "%s: run too large: %.0f periods x (%u plant + %u differentiator "
                       "sub-steps) = %.3g evaluations, above %.3g (about a minute); --allow-long "
                       "runs it anyway", s->path, periods, s->substeps, diff, work,
                       SCENARIO_WORK_MAX);
        return -1;
    }
    if (trace && periods > SCENARIO_TRACE_ROWS_MAX) {
        (void)ini_keys_errorf(err,
                       "%s: trace too large: %.0f rows (about %.0f MB), above %.3g; --allow-long "
                       "writes it anyway", s->path, periods, periods * 260e-6,
                       SCENARIO_TRACE_ROWS_MAX);
        return -1;
    }
    return 0;
}

int scenario_open(scenario_t *s, const char *arg, const char *dir, const char *calib,
                  const char *calib_dir, const char *const *sets, int nsets,
                  char err[SCENARIO_ERR_LEN])
{
    memset(s, 0, sizeof *s);
    keys_defaults(&s->k);
    err[0] = '\0';
    if (ini_keys_resolve(arg, dir, NULL, "scenario", s->path, sizeof s->path, err) != 0) {
        return -1;
    }
    int rc = load_file(s, s->path, NULL, err);
    if (rc != 0) {
        return rc;
    }
    if (apply_sets(s, sets, nsets, err) != 0) {
        return -2;
    }
    rc = open_calibration(s, calib, calib_dir, sets, nsets, err);
    if (rc != 0) {
        return rc;
    }
    return finish(s, err);
}

int scenario_open_text(scenario_t *s, const char *text, const char *name,
                       const scenario_text_t *calibs, const char *const *sets, int nsets,
                       char err[SCENARIO_ERR_LEN])
{
    memset(s, 0, sizeof *s);
    keys_defaults(&s->k);
    err[0] = '\0';
    (void)snprintf(s->path, sizeof s->path, "%s", name);
    int rc = load_file(s, s->path, text, err);
    if (rc != 0) {
        return rc;
    }
    if (apply_sets(s, sets, nsets, err) != 0) {
        return -2;
    }
    if (!given(s, SCENARIO_IDX_calibration)) {
        return ini_keys_errorf(err, "%s: [firmware] calibration: required key is missing", name);
    }
    const scenario_text_t *c = calibs;
    while (c->name != NULL && strcmp(c->name, s->k.calibration) != 0) {
        c++;
    }
    if (c->name == NULL) {
        (void)ini_keys_errorf(err, "%s: [firmware] calibration: %.80s: no such calibration "
                              "(one of the built-in names)", name, s->k.calibration);
        return -2;
    }
    rc = calib_ini_load_text(&s->calib, c->text, c->name, err);
    for (int i = 0; rc == 0 && i < nsets; i++) {
        if (calib_ini_is_override(sets[i])) {
            rc = calib_ini_set(&s->calib, sets[i], "--set", err);
        }
    }
    return rc != 0 ? -2 : finish(s, err);
}

void scenario_plant_truth(const scenario_t *s, plant_truth_t *t)
{
    rng_t r;
    /* a stream of its own (splitmix64 decorrelates nearby seeds) */
    rng_seed(&r, s->seed ^ 0x7E57AB1E5EEDF00Dull);
    const double d_mlg = 2.0 * rng_uniform(&r) - 1.0;
    const double d_in = 2.0 * rng_uniform(&r) - 1.0;
    const double d_wh = 2.0 * rng_uniform(&r) - 1.0;
    const double d_bias = 2.0 * rng_uniform(&r) - 1.0;
    const double d_kt = 2.0 * rng_uniform(&r) - 1.0; /* drawn after the others: */
    const double d_r = 2.0 * rng_uniform(&r) - 1.0;  /* their values stay per seed */
    t->p = s->plant;
    t->p.motor.kt *= 1.0 + s->k.kt_tol_rel * d_kt;
    t->p.motor.r *= 1.0 + s->k.resistance_tol_rel * d_r;
    t->p.mlg *= 1.0 + s->k.mlg_tol_rel * d_mlg;
    t->p.inertia *= 1.0 + s->k.inertia_tol_rel * d_in;
    t->p.wheel_inertia *= 1.0 + s->k.wheel_inertia_tol_rel * d_wh;
    t->theta1_bias = (s->k.theta1_bias_deg + s->k.theta1_bias_tol_deg * d_bias) * DEG;
    if (s->k.mlg_tol_rel > 0.0 || s->k.inertia_tol_rel > 0.0 ||
        s->k.wheel_inertia_tol_rel > 0.0 || s->k.kt_tol_rel > 0.0 ||
        s->k.resistance_tol_rel > 0.0) {
        t->p.name = "drawn";
        t->p.source = "the nominal set with the scenario's tolerances drawn from the seed";
    }
}

/* What the writer decides from: the keys to write (their [firmware]
 * calibration possibly replaced) and where each was given. */
typedef struct {
    scenario_keys_t k;
    const int *line;
} write_ctx_t;

static bool write_applies(int idx, void *ctx)
{
    const write_ctx_t *w = ctx;
    const scenario_keys_t *k = &w->k;
    const bool given_idx = w->line[idx] != 0;
    if (strcmp(scenario_keys[idx].section, "perturbation") == 0) {
        return pert_key_applies(k->kind, scenario_keys[idx].key);
    }
    if (idx == SCENARIO_IDX_std_rel) {
        return given_idx;
    }
    if (idx == SCENARIO_IDX_std_rad) {
        return w->line[SCENARIO_IDX_std_rel] == 0;
    }
    if (strcmp(scenario_keys[idx].section, "motor") == 0) {
        /* the set's values stand unless overridden; tolerances where they apply */
        const bool tol = idx == SCENARIO_IDX_kt_tol_rel || idx == SCENARIO_IDX_resistance_tol_rel;
        return motor_key_applies(k->actuator, scenario_keys[idx].key) &&
               (given_idx || (tol && k->actuator != ACT_IDEAL));
    }
    if (idx == SCENARIO_IDX_angle_cpr) {
        return k->angle == SENSOR_ENCODER;
    }
    if (idx == SCENARIO_IDX_calibration) {
        return k->calibration[0] != '\0';
    }
    /* an override of the set is written only if given: 0 is not a value */
    if (idx == SCENARIO_IDX_inertia_kgm2 || idx == SCENARIO_IDX_wheel_inertia_kgm2 ||
        idx == SCENARIO_IDX_mlg_nm || idx == SCENARIO_IDX_te_s) {
        return given_idx;
    }
    return true;
}

/* A table over keys alone, for the writer and the doc (which read no line). */
static void bind_keys(ini_keys_t *t, scenario_keys_t *k)
{
    t->keys = scenario_keys;
    t->nkeys = SCENARIO_NKEYS;
    t->target = k;
    t->line = NULL;
    t->only_known_sections = false;
}

int scenario_write(FILE *f, const scenario_t *s, const char *calibration)
{
    write_ctx_t w;
    w.k = s->k;
    w.line = s->line;
    if (calibration != NULL) {
        (void)snprintf(w.k.calibration, sizeof w.k.calibration, "%s", calibration);
    }
    ini_keys_t t;
    bind_keys(&t, &w.k);
    return ini_keys_write(f, &t, write_applies, &w);
}

void scenario_doc(FILE *f)
{
    scenario_keys_t k;
    keys_defaults(&k);
    ini_keys_t t;
    bind_keys(&t, &k);
    ini_keys_doc(f, &t);
}

static double ratio(double a, double b)
{
    return (b != 0.0) ? a / b : (double)NAN;
}

void scenario_record_json(FILE *f, const scenario_t *s, const plant_truth_t *t, const char *in)
{
    const calib_t *c = &s->calib.c;
    char in2[32], cvn[16];
    (void)snprintf(in2, sizeof in2, "%s  ", in);
    (void)snprintf(cvn, sizeof cvn, "0x%08x", (unsigned)calib_cvn(c));
    json_kv_str(f, in, "scenario", s->path, 0);
    fprintf(f, "%s\"seed\": %llu,\n", in, (unsigned long long)s->seed);
    fprintf(f, "%s\"plant\": {\n", in);
    json_kv_str(f, in2, "params", t->p.name, 0);
    json_kv_num(f, in2, "mlg_nm", t->p.mlg, 0);
    json_kv_num(f, in2, "inertia_kgm2", t->p.inertia, 0);
    json_kv_num(f, in2, "wheel_inertia_kgm2", t->p.wheel_inertia, 0);
    json_kv_num(f, in2, "theta1_bias_deg", t->theta1_bias / DEG, 0);
    json_kv_str(f, in2, "actuator", scenario_act_names[s->actuator], 0);
    if (s->actuator != ACT_IDEAL) {
        const motor_params_t *m = &t->p.motor;
        json_kv_num(f, in2, "kt_nm_per_a", m->kt, 0);
        json_kv_num(f, in2, "resistance_ohm", m->r, 0);
        json_kv_num(f, in2, "inductance_h", m->l, 0);
        json_kv_num(f, in2, "vbus_v", m->vbus, 0);
        json_kv_num(f, in2, "current_max_a", m->i_max, 0);
        if (s->actuator == ACT_VOLTAGE) {
            fprintf(f, "%s\"duty_bits\": %u,\n", in2, m->duty_bits);
        }
        json_kv_num(f, in2, "friction_coulomb_nm", m->tc, 0);
        json_kv_num(f, in2, "friction_viscous_nms", m->b, 0);
        json_kv_num(f, in2, "friction_drag_nms2", m->cd, 0);
    }
    fprintf(f, "%s\"angle_cpr\": %u,\n%s\"wheel_cpr\": %u,\n", in2, s->angle_cpr, in2,
            s->wheel_cpr);
    json_kv_num(f, in2, "mlg_over_inertia_vs_calibration",
                ratio(t->p.mlg / t->p.inertia, c->mlg_nm / c->inertia_kgm2), 1);
    fprintf(f, "%s},\n%s\"calibration\": {\n", in, in);
    json_kv_str(f, in2, "path", s->calib.path, 0);
    json_kv_str(f, in2, "cvn", cvn, 0);
    calib_ini_json(f, &s->calib, in2);
    fprintf(f, "%s},\n", in);
}

/* A path on one comment line: control characters (a newline would end the
 * comment and break the CSV) and blanks (the record's field separator) as '?'. */
static void put_path(FILE *f, const char *p)
{
    for (; *p != '\0'; p++) {
        const unsigned char ch = (unsigned char)*p;
        fputc((ch <= 0x20u || ch == 0x7Fu) ? '?' : (int)ch, f);
    }
}

void scenario_record_comment(FILE *f, const scenario_t *s, const plant_truth_t *t)
{
    const calib_t *c = &s->calib.c;
    fputs("# scenario: ", f);
    put_path(f, s->path);
    fprintf(f, " seed=%llu\n", (unsigned long long)s->seed);
    char a[32], b[32], w[32], d[32];
    ini_keys_real_str(a, sizeof a, t->p.mlg);
    ini_keys_real_str(b, sizeof b, t->p.inertia);
    ini_keys_real_str(w, sizeof w, t->p.wheel_inertia);
    ini_keys_real_str(d, sizeof d, t->theta1_bias / DEG);
    fprintf(f, "# plant: params=%s mlg_nm=%s inertia_kgm2=%s wheel_inertia_kgm2=%s "
               "theta1_bias_deg=%s\n", t->p.name, a, b, w, d);
    fputs("# calibration: ", f);
    put_path(f, s->calib.path);
    fprintf(f, " cvn=0x%08x", (unsigned)calib_cvn(c));
    ini_keys_t k;
    calib_keys_bind(&k, (calib_t *)c, (int *)s->calib.line);
    char v[INI_KEYS_TEXT_LEN + 8];
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        ini_keys_format(&k, (int)i, v, sizeof v);
        fprintf(f, " %s=%s", calib_keys[i].key, v);
    }
    fputc('\n', f);
}
