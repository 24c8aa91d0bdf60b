/* fmu_core.c - lifecycle, state machine, logging and FMU state snapshots,
 * shared by the FMI 2 and FMI 3 front ends. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_core.h"
#include "fmu_internal.h"

/* The order is the bit order of FmuInstance.categories; logAll stands for all of them. */
static const char *const LOG_CATEGORIES[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logAll"};
#define N_CATEGORIES (sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0])
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)
#define CAT_LOG_ALL (1u << (N_CATEGORIES - 1))
#define CAT_EVENTS 1u

/* What instantiate's loggingOn enables: events only when asked for, warnings,
 * discards and errors always (until setDebugLogging switches them off). */
static unsigned categories_at_instantiation(bool logging_on) {
    return logging_on ? ALL_CATEGORIES : ALL_CATEGORIES & ~(CAT_EVENTS | CAT_LOG_ALL);
}

static const char *phase_name(int phase) {
    switch (phase) {
    case PH_INSTANTIATED: return "instantiated";
    case PH_INIT: return "initialization mode";
    case PH_STEP: return "step mode";
    case PH_STEP_FAILED: return "step failed (after Discard)";
    case PH_TERMINATED: return "terminated";
    case PH_ERROR: return "error (only get, reset and free are allowed)";
    case PH_EVENT: return "event mode";
    case PH_CONT: return "continuous-time mode";
    default: return "fatal";
    }
}

void fmu_log(FmuInstance *fi, FmuStatus status, const char *category, const char *fmt, ...) {
    if (!fi || !fi->sink) return;
    size_t cat = 0;
    while (cat < N_CATEGORIES && strcmp(LOG_CATEGORIES[cat], category) != 0) cat++;
    if (cat == N_CATEGORIES || !(fi->categories & (1u << cat))) return;
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fi->sink(fi, status, category, msg);
}

const char *fmu_resource_dir(const FmuInstance *fi) { return fi ? fi->resource_dir : ""; }

static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* s starts with prefix, ignoring the case of ASCII letters (URI schemes, RFC 3986 3.1). */
static bool starts_with_nocase(const char *s, const char *prefix) {
    for (; *prefix; s++, prefix++) {
        char c = *s >= 'A' && *s <= 'Z' ? (char)(*s - 'A' + 'a') : *s;
        if (c != *prefix) return false;
    }
    return true;
}

/* file:///a/b%20c/, FILE://host/a/b or file:/a/b -> /a/b c ; a plain path is kept as it is. */
static void resource_path(char *dst, size_t size, const char *src, bool is_uri) {
    dst[0] = '\0';
    if (!src) return;
    if (is_uri) {
        if (starts_with_nocase(src, "file://")) {
            src += 7;
            if (*src != '/') src = strchr(src, '/') ? strchr(src, '/') : ""; /* drop host */
        } else if (starts_with_nocase(src, "file:")) {
            src += 5;
        }
    }
    size_t j = 0;
    for (size_t i = 0; src[i] && j + 1 < size; i++) {
        if (is_uri && src[i] == '%' && hexval(src[i + 1]) >= 0 && hexval(src[i + 2]) >= 0) {
            dst[j++] = (char)(hexval(src[i + 1]) * 16 + hexval(src[i + 2]));
            i += 2;
        } else {
            dst[j++] = src[i];
        }
    }
    while (j > 1 && dst[j - 1] == '/') j--;
    dst[j] = '\0';
#if defined(_WIN32)
    /* file:///C:/dir -> /C:/dir: drop the slash before the drive letter */
    if (dst[0] == '/' && dst[1] && dst[2] == ':') memmove(dst, dst + 1, j);
#endif
}

static void set_start_values(FmuInstance *fi) {
    memset(&fi->d, 0, sizeof fi->d);
    fmu_vars_start(&fi->d.m.v);
    fi->d.phase = PH_INSTANTIATED;
    model_reset(&fi->d.m);
}

