"""Replaying an FMU's recorded inputs through tests/platform/fmu_replay.c, built and
run for one platform: the Windows build under Wine, the aarch64 build under
qemu-user, the host build natively."""
import os
import shutil
import struct
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "c_src" / "tools"))
import platforms  # noqa: E402

SOURCE = Path(__file__).with_name("fmu_replay.c")
INCLUDES = [f"-I{ROOT / 'c_src' / 'fmi' / 'fmi2'}", f"-I{ROOT / 'c_src' / 'fmi' / 'fmi3'}"]
AARCH64_SYSROOT = "/usr/aarch64-linux-gnu"


@dataclass
class Target:
    platform: str
    compiler: list
    exe: str  # file name of the harness
    runner: list  # command prefix that runs it
    packages: str  # Debian packages for the compiler and the runner
    windows_paths: bool = False

    def missing(self):
        tools = [self.compiler[0]] + self.runner[:1]
        return [t for t in tools if shutil.which(t) is None]


TARGETS = {
    "x86_64-linux": Target("x86_64-linux", [os.environ.get("CC", "cc")], "fmu_replay", [], ""),
    "x86_64-windows": Target("x86_64-windows", ["x86_64-w64-mingw32-gcc", "-D__USE_MINGW_ANSI_STDIO=1"],
                             "fmu_replay.exe", ["wine"], "gcc-mingw-w64-x86-64 wine wine64",
                             windows_paths=True),
    "aarch64-linux": Target("aarch64-linux", ["aarch64-linux-gnu-gcc"], "fmu_replay-aarch64",
                            ["qemu-aarch64", "-L", AARCH64_SYSROOT],
                            "gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"),
}


def build_harness(target, out_dir):
    out = Path(out_dir) / target.exe
    libs = [] if target.windows_paths else ["-ldl"]
    cmd = [*target.compiler, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", *INCLUDES, str(SOURCE),
           "-o", str(out), *libs]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"building the {target.platform} harness failed:\n{' '.join(cmd)}\n{r.stderr}")
    return out


def hexbits(x):
    return struct.pack(">d", float(x)).hex()


def from_hex(h):
    return struct.unpack(">d", bytes.fromhex(h))[0]


def native_path(target, path):
    """A Linux path as the harness's process sees it (Wine maps / to Z:)."""
    path = str(Path(path).resolve())
    return "Z:" + path if target.windows_paths else path


def write_script(path, target, fmi, token, resources, h, in_vrs, out_vrs, reals, enums, inputs):
    res = native_path(target, resources)
    res = ("file://" + ("/" if target.windows_paths else "") + res) if fmi == 2 else res + "/"
    lines = [f"fmi {fmi}", f"token {token}", f"resources {res}", f"step {hexbits(h)}",
             f"steps {len(inputs)}", f"inputs {len(in_vrs)} " + " ".join(map(str, in_vrs)),
             f"outputs {len(out_vrs)} " + " ".join(map(str, out_vrs)),
             f"reals {len(reals)} " + " ".join(str(vr) for vr, _ in reals) + " "
             + " ".join(hexbits(v) for _, v in reals),
             f"enums {len(enums)} " + " ".join(str(vr) for vr, _ in enums) + " "
             + " ".join(str(int(v)) for _, v in enums)]
    lines += [" ".join(hexbits(x) for x in row) for row in inputs]
    Path(path).write_text("\n".join(lines) + "\n")


def unpack(fmu, folder):
    folder = Path(folder)
    if not folder.is_dir():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
    return folder


def binary_in(folder, fmi, platform_name, ident):
    p = platforms.PLATFORMS[platform_name]
    path = Path(folder) / "binaries" / p.folders[fmi] / f"{ident}{p.ext}"
    return path if path.is_file() else None


def run(target, harness, binary, script, env=None):
    """-> list of output rows (lists of hex strings); raises with the harness's output."""
    cmd = [*target.runner, native_path(target, harness) if target.windows_paths else str(harness),
           native_path(target, binary), native_path(target, script)]
    if target.windows_paths:
        cmd[1] = str(harness)  # wine takes the Linux path of the program itself
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    return [line.split() for line in r.stdout.replace("\r\n", "\n").splitlines() if line.strip()]
