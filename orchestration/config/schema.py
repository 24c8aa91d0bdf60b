"""The config format: which keys exist, their types, and the objects they become.

Checks here need only the config text; checks that need the FMUs are in
system/plan.py."""

import copy
import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .files import Loc, load_located, project_path
from .me_options import ME_KEYS, MeOptions, parse_me_options
from ..errors import CosimError

NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
CONNECTION_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*->\s*([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*$")
ALGORITHMS = ("gauss-seidel", "jacobi", "sequential")
TIME_POINTS = ("product", "decimal")  # execution/time_grid.py
DEFAULT_STEP = 0.012  # the paper's HIL sample time

TOP_KEYS = ("include", "simulation", "components", "connections", "record", "outputs", "metrics", "plot", "swap")
SIM_KEYS = ("start", "stop", "step", "algorithm", "realtime", "realtime_priority", "time_points")
COMPONENT_KEYS = ("fmu", "parameters", "start", "description", "interface") + ME_KEYS
CONNECTION_KEYS = ("connect", "gain", "offset", "delay", "convert")
RECORD_KEYS = ("interval", "variables")
OUTPUT_KEYS = ("csv", "mat", "metrics", "plots")
METRIC_KEYS = ("rmse", "max_abs")
PLOT_KEYS = ("file", "title", "variables", "ylabel")


@dataclass
class Setting:
    """A parameter or start value as written: value, optional unit, where."""

    value: object
    unit: str | None
    loc: Loc


@dataclass
class ComponentConfig:
    name: str
    fmu: Path
    parameters: dict
    start: dict
    loc: Loc
    fmu_loc: Loc
    interface: str | None = None  # "cs" | "me"; None: co-simulation when the FMU has it
    me: MeOptions = field(default_factory=MeOptions)  # the integration settings of interface = "me"


@dataclass
class ConnectionConfig:
    src_comp: str
    src_var: str
    dst_comp: str
    dst_var: str
    gain: float
    offset: float
    transformed: bool  # the config gave gain or offset
    loc: Loc
    delay: int = 0  # communication steps between the source's output and the input (0 or 1)
    convert: bool = False  # integer types of different ranges: every value range-checked

    @property
    def src_name(self):
        """The source as "comp.var" (system/plan.py's Connection.src is the Variable)."""
        return f"{self.src_comp}.{self.src_var}"

    @property
    def dst_name(self):
        return f"{self.dst_comp}.{self.dst_var}"


@dataclass
class SimulationConfig:
    start: float
    stop: float
    step: float
    algorithm: str
    realtime: bool
    locs: dict
    time_points: str = "product"
    realtime_priority: int = 0  # SCHED_FIFO priority of the stepping thread in real time; 0: the default policy
    given: set = field(default_factory=set)  # keys the config (or --set) gave: they win over DefaultExperiment

    @property
    def n_steps(self):
        return int(round((self.stop - self.start) / self.step))


@dataclass
class RecordConfig:
    interval: float | None
    variables: list | None  # None: all outputs
    loc: Loc
    interval_loc: Loc
    variable_locs: list


@dataclass
class OutputsConfig:
    csv: bool = True
    mat: bool = True
    metrics: bool = True
    plots: bool = True


@dataclass
class MetricsConfig:
    rmse: dict = field(default_factory=dict)  # name -> (reference, actual, Loc)
    max_abs: dict = field(default_factory=dict)  # name -> (variable, Loc)
    given: bool = False


@dataclass
class PlotConfig:
    file: str
    title: str
    variables: list
    ylabel: str | None
    loc: Loc


@dataclass
class Config:
    path: Path
    name: str
    simulation: SimulationConfig
    components: dict
    connections: list
    record: RecordConfig
    outputs: OutputsConfig
    metrics: MetricsConfig
    plots: list
    overrides: list = field(default_factory=list)  # (comp, var, Setting)
    swaps: list = field(default_factory=list)  # config/swap.py Swap, in the order made

    def swap(self, comp, fmu, where="swap"):
        """Replace component comp's FMU (connections kept); what the new FMU lacks is
        dropped (config/swap.py). Returns the Swap; its warning() lists the drops."""
        from .swap import swap_component

        return swap_component(self, comp, fmu, where)

    def copy(self):
        return copy.deepcopy(self)

    def set(self, target, value, where="override"):
        """Override one value: "comp.var" (parameter or start value) or
        "simulation.key". A str value is read as a TOML value when it is one
        (so "2.5" is a number), else kept as a string."""
        loc = Loc(where)
        if isinstance(value, str):
            value = parse_value_text(value)
        comp, dot, var = target.partition(".")
        if not dot or not var or not comp:
            raise CosimError(where, f"'{target}' is not of the form component.variable",
                             "write e.g. --set plant.stiffness0=20")
        if comp == "simulation":
            _set_simulation(self.simulation, var, value, loc)
            return
        if comp not in self.components:
            raise CosimError(where, f"no component '{comp}' in the config",
                             f"components are: {', '.join(self.components) or 'none'}")
        self.overrides.append((comp, var, _setting(value, loc, f"{target}")))


def parse_value_text(text):
    try:
        return tomllib.loads("v = " + text)["v"]
    except tomllib.TOMLDecodeError:
        return text


# -- helpers ------------------------------------------------------------------

def _kind(value):
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _check_table(table, doc, path, what):
    if not isinstance(table, dict):
        raise CosimError(str(doc.loc(*path)), f"{what} must be a table, not {_kind(table)}",
                         f"write it as [{'.'.join(map(str, path))}]")


def _check_keys(table, known, doc, path, what):
    _check_table(table, doc, path, what)
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"known keys: {', '.join(known)}"
            if key == "connections" and path:
                hint = "'connections' belongs at the top of the file, before the first [table]"
            raise CosimError(str(doc.loc(*path, key)), f"unknown key '{key}' in {what}", hint)


def _number(value, loc, name):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CosimError(str(loc), f"'{name}' must be a number, not {_kind(value)}", f"write e.g. {name} = 1.0")
    if not math.isfinite(value):
        raise CosimError(str(loc), f"'{name}' must be finite, not {value}", "give a finite number")
    return float(value)


def _bool(value, loc, name):
    if not isinstance(value, bool):
        raise CosimError(str(loc), f"'{name}' must be true or false, not {_kind(value)}", f"write {name} = true")
    return value


def _string(value, loc, name):
    if not isinstance(value, str):
        raise CosimError(str(loc), f"'{name}' must be a string, not {_kind(value)}", f'write {name} = "..."')
    return value


def _string_list(value, loc, name):
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise CosimError(str(loc), f"'{name}' must be an array of strings", f'write {name} = ["comp.var", ...]')
    return value


def _setting(value, loc, name):
    unit = None
    if isinstance(value, dict):
        extra = set(value) - {"value", "unit"}
        if "value" not in value or extra:
            raise CosimError(str(loc), f"'{name}' as a table takes exactly 'value' and optionally 'unit'",
                             f'write {name} = {{ value = 30, unit = "deg" }}')
        unit = _string(value.get("unit"), loc, f"{name}.unit") if "unit" in value else None
        value = value["value"]
    if not isinstance(value, (bool, int, float, str)):
        raise CosimError(str(loc), f"'{name}' must be a number, boolean or string, not {_kind(value)}",
                         "give a single value")
    return Setting(value, unit, loc)


# -- sections -----------------------------------------------------------------

def _set_simulation(sim, key, value, loc):
    _assign_simulation(sim, key, value, loc)
    if {"stop", "step"} <= sim.given:  # else checked once the FMUs' DefaultExperiment is known
        check_timing(sim)


def _assign_simulation(sim, key, value, loc):
    if key not in SIM_KEYS:
        raise CosimError(str(loc), f"unknown simulation key '{key}'", f"known keys: {', '.join(SIM_KEYS)}")
    if key in ("start", "stop", "step"):
        setattr(sim, key, _number(value, loc, key))
    elif key == "algorithm":
        algo = _string(value, loc, key)
        if algo not in ALGORITHMS:
            raise CosimError(str(loc), f"unknown algorithm '{algo}'", f"use one of: {', '.join(ALGORITHMS)}")
        sim.algorithm = algo
    elif key == "time_points":
        kind = _string(value, loc, key)
        if kind not in TIME_POINTS:
            raise CosimError(str(loc), f"unknown time_points '{kind}'", f"use one of: {', '.join(TIME_POINTS)}")
        sim.time_points = kind
    elif key == "realtime_priority":
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 99:
            raise CosimError(str(loc), f"'realtime_priority' must be an integer 0 to 99, not {value!r}",
                             "write e.g. realtime_priority = 20 (SCHED_FIFO; 0: the default scheduling)")
        sim.realtime_priority = value
    else:
        sim.realtime = _bool(value, loc, key)
    sim.locs[key] = loc
    sim.given.add(key)


def check_timing(sim):
    step_loc = str(sim.locs.get("step"))
    if sim.step <= 0:
        raise CosimError(step_loc, f"step = {sim.step:g} s: the communication step must be > 0",
                         "use e.g. step = 0.012")
    if sim.stop <= sim.start:
        raise CosimError(str(sim.locs.get("stop")), f"stop = {sim.stop:g} s is not after start = {sim.start:g} s",
                         "make stop larger than start")
    n = (sim.stop - sim.start) / sim.step
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise CosimError(step_loc, f"step = {sim.step:g} s does not divide stop - start = {sim.stop - sim.start:g} s "
                         f"({n:.6g} steps)", f"choose stop = {sim.start + math.ceil(n) * sim.step:.10g} "
                         "or a step that divides the duration")


def _simulation(doc):
    raw = doc.data.get("simulation")
    if raw is None:
        raise CosimError(str(doc.default), "missing [simulation] table", "add [simulation] with at least stop = ...")
    _check_keys(raw, SIM_KEYS, doc, ("simulation",), "[simulation]")
    locs = {k: doc.loc("simulation", k) for k in SIM_KEYS}
    # stop None: the FMUs' DefaultExperiment gives it (system/plan.py), or the plan refuses the config
    sim = SimulationConfig(0.0, None, DEFAULT_STEP, "gauss-seidel", False, locs)
    for key in SIM_KEYS:
        if key in raw:
            _assign_simulation(sim, key, raw[key], locs[key])
    if {"stop", "step"} <= sim.given:  # else checked once the FMUs' DefaultExperiment is known
        check_timing(sim)
    return sim


def _values(doc, raw, path, name):
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise CosimError(str(doc.loc(*path)), f"'{name}' must be a table of name = value",
                         f"write [{'.'.join(path)}] with one line per value")
    return {k: _setting(v, doc.loc(*path, k), f"{name}.{k}") for k, v in raw.items()}


def _components(doc):
    raw = doc.data.get("components")
    if not raw:
        raise CosimError(str(doc.default), "the config has no components",
                         'add [components.name] with fmu = "path/to/Model.fmu"')
    if not isinstance(raw, dict):
        raise CosimError(str(doc.loc("components")), "'components' must be a table", "write [components.name]")
    comps = {}
    for name, table in raw.items():
        path = ("components", name)
        if not NAME_RE.match(name):
            raise CosimError(str(doc.loc(*path)), f"component name '{name}' is not a plain identifier",
                             "use letters, digits and _ only (it is the prefix in 'name.variable')")
        if name == "simulation":
            raise CosimError(str(doc.loc(*path)), "a component cannot be named 'simulation'", "rename it")
        _check_keys(table, COMPONENT_KEYS, doc, path, f"[components.{name}]")
        if "fmu" not in table:
            raise CosimError(str(doc.loc(*path)), f"component '{name}' has no 'fmu'",
                             'add fmu = "path/to/Model.fmu" (relative to the config file)')
        fmu = Path(_string(table["fmu"], doc.loc(*path, "fmu"), "fmu"))
        comps[name] = ComponentConfig(
            name, fmu,
            _values(doc, table.get("parameters"), path + ("parameters",), "parameters"),
            _values(doc, table.get("start"), path + ("start",), "start"),
            doc.loc(*path), doc.loc(*path, "fmu"),
            _string(table["interface"], doc.loc(*path, "interface"), "interface") if "interface" in table else None,
            parse_me_options(table, lambda k, p=path: doc.loc(*p, k), name))
    return comps


def parse_connections(doc):
    """The `connections` array of one file -> [ConnectionConfig]."""
    raw = doc.data.get("connections", [])
    if not isinstance(raw, list):
        raise CosimError(str(doc.loc("connections")), "'connections' must be an array",
                         'write connections = ["a.y -> b.u", ...]')
    out = []
    for n, item in enumerate(raw):
        loc = doc.loc("connections", n)
        gain, offset, transformed, delay, convert = 1.0, 0.0, False, 0, False
        if isinstance(item, dict):
            _check_keys(item, CONNECTION_KEYS, doc, ("connections", n), "a connection")
            if "connect" not in item:
                raise CosimError(str(loc), "connection table has no 'connect'",
                                 'write { connect = "a.y -> b.u", gain = 2.0 }')
            transformed = "gain" in item or "offset" in item
            gain = _number(item.get("gain", 1.0), loc, "gain")
            offset = _number(item.get("offset", 0.0), loc, "offset")
            text = _string(item["connect"], loc, "connect")
            delay = item.get("delay", 0)
            if isinstance(delay, bool) or delay not in (0, 1):
                raise CosimError(str(loc), f"connection delay = {delay!r}: must be 0 or 1 (steps)",
                                 "write delay = 1 for a connection that carries the value of the "
                                 "previous communication point (one sample of I/O latency)")
            convert = _bool(item.get("convert", False), loc, "convert")
        elif isinstance(item, str):
            text = item
        else:
            raise CosimError(str(loc), f"a connection must be a string or a table, not {_kind(item)}",
                             'write "a.y -> b.u"')
        m = CONNECTION_RE.match(text)
        if not m:
            raise CosimError(str(loc), f"cannot read connection '{text}'",
                             'write it as "component.output -> component.input"')
        out.append(ConnectionConfig(*m.groups(), gain, offset, transformed, loc, delay, convert))
    return out


def _record(doc):
    raw = doc.data.get("record", {})
    _check_keys(raw, RECORD_KEYS, doc, ("record",), "[record]")
    interval = raw.get("interval")
    if interval is not None:
        interval = _number(interval, doc.loc("record", "interval"), "interval")
    variables = raw.get("variables")
    locs = []
    if variables is not None:
        variables = _string_list(variables, doc.loc("record", "variables"), "variables")
        locs = [doc.loc("record", "variables", n) for n in range(len(variables))]
    return RecordConfig(interval, variables, doc.loc("record"), doc.loc("record", "interval"), locs)


def _outputs(doc):
    raw = doc.data.get("outputs", {})
    _check_keys(raw, OUTPUT_KEYS, doc, ("outputs",), "[outputs]")
    return OutputsConfig(**{k: _bool(v, doc.loc("outputs", k), k) for k, v in raw.items()})


def _metrics(doc):
    raw = doc.data.get("metrics")
    if raw is None:
        return MetricsConfig()
    _check_keys(raw, METRIC_KEYS, doc, ("metrics",), "[metrics]")
    m = MetricsConfig(given=True)
    rmse = raw.get("rmse", {})
    _check_table(rmse, doc, ("metrics", "rmse"), "[metrics.rmse]")
    for name, pair in rmse.items():
        loc = doc.loc("metrics", "rmse", name)
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair)):
            raise CosimError(str(loc), f"rmse '{name}' must be [reference, actual]",
                             f'write {name} = ["signals.theta_ref", "plant.theta"]')
        m.rmse[name] = (pair[0], pair[1], loc)
    max_abs = raw.get("max_abs", {})
    _check_table(max_abs, doc, ("metrics", "max_abs"), "[metrics.max_abs]")
    for name, var in max_abs.items():
        loc = doc.loc("metrics", "max_abs", name)
        m.max_abs[name] = (_string(var, loc, name), loc)
    return m


