"""Stability margins of the GAHAM loop linearized at a grid point's operating
point, vectorized over many gain sets (numpy; the tuning's penalty) and, for
the reports, with python-control as an independent computation.

Operating point: the link held at y* = A_r (degrees). eq. (10) at rest needs a
static output x* = (1 + a1 + a2 + a3) y* (0 with the integrator-corrected
coefficients), so the holding voltage u* solves r1 u + r2 u^2 + r3 u^3 = x*.
Of its roots in [-V_limit, V_limit] the loop can only rest on one where the
static slope k = r1 + 2 r2 u + 3 r3 u^2 has the sign the (negative) gains
expect, k < 0; of those the one nearest 0 V (the integral reaches it first).
No such root: the point is infeasible (the link cannot be held there).

Linear loop, z = exp(j w Ts), e = r - y:
  G(z) = k z^-1 / (1 + a1 z^-1 + a2 z^-2 + a3 z^-3)                (deg/V)
  C(z) = P + (I Ts/2)(1 + z^-1)/(1 - z^-1)
           + D N (1 - z^-1) / ((1 - z^-1) + (N Ts/2)(1 + z^-1))    eq. (23)
  L = C G.
Gain margin: the factors g at which g L reaches -1 (where L crosses the
negative real axis): upper = the smallest above 1, lower = the largest below 1
(a conditionally stable loop also fails when the gain drops). Delay margin:
the smallest extra delay that turns a gain crossover |L| = 1 onto -1,
min over crossovers of ((pi + arg L) mod 2 pi) / w; both require the nominal
closed loop to be stable, which is checked from its characteristic roots.
"""

import math

import numpy as np

TS = 0.012
V_LIMIT = 12.0
TABLE1 = np.array([[-2.51, 2.17, -0.655, 0.0122, 4.58e-5, -0.00147],
                   [-2.22, 1.65, -0.432, 0.0101, 5.29e-4, -8.67e-4],
                   [-2.25, 1.67, -0.423, 0.00934, 5.06e-4, -4.89e-4],
                   [-2.03, 1.3, -0.268, 0.00471, 4.99e-4, -2.65e-4],
                   [-1.94, 1.17, -0.234, 0.00497, 6.37e-4, -1.95e-4]])
# rad/s, up to and with Nyquist: a crossover between the last log step (2.3 % below Nyquist) and
# Nyquist itself is found too (a tuned point once had one at 256 rad/s, 0.6 deg of phase margin)
W = np.pi / TS * np.logspace(-4, 0, 400)


def coefficients(model, corrected=False, coeffs=None):
    """coeffs: None for Table 1, or 30 values (identified models, dV = 1..5), taken as given."""
    if coeffs is not None:
        return tuple(np.asarray(coeffs, float).reshape(5, 6)[model])
    a1, a2, a3, r1, r2, r3 = TABLE1[model]
    if corrected:
        a3 = -(1.0 + a1 + a2)
    return a1, a2, a3, r1, r2, r3


def operating_point(model, A_r, corrected=False, v_limit=V_LIMIT, coeffs=None):
    """(u*, k) in V and deg/V per sample, or None when the point cannot be held."""
    a1, a2, a3, r1, r2, r3 = coefficients(model, corrected, coeffs)
    x_star = (1.0 + a1 + a2 + a3) * A_r
    roots = np.roots([r3, r2, r1, -x_star])
    best = None
    for u in roots:
        if abs(u.imag) > 1e-9 or abs(u.real) > v_limit:
            continue
        u = float(u.real)
        k = r1 + 2 * r2 * u + 3 * r3 * u * u
        if k < 0 and (best is None or abs(u) < abs(best[0])):
            best = (u, k)
    return best


def _polys(model, k, gains, corrected, coeffs=None):
    """Numerator and denominator of L in z^-1 (ascending powers), per gain set:
    arrays (n, 6)."""
    a1, a2, a3, *_ = coefficients(model, corrected, coeffs)
    g = np.atleast_2d(gains)
    P, I, D, N = g.T
    b = N * TS / 2
    # C = (P + I Ts/2 (1+q)/(1-q) + D N (1-q)/((1+b) - (1-b) q)), q = z^-1; common
    # denominator (1 - q)((1 + b) - (1 - b) q)
    n = len(P)
    dc = np.stack([1 + b, -(1 + b) - (1 - b), (1 - b), np.zeros(n)], axis=1)  # (1-q)((1+b)-(1-b)q)
    cP = P[:, None] * dc[:, :3]
    cI = (I * TS / 2)[:, None] * np.stack([(1 + b), (1 + b) - (1 - b), -(1 - b)], axis=1)  # (1+q)((1+b)-(1-b)q)
    cD = (D * N)[:, None] * np.array([1.0, -2.0, 1.0])  # (1-q)^2
    numC = cP + cI + cD
    numL = np.zeros((n, 5))
    numL[:, 1:4] = k * numC  # k q * numC
    denG = np.array([1.0, a1, a2, a3])
    denL = np.stack([np.convolve(denG, d[:3]) for d in dc])
    return numL, denL


