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
} ModelState;

#endif
