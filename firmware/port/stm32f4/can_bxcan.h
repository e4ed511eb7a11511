/* can_bxcan.h - STM32F4 bxCAN1 as a can_port_t (firmware/hal/can_port.h).
 *
 * RX: the CAN1_RX0 ISR empties hardware FIFO0 into a lock-free single-
 *     producer (that ISR) / single-consumer (the step context) ring; recv()
 *     takes from it and never touches the hardware. Hardware FIFO overruns
 *     (RF0R.FOVR0) and a full ring both count as rx_dropped.
 * TX: send() loads a free TX mailbox (3, transmitted in request order:
 *     MCR.TXFP = 1, so the torque command queued first goes first); when all
 *     three are busy the frame waits in a small software queue that the
 *     CAN1_TX ISR (TMEIE) moves into the mailboxes as they empty. Queue full:
 *     IWIP_EAGAIN (tx_dropped). Bus-off (ESR.BOFF): IWIP_EIO.
 * SCE: the CAN1_SCE ISR counts entries into error-warning, error-passive and
 *     bus-off (edges of ESR); automatic bus-off recovery (MCR.ABOM) is on.
 *     get_state (can_port_get_state) reads ESR: bus-off, error-passive,
 *     error-warning or error-active, and TEC/REC.
 *
 * Everything is static: no malloc. One instance (CAN1). */
#ifndef CAN_BXCAN_H
#define CAN_BXCAN_H

#include <stdint.h>

#include "../../hal/can_port.h"
#include "bxcan_timing.h"

#define BXCAN_RX_RING 32u /* power of two */
#define BXCAN_TX_QUEUE 16u /* power of two; app_step queues up to 9 frames */

typedef struct {
    uint32_t bus_off;        /* entries into bus-off (ESR.BOFF rising) */
    uint32_t error_passive;  /* entries into error-passive (ESR.EPVF rising) */
    uint32_t error_warning;  /* entries into error-warning (ESR.EWGF rising) */
    uint32_t hw_overrun;     /* RF0R.FOVR0 events (frames lost in the 3-deep FIFO) */
    uint32_t ring_full;      /* frames lost because the ring was full */
    uint32_t tx_ok;          /* mailboxes that completed with TXOK */
    uint32_t esr;            /* last ESR: TEC [23:16], REC [31:24], LEC [6:4] */
} bxcan_status_t;

typedef struct {
    /* RX ring: head written only by the RX0 ISR, tail only by recv() */
    can_frame_t rx[BXCAN_RX_RING];
    volatile uint32_t rx_head, rx_tail;
    /* TX queue: accessed with interrupts masked (send() and the TX ISR) */
    can_frame_t tx[BXCAN_TX_QUEUE];
    uint32_t tx_head, tx_tail;
    volatile can_port_stats_t st;
    volatile bxcan_status_t bs;
    bxcan_timing_t timing;
    /* called from the RX0 ISR for every frame it queues (NULL: none); the
     * lockstep/SYNC scheduling hook of the main program */
    void (*on_rx_isr)(const can_frame_t *f);
} can_bxcan_t;

enum bxcan_pins { BXCAN_PINS_PA11_PA12 = 0, BXCAN_PINS_PB8_PB9 = 1 };

/* Clock, pins, bit timing from pclk1_hz, normal mode, interrupts enabled at
 * the given NVIC priorities (0 = highest). Filters: none active (nothing is
 * received) until set_filters.
 * @retval 0  @retval IWIP_EINVAL no exact bit timing
 * @retval IWIP_EIO the controller did not enter or leave initialisation mode
 *         (no transceiver, RX pin not recessive): call again later. */
int can_bxcan_init(can_bxcan_t *c, uint32_t pclk1_hz, uint32_t bitrate, enum bxcan_pins pins,
                   uint8_t rx_prio, uint8_t tx_prio);
can_port_t can_bxcan_port(can_bxcan_t *c);

/* The interrupt handlers' bodies (the vector table names call these). */
void can_bxcan_rx0_isr(can_bxcan_t *c);
void can_bxcan_tx_isr(can_bxcan_t *c);
void can_bxcan_sce_isr(can_bxcan_t *c);

#endif /* CAN_BXCAN_H */
