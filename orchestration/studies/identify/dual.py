"""Position and stiffness on the physical virtual rig, for `make reproduce`: `cosim identify`
(the stiffness estimate, the motors' breakaway inverse, the two loops), `cosim tune
--dual-loop`, then scenarios 5.1-5.5 (rig_5_*.toml) with the DualLoopController so
identified and tuned, in Gauss-Seidel (rig first, the FMI-consistent point, and controller
first) and Jacobi order and with one sample of latency,
beside GAHAM and LS on the same rig reading the same encoder; one report, DUAL-REPORT.md,
with every goal's figure."""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import orchestration as co

from ...errors import CosimError
from ..reproduce import claims, paper
from ..tuning.main import main as tune
from . import dual_scenarios as D
from . import limits
from .main import main as identify
from .scenarios import encoder_loop

ORDERS = ("gauss-seidel", "jacobi")


def _settle(m, moving):
    vals = [s["worst_over_tol"] for s in m["settling"] if s["moving"] == moving]
    return max(vals) if vals else 0.0


def scenarios(params):
    """{key: metrics} for the DualLoopController in both orders and with latency, and
    GAHAM / LS on the same rig (the paper's configs on model = physical, reading the
    encoder); the claims' verdicts."""
    out, verdicts, rows = {}, [], []
    for n in range(1, 6):
        for order in ORDERS + ("gauss-seidel, controller first", "gauss-seidel+latency"):
            base = order.split("+")[0].split(",")[0]
            m = D.metrics(D.run(n, base, params, latency=order.endswith("latency"),
                                ctl_first=order.endswith("first")))
            out[f"5.{n} {order}"] = m
            line = (f"| 5.{n} | {order} | {m['rmse_deg']:.2f} | {m['stiff_rmse']:.2f} | {m['sign_changes_per_s']:.2f} | "
                    f"{_settle(m, False):.2f} | {_settle(m, True):.2f} |")
            if order in ORDERS:
                over = {"simulation.algorithm": base, "plant.model": "physical"}
                g = co.run(encoder_loop(n, "gaham"), out=False, overrides=over)
                ls = co.run(encoder_loop(n, "ls"), out=False, overrides=over)
                mg, ml = paper.metrics(g), paper.metrics(ls)
                out[f"5.{n} {order} gaham"], out[f"5.{n} {order} ls"] = mg, ml
                line += (f" {mg['rmse_deg']:.2f} / {ml['rmse_deg']:.2f} | {mg['stiff_rmse']:.2f} / {ml['stiff_rmse']:.2f} |"
                         f" {mg['sign_changes_per_s']:.1f} / {ml['sign_changes_per_s']:.1f} |")
                for statement, verdict in claims.judge(f"5.{n}", g, ls):
                    verdicts.append(f"- 5.{n} ({order}) \"{statement}\": {verdict}")
            else:
                line += " | | |"
            rows.append(line)
    return out, rows, verdicts


