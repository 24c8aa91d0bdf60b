/* flexjoint_core.h - single-link arm with nonlinear flexible transmission(s),
 * thesis eqs. (2.0.2)-(2.0.12). Plain C, no FMI.
 *
 * single mode, state x = [q, qdot, theta, thetadot, tau_e] (eqs. 2.0.8-2.0.12):
 *   q''      = (-m g L sin q - tau_e - d_link q') / M
 *   theta''  = ( tau_e + tau - d_motor theta') / B
 *   tau_e'   = K(phi) (q' - theta'),   phi = q - theta
 * antagonistic mode, x = [q, qdot, theta1, thetadot1, tau_e1, theta2, thetadot2, tau_e2]
 * (eqs. 2.0.4-2.0.7): both transmissions act on the link, each motor i has
 * its own inertia B_i, input tau_i and stiffness K_i(phi_i), phi_i = q - theta_i.
 * d_link, d_motor: viscous friction, not in the thesis (default 0).
 */
#ifndef FLEXJOINT_CORE_H
#define FLEXJOINT_CORE_H

#define FJ_NCOEF      4 /* stiffness K(phi) = c0 + c1 phi + c2 phi^2 + c3 phi^3 */
#define FJ_MAX_STATES 8

enum { FJ_Q, FJ_QD, FJ_TH1, FJ_THD1, FJ_TE1, FJ_TH2, FJ_THD2, FJ_TE2 };

typedef struct {
    double c[FJ_NCOEF];
} FjStiffness;

typedef struct {
    int antagonistic;  /* 0: one motor and transmission, 1: two */
    double M, m, g, L; /* link inertia, mass, gravity, centre-of-mass distance */
    double d_link;     /* link viscous friction, N.m.s/rad */
    double d_motor;    /* motor viscous friction (each motor), N.m.s/rad */
    double B[2];       /* motor inertia(s) */
    FjStiffness K[2];  /* stiffness polynomial(s) */
} FjParams;

typedef struct {
    const FjParams *p;
    double tau[2]; /* motor torque(s), held over the integration */
} FjInput;

/* Number of states: 5 (single) or 8 (antagonistic). */
int fj_nstates(const FjParams *p);

/* K(phi) of one transmission. */
double fj_stiffness(const FjStiffness *k, double phi);

/* Right-hand side in the form rk45.h wants; ctx is an FjInput. */
void fj_rhs(double t, const double *x, double *dxdt, void *ctx);

/* Total transmission torque and total stiffness now. */
double fj_tau_e_total(const FjParams *p, const double *x);
double fj_stiffness_total(const FjParams *p, const double *x);

#endif
