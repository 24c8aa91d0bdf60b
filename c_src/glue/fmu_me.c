/* fmu_me.c - Model Exchange over the model's ME hooks (fmu_model.h): the state
 * machine's event and continuous-time modes, states, derivatives, event
 * indicators. Every wrong call returns the error status with a logged message. */
#include <math.h>
#include <string.h>

#include "fmu_internal.h"
#include "fmu_me.h"

/* Phases in which the continuous states, derivatives and indicators can be read. */
#define PH_ME_READABLE (PH_INIT | PH_EVENT | PH_CONT | PH_TERMINATED | PH_ERROR)

/* The call is one of Model Exchange, made in one of the allowed phases. */
static FmuStatus require_me(FmuInstance *fi, const char *fn, int allowed) {
    if (!fi->me) {
        fmu_error(fi, "%s: a Model Exchange call on a co-simulation instance", fn);
        return fmu_fail(fi, FMU_ERROR);
    }
    return fmu_require(fi, fn, allowed);
}

/* The array holds n values and n is the FMU's count. */
static FmuStatus require_array(FmuInstance *fi, const char *fn, const void *a, size_t n,
                               size_t want) {
    if (n != want) {
        fmu_error(fi, "%s: %zu values asked for, but the FMU has %zu", fn, n, want);
        return fmu_fail(fi, FMU_ERROR);
    }
    if (n > 0 && !a) {
        fmu_error(fi, "%s: NULL array for %zu values", fn, n);
        return fmu_fail(fi, FMU_ERROR);
    }
    return FMU_OK;
}

bool fmu_me_is_me_variable(const FmuVarInfo *v) {
    const size_t nz = FMU_NZ;
    for (size_t i = 0; i < FMU_NX; i++)
        if (v->offset == fmu_state_offsets[i] || v->offset == fmu_derivative_offsets[i]) return true;
    for (size_t i = 0; i < nz; i++)
        if (v->offset == fmu_indicator_offsets[i]) return true;
    return false;
}

FmuStatus fmu_me_compute(FmuInstance *fi) {
    FmuModel *m = &fi->d.m;
    double x[FMU_NX], dx[FMU_NX], z[FMU_NZ + 1];
    const size_t nz = FMU_NZ; /* a variable: no "always false" warning when it is 0 */
    FmuStatus s = model_me_derivatives(fi, m, fi->d.time, dx);
    if (s > FMU_WARNING) return s;
    model_me_get_states(m, x);
    for (size_t i = 0; i < FMU_NX; i++) {
        memcpy((char *)&m->v + fmu_state_offsets[i], &x[i], sizeof x[i]);
        memcpy((char *)&m->v + fmu_derivative_offsets[i], &dx[i], sizeof dx[i]);
    }
    if (nz > 0) {
        FmuStatus s2 = model_me_indicators(fi, m, fi->d.time, z);
        if (s2 > s) s = s2;
        if (s > FMU_WARNING) return s;
        for (size_t i = 0; i < nz; i++)
            memcpy((char *)&m->v + fmu_indicator_offsets[i], &z[i], sizeof z[i]);
    }
    return s;
}

FmuStatus fmu_me_enter_event_mode(FmuInstance *fi, const char *fn) {
    if (require_me(fi, fn, PH_CONT) != FMU_OK) return FMU_ERROR;
    fi->d.phase = PH_EVENT;
    return FMU_OK;
}

FmuStatus fmu_me_update_discrete(FmuInstance *fi, const char *fn, FmuEventInfo *info) {
    if (require_me(fi, fn, PH_EVENT) != FMU_OK) return FMU_ERROR;
    double next = INFINITY;
    bool changed = false;
    FmuStatus s = model_me_event(fi, &fi->d.m, fi->d.time, &changed, &next);
    fi->d.outputs_valid = false;
    if (s > FMU_WARNING) return fmu_fail(fi, s >= FMU_DISCARD ? FMU_ERROR : s);
    info->states_changed = changed;
    info->next_time_defined = isfinite(next);
    info->next_time = isfinite(next) ? next : 0.0;
    return s;
}

