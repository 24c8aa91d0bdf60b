/* rig_model.c - the rig firmware: AVSAPlant's interface (its model.toml, so
 * AVSAPlantProxy talks to it) over the rig's hardware (rig_board.h) instead of
 * a model. A step turns the inputs into the two drivers' voltages exactly as
 * AVSAPlant's model = physical does (input_mode voltages or drivers, V_limit),
 * drives them for h (the limit switches gate them on the board), and the
 * outputs are the sensors: the encoders' counts plus their homing offsets
 * times the count's angle, the load cell's ADC count times its LSB, the
 * switches. What a real rig cannot measure comes from a simulated rig's truth,
 * or from the sensors (README.md, "Outputs"). */
#include <stdio.h>
#include <string.h>

#include "avsa_map.h"
#include "board.h"
#include "fmu_model.h"
#include "plant_rig.h"
#include "rig_board.h"

static double saturate(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

void model_reset(FmuModel *m) { memset(&m->s, 0, sizeof m->s); }

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    const FmuVars *v = &m->v;
    const char *why;
    if (v->model != PlantModel_physical) {
        fmu_error(fi, "parameter 'model': this is the rig's firmware, the physical rig itself;"
                      " set model = physical (the identified models run in AVSAPlant.fmu)");
        return FMU_ERROR;
    }
    if (!(v->V_limit > 0.0)) {
        fmu_error(fi, "parameter 'V_limit' = %g V: must be > 0 (the rig's motors take 12 V)",
                  v->V_limit);
        return FMU_ERROR;
    }
    if (!(v->theta_limit > 0.0) || !(fabs(v->theta0) <= v->theta_limit)) {
        fmu_error(fi, "parameters 'theta_limit' = %g rad, 'theta0' = %g rad: need theta_limit > 0"
                      " and |theta0| <= theta_limit", v->theta_limit, v->theta0);
        return FMU_ERROR;
    }
    if (!(v->stiffness_start > 0.0)) {
        fmu_error(fi, "parameter 'stiffness_start' = %g: must be > 0", v->stiffness_start);
        return FMU_ERROR;
    }
    if (plant_rig_check(fi, v) != FMU_OK) return FMU_ERROR;
    why = board_rig_check(v);
    if (why) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    const FmuVars *v = &m->v;
    AvsaRigParams p;
    AvsaRigState rest;
    (void)t0;
    if (model_check(fi, m) != FMU_OK) return FMU_ERROR;
    /* homing: the rig stands at rest at theta0, where the physical model starts */
    p = plant_rig_params(v);
    avsa_rig_rest(&rest, &p, v->theta0);
    m->s.link_home = (int32_t)encoder_counts(v->encoder_ppr, rest.x[RIG_TH]);
    m->s.motor_home[0] = (int32_t)encoder_counts(v->motor_encoder_ppr, rest.x[RIG_Q1]);
    m->s.motor_home[1] = (int32_t)encoder_counts(v->motor_encoder_ppr, rest.x[RIG_Q2]);
    m->s.warned[0] = m->s.warned[1] = false;
    board_rig_start(v);
    return FMU_OK;
}

static double reading(int32_t ppr, int32_t home, int32_t count) {
    return encoder_quantum(ppr) * (double)(home + count);
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuVars *v = &m->v;
    RigSense s;
    (void)fi, (void)t;
    avsa_combine(saturate(v->V1, v->V_limit), saturate(v->V2, v->V_limit), &v->u, &v->dV);
    board_rig_sense(&s);
    v->theta_measured = reading(v->encoder_ppr, m->s.link_home, s.link);
    v->motor_encoder1 = reading(v->motor_encoder_ppr, m->s.motor_home[0], s.motor[0]);
    v->motor_encoder2 = reading(v->motor_encoder_ppr, m->s.motor_home[1], s.motor[1]);
    v->link_torque = (double)(s.load_cell - RIG_ADC_COUNTS / 2) * RIG_LOAD_LSB;
    v->limit_cw = s.limit_cw != 0;
    v->limit_ccw = s.limit_ccw != 0;
    if (s.has_truth) {
        v->theta = s.truth.theta;
        v->stiffness = s.truth.stiffness;
        v->tendon_force1 = s.truth.tension[0];
        v->tendon_force2 = s.truth.tension[1];
        v->current1 = s.truth.current[0];
        v->current2 = s.truth.current[1];
        v->motor_angle1 = s.truth.motor_angle[0];
        v->motor_angle2 = s.truth.motor_angle[1];
        v->substeps = s.truth.substeps;
        v->at_limit = fabs(v->theta) >= v->theta_limit;
    } else { /* a real rig: the encoder for the angle, eq. (4) of dV for the stiffness */
        bool cw = v->stiffness_branch == StiffnessBranch_direction ? v->u < 0.0
                                                                   : v->theta_measured > 0.0;
        v->theta = v->theta_measured;
        v->stiffness = avsa_stiffness_from_dv(cw ? AVSA_CW : AVSA_CCW, v->dV);
        v->tendon_force1 = v->tendon_force2 = 0.0;
        v->current1 = v->current2 = 0.0;
        v->motor_angle1 = v->motor_encoder1;
        v->motor_angle2 = v->motor_encoder2;
        v->substeps = 0;
        v->at_limit = v->limit_cw || v->limit_ccw;
    }
    return FMU_OK;
}

static void warn_saturation(FmuInstance *fi, FmuModel *m, int i, const char *name, double value,
                            FmuStatus *status) {
    if (m->s.warned[i] || fabs(value) <= m->v.V_limit) return;
    fmu_warning(fi, "input %s = %g V is outside +-V_limit = %g V: saturated (reported once for %s)",
                name, value, m->v.V_limit, name);
    m->s.warned[i] = true;
    *status = FMU_WARNING;
}

FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    const FmuVars *v = &m->v;
    FmuStatus status = FMU_OK;
    double e[2];
    const char *why;
    if (!(h > 0.0)) {
        fmu_error(fi, "communication step %g s refused: must be > 0", h);
        return FMU_ERROR;
    }
    plant_rig_voltages(v, e);
    if (v->input_mode == InputMode_drivers) {
        warn_saturation(fi, m, 0, "drive1", v->drive1, &status);
        warn_saturation(fi, m, 1, "drive2", v->drive2, &status);
    } else {
        warn_saturation(fi, m, 0, "V1", v->V1, &status);
        warn_saturation(fi, m, 1, "V2", v->V2, &status);
    }
    why = board_rig_drive(e, v->F_dist, t, h);
    if (why) {
        fmu_discard(fi, "rig: step from t = %.9g s to %.9g s not completed: %s", t, t + h, why);
        return FMU_DISCARD;
    }
    return status;
}

/* fw_main.c's watchdog: no frame for too long puts the motors at 0 V. */
void fw_watchdog_safe(void) {
    static const char text[] = "hil-rig: watchdog: both motors at 0 V\n";
    board_rig_off();
    board_debug_write(text, sizeof text - 1);
}
