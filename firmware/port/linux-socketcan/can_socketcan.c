/* can_socketcan.c - SocketCAN port. */
#include "can_socketcan.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "../../core/iwip_err.h"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

int can_socketcan_open(can_socketcan_t *s, const char *ifname)
{
    (void)memset(s, 0, sizeof(*s));
    s->fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s->fd < 0) {
        s->last_errno = errno;
        return IWIP_EIO;
    }
    struct ifreq ifr;
    (void)memset(&ifr, 0, sizeof ifr);
    (void)snprintf(s->ifname, sizeof s->ifname, "%s", ifname);
    if (strlen(ifname) >= (sizeof ifr.ifr_name)) {
        s->last_errno = ENAMETOOLONG;
        (void)close(s->fd);
        s->fd = -1;
        return IWIP_EIO;
    }
    (void)strncpy(ifr.ifr_name, ifname, sizeof ifr.ifr_name - 1);
    if (ioctl(s->fd, SIOCGIFINDEX, &ifr) < 0) {
        s->last_errno = errno;
        (void)close(s->fd);
        s->fd = -1;
        return IWIP_EIO;
    }
    const int one = 1;
    (void)setsockopt(s->fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
    /* a large receive buffer: a lockstep peer may burst a whole step at once */
    const int rcvbuf = 1 << 20;
    (void)setsockopt(s->fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    /* the controller's state changes as error frames (get_state) */
    const can_err_mask_t err_mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED;
    (void)setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask);
    struct sockaddr_can addr;
    (void)memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s->fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        s->last_errno = errno;
        (void)close(s->fd);
        s->fd = -1;
        return IWIP_EIO;
    }
    const int fl = fcntl(s->fd, F_GETFL, 0);
    (void)fcntl(s->fd, F_SETFL, fl | O_NONBLOCK);
    return IWIP_OK;
}

void can_socketcan_close(can_socketcan_t *s)
{
    if (s->fd >= 0) {
        (void)close(s->fd);
    }
    s->fd = -1;
}

const char *can_socketcan_strerror(can_socketcan_t *s)
{
    switch (s->last_errno) {
    case EAFNOSUPPORT:
    case EPROTONOSUPPORT:
        return "this kernel has no SocketCAN (CONFIG_CAN); run inside 'tools/vcan run -- ...'";
    case ENODEV:
        (void)snprintf(s->msg, sizeof s->msg,
                       "no such CAN interface %.15s (create it: 'ip link add dev %.15s type vcan "
                       "&& ip link set %.15s up', or 'tools/vcan up')",
                       s->ifname, s->ifname, s->ifname);
        return s->msg;
    default:
        return strerror(s->last_errno);
    }
}

static int sc_send(void *ctx, const can_frame_t *f)
{
    can_socketcan_t *s = ctx;
    if ((f->dlc > CAN_PORT_MAX_DLC) || (f->id > CAN_PORT_SFF_MASK)) {
        s->st.tx_dropped++;
        return IWIP_EINVAL;
    }
    struct can_frame cf;
    (void)memset(&cf, 0, sizeof cf);
    cf.can_id = f->id;
    cf.can_dlc = f->dlc;
    (void)memcpy(cf.data, f->data, f->dlc);
    const ssize_t n = write(s->fd, &cf, sizeof cf);
    if (n == (ssize_t)sizeof cf) {
        s->st.tx_frames++;
        return IWIP_OK;
    }
    s->st.tx_dropped++;
    s->last_errno = errno;
    return (n < 0 && (errno == EAGAIN || errno == ENOBUFS)) ? IWIP_EAGAIN : IWIP_EIO;
}

