"""AVSAPlant FMU: the built FMI 2 and FMI 3 FMUs against independent
implementations of the paper's equations (tests/support/avsa_reference.py)."""
import math

import control
import numpy as np
import pytest
import scipy.linalg

from support.avsa_plant_fmu import make_plant  # noqa: F401 (fixture)
from support.fmu_harness import ERROR, OK, WARNING
from support.avsa_reference import (DEG2RAD, EQ5, Hammerstein, dv_from_stiffness, effective_input,
                            stiffness_from_dv, voltages)

FMI = [2, 3]
TS = 0.012
LIMIT = math.pi / 2
LIMIT_DEG = LIMIT * (180.0 / math.pi)  # as the FMU converts theta_limit
GRID = 2.0 ** -30  # voltages on this grid make V1 - V2 exact


def random_inputs(rng, n, hold_max=25):
    """Piecewise-constant random voltages in [-12, 12] V, held 1..hold_max samples."""
    u = np.empty(n)
    k = 0
    while k < n:
        m = int(rng.integers(1, hold_max + 1))
        u[k:k + m] = np.round(rng.uniform(-12.0, 12.0) / GRID) * GRID
        k += m
    return u


def on_grid(x):
    return float(np.round(x / GRID) * GRID)


def run_hammerstein(make_plant, fmi, u_of, dVs, schedule="interpolate", corrected=False,
                    theta0=0.0):
    """Step the FMU and the reference side by side; u_of(k, y_deg) gives the k-th input from
    the reference's position. Returns (fmu thetas, reference thetas, samples on a stop)."""
    params = {"schedule": schedule,
              "coefficients": "integrator_corrected" if corrected else "published",
              "theta0": theta0}
    plant = make_plant(fmi, params=params)
    ref = Hammerstein(y0_deg=theta0 * (180.0 / math.pi), limit_deg=LIMIT_DEG, corrected=corrected)
    got, want, stops = [], [], 0
    for k, dV in enumerate(dVs):
        V1, V2 = voltages(u_of(k, ref.y1), float(dV))
        plant.set(V1=V1, V2=V2)
        assert (plant.get("u"), plant.get("dV")) == effective_input(V1, V2)
        plant.step(TS)
        ref.step(*effective_input(V1, V2), schedule=schedule)
        got.append(plant.get("theta"))
        want.append(ref.theta(LIMIT))
        stops += ref.at_stop
    return np.array(got), np.array(want), stops


def loose_feedback(rng, n, ref_deg):
    """Random input steps around a loose position feedback that keeps the link in range
    (u > 0 moves it CCW, i.e. negative): u = clip(y - r + noise), noise and r random."""
    noise = random_inputs(rng, n)
    ref = random_inputs(rng, n) * (ref_deg / 12.0)
    return lambda k, y: on_grid(min(max(1.0 * (y - ref[k]) + noise[k], -12.0), 12.0))


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("dV", [1.0, 2.0, 3.0, 4.0, 5.0])
def test_hammerstein_bit_for_bit_per_dv(fmi, dV, make_plant):
    rng = np.random.default_rng(int(dV) * 10 + fmi)
    # published dV = 5 cannot come back from beyond ~46 deg (docs/sources.md): smaller refs
    u_of = loose_feedback(rng, 10_000, 60.0 if dV < 5 else 18.0)
    got, want, stops = run_hammerstein(make_plant, fmi, u_of, np.full(10_000, dV))
    assert stops < 200, "the link should move freely, not sit on a stop"
    assert np.ptp(want) > 30 * DEG2RAD
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), \
        f"first difference at step {np.argmax(got != want)}"


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("schedule", ["interpolate", "nearest"])
def test_hammerstein_bit_for_bit_scheduled(fmi, schedule, make_plant):
    """dV changes every 1..25 samples over 0..6 V: blends, eq. 21 switches and the clamped
    ends; open-loop random inputs, so the stops are hit too."""
    rng = np.random.default_rng(7 + fmi)
    us = random_inputs(rng, 10_000)
    dVs = [on_grid(x * 0.25 + 3.0) for x in random_inputs(rng, 10_000)]  # 0..6 V
    got, want, stops = run_hammerstein(make_plant, fmi, lambda k, y: float(us[k]), dVs,
                                       schedule=schedule)
    assert 0 < stops < len(us)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), \
        f"first difference at step {np.argmax(got != want)}"


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("schedule", ["interpolate", "nearest"])
def test_hammerstein_bit_for_bit_scheduled_in_range(fmi, schedule, make_plant):
    """As above, with inputs that keep the link mostly off the stops."""
    rng = np.random.default_rng(17 + fmi)
    u_of = loose_feedback(rng, 10_000, 30.0)
    dVs = [on_grid(x * 0.25 + 3.0) for x in random_inputs(rng, 10_000)]
    got, want, stops = run_hammerstein(make_plant, fmi, u_of, dVs, schedule=schedule)
    assert stops < 500
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), \
        f"first difference at step {np.argmax(got != want)}"


