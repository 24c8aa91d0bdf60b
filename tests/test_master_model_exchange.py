"""Model exchange FMUs as components, against fmpy's own model exchange
simulation (its CVODE loop, fmpy.simulation.simulateME) and known answers:
the Reference FMUs built ME-only from their pinned sources, and the Lag
fixture (tests/fixture_fmus/lag) as a plant in a loop with a co-simulation
controller."""

import json
import math

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

import orchestration as co
from orchestration.errors import CosimError
from orchestration.execution.master import Master
from support.cosim_helpers import built_fmu, write_config
from support.reference_fmus import reference_fmu

WITH_STATES = ["BouncingBall", "VanDerPol", "Dahlquist", "Stair", "StateSpace", "Roberts"]
FMI3_ONLY = ("StateSpace", "Roberts")  # the Reference FMUs have these in FMI 3 only
RTOL = 1e-6


def states(path):
    """The names of an FMU's continuous states (FMI 2 and 3)."""
    return [d.variable.derivative.name for d in read_model_description(str(path)).derivatives]


def experiment(path):
    de = read_model_description(str(path)).defaultExperiment
    stop = float(de.stopTime)
    return stop, stop / 500


def matched_config(tmp_path, path, more=""):
    """One ME component over the FMU's DefaultExperiment (500 steps) at
    fmpy's settings: rtol RTOL, max step a fiftieth of the run."""
    stop, step = experiment(path)
    text = (f"[simulation]\nstop = {stop!r}\nstep = {step!r}\n[components.m]\nfmu = \"{path}\"\n"
            f"rtol = {RTOL!r}\nmax_step = {stop / 50!r}\n{more}\n")
    cfg = tmp_path / "system.toml"
    cfg.write_text(text)
    return cfg


def columns(res, name):
    """A recorded variable's columns: the scalar, or every element of an array."""
    if f"m.{name}" in res.names:
        return [np.asarray(res[f"m.{name}"], float)]
    return [np.asarray(res[n], float) for n in res.names if n.startswith(f"m.{name}[")]


@pytest.mark.parametrize("version, name", [(v, n) for n in WITH_STATES for v in (2, 3)
                                           if v == 3 or n not in FMI3_ONLY])
def test_me_only_reference_fmu_equals_fmpy(tmp_path, version, name):
    """Each state within 1e-3 of its range of fmpy's ME result at every
    communication point, at the same tolerances (rtol, atol = rtol x nominal,
    fmpy's max step of a fiftieth of the run)."""
    path = reference_fmu(version, name)
    stop, step = experiment(path)
    xs = states(path)
    cfg = matched_config(tmp_path, path, "[record]\nvariables = [" + ", ".join(f'"m.{x}"' for x in xs) + "]")
    res = co.run(cfg, out=False)
    ref = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output_interval=step,
                            relative_tolerance=RTOL, output=xs, record_events=False)
    n = min(len(res.time), len(ref))
    assert n >= len(ref) - 1 and n > 100, f"{len(res.time)} rows against fmpy's {len(ref)}"
    np.testing.assert_allclose(res.time[:n], ref["time"][:n], rtol=0, atol=1e-9)
    for x in xs:
        theirs = np.asarray(ref[x], float).reshape(len(ref), -1)
        ours = columns(res, x)
        assert len(ours) == theirs.shape[1], x
        for i, col in enumerate(ours):
            span = max(np.ptp(theirs[:, i]), 1e-12)
            err = np.max(np.abs(col[:n] - theirs[:n, i])) / span
            assert err <= 1e-3, f"{name} FMI {version} {x}[{i}]: {err:.2e} of its range"


def fmpy_event_times(path, stop, step):
    """The times at which fmpy's ME loop handled an event (it records the
    point twice there, before and after the event)."""
    r = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output_interval=step,
                          relative_tolerance=RTOL, output=["h"], record_events=True)
    t = r["time"]
    return t[1:][np.diff(t) == 0]


