"""c_src/common/vsa_math.c built for the host as a shared library, its functions
callable through ctypes (the same flags as the FMUs: -ffp-contract=off)."""
import ctypes

from support.fmu_harness import REPO
from support.host_lib import build_shared

SOURCE = REPO / "c_src" / "common" / "vsa_math.c"
FUNCTIONS = {"exp": 1, "expm1": 1, "sin": 1, "cos": 1, "pow": 2}  # name -> number of arguments


def build(folder):
    """The library in folder, loaded; its vsa_<name> functions typed."""
    so = build_shared(SOURCE, folder, "vsa_math")
    for name, n in FUNCTIONS.items():
        f = getattr(so, f"vsa_{name}")
        f.argtypes, f.restype = [ctypes.c_double] * n, ctypes.c_double
    return so
