/* can_socketcan.h - the CAN port on Linux SocketCAN (raw AF_CAN socket).
 *
 * As can-utils' candump does: a raw socket bound to one interface, kernel
 * filters for the ids we consume, every read checked against CAN_MTU, and
 * SO_RXQ_OVFL to count frames the kernel dropped before we read them.
 * Non-blocking; callers that want to sleep poll() the fd. */
#ifndef CAN_SOCKETCAN_H
#define CAN_SOCKETCAN_H

#include "../../hal/can_port.h"

typedef struct {
    int fd;
    can_port_stats_t st;
    uint32_t ovfl_last; /* kernel's cumulative drop count at the last read */
    int last_errno;
    char ifname[16];    /* the interface asked for (IFNAMSIZ), for the messages */
    char msg[192];      /* can_socketcan_strerror's text */
} can_socketcan_t;

/* Open and bind a raw socket on ifname.
 * @retval 0
 * @retval IWIP_EIO with s->last_errno set (EAFNOSUPPORT: no SocketCAN in this
 *         kernel; ENODEV: no such interface). can_socketcan_strerror() says which. */
int can_socketcan_open(can_socketcan_t *s, const char *ifname);
void can_socketcan_close(can_socketcan_t *s);
/* The last error in one line, naming the interface where it helps. */
const char *can_socketcan_strerror(can_socketcan_t *s);
can_port_t can_socketcan_port(can_socketcan_t *s);

#endif /* CAN_SOCKETCAN_H */
