/* pid_batch.c - see pid_batch.h */
#include "pid_batch.h"

#include <math.h>
#include <stddef.h>

#include "avsa_map.h"
#include "hammerstein.h"
#include "pid_sched.h"
#include "ref_filter.h"

static int spec_ok(const BatchSpec *s) {
    return s->model >= 0 && s->model < AVSA_NMODELS && s->n_steps > 0 && s->Ts > 0.0 &&
           s->v_max > 0.0 && s->limit_deg > 0.0 && s->ref_tau >= 0.0 && s->amp_tau >= 0.0 &&
           (s->ref_order == 1 || s->ref_order == 2) &&
           (s->anti_windup == PID_AW_NONE || s->anti_windup == PID_AW_CLAMP) &&
           (s->latency_mode == BATCH_LAT_NONE || s->latency_mode == BATCH_LAT_JACOBI ||
            s->latency_mode == BATCH_LAT_DELAY) &&
           s->latency >= 0.0 && s->latency <= BATCH_MAX_DELAY && s->plant_model >= -1 &&
           s->plant_model < AVSA_NMODELS && s->plant_w >= 0.0 && s->plant_w < 1.0 &&
           (s->plant_w == 0.0 || s->plant_model < AVSA_NMODELS - 1) && s->plant_before >= -1 &&
           s->plant_before < AVSA_NMODELS && (!s->scen_r) == (!s->scen_S) &&
           (s->scen_r || !s->scen_tau) && s->preset >= 0 && s->preset <= SCHED_PRESET_SHIFT &&
           (s->preset <= SCHED_PRESET_OFF || s->preset_jump > 0.0) &&
           (s->inverse == 0 || (s->inverse == 1 && s->preset <= SCHED_PRESET_OFF));
}

