/* model.c - FlexibleJoint: the five hooks of glue/fmu_model.h over
 * flexjoint_core (the equations) and common/rk45 (the solver). */
#include <math.h>
#include <string.h>

#include "fmu_model.h"
#include "rk45.h"
#include "vsa_math.h"

static FjParams params_of(const FmuVars *v) {
    FjParams p;
    memset(&p, 0, sizeof p);
    p.antagonistic = v->mode == JointMode_antagonistic;
    p.M = v->M;
    p.m = v->m;
    p.g = v->g;
    p.L = v->L;
    p.d_link = v->d_link;
    p.d_motor = v->d_motor;
    if (p.antagonistic) {
        const double k1[FJ_NCOEF] = {v->K1_c0, v->K1_c1, v->K1_c2, v->K1_c3};
        const double k2[FJ_NCOEF] = {v->K2_c0, v->K2_c1, v->K2_c2, v->K2_c3};
        p.B[0] = v->B1;
        p.B[1] = v->B2;
        memcpy(p.K[0].c, k1, sizeof k1);
        memcpy(p.K[1].c, k2, sizeof k2);
    } else {
        const double k[FJ_NCOEF] = {v->K_c0, v->K_c1, v->K_c2, v->K_c3};
        p.B[0] = v->B;
        memcpy(p.K[0].c, k, sizeof k);
    }
    return p;
}

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    int anta = v->mode == JointMode_antagonistic;
    if (fmu_check_positive(fi, "M", v->M) || fmu_check_positive(fi, "rtol", v->rtol) ||
        fmu_check_positive(fi, "atol", v->atol))
        return FMU_ERROR;
    if (anta ? (fmu_check_positive(fi, "B1", v->B1) || fmu_check_positive(fi, "B2", v->B2))
             : fmu_check_positive(fi, "B", v->B))
        return FMU_ERROR;
    return FMU_OK;
}

static void set_initial_state(FmuModel *m) {
    const FmuVars *v = &m->v;
    double *x = m->s.x;
    memset(x, 0, sizeof m->s.x);
    x[FJ_Q] = v->q0;
    x[FJ_QD] = v->qd0;
    if (v->mode == JointMode_antagonistic) {
        x[FJ_TH1] = v->theta1_0;
        x[FJ_THD1] = v->thetad1_0;
        x[FJ_TE1] = v->tau_e1_0;
        x[FJ_TH2] = v->theta2_0;
        x[FJ_THD2] = v->thetad2_0;
        x[FJ_TE2] = v->tau_e2_0;
    } else {
        x[FJ_TH1] = v->theta0;
        x[FJ_THD1] = v->thetad0;
        x[FJ_TE1] = v->tau_e0;
    }
}

/* The largest |phi| for which every term of the stiffness polynomial stays
 * below FJ_BIG / 4, so that K(phi) and K(phi) * (qd - thetad) stay finite. */
#define FJ_BIG 1e150
static double deformation_limit(const FjStiffness *k) {
    double lim = INFINITY;
    for (int i = 1; i < FJ_NCOEF; i++)
        if (k->c[i] != 0.0) lim = fmin(lim, vsa_pow(FJ_BIG / (4.0 * fabs(k->c[i])), 1.0 / i));
    return lim;
}

/* Refuse start values whose consequences overflow, naming them and the range
 * that works with the other parameters as they are. */
