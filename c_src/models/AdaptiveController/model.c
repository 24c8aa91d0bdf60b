/* model.c - AdaptiveController: the five hooks of glue/fmu_model.h over
 * adaptive_core (the law and the estimator) and common/rk45 (the estimator's
 * integration over a communication step, inputs held). */
#include <math.h>
#include <string.h>

#include "adaptive_sampled.h"
#include "fmu_model.h"
#include "rk45.h"

#define MAX_ENVELOPE_MESSAGES 20

static AcParams params_of(const FmuVars *v) {
    AcParams p;
    const double poles[4] = {v->pole1, v->pole2, v->pole3, v->pole4};
    memset(&p, 0, sizeof p);
    p.M = v->M;
    p.B = v->B;
    p.m = v->m;
    p.g = v->g;
    p.L = v->L;
    const double fp[4] = {v->filter_pole, v->filter_pole, v->filter_pole, v->filter_pole};
    /* the estimator's error filter: the law's poles, or its own (sampled laws only: their gains
     * are Kd, so the filter need not match them, the law residual accounts for the difference) */
    ac_coeffs_from_poles(v->filter_pole > 0.0 && v->sampling != Sampling_continuous ? fp : poles,
                         p.a);
    p.estimator = v->estimator == Estimator_polynomial ? AC_POLYNOMIAL : AC_SCALAR;
    p.n = p.estimator == AC_POLYNOMIAL ? (int)v->n_coef : 1;
    p.law = v->law == AdaptationLaw_least_squares  ? AC_LEAST_SQUARES
            : v->law == AdaptationLaw_unnormalized ? AC_UNNORMALIZED
                                                   : AC_NORMALIZED;
    p.error_signal = v->error_signal == ErrorSignal_tracking ? AC_TRACKING : AC_AUGMENTED;
    p.gamma = v->gamma;
    p.phi_scale = v->phi_scale;
    p.K_min = v->K_min;
    p.K_max = v->K_max;
    return p;
}

static AcInputs inputs_of(const FmuVars *v) {
    AcInputs in = {v->q,      v->qd,    v->theta,
                   v->thetad, v->tau_e, {v->yd, v->yd_d1, v->yd_d2, v->yd_d3, v->yd_d4}};
    return in;
}

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    const char *names[] = {"M",     "B",           "pole1",     "pole2", "pole3",
                           "pole4", "K_min",       "phi_scale", "ls_P0", "rtol",
                           "atol",  "sample_time", "tau_max",   "e_max"};
    const double values[] = {v->M,     v->B,           v->pole1,     v->pole2, v->pole3,
                             v->pole4, v->K_min,       v->phi_scale, v->ls_P0, v->rtol,
                             v->atol,  v->sample_time, v->tau_max,   v->e_max};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++)
        if (fmu_check_positive(fi, names[i], values[i])) return FMU_ERROR;
    if (!(v->K_hat0 >= v->K_min)) {
        fmu_error(fi,
                  "parameter 'K_hat0' = %g is below 'K_min' = %g: start the estimate at or "
                  "above the floor",
                  v->K_hat0, v->K_min);
        return FMU_ERROR;
    }
    if (v->delay_steps > 0 && v->sampling != Sampling_one_step_ahead) {
        fmu_error(fi,
                  "parameter 'delay_steps' = %d needs sampling = one_step_ahead (only that "
                  "law predicts across a latency); set delay_steps = 0 or change 'sampling'",
                  (int)v->delay_steps);
        return FMU_ERROR;
    }
    if (v->estimator_integrator == EstimatorIntegrator_exact_linear &&
        v->error_signal != ErrorSignal_augmented) {
        fmu_error(fi, "parameter 'estimator_integrator' = exact_linear needs error_signal = "
                      "augmented (it solves the augmented error's update law); use rk45 for "
                      "error_signal = tracking");
        return FMU_ERROR;
    }
    if (!(v->K_max > v->K_min) || !(v->K_hat0 <= v->K_max)) {
        fmu_error(fi,
                  "parameter 'K_max' = %g must be above 'K_min' = %g and at or above "
                  "'K_hat0' = %g",
                  v->K_max, v->K_min, v->K_hat0);
        return FMU_ERROR;
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)t0;
    AcParams p = params_of(&m->v);
    ac_init(&p, m->v.K_hat0, m->v.ls_P0, m->s.z);
    m->s.h_next = 0.0;
    m->s.warned_floor = 0;
    memset(&m->s.foh, 0, sizeof m->s.foh);
    if (m->v.estimator_integrator == EstimatorIntegrator_exact_linear &&
        ac_foh_prepare(p.a, 0.5 * m->v.sample_time / (double)m->v.estimator_substeps, &m->s.foh) !=
            0) {
        fmu_error(fi, "the estimator filter's transition over sample_time / estimator_substeps "
                      "could not be computed; check pole1..pole4, filter_pole and sample_time");
        return FMU_ERROR;
    }
    const double poles[4] = {m->v.pole1, m->v.pole2, m->v.pole3, m->v.pole4};
    ac_discrete_gains(poles, m->v.sample_time, m->s.Kd);
    m->s.u_hold = m->s.u_demand = 0.0;
    m->s.have_u = m->s.outside = m->s.warnings = m->s.warned_h = m->s.have_prev = m->s.fallback = 0;
    m->s.have_det = m->s.det_n = m->s.sequential = 0;
    m->s.det_sum[0] = m->s.det_sum[1] = 0.0;
    return FMU_OK;
}

