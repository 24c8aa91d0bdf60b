"""The stiffness estimate from the encoders (orchestration/studies/identify/estimate.py):
exact on an independent eq. (1) spring law, and on the physical virtual rig within 5 % of
its true stiffness over 5..50 N.m/rad at rest and while moving."""
import math

import numpy as np
import pytest

from orchestration.errors import CosimError
from orchestration.studies.identify import estimate

C = (0.4221, 210.2, -1.578e4, 3.906e6)  # eq. (1), N and m
R = 0.04                                  # m, all pulleys (8 cm)


def spring(x):
    return C[0] + C[1] * x + C[2] * x ** 2 + C[3] * x ** 3


def analytic_k(x_pre):
    """The map's coefficients straight from eq. (1) and the geometry (both springs alike):
    S = R^2 (F'(x_pre + R s1) + F'(x_pre + R s2))."""
    c1, c2, c3 = C[1:]
    return (2 * R ** 2 * (c1 + 2 * c2 * x_pre + 3 * c3 * x_pre ** 2),
            R ** 3 * (2 * c2 + 6 * c3 * x_pre), R ** 4 * 3 * c3)


def synthetic_push(q1, q2, th_a, th_b, x_pre):
    """A push at rest computed from the springs' forces; encoder readings at the floor of
    their counts (the estimate centres them)."""
    def tau(th):
        x1 = x_pre + R * q1 + R * th
        x2 = x_pre - R * q2 - R * th
        return R * (spring(x2) - spring(x1))
    h = estimate.COUNT / 2
    return estimate.Push(q1 - h, q2 - h, th_a - h, th_b - h, tau(th_a), tau(th_b), 1.0, math.nan)


def test_fit_is_exact_on_the_spring_law():
    x_pre = 0.0122
    rng = np.random.default_rng(4)
    pushes = [synthetic_push(q1, q2, th, th + math.radians(6), x_pre)
              for q1, q2, th in rng.uniform([-0.2, -0.6, -0.7], [0.6, 0.2, 0.7], (20, 3))]
    k = estimate.fit(pushes)
    np.testing.assert_allclose(k, analytic_k(x_pre), rtol=1e-9)


@pytest.fixture(scope="module")
def rig_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("estimate")
    pushes = estimate.experiment(out)
    k = estimate.fit(pushes)
    return out, pushes, k


def test_within_5_percent_on_the_rig_at_rest_and_moving(rig_map):
    out, pushes, k = rig_map
    rest = estimate.errors_at_rest(k, pushes)
    S = [e[0] for e in rest]
    assert min(S) < 6.0 and max(S) > 45.0, "the points span 5..50 N.m/rad"
    assert max(abs(e[2]) for e in rest) <= 0.05
    moving = estimate.errors_moving(k, estimate.moving_runs(out))
    assert moving.size > 300 and np.abs(moving).max() <= 0.05
    lo, hi = estimate.identified_range(k, pushes)
    assert lo < 5.0 and hi > 50.0


def test_rig_map_is_the_spring_law(rig_map):
    # the rig's pre-tension: both springs where 2 R^2 F'(x) = 5 N.m/rad (its README)
    c1, c2, c3 = C[1:]
    x_pre = max(r.real for r in np.roots([3 * c3, 2 * c2, c1 - 5.0 / (2 * R ** 2)]) if abs(r.imag) < 1e-12)
    want = analytic_k(x_pre)
    _, _, k = rig_map
    s = np.linspace(0.0, 0.9, 30)  # the pre-deflections of 5..60 N.m/rad at balance
    np.testing.assert_allclose(estimate.evaluate(k, s, s), estimate.evaluate(want, s, s), rtol=0.03)


def test_map_file_round_trip_and_errors(tmp_path):
    p = tmp_path / "stiffness_estimate.txt"
    estimate.write_map(p, (5.0, 16.0, 30.0), (3.0, 60.0))
    m = estimate.read_map(p)
    assert m["k1"] == 16.0 and m["S_max"] == 60.0 and m["rho"] == 1.0
    p.write_text("k0 5\nk1 x\n")
    with pytest.raises(CosimError) as e:
        estimate.read_map(p)
    assert f"{p}:2" in e.value.where
    p.write_text("k0 5\n")
    with pytest.raises(CosimError) as e:
        estimate.read_map(p)
    assert "k1" in e.value.what
