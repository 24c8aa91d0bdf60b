/* pid23.c - see pid23.h */
#include "pid23.h"
#include "vsa_math.h"

#include <math.h>

void pid_reset(PidState *s) {
    s->integ = 0.0;
    s->deriv = 0.0;
    s->e_prev = 0.0;
}

double pid_sample(const PidState *s, const PidGains *g, double e, double Ts, PidAntiWindup aw,
                  double v_max, PidState *next) {
    return pid_sample_range(s, g, e, Ts, aw, -v_max, v_max, next);
}

double pid_sample_range(const PidState *s, const PidGains *g, double e, double Ts, PidAntiWindup aw,
                        double lo, double hi, PidState *next) {
    double a = g->N * Ts * 0.5;
    double dI = g->I * (Ts * 0.5) * (e + s->e_prev);
    double integ = s->integ + dI;
    double deriv = ((1.0 - a) * s->deriv + g->D * g->N * (e - s->e_prev)) / (1.0 + a);
    double u = g->P * e + integ + deriv;
    if (aw == PID_AW_CLAMP && ((u > hi && dI > 0.0) || (u < lo && dI < 0.0))) {
        integ = s->integ;
        u = g->P * e + integ + deriv;
    }
    next->integ = integ;
    next->deriv = deriv;
    next->e_prev = e;
    return u;
}

double lp_alpha(double tau, double Ts) { return tau > 0.0 ? vsa_exp(-Ts / tau) : 0.0; }

void lp_alpha_cache_init(LpAlphaCache *m) {
    m->tau = -1.0; /* lp_alpha(-1, -1) is 0: a valid entry, no NaN in the state */
    m->Ts = -1.0;
    m->alpha = 0.0;
}

double lp_alpha_cached(LpAlphaCache *m, double tau, double Ts) {
    if (!(m->tau == tau && m->Ts == Ts)) {
        m->tau = tau;
        m->Ts = Ts;
        m->alpha = lp_alpha(tau, Ts);
    }
    return m->alpha;
}

double lp_step(double y_prev, double x, double alpha) {
    if (alpha == 0.0) return x;
    return y_prev + (1.0 - alpha) * (x - y_prev);
}
