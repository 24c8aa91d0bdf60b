"""AVSAPlant model = physical, input_mode = drivers (the motor drivers' signed voltages) and
the rig's sensors (motor encoders, limit switches) against the independent numpy/scipy rig
of tests/support/avsa_rig_reference.py, FMI 2 and 3."""
import math

import numpy as np
import pytest

from support.avsa_plant_fmu import make_plant  # noqa: F401 (fixture)
from support.avsa_rig_reference import Rig, driver_voltages, encoder
from support.fmu_harness import WARNING

FMIS = [2, 3]
TS = 0.012
COUNT = 2 * math.pi / 1024
NAMES = ("theta", "tendon_force1", "tendon_force2", "stiffness", "motor_angle1",
         "motor_angle2")


def drivers(make_plant, fmi, **params):
    return make_plant(fmi, params={"model": "physical", "input_mode": "drivers", **params})


def run(plant, d1, d2, F=None, rig=None):
    """Drive both (plant and, if given, the reference) with the same commands; rows of
    NAMES plus the motor encoders for each."""
    F = np.zeros(len(d1)) if F is None else F
    got, want = [], []
    for a, b, f in zip(d1, d2, F):
        plant.set(drive1=a, drive2=b, F_dist=f)
        plant.step(TS)
        got.append([plant.get(n) for n in NAMES + ("motor_encoder1", "motor_encoder2")])
        if rig is not None:
            rig.step(driver_voltages(a, b), f, TS)
            o = rig.outputs()
            want.append([o[n] for n in NAMES])
    return np.array(got), np.array(want)


