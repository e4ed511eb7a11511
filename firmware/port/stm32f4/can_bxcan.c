/* can_bxcan.c - STM32F4 bxCAN1 driver behind can_port_ops_t; see can_bxcan.h.
 * Register names and sequences: RM0390 / RM0090 "Controller area network
 * (bxCAN)": "Initialization mode", "Filter bank scale and mode
 * configuration", "Transmission handling", "Reception handling", "Error
 * management", "bxCAN interrupts". */
#include "can_bxcan.h"

#include "../../core/iwip_err.h"
#include "stm32f4_regs.h"

/* bounded waits for INAK; the bit needs 11 recessive bits on CAN_RX to clear
 * (RM "Initialization mode"): about 11 us at 1 Mbit/s, far less than this */
#define BXCAN_SPIN 2000000u

static int wait_msr(uint32_t mask, uint32_t want)
{
    for (uint32_t i = 0; i < BXCAN_SPIN; i++) {
        if ((CAN_MSR & mask) == want) {
            return IWIP_OK;
        }
    }
    return IWIP_EIO;
}

static void pins_init(enum bxcan_pins pins)
{
    /* PA11 = CAN1_RX, PA12 = CAN1_TX, or PB8 = CAN1_RX, PB9 = CAN1_TX; AF9,
     * very high speed, pull-up on RX so a missing transceiver reads recessive */
    const uint32_t base = pins == BXCAN_PINS_PB8_PB9 ? GPIOB_BASE : GPIOA_BASE;
    const uint32_t rx = pins == BXCAN_PINS_PB8_PB9 ? 8u : 11u;
    const uint32_t tx = rx + 1u;
    RCC_AHB1ENR |= pins == BXCAN_PINS_PB8_PB9 ? RCC_AHB1ENR_GPIOBEN : RCC_AHB1ENR_GPIOAEN;
    (void)RCC_AHB1ENR; /* read back: the clock is on before the GPIO is touched */
    GPIO_AFRH(base) = (GPIO_AFRH(base) & ~((0xFu << 4u * (rx - 8u)) | (0xFu << 4u * (tx - 8u)))) |
                      (GPIO_AF_CAN1 << 4u * (rx - 8u)) | (GPIO_AF_CAN1 << 4u * (tx - 8u));
    GPIO_OTYPER(base) &= ~((1u << rx) | (1u << tx));
    GPIO_OSPEEDR(base) |= (3u << 2u * rx) | (3u << 2u * tx);
    GPIO_PUPDR(base) = (GPIO_PUPDR(base) & ~((3u << 2u * rx) | (3u << 2u * tx))) | (1u << 2u * rx);
    GPIO_MODER(base) = (GPIO_MODER(base) & ~((3u << 2u * rx) | (3u << 2u * tx))) |
                       (2u << 2u * rx) | (2u << 2u * tx);
}

