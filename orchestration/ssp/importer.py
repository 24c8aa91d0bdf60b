"""`cosim run X.ssp`: an SSP 1.0 archive (ours or another tool's) as a Config.

Read: one top-level System of FMU Components, their inline or .ssv
ParameterBindings (Real, Integer, Boolean, String, Enumeration values, with
units), Connections between components with an optional LinearTransformation,
and the DefaultExperiment. The step comes from our annotation, else libcosim's
(OSP FixedStepAlgorithm baseStepSize), else the components' OSP step size hints,
else the first FMU's DefaultExperiment stepSize. Anything else that changes the
numbers (nested systems, system connectors, signal dictionaries, parameter
mappings, other transformations, several parameter sets to choose from) is
refused with an error naming the element and its line."""

import atexit
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse

from lxml import etree

from ..config.files import Loc
from ..config.schema import (DEFAULT_STEP, ComponentConfig, Config, ConnectionConfig, MetricsConfig, OutputsConfig,
                             RecordConfig, Setting, SimulationConfig, check_timing)
from ..errors import CosimError
from .names import FMU_TYPE, OSP, OSP_TYPE, PARAMETER_SET_TYPE, SSC, SSD, SSD_NAME, SSV, VSA, VSA_TYPE, q

# Elements that would change what runs if ignored: refused by name.
REFUSED = {
    q(SSD, "SignalDictionaryReference"): "signal dictionaries",
    q(SSD, "SignalDictionaries"): "signal dictionaries",
    q(SSD, "ParameterMapping"): "parameter mappings",
    q(SSC, "BooleanMappingTransformation"): "boolean mapping transformations",
    q(SSC, "IntegerMappingTransformation"): "integer mapping transformations",
    q(SSC, "EnumerationMappingTransformation"): "enumeration mapping transformations",
}
SSV_VALUES = ("Real", "Integer", "Boolean", "String", "Enumeration")


class _Archive:
    def __init__(self, path):
        self.path = Path(path)
        if not self.path.is_file():
            raise CosimError(str(path), "SSP file not found", "check the path")
        if not zipfile.is_zipfile(self.path):
            raise CosimError(str(path), "not an SSP archive (not a zip file)", "give an .ssp file")
        self.dir = Path(tempfile.mkdtemp(prefix="cosim-ssp-"))
        atexit.register(shutil.rmtree, self.dir, True)
        with zipfile.ZipFile(self.path) as z:
            for name in z.namelist():
                if name.startswith("/") or ".." in PurePosixPath(name).parts:
                    raise CosimError(str(path), f"archive member '{name}' points outside the archive",
                                     "re-export the SSP")
            z.extractall(self.dir)
        if not (self.dir / SSD_NAME).is_file():
            raise CosimError(str(path), f"the archive has no {SSD_NAME}", "an SSP archive holds it at its top")

    def loc(self, el=None, name=SSD_NAME):
        return Loc(f"{self.path}!{name}", el.sourceline if el is not None else None)

    def parse(self, name):
        try:
            return etree.parse(str(self.dir / name)).getroot()
        except (OSError, etree.XMLSyntaxError) as e:
            raise CosimError(str(self.loc(name=name)), f"cannot read the XML: {e}", "fix or re-export the file") \
                from None


# SSD implementation -> the component's interface (None: the FMU's default)
IMPLEMENTATIONS = {"any": None, "CoSimulation": "cs", "ModelExchange": "me"}


def _refuse(archive, el, what, hint="run it in a tool that supports it, or flatten the system"):
    tag = etree.QName(el).localname
    raise CosimError(str(archive.loc(el)), f"<{tag}> is not supported by cosim run ({what})", hint)


def _check_refused(archive, root):
    for el in root.iter():
        if el.tag in REFUSED:
            _refuse(archive, el, REFUSED[el.tag])


def _number(archive, el, attr, default=None):
    text = el.get(attr)
    if text is None:
        if default is None:
            raise CosimError(str(archive.loc(el)), f"<{etree.QName(el).localname}> has no {attr}",
                             f"give {attr}=\"...\"")
        return default
    try:
        return float(text)
    except ValueError:
        raise CosimError(str(archive.loc(el)), f"{attr}=\"{text}\" is not a number", "give a number") from None


