"""One run's state: the FMU instances (slaves), the value pools the FMI
get/set buffers share, the current time, and the prepared batches of a
Schedule."""

import ctypes
from pathlib import Path

import fmpy
import numpy as np

from .fmi import Batch
from .me_slave import new_slave
from .slave import representation
from .text_links import text_links


class Execution:
    """hook: the FMI call hook (fmi.py) of every instance, or None.
    instances: an InstancePool (instances.py) to take the instances from and
    give them back to after a completed run, or None (new ones, freed)."""

    def __init__(self, plan, hook=None, instances=None):
        self.plan = plan
        self.sim = plan.config.simulation
        self.hook = hook
        self.instances = instances
        self.slaves = {}  # component name -> Slave, config order
        self.time = ctypes.c_double(self.sim.start)  # the doStep time of every instance
        self.h = ctypes.c_double(self.sim.step)  # and its step (time_grid.py)
        self.out_pool = self.in_pool = None
        self.out_index = {}  # (component, output) -> index in out_pool
        self.out_rep = {}  # out_pool index -> representation ('f', 'i', 'u'; slave.representation)
        self.before = self.after = self.start = ()
        self.start_kinds = ()
        self.held, self.hold = {}, None
        self.steps = None
        self.text = None

    def instantiate(self, tmp):
        """Instantiate every component (one extraction per FMU file, into the
        folder tmp() gives) and set its parameters and start values."""
        dirs, pool = {}, self.instances
        for name, comp in self.plan.components.items():
            if pool is not None and pool.reusable(comp.info):
                slave = pool.acquire(comp, self.hook)
            else:
                key = str(comp.info.path.resolve())
                if key not in dirs:
                    dirs[key] = fmpy.extract(key, unzipdir=str(Path(tmp()) / f"fmu{len(dirs)}"))
                slave = new_slave(comp, dirs[key], self.hook)
            self.slaves[name] = slave
            structural = [(v, x) for v, x in comp.settings if v.causality == "structuralParameter"]
            if structural:  # FMI 3: structural parameters are set in Configuration Mode
                slave.configure(structural)
            for var, value in comp.settings:
                if var.causality != "structuralParameter":
                    slave.set_value(var, value)

    def prepare(self, schedule):
        """Value pools and the prepared batches of the schedule."""
        plan = self.plan
        point = schedule.before + schedule.after
        sizes = {n: c.sizes for n, c in plan.components.items()}
        n_out = sum(sizes[c].get(v, 1) for kind, c, vs in point if kind == "get" for v in vs)
        delayed = [c for c in plan.connections if c.delay]
        self.out_pool = np.zeros(n_out + len(delayed))  # + the held values of delayed connections
        self.in_pool = np.zeros(sum(len(vs) for kind, _, vs in point if kind == "set"))
        made, start = {}, 0
        for entry in point:
            kind, name, names = entry
            if kind == "get":
                comp = plan.components[name]
                batch, end, order = self.slaves[name].get_batch([comp.var(v) for v in names], self.out_pool, start)
                at = start
                for v in order:
                    size = comp.sizes.get(v.name)
                    for key in ([v.name] if size is None else [f"{v.name}[{i}]" for i in range(1, size + 1)]):
                        self.out_index[(name, key)] = at
                        self.out_rep[at] = representation(comp.info.fmi, v)
                        at += 1
                made[id(entry)], start = batch, end
        # a delayed connection reads a slot holding its source's value of the previous
        # communication point (copied by hold() after the steps, before the new outputs)
        self.held = {(c.dst_comp, c.dst.name): n_out + j for j, c in enumerate(delayed)}
        self.out_rep.update({n_out + j: "f" for j in range(len(delayed))})  # delayed connections are Real only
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
                    [self.source_index(c) for c in conns], [c.gain for c in conns], [c.offset for c in conns],
                    [self.conversion(c) for c in conns], self.time)
        self.before = [made[id(e)] for e in schedule.before]
        self.after = [made[id(e)] for e in schedule.after]
        self.start = [made[id(e)] for e in schedule.start]
        self.start_kinds = [e[0] for e in schedule.start]
        self.steps = Batch((), [self.slaves[n].step_call(self.time, self.h) for n in plan.order])
        self.text = text_links(plan.text_connections, self.slaves)  # String/Binary connections, or None
        if self.text is not None:  # after the numeric values of each point
            self.after.append(self.text)

    def conversion(self, c):
        """None for a connection whose values go through unchanged (same type
        and pool representation), else (source representation, lo, hi,
        label) of the range-checked integer conversion."""
        src_rep = self.out_rep[self.source_index(c)]
        dst_rep = representation(self.plan.components[c.dst_comp].info.fmi, c.dst)
        if c.src.fmi_type == c.dst.fmi_type and src_rep == dst_rep:
            return None
        if c.src.family != "Integer" and src_rep == dst_rep:
            return None  # Real -> Real of another width (Float32 <-> Float64), enumerations, booleans
        rng = c.dst.int_range or (None, None)
        return src_rep, rng[0], rng[1], f"{c.src_comp}.{c.src_var} -> {c.dst_comp}.{c.dst_var}"

    def source_index(self, connection):
        held = self.held.get((connection.dst_comp, connection.dst.name))
        return held if held is not None else self.out_index[(connection.src_comp, connection.src_var)]

    def _hold(self):
        """Delayed connections: keep the sources' values of this point for the next one."""
        self.out_pool[self.hold_dst] = self.out_pool[self.hold_src]

    def columns(self):
        """The recorder's columns: (name, unit, out_pool index, gain, offset,
        kind); a connected input is recorded through its source."""
        cols = []
        for cname, v in self.plan.record:
            c = self.plan.feeding.get((cname, v.name))
            if c is not None:
                i = self.source_index(c)
                cols.append((f"{cname}.{v.name}", v.unit or "", i, c.gain, c.offset, self._kind(v, i)))
            elif v.name in self.plan.components[cname].sizes:  # an array: one column per element, name[i]
                for e in range(1, self.plan.components[cname].sizes[v.name] + 1):
                    i = self.out_index[(cname, f"{v.name}[{e}]")]
                    cols.append((f"{cname}.{v.name}[{e}]", v.unit or "", i, 1.0, 0.0, self._kind(v, i)))
            else:
                i = self.out_index[(cname, v.name)]
                cols.append((f"{cname}.{v.name}", v.unit or "", i, 1.0, 0.0, self._kind(v, i)))
        return cols

    def text_columns(self):
        """The recorder's String/Binary columns: (name, unit, kind, reader)."""
        return [(f"{c}.{v.name}", v.unit or "", v.family, self.slaves[c].text_reader(v))
                for c, v in self.plan.record_text]

    def _kind(self, var, index):
        """A column's kind for the recorder: 'r' a real, 'n' a whole number
        held as float64 (exact), 'i'/'u' int64/uint64 bits."""
        rep = self.out_rep[index]
        return rep if rep != "f" else ("r" if var.family == "Real" else "n")

    def close(self, completed=False):
        """Free the instances; those of the pool go back to it when the run
        completed, else they are freed too (a failed run's instance may be in
        any state)."""
        pool = self.instances
        for s in self.slaves.values():
            if pool is None or not pool.owns(s):
                s.close()
            elif completed:
                pool.release(s)
            else:
                pool.discard(s)
