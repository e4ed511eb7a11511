/* simframes.h - the frames the plant's side of the bus sends the firmware
 * (SIM_Encoder, SIM_MotorStatus, SYNC) and the firmware's telemetry as the
 * plant's side decodes it: one coding shared by the plant node (simnode.c)
 * and the controller FMU (fmu/controller.c), which plays the plant's side to
 * the firmware's app, so that both quantise exactly alike. */
#ifndef SIMFRAMES_H
#define SIMFRAMES_H

#include <stdint.h>

#include "../firmware/hal/can_port.h"

/* v / scale as a signal's raw value: rounded, saturated to [lo, hi], NaN -> 0 */
int64_t simframe_raw(double v, double scale, int64_t lo, int64_t hi);

/* SIM_Encoder: the angle y [rad] of step `sync`, E2E protected with the
 * counter *alive. Returns y as encoded (what the firmware reads). */
double simframe_encoder(can_frame_t *f, double y, uint16_t sync, uint8_t *alive);
/* SIM_MotorStatus: the wheel speed [rad/s], the motor current [A], the
 * MotorStatusBits and the DriveMode (= the CmdMode the drive accepts). */
void simframe_motor_status(can_frame_t *f, double wheel, double current, uint8_t bits,
                           uint8_t drive_mode, uint8_t *alive);
void simframe_sync(can_frame_t *f, uint16_t sync);

/* The firmware's telemetry, decoded (SI units; the last frame of each kind). */
typedef struct {
    double ref, ref_dot, z[3], u, sigma[3], zeta_hat, psi, lean, wheel_err;
    uint8_t state; /* TlmFwState */
    uint8_t sat;   /* TlmSat */
    uint16_t sync; /* TlmSync of the last FW_TlmState */
} fw_tlm_t;

enum { SIMFRAME_TLM_BAD = -1, SIMFRAME_NOT_TLM = 0, SIMFRAME_TLM = 1, SIMFRAME_TLM_STATE = 2 };
/* Decode f into t when it is telemetry: SIMFRAME_TLM (SIMFRAME_TLM_STATE for
 * FW_TlmState), SIMFRAME_NOT_TLM for another id, SIMFRAME_TLM_BAD for a
 * telemetry id with a wrong DLC (t unchanged). */
int simframe_tlm(fw_tlm_t *t, const can_frame_t *f);

/* FW_MotorCmd: its CmdMode and its value in that mode's unit (torque [N m],
 * current [A], duty [1]; 0 off), and the three signals, which share their
 * bytes (multiplexed by CmdMode): the mode's own, the other two 0. 0, or -1
 * a wrong DLC. */
typedef struct {
    uint8_t mode;
    uint16_t sync;
    double value, torque, current, duty;
} fw_cmd_t;
int simframe_cmd(fw_cmd_t *c, const can_frame_t *f);

#endif /* SIMFRAMES_H */
