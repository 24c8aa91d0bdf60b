"""orchestration/execution/realtime.py: absolute deadlines (no drift), lateness recorded
per step, overruns counted and caught up, and the report's fields."""
import os
import time

import pytest

from orchestration.execution.realtime import Pacer, host_steal_s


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
    assert rep["start_s"] == t0  # the origin of the deadlines, to place a step on the clock


def test_the_hosts_steal_time_over_the_run_is_reported(tmp_path):
    """A VM's missed deadlines may be the hypervisor's: the report carries the
    CPU time it took from the guest between start and report (/proc/stat's
    steal column, ticks of 1 / CLK_TCK), and nothing where none is reported."""
    stat = tmp_path / "stat"
    stat.write_text("cpu  10 0 5 100 0 0 0 250 0 0\ncpu0 5 0 2 50 0 0 0 125 0 0\n")
    assert host_steal_s(stat) == 250 / os.sysconf("SC_CLK_TCK")
    stat.write_text("cpu  10 0 5 100\n")  # an old kernel's line, without the column
    assert host_steal_s(stat) is None
    readings = iter([3.0, 3.25])
    p = Pacer(0.002, steal=lambda: next(readings))
    p.start()
    p.pace(1)
    assert p.report()["host_steal_s"] == 0.25
    p = Pacer(0.002, steal=lambda: None)
    p.start()
    p.pace(1)
    assert "host_steal_s" not in p.report()


def test_misuse_is_refused():
    with pytest.raises(ValueError, match="step must be > 0"):
        Pacer(0.0)
    with pytest.raises(RuntimeError, match="before Pacer.start"):
        Pacer(0.01).pace(1)


def test_a_realtime_run_reports_lateness_missed_replies_and_wire_bytes_per_step(tmp_path):
    """`cosim run --realtime` of scenario 5.1 with the controller on its Linux
    target (UDP): metrics.json carries every step's lateness and, for the
    proxy, its missed replies and wire bytes step by step; realtime.png shows
    them. Each step's bytes are whole exchanges of PROTOCOL.md version 1, which
    the proxy is told to speak (62-byte request with 3 inputs, 110-byte reply
    with the 9 of 10 outputs the run reads: read_outputs, set by the master)."""
    import json
    import numpy as np
    import orchestration as co
    from test_hil_support import HIL_FMUS, ROOT, Target, build_hil
    paths = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)
    target = Target(paths["target"])
    try:
        cfg = tmp_path / "rt.toml"
        cfg.write_text(f'include = "{ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"}"\n'
                       f'[simulation]\nrealtime = true\n'
                       f'[components.pid]\nfmu = "{HIL_FMUS / "PIDSchedulerProxy.fmu"}"\n'
                       f'[components.pid.parameters]\nport = {target.port}\ndeadline = 1.0\n'
                       f'protocol = 1\n')
        co.run(cfg, out=tmp_path / "out", stop=100 * 0.012)
    finally:
        target.stop()
    rt = json.loads((tmp_path / "out" / "metrics.json").read_text())["realtime"]
    assert len(rt["lateness_per_step_s"]) == rt["steps"] == 100
    assert max(rt["lateness_per_step_s"]) == pytest.approx(rt["lateness_s"]["max"])
    pid = rt["hil"]["pid"]
    assert pid["missed_replies"] == sum(pid["missed_per_step"]) == 0
    wire = np.asarray(pid["wire_bytes_per_step_list"])
    assert wire.size == 100 and np.all(wire % 172 == 0) and np.all(wire >= 344)  # STEP + OUTPUTS
    assert pid["wire_bytes_per_step"]["mean"] == pytest.approx(wire.mean())
    assert (tmp_path / "out" / "realtime.png").stat().st_size > 5000
