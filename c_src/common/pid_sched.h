/* pid_sched.h - the paper's two position controllers (section 4) behind one
 * sample function: GAHAM (one eq. 23 PID, gains interpolated over (dV, A_r)
 * from the 45-point table and smoothed by eq. 25) and LS (five PIDs with the
 * Table 3 gains, eq. 21 picks one, eq. 22 softens the output at a switch).
 * Then eq. (4) gives dV from the stiffness reference and avsa_split the two
 * motor voltages. Plain C, no FMI: the FMU and the tuning evaluator share it.
 *
 * Degrees (CW positive) and volts inside, as in the paper.
 */
#ifndef PID_SCHED_H
#define PID_SCHED_H

#include <stdbool.h>

#include "avsa_schedule.h"
#include "gain_table.h"
#include "hammerstein.h"
#include "pid23.h"

typedef enum {
    SCHED_INTERPOLATED = 1, /* GAHAM */
    SCHED_SWITCHING = 2     /* LS */
} SchedMode;

typedef enum {
    SCHED_SOFT_FILTER =
        1, /* eq. 22 on the output: 3/(s+3) follows the new PID from the last output */
    SCHED_SOFT_BUMPLESS =
        2 /* eq. 22 on the jump only: new PID output + the jump decaying through 3/(s+3) */
} SchedSoft;

typedef enum {
    SCHED_PRESET_OFF = 1,     /* the integral is left alone when dV jumps */
    SCHED_PRESET_HOLDING = 2, /* at a dV jump the integral is set so that the command is the
                                   holding voltage of the new dV's Hammerstein model at theta */
    SCHED_PRESET_CONTINUOUS =
        3,                 /* at a dV jump the integral keeps the command of the last sample */
    SCHED_PRESET_SHIFT = 4 /* at a dV jump the integral moves by the change of the holding
                                    voltage at theta_ref from the old dV's model to the new one's */
} SchedPreset;

typedef struct {
    SchedMode mode;
    double Ts;          /* s, controller sample time */
    double v_max;       /* V, motor voltage limit */
    double gain_tau;    /* s, eq. 25 time constant (0: no smoothing) */
    double switch_pole; /* 1/s, eq. 22: G_S = p / (s + p) */
    double switch_tol;  /* V: eq. 22 is bypassed again once |u_S - u_PID| < switch_tol */
    PidAntiWindup aw;
    SchedSoft soft_mode;       /* LS: how eq. 22 reads (0 is taken as SCHED_SOFT_FILTER) */
    PidGains ls[AVSA_NMODELS]; /* LS gains (Table 3), paper units */
    GainTable table;           /* GAHAM gains, paper units */
    int has_map;               /* 0: eq. (4); 1: dv_map (an identified stiffness map) */
    double dv_map[2][4];       /* dV(S) cubics, CW then CCW, highest power first */
    double amp_tau;     /* s, GAHAM's A_r: 0 = |theta_ref|; > 0: its peak envelope, rising with
                       |theta_ref| at once and decaying with this time constant */
    SchedPreset preset; /* GAHAM: the integrator preset at a dV jump (0 is taken as off) */
    double
        preset_jump; /* V: a change of dV from one sample to the next of at least this is a jump */
    HamTable statics_model; /* the controller's models: the holding preset and the static
                               inverse solve eq. 10's statics of these */
    bool inverse; /* GAHAM: the PID's output is eq. 10's static output w (deg); the command is
                     the voltage whose statics give w (sched_static_inverse_cached) */
} SchedConfig;

/* The static inverse's blended statics at one dV (pid_sched.c): kept while dV stays. */
#define INVERSE_KNOTS 8
typedef struct {
    int valid;
    double dV, v_max;
    double m[6]; /* a1 a2 a3 r1 r2 r3 blended at dV */
    /* the statics' and the slope's constant parts, the same bits as computed in each call:
     * 3 r3, 2 r2 and (1 + a1 + a2 + a3) * 0 (the theta term of the static output w) */
    double r3x3, r2x2, theta0;
    /* knots of the outer branches [-v_max, u-] and [u+, v_max] and their statics */
    double u_knot[2][INVERSE_KNOTS + 1], w_knot[2][INVERSE_KNOTS + 1];
    double u_end[2][2];  /* the ends u0, u1 of branch b */
    int branch_ready[2]; /* the ends of branch b are found (when first needed at this dV) */
    unsigned knot_ready[2]; /* bit j: knot j of branch b is made (when a solve first reads it) */
    double w_lo, w_hi;   /* deg: the statics at +v_max and -v_max */
} InverseCache;

