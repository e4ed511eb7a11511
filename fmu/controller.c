/* controller.c - iwip_controller.fmu: the firmware's app and control law
 * with its calibration, as an FMI 2.0 co-simulation slave.
 *
 * Parameters: every key of the calibration (CALIB_FIELDS, calib.h) as
 * "section.key", starting from the calibration the plant FMU's default
 * scenario names (fmu_data.h), checked by calib_check at
 * fmi2ExitInitializationMode exactly as iwip-fw checks a file.
 * Inputs: what the plant's side of the bus tells the firmware each period
 * (SIM_Encoder, SIM_MotorStatus). Outputs: FW_MotorCmd and the telemetry,
 * decoded.
 *
 * Inside, it is MIL (host_sim/mil.c) with the plant node replaced by the
 * inputs: the app runs on the in-memory loopback port, and each
 * communication point t_k = t0 + k Te sends it SIM_Encoder(y_k) (unless
 * encoder_valid is false: a lost sample), SIM_MotorStatus (unless
 * motor_status_valid is false) and SYNC(k), coded by host_sim/simframes.c
 * as the plant node codes them; the app answers with its command and
 * telemetry, decoded by the same code. So with the same inputs, the
 * commands are bit for bit those of MIL.
 *
 * When the step runs: the firmware's ISR at t_k reads the inputs of t_k and
 * its command is output at t_k (direct feedthrough, as on the bus, where the
 * command answers the SYNC within the period). The step runs on the first
 * output read at t_k after an input was set at t_k, or at fmi2DoStep(t_k)
 * if none was read. A master that sets the inputs, reads the outputs and
 * steps (Gauss-Seidel; fmpy's container with the plant's connections first)
 * is MIL exactly; one that reads before it sets (Jacobi) gets the command
 * one period late, as a real bus with a one-period transport delay would. An
 * input set again after the step ran at that point is an error: the step
 * cannot be undone (canGetAndSetFMUstate is false).
 *
 * Its communication step is the control period ([law] te_s): another step
 * size is refused with fmi2Error and a message. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../firmware/app/app.h"
#include "../firmware/config/calib_ini.h"
#include "../firmware/port/loopback/can_loopback.h"
#include "../firmware/protocol/gen/iwip.h"
#include "../host_sim/simframes.h"
#include "fmu_data.h"
#include "fmu_guid.h"
#include "fmu_keys.h"
#include "fmu_model.h"

enum { IN_THETA1, IN_WHEEL, IN_CURRENT, IN_STATUS, IN_MODE, IN_ENC_VALID, IN_MOT_VALID, N_IN };
static const fmu_signal_t inputs[N_IN] = {
    {"theta1_meas", FMU_REAL, "rad", 0.0,
     "the measured pendulum angle of this period (SIM_Encoder.Theta1)"},
    {"wheel_speed_meas", FMU_REAL, "rad/s", 0.0,
     "the measured wheel speed (SIM_MotorStatus.WheelSpeed)"},
    {"motor_current", FMU_REAL, "A", 0.0, "the drive's motor current (SIM_MotorStatus)"},
    {"drive_status", FMU_INTEGER, "", 0.0,
     "the drive's MotorStatusBits (bit0 enabled, 1 watchdog, 2 current limit, 3 voltage "
     "limit, 4 drive fault, 5 command rejected)"},
    {"drive_mode", FMU_INTEGER, "", 0.0,
     "the drive's DriveMode (1 torque, 2 current, 3 duty); 0 = the calibration's own mode"},
    {"encoder_valid", FMU_BOOLEAN, "", 1.0,
     "false: no encoder sample this period (a lost frame; the app's stale-sample checks apply)"},
    {"motor_status_valid", FMU_BOOLEAN, "", 1.0,
     "false: no motor status this period (a lost frame)"},
};

enum {
    OUT_CMD_MODE, OUT_TORQUE, OUT_CURRENT, OUT_DUTY, OUT_REF, OUT_REF_DOT, OUT_Z0, OUT_Z1,
    OUT_Z2, OUT_SIGMA, OUT_SIGMA_DOT, OUT_SIGMA_DDOT, OUT_PSI, OUT_U, OUT_ZETA_HAT, OUT_LEAN,
    OUT_WHEEL_ERR, OUT_FW_STATE, OUT_FW_SAT, OUT_FW_FAULTS, N_OUT
};
static const fmu_signal_t outputs[N_OUT] = {
    {"cmd_mode", FMU_INTEGER, "", 0.0, "FW_MotorCmd.CmdMode: 0 off, 1 torque, 2 current, 3 duty"},
    {"torque_cmd", FMU_REAL, "N m", 0.0, "FW_MotorCmd.TorqueCmd when cmd_mode is 1, else 0"},
    {"current_cmd", FMU_REAL, "A", 0.0, "FW_MotorCmd.CurrentCmd when cmd_mode is 2, else 0"},
    {"duty_cmd", FMU_REAL, "", 0.0, "FW_MotorCmd.DutyCmd when cmd_mode is 3, else 0"},
    {"ref", FMU_REAL, "rad", 0.0, "the reference theta1_ref (FW_TlmRef)"},
    {"ref_dot", FMU_REAL, "rad/s", 0.0, "its rate"},
    {"z0", FMU_REAL, "rad", 0.0, "the differentiator's theta1 estimate"},
    {"z1", FMU_REAL, "rad/s", 0.0, "its theta1' estimate"},
    {"z2", FMU_REAL, "rad/s2", 0.0, "its theta1'' estimate"},
    {"sigma", FMU_REAL, "rad", 0.0, "the tracking error sigma"},
    {"sigma_dot", FMU_REAL, "rad/s", 0.0, "sigma'"},
    {"sigma_ddot", FMU_REAL, "rad/s2", 0.0, "sigma''"},
    {"psi", FMU_REAL, "", 0.0, "the quasi-continuous law's Psi"},
    {"u", FMU_REAL, "rad/s2", 0.0, "the law's control u"},
    {"zeta_hat", FMU_REAL, "rad/s2", 0.0, "the estimated perturbation C1/I"},
    {"lean", FMU_REAL, "rad", 0.0, "the momentum loop's lean"},
    {"wheel_err", FMU_REAL, "rad/s", 0.0, "the momentum loop's wheel speed error"},
    {"fw_state", FMU_INTEGER, "", 0.0, "the app's state: 0 init, 1 warm-up, 2 run, 3 fault"},
    {"fw_sat", FMU_INTEGER, "", 0.0, "TlmSat: bit0/1 the torque at its actuator bound"},
    {"fw_faults", FMU_INTEGER, "", 0.0, "the app's fault flags (firmware/app/app_faults.h)"},
};

typedef struct {
    scenario_t sc0;            /* the default scenario, for its calibration */
    calib_file_t cal;          /* the parameters */
    fmu_value_t in[N_IN];
    /* built by build() */
    calib_law_storage_t store;
    can_loopback_t bus;
    can_port_t plant_port;     /* the plant's end of the loopback bus */
    app_t app;
    uint8_t own_mode;          /* the calibration's CmdMode */
    double te;
    uint32_t k;                /* the step of the current communication point */
    uint8_t enc_alive, mot_alive;
    fw_cmd_t cmd;
    fw_tlm_t tlm;
    int inputs_set;            /* an input was set at this point */
    int stepped;               /* the firmware's step of this point ran */
} ctl_t;


