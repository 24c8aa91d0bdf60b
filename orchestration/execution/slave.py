"""One FMU instance (FMI 2.0 or 3.0 co-simulation, through fmpy) with the
value references and ctypes buffers of its inputs and outputs prepared once.

Every call goes through the FMI call boundary (fmi.py): set-up calls are
checked here, hot-path calls are prepared into Batches (one set and one get
call per type per macro step). Real buffers are views into the execution's
value pools, so Real values are never copied; other types are copied with
numpy into the (float64) pools."""

import ctypes
import functools
import math
import time

import numpy as np

from ..errors import CosimError, StepError, Terminated
from .fmi import Batch, FmiCalls, FmiStatus, instantiate

# FMI type -> (function suffix, ctypes type) per FMI version
FMI2_TYPES = {"Real": ("Real", ctypes.c_double), "Integer": ("Integer", ctypes.c_int),
              "Enumeration": ("Integer", ctypes.c_int), "Boolean": ("Boolean", ctypes.c_int),
              "String": ("String", ctypes.c_char_p)}
FMI3_TYPES = {"Float64": ("Float64", ctypes.c_double), "Float32": ("Float32", ctypes.c_float),
              "Int8": ("Int8", ctypes.c_int8), "UInt8": ("UInt8", ctypes.c_uint8),
              "Int16": ("Int16", ctypes.c_int16), "UInt16": ("UInt16", ctypes.c_uint16),
              "Int32": ("Int32", ctypes.c_int32), "UInt32": ("UInt32", ctypes.c_uint32),
              "Int64": ("Int64", ctypes.c_int64), "UInt64": ("UInt64", ctypes.c_uint64),
              "Enumeration": ("Int64", ctypes.c_int64), "Boolean": ("Boolean", ctypes.c_bool),
              "String": ("String", ctypes.c_char_p)}
MAX_MESSAGES = 200
# 64-bit integer types live in the float64 pools as their bit patterns (never
# converted through float64, which holds only 53 bits): pool slots of these
# representations are read through an int64/uint64 view
WIDE = {ctypes.c_int64: "i", ctypes.c_uint64: "u"}
VIEW_DTYPE = {"i": np.int64, "u": np.uint64}
FMI2_TERMINATED = 3  # fmi2StatusKind fmi2Terminated
FMI2_LAST_SUCCESSFUL_TIME = 2  # fmi2StatusKind fmi2LastSuccessfulTime


def step_completed(last, t, h):
    """Whether a doStep from t by h that reports `last` as its last
    successful time reached t + h: equal up to the rounding an FMU's own time
    arithmetic (t + h, or a sum of internal steps) gives, a millionth of h
    at most; a real partial step stops measurably short."""
    end = t + h
    return abs(last - end) <= max(4 * math.ulp(end), 1e-6 * abs(h))


def representation(fmi, var):
    """How var's values sit in a pool slot: 'f' float64 value (Real, and every
    type float64 holds exactly), 'i' int64 bits, 'u' uint64 bits."""
    types = FMI2_TYPES if fmi == 2 else FMI3_TYPES
    return WIDE.get(types[var.fmi_type][1], "f")


def pool_values(pool, rep):
    """The pool seen in representation rep (same memory)."""
    return pool if rep == "f" else pool.view(VIEW_DTYPE[rep])


def pool_view(pool, start, n, ctype=ctypes.c_double):
    """A ctypes array sharing memory with pool[start:start+n]."""
    return (ctype * n).from_buffer(pool, start * pool.itemsize) if n else (ctype * 0)()


class Channel:
    """The variables of one FMI type that one call gets or sets."""

    def __init__(self, suffix, ctype, variables, pool, start, sizes=None):
        self.suffix = suffix
        self.n_vrs = len(variables)
        # values: one per scalar, every element of an FMI 3 array (sizes: name -> elements)
        self.n = sum((sizes or {}).get(v.name, 1) for v in variables)
        self.vrs = (ctypes.c_uint * self.n_vrs)(*[v.vr for v in variables])
        self.pool_slice = pool[start:start + self.n]
        self.native = ctype is not ctypes.c_double and ctype not in WIDE
        if ctype in WIDE:  # exact: the FMU reads and writes the pool's bits
            self.buffer = pool_view(pool, start, self.n, ctype)
            self.view = self.pool_slice.view(VIEW_DTYPE[WIDE[ctype]])
        elif self.native:
            self.buffer = (ctype * self.n)()
            self.view = np.ctypeslib.as_array(self.buffer) if self.n else np.empty(0)
        else:
            self.buffer = pool_view(pool, start, self.n)
            self.view = self.pool_slice


