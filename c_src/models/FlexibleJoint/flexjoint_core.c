#include <math.h>

#include "flexjoint_core.h"
#include "vsa_math.h"

int fj_nstates(const FjParams *p) { return p->antagonistic ? 8 : 5; }

double fj_stiffness(const FjStiffness *k, double phi) {
    double s = 0.0;
    for (int i = FJ_NCOEF - 1; i >= 0; i--) s = s * phi + k->c[i];
    return s;
}

/* One motor and its transmission: theta'' and tau_e' (the last three states
 * of a side are theta, thetadot, tau_e). */
static void side_rhs(const FjParams *p, int i, double q, double qd, const double *side, double tau,
                     double *dside) {
    double phi = q - side[0];
    dside[0] = side[1];
    dside[1] = (side[2] + tau - p->d_motor * side[1]) / p->B[i];
    dside[2] = fj_stiffness(&p->K[i], phi) * (qd - side[1]);
}

void fj_rhs(double t, const double *x, double *dxdt, void *ctx) {
    const FjInput *in = (const FjInput *)ctx;
    const FjParams *p = in->p;
    (void)t;
    dxdt[FJ_Q] = x[FJ_QD];
    dxdt[FJ_QD] =
        (-p->m * p->g * p->L * vsa_sin(x[FJ_Q]) - fj_tau_e_total(p, x) - p->d_link * x[FJ_QD]) /
        p->M;
    side_rhs(p, 0, x[FJ_Q], x[FJ_QD], x + FJ_TH1, in->tau[0], dxdt + FJ_TH1);
    if (p->antagonistic) side_rhs(p, 1, x[FJ_Q], x[FJ_QD], x + FJ_TH2, in->tau[1], dxdt + FJ_TH2);
}

double fj_tau_e_total(const FjParams *p, const double *x) {
    return x[FJ_TE1] + (p->antagonistic ? x[FJ_TE2] : 0.0);
}

double fj_stiffness_total(const FjParams *p, const double *x) {
    double k = fj_stiffness(&p->K[0], x[FJ_Q] - x[FJ_TH1]);
    if (p->antagonistic) k += fj_stiffness(&p->K[1], x[FJ_Q] - x[FJ_TH2]);
    return k;
}
