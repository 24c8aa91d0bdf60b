"""`cosim export-ssp CONFIG OUT.ssp`: a config as an SSP 1.0 archive.

The archive holds SystemStructure.ssd and every FMU under resources/. The SSD has
one Component per config component (its inputs, outputs and bound parameters as
Connectors), one Connection per config connection (a LinearTransformation when
gain, offset or a unit conversion changes the value), the parameter and start
values as inline ParameterValues in the FMU's own units, the units they use, and
a DefaultExperiment with start and stop time. The step goes into two
annotations: the Open Simulation Platform's (libcosim reads it) and ours
(with the master algorithm, so `cosim run OUT.ssp` repeats the original run)."""

import argparse
import sys
import zipfile
from pathlib import Path

from lxml import etree

from ..config.schema import load_config
from ..errors import CosimError
from ..system.plan import build_plan
from .names import (BASE_UNITS, FMU_TYPE, OSP, OSP_TYPE, PREFIXES, SSC, SSD, SSD_NAME, SSV, VSA,
                    VSA_TYPE, q)

CONNECTOR_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}


def _num(x):
    return repr(float(x))


def _sub(parent, ns, tag, **attrs):
    return etree.SubElement(parent, q(ns, tag), {k: str(v) for k, v in attrs.items() if v is not None})


def _archive_names(plan):
    """component -> resources/<file>.fmu; one copy per FMU file."""
    names, used = {}, {}
    for cname, comp in plan.components.items():
        path = comp.info.path.resolve()
        name = f"resources/{path.name}"
        if used.get(name, path) != path:
            name = f"resources/{cname}_{path.name}"
        used[name] = path
        names[cname] = name
    return names


class LibcosimNote(str):
    """A warning that concerns only users who run the archive in libcosim: printed
    with --verbose."""


def _enum_warning(cname, var, value):
    item = var.items[var.item_values.index(value)] if value in var.item_values else str(value)
    start = int(var.start) if var.start and var.start.lstrip("-").isdigit() else None
    start_item = var.items[var.item_values.index(start)] if start in var.item_values else var.start
    same = ("equal to the FMU's start value, so libcosim's numbers are the same" if value == start
            else f"libcosim runs with the FMU's start value '{start_item}' instead, so its numbers differ")
    return LibcosimNote(
        f"{cname}.{var.name} = '{item}' is written as ssv:Integer value=\"{value}\": SSP's ssv:Enumeration"
        " makes libcosim abort, and libcosim ignores FMI 2 Enumeration variables altogether"
        f" ('not supported'), so it cannot apply this value; {same}")


def _binding_value(param, var, value):
    fam = var.family
    if fam == "Real":
        _sub(param, SSV, "Real", value=_num(value), unit=var.unit or None)
    elif fam == "Integer" or fam == "Enumeration":
        _sub(param, SSV, "Integer", value=int(value))
    elif fam == "Boolean":
        _sub(param, SSV, "Boolean", value="true" if value else "false")
    else:
        _sub(param, SSV, "String", value=str(value))


def _connector(parent, var):
    c = _sub(parent, SSD, "Connector", name=var.name, kind=var.causality)
    _sub(c, SSC, CONNECTOR_TYPES[var.family], **({"unit": var.unit} if var.family == "Real" and var.unit else {}))


def _component(elements, cname, comp, source, units, warnings):
    el = _sub(elements, SSD, "Component", name=cname, type=FMU_TYPE, source=source,
              **({"implementation": "ModelExchange"} if comp.info.interface == "me" else {}))
    connectors = _sub(el, SSD, "Connectors")
    bound = {var.name for var, _ in comp.settings}
    for var in comp.info.variables.values():
        wanted = var.causality in ("input", "output") or (var.name in bound and var.causality == "parameter")
        if not wanted:
            continue
        if var.family not in CONNECTOR_TYPES:
            if var.causality != "parameter":
                warnings.append(f"{cname}.{var.name}: a {var.family} {var.causality} gets no connector"
                                " (libcosim aborts on ssc:Enumeration connectors)")
            continue
        _connector(connectors, var)
        if var.family == "Real" and var.unit:
            units[var.unit] = comp.info.units.get(var.unit)
    if not len(connectors):
        el.remove(connectors)
    if comp.settings:
        binding = _sub(_sub(el, SSD, "ParameterBindings"), SSD, "ParameterBinding")
        pset = _sub(_sub(binding, SSD, "ParameterValues"), SSV, "ParameterSet", version="1.0", name=cname)
        params = _sub(pset, SSV, "Parameters")
        for var, value in comp.settings:
            _binding_value(_sub(params, SSV, "Parameter", name=var.name), var, value)
            if var.family == "Enumeration":
                warnings.append(_enum_warning(cname, var, value))


