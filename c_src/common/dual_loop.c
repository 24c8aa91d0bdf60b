/* dual_loop.c - the DualLoopController's sample (dual_loop.h). */
#include <math.h>

#include "dual_loop.h"

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* x less its dead band: 0 inside +-band, continuous at its edges */
static double beyond(double x, double band) { return x - clamp(x, -band, band); }

double dual_loop_estimate(const DualLoopConfig *c, double m1, double m2, double theta) {
    double th = theta + 0.5 * c->count;
    double s1 = m1 + 0.5 * c->motor_count + c->rho * th;
    double s2 = -(m2 + 0.5 * c->motor_count) - c->rho * th;
    /* below the quadratic's vertex a tendon is going slack: its spring's share is not
     * rising again there, it stays at the least the map gives */
    if (c->k[2] > 0.0) {
        double v = -c->k[1] / (2.0 * c->k[2]);
        if (s1 < v) s1 = v;
        if (s2 < v) s2 = v;
    }
    return c->k[0] + c->k[1] * (s1 + s2) + c->k[2] * (s1 * s1 + s2 * s2);
}

/* The pre-deflection sum x = s1 + s2 at balance (s1 = s2) where the map gives S:
 * k0 + k1 x + k2 x^2 / 2 = S, the rising root. */
static double sigma_at(const DualLoopConfig *c, double S) {
    double a = 0.5 * c->k[2], b = c->k[1], cc = c->k[0] - S;
    if (a == 0.0) return -cc / b;
    return (-b + sqrt(b * b - 4.0 * a * cc)) / (2.0 * a);
}

int dual_loop_check(const DualLoopConfig *c) {
    double lo, hi, disc_lo;
    if (!(c->S_min < c->S_max) || !(c->k[1] != 0.0 || c->k[2] != 0.0)) return -1;
    disc_lo = c->k[1] * c->k[1] - 2.0 * c->k[2] * (c->k[0] - c->S_min);
    if (!(disc_lo >= 0.0)) return -1;
    lo = sigma_at(c, c->S_min);
    hi = sigma_at(c, c->S_max);
    /* the slope at balance dS/dx = k1 + k2 x must stay positive over the range */
    if (!(c->k[1] + c->k[2] * lo > 0.0) || !(c->k[1] + c->k[2] * hi > 0.0)) return -1;
    return 0;
}

void dual_loop_init(DualLoopState *s) {
    s->theta_ref_prev = 0.0;
    s->has_prev = 0;
    s->last_dir[0] = s->last_dir[1] = 0;
}

/* The voltage that turns motor i at w rad/s (common frame) past its breakaway; 0 holds
 * it (the worm locks). wind_dir: the direction in which motor i winds its tendon. */
static double motor_volts(const DualLoopConfig *c, int i, int wind_dir, double w, double S,
                          int last_dir) {
    double s, B;
    /* slower than w_min: not worth breaking the worm loose (and a sign that flips with
     * the last digits of a converging reference would make the motor chatter); against
     * the motor's last direction only a demand beyond w_reverse turns it round (the
     * position error jumps by whole encoder counts, K_theta times a count each) */
    if (fabs(w) < c->w_min) return 0.0;
    s = w > 0.0 ? 1.0 : -1.0;
    if ((int)s == -last_dir && fabs(w) < c->w_reverse) return 0.0;
    B = (int)s == wind_dir ? c->B_wind[i] + c->G_wind[i] * S : c->B_pay[i];
    return s * fmin(B + c->kv * fabs(w), c->V_limit);
}

/* The position keeps its share of the motors: the differential speed is cut to what each
 * motor can add at V_limit on top of the common speed (a saturated pair of motors would
 * otherwise let the stronger one turn the link while the tension changes). */
static double position_first(const DualLoopConfig *c, double w_c, double w_d, double S) {
    double cap[2], lo, hi;
    int i;
    for (i = 0; i < 2; i++) {
        double B = fmax(c->B_wind[i] + c->G_wind[i] * S, c->B_pay[i]);
        cap[i] = fmax((c->V_limit - B) / c->kv, 0.0);
    }
    /* motor 1 turns at w_c + w_d, motor 2 at w_c - w_d */
    lo = fmax(-cap[0] - w_c, w_c - cap[1]);
    hi = fmin(cap[0] - w_c, w_c + cap[1]);
    if (lo > hi) return 0.0;
    return clamp(w_d, lo, hi);
}

void dual_loop_sample(const DualLoopConfig *c, const DualLoopState *s, double theta_ref,
                      double S_ref, double theta, double m1, double m2, DualLoopOut *out,
                      DualLoopState *next) {
    double S_r, S_use, e_sig, w_d, w_c, rate;
    int i;
    out->status = 0;
    out->S_hat = dual_loop_estimate(c, m1, m2, theta);
    if (!(out->S_hat >= c->S_min && out->S_hat <= c->S_max))
        out->status |= DL_STATUS_ESTIMATE_OUTSIDE;
    S_r = clamp(S_ref, c->Sr_min, c->Sr_max);
    if (S_r != S_ref) out->status |= DL_STATUS_REF_SATURATED;
    S_use = clamp(out->S_hat, c->S_min, c->S_max);
    /* stiffness loop: the error in pre-deflection units, through the map's slope */
    e_sig = (S_r - S_use) / (c->k[1] + c->k[2] * sigma_at(c, S_use));
    w_d = 0.5 * c->K_sigma * beyond(e_sig, c->band_sigma * c->motor_count);
    /* position loop: both motors CCW (+) turn the link CCW (theta falls) */
    out->theta_error = theta_ref - (theta + 0.5 * c->count);
    rate = s->has_prev ? (theta_ref - s->theta_ref_prev) / c->Ts : 0.0;
    w_c = -c->rho * (c->K_theta * beyond(out->theta_error, c->band_theta * c->count) +
                     c->feedforward * rate);
    w_d = position_first(c, w_c, w_d, S_use);
    out->drive[0] = motor_volts(c, 0, +1, w_c + w_d, S_use, s->last_dir[0]);
    out->drive[1] = motor_volts(c, 1, -1, w_c - w_d, S_use, s->last_dir[1]);
    for (i = 0; i < 2; i++)
        next->last_dir[i] = out->drive[i] > 0.0 ? 1 : (out->drive[i] < 0.0 ? -1 : s->last_dir[i]);
    next->theta_ref_prev = theta_ref;
    next->has_prev = 1;
}
