/* adaptive_sampled.h - the sampled-data pieces of the adaptive controller: gains
 * of the discrete-time error dynamics on the zero-order-hold plant, and the
 * one-step-ahead prediction of the measured state across a hold interval.
 * Plain C, no FMI.
 *
 * With the torque held over [t_k, t_k + h] and y'''' = lf4 + g u taken as constant
 * over the interval, the error chain E = [e, e', e'', e'''] is a quadruple integrator
 * sampled with a zero-order hold:
 *   E(k+1) = Ad E(k) + Bd w(k),  Ad = exp(A h),  Bd = [h^4/24, h^3/6, h^2/2, h],
 *   w = y'''' - yd''''.
 * w(k) = -Kd.E(k) with Kd from Ackermann's formula places the eigenvalues of
 * Ad - Bd Kd at z_i = exp(-pole_i h): the sampled loop then has the poles the
 * continuous design asked for, instead of the continuous gains' poles moved by the hold.
 */
#ifndef ADAPTIVE_SAMPLED_H
#define ADAPTIVE_SAMPLED_H

#include "adaptive_core.h"

/* Kd on [e, e', e'', e'''] for closed-loop eigenvalues exp(-poles[i] h); returns 0 on
 * success, -1 when h <= 0. */
int ac_discrete_gains(const double poles[4], double h, double Kd[4]);

/* The measurement and trajectory one hold interval ahead: the plant model with the
 * current estimate (K_hat(phi) limited to [K_min, K_max]), torque u held, integrated
 * by classical RK4 in `substeps` substeps; yd and its derivatives by their Taylor
 * expansion to the 4th derivative. */
void ac_predict(const AcParams *p, const double z[AC_NZ], const AcInputs *in, double u, double h,
                int substeps, AcInputs *next);

#endif
