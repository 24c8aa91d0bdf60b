"""Why a thread wakes late: the kernel's own scheduler events (tracefs), for
the benchmarks that measure lateness (bench_live).

    with WakeupTrace() as trace:            # root and a tracefs, else WakeupTrace.unavailable() says why
        ...                                 # the run goes on meanwhile
    report = trace.wakeups(tid, roles)      # roles: {pid: "server", ...}; other pids by their name

For each wake-up of `tid` (sched_waking until the switch to it): how long it
waited for a CPU, and for those that waited longer than LATE_S, what held
the CPU when the wake-up came (its role), whether the scheduler asked that
task to give way at once (the need-resched flag in the event), and whether
the CPU came at the next scheduler tick or when the holder went to sleep."""

import collections
import os
import re
from pathlib import Path

import numpy as np

TRACEFS = Path("/sys/kernel/tracing")
EVENTS = ("sched/sched_wakeup", "sched/sched_switch", "timer/hrtimer_expire_entry")
LATE_S = 2e-4  # the bench's goal for the added p99 lateness
BUFFER_KB = 60_000  # per CPU: about 20 s of a browser's scheduler events
LINE = re.compile(r"^\s*(?P<comm>.+?)-(?P<tid>\d+)\s+\[(?P<cpu>\d+)\]\s+(?P<flags>\S+)\s+(?P<t>[\d.]+): "
                  r"(?P<event>\w+): (?P<rest>.*)$")
NEXT = re.compile(r"prev_pid=(\d+) .*prev_state=(\S+) ==> next_comm=(.*?) next_pid=(\d+)")


def _mounted():
    if (TRACEFS / "trace").exists():
        return True
    return os.system(f"mount -t tracefs nodev {TRACEFS} 2>/dev/null") == 0 and (TRACEFS / "trace").exists()


class WakeupTrace:
    @staticmethod
    def unavailable():
        """None if the kernel's scheduler events can be traced here, else why not."""
        if os.geteuid() != 0:
            return "tracing the kernel's scheduler events needs root"
        if not _mounted():
            return f"no tracefs at {TRACEFS} (a kernel without tracing, or a container that hides it)"
        return None

    def _write(self, name, value):
        (TRACEFS / name).write_text(value)

    def __enter__(self):
        self._write("tracing_on", "0")
        self._write("trace", "")
        self._write("buffer_size_kb", str(BUFFER_KB))
        self._write("trace_clock", "mono")
        for e in EVENTS:
            self._write(f"events/{e}/enable", "1")
        self._write("tracing_on", "1")
        return self

    def __exit__(self, *exc):
        self._write("tracing_on", "0")
        self.text = (TRACEFS / "trace").read_text()
        for e in EVENTS:
            self._write(f"events/{e}/enable", "0")
        self._write("trace", "")
        return False

    def wakeups(self, tid, roles):
        """The wake-ups of thread `tid` and, for the late ones, why (see the module's doc)."""
        tid = str(tid)
        woken = None  # (time, cpu, holder's pid, holder's name, resched asked)
        holder_on = {}  # cpu -> (pid, name) running there, from the switches
        tick_on = collections.defaultdict(float)  # cpu -> time of its last scheduler tick
        waits, late = [], []
        for m in map(LINE.match, self.text.splitlines()):
            if m is None:
                continue
            cpu, t, event, rest = int(m["cpu"]), float(m["t"]), m["event"], m["rest"]
            if event == "hrtimer_expire_entry" and "function=tick_" in rest:
                tick_on[cpu] = t
            elif event == "sched_wakeup" and f" pid={tid} " in f" {rest}":
                # the flags of the task the event ran in: N or n when it was asked to reschedule
                woken = (t, cpu, m["tid"], m["comm"], m["flags"][1] in "Nnb")
            elif event == "sched_switch" and (s := NEXT.search(rest)):
                holder_on[cpu] = (s[4], s[3])
                if s[4] == tid and woken is not None:
                    wait = t - woken[0]
                    waits.append(wait)
                    if wait > LATE_S:
                        late.append({"wait_s": wait, "role": roles.get(woken[2], woken[3]),
                                     "resched_asked": woken[4], "at_tick": tick_on[cpu] > woken[0],
                                     "holder_slept": not s[2].startswith("R")})
                    woken = None
        return summarize(np.array(waits), late)


def summarize(waits, late):
    if not len(waits):
        return {"wakeups": 0}
    by_role = collections.Counter(w["role"] for w in late)
    return {"wakeups": len(waits), "wait_p50_ms": float(np.percentile(waits, 50)) * 1e3,
            "wait_p99_ms": float(np.percentile(waits, 99)) * 1e3, "late": len(late),
            "late_fraction": len(late) / len(waits), "late_by_holder": dict(by_role.most_common()),
            "late_resched_asked": sum(w["resched_asked"] for w in late),
            "late_ended_at_tick": sum(w["at_tick"] for w in late),
            "late_holder_slept": sum(w["holder_slept"] for w in late)}


BROWSER, DRIVER, CLIENT = "browser", "Playwright driver", "the benchmark (Playwright's client)"
BROWSER_SIDE = (BROWSER, DRIVER, CLIENT)  # what a live run's page brings to the machine


def roles(run_pid):
    """{tid: role} of every thread alive now: the run's other threads, the live
    server, the browser, the Playwright driver, the calling process; the rest go
    by their names."""
    out = {}
    for task in Path("/proc").glob("[0-9]*/task/[0-9]*"):
        pid = task.parent.parent.name
        try:
            cmd = (Path("/proc") / pid / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        role = ("run (another thread)" if pid == str(run_pid) else "live server" if "orchestration.live.server" in cmd
                else BROWSER if "chromium" in cmd else DRIVER if "playwright" in cmd
                else CLIENT if pid == str(os.getpid()) else None)
        if role:
            out[task.name] = role
    return out
