"""A model exchange FMU (FMI 2.0 or 3.0) as a component of the co-simulation:
the master integrates it between communication points with CVODE
(me_cvode.py) and handles its events, so that to the algorithms it looks like
any co-simulation slave: inputs set at communication points, one "step" call
from t_k to t_k+1, outputs read.

Within a step: the solver runs to the next communication point, stopping at
a time event (the FMU's next event time), at a state event (an event
indicator changing sign, located by CVODE's root finding) or when the FMU
asks for a step event (completedIntegratorStep); at each event the FMU goes
to Event Mode, its discrete states are updated until they settle (event
iteration), and the solver restarts from its new states. Inputs hold their
values over the step (zero-order hold, as a co-simulation FMU sees them);
when one jumps at a communication point the solver restarts there, and a
discrete input is set in Event Mode, as the standard wants."""

import ctypes
import functools
import math

import numpy as np
from fmpy.fmi2 import fmi2EventInfo

from ..errors import CosimError, StepError, Terminated
from .fmi import Batch, FmiStatus
from .me_cvode import STIFF_FLAGS, Cvode, SolverFailure
from .slave import Slave


def new_slave(comp, unzip_dir, hook=None):
    """The slave of a component: its FMU's co-simulation or model exchange interface."""
    return (MeSlave if comp.info.interface == "me" else Slave)(comp, unzip_dir, hook)


def _same_time(a, b):
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


class IntegrationError(StepError):
    """The master could not integrate a model exchange FMU: names the FMU,
    the time and the cause, and what to try."""

    def __init__(self, slave, time, cause, hint):
        self.component, self.function, self.status, self.time = slave.name, "integration", 3, time
        self.messages = [cause]
        CosimError.__init__(self, f"component '{slave.name}' ({slave.info.label}, model exchange)",
                            f"the master could not integrate it at t = {time:.9g} s: {cause}",
                            f"{hint}; the results up to that time were written")


class MeState:
    """A saved model exchange instance: the FMU's state and the master's side of it."""

    def __init__(self, state, time, next_event, inputs):
        self.state, self.time, self.next_event, self.inputs = state, time, next_event, inputs


class ModelFunctions:
    """The model exchange calls the solver makes, prepared once (ctypes
    arguments, no conversion per call); each returns the FMI status."""

    def __init__(self, calls, fmi, nx, nz, md=None):
        p = f"fmi{fmi}"
        self._set_time = calls.prepared(f"{p}SetTime")
        nx_c, nz_c = ctypes.c_size_t(nx), ctypes.c_size_t(nz)
        self._set_x = calls.prepared(f"{p}SetContinuousStates")
        self._get_x = calls.prepared(f"{p}GetContinuousStates")
        self._get_dx = calls.prepared(f"{p}GetDerivatives" if fmi == 2 else f"{p}GetContinuousStateDerivatives")
        self._get_nominals = calls.prepared(f"{p}GetNominalsOfContinuousStates")
        self._get_z = calls.prepared(f"{p}GetEventIndicators")
        self.nx_c, self.nz_c = nx_c, nz_c
        d = ctypes.c_double
        self.set_time = lambda t: self._set_time(d(t))
        self.set_x = lambda x: self._set_x(x, nx_c)
        self.get_x = lambda x: self._get_x(x, nx_c)
        self.get_dx = lambda x: self._get_dx(x, nx_c)
        self.get_nominals = lambda x: self._get_nominals(x, nx_c)
        self.get_z = lambda z: self._get_z(z, nz_c)
        if md is not None and nx:
            self._directional(calls, fmi, nx, md)

    def _directional(self, calls, fmi, nx, md):
        """jacobian(data): the nx x nx Jacobian (column-major) by one directional
        derivative call per column, seeded with each state in turn."""
        states = (ctypes.c_uint * nx)(*[d.variable.derivative.valueReference for d in md.derivatives])
        derivatives = (ctypes.c_uint * nx)(*[d.variable.valueReference for d in md.derivatives])
        n = ctypes.c_size_t(nx)
        seed = (ctypes.c_double * nx)()
        column = (ctypes.c_double * nx)()
        get = calls.prepared(f"fmi{fmi}GetDirectionalDerivative")
        args = (derivatives, n, states, n, seed, column) if fmi == 2 else (derivatives, n, states, n, seed, n, column, n)

        def jacobian(data):
            worst = 0
            for j in range(nx):
                seed[j] = 1.0
                worst = max(worst, get(*args))
                seed[j] = 0.0
                ctypes.memmove(ctypes.byref(data.contents, 8 * j * nx), column, 8 * nx)
            return worst

        self.jacobian = jacobian


