"""The thesis envelope on two smooth trajectory families, with a bound stated on
the trajectory itself: the torque its exact tracking needs.

Families (Signals `traj_kind`, 1 s ramp, 5 s): `ramped_sine` (the envelope's) and
`ramped_harmonic` (the sine plus its third harmonic / 9: the same yd'', a fourth
derivative up to 10 times larger). For each cell the feedforward torque u_ff(t) that
makes q follow yd exactly is computed here with numpy from yd..yd'''' by the plant's
inverse dynamics (FlexibleJoint README, thesis eqs. 2.0.8-2.0.12, d_link = d_motor = 0):

    tau_e  = -M yd'' - m g L sin yd
    tau_e' = -M yd''' - m g L cos(yd) yd'
    tau_e''= -M yd'''' - m g L (cos(yd) yd'' - sin(yd) yd'^2)
    phi from tau_e = T(phi) - T(phi0), T(phi) = c0 phi + c2 phi^3 / 3 (K = dT/dphi)
    phi'   = tau_e' / K(phi),  phi'' = (tau_e'' - K'(phi) phi'^2) / K(phi)
    u_ff   = B (yd'' - phi'') - tau_e          (theta = q - phi)

Bound, on the trajectory alone: it is inside when (1) its highest frequency is at most
OMEGA_BOUND = 2 pi rad/s (1 Hz: 0.075 rad per 12 ms step, a sixth of the loop's poles at
40/s), and (2) max |u_ff| <= U_BOUND = tau_max / 2 (room for the error dynamics and the
start from x(0)). It was read off the same-instant order of both families (the 1 Hz limit
from ramped_harmonic at 2 s, whose 1.5 Hz harmonic makes the fit miss at 0.5 rad, the torque
from ramped_sine at 2 s / 0.8 rad); the other three orders test it. Goal: every cell inside
tracks (|e| < 0.01 rad after 1 s) and fits within 5 %, in every master order."""

import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from orchestration.studies.reproduce.envelope import INTERP, POLY, poles
from orchestration.studies.reproduce.thesis_loop_fmpy import PLANT, run_loop
from orchestration.studies.stiffness_fit import THESIS_TRUE

FAMILIES = ("ramped_sine", "ramped_harmonic")
ORDERS = ("same_instant", "jacobi", "gs_controller_first", "gs_plant_first")
PERIODS = (2.0, 3.0, 4.0, 6.0)
AMPLITUDES = (0.3, 0.5, 0.8, 1.2)
RAMP, STOP, T_LATE, E_TRACK, FIT = 1.0, 5.0, 1.0, 0.01, 0.05
TAU_MAX = 500.0               # N.m, the controller's default torque limit
U_BOUND = 0.5 * TAU_MAX       # the stated bound on max |u_ff|
OMEGA_BOUND = 2.0 * math.pi   # rad/s, the stated bound on the trajectory's highest frequency
HARMONIC = {"ramped_sine": 1, "ramped_harmonic": 3}  # the highest harmonic of each family
SWITCHED = "sequential Gauss-Seidel master"  # the controller's warning when it detects one
RIGID = dict(M=5.0575, B=0.5, m=7.0, g=9.81, L=0.85)  # the FlexibleJoint defaults
# the FMU's defaults (the design that holds in every order), as the envelope states them
DEFAULTS = dict(POLY, sampling="one_step_ahead", **INTERP, **poles(40), K_hat0=30.0, gamma=15000.0)


def feedforward_torque(y, y1, y2, y3, y4, c0=PLANT["K_c0"], c2=PLANT["K_c2"],
                       phi0=PLANT["q0"] - PLANT["theta0"], M=RIGID["M"], B=RIGID["B"],
                       m=RIGID["m"], g=RIGID["g"], L=RIGID["L"]):
    """u_ff(t) of the module docstring, arrays in, array out."""
    a = m * g * L
    te = -M * y2 - a * np.sin(y)
    te1 = -M * y3 - a * np.cos(y) * y1
    te2 = -M * y4 - a * (np.cos(y) * y2 - np.sin(y) * y1 ** 2)
    T = lambda p: c0 * p + c2 * p ** 3 / 3.0  # noqa: E731
    offset = T(phi0)
    phi = np.array([brentq(lambda p, v=v: T(p) - offset - v, -5.0, 5.0) for v in te])
    K = c0 + c2 * phi ** 2
    phi1 = te1 / K
    phi2 = (te2 - 2.0 * c2 * phi * phi1 ** 2) / K
    return B * (y2 - phi2) - te


