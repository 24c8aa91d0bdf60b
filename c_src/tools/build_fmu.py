#!/usr/bin/env python3
"""Build one model folder into an FMI 2.0 and an FMI 3.0 co-simulation FMU.

    build_fmu.py MODEL_DIR --out DIR [--fmi 2 3] [--platforms host|all|NAME...]
                 [--werror] [--sanitize] [--build-dir B]

writes DIR/<Name>.fmu (FMI 2.0) and DIR/fmi3/<Name>.fmu (FMI 3.0). --platforms
says which binaries to compile (platforms.py: x86_64-linux is the host; the
others are cross-compiled, and skipped with a message naming the missing
toolchain). Every FMU carries the binaries of each platform built up to date in
the build folder, so a host-only rebuild keeps the cross binaries of an earlier
`--platforms all`. Each FMU carries its sources flat in sources/ so that
`cc -shared -fPIC -ffp-contract=off sources/*.c -o <Name>.so -lm` rebuilds it. Standard library only.
"""
import argparse
import ctypes
import os
import re
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
C_SRC = HERE.parent
sys.path.insert(0, str(HERE))
import fmugen  # noqa: E402
import platforms  # noqa: E402

GLUE = C_SRC / "glue"
GLUE_HEADERS = ["fmu_model.h", "fmu_vartable.h", "fmu_core.h", "fmu_internal.h", "fmu_me.h"]
FMI_HEADERS = {2: ["fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"],
               3: ["fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"]}
# -ffp-contract=off on every platform: GCC and clang fuse a*b+c into one rounding where
# the CPU has fmadd (aarch64), which would give other last bits than x86_64 (vsa_math.h)
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra",
          "-Wpedantic"]
# Linux shared objects: an undefined symbol (a hook the model forgot) fails the link,
# not the importer's dlopen. Not with the sanitizers, whose runtime supplies symbols at load.
NO_UNDEFINED = ["-Wl,-z,defs"]
HOOKS = ("model_reset", "model_check", "model_initialize", "model_outputs", "model_step")
INSTANTIATE = {2: "fmi2Instantiate", 3: "fmi3InstantiateCoSimulation"}
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer", "-g", "-O1"]


class BuildError(Exception):
    pass


def collect_sources(model, gen_dir, fmi):
    """(flat name -> path) of every file the FMU's sources/ folder holds."""
    files = {}

    def add(path):
        path = Path(path).resolve()
        if path.name in files and files[path.name] != path:
            raise BuildError(f"{model.folder}/model.toml: two source files are named "
                             f"{path.name} ({files[path.name]} and {path}); rename one")
        files[path.name] = path

    for name in model.glue_sources(fmi):
        add(GLUE / name)
    for name in GLUE_HEADERS:
        add(GLUE / name)
    for name in FMI_HEADERS[fmi]:
        add(C_SRC / "fmi" / f"fmi{fmi}" / name)
    add(gen_dir / "fmu_vars.h")
    add(gen_dir / "fmu_vars.c")
    dirs = {model.folder.resolve()}
    for src in model.sources:
        add(model.folder / src)
        dirs.add((model.folder / src).resolve().parent)
    for d in sorted(dirs):
        for header in sorted(d.glob("*.h")):
            add(header)
    return files


def undefined_symbols(stderr):
    """The symbols a failed link names as undefined (GNU ld and lld wording)."""
    found = re.findall(r"undefined (?:reference to|symbol:?) [`'\"]?([A-Za-z_][A-Za-z0-9_]*)", stderr)
    return list(dict.fromkeys(found))


def link_error(model, out, stderr):
    """One line for a link that failed on undefined symbols, else None."""
    missing = undefined_symbols(stderr)
    if not missing:
        return None
    hooks = [m for m in missing if m in HOOKS]
    what = (f"{model.folder}/model.toml: {out.name} does not link: undefined {', '.join(missing)}"
            + (" (every model.c defines the five hooks of c_src/glue/fmu_model.h: " + ", ".join(HOOKS) + ")"
               if hooks else " (add the source that defines it to [model] sources, e.g. \"@common/vsa_math.c\")"))
    return what


