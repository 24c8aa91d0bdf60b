"""Model exchange benchmark (`make bench`; not collected by `make test`): the
master's cost per communication step for ME-only Reference FMUs and our
FlexibleJoint through its model exchange interface, beside
fmpy's own ME loop (fmpy.simulate_fmu, CVODE) on the same FMU, at the same
step, tolerance and maximum solver step. Both runs include loading and
instantiating the FMU; with 20,000 steps that is under 1 % of either.
Goal: at most 1.2x fmpy's time. Results: printed and in
results/bench/model_exchange.json."""
import json
import time

import fmpy

import orchestration as co
from support.cosim_helpers import ROOT, project_fmu, write_config
from support.reference_fmus import reference_fmu

STOP, STEP, RTOL = 200.0, 0.01, 1e-6
REPEATS = 3


def best(fn):
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def test_me_step_cost_against_fmpy(tmp_path, goal):
    out = {}
    for name in ("VanDerPol", "BouncingBall", "FlexibleJoint"):
        path = project_fmu(name) if name == "FlexibleJoint" else reference_fmu(2, name)
        cfg = write_config(tmp_path, """
            [simulation]
            stop = {STOP}
            step = {STEP}
            [components.m]
            fmu = "{FMU}"
            interface = "me"
            rtol = {RTOL}
            max_step = {MAX}
            """, name=f"{name}.toml", FMU=path, STOP=repr(STOP), STEP=repr(STEP), RTOL=repr(RTOL),
                           MAX=repr(STOP / 50))
        ours = best(lambda: co.run(cfg, out=False))
        theirs = best(lambda: fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=STOP,
                                                output_interval=STEP, relative_tolerance=RTOL,
                                                record_events=False))
        n = round(STOP / STEP)
        out[name] = {"steps": n, "ours_us_per_step": 1e6 * ours / n, "fmpy_us_per_step": 1e6 * theirs / n,
                     "ratio": ours / theirs}
        goal(f"model exchange {name} (FMI 2): cost per step against fmpy's ME loop", ours / theirs, 1.2,
             unit="x", note=f"{1e6 * ours / n:.1f} us against {1e6 * theirs / n:.1f} us per step")
    print(json.dumps(out, indent=1))
    folder = ROOT / "results" / "bench"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "model_exchange.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
