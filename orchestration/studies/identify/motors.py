"""The motors' breakaway voltages and speed constant from their encoders (the rig in
input_mode = drivers), for the DualLoopController's breakaway inverse.

Per tension state (both motors wound for a while from the homing state) and per motor:
voltage pulses of 2..11 V, each winding its tendon for PULSE s then paying it out as long
at the same voltage (so the state drifts little), the other motor off (its worm holds).
The encoder's counts over a pulse give the speed; where the motor turns,
speed = (V - B) / kv (Coulomb friction and the winding load as the breakaway B, viscous
friction and back-EMF in kv). Winding, B grows with the tendon load, so B_wind is
regressed on the stiffness estimate of the state: B_wind = B_wind0 + G_wind S_hat.
Paying out, the load does not help a self-locking worm: one B_pay per motor."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import CosimError
from . import estimate
from .experiments import _run
from .excitation import TS, table
from .logs import read_csv

PULSE = 0.084            # s, 7 samples
GAP = 0.096              # s at 0 V between pulses
VOLTS = tuple(float(v) for v in range(2, 12))
WIND_S = (0.0, 0.1, 0.2, 0.3, 0.45)   # s at 9 V both winding: about 5, 15, 25, 35, 50 N.m/rad
MIN_COUNTS = 3           # a pulse that moved fewer counts is in or near the dead zone
WIND_DIR = (+1, -1)      # common-frame direction in which motor i winds its tendon


def state_tables(wind_s, motor):
    """(drive1, drive2, pulse list [(t0, t1, volts, direction)], stop) of one state's pulses
    for `motor` (0 or 1)."""
    t = [0.0, wind_s] if wind_s > 0 else [0.0]
    v1 = [9.0, 0.0] if wind_s > 0 else [0.0]
    v2 = [-9.0, 0.0] if wind_s > 0 else [0.0]
    now = round((wind_s + 0.5) / TS) * TS
    pulses = []
    for V in VOLTS:
        for sense in (+1, -1):  # wind, then pay out
            s = WIND_DIR[motor] * sense
            pulses.append((now, now + PULSE, V, s))
            t += [now, now + PULSE]
            other = [0.0, 0.0]
            mine = [s * V, 0.0]
            if motor == 0:
                v1, v2 = v1 + mine, v2 + other
            else:
                v1, v2 = v1 + other, v2 + mine
            now = round((now + PULSE + GAP) / TS) * TS
    times = [round(x, 3) for x in t]
    return table(times, v1), table(times, v2), pulses, round((now + 0.1) / TS) * TS


@dataclass
class Pulse:
    motor: int
    winding: bool
    volts: float
    speed: float      # rad/s over the pulse, from the encoder
    S_hat: float      # the estimate at the state (before the pulse)


def measure_state(wind_s, motor, k_map, out_dir, plant_sets=None):
    d1, d2, pulses, stop = state_tables(wind_s, motor)
    sets = {"signals.position_table": d1, "signals.stiffness_table": d2, "simulation.stop": stop,
            "signals.dist_enabled": False, **(plant_sets or {})}
    path = _run(estimate.CONFIG, out_dir, sets)
    names, _, data = read_csv(path)
    c = dict(zip(names, data.T))
    enc = c[f"plant.motor_encoder{motor + 1}"]
    out = []
    for t0, t1, V, s in pulses:
        i0 = int(np.argmin(np.abs(c["time"] - t0)))
        i1 = int(np.argmin(np.abs(c["time"] - (t1 + GAP / 2))))  # coasting to rest counted too
        S_hat = float(estimate.estimate(k_map, c["plant.motor_encoder1"][i0], c["plant.motor_encoder2"][i0],
                                        c["plant.theta_measured"][i0]))
        out.append(Pulse(motor, s == WIND_DIR[motor], V, s * (enc[i1] - enc[i0]) / PULSE, S_hat))
    return out


def experiment(k_map, out_root, plant_sets=None):
    pulses = []
    for w in WIND_S:
        for motor in (0, 1):
            pulses += measure_state(w, motor, k_map, Path(out_root) / "runs" / f"motor{motor + 1}_w{w:g}",
                                    plant_sets)
    return pulses


@dataclass
class MotorFit:
    kv: float              # V per rad/s
    B_pay: tuple           # V, per motor
    B_wind0: tuple         # V at zero estimated stiffness, per motor
    G_wind: tuple          # V per N.m/rad, per motor


def fit(pulses):
    """One kv for both motors and every pulse; per motor B_pay and B_wind0 + G_wind S_hat,
    all in one linear least squares: V = B + kv speed over the pulses that moved."""
    count = 2 * np.pi / estimate.ENCODER_PPR
    moved = [p for p in pulses if abs(p.speed) * PULSE >= MIN_COUNTS * count and p.speed > 0]
    if len(moved) < 12:
        raise CosimError("motor experiment", f"only {len(moved)} pulses turned a motor",
                         "raise the pulse voltages")
    rows, y = [], []
    for p in moved:
        r = np.zeros(7)
        r[0] = p.speed
        if p.winding:
            r[1 + 3 * p.motor] = 1.0
            r[2 + 3 * p.motor] = p.S_hat
        else:
            r[3 + 3 * p.motor] = 1.0
        rows.append(r)
        y.append(p.volts)
    A = np.array(rows)
    used = np.abs(A).sum(axis=0) > 0
    x = np.zeros(7)
    x[used], *_ = np.linalg.lstsq(A[:, used], np.array(y), rcond=None)
    return MotorFit(float(x[0]), (float(x[3]), float(x[6])), (float(x[1]), float(x[4])),
                    (float(x[2]), float(x[5])))
