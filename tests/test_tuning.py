"""The tuning's batch evaluator against an independent numpy simulation of
the paper's loop (eq. 10 with Table 1, eq. 23, the 2nd-order reference filter),
and one short tuning run end to end into a table the FMU reads."""
import math

import numpy as np
from scipy.signal import cont2discrete

from support.fmu_harness import fmu_path
from support.pid_reference import TS, pid_lfilter
from orchestration.studies.tuning import batch, table, tune

TABLE1 = np.array([[-2.51, 2.17, -0.655, 0.0122, 4.58e-5, -0.00147],
                   [-2.22, 1.65, -0.432, 0.0101, 5.29e-4, -8.67e-4],
                   [-2.25, 1.67, -0.423, 0.00934, 5.06e-4, -4.89e-4],
                   [-2.03, 1.3, -0.268, 0.00471, 4.99e-4, -2.65e-4],
                   [-1.94, 1.17, -0.234, 0.00497, 6.37e-4, -1.95e-4]])


def reference_loop(model, A_r, gains, n, reversal, v_max=12.0, tau=0.25):
    a1, a2, a3, r1, r2, r3 = TABLE1[model]
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    Ad, Bd, *_ = cont2discrete((A, np.array([[0.0], [1.0 / tau**2]]), np.eye(2), np.zeros((2, 1))), TS, "zoh")
    x = np.zeros(2)
    y = np.zeros(n + 4)  # y[k + 3] = theta(k), three zero samples of history
    u = np.zeros(n)
    r = np.zeros(n)
    e = np.zeros(n)
    for k in range(n):
        raw = A_r if (not reversal or k < n // 2) else -A_r
        r[k] = x[0]
        e[k] = r[k] - y[k + 3]
        u_raw = pid_lfilter(gains, e[: k + 1])[-1]  # eq. 23 on the whole error so far
        u[k] = min(max(u_raw, -v_max), v_max)
        yn = -a1 * y[k + 3] - a2 * y[k + 2] - a3 * y[k + 1] + r1 * u[k] + r2 * u[k] ** 2 + r3 * u[k] ** 3
        y[k + 4] = min(max(yn, -90.0), 90.0)  # (no stop is reached in these cases)
        x = Ad @ x + Bd[:, 0] * raw
    return r, y[3:-1], u


def test_batch_trace_matches_independent_loop():
    gains = np.array([-0.9, -3.0, -0.05, 80.0])
    for model, A_r, reversal in ((0, 30.0, False), (3, 60.0, True)):
        spec = batch.make_spec(model, A_r, duration=3.0, reversal=reversal)
        t, r, th, u = batch.trace(spec, gains)
        rr, yy, uu = reference_loop(model, A_r, gains, spec.n_steps, reversal)
        np.testing.assert_allclose(r, rr, rtol=0, atol=1e-10)
        np.testing.assert_allclose(th, yy, rtol=0, atol=1e-9)
        np.testing.assert_allclose(u, uu, rtol=0, atol=1e-9)
        m = batch.evaluate(spec, gains)[0]
        e = r - th
        assert abs(m[batch.PB_RMSE] - np.sqrt(np.mean(e**2))) < 1e-12
        ef = np.zeros_like(e)
        for k in range(1, len(e)):
            ef[k] = 0.95 * ef[k - 1] + 0.05 * e[k - 1]
        assert abs(m[batch.PB_LITERAL] - np.sqrt(np.mean(ef**2))) < 1e-12


def test_short_tuning_writes_a_table_the_fmu_reads(tmp_path, open_fmu):
    job = tune.jobs("smooth", seed=3, maxiter=4, popsize=12)[20]  # dV = 3 V, A_r = 30 deg
    res = tune.tune_point(job)
    assert res["dV"] == 3 and res["A_r"] == 30.0
    lo_hi = [(-10, 0), (-10, 0), (-1, 0), (10, 200)]
    assert all(lo <= g <= hi for g, (lo, hi) in zip(res["gains"], lo_hi))
    again = tune.tune_point(job)
    assert again["gains"] == res["gains"]  # fixed seed: reproducible
    rows = [(dv, ar, *res["gains"], "") for dv, ar in table.grid()]
    path = tmp_path / "t.txt"
    table.write(path, rows, ["test"])
    assert np.allclose(table.read(path), np.array(res["gains"]))
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(gain_table=str(path))
    assert math.isclose(f.value("P") * math.pi / 180.0, res["gains"][0], rel_tol=1e-14)
