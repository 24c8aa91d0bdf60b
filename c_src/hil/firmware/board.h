/* board.h - what a board layer gives the firmware (fw_main.c): the link UART,
 * a debug text channel, a free-running cycle counter at the core clock, and the
 * actuator outputs. One board_<name>.c per board, with its startup code. */
#ifndef HIL_BOARD_H
#define HIL_BOARD_H

#include <stddef.h>
#include <stdint.h>

extern const char board_name[];
extern const uint32_t board_cpu_hz; /* core clock: the unit of board_ticks() */

void board_init(void);           /* clocks, UART at FW_BAUD, cycle counter, SysTick */
int board_uart_getc(void);       /* the next received byte, or -1 if none */
void board_uart_putc(uint8_t c); /* blocks while the transmitter is full */
void board_debug_write(const char *s, size_t n); /* text; may drop it (no console) */
uint64_t board_ticks(void);                      /* core clock cycles since board_init */
void board_idle(void);               /* nothing received: wait a little (or not at all) */
uint64_t ticks_extend(uint32_t now); /* cortexm.c: a 32-bit counter made 64-bit */
void systick_start(void);            /* cortexm.c: 1 kHz interrupt */
void board_actuate(const double *values, size_t n); /* outputs to the rig, or the safe values */

#endif
