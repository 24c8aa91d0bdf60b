/* rig_due.c - the rig board for the Arduino Due (SAM3X8E): board_due.c for
 * clocks and the link UART, and behind rig_board.h the rig's hardware, wired
 * as README.md's pin map says:
 *   motor encoders  TC0 and TC2 in quadrature decoder mode (4x: both edges of
 *                   both phases), 32-bit position counters
 *   link encoder    two PIOC pins, decoded 4x in their change interrupt
 *   load cell       its amplifier on A0 (ADC channel 7), 12 bits
 *   drivers         PWM channels 4 and 5 at 20 kHz (4200 steps), one
 *                   direction pin each (a PWM + DIR driver such as the
 *                   Cytron MDD10A)
 *   limit switches  two PIOC inputs with pull-ups, normally closed to GND:
 *                   high (pressed, or a broken wire) gates the motors
 *                   (rig_gate) at once in the change interrupt
 * Registers: SAM3X/A datasheet, sections PMC, PIO, TC (quadrature decoder),
 * PWM and ADC. Not verified on hardware (README.md). */
#define board_irq board_irq_link /* the UART's interrupt, below */
#include "board_due.c"
#undef board_irq

#include "rig_board.h"
#include "rig_clock.h"

#define PMC_PCER1 REG(0x400E0700u)
#define PIOB      0x400E1000u
#define PIOC      0x400E1200u
#define PIO_PER   0x00u
#define PIO_PDR   0x04u
#define PIO_OER   0x10u
#define PIO_IFER  0x20u
#define PIO_SODR  0x30u
#define PIO_CODR  0x34u
#define PIO_PDSR  0x3Cu
#define PIO_IER   0x40u
#define PIO_ISR   0x4Cu
#define PIO_PUER  0x64u
#define PIO_ABSR  0x70u
#define PIO(base, off) REG((base) + (off))

#define TC0_BASE  0x40080000u /* channel 0 = TC0 */
#define TC2_BASE  0x40088000u /* its channel 0 = TC6 */
#define TC_CCR    0x00u
#define TC_CMR    0x04u
#define TC_CV     0x10u
#define TC_BMR    0xC4u
#define PWM_BASE  0x40094000u
#define PWM_ENA   REG(PWM_BASE + 0x04u)
#define PWM_DIS   REG(PWM_BASE + 0x08u)
#define PWM_CMR(n)     REG(PWM_BASE + 0x200u + 0x20u * (n))
#define PWM_CDTY(n)    REG(PWM_BASE + 0x204u + 0x20u * (n))
#define PWM_CDTYUPD(n) REG(PWM_BASE + 0x208u + 0x20u * (n))
#define PWM_CPRD(n)    REG(PWM_BASE + 0x20Cu + 0x20u * (n))
#define ADC_CR    REG(0x400C0000u)
#define ADC_MR    REG(0x400C0004u)
#define ADC_CHER  REG(0x400C0010u)
#define ADC_ISR   REG(0x400C0030u)
#define ADC_CDR7  REG(0x400C006Cu)

#define ID_PIOB 12u
#define ID_PIOC 13u
#define ID_TC0  27u
#define ID_TC6  33u
#define ID_PWM  36u
#define ID_ADC  37u

/* PIOC pins (Arduino Due header names in README.md) */
#define LINK_A    (1u << 1) /* D33 */
#define LINK_B    (1u << 2) /* D34 */
#define LIMIT_CW  (1u << 3) /* D35 */
#define LIMIT_CCW (1u << 4) /* D36 */
#define DIR1      (1u << 5) /* D37 */
#define DIR2      (1u << 6) /* D38 */
#define PWM1_PIN  (1u << 21) /* D9, PWML4 */
#define PWM2_PIN  (1u << 22) /* D8, PWML5 */
#define PWM1_CH   4u
#define PWM2_CH   5u
#define PWM_STEPS 4200u /* 84 MHz / 4200 = 20 kHz, above hearing */

