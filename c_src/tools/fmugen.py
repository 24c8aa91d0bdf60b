#!/usr/bin/env python3
"""Generate an FMU's interface from its one definition, model.toml.

    fmugen.py MODEL_DIR --out DIR

writes into DIR: fmu_vars.h and fmu_vars.c (the C value-reference enum, the
variable struct and the table the glue uses), modelDescription2.xml (FMI 2.0),
modelDescription3.xml and buildDescription.xml (FMI 3.0). Standard library only.
The format of model.toml is described in c_src/README.md.
"""
import argparse
import hashlib
import math
import re
import sys
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parent))
from unit_catalog import BASE_ORDER, UNITS  # noqa: E402

GLUE_SOURCES = {2: ["fmu_core.c", "fmu_access.c", "fmu_vartable.c", "fmi2_glue.c"],
                3: ["fmu_core.c", "fmu_access.c", "fmu_vartable.c", "fmi3_glue.c"]}
# the Model Exchange side of the glue, in the FMUs whose model.toml has [model_exchange]
ME_GLUE_SOURCES = {2: ["fmu_me.c"], 3: ["fmu_me.c"]}
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
C_TYPES = {"Real": "double", "Integer": "int32_t", "Boolean": "bool", "Enumeration": "int32_t"}
C_ENUMS = {
    "type": {"Real": "FMU_REAL", "Integer": "FMU_INTEGER", "Boolean": "FMU_BOOLEAN",
             "String": "FMU_STRING", "Enumeration": "FMU_ENUMERATION"},
    "causality": {c: "FMU_" + re.sub(r"([A-Z])", r"_\1", c).upper() for c in CAUSALITIES},
    "variability": {v: "FMU_" + v.upper() for v in VARIABILITIES},
}
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean",
              "String": "String", "Enumeration": "Enumeration"}
VAR_KEYS = {"name", "vr", "type", "causality", "variability", "unit", "display_unit", "start",
            "min", "max", "depends", "description", "enum", "derivative", "quantum", "held",
            "wire_relation"}
# A source written "@common/x.c" in model.toml is the project's c_src/common/x.c, so a
# model folder anywhere (outside the project too) reuses the shared cores by name.
COMMON_PREFIX = "@common/"
COMMON_DIR = Path(__file__).resolve().parent.parent / "common"
UNIT_KEYS = {"base", "display"}
MODEL_KEYS = {"name", "description", "sources", "resources", "version", "default_step",
              "default_stop", "author", "variable_step", "fixed_internal_step", "libraries"}


class DefinitionError(Exception):
    pass


@dataclass
class Var:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    description: str = ""
    unit: str | None = None
    display_unit: str | None = None
    start: object = None
    min: float | None = None
    max: float | None = None
    depends: list = field(default_factory=list)
    enum: str | None = None
    derivative: str | None = None  # Model Exchange: this variable is d/dt of that state
    quantum: object = None  # as written: a number, or "2*pi/<parameter>" (check_quanta)
    wire_relation: object = None  # "<input>" or "<input> - <input>" (check_relations)
    held: bool = False  # an output the model keeps itself (a counter): reading it computes nothing

    @property
    def initial(self):
        if self.variability == "constant":
            return None  # exact
        if self.causality in ("output", "calculatedParameter"):
            return "calculated"
        if self.causality == "local" and self.start is None:
            return "calculated"
        return None  # exact, the default for parameters and inputs


@dataclass
class Model:
    name: str
    description: str
    version: str
    sources: list
    resources: list
    default_step: float
    default_stop: float | None
    variable_step: bool  # canHandleVariableCommunicationStepSize
    fixed_internal_step: float | None  # FMI 3 fixedInternalStepSize
    libraries: list  # linked libraries named in the FMI 3 buildDescription
    enums: dict
    vars: list
    token: str
    folder: Path
    units: dict = field(default_factory=lambda: UNITS)  # the catalog plus the model's own [unit.*]
    me: bool = False  # also a Model Exchange FMU ([model_exchange] in model.toml)
    event_indicators: list = field(default_factory=list)  # names of the indicator variables

    @property
    def derivatives(self):
        """The derivative variables in value-reference order: their states, in the same
        order, are the continuous-state vector."""
        return [v for v in self.vars if v.derivative]

    @property
    def states(self):
        by_name = {v.name: v for v in self.vars}
        return [by_name[d.derivative] for d in self.derivatives]

    def glue_sources(self, fmi):
        return GLUE_SOURCES[fmi] + (ME_GLUE_SOURCES[fmi] if self.me else [])


def fail(path, msg):
    raise DefinitionError(f"{path}: {msg}")


def c_ident(text):
    return re.sub(r"\W", "_", text)


def check_number(path, v, key, value):
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        fail(path, f"variable '{v}': '{key}' must be a finite number, got {value!r}")
    return float(value)


