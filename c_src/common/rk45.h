/* rk45.h - Dormand-Prince 5(4) embedded Runge-Kutta pair with error control.
 * Integrates x' = f(t, x) from t0 to exactly t1 (the last substep is cut to
 * land on t1). No FMI in here; no allocation (n <= RK45_MAX_DIM). */
#ifndef RK45_H
#define RK45_H

#define RK45_MAX_DIM 48

typedef void (*Rk45Rhs)(double t, const double *x, double *dxdt, void *ctx);

typedef struct {
    double rtol;    /* relative tolerance per component (> 0) */
    double atol;    /* absolute tolerance per component (> 0) */
    long max_steps; /* accepted + rejected substeps allowed for one call (>= 1) */
} Rk45Options;

typedef enum {
    RK45_OK = 0,
    RK45_TOO_MANY_STEPS, /* max_steps used up before t1 */
    RK45_STEP_TOO_SMALL, /* the step size fell below the resolution of t */
    RK45_NOT_FINITE,     /* the right-hand side returned NaN or inf */
    RK45_BAD_ARGUMENT    /* n out of range, t1 < t0, or a bad option */
} Rk45Result;

typedef struct {
    long accepted, rejected; /* substeps of the last call */
    double t_reached;        /* where the last call stopped (t1 on success) */
} Rk45Stats;

/* Advance x (length n) from t0 to t1. *h is the first trial step size
 * (<= 0: chosen automatically) and on return the suggested next one, so a
 * caller can keep it between calls. On failure x holds the state at
 * stats->t_reached. */
Rk45Result rk45_integrate(Rk45Rhs f, void *ctx, int n, double *x, double t0, double t1,
                          const Rk45Options *opt, double *h, Rk45Stats *stats);

/* A short English reason for a result, for log messages. */
const char *rk45_result_text(Rk45Result r);

#endif
