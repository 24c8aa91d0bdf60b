/* vsa_math.h - the elementary functions of the numerical cores, computed the same
 * way on every platform.
 *
 * Why not libm: glibc, mingw-w64's libm and newlib round exp, sin, cos and pow
 * differently in the last bit at some arguments, so the same FMU gave other last
 * bits on Windows, in the firmware and on Linux, and closed loops amplified them.
 * These functions use IEEE-754 double + - * / only (correctly rounded on every
 * platform we build for), so they return the same bits everywhere as long as the
 * compiler fuses no multiply-add (-ffp-contract=off in every build) and keeps no
 * excess precision (FLT_EVAL_METHOD == 0, checked in vsa_math.c).
 *
 * Accuracy (tests/test_vsa_math.py against mpmath; figures in c_src/README.md):
 * below 0.75 ulp on the ranges the models use and on the edge cases tested.
 * Special values follow C99 Annex F: NaN in -> NaN out, exp(-inf) = 0,
 * exp overflow -> +inf, underflow -> subnormal or +0, expm1(-0) = -0,
 * sin(-0) = -0, sin/cos(+-inf) = NaN, and pow's cases of Annex F.9.4.4.
 * Ranges: exp, expm1, pow: the whole double range (subnormal results rounded
 * twice, within 1 ulp of the subnormal grid). sin, cos: accurate for
 * |x| < 2^50 (1.1e15 rad); beyond, where one ulp of x is already more than
 * 0.25 rad, the result is still in [-1, 1] and the same on every platform but
 * not the sine of x (no Payne-Hanek reduction): see vsa_math.c.
 */
#ifndef VSA_MATH_H
#define VSA_MATH_H

double vsa_exp(double x);
double vsa_expm1(double x);
double vsa_sin(double x);
double vsa_cos(double x);
double vsa_pow(double x, double y);

#endif
