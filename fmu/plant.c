/* plant.c - iwip_plant.fmu: the simulator's plant (pendulum, wheel, motor,
 * drive, sensors: host_sim/simnode.c) as an FMI 2.0 co-simulation slave.
 *
 * Parameters: the keys of a scenario (SCENARIO_FIELDS, scenario.h) as
 * "section.key", but for [run] duration_s (the master's stop time says how
 * long); they start from the built-in scenario (fmu_data.h) and a set is an
 * override of that key (as `mil --set`), checked when the plant is built:
 * in initialization mode, before its outputs are first read, and at
 * fmi2ExitInitializationMode. firmware.calibration names one of the
 * built-in calibrations: the plant reads its period and reference amplitude
 * from it as a scenario does (te_s not given, noise std_rel).
 * Inputs: the drive's command (FW_MotorCmd's signals: the drive applies
 * the command of its own mode, held until the next step, and rejects the
 * others: status bit 5), an external perturbation torque added to the
 * scenario's C1 profile, and the firmware's reference and control u, which
 * only feed the run's summary (RMS tracking error, as build/mil computes it).
 * Outputs at t: the true state, the sensors' readings sampled at t (one
 * noise draw per communication point), the drive's status and what it
 * applied over the step just made, and the summary so far.
 *
 * Any communication step: a step of exactly the scenario's period Te from
 * t = k Te is simnode_advance itself (bit for bit MIL); any other h is
 * integrated with the scenario's RK4 sub-step length or shorter
 * (ceil(h / (Te / plant_substeps)) sub-steps), the sensors sampled at its
 * end. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../host_sim/metrics.h"
#include "../host_sim/scenario.h"
#include "../host_sim/simnode.h"
#include "fmu_data.h"
#include "fmu_guid.h"
#include "fmu_keys.h"
#include "fmu_model.h"

enum { IN_CMD_MODE, IN_TORQUE, IN_CURRENT, IN_DUTY, IN_C1_EXT, IN_REF, IN_U, N_IN };
static const fmu_signal_t inputs[N_IN] = {
    {"cmd_mode", FMU_INTEGER, "", 0.0,
     "the command's mode (FW_MotorCmd.CmdMode): 0 off, 1 torque, 2 current, 3 duty; the drive "
     "takes its own mode's only"},
    {"torque_cmd", FMU_REAL, "N m", 0.0, "the torque command (cmd_mode 1, the ideal drive)"},
    {"current_cmd", FMU_REAL, "A", 0.0, "the current command (cmd_mode 2)"},
    {"duty_cmd", FMU_REAL, "", 0.0, "the PWM duty command (cmd_mode 3)"},
    {"c1_ext", FMU_REAL, "N m", 0.0,
     "an external perturbation torque on the pendulum, added to the scenario's C1 profile "
     "(held over the step)"},
    {"ref", FMU_REAL, "rad", 0.0, "the firmware's reference: feeds the summary only"},
    {"u", FMU_REAL, "rad/s2", 0.0, "the firmware's control u: feeds the summary only"},
};

enum {
    OUT_THETA1, OUT_THETA1_DOT, OUT_THETA2, OUT_THETA2_DOT, OUT_Y, OUT_WHEEL_MEAS,
    OUT_I_MOTOR, OUT_DRIVE_BITS, OUT_DRIVE_MODE, OUT_C1, OUT_ZETA, OUT_C2, OUT_T_MOTOR,
    OUT_V_MOTOR, OUT_RMS, OUT_MAX_ERR, OUT_RMS_PCT, OUT_FELL, OUT_FALL_TIME, OUT_MAX_WHEEL,
    OUT_MAX_TORQUE, OUT_MAX_CURRENT, OUT_STEPS, N_OUT
};
static const fmu_signal_t outputs[N_OUT] = {
    {"theta1", FMU_REAL, "rad", 0.0, "the true pendulum angle"},
    {"theta1_dot", FMU_REAL, "rad/s", 0.0, "the true pendulum rate"},
    {"theta2", FMU_REAL, "rad", 0.0, "the wheel angle relative to the body"},
    {"theta2_dot", FMU_REAL, "rad/s", 0.0, "the true wheel speed relative to the body"},
    {"theta1_meas", FMU_REAL, "rad", 0.0,
     "the measured angle: truth + bias + noise, quantised by the encoder and the bus "
     "(SIM_Encoder.Theta1)"},
    {"wheel_speed_meas", FMU_REAL, "rad/s", 0.0,
     "the measured wheel speed: the motor sensor's counts over the last step"},
    {"motor_current", FMU_REAL, "A", 0.0, "the motor current at t"},
    {"drive_status", FMU_INTEGER, "", 0.0,
     "MotorStatusBits of the last step (bit0 enabled, 1 watchdog, 2 current limit, 3 voltage "
     "limit, 4 drive fault, 5 command rejected)"},
    {"drive_mode", FMU_INTEGER, "", 0.0, "the drive's mode (the cmd_mode it takes)"},
    {"c1", FMU_REAL, "N m", 0.0, "the perturbation torque applied over the last step"},
    {"zeta", FMU_REAL, "rad/s2", 0.0, "c1 / I (the true I)"},
    {"c2", FMU_REAL, "N m", 0.0, "the mean net torque on the wheel over the last step"},
    {"motor_torque", FMU_REAL, "N m", 0.0, "the motor torque Kt i at t"},
    {"motor_voltage", FMU_REAL, "V", 0.0, "the terminal voltage at t"},
    {"rms_err_rad", FMU_REAL, "rad", 0.0,
     "RMS of theta1 - ref over t >= 3 s so far (NaN before), as build/mil's summary"},
    {"max_err_rad", FMU_REAL, "rad", 0.0, "largest |theta1 - ref| over t >= 3 s so far"},
    {"rms_err_pct", FMU_REAL, "", 0.0, "rms_err_rad as a percentage of the reference amplitude"},
    {"fell", FMU_BOOLEAN, "", 0.0, "|theta1| exceeded 30 deg"},
    {"fall_time_s", FMU_REAL, "s", 0.0, "when it fell (NaN: it did not)"},
    {"max_abs_wheel_speed_rad_s", FMU_REAL, "rad/s", 0.0, "largest |wheel speed| so far"},
    {"max_abs_torque_nm", FMU_REAL, "N m", 0.0, "largest |motor torque| so far"},
    {"max_abs_current_a", FMU_REAL, "A", 0.0, "largest |motor current| so far"},
    {"steps", FMU_INTEGER, "", 0.0, "communication steps made"},
};

typedef struct {
    scenario_t base;   /* the parameters: the built-in scenario with the overrides */
    char sets[SCENARIO_NKEYS][INI_KEYS_TEXT_LEN + 80];
    unsigned seq[SCENARIO_NKEYS]; /* the order they were set in (0: not set) */
    unsigned nseq;
    fmu_value_t in[N_IN];
    /* built */
    scenario_t sc;
    simnode_t sim;
    metrics_summary_t sum;
    double t_sum;      /* the time the summary covers */
} plant_t;


