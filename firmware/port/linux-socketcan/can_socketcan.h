/* can_socketcan.h - the CAN port on Linux SocketCAN (raw AF_CAN socket).
 *
 * As can-utils' candump does: a raw socket bound to one interface, kernel
 * filters for the ids we consume, every read checked against CAN_MTU, and
 * SO_RXQ_OVFL to count frames the kernel dropped before we read them.
 * Non-blocking; callers that want to sleep poll() the fd.
 * The bus state (get_state) comes from the kernel's error frames
 * (CAN_RAW_ERR_FILTER: CAN_ERR_BUSOFF, CAN_ERR_CRTL, CAN_ERR_RESTARTED): a
 * bus-off frame is bus-off, a controller frame's passive / warning / active
 * bits the state, a restart error-active; the counters when the frame has
 * them (CAN_ERR_CNT). Error frames are not data: recv skips them (they are
 * counted in err_frames). A vcan never sends one: error-active. */
#ifndef CAN_SOCKETCAN_H
#define CAN_SOCKETCAN_H

#include "../../hal/can_port.h"

typedef struct {
    int fd;
    can_port_stats_t st;
    uint32_t ovfl_last; /* kernel's cumulative drop count at the last read */
    can_port_bus_t bus; /* the state the last error frame gave */
    uint32_t err_frames; /* error frames received */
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
/* The bus state an error frame (can_id with CAN_ERR_FLAG, 8 data bytes, as in
 * linux/can/error.h) gives, from the current one. */
void can_socketcan_err_state(can_port_bus_t *bus, uint32_t can_id, const uint8_t data[8]);

#endif /* CAN_SOCKETCAN_H */