static const fmu_vars_t vars = {calib_keys, CALIB_NKEYS, -1, inputs, N_IN, outputs, N_OUT};

static void var(unsigned i, fmu_var_t *v)
{
    fmu_vars_get(&vars, i, v);
}

static int init(void *p, fmu_log_t *log)
{
    ctl_t *m = p;
    char err[INI_KEYS_ERR_LEN];
    /* the default scenario's calibration, with nothing overridden */
    if (scenario_open_text(&m->sc0, fmu_scenarios[0].text, fmu_scenarios[0].name, fmu_calibs,
                           NULL, 0, err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "fmi2Instantiate: the built-in scenario: %s", err);
        return -1;
    }
    m->cal = m->sc0.calib;
    fmu_vars_start(&vars, m->in);
    return 0;
}

static void keys(void *p, ini_keys_t *t)
{
    ctl_t *m = p;
    calib_keys_bind(t, &m->cal.c, m->cal.line);
}

static int set_param(void *p, int idx, const char *text, fmu_log_t *log)
{
    ctl_t *m = p;
    char a[INI_KEYS_TEXT_LEN + 80], err[INI_KEYS_ERR_LEN];
    (void)snprintf(a, sizeof a, "%s=%s", calib_keys[idx].key, text);
    if (calib_ini_set(&m->cal, a, "fmi2Set", err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "%s", err);
        return -1;
    }
    return 0;
}

