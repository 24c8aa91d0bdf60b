"""The Windows (x86_64) and Linux aarch64 binaries each FMU carries give the same
numbers as the x86_64 Linux one: each platform's build of a small C importer
(tests/cross/fmu_replay.c) runs that platform's binary, under Wine or qemu-user,
on the inputs the FMU saw in the paper loop and the thesis loop (recorded from
our master, in the configs' Gauss-Seidel order), and prints every output as its IEEE-754 bits."""
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support.compat.record import record
from cross import replay
from support.build_lock import build_lock
from support.fmu_harness import FMU_DIR, REPO

from orchestration.config.schema import load_config
from orchestration.run import run_config
from orchestration.system.plan import build_plan

LOOPS = {"paper": "paper_loop.toml", "thesis": "thesis_loop.toml"}
LOOP_STEPS = {"paper": 3334, "thesis": 417}  # 40.008 s and 5.004 s of 12 ms
CASES = [(loop, comp) for loop, comps in (("paper", ("signals", "pid", "plant")),
                                          ("thesis", ("plant", "controller"))) for comp in comps]
# Every FMU computes exp, expm1, sin, cos and pow with c_src/common/vsa_math.c (IEEE
# + - * / only) and is compiled with -ffp-contract=off, so every output is bit-identical
# on every platform. (With the platforms' own libm it was not: mingw-w64's sin, cos, exp
# and pow differ from glibc's by 1-3 ulp, test_libm_differs_only_in_the_last_bits.)
WINDOWS_LIBM = "mingw-w64's libm (sin, cos, exp, pow) differs from glibc's by 1-3 ulp; the FMUs do not use it"
CROSS = [("x86_64-windows", 2), ("x86_64-windows", 3), ("aarch64-linux", 3)]


def _fmu(path, fmi):
    return Path(path) if fmi == 2 else Path(path).parent / "fmi3" / Path(path).name


@pytest.fixture(scope="module")
def recorded():
    """(loop, component) -> dict(fmu, inputs, in_names, reals, enums, h)."""
    out = {}
    for loop, name in LOOPS.items():
        cfg = load_config(REPO / "orchestration" / "configs" / name)
        plan = build_plan(cfg)
        wanted = []
        for cname, comp in plan.components.items():
            wanted += [f"{cname}.{v.name}" for v in comp.info.variables.values()
                       if v.causality == "input" and v.family == "Real"]
        cfg.record.variables = wanted
        cfg.plots, cfg.metrics = [], type(cfg.metrics)()
        res = run_config(cfg, out=False)
        for cname, comp in plan.components.items():
            ins = [v for v in comp.info.variables.values() if v.causality == "input" and v.family == "Real"]
            data = np.column_stack([res[f"{cname}.{v.name}"] for v in ins]) if ins else \
                np.zeros((len(res.time), 0))
            out[(loop, cname)] = dict(
                fmu=comp.info.path, in_vrs=[v.vr for v in ins], inputs=data[:-1], h=cfg.simulation.step,
                reals=[(v.vr, val) for v, val in comp.settings if v.family == "Real"],
                enums=[(v.vr, val) for v, val in comp.settings if v.family == "Enumeration"])
            assert len(data) - 1 == LOOP_STEPS[loop]
    return out


@pytest.fixture(scope="module")
def harnesses(tmp_path_factory):
    folder = tmp_path_factory.mktemp("harness")
    built = {}
    for name, target in replay.TARGETS.items():
        if not target.missing():
            built[name] = replay.build_harness(target, folder)
    return built


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")  # no Mono/Gecko install dialogs
    yield env
    if shutil.which("wineserver"):
        subprocess.run(["wineserver", "-k"], env=env, capture_output=True)
    shutil.rmtree(prefix, ignore_errors=True)  # a prefix is about 700 MB


