/* pid23.h - the paper's discrete PID, eq. (23), and the one-pole smoothing
 * filter used for eq. (25) and eq. (22). Plain C, no FMI: the PIDScheduler FMU
 * and the tuning's batch evaluator run this same code.
 *
 * Units are the paper's: error e in degrees (CW positive), output in volts, so
 * P in V/deg, I in V/(deg s), D in V s/deg, N in 1/s.
 *
 * eq. (23): G(q^-1) = P + (I Ts/2)(1 + q^-1)/(1 - q^-1) + D N / (1 + (N Ts/2)(1 + q^-1)/(1 - q^-1))
 * realised with the gains inside the two states (bumpless when gains vary):
 *   x_I(k) = x_I(k-1) + I (Ts/2) (e(k) + e(k-1))
 *   x_D(k) = ((1 - a) x_D(k-1) + D N (e(k) - e(k-1))) / (1 + a),   a = N Ts / 2
 *   u(k)   = P e(k) + x_I(k) + x_D(k)
 * With constant gains this is exactly eq. (23) with zero initial conditions.
 */
#ifndef PID23_H
#define PID23_H

typedef struct {
    double P, I, D, N; /* V/deg, V/(deg s), V s/deg, 1/s */
} PidGains;

typedef struct {
    double integ;  /* x_I, V */
    double deriv;  /* x_D, V */
    double e_prev; /* e(k-1), deg */
} PidState;

typedef enum {
    PID_AW_NONE = 1, /* the paper: integrate always */
    PID_AW_CLAMP = 2 /* conditional integration: hold x_I while |u| > v_max and the
                         increment would push u further out */
} PidAntiWindup;

void pid_reset(PidState *s);

/* u(k) (unsaturated, V) for the error e (deg) of this sample; the state after
 * the sample goes to *next (s is not changed; next may equal s). */
double pid_sample(const PidState *s, const PidGains *g, double e, double Ts, PidAntiWindup aw,
                  double v_max, PidState *next);
/* The same with the output range [lo, hi] for the clamping anti-windup
 * (pid_sample is this with [-v_max, v_max]). */
double pid_sample_range(const PidState *s, const PidGains *g, double e, double Ts, PidAntiWindup aw,
                        double lo, double hi, PidState *next);

/* One-pole low-pass with unit DC gain and no delay,
 *   y(k) = y(k-1) + (1 - alpha) (x(k) - y(k-1)),   alpha = exp(-Ts / tau)
 * i.e. (1 - alpha) / (1 - alpha q^-1): the pole of 1/(1 + tau s) matched at Ts.
 * tau = 0 gives alpha = 0 (y = x). */
double lp_alpha(double tau, double Ts);
/* lp_alpha of the last (tau, Ts) asked for: the exp is computed again only when
 * they change, which for a controller means once (it is most of a sample's cost). */
typedef struct {
    double tau, Ts, alpha;
} LpAlphaCache;
void lp_alpha_cache_init(LpAlphaCache *m);
double lp_alpha_cached(LpAlphaCache *m, double tau, double Ts);
double lp_step(double y_prev, double x, double alpha);

#endif
