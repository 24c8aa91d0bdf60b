#!/usr/bin/env python3
"""Build the HIL parts of one or more controllers.

    build_hil.py CONTROLLER_DIR... --out DIR --target-dir DIR [--werror] [--sanitize]
                 [--build-dir B]

For each controller folder (e.g. c_src/models/PIDScheduler):
  1. writes the proxy model folder B/<Name>Proxy/model.toml, generated from the
     controller's model.toml: its parameters, inputs, outputs and constants with the
     same names, types, units and value references, plus the link parameters, the
     safe output values and the diagnostics (README.md lists them);
  2. builds it with c_src/tools/build_fmu.py into DIR/<Name>Proxy.fmu and
     DIR/fmi3/<Name>Proxy.fmu (sources: c_src/hil/proxy/ and the protocol);
  3. compiles TARGET_DIR/hil-target-<Name>: the controller's model.c and core sources
     and its generated fmu_vars.c (the files its FMU is built from) with the target
     glue of c_src/hil/target/.
Standard library only, like build_fmu.py.
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

HIL = Path(__file__).resolve().parent
C_SRC = HIL.parent
sys.path.insert(0, str(C_SRC / "tools"))
import build_fmu  # noqa: E402
import fmugen  # noqa: E402

VR_BASE, VR_SAFE = 100000, 200000  # as in iface.h
PROXY_SOURCES = ["proxy/model.c", "proxy/session.c", "proxy/exchange.c", "proxy/requests.c",
                 "proxy/probe.c"]
PROTOCOL_SOURCES = ["protocol.c", "compact.c", "link.c", "iface.c", "mac.c", "keyfile.c", "blake2/blake2s-ref.c"]
TARGET_SOURCES = ["target/hil_target.c", "target/target_glue.c"]
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic"]  # as build_fmu.py

# The proxy's own variables: (name, vr, TOML fields). Public, like the controller's.
LINK_PARAMETERS = [
    ("transport", 100001, dict(type="Enumeration", enum="HilTransport", start="udp",
                               description="Link to the target: udp or serial")),
    ("host", 100002, dict(type="String", start="127.0.0.1",
                          description="UDP: the target's address")),
    ("port", 100003, dict(type="Integer", start=47012, min=1, max=65535,
                          description="UDP: the target's port")),
    ("device", 100004, dict(type="String", start="/dev/ttyACM0",
                            description="Serial: the port the target is on")),
    ("baud", 100005, dict(type="Integer", start=115200, min=1,
                          description="Serial: speed, 9600 .. 921600")),
    ("deadline", 100006, dict(type="Real", unit="s", display_unit="ms", start=0.005,
                              description="Longest wait for the reply of a step; never exceeded")),
    ("setup_timeout", 100007, dict(type="Real", unit="s", start=1.0,
                                   description="Longest wait for the handshake, parameters and "
                                               "initialization")),
    ("on_miss", 100008, dict(type="Enumeration", enum="HilPolicy", start="hold",
                             description="When a reply misses its deadline: hold the last "
                                         "outputs, give the safe values, or error")),
    ("max_missed", 100009, dict(type="Integer", start=3, min=1,
                                description="on_miss = error: the step returns Error at this "
                                            "many consecutive misses")),
    ("pipelined", 100010, dict(type="Boolean", start=False,
                               description="Pipelined exchange: the outputs over step k are the "
                                           "target's answer to the inputs of step k-1 (a whole "
                                           "sample to compute, one sample of latency)")),
    ("key_file", 100011, dict(type="String", start="",
                              description="File with the link's pre-shared key (32 to 64 hex "
                                          "digits, mode 600); empty: no key. A target listening "
                                          "beyond loopback requires one")),
    ("protocol", 100012, dict(type="Integer", start=4, min=1, max=4,
                              description="Highest wire protocol version offered at the "
                                          "handshake: 4 compact frames with each value's best "
                                          "prediction, 3 compact frames with predicted values, 2 "
                                          "compact frames, 1 the original ones (a target gets "
                                          "the highest version both ends speak)")),
    ("read_outputs", 100013, dict(type="String", start="",
                                  description="The outputs the importer reads, comma-separated; "
                                              "empty: all. Only these cross the link (shorter "
                                              "replies); the others keep their safe_* values. "
                                              "The project's master sets it to what a run reads")),
]
DIAGNOSTICS = [
    ("link_ok", 100101, dict(type="Boolean", description="The last exchange got a valid reply")),
    ("rtt", 100102, dict(type="Real", unit="s", display_unit="ms",
                         description="Round trip of the last valid exchange")),
    ("missed_total", 100103, dict(type="Integer", description="Exchanges without a valid reply "
                                                              "before the deadline")),
    ("missed_consecutive", 100104, dict(type="Integer", description="Current run of misses")),
    ("corrupt_total", 100105, dict(type="Integer", description="Frames dropped: bad CRC, "
                                                               "framing, length or values")),
    ("stale_total", 100106, dict(type="Integer", description="Valid frames dropped: late, "
                                                             "repeated, reordered, other session")),
    ("resync_total", 100107, dict(type="Integer", description="Handshakes again after the "
                                                              "target restarted or the link "
                                                              "came back")),
    ("auth_failed_total", 100108, dict(type="Integer", description="Frames dropped for a "
                                                                   "missing or wrong MAC")),
    ("wire_bytes_total", 100109, dict(type="Real", description="Bytes of all exchanges on the "
                                                               "wire, both directions (serial: "
                                                               "with COBS and delimiters)")),
    ("protocol_version", 100110, dict(type="Integer", description="Wire protocol version of "
                                                                  "the session (0: none yet)")),
]
ENUMS = {
    "HilTransport": {"items": ["udp", "serial"],
                     "descriptions": ["UDP datagrams, one frame each",
                                      "serial port, raw 8N1, COBS frames"]},
    "HilPolicy": {"items": ["hold", "safe", "error"],
                  "descriptions": ["keep the outputs of the last valid reply",
                                   "outputs take their safe_* values",
                                   "hold, and return Error at max_missed consecutive misses"]},
}


class HilError(Exception):
    pass


def toml_value(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, (int, float)):
        return repr(x)
    if isinstance(x, str):
        return json.dumps(x)  # a TOML basic string with JSON escapes
    return "[" + ", ".join(toml_value(v) for v in x) + "]"


def var_fields(model, v):
    """The TOML fields of a controller variable, as its model.toml gives them."""
    f = dict(type=v.type, causality=v.causality, variability=v.variability)
    if v.unit:
        f["unit"] = v.unit
    if v.display_unit:
        f["display_unit"] = v.display_unit
    if v.enum:
        f["enum"] = v.enum
    if v.start is not None:
        f["start"] = model.enums[v.enum]["items"][v.start - 1] if v.type == "Enumeration" else v.start
    for key in ("min", "max"):
        value = getattr(v, key)
        if value is not None:
            f[key] = int(value) if v.type == "Integer" else value
    if v.depends:
        f["depends"] = list(v.depends)
    if v.quantum is not None:
        f["quantum"] = v.quantum
    if v.wire_relation is not None:
        f["wire_relation"] = v.wire_relation
    if v.description:
        f["description"] = v.description
    return f


def safe_fields(model, out):
    f = dict(type=out.type, causality="parameter", variability="tunable")
    if out.type == "Enumeration":
        f["enum"], f["start"] = out.enum, model.enums[out.enum]["items"][0]
    elif out.type == "Boolean":
        f["start"] = False
    else:
        lo = out.min if out.min is not None else None
        hi = out.max if out.max is not None else None
        zero = 0 if out.type == "Integer" else 0.0
        start = max(zero, lo) if lo is not None else zero
        start = min(start, hi) if hi is not None else start
        f["start"] = int(start) if out.type == "Integer" else float(start)
        for key, value in (("min", lo), ("max", hi)):
            if value is not None:
                f[key] = int(value) if out.type == "Integer" else value
    for key in ("unit", "display_unit"):
        if getattr(out, key):
            f[key] = getattr(out, key)
    f["description"] = f"Value of '{out.name}' while replies are missing and on_miss = safe"
    return f


def proxy_definition(model):
    """(name, vr, fields) of every proxy variable, and the enums it uses."""
    where = f"{model.folder}/model.toml"
    kept = [v for v in model.vars if v.causality in ("parameter", "input", "output")
            or v.variability == "constant"]
    for v in kept:
        if v.vr >= VR_BASE:
            raise HilError(f"{where}: variable '{v.name}' has vr {v.vr}; a HIL proxy keeps "
                           f"{VR_BASE} and above for its own variables")
        if v.type == "String" and v.causality in ("input", "output"):
            raise HilError(f"{where}: String {v.causality} '{v.name}' cannot cross the HIL link")
    variables = [(v.name, v.vr, var_fields(model, v)) for v in kept]
    for name, vr, f in LINK_PARAMETERS:
        variables.append((name, vr, dict(f, causality="parameter")))
    outputs = [v for v in kept if v.causality == "output"]
    for out in outputs:
        variables.append((f"safe_{out.name}", VR_SAFE + out.vr, safe_fields(model, out)))
    for name, vr, f in DIAGNOSTICS:  # the proxy's own: reading one never makes an exchange
        variables.append((name, vr, dict(f, causality="output", variability="discrete", held=True)
                          if f["type"] != "Real" else dict(f, causality="output", held=True)))
    feedthrough = any(v.depends for v in outputs)
    variables.append(("hil_controller", 100201, dict(
        type="String", causality="local", variability="constant", start=model.name,
        description="The controller this proxy forwards to (hil-target-<name>)")))
    variables.append(("hil_feedthrough", 100202, dict(
        type="Boolean", causality="local", variability="constant", start=feedthrough,
        description="An output depends directly on an input: new inputs need a new OUTPUTS "
                    "exchange")))
    inputs = [v.name for v in kept if v.causality == "input"]
    through = [n for n in inputs if any(n in out.depends for out in outputs)]
    variables.append(("hil_feedthrough_inputs", 100203, dict(
        type="String", causality="local", variability="constant", start=",".join(through),
        description="The inputs some output depends on directly: only a change of these needs "
                    "a new OUTPUTS exchange before the next step")))
    seen = {}
    for name, _, _ in variables:
        if name in seen:
            raise HilError(f"{where}: variable '{name}' clashes with a variable of the HIL proxy; "
                           "rename it in the controller")
        seen[name] = True
    enums = {n: e for n, e in model.enums.items() if any(f.get("enum") == n for _, _, f in variables)}
    for n, e in ENUMS.items():
        if n in enums:
            raise HilError(f"{where}: [enum.{n}] clashes with an enumeration of the HIL proxy")
        enums[n] = e
    return variables, enums


def write_proxy_folder(model, folder):
    variables, enums = proxy_definition(model)
    rel = lambda p: os.path.relpath(p, folder)  # noqa: E731
    sources = [rel(HIL / s) for s in PROXY_SOURCES + PROTOCOL_SOURCES]
    lines = [f"# generated by c_src/hil/build_hil.py from {model.folder}/model.toml: do not edit",
             "[model]", f"name = {toml_value(model.name + 'Proxy')}",
             f"description = {toml_value(f'HIL proxy of {model.name}: each step goes to hil-target-{model.name} over UDP or serial')}",
             f"sources = {toml_value(sources)}", f"version = {toml_value(model.version)}",
             f"default_step = {model.default_step!r}"]
    if model.default_stop is not None:
        lines.append(f"default_stop = {toml_value(model.default_stop)}")
    lines.append(f"variable_step = {toml_value(model.variable_step)}")  # the target steps as the model
    if model.fixed_internal_step is not None:
        lines.append(f"fixed_internal_step = {model.fixed_internal_step!r}")
    for name, e in enums.items():
        lines += ["", f"[enum.{name}]", f"items = {toml_value(e['items'])}"]
        if any(e.get("descriptions", [])):
            lines.append(f"descriptions = {toml_value(e['descriptions'])}")
    for name, (base, display) in model.units.items():  # units the controller declares itself
        if fmugen.UNITS.get(name) != (base, display):
            lines += ["", f"[unit.{toml_value(name)}]", "base = { " + ", ".join(
                f"{k} = {e}" for k, e in base.items()) + " }"]
            if display:
                lines.append("display = { " + ", ".join(f"{toml_value(k)} = {f!r}" for k, f in display.items()) + " }")
    for name, vr, f in variables:
        lines += ["", "[[var]]", f"name = {toml_value(name)}", f"vr = {vr}"]
        lines += [f"{k} = {toml_value(v)}" for k, v in f.items()]
    text = "\n".join(lines) + "\n"
    folder.mkdir(parents=True, exist_ok=True)
    write_if_changed(folder / "model.toml", text)
    # build_fmu.py rebuilds when a file of the model folder changes: this one
    # changes whenever a source or header of c_src/hil does.
    write_if_changed(folder / "hil_sources.sha256", sources_digest() + "\n")


def write_if_changed(path, text):
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def hil_files():
    return sorted(p for p in HIL.rglob("*") if p.is_file() and p.suffix in (".c", ".h"))


def sources_digest():
    h = hashlib.sha256()
    for p in hil_files():
        h.update(str(p.relative_to(HIL)).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def target_inputs(model, gen_dir):
    files = [p for p in model.folder.rglob("*") if p.is_file()] + hil_files()
    files += [model.folder / s for s in model.sources] + list((C_SRC / "glue").glob("*.[ch]"))
    files += list((C_SRC / "common").glob("*")) + [gen_dir / "fmu_vars.h", gen_dir / "fmu_vars.c"]
    return [f for f in files if f.is_file()]


def build_target(model, target_dir, build_dir, werror, sanitize):
    gen_dir = build_dir / model.name / "gen"
    if fmugen.main([str(model.folder), "--out", str(gen_dir)]) != 0:
        raise HilError(f"generating the interface of {model.folder} failed")
    binary = Path(target_dir) / f"hil-target-{model.name}"
    resources = Path(target_dir) / f"hil-target-{model.name}.resources"
    flags = CFLAGS + (["-Werror"] if werror else []) + (build_fmu.SANITIZE if sanitize else [])
    flags.append(f'-DHIL_DEFAULT_RESOURCES="{resources.resolve()}"')
    dirs = {model.folder.resolve()} | {(model.folder / s).resolve().parent for s in model.sources}
    includes = [f"-I{d}" for d in [gen_dir, C_SRC / "glue", HIL, HIL / "target", *sorted(dirs)]]
    sources = [str(HIL / s) for s in TARGET_SOURCES + PROTOCOL_SOURCES]
    sources.append(str(C_SRC / "glue" / "fmu_vartable.c"))  # the table lookups the FMUs use
    sources += [str(model.folder / s) for s in model.sources] + [str(gen_dir / "fmu_vars.c")]
    cc = os.environ.get("CC", "cc")
    cmd = [cc, *flags, *includes, *sources, "-o", str(binary), "-lm"]
    stamp = build_dir / model.name / "target.cmd"
    newest = max(f.stat().st_mtime for f in target_inputs(model, gen_dir))
    if (binary.is_file() and stamp.is_file() and stamp.read_text() == " ".join(cmd)
            and binary.stat().st_mtime >= newest):
        return None
    binary.parent.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(resources, ignore_errors=True)
    resources.mkdir(parents=True)
    for res in model.resources:  # flat, as in the FMU's resources/ folder
        shutil.copy2(model.folder / res, resources / Path(res).name)
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0 or (werror and result.stderr.strip()):
        raise HilError(f"compiling {binary.name} failed:\n{' '.join(cmd)}\n{result.stderr}")
    stamp.write_text(" ".join(cmd))
    return binary


def build(controller_dir, out_dir, target_dir, build_dir, werror=False, sanitize=False):
    model = fmugen.load_model(controller_dir)
    build_dir = Path(build_dir)
    proxy_dir = build_dir / f"{model.name}Proxy"
    write_proxy_folder(model, proxy_dir)
    built = build_fmu.build(proxy_dir, out_dir, werror=werror, sanitize=sanitize,
                            build_dir=build_dir / "fmu" / f"{model.name}Proxy")
    binary = build_target(model, Path(target_dir), build_dir, werror, sanitize)
    return built + ([binary] if binary else [])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("controller_dirs", nargs="+")
    ap.add_argument("--out", required=True, help="folder for <Name>Proxy.fmu and fmi3/<Name>Proxy.fmu")
    ap.add_argument("--target-dir", required=True, help="folder for hil-target-<Name>")
    ap.add_argument("--build-dir", default="build/hil/gen", help="generated and intermediate files")
    ap.add_argument("--werror", action="store_true")
    ap.add_argument("--sanitize", action="store_true", help="ASan + UBSan")
    args = ap.parse_args(argv)
    try:
        for d in args.controller_dirs:
            for path in build(d, args.out, args.target_dir, args.build_dir, args.werror, args.sanitize):
                print(f"built {path}")
    except (fmugen.DefinitionError, build_fmu.BuildError, HilError) as exc:
        print(f"build_hil: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