def _cross_fmu(fmu, fmi, platform):
    """The FMU with the platform's binary; built (make fmus-all does the same) if it lacks it."""
    path = _fmu(fmu, fmi)
    p = replay.platforms.PLATFORMS[platform]
    member = f"binaries/{p.folders[fmi]}/{path.stem}{p.ext}"
    with zipfile.ZipFile(path) as z:
        if member in z.namelist():
            return path
    with build_lock():
        r = subprocess.run([sys.executable, str(REPO / "c_src" / "tools" / "build_fmu.py"),
                            str(REPO / "c_src" / "models" / path.stem), "--out", str(FMU_DIR),
                            "--platforms", "host", platform], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
    return path


def _replay(target, harness, fmu, fmi, case, folder, env=None):
    from fmpy import read_model_description
    md = read_model_description(str(fmu))
    token = md.guid if fmi == 2 else md.instantiationToken
    outs = [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]
    unpacked = replay.unpack(fmu, folder / f"{fmu.stem}-fmi{fmi}")
    binary = replay.binary_in(unpacked, fmi, target.platform, md.coSimulation.modelIdentifier)
    assert binary is not None, f"{fmu} has no {target.platform} binary"
    script = folder / f"{fmu.stem}-fmi{fmi}-{target.platform}.txt"
    replay.write_script(script, target, fmi, token, unpacked / "resources", case["h"], case["in_vrs"], outs,
                        case["reals"], case["enums"], case["inputs"])
    return replay.run(target, harness, binary, script, env=env)


@pytest.mark.parametrize("platform,fmi", CROSS, ids=[f"{p}-fmi{v}" for p, v in CROSS])
@pytest.mark.parametrize("loop,comp", CASES, ids=[f"{l}-{c}" for l, c in CASES])
def test_cross_binary_equals_the_linux_x86_64_binary(platform, fmi, loop, comp, recorded, harnesses,
                                                     wine_env, tmp_path):
    target = replay.TARGETS[platform]
    missing = target.missing()
    if missing:
        pytest.skip(f"{', '.join(missing)} not found: install the Debian packages {target.packages}")
    case = recorded[(loop, comp)]
    fmu = _cross_fmu(case["fmu"], fmi, platform)
    host = replay.TARGETS["x86_64-linux"]
    expected = _replay(host, harnesses["x86_64-linux"], fmu, fmi, case, tmp_path)
    got = _replay(target, harnesses[platform], fmu, fmi, case, tmp_path,
                  env=wine_env if target.windows_paths else None)
    assert len(got) == len(expected) == LOOP_STEPS[loop] + 1
    differ = [(n, i) for n, (a, b) in enumerate(zip(expected, got)) for i, (x, y) in enumerate(zip(a, b))
              if x != y]
    total = sum(len(r) for r in expected)
    ref = np.array([[replay.from_hex(x) for x in row] for row in expected])
    val = np.array([[replay.from_hex(x) for x in row] for row in got])
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
    rel = float((np.abs(val - ref) / scale).max()) if ref.size else 0.0
    name = Path(fmu).stem
    what = (f"{loop} loop inputs, {LOOP_STEPS[loop]} steps: {total - len(differ)} of {total} outputs "
            "bit-identical to x86_64-linux")
    if differ:
        what += f"; the others within {rel:.1e} of each output's range"
    record(f"{platform} binary ({target.runner[0]})", name, fmi, not differ, what)
    print(f"{name} fmi{fmi} {platform}: {len(differ)} of {total} differ, max relative {rel:.3g}")
    assert not differ, (f"{len(differ)} of {total} output values differ (up to {rel:.3g} of the range); "
                        f"first at step {differ[0][0]}: {replay.from_hex(expected[differ[0][0]][differ[0][1]])!r} "
                        f"vs {replay.from_hex(got[differ[0][0]][differ[0][1]])!r}")


LIBM_COLUMNS = ("sin", "cos", "exp", "pow", "sqrt", "x*y+c")


@pytest.mark.parametrize("platform", ["x86_64-windows", "aarch64-linux"])
def test_libm_differs_only_in_the_last_bits(platform, wine_env, tmp_path):
    """Why the FMUs carry their own math (vsa_math.c): on 20,000 arguments, which of
    the platform libm's functions give other bits than glibc's."""
    target = replay.TARGETS[platform]
    missing = target.missing()
    if missing:
        pytest.skip(f"{', '.join(missing)} not found: install the Debian packages {target.packages}")
    source = Path(replay.__file__).with_name("libm_probe.c")
    rows = {}
    for t in (replay.TARGETS["x86_64-linux"], target):
        exe = tmp_path / ("probe-" + t.exe)
        flags = ["-ffp-contract=off"] if t.platform == "aarch64-linux" else []
        subprocess.run([*t.compiler, "-std=c99", "-O2", *flags, str(source), "-o", str(exe), "-lm"],
                       check=True, capture_output=True)
        r = subprocess.run([*t.runner, str(exe), "20000"], capture_output=True, text=True, check=True,
                           env=wine_env if t.windows_paths else None)
        rows[t.platform] = np.array([[int(h, 16) for h in line.split()]
                                     for line in r.stdout.replace("\r\n", "\n").splitlines()], dtype=np.uint64)
    # same sign on both: the bit patterns, as integers, differ by the number of ulps
    ulps = np.abs(rows[platform].view(np.int64) - rows["x86_64-linux"].view(np.int64))
    found = {name: (int((ulps[:, i] > 0).sum()), int(ulps[:, i].max())) for i, name in enumerate(LIBM_COLUMNS)}
    print(platform, found)
    assert found["sqrt"] == (0, 0) and found["x*y+c"] == (0, 0)  # IEEE: correctly rounded everywhere
    # measured with mingw-w64 (Debian 12): sin 1 ulp, cos 3, exp 1, pow 1 on a few dozen arguments
    assert all(worst <= 3 for _, worst in found.values()), found
    record(f"{platform} libm", "libm_probe (sin cos exp pow sqrt)", "-", True,
           "; ".join(f"{k}: {c} of 20000 differ, <= {w} ulp" for k, (c, w) in found.items()),
           WINDOWS_LIBM if platform == "x86_64-windows" else "")
    if platform == "aarch64-linux":  # the same glibc: the same bits
        assert all(count == 0 for count, _ in found.values()), found


@pytest.mark.parametrize("platform", ["x86_64-windows", "aarch64-linux"])
def test_vsa_math_gives_the_same_bits_on_every_platform(platform, wine_env, tmp_path):
    """The same probe over the FMUs' own functions (c_src/common/vsa_math.c, built
    with the FMUs' -ffp-contract=off): no value differs in any bit."""
    target = replay.TARGETS[platform]
    missing = target.missing()
    if missing:
        pytest.skip(f"{', '.join(missing)} not found: install the Debian packages {target.packages}")
    source = Path(replay.__file__).with_name("libm_probe.c")
    common = REPO / "c_src" / "common"
    outputs = {}
    for t in (replay.TARGETS["x86_64-linux"], target):
        exe = tmp_path / ("vsa-probe-" + t.exe)
        subprocess.run([*t.compiler, "-std=c99", "-O2", "-ffp-contract=off", "-DPROBE_VSA_MATH", f"-I{common}",
                        str(source), str(common / "vsa_math.c"), "-o", str(exe), "-lm"], check=True,
                       capture_output=True)
        r = subprocess.run([*t.runner, str(exe), "20000"], capture_output=True, text=True, check=True,
                           env=wine_env if t.windows_paths else None)
        outputs[t.platform] = r.stdout.replace("\r\n", "\n").splitlines()
    host, got = outputs["x86_64-linux"], outputs[platform]
    assert len(host) == len(got) == 20000
    differ = [i for i, (a, b) in enumerate(zip(host, got)) if a != b]
    record(f"{platform} vsa_math", "vsa_math_probe (sin cos exp pow)", "-", not differ,
           f"{20000 - len(differ)} of 20000 rows bit-identical to x86_64-linux")
    assert not differ, f"{len(differ)} of 20000 rows differ, first: {host[differ[0]]} vs {got[differ[0]]}"


DARWIN = [("x86_64-darwin", 2), ("x86_64-darwin", 3), ("aarch64-darwin", 3)]
LINKER_SYMBOLS = {"___dso_handle", "__mh_dylib_header"}  # put into every dylib by the linker


@pytest.mark.parametrize("platform,fmi", DARWIN, ids=[f"{p}-fmi{v}" for p, v in DARWIN])
@pytest.mark.parametrize("model", ["AVSAPlant", "AdaptiveController", "FlexibleJoint", "PIDScheduler", "Signals"])
def test_macos_binaries_are_well_formed(platform, fmi, model, tmp_path):
    """Built with zig (PyPI ziglang), not run here (no macOS): each dylib is a Mach-O
    library for its CPU that exports the FMI functions only and links libSystem only."""
    p = replay.platforms.PLATFORMS[platform]
    if p.compiler() is None:
        pytest.skip("zig not found: pip install ziglang (requirements.txt)")
    if not shutil.which("llvm-nm") or not shutil.which("llvm-objdump"):
        pytest.skip("llvm-nm / llvm-objdump not found: install the Debian package llvm")
    fmu = _cross_fmu(FMU_DIR / f"{model}.fmu", fmi, platform)
    member = f"binaries/{p.folders[fmi]}/{model}.dylib"
    lib = tmp_path / f"{model}.dylib"
    with zipfile.ZipFile(fmu) as z:
        lib.write_bytes(z.read(member))
    header = subprocess.run(["llvm-objdump", "--macho", "--private-header", str(lib)], capture_output=True,
                            text=True, check=True).stdout
    assert "DYLIB" in header and ("ARM64" if platform.startswith("aarch64") else "X86_64") in header, header
    nm = subprocess.run(["llvm-nm", "-g", "--defined-only", str(lib)], capture_output=True, text=True, check=True)
    symbols = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()} - LINKER_SYMBOLS
    assert symbols and all(s.startswith(f"_fmi{fmi}") for s in symbols), sorted(symbols)
    used = subprocess.run(["llvm-objdump", "--macho", "--dylibs-used", str(lib)], capture_output=True, text=True,
                          check=True).stdout.splitlines()[1:]
    assert [u.split()[0] for u in used] == [f"@rpath/{model}.dylib", "/usr/lib/libSystem.B.dylib"], used
    record(f"{platform} binary (zig cc)", model, fmi, True,
           f"Mach-O dylib, exports {len(symbols)} fmi{fmi} functions only, links libSystem only",
           "built and checked, not run here (no macOS machine)")
