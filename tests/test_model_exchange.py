"""Our plants as Model Exchange FMUs (the same .fmu files as the co-simulation
ones), FMI 2 and 3, simulated by fmpy's own ME loop with CVODE: against
independent implementations of the equations (tests/support) and against the
co-simulation FMU under the same held inputs."""
import math

import control
import numpy as np
import pytest

from support import avsa_rig_reference as rr
from support.avsa_reference import DEG2RAD, EQ5, Hammerstein, effective_input, voltages
from support.flexjoint_reference import DEFAULTS, H, reference
from support.me_sim import simulate

FMI = [2, 3]
FJ_STATES = ["q", "qd", "theta", "thetad", "tau_e"]


def torque(k):
    return 8.0 * math.sin(1.7 * k * H) + (3.0 if k % 50 < 25 else -3.0)


def worst(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


@pytest.mark.parametrize("fmi", FMI)
def test_flexible_joint_me_matches_scipy_and_the_cs_fmu(fmi):
    """The thesis's single joint under a held torque sequence, 1.2 s."""
    n = 100
    taus = [torque(k) for k in range(n)]
    me = simulate("FlexibleJoint", fmi, "ModelExchange", H, {"tau": taus}, FJ_STATES)
    cs = simulate("FlexibleJoint", fmi, "CoSimulation", H, {"tau": taus}, FJ_STATES)
    want = reference(DEFAULTS, [0, 0, 0.1, 0, 0], lambda k: taus[k], n)
    assert np.ptp(want[:, 0] - want[:, 2]) > 0.1  # the deformation really moved
    for i, name in enumerate(FJ_STATES):
        scale = max(np.ptp(want[:, i]), 1.0)
        assert worst(me[name], want[:, i]) < 1e-7 * scale, name
    assert worst(me["q"], want[:, 0]) < 1e-8  # rad (measured 2.9e-10)
    assert worst(me["q"], cs["q"]) < 1e-8
    assert worst(me["theta"], cs["theta"]) < 1e-8


@pytest.mark.parametrize("fmi", FMI)
def test_flexible_joint_antagonistic_me_matches_the_cs_fmu(fmi):
    n = 60
    tau1 = [torque(k) for k in range(n)]
    tau2 = [-0.5 * torque(k + 7) for k in range(n)]
    names = ["q", "theta1", "theta2", "tau_e1", "tau_e2"]
    args = ("FlexibleJoint", fmi)
    kw = dict(params={"mode": "antagonistic"})
    me = simulate(*args, "ModelExchange", H, {"tau1": tau1, "tau2": tau2}, names, **kw)
    cs = simulate(*args, "CoSimulation", H, {"tau1": tau1, "tau2": tau2}, names, **kw)
    assert np.ptp(cs["theta1"] - cs["theta2"]) > 1e-3  # the two sides differ
    for name in names:
        assert worst(me[name], cs[name]) < 1e-7 * max(np.ptp(cs[name]), 1.0), name


# ---- AVSAPlant -------------------------------------------------------------------

TS = 0.012
RIG_OUTPUTS = ["theta", "current1", "current2", "motor_angle1", "motor_angle2", "tendon_force1",
               "tendon_force2", "limit_cw", "limit_ccw"]


def rig_reference(V1, V2, theta_limit):
    rig = rr.Rig(rr.RigParams(theta_lim=theta_limit))
    rows = [rig.outputs()]
    for a, b in zip(V1, V2):
        rig.step(rr.common_voltages(a, b), 0.0, TS)
        rows.append(rig.outputs())
    return {o: np.array([r[o] for r in rows], float) for o in RIG_OUTPUTS}


@pytest.mark.parametrize("fmi", FMI)
def test_avsa_physical_me_matches_the_rig_reference_and_the_cs_fmu(fmi):
    """Motor 1 leads, then motor 2, then both below breakaway (stuck); with the stops at
    +-0.05 rad here the link runs into the CCW stop, then into the CW one, pressing
    each limit switch (which cuts the voltage driving further)."""
    V1 = [9.0] * 8 + [0.0] * 8 + [2.0] * 8
    V2 = [2.0] * 8 + [8.0] * 8 + [2.0] * 8
    params = {"model": "physical", "theta_limit": 0.05}
    cols = {"V1": V1, "V2": V2}
    me = simulate("AVSAPlant", fmi, "ModelExchange", TS, cols, RIG_OUTPUTS, params)
    cs = simulate("AVSAPlant", fmi, "CoSimulation", TS, cols, RIG_OUTPUTS, params)
    want = rig_reference(V1, V2, 0.05)
    assert want["limit_ccw"].any() and want["limit_cw"].any()
    for name in ("limit_cw", "limit_ccw"):
        assert np.array_equal(me[name], want[name]), name
    for name in RIG_OUTPUTS[:-2]:
        scale = max(np.ptp(want[name]), 1.0)
        assert worst(me[name], want[name]) < 1e-6 * scale, name
        assert worst(me[name], cs[name]) < 1e-6 * scale, name
    assert worst(me["theta"], want["theta"]) < 1e-7  # rad


def held_voltages(u, dV):
    pairs = [voltages(float(a), float(b)) for a, b in zip(u, dV)]
    return {"V1": [p[0] for p in pairs], "V2": [p[1] for p in pairs]}


@pytest.mark.parametrize("fmi", FMI)
def test_avsa_hammerstein_me_samples_exactly_as_eq10_and_the_cs_fmu(fmi):
    """Time events every 12 ms: eq. (10) on the input sampled at the sample before,
    bit for bit, with the schedule blending between dV levels."""
    rng = np.random.default_rng(3)
    n = 150
    cols = held_voltages(np.repeat(rng.uniform(-10, 10, n // 10), 10),
                         np.repeat(rng.uniform(1, 5, n // 15), 15))
    me = simulate("AVSAPlant", fmi, "ModelExchange", TS, cols, ["theta"], {"model": "hammerstein"})
    cs = simulate("AVSAPlant", fmi, "CoSimulation", TS, cols, ["theta"], {"model": "hammerstein"})
    ref = Hammerstein()
    want = [ref.theta(math.pi / 2)]
    for a, b in zip(cols["V1"], cols["V2"]):
        ref.step(*effective_input(a, b))
        want.append(ref.theta(math.pi / 2))
    assert np.ptp(want) > 0.3
    assert np.array_equal(me["theta"], want)
    assert np.array_equal(me["theta"], cs["theta"])


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("i", [1, 5])
def test_avsa_linear_me_matches_python_control(fmi, i):
    """eq. (5) G_i without stops, against python-control's zero-order-hold response."""
    rng = np.random.default_rng(10 + i)
    n = 60
    u = np.repeat(rng.uniform(-10, 10, n // 6), 6)
    cols = held_voltages(u, [float(i)] * n)
    me = simulate("AVSAPlant", fmi, "ModelExchange", TS, cols, ["theta"],
                  {"model": "linear", "theta_limit": 1e6})
    sysd = control.c2d(control.tf(*EQ5[i - 1]), TS, "zoh")
    want = control.forced_response(sysd, T=np.arange(n + 1) * TS, U=np.r_[u, 0.0]).outputs
    assert np.ptp(want) > 5.0  # degrees
    assert worst(me["theta"], want * DEG2RAD) < 1e-7  # rad


@pytest.mark.parametrize("fmi", FMI)
def test_avsa_linear_me_rests_on_the_stop_and_leaves_it_as_the_cs_fmu(fmi):
    """Driven into the CW stop, held there, pulled out past the middle, pushed back."""
    u = [-8.0] * 200 + [8.0] * 100 + [-3.0] * 60
    cols = held_voltages(u, [3.0] * len(u))
    outs = ["theta", "at_limit"]
    me = simulate("AVSAPlant", fmi, "ModelExchange", TS, cols, outs, {"model": "linear"})
    cs = simulate("AVSAPlant", fmi, "CoSimulation", TS, cols, outs, {"model": "linear"})
    assert 20 < cs["at_limit"].sum() < 100 and cs["theta"].min() < -0.3  # on it, then off
    assert np.array_equal(me["at_limit"], cs["at_limit"])
    assert worst(me["theta"], cs["theta"]) < 1e-6  # rad
