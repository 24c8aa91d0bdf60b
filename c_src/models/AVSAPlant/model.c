/* model.c - AVSAPlant: the five hooks of glue/fmu_model.h over the plain-C
 * cores in c_src/common (hammerstein, linear_models, avsa_map, avsa_schedule).
 * Degrees and volts inside the cores, SI at the interface. README.md has the
 * equations and the decisions on the paper's open points.
 */
#include <math.h>
#include <string.h>

#include "avsa_map.h"
#include "avsa_rig.h"
#include "fmu_model.h"
#include "ham_file.h"
#include "plant_rig.h"

#define DEG2RAD 0.017453292519943295 /* pi / 180 */
#define RAD2DEG 57.29577951308232    /* 180 / pi */

/* The parameters of one Table 1 column, in declaration order a1 a2 a3 r1 r2 r3. */
static HamCoeffs table1_column(const FmuVars *v, int i) {
    HamCoeffs c;
    const double *p[AVSA_NMODELS][6] = {
        {&v->a1_dV1, &v->a2_dV1, &v->a3_dV1, &v->r1_dV1, &v->r2_dV1, &v->r3_dV1},
        {&v->a1_dV2, &v->a2_dV2, &v->a3_dV2, &v->r1_dV2, &v->r2_dV2, &v->r3_dV2},
        {&v->a1_dV3, &v->a2_dV3, &v->a3_dV3, &v->r1_dV3, &v->r2_dV3, &v->r3_dV3},
        {&v->a1_dV4, &v->a2_dV4, &v->a3_dV4, &v->r1_dV4, &v->r2_dV4, &v->r3_dV4},
        {&v->a1_dV5, &v->a2_dV5, &v->a3_dV5, &v->r1_dV5, &v->r2_dV5, &v->r3_dV5},
    };
    int k;
    for (k = 0; k < 3; k++) {
        c.a[k] = *p[i][k];
        c.r[k] = *p[i][3 + k];
    }
    return c;
}

static LinTf eq5_model(const FmuVars *v, int i) {
    const double *p[AVSA_NMODELS][7] = {
        {&v->G1_num0, &v->G1_num1, &v->G1_num2, &v->G1_den0, &v->G1_den1, &v->G1_den2, &v->G1_den3},
        {&v->G2_num0, &v->G2_num1, &v->G2_num2, &v->G2_den0, &v->G2_den1, &v->G2_den2, &v->G2_den3},
        {&v->G3_num0, &v->G3_num1, &v->G3_num2, &v->G3_den0, &v->G3_den1, &v->G3_den2, &v->G3_den3},
        {&v->G4_num0, &v->G4_num1, &v->G4_num2, &v->G4_den0, &v->G4_den1, &v->G4_den2, &v->G4_den3},
        {&v->G5_num0, &v->G5_num1, &v->G5_num2, &v->G5_den0, &v->G5_den1, &v->G5_den2, &v->G5_den3},
    };
    LinTf g;
    int k;
    for (k = 0; k < 3; k++) g.num[k] = *p[i][k];
    for (k = 0; k < 4; k++) g.den[k] = *p[i][3 + k];
    return g;
}

static double limit_deg(const FmuModel *m) { return m->v.theta_limit * RAD2DEG; }

static double position_deg(const FmuModel *m) {
    return m->v.model == PlantModel_linear ? m->s.ls.x[0] : m->s.hs.y[0];
}

static bool at_stop(const FmuModel *m) {
    return m->v.model == PlantModel_linear ? m->s.lin_at_stop : m->s.hs.at_stop;
}