@pytest.mark.parametrize("version", [2, 3])
def test_bouncing_ball_events_as_fmpy(tmp_path, version):
    path = reference_fmu(version, "BouncingBall")
    stop, step = 3.0, 0.01
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 3.0
        step = 0.01
        [components.m]
        fmu = "{FMU}"
        rtol = {RTOL}
        max_step = {MAX}
        """, FMU=path, RTOL=repr(RTOL), MAX=repr(stop / 50))
    master = Master(co.check(co.load_config(cfg)))
    assert master.run().status == "completed"
    ours = np.array([t for t, kind in master.slaves["m"].events if kind == "state"])
    theirs = fmpy_event_times(path, stop, step)
    assert len(ours) == len(theirs) > 5
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6)


LOOP = """
    [simulation]
    stop = 2.0
    step = 0.01
    algorithm = "{ALGO}"
    [components.plant]
    fmu = "{LAG}"
    rtol = 1e-10
    atol = 1e-12
    parameters = { T = 0.1 }
    [components.ctl]
    fmu = "{GAIN}"
    parameters = { k = -2.0 }
    [[connections]]
    connect = "plant.x -> ctl.u"
    [[connections]]
    connect = "ctl.y -> plant.u"
    """


def lag_loop(x0, a, k, n, feedthrough_same_point):
    """The sampled loop exactly: the lag over a step of zero-order-held u is
    x+ = a x + (1 - a) u, a = exp(-h/T); the gain answers u = k x of the same
    point (Gauss-Seidel) or of the point before (Jacobi)."""
    x, u = [x0], [k * x0]
    for _ in range(n):
        x.append(a * x[-1] + (1 - a) * u[-1])
        u.append(k * x[-1] if feedthrough_same_point else k * x[-2])
    return np.array(x), np.array(u)


@pytest.mark.parametrize("algo", ["gauss-seidel", "jacobi", "sequential"])
def test_me_plant_with_cs_controller_loop(tmp_path, algo):
    cfg = write_config(tmp_path, LOOP.replace("{ALGO}", algo), LAG=reference_fmu(2, "Lag"), GAIN=built_fmu("Gain"))
    res = co.run(cfg, out=False)
    assert res.status == "completed" and len(res.time) == 201
    x, u = lag_loop(1.0, math.exp(-0.01 / 0.1), -2.0, 200, algo != "jacobi")
    np.testing.assert_allclose(res["plant.x"], x, rtol=0, atol=1e-8)
    np.testing.assert_allclose(res["ctl.y"], u, rtol=0, atol=2e-8)


@pytest.mark.parametrize("algo", ["gauss-seidel", "jacobi", "sequential"])
def test_me_state_drives_a_cs_input_as_a_cs_source(tmp_path, algo):
    """The Lag as ME and as CS (the Reference framework's own fixed-step
    solver) side by side: each drives a CS gain, and each gain's output is
    k times its source at the point the algorithm gives a CS source (the
    same point; Jacobi: the point before), so the ME source is consumed
    exactly as the CS one is."""
    text = """
        [simulation]
        stop = 1.0
        step = 0.01
        algorithm = "{ALGO}"
        [components.me]
        fmu = "{ME}"
        interface = "me"
        [components.cs]
        fmu = "{ME}"
        interface = "cs"
        [components.g_me]
        fmu = "{GAIN}"
        parameters = { k = 3.0 }
        [components.g_cs]
        fmu = "{GAIN}"
        parameters = { k = 3.0 }
        [components.src]
        fmu = "{SRC}"
        parameters = { x0 = 1.0, T = 0.3 }
        [[connections]]
        connect = "me.x -> g_me.u"
        [[connections]]
        connect = "cs.x -> g_cs.u"
        [[connections]]
        connect = "src.y -> me.u"
        [[connections]]
        connect = "src.y -> cs.u"
        """.replace("{ALGO}", algo)
    cfg = write_config(tmp_path, text, ME=reference_fmu(2, "Lag", "both"), GAIN=built_fmu("Gain"),
                       SRC=built_fmu("Filter"))
    res = co.run(cfg, out=False)
    assert res.status == "completed"
    for plant, gain in (("me", "g_me"), ("cs", "g_cs")):
        x, y = np.asarray(res[f"{plant}.x"]), np.asarray(res[f"{gain}.y"])
        expected = 3.0 * (x if algo != "jacobi" else np.concatenate([x[:1], x[:-1]]))
        np.testing.assert_array_equal(y, expected)
    # and the two plants agree as far as the CS copy's fixed-step solver allows
    np.testing.assert_allclose(res["me.x"], res["cs.x"], rtol=0, atol=5e-3)


def test_roberts_with_a_non_stiff_method_names_the_fmu_time_and_solver(tmp_path):
    path = reference_fmu(3, "Roberts")
    cfg = write_config(tmp_path, """
        [simulation]
        start = 0.0
        stop = 1e6
        step = 1e4
        [components.m]
        fmu = "{FMU}"
        solver = "cvode-adams"
        """, FMU=path)
    out = tmp_path / "out"
    with pytest.raises(CosimError) as e:
        co.run(cfg, out=out)
    text = e.value.text()
    assert "component 'm' (Roberts.fmu, model exchange)" in text and "at t = " in text
    assert "cvode-adams failed" in text and 'use solver = "cvode-bdf"' in text
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[2].startswith("0,")  # header, units and the start point: kept
    cfg.write_text(cfg.read_text().replace('"cvode-adams"', '"cvode-bdf"'))
    assert co.run(cfg, out=False).status == "completed"  # and the solver it names passes


def test_solver_key_on_a_co_simulation_component_is_refused(tmp_path):
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 1.0
        [components.m]
        fmu = "{FMU}"
        rtol = 1e-8
        """, FMU=reference_fmu(2, "Dahlquist", "both"))
    with pytest.raises(CosimError, match="'rtol' is a setting of model exchange components.*interface = \"me\""):
        co.check(co.load_config(cfg))


