/* libm_probe.c - newlib's exp, sin, cos and pow on the firmware's board layer
 * (QEMU mps2-an385), printed bit for bit on the debug UART: one line
 * "<f> <x> <y>" per value (hex of the float64s; pow: x is the base, y the
 * result, the exponent is -0.2 as in rk45.c's step control), then "end".
 * test_hil_firmware.py compares them with the host's glibc; built with
 * -DPROBE_VSA_MATH and vsa_math.c, the same for the FMUs' own functions. */
#include <math.h>
#ifdef PROBE_VSA_MATH
#include "vsa_math.h"
#define EXP vsa_exp
#define SIN vsa_sin
#define COS vsa_cos
#define POW vsa_pow
#else
#define EXP exp
#define SIN sin
#define COS cos
#define POW pow
#endif
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "board.h"
#include "fw_resources.h"

const FwFile fw_files[] = {{"", 0, 0u}};
const size_t fw_file_count = 0;

#define N 4000

static uint64_t rng = 0x9E3779B97F4A7C15ull;

static double uniform(double lo, double hi) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return lo + (hi - lo) * (double)(rng >> 11) / 9007199254740992.0;
}

static void put(const char *f, double x, double y) {
    uint64_t a, b;
    memcpy(&a, &x, 8);
    memcpy(&b, &y, 8);
    printf("%s %08lx%08lx %08lx%08lx\n", f, (unsigned long)(a >> 32), (unsigned long)a,
           (unsigned long)(b >> 32), (unsigned long)b);
}

int main(void) {
    board_init();
    setvbuf(stdout, NULL, _IONBF, 0);
    volatile double ts = 0.012, tau = 0.05; /* not folded by the compiler (it rounds exactly) */
    put("exp", -ts / tau, EXP(-ts / tau));  /* PIDScheduler's default gain smoothing */
    for (int i = 0; i < N; i++) {
        double x = uniform(-2.0, 0.0); /* exp(-Ts / tau) */
        put("exp", x, EXP(x));
    }
    for (int i = 0; i < N; i++) {
        double x = uniform(-3.2, 3.2); /* joint angles */
        put("sin", x, SIN(x));
        put("cos", x, COS(x));
    }
    for (int i = 0; i < N; i++) {
        double x = EXP(uniform(-12.0, 6.0)); /* an error norm */
        put("pow", x, POW(x, -0.2));
    }
    printf("end\n");
    for (;;) {
    }
}