static double limit(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

/* One plant sample with the command u_new held for the fraction 1 - f of it and
 * u_old for f: the linear part sees the mean of the two static outputs. */
static void plant_step(HamState *hs, const HamTable *ham, AvsaPick pick, double u_new, double u_old,
                       double f, double limit_deg) {
    HamState a = *hs, b = *hs;
    double ya, yb;
    if (f == 0.0) {
        ham_step(hs, ham, pick, u_new, limit_deg);
        return;
    }
    ya = ham_step(&a, ham, pick, u_new, limit_deg);
    yb = ham_step(&b, ham, pick, u_old, limit_deg);
    if (a.at_stop || b.at_stop) { /* a stop: the command held longer decides */
        *hs = f < 0.5 ? a : b;
        return;
    }
    *hs = a;
    hs->y[0] = (1.0 - f) * ya + f * yb;
}

static void run(const BatchSpec *spec, const GainTable *table, double *metrics, double *r_out,
                double *theta_out, double *u_out) {
    SchedConfig c;
    SchedState s;
    SchedOut o, scratch_out;
    HamTable ham;
    HamState hs;
    SchedState scratch;
    double hist[BATCH_MAX_DELAY + 2], dv_hist[BATCH_MAX_DELAY + 2], r_prev = 0.0, th_prev = 0.0;
    double S_prev = 0.0, frac = 0.0, S_held = BATCH_STIFFNESS_START;
    double S_plant[2][2]; /* [plant_before or not][CW, CCW]: eq. 4's stiffness of the plant's dV */
    int lag = 0;
    RefFilter rf;
    AvsaPick pick;
    double S_ref, e_f = 0.0, e_prev = 0.0, u_prev = 0.0;
    double sum_f = 0.0, sum_e = 0.0, sum_du = 0.0, sum_ss = 0.0, overshoot = 0.0;
    long n_ss = 0, n_sat = 0;
    int half = spec->reversal ? spec->n_steps / 2 : spec->n_steps;
    int k, n_settle = (int)floor(spec->settle_time / spec->Ts + 0.5);
    c.mode = SCHED_INTERPOLATED;
    c.Ts = spec->Ts;
    c.v_max = spec->v_max;
    c.gain_tau = 0.05;
    c.switch_pole = 3.0;
    c.switch_tol = 0.01;
    c.aw = (PidAntiWindup)spec->anti_windup;
    c.has_map = 0;                   /* eq. 4: S_ref below only selects the model's dV */
    c.soft_mode = SCHED_SOFT_FILTER; /* LS only */
    c.amp_tau = spec->amp_tau;
    c.table = *table;
    {
        int i;
        for (i = 0; i < AVSA_NMODELS; i++) c.ls[i] = table->g[0][0]; /* LS: not used */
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
    c.preset = spec->preset ? (SchedPreset)spec->preset : SCHED_PRESET_OFF;
    c.preset_jump = spec->preset_jump;
    c.statics_model =
        ham; /* the controller's model: Table 1 or the identified one, never corrected */
    c.inverse = spec->inverse == 1;
    if (c.inverse && sched_inverse_check(&ham, c.v_max) != 0) {
        /* some model's statics have no outer branch: no such controller */
        for (k = 0; k < PB_NMETRICS; k++) metrics[k] = INFINITY;
        for (k = 0; k < spec->n_steps; k++) {
            if (r_out) r_out[k] = NAN;
            if (theta_out) theta_out[k] = NAN;
            if (u_out) u_out[k] = NAN;
        }
        return;
    }
    if (spec->corrected) ham_table_integrator_corrected(&ham);
    ham_rest(&hs, spec->scen_r ? spec->theta0 : 0.0, spec->limit_deg);
    ref_filter_init(&rf, spec->ref_order, spec->ref_tau, 0.0);
    pick.lo = spec->plant_model < 0 ? spec->model : spec->plant_model;
    pick.w = spec->plant_model < 0 ? 0.0 : spec->plant_w;
    if (spec->latency_mode == BATCH_LAT_DELAY) {
        lag = (int)floor(spec->latency);
        frac = spec->latency - lag;
    }
    /* the stiffness whose eq. 4 voltage difference is this model's dV */
    S_ref = avsa_stiffness_from_dv(AVSA_CW, (double)(spec->model + 1));
    if (spec->scen_r) S_ref = spec->scen_S[0];
    sched_init(&c, &s, spec->scen_r ? spec->scen_r[0] : 0.0, S_ref);
    {
        int j;
        for (j = 0; j < 2; j++) {
            int m = j && spec->plant_before >= 0 ? spec->plant_before : spec->model;
            S_plant[j][0] = avsa_stiffness_from_dv(AVSA_CW, (double)(m + 1));
            S_plant[j][1] = avsa_stiffness_from_dv(AVSA_CCW, (double)(m + 1));
        }
    }
    for (k = 0; k < spec->n_steps; k++) {
        double raw = k < half ? spec->A_r : -spec->A_r;
        double r = spec->scen_r ? spec->scen_r[k] : ref_filter_output(&rf, raw), theta = hs.y[0];
        double e, u_p, dV_p;
        int in_settle =
            !spec->scen_r && ((k < half && k >= half - n_settle) || k >= spec->n_steps - n_settle);
        if (!spec->scen_r && (c.preset > SCHED_PRESET_OFF || c.inverse)) {
            /* with a preset or the static inverse the controller's dV is the plant's: this
             * model's on both eq. 4 branches, the neighbour's while the plant is on it (a
             * stiffness step); the four stiffnesses are solved once, before the loop */
            int kk = k < half ? k : k - half;
            int before = spec->plant_before >= 0 && kk < half / 2;
            S_ref = S_plant[before][r > 0.0 ? 0 : 1];
        }
        if (spec->scen_r) { /* the AVSAPlant FMU's measurement */
            S_ref = spec->scen_S[k];
            /* a Jacobi master set the plant's force input one sample earlier */
            int kf = spec->latency_mode == BATCH_LAT_JACOBI && k ? k - 1 : k;
            if (spec->scen_tau) /* rad -> deg */
                theta += spec->scen_tau[kf] /
                         (S_held > BATCH_STIFFNESS_MIN ? S_held : BATCH_STIFFNESS_MIN) *
                         (180.0 / 3.14159265358979323846);
            theta = limit(theta, spec->limit_deg);
        }
        if (spec->latency_mode == BATCH_LAT_JACOBI) {
            /* the output read after the last commit, on the inputs it was made with */
            sched_sample(&c, &s, k ? r_prev : r, k ? S_prev : S_ref, k ? th_prev : theta, &o,
                         &scratch);
            sched_sample(&c, &s, r, S_ref, theta, &scratch_out, &s);
        } else {
            sched_sample(&c, &s, r, S_ref, theta, &o, &s);
        }
        r_prev = r;
        th_prev = theta;
        S_prev = S_ref;
        avsa_combine(limit(o.V1, spec->v_max), limit(o.V2, spec->v_max), &u_p, &dV_p);
        {
            int j;
            for (j = BATCH_MAX_DELAY + 1; j > 0; j--) {
                hist[j] = k ? hist[j - 1] : u_p;
                dv_hist[j] = k ? dv_hist[j - 1] : dV_p;
            }
            hist[0] = u_p;
            dv_hist[0] = dV_p;
        }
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
            u_out[k] = hist[lag];
        }
        {
            int kk = k < half ? k : k - half, first = spec->plant_before >= 0 && kk < half / 2;
            AvsaPick before = {spec->plant_before, 0.0};
            if (spec->scen_r) /* the voltages the plant receives choose its model */
                pick = avsa_schedule(AVSA_SCHEDULE_INTERPOLATE, dv_hist[lag]);
            plant_step(&hs, &ham, first && !spec->scen_r ? before : pick, hist[lag], hist[lag + 1],
                       frac, spec->limit_deg);
            if (spec->scen_r)
                S_held = avsa_stiffness_from_dv(hs.y[0] > 0.0 ? AVSA_CW : AVSA_CCW, dv_hist[lag]);
        }
        ref_filter_step(&rf, raw, spec->Ts);
    }
    metrics[PB_LITERAL] = sqrt(sum_f / spec->n_steps);
    metrics[PB_RMSE] = sqrt(sum_e / spec->n_steps);
    metrics[PB_DU_RMS] = sqrt(sum_du / spec->n_steps);
    metrics[PB_SS_ERR] = n_ss ? sqrt(sum_ss / n_ss) : 0.0;
    metrics[PB_OVERSHOOT] = overshoot;
    metrics[PB_SAT_FRAC] = (double)n_sat / spec->n_steps;
}

static void fill(GainTable *t, const double *gains) {
    PidGains g;
    g.P = gains[0];
    g.I = gains[1];
    g.D = gains[2];
    g.N = gains[3];
    gain_table_fill(t, &g);
}

static void unpack(GainTable *t, const double *v) {
    int i, j;
    for (i = 0; i < GT_NDV; i++)
        for (j = 0; j < GT_NAR; j++) {
            const double *x = v + 4 * (GT_NAR * i + j);
            t->g[i][j].P = x[0];
            t->g[i][j].I = x[1];
            t->g[i][j].D = x[2];
            t->g[i][j].N = x[3];
        }
}

int pid_batch_eval(const BatchSpec *spec, int n, const double *gains, double *metrics) {
    int i;
    GainTable t;
    if (!spec_ok(spec) || n < 0) return -1;
    for (i = 0; i < n; i++) {
        fill(&t, gains + 4 * (ptrdiff_t)i);
        run(spec, &t, metrics + PB_NMETRICS * (ptrdiff_t)i, NULL, NULL, NULL);
    }
    return 0;
}

int pid_batch_eval_tables(const BatchSpec *spec, int n, const double *tables, double *metrics) {
    int i;
    GainTable t;
    if (!spec_ok(spec) || n < 0) return -1;
    for (i = 0; i < n; i++) {
        unpack(&t, tables + 4 * GT_NDV * GT_NAR * (ptrdiff_t)i);
        run(spec, &t, metrics + PB_NMETRICS * (ptrdiff_t)i, NULL, NULL, NULL);
    }
    return 0;
}

int pid_batch_trace(const BatchSpec *spec, const double *gains, double *r, double *theta,
                    double *u) {
    double metrics[PB_NMETRICS];
    GainTable t;
    if (!spec_ok(spec) || !r || !theta || !u) return -1;
    fill(&t, gains);
    run(spec, &t, metrics, r, theta, u);
    return 0;
}

int pid_batch_trace_table(const BatchSpec *spec, const double *table, double *r, double *theta,
                          double *u) {
    double metrics[PB_NMETRICS];
    GainTable t;
    if (!spec_ok(spec) || !table || !r || !theta || !u) return -1;
    unpack(&t, table);
    run(spec, &t, metrics, r, theta, u);
    return 0;
}