static const fmu_vars_t vars = {scenario_keys, SCENARIO_NKEYS, SCENARIO_IDX_duration_s,
                                inputs,        N_IN,           outputs, N_OUT};

static void var(unsigned i, fmu_var_t *v)
{
    fmu_vars_get(&vars, i, v);
}

static int init(void *p, fmu_log_t *log)
{
    plant_t *m = p;
    char err[SCENARIO_ERR_LEN];
    if (scenario_open_text(&m->base, fmu_scenarios[0].text, fmu_scenarios[0].name, fmu_calibs,
                           NULL, 0, err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "fmi2Instantiate: the built-in scenario: %s", err);
        return -1;
    }
    fmu_vars_start(&vars, m->in);
    return 0;
}

static void keys(void *p, ini_keys_t *t)
{
    plant_t *m = p;
    t->keys = scenario_keys;
    t->nkeys = SCENARIO_NKEYS;
    t->target = &m->base.k;
    t->line = m->base.line;
    t->only_known_sections = false;
}

static int set_param(void *p, int idx, const char *text, fmu_log_t *log)
{
    plant_t *m = p;
    ini_keys_t t;
    char err[INI_KEYS_ERR_LEN];
    keys(m, &t);
    if (ini_keys_set(&t, idx, text, "fmi2Set", err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "%s", err);
        return -1;
    }
    (void)snprintf(m->sets[idx], sizeof m->sets[idx], "%s.%s=%s", scenario_keys[idx].section,
                   scenario_keys[idx].key, text);
    m->seq[idx] = ++m->nseq;
    /* one form of the noise replaces the other (as --set does) */
    const int other = idx == SCENARIO_IDX_std_rel ? SCENARIO_IDX_std_rad
                      : idx == SCENARIO_IDX_std_rad ? SCENARIO_IDX_std_rel : -1;
    if (other >= 0) {
        m->seq[other] = 0u;
        m->base.line[other] = 0;
    }
    return 0;
}

