"""Check a config against its FMUs and resolve it into a Plan the master runs:
every variable exists, connections go output -> input with the same type and
compatible units, values fit their type and min/max, no algebraic loop."""

import difflib
import fnmatch
import math
from dataclasses import dataclass, field

from ..errors import CosimError
from .fmu_info import HIL_MARKER, load_fmu_info
from .graph import check_algebraic_loops, step_order, topological_nodes
from ..config.schema import check_timing
from ..config.units import connection_transform, convert_to_unit, dimension_text
from .text_connections import check_text_connection, is_text

CONNECTABLE = ("Real", "Integer", "Boolean", "Enumeration")
SETTABLE = CONNECTABLE + ("String",)
ARRAY_REFUSAL = ("it is an FMI 3 array; the master sets and connects scalar variables only "
                 "(arrays are recorded, one column per element)")


TEXT = ("String", "Binary")  # recorded (read at each record point), not connected


def recordable(var, comp=None):
    """Why var cannot be recorded, or None (scalar String and Binary are;
    numeric arrays, one column per element, when their size is known)."""
    if var.is_array:
        if comp is None or var.family not in CONNECTABLE:
            return ARRAY_REFUSAL
        return comp.array_size(var)[1]
    if var.family not in CONNECTABLE + TEXT:
        return f"{var.fmi_type} variables cannot be recorded (a Clock has no value between events)"
    return None


def unsupported(var):
    """Why the master cannot exchange or record var at all, or None."""
    if var.is_array:
        return ARRAY_REFUSAL
    if var.family not in CONNECTABLE:
        return f"{var.fmi_type} variables cannot be connected or recorded (only Real, Integer, Boolean, Enumeration)"
    return None


@dataclass
class Component:
    name: str
    info: object  # FmuInfo
    settings: list = field(default_factory=list)  # [(Variable, value)] set before initialization
    sizes: dict = field(default_factory=dict)  # FMI 3 array variable -> number of elements (recorded arrays)
    me: object = None  # MeOptions of a model exchange component (config/me_options.py), None for co-simulation

    def array_size(self, var):
        """Elements of an array variable with this component's structural
        parameters, or why it is not known."""
        n = 1
        values = {v.vr: x for v, x in self.settings}
        by_vr = {v.vr: v for v in self.info.variables.values()}
        for size, vr in var.dimensions:
            if size is None:
                if vr in values:
                    size = values[vr]
                elif vr in by_vr and by_vr[vr].start is not None:
                    size = int(by_vr[vr].start)
                else:
                    return None, f"the size of '{var.name}' is not known (dimension value reference {vr})"
            n *= int(size)
        return n, None

    def var(self, name):
        return self.info.variables[name]

    @property
    def label(self):
        return f"component '{self.name}' ({self.info.label})"


@dataclass
class Connection:
    src_comp: str
    src: object  # Variable
    dst_comp: str
    dst: object
    gain: float
    offset: float
    loc: object
    delay: int = 0  # steps (0 or 1): the input gets the source's value of the previous point

    @property
    def src_var(self):
        return self.src.name

    @property
    def dst_var(self):
        return self.dst.name

    @property
    def identity(self):
        return self.gain == 1.0 and self.offset == 0.0


@dataclass
class Plan:
    config: object
    components: dict  # name -> Component, config order
    connections: list
    order: list  # components in dependency order (the order of doStep calls)
    init_nodes: list  # (component, variable) in dependency order
    record: list  # [(component, Variable)]
    record_every: int  # record every n-th communication point
    metrics: object  # resolved MetricsConfig (names -> recorded variables)
    record_text: list = field(default_factory=list)  # [(component, Variable)] String/Binary, read when recorded
    text_connections: list = field(default_factory=list)  # String/Binary connections (not in `connections`)
    feeding: dict = field(init=False)  # (component, input) -> the Connection that feeds it

    def __post_init__(self):
        self.feeding = {(c.dst_comp, c.dst_var): c for c in self.connections}


