"""Wall and CPU time of the shipped (robust) 45-point GAHAM tuning, as `make
tune` runs it: 14 loops per candidate, population 20, 30 generations (the default
controller's static inverse; 60 on volts), 2 worker processes. Goal: < 60 s wall, reported in the bench summary (a missed goal does not fail the bench). CPU time is reported beside it: on the shared
machines the wall time depends on the others' load, CPU time much less.
Writes results/bench/robust_tuning.json; does not touch the shipped table."""
import json
import os
import time
from pathlib import Path

from orchestration.studies.tuning import tune

GOAL_S = 60.0


def test_robust_tuning_45_points_on_2_cores(goal):
    c0, t0 = os.times(), time.perf_counter()
    jobs = tune.jobs("robust", seed=20240501, anti_windup="clamping", popsize=tune.ROBUST_POPSIZE,
                     maxiter=tune.robust_maxiter(tune.robust.INVERSE))
    results = tune.run_jobs(jobs, workers=2)
    wall, c1 = time.perf_counter() - t0, os.times()
    cpu = (c1.user + c1.system + c1.children_user + c1.children_system) - (
        c0.user + c0.system + c0.children_user + c0.children_system)
    out = Path("results/bench")
    out.mkdir(parents=True, exist_ok=True)
    info = {"wall_time_s": wall, "cpu_time_s": cpu, "goal_s": GOAL_S, "points": len(results),
            "evaluations": sum(r["evaluations"] for r in results), "loadavg": os.getloadavg()}
    (out / "robust_tuning.json").write_text(json.dumps(info, indent=1))
    print(f"\nrobust 45-point tuning: {wall:.1f} s wall, {cpu:.1f} s CPU on 2 workers "
          f"(goal < {GOAL_S:g} s wall; load average {os.getloadavg()[0]:.1f})")
    assert len(results) == 45
    goal("robust 45-point GAHAM tuning wall time, 2 workers", wall, GOAL_S, "s",
         note=f"CPU {cpu:.1f} s; load average {os.getloadavg()[0]:.1f}")
