/* simnode.h - the plant simulator as a CAN node: pendulum, wheel, motor drive
 * and encoder, driven by a scenario. Transport-agnostic: it produces and
 * consumes frames; mil.c connects it to the firmware app through the loopback
 * port, sim_main.c to SocketCAN. Both therefore see exactly the same
 * quantised values, and a lockstep SIL trace equals the MIL trace.
 *
 * One step k (t = k Te):
 *   simnode_publish  -> SIM_Encoder(y_k), SIM_MotorStatus, SIM_Truth, SIM_Truth2,
 *                       SIM_Truth3, SIM_Heartbeat and one SIM_PlantInfo entry
 *                       (every 20 steps: the run's true parameters, its drive's
 *                       limits and the feasibility figures in turn), then
 *                       SYNC(k) last;
 *   simnode_rx       <- FW_MotorCmd, telemetry, TOOL_Disturbance, TOOL_SimControl;
 *   simnode_step_done   true once FW_MotorCmd(k) and FW_TlmState(k) arrived
 *                       (and, with sync_inject, a TOOL_Disturbance for step k);
 *   simnode_advance  -> the plant integrates over [t_k, t_k+1) driven by the
 *                       drive (motor.h), then trace row k (the state at t_k,
 *                       what was applied over the period), metrics.
 * The drive is the scenario's [plant] actuator: it accepts the command of
 * its own mode only (FW_MotorCmd.CmdMode 1 torque = ideal, 2 current, 3
 * duty; 0 = off) and rejects the others (bit 5, counted), and it applies
 * the last valid command; after `watchdog_steps` periods without one it
 * turns the motor off (status bit 1), as real drives do.
 * Sensors: the angle is the truth plus the bias and the noise, quantised to
 * [sensors] angle_cpr when it is an encoder; the wheel speed is the count of
 * the motor's sensor over the period (wheel_cpr; 0 = exact).
 *
 * The drive checks every FW_MotorCmd's E2E protection (CRC-8 and alive
 * counter, e2e.c) and its DLC; a rejected command is counted and ignored (it
 * neither sets the torque nor feeds the watchdog). A command answering
 * neither this step nor the one before or after (CmdSync, mod 4096) is
 * refused too (stale_cmd); one answering a step already answered, with
 * its alive counter not the next one, or a different frame repeating the
 * last counter, is a second commander: drive fault.
 * TOOL_SimControl is E2E protected (data id 0x201): a bad CRC or a repeated
 * alive counter is refused (ctl_refused), any new counter accepted.
 *
 * SIM_MotorStatus (the wheel speed, the current at t_k, DriveMode) and its
 * MotorStatusBits, published in step k, describe the period [t_(k-1), t_k)
 * just integrated:
 *   bit0 SIM_BIT_ENABLED       the motor on: a valid command of the drive's
 *                              mode, and no watchdog (0: off, the motor open)
 *   bit1 SIM_BIT_WATCHDOG      command watchdog tripped: no valid FW_MotorCmd
 *                              for more than watchdog_steps periods, torque
 *                              forced to 0 over this period
 *   bit2 SIM_BIT_CURRENT_LIMIT the current reached the drive's limit (within
 *                              1 %: clamped by the drive, or commanded at it);
 *                              voltage mode: an over-current warning
 *   bit3 SIM_BIT_VOLTAGE_LIMIT the supply could not hold the commanded
 *                              current, or the duty was clipped to +-1
 *   bit4 SIM_BIT_DRIVE_FAULT   drive fault, latched for the rest of the run,
 *                              the motor off: two valid commands answered the
 *                              same SYNC (CmdSync) with a counter that is not
 *                              the next one, or a different frame with the
 *                              counter of the last one taken: a second
 *                              commander on the bus (cmd_conflict; one
 *                              firmware answering a SYNC twice in real time
 *                              counts on by one, a copy is a duplicate)
 *   bit5 SIM_BIT_CMD_REJECTED  at least one FW_MotorCmd of this period was
 *                              rejected (E2E: bad CRC, repeated or wrong
 *                              sequence counter; a wrong DLC; another mode)
 * The ideal drive never sets bits 2 and 3. */
#ifndef SIMNODE_H
#define SIMNODE_H

#include <stdint.h>
#include <stdio.h>

#include "../firmware/hal/can_port.h"
#include "../firmware/protocol/e2e.h"
#include "feasible.h"
#include "metrics.h"
#include "plant.h"
#include "rng.h"
#include "scenario.h"
#include "simframes.h"
#include "trace.h"

#define SIMNODE_MAX_OUT 8u
#define SIMNODE_PLANT_INFO_ENTRIES 9u

enum {
    SIM_BIT_ENABLED = 1u << 0,
    SIM_BIT_WATCHDOG = 1u << 1,
    SIM_BIT_CURRENT_LIMIT = 1u << 2,
    SIM_BIT_VOLTAGE_LIMIT = 1u << 3,
    SIM_BIT_DRIVE_FAULT = 1u << 4,
    SIM_BIT_CMD_REJECTED = 1u << 5
};
enum sensor_fault { SF_NONE = 0, SF_OFFSET = 1, SF_STUCK = 2, SF_DROPOUT = 3 };

