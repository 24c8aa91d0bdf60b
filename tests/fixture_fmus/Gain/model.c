/* Gain: y = k u with direct feedthrough (a known answer for the master's tests). */
#include "fmu_model.h"

void model_reset(FmuModel *m) { m->s.steps = 0; }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    (void)fi, (void)m;
    return FMU_OK; /* k's range is declared in model.toml and enforced by the glue */
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)fi, (void)t0;
    m->s.steps = 0;
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    (void)fi, (void)t;
    m->v.y = m->v.k * m->v.u;
    /* wraps at the top of the range instead of overflowing (UBSan found it in the fuzz test) */
    m->v.n_out = m->v.n_in == INT32_MAX ? INT32_MIN : m->v.n_in + 1;
    m->v.b_out = !m->v.b_in;
    m->v.e_out = m->v.e_in % 3 + 1; /* items 1, 2, 3 */
    m->v.steps = m->s.steps;
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    (void)fi, (void)t, (void)h;
    m->s.steps++;
    return FMU_OK;
}
