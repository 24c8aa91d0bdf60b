/* fmi3_glue.c - the FMI 3.0 co-simulation API over fmu_core.
 * Model Exchange (at the end, in the FMUs that declare it), Scheduled Execution,
 * clocks and the value types this project does not use are refused with a
 * logged error. */
#include <stdlib.h>

#include "fmi3Functions.h"
#include "fmu_core.h"

#define INST ((FmuInstance *)instance)
#define GUARD()                                                                                    \
    do {                                                                                           \
        if (!instance) return fmi3Error;                                                           \
    } while (0)

static fmi3Status st(FmuStatus s) { return (fmi3Status)s; }

static void sink3(const FmuInstance *fi, FmuStatus status, const char *category,
                  const char *message) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)fi->cb_fn;
    if (log) log(fi->cb_env, (fmi3Status)status, category, message);
}

static fmi3Status counts(fmi3Instance instance, const char *fn, size_t nvr, size_t nValues) {
    if (nvr == nValues) return fmi3OK;
    fmu_error(INST, "%s: %zu value references but %zu values (all variables are scalars)", fn, nvr,
              nValues);
    return st(fmu_fail(INST, FMU_ERROR));
}

/* A value type no variable of this FMU has. */
static fmi3Status no_such_type(fmi3Instance instance, const char *fn, size_t nvr,
                               const fmi3ValueReference vr[]) {
    GUARD();
    if (fmu_require(INST, fn, PH_ANY_ALIVE) != FMU_OK) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    fmu_error(INST, "%s: this FMU has no variables of this type (value reference %u)", fn,
              vr ? vr[0] : 0u);
    return st(fmu_fail(INST, FMU_ERROR));
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    GUARD();
    return st(fmu_set_logging(INST, loggingOn, nCategories, categories));
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
#ifdef FMU_ME /* model.toml has [model_exchange]: the ME calls at the end */
    (void)visible;
    FmuInstance *fi = fmu_create(instanceName, instantiationToken, resourcePath, false, sink3,
                                 instanceEnvironment, (FmuCallback)logMessage, loggingOn);
    if (fi) fi->me = true;
    return fi;
#else
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables,
        (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (eventModeUsed) { /* hasEventMode is false: refused here, not at enterEventMode */
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has no "
                       "Event Mode (hasEventMode = false); instantiate with eventModeUsed = "
                       "false");
        return NULL;
    }
    FmuInstance *fi = fmu_create(instanceName, instantiationToken, resourcePath, false, sink3,
                                 instanceEnvironment, (FmuCallback)logMessage, loggingOn);
    if (fi) fi->step_after_discard = true;
    return fi;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { fmu_destroy(INST); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance;
    GUARD();
    if (fmu_setup_experiment(INST, startTime, stopTimeDefined, stopTime) != FMU_OK)
        return fmi3Error;
    return st(fmu_enter_init(INST));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GUARD();
    return st(fmu_exit_init(INST));
}

#ifndef FMU_ME
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD();
    return st(fmu_unsupported(INST, "fmi3EnterEventMode (hasEventMode is false)"));
}
#endif

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GUARD();
    return st(fmu_terminate(INST));
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GUARD();
    return st(fmu_reset(INST));
}

/* ---- the value types this project uses -------------------------------- */

