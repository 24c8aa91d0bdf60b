/* libm_probe N: for N arguments x spread over [-10, 10], prints the IEEE-754 bits
 * of sin, cos, exp, pow and sqrt of x (and of one multiply-add), one function per
 * column. Built for each platform, it shows which of the platform libm's functions
 * give other last bits there, and (built with -DPROBE_VSA_MATH and vsa_math.c)
 * that the FMUs' own functions do not (tests/test_platforms.py). */
#include <math.h>
#ifdef PROBE_VSA_MATH
#include "vsa_math.h"
#define SIN vsa_sin
#define COS vsa_cos
#define EXP vsa_exp
#define POW vsa_pow
#else
#define SIN sin
#define COS cos
#define EXP exp
#define POW pow
#endif
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void put(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    printf(" %08lx%08lx", (unsigned long)(b >> 32), (unsigned long)(b & 0xffffffffu));
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000;
    for (long i = 0; i < n; i++) {
        volatile double x = -10.0 + 20.0 * (double)i / (double)n + 1e-7;
        volatile double y = x * 0.37 + 1.25;
        put(SIN(x)), put(COS(x)), put(EXP(x)), put(POW(fabs(x), 1.5)), put(sqrt(fabs(x)));
        put(x * y + 0.5);
        putchar('\n');
    }
    return 0;
}