FmuInstance *fmu_create(const char *name, const char *token, const char *resources,
                        bool resources_is_uri, FmuLogSink sink, void *cb_env, FmuCallback cb_fn,
                        bool logging_on) {
    FmuInstance *fi = calloc(1, sizeof *fi);
    if (!fi) return NULL;
    snprintf(fi->name, sizeof fi->name, "%s", name ? name : "");
    fi->sink = sink;
    fi->cb_env = cb_env;
    fi->cb_fn = cb_fn;
    fi->categories = fi->categories_instantiated = categories_at_instantiation(logging_on);
    if (!name) {
        fmu_error(fi, "instantiate: instanceName is NULL");
        free(fi);
        return NULL;
    }
    if (!token || strcmp(token, FMU_INSTANTIATION_TOKEN) != 0) {
        fmu_error(fi,
                  "instantiate: token %s does not match this binary's %s: the "
                  "modelDescription.xml and the binary come from different builds",
                  token ? token : "(null)", FMU_INSTANTIATION_TOKEN);
        free(fi);
        return NULL;
    }
    resource_path(fi->resource_dir, sizeof fi->resource_dir, resources, resources_is_uri);
    set_start_values(fi);
    fmu_event(fi, "instantiated %s, resources at '%s'", FMU_MODEL_IDENTIFIER, fi->resource_dir);
    return fi;
}

void fmu_destroy(FmuInstance *fi) {
    if (!fi) return;
#ifdef MODEL_HAS_FREE
    model_free(&fi->d.m);
#endif
    free(fi);
}

FmuStatus fmu_fail(FmuInstance *fi, FmuStatus status) {
    if (status == FMU_ERROR && fi->d.phase != PH_FATAL) fi->d.phase = PH_ERROR;
    if (status == FMU_FATAL) fi->d.phase = PH_FATAL;
    return status;
}

FmuStatus fmu_require(FmuInstance *fi, const char *fn, int allowed) {
    if (fi->d.phase & allowed) return FMU_OK;
    fmu_error(fi, "%s: not allowed in %s", fn, phase_name(fi->d.phase));
    return fmu_fail(fi, FMU_ERROR);
}

FmuStatus fmu_unsupported(FmuInstance *fi, const char *fn) {
    fmu_error(fi, "%s: not supported by this FMU%s", fn,
              fi->me ? "" : " (in a co-simulation instance)");
    return fmu_fail(fi, FMU_ERROR);
}

FmuStatus fmu_set_logging(FmuInstance *fi, bool on, size_t n, const char *const categories[]) {
    if (fmu_require(fi, "setDebugLogging", PH_ANY_ALIVE) != FMU_OK) return FMU_ERROR;
    if (n > 0 && !categories) {
        fmu_error(fi, "setDebugLogging: %zu categories but the array is NULL", n);
        return fmu_fail(fi, FMU_ERROR);
    }
    unsigned mask = 0;
    for (size_t i = 0; i < n; i++) {
        size_t c = 0;
        while (c < N_CATEGORIES && categories[i] && strcmp(LOG_CATEGORIES[c], categories[i]) != 0)
            c++;
        if (c == N_CATEGORIES) {
            fmu_error(fi,
                      "setDebugLogging: unknown log category '%s'; known: logEvents, "
                      "logStatusWarning, logStatusError, logAll",
                      categories[i] ? categories[i] : "(null)");
            return fmu_fail(fi, FMU_ERROR);
        }
        mask |= (1u << c) == CAT_LOG_ALL ? ALL_CATEGORIES : 1u << c;
    }
    if (n == 0) mask = ALL_CATEGORIES;
    /* Each call changes the categories it names and keeps the others as they were. */
    fi->categories = on ? fi->categories | mask : fi->categories & ~(mask | CAT_LOG_ALL);
    return FMU_OK;
}

