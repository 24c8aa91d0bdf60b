/* model.c - PIDScheduler: the five hooks of glue/fmu_model.h over the plain-C
 * scheduler core (c_src/common/pid_sched.c). Radians at the interface, degrees
 * inside (the paper's gains act on degrees). README.md has the equations and
 * the decisions on the paper's open points.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_model.h"

#define DEG2RAD            0.017453292519943295 /* pi / 180 */
#define RAD2DEG            57.29577951308232    /* 180 / pi */
#define TABLE_FILE         "gaham_gains.txt"
#define TABLE_FILE_INVERSE "gaham_gains_inverse.txt"

static void ls_gains(const FmuVars *v, PidGains g[AVSA_NMODELS]) {
    const double P[AVSA_NMODELS] = {v->P1, v->P2, v->P3, v->P4, v->P5};
    const double I[AVSA_NMODELS] = {v->I1, v->I2, v->I3, v->I4, v->I5};
    const double D[AVSA_NMODELS] = {v->D1, v->D2, v->D3, v->D4, v->D5};
    const double N[AVSA_NMODELS] = {v->N1, v->N2, v->N3, v->N4, v->N5};
    int i;
    for (i = 0; i < AVSA_NMODELS; i++) { /* SI (per rad) -> the paper's per degree */
        g[i].P = P[i] * DEG2RAD;
        g[i].I = I[i] * DEG2RAD;
        g[i].D = D[i] * DEG2RAD;
        g[i].N = N[i];
    }
}

static FmuStatus positive(FmuInstance *fi, const char *name, double x, const char *unit) {
    if (x > 0.0) return FMU_OK;
    fmu_error(fi, "parameter '%s' = %g %s: must be > 0", name, x, unit);
    return FMU_ERROR;
}

static FmuStatus load_table(FmuInstance *fi, FmuModel *m) {
    char path[FMU_STRING_MAX + 64];
    const char *why = "", *file = m->v.inverse_statics ? TABLE_FILE_INVERSE : TABLE_FILE;
    int missing_dv = 0, missing_ar = 0, r;
    if (m->v.gain_table[0] != '\0') {
        snprintf(path, sizeof path, "%s", m->v.gain_table);
    } else {
        const char *dir = fmu_resource_dir(fi);
        if (dir[0] == '\0') {
            fmu_error(fi,
                      "parameter 'gain_table' is empty and the importer gave no resources folder:"
                      " set 'gain_table' to the path of a table file (e.g. the FMU's"
                      " resources/%s)",
                      file);
            return FMU_ERROR;
        }
        snprintf(path, sizeof path, "%s/%s", dir, file);
    }
    r = gain_table_read(&m->s.cfg.table, path, &why, &missing_dv, &missing_ar);
    if (r == 0) return FMU_OK;
    if (r == -1)
        fmu_error(fi,
                  "GAHAM gain table '%s' (parameter 'gain_table'): %s; give an existing file"
                  " or leave 'gain_table' empty for the shipped one",
                  path, why);
    else if (r == -2)
        fmu_error(fi,
                  "GAHAM gain table '%s': no row for dV = %d V, A_r = %d deg; all 45 points"
                  " (dV 1..5 V x A_r 10..90 deg) are needed (`make tune` writes a full table)",
                  path, missing_dv + 1, 10 * (missing_ar + 1));
    else
        fmu_error(fi, "GAHAM gain table '%s' line %d: %s; each row is 'dV A_r P I D N'", path, r,
                  why);
    return FMU_ERROR;
}

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    if (positive(fi, "Ts", v->Ts, "s") || positive(fi, "V_limit", v->V_limit, "V") ||
        positive(fi, "switch_pole", v->switch_pole, "1/s") ||
        positive(fi, "switch_tolerance", v->switch_tolerance, "V") ||
        positive(fi, "preset_jump", v->preset_jump, "V"))
        return FMU_ERROR;
    if (!(v->gain_tau >= 0.0)) {
        fmu_error(fi, "parameter 'gain_tau' = %g s: must be >= 0 (0 = no smoothing)", v->gain_tau);
        return FMU_ERROR;
    }
    if (!(v->amplitude_tau >= 0.0)) {
        fmu_error(fi, "parameter 'amplitude_tau' = %g s: must be >= 0 (0 = A_r is |theta_ref|)",
                  v->amplitude_tau);
        return FMU_ERROR;
    }
    if (v->inverse_statics && v->scheduling == Scheduling_interpolated &&
        v->integrator_preset != IntegratorPreset_off) {
        fmu_error(fi,
                  "inverse_statics = true with integrator_preset = %s: the preset acts on a"
                  " voltage integral, the inverse's integral holds a static output; set"
                  " integrator_preset = off or inverse_statics = false",
                  v->integrator_preset == IntegratorPreset_holding      ? "holding"
                  : v->integrator_preset == IntegratorPreset_continuous ? "continuous"
                                                                        : "shift");
        return FMU_ERROR;
    }
    if (v->scheduling == Scheduling_interpolated) return load_table(fi, m);
    return FMU_OK;
}

/* A stiffness map file: 'CW c3 c2 c1 c0' and 'CCW c3 c2 c1 c0' (comments after '#').
 * Returns 0, or -1 with the reason in why. */
