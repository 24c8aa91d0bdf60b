"""Numbers that summarize a run: tracking RMSE, peak values, speed.

Without a [metrics] table the usual pairs are found by name: every recorded
X_ref with a recorded X of another component gives an RMSE (theta is called
'position'), and V1/V2 give max |V|."""

import math

import numpy as np

NICE_NAMES = {"theta": "position", "q": "position", "y": "position"}
PEAK_NAMES = ("V1", "V2", "u", "F_dist")


def _var(name):
    return name.partition(".")[2]


def default_metrics(names):
    rmse, peaks = {}, {}
    for ref in names:
        if not _var(ref).endswith("_ref"):
            continue
        base = _var(ref)[:-4]
        for act in names:
            if _var(act) == base and act.partition(".")[0] != ref.partition(".")[0]:
                rmse[NICE_NAMES.get(base, base)] = (ref, act)
    for n in names:
        if _var(n) in PEAK_NAMES:
            peaks[_var(n)] = n
    return rmse, peaks


def _entry(value, unit, display):
    e = {"value": value, "unit": unit}
    if display and display[0] != unit:
        name, f, o = display
        e["display_value"], e["display_unit"] = value * f, name
    return e


def compute(result, cfg_metrics):
    """result: a Result. Returns the metrics dict written to metrics.json."""
    if cfg_metrics.given:
        rmse = {k: (a, b) for k, (a, b, _) in cfg_metrics.rmse.items()}
        peaks = {k: v for k, (v, _) in cfg_metrics.max_abs.items()}
    else:
        rmse, peaks = default_metrics(result.names[1:])
    out = {"rmse": {}, "max_abs": {}}
    for key, (ref, act) in rmse.items():
        e = np.asarray(result[ref]) - np.asarray(result[act])
        value = float(np.sqrt(np.mean(e * e))) if e.size else math.nan
        out["rmse"][key] = {"reference": ref, "actual": act,
                            **_entry(value, result.unit(act), result.display(act))}
    for key, var in peaks.items():
        x = np.asarray(result[var])
        value = float(np.max(np.abs(x))) if x.size else math.nan
        out["max_abs"][key] = {"variable": var, **_entry(value, result.unit(var), None)}
    if "V1" in out["max_abs"] and "V2" in out["max_abs"]:
        out["max_abs"]["V"] = {"variable": "V1, V2", "value": max(out["max_abs"]["V1"]["value"],
                                                                 out["max_abs"]["V2"]["value"]), "unit": "V"}
    return out