typedef struct {
    PidState pid[AVSA_NMODELS]; /* GAHAM uses pid[0]; LS runs all five */
    PidGains g;                 /* GAHAM: smoothed gains of the last sample */
    int active;                 /* LS: index 0..4 used in the last sample */
    double u_prev;              /* switch block output of the last sample, V */
    bool soft;                  /* LS: eq. 22 engaged in the last sample */
    double u_soft;  /* LS: eq. 22 filter output (bumpless: the jump left) of the last sample, V */
    double amp;     /* GAHAM: A_r of the last sample, deg */
    double dv_prev; /* dV of the last sample, V */
    LpAlphaCache gain_alpha, switch_alpha; /* eq. 25's and eq. 22's filter coefficients */
    InverseCache inverse;                  /* the static inverse's statics at the last dV */
} SchedState;

typedef struct {
    double u;      /* V, applied (clamped to +-v_max) */
    double w;      /* GAHAM with the static inverse: the PID's output (deg), else 0 */
    double u_raw;  /* V, before the clamp */
    double dV;     /* V, from eq. 4, clamped to [0, v_max] */
    double V1, V2; /* V */
    double A_r;    /* deg, the amplitude GAHAM schedules on (amp_tau = 0: |theta_ref|) */
    PidGains g;    /* gains in use (paper units) */
    int active;    /* LS: 1..5, GAHAM: 0 */
    bool soft;     /* LS: eq. 22 engaged */
} SchedOut;

/* eq. (4) with the branch of the desired position: CW if theta_ref > 0. */
double sched_dv(double theta_ref_deg, double stiffness_ref);

/* The state at rest before the first sample (the gains start at their
 * interpolated values for these references: no start-up transient). */
void sched_init(const SchedConfig *c, SchedState *s, double theta_ref_deg, double stiffness_ref);

/* The holding voltage (V) of the dV-interpolated Hammerstein model at theta (deg):
 * the root of r1 u + r2 u^2 + r3 u^3 = (1 + a1 + a2 + a3) theta (coefficients blended
 * as the plant blends its models) with a negative static slope, the one nearest u0:
 * sign changes on 96 equal intervals of +-v_max, then bisection (no libm: the firmware
 * gives the host's bits). Returns 0 and *u, or -1 when no such root lies within +-v_max. */
int sched_holding_voltage(const HamTable *t, double dV, double theta_deg, double u0, double v_max,
                          double *u);

/* The command u (V) whose blended eq. 10 statics r1 u + r2 u^2 + r3 u^3 equal w (deg):
 * w > 0 on the branch u in [-v_max, u-] and w < 0 on [u+, v_max], where u- < 0 < u+ are
 * the zeros of the static slope (0 when the slope at 0 is already negative): there the
 * statics are monotonic, so the root is unique; found from the branch's knots and four
 * Newton steps (no libm). w = 0 gives 0; w beyond what +-v_max reach gives -+v_max.
 * dV's blended statics and knots stay in *ic for the next call. */
double sched_static_inverse_cached(const HamTable *t, double dV, double w, double v_max,
                                   InverseCache *ic);

/* 0 if every model's statics fall over both outer branches (the statics positive at -v_max
 * and negative at +v_max, the slope negative on each branch, checked at 96 points), so that
 * the static inverse is defined; else the 1-based number of the first model that does not. */
int sched_inverse_check(const HamTable *t, double v_max);

/* One sample: outputs for these inputs and the state after it (s unchanged;
 * next may equal s). */
void sched_sample(const SchedConfig *c, const SchedState *s, double theta_ref_deg,
                  double stiffness_ref, double theta_deg, SchedOut *out, SchedState *next);

#endif