#define ACCESS(NAME, WANT, CTYPE, ELEM)                                                            \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,     \
                             CTYPE values[], size_t nValues) {                                     \
        GUARD();                                                                                   \
        if (counts(instance, "fmi3Get" #NAME, nvr, nValues) != fmi3OK) return fmi3Error;           \
        return st(fmu_get(INST, "fmi3Get" #NAME, WANT, vr, nvr, (void *)values, ELEM));            \
    }                                                                                              \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,     \
                             const CTYPE values[], size_t nValues) {                               \
        GUARD();                                                                                   \
        if (counts(instance, "fmi3Set" #NAME, nvr, nValues) != fmi3OK) return fmi3Error;           \
        return st(fmu_set(INST, "fmi3Set" #NAME, WANT, vr, nvr, values, ELEM));                    \
    }

ACCESS(Float64, FMU_REAL, fmi3Float64, EL_DOUBLE)
ACCESS(Int32, FMU_INTEGER, fmi3Int32, EL_INT32)
ACCESS(Int64, FMU_ENUMERATION, fmi3Int64, EL_INT64)
ACCESS(Boolean, FMU_BOOLEAN, fmi3Boolean, EL_BOOL)
ACCESS(String, FMU_STRING, fmi3String, EL_STRING)

/* ---- the value types no variable has ------------------------------------ */

#define NO_TYPE(NAME, CTYPE)                                                                       \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,     \
                             CTYPE values[], size_t nValues) {                                     \
        (void)values, (void)nValues;                                                               \
        return no_such_type(instance, "fmi3Get" #NAME, nvr, vr);                                   \
    }                                                                                              \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,     \
                             const CTYPE values[], size_t nValues) {                               \
        (void)values, (void)nValues;                                                               \
        return no_such_type(instance, "fmi3Set" #NAME, nvr, vr);                                   \
    }

NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(UInt32, fmi3UInt32)
NO_TYPE(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3GetBinary", nvr, vr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3SetBinary", nvr, vr);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)values;
    return no_such_type(instance, "fmi3GetClock", nvr, vr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)values;
    return no_such_type(instance, "fmi3SetClock", nvr, vr);
}

/* ---- FMU state ------------------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD();
    return st(fmu_state_get(INST, FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    GUARD();
    return st(fmu_state_set(INST, FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD();
    return st(fmu_state_free(INST, FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    GUARD();
    if (!size) return fmi3Error;
    *size = fmu_state_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    GUARD();
    return st(fmu_state_serialize(INST, FMUState, (char *)serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    GUARD();
    return st(fmu_state_deserialize(INST, (const char *)serializedState, size, FMUState));
}

/* ---- co-simulation --------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    GUARD();
    /* Without event mode the FMU is already in Step Mode after initialization. */
    return st(fmu_require(INST, "fmi3EnterStepMode", PH_STEP));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    GUARD();
    FmuStatus s = fmu_do_step(INST, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = INST->d.time;
    return st(s);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    GUARD();
    return st(fmu_unsupported(INST, "fmi3GetOutputDerivatives"));
}

/* ---- everything else is refused ------------------------------------------ */

#define REFUSE(NAME, ...)                                                                          \
    fmi3Status NAME(fmi3Instance instance, __VA_ARGS__) {                                          \
        GUARD();                                                                                   \
        return st(fmu_unsupported(INST, #NAME));                                                   \
    }
#define REFUSE0(NAME)                                                                              \
    fmi3Status NAME(fmi3Instance instance) {                                                       \
        GUARD();                                                                                   \
        return st(fmu_unsupported(INST, #NAME));                                                   \
    }

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
REFUSE(fmi3GetNumberOfVariableDependencies, fmi3ValueReference valueReference, size_t *n)
REFUSE(fmi3GetVariableDependencies, fmi3ValueReference dependent,
       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
       size_t nDependencies)
REFUSE(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
       const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
       fmi3Float64 sensitivity[], size_t nSensitivity)
REFUSE(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
       const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
       fmi3Float64 sensitivity[], size_t nSensitivity)
REFUSE0(fmi3EnterConfigurationMode)
REFUSE0(fmi3ExitConfigurationMode)
REFUSE(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
       fmi3IntervalQualifier qualifiers[])
REFUSE(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
       fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
REFUSE(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
REFUSE(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
       fmi3UInt64 resolutions[])
REFUSE(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr,
       const fmi3Float64 intervals[])
REFUSE(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t nvr,
       const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
REFUSE(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
REFUSE(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
       const fmi3UInt64 resolutions[])
REFUSE0(fmi3EvaluateDiscreteStates)
#ifndef FMU_ME
REFUSE(fmi3UpdateDiscreteStates, fmi3Boolean *discreteStatesNeedUpdate,
       fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
       fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
       fmi3Float64 *nextEventTime)
#endif
#ifndef FMU_ME /* the Model Exchange calls: at the end in an FMU that has them */
REFUSE0(fmi3EnterContinuousTimeMode)
REFUSE(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
REFUSE(fmi3SetTime, fmi3Float64 time)
REFUSE(fmi3SetContinuousStates, const fmi3Float64 continuousStates[], size_t nContinuousStates)
REFUSE(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[], size_t nContinuousStates)
REFUSE(fmi3GetEventIndicators, fmi3Float64 eventIndicators[], size_t nEventIndicators)
REFUSE(fmi3GetContinuousStates, fmi3Float64 continuousStates[], size_t nContinuousStates)
REFUSE(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t nContinuousStates)
REFUSE(fmi3GetNumberOfEventIndicators, size_t *nEventIndicators)
REFUSE(fmi3GetNumberOfContinuousStates, size_t *nContinuousStates)
#endif
REFUSE(fmi3ActivateModelPartition, fmi3ValueReference clockReference, fmi3Float64 activationTime)
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

/* ---- Model Exchange: the FMUs whose model.toml has [model_exchange] (fmu_me.c) ---- */
#ifdef FMU_ME
#include "fmu_me.h"

static fmi3Status null_out(fmi3Instance instance, const char *fn) {
    fmu_error(INST, "%s: an output pointer is NULL", fn);
    return st(fmu_fail(INST, FMU_ERROR));
}

static void set_flag(fmi3Boolean *p, bool value) {
    if (p) *p = value;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD();
    if (!INST->me) /* co-simulation: hasEventMode is false */
        return st(fmu_unsupported(INST, "fmi3EnterEventMode (hasEventMode is false)"));
    return st(fmu_me_enter_event_mode(INST, "fmi3EnterEventMode"));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    GUARD();
    if (!nextEventTimeDefined || !nextEventTime)
        return null_out(instance, "fmi3UpdateDiscreteStates");
    FmuEventInfo e;
    FmuStatus s = fmu_me_update_discrete(INST, "fmi3UpdateDiscreteStates", &e);
    if (s > FMU_WARNING) return st(s);
    set_flag(discreteStatesNeedUpdate, false); /* one update settles every discrete state */
    set_flag(terminateSimulation, false);
    set_flag(nominalsOfContinuousStatesChanged, false);
    set_flag(valuesOfContinuousStatesChanged, e.states_changed);
    *nextEventTimeDefined = e.next_time_defined;
    *nextEventTime = e.next_time;
    return st(s);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    GUARD();
    return st(fmu_me_enter_continuous(INST, "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    GUARD();
    if (!enterEventMode || !terminateSimulation)
        return null_out(instance, "fmi3CompletedIntegratorStep");
    FmuStatus s = fmu_me_completed_step(INST, "fmi3CompletedIntegratorStep");
    *enterEventMode = fmi3False; /* no step events */
    *terminateSimulation = fmi3False;
    return st(s);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    GUARD();
    return st(fmu_me_set_time(INST, "fmi3SetTime", time, PH_EVENT | PH_CONT));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    GUARD();
    return st(fmu_me_set_states(INST, "fmi3SetContinuousStates", continuousStates,
                                nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    GUARD();
    return st(fmu_me_get_derivatives(INST, "fmi3GetContinuousStateDerivatives", derivatives,
                                     nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    GUARD();
    return st(
        fmu_me_get_indicators(INST, "fmi3GetEventIndicators", eventIndicators, nEventIndicators));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    GUARD();
    return st(fmu_me_get_states(INST, "fmi3GetContinuousStates", continuousStates,
                                nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    GUARD();
    return st(fmu_me_get_nominals(INST, "fmi3GetNominalsOfContinuousStates", nominals,
                                  nContinuousStates));
}

/* A count the modelDescription also states. */
static fmi3Status state_count(fmi3Instance instance, const char *fn, size_t *out, size_t n) {
    GUARD();
    if (!out) return null_out(instance, fn);
    if (fmu_require(INST, fn, PH_ANY_ALIVE) != FMU_OK) return fmi3Error;
    *out = n;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    return state_count(instance, "fmi3GetNumberOfEventIndicators", nEventIndicators, FMU_NZ);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    return state_count(instance, "fmi3GetNumberOfContinuousStates", nContinuousStates, FMU_NX);
}
#endif
