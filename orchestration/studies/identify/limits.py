"""The physical limit of how fast the rig's stiffness can change, from its parameters (the
AVSAPlant FMU's start values), to state beside the measured settling time.

Both motors at V_limit in the differential mode, the worms' steady speed under load:
k_t (V - k_t w) / R_a = b_m w + R with R = k_t/R_a V_wind + (1 + mu) r_p F winding and
R = k_t/R_a V_pay paying out. With the link balanced (both tensions F(x), x the common
deflection) the pre-deflection sum moves at w1 + w2 and the stiffness
S = 2 r_l^2 F'(x) at dS/dt = 2 r_l^2 F''(x) r_p (w1 + w2) / 2. Integrated in S."""

from pathlib import Path

import numpy as np
from fmpy import read_model_description

FMU = Path(__file__).resolve().parents[3] / "fmus" / "AVSAPlant.fmu"


def rig_parameters(fmu=FMU):
    md = read_model_description(str(fmu))
    return {v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.start is not None}


def _speed(p, V, R):
    return max((p["k_t"] * V / p["R_a"] - R) / (p["k_t"] ** 2 / p["R_a"] + p["b_m"]), 0.0)


def fastest_change(S_from, S_to, p=None, n=2000):
    """Seconds the rig needs at least to go from S_from to S_to N.m/rad (link balanced)."""
    p = p or rig_parameters()
    c = [p["spring_c0"], p["spring_c1"], p["spring_c2"], p["spring_c3"]]
    rl, rp, V = p["r_link"], p["r_pulley"], p["V_limit"]
    k = p["k_t"] / p["R_a"]

    def x_at(S):  # F'(x) = S / (2 r_l^2)
        r = np.roots([3 * c[3], 2 * c[2], c[1] - S / (2 * rl * rl)])
        return max(x.real for x in r if abs(x.imag) < 1e-12)

    S = np.linspace(S_from, S_to, n)
    rate = np.empty(n)
    for j, s in enumerate(S):
        x = x_at(s)
        F = c[0] + x * (c[1] + x * (c[2] + x * c[3]))
        Fpp = 2 * c[2] + 6 * c[3] * x
        if S_to > S_from:
            w = [_speed(p, V, k * p[f"V_wind{i}"] + (1 + p[f"mu{i}"]) * rp * F) for i in (1, 2)]
        else:
            w = [_speed(p, V, k * p[f"V_pay{i}"]) for i in (1, 2)]
        rate[j] = 2 * rl * rl * Fpp * rp * (w[0] + w[1]) / 2
    return float(np.trapezoid(1.0 / rate, S) * np.sign(S_to - S_from)), float(rate.min()), float(rate.max())


def settling_times(res, tol_rel=0.05, tol_abs=1.0, jump=2.0):
    """Per stiffness jump: seconds until the rig's stiffness stays within
    max(tol_rel S_ref, tol_abs) of the reference up to the next jump."""
    t, Sr, S = res.time, res["signals.stiffness_ref"], res["plant.stiffness"]
    jumps = list(np.nonzero(np.abs(np.diff(Sr)) > jump)[0] + 1)
    out = []
    for k, j in enumerate(jumps):
        end = jumps[k + 1] if k + 1 < len(jumps) else len(t)
        bad = np.abs(S[j:end] - Sr[j:end]) > np.maximum(tol_rel * Sr[j:end], tol_abs)
        last = np.nonzero(bad)[0]
        if not last.size:
            settle = 0.0
        elif j + last[-1] + 1 < end:
            settle = float(t[j + last[-1] + 1] - t[j])
        else:
            settle = float("inf")  # not settled before the next jump or the run's end
        out.append((float(Sr[j - 1]), float(Sr[j]), settle))
    return out
