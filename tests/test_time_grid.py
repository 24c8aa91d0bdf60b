"""Communication points: "product" is fmpy's t0 + k h, "decimal" the double nearest
to the exact decimal multiple (what an integer-nanosecond master computes)."""

from fractions import Fraction

import pytest

from orchestration import load_config
from orchestration.errors import CosimError
from orchestration.execution.time_grid import time_grid


def test_product_is_start_plus_k_times_step():
    t = time_grid(0.5, 0.012, "product")
    assert all(t(k) == 0.5 + k * 0.012 for k in range(5000))


def test_decimal_is_the_nearest_double_to_the_exact_time():
    t = time_grid(0.0, 0.012, "decimal")
    for k in range(5000):
        assert t(k) == (k * 12_000_000) / 1e9  # integer nanoseconds, one rounding
        exact = Fraction(12, 1000) * k
        assert abs(Fraction(t(k)) - exact) <= abs(Fraction(k * 0.012) - exact)
    assert sum(t(k) != k * 0.012 for k in range(5000)) > 100  # the two really differ


def test_decimal_with_an_offset_start_does_not_drift():
    t = time_grid(0.1, 0.012, "decimal")
    assert t(123457) == 1481.584
    assert time_grid(0.1, 0.012, "product")(123457) == 1481.5839999999998


def test_unknown_time_points_is_refused_with_the_choices(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nstop = 1.0\ntime_points = "nanoseconds"\n')
    with pytest.raises(CosimError) as e:
        load_config(cfg)
    assert "time_points" in str(e.value) and "decimal" in e.value.text() and ":3" in e.value.text()
