"""Sweep files: the runs they make (grids, ranges, seeded samples) and the
errors for bad input, each naming the file and line; an unreachable
scheduler fails within its timeout."""

import math
import socket
import textwrap
import time

import numpy as np
import pytest

from orchestration.errors import CosimError
from orchestration.sweep.cluster import open_client
from orchestration.sweep.points import overrides, runs
from orchestration.sweep.run import prepare
from orchestration.sweep.spec import load_spec
from support.cosim_helpers import ROOT, cosim

PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"


def spec_file(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def error_of(tmp_path, text, config=PAPER):
    path = spec_file(tmp_path, text)
    with pytest.raises(CosimError) as err:
        prepare(config, path)
    return err.value.text(), path


def test_grid_axes_multiply_first_axis_slowest_and_ranges_include_stop(tmp_path):
    spec = load_spec(spec_file(tmp_path, """
        [grid]
        "a.x" = [1, 2]
        b.y = { start = 0.5, stop = 0.1, step = -0.2 }
        c.z = { start = 0, stop = 1, num = 3, unit = "deg" }
        """))
    points = runs(spec)
    assert spec.n_runs == len(points) == 2 * 3 * 3
    assert [p["a.x"] for p in points[:9]] == [1] * 9 and points[9]["a.x"] == 2
    assert [p["b.y"] for p in points[:9:3]] == [0.5, 0.5 - 0.2, 0.5 - 2 * 0.2]
    assert [p["c.z"] for p in points[:3]] == [0.0, 0.5, 1.0]
    assert overrides(spec, points[1]) == [("a.x", 1), ("b.y", 0.5), ("c.z", {"value": 0.5, "unit": "deg"})]


def test_random_samples_follow_the_seed_and_their_distributions(tmp_path):
    text = """
        [grid]
        "pid.scheduling" = ["interpolated", "switching"]
        [random]
        seed = 11
        samples = 400
        "a.u" = { distribution = "uniform", low = -2, high = 3 }
        "a.n" = { distribution = "normal", mean = 5, std = 0.5 }
        "a.l" = { distribution = "log-uniform", low = 0.01, high = 100 }
        """
    points = runs(load_spec(spec_file(tmp_path, text)))
    assert len(points) == 800 and points[0]["pid.scheduling"] == "interpolated"
    assert [p["a.u"] for p in points[:400]] == [p["a.u"] for p in points[400:]]  # each grid point, same samples
    # independently: numpy's PCG64 with the same seed, parameters drawn in file order
    rng = np.random.Generator(np.random.PCG64(11))
    u, n, lg = rng.uniform(-2, 3, 400), rng.normal(5, 0.5, 400), rng.uniform(math.log(0.01), math.log(100), 400)
    assert [p["a.u"] for p in points[:400]] == u.tolist()
    assert [p["a.n"] for p in points[:400]] == n.tolist()
    np.testing.assert_allclose([p["a.l"] for p in points[:400]], np.exp(lg), rtol=1e-15)
    logs = np.log10([p["a.l"] for p in points[:400]])
    assert logs.min() >= -2 and logs.max() <= 2 and abs(np.mean(logs)) < 0.3  # uniform in the exponent
    again = runs(load_spec(spec_file(tmp_path, text, "again.toml")))
    assert again == points


@pytest.mark.parametrize("body, line, words", [
    ('[grid]\n"plant.nope" = [1, 2]\n', 2, "unknown parameter 'plant.nope'"),
    ('[grid]\n"plant.theta_lim" = [1, 2]\n', 2, "did you mean theta_limit"),
    ('[grid]\n"ctrl.k" = [1, 2]\n', 2, "no component 'ctrl'"),
    ('[grid]\n"plant.theta" = [1, 2]\n', 2, "is an output"),
    ('[grid]\n"simulation.steps" = [1, 2]\n', 2, "unknown simulation key 'steps'"),
    ('# a comment\n[grid]\n"plant.theta0" = []\n', 3, "is empty"),
    ('[grid]\n"plant.theta0" = { values = [], unit = "deg" }\n', 2, "is empty"),
    ('[grid]\n"plant.theta0" = { start = 0, stop = 1, step = 0 }\n', 2, "step = 0"),
    ('[grid]\n"plant.theta0" = { start = 0, stop = 1, step = -0.1 }\n', 2, "wrong sign"),
    ('[grid]\n"plant.theta0" = { start = 1, stop = 0, step = 0.1 }\n', 2, "wrong sign"),
    ('[grid]\n"plant.theta0" = { start = 0, stop = 1 }\n', 2, "exactly one of step or num"),
    ('[random]\nsamples = 5\n"plant.theta0" = { distribution = "uniform", low = 0, high = 1 }\n', 1,
     "need a seed"),
    ('[random]\nseed = 1\nsamples = 5\n"plant.theta0" = { distribution = "gauss", mean = 0, std = 1 }\n', 4,
     "unknown distribution"),
    ('[random]\nseed = 1\nsamples = 5\n"plant.theta0" = { distribution = "log-uniform", low = 0, high = 1 }\n',
     4, "low > 0"),
    ('[random]\nseed = 1\n"plant.theta0" = { distribution = "normal", mean = 0, std = 1 }\n', 1, "needs samples"),
    ('[grid]\n"plant.theta0" = [0.1]\n[results]\nmetrics = ["rmse.positon"]\n', 4,
     "unknown metric 'rmse.positon'"),
    ('[grid]\n"plant.theta0" = [0.1]\n"plant".theta0 = [0.2]\n', 3, "varied twice"),
    ('[gird]\n"plant.theta0" = [0.1]\n', 1, "unknown key 'gird'"),
])
def test_bad_sweep_files_name_the_file_line_and_what_to_do(tmp_path, body, line, words):
    text, path = error_of(tmp_path, body)
    assert words in text
    assert text.startswith(f"{path}:{line}: ")
    assert text.endswith(")")  # the hint


def test_the_metric_hint_lists_what_the_config_reports(tmp_path):
    text, _ = error_of(tmp_path, '[grid]\n"plant.theta0" = [0.1]\n[results]\nmetrics = ["rmse.positon"]\n')
    assert "did you mean rmse.position" in text and "max_abs.V1" in text


def test_the_cli_refuses_a_bad_sweep_with_exit_2_and_no_traceback(tmp_path):
    path = spec_file(tmp_path, '[grid]\n"plant.theta0" = { start = 0, stop = 1, step = 0 }\n')
    r = cosim("sweep", PAPER, path, "--out", tmp_path / "out")
    assert r.returncode == 2 and f"{path}:2" in r.stderr and "step = 0" in r.stderr
    assert "Traceback" not in r.stderr


def test_an_unreachable_scheduler_is_reported_within_the_timeout():
    with socket.socket() as s:  # a port where nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    with pytest.raises(CosimError) as err:
        with open_client(scheduler=f"tcp://127.0.0.1:{port}", timeout=2.0):
            pass
    assert time.monotonic() - t0 < 15
    assert f"--scheduler tcp://127.0.0.1:{port}" in err.value.text() and "within 2 s" in err.value.text()
    assert "dask scheduler" in err.value.text()


def test_the_cli_reports_an_unreachable_scheduler(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = spec_file(tmp_path, '[set]\n"simulation.stop" = 0.12\n[grid]\n"plant.theta0" = [0.0]\n')
    r = cosim("sweep", PAPER, path, "--out", tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{port}",
              "--timeout", "2", "--no-progress", timeout=60)
    assert r.returncode == 2 and "no Dask scheduler answered within 2 s" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("name, runs_expected", [("paper_5_1_stiffness_amplitude.toml", 56),
                                                 ("gaham_monte_carlo.toml", 200)])
def test_the_shipped_sweeps_pass_every_check(name, runs_expected):
    spec, cfg, plan, metrics, _ = prepare(None, ROOT / "orchestration" / "configs" / "sweeps" / name)
    assert spec.n_runs == len(runs(spec)) == runs_expected
    assert metrics == ["rmse.position", "rmse.stiffness", "max_abs.V"]


def test_a_sweep_file_without_config_needs_one_on_the_command_line(tmp_path):
    path = spec_file(tmp_path, '[grid]\n"plant.theta0" = [0.0]\n')
    r = cosim("sweep", path, "--out", tmp_path / "out")
    assert r.returncode == 2 and "no config given" in r.stderr
