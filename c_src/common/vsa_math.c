/* vsa_math.c - see vsa_math.h. Written from the textbook methods: Cody-Waite
 * argument reduction with constants split so the products with the reduction
 * multiple are exact, Taylor polynomials in Horner form, and double-double
 * arithmetic (Dekker's exact product by Veltkamp splitting, Knuth's two-sum)
 * where one double would lose the bits a result needs.
 *
 * Constants. Every split constant is the previous remainder rounded to nearest,
 * computed with mpmath at 400 bits:
 *   PIO2_1 = RN(pi/2), PIO2_2 = RN(pi/2 - PIO2_1), PIO2_3 = RN(pi/2 - PIO2_1 - PIO2_2)
 *     (pi/2 to about 160 bits),
 *   LN2_HI = ln 2 rounded to 42 significant bits (so k * LN2_HI is exact for
 *     |k| < 2048), LN2_LO = RN(ln 2 - LN2_HI).
 * Polynomial coefficients are Taylor's, 1/n! (each n! below is an integer
 * whose odd part fits in 53 bits, so 1.0 / n! is one correctly rounded
 * division); the degrees are chosen so the first omitted term is below
 * 2^-58 of the result on the reduced range (figures at each polynomial).
 */
#include "vsa_math.h"

#include <float.h>
#include <stdint.h>
#include <string.h>

#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "vsa_math.c needs double arithmetic without excess precision (SSE2, AArch64, soft-float)"
#endif

#define PIO2_1        0x1.921fb54442d18p+0
#define PIO2_2        0x1.1a62633145c07p-54
#define PIO2_3        -0x1.f1976b7ed8fbcp-110
#define PIO2_1H       0x1.921fb58000000p+0 /* Veltkamp's split of PIO2_1 and PIO2_2 */
#define PIO2_1L       -0x1.dde9740000000p-27
#define PIO2_2H       0x1.1a62630000000p-54
#define PIO2_2L       0x1.8a2e038000000p-81
#define PIO4          0x1.921fb54442d18p-1
#define INV_PIO2      0x1.45f306dc9c883p-1
#define LN2_HI        0x1.62e42fefa3800p-1
#define LN2_LO        0x1.ef35793c76730p-45
#define INV_LN2       0x1.71547652b82fep+0
#define SQRT2         0x1.6a09e667f3bcdp+0
#define TWO_THIRDS_HI 0x1.5555555555555p-1 /* 2/3 = HI + LO to 106 bits */
#define TWO_THIRDS_LO 0x1.5555555555555p-55
#define TWO_FIFTHS_HI 0x1.999999999999ap-2 /* 2/5 = HI + LO */
#define TWO_FIFTHS_LO -0x1.999999999999ap-56
#define TWO_P50       0x1p50

static double from_bits(uint64_t b) {
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}

