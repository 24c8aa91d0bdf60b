/* board_qemu.c - the mps2-an385 machine of QEMU (Cortex-M3, 25 MHz): the link
 * on CMSDK APB UART0, debug text on UART1 (QEMU's first and second -serial). */
#include "board.h"

#define REG(a) (*(volatile uint32_t *)(a))
#define UART0 0x40004000u
#define UART1 0x40005000u
#define DATA(u) REG((u) + 0x0u)
#define STATE(u) REG((u) + 0x4u)   /* bit 0: TX full, bit 1: RX full */
#define CTRL(u) REG((u) + 0x8u)    /* bit 0: TX enable, bit 1: RX enable */
#define BAUDDIV(u) REG((u) + 0x10u)

#ifndef FW_BAUD
#define FW_BAUD 115200
#endif

const char board_name[] = "qemu-mps2-an385";
const uint32_t board_cpu_hz = 25000000u;
void systick_start(void);

static void uart_init(uint32_t u) {
    BAUDDIV(u) = board_cpu_hz / FW_BAUD;  /* QEMU does not pace bytes; the divider must be >= 16 */
    CTRL(u) = 3u;
}

void board_init(void) {
    uart_init(UART0);
    uart_init(UART1);
    systick_start();
}

int board_uart_getc(void) { return STATE(UART0) & 2u ? (int)(DATA(UART0) & 0xffu) : -1; }

static void putc_on(uint32_t u, uint8_t c) {
    while (STATE(u) & 1u) {}
    DATA(u) = c;
}

void board_uart_putc(uint8_t c) { putc_on(UART0, c); }

void board_debug_write(const char *s, size_t n) {
    for (size_t i = 0; i < n; i++) putc_on(UART1, (uint8_t)s[i]);
}

/* No rig here: the outputs reach the simulated plant through the link. */
void board_actuate(const double *values, size_t n) { (void)values, (void)n; }