FmuStatus fmu_setup_experiment(FmuInstance *fi, double start, bool stop_defined, double stop) {
    if (fmu_require(fi, "setupExperiment", PH_INSTANTIATED) != FMU_OK) return FMU_ERROR;
    if (!isfinite(start) || (stop_defined && (!isfinite(stop) || stop < start))) {
        fmu_error(fi,
                  "setupExperiment: start time %g and stop time %g must be finite with "
                  "stop >= start",
                  start, stop);
        return fmu_fail(fi, FMU_ERROR);
    }
    fi->d.start_time = start;
    fi->d.time = start;
    fi->d.stop_defined = stop_defined;
    fi->d.stop_time = stop;
    return FMU_OK;
}

FmuStatus fmu_enter_init(FmuInstance *fi) {
    if (fmu_require(fi, "enterInitializationMode", PH_INSTANTIATED) != FMU_OK) return FMU_ERROR;
    fi->d.phase = PH_INIT;
    fi->d.outputs_valid = false;
    return FMU_OK;
}

/* Bring the model to its initial state from the current parameters. */
FmuStatus fmu_initialize_model(FmuInstance *fi) {
    FmuStatus s = model_check(fi, &fi->d.m);
    if (s <= FMU_WARNING) {
        FmuStatus s2 = model_initialize(fi, &fi->d.m, fi->d.time);
        if (s2 > s) s = s2;
    }
    return s;
}

FmuStatus fmu_exit_init(FmuInstance *fi) {
    if (fmu_require(fi, "exitInitializationMode", PH_INIT) != FMU_OK) return FMU_ERROR;
    FmuStatus s = fmu_initialize_model(fi);
    if (s > FMU_WARNING) return fmu_fail(fi, s >= FMU_DISCARD ? FMU_ERROR : s);
    fi->d.outputs_valid = false;
    fi->d.phase = fi->me ? PH_EVENT : PH_STEP; /* Model Exchange starts in Event Mode */
    /* Start values whose outputs overflow are refused here, not at the first read. */
    FmuStatus so = fmu_ensure_outputs(fi, "exitInitializationMode");
    if (so > FMU_WARNING) return so;
    if (so > s) s = so;
    fmu_event(fi, "initialized at t = %g", fi->d.time);
    return s;
}

FmuStatus fmu_do_step(FmuInstance *fi, double t, double h) {
    if (fmu_require(fi, "doStep", PH_STEP) != FMU_OK) return FMU_ERROR;
    double tol = 1e-9 * fmax(1.0, fabs(fi->d.time));
    if (!isfinite(h) || h <= 0.0) {
        fmu_error(fi, "doStep: communication step size %g must be > 0 and finite", h);
        return fmu_fail(fi, FMU_ERROR);
    }
    if (!isfinite(t) || fabs(t - fi->d.time) > tol) {
        fmu_error(fi, "doStep: communication point %.17g does not match the FMU's time %.17g", t,
                  fi->d.time);
        return fmu_fail(fi, FMU_ERROR);
    }
    if (fi->d.stop_defined && t + h > fi->d.stop_time + 1e-9 * fmax(1.0, fabs(fi->d.stop_time))) {
        fmu_error(fi, "doStep: step to %.17g goes past the stop time %.17g", t + h,
                  fi->d.stop_time);
        return fmu_fail(fi, FMU_ERROR);
    }
    /* The model steps from the importer's communication point, so that the time it
     * computes for the end of the step (t + h) is bit for bit the FMU's new time. */
    FmuStatus s = model_step(fi, &fi->d.m, t, h);
    fi->d.outputs_valid = false;
    if (s == FMU_DISCARD) {
        /* the model left its state at t: FMI 3 may go on from there (lastSuccessfulTime) */
        if (!fi->step_after_discard) fi->d.phase = PH_STEP_FAILED;
        return s;
    }
    if (s > FMU_DISCARD) return fmu_fail(fi, s);
    fi->d.time = t + h;
    return s;
}

FmuStatus fmu_terminate(FmuInstance *fi) {
    if (fmu_require(fi, "terminate", PH_RUNNING | PH_STEP_FAILED | PH_ERROR) != FMU_OK)
        return FMU_ERROR;
    fi->d.phase = PH_TERMINATED;
    return FMU_OK;
}

