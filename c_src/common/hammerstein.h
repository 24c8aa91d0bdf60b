/* hammerstein.h - the paper's Hammerstein models, eq. (10) with Table 1.
 *
 *   y(t) = -a1 y(t-1) - a2 y(t-2) - a3 y(t-3) + r1 u(t-1) + r2 u(t-1)^2 + r3 u(t-1)^3
 *
 * y in degrees (CW positive), u in volts, one sample = 12 ms. One state struct
 * and a step function, no globals, no FMI: the AVSA plant FMU and the PID
 * tuning batch evaluator run the same code.
 */
#ifndef HAMMERSTEIN_H
#define HAMMERSTEIN_H

#include <stdbool.h>

#include "avsa_schedule.h"

#define HAM_TS 0.012 /* s: the sample time Table 1 was identified at */

typedef struct {
    double a[3]; /* a1, a2, a3 */
    double r[3]; /* r1, r2, r3 */
} HamCoeffs;

typedef struct {
    HamCoeffs m[AVSA_NMODELS]; /* dV = 1..5 V */
} HamTable;

/* The past outputs the next sample needs (degrees), newest first. */
typedef struct {
    double y[3];  /* y(t-1), y(t-2), y(t-3) */
    bool at_stop; /* the last sample ended on a stop */
} HamState;

/* Table 1 as published. */
void ham_table_published(HamTable *t);

/* The integrator-corrected variant: a3 := -(1 + a1 + a2) in every model, which
 * puts the near-1 pole of each linear part exactly on z = 1 (the printed
 * rounding decides its side of the circle: docs/sources.md). */
void ham_table_integrator_corrected(HamTable *t);

/* Link at rest at y0 (degrees): all past outputs equal y0. limit_deg > 0. */
void ham_rest(HamState *s, double y0_deg, double limit_deg);

/* eq. (10) for one model on the state's history, evaluated exactly as
 *   u2 = u*u; u3 = u2*u;
 *   y = -a1*y1 - a2*y2 - a3*y3 + r1*u + r2*u2 + r3*u3   (left to right)
 * so that an independent implementation can reproduce it bit for bit. */
double ham_eq10(const HamCoeffs *c, const HamState *s, double u);

/* One 12 ms sample with input u (volts) held over it: the scheduled model
 * (or blend (1-w)*y_lo + w*y_hi) gives the new output. If it reaches a stop
 * (|y| >= limit_deg) the link rests there: y and the whole history become
 * +-limit_deg and at_stop is set. Returns the new y (degrees). */
double ham_step(HamState *s, const HamTable *t, AvsaPick pick, double u, double limit_deg);

#endif
