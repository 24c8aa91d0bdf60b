/* adaptive_core.h - Sastry's adaptive input-output linearization for the
 * flexible joint (thesis ch. 3, eqs. 3.2.10-3.2.16), relative degree 4.
 * Plain C, no FMI.
 *
 * Plant model (thesis 2.0.8-2.0.12) with unknown stiffness K:
 *   y = q,  y'' = -a sin q - tau_e/M,  a = m g L / M,  y''' = -a cos q q' - K phi'/M,
 *   y'''' = f0 + theta.(w1 + g1 u),   K = theta.k(phi)
 * scalar mode:     k = [1]                       (K one slowly varying parameter)
 * polynomial mode: k_i = (phi/phi_scale)^i       (K(phi) = sum_i c_i phi^i, c_i = theta_i / phi_scale^i)
 * Law: u = (v - Lf4_hat) / LgLf3_hat,
 *   v = yd'''' - a1 (y'''_hat - yd''') - a2 e'' - a3 e' - a4 e,  e = y - yd.
 * Error equation: e'''' + a1 e''' + ... + a4 e = (theta_hat - theta).W,
 *   W = -(w1 + g1 u + a1 w3),  w3 = -k phi'/M.
 * Update (default, Sastry's augmented error): xi = F[W], eta = F[theta_hat.W] with the
 * unit-DC-gain filter F = a4 / (s^4 + a1 s^3 + a2 s^2 + a3 s + a4),
 *   e1 = a4 e + theta_hat.xi - eta  (= parameter error . xi),  m2 = 1 + xi.xi,
 *   normalized gradient:  theta_hat' = -gamma e1 xi / m2       (thesis 3.2.15 on e1)
 *   unnormalized:         theta_hat' = -gamma e1 xi           (3.2.16)
 *   least squares:        theta_hat' = -P xi e1 / m2,  P' = -P xi xi' P / m2
 * error_signal = tracking replaces (e1, xi) by (e, W): the law as the thesis prints it.
 *
 * Any applied torque (sampled, held, saturated, computed ahead): the error equation is
 *   e'''' + a1 e''' + a2 e'' + a3 e' + a4 e = r + (theta_hat - theta).W,
 *   r = f0 + theta_hat.(w1 + g1 u) - yd'''' + a1 (y'''_hat - yd''') + a2 e'' + a3 e' + a4 e,
 * the residual of the continuous law at the applied u (r = 0 when u is that law); the
 * augmented error subtracts F[r] (zeta): e1 = a4 e - zeta + theta_hat.xi - eta, so the
 * estimator stays consistent whatever law drove the plant.
 */
#ifndef ADAPTIVE_CORE_H
#define ADAPTIVE_CORE_H

#define AC_MAXP 4 /* estimated parameters: 1 (scalar) or up to 4 coefficients */
#define AC_NZ   (AC_MAXP * 4 + 4 + AC_MAXP + AC_MAXP * AC_MAXP + 4)

enum { AC_SCALAR = 1, AC_POLYNOMIAL = 2 };
enum { AC_NORMALIZED = 1, AC_UNNORMALIZED = 2, AC_LEAST_SQUARES = 3 };
enum { AC_AUGMENTED = 1, AC_TRACKING = 2 };

typedef struct {
    double M, m, g, L, B; /* known rigid-body parameters */
    double a[4];          /* Hurwitz polynomial s^4 + a[0] s^3 + a[1] s^2 + a[2] s + a[3] */
    int estimator;        /* AC_SCALAR | AC_POLYNOMIAL */
    int n;                /* number of estimated parameters (1 in scalar mode) */
    int law;              /* AC_NORMALIZED | AC_UNNORMALIZED | AC_LEAST_SQUARES */
    int error_signal;     /* AC_AUGMENTED | AC_TRACKING */
    double gamma;         /* gradient adaptation gain, 1/s (0: adaptation off) */
    double phi_scale;     /* polynomial basis scale, rad */
    double K_min;         /* the law never divides by less than this stiffness */
    double K_max;         /* nor by more (bounds a runaway estimate) */
} AcParams;

