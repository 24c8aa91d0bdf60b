/* fmi3_me.c - the FMI 3.0 Model Exchange API over fmu_me.c (the FMUs whose
 * model.toml has [model_exchange]; fmi3InstantiateModelExchange creates their
 * ME instances). */
#include "fmi3Functions.h"
#include "fmu_me.h"

#define INST ((FmuInstance *)instance)
#define GUARD()                                                                                    \
    do {                                                                                           \
        if (!instance) return fmi3Error;                                                           \
    } while (0)

static fmi3Status st(FmuStatus s) { return (fmi3Status)s; }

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
    if (!nextEventTimeDefined || !nextEventTime) return null_out(instance, "fmi3UpdateDiscreteStates");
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

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    GUARD();
    if (!nEventIndicators) return null_out(instance, "fmi3GetNumberOfEventIndicators");
    if (fmu_require(INST, "fmi3GetNumberOfEventIndicators", PH_ANY_ALIVE) != FMU_OK)
        return fmi3Error;
    *nEventIndicators = FMU_NZ;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    GUARD();
    if (!nContinuousStates) return null_out(instance, "fmi3GetNumberOfContinuousStates");
    if (fmu_require(INST, "fmi3GetNumberOfContinuousStates", PH_ANY_ALIVE) != FMU_OK)
        return fmi3Error;
    *nContinuousStates = FMU_NX;
    return fmi3OK;
}