static int build(void *p, fmu_log_t *log)
{
    ctl_t *m = p;
    char err[INI_KEYS_ERR_LEN];
    if (calib_ini_check(&m->cal, err) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "the calibration is rejected: %s", err);
        return -1;
    }
    app_cfg_t acfg;
    calib_app_cfg(&m->cal.c, &acfg);
    law_t law;
    if (calib_law_bind(&m->cal.c, &law, &m->store) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "the calibration is rejected by its core");
        return -1;
    }
    can_loopback_init(&m->bus);
    m->plant_port = can_loopback_port(&m->bus.a);
    if (app_init(&m->app, &acfg, law, can_loopback_port(&m->bus.b)) != 0) {
        fmu_logf(log, FMU_LOG_ERROR, "the app rejects the calibration's configuration (EINVAL)");
        return -1;
    }
    m->own_mode = acfg.cmd_mode;
    m->te = m->cal.c.te_s;
    m->k = 0u;
    m->enc_alive = 0u;
    m->mot_alive = 0u;
    memset(&m->cmd, 0, sizeof m->cmd);
    memset(&m->tlm, 0, sizeof m->tlm);
    m->inputs_set = 0;
    m->stepped = 0;
    return 0;
}

/* The firmware's step of this communication point, on the inputs as set. */
static int run_step(ctl_t *m, fmu_log_t *log)
{
    const uint16_t sync = (uint16_t)(m->k & 0xFFFFu);
    can_frame_t f;
    if (m->in[IN_ENC_VALID].i) {
        (void)simframe_encoder(&f, m->in[IN_THETA1].r, sync, &m->enc_alive);
        (void)can_port_send(&m->plant_port, &f);
    }
    if (m->in[IN_MOT_VALID].i) {
        const int mode = m->in[IN_MODE].i != 0 ? m->in[IN_MODE].i : m->own_mode;
        simframe_motor_status(&f, m->in[IN_WHEEL].r, m->in[IN_CURRENT].r,
                              (uint8_t)m->in[IN_STATUS].i, (uint8_t)mode, &m->mot_alive);
        (void)can_port_send(&m->plant_port, &f);
    }
    simframe_sync(&f, sync);
    (void)can_port_send(&m->plant_port, &f);
    while (can_port_recv(&m->app.port, &f) == 0) {
        if (app_rx(&m->app, &f) == APP_RX_SYNC) {
            app_step(&m->app);
        }
    }
    int answered = 0;
    while (can_port_recv(&m->plant_port, &f) == 0) {
        if (f.id == IWIP_FW_MOTOR_CMD_FRAME_ID) {
            fw_cmd_t c;
            if (simframe_cmd(&c, &f) == 0 && c.sync == (sync & 0x0FFFu)) {
                m->cmd = c;
                answered = 1;
            }
        } else {
            (void)simframe_tlm(&m->tlm, &f);
        }
    }
    if (!answered) {
        fmu_logf(log, FMU_LOG_ERROR, "step %u: the firmware did not answer SYNC (internal error)",
                 (unsigned)m->k);
        return -1;
    }
    m->stepped = 1;
    return 0;
}

