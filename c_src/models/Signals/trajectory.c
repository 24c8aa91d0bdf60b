#include <math.h>

#include "trajectory.h"
#include "vsa_math.h"

static const double TWO_PI = 6.283185307179586;
#define HARMONIC_WEIGHT (1.0 / 9.0) /* ramped_harmonic: sin(w t) + sin(3 w t) / 9 */

/* d^k/dtau^k sin(w tau) = w^k sin(w tau + k pi/2): sin, cos, -sin, -cos, sin */
static void sine_derivatives(double w, double tau, double d[5]) {
    double sn = vsa_sin(w * tau), cs = vsa_cos(w * tau), wk = 1.0;
    for (int k = 0; k < 5; k++, wk *= w) d[k] = wk * (k % 2 ? cs : sn) * (k % 4 < 2 ? 1.0 : -1.0);
}

void smoothstep9(double x, double d[5]) {
    static const double c[10] = {0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
    for (int k = 0; k < 5; k++) d[k] = 0.0;
    if (x <= 0.0) return;
    if (x >= 1.0) {
        d[0] = 1.0;
        return;
    }
    for (int k = 0; k < 5; k++) {
        double sum = 0.0;
        for (int n = 9; n >= k; n--) {
            double falling = 1.0; /* n! / (n-k)! */
            for (int j = 0; j < k; j++) falling *= (double)(n - j);
            sum = sum * x + c[n] * falling;
        }
        d[k] = sum;
    }
}

void trajectory_eval(const TrajectorySpec *s, double t, double d[5]) {
    static const double binom[5][5] = {
        {1, 0, 0, 0, 0}, {1, 1, 0, 0, 0}, {1, 2, 1, 0, 0}, {1, 3, 3, 1, 0}, {1, 4, 6, 4, 1}};
    double tau = t - s->delay;
    double w = TWO_PI / s->period;
    double sine[5], ramp[5];
    sine_derivatives(w, tau, sine);
    if (s->kind == TRAJ_RAMPED_HARMONIC) {
        double third[5];
        sine_derivatives(3.0 * w, tau, third);
        for (int k = 0; k < 5; k++) sine[k] += HARMONIC_WEIGHT * third[k];
    }
    if (s->kind == TRAJ_SMOOTHSTEP || s->kind == TRAJ_RAMPED_SINE ||
        s->kind == TRAJ_RAMPED_HARMONIC) {
        smoothstep9(tau / s->ramp, ramp);
        double rk = 1.0;
        for (int k = 1; k < 5; k++) ramp[k] /= (rk *= s->ramp);
    }
    for (int k = 0; k < 5; k++) {
        double v = 0.0;
        switch (s->kind) {
        case TRAJ_SINE: v = sine[k]; break;
        case TRAJ_SMOOTHSTEP: v = ramp[k]; break;
        case TRAJ_RAMPED_SINE:
        case TRAJ_RAMPED_HARMONIC:
            for (int j = 0; j <= k; j++) v += binom[k][j] * ramp[j] * sine[k - j];
            break;
        default: v = 0.0; break;
        }
        d[k] = s->amplitude * v + (k == 0 ? s->offset : 0.0);
    }
}
