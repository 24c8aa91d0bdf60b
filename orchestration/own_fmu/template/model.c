/* {NAME}: a PID position controller for the AVSA plant, and eq. (4) for stiffness.
 *
 * The five hooks below are the whole contract with the FMI glue (vsa-cosim's
 * c_src/glue/fmu_model.h). The variables of model.toml are fields of m->v
 * (m->v.theta_ref, m->v.Kp, ...); the state of model.h is m->s. */
#include "avsa_map.h"
#include "fmu_model.h"

/* After instantiation and reset: every variable is at its start value already. */
void model_reset(FmuModel *m) {
    m->s.integral = 0.0;
    m->s.e_prev = 0.0;
    m->s.h_prev = 0.0;
}

/* Refuse parameter values the controller cannot work with (before initialization and
 * after a tunable parameter changes); declared min/max are checked by the glue. */
FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    return fmu_check_positive(fi, "V_limit", m->v.V_limit);
}

/* The state at the start time, from parameters, start values and inputs. */
FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)fi;
    (void)t0;
    m->s.integral = 0.0;
    m->s.e_prev = m->v.theta_ref - m->v.theta;
    m->s.h_prev = 0.0;
    return FMU_OK;
}

static double pid_output(const FmuModel *m, double e) {
    const FmuVars *v = &m->v;
    double de = m->s.h_prev > 0.0 ? (e - m->s.e_prev) / m->s.h_prev : 0.0;
    return v->Kp * e + v->Ki * m->s.integral + v->Kd * de;
}

/* Outputs from the state and the present inputs; must not change the state. */
FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    (void)fi;
    (void)t;
    FmuVars *v = &m->v;
    double u = pid_output(m, v->theta_ref - v->theta);
    AvsaBranch branch = v->theta_ref > 0.0 ? AVSA_CW : AVSA_CCW;
    v->dV = avsa_dv_from_stiffness(branch, v->stiffness_ref);
    avsa_split(u, v->dV, v->V_limit, &v->V1, &v->V2); /* clamps u and dV to V_limit */
    v->u = u > v->V_limit ? v->V_limit : (u < -v->V_limit ? -v->V_limit : u);
    if (v->dV > v->V_limit) v->dV = v->V_limit;
    if (v->dV < 0.0) v->dV = 0.0;
    return FMU_OK;
}

/* Advance the state from t to t + h with the inputs held. */
FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    (void)fi;
    (void)t;
    FmuVars *v = &m->v;
    double e = v->theta_ref - v->theta;
    double u = pid_output(m, e);
    /* anti-windup: no integration while the output is clamped and the error pushes further */
    if (!((u >= v->V_limit && v->Ki * e > 0.0) || (u <= -v->V_limit && v->Ki * e < 0.0)))
        m->s.integral += e * h;
    m->s.e_prev = e;
    m->s.h_prev = h;
    return FMU_OK;
}