def parse_var(path, raw, enums, index, units=UNITS):
    where = f"[[var]] #{index + 1}"
    unknown = set(raw) - VAR_KEYS
    if unknown:
        fail(path, f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(VAR_KEYS)}")
    for key in ("name", "vr", "type", "causality"):
        if key not in raw:
            fail(path, f"{where}: missing '{key}'")
    name = raw["name"]
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name == "time":
        fail(path, f"{where}: name {name!r} must be a C identifier other than 'time'")
    typ, caus = raw["type"], raw["causality"]
    if typ not in TYPES:
        fail(path, f"variable '{name}': type {typ!r} not one of {TYPES}")
    if caus not in CAUSALITIES:
        fail(path, f"variable '{name}': causality {caus!r} not one of {CAUSALITIES}")
    default_var = ("fixed" if caus in ("parameter", "calculatedParameter")
                   else "continuous" if typ == "Real" and caus != "local" else "discrete")
    var = Var(name=name, vr=raw["vr"], type=typ, causality=caus,
              variability=raw.get("variability", default_var),
              description=raw.get("description", ""))
    if not isinstance(var.vr, int) or isinstance(var.vr, bool) or not 1 <= var.vr < 2**31:
        fail(path, f"variable '{name}': vr must be an integer >= 1 (0 is 'time')")
    if var.variability not in VARIABILITIES:
        fail(path, f"variable '{name}': variability {var.variability!r} not one of {VARIABILITIES}")
    if var.variability == "continuous" and typ != "Real":
        fail(path, f"variable '{name}': only Real variables can be continuous")
    if caus in ("parameter", "calculatedParameter") and var.variability not in ("fixed", "tunable"):
        fail(path, f"variable '{name}': a {caus} must be fixed or tunable")
    if caus in ("input", "output") and var.variability in ("fixed", "tunable"):
        fail(path, f"variable '{name}': an {caus} must be discrete or continuous")
    if var.variability == "constant" and caus != "local":
        fail(path, f"variable '{name}': a constant must have causality 'local' (FMI 3 allows no"
                   " other, so neither do we)")
    if typ == "Enumeration":
        var.enum = raw.get("enum")
        if var.enum not in enums:
            fail(path, f"variable '{name}': 'enum' must name one of [enum.*] {sorted(enums)}")
    elif "enum" in raw:
        fail(path, f"variable '{name}': 'enum' is only for type Enumeration")
    if "unit" in raw or "display_unit" in raw:
        if typ != "Real":
            fail(path, f"variable '{name}': units are only for Real variables")
        var.unit = raw.get("unit")
        if var.unit not in units:
            fail(path, f"variable '{name}': unit {var.unit!r} unknown; known: {sorted(units)};"
                       f" or declare it in this model.toml: [unit.{toml_key(var.unit)}] with"
                       " base = { kg = 1, m = 2, s = -2 } (SI base-unit exponents, rad counts as one)"
                       " and optionally display = { \"name\" = factor }")
        var.display_unit = raw.get("display_unit")
        if var.display_unit is not None and var.display_unit not in units[var.unit][1]:
            fail(path, f"variable '{name}': display unit {var.display_unit!r} is not defined for"
                       f" {var.unit!r}; defined: {sorted(units[var.unit][1])}")
    for key in ("min", "max"):
        if key in raw:
            if typ not in ("Real", "Integer"):
                fail(path, f"variable '{name}': '{key}' is only for Real and Integer")
            setattr(var, key, check_number(path, name, key, raw[key]))
    if var.min is not None and var.max is not None and var.min > var.max:
        fail(path, f"variable '{name}': min > max")
    var.start = parse_start(path, var, raw, enums)
    deps = raw.get("depends", [])
    if deps and caus != "output":
        fail(path, f"variable '{name}': only outputs have 'depends'")
    var.depends = list(deps)
    if "quantum" in raw:
        if not (typ == "Real" and caus in ("input", "output")):
            fail(path, f"variable '{name}': only Real inputs and outputs have a 'quantum'")
        var.quantum = raw["quantum"]
    if "wire_relation" in raw:
        if not (typ == "Real" and caus == "output"):
            fail(path, f"variable '{name}': only Real outputs have a 'wire_relation'")
        var.wire_relation = raw["wire_relation"]
    if "held" in raw:
        if not isinstance(raw["held"], bool) or caus != "output":
            fail(path, f"variable '{name}': 'held' is true or false, and only for outputs")
        var.held = raw["held"]
    if "derivative" in raw:
        var.derivative = raw["derivative"]
        if not (typ == "Real" and caus == "local" and var.variability == "continuous"):
            fail(path, f"variable '{name}': a derivative must be a continuous Real local")
    return var


def parse_start(path, var, raw, enums):
    has = "start" in raw
    needs = var.causality in ("parameter", "input") or var.variability == "constant"
    if var.initial == "calculated" and var.variability != "constant":
        if has:
            fail(path, f"variable '{var.name}': a calculated {var.causality} takes no start")
        return None
    if needs and not has:
        fail(path, f"variable '{var.name}': a {var.causality} needs a start value")
    if not has:
        return None
    start = raw["start"]
    if var.type == "Real":
        start = check_number(path, var.name, "start", start)
    elif var.type == "Integer":
        if not isinstance(start, int) or isinstance(start, bool):
            fail(path, f"variable '{var.name}': start must be an integer")
    elif var.type == "Boolean":
        if not isinstance(start, bool):
            fail(path, f"variable '{var.name}': start must be true or false")
    elif var.type == "String":
        if not isinstance(start, str) or len(start.encode()) >= 1024:
            fail(path, f"variable '{var.name}': start must be a string shorter than 1024 bytes")
    elif var.type == "Enumeration":
        items = enums[var.enum]["items"]
        if start not in items:
            fail(path, f"variable '{var.name}': start {start!r} is not an item of {var.enum}: {items}")
        start = items.index(start) + 1
    if var.type in ("Real", "Integer"):
        if (var.min is not None and start < var.min) or (var.max is not None and start > var.max):
            fail(path, f"variable '{var.name}': start {start} outside [{var.min}, {var.max}]")
    return start


