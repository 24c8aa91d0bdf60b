"""Scenarios 5.1-5.5 on the physical virtual rig with the DualLoopController (the shipped
configs rig_5_*.toml) and the goals of position and stiffness control measured on them:
RMSE against the rig's true angle and stiffness, settling after each stiffness jump, the
link's motion under stiffness steps at a constant position, the drivers' sign changes."""

import math
from pathlib import Path

import numpy as np

import orchestration as co

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
DEG = 180.0 / math.pi
SETTLE_AFTER = 1.0     # s after a stiffness jump
JUMP = 2.0             # N.m/rad between two samples of the reference counts as a jump

ORDERS = {
    "gauss-seidel": {"simulation.algorithm": "gauss-seidel"},
    "jacobi": {"simulation.algorithm": "jacobi"},
}


def with_latency(cfg):
    """The config with one sample of latency from the controller to the drivers (the
    voltages applied over a step answer the previous sample's measurements)."""
    for c in cfg.connections:
        if c.src_comp == "ctl" and c.src_var in ("drive1", "drive2"):
            c.delay = 1
    return cfg


def controller_first(cfg):
    """Sequential Gauss-Seidel the other way round: the controller steps first, on the
    rig's measurements of the previous communication point (one sample on the encoder
    connections), then the rig on the controller's fresh commands. The master's
    gauss-seidel is the rig-first order (the FMI-consistent point: the rig has no direct
    feedthrough)."""
    for c in cfg.connections:
        if c.src_comp == "plant" and c.dst_comp == "ctl":
            c.delay = 1
    return cfg


def sign_changes_per_s(x, t):
    """Sign changes of a command per second, zeros (the worm holding) skipped."""
    s = np.sign(x[x != 0.0])
    return float(np.sum(np.diff(s) != 0) / (t[-1] - t[0]))


def settling(res, after=SETTLE_AFTER):
    """For each jump of the stiffness reference: the largest |S - S_ref| over the tolerance
    max(5 %, 1 N.m/rad) from `after` s past the jump to the next one, and whether the link
    moved then (|theta_ref rate| > 1 deg/s somewhere in that window)."""
    t, Sr, S = res.time, res["signals.stiffness_ref"], res["plant.stiffness"]
    rate = np.abs(np.gradient(res["signals.theta_ref"], t)) * DEG
    jumps = list(np.nonzero(np.abs(np.diff(Sr)) > JUMP)[0] + 1)
    out = []
    for k, j in enumerate(jumps):
        end = jumps[k + 1] if k + 1 < len(jumps) else len(t)
        sel = slice(j, end)
        win = (t[sel] >= t[j] + after)
        if not win.any():
            continue
        tol = np.maximum(0.05 * Sr[sel][win], 1.0)
        ratio = float(np.max(np.abs(S[sel][win] - Sr[sel][win]) / tol))
        moving = bool(np.any(rate[sel] > 1.0))
        out.append({"t": float(t[j]), "from": float(Sr[j - 1]), "to": float(Sr[j]), "worst_over_tol": ratio,
                    "moving": moving})
    return out


def metrics(res):
    t = res.time
    e = (res["signals.theta_ref"] - res["plant.theta"]) * DEG
    Se = res["signals.stiffness_ref"] - res["plant.stiffness"]
    Sh = res["ctl.stiffness_estimate"]
    S = res["plant.stiffness"]
    band = (S >= 5.0) & (S <= 50.0)
    return {"rmse_deg": float(np.sqrt(np.mean(e ** 2))), "stiff_rmse": float(np.sqrt(np.mean(Se ** 2))),
            "sign_changes_per_s": max(sign_changes_per_s(res["ctl.drive1"], t),
                                      sign_changes_per_s(res["ctl.drive2"], t)),
            "estimate_max_rel_err": float(np.max(np.abs(Sh[band] - S[band]) / S[band])) if band.any() else math.nan,
            "settling": settling(res)}


def run(n, order, overrides=None, latency=False, ctl_first=False):
    cfg = co.load_config(CONFIGS / f"rig_5_{n}.toml")
    if latency:
        cfg = with_latency(cfg)
    if ctl_first:
        cfg = controller_first(cfg)
    return co.run(cfg, out=False, overrides={**ORDERS[order], **(overrides or {})})


def rest_steps(overrides=None, order="gauss-seidel"):
    """At a constant position (0 deg), stiffness steps 10 <-> 45 N.m/rad every 3 s: the
    largest link motion (deg) and the run."""
    sets = {"signals.position_waveform": "constant", "signals.position_amplitude": 0.0,
            "signals.position_offset": 0.0, "plant.theta0": 0.0, "signals.stiffness_waveform": "square",
            "signals.stiffness_offset": 27.5, "signals.stiffness_amplitude": 17.5, "signals.stiffness_period": 6.0,
            "signals.stiffness_delay": 0.0, "signals.dist_enabled": False, "simulation.stop": 22.992,
            **ORDERS[order], **(overrides or {})}
    res = co.run(CONFIGS / "rig_5_1.toml", out=False, overrides=sets)
    return float(np.max(np.abs(res["plant.theta"])) * DEG), res