FmuStatus fmu_me_enter_continuous(FmuInstance *fi, const char *fn) {
    if (require_me(fi, fn, PH_EVENT) != FMU_OK) return FMU_ERROR;
    fi->d.phase = PH_CONT;
    return FMU_OK;
}

FmuStatus fmu_me_completed_step(FmuInstance *fi, const char *fn) {
    return require_me(fi, fn, PH_CONT);
}

FmuStatus fmu_me_set_time(FmuInstance *fi, const char *fn, double t, int allowed) {
    if (require_me(fi, fn, allowed) != FMU_OK) return FMU_ERROR;
    if (!isfinite(t)) {
        fmu_error(fi, "%s: time %g must be finite", fn, t);
        return fmu_fail(fi, FMU_ERROR);
    }
    /* no check against the stop time: a variable-step integrator evaluates the
     * derivatives past it and interpolates back */
    fi->d.time = t;
    fi->d.outputs_valid = false;
    return FMU_OK;
}

FmuStatus fmu_me_set_states(FmuInstance *fi, const char *fn, const double x[], size_t n) {
    if (require_me(fi, fn, PH_CONT) != FMU_OK) return FMU_ERROR;
    if (require_array(fi, fn, x, n, FMU_NX) != FMU_OK) return FMU_ERROR;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            fmu_error(fi, "%s: state %zu is %g: the states must be finite", fn, i, x[i]);
            return fmu_fail(fi, FMU_ERROR);
        }
    }
    model_me_set_states(&fi->d.m, x);
    fi->d.outputs_valid = false;
    return FMU_OK;
}

/* Checks shared by the reads: an ME call, a readable phase, an array of the right size,
 * and the outputs (with the derivatives and indicators) up to date. */
static FmuStatus prepare_read(FmuInstance *fi, const char *fn, const void *a, size_t n,
                              size_t want) {
    if (require_me(fi, fn, PH_ME_READABLE) != FMU_OK) return FMU_ERROR;
    if (require_array(fi, fn, a, n, want) != FMU_OK) return FMU_ERROR;
    return fmu_ensure_outputs(fi, fn);
}

FmuStatus fmu_me_get_states(FmuInstance *fi, const char *fn, double x[], size_t n) {
    FmuStatus s = prepare_read(fi, fn, x, n, FMU_NX);
    if (s > FMU_WARNING) return s;
    if (n > 0) model_me_get_states(&fi->d.m, x);
    return s;
}

static void read_offsets(const FmuInstance *fi, const size_t offsets[], double out[], size_t n) {
    for (size_t i = 0; i < n; i++)
        memcpy(&out[i], (const char *)&fi->d.m.v + offsets[i], sizeof out[i]);
}

FmuStatus fmu_me_get_derivatives(FmuInstance *fi, const char *fn, double dx[], size_t n) {
    FmuStatus s = prepare_read(fi, fn, dx, n, FMU_NX);
    if (s <= FMU_WARNING) read_offsets(fi, fmu_derivative_offsets, dx, n);
    return s;
}

FmuStatus fmu_me_get_indicators(FmuInstance *fi, const char *fn, double z[], size_t n) {
    FmuStatus s = prepare_read(fi, fn, z, n, FMU_NZ);
    if (s <= FMU_WARNING) read_offsets(fi, fmu_indicator_offsets, z, n);
    return s;
}

FmuStatus fmu_me_get_nominals(FmuInstance *fi, const char *fn, double x[], size_t n) {
    if (require_me(fi, fn, PH_ANY_ALIVE) != FMU_OK) return FMU_ERROR;
    if (require_array(fi, fn, x, n, FMU_NX) != FMU_OK) return FMU_ERROR;
    for (size_t i = 0; i < n; i++) x[i] = 1.0; /* no nominal is declared: 1 for every state */
    return FMU_OK;
}
