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

static void sink2(const FmuInstance *fi, FmuStatus status, const char *category,
                  const char *message) {
    const fmi2CallbackFunctions *cb = fi->cb_env;
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, fi->name, (fmi2Status)status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                              fmi2Error, "logStatusError",
                              "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    /* The callbacks struct is the importer's and outlives the instance (FMI 2, 2.1.5). */
    return fmu_create(instanceName, guid, resourceLocation, true, sink2, (void *)functions, NULL,
                      loggingOn != fmi2False);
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
    return st(fmu_do_step(INST, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD();
    return st(fmu_unsupported(INST, "fmi2CancelStep (steps are synchronous)"));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    GUARD();
    if (s != fmi2DoStepStatus || !value) return st(fmu_unsupported(INST, "fmi2GetStatus"));
    *value = INST->d.phase == PH_STEP_FAILED ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    GUARD();
    if (s != fmi2LastSuccessfulTime || !value)
        return st(fmu_unsupported(INST, "fmi2GetRealStatus"));
    *value = INST->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    GUARD();
    return st(fmu_unsupported(INST, "fmi2GetIntegerStatus"));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    GUARD();
    if (s != fmi2Terminated || !value) return st(fmu_unsupported(INST, "fmi2GetBooleanStatus"));
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    GUARD();
    return st(fmu_unsupported(INST, "fmi2GetStringStatus"));
}
