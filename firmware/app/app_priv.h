/* app_priv.h - what the app's modules share (not an interface: only
 * firmware/app/app*.c include it). The split follows CANopenNode's:
 *   app_rx.c    receive checks: DLC, E2E, content, SYNC sequence, own ids
 *   app_sm.c    the state machine of one period: schedule, inputs, reset and
 *               engagement, monitors, the law
 *   app_emcy.c  the fault table's EMCY code, the fault entry, the EMCY frame
 *   app_nmt.c   NMT state on the bus: boot-up, heartbeat, FW_CalibInfo
 *   app.c       init, and app_step: the state machine, then the period's frames */
#ifndef APP_PRIV_H
#define APP_PRIV_H

#include "app.h"

static inline uint32_t app_uabs32(int32_t v)
{
    return (v < 0) ? ((uint32_t)0u - (uint32_t)v) : (uint32_t)v;
}

/* app.c: one frame to the port; a refusal counts as tx_errors. */
void app_send(app_t *a, const can_frame_t *f);

/* app_sm.c: the period's decisions; counts the step. *cmd / *mode: the
 * command (left as they are, 0 = drive off, outside WARMUP/RUN), *tlm the
 * law's telemetry of its last step; returns 1 if FAULT was entered. */
uint8_t app_sm_step(app_t *a, int32_t *cmd, uint8_t *mode, msg_tlm_t *tlm);

/* app_emcy.c: latch FAULT for the flags why (from WARMUP/RUN only). */
void app_emcy_enter(app_t *a, uint16_t why);
/* app_emcy.c: the FW_Emcy frame of the fault latched in a. */
void app_emcy_send(app_t *a);

/* app_nmt.c: the boot-up heartbeat (app_init). */
void app_nmt_bootup(app_t *a);
/* app_nmt.c: NMT stopped at once on a fault entry (the periodic heartbeat
 * restarts from here). */
void app_nmt_fault(app_t *a);
/* app_nmt.c: the periodic heartbeat and its FW_CalibInfo entry, every
 * heartbeat_steps periods. */
void app_nmt_period(app_t *a);

#endif /* APP_PRIV_H */
