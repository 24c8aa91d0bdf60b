/* fmi_api.c - FMI 2 and FMI 3 co-simulation calls through dlopen/dlsym. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "fmi_api.h"

struct FmiApi {
    int version;
    void *so;
    void *inst;
    long logs;
    char last[512];
    fmi2CallbackFunctions cb2;
    /* FMI 2 */
    fmi2InstantiateTYPE *instantiate2;
    fmi2FreeInstanceTYPE *free2;
    fmi2SetupExperimentTYPE *setup2;
    fmi2EnterInitializationModeTYPE *enter2;
    fmi2ExitInitializationModeTYPE *exit2;
    fmi2DoStepTYPE *step2;
    fmi2TerminateTYPE *terminate2;
    fmi2ResetTYPE *reset2;
    fmi2GetRealTYPE *get_real2;
    fmi2GetIntegerTYPE *get_int2;
    fmi2GetBooleanTYPE *get_bool2;
    fmi2GetStringTYPE *get_string2;
    fmi2SetRealTYPE *set_real2;
    fmi2SetIntegerTYPE *set_int2;
    fmi2SetBooleanTYPE *set_bool2;
    fmi2SetStringTYPE *set_string2;
    fmi2GetFMUstateTYPE *get_state2;
    fmi2SetFMUstateTYPE *set_state2;
    fmi2FreeFMUstateTYPE *free_state2;
    /* FMI 3 */
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free3;
    fmi3EnterInitializationModeTYPE *enter3;
    fmi3ExitInitializationModeTYPE *exit3;
    fmi3DoStepTYPE *step3;
    fmi3TerminateTYPE *terminate3;
    fmi3ResetTYPE *reset3;
    fmi3GetFloat64TYPE *get_real3;
    fmi3GetInt32TYPE *get_int3;
    fmi3GetInt64TYPE *get_enum3;
    fmi3GetBooleanTYPE *get_bool3;
    fmi3GetStringTYPE *get_string3;
    fmi3SetFloat64TYPE *set_real3;
    fmi3SetInt32TYPE *set_int3;
    fmi3SetInt64TYPE *set_enum3;
    fmi3SetBooleanTYPE *set_bool3;
    fmi3SetStringTYPE *set_string3;
    fmi3GetFMUStateTYPE *get_state3;
    fmi3SetFMUStateTYPE *set_state3;
    fmi3FreeFMUStateTYPE *free_state3;
};

static void keep(FmiApi *a, const char *msg) {
    a->logs++;
    snprintf(a->last, sizeof a->last, "%s", msg ? msg : "(null)");
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    (void)name, (void)status, (void)category;
    keep(env, message);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    (void)status, (void)category;
    keep(env, message);
}

#define LOAD(field, name)                                                                          \
    do {                                                                                           \
        *(void **)(&a->field) = dlsym(a->so, name);                                                \
        if (!a->field) {                                                                           \
            snprintf(why, n, "%s: the binary does not export %s", path, name);                     \
            fmi_close(a);                                                                          \
            return NULL;                                                                           \
        }                                                                                          \
    } while (0)

