"""One FMU instance (FMI 2.0 or 3.0 co-simulation, through fmpy) with the
value references and ctypes buffers of its inputs and outputs prepared once.

The hot path calls the FMI functions of the library fmpy loaded with every
argument prepared once (fmi_calls.py): one set and one get call per type
per macro step.
Real buffers are views into the master's value pools, so Real values are
never copied; other types are copied with numpy into the (float64) pools."""

import ctypes

import numpy as np
from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave

from ..errors import CosimError, StepError
from .fmi_calls import FmiCalls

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
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
MAX_MESSAGES = 200


def pool_view(pool, start, n, ctype=ctypes.c_double):
    """A ctypes array sharing memory with pool[start:start+n]."""
    return (ctype * n).from_buffer(pool, start * pool.itemsize) if n else (ctype * 0)()


class Channel:
    """The variables of one FMI type that one call gets or sets."""

    def __init__(self, suffix, ctype, variables, pool, start):
        self.suffix = suffix
        self.n = len(variables)
        self.vrs = (ctypes.c_uint * self.n)(*[v.vr for v in variables])
        self.pool_slice = pool[start:start + self.n]
        self.native = ctype is not ctypes.c_double
        if self.native:
            self.buffer = (ctype * self.n)()
            self.view = np.ctypeslib.as_array(self.buffer) if self.n else np.empty(0)
        else:
            self.buffer = pool_view(pool, start, self.n)
            self.view = self.pool_slice


class Slave:
    """An instantiated FMU of one component."""

    def __init__(self, comp, unzip_dir):
        self.name = comp.name
        self.info = comp.info
        self.fmi = comp.info.fmi
        self.types = FMI2_TYPES if self.fmi == 2 else FMI3_TYPES
        self.prefix = f"fmi{self.fmi}"
        self.messages = []
        args = dict(guid=comp.info.guid, unzipDirectory=unzip_dir,
                    modelIdentifier=comp.info.model_identifier, instanceName=comp.name)
        try:
            if self.fmi == 2:
                self.fmu = FMU2Slave(**args)
                self._callbacks = fmi2CallbackFunctions()
                self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
                self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                # No fmpy.logging.addLoggerProxy: it keeps ONE logger for the whole
                # process, so messages of several instances would all reach the last
                # one registered. Our glue passes the formatted text with no printf
                # arguments; an FMU that passes arguments shows its format string.
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
            else:
                self.fmu = FMU3Slave(**args)
                self.fmu.instantiate(loggingOn=False, logMessage=self._log3)
        except Exception as e:
            raise CosimError(comp.label, f"could not instantiate the FMU: {e}. {self.logged()}",
                             "check that the FMU runs with `fmpy simulate`") from None
        self.c = self.fmu.component
        self.f = self.fmu._functions  # fmpy's, with argument types: for calls outside the hot path
        self.alive = True

    def bind_calls(self, h):
        """Prepare the hot-path doStep (before any batch is made)."""
        self.calls = FmiCalls(self.fmu, self.fmi)
        self._step = self._wrap(f"{self.prefix}DoStep", self.calls.step(h))

    def _wrap(self, name, call):
        """Hook for tests that count calls; the identity here."""
        return call

    def _io(self, kind, channels):
        out = []
        for ch in channels:
            if ch.n:
                name = f"{self.prefix}{kind}{ch.suffix}"
                call = self._wrap(name, self.calls.io(name, ch.vrs, ch.n, ch.buffer))
                out.append((call, ch.native, ch.pool_slice, ch.view, name))
        return out

    # -- logging -----------------------------------------------------------
    def _keep(self, status, category, message):
        if len(self.messages) >= MAX_MESSAGES:
            del self.messages[0]
        text = message.decode("utf-8", "replace") if message else ""
        self.messages.append((status, (category or b"").decode("utf-8", "replace"), text))

    def _log2(self, env, instance, status, category, message):
        self._keep(status, category, message)

    def _log3(self, env, status, category, message):
        self._keep(status, category, message)

    def logged(self, min_status=1, last=3):
        msgs = [m for s, _, m in self.messages if s >= min_status][-last:]
        return "; ".join(msgs) if msgs else "(no message logged)"

    def _fail(self, function, status, time):
        msgs = [m for s, _, m in self.messages if s >= 2][-3:]
        return StepError(self.name, function, status, time, msgs)

    # -- calls outside the hot path ----------------------------------------
    def _check(self, status, what):
        if status > 1:
            raise CosimError(f"component '{self.name}' ({self.info.label})",
                             f"{what} returned {STATUS[status] if status < 6 else status}: {self.logged(2)}",
                             "check the parameters and start values the config gives")

    def set_value(self, var, value):
        suffix, ctype = self.types[var.fmi_type]
        vrs = (ctypes.c_uint * 1)(var.vr)
        if ctype is ctypes.c_char_p:
            value = value.encode("utf-8")
        buf = (ctype * 1)(value)
        args = (self.c, vrs, 1, buf) + ((1,) if self.fmi == 3 else ())
        self._check(self.f[f"{self.prefix}Set{suffix}"](*args), f"setting '{var.name}' = {value!r}")

    def get_value(self, var):
        suffix, ctype = self.types[var.fmi_type]
        vrs = (ctypes.c_uint * 1)(var.vr)
        buf = (ctype * 1)()
        args = (self.c, vrs, 1, buf) + ((1,) if self.fmi == 3 else ())
        self._check(self.f[f"{self.prefix}Get{suffix}"](*args), f"getting '{var.name}'")
        return buf[0]

    def enter_initialization(self, start, stop):
        if self.fmi == 2:
            self._check(self.f["fmi2SetupExperiment"](self.c, 0, 0.0, start, 1, stop), "fmi2SetupExperiment")
            self._check(self.f["fmi2EnterInitializationMode"](self.c), "fmi2EnterInitializationMode")
        else:
            self._check(self.f["fmi3EnterInitializationMode"](self.c, False, 0.0, start, True, stop),
                        "fmi3EnterInitializationMode")

    def exit_initialization(self):
        self._check(self.f[f"{self.prefix}ExitInitializationMode"](self.c), "ExitInitializationMode")

    def close(self):
        """Terminate (if possible) and free; never raises."""
        if not self.alive:
            return
        self.alive = False
        try:
            self.f[f"{self.prefix}Terminate"](self.c)
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass

    # -- preparing the hot path ----------------------------------------------
    def _channels(self, variables, pool, start):
        groups = {}
        for v in variables:
            groups.setdefault(self.types[v.fmi_type], []).append(v)
        chans = []
        for (suffix, ctype), vs in groups.items():
            chans.append(Channel(suffix, ctype, vs, pool, start))
            start += len(vs)
        return chans, start, [v for (_, _), vs in groups.items() for v in vs]

    def get_batch(self, variables, pool, start):
        """A GetBatch of these variables, placed from pool[start]; returns
        (batch, next free index, variables in pool order)."""
        chans, end, order = self._channels(variables, pool, start)
        return GetBatch(self, chans, self._io("Get", chans)), end, order

    def set_batch(self, variables, in_pool, start, out_pool, sources, gains, offsets):
        """A SetBatch of connected inputs, placed from in_pool[start];
        sources[i] is the out_pool index that feeds variables[i]."""
        chans, end, order = self._channels(variables, in_pool, start)
        perm = [variables.index(v) for v in order]
        g = np.array([gains[i] for i in perm], dtype=float)
        o = np.array([offsets[i] for i in perm], dtype=float)
        transform = (g, o) if (np.any(g != 1.0) or np.any(o != 0.0)) else None
        src = np.array([sources[i] for i in perm], dtype=np.intp)
        if transform is None and all(not ch.native for ch in chans) and \
                np.array_equal(src, np.arange(src[0], src[0] + len(src))):
            # the sources are one run of the output pool, in order: the set call
            # reads them there, with no copy at all
            chans, _, _ = self._channels(order, out_pool, int(src[0]))
            return SetBatch(self, chans, self._io("Set", chans), None, None, None, None), end, order
        batch = SetBatch(self, chans, self._io("Set", chans), out_pool, src, in_pool[start:end], transform)
        return batch, end, order

    # -- the hot path -------------------------------------------------------
    def do_step(self, t):
        if self._step(t) > 1 or self.fmi == 3:
            self.check_step(t)

    def check_step(self, t):
        """After a doStep whose status was not OK, or for FMI 3 (terminate
        flag): raise StepError when the run cannot go on."""
        status = self.calls.last_status
        if status <= 1 and self.fmi == 3 and self.calls.terminate_requested():
            self._keep(3, b"master", b"the FMU asked to terminate the simulation")
            status = 3
        if status > 1:
            raise self._fail(f"{self.prefix}DoStep", status, t)


