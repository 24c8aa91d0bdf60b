"""The stiffness experiment of section 3.1 on the rig and the dV(S) polynomials of eq. (4).

Per voltage difference dV = 0.5 .. 5.5 V (0.5 V steps) and per direction (the last motion
CW: motor 2 leading, or CCW: motor 1 leading): the link is pushed at its tip one way and
the other by a force sized for about 3 deg of deflection (from the previous point's
stiffness), and S = dtau/dtheta = -(tau+ - tau-) / (theta+ - theta-) from the load cell
(link torque) and the encoder, eqs. (2)-(3). Pushing both ways doubles the deflection the
encoder's 0.35 deg steps resolve. Third-order polynomials dV(S) per direction follow by
least squares (numpy.polyfit), as eq. (4), weighted so that what is minimized is the
relative stiffness error (a voltage residual matters more where the map is steep)."""

from dataclasses import dataclass

import numpy as np

from ...errors import CosimError
from .experiments import stiffness_run
from .logs import read_csv

DVS = tuple(np.round(np.arange(0.5, 5.51, 0.5), 2))
DIRECTIONS = {"CW": -1, "CCW": +1}
DEFLECTION_DEG = 3.0
R_LEVER = 0.09175
EQ4 = {"CW": (1.682e-5, -7.392e-4, 0.08132, -4.416e-4),
       "CCW": (3.199e-5, -3.313e-3, 0.199, 0.05393)}


@dataclass
class Point:
    direction: str
    dV: float
    force: float        # N, the push each way
    deflection: float   # deg, theta(+F) - theta(-F) as the encoder reads it
    torque: float       # N.m, tau(-F) - tau(+F)
    S: float            # N.m/rad, measured
    S_true: float       # N.m/rad, the rig's own stiffness output at rest


def _window(path, t0, t1):
    names, _, data = read_csv(path)
    col = {n: data[:, i] for i, n in enumerate(names)}
    sel = (col["time"] >= t0) & (col["time"] < t1)
    for need in ("plant.theta_measured", "plant.link_torque", "plant.stiffness"):
        if need not in col:
            raise CosimError(str(path), f"no column '{need}'", "record it in identify_rig.toml")
    return {k: v[sel] for k, v in col.items()}


def measure(dV, direction, force, out_root, plant_sets=None):
    """One point: two runs (push +force, -force)."""
    name = f"stiffness_{direction}_dV{dV:g}"
    res = {}
    for sgn in (+1, -1):
        path, start = stiffness_run(dV, DIRECTIONS[direction], sgn * force,
                                    out_root / "runs" / f"{name}_{'push' if sgn > 0 else 'pull'}", plant_sets)
        rest = _window(path, start - 0.5, start)
        push = _window(path, start + 1.0, start + 1.5)  # after the ring-down
        res[sgn] = (np.degrees(push["plant.theta_measured"].mean()), push["plant.link_torque"].mean(),
                    rest["plant.stiffness"].mean())
    dth = res[1][0] - res[-1][0]
    dtau = res[-1][1] - res[1][1]
    if abs(dth) < 1e-9:
        raise CosimError(f"stiffness point {direction} dV = {dV:g} V", "the encoder saw no deflection",
                         "raise the push force")
    return Point(direction, float(dV), force, dth, dtau, dtau / np.radians(dth), res[1][2])


def experiment(out_root, plant_sets=None, dvs=DVS):
    """All points, both directions; each push sized from the previous point's stiffness."""
    points = []
    for direction in DIRECTIONS:
        S_guess = 5.0
        for dV in dvs:
            force = max(S_guess, 1.0) * np.radians(DEFLECTION_DEG) / R_LEVER
            p = measure(dV, direction, force, out_root, plant_sets)
            for _ in range(2):  # the guess was off: push again with the force it implies
                if 0.75 <= p.deflection / (2 * DEFLECTION_DEG) <= 1.25:
                    break
                p = measure(dV, direction, p.force * 2 * DEFLECTION_DEG / p.deflection, out_root, plant_sets)
            points.append(p)
            S_guess = p.S
    return points


FIT_MIN_S = 5.0  # N.m/rad: the usable range starts here; softer points are not fitted


def fit_polynomials(points):
    """{direction: dV(S) cubic coefficients, highest power first} (eq. 4's form), over the
    points of at least FIT_MIN_S (below it the tendons are near slack and the map bends
    faster than a cubic in S follows; the paper's range is 5..50 N.m/rad)."""
    fits = {}
    for direction in DIRECTIONS:
        pts = [p for p in points if p.direction == direction and p.S >= FIT_MIN_S]
        if len(pts) < 4:
            raise CosimError(f"stiffness experiment, {direction}",
                             f"only {len(pts)} points of at least {FIT_MIN_S:g} N.m/rad: a cubic needs 4",
                             "measure more voltage differences")
        S = np.array([p.S for p in pts])
        dv = np.array([p.dV for p in pts])
        # weighted so the residuals are relative stiffness errors: a dV residual e means
        # a stiffness error of about e (dS/dV) / S, large where the map is steep
        slope = np.gradient(S, dv)
        fits[direction] = tuple(np.polyfit(S, dv, 3, w=np.abs(slope) / S))
    return fits


def stiffness_from_dv(coeffs, dV, lo=0.0, hi=80.0):
    """The inverse of a dV(S) cubic on [lo, hi] (the root closest to the data range)."""
    c = np.array(coeffs, float).copy()
    c[-1] -= dV
    roots = np.roots(c)
    real = [r.real for r in roots if abs(r.imag) < 1e-9 and lo <= r.real <= hi]
    return min(real, key=lambda r: abs(r - 25.0)) if real else np.nan


def map_errors(points, fits, lo=5.0, hi=50.0):
    """Relative error of the fitted map against the rig's true stiffness at every point
    whose true stiffness is within [lo, hi] N.m/rad."""
    out = []
    for p in points:
        if lo <= p.S_true <= hi:
            S_fit = stiffness_from_dv(fits[p.direction], p.dV)
            out.append((p.direction, p.dV, p.S_true, S_fit, (S_fit - p.S_true) / p.S_true))
    return out


def plot(points, fits, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    S = np.linspace(0, 60, 200)
    colors = {"CW": "tab:blue", "CCW": "tab:red"}
    for d in DIRECTIONS:
        pts = [p for p in points if p.direction == d]
        ax.plot([p.dV for p in pts], [p.S for p in pts], "o", color=colors[d], label=f"{d} measured")
        ax.plot([p.dV for p in pts], [p.S_true for p in pts], "x", color=colors[d], label=f"{d} rig's true")
        ax.plot(np.polyval(fits[d], S), S, "-", color=colors[d], label=f"{d} fitted cubic dV(S)")
        S4 = np.linspace(5, 50, 100)
        ax.plot(np.polyval(EQ4[d], S4), S4, "--", color=colors[d], alpha=0.6, label=f"{d} paper eq. (4)")
    ax.set_xlim(0, 6)
    ax.set_ylim(0, 60)
    ax.set_xlabel("voltage difference dV (V)")
    ax.set_ylabel("stiffness S (N.m/rad)")
    ax.set_title("Stiffness map of the virtual rig")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
