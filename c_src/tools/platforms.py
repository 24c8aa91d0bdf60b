"""The platforms an FMU carries binaries for, and the toolchain that builds each.

A platform is one (OS, CPU) pair. Its binary goes to binaries/<folder>/ with the
folder names of the FMI standard: FMI 2 knows win64, linux64 and darwin64 only
(so no FMI 2 folder for aarch64), FMI 3 uses <arch>-<os>. The host platform is
built by `make fmus`; the others by `make fmus-all` when their toolchain is on
PATH. Standard library only.
"""
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Platform:
    name: str
    folders: dict  # FMI version -> binaries/ folder name
    ext: str  # shared library suffix
    cc: tuple  # compiler command
    flags: tuple = ()  # extra compiler flags
    link: tuple = ("-lm",)
    packages: str = ""  # where the toolchain comes from, for the message when it is missing

    def compiler(self):
        """The compiler command as a list, or None when it is not installed."""
        if self.name == HOST:
            return [os.environ.get("CC", "cc")]
        first = self.cc[0]
        if first == "zig":
            found = zig_command()
            return None if found is None else found + list(self.cc[1:])
        return list(self.cc) if shutil.which(first) else None


HOST = "x86_64-linux"
# clang (in zig) warns about the "()" prototypes of the standard FMI 3 headers
DARWIN_FLAGS = ("-fPIC", "-Wno-strict-prototypes")

# -ffp-contract=off (no fused multiply-add) is in build_fmu.CFLAGS for every platform.
PLATFORMS = {
    "x86_64-linux": Platform("x86_64-linux", {2: "linux64", 3: "x86_64-linux"}, ".so", ("cc",),
                             ("-fPIC",)),
    "x86_64-windows": Platform(
        "x86_64-windows", {2: "win64", 3: "x86_64-windows"}, ".dll", ("x86_64-w64-mingw32-gcc",),
        ("-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1"), packages="gcc-mingw-w64-x86-64 (Debian)"),
    "aarch64-linux": Platform(
        "aarch64-linux", {3: "aarch64-linux"}, ".so", ("aarch64-linux-gnu-gcc",),
        ("-fPIC",), packages="gcc-aarch64-linux-gnu libc6-dev-arm64-cross (Debian)"),
    "x86_64-darwin": Platform(
        "x86_64-darwin", {2: "darwin64", 3: "x86_64-darwin"}, ".dylib",
        ("zig", "cc", "-target", "x86_64-macos"), DARWIN_FLAGS, packages="ziglang (PyPI)"),
    "aarch64-darwin": Platform(
        "aarch64-darwin", {3: "aarch64-darwin"}, ".dylib", ("zig", "cc", "-target", "aarch64-macos"),
        DARWIN_FLAGS, packages="ziglang (PyPI)"),
}


def zig_command():
    """zig from PATH, or the one the ziglang wheel installs (`python -m ziglang`)."""
    if shutil.which("zig"):
        return ["zig"]
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return None
    exe = Path(ziglang.__file__).parent / "zig"
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "ziglang"]


def select(names):
    """names: 'host', 'all' or platform names -> [Platform]."""
    out = []
    for n in names:
        if n == "host":
            out.append(PLATFORMS[HOST])
        elif n == "all":
            out += PLATFORMS.values()
        elif n in PLATFORMS:
            out.append(PLATFORMS[n])
        else:
            raise ValueError(f"unknown platform {n!r}; known: host, all, {', '.join(PLATFORMS)}")
    seen = {}
    for p in out:
        seen.setdefault(p.name, p)
    return list(seen.values())
