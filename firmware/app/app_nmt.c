/* app_nmt.c - the firmware's NMT state on the bus (CiA 301 heartbeat, node
 * 1): boot-up at init, stopped at once on a fault entry, then every
 * heartbeat_steps periods the state, each followed by one FW_CalibInfo entry
 * (cfg.info, entries in turn). */
#include "app_priv.h"

#include "../protocol/iwip_msg.h"

void app_nmt_bootup(app_t *a)
{
    can_frame_t hb;
    msg_heartbeat_pack(&hb, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_BOOTUP);
    (void)can_port_send(&a->port, &hb);
}

void app_nmt_fault(app_t *a)
{
    can_frame_t f;
    msg_heartbeat_pack(&f, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_STOPPED);
    app_send(a, &f);
    a->hb_count = 0u;
}

/* One FW_CalibInfo entry, the next in turn. */
static void send_calib_info(app_t *a)
{
    static const uint8_t k_last = (uint8_t)(MSG_CALIB_INFO_ENTRIES - 1u);
    const app_calib_info_t *in = &a->cfg.info;
    const int64_t v[MSG_CALIB_INFO_ENTRIES] = {0, in->mlg, in->inertia, in->wheel_inertia,
                                               in->amplitude};
    can_frame_t f;
    msg_calib_info_pack(&f, a->info_index, in->cvn, v[a->info_index]);
    app_send(a, &f);
    a->info_index = (a->info_index >= k_last) ? 0u : (uint8_t)(a->info_index + 1u);
}

void app_nmt_period(app_t *a)
{
    a->hb_count++;
    if (a->hb_count >= a->cfg.heartbeat_steps) {
        can_frame_t f;
        a->hb_count = 0u;
        msg_heartbeat_pack(&f, IWIP_FW_HEARTBEAT_FRAME_ID,
                           (a->state == APP_FAULT) ? NMT_STOPPED : NMT_OPERATIONAL);
        app_send(a, &f);
        send_calib_info(a);
    }
}
