"""HIL link benchmark (`make bench`; not collected by `make test`).

1. Loopback round trip: GlueProbeProxy -> hil-target-GlueProbe over UDP on
   127.0.0.1, lockstep, STEPS steps; the proxy's own `rtt` output per step
   (send to valid reply, inside the FMU). Goal: p99 < 0.3 ms, no miss.
2. Pacing: the same proxy stepped by orchestration.execution.realtime.Pacer for STEPS
   paced steps at PACE_STEP; the lateness of every deadline. Goal: p99 < 1 ms,
   no overrun, no missed reply. 50,000 steps at the paper's 12 ms would take
   10 minutes; PACE_STEP defaults to 2 ms (50,000 steps in 100 s), set
   VSA_BENCH_HIL_STEP=0.012 for the full-rate run. Wake-up jitter does not
   depend on the step length.
Results are printed and written to results/bench/hil.json."""
import json
import os
import time
from pathlib import Path

import numpy as np

from support.fmu_harness import Fmu
from orchestration.execution.realtime import Pacer
from test_hil_support import ROOT, Target, glueprobe

STEPS = int(os.environ.get("VSA_BENCH_HIL_STEPS", "50000"))
PACE_STEP = float(os.environ.get("VSA_BENCH_HIL_STEP", "0.002"))
H = 0.012
GOAL_RTT_P99, GOAL_JITTER_P99 = 0.3e-3, 1e-3


def open_proxy(target):
    proxy = Fmu(glueprobe()[2], instance_name="bench")
    proxy.set("port", target.port)
    assert proxy.enter_init() == 0 and proxy.exit_init() == 0, proxy.messages()
    return proxy


def test_loopback_rtt_and_pacing_jitter():
    target = Target(glueprobe()["target"])
    try:
        proxy = open_proxy(target)
        rtt = np.empty(STEPS)
        for k in range(STEPS):
            proxy.set("u", 0.001 * (k % 100))
            assert proxy.do_step(k * H, H) == 0
            rtt[k] = proxy.value("rtt")
        missed_rtt = proxy.value("missed_total")
        proxy.free()

        proxy = open_proxy(target)
        pacer = Pacer(PACE_STEP, STEPS)
        pacer.start()
        for k in range(STEPS):
            proxy.set("u", 0.001 * (k % 100))
            assert proxy.do_step(k * H, H) == 0
            proxy.value("y")
            pacer.pace(k + 1)
        missed_paced = proxy.value("missed_total")
        proxy.free()
    finally:
        target.stop()
    rep = pacer.report()
    result = {
        "steps": STEPS,
        "rtt_s": {"p50": float(np.percentile(rtt, 50)), "p99": float(np.percentile(rtt, 99)),
                  "max": float(rtt.max())},
        "missed_lockstep": int(missed_rtt),
        "pacing": rep,
        "missed_paced": int(missed_paced),
        "goals": {"rtt_p99_s": GOAL_RTT_P99, "jitter_p99_s": GOAL_JITTER_P99},
    }
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil.json").write_text(json.dumps(result, indent=2))
    print(f"\nHIL loopback RTT over {STEPS} steps: p50 {result['rtt_s']['p50'] * 1e3:.3f} ms, "
          f"p99 {result['rtt_s']['p99'] * 1e3:.3f} ms, max {result['rtt_s']['max'] * 1e3:.3f} ms")
    lat = rep["lateness_s"]
    print(f"pacing at {PACE_STEP * 1e3:g} ms over {STEPS} steps: lateness p50 {lat['p50'] * 1e3:.3f} ms, "
          f"p99 {lat['p99'] * 1e3:.3f} ms, max {lat['max'] * 1e3:.3f} ms, overruns {rep['overruns']}, "
          f"missed replies {missed_paced}")
    assert missed_rtt == 0 and missed_paced == 0
    assert result["rtt_s"]["p99"] < GOAL_RTT_P99
    assert lat["p99"] < GOAL_JITTER_P99 and rep["overruns"] == 0
