"""c_src/common/vsa_math.c built for the host as a shared library, its functions
callable through ctypes (the same flags as the FMUs: -ffp-contract=off)."""
import ctypes
import shutil
import subprocess

from support.fmu_harness import REPO

SOURCE = REPO / "c_src" / "common" / "vsa_math.c"
FUNCTIONS = {"exp": 1, "expm1": 1, "sin": 1, "cos": 1, "pow": 2}  # name -> number of arguments


def build(folder):
    """The library in folder, loaded; its vsa_<name> functions typed."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "no C compiler (cc) on PATH: install gcc"
    lib = folder / "libvsa_math.so"
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-ffp-contract=off",
           "-shared", "-fPIC", str(SOURCE), "-o", str(lib)]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(cmd)}\n{result.stderr}"
    so = ctypes.CDLL(str(lib))
    for name, n in FUNCTIONS.items():
        f = getattr(so, f"vsa_{name}")
        f.argtypes, f.restype = [ctypes.c_double] * n, ctypes.c_double
    return so
