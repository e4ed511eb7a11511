/* pil_main.c - processor-in-the-loop image for QEMU mps2-an386 (Cortex-M4F).
 *
 * Default build: 
 *   1. PIL: PIL_N calls of ctrl_f32_step() on the pil_case.h input; each
 *      returned C2 is printed as the 8 hex digits of its IEEE-754 bits, one
 *      per line (tests/pil/host_ref.c prints the same on the host).
 *   2. Timing (lines starting with '#'): SysTick as a free-running 24-bit
 *      down-counter on the processor clock (no interrupt), read before and
 *      after PIL_BENCH_N steps. Under "-icount shift=0" QEMU advances the
 *      virtual clock 1 ns per instruction and SysTick ticks every 40 ns
 *      (25 MHz), so instructions = ticks * 40, +-40 per measurement. A known
 *      2-instruction loop is timed first to check that factor. This is an
 *      instruction count of the emulation, not a cycle count of silicon.
 * -DPIL_SYSTICK build: SysTick interrupts every 5 ms (reload 125000-1 at
 *   25 MHz) and SysTick_Handler runs the control step, as the real ISR would;
 *   main sleeps in WFI, then prints the stored C2 lines (same format), so the
 *   ISR-driven image is checked against the same host reference. */
#include <stdint.h>
#include <string.h>

#include "ctrl_f32.h"
#include "pil_case.h"
#include "semihost.h"

#ifndef PIL_N
#define PIL_N 6000u
#endif
#ifndef PIL_BENCH_N
#define PIL_BENCH_N 1000u
#endif

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2) /* processor clock */

#define CPU_HZ 25000000u
#define TICK_RELOAD (CPU_HZ / 200u - 1u) /* 5 ms: 125000 - 1 */

static ctrl_f32_t g_ctrl;
static float g_in[PIL_IN_LEN];

static void put_c2(float c2)
{
    uint32_t bits;
    char line[10];
    memcpy(&bits, &c2, sizeof bits);
    sh_hex32(bits, line);
    line[8] = '\n';
    line[9] = '\0';
    sh_write0(line);
}

static void fail(const char *msg)
{
    sh_write0("# ERROR: ");
    sh_write0(msg);
    sh_write0("\n");
    sh_exit(1);
}

#ifdef PIL_SYSTICK

static float g_c2[PIL_N];
static volatile uint32_t g_k;

void SysTick_Handler(void)
{
    const uint32_t k = g_k;
    if (k < PIL_N) {
        g_c2[k] = ctrl_f32_step(&g_ctrl, g_in[k % PIL_IN_LEN]);
        g_k = k + 1u;
    }
}

int main(void)
{
    pil_case_input(g_in);
    if (pil_case_init(&g_ctrl) != 0) {
        fail("ctrl_f32_init");
    }
    g_k = 0u;
    SYST_RVR = TICK_RELOAD;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
    while (g_k < PIL_N) {
        __asm__ volatile("wfi");
    }
    SYST_CSR = 0u;
    for (uint32_t i = 0; i < PIL_N; i++) {
        put_c2(g_c2[i]);
    }
    sh_write0("# systick: steps run in SysTick_Handler every 5 ms\n");
    return 0;
}

#else /* direct loop + timing */

static void systick_free_run(void)
{
    SYST_CSR = 0u;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u; /* any write clears; counter reloads on enable */
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_ENABLE;
    while (SYST_CVR == 0u) {
        /* wait for the first reload to 0xFFFFFF */
    }
}

/* elapsed ticks of the 24-bit down-counter between two reads (< 2^24) */
static uint32_t ticks_between(uint32_t before, uint32_t after)
{
    return (before - after) & 0x00FFFFFFu;
}

/* exactly 2 instructions per iteration (subs + bne) */
static __attribute__((noinline)) void spin2(uint32_t n)
{
    __asm__ volatile("1: subs %0, %0, #1\n\t"
                     "bne 1b"
                     : "+r"(n)
                     :
                     : "cc");
}

static void put_kv(const char *k, uint32_t v, const char *unit)
{
    sh_write0(k);
    sh_put_u32(v);
    sh_write0(unit);
}

int main(void)
{
    pil_case_input(g_in);
    if (pil_case_init(&g_ctrl) != 0) {
        fail("ctrl_f32_init");
    }
    for (uint32_t i = 0; i < PIL_N; i++) {
        put_c2(ctrl_f32_step(&g_ctrl, g_in[i % PIL_IN_LEN]));
    }

    /* timing: fresh controller, same input, no output inside the window */
    if (pil_case_init(&g_ctrl) != 0) {
        fail("ctrl_f32_init");
    }
    systick_free_run();
    uint32_t t0 = SYST_CVR;
    uint32_t t1 = SYST_CVR;
    const uint32_t overhead = ticks_between(t0, t1);
    t0 = SYST_CVR;
    spin2(500000u); /* 1e6 instructions */
    t1 = SYST_CVR;
    const uint32_t cal = ticks_between(t0, t1);

    volatile float sink = 0.0f;
    t0 = SYST_CVR;
    for (uint32_t i = 0; i < PIL_BENCH_N; i++) {
        sink = ctrl_f32_step(&g_ctrl, g_in[i % PIL_IN_LEN]);
    }
    t1 = SYST_CVR;
    (void)sink;
    const uint32_t ticks = ticks_between(t0, t1);
    SYST_CSR = 0u;

    put_kv("# systick_read_overhead_ticks ", overhead, "\n");
    put_kv("# calib_ticks_per_1e6_instr ", cal, "\n");
    put_kv("# bench_steps ", PIL_BENCH_N, "\n");
    put_kv("# bench_ticks ", ticks, "\n");
    /* 40 instructions per tick under -icount shift=0 (see calib line) */
    put_kv("# instr_per_step ", (ticks * 40u + PIL_BENCH_N / 2u) / PIL_BENCH_N, "\n");
    return 0;
}

#endif
