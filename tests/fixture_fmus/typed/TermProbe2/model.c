/* TermProbe2: a hand-written FMI 2.0 co-simulation FMU for the master's
 * termination and conversion tests. counter = number of steps k; n_out = n_in
 * (Integer); label = "k=<k>" (String); text_out = text_in (String, start ""). A step that would pass stop_at returns
 * fmi2Discard and from then on fmi2GetBooleanStatus(fmi2Terminated) is true.
 * finish_step = 0: the step stops at stop_at (fmi2LastSuccessfulTime =
 * stop_at, short of t + h), so the simulation ends at the last point before
 * stop_at; finish_step = 1: the step is completed first (last successful time
 * t + h, outputs of t + h), as an FMU does that ends after its step. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

enum {
    VR_STOP_AT = 1,
    VR_COUNTER = 2,
    VR_N_IN = 3,
    VR_N_OUT = 4,
    VR_LABEL = 5,
    VR_FINISH = 6,
    VR_TEXT_IN = 7,
    VR_TEXT_OUT = 8
};

typedef struct {
    fmi2CallbackFunctions cb;
    fmi2String name;
    double time, stop_at;
    int k, n_in, terminated, stepping, finish_step;
    char label[64], text_in[64];
} Probe;

static fmi2Status fail(Probe *p, const char *msg) {
    if (p->cb.logger) p->cb.logger(p->cb.componentEnvironment, p->name, fmi2Error, "error", msg);
    return fmi2Error;
}

static void outputs(Probe *p) { snprintf(p->label, sizeof p->label, "k=%d", p->k); }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return "2.0"; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c, (void)on, (void)n, (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis,
                              fmi2Boolean logging) {
    (void)res, (void)vis, (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, "{0d3f9b7a-termprobe2-0001}") != 0)
        return NULL;
    Probe *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->cb = *cb, p->name = name, p->stop_at = 1e300;
    outputs(p);
    return p;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_def, fmi2Real stop) {
    (void)tol_def, (void)tol, (void)stop_def, (void)stop;
    ((Probe *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ((Probe *)c)->stepping = 1;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) {
    (void)c;
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c) {
    Probe *p = c;
    p->text_in[0] = 0, p->k = 0, p->n_in = 0, p->terminated = 0, p->stepping = 0,
    p->finish_step = 0, p->stop_at = 1e300;
    outputs(p);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set) {
    (void)no_set;
    Probe *p = c;
    if (!p->stepping) return fail(p, "fmi2DoStep before initialization");
    if (p->terminated) return fail(p, "fmi2DoStep after the FMU terminated");
    if (t + h > p->stop_at + 1e-9) {
        p->terminated = 1;
        if (p->finish_step) p->time = t + h, p->k++, outputs(p);
        else p->time = p->stop_at;
        if (p->cb.logger)
            p->cb.logger(p->cb.componentEnvironment, p->name, fmi2Discard, "info",
                         "stop_at would be passed: terminating");
        return fmi2Discard;
    }
    p->time = t + h, p->k++;
    outputs(p);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    Probe *p = c;
    if (s != fmi2Terminated) return fail(p, "fmi2GetBooleanStatus: only fmi2Terminated is known");
    *v = p->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Probe *p = c;
    if (s != fmi2LastSuccessfulTime)
        return fail(p, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is known");
    *v = p->time;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] == VR_STOP_AT) v[j] = p->stop_at;
        else if (vr[j] == VR_COUNTER) v[j] = p->k;
        else return fail(p, "fmi2GetReal: unknown value reference");
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] != VR_STOP_AT || p->stepping) return fail(p, "fmi2SetReal: not settable now");
        p->stop_at = v[j];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] == VR_N_IN || vr[j] == VR_N_OUT) v[j] = p->n_in;
        else if (vr[j] == VR_FINISH) v[j] = p->finish_step;
        else return fail(p, "fmi2GetInteger: unknown value reference");
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] == VR_FINISH && !p->stepping) p->finish_step = v[j] != 0;
        else if (vr[j] == VR_N_IN) p->n_in = v[j];
        else return fail(p, "fmi2SetInteger: unknown value reference or not settable now");
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    (void)vr, (void)v;
    return n ? fail(c, "fmi2GetBoolean: no Boolean variables") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)vr, (void)v;
    return n ? fail(c, "fmi2SetBoolean: no Boolean variables") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] == VR_LABEL) v[j] = p->label;
        else if (vr[j] == VR_TEXT_IN || vr[j] == VR_TEXT_OUT) v[j] = p->text_in;
        else return fail(p, "fmi2GetString: unknown value reference");
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    Probe *p = c;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] != VR_TEXT_IN) return fail(p, "fmi2SetString: unknown value reference");
        if (!v[j] || strlen(v[j]) >= sizeof p->text_in)
            return fail(p, "fmi2SetString: NULL or longer than 63 bytes");
        strcpy(p->text_in, v[j]);
    }
    return fmi2OK;
}

#define UNSUPPORTED(name)                                                                          \
    fmi2Status name(fmi2Component c) { return fail(c, #name " is not supported by TermProbe2"); }
UNSUPPORTED(fmi2GetStatus)
UNSUPPORTED(fmi2GetIntegerStatus)
UNSUPPORTED(fmi2GetStringStatus)
UNSUPPORTED(fmi2CancelStep)
UNSUPPORTED(fmi2SetRealInputDerivatives)
UNSUPPORTED(fmi2GetRealOutputDerivatives)
UNSUPPORTED(fmi2GetFMUstate)
UNSUPPORTED(fmi2SetFMUstate)
UNSUPPORTED(fmi2FreeFMUstate)
UNSUPPORTED(fmi2SerializedFMUstateSize)
UNSUPPORTED(fmi2SerializeFMUstate)
UNSUPPORTED(fmi2DeSerializeFMUstate)
UNSUPPORTED(fmi2GetDirectionalDerivative)
