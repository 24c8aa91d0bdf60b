/* fmi_fuzz.c - random FMI call sequences against one FMU binary (FMI 2 or 3),
 * fast enough for 100,000 sequences per FMU.
 *
 *   fmi_fuzz --dir UNZIPPED --id MODEL --token TOKEN --fmi 2|3 --vars FILE
 *            [--seed S] [--first K] [--sequences N] [--calls C] [--trace]
 *
 * FILE lists the FMU's variables as read from its modelDescription.xml by the
 * caller (one a line: vr type causality variability start min max name, '-'
 * where absent). The driver keeps its own model of the co-simulation state
 * machine, written from the FMI standard and not from this project's glue, and
 * checks each call against it:
 *   - a call the standard forbids in the current phase returns Error;
 *   - Discard comes from doStep only; Error and Discard come with a log message;
 *   - whatever a get returns with OK or Warning is finite;
 *   - reset brings every instance back, whatever happened before.
 * Sequence k of seed S draws from its own generator, so any finding is
 * replayed alone with --first k --sequences 1 --trace. A finding prints the
 * call trace of its sequence and exits 1; a sequence that runs longer than
 * HANG_S seconds is a finding too (exit 3). */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "fmi_api.h"

#define MAX_VARS  512
#define MAX_SNAPS 8
#define HANG_S    60
#define TRACE_MAX 65536

enum { INST = 1, INIT = 2, STEP = 4, FAILED = 8, TERM = 16, ERR = 32 };
#define ALIVE    (INST | INIT | STEP | FAILED | TERM | ERR)
#define READABLE (INIT | STEP | FAILED | TERM | ERR)

typedef struct {
    unsigned vr;
    char type;        /* R I E B S */
    char causality;   /* p parameter, c calculatedParameter, i input, o output, l local */
    char variability; /* C constant, F fixed, T tunable, D discrete, X continuous */
    int has_start, has_min, has_max;
    double start, min, max;
    char start_s[256];
    char name[128];
} Var;

typedef struct {
    Var v[MAX_VARS];
    int n;
    unsigned real_out[MAX_VARS];
    int n_real_out;
} Vars;

typedef struct {
    long sequences, calls, steps_ok, discards, errors, warnings, refused;
    int step_ok_seen, step_refused_seen, exit_refused_seen;
} Stats;

static uint64_t rng_state;
static char trace[TRACE_MAX];
static size_t trace_len;
static int trace_live;
static const char *g_id;
static int g_version;
static unsigned long long g_seed;
static long g_sequence;

static uint64_t next_u64(void) { /* splitmix64 */
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static double uniform01(void) { return (double)(next_u64() >> 11) * 0x1.0p-53; }
static long pick(long n) { return (long)(next_u64() % (uint64_t)n); }
static int chance(double p) { return uniform01() < p; }

static void note(const char *fmt, ...) {
    va_list ap;
    char line[600];
    va_start(ap, fmt);
    int k = vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (k < 0) return;
    if (trace_live) fprintf(stderr, "%s\n", line);
    if (trace_len + (size_t)k + 2 < sizeof trace) {
        memcpy(trace + trace_len, line, (size_t)k);
        trace_len += (size_t)k;
        trace[trace_len++] = '\n';
        trace[trace_len] = '\0';
    }
}

static void finding(FmiApi *a, const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "FINDING %s fmi%d seed %llu sequence %ld: ", g_id, g_version, g_seed,
            g_sequence);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n  last log message: %s\n  calls of this sequence:\n%s", fmi_last_log(a),
            trace);
    fprintf(stderr, "  replay: --seed %llu --first %ld --sequences 1 --trace\n", g_seed,
            g_sequence);
    exit(1);
}

static void on_alarm(int sig) {
    (void)sig;
    static const char msg[] = "FINDING: a sequence ran longer than the hang limit; calls:\n";
    ssize_t w = write(2, msg, sizeof msg - 1);
    w = write(2, trace, trace_len);
    (void)w;
    _exit(3);
}

/* ---- the variable table --------------------------------------------------- */

