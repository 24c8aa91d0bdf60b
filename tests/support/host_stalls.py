"""Host stalls as a second process sees them. The hypervisor's steal shows in
/proc/stat only in 10 ms ticks, so a 7 ms stall of the whole VM is invisible there.
A watcher process that wakes every 1 ms sees it as a late wake-up; a step of the
test that overlaps such a gap lost that time to the host, not to the code under test.
Both processes read CLOCK_MONOTONIC (time.perf_counter), so their times compare."""
import bisect
import os
import struct
import subprocess
import sys

TICK, REPORT = 0.001, 0.002  # the watcher's sleep; gaps beyond it by more than REPORT are sent

WATCHER = f"""
import os, struct, time
last = time.perf_counter()
while True:
    time.sleep({TICK})
    now = time.perf_counter()
    if now - last > {TICK + REPORT}:
        os.write(1, struct.pack("dd", last, now))
    last = now
"""


class HostStalls:
    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", WATCHER], stdout=subprocess.PIPE)
        os.set_blocking(self.proc.stdout.fileno(), False)
        self.gaps, self._rest = [], b""

    def _read(self):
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
        """For each (t0, t1): seconds of it the watcher was kept from running beyond its
        own sleep. The gaps come in time order and do not overlap, so each window
        looks only at the few gaps that reach into it."""
        self._read()
        starts = [a + TICK for a, _ in self.gaps]
        ends = [b for _, b in self.gaps]
        out = []
        for t0, t1 in windows:
            i, j = bisect.bisect_right(ends, t0), bisect.bisect_left(starts, t1)
            out.append(sum(max(0.0, min(ends[g], t1) - max(starts[g], t0)) for g in range(i, j)))
        return out

    def stop(self):
        self.proc.kill()
        self.proc.wait()
        self.proc.stdout.close()
