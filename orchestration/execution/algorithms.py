"""Co-simulation algorithms: how the FMUs step and exchange values.

An Algorithm has three parts, as in libcosim:
- plan(plan) -> Schedule: the batches of FMI calls at each communication
  point (what `cosim check` prints), made once from the Plan;
- initialize(execution): initialization mode, the connected values in
  dependency order, then the start point made consistent;
- step(t, t_next): one macro step of every FMU, bound to the prepared
  batches (the hot loop calls it, nothing else).

Gauss-Seidel: every FMU steps from t_k on inputs that are consistent at t_k;
then the values at t_k+1 are propagated in dependency order (outputs read
after the inputs they feed through from are set), so a controller with direct
feedthrough answers the measurement of the same point, as on the rig.
Jacobi: every FMU steps on the outputs read right after the previous step,
with no propagation (one step of delay per feedthrough). A connection with
delay = 1 carries its source's value of the previous communication point in
either algorithm (one sample of I/O latency, as a pipelined HIL exchange has)."""

from dataclasses import dataclass

from ..errors import CosimError
from .fmi import Batch
from .schedule import needed_outputs, one_batch_each, propagation_graph, propagation_schedule


@dataclass
class Schedule:
    """Batches [(kind, component, [variables])] around the doStep calls."""

    before: list  # at t_k, before every FMU steps
    after: list  # at t_k+1, after every FMU stepped
    start: list  # after initialization: the start point made consistent (batches of before/after)

    def describe(self):
        def text(batches):
            return "; ".join(f"{kind} {comp}[{', '.join(names)}]" for kind, comp, names in batches)

        parts = ([text(self.before)] if self.before else []) + ["doStep all"] + \
                ([text(self.after)] if self.after else [])
        return " | ".join(parts)


def _to_type(var, value, c):
    """The value a connection gives var during initialization (exact for
    integers: no gain/offset there; a converted value is range-checked)."""
    if var.family == "Real":
        return float(value) * c.gain + c.offset
    if var.family == "Boolean":
        return bool(value)
    value = int(value)
    if var.int_range is not None and not var.int_range[0] <= value <= var.int_range[1]:
        lo, hi = var.int_range
        raise CosimError(f"connection {c.src_comp}.{c.src_var} -> {c.dst_comp}.{c.dst_var}",
                         f"value {value} at initialization is outside the input's range [{lo}, {hi}]",
                         "check the source's values or connect an input of a wider type")
    return value


class Algorithm:
    name = ""

    def plan(self, plan):
        raise NotImplementedError

    def initialize(self, execution):
        """Initialization mode with the connected values set in dependency
        order (each output read once the inputs it depends on are set), then
        the start batches; binds step() to the execution's batches."""
        plan, sim = execution.plan, execution.sim
        for s in execution.slaves.values():
            s.enter_initialization(sim.start, sim.stop)
        values = {}
        for cname, vname in plan.init_nodes:
            var = plan.components[cname].var(vname)
            slave = execution.slaves[cname]
            if var.causality == "output":
                if var.family in ("Real", "Integer", "Boolean", "Enumeration") and not var.is_array:
                    values[(cname, vname)] = slave.get_value(var)  # others are never connected
            elif (cname, vname) in plan.feeding:
                c = plan.feeding[(cname, vname)]
                slave.set_value(var, _to_type(var, values[(c.src_comp, c.src_var)], c))
        for s in execution.slaves.values():
            s.exit_initialization()
        self._time = execution.time
        self._before = [b.run for b in execution.before]
        self._steps = execution.steps.run
        self._after = [b.run for b in execution.after]
        self._hold = execution.hold
        self._parts = [(b, 0) for b in execution.before] + [(execution.steps, 0)] + \
            ([("hold", 0)] if execution.hold is not None else []) + [(b, 1) for b in execution.after]
        self.start_point(execution, sim.start)
        if execution.text is not None:  # String/Binary connections at the start point
            execution.text.run(sim.start)

    def start_point(self, execution, t):
        """The consistent values at the start point, in the pools and at the inputs; a
        delayed connection starts on its source's value at the start point."""
        for batch in execution.start:
            batch.run(t)
        if execution.hold is not None:
            execution.hold()
            for batch in execution.start:
                batch.run(t)

    def step_parts(self):
        """What step() runs, in its order, for the compiled loop (c_loop.py):
        [(Batch, 0 | 1)], 1 where a failure names t_k+1 (the batch runs with
        t_next), and ("hold", 0) where the delayed connections' values are kept."""
        return self._parts

    def step(self, t, t_next):
        self._time.value = t
        for run in self._before:
            run(t)
        self._steps(t)
        if self._hold is not None:  # before the outputs of t_k+1 replace those of t_k
            self._hold()
        for run in self._after:
            run(t_next)


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def plan(self, plan):
        after = propagation_schedule(*propagation_graph(plan, needed_outputs(plan)), plan.order)
        return Schedule([], after, after)


