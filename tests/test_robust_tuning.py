"""The robust tuning's pieces against independent computations: the batch
evaluator's latency loops (Jacobi's stale read, a whole-sample delay, a
neighbouring plant) against a numpy simulation of eq. 10 + eq. 23, and the
vectorized margins against the loop built with python-control from the transfer
functions (support/margins_reference.py) and its closed-loop poles."""
import numpy as np
import pytest
from scipy.signal import cont2discrete

from support import margins_reference as mr
from support.pid_reference import TS, pid_lfilter
from orchestration.studies.tuning import batch, margins, robust
from test_tuning import TABLE1

GAINS = np.array([-0.6, -5.0, -0.02, 60.0])


def independent_loop(model, A_r, gains, n, latency, plant=None, tau=0.25):
    """theta, u over n samples with a step to A_r then -A_r half way; latency:
    'none' | 'jacobi' (the output is the PID on e(0..k-1) with e(k-1) once more)
    | 'delay' (the plant gets u(k-1))."""
    a1, a2, a3, r1, r2, r3 = TABLE1[model if plant is None else plant]
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    Ad, Bd, *_ = cont2discrete((A, np.array([[0.0], [1.0 / tau**2]]), np.eye(2), np.zeros((2, 1))), TS, "zoh")
    x, y, e = np.zeros(2), np.zeros(n + 4), np.zeros(n)
    u_ap = np.zeros(n)
    u_prev = None
    for k in range(n):
        raw = A_r if k < n // 2 else -A_r
        e[k] = x[0] - y[k + 3]
        if latency == "jacobi":
            seq = np.append(e[:k], e[k - 1]) if k else e[:1]
            u = np.clip(pid_lfilter(gains, seq)[-1], -12, 12)
        else:
            u = np.clip(pid_lfilter(gains, e[:k + 1])[-1], -12, 12)
        ua = u if latency != "delay" else (u if u_prev is None else u_prev)
        u_prev = u
        u_ap[k] = ua
        y[k + 4] = np.clip(-a1 * y[k + 3] - a2 * y[k + 2] - a3 * y[k + 1] + r1 * ua + r2 * ua**2 + r3 * ua**3,
                           -90, 90)
        x = Ad @ x + Bd[:, 0] * raw
    return y[3:-1], u_ap


