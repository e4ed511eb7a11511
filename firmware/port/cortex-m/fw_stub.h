/* fw_stub.h - the firmware app on an in-memory bus with a stand-in for the
 * plant node, one call per 5 ms period (QEMU models no CAN controller).
 *
 * fw_stub_period() is what the SysTick ISR of fw_main.c runs, and what the
 * host build of the same code runs in a plain loop: the stand-in puts a
 * SYNC, an E2E-protected encoder frame and a motor status (deterministic
 * angle and wheel speed patterns, not a plant model; the drive in the
 * calibration's mode) on the bus, then app_poll() and app_step() run as on
 * hardware, and every command the app sends is checked (E2E) and folded
 * with its mode into a CRC-32, so target and host can be compared in one
 * number. */
#ifndef FW_STUB_H
#define FW_STUB_H

#include <stdint.h>

#include "../../app/app.h"
#include "../loopback/can_loopback.h"

typedef struct {
    can_loopback_t bus;
    can_port_t peer;      /* the stand-in's end */
    app_t app;
    uint16_t k;           /* SYNC counter */
    uint8_t enc_alive;    /* E2E alive counters of the stand-in's frames */
    uint8_t mot_alive;
    uint32_t lcg;         /* the angle pattern's dither generator */
    e2e_rx_t cmd_e2e;
    uint32_t commands;
    uint32_t bad_commands;
    uint32_t other_frames;
    uint32_t crc;         /* CRC-32 of the command values (mode << 28 folded in), in order */
    int32_t last_c2;      /* the last command value */
} fw_stub_t;

/* @retval IWIP_OK  @retval IWIP_EINVAL app_init refused the configuration */
int fw_stub_init(fw_stub_t *s, const law_t *law);
void fw_stub_period(fw_stub_t *s);

#endif /* FW_STUB_H */
