"""The distributed path for real: `dask scheduler` and two `dask worker`
processes on 127.0.0.1, a sweep through --scheduler, one worker killed
mid-sweep; and --resume after a killed sweep. Every process the tests start
is bounded (idle and death timeouts) and killed at the end."""

import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from support.cosim_helpers import PYTHON, ROOT

BIN = Path(sys.executable).parent
CONFIGS = ROOT / "orchestration" / "configs"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _csv_rows(path):
    if not path.is_file():
        return []
    text = path.read_text()
    text = text[:text.rfind("\n") + 1]
    return list(csv.DictReader(text.splitlines()))


def _wait(pred, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _copy_paper_config(dst):
    """The 5.1 config and its FMUs in a folder of their own (configs at a/b/, FMUs at fmus/)."""
    conf = dst / "a" / "b"
    conf.mkdir(parents=True)
    for name in ("paper_loop.toml", "paper_5_1_gaham.toml"):
        shutil.copy(CONFIGS / name, conf / name)
    (dst / "fmus").mkdir()
    for name in ("Signals", "PIDScheduler", "AVSAPlant"):
        shutil.copy(ROOT / "fmus" / f"{name}.fmu", dst / "fmus" / f"{name}.fmu")
    return conf / "paper_5_1_gaham.toml"


def _spec(tmp_path, stop, n_amplitudes):
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(f"""
        [set]
        "simulation.stop" = {stop}
        [grid]
        "pid.scheduling" = ["interpolated", "switching"]
        "signals.position_amplitude" = {{ start = 5, stop = {5 * n_amplitudes}, step = 5, unit = "deg" }}
        [results]
        metrics = ["rmse.position", "max_abs.V"]
        """))
    return path


class Processes:
    def __init__(self):
        self.procs = []

    def start(self, args, cwd, **kw):
        p = subprocess.Popen([str(a) for a in args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             start_new_session=True, **kw)
        self.procs.append(p)
        return p

    def kill_all(self):
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            p.wait(timeout=30)


@pytest.fixture
def processes():
    ps = Processes()
    yield ps
    ps.kill_all()


def test_a_sweep_on_a_dask_cluster_survives_a_killed_worker(tmp_path, processes):
    from distributed import Client

    if not (BIN / "dask").is_file():
        pytest.skip(f"no `dask` command beside {sys.executable}: install requirements.txt (make venv)")

    config = _copy_paper_config(tmp_path / "src")
    # 20 runs of 240 s simulated (~0.25 s of work each): worker b's first row comes
    # well before the last run, so the kill is always mid-sweep
    spec = _spec(tmp_path, stop=240.0, n_amplitudes=10)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    processes.start([BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard",
                     "--idle-timeout", "300"], cwd=tmp_path)
    workers = {}
    for name in ("a", "b"):
        wdir = tmp_path / f"worker-{name}"
        wdir.mkdir()
        workers[name] = processes.start(
            [BIN / "dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
             "--no-dashboard", "--name", name, "--local-directory", wdir, "--death-timeout", "60"], cwd=wdir)
    client = Client(address, timeout=30)
    try:
        client.wait_for_workers(2, timeout=60)
        out = tmp_path / "out"
        sweep = processes.start([PYTHON, "-m", "orchestration.cli", "sweep", config, spec, "--out", out,
                                 "--scheduler", address, "--no-progress", "--no-plots"], cwd=tmp_path)
        # kill worker b once it has finished a run (it may be in the middle of the next)
        _wait(lambda: any(r["worker"].endswith(f":{workers['b'].pid}") for r in _csv_rows(out / "sweep.csv")),
              120, "a row from worker b")
        os.kill(workers["b"].pid, signal.SIGKILL)
        killed_at = len(_csv_rows(out / "sweep.csv"))
        assert sweep.wait(timeout=180) == 0, sweep.stderr.read().decode()
        rows = _csv_rows(out / "sweep.csv")
        assert killed_at < 20  # the kill came mid-sweep
        assert [int(r["run"]) for r in rows] == list(range(20))  # every run once, in run order
        assert {r["status"] for r in rows} == {"completed"}
        table = pq.read_table(out / "sweep.parquet")
        assert table.column("run").to_pylist() == list(range(20))
        by_worker = {r["worker"].rsplit(":", 1)[1] for r in rows}
        assert by_worker == {str(workers["a"].pid), str(workers["b"].pid)}

        # how the FMUs reached the workers: uploaded once (plugin), unzipped once per worker
        from orchestration.sweep.worker import cache_stats, file_digest

        stats = client.run(cache_stats)
        assert len(stats) == 1  # worker a is left
        (s,) = stats.values()
        assert s["extractions"] == 3
        ran_on_a = sum(1 for r in rows if r["worker"].endswith(f":{workers['a'].pid}"))
        # and instantiated once per worker: every later run there reset the instances
        assert s["instances"] == {"instantiated": 3, "reused": 3 * ran_on_a - 3, "freed": 0, "reset_failed": 0}
        uploaded = [Path(p) for p in s["dirs"]]
        assert all(str(p).startswith(str(tmp_path / "worker-a")) for p in uploaded)  # not the config's paths
        assert sorted(file_digest(p) for p in uploaded) == sorted(
            file_digest(tmp_path / "src" / "fmus" / f"{n}.fmu") for n in ("Signals", "PIDScheduler", "AVSAPlant"))
    finally:
        client.close()


def _fast_then_slow_spec(tmp_path):
    """16 runs: runs 0..7 take a few ms each, runs 8..15 simulate 600 s (~0.5 s of
    work each, 2 s per worker for the 8): a kill once the first rows are in
    always finds slow runs still to do, however the runs are batched."""
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent("""
        [grid]
        "simulation.stop" = [2.4, 600.0]
        "pid.scheduling" = ["interpolated", "switching"]
        "signals.position_amplitude" = { start = 5, stop = 20, step = 5, unit = "deg" }
        [results]
        metrics = ["rmse.position", "max_abs.V"]
        """))
    return path