static int parse_num(const char *s, double *x) {
    if (strcmp(s, "-") == 0) return 0;
    *x = strtod(s, NULL);
    return 1;
}

static int load_vars(const char *path, Vars *vs) {
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[1024];
    while (fgets(line, sizeof line, f) && vs->n < MAX_VARS) {
        Var *v = &vs->v[vs->n];
        char type[8], caus[8], var[8], start[256], lo[64], hi[64];
        memset(v, 0, sizeof *v);
        if (sscanf(line, "%u %7s %7s %7s %255s %63s %63s %127s", &v->vr, type, caus, var, start, lo,
                   hi, v->name) != 8)
            continue;
        v->type = type[0];
        v->causality = caus[0];
        v->variability = var[0];
        v->has_start = strcmp(start, "-") != 0;
        snprintf(v->start_s, sizeof v->start_s, "%s", strcmp(start, "\"\"") == 0 ? "" : start);
        if (v->has_start && v->type != 'S') v->start = strtod(start, NULL);
        v->has_min = parse_num(lo, &v->min);
        v->has_max = parse_num(hi, &v->max);
        if (v->type == 'R' && v->causality == 'o') vs->real_out[vs->n_real_out++] = v->vr;
        vs->n++;
    }
    fclose(f);
    return vs->n > 0 ? 0 : -1;
}

static int settable_phases(const Var *v) {
    if (v->variability == 'C' || (v->causality != 'p' && v->causality != 'i')) return 0;
    if (v->causality == 'i' || v->variability == 'T') return INST | INIT | STEP;
    return INST | INIT;
}

/* ---- values: mostly valid, often extreme, sometimes invalid ------------------ */

/* A finite value inside [min, max]: log-uniform magnitudes from 1e-300 to
 * 1e300, the bounds themselves and their neighbours, subnormals, -0. */
static double extreme_valid(const Var *v) {
    double lo = v->has_min ? v->min : -DBL_MAX, hi = v->has_max ? v->max : DBL_MAX;
    double x;
    switch (pick(8)) {
    case 0: x = lo; break;
    case 1: x = hi; break;
    case 2: x = nextafter(lo, hi); break;
    case 3: x = pick(2) ? 5e-324 : -0.0; break;
    case 4: x = (pick(2) ? 1 : -1) * DBL_MAX * uniform01(); break;
    default: x = (pick(2) ? 1 : -1) * pow(10.0, -300.0 + 600.0 * uniform01()); break;
    }
    if (x < lo) x = lo;
    if (x > hi) x = hi;
    return x;
}

/* Close to the start value: scaled by up to 10^±3, kept in range. */
static double near_start(const Var *v) {
    double s = v->has_start ? v->start : 0.0;
    double x = s == 0.0 ? uniform01() * 10.0 - 5.0 : s * pow(10.0, 6.0 * uniform01() - 3.0);
    if (chance(0.2)) x = -x;
    if (v->has_min && x < v->min) x = v->min;
    if (v->has_max && x > v->max) x = v->max;
    return x;
}

static double invalid_real(const Var *v) {
    switch (pick(5)) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return v->has_min ? v->min - fmax(1.0, fabs(v->min)) : -HUGE_VAL;
    default: return v->has_max ? v->max + fmax(1.0, fabs(v->max)) : HUGE_VAL;
    }
}

static double real_value(const Var *v, int extreme) {
    double r = uniform01();
    if (r < (extreme ? 0.15 : 0.6) && v->has_start) return v->start;
    if (r < 0.75) return extreme ? extreme_valid(v) : near_start(v);
    if (r < 0.9) return extreme ? near_start(v) : extreme_valid(v);
    return invalid_real(v);
}

