/* can_port.h - the CAN frame contract between the app and a port.
 *
 * In the style of Zephyr's can.h driver API and CANopenNode's CO_driver: one
 * ops struct, each member marked mandatory or optional, filled once per port
 * (port/linux-socketcan, port/loopback, and on a target its CAN controller).
 * Nothing here blocks: a port queues, the app polls. Classic CAN only:
 * 11-bit ids, DLC 0..8. */
#ifndef CAN_PORT_H
#define CAN_PORT_H

#include <stddef.h>
#include <stdint.h>

#include "../core/iwip_err.h"

#define CAN_PORT_MAX_DLC 8u
#define CAN_PORT_SFF_MASK 0x7FFu
/* IWIP_BUS_STATE 0: the app does not read the bus state and the loopback port
 * has none (the M0 stand-in image, whose bus is an in-memory ring: 144 B of
 * its 16 KiB flash, cross.mk); 1 (default) everywhere else. */
#ifndef IWIP_BUS_STATE
#define IWIP_BUS_STATE 1
#endif

/* the most ids can_port_set_filters takes (a port may take fewer: bxCAN 56,
 * SocketCAN 32) */
#define CAN_PORT_MAX_FILTERS 32u

/* The controller's fault confinement state (ISO 11898-1; Zephyr's enum
 * can_state): error-active, error-warning (a counter >= 96),
 * error-passive (>= 128), bus-off (TEC > 255: the controller has left
 * the bus, sends and receives nothing until it recovers). */
enum can_port_state {
    CAN_PORT_ERROR_ACTIVE = 0,
    CAN_PORT_ERROR_WARNING = 1,
    CAN_PORT_ERROR_PASSIVE = 2,
    CAN_PORT_BUS_OFF = 3
};

typedef struct {
    uint8_t state;  /* enum can_port_state */
    uint8_t tx_err; /* transmit error counter (TEC, saturated at 255), 0 if unknown */
    uint8_t rx_err; /* receive error counter (REC), 0 if unknown */
} can_port_bus_t;

typedef struct {
    uint32_t id;      /* 11-bit identifier */
    uint8_t dlc;      /* 0..8 */
    uint8_t data[CAN_PORT_MAX_DLC];
} can_frame_t;

typedef struct {
    uint32_t tx_frames;     /* frames handed to the bus */
    uint32_t tx_dropped;    /* send refused: queue full (-EAGAIN) or error */
    uint32_t rx_frames;     /* well-formed frames delivered */
    uint32_t rx_dropped;    /* lost before we read them (kernel/queue overflow) */
    uint32_t rx_malformed;  /* wrong size, DLC > 8, extended/RTR frames */
} can_port_stats_t;

typedef struct can_port_ops {
    /* mandatory: queue one frame. @retval 0  @retval IWIP_EAGAIN queue full
     * @retval IWIP_EIO bus error */
    int (*send)(void *ctx, const can_frame_t *f);
    /* mandatory: take one received frame. @retval 0  @retval IWIP_EAGAIN none
     * @retval IWIP_EIO bus error. Malformed frames are counted and skipped. */
    int (*recv)(void *ctx, can_frame_t *f);
    /* optional (NULL): accept only these ids (hardware/kernel filters); called
     * through can_port_set_filters, which checks n and the ids.
     * @retval 0  @retval IWIP_EINVAL more ids than the port has filters
     * @retval IWIP_EIO */
    int (*set_filters)(void *ctx, const uint32_t *ids, unsigned n);
    /* optional (NULL): counters. */
    void (*get_stats)(void *ctx, can_port_stats_t *st);
    /* optional (NULL): the bus state (Zephyr's can_get_state). @retval 0 */
    int (*get_state)(void *ctx, can_port_bus_t *bus);
} can_port_ops_t;

typedef struct {
    const can_port_ops_t *ops;
    void *ctx;
} can_port_t;

/* The wrappers: the app and the ports' main programs call these, never the ops.
 * send and recv are mandatory (the port checks the frame); the optional ops
 * answer IWIP_ENOSYS when the port has none. */

/* @retval 0  @retval IWIP_EAGAIN queue full  @retval IWIP_EIO bus error or bus-off
 * @retval IWIP_EINVAL id > 0x7FF or dlc > 8 (the port refuses and counts it) */
static inline int can_port_send(const can_port_t *p, const can_frame_t *f)
{
    return p->ops->send(p->ctx, f);
}

/* @retval 0  @retval IWIP_EAGAIN nothing received  @retval IWIP_EIO */
static inline int can_port_recv(const can_port_t *p, can_frame_t *f)
{
    return p->ops->recv(p->ctx, f);
}

/* Accept only ids[0..n-1] (n >= 1).
 * @retval 0  @retval IWIP_ENOSYS the port has no filters (everything is received)
 * @retval IWIP_EINVAL ids NULL, n 0 or > CAN_PORT_MAX_FILTERS (or more than the
 *         port has), an id > 0x7FF  @retval IWIP_EIO */
static inline int can_port_set_filters(const can_port_t *p, const uint32_t *ids, unsigned n)
{
    int rc = IWIP_OK;
    if ((p->ops == NULL) || (p->ops->set_filters == NULL)) {
        rc = IWIP_ENOSYS;
    } else if ((ids == NULL) || (n == 0u) || (n > CAN_PORT_MAX_FILTERS)) {
        rc = IWIP_EINVAL;
    } else {
        for (unsigned i = 0u; i < n; i++) {
            if (ids[i] > CAN_PORT_SFF_MASK) {
                rc = IWIP_EINVAL;
            }
        }
        if (rc == (int)IWIP_OK) {
            rc = p->ops->set_filters(p->ctx, ids, n);
        }
    }
    return rc;
}

/* The port's counters into *st. @retval 0  @retval IWIP_ENOSYS none (*st zeroed) */
static inline int can_port_get_stats(const can_port_t *p, can_port_stats_t *st)
{
    static const can_port_stats_t k_zero = {0u, 0u, 0u, 0u, 0u};
    int rc = IWIP_ENOSYS;
    *st = k_zero;
    if ((p->ops != NULL) && (p->ops->get_stats != NULL)) {
        p->ops->get_stats(p->ctx, st);
        rc = IWIP_OK;
    }
    return rc;
}

/* The bus state into *bus. @retval 0  @retval IWIP_ENOSYS the port does not
 * know it (*bus untouched) */
static inline int can_port_get_state(const can_port_t *p, can_port_bus_t *bus)
{
    int rc = IWIP_ENOSYS;
    if ((p->ops != NULL) && (p->ops->get_state != NULL)) {
        rc = p->ops->get_state(p->ctx, bus);
    }
    return rc;
}

#endif /* CAN_PORT_H */
