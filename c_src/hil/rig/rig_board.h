/* rig_board.h - the rig's hardware as the rig firmware (rig_model.c) sees it:
 * motor drivers, the three quadrature encoders, the load cell's ADC and the
 * two limit switches. One implementation per board: rig_due.c (the Arduino
 * Due's timers, PWM, ADC and pins; README.md has the pin map) and rig_sim.c
 * (QEMU: the physical AVSAPlant model as the hardware). */
#ifndef HIL_RIG_BOARD_H
#define HIL_RIG_BOARD_H

#include <stddef.h>
#include <stdint.h>

#include "fmu_model.h"

/* Load cell: an amplifier maps -RIG_LOAD_FULL_SCALE .. +RIG_LOAD_FULL_SCALE
 * N.m (CW positive) onto the ADC's 0 .. 4095; count 2048 is no torque. The
 * reading is (count - 2048) * RIG_LOAD_LSB. */
#define RIG_ADC_COUNTS      4096
#define RIG_LOAD_FULL_SCALE 2.0
#define RIG_LOAD_LSB        (RIG_LOAD_FULL_SCALE / 2048.0) /* 0.98 mN.m: 2^-10, exact */

/* What a simulated rig knows and a real one cannot measure (rig_model.c
 * reports these outputs from the sensors when has_truth is 0). */
typedef struct {
    double theta, stiffness, tension[2], current[2], motor_angle[2];
    int32_t substeps;
} RigTruth;

typedef struct {
    int32_t link, motor[2]; /* quadrature counts since board_rig_start */
    int32_t load_cell;      /* ADC count, 0 .. RIG_ADC_COUNTS - 1 */
    int limit_cw, limit_ccw; /* switch pressed (or its wire broken: read as pressed) */
    int has_truth;
    RigTruth truth;
} RigSense;

/* The parameters against the hardware (a Due's encoders have a fixed number of
 * counts per revolution): NULL, or why they do not fit. */
const char *board_rig_check(const FmuVars *v);
/* INIT: motors at 0 V, encoder counts from 0 at the pose v->theta0 (a
 * simulated rig starts there at rest). */
void board_rig_start(const FmuVars *v);
/* The drivers' common-frame voltages (CCW positive, as avsa_rig.h) from now
 * on, until the next drive (a simulated rig: over [t, t + h]), gated by the
 * limit switches whenever they change (rig_gate). F_dist: a simulated rig's
 * push on its link; a real one ignores it. NULL, or why the hardware failed
 * (a simulated rig's solver). */
const char *board_rig_drive(const double e[2], double F_dist, double t, double h);
/* The sensors, at the last drive's point on the grid of rig_clock.h (the
 * board waits until then); at once when no drive is pending. */
void board_rig_sense(RigSense *s);
/* Both motors at 0 V at once (the watchdog). */
void board_rig_off(void);

/* How late after a STEP's drive began its sensors may be read (where the
 * grid of rig_clock.h is placed, and the latest it may be): as late as the
 * exchange lets the reply reach the proxy inside the master's step, h after
 * it sent the request: h less the request's wire time, the last reply's
 * (this one's is about as long) and a guard for the master's own work and the
 * host's jitter (README.md, "What a step does"); and less the other exchanges
 * the master made in the last period, which come after the reply in its step
 * (a Gauss-Seidel master that reads an output depending on the new inputs:
 * an OUTPUTS exchange), each its wire time and FW_RIG_EXCHANGE_US. Not h: a
 * STEP's reply would then reach the proxy after the master's next deadline on
 * every step. In core clock ticks after the drive began; 0 when the wire
 * alone takes h. */
#ifndef FW_BAUD
#define FW_BAUD 115200
#endif
#ifndef FW_RIG_GUARD_US
#define FW_RIG_GUARD_US 2500 /* a Due; QEMU's board sets its own (rig_sim.c) */
#endif
#ifndef FW_RIG_EXCHANGE_US
#define FW_RIG_EXCHANGE_US 1000 /* a Due: one USB frame of its serial bridge; QEMU: rig_sim.c */
#endif
extern size_t fw_request_wire_bytes, fw_reply_wire_bytes, fw_period_wire_bytes; /* fw_main.c */
extern unsigned fw_period_exchanges;
static inline size_t rig_wire_bytes(void) {
    return fw_request_wire_bytes + fw_reply_wire_bytes + fw_period_wire_bytes;
}
static inline double rig_sense_margin(double h) { /* s; < 0: the wire and guards take h */
    double wire = 10.0 * (double)rig_wire_bytes() / FW_BAUD;
    return h - wire - FW_RIG_GUARD_US * 1e-6 -
           (double)fw_period_exchanges * (FW_RIG_EXCHANGE_US * 1e-6);
}
static inline uint64_t rig_sense_after(double h, uint32_t hz) {
    double d = rig_sense_margin(h);
    return d > 0.0 ? (uint64_t)(d * hz) : 0;
}

/* The gate every board applies: a pressed switch cuts the voltage of each
 * motor that drives the link further into it (CW is e < 0), in either input
 * mode, as the physical rig's switches do (avsa_rig.c). */
static inline void rig_gate(const double cmd[2], int limit_cw, int limit_ccw, double out[2]) {
    for (int i = 0; i < 2; i++) {
        out[i] = cmd[i];
        if (limit_cw && out[i] < 0.0) out[i] = 0.0;
        if (limit_ccw && out[i] > 0.0) out[i] = 0.0;
    }
}

#endif
