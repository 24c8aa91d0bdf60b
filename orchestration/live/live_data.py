"""The page's data during a run (in the server process): what the step loop
put into the ring (ring.py), in display units. One per browser tab; it holds
no more than the ring and a window of lateness values, whatever the run's
length."""

import collections
import math

import numpy as np

from .meta import to_display
from .ring import END, T0, WORK, Ring

LATENESS_WINDOW = 5000  # steps over which the page's lateness p99 is taken (1 min at 12 ms)
AFTER_WORK_S = 5e-4  # the server starts this long after the step's work has ended (the loop sleeps then)
WORKS_KEPT = 16  # the longest of the last reads of the step's work sets the server's moment
END_TEXT = {1: "completed", 2: "interrupted", 3: "terminated by an FMU", 4: "stopped by an error"}


class RingData:
    def __init__(self, spec, meta):
        self.meta = meta
        self.ring = Ring(spec["path"], spec["width"], spec["capacity"], spec["steps"])
        window = meta["window"]
        self.ring.seen_rows = max(0, self.ring.counts()["rows"] - window)  # a new tab starts with the window
        self.latest = None
        self.lateness = np.zeros(LATENESS_WINDOW)
        self.late_n = 0
        self.late_max = 0.0
        self.steps = 0
        self.ring.seen_steps = max(0, self.ring.counts()["steps"] - LATENESS_WINDOW)
        self.last_lateness = 0.0
        self.works = collections.deque(maxlen=WORKS_KEPT)
        self._first = self.poll()

    def window(self, x0, x1, cols):
        """The first picture: the last window of rows (the browser then streams)."""
        if self._first is None:
            return {j: np.empty(0) for j in cols}
        return {j: self._first[:, j] for j in cols}

    def poll(self):
        raw = self.ring.new_rows()
        if not len(raw):
            return None
        rows = to_display(raw, self.meta)
        self.latest = rows[-1]
        return rows

    def _lateness(self):
        new = self.ring.new_lateness()
        if len(new):
            self.late_max = max(self.late_max, float(new.max()))
            new = new[-LATENESS_WINDOW:]
            self.lateness = np.roll(self.lateness, -len(new))
            self.lateness[-len(new):] = new
            self.late_n = min(LATENESS_WINDOW, self.late_n + len(new))
            self.last_lateness = float(new[-1])

    def idle_slot(self, at):
        """The first moment from `at` (time.monotonic) when a real-time run's loop
        sleeps (idle_slot below), or None when the run is not paced."""
        rt, t0 = self.meta["realtime"], float(self.ring.header[T0])
        if not rt or t0 <= 0.0:
            return None
        self.works.append(float(self.ring.header[WORK]))
        return idle_slot(at, t0, rt["step"], max(self.works))

    def status(self, tables=True):
        """The state line; the real-time figures only with `tables` (a percentile costs)."""
        c = self.ring.counts()
        rt = self.meta["realtime"]
        t = "-" if self.latest is None else f"{self.latest[0]:.3f}"
        state = END_TEXT.get(int(self.ring.header[END]), "finished") if c["done"] else "running"
        text = f"{state}: t = {t} s, {c['rows']} rows recorded"
        out = {"text": text, "latest": self.latest, "realtime": None}
        if rt:
            self._lateness()
        if rt and tables:
            info = {"step_ms": rt["step"] * 1e3, "steps": c["steps"], "overruns": c["overruns"], "missed": {}}
            if self.late_n:
                lat = self.lateness[-self.late_n:]
                info["lateness_ms"] = {"last": self.last_lateness * 1e3, "n": self.late_n,
                                       "p99": float(np.percentile(lat, 99)) * 1e3, "max": self.late_max * 1e3}
            if self.latest is not None:
                col = {n: j + 1 for j, n in enumerate(self.meta["names"])}
                info["missed"] = {n: float(self.latest[col[n]]) for n in self.meta["missed"]}
            out["realtime"] = info
        return out

    def close(self):
        self.ring.close()


def idle_slot(at, t0, step, work):
    """The first moment >= at that lies AFTER_WORK_S after a step's work ends:
    deadline k is t0 + k step and the loop works for `work` after it (at most
    half a step is taken), then sleeps until the next. The live server does its
    work there, so that the kernel never has to take a CPU from it to wake the
    loop (a woken thread waits until the running one gives way: measured in
    README.md, "Cost to the loop")."""
    offset = min(max(work, 0.0) + AFTER_WORK_S, step / 2)
    k = math.ceil((at - t0 - offset) / step)
    return t0 + k * step + offset
