/* fmu_access.c - get and set by value reference, with every check the FMI
 * standard asks for: existence, type, causality/variability against the
 * phase, finite values, min/max, enumeration items, string length. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_core.h"
#include "fmu_internal.h"
#include "fmu_me.h"

static const FmuVarInfo TIME_VAR = {0u,    "time", FMU_REAL, FMU_LOCAL, FMU_CONTINUOUS, 0,  0.0, 0,
                                    false, "",     false,    0.0,       false,          0.0, false};

static const char *type_name(FmuType t) {
    static const char *const names[] = {"Real", "Integer", "Boolean", "String", "Enumeration"};
    return names[t];
}

static const FmuVarInfo *find_var(uint32_t vr) { return vr == 0 ? &TIME_VAR : fmu_var_find(vr); }

/* FMI 2 reads enumerations with fmi2GetInteger; FMI 3 has its own Int64 call. */
static bool type_ok(FmuType want, FmuType have, FmuElem elem) {
    return want == have || (elem == EL_FMI2_INT && have == FMU_ENUMERATION);
}

static FmuStatus lookup(FmuInstance *fi, const char *fn, FmuType want, FmuElem elem, uint32_t vr,
                        const FmuVarInfo **out) {
    const FmuVarInfo *v = find_var(vr);
    if (!v) {
        fmu_error(fi, "%s: unknown value reference %u (see modelDescription.xml)", fn, vr);
        return fmu_fail(fi, FMU_ERROR);
    }
    if (!type_ok(want, v->type, elem)) {
        fmu_error(fi, "%s: variable '%s' (vr %u) is of type %s, not %s", fn, v->name, vr,
                  type_name(v->type), type_name(want));
        return fmu_fail(fi, FMU_ERROR);
    }
    *out = v;
    return FMU_OK;
}

/* Outputs are computed lazily: after a step, after an input changed. Every
 * computed Real (outputs and the values derived from them, such as a stiffness
 * or a deformation) must be finite, or the call fails. */
FmuStatus fmu_ensure_outputs(FmuInstance *fi, const char *fn) {
    if (fi->d.outputs_valid || !(fi->d.phase & (PH_INIT | PH_RUNNING | PH_STEP_FAILED)))
        return FMU_OK;
    FmuStatus s = FMU_OK;
    if (fi->d.phase == PH_INIT) s = fmu_initialize_model(fi);
    if (s <= FMU_WARNING) {
        FmuStatus s2 = model_outputs(fi, &fi->d.m, fi->d.time);
        if (s2 > s) s = s2;
    }
#ifdef FMU_ME
    if (s <= FMU_WARNING && fi->me) { /* the derivative and event indicator variables */
        FmuStatus s2 = fmu_me_compute(fi);
        if (s2 > s) s = s2;
    }
#endif
    if (s > FMU_WARNING) return fmu_fail(fi, s >= FMU_DISCARD ? FMU_ERROR : s);
    if (fmu_vars_check_finite(fi, fn, &fi->d.m.v, fi->d.time) != FMU_OK)
        return fmu_fail(fi, FMU_ERROR);
    fi->d.outputs_valid = true;
#ifdef FMU_ME
    fi->d.me_values_valid = fi->me;
#else
    fi->d.me_values_valid = true;
#endif
    return s;
}

/* A co-simulation instance computes its Model Exchange variables (states,
 * derivatives, indicators: locals there) only when one of them is read: a
 * step's outputs do not need them. */
static FmuStatus ensure_me_values(FmuInstance *fi, const char *fn, const FmuVarInfo *v) {
#ifdef FMU_ME
    if (fi->d.me_values_valid || !fi->d.outputs_valid || !fmu_me_is_me_variable(v)) return FMU_OK;
    FmuStatus s = fmu_me_compute(fi);
    if (s > FMU_WARNING) return fmu_fail(fi, FMU_ERROR);
    if (fmu_vars_check_finite(fi, fn, &fi->d.m.v, fi->d.time) != FMU_OK)
        return fmu_fail(fi, FMU_ERROR);
    fi->d.me_values_valid = true;
    return s;
#else
    (void)fi, (void)fn, (void)v;
    return FMU_OK;
#endif
}

/* The variables the checking pass found, for the pass that copies (a master's
 * gets and sets of a step are short lists). */
#define SEEN_MAX 16

