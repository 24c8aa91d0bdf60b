"""What the best GAHAM table could reach in a scenario: an oracle that tunes the
gains on the scenario itself (the batch evaluator's scenario mode, the FMU
loop to 1e-11 deg). A table tuned beforehand, on loops that do not know the
scenario, has to do with less; the oracle's result is the best the search
found, not a proven optimum.

Tables searched (differential evolution within robust.bounds(robust.INVERSE), the shipped
controller's: the static inverse by default):
  single  one gain set at all 45 points (4 values)
  per_dv  one gain set per dV row, the same at every A_r (20 values): the
          scenarios hold one amplitude, so on their plateaus the table acts
          only through its dV dependence
  per_dv2 two gain sets per dV row (40 values): one at the grid amplitudes
          the scenario holds and above, one below them (the transitions
          between plateaus pass there)
Constraint (the margin goal, as a penalty: robust.margin_penalty): delay
margin >= 24 ms and gain margin >= 6 dB (both coefficient sets) at the grid
points of the amplitudes the scenario holds, per_dv2's second set also at the
grid amplitudes below them; or none (unconstrained: the loop's own latency is
the only check). Objective: the RMSE under Gauss-Seidel, under
Jacobi, or "both" = max(RMSE_GS / 1.5, RMSE_Jacobi / 2.0) (<= 1 where both
goals are met)."""

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from . import batch, robust

DEG = 180.0 / math.pi
CONFIGS = Path(__file__).resolve().parents[2] / "configs"
HELD = {1: (30,), 2: (20,), 3: (70,), 4: (40, 50), 5: (30,)}  # deg: the amplitudes each scenario holds
GOALS = {"gauss-seidel": 1.5, "jacobi": 2.0}
AMPLITUDE_TAU = 1.0  # s, the PIDScheduler FMU's amplitude_tau default
LATENCY = {"gauss-seidel": "none", "jacobi": "jacobi", "latency": "delay"}


def scenario_specs(n, loops=("gauss-seidel", "jacobi")):
    """{loop: BatchSpec} of scenario 5.n: the Signals FMU's outputs of one run (they do
    not depend on the controller) and the plant's start."""
    import orchestration as co
    from ..reproduce.robustness import loop_config

    res = co.run(loop_config(CONFIGS / f"paper_5_{n}_gaham.toml", "gauss-seidel"), out=False)
    r = np.asarray(res["signals.theta_ref"]) * DEG
    S = np.asarray(res["signals.stiffness_ref"])
    tau = robust.R_LEVER * np.asarray(res["signals.F_dist"])  # the scenario configs keep r_lever
    th0 = float(np.asarray(res["plant.theta"])[0]) * DEG
    return {lp: batch.make_scenario_spec(r, S, tau, theta0=th0, latency=LATENCY[lp], delay=1.0, amp_tau=AMPLITUDE_TAU,
                                         inverse=robust.INVERSE)
            for lp in loops}


DIM = {"single": 4, "per_dv": 20, "per_dv2": 40}
AR = np.arange(10, 100, 10)


def tables(x, kind, amplitudes=(30,)):
    """x (S, DIM[kind]) -> (S, 5, 9, 4)."""
    x = np.atleast_2d(x)
    if kind == "per_dv2":
        held, below = x[:, :20].reshape(len(x), 5, 1, 4), x[:, 20:].reshape(len(x), 5, 1, 4)
        low = AR < (min(amplitudes) // 10) * 10  # the grid columns below the held amplitudes
        return np.ascontiguousarray(np.where(low[None, None, :, None], below, held))
    g = x.reshape(len(x), 1, 4) if kind == "single" else x.reshape(len(x), 5, 4)
    g = np.broadcast_to(g, (len(x), 5, 4)) if kind == "single" else g
    return np.ascontiguousarray(np.repeat(g[:, :, None, :], 9, axis=2))


def penalty(x, kind, amplitudes):
    x = np.atleast_2d(x)
    pen = np.zeros(len(x))
    for dv in range(5):
        g = x if kind == "single" else x[:, 4 * dv:4 * dv + 4]
        for ar in amplitudes:
            pen += robust.margin_penalty(dv, float(ar), g, inverse=robust.INVERSE)
        if kind == "per_dv2":
            for ar in AR[AR < (min(amplitudes) // 10) * 10]:
                pen += robust.margin_penalty(dv, float(ar), x[:, 20 + 4 * dv:24 + 4 * dv], inverse=robust.INVERSE)
    return pen


def rmses(specs, x, kind, amplitudes=(30,)):
    t = tables(x, kind, amplitudes)
    return {lp: batch.evaluate_tables(s, t)[:, batch.PB_RMSE] for lp, s in specs.items()}


def objective(r, target):
    if target == "both":
        return np.maximum(r["gauss-seidel"] / GOALS["gauss-seidel"], r["jacobi"] / GOALS["jacobi"])
    return r[target]


def best(n, kind="per_dv", target="both", margins=True, popsize=60, maxiter=150, seed=1, specs=None):
    """The oracle's optimum for scenario 5.n: dict with the gains, the RMSEs per loop
    and the smallest margin penalty (0: margins met at the held amplitudes)."""
    specs = specs or scenario_specs(n)
    dim = DIM[kind]
    bounds = robust.bounds_list(robust.INVERSE) * (dim // 4)
    lo, hi = np.array(bounds).T

    def f(xT):
        x = np.ascontiguousarray(xT.T)
        c = objective(rmses(specs, x, kind, HELD[n]), target)
        return c + (10.0 * penalty(x, kind, HELD[n]) if margins else 0.0)

    init = qmc.scale(qmc.LatinHypercube(d=dim, rng=seed).random(popsize), lo, hi)
    res = differential_evolution(f, bounds, init=init, maxiter=maxiter, polish=False, vectorized=True,
                                 updating="deferred", tol=0.0, rng=seed)
    r = {lp: float(v[0]) for lp, v in rmses(specs, res.x[None], kind, HELD[n]).items()}
    return {"scenario": n, "kind": kind, "target": target, "margins": margins, "x": res.x.tolist(),
            "rmse": r, "penalty": float(penalty(res.x[None], kind, HELD[n])[0]), "nfev": int(res.nfev)}


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.tuning.oracle", description=__doc__)
    p.add_argument("--scenarios", type=int, nargs="+", default=[1, 4, 5])
    p.add_argument("--kinds", nargs="+", default=["single", "per_dv"], choices=list(DIM))
    p.add_argument("--targets", nargs="+", default=["both", "jacobi"], choices=["both", "jacobi", "gauss-seidel"])
    p.add_argument("--popsize", type=int, default=60)
    p.add_argument("--maxiter", type=int, default=150)
    p.add_argument("--out", default="results/tuning/oracle.md")
    a = p.parse_args(argv)
    batch.build()
    lines = ["| scenario | table | objective | margins | RMSE GS | RMSE Jacobi | margin penalty |", "|---|---|---|---|---|---|---|"]
    for n in a.scenarios:
        specs = scenario_specs(n)
        for kind in a.kinds:
            for target in a.targets:
                for m in (True, False):
                    b = best(n, kind, target, m, a.popsize, a.maxiter, specs=specs)
                    lines.append(f"| 5.{n} | {kind} | {target} | {'goal' if m else 'none'} | "
                                 f"{b['rmse']['gauss-seidel']:.2f} | {b['rmse']['jacobi']:.2f} | {b['penalty']:.2g} |")
                    print(lines[-1], np.round(b["x"], 3).tolist(), flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
