"""HIL over the byte-paced serial line in the master's other legal orders (`make bench`):
each loop of bench_hil_wire.py at 115200 (both controllers' Linux targets, the
DualLoopController's, the plant proxy's with the DualLoopController and with PIDScheduler,
PIDScheduler's firmware on QEMU's M3 and the rig firmware on its M7) in the sequential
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
from bench_hil_wire import BAUD, CONFIGS, LOOPS as WIRE_LOOPS, loop_name, ONLY, judge, paced_run
from support.orders import ORDERS, in_order, loop_in_order
from test_hil_support import ROOT

ORDER_STEPS = int(os.environ.get("VSA_BENCH_ORDER_STEPS", "1000"))
# bench_hil_wire.py's loops at 115200, but the rig firmware on QEMU's M3: there every step
# misses from the start, on the emulated soft-float physics (c_src/hil/rig/README.md)
LOOPS = [(target, config, component, firmware)
         for target, config, component, firmware, baud in WIRE_LOOPS
         if baud == BAUD and (target, firmware) != ("AVSAPlant", "qemu")]
# bench_hil_wire.py runs Gauss-Seidel and Jacobi order without latency, over 5,000 steps
OTHER_ORDERS = [o for o in ORDERS if o[1] or o[2]]


def test_paced_line_in_the_other_orders(goal):
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n, (target, config, component, firmware) in enumerate(LOOPS):
            for how_ordered in OTHER_ORDERS:
                how = how_ordered[1] or "one sample late"
                name = f"{loop_name(target, config, component, firmware)} {how_ordered[0]} {how}"
                if ONLY not in name:
                    continue
                folder = Path(tmp) / f"latency-{n}"
                folder.mkdir(exist_ok=True)
                base, algorithm, order = loop_in_order(folder, CONFIGS / config, how_ordered)
                ref = co.run(in_order(base, algorithm, order), out=False, stop=ORDER_STEPS * 0.012)
                res, error, host = paced_run(tmp, target, base, component, firmware, algorithm,
                                             BAUD, order=order, steps=ORDER_STEPS, tag=f"-{how}")
                report[name] = judge(goal, name, ref, res, error, host, component, BAUD,
                                     ORDER_STEPS)
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil_wire_orders.json").write_text(json.dumps(report, indent=2, default=str))
