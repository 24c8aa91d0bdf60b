/* Signals: position and stiffness references, disturbance pulse, smooth trajectory. */
#include <math.h>

#include "fmu_model.h"
#include "trajectory.h"

void model_reset(FmuModel *m) {
    ref_filter_init(&m->s.filter, 2, 0.0, 0.0);
    m->s.position_table.n = 0;
    m->s.stiffness_table.n = 0;
}

static FmuStatus parse(FmuInstance *fi, const char *name, Table *tab, const char *text) {
    const char *why = "";
    int bad = table_parse(tab, text, &why);
    if (bad == 0) return FMU_OK;
    fmu_error(fi, "parameter '%s': point %d: %s", name, bad, why);
    return FMU_ERROR;
}

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    if (fmu_check_positive(fi, "position_period", v->position_period) ||
        fmu_check_positive(fi, "stiffness_period", v->stiffness_period) ||
        fmu_check_positive(fi, "traj_period", v->traj_period) ||
        fmu_check_positive(fi, "traj_ramp", v->traj_ramp))
        return FMU_ERROR;
    if (v->stiffness_min > v->stiffness_max) {
        fmu_error(fi, "parameters 'stiffness_min' = %g > 'stiffness_max' = %g", v->stiffness_min,
                  v->stiffness_max);
        return FMU_ERROR;
    }
    if (v->position_waveform == Waveform_table &&
        parse(fi, "position_table", &m->s.position_table, v->position_table))
        return FMU_ERROR;
    if (v->stiffness_waveform == Waveform_table &&
        parse(fi, "stiffness_table", &m->s.stiffness_table, v->stiffness_table))
        return FMU_ERROR;
    return FMU_OK;
}

static double raw_position(const FmuModel *m, double t) {
    const FmuVars *v = &m->v;
    return v->position_offset +
           v->position_amplitude * wave_shape(v->position_waveform, t - v->position_delay,
                                              v->position_period, &m->s.position_table);
}

static double stiffness(const FmuModel *m, double t) {
    const FmuVars *v = &m->v;
    double k = v->stiffness_offset +
               v->stiffness_amplitude * wave_shape(v->stiffness_waveform, t - v->stiffness_delay,
                                                   v->stiffness_period, &m->s.stiffness_table);
    return fmin(fmax(k, v->stiffness_min), v->stiffness_max);
}

static double disturbance(const FmuVars *v, double t) {
    if (!v->dist_enabled) return 0.0;
    double tau = t - v->dist_start;
    if (tau < 0.0) return 0.0;
    if (v->dist_period > 0.0) tau -= v->dist_period * floor(tau / v->dist_period);
    return tau < v->dist_duration ? v->dist_amplitude : 0.0;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    (void)fi;
    /* Start at rest on the initial reference: no transient at t0. */
    ref_filter_init(&m->s.filter, m->v.position_filter_order, m->v.position_filter_tau,
                    raw_position(m, t0));
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    (void)fi;
    FmuVars *v = &m->v;
    v->theta_ref_raw = raw_position(m, t);
    v->theta_ref = ref_filter_output(&m->s.filter, v->theta_ref_raw);
    v->stiffness_ref = stiffness(m, t);
    v->F_dist = disturbance(v, t);
    TrajectorySpec spec = {v->traj_kind,   v->traj_amplitude, v->traj_offset,
                           v->traj_period, v->traj_ramp,      v->traj_delay};
    double d[5];
    trajectory_eval(&spec, t, d);
    v->yd = d[0];
    v->yd_d1 = d[1];
    v->yd_d2 = d[2];
    v->yd_d3 = d[3];
    v->yd_d4 = d[4];
    return FMU_OK;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    (void)fi;
    /* The filter sees the raw reference held over the step (zero-order hold). */
    ref_filter_step(&m->s.filter, raw_position(m, t), h);
    return FMU_OK;
}

/* The C enums of waveform.h/trajectory.h and the generated item values must agree. */
typedef char waveform_items_match[((int)Waveform_constant == (int)WAVE_CONSTANT &&
                                   (int)Waveform_table == (int)WAVE_TABLE &&
                                   (int)Trajectory_constant == (int)TRAJ_CONSTANT &&
                                   (int)Trajectory_smoothstep == (int)TRAJ_SMOOTHSTEP &&
                                   (int)Trajectory_ramped_harmonic == (int)TRAJ_RAMPED_HARMONIC)
                                      ? 1
                                      : -1];
