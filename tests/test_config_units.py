"""Unit compatibility of connections and conversion of settings (orchestration.config.units)."""

import math

import pytest

from orchestration.config.units import UnitDef, connection_transform, convert_to_unit, display_of

RAD = (0, 0, 0, 0, 0, 0, 0, 1)
TEMP = (0, 0, 0, 0, 1, 0, 0, 0)
A = {"rad": UnitDef("rad", RAD, 1.0, 0.0, {"deg": (180 / math.pi, 0.0)}),
     "degC": UnitDef("degC", TEMP, 1.0, 273.15, {}),
     "V": UnitDef("V", (1, 2, -3, -1, 0, 0, 0, 0), 1.0, 0.0, {})}
B = {"deg": UnitDef("deg", RAD, math.pi / 180, 0.0, {}),  # another FMU that uses degrees as its unit
     "K": UnitDef("K", TEMP, 1.0, 0.0, {}),
     "rad": UnitDef("rad", RAD, 1.0, 0.0, {})}


def test_same_unit_passes_unchanged():
    assert connection_transform("rad", A, "rad", B) == (True, 1.0, 0.0)
    assert connection_transform(None, A, None, B) == (True, 1.0, 0.0)


def test_same_dimension_other_factor_needs_the_suggested_transformation():
    ok, gain, offset = connection_transform("rad", A, "deg", B)
    assert not ok and gain == pytest.approx(180 / math.pi) and offset == 0.0
    ok, gain, offset = connection_transform("degC", A, "K", B)
    assert not ok and gain == 1.0 and offset == pytest.approx(273.15)


def test_different_dimensions_have_no_suggestion():
    assert connection_transform("V", A, "rad", B) == (False, None, None)
    assert connection_transform("rad", A, None, B) == (False, None, None)


def test_settings_convert_from_display_units_and_units_of_the_same_dimension():
    assert convert_to_unit(90.0, "deg", "rad", A) == pytest.approx(math.pi / 2)
    # a unit of the same dimension that is not one of the variable's display units: through
    # the SI factors and offsets of both (rad has no display units in B)
    assert convert_to_unit(180.0, "deg", "rad", B) == pytest.approx(math.pi, rel=1e-15)
    assert convert_to_unit(25.0, "degC", "K", {**B, "degC": A["degC"]}) == pytest.approx(298.15, rel=1e-15)
    assert convert_to_unit(1.5, None, "rad", A) == 1.5
    with pytest.raises(ValueError, match="rad, deg"):
        convert_to_unit(1.0, "V", "rad", A)


def test_display_unit_of_a_variable():
    assert display_of("rad", "deg", A) == ("deg", pytest.approx(180 / math.pi), 0.0)
    assert display_of("V", None, A) == ("V", 1.0, 0.0)
