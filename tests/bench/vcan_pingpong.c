/* vcan_pingpong.c - raw SocketCAN round trip between two processes, the
 * yardstick for the SIL step time. One 8-byte frame each way.
 *   vcan_pingpong pong IFACE        echo 0x7A0 as 0x7A1 until 0x7A2 arrives
 *   vcan_pingpong ping IFACE N      N round trips; prints the mean in us */
#define _GNU_SOURCE
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

static int open_can(const char *ifname, canid_t want)
{
    int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    strncpy(ifr.ifr_name, ifname, sizeof ifr.ifr_name - 1);
    if (s < 0 || ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        perror("vcan_pingpong: socket");
        exit(3);
    }
    struct timeval tmo = {2, 0}; /* never hang: a lost frame ends the run */
    setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tmo, sizeof tmo);
    struct can_filter f[2] = {{want, CAN_SFF_MASK}, {0x7A2, CAN_SFF_MASK}};
    setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, f, sizeof f);
    struct sockaddr_can a = {.can_family = AF_CAN, .can_ifindex = ifr.ifr_ifindex};
    if (bind(s, (struct sockaddr *)&a, sizeof a) < 0) {
        perror("vcan_pingpong: bind");
        exit(3);
    }
    return s;
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: vcan_pingpong pong IFACE | ping IFACE N\n");
        return 2;
    }
    struct can_frame f;
    if (strcmp(argv[1], "pong") == 0) {
        int s = open_can(argv[2], 0x7A0);
        for (;;) {
            const ssize_t r = read(s, &f, sizeof f);
            if (r < 0) {
                continue; /* timeout while idle: keep waiting */
            }
            if (r != (ssize_t)sizeof f || f.can_id == 0x7A2) {
                break;
            }
            f.can_id = 0x7A1;
            if (write(s, &f, sizeof f) != (ssize_t)sizeof f) {
                return 3;
            }
        }
        return 0;
    }
    const long n = argc > 3 ? atol(argv[3]) : 2000;
    int s = open_can(argv[2], 0x7A1);
    memset(&f, 0, sizeof f);
    f.can_dlc = 8;
    /* warm-up, and wait for the pong process to be there */
    for (int i = 0; i < 50; i++) {
        f.can_id = 0x7A0;
        if (write(s, &f, sizeof f) != (ssize_t)sizeof f || read(s, &f, sizeof f) < 0) {
            return 3;
        }
    }
    const double t0 = now();
    for (long i = 0; i < n; i++) {
        f.can_id = 0x7A0;
        memcpy(f.data, &i, sizeof i);
        if (write(s, &f, sizeof f) != (ssize_t)sizeof f || read(s, &f, sizeof f) < 0) {
            return 3;
        }
    }
    const double rtt = (now() - t0) / (double)n;
    f.can_id = 0x7A2;
    (void)write(s, &f, sizeof f);
    printf("%.3f\n", rtt * 1e6);
    return 0;
}
