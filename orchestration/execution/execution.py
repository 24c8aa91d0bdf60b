"""One run's state: the FMU instances (slaves), the value pools the FMI
get/set buffers share, the current time, and the prepared batches of a
Schedule."""

import ctypes
from pathlib import Path

import fmpy
import numpy as np

from .fmi import Batch
from .slave import Slave


class Execution:
    """hook: the FMI call hook (fmi.py) of every instance, or None."""

    def __init__(self, plan, hook=None):
        self.plan = plan
        self.sim = plan.config.simulation
        self.hook = hook
        self.slaves = {}  # component name -> Slave, config order
        self.time = ctypes.c_double(self.sim.start)  # the doStep time of every instance
        self.h = ctypes.c_double(self.sim.step)  # and its step (time_grid.py)
        self.out_pool = self.in_pool = None
        self.out_index = {}  # (component, output) -> index in out_pool
        self.before = self.after = self.start = ()
        self.start_kinds = ()
        self.held, self.hold = {}, None
        self.steps = None

    def instantiate(self, tmp):
        """Instantiate every component (one extraction per FMU file) and set
        its parameters and start values."""
        dirs = {}
        for name, comp in self.plan.components.items():
            key = str(comp.info.path.resolve())
            if key not in dirs:
                dirs[key] = fmpy.extract(key, unzipdir=str(Path(tmp) / f"fmu{len(dirs)}"))
            slave = Slave(comp, dirs[key], self.hook)
            self.slaves[name] = slave
            for var, value in comp.settings:
                slave.set_value(var, value)

    def prepare(self, schedule):
        """Value pools and the prepared batches of the schedule."""
        plan = self.plan
        point = schedule.before + schedule.after
        n_out = sum(len(vs) for kind, _, vs in point if kind == "get")
        delayed = [c for c in plan.connections if c.delay]
        self.out_pool = np.zeros(n_out + len(delayed))  # + the held values of delayed connections
        self.in_pool = np.zeros(sum(len(vs) for kind, _, vs in point if kind == "set"))
        made, start = {}, 0
        for entry in point:
            kind, name, names = entry
            if kind == "get":
                comp = plan.components[name]
                batch, end, order = self.slaves[name].get_batch([comp.var(v) for v in names], self.out_pool, start)
                for n, v in enumerate(order):
                    self.out_index[(name, v.name)] = start + n
                made[id(entry)], start = batch, end
        # a delayed connection reads a slot holding its source's value of the previous
        # communication point (copied by hold() after the steps, before the new outputs)
        self.held = {(c.dst_comp, c.dst.name): n_out + j for j, c in enumerate(delayed)}
        self.hold_src = np.array([self.out_index[(c.src_comp, c.src_var)] for c in delayed], dtype=np.intp)
        self.hold_dst = np.arange(n_out, n_out + len(delayed), dtype=np.intp)
        self.hold = self._hold if delayed else None
        start = 0
        for entry in point:
            kind, name, names = entry
            if kind == "set":  # in source order: adjacent sources can be read in place
                conns = sorted((plan.feeding[(name, v)] for v in names), key=lambda c: self.source_index(c))
                made[id(entry)], start, _ = self.slaves[name].set_batch(
                    [c.dst for c in conns], self.in_pool, start, self.out_pool,
                    [self.source_index(c) for c in conns], [c.gain for c in conns], [c.offset for c in conns])
        self.before = [made[id(e)] for e in schedule.before]
        self.after = [made[id(e)] for e in schedule.after]
        self.start = [made[id(e)] for e in schedule.start]
        self.start_kinds = [e[0] for e in schedule.start]
        self.steps = Batch((), [self.slaves[n].step_call(self.time, self.h) for n in plan.order])

    def source_index(self, connection):
        held = self.held.get((connection.dst_comp, connection.dst.name))
        return held if held is not None else self.out_index[(connection.src_comp, connection.src_var)]

    def _hold(self):
        """Delayed connections: keep the sources' values of this point for the next one."""
        self.out_pool[self.hold_dst] = self.out_pool[self.hold_src]

    def columns(self):
        """The recorder's columns: (name, unit, out_pool index, gain, offset);
        a connected input is recorded through its source."""
        cols = []
        for cname, v in self.plan.record:
            c = self.plan.feeding.get((cname, v.name))
            if c is not None:
                cols.append((f"{cname}.{v.name}", v.unit or "", self.source_index(c), c.gain, c.offset))
            else:
                cols.append((f"{cname}.{v.name}", v.unit or "", self.out_index[(cname, v.name)], 1.0, 0.0))
        return cols

    def close(self):
        for s in self.slaves.values():
            s.close()
