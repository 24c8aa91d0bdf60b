"""The DualLoopController FMU (FMI 2 and 3) against the independent Python implementation
of its sample (tests/support/dual_loop_reference.py), its warnings, its refusals."""
import math

import numpy as np
import pytest

from support.dual_loop_reference import (STATUS_ESTIMATE_OUTSIDE, STATUS_REF_SATURATED, Controller,
                                         Params)
from support.fmu_harness import OK, WARNING, Fmu, fmu_path

FMIS = [2, 3]
TS = 0.012
COUNT = 2 * math.pi / 1024


def open_ctl(fmi, **params):
    f = Fmu(fmu_path("DualLoopController", fmi), instance_name=f"ctl{fmi}")
    for k, v in params.items():
        assert f.set(k, v) == OK, (k, f.messages())
    assert f.enter_init(0.0) == OK and f.exit_init() == OK, f.messages()
    return f


def fmu_defaults(f):
    """The reference's parameters from the FMU's own start values (so both run the same
    numbers; the law itself is the reference's)."""
    names = [n for n in Params.__dataclass_fields__ if n not in ("ppr", "motor_ppr", "B_wind1", "B_wind2",
                                                               "S_ref_min", "S_ref_max")]
    p = Params(**{n: f.value(n) for n in names})
    p.B_wind1, p.B_wind2 = f.value("B_wind1"), f.value("B_wind2")
    p.S_ref_min, p.S_ref_max = f.value("stiffness_ref_min"), f.value("stiffness_ref_max")
    return p


def random_inputs(seed, n):
    """Encoder readings (whole counts) of a rig wandering over 5..55 N.m/rad and +-60 deg,
    references jumping and ramping, some of them outside the rig's range."""
    rng = np.random.default_rng(seed)
    sig = np.cumsum(rng.normal(0, 0.02, n)) % 0.9          # s1 + s2 over 0..0.9 rad
    th = np.radians(60) * np.sin(np.arange(n) / 40.0) + rng.normal(0, 0.01, n)
    diff = rng.normal(0, 0.01, n)                          # s1 - s2
    s1, s2 = (sig + diff) / 2, (sig - diff) / 2
    m1 = np.floor((s1 - th) / COUNT) * COUNT
    m2 = np.floor((-s2 - th) / COUNT) * COUNT
    thm = np.floor(th / COUNT) * COUNT
    th_ref = np.repeat(rng.uniform(-1.0, 1.0, n // 25 + 1), 25)[:n] + 0.002 * np.arange(n) % 0.3
    S_ref = np.repeat(rng.uniform(2.0, 60.0, n // 30 + 1), 30)[:n]
    return th_ref, S_ref, thm, m1, m2


@pytest.mark.parametrize("fmi", FMIS)
def test_matches_reference_sample_by_sample(fmi):
    f = open_ctl(fmi)
    ref = Controller(fmu_defaults(f))
    n = 600
    th_ref, S_ref, thm, m1, m2 = random_inputs(5, n)
    got, want = [], []
    for k in range(n):
        for name, v in (("theta_ref", th_ref[k]), ("stiffness_ref", S_ref[k]), ("theta_measured", thm[k]),
                        ("motor_encoder1", m1[k]), ("motor_encoder2", m2[k])):
            assert f.set(name, float(v)) == OK
        got.append([f.value(x) for x in ("drive1", "drive2", "stiffness_estimate", "status")])
        want.append(ref.sample(th_ref[k], S_ref[k], thm[k], m1[k], m2[k]))
        ref.update(th_ref[k])
        assert f.do_step(k * TS, TS) <= WARNING
    got, want = np.array(got), np.array(want)
    assert np.count_nonzero(want[:, 0]) > n / 4 and np.count_nonzero(want[:, 1]) > n / 4
    assert np.any(want[:, 0] > 0) and np.any(want[:, 0] < 0), "both directions exercised"
    assert set(want[:, 3].astype(int)) >= {0, STATUS_REF_SATURATED}
    np.testing.assert_allclose(got[:, :3], want[:, :3], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(got[:, 3], want[:, 3])


@pytest.mark.parametrize("fmi", FMIS)
def test_unreachable_reference_and_estimate_saturate_and_warn_once(fmi):
    f = open_ctl(fmi)
    for name, v in (("stiffness_ref", 80.0), ("theta_measured", 0.0), ("motor_encoder1", 0.0),
                    ("motor_encoder2", 0.0)):
        f.set(name, v)
    assert f.value("status") == STATUS_REF_SATURATED
    d_hi = f.value("drive1")
    f.set("stiffness_ref", f.value("stiffness_ref_max"))
    assert f.value("drive1") == d_hi, "80 is obeyed as stiffness_ref_max"
    f.set("stiffness_ref", 80.0)
    # (fmpy gives no status for a warning; the log has it)
    assert f.do_step(0.0, TS) <= WARNING and f.do_step(TS, TS) <= WARNING
    assert len([m for s, _, m in f.log if s == WARNING]) == 1
    # an estimate beyond the identified range (tendons wound far): clamped, warned once
    f.set("motor_encoder1", 1.5)
    f.set("motor_encoder2", -1.5)
    assert f.value("status") == STATUS_REF_SATURATED | STATUS_ESTIMATE_OUTSIDE
    assert f.value("stiffness_estimate") > f.value("S_max")
    assert f.do_step(2 * TS, TS) <= WARNING and f.do_step(3 * TS, TS) <= WARNING
    warnings = [m for s, _, m in f.log if s == WARNING]
    assert len(warnings) == 2
    assert "stiffness_ref" in warnings[0] and "saturated" in warnings[0]
    assert "estimate" in warnings[1] and "identified range" in warnings[1]
    # clamped: the far-wound rig is asked to pay out, not driven further
    assert f.value("drive1") < 0 and f.value("drive2") > 0


@pytest.mark.parametrize("fmi", FMIS)
def test_step_must_be_whole_samples(fmi):
    f = open_ctl(fmi)
    assert f.do_step(0.0, 0.005) >= 3
    assert any("whole multiple of Ts" in m for m in f.messages())


@pytest.mark.parametrize("fmi", FMIS)
@pytest.mark.parametrize("values, words", [
    ({"k1": -20.0, "k2": 0.0}, "must rise"), ({"kv": 0.0}, "'kv'"), ({"feedforward": 1.5}, "0..1"),
    ({"stiffness_ref_min": 60.0}, "stiffness_ref_min"), ({"K_theta": -1.0}, "'K_theta'")])
def test_bad_parameters_are_refused(fmi, values, words):
    f = Fmu(fmu_path("DualLoopController", fmi), instance_name="bad")
    for name, value in values.items():
        f.set(name, value)
    assert f.enter_init(0.0) >= 3 or f.exit_init() >= 3
    assert any(words in m for m in f.messages()), f.messages()
