"""The master algorithm: instantiate, initialize with connected values in
dependency order, then step all FMUs at the fixed communication step.

Gauss-Seidel: every FMU steps from t_k on inputs that are consistent at t_k;
then the values at t_k+1 are propagated in dependency order (outputs read
after the inputs they feed through from are set: the plan's schedule), so a
controller with direct feedthrough answers the measurement of the same
point, as on the rig. Jacobi: every FMU steps on the outputs read right
after the previous step, with no propagation (one step of delay per
feedthrough). A connection with delay = 1 carries its source's value of the
previous communication point in either algorithm (one sample of I/O latency,
as a pipelined HIL exchange has)."""

import signal
import tempfile
import threading
import time
from pathlib import Path

import fmpy
import numpy as np

from .errors import CosimError, StepError
from .realtime import Pacer
from .recorder import Recorder
from .slave import Slave
from .system_check import needed_outputs


class _Stop:
    """SIGINT/SIGTERM ask the loop to stop at the end of the current step."""

    def __init__(self):
        self.signal = None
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
    """What happened: status is running | completed | interrupted | error."""

    def __init__(self):
        self.status = "running"
        self.message = ""
        self.t_end = None
        self.steps = 0
        self.wall = 0.0
        self.realtime = None  # the Pacer's report (lateness, overruns) of a real-time run


def _to_type(var, value):
    if var.family == "Real":
        return float(value)
    if var.family == "Boolean":
        return bool(value)
    return int(round(value))