static FmuStatus check_initial_state(FmuInstance *fi, const FmuModel *m, const FjParams *p) {
    const FmuVars *v = &m->v;
    const double *x = m->s.x;
    int anta = p->antagonistic;
    const char *th[2] = {anta ? "theta1_0" : "theta0", "theta2_0"};
    const char *thd[2] = {anta ? "thetad1_0" : "thetad0", "thetad2_0"};
    const int ith[2] = {FJ_TH1, FJ_TH2}, ithd[2] = {FJ_THD1, FJ_THD2}, ite[2] = {FJ_TE1, FJ_TE2};
    for (int i = 0; i < (anta ? 2 : 1); i++) {
        double phi = x[FJ_Q] - x[ith[i]], lim = deformation_limit(&p->K[i]);
        if (!(fabs(phi) <= lim) || fabs(p->K[i].c[0]) > FJ_BIG) {
            fmu_error(fi,
                      "start values q0 = %g rad and %s = %g rad: the deformation %g rad makes "
                      "the stiffness polynomial overflow; with these coefficients |q0 - %s| "
                      "must be below %g rad (and |c0| below %g)",
                      v->q0, th[i], x[ith[i]], phi, th[i], lim, FJ_BIG);
            return FMU_ERROR;
        }
        double k = fj_stiffness(&p->K[i], phi), rate = x[FJ_QD] - x[ithd[i]];
        if (fabs(k) > 1.0 && !(fabs(rate) <= FJ_BIG / fabs(k))) {
            fmu_error(fi,
                      "start values qd0 = %g rad/s and %s = %g rad/s: with K = %g N.m/rad at "
                      "the initial deformation the torque rate overflows; |qd0 - %s| must be "
                      "below %g rad/s",
                      v->qd0, thd[i], x[ithd[i]], k, thd[i], FJ_BIG / fabs(k));
            return FMU_ERROR;
        }
        if (!(fabs(x[ite[i]]) <= FJ_BIG)) {
            fmu_error(fi,
                      "start value %s = %g N.m: a transmission torque must be below %g in "
                      "magnitude",
                      anta ? (i ? "tau_e2_0" : "tau_e1_0") : "tau_e0", x[ite[i]], FJ_BIG);
            return FMU_ERROR;
        }
    }
    double dx[FJ_MAX_STATES];
    FjInput in = {p, {0.0, 0.0}};
    fj_rhs(0.0, x, dx, &in);
    for (int i = 0; i < fj_nstates(p); i++) {
        if (!isfinite(dx[i])) {
            fmu_error(fi,
                      "the initial state gives a non-finite derivative of state %d: the "
                      "products m g L = %g, K phi and the velocities over the inertias M = %g, "
                      "B = %g must stay finite; bring them below %g",
                      i, p->m * p->g * p->L, p->M, p->B[0], FJ_BIG);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)t0;
    set_initial_state(m);
    m->s.h_next = 0.0;
    m->s.warned_stiffness = 0;
    FjParams p = params_of(&m->v);
    if (check_initial_state(fi, m, &p) != FMU_OK) return FMU_ERROR;
    double k = fj_stiffness_total(&p, m->s.x);
    if (!(k > 0.0)) {
        fmu_error(fi,
                  "total stiffness K = %g N.m/rad at the initial deformation: the model needs "
                  "K > 0 (thesis eq. 2.0.6/2.0.7); change the stiffness coefficients or the "
                  "initial angles",
                  k);
        return FMU_ERROR;
    }
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    const double *x = m->s.x;
    FjParams p = params_of(v);
    (void)fi;
    (void)t;
    int anta = p.antagonistic;
    v->q = x[FJ_Q];
    v->qd = x[FJ_QD];
    v->theta1 = x[FJ_TH1];
    v->thetad1 = x[FJ_THD1];
    v->theta2 = anta ? x[FJ_TH2] : 0.0;
    v->thetad2 = anta ? x[FJ_THD2] : 0.0;
    v->theta = anta ? 0.5 * (v->theta1 + v->theta2) : v->theta1;
    v->thetad = anta ? 0.5 * (v->thetad1 + v->thetad2) : v->thetad1;
    v->phi = v->q - v->theta;
    v->phi1 = v->q - v->theta1;
    v->phi2 = anta ? v->q - v->theta2 : 0.0;
    v->tau_e1 = x[FJ_TE1];
    v->tau_e2 = anta ? x[FJ_TE2] : 0.0;
    v->tau_e = v->tau_e1 + v->tau_e2;
    v->K1 = fj_stiffness(&p.K[0], v->phi1);
    v->K2 = anta ? fj_stiffness(&p.K[1], v->phi2) : 0.0;
    v->K = v->K1 + v->K2;
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    const FmuVars *v = &m->v;
    FjParams p = params_of(v);
    int anta = p.antagonistic;
    FjInput in = {&p, {anta ? v->tau1 : v->tau, anta ? v->tau2 : 0.0}};
    const char *names[2] = {anta ? "tau1" : "tau", "tau2"};
    for (int i = 0; i < (anta ? 2 : 1); i++) {
        if (!isfinite(in.tau[i])) {
            fmu_error(fi,
                      "input '%s' = %g: NaN and infinite torques are refused; set a finite "
                      "value",
                      names[i], in.tau[i]);
            return FMU_ERROR;
        }
    }
    double x[FJ_MAX_STATES];
    memcpy(x, m->s.x, sizeof x);
    double hs = m->s.h_next;
    Rk45Options opt = {v->rtol, v->atol, (long)v->max_substeps};
    Rk45Stats st;
    Rk45Result r = rk45_integrate(fj_rhs, &in, fj_nstates(&p), x, t, t + h, &opt, &hs, &st);
    m->v.substeps = (int32_t)st.accepted;
    if (r != RK45_OK) {
        fmu_discard(fi,
                  "step from t = %.9g s to %.9g s not completed: %s (stopped at t = %.9g s "
                  "after %ld accepted and %ld rejected substeps, max_substeps = %d, rtol = %g, "
                  "atol = %g); the state is left at t = %.9g s. Raise max_substeps, loosen "
                  "the tolerances, or check the inputs and the stiffness coefficients",
                  t, t + h, rk45_result_text(r), st.t_reached, st.accepted, st.rejected,
                  (int)v->max_substeps, v->rtol, v->atol, t);
        return FMU_DISCARD;
    }
    memcpy(m->s.x, x, sizeof x);
    m->s.h_next = hs;
    double k = fj_stiffness_total(&p, x);
    if (!(k > 0.0) && !m->s.warned_stiffness) {
        m->s.warned_stiffness = 1;
        fmu_warning(fi,
                    "total stiffness K = %g N.m/rad <= 0 at t = %.9g s (phi = %g rad): outside "
                    "the thesis model (eq. 2.0.6 needs K > 0); the polynomial coefficients do "
                    "not describe a spring at this deformation (reported once)",
                    k, t + h, x[FJ_Q] - x[FJ_TH1]);
        return FMU_WARNING;
    }
    return FMU_OK;
}

/* ---- Model Exchange: the importer integrates fj_rhs itself ----------------- */

typedef char fj_me_states_are_the_core_state[FMU_NX == FJ_MAX_STATES ? 1 : -1];

void model_me_get_states(const FmuModel *m, double x[FMU_NX]) {
    memcpy(x, m->s.x, sizeof m->s.x);
}

void model_me_set_states(FmuModel *m, const double x[FMU_NX]) {
    memcpy(m->s.x, x, sizeof m->s.x);
}

FmuStatus model_me_derivatives(FmuInstance *fi, FmuModel *m, double t, double dx[FMU_NX]) {
    const FmuVars *v = &m->v;
    FjParams p = params_of(v);
    int anta = p.antagonistic;
    FjInput in = {&p, {anta ? v->tau1 : v->tau, anta ? v->tau2 : 0.0}};
    (void)fi;
    memset(dx, 0, FMU_NX * sizeof dx[0]); /* single mode: the second side stays at rest */
    fj_rhs(t, m->s.x, dx, &in);
    return FMU_OK;
}

FmuStatus model_me_indicators(FmuInstance *fi, FmuModel *m, double t, double z[]) {
    (void)fi, (void)m, (void)t, (void)z;
    return FMU_OK;
}

FmuStatus model_me_event(FmuInstance *fi, FmuModel *m, double t, bool *states_changed,
                         double *next_time) {
    (void)fi, (void)m, (void)t;
    *states_changed = false;
    *next_time = INFINITY;
    return FMU_OK;
}
