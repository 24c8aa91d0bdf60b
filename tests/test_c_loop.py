"""The compiled step loop (c_src/steploop/, execution/c_loop.py) against the
Python loop of master.py: every case runs twice in this process, once with
COSIM_LOOP=python, and both outcomes must be identical: the recorded values
bit for bit, the CSV file byte for byte, the status, message, steps and end
time, and the error an FMU's failure raises. The cases cover every algorithm,
delayed connections, gains and offsets, every connection type (Real,
Integer, Boolean, Enumeration, String and Binary, integer types of FMI 3 and
a range-checked conversion), FMI 2 and 3, decimal time points, record
intervals across record blocks, instance reuse, and the errors and
terminations of the test FMUs. Then the refusals: a hook, a damaged or
mismatched library (the run goes on in Python, and says why)."""

import json
import shutil
import subprocess
import textwrap

import pytest

import orchestration as co
from orchestration.execution import c_loop
from orchestration.execution.instances import InstancePool
from support.cosim_helpers import (FMUS, ROOT, built_fmu, cosim, filter_gain_config, text_links_config, typed_fmu,
                                   write_config)

LIB = c_loop.LIBRARY


@pytest.fixture(scope="module", autouse=True)
def built():
    if c_loop.library()[0] is None:
        pytest.fail(f"the compiled loop is not usable: {c_loop.library()[1]}")


@pytest.fixture(scope="module")
def fmus():
    return {"TYPES": typed_fmu("TypesProbe3"), "TERM": typed_fmu("TermProbe2")}


def _outcome(cfg, out, loop, monkeypatch, **kw):
    if loop == "python":
        monkeypatch.setenv("COSIM_LOOP", "python")
    else:
        monkeypatch.delenv("COSIM_LOOP", raising=False)
    try:
        res = co.run(cfg, out=out, **kw)
        error = None
    except co.StepError as e:
        res, error = None, e
    metrics = json.loads((out / "metrics.json").read_text())
    seen = {"metrics": {k: v for k, v in metrics.items() if k not in ("run_time_s", "steps_per_second", "step_loop")},
            "csv": (out / "results.csv").read_bytes(), "error": None if error is None else error.text()}
    if res is not None:
        seen.update(data=res.data.tobytes(), names=res.names, texts=res.texts,
                    exact={k: v.tobytes() for k, v in res.exact.items()})
    return seen, metrics["step_loop"]


def same_in_both(tmp_path, monkeypatch, cfg, **kw):
    """Runs cfg in both loops; the compiled one must be used and give what Python gives."""
    if isinstance(cfg, co.Config):
        cfg.outputs.plots = cfg.outputs.mat = False
    else:  # no plots, no MAT file: the CSV and the Result hold every value
        cfg.write_text(cfg.read_text() + "\n[outputs]\nplots = false\nmat = false\n")
    python, how = _outcome(cfg, tmp_path / "python", "python", monkeypatch, **kw)
    assert how.startswith("python")
    compiled, how = _outcome(cfg, tmp_path / "compiled", "compiled", monkeypatch, **kw)
    assert how == "compiled"
    for key in python:
        assert compiled[key] == python[key], key
    return python


def _numeric(tmp_path, fmi, algorithm, delay, time_points="product", interval=None, stop=1.0):
    """Filter -> Gain (gain, offset) -> Filter (delayed where allowed) and
    Gain -> Gain2 carrying Integer, Boolean and Enumeration values."""
    wait = ", delay = 1" if delay else ""
    rec = f"interval = {interval}" if interval else ""
    return write_config(tmp_path, f"""
        connections = [
          {{ connect = "f.y -> g.u", gain = 1.5, offset = 0.25 }},
          {{ connect = "g.y -> f2.u"{wait} }},
          {{ connect = "f2.y -> f.u", gain = -0.5 }},
          "g.n_out -> g2.n_in", "g2.n_out -> g3.n_in", "g.b_out -> g2.b_in", "g.e_out -> g2.e_in",
          "g2.e_out -> g3.e_in", "f.y -> g2.u",
        ]
        [simulation]
        step = 0.1
        stop = {stop}
        algorithm = "{algorithm}"
        time_points = "{time_points}"
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ T = 0.2, x0 = 1.5 }}
        [components.g]
        fmu = "{{GAIN}}"
        parameters = {{ k = 2.0 }}
        [components.f2]
        fmu = "{{FILTER}}"
        parameters = {{ T = 0.7 }}
        [components.g2]
        fmu = "{{GAIN}}"
        [components.g3]
        fmu = "{{GAIN}}"
        [record]
        {rec}
        """, FILTER=built_fmu("Filter", fmi), GAIN=built_fmu("Gain", fmi))


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("algorithm, delay", [("gauss-seidel", 0), ("gauss-seidel", 1), ("jacobi", 0),
                                              ("jacobi", 1), ("sequential", 0)])
