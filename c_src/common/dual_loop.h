/* dual_loop.h - position and stiffness control of the antagonistic rig through its
 * two motor drivers (DualLoopController README). Plain C, no FMI.
 *
 * Frames as the rig's (AVSAPlant README): link angle CW positive, motor angles and
 * driver voltages in one common frame, CCW positive. The common mode of the two motor
 * speeds moves the link, the differential mode winds (+) or pays out (-) both tendons.
 */
#ifndef DUAL_LOOP_H
#define DUAL_LOOP_H

enum { DL_STATUS_REF_SATURATED = 1, DL_STATUS_ESTIMATE_OUTSIDE = 2 };

typedef struct {
    double k[3];           /* stiffness estimate S = k0 + k1 (s1 + s2) + k2 (s1^2 + s2^2) */
    double rho;            /* r_link / r_pulley */
    double S_min, S_max;   /* N.m/rad, the estimate's identified range */
    double Sr_min, Sr_max; /* N.m/rad, the references the rig is asked for */
    double K_theta;        /* 1/s, position loop */
    double K_sigma;        /* 1/s, stiffness loop on the pre-deflection sum */
    double feedforward;    /* share of the reference's rate fed forward */
    double kv;             /* V per rad/s of motor speed past breakaway */
    double B_pay[2];       /* V, breakaway paying out */
    double B_wind[2];      /* V, breakaway winding at zero stiffness */
    double G_wind[2];      /* V per N.m/rad of estimated stiffness, winding */
    double band_theta;     /* link encoder counts: no position command inside */
    double band_sigma;     /* motor encoder counts: no stiffness command inside */
    double w_min;          /* rad/s: a motor asked to turn slower than this is left locked */
    double w_reverse;      /* rad/s: least demand that turns a motor against its last direction */
    double V_limit;        /* V */
    double count;          /* rad, one link encoder count */
    double motor_count;    /* rad, one motor encoder count */
    double Ts;             /* s */
} DualLoopConfig;

typedef struct {
    double theta_ref_prev; /* rad, the reference at the previous sample */
    int has_prev;
    int last_dir[2]; /* the direction each motor last turned in: +1, -1, 0 (not yet) */
} DualLoopState;

typedef struct {
    double drive[2];    /* V, the drivers' signed voltages */
    double S_hat;       /* N.m/rad, the estimate */
    double theta_error; /* rad, reference minus the centred encoder reading */
    int status;         /* DL_STATUS_* bits */
} DualLoopOut;

/* The estimate from the encoder readings (rad; each floors its angle, so centred here). */
double dual_loop_estimate(const DualLoopConfig *c, double m1, double m2, double theta);

/* 0 if the map is usable: rising in the pre-deflection over [S_min, S_max]. */
int dual_loop_check(const DualLoopConfig *c);

void dual_loop_init(DualLoopState *s);

/* One sample: the drivers' voltages from the references and the three encoders; *next
 * is the state after it (may be s). */
void dual_loop_sample(const DualLoopConfig *c, const DualLoopState *s, double theta_ref,
                      double S_ref, double theta, double m1, double m2, DualLoopOut *out,
                      DualLoopState *next);

#endif