def _units(root, units):
    if not units:
        return
    el = _sub(root, SSD, "Units")
    for name in sorted(units):
        u = units[name]
        unit = _sub(el, SSC, "Unit", name=name)
        attrs = {}
        if u is not None and u.exponents is not None:
            attrs = {e: n for e, n in zip(BASE_UNITS, u.exponents) if n}
            if u.factor != 1.0:
                attrs["factor"] = _num(u.factor)
            if u.offset != 0.0:
                attrs["offset"] = _num(u.offset)
        _sub(unit, SSC, "BaseUnit", **attrs)


def system_description(cfg, plan, sources):
    """The SystemStructure.ssd of a checked config -> (XML bytes, warnings)."""
    warnings = []
    root = etree.Element(q(SSD, "SystemStructureDescription"), nsmap=PREFIXES,
                         attrib={"name": cfg.name, "version": "1.0", "generationTool": "vsa-cosim export-ssp"})
    system = _sub(root, SSD, "System", name=cfg.name)
    elements = _sub(system, SSD, "Elements")
    units = {}
    for cname, comp in plan.components.items():
        _component(elements, cname, comp, sources[cname], units, warnings)
    if plan.connections or plan.text_connections:
        conns = _sub(system, SSD, "Connections")
        for c in plan.connections + plan.text_connections:
            el = _sub(conns, SSD, "Connection", startElement=c.src_comp, startConnector=c.src.name,
                      endElement=c.dst_comp, endConnector=c.dst.name)
            if c.gain != 1.0 or c.offset != 0.0:
                _sub(el, SSC, "LinearTransformation", factor=_num(c.gain), offset=_num(c.offset))
    _units(root, units)
    sim = cfg.simulation
    exp = _sub(root, SSD, "DefaultExperiment", startTime=_num(sim.start), stopTime=_num(sim.stop))
    notes = _sub(exp, SSD, "Annotations")
    _sub(_sub(_sub(notes, SSC, "Annotation", type=OSP_TYPE), OSP, "Algorithm"), OSP, "FixedStepAlgorithm",
         baseStepSize=_num(sim.step))
    _sub(_sub(notes, SSC, "Annotation", type=VSA_TYPE), VSA, "Experiment", algorithm=sim.algorithm,
         stepSize=_num(sim.step))
    if sim.algorithm != "jacobi":
        warnings.append(LibcosimNote(
            f"the config runs {sim.algorithm}; libcosim's fixed-step algorithm steps all FMUs"
            " from the same values (Jacobi), so libcosim's numbers will differ from this config's."
            f" `cosim run` of the archive repeats the config's own order (annotation {VSA_TYPE})"))
    if sim.realtime:
        warnings.append("realtime = true is not written: SSP has no real-time pacing")
    left = [name for name, given in (("[record]", cfg.record.variables is not None),
                                     ("[metrics]", cfg.metrics.given), ("[[plot]]", bool(cfg.plots)))
            if given]
    if left:
        warnings.append(f"{', '.join(left)} of the config are not part of SSP and not exported;"
                        " `cosim run` of the archive records every output")
    xml = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return xml, warnings


def export_ssp(cfg, out):
    """Write the archive for Config cfg to out. Returns the export's warnings."""
    plan = build_plan(cfg)
    sources = _archive_names(plan)
    xml, warnings = system_description(cfg, plan, sources)
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".part")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, xml)
            for cname, name in sources.items():
                if name not in z.namelist():
                    z.write(plan.components[cname].info.path, name)
        tmp.replace(out)
    except OSError as e:
        raise CosimError(str(out), f"cannot write the SSP archive: {e.strerror or e}",
                         "choose a path you can write") from None
    return warnings


def main(argv=None):
    p = argparse.ArgumentParser(prog="cosim export-ssp", description="Write a config as an SSP 1.0 archive.")
    p.add_argument("config", help="the TOML config file")
    p.add_argument("out", help="the .ssp file to write")
    p.add_argument("--set", metavar="COMP.VAR=VALUE", action="append", default=[], dest="sets",
                   help="set a parameter, start value or simulation.KEY before exporting (repeatable)")
    p.add_argument("--verbose", action="store_true",
                   help="also print the notes on what libcosim (another importer of the archive) would do differently")
    args = p.parse_args(argv)
    try:
        if not args.out.lower().endswith(".ssp"):
            raise CosimError(args.out, "the output file must end in .ssp", "write e.g. system.ssp")
        cfg = load_config(args.config)
        for item in args.sets:
            target, eq, value = item.partition("=")
            if not eq:
                raise CosimError(f"--set {item}", "expected COMP.VAR=VALUE", "write e.g. --set plant.k=2.5")
            cfg.set(target.strip(), value.strip(), where=f"--set {item}")
        warnings = export_ssp(cfg, args.out)
    except CosimError as e:
        print(f"cosim: error: {e.text()}", file=sys.stderr)
        return 2
    for w in warnings:
        if not isinstance(w, LibcosimNote):
            print(f"cosim export-ssp: warning: {w}", file=sys.stderr)
        elif args.verbose:
            print(f"cosim export-ssp: libcosim note: {w}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
