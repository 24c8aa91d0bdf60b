/* pid_sched.c - see pid_sched.h */
#include "pid_sched.h"

#include <math.h>
#include <stdint.h>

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

/* eq. 10's statics of the blended model: f(u) = r1 u + r2 u^2 + r3 u^3 - (1 + a1 + a2 + a3) theta */
static double statics(const double *m, double theta, double u) {
    return ((m[5] * u + m[4]) * u + m[3]) * u - (1.0 + m[0] + m[1] + m[2]) * theta;
}

/* eq. 10's coefficients blended at dV as the plant blends its models: a1 a2 a3 r1 r2 r3 */
static void blended(const HamTable *t, double dV, double m[6]) {
    AvsaPick p = avsa_schedule(AVSA_SCHEDULE_INTERPOLATE, dV);
    int j;
    for (j = 0; j < 3; j++) {
        m[j] = t->m[p.lo].a[j];
        m[3 + j] = t->m[p.lo].r[j];
        if (p.w > 0.0) {
            m[j] += p.w * (t->m[p.lo + 1].a[j] - m[j]);
            m[3 + j] += p.w * (t->m[p.lo + 1].r[j] - m[3 + j]);
        }
    }
}

static double slope(const double *m, double u) { return m[3] + (2.0 * m[4] + 3.0 * m[5] * u) * u; }

/* A window [lo, hi] around the one zero of the static slope (a quadratic) strictly
 * between a and b, outside which the slope evaluated in doubles has its true sign,
 * which is negative on a's side: so a bisection may decide every midpoint outside the
 * window by its position alone. 0 when that cannot be shown (no single simple zero
 * there, or a slope too flat for the rounding error bound): then evaluate them all. */
static int slope_window(const double *m, double a, double b, double *lo, double *hi) {
    const double eps = 2.220446049250313e-16;
    double A = 3.0 * m[5], B = 2.0 * m[4], C = m[3], x0 = fmin(a, b), x1 = fmax(a, b);
    double U = fmax(fabs(a), fabs(b)), S = fabs(C) + fabs(B) * U + fabs(A) * U * U;
    double roots[2], r, d, floor_;
    int n = 0, k;
    if (A == 0.0) {
        if (B == 0.0) return 0;
        roots[n++] = -C / B;
    } else {
        double disc = B * B - 4.0 * A * C, q;
        if (!(disc > 0.0)) return 0;
        q = -0.5 * (B + (B < 0.0 ? -sqrt(disc) : sqrt(disc)));
        roots[n++] = q / A;
        if (q != 0.0) roots[n++] = C / q;
    }
    for (k = 0, r = 0.0, d = 0.0; k < n; k++)
        if (roots[k] > x0 && roots[k] < x1) r = roots[k], d += 1.0;
    if (d != 1.0 || (n == 2 && fabs(roots[0] - roots[1]) <= 1e-3 * (x1 - x0))) return 0;
    /* the rounding error of slope() is below 5 eps S to first order (five roundings on the
     * r3 term, three on r2's, one on r1's), taken as 8 eps S; the window's half width is where
     * the slope's true value |slope'(r)| d reaches 16 times that (plus the error of r), and
     * the checks below ask for 64 eps S, 8 times the bound, everywhere outside it */
    floor_ = 64.0 * eps * S;
    d = 16.0 * 8.0 * eps * S / fabs(2.0 * A * r + B) + 64.0 * eps * fabs(r);
    if (!(d < 1e-3 * (x1 - x0))) return 0;
    *lo = r - d;
    *hi = r + d;
    /* outside the window the true |slope| is at least its value at the window's edges,
     * at the interval's ends and at the vertex (if there): each must exceed floor_ (far
     * above the rounding error) and have the right sign */
    if (!(slope(m, a) < -floor_ && slope(m, b) > floor_)) return 0;
    if (!(fabs(slope(m, *lo)) > floor_ && fabs(slope(m, *hi)) > floor_)) return 0;
    if (A != 0.0) {
        double v = -B / (2.0 * A);
        if (v > x0 && v < x1 && (v < *lo || v > *hi) && !(fabs(slope(m, v)) > floor_)) return 0;
    }
    return (slope(m, *lo) < 0.0) == (a < b); /* negative on a's side of the zero */
}

/* The bisection's state after K halvings of [a0, 0], when its first K midpoints all fall
 * outside the window [lo, hi] and are therefore decided by their side: the level-K cell of
 * the grid a0 j / 2^K that holds the window, a on a0's side. Valid when a0's significand has
 * few enough bits that every point of the grid and every sum of two neighbours is a double
 * (K <= 52 - its bits): then each midpoint the loop computes is the grid point itself, and a
 * window strictly inside one level-K cell meets no midpoint of the levels before. Returns K
 * (0: no such jump, the loop starts from [a0, 0]); the loop then goes on from there, its
 * midpoints exact (strictly inside the bracket) up to level *exact = 52 - those bits. */
