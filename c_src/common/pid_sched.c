/* pid_sched.c - see pid_sched.h */
#include "pid_sched.h"

#include <math.h>

#include "avsa_map.h"

double sched_dv(double theta_ref_deg, double stiffness_ref) {
    return avsa_dv_from_stiffness(theta_ref_deg > 0.0 ? AVSA_CW : AVSA_CCW, stiffness_ref);
}

/* the configured map: eq. (4), or the identified one, same branch rule */
static double config_dv(const SchedConfig *c, double theta_ref_deg, double stiffness_ref) {
    if (!c->has_map) return sched_dv(theta_ref_deg, stiffness_ref);
    return avsa_cubic(c->dv_map[theta_ref_deg > 0.0 ? 0 : 1], stiffness_ref);
}

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static int ls_index(double dV) { return avsa_schedule(AVSA_SCHEDULE_NEAREST, dV).lo; }

/* A_r: |theta_ref|, or its envelope: max(|theta_ref|, the last A_r decayed over one sample).
 * The decay 1/(amp_tau s) is discretised by the trapezoidal rule, (2 tau - Ts)/(2 tau + Ts)
 * per sample: no libm call, so the firmware build gives the same bits as the host's. */
static double amplitude(const SchedConfig *c, double amp_prev, double theta_ref_deg) {
    double a = fabs(theta_ref_deg), held;
    if (!(c->amp_tau > 0.0)) return a;
    held = amp_prev * (2.0 * c->amp_tau - c->Ts) / (2.0 * c->amp_tau + c->Ts);
    return held > a ? held : a;
}

void sched_init(const SchedConfig *c, SchedState *s, double theta_ref_deg, double stiffness_ref) {
    int i;
    double dV = clamp(config_dv(c, theta_ref_deg, stiffness_ref), 0.0, c->v_max);
    for (i = 0; i < AVSA_NMODELS; i++) pid_reset(&s->pid[i]);
    s->amp = fabs(theta_ref_deg);
    lp_alpha_cache_init(&s->gain_alpha);
    lp_alpha_cache_init(&s->switch_alpha);
    s->g = gain_table_lookup(&c->table, dV, s->amp);
    s->active = ls_index(dV);
    s->u_prev = 0.0;
    s->soft = false;
    s->u_soft = 0.0;
}

static PidGains smooth(const PidGains *prev, const PidGains *target, double alpha) {
    PidGains g;
    g.P = lp_step(prev->P, target->P, alpha);
    g.I = lp_step(prev->I, target->I, alpha);
    g.D = lp_step(prev->D, target->D, alpha);
    g.N = lp_step(prev->N, target->N, alpha);
    return g;
}

static double gaham(const SchedConfig *c, const SchedState *s, double theta_ref_deg, double dV,
                    double e, SchedOut *out, SchedState *next) {
    PidGains target;
    next->amp = amplitude(c, s->amp, theta_ref_deg);
    target = gain_table_lookup(&c->table, dV, next->amp);
    next->g = smooth(&s->g, &target, lp_alpha_cached(&next->gain_alpha, c->gain_tau, c->Ts));
    out->A_r = next->amp;
    out->g = next->g;
    out->active = 0;
    out->soft = false;
    return pid_sample(&s->pid[0], &next->g, e, c->Ts, c->aw, c->v_max, &next->pid[0]);
}

static double ls(const SchedConfig *c, const SchedState *s, double dV, double e, SchedOut *out,
                 SchedState *next) {
    double u_pid[AVSA_NMODELS], u_soft = s->u_soft, u;
    int i, k = ls_index(dV);
    bool soft = s->soft;
    for (i = 0; i < AVSA_NMODELS; i++)
        u_pid[i] = pid_sample(&s->pid[i], &c->ls[i], e, c->Ts, c->aw, c->v_max, &next->pid[i]);
    if (c->soft_mode == SCHED_SOFT_BUMPLESS) {
        /* only the jump of the switch decays through eq. 22; the new PID acts at once */
        if (k != s->active) {
            soft = true;
            u_soft = s->u_prev - u_pid[k];
        }
        if (soft) {
            u_soft *= lp_alpha_cached(&next->switch_alpha, 1.0 / c->switch_pole, c->Ts);
            if (fabs(u_soft) < c->switch_tol) soft = false;
        }
        u = soft ? u_pid[k] + u_soft : u_pid[k];
    } else {
        if (k != s->active) { /* a switch: eq. 22 starts from the last output */
            soft = true;
            u_soft = s->u_prev;
        }
        if (soft) {
            u_soft = lp_step(u_soft, u_pid[k],
                             lp_alpha_cached(&next->switch_alpha, 1.0 / c->switch_pole, c->Ts));
            if (fabs(u_soft - u_pid[k]) < c->switch_tol) soft = false;
        }
        u = soft ? u_soft : u_pid[k];
    }
    next->active = k;
    next->soft = soft;
    next->u_soft = soft ? u_soft : 0.0;
    out->g = c->ls[k];
    out->active = k + 1;
    out->soft = soft;
    return u;
}

void sched_sample(const SchedConfig *c, const SchedState *s, double theta_ref_deg,
                  double stiffness_ref, double theta_deg, SchedOut *out, SchedState *next) {
    double e = theta_ref_deg - theta_deg;
    double dV = clamp(config_dv(c, theta_ref_deg, stiffness_ref), 0.0, c->v_max);
    SchedState n = *s;
    out->dV = dV;
    out->A_r = fabs(theta_ref_deg); /* GAHAM: its envelope (gaham) */
    out->u_raw = c->mode == SCHED_SWITCHING ? ls(c, s, dV, e, out, &n)
                                            : gaham(c, s, theta_ref_deg, dV, e, out, &n);
    n.u_prev = out->u_raw;
    avsa_split(out->u_raw, dV, c->v_max, &out->V1, &out->V2);
    out->u = clamp(out->u_raw, -c->v_max, c->v_max);
    *next = n;
}
