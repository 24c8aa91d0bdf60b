"""The master while running: FMU failures, result files, interrupted and
killed runs, and the FMI calls it makes per macro step."""

import csv
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import scipy.io

import orchestration as co
from orchestration.execution.master import Master
from support.cosim_helpers import PYTHON, ROOT, built_fmu, cosim, write_config


def chain(tmp_path, extra="", filter_params="T = 0.2, x0 = 1.5", h=0.1, stop=1.0, fmi=(2, 3)):
    return write_config(tmp_path, f"""
        connections = ["f.y -> g.u", {{ connect = "g.y -> h.u", gain = 0.5, offset = 1.0 }}]
        [simulation]
        step = {h}
        stop = {stop}
        {extra}
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ {filter_params} }}
        [components.g]
        fmu = "{{GAIN}}"
        parameters = {{ k = 2.0 }}
        [components.h]
        fmu = "{{GAIN3}}"
        parameters = {{ k = -1.0 }}
        [record]
        variables = ["f.y", "g.y", "h.u", "h.y", "g.steps", "g.b_out"]
        [outputs]
        plots = false
        """, FILTER=built_fmu("Filter", fmi[0]), GAIN=built_fmu("Gain", fmi[0]), GAIN3=built_fmu("Gain", fmi[1]))


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1], np.array([[float(x) for x in r] for r in rows[2:]])


def test_csv_mat_and_metrics_hold_the_recorded_values(tmp_path):
    out = tmp_path / "out"
    res = co.run(chain(tmp_path), out=out)
    header, units, values = read_csv(out / "results.csv")
    assert header == ["time", "f.y", "g.y", "h.u", "h.y", "g.steps", "g.b_out"]
    assert units == ["s", "rad", "rad", "rad", "rad", "", ""]
    x = 0.0 + (1.5 - 0.0) * np.exp(-0.1 * np.arange(11) / 0.2)
    np.testing.assert_allclose(values[:, 1], x, rtol=1e-14)
    np.testing.assert_allclose(values[:, 3], 0.5 * 2.0 * x + 1.0, rtol=1e-14)  # the transformed input
    np.testing.assert_allclose(values[:, 4], -(x + 1.0), rtol=1e-14)
    np.testing.assert_allclose(values, res.data, rtol=1e-14)  # CSV keeps 15 significant digits
    mat = scipy.io.loadmat(out / "results.mat", squeeze_me=True, struct_as_record=False)
    np.testing.assert_array_equal(mat["time"], res.time)
    np.testing.assert_array_equal(mat["h"].u, res["h.u"])
    np.testing.assert_array_equal(mat["g"].steps, np.arange(11))
    assert mat["units"].f.y == "rad" and mat["status"] == "completed"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["steps"] == 10 and not metrics["interrupted"]
    assert metrics["step_order"] == ["f", "g", "h"]
    assert metrics["steps_per_second"] > 0