def load_once(binary, fmi):
    """Load the built host binary as an importer would (every symbol bound now)
    before it is packed, and check it exports the FMI entry point."""
    try:
        lib = ctypes.CDLL(str(binary.resolve()), mode=os.RTLD_NOW | os.RTLD_LOCAL)
    except OSError as exc:
        raise BuildError(f"{binary}: built but cannot be loaded: {exc}") from None
    if not hasattr(lib, INSTANTIATE[fmi]):
        raise BuildError(f"{binary}: built but does not export {INSTANTIATE[fmi]}")


def compile_binary(files, out, werror, sanitize, platform=None, model=None):
    platform = platform or platforms.PLATFORMS[platforms.HOST]
    cc = platform.compiler()
    if cc is None:
        raise BuildError(f"no compiler for {platform.name}: install {platform.packages}")
    flags = (CFLAGS + list(platform.flags) + (["-Werror"] if werror else [])
             + (SANITIZE if sanitize else []))
    includes = sorted({f"-I{p.parent}" for p in files.values()})
    sources = [str(p) for n, p in files.items() if n.endswith(".c")]
    if platform.ext == ".dylib":  # the library's own name, not the build path
        flags.append(f"-Wl,-install_name,@rpath/{out.name}")
    if platform.ext == ".so" and not sanitize:
        flags += NO_UNDEFINED
    cmd = [*cc, *flags, *includes, *sources, "-o", str(out), *platform.link]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0 and model is not None and link_error(model, out, result.stderr):
        raise BuildError(link_error(model, out, result.stderr))
    if result.returncode != 0 or (werror and result.stderr.strip()):
        raise BuildError(f"compiling {out.name} failed:\n{' '.join(cmd)}\n{result.stderr}")
    if result.stderr.strip():
        print(result.stderr, file=sys.stderr)


