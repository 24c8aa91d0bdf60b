"""`make bench` reports, it does not judge a noisy host: each benchmark
records its figures beside their goals with the `goal` fixture; the table of
all of them, with a verdict each, is printed at the end and written to
results/bench/goals.json. A benchmark fails only when it could not run
(a step refused, a tool missing), never because a figure missed its goal."""
import json
from pathlib import Path

import pytest

ROWS = []
OUT = Path(__file__).resolve().parents[2] / "results" / "bench"


class Goals:
    def __call__(self, name, figure, goal, unit="", higher_is_better=False, note=""):
        """Record one figure against its goal (figure <= goal, or >= when higher is better)."""
        met = figure >= goal if higher_is_better else figure <= goal
        ROWS.append({"benchmark": name, "figure": figure, "goal": goal, "unit": unit,
                     "goal_is": ">=" if higher_is_better else "<=", "met": bool(met),
                     "note": note})
        return met


@pytest.fixture
def goal():
    return Goals()


def _fmt(x):
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def pytest_terminal_summary(terminalreporter):
    if not ROWS:
        return
    tr = terminalreporter
    tr.section("benchmark goals (a missed goal is reported, not failed)")
    width = max(len(r["benchmark"]) for r in ROWS)
    for r in ROWS:
        verdict = "met" if r["met"] else "MISSED"
        tr.write_line(f"  {r['benchmark']:<{width}}  {_fmt(r['figure']):>10} {r['unit']:<6} goal "
                      f"{r['goal_is']} {_fmt(r['goal']):<8} {verdict}"
                      + (f"  ({r['note']})" if r["note"] else ""))
    missed = sum(not r["met"] for r in ROWS)
    tr.write_line(f"  {len(ROWS) - missed} of {len(ROWS)} goals met")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "goals.json").write_text(json.dumps(ROWS, indent=2) + "\n")
