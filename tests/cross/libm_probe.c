/* libm_probe N: for N arguments x spread over [-10, 10], prints the IEEE-754 bits
 * of sin, cos, exp, pow and sqrt of x (and of one multiply-add), one function per
 * column. Built for each platform, it shows which of the math functions the FMUs
 * call give other last bits there (tests/test_platforms.py). */
#include <math.h>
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
        put(sin(x)), put(cos(x)), put(exp(x)), put(pow(fabs(x), 1.5)), put(sqrt(fabs(x)));
        put(x * y + 0.5);
        putchar('\n');
    }
    return 0;
}