FmuStatus fmu_reset(FmuInstance *fi) {
    if (fmu_require(fi, "reset", PH_ANY_ALIVE) != FMU_OK) return FMU_ERROR;
    set_start_values(fi);
    /* as if newly instantiated: also the logging that setDebugLogging changed since */
    fi->categories = fi->categories_instantiated;
    return FMU_OK;
}

/* ---- FMU state snapshots ---------------------------------------------- */

#define SNAPSHOT_MAGIC 0x56534153u /* "VSAS" */

typedef struct {
    uint32_t magic;
    uint32_t size;
    char token[40];
} SnapshotHeader;

FmuStatus fmu_state_get(FmuInstance *fi, void **state) {
    if (fmu_require(fi, "getFMUState", PH_ANY_ALIVE) != FMU_OK) return FMU_ERROR;
    if (!state) {
        fmu_error(fi, "getFMUState: the state pointer is NULL");
        return fmu_fail(fi, FMU_ERROR);
    }
    if (!*state) *state = malloc(sizeof(FmuData));
    if (!*state) {
        fmu_error(fi, "getFMUState: out of memory");
        return fmu_fail(fi, FMU_ERROR);
    }
    memcpy(*state, &fi->d, sizeof(FmuData));
    return FMU_OK;
}

FmuStatus fmu_state_set(FmuInstance *fi, const void *state) {
    if (fmu_require(fi, "setFMUState", PH_ANY_ALIVE) != FMU_OK) return FMU_ERROR;
    if (!state) {
        fmu_error(fi, "setFMUState: the state is NULL");
        return fmu_fail(fi, FMU_ERROR);
    }
    memcpy(&fi->d, state, sizeof(FmuData));
    return FMU_OK;
}

FmuStatus fmu_state_free(FmuInstance *fi, void **state) {
    (void)fi;
    if (state) {
        free(*state);
        *state = NULL;
    }
    return FMU_OK;
}

size_t fmu_state_serialized_size(void) { return sizeof(SnapshotHeader) + sizeof(FmuData); }

FmuStatus fmu_state_serialize(FmuInstance *fi, const void *state, char *buf, size_t size) {
    if (!state || !buf || size < fmu_state_serialized_size()) {
        fmu_error(fi, "serializeFMUState: need a state and a buffer of %zu bytes",
                  fmu_state_serialized_size());
        return fmu_fail(fi, FMU_ERROR);
    }
    SnapshotHeader h = {SNAPSHOT_MAGIC, (uint32_t)sizeof(FmuData), {0}};
    snprintf(h.token, sizeof h.token, "%s", FMU_INSTANTIATION_TOKEN);
    memcpy(buf, &h, sizeof h);
    memcpy(buf + sizeof h, state, sizeof(FmuData));
    return FMU_OK;
}

FmuStatus fmu_state_deserialize(FmuInstance *fi, const char *buf, size_t size, void **state) {
    SnapshotHeader h;
    if (!buf || !state || size != fmu_state_serialized_size()) {
        fmu_error(fi, "deSerializeFMUState: expected %zu bytes, got %zu",
                  fmu_state_serialized_size(), size);
        return fmu_fail(fi, FMU_ERROR);
    }
    memcpy(&h, buf, sizeof h);
    if (h.magic != SNAPSHOT_MAGIC || h.size != sizeof(FmuData) ||
        strncmp(h.token, FMU_INSTANTIATION_TOKEN, sizeof h.token) != 0) {
        fmu_error(fi, "deSerializeFMUState: the bytes are not a state of this FMU build");
        return fmu_fail(fi, FMU_ERROR);
    }
    if (!*state) *state = malloc(sizeof(FmuData));
    if (!*state) {
        fmu_error(fi, "deSerializeFMUState: out of memory");
        return fmu_fail(fi, FMU_ERROR);
    }
    memcpy(*state, buf + sizeof h, sizeof(FmuData));
    return FMU_OK;
}
