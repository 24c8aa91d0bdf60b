"""SWEEP.toml: which values vary, how, what is kept. Errors name the file and line.

    config = "../paper_5_1_gaham.toml"    # optional: the config when none is given
    [set]                                  # fixed for every run (like --set)
    "simulation.stop" = 20.004
    [grid]                                 # the cartesian product of these axes
    "pid.scheduling" = ["interpolated", "switching"]
    "signals.position_amplitude" = { values = [10, 30], unit = "deg" }
    "signals.stiffness_offset" = { start = 10, stop = 40, step = 10 }   # stop included
    "plant.V_limit" = { start = 6, stop = 12, num = 4 }                 # evenly spaced, ends included
    [random]                               # samples drawn once, with this seed
    seed = 7
    samples = 20
    "plant.r1_dV1" = { distribution = "normal", mean = 0.0122, std = 0.00122 }
    "plant.theta0" = { distribution = "uniform", low = -5, high = 5, unit = "deg" }
    "plant.pad_pole" = { distribution = "log-uniform", low = 10, high = 100 }
    [results]
    metrics = ["rmse.position", "max_abs.V"]   # default: every metric of the config
    keep_csv = false                           # true: each run's results.csv under runs/

Keys may be quoted ("comp.var") or dotted (comp.var); both name the same value.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..config.files import Loc, project_path, read_toml
from ..config.tomllines import key_lines, line_of
from ..errors import CosimError

TOP_KEYS = ("config", "set", "grid", "random", "results")
GRID_KEYS = {"values", "start", "stop", "step", "num", "unit"}
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "log-uniform": ("low", "high")}
RESULT_KEYS = ("metrics", "keep_csv")
# Every run's point is built in memory before the first run (1e6 points of three
# values: 240 MB, 14 s with the digest): larger sweeps are refused while reading.
MAX_RUNS = 1_000_000


@dataclass
class Axis:
    """One varied value: a grid axis (values) or a random draw (distribution)."""

    target: str  # "comp.var" or "simulation.key"
    unit: str | None
    loc: Loc
    values: list | None = None  # grid
    distribution: str | None = None  # random
    args: dict = field(default_factory=dict)

    @property
    def column(self):
        return self.target + (f" [{self.unit}]" if self.unit else "")


@dataclass
class SweepSpec:
    path: Path
    config: Path | None
    fixed: list  # [(target, value, Loc)]
    grid: list  # [Axis]
    random: list  # [Axis]
    seed: int | None
    samples: int
    metrics: list | None  # None: all
    metrics_loc: Loc
    keep_csv: bool
    locs: dict

    def loc(self, *path):
        line = line_of(self.locs, path)
        return Loc(str(self.path), line)

    @property
    def axes(self):
        return self.grid + self.random

    @property
    def n_runs(self):
        n = math.prod(len(a.values) for a in self.grid)
        return n * (self.samples if self.random else 1)


def _err(loc, what, hint=None):
    return CosimError(str(loc), what, hint)


def _number(value, loc, name):
    if isinstance(value, int) and not isinstance(value, bool) and not -2**63 <= value < 2**63:
        raise _err(loc, f"'{name}' = {value} does not fit in a 64-bit integer", "give a smaller number")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(loc, f"'{name}' must be a finite number, not {value!r}", "write a number, e.g. 2.5")
    return value


def _flatten(table, path, is_leaf):
    """{"comp": {"var": spec}} or {"comp.var": spec} -> [(("comp", "var"), spec)]."""
    out = []
    for key, value in table.items():
        p = path + (key,)
        if isinstance(value, dict) and not is_leaf(value):
            out.extend(_flatten(value, p, is_leaf))
        else:
            out.append((p, value))
    return out


def _target(spec, path, prefix):
    target = ".".join(path[len(prefix):])
    loc = spec.loc(*path)
    comp, dot, var = target.partition(".")
    if not dot or not comp or not var:
        raise _err(loc, f"'{target}' is not of the form component.variable",
                   'write e.g. "plant.theta0" = ... or "simulation.stop" = ...')
    return target, loc


def _grid_axis(spec, path, value):
    target, loc = _target(spec, path, ("grid",))
    unit = None
    if isinstance(value, list):
        values = value
    elif isinstance(value, dict):
        extra = set(value) - GRID_KEYS
        if extra:
            raise _err(loc, f"unknown key(s) {', '.join(sorted(extra))} in the grid of '{target}'",
                       "a grid is a list, { values = [...] }, { start, stop, step } or { start, stop, num }; "
                       "each may have a unit")
        unit = value.get("unit")
        if unit is not None and not isinstance(unit, str):
            raise _err(loc, f"the unit of '{target}' must be a string", 'write unit = "deg"')
        if "values" in value:
            if not isinstance(value["values"], list) or {"start", "stop", "step", "num"} & set(value):
                raise _err(loc, f"'{target}': give either values = [...] or a range, not both",
                           "values must be a list")
            values = value["values"]
        else:
            values = _range(value, loc, target)
    else:
        raise _err(loc, f"the grid of '{target}' must be a list or a table, not {value!r}",
                   f'write "{target}" = [1, 2, 3] or {{ start = 1, stop = 3, step = 1 }}; '
                   "a fixed value goes under [set]")
    if not values:
        raise _err(loc, f"the grid of '{target}' is empty", "give at least one value")
    for v in values:
        if isinstance(v, (list, dict)) or (isinstance(v, float) and not math.isfinite(v)):
            raise _err(loc, f"grid value {v!r} of '{target}' is not a single finite number, string or boolean",
                       "give plain values; a unit goes once beside them: { values = [...], unit = \"deg\" }")
        if isinstance(v, int) and not -2**63 <= v < 2**63:
            raise _err(loc, f"grid value {v} of '{target}' does not fit in a 64-bit integer",
                       "give a smaller whole number, or a float")
    return Axis(target, unit, loc, values=list(values))


def _range(value, loc, target):
    missing = [k for k in ("start", "stop") if k not in value]
    if missing or ("step" in value) == ("num" in value):
        raise _err(loc, f"the range of '{target}' needs start, stop and exactly one of step or num",
                   "e.g. { start = 10, stop = 40, step = 10 } (stop included) or { start = 0, stop = 1, num = 5 }")
    start, stop = _number(value["start"], loc, "start"), _number(value["stop"], loc, "stop")
    if "num" in value:
        num = value["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise _err(loc, f"num = {num!r} in the range of '{target}' must be a whole number >= 1",
                       "num is how many evenly spaced values, ends included")
        if num > MAX_RUNS:
            raise _err(loc, f"num = {num} in the range of '{target}' is more than {MAX_RUNS} values",
                       "use a smaller num, or split the sweep")
        if num == 1:
            return [start]
        if not math.isfinite(stop - start):
            raise _err(loc, f"the range of '{target}' from {start:g} to {stop:g} is too wide to compute",
                       "give bounds whose difference is a finite number")
        return [start + (stop - start) * k / (num - 1) for k in range(num)]
    step = _number(value["step"], loc, "step")
    if step == 0:
        raise _err(loc, f"the range of '{target}' has step = 0", "give a step that goes from start towards stop")
    if (stop - start) * step < 0:
        raise _err(loc, f"the range of '{target}' goes from {start:g} to {stop:g} with step {step:g}: "
                        "the step has the wrong sign", f"use step = {-step:g}")
    count = (stop - start) / step * (1 + 1e-12) + 1e-9  # inf when the bounds are too far apart
    if not count + 1 <= MAX_RUNS:
        raise _err(loc, f"the range of '{target}' from {start:g} to {stop:g} with step {step:g} has more "
                        f"than {MAX_RUNS} values", "use a larger step, or split the sweep")
    n = math.floor(count)
    all_int = all(isinstance(x, int) for x in (start, step))
    return [start + k * step if all_int else float(start + k * step) for k in range(n + 1)]


def _random_axis(spec, path, value):
    target, loc = _target(spec, path, ("random",))
    if not isinstance(value, dict) or "distribution" not in value:
        raise _err(loc, f"'{target}' under [random] must be a table with a distribution",
                   f'write "{target}" = {{ distribution = "uniform", low = 0, high = 1 }}; '
                   "lists of values go under [grid]")
    dist = value["distribution"]
    if dist not in DISTRIBUTIONS:
        raise _err(loc, f"unknown distribution {dist!r} for '{target}'",
                   f"use one of: {', '.join(DISTRIBUTIONS)}")
    need = DISTRIBUTIONS[dist]
    extra = set(value) - {"distribution", "unit", *need}
    if extra or any(k not in value for k in need):
        raise _err(loc, f"a {dist} distribution takes {' and '.join(need)} (and optionally unit); "
                        f"'{target}' has {', '.join(sorted(set(value) - {'distribution'})) or 'nothing'}",
                   f"write {{ distribution = \"{dist}\", {need[0]} = ..., {need[1]} = ... }}")
    args = {k: float(_number(value[k], loc, k)) for k in need}
    a, b = (args[k] for k in need)
    if dist == "normal" and b < 0:
        raise _err(loc, f"'{target}': std = {b:g} must be >= 0", "give a standard deviation >= 0")
    if dist != "normal" and not a < b:
        raise _err(loc, f"'{target}': low = {a:g} must be below high = {b:g}", "swap or widen the bounds")
    if dist == "uniform" and not math.isfinite(b - a):
        raise _err(loc, f"'{target}': the bounds {a:g} to {b:g} are too far apart to draw from",
                   "give bounds whose difference is a finite number")
    if dist == "log-uniform" and a <= 0:
        raise _err(loc, f"'{target}': a log-uniform distribution needs low > 0, not {a:g}",
                   "use a uniform distribution for ranges that include 0")
    unit = value.get("unit")
    if unit is not None and not isinstance(unit, str):
        raise _err(loc, f"the unit of '{target}' must be a string", 'write unit = "deg"')
    return Axis(target, unit, loc, distribution=dist, args=args)


def _is_grid_leaf(v):
    # {values|start|stop|...} of one value, not {"start": [...]} of simulation.start
    return set(v) <= GRID_KEYS and all(not isinstance(x, (dict, list)) for k, x in v.items() if k != "values")


def _is_random_leaf(v):
    return isinstance(v.get("distribution"), str)


def _is_value_leaf(v):
    return "value" in v and set(v) <= {"value", "unit"}


def load_spec(path):
    """Read and check a sweep file; returns a SweepSpec."""
    path = Path(path)
    data, text = read_toml(path, "sweep")
    spec = SweepSpec(path, None, [], [], [], None, 1, None, Loc(str(path)), False, key_lines(text))
    for key in data:
        if key not in TOP_KEYS:
            raise _err(spec.loc(key), f"unknown key '{key}' in a sweep file", f"known keys: {', '.join(TOP_KEYS)}")
    for key in ("set", "grid", "random", "results"):
        if key in data and not isinstance(data[key], dict):
            raise _err(spec.loc(key), f"'{key}' must be a table", f"write [{key}] on its own line")
    if "config" in data:
        if not isinstance(data["config"], str):
            raise _err(spec.loc("config"), "'config' must be a file name", 'write config = "my.toml"')
        c = project_path(data["config"])  # "@configs/NAME.toml": a shipped config
        spec.config = c if c.is_absolute() else path.resolve().parent / c
    for p, v in _flatten(data.get("set", {}), ("set",), _is_value_leaf):
        target, loc = _target(spec, p, ("set",))
        spec.fixed.append((target, v, loc))
    spec.grid = [_grid_axis(spec, p, v) for p, v in _flatten(data.get("grid", {}), ("grid",), _is_grid_leaf)]
    rnd = dict(data.get("random", {}))
    seed, samples = rnd.pop("seed", None), rnd.pop("samples", None)
    spec.random = [_random_axis(spec, p, v) for p, v in _flatten(rnd, ("random",), _is_random_leaf)]
    if spec.random:
        if seed is None:
            raise _err(spec.loc("random"), "random samples need a seed (a distribution without a seed "
                                           "would give other runs every time)",
                       "add seed = 1 (any whole number) under [random]")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise _err(spec.loc("random", "seed"), f"seed = {seed!r} must be a whole number >= 0", "e.g. seed = 1")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise _err(spec.loc("random", "samples") if samples is not None else spec.loc("random"),
                       f"samples = {samples!r}: [random] needs samples, a whole number >= 1",
                       "e.g. samples = 100")
        spec.seed, spec.samples = seed, samples
    elif seed is not None or samples is not None:
        raise _err(spec.loc("random"), "[random] has a seed or samples but no distribution",
                   'add e.g. "plant.theta0" = { distribution = "uniform", low = 0, high = 0.1 }')
    if not spec.axes:
        raise _err(Loc(str(path)), "the sweep varies nothing", "add a [grid] or [random] table")
    seen = {}
    for a in spec.axes:
        if a.target in seen:
            raise _err(a.loc, f"'{a.target}' is varied twice (first at {seen[a.target]})", "vary each value once")
        seen[a.target] = a.loc
    for target, _, loc in spec.fixed:
        if target in seen:
            raise _err(loc, f"'{target}' is both fixed under [set] and varied at {seen[target]}", "keep one")
    res = data.get("results", {})
    for key in res:
        if key not in RESULT_KEYS:
            raise _err(spec.loc("results", key), f"unknown key '{key}' under [results]",
                       f"known keys: {', '.join(RESULT_KEYS)}")
    if "metrics" in res:
        m = res["metrics"]
        spec.metrics_loc = spec.loc("results", "metrics")
        if not isinstance(m, list) or not all(isinstance(x, str) for x in m):
            raise _err(spec.metrics_loc, "metrics must be a list of names", 'write metrics = ["rmse.position"]')
        spec.metrics = m
    if "keep_csv" in res:
        if not isinstance(res["keep_csv"], bool):
            raise _err(spec.loc("results", "keep_csv"), "keep_csv must be true or false", "write keep_csv = true")
        spec.keep_csv = res["keep_csv"]
    if spec.n_runs > MAX_RUNS:
        raise _err(Loc(str(path)), f"the sweep has {spec.n_runs} runs (more than {MAX_RUNS})",
                   "split it into several sweeps")
    return spec
