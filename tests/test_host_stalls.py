"""The benchmarks' instrument for host stalls (tests/support/host_stalls.py):
a CPU held by a task that outranks everything else in the guest (here a busy
loop at SCHED_FIFO 99 pinned to it, as the hypervisor taking the virtual CPU
would) shows as time lost on that CPU's watcher, in the window it was held;
the unpinned watcher of the HIL fault tests still reads as before."""
import os
import subprocess
import sys
import time

import pytest

from orchestration.execution.rt_sched import fifo_permitted
from support.host_stalls import HostStalls

HOLD_S = 0.03
HOLD = f"""
import os, sys, time
os.sched_setaffinity(0, {{int(sys.argv[1])}})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
t = time.perf_counter()
print(t, flush=True)
while time.perf_counter() - t < {HOLD_S}:
    pass
print(time.perf_counter(), flush=True)
"""


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here: run as root "
                    "or with CAP_SYS_NICE to check the per-CPU watchers")
def test_a_held_cpu_shows_as_lost_time_on_its_watcher():
    cpu = sorted(os.sched_getaffinity(0))[-1]
    host = HostStalls(per_cpu=True, report=0.0005)
    try:
        assert host.fifo
        time.sleep(0.1)
        out = subprocess.run([sys.executable, "-c", HOLD, str(cpu)], capture_output=True,
                             text=True, check=True).stdout.split()
        t0, t1 = float(out[0]), float(out[1])
        time.sleep(0.1)
        held = host.lost([(t0, t1)])[0]
        on_cpu = [g for g in host.gaps() if g[2] == cpu and g[0] < t1 and g[1] > t0]
    finally:
        host.stop()
    # the watcher on that CPU waits out most of the hold (it may have woken just before it)
    assert held >= HOLD_S - 2 * 0.001, (held, host.gaps())
    assert on_cpu and max(b - a for a, b, _ in on_cpu) >= HOLD_S - 2 * 0.001
    assert host.lost([(t0, t1)])[0] == held  # readable after stop


def test_the_single_watcher_reads_as_before():
    host = HostStalls()
    try:
        time.sleep(0.05)
        now = time.perf_counter()
        assert host.lost([(now - 0.04, now)])[0] >= 0.0
        assert all(cpu is None for _, _, cpu in host.gaps())
    finally:
        host.stop()
