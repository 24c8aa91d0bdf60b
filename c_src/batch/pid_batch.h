/* pid_batch.h - the tuning's batch evaluator: closed-loop step responses of
 * the PIDScheduler core (pid_sched.c, as in the FMU) on one Hammerstein model
 * (hammerstein.c, as in the AVSAPlant FMU), for many gain sets per call.
 * Loaded by orchestration/studies/tuning/ through ctypes; no FMI, no globals.
 *
 * One evaluation, sample k = 0 .. n_steps-1 (Ts apart), the order the master
 * steps the loop in:
 *   r(k)      reference: a step 0 -> A_r at t = 0 through the Signals filter
 *             (ref_filter.c, order ref_order, tau ref_tau; tau = 0: a raw step);
 *             with reversal, a second step A_r -> -A_r half way (one period of
 *             the paper's square references: the loop leaves a held position)
 *   theta(k)  the Hammerstein model's output (deg), at rest at 0 for k = 0
 *   u(k)      sched_sample(GAHAM, every table point = the candidate gains),
 *             reaching the plant as latency_mode says (below)
 *   (V1, V2)  avsa_split, read back by avsa_combine as the plant does
 *   theta(k+1) = ham_step(plant model, u(k))
 */
#ifndef PID_BATCH_H
#define PID_BATCH_H

typedef struct {
    int model;            /* Table 1 column 0..4 (dV = 1..5 V) */
    int corrected;        /* 0: Table 1 as published, 1: integrator-corrected */
    int anti_windup;      /* PID_AW_NONE = 1, PID_AW_CLAMP = 2 */
    int ref_order;        /* 1 or 2 */
    int n_steps;          /* samples per evaluation */
    int reversal;         /* 1: the raw reference steps to -A_r at sample n_steps / 2 */
    double A_r;           /* deg, step amplitude (CW positive) */
    double ref_tau;       /* s, reference filter time constant (0: raw step) */
    double v_max;         /* V */
    double Ts;            /* s */
    double limit_deg;     /* deg, link stops */
    double settle_time;   /* s, final window of the steady-state metric */
    const double *coeffs; /* NULL: Table 1; else 30 values a1 a2 a3 r1 r2 r3 for dV = 1..5
                             (identified models, e.g. cosim identify's parameter set) */
    /* appended: the uncertainty the robust tuning scores each candidate over */
    int latency_mode; /* BATCH_LAT_NONE, BATCH_LAT_JACOBI or BATCH_LAT_DELAY */
    double latency;  /* BATCH_LAT_DELAY: samples, 0 <= latency <= BATCH_MAX_DELAY (fractional ok) */
    int plant_model; /* Table 1 column of the plant (-1: the same as model) */
    double plant_w;  /* plant = (1 - w) model[plant_model] + w model[plant_model + 1], 0 <= w < 1 */
    int plant_before; /* -1, or the Table 1 column of the plant over the first half of each
                           plateau (a stiffness step half way: the holding voltage jumps) */
    /* appended: a scenario instead of the square period (all NULL: the square period).
     * Then r(k) = scen_r[k], the controller gets stiffness_ref scen_S[k] (eq. 4 gives its
     * dV), the plant's model follows the dV of the voltages it receives (interpolated, as
     * the AVSAPlant FMU's default schedule) and the measurement is the model's output plus
     * the springs' deflection under the external torque scen_tau[k], tau / S_held, with S_held
     * the plant's stiffness after the last sample (eq. 4 from the applied dV, the branch of the
     * model's position), at least BATCH_STIFFNESS_MIN, BATCH_STIFFNESS_START before the first:
     * as the AVSAPlant FMU with its defaults (JACOBI: scen_tau[k-1], the force a Jacobi master
     * set one sample earlier). The link starts at rest at theta0. model,
     * plant_model, plant_w, plant_before, A_r, reversal are not used. */
    const double *scen_r;   /* n_steps position references, deg (already filtered) */
    const double *scen_S;   /* n_steps stiffness references, N.m/rad */
    const double *scen_tau; /* n_steps external torques r_lever F_dist, N.m (NULL: none) */
    double theta0;          /* deg */
    double amp_tau;     /* s, the controller's amplitude envelope (pid_sched.h; 0: |theta_ref|) */
    int preset;         /* the integrator preset at a dV jump (pid_sched.h SchedPreset; 0: off); the
                       holding preset solves the statics of Table 1 or coeffs (not corrected) */
    double preset_jump; /* V, the dV change that counts as a jump */
    int inverse;        /* 1: the static inverse (pid_sched.h; the statics of Table 1 or coeffs,
                    not corrected), the gains act on eq. 10's static output; 0: off */
} BatchSpec;

/* How the controller's command reaches the plant at sample k:
 *   NONE    u(k) = C(state k, inputs k): the Gauss-Seidel master (the paper's loop)
 *   JACOBI  exactly what a Jacobi master (libcosim's fixed step too) does with the
 *           PIDScheduler FMU: the plant gets the output read right after the
 *           controller committed sample k-1, i.e. C(state k, inputs k-1)
 *   DELAY   u(k) = C(state k-n, inputs k-n) for latency = n (an integer: the
 *           pipelined HIL exchange or a delayed connection); a fraction f of a
 *           sample between n and n + 1 blends the two commands' static outputs:
 *           x = (1 - f) NL(u(k-n)) + f NL(u(k-n-1)) (the old command held for a
 *           fraction f of the sample, the linear part sees the mean). */
enum { BATCH_LAT_NONE = 0, BATCH_LAT_JACOBI = 1, BATCH_LAT_DELAY = 2 };
#define BATCH_MAX_DELAY       3
#define BATCH_STIFFNESS_MIN   5.0 /* N.m/rad, AVSAPlant's stiffness_min default */
#define BATCH_STIFFNESS_START 5.0 /* N.m/rad, AVSAPlant's stiffness_start default */

/* metrics per gain set, in this order */
enum {
    PB_LITERAL = 0,   /* RMSE of the eq. (24)-filtered error, deg */
    PB_RMSE = 1,      /* RMSE of the error, deg */
    PB_DU_RMS = 2,    /* RMS of the applied voltage increment u(k) - u(k-1), V */
    PB_SS_ERR = 3,    /* RMS error over the last settle_time (of each half with reversal), deg */
    PB_OVERSHOOT = 4, /* max(|theta| - A_r, 0), deg */
    PB_SAT_FRAC = 5,  /* fraction of samples with |u| > v_max */
    PB_NMETRICS = 6
};

/* gains: n rows of (P, I, D, N) in V/deg, V/(deg s), V s/deg, 1/s;
 * metrics: n rows of PB_NMETRICS. Returns 0, or -1 on a bad spec. */
int pid_batch_eval(const BatchSpec *spec, int n, const double *gains, double *metrics);

/* As pid_batch_eval with a whole GAHAM table per candidate: tables holds n rows of
 * 5 x 9 x 4 values (dV = 1..5 outer, A_r = 10..90, then P I D N). */
int pid_batch_eval_tables(const BatchSpec *spec, int n, const double *tables, double *metrics);

/* One evaluation with its signals (each n_steps long): r, theta in deg, u in V. */
int pid_batch_trace(const BatchSpec *spec, const double *gains, double *r, double *theta,
                    double *u);
int pid_batch_trace_table(const BatchSpec *spec, const double *table, double *r, double *theta,
                          double *u);

#endif