class Jacobi(Algorithm):
    name = "jacobi"

    def start_point(self, execution, t):
        """Every output read, (delayed sources held,) every input set."""
        kinds = execution.start_kinds
        for batch, kind in zip(execution.start, kinds):
            if kind == "get":
                batch.run(t)
        if execution.hold is not None:
            execution.hold()
        for batch, kind in zip(execution.start, kinds):
            if kind == "set":
                batch.run(t)

    def plan(self, plan):
        sets, gets = one_batch_each(plan, needed_outputs(plan))
        return Schedule(sets, gets, gets + sets)


class SequentialSchedule(Schedule):
    def describe(self):
        return "each in turn: " + " | ".join(
            f"{self._sets.get(n, '-')}; doStep {n}; {self._gets.get(n, '-')}" for n in self.order)


class Sequential(Algorithm):
    """Sequential Gauss-Seidel: the components in the order of the config's
    [components] tables, each in turn: its connected inputs set from the latest
    values (those of t_k+1 from the components that stepped before it), doStep
    from t_k, its outputs read. The textbook loop of many scripts and some
    masters: legal, but a controller's torque read after its step drives the
    plant's step over the same interval."""

    name = "sequential"

    def plan(self, plan):
        if any(c.delay for c in plan.connections):
            raise CosimError("simulation.algorithm", "a delayed connection has no meaning in the sequential "
                             "algorithm (each component reads the latest values)",
                             'use algorithm = "gauss-seidel" or "jacobi" with delay = 1')
        wanted = needed_outputs(plan)
        order = list(plan.components)
        sets = {n: ("set", n, [c.dst_var for c in plan.connections if c.dst_comp == n]) for n in order}
        gets = {n: ("get", n, [v.name for v in wanted[n]]) for n in order}
        before = [b for n in order for b in (sets[n], gets[n]) if b[2]]
        start = [gets[n] for n in order if gets[n][2]] + [sets[n] for n in order if sets[n][2]]
        sched = SequentialSchedule(before, [], start)
        sched.order = order
        sched._sets = {n: f"set {n}[{', '.join(b[2])}]" for n, b in sets.items() if b[2]}
        sched._gets = {n: f"get {n}[{', '.join(b[2])}]" for n, b in gets.items() if b[2]}
        return sched

    def initialize(self, execution):
        super().initialize(execution)
        schedule = self.plan(execution.plan)  # the same batches, in the order prepare() made them
        batch = {(e[0], e[1]): b for e, b in zip(schedule.before, execution.before)}
        turns = [(batch.get(("set", n)), Batch((), [execution.slaves[n].step_call(execution.time, execution.h)]),
                  batch.get(("get", n))) for n in schedule.order]
        self._turns = [tuple(None if b is None else b.run for b in turn) for turn in turns]
        self._parts = [(b, at_next) for turn in turns for b, at_next in zip(turn, (0, 0, 1)) if b is not None] + \
            [(b, 1) for b in execution.after]

    start_point = Jacobi.start_point

    def step(self, t, t_next):
        self._time.value = t
        for set_inputs, do_step, get_outputs in self._turns:
            if set_inputs is not None:
                set_inputs(t)
            do_step(t)
            if get_outputs is not None:
                get_outputs(t_next)
        for run in self._after:  # String/Binary connections
            run(t_next)


ALGORITHMS = {a.name: a for a in (GaussSeidel, Jacobi, Sequential)}


def algorithm(name):
    """The Algorithm of a config's simulation.algorithm."""
    return ALGORITHMS[name]()
