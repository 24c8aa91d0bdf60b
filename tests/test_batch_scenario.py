"""The batch evaluator's scenario mode (a given reference, stiffness and external
torque per sample; the plant's model follows the dV it receives) against a numpy
loop of eq. 4, eq. 10 and eq. 23 written from the equations, and against the
master running the FMUs; the oracle's table layouts."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from support.pid_reference import DEG, TS, eq4, pid_lfilter
from orchestration.studies.tuning import batch, oracle, robust
from test_tuning import TABLE1

GAINS = np.array([-0.5, -4.0, -0.02, 60.0])


def numpy_scenario(r, S, tau, theta0, gains, latency):
    """theta (measured, deg) of the loop: dV = eq. 4 on the branch of sign(r); u = eq. 23
    clamped to 12 V, no anti-windup ('jacobi': the PID answers e(k-1)); the plant blends
    the eq. 10 models around the dV it receives; the springs add tau / S_held (S_held from the applied dV,
    on the branch of the model's position, at least 5 N.m/rad; 5 before the first sample)."""
    n = len(r)
    y = np.full(n + 3, theta0)  # y[k + 2] = the model's output at sample k
    e, th = np.zeros(n), np.zeros(n)
    S_held = 5.0
    for k in range(n):
        kf = k - 1 if latency == "jacobi" and k else k
        th[k] = y[k + 2] + tau[kf] / max(S_held, 5.0) * DEG
        e[k] = r[k] - th[k]
        dv_k = float(np.clip(eq4(S[k], r[k] > 0), 0.0, 12.0))
        if latency == "jacobi":
            seq = np.append(e[:k], e[k - 1]) if k else e[:1]
            dv_k = float(np.clip(eq4(S[k - 1] if k else S[0], (r[k - 1] if k else r[0]) > 0), 0.0, 12.0))
        else:
            seq = e[:k + 1]
        u = float(np.clip(pid_lfilter(gains, seq)[-1], -12.0, 12.0))
        x = min(max(dv_k, 1.0), 5.0)
        lo = min(int(math.floor(x)) - 1, 3)
        w = x - (lo + 1)
        out = 0.0
        for m, wm in ((lo, 1.0 - w), (lo + 1, w)):
            a1, a2, a3, r1, r2, r3 = TABLE1[m]
            out += wm * (-a1 * y[k + 2] - a2 * y[k + 1] - a3 * y[k] + r1 * u + r2 * u**2 + r3 * u**3)
        y[k + 3] = out
        cw = out > 0.0
        S_held = brentq(lambda s: eq4(s, cw) - dv_k, -50.0, 200.0, xtol=1e-14)
    return th


@pytest.mark.parametrize("latency", ["none", "jacobi"])
def test_scenario_mode_matches_a_numpy_loop(latency):
    n = 600
    t = np.arange(n) * TS
    r = 20.0 + 8.0 * np.sin(2 * np.pi * t / 3.0) - 40.0 * (t > 4.0)
    S = np.where(t < 2.0, 12.0, 35.0) + 5.0 * (t > 5.0)  # steps, across model boundaries
    tau = 0.09175 * 12.0 * ((t > 1.0) & (t < 1.4) | (t > 6.0) & (t < 6.4))
    spec = batch.make_scenario_spec(r, S, tau, theta0=20.0, latency=latency, anti_windup="none")
    _, rr, th, _ = batch.trace(spec, GAINS)
    np.testing.assert_array_equal(rr, r)
    expect = numpy_scenario(r, S, tau, 20.0, GAINS, latency)
    assert np.ptp(expect) > 30.0 and np.abs(np.diff(expect)).max() < 10.0  # it moved, without a stop
    np.testing.assert_allclose(th, expect, rtol=0, atol=1e-8)


def test_constant_table_equals_the_gain_set():
    spec = batch.make_spec(2, 40.0, reversal=True, duration=3.0, latency="jacobi")
    g = np.array([GAINS, GAINS * [1.5, 0.5, 1.0, 1.0]])
    np.testing.assert_array_equal(batch.evaluate_tables(spec, np.tile(g[:, None, None, :], (1, 5, 9, 1))),
                                  batch.evaluate(spec, g))


@pytest.mark.parametrize("loop", ["gauss-seidel", "jacobi", "latency"])
def test_scenario_mode_reproduces_the_master_with_the_shipped_table(loop):
    """5.5 (stiffness steps, force pulses): the master on the three FMUs and the batch
    evaluator with the shipped table give the same link positions."""
    import orchestration as co
    from orchestration.studies.reproduce import robustness as R
    from orchestration.studies.tuning import table

    res = co.run(R.loop_config(R.CONFIGS / "paper_5_5_gaham.toml", loop), out=False)
    spec = oracle.scenario_specs(5, (loop,))[loop]
    _, _, th, _ = batch.trace_table(spec, table.read(R.TABLE))
    np.testing.assert_allclose(th, np.asarray(res["plant.theta"]) * DEG, rtol=0, atol=1e-8)


def test_oracle_table_layouts():
    x = np.arange(40.0)[None]
    t = oracle.tables(x, "per_dv2", (40, 50))[0]
    assert t.shape == (5, 9, 4)
    np.testing.assert_array_equal(t[1, :3], np.tile(x[0, 24:28], (3, 1)))  # A_r 10..30: below 40
    np.testing.assert_array_equal(t[1, 3:], np.tile(x[0, 4:8], (6, 1)))
    np.testing.assert_array_equal(oracle.tables(x[:, :4], "single")[0], np.tile(x[0, :4], (5, 9, 1)))


def test_disturbance_member_pulses_mid_plateau():
    spec = robust.disturbance_spec(0, 30.0, "clamping", 5.0, None)
    tau = np.ctypeslib.as_array(spec.scen_tau, (spec.n_steps,))
    on = np.nonzero(tau)[0] * TS
    assert np.allclose(tau[tau != 0], 0.09175 * 12.0)
    starts = on[np.r_[True, np.diff(on) > 1.5 * TS]]
    np.testing.assert_allclose(starts, [2.5, 2.5 + spec.n_steps // 2 * TS], atol=TS)
    assert len(on) == 2 * round(0.4 / TS)
