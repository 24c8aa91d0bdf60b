"""Signals FMU against independent formulas written here (numpy, scipy.signal)."""
import math

import numpy as np
import pytest
from scipy import signal

from support.fmu_harness import ERROR, OK, fmu_path

OUTPUTS = ["time", "theta_ref", "theta_ref_raw", "stiffness_ref", "F_dist",
           "yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"]


def run(open_fmu, version, stop, h=0.012, **params):
    f = open_fmu(fmu_path("Signals", version))
    f.initialize(stop=stop, **params)
    rows, t = [], 0.0
    n = int(round(stop / h))
    for k in range(n + 1):
        rows.append([f.value(name) for name in OUTPUTS])
        if k < n:
            assert f.do_step(t, h) == OK, f.messages()
            t = (k + 1) * h
    return {name: np.array(col) for name, col in zip(OUTPUTS, zip(*rows))}


def shape(kind, tau, period):
    """The waveform definitions of the Signals README, written independently."""
    frac = tau / period - np.floor(tau / period)
    return {
        "constant": np.ones_like(tau),
        "step": (tau >= 0).astype(float),
        "square": np.where(frac < 0.5, 1.0, -1.0),
        "sine": np.sin(2 * np.pi * frac),
        "sawtooth": 2 * frac - 1,
        "triangle": np.where(frac < 0.5, 4 * frac - 1, 3 - 4 * frac),
    }[kind]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["constant", "step", "square", "sine", "sawtooth", "triangle"])
def test_position_and_stiffness_waveforms(open_fmu, version, kind):
    p = dict(position_waveform=kind, position_amplitude=0.6, position_offset=0.1,
             position_period=1.7, position_delay=0.3, stiffness_waveform=kind,
             stiffness_amplitude=30.0, stiffness_offset=25.0, stiffness_period=2.3,
             stiffness_delay=0.5, stiffness_min=5.0, stiffness_max=50.0)
    r = run(open_fmu, version, 6.0, **p)
    t = r["time"]
    raw = 0.1 + 0.6 * shape(kind, t - 0.3, 1.7)
    np.testing.assert_allclose(r["theta_ref_raw"], raw, rtol=0, atol=1e-14)
    k = np.clip(25.0 + 30.0 * shape(kind, t - 0.5, 2.3), 5.0, 50.0)
    np.testing.assert_allclose(r["stiffness_ref"], k, rtol=0, atol=1e-12)


@pytest.mark.parametrize("version", [2, 3])
def test_table_waveform_with_a_jump(open_fmu, version):
    table = "0 5; 20 5; 20 20; 40 20; 40 40"  # scenario 5.5: 5, 20 at 20 s, 40 at 40 s
    r = run(open_fmu, version, 48.0, h=0.5, stiffness_waveform="table", stiffness_table=table,
            stiffness_amplitude=1.0, stiffness_offset=0.0, stiffness_delay=0.0,
            position_waveform="table", position_table="1 0; 3 1", position_amplitude=0.5)
    t = r["time"]
    np.testing.assert_array_equal(r["stiffness_ref"], np.select([t < 20, t < 40], [5, 20], 40))
    np.testing.assert_allclose(r["theta_ref_raw"], 0.5 * np.interp(t, [1, 3], [0, 1]), atol=1e-15)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("order", [1, 2])
def test_position_filter_matches_scipy_zoh(open_fmu, version, order):
    h, tau = 0.012, 0.25
    r = run(open_fmu, version, 25.0, h=h, position_waveform="square", position_amplitude=0.5,
            position_offset=0.0, position_period=10.0, position_filter_tau=tau,
            position_filter_order=order)
    den = np.polymul([tau, 1.0], [tau, 1.0]) if order == 2 else [tau, 1.0]
    b, a, _ = signal.cont2discrete(([1.0], den), h, method="zoh")
    raw = r["theta_ref_raw"]
    # the filter starts at rest on raw(0): filter the deviation from it
    expected = raw[0] + signal.lfilter(b.ravel(), a, raw - raw[0])
    np.testing.assert_allclose(r["theta_ref"], expected, rtol=0, atol=1e-12)
    # rise time about 1 s for the default (paper: position rise time about 1 s)
    if order == 2:
        i0 = np.searchsorted(r["time"], 5.0)  # the step down at t = 5 s
        seg = (r["theta_ref"][i0:] - 0.5) / -1.0
        t10 = r["time"][i0 + np.argmax(seg >= 0.1)]
        t90 = r["time"][i0 + np.argmax(seg >= 0.9)]
        assert 0.7 < t90 - t10 < 1.0


