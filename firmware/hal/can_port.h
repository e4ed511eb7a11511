/* can_port.h - the CAN frame contract between the app and a port.
 *
 * In the style of Zephyr's can.h driver API and CANopenNode's CO_driver: one
 * ops struct, each member marked mandatory or optional, filled once per port
 * (port/linux-socketcan, port/loopback, and on a target its CAN controller).
 * Nothing here blocks: a port queues, the app polls. Classic CAN only:
 * 11-bit ids, DLC 0..8. */
#ifndef CAN_PORT_H
#define CAN_PORT_H

#include <stdint.h>

#define CAN_PORT_MAX_DLC 8u
#define CAN_PORT_SFF_MASK 0x7FFu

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
    uint32_t rx_malformed;  /* wrong size, DLC > 8, extended/RTR/error frames */
} can_port_stats_t;

typedef struct can_port_ops {
    /* mandatory: queue one frame. @retval 0  @retval IWIP_EAGAIN queue full
     * @retval IWIP_EIO bus error */
    int (*send)(void *ctx, const can_frame_t *f);
    /* mandatory: take one received frame. @retval 0  @retval IWIP_EAGAIN none
     * @retval IWIP_EIO bus error. Malformed frames are counted and skipped. */
    int (*recv)(void *ctx, can_frame_t *f);
    /* optional (NULL): accept only these ids (hardware/kernel filters). */
    int (*set_filters)(void *ctx, const uint32_t *ids, unsigned n);
    /* optional (NULL): counters. */
    void (*get_stats)(void *ctx, can_port_stats_t *st);
} can_port_ops_t;

typedef struct {
    const can_port_ops_t *ops;
    void *ctx;
} can_port_t;

static inline int can_port_send(const can_port_t *p, const can_frame_t *f)
{
    return p->ops->send(p->ctx, f);
}

static inline int can_port_recv(const can_port_t *p, can_frame_t *f)
{
    return p->ops->recv(p->ctx, f);
}

#endif /* CAN_PORT_H */
