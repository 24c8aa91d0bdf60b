/* cortexm.c - what the boards share as Cortex-M parts: the vector table, the
 * reset handler (the FPU on where there is one, .data copied from flash,
 * .bss zeroed, then main), SysTick at 1 kHz (it wakes a board that sleeps
 * between bytes, so that the watchdog is checked), and the 64-bit extension
 * of a board's cycle counter for board_ticks(). */
#include <stdint.h>

#include "board.h"

#define REG(a)   (*(volatile uint32_t *)(a))
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define SCB_VTOR REG(0xE000ED08u)

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern const void *const fw_vectors[];
int main(void);

void Reset_Handler(void) {
#ifdef __ARM_FP
    REG(0xE000ED88u) |= 0xFu << 20; /* CPACR: the FPU on (CP10, CP11) before any FP code */
    __asm volatile("dsb\n\tisb");
#endif
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (uint32_t *dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    SCB_VTOR = (uint32_t)(uintptr_t)fw_vectors;
    main();
    for (;;) {
    }
}

static void SysTick_Handler(void) {} /* a wake-up only */

static void Default_Handler(void) {
    for (;;) {
    } /* a fault: the host's deadline and the board's reset button take over */
}

/* Device interrupts go to board_irq(n), n = the IRQ number. */
__attribute__((weak)) void board_irq(int n) { (void)n; }
static void Irq_Handler(void) {
    uint32_t ipsr;
    __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
    board_irq((int)ipsr - 16);
}

#define IRQ4 Irq_Handler, Irq_Handler, Irq_Handler, Irq_Handler
__attribute__((section(".vectors"), used)) const void *const fw_vectors[16 + 48] = {
    &_estack,
    Reset_Handler,
    Default_Handler,
    Default_Handler, /* NMI, HardFault */
    Default_Handler,
    Default_Handler,
    Default_Handler,
    0,
    0,
    0,
    0, /* MemManage .. */
    Default_Handler,
    Default_Handler,
    0,
    Default_Handler,
    SysTick_Handler, /* SVC .. SysTick */
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
    IRQ4,
};

void systick_start(void) {
    SYST_RVR = board_cpu_hz / 1000u - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u; /* processor clock, interrupt, enable */
}

/* A board's free-running 32-bit up-counter at the core clock, made 64-bit:
 * called at least once per wrap (the main loop polls it all the time). */
uint64_t ticks_extend(uint32_t now) {
    static uint32_t last, high;
    if (now < last) high++;
    last = now;
    return ((uint64_t)high << 32) | now;
}
