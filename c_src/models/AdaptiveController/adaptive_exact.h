/* adaptive_exact.h - a fixed-cost integration of the estimator over one interval
 * (estimator_integrator = exact_linear), for targets without a double FPU. Plain C, no FMI.
 *
 * The filters xi_i = F[W_i] and zeta = F[r] are linear with inputs linear in time over
 * the interval: they are advanced exactly by the first-order-hold transition of F,
 *   s(t + tau) = Phi s + G0 u(t) + G1 du/dt,   [Phi G0 G1] = the top rows of
 *   exp([[A, b, 0], [0, 0, 1], [0, 0, 0]] tau)   (computed once per interval length).
 * eta enters as eta~ = eta - sum_i theta_i xi_i, for which eta~' = A eta~ - sum_i theta_i' xi_i
 * and e1 = a4 e - zeta_0 - eta~_0: the only stiff mode is e1 under the update law (its
 * rate is gamma |xi|^2 / m2, or xi'P xi / m2 for least squares). Each of N substeps is a
 * Strang splitting: half a substep of the linear part (exact), the update law over the
 * whole substep with the regressor xi frozen (exact: e1 decays as exp(-rho t) for the
 * gradient laws, as 1 / (1 + rho t / m2) for least squares, P by Sherman-Morrison), half
 * a substep of the linear part. Stable for any gain; second order in the substep.
 */
#ifndef ADAPTIVE_EXACT_H
#define ADAPTIVE_EXACT_H

#include "adaptive_core.h"

typedef struct {
    double tau;  /* half-substep length the matrices are for (0: none yet) */
    double a[4]; /* the filter they are for */
    double Phi[4][4], G0[4], G1[4];
} AcFoh;

/* Transition of F over tau (see above); returns 0, or -1 if the exponential failed. */
int ac_foh_prepare(const double a[4], double tau, AcFoh *f);

/* Integrate the estimator state z over [t0, t1] as ac_rhs describes it (error signal
 * augmented), in `substeps` Strang substeps; f is (re)prepared when the length differs.
 * Returns 0, or -1 if the transition could not be computed. */
int ac_integrate_exact(const AcHeld *held, AcFoh *f, int substeps, double t0, double t1,
                       double z[AC_NZ]);

#endif
