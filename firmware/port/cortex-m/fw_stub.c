/* fw_stub.c - the firmware app and a plant stand-in on an in-memory bus. */
#include "fw_stub.h"

#include <string.h>

#include "../../config/fw_calib.h"
#include "../../core/iwip_err.h"
#include "../../protocol/crc32.h"
#include "../../protocol/e2e.h"
#include "../../protocol/gen/iwip.h"

int fw_stub_init(fw_stub_t *s, const law_t *law)
{
    memset(s, 0, sizeof *s);
    can_loopback_init(&s->bus);
    s->peer = can_loopback_port(&s->bus.a);
    e2e_rx_init(&s->cmd_e2e, 14u);
    s->crc = 0xFFFFFFFFu;
    s->lcg = 1u;
    return app_init(&s->app, &fw_calib_app, *law, can_loopback_port(&s->bus.b));
}

/* 2 deg, then a triangle of +-1.5 deg over 512 periods (2.56 s), plus a
 * +-1.6e-4 rad LCG dither; powers of two: no division (the Cortex-M0 has no
 * divide instruction, and libgcc's costs the image's budget 270 bytes) */
static int32_t angle_raw(uint16_t k, uint32_t *lcg)
{
    const uint16_t phase = (uint16_t)(k & 511u);
    const int32_t tri = (int32_t)phase;
    const int32_t ramp = (tri < 256) ? tri : (512 - tri); /* 0..256 */
    *lcg = (*lcg * 1664525u) + 1013904223u;
    const int32_t dither = (int32_t)(*lcg >> 17) - 16384; /* 1e-8 rad */
    return 3490659 + ((ramp - 128) * 20453) + dither;
}

void fw_stub_period(fw_stub_t *s)
{
    can_frame_t f;
    struct iwip_sync_t sy = {s->k};
    f.id = IWIP_SYNC_FRAME_ID;
    f.dlc = (uint8_t)iwip_sync_pack(f.data, &sy, sizeof f.data);
    (void)can_port_send(&s->peer, &f);
    struct iwip_sim_encoder_t e = {angle_raw(s->k, &s->lcg), s->k, 1u, 0u, 0u};
    f.id = IWIP_SIM_ENCODER_FRAME_ID;
    f.dlc = (uint8_t)iwip_sim_encoder_pack(f.data, &e, sizeof f.data);
    e2e_protect(f.data, IWIP_SIM_ENCODER_FRAME_ID, &s->enc_alive);
    (void)can_port_send(&s->peer, &f);
    /* the drive: in the calibration's mode, its wheel speed a +-50 rad/s
     * triangle over 2048 periods (10.24 s; 0.002 rad/s units) */
    struct iwip_sim_motor_status_t ms;
    (void)memset(&ms, 0, sizeof ms);
    const uint16_t phase = (uint16_t)(s->k & 2047u);
    const int32_t tri = (int32_t)phase;
    /* cppcheck-suppress misra-c2012-12.1 ; D13: FP, parenthesised (DEVIATIONS.md) */
    ms.wheel_speed = ((tri < 1024) ? (tri - 512) : (1536 - tri)) * 48;
    ms.motor_status_bits = 1u;
    ms.drive_mode = fw_calib_app.cmd_mode;
    f.id = IWIP_SIM_MOTOR_STATUS_FRAME_ID;
    f.dlc = (uint8_t)iwip_sim_motor_status_pack(f.data, &ms, sizeof f.data);
    e2e_protect(f.data, IWIP_SIM_MOTOR_STATUS_FRAME_ID, &s->mot_alive);
    (void)can_port_send(&s->peer, &f);

    (void)app_poll(&s->app);
    app_step(&s->app);

    while (can_port_recv(&s->peer, &f) == IWIP_OK) {
        if (f.id != IWIP_FW_MOTOR_CMD_FRAME_ID) {
            s->other_frames++;
            continue;
        }
        struct iwip_fw_motor_cmd_t m;
        (void)memset(&m, 0, sizeof m);
        const enum e2e_status st = e2e_check(&s->cmd_e2e, f.data, IWIP_FW_MOTOR_CMD_FRAME_ID);
        if ((iwip_fw_motor_cmd_unpack(&m, f.data, f.dlc) != 0) ||
            ((st != E2E_OK) && (st != E2E_INITIAL))) {
            s->bad_commands++;
            continue;
        }
        s->commands++;
        /* the value in its mode's unit (off: none, 0), and the mode */
        const int32_t v = (m.cmd_mode == 1u) ? m.torque_cmd
                          : (m.cmd_mode == 2u) ? m.current_cmd
                          : (m.cmd_mode == 3u) ? m.duty_cmd : 0;
        s->last_c2 = v;
        s->crc = crc32_update_u32(s->crc, (uint32_t)v ^ ((uint32_t)m.cmd_mode << 28));
    }
    s->k++;
}
