"""A sweep on a real Dask LocalCluster of 2 worker processes: every row equals
the serial `cosim run` of the same values bit for bit; failed runs are rows
with their error; the table is in Parquet and CSV; plots are drawn."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import textwrap

import pyarrow.parquet as pq
import pytest

import orchestration as co
from orchestration.sweep.cluster import open_client
from support.cosim_helpers import ROOT, built_fmu, cosim, write_config

PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
STOP = 2.4


@pytest.fixture(scope="module")
def paper_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    spec = tmp / "sweep.toml"
    spec.write_text(textwrap.dedent(f"""
        [set]
        "simulation.stop" = {STOP}
        [grid]
        "signals.position_amplitude" = {{ values = [10, 30], unit = "deg" }}
        "pid.scheduling" = ["interpolated", "switching"]
        "plant.theta0" = {{ values = [30, 200], unit = "deg" }}   # 200 deg: beyond the stops
        [results]
        keep_csv = true
        """), encoding="utf-8")
    # 2 runs per task: every task holds a completed and a refused run (theta0 varies fastest)
    res = co.sweep(PAPER, spec, out=tmp / "out", workers=2, progress=False, chunk=2)
    return tmp, res


def test_every_completed_row_equals_the_serial_cosim_run_bit_for_bit(paper_sweep):
    tmp, res = paper_sweep
    rows = res.rows
    done = [r for r in rows if r["status"] == "completed"]
    assert len(done) == 4 and {r["plant.theta0"] for r in done} == {30}
    assert len({r["worker"] for r in rows}) == 2  # both worker processes ran some
    for r in done:
        out = tmp / f"serial{r['run']}"
        p = cosim("run", PAPER, "--stop", STOP, "--out", out, "--no-progress",
                  "--set", f"signals.position_amplitude={{ value = {r['signals.position_amplitude']}, unit = \"deg\" }}",
                  "--set", f"pid.scheduling={r['pid.scheduling']}",
                  "--set", f"plant.theta0={{ value = {r['plant.theta0']}, unit = \"deg\" }}")
        assert p.returncode == 0, p.stderr
        metrics = json.loads((out / "metrics.json").read_text())
        kept = [k for k in r if k.startswith(("rmse.", "max_abs."))]
        assert set(kept) == {"rmse.position", "rmse.stiffness", "max_abs.V1", "max_abs.V2", "max_abs.V"}
        for name in kept:
            group, _, key = name.partition(".")
            assert r[name] == metrics[group][key]["value"], name  # exactly, not approximately
        assert r["t_end"] == metrics["t_end"]
        # keep_csv: the run's CSV is the serial run's results.csv, byte for byte
        assert (res.out_dir / "runs" / f"run-{r['run']:06d}.csv").read_bytes() == (out / "results.csv").read_bytes()


def test_rows_on_reused_instances_equal_rows_on_new_ones_bit_for_bit(tmp_path):
    spec = tmp_path / "sweep.toml"
    spec.write_text(textwrap.dedent(f"""
        [set]
        "simulation.stop" = {STOP}
        [grid]
        "simulation.algorithm" = ["gauss-seidel", "jacobi"]
        "pid.scheduling" = ["interpolated", "switching"]
        "signals.position_amplitude" = {{ values = [10, 30], unit = "deg" }}
        """), encoding="utf-8")
    # 4 runs per task: in each, runs 2..4 reset the instances the one before left
    reused = co.sweep(PAPER, spec, out=tmp_path / "reused", workers=2, progress=False, plots=False, chunk=4)
    p = cosim("sweep", PAPER, spec, "--out", tmp_path / "new", "--workers", "2", "--chunk", "4", "--no-progress",
              "--no-plots", "--new-instances")
    assert p.returncode == 0, p.stderr
    new = pq.read_table(tmp_path / "new" / "sweep.parquet").to_pylist()
    assert reused.counts == {"completed": 8}
    kept = [k for k in new[0] if k.startswith(("rmse.", "max_abs.")) or k == "t_end"]
    for a, b in zip(reused.rows, new):
        assert [a[k] for k in kept] == [b[k] for k in kept], a["run"]  # exactly


def test_a_refused_value_is_a_row_with_its_error_and_the_others_are_kept(paper_sweep):
    _, res = paper_sweep
    bad = [r for r in res.rows if r["plant.theta0"] == 200]
    assert len(bad) == 4 and res.counts == {"completed": 4, "invalid": 4}
    for r in bad:
        assert r["status"] == "invalid" and "theta0" in r["error"] and "theta_limit" in r["error"]
        assert math.isnan(r["rmse.position"])


def test_the_table_is_in_parquet_and_csv_in_run_order_with_plots(paper_sweep):
    _, res = paper_sweep
    table = pq.read_table(res.out_dir / "sweep.parquet")
    assert table.schema.equals(res.table.schema, check_metadata=True)
    assert repr(table.to_pylist()) == repr(res.rows)  # NaN in the same places
    assert table.column("run").to_pylist() == list(range(8))
    with open(res.out_dir / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["run"]) for r in rows] == list(range(8))
    for r, t in zip(rows, table.to_pylist()):
        assert r["status"] == t["status"]
        if t["status"] == "completed":
            assert float(r["rmse.position"]) == t["rmse.position"]  # repr: exact round trip
    info = json.loads((res.out_dir / "sweep.json").read_text())
    assert info["metrics"]["rmse.position"] == "rad" and info["counts"] == {"completed": 4, "invalid": 4}
    assert json.loads(table.schema.metadata[b"cosim"])["digest"] == info["digest"]
    # two numeric axes (amplitude, theta0): a heat map, a panel per controller
    assert (res.out_dir / "sweep_rmse.position.png").stat().st_size > 10_000


def test_an_fmu_discard_during_a_run_is_a_row_with_the_fmu_message(tmp_path, capsys):
    cfg = write_config(tmp_path, """
        connections = ["f.y -> g.u"]
        [simulation]
        step = 0.1
        stop = 1.0
        [components.f]
        fmu = "{FILTER}"
        parameters = { T = 0.2, x0 = 1.5 }
        [components.g]
        fmu = "{GAIN}"
        parameters = { k = 2.0 }
        [metrics]
        max_abs = { y = "g.y" }
        """, FILTER=built_fmu("Filter"), GAIN=built_fmu("Gain"))
    spec = tmp_path / "sweep.toml"
    spec.write_text('[grid]\n"f.fail_at" = [-1.0, 0.35]\n"g.k" = { start = 1, stop = 3, step = 1 }\n')
    res = co.sweep(cfg, spec, out=tmp_path / "out", workers=2, progress=True)
    bar = capsys.readouterr().err
    assert "6/6" in bar and "failed=3" in bar and "run/s" in bar  # done / failed / rate (and ETA while running)
    rows = res.rows
    assert [r["status"] for r in rows] == ["completed"] * 3 + ["error"] * 3
    for r in rows[3:]:
        assert "Discard" in r["error"] and "fail_at" in r["error"] and "t = 0.3 s" in r["error"]
    # the completed rows against the serial runs (in-process this time)
    for r in rows[:3]:
        serial = co.run(cfg, out=False, overrides={"g.k": r["g.k"]})
        assert r["max_abs.y"] == serial.metrics["max_abs"]["y"]["value"]
    assert (tmp_path / "out" / "sweep_max_abs.y.png").is_file()  # a heat map over (fail_at, k)


def test_a_worker_unzips_each_fmu_once_however_many_runs(tmp_path):
    # in a fresh interpreter: the cache wraps fmpy.extract process-wide, as in a worker
    script = textwrap.dedent(f"""
        from orchestration.sweep.run import prepare
        from orchestration.sweep.worker import SweepBundle, cache_stats, run_point
        spec = open({str(tmp_path / "s.toml")!r}, "w").write('[grid]\\n"plant.theta0" = [0.0]\\n')
        _, cfg, *_ = prepare({str(PAPER)!r}, {str(tmp_path / "s.toml")!r})
        cfg.set("simulation.stop", 0.12)
        SweepBundle("b", cfg, upload=False).setup(None)
        rows = [run_point("b", n, [("signals.position_amplitude", 0.1 * n)], ["rmse.position"], False)[0]
                for n in range(4)]
        rows += [run_point("b", n, [("signals.position_amplitude", 0.1 * n)], ["rmse.position"], False,
                           reuse=False)[0] for n in range(4, 6)]
        assert [r["status"] for r in rows] == ["completed"] * 6, rows
        s = cache_stats()
        print(s["extractions"], s["hits"], len(set(s["dirs"].values())), s["instances"]["instantiated"],
              s["instances"]["reused"])
        """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # 3 FMUs unzipped once; runs 2..4 reset the instances run 1 made (nothing unzipped or instantiated);
    # runs 5, 6 without reuse make new instances from the same 3 unzipped FMUs
    assert r.stdout.split() == ["3", "6", "3", "3", "9"]


def test_a_worker_with_another_package_version_fails_its_runs_with_the_reason(tmp_path):
    from orchestration.sweep.worker import SweepBundle, run_point

    bundle = SweepBundle("mismatch", co.load_config(PAPER), upload=False)
    bundle.source = "0" * 64  # as if the client ran other sources
    bundle.setup(None)  # returns before touching fmpy: nothing to undo in this process
    row, _ = run_point("mismatch", 0, [], ["rmse.position"], False)
    assert row["status"] == "failed" and "another version of the orchestration package" in row["error"]


def test_runs_are_batched_a_few_tasks_per_worker_and_the_chunk_size_is_checked(tmp_path):
    from orchestration.sweep.run import MAX_CHUNK, chunk_size

    assert chunk_size(8, 2) == 1 and chunk_size(40, 2) == 5 and chunk_size(40, 1) == 10
    assert chunk_size(10_000, 2) == MAX_CHUNK == 64 and chunk_size(1, 4) == 1 and chunk_size(100, 2, chunk=7) == 7
    spec = tmp_path / "s.toml"
    spec.write_text('[grid]\n"plant.theta0" = [0.0]\n')
    for bad in (0, -2, 1.5, True):
        with pytest.raises(co.CosimError, match="runs per task"):
            co.sweep(PAPER, spec, out=tmp_path / "out", chunk=bad)


def test_a_run_copy_owns_what_its_overrides_change_and_leaves_the_base_alone():
    from orchestration.sweep.worker import run_copy

    base = co.load_config(PAPER)
    before = (base.simulation.stop, set(base.simulation.given), dict(base.simulation.locs), list(base.overrides),
              base.outputs.csv)
    cfg = run_copy(base)
    cfg.set("simulation.stop", 1.2)
    cfg.set("simulation.algorithm", "jacobi")
    cfg.set("plant.theta0", 0.1)
    cfg.outputs.csv = not base.outputs.csv
    assert cfg.simulation.stop == 1.2 and cfg.overrides[-1][:2] == ("plant", "theta0")
    assert (base.simulation.stop, set(base.simulation.given), dict(base.simulation.locs), list(base.overrides),
            base.outputs.csv) == before


def test_the_workers_record_only_what_the_metrics_read_and_report_the_same_metrics():
    import importlib

    from orchestration.config.schema import load_config
    from orchestration.sweep.run import lean_config

    run_config = importlib.import_module("orchestration.run").run_config
    cfg = load_config(ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml")
    cfg.set("simulation.stop", 4.8)
    lean = lean_config(cfg, keep_csv=False)
    assert lean_config(cfg, keep_csv=True) is cfg  # the runs' CSVs are kept: all of the [record]
    assert sorted(lean.record.variables) == sorted(["signals.theta_ref", "plant.theta", "signals.stiffness_ref",
                                                    "plant.stiffness", "pid.V1", "pid.V2"])
    assert len(cfg.record.variables) > len(lean.record.variables) and lean.plots == []
    full, lean_res = run_config(cfg, out=False), run_config(lean, out=False)
    for group, names in (("rmse", ("position", "stiffness")), ("max_abs", ("V1", "V2"))):
        for n in names:
            assert lean_res.metrics[group][n]["value"] == full.metrics[group][n]["value"], (group, n)
    assert full.metrics["rmse"]["position"]["value"] > 0.0


def test_ctrl_c_while_the_cluster_closes_waits_for_the_close_then_interrupts(monkeypatch):
    """A SIGINT that comes while the LocalCluster closes is raised after the close, not inside it
    (inside, it left the cluster half closed and the interpreter's exit waited ~10 s for it)."""
    import distributed

    close = distributed.LocalCluster.close

    def close_after_a_ctrl_c(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return close(self, *args, **kwargs)

    monkeypatch.setattr(distributed.LocalCluster, "close", close_after_a_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        with open_client(workers=1) as (client, _):
            cluster = client.cluster
            assert client.submit(sum, [1, 2]).result() == 3
    assert cluster.status.name == "closed" and not cluster.workers
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