@pytest.mark.parametrize("fmi", FMI)
def test_hammerstein_integrator_corrected_bit_for_bit(fmi, make_plant):
    rng = np.random.default_rng(99)
    u_of = loose_feedback(rng, 3000, 40.0)
    dVs = [on_grid(x) for x in rng.uniform(0.5, 5.5, 3000)]
    got, want, _ = run_hammerstein(make_plant, fmi, u_of, dVs, corrected=True, theta0=0.3)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def zoh_reference(num, den, h, u):
    """python-control: exact ZOH discretization of G, forced response from rest."""
    sysd = control.c2d(control.ss(control.tf(num, den)), h, "zoh")
    t = np.arange(len(u) + 1) * h
    return control.forced_response(sysd, T=t, U=np.r_[u, 0.0]).outputs[1:]


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("i", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("h", [TS, 0.05])
def test_linear_matches_python_control(fmi, i, h, make_plant):
    n = 2000 if h == TS else 500
    rng = np.random.default_rng(100 * i + fmi)
    u = random_inputs(rng, n, hold_max=10)
    plant = make_plant(fmi, params={"model": "linear", "theta_limit": 1e6})
    y = []
    for uk in u:
        V1, V2 = voltages(float(uk), float(i))
        plant.set(V1=V1, V2=V2)
        plant.step(h)
        y.append(plant.get("theta"))
    want = zoh_reference(*EQ5[i - 1], h, u) * DEG2RAD
    assert np.max(np.abs(np.array(y) - want)) < 1e-9


def observer_form(num, den, pad_pole=50.0):
    """The README's common third-order form: second-order G times (s + p)/(s + p)."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    if len(den) == 3:
        num, den = np.polymul(num, [1.0, pad_pole]), np.polymul(den, [1.0, pad_pole])
    num = np.r_[np.zeros(3 - len(num)), num] / den[0]
    den = den / den[0]
    a2, a1, a0 = den[1:]
    A = np.array([[-a2, 1.0, 0.0], [-a1, 0.0, 1.0], [-a0, 0.0, 0.0]])
    return A, num.copy()  # B = (b2, b1, b0)


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("schedule", ["interpolate", "nearest"])
def test_linear_switching_keeps_state_continuous(fmi, schedule, make_plant):
    """dV jumps between levels; the one state carries over (reference: scipy expm per step)."""
    rng = np.random.default_rng(5 + fmi)
    n = 1500
    u = random_inputs(rng, n, hold_max=10)
    dVs = [on_grid(x * 0.25 + 3.0) for x in random_inputs(rng, n)]  # 0..6 V, held 1..25 steps
    forms = [observer_form(*g) for g in EQ5]
    plant = make_plant(fmi, params={"model": "linear", "theta_limit": 1e6, "schedule": schedule})
    x = np.zeros(3)
    got, want = [], []
    for uk, dV in zip(u, dVs):
        V1, V2 = voltages(float(uk), float(dV))
        before = plant.get("theta")
        plant.set(V1=V1, V2=V2)  # may switch or re-blend the model
        assert plant.get("theta") == before, "a model switch must not move the link"
        plant.step(TS)
        got.append(plant.get("theta"))
        if schedule == "nearest":
            lo, w = sum(dV >= b for b in (1.5, 2.5, 3.5, 4.5)), 0.0
        else:
            c = min(max(dV, 1.0), 5.0)
            lo = min(int(math.floor(c)), 4) - 1 if c < 5.0 else 4
            w = c - math.floor(c) if c < 5.0 else 0.0
        A, B = forms[lo]
        if w:
            A = (1 - w) * A + w * forms[lo + 1][0]
            B = (1 - w) * B + w * forms[lo + 1][1]
        M = np.zeros((4, 4))
        M[:3, :3], M[:3, 3] = A * TS, B * TS
        E = scipy.linalg.expm(M)
        x = E[:3, :3] @ x + E[:3, 3] * uk
        want.append(x[0] * DEG2RAD)
    got, want = np.array(got), np.array(want)
    assert np.max(np.abs(got - want)) < 1e-9


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("branch,theta0", [("CW", 0.5), ("CCW", -0.5)])
def test_stiffness_inverts_eq4(fmi, branch, theta0, make_plant):
    """20 stiffnesses per branch in 5..50 N.m/rad: eq. 4 forward in the test, the FMU inverts."""
    for S in np.linspace(5.0, 50.0, 20):
        dV = dv_from_stiffness(branch, S)
        V1, V2 = voltages(3.0, dV)
        plant = make_plant(fmi, params={"theta0": theta0}, inputs={"V1": V1, "V2": V2})
        got = plant.get("stiffness")
        _, dV_seen = effective_input(V1, V2)
        assert got == pytest.approx(stiffness_from_dv(branch, dV_seen), rel=1e-12)
        assert got == pytest.approx(S, rel=1e-12)


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("theta0", [0.5, -0.5])
def test_stiffness_monotone_in_dv(fmi, theta0, make_plant):
    plant = make_plant(fmi, params={"theta0": theta0})
    values = []
    for dV in np.linspace(0.0, 6.0, 301):
        plant.set(V1=6.0, V2=6.0 - dV)
        values.append(plant.get("stiffness"))
    assert np.all(np.diff(values) > 0)
    branch = "CW" if theta0 > 0 else "CCW"
    assert values[-1] == pytest.approx(stiffness_from_dv(branch, 6.0), rel=1e-12)


@pytest.mark.parametrize("fmi", FMI)
def test_stiffness_branch_by_direction(fmi, make_plant):
    dV = 2.0
    plant = make_plant(fmi, params={"stiffness_branch": "direction"})
    plant.set(V1=1.0, V2=1.0 + dV)  # motor 2 leads: u < 0, CW
    assert plant.get("u") == -(1.0 + dV)
    assert plant.get("stiffness") == pytest.approx(stiffness_from_dv("CW", dV), rel=1e-12)
    plant.set(V1=1.0 + dV, V2=1.0)
    assert plant.get("stiffness") == pytest.approx(stiffness_from_dv("CCW", dV), rel=1e-12)


@pytest.mark.parametrize("fmi", FMI)
def test_whole_multiples_of_12ms_run_that_many_samples(fmi, make_plant):
    a, b = make_plant(fmi), make_plant(fmi)
    for p in (a, b):
        p.set(V1=9.0, V2=7.0)
    a.step(3 * TS)
    for _ in range(3):
        b.step(TS)
    assert a.get("theta") == b.get("theta") != 0.0


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("h", [0.01, 0.018, 0.0125, 0.006])
def test_bad_step_size_refused(fmi, h, make_plant):
    plant = make_plant(fmi)
    assert plant.fmu.do_step(0.0, h) == ERROR
    assert any(s == ERROR and "whole multiple of 0.012 s" in m for s, m in plant.logs), plant.logs


@pytest.mark.parametrize("fmi", FMI)
def test_linear_mode_takes_any_step(fmi, make_plant):
    plant = make_plant(fmi, params={"model": "linear"})
    plant.set(V1=5.0, V2=3.0)
    plant.step(0.01)
    plant.step(0.0037)
    assert plant.get("theta") != 0.0


@pytest.mark.parametrize("fmi", FMI)
def test_saturation_reported_once(fmi, make_plant):
    # hot is made last: with fmpy's process-global FMI 2 logger proxy (support/fmu_harness.py) only
    # the newest instance's log receives messages
    ref = make_plant(fmi)
    hot = make_plant(fmi)
    hot.set(V1=20.0, V2=-15.0)
    ref.set(V1=12.0, V2=-12.0)
    assert hot.get("u") == 12.0 and hot.get("dV") == 24.0
    for _ in range(50):
        hot.step(TS)
        ref.step(TS)
    assert hot.get("theta") == ref.get("theta")
    warnings = [m for s, m in hot.logs if s == WARNING]
    assert len(warnings) == 2, hot.logs  # one for V1, one for V2, not one per step
    assert "V1" in warnings[0] and "saturated" in warnings[0]


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nan_input_is_an_error(fmi, bad, make_plant):
    plant = make_plant(fmi)
    assert plant.fmu.set("V1", bad) == ERROR
    assert plant.logs and plant.logs[-1][0] == ERROR and "V1" in plant.logs[-1][1]


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("model", ["hammerstein", "linear"])
def test_link_stops_at_90_deg(fmi, model, make_plant):
    plant = make_plant(fmi, params={"model": model})
    plant.set(V1=12.0, V2=9.0)  # u = +12 V: CCW, towards -90 deg
    seen = []
    for _ in range(400):
        plant.step(TS)
        seen.append((plant.get("theta"), plant.get("at_limit")))
    thetas = np.array([s[0] for s in seen])
    assert np.all(np.abs(thetas) <= LIMIT)
    assert seen[-1] == (-LIMIT, True)
    assert not seen[0][1]
    plant.set(V1=9.0, V2=12.0)  # u = -12 V: back CW, off the stop at once (inelastic stop)
    for _ in range(3):
        plant.step(TS)
    assert -LIMIT < plant.get("theta") < LIMIT and not plant.get("at_limit")


@pytest.mark.parametrize("fmi", FMI)
def test_disturbance_deflects_by_torque_over_stiffness(fmi, make_plant):
    """r F / S, with S the stiffness the previous step's dV gave (README: how F_dist enters)."""
    calm, pushed = make_plant(fmi), make_plant(fmi)
    for p in (calm, pushed):
        p.set(V1=7.0, V2=4.0)
    for _ in range(20):
        calm.step(TS)
        pushed.step(TS)
    S = calm.get("stiffness")
    pushed.set(F_dist=12.0)
    assert pushed.get("theta") - calm.get("theta") == pytest.approx(0.09175 * 12.0 / S, rel=1e-12)


@pytest.mark.parametrize("fmi", FMI)
def test_fmu_state_snapshot_restores_the_plant(fmi, make_plant):
    plant = make_plant(fmi)
    plant.set(V1=8.0, V2=5.0)
    for _ in range(10):
        plant.step(TS)
    status, snap = plant.fmu.get_state()
    assert status == OK
    t0 = plant.time
    for _ in range(30):
        plant.step(TS)
    first = plant.get("theta")
    assert plant.fmu.set_state(snap) == OK
    plant.time = t0
    for _ in range(30):
        plant.step(TS)
    assert plant.get("theta") == first


@pytest.mark.parametrize("fmi", FMI)
def test_theta0_outside_the_stops_is_refused(fmi, make_plant):
    plant = make_plant(fmi, params={"theta0": 2.0}, initialize=False)
    assert plant.fmu.exit_init() == ERROR
    assert any("theta0" in m for s, m in plant.logs if s == ERROR), plant.logs