def _plots(doc):
    raw = doc.data.get("plot", [])
    if not isinstance(raw, list):
        raise CosimError(str(doc.loc("plot")), "'plot' must be an array of tables", "write [[plot]] sections")
    plots = []
    for n, item in enumerate(raw):
        path = ("plot", n)
        _check_keys(item, PLOT_KEYS, doc, path, "[[plot]]")
        loc = doc.loc(*path)
        for key in ("file", "variables"):
            if key not in item:
                raise CosimError(str(loc), f"[[plot]] has no '{key}'",
                                 'give file = "name.png" and variables = ["comp.var", ...]')
        file = _string(item["file"], doc.loc(*path, "file"), "file")
        if not file.endswith(".png") or "/" in file:
            raise CosimError(str(doc.loc(*path, "file")), f"plot file '{file}' must be a plain name ending in .png",
                             'write e.g. file = "position.png"')
        plots.append(PlotConfig(file, _string(item.get("title", file[:-4]), loc, "title"),
                                _string_list(item["variables"], doc.loc(*path, "variables"), "variables"),
                                _string(item["ylabel"], loc, "ylabel") if "ylabel" in item else None, loc))
    return plots


def _swaps(doc, cfg):
    """A config's [swap] table: component = "path/to/Other.fmu" (relative to the file that
    says it), applied over what its includes define."""
    from .swap import swap_component

    raw = doc.data.get("swap", {})
    _check_table(raw, doc, ("swap",), "[swap]")
    for comp, fmu in raw.items():
        loc = doc.loc("swap", comp)
        swap_component(cfg, comp, Path(_string(fmu, loc, comp)), loc, keep_file=loc.file)
    return cfg


def load_config(path):
    """Read and check a config file (with its includes) -> Config."""
    path = project_path(path)
    doc, connections = load_located(path, parse_connections)
    _check_keys(doc.data, TOP_KEYS, doc, (), "the config")
    return _swaps(doc, Config(
        path=path, name=path.stem,
        simulation=_simulation(doc),
        components=_components(doc),
        connections=connections,
        record=_record(doc),
        outputs=_outputs(doc),
        metrics=_metrics(doc),
        plots=_plots(doc),
    ))
