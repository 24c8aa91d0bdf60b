"""Margins of the GAHAM loop on identified Hammerstein models (`cosim tune --models`),
at two operating slopes instead of one.

An identified model of a rig with self-locking worms has a static curve
f(u) = r1 u + r2 u^2 + r3 u^3 that is nearly flat around 0 V (the dead zone) and
steep at the voltages where the link moves. The holding point of margins.py
(the root of f nearest 0 V with the gains' sign) sits at the dead zone's edge,
where the slope is 5..50 times smaller than while the link moves: a loop with
every margin at the holding point can have none once the link moves, and then
limit-cycles on the rig (measured: +-10 deg at 4.6 Hz after a disturbance pulse at
5 N.m/rad with one sample of latency, u swinging +-11 V).

So the loop is checked at both slopes:
  holding  the slope at the holding voltage (margins.operating_point);
  moving   the steepest slope of f over |u| <= dV + MOVE_SPAN volts with the
           sign the gains expect: the voltages the identification's PRBS
           excited (its largest level is dV + 6 V), so f is measured there and
           not extrapolated. On the virtual rig: 0.32..0.44 deg/V per sample
           for dV = 1..5; as link speed per volt (divided by A(q)/(1 - q) at
           q = 1, the models being integrators) 0.58..0.69 deg/V per sample,
           against the rig's own 0.42 beyond its dead zone (AVSAPlant README:
           1 / (k_t + b_m R_a / k_t) rad/s per V): the cubic is steeper at its
           top than the rig's straight line, so the check errs on the safe side.
The margin penalty and the report use the worse of the two.
"""

import numpy as np

from ..identify.excitation import levels
from . import margins

MOVE_SPAN = float(levels(0.0)[-1])  # V above dV: the largest PRBS level of `cosim identify` (6 V)
KINDS = ("holding", "moving")


def moving_slope(model, coeffs, span=MOVE_SPAN, v_limit=margins.V_LIMIT):
    """(u, k): the voltage of the steepest negative slope of the static curve over
    |u| <= min(dV + span, v_limit), and that slope (deg/V per sample); None if none is negative."""
    _, _, _, r1, r2, r3 = margins.coefficients(model, coeffs=coeffs)
    top = min(model + 1.0 + span, v_limit)
    u = np.linspace(-top, top, 2001)
    k = r1 + 2 * r2 * u + 3 * r3 * u * u
    i = int(np.argmin(k))
    return None if k[i] >= 0 else (float(u[i]), float(k[i]))


def operating_points(model, A_r, coeffs):
    """{kind: (u, k) or None}; None where the point cannot be held."""
    hold = margins.operating_point(model, A_r, coeffs=coeffs)
    if hold is None:
        return {kind: None for kind in KINDS}
    return {"holding": hold, "moving": moving_slope(model, coeffs)}


def nyquist_margin_db(model, k, gains, coeffs):
    """Gain margin (dB) where L crosses the negative real axis at the Nyquist rate, z = -1,
    per gain set (inf where L(-1) >= 0). margins.margins's frequency grid stops short of
    Nyquist and so misses this crossing, which a large D N makes the nearest one: measured,
    a set tuned without this check closed its loop with a pole at z = -0.9995."""
    numL, denL = margins._polys(model, k, gains, False, coeffs)
    q = (-1.0) ** np.arange(6)
    L = (numL @ q[:5]) / (denL @ q)
    with np.errstate(divide="ignore"):
        return np.where(L < 0, -20 * np.log10(np.abs(np.where(L < 0, L, -1.0))), np.inf)


def penalty(model, A_r, gains, coeffs, goal_dm, goal_gm_db, weight, kinds=None):
    """weight * (missing delay margin in samples + missing gain margin in units of
    goal_gm_db), the worst over the slopes `kinds` (default both)."""
    pen = np.zeros(len(np.atleast_2d(gains)))
    for kind, op in operating_points(model, A_r, coeffs).items():
        if op is None or kind not in (kinds or KINDS):
            continue
        m = margins.margins(model, A_r, gains, coeffs=coeffs, op=op)
        dm = np.maximum(0.0, goal_dm - m["dm"]) / margins.TS
        gm_db = np.minimum(margins.margin_db(m), nyquist_margin_db(model, op[1], gains, coeffs))
        gm = np.maximum(0.0, goal_gm_db - gm_db) / goal_gm_db
        pen = np.maximum(pen, weight * (dm + gm))
    return pen


def describe(model, A_r, gains, coeffs):
    """{kind: {u_star_V, slope_deg_per_V, gm_dB, dm_s, stable} or None} for one gain set."""
    out = {}
    g = np.asarray(gains, float)[None]
    for kind, op in operating_points(model, A_r, coeffs).items():
        if op is None:
            out[kind] = None
            continue
        m = margins.margins(model, A_r, g, coeffs=coeffs, op=op)
        gm_db = min(margins.margin_db(m)[0], nyquist_margin_db(model, op[1], g, coeffs)[0])
        out[kind] = {"u_star_V": float(op[0]), "slope_deg_per_V": float(op[1]),
                     "gm_dB": float(gm_db), "dm_s": float(m["dm"][0]),
                     "stable": bool(m["stable"][0])}
    return out


def margin_rows(results, coeffs):
    """[(dV, A_r, {holding|moving: (gm_dB, dm_s, stable) or None})] from python-control, its
    gain margin joined with the one at z = -1 (which python-control's margins leave out too)."""
    rows = []
    for r in results:
        per = {}
        for kind, op in operating_points(r["dV"] - 1, r["A_r"], coeffs).items():
            m = None if op is None else margins.control_margins(r["dV"] - 1, r["A_r"], r["gains"],
                                                                coeffs=coeffs, op=op)
            if m is not None:
                nyq = nyquist_margin_db(r["dV"] - 1, op[1], np.asarray(r["gains"], float)[None], coeffs)[0]
                m = (min(m[0], float(nyq)), m[1], m[2])
            per[kind] = m
        rows.append((r["dV"], r["A_r"], per))
    return rows
