/* fmi2_me.c - the FMI 2.0 Model Exchange API over fmu_me.c (the FMUs whose
 * model.toml has [model_exchange]; fmi2Instantiate creates their ME instances). */
#include "fmi2Functions.h"
#include "fmu_me.h"

#define INST ((FmuInstance *)c)
#define GUARD()                                                                                    \
    do {                                                                                           \
        if (!c) return fmi2Error;                                                                  \
    } while (0)

static fmi2Status st(FmuStatus s) { return (fmi2Status)s; }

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
