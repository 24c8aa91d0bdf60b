"""What watches a run without taking part in it: recording, real-time
pacing, progress, the metrics file. The master binds each observer once,
before the loop: prepare(master) once the value pools exist (before
initialization), start(master) after initialization, after_step(k, t) after
every macro step (only observers that have one), finish(master) at the end,
whatever happened (for every observer that was prepared)."""

from ..output.recorder import Recorder
from .realtime import LinkCounters, Pacer
from .rt_sched import fifo


class Observer:
    def prepare(self, master):
        pass

    def start(self, master):
        pass

    def loop_started(self, wall0):
        """The step loop's first instant (time.perf_counter), after start()."""

    def finish(self, master):
        pass


class RecorderObserver(Observer):
    """Records the start point and every record_every-th point; flushes the
    CSV on the wall clock (a slow FMU makes steps long)."""

    def __init__(self, csv_path=None):
        self.csv_path = csv_path
        self.recorder = None

    def prepare(self, master):  # the CSV header exists even if initialization fails
        self.recorder = master.recorder = Recorder(master.execution.columns(), self.csv_path,
                                                   master.execution.text_columns())

    def start(self, master):
        ex = master.execution
        self.recorder.record(master.sim.start, ex.out_pool)
        record, tick, pool, every = self.recorder.record, self.recorder.tick, ex.out_pool, master.plan.record_every

        def after_step(k, t):
            if k % every == 0:
                record(t, pool)
            tick()

        self.after_step = after_step

    def record_final(self, master, k, t):
        """The run ends on a complete point k (an FMU asked to terminate): it
        is recorded even between record points (the instances still live)."""
        if k % master.plan.record_every:
            self.recorder.record(t, master.execution.out_pool)

    def finish(self, master):
        if self.recorder is not None:
            self.recorder.close()


class PacerObserver(Observer):
    """Step k ends at wall start + k step (realtime.Pacer); its report goes
    into the run state."""

    def __init__(self, step, n_steps, priority=0, where="[simulation] realtime_priority"):
        self.pacer = Pacer(step, n_steps)
        self.links = None
        self.priority, self.where, self.restore = priority, where, None

    def prepare(self, master):  # before the FMUs initialize: a refusal costs no HIL handshake
        if self.priority:
            self.restore = fifo(self.priority, self.where)

    def start(self, master):
        self.links = LinkCounters(master.slaves)  # HIL proxies: missed replies, wire bytes
        self.links.start()
        self.pacer.start()  # again at loop_started: preparing the loop is no step's work
        pace, sample = self.pacer.pace, self.links.sample

        def after_step(k, t):
            pace(k)
            sample()

        self.after_step = after_step

    def loop_started(self, wall0):
        self.pacer.start(wall0)

    def finish(self, master):
        if self.restore is not None:
            self.restore()
            self.restore = None
        if self.pacer.t0 is not None:
            report = self.pacer.report()
            report["scheduling"] = f"SCHED_FIFO {self.priority}" if self.priority else "default"
            if self.links and self.links.links:
                report["hil"] = self.links.report()
            master.state.realtime = report


class ProgressObserver(Observer):
    """callback(steps done) every 256 steps and at the end."""

    EVERY = 256

    def __init__(self, callback):
        self.callback = callback
        self.next_report = self.EVERY

    def after_step(self, k, t):
        if k >= self.next_report:
            self.callback(k)
            self.next_report = k + self.EVERY

    def finish(self, master):
        self.callback(master.state.steps)


class OnStart(Observer):
    """callback(master) once the run starts (e.g. to write metrics.json)."""

    def __init__(self, callback):
        self.callback = callback

    def start(self, master):
        self.callback(master)