static int set_input(void *p, int idx, const fmu_value_t *v, fmu_log_t *log)
{
    ctl_t *m = p;
    if (m->stepped) {
        fmu_logf(log, FMU_LOG_ERROR, "%s set after the firmware's step %u ran (an output was "
                 "read at this communication point): set every input before reading an output",
                 inputs[idx].name, (unsigned)m->k);
        return -1;
    }
    if (inputs[idx].type == FMU_REAL && !isfinite(v->r)) {
        fmu_logf(log, FMU_LOG_ERROR, "%s = %g: an input must be a finite number (a lost "
                 "sample is encoder_valid or motor_status_valid = false)", inputs[idx].name, v->r);
        return -1;
    }
    if ((idx == IN_STATUS && (v->i < 0 || v->i > 255)) ||
        (idx == IN_MODE && (v->i < 0 || v->i > 3))) {
        fmu_logf(log, FMU_LOG_ERROR, "%s = %d: out of range (%s)", inputs[idx].name, v->i,
                 idx == IN_STATUS ? "0..255, the status bits" : "0..3");
        return -1;
    }
    m->in[idx] = *v;
    m->inputs_set = 1;
    return 0;
}

static void get_input(void *p, int idx, fmu_value_t *v)
{
    const ctl_t *m = p;
    *v = m->in[idx];
}

static int get_output(void *p, int idx, fmu_value_t *v, fmu_log_t *log)
{
    ctl_t *m = p;
    if (m->inputs_set && !m->stepped && run_step(m, log) != 0) {
        return -1;
    }
    memset(v, 0, sizeof *v);
    const fw_tlm_t *t = &m->tlm;
    switch (idx) {
    case OUT_CMD_MODE: v->i = m->cmd.mode; break;
    case OUT_TORQUE: v->r = m->cmd.torque; break;
    case OUT_CURRENT: v->r = m->cmd.current; break;
    case OUT_DUTY: v->r = m->cmd.duty; break;
    case OUT_REF: v->r = t->ref; break;
    case OUT_REF_DOT: v->r = t->ref_dot; break;
    case OUT_Z0: v->r = t->z[0]; break;
    case OUT_Z1: v->r = t->z[1]; break;
    case OUT_Z2: v->r = t->z[2]; break;
    case OUT_SIGMA: v->r = t->sigma[0]; break;
    case OUT_SIGMA_DOT: v->r = t->sigma[1]; break;
    case OUT_SIGMA_DDOT: v->r = t->sigma[2]; break;
    case OUT_PSI: v->r = t->psi; break;
    case OUT_U: v->r = t->u; break;
    case OUT_ZETA_HAT: v->r = t->zeta_hat; break;
    case OUT_LEAN: v->r = t->lean; break;
    case OUT_WHEEL_ERR: v->r = t->wheel_err; break;
    case OUT_FW_STATE: v->i = t->state; break;
    case OUT_FW_SAT: v->i = t->sat; break;
    default: v->i = m->app.faults; break;
    }
    return 0;
}

static int step(void *p, double t, double h, fmu_log_t *log)
{
    ctl_t *m = p;
    if (fabs(h - m->te) > 1e-9 * m->te) {
        fmu_logf(log, FMU_LOG_ERROR, "fmi2DoStep: communication step %.17g s at t = %g s: this "
                 "controller runs at its control period %g s only ([law] te_s): step it with that",
                 h, t, m->te);
        return -1;
    }
    if (!m->stepped && run_step(m, log) != 0) {
        return -1;
    }
    m->k++;
    m->stepped = 0;
    m->inputs_set = 0;
    return 0;
}

static void experiment(void *p, double *stop, double *stepsize)
{
    const ctl_t *m = p;
    /* 1000 periods: fmpy's simulate_fmu keeps the DefaultExperiment's step up
     * to 1000 steps and doubles it beyond, which this FMU would refuse */
    *stepsize = m->cal.c.te_s;
    *stop = 1000.0 * m->cal.c.te_s;
}

const fmu_model_t fmu_model = {
    "iwip_controller", FMU_GUID_CONTROLLER,
    "The IWIP firmware (app and control law, calibration as parameters), stepped at its control "
    "period",
    sizeof(ctl_t), (unsigned)CALIB_NKEYS + N_IN + N_OUT, var, init, keys, set_param, build,
    set_input, get_input, get_output, step, experiment, NULL, 1};