static int64_t int_value(const Var *v, int extreme) {
    double r = uniform01();
    if (r < (extreme ? 0.2 : 0.6) && v->has_start) return (int64_t)v->start;
    if (v->type == 'E') {
        static const int64_t items[] = {1, 2, 3, 0, 99, -3, 2147483647LL, 4294967296LL};
        return items[pick(8)];
    }
    int64_t lo = v->has_min ? (int64_t)v->min : INT32_MIN,
            hi = v->has_max ? (int64_t)v->max : INT32_MAX;
    switch (pick(6)) {
    case 0: return lo;
    case 1: return hi;
    case 2: return pick(26) - 5;
    case 3: return lo + (int64_t)(uniform01() * (double)(hi - lo));
    case 4: return INT32_MIN;
    default: return INT32_MAX;
    }
}

static const char *string_value(const Var *v) {
    static char longest[2100];
    if (!longest[0]) memset(longest, 'x', sizeof longest - 1);
    const char *choices[] = {v->start_s, v->start_s, "",         "0 1; 2 3",
                             "garbage",  longest,    "1 2; 0 5", "1e308 1e308; -1e308 5",
                             "nan",      "\xff\xfe"};
    return choices[pick(10)];
}

/* ---- one sequence ---------------------------------------------------------- */

typedef struct {
    void *state;
    int phase;
    double time;
} Snap;

static int set_random(FmiApi *a, const Var *v, int extreme, int mostly_valid) {
    int s;
    switch (v->type) {
    case 'R': {
        double x = real_value(v, extreme);
        while (mostly_valid && !isfinite(x) && chance(0.8)) x = real_value(v, extreme);
        s = fmi_set_real(a, v->vr, x);
        note("set %s = %.17g -> %d", v->name, x, s);
        break;
    }
    case 'B': {
        int b = (int)pick(2);
        s = fmi_set_bool(a, v->vr, b);
        note("set %s = %d -> %d", v->name, b, s);
        break;
    }
    case 'S': {
        const char *str = string_value(v);
        s = fmi_set_string(a, v->vr, str);
        note("set %s = '%.40s' (%zu bytes) -> %d", v->name, str, strlen(str), s);
        break;
    }
    default: {
        int64_t k = int_value(v, extreme);
        s = fmi_set_int(a, v->type, v->vr, k);
        note("set %s = %lld -> %d", v->name, (long long)k, s);
    }
    }
    return s;
}

/* Valid steps (0.012 s, the loop's period, and others) and, unless the
 * sequence follows the standard, bad ones: h <= 0, NaN, a wrong time. */
static void random_step(int follow, double time, double *t, double *h) {
    static const double good[] = {0.012, 0.012, 0.012, 0.012, 0.024, 0.001, 0.0123, 1e-9, 0.5};
    static const double bad[] = {0.0, -0.012, NAN, INFINITY};
    static const double off[] = {1.0, -1.0, NAN};
    int wrong = chance(follow ? 0.03 : 0.3);
    *h = wrong && chance(0.6) ? bad[pick(4)] : good[pick(9)];
    *t = wrong && chance(0.5) ? time + off[pick(3)] : time;
}

