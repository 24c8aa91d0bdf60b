/* fmu_core.h - the version-independent half of the FMI glue.
 * fmi2_glue.c and fmi3_glue.c translate their API onto these calls. */
#ifndef FMU_CORE_H
#define FMU_CORE_H

#include "fmu_vartable.h"

/* Phases of the co-simulation state machine (common to FMI 2 and FMI 3). */
typedef enum {
    PH_INSTANTIATED = 1 << 0,
    PH_INIT = 1 << 1,
    PH_STEP = 1 << 2,        /* FMI 2 stepComplete, FMI 3 Step Mode */
    PH_STEP_FAILED = 1 << 3, /* FMI 2 stepFailed: the last doStep returned Discard */
    PH_TERMINATED = 1 << 4,
    PH_ERROR = 1 << 5,
    PH_FATAL = 1 << 6,
    PH_EVENT = 1 << 7, /* Model Exchange: Event Mode */
    PH_CONT = 1 << 8   /* Model Exchange: Continuous-Time Mode */
} FmuPhase;

#define PH_ANY_ALIVE                                                                               \
    (PH_INSTANTIATED | PH_INIT | PH_STEP | PH_STEP_FAILED | PH_TERMINATED | PH_ERROR | PH_EVENT |  \
     PH_CONT)
#define PH_READABLE                                                                                \
    (PH_INIT | PH_STEP | PH_STEP_FAILED | PH_TERMINATED | PH_ERROR | PH_EVENT | PH_CONT)
/* where the simulation runs: inputs may be set, outputs are computed */
#define PH_RUNNING (PH_STEP | PH_EVENT | PH_CONT)

/* Passes one formatted message to the importer's callback (cb_env, cb_fn). */
typedef void (*FmuLogSink)(const FmuInstance *fi, FmuStatus status, const char *category,
                           const char *message);
typedef void (*FmuCallback)(void);

/* What an FMU state snapshot holds: plain data, copied whole. */
typedef struct {
    FmuModel m;
    double time;
    double start_time;
    double stop_time;
    bool stop_defined;
    bool outputs_valid;
    bool me_values_valid; /* with the outputs: the states, derivatives, event indicators */
    int phase;
} FmuData;

struct FmuInstance {
    FmuData d;
    char name[256];
    FmuLogSink sink;
    void *cb_env;      /* the importer's environment pointer */
    FmuCallback cb_fn; /* the importer's logger, as the front end needs it */
    unsigned categories;              /* bit i: messages of LOG_CATEGORIES[i] are passed on */
    unsigned categories_instantiated; /* as instantiate set them: reset returns to them */
    /* FMI 3 stays in Step Mode after a Discard (the importer may go on from the
     * last successful time); FMI 2 enters stepFailed, where doStep is refused. */
    bool step_after_discard;
    bool me; /* instantiated for Model Exchange (fmu_me.c), not co-simulation */
    char resource_dir[4096];
};

FmuInstance *fmu_create(const char *name, const char *token, const char *resources,
                        bool resources_is_uri, FmuLogSink sink, void *cb_env, FmuCallback cb_fn,
                        bool logging_on);
void fmu_destroy(FmuInstance *fi);

/* Refuse a call made in the wrong phase (logs and enters the error phase). */
FmuStatus fmu_require(FmuInstance *fi, const char *fn, int allowed);
/* Record an error status: the instance enters the error phase. */
FmuStatus fmu_fail(FmuInstance *fi, FmuStatus status);
/* setDebugLogging: on/off for the listed categories (all of them when n = 0). */
FmuStatus fmu_set_logging(FmuInstance *fi, bool on, size_t n, const char *const categories[]);

FmuStatus fmu_setup_experiment(FmuInstance *fi, double start, bool stop_defined, double stop);
FmuStatus fmu_enter_init(FmuInstance *fi);
FmuStatus fmu_exit_init(FmuInstance *fi);
FmuStatus fmu_do_step(FmuInstance *fi, double t, double h);
FmuStatus fmu_terminate(FmuInstance *fi);
FmuStatus fmu_reset(FmuInstance *fi);

/* Typed access. 'want' is the FMI type of the caller's function (Integer and
 * Enumeration share int32_t storage); 'elem' says how the caller's array is laid out. */
typedef enum {
    EL_DOUBLE,   /* double */
    EL_INT32,    /* int32_t (fmi3Int32) */
    EL_FMI2_INT, /* int (fmi2Integer: Integer and Enumeration variables) */
    EL_INT64,    /* int64_t (fmi3Int64 for enumerations) */
    EL_INT_BOOL, /* int (fmi2Boolean) */
    EL_BOOL,     /* bool (fmi3Boolean) */
    EL_STRING    /* const char * */
} FmuElem;

FmuStatus fmu_get(FmuInstance *fi, const char *fn, FmuType want, const uint32_t vr[], size_t n,
                  void *out, FmuElem elem);
FmuStatus fmu_set(FmuInstance *fi, const char *fn, FmuType want, const uint32_t vr[], size_t n,
                  const void *in, FmuElem elem);

/* FMU state snapshots and their serialized form. */
FmuStatus fmu_state_get(FmuInstance *fi, void **state);
FmuStatus fmu_state_set(FmuInstance *fi, const void *state);
FmuStatus fmu_state_free(FmuInstance *fi, void **state);
size_t fmu_state_serialized_size(void);
FmuStatus fmu_state_serialize(FmuInstance *fi, const void *state, char *buf, size_t size);
FmuStatus fmu_state_deserialize(FmuInstance *fi, const char *buf, size_t size, void **state);

FmuStatus fmu_unsupported(FmuInstance *fi, const char *fn);

#endif
