"""Sweep throughput on Dask: the same 40-run sweep of scenario 5.1 (40 s of
simulated time each, as shipped) on a LocalCluster of 1 and of 2 worker
processes; the per-run overhead (everything but the step loop), with the FMU
instances reused (the default) and, as the baseline of the same run, made new
for every run; and the 10,000-run sweep of 5.1, measured for real
(test_10000_run_sweep: several minutes on 2 cores; BENCH_SWEEP_10K=0 leaves it
out). `make bench` runs this file (`make bench-sweep` only this file); it
reports and writes results/bench/sweep.json and sweep_10k.json, and fails only
if a run fails.

Timing: each cluster is started and warmed (one short sweep: imports, FMUs
uploaded and unzipped, instances made) before the clock starts, then the sweep
is timed from the call to its table on disk (Dask scheduling, the streamed CSV
and Parquet included). 1 and 2 workers alternate, REPEATS each; the best of
each is compared (a shared host only ever slows a run down).

Per-run overhead, from the table (means): wall_time_s (the whole task in the worker:
config copy and overrides, plan, FMU reset or instantiation, initialization, the loop,
metrics) minus run_time_s (the step loop); and end to end: the
best 1-worker sweep's wall time per run minus its mean loop, which adds Dask's task
round trip and the table writes.

On a host shared with other jobs the wall-clock figures mostly measure the
others; the CPU seconds of all the sweep's processes (client, scheduler,
nannies, workers) per run do not, and give the projection for 2 free cores.
The load average is reported beside every figure."""

import json
import os
import statistics
import textwrap
import time

import psutil
import pytest

from orchestration.sweep import sweep
from orchestration.sweep.cluster import local_cluster
from support.cosim_helpers import ROOT

PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
REPEATS = 2
GOAL_RATIO, GOAL_OVERHEAD, GOAL_10K_S = 1.8, 0.20, 60.0


def _spec(path, full):
    if full:  # 10,000 runs: 50 amplitudes x 2 controllers x 100 stiffness levels
        grid = ('"signals.position_amplitude" = { start = 1, stop = 50, step = 1, unit = "deg" }\n'
                '"signals.stiffness_offset" = { start = 10, stop = 40, num = 100 }\n')
    else:  # 400 runs: long enough (~15 s on one worker) that the start and the last
        # tasks' tail do not decide the throughput, as they did with 40 runs (1.4 s)
        grid = ('"signals.position_amplitude" = { start = 5, stop = 50, step = 5, unit = "deg" }\n'
                '"signals.stiffness_offset" = { start = 10, stop = 40, num = 20 }\n')
    path.write_text(textwrap.dedent("""
        [grid]
        "pid.scheduling" = ["interpolated", "switching"]
        """) + grid + '[results]\nmetrics = ["rmse.position", "rmse.stiffness", "max_abs.V"]\n')
    return path


def _warm_spec(path):
    path.write_text('[set]\n"simulation.stop" = 0.12\n[grid]\n"signals.position_amplitude" = [0.1, 0.2, 0.3, 0.4]\n')
    return path


def _cpu_all():
    """CPU seconds of this process (client, scheduler) and all its children (nannies, workers)."""
    me = psutil.Process()
    total = 0.0
    for p in [me] + me.children(recursive=True):
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def _timed(address, spec, out, reuse=True):
    t0, c0 = time.perf_counter(), _cpu_all()
    res = sweep(PAPER, spec, out=out, scheduler=address, progress=False, plots=False, reuse=reuse)
    wall, cpu = time.perf_counter() - t0, _cpu_all() - c0
    assert res.counts == {"completed": res.table.num_rows}, res.counts
    return wall, cpu, res.rows


def _verdict(ok):
    return "met" if ok else "MISSED"


def _overhead(rows):
    """Mean set-up around the step loop in the worker, s, and its fraction of the run."""
    task = statistics.mean(r["wall_time_s"] for r in rows)
    over = statistics.mean(r["wall_time_s"] - r["run_time_s"] for r in rows)
    return over, over / task