FmuStatus fmu_get(FmuInstance *fi, const char *fn, FmuType want, const uint32_t vr[], size_t n,
                  void *out, FmuElem elem) {
    const FmuVarInfo *seen[SEEN_MAX];
    if (fmu_require(fi, fn, PH_READABLE) != FMU_OK) return FMU_ERROR;
    if (n > 0 && (!vr || !out)) {
        fmu_error(fi, "%s: NULL array for %zu values", fn, n);
        return fmu_fail(fi, FMU_ERROR);
    }
    FmuStatus status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        const FmuVarInfo *v;
        if (lookup(fi, fn, want, elem, vr[i], &v) != FMU_OK) return FMU_ERROR;
        if (i < SEEN_MAX) seen[i] = v;
        if (v->held) continue; /* e.g. a HIL proxy's counters: no exchange to read them */
        if (fmu_var_is_computed(v) && !fi->d.outputs_valid) {
            status = fmu_ensure_outputs(fi, fn);
            if (status > FMU_WARNING) return status;
        }
        if (!fi->d.me_values_valid && fmu_var_is_computed(v)) {
            FmuStatus s2 = ensure_me_values(fi, fn, v);
            if (s2 > FMU_WARNING) return s2;
            if (s2 > status) status = s2;
        }
    }
    for (size_t i = 0; i < n; i++) {
        const FmuVarInfo *v = i < SEEN_MAX ? seen[i] : find_var(vr[i]);
        const char *p = (const char *)&fi->d.m.v + v->offset;
        double d;
        int32_t k;
        bool b;
        switch (elem) {
        case EL_DOUBLE:
            if (v->vr == 0) d = fi->d.time;
            else memcpy(&d, p, sizeof d);
            if (!isfinite(d)) { /* e.g. left over from a computation that failed */
                fmu_error(fi,
                          "%s: '%s' is %g: a non-finite value is never returned; reset the "
                          "FMU or restore an earlier FMU state",
                          fn, v->name, d);
                return fmu_fail(fi, FMU_ERROR);
            }
            ((double *)out)[i] = d;
            break;
        case EL_INT32:
            memcpy(&k, p, sizeof k);
            ((int32_t *)out)[i] = k;
            break;
        case EL_FMI2_INT:
            memcpy(&k, p, sizeof k);
            ((int *)out)[i] = k;
            break;
        case EL_INT64:
            memcpy(&k, p, sizeof k);
            ((int64_t *)out)[i] = k;
            break;
        case EL_INT_BOOL:
            memcpy(&b, p, sizeof b);
            ((int *)out)[i] = b ? 1 : 0;
            break;
        case EL_BOOL:
            memcpy(&b, p, sizeof b);
            ((bool *)out)[i] = b;
            break;
        case EL_STRING: ((const char **)out)[i] = p; break;
        }
    }
    return status;
}

static const char *settable(const FmuInstance *fi, const FmuVarInfo *v) {
    int phase = fi->d.phase;
    if (v->vr == 0) return "is the independent variable; doStep advances it";
    if (v->variability == FMU_CONSTANT) return "is a constant";
    switch (v->causality) {
    case FMU_OUTPUT: return "is an output: the FMU computes it";
    case FMU_CALCULATED_PARAMETER: return "is a calculated parameter: the FMU computes it";
    case FMU_LOCAL: return "is a local variable: the FMU computes it";
    case FMU_INPUT:
        return (phase & (PH_INSTANTIATED | PH_INIT | PH_RUNNING))
                   ? NULL
                   : "is an input: it can be set before and during the simulation only";
    case FMU_PARAMETER:
        if (v->variability == FMU_TUNABLE && phase == PH_CONT)
            return "is a tunable parameter: Model Exchange sets it in event mode only";
        if (v->variability == FMU_TUNABLE)
            return (phase & (PH_INSTANTIATED | PH_INIT | PH_STEP | PH_EVENT))
                       ? NULL
                       : "is a tunable parameter: it can be set before and during the simulation "
                         "only";
        return (phase & (PH_INSTANTIATED | PH_INIT))
                   ? NULL
                   : "is a fixed parameter: it can only be set before initialization ends";
    }
    return "cannot be set";
}

static double read_number(const void *in, size_t i, FmuElem elem) {
    switch (elem) {
    case EL_DOUBLE: return ((const double *)in)[i];
    case EL_INT32: return ((const int32_t *)in)[i];
    case EL_FMI2_INT: return ((const int *)in)[i];
    case EL_INT64: return (double)((const int64_t *)in)[i];
    default: return 0.0;
    }
}

