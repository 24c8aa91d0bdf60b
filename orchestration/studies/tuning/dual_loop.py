"""`cosim tune --dual-loop FILE`: the DualLoopController's two gains from its identified
loop models (cosim identify's dual_loop_rig.json), with no Table 1 knowledge.

Rule (decision): for each loop the largest gain K (grid of 0.5 1/s) whose loop K G(z) keeps
a delay margin of at least 1.5 x 24 ms = 36 ms and a gain margin of at least 6 dB, and
with one more sample of delay (K G(z) / z: Jacobi order, or a sample of latency) still
24 ms and a stable loop. A delay margin is a time: one more sample takes exactly 12 ms off
it at the same crossover, so 36 ms leaves the goal's 24 ms in every master order.
The stiffness loop then runs at half that gain (STIFFNESS_SHARE): measured on scenario 5.5
(12 N pushes at 5 N.m/rad, where a push changes the springs' stiffness and the loop
answers by paying the tendons out), the full gain costs the position 1.92 deg RMSE
(Gauss-Seidel) against 1.33 at half of it, while the stiffness steps still settle. Margins by
python-control (stability_margins), the gain margin also at z = -1 directly."""

import json
import math
from pathlib import Path

import numpy as np

from ...errors import CosimError

TS = 0.012
DM_GOAL = 0.024     # s
GM_GOAL_DB = 6.0
GRID = np.arange(0.5, 120.0, 0.5)
STIFFNESS_SHARE = 0.5   # of the stiffness loop's largest gain with the margins


def loop_tf(model):
    import control
    a, b1, b2 = model["a"], model["b1"], model["b2"]
    return control.tf([b1, b2], np.polymul([1.0, 0.0], np.polymul([1.0, -1.0], [1.0, -a])), TS)


def margins(L):
    """(delay margin s, gain margin dB) of a discrete loop L; 0 / -inf when unstable."""
    import warnings

    import control
    with warnings.catch_warnings():  # its note that it fell back to a frequency grid
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(L, returnall=False)
    cl = control.feedback(L, 1)
    if np.any(np.abs(control.poles(cl)) >= 1.0):
        return 0.0, -math.inf
    dm = math.radians(pm) / wgc if wgc and np.isfinite(wgc) and wgc > 0 else math.inf
    # the crossing at z = -1 (the grid of stability_margins may stop short of it)
    g_nyq = abs(complex(L(-1.0)))
    gm_nyq = -20 * math.log10(g_nyq) if g_nyq > 0 else math.inf
    gm_db = 20 * math.log10(gm) if gm and np.isfinite(gm) and gm > 0 else math.inf
    return float(dm), float(min(gm_db, gm_nyq))


def check(K, G):
    """Margins of K G and of K G / z."""
    import control
    z1 = control.tf([1.0], [1.0, 0.0], TS)
    return margins(K * G), margins(K * G * z1)


def tune_loop(model):
    G = loop_tf(model)
    best = None
    for K in GRID:  # the margins shrink as K grows: the first gain that fails ends it
        (dm, gm), (dm1, gm1) = check(K, G)
        if not (dm >= 1.5 * DM_GOAL and gm >= GM_GOAL_DB and dm1 >= DM_GOAL and gm1 > 0.0):
            break
        best = (float(K), dm, gm, dm1, gm1)
    if best is None:
        raise CosimError("dual-loop tuning", "no gain keeps the margins on the identified model",
                         "check the loop identification (cosim identify's dual_loop_rig.json)")
    return best


def parameters(ident):
    """The controller's parameters from the identification (ctl.NAME -> value)."""
    k, rng, mot = ident["estimate"]["k"], ident["estimate"]["range"], ident["motors"]
    out = {"k0": k[0], "k1": k[1], "k2": k[2], "rho": ident["estimate"].get("rho", 1.0),
           "S_min": rng[0], "S_max": rng[1], "kv": mot["kv"],
           "B_pay1": mot["B_pay"][0], "B_pay2": mot["B_pay"][1], "B_wind1": mot["B_wind0"][0],
           "B_wind2": mot["B_wind0"][1], "G_wind1": mot["G_wind"][0], "G_wind2": mot["G_wind"][1]}
    return out


def run(ident_path, out):
    ident = json.loads(Path(ident_path).read_text(encoding="utf-8"))
    for key in ("estimate", "motors", "loops"):
        if key not in ident:
            raise CosimError(str(ident_path), f"no '{key}' section",
                             "give the dual_loop_rig.json that `cosim identify` writes")
    params = parameters(ident)
    rows = {}
    for loop, name in (("position", "K_theta"), ("stiffness", "K_sigma")):
        K, dm, gm, dm1, gm1 = tune_loop(ident["loops"][loop])
        if loop == "stiffness":
            K = STIFFNESS_SHARE * K
            (dm, gm), (dm1, gm1) = check(K, loop_tf(ident["loops"][loop]))
        params[name] = K
        rows[loop] = {"gain": K, "delay_margin_s": dm, "gain_margin_db": gm,
                      "delay_margin_one_more_sample_s": dm1, "gain_margin_one_more_sample_db": gm1}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"parameters": {f"ctl.{n}": v for n, v in params.items()}, "margins": rows}
    (out / "dual_loop_tuning.json").write_text(json.dumps(result, indent=1), encoding="utf-8")
    lines = ["# DualLoopController gains on the identified loop models", "",
             "| loop | gain (1/s) | delay margin | gain margin | with one more sample: delay margin | gain margin |",
             "|---|---|---|---|---|---|"]
    for loop, r in rows.items():
        lines.append(f"| {loop} | {r['gain']:g} | {1e3 * r['delay_margin_s']:.1f} ms | {r['gain_margin_db']:.1f} dB | "
                     f"{1e3 * r['delay_margin_one_more_sample_s']:.1f} ms | "
                     f"{r['gain_margin_one_more_sample_db']:.1f} dB |")
    (out / "dual_loop_margins.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return result
