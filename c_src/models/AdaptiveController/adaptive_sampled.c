#include <math.h>
#include <string.h>

#include "adaptive_sampled.h"
#include "vsa_math.h"

int ac_discrete_gains(const double poles[4], double h, double Kd[4]) {
    if (!(h > 0.0)) return -1;
    double Ad[4][4] = {{0}}, Bd[4],
           f[5] = {1.0, h, h * h / 2.0, h * h * h / 6.0, h * h * h * h / 24.0};
    for (int i = 0; i < 4; i++) {
        for (int j = i; j < 4; j++) Ad[i][j] = f[j - i];
        Bd[i] = f[4 - i];
    }
    /* desired characteristic polynomial prod (z - z_i) = z^4 + c[1] z^3 + ... + c[4] */
    double c[5] = {1.0, 0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < 4; i++) {
        double zi = vsa_exp(-poles[i] * h);
        for (int k = i + 1; k >= 1; k--) c[k] -= zi * c[k - 1];
    }
    /* Ackermann: Kd = e4' C^-1 phi(Ad), C = [Bd, Ad Bd, Ad^2 Bd, Ad^3 Bd]. Solve C' x = e4. */
    double C[4][4], col[4], tmp[4];
    memcpy(col, Bd, sizeof col);
    for (int j = 0; j < 4; j++) {
        for (int i = 0; i < 4; i++) C[i][j] = col[i];
        for (int i = 0; i < 4; i++) {
            tmp[i] = 0.0;
            for (int l = 0; l < 4; l++) tmp[i] += Ad[i][l] * col[l];
        }
        memcpy(col, tmp, sizeof col);
    }
    double S[4][5]; /* [C' | e4], Gaussian elimination with partial pivoting */
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) S[i][j] = C[j][i];
        S[i][4] = i == 3 ? 1.0 : 0.0;
    }
    for (int col_i = 0; col_i < 4; col_i++) {
        int piv = col_i;
        for (int i = col_i + 1; i < 4; i++)
            if (fabs(S[i][col_i]) > fabs(S[piv][col_i])) piv = i;
        for (int j = 0; j < 5; j++) {
            double t = S[col_i][j];
            S[col_i][j] = S[piv][j];
            S[piv][j] = t;
        }
        for (int i = 0; i < 4; i++) {
            if (i == col_i) continue;
            double fct = S[i][col_i] / S[col_i][col_i];
            for (int j = col_i; j < 5; j++) S[i][j] -= fct * S[col_i][j];
        }
    }
    double x[4];
    for (int i = 0; i < 4; i++) x[i] = S[i][4] / S[i][i];
    /* phi(Ad) = Ad^4 + c1 Ad^3 + c2 Ad^2 + c3 Ad + c4 I, by Horner */
    double P[4][4], T[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) P[i][j] = i == j ? 1.0 : 0.0;
    for (int k = 1; k <= 4; k++) {
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) {
                T[i][j] = 0.0;
                for (int l = 0; l < 4; l++) T[i][j] += P[i][l] * Ad[l][j];
            }
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) P[i][j] = T[i][j] + (i == j ? c[k] : 0.0);
    }
    for (int j = 0; j < 4; j++) {
        Kd[j] = 0.0;
        for (int i = 0; i < 4; i++) Kd[j] += x[i] * P[i][j];
    }
    return 0;
}

typedef struct {
    const AcParams *p;
    const double *th;
    double u;
} PredCtx;

static void model_rhs(const PredCtx *c, const double *x, double *dx) {
    const AcParams *p = c->p;
    double phi = x[0] - x[2], K = c->th[0], r = phi / p->phi_scale, ri = 1.0;
    if (p->estimator == AC_POLYNOMIAL)
        for (int i = 1; i < p->n; i++) {
            ri *= r;
            K += c->th[i] * ri;
        }
    K = K < p->K_min ? p->K_min : (K > p->K_max ? p->K_max : K);
    dx[0] = x[1];
    dx[1] = (-p->m * p->g * p->L * vsa_sin(x[0]) - x[4]) / p->M;
    dx[2] = x[3];
    dx[3] = (x[4] + c->u) / p->B;
    dx[4] = K * (x[1] - x[3]);
}

void ac_predict(const AcParams *p, const double z[AC_NZ], const AcInputs *in, double u, double h,
                int substeps, AcInputs *next) {
    PredCtx c = {p, z + AC_TH, u};
    double x[5] = {in->q, in->qd, in->theta, in->thetad, in->tau_e}, k1[5], k2[5], k3[5], k4[5],
           y[5];
    double hs = h / substeps;
    for (int s = 0; s < substeps; s++) {
        model_rhs(&c, x, k1);
        for (int i = 0; i < 5; i++) y[i] = x[i] + 0.5 * hs * k1[i];
        model_rhs(&c, y, k2);
        for (int i = 0; i < 5; i++) y[i] = x[i] + 0.5 * hs * k2[i];
        model_rhs(&c, y, k3);
        for (int i = 0; i < 5; i++) y[i] = x[i] + hs * k3[i];
        model_rhs(&c, y, k4);
        for (int i = 0; i < 5; i++) x[i] += hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    next->q = x[0];
    next->qd = x[1];
    next->theta = x[2];
    next->thetad = x[3];
    next->tau_e = x[4];
    for (int j = 0; j < 5; j++) {
        double s = 0.0, f = 1.0;
        for (int i = 0; j + i < 5; i++) {
            s += in->yd[j + i] * f;
            f *= h / (i + 1);
        }
        next->yd[j] = s;
    }
}
