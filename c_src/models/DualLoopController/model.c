/* model.c - DualLoopController: the five hooks of glue/fmu_model.h over the plain-C core
 * common/dual_loop.c. README.md has the equations and the decisions. */
#include <math.h>
#include <string.h>

#include "dual_loop.h"
#include "fmu_model.h"

#define TWO_PI 6.283185307179586

static void config_from(const FmuVars *v, DualLoopConfig *c) {
    c->k[0] = v->k0;
    c->k[1] = v->k1;
    c->k[2] = v->k2;
    c->rho = v->rho;
    c->S_min = v->S_min;
    c->S_max = v->S_max;
    c->Sr_min = v->stiffness_ref_min;
    c->Sr_max = v->stiffness_ref_max;
    c->K_theta = v->K_theta;
    c->K_sigma = v->K_sigma;
    c->feedforward = v->feedforward;
    c->kv = v->kv;
    c->B_pay[0] = v->B_pay1;
    c->B_pay[1] = v->B_pay2;
    c->B_wind[0] = v->B_wind1;
    c->B_wind[1] = v->B_wind2;
    c->G_wind[0] = v->G_wind1;
    c->G_wind[1] = v->G_wind2;
    c->band_theta = v->band_theta;
    c->band_sigma = v->band_sigma;
    c->w_min = v->w_min;
    c->w_reverse = v->w_reverse;
    c->V_limit = v->V_limit;
    c->count = TWO_PI / (double)v->encoder_ppr;
    c->motor_count = TWO_PI / (double)v->motor_encoder_ppr;
    c->Ts = v->Ts;
}

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    const char *pos[] = {"rho", "kv", "V_limit", "Ts"};
    const double pv[] = {v->rho, v->kv, v->V_limit, v->Ts};
    const char *nn[] = {"K_theta", "K_sigma", "band_theta",  "band_sigma", "B_pay1",
                        "B_pay2",  "B_wind1", "B_wind2",     "G_wind1",    "G_wind2",
                        "feedforward", "w_min", "w_reverse"};
    const double nv[] = {v->K_theta, v->K_sigma, v->band_theta,  v->band_sigma, v->B_pay1,
                         v->B_pay2,  v->B_wind1, v->B_wind2,     v->G_wind1,    v->G_wind2,
                         v->feedforward, v->w_min, v->w_reverse};
    DualLoopConfig c;
    size_t i;
    for (i = 0; i < sizeof pv / sizeof pv[0]; i++)
        if (fmu_check_positive(fi, pos[i], pv[i])) return FMU_ERROR;
    for (i = 0; i < sizeof nv / sizeof nv[0]; i++) {
        if (!(nv[i] >= 0.0)) {
            fmu_error(fi, "parameter '%s' = %g: must be >= 0", nn[i], nv[i]);
            return FMU_ERROR;
        }
    }
    if (v->feedforward > 1.0) {
        fmu_error(fi, "parameter 'feedforward' = %g: must be within 0..1", v->feedforward);
        return FMU_ERROR;
    }
    if (!(v->stiffness_ref_min > 0.0) || !(v->stiffness_ref_min < v->stiffness_ref_max)) {
        fmu_error(fi,
                  "parameters 'stiffness_ref_min' = %g, 'stiffness_ref_max' = %g N.m/rad: need"
                  " 0 < stiffness_ref_min < stiffness_ref_max (the rig's reachable range)",
                  v->stiffness_ref_min, v->stiffness_ref_max);
        return FMU_ERROR;
    }
    config_from(v, &c);
    if (dual_loop_check(&c) != 0) {
        fmu_error(fi,
                  "parameters 'k0' = %g, 'k1' = %g, 'k2' = %g, 'S_min' = %g, 'S_max' = %g: the"
                  " stiffness map must rise with the pre-deflection over S_min < S_max; set"
                  " them from `cosim identify`'s stiffness_estimate.txt",
                  v->k0, v->k1, v->k2, v->S_min, v->S_max);
        return FMU_ERROR;
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)t0;
    if (model_check(fi, m) != FMU_OK) return FMU_ERROR;
    config_from(&m->v, &m->s.cfg);
    dual_loop_init(&m->s.st);
    m->s.warned_ref = m->s.warned_estimate = false;
    return FMU_OK;
}

static void sample(const FmuModel *m, DualLoopOut *out, DualLoopState *next) {
    const FmuVars *v = &m->v;
    dual_loop_sample(&m->s.cfg, &m->s.st, v->theta_ref, v->stiffness_ref, v->theta_measured,
                     v->motor_encoder1, v->motor_encoder2, out, next);
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    DualLoopOut out;
    DualLoopState next;
    (void)t;
    sample(m, &out, &next);
    if (!isfinite(out.drive[0]) || !isfinite(out.drive[1]) || !isfinite(out.S_hat)) {
        fmu_error(fi, "the controller's output is not finite (drive1 = %g V, drive2 = %g V)",
                  out.drive[0], out.drive[1]);
        return FMU_ERROR;
    }
    v->drive1 = out.drive[0];
    v->drive2 = out.drive[1];
    v->stiffness_estimate = out.S_hat;
    v->theta_error = out.theta_error;
    v->status = out.status;
    return FMU_OK;
}

/* One log line per kind and run when the reference saturates or the estimate leaves
 * its identified range; the status output says it at every sample. */
static FmuStatus warn(FmuInstance *fi, FmuModel *m, const DualLoopOut *out, double t) {
    const FmuVars *v = &m->v;
    FmuStatus st = FMU_OK;
    if ((out->status & DL_STATUS_REF_SATURATED) && !m->s.warned_ref) {
        fmu_warning(fi,
                    "t = %g s: stiffness_ref = %g N.m/rad is outside what the rig is asked for,"
                    " [%g, %g] N.m/rad: saturated (status +1; reported once)",
                    t, v->stiffness_ref, v->stiffness_ref_min, v->stiffness_ref_max);
        m->s.warned_ref = true;
        st = FMU_WARNING;
    }
    if ((out->status & DL_STATUS_ESTIMATE_OUTSIDE) && !m->s.warned_estimate) {
        fmu_warning(fi,
                    "t = %g s: the stiffness estimate %g N.m/rad is outside its identified range"
                    " [%g, %g] N.m/rad: clamped (status +2; reported once)",
                    t, out->S_hat, v->S_min, v->S_max);
        m->s.warned_estimate = true;
        st = FMU_WARNING;
    }
    return st;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    long n = fmu_controller_samples(fi, h, m->v.Ts);
    FmuStatus st = FMU_OK;
    DualLoopOut out;
    long k;
    if (n == 0) return FMU_ERROR;
    for (k = 0; k < n; k++) {
        sample(m, &out, &m->s.st);
        if (warn(fi, m, &out, t + k * m->v.Ts) != FMU_OK) st = FMU_WARNING;
    }
    return st;
}
