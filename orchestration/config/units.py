"""Units from an FMU's UnitDefinitions: compatibility of a connection and
conversion of values a config gives in another unit (e.g. deg for a rad
parameter).

FMI: a value in a unit relates to the SI base units as base = factor*v + offset;
a display unit relates to its unit as display = factor*v + offset."""

from dataclasses import dataclass

_EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitDef:
    name: str
    exponents: tuple | None  # None: the FMU gives no BaseUnit
    factor: float
    offset: float
    display: dict  # display unit name -> (factor, offset)


def unit_table(model_description):
    table = {}
    for u in model_description.unitDefinitions or []:
        b = u.baseUnit
        exps = tuple(getattr(b, e) for e in _EXPONENTS) if b is not None else None
        display = {d.name: (float(d.factor), float(d.offset)) for d in u.displayUnits}
        table[u.name] = UnitDef(u.name, exps, float(b.factor) if b else 1.0, float(b.offset) if b else 0.0, display)
    return table


def dimension_text(exps):
    if exps is None:
        return "unknown dimension"
    parts = [f"{n}^{e}" if e != 1 else n for n, e in zip(_EXPONENTS, exps) if e]
    return ".".join(parts) or "dimensionless"


def connection_transform(src_unit, src_table, dst_unit, dst_table):
    """Is a connection from src_unit to dst_unit possible as is?

    Returns (ok, gain, offset): ok True when the values can be passed
    unchanged; else gain/offset that would convert them (None when the units
    measure different things or are not defined)."""
    src_unit = src_unit or None
    dst_unit = dst_unit or None
    if src_unit == dst_unit:
        a, b = src_table.get(src_unit), dst_table.get(dst_unit)
        if a is None or b is None or (a.exponents, a.factor, a.offset) == (b.exponents, b.factor, b.offset):
            return True, 1.0, 0.0
    a = src_table.get(src_unit) if src_unit else None
    b = dst_table.get(dst_unit) if dst_unit else None
    if a is None or b is None or a.exponents is None or a.exponents != b.exponents:
        return False, None, None
    if (a.factor, a.offset) == (b.factor, b.offset):
        return True, 1.0, 0.0
    # dst = (src*fa + oa - ob) / fb
    return False, a.factor / b.factor, (a.offset - b.offset) / b.factor


def convert_to_unit(value, given_unit, var_unit, table):
    """A value given in given_unit -> the variable's unit. Returns the value or
    raises ValueError with the units the variable accepts."""
    if given_unit == var_unit or given_unit is None:
        return value
    udef = table.get(var_unit)
    if udef is not None and given_unit in udef.display:
        f, o = udef.display[given_unit]
        return (value - o) / f
    g = table.get(given_unit)
    if udef is not None and g is not None and g.exponents is not None and g.exponents == udef.exponents:
        return (value * g.factor + g.offset - udef.offset) / udef.factor
    accepted = [var_unit or "(no unit)"] + (list(udef.display) if udef else [])
    raise ValueError(", ".join(accepted))


def display_of(var_unit, display_unit, table):
    """(name, factor, offset) to show values of a variable in its display unit."""
    udef = table.get(var_unit)
    if display_unit and udef is not None and display_unit in udef.display:
        f, o = udef.display[display_unit]
        return display_unit, f, o
    return var_unit or "", 1.0, 0.0
