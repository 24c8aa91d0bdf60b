"""Macro steps per second of the master against libcosim (libcosimpy),
both stepping the same FMI 2.0 FMUs with the same connections in the same
run. `make bench` runs this file (it is not collected by `make test`).

The system is the paper's loop (Signals -> PIDScheduler <-> AVSAPlant) once
fmus/PIDScheduler.fmu exists; until then it is Signals + AVSAPlant + the Gain
and Filter test FMUs, and the report says so. Results are printed and
written to results/bench/master.json.

Ours: the step loop's wall time (Result.wall_time), nothing recorded unless
the case says so; the compiled loop (c_src/steploop/) and, in the same run,
the Python loop (COSIM_LOOP=python). The FMUs' own time per step is that of
the compiled loop itself, timed in C (COSIM_LOOP_PROFILE=1: a C importer
making the same calls and copies); the master's own time is the whole step's
less that, reported as their ratio. libcosim: the wall time of simulate_until (which also
holds its initialization, well under 1 % of these runs), default fixed-step
algorithm, no observer. Each case runs REPEATS times, interleaved; medians
and bests are reported, the goal (ratio >= 1) is judged on medians."""

import json
import os
import statistics
import time

import pytest

import orchestration as co
from orchestration.system.fmu_info import load_fmu_info
from support.cosim_helpers import FMUS, ROOT, built_fmu, project_fmu, write_config

STEP = 0.012
STEPS = 20000  # 240 s of simulated time at the paper's 12 ms
REPEATS = 5
GOAL_LIBCOSIM_RATIO = 10.0  # the compiled loop against libcosim (the Python loop's goal was 1)
GOAL_STEPS, GOAL_STEPS_CSV = 600_000, 300_000


def paper_loop():
    """(name, {component: fmu}, [(src, dst)], {component: {parameter: value}})."""
    if (FMUS / "PIDScheduler.fmu").is_file():
        return ("paper loop: Signals -> PIDScheduler <-> AVSAPlant",
                {"signals": project_fmu("Signals"), "pid": FMUS / "PIDScheduler.fmu",
                 "plant": project_fmu("AVSAPlant")},
                [("signals.theta_ref", "pid.theta_ref"), ("signals.stiffness_ref", "pid.stiffness_ref"),
                 ("plant.theta", "pid.theta"), ("pid.V1", "plant.V1"), ("pid.V2", "plant.V2"),
                 ("signals.F_dist", "plant.F_dist")], {})
    return ("stand-in (PIDScheduler.fmu not built yet): Signals -> AVSAPlant, Signals -> Gain -> Filter -> Gain",
            {"signals": project_fmu("Signals"), "plant": project_fmu("AVSAPlant"), "g": built_fmu("Gain"),
             "f": built_fmu("Filter"), "g2": built_fmu("Gain")},
            [("signals.F_dist", "plant.F_dist"), ("signals.theta_ref", "g.u"), ("g.y", "f.u"), ("f.y", "g2.u")],
            {"g": {"k": 2.0}, "f": {"T": 0.5}, "g2": {"k": -0.5}})


def our_config(tmp, system, algorithm, record):
    _, fmus, conns, params = system
    lines = ["connections = [" + ", ".join(f'"{a} -> {b}"' for a, b in conns) + "]",
             "[simulation]", f"step = {STEP}", f"stop = {STEPS * STEP:.6f}", f'algorithm = "{algorithm}"']
    for name, fmu in fmus.items():
        lines += [f"[components.{name}]", f'fmu = "{fmu}"']
        if params.get(name):
            lines.append("parameters = { " + ", ".join(f"{k} = {v}" for k, v in params[name].items()) + " }")
    lines += ["[record]", "variables = []" if not record else "", "[outputs]", "plots = false", "mat = false"]
    return write_config(tmp, "\n".join(lines) + "\n", name=f"bench_{algorithm}_{record}.toml")


def ours(cfg, record=False, out=None, loop="compiled", profile=False):
    """Steps per second of one run; loop "python" sets COSIM_LOOP=python;
    profile: (steps/s, s per step inside the C loop) with COSIM_LOOP_PROFILE=1."""
    env = {"COSIM_LOOP": "python" if loop == "python" else None, "COSIM_LOOP_PROFILE": "1" if profile else None}
    old = {k: os.environ.get(k) for k in env}
    try:
        for k, v in env.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
        res = co.run(cfg, out=out if record else False)
    finally:
        for k, v in old.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
    assert res.status == "completed" and res.steps == STEPS
    assert res.metrics["step_loop"].startswith(loop), res.metrics["step_loop"]
    if profile:
        return res.steps / res.wall_time, res.metrics["c_loop_time_s"] / res.steps
    return res.steps / res.wall_time


