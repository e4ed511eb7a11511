/* can_loopback.h - in-memory CAN bus between two endpoints (MIL and unit tests).
 * What endpoint A sends, endpoint B receives, in order, and vice versa; each
 * direction is a ring of CAN_LOOPBACK_DEPTH frames. A full ring refuses the
 * frame (IWIP_EAGAIN) and counts it, as a full hardware mailbox would. */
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
    unsigned head, count;
} can_ring_t;

typedef struct can_loopback_end {
    can_ring_t *tx, *rx;
    can_port_stats_t st;
    struct can_loopback_end *peer;
} can_loopback_end_t;

typedef struct {
    can_ring_t ab, ba;
    can_loopback_end_t a, b;
} can_loopback_t;

void can_loopback_init(can_loopback_t *lb);
can_port_t can_loopback_port(can_loopback_end_t *end);

#endif /* CAN_LOOPBACK_H */
