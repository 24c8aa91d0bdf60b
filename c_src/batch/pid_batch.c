/* pid_batch.c - see pid_batch.h */
#include "pid_batch.h"

#include <math.h>
#include <stddef.h>

#include "avsa_map.h"
#include "hammerstein.h"
#include "pid_sched.h"
#include "ref_filter.h"

static int spec_ok(const BatchSpec *s)
{
    return s->model >= 0 && s->model < AVSA_NMODELS && s->n_steps > 0 && s->Ts > 0.0 &&
           s->v_max > 0.0 && s->limit_deg > 0.0 && s->ref_tau >= 0.0 &&
           (s->ref_order == 1 || s->ref_order == 2) &&
           (s->anti_windup == PID_AW_NONE || s->anti_windup == PID_AW_CLAMP);
}

static void run(const BatchSpec *spec, const double *gains, double *metrics, double *r_out,
                double *theta_out, double *u_out)
{
    SchedConfig c;
    SchedState s;
    SchedOut o;
    HamTable ham;
    HamState hs;
    RefFilter rf;
    PidGains g;
    AvsaPick pick;
    double S_ref, e_f = 0.0, e_prev = 0.0, u_prev = 0.0;
    double sum_f = 0.0, sum_e = 0.0, sum_du = 0.0, sum_ss = 0.0, overshoot = 0.0;
    long n_ss = 0, n_sat = 0;
    int half = spec->reversal ? spec->n_steps / 2 : spec->n_steps;
    int k, n_settle = (int)floor(spec->settle_time / spec->Ts + 0.5);
    g.P = gains[0];
    g.I = gains[1];
    g.D = gains[2];
    g.N = gains[3];
    c.mode = SCHED_INTERPOLATED;
    c.Ts = spec->Ts;
    c.v_max = spec->v_max;
    c.gain_tau = 0.05;
    c.switch_pole = 3.0;
    c.switch_tol = 0.01;
    c.aw = (PidAntiWindup)spec->anti_windup;
    c.has_map = 0; /* eq. 4: S_ref below only selects the model's dV */
    gain_table_fill(&c.table, &g);
    {
        int i;
        for (i = 0; i < AVSA_NMODELS; i++) c.ls[i] = g;
    }
    ham_table_published(&ham);
    if (spec->coeffs) {
        int i, j;
        for (i = 0; i < AVSA_NMODELS; i++)
            for (j = 0; j < 3; j++) {
                ham.m[i].a[j] = spec->coeffs[6 * i + j];
                ham.m[i].r[j] = spec->coeffs[6 * i + 3 + j];
            }
    }
    if (spec->corrected) ham_table_integrator_corrected(&ham);
    ham_rest(&hs, 0.0, spec->limit_deg);
    ref_filter_init(&rf, spec->ref_order, spec->ref_tau, 0.0);
    pick.lo = spec->model;
    pick.w = 0.0;
    /* the stiffness whose eq. 4 voltage difference is this model's dV */
    S_ref = avsa_stiffness_from_dv(AVSA_CW, (double)(spec->model + 1));
    sched_init(&c, &s, 0.0, S_ref);
    for (k = 0; k < spec->n_steps; k++) {
        double raw = k < half ? spec->A_r : -spec->A_r;
        double r = ref_filter_output(&rf, raw), theta = hs.y[0], e, u_p, dV_p;
        int in_settle = (k < half && k >= half - n_settle) || k >= spec->n_steps - n_settle;
        sched_sample(&c, &s, r, S_ref, theta, &o, &s);
        avsa_combine(o.V1, o.V2, &u_p, &dV_p);
        e = r - theta;
        e_f = 0.95 * e_f + 0.05 * e_prev; /* eq. 24: 0.05 q^-1 / (1 - 0.95 q^-1) */
        e_prev = e;
        sum_f += e_f * e_f;
        sum_e += e * e;
        sum_du += (o.u - u_prev) * (o.u - u_prev);
        u_prev = o.u;
        if (in_settle) {
            sum_ss += e * e;
            n_ss++;
        }
        if (fabs(theta) - spec->A_r > overshoot) overshoot = fabs(theta) - spec->A_r;
        if (fabs(o.u_raw) > spec->v_max) n_sat++;
        if (r_out) {
            r_out[k] = r;
            theta_out[k] = theta;
            u_out[k] = o.u;
        }
        ham_step(&hs, &ham, pick, u_p, spec->limit_deg);
        ref_filter_step(&rf, raw, spec->Ts);
    }
    metrics[PB_LITERAL] = sqrt(sum_f / spec->n_steps);
    metrics[PB_RMSE] = sqrt(sum_e / spec->n_steps);
    metrics[PB_DU_RMS] = sqrt(sum_du / spec->n_steps);
    metrics[PB_SS_ERR] = n_ss ? sqrt(sum_ss / n_ss) : 0.0;
    metrics[PB_OVERSHOOT] = overshoot;
    metrics[PB_SAT_FRAC] = (double)n_sat / spec->n_steps;
}

int pid_batch_eval(const BatchSpec *spec, int n, const double *gains, double *metrics)
{
    int i;
    if (!spec_ok(spec) || n < 0) return -1;
    for (i = 0; i < n; i++)
        run(spec, gains + 4 * (ptrdiff_t)i, metrics + PB_NMETRICS * (ptrdiff_t)i, NULL, NULL, NULL);
    return 0;
}

int pid_batch_trace(const BatchSpec *spec, const double *gains, double *r, double *theta,
                    double *u)
{
    double metrics[PB_NMETRICS];
    if (!spec_ok(spec) || !r || !theta || !u) return -1;
    run(spec, gains, metrics, r, theta, u);
    return 0;
}
