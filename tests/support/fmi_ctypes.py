"""Raw FMI 2 / FMI 3 calls through ctypes, for the conformance tests: every
argument as the standard defines it (eventModeUsed, stepFinished, the status
queries), and every log message exactly as the FMU passed it (no printf
formatting, no '%%' undone)."""
import ctypes
import platform
from pathlib import Path

from fmpy import read_model_description

from support.fmu_harness import extract

c_void, c_int, c_double, c_char_p, c_size_t = (ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                               ctypes.c_char_p, ctypes.c_size_t)
c_bool = ctypes.c_bool
UINT = ctypes.c_uint32

# FMI 2 callbacks (the logger is variadic; our FMUs pass no arguments)
Logger2 = ctypes.CFUNCTYPE(None, c_void, c_char_p, c_int, c_char_p, c_char_p)
Alloc2 = ctypes.CFUNCTYPE(c_void, c_size_t, c_size_t)
Free2 = ctypes.CFUNCTYPE(None, c_void)
StepFinished2 = ctypes.CFUNCTYPE(None, c_void, c_int)


class Callbacks2(ctypes.Structure):
    _fields_ = [("logger", Logger2), ("allocateMemory", Alloc2), ("freeMemory", Free2),
                ("stepFinished", StepFinished2), ("componentEnvironment", c_void)]


Log3 = ctypes.CFUNCTYPE(None, c_void, c_int, c_char_p, c_char_p)

_libc = ctypes.CDLL(None)
_libc.calloc.restype = c_void
_libc.calloc.argtypes = [c_size_t, c_size_t]
_libc.free.argtypes = [c_void]

FMI2_DO_STEP_STATUS, FMI2_PENDING_STATUS, FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = range(4)


def _library(unzip_dir, version, identifier):
    folder = {2: "linux64", 3: "x86_64-linux"}[version]
    assert platform.system() == "Linux", "the conformance tests load the Linux binaries"
    return ctypes.CDLL(str(Path(unzip_dir) / "binaries" / folder / f"{identifier}.so"))