static int grid_jump(double a0, double lo, double hi, double *a, double *b, int *exact) {
    int ea, ew, K, sig = 53;
    double t, f = frexp(fabs(a0), &ea);
    uint64_t mant = (uint64_t)ldexp(f, 53);
    while (sig > 0 && !(mant & 1u)) mant >>= 1, sig--;
    frexp(hi - lo, &ew);
    K = ea - ew - 4; /* a cell at least 8 windows wide */
    *exact = 52 - sig;
    if (K > 52 - sig) K = 52 - sig;
    if (K > 63) K = 63;
    if (!(hi > lo) || ea - K < -1000) return 0;
    t = (0.5 * (lo + hi)) / a0; /* the window's place in (0, 1) from 0 to a0: a first guess */
    if (!(t > 0.0 && t < 1.0)) return 0;
    for (; K > 0; K--) {
        uint64_t j = (uint64_t)ldexp(t, K), top = (uint64_t)1 << K;
        double p, q;
        if (j >= top) j = top - 1;
        p = ldexp(a0 * (double)(j + 1), -K); /* exact: at most 53 significant bits */
        q = j ? ldexp(a0 * (double)j, -K) : 0.0; /* the end 0 itself, not -0 */
        if (a0 < 0.0 ? (p < lo && hi < q) : (q < lo && hi < p)) {
            *a = p;
            *b = q;
            return K;
        }
    }
    return 0;
}

/* the zero of the static slope between a (slope < 0) and b (slope >= 0) by bisection:
 * 64 halvings; a midpoint outside slope_window() is decided by its side, the others by
 * the slope's sign, and once a and b are neighbouring doubles nothing changes any more.
 * With b = 0 the halvings that only approach the window are skipped (grid_jump); after
 * that jump every midpoint is evaluated (the few outside the window give their side, as
 * the window shows), and none can meet an end while the grid is exact.
 * The result is the plain 64-step bisection's, bit for bit, at a fraction of the cost
 * (the firmware's worst step is a dV change: tests/test_pid_sched_bisection.py). */
static double slope_zero(const double *m, double a, double b) {
    double lo = 0.0, hi = 0.0, r3x3 = 3.0 * m[5], r2x2 = 2.0 * m[4];
    int it = 0, exact = 0, window = slope_window(m, a, b, &lo, &hi);
    if (window && b == 0.0) it = grid_jump(a, lo, hi, &a, &b, &exact);
    if (it > 0) window = 0;
    else exact = 0;
    for (; it < 64; it++) {
        double c = 0.5 * (a + b);
        int negative;
        if (it >= exact && (c == a || c == b)) break;
        if (window && (c < lo || c > hi)) negative = (c < lo) == (a < b);
        else negative = m[3] + (r2x2 + r3x3 * c) * c < 0.0; /* slope(m, c), the same bits */
        if (negative) a = c;
        else b = c;
    }
    return a;
}

/* The ends u- < 0 < u+ of the two outer branches [-v_max, u-] and [u+, v_max]: the zeros of
 * the static slope, or 0 where the slope at 0 is already negative. */
static void branch_ends(const double *m, double v_max, double *u_neg, double *u_pos) {
    bool dead_zone = slope(m, 0.0) >= 0.0;
    *u_neg = dead_zone ? slope_zero(m, -v_max, 0.0) : 0.0;
    *u_pos = dead_zone ? slope_zero(m, v_max, 0.0) : 0.0;
}

/* the statics and the slope at u from the cache's constants: the same bits as statics(m, 0, u)
 * and slope(m, u) */
static double cached_statics(const InverseCache *ic, double u) {
    return ((ic->m[5] * u + ic->m[4]) * u + ic->m[3]) * u - ic->theta0;
}

static double cached_slope(const InverseCache *ic, double u) {
    return ic->m[3] + (ic->r2x2 + ic->r3x3 * u) * u;
}

/* The blended statics at dV, kept while dV stays, and their limits at -v_max and +v_max
 * (the first knot of branch 0 and the last of branch 1, the same bits). */
static InverseCache *inverse_cache(const HamTable *t, double dV, double v_max, InverseCache *ic) {
    if (ic->valid && ic->dV == dV && ic->v_max == v_max) return ic;
    blended(t, dV, ic->m);
    ic->r3x3 = 3.0 * ic->m[5];
    ic->r2x2 = 2.0 * ic->m[4];
    ic->theta0 = (1.0 + ic->m[0] + ic->m[1] + ic->m[2]) * 0.0;
    ic->dV = dV;
    ic->v_max = v_max;
    ic->w_hi = cached_statics(ic, -v_max);
    ic->w_lo = cached_statics(ic, v_max);
    ic->branch_ready[0] = ic->branch_ready[1] = 0;
    ic->knot_ready[0] = ic->knot_ready[1] = 0;
    ic->valid = 1;
    return ic;
}

