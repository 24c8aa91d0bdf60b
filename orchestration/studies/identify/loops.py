"""The DualLoopController's two loops identified on the rig (input_mode = drivers): PRBS
records of a wanted link speed (common mode) and of a wanted pre-deflection speed
(differential mode), each turned into driver voltages by the motors' identified breakaway
inverse (motors.py), and a model per loop fitted to the encoders.

Model (decision): with the breakaway inverse in front, each loop is a speed demand
driving an angle: an integrator, a lag (motor and link dynamics) and the sample delay,
    y(k) - y(k-1) = a (y(k-1) - y(k-2)) + b1 u(k-1) + b2 u(k-2),
G(z) = (b1 z + b2) / (z (z - 1) (z - a)), by least squares (numpy.linalg.lstsq) on the
differences of the encoder readings. Position: u the wanted link speed (rad/s, CW
positive), y the link encoder. Stiffness: u the wanted speed of s1 + s2, y = m1 - m2
from the motor encoders."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import max_len_seq

from ...errors import CosimError
from . import estimate
from .experiments import _run
from .excitation import TS, table
from .logs import read_csv

BIT = 0.144                      # s per PRBS bit (12 samples)
N_BITS = 36                      # what a Signals table string holds for two channels
LINK_SPEEDS = (0.3, 0.8, 1.5)    # rad/s of the link
SIGMA_SPEEDS = (0.3, 0.7, 1.4)   # rad/s of s1 + s2
WIND_DIR = (+1, -1)


def volts(motor_fit, w, motor, S):
    """The breakaway inverse (as the controller's): voltage for motor speed w (rad/s)."""
    if w == 0.0:
        return 0.0
    s = 1.0 if w > 0 else -1.0
    B = (motor_fit.B_wind0[motor] + motor_fit.G_wind[motor] * S) if s == WIND_DIR[motor] else motor_fit.B_pay[motor]
    return float(s * min(B + motor_fit.kv * abs(w), 12.0))


def prbs(seed, levels, bound=0.6):
    """Wanted speeds per bit: the sign from a 6-bit maximum-length sequence, the level
    from another; a bit that would take the integrated angle beyond +-bound rad is
    turned round (the rig has no position control while it runs)."""
    sgn = max_len_seq(6, state=[int(b) for b in np.binary_repr(seed % 63 + 1, 6)], length=N_BITS)[0]
    lv = max_len_seq(5, state=[int(b) for b in np.binary_repr(seed % 31 + 1, 5)], length=N_BITS)[0]
    mag = np.array(levels)[np.minimum(lv + (np.arange(N_BITS) % 2), len(levels) - 1)]
    w = np.where(sgn > 0, 1.0, -1.0) * mag
    pos = 0.0
    for k in range(N_BITS):
        if abs(pos + w[k] * BIT) > bound:
            w[k] = -w[k]
        pos += w[k] * BIT
    return w


@dataclass
class LoopRecord:
    u: np.ndarray     # wanted speed per sample, rad/s
    y: np.ndarray     # encoder signal per sample, rad


def record(kind, seed, motor_fit, out_dir, plant_sets=None, S_at=25.0, wind_s=0.25):
    """One PRBS record, kind 'position' or 'stiffness'."""
    w = prbs(seed, LINK_SPEEDS if kind == "position" else SIGMA_SPEEDS)
    t0 = round((wind_s + 0.5) / TS) * TS
    times, d1, d2 = [0.0, wind_s], [9.0, 0.0], [-9.0, 0.0]
    for k, wk in enumerate(w):
        if kind == "position":   # link CW (+) wanted: both motors CW (-)
            w1 = w2 = -wk
        else:                    # s1 + s2 up: motor 1 CCW (+), motor 2 CW (-), each half
            w1, w2 = 0.5 * wk, -0.5 * wk
        times.append(round(t0 + k * BIT, 3))
        d1.append(volts(motor_fit, w1, 0, S_at))
        d2.append(volts(motor_fit, w2, 1, S_at))
    t_end = round(t0 + N_BITS * BIT, 3)
    times.append(t_end)
    d1.append(0.0)
    d2.append(0.0)
    sets = {"signals.position_table": table(times, d1), "signals.stiffness_table": table(times, d2),
            "simulation.stop": round((t_end + 0.3) / TS) * TS, "signals.dist_enabled": False,
            **(plant_sets or {})}
    path = _run(estimate.CONFIG, out_dir, sets)
    names, _, data = read_csv(path)
    c = dict(zip(names, data.T))
    sel = (c["time"] >= t0 - 1e-9) & (c["time"] < t_end - 1e-9)
    idx = np.clip(((c["time"][sel] - t0) // BIT).astype(int), 0, N_BITS - 1)
    u = w[idx]
    if kind == "position":
        y = c["plant.theta_measured"][sel]
        if np.max(np.abs(y)) > np.radians(80):
            raise CosimError(str(path), "the PRBS ran the link into a stop", "lower LINK_SPEEDS")
    else:
        y = c["plant.motor_encoder1"][sel] - c["plant.motor_encoder2"][sel]
    return LoopRecord(u, y)


@dataclass
class LoopModel:
    a: float
    b1: float
    b2: float

    def tf(self):
        """python-control discrete transfer function, Ts = 12 ms."""
        import control
        return control.tf([self.b1, self.b2], np.polymul([1.0, 0.0], np.polymul([1.0, -1.0], [1.0, -self.a])), TS)

    def simulate(self, u, y0):
        y = np.zeros(len(u))
        y[:2] = y0[:2]
        for k in range(2, len(u)):
            y[k] = y[k - 1] + self.a * (y[k - 1] - y[k - 2]) + self.b1 * u[k - 1] + self.b2 * u[k - 2]
        return y


def fit(records):
    rows, rhs = [], []
    for r in records:
        dy = np.diff(r.y)
        for k in range(2, len(r.y)):
            rows.append([dy[k - 2], r.u[k - 1], r.u[k - 2]])
            rhs.append(dy[k - 1])
    x, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return LoopModel(*(float(v) for v in x))


def validation_error(model, record):
    """RMS free-run error over the record relative to its range."""
    sim = model.simulate(record.u, record.y)
    return float(np.sqrt(np.mean((sim - record.y) ** 2)) / max(np.ptp(record.y), 1e-12))


def experiment(motor_fit, out_root, plant_sets=None, seeds=(3, 11, 23)):
    """{kind: (model, validation error of the last record)}: the first seeds identify,
    the last validates."""
    out = {}
    for kind in ("position", "stiffness"):
        recs = [record(kind, s, motor_fit, Path(out_root) / "runs" / f"loop_{kind}_{s}", plant_sets) for s in seeds]
        m = fit(recs[:-1])
        out[kind] = (m, validation_error(m, recs[-1]))
    return out
