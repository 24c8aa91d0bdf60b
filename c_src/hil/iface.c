/* iface.c - the variables that cross the HIL link and their hash. */
#include <math.h>
#include <string.h>

#include "iface.h"
#include "protocol.h"

static uint64_t hash_var(uint64_t h, const FmuVarInfo *v) {
    uint8_t tag[6] = {(uint8_t)v->vr,         (uint8_t)(v->vr >> 8), (uint8_t)(v->vr >> 16),
                      (uint8_t)(v->vr >> 24), (uint8_t)v->type,      (uint8_t)v->causality};
    h = hil_hash_bytes(h, tag, sizeof tag);
    return hil_hash_bytes(h, v->name, strlen(v->name) + 1); /* with its NUL: names stay apart */
}

int hil_iface_load(HilIface *f, const char **why) {
    memset(f, 0, sizeof *f);
    uint64_t h = HIL_HASH_INIT;
    uint8_t version = HIL_VERSION;
    h = hil_hash_bytes(h, &version, 1);
    for (size_t i = 0; i < fmu_var_count; i++) {
        const FmuVarInfo *v = &fmu_var_table[i];
        if (v->vr >= HIL_VR_BASE || v->variability == FMU_CONSTANT) continue;
        size_t *n;
        const FmuVarInfo **list;
        if (v->causality == FMU_PARAMETER && v->type == FMU_STRING)
            n = &f->n_strings, list = f->strings;
        else if (v->causality == FMU_PARAMETER) n = &f->n_params, list = f->params;
        else if (v->causality == FMU_INPUT) n = &f->n_inputs, list = f->inputs;
        else if (v->causality == FMU_OUTPUT) n = &f->n_outputs, list = f->outputs;
        else continue;
        if (v->type == FMU_STRING && v->causality != FMU_PARAMETER) {
            *why = "String inputs and outputs cannot cross the HIL link (values are float64)";
            return -1;
        }
        if (*n >= HIL_IFACE_MAX) {
            *why = "more than 256 variables of one kind";
            return -1;
        }
        list[(*n)++] = v;
        h = hash_var(h, v);
    }
    if (f->n_params + f->n_outputs > HIL_MAX_VALUES) {
        *why = "parameters and safe outputs do not fit one CONFIG frame (256 values)";
        return -1;
    }
    f->hash = h;
    return 0;
}

double hil_get_number(const FmuVars *vars, const FmuVarInfo *info) {
    const char *p = (const char *)vars + info->offset;
    double d;
    int32_t k;
    bool b;
    switch (info->type) {
    case FMU_REAL: memcpy(&d, p, sizeof d); return d;
    case FMU_INTEGER:
    case FMU_ENUMERATION: memcpy(&k, p, sizeof k); return (double)k;
    case FMU_BOOLEAN: memcpy(&b, p, sizeof b); return b ? 1.0 : 0.0;
    case FMU_STRING: break;
    }
    return 0.0;
}

int hil_set_number(FmuVars *vars, const FmuVarInfo *info, double x) {
    char *p = (char *)vars + info->offset;
    if (info->type == FMU_REAL) {
        memcpy(p, &x, sizeof x);
        return 0;
    }
    if (info->type == FMU_BOOLEAN) {
        if (x != 0.0 && x != 1.0) return -1;
        bool b = x == 1.0;
        memcpy(p, &b, sizeof b);
        return 0;
    }
    if (info->type == FMU_STRING || !(x >= -2147483648.0 && x <= 2147483647.0) || x != floor(x))
        return -1;
    int32_t k = (int32_t)x;
    memcpy(p, &k, sizeof k);
    return 0;
}