def goal_rows(s, rest_moved, rest_m, times, tuning, ident, settle_t):
    dual = {k: v for k, v in s.items() if not k.endswith(("gaham", "ls"))}
    gs = [v for k, v in dual.items() if k.endswith("gauss-seidel")]
    ja = [v for k, v in dual.items() if k.endswith("jacobi")]
    main = gs + ja
    marg = tuning["margins"]
    est = ident["estimate"]
    rows = [
        ("stiffness estimate within 5 % of the true stiffness over 5..50 N.m/rad, at rest / moving",
         f"{100 * est['max_rel_error_rest']:.1f} % / {100 * est['max_rel_error_moving']:.1f} %",
         max(est["max_rel_error_rest"], est["max_rel_error_moving"]) <= 0.05),
        ("stiffness RMSE <= 4 N.m/rad, every scenario, GS and Jacobi",
         f"worst {max(m['stiff_rmse'] for m in main):.2f}", max(m["stiff_rmse"] for m in main) <= 4.0),
        ("within max(5 %, 1 N.m/rad) from 1 s after each jump, at rest (worst error / tolerance)",
         f"{max(max(_settle(m, False) for m in main), max(x['worst_over_tol'] for x in rest_m['settling'])):.2f}",
         max(max(_settle(m, False) for m in main), max(x["worst_over_tol"] for x in rest_m["settling"])) <= 1.0),
        ("the same while moving", f"{max(_settle(m, True) for m in main):.2f}",
         max(_settle(m, True) for m in main) <= 1.0),
        ("position RMSE <= 1.5 deg (GS)", f"worst {max(m['rmse_deg'] for m in gs):.2f}",
         max(m["rmse_deg"] for m in gs) <= 1.5),
        ("position RMSE <= 2.0 deg (Jacobi)", f"worst {max(m['rmse_deg'] for m in ja):.2f}",
         max(m["rmse_deg"] for m in ja) <= 2.0),
        ("stiffness steps 10 <-> 45 at a constant position move the link <= 1 deg", f"{rest_moved:.2f} deg",
         rest_moved <= 1.0),
        ("motor commands change sign <= 3 per second (worst motor, every run)",
         f"{max(max(m['sign_changes_per_s'] for m in dual.values()), rest_m['sign_changes_per_s']):.2f}",
         max(max(m["sign_changes_per_s"] for m in dual.values()), rest_m["sign_changes_per_s"]) <= 3.0),
        ("delay margin >= 24 ms, gain margin >= 6 dB on the identified models, both loops",
         " ; ".join(f"{k} {1e3 * v['delay_margin_s']:.1f} ms, {v['gain_margin_db']:.1f} dB" for k, v in marg.items()),
         all(v["delay_margin_s"] >= 0.024 and v["gain_margin_db"] >= 6.0 for v in marg.values())),
        ("identify + tune + scenarios < 5 min", f"{times['total_s']:.0f} s", times["total_s"] < 300),
    ]
    lines = ["## Goals", "", "| goal | measured | |", "|---|---|---|",
             *[f"| {g} | {m} | {'met' if ok else 'NOT met'} |" for g, m, ok in rows], ""]
    up = [x for x in settle_t if x[1] > x[0]]
    down = [x for x in settle_t if x[1] < x[0]]
    t_up, t_down = limits.fastest_change(10.0, 45.0)[0], limits.fastest_change(45.0, 10.0)[0]
    lines += [f"Physical limit (`limits.py`, both motors at V_limit, link balanced): 10 -> 45 N.m/rad takes at "
              f"least {1e3 * t_up:.0f} ms, 45 -> 10 at least {1e3 * t_down:.0f} ms. Measured settling into the "
              f"tolerance at rest: {1e3 * max(x[2] for x in up):.0f} ms up, {1e3 * max(x[2] for x in down):.0f} ms "
              "down (the goal allows 1 s).", ""]
    return lines, rows


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.identify.dual", description=__doc__)
    p.add_argument("--out", default="results/reproduce/dual")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    times = {}
    try:
        ident_dir = out / "identify"
        if identify(["--out", str(ident_dir)]) != 0:
            return 2
        times["identify_s"] = time.monotonic() - t0
        t1 = time.monotonic()
        if tune(["--dual-loop", str(ident_dir / "dual_loop_rig.json"), "--out", str(out / "tuning")]) != 0:
            return 2
        times["tuning_s"] = time.monotonic() - t1
        tuning = json.loads((out / "tuning" / "dual_loop_tuning.json").read_text(encoding="utf-8"))
        params = tuning["parameters"]
        t2 = time.monotonic()
        s, rows, verdicts = scenarios(params)
        rest_moved, rest_res = D.rest_steps(params)
        rest_m = D.metrics(rest_res)
        times["scenarios_s"] = time.monotonic() - t2
    except CosimError as e:
        print(f"error: {e.text()}", file=sys.stderr)
        return 2
    times["total_s"] = time.monotonic() - t0
    ident = json.loads((ident_dir / "identify.json").read_text(encoding="utf-8"))
    goals, goal_table = goal_rows(s, rest_moved, rest_m, times, tuning, ident, limits.settling_times(rest_res))
    text = ["# Position and stiffness on the physical virtual rig (DualLoopController)", "",
            "Identified by `cosim identify` (`identify/`), tuned by `cosim tune --dual-loop` (`tuning/`), run on "
            "the shipped configs rig_5_*.toml with the tuned parameters. The controller reads the quantized "
            "encoders only; the RMSE compare the rig's TRUE angle and stiffness with the references.", "",
            *goals, "## Scenarios", "",
            "DualLoopController: position RMSE (deg), stiffness RMSE (N.m/rad), motor command sign changes per "
            "second (worst motor), worst error / tolerance from 1 s after a stiffness jump at rest and moving. "
            "GAHAM / LS: the paper's configs on the same rig reading the same encoder (shipped gains and eq. 4), "
            "their voltage increment's sign changes per second.", "",
            "| scenario | order | position | stiffness | sign changes/s | settle rest | settle moving | "
            "GAHAM / LS position | GAHAM / LS stiffness | GAHAM / LS osc. |",
            "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
            f"Stiffness steps 10 <-> 45 N.m/rad every 3 s at 0 deg: the link moved at most {rest_moved:.2f} deg, "
            f"sign changes {rest_m['sign_changes_per_s']:.2f} per second.", "",
            "## The paper's statements on the same rig (GAHAM and LS)", "", *verdicts, "",
            (ident_dir / "REPORT.md").read_text(encoding="utf-8").replace("# Identification report",
                                                                          "## Identification")
            .replace("\n## ", "\n### "),
            (out / "tuning" / "dual_loop_margins.md").read_text(encoding="utf-8").replace("# ", "## "),
            f"Wall time: identify {times['identify_s']:.0f} s, tuning {times['tuning_s']:.0f} s, "
            f"scenarios {times['scenarios_s']:.0f} s, total {times['total_s']:.0f} s.", ""]
    (out / "DUAL-REPORT.md").write_text("\n".join(text), encoding="utf-8")
    (out / "dual.json").write_text(json.dumps({"times": times, "scenarios": s, "goals": goal_table}, indent=1,
                                              default=lambda x: x if not isinstance(x, np.generic) else x.item()),
                                   encoding="utf-8")
    print(f"dual-loop pipeline: {times['total_s']:.0f} s; report in {out / 'DUAL-REPORT.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
