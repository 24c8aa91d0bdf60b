"""The FMI call boundary: every call the master makes into an FMU goes through
here.

- `FmiStatus`: the status codes, and their labels, defined once.
- `instantiate`: the one place fmpy instances are made (the tests' harness
  uses it too), with a logger per instance.
- `FmiCalls`: the calls of one instance. Set-up calls (`call`) take ctypes
  arguments and return the status; hot-path calls are prepared once with all
  their arguments (`io`, `do_step`) and run in a `Batch`, the one checked
  path: a status above Warning raises the instance's failure.
- A call hook, `hook(instance, function, args, status, seconds)`, sees every
  call when given (tests count calls with it, `cosim run --trace-fmi FILE`
  writes them); without one the calls are the bare ctypes functions.

The functions are ctypes function objects of our own from the library fmpy
loaded (`fmu.dll`), without argument types, so no argument conversion per
call (fmpy's objects convert every argument, which costs more than the call
itself). fmpy's private function table is not used. (cffi was measured too:
about 5 % faster on the paper loop, not worth a second way of calling.)"""

import ctypes
import functools
import time
from enum import IntEnum

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave


class FmiStatus(IntEnum):
    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5  # FMI 2 only

    @classmethod
    def label(cls, status):
        """'OK', 'Warning', 'Discard', ... (the number itself when unknown)."""
        return _LABELS[status] if 0 <= status < len(_LABELS) else str(status)


_LABELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")  # as the FMI standard writes them


WARNING = int(FmiStatus.WARNING)  # the last status a run goes on after


def instantiate(fmi, guid, unzip_dir, model_identifier, instance_name, log, logging_on=False, model_exchange=False):
    """An instantiated fmpy FMU2Slave or FMU3Slave (FMU2Model or FMU3Model
    with model_exchange). log(status, category, message) receives the
    instance's messages as text.

    No fmpy logger proxy: it keeps one logger for the whole process, so the
    messages of several instances would all reach the last one registered.
    An FMI 2 message is a printf format; our glue passes the formatted text
    with '%' doubled and no arguments, so '%%' is shown as '%' (an FMU that
    passes arguments shows its format string)."""
    args = dict(guid=guid, unzipDirectory=unzip_dir, modelIdentifier=model_identifier,
                instanceName=instance_name)

    def text(raw):
        return raw.decode("utf-8", "replace") if raw else ""

    if fmi == 2:
        fmu = (FMU2Model if model_exchange else FMU2Slave)(**args)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: log(status, text(category), text(message).replace("%%", "%")))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        fmu.vsa_callbacks = callbacks  # kept alive as long as the instance
        fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
    else:
        fmu = (FMU3Model if model_exchange else FMU3Slave)(**args)
        fmu.instantiate(loggingOn=logging_on,
                        logMessage=lambda env, status, category, message: log(status, text(category), text(message)))
    return fmu


def traced(hook, instance, name, fn, args):
    """fn(*args) reported to hook(instance, name, args, status, seconds)."""

    def call(*more):
        t0 = time.perf_counter()
        status = fn(*args, *more)
        hook(instance, name, args + more, status, time.perf_counter() - t0)
        return status

    return call


class FmiCalls:
    """The FMI functions of one instance, called with ctypes arguments."""

    def __init__(self, fmu, fmi, instance, hook=None, functions=None):
        self.dll = fmu.dll
        self.fmi = fmi
        self.prefix = f"fmi{fmi}"
        self.instance = instance
        self.hook = hook
        self.c = ctypes.c_void_p(fmu.component)
        self.functions = {} if functions is None else functions  # name -> our function object (kept by a reused instance)

    def _function(self, name):
        fn = self.functions.get(name)
        if fn is None:
            fn = self.functions[name] = self.dll[name]  # our own object: fmpy's keeps its argtypes
            fn.restype = ctypes.c_int
        return fn

    def prepared(self, name, *args):
        """A no-argument callable doing name(c, *args) -> status."""
        fn = self._function(name)
        if self.hook is not None:
            return traced(self.hook, self.instance, name, fn, (self.c,) + args)
        return functools.partial(fn, self.c, *args)

    def call(self, name, *args):
        """name(c, *args) now (set-up and tear-down calls) -> status."""
        return self.prepared(name, *args)()

    def report(self, name, status, seconds=0.0):
        """Tell the hook about a call made by fmpy (instantiate, free)."""
        if self.hook is not None:
            self.hook(self.instance, name, (), status, seconds)

    def io(self, kind, suffix, vrs, n, buffer, n_values=None):
        """fmiXGet/Set<T>(c, vrs, n, buffer[, n_values]) prepared: (callable,
        name); n_values (FMI 3) counts every array element, default n."""
        name = f"{self.prefix}{kind}{suffix}"
        size = ctypes.c_size_t(n)
        extra = (ctypes.c_size_t(n if n_values is None else n_values),) if self.fmi == 3 else ()
        return self.prepared(name, vrs, size, buffer, *extra), name

    def do_step(self, time_c, h_c, on_terminate):
        """doStep(c, time_c, h_c, ...) prepared: (callable, name). time_c and h_c
        are the execution's current time and step, set once per step for every
        instance (execution/time_grid.py). FMI 3: terminateSimulation calls
        on_terminate() and keeps the call's status (with OK the step is
        complete and its outputs valid)."""
        name = f"{self.prefix}DoStep"
        if self.fmi == 2:
            return self.prepared(name, time_c, h_c, ctypes.c_int(1)), name
        # outputs: eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
        event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        self.last_successful_time = last  # read when doStep returned Discard
        step = self.prepared(name, time_c, h_c, ctypes.c_bool(True),
                             *[ctypes.byref(x) for x in (event, terminate, early, last)])

        def step_checked():
            status = step()
            if terminate.value:
                on_terminate()
            return status

        step_checked.compiled = (step, terminate, on_terminate)  # what the compiled loop calls (c_loop.py)
        return step_checked, name


class Batch:
    """Prepared FMI calls run together at one communication point: before
    the calls, numpy operations that fill their buffers (connections, gains,
    type conversions); after each call, an optional copy out of its buffer.

    run(t) is the one checked call path of the hot loop: a status above
    Warning raises fail(function, status, t) of the instance called (unless
    fail returns None: a doStep's Discard after a completed step)."""

    def __init__(self, before, calls):
        self.before = tuple(before)  # callables without arguments
        self.calls = tuple(calls)  # (call, function name, fail, after or None)

    def run(self, t, _warning=WARNING):
        for op in self.before:
            op()
        for call, name, fail, after in self.calls:
            status = call()
            if status > _warning:
                error = fail(name, status, t)
                if error is not None:  # None: the status means the run goes on (a completed last step)
                    raise error
            if after is not None:
                after()
