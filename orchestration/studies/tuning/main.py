"""Command line of the tuning tool (see __init__.py)."""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from ...errors import CosimError
from . import cost, figure, moving_margins, report, robust, table, tune
from .batch import ROOT

SHIPPED = ROOT / "c_src/models/PIDScheduler/resources/gaham_gains.txt"
SHIPPED_INVERSE = ROOT / "c_src/models/PIDScheduler/resources/gaham_gains_inverse.txt"


def _parser():
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.tuning", description=__doc__)
    p.add_argument("--out", default="results/tuning", help="folder for tables, tuning.json, figures")
    p.add_argument("--table", default=None,
                   help="where the shipped (robust-cost) table goes (default: the FMU's resource file, "
                        "gaham_gains.txt, or gaham_gains_inverse.txt with --inverse)")
    p.add_argument("--inverse", action=argparse.BooleanOptionalAction, default=None,
                   help="tune for the PIDScheduler's inverse_statics = true (the FMU's default): the gains "
                        "act on eq. 10's static output, the controller inverts the Table 1 statics; "
                        "--no-inverse: the paper's PID on volts (README.md); with --models the default "
                        "is --no-inverse")
    p.add_argument("--costs", nargs="+", choices=cost.COSTS, default=["robust"],
                   help="which costs to run (default robust, the shipped one, which writes --table; "
                        "smooth and literal are the single-loop costs, for comparison)")
    p.add_argument("--combination", choices=robust.COMBINATIONS, default="mean",
                   help="robust cost: how the uncertainty set's member costs combine (default mean)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="LocalCluster worker processes (1: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the points on an existing Dask cluster, e.g. tcp://HOST:8786")
    p.add_argument("--seed", type=int, default=20240501, help="seed of point 0; point n uses seed + n")
    p.add_argument("--maxiter", type=int, default=None,
                   help=f"generations (default {tune.MAXITER}; robust cost {tune.ROBUST_MAXITER})")
    p.add_argument("--popsize", type=int, default=None,
                   help=f"population (default {tune.POPSIZE}; robust cost {tune.ROBUST_POPSIZE})")
    p.add_argument("--coefficients", choices=("published", "integrator_corrected"), default="published",
                   help="Table 1 as printed (default) or with a3 := -(1 + a1 + a2)")
    p.add_argument("--anti-windup", choices=("none", "clamping"), default="clamping",
                   help="must match the FMU's anti_windup parameter (default clamping, as the FMU)")
    p.add_argument("--models", help="tune on identified Hammerstein models (a parameter-set file as "
                                    "`cosim identify` writes, hammerstein_models.txt) instead of Table 1")
    p.add_argument("--margin-slopes", choices=("both", "holding"), default="both",
                   help="with --models: where the margin penalty linearizes the identified models, at the "
                        "holding voltage and the steepest slope the link moves at (default both), or only "
                        "at the holding voltage (as on Table 1); see moving_margins.py")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--dual-loop", metavar="FILE",
                   help="tune the DualLoopController's two gains on the loop models in FILE (the "
                        "dual_loop_rig.json `cosim identify` writes) instead of the GAHAM table; writes "
                        "dual_loop_tuning.json (the controller's parameters) and dual_loop_margins.md to --out")
    return p


def _rows(results):
    rows = []
    for r in results:
        m = r["metrics"]
        note = (f"cost={r['cost']:.4g} rmse={m['rmse']:.3g}deg ss={m['ss_err']:.3g}deg "
                f"du={m['du_rms']:.3g}V" + ("" if r["feasible"] else " INFEASIBLE"))
        if r.get("robust", {}).get("unsettled"):
            note += f" unsettled in {len(r['robust']['unsettled'])}/{len(r['robust']['members'])} loops"
        if r.get("on_bounds"):
            note += " BOUND: " + "; ".join(r["on_bounds"])
        rows.append((r["dV"], r["A_r"], *r["gains"], note))
    return rows


def _gain_array(results):
    g = np.zeros((len(table.DV), len(table.AR), 4))
    for r in results:
        g[r["dV"] - 1, table.AR.index(int(r["A_r"]))] = r["gains"]
    return g


def _robust_outputs(out, results, args, run, coeffs=None):
    """margins.md (python-control margins per point, bounds, worst members) and
    the Fig. 12-style trend figure of the robust table; on identified models
    (coeffs) the margins at their holding and moving slopes."""
    rows = report.margin_rows(results, inverse=True) if args.inverse else (
        None if coeffs is None else moving_margins.margin_rows(results, coeffs))
    lines, summary = report.margin_table(results, rows)
    gains = _gain_array(results)
    sens = report.sensitivity(results, args.anti_windup, coeffs=coeffs, margin_slopes=_slopes(args),
                              inverse=args.inverse)
    tr = report.trends(gains, sens)
    (out / "margins.md").write_text("\n".join(["# Robust GAHAM table: margins of the linearized loop\n", *lines, "",
                                               "## The paper's Fig. 12 trends, measured\n",
                                               *[f"- {k}: {v}" for k, v in tr.items()], ""]), encoding="utf-8")
    run.update({"margins": summary, "trends": tr})
    print(f"robust: smallest delay margin {1e3 * summary['worst_dm_s']:.1f} ms, gain margin "
          f"{summary['worst_gm_db']:.1f} dB; misses: {', '.join(summary['misses']) or 'none'}; "
          f"on a bound: {sum(bool(r['on_bounds']) for r in results)} of 45 points (margins.md)")
    if not args.no_figures:
        report.figure(out / "fig12_robust_trends.png", gains, sens, "Robust GAHAM gains over (dV, A_r)",
                      inverse=args.inverse)


def _slopes(args):
    return None if args.margin_slopes == "both" else ("holding",)


def main(argv=None):
    try:
        return _main(argv)
    except CosimError as e:  # e.g. an unreachable --scheduler
        print(f"cosim tune: error: {e.text()}", file=sys.stderr)
        return 2


def _main(argv):
    args = _parser().parse_args(argv)
    if args.dual_loop:
        from . import dual_loop
        r = dual_loop.run(args.dual_loop, args.out)
        m = r["margins"]
        print("dual-loop gains: " + ", ".join(
            f"{loop} {v['gain']:g} 1/s ({1e3 * v['delay_margin_s']:.1f} ms, {v['gain_margin_db']:.1f} dB)"
            for loop, v in m.items()) + f"; parameters in {Path(args.out) / 'dual_loop_tuning.json'}")
        return 0
    if args.inverse and args.models:
        print("cosim tune: error: --inverse with --models: the PIDScheduler's static inverse uses the Table 1 "
              "statics, not identified ones; tune identified models on volts (leave --inverse out)", file=sys.stderr)
        return 2
    if args.inverse is None:  # the FMU's default, except on identified models
        args.inverse = robust.INVERSE and not args.models
    if args.table is None:
        args.table = str(SHIPPED_INVERSE if args.inverse else SHIPPED)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    corrected = args.coefficients == "integrator_corrected"
    report = {"settings": {"popsize": args.popsize, "maxiter": args.maxiter, "seed": args.seed,
                           "workers": args.workers, "scheduler": args.scheduler, "coefficients": args.coefficients,
                           "anti_windup": args.anti_windup, "bounds": cost.BOUNDS, "inverse": args.inverse,
                           "w_du": cost.W_DU, "w_ss": cost.W_SS, "ss_feasible_deg": cost.SS_FEASIBLE,
                           "reference": "step 0 -> A_r through 1/(0.25 s + 1)^2", "duration_s": 10.0,
                           "robust": {"combination": args.combination, "plateau_s": robust.PLATEAU,
                                      "w_du": robust.W_DU_INVERSE if args.inverse else robust.W_DU,
                                      "bounds": robust.bounds(args.inverse),
                                      "members": [n for n, _ in robust.members(0)],
                                      "dm_goal_s": robust.DM_GOAL, "gm_goal_db": robust.GM_GOAL_DB}},
              "runs": {}}
    given_pop, given_maxiter = args.popsize, args.maxiter
    coeffs = None
    if args.models:
        from ..identify.models import read_parameter_set

        coeffs = read_parameter_set(args.models)
        report["settings"]["models"] = str(args.models)
        report["settings"]["margin_slopes"] = args.margin_slopes
        report["settings"]["robust"]["members"] = [n for n, _ in robust.members(0, identified=True)]
    for kind in args.costs:
        t0 = time.perf_counter()
        robust_kind = kind == "robust"
        pop = given_pop or (tune.ROBUST_POPSIZE if robust_kind else tune.POPSIZE)
        maxiter = given_maxiter or (tune.robust_maxiter(args.inverse) if robust_kind else tune.MAXITER)
        job_list = tune.jobs(kind, args.seed, corrected, args.anti_windup, maxiter, pop, args.combination, coeffs,
                             inverse=args.inverse and kind == "robust")
        for j in job_list:
            j["margin_slopes"] = _slopes(args)
        results = tune.run_jobs(job_list, args.workers, args.scheduler)
        wall = time.perf_counter() - t0
        infeasible = [(r["dV"], r["A_r"]) for r in results if not r["feasible"]]
        what = ("robust cost over the uncertainty set of orchestration/studies/tuning/robust.py, "
                f"{args.combination} of its members + margin penalty" if kind == "robust"
                else f"{kind} cost, see orchestration/studies/tuning/cost.py")
        header = [f"GAHAM gains tuned by `python -m orchestration.studies.tuning` ({what})",
                  f"differential_evolution popsize {pop} maxiter {maxiter} seed {args.seed}+n, "
                  + (f"models {args.models}" if args.models else
                     "Table 1 published and corrected" if kind == "robust" else f"Table 1 {args.coefficients}")
                  + f", anti-windup {args.anti_windup}"
                  + (", inverse_statics = true (gains in deg of static output per deg)" if args.inverse else ""),
                  "infeasible points (kept as tuned, marked INFEASIBLE): "
                  + (", ".join(f"dV={d} A_r={a:g}" for d, a in infeasible) or "none")]
        unit = "deg" if args.inverse and kind == "robust" else "V"
        table.write(out / f"gaham_gains_{kind}.txt", _rows(results), header, unit)
        if kind == "robust" and args.table:
            table.write(args.table, _rows(results), header, unit)
        report["runs"][kind] = {"wall_time_s": wall, "popsize": pop, "maxiter": maxiter, "infeasible": infeasible,
                                "mean_cost": float(np.mean([r["cost"] for r in results])),
                                "points": results}
        where = args.scheduler or f"{args.workers} workers"
        print(f"{kind}: 45 points in {wall:.1f} s on {where}; "
              f"mean cost {report['runs'][kind]['mean_cost']:.4g}; infeasible: "
              + (", ".join(f"(dV={d}, A_r={a:g})" for d, a in infeasible) or "none"))
        if kind == "robust":
            _robust_outputs(out, results, args, report["runs"][kind], coeffs)
        if not args.no_figures:
            figure.fig12(out / f"fig12_{kind}.png", _gain_array(results),
                         f"GAHAM gains, {kind} cost (cf. paper Fig. 12)")
            figure.step_responses(out / f"steps_{kind}.png", results, f"Tuned step responses, {kind} cost",
                                  corrected, args.anti_windup)
    (out / "tuning.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    if args.table and "robust" in args.costs:
        print(f"shipped table written to {args.table}")
    print(f"results in {out}/")
    return 0