def write_zip(path, entries):
    """entries: (archive name, bytes). Fixed timestamps: the same build gives the same FMU."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=(2024, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    tmp.replace(path)


def inputs_of(model):
    """Every file an FMU is made from: a change to any of them rebuilds it."""
    files = list(model.folder.rglob("*")) + list(GLUE.glob("*")) + list(HERE.glob("*.py"))
    files += [model.folder / s for s in model.sources]
    files += list((C_SRC / "fmi").rglob("*.h")) + list((C_SRC / "common").glob("*"))
    return [f for f in files if f.is_file()]


def up_to_date(model, targets, stamp, flags):
    if not stamp.is_file() or stamp.read_text() != flags:
        return False
    if not all(t.is_file() for t in targets):
        return False
    newest = max(f.stat().st_mtime for f in inputs_of(model))
    return all(t.stat().st_mtime >= newest for t in targets)


def binary_path(build_dir, model, fmi, platform):
    return build_dir / f"fmi{fmi}" / platform.name / f"{model.name}{platform.ext}"


def platform_flags(platform, werror, sanitize):
    cc = platform.compiler() or platform.cc
    return f"werror={werror} sanitize={sanitize} cc={' '.join(cc)} flags={' '.join(platform.flags)}"


def current_binaries(model, build_dir, fmi, werror, sanitize):
    """The platforms whose binary in build_dir is built from the present inputs
    with the present flags: (platform, path). Sanitized builds are host-only."""
    newest = max(f.stat().st_mtime for f in inputs_of(model))
    found = []
    for platform in platforms.PLATFORMS.values():
        if fmi not in platform.folders or (sanitize and platform.name != platforms.HOST):
            continue
        path = binary_path(build_dir, model, fmi, platform)
        stamp = path.with_name(path.name + ".flags")
        if (path.is_file() and stamp.is_file() and path.stat().st_mtime >= newest
                and stamp.read_text() == platform_flags(platform, werror, sanitize)):
            found.append((platform, path))
    return found


def select_platforms(names, log=print):
    """The platforms to compile; cross platforms without a toolchain are
    reported and left out."""
    chosen = []
    for platform in platforms.select(names):
        if platform.compiler() is None:
            log(f"build_fmu: skipping {platform.name}: no compiler ({' '.join(platform.cc)});"
                f" install {platform.packages}")
        else:
            chosen.append(platform)
    return chosen


def build(model_dir, out_dir, versions=(2, 3), werror=False, sanitize=False, build_dir=None,
          targets_platforms=None):
    """targets_platforms: the Platforms to compile (None: the host only)."""
    model = fmugen.load_model(model_dir)
    build_dir = Path(build_dir or Path("build") / "fmu" / model.name)
    compile_for = targets_platforms or [platforms.PLATFORMS[platforms.HOST]]
    targets = [Path(out_dir) / ("" if v == 2 else "fmi3") / f"{model.name}.fmu" for v in versions]
    stamp = build_dir / "flags"
    flags = f"werror={werror} sanitize={sanitize}"
    gen_dir = build_dir / "gen"
    if fmugen.main([str(model_dir), "--out", str(gen_dir)]) != 0:
        raise BuildError(f"generating the interface of {model_dir} failed")
    jobs = []
    for fmi in versions:
        files = collect_sources(model, gen_dir, fmi)
        have = {p.name for p, _ in current_binaries(model, build_dir, fmi, werror, sanitize)}
        for platform in compile_for:
            if fmi not in platform.folders or platform.name in have:
                continue
            if sanitize and platform.name != platforms.HOST:
                continue
            binary = binary_path(build_dir, model, fmi, platform)
            binary.parent.mkdir(parents=True, exist_ok=True)
            jobs.append((fmi, files, platform, binary))

    def compile_job(job):
        fmi, files, platform, binary = job
        compile_binary(files, binary, werror, sanitize, platform, model)

    # the compilers run at once, one per core (each job writes only its own binary)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(compile_job, jobs))
    for fmi, _, platform, binary in jobs:
        if platform.name == platforms.HOST and not sanitize:
            load_once(binary, fmi)
        binary.with_name(binary.name + ".flags").write_text(platform_flags(platform, werror, sanitize))
    compiled = bool(jobs)
    packed = [b for fmi in versions for _, b in current_binaries(model, build_dir, fmi, werror, sanitize)]
    if (not compiled and up_to_date(model, targets, stamp, flags)
            and all(t.stat().st_mtime >= b.stat().st_mtime for t in targets for b in packed)):
        return []
    built = []
    for fmi in versions:
        files = collect_sources(model, gen_dir, fmi)
        entries = [("modelDescription.xml", (gen_dir / f"modelDescription{fmi}.xml").read_bytes())]
        for platform, binary in current_binaries(model, build_dir, fmi, werror, sanitize):
            entries.append((f"binaries/{platform.folders[fmi]}/{model.name}{platform.ext}",
                            binary.read_bytes()))
        entries += [(f"sources/{name}", path.read_bytes()) for name, path in sorted(files.items())]
        if fmi == 3:
            entries.append(("sources/buildDescription.xml",
                            (gen_dir / "buildDescription.xml").read_bytes()))
        for res in model.resources:
            res_path = model.folder / res
            if not res_path.is_file():
                raise BuildError(f"{model.folder}/model.toml: resource {res!r} not found")
            entries.append((f"resources/{res_path.name}", res_path.read_bytes()))
        target = Path(out_dir) / ("" if fmi == 2 else "fmi3") / f"{model.name}.fmu"
        write_zip(target, entries)
        built.append(target)
    stamp.write_text(flags)
    return built


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model_dirs", nargs="+")
    ap.add_argument("--out", required=True, help="folder for <Name>.fmu and fmi3/<Name>.fmu")
    ap.add_argument("--fmi", type=int, nargs="+", default=[2, 3], choices=[2, 3])
    ap.add_argument("--platforms", nargs="+", default=["host"],
                    help="host (default), all, or platform names: " + ", ".join(platforms.PLATFORMS))
    ap.add_argument("--werror", action="store_true", help="treat compiler warnings as errors")
    ap.add_argument("--sanitize", action="store_true", help="build with ASan + UBSan")
    ap.add_argument("--build-dir", default="build/fmu",
                    help="intermediate files go below this (default: build/fmu/<Name>/ in the current folder)")
    args = ap.parse_args(argv)
    try:
        chosen = select_platforms(args.platforms)
    except ValueError as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    try:
        for d in args.model_dirs:
            name = Path(d).resolve().name
            for target in build(d, args.out, args.fmi, args.werror, args.sanitize,
                                Path(args.build_dir) / name, chosen):
                print(f"built {target}")
    except (fmugen.DefinitionError, BuildError) as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
