/* fmu_vartable.c - lookups over the generated variable table, shared by the
 * FMI glue and by the HIL target, which runs a model without the FMI API. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_vartable.h"

/* Every get and set of a step looks its variables up: by one index for the
 * references up to fmu_var_dense_max (all of a model's own), else by a binary
 * search over the packed references (the whole table, about 100 bytes a
 * variable, would not stay in cache). */
const FmuVarInfo *fmu_var_find(uint32_t vr) {
    size_t lo = 0, hi = fmu_var_count;
    if (vr <= fmu_var_dense_max) {
        unsigned i = fmu_var_dense[vr];
        return i ? &fmu_var_table[i - 1] : NULL;
    }
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (fmu_var_vrs[mid] == vr) return &fmu_var_table[mid];
        if (fmu_var_vrs[mid] < vr) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

void fmu_vars_start(FmuVars *v) {
    memset(v, 0, sizeof *v);
    for (size_t i = 0; i < fmu_var_count; i++) {
        const FmuVarInfo *info = &fmu_var_table[i];
        char *p = (char *)v + info->offset;
        switch (info->type) {
        case FMU_REAL: memcpy(p, &info->start_real, sizeof(double)); break;
        case FMU_INTEGER:
        case FMU_ENUMERATION: memcpy(p, &info->start_int, sizeof(int32_t)); break;
        case FMU_BOOLEAN: memcpy(p, &info->start_bool, sizeof(bool)); break;
        case FMU_STRING: snprintf(p, FMU_STRING_MAX, "%s", info->start_string); break;
        }
    }
}

FmuStatus fmu_var_check_number(FmuInstance *fi, const char *fn, const FmuVarInfo *v, double x) {
    if (!isfinite(x)) {
        fmu_error(fi, "%s: '%s' = %g: the value must be finite", fn, v->name, x);
        return FMU_ERROR;
    }
    if ((v->has_min && x < v->min) || (v->has_max && x > v->max)) {
        fmu_error(fi, "%s: '%s' = %.17g is outside its range [%g, %g]", fn, v->name, x,
                  v->has_min ? v->min : -INFINITY, v->has_max ? v->max : INFINITY);
        return FMU_ERROR;
    }
    return FMU_OK;
}

bool fmu_var_is_computed(const FmuVarInfo *v) {
    return v->vr != 0 && (v->causality == FMU_OUTPUT || v->causality == FMU_CALCULATED_PARAMETER ||
                          v->causality == FMU_LOCAL);
}

FmuStatus fmu_vars_check_finite(FmuInstance *fi, const char *fn, const FmuVars *vars, double t) {
    /* x - x is 0 for a finite x, NaN for an infinite or NaN one: the tests are
     * independent of each other, and only a failure looks for the name */
    const char *base = (const char *)vars;
    bool bad = false;
    for (size_t i = 0; i < fmu_computed_real_count; i++) {
        double x;
        memcpy(&x, base + fmu_computed_real_offsets[i], sizeof x);
        bad |= !(x - x == 0.0);
    }
    if (!bad) return FMU_OK;
    for (size_t i = 0; i < fmu_var_count; i++) {
        const FmuVarInfo *v = &fmu_var_table[i];
        double x;
        if (v->type != FMU_REAL || !fmu_var_is_computed(v)) continue;
        memcpy(&x, base + v->offset, sizeof x);
        if (!isfinite(x)) {
            fmu_error(fi, "%s: output '%s' is %g at t = %g: the model left its valid range", fn,
                      v->name, x, t);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}
