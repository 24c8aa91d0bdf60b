"""Host stalls as a second process sees them. The hypervisor's steal shows in
/proc/stat only in 10 ms ticks, so a 7 ms stall of the whole VM is invisible there.
A watcher process that wakes every 1 ms sees it as a late wake-up; a step of the
test that overlaps such a gap lost that time to the host, not to the code under test.
Both processes read CLOCK_MONOTONIC (time.perf_counter), so their times compare.

HostStalls(per_cpu=True) runs one watcher on each CPU, pinned to it, at
SCHED_FIFO 99 where that is permitted: nothing in the guest outranks it there,
so its late wake-ups are the times the whole CPU stopped (the hypervisor took
the virtual CPU, or the kernel held it), not the load of the code under test."""
import bisect
import os
import struct
import subprocess
import sys

TICK, REPORT = 0.001, 0.002  # the watcher's sleep; gaps beyond it by more than REPORT are sent

WATCHER = """
import os, struct, sys, time
tick, report, cpu = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
if cpu >= 0:
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
    except PermissionError:
        pass
os.write(1, struct.pack("dd", 0.0, float(os.sched_getscheduler(0) == os.SCHED_FIFO)))
last = time.perf_counter()
while True:
    time.sleep(tick)
    now = time.perf_counter()
    if now - last > tick + report:
        os.write(1, struct.pack("dd", last, now))
    last = now
"""


class _Watcher:
    def __init__(self, cpu, report):
        self.cpu = cpu
        self.proc = subprocess.Popen([sys.executable, "-c", WATCHER, str(TICK), str(report),
                                      str(-1 if cpu is None else cpu)], stdout=subprocess.PIPE)
        first = os.read(self.proc.stdout.fileno(), 16)  # its scheduling, once it runs
        self.fifo = struct.unpack("dd", first)[1] == 1.0
        os.set_blocking(self.proc.stdout.fileno(), False)
        self.gaps, self._rest = [], b""

    def read(self):
        if self.proc.stdout.closed:  # stopped: all its gaps were read then
            return
        while True:
            try:
                chunk = os.read(self.proc.stdout.fileno(), 65536)
            except BlockingIOError:
                break
            if not chunk:
                break
            self._rest += chunk
        n = len(self._rest) // 16 * 16
        self.gaps += [struct.unpack_from("dd", self._rest, i) for i in range(0, n, 16)]
        self._rest = self._rest[n:]

    def lost(self, windows):
        self.read()
        starts = [a + TICK for a, _ in self.gaps]
        ends = [b for _, b in self.gaps]
        out = []
        for t0, t1 in windows:
            i, j = bisect.bisect_right(ends, t0), bisect.bisect_left(starts, t1)
            out.append(sum(max(0.0, min(ends[g], t1) - max(starts[g], t0)) for g in range(i, j)))
        return out

    def stop(self):
        self.read()
        self.proc.kill()
        self.proc.wait()
        self.proc.stdout.close()


class HostStalls:
    def __init__(self, per_cpu=False, report=REPORT):
        """per_cpu: a pinned watcher on each CPU this process may use (above);
        report: the shortest gap beyond the watcher's sleep that counts (s)."""
        cpus = sorted(os.sched_getaffinity(0)) if per_cpu else [None]
        self.watchers = [_Watcher(cpu, report) for cpu in cpus]
        self.fifo = all(w.fifo for w in self.watchers)

    def lost(self, windows, combine=max):
        """For each (t0, t1): seconds of it a watcher was kept from running beyond its
        own sleep (per_cpu: combine of the CPUs' times, the most any one lost by
        default; sum for all). The gaps come in time order and do not overlap, so
        each window looks only at the few gaps that reach into it."""
        per = [w.lost(windows) for w in self.watchers]
        return [combine(col) for col in zip(*per)]

    def gaps(self):
        """Every gap seen so far: (start, end, cpu or None)."""
        out = []
        for w in self.watchers:
            w.read()
            out += [(a + TICK, b, w.cpu) for a, b in w.gaps]
        return sorted(out)

    def stop(self):
        """End the watchers; what they saw stays readable."""
        for w in self.watchers:
            w.stop()