int can_bxcan_init(can_bxcan_t *c, uint32_t pclk1_hz, uint32_t bitrate, enum bxcan_pins pins,
                   uint8_t rx_prio, uint8_t tx_prio)
{
    bxcan_timing_t t;
    /* 87.5 %: the CiA 301/601-3 recommendation */
    if (bxcan_timing_calc(pclk1_hz, bitrate, 875u, &t) != IWIP_OK) {
        return IWIP_EINVAL;
    }
    const uint32_t primask = irq_save();
    void (*hook)(const can_frame_t *) = c->on_rx_isr;
    c->rx_head = c->rx_tail = 0u;
    c->tx_head = c->tx_tail = 0u;
    c->st.tx_frames = c->st.tx_dropped = c->st.rx_frames = c->st.rx_dropped = 0u;
    c->st.rx_malformed = 0u;
    c->bs.bus_off = c->bs.error_passive = c->bs.error_warning = 0u;
    c->bs.hw_overrun = c->bs.ring_full = c->bs.tx_ok = c->bs.esr = 0u;
    c->timing = t;
    c->on_rx_isr = hook;
    irq_restore(primask);

    /* a retry after a failed init starts from a reset controller */
    RCC_APB1ENR |= RCC_APB1ENR_CAN1EN;
    (void)RCC_APB1ENR;
    RCC_APB1RSTR |= RCC_APB1RSTR_CAN1RST;
    RCC_APB1RSTR &= ~RCC_APB1RSTR_CAN1RST;
    pins_init(pins);

    /* sleep -> initialisation mode */
    CAN_MCR = (CAN_MCR & ~CAN_MCR_SLEEP) | CAN_MCR_INRQ;
    if (wait_msr(CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK) != IWIP_OK) {
        return IWIP_EIO;
    }
    /* automatic bus-off recovery, automatic retransmission, FIFO0 not locked
     * (a 4th frame overwrites the last: FOVR0 counts it), TX in request order;
     * DBF (reset value 1) keeps CAN frozen while a debugger halts the core */
    CAN_MCR = CAN_MCR_INRQ | CAN_MCR_ABOM | CAN_MCR_TXFP | CAN_MCR_DBF;
    /* Bit timing at 1 Mbit/s from APB1 = 42 MHz (see clock.c):
     *   42 MHz / 1 Mbit/s = 42 tq-clocks per bit = BRP x (1 + BS1 + BS2);
     *   BRP 3 -> 14 tq of 71.4 ns; BS1 11, BS2 2 -> sample point
     *   (1 + 11) / 14 = 85.7 % (87.5 % is not reachable with 14 tq; the other
     *   exact splits are 7 tq (85.7 %, BS2 = 1) and 21 tq (81.0 %));
     *   SJW = BS2 = 2 tq. CAN_BTR = 0x011A0002. bxcan_timing_calc() finds this
     *   (test_bxcan_timing.c checks it) and would adapt to another APB1. */
    CAN_BTR = bxcan_timing_btr(&t);

    /* no filter active yet: set_filters() opens the ids the app consumes */
    CAN_FMR |= CAN_FMR_FINIT;
    CAN_FA1R &= ~0x3FFFu; /* CAN1's banks 0..13 (CAN2SB = 14) */
    CAN_FMR &= ~CAN_FMR_FINIT;

    CAN_IER = CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_TMEIE | CAN_IER_EWGIE | CAN_IER_EPVIE |
              CAN_IER_BOFIE | CAN_IER_ERRIE;
    nvic_enable(IRQ_CAN1_RX0, rx_prio);
    nvic_enable(IRQ_CAN1_TX, tx_prio);
    nvic_enable(IRQ_CAN1_SCE, tx_prio);

    /* leave initialisation: needs 11 recessive bits (a powered transceiver
     * on an idle bus) */
    CAN_MCR &= ~CAN_MCR_INRQ;
    return wait_msr(CAN_MSR_INAK, 0u);
}

/* --- RX: producer (RX0 ISR) ------------------------------------------------ */

void can_bxcan_rx0_isr(can_bxcan_t *c)
{
    if (CAN_RF0R & CAN_RF0R_FOVR0) {
        CAN_RF0R = CAN_RF0R_FOVR0; /* rc_w1 */
        c->bs.hw_overrun++;
        c->st.rx_dropped++;
    }
    /* at most the FIFO depth per entry; a 4th frame re-raises the interrupt */
    for (unsigned n = 0; n < 3u && (CAN_RF0R & CAN_RF0R_FMP0_MASK) != 0u; n++) {
        const uint32_t ir = CAN_RI0R;
        const uint32_t dlc = CAN_RDT0R & 0xFu;
        const uint32_t lo = CAN_RDL0R, hi = CAN_RDH0R;
        CAN_RF0R = CAN_RF0R_RFOM0; /* release the output mailbox */
        for (uint32_t i = 0; i < 64u && (CAN_RF0R & CAN_RF0R_RFOM0) != 0u; i++) {
            /* cleared by hardware once FMP0 has been decremented */
        }
        if ((ir & (CAN_IR_IDE | CAN_IR_RTR)) != 0u || dlc > CAN_PORT_MAX_DLC) {
            c->st.rx_malformed++;
            continue;
        }
        const uint32_t head = c->rx_head;
        if (head - c->rx_tail >= BXCAN_RX_RING) {
            c->bs.ring_full++;
            c->st.rx_dropped++;
            continue;
        }
        can_frame_t *f = &c->rx[head & (BXCAN_RX_RING - 1u)];
        f->id = ir >> CAN_IR_STID_SHIFT;
        f->dlc = (uint8_t)dlc;
        for (unsigned i = 0; i < 4u; i++) {
            f->data[i] = (uint8_t)(lo >> (8u * i));
            f->data[4u + i] = (uint8_t)(hi >> (8u * i));
        }
        dmb();              /* the frame is written before it is published */
        c->rx_head = head + 1u;
        if (c->on_rx_isr != 0) {
            c->on_rx_isr(f);
        }
    }
}

