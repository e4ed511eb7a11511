/* fw_main.c - the firmware image for QEMU (mps2-an386 M4F float, microbit M0
 * fixed): the 5 ms SysTick ISR runs the app's period (fw_stub_period: bus
 * stand-in, app_poll, app_step); main only sleeps. After FW_PERIODS periods
 * it reports over semihosting and exits, to be compared with a host build of
 * the same code (fw_stub_period in a plain loop).
 * The law (float or fixed) and the board clock come from the files the
 * Makefile links: fw_law_*.c and board_*.c. */
#include <stdint.h>

#include "../../config/fw_calib.h"
#include "board.h"
#include "fw_stub.h"
#include "semihost.h"

#ifndef FW_PERIODS
#define FW_PERIODS 600u /* 3 s */
#endif

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static fw_stub_t g_fw;
static volatile uint32_t g_periods;

void SysTick_Handler(void)
{
    if (g_periods < FW_PERIODS) {
        fw_stub_period(&g_fw);
        g_periods = g_periods + 1u;
    }
}

/* "KEY xxxxxxxx" in hex: the decimal printer would cost this image its
 * power-of-ten table and loop (the M0 budget, cross.mk); fw_host prints the same */
static void put(const char *k, uint32_t v)
{
    char hex[9];
    sh_hex32(v, hex);
    sh_write0(k);
    sh_write0(hex);
    sh_write0("\n");
}

int main(void)
{
    law_t law;
    if (fw_law_bind(&law) != 0 || fw_stub_init(&g_fw, &law) != 0) {
        sh_write0("# ERROR: configuration rejected\n");
        sh_exit(1);
    }
    SYST_RVR = (board_cpu_hz / 1000000u) * fw_calib_te_us - 1u; /* the calibration's period */
    SYST_CVR = 0u;
    SYST_CSR = 7u; /* processor clock, interrupt, enable */
    while (g_periods < FW_PERIODS) {
        __asm__ volatile("wfi");
    }
    SYST_CSR = 0u;
    put("periods ", g_periods);
    put("commands ", g_fw.commands);
    put("bad_commands ", g_fw.bad_commands);
    put("state ", (uint32_t)g_fw.app.state);
    put("app_steps ", g_fw.app.n.steps);
    put("crc ", g_fw.crc);
    return 0;
}
