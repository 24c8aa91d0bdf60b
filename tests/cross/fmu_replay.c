/* fmu_replay: a minimal FMI 2 / FMI 3 co-simulation importer, compiled for each
 * platform the FMUs ship binaries for (x86_64 Linux, x86_64 Windows under Wine,
 * aarch64 Linux under qemu-user), so each binary runs in its own platform's
 * process. It replays given input values step by step and prints the outputs
 * as the 16 hex digits of their IEEE-754 bits: the test compares platforms bit
 * for bit.
 *
 *   fmu_replay BINARY SCRIPT
 *
 * SCRIPT (text, written by tests/test_platforms.py):
 *   fmi 2|3
 *   token <guid or instantiation token>
 *   resources <FMI 2 file URI or FMI 3 path of resources/>
 *   step <hex bits of h>
 *   steps <N>
 *   inputs <k> vr...
 *   outputs <m> vr...
 *   reals <p> vr... then p hex values    (Real parameters, set before initialization)
 *   enums <q> vr... then q integers      (Enumeration parameters: fmi2SetInteger / fmi3SetInt64)
 *   then N lines of k hex input values, applied before each step.
 * Prints the m outputs once after initialization and after each step; on any
 * status other than OK prints "status S at step n" and the FMU's messages, exits 1.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#if defined(_WIN32)
#include <windows.h>
typedef HMODULE Lib;
static Lib lib_open(const char *p) { return LoadLibraryA(p); }
static void *lib_sym(Lib l, const char *n) { return (void *)GetProcAddress(l, n); }
#else
#include <dlfcn.h>
typedef void *Lib;
static Lib lib_open(const char *p) { return dlopen(p, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(Lib l, const char *n) { return dlsym(l, n); }
#endif

#define MAXV 64

static Lib lib;

static void *sym(const char *name) {
    void *p = lib_sym(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

static double from_hex(const char *s) {
    uint64_t bits = strtoull(s, NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void print_hex(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %08lx%08lx", (unsigned long)(bits >> 32), (unsigned long)(bits & 0xffffffffu));
}

static void log2cb(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env, (void)name;
    fprintf(stderr, "[%d %s] ", (int)status, category);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void log3cb(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

typedef struct {
    int fmi, steps, nin, nout;
    char token[256], resources[4096];
    double h;
    unsigned in[MAXV], out[MAXV];
    int npar, nenum;
    unsigned par[MAXV], en[MAXV];
    double par_value[MAXV];
    long long en_value[MAXV];
} Script;

static int read_list(FILE *f, const char *key, int *n, unsigned *vr) {
    char word[32];
    if (fscanf(f, "%31s %d", word, n) != 2 || strcmp(word, key) != 0 || *n < 0 || *n > MAXV)
        return 0;
    for (int i = 0; i < *n; i++)
        if (fscanf(f, "%u", &vr[i]) != 1) return 0;
    return 1;
}

static int read_script(FILE *f, Script *s) {
    char word[32], hex[32];
    if (fscanf(f, "%31s %d", word, &s->fmi) != 2 || strcmp(word, "fmi") != 0) return 0;
    if (fscanf(f, "%31s %255s", word, s->token) != 2 || strcmp(word, "token") != 0) return 0;
    if (fscanf(f, "%31s %4095s", word, s->resources) != 2 || strcmp(word, "resources") != 0)
        return 0;
    if (fscanf(f, "%31s %31s", word, hex) != 2 || strcmp(word, "step") != 0) return 0;
    s->h = from_hex(hex);
    if (fscanf(f, "%31s %d", word, &s->steps) != 2 || strcmp(word, "steps") != 0) return 0;
    if (!read_list(f, "inputs", &s->nin, s->in) || !read_list(f, "outputs", &s->nout, s->out))
        return 0;
    if (!read_list(f, "reals", &s->npar, s->par)) return 0;
    for (int i = 0; i < s->npar; i++) {
        if (fscanf(f, "%31s", hex) != 1) return 0;
        s->par_value[i] = from_hex(hex);
    }
    if (!read_list(f, "enums", &s->nenum, s->en)) return 0;
    for (int i = 0; i < s->nenum; i++)
        if (fscanf(f, "%lld", &s->en_value[i]) != 1) return 0;
    return 1;
}

static int read_inputs(FILE *f, const Script *s, double *u) {
    char hex[32];
    for (int i = 0; i < s->nin; i++) {
        if (fscanf(f, "%31s", hex) != 1) return 0;
        u[i] = from_hex(hex);
    }
    return 1;
}

static int fail(int status, int step) {
    printf("status %d at step %d\n", status, step);
    return 1;
}

static int run2(FILE *f, const Script *s) {
    fmi2CallbackFunctions cb = {log2cb, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)sym("fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym("fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)sym("fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ =
        (fmi2ExitInitializationModeTYPE *)sym("fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set = (fmi2SetRealTYPE *)sym("fmi2SetReal");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)sym("fmi2GetReal");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)sym("fmi2DoStep");
    fmi2FreeInstanceTYPE *freei = (fmi2FreeInstanceTYPE *)sym("fmi2FreeInstance");
    fmi2SetIntegerTYPE *seti = (fmi2SetIntegerTYPE *)sym("fmi2SetInteger");
    double u[MAXV], y[MAXV];
    fmi2Integer e[MAXV];
    fmi2Component c =
        inst("replay", fmi2CoSimulation, s->token, s->resources, &cb, fmi2False, fmi2False);
    int st;
    if (!c) return fail(3, -1);
    for (int i = 0; i < s->nenum; i++) e[i] = (fmi2Integer)s->en_value[i];
    if ((s->npar && (st = set(c, s->par, (size_t)s->npar, s->par_value))) ||
        (s->nenum && (st = seti(c, s->en, (size_t)s->nenum, e))))
        return fail(st, -1);
    if ((st = setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) || (st = enter(c)))
        return fail(st, -1);
    if (s->steps > 0 && !read_inputs(f, s, u)) return fail(9, 0);
    if ((s->nin && (st = set(c, s->in, (size_t)s->nin, u))) || (st = exit_(c))) return fail(st, -1);
    for (int n = 0; n <= s->steps; n++) {
        if ((st = get(c, s->out, (size_t)s->nout, y))) return fail(st, n);
        for (int i = 0; i < s->nout; i++) print_hex(y[i]);
        putchar('\n');
        if (n == s->steps) break;
        if (n > 0 && !read_inputs(f, s, u)) return fail(9, n);
        if (s->nin && (st = set(c, s->in, (size_t)s->nin, u))) return fail(st, n);
        if ((st = step(c, n * s->h, s->h, fmi2True))) return fail(st, n);
    }
    freei(c);
    return 0;
}

static int run3(FILE *f, const Script *s) {
    fmi3InstantiateCoSimulationTYPE *inst =
        (fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)sym("fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_ =
        (fmi3ExitInitializationModeTYPE *)sym("fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *set = (fmi3SetFloat64TYPE *)sym("fmi3SetFloat64");
    fmi3GetFloat64TYPE *get = (fmi3GetFloat64TYPE *)sym("fmi3GetFloat64");
    fmi3DoStepTYPE *step = (fmi3DoStepTYPE *)sym("fmi3DoStep");
    fmi3FreeInstanceTYPE *freei = (fmi3FreeInstanceTYPE *)sym("fmi3FreeInstance");
    fmi3SetInt64TYPE *seti = (fmi3SetInt64TYPE *)sym("fmi3SetInt64");
    double u[MAXV], y[MAXV];
    fmi3Int64 e[MAXV];
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    int st;
    fmi3Instance c = inst("replay", s->token, s->resources, fmi3False, fmi3False, fmi3False,
                          fmi3False, NULL, 0, NULL, log3cb, NULL);
    if (!c) return fail(3, -1);
    for (int i = 0; i < s->nenum; i++) e[i] = (fmi3Int64)s->en_value[i];
    if ((s->npar && (st = set(c, s->par, (size_t)s->npar, s->par_value, (size_t)s->npar))) ||
        (s->nenum && (st = seti(c, s->en, (size_t)s->nenum, e, (size_t)s->nenum))))
        return fail(st, -1);
    if ((st = enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0))) return fail(st, -1);
    if (s->steps > 0 && !read_inputs(f, s, u)) return fail(9, 0);
    if ((s->nin && (st = set(c, s->in, (size_t)s->nin, u, (size_t)s->nin))) || (st = exit_(c)))
        return fail(st, -1);
    for (int n = 0; n <= s->steps; n++) {
        if ((st = get(c, s->out, (size_t)s->nout, y, (size_t)s->nout))) return fail(st, n);
        for (int i = 0; i < s->nout; i++) print_hex(y[i]);
        putchar('\n');
        if (n == s->steps) break;
        if (n > 0 && !read_inputs(f, s, u)) return fail(9, n);
        if (s->nin && (st = set(c, s->in, (size_t)s->nin, u, (size_t)s->nin))) return fail(st, n);
        if ((st = step(c, n * s->h, s->h, fmi3True, &event, &terminate, &early, &last)))
            return fail(st, n);
    }
    freei(c);
    return 0;
}

int main(int argc, char **argv) {
    Script s;
    FILE *f;
    int rc;
    if (argc != 3) {
        fprintf(stderr, "usage: fmu_replay BINARY SCRIPT\n");
        return 2;
    }
    if (!(lib = lib_open(argv[1]))) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 2;
    }
    if (!(f = fopen(argv[2], "r")) || !read_script(f, &s)) {
        fprintf(stderr, "cannot read script %s\n", argv[2]);
        return 2;
    }
    rc = s.fmi == 2 ? run2(f, &s) : run3(f, &s);
    fclose(f);
    return rc;
}