class GetBatch:
    """Outputs of one slave read together: one call per type, straight into
    the output pool (non-Real types through a small native buffer)."""

    def __init__(self, slave, channels, calls):
        self.slave = slave
        self.channels = channels  # the buffers and value references the calls use
        self.calls = calls

    def run(self, t):
        for call, native, pslice, view, name in self.calls:
            status = call()
            if status > 1:
                raise self.slave._fail(name, status, t)
            if native:
                np.copyto(pslice, view, casting="unsafe")


class SetBatch:
    """Connected inputs of one slave set together: one numpy take from the
    output pool (plus gain/offset where given), then one call per type."""

    def __init__(self, slave, channels, calls, out_pool, src_index, in_slice, transform):
        self.slave = slave
        self.channels = channels  # the buffers and value references the calls use
        self.calls = calls
        # out_pool None: the buffers are the sources themselves (nothing to take)
        self.take = out_pool.take if out_pool is not None else None  # bound: no numpy wrapper per step
        self.src_index = src_index
        self.in_slice = in_slice
        self.transform = transform

    def run(self, t):
        if self.take is not None:
            self.take(self.src_index, None, self.in_slice, "clip")
        if self.transform is not None:
            np.multiply(self.in_slice, self.transform[0], out=self.in_slice)
            np.add(self.in_slice, self.transform[1], out=self.in_slice)
        for call, native, pslice, view, name in self.calls:
            if native:
                np.copyto(view, pslice, casting="unsafe")
            status = call()
            if status > 1:
                raise self.slave._fail(name, status, t)
