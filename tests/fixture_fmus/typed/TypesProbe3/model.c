/* TypesProbe3: a hand-written FMI 3.0 co-simulation FMU for the master's type
 * tests (fmugen makes only Float64/Int32 variables). Each integer type's input
 * comes back unchanged on its output; Float32_out = 2 Float32_in; text_out
 * echoes text_in, blob_out echoes blob_in (Binary, at most BLOB_MAX bytes);
 * label = "step <k>" and blob = {k mod 256, 0xAB, 0x00} after
 * k steps; y[i] = (i + 1) k, an array sized by the structural parameter n
 * (settable in Configuration Mode); once t >= stop_at the step returns OK with
 * terminateSimulation. A step that ends at discard_at is done and returns
 * Discard with terminateSimulation (lastSuccessfulTime t + h); one that would
 * pass it stops there: Discard, terminateSimulation, lastSuccessfulTime =
 * discard_at, outputs of t. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

#define N_MAX    16
#define TEXT_MAX 256
#define BLOB_MAX 64

enum {
    VR_TIME = 0,
    VR_INT_IN = 1,
    VR_INT_OUT = 11,
    VR_F32_IN = 21,
    VR_F32_OUT = 22,
    VR_COUNTER = 23,
    VR_LABEL = 24,
    VR_BLOB = 25,
    VR_STOP_AT = 26,
    VR_N = 27,
    VR_Y = 28,
    VR_TEXT_IN = 30,
    VR_TEXT_OUT = 31,
    VR_BLOB_IN = 32,
    VR_BLOB_OUT = 33,
    VR_DISCARD_AT = 34
};
enum { MODE_INSTANTIATED, MODE_CONFIG, MODE_INIT, MODE_STEP, MODE_TERMINATED };

typedef struct {
    int mode;
    double time, stop_at, discard_at;
    long long k;
    int8_t i8[2];
    uint8_t u8[2];
    int16_t i16[2];
    uint16_t u16[2];
    int32_t i32[2];
    uint32_t u32[2];
    int64_t i64[2];
    uint64_t u64[2]; /* [0] input, [1] output */
    float f32_in, f32_out;
    uint64_t n;
    char text_in[TEXT_MAX], text_out[TEXT_MAX], label[TEXT_MAX];
    uint8_t blob[3], blob_in[BLOB_MAX], blob_out[BLOB_MAX];
    size_t blob_in_size, blob_out_size;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Probe;

static fmi3Status fail(Probe *p, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (p->log) p->log(p->env, fmi3Error, "error", msg);
    return fmi3Error;
}

static void outputs(Probe *p) {
    p->i8[1] = p->i8[0];
    p->u8[1] = p->u8[0];
    p->i16[1] = p->i16[0];
    p->u16[1] = p->u16[0];
    p->i32[1] = p->i32[0];
    p->u32[1] = p->u32[0];
    p->i64[1] = p->i64[0];
    p->u64[1] = p->u64[0];
    p->f32_out = 2.0f * p->f32_in;
    memcpy(p->text_out, p->text_in, TEXT_MAX);
    memcpy(p->blob_out, p->blob_in, BLOB_MAX), p->blob_out_size = p->blob_in_size;
    snprintf(p->label, TEXT_MAX, "step %lld", p->k);
    p->blob[0] = (uint8_t)(p->k & 0xff), p->blob[1] = 0xAB, p->blob[2] = 0x00;
}

const char *fmi3GetVersion(void) { return "3.0"; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) {
    (void)i, (void)on, (void)n, (void)c;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
                                         fmi3Boolean vis, fmi3Boolean logging,
                                         fmi3Boolean event_mode, fmi3Boolean early,
                                         const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback upd) {
    (void)name, (void)res, (void)vis, (void)logging, (void)early, (void)req, (void)nreq, (void)upd;
    if (event_mode || !token || strcmp(token, "{6a4c1e52-typesprobe3-0001}") != 0) return NULL;
    Probe *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->env = env, p->log = log, p->stop_at = 1e300, p->discard_at = 1e300, p->n = 3;
    strcpy(p->text_in, "none");
    outputs(p);
    return p;
}

void fmi3FreeInstance(fmi3Instance i) { free(i); }

