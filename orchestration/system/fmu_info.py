"""What the master needs to know about one FMU file, read from its
modelDescription.xml through fmpy: variables, units and the direct-feedthrough
dependencies of ModelStructure."""

import os
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy import read_model_description

from ..errors import CosimError
from ..config.units import unit_table

# FMI type name -> the master's type family
FAMILY = {
    "Real": "Real", "Float64": "Real", "Float32": "Real",
    "Integer": "Integer", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer", "UInt16": "Integer",
    "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
    "Boolean": "Boolean", "Enumeration": "Enumeration", "String": "String",
    "Binary": "Binary", "Clock": "Clock",
}


@dataclass
class Variable:
    name: str
    vr: int
    fmi_type: str  # as in the modelDescription: Real, Float64, Int32, ...
    family: str  # Real | Integer | Boolean | Enumeration | String | ...
    causality: str
    variability: str
    initial: str | None
    unit: str | None
    display_unit: str | None
    start: str | None
    min: float | None
    max: float | None
    items: list  # enumeration item names, in value order
    item_values: list
    description: str
    dimensions: list = None  # FMI 3 arrays: [(fixed size or None, structural parameter vr or None)]

    @property
    def is_array(self):
        return bool(self.dimensions)

    @property
    def int_range(self):
        """(lo, hi) of an integer type (exact Python ints), else None."""
        return INT_RANGES.get(self.fmi_type)


