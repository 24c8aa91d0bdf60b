"""orchestration/execution/realtime.py: absolute deadlines (no drift), lateness recorded
per step, overruns counted and caught up, and the report's fields."""
import time

import pytest

from orchestration.execution.realtime import Pacer


def test_steps_end_at_absolute_deadlines():
    p = Pacer(0.002)
    t0 = p.start()
    for k in range(1, 101):
        time.sleep(0.0005 if k % 2 else 0.0)  # uneven work
        p.pace(k)
    end = time.perf_counter()
    assert end >= t0 + 100 * 0.002  # never early
    rep = p.report()
    assert rep["steps"] == 100 and len(p.work) == 100
    assert all(x >= 0.0 for x in p.lateness)
    # no accumulation: the last step is as late as a single wake-up, not 100 of them
    # (compared with the worst single step, since the VMs here stall ~20 ms at times)
    assert end - (t0 + 0.2) <= max(p.lateness) + 0.002


def test_overruns_are_counted_and_caught_up():
    p = Pacer(0.002)
    t0 = p.start()
    for k in range(1, 61):
        if k == 5:
            time.sleep(0.07)  # step 5 takes 35 steps: longer than any stall of the host
        p.pace(k)
    rep = p.report()
    assert rep["overruns"] >= 1 and p.lateness[4] >= 0.06
    assert rep["worst_step"] == 5
    assert min(p.lateness[-5:]) < 0.005  # back on the grid by the end
    assert set(rep["lateness_s"]) == {"p50", "p90", "p99", "p99.9", "max", "mean"}


def test_misuse_is_refused():
    with pytest.raises(ValueError, match="step must be > 0"):
        Pacer(0.0)
    with pytest.raises(RuntimeError, match="before Pacer.start"):
        Pacer(0.01).pace(1)