def _suggest(name, names):
    close = difflib.get_close_matches(name, list(names), n=1)
    return f"did you mean '{close[0]}'?" if close else None


def _find_var(comp, name, where):
    if name not in comp.info.variables:
        hint = _suggest(name, comp.info.variables) or f"`cosim info {comp.info.path}` lists its variables"
        raise CosimError(str(where), f"{comp.label} has no variable '{name}'", hint)
    return comp.info.variables[name]


def _coerce(var, setting, comp):
    """A config value -> the Python value to set, checked against type and min/max."""
    where, v = str(setting.loc), setting.value
    what = f"{var.family} variable '{comp.name}.{var.name}'"
    if setting.unit is not None and var.family != "Real":
        raise CosimError(where, f"a unit is given for {what}", "give units only for Real variables")
    if var.family == "Real":
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CosimError(where, f"{what} needs a number, not {v!r}", f"write {var.name} = 1.0")
        try:
            v = convert_to_unit(float(v), setting.unit, var.unit, comp.info.units)
        except ValueError as e:
            raise CosimError(where, f"unit '{setting.unit}' does not fit {what} (unit {var.unit or 'none'})",
                             f"use one of: {e}") from None
        if not math.isfinite(v):
            raise CosimError(where, f"{what} must be finite, not {v}", "give a finite number")
    elif var.family == "Integer":
        # exact: TOML integers are Python ints; a float only when it is a whole number below 2^53
        if isinstance(v, float) and v.is_integer() and abs(v) <= 2**53:
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise CosimError(where, f"{what} needs a whole number, not {v!r}", f"write {var.name} = 1")
        lo, hi = var.int_range
        if not lo <= v <= hi:
            raise CosimError(where, f"{what} = {v} is outside the range of {var.fmi_type} [{lo}, {hi}]",
                             f"give a whole number from {lo} to {hi}")
    elif var.family == "Boolean":
        if not isinstance(v, bool):
            raise CosimError(where, f"{what} needs true or false, not {v!r}", f"write {var.name} = true")
    elif var.family == "Enumeration":
        if isinstance(v, str):
            if v not in var.items:
                raise CosimError(where, f"'{v}' is not an item of {what}",
                                 f"use one of: {', '.join(var.items)}")
            v = var.item_values[var.items.index(v)]
        elif isinstance(v, bool) or not isinstance(v, int) or v not in var.item_values:
            raise CosimError(where, f"{what} needs an item name, not {v!r}", f"use one of: {', '.join(var.items)}")
    elif var.family == "String":
        if not isinstance(v, str):
            raise CosimError(where, f"{what} needs a string, not {v!r}", f'write {var.name} = "..."')
    else:
        raise CosimError(where, f"{what} cannot be set from a config", "remove it")
    if var.family == "Integer" and (var.min is not None and v < var.min or var.max is not None and v > var.max):
        lo = "-inf" if var.min is None else var.min
        hi = "inf" if var.max is None else var.max
        raise CosimError(where, f"{what} = {v} is outside its range [{lo}, {hi}]",
                         "give a value inside the range the FMU declares")
    if var.family == "Real" and (var.min is not None and v < var.min or
                                              var.max is not None and v > var.max):
        lo = "-inf" if var.min is None else f"{var.min:g}"
        hi = "inf" if var.max is None else f"{var.max:g}"
        raise CosimError(where, f"{what} = {v:g} is outside its range [{lo}, {hi}] ({var.unit or 'no unit'})",
                         "give a value inside the range the FMU declares")
    return v