static uint64_t to_bits(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

/* 2^k for -1022 <= k <= 1023 */
static double pow2(int k) { return from_bits((uint64_t)(k + 1023) << 52); }

/* v * 2^k for -1076 <= k <= 1024 with one rounding: into the subnormal range
 * the scaling goes in two steps, the first exact. */
static double scale2(double v, int k) {
    if (k > 1023) return v * 2.0 * pow2(k - 1);
    if (k < -1022) return v * pow2(k + 54) * 0x1p-54;
    return v * pow2(k);
}

/* hi + lo = a + b exactly: two_sum for any a, b (Knuth), fast_two_sum for
 * |a| >= |b| (Dekker) */
static void two_sum(double a, double b, double *hi, double *lo) {
    double s = a + b, bb = s - a;
    *hi = s;
    *lo = (a - (s - bb)) + (b - bb);
}

static void fast_two_sum(double a, double b, double *hi, double *lo) {
    double s = a + b;
    *hi = s;
    *lo = b - (s - a);
}

/* hi + lo = a * b exactly, for |a|, |b| < 2^995 (no overflow in the split) */
static void two_prod(double a, double b, double *hi, double *lo) {
    const double split = 134217729.0; /* 2^27 + 1 */
    double ca = split * a, ah = ca - (ca - a), al = a - ah;
    double cb = split * b, bh = cb - (cb - b), bl = b - bh;
    double p = a * b;
    *hi = p;
    *lo = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}

/* a * a = hi + lo exactly: two_prod with the one split */
static void two_sq(double a, double *hi, double *lo) {
    const double split = 134217729.0;
    double ca = split * a, ah = ca - (ca - a), al = a - ah;
    double p = a * a;
    *hi = p;
    *lo = ((ah * ah - p) + ah * al + al * ah) + al * al;
}

/* n * c = hi + lo exactly for an integer 0 <= n < 2^26 and c = ch + cl split as
 * two_prod splits it (ch 26 bits, cl 27): n ch and n cl are exact, and the result
 * is the same as two_prod's, with no splitting at run time */
static void two_prod_small(double n, double c, double ch, double cl, double *hi, double *lo) {
    double p = n * c;
    *hi = p;
    *lo = (n * ch - p) + n * cl;
}

/* round to nearest integer (halves away from zero), |t| < 2^62 */
static double nearest_int(double t) { return (double)(int64_t)(t < 0.0 ? t - 0.5 : t + 0.5); }

/* ---- exp and expm1 ------------------------------------------------------ */

/* expm1(r) = r + q, q = r^2 (1/2! + r/3! + ... + r^12/14!), for |r| <= ln2/2 +
 * 2^-40: the first omitted term, r^15/15!, is below 9.6e-20 there, 2^-61 of
 * |expm1(r)| and 2^-63 of exp(r), relative to r^15/15! at the ends. Returns q: the callers add r and q to what they add them to with one
 * rounding at the end. */
static double expm1_tail(double r) {
    double p = 1.0 / 87178291200.0; /* 1/14! */
    p = 1.0 / 6227020800.0 + r * p;
    p = 1.0 / 479001600.0 + r * p;
    p = 1.0 / 39916800.0 + r * p;
    p = 1.0 / 3628800.0 + r * p;
    p = 1.0 / 362880.0 + r * p;
    p = 1.0 / 40320.0 + r * p;
    p = 1.0 / 5040.0 + r * p;
    p = 1.0 / 720.0 + r * p;
    p = 1.0 / 120.0 + r * p;
    p = 1.0 / 24.0 + r * p;
    p = 1.0 / 6.0 + r * p;
    p = 0.5 + r * p;
    return (r * r) * p;
}

/* (hi + lo) - k ln2 = rh + rl with |rh| <= ln2/2 + a few ulps (from the rounded
 * hi/ln2); rh = hi - k LN2_HI is exact (Sterbenz), rl = lo - k LN2_LO is small.
 * Returns rh, rl in *rl. */
static double exp_reduce(double hi, double lo, int *k, double *rl) {
    double kd = nearest_int(hi * INV_LN2);
    *k = (int)kd;
    *rl = lo - kd * LN2_LO;
    return hi - kd * LN2_HI;
}

/* (c + cl) + expm1(rh + rl) = c + rh + (rl + cl + q) with one rounding that
 * matters: c + rh is formed exactly (two-sum), the small parts go to its error. */
static double add_expm1(double c, double cl, double rh, double rl) {
    double q = expm1_tail(rh + rl), h, l;
    two_sum(c, rh, &h, &l);
    return h + (l + ((rl + cl) + q));
}

/* exp(hi + lo) for |lo| <= 2^-52 |hi| */
static double exp_dd(double hi, double lo) {
    if (hi != hi) return hi + hi;
    if (hi > 710.0) return DBL_MAX * 2.0; /* +inf (also for +inf) */
    if (hi < -746.0) return 0.0;          /* exp < 2^-1076: +0 (also for -inf) */
    int k;
    double rl, rh = exp_reduce(hi, lo, &k, &rl);
    return scale2(add_expm1(1.0, 0.0, rh, rl), k); /* overflows to +inf above ln(DBL_MAX) */
}

double vsa_exp(double x) { return exp_dd(x, 0.0); }

double vsa_expm1(double x) {
    double ax = x < 0.0 ? -x : x;
    if (x != x) return x + x;
    if (ax < 0x1p-54) return x; /* expm1(x) = x to the last bit; keeps -0 and subnormals */
    if (ax <= 0.5 * LN2_HI) return x + expm1_tail(x);
    if (x > 710.0) return DBL_MAX * 2.0;
    if (x < -40.0) return -1.0; /* -1 + exp(x) rounds to -1 below -37.4 */
    int k;
    double rl, rh = exp_reduce(x, 0.0, &k, &rl);
    /* expm1(x) = 2^k (1 + rh + rl + q) - 1 = 2^k ((1 - 2^-k) + rh + rl + q) */
    if (k < -53) return pow2(k) * add_expm1(1.0, 0.0, rh, rl) - 1.0; /* -1 + below 2^-53 */
    if (k > 1000) return scale2(add_expm1(1.0, 0.0, rh, rl), k);     /* -1 far below an ulp */
    if (k > 53) return scale2(add_expm1(1.0, -pow2(-k), rh, rl), k);
    return add_expm1(1.0 - pow2(-k), 0.0, rh, rl) * pow2(k); /* 1 - 2^-k exact */
}

/* ---- sin and cos -------------------------------------------------------- */

/* sin(r + rr) for |r| <= pi/4 + 2^-40, |rr| <= ulp(r): Taylor to r^17; the
 * first omitted term r^19/19! is below 8.4e-20 there (2^-63 of sin r). */
static double sin_kernel(double r, double rr) {
    double z = r * r;
    double p = 1.0 / 355687428096000.0; /* 1/17! */
    p = -1.0 / 1307674368000.0 + z * p;
    p = 1.0 / 6227020800.0 + z * p;
    p = -1.0 / 39916800.0 + z * p;
    p = 1.0 / 362880.0 + z * p;
    p = -1.0 / 5040.0 + z * p;
    p = 1.0 / 120.0 + z * p;
    p = -1.0 / 6.0 + z * p;
    /* sin(r + rr) = sin r + rr cos r, cos r = 1 - z/2 to the bits rr carries */
    return r + ((z * r) * p + (rr - 0.5 * z * rr));
}

/* cos(r + rr), same range: 1 - r^2/2 + r^4 (1/4! - ... + r^12/16!); the first
 * omitted term r^18/18! is below 2.1e-18 there (2^-58 of cos r >= 0.707). The rounding of
 * r^2 and of 1 - r^2/2 are carried separately (two_prod, two-sum). */
static double cos_kernel(double r, double rr) {
    double z, ze;
    two_sq(r, &z, &ze);
    double p = 1.0 / 20922789888000.0; /* 1/16! */
    p = -1.0 / 87178291200.0 + z * p;
    p = 1.0 / 479001600.0 + z * p;
    p = -1.0 / 3628800.0 + z * p;
    p = 1.0 / 40320.0 + z * p;
    p = -1.0 / 720.0 + z * p;
    p = 1.0 / 24.0 + z * p;
    double hz = 0.5 * z, w = 1.0 - hz;
    double tail = ((1.0 - w) - hz) + ((z * z) * p - (0.5 * ze + r * rr));
    return w + tail;
}

/* |x| = n pi/2 + (r + rr), |r| <= pi/4 (+ a few ulps); returns n mod 4.
 * For |x| < 2^50: n * PIO2_1 and n * PIO2_2 are formed exactly, |x| - n PIO2_1
 * is exact (Sterbenz), and the rest is summed in double-double, so the reduced
 * argument is off by at most about 2^-150 |x| + 2^-105 |r|: r keeps all its
 * bits unless |x| lies within 2^-95 |x| of a multiple of pi/2.
 * For |x| >= 2^50 (an ulp of x is then >= 0.25): repeated subtraction of
 * n * PIO2_1 brings |x| below 2^50 first; the remainder is congruent to x
 * modulo the double PIO2_1 only, so the quadrant and phase are not x's. */
static int trig_reduce(double ax, double *r, double *rr) {
    while (ax >= TWO_P50) { /* n * PIO2_1 <= ax: each pass divides ax by >= 2^49 */
        double t = ax * INV_PIO2 * (1.0 - 0x1p-50);
        double n = t < 0x1p52 ? (double)(int64_t)t : t;
        ax = ax - n * PIO2_1;
    }
    if (ax <= PIO4) {
        *r = ax;
        *rr = 0.0;
        return 0;
    }
    double n = nearest_int(ax * INV_PIO2);
    double p, pe, q, qe, h, l, e;
    if (n < 0x1p26) { /* |x| < 1.05e8: the cheaper exact products */
        two_prod_small(n, PIO2_1, PIO2_1H, PIO2_1L, &p, &pe);
        two_prod_small(n, PIO2_2, PIO2_2H, PIO2_2L, &q, &qe);
    } else {
        two_prod(n, PIO2_1, &p, &pe);
        two_prod(n, PIO2_2, &q, &qe);
    }
    two_sum(ax - p, -pe, &h, &l);
    two_sum(h, -q, &h, &e);
    l = ((l + e) - qe) - n * PIO2_3;
    fast_two_sum(h, l, &h, &l);
    /* the rounded ax * INV_PIO2 (error up to 0.06 near 2^50) can pick the
     * neighbour of the nearest n when its fraction is near 1/2: step back */
    if (h > PIO4 || h < -PIO4) {
        double d = h > 0.0 ? 1.0 : -1.0;
        two_sum(h, -d * PIO2_1, &h, &e);
        l = (e + l) - d * PIO2_2;
        fast_two_sum(h, l, &h, &l);
        n += d;
    }
    *r = h;
    *rr = l;
    return (int)((int64_t)n & 3);
}

double vsa_sin(double x) {
    double ax = x < 0.0 ? -x : x;
    if (ax < 0x1p-27) return x;       /* sin x = x to the last bit; keeps -0 and subnormals */
    if (ax - ax != 0.0) return x - x; /* inf or NaN: NaN */
    double r, rr, s;
    switch (trig_reduce(ax, &r, &rr)) {
    case 0: s = sin_kernel(r, rr); break;
    case 1: s = cos_kernel(r, rr); break;
    case 2: s = -sin_kernel(r, rr); break;
    default: s = -cos_kernel(r, rr); break;
    }
    return x < 0.0 ? -s : s;
}

double vsa_cos(double x) {
    double ax = x < 0.0 ? -x : x;
    if (ax < 0x1p-27) return 1.0; /* 1 - x^2/2 rounds to 1 */
    if (ax - ax != 0.0) return x - x;
    double r, rr;
    switch (trig_reduce(ax, &r, &rr)) {
    case 0: return cos_kernel(r, rr);
    case 1: return -sin_kernel(r, rr);
    case 2: return -cos_kernel(r, rr);
    default: return sin_kernel(r, rr);
    }
}

/* ---- pow ---------------------------------------------------------------- */

/* log(x) = hi + lo for finite x > 0: x = 2^e m with
 * m in [sqrt(1/2), sqrt(2)), log m = 2 atanh f with f = (m - 1)/(m + 1),
 * |f| <= 0.1716, = 2f + 2f^3/3 + 2f^5/5 + f^7 (2/7 + 2f^2/9 + ... + 2f^20/27);
 * the first omitted term 2f^29/29 is below 2^-76 of 2f (f^2 <= 0.02944). f, the
 * three leading terms and the sum are kept in double-double; e ln2 as
 * e LN2_HI (exact) + e LN2_LO. Measured: below 2^-67 relative. */
static void log_dd(double x, double *hi, double *lo) {
    int e = 0;
    uint64_t b = to_bits(x);
    if ((b >> 52) == 0) { /* subnormal: scale into the normal range */
        b = to_bits(x * 0x1p54);
        e = -54;
    }
    e += (int)(b >> 52) - 1023;
    double m = from_bits((b & 0x000fffffffffffffull) | 0x3ff0000000000000ull); /* [1, 2) */
    if (m > SQRT2) {
        m *= 0.5;
        e += 1;
    }
    /* f = (m - 1)/(m + 1) in double-double: m - 1 is exact (Sterbenz), m + 1 =
     * uh + ul exactly, and the division's remainder is formed exactly */
    double num = m - 1.0, uh = m + 1.0, ul = m - (uh - 1.0);
    double fh = num / uh, ph, pe;
    two_prod(fh, uh, &ph, &pe);
    double fl = (((num - ph) - pe) - fh * ul) / uh;
    /* f^2 and f^3 in double-double */
    double z, ze, c, ce;
    two_prod(fh, fh, &z, &ze);
    ze += 2.0 * fh * fl;
    two_prod(z, fh, &c, &ce);
    ce += z * fl + ze * fh;
    /* (2/3) f^3 */
    double t, te;
    two_prod(TWO_THIRDS_HI, c, &t, &te);
    te += TWO_THIRDS_HI * ce + TWO_THIRDS_LO * c;
    /* (2/5) f^5 */
    double c5, c5e, v, ve;
    two_prod(c, z, &c5, &c5e);
    c5e += c * ze + ce * z;
    two_prod(TWO_FIFTHS_HI, c5, &v, &ve);
    ve += TWO_FIFTHS_HI * c5e + TWO_FIFTHS_LO * c5;
    /* f^7 (2/7 + 2f^2/9 + ... + 2f^20/27) in double: below 1.1e-6 of 2f */
    double p = 2.0 / 27.0;
    p = 2.0 / 25.0 + z * p;
    p = 2.0 / 23.0 + z * p;
    p = 2.0 / 21.0 + z * p;
    p = 2.0 / 19.0 + z * p;
    p = 2.0 / 17.0 + z * p;
    p = 2.0 / 15.0 + z * p;
    p = 2.0 / 13.0 + z * p;
    p = 2.0 / 11.0 + z * p;
    p = 2.0 / 9.0 + z * p;
    p = 2.0 / 7.0 + z * p;
    double rest = (c5 * z) * p;
    /* sum: e ln2 + 2f + (2/3) f^3 + (2/5) f^5 + rest, largest first */
    double ed = (double)e, sh, sl, u, ue, w, we;
    two_sum(ed * LN2_HI, 2.0 * fh, &sh, &sl);
    sl += ed * LN2_LO + 2.0 * fl;
    two_sum(sh, t, &u, &ue);
    two_sum(u, v, &w, &we);
    sl += ((ue + we) + (te + ve)) + rest;
    u = w;
    fast_two_sum(u, sl, hi, lo);
}

/* y an integer: 1 if odd, 0 if even; -1 if y is not an integer */
static int int_parity(double y) {
    double ay = y < 0.0 ? -y : y;
    if (ay >= 0x1p53) return 0; /* every double this large is an even integer */
    int64_t i = (int64_t)ay;
    if ((double)i != ay) return -1;
    return (int)(i & 1);
}

double vsa_pow(double x, double y) {
    if (y == 0.0 || x == 1.0) return 1.0; /* also for NaN in the other argument */
    if (x != x || y != y) return x + y;
    double ax = x < 0.0 ? -x : x, ay = y < 0.0 ? -y : y;
    if (ay - ay != 0.0) { /* y = +-inf */
        if (ax == 1.0) return 1.0;
        return (ax > 1.0) == (y > 0.0) ? ay : 0.0;
    }
    int odd = int_parity(y);
    double sign = (x < 0.0 && odd == 1) || (x == 0.0 && odd == 1 && 1.0 / x < 0.0) ? -1.0 : 1.0;
    if (ax == 0.0) return sign * (y < 0.0 ? DBL_MAX * 2.0 : 0.0);
    if (ax - ax != 0.0) return sign * (y < 0.0 ? 0.0 : ax); /* x = +-inf */
    if (x < 0.0 && odd < 0) return (x - x) / (x - x);       /* negative base, non-integer y: NaN */
    double lh, ll;
    log_dd(ax, &lh, &ll);
    double th = y * lh;
    if (th > 710.0) return sign * DBL_MAX * 2.0;
    if (th < -746.0) return sign * 0.0;
    double tl;
    two_prod(y, lh, &th, &tl);
    tl += y * ll;
    fast_two_sum(th, tl, &th, &tl);
    return sign * exp_dd(th, tl);
}
