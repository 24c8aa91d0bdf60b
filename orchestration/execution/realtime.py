"""Real-time pacing for `cosim run --realtime`: macro step k ends at the
absolute wall-clock deadline start + k * step (never start of step + step, so
lateness does not add up), and every step's lateness is recorded.

    pacer = Pacer(step, n_steps)        # before the loop
    pacer.start()                       # at the wall-clock origin of the run
    ...                                 # after macro step k (k = 1, 2, ...):
    pacer.pace(k)                       # waits for deadline k, records lateness
    report = pacer.report()             # dict for the run report (metrics.json)

LinkCounters follows the HIL proxies of a run (components with the outputs
missed_total and wire_bytes_total): the replies each step missed and the
bytes its exchanges put on the wire.

Lateness of step k: the time between its deadline and the moment the loop may
go on, always >= 0. If the step's work ended before its deadline the loop
sleeps and the lateness is the wake-up jitter; if it ended after, the step is
an overrun and the lateness is how late its work finished (the next steps try
to catch up with their own deadlines; nothing is skipped).
"""

import os
import time
from array import array

import numpy as np

PERCENTILES = (50, 90, 99, 99.9)


def host_steal_s(stat="/proc/stat"):
    """The time the hypervisor has taken from all CPUs so far (s; the steal
    column of /proc/stat, in ticks of 1 / CLK_TCK), or None where not reported."""
    try:
        with open(stat) as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


class Pacer:
    def __init__(self, step, n_steps=0, spin=0.0002, clock=time.perf_counter, sleep=time.sleep,
                 steal=host_steal_s):
        """spin: the last part of each wait is a busy loop this long (s), because
        time.sleep may oversleep by ~0.1 ms; 0 sleeps all the way. steal: the
        host's steal time so far (s) or None, read at the start and the report."""
        if not step > 0.0:
            raise ValueError(f"real-time step must be > 0 s, got {step!r}")
        self.step, self.spin = float(step), float(spin)
        self.clock, self.sleep, self.steal = clock, sleep, steal
        self._steal0 = None
        self.lateness = array("d")
        self.work = array("d")  # time from the previous deadline (or start) to the end of the step
        self.overruns = 0
        self.t0 = None
        self._last = None
        self.n_steps = n_steps

    def start(self, t0=None):
        self._steal0 = self.steal()
        self.t0 = self.clock() if t0 is None else t0
        self._last = self.t0
        return self.t0

    def deadline(self, k):
        return self.t0 + k * self.step

    def pace(self, k):
        """Call after macro step k is done; returns its lateness (s)."""
        if self.t0 is None:
            raise RuntimeError("Pacer.pace() before Pacer.start()")
        due = self.t0 + k * self.step
        now = self.clock()
        self.work.append(now - self._last)
        if now > due:
            self.overruns += 1
            late = now - due
        else:
            if due - now > self.spin:
                self.sleep(due - now - self.spin)
            now = self.clock()
            while now < due:
                now = self.clock()
            late = now - due
        self.lateness.append(late)
        self._last = max(now, due)
        return late

    def report(self):
        """The run report's real-time section: lateness percentiles (s), overruns."""
        n = len(self.lateness)
        out = {"step_s": self.step, "steps": n, "overruns": self.overruns}
        if self.t0 is not None:
            out["start_s"] = self.t0  # step k's deadline: start_s + k step_s, on self.clock
        steal = self.steal() if self._steal0 is not None else None
        if steal is not None:  # a VM's stalls: CPU time the hypervisor gave to others
            out["host_steal_s"] = steal - self._steal0
        if n:
            lat = np.frombuffer(self.lateness, dtype=float)
            out["lateness_s"] = {f"p{p:g}": float(np.percentile(lat, p)) for p in PERCENTILES}
            out["lateness_s"]["max"] = float(lat.max())
            out["lateness_s"]["mean"] = float(lat.mean())
            work = np.frombuffer(self.work, dtype=float)
            out["work_s"] = {"p99": float(np.percentile(work, 99)), "max": float(work.max())}
            out["worst_step"] = int(np.argmax(lat)) + 1
            out["lateness_per_step_s"] = lat.tolist()
        return out


class LinkCounters:
    """Per step, for each HIL proxy among the slaves: missed replies and wire
    bytes (differences of its counters missed_total and wire_bytes_total)."""

    NAMES = ("missed_total", "wire_bytes_total")

    def __init__(self, slaves):
        self.links = {}
        for s in slaves.values():
            variables = s.info.variables
            if all(n in variables and variables[n].causality == "output" for n in self.NAMES):
                self.links[s.name] = (s, [variables[n] for n in self.NAMES])
        self.last = {name: None for name in self.links}
        self.per_step = {name: ([], []) for name in self.links}

    def sample(self):
        for name, (slave, variables) in self.links.items():
            now = [slave.get_value(v) for v in variables]
            before = self.last[name] or now
            missed, wire = self.per_step[name]
            missed.append(int(now[0] - before[0]))
            wire.append(float(now[1] - before[1]))
            self.last[name] = now

    def start(self):
        for name, (slave, variables) in self.links.items():
            self.last[name] = [slave.get_value(v) for v in variables]

    def report(self):
        out = {}
        for name, (missed, wire) in self.per_step.items():
            w = np.asarray(wire, dtype=float)
            out[name] = {"missed_replies": int(sum(missed)),
                         "wire_bytes_per_step": {"mean": float(w.mean()) if w.size else 0.0,
                                                 "max": float(w.max()) if w.size else 0.0},
                         "missed_per_step": missed, "wire_bytes_per_step_list": wire}
        return out
