"""FlexibleJoint FMU (FMI 2 and 3) against the thesis equations written here
with scipy: trajectories, energy, antagonistic vs single, and bad inputs."""
import math

import numpy as np
import pytest

from support.flexjoint_reference import DEFAULTS, reference
from support.fmu_harness import DISCARD, ERROR, OK, fmu_path

H = 0.012
VERSIONS = [2, 3]
def run_fmu(open_fmu, version, n_steps, tau_of_step, inputs=("tau",), **params):
    f = open_fmu(fmu_path("FlexibleJoint", version))
    f.initialize(**params)
    names = ["q", "qd", "theta", "thetad", "tau_e"]
    rows = [[f.value(n) for n in names]]
    for k in range(n_steps):
        u = tau_of_step(k)
        for name, val in zip(inputs, np.atleast_1d(u) if len(inputs) > 1 else [u]):
            assert f.set(name, float(val)) == OK
        assert f.do_step(k * H, H) == OK, f.messages()
        rows.append([f.value(n) for n in names])
    return np.array(rows), f


def torque(k):
    return 8.0 * math.sin(1.7 * k * H) + (3.0 if k % 50 < 25 else -3.0)


@pytest.mark.parametrize("version", VERSIONS)
def test_trajectory_matches_scipy_of_the_thesis_equations(open_fmu, version):
    n = 250  # 3 s
    got, _ = run_fmu(open_fmu, version, n, torque, d_link=0.3, d_motor=0.05)
    want = reference(dict(DEFAULTS, d_link=0.3, d_motor=0.05), [0, 0, 0.1, 0, 0], torque, n)
    assert np.max(np.abs(got[:, [0, 2]] - want[:, [0, 2]])) < 1e-8  # angles, rad
    scale = np.max(np.abs(want), axis=0)
    assert np.all(np.max(np.abs(got - want), axis=0) < 1e-8 * np.maximum(scale, 1.0))
    assert np.ptp(want[:, 0] - want[:, 2]) > 0.1  # the deformation really moved


@pytest.mark.parametrize("version", VERSIONS)
def test_energy_is_conserved_without_input_gravity_and_damping(open_fmu, version):
    c = DEFAULTS["c"]
    x0 = dict(q0=0.2, qd0=1.5, theta0=-0.1, thetad0=-2.0, tau_e0=4.0)
    got, _ = run_fmu(open_fmu, version, 400, lambda k: 0.0, g=0.0, rtol=1e-13, atol=1e-15, **x0)
    phi0 = x0["q0"] - x0["theta0"]
    Kp = np.polynomial.Polynomial(c)
    tau_e = x0["tau_e0"] + Kp.integ(lbnd=phi0)  # tau_e(phi), tau_e(phi0) = tau_e0
    U = tau_e.integ(lbnd=phi0)                  # potential, U(phi0) = 0
    q, qd, th, thd, te = got.T
    energy = 0.5 * DEFAULTS["M"] * qd ** 2 + 0.5 * DEFAULTS["B"] * thd ** 2 + U(q - th)
    assert np.max(np.abs(te - tau_e(q - th))) < 1e-9 * np.max(np.abs(te))  # x5 stays tau_e(phi)
    assert np.ptp(energy) < 1e-9 * energy[0]
    assert np.ptp(q - th) > 0.2 and np.ptp(U(q - th)) > 0.1 * energy[0]  # energy really exchanged


@pytest.mark.parametrize("version", VERSIONS)
def test_antagonistic_with_identical_sides_is_single_with_summed_stiffness(open_fmu, version):
    n = 200
    tight = dict(rtol=1e-12, atol=1e-14)  # the two solve different systems: own step sequences
    single, fs = run_fmu(open_fmu, version, n, torque, **tight)
    half = dict(tight, B1=0.25, B2=0.25, K1_c0=15.0, K1_c2=1100.0, K2_c0=15.0, K2_c2=1100.0,
                theta1_0=0.1, theta2_0=0.1)
    anta, fa = run_fmu(open_fmu, version, n, lambda k: (torque(k) / 2, torque(k) / 2),
                       inputs=("tau1", "tau2"), mode="antagonistic", **half)
    assert np.all(np.max(np.abs(anta - single), axis=0) < 1e-10 * np.max(np.abs(single), axis=0))
    assert fa.value("K") == pytest.approx(fs.value("K"), rel=1e-9)
    assert fa.value("tau_e1") == pytest.approx(fa.value("tau_e2"), rel=1e-12)
    assert fa.value("theta2") == pytest.approx(fa.value("theta1"), rel=1e-12)


@pytest.mark.parametrize("version", VERSIONS)
def test_antagonistic_sides_differ_when_their_torques_differ(open_fmu, version):
    """Sanity that the two sides are really integrated separately."""
    anta, f = run_fmu(open_fmu, version, 100, lambda k: (2.0, -1.0), inputs=("tau1", "tau2"),
                      mode="antagonistic")
    assert abs(f.value("theta1") - f.value("theta2")) > 1e-3
    assert f.value("K") == pytest.approx(f.value("K1") + f.value("K2"), rel=1e-12)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_step_beyond_the_substep_limit_is_discarded_with_a_message(open_fmu, version):
    f = open_fmu(fmu_path("FlexibleJoint", version))
    f.initialize(max_substeps=3, rtol=1e-12, atol=1e-14)
    assert f.set("tau", 20.0) == OK
    assert f.do_step(0.0, H) == DISCARD
    msg = f.messages()[-1]
    assert "substep limit" in msg and "max_substeps = 3" in msg and "Raise max_substeps" in msg
    assert f.value("q") == 0.0 and f.value("theta") == 0.1  # state left at t


@pytest.mark.parametrize("version", VERSIONS)
def test_bad_values_are_refused_with_the_variable_named(open_fmu, version):
    f = open_fmu(fmu_path("FlexibleJoint", version))
    f.initialize()
    assert f.set("tau", float("nan")) == ERROR
    assert any("'tau'" in m for m in f.messages())
    g = open_fmu(fmu_path("FlexibleJoint", version))
    assert g.set("K_c0", -50.0) == OK
    assert g.enter_init() == OK
    assert g.exit_init() == ERROR
    assert any("total stiffness K = -28" in m and "K > 0" in m for m in g.messages())
