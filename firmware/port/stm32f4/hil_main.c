/* hil_main.c - the IWIP firmware on an STM32F446 (NUCLEO-F446RE) with bxCAN1.
 *
 * The same app as every other port (firmware/app); only the scheduler is
 * this file's, and it follows firmware/port/linux-socketcan/fw_main.c:
 *
 * Real time (default build, iwip-fw.elf): SysTick interrupts every 5 ms
 *   (HCLK 168 MHz, reload 840000 - 1) and its handler is the control
 *   period: drain the RX ring through app_rx (app_poll), then app_step. The
 *   period is disciplined by the bus SYNC as fw_main's timerfd is: the CAN RX0
 *   ISR, on a SYNC, re-arms SysTick to fire Te/2 later; without SYNCs it
 *   free-runs at Te. Use iwip-sim --mode realtime.
 * Lockstep (-DSTM32_LOCKSTEP, iwip-fw-lockstep.elf): one app_step per SYNC
 *   frame, as fw_main's lockstep: the RX0 ISR pends PendSV on a SYNC, PendSV
 *   drains the ring through app_rx and steps after each SYNC. Until the first
 *   SYNC a pre-operational heartbeat goes out every 100 ms (SysTick), so
 *   iwip-sim (lockstep, the default) sees the firmware and starts.
 *
 * Contexts and priorities (0 = highest; 4 bits): CAN1_RX0 1 (producer of the
 * lock-free ring, never touches app state); CAN1_TX, CAN1_SCE 2; the step
 * context (SysTick 2 in real time, PendSV and SysTick 3 in lockstep) is the
 * only one that touches app state, so app_rx and app_step never race.
 * No malloc, no stdio. Calibration: fw_calib_* (generated from a calibration file, fw_calib.h).
 *
 * LD2 (PA5): off/slow blink (1 Hz) INIT, fast (4 Hz) WARMUP/RUN, on FAULT;
 * a 10 Hz flicker while bxCAN cannot start (no transceiver / bus not idle). */
#include <stdint.h>

#include "../../app/app.h"
#include "../../core/iwip_err.h"
#include "../../protocol/iwip_msg.h"
#include "can_bxcan.h"
#include "clock.h"
#include "../../config/fw_calib.h"
#include "stm32f4_regs.h"
#include "../../app/law_f32.h"

#ifndef STM32_CAN_PINS
#define STM32_CAN_PINS BXCAN_PINS_PA11_PA12 /* or BXCAN_PINS_PB8_PB9 */
#endif
#define CAN_BITRATE 1000000u
/* HCLK cycles per microsecond; the calibration's period is
 * TICKS_PER_US * fw_calib_te_us (5 ms: 840000), which must fit SysTick's 24 bits */
#define TICKS_PER_US ((uint32_t)CLOCK_HCLK_HZ / 1000000u)
#define TE_TICKS (TICKS_PER_US * fw_calib_te_us)
#define PRIO_CAN_RX 1u
#define PRIO_CAN_TX 2u
#ifdef STM32_LOCKSTEP
#define PRIO_STEP 3u
#else
#define PRIO_STEP 2u
#endif
#define SCB_ICSR_PENDSTCLR (1u << 25)
#define LED_PIN 5u /* NUCLEO-64 LD2 on PA5 */

static can_bxcan_t g_can;
static app_t g_app;
static ctrl_f32_t g_ctrl; /* the float core's state, behind the app's law */
static uint32_t g_ticks;
static volatile uint8_t g_rephased;

/* Which build this is, for a debugger or `strings` on the ELF. */
__attribute__((used)) const char g_build_info[] =
#ifdef STM32_LOCKSTEP
    "iwip-fw stm32f446 lockstep";
#else
    "iwip-fw stm32f446 realtime";
#endif

static void led_init(void)
{
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    (void)RCC_AHB1ENR;
    GPIO_MODER(GPIOA_BASE) = (GPIO_MODER(GPIOA_BASE) & ~(3u << 2u * LED_PIN)) |
                             (1u << 2u * LED_PIN);
}

static void led_set(int on)
{
    GPIO_BSRR(GPIOA_BASE) = on ? 1u << LED_PIN : 1u << (LED_PIN + 16u);
}

static void led_update(void)
{
    uint32_t half; /* half period in 5 ms ticks; 0 = steady on */
    switch (g_app.state) {
    case APP_FAULT: half = 0u; break;
    case APP_WARMUP:
    case APP_RUN: half = 25u; break;
    default: half = 100u; break;
    }
    led_set(half == 0u ? 1 : (int)((g_ticks / half) & 1u));
}

static void spin_ms(uint32_t ms)
{
    /* about 4 cycles per iteration; only for the start-up retry blink */
    for (volatile uint32_t i = 0; i < ms * (CLOCK_HCLK_HZ / 4000u); i++) {
    }
}

static void systick_start(void)
{
    SCB_SHPR_SYSTICK = NVIC_PRIO(PRIO_STEP);
    SCB_SHPR_PENDSV = NVIC_PRIO(3u);
    SYST_RVR = TE_TICKS - 1u;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
}

#ifdef STM32_LOCKSTEP

/* RX0 ISR context: a SYNC asks for a step */
static void on_rx(const can_frame_t *f)
{
    if (f->id == IWIP_SYNC_FRAME_ID) {
        SCB_ICSR = SCB_ICSR_PENDSVSET;
    }
}

/* the schedule watchdog (as iwip-fw's --sync-timeout): SysTick ticks since
 * the last SYNC once one has been seen; at 200 (1 s at 5 ms) PendSV runs
 * app_watchdog, the SCHEDULE fault, once per silence */
