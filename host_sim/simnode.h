/* simnode.h - the plant simulator as a CAN node: pendulum, wheel, motor drive
 * and encoder, driven by a scenario. Transport-agnostic: it produces and
 * consumes frames; mil.c connects it to the firmware app through the loopback
 * port, sim_main.c to SocketCAN. Both therefore see exactly the same
 * quantised values, and a lockstep SIL trace equals the MIL trace.
 *
 * One step k (t = k Te):
 *   simnode_publish  -> SIM_Encoder(y_k), SIM_MotorStatus, SIM_Truth, SIM_Truth2,
 *                       SIM_Heartbeat (every 20 steps), then SYNC(k) last;
 *   simnode_rx       <- FW_MotorCmd, telemetry, TOOL_Disturbance, TOOL_SimControl;
 *   simnode_step_done   true once FW_MotorCmd(k) and FW_TlmState(k) arrived
 *                       (and, with sync_inject, a TOOL_Disturbance for step k);
 *   simnode_advance  -> trace row k, metrics, then the plant integrates over
 *                       [t_k, t_k+1) with the drive's torque.
 * The drive applies the last valid command; after `watchdog_steps` periods
 * without one it zeroes the torque (status bit 1), as real drives do. */
#ifndef SIMNODE_H
#define SIMNODE_H

#include <stdint.h>

#include "../firmware/hal/can_port.h"
#include "../firmware/protocol/e2e.h"
#include "metrics.h"
#include "plant.h"
#include "rng.h"
#include "scenario.h"
#include "trace.h"

#define SIMNODE_MAX_OUT 8u

enum { SIM_BIT_ENABLED = 1u << 0, SIM_BIT_WATCHDOG = 1u << 1 };
enum sensor_fault { SF_NONE = 0, SF_OFFSET = 1, SF_STUCK = 2, SF_DROPOUT = 3 };

typedef struct {
    uint32_t cmd, tlm, disturbance, control, other, unknown, bad_dlc, bad_crc, repeated, lost,
        wrong_seq, stale_cmd, watchdog_trips;
} simnode_counters_t;

typedef struct {
    const scenario_t *sc;
    plant_state_t x;
    rng_t rng;
    uint32_t k;
    double y;                   /* measurement of this step, as encoded */
    /* drive */
    double c2;                  /* torque applied over the current period [N m] */
    uint32_t cmd_age;           /* periods since the last valid command */
    uint32_t watchdog_steps;
    uint8_t drive_bits;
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
    /* E2E */
    uint8_t enc_alive, mot_alive;
    e2e_rx_t cmd_e2e;
    simnode_counters_t n;
    metrics_t m;
    trace_t *tr;
} simnode_t;

/* Initialise from a validated scenario. tr may be NULL (no trace). */
void simnode_init(simnode_t *s, const scenario_t *sc, trace_t *tr);
/* Frames of step k, SYNC last. Returns how many were written to out. */
unsigned simnode_publish(simnode_t *s, can_frame_t out[SIMNODE_MAX_OUT]);
void simnode_rx(simnode_t *s, const can_frame_t *f);
int simnode_step_done(const simnode_t *s);
void simnode_advance(simnode_t *s);
/* Number of steps of the scenario. */
uint32_t simnode_steps(const simnode_t *s);

#endif /* SIMNODE_H */