# each integer type's range (FMI 2 Integer and Enumeration are C int, FMI 3 Enumeration Int64)
INT_RANGES = {"Integer": (-2**31, 2**31 - 1), "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
              "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1),
              "UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}


def _bound(text, fmi_type):
    """min/max exactly: a Python int for integer types (no float64 in between)."""
    if text is None:
        return None
    if fmi_type in INT_RANGES or fmi_type == "Enumeration":
        try:
            return int(str(text))
        except ValueError:
            return int(float(text))
    return float(text)


def _dimensions(v):
    dims = getattr(v, "dimensions", None) or []
    out = []
    for d in dims:
        size = getattr(d, "start", None)
        ref = getattr(d, "valueReference", None)
        var = getattr(d, "variable", None)
        out.append((int(size) if size is not None else None,
                    ref if ref is not None else (var.valueReference if var is not None else None)))
    return out


def _variable(v):
    dt = v.declaredType
    unit = v.unit or (dt.unit if dt is not None else None)
    display = v.displayUnit or (dt.displayUnit if dt is not None else None)
    vmin = v.min if v.min is not None else (dt.min if dt is not None else None)
    vmax = v.max if v.max is not None else (dt.max if dt is not None else None)
    items = [it.name for it in dt.items] if dt is not None and dt.items else []
    values = [int(it.value) for it in dt.items] if dt is not None and dt.items else []
    return Variable(v.name, v.valueReference, v.type, FAMILY.get(v.type, v.type), v.causality or "local",
                    v.variability or "continuous", v.initial, unit, display, v.start,
                    _bound(vmin, v.type) if v.type != "Boolean" else None,
                    _bound(vmax, v.type) if v.type != "Boolean" else None,
                    items, values, v.description or "", _dimensions(v))


def _integer_bounds(path, variables):
    """min/max of FMI 3 integer variables from the XML itself (fmpy leaves
    them out), exactly."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    mv = root.find("ModelVariables")
    for el in (mv if mv is not None else []):
        var = variables.get(el.get("name"))
        if var is None or el.tag not in INT_RANGES:
            continue
        if var.min is None and el.get("min") is not None:
            var.min = int(el.get("min"))
        if var.max is None and el.get("max") is not None:
            var.max = int(el.get("max"))


class FmuInfo:
    """One FMU file: its variables and structure (no instance)."""

    def __init__(self, path, md, interface="cs"):
        self.path = Path(path)
        self.md = md
        self.fmi = int(md.fmiVersion.split(".")[0])
        self.interface = interface  # "cs" co-simulation | "me" model exchange (the master integrates it)
        self.kind = md.coSimulation if interface == "cs" else md.modelExchange
        self.model_identifier = self.kind.modelIdentifier
        self.interfaces = [k for k, x in (("cs", md.coSimulation), ("me", md.modelExchange)) if x is not None]
        self.guid = md.guid
        self.units = unit_table(md)
        de = md.defaultExperiment
        # DefaultExperiment: {start, stop, step} the FMU proposes (floats; absent keys left out)
        self.default_experiment = {} if de is None else {
            k: float(getattr(de, a)) for k, a in (("start", "startTime"), ("stop", "stopTime"), ("step", "stepSize"))
            if getattr(de, a, None) is not None}
        self.variables = {v.name: _variable(v) for v in md.modelVariables}
        if self.fmi == 3:
            _integer_bounds(self.path, self.variables)
        self.inputs = [n for n, v in self.variables.items() if v.causality == "input"]
        self.outputs = [n for n, v in self.variables.items() if v.causality == "output"]
        self.feedthrough = self._dependencies(md.outputs)
        self.initial_dependencies = self._dependencies(md.initialUnknowns)
        for out in self.outputs:  # an output ModelStructure forgets depends on all inputs (FMI)
            self.feedthrough.setdefault(out, frozenset(self.inputs))

    def _dependencies(self, unknowns):
        deps = {}
        inputs = set(self.inputs)
        for u in unknowns or []:
            if u.variable is None:
                continue
            if u.dependencies is None:  # attribute absent: depends on all knowns
                deps[u.variable.name] = frozenset(inputs)
            else:
                deps[u.variable.name] = frozenset(d.name for d in u.dependencies if d.name in inputs)
        return deps

    @property
    def label(self):
        return self.path.name

    @property
    def interface_name(self):
        return "co-simulation" if self.interface == "cs" else "model exchange"


_cache = {}


INTERFACES = ("cs", "me")
HIL_MARKER = "hil_controller"  # the variable every HIL proxy has (c_src/hil/build_hil.py)


def load_fmu_info(path, where="FMU", interface=None, interface_loc=None):
    """Read and check an FMU file; `where` names the config line for errors.
    interface: "cs" | "me" (a component's `interface` key), None for its
    default: co-simulation when the FMU has it, else model exchange."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError:
        st = None
    if st is None:
        raise CosimError(str(where), f"FMU file not found: {path}",
                         "build it (make fmus) or correct the path, which is relative to the config file")
    if stat.S_ISDIR(st.st_mode):
        raise CosimError(str(where), f"{path} is a folder, not an FMU file", "give the path of the .fmu file")
    # the file itself, whatever path names it: one stat per run of a sweep, not a resolve
    key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, interface)
    if key in _cache:
        return _cache[key]
    if not zipfile.is_zipfile(path):
        raise CosimError(str(where), f"{path} is not an FMU (not a zip archive)", "rebuild or re-export the FMU")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions with the reason
        raise CosimError(str(where), f"cannot read the modelDescription.xml of {path.name}: {e}",
                         "re-export the FMU; `fmpy validate` shows the details") from None
    if md.fmiVersion.split(".")[0] not in ("2", "3"):
        raise CosimError(str(where), f"{path.name} is FMI {md.fmiVersion}", "use an FMI 2.0 or FMI 3.0 FMU")
    chosen = _interface(path, md, interface, interface_loc or where)
    kind = md.coSimulation if chosen == "cs" else md.modelExchange
    _check_binary(path, md, kind, where)
    info = FmuInfo(path, md, chosen)
    _cache[key] = info
    return info


def _interface(path, md, interface, where):
    """The interface a component uses: the one asked for, which the FMU must have."""
    has = {"cs": md.coSimulation is not None, "me": md.modelExchange is not None}
    if interface is None:
        if not any(has.values()):
            raise CosimError(str(where), f"{path.name} has neither a co-simulation nor a model exchange interface",
                             "re-export the model as an FMI 2.0 or 3.0 FMU")
        return "cs" if has["cs"] else "me"
    if interface not in INTERFACES:
        raise CosimError(str(where), f"unknown interface '{interface}'",
                         'use interface = "cs" (co-simulation) or "me" (model exchange)')
    if not has[interface]:
        other = "co-simulation" if interface == "me" else "model exchange"
        raise CosimError(str(where), f"{path.name} has no {'model exchange' if interface == 'me' else 'co-simulation'}"
                         f" interface" + (f" (it has {other} only)" if any(has.values()) else ""),
                         f'use interface = "{"cs" if interface == "me" else "me"}" or export the model with that '
                         'interface' if any(has.values()) else "re-export the model")
    return interface


def _check_binary(path, md, kind, where):
    folder = fmpy.platform if md.fmiVersion.startswith("2") else fmpy.platform_tuple
    lib = f"binaries/{folder}/{kind.modelIdentifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    if lib not in names:
        found = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        raise CosimError(str(where), f"{path.name} has no binary for this platform ({lib} is missing; "
                         f"it has: {', '.join(found) or 'no binaries'})",
                         "rebuild the FMU for this platform from its sources")
