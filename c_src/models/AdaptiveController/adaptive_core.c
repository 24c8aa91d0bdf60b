#include <math.h>
#include <string.h>

#include "adaptive_core.h"
#include "vsa_math.h"

void ac_coeffs_from_poles(const double p[4], double a[4]) {
    /* expand (s + p0)(s + p1)(s + p2)(s + p3) */
    double c[5] = {1.0, 0.0, 0.0, 0.0, 0.0}; /* c[k]: coefficient of s^(4-k) */
    for (int i = 0; i < 4; i++)
        for (int k = i + 1; k >= 1; k--) c[k] += p[i] * c[k - 1];
    for (int k = 0; k < 4; k++) a[k] = c[k + 1];
}

void ac_init(const AcParams *p, double K_hat0, double P0, double z[AC_NZ]) {
    memset(z, 0, AC_NZ * sizeof z[0]);
    z[AC_TH] = K_hat0;
    for (int i = 0; i < p->n; i++) z[AC_P + i * AC_MAXP + i] = P0;
}

/* k_i(phi) and dk_i/dphi */
static void basis(const AcParams *p, double phi, double k[AC_MAXP], double dk[AC_MAXP]) {
    memset(k, 0, AC_MAXP * sizeof k[0]);
    memset(dk, 0, AC_MAXP * sizeof dk[0]);
    if (p->estimator == AC_SCALAR) {
        k[0] = 1.0;
        return;
    }
    double r = phi / p->phi_scale, ri = 1.0; /* ri = r^(i-1) */
    k[0] = 1.0;
    for (int i = 1; i < p->n; i++) {
        dk[i] = i * ri / p->phi_scale;
        ri *= r;
        k[i] = ri;
    }
}

void ac_chain(const AcParams *p, const double z[AC_NZ], const AcInputs *in, AcChain *c) {
    const double *th = z + AC_TH;
    double dk[AC_MAXP];
    double ag = p->m * p->g * p->L / p->M;
    double phi = in->q - in->theta, phid = in->qd - in->thetad;
    basis(p, phi, c->k, dk);

    double sq = vsa_sin(in->q), cq = vsa_cos(in->q);
    double qdd = -ag * sq - in->tau_e / p->M; /* y'' from the measured states */
    double f0 = ag * sq * in->qd * in->qd - ag * cq * qdd;
    double y3 = -ag * cq * in->qd, K = 0.0;
    c->lf4 = f0;
    for (int i = 0; i < AC_MAXP; i++) c->w1[i] = c->w3[i] = 0.0;
    for (int i = 0; i < p->n; i++) {
        c->w3[i] = -c->k[i] * phid / p->M;
        c->w1[i] = -(dk[i] * phid * phid + c->k[i] * (qdd - in->tau_e / p->B)) / p->M;
        y3 += th[i] * c->w3[i];
        c->lf4 += th[i] * c->w1[i];
        K += th[i] * c->k[i];
    }
    c->E[0] = in->q - in->yd[0];
    c->E[1] = in->qd - in->yd[1];
    c->E[2] = qdd - in->yd[2];
    c->E[3] = y3 - in->yd[3];
    c->K_raw = K;
    c->thetad = in->thetad;
    c->floored = !(K >= p->K_min);
    c->K_hat = c->floored ? p->K_min : (K > p->K_max ? p->K_max : K);
}

double ac_torque(const AcParams *p, const AcChain *c, const double gains[4], double yd4) {
    double v =
        yd4 - gains[0] * c->E[0] - gains[1] * c->E[1] - gains[2] * c->E[2] - gains[3] * c->E[3];
    return (v - c->lf4) * p->M * p->B / c->K_hat;
}

void ac_regressor(const AcParams *p, const AcChain *c, double u, double yd4, double W[AC_MAXP],
                  double *r) {
    const double *a = p->a;
    for (int i = 0; i < AC_MAXP; i++)
        W[i] = i < p->n ? -(c->w1[i] + c->k[i] * u / (p->M * p->B) + a[0] * c->w3[i]) : 0.0;
    *r = c->lf4 + c->K_raw * u / (p->M * p->B) - yd4 + a[0] * c->E[3] + a[1] * c->E[2] +
         a[2] * c->E[1] + a[3] * c->E[0];
}