/* The ends of one monotonic outer branch (0: [-v_max, u-], 1: [u+, v_max]), found when a
 * step first needs it: a step at a new dV solves on one branch, so it pays for one. */
static void branch_ready(InverseCache *ic, int b) {
    if (!ic->branch_ready[b]) {
        const double *m = ic->m;
        bool dead_zone = slope(m, 0.0) >= 0.0;
        double v = ic->v_max, end = dead_zone ? slope_zero(m, b == 0 ? -v : v, 0.0) : 0.0;
        ic->u_end[b][0] = b == 0 ? -v : end;
        ic->u_end[b][1] = b == 0 ? end : v;
        ic->branch_ready[b] = 1;
    }
}

/* Knot j of branch b: the j-th of INVERSE_KNOTS + 1 equally spaced voltages of the branch
 * [u0, u1] (decreasing statics) and its statics, made when a solve first reads it. */
static double knot(InverseCache *ic, int b, int j) {
    if (!(ic->knot_ready[b] & (1u << j))) {
        double u0 = ic->u_end[b][0], u1 = ic->u_end[b][1];
        double u = j == INVERSE_KNOTS ? u1 : u0 + (u1 - u0) * ((double)j / INVERSE_KNOTS);
        ic->u_knot[b][j] = u;
        ic->w_knot[b][j] = cached_statics(ic, u);
        ic->knot_ready[b] |= 1u << j;
    }
    return ic->w_knot[b][j];
}

/* The root of statics = w on branch b, whose knots bracket it, w[0] >= w > w[n]: the knot
 * interval by bisection of the knots, its chord as the first guess, then four Newton steps
 * kept inside the interval (quadratic convergence from the chord's ~0.1 V reaches the
 * double's precision in three; the fourth is the margin). A fixed number of steps: the
 * result depends on (dV, w) only, so the FMU, the batch evaluator and the firmware agree. */
static double branch_root(InverseCache *ic, int bi, double w) {
    int lo = 0, hi = INVERSE_KNOTS, it;
    double u, a, b, w_lo, w_hi;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (knot(ic, bi, mid) >= w) lo = mid;
        else hi = mid;
    }
    w_lo = knot(ic, bi, lo);
    w_hi = knot(ic, bi, hi);
    a = ic->u_knot[bi][lo];
    b = ic->u_knot[bi][hi];
    u = a + (w - w_lo) * (b - a) / (w_hi - w_lo);
    for (it = 0; it < 4; it++) {
        double k = cached_slope(ic, u), next;
        if (!(k < 0.0)) break;
        next = u - (cached_statics(ic, u) - w) / k;
        u = next < a ? a : (next > b ? b : next);
    }
    return u;
}

double sched_static_inverse_cached(const HamTable *t, double dV, double w, double v_max,
                                   InverseCache *ic) {
    InverseCache *c;
    if (w == 0.0) return 0.0;
    c = inverse_cache(t, dV, v_max, ic);
    if (w > 0.0) {
        if (w >= c->w_hi) return -v_max;
        branch_ready(c, 0);
        return branch_root(c, 0, w);
    }
    if (w <= c->w_lo) return v_max;
    branch_ready(c, 1);
    return branch_root(c, 1, w);
}

int sched_inverse_check(const HamTable *t, double v_max) {
    int i;
    for (i = 0; i < AVSA_NMODELS; i++) {
        double m[6] = {t->m[i].a[0], t->m[i].a[1], t->m[i].a[2],
                       t->m[i].r[0], t->m[i].r[1], t->m[i].r[2]};
        double u_neg, u_pos;
        int j;
        if (!(slope(m, -v_max) < 0.0 && slope(m, v_max) < 0.0 && statics(m, 0.0, -v_max) > 0.0 &&
              statics(m, 0.0, v_max) < 0.0))
            return i + 1;
        /* each branch monotonic: the slope stays negative on it (a hump inside would not be) */
        branch_ends(m, v_max, &u_neg, &u_pos);
        for (j = 0; j < 96; j++) {
            double f = (double)j / 96.0;
            if (!(slope(m, -v_max + f * (u_neg + v_max)) < 0.0) ||
                !(slope(m, v_max - f * (v_max - u_pos)) < 0.0))
                return i + 1;
        }
    }
    return 0;
}

