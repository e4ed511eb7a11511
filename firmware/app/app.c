/* app.c - the firmware application's glue: init, and the period (app.h).
 * The jobs are in app_rx.c (receive checks), app_sm.c (state machine),
 * app_emcy.c (EMCY) and app_nmt.c (NMT state, heartbeat); app_priv.h. */
#include "app.h"

#include <string.h>

#include "app_priv.h"
#include "../core/iwip_err.h"
#include "../protocol/iwip_msg.h"

int app_init(app_t *a, const app_cfg_t *cfg, law_t law, can_port_t port)
{
    const law_ops_t *ops = law.ops;
    const uint8_t monitored = ((cfg->wheel_speed_max > 0u) || (cfg->need_motor != 0u)) ? 1u : 0u;
    if ((cfg->enc_timeout == 0u) || (cfg->heartbeat_steps == 0u) || (ops == NULL) ||
        (ops->reset == NULL) || (ops->step == NULL) || (ops->telemetry == NULL) ||
        ((monitored != 0u) && (cfg->mot_timeout == 0u)) || (cfg->cmd_mode < 1u) ||
        (cfg->cmd_mode > 3u) || (cfg->cmd_max_raw > (uint32_t)INT32_MAX) ||
        ((cfg->engage_raw > 0u) && (cfg->abort_raw > 0u) && (cfg->engage_raw > cfg->abort_raw))) {
        return IWIP_EINVAL;
    }
    (void)memset(a, 0, sizeof(*a));
    a->cfg = *cfg;
    a->law = law;
    a->port = port;
    a->state = APP_INIT;
    a->safe_state_step = -1;
    /* accept counter jumps up to the stale limit: more lost frames is a fault anyway */
    e2e_rx_init(&a->enc_e2e, (uint8_t)((cfg->enc_timeout < 14u) ? (cfg->enc_timeout + 1u) : 14u));
    e2e_rx_init(&a->mot_e2e, 14u);
    e2e_rx_init(&a->ctl_e2e, 15u); /* one-shot commands: any new counter */
    a->clash_age = UINT16_MAX;
    if (port.ops != NULL) {
        app_nmt_bootup(a);
    }
    return IWIP_OK;
}

void app_send(app_t *a, const can_frame_t *f)
{
    if (can_port_send(&a->port, f) != (int)IWIP_OK) {
        a->n.tx_errors++;
    }
}

/* The port's bus state (app.h: counted, not a fault). */
static void bus_state(app_t *a)
{
#if IWIP_BUS_STATE
    can_port_bus_t b;
    if (can_port_get_state(&a->port, &b) == (int)IWIP_OK) {
        if (b.state != a->bus.state) {
            if (b.state == (uint8_t)CAN_PORT_BUS_OFF) {
                a->n.bus_off++;
            } else if (b.state == (uint8_t)CAN_PORT_ERROR_PASSIVE) {
                a->n.bus_passive++;
            } else {
                /* error-active or error-warning: nothing to count */
            }
        }
        a->bus = b;
    }
#else
    (void)a;
#endif
}

/* The period's frames: the command first (the latency-critical one), on a
 * fault entry the EMCY and the NMT state at once, the telemetry, and the
 * periodic heartbeat with one FW_CalibInfo entry. */
void app_step(app_t *a)
{
    int32_t cmd = 0;
    uint8_t mode = 0u;
    msg_tlm_t tlm;
    can_frame_t f[IWIP_TLM_FRAMES];
    bus_state(a);
    const uint8_t entered = app_sm_step(a, &cmd, &mode, &tlm);
    msg_cmd_pack(&f[0], mode, cmd, a->sync, &a->cmd_alive);
    app_send(a, &f[0]);
    if (entered != 0u) {
        /* one EMCY per fault entry, and the NMT state at once, not up to
         * heartbeat_steps later (then periodic again from here) */
        app_emcy_send(a);
        app_nmt_fault(a);
    }
    msg_tlm_pack(f, &tlm, (uint8_t)a->state, a->sync, a->faults);
    for (unsigned i = 0; i < IWIP_TLM_FRAMES; i++) {
        app_send(a, &f[i]);
    }
    if (entered == 0u) {
        app_nmt_period(a);
    }
}

void app_watchdog(app_t *a)
{
    a->n.watchdog++;
    a->watchdog = 1u;
    app_step(a);
}
