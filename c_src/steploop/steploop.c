/* The master's prepared step, compiled (c_src/steploop/README.md).
 *
 * The Python side (orchestration/execution/c_loop.py) translates the batches
 * of FMI calls and pool operations that the master prepared for one macro
 * step into an array of sl_op records; sl_run executes that array once per
 * step, from step k to k_end, calling the FMUs' own functions on the
 * instances the master made. It returns at the end of the chunk, after a
 * wall-time limit, or at an event the Python side must handle (a status above
 * Warning, an FMI 3 terminate request, an operation only Python does); the
 * Python side then resumes at the next operation.
 *
 * Plain C with no Python C API: the library does not depend on the Python
 * version. SL_ABI and the record sizes are checked by the loader. */

#define _POSIX_C_SOURCE 200809L /* clock_gettime */

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

#if defined(_WIN32)
#define SL_EXPORT __declspec(dllexport)
#else
#define SL_EXPORT __attribute__((visibility("default")))
#endif

#ifndef SL_ABI /* another value only to test the loader's refusal */
#define SL_ABI 3
#endif

enum sl_code {
    SL_TAKE = 1, /* dst[i] = pool[idx[i]] */
    SL_MUL = 2,  /* x[i] *= g[i] (one rounding, then SL_ADD another: as numpy does) */
    SL_ADD = 3,  /* x[i] += o[i] */
    SL_CAST = 4, /* dst[i] = (type) src[i], float64 pool <-> a native buffer */
    SL_HOLD = 5, /* pool[dst[i]] = pool[src[i]] (delayed connections) */
    SL_IO2 = 6,  /* fmi2Get/Set<T>(c, vrs, nvr, values) */
    SL_IO3 = 7,  /* fmi3Get/Set<T>(c, vrs, nvr, values, nValues) */
    SL_BIN3 = 8, /* fmi3Get/SetBinary(c, vrs, nvr, sizes, values, nValues) */
    SL_STEP2 = 9,
    SL_STEP3 = 10,
    SL_PYTHON = 11, /* an operation the Python side runs */
    SL_CONVERT = 12 /* range-checked integer conversions between pool slots */
};

/* element types of SL_CAST */
enum sl_type { T_F64, T_F32, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_BOOL };

enum sl_event { EV_DONE = 0, EV_WALL = 1, EV_STATUS = 2, EV_TERMINATE = 3, EV_PYTHON = 4 };

typedef struct {
    int64_t code;
    int64_t n;    /* elements / value references / noSetFMUStatePriorToCurrentPoint */
    int64_t m;    /* nValues (FMI 3) / cast: destination type */
    int64_t m2;   /* cast: source type */
    void (*fn)(void); /* the FMU's function */
    void *p[8];   /* instance and pointer arguments; pool operands */
} sl_op;

typedef struct {
    /* in */
    int64_t k_end;
    int64_t grid;          /* 0: t_k = start + k step; 1: (a + k b) / den, exact integers as doubles */
    double start, step, a, b, den;
    int64_t exact_h;       /* h_k = t_k+1 - t_k written before each step */
    double *time_c, *h_c;  /* the doubles every doStep reads */
    double wall_limit;     /* s of wall time per chunk, 0: none */
    /* recording: rows at every `every`-th point into block[rows..cap) */
    double *block;
    int64_t rows, cap, width, every;
    const intptr_t *rec_idx;
    const double *pool;
    int64_t profile;       /* 1: add the time spent in sl_run to fmi_ns */
    /* in and out */
    int64_t k, op;         /* the step in progress (k steps done) and its next operation */
    int64_t fmi_ns;
    /* out */
    int64_t event, status, event_op;
} sl_loop;