def test_unknown_solver_is_refused_naming_the_known_ones(tmp_path):
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 1.0
        [components.m]
        fmu = "{FMU}"
        solver = "euler"
        """, FMU=reference_fmu(2, "Dahlquist"))
    with pytest.raises(CosimError, match="unknown solver 'euler'.*cvode-bdf, cvode-adams"):
        co.load_config(cfg)


def test_instance_reuse_gives_the_same_run(tmp_path):
    from orchestration.execution.instances import InstancePool

    path = reference_fmu(2, "BouncingBall")
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 2.0
        step = 0.01
        [components.m]
        fmu = "{FMU}"
        """, FMU=path)
    pool = InstancePool(reusable=lambda info: True)
    first = co.run(cfg, out=False, instances=pool)
    second = co.run(cfg, out=False, instances=pool)
    assert pool.stats["reused"] == 1
    np.testing.assert_array_equal(first["m.h"], second["m.h"])


def test_event_storm_ends_the_run_naming_the_time_and_the_limit(tmp_path):
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.01
        [components.plant]
        fmu = "{LAG}"
        parameters = { storm_at = 0.505 }
        max_event_iterations = 50
        """, LAG=reference_fmu(2, "Lag"))
    out = tmp_path / "out"
    with pytest.raises(CosimError) as e:
        co.run(cfg, out=out)
    text = e.value.text()
    assert "component 'plant' (Lag.fmu, model exchange)" in text and "at t = 0.505 s" in text
    assert "event storm" in text and "in 50 event iterations" in text
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[-1].startswith("0.5,")  # every point before the storm is kept


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_jacobian_from_directional_derivatives(tmp_path, version):
    """jacobian = "fmu": CVODE's Newton iteration on the FMU's directional
    derivatives; the result is still fmpy's (its difference-quotient
    Jacobian), and the FMU is asked for them."""
    path = reference_fmu(version, "VanDerPol")
    stop, step = experiment(path)
    cfg = matched_config(tmp_path, path, 'jacobian = "fmu"')
    calls = []
    res = co.run(cfg, out=False, fmi_hook=lambda inst, name, args, status, sec: calls.append(name))
    assert calls.count(f"fmi{version}GetDirectionalDerivative") >= 2
    ref = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output_interval=step,
                            relative_tolerance=RTOL, output=["x0", "x1"], record_events=False)
    for x in ("x0", "x1"):
        assert np.max(np.abs(res[f"m.{x}"] - ref[x])) <= 1e-3 * np.ptp(ref[x])


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_jacobian_needs_the_capability(tmp_path, version):
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 1.0
        [components.m]
        fmu = "{FMU}"
        jacobian = "fmu"
        """, FMU=reference_fmu(version, "Dahlquist"))
    with pytest.raises(CosimError, match=r"system.toml:3: jacobian = \"fmu\" needs the FMU's directional derivatives, "
                                         r"and Dahlquist.fmu does not provide them.*use jacobian = \"difference\""):
        co.check(co.load_config(cfg))


