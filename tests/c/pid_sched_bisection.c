/* pid_sched_bisection.c - the static inverse's slope-zero bisection (pid_sched.c, included:
 * its static functions) against the plain 64-step bisection it replaces, written again
 * here: over random statics near and far from the controller's, both branch directions,
 * limits v both random and round (12 V, the default, and others whose grid v j / 2^K is
 * exact, where the halvings before the window are skipped), every result must be the same
 * double. Prints the count, how many took the window and how many the jump.
 *   pid_sched_bisection N SEED */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pid_sched.c"

static double plain(const double *m, double a, double b) {
    for (int it = 0; it < 64; it++) {
        double c = 0.5 * (a + b);
        if (slope(m, c) < 0.0) a = c;
        else b = c;
    }
    return a;
}

static unsigned long long rng = 88172645463325252ull;
static double uniform(void) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

int main(int argc, char **argv) {
    static const double round_v[] = {12.0, 6.0, 24.0, 10.0, 9.0, 12.5, 5.0, 11.75, 3.0};
    long n = argc > 1 ? atol(argv[1]) : 100000, windowed = 0, dead = 0, jumped = 0;
    rng ^= argc > 2 ? strtoull(argv[2], NULL, 10) : 0;
    for (long k = 0; k < n; k++) {
        double m[6] = {0, 0, 0, 0, 0, 0}, lo, hi, v = 1.0 + 11.0 * uniform(), ja, jb;
        int exact;
        if (k % 2 == 0) v = round_v[(k / 2) % (sizeof round_v / sizeof round_v[0])];
        /* a slope r1 + 2 r2 u + 3 r3 u^2 with a dead zone (r1 > 0) and negative outer
         * slopes (r3 < 0), scaled over decades; some with r2 = 0 or r3 = 0 */
        m[3] = pow(10.0, -3.0 + 4.0 * uniform());
        m[4] = (uniform() - 0.5) * pow(10.0, -3.0 + 3.0 * uniform());
        m[5] = -pow(10.0, -4.0 + 3.0 * uniform());
        if (k % 97 == 0) m[4] = 0.0;
        if (k % 89 == 0) m[5] = 0.0, m[4] = -fabs(m[4]) - 1e-3;
        if (k % 7 == 0) m[3] = 3.0 * m[5] * v * v * (uniform() - 1.0) * -1.0 * (uniform() < 0.5 ? 1e-9 : 1.0);
        if (!(slope(m, 0.0) >= 0.0)) continue;
        dead++;
        for (int side = 0; side < 2; side++) {
            double a = side ? v : -v, got = slope_zero(m, a, 0.0), want = plain(m, a, 0.0);
            if (slope_window(m, a, 0.0, &lo, &hi)) {
                windowed++;
                jumped += grid_jump(a, lo, hi, &ja, &jb, &exact) > 0;
            }
            if (memcmp(&got, &want, sizeof got) != 0) {
                printf("DIFFERS m = %.17g %.17g %.17g, a = %.17g: %.17g, plain %.17g\n", m[3], m[4],
                       m[5], a, got, want);
                return 1;
            }
        }
    }
    printf("pid_sched_bisection: %ld statics with a dead zone, %ld branches, %ld by the window, "
           "%ld by the jump, all equal\n", dead, 2 * dead, windowed, jumped);
    return 0;
}