static double saturate(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

/* what an incremental encoder with ppr pulses per revolution counts from its homing point */
static double encoder_count(int32_t ppr, double angle) {
    return encoder_quantum(ppr) * encoder_counts(ppr, angle);
}

static double encoder_reading(const FmuVars *v, double theta) {
    return encoder_count(v->encoder_ppr, theta);
}

/* (u, dV) as the model sees them: V1, V2 saturated, then the section 3.1 rule. */
static void model_input(const FmuModel *m, double *u, double *dV) {
    avsa_combine(saturate(m->v.V1, m->v.V_limit), saturate(m->v.V2, m->v.V_limit), u, dV);
}

static double stiffness_of(FmuModel *m, double u, double dV) {
    bool cw = m->v.stiffness_branch == StiffnessBranch_direction ? u < 0.0 : position_deg(m) > 0.0;
    int branch = cw ? AVSA_CW : AVSA_CCW;
    /* memcmp: the same bits (a NaN or -0 too) give the same root */
    if (!(m->s.map_valid && m->s.map_branch == branch && memcmp(&m->s.map_dV, &dV, sizeof dV) == 0)) {
        m->s.map_S = avsa_stiffness_from_dv((AvsaBranch)branch, dV);
        m->s.map_dV = dV;
        m->s.map_branch = branch;
        m->s.map_valid = true;
    }
    return m->s.map_S;
}

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    int i;
    if (!(v->V_limit > 0.0)) {
        fmu_error(fi, "parameter 'V_limit' = %g V: must be > 0 (the rig's motors take 12 V)",
                  v->V_limit);
        return FMU_ERROR;
    }
    if (!(v->theta_limit > 0.0)) {
        fmu_error(fi, "parameter 'theta_limit' = %g rad: must be > 0 (the rig's stops are at pi/2)",
                  v->theta_limit);
        return FMU_ERROR;
    }
    if (!(fabs(v->theta0) <= v->theta_limit)) {
        fmu_error(fi,
                  "parameter 'theta0' = %g rad: must lie within the stops +-theta_limit = %g rad",
                  v->theta0, v->theta_limit);
        return FMU_ERROR;
    }
    if (!(v->stiffness_min > 0.0) || !(v->stiffness_start > 0.0) || !(v->pad_pole > 0.0)) {
        const char *name = !(v->stiffness_min > 0.0)     ? "stiffness_min"
                           : !(v->stiffness_start > 0.0) ? "stiffness_start"
                                                         : "pad_pole";
        double val = !(v->stiffness_min > 0.0)     ? v->stiffness_min
                     : !(v->stiffness_start > 0.0) ? v->stiffness_start
                                                   : v->pad_pole;
        fmu_error(fi, "parameter '%s' = %g: must be > 0", name, val);
        return FMU_ERROR;
    }
    if (plant_rig_check(fi, v) != FMU_OK) return FMU_ERROR;
    if (v->input_mode == InputMode_drivers && v->model != PlantModel_physical) {
        fmu_error(fi,
                  "parameter 'input_mode' = drivers needs model = physical: the identified"
                  " models take (V1, V2) only; set model = physical or input_mode = voltages");
        return FMU_ERROR;
    }
    for (i = 0; i < AVSA_NMODELS; i++) {
        LinTf g = eq5_model(v, i);
        LinObs o;
        if (lin_to_obs(&g, v->pad_pole, &o) != 0) {
            fmu_error(
                fi,
                "parameters 'G%d_num*', 'G%d_den*': G%d must be strictly proper of order 2 or 3"
                " (G%d_den3 != 0, or G%d_den3 = 0 with G%d_den2 != 0 and G%d_num2 = 0)",
                i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, i + 1);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    double y0 = m->v.theta0 * RAD2DEG, lim = limit_deg(m), u, dV;
    LinObs o;
    int i;
    if (model_check(fi, m) != FMU_OK) return FMU_ERROR;
    for (i = 0; i < AVSA_NMODELS; i++) {
        LinTf g = eq5_model(&m->v, i);
        m->s.ham.m[i] = table1_column(&m->v, i);
        lin_to_obs(&g, m->v.pad_pole, &m->s.lin[i]);
    }
    if (m->v.hammerstein_file[0] != '\0') {
        char why[256];
        if (ham_file_read(m->v.hammerstein_file, &m->s.ham, why, sizeof why) != 0) {
            fmu_error(fi,
                      "parameter 'hammerstein_file' = '%s': %s; give a file as `cosim identify`"
                      " writes it (hammerstein_models.txt) or leave it empty for Table 1",
                      m->v.hammerstein_file, why);
            return FMU_ERROR;
        }
    }
    if (m->v.coefficients == Coefficients_integrator_corrected)
        ham_table_integrator_corrected(&m->s.ham);
    ham_rest(&m->s.hs, y0, lim);
    /* the linear state at rest with no input yet: y' = y'' = 0 at theta0 */
    model_input(m, &u, &dV);
    o = lin_blend(m->s.lin, avsa_schedule((AvsaSchedule)m->v.schedule, dV));
    lin_rest(&m->s.ls, &o, y0 >= lim ? lim : (y0 <= -lim ? -lim : y0), 0.0);
    m->s.lin_at_stop = fabs(y0) >= lim;
    m->s.stiffness_held = m->v.stiffness_start;
    m->s.me_t0 = t0;
    m->s.me_k = 0;
    m->s.warned_V1 = m->s.warned_V2 = false;
    m->s.warned_drive1 = m->s.warned_drive2 = false;
    {
        AvsaRigParams p = plant_rig_params(&m->v);
        avsa_rig_rest(&m->s.rig, &p, m->v.theta0);
    }
    return FMU_OK;
}

static FmuStatus outputs_physical(FmuInstance *fi, FmuModel *m) {
    FmuVars *v = &m->v;
    AvsaRigParams p = plant_rig_params(v);
    AvsaRigOut o;
    const double *x = m->s.rig.x;
    avsa_rig_outputs(&m->s.rig, &p, &o);
    v->theta = x[RIG_TH];
    v->theta_measured = encoder_reading(v, v->theta);
    v->stiffness = o.stiffness;
    v->link_torque = o.link_torque;
    v->tendon_force1 = o.tension[0];
    v->tendon_force2 = o.tension[1];
    v->current1 = x[RIG_I1];
    v->current2 = x[RIG_I2];
    v->motor_angle1 = x[RIG_Q1];
    v->motor_angle2 = x[RIG_Q2];
    v->motor_encoder1 = encoder_count(v->motor_encoder_ppr, x[RIG_Q1]);
    v->motor_encoder2 = encoder_count(v->motor_encoder_ppr, x[RIG_Q2]);
    v->limit_cw = v->theta >= v->theta_limit;
    v->limit_ccw = v->theta <= -v->theta_limit;
    v->substeps = (int32_t)m->s.rig.substeps;
    v->at_limit = fabs(v->theta) >= v->theta_limit;
    if (!isfinite(v->theta) || !isfinite(v->stiffness)) {
        fmu_error(fi, "theta = %g rad, stiffness = %g N.m/rad: the rig's state is not finite",
                  v->theta, v->stiffness);
        return FMU_ERROR;
    }
    return FMU_OK;
}

static FmuStatus step_physical(FmuInstance *fi, FmuModel *m, double t, double h) {
    const FmuVars *v = &m->v;
    AvsaRigParams p = plant_rig_params(v);
    Rk45Options opt = {v->rtol, v->atol, (long)v->max_substeps};
    double e[2];
    AvsaRigState keep = m->s.rig;
    Rk45Result r;
    if (!(h > 0.0)) {
        fmu_error(fi, "communication step %g s refused: must be > 0", h);
        return FMU_ERROR;
    }
    plant_rig_voltages(v, e); /* the limit switches act in avsa_rig_step */
    r = avsa_rig_step(&m->s.rig, &p, e, v->F_dist, t, h, &opt);
    if (r != RK45_OK) {
        m->s.rig = keep;
        fmu_discard(fi,
                  "physical rig: step from t = %.9g s to %.9g s not completed: %s (rtol = %g,"
                  " atol = %g, max_substeps = %d); the state is left at t = %.9g s. Raise"
                  " max_substeps, loosen the tolerances or check the parameters",
                  t, t + h, rk45_result_text(r), v->rtol, v->atol, (int)v->max_substeps, t);
        return FMU_DISCARD;
    }
    return FMU_OK;
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    double u, dV, y, deflection, theta, S;
    (void)t;
    model_input(m, &u, &dV);
    v->u = u;
    v->dV = dV;
    if (v->model == PlantModel_physical) return outputs_physical(fi, m);
    v->stiffness = stiffness_of(m, u, dV);
    /* the external torque r F only deflects the springs: the worm gears hold the motors */
    S = m->s.stiffness_held > v->stiffness_min ? m->s.stiffness_held : v->stiffness_min;
    deflection = v->r_lever * v->F_dist / S;
    y = position_deg(m);
    if (at_stop(m)) y = y > 0.0 ? v->theta_limit : -v->theta_limit;
    else y = y * DEG2RAD;
    theta = y + deflection;
    v->at_limit = fabs(theta) >= v->theta_limit;
    v->theta = saturate(theta, v->theta_limit);
    v->theta_measured = encoder_reading(v, v->theta);
    if (!isfinite(v->theta) || !isfinite(v->stiffness)) {
        fmu_error(fi, "theta = %g rad, stiffness = %g N.m/rad: the state is not finite", v->theta,
                  v->stiffness);
        return FMU_ERROR;
    }
    return FMU_OK;
}

static void warn_saturation(FmuInstance *fi, FmuModel *m, const char *name, double value,
                            bool *warned, FmuStatus *status) {
    if (*warned || fabs(value) <= m->v.V_limit) return;
    fmu_warning(fi, "input %s = %g V is outside +-V_limit = %g V: saturated (reported once for %s)",
                name, value, m->v.V_limit, name);
    *warned = true;
    *status = FMU_WARNING;
}

static FmuStatus step_hammerstein(FmuInstance *fi, FmuModel *m, double h, AvsaPick pick, double u) {
    long n = fmu_samples_in_step(h, HAM_TS), k;
    double lim = limit_deg(m);
    if (n == 0) {
        fmu_error(fi,
                  "communication step %.17g s refused: model = hammerstein runs eq. (10) at its"
                  " identified sample time of 0.012 s, so the step must be a whole multiple of"
                  " 0.012 s (0.012, 0.024, ...; fmpy: output_interval=0.012); use such a step"
                  " or model = linear",
                  h);
        return FMU_ERROR;
    }
    for (k = 0; k < n; k++) ham_step(&m->s.hs, &m->s.ham, pick, u, lim);
    return FMU_OK;
}

/* Exact ZOH in substeps of at most 12 ms so the stops are checked that often;
 * substeps of an input held over the step give the same result as one. */
static FmuStatus step_linear(FmuInstance *fi, FmuModel *m, double h, AvsaPick pick, double u) {
    LinObs o = lin_blend(m->s.lin, pick);
    double n = ceil(h / HAM_TS - 1e-6), lim = limit_deg(m);
    long k;
    if (!(h > 0.0) || n > 1e9) {
        fmu_error(fi, "communication step %g s refused: must be > 0", h);
        return FMU_ERROR;
    }
    if (n < 1.0) n = 1.0;
    for (k = 0; k < n; k++) {
        if (lin_step(&m->s.ls, &o, h / n, u) != 0) {
            fmu_error(fi, "linear model step failed: non-finite coefficients or state");
            return FMU_ERROR;
        }
        m->s.lin_at_stop = fabs(m->s.ls.x[0]) >= lim;
        if (m->s.lin_at_stop) /* an inelastic stop: the link rests against it */
            lin_rest(&m->s.ls, &o, m->s.ls.x[0] > 0.0 ? lim : -lim, u);
    }
    return FMU_OK;
}

/* The saturation warnings of the inputs in use (once per input). */
static FmuStatus warn_inputs(FmuInstance *fi, FmuModel *m) {
    FmuStatus status = FMU_OK;
    if (m->v.input_mode == InputMode_drivers) {
        warn_saturation(fi, m, "drive1", m->v.drive1, &m->s.warned_drive1, &status);
        warn_saturation(fi, m, "drive2", m->v.drive2, &m->s.warned_drive2, &status);
    } else {
        warn_saturation(fi, m, "V1", m->v.V1, &m->s.warned_V1, &status);
        warn_saturation(fi, m, "V2", m->v.V2, &m->s.warned_V2, &status);
    }
    return status;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    FmuStatus status, st;
    double u, dV;
    AvsaPick pick;
    (void)t;
    model_input(m, &u, &dV);
    pick = avsa_schedule((AvsaSchedule)m->v.schedule, dV);
    st = m->v.model == PlantModel_physical ? step_physical(fi, m, t, h)
         : m->v.model == PlantModel_linear ? step_linear(fi, m, h, pick, u)
                                           : step_hammerstein(fi, m, h, pick, u);
    if (st != FMU_OK) return st;
    status = warn_inputs(fi, m);
    m->s.stiffness_held = stiffness_of(m, u, dV);
    if (m->v.model != PlantModel_physical && !isfinite(position_deg(m))) {
        fmu_error(fi, "the %s model's state is no longer finite at t = %g s",
                  m->v.model == PlantModel_linear ? "linear" : "hammerstein", t + h);
        return FMU_ERROR;
    }
    return status;
}

/* ---- Model Exchange (README.md "Model Exchange") ---------------------------
 * States 0..7: the rig's x (physical), 8..10: the linear model's observer form.
 * A model leaves the other model's states at rest (zero derivatives). */

typedef char avsa_me_states_are_rig_and_linear[FMU_NX == AVSA_RIG_NX + 3 ? 1 : -1];
#define ME_LIN AVSA_RIG_NX /* index of the linear model's first state */

void model_me_get_states(const FmuModel *m, double x[FMU_NX]) {
    memcpy(x, m->s.rig.x, sizeof m->s.rig.x);
    memcpy(x + ME_LIN, m->s.ls.x, sizeof m->s.ls.x);
}

void model_me_set_states(FmuModel *m, const double x[FMU_NX]) {
    memcpy(m->s.rig.x, x, sizeof m->s.rig.x);
    memcpy(m->s.ls.x, x + ME_LIN, sizeof m->s.ls.x);
}

/* The linear model's coefficients at the current inputs, and u. */
static LinObs lin_now(const FmuModel *m, double *u) {
    double dV;
    model_input(m, u, &dV);
    return lin_blend(m->s.lin, avsa_schedule((AvsaSchedule)m->v.schedule, dV));
}

FmuStatus model_me_derivatives(FmuInstance *fi, FmuModel *m, double t, double dx[FMU_NX]) {
    const FmuVars *v = &m->v;
    (void)fi, (void)t;
    memset(dx, 0, FMU_NX * sizeof dx[0]);
    if (v->model == PlantModel_physical) {
        AvsaRigParams p = plant_rig_params(v);
        double e[2];
        plant_rig_voltages(v, e);
        avsa_rig_derivatives(&m->s.rig, &p, e, v->F_dist, dx);
    } else if (v->model == PlantModel_linear && !m->s.lin_at_stop) {
        double u;
        LinObs o = lin_now(m, &u);
        lin_derivatives(&m->s.ls, &o, u, dx + ME_LIN);
    }
    return FMU_OK;
}

/* Linear model at a stop: y''' = b0 u - a0 y from rest, the push into the stop. */
static double lin_push(const FmuModel *m) {
    double u;
    LinObs o = lin_now(m, &u);
    return o.b[0] * u - o.a[0] * m->s.ls.x[0];
}

FmuStatus model_me_indicators(FmuInstance *fi, FmuModel *m, double t, double z[]) {
    const FmuVars *v = &m->v;
    (void)fi, (void)t;
    for (int i = 0; i < FMU_NZ; i++) z[i] = 1.0; /* the other model's: never crossed */
    if (v->model == PlantModel_physical) {
        AvsaRigParams p = plant_rig_params(v);
        AvsaRigOut o;
        double th = m->s.rig.x[RIG_TH];
        avsa_rig_outputs(&m->s.rig, &p, &o);
        z[0] = th - v->theta_limit;
        z[1] = th + v->theta_limit;
        for (int i = 0; i < 2; i++) {
            z[2 + i] = o.deflection[i];
            z[4 + i] = p.c[0] + p.c[1] * o.deflection[i];
        }
    } else if (v->model == PlantModel_linear) {
        double y = m->s.ls.x[0], lim = limit_deg(m);
        z[6] = y - lim;
        z[7] = -y - lim;
        if (m->s.lin_at_stop && y > 0.0) z[6] = lin_push(m);
        if (m->s.lin_at_stop && y < 0.0) z[7] = -lin_push(m);
    }
    return FMU_OK;
}

/* physical: the gearbox modes and limit switches at the 1 ms check times, as
 * avsa_rig_step checks them. */
static bool me_event_physical(FmuModel *m, double t, double *next_time) {
    const double dt = AVSA_RIG_MODE_DT;
    bool changed = false;
    if (fabs(t / dt - floor(t / dt + 0.5)) < 1e-6) {
        AvsaRigParams p = plant_rig_params(&m->v);
        AvsaRigState before = m->s.rig;
        avsa_rig_update_modes(&m->s.rig, &p);
        changed = memcmp(&before, &m->s.rig, sizeof before) != 0;
    }
    *next_time = (floor(t / dt + 1e-6) + 1.0) * dt;
    return changed;
}

/* linear: the inelastic stops, as step_linear makes them: the link comes to
 * rest on reaching one while moving out (the state at rest under the input of
 * that moment), and stays while the input pushes it into the stop; it leaves
 * from that rest state when the input moves it inwards. */
static bool me_event_linear(FmuModel *m) {
    double u, dx[3], y = m->s.ls.x[0], lim = limit_deg(m);
    LinObs o = lin_now(m, &u);
    lin_derivatives(&m->s.ls, &o, u, dx);
    if (!m->s.lin_at_stop && fabs(y) >= lim * (1.0 - 1e-12) && (dx[0] * y > 0.0 || fabs(y) > lim)) {
        lin_rest(&m->s.ls, &o, y > 0.0 ? lim : -lim, u);
        m->s.lin_at_stop = true;
        return true;
    }
    if (!m->s.lin_at_stop) return false;
    /* at a stop: the first derivative of the position that is not zero says where the
     * input drives the link from rest (the velocity after an input step, else the third) */
    double side = y > 0.0 ? 1.0 : -1.0, drive = side * dx[0];
    if (drive == 0.0) drive = side * lin_push(m);
    if (drive > 0.0) {
        lin_rest(&m->s.ls, &o, side * lim, u); /* held at rest under the input as it is now */
        return true;
    }
    m->s.lin_at_stop = false; /* leaves from rest under the input it had */
    return true;
}

/* hammerstein: eq. (10) at every sample time t0 + k 0.012 s with the input
 * sampled at the one before (k > 0), then the input sampled for the next; an event
 * again at a sample time samples the input again. */
static void me_event_hammerstein(FmuModel *m, double t, double *next_time) {
    double u, dV;
    model_input(m, &u, &dV);
    while (t >= m->s.me_t0 + (double)m->s.me_k * HAM_TS - 1e-9 * HAM_TS) {
        if (m->s.me_k > 0) {
            AvsaPick pick = avsa_schedule((AvsaSchedule)m->v.schedule, m->s.me_dV);
            ham_step(&m->s.hs, &m->s.ham, pick, m->s.me_u, limit_deg(m));
            m->s.stiffness_held = stiffness_of(m, m->s.me_u, m->s.me_dV);
        }
        m->s.me_u = u;
        m->s.me_dV = dV;
        m->s.me_k++;
    }
    /* an event again at the last sample time (the importer set inputs at that time after it
     * handled the sample's event): the input sampled there is the one set last */
    double last = m->s.me_t0 + (double)(m->s.me_k - 1) * HAM_TS;
    if (m->s.me_k > 0 && fabs(t - last) <= 1e-9 * HAM_TS) {
        m->s.me_u = u;
        m->s.me_dV = dV;
    }
    *next_time = m->s.me_t0 + (double)m->s.me_k * HAM_TS;
}

FmuStatus model_me_event(FmuInstance *fi, FmuModel *m, double t, bool *states_changed,
                         double *next_time) {
    FmuStatus status = warn_inputs(fi, m);
    *states_changed = false;
    *next_time = INFINITY;
    if (m->v.model == PlantModel_physical) {
        *states_changed = me_event_physical(m, t, next_time);
        return status;
    }
    if (m->v.model == PlantModel_linear) {
        double u, dV;
        *states_changed = me_event_linear(m);
        model_input(m, &u, &dV);
        m->s.stiffness_held = stiffness_of(m, u, dV);
    } else {
        me_event_hammerstein(m, t, next_time);
    }
    if (!isfinite(position_deg(m))) {
        fmu_error(fi, "the %s model's state is no longer finite at t = %g s",
                  m->v.model == PlantModel_linear ? "linear" : "hammerstein", t);
        return FMU_ERROR;
    }
    return status;
}