def random_commands(seed, n):
    """Common mode (moves the link) and differential mode (winds or pays out both tendons),
    each held for 144 ms, inside and beyond the breakaway voltages."""
    rng = np.random.default_rng(seed)
    hold = 12
    c = np.repeat(rng.uniform(-7, 7, n // hold + 1), hold)[:n]
    d = np.repeat(rng.uniform(-6, 8, n // hold + 1), hold)[:n]
    return c + d, c - d


@pytest.mark.parametrize("fmi", FMIS)
def test_drivers_mode_matches_reference(make_plant, fmi):
    n = 200
    d1, d2 = random_commands(11, n)
    F = np.where((np.arange(n) // 40) % 4 == 3, 6.0, 0.0)
    got, want = run(drivers(make_plant, fmi), d1, d2, F, Rig())
    assert np.ptp(want[:, 0]) > 0.3 and np.ptp(want[:, 3]) > 5.0, "motion and stiffness change"
    np.testing.assert_allclose(got[:, 0], want[:, 0], atol=1e-6)
    np.testing.assert_allclose(got[:, 1:3], want[:, 1:3], atol=1e-4)
    np.testing.assert_allclose(got[:, 3], want[:, 3], atol=1e-5)
    np.testing.assert_allclose(got[:, 4:6], want[:, 4:6], atol=1e-6)
    # the motor encoders count the reference's motor angles (away from a count's edge)
    for k in (0, 1):
        q = want[:, 4 + k]
        clear = np.abs(q / COUNT - np.round(q / COUNT)) > 1e-3
        ref = np.array([encoder(a) for a in q])
        np.testing.assert_allclose(got[clear, 6 + k], ref[clear], atol=1e-12)
        assert np.all(np.abs(got[:, 6 + k] - ref) <= COUNT + 1e-12)


@pytest.mark.parametrize("fmi", FMIS)
def test_differential_mode_sets_the_stiffness_at_rest_both_ways(make_plant, fmi):
    """Both motors winding raise the stiffness, both paying out lower it; the link stays
    near its place and the worms hold the result at 0 V."""
    plant, rig = drivers(make_plant, fmi), Rig()
    S0 = plant.get("stiffness")
    got, want = run(plant, np.full(30, 6.0), np.full(30, -6.0), rig=rig)
    run(plant, np.zeros(40), np.zeros(40), rig=rig)  # motors coast to rest, the link settles
    S_up = plant.get("stiffness")
    run(plant, np.zeros(40), np.zeros(40), rig=rig)
    assert plant.get("stiffness") == pytest.approx(S_up, rel=1e-6), "the worms hold it"
    got2, want2 = run(plant, np.full(15, -4.0), np.full(15, 4.0), rig=rig)
    S_down = plant.get("stiffness")
    assert S_up > 2 * S0 and S_down < S_up - 5.0, (S0, S_up, S_down)
    assert abs(plant.get("theta")) < math.radians(3.0)
    np.testing.assert_allclose(got2[:, 3], want2[:, 3], atol=1e-5)


@pytest.mark.parametrize("fmi", FMIS)
def test_limit_switch_cuts_driver_commands(make_plant, fmi):
    plant, rig = drivers(make_plant, fmi), Rig()
    # both motors turning CW (-): the link runs into the CW stop, its switch cuts them
    got, want = run(plant, np.full(120, -9.0), np.full(120, -9.0), rig=rig)
    assert plant.get("limit_cw") and not plant.get("limit_ccw") and plant.get("at_limit")
    th = plant.get("theta")
    assert math.pi / 2 <= th < math.pi / 2 + math.radians(2)
    assert abs(th - want[-1, 0]) < 1e-6
    assert abs(plant.get("current1")) < 0.05 and abs(plant.get("current2")) < 0.05
    # winding both at the stop: motor 2 (pulls CW, further in) stays cut, motor 1 runs
    q2 = plant.get("motor_angle2")
    run(plant, np.full(10, 6.0), np.full(10, -6.0), rig=rig)
    assert plant.get("motor_angle2") == q2 and plant.get("current2") == pytest.approx(0, abs=0.05)
    # CCW commands are not cut: the link leaves the stop and the switch opens
    run(plant, np.full(40, 9.0), np.full(40, 9.0), rig=rig)
    assert plant.get("theta") < math.radians(60) and not plant.get("limit_cw")
    assert plant.get("theta") == pytest.approx(rig.outputs()["theta"], abs=1e-6)


@pytest.mark.parametrize("fmi", FMIS)
def test_limit_switch_outputs_in_voltage_mode(make_plant, fmi):
    plant = make_plant(fmi, params={"model": "physical"})
    for _ in range(120):
        plant.set(V1=11.0, V2=9.0)  # motor 1 leads: CCW
        plant.step(TS)
    assert plant.get("limit_ccw") and not plant.get("limit_cw")


@pytest.mark.parametrize("fmi", FMIS)
def test_voltage_inputs_ignored_in_drivers_mode_and_the_other_way(make_plant, fmi):
    a = drivers(make_plant, fmi)
    a.set(V1=8.0, V2=2.0)
    run(a, np.zeros(20), np.zeros(20))
    assert a.get("theta") == 0.0 and a.get("motor_angle1") == 0.0
    b = make_plant(fmi, params={"model": "physical"})
    b.set(drive1=8.0, drive2=-8.0)
    for _ in range(20):
        b.step(TS)
    assert b.get("theta") == 0.0 and b.get("motor_angle1") == 0.0


@pytest.mark.parametrize("fmi", FMIS)
def test_driver_saturation_warns_once(make_plant, fmi):
    plant, rig = drivers(make_plant, fmi), Rig()
    run(plant, np.full(10, 15.0), np.full(10, -3.0), rig=rig)
    assert plant.get("theta") == pytest.approx(rig.outputs()["theta"], abs=1e-6)
    warnings = [m for s, m in plant.logs if s == WARNING]
    assert len(warnings) == 1 and "drive1" in warnings[0] and "saturated" in warnings[0]


@pytest.mark.parametrize("fmi", FMIS)
def test_drivers_mode_needs_the_physical_model(make_plant, fmi):
    plant = make_plant(fmi, params={"input_mode": "drivers"}, initialize=False)
    assert plant.fmu.exit_init() >= 3
    assert any("input_mode" in m and "physical" in m for m in plant.fmu.messages())


@pytest.mark.parametrize("fmi", FMIS)
def test_bad_motor_encoder_ppr_is_refused(make_plant, fmi):
    plant = make_plant(fmi, params={"model": "physical"}, initialize=False)
    # refused where it is set (below the declared min) or at the latest by exitInit
    assert plant.fmu.set("motor_encoder_ppr", 0) >= 3 or plant.fmu.exit_init() >= 3
    assert any("motor_encoder_ppr" in m for m in plant.fmu.messages())
