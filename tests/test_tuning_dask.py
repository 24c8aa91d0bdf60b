"""The tuning's points as Dask tasks: the same results as in one process
(each point has its own seed), and a clear error for an unreachable cluster."""

import socket

from orchestration.studies.tuning import tune
from support.cosim_helpers import cosim


def _short_jobs():
    # 4 of the 45 points, a short search: the same code path as the full tuning
    return tune.jobs("smooth", seed=7, maxiter=3, popsize=8)[::12]


def test_points_on_a_2_worker_local_cluster_equal_the_serial_ones():
    jobs = _short_jobs()
    serial = tune.run_jobs(jobs, workers=1)
    on_dask = tune.run_jobs(jobs, workers=2)
    assert len(on_dask) == len(jobs) == 4
    for a, b in zip(serial, on_dask):
        a, b = dict(a), dict(b)
        a.pop("seconds"), b.pop("seconds")
        assert a == b  # gains, costs, metrics: identical floats, in job order


def test_cosim_tune_reports_an_unreachable_scheduler(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = cosim("tune", "--out", tmp_path, "--table", "", "--costs", "smooth", "--maxiter", "1", "--popsize", "5",
              "--no-figures", "--scheduler", f"tcp://127.0.0.1:{port}", timeout=120)
    assert r.returncode == 2 and "no Dask scheduler answered" in r.stderr and "Traceback" not in r.stderr
