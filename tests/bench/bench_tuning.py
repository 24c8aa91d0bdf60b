"""Wall time of the whole 45-point GAHAM tuning (smooth cost, population 30,
100 generations) on 2 worker processes. Goal: < 60 s. `make bench` runs this
file; it writes results/bench/tuning.json and does not touch the shipped table."""
import json
import time
from pathlib import Path

from orchestration.studies.tuning import tune

GOAL_S = 60.0


def test_tuning_45_points_on_2_cores(goal):
    t0 = time.perf_counter()
    results = tune.run_jobs(tune.jobs("smooth", seed=20240501), workers=2)
    wall = time.perf_counter() - t0
    out = Path("results/bench")
    out.mkdir(parents=True, exist_ok=True)
    info = {"wall_time_s": wall, "goal_s": GOAL_S, "points": len(results),
            "evaluations": sum(r["evaluations"] for r in results),
            "infeasible": [(r["dV"], r["A_r"]) for r in results if not r["feasible"]]}
    (out / "tuning.json").write_text(json.dumps(info, indent=1))
    print(f"\n45-point tuning: {wall:.1f} s on 2 workers (goal < {GOAL_S:g} s)")
    assert len(results) == 45  # the benchmark ran
    goal("45-point GAHAM tuning wall time, 2 workers", wall, GOAL_S, "s")
