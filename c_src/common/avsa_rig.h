/* avsa_rig.h - a physics model of the paper's antagonistic VSA rig: two DC
 * motors with self-locking worm gearboxes, a tendon from each through a
 * nonlinear spring (eq. 1) to the link pulley, the link with its stops and
 * limit switches. Plain C, no FMI; integrated by common/rk45.
 *
 * Frames. Link angle theta CW positive (the paper's). Motor angles q1, q2 and
 * the motor voltages e1, e2 are in one common frame, CCW positive: e > 0 turns
 * either motor so that the link goes CCW (motor 1 winds its tendon, motor 2
 * pays its tendon out). README of AVSAPlant explains why the rig's (V1, V2)
 * are read this way.
 *
 * State x: [I1, I2, q1, q2, w1, w2, theta, omega]. Each gearbox is either
 * stuck (w = 0, q held: the worm cannot be back-driven and friction holds it)
 * or moving in one direction; the mode and the limit switches change only at
 * the mode-check times (avsa_rig_step), between which the right-hand side is
 * smooth (up to the spring's slack kink) and RK45 controls the error.
 */
#ifndef AVSA_RIG_H
#define AVSA_RIG_H

#include "rk45.h"

#define AVSA_RIG_NX      8
#define AVSA_RIG_MODE_DT 1e-3 /* s: longest interval between mode / switch checks */

enum { RIG_I1, RIG_I2, RIG_Q1, RIG_Q2, RIG_W1, RIG_W2, RIG_TH, RIG_OM };

typedef struct {
    double c[4];           /* eq. 1 spring force F(x) = c0 + c1 x + c2 x^2 + c3 x^3 (N, x in m) */
    double r_pulley;       /* m, motor pulley radius */
    double r_link;         /* m, link pulley radius */
    double r_lever;        /* m, where F_dist acts */
    double x_pre;          /* m, spring pre-deflection at the start */
    double R_a, L_a;       /* ohm, H: armature */
    double k_t;            /* N.m/A at the gearbox output = back-EMF constant V.s/rad */
    double J_m, b_m;       /* kg.m^2, N.m.s/rad at the gearbox output */
    double V_wind[2];      /* V: breakaway voltage of motor i winding its tendon */
    double V_pay[2];       /* V: breakaway voltage of motor i paying its tendon out */
    double mu[2];          /* worm friction growth with the tendon load it winds against */
    double J_l, b_l;       /* kg.m^2, N.m.s/rad: link and its pulley */
    double theta_lim;      /* rad: stops and limit switches at +-theta_lim */
    double k_stop, c_stop; /* N.m/rad, N.m.s/rad: the stops' contact */
    /* 0: a pressed limit switch cuts the voltage that drives further into it
     * (the rig as a whole). 1: the switches only sense; the caller gates the
     * voltages (the rig firmware's simulated hardware, c_src/hil/rig/). */
    int switch_gate_external;
} AvsaRigParams;

typedef struct {
    double x[AVSA_RIG_NX];
    int moving[2];  /* 0 stuck, +1 / -1 moving CCW / CW */
    int switch_hit; /* 0, +1 (CW switch at +theta_lim), -1 (CCW switch) */
    double h_next;  /* RK45 step size suggestion carried between calls */
    long substeps;  /* accepted RK45 substeps of the last step */
} AvsaRigState;

typedef struct {
    double tension[2];    /* N */
    double deflection[2]; /* m */
    double link_torque;   /* N.m, the tendons' torque on the link, CW positive */
    double stiffness;     /* N.m/rad, with both gearboxes locked */
} AvsaRigOut;

/* Spring force with tension only: eq. 1 for x >= 0, continued below 0 by its
 * tangent down to zero force, zero beyond. dF/dx likewise. */
double avsa_spring_force(const AvsaRigParams *p, double x);
double avsa_spring_slope(const AvsaRigParams *p, double x);
/* The deflection (m, >= 0) at which the spring has slope dF/dx = k (N/m). */
double avsa_spring_x_at_slope(const AvsaRigParams *p, double k);

/* At rest at theta0, both springs at x_pre, both gearboxes stuck. */
void avsa_rig_rest(AvsaRigState *s, const AvsaRigParams *p, double theta0);

/* Advance from t by h (> 0) with the common-frame voltages e1, e2 and the tip
 * force F_dist held. Modes and switches are checked at t and at every multiple
 * of AVSA_RIG_MODE_DT inside the step (a grid fixed in time, so the result does
 * not depend on how a run is cut into communication steps). Returns RK45_OK or
 * the solver's failure (state left at the last good sub-interval). */
Rk45Result avsa_rig_step(AvsaRigState *s, const AvsaRigParams *p, const double e[2], double F_dist,
                         double t, double h, const Rk45Options *opt);

/* For an importer that integrates the rig itself (Model Exchange): the mode and
 * switch check avsa_rig_step makes at each of its check times, and the
 * right-hand side dx/dt = f(x, e, F_dist) it integrates between them (with the
 * modes and the switch cut of s). */
void avsa_rig_update_modes(AvsaRigState *s, const AvsaRigParams *p);
void avsa_rig_derivatives(const AvsaRigState *s, const AvsaRigParams *p, const double e[2],
                          double F_dist, double dx[AVSA_RIG_NX]);

void avsa_rig_outputs(const AvsaRigState *s, const AvsaRigParams *p, AvsaRigOut *o);

/* The rig's motor-voltage reading: from (V1, V2) the leading motor and the
 * common-frame voltages: both motors turn in the leader's direction. */
void avsa_rig_voltages(double V1, double V2, double e[2]);

#endif