static FmuStatus finite_inputs(FmuInstance *fi, const FmuVars *v) {
    const char *names[10] = {"q",  "qd",    "theta", "thetad", "tau_e",
                             "yd", "yd_d1", "yd_d2", "yd_d3",  "yd_d4"};
    const double vals[10] = {v->q,  v->qd,    v->theta, v->thetad, v->tau_e,
                             v->yd, v->yd_d1, v->yd_d2, v->yd_d3,  v->yd_d4};
    for (int i = 0; i < 10; i++) {
        if (!isfinite(vals[i])) {
            fmu_error(fi,
                      "input '%s' = %g: a measurement or reference must be finite; check the "
                      "connection that feeds it",
                      names[i], vals[i]);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

/* Whether the fallback acts at tracking error e: on beyond e_max, off again below e_max / 2. */
static int fallback_on(const FmuModel *m, double e) {
    const FmuVars *v = &m->v;
    if (!(v->fallback_damping > 0.0)) return 0;
    return m->s.fallback ? !(fabs(e) < 0.5 * v->e_max) : !(fabs(e) <= v->e_max);
}

/* The torque at the inputs now (continuous or discrete gains, or the fallback's motor
 * damping), before and after the limit. */
static void torque_now(const FmuModel *m, const AcParams *p, const AcChain *c, double yd4,
                       double *demand, double *u) {
    double cont[4] = {p->a[3], p->a[2], p->a[1], p->a[0]};
    const double *gains = m->v.sampling == Sampling_continuous ? cont : m->s.Kd;
    double lim = m->v.tau_max;
    *demand =
        fallback_on(m, c->E[0]) ? -m->v.fallback_damping * c->thetad : ac_torque(p, c, gains, yd4);
    if (!isfinite(*demand)) *demand = 0.0; /* a non-finite prediction: no torque, not NaN */
    *u = *demand > lim ? lim : (*demand < -lim ? -lim : *demand);
}

/* The torque acting from the current time on: held from the last step (one_step_ahead) or
 * computed from the inputs now. */
static void applied_torque(const FmuModel *m, const AcParams *p, const AcChain *c, double yd4,
                           double *demand, double *u) {
    if (m->v.sampling == Sampling_one_step_ahead && m->s.have_u && !m->s.sequential) {
        *demand = m->s.u_demand;
        *u = m->s.u_hold;
    } else {
        torque_now(m, p, c, yd4, demand, u);
    }
}

/* The torque given out: applied_torque, except that a torque computed from a sample is
 * held until the next sample arrives. After a step, before the master sets new inputs,
 * it is the torque the step held (and its estimator assumed), not the law re-evaluated
 * with the new estimate: a master that applies it to that same step (sequential
 * Gauss-Seidel) gets what the controller accounted for. */
static void output_torque(const FmuModel *m, const AcParams *p, const AcChain *c,
                          const AcInputs *in, double *demand, double *u) {
    int predicted = m->v.sampling == Sampling_one_step_ahead && !m->s.sequential;
    if (!predicted && m->s.have_det && memcmp(in, &m->s.det_in, sizeof *in) == 0) {
        *demand = m->s.u_step_demand;
        *u = m->s.u_step;
    } else {
        applied_torque(m, p, c, in->yd[4], demand, u);
    }
}

typedef struct {
    int saturated, big_error, K_out;
} Envelope;

static Envelope envelope_of(const FmuVars *v, const AcParams *p, const AcChain *c, double demand) {
    Envelope env = {fabs(demand) > v->tau_max, !(fabs(c->E[0]) <= v->e_max),
                    c->floored || c->K_raw > p->K_max};
    return env;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    (void)t;
    if (finite_inputs(fi, v)) return FMU_ERROR;
    AcParams p = params_of(v);
    AcInputs in = inputs_of(v);
    AcChain ch;
    double c[AC_MAXP], demand, u;
    ac_chain(&p, m->s.z, &in, &ch);
    output_torque(m, &p, &ch, &in, &demand, &u);
    ac_coefficients(&p, m->s.z, c);
    Envelope env = envelope_of(v, &p, &ch, demand);
    v->tau = u;
    v->tau_demand = demand;
    v->tau_saturated = env.saturated != 0;
    v->adaptation_frozen = (env.saturated || env.big_error || fallback_on(m, ch.E[0])) != 0;
    v->envelope_warning = (env.saturated || env.big_error || env.K_out) != 0;
    v->fallback_active = fallback_on(m, ch.E[0]) != 0;
    v->e = ch.E[0];
    v->K_hat = ch.K_hat;
    v->K_floored = ch.floored != 0;
    v->c0_hat = c[0];
    v->c1_hat = c[1];
    v->c2_hat = c[2];
    v->c3_hat = c[3];
    double e1 = p.a[3] * ch.E[0] - m->s.z[AC_ETA] - m->s.z[AC_ZETA];
    for (int i = 0; i < p.n; i++) e1 += m->s.z[AC_TH + i] * m->s.z[AC_XI(i)];
    v->e_aug = e1;
    return FMU_OK;
}

/* Log the loop's entry into the region outside its envelope, with the reasons. */
static FmuStatus report_envelope(FmuInstance *fi, FmuModel *m, double t, const Envelope *env,
                                 const AcChain *ch, double demand) {
    int outside = env->saturated || env->big_error || env->K_out;
    int entered = outside && !m->s.outside;
    m->s.outside = outside;
    if (!entered) return FMU_OK;
    if (m->s.warnings++ >= MAX_ENVELOPE_MESSAGES) return FMU_WARNING;
    const FmuVars *v = &m->v;
    fmu_warning(fi,
                "t = %.9g s: the loop left its envelope:%s%s%s (tau_demand = %g N.m, tau_max = "
                "%g; e = %g rad, e_max = %g; K_hat = %g N.m/rad in [%g, %g]). The torque is "
                "limited and the estimate held until it is back; a slower or smaller "
                "trajectory, or a shorter step, keeps the loop inside%s",
                t, env->saturated ? " torque saturated," : "",
                env->big_error ? " tracking error beyond e_max," : "",
                env->K_out ? " stiffness estimate outside [K_min, K_max]," : "", demand, v->tau_max,
                ch->E[0], v->e_max, ch->K_raw, v->K_min, v->K_max,
                m->s.warnings == MAX_ENVELOPE_MESSAGES ? " (further entries not logged)" : "");
    return FMU_WARNING;
}

/* Detection of the master's order (one_step_ahead, delay_steps = 0). The torque given
 * after the step from t_k-1 is meant for [t_k, t_k+1]; a sequential Gauss-Seidel master
 * applies it to the plant's step that ends at the measurement of this step instead. The
 * controller's model predicts that measurement from the last one under both torques; the
 * one that explains the measurements, summed over the steps where they differ, tells the
 * order. Decided after DET_MIN such steps, looked at for DET_MAX steps at most. */
#define DET_MIN 1
#define DET_MAX 50
#define DET_RATIO 25.0 /* the other torque's squared residuals must be this many times larger */

static double residual(const AcInputs *a, const AcInputs *b, double h) {
    double dq = (a->q - b->q) / h, dt = (a->theta - b->theta) / h;
    double dqd = a->qd - b->qd, dtd = a->thetad - b->thetad;
    return dq * dq + dt * dt + dqd * dqd + dtd * dtd;
}

static int detect_sequential(FmuModel *m, const AcParams *p, const AcInputs *now, double u_after,
                             double h) {
    double u_before = m->s.u_sent[0];
    if (!(fabs(u_after - u_before) > 1e-9 * (1.0 + fabs(u_before)))) return 0;
    AcInputs pa, pb;
    int sub = (int)m->v.predict_substeps;
    ac_predict(p, m->s.z, &m->s.det_in, u_before, h, sub, &pa);
    ac_predict(p, m->s.z, &m->s.det_in, u_after, h, sub, &pb);
    m->s.det_sum[0] += residual(&pa, now, h);
    m->s.det_sum[1] += residual(&pb, now, h);
    m->s.det_n++;
    return m->s.det_n >= DET_MIN && m->s.det_sum[1] * DET_RATIO < m->s.det_sum[0];
}

/* What a step changes before it may fail: a discarded step leaves the state as it was at
 * its start (the detection may have restarted the estimate). */
typedef struct {
    double z[AC_NZ], prev_u, det_sum[2];
    int det_n, sequential, outside, warnings;
} StepStart;

static StepStart step_start(const FmuModel *m) {
    StepStart s0;
    memcpy(s0.z, m->s.z, sizeof s0.z);
    s0.prev_u = m->s.prev_u;
    s0.det_sum[0] = m->s.det_sum[0];
    s0.det_sum[1] = m->s.det_sum[1];
    s0.det_n = m->s.det_n;
    s0.sequential = m->s.sequential;
    s0.outside = m->s.outside;
    s0.warnings = m->s.warnings;
    return s0;
}

static void restore_step_start(FmuModel *m, const StepStart *s0) {
    memcpy(m->s.z, s0->z, sizeof m->s.z);
    m->s.prev_u = s0->prev_u;
    m->s.det_sum[0] = s0->det_sum[0];
    m->s.det_sum[1] = s0->det_sum[1];
    m->s.det_n = s0->det_n;
    m->s.sequential = s0->sequential;
    m->s.outside = s0->outside;
    m->s.warnings = s0->warnings;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    const FmuVars *v = &m->v;
    if (finite_inputs(fi, v)) return FMU_ERROR;
    AcParams p = params_of(v);
    AcInputs now = inputs_of(v);
    AcChain ch;
    FmuStatus status = FMU_OK;
    double demand, u;
    int detecting = v->sampling == Sampling_one_step_ahead && v->delay_steps == 0 &&
                    !m->s.sequential && m->s.have_det && m->s.det_n < DET_MAX;
    ac_chain(&p, m->s.z, &now, &ch);
    applied_torque(m, &p, &ch, now.yd[4], &demand, &u);
    StepStart s0 = step_start(m); /* restored if the step fails: a retry detects the same */
    double u_last = m->s.prev_u; /* the torque that drove the plant to this measurement */
    if (detecting && detect_sequential(m, &p, &now, u, h)) {
        m->s.sequential = 1;
        u_last = u;
        status = FMU_WARNING;
        fmu_warning(fi,
                    "t = %.9g s: the torque given after each step drives the plant over that "
                    "same step (a sequential Gauss-Seidel master, the controller stepped "
                    "before or after the plant): sampling = one_step_ahead computes the "
                    "torque for the next interval, so from now on the torque is the discrete "
                    "law on the inputs of each instant (zero latency); a Jacobi or "
                    "FMI-consistent master keeps the prediction (reported once)",
                    t);
        /* what the estimate learnt so far came from torques that did not act when it
         * assumed: its parameters (and LS covariance) start again, the filters go on */
        double z0[AC_NZ];
        ac_init(&p, v->K_hat0, v->ls_P0, z0);
        memcpy(m->s.z + AC_TH, z0 + AC_TH, (AC_ZETA - AC_TH) * sizeof z0[0]);
        ac_chain(&p, m->s.z, &now, &ch);
        applied_torque(m, &p, &ch, now.yd[4], &demand, &u);
        m->s.prev_u = u_last;
    }
    int ahead = v->sampling == Sampling_one_step_ahead && !m->s.sequential;
    int d = ahead ? (int)v->delay_steps : 0;
    /* one_step_ahead: torques sent and trajectory at t_k, ..., t_k-d (index 0 = now) */
    double u_sent[MAX_DELAY_STEPS + 1], yd_sent[MAX_DELAY_STEPS + 1][5];
    for (int i = MAX_DELAY_STEPS; i >= 1; i--) {
        u_sent[i] = m->s.have_u ? m->s.u_sent[i - 1] : u;
        memcpy(yd_sent[i], m->s.have_u ? m->s.yd_sent[i - 1] : now.yd, sizeof yd_sent[i]);
    }
    u_sent[0] = u;
    memcpy(yd_sent[0], now.yd, sizeof yd_sent[0]);
    /* the measurement is of t_k-d: judge and adapt on the trajectory and torque of then */
    AcInputs in = now;
    if (d > 0) {
        memcpy(in.yd, yd_sent[d], sizeof in.yd);
        ac_chain(&p, m->s.z, &in, &ch);
        u = u_sent[d];
    }
    if (ch.floored && !m->s.warned_floor) {
        m->s.warned_floor = 1;
        status = FMU_WARNING;
        fmu_warning(fi,
                    "t = %.9g s: the stiffness estimate fell below K_min = %g N.m/rad at phi = "
                    "%g rad; the law uses K_min (reported once)",
                    t, p.K_min, in.q - in.theta);
    }
    if (v->sampling != Sampling_continuous && !m->s.warned_h &&
        fabs(h - v->sample_time) > 1e-6 * v->sample_time) {
        m->s.warned_h = 1;
        status = FMU_WARNING;
        fmu_warning(fi,
                    "t = %.9g s: communication step %g s differs from sample_time = %g s the "
                    "discrete gains are designed for; set sample_time to the step (reported "
                    "once)",
                    t, h, v->sample_time);
    }
    Envelope env = envelope_of(v, &p, &ch, demand);
    if (report_envelope(fi, m, t, &env, &ch, demand) > status) status = FMU_WARNING;
    int fb = fallback_on(m, ch.E[0]);
    if (fb != m->s.fallback && m->s.warnings <= MAX_ENVELOPE_MESSAGES) {
        if (fb)
            fmu_warning(fi,
                        "t = %.9g s: |e| = %g rad > e_max = %g: the law is replaced by motor "
                        "damping (fallback_damping = %g N.m.s/rad) until |e| < e_max / 2; the "
                        "arm comes to rest instead of being driven at the torque limit",
                        t, fabs(ch.E[0]), v->e_max, v->fallback_damping);
        else
            fmu_event(fi, "t = %.9g s: |e| = %g rad < e_max / 2: the law is back", t,
                      fabs(ch.E[0]));
        if (fb) status = FMU_WARNING;
    }
    AcHeld held;
    memset(&held, 0, sizeof held);
    held.p = &p;
    held.freeze = env.saturated || env.big_error || fb;
    double z[AC_NZ], t0 = t, t1 = t + h;
    memcpy(z, m->s.z, sizeof z);
    int interp = v->estimator_input == EstimatorInput_interpolated, skip = 0;
    if (interp) {
        /* the interval just ended, [t - h_prev, t], from both of its ends, with the torque
         * that was held over it: trapezoid-exact where holding is first-order */
        if (m->s.have_prev) {
            AcChain pch;
            double Wb[AC_MAXP], rb;
            ac_chain(&p, z, &m->s.prev_in, &pch);
            ac_regressor(&p, &pch, m->s.prev_u, m->s.prev_in.yd[4], held.W, &held.r);
            ac_regressor(&p, &ch, m->s.prev_u, in.yd[4], Wb, &rb);
            t0 = t - m->s.prev_h;
            t1 = t;
            held.t0 = t0;
            held.e = pch.E[0];
            held.de = (ch.E[0] - pch.E[0]) / m->s.prev_h;
            held.dr = (rb - held.r) / m->s.prev_h;
            for (int i = 0; i < AC_MAXP; i++) held.dW[i] = (Wb[i] - held.W[i]) / m->s.prev_h;
        } else {
            skip = 1; /* nothing to integrate before the first sample */
        }
    } else {
        held.t0 = t;
        held.e = ch.E[0];
        ac_regressor(&p, &ch, u, in.yd[4], held.W, &held.r);
    }
    double hs = m->s.h_next;
    Rk45Options opt = {v->rtol, v->atol, (long)v->max_substeps};
    Rk45Stats st;
    memset(&st, 0, sizeof st);
    Rk45Result r = RK45_OK;
    if (skip) {
    } else if (v->estimator_integrator == EstimatorIntegrator_exact_linear) {
        if (ac_integrate_exact(&held, &m->s.foh, (int)v->estimator_substeps, t0, t1, z) != 0) {
            fmu_discard(fi,
                      "estimator step from t = %.9g s: the filters' transition over %g s could "
                      "not be computed; check pole1..pole4 and filter_pole",
                      t, t1 - t0);
            restore_step_start(m, &s0);
            return FMU_DISCARD;
        }
    } else {
        r = rk45_integrate(ac_rhs, &held, AC_NZ, z, t0, t1, &opt, &hs, &st);
    }
    if (r != RK45_OK) {
        fmu_discard(fi,
                  "estimator step from t = %.9g s to %.9g s not completed: %s (stopped at "
                  "t = %.9g s after %ld accepted and %ld rejected substeps, max_substeps = %d); "
                  "the state is left at t = %.9g s. Raise max_substeps, lower gamma, or "
                  "shorten the communication step",
                  t, t + h, rk45_result_text(r), st.t_reached, st.accepted, st.rejected,
                  (int)v->max_substeps, t);
        restore_step_start(m, &s0);
        return FMU_DISCARD;
    }
    ac_project(&p, z);
    m->s.fallback = fb;
    if (ahead) {
        /* the torque for the next interval, from the state predicted at t + h across the
         * d late steps and the current one, with the torques sent for them */
        AcInputs x = in, next;
        AcChain nch;
        for (int i = d; i >= 0; i--) {
            if (i == 0) memcpy(x.yd, now.yd, sizeof x.yd);
            ac_predict(&p, z, &x, u_sent[i], h, (int)v->predict_substeps, &next);
            x = next;
        }
        ac_chain(&p, z, &x, &nch);
        torque_now(m, &p, &nch, x.yd[4], &m->s.u_demand, &m->s.u_hold);
        m->s.have_u = 1;
        memcpy(m->s.u_sent, u_sent, sizeof u_sent);
        memcpy(m->s.yd_sent, yd_sent, sizeof yd_sent);
    }
    if (interp) {
        m->s.prev_in = in;
        m->s.prev_u = u;
        m->s.prev_h = h;
        m->s.have_prev = 1;
    }
    memcpy(m->s.z, z, sizeof z);
    m->s.h_next = hs;
    m->s.det_in = now;
    m->s.have_det = 1;
    m->s.u_step = u;
    m->s.u_step_demand = demand;
    return status;
}