static int sc_recv(void *ctx, can_frame_t *f)
{
    can_socketcan_t *s = ctx;
    for (;;) {
        struct can_frame cf;
        struct iovec iov = {&cf, sizeof cf};
        char ctrl[CMSG_SPACE(sizeof(uint32_t))];
        struct msghdr msg;
        (void)memset(&msg, 0, sizeof msg);
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctrl;
        msg.msg_controllen = sizeof ctrl;
        const ssize_t n = recvmsg(s->fd, &msg, MSG_DONTWAIT);
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
                return IWIP_EAGAIN;
            }
            s->last_errno = errno;
            return IWIP_EIO;
        }
        for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
            if ((c->cmsg_level == SOL_SOCKET) && (c->cmsg_type == SO_RXQ_OVFL)) {
                uint32_t ovfl;
                (void)memcpy(&ovfl, CMSG_DATA(c), sizeof ovfl);
                s->st.rx_dropped += ovfl - s->ovfl_last;
                s->ovfl_last = ovfl;
            }
        }
        if ((n == (ssize_t)CAN_MTU) && ((cf.can_id & CAN_ERR_FLAG) != 0u)) {
            s->err_frames++;
            can_socketcan_err_state(&s->bus, cf.can_id, cf.data);
            continue;
        }
        if ((n != (ssize_t)CAN_MTU) || (cf.can_dlc > CAN_PORT_MAX_DLC) ||
            ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0u)) {
            s->st.rx_malformed++;
            continue;
        }
        f->id = cf.can_id & CAN_SFF_MASK;
        f->dlc = cf.can_dlc;
        (void)memset(f->data, 0, sizeof f->data);
        (void)memcpy(f->data, cf.data, cf.can_dlc);
        s->st.rx_frames++;
        return IWIP_OK;
    }
}

static int sc_filters(void *ctx, const uint32_t *ids, unsigned n)
{
    can_socketcan_t *s = ctx;
    struct can_filter flt[32];
    if (n > 32u) {
        return IWIP_EINVAL;
    }
    for (unsigned i = 0; i < n; i++) {
        flt[i].can_id = ids[i];
        flt[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FILTER, flt, (socklen_t)(n * sizeof flt[0])) < 0) {
        s->last_errno = errno;
        return IWIP_EIO;
    }
    return IWIP_OK;
}

static void sc_stats(void *ctx, can_port_stats_t *st)
{
    *st = ((const can_socketcan_t *)ctx)->st;
}

/* cppcheck-suppress misra-c2012-8.7 ; external for its unit test (tests/c/test_app.c) */
void can_socketcan_err_state(can_port_bus_t *bus, uint32_t can_id, const uint8_t data[8])
{
    if ((can_id & CAN_ERR_BUSOFF) != 0u) {
        bus->state = (uint8_t)CAN_PORT_BUS_OFF;
    } else if ((can_id & CAN_ERR_CRTL) != 0u) {
        const uint8_t c = data[1];
        if ((c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0u) {
            bus->state = (uint8_t)CAN_PORT_ERROR_PASSIVE;
        } else if ((c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0u) {
            bus->state = (uint8_t)CAN_PORT_ERROR_WARNING;
        } else if ((c & CAN_ERR_CRTL_ACTIVE) != 0u) {
            bus->state = (uint8_t)CAN_PORT_ERROR_ACTIVE;
        } else {
            /* an overflow report: no state change */
        }
    } else if ((can_id & CAN_ERR_RESTARTED) != 0u) {
        bus->state = (uint8_t)CAN_PORT_ERROR_ACTIVE;
    } else {
        /* another error class: no state change */
    }
    if ((can_id & CAN_ERR_CNT) != 0u) { /* data[6] TEC, data[7] REC */
        bus->tx_err = data[6];
        bus->rx_err = data[7];
    }
}

static int sc_state(void *ctx, can_port_bus_t *bus)
{
    *bus = ((const can_socketcan_t *)ctx)->bus;
    return IWIP_OK;
}

static const can_port_ops_t k_ops = {sc_send, sc_recv, sc_filters, sc_stats, sc_state};

can_port_t can_socketcan_port(can_socketcan_t *s)
{
    can_port_t p = {&k_ops, s};
    return p;
}
