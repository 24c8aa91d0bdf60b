"""Runs the identification experiments on the virtual rig with the master: each one is a
shipped config (orchestration/configs/identify_*.toml) with its voltage tables set, and
leaves the recorder's CSV where the identification reads it."""

from pathlib import Path

import numpy as np

from ...config.schema import load_config
from ...errors import CosimError
from ...run import CSV_NAME, run_config
from . import excitation
from .logs import read_csv, read_log

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
PRBS_CONFIG = CONFIGS / "identify_prbs.toml"
STIFFNESS_CONFIG = CONFIGS / "identify_stiffness.toml"
CSV = CSV_NAME


def _run(config, out, sets):
    cfg = load_config(config)
    for target, value in sets.items():
        cfg.set(target, value, where=f"cosim identify ({target})")
    run_config(cfg, out=out)
    return Path(out) / CSV


def trim(src, start, dst):
    """The experiment's log from `start` on (the data the identification uses), time
    counted from there, in the recorder's format."""
    names, units, data = read_csv(src)
    keep = data[data[:, 0] >= start - 1e-9]
    keep[:, 0] -= keep[0, 0]
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    with open(dst, "w", encoding="utf-8") as f:
        f.write(",".join(names) + "\n" + ",".join(units) + "\n")
        np.savetxt(f, keep, fmt="%.15g", delimiter=",")
    return dst


def prbs_run(dV, name, out_root, seed, plant_sets=None):
    """One PRBS experiment at dV with the register start state `seed`; the trimmed log
    goes to out_root/<name>.csv. Returns its path (read_log refuses a saturated one)."""
    v1, v2, start, stop = excitation.prbs_tables(dV, seed)
    sets = {"signals.position_table": v1, "signals.stiffness_table": v2,
            "simulation.stop": stop, **(plant_sets or {})}
    csv = _run(PRBS_CONFIG, Path(out_root) / "runs" / name, sets)
    return trim(csv, start, Path(out_root) / f"{name}.csv")


def prbs_set(dV, out_root, n_ident=3, n_valid=2, plant_sets=None):
    """The PRBS logs of one dV: n_ident identification and n_valid validation records,
    each from a different bit sequence; sequences whose record reaches a stop are skipped.
    Returns (ident paths, valid paths)."""
    paths, tried = [], []
    for seed in excitation.candidate_seeds(dV, count=4 * (n_ident + n_valid)):
        k = len(paths)
        role = f"ident{k + 1}" if k < n_ident else f"valid{k - n_ident + 1}"
        path = prbs_run(dV, f"prbs_dV{dV:g}_{role}", out_root, seed, plant_sets)
        try:
            read_log(path)
        except CosimError as e:
            tried.append(e.what)
            continue
        paths.append(path)
        if len(paths) == n_ident + n_valid:
            return paths[:n_ident], paths[n_ident:]
    raise CosimError(f"PRBS experiments at dV = {dV:g} V",
                     f"only {len(paths)} of {n_ident + n_valid} records stayed inside the stops"
                     + (f" (last: {tried[-1]})" if tried else ""),
                     "lower the PRBS levels (identify/excitation.py) or shorten the records")


def stiffness_run(dV, direction, force, out_dir, plant_sets=None):
    """One stiffness point: motion at dV ending in `direction`, then the tip force
    +force during [t_m + 1.5, t_m + 3) s (0 before and after). Returns the CSV path."""
    v1, v2, t_motion = excitation.stiffness_tables(dV, direction)
    start = round((t_motion + 1.5) / excitation.TS) * excitation.TS
    sets = {"signals.position_table": v1, "signals.stiffness_table": v2,
            "signals.dist_amplitude": float(force), "signals.dist_start": start,
            "signals.dist_duration": 1.5, "signals.dist_period": 0.0,
            "simulation.stop": round((start + 3.0) / excitation.TS) * excitation.TS,
            **(plant_sets or {})}
    return _run(STIFFNESS_CONFIG, out_dir, sets), start