/* --- RX: consumer ------------------------------------------------------------ */

static int bx_recv(void *ctx, can_frame_t *f)
{
    can_bxcan_t *c = ctx;
    const uint32_t tail = c->rx_tail;
    if (c->rx_head == tail) {
        return (CAN_ESR & CAN_ESR_BOFF) != 0u ? IWIP_EIO : IWIP_EAGAIN;
    }
    dmb(); /* read the frame only after seeing the head that published it */
    *f = c->rx[tail & (BXCAN_RX_RING - 1u)];
    dmb(); /* the copy is done before the slot is handed back */
    c->rx_tail = tail + 1u;
    c->st.rx_frames++;
    return IWIP_OK;
}

/* --- TX ---------------------------------------------------------------------- */

/* Load f into the free mailbox TSR.CODE names. Interrupts masked by caller. */
static void mailbox_load(can_bxcan_t *c, const can_frame_t *f)
{
    const uint32_t mb = (CAN_TSR & CAN_TSR_CODE_MASK) >> CAN_TSR_CODE_SHIFT;
    uint32_t lo = 0u, hi = 0u;
    for (unsigned i = 0; i < 4u; i++) {
        lo |= (uint32_t)f->data[i] << (8u * i);
        hi |= (uint32_t)f->data[4u + i] << (8u * i);
    }
    CAN_TIR(mb) = (f->id & CAN_PORT_SFF_MASK) << CAN_IR_STID_SHIFT; /* IDE = RTR = 0 */
    CAN_TDTR(mb) = f->dlc;
    CAN_TDLR(mb) = lo;
    CAN_TDHR(mb) = hi;
    CAN_TIR(mb) |= CAN_TIR_TXRQ;
    c->st.tx_frames++;
}

static int bx_send(void *ctx, const can_frame_t *f)
{
    can_bxcan_t *c = ctx;
    if (f->dlc > CAN_PORT_MAX_DLC || f->id > CAN_PORT_SFF_MASK) {
        c->st.tx_dropped++;
        return IWIP_EIO;
    }
    if ((CAN_ESR & CAN_ESR_BOFF) != 0u) {
        c->st.tx_dropped++;
        return IWIP_EIO;
    }
    int rc = IWIP_OK;
    const uint32_t primask = irq_save();
    /* a mailbox only if nothing waits, so frames keep their order */
    if (c->tx_head == c->tx_tail && (CAN_TSR & CAN_TSR_TME_ALL) != 0u) {
        mailbox_load(c, f);
    } else if (c->tx_head - c->tx_tail < BXCAN_TX_QUEUE) {
        c->tx[c->tx_head & (BXCAN_TX_QUEUE - 1u)] = *f;
        c->tx_head++;
    } else {
        c->st.tx_dropped++;
        rc = IWIP_EAGAIN;
    }
    irq_restore(primask);
    return rc;
}

void can_bxcan_tx_isr(can_bxcan_t *c)
{
    const uint32_t primask = irq_save();
    const uint32_t tsr = CAN_TSR;
    for (unsigned mb = 0; mb < 3u; mb++) {
        if ((tsr & CAN_TSR_TXOK(mb)) != 0u) {
            c->bs.tx_ok++;
        }
    }
    CAN_TSR = tsr & CAN_TSR_RQCP_ALL; /* rc_w1: clears RQCPx, TXOKx, ALSTx, TERRx */
    while (c->tx_head != c->tx_tail && (CAN_TSR & CAN_TSR_TME_ALL) != 0u) {
        mailbox_load(c, &c->tx[c->tx_tail & (BXCAN_TX_QUEUE - 1u)]);
        c->tx_tail++;
    }
    irq_restore(primask);
}

/* --- status change and errors -------------------------------------------------- */

