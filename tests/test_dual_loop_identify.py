"""The DualLoopController's identification and tuning (orchestration/studies/identify/motors.py,
loops.py, orchestration/studies/tuning/dual_loop.py): exact on data made by independent
code, the motors' constants on the physical virtual rig, the gains' margins by
python-control's own margin function."""
import math

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from orchestration.studies.identify import loops, motors
from orchestration.studies.tuning import dual_loop

K_MAP = (5.06, 16.06, 30.28)


def test_motor_fit_is_exact_on_a_friction_law():
    kv, B_pay, B0, G = 1.7, (2.5, 2.2), (3.0, 2.8), (0.09, 0.07)
    rng = np.random.default_rng(1)
    pulses = []
    for motor in (0, 1):
        for winding in (True, False):
            for V in np.arange(2.0, 12.0):
                S = float(rng.uniform(5, 50))
                B = B0[motor] + G[motor] * S if winding else B_pay[motor]
                pulses.append(motors.Pulse(motor, winding, V, max(V - B, 0.0) / kv, S))
    f = motors.fit(pulses)
    assert f.kv == pytest.approx(kv, rel=1e-9)
    np.testing.assert_allclose(f.B_pay, B_pay, rtol=1e-9)
    np.testing.assert_allclose(f.B_wind0, B0, rtol=1e-9)
    np.testing.assert_allclose(f.G_wind, G, rtol=1e-7)


def test_motor_constants_on_the_rig(tmp_path):
    f = motors.fit(motors.experiment(K_MAP, tmp_path))
    # the rig's (AVSAPlant README): speed past breakaway per volt 1 / (k_t + b_m R_a / k_t)
    assert f.kv == pytest.approx(1.6 + 0.05 * 0.8 / 1.6, rel=0.03)
    np.testing.assert_allclose(f.B_pay, (2.57, 2.3), rtol=0.05)
    np.testing.assert_allclose(f.B_wind0, (3.1, 2.83), rtol=0.08)
    assert all(g > 0 for g in f.G_wind), "winding gets harder with the tension"


def test_loop_fit_recovers_an_integrator_with_lag():
    a, b1, b2 = 0.3, 0.006, 0.004
    rng = np.random.default_rng(2)
    u = np.repeat(rng.choice([-1.0, -0.4, 0.4, 1.0], 60), 12)
    # y(k) = y(k-1) + a (y(k-1) - y(k-2)) + b1 u(k-1) + b2 u(k-2), by scipy's lfilter
    y = lfilter([0.0, b1, b2], np.polymul([1.0, -1.0], [1.0, -a]), u)
    recs = [loops.LoopRecord(u[:360], y[:360]), loops.LoopRecord(u[360:], y[360:])]
    m = loops.fit(recs)
    assert (m.a, m.b1, m.b2) == pytest.approx((a, b1, b2), rel=1e-8)
    assert loops.validation_error(m, recs[1]) < 1e-8


def test_tuned_gains_keep_the_margins():
    model = {"a": -0.067, "b1": 0.00425, "b2": 0.00842}
    K, dm, gm, dm1, gm1 = dual_loop.tune_loop(model)
    G = dual_loop.loop_tf(model)
    gm_c, pm_c, wg, wp = control.margin(K * G)
    assert math.radians(pm_c) / wp >= 0.036 - 1e-4 and 20 * math.log10(gm_c) >= 6.0
    z1 = control.tf([1.0], [1.0, 0.0], 0.012)
    _, pm1, _, wp1 = control.margin(K * G * z1)
    assert math.radians(pm1) / wp1 >= 0.024 - 1e-4
    # the next grid gain breaks a condition: K is the largest
    (dmn, gmn), (dm1n, gm1n) = dual_loop.check(K + 0.5, G)
    assert dmn < 0.036 or gmn < 6.0 or dm1n < 0.024 or gm1n <= 0.0
