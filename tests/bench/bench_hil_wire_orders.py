"""HIL over the byte-paced serial line in the master's other legal orders (`make bench`):
each loop of bench_hil_wire.py with its Linux target (both controllers', the
DualLoopController's and the plant proxy's, the physical rig behind it) in the sequential
algorithm, the controller first and the plant first, and in Gauss-Seidel and Jacobi order
with one sample of latency on the commands; at 115200 baud, paced at 12 ms for ORDER_STEPS
steps (1,000; VSA_BENCH_ORDER_STEPS), the same goals as there: 0 missed replies, the
in-process run's values bit for bit, the wire time per step <= 8 ms.
Figures beside their goals in the bench summary; results/bench/hil_wire_orders.json.
VSA_BENCH_WIRE_ONLY selects loops by name, as there."""
import json
import os
import tempfile
from pathlib import Path

import orchestration as co
from bench_hil_wire import BAUD, CONFIGS, LOOPS as WIRE_LOOPS, ONLY, judge, paced_run
from support.orders import ORDERS, in_order, latency_config, turns
from test_hil_support import ROOT

ORDER_STEPS = int(os.environ.get("VSA_BENCH_ORDER_STEPS", "1000"))
RIG = ["ctl.drive1 -> plant.drive1", "ctl.drive2 -> plant.drive2"]
# of bench_hil_wire.py's loops, each Linux target's at 115200: the controller's component
# and the commands that a sample of latency delays
COMMANDS = {"PIDScheduler": ("pid", ["pid.V1 -> plant.V1", "pid.V2 -> plant.V2"]),
            "AdaptiveController": ("controller", ["controller.tau -> plant.tau"]),
            "DualLoopController": ("ctl", RIG),
            "AVSAPlant": ("ctl", RIG)}
LOOPS = [(target, config, component, *COMMANDS[target])
         for target, config, component, firmware, baud in WIRE_LOOPS
         if firmware is None and baud == BAUD]
# bench_hil_wire.py runs Gauss-Seidel and Jacobi order without latency, over 5,000 steps
OTHER_ORDERS = [o for o in ORDERS if o[1] or o[2]]


def test_paced_line_in_the_other_orders(goal):
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n, (target, config, component, controller, commands) in enumerate(LOOPS):
            for algorithm, first, late in OTHER_ORDERS:
                how = first or "one sample late"
                name = f"{target} {algorithm} {how}"
                if ONLY not in name:
                    continue
                base = CONFIGS / config
                if late:
                    folder = Path(tmp) / f"latency-{n}"
                    folder.mkdir(exist_ok=True)
                    base = latency_config(folder, base, commands)
                order = turns(first, controller)
                ref = co.run(in_order(base, algorithm, order), out=False, stop=ORDER_STEPS * 0.012)
                res, error, host = paced_run(tmp, target, base, component, None, algorithm, BAUD,
                                             order=order, steps=ORDER_STEPS, tag=f"-{how}")
                report[name] = judge(goal, name, ref, res, error, host, component, BAUD,
                                     ORDER_STEPS)
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil_wire_orders.json").write_text(json.dumps(report, indent=2, default=str))