class Slave:
    """An instantiated FMU of one component. hook: the FMI call hook (fmi.py)."""

    model_exchange = False  # a co-simulation instance (me_slave.py: the model exchange one)

    def __init__(self, comp, unzip_dir, hook=None):
        self.name = comp.name
        self.info = comp.info
        self.sizes = comp.sizes  # FMI 3 array variable -> number of elements
        self.fmi = comp.info.fmi
        self.types = FMI2_TYPES if self.fmi == 2 else FMI3_TYPES
        self.prefix = f"fmi{self.fmi}"
        self.messages = []
        self.alive = False
        self.on_terminate = None  # callable(slave) when the FMU asks to end the simulation (FMI 3)
        self.terminated = None  # why the FMU ended the simulation, once it did
        self.ended = False  # fmiXTerminate succeeded
        t0 = time.perf_counter()
        try:
            self.fmu = instantiate(self.fmi, comp.info.guid, unzip_dir, comp.info.model_identifier, comp.name,
                                   self._keep, model_exchange=self.model_exchange)
        except Exception as e:
            raise CosimError(comp.label, f"could not instantiate the FMU: {e}. {self.logged()}",
                             "check that the FMU runs with `fmpy simulate`") from None
        self.calls = FmiCalls(self.fmu, self.fmi, self.name, hook)
        self.calls.report(f"{self.prefix}Instantiate", int(FmiStatus.OK), time.perf_counter() - t0)
        self.alive = True

    # -- logging -----------------------------------------------------------
    def _keep(self, status, category, text):
        if len(self.messages) >= MAX_MESSAGES:
            del self.messages[0]
        self.messages.append((status, category, text))

    def logged(self, min_status=1, last=3):
        msgs = [m for s, _, m in self.messages if s >= min_status][-last:]
        return "; ".join(msgs) if msgs else "(no message logged)"

    def failure(self, function, status, time):
        """The StepError of a hot-path call that returned status at time; a
        Terminated when a doStep's Discard means the FMU ended the simulation
        (FMI 2: fmi2GetBooleanStatus(fmi2Terminated); FMI 3: terminateSimulation)
        before completing the step; None when it completed the step all the
        same (its last successful time is t + h): the step's point is kept,
        the other FMUs step too, and the run ends there."""
        msgs = [m for s, _, m in self.messages if s >= FmiStatus.DISCARD][-3:]
        if function.endswith("DoStep") and status == FmiStatus.DISCARD and self._asked_to_terminate():
            last = self._last_successful_time()
            if last is not None and step_completed(last, time, self._h_c.value):
                if self.fmi == 2:  # FMI 3 told on_terminate in the call already
                    self._terminate_requested(f"{function} returned Discard after completing the step to "
                                              f"t = {last:.6g} s and fmi2Terminated is true")
                return None
            error = Terminated(self.name, function, status, time, msgs)
            error.last_time = last
            return error
        return StepError(self.name, function, status, time, msgs)

    def _last_successful_time(self):
        """The last successful time of the discarded step (FMI 3: doStep's
        output; FMI 2: fmi2GetRealStatus(fmi2LastSuccessfulTime)), None when
        the FMU cannot tell."""
        if self.fmi == 3:
            return self.calls.last_successful_time.value
        value = ctypes.c_double()
        status = self.calls.call("fmi2GetRealStatus", ctypes.c_int(FMI2_LAST_SUCCESSFUL_TIME), ctypes.byref(value))
        return value.value if status <= FmiStatus.WARNING else None

    def _asked_to_terminate(self):
        if self.fmi == 3:
            return self.terminated is not None
        flag = ctypes.c_int(0)
        status = self.calls.call("fmi2GetBooleanStatus", ctypes.c_int(FMI2_TERMINATED), ctypes.byref(flag))
        return status <= FmiStatus.WARNING and bool(flag.value)

    # -- calls outside the hot path ----------------------------------------
    def _checked(self, what, name, *args):
        status = self.calls.call(name, *args)
        if status > FmiStatus.WARNING:
            raise CosimError(f"component '{self.name}' ({self.info.label})",
                             f"{what} returned {FmiStatus.label(status)}: {self.logged(2)}",
                             "check the parameters and start values the config gives")

    def set_value(self, var, value):
        suffix, ctype = self.types[var.fmi_type]
        shown = value
        if ctype is ctypes.c_char_p:
            value = value.encode("utf-8")
        vrs, n, buf = (ctypes.c_uint * 1)(var.vr), ctypes.c_size_t(1), (ctype * 1)(value)
        self._checked(f"setting '{var.name}' = {shown!r}", f"{self.prefix}Set{suffix}", vrs, n, buf,
                      *((n,) if self.fmi == 3 else ()))

    def get_value(self, var):
        """The value as Python float, int (exact), bool or str."""
        suffix, ctype = self.types[var.fmi_type]
        vrs, n, buf = (ctypes.c_uint * 1)(var.vr), ctypes.c_size_t(1), (ctype * 1)()
        self._checked(f"getting '{var.name}'", f"{self.prefix}Get{suffix}", vrs, n, buf,
                      *((n,) if self.fmi == 3 else ()))
        value = buf[0]
        if var.family == "Boolean":
            return bool(value)
        if ctype is ctypes.c_char_p:
            return (value or b"").decode("utf-8", "replace")
        return value

    def configure(self, settings):
        """FMI 3 Configuration Mode: set structural parameters [(Variable, value)]."""
        self._checked("fmi3EnterConfigurationMode", "fmi3EnterConfigurationMode")
        for var, value in settings:
            self.set_value(var, value)
        self._checked("fmi3ExitConfigurationMode", "fmi3ExitConfigurationMode")

    def text_reader(self, var):
        """A callable reading var now: str for a String, bytes for a Binary
        (FMI 3); used at record points only."""
        vrs, one = (ctypes.c_uint * 1)(var.vr), ctypes.c_size_t(1)
        if var.family == "String":
            return functools.partial(self.get_value, var)
        sizes, values = (ctypes.c_size_t * 1)(), (ctypes.c_void_p * 1)()

        def read():
            self._checked(f"getting '{var.name}'", "fmi3GetBinary", vrs, one, sizes, values, one)
            return ctypes.string_at(values[0], sizes[0]) if values[0] else b""

        return read

    def enter_initialization(self, start, stop):
        d = ctypes.c_double
        if self.fmi == 2:
            self._checked("fmi2SetupExperiment", "fmi2SetupExperiment",
                          ctypes.c_int(0), d(0.0), d(start), ctypes.c_int(1), d(stop))
            self._checked("fmi2EnterInitializationMode", "fmi2EnterInitializationMode")
        else:
            self._checked("fmi3EnterInitializationMode", "fmi3EnterInitializationMode",
                          ctypes.c_bool(False), d(0.0), d(start), ctypes.c_bool(True), d(stop))

    def exit_initialization(self):
        self._checked("ExitInitializationMode", f"{self.prefix}ExitInitializationMode")

    def reset(self, comp, hook=None):
        """For another run of the same FMU and instance name (instances.py):
        fmiXReset, back to the state right after instantiation; the run sets
        its values and initializes as on a new instance. False when the FMU
        refused (free it then)."""
        self.info, self.sizes = comp.info, comp.sizes
        self.messages.clear()
        self.on_terminate = self.terminated = None
        self.ended = False
        self.calls = FmiCalls(self.fmu, self.fmi, self.name, hook, self.calls.functions)
        try:
            return self.calls.call(f"{self.prefix}Reset") <= FmiStatus.WARNING
        except Exception:
            return False

    def terminate(self):
        """fmiXTerminate (once); whether it succeeded. Never raises."""
        if self.ended:
            return True
        try:
            self.ended = self.calls.call(f"{self.prefix}Terminate") <= FmiStatus.WARNING
        except Exception:
            return False
        return self.ended

    def close(self):
        """Terminate (if possible) and free; never raises."""
        if not self.alive:
            return
        self.alive = False
        self.terminate()
        try:
            self.fmu.freeInstance()
            self.calls.report(f"{self.prefix}FreeInstance", int(FmiStatus.OK))
        except Exception:
            pass

    # -- preparing the hot path ----------------------------------------------
    def step_call(self, time_c, h_c):
        """The prepared doStep as a Batch entry."""
        self._h_c = h_c
        call, name = self.calls.do_step(time_c, h_c, self._terminate_requested)
        return call, name, self.failure, None

    def _terminate_requested(self, reason="terminateSimulation"):
        self.terminated = reason
        if self.on_terminate is not None:
            self.on_terminate(self)

    def _channels(self, variables, pool, start):
        groups = {}
        for v in variables:
            groups.setdefault(self.types[v.fmi_type], []).append(v)
        chans = []
        for (suffix, ctype), vs in groups.items():
            chans.append(Channel(suffix, ctype, vs, pool, start, self.sizes))
            start += chans[-1].n
        return chans, start, [v for (_, _), vs in groups.items() for v in vs]

    def _entries(self, kind, channels):
        """Batch entries (call, name, fail, after) of these channels; for
        native types the copy into the pool after a get, and the copies out
        of the pool that must come before the set calls."""
        entries, before = [], []
        for ch in channels:
            if not ch.n:
                continue
            call, name = self.calls.io(kind, ch.suffix, ch.vrs, ch.n_vrs, ch.buffer, ch.n)
            after = None
            if ch.native and kind == "Get":
                after = functools.partial(np.copyto, ch.pool_slice, ch.view, casting="unsafe")
            elif ch.native:
                before.append(functools.partial(np.copyto, ch.view, ch.pool_slice, casting="unsafe"))
            entries.append((call, name, self.failure, after))
        return entries, before

    def get_batch(self, variables, pool, start):
        """A Batch getting these variables, placed from pool[start]; returns
        (batch, next free index, variables in pool order)."""
        chans, end, order = self._channels(variables, pool, start)
        entries, _ = self._entries("Get", chans)
        return Batch((), entries), end, order

    def set_batch(self, variables, in_pool, start, out_pool, sources, gains, offsets, conversions=None, time_c=None):
        """A Batch setting connected inputs, placed from in_pool[start]:
        one numpy take from the output pool (plus gain/offset where given),
        then one call per type. sources[i] is the out_pool index that feeds
        variables[i]."""
        chans, end, order = self._channels(variables, in_pool, start)
        perm = [variables.index(v) for v in order]
        g = np.array([gains[i] for i in perm], dtype=float)
        o = np.array([offsets[i] for i in perm], dtype=float)
        transform = np.any(g != 1.0) or np.any(o != 0.0)
        src = np.array([sources[i] for i in perm], dtype=np.intp)
        if conversions is not None and any(conversions):
            in_slice = in_pool[start:end]
            fill = [Conversion(in_pool, start, out_pool, [sources[i] for i in perm],
                               [conversions[i] for i in perm], [representation(self.fmi, v) for v in order],
                               self.name, time_c)]
            entries, copies = self._entries("Set", chans)
            return Batch(fill + copies, entries), end, order
        if not transform and all(not ch.native for ch in chans) and \
                np.array_equal(src, np.arange(src[0], src[0] + len(src))):
            # the sources are one run of the output pool, in order: the set call
            # reads them there, with no copy at all
            chans, _, _ = self._channels(order, out_pool, int(src[0]))
            entries, _ = self._entries("Set", chans)
            return Batch((), entries), end, order
        in_slice = in_pool[start:end]
        fill = [functools.partial(out_pool.take, src, None, in_slice, "clip")]
        if transform:
            fill += [functools.partial(np.multiply, in_slice, g, out=in_slice),
                     functools.partial(np.add, in_slice, o, out=in_slice)]
        entries, copies = self._entries("Set", chans)
        return Batch(fill + copies, entries), end, order