def test_resume_after_a_killed_sweep_recomputes_nothing_that_finished(tmp_path, processes):
    spec = _fast_then_slow_spec(tmp_path)  # 16 runs
    config = CONFIGS / "paper_5_1_gaham.toml"
    out = tmp_path / "out"
    args = [PYTHON, "-m", "orchestration.cli", "sweep", config, spec, "--out", out, "--workers", "2",
            "--no-progress", "--no-plots"]
    first = processes.start(args, cwd=tmp_path)
    _wait(lambda: len(_csv_rows(out / "sweep.csv")) >= 3, 120, "3 finished runs")
    os.killpg(first.pid, signal.SIGKILL)  # the client, its scheduler and its workers at once
    first.wait(timeout=30)
    before = {r["run"]: r for r in _csv_rows(out / "sweep.csv")}
    assert 3 <= len(before) < 16
    assert not {str(i) for i in range(8, 16)} <= set(before)  # slow runs were left to do
    for part in (out / "parts").glob("part-*.parquet"):  # what was batched to Parquet is readable
        assert set(map(str, pq.read_table(part).column("run").to_pylist())) <= set(before)

    again = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode != 0 and "--resume" in again.stderr  # refuses to overwrite

    resumed = subprocess.run(args + ["--resume"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"16 runs (16 completed); {16 - len(before)} computed now" in resumed.stdout
    rows = _csv_rows(out / "sweep.csv")
    assert [int(r["run"]) for r in rows] == list(range(16))
    for r in rows:
        if r["run"] in before:
            assert r == before[r["run"]]  # kept as it was: same worker, same wall time
    assert pq.read_table(out / "sweep.parquet").num_rows == 16

    spec.write_text(spec.read_text().replace("step = 5", "step = 2.5"))
    other = subprocess.run(args + ["--resume"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert other.returncode == 2 and "results there are of another sweep" in other.stderr


def test_ctrl_c_stops_the_sweep_and_keeps_the_finished_runs(tmp_path, processes):
    # 80 runs of ~0.35 s of work each, one per task: ~14 s of sweep after the first rows, so a test
    # process held off the CPU for seconds still signals mid-sweep (20 runs of 240 s, in tasks of 3,
    # were done 0.3 s after the first rows: a signal that came late found an exited process)
    spec = _spec(tmp_path, stop=2400.0, n_amplitudes=40)
    out = tmp_path / "out"
    sweep = processes.start([PYTHON, "-m", "orchestration.cli", "sweep", CONFIGS / "paper_5_1_gaham.toml", spec,
                             "--out", out, "--workers", "2", "--chunk", "1", "--no-progress", "--no-plots"],
                            cwd=tmp_path)
    _wait(lambda: len(_csv_rows(out / "sweep.csv")) >= 2, 120, "2 finished runs")
    assert sweep.poll() is None, f"the sweep ended (exit {sweep.returncode}) before the signal: make it longer"
    os.kill(sweep.pid, signal.SIGINT)
    assert sweep.wait(timeout=60) == 130
    assert "the finished runs are kept" in sweep.stderr.read().decode()
    rows = _csv_rows(out / "sweep.csv")
    assert 2 <= len(rows) < 80 and {r["status"] for r in rows} == {"completed"}
    assert pq.read_table(out / "sweep.parquet").num_rows == len(rows)
    assert '"interrupted": true' in (out / "sweep.json").read_text()