int sched_holding_voltage(const HamTable *t, double dV, double theta_deg, double u0, double v_max,
                          double *u) {
    double m[6], step = v_max / 48.0, best = 0.0, lo, flo; /* 96 intervals: 0.25 V at 12 V */
    int j, found = 0, n = 96;
    blended(t, dV, m);
    lo = -v_max;
    flo = statics(m, theta_deg, lo);
    for (j = 1; j <= n; j++) {
        double hi = -v_max + j * step, fhi;
        if (hi > v_max) hi = v_max;
        fhi = statics(m, theta_deg, hi);
        if ((flo <= 0.0) != (fhi <= 0.0)) {
            double a = lo, b = hi, fa = flo, r, k;
            int it;
            for (it = 0; it < 60; it++) {
                double c = 0.5 * (a + b), fc = statics(m, theta_deg, c);
                if ((fc <= 0.0) == (fa <= 0.0)) {
                    a = c;
                    fa = fc;
                } else {
                    b = c;
                }
            }
            r = 0.5 * (a + b);
            k = m[3] + (2.0 * m[4] + 3.0 * m[5] * r) * r;
            if (k < 0.0 && (!found || fabs(r - u0) < fabs(best - u0))) {
                best = r;
                found = 1;
            }
        }
        lo = hi;
        flo = fhi;
        if (hi >= v_max) break;
    }
    if (found) *u = best;
    return found ? 0 : -1;
}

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
    s->dv_prev = dV;
    lp_alpha_cache_init(&s->gain_alpha);
    lp_alpha_cache_init(&s->switch_alpha);
    s->inverse.valid = 0;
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

/* The integrator preset at a dV jump (u: this sample's command without it):
 *   holding:    x_I += u*(dV, theta) - u          the command is the new model's holding voltage
 *   continuous: x_I += u(k-1) - u                 the command of the last sample goes on
 *   shift:      x_I += u*(dV, theta_ref) - u*(dV(k-1), theta_ref)
 *               the integral moves by the change of holding voltage and keeps what it has
 *               learnt beyond the model (its error, a load)
 * u*: sched_holding_voltage on the configured models. No root within +-v_max: no preset. */
static double preset(const SchedConfig *c, const SchedState *s, double dV, double theta_deg,
                     double theta_ref_deg, double u, PidState *pid) {
    double target, from = u;
    if (c->preset != SCHED_PRESET_HOLDING && c->preset != SCHED_PRESET_CONTINUOUS &&
        c->preset != SCHED_PRESET_SHIFT)
        return u;
    if (!(fabs(dV - s->dv_prev) >= c->preset_jump)) return u;
    if (c->preset == SCHED_PRESET_CONTINUOUS) {
        target = s->u_prev;
    } else if (c->preset == SCHED_PRESET_HOLDING) {
        if (sched_holding_voltage(&c->statics_model, dV, theta_deg, u, c->v_max, &target) != 0)
            return u;
    } else if (sched_holding_voltage(&c->statics_model, dV, theta_ref_deg, u, c->v_max, &target) !=
                   0 ||
               sched_holding_voltage(&c->statics_model, s->dv_prev, theta_ref_deg, u, c->v_max,
                                     &from) != 0) {
        return u;
    }
    pid->integ += target - from;
    return u + (target - from);
}

static double gaham(const SchedConfig *c, const SchedState *s, double theta_ref_deg, double dV,
                    double e, SchedOut *out, SchedState *next) {
    PidGains target;
    double u;
    next->amp = amplitude(c, s->amp, theta_ref_deg);
    target = gain_table_lookup(&c->table, dV, next->amp);
    next->g = smooth(&s->g, &target, lp_alpha_cached(&next->gain_alpha, c->gain_tau, c->Ts));
    out->A_r = next->amp;
    out->g = next->g;
    out->active = 0;
    out->soft = false;
    if (c->inverse) {
        const InverseCache *ic = inverse_cache(&c->statics_model, dV, c->v_max, &next->inverse);
        double w = pid_sample_range(&s->pid[0], &next->g, e, c->Ts, c->aw, ic->w_lo, ic->w_hi,
                                    &next->pid[0]);
        out->w = w;
        return sched_static_inverse_cached(&c->statics_model, dV, w, c->v_max, &next->inverse);
    }
    u = pid_sample(&s->pid[0], &next->g, e, c->Ts, c->aw, c->v_max, &next->pid[0]);
    return preset(c, s, dV, theta_ref_deg - e, theta_ref_deg, u, &next->pid[0]);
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
    out->w = 0.0;
    out->u_raw = c->mode == SCHED_SWITCHING ? ls(c, s, dV, e, out, &n)
                                            : gaham(c, s, theta_ref_deg, dV, e, out, &n);
    n.u_prev = out->u_raw;
    n.dv_prev = dV;
    avsa_split(out->u_raw, dV, c->v_max, &out->V1, &out->V2);
    out->u = clamp(out->u_raw, -c->v_max, c->v_max);
    *next = n;
}
