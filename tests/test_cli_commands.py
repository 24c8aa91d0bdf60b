"""The cosim commands on good input: info, check, run with --set/--stop/--out."""

import json
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from support.cosim_helpers import built_fmu, write_config
from orchestration import cli


@pytest.fixture
def loop(tmp_path):
    return write_config(tmp_path, """
        connections = ["f.y -> g.u", "g.y -> f.u"]
        [simulation]
        step = 0.1
        stop = 1.0
        [components.f]
        fmu = "{FILTER}"
        parameters = { T = 0.5, x0 = 1.0 }
        [components.g]
        fmu = "{GAIN}"
        parameters = { k = -0.5 }
        [outputs]
        plots = false
        """, name="loop.toml", FILTER=built_fmu("Filter"), GAIN=built_fmu("Gain", 3))


@pytest.mark.parametrize("fmi", [2, 3])
def test_info_lists_variables_with_units_and_feedthrough(capsys, fmi):
    assert cli.main(["info", str(built_fmu("Gain", fmi))]) == 0
    out = capsys.readouterr().out
    assert f"FMI {fmi}.0 co-simulation" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert rows["y"][1:3] == ["output", "continuous"] and "rad" in rows["y"] and "(deg)" in rows["y"]
    assert "u" in rows["y"]  # depends on u (direct feedthrough)
    assert rows["k"][1] == "parameter" and "-1000" in rows["k"] and "1000" in rows["k"]


def test_check_prints_the_plan_without_running(loop, capsys):
    assert cli.main(["check", str(loop)]) == 0
    out = capsys.readouterr().out
    assert "f.y -> g.u" in out and "step order: f, g" in out and "10 steps of 0.1 s" in out
    assert not (loop.parent / "results").exists()


def test_run_with_set_stop_and_out(loop, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["run", str(loop), "--out", str(out), "--stop", "2", "--set", "g.k=-1",
                     "--set", "f.x0=2.0", "--no-progress"])
    assert code == 0
    assert "completed: 20 steps" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["t_end"] == pytest.approx(2.0)
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=2)
    a = np.exp(-0.1 / 0.5)
    x = 2.0 * (a + (1 - a) * -1.0) ** np.arange(21)  # Gauss-Seidel: x[n+1] = (a + (1-a) k) x[n]
    np.testing.assert_allclose(data[:, 1], x, rtol=1e-13)


def test_run_writes_into_results_of_the_config_name_by_default(loop, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(loop)]) == 0
    assert (tmp_path / "results" / "loop" / "results.csv").is_file()
    assert "results in" in capsys.readouterr().out


CONFIGS = sorted((Path(__file__).resolve().parents[1] / "orchestration" / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_config_passes_check(path):
    """All checks against the FMUs, no run: some configs need a HIL target
    running (the default one runs in test_master_runtime.py)."""
    plan = co.check(path)
    assert plan.components and plan.order


def test_run_realtime_paces_to_the_wall_clock(loop, tmp_path, capsys):
    out = tmp_path / "rt"
    assert cli.main(["run", str(loop), "--out", str(out), "--stop", "0.5", "--realtime", "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    # 5 steps of 0.1 s, each ending on its deadline: the pacer starts with the step loop itself
    assert metrics["run_time_s"] >= 0.5 - 1e-4
    assert metrics["realtime"]["steps"] == 5 and "real time:" in capsys.readouterr().out