class MeSlave(Slave):
    """An instantiated model exchange FMU of one component, integrated by the master."""

    model_exchange = True

    def __init__(self, comp, unzip_dir, hook=None):
        super().__init__(comp, unzip_dir, hook)
        self._setup(comp)

    def _setup(self, comp):
        md = comp.info.md
        self.opts = comp.me
        self.nx, self.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        me = md.modelExchange
        self.needs_completed_step = bool(getattr(me, "needsCompletedIntegratorStep", True))
        self.fn = ModelFunctions(self.calls, self.fmi, self.nx, self.nz,
                                 md if self.opts.jacobian == "fmu" else None)
        self.solver = None
        self.events = []  # (time, kind) of every event handled in the run: "time", "state", "step", "input"
        self.next_event = None  # the FMU's next time event, None when it has none
        self._inputs = {}  # set batch -> the sources' values it last set
        self._input_jump = False
        self._in_event_mode = False
        self.time_c = self.h_c = None

    # -- life cycle --------------------------------------------------------
    def reset(self, comp, hook=None):
        self._close_solver()
        ok = super().reset(comp, hook)
        self._setup(comp)
        return ok

    def close(self):
        self._close_solver()
        super().close()

    def _close_solver(self):
        if getattr(self, "solver", None) is not None:
            self.solver.close()
            self.solver = None

    def enter_initialization(self, start, stop):
        self._start, self._stop = start, stop
        super().enter_initialization(start, stop)

    def exit_initialization(self):
        """Initialization Mode left for Event Mode: the initial event
        iteration, then Continuous-Time Mode and the solver at the start."""
        super().exit_initialization()
        self._in_event_mode = True
        self._event_iteration(self._start)
        self._continuous_time_mode(self._start)
        try:
            self.solver = Cvode(self.fn, self.nx, self.nz, self._start, self.opts, None)
        except SolverFailure as e:
            raise IntegrationError(self, self._start, e.cause, "check the FMU's states and the tolerances") from None

    # -- events ------------------------------------------------------------
    def _call(self, name, t, *args):
        status = self.calls.call(name, *args)
        if status > FmiStatus.WARNING:
            raise StepError(self.name, name, status, t, [m for s, _, m in self.messages if s >= 2][-3:])
        return status

    def _enter_event_mode(self, t):
        if not self._in_event_mode:
            self._call(f"{self.prefix}EnterEventMode", t)
            self._in_event_mode = True

    def _continuous_time_mode(self, t):
        self._call(f"{self.prefix}EnterContinuousTimeMode", t)
        self._in_event_mode = False

    def _event_iteration(self, t):
        """Discrete states updated until they settle (in Event Mode); the next
        time event noted. An FMU asking to terminate ends the run at t."""
        limit = self.opts.max_event_iterations
        for _ in range(limit):
            if self.fmi == 2:
                info = fmi2EventInfo()
                self._call("fmi2NewDiscreteStates", t, ctypes.byref(info))
                more, terminate = info.newDiscreteStatesNeeded, info.terminateSimulation
                defined, next_time = info.nextEventTimeDefined, info.nextEventTime
            else:
                flags = [ctypes.c_bool() for _ in range(5)]
                next_t = ctypes.c_double()
                self._call("fmi3UpdateDiscreteStates", t, *[ctypes.byref(f) for f in flags], ctypes.byref(next_t))
                more, terminate, _, _, defined = (f.value for f in flags)
                next_time = next_t.value
            if terminate:
                self._terminate_requested(f"terminateSimulation in the event iteration at t = {t:.9g} s")
                break
            if not more:
                break
        else:
            raise IntegrationError(self, t, f"an event storm: the discrete states did not settle in {limit} event "
                                   "iterations", "check the model's event logic, or raise max_event_iterations")
        self.next_event = next_time if defined else None

    def _handle_event(self, t, kind):
        """One event at t: Event Mode, iteration, back to Continuous-Time
        Mode, the solver restarted. Too many events at one time are a storm."""
        self.events.append((t, kind))
        n = len(self.events)
        same = 0
        while same < n and _same_time(self.events[n - 1 - same][0], t):
            same += 1
        if same > self.opts.max_event_iterations:
            raise IntegrationError(self, t, f"an event storm: {same} events at the same time",
                                   "check the model's event logic (a chattering event indicator), "
                                   "or raise max_event_iterations")
        self._enter_event_mode(t)
        self._event_iteration(t)
        if self.terminated is not None:
            return
        self._continuous_time_mode(t)
        self.solver.reset(t)

    # -- the step ------------------------------------------------------------
    def step_call(self, time_c, h_c):
        self.time_c, self.h_c = time_c, h_c
        name = "integration"
        return self._step, name, self.failure, None

    def _step(self):
        """Integrate from time_c to time_c + h_c: status OK, or raises."""
        t = self.time_c.value
        t_end = t + self.h_c.value
        solver = self.solver
        try:
            if self._input_jump:
                # An external event: the inputs jumped at this communication point. As in the
                # standard's ME loop (inputs at t set before Event Mode at t), the FMU's event
                # iteration at t sees them: a time event it handled at the end of the last step
                # saw the inputs of the interval before (a sampled model samples them again).
                self._input_jump = False
                self._enter_event_mode(t)
                self._event_iteration(t)
                self.events.append((t, "input"))
                if self.terminated is not None:
                    return 0
                self._continuous_time_mode(t)
                solver.reset(t)
            while not _same_time(t, t_end) and t < t_end:
                if self.next_event is not None and (self.next_event < t or _same_time(self.next_event, t)):
                    self._handle_event(t, "time")  # an event the FMU asks for now (counts towards a storm)
                    if self.terminated is not None:
                        break
                    continue
                t_stop = t_end
                if self.next_event is not None and self.next_event < t_end and not _same_time(self.next_event, t_end):
                    t_stop = self.next_event
                t, state_event = solver.step(t_stop)
                step_event = self._completed_step(t)
                time_event = self.next_event is not None and (_same_time(t, self.next_event) or t > self.next_event)
                if state_event or time_event or step_event:
                    self._handle_event(t, "state" if state_event else "time" if time_event else "step")
                if self.terminated is not None:
                    if not _same_time(t, t_end):  # ended before the communication point
                        error = Terminated(self.name, "fmiXUpdateDiscreteStates", int(FmiStatus.OK), self.time_c.value,
                                           [self.terminated])
                        error.last_time = t
                        raise error
                    break
        except SolverFailure as e:
            reached = e.time if e.time is not None and e.time > t else t
            raise IntegrationError(self, reached, f"{self.opts.solver} failed in the step from t = {self.time_c.value:.9g} s: "
                                   f"{e.cause}", self._hint(e)) from None
        return 0

    def _completed_step(self, t):
        if not self.needs_completed_step:
            return False
        event, terminate = (ctypes.c_int(), ctypes.c_int()) if self.fmi == 2 else (ctypes.c_bool(), ctypes.c_bool())
        self._call(f"{self.prefix}CompletedIntegratorStep", t, 1 if self.fmi == 2 else ctypes.c_bool(True),
                   ctypes.byref(event), ctypes.byref(terminate))
        if terminate.value:
            self._terminate_requested(f"terminateSimulation from CompletedIntegratorStep at t = {t:.9g} s")
        return bool(event.value)

    def _hint(self, failure):
        if failure.flag in STIFF_FLAGS and self.opts.solver != "cvode-bdf":
            return 'the system is likely stiff for this method: use solver = "cvode-bdf"'
        if failure.flag in STIFF_FLAGS:
            return ("loosen rtol/atol or check the model near that time (a discontinuity without an event "
                    "indicator, a state that grows without bound)")
        return "check the model near that time and the solver settings"

    # -- saving and restoring the state ---------------------------------------
    def save_state(self, t):
        """The instance's state at communication point t (fmiXGetFMUstate) with
        what the master keeps of it (next time event, inputs last set): a
        MeState for restore_state. Needs canGetAndSetFMUstate. The solver
        restarts at t, as it will after a restore, so that the run on from a
        saved point and the run on from its restore are the same."""
        if not getattr(self.info.md.modelExchange, "canGetAndSetFMUstate", False):
            raise CosimError(f"component '{self.name}' ({self.info.label}, model exchange)",
                             f"cannot save its state at t = {t:.9g} s: the FMU does not provide "
                             "canGetAndSetFMUstate", "re-export the FMU with FMU state support")
        state = ctypes.c_void_p()
        self._call(f"{self.prefix}Get{'FMUstate' if self.fmi == 2 else 'FMUState'}", t, ctypes.byref(state))
        self.solver.reset(t)
        return MeState(state, t, self.next_event, {k: None if v is None else v.copy()
                                                   for k, v in self._inputs.items()})

    def restore_state(self, saved):
        """Back to a saved state; the solver restarts from its states and time."""
        self._call(f"{self.prefix}Set{'FMUstate' if self.fmi == 2 else 'FMUState'}", saved.time, saved.state)
        self.next_event, self._input_jump = saved.next_event, False
        self._inputs = {k: None if v is None else v.copy() for k, v in saved.inputs.items()}
        self.solver.reset(saved.time)

    def free_state(self, saved):
        self._call(f"{self.prefix}Free{'FMUstate' if self.fmi == 2 else 'FMUState'}", saved.time,
                   ctypes.byref(saved.state))

    # -- inputs ------------------------------------------------------------
    def set_batch(self, variables, in_pool, start, out_pool, sources, gains, offsets, conversions=None, time_c=None):
        """The co-simulation set batch, with one more step before its calls:
        the sources' values compared with those last set, so that a jump
        restarts the solver (and a discrete input is set in Event Mode)."""
        batch, end, order = super().set_batch(variables, in_pool, start, out_pool, sources, gains, offsets,
                                              conversions, time_c)
        src = np.array(sources, dtype=np.intp)
        discrete = any(v.variability == "discrete" or v.family != "Real" for v in variables)
        note = functools.partial(self._note_inputs, len(self._inputs), out_pool, src, discrete, time_c)
        self._inputs[len(self._inputs)] = None
        return Batch(batch.before + (note,), batch.calls), end, order

    def _note_inputs(self, key, out_pool, src, discrete, time_c):
        values, last = out_pool.take(src), self._inputs[key]
        if last is None or not np.array_equal(values, last):
            self._inputs[key] = values
            if self.solver is None or last is None:  # the first values set (at the start point)
                return
            self._input_jump = True
            if discrete:
                self._enter_event_mode(time_c.value if time_c is not None else math.nan)
