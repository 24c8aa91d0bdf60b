#include <math.h>
#include <string.h>

#include "adaptive_exact.h"
#include "matrix_exp.h"
#include "vsa_math.h"

int ac_foh_prepare(const double a[4], double tau, AcFoh *f) {
    double M[MEXP_MAX][MEXP_MAX], E[MEXP_MAX][MEXP_MAX];
    memset(M, 0, sizeof M);
    for (int i = 0; i < 3; i++) M[i][i + 1] = tau; /* controllable form of F, s[0] = output */
    M[3][0] = -a[3] * tau;
    M[3][1] = -a[2] * tau;
    M[3][2] = -a[1] * tau;
    M[3][3] = -a[0] * tau;
    M[3][4] = a[3] * tau; /* b: the input u */
    M[4][5] = tau;        /* u' = its slope, held */
    if (matrix_exp(6, M, E) != 0) return -1;
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) f->Phi[i][j] = E[i][j];
        f->G0[i] = E[i][4];
        f->G1[i] = E[i][5];
    }
    f->tau = tau;
    memcpy(f->a, a, sizeof f->a);
    return 0;
}

/* s <- Phi s + G0 u + G1 du over one half substep */
static void foh(const AcFoh *f, double *s, double u, double du) {
    double x[4];
    for (int i = 0; i < 4; i++)
        x[i] = f->Phi[i][0] * s[0] + f->Phi[i][1] * s[1] + f->Phi[i][2] * s[2] +
               f->Phi[i][3] * s[3] + f->G0[i] * u + f->G1[i] * du;
    memcpy(s, x, sizeof x);
}

/* The linear part over a half substep from time offset s0 (inputs at t0 + s0). */
static void linear_half(const AcHeld *h, const AcFoh *f, double s0, double *z, double *et) {
    for (int i = 0; i < h->p->n; i++) foh(f, z + AC_XI(i), h->W[i] + h->dW[i] * s0, h->dW[i]);
    foh(f, z + AC_ZETA, h->r + h->dr * s0, h->dr);
    foh(f, et, 0.0, 0.0);
}

/* The update law over dt with the regressor frozen; returns nothing, moves theta, P, eta~. */
static void update_exact(const AcHeld *h, double e, double dt, double *z, double *et) {
    const AcParams *p = h->p;
    int n = p->n;
    double reg[AC_MAXP], dth[AC_MAXP], rr = 0.0;
    for (int i = 0; i < n; i++) {
        reg[i] = z[AC_XI(i)];
        rr += reg[i] * reg[i];
    }
    double m2 = 1.0 + rr, e1 = p->a[3] * e - z[AC_ZETA] - et[0];
    if (p->law == AC_LEAST_SQUARES) {
        double *P = z + AC_P, Pr[AC_MAXP], rho = 0.0;
        for (int i = 0; i < n; i++) {
            Pr[i] = 0.0;
            for (int j = 0; j < n; j++) Pr[i] += P[i * AC_MAXP + j] * reg[j];
            rho += reg[i] * Pr[i];
        }
        double q = (dt / m2) / (1.0 + rho * dt / m2);
        for (int i = 0; i < n; i++) {
            dth[i] = -Pr[i] * e1 * q;
            for (int j = 0; j < n; j++) P[i * AC_MAXP + j] -= Pr[i] * Pr[j] * q;
        }
    } else {
        double k = p->law == AC_UNNORMALIZED ? p->gamma : p->gamma / m2, rho = k * rr;
        double f = rho * dt < 1e-9 ? dt : -vsa_expm1(-rho * dt) / rho; /* integral of exp(-rho t) */
        for (int i = 0; i < n; i++) dth[i] = -k * reg[i] * e1 * f;
    }
    if (p->estimator == AC_SCALAR) { /* projection onto [K_min, K_max] */
        double th = z[AC_TH] + dth[0];
        th = th < p->K_min ? p->K_min : (th > p->K_max ? p->K_max : th);
        dth[0] = th - z[AC_TH];
    }
    for (int i = 0; i < n; i++) {
        z[AC_TH + i] += dth[i];
        for (int j = 0; j < 4; j++) et[j] -= z[AC_XI(i) + j] * dth[i];
    }
}

int ac_integrate_exact(const AcHeld *h, AcFoh *f, int substeps, double t0, double t1,
                       double z[AC_NZ]) {
    const AcParams *p = h->p;
    int n = p->n, N = substeps < 1 ? 1 : substeps;
    double dt = (t1 - t0) / N, tau = 0.5 * dt, et[4];
    if (!(dt > 0.0)) return 0;
    /* the same length up to rounding (t1 - t0 is not h to the last bit): keep the matrices */
    if (!(fabs(f->tau - tau) <= 1e-9 * tau) || memcmp(f->a, p->a, sizeof f->a) != 0)
        if (ac_foh_prepare(p->a, tau, f) != 0) return -1;
    for (int j = 0; j < 4; j++) { /* eta~ = eta - theta.xi */
        et[j] = z[AC_ETA + j];
        for (int i = 0; i < n; i++) et[j] -= z[AC_TH + i] * z[AC_XI(i) + j];
    }
    double s = t0 - h->t0; /* offset of the interval's start in the interpolation */
    for (int k = 0; k < N; k++) {
        linear_half(h, f, s, z, et);
        if (!h->freeze) update_exact(h, h->e + h->de * (s + tau), dt, z, et);
        linear_half(h, f, s + tau, z, et);
        s += dt;
    }
    for (int j = 0; j < 4; j++) {
        z[AC_ETA + j] = et[j];
        for (int i = 0; i < n; i++) z[AC_ETA + j] += z[AC_TH + i] * z[AC_XI(i) + j];
    }
    return 0;
}
