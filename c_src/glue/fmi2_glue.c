/* fmi2_glue.c - the FMI 2.0 co-simulation API over fmu_core. */
#include <stdlib.h>

#include "fmi2Functions.h"
#include "fmu_core.h"

#define INST ((FmuInstance *)c)
#define GUARD()                                                                                    \
    do {                                                                                           \
        if (!c) return fmi2Error;                                                                  \
    } while (0)

static fmi2Status st(FmuStatus s) { return (fmi2Status)s; }

/* The FMI 2 logger takes a printf format (FMI 2.0, 2.1.5): a literal '%' is doubled.
 * FMI 3's logMessage takes the text as it is. */
static void sink2(const FmuInstance *fi, FmuStatus status, const char *category,
                  const char *message) {
    const fmi2CallbackFunctions *cb = fi->cb_env;
    if (!cb || !cb->logger) return;
    char escaped[4096];
    size_t j = 0;
    for (size_t i = 0; message[i] && j + 2 < sizeof escaped; i++) {
        escaped[j++] = message[i];
        if (message[i] == '%') escaped[j++] = '%';
    }
    escaped[j] = '\0';
    cb->logger(cb->componentEnvironment, fi->name, (fmi2Status)status, category, escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
#ifdef FMU_ME
    const bool me_ok = true; /* model.toml has [model_exchange]: the ME calls below */
#else
    const bool me_ok = false;
#endif
    if (fmuType != fmi2CoSimulation && !(fmuType == fmi2ModelExchange && me_ok)) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                              fmi2Error, "logStatusError",
                              me_ok ? "fmi2Instantiate: fmuType must be fmi2ModelExchange or "
                                      "fmi2CoSimulation"
                                    : "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    /* The callbacks struct is the importer's and outlives the instance (FMI 2, 2.1.5). */
    FmuInstance *fi = fmu_create(instanceName, guid, resourceLocation, true, sink2,
                                 (void *)functions, NULL, loggingOn != fmi2False);
    if (fi) fi->me = fmuType == fmi2ModelExchange;
    return fi;
}

void fmi2FreeInstance(fmi2Component c) { fmu_destroy(INST); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    GUARD();
    return st(fmu_set_logging(INST, loggingOn != fmi2False, nCategories, categories));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    GUARD();
    return st(fmu_setup_experiment(INST, startTime, stopTimeDefined != fmi2False, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GUARD();
    return st(fmu_enter_init(INST));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GUARD();
    return st(fmu_exit_init(INST));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    GUARD();
    return st(fmu_terminate(INST));
}

fmi2Status fmi2Reset(fmi2Component c) {
    GUARD();
    return st(fmu_reset(INST));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    GUARD();
    return st(fmu_get(INST, "fmi2GetReal", FMU_REAL, vr, nvr, value, EL_DOUBLE));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    GUARD();
    return st(fmu_get(INST, "fmi2GetInteger", FMU_INTEGER, vr, nvr, value, EL_FMI2_INT));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    GUARD();
    return st(fmu_get(INST, "fmi2GetBoolean", FMU_BOOLEAN, vr, nvr, value, EL_INT_BOOL));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    GUARD();
    return st(fmu_get(INST, "fmi2GetString", FMU_STRING, vr, nvr, (void *)value, EL_STRING));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    GUARD();
    return st(fmu_set(INST, "fmi2SetReal", FMU_REAL, vr, nvr, value, EL_DOUBLE));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    GUARD();
    return st(fmu_set(INST, "fmi2SetInteger", FMU_INTEGER, vr, nvr, value, EL_FMI2_INT));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    GUARD();
    return st(fmu_set(INST, "fmi2SetBoolean", FMU_BOOLEAN, vr, nvr, value, EL_INT_BOOL));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    GUARD();
    return st(fmu_set(INST, "fmi2SetString", FMU_STRING, vr, nvr, value, EL_STRING));
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GUARD();
    return st(fmu_state_get(INST, FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    GUARD();
    return st(fmu_state_set(INST, FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GUARD();
    return st(fmu_state_free(INST, FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    GUARD();
    if (!size) return fmi2Error;
    *size = fmu_state_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    GUARD();
    return st(fmu_state_serialize(INST, FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    GUARD();
    return st(fmu_state_deserialize(INST, serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    GUARD();
    return st(fmu_unsupported(INST, "fmi2GetDirectionalDerivative"));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    GUARD();
    return st(fmu_unsupported(INST, "fmi2SetRealInputDerivatives"));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    GUARD();
    return st(fmu_unsupported(INST, "fmi2GetRealOutputDerivatives"));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    GUARD();
    FmuStatus s = fmu_do_step(INST, currentCommunicationPoint, communicationStepSize);
    /* FMI 2.0 (4.2.1): a stepFinished the importer provided is called after a completed
     * step. Steps are synchronous, so it is called before doStep returns, with the
     * status doStep returns; a step refused with Error or Fatal did not complete. */
    const fmi2CallbackFunctions *cb = INST->cb_env;
    if (s <= FMU_DISCARD && cb && cb->stepFinished)
        cb->stepFinished(cb->componentEnvironment, st(s));
    return st(s);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD();
    return st(fmu_unsupported(INST, "fmi2CancelStep (steps are synchronous)"));
}

/* ---- status queries (FMI 2.0, 4.2.3) ----------------------------------------
 * Steps are synchronous: no doStep ever returns fmi2Pending. A status kind this
 * FMU cannot answer gives fmi2Discard with a message, and the instance lives on. */

#define STATUS_PHASES (PH_STEP | PH_STEP_FAILED | PH_TERMINATED | PH_ERROR)

static const char *kind_name(fmi2StatusKind s) {
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "an unknown status kind";
    }
}

/* Phase and pointer checks; fmi2OK when the query may be answered. */
static fmi2Status status_query(fmi2Component c, const char *fn, const void *value) {
    if (fmu_require(INST, fn, STATUS_PHASES) != FMU_OK) return fmi2Error;
    if (value) return fmi2OK;
    fmu_error(INST, "%s: the value pointer is NULL", fn);
    return st(fmu_fail(INST, FMU_ERROR));
}

static fmi2Status not_available(fmi2Component c, const char *fn, fmi2StatusKind s) {
    fmu_discard(INST,
                "%s: %s is not available from this function (steps are synchronous: "
                "fmi2GetStatus gives fmi2DoStepStatus, fmi2GetRealStatus "
                "fmi2LastSuccessfulTime, fmi2GetBooleanStatus fmi2Terminated)",
                fn, kind_name(s));
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    GUARD();
    fmi2Status q = status_query(c, "fmi2GetStatus", value);
    if (q != fmi2OK) return q;
    if (s != fmi2DoStepStatus) return not_available(c, "fmi2GetStatus", s);
    *value = INST->d.phase == PH_STEP_FAILED ? fmi2Discard : fmi2OK; /* the last doStep's */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    GUARD();
    fmi2Status q = status_query(c, "fmi2GetRealStatus", value);
    if (q != fmi2OK) return q;
    if (s != fmi2LastSuccessfulTime) return not_available(c, "fmi2GetRealStatus", s);
    *value = INST->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    GUARD();
    fmi2Status q = status_query(c, "fmi2GetIntegerStatus", value);
    return q != fmi2OK ? q : not_available(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    GUARD();
    fmi2Status q = status_query(c, "fmi2GetBooleanStatus", value);
    if (q != fmi2OK) return q;
    if (s != fmi2Terminated) return not_available(c, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    GUARD();
    fmi2Status q = status_query(c, "fmi2GetStringStatus", value);
    return q != fmi2OK ? q : not_available(c, "fmi2GetStringStatus", s);
}

/* ---- Model Exchange: the FMUs whose model.toml has [model_exchange] (fmu_me.c) ---- */
#ifdef FMU_ME
#include "fmu_me.h"

static fmi2Status null_out(fmi2Component c, const char *fn) {
    fmu_error(INST, "%s: an output pointer is NULL", fn);
    return st(fmu_fail(INST, FMU_ERROR));
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    GUARD();
    return st(fmu_me_enter_event_mode(INST, "fmi2EnterEventMode"));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    GUARD();
    if (!info) return null_out(c, "fmi2NewDiscreteStates");
    FmuEventInfo e;
    FmuStatus s = fmu_me_update_discrete(INST, "fmi2NewDiscreteStates", &e);
    if (s > FMU_WARNING) return st(s);
    info->newDiscreteStatesNeeded = fmi2False; /* one update settles every discrete state */
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = e.states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = e.next_time_defined ? fmi2True : fmi2False;
    info->nextEventTime = e.next_time;
    return st(s);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    GUARD();
    return st(fmu_me_enter_continuous(INST, "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    GUARD();
    if (!enterEventMode || !terminateSimulation)
        return null_out(c, "fmi2CompletedIntegratorStep");
    FmuStatus s = fmu_me_completed_step(INST, "fmi2CompletedIntegratorStep");
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    return st(s);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    GUARD();
    return st(fmu_me_set_time(INST, "fmi2SetTime", time, PH_EVENT | PH_CONT));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    GUARD();
    return st(fmu_me_set_states(INST, "fmi2SetContinuousStates", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    GUARD();
    return st(fmu_me_get_derivatives(INST, "fmi2GetDerivatives", derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    GUARD();
    return st(fmu_me_get_indicators(INST, "fmi2GetEventIndicators", eventIndicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    GUARD();
    return st(fmu_me_get_states(INST, "fmi2GetContinuousStates", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    GUARD();
    return st(fmu_me_get_nominals(INST, "fmi2GetNominalsOfContinuousStates", x_nominal, nx));
}
#endif
