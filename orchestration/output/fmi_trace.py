"""`cosim run --trace-fmi FILE`: every FMI call the master makes, one line
each, with its arguments, status and duration (the FMI call hook of
execution/fmi.py), for users debugging an FMU:

    0.001234 plant fmi2DoStep(c, 0.012, 0.012, 1) -> OK 3.1 us

The first column is the wall time since the trace was opened (s). Arrays are
shown with their values after the call (a get shows what it read)."""

import ctypes
import time

from ..execution.fmi import FmiStatus


def _shown(arg):
    if isinstance(arg, ctypes.c_void_p):
        return "c"
    if isinstance(arg, ctypes.Array):
        values = [v.decode("utf-8", "replace") if isinstance(v, bytes) else v for v in arg]
        return "[" + ", ".join(repr(v) if isinstance(v, str) else f"{v:.17g}" if isinstance(v, float)
                               else str(v) for v in values) + "]"
    if isinstance(arg, ctypes._SimpleCData):
        v = arg.value
        return f"{v:.17g}" if isinstance(v, float) else str(v)
    if type(arg).__name__ == "CArgObject":  # ctypes.byref(x): an output argument
        return "&" + _shown(arg._obj)
    return repr(arg)


class FmiTrace:
    """An FMI call hook writing the trace file; close() when done."""

    def __init__(self, path):
        self.path = path
        self.file = open(path, "w", encoding="utf-8")
        self.t0 = time.perf_counter()

    def __call__(self, instance, function, args, status, seconds):
        self.file.write(f"{time.perf_counter() - self.t0:.6f} {instance} {function}("
                        f"{', '.join(_shown(a) for a in args)}) -> {FmiStatus.label(status)} "
                        f"{seconds * 1e6:.1f} us\n")

    def close(self):
        self.file.close()