def libcosim(system):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    _, fmus, conns, params = system
    ex = CosimExecution.from_step_size(int(round(STEP * 1e9)))
    index, infos = {}, {}
    for name, fmu in fmus.items():
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=name))
        infos[name] = load_fmu_info(fmu)
    for name, values in params.items():
        for var, value in values.items():
            ex.real_initial_value(index[name], infos[name].variables[var].vr, float(value))
    for src, dst in conns:
        (a, av), (b, bv) = src.split("."), dst.split(".")
        ex.connect_real_variables(index[a], infos[a].variables[av].vr, index[b], infos[b].variables[bv].vr)
    t = time.perf_counter()
    assert ex.simulate_until(int(round(STEPS * STEP * 1e9)))
    return STEPS / (time.perf_counter() - t)


def test_master_steps_per_second_against_libcosim(tmp_path, goal):
    pytest.importorskip("libcosimpy", reason="pip install -r requirements-bench.txt")
    system = paper_loop()
    gs, rec = our_config(tmp_path, system, "gauss-seidel", False), our_config(tmp_path, system, "gauss-seidel", True)
    fmu_time = []  # (steps/s, s per step inside the C loop: the FMUs' calls as a C importer makes them)

    def profiled():
        fmu_time.append(ours(gs, profile=True))
        return fmu_time[-1][0]

    cases = {
        "ours_gauss_seidel": lambda: ours(gs),
        "ours_jacobi": lambda: ours(our_config(tmp_path, system, "jacobi", False)),
        "ours_gauss_seidel_recording_csv": lambda: ours(rec, record=True, out=tmp_path / "out"),
        "python_loop_gauss_seidel": lambda: ours(gs, loop="python"),
        "python_loop_gauss_seidel_recording_csv": lambda: ours(rec, record=True, out=tmp_path / "out", loop="python"),
        "ours_gauss_seidel_c_loop_timed": profiled,
        "libcosim": lambda: libcosim(system),
    }
    runs = {name: [] for name in cases}
    for _ in range(REPEATS):  # interleaved: the machine's load (2 shared cores) hits all alike
        for name, case in cases.items():
            runs[name].append(case())
    report = {"system": system[0], "fmus": len(system[1]), "connections": len(system[2]), "steps": STEPS,
              "step": STEP, "repeats": REPEATS, "load_average": os.getloadavg()}
    for name, values in runs.items():
        report[name] = {"median": statistics.median(values), "best": max(values),
                        "runs": [round(v) for v in values]}
    for algo in ("gauss_seidel", "jacobi"):
        for stat in ("median", "best"):
            report[f"ratio_{algo}_{stat}"] = report[f"ours_{algo}"][stat] / report["libcosim"][stat]
    report["ratio_to_python_loop_median"] = report["ours_gauss_seidel"]["median"] / \
        report["python_loop_gauss_seidel"]["median"]
    # the master's own time per step: the whole step's less the C importer's, both from the same
    # (timed) runs; the Python loop's against the median C importer time of those runs
    fmu = statistics.median(inside for _, inside in fmu_time)
    own = statistics.median(1.0 / rate - inside for rate, inside in fmu_time)
    report["fmu_time_per_step_s"] = fmu
    report["master_time_per_step_s"] = own
    report["master_to_fmu_time_ratio"] = own / fmu
    report["python_loop_master_to_fmu_time_ratio"] = (1.0 / report["python_loop_gauss_seidel"]["median"] - fmu) / fmu
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "master.json").write_text(json.dumps(report, indent=2) + "\n")
    print("\n" + json.dumps(report, indent=2))
    # libcosim's per-step thread-pool hand-over makes its speed vary several-fold on
    # shared cores: the goal is judged on medians, both statistics are reported
    goal("master steps/s over libcosim's (Gauss-Seidel, median)",
         report["ratio_gauss_seidel_median"], GOAL_LIBCOSIM_RATIO, "x", higher_is_better=True,
         note=f"best-of ratio {report['ratio_gauss_seidel_best']:.3g}")
    goal("paper loop steps/s, compiled loop, nothing recorded (median)", report["ours_gauss_seidel"]["median"],
         GOAL_STEPS, "1/s", higher_is_better=True,
         note=f"{report['ratio_to_python_loop_median']:.3g}x the Python loop; the FMUs alone "
              f"{1 / fmu:.3g} steps/s; load average {report['load_average'][0]:.1f}")
    goal("paper loop steps/s, compiled loop, every output recorded to CSV (median)",
         report["ours_gauss_seidel_recording_csv"]["median"], GOAL_STEPS_CSV, "1/s", higher_is_better=True,
         note=f"Python loop {report['python_loop_gauss_seidel_recording_csv']['median']:.3g}")
    goal("master's own time per step / the FMUs' own time (compiled loop)", report["master_to_fmu_time_ratio"],
         1.0, "x", note=f"master {report['master_time_per_step_s'] * 1e6:.3g} us, FMUs {fmu * 1e6:.3g} us per step; "
                        f"Python loop's ratio {report['python_loop_master_to_fmu_time_ratio']:.3g}")
