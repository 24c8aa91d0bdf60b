/* linear_models.h - the paper's linear models G_i(s), eq. (5), simulated in
 * continuous time with the input held over each step.
 *
 * Every G_i is written as one third-order system in observer canonical form,
 *
 *   G(s) = (b2 s^2 + b1 s + b0) / (s^3 + a2 s^2 + a1 s + a0)
 *   x1' = -a2 x1 + x2 + b2 u,  x2' = -a1 x1 + x3 + b1 u,  x3' = -a0 x1 + b0 u,  y = x1,
 *
 * so all five share one state whose first component is the link position
 * (degrees). Switching or blending the coefficients never moves the state:
 * the position stays continuous. The second-order G4, G5 are made third order
 * by the exact factor (s + p)/(s + p): same transfer function, plus an
 * uncontrollable mode at -p that decays whatever a switch leaves in x3.
 * Blending between neighbours interpolates the coefficients linearly, like
 * the Hammerstein blend (which is linear in its coefficients too).
 *
 * A step of length h is exact for an input held over it (zero-order hold):
 * x(t+h) = Phi x(t) + Gam u, with [Phi Gam; 0 1] = exp([A B; 0 0] h) from
 * matrix_exp.c. Plain C, no FMI.
 */
#ifndef LINEAR_MODELS_H
#define LINEAR_MODELS_H

#include "avsa_schedule.h"

/* A transfer function as printed: (n2 s^2 + n1 s + n0) / (d3 s^3 + d2 s^2 + d1 s + d0) */
typedef struct {
    double num[3]; /* n0, n1, n2 */
    double den[4]; /* d0, d1, d2, d3 */
} LinTf;

/* The monic third-order form used for simulation. */
typedef struct {
    double a[3]; /* a0, a1, a2 */
    double b[3]; /* b0, b1, b2 */
} LinObs;

typedef struct {
    double x[3]; /* observer-form state; x[0] is the position (degrees) */
} LinState;

/* eq. (5) as published, G1..G5 (index 0..4). */
void lin_tf_published(LinTf g[AVSA_NMODELS]);

/* Third-order monic form of g; second-order g (d3 = 0) is padded by (s + pad_pole).
 * Returns 0, or -1 if g is not strictly proper of order 2 or 3 (d3 = 0 needs
 * n2 = 0 and d2 != 0). */
int lin_to_obs(const LinTf *g, double pad_pole, LinObs *o);

/* The coefficients the schedule picks: (1 - w) * o[lo] + w * o[lo + 1]. */
LinObs lin_blend(const LinObs o[AVSA_NMODELS], AvsaPick pick);

/* Rest at position y (degrees) under input u: y' = y'' = 0. */
void lin_rest(LinState *s, const LinObs *o, double y, double u);

/* dx/dt of the observer form (the equations above) at input u. */
void lin_derivatives(const LinState *s, const LinObs *o, double u, double dx[3]);

/* Advance by h seconds with u held. Returns 0, or -1 if the exponential
 * failed (non-finite coefficients or h). */
int lin_step(LinState *s, const LinObs *o, double h, double u);

#endif