def test_sweep_throughput_and_overhead(tmp_path):
    spec = _spec(tmp_path / "sweep.toml", full=False)
    warm = _warm_spec(tmp_path / "warm.toml")
    clusters, started = {}, {}
    for n in (1, 2):
        t0 = time.perf_counter()
        clusters[n] = local_cluster(n)
        started[n] = time.perf_counter() - t0
    walls, cpus, rows = {1: [], 2: []}, {1: [], 2: []}, {1: [], 2: []}
    try:
        for n, c in clusters.items():
            sweep(PAPER, warm, out=tmp_path / f"warm{n}", scheduler=c.scheduler_address, progress=False, plots=False)
        for k in range(REPEATS):
            for n, c in clusters.items():
                wall, cpu_all, r = _timed(c.scheduler_address, spec, tmp_path / f"w{n}-{k}")
                walls[n].append(wall)
                cpus[n].append(cpu_all)
                rows[n] += r
        # the baseline: new instances for every run, on the same 1-worker cluster, between the repeats' loads
        _, _, fresh_rows = _timed(clusters[1].scheduler_address, spec, tmp_path / "fresh", reuse=False)
    finally:
        for c in clusters.values():
            c.close()

    n_runs = len(rows[1]) // REPEATS
    best = {n: min(w) for n, w in walls.items()}
    thr = {n: n_runs / best[n] for n in best}
    ratio = thr[2] / thr[1]
    task = [r["wall_time_s"] for r in rows[1]]
    loop = [r["run_time_s"] for r in rows[1]]
    overhead = [w - l for w, l in zip(task, loop)]
    # means, not medians: run times spread (the host's load comes and goes) and the sums must add up
    med_task, med_loop, med_over = statistics.mean(task), statistics.mean(loop), statistics.mean(overhead)
    typical_over = statistics.median(overhead)  # beside the mean: how much of it is the host's stalls
    best_k = walls[1].index(best[1])
    end_to_end = best[1] / n_runs - statistics.mean(loop[best_k * n_runs:(best_k + 1) * n_runs])
    # steady state, from the runs' own clocks: first start to last finish, per repeat (fixed costs apart)
    steady = {n: max(n_runs / (max(r["started"] + r["wall_time_s"] for r in rs) - min(r["started"] for r in rs))
                     for rs in (rows[n][k * n_runs:(k + 1) * n_runs] for k in range(REPEATS)))
              for n in rows}
    fixed = best[2] - n_runs / steady[2]  # per sweep: checks, upload, submission, final table
    projected = started[2] + fixed + 10_000 / steady[2]
    # what the runs cost in CPU (their thread's time): the same with 1 and 2 workers when nothing but the
    # cores limits the scaling; on a host shared with other jobs the wall-clock ratio says little
    cpu = {n: statistics.mean(r["cpu_time_s"] for r in rows[n]) for n in rows}
    cpu_all = {n: min(c) / n_runs for n, c in cpus.items()}  # every process of the sweep, per run
    cores = len(os.sched_getaffinity(0))
    projected_idle = started[2] + fixed + 10_000 * cpu_all[2] / min(2, cores)
    fresh_over, fresh_fraction = _overhead(fresh_rows)
    report = {
        "scenario": "paper 5.1, 40.008 s simulated (3334 steps of 12 ms), GAHAM and LS",
        "runs_per_sweep": n_runs, "repeats": REPEATS, "sweep_wall_s": walls,
        "throughput_runs_per_s": thr, "ratio_2_to_1": ratio, "goal_ratio": GOAL_RATIO,
        "steady_runs_per_s": steady, "steady_ratio_2_to_1": steady[2] / steady[1], "fixed_per_sweep_s": fixed,
        "mean_task_s": med_task, "mean_loop_s": med_loop, "mean_overhead_s": med_over,
        "median_overhead_s": typical_over,
        "overhead_fraction": med_over / med_task, "end_to_end_overhead_s": end_to_end,
        "end_to_end_overhead_fraction": end_to_end / (best[1] / n_runs), "goal_overhead_fraction": GOAL_OVERHEAD,
        "new_instances_mean_overhead_s": fresh_over, "new_instances_overhead_fraction": fresh_fraction,
        "cluster_start_s": started, "projected_10000_runs_s": projected,
        "goal_10000_s": GOAL_10K_S, "cores": cores, "load_average": os.getloadavg(),
        "mean_cpu_per_run_s": cpu, "cpu_all_processes_per_run_s": cpu_all, "projected_10000_runs_idle_host_s": projected_idle,
    }
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(report, indent=1))
    print(f"\nsweep of scenario 5.1 ({n_runs} runs of 40 s simulated), best of {REPEATS}:")
    print(f"  1 worker: {thr[1]:.2f} runs/s; 2 workers: {thr[2]:.2f} runs/s; ratio {ratio:.2f} (goal >= {GOAL_RATIO}: "
          f"{_verdict(ratio >= GOAL_RATIO)} at load average {os.getloadavg()[0]:.1f})")
    print(f"  steady state (first start to last finish): {steady[1]:.2f} and {steady[2]:.2f} runs/s, "
          f"ratio {steady[2] / steady[1]:.2f}; fixed cost per sweep {fixed:.2f} s")
    print(f"  per run in the worker (mean): {med_task * 1e3:.0f} ms, of which the step loop {med_loop * 1e3:.0f} ms; "
          f"overhead {med_over * 1e3:.1f} ms = {med_over / med_task:.1%} (goal < {GOAL_OVERHEAD:.0%}: "
          f"{_verdict(med_over / med_task < GOAL_OVERHEAD)}); median "
          f"overhead {typical_over * 1e3:.1f} ms = {typical_over / statistics.median(task):.1%} of the median run")
    print(f"  baseline, new FMU instances for every run: overhead {fresh_over * 1e3:.1f} ms = {fresh_fraction:.1%}")
    print(f"  end to end (Dask, table writes): {end_to_end * 1e3:.1f} ms per run = "
          f"{end_to_end / (best[1] / n_runs):.1%} of a run")
    print(f"  CPU per run: the run's thread {cpu[1] * 1e3:.0f} ms (1 worker), {cpu[2] * 1e3:.0f} ms (2); all the "
          f"sweep's processes {cpu_all[1] * 1e3:.0f} and {cpu_all[2] * 1e3:.0f} ms; host load average "
          f"{os.getloadavg()[0]:.1f} on {cores} cores")
    print(f"  10,000 runs on 2 workers: projected {projected:.0f} s from this host's throughput, "
          f"{projected_idle:.0f} s from the sweep's CPU per run on 2 free cores (goal < {GOAL_10K_S:.0f} s; "
          f"test_10000_run_sweep measures it)")


