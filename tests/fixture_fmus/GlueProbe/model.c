#include <math.h>

#include "fmu_model.h"

void model_reset(FmuModel *m) {
    m->s.x = 0.0;
    m->s.steps = 0;
}

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    if (fabs(m->v.k) > 1000.0) {
        fmu_error(fi, "parameter 'k' = %g: |k| must be <= 1000", m->v.k);
        return FMU_ERROR;
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)fi, (void)t0;
    m->s.x = m->v.x0;
    m->s.steps = 0;
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    (void)fi, (void)t;
    m->v.x = m->s.x;
    m->v.y = m->v.k * m->v.u + m->s.x;
    m->v.flag_out = m->v.flag;
    m->v.steps = m->s.steps;
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    if (t + h > m->v.discard_after) {
        fmu_discard(fi, "step to t = %g passes discard_after = %g", t + h, m->v.discard_after);
        return FMU_DISCARD;
    }
    m->s.x += h * m->v.u;
    m->s.steps++;
    return FMU_OK;
}
