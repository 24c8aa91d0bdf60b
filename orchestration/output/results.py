"""The result of a run as numpy arrays, and its files: MAT and metrics.json
(the CSV is streamed by the recorder while the run goes)."""

import json
import re


from ..config.units import display_of


class Result:
    """Recorded time series. result["plant.theta"] -> numpy array,
    result.time, result.names, result.unit(name), result.status."""

    def __init__(self, names, units, data, displays, state, out_dir=None):
        self.names = names
        self.units = dict(zip(names, units))
        self.data = data  # rows x columns, time first
        self._col = {n: i for i, n in enumerate(names)}
        self._displays = displays  # name -> (display unit, factor, offset)
        self.status = state.status
        self.message = state.message
        self.t_end = state.t_end
        self.steps = state.steps
        self.wall_time = state.wall
        self.out_dir = out_dir
        self.metrics = {}
        self.exact = {}  # name -> int64/uint64 array of a 64-bit integer column (data holds float64)
        self.texts = {}  # name -> [str] of a String column, [bytes] of a Binary one (not in names/data)

    @property
    def time(self):
        return self.data[:, 0]

    def __getitem__(self, name):
        if name in self.texts:
            return self.texts[name]
        if name not in self._col:
            raise KeyError(f"'{name}' was not recorded; recorded: {', '.join(self.names)}")
        if name in self.exact:
            return self.exact[name]
        return self.data[:, self._col[name]]

    def __contains__(self, name):
        return name in self._col or name in self.texts

    def unit(self, name):
        return self.units[name]

    def display(self, name):
        return self._displays.get(name)

    def in_display_unit(self, name):
        unit, f, o = self._displays.get(name) or (self.units[name], 1.0, 0.0)
        return self[name] * f + o, unit

    def as_dict(self):
        return {n: self[n] for n in self.names}

    def __repr__(self):
        return (f"<Result {self.status}: {len(self.data)} rows x {len(self.names)} columns, "
                f"t_end = {self.t_end} s>")


def displays_for(plan):
    out = {}
    for cname, v in plan.record:
        info = plan.components[cname].info
        out[f"{cname}.{v.name}"] = display_of(v.unit, v.display_unit, info.units)
    return out


def _mat_name(name):
    name = re.sub(r"\W", "_", name)
    return name if re.match(r"[A-Za-z]", name) else "v_" + name


def write_mat(path, result):
    """time, one struct per component (r.plant.theta), units with the same
    layout, and the run's status."""
    content = {"time": result.time.copy(), "status": result.status, "message": result.message}
    comps, units = {}, {}
    for name in result.names[1:]:
        comp, _, var = name.partition(".")
        comps.setdefault(_mat_name(comp), {})[_mat_name(var)] = result[name].copy()
        units.setdefault(_mat_name(comp), {})[_mat_name(var)] = result.unit(name)
    import numpy as np

    for name, values in result.texts.items():  # cell arrays: char rows, uint8 rows for Binary
        comp, _, var = name.partition(".")
        cells = np.empty(len(values), dtype=object)
        cells[:] = [np.frombuffer(v, dtype=np.uint8) if isinstance(v, bytes) else v for v in values]
        comps.setdefault(_mat_name(comp), {})[_mat_name(var)] = cells
        units.setdefault(_mat_name(comp), {})[_mat_name(var)] = ""
    content.update(comps)
    content["units"] = units
    import scipy.io

    scipy.io.savemat(path, content, long_field_names=True, do_compression=True)


def write_metrics(path, info):
    path.write_text(json.dumps(info, indent=2, allow_nan=True) + "\n", encoding="utf-8")


def run_info(plan, state, config_path):
    sim = plan.config.simulation
    wall = state.wall
    info = {
        "status": state.status,
        "interrupted": state.status == "interrupted",
        "message": state.message,
        "config": str(config_path),
        "algorithm": sim.algorithm,
        "step": sim.step,
        "start": sim.start,
        "stop": sim.stop,
        "t_end": state.t_end,
        "steps": state.steps,
        "run_time_s": wall,
        "steps_per_second": state.steps / wall if wall > 0 else None,
        "step_order": plan.order,
        "step_loop": state.loop,
    }
    if state.realtime is not None:
        info["realtime"] = state.realtime
    if state.c_loop_time is not None:
        info["c_loop_time_s"] = state.c_loop_time
    return info
