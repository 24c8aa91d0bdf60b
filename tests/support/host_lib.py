"""A C file of the project built for the host as a shared library and loaded
with ctypes, with the FMUs' flags (C99, warnings as errors, -ffp-contract=off)."""
import ctypes
import shutil
import subprocess


def build_shared(source, folder, name, libs=()):
    """folder/lib<name>.so from source, loaded."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "no C compiler (cc) on PATH: install gcc"
    lib = folder / f"lib{name}.so"
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-ffp-contract=off",
           "-shared", "-fPIC", str(source), "-o", str(lib), *libs]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(cmd)}\n{result.stderr}"
    return ctypes.CDLL(str(lib))
