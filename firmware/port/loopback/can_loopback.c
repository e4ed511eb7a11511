/* can_loopback.c - in-memory CAN bus. */
#include "can_loopback.h"

#include <string.h>

#include "../../core/iwip_err.h"

static int lb_send(void *ctx, const can_frame_t *f)
{
    can_loopback_end_t *e = ctx;
    can_ring_t *r = e->tx;
    if ((f->dlc > CAN_PORT_MAX_DLC) || (f->id > CAN_PORT_SFF_MASK)) {
        e->st.tx_dropped++;
        return IWIP_EINVAL;
    }
#if IWIP_BUS_STATE
    if (e->bus.state == (uint8_t)CAN_PORT_BUS_OFF) {
        e->st.tx_dropped++;
        return IWIP_EIO;
    }
#endif
    if (r->count == CAN_LOOPBACK_DEPTH) {
        e->st.tx_dropped++;
        e->peer->st.rx_dropped++;
        return IWIP_EAGAIN;
    }
    r->q[(r->head + r->count) % CAN_LOOPBACK_DEPTH] = *f;
    r->count++;
    e->st.tx_frames++;
    return IWIP_OK;
}

static int lb_recv(void *ctx, can_frame_t *f)
{
    can_loopback_end_t *e = ctx;
    can_ring_t *r = e->rx;
    if (r->count == 0u) {
        return IWIP_EAGAIN;
    }
    *f = r->q[r->head];
    r->head = (r->head + 1u) % CAN_LOOPBACK_DEPTH;
    r->count--;
    e->st.rx_frames++;
    return IWIP_OK;
}

static void lb_stats(void *ctx, can_port_stats_t *st)
{
    *st = ((const can_loopback_end_t *)ctx)->st;
}

#if IWIP_BUS_STATE
static int lb_state(void *ctx, can_port_bus_t *bus)
{
    *bus = ((const can_loopback_end_t *)ctx)->bus;
    return IWIP_OK;
}

static const can_port_ops_t k_ops = {lb_send, lb_recv, NULL, lb_stats, lb_state};
#else
static const can_port_ops_t k_ops = {lb_send, lb_recv, NULL, lb_stats, NULL};
#endif

void can_loopback_init(can_loopback_t *lb)
{
    (void)memset(lb, 0, sizeof(*lb));
    lb->a.tx = &lb->ab;
    lb->a.rx = &lb->ba;
    lb->a.peer = &lb->b;
    lb->b.tx = &lb->ba;
    lb->b.rx = &lb->ab;
    lb->b.peer = &lb->a;
}

can_port_t can_loopback_port(can_loopback_end_t *end)
{
    can_port_t p = {&k_ops, end};
    return p;
}

#if IWIP_BUS_STATE
void can_loopback_set_state(can_loopback_end_t *end, enum can_port_state state, uint8_t tx_err,
                            uint8_t rx_err)
{
    end->bus.state = (uint8_t)state;
    end->bus.tx_err = tx_err;
    end->bus.rx_err = rx_err;
}
#endif
