/* semihost.c - ARM semihosting calls used by the PIL image. */
#include "semihost.h"

#define SYS_OPEN 0x01u
#define SYS_CLOSE 0x02u
#define SYS_WRITE 0x05u
#define SYS_READ 0x06u
#define SYS_WRITE0 0x04u
#define SYS_GET_CMDLINE 0x15u
#define SYS_EXIT 0x18u
#define ADP_Stopped_ApplicationExit 0x20026u
#define ADP_Stopped_RunTimeErrorUnknown 0x20023u

static uint32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_write0(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

void sh_exit(int code)
{
    /* on AArch32 the SYS_EXIT parameter is the reason code itself */
    const uint32_t reason = code == 0 ? ADP_Stopped_ApplicationExit
                                      : ADP_Stopped_RunTimeErrorUnknown;
    (void)sh_call(SYS_EXIT, (const void *)reason);
    for (;;) {
        __asm__ volatile("wfi");
    }
}

void sh_hex32(uint32_t v, char *buf9)
{
    static const char hex[] = "0123456789abcdef";
    for (int i = 7; i >= 0; i--) {
        buf9[i] = hex[v & 0xFu];
        v >>= 4;
    }
    buf9[8] = '\0';
}

void sh_put_u32(uint32_t v)
{
    /* decimal by subtracting powers of ten: the Cortex-M0 has no divide
     * instruction, and libgcc's division would cost the firmware image 270 B */
    static const uint32_t k_pow10[] = {1000000000u, 100000000u, 10000000u, 1000000u, 100000u,
                                       10000u, 1000u, 100u, 10u, 1u};
    char b[11];
    unsigned n = 0u;
    uint32_t r = v;
    for (unsigned i = 0u; i < 10u; i++) {
        char d = '0';
        while (r >= k_pow10[i]) {
            r -= k_pow10[i];
            d++;
        }
        if ((d != '0') || (n > 0u) || (i == 9u)) {
            b[n] = d;
            n++;
        }
    }
    b[n] = '\0';
    sh_write0(b);
}

static uint32_t cstrlen(const char *s)
{
    uint32_t n = 0u;
    while (s[n] != '\0') {
        n++;
    }
    return n;
}

int sh_open(const char *path, uint32_t mode)
{
    const uint32_t a[3] = {(uint32_t)(uintptr_t)path, mode, cstrlen(path)};
    return (int)sh_call(SYS_OPEN, a);
}

int sh_close(int fd)
{
    const uint32_t a[1] = {(uint32_t)fd};
    return (int)sh_call(SYS_CLOSE, a);
}

int sh_read(int fd, void *buf, uint32_t len)
{
    const uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    const uint32_t left = sh_call(SYS_READ, a); /* bytes NOT read */
    return left <= len ? (int)(len - left) : -1;
}

int sh_write(int fd, const void *buf, uint32_t len)
{
    const uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    return sh_call(SYS_WRITE, a) == 0u ? 0 : -1; /* returns bytes NOT written */
}

int sh_cmdline(char *buf, uint32_t len)
{
    uint32_t a[2] = {(uint32_t)(uintptr_t)buf, len};
    return sh_call(SYS_GET_CMDLINE, a) == 0u ? 0 : -1;
}