@pytest.mark.parametrize("latency,plant", [("jacobi", None), ("delay", None), ("none", 3), ("delay", 1)])
def test_batch_latency_loops_match_an_independent_loop(latency, plant):
    model, A_r = 2, 30.0
    spec = batch.make_spec(model, A_r, duration=2.0, reversal=True, latency=latency,
                           delay=1.0 if latency == "delay" else 0.0,
                           plant_model=-1 if plant is None else plant)
    t, r, th, u = batch.trace(spec, GAINS)
    yy, uu = independent_loop(model, A_r, GAINS, spec.n_steps, latency, plant)
    np.testing.assert_allclose(th, yy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(u, uu, rtol=0, atol=1e-9)


def test_fractional_delay_lies_between_its_whole_neighbours():
    m = [batch.evaluate(batch.make_spec(1, 40.0, reversal=True, duration=5.0, latency="delay", delay=d),
                        GAINS)[0] for d in (0.0, 0.5, 1.0)]
    t0, th0, = batch.trace(batch.make_spec(1, 40.0, duration=1.0, latency="delay", delay=0.0), GAINS)[::2]
    _, th5 = batch.trace(batch.make_spec(1, 40.0, duration=1.0, latency="delay", delay=0.5), GAINS)[::2]
    _, th1 = batch.trace(batch.make_spec(1, 40.0, duration=1.0, latency="delay", delay=1.0), GAINS)[::2]
    assert th0[1] == th5[1] == th1[1]  # the first command is the same in all three
    assert min(th0[3], th1[3]) <= th5[3] <= max(th0[3], th1[3])
    assert all(np.isfinite(x).all() for x in m)


def reference_loop(model, A_r, gains, corrected):
    """The python-control loop of support/margins_reference.py at the holding point, from
    Table 1 and the cubic of eq. (10) solved here: u* the root in [-12, 12] V nearest 0
    whose slope k = r1 + 2 r2 u + 3 r3 u^2 is negative."""
    a1, a2, a3, r1, r2, r3 = TABLE1[model]
    if corrected:
        a3 = -(1.0 + a1 + a2)
    roots = np.polynomial.Polynomial([-(1 + a1 + a2 + a3) * A_r, r1, r2, r3]).roots()
    held = [(abs(u.real), u.real) for u in roots if abs(u.imag) < 1e-9 and abs(u.real) <= 12.0
            and r1 + 2 * r2 * u.real + 3 * r3 * u.real**2 < 0]
    u = min(held)[1]
    k = r1 + 2 * r2 * u + 3 * r3 * u * u
    return u, k, mr.loop((a1, a2, a3), k, gains)


@pytest.mark.parametrize("model,A_r,corrected", [(0, 30.0, False), (2, 50.0, True), (3, 20.0, False)])
def test_margins_agree_with_an_independent_python_control_loop(model, A_r, corrected):
    u_ref, k_ref, L = reference_loop(model, A_r, GAINS, corrected)
    u_star, k = margins.operating_point(model, A_r, corrected)
    assert (u_star, k) == pytest.approx((u_ref, k_ref), rel=1e-9)
    up, lo, dm = mr.margins(L)
    assert mr.stable(L) and np.isfinite(up) and np.isfinite(dm)
    m = margins.margins(model, A_r, GAINS[None], corrected)
    assert bool(m["stable"][0]) is True
    # the numpy grid (400 points, interpolated linearly) finds the crossovers to within
    # 0.1 % in gain and 0.8 % in delay on these points
    assert m["gm_up"][0] == pytest.approx(up, rel=5e-3)
    assert m["gm_lo"][0] == pytest.approx(lo, rel=5e-3) if lo > 0 else m["gm_lo"][0] == 0.0
    assert m["dm"][0] == pytest.approx(dm, rel=2e-2)
    gm_db, dm_ct, stable = margins.control_margins(model, A_r, GAINS, corrected)  # the reports' numbers
    assert stable is True and dm_ct == pytest.approx(dm, rel=1e-6)
    assert gm_db == pytest.approx(min(20 * np.log10(up), -20 * np.log10(lo) if lo > 0 else np.inf), abs=1e-4)
    # the margins bracket the closed loop's poles: 1 % inside a gain margin stable, 1 % past
    # it not; the whole samples of delay below the delay margin stable, the next one not
    for g in (up, lo) if lo > 0 else (up,):
        assert mr.stable(L * (0.99 if g > 1 else 1.01) * g) and not mr.stable(L * (1.01 if g > 1 else 0.99) * g)
    d = int(np.floor(dm / TS))
    assert mr.stable(mr.delayed(L, d)) and not mr.stable(mr.delayed(L, d + 1))


def test_infeasible_point_has_no_operating_point():
    assert margins.operating_point(4, 90.0, corrected=False) is None  # dV = 5 cannot hold 90 deg
    assert margins.operating_point(4, 90.0, corrected=True) is not None


def test_uncertainty_set_and_bound_report():
    names = [n for n, _ in robust.members(2)]
    assert len(names) == 14 and "gs/pub/own/ref2" in names and "jacobi/pub/own/ref2" in names
    assert "jacobi/pub/dist/ref2" in names and "gs/pub/dist/ref2" in names  # the force pulse
    assert len(robust.members(2, full=True)) == 28
    nbr = dict(robust.members(2))["jacobi/pub/nbr/ref1"]  # half way to the dV = 2 model
    assert nbr["plant_model"] == 1 and nbr["plant_w"] == 0.5
    assert robust.on_bounds([-3.0, -1.0, -0.1, 50.0])[0].startswith("P on its bound -3")
    assert robust.on_bounds([-1.0, -1.0, -0.1, 50.0]) == []


@pytest.mark.parametrize("inverse", [True, False])
def test_robust_tuning_end_to_end_writes_table_margins_and_bounds(tmp_path, inverse):
    from orchestration.studies.tuning import main as tune_main, table

    out, tab = tmp_path / "out", tmp_path / "t.txt"
    assert tune_main(["--out", str(out), "--table", str(tab), "--maxiter", "1", "--popsize", "5",
                      "--workers", "1", "--no-figures", "--inverse" if inverse else "--no-inverse"]) == 0
    g = table.read(tab)
    lo, hi = np.array(robust.bounds_list(inverse)).T
    assert np.all(g >= lo) and np.all(g <= hi)
    text = tab.read_text()
    assert "robust cost" in text and "anti-windup clamping" in text
    md = (out / "margins.md").read_text()
    assert md.count("\n| ") >= 46 and "Smallest over the feasible points" in md
    import json
    rep = json.loads((out / "tuning.json").read_text())
    assert rep["runs"]["robust"]["popsize"] == 5 and len(rep["runs"]["robust"]["points"]) == 45