/* The rig's fixed hardware: the encoders' counts per revolution (4x decoding
 * of 256-line encoders) and the drivers' supply. */
#define RIG_LINK_COUNTS  1024
#define RIG_MOTOR_COUNTS 1024
#define RIG_SUPPLY_V     12.0

static volatile int32_t link_count;
static volatile uint32_t link_ab;
static volatile double command[2]; /* the drivers' voltages before the gate */
static uint64_t sense_due;         /* ticks: the last drive's grid point (rig_clock.h) */
static RigClock sense_clock;

static void drivers_write(const double cmd[2]) {
    uint32_t pins = PIO(PIOC, PIO_PDSR);
    double g[2];
    rig_gate(cmd, (pins & LIMIT_CW) != 0, (pins & LIMIT_CCW) != 0, g);
    for (int i = 0; i < 2; i++) {
        double duty = (g[i] < 0.0 ? -g[i] : g[i]) / RIG_SUPPLY_V;
        uint32_t dir = i == 0 ? DIR1 : DIR2;
        if (duty > 1.0) duty = 1.0;
        PIO(PIOC, g[i] > 0.0 ? PIO_SODR : PIO_CODR) = dir; /* high: CCW in the common frame */
        PWM_CDTYUPD(i == 0 ? PWM1_CH : PWM2_CH) = (uint32_t)(duty * PWM_STEPS + 0.5);
    }
}

/* 4x quadrature: the previous and the new (A, B) give -1, 0 or +1. */
static void pioc_changed(void) {
    static const int8_t step[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};
    uint32_t pins = PIO(PIOC, PIO_PDSR);
    uint32_t ab = ((pins & LINK_A) ? 2u : 0u) | ((pins & LINK_B) ? 1u : 0u);
    link_count += step[(link_ab << 2) | ab];
    link_ab = ab;
    double cmd[2] = {command[0], command[1]};
    drivers_write(cmd); /* a switch that changed gates (or frees) the motors now */
}

void board_irq(int n) {
    if (n == (int)ID_PIOC) {
        (void)PIO(PIOC, PIO_ISR); /* reading clears it */
        pioc_changed();
    } else {
        board_irq_link(n);
    }
}

static void qdec(uint32_t base) {
    REG(base + TC_BMR) = (1u << 8) | (1u << 9) | (1u << 12) | (2u << 20); /* QDEN POSEN EDGPHA, filter */
    REG(base + TC_CMR) = 5u | (1u << 8) | (1u << 10); /* XC0, rising edge of TIOA resets at SWTRG */
    REG(base + TC_CCR) = 1u | 4u;                      /* CLKEN, SWTRG: count from 0 */
}

static int rig_ready;