@pytest.mark.parametrize("version", [2, 3])
def test_filter_off_passes_the_reference(open_fmu, version):
    r = run(open_fmu, version, 3.0, position_filter_tau=0.0, position_waveform="sine")
    np.testing.assert_array_equal(r["theta_ref"], r["theta_ref_raw"])


def ramp9(x):
    x = np.clip(x, 0.0, 1.0)
    return x**5 * (126 - 420 * x + 540 * x**2 - 315 * x**3 + 70 * x**4)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["sine", "ramped_sine", "smoothstep"])
def test_trajectory_and_its_derivatives(open_fmu, version, kind):
    h = 0.001
    r = run(open_fmu, version, 3.0, h=h, traj_kind=kind, traj_amplitude=0.4, traj_offset=0.05,
            traj_period=1.5, traj_ramp=1.2, traj_delay=0.2)
    t = r["time"] - 0.2
    w = 2 * np.pi / 1.5
    y = {"sine": np.sin(w * t), "ramped_sine": ramp9(t / 1.2) * np.sin(w * t),
         "smoothstep": ramp9(t / 1.2)}[kind]
    np.testing.assert_allclose(r["yd"], 0.05 + 0.4 * y, rtol=0, atol=1e-13)
    names = ["yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"]
    # away from the ramp's ends, where the 5th derivative jumps
    smooth = (np.abs(t[1:-1]) > 2 * h) & (np.abs(t[1:-1] - 1.2) > 2 * h)
    for lower, upper in zip(names, names[1:]):
        fd = (r[lower][2:] - r[lower][:-2]) / (2 * h)  # central difference
        scale = np.max(np.abs(r[upper])) + 1e-12
        err = np.max(np.abs(fd - r[upper][1:-1])[smooth]) / scale
        assert err < 2e-3, f"{upper}: relative error {err:.2e} against d/dt {lower}"
    if kind != "sine":  # starts at rest: all derivatives zero before the delay and at it
        for name in names[1:]:
            assert np.all(r[name][t <= 0] == 0.0)


@pytest.mark.parametrize("version", [2, 3])
def test_disturbance_pulse(open_fmu, version):
    r = run(open_fmu, version, 10.0, h=0.004, dist_enabled=True, dist_amplitude=12.0,
            dist_start=2.0, dist_duration=0.4, dist_period=5.0)
    t = r["time"]
    tau = t - 2.0
    inside = (tau >= 0) & (np.mod(tau, 5.0) < 0.4)
    np.testing.assert_array_equal(r["F_dist"], np.where(inside, 12.0, 0.0))
    assert abs(np.sum(r["F_dist"] > 0) * 0.004 - 0.8) < 0.01  # two pulses of 400 ms


@pytest.mark.parametrize("version", [2, 3])
def test_disturbance_off_by_default(open_fmu, version):
    assert np.all(run(open_fmu, version, 7.2)["F_dist"] == 0.0)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,value,words", [
    ("position_period", -1.0, "outside its range"),
    ("position_period", math.nan, "must be finite"),
    ("stiffness_amplitude", math.inf, "must be finite"),
    ("position_filter_order", 3, "outside its range"),
    ("dist_duration", -0.1, "outside its range"),
])
def test_bad_parameter_is_refused_when_set(open_fmu, version, name, value, words):
    f = open_fmu(fmu_path("Signals", version))
    assert f.set(name, value) == ERROR
    assert any(name in m and words in m for m in f.messages()), f.messages()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("params,words", [
    ({"position_period": 0.0}, "'position_period' = 0: must be > 0"),
    ({"stiffness_min": 30.0, "stiffness_max": 20.0}, "'stiffness_min' = 30 > 'stiffness_max'"),
    ({"position_waveform": "table", "position_table": "0 1; 2"}, "position_table': point 2"),
    ({"stiffness_waveform": "table", "stiffness_table": "3 1; 2 5"}, "times must not decrease"),
])
def test_bad_parameter_combination_fails_initialization(open_fmu, version, params, words):
    f = open_fmu(fmu_path("Signals", version))
    for k, v in params.items():
        assert f.set(k, v) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any(words in m for m in f.messages()), f.messages()


@pytest.mark.parametrize("version", [2, 3])
def test_tunable_parameter_change_during_the_run(open_fmu, version):
    f = open_fmu(fmu_path("Signals", version))
    f.initialize(stop=1.0, position_waveform="constant", position_amplitude=0.2,
                 position_filter_tau=0.0)
    assert f.value("theta_ref") == 0.2
    assert f.do_step(0.0, 0.012) == OK
    assert f.set("position_amplitude", 0.3) == OK
    assert f.value("theta_ref") == 0.3
    assert f.set("stiffness_min", 80.0) == ERROR  # min > max: refused, old value kept
    assert f.value("stiffness_min") == 5.0
