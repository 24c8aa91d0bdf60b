/* avsa_map.c - see avsa_map.h */
#include "avsa_map.h"

#include <math.h>

/* eq. (4): dV = c3 S^3 + c2 S^2 + c1 S + c0, per branch */
static const double EQ4[2][4] = {
    {1.682e-5, -7.392e-4, 0.08132, -4.416e-4}, /* CW */
    {3.199e-5, -3.313e-3, 0.199, 0.05393},     /* CCW */
};

static double eq4(const double *c, double S) { return ((c[0] * S + c[1]) * S + c[2]) * S + c[3]; }

static double eq4_slope(const double *c, double S) {
    return (3.0 * c[0] * S + 2.0 * c[1]) * S + c[2];
}

double avsa_cubic(const double c[4], double S) { return eq4(c, S); }

double avsa_dv_from_stiffness(AvsaBranch branch, double S) {
    return eq4(EQ4[branch == AVSA_CW ? 0 : 1], S);
}

double avsa_stiffness_from_dv(AvsaBranch branch, double dV) {
    const double *c = EQ4[branch == AVSA_CW ? 0 : 1];
    double lo = 0.0, hi = 50.0, S;
    int i;
    if (!isfinite(dV)) return dV;
    /* bracket the root: the cubic is increasing, so widen until it changes sign */
    while (eq4(c, lo) > dV) lo = 2.0 * lo - 50.0;
    while (eq4(c, hi) < dV) hi = 2.0 * hi + 50.0;
    S = lo + (hi - lo) * 0.5;
    for (i = 0; i < 200; i++) {
        double f = eq4(c, S) - dV;
        double next;
        if (f == 0.0) return S;
        if (f < 0.0) lo = S;
        else hi = S;
        next = S - f / eq4_slope(c, S);
        /* Newton where it stays inside the bracket, bisection otherwise */
        if (!(next > lo && next < hi)) next = lo + (hi - lo) * 0.5;
        if (next == S || next == lo || next == hi) return next;
        S = next;
    }
    return S;
}

int avsa_split(double u, double dV, double v_max, double *V1, double *V2) {
    int clamped = 0;
    double lead;
    if (u > v_max) {
        u = v_max;
        clamped = 1;
    }
    if (u < -v_max) {
        u = -v_max;
        clamped = 1;
    }
    if (dV > v_max) {
        dV = v_max;
        clamped = 1;
    }
    if (dV < 0.0) {
        dV = 0.0;
        clamped = 1;
    }
    lead = fabs(u);
    if (u >= 0.0) {
        *V1 = lead;
        *V2 = lead - dV;
    } else {
        *V2 = lead;
        *V1 = lead - dV;
    }
    return clamped;
}

void avsa_combine(double V1, double V2, double *u, double *dV) {
    if (V1 >= V2) {
        *u = V1;
        *dV = V1 - V2;
    } else {
        *u = -V2;
        *dV = V2 - V1;
    }
}