static FmuStatus check_value(FmuInstance *fi, const char *fn, const FmuVarInfo *v, const void *in,
                             size_t i, FmuElem elem) {
    if (elem == EL_STRING) {
        const char *s = ((const char *const *)in)[i];
        if (!s || strlen(s) >= FMU_STRING_MAX) {
            fmu_error(fi, "%s: '%s' must be a string shorter than %d bytes", fn, v->name,
                      FMU_STRING_MAX);
            return FMU_ERROR;
        }
        return FMU_OK;
    }
    if (elem == EL_INT_BOOL || elem == EL_BOOL) return FMU_OK;
    double x = read_number(in, i, elem);
    if (elem == EL_INT64 && (x < INT32_MIN || x > INT32_MAX)) {
        fmu_error(fi, "%s: '%s' = %.0f does not fit a 32-bit integer", fn, v->name, x);
        return FMU_ERROR;
    }
    return fmu_var_check_number(fi, fn, v, x);
}

static void store(FmuInstance *fi, const FmuVarInfo *v, const void *in, size_t i, FmuElem elem) {
    char *p = (char *)&fi->d.m.v + v->offset;
    double d;
    int32_t k;
    bool b;
    switch (elem) {
    case EL_DOUBLE:
        d = ((const double *)in)[i];
        memcpy(p, &d, sizeof d);
        break;
    case EL_INT32:
        k = ((const int32_t *)in)[i];
        memcpy(p, &k, sizeof k);
        break;
    case EL_FMI2_INT:
        k = ((const int *)in)[i];
        memcpy(p, &k, sizeof k);
        break;
    case EL_INT64:
        k = (int32_t)((const int64_t *)in)[i];
        memcpy(p, &k, sizeof k);
        break;
    case EL_INT_BOOL:
        b = ((const int *)in)[i] != 0;
        memcpy(p, &b, sizeof b);
        break;
    case EL_BOOL:
        b = ((const bool *)in)[i];
        memcpy(p, &b, sizeof b);
        break;
    case EL_STRING: snprintf(p, FMU_STRING_MAX, "%s", ((const char *const *)in)[i]); break;
    }
}

FmuStatus fmu_set(FmuInstance *fi, const char *fn, FmuType want, const uint32_t vr[], size_t n,
                  const void *in, FmuElem elem) {
    if (fmu_require(fi, fn, PH_INSTANTIATED | PH_INIT | PH_RUNNING) != FMU_OK) return FMU_ERROR;
    if (n > 0 && (!vr || !in)) {
        fmu_error(fi, "%s: NULL array for %zu values", fn, n);
        return fmu_fail(fi, FMU_ERROR);
    }
    bool tunables = false;
    const FmuVarInfo *seen[SEEN_MAX];
    for (size_t i = 0; i < n; i++) { /* check everything before changing anything */
        const FmuVarInfo *v;
        if (lookup(fi, fn, want, elem, vr[i], &v) != FMU_OK) return FMU_ERROR;
        if (i < SEEN_MAX) seen[i] = v;
        const char *why = settable(fi, v);
        if (why) {
            fmu_error(fi, "%s: '%s' (vr %u) %s", fn, v->name, vr[i], why);
            return fmu_fail(fi, FMU_ERROR);
        }
        if (check_value(fi, fn, v, in, i, elem) != FMU_OK) return fmu_fail(fi, FMU_ERROR);
        tunables = tunables || v->causality == FMU_PARAMETER;
    }
    FmuModel *saved = NULL;
    if (tunables && (fi->d.phase & PH_RUNNING)) {
        saved = malloc(sizeof *saved);
        if (!saved) {
            fmu_error(fi, "%s: out of memory", fn);
            return fmu_fail(fi, FMU_ERROR);
        }
        memcpy(saved, &fi->d.m, sizeof *saved);
    }
    for (size_t i = 0; i < n; i++) store(fi, i < SEEN_MAX ? seen[i] : find_var(vr[i]), in, i, elem);
    fi->d.outputs_valid = false;
    FmuStatus s = FMU_OK;
    if (saved) {
        s = model_check(fi, &fi->d.m);
        if (s > FMU_WARNING) memcpy(&fi->d.m, saved, sizeof *saved); /* keep the old values */
        free(saved);
        if (s > FMU_WARNING) return fmu_fail(fi, FMU_ERROR);
    }
    return s;
}
