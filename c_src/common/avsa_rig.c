/* avsa_rig.c - the physical AVSA rig (avsa_rig.h): equations of motion and the
 * stuck / moving logic of the worm gearboxes. */
#include <math.h>
#include <string.h>

#include "avsa_rig.h"

/* the direction in which motor i winds its tendon (common frame, CCW +) */
static const int WIND_DIR[2] = {+1, -1};

typedef struct {
    const AvsaRigParams *p;
    double e[2];
    double F_dist;
    int moving[2];
} RigCtx;

double avsa_spring_force(const AvsaRigParams *p, double x) {
    const double *c = p->c;
    if (x >= 0.0) return c[0] + x * (c[1] + x * (c[2] + x * c[3]));
    /* tangent continuation below x = 0 until the force reaches zero */
    double f = c[0] + c[1] * x;
    return f > 0.0 ? f : 0.0;
}

double avsa_spring_slope(const AvsaRigParams *p, double x) {
    const double *c = p->c;
    if (x >= 0.0) return c[1] + x * (2.0 * c[2] + 3.0 * c[3] * x);
    return c[0] + c[1] * x > 0.0 ? c[1] : 0.0;
}

double avsa_spring_x_at_slope(const AvsaRigParams *p, double k) {
    const double *c = p->c;
    double a = 3.0 * c[3], b = 2.0 * c[2], cc = c[1] - k;
    double disc = b * b - 4.0 * a * cc;
    if (!(a > 0.0) || disc < 0.0) return 0.0;
    double x = (-b + sqrt(disc)) / (2.0 * a);
    return x > 0.0 ? x : 0.0;
}

static void deflections(const AvsaRigParams *p, const double *x, double d[2]) {
    d[0] = p->x_pre + p->r_pulley * x[RIG_Q1] + p->r_link * x[RIG_TH];
    d[1] = p->x_pre - p->r_pulley * x[RIG_Q2] - p->r_link * x[RIG_TH];
}

/* Torque (N.m, >= 0) that resists motor i moving in direction s. Winding
 * against the tendon: friction and the tendon load, the worm's friction
 * growing with that load (mu). Paying out: the tendon's pull cannot drive a
 * self-locking worm, so it does not help; only friction is left. */
static double resisting(const AvsaRigParams *p, int i, int s, double tension) {
    double k = p->k_t / p->R_a;
    if (s == WIND_DIR[i]) return k * p->V_wind[i] + (1.0 + p->mu[i]) * p->r_pulley * tension;
    return k * p->V_pay[i];
}

static double stop_torque(const AvsaRigParams *p, double th, double om) {
    double pen = 0.0, tq;
    if (th > p->theta_lim) pen = th - p->theta_lim;
    else if (th < -p->theta_lim) pen = th + p->theta_lim;
    if (pen == 0.0) return 0.0;
    tq = -(p->k_stop * pen + p->c_stop * om);
    /* a contact pushes, never pulls */
    if (pen > 0.0 && tq > 0.0) tq = 0.0;
    if (pen < 0.0 && tq < 0.0) tq = 0.0;
    return tq;
}

static void rig_rhs(double t, const double *x, double *dx, void *vctx) {
    const RigCtx *c = vctx;
    const AvsaRigParams *p = c->p;
    double d[2], F[2];
    int i;
    (void)t;
    deflections(p, x, d);
    for (i = 0; i < 2; i++) {
        double I = x[RIG_I1 + i], w = x[RIG_W1 + i];
        int s = c->moving[i];
        F[i] = avsa_spring_force(p, d[i]);
        dx[RIG_I1 + i] = (c->e[i] - p->R_a * I - p->k_t * w) / p->L_a;
        if (s != 0) {
            dx[RIG_Q1 + i] = w;
            dx[RIG_W1 + i] = (p->k_t * I - p->b_m * w - s * resisting(p, i, s, F[i])) / p->J_m;
        } else {
            dx[RIG_Q1 + i] = 0.0;
            dx[RIG_W1 + i] = 0.0;
        }
    }
    dx[RIG_TH] = x[RIG_OM];
    dx[RIG_OM] = (p->r_link * (F[1] - F[0]) + p->r_lever * c->F_dist - p->b_l * x[RIG_OM] +
                  stop_torque(p, x[RIG_TH], x[RIG_OM])) /
                 p->J_l;
}

void avsa_rig_rest(AvsaRigState *s, const AvsaRigParams *p, double theta0) {
    memset(s, 0, sizeof *s);
    s->x[RIG_TH] = theta0;
    /* motor angles that leave both springs at x_pre with the link at theta0 */
    s->x[RIG_Q1] = -p->r_link * theta0 / p->r_pulley;
    s->x[RIG_Q2] = -p->r_link * theta0 / p->r_pulley;
}