/* Estimator state, one flat vector for the integrator:
 * xi[i][0..3] at 4 i, eta[0..3] at 4 AC_MAXP, theta at AC_TH, P at AC_P (row-major). */
#define AC_XI(i) (4 * (i))
#define AC_ETA   (4 * AC_MAXP)
#define AC_TH    (AC_ETA + 4)
#define AC_P     (AC_TH + AC_MAXP)
#define AC_ZETA  (AC_P + AC_MAXP * AC_MAXP) /* F[r], 4 states */

typedef struct {
    double q, qd, theta, thetad, tau_e; /* measurements */
    double yd[5];                       /* yd and its derivatives 1..4 */
} AcInputs;

typedef struct {
    double u;          /* motor torque */
    double e;          /* tracking error y - yd */
    double K_hat;      /* estimated stiffness at the measured phi (after the K_min floor) */
    double W[AC_MAXP]; /* regressor */
    int floored;       /* 1 when K_hat was raised to K_min */
} AcLaw;

/* Polynomial of the Hurwitz coefficients from four real closed-loop poles s = -p_i. */
void ac_coeffs_from_poles(const double p[4], double a[4]);

/* Start values: theta_hat = [K_hat0, 0, ...], filters at rest, P = P0 I. */
void ac_init(const AcParams *p, double K_hat0, double P0, double z[AC_NZ]);

/* What the model with the current estimate says at the measured state:
 * the error chain E_hat = [e, e', e'', e'''_hat], y''''_hat = lf4 + g u. */
typedef struct {
    double E[4];   /* e, e', e'', e'''_hat (y''' from the model with theta_hat) */
    double lf4;    /* f0 + theta_hat.w1 */
    double K_raw;  /* theta_hat.k(phi) */
    double K_hat;  /* K_raw limited to [K_min, K_max]: what the law divides by */
    int floored;   /* K_raw < K_min */
    double thetad; /* measured motor velocity (the fallback damps it) */
    double k[AC_MAXP], w1[AC_MAXP], w3[AC_MAXP];
} AcChain;

void ac_chain(const AcParams *p, const double z[AC_NZ], const AcInputs *in, AcChain *c);

/* The torque giving y''''_hat = yd'''' - gains.E_hat (gains on e, e', e'', e'''). */
double ac_torque(const AcParams *p, const AcChain *c, const double gains[4], double yd4);

/* Regressor W and law residual r at the applied torque u (see the header comment). */
void ac_regressor(const AcParams *p, const AcChain *c, double u, double yd4, double W[AC_MAXP],
                  double *r);

/* The continuous law at the current inputs and estimate (pure function). */
void ac_law(const AcParams *p, const double z[AC_NZ], const AcInputs *in, AcLaw *out);

/* Estimated coefficients in SI (c_i of K = sum c_i phi^i); scalar mode: c[0] = K_hat. */
void ac_coefficients(const AcParams *p, const double z[AC_NZ], double c[AC_MAXP]);

/* What the estimator sees over one communication step (the whole AC_NZ
 * vector is integrated; entries beyond n parameters stay zero). */
typedef struct {
    const AcParams *p;
    double e;          /* held tracking error */
    double W[AC_MAXP]; /* held regressor */
    double r;          /* held law residual */
    int freeze;        /* 1: theta_hat and P held (saturated, outside the envelope) */
    /* linear interpolation across the interval: value(t) = value + slope (t - t0); slopes 0 = held */
    double t0, de, dW[AC_MAXP], dr;
} AcHeld;

/* Right-hand side of the estimator over one interval with (e, W, r) held or interpolated
 * linearly; ctx is AcHeld. */
void ac_rhs(double t, const double *z, double *dz, void *ctx);

/* After a step: keep the scalar estimate in [K_min, K_max] (projection). */
void ac_project(const AcParams *p, double z[AC_NZ]);

#endif
