/* semihost.h - ARM semihosting (BKPT 0xAB) for QEMU: print and exit. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdint.h>

/* SYS_WRITE0: print a NUL-terminated string on the host's stdout. */
void sh_write0(const char *s);

/* SYS_EXIT with ADP_Stopped_ApplicationExit; QEMU exits with status code
 * (AArch32 semihosting cannot pass a code: QEMU reports 0 for
 * ApplicationExit and 1 for any other reason, so code != 0 is sent as
 * ADP_Stopped_RunTimeErrorUnknown). */
void sh_exit(int code) __attribute__((noreturn));

/* helpers on top of write0 */
void sh_hex32(uint32_t v, char *buf9); /* 8 hex digits + NUL into buf9 */
void sh_put_u32(uint32_t v);          /* decimal, no newline */

#endif /* SEMIHOST_H */
