"""AdaptiveController FMU (FMI 2 and 3), in closed loop with FlexibleJoint and
Signals coupled here through fmpy: the law against the linear error dynamics,
estimator convergence, and bad inputs."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from support.fmu_harness import DISCARD, ERROR, OK, fmu_path

H = 0.012
MEAS = ["q", "qd", "theta", "thetad", "tau_e"]
YD = ["yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"]
M, B, MGL = 5.0575, 0.5, 7.0 * 9.81 * 0.85
# the thesis-like trajectory (README.md of AdaptiveController): phi covers -0.35..0.33 rad
TRAJ = dict(traj_kind="ramped_sine", traj_amplitude=1.2, traj_period=4.0, traj_ramp=2.0)


# the thesis's method (the FMU's defaults are the sampled-data design with the polynomial
# estimator; README.md): the law and estimator these tests check against the thesis
THESIS = dict(estimator="scalar", law="normalized", sampling="continuous", estimator_input="held")


def closed_loop(open_fmu, version, T=5.0, h=H, ctrl=None, plant=None, signals=None, yd_zero=False):
    plant_f = open_fmu(fmu_path("FlexibleJoint", version), instance_name="plant")
    ctrl_f = open_fmu(fmu_path("AdaptiveController", version), instance_name="controller")
    plant_f.initialize(**(plant or {}))
    ctrl_f.initialize(**dict(THESIS, **(ctrl or {})))
    sig_f = None
    if not yd_zero:
        sig_f = open_fmu(fmu_path("Signals", version), instance_name="signals")
        sig_f.initialize(**dict(TRAJ, **(signals or {})))
    rec = {k: [] for k in ["t", "phi", "K", "K_hat", "e", "tau", "c0_hat", "c1_hat", "c2_hat"]}
    n = int(round(T / h))
    for k in range(n + 1):
        t = k * h
        for name in MEAS:
            assert ctrl_f.set(name, plant_f.value(name)) == OK
        for name in YD:
            assert ctrl_f.set(name, sig_f.value(name) if sig_f else 0.0) == OK
        rec["t"].append(t)
        for name in ["phi", "K"]:
            rec[name].append(plant_f.value(name))
        for name in ["K_hat", "e", "tau", "c0_hat", "c1_hat", "c2_hat"]:
            rec[name].append(ctrl_f.value(name))
        if k == n:
            break
        assert plant_f.set("tau", rec["tau"][-1]) == OK
        for f in (plant_f, ctrl_f) + ((sig_f,) if sig_f else ()):
            assert f.do_step(t, h) == OK, f.messages()
    return {k: np.array(v) for k, v in rec.items()}


def hurwitz(poles):
    return np.poly(-np.asarray(poles, float))[1:]  # a1..a4 of prod (s + p_i)


@pytest.mark.parametrize("version", [2, 3])
def test_error_decays_with_the_chosen_poles_when_K_is_known(open_fmu, version):
    poles = (8.0, 10.0, 12.0, 15.0)
    q0, theta0, K = 0.05, 0.1, 30.0
    h = 0.0005  # fine sampling: the held law is then close to the continuous one
    r = closed_loop(open_fmu, version, T=1.2, h=h, yd_zero=True,
                    ctrl=dict(gamma=0.0, K_hat0=K, **{f"pole{i+1}": p for i, p in enumerate(poles)}),
                    plant=dict(K_c2=0.0, q0=q0, theta0=theta0))
    a = hurwitz(poles)
    # e(0..3) from the initial state: e = q, e' = qd, e'' = -(mgL sin q + tau_e)/M, e''' = ...
    e0 = [q0, 0.0, -MGL * math.sin(q0) / M, 0.0]
    A = np.vstack([np.eye(4)[1:], -a[::-1]])
    lin = solve_ivp(lambda t, x: A @ x, (0, r["t"][-1]), e0, t_eval=r["t"], rtol=1e-11, atol=1e-14)
    err = np.abs(r["e"] - lin.y[0])
    assert np.max(err) < 0.01 * q0, np.max(err)
    assert abs(r["e"][-1]) < 0.05 * q0  # it did decay
    # other poles would give a visibly different error: the check can tell them apart
    slower = hurwitz((6.0, 10.0, 12.0, 15.0))
    A2 = np.vstack([np.eye(4)[1:], -slower[::-1]])
    lin2 = solve_ivp(lambda t, x: A2 @ x, (0, r["t"][-1]), e0, t_eval=r["t"], rtol=1e-11)
    assert np.max(np.abs(r["e"] - lin2.y[0])) > 0.05 * q0


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("mode", [dict(), dict(estimator="polynomial", law="least_squares")],
                         ids=["scalar-normalized", "polynomial-least-squares"])
def test_K_hat_converges_to_a_constant_true_stiffness(open_fmu, version, mode):
    r = closed_loop(open_fmu, version, ctrl=dict(K_hat0=30.0, **mode),
                    plant=dict(K_c0=60.0, K_c2=0.0))
    late = r["t"] > 3.0
    assert np.max(np.abs(r["K_hat"][late] - 60.0)) < 0.6, r["K_hat"][late]
    assert np.max(np.abs(r["e"][late])) < 1e-4
    if mode:
        assert abs(r["c0_hat"][-1] - 60.0) < 0.6 and abs(r["c2_hat"][-1]) < 6.0


def test_polynomial_mode_identifies_the_thesis_stiffness_at_12_ms(open_fmu):
    r = closed_loop(open_fmu, 2, ctrl=dict(estimator="polynomial", law="least_squares"))
    assert r["phi"].min() < -0.34 and r["phi"].max() > 0.32
    assert r["c0_hat"][-1] == pytest.approx(30.0, rel=0.05)
    assert r["c2_hat"][-1] == pytest.approx(2200.0, rel=0.05)
    assert abs(r["c1_hat"][-1]) < 0.05 * 2200.0 * 0.35


def test_the_law_as_printed_does_not_learn_the_stiffness(open_fmu):
    """Raw tracking error and regressor (the thesis's printed update): K_hat stays
    far from a constant true K where the augmented error converges (test above)."""
    r = closed_loop(open_fmu, 2, ctrl=dict(K_hat0=30.0, error_signal="tracking"),
                    plant=dict(K_c0=60.0, K_c2=0.0))
    assert np.max(np.abs(r["K_hat"][r["t"] > 3.0] - 60.0)) > 10.0


@pytest.mark.parametrize("version", [2, 3])
def test_nan_measurement_is_refused(open_fmu, version):
    f = open_fmu(fmu_path("AdaptiveController", version))
    f.initialize()
    assert f.set("tau_e", float("nan")) == ERROR
    assert any("'tau_e'" in m and "finite" in m for m in f.messages())


@pytest.mark.parametrize("version", [2, 3])
def test_estimator_step_beyond_its_limit_is_discarded_with_a_message(open_fmu, version):
    f = open_fmu(fmu_path("AdaptiveController", version))
    f.initialize(max_substeps=2, **THESIS)
    for name, value in zip(MEAS + YD, [0.02, 0.1, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]):
        assert f.set(name, value) == OK
    assert f.do_step(0.0, H) == DISCARD
    msg = f.messages()[-1]
    assert "estimator step" in msg and "max_substeps = 2" in msg and "lower gamma" in msg


@pytest.mark.parametrize("version", [2, 3])
def test_K_hat_below_the_floor_is_refused_at_start(open_fmu, version):
    f = open_fmu(fmu_path("AdaptiveController", version))
    assert f.set("K_hat0", 0.5) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any("'K_hat0' = 0.5" in m and "K_min" in m for m in f.messages())