def _settable(var, table):
    """Why var cannot be set from table ('parameters' or 'start'), or None."""
    if var.is_array:
        return ARRAY_REFUSAL
    if var.family not in SETTABLE:
        return f"{var.fmi_type} variables cannot be set from a config"
    if var.variability == "constant":
        return "it is a constant"
    if table == "parameters":
        if var.causality not in ("parameter", "structuralParameter"):
            where = " (inputs go under start)" if var.causality == "input" else ""
            return f"it is {'an' if var.causality[0] in 'aeiou' else 'a'} {var.causality}, not a parameter{where}"
        return None
    if var.causality in ("parameter", "structuralParameter"):
        return "it is a parameter (put it under parameters)"
    if var.causality == "input" or var.initial in ("exact", "approx"):
        return None
    return f"it is {'an' if var.causality[0] in 'aeiou' else 'a'} {var.causality} the FMU computes"


def _settings(comp, cfg, overrides):
    values = {}
    for table in ("parameters", "start"):
        for name, setting in getattr(cfg, table).items():
            var = _find_var(comp, name, setting.loc)
            why = _settable(var, table)
            if why:
                raise CosimError(str(setting.loc), f"cannot set '{comp.name}.{name}' under {table}: {why}",
                                 f"`cosim info {comp.info.path}` shows each variable's causality")
            values[name] = (var, _coerce(var, setting, comp))
    for cname, name, setting in overrides:
        if cname != comp.name:
            continue
        var = _find_var(comp, name, setting.loc)
        why = _settable(var, "parameters" if var.causality in ("parameter", "structuralParameter") else "start")
        if why:
            raise CosimError(str(setting.loc), f"cannot set '{comp.name}.{name}': {why}",
                             "set only parameters, inputs and start values")
        values[name] = (var, _coerce(var, setting, comp))
    return list(values.values())


def _connection(c, comps):
    for cname in (c.src_comp, c.dst_comp):
        if cname not in comps:
            hint = _suggest(cname, comps) or f"components are: {', '.join(comps)}"
            raise CosimError(str(c.loc), f"connection '{c.src_name} -> {c.dst_name}' names unknown component '{cname}'", hint)
    a, b = comps[c.src_comp], comps[c.dst_comp]
    src, dst = _find_var(a, c.src_var, c.loc), _find_var(b, c.dst_var, c.loc)
    where = str(c.loc)
    if src.causality != "output":
        raise CosimError(where, f"'{c.src_name}' is {'an' if src.causality[0] in 'aeiou' else 'a'} {src.causality}: "
                         "a connection starts at an output", "connect from an output to an input")
    if dst.causality != "input":
        raise CosimError(where, f"'{c.dst_name}' is {'an' if dst.causality[0] in 'aeiou' else 'a'} {dst.causality}: "
                         f"a connection ends at an input ({c.src_name} -> {c.dst_name})", "connect from an output to an input")
    if is_text(src) or is_text(dst):
        return check_text_connection(c, src, dst, lambda: Connection(c.src_comp, src, c.dst_comp, dst, 1.0, 0.0, c.loc))
    for name, var in ((c.src_name, src), (c.dst_name, dst)):
        why = unsupported(var)
        if why:
            raise CosimError(where, f"cannot connect '{name}': {why}", "connect scalar Real, Integer, Boolean "
                             "or Enumeration variables")
    if src.family == dst.family == "Integer" and src.fmi_type != dst.fmi_type:
        (slo, shi), (dlo, dhi) = src.int_range, dst.int_range
        if (slo < dlo or shi > dhi) and not c.convert:
            raise CosimError(where, f"{c.src_name} is {src.fmi_type} [{slo}, {shi}], {c.dst_name} is {dst.fmi_type} "
                             f"[{dlo}, {dhi}]: a value could be out of range",
                             'add convert = true to the connection: then every value is range-checked and one '
                             'outside stops the run with an error')
    elif src.family != dst.family:
        raise CosimError(where, f"type mismatch: {c.src_name} is {src.fmi_type}, {c.dst_name} is {dst.fmi_type}",
                         "connect variables of the same type")
    if src.family not in CONNECTABLE:
        raise CosimError(where, f"{src.family} variables cannot be connected ({c.src_name})",
                         "connect Real, Integer, Boolean or Enumeration variables")
    if src.family == "Enumeration" and src.items != dst.items:
        raise CosimError(where, f"type mismatch: {c.src_name} and {c.dst_name} are different enumerations",
                         "connect enumerations with the same items")
    if c.delay and src.family != "Real":
        raise CosimError(where, f"delay = {c.delay} on an {src.family} connection ({c.src_name} -> {c.dst_name})",
                         "a delayed connection carries Real values only: remove delay")
    if c.transformed and src.family != "Real":
        raise CosimError(where, f"gain/offset given on an {src.family} connection ({c.src_name} -> {c.dst_name})",
                         "a linear transformation applies to Real variables only: remove gain and offset")
    ok, gain, offset = connection_transform(src.unit, a.info.units, dst.unit, b.info.units)
    if not ok and not c.transformed:
        if gain is not None:
            hint = f"add gain = {gain:.10g}" + (f", offset = {offset:.10g}" if offset else "") + \
                   " to the connection to convert"
        else:
            da = dimension_text(a.info.units[src.unit].exponents) if src.unit in a.info.units else "?"
            db = dimension_text(b.info.units[dst.unit].exponents) if dst.unit in b.info.units else "?"
            hint = (f"these measure different things ({da} vs {db}); if intended, give the transformation "
                    "as { connect = ..., gain = ..., offset = ... }")
        raise CosimError(where, f"unit mismatch: {c.src_name} is in {src.unit or 'no unit'}, {c.dst_name} in "
                         f"{dst.unit or 'no unit'}", hint)
    return Connection(c.src_comp, src, c.dst_comp, dst, c.gain, c.offset, c.loc, c.delay)


