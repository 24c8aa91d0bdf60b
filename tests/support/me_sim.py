"""fmpy's own simulation of one of our FMUs, as Model Exchange (CVODE) or as
co-simulation, with inputs held over each communication step: the same input
table for both, so the two interfaces can be compared row by row."""
import numpy as np
from fmpy import read_model_description, simulate_fmu

from support.fmu_harness import fmu_path


def held_inputs(h, columns):
    """A structured array fmpy reads as inputs held over each step of h seconds:
    columns[name][k] over [k h, (k + 1) h). Each switch appears twice at its time
    (the value before and after), which fmpy treats as an input event."""
    n = len(next(iter(columns.values())))
    times = np.repeat(np.arange(n + 1) * h, 2)[1:-1]
    rows = np.zeros(len(times), dtype=[("time", float)] + [(c, float) for c in columns])
    rows["time"] = times
    for name, values in columns.items():
        rows[name] = np.repeat(np.asarray(values, float), 2)
    return rows


def enum_items(path, params):
    """Enumeration parameters given by item name as the item's number."""
    md = read_model_description(str(path))
    out = {}
    for name, value in params.items():
        v = next(x for x in md.modelVariables if x.name == name)
        if isinstance(value, str) and v.type == "Enumeration":
            value = next(int(i.value) for i in v.declaredType.items if i.name == value)
        out[name] = value
    return out


def simulate(name, fmi, interface, h, columns, outputs, params=None, rtol=1e-10):
    """Rows at every k h of the outputs; interface "ModelExchange" or "CoSimulation"."""
    path = fmu_path(name, fmi)
    n = len(next(iter(columns.values())))
    res = simulate_fmu(str(path), fmi_type=interface, start_time=0.0, stop_time=n * h,
                       output_interval=h, input=held_inputs(h, columns), output=outputs,
                       start_values=enum_items(path, params or {}), relative_tolerance=rtol,
                       validate=False, record_events=False)
    assert len(res) == n + 1, f"{len(res)} rows, expected {n + 1}: {res['time'][:5]}"
    assert np.allclose(res["time"], np.arange(n + 1) * h, rtol=0, atol=1e-9)
    return {o: np.asarray(res[o], float) for o in outputs}
