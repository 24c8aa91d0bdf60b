"""AVSAPlant model = physical against an independent numpy/scipy implementation of the
same equations (tests/support/avsa_rig_reference.py), FMI 2 and 3, and the behaviour the paper
reports of its rig: worm gears hold the link, the dead zone, same dV same stiffness at
any position, stiffness 5..50 N.m/rad, stops with limit switches, the encoder."""
import math

import numpy as np
import pytest

from support.avsa_plant_fmu import make_plant  # noqa: F401 (fixture)
from support.avsa_rig_reference import Rig, common_voltages, split

FMIS = [2, 3]
TS = 0.012


def physical(make_plant, fmi, **params):
    return make_plant(fmi, params={"model": "physical", **params})


def drive(plant, u_seq, dV_seq, F_seq, h=TS):
    out = []
    for u, dV, F in zip(u_seq, dV_seq, F_seq):
        V1, V2 = split(u, dV)
        plant.set(V1=V1, V2=V2, F_dist=F)
        plant.step(h)
        out.append([plant.get(n) for n in ("theta", "tendon_force1", "tendon_force2", "stiffness")])
    return np.array(out)


def random_inputs(seed, n):
    rng = np.random.default_rng(seed)
    hold = 12  # 144 ms per level
    u = np.repeat(rng.uniform(-11, 11, n // hold + 1), hold)[:n]
    dV = np.repeat(rng.uniform(0.5, 5.5, n // (3 * hold) + 1), 3 * hold)[:n]
    F = np.where((np.arange(n) // 40) % 4 == 3, 8.0, 0.0)
    return u, dV, F


@pytest.mark.parametrize("fmi", FMIS)
def test_matches_scipy_reference(make_plant, fmi):
    n = 200  # 2.4 s: motion, stiffness changes, dead zone, disturbance pulses
    u, dV, F = random_inputs(7, n)
    plant = physical(make_plant, fmi)
    got = drive(plant, u, dV, F)
    rig = Rig()
    want = []
    for uk, dk, Fk in zip(u, dV, F):
        rig.step(common_voltages(*split(uk, dk)), Fk, TS)
        o = rig.outputs()
        want.append([o["theta"], o["tendon_force1"], o["tendon_force2"], o["stiffness"]])
    want = np.array(want)
    assert np.ptp(want[:, 0]) > 0.5, "the test input should move the link"
    np.testing.assert_allclose(got[:, 0], want[:, 0], atol=1e-6)
    np.testing.assert_allclose(got[:, 1:3], want[:, 1:3], atol=1e-4)
    np.testing.assert_allclose(got[:, 3], want[:, 3], atol=1e-5)


@pytest.mark.parametrize("fmi", FMIS)
def test_stop_and_limit_switch_match_reference(make_plant, fmi):
    n = 120
    u, dV, F = np.full(n, -11.0), np.full(n, 2.0), np.zeros(n)
    plant = physical(make_plant, fmi)
    got = drive(plant, u, dV, F)
    rig = Rig()
    for uk, dk in zip(u, dV):
        rig.step(common_voltages(*split(uk, dk)), 0.0, TS)
    assert plant.get("at_limit")
    th = plant.get("theta")
    assert math.pi / 2 <= th < math.pi / 2 + math.radians(2), "rests on the CW stop"
    assert abs(th - rig.outputs()["theta"]) < 1e-6
    # the switch cut motor 2's power: its current decays to ~0
    assert abs(plant.get("current2")) < 0.05 and abs(got[-1, 0] - got[-20, 0]) < 1e-4
    # the opposite direction is not cut: the link leaves the stop
    drive(plant, np.full(40, 11.0), np.full(40, 2.0), np.zeros(40))
    assert plant.get("theta") < math.radians(60)


@pytest.mark.parametrize("fmi", FMIS)
def test_result_independent_of_step_size(make_plant, fmi):
    u, dV, F = random_inputs(3, 96)
    a = drive(physical(make_plant, fmi), u, dV, F)
    # the same inputs held over 24 ms steps (pairs of equal 12 ms inputs)
    u2, d2, F2 = u.reshape(-1, 2), dV.reshape(-1, 2), F.reshape(-1, 2)
    keep = (u2[:, 0] == u2[:, 1]) & (d2[:, 0] == d2[:, 1]) & (F2[:, 0] == F2[:, 1])
    assert keep.all(), "inputs change on even samples only"
    b = drive(physical(make_plant, fmi), u2[:, 0], d2[:, 0], F2[:, 0], h=2 * TS)
    np.testing.assert_allclose(b[:, 0], a[1::2, 0], atol=1e-7)


@pytest.mark.parametrize("fmi", FMIS)
def test_worm_gears_hold_the_link_and_springs_deflect(make_plant, fmi):
    plant = physical(make_plant, fmi)
    drive(plant, np.full(10, 0.0), np.full(10, 0.0), np.zeros(10))
    assert abs(plant.get("theta")) < 1e-9, "0 V: nothing moves"
    S = plant.get("stiffness")
    # a 1.5 N tip force (~1.6 deg) deflects the held link by r F / S (small-signal, after
    # the ring-down)
    drive(plant, np.zeros(150), np.zeros(150), np.full(150, 1.5))
    th = plant.get("theta")
    assert th == pytest.approx(0.09175 * 1.5 / S, rel=0.02)
    assert plant.get("motor_angle1") == 0.0 and plant.get("motor_angle2") == 0.0
    assert -plant.get("link_torque") == pytest.approx(0.09175 * 1.5, rel=1e-3)


@pytest.mark.parametrize("fmi", FMIS)
def test_dead_zone(make_plant, fmi):
    # tension settled at dV = 2 V: the trailing motor gets |u| - 2 V and pays out only above
    # its breakaway (2.3 / 2.57 V); the leader, held by the tendon the trailer does not pay
    # out, needs as much: no motion for |u| below about dV + 2.3..2.6 V
    plant = physical(make_plant, fmi)
    settle_stiffness(plant, 2.0, 1)
    for u in (1.0, 3.0, 3.8, -3.8, 0.5):
        th = plant.get("theta")
        drive(plant, np.full(60, u), np.full(60, 2.0), np.zeros(60))
        assert abs(plant.get("theta") - th) < math.radians(0.3), u
    drive(plant, np.full(60, 6.0), np.full(60, 2.0), np.zeros(60))
    assert plant.get("theta") - th < -math.radians(30), "u > 0 turns the link CCW (negative)"


def settle_stiffness(plant, dV, direction, legs=10, end=0.0):
    """Drive the link back and forth at dV so the tendon tension settles, end the last leg
    in `direction` (+1 CCW motion, -1 CW), then hold it."""
    u = dV + 5.0
    for k in range(legs):
        sgn = direction if k % 2 == 0 else -direction
        drive(plant, np.full(25, sgn * u), np.full(25, dV), np.zeros(25))
    drive(plant, np.full(25, direction * u), np.full(25, dV), np.zeros(25))
    drive(plant, np.zeros(25), np.zeros(25), np.zeros(25))
    return plant.get("stiffness")


@pytest.mark.parametrize("fmi", [2])
def test_same_dV_same_stiffness_at_any_position(make_plant, fmi):
    for dV, direction in ((2.0, 1), (4.0, -1)):
        values = []
        for theta0 in (-40.0, 0.0, 40.0):
            plant = physical(make_plant, fmi, theta0=math.radians(theta0))
            values.append(settle_stiffness(plant, dV, direction))
        assert np.ptp(values) < 0.03 * np.mean(values), (dV, values)


@pytest.mark.parametrize("fmi", [2])
def test_stiffness_range(make_plant, fmi):
    lo = settle_stiffness(physical(make_plant, fmi), 1.0, 1)
    hi = settle_stiffness(physical(make_plant, fmi), 5.5, 1)
    assert 5.0 <= lo <= 12.0 and 45.0 <= hi <= 60.0, (lo, hi)


@pytest.mark.parametrize("fmi", FMIS)
def test_encoder_quantization(make_plant, fmi):
    plant = physical(make_plant, fmi)
    q = 2 * math.pi / 1024
    for F in (1.0, 2.5, -3.0):
        drive(plant, np.zeros(30), np.zeros(30), np.full(30, F))
        th, tm = plant.get("theta"), plant.get("theta_measured")
        assert tm == pytest.approx(q * math.floor(th / q), abs=1e-12)
        assert 0.0 <= th - tm < q


@pytest.mark.parametrize("fmi", FMIS)
def test_bad_physical_parameter_is_refused(make_plant, fmi):
    plant = make_plant(fmi, params={"model": "physical", "J_link": 0.0}, initialize=False)
    status = plant.fmu.exit_init()
    assert status >= 3 and any("J_link" in m for m in plant.fmu.messages())


@pytest.mark.parametrize("fmi", FMIS)
def test_co_simulation_reads_the_states_and_derivatives_of_the_step_it_is_at(make_plant, fmi):
    """The states and derivatives (the Model Exchange variables, locals in co-simulation) are
    computed when they are read, not with every step: read every third step, they are those of
    the independent reference at that step, and the link angle's derivative is its speed."""
    n = 60
    u, dV, F = random_inputs(3, n)
    plant = physical(make_plant, fmi)
    rig = Rig()
    read = 0
    for k, (uk, dk, Fk) in enumerate(zip(u, dV, F)):
        V1, V2 = split(uk, dk)
        plant.set(V1=V1, V2=V2, F_dist=Fk)
        plant.step(TS)
        rig.step(common_voltages(V1, V2), Fk, TS)
        if k % 3 == 2:
            theta, omega, der = (plant.get(v) for v in ("rig_theta", "rig_omega", "der_rig_theta"))
            assert theta == pytest.approx(rig.x[6], abs=1e-6), k
            assert omega == pytest.approx(rig.x[7], abs=1e-3 * max(1.0, abs(rig.x[7]))), k
            assert der == omega, k
            read += 1
    assert read == n // 3 and abs(rig.x[6]) > 0.1, "the input should move the link"