def test_real_integer_boolean_enumeration_every_algorithm(tmp_path, monkeypatch, fmi, algorithm, delay):
    seen = same_in_both(tmp_path, monkeypatch, _numeric(tmp_path, fmi, algorithm, delay))
    header = seen["csv"].decode().splitlines()[0]
    assert "g3.n_out" in header and "g3.b_out" in header and "g3.e_out" in header


def test_decimal_time_points_and_record_interval_across_blocks(tmp_path, monkeypatch):
    """5000 steps recorded every 3rd: rows cross the recorder's 2048-row blocks."""
    same_in_both(tmp_path, monkeypatch, _numeric(tmp_path, 3, "gauss-seidel", 1, "decimal", 0.3, stop=500.0))


def test_every_fmi3_integer_type_float32_and_a_range_checked_conversion(tmp_path, monkeypatch, fmus):
    """Each type at an end of its range (Int64 near one: it also feeds an FMI 2
    Integer through a range-checked conversion, which runs in Python)."""
    starts = {"Int8": -128, "UInt8": 255, "Int16": -32768, "UInt16": 65535, "Int32": -2**31, "UInt32": 2**32 - 1,
              "Int64": -7, "UInt64": 2**64 - 1, "Float32": 0.1}
    conns = ", ".join(f'"a.{t}_out -> b.{t}_in"' for t in starts)
    cfg = write_config(tmp_path, f"""
        connections = [{conns}, {{ connect = "b.Int64_out -> t.n_in", convert = true }}]
        [simulation]
        stop = 0.5
        step = 0.1
        [components.a]
        fmu = "{{TYPES}}"
        start = {{ {", ".join(f"{t}_in = {v}" for t, v in starts.items())} }}
        [components.b]
        fmu = "{{TYPES}}"
        [components.t]
        fmu = "{{TERM}}"
        """, **fmus)
    seen = same_in_both(tmp_path, monkeypatch, cfg)
    assert seen["csv"].decode().splitlines()[-1].count("18446744073709551615") == 2


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_conversion_out_of_range_mid_run_same_error_and_rows(tmp_path, monkeypatch, fmus, fmi):
    """Gain's step count (Integer / Int32) into an Int8 input: the 128th point is out of range."""
    cfg = write_config(tmp_path, """
        connections = [{ connect = "g.steps -> b.Int8_in", convert = true }]
        [simulation]
        stop = 15.0
        step = 0.1
        [components.g]
        fmu = "{GAIN}"
        [components.b]
        fmu = "{TYPES}"
        """, GAIN=built_fmu("Gain", fmi), **fmus)
    seen = same_in_both(tmp_path, monkeypatch, cfg)
    assert "value 128 is outside the input's range [-128, 127]" in seen["error"], seen["error"]
    assert seen["metrics"]["steps"] == 127


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "sequential"])
def test_strings_and_binaries_through_their_own_calls(tmp_path, monkeypatch, fmus, algorithm):
    cfg = text_links_config(tmp_path, fmus, algorithm)
    seen = same_in_both(tmp_path, monkeypatch, cfg)
    assert seen["texts"]["b.blob_out"][3] == bytes([3, 0xAB, 0])