typedef int (*io2_fn)(void *, const void *, size_t, void *);
typedef int (*io3_fn)(void *, const void *, size_t, void *, size_t);
typedef int (*bin3_fn)(void *, const void *, size_t, void *, void *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

SL_EXPORT int64_t sl_abi(void) { return SL_ABI; }
SL_EXPORT int64_t sl_op_size(void) { return (int64_t)sizeof(sl_op); }
SL_EXPORT int64_t sl_loop_size(void) { return (int64_t)sizeof(sl_loop); }

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static double grid_time(const sl_loop *L, int64_t k) {
    if (L->grid == 0)
        return L->start + (double)k * L->step;
    return (L->a + (double)k * L->b) / L->den; /* exact integers below 2^53: one rounding */
}

/* A float64 that converts to the integer type t exactly as numpy's unsafe cast
 * does (truncation toward zero) only when its truncation is in range; others
 * go back to Python. */
static bool fits(double x, int t) {
    double lo, hi;
    switch (t) {
    case T_I8: lo = -128.0; hi = 127.0; break;
    case T_U8: lo = 0.0; hi = 255.0; break;
    case T_I16: lo = -32768.0; hi = 32767.0; break;
    case T_U16: lo = 0.0; hi = 65535.0; break;
    case T_I32: lo = -2147483648.0; hi = 2147483647.0; break;
    case T_U32: lo = 0.0; hi = 4294967295.0; break;
    default: return true;
    }
    return x > lo - 1.0 && x < hi + 1.0; /* false for NaN */
}

/* 0, or 1 when a value must be cast by Python */
static int cast(const sl_op *o) {
    int64_t i, n = o->n;
    int dt = (int)o->m, st = (int)o->m2;
    if (dt == T_F64) {
        double *d = o->p[0];
        switch (st) {
        case T_F32: for (i = 0; i < n; i++) d[i] = (double)((const float *)o->p[1])[i]; break;
        case T_I8: for (i = 0; i < n; i++) d[i] = (double)((const int8_t *)o->p[1])[i]; break;
        case T_U8: for (i = 0; i < n; i++) d[i] = (double)((const uint8_t *)o->p[1])[i]; break;
        case T_I16: for (i = 0; i < n; i++) d[i] = (double)((const int16_t *)o->p[1])[i]; break;
        case T_U16: for (i = 0; i < n; i++) d[i] = (double)((const uint16_t *)o->p[1])[i]; break;
        case T_I32: for (i = 0; i < n; i++) d[i] = (double)((const int32_t *)o->p[1])[i]; break;
        case T_U32: for (i = 0; i < n; i++) d[i] = (double)((const uint32_t *)o->p[1])[i]; break;
        case T_BOOL: for (i = 0; i < n; i++) d[i] = ((const bool *)o->p[1])[i] ? 1.0 : 0.0; break;
        default: return 1;
        }
        return 0;
    }
    const double *s = o->p[1];
    for (i = 0; i < n; i++)
        if (!fits(s[i], dt))
            return 1;
    switch (dt) {
    case T_F32: for (i = 0; i < n; i++) ((float *)o->p[0])[i] = (float)s[i]; break;
    case T_I8: for (i = 0; i < n; i++) ((int8_t *)o->p[0])[i] = (int8_t)s[i]; break;
    case T_U8: for (i = 0; i < n; i++) ((uint8_t *)o->p[0])[i] = (uint8_t)s[i]; break;
    case T_I16: for (i = 0; i < n; i++) ((int16_t *)o->p[0])[i] = (int16_t)s[i]; break;
    case T_U16: for (i = 0; i < n; i++) ((uint16_t *)o->p[0])[i] = (uint16_t)s[i]; break;
    case T_I32: for (i = 0; i < n; i++) ((int32_t *)o->p[0])[i] = (int32_t)s[i]; break;
    case T_U32: for (i = 0; i < n; i++) ((uint32_t *)o->p[0])[i] = (uint32_t)s[i]; break;
    case T_BOOL: for (i = 0; i < n; i++) ((bool *)o->p[0])[i] = s[i] != 0.0; break; /* NaN: true */
    default: return 1;
    }
    return 0;
}

/* SL_CONVERT: items of 7 int64 (source slot, its representation, destination
 * slot, its representation, checked, lo, hi); representations 0 float64, 1
 * int64 bits, 2 uint64 bits. A checked value is converted as Python's int()
 * does (truncation) and must lie in [lo, hi] (the destination's range clipped
 * to int64); a value outside int64, not finite or out of range goes back to
 * Python, which raises the error the Python loop raises. 0, or 1 for Python. */
static int convert(const sl_op *o) {
    const char *out = o->p[0];
    char *into = o->p[1];
    const int64_t *it = o->p[2];
    for (int64_t i = 0; i < o->n; i++, it += 7) {
        const char *src = out + 8 * it[0];
        char *dst = into + 8 * it[2];
        int64_t v;
        if (!it[4]) { /* same representation, unchecked: the bits */
            *(uint64_t *)dst = *(const uint64_t *)src;
            continue;
        }
        if (it[1] == 0) {
            double x = *(const double *)src;
            if (!(x >= -9223372036854775808.0 && x < 9223372036854775808.0))
                return 1;
            v = (int64_t)x;
        } else if (it[1] == 1) {
            v = *(const int64_t *)src;
        } else {
            uint64_t u = *(const uint64_t *)src;
            if (u > (uint64_t)INT64_MAX)
                return 1;
            v = (int64_t)u;
        }
        if (v < it[5] || v > it[6])
            return 1;
        if (it[3] == 0)
            *(double *)dst = (double)v;
        else if (it[3] == 1)
            *(int64_t *)dst = v;
        else
            *(uint64_t *)dst = (uint64_t)v;
    }
    return 0;
}

/* One FMI call: its status. */
static int call(const sl_op *o, const sl_loop *L) {
    switch (o->code) {
    case SL_IO2: return ((io2_fn)o->fn)(o->p[0], o->p[1], (size_t)o->n, o->p[2]);
    case SL_IO3: return ((io3_fn)o->fn)(o->p[0], o->p[1], (size_t)o->n, o->p[2], (size_t)o->m);
    case SL_BIN3: return ((bin3_fn)o->fn)(o->p[0], o->p[1], (size_t)o->n, o->p[2], o->p[3], (size_t)o->m);
    case SL_STEP2: return ((step2_fn)o->fn)(o->p[0], *L->time_c, *L->h_c, (int)o->n);
    default: /* SL_STEP3 */
        return ((step3_fn)o->fn)(o->p[0], *L->time_c, *L->h_c, o->n != 0, o->p[1], o->p[2], o->p[3], o->p[4]);
    }
}

static int64_t stop_at(sl_loop *L, int64_t event, int64_t op, int64_t status) {
    L->event = event;
    L->event_op = op;
    L->op = op + 1; /* the Python side handles op, the loop goes on after it */
    L->status = status;
    return event;
}

static int64_t run_steps(const sl_op *ops, int64_t n_ops, sl_loop *L) {
    double wall_end = L->wall_limit > 0 ? now_s() + L->wall_limit : 0.0;
    L->event = EV_DONE;
    while (L->k < L->k_end) {
        double t = grid_time(L, L->k), t_next = grid_time(L, L->k + 1);
        if (L->op == 0) {
            if (L->exact_h)
                *L->h_c = t_next - t;
            *L->time_c = t;
        }
        for (int64_t i = L->op; i < n_ops; i++) {
            const sl_op *o = &ops[i];
            int64_t j, n = o->n;
            switch (o->code) {
            case SL_TAKE: {
                double *d = o->p[0];
                const double *pool = o->p[1];
                const intptr_t *idx = o->p[2];
                for (j = 0; j < n; j++) d[j] = pool[idx[j]];
                break;
            }
            case SL_MUL: {
                double *x = o->p[0];
                const double *g = o->p[1];
                for (j = 0; j < n; j++) x[j] = x[j] * g[j];
                break;
            }
            case SL_ADD: {
                double *x = o->p[0];
                const double *g = o->p[1];
                for (j = 0; j < n; j++) x[j] = x[j] + g[j];
                break;
            }
            case SL_CONVERT:
                if (convert(o))
                    return stop_at(L, EV_PYTHON, i, 0);
                break;
            case SL_CAST:
                if (cast(o))
                    return stop_at(L, EV_PYTHON, i, 0);
                break;
            case SL_HOLD: {
                double *pool = o->p[0];
                const intptr_t *src = o->p[1], *dst = o->p[2];
                for (j = 0; j < n; j++) pool[dst[j]] = pool[src[j]];
                break;
            }
            case SL_PYTHON:
                return stop_at(L, EV_PYTHON, i, 0);
            default: {
                int status = call(o, L);
                if (o->code == SL_STEP3 && *(bool *)o->p[2])
                    return stop_at(L, EV_TERMINATE, i, status);
                if (status > 1) /* above fmiWarning */
                    return stop_at(L, EV_STATUS, i, status);
            }
            }
        }
        L->op = 0;
        L->k++;
        if (L->block && L->k % L->every == 0 && L->rows < L->cap) {
            double *row = L->block + L->rows * L->width;
            row[0] = t_next;
            for (int64_t c = 1; c < L->width; c++) row[c] = L->pool[L->rec_idx[c - 1]];
            L->rows++;
        }
        if (wall_end > 0 && L->k < L->k_end && now_s() >= wall_end) {
            L->event = EV_WALL;
            return EV_WALL;
        }
    }
    return EV_DONE;
}

/* Runs steps k .. k_end of ops[0 .. n_ops); the event that ended it. With
 * profile, its time is added to fmi_ns: what a C importer making the same calls
 * and copies takes (one clock reading per chunk, not per call: on a virtual
 * machine a reading can cost a microsecond). */
SL_EXPORT int64_t sl_run(const sl_op *ops, int64_t n_ops, sl_loop *L) {
    if (!L->profile)
        return run_steps(ops, n_ops, L);
    int64_t t0 = now_ns();
    int64_t event = run_steps(ops, n_ops, L);
    L->fmi_ns += now_ns() - t0;
    return event;
}

/* The recorder's CSV rows (output/recorder.py): every value as printf's "%.17g"
 * (17 significant digits, correctly rounded: the text Python's "%.17g" % x
 * gives; a NaN is written "nan" whatever its sign, as Python does), values
 * separated by ',' and rows ended by '\n'. Bytes written, or -1 when out is
 * too small (SL_CSV_MAX bytes per value always fit). */
#define SL_CSV_MAX 26
SL_EXPORT int64_t sl_csv_max(void) { return SL_CSV_MAX; }

SL_EXPORT int64_t sl_csv(const double *rows, int64_t n_rows, int64_t width, char *out, int64_t cap) {
    char *p = out, *end = out + cap;
    for (int64_t i = 0; i < n_rows * width; i++) {
        double x = rows[i];
        if (end - p < SL_CSV_MAX)
            return -1;
        if (isnan(x)) {
            memcpy(p, "nan", 3);
            p += 3;
        } else {
            p += snprintf(p, (size_t)(end - p), "%.17g", x);
        }
        *p++ = (i + 1) % width ? ',' : '\n';
    }
    return p - out;
}