fmi3Status fmi3EnterConfigurationMode(fmi3Instance i) {
    Probe *p = i;
    if (p->mode != MODE_INSTANTIATED)
        return fail(p, "fmi3EnterConfigurationMode: not in Instantiated mode");
    p->mode = MODE_CONFIG;
    return fmi3OK;
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance i) {
    Probe *p = i;
    if (p->mode != MODE_CONFIG)
        return fail(p, "fmi3ExitConfigurationMode: not in Configuration Mode");
    p->mode = MODE_INSTANTIATED;
    return fmi3OK;
}
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean tol_def, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stop_def, fmi3Float64 stop) {
    (void)tol_def, (void)tol, (void)stop_def, (void)stop;
    Probe *p = i;
    if (p->mode != MODE_INSTANTIATED) return fail(p, "fmi3EnterInitializationMode: wrong state");
    p->mode = MODE_INIT, p->time = start, p->k = 0;
    outputs(p);
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) {
    Probe *p = i;
    if (p->mode != MODE_INIT)
        return fail(p, "fmi3ExitInitializationMode: not in Initialization Mode");
    outputs(p);
    p->mode = MODE_STEP;
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance i) {
    ((Probe *)i)->mode = MODE_TERMINATED;
    return fmi3OK;
}
fmi3Status fmi3Reset(fmi3Instance i) {
    Probe *p = i;
    fmi3InstanceEnvironment env = p->env;
    fmi3LogMessageCallback log = p->log;
    memset(p, 0, sizeof *p);
    p->env = env, p->log = log, p->stop_at = 1e300, p->discard_at = 1e300, p->n = 3;
    strcpy(p->text_in, "none");
    outputs(p);
    return fmi3OK;
}
fmi3Status fmi3EnterStepMode(fmi3Instance i) {
    (void)i;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) {
    (void)no_set;
    Probe *p = i;
    if (p->mode != MODE_STEP) return fail(p, "fmi3DoStep: not in Step Mode");
    if (h <= 0) return fail(p, "fmi3DoStep: step size %g must be > 0", h);
    *event = fmi3False, *early = fmi3False;
    if (t + h > p->discard_at + 1e-9) { /* stops inside the step */
        p->time = *last = p->discard_at, *terminate = fmi3True;
        if (p->log)
            p->log(p->env, fmi3Discard, "info", "discard_at reached inside the step: terminating");
        return fmi3Discard;
    }
    p->time = t + h, p->k++;
    outputs(p);
    *event = fmi3False, *early = fmi3False, *last = p->time;
    if (p->time >= p->discard_at - 1e-9) {
        *terminate = fmi3True;
        if (p->log)
            p->log(p->env, fmi3Discard, "info",
                   "discard_at reached at the step's end: terminating");
        return fmi3Discard;
    }
    *terminate = p->time >= p->stop_at - 1e-9;
    if (*terminate && p->log)
        p->log(p->env, fmi3OK, "info", "stop_at reached: asking to terminate");
    return fmi3OK;
}

/* value access ------------------------------------------------------------- */
#define CHECK_N(what)                                                                              \
    if (nv < nvr) return fail(p, "%s: nValues %zu < nValueReferences %zu", what, nv, nvr)