def _value(archive, param, name):
    found = [c for c in param if etree.QName(c).namespace == SSV and etree.QName(c).localname in SSV_VALUES]
    if len(found) != 1:
        raise CosimError(str(archive.loc(param)), f"parameter '{name}' needs exactly one of "
                         f"ssv:{', ssv:'.join(SSV_VALUES)}", "give one value element")
    v = found[0]
    kind, text = etree.QName(v).localname, v.get("value")
    if text is None:
        raise CosimError(str(archive.loc(v)), f"parameter '{name}' has no value", "give value=\"...\"")
    if kind == "Real":
        return _number(archive, v, "value"), v.get("unit")
    if kind == "Integer":
        try:
            return int(text), None
        except ValueError:
            raise CosimError(str(archive.loc(v)), f"parameter '{name}': '{text}' is not an integer",
                             "give an integer") from None
    if kind == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise CosimError(str(archive.loc(v)), f"parameter '{name}': '{text}' is not a boolean",
                             "give true or false")
        return text in ("true", "1"), None
    return text, None  # String; Enumeration: the item name, as a config gives it


def _parameter_sets(archive, comp_el, cname):
    """The parameter values bound to one component: name -> Setting."""
    settings = {}
    bindings = comp_el.find(q(SSD, "ParameterBindings"))
    if bindings is None:
        return settings
    for binding in bindings.findall(q(SSD, "ParameterBinding")):
        if binding.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            _refuse(archive, binding, f"parameter binding of type {binding.get('type')}")
        prefix = binding.get("prefix", "")
        source = binding.get("source")
        if source:
            name = _relative(archive, binding, source, "ParameterBinding source")
            root, where = archive.parse(name), name
            sets = [root] if root.tag == q(SSV, "ParameterSet") else []
        else:
            values = binding.find(q(SSD, "ParameterValues"))
            sets = [] if values is None else values.findall(q(SSV, "ParameterSet"))
            where = SSD_NAME
        if len(sets) != 1:
            _refuse(archive, binding, "a binding needs exactly one ssv:ParameterSet")
        params = sets[0].find(q(SSV, "Parameters"))
        for param in ([] if params is None else params.findall(q(SSV, "Parameter"))):
            pname = param.get("name", "")
            if prefix:
                if not pname.startswith(prefix):
                    continue
                pname = pname[len(prefix):]
            value, unit = _value(archive, param, pname)
            settings[pname] = Setting(value, unit, archive.loc(param, where))
    return settings


def _relative(archive, el, ref, what):
    """A source reference inside the archive -> its path relative to the archive root."""
    parsed = urlparse(ref)
    if parsed.scheme not in ("", "file") or parsed.netloc:
        _refuse(archive, el, f"{what} '{ref}' outside the archive", "put the file into the archive")
    rel = unquote(parsed.path).lstrip("./") if parsed.scheme == "" else unquote(parsed.path)
    path = (archive.dir / rel).resolve()
    if archive.dir.resolve() not in path.parents or not path.is_file():
        raise CosimError(str(archive.loc(el)), f"{what} '{ref}' is not in the archive",
                         "the archive must contain every file it references")
    return str(path.relative_to(archive.dir.resolve()))


def _components(archive, system):
    elements = system.find(q(SSD, "Elements"))
    comps, hints = {}, []
    for el in ([] if elements is None else elements):
        if not isinstance(el.tag, str):
            continue  # comments
        if el.tag == q(SSD, "System"):
            _refuse(archive, el, "nested systems")
        if el.tag != q(SSD, "Component"):
            _refuse(archive, el, "an element other than an FMU component")
        name = el.get("name", "")
        ctype = el.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            _refuse(archive, el, f"component type {ctype}", "only FMUs (application/x-fmu-sharedlibrary) run")
        implementation = el.get("implementation", "any")
        if implementation not in IMPLEMENTATIONS:
            _refuse(archive, el, f"implementation=\"{implementation}\"",
                    "use CoSimulation, ModelExchange or leave it out")
        fmu = archive.dir / _relative(archive, el, el.get("source", ""), f"component '{name}' source")
        comps[name] = ComponentConfig(name, fmu, _parameter_sets(archive, el, name), {}, archive.loc(el),
                                      archive.loc(el), IMPLEMENTATIONS[implementation])
        for ann in el.iter(q(SSC, "Annotation")):
            if ann.get("type") == OSP_TYPE:
                hint = ann.find(q(OSP, "StepSizeHint"))
                if hint is not None:
                    hints.append(_number(archive, hint, "value"))
    if not comps:
        raise CosimError(str(archive.loc(system)), "the system has no components", "add FMU components")
    return comps, hints