def closed_loop_stable(model, k, gains, corrected=False, coeffs=None):
    numL, denL = _polys(model, k, gains, corrected, coeffs)
    char = denL.copy()
    char[:, :5] += numL  # ascending in q = z^-1: the coefficients of z^5 .. z^0
    n, d = char.shape[0], char.shape[1] - 1
    comp = np.zeros((n, d, d))  # companion matrices of the monic polynomials in z
    comp[:, 0, :] = -char[:, 1:] / char[:, :1]
    comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
    return np.all(np.abs(np.linalg.eigvals(comp)) < 1.0 - 1e-9, axis=1)


def _crossings(x):
    """(i, j, f): the sign of x[i] changes between columns j and j + 1, at the
    linear-interpolation fraction f."""
    i, j = np.nonzero(np.sign(x[:, :-1]) != np.sign(x[:, 1:]))
    return i, j, x[i, j] / (x[i, j] - x[i, j + 1])


def margins(model, A_r, gains, corrected=False, coeffs=None, op=None):
    """dict of arrays over the gain sets: gm_up, gm_lo (factors; inf / 0 when
    none), dm (s; inf when |L| never crosses 1), stable; None if infeasible.
    op: (u, k) to linearize at instead of the holding point (moving_margins.py)."""
    op = op or operating_point(model, A_r, corrected, coeffs=coeffs)
    if op is None:
        return None
    _, k = op
    numL, denL = _polys(model, k, gains, corrected, coeffs)
    q = np.exp(-1j * W * TS)
    Q = q[None, :] ** np.arange(6)[:, None]  # (6, nw)
    L = (numL @ Q[:5]) / (denL @ Q)
    stable = closed_loop_stable(model, k, gains, corrected, coeffs)
    n = L.shape[0]
    gm_up, gm_lo, dm = np.full(n, np.inf), np.zeros(n), np.full(n, np.inf)
    i, j, f = _crossings(L.imag)  # the negative real axis: gain margins
    re = L.real[i, j] + f * (L.real[i, j + 1] - L.real[i, j])
    neg = re < 0
    g = -1.0 / np.where(neg, re, -1.0)
    np.minimum.at(gm_up, i[neg & (g > 1)], g[neg & (g > 1)])
    np.maximum.at(gm_lo, i[neg & (g <= 1)], g[neg & (g <= 1)])
    i, j, f = _crossings(np.log(np.abs(L)))  # |L| = 1: delay margins
    w = W[j] + f * (W[j + 1] - W[j])
    ph = np.angle(L[i, j] + f * (L[i, j + 1] - L[i, j]))
    np.minimum.at(dm, i, ((math.pi + ph) % (2 * math.pi)) / w)
    bad = ~stable
    gm_up[bad], gm_lo[bad], dm[bad] = 1.0, 1.0, 0.0
    return {"gm_up": gm_up, "gm_lo": gm_lo, "dm": dm, "stable": stable, "u_star": op[0], "k": k}


def margin_db(m):
    """The smaller of the upper and lower gain margins, in dB (inf: none)."""
    with np.errstate(divide="ignore"):
        lo = np.where(m["gm_lo"] > 0, -20 * np.log10(np.where(m["gm_lo"] > 0, m["gm_lo"], 1.0)), np.inf)
        return np.minimum(20 * np.log10(m["gm_up"]), lo)


def control_margins(model, A_r, gains, corrected=False, coeffs=None, op=None):
    """The same margins from python-control (the reports' numbers): (gm_dB,
    dm_s, stable) for one gain set, or None if infeasible; op as for margins()."""
    import control as ct

    op = op or operating_point(model, A_r, corrected, coeffs=coeffs)
    if op is None:
        return None
    numL, denL = _polys(model, op[1], np.asarray(gains, float), corrected, coeffs)
    # ascending powers of z^-1 -> a transfer function in z (multiply by z^5)
    L = ct.tf(list(numL[0]) + [0.0], list(denL[0]), TS)
    cl = ct.feedback(L, 1)
    stable = bool(np.all(np.abs(ct.poles(cl)) < 1.0))
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L, returnall=True)
    gms = [g for g in np.atleast_1d(gm) if np.isfinite(g) and g > 0]
    up = min([g for g in gms if g > 1], default=np.inf)
    lo = max([g for g in gms if g < 1], default=0.0)
    dms = [((math.pi + math.radians(p - 180.0)) % (2 * math.pi)) / w
           for p, w in zip(np.atleast_1d(pm), np.atleast_1d(wgc)) if np.isfinite(p) and w > 0]
    with np.errstate(divide="ignore"):
        gm_db = min(20 * math.log10(up) if np.isfinite(up) else np.inf,
                    -20 * math.log10(lo) if lo > 0 else np.inf)
    return gm_db, min(dms, default=np.inf), stable
