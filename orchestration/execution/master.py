"""The master: instantiate the components, initialize them, then step them
at the fixed communication step with the configured algorithm (algorithms.py)
over an Execution (slaves, value pools, time), observers watching
(observers.py). Stops cleanly on SIGINT/SIGTERM and on any FMU failure."""

import contextlib
import signal
import tempfile
import threading
import time

from ..errors import CosimError, Terminated
from .algorithms import algorithm
from .c_loop import compile_loop
from .execution import Execution
from .time_grid import time_grid
from .observers import OnStart, PacerObserver, ProgressObserver, RecorderObserver


TERMINATE_REQUEST = "terminate request"


class _Stop:
    """SIGINT/SIGTERM ask the loop to stop at the end of the current step."""

    def __init__(self):
        self.signal = None  # the signal's name, or TERMINATE_REQUEST
        self.by = None  # the component that asked to terminate
        self.reason = ""  # how it asked
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.signal is not None:  # second Ctrl-C: give up at once
            signal.signal(signum, self._old.get(signum, signal.SIG_DFL))
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


class RunState:
    """What happened: status is running | completed | interrupted | terminated
    (an FMU ended the simulation) | error."""

    def __init__(self):
        self.status = "running"
        self.message = ""
        self.t_end = None
        self.steps = 0
        self.wall = 0.0
        self.realtime = None  # the Pacer's report (lateness, overruns) of a real-time run
        self.loop = None  # "compiled", or "python: why" (execution/c_loop.py)
        self.c_loop_time = None  # s inside the compiled loop, when it timed itself (COSIM_LOOP_PROFILE=1)


class Master:
    """plan: a checked Plan. csv_path: where the recorder streams (None: in
    memory only). progress: callable(steps done) or None. on_start:
    callable(master) once the run starts. observers: more Observers.
    fmi_hook: the FMI call hook of every instance (fmi.py). instances: an
    InstancePool (instances.py) whose instances the run resets and reuses,
    None for new instances freed at the end."""

    def __init__(self, plan, csv_path=None, progress=None, on_start=None, observers=(), fmi_hook=None,
                 instances=None):
        self.plan = plan
        self.sim = plan.config.simulation
        self.algorithm = algorithm(self.sim.algorithm)
        self.execution = Execution(plan, fmi_hook, instances)
        self.slaves = self.execution.slaves
        self.state = RunState()
        self.stop = _Stop()
        self.recorder = None
        self.observers = [RecorderObserver(csv_path)]
        if on_start is not None:
            self.observers.append(OnStart(on_start))
        self.observers += list(observers)
        where = str(self.sim.locs.get("realtime_priority", "[simulation] realtime_priority"))
        if self.sim.realtime:
            self.observers.append(PacerObserver(self.sim.step, self.sim.n_steps,
                                                self.sim.realtime_priority, where))
        elif self.sim.realtime_priority:
            raise CosimError(where, f"realtime_priority = {self.sim.realtime_priority} applies to "
                             "real-time runs only", "set realtime = true (or --realtime), or leave it out")
        if progress is not None:
            self.observers.append(ProgressObserver(progress))

    def _terminate_request(self, slave):
        """An FMU finished its step and asks to end the simulation (FMI 3
        terminateSimulation with OK): the loop stops after this step, whose
        values are complete and recorded."""
        if self.stop.signal is None:
            self.stop.signal, self.stop.by, self.stop.reason = TERMINATE_REQUEST, slave.name, slave.terminated

    def run(self):
        state, ex = self.state, self.execution
        prepared = []
        with contextlib.ExitStack() as stack:
            made = []

            def tmp():  # a folder for this run's unzipped FMUs, made when one is needed (not for pooled instances)
                if not made:
                    made.append(stack.enter_context(tempfile.TemporaryDirectory(prefix="cosim-")))
                return made[0]

            try:
                ex.instantiate(tmp)
                for s in ex.slaves.values():
                    s.on_terminate = self._terminate_request
                ex.prepare(self.algorithm.plan(self.plan))
                for o in self.observers:
                    prepared.append(o)
                    o.prepare(self)
                self.algorithm.initialize(ex)
                state.t_end = self.sim.start
                for o in self.observers:
                    o.start(self)
                with self.stop as stop:
                    self._loop(stop)
                if state.status == "running":
                    state.status = "completed"
            except Terminated as e:  # Discard from doStep meaning "terminated": the last complete point stays
                state.status = "terminated"
                reached = "" if e.last_time is None else f", its last successful time {e.last_time:.6g} s"
                state.message = (f"component '{e.component}' ended the simulation: {e.function} returned Discard "
                                 f"in the step from t = {e.time:.6g} s and reports it terminated{reached}; "
                                 f"the run ends at the last complete point"
                                 + (f" ({'; '.join(e.messages)})" if e.messages else ""))
            except CosimError as e:  # StepError too: an FMU failed
                state.status, state.message = "error", e.text()
                raise
            except KeyboardInterrupt:
                state.status, state.message = "interrupted", "stopped by a second Ctrl-C"
            finally:
                ex.close(completed=state.status == "completed")
                for o in prepared:
                    o.finish(self)
        return state

    def _loop(self, stop):
        sim, state = self.sim, self.state
        n, t = sim.n_steps, time_grid(sim.start, sim.step, sim.time_points)
        compiled = compile_loop(self)  # the same steps in C, or why not (c_loop.py)
        state.loop = "python: " + compiled if isinstance(compiled, str) else "compiled"
        if not isinstance(compiled, str):
            return compiled.run(self, stop, n, t)
        exact_h, h_c = sim.time_points == "decimal", self.execution.h
        step = self.algorithm.step
        after_step = tuple(o.after_step for o in self.observers if hasattr(o, "after_step"))
        wall0 = time.perf_counter()
        for o in self.observers:  # duck-typed observers may lack the hook
            getattr(o, "loop_started", lambda w: None)(wall0)
        k, t_k = 0, t(0)
        try:
            while k < n:
                t_next = t(k + 1)
                if exact_h:
                    h_c.value = t_next - t_k
                step(t_k, t_next)
                k, t_k = k + 1, t_next
                for observe in after_step:
                    observe(k, t_next)
                if self._stopping(stop, k, t_next):
                    break
        finally:
            state.wall = time.perf_counter() - wall0
            state.steps = k
            state.t_end = t(k)

    def _stopping(self, stop, k, t_next):
        """After step k (observers done): whether the run ends here, and how."""
        state = self.state
        if stop.signal is TERMINATE_REQUEST:
            state.status = "terminated"
            state.message = f"component '{stop.by}' ended the simulation at t = {t_next:.6g} s ({stop.reason})"
            for o in self.observers:
                if hasattr(o, "record_final"):
                    o.record_final(self, k, t_next)
            return True
        if stop.signal is not None:
            state.status = "interrupted"
            state.message = f"stopped by {stop.signal} at t = {t_next:.6g} s"
            return True
        return False