def _connections(archive, system, comps):
    out = []
    conns = system.find(q(SSD, "Connections"))
    for el in ([] if conns is None else conns.findall(q(SSD, "Connection"))):
        src, dst = el.get("startElement"), el.get("endElement")
        if not src or not dst:
            _refuse(archive, el, "connections to the system's own connectors")
        for name in (src, dst):
            if name not in comps:
                raise CosimError(str(archive.loc(el)), f"connection names unknown element '{name}'",
                                 f"elements are: {', '.join(comps)}")
        gain, offset, transformed = 1.0, 0.0, False
        lin = el.find(q(SSC, "LinearTransformation"))
        if lin is not None:
            gain, offset, transformed = _number(archive, lin, "factor", 1.0), _number(archive, lin, "offset", 0.0), True
        if el.get("suppressUnitConversion") in ("true", "1"):
            _refuse(archive, el, "suppressUnitConversion=\"true\"", "connect variables of the same unit")
        out.append(ConnectionConfig(src, el.get("startConnector", ""), dst, el.get("endConnector", ""), gain, offset,
                                    transformed, archive.loc(el)))
    return out


def _experiment(archive, root, comps, hints):
    exp = root.find(q(SSD, "DefaultExperiment"))
    locs = {k: archive.loc(exp if exp is not None else root) for k in ("start", "stop", "step", "algorithm")}
    start, stop, step, algorithm = 0.0, None, None, "jacobi"
    if exp is not None:
        start = _number(archive, exp, "startTime", 0.0)
        if exp.get("stopTime") is not None:
            stop = _number(archive, exp, "stopTime")
        for ann in exp.iter(q(SSC, "Annotation")):
            mine = ann.find(q(VSA, "Experiment"))
            if ann.get("type") == VSA_TYPE and mine is not None:
                step = _number(archive, mine, "stepSize")
                algorithm = mine.get("algorithm", "jacobi")
                locs["step"] = locs["algorithm"] = archive.loc(mine)
                break
            fixed = ann.find(f"{q(OSP, 'Algorithm')}/{q(OSP, 'FixedStepAlgorithm')}")
            if ann.get("type") == OSP_TYPE and fixed is not None and step is None:
                step = _number(archive, fixed, "baseStepSize")
                locs["step"] = archive.loc(fixed)
    if step is None:
        step = min(hints) if hints else _fmu_step(comps)
    if stop is None:
        raise CosimError(str(locs["stop"]), "the SSP gives no DefaultExperiment stopTime",
                         "run it with --stop T")
    if algorithm not in ("jacobi", "gauss-seidel"):
        raise CosimError(str(locs["algorithm"]), f"unknown algorithm '{algorithm}'", "use jacobi or gauss-seidel")
    sim = SimulationConfig(start, stop, step, algorithm, False, locs)
    sim.given |= {"start", "stop", "step", "algorithm"}  # the SSP's values win over the FMUs' DefaultExperiment
    return sim


def _fmu_step(comps):
    from ..system.fmu_info import load_fmu_info

    for comp in comps.values():
        exp = load_fmu_info(comp.fmu, comp.fmu_loc).md.defaultExperiment
        if exp is not None and exp.stepSize:
            return float(exp.stepSize)
    return DEFAULT_STEP


def load_ssp(path):
    """Read and check an SSP archive -> Config (FMUs extracted to a temporary folder)."""
    archive = _Archive(path)
    root = archive.parse(SSD_NAME)
    if root.tag != q(SSD, "SystemStructureDescription"):
        raise CosimError(str(archive.loc(root)), f"root element {root.tag} is not an SSP 1.0 "
                         "ssd:SystemStructureDescription", "export the system as SSP 1.0")
    _check_refused(archive, root)
    system = root.find(q(SSD, "System"))
    if system is None:
        raise CosimError(str(archive.loc(root)), "no <System>", "an SSD holds one System")
    if system.find(q(SSD, "Connectors")) is not None and len(system.find(q(SSD, "Connectors"))):
        _refuse(archive, system.find(q(SSD, "Connectors")), "connectors of the top-level system (its inputs"
                " and outputs have nothing to connect to in a standalone run)")
    comps, hints = _components(archive, system)
    sim = _experiment(archive, root, comps, hints)
    check_timing(sim)  # e.g. a stop time that is no whole number of steps: says which would be
    top = archive.loc(root)
    return Config(path=Path(path), name=Path(path).stem, simulation=sim, components=comps,
                  connections=_connections(archive, system, comps),
                  record=RecordConfig(None, None, top, top, []), outputs=OutputsConfig(),
                  metrics=MetricsConfig(), plots=[])