static void run_sequence(FmiApi *a, const Vars *vs, int calls, Stats *st) {
    static const char *const guided[6][7] = {
        {"set", "set", "set", "enter_init"},
        {"set", "get", "exit_init"},
        {"do_step", "do_step", "do_step", "do_step", "get_all", "set", "get_state"},
        {"set_state", "get_all", "terminate", "reset"},
        {"get", "reset"},
        {"get", "reset"}};
    static const int n_guided[6] = {4, 3, 7, 4, 2, 2};
    static const char *const any[] = {"set",        "set",       "get",       "get_all",
                                      "enter_init", "exit_init", "do_step",   "terminate",
                                      "reset",      "get_state", "set_state", "terminate"};
    int phase = INST, extreme = chance(0.3), n_snaps = 0;
    double time = 0.0;
    Snap snaps[MAX_SNAPS];
    double values[MAX_VARS];
    note("sequence: %s values", extreme ? "extreme" : "near-start");
    for (int c = 0; c < calls; c++) {
        int pi = phase == INST     ? 0
                 : phase == INIT   ? 1
                 : phase == STEP   ? 2
                 : phase == FAILED ? 3
                 : phase == TERM   ? 4
                                   : 5;
        int follow = chance(0.85); /* mostly follow the standard, to reach deep phases */
        const char *act = follow ? guided[pi][pick(n_guided[pi])] : any[pick(12)];
        long logged = fmi_log_count(a);
        int allowed = 0, s;
        st->calls++;
        if (!strcmp(act, "set")) {
            const Var *v = &vs->v[pick(vs->n)];
            for (int tries = 0; follow && tries < 8 && !(phase & settable_phases(v)); tries++)
                v = &vs->v[pick(vs->n)];
            s = set_random(a, v, extreme, follow);
            allowed = (phase & settable_phases(v)) != 0;
        } else if (!strcmp(act, "get")) {
            const Var *v = &vs->v[pick(vs->n)];
            allowed = (phase & READABLE) != 0;
            if (v->type == 'R') {
                s = fmi_get_reals(a, &v->vr, 1, values);
                note("get %s -> %d (%.17g)", v->name, s, s <= 1 ? values[0] : 0.0);
                if (s <= 1 && !isfinite(values[0]))
                    finding(a, "get %s returned status %d with %g", v->name, s, values[0]);
            } else {
                s = fmi_get_other(a, v->type, v->vr);
                note("get %s -> %d", v->name, s);
            }
        } else if (!strcmp(act, "get_all")) {
            allowed = (phase & READABLE) != 0;
            s = fmi_get_reals(a, vs->real_out, (size_t)vs->n_real_out, values);
            note("get all %d Real outputs -> %d", vs->n_real_out, s);
            for (int i = 0; s <= 1 && i < vs->n_real_out; i++)
                if (!isfinite(values[i]))
                    finding(a,
                            "getting every Real output returned status %d with output vr %u = %g",
                            s, vs->real_out[i], values[i]);
        } else if (!strcmp(act, "do_step")) {
            double t, h;
            random_step(follow, time, &t, &h);
            s = fmi_do_step(a, t, h);
            note("doStep(%.17g, %.17g) -> %d", t, h, s);
            allowed = phase == STEP;
            if (s == 0 && allowed) st->step_ok_seen = 1;
            if (phase == INST && s == 3) st->step_refused_seen = 1;
            if (s <= 1) st->steps_ok++, time = t + h;
        } else if (!strcmp(act, "get_state")) {
            void *state = NULL;
            allowed = 1;
            s = fmi_get_state(a, &state);
            note("getFMUState -> %d", s);
            if (s == 0 && n_snaps < MAX_SNAPS) snaps[n_snaps++] = (Snap){state, phase, time};
            else if (s == 0) fmi_free_state(a, &state);
        } else if (!strcmp(act, "set_state")) {
            if (n_snaps == 0) continue;
            Snap *sn = &snaps[pick(n_snaps)];
            allowed = 1;
            s = fmi_set_state(a, sn->state);
            note("setFMUState (taken in phase %d at t = %.17g) -> %d", sn->phase, sn->time, s);
            if (s == 0) {
                phase = sn->phase;
                time = sn->time;
                continue;
            }
        } else if (!strcmp(act, "enter_init")) {
            allowed = phase == INST;
            s = fmi_enter_init(a, 0.0);
            note("enterInitializationMode -> %d", s);
        } else if (!strcmp(act, "exit_init")) {
            allowed = phase == INIT;
            s = fmi_exit_init(a);
            note("exitInitializationMode -> %d", s);
            if (!allowed && s == 3) st->exit_refused_seen = 1;
        } else if (!strcmp(act, "terminate")) {
            allowed = (phase & (STEP | FAILED | ERR)) != 0;
            s = fmi_terminate(a);
            note("terminate -> %d", s);
        } else {
            allowed = 1;
            s = fmi_reset(a);
            note("reset -> %d", s);
        }
        if (s < 0 || s > 4) finding(a, "%s returned %d, not an FMI status", act, s);
        if (!allowed && s != 3)
            finding(a, "%s is not allowed in phase %d but returned %d, not Error", act, phase, s);
        if (s >= 2 && fmi_log_count(a) == logged)
            finding(a, "%s returned %d without a log message", act, s);
        if (s == 2 && strcmp(act, "do_step") != 0) finding(a, "%s returned Discard", act);
        if (s == 4) finding(a, "%s returned Fatal", act);
        if (!allowed) st->refused++;
        if (s == 1) st->warnings++;
        if (s == 3) st->errors++, phase = ERR;
        /* FMI 2: stepFailed; FMI 3 (fmi3DoStep): Step Mode, the importer may go on */
        else if (s == 2) st->discards++, phase = g_version == 3 ? STEP : FAILED;
        else if (!strcmp(act, "enter_init")) phase = INIT, time = 0.0;
        else if (!strcmp(act, "exit_init")) phase = STEP;
        else if (!strcmp(act, "terminate")) phase = TERM;
        else if (!strcmp(act, "reset")) phase = INST;
    }
    for (int i = 0; i < n_snaps; i++) fmi_free_state(a, &snaps[i].state);
    int s = fmi_reset(a);
    note("reset (end of sequence) -> %d", s);
    if (s != 0) finding(a, "reset at the end of the sequence returned %d", s);
}

