/* fmu_vartable.h - the generated variable table (fmu_vars.c) as the glue sees it. */
#ifndef FMU_VARTABLE_H
#define FMU_VARTABLE_H

#include "fmu_model.h"
#include <stddef.h>

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING, FMU_ENUMERATION } FmuType;

typedef enum {
    FMU_PARAMETER,
    FMU_CALCULATED_PARAMETER,
    FMU_INPUT,
    FMU_OUTPUT,
    FMU_LOCAL
} FmuCausality;

typedef enum { FMU_CONSTANT, FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS } FmuVariability;

typedef struct {
    uint32_t vr;
    const char *name;
    FmuType type;
    FmuCausality causality;
    FmuVariability variability;
    size_t offset; /* of the field in FmuVars */
    double start_real;
    int32_t start_int; /* Integer and Enumeration */
    bool start_bool;
    const char *start_string;
    bool has_min;
    double min;
    bool has_max;
    double max;
    bool held; /* an output the model keeps itself (model.toml `held`): reading it computes nothing */
} FmuVarInfo;

/* A Real input or output that moves in whole quanta (model.toml `quantum`): its
 * value is always k * quantum, quantum = num / (the value of parameter per_vr), or
 * num when per_vr is 0. The HIL link uses it (c_src/hil/iface.c). */
typedef struct {
    uint32_t vr;
    double num;
    uint32_t per_vr;
} FmuVarQuantum;

/* An output that is, bit for bit, input a_vr minus input b_vr (b_vr 0: input a_vr) at
 * the same time (model.toml `wire_relation`): the HIL link predicts it from them. */
typedef struct {
    uint32_t vr, a_vr, b_vr;
} FmuVarRelation;

extern const FmuVarInfo fmu_var_table[]; /* sorted by value reference */
extern const size_t fmu_var_count;
extern const uint32_t fmu_var_vrs[];      /* fmu_var_table's value references, in its order */
extern const uint32_t fmu_var_dense_max;  /* vr <= this: */
extern const uint16_t fmu_var_dense[];    /* 1 + the index of vr in the table, 0: none */
extern const size_t fmu_computed_real_offsets[]; /* in FmuVars, of the computed Reals */
extern const size_t fmu_computed_real_count;
extern const FmuVarQuantum fmu_var_quanta[];
extern const size_t fmu_var_quantum_count;
extern const FmuVarRelation fmu_var_relations[];
extern const size_t fmu_var_relation_count;

/* The variable with value reference vr, or NULL. */
const FmuVarInfo *fmu_var_find(uint32_t vr);
/* Every variable at its start value (outputs at 0). */
void fmu_vars_start(FmuVars *v);
/* Computed by the model: an output, a calculated parameter or a local (not time). */
bool fmu_var_is_computed(const FmuVarInfo *v);
/* The checks of a number set into v: finite, within min/max. Logs the error
 * (prefixed by fn) and returns FMU_ERROR, or returns FMU_OK. */
FmuStatus fmu_var_check_number(FmuInstance *fi, const char *fn, const FmuVarInfo *v, double x);
/* The computed Real variables of vars (outputs, calculated parameters, locals)
 * are finite at time t, else logs which one is not and returns FMU_ERROR. */
FmuStatus fmu_vars_check_finite(FmuInstance *fi, const char *fn, const FmuVars *vars, double t);

#endif