@pytest.mark.parametrize("fmi", [2, 3])
def test_an_fmu_discard_mid_run_same_error_and_rows(tmp_path, monkeypatch, fmi):
    cfg = filter_gain_config(tmp_path, fail_at=0.35, fmi=fmi)
    seen = same_in_both(tmp_path, monkeypatch, cfg)
    assert "returned Discard at t = 0.3 s" in seen["error"] and seen["metrics"]["steps"] == 3


@pytest.mark.parametrize("which, param, at", [
    ("TYPES", "stop_at", 0.35), ("TYPES", "discard_at", 0.35), ("TYPES", "discard_at", 0.4),
    ("TERM", "stop_at", 0.35), ("TERM", "stop_at = 0.35\nfinish_step", 1)])
@pytest.mark.parametrize("interval", [0.1, 0.3])
def test_terminations_mid_run_same_status_message_and_rows(tmp_path, monkeypatch, fmus, which, param, at, interval):
    cfg = write_config(tmp_path, textwrap.dedent(f"""
        connections = ["a.{'Int32_out' if which == 'TYPES' else 'n_out'} -> g.n_in"]
        [simulation]
        stop = 1.0
        step = 0.1
        [components.a]
        fmu = "{{{which}}}"
        [components.a.parameters]
        {param} = {at}
        [components.g]
        fmu = "{{GAIN}}"
        [record]
        variables = ["a.counter", "g.n_out"]
        interval = {interval}
        """), GAIN=built_fmu("Gain", 3 if which == "TYPES" else 2), **fmus)
    seen = same_in_both(tmp_path, monkeypatch, cfg)
    assert seen["metrics"]["status"] == "terminated"


@pytest.mark.parametrize("fmi", [2, 3])
def test_paper_latency_loop_and_reused_instances(tmp_path, monkeypatch, fmi):
    """Scenario 5.1 with one sample of latency (gains, delays, the real FMUs),
    twice on one pool of instances: the second run on reset instances."""
    cfg = co.load_config(ROOT / "orchestration" / "configs" / "paper_5_1_gaham_latency.toml")
    if fmi == 3:
        for comp in cfg.components.values():
            comp.fmu = FMUS / "fmi3" / comp.fmu.name
    cfg.set("simulation.stop", 3.0)
    pool = InstancePool()
    try:
        for n in range(2):
            same_in_both(tmp_path / str(n), monkeypatch, cfg, instances=pool)
        assert pool.stats["reused"] > 0
    finally:
        pool.close()


def test_an_fmi_hook_or_trace_takes_the_python_loop_and_sees_every_call(tmp_path, monkeypatch):
    monkeypatch.delenv("COSIM_LOOP", raising=False)
    calls = []
    res = co.run(_numeric(tmp_path, 2, "jacobi", 1), out=False, fmi_hook=lambda *a: calls.append(a[1]))
    assert res.metrics["step_loop"].startswith("python: an FMI call hook is set")
    assert calls.count("fmi2DoStep") == 5 * 10
    trace = tmp_path / "trace.txt"
    res = co.run(_numeric(tmp_path, 2, "jacobi", 1), out=False, trace_fmi=trace)
    assert res.metrics["step_loop"].startswith("python: an FMI call hook is set")
    assert trace.read_text().count("fmi2DoStep") == 5 * 10


