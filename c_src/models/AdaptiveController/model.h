/* model.h - AdaptiveController internal state: plain data, copied whole by FMU state snapshots. */
#ifndef MODEL_H
#define MODEL_H

#include "adaptive_exact.h"

#define MAX_DELAY_STEPS 4

typedef struct {
    double z[AC_NZ];  /* estimator: filtered regressor, filtered theta.W, theta_hat, P, F[r] */
    double h_next;    /* substep size the solver suggested last (0: choose anew) */
    int warned_floor; /* K_hat < K_min reported once */
    double Kd[4];  /* discrete gains on [e, e', e'', e'''] (sampling = discrete, one_step_ahead) */
    double u_hold; /* one_step_ahead: torque for the interval starting at the current time */
    double u_demand; /* ... and what the law asked for before the limit */
    /* one_step_ahead with delay_steps = d: torques sent for the intervals starting at
     * t_k, t_k-1, ..., t_k-d (index 0 = now) and the trajectory at those instants */
    double u_sent[MAX_DELAY_STEPS + 1];
    double yd_sent[MAX_DELAY_STEPS + 1][5];
    /* estimator_input = interpolated: the previous sample and the torque held after it */
    AcInputs prev_in;
    double prev_u, prev_h;
    int have_prev;
    int fallback; /* motor damping instead of the law (|e| went beyond e_max) */
    int have_u;   /* u_hold is valid (after the first step) */
    int outside;  /* the loop was outside its envelope at the last step */
    int warnings; /* envelope entries logged so far */
    int warned_h; /* communication step != sample_time reported once */
    AcFoh foh;    /* exact_linear: the filter's transition for the last interval length */
    /* one_step_ahead, delay_steps = 0: which torque drove the plant between the last two
     * measurements, the one given before the last step (as designed) or the one given
     * after it (a sequential Gauss-Seidel master); see README, "Master orders" */
    AcInputs det_in;   /* the measurement of the last step */
    double det_sum[2]; /* squared prediction residuals: [0] torque before, [1] after */
    int det_n;         /* steps in which the two torques differed */
    int have_det;      /* det_in is valid */
    int sequential;    /* detected: the torque is the discrete law on the inputs now */
    double u_step, u_step_demand; /* the torque the last step computed from det_in */
} ModelState;

#endif
