/* rig_sim.c - the rig board for QEMU's mps2-an385: board_qemu.c for the link,
 * and behind rig_board.h a simulated rig, the physical AVSAPlant model
 * (avsa_rig.c, the same parameters and solver settings as the CONFIG frame's)
 * standing in for the hardware. Its sensors are quantised as the real ones:
 * quadrature counts (counts per revolution as encoder_ppr and
 * motor_encoder_ppr), a 12-bit ADC count for the load cell, two switches.
 *
 * The simulation is the hardware, not the firmware: the time it takes is left
 * out of board_ticks(), so the firmware's statistics (and its watchdog) see
 * only the firmware's own work, as on a Due where the rig runs by itself.
 * Its sensors are read when a Due would read them, on the grid of rig_clock.h
 * on the board's true clock, or when the simulation is done if that is later
 * (a late reading: counted); every FW_STATS_EVERY drives the debug channel
 * gets a "hil-rig timing" line with these figures. QEMU's serial back end
 * adds about 2.3 ms to a reply (measured on a pty): the guard is larger than
 * a Due's. */
#define FW_RIG_GUARD_US 5000
#define FW_RIG_EXCHANGE_US 2500 /* each other exchange in a period: its 2.3 ms there too */
#define board_ticks board_ticks_with_rig /* the link board's counter, below */
#include "board_qemu.c"
#undef board_ticks

#include <stdio.h>
#include <string.h>

#include "plant_rig.h"
#include "rig_board.h"
#include "rig_clock.h"

static struct {
    const FmuVars *v; /* the target's variables: the CONFIG's parameters */
    AvsaRigState s;
    double home_link, home_motor[2]; /* counts at the start */
    uint64_t hw_ticks;               /* spent simulating, and waiting to read the sensors */
    RigClock clock;
    int pending;      /* a drive whose sensors are not read yet */
    uint64_t sense_at; /* the true clock: when to read them */
    struct {
        uint32_t drives, late;
        int last_on_time;                  /* the last drive's reading was on its grid point */
        uint64_t last, gap_min, gap_max;   /* readings on time one drive apart: ticks between */
        int32_t margin_us;                 /* the last drive's rig_sense_margin */
        uint32_t wire_bytes;               /* and the bytes it took off h */
    } timing;
} sim;

#ifndef FW_STATS_EVERY
#define FW_STATS_EVERY 100
#endif

uint64_t board_ticks(void) { return board_ticks_with_rig() - sim.hw_ticks; }

static AvsaRigParams params(void) {
    AvsaRigParams p = plant_rig_params(sim.v);
    p.switch_gate_external = 1; /* the firmware's gate cuts the motors (rig_gate) */
    return p;
}

const char *board_rig_check(const FmuVars *v) {
    (void)v;
    return NULL; /* any rig plant_rig_check takes can be simulated */
}

/* The rig s over [t, t + h] on the physical model's own grid of mode checks
 * (avsa_rig_step): the switches are read and the gate applied at each check,
 * as a Due's switch interrupt would between them, and each sub-interval is
 * one avsa_rig_step call. tb - ta is exact (Sterbenz: tb <= 2 ta, or ta = 0),
 * so every call ends on the grid point the whole-step call would use. On a
 * solver failure s is left as it was (but for its count of substeps) and the
 * failure's text returned. */
static const char *simulate(AvsaRigState *s, const AvsaRigParams *p, const double e[2],
                            double F_dist, double t, double h) {
    const double t_end = t + h, eps = 1e-9 * AVSA_RIG_MODE_DT;
    Rk45Options opt = {sim.v->rtol, sim.v->atol, (long)sim.v->max_substeps};
    AvsaRigState keep = *s;
    long substeps = 0;
    double ta = t;
    while (ta < t_end - eps) {
        double tb = (floor(ta / AVSA_RIG_MODE_DT + 1e-6) + 1.0) * AVSA_RIG_MODE_DT, g[2];
        double th = s->x[RIG_TH];
        Rk45Result r;
        if (tb > t_end - eps) tb = t_end;
        rig_gate(e, th >= p->theta_lim, th <= -p->theta_lim, g);
        r = avsa_rig_step(s, p, g, F_dist, ta, tb - ta, &opt);
        substeps += s->substeps;
        if (r != RK45_OK) {
            *s = keep;
            s->substeps = substeps;
            return rk45_result_text(r);
        }
        ta = tb;
    }
    s->substeps = substeps;
    return NULL;
}

/* QEMU translates guest code the first time it runs: the first drive's physics
 * took 6.4 to 7.4 ms of wall time on the M7 (68 substeps) against about 2 ms for
 * as many substeps later, and its reply missed the master's 12 ms. One step of the
 * physics on a copy of the state, at the start, has that done before the loop
 * runs (the first drive then took 1.2 to 2.6 ms); the rig's own state is not
 * touched. A Due's rig has no such cost. */
static void warm_up(const AvsaRigParams *p) {
    static const double e[2] = {1.0, -1.0};
    AvsaRigState s = sim.s;
    AvsaRigOut o;
    if (simulate(&s, p, e, 0.0, 0.0, 0.012) == NULL) avsa_rig_outputs(&s, p, &o);
}