def _copy_library(tmp_path, edit=None, abi=None):
    """A copy of the library (rebuilt with another SL_ABI when given), its
    checksum written, then edit(bytes) -> bytes applied to the copy only."""
    lib = tmp_path / "libsteploop.so"
    if abi is None:
        shutil.copy(LIB, lib)
    else:
        subprocess.run(["cc", "-std=c11", "-O2", "-fPIC", "-shared", f"-DSL_ABI={abi}", "-o", str(lib),
                        str(ROOT / "c_src" / "steploop" / "steploop.c")], check=True)
    import hashlib

    (tmp_path / "libsteploop.so.sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "  x\n")
    if edit is not None:
        lib.write_bytes(edit(lib.read_bytes()))
    return lib


@pytest.mark.parametrize("case, says", [
    ("damaged", "does not match its checksum"),
    ("truncated", "does not match its checksum"),
    ("no checksum", "is missing: the library cannot be checked"),
    ("other abi", "was built for another version of the loop (ABI 99"),
    ("not a library", "cannot be loaded by this Python"),
    ("absent", "is not built")])
def test_a_bad_library_is_refused_and_the_run_goes_on_in_python(tmp_path, monkeypatch, case, says):
    lib = tmp_path / "libsteploop.so"
    if case == "damaged":
        _copy_library(tmp_path, lambda b: b[:4000] + bytes([b[4000] ^ 0xFF]) + b[4001:])
    elif case == "truncated":
        _copy_library(tmp_path, lambda b: b[:len(b) // 2])
    elif case == "no checksum":
        shutil.copy(LIB, lib)
    elif case == "other abi":
        _copy_library(tmp_path, abi=99)
    elif case == "not a library":
        lib.write_bytes(b"\x7fELF not really")
        import hashlib

        (tmp_path / "libsteploop.so.sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    monkeypatch.setenv("COSIM_STEP_LOOP_LIB", str(lib))
    monkeypatch.delenv("COSIM_LOOP", raising=False)
    res = co.run(_numeric(tmp_path, 2, "gauss-seidel", 0), out=False)
    assert res.status == "completed" and res.steps == 10
    assert res.metrics["step_loop"].startswith("python: ") and says in res.metrics["step_loop"], \
        res.metrics["step_loop"]
    assert c_loop.describe() == res.metrics["step_loop"]  # what cosim --version prints


def test_version_names_the_loop_in_use():
    r = cosim("--version")
    assert f"step loop compiled ({LIB})" in r.stdout


def test_csv_rows_in_c_are_the_text_python_writes():
    """sl_csv against Python's "%.17g" on random bit patterns (every exponent,
    subnormals, NaNs of both signs) and the edge values."""
    import numpy as np

    rng = np.random.default_rng(26)
    bits = rng.integers(0, 2**64, size=20_000, dtype=np.uint64).view(np.float64)
    edges = [0.0, -0.0, 1.0, -1.0, 0.1, 1e16, 1e17, 9999999999999999.0, 12345678901234567890.0, 1e-4, 1e-5,
             5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, float("inf"), float("-inf"),
             float("nan"), -float("nan"), 0.012, 240.0, 3334 * 0.012]
    rows = np.concatenate([bits, edges, np.round(rng.normal(size=2)) * 0]).reshape(-1, 1)
    rows = np.concatenate([rows, rows[::-1]], axis=1)  # two columns: the separators
    expected = "".join("%.17g,%.17g\n" % (a, b) for a, b in rows.tolist()).encode()
    assert c_loop.csv_text(rows) == expected


def test_a_component_or_algorithm_the_c_loop_does_not_know_takes_the_python_loop(tmp_path, monkeypatch):
    """A Slave of another class (as a Model Exchange component's would be) or an
    algorithm with its own step(): the Python loop, with the reason."""
    from orchestration.execution import algorithms, me_slave
    from orchestration.execution.slave import Slave

    class OtherSlave(Slave):
        pass

    class OtherJacobi(algorithms.Jacobi):
        def step(self, t, t_next):
            super().step(t, t_next)

    monkeypatch.delenv("COSIM_LOOP", raising=False)
    cfg = _numeric(tmp_path, 2, "jacobi", 0)
    monkeypatch.setattr(me_slave, "Slave", OtherSlave)  # new_slave's CS class
    res = co.run(cfg, out=False)
    assert res.metrics["step_loop"] == "python: component 'f' is a OtherSlave, not a co-simulation FMU the C loop steps"
    monkeypatch.setattr(me_slave, "Slave", Slave)
    monkeypatch.setitem(algorithms.ALGORITHMS, "jacobi", OtherJacobi)
    res = co.run(cfg, out=False)
    assert res.metrics["step_loop"] == "python: the algorithm OtherJacobi has a step the compiled loop does not know"
    assert res.status == "completed" and res.steps == 10
