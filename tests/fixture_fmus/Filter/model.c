/* Filter: T x' = u - x, y = x, stepped exactly for an input held over the step. */
#include <math.h>

#include "fmu_model.h"

void model_reset(FmuModel *m) { m->s.x = 0.0; }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    (void)fi, (void)m;
    return FMU_OK; /* T > 0 is the declared min; NaN/inf are refused by the glue */
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)fi, (void)t0;
    m->s.x = m->v.x0;
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    (void)fi, (void)t;
    m->v.y = m->s.x;
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    if (m->v.fail_at >= 0.0 && t + h > m->v.fail_at) {
        fmu_error(fi, "step to t = %g passes fail_at = %g", t + h, m->v.fail_at);
        return FMU_DISCARD;
    }
    double u = m->v.u;
    m->s.x = u + (m->s.x - u) * exp(-h / m->v.T);
    return FMU_OK;
}
