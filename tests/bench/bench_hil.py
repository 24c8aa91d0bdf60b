"""HIL link benchmark (`make bench`; not collected by `make test`).

1. Loopback round trip: GlueProbeProxy -> hil-target-GlueProbe over UDP on
   127.0.0.1, lockstep, STEPS steps; the proxy's own `rtt` output per step
   (send to valid reply, inside the FMU). Goal: p99 < 0.3 ms, no miss.
2. Pacing at the paper's 12 ms sample time: the same proxy stepped by
   orchestration.execution.realtime.Pacer for PACED_STEPS steps (5,000: one minute);
   the lateness of every deadline. Goals: p99 < 1 ms, overruns (a step that
   ended after its deadline) at most 0.1 % of the steps, no missed reply.
3. Stress: the same at a 2 ms pace for STRESS_STEPS steps (20,000), where a
   stall of the host weighs six times as much.
Figures are reported beside their goals (tests/bench/conftest.py), not
asserted: a shared VM stalls for up to ~20 ms at times. A step the proxy
refuses fails the benchmark. Results: results/bench/hil.json."""
import json
import os

import numpy as np

from support.fmu_harness import Fmu
from orchestration.execution.realtime import Pacer
from test_hil_support import ROOT, Target, glueprobe

STEPS = int(os.environ.get("VSA_BENCH_HIL_STEPS", "50000"))
PACED_STEPS = int(os.environ.get("VSA_BENCH_HIL_PACED_STEPS", "5000"))
STRESS_STEPS = int(os.environ.get("VSA_BENCH_HIL_STRESS_STEPS", "20000"))
PACE_STEP = float(os.environ.get("VSA_BENCH_HIL_STEP", "0.012"))
STRESS_STEP = 0.002
H = 0.012
GOAL_RTT_P99, GOAL_JITTER_P99, GOAL_OVERRUN_RATE = 0.3e-3, 1e-3, 1e-3


def open_proxy(target):
    proxy = Fmu(glueprobe()[2], instance_name="bench")
    proxy.set("port", target.port)
    assert proxy.enter_init() == 0 and proxy.exit_init() == 0, proxy.messages()
    return proxy


def paced(target, pace, steps):
    proxy = open_proxy(target)
    pacer = Pacer(pace, steps)
    pacer.start()
    for k in range(steps):
        proxy.set("u", 0.001 * (k % 100))
        assert proxy.do_step(k * H, H) == 0, proxy.messages()[-3:]
        proxy.value("y")
        pacer.pace(k + 1)
    missed = int(proxy.value("missed_total"))
    proxy.free()
    rep = pacer.report()
    rep["overrun_rate"] = rep["overruns"] / steps
    rep["missed_replies"] = missed
    return rep


def report_pacing(goal, label, rep):
    lat = rep["lateness_s"]
    print(f"pacing at {rep['step_s'] * 1e3:g} ms over {rep['steps']} steps: lateness p50 "
          f"{lat['p50'] * 1e3:.3f} ms, p99 {lat['p99'] * 1e3:.3f} ms, max {lat['max'] * 1e3:.3f} ms, "
          f"overruns {rep['overruns']} ({rep['overrun_rate'] * 100:.3f} %), missed replies "
          f"{rep['missed_replies']}")
    goal(f"HIL {label}: deadline lateness p99", lat["p99"] * 1e3, GOAL_JITTER_P99 * 1e3, "ms",
         note=f"max {lat['max'] * 1e3:.2f} ms")
    goal(f"HIL {label}: overrun rate", rep["overrun_rate"] * 100, GOAL_OVERRUN_RATE * 100, "%",
         note=f"{rep['overruns']} of {rep['steps']} steps")
    goal(f"HIL {label}: missed replies", rep["missed_replies"], 0, "")


def test_loopback_rtt_and_pacing_jitter(goal):
    target = Target(glueprobe()["target"])
    try:
        proxy = open_proxy(target)
        rtt = np.empty(STEPS)
        for k in range(STEPS):
            proxy.set("u", 0.001 * (k % 100))
            assert proxy.do_step(k * H, H) == 0, proxy.messages()[-3:]
            rtt[k] = proxy.value("rtt")
        missed_rtt = int(proxy.value("missed_total"))
        proxy.free()
        pacing = paced(target, PACE_STEP, PACED_STEPS)
        stress = paced(target, STRESS_STEP, STRESS_STEPS)
    finally:
        target.stop()
    result = {
        "steps": STEPS,
        "rtt_s": {"p50": float(np.percentile(rtt, 50)), "p99": float(np.percentile(rtt, 99)),
                  "max": float(rtt.max())},
        "missed_lockstep": missed_rtt,
        "pacing": pacing,
        "stress": stress,
        "goals": {"rtt_p99_s": GOAL_RTT_P99, "jitter_p99_s": GOAL_JITTER_P99,
                  "overrun_rate": GOAL_OVERRUN_RATE},
    }
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil.json").write_text(json.dumps(result, indent=2))
    print(f"\nHIL loopback RTT over {STEPS} steps: p50 {result['rtt_s']['p50'] * 1e3:.3f} ms, "
          f"p99 {result['rtt_s']['p99'] * 1e3:.3f} ms, max {result['rtt_s']['max'] * 1e3:.3f} ms")
    goal("HIL loopback round trip p99", result["rtt_s"]["p99"] * 1e3, GOAL_RTT_P99 * 1e3, "ms")
    goal("HIL lockstep missed replies", missed_rtt, 0, "")
    report_pacing(goal, f"pace {PACE_STEP * 1e3:g} ms", pacing)
    report_pacing(goal, f"stress pace {STRESS_STEP * 1e3:g} ms", stress)