def toml_key(name):
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else '"' + name + '"'


def parse_units(path, raw):
    """The catalog plus the units a model declares itself: [unit."N.m/rad2"] with
    base = { kg = 1, m = 2, s = -2, rad = -2 } and display = { "N.m/deg2" = factor }
    (display value = factor * SI value)."""
    if not isinstance(raw, dict):
        fail(path, "[unit] must be tables [unit.NAME] with base = {...}")
    units = dict(UNITS)
    for name, d in raw.items():
        where = f"[unit.{toml_key(name)}]"
        if not isinstance(d, dict) or set(d) - UNIT_KEYS or "base" not in d:
            fail(path, f"{where}: give base = {{ kg = 1, m = 2, s = -2 }} and optionally display = "
                       "{ \"name\" = factor }; nothing else")
        base, display = d["base"], d.get("display", {})
        if (not isinstance(base, dict) or set(base) - set(BASE_ORDER)
                or not all(isinstance(e, int) and not isinstance(e, bool) for e in base.values())):
            fail(path, f"{where}: base takes integer exponents of {', '.join(BASE_ORDER)}")
        if not isinstance(display, dict) or not all(
                isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f) and f != 0
                for f in display.values()):
            fail(path, f"{where}: display takes \"name\" = factor (a finite number other than 0)")
        if name in UNITS and UNITS[name] != ({k: v for k, v in base.items() if v}, dict(display)):
            fail(path, f"{where}: {name!r} is in the project's catalog (c_src/tools/unit_catalog.py)"
                       " with other exponents or display units; use it as it is or choose another name")
        units[name] = ({k: v for k, v in base.items() if v}, {k: float(f) for k, f in display.items()})
    return units


def resolve_source(folder, src):
    """A model.toml source as a path: relative to the model folder, or under the
    project's c_src/common/ when written @common/NAME."""
    if isinstance(src, str) and src.startswith(COMMON_PREFIX):
        return str(COMMON_DIR / src[len(COMMON_PREFIX):])
    return src


def load_model(folder):
    folder = Path(folder)
    path = folder / "model.toml"
    try:
        text = path.read_bytes()
        data = tomllib.loads(text.decode())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DefinitionError(f"{path}: {exc}") from None
    unknown = set(data) - {"model", "enum", "var", "unit", "model_exchange"}
    if unknown:
        fail(path, f"unknown table(s) {sorted(unknown)}; allowed: model, enum, var, unit,"
                   " model_exchange")
    units = parse_units(path, data.get("unit", {}))
    meta = data.get("model", {})
    if set(meta) - MODEL_KEYS:
        fail(path, f"[model]: unknown key(s) {sorted(set(meta) - MODEL_KEYS)}")
    name = meta.get("name", "")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        fail(path, "[model] name must be a C identifier (it is the model identifier)")
    enums = {}
    for ename, edef in data.get("enum", {}).items():
        items = edef.get("items", [])
        if not items or len(set(items)) != len(items):
            fail(path, f"[enum.{ename}]: 'items' must be a non-empty list of distinct names")
        descs = edef.get("descriptions", [""] * len(items))
        if len(descs) != len(items):
            fail(path, f"[enum.{ename}]: 'descriptions' must have one entry per item")
        enums[ename] = {"items": items, "descriptions": descs}
    variables = [parse_var(path, raw, enums, i, units) for i, raw in enumerate(data.get("var", []))]
    names, vrs = set(), set()
    for v in variables:
        if v.name in names:
            fail(path, f"variable '{v.name}' is defined twice")
        if v.vr in vrs:
            fail(path, f"variable '{v.name}': value reference {v.vr} is used twice")
        names.add(v.name)
        vrs.add(v.vr)
    inputs = {v.name for v in variables if v.causality == "input"}
    for v in variables:
        for d in v.depends:
            if d not in inputs:
                fail(path, f"output '{v.name}': depends on {d!r}, which is not an input")
    variables.sort(key=lambda v: v.vr)
    written = meta.get("sources", [])
    sources = [resolve_source(folder, s) for s in written]
    for s, w in zip(sources, written):
        if not (folder / s).is_file():
            fail(path, f"[model] sources: {w!r} not found " + (
                f"in the project's c_src/common/ ({COMMON_DIR})" if w != s else "next to model.toml"))
    token = "{" + str(uuid.UUID(hashlib.md5(text).hexdigest())) + "}"
    step, stop, variable_step, fixed = step_metadata(path, meta)
    libraries = meta.get("libraries", ["m"])
    if not isinstance(libraries, list) or not all(isinstance(x, str) and re.fullmatch(r"\w+", x)
                                                  for x in libraries):
        fail(path, "[model] libraries must be a list of library names such as [\"m\"]")
    model = Model(name=name, description=meta.get("description", ""),
                  version=meta.get("version", "0.1.0"), sources=sources,
                  resources=meta.get("resources", []),
                  default_step=step, default_stop=stop, variable_step=variable_step,
                  fixed_internal_step=fixed, libraries=libraries, enums=enums,
                  vars=variables, token=token, folder=folder, units=units)
    check_model_exchange(path, model, data)
    check_quanta(path, model)
    check_relations(path, model)
    return model