_matches = {}  # (component names and FMU infos, pattern) -> [(component, variable name)]


def _matching(comps, cname, vpat):
    """The (component, variable) pairs a record pattern names. Which names match
    depends only on the component names and their FMUs (FmuInfo objects are
    loaded once per file), so a process that plans the same config many times
    (a sweep worker: ~0.7 ms of a 40 s scenario's run) matches them once."""
    key = (tuple((n, id(c.info)) for n, c in comps.items()), cname, vpat)
    hit = _matches.get(key)
    if hit is None or any(c.info is not info for c, info in zip(comps.values(), hit[0])):
        names = [(n, vn) for n, comp in comps.items() if fnmatch.fnmatchcase(n, cname)
                 for vn in comp.info.variables if vpat is not None and fnmatch.fnmatchcase(vn, vpat)]
        hit = _matches[key] = ([c.info for c in comps.values()], names)
    return [(n, comps[n].info.variables[vn]) for n, vn in hit[1]]


def _recorded_variables(cfg, comps, step):
    rec = cfg.record
    chosen = []
    if rec.variables is None:
        for name, comp in comps.items():
            chosen += [(name, comp.var(v)) for v in comp.info.outputs if recordable(comp.var(v), comp) is None]
    else:
        for pattern, loc in zip(rec.variables, rec.variable_locs):
            cname, dot, vpat = pattern.partition(".")
            matched = _matching(comps, cname, vpat if dot else None)
            if not matched:
                raise CosimError(str(loc), f"'{pattern}' matches no variable",
                                 "write component.variable (wildcards * allowed), e.g. plant.theta or signals.*")
            why = recordable(matched[0][1], comps[matched[0][0]])
            if not any(ch in pattern for ch in "*?[") and why:
                raise CosimError(str(loc), f"'{pattern}' cannot be recorded: {why}",
                                 "record scalar Real, Integer, Boolean, Enumeration, String or Binary variables")
            wild = any(ch in pattern for ch in "*?[")
            # a wildcard takes String/Binary outputs only: text parameters are constant, and
            # reading them at every record point costs a call each
            chosen += [(n, v) for n, v in matched if recordable(v, comps[n]) is None and (n, v) not in chosen
                       and not (wild and v.family in TEXT and v.causality != "output")]
    interval = rec.interval if rec.interval is not None else step
    n = interval / step
    if interval <= 0 or n < 1 - 1e-9 or abs(n - round(n)) > 1e-9 * max(1, n):
        raise CosimError(str(rec.interval_loc), f"record interval {interval:g} s is not a whole multiple of "
                         f"the step {step:g} s", f"use e.g. interval = {max(1, round(n)) * step:.10g}")
    return chosen, int(round(n))


