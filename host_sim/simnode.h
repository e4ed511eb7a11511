/* simnode.h - the plant simulator as a CAN node: pendulum, wheel, motor drive
 * and encoder, driven by a scenario. Transport-agnostic: it produces and
 * consumes frames; mil.c connects it to the firmware app through the loopback
 * port, sim_main.c to SocketCAN. Both therefore see exactly the same
 * quantised values, and a lockstep SIL trace equals the MIL trace.
 *
 * One step k (t = k Te):
 *   simnode_publish  -> SIM_Encoder(y_k), SIM_MotorStatus, SIM_Truth, SIM_Truth2,
 *                       SIM_Heartbeat and one SIM_PlantInfo entry (every 20
 *                       steps: the run's true parameters in turn), then SYNC(k) last;
 *   simnode_rx       <- FW_MotorCmd, telemetry, TOOL_Disturbance, TOOL_SimControl;
 *   simnode_step_done   true once FW_MotorCmd(k) and FW_TlmState(k) arrived
 *                       (and, with sync_inject, a TOOL_Disturbance for step k);
 *   simnode_advance  -> trace row k, metrics, then the plant integrates over
 *                       [t_k, t_k+1) with the drive's torque.
 * The drive applies the last valid command; after `watchdog_steps` periods
 * without one it zeroes the torque (status bit 1), as real drives do.
 *
 * The drive checks every FW_MotorCmd's E2E protection (CRC-8 and alive
 * counter, e2e.c) and its DLC; a rejected command is counted and ignored (it
 * neither sets the torque nor feeds the watchdog).
 *
 * SIM_MotorStatus.MotorStatusBits (the bits of the DBC comment, plus bit 5),
 * published in step k, describe the period [t_(k-1), t_k) just integrated:
 *   bit0 SIM_BIT_ENABLED       drive enabled (always 1: the simulator has no
 *                              enable input)
 *   bit1 SIM_BIT_WATCHDOG      command watchdog tripped: no valid FW_MotorCmd
 *                              for more than watchdog_steps periods, torque
 *                              forced to 0 over this period
 *   bit2 SIM_BIT_TORQUE_LIMIT  torque limited: |commanded C2| > torque_limit,
 *                              the applied torque was saturated at the limit
 *   bit3 SIM_BIT_SPEED_LIMIT   speed limit: |wheel speed| > speed_limit at the
 *                              end of the period (a flag only: the ideal
 *                              torque source keeps applying the torque)
 *   bit4 SIM_BIT_DRIVE_FAULT   drive fault: reserved, never set (no internal
 *                              drive fault is modelled)
 *   bit5 SIM_BIT_CMD_REJECTED  at least one FW_MotorCmd of this period was
 *                              rejected (E2E: bad CRC, repeated or wrong
 *                              sequence counter; or a wrong DLC). Not yet in
 *                              the DBC's comment of MotorStatusBits.
 * torque_limit and speed_limit default to +inf (the paper's ideal drive); so
 * by default bits 2 and 3 stay 0 and the trace equals MIL's. */
#ifndef SIMNODE_H
#define SIMNODE_H

#include <stdint.h>
#include <stdio.h>

#include "../firmware/hal/can_port.h"
#include "../firmware/protocol/e2e.h"
#include "metrics.h"
#include "plant.h"
#include "rng.h"
#include "scenario.h"
#include "trace.h"

#define SIMNODE_MAX_OUT 8u
#define SIMNODE_PLANT_INFO_ENTRIES 4u

enum {
    SIM_BIT_ENABLED = 1u << 0,
    SIM_BIT_WATCHDOG = 1u << 1,
    SIM_BIT_TORQUE_LIMIT = 1u << 2,
    SIM_BIT_SPEED_LIMIT = 1u << 3,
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
    uint32_t torque_limited;    /* periods with the torque saturated at torque_limit */
    uint32_t speed_limited;     /* periods ending above speed_limit */
    uint32_t step_timeouts;     /* lockstep: steps advanced without their command (sim_main) */
} simnode_counters_t;

typedef struct {
    const scenario_t *sc;
    plant_truth_t truth;        /* the plant of this run (scenario_plant_truth) */
    plant_state_t x;
    rng_t rng;
    uint32_t k;
    double y;                   /* measurement of this step, as encoded */
    /* drive */
    double c2;                  /* torque applied over the current period [N m] */
    uint32_t cmd_age;           /* periods since the last valid command */
    uint32_t watchdog_steps;
    double torque_limit;        /* [N m], +inf = none (default) */
    double speed_limit;         /* [rad/s], +inf = none (default) */
    uint8_t drive_bits;         /* MotorStatusBits of the last integrated period */
    uint8_t cmd_rejected;       /* a command was rejected during the current period */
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
    /* decoded firmware telemetry (the last received) */
    double ref, ref_dot, z[3], u, sigma[3], zeta_hat, psi;
    uint8_t fw_state;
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
/* Commands rejected by the E2E check (bad CRC + repeated + wrong sequence). */
uint32_t simnode_cmd_bad_e2e(const simnode_t *s);
/* The drive's counters as JSON members ("drive_...": n, ...), no braces, each
 * line starting with `indent` and ending with ",\n" except the last. */
void simnode_drive_json(const simnode_t *s, FILE *f, const char *indent);
/* The run's record as JSON members (scenario_record_json: scenario, seed,
 * plant, calibration) plus "firmware_cvn" (what the firmware announced on
 * the bus, null if nothing) and "firmware_calibration_matches" (true, false,
 * or null), each line starting with indent, a comma after the last. */
void simnode_record_json(const simnode_t *s, FILE *f, const char *indent);

/* Number of steps of the scenario. */
uint32_t simnode_steps(const simnode_t *s);

#endif /* SIMNODE_H */
