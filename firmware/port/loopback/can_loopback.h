/* can_loopback.h - in-memory CAN bus between two endpoints (MIL and unit tests).
 * What endpoint A sends, endpoint B receives, in order, and vice versa; each
 * direction is a ring of CAN_LOOPBACK_DEPTH frames. A full ring refuses the
 * frame (IWIP_EAGAIN) and counts it, as a full hardware mailbox would.
 * Each endpoint has a bus state (get_state), error-active after init; a test
 * sets another with can_loopback_set_state, and in bus-off the endpoint
 * refuses to send (IWIP_EIO), as a controller off the bus does (not with
 * IWIP_BUS_STATE 0: hal/can_port.h). */
#ifndef CAN_LOOPBACK_H
#define CAN_LOOPBACK_H

#include "../../hal/can_port.h"

/* frames per direction; an image short of RAM builds with a smaller one
 * (the Cortex-M firmware stubs: cross.mk) */
#ifndef CAN_LOOPBACK_DEPTH
#define CAN_LOOPBACK_DEPTH 64u
#endif

typedef struct {
    can_frame_t q[CAN_LOOPBACK_DEPTH];
    unsigned head;
    unsigned count;
} can_ring_t;

typedef struct can_loopback_end {
    can_ring_t *tx;
    can_ring_t *rx;
    can_port_stats_t st;
#if IWIP_BUS_STATE
    can_port_bus_t bus;
#endif
    struct can_loopback_end *peer;
} can_loopback_end_t;

typedef struct {
    can_ring_t ab;
    can_ring_t ba;
    can_loopback_end_t a;
    can_loopback_end_t b;
} can_loopback_t;

void can_loopback_init(can_loopback_t *lb);
can_port_t can_loopback_port(can_loopback_end_t *end);
#if IWIP_BUS_STATE
/* Simulate a bus state at this endpoint (what get_state then reports). */
void can_loopback_set_state(can_loopback_end_t *end, enum can_port_state state, uint8_t tx_err,
                            uint8_t rx_err);
#endif

#endif /* CAN_LOOPBACK_H */
