/* iwip_msg.h - firmware-side messages in physical units (float build).
 *
 * A thin layer over the cantools-generated raw codec (gen/iwip.c): scaling
 * with round-to-nearest and saturation at the signal's range (never integer
 * wrap or UB on out-of-range floats; NaN encodes as 0), E2E protection on the
 * protected frames, and the DLC check on receive. Scales are those of
 * iwip.dbc; a test checks this file against cantools byte for byte. */
#ifndef IWIP_MSG_H
#define IWIP_MSG_H

#include <stdint.h>

#include "../core/ctrl_f32.h"
#include "../hal/can_port.h"
#include "gen/iwip.h"

/* CANopen NMT states carried by the heartbeats */
enum { NMT_BOOTUP = 0, NMT_STOPPED = 4, NMT_OPERATIONAL = 5, NMT_PREOPERATIONAL = 127 };

#define IWIP_TLM_FRAMES 6u

/* --- sent by the firmware ------------------------------------------------ */
void msg_cmd_pack(can_frame_t *f, float c2, uint8_t mode, uint16_t sync, uint8_t *alive);
/* Six telemetry frames, FW_TlmState last (a receiver may take it as "step done"). */
void msg_tlm_pack(can_frame_t f[IWIP_TLM_FRAMES], const ctrl_f32_tlm_t *t, uint8_t fw_state,
                  uint16_t sync, uint16_t faults);
void msg_heartbeat_pack(can_frame_t *f, uint32_t id, uint8_t nmt_state);
void msg_emcy_pack(can_frame_t *f, uint16_t code, uint8_t reg, uint16_t flags, uint16_t sync);

/* --- received by the firmware (raw unpack; the caller checks E2E) ---------- */
/* @retval 0  @retval IWIP_EBADMSG wrong DLC for this id */
int msg_encoder_unpack(const can_frame_t *f, float *theta1, uint16_t *sync, uint8_t *status);
int msg_motor_unpack(const can_frame_t *f, float *wheel_speed, float *torque, uint8_t *bits);
int msg_sync_unpack(const can_frame_t *f, uint16_t *counter);
int msg_fwctl_unpack(const can_frame_t *f, uint8_t *command);

/* Saturating, rounding float -> raw helpers (exported for the tests). */
int32_t msg_q32(float v, float inv_scale);
int16_t msg_q16(float v, float inv_scale);

#endif /* IWIP_MSG_H */
