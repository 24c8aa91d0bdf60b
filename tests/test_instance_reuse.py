"""FMU instances reused across runs (execution/instances.py): after a run,
fmiXReset puts every shipped FMU back into its state right after
instantiation, and a run on a reset instance equals the run on a fresh one bit
for bit, whatever the runs before it changed (parameters, scheduling, plant
model, gain and parameter files, stiffness), FMI 2 and 3, Gauss-Seidel and
Jacobi. A run that fails frees its instances; HIL proxies are never reused."""

import numpy as np
import pytest

from orchestration.config.schema import load_config
from orchestration.errors import CosimError, StepError
from orchestration.execution.instances import InstancePool, reusable
from orchestration.run import run_config
from orchestration.system.fmu_info import load_fmu_info
from support.cosim_helpers import FMUS, ROOT, built_fmu, filter_gain_config, write_config
from support.fmu_harness import OK, all_fmus

CONFIGS = ROOT / "orchestration" / "configs"
H = 0.012


# -- every FMU file, through fmpy: reset = the state after instantiation ------

def _state_bytes(f):
    s, state = f.get_state()
    assert s == OK, f.messages()
    s, data = f.serialize(state)
    assert s == OK, f.messages()
    f.call("freeFMUstate" if f.version == 2 else "freeFMUState", state)
    return bytes(data)


def _dirty(f):
    """Every Real parameter and input moved off its start value (inside its
    range), initialized and stepped: a run that leaves a state behind."""
    for v in f.md.modelVariables:
        if v.causality in ("parameter", "input") and v.type in ("Real", "Float64") and v.variability != "constant":
            start = float(v.start)
            new = start * 1.01 + (0.01 if v.causality == "input" else 0.0)
            if (v.max is not None and new > float(v.max)) or (v.min is not None and new < float(v.min)):
                continue
            f.set(v.name, new)
    if f.enter_init() == OK and f.exit_init() == OK:  # a moved parameter may be refused: reset from error then
        for k in range(40):
            if f.do_step(k * H, H) != OK:
                break
        f.terminate()


def _observed(f):
    return [v.name for v in f.md.modelVariables
            if v.causality in ("output", "local", "calculatedParameter", "parameter")
            and v.type in ("Real", "Float64", "Integer", "Int32", "Enumeration", "Boolean")]


def _drive(f, names, n=30):
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
    rows = [[f.get(v)[1] for v in names]]
    for k in range(n):
        assert f.do_step(k * H, H) <= 1, f.messages()
        rows.append([f.get(v)[1] for v in names])
    return np.array(rows, dtype=float)


FILES = all_fmus(test_models=True)


@pytest.mark.parametrize("path", [p for _, p in FILES], ids=[i for i, _ in FILES])
def test_reset_after_a_run_restores_the_state_after_instantiation(open_fmu, path):
    fresh = open_fmu(path, instance_name="inst")
    after_instantiation = _state_bytes(fresh)
    used = open_fmu(path, instance_name="inst")
    _dirty(used)
    assert used.reset() == OK, used.messages()
    assert _state_bytes(used) == after_instantiation  # every variable and the model's whole internal state
    names = _observed(fresh)
    a, b = _drive(used, names), _drive(fresh, names)
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("logging", [False, True])
def test_reset_returns_the_logging_to_what_instantiation_asked(open_fmu, fmi, logging):
    """fmiXSetDebugLogging changes the logging until the instance is reset: a
    reset instance logs as a new one would (FMI: the state as if newly
    instantiated), its events ("initialized at t = ...") only with loggingOn."""
    f = open_fmu(FMUS / ("" if fmi == 2 else "fmi3") / "Signals.fmu", logging=logging)
    assert f.call("setDebugLogging", not logging, [])[0] == OK
    assert f.reset() == OK
    del f.log[:]
    assert f.enter_init() == OK and f.exit_init() == OK
    assert any("initialized at t" in m for m in f.messages()) == logging


# -- closed loops through the master: pooled runs = fresh runs -----------------