static void summarise(plant_t *m)
{
    metrics_summary(&m->sim.m, m->t_sum, &m->sum);
}

static int build(void *p, fmu_log_t *log)
{
    plant_t *m = p;
    const char *sets[SCENARIO_NKEYS];
    int n = 0;
    /* the overrides in the order they were made */
    for (unsigned s = 1; s <= m->nseq; s++) {
        for (int i = 0; i < SCENARIO_NKEYS; i++) {
            if (m->seq[i] == s) {
                sets[n++] = m->sets[i];
            }
        }
    }
    char err[SCENARIO_ERR_LEN];
    if (scenario_open_text(&m->sc, fmu_scenarios[0].text, fmu_scenarios[0].name, fmu_calibs,
                           sets, n, err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "the scenario is rejected: %s", err);
        return -1;
    }
    simnode_init(&m->sim, &m->sc, NULL);
    can_frame_t out[SIMNODE_MAX_OUT];
    (void)simnode_publish(&m->sim, out); /* the sensors at the start */
    m->t_sum = 0.0;
    summarise(m);
    return 0;
}

static int set_input(void *p, int idx, const fmu_value_t *v, fmu_log_t *log)
{
    plant_t *m = p;
    if (inputs[idx].type == FMU_REAL && !isfinite(v->r)) {
        fmu_logf(log, FMU_LOG_ERROR, "%s = %g: an input must be a finite number",
                 inputs[idx].name, v->r);
        return -1;
    }
    if (idx == IN_CMD_MODE && (v->i < 0 || v->i > 3)) {
        fmu_logf(log, FMU_LOG_ERROR, "cmd_mode = %d: not a mode (0 off, 1 torque, 2 current, "
                 "3 duty)", v->i);
        return -1;
    }
    m->in[idx] = *v;
    return 0;
}

static void get_input(void *p, int idx, fmu_value_t *v)
{
    const plant_t *m = p;
    *v = m->in[idx];
}

