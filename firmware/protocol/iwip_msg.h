/* iwip_msg.h - firmware-side messages in the bus's raw units.
 *
 * A thin layer over the cantools-generated raw codec (gen/iwip.c): E2E
 * protection on the protected frames and the DLC check on receive. Values
 * are the DBC's raw integers (e.g. Theta1 in 1e-8 rad, TorqueCmd in 1e-8
 * N m): this layer has no floating point, so the fixed-point firmware links
 * it without a soft-float library. The control law converts to and from its
 * own arithmetic (firmware/app/law_f32.c, law_q31.c). A test checks the
 * frames against cantools byte for byte. */
#ifndef IWIP_MSG_H
#define IWIP_MSG_H

#include <stdint.h>

#include "../hal/can_port.h"
#include "gen/iwip.h"

/* CANopen NMT states carried by the heartbeats */
enum { NMT_BOOTUP = 0, NMT_STOPPED = 4, NMT_OPERATIONAL = 5, NMT_PREOPERATIONAL = 127 };

#define IWIP_TLM_FRAMES 7u

/* Controller telemetry in the raw units of the FW_Tlm* signals (iwip.dbc). */
typedef struct {
    int32_t ref[2];   /* TlmRef0 1e-8 rad, TlmRef1 1e-7 rad/s */
    int32_t z[2];     /* TlmZ0 1e-8 rad, TlmZ1 1e-7 rad/s */
    int32_t z2, u;    /* 1e-6 rad/s^2 */
    int32_t sigma[2]; /* 1e-8 rad, 1e-7 rad/s */
    int32_t sigma2;   /* 1e-6 rad/s^2 */
    int32_t zeta;     /* 1e-6 rad/s^2 */
    int16_t psi;      /* 2^-15 */
    int32_t lean;     /* TlmLean 1e-8 rad */
    int32_t wheel_err; /* TlmWheelErr 1e-4 rad/s */
    uint8_t sat;      /* TlmSat bits */
} msg_tlm_t;

/* --- sent by the firmware ------------------------------------------------ */
/* FW_MotorCmd: mode 0 off (value ignored), 1 TorqueCmd (1e-8 N m), 2
 * CurrentCmd (1e-6 A), 3 DutyCmd (1e-9) */
void msg_cmd_pack(can_frame_t *f, uint8_t mode, int32_t value, uint16_t sync, uint8_t *alive);
/* Seven telemetry frames, FW_TlmState last (a receiver may take it as "step done"). */
void msg_tlm_pack(can_frame_t f[IWIP_TLM_FRAMES], const msg_tlm_t *t, uint8_t fw_state,
                  uint16_t sync, uint16_t faults);
void msg_heartbeat_pack(can_frame_t *f, uint32_t id, uint8_t nmt_state);
void msg_emcy_pack(can_frame_t *f, uint16_t code, uint8_t reg, uint16_t flags, uint16_t sync);
/* FW_CalibInfo entry `index` (0 CVN; 1..4 the raw 1e-12 values of the DBC's
 * CalibMlg, CalibInertia, CalibWheelInertia, CalibRefAmplitude). */
#define MSG_CALIB_INFO_ENTRIES 5u
void msg_calib_info_pack(can_frame_t *f, uint8_t index, uint32_t cvn, int64_t value);

/* --- received by the firmware (raw unpack; the caller checks E2E) ---------- */
/* @retval 0  @retval IWIP_EBADMSG wrong DLC for this id */
/* theta1: 1e-8 rad */
int msg_encoder_unpack(const can_frame_t *f, int32_t *theta1, uint16_t *sync, uint8_t *status);
/* SIM_MotorStatus raw: WheelSpeed 0.002 rad/s, MotorCurrent 1e-3 A, the
 * status bits, DriveMode. */
typedef struct {
    int32_t wheel_speed;
    int16_t current;
    uint8_t bits;
    uint8_t drive_mode;
} msg_motor_t;
int msg_motor_unpack(const can_frame_t *f, msg_motor_t *out);
int msg_sync_unpack(const can_frame_t *f, uint16_t *counter);
/* TOOL_FwControl: the command and FwCtlSync, the SYNC counter its sender saw
 * (the E2E check is the receiver's, e2e_check with data id 0x202). */
int msg_fwctl_unpack(const can_frame_t *f, uint8_t *command, uint16_t *sync);
/* A TOOL_FwControl frame, E2E protected (*alive advances). */
void msg_fwctl_pack(can_frame_t *f, uint8_t command, uint16_t sync, uint8_t *alive);

#endif /* IWIP_MSG_H */