FmiApi *fmi_open(const char *dir, const char *id, const char *token, int version, char *why,
                 size_t n) {
    char path[4096], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", dir,
             version == 2 ? "linux64" : "x86_64-linux", id);
    FmiApi *a = calloc(1, sizeof *a);
    if (!a) return NULL;
    a->version = version;
    a->so = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!a->so) {
        snprintf(why, n, "dlopen %s: %s", path, dlerror());
        free(a);
        return NULL;
    }
    if (version == 2) {
        LOAD(instantiate2, "fmi2Instantiate");
        LOAD(free2, "fmi2FreeInstance");
        LOAD(setup2, "fmi2SetupExperiment");
        LOAD(enter2, "fmi2EnterInitializationMode");
        LOAD(exit2, "fmi2ExitInitializationMode");
        LOAD(step2, "fmi2DoStep");
        LOAD(terminate2, "fmi2Terminate");
        LOAD(reset2, "fmi2Reset");
        LOAD(get_real2, "fmi2GetReal");
        LOAD(get_int2, "fmi2GetInteger");
        LOAD(get_bool2, "fmi2GetBoolean");
        LOAD(get_string2, "fmi2GetString");
        LOAD(set_real2, "fmi2SetReal");
        LOAD(set_int2, "fmi2SetInteger");
        LOAD(set_bool2, "fmi2SetBoolean");
        LOAD(set_string2, "fmi2SetString");
        LOAD(get_state2, "fmi2GetFMUstate");
        LOAD(set_state2, "fmi2SetFMUstate");
        LOAD(free_state2, "fmi2FreeFMUstate");
        snprintf(resources, sizeof resources, "file://%s/resources", dir);
        a->cb2.logger = logger2;
        a->cb2.allocateMemory = calloc;
        a->cb2.freeMemory = free;
        a->cb2.componentEnvironment = a;
        a->inst = a->instantiate2("fuzz", fmi2CoSimulation, token, resources, &a->cb2, fmi2False,
                                  fmi2False);
    } else {
        LOAD(instantiate3, "fmi3InstantiateCoSimulation");
        LOAD(free3, "fmi3FreeInstance");
        LOAD(enter3, "fmi3EnterInitializationMode");
        LOAD(exit3, "fmi3ExitInitializationMode");
        LOAD(step3, "fmi3DoStep");
        LOAD(terminate3, "fmi3Terminate");
        LOAD(reset3, "fmi3Reset");
        LOAD(get_real3, "fmi3GetFloat64");
        LOAD(get_int3, "fmi3GetInt32");
        LOAD(get_enum3, "fmi3GetInt64");
        LOAD(get_bool3, "fmi3GetBoolean");
        LOAD(get_string3, "fmi3GetString");
        LOAD(set_real3, "fmi3SetFloat64");
        LOAD(set_int3, "fmi3SetInt32");
        LOAD(set_enum3, "fmi3SetInt64");
        LOAD(set_bool3, "fmi3SetBoolean");
        LOAD(set_string3, "fmi3SetString");
        LOAD(get_state3, "fmi3GetFMUState");
        LOAD(set_state3, "fmi3SetFMUState");
        LOAD(free_state3, "fmi3FreeFMUState");
        snprintf(resources, sizeof resources, "%s/resources/", dir);
        a->inst = a->instantiate3("fuzz", token, resources, fmi3False, fmi3False, fmi3False,
                                  fmi3False, NULL, 0, a, logger3, NULL);
    }
    if (!a->inst) {
        snprintf(why, n, "%s: instantiate returned NULL: %s", path, a->last);
        fmi_close(a);
        return NULL;
    }
    return a;
}

void fmi_close(FmiApi *a) {
    if (!a) return;
    if (a->inst) {
        if (a->version == 2) a->free2(a->inst);
        else a->free3(a->inst);
    }
    /* No dlclose: sanitizer reports name the functions of a still-loaded binary. */
    free(a);
}

long fmi_log_count(const FmiApi *a) { return a->logs; }
const char *fmi_last_log(const FmiApi *a) { return a->last; }

int fmi_set_real(FmiApi *a, uint32_t vr, double x) {
    return a->version == 2 ? (int)a->set_real2(a->inst, &vr, 1, &x)
                           : (int)a->set_real3(a->inst, &vr, 1, &x, 1);
}

int fmi_set_int(FmiApi *a, char type, uint32_t vr, int64_t x) {
    if (a->version == 2) {
        fmi2Integer k = (fmi2Integer)x;
        return (int)a->set_int2(a->inst, &vr, 1, &k);
    }
    if (type == 'E') return (int)a->set_enum3(a->inst, &vr, 1, &x, 1);
    fmi3Int32 k = (fmi3Int32)x;
    return (int)a->set_int3(a->inst, &vr, 1, &k, 1);
}