void can_bxcan_sce_isr(can_bxcan_t *c)
{
    const uint32_t esr = CAN_ESR;
    const uint32_t rise = esr & ~c->bs.esr;
    if (rise & CAN_ESR_BOFF) {
        c->bs.bus_off++;
    }
    if (rise & CAN_ESR_EPVF) {
        c->bs.error_passive++;
    }
    if (rise & CAN_ESR_EWGF) {
        c->bs.error_warning++;
    }
    c->bs.esr = esr;
    CAN_MSR = CAN_MSR_ERRI; /* rc_w1 */
}

/* --- filters ----------------------------------------------------------------- */

/* 16-bit identifier-list banks, 4 ids each (RM "Filter bank scale and mode
 * configuration"): a 16-bit filter is STID[15:5] RTR[4] IDE[3] EXID[17:15]
 * [2:0], so an id with RTR = IDE = 0 is id << 5 and only standard data frames
 * match. Unused slots repeat the last id. All banks go to FIFO0. */
static int bx_set_filters(void *ctx, const uint32_t *ids, unsigned n)
{
    (void)ctx;
    if (n == 0u || n > 14u * 4u) {
        return IWIP_EINVAL;
    }
    for (unsigned i = 0; i < n; i++) {
        if (ids[i] > CAN_PORT_SFF_MASK) {
            return IWIP_EINVAL;
        }
    }
    const unsigned banks = (n + 3u) / 4u;
    const uint32_t used = (1u << banks) - 1u;
    CAN_FMR |= CAN_FMR_FINIT;
    CAN_FA1R &= ~0x3FFFu;
    CAN_FM1R = (CAN_FM1R & ~0x3FFFu) | used; /* list mode */
    CAN_FS1R &= ~0x3FFFu;                    /* dual 16-bit scale */
    CAN_FFA1R &= ~0x3FFFu;                   /* FIFO0 */
    for (unsigned b = 0; b < banks; b++) {
        uint32_t v[4];
        for (unsigned k = 0; k < 4u; k++) {
            const unsigned i = 4u * b + k;
            v[k] = (ids[i < n ? i : n - 1u] & CAN_PORT_SFF_MASK) << 5;
        }
        CAN_FR1(b) = v[0] | (v[1] << 16);
        CAN_FR2(b) = v[2] | (v[3] << 16);
    }
    CAN_FA1R |= used;
    CAN_FMR &= ~CAN_FMR_FINIT;
    return IWIP_OK;
}

static void bx_get_stats(void *ctx, can_port_stats_t *st)
{
    const can_bxcan_t *c = ctx;
    st->tx_frames = c->st.tx_frames;
    st->tx_dropped = c->st.tx_dropped;
    st->rx_frames = c->st.rx_frames;
    st->rx_dropped = c->st.rx_dropped;
    st->rx_malformed = c->st.rx_malformed;
}

/* ESR (RM "Error management"): BOFF, EPVF, EWGF, TEC [23:16], REC [31:24] */
static int bx_get_state(void *ctx, can_port_bus_t *bus)
{
    (void)ctx;
    const uint32_t esr = CAN_ESR;
    uint8_t st = (uint8_t)CAN_PORT_ERROR_ACTIVE;
    if ((esr & CAN_ESR_BOFF) != 0u) {
        st = (uint8_t)CAN_PORT_BUS_OFF;
    } else if ((esr & CAN_ESR_EPVF) != 0u) {
        st = (uint8_t)CAN_PORT_ERROR_PASSIVE;
    } else if ((esr & CAN_ESR_EWGF) != 0u) {
        st = (uint8_t)CAN_PORT_ERROR_WARNING;
    } else {
        /* error-active */
    }
    const uint32_t tec = CAN_ESR_TEC(esr);
    const uint32_t rec = CAN_ESR_REC(esr);
    bus->state = st;
    bus->tx_err = (uint8_t)tec;
    bus->rx_err = (uint8_t)rec;
    return IWIP_OK;
}

static const can_port_ops_t k_ops = {bx_send, bx_recv, bx_set_filters, bx_get_stats,
                                     bx_get_state};

can_port_t can_bxcan_port(can_bxcan_t *c)
{
    const can_port_t p = {&k_ops, c};
    return p;
}