static volatile uint32_t g_sync_age;
static volatile uint8_t g_wd_request;

/* PendSV, the lowest priority: the frames and the steps. At most
 * APP_RX_MAX_PER_PERIOD + 1 frames per call, then PendSV is pended again, so
 * that a flood cannot hold it for ever (the app counts it: BUS_FLOOD) */
void PendSV_Handler(void)
{
    can_frame_t f;
    unsigned budget = APP_RX_MAX_PER_PERIOD + 1u;
    if (g_wd_request != 0u) {
        g_wd_request = 0u;
        app_watchdog(&g_app);
    }
    while ((budget > 0u) && (can_port_recv(&g_app.port, &f) == IWIP_OK)) {
        budget--;
        if (app_rx(&g_app, &f) == APP_RX_SYNC) {
            g_sync_age = 0u;
            app_step(&g_app);
        }
    }
    if (budget == 0u) {
        SCB_ICSR = SCB_ICSR_PENDSVSET;
    }
}

void SysTick_Handler(void)
{
    const uint32_t sync_ticks = 200u;
    g_ticks++;
    if ((g_app.have_sync != 0u) && (g_sync_age < UINT32_MAX)) {
        g_sync_age++;
        if (g_sync_age == sync_ticks) {
            g_wd_request = 1u;
            SCB_ICSR = SCB_ICSR_PENDSVSET;
        }
    }
    if (!g_app.have_sync && g_ticks % 20u == 0u) {
        /* waiting for the simulator: announce ourselves, as fw_main does */
        can_frame_t f;
        msg_heartbeat_pack(&f, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_PREOPERATIONAL);
        (void)can_port_send(&g_app.port, &f);
    }
    led_update();
}

#else /* real time */

/* RX0 ISR context (priority above the step): a SYNC re-phases the period so
 * the next step runs Te/2 after it; SysTick_Handler restores the full period.
 * A tick already pending is dropped: one step per SYNC. Only the first SYNC
 * of a period, and only one at least Te/2 after the last step, re-phases:
 * SYNCs faster than that (a storm) cannot keep pushing the step away (issue
 * 14: as iwip-fw's real-time loop). */
static void on_rx(const can_frame_t *f)
{
    const uint32_t since_step = (TE_TICKS - 1u) - SYST_CVR; /* in a full period */
    if ((f->id == IWIP_SYNC_FRAME_ID) && (f->dlc == IWIP_SYNC_LENGTH) && (g_rephased == 0u) &&
        (SYST_RVR == (TE_TICKS - 1u)) && (since_step >= (TE_TICKS / 2u))) {
        SYST_RVR = TE_TICKS / 2u - 1u;
        SYST_CVR = 0u; /* reload from RVR on the next clock */
        SCB_ICSR = SCB_ICSR_PENDSTCLR;
        g_rephased = 1u;
    }
}

void SysTick_Handler(void)
{
    const uint32_t pm = irq_save();
    if (g_rephased) {
        SYST_RVR = TE_TICKS - 1u;
        SYST_CVR = 0u;
        g_rephased = 0u;
    }
    irq_restore(pm);
    g_ticks++;
    (void)app_poll(&g_app);
    app_step(&g_app);
    led_update();
}

#endif

void CAN1_RX0_IRQHandler(void)
{
    can_bxcan_rx0_isr(&g_can);
}

void CAN1_TX_IRQHandler(void)
{
    can_bxcan_tx_isr(&g_can);
}

void CAN1_SCE_IRQHandler(void)
{
    can_bxcan_sce_isr(&g_can);
}

int main(void)
{
    led_init();
    g_can.on_rx_isr = on_rx;
    /* bxCAN leaves initialisation only on an idle bus with a powered
     * transceiver: retry until it does */
    while (can_bxcan_init(&g_can, CLOCK_PCLK1_HZ, CAN_BITRATE, STM32_CAN_PINS, PRIO_CAN_RX,
                          PRIO_CAN_TX) != (int)IWIP_OK) {
        for (unsigned i = 0; i < 10u; i++) {
            led_set((int)(i & 1u));
            spin_ms(50u);
        }
    }
    const can_port_t port = can_bxcan_port(&g_can);

    law_t law;
    const int law_rc = law_f32_init(&law, &g_ctrl, &fw_calib_law_f32);
    /* SysTick's reload is 24 bits: at 168 MHz a period of at most 99.8 ms */
    const uint32_t te_us_max = 0xFFFFFFu / TICKS_PER_US;
    uint8_t period_ok = 0u;
    if ((fw_calib_te_us > 0u) && (fw_calib_te_us <= te_us_max)) {
        period_ok = 1u;
    }
    if ((period_ok == 0u) || (law_rc != (int)IWIP_OK) ||
        (app_init(&g_app, &fw_calib_app, law, port) != (int)IWIP_OK)) {
        /* the generator already checked the calibration on the host; only a
         * period SysTick cannot count ends here: LED steady, no torque */
        led_set(1);
        for (;;) {
            __asm__ volatile("wfi");
        }
    }
    /* only now: the app is ready for what the filters let in */
    const uint32_t *ids;
    const unsigned nids = app_rx_ids(&ids);
    if (can_port_set_filters(&port, ids, nids) != (int)IWIP_OK) {
        /* the app's ids are fixed: only a broken build ends here (LED steady) */
        led_set(1);
        for (;;) {
            __asm__ volatile("wfi");
        }
    }

    systick_start();
    for (;;) {
        __asm__ volatile("wfi");
    }
}
