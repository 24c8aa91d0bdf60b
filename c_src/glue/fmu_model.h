/* fmu_model.h - the contract between the shared FMI glue and one model.
 *
 * The glue (fmu_core.c, fmi2_glue.c, fmi3_glue.c) is written once and compiled
 * together with each model into that model's FMU. A model folder provides:
 *   model.toml   the one definition of its variables (see c_src/README.md)
 *   model.h      typedef struct { ... } ModelState;  plain data, no pointers
 *                (it is copied byte for byte by get/set/serialize FMU state)
 *   model.c      the five hooks below, over a numerical core that has no FMI in it
 *
 * The build generates fmu_vars.h (struct FmuVars with one field per variable,
 * named as the variable, value references as an enum, enumeration items as
 * constants) and fmu_vars.c (the variable table the glue uses for get/set).
 */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum {
    FMU_OK = 0,
    FMU_WARNING = 1,
    FMU_DISCARD = 2,
    FMU_ERROR = 3,
    FMU_FATAL = 4
} FmuStatus;

#include "fmu_vars.h"
#include "model.h"

/* Everything a model owns. Plain data: snapshots copy it whole. */
typedef struct {
    FmuVars v;    /* all variables, by name: m->v.theta_ref */
    ModelState s; /* the model's internal state */
} FmuModel;

typedef struct FmuInstance FmuInstance;

/* Log through the importer's callback. category: "logStatusError",
 * "logStatusDiscard", "logStatusWarning" or "logEvents". Errors, discards and
 * warnings are passed on from instantiation, events only when loggingOn was
 * true; setDebugLogging switches each category on or off from then on. */
void fmu_log(FmuInstance *fi, FmuStatus status, const char *category, const char *fmt, ...)
#if defined(__MINGW32__)
    /* mingw-w64 builds use its C99 printf (__USE_MINGW_ANSI_STDIO), not msvcrt's */
    __attribute__((format(gnu_printf, 4, 5)))
#elif defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

#define fmu_error(fi, ...)   fmu_log((fi), FMU_ERROR, "logStatusError", __VA_ARGS__)
#define fmu_discard(fi, ...) fmu_log((fi), FMU_DISCARD, "logStatusDiscard", __VA_ARGS__)
#define fmu_warning(fi, ...) fmu_log((fi), FMU_WARNING, "logStatusWarning", __VA_ARGS__)
#define fmu_event(fi, ...)   fmu_log((fi), FMU_OK, "logEvents", __VA_ARGS__)

/* FMU_OK if x > 0, else an error naming the parameter (for model_check). */
static inline FmuStatus fmu_check_positive(FmuInstance *fi, const char *name, double x) {
    if (x > 0.0) return FMU_OK;
    fmu_error(fi, "parameter '%s' = %g: must be > 0", name, x);
    return FMU_ERROR;
}

/* For a model that samples every Ts: the number of samples in a communication step
 * h, or 0 when h is not a whole multiple of Ts (to within 1e-6 Ts, the rounding of h)
 * or asks for more than 1e9 samples. */
static inline long fmu_samples_in_step(double h, double Ts) {
    double n = floor(h / Ts + 0.5);
    if (!(n >= 1.0) || fabs(h - n * Ts) > 1e-6 * Ts || n > 1e9) return 0;
    return (long)n;
}

/* The same, logging the error a sampled controller gives for any other step. */
static inline long fmu_controller_samples(FmuInstance *fi, double h, double Ts) {
    long n = fmu_samples_in_step(h, Ts);
    if (n == 0)
        fmu_error(fi,
                  "communication step %.17g s refused: the controller samples every Ts = %g s,"
                  " so the step must be a whole multiple of Ts (fmpy: output_interval=%g);"
                  " change the step or Ts",
                  h, Ts, Ts);
    return n;
}

/* The FMU's resources folder as a plain path without trailing slash, or ""
 * when the importer gave none. */
const char *fmu_resource_dir(const FmuInstance *fi);

/* ---- hooks every model implements ------------------------------------- */

/* After instantiation and fmi2Reset/fmi3Reset: the glue has already put every
 * variable at its start value; set the internal state to its defaults. */
void model_reset(FmuModel *m);

/* Check the parameters (and anything else a user sets). Called before
 * initialization completes and again whenever a tunable parameter changed.
 * On a bad value: fmu_error(fi, "parameter 'period' = %g: must be > 0", ...)
 * and return FMU_ERROR. NaN/inf and declared min/max are already refused by
 * the glue when the value is set. */
FmuStatus model_check(FmuInstance *fi, FmuModel *m);

/* Compute the internal state at the start time t0 from parameters and start
 * values. May be called more than once in initialization mode: it must
 * depend only on parameters, start values and inputs. */
FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0);

/* Compute all outputs at time t from the state and the current inputs. Must
 * not change the state: the glue calls it whenever inputs changed and an
 * output is read. */
FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t);

/* Advance the state from t to t + h with the inputs held. Return FMU_DISCARD
 * (after logging why with fmu_discard) when the step cannot be completed, and
 * leave the state at t: an FMI 3 importer may go on from there, FMU_ERROR when the
 * request itself is invalid (e.g. a step size the model refuses). The glue
 * calls model_outputs afterwards. */
FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h);

/* ---- Model Exchange (only for a model.toml with [model_exchange]) --------
 * The same model as an ME FMU: the importer integrates the continuous states.
 * fmugen defines FMU_ME, FMU_NX (states, in the order of the derivative
 * variables' value references) and FMU_NZ (event indicators). The CS side
 * (model_step) is untouched by these hooks. */
#ifdef FMU_ME
/* The continuous states now, and setting them (the importer's integrator). */
void model_me_get_states(const FmuModel *m, double x[FMU_NX]);
void model_me_set_states(FmuModel *m, const double x[FMU_NX]);
/* dx/dt at time t from the state and the current inputs; must not change the state. */
FmuStatus model_me_derivatives(FmuInstance *fi, FmuModel *m, double t, double dx[FMU_NX]);
/* The event indicators at t (FMU_NZ of them; nothing to do when FMU_NZ is 0): a sign
 * change is a state event. Must not change the state. */
FmuStatus model_me_indicators(FmuInstance *fi, FmuModel *m, double t, double z[]);
/* Event Mode at time t (after initialization, at a time event, a state event or
 * when the importer asks): update the discrete states once. Set *states_changed
 * when the continuous states were reset, *next_time to the next time event
 * (INFINITY: none). */
FmuStatus model_me_event(FmuInstance *fi, FmuModel *m, double t, bool *states_changed,
                         double *next_time);
#endif

/* Optional: a model that holds something outside FmuModel (a socket, a file)
 * defines MODEL_HAS_FREE in model.h and implements model_free, which the glue
 * calls when the instance is freed. */
#ifdef MODEL_HAS_FREE
void model_free(FmuModel *m);
#endif

#endif