void board_rig_start(const FmuVars *v) {
    uint64_t t0 = board_ticks_with_rig();
    AvsaRigParams p;
    sim.v = v;
    sim.pending = 0;
    sim.timing.last_on_time = 0;
    rig_clock_reset(&sim.clock);
    p = params();
    avsa_rig_rest(&sim.s, &p, v->theta0);
    sim.home_link = encoder_counts(v->encoder_ppr, sim.s.x[RIG_TH]);
    sim.home_motor[0] = encoder_counts(v->motor_encoder_ppr, sim.s.x[RIG_Q1]);
    sim.home_motor[1] = encoder_counts(v->motor_encoder_ppr, sim.s.x[RIG_Q2]);
    warm_up(&p);
    sim.hw_ticks += board_ticks_with_rig() - t0;
}

const char *board_rig_drive(const double e[2], double F_dist, double t, double h) {
    /* when to read the sensors: the firmware's work, as on a Due; the hardware from t0 */
    uint64_t sense_at = rig_clock_sense_at(&sim.clock, board_ticks_with_rig(), t, h,
                                           (double)board_cpu_hz, rig_sense_after(h, board_cpu_hz));
    uint64_t t0 = board_ticks_with_rig();
    /* the report's figures: the simulated board's work, not the firmware's */
    sim.timing.margin_us = (int32_t)(rig_sense_margin(h) * 1e6);
    sim.timing.wire_bytes = (uint32_t)rig_wire_bytes();
    AvsaRigParams p = params();
    const char *why = simulate(&sim.s, &p, e, F_dist, t, h);
    sim.pending = 1;
    sim.sense_at = sense_at;
    sim.hw_ticks += board_ticks_with_rig() - t0;
    return why;
}

static void timing_report(void) {
    char line[200];
    int n = snprintf(line, sizeof line,
                     "hil-rig timing drives=%lu late=%lu gap_min=%lu gap_max=%lu "
                     "guard_us=%lu baud=%lu others=%u wire_bytes=%lu margin_us=%ld\n",
                     (unsigned long)sim.timing.drives, (unsigned long)sim.timing.late,
                     (unsigned long)sim.timing.gap_min, (unsigned long)sim.timing.gap_max,
                     (unsigned long)FW_RIG_GUARD_US, (unsigned long)FW_BAUD,
                     fw_period_exchanges, (unsigned long)sim.timing.wire_bytes,
                     (long)sim.timing.margin_us);
    if (n > 0) board_debug_write(line, (size_t)n < sizeof line ? (size_t)n : sizeof line - 1);
}

/* Until the drive's sensor time on the true clock, asleep: the next SysTick
 * (1 ms) after it wakes the board. Not polling: a QEMU whose CPU thread
 * polls at a real-time priority starves its own I/O thread (the replies). */
static void await_sensors(void) {
    uint64_t now = board_ticks_with_rig();
    if (now > sim.sense_at) {
        sim.timing.late++;
        sim.timing.last_on_time = 0;
    } else {
        while (now < sim.sense_at) {
            board_idle();
            now = board_ticks_with_rig();
        }
        if (sim.timing.last_on_time) {
            uint64_t gap = sim.sense_at - sim.timing.last;
            int first = sim.timing.gap_max == 0;
            if (first || gap < sim.timing.gap_min) sim.timing.gap_min = gap;
            if (gap > sim.timing.gap_max) sim.timing.gap_max = gap;
        }
        sim.timing.last = sim.sense_at;
        sim.timing.last_on_time = 1;
    }
    sim.pending = 0;
    if (++sim.timing.drives % FW_STATS_EVERY == 0) timing_report();
}

void board_rig_sense(RigSense *out) {
    uint64_t t0 = board_ticks_with_rig();
    if (sim.pending) await_sensors();
    AvsaRigParams p = params();
    AvsaRigOut o;
    const double *x = sim.s.x;
    double load;
    memset(out, 0, sizeof *out);
    avsa_rig_outputs(&sim.s, &p, &o);
    out->link = (int32_t)(encoder_counts(sim.v->encoder_ppr, x[RIG_TH]) - sim.home_link);
    out->motor[0] = (int32_t)(encoder_counts(sim.v->motor_encoder_ppr, x[RIG_Q1]) - sim.home_motor[0]);
    out->motor[1] = (int32_t)(encoder_counts(sim.v->motor_encoder_ppr, x[RIG_Q2]) - sim.home_motor[1]);
    load = floor(o.link_torque / RIG_LOAD_LSB) + RIG_ADC_COUNTS / 2;
    out->load_cell = (int32_t)(load < 0.0 ? 0.0 : (load > RIG_ADC_COUNTS - 1 ? RIG_ADC_COUNTS - 1 : load));
    out->limit_cw = x[RIG_TH] >= p.theta_lim;
    out->limit_ccw = x[RIG_TH] <= -p.theta_lim;
    out->has_truth = 1;
    out->truth.theta = x[RIG_TH];
    out->truth.stiffness = o.stiffness;
    out->truth.tension[0] = o.tension[0];
    out->truth.tension[1] = o.tension[1];
    out->truth.current[0] = x[RIG_I1];
    out->truth.current[1] = x[RIG_I2];
    out->truth.motor_angle[0] = x[RIG_Q1];
    out->truth.motor_angle[1] = x[RIG_Q2];
    out->truth.substeps = (int32_t)sim.s.substeps;
    sim.hw_ticks += board_ticks_with_rig() - t0;
}

/* The simulated drivers hold a voltage only over a drive's step. */
void board_rig_off(void) {}
