"""The units the FMUs may use: SI base-unit exponents and display units.

A unit not listed here is refused by fmugen.py, so every modelDescription.xml
declares its units completely (BaseUnit exponents, DisplayUnit factor/offset,
display = factor * value + offset).
"""
import math

DEG = 180.0 / math.pi

# name -> (base-unit exponents, {display unit name: factor})
UNITS = {
    "1": ({}, {}),
    "s": ({"s": 1}, {"ms": 1000.0}),
    "Hz": ({"s": -1}, {}),
    "1/s": ({"s": -1}, {}),
    "m": ({"m": 1}, {"mm": 1000.0, "cm": 100.0}),
    "m/s": ({"m": 1, "s": -1}, {}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "kg": ({"kg": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "rad": ({"rad": 1}, {"deg": DEG}),
    "rad/s": ({"rad": 1, "s": -1}, {"deg/s": DEG, "rpm": 60.0 / (2.0 * math.pi)}),
    "rad/s2": ({"rad": 1, "s": -2}, {"deg/s2": DEG}),
    "rad/s3": ({"rad": 1, "s": -3}, {"deg/s3": DEG}),
    "rad/s4": ({"rad": 1, "s": -4}, {"deg/s4": DEG}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {"N.m/deg": 1.0 / DEG}),
    "N.m/rad2": ({"kg": 1, "m": 2, "s": -2, "rad": -2}, {}),
    "N.m/rad3": ({"kg": 1, "m": 2, "s": -2, "rad": -3}, {}),
    "N.m/rad4": ({"kg": 1, "m": 2, "s": -2, "rad": -4}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, {}),
    "V/rad": ({"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1}, {"V/deg": 1.0 / DEG}),
    "V/(rad.s)": ({"kg": 1, "m": 2, "s": -4, "A": -1, "rad": -1}, {"V/(deg.s)": 1.0 / DEG}),
    "V.s/rad": ({"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1}, {"V.s/deg": 1.0 / DEG}),
    "V.rad/(N.m)": ({"s": -1, "A": -1, "rad": 1}, {}),
    "A": ({"A": 1}, {}),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, {}),
    "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, {"mH": 1000.0}),
    "N.m/A": ({"kg": 1, "m": 2, "s": -2, "A": -1}, {}),
    "N/m": ({"kg": 1, "s": -2}, {"N/mm": 1e-3}),
    "N/m2": ({"kg": 1, "m": -1, "s": -2}, {}),
    "N/m3": ({"kg": 1, "m": -2, "s": -2}, {}),
}

# order of the BaseUnit attributes in both FMI schemas
BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