QUANTUM_FORM = re.compile(r"\s*(2\*pi|[0-9.]+(?:[eE][-+]?[0-9]+)?)\s*/\s*([A-Za-z_][A-Za-z0-9_]*)\s*")
TWO_PI = 2.0 * 3.14159265358979323846


def quantum_rule(model, v):
    """A quantized variable's (numerator, parameter or None): its value is always a whole
    multiple of numerator / parameter (the parameter's value), or of the numerator alone."""
    if isinstance(v.quantum, (int, float)) and not isinstance(v.quantum, bool):
        return float(v.quantum), None
    m = QUANTUM_FORM.fullmatch(v.quantum)
    num = TWO_PI if m.group(1) == "2*pi" else float(m.group(1))
    return num, next(p for p in model.vars if p.name == m.group(2))


def check_quanta(path, model):
    """`quantum` says a Real input or output moves in whole steps (an encoder's count), so
    the HIL link may send it as an integer number of them (c_src/hil/PROTOCOL.md). The
    parameter must be a fixed numeric parameter: both ends of a link compute the quantum
    from the value the proxy sends once, at initialization."""
    by_name = {p.name: p for p in model.vars}
    for v in model.vars:
        if v.quantum is None:
            continue
        q = v.quantum
        if isinstance(q, (int, float)) and not isinstance(q, bool):
            if not (math.isfinite(q) and q > 0):
                fail(path, f"variable '{v.name}': quantum must be > 0")
            continue
        m = QUANTUM_FORM.fullmatch(q) if isinstance(q, str) else None
        if not m:
            fail(path, f"variable '{v.name}': quantum {q!r} must be a number > 0 or"
                       " \"<number or 2*pi> / <parameter>\", e.g. \"2*pi/encoder_ppr\"")
        p = by_name.get(m.group(2))
        if p is None or p.causality != "parameter" or p.variability != "fixed" or \
                p.type not in ("Integer", "Real"):
            fail(path, f"variable '{v.name}': quantum {q!r}: {m.group(2)!r} must name a fixed"
                       " Integer or Real parameter")
        if m.group(1) != "2*pi" and not float(m.group(1)) > 0:
            fail(path, f"variable '{v.name}': quantum {q!r}: the numerator must be > 0")


RELATION_FORM = re.compile(r"\s*(\w+)\s*(?:-\s*(\w+)\s*)?")


def relation_inputs(model, v):
    """The one or two Real inputs of an output's wire_relation (the output is the first minus
    the second, or the first), as variables."""
    m = RELATION_FORM.fullmatch(v.wire_relation)
    by_name = {p.name: p for p in model.vars}
    return [by_name[n] for n in m.groups() if n]


def check_relations(path, model):
    """`wire_relation` says what an output is, bit for bit, in terms of the inputs the model
    has at the same time (the float64 difference of two, or one of them), so the HIL link's
    version 4 predicts it from the request it answers (c_src/hil/PROTOCOL.md). A relation
    that does not hold costs bytes on the wire, never a bit of the value."""
    by_name = {p.name: p for p in model.vars}
    for v in model.vars:
        if v.wire_relation is None:
            continue
        r = v.wire_relation
        m = RELATION_FORM.fullmatch(r) if isinstance(r, str) else None
        if not m:
            fail(path, f"variable '{v.name}': wire_relation {r!r} must be \"<input>\" or"
                       " \"<input> - <input>\", e.g. \"q - yd\"")
        for n in m.groups():
            p = by_name.get(n) if n else None
            if n and (p is None or p.causality != "input" or p.type != "Real"):
                fail(path, f"variable '{v.name}': wire_relation {r!r}: {n!r} must name a Real input")


def check_model_exchange(path, model, data):
    """[model_exchange] event_indicators = ["z", ...] (continuous Real locals) makes the FMU
    a Model Exchange FMU too; its states are the variables the `derivative` keys name."""
    by_name = {v.name: v for v in model.vars}
    for d in model.derivatives:
        state = by_name.get(d.derivative)
        if state is None or state.type != "Real" or state.variability != "continuous" or \
                state.causality not in ("output", "local") or state.derivative:
            fail(path, f"variable '{d.name}': derivative = {d.derivative!r} must name a continuous"
                       " Real output or local that is not itself a derivative")
    if len({d.derivative for d in model.derivatives}) != len(model.derivatives):
        fail(path, "two derivative variables name the same state")
    if "model_exchange" not in data:
        if model.derivatives:
            fail(path, "derivative variables need a [model_exchange] table")
        return
    me = data["model_exchange"]
    if not isinstance(me, dict) or set(me) - {"event_indicators"}:
        fail(path, "[model_exchange] takes event_indicators = [names of continuous Real locals]")
    names = me.get("event_indicators", [])
    for n in names:
        v = by_name.get(n)
        if v is None or v.type != "Real" or v.causality != "local" or v.variability != "continuous":
            fail(path, f"[model_exchange] event indicator {n!r} must be a continuous Real local")
    if not model.derivatives:
        fail(path, "[model_exchange]: no variable has a 'derivative' key (no continuous states)")
    model.me = True
    model.event_indicators = list(names)