def _recorded_var(name, loc, comps, recorded, what):
    cname, _, vname = name.partition(".")
    if cname not in comps:
        raise CosimError(str(loc), f"{what} uses unknown component '{cname}'", f"components: {', '.join(comps)}")
    var = _find_var(comps[cname], vname, loc)
    if (cname, var) not in recorded:
        raise CosimError(str(loc), f"{what} uses '{name}', which is not recorded", "add it to [record] variables")
    return name


def _check_plots_and_metrics(cfg, comps, recorded):
    for p in cfg.plots:
        for v in p.variables:
            _recorded_var(v, p.loc, comps, recorded, "[[plot]]")
    m = cfg.metrics
    for key, (ref, act, loc) in m.rmse.items():
        _recorded_var(ref, loc, comps, recorded, f"metric '{key}'")
        _recorded_var(act, loc, comps, recorded, f"metric '{key}'")
    for key, (var, loc) in m.max_abs.items():
        _recorded_var(var, loc, comps, recorded, f"metric '{key}'")
    return m


def default_experiment(sim, comps):
    """start, stop and step the config does not give, from the FMUs'
    DefaultExperiment when every FMU that states one agrees (config values
    win; without agreement: start 0, the master's default step, and stop must
    be given)."""
    for key in ("start", "stop", "step"):
        if key in sim.given:
            continue
        stated = {c.info.default_experiment[key]: n for n, c in comps.items() if key in c.info.default_experiment}
        if len(stated) == 1:
            setattr(sim, key, next(iter(stated)))
        elif key == "stop":
            said = ", ".join(f"{n}: {v:g} s" for v, n in stated.items())
            raise CosimError(str(sim.locs.get("stop")), "[simulation] has no 'stop'" +
                             (f" and the FMUs' DefaultExperiments disagree ({said})" if stated else
                              " and no FMU's DefaultExperiment gives one"), "add e.g. stop = 20.0")
    check_timing(sim)


def provides_directional_derivatives(info):
    """FMI 2 providesDirectionalDerivative, FMI 3 providesDirectionalDerivatives
    (read from the XML: fmpy 0.3 maps only the FMI 2 name)."""
    if info.fmi == 2:
        return bool(info.md.modelExchange.providesDirectionalDerivative)
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(info.path) as zf:
        me = ET.fromstring(zf.read("modelDescription.xml")).find("ModelExchange")
    return me is not None and me.get("providesDirectionalDerivatives") in ("true", "1")


def _me_options(cc, info):
    """The integration settings of a model exchange component; a solver key on
    a co-simulation component is an error (the FMU integrates itself)."""
    if info.interface == "me":
        if cc.me.jacobian == "fmu" and not provides_directional_derivatives(info):
            raise CosimError(str(cc.loc), f"jacobian = \"fmu\" needs the FMU's directional derivatives, and "
                             f"{info.label} does not provide them (its ModelExchange element has no "
                             f"providesDirectionalDerivative{'s' if info.fmi == 3 else ''}=\"true\")",
                             'use jacobian = "difference" (CVODE forms the Jacobian by difference quotients)')
        return cc.me
    if cc.me.given:
        key = cc.me.given[0]
        raise CosimError(str(cc.loc), f"'{key}' is a setting of model exchange components, and component "
                         f"'{cc.name}' uses {info.label}'s co-simulation interface (its own solver)",
                         'add interface = "me" if the FMU has model exchange, or remove the key'
                         if "me" in info.interfaces else f"remove '{key}': {info.label} has no model exchange")
    return None


_ORDERS = {}  # the structure of a system -> its orders: a sweep's runs differ in values only
_ORDERS_MAX = 64


