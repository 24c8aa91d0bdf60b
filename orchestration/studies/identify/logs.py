"""Experiment logs in the recorder's CSV format (a names row, a units row, then rows of
numbers), checked before use: every problem names the file and the column."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import CosimError

TS = 0.012
MIN_SAMPLES = 200          # 2.4 s at 12 ms: fewer cannot fit and validate a model
THETA_LIMIT_DEG = 90.0
SATURATION_MARGIN_DEG = 1.0  # a record reaching within 1 deg of a stop is saturated


@dataclass
class Log:
    path: Path
    time: np.ndarray
    V1: np.ndarray
    V2: np.ndarray
    theta_deg: np.ndarray   # what the identification sees: the encoder reading if logged
    theta_column: str
    columns: dict           # name -> array (every column of the file)

    @property
    def u(self):
        """The single input voltage: the leading motor's voltage, + for motor 1."""
        return np.where(self.V1 >= self.V2, self.V1, -self.V2)

    @property
    def dV(self):
        return np.abs(self.V1 - self.V2)


def _column(path, names, data, wanted):
    for name in wanted:
        if name in names:
            return name, data[:, names.index(name)]
    raise CosimError(str(path), f"no column {' or '.join(repr(w) for w in wanted)}",
                     f"columns are: {', '.join(names)}; log the rig with these names"
                     " (time, the motor voltages V1 and V2, the link encoder theta_measured and"
                     " both motor encoders motor_encoder1, motor_encoder2)")


def read_csv(path):
    """(names, units, data) of a recorder CSV."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as e:
        raise CosimError(str(path), f"cannot read the log: {e.strerror}", "give an existing CSV file")
    if len(lines) < 3:
        raise CosimError(str(path), "not a recorder CSV: it needs a names row, a units row and data",
                         "write logs with `cosim run` or in the same format")
    names = [n.strip() for n in lines[0].split(",")]
    units = [u.strip() for u in lines[1].split(",")]
    rows = []
    for k, line in enumerate(lines[2:], start=3):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(names):
            raise CosimError(f"{path}:{k}", f"{len(cells)} values for {len(names)} columns",
                             "every row needs one value per column")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise CosimError(f"{path}:{k}", "a value is not a number", "write numbers only") from None
    return names, units, np.array(rows, dtype=float).reshape(-1, len(names))


def read_log(path, prefix="plant."):
    """A checked experiment log: the input voltages and the link angle (deg)."""
    path = Path(path)
    names, units, data = read_csv(path)
    tname, t = _column(path, names, data, ["time"])
    v1name, V1 = _column(path, names, data, [prefix + "V1", "V1"])
    v2name, V2 = _column(path, names, data, [prefix + "V2", "V2"])
    thname, th = _column(path, names, data, [prefix + "theta_measured", prefix + "theta",
                                             "theta_measured", "theta"])
    # a rig log carries both motor encoders: the stiffness estimate (motor encoders and link
    # encoder) is identified from the same records, and a log without them is from another set-up
    for k in (1, 2):
        _column(path, names, data, [f"{prefix}motor_encoder{k}", f"motor_encoder{k}"])
    unit = units[names.index(thname)]
    if unit not in ("rad", "deg"):
        raise CosimError(f"{path}, column '{thname}'", f"unit '{unit}' is not an angle",
                         "log the link angle in rad (the FMU's unit) or deg")
    theta_deg = np.degrees(th) if unit == "rad" else th
    for name, col in ((tname, t), (v1name, V1), (v2name, V2), (thname, theta_deg)):
        bad = ~np.isfinite(col)
        if bad.any():
            k = int(np.argmax(bad))
            raise CosimError(f"{path}, column '{name}'",
                             f"{int(bad.sum())} value(s) are NaN or infinite (first at row {k + 3})",
                             "remove or repair those rows before identifying")
    if len(t) < MIN_SAMPLES:
        raise CosimError(f"{path}, column '{tname}'",
                         f"only {len(t)} samples: the identification needs at least {MIN_SAMPLES}"
                         f" ({MIN_SAMPLES * TS:g} s at 12 ms)", "record a longer experiment")
    dt = np.diff(t)
    if np.any(np.abs(dt - TS) > 1e-6):
        k = int(np.argmax(np.abs(dt - TS) > 1e-6))
        raise CosimError(f"{path}, column '{tname}'",
                         f"samples are not 12 ms apart (row {k + 4}: step {dt[k]:.6g} s)",
                         "log at the 12 ms sample time the models are identified at")
    over = np.abs(theta_deg) >= THETA_LIMIT_DEG - SATURATION_MARGIN_DEG
    if over.any():
        k = int(np.argmax(over))
        raise CosimError(f"{path}, column '{thname}'",
                         f"the link reaches {theta_deg[k]:.1f} deg at t = {t[k]:.3f} s: the record is"
                         " saturated by a stop (the limit switches cut the motors)",
                         "shorten the PRBS or lower its amplitude so the link stays inside +-89 deg")
    return Log(path, t, V1, V2, theta_deg, thname, dict(zip(names, data.T)))


def check_dv(log, dV, tol=0.05):
    """The log holds experiment dV (the voltage difference while the motors run)."""
    got = log.dV[np.abs(log.u) > 0]
    if got.size == 0 or np.median(got) == 0:
        raise CosimError(f"{log.path}, columns 'V1', 'V2'", "the motors never run in this log",
                         "log a PRBS experiment")
    med = float(np.median(got))
    if abs(med - dV) > tol:
        raise CosimError(f"{log.path}, columns 'V1', 'V2'",
                         f"the log's voltage difference is {med:.3g} V, not the dV = {dV:g} V asked for",
                         f"available: this log is for dV = {med:.3g} V")
    return med