static int get_output(void *p, int idx, fmu_value_t *v, fmu_log_t *log)
{
    const plant_t *m = p;
    const simnode_t *s = &m->sim;
    const metrics_summary_t *q = &m->sum;
    (void)log;
    memset(v, 0, sizeof *v);
    switch (idx) {
    case OUT_THETA1: v->r = s->x.th1; break;
    case OUT_THETA1_DOT: v->r = s->x.th1d; break;
    case OUT_THETA2: v->r = s->x.th2; break;
    case OUT_THETA2_DOT: v->r = s->x.th2d; break;
    case OUT_Y: v->r = s->y; break;
    case OUT_WHEEL_MEAS: v->r = s->wheel_meas; break;
    case OUT_I_MOTOR: v->r = s->acc.end.i; break;
    case OUT_DRIVE_BITS: v->i = s->drive_bits; break;
    case OUT_DRIVE_MODE: v->i = (int)s->sc->actuator + 1; break;
    case OUT_C1: v->r = s->c1_last; break;
    case OUT_ZETA: v->r = s->c1_last / s->truth.p.inertia; break;
    case OUT_C2: v->r = s->acc.c2_mean; break;
    case OUT_T_MOTOR: v->r = s->acc.end.tm; break;
    case OUT_V_MOTOR: v->r = s->acc.end.v; break;
    case OUT_RMS: v->r = q->rms_err; break;
    case OUT_MAX_ERR: v->r = q->max_err; break;
    case OUT_RMS_PCT: v->r = q->rms_pct; break;
    case OUT_FELL: v->i = q->fell; break;
    case OUT_FALL_TIME: v->r = q->fall_time; break;
    case OUT_MAX_WHEEL: v->r = q->max_wheel; break;
    case OUT_MAX_TORQUE: v->r = q->max_torque; break;
    case OUT_MAX_CURRENT: v->r = q->max_current; break;
    default: v->i = (int)q->steps; break;
    }
    return 0;
}

static int step(void *p, double t, double h, fmu_log_t *log)
{
    plant_t *m = p;
    simnode_t *s = &m->sim;
    const double te = m->sc.te;
    (void)log;
    const int mode = m->in[IN_CMD_MODE].i;
    const double value = mode == 1 ? m->in[IN_TORQUE].r
                         : mode == 2 ? m->in[IN_CURRENT].r
                         : mode == 3 ? m->in[IN_DUTY].r : 0.0;
    (void)simnode_command(s, (unsigned)mode, value); /* a rejected one is the drive's: bit 5 */
    s->tlm.ref = m->in[IN_REF].r;
    s->tlm.u = m->in[IN_U].r;
    s->c1_bus = m->in[IN_C1_EXT].r;
    if (fabs(h - te) <= 1e-9 * te && t == (double)s->k * te) {
        simnode_advance(s); /* the scenario's own period: MIL's step */
    } else {
        const double n = ceil(h * (double)m->sc.substeps / te - 1e-9);
        simnode_advance_span(s, t, h, n < 1.0 ? 1u : n > 1e6 ? 1000000u : (unsigned)n);
    }
    can_frame_t out[SIMNODE_MAX_OUT];
    (void)simnode_publish(s, out); /* the sensors at t + h */
    m->t_sum += h;
    summarise(m);
    return 0;
}

static void experiment(void *p, double *stop, double *stepsize)
{
    const plant_t *m = p;
    *stop = m->sc.duration;
    *stepsize = m->sc.te;
}

/* [firmware] calibration names a file in a scenario; here a built-in name */
static const char *param_doc(int idx)
{
    static char doc[400];
    if (idx != SCENARIO_IDX_calibration) {
        return NULL;
    }
    int n = snprintf(doc, sizeof doc, "the firmware's calibration, one of the built-in:");
    for (const scenario_text_t *c = fmu_calibs; c->name != NULL && n > 0 && (size_t)n < sizeof doc;
         c++) {
        n += snprintf(doc + n, sizeof doc - (size_t)n, " %s", c->name);
    }
    if (n > 0 && (size_t)n < sizeof doc) {
        (void)snprintf(doc + n, sizeof doc - (size_t)n, " (firmware/config/NAME.ini); the plant "
                       "takes its period and reference amplitude from it");
    }
    return doc;
}

const fmu_model_t fmu_model = {
    "iwip_plant", FMU_GUID_PLANT,
    "The inertia wheel inverted pendulum with its motor, drive and sensors (a scenario's plant)",
    sizeof(plant_t), (unsigned)SCENARIO_NKEYS - 1u + N_IN + N_OUT, var, init, keys, set_param,
    build, set_input, get_input, get_output, step, experiment, param_doc, 0};
