"""The whole data-driven pipeline on the physical virtual rig, for `make reproduce`:
identify (stiffness map, PRBS, Hammerstein and linear models), retune the 45 GAHAM gain sets
on the identified models, run scenarios 5.1-5.5 with GAHAM and LS on the rig, one report
(RIG-REPORT.md) with the figures beside it."""

import argparse
import json
import sys
import time
from pathlib import Path

from ...errors import CosimError
from ..tuning.main import main as tune
from .main import main as identify
from . import scenarios


def goal_lines(ident, tuning, summary, times):
    """The goals of the pipeline beside what this run measured (markdown lines)."""
    def ok(flag):
        return "met" if flag else "NOT met"

    imp, stiff = ident["min_improvement_percent"], 100 * ident["stiffness"]["max_rel_error"]
    marg = tuning["runs"]["robust"]["margins"]
    rows = [("Hammerstein validation RMSE improvement over linear >= 85 %", f"{imp:.1f} % (smallest dV)", imp >= 85),
            ("identified stiffness map within 10 % of the rig's over 5..50 N.m/rad", f"{stiff:.1f} %", stiff <= 10),
            ("margins of the retuned loop on the identified models (holding and moving slope) >= 24 ms, 6 dB",
             f"{1e3 * marg['worst_dm_s']:.1f} ms, {marg['worst_gm_db']:.1f} dB",
             marg["worst_dm_s"] >= 0.0235 and marg["worst_gm_db"] >= 6.0 - 1e-3)]
    for algo in ("gauss-seidel", "jacobi"):
        worst = max(max(summary[f"5.{n} {algo}"]["plateau_max_err_deg"]) for n in (1, 4))
        rows.append((f"GAHAM max abs error < 0.5 deg from 3 s after each jump, 5.1 and 5.4, {algo}",
                     f"worst {worst:.3g} deg", worst < 0.5))
        ratios = [summary[f"5.{n} {algo}"]["rmse_ratio_rig_to_models"] for n in range(1, 6)]
        rows.append((f"GAHAM RMSE on the rig <= 1.5 x on its identified models, 5.1-5.5, {algo}",
                     " / ".join(f"{r:.2f}" for r in ratios), max(ratios) <= 1.5))
    rows.append(("pipeline < 5 min", f"{times['total_s']:.0f} s", times["total_s"] < 300))
    return ["## Goals", "", "| goal | measured | |", "|---|---|---|",
            *[f"| {g} | {m} | {ok(f)} |" for g, m, f in rows], ""]


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.identify.rig", description=__doc__)
    p.add_argument("--out", default="results/reproduce/rig")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    times = {}
    try:
        ident = out / "identify"
        if identify(["--out", str(ident)]) != 0:
            return 2
        times["identify_s"] = time.monotonic() - t0
        models = ident / "hammerstein_models.txt"
        gains = out / "gaham_gains_rig.txt"
        t1 = time.monotonic()
        tune(["--out", str(out / "tuning"), "--table", str(gains), "--costs", "robust",
                          "--models", str(models), "--workers", str(args.workers), "--no-figures"])
        times["tuning_s"] = time.monotonic() - t1
        t2 = time.monotonic()
        lines, summary = scenarios.run_all(out, gains, models, ident / "stiffness_map.txt")
        times["scenarios_s"] = time.monotonic() - t2
    except CosimError as e:
        print(f"error: {e.text()}", file=sys.stderr)
        return 2
    times["total_s"] = time.monotonic() - t0
    ident_report = (ident / "REPORT.md").read_text(encoding="utf-8")
    goals = goal_lines(json.loads((ident / "identify.json").read_text(encoding="utf-8")),
                       json.loads((out / "tuning" / "tuning.json").read_text(encoding="utf-8")), summary, times)
    text = ["# The data-driven pipeline on the physical virtual rig", "",
            "Stiffness map, identification and figures: `identify/` (its report follows); GAHAM gains "
            "retuned on the identified models: `gaham_gains_rig.txt`; scenario figures: "
            "`fig_rig_5_*.png`.", "", *goals,
            ident_report.replace("# Identification report", "## Identification").replace("\n## ", "\n### "),
            *lines,
            f"Wall time: identify {times['identify_s']:.0f} s, tuning {times['tuning_s']:.0f} s, "
            f"scenarios {times['scenarios_s']:.0f} s, total {times['total_s']:.0f} s.", ""]
    (out / "RIG-REPORT.md").write_text("\n".join(text), encoding="utf-8")
    (out / "rig.json").write_text(json.dumps({"times": times, "scenarios": summary}, indent=1, default=float),
                                  encoding="utf-8")
    print(f"rig pipeline: {times['total_s']:.0f} s; report in {out / 'RIG-REPORT.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