@pytest.mark.skipif(os.environ.get("BENCH_SWEEP_10K") == "0", reason="BENCH_SWEEP_10K=0: the 10,000-run sweep left out")
def test_10000_run_sweep(tmp_path):
    """The 10,000-run sweep of scenario 5.1 for real, as a user runs it:
    sweep(..., workers=2), its own LocalCluster started and closed inside the
    timed call."""
    big = _spec(tmp_path / "big.toml", full=True)
    load0, cpu0, t0 = os.getloadavg(), _cpu_all(), time.perf_counter()
    res = sweep(PAPER, big, out=tmp_path / "big", workers=2, progress=False, plots=False)
    wall = time.perf_counter() - t0
    cpu = _cpu_all() - cpu0  # the children (the cluster's processes) are gone: this process only
    load1 = os.getloadavg()
    rows = res.rows
    assert res.counts == {"completed": 10_000}, res.counts
    task = statistics.mean(r["wall_time_s"] for r in rows)
    loop = statistics.mean(r["run_time_s"] for r in rows)
    thread_cpu = sum(r["cpu_time_s"] for r in rows)
    over, fraction = _overhead(rows)
    report = {"runs": len(rows), "wall_s": wall, "goal_s": GOAL_10K_S, "met": wall < GOAL_10K_S,
              "runs_per_s": len(rows) / wall, "mean_task_s": task, "mean_loop_s": loop,
              "mean_overhead_s": over, "overhead_fraction": fraction, "runs_cpu_s": thread_cpu,
              "client_cpu_s": cpu, "load_average_before": load0, "load_average_after": load1,
              "cores": len(os.sched_getaffinity(0))}
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep_10k.json").write_text(json.dumps(report, indent=1))
    print(f"\n10,000-run sweep of scenario 5.1 on 2 workers: {wall:.0f} s ({len(rows) / wall:.1f} runs/s; goal < "
          f"{GOAL_10K_S:.0f} s: {_verdict(wall < GOAL_10K_S)}); per run {task * 1e3:.0f} ms in the worker, loop {loop * 1e3:.0f} ms, overhead "
          f"{over * 1e3:.1f} ms = {fraction:.1%}; the runs' CPU {thread_cpu:.0f} s; load average "
          f"{load0[0]:.1f} before, {load1[0]:.1f} after (1 min)")
