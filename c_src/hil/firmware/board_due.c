/* board_due.c - Arduino Due (SAM3X8E, Cortex-M3): 12 MHz crystal and PLLA to
 * an 84 MHz core clock (flash at 4 wait states, as at this clock it needs),
 * the chip's watchdog (on after reset) off, and the link on the UART that the
 * board's programming port (the ATmega16U2 USB bridge) is wired to: PA8 URXD,
 * PA9 UTXD, 8N1 at FW_BAUD, received bytes buffered by its interrupt.
 * Register addresses and bits: SAM3X/A datasheet, sections PMC, EEFC, WDT,
 * PIO and UART; the cycle counter: ARMv7-M's DWT. There is no console: debug
 * text is dropped. */
#include "board.h"

#define REG(a)     (*(volatile uint32_t *)(a))
#define EEFC0_FMR  REG(0x400E0A00u)
#define EEFC1_FMR  REG(0x400E0C00u)
#define WDT_MR     REG(0x400E1A54u)
#define PMC_PCER0  REG(0x400E0610u)
#define CKGR_MOR   REG(0x400E0620u)
#define CKGR_PLLAR REG(0x400E0628u)
#define PMC_MCKR   REG(0x400E0630u)
#define PMC_SR     REG(0x400E0668u)
#define PIOA_PDR   REG(0x400E0E04u)
#define PIOA_ABSR  REG(0x400E0E70u)
#define PIOA_PUER  REG(0x400E0E64u)
#define UART_CR    REG(0x400E0800u)
#define UART_MR    REG(0x400E0804u)
#define UART_IER   REG(0x400E0808u)
#define UART_SR    REG(0x400E0814u)
#define UART_RHR   REG(0x400E0818u)
#define UART_THR   REG(0x400E081Cu)
#define UART_BRGR  REG(0x400E0820u)
#define NVIC_ISER0 REG(0xE000E100u)
#define DEMCR      REG(0xE000EDFCu)
#define DWT_CTRL   REG(0xE0001000u)
#define DWT_CYCCNT REG(0xE0001004u)

#define ID_UART       8u /* peripheral id and IRQ number */
#define MOR_KEY       (0x37u << 16)
#define MOR_MOSCXTEN  (1u << 0)
#define MOR_MOSCRCEN  (1u << 3)
#define MOR_MOSCSEL   (1u << 24)
#define SR_MOSCXTS    (1u << 0)
#define SR_LOCKA      (1u << 1)
#define SR_MCKRDY     (1u << 3)
#define SR_MOSCSELS   (1u << 16)
#define MCKR_CSS_MAIN 1u
#define MCKR_CSS_PLLA 2u
#define MCKR_PRES_2   (1u << 4)

#ifndef FW_BAUD
#define FW_BAUD 115200
#endif

const char board_name[] = "arduino-due";
const uint32_t board_cpu_hz = 84000000u;

static volatile uint8_t rx_ring[2048];
static volatile uint32_t rx_head, rx_tail; /* written by the interrupt / by board_uart_getc */

static void wait(uint32_t bits) {
    while ((PMC_SR & bits) != bits) {
    }
}

static void clock_84mhz(void) {
    EEFC0_FMR = 4u << 8; /* FWS = 4: 5 cycles per flash access */
    EEFC1_FMR = 4u << 8;
    CKGR_MOR =
        MOR_KEY | (8u << 8) | MOR_MOSCRCEN | MOR_MOSCXTEN; /* crystal, start-up 8 x 8 slow clocks */
    wait(SR_MOSCXTS);
    CKGR_MOR = MOR_KEY | (8u << 8) | MOR_MOSCRCEN | MOR_MOSCXTEN | MOR_MOSCSEL;
    wait(SR_MOSCSELS);
    PMC_MCKR = (PMC_MCKR & ~3u) | MCKR_CSS_MAIN;
    wait(SR_MCKRDY);
    CKGR_PLLAR = (1u << 29) | (13u << 16) | (0x3fu << 8) | 1u; /* 12 MHz x (13 + 1) / 1 = 168 MHz */
    wait(SR_LOCKA);
    PMC_MCKR = MCKR_PRES_2 | MCKR_CSS_MAIN;
    wait(SR_MCKRDY);
    PMC_MCKR = MCKR_PRES_2 | MCKR_CSS_PLLA; /* 168 / 2 = 84 MHz */
    wait(SR_MCKRDY);
}

void board_init(void) {
    WDT_MR = 1u << 15; /* WDDIS: the chip's watchdog would reset us after 16 s */
    clock_84mhz();
    PMC_PCER0 = 1u << ID_UART;
    PIOA_PDR = (1u << 8) | (1u << 9); /* PA8, PA9 to their peripheral A: the UART */
    PIOA_ABSR &= ~((1u << 8) | (1u << 9));
    PIOA_PUER = 1u << 8;
    UART_CR = (1u << 2) | (1u << 3) | (1u << 5) | (1u << 7); /* reset and disable RX, TX */
    UART_MR = 4u << 9;                                       /* no parity, normal mode */
    UART_BRGR =
        (board_cpu_hz + 8u * FW_BAUD) / (16u * FW_BAUD); /* 46 at 115200: 114130 baud, -0.9 % */
    UART_IER = 1u;                                       /* RXRDY */
    NVIC_ISER0 = 1u << ID_UART;
    UART_CR = (1u << 4) | (1u << 6) | (1u << 8); /* RX on, TX on, status reset */
    DEMCR |= 1u << 24;                           /* TRCENA: the DWT on */
    DWT_CYCCNT = 0;
    DWT_CTRL |= 1u; /* CYCCNTENA: count core cycles */
    systick_start();
}

/* Polls without sleeping: the cycle counter, the watchdog's clock, stops in sleep. */
void board_idle(void) {}

uint64_t board_ticks(void) { return ticks_extend(DWT_CYCCNT); }

void board_irq(int n) {
    if (n != (int)ID_UART) return;
    while (UART_SR & 1u) {
        uint8_t c = (uint8_t)UART_RHR;
        uint32_t next = (rx_head + 1u) % sizeof rx_ring;
        if (next != rx_tail) { /* full: the byte is lost and the frame fails its CRC */
            rx_ring[rx_head] = c;
            rx_head = next;
        }
    }
    if (UART_SR & (3u << 5)) UART_CR = 1u << 8; /* overrun or framing error: clear */
}

int board_uart_getc(void) {
    if (rx_tail == rx_head) return -1;
    int c = rx_ring[rx_tail];
    rx_tail = (rx_tail + 1u) % sizeof rx_ring;
    return c;
}

void board_uart_putc(uint8_t c) {
    while (!(UART_SR & 2u)) {
    } /* TXRDY */
    UART_THR = c;
}

void board_debug_write(const char *s, size_t n) { (void)s, (void)n; }

/* The rig's motor drivers would be driven here; in a HIL run with a simulated
 * plant the outputs travel back over the link. */
void board_actuate(const double *values, size_t n) { (void)values, (void)n; }