def _config(name, fmi, algorithm, stop, sets):
    cfg = load_config(CONFIGS / name)
    if fmi == 3:
        for comp in cfg.components.values():
            comp.fmu = FMUS / "fmi3" / comp.fmu.name
    cfg.set("simulation.stop", stop)
    cfg.set("simulation.algorithm", algorithm)
    for target, value in sets:
        cfg.set(target, value)
    return cfg


def _same(a, b):
    assert a.names == b.names
    assert a.data.tobytes() == b.data.tobytes()  # bit for bit, every recorded column at every point
    assert a.status == b.status and a.t_end == b.t_end
    for group in ("rmse", "max_abs"):
        assert a.metrics.get(group) == b.metrics.get(group)


def _check_sequence(name, fmi, algorithm, stop, runs):
    pool = InstancePool()
    try:
        first = None
        for sets in runs:
            fresh = run_config(_config(name, fmi, algorithm, stop, sets), out=False)
            pooled = run_config(_config(name, fmi, algorithm, stop, sets), out=False, instances=pool)
            _same(pooled, fresh)
            first = first or pooled
        n = len(_config(name, fmi, algorithm, stop, []).components)
        assert pool.stats == {"instantiated": n, "reused": n * (len(runs) - 1), "freed": 0, "reset_failed": 0}
        return first
    finally:
        pool.close()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A gain table with other gains, a stiffness map and a Hammerstein parameter set."""
    tmp = tmp_path_factory.mktemp("files")
    import zipfile

    with zipfile.ZipFile(FMUS / "PIDScheduler.fmu") as z:
        shipped = z.read("resources/gaham_gains.txt").decode()
    rows = []
    for line in shipped.splitlines():
        body, hash_, comment = line.partition("#")
        parts = body.split()
        if len(parts) == 6:  # dV A_r P I D N: P and I scaled
            parts[2], parts[3] = repr(float(parts[2]) * 0.8), repr(float(parts[3]) * 0.7)
            line = " ".join(parts)
        rows.append(line)
    (tmp / "gains.txt").write_text("\n".join(rows) + "\n")
    (tmp / "map.txt").write_text("CW 0 0 0.9 0.1\nCCW 0 0 1.1 -0.1\n")
    (tmp / "ham.txt").write_text("".join(f"{dv} -2.4 2.0 -0.6 {0.012 - 0.001 * dv} 0.0001 -0.001\n"
                                         for dv in range(1, 6)))
    return tmp


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_paper_loop_on_reused_instances_equals_fresh_runs(fmi, algorithm, files):
    deg = lambda x: {"value": x, "unit": "deg"}  # noqa: E731
    runs = [
        [],
        [("pid.scheduling", "switching"), ("signals.position_amplitude", deg(10.0))],
        [("pid.gain_table", str(files / "gains.txt"))],  # a gain file: read again at initialization
        [("pid.stiffness_map", str(files / "map.txt")), ("plant.model", "linear")],
        [("plant.hammerstein_file", str(files / "ham.txt")), ("plant.coefficients", "integrator_corrected")],
        [("signals.stiffness_offset", 15.0), ("signals.stiffness_amplitude", 5.0), ("pid.anti_windup", "none")],
        [("simulation.algorithm", "jacobi" if algorithm == "gauss-seidel" else "gauss-seidel"),
         ("simulation.stop", 3.0)],  # the other step order, a shorter run
        [],  # back to the first run's values: the same again
    ]
    _check_sequence("paper_5_1_gaham.toml", fmi, algorithm, 6.0, runs)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_thesis_loop_on_reused_instances_equals_fresh_runs(fmi, algorithm):
    runs = [
        [],
        [("plant.K_c0", 40.0), ("plant.K_c2", 1800.0)],  # another true stiffness
        [("controller.gamma", 8000.0), ("controller.K_hat0", 45.0)],
        [("signals.traj_amplitude", 0.8), ("plant.theta0", 0.05)],
        [("controller.estimator", "polynomial"), ("controller.sampling", "one_step_ahead"),
         ("controller.delay_steps", 2)],  # a delay line in the state
        [("plant.mode", "antagonistic"), ("controller.law", "least_squares")],
        [],
    ]
    _check_sequence("thesis_scalar_12ms.toml", fmi, algorithm, 2.004, runs)


def test_a_failed_run_frees_its_instances_and_the_next_run_starts_fresh(tmp_path):
    def chain(fail_at=None):
        return load_config(filter_gain_config(tmp_path, fail_at, record=["f.y", "g.y"]))

    pool = InstancePool()
    try:
        run_config(chain(), out=False, instances=pool)
        assert pool.stats["instantiated"] == 2 and len(pool.idle()) == 2
        with pytest.raises(StepError, match="fail_at"):  # Discard in the middle of the run
            run_config(chain(0.35), out=False, instances=pool)
        assert pool.stats == {"instantiated": 2, "reused": 2, "freed": 2, "reset_failed": 0}  # the failed run's
        assert pool.idle() == {}
        again = run_config(chain(), out=False, instances=pool)
        assert pool.stats["instantiated"] == 4 and pool.stats["reused"] == 2  # new instances
        _same(again, run_config(chain(), out=False))
        run_config(chain(), out=False, instances=pool)
        assert pool.stats["reused"] == 4
    finally:
        pool.close()


def test_notebook_runs_share_a_pool_through_co_run():
    import orchestration as co

    paper = CONFIGS / "paper_5_1_gaham.toml"
    with co.InstancePool() as pool:
        runs = [co.run(paper, out=False, stop=1.2, overrides={"plant.theta0": x}, instances=pool) for x in (0.1, 0.2, 0.1)]
        assert pool.stats["instantiated"] == 3 and pool.stats["reused"] == 6
    assert pool.idle() == {}  # closed: every instance freed
    _same(runs[2], runs[0])
    _same(runs[1], co.run(paper, out=False, stop=1.2, overrides={"plant.theta0": 0.2}))


def test_a_value_refused_at_initialization_frees_the_instances():
    pool = InstancePool()
    try:
        run_config(_config("paper_5_1_gaham.toml", 2, "gauss-seidel", 1.2, []), out=False, instances=pool)
        beyond = [("plant.theta0", {"value": 200.0, "unit": "deg"})]  # beyond the end stops: the plant refuses it
        with pytest.raises(CosimError, match="theta0"):
            run_config(_config("paper_5_1_gaham.toml", 2, "gauss-seidel", 1.2, beyond), out=False, instances=pool)
        assert pool.stats == {"instantiated": 3, "reused": 3, "freed": 3, "reset_failed": 0}
        assert pool.idle() == {}
    finally:
        pool.close()


def test_only_this_projects_fmus_are_reused_and_never_a_hil_proxy():
    for name in ("Signals", "PIDScheduler", "AVSAPlant", "FlexibleJoint", "AdaptiveController"):
        for folder in (FMUS, FMUS / "fmi3"):
            assert reusable(load_fmu_info(folder / f"{name}.fmu"))
    proxies = sorted((FMUS / "hil").rglob("*Proxy.fmu"))
    assert proxies, "no HIL proxy FMU in fmus/hil/: make fmus builds them"
    for path in proxies:
        assert not reusable(load_fmu_info(path)), path


def test_a_changed_fmu_file_is_not_served_from_old_instances(tmp_path):
    import shutil

    fmu = tmp_path / "Gain.fmu"
    shutil.copy(built_fmu("Gain"), fmu)
    path = write_config(tmp_path, f"""
        [simulation]
        step = 0.1
        stop = 0.5
        [components.g]
        fmu = "{fmu}"
        [record]
        variables = ["g.y"]
        """)
    pool = InstancePool()
    try:
        run_config(load_config(path), out=False, instances=pool)
        shutil.copy(built_fmu("Gain", 3), fmu)  # another FMU in the same file: FMI 3 now
        res = run_config(load_config(path), out=False, instances=pool)
        assert res.status == "completed"
        assert pool.stats["instantiated"] == 2 and pool.stats["reused"] == 0 and pool.stats["freed"] == 1
    finally:
        pool.close()