class Conversion:
    """Inputs fed from outputs of another integer type (or another pool
    representation), one value at a time, exactly (Python ints): each value is
    checked against the input's range; one outside raises a StepError naming
    the connection. Used only where a config connects different types, so
    systems without such connections never run it."""

    def __init__(self, in_pool, start, out_pool, sources, conversions, reps, component, time_c):
        self.component, self.time_c = component, time_c
        self.out = {rep: pool_values(out_pool, rep) for rep in ("f", "i", "u")}
        self.into = {rep: pool_values(in_pool, rep) for rep in ("f", "i", "u")}
        # (source index, source rep, destination index, destination rep, lo, hi, label)
        self.items = []
        for n, (src, conv, rep) in enumerate(zip(sources, conversions, reps)):
            src_rep, lo, hi, label = conv if conv else (rep, None, None, "")
            self.items.append((src, src_rep, start + n, rep, lo, hi, label))

    def __call__(self):
        out, into = self.out, self.into
        for src, src_rep, dst, rep, lo, hi, label in self.items:
            value = out[src_rep][src]
            if lo is not None:
                value = int(value)
                if not lo <= value <= hi:
                    t = self.time_c.value if self.time_c is not None else float("nan")
                    raise StepError(self.component, f"the connection {label}", int(FmiStatus.ERROR), t,
                                    [f"value {value} is outside the input's range [{lo}, {hi}] (in the step "
                                     f"from t = {t:.6g} s)"])
            into[rep][dst] = value