class Master:
    def __init__(self, plan, csv_path=None, progress=None, on_start=None):
        self.plan = plan
        self.sim = plan.config.simulation
        self.csv_path = csv_path
        self.progress = progress  # callable(steps_done) or None
        self.on_start = on_start  # called once the run starts (e.g. to write metrics.json)
        self.slaves = {}
        self.state = RunState()
        self.recorder = None

    # -- set-up ----------------------------------------------------------------
    def _instantiate(self, tmp):
        dirs = {}
        for name, comp in self.plan.components.items():
            key = str(comp.info.path.resolve())
            if key not in dirs:
                dirs[key] = fmpy.extract(key, unzipdir=str(Path(tmp) / f"fmu{len(dirs)}"))
            slave = Slave(comp, dirs[key])
            self.slaves[name] = slave
            for var, value in comp.settings:
                slave.set_value(var, value)

    def _schedule(self):
        """[(kind, component, variables)]: the plan's propagation for
        Gauss-Seidel; for Jacobi one set batch (all connected inputs) and one
        get batch (all needed outputs) per component."""
        plan = self.plan
        if self.sim.algorithm != "jacobi":
            return plan.schedule
        wanted = needed_outputs(plan.components, plan.connections, plan.record)
        sets = [("set", n, [c.dst_var for c in plan.connections if c.dst_comp == n]) for n in plan.order]
        gets = [("get", n, [v.name for v in wanted[n]]) for n in plan.order]
        return [b for b in sets + gets if b[2]]

    def _pools(self):
        """Value pools and the prepared batches of FMI calls."""
        plan = self.plan
        for s in self.slaves.values():
            s.bind_calls(self.sim.step)
        schedule = self._schedule()
        n_out = sum(len(vs) for kind, _, vs in schedule if kind == "get")
        delayed = [c for c in plan.connections if c.delay]
        self.out_pool = np.zeros(n_out + len(delayed))  # + the held values of delayed connections
        self.in_pool = np.zeros(sum(len(vs) for kind, _, vs in schedule if kind == "set"))
        batches, self.out_index, start = {}, {}, 0
        for i, (kind, name, names) in enumerate(schedule):
            if kind == "get":
                comp = plan.components[name]
                batch, end, order = self.slaves[name].get_batch([comp.var(v) for v in names], self.out_pool, start)
                for n, v in enumerate(order):
                    self.out_index[(name, v.name)] = start + n
                batches[i], start = batch, end
        # a delayed connection reads a slot that holds its source's value of the
        # previous communication point (copied by _hold after each propagation)
        self.held = {(c.dst_comp, c.dst_var): n_out + j for j, c in enumerate(delayed)}
        self.hold_src = np.array([self.out_index[(c.src_comp, c.src_var)] for c in delayed], dtype=np.intp)
        self.hold_dst = np.arange(n_out, n_out + len(delayed), dtype=np.intp)
        feeding = {(c.dst_comp, c.dst_var): c for c in plan.connections}
        self.source_index = {k: self.held.get(k, self.out_index[(c.src_comp, c.src_var)])
                             for k, c in feeding.items()}
        start = 0
        for i, (kind, name, names) in enumerate(schedule):
            if kind == "set":  # in source order: adjacent sources can be read in place
                conns = sorted((feeding[(name, v)] for v in names),
                               key=lambda c: self.source_index[(c.dst_comp, c.dst_var)])
                batches[i], start, _ = self.slaves[name].set_batch(
                    [c.dst for c in conns], self.in_pool, start, self.out_pool,
                    [self.source_index[(c.dst_comp, c.dst_var)] for c in conns],
                    [c.gain for c in conns], [c.offset for c in conns])
        self.ops = [batches[i].run for i in range(len(schedule))]
        self.set_ops = [batches[i].run for i, b in enumerate(schedule) if b[0] == "set"]
        self.get_ops = [batches[i].run for i, b in enumerate(schedule) if b[0] == "get"]

    def _initialize(self):
        sim, plan = self.sim, self.plan
        for s in self.slaves.values():
            s.enter_initialization(sim.start, sim.stop)
        feeding = {(c.dst_comp, c.dst_var): c for c in plan.connections}
        values = {}
        for cname, vname in plan.init_nodes:
            var = plan.components[cname].var(vname)
            if var.causality == "output":
                values[(cname, vname)] = float(self.slaves[cname].get_value(var))
            elif (cname, vname) in feeding:
                c = feeding[(cname, vname)]
                value = values[(c.src_comp, c.src_var)] * c.gain + c.offset
                self.slaves[cname].set_value(var, _to_type(var, value))
        for s in self.slaves.values():
            s.exit_initialization()
        # the consistent values at the start point: in the pools and at the inputs
        # (a delayed connection starts on its source's value at the start point)
        if sim.algorithm == "jacobi":
            for op in self.get_ops:
                op(sim.start)
            self._hold()
            for op in self.set_ops:
                op(sim.start)
        else:
            for op in self.ops:
                op(sim.start)
            if len(self.hold_dst):
                self._hold()
                for op in self.ops:
                    op(sim.start)

    def _hold(self):
        """Delayed connections: keep the sources' values of this point for the next one."""
        self.out_pool[self.hold_dst] = self.out_pool[self.hold_src]

    def _columns(self):
        feeding = {(c.dst_comp, c.dst_var): c for c in self.plan.connections}
        cols = []
        for cname, v in self.plan.record:
            c = feeding.get((cname, v.name))
            if c is not None:
                cols.append((f"{cname}.{v.name}", v.unit or "", self.source_index[(cname, v.name)],
                             c.gain, c.offset))
            else:
                cols.append((f"{cname}.{v.name}", v.unit or "", self.out_index[(cname, v.name)], 1.0, 0.0))
        return cols

    # -- the run --------------------------------------------------------------
    def run(self):
        state = self.state
        with tempfile.TemporaryDirectory(prefix="cosim-") as tmp:
            try:
                self._instantiate(tmp)
                self._pools()
                self.recorder = Recorder(self._columns(), self.csv_path)
                self._initialize()
                self.recorder.record(self.sim.start, self.out_pool)
                state.t_end = self.sim.start
                if self.on_start:
                    self.on_start(self)
                with _Stop() as stop:
                    self._loop(stop)
                if state.status == "running":
                    state.status = "completed"
            except StepError as e:
                state.status, state.message = "error", e.text()
                raise
            except CosimError as e:
                state.status, state.message = "error", e.text()
                raise
            except KeyboardInterrupt:
                state.status, state.message = "interrupted", "stopped by a second Ctrl-C"
            finally:
                for s in self.slaves.values():
                    s.close()
                if self.recorder is not None:
                    self.recorder.close()
        return state

    def _loop(self, stop):
        sim, state, rec = self.sim, self.state, self.recorder
        t0, h, n = sim.start, sim.step, sim.n_steps
        every = self.plan.record_every
        out_pool = self.out_pool
        slaves = [self.slaves[name] for name in self.plan.order]
        steps = [(s._step, s) for s in slaves]  # the prepared doStep calls
        ops, set_ops, get_ops = self.ops, self.set_ops, self.get_ops
        jacobi = sim.algorithm == "jacobi"
        hold = self._hold if len(self.hold_dst) else None
        pacer = Pacer(h, n) if sim.realtime else None  # step k ends at wall start + k h
        progress = self.progress
        wall0 = time.perf_counter()
        if pacer is not None:
            pacer.start(wall0)
        next_report = 256
        k = 0
        try:
            while k < n:
                t = t0 + k * h
                if jacobi:  # every FMU on the values of t_k, then all outputs of t_k+1
                    for op in set_ops:
                        op(t)
                    for s in slaves:
                        s.do_step(t)
                    if hold is not None:  # before the outputs of t_k+1 replace those of t_k
                        hold()
                    for op in get_ops:
                        op(t + h)
                else:  # every FMU from consistent inputs at t_k, then t_k+1 made consistent
                    for step, s in steps:
                        if step(t) > 1 or s.fmi == 3:
                            s.check_step(t)
                    if hold is not None:  # before the outputs of t_k+1 replace those of t_k
                        hold()
                    t_next = t0 + (k + 1) * h
                    for op in ops:
                        op(t_next)
                k += 1
                if k % every == 0:
                    rec.record(t0 + k * h, out_pool)
                rec.tick()  # wall-clock flush check: cheap, and a slow FMU makes steps long
                if pacer is not None:
                    pacer.pace(k)
                if progress is not None and k >= next_report:
                    progress(k)
                    next_report = k + 256
                if stop.signal is not None:
                    state.status = "interrupted"
                    state.message = f"stopped by {stop.signal} at t = {t0 + k * h:.6g} s"
                    break
        finally:
            state.wall = time.perf_counter() - wall0
            state.steps = k
            state.t_end = t0 + k * h
            if pacer is not None:
                state.realtime = pacer.report()
            if progress is not None:
                progress(k)