def step_metadata(path, meta):
    """The DefaultExperiment and step capability flags, checked against each other:
    an FMU that takes only whole multiples of its sample time must not be given a
    default stop time that no whole number of steps reaches."""
    step = check_number(path, "[model]", "default_step", meta.get("default_step", 0.012))
    if step <= 0:
        fail(path, "[model] default_step must be > 0")
    stop = meta.get("default_stop")
    if stop is not None:
        stop = check_number(path, "[model]", "default_stop", stop)
        n = stop / step
        if stop <= 0 or abs(n - round(n)) > 1e-9 * n:
            fail(path, f"[model] default_stop = {stop!r} s is not a whole number of default_step ="
                       f" {step!r} s steps ({n:.6g}); an importer would shorten or drop the last"
                       " step: choose a multiple")
    variable_step = meta.get("variable_step", True)
    if not isinstance(variable_step, bool):
        fail(path, "[model] variable_step must be true or false")
    fixed = meta.get("fixed_internal_step")
    if fixed is not None:
        fixed = check_number(path, "[model]", "fixed_internal_step", fixed)
        n = step / fixed
        if fixed <= 0 or abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            fail(path, f"[model] default_step = {step!r} s must be a whole multiple of"
                       f" fixed_internal_step = {fixed!r} s")
    return step, stop, variable_step, fixed


# ---------------------------------------------------------------- C tables

def c_number(x):
    return repr(float(x))


def write_vars_h(model):
    lines = [f"/* generated by c_src/tools/fmugen.py from {model.name}/model.toml: do not edit */",
             "#ifndef FMU_VARS_H", "#define FMU_VARS_H", "",
             "#include <stdbool.h>", "#include <stdint.h>", "",
             f'#define FMU_MODEL_IDENTIFIER "{model.name}"',
             f'#define FMU_INSTANTIATION_TOKEN "{model.token}"',
             "#define FMU_STRING_MAX 1024", "",
             "typedef enum {", "    vr_time = 0,"]
    lines += [f"    vr_{v.name} = {v.vr}," for v in model.vars]
    lines += ["} FmuValueReference;", ""]
    for ename, edef in model.enums.items():
        lines.append("enum {")
        lines += [f"    {ename}_{c_ident(item)} = {i + 1}," for i, item in enumerate(edef["items"])]
        lines += ["};", ""]
    lines.append("typedef struct {")
    for v in model.vars:
        decl = (f"char {v.name}[FMU_STRING_MAX];" if v.type == "String"
                else f"{C_TYPES[v.type]} {v.name};")
        unit = f" [{v.unit}]" if v.unit else ""
        lines.append(f"    {decl:<40} /* {v.causality}{unit} */")
    if not model.vars:
        lines.append("    char unused;")
    lines += ["} FmuVars;", ""]
    if model.me:
        lines += ["/* Model Exchange: the continuous states, their derivatives and the event",
                  " * indicators (c_src/glue/fmu_me.h) */", "#define FMU_ME 1",
                  f"#define FMU_NX {len(model.derivatives)}",
                  f"#define FMU_NZ {len(model.event_indicators)}", ""]
    lines += ["#endif", ""]
    return "\n".join(lines)


DENSE_VR_MAX = 8192  # value references up to this are found by one index, above by a search