int fmi_set_bool(FmiApi *a, uint32_t vr, int x) {
    if (a->version == 2) {
        fmi2Boolean b = x ? fmi2True : fmi2False;
        return (int)a->set_bool2(a->inst, &vr, 1, &b);
    }
    fmi3Boolean b = x != 0;
    return (int)a->set_bool3(a->inst, &vr, 1, &b, 1);
}

int fmi_set_string(FmiApi *a, uint32_t vr, const char *s) {
    return a->version == 2 ? (int)a->set_string2(a->inst, &vr, 1, &s)
                           : (int)a->set_string3(a->inst, &vr, 1, &s, 1);
}

int fmi_get_reals(FmiApi *a, const uint32_t *vr, size_t n, double *out) {
    return a->version == 2 ? (int)a->get_real2(a->inst, vr, n, out)
                           : (int)a->get_real3(a->inst, vr, n, out, n);
}

int fmi_get_ints(FmiApi *a, const uint32_t *vr, size_t n, int32_t *out) {
    if (a->version == 3) return (int)a->get_int3(a->inst, vr, n, out, n);
    fmi2Integer k[64];
    if (n > 64) return 3;
    int s = (int)a->get_int2(a->inst, vr, n, k);
    for (size_t i = 0; i < n; i++) out[i] = (int32_t)k[i];
    return s;
}

int fmi_get_other(FmiApi *a, char type, uint32_t vr) {
    if (a->version == 2) {
        fmi2Integer k;
        fmi2Boolean b;
        fmi2String s;
        if (type == 'B') return (int)a->get_bool2(a->inst, &vr, 1, &b);
        if (type == 'S') return (int)a->get_string2(a->inst, &vr, 1, &s);
        return (int)a->get_int2(a->inst, &vr, 1, &k);
    }
    fmi3Int32 k;
    fmi3Int64 e;
    fmi3Boolean b;
    fmi3String s;
    if (type == 'B') return (int)a->get_bool3(a->inst, &vr, 1, &b, 1);
    if (type == 'S') return (int)a->get_string3(a->inst, &vr, 1, &s, 1);
    if (type == 'E') return (int)a->get_enum3(a->inst, &vr, 1, &e, 1);
    return (int)a->get_int3(a->inst, &vr, 1, &k, 1);
}

int fmi_enter_init(FmiApi *a, double start) {
    if (a->version == 3) return (int)a->enter3(a->inst, fmi3False, 0.0, start, fmi3False, 0.0);
    int s = (int)a->setup2(a->inst, fmi2False, 0.0, start, fmi2False, 0.0);
    return s > 1 ? s : (int)a->enter2(a->inst);
}

int fmi_exit_init(FmiApi *a) {
    return a->version == 2 ? (int)a->exit2(a->inst) : (int)a->exit3(a->inst);
}

int fmi_do_step(FmiApi *a, double t, double h) {
    if (a->version == 2) return (int)a->step2(a->inst, t, h, fmi2False);
    fmi3Boolean event = 0, terminate = 0, early = 0;
    fmi3Float64 last = 0.0;
    return (int)a->step3(a->inst, t, h, fmi3False, &event, &terminate, &early, &last);
}

int fmi_terminate(FmiApi *a) {
    return a->version == 2 ? (int)a->terminate2(a->inst) : (int)a->terminate3(a->inst);
}

int fmi_reset(FmiApi *a) {
    return a->version == 2 ? (int)a->reset2(a->inst) : (int)a->reset3(a->inst);
}

int fmi_get_state(FmiApi *a, void **state) {
    return a->version == 2 ? (int)a->get_state2(a->inst, state)
                           : (int)a->get_state3(a->inst, state);
}

int fmi_set_state(FmiApi *a, void *state) {
    return a->version == 2 ? (int)a->set_state2(a->inst, state)
                           : (int)a->set_state3(a->inst, state);
}

int fmi_free_state(FmiApi *a, void **state) {
    return a->version == 2 ? (int)a->free_state2(a->inst, state)
                           : (int)a->free_state3(a->inst, state);
}