void ac_law(const AcParams *p, const double z[AC_NZ], const AcInputs *in, AcLaw *out) {
    AcChain c;
    double gains[4] = {p->a[3], p->a[2], p->a[1], p->a[0]}, r;
    ac_chain(p, z, in, &c);
    out->floored = c.floored;
    out->K_hat = c.K_hat;
    out->u = ac_torque(p, &c, gains, in->yd[4]);
    out->e = c.E[0];
    ac_regressor(p, &c, out->u, in->yd[4], out->W, &r);
}

void ac_coefficients(const AcParams *p, const double z[AC_NZ], double c[AC_MAXP]) {
    double s = 1.0;
    for (int i = 0; i < AC_MAXP; i++) {
        c[i] = i < p->n ? z[AC_TH + i] / s : 0.0;
        s *= p->phi_scale;
    }
}

/* unit-DC-gain filter a4 / (s^4 + a1 s^3 + a2 s^2 + a3 s + a4), controllable form, s[0] = output */
static void filter_rhs(const double a[4], const double *s, double input, double *ds) {
    ds[0] = s[1];
    ds[1] = s[2];
    ds[2] = s[3];
    ds[3] = a[3] * (input - s[0]) - a[2] * s[1] - a[1] * s[2] - a[0] * s[3];
}

void ac_rhs(double t, const double *z, double *dz, void *ctx) {
    const AcHeld *h = (const AcHeld *)ctx;
    const AcParams *p = h->p;
    const double *th = z + AC_TH;
    int n = p->n;
    memset(dz, 0, AC_NZ * sizeof dz[0]);

    double s = t - h->t0, W[AC_MAXP], e = h->e + h->de * s, thW = 0.0;
    for (int i = 0; i < n; i++) {
        W[i] = h->W[i] + h->dW[i] * s;
        filter_rhs(p->a, z + AC_XI(i), W[i], dz + AC_XI(i));
        thW += th[i] * W[i];
    }
    filter_rhs(p->a, z + AC_ETA, thW, dz + AC_ETA);
    filter_rhs(p->a, z + AC_ZETA, h->r + h->dr * s, dz + AC_ZETA);

    double err, reg[AC_MAXP], m2 = 1.0;
    if (p->error_signal == AC_TRACKING) {
        err = e;
        for (int i = 0; i < n; i++) reg[i] = W[i];
    } else {
        err = p->a[3] * e - z[AC_ETA] - z[AC_ZETA];
        for (int i = 0; i < n; i++) {
            reg[i] = z[AC_XI(i)];
            err += th[i] * reg[i];
        }
    }
    for (int i = 0; i < n; i++) m2 += reg[i] * reg[i];
    if (h->freeze) return; /* filters run on, the estimate and P are held */

    if (p->law == AC_LEAST_SQUARES) {
        const double *P = z + AC_P;
        double Pr[AC_MAXP];
        for (int i = 0; i < n; i++) {
            Pr[i] = 0.0;
            for (int j = 0; j < n; j++) Pr[i] += P[i * AC_MAXP + j] * reg[j];
        }
        for (int i = 0; i < n; i++) {
            dz[AC_TH + i] = -Pr[i] * err / m2;
            for (int j = 0; j < n; j++) dz[AC_P + i * AC_MAXP + j] = -Pr[i] * Pr[j] / m2;
        }
    } else {
        double g = p->law == AC_UNNORMALIZED ? p->gamma : p->gamma / m2;
        for (int i = 0; i < n; i++) dz[AC_TH + i] = -g * err * reg[i];
    }
    /* scalar estimate: projection onto K_min <= K_hat <= K_max (u scales with 1 / K_hat) */
    if (p->estimator == AC_SCALAR && th[0] <= p->K_min && dz[AC_TH] < 0.0) dz[AC_TH] = 0.0;
    if (p->estimator == AC_SCALAR && th[0] >= p->K_max && dz[AC_TH] > 0.0) dz[AC_TH] = 0.0;
}

void ac_project(const AcParams *p, double z[AC_NZ]) {
    if (p->estimator == AC_SCALAR && z[AC_TH] < p->K_min) z[AC_TH] = p->K_min;
    if (p->estimator == AC_SCALAR && z[AC_TH] > p->K_max) z[AC_TH] = p->K_max;
}
