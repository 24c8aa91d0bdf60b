/* rk45.c - Dormand-Prince 5(4): 7 stages, first-same-as-last, local
 * extrapolation (the 5th-order solution is propagated), error estimated
 * from the difference to the embedded 4th-order one. */
#include <float.h>
#include <math.h>

#include "rk45.h"
#include "vsa_math.h"

/* Butcher tableau (Dormand & Prince 1980). */
static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561,
                    A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784,
                    B6 = 11.0 / 84;
/* b - b_hat: weights of the error estimate */
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;

static const double SAFETY = 0.9, GROW_MAX = 5.0, SHRINK_MIN = 0.2;

static int all_finite(int n, const double *v) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static double initial_step(int n, const double *x, const double *f0, const Rk45Options *o) {
    double d0 = 0.0, d1 = 0.0;
    for (int i = 0; i < n; i++) {
        double sc = o->atol + o->rtol * fabs(x[i]);
        d0 += (x[i] / sc) * (x[i] / sc);
        d1 += (f0[i] / sc) * (f0[i] / sc);
    }
    d0 = sqrt(d0 / n);
    d1 = sqrt(d1 / n);
    return (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
}

Rk45Result rk45_integrate(Rk45Rhs f, void *ctx, int n, double *x, double t0, double t1,
                          const Rk45Options *opt, double *h, Rk45Stats *stats) {
    double k1[RK45_MAX_DIM], k2[RK45_MAX_DIM], k3[RK45_MAX_DIM], k4[RK45_MAX_DIM];
    double k5[RK45_MAX_DIM], k6[RK45_MAX_DIM], k7[RK45_MAX_DIM], y[RK45_MAX_DIM];
    double xn[RK45_MAX_DIM];
    double t = t0, hh;
    int last_rejected = 0;

    stats->accepted = stats->rejected = 0;
    stats->t_reached = t0;
    if (n < 1 || n > RK45_MAX_DIM || !(t1 >= t0) || !(opt->rtol > 0.0) || !(opt->atol > 0.0) ||
        opt->max_steps < 1)
        return RK45_BAD_ARGUMENT;
    if (t1 == t0) return RK45_OK;

    f(t, x, k1, ctx);
    if (!all_finite(n, k1)) return RK45_NOT_FINITE;
    hh = (*h > 0.0 && isfinite(*h)) ? *h : initial_step(n, x, k1, opt);

    while (t < t1) {
        if (stats->accepted + stats->rejected >= opt->max_steps) return RK45_TOO_MANY_STEPS;
        if (hh < 16.0 * DBL_EPSILON * fmax(fabs(t), fabs(t1 - t0))) return RK45_STEP_TOO_SMALL;
        /* land exactly on t1: cut the step, or stretch it slightly rather
         * than leave a sliver of less than 1% of a step */
        int final = (t + hh * 1.01 >= t1);
        double step = final ? t1 - t : hh;
        int i;

        for (i = 0; i < n; i++) y[i] = x[i] + step * A21 * k1[i];
        f(t + C2 * step, y, k2, ctx);
        for (i = 0; i < n; i++) y[i] = x[i] + step * (A31 * k1[i] + A32 * k2[i]);
        f(t + C3 * step, y, k3, ctx);
        for (i = 0; i < n; i++) y[i] = x[i] + step * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        f(t + C4 * step, y, k4, ctx);
        for (i = 0; i < n; i++)
            y[i] = x[i] + step * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        f(t + C5 * step, y, k5, ctx);
        for (i = 0; i < n; i++)
            y[i] =
                x[i] + step * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        f(t + step, y, k6, ctx);
        for (i = 0; i < n; i++)
            xn[i] = x[i] + step * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        f(t + step, xn, k7, ctx);

        double err = 0.0;
        for (i = 0; i < n; i++) {
            double sc = opt->atol + opt->rtol * fmax(fabs(x[i]), fabs(xn[i]));
            double ei =
                step *
                (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]) / sc;
            err += ei * ei;
        }
        err = sqrt(err / n);
        if (!isfinite(err) || !all_finite(n, xn) || !all_finite(n, k7)) {
            /* treat like a failed error test: a smaller step may stay finite */
            stats->rejected++;
            hh = step * SHRINK_MIN;
            last_rejected = 1;
            continue;
        }
        double fac = err > 0.0 ? SAFETY * vsa_pow(err, -0.2) : GROW_MAX;
        fac = fmin(GROW_MAX, fmax(SHRINK_MIN, fac));
        if (err <= 1.0) {
            stats->accepted++;
            t = final ? t1 : t + step;
            for (i = 0; i < n; i++) {
                x[i] = xn[i];
                k1[i] = k7[i];
            }
            stats->t_reached = t;
            /* the cut final step says little about the natural size */
            if (!final) hh = step * (last_rejected ? fmin(1.0, fac) : fac);
            last_rejected = 0;
        } else {
            stats->rejected++;
            hh = step * fac;
            last_rejected = 1;
        }
    }
    *h = hh;
    return RK45_OK;
}

const char *rk45_result_text(Rk45Result r) {
    switch (r) {
    case RK45_OK: return "ok";
    case RK45_TOO_MANY_STEPS: return "the substep limit was reached before the end of the step";
    case RK45_STEP_TOO_SMALL: return "the substep size fell below the resolution of time";
    case RK45_NOT_FINITE: return "the right-hand side is not finite (NaN or inf)";
    case RK45_BAD_ARGUMENT: return "bad arguments (dimension, interval or tolerances)";
    }
    return "unknown result";
}