def write_vars_c(model):
    lines = [f"/* generated by c_src/tools/fmugen.py from {model.name}/model.toml: do not edit */",
             '#include "fmu_vartable.h"', "", "const FmuVarInfo fmu_var_table[] = {"]
    for v in model.vars:
        start = v.start
        sr = c_number(start) if v.type == "Real" and start is not None else "0.0"
        si = str(int(start)) if v.type in ("Integer", "Enumeration") and start is not None else "0"
        sb = "true" if v.type == "Boolean" and start else "false"
        ss = (quote_c(start) if v.type == "String" and start is not None else '""')
        lo = v.min if v.min is not None else (1 if v.type == "Enumeration" else 0)
        hi = v.max if v.max is not None else (len(model.enums[v.enum]["items"])
                                              if v.type == "Enumeration" else 0)
        bounded = v.type == "Enumeration"
        has_min = "true" if v.min is not None or bounded else "false"
        has_max = "true" if v.max is not None or bounded else "false"
        lines.append(
            f'    {{{v.vr}u, "{v.name}", {C_ENUMS["type"][v.type]}, '
            f'{C_ENUMS["causality"][v.causality]}, {C_ENUMS["variability"][v.variability]}, '
            f"offsetof(FmuVars, {v.name}), {sr}, {si}, {sb}, {ss}, "
            f"{has_min}, {c_number(lo)}, {has_max}, {c_number(hi)}, {'true' if v.held else 'false'}}},")
    if not model.vars:
        lines.append('    {0u, "", FMU_REAL, FMU_LOCAL, FMU_CONSTANT, 0, 0.0, 0, false, "",'
                     " false, 0.0, false, 0.0, false},")
    lines += ["};", "", f"const size_t fmu_var_count = {len(model.vars)};", ""]
    # the hot paths' own tables: value references packed for the lookup, and the
    # computed Reals that every step checks (fmu_vartable.c)
    vrs = ", ".join(f"{v.vr}u" for v in model.vars) or "0u"
    computed = [f"offsetof(FmuVars, {v.name})" for v in model.vars if v.type == "Real" and v.vr != 0
                and v.causality in ("output", "calculatedParameter", "local")]
    assert len(model.vars) < DENSE_VR_MAX, "the lookup tables hold 16-bit indices"
    dense_max = max([v.vr for v in model.vars if v.vr <= DENSE_VR_MAX] or [0])
    dense = [0] * (dense_max + 1)  # vr -> 1 + table index, 0: no such variable
    for i, v in enumerate(model.vars):
        if v.vr <= dense_max:
            dense[v.vr] = i + 1
    lines += [f"const uint32_t fmu_var_vrs[] = {{{vrs}}};",
              f"const uint32_t fmu_var_dense_max = {dense_max}u;",
              f"const uint16_t fmu_var_dense[] = {{{', '.join(map(str, dense))}}};",
              f"const size_t fmu_computed_real_offsets[] = {{{', '.join(computed) or '0'}}};",
              f"const size_t fmu_computed_real_count = {len(computed)};", ""]
    quanta = []
    for v in model.vars:
        if v.quantum is not None:
            num, per = quantum_rule(model, v)
            quanta.append(f"{{{v.vr}u, {c_number(num)}, {per.vr if per else 0}u}}")
    lines += ["/* the quantized inputs and outputs: vr, numerator, per parameter's vr (0: none) */",
              f"const FmuVarQuantum fmu_var_quanta[] = {{{', '.join(quanta) or '{0u, 0.0, 0u}'}}};",
              f"const size_t fmu_var_quantum_count = {len(quanta)};", ""]
    relations = []
    for v in model.vars:
        if v.wire_relation is not None:
            ins = relation_inputs(model, v) + [None]
            relations.append(f"{{{v.vr}u, {ins[0].vr}u, {ins[1].vr if ins[1] else 0}u}}")
    lines += ["/* the outputs defined from inputs (wire_relation): vr, input a's vr, b's (0: none) */",
              f"const FmuVarRelation fmu_var_relations[] = {{{', '.join(relations) or '{0u, 0u, 0u}'}}};",
              f"const size_t fmu_var_relation_count = {len(relations)};", ""]
    if model.me:
        ders = ", ".join(f"offsetof(FmuVars, {d.name})" for d in model.derivatives)
        zs = ", ".join(f"offsetof(FmuVars, {z})" for z in model.event_indicators) or "0"
        states = ", ".join(f"offsetof(FmuVars, {x.name})" for x in model.states)
        lines += ["/* where the glue stores the states, derivatives and event indicators */",
                  f"const size_t fmu_state_offsets[FMU_NX] = {{{states}}};",
                  f"const size_t fmu_derivative_offsets[FMU_NX] = {{{ders}}};",
                  f"const size_t fmu_indicator_offsets[FMU_NZ + 1] = {{{zs}}};", ""]
    return "\n".join(lines)


def quote_c(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


# ---------------------------------------------------------------- XML

def xml_number(x):
    return repr(float(x)) if isinstance(x, float) else str(x)


def xml_bool(flag):
    return "true" if flag else "false"


def attrs(**kw):
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kw.items() if v is not None)


def used_units(model):
    return sorted({v.unit for v in model.vars if v.unit} | {"s"})


def unit_definitions(model):
    out = ["  <UnitDefinitions>"]
    for name in used_units(model):
        base, displays = model.units[name]
        exps = "".join(f' {k}="{base[k]}"' for k in BASE_ORDER if k in base)
        out.append(f"    <Unit name={quoteattr(name)}>")
        out.append(f"      <BaseUnit{exps}/>")
        for dname, factor in displays.items():
            out.append(f"      <DisplayUnit name={quoteattr(dname)} factor=\"{factor!r}\"/>")
        out.append("    </Unit>")
    out.append("  </UnitDefinitions>")
    return out


LOG_CATEGORIES = [("logEvents", "Initialization, steps refused, values clamped"),
                  ("logStatusWarning", "Calls that return a warning"),
                  ("logStatusDiscard", "Steps that return a discard (the step could not be completed)"),
                  ("logStatusError", "Calls that return an error"),
                  ("logAll", "All of the above")]


def log_categories_and_experiment(model):
    out = ["  <LogCategories>"]
    out += [f"    <Category{attrs(name=n, description=d)}/>" for n, d in LOG_CATEGORIES]
    out.append("  </LogCategories>")
    out.append("  <DefaultExperiment" + attrs(
        startTime="0.0", stopTime=None if model.default_stop is None else repr(model.default_stop),
        stepSize=repr(model.default_step)) + "/>")
    return out