class RawFmu:
    """One instance of one FMU; each call returns the FMI status as an int.
    log holds (status, category, message) with the message bytes as passed."""

    def __init__(self, path, resources=None, logging_on=False, event_mode_used=False,
                 step_finished=False, model_exchange=False):
        self.dir = extract(path)
        self.md = read_model_description(str(Path(self.dir) / "modelDescription.xml"))
        self.version = int(self.md.fmiVersion[0])
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.step = float(self.md.defaultExperiment.stepSize)
        ident = (self.md.modelExchange if model_exchange and self.md.modelExchange
                 else self.md.coSimulation).modelIdentifier
        self.dll = _library(self.dir, self.version, ident)
        self.log = []
        self.steps_finished = []
        self.p = f"fmi{self.version}"
        res = resources if resources is not None else self.default_resources()
        if self.version == 2:
            self._logger = Logger2(lambda env, name, status, cat, msg:
                                   self.log.append((status, cat.decode(), msg.decode())))
            self._alloc, self._free = Alloc2(_libc.calloc), Free2(_libc.free)
            self._finished = StepFinished2(lambda env, status: self.steps_finished.append(status))
            self.cb = Callbacks2(self._logger, self._alloc, self._free,
                                 self._finished if step_finished else StepFinished2(), None)
            f = self.dll.fmi2Instantiate
            f.restype = c_void
            f.argtypes = [c_char_p, c_int, c_char_p, c_char_p, ctypes.POINTER(Callbacks2), c_int,
                          c_int]
            self.c = f(b"inst", 0 if model_exchange else 1, self.md.guid.encode(), res.encode(),
                       ctypes.byref(self.cb), 0, int(logging_on))
        elif model_exchange:
            self._logger = Log3(lambda env, status, cat, msg:
                                self.log.append((status, cat.decode(), msg.decode())))
            f = self.dll.fmi3InstantiateModelExchange
            f.restype = c_void
            f.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_void, Log3]
            self.c = f(b"inst", self.md.guid.encode(), res.encode(), False, logging_on, None,
                       self._logger)
        else:
            self._logger = Log3(lambda env, status, cat, msg:
                                self.log.append((status, cat.decode(), msg.decode())))
            f = self.dll.fmi3InstantiateCoSimulation
            f.restype = c_void
            f.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, c_void,
                          c_size_t, c_void, Log3, c_void]
            self.c = f(b"inst", self.md.guid.encode(), res.encode(), False, logging_on,
                       event_mode_used, False, None, 0, None, self._logger, None)

    def default_resources(self):
        folder = Path(self.dir) / "resources"
        return folder.as_uri() + "/" if self.version == 2 else str(folder) + "/"

    def fn(self, name, *argtypes):
        f = getattr(self.dll, self.p + name)
        f.restype = c_int
        f.argtypes = [c_void, *argtypes]
        return f

    def free(self):
        if self.c:
            f = getattr(self.dll, self.p + "FreeInstance")
            f.argtypes = [c_void]
            f(self.c)
            self.c = None

    # -- lifecycle
    def enter_init(self, start=0.0):
        if self.version == 2:
            s = self.fn("SetupExperiment", c_int, c_double, c_double, c_int, c_double)(
                self.c, 0, 0.0, start, 0, 0.0)
            return s if s > 1 else self.fn("EnterInitializationMode")(self.c)
        return self.fn("EnterInitializationMode", c_bool, c_double, c_double, c_bool, c_double)(
            self.c, False, 0.0, start, False, 0.0)

    def exit_init(self):
        return self.fn("ExitInitializationMode")(self.c)

    def initialize(self):
        s = self.enter_init()
        return s if s > 1 else self.exit_init()

    def reset(self):
        return self.fn("Reset")(self.c)

    def set_debug_logging(self, on, categories=()):
        arr = (c_char_p * max(1, len(categories)))(*[c.encode() for c in categories])
        return self.fn("SetDebugLogging", c_int if self.version == 2 else c_bool, c_size_t,
                       ctypes.POINTER(c_char_p))(self.c, on, len(categories), arr)

    def do_step(self, t, h):
        """(status, lastSuccessfulTime: FMI 3 only, else None)"""
        if self.version == 2:
            return self.fn("DoStep", c_double, c_double, c_int)(self.c, t, h, 1), None
        flags = [c_bool() for _ in range(3)]
        last = c_double(-1.0)
        P = ctypes.POINTER
        s = self.fn("DoStep", c_double, c_double, c_bool, P(c_bool), P(c_bool), P(c_bool),
                    P(c_double))(self.c, t, h, True, *[ctypes.byref(x) for x in flags],
                                 ctypes.byref(last))
        return s, last.value

    # -- values
    def _vr(self, name_or_vr):
        return self.vars[name_or_vr].valueReference if isinstance(name_or_vr, str) else name_or_vr

    def set_real(self, name_or_vr, x):
        vr = (UINT * 1)(self._vr(name_or_vr))
        val = (c_double * 1)(x)
        if self.version == 2:
            return self.fn("SetReal", P_UINT, c_size_t, P_DOUBLE)(self.c, vr, 1, val)
        return self.fn("SetFloat64", P_UINT, c_size_t, P_DOUBLE, c_size_t)(self.c, vr, 1, val, 1)

    def get_real(self, name_or_vr):
        vr = (UINT * 1)(self._vr(name_or_vr))
        val = (c_double * 1)()
        if self.version == 2:
            s = self.fn("GetReal", P_UINT, c_size_t, P_DOUBLE)(self.c, vr, 1, val)
        else:
            s = self.fn("GetFloat64", P_UINT, c_size_t, P_DOUBLE, c_size_t)(self.c, vr, 1, val, 1)
        return s, val[0]

    def set_int(self, name, k):
        """An Integer (FMI 3 Int32) or an Enumeration (FMI 3 Int64) by its item number."""
        v = self.vars[name]
        vr = (UINT * 1)(v.valueReference)
        if self.version == 2:
            return self.fn("SetInteger", P_UINT, c_size_t, ctypes.POINTER(c_int))(
                self.c, vr, 1, (c_int * 1)(k))
        if v.type == "Enumeration":
            return self.fn("SetInt64", P_UINT, c_size_t, ctypes.POINTER(ctypes.c_int64),
                           c_size_t)(self.c, vr, 1, (ctypes.c_int64 * 1)(k), 1)
        return self.fn("SetInt32", P_UINT, c_size_t, ctypes.POINTER(ctypes.c_int32), c_size_t)(
            self.c, vr, 1, (ctypes.c_int32 * 1)(k), 1)

    def item(self, name, item):
        v = self.vars[name]
        return next(int(i.value) for i in v.declaredType.items if i.name == item)

    # -- FMI 2 status queries: (status, value)
    def status_query(self, kind_fn, kind):
        ctype = {"Status": c_int, "RealStatus": c_double, "IntegerStatus": c_int,
                 "BooleanStatus": c_int, "StringStatus": c_char_p}[kind_fn]
        out = ctype()
        s = self.fn("Get" + kind_fn, c_int, ctypes.POINTER(ctype))(self.c, kind, ctypes.byref(out))
        return s, out.value


    # -- Model Exchange: each returns the status (and the values where there are any)
    def enter_event_mode(self):
        return self.fn("EnterEventMode")(self.c)

    def enter_continuous_time_mode(self):
        return self.fn("EnterContinuousTimeMode")(self.c)

    def update_discrete_states(self):
        """(status, next event time or None)"""
        if self.version == 2:
            info = EventInfo2()
            s = self.fn("NewDiscreteStates", ctypes.POINTER(EventInfo2))(self.c, ctypes.byref(info))
            return s, info.nextEventTime if info.nextEventTimeDefined else None
        flags = [c_bool() for _ in range(5)]
        t = c_double()
        P = ctypes.POINTER
        s = self.fn("UpdateDiscreteStates", *[P(c_bool)] * 5, P(c_double))(
            self.c, *[ctypes.byref(x) for x in flags], ctypes.byref(t))
        return s, t.value if flags[4].value else None

    def set_time(self, t):
        return self.fn("SetTime", c_double)(self.c, t)

    def set_states(self, x, n=None):
        arr = (c_double * max(1, len(x)))(*x)
        return self.fn("SetContinuousStates", P_DOUBLE, c_size_t)(
            self.c, arr, len(x) if n is None else n)

    def _vector(self, name, n, null=False):
        out = (c_double * max(1, n))()
        fn = {"Derivatives": "GetDerivatives" if self.version == 2
              else "GetContinuousStateDerivatives"}.get(name, name)
        s = self.fn(fn, P_DOUBLE, c_size_t)(self.c, None if null else out, n)
        return s, list(out)[:n]

    def get_states(self, n, null=False):
        return self._vector("GetContinuousStates", n, null)

    def get_derivatives(self, n, null=False):
        return self._vector("Derivatives", n, null)

    def get_event_indicators(self, n, null=False):
        return self._vector("GetEventIndicators", n, null)

    def completed_integrator_step(self):
        flags = [c_int() for _ in range(2)] if self.version == 2 else [c_bool() for _ in range(2)]
        T = c_int if self.version == 2 else c_bool
        s = self.fn("CompletedIntegratorStep", T, ctypes.POINTER(T), ctypes.POINTER(T))(
            self.c, 1, *[ctypes.byref(x) for x in flags])
        return s, [bool(x.value) for x in flags]


class EventInfo2(ctypes.Structure):
    _fields_ = [("newDiscreteStatesNeeded", c_int), ("terminateSimulation", c_int),
                ("nominalsOfContinuousStatesChanged", c_int),
                ("valuesOfContinuousStatesChanged", c_int), ("nextEventTimeDefined", c_int),
                ("nextEventTime", c_double)]


P_UINT = ctypes.POINTER(UINT)
P_DOUBLE = ctypes.POINTER(c_double)