def _graph_orders(comps, conns):
    """(step order, initialization order), the system checked for algebraic loops;
    kept per structure (the FMUs' own descriptions and the connections)."""
    infos = tuple(c.info for c in comps.values())
    key = (tuple((n, id(c.info)) for n, c in comps.items()),
           tuple((c.src_comp, c.src_var, c.dst_comp, c.dst_var, c.delay) for c in conns))
    hit = _ORDERS.get(key)
    if hit is not None:
        return list(hit[1]), hit[2]
    check_algebraic_loops(comps, conns, lambda c: c.info.feedthrough, "")
    init_deps = {n: {**c.info.feedthrough, **c.info.initial_dependencies} for n, c in comps.items()}
    edges = check_algebraic_loops(comps, conns, lambda c: init_deps[c.name], " during initialization")
    sources = {(c.src_comp, c.src_var) for c in conns}

    def strong(c):
        deps = comps[c.dst_comp].info.feedthrough
        return any(c.dst_var in ins and (c.dst_comp, out) in sources for out, ins in deps.items())

    order = step_order(list(comps), conns, strong)
    init_order = tuple(topological_nodes(edges))
    if len(_ORDERS) >= _ORDERS_MAX:
        _ORDERS.clear()
    _ORDERS[key] = (infos, tuple(order), init_order)  # the infos held: their ids stay theirs
    return order, init_order


HIL_LINK_VR_END = 100000  # a HIL proxy's own variables have references from here (c_src/hil/iface.h)


def _hil_read_outputs(comps, conns, recorded):
    """A HIL proxy sends over its link only the outputs a run reads (connected or
    recorded): its parameter read_outputs gets them unless the config sets it, so its
    replies are shorter (c_src/hil/README.md). conns, recorded: [(component, name)]."""
    read = set(conns) | set(recorded)
    for name, comp in comps.items():
        var = comp.info.variables.get("read_outputs")
        if var is None or HIL_MARKER not in comp.info.variables or \
                any(v.name == var.name for v, _ in comp.settings):
            continue
        link = [n for n in comp.info.outputs if comp.info.variables[n].vr < HIL_LINK_VR_END]
        chosen = [n for n in link if (name, n) in read]
        if 0 < len(chosen) < len(link):
            comp.settings.append((var, ",".join(chosen)))


def build_plan(cfg):
    """Config -> Plan, or CosimError naming the first problem."""
    for cname, _, setting in cfg.overrides:
        if cname not in cfg.components:
            raise CosimError(str(setting.loc), f"no component '{cname}'", f"components: {', '.join(cfg.components)}")
    comps = {}
    for name, cc in cfg.components.items():
        info = load_fmu_info(cc.fmu, cc.fmu_loc, cc.interface, cc.loc)
        comps[name] = Component(name, info, me=_me_options(cc, info))
    for name, cc in cfg.components.items():
        comps[name].settings = _settings(comps[name], cc, cfg.overrides)
    conns = [_connection(c, comps) for c in cfg.connections]
    text_conns = [c for c in conns if is_text(c.src)]
    conns = [c for c in conns if not is_text(c.src)]
    order, init_order = _graph_orders(comps, conns)
    default_experiment(cfg.simulation, comps)
    recorded, every = _recorded_variables(cfg, comps, cfg.simulation.step)
    for n, v in recorded:
        if v.is_array:
            comps[n].sizes[v.name] = comps[n].array_size(v)[0]
    text = [(n, v) for n, v in recorded if v.family in TEXT]
    recorded = [(n, v) for n, v in recorded if v.family not in TEXT]
    metrics = _check_plots_and_metrics(cfg, comps, recorded)
    _hil_read_outputs(comps, [(c.src_comp, c.src.name) for c in conns + text_conns],
                      [(n, v.name) for n, v in recorded + text])
    return Plan(cfg, comps, conns, order, list(init_order), recorded, every, metrics, text, text_conns)