def test_an_fmu_discard_stops_the_run_and_keeps_what_was_computed(tmp_path):
    out = tmp_path / "out"
    cfg = chain(tmp_path, filter_params="T = 0.2, x0 = 1.5, fail_at = 0.35")
    with pytest.raises(co.StepError) as err:
        co.run(cfg, out=out)
    e = err.value
    assert e.component == "f" and e.time == pytest.approx(0.3) and e.status == 2
    assert "passes fail_at = 0.35" in e.text() and "fmi2DoStep" in e.text()
    _, _, values = read_csv(out / "results.csv")
    np.testing.assert_allclose(values[:, 0], [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "error" and "fail_at" in metrics["message"]
    assert scipy.io.loadmat(out / "results.mat", squeeze_me=True)["time"].size == 4
    assert "passes fail_at" in (out / "log.txt").read_text()


def test_the_cli_reports_an_fmu_error_without_traceback(tmp_path):
    cfg = chain(tmp_path, filter_params="T = 0.2, x0 = 1.5, fail_at = 0.35", fmi=(3, 3))
    r = cosim("run", cfg, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "component 'f'" in r.stderr and "t = 0.3 s" in r.stderr and "fmi3DoStep returned Discard" in r.stderr
    assert "Traceback" not in r.stderr


class CallCounter:
    """An FMI call hook counting the calls per (instance, function)."""

    def __init__(self):
        self.calls = {}

    def __call__(self, instance, function, args, status, seconds):
        key = (instance, function)
        self.calls[key] = self.calls.get(key, 0) + 1


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_each_fmu_gets_one_set_and_one_get_call_per_type_per_step(tmp_path, algorithm):
    cfg = write_config(tmp_path, f"""
        connections = ["f.y -> g.u", "g.y -> f.u", "g.n_out -> g2.n_in", "g.b_out -> g2.b_in", "g.y -> g2.u"]
        [simulation]
        step = 0.1
        stop = 1.0
        algorithm = "{algorithm}"
        [components.f]
        fmu = "{{FILTER}}"
        [components.g]
        fmu = "{{GAIN}}"
        [components.g2]
        fmu = "{{GAIN3}}"
        """, FILTER=built_fmu("Filter"), GAIN=built_fmu("Gain"), GAIN3=built_fmu("Gain", 3))
    plan = co.check(cfg)
    counter = CallCounter()
    # count from the first macro step on (initialization makes single-value calls)
    master = Master(plan, on_start=lambda m: counter.calls.clear(), fmi_hook=counter)
    master.run()
    n = 10
    io_calls = {k: v for k, v in counter.calls.items() if "Get" in k[1] or "Set" in k[1]}
    assert io_calls == {
        ("f", "fmi2SetReal"): n, ("f", "fmi2GetReal"): n,
        ("g", "fmi2SetReal"): n, ("g", "fmi2GetReal"): n, ("g", "fmi2GetInteger"): n,
        ("g", "fmi2GetBoolean"): n,
        ("g2", "fmi3SetFloat64"): n, ("g2", "fmi3SetInt32"): n, ("g2", "fmi3SetBoolean"): n,
        ("g2", "fmi3GetFloat64"): n, ("g2", "fmi3GetInt32"): n, ("g2", "fmi3GetBoolean"): n,
        ("g2", "fmi3GetInt64"): n,  # its Enumeration output (FMI 3 enumerations are Int64)
    }
    assert counter.calls[("f", "fmi2DoStep")] == n and counter.calls[("g2", "fmi3DoStep")] == n


def long_run_config(tmp_path):
    return write_config(tmp_path, """
        connections = ["f.y -> g.u"]
        [simulation]
        step = 0.01
        stop = 60.0
        realtime = true
        [components.f]
        fmu = "{FILTER}"
        parameters = { x0 = 1.0 }
        [components.g]
        fmu = "{GAIN}"
        """, FILTER=built_fmu("Filter"), GAIN=built_fmu("Gain"))


def start_run(cfg, out):
    proc = subprocess.Popen([PYTHON, "-m", "orchestration.cli", "run", str(cfg), "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    csv_path = out / "results.csv"
    while time.monotonic() < deadline:  # wait until rows from a flush are on disk
        if csv_path.is_file() and len(csv_path.read_text().splitlines()) > 20:
            return proc
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("the run did not write rows within 60 s")


def check_rows(values, step):
    assert values.shape[0] > 18 and values.shape[1] == 7  # time, f.y, g.y, g.n_out, g.b_out, g.steps, g.e_out
    np.testing.assert_allclose(np.diff(values[:, 0]), step, rtol=1e-9)
    np.testing.assert_allclose(values[:, 1], np.exp(-values[:, 0]), rtol=1e-12)  # Filter: x0 e^(-t/T)


def test_sigint_stops_a_real_run_cleanly_and_marks_it_interrupted(tmp_path):
    out = tmp_path / "out"
    proc = start_run(long_run_config(tmp_path), out)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["interrupted"] is True
    assert 0 < metrics["t_end"] < 60
    rt = metrics["realtime"]  # paced: step k ended at wall start + k step
    assert rt["steps"] == metrics["steps"] and rt["lateness_s"]["p50"] < 0.01
    _, _, values = read_csv(out / "results.csv")
    check_rows(values, 0.01)
    assert values[-1, 0] == pytest.approx(metrics["t_end"])  # everything computed was written
    assert scipy.io.loadmat(out / "results.mat", squeeze_me=True)["status"] == "interrupted"


def test_sigkill_leaves_a_readable_csv_up_to_the_last_flush(tmp_path):
    out = tmp_path / "out"
    proc = start_run(long_run_config(tmp_path), out)
    time.sleep(1.5)  # at least one more wall-clock flush
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    header, units, values = read_csv(out / "results.csv")
    assert header[:2] == ["time", "f.y"] and units[:2] == ["s", "rad"]
    check_rows(values, 0.01)
    assert values[-1, 0] > 1.0  # rows of more than the first flush are there
    assert json.loads((out / "metrics.json").read_text())["status"] == "running"
    assert os.path.getsize(out / "results.csv") > 0


def test_default_config_runs_and_writes_every_result_file(tmp_path):
    """The default config (scenario 5.1 closed loop) through the real command."""
    out = tmp_path / "default"
    r = cosim("run", ROOT / "orchestration" / "configs" / "default.toml", "--out", out, "--stop", "12")
    assert r.returncode == 0, r.stderr
    assert "completed: 1000 steps" in r.stdout and "RMSE position" in r.stdout
    for name in ("results.csv", "results.mat", "metrics.json", "position.png", "stiffness.png", "voltages.png",
                 "gains.png"):
        assert (out / name).stat().st_size > 0, name
    header, units, values = read_csv(out / "results.csv")
    col = {n: values[:, i] for i, n in enumerate(header)}
    t = col["time"]
    # scenario 5.1: +-30 deg square of period 10 s, 10 <-> 40 N.m/rad a quarter period later
    np.testing.assert_allclose(col["signals.theta_ref_raw"], np.where((t % 10.0) < 5.0, 1, -1) * np.pi / 6,
                               rtol=1e-12)
    np.testing.assert_allclose(col["signals.stiffness_ref"], np.where(((t - 2.5) % 10.0) < 5.0, 40.0, 10.0))
    assert np.max(np.abs(col["pid.V1"])) <= 12.0 and np.max(np.abs(col["pid.V2"])) <= 12.0
    metrics = json.loads((out / "metrics.json").read_text())
    e = np.asarray(col["signals.theta_ref"]) - col["plant.theta"]
    assert metrics["rmse"]["position"]["value"] == pytest.approx(np.sqrt(np.mean(e * e)), rel=1e-9)
    assert metrics["rmse"]["position"]["display_unit"] == "deg"


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_step_loop_keeps_no_python_objects_per_step(tmp_path, algorithm):
    """Allocated Python memory blocks stay flat while the loop runs (sampled
    every 256 steps through the progress hook)."""
    import sys

    cfg = write_config(tmp_path, f"""
        connections = ["f.y -> g.u", {{ connect = "g.y -> f.u", gain = 0.5 }}, "g.n_out -> g2.n_in",
                       "g.b_out -> g2.b_in"]
        [simulation]
        step = 0.001
        stop = 2.0
        algorithm = "{algorithm}"
        [components.f]
        fmu = "{{FILTER}}"
        [components.g]
        fmu = "{{GAIN3}}"
        [components.g2]
        fmu = "{{GAIN}}"
        [record]
        interval = 1.0
        """, FILTER=built_fmu("Filter"), GAIN=built_fmu("Gain"), GAIN3=built_fmu("Gain", 3))
    samples, n = np.zeros(64, dtype=np.int64), [0]  # stored without a Python object per sample

    def sample(k):
        samples[n[0]] = sys.getallocatedblocks()
        n[0] += 1

    master = Master(co.check(cfg), progress=sample)
    master.run()
    inside = samples[1:n[0] - 1].tolist()  # the last sample is taken after the loop
    assert len(inside) >= 5 and max(inside) - min(inside) <= 5, samples