def evaluate(family, period, amplitude, order, controller=DEFAULTS):
    traj = dict(traj_kind=family, traj_amplitude=amplitude, traj_period=period, traj_ramp=RAMP)
    r = run_loop(amplitude, period, controller, stop=STOP, order=order, trajectory=traj,
                 extra_record=("yd_d1", "yd_d2", "yd_d3", "yd_d4"))
    u_ff = feedforward_torque(r["yd"], r["yd_d1"], r["yd_d2"], r["yd_d3"], r["yd_d4"])
    late = r.t >= T_LATE
    ok = r.status == "ok" and len(r.t) and r.t[-1] >= STOP - 1e-9
    e = float(np.max(np.abs((r["q"] - r["yd"])[late]))) if ok else math.inf
    c0 = (r["c0_hat"][-1] - THESIS_TRUE[0]) / THESIS_TRUE[0] if ok else math.inf
    c2 = (r["c2_hat"][-1] - THESIS_TRUE[2]) / THESIS_TRUE[2] if ok else math.inf
    omega = HARMONIC[family] * 2.0 * math.pi / period
    u_max = float(np.max(np.abs(u_ff)))
    return dict(family=family, order=order, period=period, amplitude=amplitude, omega=omega,
                u_ff=u_max, inside=bool(u_max <= U_BOUND and omega <= OMEGA_BOUND + 1e-12),
                yd4=float(np.max(np.abs(r["yd_d4"]))),
                e_late=e, c0_err=float(c0), c2_err=float(c2),
                tracks=bool(e < E_TRACK), fits=bool(e < E_TRACK and max(abs(c0), abs(c2)) <= FIT),
                switched=any(SWITCHED in text for _, _, text in r.messages))


def sweep(families=FAMILIES, orders=ORDERS, periods=PERIODS, amplitudes=AMPLITUDES):
    return [evaluate(f, p, a, o) for f in families for o in orders for p in periods for a in amplitudes]


def verdicts(cells):
    """[(met, text)] per family and order: every cell inside the bound tracks and fits."""
    out = []
    for f in FAMILIES:
        for o in ORDERS:
            mine = [c for c in cells if c["family"] == f and c["order"] == o]
            if not mine:
                continue
            inside = [c for c in mine if c["inside"]]
            good = [c for c in inside if c["fits"]]
            worst = max((max(abs(c["c0_err"]), abs(c["c2_err"])) for c in inside), default=math.nan)
            out.append((len(good) == len(inside),
                        f"{f}, {o}: {len(good)}/{len(inside)} cells inside the bound track and fit within "
                        f"{100 * FIT:g} % (worst fit {100 * worst:.1f} %, worst max |e| "
                        f"{max((c['e_late'] for c in inside), default=math.nan):.1e} rad); outside: "
                        f"{sum(c['fits'] for c in mine if c not in inside)}/{len(mine) - len(inside)} hold"))
    return out


def cell_text(c):
    where = "in" if c["inside"] else "out"
    if not math.isfinite(c["e_late"]):
        return f"{where}, u_ff {c['u_ff']:.0f}: **diverges**"
    state = "tracks" if c["tracks"] else "**leaves**"
    return (f"{where}, u_ff {c['u_ff']:.0f}: {state} {c['e_late']:.0e}, "
            f"{100 * c['c0_err']:+.1f} / {100 * c['c2_err']:+.1f} %")


def report(cells):
    lines = ["## Thesis envelope on two trajectory families, bounded by the feedforward torque\n",
             f"The FMU's defaults (polynomial LS, one-step-ahead, interpolated estimator, poles 40, 12 ms), "
             f"true K = 30 + 2200 phi^2, x(0) = [0, 0, 0.1, 0, 0], {STOP:g} s, ramp {RAMP:g} s, in four "
             "master orders (thesis_loop_fmpy.py). Families: `ramped_sine`, and `ramped_harmonic` (its "
             "third harmonic / 9 added: the same yd'', up to 10 times the fourth derivative). The stated "
             f"bound is on the trajectory: its highest frequency at most {OMEGA_BOUND:.3g} rad/s (1 Hz) and "
             f"max |u_ff| <= {U_BOUND:g} N.m ({U_BOUND / TAU_MAX:g} of tau_max), "
             "u_ff the torque exact tracking needs (trajectory_bound.py, from yd..yd'''' by the plant's "
             "inverse dynamics; the bound read off the same_instant order, tested by the three others). "
             "Cells: in/out of the bound, max |u_ff|, then max |e| after "
             f"{T_LATE:g} s and the final c0_hat / c2_hat errors.\n",
             "### Goals\n"]
    lines += [f"- {'met' if ok else '**not met**'}: {text}" for ok, text in verdicts(cells)]
    lines.append("")
    for f in FAMILIES:
        for o in ORDERS:
            mine = [c for c in cells if c["family"] == f and c["order"] == o]
            if not mine:
                continue
            lines += [f"### {f}, order {o}\n",
                      "| period | " + " | ".join(f"{a:g} rad" for a in AMPLITUDES) + " |",
                      "|---" * (len(AMPLITUDES) + 1) + "|"]
            for p in PERIODS:
                row = [c for c in mine if c["period"] == p]
                lines.append(f"| {p:g} s | " + " | ".join(cell_text(c) for c in row) + " |")
            lines.append("")
    return "\n".join(lines)


def run(out):
    import json
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cells = sweep()
    (out / "trajectory_bound.json").write_text(json.dumps(cells, indent=1).replace("Infinity", '"inf"'),
                                               encoding="utf-8")
    return report(cells)
