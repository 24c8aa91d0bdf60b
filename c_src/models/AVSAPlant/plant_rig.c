/* plant_rig.c - see plant_rig.h (README.md, "Physical rig"). */
#include "plant_rig.h"

#include <math.h>
#include <string.h>

AvsaRigParams plant_rig_params(const FmuVars *v) {
    AvsaRigParams p;
    memset(&p, 0, sizeof p); /* switch_gate_external = 0: the rig's switches cut its motors */
    p.c[0] = v->spring_c0;
    p.c[1] = v->spring_c1;
    p.c[2] = v->spring_c2;
    p.c[3] = v->spring_c3;
    p.r_pulley = v->r_pulley;
    p.r_link = v->r_link;
    p.r_lever = v->r_lever;
    p.R_a = v->R_a;
    p.L_a = v->L_a;
    p.k_t = v->k_t;
    p.J_m = v->J_m;
    p.b_m = v->b_m;
    p.V_wind[0] = v->V_wind1;
    p.V_wind[1] = v->V_wind2;
    p.V_pay[0] = v->V_pay1;
    p.V_pay[1] = v->V_pay2;
    p.mu[0] = v->mu1;
    p.mu[1] = v->mu2;
    p.J_l = v->J_link;
    p.b_l = v->b_link;
    p.theta_lim = v->theta_limit;
    p.k_stop = v->k_stop;
    p.c_stop = v->c_stop;
    /* pre-tension: both springs where the link stiffness is stiffness_start */
    p.x_pre = avsa_spring_x_at_slope(&p, v->stiffness_start / (2.0 * v->r_link * v->r_link));
    return p;
}

FmuStatus plant_rig_check(FmuInstance *fi, const FmuVars *v) {
    const char *names[] = {"r_pulley", "r_link",    "R_a",       "L_a",  "k_t", "J_m",
                           "J_link",   "spring_c1", "spring_c3", "rtol", "atol"};
    const double vals[] = {v->r_pulley, v->r_link,    v->R_a,       v->L_a,  v->k_t, v->J_m,
                           v->J_link,   v->spring_c1, v->spring_c3, v->rtol, v->atol};
    const char *nn[] = {"b_m", "b_link", "V_wind1", "V_wind2", "V_pay1",   "V_pay2",
                        "mu1", "mu2",    "k_stop",  "c_stop",  "spring_c0"};
    const double nv[] = {v->b_m, v->b_link, v->V_wind1, v->V_wind2, v->V_pay1,   v->V_pay2,
                         v->mu1, v->mu2,    v->k_stop,  v->c_stop,  v->spring_c0};
    size_t i;
    for (i = 0; i < sizeof vals / sizeof vals[0]; i++)
        if (fmu_check_positive(fi, names[i], vals[i])) return FMU_ERROR;
    for (i = 0; i < sizeof nv / sizeof nv[0]; i++) {
        if (!(nv[i] >= 0.0) || !isfinite(nv[i])) {
            fmu_error(fi, "parameter '%s' = %g: must be finite and >= 0", nn[i], nv[i]);
            return FMU_ERROR;
        }
    }
    {
        const char *in[] = {"encoder_ppr", "motor_encoder_ppr", "max_substeps"};
        const int32_t iv[] = {v->encoder_ppr, v->motor_encoder_ppr, v->max_substeps};
        for (i = 0; i < sizeof iv / sizeof iv[0]; i++) {
            if (iv[i] < 1) {
                fmu_error(fi, "parameter '%s' = %d: must be >= 1", in[i], (int)iv[i]);
                return FMU_ERROR;
            }
        }
    }
    return FMU_OK;
}

static double saturate(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

void plant_rig_voltages(const FmuVars *v, double e[2]) {
    if (v->input_mode == InputMode_drivers) {
        e[0] = saturate(v->drive1, v->V_limit);
        e[1] = saturate(v->drive2, v->V_limit);
    } else {
        avsa_rig_voltages(saturate(v->V1, v->V_limit), saturate(v->V2, v->V_limit), e);
    }
}

double encoder_quantum(int32_t ppr) { return 2.0 * 3.14159265358979323846 / (double)ppr; }

double encoder_counts(int32_t ppr, double angle) { return floor(angle / encoder_quantum(ppr)); }