static int read_stiffness_map(const char *path, double map[2][4], char *why, size_t n) {
    FILE *f = fopen(path, "r");
    char line[512];
    int seen[2] = {0, 0}, lineno = 0;
    if (!f) {
        snprintf(why, n, "cannot open the file");
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        char name[8];
        double c[4];
        char *hash = strchr(line, '#');
        int b;
        lineno++;
        if (hash) *hash = '\0';
        if (sscanf(line, " %7s", name) != 1) continue;
        b = strcmp(name, "CW") == 0 ? 0 : (strcmp(name, "CCW") == 0 ? 1 : -1);
        if (b < 0 || sscanf(line, " %*s %lf %lf %lf %lf", &c[0], &c[1], &c[2], &c[3]) != 4 ||
            !isfinite(c[0]) || !isfinite(c[1]) || !isfinite(c[2]) || !isfinite(c[3])) {
            snprintf(why, n, "line %d: expected 'CW c3 c2 c1 c0' or 'CCW c3 c2 c1 c0'", lineno);
            fclose(f);
            return -1;
        }
        memcpy(map[b], c, sizeof c);
        seen[b] = 1;
    }
    fclose(f);
    if (!seen[0] || !seen[1]) {
        snprintf(why, n, "no %s row", seen[0] ? "CCW" : "CW");
        return -1;
    }
    return 0;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    SchedConfig *c = &m->s.cfg;
    const FmuVars *v = &m->v;
    (void)t0;
    if (model_check(fi, m) != FMU_OK) return FMU_ERROR;
    c->mode = v->scheduling == Scheduling_switching ? SCHED_SWITCHING : SCHED_INTERPOLATED;
    c->Ts = v->Ts;
    c->v_max = v->V_limit;
    c->gain_tau = v->gain_tau;
    c->amp_tau = v->amplitude_tau;
    c->switch_pole = v->switch_pole;
    c->switch_tol = v->switch_tolerance;
    c->aw = v->anti_windup == AntiWindup_clamping ? PID_AW_CLAMP : PID_AW_NONE;
    c->soft_mode =
        v->soft_switching == SoftSwitching_bumpless ? SCHED_SOFT_BUMPLESS : SCHED_SOFT_FILTER;
    c->preset = v->integrator_preset == IntegratorPreset_holding      ? SCHED_PRESET_HOLDING
                : v->integrator_preset == IntegratorPreset_continuous ? SCHED_PRESET_CONTINUOUS
                : v->integrator_preset == IntegratorPreset_shift      ? SCHED_PRESET_SHIFT
                                                                      : SCHED_PRESET_OFF;
    c->preset_jump = v->preset_jump;
    ham_table_published(&c->statics_model);
    c->inverse = v->inverse_statics && v->scheduling == Scheduling_interpolated;
    if (c->inverse && sched_inverse_check(&c->statics_model, c->v_max) != 0) {
        fmu_error(fi,
                  "inverse_statics: the Table 1 statics of dV = %d V do not reach both signs"
                  " within V_limit = %g V (no outer branch to invert); raise V_limit or set"
                  " inverse_statics = false",
                  sched_inverse_check(&c->statics_model, c->v_max), c->v_max);
        return FMU_ERROR;
    }
    ls_gains(v, c->ls);
    c->has_map = 0;
    if (v->stiffness_map[0] != '\0') {
        char why[160];
        if (read_stiffness_map(v->stiffness_map, c->dv_map, why, sizeof why) != 0) {
            fmu_error(
                fi,
                "stiffness map '%s' (parameter 'stiffness_map'): %s; give a file as"
                " `cosim identify` writes it (stiffness_map.txt) or leave it empty for eq. (4)",
                v->stiffness_map, why);
            return FMU_ERROR;
        }
        c->has_map = 1;
    }
    sched_init(c, &m->s.st, v->theta_ref * RAD2DEG, v->stiffness_ref);
    m->s.memo.valid = 0;
    return FMU_OK;
}

/* One sample from the state st: taken from the memo when st and the inputs are those of the
 * last one (an OUTPUTS request, then the STEP). next == &m->s.st moves st on. */
static void sample(FmuModel *m, SchedOut *out, SchedState *next) {
    const FmuVars *v = &m->v;
    SampleMemo *k = &m->s.memo;
    double in[3] = {v->theta_ref * RAD2DEG, v->stiffness_ref, v->theta * RAD2DEG};
    if (!(k->valid && memcmp(k->in, in, sizeof in) == 0)) {
        sched_sample(&m->s.cfg, &m->s.st, in[0], in[1], in[2], &k->out, &k->next);
        memcpy(k->in, in, sizeof in);
        k->valid = 1;
    }
    *out = k->out;
    *next = k->next;
    if (next == &m->s.st) k->valid = 0;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    SchedOut out;
    SchedState next;
    (void)t;
    sample(m, &out, &next);
    if (!isfinite(out.u_raw) || !isfinite(out.g.P) || !isfinite(out.g.I) || !isfinite(out.g.D)) {
        fmu_error(fi, "the PID output is not finite (u = %g V): check the gains", out.u_raw);
        return FMU_ERROR;
    }
    v->u = out.u;
    v->V1 = out.V1;
    v->V2 = out.V2;
    v->dV = out.dV;
    v->w = out.w * DEG2RAD;
    v->P = out.g.P * RAD2DEG;
    v->I = out.g.I * RAD2DEG;
    v->D = out.g.D * RAD2DEG;
    v->N = out.g.N;
    v->active_index = out.active;
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    long n = fmu_controller_samples(fi, h, m->v.Ts);
    SchedOut out;
    long k;
    (void)t;
    if (n == 0) return FMU_ERROR;
    for (k = 0; k < n; k++) sample(m, &out, &m->s.st);
    if (!isfinite(m->s.st.pid[0].integ) || !isfinite(m->s.st.u_prev)) {
        fmu_error(fi, "the controller state is no longer finite at t = %g s", t + h);
        return FMU_ERROR;
    }
    return FMU_OK;
}