def start_attr(v):
    if v.start is None or v.type == "String":
        return None
    if v.type == "Boolean":
        return "true" if v.start else "false"
    return xml_number(v.start)


def fmi2_description(model):
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + attrs(
               fmiVersion="2.0", modelName=model.name, guid=model.token,
               description=model.description, version=model.version,
               generationTool="vsa-cosim fmugen.py", variableNamingConvention="flat",
               numberOfEventIndicators=str(len(model.event_indicators))) + ">"]
    if model.me:
        out += ["  <ModelExchange" + attrs(
            modelIdentifier=model.name, needsExecutionTool="false",
            completedIntegratorStepNotNeeded="true", canBeInstantiatedOnlyOncePerProcess="false",
            canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
            canSerializeFMUstate="true", providesDirectionalDerivative="false") + ">"]
        out += fmi2_source_files(model) + ["  </ModelExchange>"]
    out += ["  <CoSimulation" + attrs(
               modelIdentifier=model.name, needsExecutionTool="false",
               canHandleVariableCommunicationStepSize=xml_bool(model.variable_step),
               canInterpolateInputs="false",
               maxOutputDerivativeOrder="0", canRunAsynchronuously="false",
               canBeInstantiatedOnlyOncePerProcess="false",
               canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
               canSerializeFMUstate="true", providesDirectionalDerivative="false") + ">"]
    out += fmi2_source_files(model) + ["  </CoSimulation>"]
    out += unit_definitions(model)
    if model.enums:
        out.append("  <TypeDefinitions>")
        for ename, edef in model.enums.items():
            out.append(f"    <SimpleType name={quoteattr(ename)}>")
            out.append("      <Enumeration>")
            for i, (item, desc) in enumerate(zip(edef["items"], edef["descriptions"])):
                out.append(f"        <Item{attrs(name=item, value=i + 1, description=desc or None)}/>")
            out += ["      </Enumeration>", "    </SimpleType>"]
        out.append("  </TypeDefinitions>")
    out += log_categories_and_experiment(model)
    # No "time" variable in FMI 2 (it is optional there): the FMI Library behind
    # libcosim and PyFMI wrongly asks an independent variable for a start value.
    out.append("  <ModelVariables>")
    index = {}
    for i, v in enumerate(model.vars):
        index[v.name] = i + 1
        out.append("    <ScalarVariable" + attrs(
            name=v.name, valueReference=v.vr, description=v.description or None,
            causality=v.causality, variability=v.variability, initial=v.initial) + ">")
        elem = v.type
        extra = {}
        if v.type == "Enumeration":
            extra["declaredType"] = v.enum
        if v.derivative:
            extra["derivative"] = index[v.derivative]
        if v.type == "String":
            start = v.start
        else:
            start = start_attr(v)
        out.append(f"      <{elem}" + attrs(
            **extra, unit=v.unit, displayUnit=v.display_unit, start=start,
            min=None if v.min is None else xml_number(v.min if v.type == "Real" else int(v.min)),
            max=None if v.max is None else xml_number(v.max if v.type == "Real" else int(v.max)))
            + "/>")
        out.append("    </ScalarVariable>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    outputs = [v for v in model.vars if v.causality == "output"]
    if outputs:
        out.append("    <Outputs>")
        for v in outputs:
            deps = " ".join(str(index[d]) for d in v.depends)
            out.append(f'      <Unknown index="{index[v.name]}" dependencies="{deps}"/>')
        out.append("    </Outputs>")
    if model.derivatives:
        out.append("    <Derivatives>")
        out += [f'      <Unknown index="{index[d.name]}"/>' for d in model.derivatives]
        out.append("    </Derivatives>")
    initial = initial_unknowns(model)
    if initial:
        out.append("    <InitialUnknowns>")
        for v in initial:
            deps = initial_dependencies(model, v, lambda w: index[w.name])
            out.append(f'      <Unknown index="{index[v.name]}" dependencies="{deps}"/>')
        out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def fmi2_source_files(model):
    return (["    <SourceFiles>"]
            + [f"      <File name={quoteattr(s)}/>" for s in source_files(model, 2) if s.endswith(".c")]
            + ["    </SourceFiles>"])


def initial_unknowns(model):
    """Calculated outputs, and (Model Exchange) the states and derivatives that are
    calculated locals: the standard lists both in the initialization's unknowns."""
    me_locals = {v.name for v in model.derivatives} | {v.name for v in model.states}
    return [v for v in model.vars if v.initial == "calculated"
            and (v.causality != "local" or v.name in me_locals)]


def initial_dependencies(model, v, key):
    """An initial unknown depends on its feedthrough inputs and on the
    parameters (their values are known, initial="exact", before it is); a
    derivative on every input."""
    known = [w for w in model.vars
             if w.name in v.depends or (w.causality == "parameter")
             or (v.derivative and w.causality == "input")]
    return " ".join(str(key(w)) for w in sorted(known, key=key))


def fmi3_description(model):
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + attrs(
               fmiVersion="3.0", modelName=model.name, instantiationToken=model.token,
               description=model.description, version=model.version,
               generationTool="vsa-cosim fmugen.py", variableNamingConvention="flat") + ">"]
    if model.me:
        out.append("  <ModelExchange" + attrs(
            modelIdentifier=model.name, needsExecutionTool="false",
            canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
            canSerializeFMUState="true", providesDirectionalDerivatives="false",
            providesAdjointDerivatives="false", providesPerElementDependencies="false",
            needsCompletedIntegratorStep="false", providesEvaluateDiscreteStates="false") + "/>")
    out += ["  <CoSimulation" + attrs(
               modelIdentifier=model.name, needsExecutionTool="false",
               canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
               canSerializeFMUState="true", providesDirectionalDerivatives="false",
               providesAdjointDerivatives="false", providesPerElementDependencies="false",
               fixedInternalStepSize=(None if model.fixed_internal_step is None
                                      else repr(model.fixed_internal_step)),
               canHandleVariableCommunicationStepSize=xml_bool(model.variable_step),
               hasEventMode="false",
               providesIntermediateUpdate="false", canReturnEarlyAfterIntermediateUpdate="false",
               providesEvaluateDiscreteStates="false") + "/>"]
    out += unit_definitions(model)
    if model.enums:
        out.append("  <TypeDefinitions>")
        for ename, edef in model.enums.items():
            out.append(f"    <EnumerationType name={quoteattr(ename)}>")
            for i, (item, desc) in enumerate(zip(edef["items"], edef["descriptions"])):
                out.append(f"      <Item{attrs(name=item, value=i + 1, description=desc or None)}/>")
            out.append("    </EnumerationType>")
        out.append("  </TypeDefinitions>")
    out += log_categories_and_experiment(model)
    out.append("  <ModelVariables>")
    out.append('    <Float64 name="time" valueReference="0" causality="independent"'
               ' variability="continuous" unit="s" description="Simulation time"/>')
    for v in model.vars:
        elem = FMI3_TYPES[v.type]
        a = attrs(name=v.name, valueReference=v.vr, description=v.description or None,
                  causality=v.causality, variability=v.variability, initial=v.initial,
                  declaredType=v.enum, unit=v.unit, displayUnit=v.display_unit,
                  derivative=vr_of(model, v.derivative),
                  min=None if v.min is None else xml_number(v.min if v.type == "Real" else int(v.min)),
                  max=None if v.max is None else xml_number(v.max if v.type == "Real" else int(v.max)),
                  start=start_attr(v))
        if v.type == "String" and v.start is not None:
            out.append(f"    <{elem}{a}>")
            out.append(f"      <Start value={quoteattr(v.start)}/>")
            out.append(f"    </{elem}>")
        else:
            out.append(f"    <{elem}{a}/>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    vr = {v.name: v.vr for v in model.vars}
    for v in model.vars:
        if v.causality == "output":
            deps = " ".join(str(vr[d]) for d in v.depends)
            out.append(f'    <Output valueReference="{v.vr}" dependencies="{deps}"/>')
    out += [f'    <ContinuousStateDerivative valueReference="{d.vr}"/>' for d in model.derivatives]
    for v in initial_unknowns(model):
        deps = initial_dependencies(model, v, lambda w: w.vr)
        out.append(f'    <InitialUnknown valueReference="{v.vr}" dependencies="{deps}"/>')
    out += [f'    <EventIndicator valueReference="{vr_of(model, z)}"/>' for z in model.event_indicators]
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def vr_of(model, name):
    return None if name is None else next(v.vr for v in model.vars if v.name == name)


def source_files(model, fmi):
    """Base names of the files shipped in sources/ (flat), .c first."""
    own = [Path(s).name for s in model.sources]
    return model.glue_sources(fmi) + ["fmu_vars.c"] + own


LIBRARIES = {"m": "the C math library (libm): link with -lm"}


def fmi3_build_description(model):
    files = [s for s in source_files(model, 3) if s.endswith(".c")]
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<fmiBuildDescription fmiVersion="3.0">',
           f"  <BuildConfiguration modelIdentifier={quoteattr(model.name)}>",
           # no fused multiply-add: the FMU's numbers are the same bits on every platform
           '    <SourceFileSet language="C99" compilerOptions="-ffp-contract=off">']
    out += [f"      <SourceFile name={quoteattr(s)}/>" for s in files]
    out.append("    </SourceFileSet>")
    # external: a system library the FMU links against but does not ship
    out += [f"    <Library{attrs(name=lib, external='true', description=LIBRARIES.get(lib))}/>"
            for lib in model.libraries]
    out += ["  </BuildConfiguration>", "</fmiBuildDescription>"]
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model_dir")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        model = load_model(args.model_dir)
    except DefinitionError as exc:
        print(f"fmugen: {exc}", file=sys.stderr)
        return 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"fmu_vars.h": write_vars_h(model), "fmu_vars.c": write_vars_c(model),
             "modelDescription2.xml": fmi2_description(model),
             "modelDescription3.xml": fmi3_description(model),
             "buildDescription.xml": fmi3_build_description(model)}
    for name, text in files.items():
        target = out / name
        if not target.exists() or target.read_text() != text:
            target.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
