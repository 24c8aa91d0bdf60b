/* board_qemu.c - QEMU's MPS2 machines at 25 MHz: mps2-an385 (Cortex-M3, the
 * Due's core) and, built with an FPU, mps2-an500 (Cortex-M7 with double
 * precision floating point, board qemu-m7). The link on CMSDK APB UART0,
 * debug text on UART1 (QEMU's first and second -serial). */
#include "board.h"

#define REG(a)       (*(volatile uint32_t *)(a))
#define UART0        0x40004000u
#define UART1        0x40005000u
#define DATA(u)      REG((u) + 0x0u)
#define STATE(u)     REG((u) + 0x4u) /* bit 0: TX full, bit 1: RX full */
#define CTRL(u)      REG((u) + 0x8u) /* bits 0, 1: TX, RX enable; bit 3: RX interrupt */
#define INTSTATUS(u) REG((u) + 0xCu) /* bit 1: RX interrupt; write 1 to clear */
#define BAUDDIV(u)   REG((u) + 0x10u)
#define NVIC_ISER0   REG(0xE000E100u)
#define IRQ_UART0_RX 0
#define TIMER0       0x40000000u /* CMSDK APB timer: a 32-bit down-counter at 25 MHz */
#define TIMER_CTRL   REG(TIMER0 + 0x0u)
#define TIMER_VALUE  REG(TIMER0 + 0x4u)
#define TIMER_RELOAD REG(TIMER0 + 0x8u)

#ifndef FW_BAUD
#define FW_BAUD 115200
#endif

#ifdef __ARM_FP
const char board_name[] = "qemu-mps2-an500";
#else
const char board_name[] = "qemu-mps2-an385";
#endif
const uint32_t board_cpu_hz = 25000000u;

static void uart_init(uint32_t u) {
    BAUDDIV(u) = board_cpu_hz / FW_BAUD; /* QEMU does not pace bytes; the divider must be >= 16 */
    CTRL(u) = 3u;
}

void board_init(void) {
    uart_init(UART0);
    uart_init(UART1);
    CTRL(UART0) |= 8u; /* RX interrupt: it ends the sleep of board_idle() */
    NVIC_ISER0 = 1u << IRQ_UART0_RX;
    systick_start();
    TIMER_RELOAD = 0xffffffffu;
    TIMER_VALUE = 0xffffffffu;
    TIMER_CTRL = 1u; /* enable, no interrupt */
}

/* QEMU has no DWT cycle counter: the timer, at the core clock (under -icount
 * shift=0 each tick is 40 instructions). */
uint64_t board_ticks(void) { return ticks_extend(0xffffffffu - TIMER_VALUE); }

void board_irq(int n) {
    if (n == IRQ_UART0_RX) INTSTATUS(UART0) = 2u; /* the byte stays for board_uart_getc */
}

/* Sleep until the next byte or SysTick. QEMU delivers received bytes from its
 * main loop; a guest that polls without pause starves it (under -icount
 * nothing else interrupts the CPU), and each byte can then take many ms. */
void board_idle(void) { __asm volatile("wfi"); }

int board_uart_getc(void) { return STATE(UART0) & 2u ? (int)(DATA(UART0) & 0xffu) : -1; }

static void putc_on(uint32_t u, uint8_t c) {
    while (STATE(u) & 1u) {
    }
    DATA(u) = c;
}

void board_uart_putc(uint8_t c) { putc_on(UART0, c); }

void board_debug_write(const char *s, size_t n) {
    for (size_t i = 0; i < n; i++) putc_on(UART1, (uint8_t)s[i]);
}

/* No rig here: the outputs reach the simulated plant through the link. */
void board_actuate(const double *values, size_t n) { (void)values, (void)n; }