typedef struct {
    uint32_t cmd, tlm, disturbance, control, other, unknown, bad_dlc, bad_crc, repeated, lost,
        wrong_seq, stale_cmd, watchdog_trips;
    /* the drive's own fault report (all counted per frame or per period) */
    uint32_t cmd_bad_dlc;       /* FW_MotorCmd with a wrong DLC (also in bad_dlc) */
    uint32_t watchdog_steps;    /* periods with the torque forced to 0 by the watchdog */
    int32_t watchdog_first;     /* step of the first trip, -1 never */
    uint32_t cmd_wrong_mode;    /* FW_MotorCmd in a mode the drive is not in */
    uint32_t current_limited;   /* periods with status bit 2 */
    uint32_t voltage_limited;   /* periods with status bit 3 */
    uint32_t step_timeouts;     /* lockstep: steps advanced without their command (sim_main) */
    uint32_t cmd_conflict;      /* valid commands answering a step already answered */
    int32_t drive_fault_first;  /* step of the drive fault, -1 never */
    uint32_t ctl_refused;       /* TOOL_SimControl refused (E2E) */
} simnode_counters_t;

typedef struct {
    const scenario_t *sc;
    plant_truth_t truth;        /* the plant of this run (scenario_plant_truth) */
    plant_state_t x;
    rng_t rng;
    uint32_t k;
    double y;                   /* measurement of this step, as encoded */
    /* drive */
    drive_cmd_t cmd;            /* what the drive applies over the current period */
    drive_acc_t acc;            /* what the last integration measured (plant.h) */
    uint32_t cmd_age;           /* periods since the last valid command */
    uint32_t watchdog_steps;
    uint8_t drive_bits;         /* MotorStatusBits of the last integrated period */
    double wheel_meas;          /* SIM_MotorStatus wheel speed of this step [rad/s] */
    int64_t wheel_count;        /* the motor sensor's count at t_k */
    feasible_t need;            /* the scenario's demand and the drive's limits */
    uint8_t cmd_rejected;       /* a command was rejected during the current period */
    uint16_t last_cmd_sync;     /* CmdSync of the last command applied */
    uint8_t last_cmd_data[8];   /* and its bytes */
    uint8_t have_cmd_sync;
    uint8_t drive_fault;        /* latched: a second commander (SIM_BIT_DRIVE_FAULT) */
    e2e_rx_t ctl_e2e;           /* TOOL_SimControl */
    uint8_t got_cmd, got_state; /* for step k */
    /* bus disturbance */
    double c1_bus, c1_pending;
    double c1_last;             /* C1 of the last integrated period (SIM_Truth2) */
    uint16_t c1_apply_at;
    uint8_t c1_has_pending;
    uint8_t sync_inject;        /* lockstep: each step also waits for its set-point */
    uint8_t got_dist;           /* a set-point with DistApplyAt == this step arrived */
    /* sensor fault injection */
    uint8_t sensor_fault;
    double sensor_value, stuck_value;
    fw_tlm_t tlm;               /* decoded firmware telemetry (the last received) */
    uint8_t stop_requested;
    /* what the firmware says it runs (FW_CalibInfo entry 0) */
    uint32_t fw_cvn;
    uint8_t fw_cvn_seen;
    /* E2E */
    uint8_t enc_alive, mot_alive;
    e2e_rx_t cmd_e2e;
    simnode_counters_t n;
    metrics_t m;
    trace_t *tr;
} simnode_t;

/* Initialise from a validated scenario, drawing the plant's truth from its
 * seed. tr may be NULL (no trace). */
void simnode_init(simnode_t *s, const scenario_t *sc, trace_t *tr);
/* Frames of step k, SYNC last. Returns how many were written to out. */
unsigned simnode_publish(simnode_t *s, can_frame_t out[SIMNODE_MAX_OUT]);
void simnode_rx(simnode_t *s, const can_frame_t *f);
int simnode_step_done(const simnode_t *s);
void simnode_advance(simnode_t *s);
/* simnode_advance over [t, t + te) in `substeps` RK4 sub-steps instead of the
 * scenario's period (simnode_advance is this with t = k Te, Te, its
 * sub-steps): the plant FMU, whose communication step is the master's. */
void simnode_advance_span(simnode_t *s, double t, double te, unsigned substeps);
/* A command given as a signal, not a frame (the plant FMU): mode 0 off, 1
 * torque [N m], 2 current [A], 3 duty; the drive applies the command of its
 * own mode from now on and rejects another (counted, bit 5). 0, or -1
 * rejected. */
int simnode_command(simnode_t *s, unsigned mode, double value);
/* Commands rejected by the E2E check (bad CRC + repeated + wrong sequence). */
uint32_t simnode_cmd_bad_e2e(const simnode_t *s);
/* The drive's counters as JSON members ("drive_...": n, ...), no braces, each
 * line starting with `indent` and ending with ",\n" except the last. */
void simnode_drive_json(const simnode_t *s, FILE *f, const char *indent);
/* The run's record as JSON members (scenario_record_json: scenario, seed,
 * plant, calibration) plus "firmware_cvn" (what the firmware announced on
 * the bus, null if nothing), "firmware_calibration_matches" (true, false,
 * or null), "actuator", "torque_limit_nm", "wheel_speed_limit_rad_s" (null:
 * the ideal drive), "required_torque_nm", "required_wheel_speed_rad_s"
 * (feasible.h), each line starting with indent, a comma after the last. */
void simnode_record_json(const simnode_t *s, FILE *f, const char *indent);

/* The trace's record lines: scenario_record_comment, then "# drive: actuator=
 * ... torque_limit_nm= wheel_speed_limit_rad_s= required_torque_nm=
 * required_wheel_speed_rad_s=" and, for a motor drive, its true kt_nm_per_a=
 * resistance_ohm= vbus_v= current_max_a= (inf: the ideal drive's limits). */
void simnode_record_comment(const simnode_t *s, FILE *f);

/* Number of steps of the scenario. */
uint32_t simnode_steps(const simnode_t *s);

#endif /* SIMNODE_H */