#define INT_ACCESS(T, FIELD, OFFSET)                                                               \
    fmi3Status fmi3Get##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3##T v[],  \
                          size_t nv) {                                                             \
        Probe *p = i;                                                                              \
        CHECK_N("fmi3Get" #T);                                                                     \
        for (size_t j = 0; j < nvr; j++) {                                                         \
            if (vr[j] == VR_INT_IN + OFFSET) v[j] = p->FIELD[0];                                   \
            else if (vr[j] == VR_INT_OUT + OFFSET) v[j] = p->FIELD[1];                             \
            else if (OFFSET == 7 && vr[j] == VR_N) v[j] = (fmi3##T)p->n;                           \
            else                                                                                   \
                return fail(p, "fmi3Get" #T ": no " #T " variable with value reference %u",        \
                            vr[j]);                                                                \
        }                                                                                          \
        return fmi3OK;                                                                             \
    }                                                                                              \
    fmi3Status fmi3Set##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,               \
                          const fmi3##T v[], size_t nv) {                                          \
        Probe *p = i;                                                                              \
        CHECK_N("fmi3Set" #T);                                                                     \
        for (size_t j = 0; j < nvr; j++) {                                                         \
            if (vr[j] == VR_INT_IN + OFFSET) p->FIELD[0] = v[j];                                   \
            else if (OFFSET == 7 && vr[j] == VR_N) {                                               \
                if (p->mode != MODE_CONFIG)                                                        \
                    return fail(p, "n can be set only in Configuration Mode");                     \
                if (v[j] < 1 || v[j] > N_MAX)                                                      \
                    return fail(p, "n = %llu outside [1, %d]", (unsigned long long)v[j], N_MAX);   \
                p->n = (uint64_t)v[j];                                                             \
            } else                                                                                 \
                return fail(p,                                                                     \
                            "fmi3Set" #T ": no settable " #T " variable with value reference %u",  \
                            vr[j]);                                                                \
        }                                                                                          \
        if (p->mode == MODE_STEP || p->mode == MODE_INIT) outputs(p);                              \
        return fmi3OK;                                                                             \
    }

INT_ACCESS(Int8, i8, 0)
INT_ACCESS(UInt8, u8, 1)
INT_ACCESS(Int16, i16, 2)
INT_ACCESS(UInt16, u16, 3)
INT_ACCESS(Int32, i32, 4)
INT_ACCESS(UInt32, u32, 5)
INT_ACCESS(Int64, i64, 6)
INT_ACCESS(UInt64, u64, 7) /* and the structural parameter n */

fmi3Status fmi3GetFloat32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float32 v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3GetFloat32");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_F32_IN) v[j] = p->f32_in;
        else if (vr[j] == VR_F32_OUT) v[j] = p->f32_out;
        else return fail(p, "fmi3GetFloat32: no Float32 variable with value reference %u", vr[j]);
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float32 v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3SetFloat32");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_F32_IN) p->f32_in = v[j];
        else
            return fail(p, "fmi3SetFloat32: no settable Float32 variable with value reference %u",
                        vr[j]);
    }
    if (p->mode == MODE_STEP || p->mode == MODE_INIT) outputs(p);
    return fmi3OK;
}

/* Float64 values in value-reference order, arrays expanded (y has n elements) */
static size_t float64_size(Probe *p, fmi3ValueReference vr) {
    return vr == VR_Y ? (size_t)p->n : 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 v[], size_t nv) {
    Probe *p = i;
    size_t need = 0, at = 0;
    for (size_t j = 0; j < nvr; j++) need += float64_size(p, vr[j]);
    if (nv != need) return fail(p, "fmi3GetFloat64: expected nValues = %zu but was %zu", need, nv);
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_TIME) v[at++] = p->time;
        else if (vr[j] == VR_COUNTER) v[at++] = (double)p->k;
        else if (vr[j] == VR_STOP_AT) v[at++] = p->stop_at;
        else if (vr[j] == VR_DISCARD_AT) v[at++] = p->discard_at;
        else if (vr[j] == VR_Y)
            for (uint64_t e = 0; e < p->n; e++) v[at++] = (double)(e + 1) * (double)p->k;
        else return fail(p, "fmi3GetFloat64: no Float64 variable with value reference %u", vr[j]);
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3SetFloat64");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_STOP_AT && p->mode != MODE_STEP) p->stop_at = v[j];
        else if (vr[j] == VR_DISCARD_AT && p->mode != MODE_STEP) p->discard_at = v[j];
        else
            return fail(p, "fmi3SetFloat64: no settable Float64 variable with value reference %u",
                        vr[j]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean v[], size_t nv) {
    (void)vr, (void)v, (void)nv;
    return nvr ? fail(i, "fmi3GetBoolean: no Boolean variables") : fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean v[], size_t nv) {
    (void)vr, (void)v, (void)nv;
    return nvr ? fail(i, "fmi3SetBoolean: no Boolean variables") : fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3String v[],
                         size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3GetString");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_LABEL) v[j] = p->label;
        else if (vr[j] == VR_TEXT_IN) v[j] = p->text_in;
        else if (vr[j] == VR_TEXT_OUT) v[j] = p->text_out;
        else return fail(p, "fmi3GetString: no String variable with value reference %u", vr[j]);
    }
    return fmi3OK;
}
fmi3Status fmi3SetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3SetString");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] != VR_TEXT_IN)
            return fail(p, "fmi3SetString: no settable String variable with value reference %u",
                        vr[j]);
        if (!v[j]) return fail(p, "fmi3SetString: NULL string");
        if (strlen(v[j]) >= TEXT_MAX)
            return fail(p, "fmi3SetString: text_in longer than %d bytes", TEXT_MAX - 1);
        strcpy(p->text_in, v[j]);
    }
    if (p->mode == MODE_STEP || p->mode == MODE_INIT) outputs(p);
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3GetBinary");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] == VR_BLOB) v[j] = p->blob, sizes[j] = sizeof p->blob;
        else if (vr[j] == VR_BLOB_IN) v[j] = p->blob_in, sizes[j] = p->blob_in_size;
        else if (vr[j] == VR_BLOB_OUT) v[j] = p->blob_out, sizes[j] = p->blob_out_size;
        else return fail(p, "fmi3GetBinary: no Binary variable with value reference %u", vr[j]);
    }
    return fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary v[], size_t nv) {
    Probe *p = i;
    CHECK_N("fmi3SetBinary");
    for (size_t j = 0; j < nvr; j++) {
        if (vr[j] != VR_BLOB_IN)
            return fail(p, "fmi3SetBinary: no settable Binary variable with value reference %u",
                        vr[j]);
        if (sizes[j] > BLOB_MAX)
            return fail(p, "fmi3SetBinary: blob_in longer than %d bytes", BLOB_MAX);
        if (sizes[j] && !v[j]) return fail(p, "fmi3SetBinary: NULL value of %zu bytes", sizes[j]);
        if (sizes[j]) memcpy(p->blob_in, v[j], sizes[j]);
        p->blob_in_size = sizes[j];
    }
    if (p->mode == MODE_STEP || p->mode == MODE_INIT) outputs(p);
    return fmi3OK;
}