static void rig_hw_init(void) {
    PMC_PCER0 = (1u << ID_PIOB) | (1u << ID_PIOC) | (1u << ID_TC0);
    PMC_PCER1 = (1u << (ID_TC6 - 32u)) | (1u << (ID_PWM - 32u)) | (1u << (ID_ADC - 32u));
    /* TIOA0, TIOB0 (PB25 D2, PB27 D13) and TIOA6, TIOB6 (PC25 D5, PC26 D4): peripheral B */
    PIO(PIOB, PIO_ABSR) |= (1u << 25) | (1u << 27);
    PIO(PIOB, PIO_PDR) = (1u << 25) | (1u << 27);
    PIO(PIOC, PIO_ABSR) |= (1u << 25) | (1u << 26) | PWM1_PIN | PWM2_PIN;
    PIO(PIOC, PIO_PDR) = (1u << 25) | (1u << 26) | PWM1_PIN | PWM2_PIN;
    qdec(TC0_BASE);
    qdec(TC2_BASE);
    /* inputs with pull-ups and glitch filters, interrupts on change; outputs low */
    PIO(PIOC, PIO_PER) = LINK_A | LINK_B | LIMIT_CW | LIMIT_CCW | DIR1 | DIR2;
    PIO(PIOC, PIO_PUER) = LINK_A | LINK_B | LIMIT_CW | LIMIT_CCW;
    PIO(PIOC, PIO_IFER) = LIMIT_CW | LIMIT_CCW;
    PIO(PIOC, PIO_CODR) = DIR1 | DIR2;
    PIO(PIOC, PIO_OER) = DIR1 | DIR2;
    for (uint32_t ch = PWM1_CH; ch <= PWM2_CH; ch++) {
        PWM_DIS = 1u << ch;
        PWM_CMR(ch) = 1u << 9; /* MCK, left aligned, CPOL: high for CDTY of CPRD */
        PWM_CPRD(ch) = PWM_STEPS;
        PWM_CDTY(ch) = 0;
        PWM_ENA = 1u << ch;
    }
    ADC_CR = 1u;                                  /* SWRST */
    ADC_MR = (1u << 8) | (8u << 16) | (1u << 24); /* 21 MHz ADC clock, start-up, tracking */
    ADC_CHER = 1u << 7;                           /* A0 */
    (void)PIO(PIOC, PIO_ISR);
    PIO(PIOC, PIO_IER) = LINK_A | LINK_B | LIMIT_CW | LIMIT_CCW;
    NVIC_ISER0 = 1u << ID_PIOC;
    rig_ready = 1;
}

const char *board_rig_check(const FmuVars *v) {
    if (v->encoder_ppr != RIG_LINK_COUNTS || v->motor_encoder_ppr != RIG_MOTOR_COUNTS)
        return "parameters 'encoder_ppr', 'motor_encoder_ppr': this rig's encoders count 1024"
               " per revolution (4x of 256 lines); set both to 1024";
    if (v->V_limit > RIG_SUPPLY_V)
        return "parameter 'V_limit': above the drivers' 12 V supply; set V_limit <= 12";
    return NULL;
}

void board_rig_start(const FmuVars *v) {
    (void)v;
    if (!rig_ready) rig_hw_init();
    board_rig_off();
    REG(TC0_BASE + TC_CCR) = 4u; /* SWTRG: the motor counts from 0 here (homing) */
    REG(TC2_BASE + TC_CCR) = 4u;
    link_count = 0;
    sense_due = board_ticks();
    rig_clock_reset(&sense_clock);
}

const char *board_rig_drive(const double e[2], double F_dist, double t, double h) {
    uint64_t now = board_ticks();
    (void)F_dist;
    __asm volatile("cpsid i"); /* the switch interrupt waits: no write half gated, half not */
    command[0] = e[0];
    command[1] = e[1];
    drivers_write(e);
    __asm volatile("cpsie i");
    sense_due = rig_clock_sense_at(&sense_clock, now, t, h, (double)board_cpu_hz,
                                   rig_sense_after(h, board_cpu_hz));
    return NULL;
}

void board_rig_sense(RigSense *s) {
    while (board_ticks() < sense_due) {
    }
    ADC_CR = 2u; /* START */
    s->link = link_count;
    s->motor[0] = (int32_t)REG(TC0_BASE + TC_CV);
    s->motor[1] = (int32_t)REG(TC2_BASE + TC_CV);
    uint32_t pins = PIO(PIOC, PIO_PDSR);
    s->limit_cw = (pins & LIMIT_CW) != 0;
    s->limit_ccw = (pins & LIMIT_CCW) != 0;
    while (!(ADC_ISR & (1u << 7))) {
    }
    s->load_cell = (int32_t)(ADC_CDR7 & 0xFFFu);
    s->has_truth = 0;
}

void board_rig_off(void) {
    __asm volatile("cpsid i");
    command[0] = command[1] = 0.0;
    PWM_CDTYUPD(PWM1_CH) = 0;
    PWM_CDTYUPD(PWM2_CH) = 0;
    __asm volatile("cpsie i");
}