@pytest.mark.slow  # a Dask cluster's start: 45 s here
def test_me_component_in_a_sweep_equals_its_serial_runs(tmp_path):
    cfg = write_config(tmp_path, LOOP.replace("{ALGO}", "gauss-seidel") + """
        [metrics.rmse]
        e = ["ctl.y", "plant.x"]
        """, LAG=reference_fmu(2, "Lag"), GAIN=built_fmu("Gain"))
    spec = tmp_path / "sweep.toml"
    spec.write_text('[grid]\n"plant.T" = [0.1, 0.3]\n"ctl.k" = [-1.0, -4.0]\n')
    res = co.sweep(cfg, spec, out=tmp_path / "sweep", workers=1, progress=False, plots=False, chunk=4)
    assert res.counts == {"completed": 4}
    for row in res.rows:
        serial = co.run(cfg, out=tmp_path / f"serial{row['run']}",
                        overrides={"plant.T": row["plant.T"], "ctl.k": row["ctl.k"]})
        assert serial.status == "completed"
        metrics = json.loads((tmp_path / f"serial{row['run']}" / "metrics.json").read_text())
        assert row["rmse.e"] == metrics["rmse"]["e"]["value"]


@pytest.mark.parametrize("version", [2, 3])
def test_saved_state_restored_repeats_the_run_bit_for_bit(tmp_path, version):
    """BouncingBall driven step by step: its state saved at 1 s (between
    bounces), the run to 2 s, the state restored and the same steps again."""
    import tempfile

    from orchestration.execution.algorithms import algorithm
    from orchestration.execution.execution import Execution

    cfg = write_config(tmp_path, """
        [simulation]
        stop = 2.0
        step = 0.01
        [components.m]
        fmu = "{FMU}"
        """, FMU=reference_fmu(version, "BouncingBall"))
    plan = co.check(co.load_config(cfg))
    ex, algo = Execution(plan), algorithm("gauss-seidel")
    with tempfile.TemporaryDirectory() as tmp:
        ex.instantiate(lambda: tmp)
        try:
            ex.prepare(algo.plan(plan))
            algo.initialize(ex)
            slave, h = ex.slaves["m"], ex.out_index[("m", "h")]

            def steps(k0, k1):
                values = []
                for k in range(k0, k1):
                    algo.step(k * 0.01, (k + 1) * 0.01)
                    values.append(ex.out_pool[h])
                return values

            steps(0, 100)
            saved = slave.save_state(1.0)
            first = steps(100, 200)
            slave.restore_state(saved)
            again = steps(100, 200)
            slave.free_state(saved)
        finally:
            ex.close()
    assert sum(1 for t, kind in slave.events if t > 1.0) >= 2  # bounces in the repeated second
    assert first == again


def test_me_component_through_ssp_is_marked_model_exchange_and_runs_the_same(tmp_path):
    """SSP export writes implementation="ModelExchange" (the solver settings
    are the master's, not SSP's: the imported component takes the defaults),
    and the imported system runs as the config does."""
    import zipfile

    from orchestration.ssp.export import export_ssp

    text = "\n".join(line for line in LOOP.replace("{ALGO}", "gauss-seidel").splitlines()
                     if not line.strip().startswith(("rtol", "atol")))
    cfg = write_config(tmp_path, text, LAG=reference_fmu(2, "Lag", "both"), GAIN=built_fmu("Gain"))
    cfg.write_text(cfg.read_text().replace('[components.plant]\n', '[components.plant]\ninterface = "me"\n'))
    out = tmp_path / "loop.ssp"
    export_ssp(co.load_config(cfg), out)
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert ssd.count('implementation="ModelExchange"') == 1
    from orchestration.ssp import load_system

    direct, imported = co.run(cfg, out=False), co.run(load_system(out), out=False)
    np.testing.assert_array_equal(direct["plant.x"], imported["plant.x"])