/* Everything else this FMU does not support: the call fails with a message. */
#define UNSUPPORTED(name)                                                                          \
    fmi3Status name(fmi3Instance i) { return fail(i, #name " is not supported by TypesProbe3"); }
UNSUPPORTED(fmi3EnterEventMode)
UNSUPPORTED(fmi3GetFMUState)
UNSUPPORTED(fmi3SetFMUState)
UNSUPPORTED(fmi3FreeFMUState)
UNSUPPORTED(fmi3GetDirectionalDerivative)
UNSUPPORTED(fmi3GetAdjointDerivative)
UNSUPPORTED(fmi3GetOutputDerivatives)
UNSUPPORTED(fmi3UpdateDiscreteStates)
UNSUPPORTED(fmi3GetClock)
UNSUPPORTED(fmi3SetClock)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies)
UNSUPPORTED(fmi3GetVariableDependencies)
UNSUPPORTED(fmi3ActivateModelPartition)
UNSUPPORTED(fmi3CompletedIntegratorStep)
UNSUPPORTED(fmi3DeserializeFMUState)
UNSUPPORTED(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3GetContinuousStateDerivatives)
UNSUPPORTED(fmi3GetContinuousStates)
UNSUPPORTED(fmi3GetEventIndicators)
UNSUPPORTED(fmi3GetIntervalDecimal)
UNSUPPORTED(fmi3GetIntervalFraction)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates)
UNSUPPORTED(fmi3GetNumberOfContinuousStates)
UNSUPPORTED(fmi3GetNumberOfEventIndicators)
UNSUPPORTED(fmi3GetShiftDecimal)
UNSUPPORTED(fmi3GetShiftFraction)
UNSUPPORTED(fmi3SerializeFMUState)
UNSUPPORTED(fmi3SerializedFMUStateSize)
UNSUPPORTED(fmi3SetContinuousStates)
UNSUPPORTED(fmi3SetIntervalDecimal)
UNSUPPORTED(fmi3SetIntervalFraction)
UNSUPPORTED(fmi3SetShiftDecimal)
UNSUPPORTED(fmi3SetShiftFraction)
UNSUPPORTED(fmi3SetTime)

/* co-simulation only */
fmi3Instance fmi3InstantiateModelExchange(void) { return NULL; }
fmi3Instance fmi3InstantiateScheduledExecution(void) { return NULL; }