int main(int argc, char **argv) {
    const char *dir = NULL, *id = NULL, *token = NULL, *vars_path = NULL;
    long first = 0, sequences = 1000;
    int calls = 30;
    g_seed = 1;
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i], *v = i + 1 < argc ? argv[i + 1] : "";
        if (!strcmp(o, "--trace")) {
            trace_live = 1;
            continue;
        }
        i++;
        if (!strcmp(o, "--dir")) dir = v;
        else if (!strcmp(o, "--id")) id = v;
        else if (!strcmp(o, "--token")) token = v;
        else if (!strcmp(o, "--fmi")) g_version = atoi(v);
        else if (!strcmp(o, "--vars")) vars_path = v;
        else if (!strcmp(o, "--seed")) g_seed = strtoull(v, NULL, 10);
        else if (!strcmp(o, "--first")) first = atol(v);
        else if (!strcmp(o, "--sequences")) sequences = atol(v);
        else if (!strcmp(o, "--calls")) calls = atoi(v);
        else {
            fprintf(stderr, "fmi_fuzz: unknown option %s\n", o);
            return 2;
        }
    }
    static Vars vs;
    if (!dir || !id || !token || (g_version != 2 && g_version != 3) || !vars_path) {
        fprintf(stderr, "usage: fmi_fuzz --dir D --id ID --token T --fmi 2|3 --vars FILE "
                        "[--seed S] [--first K] [--sequences N] [--calls C] [--trace]\n");
        return 2;
    }
    if (load_vars(vars_path, &vs) != 0) {
        fprintf(stderr, "fmi_fuzz: cannot read variables from %s\n", vars_path);
        return 2;
    }
    g_id = id;
    char why[4600];
    FmiApi *a = fmi_open(dir, id, token, g_version, why, sizeof why);
    if (!a) {
        fprintf(stderr, "fmi_fuzz: %s\n", why);
        return 2;
    }
    signal(SIGALRM, on_alarm);
    Stats st = {0};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = first; k < first + sequences; k++) {
        g_sequence = k;
        rng_state = g_seed * 0x100000001B3ull ^ (uint64_t)k * 0x9E3779B97F4A7C15ull;
        trace_len = 0;
        trace[0] = '\0';
        alarm(HANG_S);
        run_sequence(a, &vs, calls, &st);
        st.sequences++;
    }
    alarm(0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double secs = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    fmi_close(a);
    int coverage = st.step_ok_seen && st.exit_refused_seen;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
                 (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    printf("fmi_fuzz %s fmi%d: %ld sequences, %ld calls, %ld steps ok, %ld discards, %ld errors, "
           "%ld warnings, %ld refused out of phase, 0 findings, %.2f s, cpu %.2f s%s\n",
           id, g_version, st.sequences, st.calls, st.steps_ok, st.discards, st.errors, st.warnings,
           st.refused, secs, cpu,
           coverage ? "" : " (WARNING: the sequences never stepped or were never refused)");
    return coverage || sequences < 100 ? 0 : 4;
}
