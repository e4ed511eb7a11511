/* pil_main.c - processor-in-the-loop image (QEMU mps2-an386 Cortex-M4F, or
 * microbit Cortex-M0): replay a PIL vector recorded by `mil --pil-vec` through
 * the law and core linked into this image, and write one record per step.
 *
 *   qemu-system-arm -M <board> -icount shift=0 -kernel pil_<...>.elf \
 *       -semihosting-config enable=on,target=native,arg=pil,arg=VEC,arg=OUT
 *
 * VEC is read and OUT written on the host through semihosting (SYS_OPEN,
 * SYS_READ, SYS_WRITE), in blocks, so RAM stays small; the same replay loop
 * (pil_run.c) built for the host is the reference, and the two OUT files
 * must be identical.
 *
 * Cost: SysTick runs free on the processor clock (no interrupt) and is read
 * just before and after each law step. Under "-icount shift=0" QEMU advances
 * the virtual clock 1 ns per instruction, so instructions = ticks * (1e9 /
 * f_SysTick); the factor is measured on a known 2-instruction loop first.
 * Reported: mean and maximum instructions per step (the read pair's own cost
 * subtracted). These are QEMU instruction counts, not cycles of silicon. */
#include <stdint.h>

#include "pil_run.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

typedef struct {
    int in, out;
    uint32_t t_begin;
    uint64_t ticks;     /* sum over steps */
    uint32_t max_ticks; /* worst step */
    uint32_t n;
} pil_io_t;

static int rd(void *ctx, uint32_t *w, unsigned n)
{
    const pil_io_t *io = ctx;
    const int got = sh_read(io->in, w, 4u * n);
    return got < 0 ? -1 : got / 4;
}

static int wr(void *ctx, const uint32_t *w, unsigned n)
{
    const pil_io_t *io = ctx;
    return sh_write(io->out, w, 4u * n);
}

static void tick(void *ctx, int begin)
{
    pil_io_t *io = ctx;
    const uint32_t now = SYST_CVR;
    if (begin) {
        io->t_begin = now;
        return;
    }
    const uint32_t dt = (io->t_begin - now) & 0x00FFFFFFu; /* 24-bit down-counter */
    io->ticks += dt;
    io->max_ticks = dt > io->max_ticks ? dt : io->max_ticks;
    io->n++;
}

/* exactly 2 instructions per iteration (subs + bne) */
static __attribute__((noinline)) void spin2(uint32_t n)
{
    __asm__ volatile(".syntax unified\n"
                     "1: subs %0, %0, #1\n\t"
                     "bne 1b"
                     : "+r"(n)
                     :
                     : "cc");
}

static void put_kv(const char *k, uint32_t v)
{
    sh_write0(k);
    sh_put_u32(v);
    sh_write0("\n");
}

static void fail(const char *msg)
{
    sh_write0("# ERROR: ");
    sh_write0(msg);
    sh_write0("\n");
    sh_exit(1);
}

/* split "pil VEC OUT" in place */
static int args(char *s, char **vec, char **out)
{
    char *f[3] = {0, 0, 0};
    unsigned n = 0;
    while (*s != '\0' && n < 3u) {
        while (*s == ' ') {
            *s++ = '\0';
        }
        if (*s == '\0') {
            break;
        }
        f[n++] = s;
        while (*s != '\0' && *s != ' ') {
            s++;
        }
    }
    *vec = f[1];
    *out = f[2];
    return (n == 3u && *s == '\0') ? 0 : -1;
}

int main(void)
{
    static char cmd[512];
    static pil_io_t io;
    char *vec, *out;
    if (sh_cmdline(cmd, sizeof cmd) != 0 || args(cmd, &vec, &out) != 0) {
        fail("usage: -semihosting-config ...,arg=pil,arg=VECTOR,arg=RESULT");
    }
    io.in = sh_open(vec, SH_RB);
    if (io.in < 0) {
        fail("cannot open the vector");
    }
    io.out = sh_open(out, SH_WB);
    if (io.out < 0) {
        fail("cannot create the result file");
    }

    SYST_CSR = 0u;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* processor clock, enabled, no interrupt */
    while (SYST_CVR == 0u) {
        /* wait for the first reload */
    }
    uint32_t t0 = SYST_CVR;
    spin2(500000u); /* 1e6 instructions */
    const uint32_t cal = (t0 - SYST_CVR) & 0x00FFFFFFu;
    /* the bracket's own cost: 64 empty brackets */
    for (unsigned i = 0; i < 64u; i++) {
        tick(&io, 1);
        tick(&io, 0);
    }
    const uint64_t empty = io.ticks; /* over 64 */
    io.ticks = 0u;
    io.max_ticks = 0u;
    io.n = 0u;

    pil_stats_t st;
    const int rc = pil_run(rd, wr, tick, &io, &st);
    SYST_CSR = 0u;
    (void)sh_close(io.in);
    if (sh_close(io.out) != 0 || rc != PIL_OK) {
        fail(rc != PIL_OK ? pil_strerror(rc) : "closing the result file failed");
    }
    if (st.steps == 0u || cal == 0u) {
        fail("no steps");
    }
    /* instructions = ticks * 1e6 / cal; minus the bracket cost */
    const uint64_t per_step_x1000 =
        ((io.ticks * 1000000000ull) / cal - (empty * 1000000000ull / cal) * st.steps / 64u) /
        st.steps;
    put_kv("# steps ", st.steps);
    put_kv("# resets ", st.resets);
    put_kv("# calib_ticks_per_1e6_instr ", cal);
    put_kv("# instr_per_step_x1000 ", (uint32_t)per_step_x1000);
    put_kv("# instr_per_step ", (uint32_t)((per_step_x1000 + 500u) / 1000u));
    put_kv("# max_instr_step ", (uint32_t)(((uint64_t)io.max_ticks * 1000000u) / cal));
    return 0;
}
