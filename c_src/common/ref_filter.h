/* ref_filter.h - the low-pass filter every position reference passes through.
 *
 * Unity-gain critically damped filter of order 1 or 2,
 *   H1(s) = 1 / (tau s + 1),   H2(s) = 1 / (tau s + 1)^2,
 * advanced exactly over a step h with the input held (zero-order hold), so the
 * result does not depend on how the interval is cut into steps of equal input.
 * tau = 0 passes the input through. Used by the Signals FMU and by the PID
 * tuning tool, so the gains are tuned on the reference the scenarios use. */
#ifndef REF_FILTER_H
#define REF_FILTER_H

typedef struct {
    int order;            /* 1 or 2 */
    double tau;           /* s, >= 0 */
    double y;             /* output */
    double dy;            /* its derivative (order 2) */
    double e_tau, e_h, e; /* exp(-h / tau) of the last (tau, h): computed once, not per step */
} RefFilter;

void ref_filter_init(RefFilter *f, int order, double tau, double y0);
/* Advance by h > 0 with input u held; returns the output at the end. */
double ref_filter_step(RefFilter *f, double u, double h);
double ref_filter_output(const RefFilter *f, double u);

#endif