void avsa_rig_voltages(double V1, double V2, double e[2]) {
    double sgn = V1 >= V2 ? 1.0 : -1.0;
    e[0] = sgn * V1;
    e[1] = sgn * V2;
}

/* Mode changes at a sub-interval boundary: a moving gearbox that has come to
 * rest (or reversed) sticks; a stuck one breaks away when the motor torque
 * beats what resists it in the direction it pushes. */
static void update_modes(AvsaRigState *s, const AvsaRigParams *p) {
    double d[2];
    int i;
    double th = s->x[RIG_TH];
    s->switch_hit = th >= p->theta_lim ? 1 : (th <= -p->theta_lim ? -1 : 0);
    deflections(p, s->x, d);
    for (i = 0; i < 2; i++) {
        double *w = &s->x[RIG_W1 + i];
        if (s->moving[i] != 0 && *w * s->moving[i] <= 0.0) {
            s->moving[i] = 0;
            *w = 0.0;
        }
        if (s->moving[i] == 0) {
            double D = p->k_t * s->x[RIG_I1 + i];
            int dir = D > 0.0 ? 1 : (D < 0.0 ? -1 : 0);
            if (dir != 0 && fabs(D) > resisting(p, i, dir, avsa_spring_force(p, d[i])))
                s->moving[i] = dir;
        }
    }
}

void avsa_rig_update_modes(AvsaRigState *s, const AvsaRigParams *p) { update_modes(s, p); }

/* The voltages over the next interval: a pressed limit switch cuts the voltage
 * that drives further into it; and the gearboxes' modes. */
static void interval_inputs(const AvsaRigState *s, const AvsaRigParams *p, const double e[2],
                            RigCtx *c) {
    for (int i = 0; i < 2; i++) {
        c->e[i] = e[i];
        /* a pressed limit switch cuts the voltage that drives further into it, unless the
         * board's firmware gates the switches itself (the rig firmware's simulated rig) */
        if (!p->switch_gate_external && s->switch_hit > 0 && c->e[i] < 0.0) c->e[i] = 0.0;
        if (!p->switch_gate_external && s->switch_hit < 0 && c->e[i] > 0.0) c->e[i] = 0.0;
        c->moving[i] = s->moving[i];
    }
}

void avsa_rig_derivatives(const AvsaRigState *s, const AvsaRigParams *p, const double e[2],
                          double F_dist, double dx[AVSA_RIG_NX]) {
    RigCtx c;
    c.p = p;
    c.F_dist = F_dist;
    interval_inputs(s, p, e, &c);
    rig_rhs(0.0, s->x, dx, &c);
}

Rk45Result avsa_rig_step(AvsaRigState *s, const AvsaRigParams *p, const double e[2], double F_dist,
                         double t, double h, const Rk45Options *opt) {
    const double t_end = t + h, eps = 1e-9 * AVSA_RIG_MODE_DT;
    double ta = t;
    RigCtx c;
    if (!(h > 0.0) || !isfinite(t) || !isfinite(h)) return RK45_BAD_ARGUMENT;
    c.p = p;
    c.F_dist = F_dist;
    s->substeps = 0;
    while (ta < t_end - eps) {
        /* the next mode check: the next multiple of AVSA_RIG_MODE_DT, or the step's end */
        double tb = (floor(ta / AVSA_RIG_MODE_DT + 1e-6) + 1.0) * AVSA_RIG_MODE_DT;
        double x[AVSA_RIG_NX];
        Rk45Stats st;
        Rk45Result r;
        if (tb > t_end - eps) tb = t_end;
        update_modes(s, p);
        interval_inputs(s, p, e, &c);
        memcpy(x, s->x, sizeof x);
        r = rk45_integrate(rig_rhs, &c, AVSA_RIG_NX, x, ta, tb, opt, &s->h_next, &st);
        s->substeps += st.accepted;
        if (r != RK45_OK) return r;
        memcpy(s->x, x, sizeof x);
        ta = tb;
    }
    return RK45_OK;
}

void avsa_rig_outputs(const AvsaRigState *s, const AvsaRigParams *p, AvsaRigOut *o) {
    int i;
    deflections(p, s->x, o->deflection);
    for (i = 0; i < 2; i++) o->tension[i] = avsa_spring_force(p, o->deflection[i]);
    o->link_torque = p->r_link * (o->tension[1] - o->tension[0]);
    o->stiffness =
        p->r_link * p->r_link *
        (avsa_spring_slope(p, o->deflection[0]) + avsa_spring_slope(p, o->deflection[1]));
}
