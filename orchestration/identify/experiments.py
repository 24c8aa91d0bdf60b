"""Runs the identification experiments on the virtual rig with the master: each one is a
shipped config (orchestration/configs/identify_*.toml) with its voltage tables set, and
leaves the recorder's CSV where the identification reads it."""

from pathlib import Path

import numpy as np

from ..config_schema import load_config
from ..errors import CosimError
from ..run import CSV_NAME, run_config
from . import excitation
from .logs import read_csv, read_log

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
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


def prbs_run(dV, role, out_root, plant_sets=None, seeds=None):
    """One PRBS experiment at dV ("ident" or "valid": different bit sequences). Tries the
    next register start state when the record reaches a stop. Returns the CSV path."""
    seeds = seeds if seeds is not None else excitation.candidate_seeds(dV)
    order = seeds[0::2] if role == "ident" else seeds[1::2]
    last = None
    for seed in order:
        v1, v2, start, stop = excitation.prbs_tables(dV, seed)
        sets = {"signals.position_table": v1, "signals.stiffness_table": v2,
                "simulation.stop": stop, **(plant_sets or {})}
        run_dir = Path(out_root) / "runs" / f"prbs_dV{dV:g}_{role}"
        path = trim(_run(PRBS_CONFIG, run_dir, sets), start, Path(out_root) / f"prbs_dV{dV:g}_{role}.csv")
        try:
            read_log(path)
            return path
        except CosimError as e:
            last = e
    raise CosimError(f"PRBS experiment dV = {dV:g} V ({role})",
                     f"every candidate sequence saturated the record ({last})",
                     "lower the PRBS levels (identify/excitation.py) or shorten it")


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
