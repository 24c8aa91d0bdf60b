"""The FMI calls of the hot path (get, set, doStep), prepared once per FMU
instance with all their arguments, for the shared library fmpy loaded.

ctypes function objects of our own, without argument types, so no argument
conversion per call (fmpy's objects convert every argument, which costs more
than the call itself): every argument is a ctypes object made once, and the
buffers are the ctypes arrays of orchestration.execution.slave.Channel, so values land
in the master's numpy pools. (cffi was measured too: about 5 % faster on the
paper loop, not worth a second way of calling.)"""

import ctypes
import functools


class FmiCalls:
    """The prepared hot-path calls of one instance."""

    def __init__(self, fmu, fmi):
        self.dll = fmu.dll
        self.fmi = fmi
        self.c = ctypes.c_void_p(fmu.component)
        self.last_status = 0

    def _function(self, name):
        fn = self.dll[name]  # a new function object: fmpy's own keeps its argtypes
        fn.restype = ctypes.c_int
        return fn

    def io(self, name, vrs, n, buffer):
        """A no-argument callable doing fmiXGet/Set<T>(c, vrs, n, buffer) -> status."""
        size = ctypes.c_size_t(n)
        extra = (size,) if self.fmi == 3 else ()
        return functools.partial(self._function(name), self.c, vrs, size, buffer, *extra)

    def step(self, h):
        """A callable step(t) doing doStep(c, t, h, ...) -> status."""
        t_c, h_c = ctypes.c_double(), ctypes.c_double(h)
        if self.fmi == 2:
            call = functools.partial(self._function("fmi2DoStep"), self.c, t_c, h_c, ctypes.c_int(1))
        else:
            self.flags = (ctypes.c_bool * 3)()
            self._last = ctypes.c_double()
            refs = [ctypes.byref(self.flags, i) for i in range(3)] + [ctypes.byref(self._last)]
            call = functools.partial(self._function("fmi3DoStep"), self.c, t_c, h_c, ctypes.c_bool(True), *refs)

        def step(t):
            t_c.value = t
            self.last_status = status = call()
            return status

        return step

    def terminate_requested(self):
        """FMI 3: the FMU set terminateSimulation in the last doStep."""
        return bool(self.flags[1])
